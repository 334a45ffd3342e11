//! The contact solver: sequential impulses with warm starting, Coulomb friction and
//! restitution, then position correction — the Box2D 2.x algorithm the paper's numbers come
//! from.
//!
//! # What it does
//!
//! Contacts are constraints on relative velocity. Each step, for every contact point, the
//! solver looks for a normal impulse λₙ ≥ 0 that stops the bodies approaching (or makes them
//! separate at ε times their approach speed, for fast impacts) and a friction impulse
//! |λₜ| ≤ μλₙ that stops them sliding. It cannot solve all contacts of a pile at once; it
//! sweeps over them, solving each in turn with the others' current impulses fixed
//! (Gauss–Seidel), `velocity_iterations` times. Two ideas make that converge in a pile:
//!
//! - **accumulated clamping**: the clamp λₙ ≥ 0 (and the friction cone) applies to the impulse
//!   accumulated over the sweeps, not to each increment, so a later sweep may take back part
//!   of an earlier one;
//! - **warm starting**: the accumulated impulses of last step's points with the same feature
//!   ids are applied before the first sweep, so a resting pile starts near its solution.
//!
//! Velocities are then integrated (symplectic Euler), and the remaining overlap is corrected
//! by moving positions directly (non-linear Gauss–Seidel on the separations, Baumgarte factor
//! 0.2, ignoring `linear_slop` of overlap, at most `max_linear_correction` per sweep), which
//! adds no velocity and so no energy.
//!
//! Sources: E. Catto, "Fast and Simple Physics using Sequential Impulses" and "Iterative
//! Dynamics with Temporal Coherence" (GDC 2006, 2005); Box2D 2.x `b2ContactSolver`
//! (`InitializeVelocityConstraints`, `WarmStart`, `SolveVelocityConstraints` with the
//! two-point block solver, `SolvePositionConstraints`).
//!
//! # Departures from Box2D 2.x (all measured against closed forms in `tests/`)
//!
//! - Points with a positive separation up to the contact margin are *speculative*: they push
//!   only if the bodies would close the gap within the step (target velocity −s/δt), so resting
//!   contacts keep their ids and impulses through jitter without becoming sticky.
//! - The position solver re-evaluates separations from the anchors rotated by each body's
//!   rotation since the start of the step, with the normal fixed (as Box2D v3 does), instead of
//!   re-deriving a manifold from local points; and it uses the normal mass computed at the
//!   pre-step. Both avoid any division or trigonometry in the iteration loop.
//!
//! # Cost
//!
//! Per step and contact point: 2 divisions (effective masses) in the pre-step, one 2×2 inverse
//! per two-point contact; every iteration is `+ - *` and comparisons only.

use crate::config::SolverParams;
use crate::contact::Contact;
use crate::num::{Rot, Scalar, Vec2};

/// The solver's view of the bodies: velocities and inverse masses of the particles, followed by
/// one entry for the box (inverse mass and inertia zero, velocity = the walls' velocity).
pub struct Bodies<'a, S> {
    pub vel: &'a mut [Vec2<S>],
    pub angvel: &'a mut [S],
    pub inv_mass: &'a [S],
    pub inv_inertia: &'a [S],
}

/// Pre-step: anchors, effective masses, restitution targets, block-solver matrices.
/// `centre` holds the bodies' centres at the start of the step (the box's reference point
/// last); on entry each point's `r_a` holds its world position.
pub fn prestep<S: Scalar>(
    contacts: &mut [Contact<S>],
    centre: &[Vec2<S>],
    bodies: &Bodies<S>,
    p: &SolverParams<S>,
    inv_dt: S,
) {
    for c in contacts.iter_mut() {
        let (a, b) = (c.a as usize, c.b as usize);
        let (ma, mb, ia, ib) = (
            bodies.inv_mass[a],
            bodies.inv_mass[b],
            bodies.inv_inertia[a],
            bodies.inv_inertia[b],
        );
        let (va, vb, wa, wb) = (
            bodies.vel[a],
            bodies.vel[b],
            bodies.angvel[a],
            bodies.angvel[b],
        );
        let n = c.normal;
        let t = n.rperp();
        for cp in &mut c.points[..c.count as usize] {
            let point = cp.r_a;
            cp.r_a = point - centre[a];
            cp.r_b = point - centre[b];
            let rna = cp.r_a.cross(n);
            let rnb = cp.r_b.cross(n);
            let kn = ma + mb + ia * rna * rna + ib * rnb * rnb;
            cp.normal_mass = if kn > S::ZERO { kn.recip() } else { S::ZERO };
            let rta = cp.r_a.cross(t);
            let rtb = cp.r_b.cross(t);
            let kt = ma + mb + ia * rta * rta + ib * rtb * rtb;
            cp.tangent_mass = if kt > S::ZERO { kt.recip() } else { S::ZERO };

            let dv = vb + cp.r_b.cross_scalar_left(wb) - va - cp.r_a.cross_scalar_left(wa);
            let v_rel = dv.dot(n);
            let s = cp.separation;
            // Speculative points may approach until they touch at the end of the step.
            let mut bias = if s > S::ZERO { -(s * inv_dt) } else { S::ZERO };
            // Restitution for impacts faster than the threshold that happen within the step.
            if v_rel < -p.restitution_threshold && (s <= S::ZERO || s + v_rel * p.dt < S::ZERO) {
                bias = -(c.restitution * v_rel);
            }
            cp.velocity_bias = bias;
            cp.adjusted_separation = s - (cp.r_b - cp.r_a).dot(n);
        }
        c.solve_count = c.count;
        c.block = false;
        if c.count == 2 && p.block_solver {
            let (p1, p2) = (&c.points[0], &c.points[1]);
            let (rn1a, rn1b) = (p1.r_a.cross(n), p1.r_b.cross(n));
            let (rn2a, rn2b) = (p2.r_a.cross(n), p2.r_b.cross(n));
            let k11 = ma + mb + ia * rn1a * rn1a + ib * rn1b * rn1b;
            let k22 = ma + mb + ia * rn2a * rn2a + ib * rn2b * rn2b;
            let k12 = ma + mb + ia * rn1a * rn2a + ib * rn1b * rn2b;
            let det = k11 * k22 - k12 * k12;
            // Box2D's condition-number guard (k_maxConditionNumber = 1000): two nearly
            // redundant points are solved as one.
            if k11 * k11 < S::from_int(1000) * det {
                let inv = det.recip();
                c.k = [k11, k12, k22];
                c.inv_k = [k22 * inv, -(k12 * inv), -(k12 * inv), k11 * inv];
                c.block = true;
            } else {
                // The second point is dropped from the velocity solve (not from position
                // correction), with its impulses, as in Box2D.
                c.solve_count = 1;
                c.points[1].normal_impulse = S::ZERO;
                c.points[1].tangent_impulse = S::ZERO;
            }
        }
    }
}

/// Apply the accumulated impulses carried over from last step.
pub fn warm_start<S: Scalar>(contacts: &[Contact<S>], bodies: &mut Bodies<S>) {
    for c in contacts {
        let (a, b) = (c.a as usize, c.b as usize);
        let (ma, mb, ia, ib) = (
            bodies.inv_mass[a],
            bodies.inv_mass[b],
            bodies.inv_inertia[a],
            bodies.inv_inertia[b],
        );
        let (mut va, mut vb, mut wa, mut wb) = (
            bodies.vel[a],
            bodies.vel[b],
            bodies.angvel[a],
            bodies.angvel[b],
        );
        let n = c.normal;
        let t = n.rperp();
        for cp in &c.points[..c.solve_count as usize] {
            let impulse = n.scale(cp.normal_impulse) + t.scale(cp.tangent_impulse);
            wa -= ia * cp.r_a.cross(impulse);
            va -= impulse.scale(ma);
            wb += ib * cp.r_b.cross(impulse);
            vb += impulse.scale(mb);
        }
        bodies.vel[a] = va;
        bodies.angvel[a] = wa;
        bodies.vel[b] = vb;
        bodies.angvel[b] = wb;
    }
}

/// One sweep of friction then normal impulses over all contacts.
///
/// Algorithm (Box2D 2.x `SolveVelocityConstraints`), per contact:
///
/// ```text
/// for each point:                         // friction first: non-penetration matters more
///     vt = (vB + ωB×rB − vA − ωA×rA)·t
///     λt' = clamp(λt − mt·vt, −μλn, μλn); apply (λt' − λt)·t; λt = λt'
/// if one point or no block solver:
///     for each point: vn = dv·n;  λn' = max(λn − mn(vn − bias), 0); apply (λn' − λn)·n
/// else (two points, LCP  vn = K λ + b,  λ ≥ 0, vn ≥ 0, λ·vn = 0, by enumeration):
///     b = vn_current − bias − K λ_old
///     try both active (λ = −K⁻¹b), point 1 only, point 2 only, none; take the first valid
/// ```
pub fn solve_velocity<S: Scalar>(contacts: &mut [Contact<S>], bodies: &mut Bodies<S>) {
    for c in contacts.iter_mut() {
        let (a, b) = (c.a as usize, c.b as usize);
        let (ma, mb, ia, ib) = (
            bodies.inv_mass[a],
            bodies.inv_mass[b],
            bodies.inv_inertia[a],
            bodies.inv_inertia[b],
        );
        let (mut va, mut vb, mut wa, mut wb) = (
            bodies.vel[a],
            bodies.vel[b],
            bodies.angvel[a],
            bodies.angvel[b],
        );
        let n = c.normal;
        let t = n.rperp();
        let count = c.solve_count as usize;

        for cp in &mut c.points[..count] {
            let dv = vb + cp.r_b.cross_scalar_left(wb) - va - cp.r_a.cross_scalar_left(wa);
            let vt = dv.dot(t);
            let max_f = c.friction * cp.normal_impulse;
            let new = (cp.tangent_impulse - cp.tangent_mass * vt).clamp(-max_f, max_f);
            let lambda = new - cp.tangent_impulse;
            cp.tangent_impulse = new;
            let imp = t.scale(lambda);
            va -= imp.scale(ma);
            wa -= ia * cp.r_a.cross(imp);
            vb += imp.scale(mb);
            wb += ib * cp.r_b.cross(imp);
        }

        if !c.block {
            for cp in &mut c.points[..count] {
                let dv = vb + cp.r_b.cross_scalar_left(wb) - va - cp.r_a.cross_scalar_left(wa);
                let vn = dv.dot(n);
                let new =
                    (cp.normal_impulse - cp.normal_mass * (vn - cp.velocity_bias)).max(S::ZERO);
                let lambda = new - cp.normal_impulse;
                cp.normal_impulse = new;
                let imp = n.scale(lambda);
                va -= imp.scale(ma);
                wa -= ia * cp.r_a.cross(imp);
                vb += imp.scale(mb);
                wb += ib * cp.r_b.cross(imp);
            }
        } else {
            block_solve(c, &mut va, &mut vb, &mut wa, &mut wb, ma, mb, ia, ib);
        }

        bodies.vel[a] = va;
        bodies.angvel[a] = wa;
        bodies.vel[b] = vb;
        bodies.angvel[b] = wb;
    }
}

/// The two-point normal LCP of Box2D 2.x (see `solve_velocity`). `λ = (λ1, λ2)` are the
/// accumulated normal impulses; the result replaces them.
#[allow(clippy::too_many_arguments)]
#[inline]
fn block_solve<S: Scalar>(
    c: &mut Contact<S>,
    va: &mut Vec2<S>,
    vb: &mut Vec2<S>,
    wa: &mut S,
    wb: &mut S,
    ma: S,
    mb: S,
    ia: S,
    ib: S,
) {
    let n = c.normal;
    let z = S::ZERO;
    let [p1, p2] = &mut c.points;
    let (a1, a2) = (p1.normal_impulse, p2.normal_impulse);
    let dv1 = *vb + p1.r_b.cross_scalar_left(*wb) - *va - p1.r_a.cross_scalar_left(*wa);
    let dv2 = *vb + p2.r_b.cross_scalar_left(*wb) - *va - p2.r_a.cross_scalar_left(*wa);
    let [k11, k12, k22] = c.k;
    let [i11, i12, i21, i22] = c.inv_k;
    // b' = vn − bias − K·a
    let bx = dv1.dot(n) - p1.velocity_bias - (k11 * a1 + k12 * a2);
    let by = dv2.dot(n) - p2.velocity_bias - (k12 * a1 + k22 * a2);

    let (x1, x2) = 'found: {
        // Both points active: x = −K⁻¹ b.
        let x1 = -(i11 * bx + i12 * by);
        let x2 = -(i21 * bx + i22 * by);
        if x1 >= z && x2 >= z {
            break 'found (x1, x2);
        }
        // Point 1 only: x2 = 0, vn1 = 0.
        let x1 = -(p1.normal_mass * bx);
        let vn2 = k12 * x1 + by;
        if x1 >= z && vn2 >= z {
            break 'found (x1, z);
        }
        // Point 2 only: x1 = 0, vn2 = 0.
        let x2 = -(p2.normal_mass * by);
        let vn1 = k12 * x2 + bx;
        if x2 >= z && vn1 >= z {
            break 'found (z, x2);
        }
        // Neither: both separating.
        if bx >= z && by >= z {
            break 'found (z, z);
        }
        // No solution (rare, and harmless per Box2D): keep the impulses.
        (a1, a2)
    };
    let (d1, d2) = (x1 - a1, x2 - a2);
    let i1 = n.scale(d1);
    let i2 = n.scale(d2);
    let total = i1 + i2;
    *va -= total.scale(ma);
    *wa -= ia * (p1.r_a.cross(i1) + p2.r_a.cross(i2));
    *vb += total.scale(mb);
    *wb += ib * (p1.r_b.cross(i1) + p2.r_b.cross(i2));
    p1.normal_impulse = x1;
    p2.normal_impulse = x2;
}

/// One sweep of position correction. `dp`, `dq`: each body's displacement and rotation since
/// the start of the step (the box's last; it never moves here). Returns the smallest
/// separation seen (before its correction).
///
/// Algorithm (Box2D 2.x `SolvePositionConstraints`, with Box2D v3's anchor-based separation):
///
/// ```text
/// for each contact point:
///     s = n·(dpB − dpA + qB·rB − qA·rA) + adjusted_separation
///     C = clamp(β (s + slop), −max_correction, 0)
///     P = −C·mn·n;  dpA −= mA P, θA −= iA (qA rA)×P;  dpB += mB P, θB += iB (qB rB)×P
/// ```
pub fn solve_position<S: Scalar>(
    contacts: &[Contact<S>],
    dp: &mut [Vec2<S>],
    dq: &mut [Rot<S>],
    inv_mass: &[S],
    inv_inertia: &[S],
    p: &SolverParams<S>,
) -> S {
    let mut min_sep = S::ZERO;
    for c in contacts {
        let (a, b) = (c.a as usize, c.b as usize);
        let (ma, mb, ia, ib) = (inv_mass[a], inv_mass[b], inv_inertia[a], inv_inertia[b]);
        let n = c.normal;
        for cp in &c.points[..c.count as usize] {
            let (qa, qb) = (dq[a], dq[b]);
            let pra = qa.apply(cp.r_a);
            let prb = qb.apply(cp.r_b);
            let d = (dp[b] - dp[a]) + (prb - pra);
            let s = d.dot(n) + cp.adjusted_separation;
            min_sep = min_sep.min(s);
            let corr = (p.baumgarte * (s + p.linear_slop)).clamp(-p.max_linear_correction, S::ZERO);
            if corr == S::ZERO {
                continue;
            }
            let imp = n.scale(-(corr * cp.normal_mass));
            dp[a] -= imp.scale(ma);
            dq[a] = qa.nudge(-(ia * pra.cross(imp)));
            dp[b] += imp.scale(mb);
            dq[b] = qb.nudge(ib * prb.cross(imp));
        }
    }
    min_sep
}
