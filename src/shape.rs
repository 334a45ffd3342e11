//! Shapes: the regular N-gon (3 ≤ N ≤ 64) and the disk, with their precomputed vertex and
//! outward-normal tables, area, inradius and moment of inertia. A shape is geometry in its own
//! frame only; it knows nothing of bodies, poses or materials.
//!
//! A polygon's vertex `k` sits at angle `-90° + (2k - 1)·180°/N` and its face `k` runs from
//! vertex `k` to vertex `k + 1` (counter-clockwise) with outward normal at `-90° + k·360°/N`,
//! so face 0 is flat at the bottom in the body's rest orientation. Tables come from the
//! integer trigonometry in [`crate::num::trig`], identical on every platform.
//!
//! A polygon may carry a *skin*: a rounding radius around its core, as Box2D 2.x gives every
//! polygon (`b2_polygonRadius = 2·b2_linearSlop`). Collision treats the polygon as its core
//! inflated by the skin; area and inertia are those of the core N-gon, as in Box2D.

use crate::num::{Rot, Scalar, Vec2};
use core::fmt;

/// Fewest polygon sides.
pub const MIN_POLYGON_SIDES: u32 = 3;
/// Most polygon sides. 64 keeps the vertex table small, keeps the support search (octant start
/// plus hill climbing) a handful of steps, and is far beyond the paper's 20; a 64-gon differs
/// from its circumscribed disk by 0.12 % in radius.
pub const MAX_POLYGON_SIDES: u32 = 64;
/// Smallest allowed radius: 2⁻¹⁰. Below it Q32.32 resolves a vertex to worse than 1 part in
/// 4 × 10⁶ of the radius.
pub const MIN_RADIUS_LOG2: i32 = -10;
/// Largest allowed radius: 2¹⁰ (see the number contract in ARCHITECTURE.md).
pub const MAX_RADIUS_LOG2: i32 = 10;

/// What a shape is.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ShapeKind {
    /// A regular polygon with this many sides.
    Polygon(u8),
    /// A disk.
    Disk,
}

impl ShapeKind {
    /// The number of sides of a polygon; `None` for a disk.
    pub fn sides(self) -> Option<u8> {
        match self {
            ShapeKind::Polygon(n) => Some(n),
            ShapeKind::Disk => None,
        }
    }
}

impl fmt::Display for ShapeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShapeKind::Polygon(n) => write!(f, "{n}-gon"),
            ShapeKind::Disk => write!(f, "disk"),
        }
    }
}

/// A shape that cannot be built, with what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeError {
    TooFewSides(u32),
    TooManySides(u32),
    RadiusOutOfRange(f64),
    SkinOutOfRange { skin: f64, radius: f64 },
}

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShapeError::TooFewSides(n) => write!(
                f,
                "a polygon needs at least {MIN_POLYGON_SIDES} sides, got {n} (allowed: {MIN_POLYGON_SIDES}..={MAX_POLYGON_SIDES}, or a disk)"
            ),
            ShapeError::TooManySides(n) => write!(
                f,
                "a polygon may have at most {MAX_POLYGON_SIDES} sides, got {n} (allowed: {MIN_POLYGON_SIDES}..={MAX_POLYGON_SIDES}; use a disk for the round limit)"
            ),
            ShapeError::RadiusOutOfRange(r) => write!(
                f,
                "radius {r} is out of range (allowed: 2^{MIN_RADIUS_LOG2} = {} to 2^{MAX_RADIUS_LOG2} = {})",
                min_radius_f64(),
                max_radius_f64()
            ),
            ShapeError::SkinOutOfRange { skin, radius } => write!(
                f,
                "polygon skin {skin} is out of range for radius {radius} (allowed: 0 to radius/4)"
            ),
        }
    }
}

impl std::error::Error for ShapeError {}

fn min_radius_f64() -> f64 {
    2f64.powi(MIN_RADIUS_LOG2)
}
fn max_radius_f64() -> f64 {
    2f64.powi(MAX_RADIUS_LOG2)
}

/// A regular polygon or a disk, with everything collision and dynamics need precomputed.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape<S> {
    kind: ShapeKind,
    radius: S,
    skin: S,
    inradius: S,
    half_side: S,
    vertices: Vec<Vec2<S>>,
    normals: Vec<Vec2<S>>,
    area: S,
    unit_inertia: S,
    tie_tolerance: S,
    /// For each octant of directions, the vertex to start a support search from.
    octant_vertex: [u8; 8],
    /// For each octant of directions, the face whose normal to start an alignment search from.
    octant_face: [u8; 8],
}

impl<S: Scalar> Shape<S> {
    /// A regular polygon with `sides` sides and circumradius `radius`, inflated by `skin`.
    pub fn polygon(sides: u32, radius: S, skin: S) -> Result<Self, ShapeError> {
        if sides < MIN_POLYGON_SIDES {
            return Err(ShapeError::TooFewSides(sides));
        }
        if sides > MAX_POLYGON_SIDES {
            return Err(ShapeError::TooManySides(sides));
        }
        check_radius(radius)?;
        if skin < S::ZERO || skin > radius * S::QUARTER {
            return Err(ShapeError::SkinOutOfRange {
                skin: skin.to_f64(),
                radius: radius.to_f64(),
            });
        }
        let n = sides as i64;
        let unit = |num: i64, den: i64| Rot::<S>::from_turns(num, den).x_axis();
        let vertices: Vec<Vec2<S>> = (0..n)
            .map(|k| unit(4 * k - 2 - n, 4 * n).scale(radius))
            .collect();
        let normals: Vec<Vec2<S>> = (0..n).map(|k| unit(4 * k - n, 4 * n)).collect();
        let half = Rot::<S>::from_turns(1, 2 * n); // angle π/N
        let inradius = radius * half.c;
        let half_side = radius * half.s;
        let full = Rot::<S>::from_turns(1, n); // angle 2π/N
        let area = S::from_int(sides as i32) * inradius * half_side;
        // I/m of a regular N-gon about its centre: r²(2 + cos 2π/N)/6 (sum over its N
        // isosceles triangles of (m/6)(|a|² + |b|² + a·b)).
        let unit_inertia = radius * radius * (S::TWO + full.c) * S::from_ratio(1, 6);
        let octant_vertex = octant_table(&vertices);
        let octant_face = octant_table(&normals);
        Ok(Shape {
            kind: ShapeKind::Polygon(sides as u8),
            radius,
            skin,
            inradius,
            half_side,
            vertices,
            normals,
            area,
            unit_inertia,
            tie_tolerance: radius * S::from_ratio(1, 4096),
            octant_vertex,
            octant_face,
        })
    }

    /// A disk of the given radius.
    pub fn disk(radius: S) -> Result<Self, ShapeError> {
        check_radius(radius)?;
        Ok(Shape {
            kind: ShapeKind::Disk,
            radius,
            skin: S::ZERO,
            inradius: radius,
            half_side: S::ZERO,
            vertices: Vec::new(),
            normals: Vec::new(),
            area: S::PI * radius * radius,
            unit_inertia: radius * radius * S::HALF,
            tie_tolerance: radius * S::from_ratio(1, 4096),
            octant_vertex: [0; 8],
            octant_face: [0; 8],
        })
    }

    /// Build from a kind (disks ignore `skin`).
    pub fn from_kind(kind: ShapeKind, radius: S, skin: S) -> Result<Self, ShapeError> {
        match kind {
            ShapeKind::Polygon(n) => Self::polygon(n as u32, radius, skin),
            ShapeKind::Disk => Self::disk(radius),
        }
    }

    pub fn kind(&self) -> ShapeKind {
        self.kind
    }
    pub fn is_disk(&self) -> bool {
        self.kind == ShapeKind::Disk
    }
    /// Number of sides (0 for a disk).
    pub fn sides(&self) -> usize {
        self.vertices.len()
    }
    /// Circumradius of the core (the disk radius for a disk).
    pub fn radius(&self) -> S {
        self.radius
    }
    /// Rounding radius around the core (zero for disks).
    pub fn skin(&self) -> S {
        self.skin
    }
    /// Distance from the centre to a face of the core (the radius for a disk).
    pub fn inradius(&self) -> S {
        self.inradius
    }
    /// Half the length of a side of the core (zero for a disk).
    pub fn half_side(&self) -> S {
        self.half_side
    }
    /// Radius of a circle about the centre that contains the whole shape, skin included.
    pub fn bounding_radius(&self) -> S {
        self.radius + self.skin
    }
    /// Core vertices in the body frame (empty for a disk).
    pub fn vertices(&self) -> &[Vec2<S>] {
        &self.vertices
    }
    /// Outward unit normals of the faces in the body frame (empty for a disk).
    pub fn normals(&self) -> &[Vec2<S>] {
        &self.normals
    }
    /// Area of the core shape.
    pub fn area(&self) -> S {
        self.area
    }
    /// Moment of inertia per unit mass about the centre.
    pub fn unit_inertia(&self) -> S {
        self.unit_inertia
    }
    /// `radius / 4096`: the size below which two separations count as a tie in the
    /// separating-axis test (Box2D's `0.1·b2_linearSlop` for a unit shape).
    pub fn tie_tolerance(&self) -> S {
        self.tie_tolerance
    }
    /// Mass for a material density.
    pub fn mass(&self, density: S) -> S {
        density * self.area
    }
    /// Moment of inertia about the centre for a material density.
    pub fn inertia(&self, density: S) -> S {
        self.mass(density) * self.unit_inertia
    }

    /// The vertex furthest along `dir` (body frame) and `dot(vertex, dir)`.
    ///
    /// For a regular polygon `dot(v_k, dir)` is a sampled cosine of `k`, so it is unimodal:
    /// start at the vertex tabulated for `dir`'s octant and climb to the local (= global)
    /// maximum. Ties keep the first vertex reached.
    #[inline]
    pub fn support(&self, dir: Vec2<S>) -> (usize, S) {
        climb(
            &self.vertices,
            self.octant_vertex[octant(dir)] as usize,
            dir,
        )
    }

    /// The face whose outward normal is most aligned with `dir` (body frame), and
    /// `dot(normal, dir)`. Same search as [`Shape::support`].
    #[inline]
    pub fn best_face(&self, dir: Vec2<S>) -> (usize, S) {
        climb(&self.normals, self.octant_face[octant(dir)] as usize, dir)
    }
}

fn check_radius<S: Scalar>(radius: S) -> Result<(), ShapeError> {
    let lo = S::from_ratio(1, 1 << -MIN_RADIUS_LOG2);
    let hi = S::from_int(1 << MAX_RADIUS_LOG2);
    if radius < lo || radius > hi {
        return Err(ShapeError::RadiusOutOfRange(radius.to_f64()));
    }
    Ok(())
}

/// The octant (0..8, counter-clockwise from +x) a direction falls in, with no multiplication.
#[inline]
pub(crate) fn octant<S: Scalar>(d: Vec2<S>) -> usize {
    let (x, y) = (d.x, d.y);
    if y >= S::ZERO {
        if x >= S::ZERO {
            if x >= y { 0 } else { 1 }
        } else if y >= -x {
            2
        } else {
            3
        }
    } else if x < S::ZERO {
        if -x >= -y { 4 } else { 5 }
    } else if x <= -y {
        6
    } else {
        7
    }
}

/// For each octant, the table entry most aligned with the octant's middle direction.
fn octant_table<S: Scalar>(table: &[Vec2<S>]) -> [u8; 8] {
    let mut out = [0u8; 8];
    for (o, slot) in out.iter_mut().enumerate() {
        let mid = Rot::<S>::from_turns(2 * o as i64 + 1, 16).x_axis();
        let mut best = 0;
        for k in 1..table.len() {
            if table[k].dot(mid) > table[best].dot(mid) {
                best = k;
            }
        }
        *slot = best as u8;
    }
    out
}

/// Hill-climb `dot(table[k], dir)` from `start` to its maximum over a cyclic table whose
/// values are unimodal in `k`.
#[inline]
fn climb<S: Scalar>(table: &[Vec2<S>], start: usize, dir: Vec2<S>) -> (usize, S) {
    let n = table.len();
    let mut i = start;
    let mut best = table[i].dot(dir);
    let next = if i + 1 == n { 0 } else { i + 1 };
    let vn = table[next].dot(dir);
    if vn > best {
        i = next;
        best = vn;
        loop {
            let j = if i + 1 == n { 0 } else { i + 1 };
            let v = table[j].dot(dir);
            if v > best {
                i = j;
                best = v;
            } else {
                return (i, best);
            }
        }
    }
    loop {
        let j = if i == 0 { n - 1 } else { i - 1 };
        let v = table[j].dot(dir);
        if v > best {
            i = j;
            best = v;
        } else {
            return (i, best);
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_arithmetic)]
mod tests {
    use super::*;
    use crate::num::Fx;
    use core::f64::consts::PI;

    fn fx(x: f64) -> Fx {
        Fx::from_f64(x)
    }

    #[test]
    fn sides_cap_is_enforced_at_both_ends() {
        assert_eq!(
            Shape::<Fx>::polygon(2, Fx::ONE, Fx::ZERO),
            Err(ShapeError::TooFewSides(2))
        );
        assert!(Shape::<Fx>::polygon(3, Fx::ONE, Fx::ZERO).is_ok());
        assert!(Shape::<Fx>::polygon(64, Fx::ONE, Fx::ZERO).is_ok());
        assert_eq!(
            Shape::<Fx>::polygon(65, Fx::ONE, Fx::ZERO),
            Err(ShapeError::TooManySides(65))
        );
        let msg = ShapeError::TooFewSides(2).to_string();
        assert!(
            msg.contains("at least 3") && msg.contains("3..=64"),
            "{msg}"
        );
    }

    #[test]
    fn radius_and_skin_are_range_checked() {
        assert!(matches!(
            Shape::<Fx>::disk(Fx::ZERO),
            Err(ShapeError::RadiusOutOfRange(_))
        ));
        assert!(matches!(
            Shape::<Fx>::disk(fx(-1.0)),
            Err(ShapeError::RadiusOutOfRange(_))
        ));
        assert!(matches!(
            Shape::<Fx>::disk(fx(2000.0)),
            Err(ShapeError::RadiusOutOfRange(_))
        ));
        assert!(Shape::<Fx>::disk(fx(1024.0)).is_ok());
        assert!(Shape::<Fx>::disk(fx(1.0 / 1024.0)).is_ok());
        assert!(matches!(
            Shape::<Fx>::polygon(5, Fx::ONE, fx(0.3)),
            Err(ShapeError::SkinOutOfRange { .. })
        ));
        assert!(matches!(
            Shape::<Fx>::polygon(5, Fx::ONE, fx(-0.01)),
            Err(ShapeError::SkinOutOfRange { .. })
        ));
        assert!(
            ShapeError::RadiusOutOfRange(0.0)
                .to_string()
                .contains("allowed")
        );
    }

    #[test]
    fn area_and_inertia_match_closed_forms() {
        for n in 3..=64u32 {
            for r in [0.25, 1.0, 3.0] {
                let s = Shape::<Fx>::polygon(n, fx(r), Fx::ZERO).unwrap();
                let a = 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin();
                let i = r * r * (2.0 + (2.0 * PI / n as f64).cos()) / 6.0;
                assert!(
                    (s.area().to_f64() - a).abs() < 1e-8 * n as f64,
                    "area n={n} r={r}"
                );
                assert!(
                    (s.unit_inertia().to_f64() - i).abs() < 1e-8,
                    "inertia n={n} r={r}"
                );
                assert!((s.inradius().to_f64() - r * (PI / n as f64).cos()).abs() < 1e-9);
                let f = Shape::<f64>::polygon(n, r, 0.0).unwrap();
                assert!((f.area() - a).abs() < 1e-13 * n as f64);
                assert!((f.unit_inertia() - i).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn polygons_approach_the_disk_as_sides_grow() {
        let disk = Shape::<f64>::disk(1.0).unwrap();
        let mut prev_gap = f64::INFINITY;
        for n in [3, 4, 6, 8, 12, 16, 20, 32, 48, 64] {
            let p = Shape::<f64>::polygon(n, 1.0, 0.0).unwrap();
            let gap = disk.area() - p.area();
            assert!(gap > 0.0 && gap < prev_gap, "area gap must shrink, n={n}");
            prev_gap = gap;
            // Inertia per unit mass approaches r²/2 from below.
            assert!(p.unit_inertia() < disk.unit_inertia());
        }
        let p64 = Shape::<f64>::polygon(64, 1.0, 0.0).unwrap();
        assert!((p64.area() / disk.area() - 1.0).abs() < 2e-3);
        assert!((p64.unit_inertia() / disk.unit_inertia() - 1.0).abs() < 2e-3);
    }

    #[test]
    fn unit_disk_with_density_one_over_pi_has_unit_mass() {
        let d = Shape::<Fx>::disk(Fx::ONE).unwrap();
        let density = Fx::ONE / Fx::PI;
        assert!((d.mass(density).to_f64() - 1.0).abs() < 1e-9);
        assert!((d.inertia(density).to_f64() - 0.5).abs() < 1e-9);
        let d = Shape::<f64>::disk(1.0).unwrap();
        assert!((d.mass(1.0 / PI) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn tables_are_unit_outward_and_counter_clockwise() {
        for n in 3..=64u32 {
            let s = Shape::<Fx>::polygon(n, Fx::ONE, Fx::ZERO).unwrap();
            let (v, nr) = (s.vertices(), s.normals());
            for k in 0..n as usize {
                let a = v[k];
                let b = v[(k + 1) % n as usize];
                let e = b - a;
                // The normal is perpendicular to its face and points outwards.
                assert!(e.dot(nr[k]).abs().to_f64() < 1e-8);
                assert!(
                    e.cross(nr[k]) < Fx::ZERO,
                    "normal must be to the right of a CCW edge"
                );
                assert!((nr[k].length_squared().to_f64() - 1.0).abs() < 1e-8);
                assert!((a.dot(nr[k]) - s.inradius()).abs().to_f64() < 1e-8);
            }
            // Face 0 is the flat bottom.
            assert!((nr[0].y.to_f64() + 1.0).abs() < 1e-9 && nr[0].x.abs().to_f64() < 1e-9);
        }
    }

    #[test]
    fn support_and_best_face_agree_with_brute_force() {
        for n in [3u32, 4, 5, 7, 14, 20, 64] {
            let s = Shape::<Fx>::polygon(n, Fx::ONE, Fx::ZERO).unwrap();
            for i in 0..720 {
                let d = Rot::<Fx>::from_turns(i, 720).x_axis().scale(fx(0.7));
                let (_, sv) = s.support(d);
                let bv = s.vertices().iter().map(|v| v.dot(d)).max().unwrap();
                assert_eq!(sv, bv, "support n={n} i={i}");
                let (_, fv) = s.best_face(d);
                let bf = s.normals().iter().map(|v| v.dot(d)).max().unwrap();
                assert_eq!(fv, bf, "face n={n} i={i}");
            }
        }
    }
}
