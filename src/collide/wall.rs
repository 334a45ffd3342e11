//! Shape–wall manifolds: a polygon or disk against a half-plane of the box (floor, left wall,
//! right wall). Nothing tunnels through a half-plane: a shape on the wrong side is reported as
//! deeply penetrating, never as separated.

use super::{FeatureId, Manifold, ManifoldPoint, Pose};
use crate::num::{Scalar, Vec2};
use crate::shape::Shape;

/// The solid region `dot(x − point, normal) ≤ 0`; `normal` is the unit inward normal of the
/// box (pointing into the space the particles live in). `skin` rounds the wall like a Box2D
/// polygon's radius.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct HalfPlane<S> {
    pub point: Vec2<S>,
    pub normal: Vec2<S>,
    pub skin: S,
}

/// The manifold of shape `a` (A) against the wall (B): normal from the shape into the wall
/// (`-wall.normal`). A polygon reports the two ends of its face most anti-parallel to the wall
/// normal that lie within the margin (ids = vertex index); a disk reports one point.
pub fn collide<S: Scalar>(
    a: &Shape<S>,
    xa: &Pose<S>,
    wall: &HalfPlane<S>,
    margin: S,
) -> Manifold<S> {
    let m = wall.normal;
    let height = (xa.p - wall.point).dot(m); // of the centre above the wall plane
    let mut out = Manifold::empty();
    if height - a.bounding_radius() - wall.skin > margin {
        return out;
    }
    out.normal = -m;
    if a.is_disk() {
        let separation = height - a.radius() - wall.skin;
        let point = xa.p - m.scale(a.radius() + separation * S::HALF);
        out.push(ManifoldPoint {
            point,
            separation,
            id: FeatureId::SINGLE,
        });
        return out;
    }
    let (f, _) = a.best_face(xa.q.apply_inv(-m));
    let f2 = if f + 1 == a.sides() { 0 } else { f + 1 };
    for vi in [f, f2] {
        let v = xa.q.apply(a.vertices()[vi]); // relative to the centre
        let separation = height + v.dot(m) - a.skin() - wall.skin;
        if separation <= margin {
            let point = xa.p + v - m.scale(a.skin() + separation * S::HALF);
            out.push(ManifoldPoint {
                point,
                separation,
                id: FeatureId::vertex(false, vi),
            });
        }
    }
    out
}
