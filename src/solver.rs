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
//! - Contacts are swept in the order of a colouring of the contact graph (`constraint.rs`:
//!   colour by colour, contacts of one colour sharing no particle, four at a time in lockstep),
//!   not in Box2D's island order; Gauss–Seidel's result depends on the order only within its
//!   convergence error.
//!
//! # Cost
//!
//! Per step and contact point: 2 divisions (effective masses) in the pre-step, one 2×2 inverse
//! per two-point contact; every iteration is `+ - *` and comparisons only.

use crate::config::SolverParams;
use crate::constraint::{
    self, Bodies, BodyState, Constraints, Kind, Prepared, gather_motion, gather_v, scatter_motion,
    scatter_v,
};
use crate::contact::Contact;
use crate::num::simd::{self, Path};
use crate::num::wide::{Lanes, Wide};
use crate::num::{Scalar, Vec2};

/// Pre-step: for every contact of the cache, its per-step data (`prepared[i]` for
/// `contacts[i]`): anchors, effective masses, restitution targets, block-solver matrices, and
/// the per-point factors that let an iteration work with a dozen products per point:
/// `vn = n·(v_b − v_a) + ω_b (r_b × n) − ω_a (r_a × n)`, and an impulse `λ` along `n` changes
/// `v_a` by `−λ m_a⁻¹ n` and `ω_a` by `−λ i_a⁻¹ (r_a × n)`.
///
/// `centre` holds the bodies' centres at the start of the step (the box's reference point
/// last); `bodies` their velocities after gravity.
pub fn prestep<S: Scalar>(
    contacts: &[Contact<S>],
    prepared: &mut Vec<Prepared<S>>,
    centre: &[Vec2<S>],
    bodies: &Bodies<S>,
    p: &SolverParams<S>,
    inv_dt: S,
) {
    prepared.clear();
    prepared.resize(contacts.len(), Prepared::default());
    for (c, q) in contacts.iter().zip(prepared.iter_mut()) {
        constraint::prepare_factors(c, q, centre, bodies);
        for (qp, cp) in q.points.iter_mut().zip(&c.points[..c.count as usize]) {
            let v_rel = qp.velocity_bias;
            let s = cp.separation;
            // Speculative points may approach until they touch at the end of the step.
            let mut bias = if s > S::ZERO { -(s * inv_dt) } else { S::ZERO };
            // Restitution for impacts faster than the threshold that happen within the step.
            if v_rel < -p.restitution_threshold && (s <= S::ZERO || s + v_rel * p.dt < S::ZERO) {
                bias = -(c.restitution * v_rel);
            }
            qp.velocity_bias = bias;
        }
        let (ma, mb) = (bodies.inv_mass[c.a as usize], bodies.inv_mass[c.b as usize]);
        if c.count == 2 && p.block_solver && !constraint::prepare_block(q, ma, mb) {
            // The second point is dropped from the velocity solve (not from position
            // correction), with its impulses, as in Box2D (`Kind::Dropped`).
            q.solve_count = 1;
        }
    }
}

/// One sweep of friction then normal impulses over all contacts, in solve order.
///
/// Algorithm (Box2D 2.x `SolveVelocityConstraints`), per contact, lane by lane:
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
///
/// A wall contact's B side (the box) changes by exact zeros (its inverse mass and inertia are
/// zero) and is written to the scratch body, so it needs no select.
pub fn solve_velocity<S: Scalar>(cs: &mut Constraints<S>, state: &mut [BodyState<S>]) {
    match simd::active() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `active` gives the AVX2 path only where the processor has AVX2.
        Path::Avx2 => unsafe { solve_velocity_avx2(cs, state) },
        #[cfg(target_arch = "x86_64")]
        Path::Sse2 => solve_velocity_with::<S::Sse2>(cs, state),
        _ => solve_velocity_with::<Wide<S>>(cs, state),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_velocity_avx2<S: Scalar>(cs: &mut Constraints<S>, state: &mut [BodyState<S>]) {
    solve_velocity_with::<S::Avx2>(cs, state)
}

#[inline(always)]
fn solve_velocity_with<R: Lanes>(cs: &mut Constraints<R::S>, state: &mut [BodyState<R::S>]) {
    for g in &mut cs.batches {
        let (mut va, mut wa) = gather_v::<R>(state, &g.a);
        let (mut vb, mut wb) = gather_v::<R>(state, &g.b);
        let n = g.n.load::<R>();
        let t = n.rperp();
        let friction = g.friction.get::<R>();
        let (n_a, n_b, t_a, t_b) = (g.n_a.load(), g.n_b.load(), g.t_a.load(), g.t_b.load());
        let count = g.kind.points();
        for p in &mut g.p[..count] {
            let vt = t.dot(vb - va) + wb * p.rt_b.get::<R>() - wa * p.rt_a.get::<R>();
            let old = p.tangent_impulse.get::<R>();
            let max_f = friction * p.normal_impulse.get::<R>();
            let new = (old - p.tangent_mass.get::<R>() * vt).clamp(-max_f, max_f);
            let lambda = new - old;
            new.store(&mut p.tangent_impulse);
            va -= t_a.scale(lambda);
            vb += t_b.scale(lambda);
            wa = wa - p.wt_a.get::<R>() * lambda;
            wb = wb + p.wt_b.get::<R>() * lambda;
        }
        if g.kind == Kind::Block {
            let bias = [g.p[0].approach.get::<R>(), g.p[1].approach.get::<R>()];
            let x = constraint::block_lcp(g, bias, &mut va, &mut vb, &mut wa, &mut wb);
            x[0].store(&mut g.p[0].normal_impulse);
            x[1].store(&mut g.p[1].normal_impulse);
        } else {
            let zero = R::zero();
            for p in &mut g.p[..count] {
                let vn = n.dot(vb - va) + wb * p.rn_b.get::<R>() - wa * p.rn_a.get::<R>();
                let old = p.normal_impulse.get::<R>();
                let new = (old - p.normal_mass.get::<R>() * (vn - p.approach.get::<R>())).max(zero);
                let lambda = new - old;
                new.store(&mut p.normal_impulse);
                va -= n_a.scale(lambda);
                vb += n_b.scale(lambda);
                wa = wa - p.wn_a.get::<R>() * lambda;
                wb = wb + p.wn_b.get::<R>() * lambda;
            }
        }
        scatter_v(state, &g.a, va, wa);
        scatter_v(state, &g.b_store, vb, wb);
    }
}

/// One sweep of position correction over all contacts, in solve order, on each body's
/// displacement and rotation since the start of the step (`state`; the box's is its planned
/// motion, which this never changes). Returns the smallest separation seen (before its
/// correction).
///
/// Algorithm (Box2D 2.x `SolvePositionConstraints`, with Box2D v3's anchor-based separation),
/// per contact point, lane by lane:
///
/// ```text
/// s = n·(dpB − dpA) + n·(qB rB) − n·(qA rA) + adjusted_separation
/// C = clamp(β (s + slop), −max_correction, 0)
/// P = −C·mn;  dpA −= P mA n, θA −= P iA (qA rA)×n;  dpB += P mB n, θB += P iB (qB rB)×n
/// ```
///
/// With `q = (c, s)`: `n·(q r) = c (n·r) + s (r × n)` and `(q r) × n = c (r × n) − s (n·r)`, so
/// the prepared `n·r` and `r × n` give both in two products each. A point with nothing to
/// correct (C = 0) changes its bodies by exact zeros.
pub fn solve_position<S: Scalar>(
    cs: &Constraints<S>,
    state: &mut [BodyState<S>],
    p: &SolverParams<S>,
) -> S {
    match simd::active() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `active` gives the AVX2 path only where the processor has AVX2.
        Path::Avx2 => unsafe { solve_position_avx2(cs, state, p) },
        #[cfg(target_arch = "x86_64")]
        Path::Sse2 => solve_position_with::<S::Sse2>(cs, state, p),
        _ => solve_position_with::<Wide<S>>(cs, state, p),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_position_avx2<S: Scalar>(
    cs: &Constraints<S>,
    state: &mut [BodyState<S>],
    p: &SolverParams<S>,
) -> S {
    solve_position_with::<S::Avx2>(cs, state, p)
}

#[inline(always)]
fn solve_position_with<R: Lanes>(
    cs: &Constraints<R::S>,
    state: &mut [BodyState<R::S>],
    p: &SolverParams<R::S>,
) -> R::S {
    let zero = R::zero();
    let beta = R::splat(p.baumgarte);
    let slop = R::splat(p.linear_slop);
    let max_c = R::splat(-p.max_linear_correction);
    let mut min_sep = zero;
    for g in &cs.batches {
        let (mut dpa, mut ac, mut as_) = gather_motion::<R>(state, &g.a);
        let (mut dpb, mut bc, mut bs) = gather_motion::<R>(state, &g.b);
        let n = g.n.load::<R>();
        let (n_a, n_b, i_a, i_b) = (
            g.n_a.load(),
            g.n_b.load(),
            g.i_a.get::<R>(),
            g.i_b.get::<R>(),
        );
        for q in &g.p[..g.kind.all_points()] {
            let (nr_a, rn_a, nr_b, rn_b) = (
                q.nr_a.get::<R>(),
                q.rn_a.get::<R>(),
                q.nr_b.get::<R>(),
                q.rn_b.get::<R>(),
            );
            let side_a = ac * nr_a + as_ * rn_a;
            let side_b = bc * nr_b + bs * rn_b;
            let s = n.dot(dpb - dpa) + side_b - side_a + q.base.get::<R>();
            min_sep = min_sep.min(s);
            let corr = (beta * (s + slop)).clamp(max_c, zero);
            let imp = -(corr * q.normal_mass.get::<R>());
            dpa -= n_a.scale(imp);
            let ta = -(i_a * (ac * rn_a - as_ * nr_a) * imp);
            (ac, as_) = (ac - ta * as_, as_ + ta * ac);
            dpb += n_b.scale(imp);
            let tb = i_b * (bc * rn_b - bs * nr_b) * imp;
            (bc, bs) = (bc - tb * bs, bs + tb * bc);
        }
        scatter_motion(state, &g.a, dpa, ac, as_);
        scatter_motion(state, &g.b_store, dpb, bc, bs);
    }
    min_sep.fold_min(R::S::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::FeatureId;
    use crate::config::WorldConfig;
    use crate::constraint::Kind;
    use crate::contact::{ContactPoint, WALL_FLOOR};
    use crate::num::{Fx, Rot};

    /// A particle (body 0, centre 0.5 above the floor) touching the floor (the box, body 1) at
    /// two points 2⁻²⁰ apart: Box2D's condition-number guard drops the second point from the
    /// velocity passes, and its impulses with it; position correction keeps both.
    #[test]
    fn a_redundant_second_point_is_dropped_from_the_velocity_passes_with_its_impulses() {
        let f = Fx::from_f64;
        let point = |x: f64, id: u16, ln: f64| ContactPoint {
            id: FeatureId(id),
            separation: f(-0.02),
            point: Vec2::new(f(x), f(0.0)),
            normal_impulse: f(ln),
            tangent_impulse: f(0.0),
        };
        let mut contacts = vec![Contact {
            a: 0,
            other: WALL_FLOOR,
            b: 1,
            normal: Vec2::new(f(0.0), f(-1.0)),
            friction: f(0.5),
            restitution: f(0.0),
            count: 2,
            points: [point(0.0, 1, 0.5), point(1.0 / 1048576.0, 2, 0.25)],
        }];
        let (vel, angvel) = ([Vec2::ZERO; 2], [Fx::ZERO; 2]);
        let bodies = Bodies {
            vel: &vel,
            angvel: &angvel,
            inv_mass: &[f(1.0), Fx::ZERO],
            inv_inertia: &[f(6.0), Fx::ZERO],
        };
        let centre = [Vec2::new(f(0.0), f(0.5)), Vec2::ZERO];
        let params = WorldConfig::<Fx>::paper(Fx::from_int(15)).solver;
        let mut prepared = Vec::new();
        prestep(
            &contacts,
            &mut prepared,
            &centre,
            &bodies,
            &params,
            params.dt.recip(),
        );
        assert_eq!(prepared[0].solve_count, 1);
        assert_eq!(Kind::of(&contacts[0], &prepared[0]), Kind::Dropped);

        let mut cs = Constraints::default();
        cs.build(&contacts, &prepared, 1);
        let still = BodyState {
            v: Vec2::ZERO,
            w: Fx::ZERO,
            spare: Fx::ZERO,
            dp: Vec2::ZERO,
            dq: Rot::IDENTITY,
        };
        let mut state = vec![still, still, BodyState::default()];
        cs.warm_start(&mut state);
        // Only the first point's 0.5 pushes the particle up (n points down, into the floor).
        assert_eq!(state[0].v, Vec2::new(Fx::ZERO, f(0.5)));
        assert_eq!(state[0].w, Fx::ZERO);
        // Both points correct the 0.02 overlap: the particle moves up.
        let min_sep = solve_position(&cs, &mut state, &params);
        assert_eq!(min_sep, f(-0.02));
        assert!(state[0].dp.y > Fx::ZERO);
        cs.store_impulses(&mut contacts);
        let p = &contacts[0].points;
        assert_eq!(
            (p[0].normal_impulse, p[1].normal_impulse),
            (f(0.5), Fx::ZERO)
        );
        assert_eq!(p[1].tangent_impulse, Fx::ZERO);
    }
}
