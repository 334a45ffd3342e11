//! Contract: the contact manifolds of `polytap::collide` are symmetric in their arguments,
//! exactly translation-invariant in `Fx`, invariant under a polygon's own symmetry rotation,
//! never report a contact for shapes further apart than the margin, always report one for
//! shapes whose cores overlap, with a depth that matches an independent brute-force
//! separating-axis computation, points near both surfaces and a unit normal.
//!
//! The brute force below is written for this test only: `f64`, every edge of both polygons
//! against every vertex, no octant tables, no hill climbing, no reference-face choice. It
//! shares nothing with the production routine except the polygons' vertex tables.
//!
//! Run more cases with `PROPTEST_CASES=100000 cargo test --profile checked --test
//! manifold_props`. Shrunk failures are kept in `tests/manifold_props.proptest-regressions`.
#![allow(clippy::float_arithmetic)]

use polytap::collide::{self, FeatureId, Manifold, Pose};
use polytap::num::{Fx, Rot, Scalar, Vec2};
use polytap::shape::Shape;
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------------
// Strategies

#[derive(Clone)]
struct Case {
    a: Shape<Fx>,
    xa: Pose<Fx>,
    b: Shape<Fx>,
    xb: Pose<Fx>,
    margin: Fx,
}

impl core::fmt::Debug for Case {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let shape = |s: &Shape<Fx>| format!("{} r={} skin={}", s.kind(), s.radius(), s.skin());
        let pose = |x: &Pose<Fx>| {
            format!(
                "p=({:?}, {:?}) q=({:?}, {:?})",
                x.p.x.to_bits(),
                x.p.y.to_bits(),
                x.q.c.to_bits(),
                x.q.s.to_bits()
            )
        };
        write!(
            f,
            "Case {{ a: {} {}, b: {} {}, margin: {} }}",
            shape(&self.a),
            pose(&self.xa),
            shape(&self.b),
            pose(&self.xb),
            self.margin
        )
    }
}

fn fx(x: f64) -> Fx {
    Fx::from_f64(x)
}

/// Sides: the cap ends (3, 64) and the paper's range are over-weighted; `None` is a disk.
fn sides() -> impl Strategy<Value = Option<u32>> {
    prop_oneof![
        3 => Just(Some(3u32)),
        2 => Just(Some(4u32)),
        3 => Just(Some(64u32)),
        6 => (3u32..=20).prop_map(Some),
        2 => (21u32..=64).prop_map(Some),
        2 => Just(None),
    ]
}

fn radius() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => Just(1.0),
        3 => 0.25f64..4.0,
        1 => prop_oneof![Just(1.0 / 1024.0), Just(1024.0), 0.001f64..0.01, 100.0f64..1024.0],
    ]
}

fn make_shape(n: Option<u32>, r: f64, skin_on: bool) -> Shape<Fx> {
    match n {
        Some(n) => Shape::polygon(n, fx(r), if skin_on { fx(r * 0.01) } else { Fx::ZERO }).unwrap(),
        None => Shape::disk(fx(r)).unwrap(),
    }
}

/// A common offset for both shapes: near the origin, or anywhere in the safe range ±2²⁰.
fn common_offset() -> impl Strategy<Value = (f64, f64)> {
    prop_oneof![
        3 => (-50.0f64..50.0, -50.0f64..2000.0),
        1 => (-1048000.0f64..1048000.0, -1048000.0f64..1048000.0),
    ]
}

/// How B is placed relative to A.
#[derive(Clone, Debug)]
enum Placement {
    /// Random direction, centre distance a fraction of the sum of bounding radii.
    Random {
        angle_turn: u64,
        frac: f64,
        rot_b: u64,
    },
    /// Faces nearly parallel: B's face anti-parallel to A's face `k` up to a tiny twist, B's
    /// centre out along A's normal `k` at a gap around zero, slid along the face.
    NearParallel {
        k: u32,
        twist: f64,
        gap: f64,
        slide: f64,
    },
    /// A vertex of B on (or very near) a vertex of A.
    VertexOnVertex {
        i: u32,
        j: u32,
        jitter: (f64, f64),
        rot_turn: u64,
    },
}

fn placement() -> impl Strategy<Value = Placement> {
    prop_oneof![
        4 => (any::<u64>(), 0.3f64..1.15, any::<u64>())
            .prop_map(|(angle_turn, frac, rot_b)| Placement::Random { angle_turn, frac, rot_b }),
        3 => (0u32..64, prop_oneof![Just(0.0), -1e-3f64..1e-3, -1e-7f64..1e-7],
              prop_oneof![Just(0.0), -0.05f64..0.05, -1e-6f64..1e-6], -1.0f64..1.0)
            .prop_map(|(k, twist, gap, slide)| Placement::NearParallel { k, twist, gap, slide }),
        2 => (0u32..64, 0u32..64, prop_oneof![Just((0.0, 0.0)), (-1e-3f64..1e-3, -1e-3f64..1e-3)], any::<u64>())
            .prop_map(|(i, j, jitter, rot_turn)| Placement::VertexOnVertex { i, j, jitter, rot_turn }),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    case_with(sides())
}

/// Cases whose shape A is always a polygon.
fn case_polygon_a() -> impl Strategy<Value = Case> {
    case_with(sides().prop_map(|n| n.or(Some(3))))
}

fn case_with(sides_a: impl Strategy<Value = Option<u32>>) -> impl Strategy<Value = Case> {
    (
        sides_a,
        sides(),
        radius(),
        radius(),
        any::<bool>(),
        any::<u64>(),
        placement(),
        common_offset(),
        prop_oneof![Just(0.0), 0.0f64..0.05],
    )
        .prop_map(
            |(na, nb, ra, rb, skin_on, rot_a, place, off, margin_frac)| {
                // Keep the two radii within a factor 64 of each other (the engine's regime is
                // monodisperse; wildly different sizes are covered by the single-shape extremes).
                let rb = rb.clamp(ra / 64.0, ra * 64.0);
                let a = make_shape(na, ra, skin_on);
                let b = make_shape(nb, rb, skin_on);
                let qa = Rot::from_turn_bits(rot_a);
                let pa = Vec2::new(fx(off.0), fx(off.1));
                let xa = Pose::new(pa, qa);
                let xb = place_b(&a, &xa, &b, &place);
                let margin = fx(margin_frac * ra.min(rb));
                Case {
                    a,
                    xa,
                    b,
                    xb,
                    margin,
                }
            },
        )
}

fn place_b(a: &Shape<Fx>, xa: &Pose<Fx>, b: &Shape<Fx>, place: &Placement) -> Pose<Fx> {
    let reach = a.bounding_radius() + b.bounding_radius();
    match *place {
        Placement::Random {
            angle_turn,
            frac,
            rot_b,
        } => {
            let dir = Rot::<Fx>::from_turn_bits(angle_turn).x_axis();
            Pose::new(
                xa.p + dir.scale(reach * fx(frac)),
                Rot::from_turn_bits(rot_b),
            )
        }
        Placement::NearParallel {
            k,
            twist,
            gap,
            slide,
        } => {
            if a.is_disk() || b.is_disk() {
                let dir = Rot::<Fx>::from_turns(k as i64, 64).x_axis();
                let dist = a.radius() + b.inradius() + fx(gap);
                return Pose::new(
                    xa.p + xa.q.apply(dir.scale(dist)),
                    Rot::from_turns(k as i64, 7),
                );
            }
            let k = k as usize % a.sides();
            let n = xa.q.apply(a.normals()[k]);
            // B's face 0 (normal -y in B's frame) made anti-parallel to n: rotate B so its -y
            // axis maps to -n, i.e. B's +y maps to n.
            let q_align = Rot { c: n.y, s: -n.x };
            let qb = Rot::<Fx>::from_angle(fx(twist))
                .compose(q_align)
                .normalized();
            let t = n.perp();
            let dist =
                a.inradius() + b.inradius() + a.skin() + b.skin() + fx(gap * a.radius().to_f64());
            let pb = xa.p + n.scale(dist) + t.scale(fx(slide) * a.half_side());
            Pose::new(pb, qb)
        }
        Placement::VertexOnVertex {
            i,
            j,
            jitter,
            rot_turn,
        } => {
            let va = if a.is_disk() {
                xa.p + Rot::<Fx>::from_turns(i as i64, 64)
                    .x_axis()
                    .scale(a.radius())
            } else {
                xa.apply(a.vertices()[i as usize % a.sides()])
            };
            let qb = Rot::from_turn_bits(rot_turn);
            let vb_local = if b.is_disk() {
                Vec2::new(-b.radius(), Fx::ZERO)
            } else {
                b.vertices()[j as usize % b.sides()]
            };
            let pb =
                va - qb.apply(vb_local) + Vec2::new(fx(jitter.0), fx(jitter.1)).scale(a.radius());
            Pose::new(pb, qb)
        }
    }
}

fn config() -> ProptestConfig {
    // 1000 cases per contract by default; PROPTEST_CASES overrides (it is read here because an
    // explicit `cases` would otherwise shadow the environment).
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    ProptestConfig {
        cases,
        max_shrink_iters: 4096,
        max_global_rejects: cases * 10,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// The independent brute force (f64)

#[derive(Clone, Debug)]
enum Geo {
    Poly { verts: Vec<(f64, f64)>, skin: f64 },
    Disk { c: (f64, f64), r: f64 },
}

fn geo(s: &Shape<Fx>, x: &Pose<Fx>) -> Geo {
    let p = (x.p.x.to_f64(), x.p.y.to_f64());
    if s.is_disk() {
        return Geo::Disk {
            c: p,
            r: s.radius().to_f64(),
        };
    }
    let (c, sn) = (x.q.c.to_f64(), x.q.s.to_f64());
    // Normalise the rotation in f64 so the brute force uses an exact rotation.
    let m = (c * c + sn * sn).sqrt();
    let (c, sn) = (c / m, sn / m);
    let verts = s
        .vertices()
        .iter()
        .map(|v| {
            let (vx, vy) = (v.x.to_f64(), v.y.to_f64());
            (p.0 + c * vx - sn * vy, p.1 + sn * vx + c * vy)
        })
        .collect();
    Geo::Poly {
        verts,
        skin: s.skin().to_f64(),
    }
}

fn sub(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 - b.0, a.1 - b.1)
}
fn dot(a: (f64, f64), b: (f64, f64)) -> f64 {
    a.0 * b.0 + a.1 * b.1
}
fn len(a: (f64, f64)) -> f64 {
    dot(a, a).sqrt()
}

fn point_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    len(sub(p, (a.0 + t * ab.0, a.1 + t * ab.1)))
}

/// Max over the edges of `p` of the separation of `o`'s vertices from that edge's line.
fn sat_axis_max(p: &[(f64, f64)], o: &[(f64, f64)]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let e = sub(b, a);
            let l = len(e);
            let nrm = (e.1 / l, -e.0 / l); // outward for a CCW polygon
            o.iter()
                .map(|v| dot(sub(*v, a), nrm))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Signed distance between the cores: positive = gap, negative = minus the penetration depth
/// (minimum translation distance), by brute force.
fn core_signed_distance(a: &Geo, b: &Geo) -> f64 {
    match (a, b) {
        (Geo::Disk { c: ca, r: ra }, Geo::Disk { c: cb, r: rb }) => len(sub(*cb, *ca)) - ra - rb,
        (Geo::Poly { verts, .. }, Geo::Disk { c, r })
        | (Geo::Disk { c, r }, Geo::Poly { verts, .. }) => {
            let n = verts.len();
            let inside = sat_axis_max(verts, &[*c]);
            let d = if inside <= 0.0 {
                inside // negative distance to the nearest face line
            } else {
                (0..n)
                    .map(|i| point_segment(*c, verts[i], verts[(i + 1) % n]))
                    .fold(f64::INFINITY, f64::min)
            };
            d - r
        }
        (Geo::Poly { verts: va, .. }, Geo::Poly { verts: vb, .. }) => {
            let sep = sat_axis_max(va, vb).max(sat_axis_max(vb, va));
            if sep <= 0.0 {
                return sep;
            }
            let mut d = f64::INFINITY;
            for (p, q) in [(va, vb), (vb, va)] {
                for v in q.iter() {
                    for i in 0..p.len() {
                        d = d.min(point_segment(*v, p[i], p[(i + 1) % p.len()]));
                    }
                }
            }
            d
        }
    }
}

fn skin(g: &Geo) -> f64 {
    match g {
        Geo::Poly { skin, .. } => *skin,
        Geo::Disk { .. } => 0.0,
    }
}

/// Distance from a point to a shape including its skin (0 inside).
fn point_shape_distance(p: (f64, f64), g: &Geo) -> f64 {
    match g {
        Geo::Disk { c, r } => (len(sub(p, *c)) - r).max(0.0),
        Geo::Poly { verts, skin } => {
            if sat_axis_max(verts, &[p]) <= 0.0 {
                return 0.0;
            }
            let n = verts.len();
            let d = (0..n)
                .map(|i| point_segment(p, verts[i], verts[(i + 1) % n]))
                .fold(f64::INFINITY, f64::min);
            (d - skin).max(0.0)
        }
    }
}

fn scale_of(c: &Case) -> f64 {
    c.a.radius().to_f64().max(c.b.radius().to_f64())
}

/// Rounding tolerance: Q32.32 products carry 2⁻³² absolute error; the routines chain a few
/// dozen of them on values up to the shapes' size, and the brute force rounds `Fx` vertices to
/// f64 exactly. 1e-7 of the larger radius plus 1e-7 absolute is far above that and far below
/// any geometric effect tested.
fn tol(c: &Case) -> f64 {
    1e-7 * scale_of(c) + 1e-7
}

fn manifold(c: &Case) -> Manifold<Fx> {
    collide::collide(&c.a, &c.xa, &c.b, &c.xb, c.margin)
}

fn sorted_points(m: &Manifold<Fx>) -> Vec<(FeatureId, Vec2<Fx>, Fx)> {
    let mut v: Vec<_> = m
        .points()
        .iter()
        .map(|p| (p.id, p.point, p.separation))
        .collect();
    v.sort_by_key(|p| p.0);
    v
}

// ---------------------------------------------------------------------------------------------
// Contracts

proptest! {
    #![proptest_config(config())]

    /// collide(B, A) is collide(A, B) with the normal negated and the feature owners swapped;
    /// points and separations are the same bits.
    #[test]
    fn swapping_arguments_negates_the_normal_and_keeps_the_points(c in case()) {
        let m = manifold(&c);
        let r = collide::collide(&c.b, &c.xb, &c.a, &c.xa, c.margin);
        prop_assert_eq!(m.count, r.count);
        if m.count > 0 {
            prop_assert_eq!(r.normal, -m.normal);
            let swapped: Vec<_> = sorted_points(&r).into_iter().map(|(id, p, s)| (id.swapped(), p, s)).collect();
            let mut swapped = swapped;
            swapped.sort_by_key(|p| p.0);
            prop_assert_eq!(swapped, sorted_points(&m));
        }
    }

    /// Moving both shapes by the same fixed-point vector moves every point by exactly that
    /// vector and changes no normal or separation bit.
    #[test]
    fn common_translation_moves_points_exactly_and_keeps_separations(
        c in case(),
        t in (-1000.0f64..1000.0, -1000.0f64..1000.0, any::<u32>(), any::<u32>()),
    ) {
        // A vector with arbitrary fractional bits, not just round numbers.
        let tv = Vec2::new(
            fx(t.0.trunc()) + Fx::from_bits(t.2 as i64),
            fx(t.1.trunc()) + Fx::from_bits(t.3 as i64),
        );
        let m = manifold(&c);
        let moved = Case {
            xa: Pose::new(c.xa.p + tv, c.xa.q),
            xb: Pose::new(c.xb.p + tv, c.xb.q),
            ..c.clone()
        };
        let n = manifold(&moved);
        prop_assert_eq!(m.count, n.count);
        if m.count > 0 {
            prop_assert_eq!(m.normal, n.normal);
            for (p, q) in m.points().iter().zip(n.points()) {
                prop_assert_eq!(p.id, q.id);
                prop_assert_eq!(p.separation.to_bits(), q.separation.to_bits());
                prop_assert_eq!(p.point + tv, q.point);
            }
        }
    }

    /// Rotating a regular N-gon by 2π/N about its centre maps it onto itself, so the manifold
    /// is unchanged up to rounding: normal, points and separations within `tol` (1e-7 of the
    /// radius), and the same number of points. The manifold is a discontinuous function of the
    /// pose at separating-axis ties (two candidate axes within 1e-6 of each other, where a
    /// rounding-level change may pick the other axis) and at the margin (a point within 1e-6
    /// of the margin may drop out); those cases are excluded here and are covered by the
    /// symmetry and translation contracts, which are exact.
    #[test]
    fn rotating_a_polygon_by_its_symmetry_angle_keeps_the_manifold(c in case_polygon_a()) {
        let step = Rot::<Fx>::from_turns(1, c.a.sides() as i64);
        let r = Case { xa: Pose::new(c.xa.p, c.xa.q.compose(step)), ..c.clone() };
        let m = manifold(&c);
        let n = manifold(&r);
        prop_assume!(!near_discontinuity(&c) && !near_discontinuity(&r));
        prop_assert_eq!(m.count, n.count, "point count changed: {:?} vs {:?}", m, n);
        let t = tol(&c);
        if m.count > 0 {
            let tn = 1e-7 + 4e-9 * scale_of(&c).max(1.0) / conditioning_length(&c);
            prop_assert!(len(sub(v(m.normal), v(n.normal))) < tn, "normal {:?} vs {:?}", m.normal, n.normal);
            let mut a: Vec<_> = m.points().iter().map(|p| (v(p.point), p.separation.to_f64())).collect();
            let mut b: Vec<_> = n.points().iter().map(|p| (v(p.point), p.separation.to_f64())).collect();
            let key = |p: &((f64, f64), f64)| dot(p.0, v(m.normal).rot90());
            a.sort_by(|x, y| key(x).total_cmp(&key(y)));
            b.sort_by(|x, y| key(x).total_cmp(&key(y)));
            for (p, q) in a.iter().zip(&b) {
                prop_assert!(len(sub(p.0, q.0)) < t, "point {:?} vs {:?}", p, q);
                prop_assert!((p.1 - q.1).abs() < t, "separation {:?} vs {:?}", p, q);
            }
        }
    }

    /// Shapes whose surfaces are further apart than the margin (by the brute force) get no
    /// contact; shapes whose cores overlap always get one.
    #[test]
    fn contact_is_reported_exactly_when_within_the_margin(c in case()) {
        let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
        let surface = core_signed_distance(&ga, &gb) - skin(&ga) - skin(&gb);
        let m = manifold(&c);
        let t = tol(&c);
        if surface > c.margin.to_f64() + t {
            prop_assert!(m.is_empty(), "surfaces {} apart (margin {}) but got {:?}", surface, c.margin, m);
        }
        if core_signed_distance(&ga, &gb) < -t {
            prop_assert!(!m.is_empty(), "cores overlap by {} but no contact", -core_signed_distance(&ga, &gb));
        }
    }

    /// For touching shapes the deepest reported separation matches the brute-force signed
    /// distance: never deeper than the true penetration (beyond the reference-face tie
    /// tolerance), and for overlapping shapes at least `DEPTH_FRACTION` of it. Every point
    /// lies within `max(margin, |separation|/2)` of both shapes (it is the midpoint between
    /// the two surfaces along the normal), and the normal is unit length to 1e-8.
    #[test]
    fn depth_points_and_normal_are_consistent_with_the_true_overlap(c in case()) {
        let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
        let m = manifold(&c);
        prop_assume!(!m.is_empty());
        let t = tol(&c);
        prop_assert!((len(v(m.normal)) - 1.0).abs() < 1e-8, "normal {:?}", m.normal);
        let truth = core_signed_distance(&ga, &gb) - skin(&ga) - skin(&gb);
        let deepest = m.min_separation().unwrap().to_f64();
        let tie = (c.a.tie_tolerance() + c.b.tie_tolerance()).to_f64();
        prop_assert!(deepest >= truth - tie - t, "reported {} deeper than the truth {}", deepest, truth);
        if truth < 0.0 {
            prop_assert!(deepest <= truth * DEPTH_FRACTION + t,
                "reported depth {} is less than {} of the true depth {}", -deepest, DEPTH_FRACTION, -truth);
        }
        let mr = c.margin.to_f64();
        for p in m.points() {
            let q = v(p.point);
            let allowed = mr.max(-p.separation.to_f64() * 0.5) + t;
            for g in [&ga, &gb] {
                let d = point_shape_distance(q, g);
                prop_assert!(d <= allowed, "point {:?} (separation {}) is {} from a shape (margin {})", q, p.separation, d, mr);
            }
        }
    }
}

/// The reported depth is at least this fraction of the true penetration depth.
const DEPTH_FRACTION: f64 = 0.5;

fn v(p: Vec2<Fx>) -> (f64, f64) {
    (p.x.to_f64(), p.y.to_f64())
}

trait Rot90 {
    fn rot90(self) -> Self;
}
impl Rot90 for (f64, f64) {
    fn rot90(self) -> Self {
        (-self.1, self.0)
    }
}

/// A lower bound on the length of the vector whose direction a vertex-region normal is: the
/// smaller radius, the shortest vertex–vertex distance, the shortest vertex–disk-centre
/// distance.
fn conditioning_length(c: &Case) -> f64 {
    let mut l = c.a.radius().to_f64().min(c.b.radius().to_f64());
    match (geo(&c.a, &c.xa), geo(&c.b, &c.xb)) {
        (Geo::Poly { verts: va, .. }, Geo::Poly { verts: vb, .. }) => {
            for p in &va {
                for q in &vb {
                    l = l.min(len(sub(*p, *q)));
                }
            }
        }
        (Geo::Poly { verts, .. }, Geo::Disk { c: cc, .. })
        | (Geo::Disk { c: cc, .. }, Geo::Poly { verts, .. }) => {
            for p in &verts {
                l = l.min(len(sub(*p, cc)));
            }
        }
        _ => {}
    }
    l
}

/// Outward unit normals of a CCW polygon's edges.
fn edge_normals(p: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let n = p.len();
    (0..n)
        .map(|i| {
            let e = sub(p[(i + 1) % n], p[i]);
            let l = len(e);
            (e.1 / l, -e.0 / l)
        })
        .collect()
}

fn top_two_close(mut xs: Vec<f64>, eps: f64) -> bool {
    xs.sort_by(|a, b| b.total_cmp(a));
    xs.len() >= 2 && (xs[0] - xs[1]).abs() < eps
}

/// Whether the case sits within 1e-6 (of the larger radius) of a place where the manifold is
/// discontinuous in the pose: a tie between two faces of one polygon, a vertex on a side plane
/// of a reference face, the reference-face hysteresis boundary, a tie between two incident
/// faces, two vertices within 1e-3 of each other (a corner-to-corner normal is then the
/// direction of a tiny vector), a disk centre on a face/vertex region boundary, or a point at
/// the margin cut-off.
fn near_discontinuity(c: &Case) -> bool {
    let eps = 1e-6 * scale_of(c);
    let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
    match (&ga, &gb) {
        (Geo::Poly { verts: va, .. }, Geo::Poly { verts: vb, .. }) => {
            for (p, o) in [(va, vb), (vb, va)] {
                let seps: Vec<f64> = edge_normals(p)
                    .into_iter()
                    .enumerate()
                    .map(|(i, nrm)| {
                        o.iter()
                            .map(|v| dot(sub(*v, p[i]), nrm))
                            .fold(f64::INFINITY, f64::min)
                    })
                    .collect();
                // A tie between two faces of one polygon changes the face chosen for it.
                if top_two_close(seps.clone(), eps) {
                    return true;
                }
                // A vertex of the other polygon on a side plane of this polygon's best face:
                // there the clipped segment appears or vanishes.
                let k = (0..seps.len())
                    .max_by(|&i, &j| seps[i].total_cmp(&seps[j]))
                    .unwrap();
                let (e0, e1) = (p[k], p[(k + 1) % p.len()]);
                let e = sub(e1, e0);
                let l = len(e);
                if o.iter().any(|v| {
                    let u = dot(sub(*v, e0), (e.0 / l, e.1 / l));
                    u.abs() < eps || (u - l).abs() < eps
                }) {
                    return true;
                }
            }
            // Two vertices almost touching: a corner-to-corner normal is the direction of their
            // (tiny) difference vector, ill-conditioned at the rounding level.
            if va
                .iter()
                .any(|p| vb.iter().any(|q| len(sub(*p, *q)) < 1e-3 * scale_of(c)))
            {
                return true;
            }
            let tie = (c.a.tie_tolerance() + c.b.tie_tolerance()).to_f64();
            let (sa, sb) = (sat_axis_max(va, vb), sat_axis_max(vb, va));
            if ((sb - sa) - tie).abs() < eps {
                return true;
            }
            let m = manifold(c);
            if m.count > 0 {
                let n = v(m.normal);
                for (p, sign) in [(va, 1.0), (vb, -1.0)] {
                    let al = edge_normals(p)
                        .into_iter()
                        .map(|e| sign * dot(e, n))
                        .collect();
                    if top_two_close(al, 1e-6) {
                        return true;
                    }
                }
            }
        }
        (Geo::Poly { verts, .. }, Geo::Disk { c: cc, .. })
        | (Geo::Disk { c: cc, .. }, Geo::Poly { verts, .. }) => {
            let normals = edge_normals(verts);
            let seps = normals
                .iter()
                .enumerate()
                .map(|(i, nrm)| dot(sub(*cc, verts[i]), *nrm))
                .collect();
            if top_two_close(seps, eps) {
                return true;
            }
            let n = verts.len();
            for i in 0..n {
                let e = sub(verts[(i + 1) % n], verts[i]);
                let l = len(e);
                let u = dot(sub(*cc, verts[i]), (e.0 / l, e.1 / l));
                if u.abs() < eps || (u - l).abs() < eps {
                    return true;
                }
            }
        }
        _ => {}
    }
    let margin = c.margin.to_f64();
    let wide = collide::collide(&c.a, &c.xa, &c.b, &c.xb, c.margin + c.a.radius());
    wide.points()
        .iter()
        .any(|p| (p.separation.to_f64() - margin).abs() < eps)
}

// ---------------------------------------------------------------------------------------------
// What a manifold means (issue 15): normal validity, true gaps, Fx against f64

/// The support gap of the two shapes along unit `n` (A → B): how far B's surface lies beyond
/// A's along `n`, skins and disk radii included. Along the separating direction of a
/// separated pair it is their distance; its maximum over all directions is the signed
/// distance (minus the penetration depth when they overlap).
fn support_gap(a: &Geo, b: &Geo, n: (f64, f64)) -> f64 {
    let hi = |g: &Geo, u: (f64, f64)| match g {
        Geo::Poly { verts, skin } => {
            verts
                .iter()
                .map(|p| dot(*p, u))
                .fold(f64::NEG_INFINITY, f64::max)
                + skin
        }
        Geo::Disk { c, r } => dot(*c, u) + r,
    };
    -hi(b, (-n.0, -n.1)) - hi(a, n)
}

/// The brute-force signed surface distance (skins included).
fn truth(c: &Case) -> f64 {
    let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
    core_signed_distance(&ga, &gb) - skin(&ga) - skin(&gb)
}

/// The case in f64: the same shapes (radii and skins converted exactly) at the same poses.
fn manifold_f64(c: &Case) -> Manifold<f64> {
    let shape = |s: &Shape<Fx>| {
        if s.is_disk() {
            Shape::<f64>::disk(s.radius().to_f64()).unwrap()
        } else {
            Shape::<f64>::polygon(s.sides() as u32, s.radius().to_f64(), s.skin().to_f64()).unwrap()
        }
    };
    let pose = |x: &Pose<Fx>| {
        Pose::new(
            Vec2::new(x.p.x.to_f64(), x.p.y.to_f64()),
            Rot {
                c: x.q.c.to_f64(),
                s: x.q.s.to_f64(),
            },
        )
    };
    collide::collide(
        &shape(&c.a),
        &pose(&c.xa),
        &shape(&c.b),
        &pose(&c.xb),
        c.margin.to_f64(),
    )
}

/// Properties (a)–(c) run 10 000 cases each by default (PROPTEST_CASES scales them too).
fn config_10k() -> ProptestConfig {
    let base = config();
    ProptestConfig {
        cases: base.cases * 10,
        max_global_rejects: base.cases * 100,
        ..base
    }
}

/// What the rounding of a vertex-to-vertex normal costs in support gap: in `Fx` the two
/// vertices carry ~4·10⁻⁹ of error (the normal tolerance of the symmetry contract), so their
/// direction is off by up to 4·10⁻⁹ / (their distance), and along a normal turned by θ the
/// support gap of shapes of radius r drops by up to 2r·θ.
fn direction_rounding(c: &Case) -> f64 {
    let theta = 4e-9 * scale_of(c).max(1.0) / conditioning_length(c);
    2.0 * scale_of(c) * theta
}

/// The vertex-to-vertex direction is left to rounding below this distance, and the manifold
/// takes the separating axis instead (`polygon_polygon::corner`): a gap that small may be
/// reported as its separating-axis lower bound, off by at most the gap itself.
const VERTEX_DIRECTION_FLOOR: f64 = 1.0 / (1u64 << 20) as f64;

/// How deep an overlap the normal-validity contract covers, as a fraction of the smaller
/// radius. A resting pile overlaps by ≤ 0.02 r and the deepest landing seen by 0.08 r
/// (`tests/deep_landing.rs`); beyond this, many-sided polygons deep inside each other near a
/// corner get the face manifold that loses the least (`polygon_polygon::collide`), whose depth
/// `depth_points_and_normal_are_consistent_with_the_true_overlap` bounds.
const SHALLOW: f64 = 0.1;

proptest! {
    #![proptest_config(config_10k())]

    /// (a) Normal validity: along the returned normal the shapes' support gap equals the
    /// reported deepest separation, and that is the signed distance (no other direction
    /// separates them by more): for separated pairs within the margin and for overlaps up to
    /// `SHALLOW` of the radius. Tolerances: `tol` (1e-7 of the radius) and the reference-face
    /// hysteresis (a face is kept unless the other is better by the tie tolerance
    /// (r_A + r_B)/4096, Box2D's 0.1 linear slop, so that a resting pair does not flip faces on
    /// rounding noise: along the kept face the gap may differ from the truth by up to it), and
    /// for the gap along the normal the rounding of a vertex-to-vertex direction.
    #[test]
    fn along_the_normal_the_gap_is_the_reported_separation_and_the_truth(c in adversarial_case()) {
        let m = manifold(&c);
        let tie = (c.a.tie_tolerance() + c.b.tie_tolerance()).to_f64();
        prop_assume!(!m.is_empty());
        let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
        let truth = truth(&c);
        let small = c.a.radius().to_f64().min(c.b.radius().to_f64());
        prop_assume!(truth > -SHALLOW * small);
        let t = tol(&c) + if truth.abs() < VERTEX_DIRECTION_FLOOR { truth.abs() } else { 0.0 };
        let deepest = m.min_separation().unwrap().to_f64();
        let along = support_gap(&ga, &gb, v(m.normal));
        prop_assert!((along - deepest).abs() <= t + tie + direction_rounding(&c),
            "support gap along the normal {} but deepest separation {} (truth {})", along, deepest, truth);
        prop_assert!((deepest - truth).abs() <= t + tie,
            "deepest separation {} but the signed distance is {} (normal {:?})", deepest, truth, m.normal);
    }

    /// (b) A separated pair's reported gap is their true distance (vertex–vertex or
    /// vertex–edge, by brute force), and the normal is the direction of that distance:
    /// the support gap along it is the distance, within the tolerances of (a).
    #[test]
    fn a_separated_pairs_gap_is_the_true_distance(c in adversarial_case_with_margin()) {
        let m = manifold(&c);
        let truth = truth(&c);
        prop_assume!(!m.is_empty() && truth > 0.0);
        let t = tol(&c) + if truth < VERTEX_DIRECTION_FLOOR { truth } else { 0.0 };
        let deepest = m.min_separation().unwrap().to_f64();
        let tie = (c.a.tie_tolerance() + c.b.tie_tolerance()).to_f64();
        prop_assert!((deepest - truth).abs() <= t + tie, "reported gap {} but the distance is {}", deepest, truth);
        let along = support_gap(&geo(&c.a, &c.xa), &geo(&c.b, &c.xb), v(m.normal));
        prop_assert!((along - truth).abs() <= t + tie + direction_rounding(&c), "gap along the normal {} but the distance is {}", along, truth);
    }

    /// (c) `Fx` and f64 agree: on whether there is a contact (away from the margin), and on
    /// the deepest separation within `tol` and the normal within 1e-6 (away from the places
    /// where the manifold is discontinuous in the pose).
    #[test]
    fn fixed_and_float_manifolds_agree(c in adversarial_case()) {
        let m = manifold(&c);
        let f = manifold_f64(&c);
        let truth = truth(&c);
        let t = tol(&c);
        let margin = c.margin.to_f64();
        if (truth - margin).abs() > t && !near_discontinuity(&c) {
            prop_assert_eq!(m.is_empty(), f.is_empty(), "Fx {:?} but f64 {:?} (truth {})", m, f, truth);
        }
        prop_assume!(!m.is_empty() && !f.is_empty() && !near_discontinuity(&c));
        let (dm, df) = (m.min_separation().unwrap().to_f64(), f.min_separation().unwrap().to_f64());
        let t = t + if truth.abs() < VERTEX_DIRECTION_FLOOR { truth.abs() } else { 0.0 };
        prop_assert!((dm - df).abs() <= t, "deepest separation Fx {} f64 {}", dm, df);
        let tn = 1e-7 + 4e-9 * scale_of(&c).max(1.0) / conditioning_length(&c);
        prop_assert!(len(sub(v(m.normal), (f.normal.x, f.normal.y))) <= tn.max(1e-6),
            "normal Fx {:?} f64 {:?}", m.normal, f.normal);
    }
}

/// The three reproducers: `NA RA XA YA CA SA NB RB XB YB CB SB`, N sides (0 = disk),
/// circumradius, centre, cos/sin of the rotation, vertex k at angle 2πk/N before the rotation;
/// skin 0, margin 0.01.
fn reproducer(line: &str) -> Case {
    let v: Vec<f64> = line
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    let shape_pose = |o: usize| {
        let (n, r) = (v[o] as u32, v[o + 1]);
        // polytap's vertex k sits at 2π(k/N − 1/(2N) − 1/4): turn by 1/(2N) + 1/4 more.
        let (shape, extra) = if n == 0 {
            (Shape::disk(fx(r)).unwrap(), 0.0)
        } else {
            (
                Shape::polygon(n, fx(r), Fx::ZERO).unwrap(),
                core::f64::consts::TAU * (0.5 / n as f64 + 0.25),
            )
        };
        let th = v[o + 5].atan2(v[o + 4]) + extra;
        let pose = Pose::new(
            Vec2::new(fx(v[o + 2]), fx(v[o + 3])),
            Rot {
                c: fx(th.cos()),
                s: fx(th.sin()),
            },
        );
        (shape, pose)
    };
    let (a, xa) = shape_pose(0);
    let (b, xb) = shape_pose(6);
    Case {
        a,
        xa,
        b,
        xb,
        margin: fx(0.01),
    }
}

/// Corner contacts within the margin: a hexagon's vertex 4.796e-3 from a 12-gon's was
/// reported 5.496e-3 away with a normal 23° off (the clipped face manifold).
#[test]
fn a_corner_gap_within_the_margin_is_the_vertex_distance() {
    let c = reproducer(
        "6 1.0 26.53126047452985 11.942598456367758 -0.3133657299989692 0.9496325180101054 12 1.0 27.39676617574113 10.153524390697228 -0.998345408273301 -0.05750170240624069",
    );
    let truth = truth(&c);
    assert!(
        (truth - 4.796e-3).abs() < 1e-6,
        "the reproducer's distance {truth}"
    );
    for (name, deepest, normal) in [
        (
            "Fx",
            manifold(&c).min_separation().map(|s| s.to_f64()),
            v(manifold(&c).normal),
        ),
        ("f64", manifold_f64(&c).min_separation(), {
            let n = manifold_f64(&c).normal;
            (n.x, n.y)
        }),
    ] {
        let deepest = deepest.unwrap_or_else(|| panic!("{name}: no contact"));
        assert!(
            (deepest - truth).abs() < 1e-7,
            "{name}: gap {deepest}, distance {truth}"
        );
        let along = support_gap(&geo(&c.a, &c.xa), &geo(&c.b, &c.xb), normal);
        assert!(
            (along - truth).abs() < 1e-7,
            "{name}: gap along the normal {along}"
        );
    }
}

/// An exact tip-on-tip touch (separation 5e-16): in `Fx` the right face missed its side plane
/// by ~3 ulps and the manifold came back with a normal along which the shapes overlap by
/// 0.07–0.55 r.
#[test]
fn an_exact_tip_on_tip_touch_gets_a_normal_along_which_they_touch() {
    let c = reproducer(
        "7 1.0 4.314635284275989 10.104235164552001 -0.9523574665523669 -0.304984025650455 12 1.0 5.333149108863404 8.383006071977652 -0.49068560380425763 -0.8713366962427619",
    );
    let truth = truth(&c);
    assert!(truth.abs() < 1e-8, "the reproducer's distance {truth}");
    let m = manifold(&c);
    let f = manifold_f64(&c);
    for (name, normal, deepest) in [
        ("Fx", v(m.normal), m.min_separation().map(|s| s.to_f64())),
        ("f64", (f.normal.x, f.normal.y), f.min_separation()),
    ] {
        let deepest = deepest.unwrap_or_else(|| panic!("{name}: no contact"));
        let along = support_gap(&geo(&c.a, &c.xa), &geo(&c.b, &c.xb), normal);
        assert!(
            along.abs() < 1e-7,
            "{name}: along the normal {normal:?} the gap is {along}"
        );
        assert!(deepest.abs() < 1e-7, "{name}: separation {deepest}");
    }
}

/// Squares r = 0.001 near (−1e6, −1e6) touching at 7e-12: in `Fx` the vertices coincide, the
/// vertex-to-vertex vector is zero, and the contact was dropped.
#[test]
fn tiny_squares_touching_far_from_the_origin_keep_their_contact() {
    let c = reproducer(
        "4 0.001 -999999.9953018085 -999999.983549867 -0.7651621885402546 -0.6438375767445449 4 0.001 -999999.9968321328 -999999.9848375422 0.7651622340123645 0.6438375227036768",
    );
    let truth = truth(&c);
    assert!(truth.abs() < 1e-8, "the reproducer's distance {truth}");
    let m = manifold(&c);
    let deepest = m.min_separation().expect("Fx: no contact").to_f64();
    let along = support_gap(&geo(&c.a, &c.xa), &geo(&c.b, &c.xb), v(m.normal));
    assert!(
        along.abs() < 1e-8,
        "along the normal {:?} the gap is {along}",
        m.normal
    );
    assert!(deepest.abs() < 1e-8, "separation {deepest}");
    assert!(!manifold_f64(&c).is_empty(), "f64: no contact");
}

// ---------------------------------------------------------------------------------------------
// Adversarial generators (issue 15): tip on tip and tip on edge, the tilers' lattice,
// near-anti-parallel faces at angles 1e-9…1e-3, tiny and huge scales

#[derive(Clone, Debug)]
enum Adversary {
    /// One of the uniform placements above.
    Any(Placement),
    /// Vertex `j` of B on face `k` of A at `along` ∈ (0, 1) of it, at `gap` (× r) off it.
    TipOnEdge {
        k: u32,
        j: u32,
        along: f64,
        gap: f64,
        rot_turn: u64,
    },
    /// B a copy of A (made the same shape) at a neighbour site of the tiling A's shape makes
    /// (squares, hexagons and triangles tile the plane): across face `k`, or across the corner
    /// between faces `k` and `k + 1` (squares); perturbed by `noise` (× r) in position and
    /// `twist` in angle.
    Lattice {
        k: u32,
        corner: bool,
        noise: (f64, f64),
        twist: f64,
    },
    /// Vertex `j` of B pointing at vertex `i` of A from `gap` (× r) away, each turned by up
    /// to half its exterior angle (`spread_*` ∈ [−1, 1]) so the two stay tip to tip: exact
    /// touches, and the corner gaps within the margin where a face manifold overstates the gap.
    TipOnTip {
        i: u32,
        j: u32,
        gap: f64,
        spread_a: f64,
        spread_b: f64,
    },
    /// Near-anti-parallel faces, twisted by ±10^`log_twist` (−9…−3).
    Twisted {
        k: u32,
        log_twist: f64,
        negative: bool,
        gap: f64,
        slide: f64,
    },
}

fn adversary() -> impl Strategy<Value = Adversary> {
    let tiny = || prop_oneof![Just(0.0), -1e-9f64..1e-9, -1e-6f64..1e-6, -1e-3f64..1e-3];
    prop_oneof![
        3 => placement().prop_map(Adversary::Any),
        2 => (0u32..64, 0u32..64, 0.0f64..1.0, tiny(), any::<u64>())
            .prop_map(|(k, j, along, gap, rot_turn)| Adversary::TipOnEdge { k, j, along, gap, rot_turn }),
        2 => (0u32..64, any::<bool>(), (tiny(), tiny()), prop_oneof![Just(0.0), -1e-9f64..1e-9, -1e-4f64..1e-4])
            .prop_map(|(k, corner, noise, twist)| Adversary::Lattice { k, corner, noise, twist }),
        3 => (0u32..64, 0u32..64, prop_oneof![Just(0.0), 0.0f64..1e-9, 0.0f64..0.02], -1.0f64..1.0, -1.0f64..1.0)
            .prop_map(|(i, j, gap, spread_a, spread_b)| Adversary::TipOnTip { i, j, gap, spread_a, spread_b }),
        2 => (0u32..64, -9.0f64..-3.0, any::<bool>(), prop_oneof![Just(0.0), -1e-6f64..1e-6, -0.01f64..0.01], -1.0f64..1.0)
            .prop_map(|(k, log_twist, negative, gap, slide)| Adversary::Twisted { k, log_twist, negative, gap, slide }),
    ]
}

/// Sides for the lattice: the three tilers.
fn tiler(n: Option<u32>) -> u32 {
    match n {
        Some(3) | Some(6) => n.unwrap(),
        Some(k) if k % 3 == 0 => 3,
        Some(k) if k % 2 == 0 => 6,
        _ => 4,
    }
}

fn adversarial_case() -> impl Strategy<Value = Case> {
    adversarial_case_margins(prop_oneof![Just(0.0), 0.0f64..0.05].boxed())
}

/// With a margin, so that separated pairs are reported.
fn adversarial_case_with_margin() -> impl Strategy<Value = Case> {
    adversarial_case_margins((0.001f64..0.05).boxed())
}

fn adversarial_case_margins(margin: BoxedStrategy<f64>) -> impl Strategy<Value = Case> {
    (
        sides(),
        sides(),
        radius(),
        radius(),
        any::<bool>(),
        any::<u64>(),
        adversary(),
        common_offset(),
        margin,
    )
        .prop_map(|(na, nb, ra, rb, skin_on, rot_a, adv, off, margin_frac)| {
            let rb = rb.clamp(ra / 64.0, ra * 64.0);
            let (na, nb, rb) = match adv {
                Adversary::Lattice { .. } => (Some(tiler(na)), Some(tiler(na)), ra),
                Adversary::TipOnEdge { .. }
                | Adversary::TipOnTip { .. }
                | Adversary::Twisted { .. } => (na.or(Some(5)), nb.or(Some(5)), rb),
                Adversary::Any(_) => (na, nb, rb),
            };
            let a = make_shape(na, ra, skin_on);
            let b = make_shape(nb, rb, skin_on);
            let xa = Pose::new(Vec2::new(fx(off.0), fx(off.1)), Rot::from_turn_bits(rot_a));
            let xb = place_adversary(&a, &xa, &b, &adv);
            Case {
                a,
                xa,
                b,
                xb,
                margin: fx(margin_frac * ra.min(rb)),
            }
        })
}

fn place_adversary(a: &Shape<Fx>, xa: &Pose<Fx>, b: &Shape<Fx>, adv: &Adversary) -> Pose<Fx> {
    let r = a.radius().to_f64();
    let skins = a.skin() + b.skin();
    match *adv {
        Adversary::Any(ref p) => place_b(a, xa, b, p),
        Adversary::TipOnEdge {
            k,
            j,
            along,
            gap,
            rot_turn,
        } => {
            let k = k as usize % a.sides();
            let n = xa.q.apply(a.normals()[k]);
            let (v0, v1) = (
                xa.apply(a.vertices()[k]),
                xa.apply(a.vertices()[(k + 1) % a.sides()]),
            );
            let on = v0 + (v1 - v0).scale(fx(along)) + n.scale(skins + fx(gap * r));
            // B turned so that its vertex j points against n (its tip into A's face), then
            // turned by up to ± half its corner's exterior angle so it stays a tip.
            let vb = b.vertices()[j as usize % b.sides()];
            let spread =
                Rot::<Fx>::from_turn_bits(rot_turn).s.to_f64() * 0.5 * core::f64::consts::TAU
                    / b.sides() as f64
                    * 0.5;
            let ang =
                (-n.y.to_f64()).atan2(-n.x.to_f64()) - vb.y.to_f64().atan2(vb.x.to_f64()) + spread;
            let qb = Rot {
                c: fx(ang.cos()),
                s: fx(ang.sin()),
            };
            Pose::new(on - qb.apply(vb), qb)
        }
        Adversary::Lattice {
            k,
            corner,
            noise,
            twist,
        } => {
            let k = k as usize % a.sides();
            let step = |k: usize| {
                xa.q.apply(a.normals()[k % a.sides()])
                    .scale((a.inradius() + a.skin()) * Fx::from_int(2))
            };
            let mut d = step(k);
            if corner && a.sides() == 4 {
                d += step(k + 1);
            }
            let qb = if a.sides() == 3 {
                // A triangle's neighbour across a face is the same triangle turned half a turn,
                // its centre at 2 · inradius across that face.
                xa.q.compose(Rot::from_turns(1, 2))
            } else {
                xa.q
            };
            let qb = Rot::<Fx>::from_angle(fx(twist)).compose(qb).normalized();
            Pose::new(xa.p + d + Vec2::new(fx(noise.0 * r), fx(noise.1 * r)), qb)
        }
        Adversary::TipOnTip {
            i,
            j,
            gap,
            spread_a,
            spread_b,
        } => {
            let va_local = a.vertices()[i as usize % a.sides()];
            let half_ext = |n: usize| core::f64::consts::PI / n as f64;
            let dir_a =
                va_local.y.to_f64().atan2(va_local.x.to_f64()) + spread_a * half_ext(a.sides());
            let (qa_c, qa_s) = (xa.q.c.to_f64(), xa.q.s.to_f64());
            let world = dir_a + qa_s.atan2(qa_c);
            let u = (world.cos(), world.sin());
            let va = xa.apply(va_local);
            let tip = va
                + Vec2::new(fx(u.0 * (gap * r)), fx(u.1 * (gap * r)))
                + Vec2::new(fx(u.0), fx(u.1)).scale(skins);
            let vb = b.vertices()[j as usize % b.sides()];
            let ang = (world + core::f64::consts::PI) - vb.y.to_f64().atan2(vb.x.to_f64())
                + spread_b * half_ext(b.sides());
            let qb = Rot {
                c: fx(ang.cos()),
                s: fx(ang.sin()),
            };
            Pose::new(tip - qb.apply(vb), qb)
        }
        Adversary::Twisted {
            k,
            log_twist,
            negative,
            gap,
            slide,
        } => {
            let twist = 10f64.powf(log_twist) * if negative { -1.0 } else { 1.0 };
            place_b(
                a,
                xa,
                b,
                &Placement::NearParallel {
                    k,
                    twist,
                    gap,
                    slide,
                },
            )
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A second, independent oracle: parry2d-f64 (GJK for distances, EPA for penetrations; shares
// nothing with polytap or with the brute force above).

/// The cores of a case as parry shapes, positioned relative to A's centre (parry works in
/// f64 at whatever scale it is given; the relative frame keeps |x| ~ 10⁶ cases as accurate as
/// the others, and neither truth depends on the frame).
fn parry_core_distance(c: &Case) -> f64 {
    use parry2d_f64::math::{Pose as PPose, Vector};
    use parry2d_f64::shape::{Ball, ConvexPolygon, SharedShape};
    let origin = (c.xa.p.x.to_f64(), c.xa.p.y.to_f64());
    let shape = |g: &Geo| -> (PPose, SharedShape) {
        match g {
            Geo::Disk { c, r } => (
                PPose::translation(c.0 - origin.0, c.1 - origin.1),
                SharedShape::new(Ball::new(*r)),
            ),
            Geo::Poly { verts, .. } => {
                let pts = verts
                    .iter()
                    .map(|p| Vector::new(p.0 - origin.0, p.1 - origin.1))
                    .collect();
                let poly = ConvexPolygon::from_convex_polyline_unmodified(pts)
                    .expect("a regular polygon is a convex polyline");
                (PPose::identity(), SharedShape::new(poly))
            }
        }
    };
    let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
    let ((pa, sa), (pb, sb)) = (shape(&ga), shape(&gb));
    let reach = (c.a.bounding_radius() + c.b.bounding_radius()).to_f64();
    parry2d_f64::query::contact(&pa, sa.as_ref(), &pb, sb.as_ref(), reach)
        .expect("parry supports polygon and ball pairs")
        .map_or(f64::INFINITY, |k| k.dist)
}

/// The survey's cases: uniform and adversarial draws, deterministic (proptest's fixed-seed
/// runner), 10 000 of each.
fn survey_cases() -> Vec<Case> {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let mut out = Vec::new();
    for _ in 0..10_000 {
        out.push(case().new_tree(&mut runner).unwrap().current());
        out.push(adversarial_case().new_tree(&mut runner).unwrap().current());
    }
    out
}

/// The parry cross-check. Over the survey's pairs that polytap treats as touching (core
/// distance from −`SHALLOW`·r to the margin plus both skins), the three answers — polytap's
/// deepest separation, the brute force, parry's `contact` — are compared, and tallied by the
/// larger vertex count (`--nocapture` prints the table). What must hold:
/// 1. polytap and the brute force agree everywhere (properties (a)/(b) state it with their
///    tolerances; here: `tol` + tie tolerance + the vertex-direction floor);
/// 2. wherever parry returns a distance, it is the brute force's (so where polytap and parry
///    differ, the brute force sides with polytap);
/// 3. parry returns no contact only for pairs within `PARRY_TOUCH`·r of touching (measured:
///    89 of 9 168 pairs, in every N band but two disks, the deepest −1.2·10⁻⁵ at r = 2.7):
///    GJK/EPA leave an exact or near-exact touch undecided, where the brute force is the truth.
#[test]
fn parry_cross_checks_the_brute_force_and_the_manifolds() {
    const PARRY_TOUCH: f64 = 1e-5;
    // [pairs, parry gave a distance, parry gave none, worst |parry − brute| / r]
    let mut rows: std::collections::BTreeMap<usize, [f64; 4]> = Default::default();
    let mut checked = 0;
    for c in survey_cases() {
        let (ga, gb) = (geo(&c.a, &c.xa), geo(&c.b, &c.xb));
        let skins = skin(&ga) + skin(&gb);
        let core = core_signed_distance(&ga, &gb);
        let small = c.a.radius().to_f64().min(c.b.radius().to_f64());
        if core < -SHALLOW * small || core > c.margin.to_f64() + skins {
            continue;
        }
        let m = manifold(&c);
        if m.is_empty() {
            // Within the margin only by rounding: (a)/(b) and the margin contract cover it.
            continue;
        }
        checked += 1;
        let ours = m.min_separation().unwrap().to_f64() + skins;
        let parry = parry_core_distance(&c);
        let t = tol(&c)
            + if core.abs() < VERTEX_DIRECTION_FLOOR {
                core.abs()
            } else {
                0.0
            };
        let tie = (c.a.tie_tolerance() + c.b.tie_tolerance()).to_f64();
        assert!(
            (ours - core).abs() <= t + tie,
            "polytap {ours} but the brute force {core}: {c:?}"
        );
        let bucket = match c.a.sides().max(c.b.sides()) {
            0 => 0,
            3..=8 => 8,
            9..=16 => 16,
            17..=32 => 32,
            _ => 64,
        };
        let row = rows.entry(bucket).or_default();
        row[0] += 1.0;
        let scale = scale_of(&c);
        if parry.is_finite() {
            row[1] += 1.0;
            assert!(
                (parry - core).abs() <= t + 1e-9 * scale,
                "parry {parry} but the brute force {core} (polytap {ours}): {c:?}"
            );
            row[3] = row[3].max((parry - core).abs() / scale);
        } else {
            row[2] += 1.0;
            assert!(
                core.abs() <= PARRY_TOUCH * scale,
                "parry finds no contact but the brute force {core} (polytap {ours}): {c:?}"
            );
        }
    }
    println!("parry cross-check: {checked} touching pairs of 20 000 drawn");
    println!(
        "| larger N (0 = two disks) | pairs | parry's distance | parry: none | worst |parry − brute| / r |"
    );
    for (k, r) in &rows {
        println!("| ≤ {k} | {} | {} | {} | {:.1e} |", r[0], r[1], r[2], r[3]);
    }
    assert!(
        checked >= 5_000,
        "the survey reached only {checked} touching pairs"
    );
}

/// Tip on tip inside the skins: two rounded triangles (r = 1, skin 0.01) of the soft step's
/// settled pile in `benches/engine.rs` (bodies 291 and 421, the poses after steps 29 995 …
/// 29 999 of the pile that never came to rest). Their nearest features are one vertex pair,
/// found from either shape with the same distance up to rounding; the choice between the two
/// answers was made by the last bit, so the feature id (vertex 0 of A, vertex 1 of B) flipped
/// every 2–3 steps and the warm start was lost each time. One id over the five poses.
#[test]
fn a_tip_on_tip_contact_keeps_its_feature_id_as_the_pair_rocks() {
    let s = Shape::<Fx>::polygon(3, Fx::ONE, fx(0.01)).unwrap();
    let pose = |b: [i64; 4]| {
        Pose::new(
            Vec2::new(Fx::from_bits(b[0]), Fx::from_bits(b[1])),
            Rot {
                c: Fx::from_bits(b[2]),
                s: Fx::from_bits(b[3]),
            },
        )
    };
    let poses: [([i64; 4], [i64; 4]); 5] = [
        (
            [76052921809, 63941998892, -213213877, -4289671774],
            [76472511442, 71431152919, -233955510, -4288590550],
        ),
        (
            [76052980106, 63941960099, -212517516, -4289706329],
            [76471999355, 71430981302, -233888763, -4288594191],
        ),
        (
            [76053415233, 63942318035, -212197116, -4289722190],
            [76472293721, 71431368738, -233925804, -4288592170],
        ),
        (
            [76053762652, 63942705655, -211975694, -4289733137],
            [76472741309, 71431756875, -233952851, -4288590695],
        ),
        (
            [76053949524, 63942765427, -212188221, -4289722630],
            [76473047449, 71431989452, -233994544, -4288588420],
        ),
    ];
    for margin in [0.0, 0.02] {
        let mut ids = std::collections::BTreeSet::new();
        for (a, b) in poses {
            let m = collide::collide(&s, &pose(a), &s, &pose(b), fx(margin));
            assert_eq!(m.count, 1, "one point tip on tip: {m:?}");
            let sep = m.min_separation().unwrap().to_f64();
            assert!(
                (-0.0019..-0.0017).contains(&sep),
                "overlap of the skins ≈ 0.0018, got {sep}"
            );
            ids.insert(m.points()[0].id);
        }
        assert_eq!(
            ids.len(),
            1,
            "feature ids {ids:?} over five steps of one resting contact"
        );
    }
}
