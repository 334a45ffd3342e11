//! Disk–disk manifolds: one point on the line of centres.

use super::{FeatureId, Manifold, ManifoldPoint, Pose, bounding_circles_apart};
use crate::num::{Scalar, Vec2};
use crate::shape::Shape;

/// The manifold of disks `a` and `b`, normal from A's centre to B's. Coincident centres get
/// the normal +y (any unit vector would do; this one is deterministic).
pub fn collide<S: Scalar>(
    a: &Shape<S>,
    xa: &Pose<S>,
    b: &Shape<S>,
    xb: &Pose<S>,
    margin: S,
) -> Manifold<S> {
    let d = xb.p - xa.p;
    let reach = a.radius() + b.radius() + margin;
    if bounding_circles_apart(d, reach) {
        return Manifold::empty();
    }
    let (normal, dist) = d
        .normalize_and_length()
        .unwrap_or((Vec2::new(S::ZERO, S::ONE), S::ZERO));
    let separation = dist - a.radius() - b.radius();
    if separation > margin {
        return Manifold::empty(); // the squared filter passed on rounding; the length decides
    }
    let mut m = Manifold::empty();
    m.normal = normal;
    let along = a.radius() + separation * S::HALF;
    m.push(ManifoldPoint {
        point: xa.p + normal.scale(along),
        separation,
        id: FeatureId::SINGLE,
    });
    m
}
