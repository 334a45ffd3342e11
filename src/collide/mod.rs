//! Contact manifolds: where two shapes touch, how deep, and which features touch.
//!
//! # What a manifold is
//!
//! A rigid-body solver does not need the whole overlap region of two shapes; it needs a few
//! points at which to push them apart, one direction to push along, and how far apart (or how
//! deep into each other) the surfaces are at each point. That is a *contact manifold*: a unit
//! `normal` pointing from shape A to shape B, and at most two points, each with
//!
//! - `point`: in world coordinates, midway between the two surfaces along the normal;
//! - `separation`: the signed surface distance along the normal (negative = penetration),
//!   skins included;
//! - `id`: which features produced it (a vertex of A or of B), stable from one step to the
//!   next while the same features stay in touch, so the solver can carry the impulse it found
//!   last step to this step (*warm starting*).
//!
//! Points are reported up to a `margin` of positive separation (0 in the paper preset: Box2D
//! 2.x reports only touching points); the solver treats a positive separation as a
//! speculative constraint.
//!
//! # Files
//!
//! - [`polygon_polygon`]: SAT over face normals, reference/incident face, clipping (2 points).
//! - [`polygon_disk`]: nearest face or vertex of the polygon to the disk centre (1 point).
//! - [`disk_disk`]: centre to centre (1 point).
//! - [`wall`]: any shape against a half-plane of the box (floor, left, right walls).
//!
//! # Exactness
//!
//! Every routine works in coordinates relative to one shape's centre and adds that centre back
//! at the end. In `Fx` addition is exact, so translating both shapes by the same fixed-point
//! vector moves every point by exactly that vector and changes no separation bit.
//! `collide(b, a)` is `collide(a, b)` with the normal negated and the feature owners swapped,
//! bit for bit: same-kind pairs are put into a canonical order (by pose) before computing.

pub mod disk_disk;
pub mod polygon_disk;
pub mod polygon_polygon;
pub mod wall;

use crate::num::{Rot, Scalar, Vec2};
use crate::shape::{Shape, ShapeKind};
use core::cmp::Ordering;

pub use wall::HalfPlane;

/// Where a body is: the position of its centre and its rotation.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pose<S> {
    pub p: Vec2<S>,
    pub q: Rot<S>,
}

impl<S: Scalar> Pose<S> {
    pub fn new(p: Vec2<S>, q: Rot<S>) -> Self {
        Pose { p, q }
    }
    /// A body-frame point in world coordinates.
    #[inline]
    pub fn apply(&self, v: Vec2<S>) -> Vec2<S> {
        self.p + self.q.apply(v)
    }
}

/// Which features produced a manifold point.
///
/// A polygon–polygon point from clipping is named by the *pair of faces* in contact (face `fa`
/// of A, face `fb` of B) and by which *end* of the contact segment it is at (0 = the end
/// further back along A's face tangent). Neither depends on which of the two faces is the
/// reference or on whether the point came from an incident vertex or from clipping at a side
/// plane, so the id survives the two things that flip under rounding noise in a resting pile
/// of aligned polygons: the reference role of two parallel faces, and the naming of a point at
/// a face end where vertices of both polygons coincide.
///
/// Points that are not face pairs (polygon–wall contacts, the rare nearest-vertex fallback)
/// are named by a vertex of A or of B; single-point manifolds with a disk have `SINGLE`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct FeatureId(pub u16);

impl FeatureId {
    /// The only point of a one-point manifold.
    pub const SINGLE: FeatureId = FeatureId(0xffff);
    const VERTEX: u16 = 0x8000;
    const OWNER_B: u16 = 0x100;

    /// Vertex `index` of shape A (`owner_b == false`) or of shape B.
    #[inline]
    pub fn vertex(owner_b: bool, index: usize) -> FeatureId {
        FeatureId(Self::VERTEX | if owner_b { Self::OWNER_B } else { 0 } | index as u16)
    }
    /// The point at end `end` (0 or 1, along A's face tangent) of the contact between face
    /// `fa` of A and face `fb` of B.
    #[inline]
    pub fn faces(fa: usize, fb: usize, end: u16) -> FeatureId {
        FeatureId(fa as u16 | (fb as u16) << 6 | end << 12)
    }
    /// The same feature seen with A and B swapped.
    #[inline]
    pub fn swapped(self) -> FeatureId {
        if self == Self::SINGLE {
            self
        } else if self.0 & Self::VERTEX != 0 {
            FeatureId(self.0 ^ Self::OWNER_B)
        } else {
            // Faces swap roles, and B's tangent runs opposite to A's, so the ends swap too.
            let (fa, fb, end) = (self.0 & 0x3f, (self.0 >> 6) & 0x3f, (self.0 >> 12) & 1);
            FeatureId(fb | fa << 6 | (1 - end) << 12)
        }
    }
    /// `Some((owner_is_b, vertex))` for a vertex id.
    pub fn as_vertex(self) -> Option<(bool, usize)> {
        (self != Self::SINGLE && self.0 & Self::VERTEX != 0)
            .then_some((self.0 & Self::OWNER_B != 0, (self.0 & 0xff) as usize))
    }
}

/// One contact point; see the module docs.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct ManifoldPoint<S> {
    pub point: Vec2<S>,
    pub separation: S,
    pub id: FeatureId,
}

/// Up to two contact points sharing a normal from A to B.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct Manifold<S> {
    pub normal: Vec2<S>,
    pub count: usize,
    pub pts: [ManifoldPoint<S>; 2],
}

impl<S: Scalar> Manifold<S> {
    pub fn empty() -> Self {
        Manifold {
            normal: Vec2::ZERO,
            count: 0,
            pts: [ManifoldPoint::default(); 2],
        }
    }
    #[inline]
    pub fn points(&self) -> &[ManifoldPoint<S>] {
        &self.pts[..self.count]
    }
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    #[inline]
    pub(crate) fn push(&mut self, p: ManifoldPoint<S>) {
        self.pts[self.count] = p;
        self.count += 1;
    }
    /// The same contact seen from the other side: normal negated, owners swapped.
    pub fn flipped(mut self) -> Self {
        self.normal = -self.normal;
        for p in &mut self.pts[..self.count] {
            p.id = p.id.swapped();
        }
        self
    }
    /// The most negative separation, if any point.
    pub fn min_separation(&self) -> Option<S> {
        self.points()
            .iter()
            .map(|p| p.separation)
            .reduce(|a, b| a.min(b))
    }
}

/// The contact manifold of two shapes at two poses, normal from A to B, reporting points whose
/// separation is at most `margin`.
///
/// Safe range (see ARCHITECTURE.md): centres within ±2²⁰ of the origin, radii in
/// [2⁻¹⁰, 2¹⁰], margin ≤ the larger radius. Shapes whose bounding circles (plus margin) do not
/// overlap are rejected with comparisons only, before any product of coordinates is formed.
pub fn collide<S: Scalar>(
    a: &Shape<S>,
    xa: &Pose<S>,
    b: &Shape<S>,
    xb: &Pose<S>,
    margin: S,
) -> Manifold<S> {
    match (a.kind(), b.kind()) {
        (ShapeKind::Polygon(_), ShapeKind::Disk) => polygon_disk::collide(a, xa, b, xb, margin),
        (ShapeKind::Disk, ShapeKind::Polygon(_)) => {
            polygon_disk::collide(b, xb, a, xa, margin).flipped()
        }
        (ShapeKind::Polygon(_), ShapeKind::Polygon(_)) => {
            if canonical_order(a, xa, b, xb) == Ordering::Greater {
                polygon_polygon::collide(b, xb, a, xa, margin).flipped()
            } else {
                polygon_polygon::collide(a, xa, b, xb, margin)
            }
        }
        (ShapeKind::Disk, ShapeKind::Disk) => {
            if canonical_order(a, xa, b, xb) == Ordering::Greater {
                disk_disk::collide(b, xb, a, xa, margin).flipped()
            } else {
                disk_disk::collide(a, xa, b, xb, margin)
            }
        }
    }
}

/// A total order on (shape, pose) used only to decide which of two same-kind shapes plays
/// "A" inside the routines: lower centre first (y, then x), then rotation, then size. The
/// lower body's face is thus preferred as the reference face, which is also the stable choice
/// in a pile. Translating both shapes preserves the order exactly.
fn canonical_order<S: Scalar>(a: &Shape<S>, xa: &Pose<S>, b: &Shape<S>, xb: &Pose<S>) -> Ordering {
    let key = |s: &Shape<S>, x: &Pose<S>| [x.p.y, x.p.x, x.q.c, x.q.s, s.radius(), s.skin()];
    let (ka, kb) = (key(a, xa), key(b, xb));
    for (u, v) in ka.iter().zip(kb.iter()) {
        match u.partial_cmp(v) {
            Some(Ordering::Equal) | None => continue,
            Some(o) => return o,
        }
    }
    a.kind().cmp(&b.kind())
}

/// Cheap rejection shared by all pair routines: `true` when the bounding circles, grown by the
/// margin, cannot touch. Uses comparisons only until the offset is known to be small, so it
/// cannot overflow for any pair of centres in the safe range.
#[inline]
pub(crate) fn bounding_circles_apart<S: Scalar>(d: Vec2<S>, reach: S) -> bool {
    d.x.abs() > reach || d.y.abs() > reach || d.length_squared() > reach * reach
}
