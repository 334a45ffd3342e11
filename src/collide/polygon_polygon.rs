//! Polygon–polygon manifolds: separating-axis test over both polygons' face normals, then a
//! reference face, an incident face, and clipping to at most two points.

use super::polygon_disk::polygon_circle;
use super::{FeatureId, Manifold, ManifoldPoint, Pose, bounding_circles_apart};
use crate::num::{Rot, Scalar, Vec2};
use crate::shape::Shape;

/// The manifold of polygons `a` and `b` (normal from A to B). Callers go through
/// [`super::collide`], which fixes the argument order canonically.
///
/// Algorithm (Box2D 2.x `b2CollidePolygons`, after Ericson, *Real-Time Collision Detection*
/// §5.2.1 and Catto, "Contact Manifolds", GDC 2007), specialised to regular polygons:
///
/// ```text
/// d_A   = centre of B in A's frame,  q_AB = rotation of B in A's frame
/// s_A   = max over faces k of A of  n_k·d_A − inradius_A − h_B(−n_k)      (h = support)
/// s_B   = the same with the roles swapped
/// if max(s_A, s_B) > skins + margin: no contact
/// reference = A unless s_B > s_A + tol   (tol = (r_A + r_B)/4096, Box2D's 0.1·slop)
/// incident face = face of the other polygon most anti-parallel to the reference normal
/// clip the incident edge to the reference face's side planes  t·x ∈ [−h, h]
/// keep clipped points whose separation (n·x − inradius − skins) ≤ margin
/// exact = the face's axis is within tol of the largest separation and clipping kept its
///         deepest incident vertex (lost ≤ tol): return the preferred face, else the other
/// otherwise (a corner: the deepest part of the incident edge lies beyond a face end)
///   apart (sat > 0):  the closest features are two vertices: the smallest true distance of
///                     the incident vertices to the other polygon (or of the inexact face's
///                     clipped points), never below sat, the first kept unless a later
///                     one is nearer by tol/16; two vertices closer than 2⁻²⁰, or
///                     coincident, have no direction: the separating axis instead (`corner`)
///   touching/overlapping: the deepest incident vertex along the separating axis (no
///                     hysteresis): depth = the penetration depth (`axis_vertex`)
/// ```
///
/// Regular polygons make two steps cheap. The support `h_B(u)` is found by starting at the
/// vertex tabulated for `u`'s octant and hill-climbing (unimodal). And since every face of a
/// regular polygon is at the same distance `inradius` from its centre, `s_k ≤ n_k·d −
/// inradius_A − inradius_B`: the search starts at the face most aligned with `d` and walks
/// outwards only while that bound can still beat the best separation found, which is exact
/// (it returns the brute-force maximum) and usually visits one to three faces.
pub fn collide<S: Scalar>(
    a: &Shape<S>,
    xa: &Pose<S>,
    b: &Shape<S>,
    xb: &Pose<S>,
    margin: S,
) -> Manifold<S> {
    let d = xb.p - xa.p;
    let skins = a.skin() + b.skin();
    let reach = a.bounding_radius() + b.bounding_radius() + margin;
    if bounding_circles_apart(d, reach) {
        return Manifold::empty();
    }
    let d_a = xa.q.apply_inv(d); // B's centre in A's frame
    let q_ab = xa.q.inv_mul(xb.q); // B's rotation in A's frame
    let d_b = xb.q.apply_inv(-d); // A's centre in B's frame
    let q_ba = q_ab.inverse();

    let limit = skins + margin;
    let (face_a, sep_a) = max_separation(a, b, d_a, q_ab);
    if sep_a > limit {
        return Manifold::empty();
    }
    let (face_b, sep_b) = max_separation(b, a, d_b, q_ba);
    if sep_b > limit {
        return Manifold::empty();
    }

    // Prefer A's face unless B's is clearly better (hysteresis keeps the reference stable
    // from step to step). A face's manifold is exact when its axis is a separating axis of
    // the largest separation (within the tie tolerance) and its deepest point is that
    // separation, i.e. the deepest incident vertex survived clipping. It is not when the other
    // shape touches near a corner: clipping then cuts the deepest part of the incident edge
    // away, and the manifold under-reports the overlap (or over-reports the gap).
    let tol = a.tie_tolerance() + b.tie_tolerance();
    let prefer_b = sep_b > sep_a + tol;
    let sat = sep_a.max(sep_b);
    // A reference-face routine run on A's face, or on B's (in B's frame, then the normal
    // turned to point A → B).
    let on_face = |use_b: bool, routine: ReferenceRoutine<S>| {
        if use_b {
            routine(b, face_b, a, d_b, q_ba, xb, margin, false).map(|mut m| {
                m.normal = -m.normal;
                m
            })
        } else {
            routine(a, face_a, b, d_a, q_ab, xa, margin, true)
        }
    };
    let via = |use_b: bool| -> Option<(Manifold<S>, S)> {
        let m = on_face(use_b, clip)?;
        // How much shallower the manifold is than its axis's separation (0 when the deepest
        // incident vertex survived clipping).
        let lost = m.min_separation()? - ((if use_b { sep_b } else { sep_a }) - skins);
        Some((m, lost))
    };
    let on_sat_axis = |use_b: bool| (if use_b { sep_b } else { sep_a }) >= sat - tol;
    let first = via(prefer_b);
    if let Some((m, lost)) = first {
        if lost <= tol {
            return m;
        }
    }
    let second = via(!prefer_b);
    if let Some((m, lost)) = second {
        if lost <= tol && on_sat_axis(!prefer_b) {
            return m;
        }
    }
    let nearest = |use_b: bool| {
        on_face(use_b, |r, k, i, d, q, x, margin, ref_is_a| {
            Some(nearest_incident_vertex(r, k, i, d, q, x, margin, ref_is_a))
        })
        .unwrap_or_else(Manifold::empty)
    };
    // The separating axis itself, without the hysteresis: within the tie tolerance the other
    // face's axis can be one along which the shapes only overlap in projection.
    let axis = || {
        on_face(sep_b > sep_a, |r, k, i, d, q, x, margin, ref_is_a| {
            Some(axis_vertex(r, k, i, d, q, x, margin, ref_is_a))
        })
        .unwrap_or_else(Manifold::empty)
    };
    if sat > S::ZERO {
        return corner(
            [first, second.filter(|_| on_sat_axis(!prefer_b))],
            [nearest(prefer_b), nearest(!prefer_b)],
            axis,
            sat - skins,
            skins,
            tol * S::from_ratio(1, 16),
        );
    }
    // Touching or overlapping near a corner. Empty only when the deepest vertex lies a few
    // ulps beyond a margin of 0: the shapes then touch within rounding, and any face manifold
    // left would carry a normal along which they overlap.
    axis()
}

/// The shape every reference-face routine has (`clip`, `nearest_incident_vertex`,
/// `axis_vertex`): reference polygon, its face, the other polygon, that polygon's centre and
/// rotation in the reference frame, the reference pose, the margin, whether the reference is A.
type ReferenceRoutine<S> =
    fn(&Shape<S>, usize, &Shape<S>, Vec2<S>, Rot<S>, &Pose<S>, S, bool) -> Option<Manifold<S>>;

/// Below this distance between two vertices the direction from one to the other is left to
/// rounding (in `Fx`, vertex positions carry ~10⁻⁹ of error), and the separating axis is the
/// normal instead.
fn vertex_direction_floor<S: Scalar>() -> S {
    S::from_ratio(1, 1 << 20)
}

/// The manifold of two polygons that are apart (or just touching) with no exact face
/// manifold: the closest features are two vertices (a vertex facing a face would have given an
/// exact face manifold). The truth is then the distance between the two vertices, along the
/// line joining them: the candidates are each shape's incident vertices against the other
/// polygon (`nearest`, true distances) and the inexact face manifolds on the separating axis
/// (whose clipped points are on the incident edge, so their separations are true distances of
/// those points, never below the closest distance); the smallest wins, and none may be deeper
/// than the separating axis's separation `lower_bound` (a lower bound of the distance); a later
/// candidate replaces an earlier one only when nearer by `keep`. When the two vertices
/// are closer than [`vertex_direction_floor`] (or coincide, in `Fx`), the direction between
/// them is rounding noise: `axis` gives the deepest incident vertex along the separating axis.
///
/// Found against a brute-force distance in 50-digit arithmetic (issue 15): a hexagon's corner
/// 4.8·10⁻³ from a 12-gon's was reported 5.5·10⁻³ away with a normal 23° off, and an exact
/// tip-on-tip touch in `Fx` got a normal along which the shapes overlap by 0.07–0.55 r, or no
/// contact at all.
fn corner<S: Scalar>(
    faces: [Option<(Manifold<S>, S)>; 2],
    nearest: [Manifold<S>; 2],
    axis: impl FnOnce() -> Manifold<S>,
    lower_bound: S,
    skins: S,
    keep: S,
) -> Manifold<S> {
    let mut best: Option<(Manifold<S>, S)> = None;
    let floor = vertex_direction_floor::<S>();
    let mut consider = |m: Manifold<S>| {
        if let Some(s) = m.min_separation() {
            // Deeper than the separating axis allows: a vertex of one shape inside the other
            // along a face that is not a separating axis (the shapes touch elsewhere).
            if s < lower_bound - floor {
                return;
            }
            // A later candidate must be nearer by `keep`: two candidates are often one vertex
            // pair seen from either shape (tip on tip), equal up to rounding, and a choice
            // made by the last ulp would flip the feature id, and drop the warm start, from
            // step to step (the soft step's triangle pile rocked for 30 000 steps).
            if best.is_none_or(|(_, b)| s < b - keep) {
                best = Some((m, s));
            }
        }
    };
    // The face manifolds first: on a tie they are kept (two points, not one).
    faces.into_iter().flatten().for_each(|(m, _)| consider(m));
    nearest.into_iter().for_each(&mut consider);
    match best {
        Some((m, s)) if m.count > 1 || s + skins >= floor => m,
        // The two vertices closer than the floor: their direction is noise.
        Some((b, _)) => {
            let m = axis();
            if m.is_empty() { b } else { m }
        }
        // Coincident vertices (no direction at all), or the separating axis within the floor:
        // the vertices are then within twice the floor (every polygon's corner normal cone is
        // narrower than 120°, so the axis is within 60° of the vertex-to-vertex line).
        None if lower_bound + skins < floor => axis(),
        // Every vertex beyond the margin.
        None => Manifold::empty(),
    }
}

/// The face `k` of `p` maximising the separation of `o` along `n_k`, and that separation
/// (between cores, skins not subtracted). `d` and `q` are `o`'s centre and rotation in `p`'s
/// frame. See [`collide`] for the bound that makes the search short.
pub fn max_separation<S: Scalar>(p: &Shape<S>, o: &Shape<S>, d: Vec2<S>, q: Rot<S>) -> (usize, S) {
    let normals = p.normals();
    let n = normals.len();
    let base = p.inradius();
    let eval = |k: usize| {
        let nk = normals[k];
        let (_, h) = o.support(q.apply_inv(-nk));
        nk.dot(d) - base - h
    };
    // Upper bound of a face's separation: h_o(u) ≥ inradius_o for every unit u. A small slack
    // covers the rounding of |u| ≠ 1 so no face that could win is ever skipped.
    let floor_o = base + o.inradius() - o.tie_tolerance();
    let (k0, _) = p.best_face(d);
    let mut best_k = k0;
    let mut best = eval(k0);
    let half = n / 2 + 1;
    for forward in [true, false] {
        let mut k = k0;
        for _ in 0..half {
            // The neighbouring face, wrapping without a division.
            k = match (forward, k) {
                (true, k) if k + 1 == n => 0,
                (true, k) => k + 1,
                (false, 0) => n - 1,
                (false, k) => k - 1,
            };
            if normals[k].dot(d) - floor_o <= best {
                break;
            }
            let s = eval(k);
            if s > best {
                best = s;
                best_k = k;
            }
        }
    }
    (best_k, best)
}

/// Clip the incident face of `inc` against face `k` of `reference`, in the reference frame
/// (`d`, `q`: incident centre and rotation there), and return the world manifold with the
/// normal along the reference face normal, or `None` when the incident edge lies wholly beyond
/// an end of the reference face. `ref_is_a` says which of the caller's shapes the reference
/// is, for the feature ids.
#[allow(clippy::too_many_arguments)]
fn clip<S: Scalar>(
    reference: &Shape<S>,
    k: usize,
    inc: &Shape<S>,
    d: Vec2<S>,
    q: Rot<S>,
    x_ref: &Pose<S>,
    margin: S,
    ref_is_a: bool,
) -> Option<Manifold<S>> {
    let n = reference.normals()[k];
    let t = n.perp(); // along the face, from vertex k to vertex k+1
    let (f, edge) = incident_edge(reference, k, inc, d, q);
    let mut seg = edge.map(|(u, w, _)| (u, w));
    let h = reference.half_side();
    // Side plane at vertex k: u ≥ −h; side plane at vertex k+1: u ≤ h.
    if !clip_to_plane(&mut seg, -h, false) || !clip_to_plane(&mut seg, h, true) {
        return None;
    }
    // The incident edge runs against the reference tangent, so entry 1 is the end further
    // back along the reference face (end 0 in its order) and entry 0 the end further on;
    // along A's tangent the order is the same if the reference is A, reversed if it is B.
    let (fa, fb) = if ref_is_a { (k, f) } else { (f, k) };
    let mut m = Manifold::empty();
    m.normal = x_ref.q.apply(n);
    for (entry, (u, w)) in seg.into_iter().enumerate() {
        let end_ref = 1 - entry as u16;
        let end_a = if ref_is_a { end_ref } else { 1 - end_ref };
        push_point(
            &mut m,
            reference,
            inc,
            t,
            n,
            u,
            w,
            FeatureId::faces(fa, fb, end_a),
            x_ref,
            margin,
        );
    }
    Some(m)
}

/// The incident face of `inc` for face `k` of `reference` (the face of `inc` most
/// anti-parallel to it) and its two ends in the reference face's (tangent, normal)
/// coordinates, with the incident vertex indices.
fn incident_edge<S: Scalar>(
    reference: &Shape<S>,
    k: usize,
    inc: &Shape<S>,
    d: Vec2<S>,
    q: Rot<S>,
) -> (usize, [(S, S, usize); 2]) {
    let n = reference.normals()[k];
    let t = n.perp();
    let (f, _) = inc.best_face(q.apply_inv(-n));
    let f2 = if f + 1 == inc.sides() { 0 } else { f + 1 };
    let v1 = d + q.apply(inc.vertices()[f]);
    let v2 = d + q.apply(inc.vertices()[f2]);
    (f, [(t.dot(v1), n.dot(v1), f), (t.dot(v2), n.dot(v2), f2)])
}

/// The fallback when no face clips: each end of the incident edge against the reference
/// polygon, keeping the nearer. A rounded polygon's vertex is a circle of the skin's radius,
/// so this is the polygon–circle routine: nearest face or vertex, true distance, point midway
/// between the surfaces. Nothing is reported if neither end is within the margin. The point is
/// named by the incident vertex.
#[allow(clippy::too_many_arguments)]
fn nearest_incident_vertex<S: Scalar>(
    reference: &Shape<S>,
    k: usize,
    inc: &Shape<S>,
    d: Vec2<S>,
    q: Rot<S>,
    x_ref: &Pose<S>,
    margin: S,
    ref_is_a: bool,
) -> Manifold<S> {
    let mut best: Option<(Vec2<S>, S, Vec2<S>, FeatureId)> = None;
    for (_, _, vi) in incident_edge(reference, k, inc, d, q).1 {
        let v = d + q.apply(inc.vertices()[vi]);
        if let Some((normal, separation, local)) = polygon_circle(reference, v, inc.skin(), margin)
        {
            if best.is_none_or(|b| separation < b.1) {
                best = Some((normal, separation, local, FeatureId::vertex(ref_is_a, vi)));
            }
        }
    }
    let mut m = Manifold::empty();
    if let Some((normal, separation, local, id)) = best {
        m.normal = x_ref.q.apply(normal);
        m.push(ManifoldPoint {
            point: x_ref.apply(local),
            separation,
            id,
        });
    }
    m
}

/// The incident vertex deepest along face `k` of `reference` (the separating axis), as a
/// one-point manifold with the face normal, or empty beyond the margin.
#[allow(clippy::too_many_arguments)]
fn axis_vertex<S: Scalar>(
    reference: &Shape<S>,
    k: usize,
    inc: &Shape<S>,
    d: Vec2<S>,
    q: Rot<S>,
    x_ref: &Pose<S>,
    margin: S,
    ref_is_a: bool,
) -> Manifold<S> {
    let n = reference.normals()[k];
    let [e0, e1] = incident_edge(reference, k, inc, d, q).1;
    let (u, w, vi) = if e1.1 < e0.1 { e1 } else { e0 };
    let mut m = Manifold::empty();
    m.normal = x_ref.q.apply(n);
    push_point(
        &mut m,
        reference,
        inc,
        n.perp(),
        n,
        u,
        w,
        FeatureId::vertex(ref_is_a, vi),
        x_ref,
        margin,
    );
    m
}

/// Add the point at face coordinates `(u, w)` if its separation is within the margin. The
/// point is placed midway between the reference surface and the incident surface.
#[allow(clippy::too_many_arguments)]
#[inline]
fn push_point<S: Scalar>(
    m: &mut Manifold<S>,
    reference: &Shape<S>,
    inc: &Shape<S>,
    t: Vec2<S>,
    n: Vec2<S>,
    u: S,
    w: S,
    id: FeatureId,
    x_ref: &Pose<S>,
    margin: S,
) {
    let separation = w - reference.inradius() - reference.skin() - inc.skin();
    if separation <= margin {
        let w_mid = (reference.inradius() + reference.skin() + (w - inc.skin())) * S::HALF;
        let local = t.scale(u) + n.scale(w_mid);
        m.push(ManifoldPoint {
            point: x_ref.apply(local),
            separation,
            id,
        });
    }
}

/// One Sutherland–Hodgman step against the side plane `u = bound` (keeping `u ≥ bound`, or
/// `u ≤ bound` when `upper`): an outside end moves to the crossing point, which lies exactly on
/// the plane. Returns `false` when the whole segment is outside.
fn clip_to_plane<S: Scalar>(seg: &mut [(S, S); 2], bound: S, upper: bool) -> bool {
    let dist = |u: S| if upper { bound - u } else { u - bound };
    let d0 = dist(seg[0].0);
    let d1 = dist(seg[1].0);
    let in0 = d0 >= S::ZERO;
    let in1 = d1 >= S::ZERO;
    if in0 && in1 {
        return true;
    }
    if !in0 && !in1 {
        return false;
    }
    // Exactly one end is outside; move it to the crossing point (d0 − d1 ≠ 0 here).
    let lambda = d0.divide(d0 - d1);
    let (w0, w1) = (seg[0].1, seg[1].1);
    let cross = (bound, w0 + (w1 - w0) * lambda);
    if in0 {
        seg[1] = cross;
    } else {
        seg[0] = cross;
    }
    true
}
