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
//! - Optionally (`contact_margin` > 0; the paper preset has 0, as Box2D 2.x), points with a
//!   positive separation up to the margin are *speculative*: they push only if the bodies would
//!   close the gap within the step (target velocity −s/δt). Measured against Box2D 2.3.1 they
//!   lower φ by up to 0.03 — friction acts across the gap, so grains catch each other early
//!   (peers/FIDELITY.md).
//! - Optionally (`deep_warm_start`, on in the paper preset), a pair deeper than 4 slops whose
//!   feature ids all changed inherits its old impulses (`Contact::inherit`); Box2D 2.x matches
//!   by id only. Measured against Box2D 2.3.1 it lowers φ at Γ = 5 by 0.002–0.004, the one
//!   residual of the comparison (peers/FIDELITY.md).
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

/// Pre-step: anchors, effective masses, restitution targets, block-solver matrices, and the
/// per-point factors that let an iteration work with a dozen products per point:
/// `vn = n·(v_b − v_a) + ω_b (r_b × n) − ω_a (r_a × n)`, and an impulse `λ` along `n` changes
/// `v_a` by `−λ m_a⁻¹ n` and `ω_a` by `−λ i_a⁻¹ (r_a × n)`.
///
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
        let (ma, mb) = (bodies.inv_mass[a], bodies.inv_mass[b]);
        let (va, vb, wa, wb) = (
            bodies.vel[a],
            bodies.vel[b],
            bodies.angvel[a],
            bodies.angvel[b],
        );
        prepare_factors(c, centre, bodies);
        let n = c.normal;
        for cp in &mut c.points[..c.count as usize] {
            let v_rel = n.dot(vb - va) + wb * cp.rn_b - wa * cp.rn_a;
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
        if c.count == 2 && p.block_solver && !prepare_block(c, ma, mb) {
            // The second point is dropped from the velocity solve (not from position
            // correction), with its impulses, as in Box2D.
            c.solve_count = 1;
            c.points[1].normal_impulse = S::ZERO;
            c.points[1].tangent_impulse = S::ZERO;
        }
    }
}

/// The per-step factors both solvers share (`solver.rs` and `soft.rs`): the mass-weighted
/// directions `m⁻¹ n`, `m⁻¹ t`; per point the anchors (from the world point held in `r_a`), their
/// cross products with n and t, the angular factors `i⁻¹ (r × n)`, `i⁻¹ (r × t)` and the two
/// effective masses (two divisions).
pub(crate) fn prepare_factors<S: Scalar>(
    c: &mut Contact<S>,
    centre: &[Vec2<S>],
    bodies: &Bodies<S>,
) {
    let (a, b) = (c.a as usize, c.b as usize);
    let (ma, mb, ia, ib) = (
        bodies.inv_mass[a],
        bodies.inv_mass[b],
        bodies.inv_inertia[a],
        bodies.inv_inertia[b],
    );
    let n = c.normal;
    let t = n.rperp();
    c.n_a = n.scale(ma);
    c.n_b = n.scale(mb);
    c.t_a = t.scale(ma);
    c.t_b = t.scale(mb);
    for cp in &mut c.points[..c.count as usize] {
        let point = cp.r_a;
        cp.r_a = point - centre[a];
        cp.r_b = point - centre[b];
        cp.rn_a = cp.r_a.cross(n);
        cp.rn_b = cp.r_b.cross(n);
        cp.rt_a = cp.r_a.cross(t);
        cp.rt_b = cp.r_b.cross(t);
        cp.wn_a = ia * cp.rn_a;
        cp.wn_b = ib * cp.rn_b;
        cp.wt_a = ia * cp.rt_a;
        cp.wt_b = ib * cp.rt_b;
        let kn = ma + mb + cp.wn_a * cp.rn_a + cp.wn_b * cp.rn_b;
        cp.normal_mass = if kn > S::ZERO { kn.recip() } else { S::ZERO };
        let kt = ma + mb + cp.wt_a * cp.rt_a + cp.wt_b * cp.rt_b;
        cp.tangent_mass = if kt > S::ZERO { kt.recip() } else { S::ZERO };
    }
}

/// The two-point block solver's matrices `K = [[k11, k12], [k12, k22]]` and `K⁻¹` for a
/// contact whose per-point factors are prepared; sets `c.block` and returns true, or returns
/// false when the two points are nearly redundant (Box2D's condition-number guard,
/// k_maxConditionNumber = 1000: `k11² ≥ 1000 det K`). One division.
pub(crate) fn prepare_block<S: Scalar>(c: &mut Contact<S>, ma: S, mb: S) -> bool {
    let (p1, p2) = (&c.points[0], &c.points[1]);
    let k11 = ma + mb + p1.wn_a * p1.rn_a + p1.wn_b * p1.rn_b;
    let k22 = ma + mb + p2.wn_a * p2.rn_a + p2.wn_b * p2.rn_b;
    let k12 = ma + mb + p1.wn_a * p2.rn_a + p1.wn_b * p2.rn_b;
    let det = k11 * k22 - k12 * k12;
    if k11 * k11 < S::from_int(1000) * det {
        let inv = det.recip();
        c.k = [k11, k12, k22];
        c.inv_k = [k22 * inv, -(k12 * inv), -(k12 * inv), k11 * inv];
        c.block = true;
        true
    } else {
        false
    }
}

/// Apply the accumulated impulses carried over from last step.
pub fn warm_start<S: Scalar>(contacts: &[Contact<S>], bodies: &mut Bodies<S>) {
    for c in contacts {
        warm_start_contact(c, bodies);
    }
}

/// Apply one contact's accumulated impulses (its first `solve_count` points) to its bodies;
/// shared by both solvers. The box's side of a wall contact would change by exact zeros (its
/// inverse mass and inertia are zero), so it is not written.
#[inline]
pub(crate) fn warm_start_contact<S: Scalar>(c: &Contact<S>, bodies: &mut Bodies<S>) {
    let (a, b) = (c.a as usize, c.b as usize);
    let (mut va, mut vb, mut wa, mut wb) = (
        bodies.vel[a],
        bodies.vel[b],
        bodies.angvel[a],
        bodies.angvel[b],
    );
    for cp in &c.points[..c.solve_count as usize] {
        let (ln, lt) = (cp.normal_impulse, cp.tangent_impulse);
        va -= c.n_a.scale(ln) + c.t_a.scale(lt);
        vb += c.n_b.scale(ln) + c.t_b.scale(lt);
        wa -= cp.wn_a * ln + cp.wt_a * lt;
        wb += cp.wn_b * ln + cp.wt_b * lt;
    }
    bodies.vel[a] = va;
    bodies.angvel[a] = wa;
    if !c.is_wall() {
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
///     vt = t·(vB − vA) + ωB (rB × t) − ωA (rA × t)
///     λt' = clamp(λt − mt·vt, −μλn, μλn); apply (λt' − λt) along t; λt = λt'
/// if one point or no block solver:
///     for each point: vn likewise;  λn' = max(λn − mn(vn − bias), 0); apply (λn' − λn) along n
/// else (two points, LCP  vn = K λ + b,  λ ≥ 0, vn ≥ 0, λ·vn = 0, by enumeration):
///     b = vn_current − bias − K λ_old
///     try both active (λ = −K⁻¹b), point 1 only, point 2 only, none; take the first valid
/// ```
pub fn solve_velocity<S: Scalar>(contacts: &mut [Contact<S>], bodies: &mut Bodies<S>) {
    for c in contacts.iter_mut() {
        let (a, b) = (c.a as usize, c.b as usize);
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
            let vt = t.dot(vb - va) + wb * cp.rt_b - wa * cp.rt_a;
            let max_f = c.friction * cp.normal_impulse;
            let new = (cp.tangent_impulse - cp.tangent_mass * vt).clamp(-max_f, max_f);
            let lambda = new - cp.tangent_impulse;
            cp.tangent_impulse = new;
            va -= c.t_a.scale(lambda);
            vb += c.t_b.scale(lambda);
            wa -= cp.wt_a * lambda;
            wb += cp.wt_b * lambda;
        }

        if !c.block {
            for cp in &mut c.points[..count] {
                let vn = n.dot(vb - va) + wb * cp.rn_b - wa * cp.rn_a;
                let new =
                    (cp.normal_impulse - cp.normal_mass * (vn - cp.velocity_bias)).max(S::ZERO);
                let lambda = new - cp.normal_impulse;
                cp.normal_impulse = new;
                va -= c.n_a.scale(lambda);
                vb += c.n_b.scale(lambda);
                wa -= cp.wn_a * lambda;
                wb += cp.wn_b * lambda;
            }
        } else {
            let bias = [c.points[0].velocity_bias, c.points[1].velocity_bias];
            block_solve(c, bias, &mut va, &mut vb, &mut wa, &mut wb);
        }

        bodies.vel[a] = va;
        bodies.angvel[a] = wa;
        bodies.vel[b] = vb;
        bodies.angvel[b] = wb;
    }
}

/// The two-point normal LCP of Box2D 2.x (see `solve_velocity`) for target normal velocities
/// `bias`. `λ = (λ1, λ2)` are the accumulated normal impulses; the result replaces them.
#[inline]
pub(crate) fn block_solve<S: Scalar>(
    c: &mut Contact<S>,
    bias: [S; 2],
    va: &mut Vec2<S>,
    vb: &mut Vec2<S>,
    wa: &mut S,
    wb: &mut S,
) {
    let [p1, p2] = &mut c.points;
    let dirs = BlockDirs {
        n: c.normal,
        n_a: c.n_a,
        n_b: c.n_b,
        k: c.k,
        inv_k: c.inv_k,
    };
    let point = |p: &crate::contact::ContactPoint<S>| BlockPoint {
        rn_a: p.rn_a,
        rn_b: p.rn_b,
        wn_a: p.wn_a,
        wn_b: p.wn_b,
        normal_mass: p.normal_mass,
        normal_impulse: p.normal_impulse,
    };
    let (x1, x2) = block_lcp(&dirs, [point(p1), point(p2)], bias, va, vb, wa, wb);
    p1.normal_impulse = x1;
    p2.normal_impulse = x2;
}

/// What the two-point LCP reads of a contact: the normal, the mass-weighted normals and the
/// block matrices `K = [[k11, k12], [k12, k22]]`, `K⁻¹` (row-major).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct BlockDirs<S> {
    pub n: Vec2<S>,
    pub n_a: Vec2<S>,
    pub n_b: Vec2<S>,
    pub k: [S; 3],
    pub inv_k: [S; 4],
}

/// What the two-point LCP reads of one point.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct BlockPoint<S> {
    pub rn_a: S,
    pub rn_b: S,
    pub wn_a: S,
    pub wn_b: S,
    pub normal_mass: S,
    pub normal_impulse: S,
}

/// The two-point normal LCP on plain values (both solvers' layouts call it): applies the
/// change of the two normal impulses to the velocities and returns the new impulses.
#[inline(always)]
pub(crate) fn block_lcp<S: Scalar>(
    c: &BlockDirs<S>,
    [p1, p2]: [BlockPoint<S>; 2],
    bias: [S; 2],
    va: &mut Vec2<S>,
    vb: &mut Vec2<S>,
    wa: &mut S,
    wb: &mut S,
) -> (S, S) {
    let n = c.n;
    let z = S::ZERO;
    let (a1, a2) = (p1.normal_impulse, p2.normal_impulse);
    let dv = n.dot(*vb - *va);
    let vn1 = dv + *wb * p1.rn_b - *wa * p1.rn_a;
    let vn2 = dv + *wb * p2.rn_b - *wa * p2.rn_a;
    let [k11, k12, k22] = c.k;
    let [i11, i12, i21, i22] = c.inv_k;
    // b' = vn − bias − K·a
    let bx = vn1 - bias[0] - (k11 * a1 + k12 * a2);
    let by = vn2 - bias[1] - (k12 * a1 + k22 * a2);

    let (x1, x2) = 'found: {
        // Both points active: x = −K⁻¹ b.
        let x1 = -(i11 * bx + i12 * by);
        let x2 = -(i21 * bx + i22 * by);
        if x1 >= z && x2 >= z {
            break 'found (x1, x2);
        }
        // Point 1 only: x2 = 0, vn1 = 0.
        let x1 = -(p1.normal_mass * bx);
        if x1 >= z && k12 * x1 + by >= z {
            break 'found (x1, z);
        }
        // Point 2 only: x1 = 0, vn2 = 0.
        let x2 = -(p2.normal_mass * by);
        if x2 >= z && k12 * x2 + bx >= z {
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
    let d = d1 + d2;
    *va -= c.n_a.scale(d);
    *vb += c.n_b.scale(d);
    *wa -= p1.wn_a * d1 + p2.wn_a * d2;
    *wb += p1.wn_b * d1 + p2.wn_b * d2;
    (x1, x2)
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
