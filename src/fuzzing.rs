//! What the fuzz targets check, shared with the ordinary test that replays the committed fuzz
//! corpus (`tests/fuzz_corpus_replay.rs`), so a regression the fuzzer once found is caught by
//! `cargo test` without nightly. Each check decodes arbitrary bytes into a valid input inside
//! the documented safe range and returns `Err` describing the first broken invariant.

use crate::collide::{self, Manifold, Pose};
use crate::num::{Fx, Rot, Scalar, Vec2};
use crate::shape::{MAX_POLYGON_SIDES, Shape};

/// A little-endian byte reader that yields zeros past the end (every input decodes).
struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
}

/// A shape with log-uniform radius in [2⁻¹⁰, 2¹⁰], 3..=64 sides or a disk, skin up to r/4.
fn shape(b: &mut Bytes) -> Shape<Fx> {
    let sel = b.u8() as u32 % MAX_POLYGON_SIDES; // 0 = disk, else 2 + sel sides (3..=65 → cap)
    let exp = (b.u8() % 21) as i32 - 10; // 2^-10 ..= 2^10
    let mant = b.u16() as i64; // radius = 2^exp · (1 + mant/2^16), capped at 2^10
    let bits = (1i64 << 32) + (mant << 16);
    let bits = if exp >= 0 { bits << exp } else { bits >> -exp };
    let radius = Fx::from_bits(bits.min(1i64 << 42));
    let skin_frac = b.u8() as i64; // skin = radius · frac/255 / 4
    let skin = radius * Fx::from_ratio(skin_frac, 255 * 4);
    if sel == 0 {
        Shape::disk(radius).expect("radius in range")
    } else {
        let sides = (2 + sel).min(MAX_POLYGON_SIDES);
        Shape::polygon(sides, radius, skin).expect("sides, radius and skin in range")
    }
}

/// A centre anywhere in ±2²⁰.
fn position(b: &mut Bytes) -> Vec2<Fx> {
    let x = (b.u64() as i64) >> 11;
    let y = (b.u64() as i64) >> 11;
    Vec2::new(Fx::from_bits(x), Fx::from_bits(y))
}

/// A signed fraction in [-1.5, 1.5).
fn offset_fraction(b: &mut Bytes) -> Fx {
    Fx::from_bits((b.u32() as i32 as i64) * 3)
}

/// Decode two shapes, two poses (B placed near A so contacts are common) and a margin; collide
/// them both ways and check the manifold invariants.
pub fn check_sat(data: &[u8]) -> Result<(), String> {
    let (sa, xa, sb, xb, margin) = decode_sat(data);
    let m = collide::collide(&sa, &xa, &sb, &xb, margin);
    check_manifold(&m, &sa, &xa, &sb, &xb, margin)?;
    truth::check(&m, &sa, &xa, &sb, &xb, margin)?;
    let r = collide::collide(&sb, &xb, &sa, &xa, margin);
    check_manifold(&r, &sb, &xb, &sa, &xa, margin)?;
    // Two identical shapes at the identical pose have no "from A to B"; any normal is right
    // and the two calls are literally the same computation.
    let identical = sa == sb && xa == xb;
    if !identical && r != m.flipped() {
        return Err(format!(
            "collide(B, A) is not the flip of collide(A, B):\n{m:?}\n{r:?}"
        ));
    }
    Ok(())
}

/// The input `check_sat` decodes from bytes: two shapes, their poses and a margin.
pub fn decode_sat(data: &[u8]) -> (Shape<Fx>, Pose<Fx>, Shape<Fx>, Pose<Fx>, Fx) {
    let mut b = Bytes { data, at: 0 };
    let sa = shape(&mut b);
    let sb = shape(&mut b);
    let pa = position(&mut b);
    let qa = Rot::<Fx>::from_turn_bits(b.u64());
    let qb = Rot::<Fx>::from_turn_bits(b.u64());
    let margin = Ord::min(sa.radius(), sb.radius()) * Fx::from_ratio(b.u8() as i64, 255 * 4);
    let reach = sa.bounding_radius() + sb.bounding_radius();
    let off = Vec2::new(
        reach * offset_fraction(&mut b),
        reach * offset_fraction(&mut b),
    );
    let far = b.u8() == 0xff; // occasionally anywhere, to exercise far-apart rejection
    let pb = if far { position(&mut b) } else { pa + off };
    (sa, Pose::new(pa, qa), sb, Pose::new(pb, qb), margin)
}

fn check_manifold(
    m: &Manifold<Fx>,
    sa: &Shape<Fx>,
    xa: &Pose<Fx>,
    sb: &Shape<Fx>,
    xb: &Pose<Fx>,
    margin: Fx,
) -> Result<(), String> {
    if m.count > 2 {
        return Err(format!("{} points", m.count));
    }
    if m.count == 0 {
        return Ok(());
    }
    let len2 = m.normal.length_squared();
    if (len2 - Fx::ONE).abs() > Fx::from_ratio(1, 100_000_000) {
        return Err(format!("normal {:?} is not unit (|n|² = {len2})", m.normal));
    }
    let deepest = -(sa.bounding_radius() + sb.bounding_radius()) * Fx::TWO;
    for p in m.points() {
        if p.separation > margin || p.separation < deepest {
            return Err(format!(
                "separation {} outside [{deepest}, {margin}]",
                p.separation
            ));
        }
        for (s, x) in [(sa, xa), (sb, xb)] {
            // The point is midway between the surfaces: within |separation| of each (plus
            // rounding) beyond the bounding circle. The rounding grows with the pair's size:
            // the point is placed from one shape along a normal whose length is 1 only to
            // ~5·10⁻⁹ (the unit check above), so its distance from the other centre, up to
            // R_A + R_B away, carries (R_A + R_B)·5·10⁻⁹ (crash `fce779bf…`: a disk of
            // radius 512, the point 1.4·10⁻⁷ beyond a 64-ulp allowance).
            let size = sa.bounding_radius() + sb.bounding_radius();
            let reach = s.bounding_radius()
                + p.separation.abs()
                + Fx::from_bits(64)
                + size * Fx::from_ratio(1, 100_000_000);
            let d = p.point - x.p;
            if d.max_abs() > reach {
                return Err(format!(
                    "point {:?} is outside the reach {reach} of a shape at {:?}",
                    p.point, x.p
                ));
            }
        }
    }
    Ok(())
}

/// What a manifold means, against an independent brute force in f64 (every edge against every
/// vertex; nothing shared with `collide` but the vertex tables): the properties of
/// `tests/manifold_props.rs` (issue 15), with the same tolerances.
#[allow(clippy::float_arithmetic)]
mod truth {
    use crate::collide::{Manifold, Pose};
    use crate::num::{Fx, Scalar};
    use crate::shape::Shape;

    type P = (f64, f64);

    enum Geo {
        Poly { verts: Vec<P>, skin: f64 },
        Disk { c: P, r: f64 },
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

    fn sub(a: P, b: P) -> P {
        (a.0 - b.0, a.1 - b.1)
    }
    fn dot(a: P, b: P) -> f64 {
        a.0 * b.0 + a.1 * b.1
    }
    fn len(a: P) -> f64 {
        dot(a, a).sqrt()
    }
    fn point_segment(p: P, a: P, b: P) -> f64 {
        let ab = sub(b, a);
        let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
        len(sub(p, (a.0 + t * ab.0, a.1 + t * ab.1)))
    }
    fn sat_axis_max(p: &[P], o: &[P]) -> f64 {
        let n = p.len();
        (0..n)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % n]);
                let e = sub(b, a);
                let l = len(e);
                let nrm = (e.1 / l, -e.0 / l);
                o.iter()
                    .map(|v| dot(sub(*v, a), nrm))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }
    fn dist_to_poly(c: P, verts: &[P]) -> f64 {
        let inside = sat_axis_max(verts, &[c]);
        if inside <= 0.0 {
            return inside;
        }
        let n = verts.len();
        (0..n)
            .map(|i| point_segment(c, verts[i], verts[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min)
    }
    /// Signed surface distance, skins included.
    fn signed_distance(a: &Geo, b: &Geo) -> f64 {
        match (a, b) {
            (Geo::Disk { c: ca, r: ra }, Geo::Disk { c: cb, r: rb }) => {
                len(sub(*cb, *ca)) - ra - rb
            }
            (Geo::Poly { verts, skin }, Geo::Disk { c, r })
            | (Geo::Disk { c, r }, Geo::Poly { verts, skin }) => dist_to_poly(*c, verts) - r - skin,
            (
                Geo::Poly {
                    verts: va,
                    skin: sa,
                },
                Geo::Poly {
                    verts: vb,
                    skin: sb,
                },
            ) => {
                let sep = sat_axis_max(va, vb).max(sat_axis_max(vb, va));
                let core = if sep <= 0.0 {
                    sep
                } else {
                    let mut d = f64::INFINITY;
                    for (p, q) in [(va, vb), (vb, va)] {
                        for v in q.iter() {
                            for i in 0..p.len() {
                                d = d.min(point_segment(*v, p[i], p[(i + 1) % p.len()]));
                            }
                        }
                    }
                    d
                };
                core - sa - sb
            }
        }
    }
    fn support_gap(a: &Geo, b: &Geo, n: P) -> f64 {
        let hi = |g: &Geo, u: P| match g {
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
    /// The shortest vertex–vertex (or vertex–disk-centre) distance, and the smaller radius.
    fn conditioning_length(a: &Geo, b: &Geo, small: f64) -> f64 {
        let mut l = small;
        let pts = |g: &Geo| match g {
            Geo::Poly { verts, .. } => verts.clone(),
            Geo::Disk { c, .. } => vec![*c],
        };
        for p in &pts(a) {
            for q in &pts(b) {
                l = l.min(len(sub(*p, *q)));
            }
        }
        l
    }

    pub(super) fn check(
        m: &Manifold<Fx>,
        sa: &Shape<Fx>,
        xa: &Pose<Fx>,
        sb: &Shape<Fx>,
        xb: &Pose<Fx>,
        margin: Fx,
    ) -> Result<(), String> {
        let (ga, gb) = (geo(sa, xa), geo(sb, xb));
        let truth = signed_distance(&ga, &gb);
        let (ra, rb) = (sa.radius().to_f64(), sb.radius().to_f64());
        let (scale, small) = (ra.max(rb), ra.min(rb));
        let tol = 1e-7 * scale + 1e-7;
        let margin = margin.to_f64();
        if truth > margin + tol && !m.is_empty() {
            return Err(format!(
                "surfaces {truth} apart (margin {margin}) but a contact: {m:?}"
            ));
        }
        let Some(deepest) = m.min_separation().map(|s| s.to_f64()) else {
            return Ok(());
        };
        // Normal validity for separated pairs and overlaps up to a tenth of the smaller radius.
        if truth < -0.1 * small {
            return Ok(());
        }
        let tie = (sa.tie_tolerance() + sb.tie_tolerance()).to_f64();
        let floor = 1.0 / (1u64 << 20) as f64;
        let t = tol
            + tie
            + if truth.abs() < floor {
                truth.abs()
            } else {
                0.0
            };
        let theta = 4e-9 * scale.max(1.0) / conditioning_length(&ga, &gb, small);
        let along = support_gap(&ga, &gb, (m.normal.x.to_f64(), m.normal.y.to_f64()));
        if (deepest - truth).abs() > t {
            return Err(format!(
                "deepest separation {deepest}, signed distance {truth}: {m:?}"
            ));
        }
        if (along - deepest).abs() > t + 2.0 * scale * theta {
            return Err(format!(
                "support gap along the normal {along}, deepest separation {deepest} (truth {truth}): {m:?}"
            ));
        }
        Ok(())
    }
}
