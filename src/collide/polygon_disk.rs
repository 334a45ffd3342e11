//! Polygon–disk manifolds: one point, from the polygon feature (face or vertex) nearest to the
//! disk centre.

use super::{FeatureId, Manifold, ManifoldPoint, Pose, bounding_circles_apart};
use crate::num::{Scalar, Vec2};
use crate::shape::Shape;

/// The manifold of polygon `p` (A) and disk `c` (B), normal from the polygon to the disk.
///
/// Algorithm (Box2D 2.x `b2CollidePolygonAndCircle`): put the disk centre in the polygon
/// frame; the face of largest separation is the one most aligned with the centre (every face
/// of a regular polygon is at the inradius), found by the octant-started climb. If the centre
/// projects inside that face (or lies inside the polygon), the face normal is the contact
/// normal; otherwise the nearest feature is the face's end vertex on that side, and the normal
/// runs from that vertex to the centre.
pub fn collide<S: Scalar>(
    p: &Shape<S>,
    xp: &Pose<S>,
    c: &Shape<S>,
    xc: &Pose<S>,
    margin: S,
) -> Manifold<S> {
    let d = xc.p - xp.p;
    let reach = p.bounding_radius() + c.radius() + margin;
    if bounding_circles_apart(d, reach) {
        return Manifold::empty();
    }
    let mut m = Manifold::empty();
    if let Some((normal, separation, local)) =
        polygon_circle(p, xp.q.apply_inv(d), c.radius(), margin)
    {
        m.normal = xp.q.apply(normal);
        m.push(ManifoldPoint {
            point: xp.apply(local),
            separation,
            id: FeatureId::SINGLE,
        });
    }
    m
}

/// Polygon `p` against a circle of radius `radius` centred at `centre` (polygon frame):
/// `(normal, separation, point)` in the polygon frame, or `None` beyond the margin. Also used
/// for a rounded polygon's vertex, which is a circle of the skin's radius.
pub(crate) fn polygon_circle<S: Scalar>(
    p: &Shape<S>,
    centre: Vec2<S>,
    radius: S,
    margin: S,
) -> Option<(Vec2<S>, S, Vec2<S>)> {
    let (k, nd) = p.best_face(centre);
    let total = p.skin() + radius;
    let face_sep = nd - p.inradius();
    if face_sep > total + margin {
        return None;
    }
    let n = p.normals()[k];
    let t = n.perp();
    let u = t.dot(centre);
    let h = p.half_side();
    if face_sep <= S::ZERO || (u >= -h && u <= h) {
        // Face region (or centre inside the core): push along the face normal.
        let separation = face_sep - total;
        let w_mid = (p.inradius() + p.skin() + (nd - radius)) * S::HALF;
        return Some((n, separation, t.scale(u) + n.scale(w_mid)));
    }
    // Vertex region: the end of face k nearest to the centre.
    let vi = if u < -h {
        k
    } else if k + 1 == p.sides() {
        0
    } else {
        k + 1
    };
    let v = p.vertices()[vi];
    let e = centre - v;
    let lim = total + margin;
    if e.max_abs() > lim || e.length_squared() > lim * lim {
        return None;
    }
    // e ≠ 0: a centre on a vertex is in the face region. The squared test above is only a
    // cheap filter (small squares lose relative precision in Fx); the margin is decided on the
    // accurate length.
    let (normal, dist) = e.normalize_and_length()?;
    if dist - total > margin {
        return None;
    }
    let along = (p.skin() + dist - radius) * S::HALF;
    Some((normal, dist - total, v + normal.scale(along)))
}
