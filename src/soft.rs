//! The soft-step contact solver: Box2D v3's "soft step" (sub-stepping with soft contact
//! constraints, a relax pass and a restitution pass), the second solver a scene can choose
//! (`solver.kind = "soft_step"`). The Box2D 2.x solver (`solver.rs`) stays the paper's.
//!
//! # What it does
//!
//! Contacts are found once per step (the narrow phase, with speculative points up to
//! `contact_margin`); then the step is cut into `substeps` sub-steps of length h, each:
//!
//! ```text
//! v += g·h                                    (integrate velocities)
//! apply the accumulated impulses              (warm start)
//! one soft solve of every contact             (pushes overlaps apart, softly)
//! x += v·h, q ← q advanced by ω·h             (integrate positions: dp, dq since step start)
//! one rigid solve of every contact            (relax: removes the push-out velocity; friction)
//! ```
//!
//! and after the last sub-step one restitution pass. A contact's separation in a sub-step is
//! `base + n·(dp_b − dp_a + q_b r_b − q_a r_a)` with the normal and the anchors fixed at the
//! start of the step (the same re-evaluation the 2.x position solver uses), so nothing in the
//! sub-step loop divides, takes a root or runs the narrow phase.
//!
//! The soft constraint is an implicit spring–damper of frequency f (`contact_hertz`) and
//! damping ratio ζ: with ω = 2πf, a₁ = 2ζ + hω, a₂ = hω·a₁, a₃ = 1 / (1 + a₂), an overlap s < 0
//! asks for the velocity `bias = max(a₂a₃·ω/a₁ · s, −contact_speed)` and the impulse is
//!
//! ```text
//! Δλ = −m_n (a₂a₃ · v_n + bias) − a₃ · λ          (soft solve)
//! Δλ = −m_n v_n                                    (relax, and any point with s > 0 uses
//!                                                   bias = s/h, the speculative target)
//! ```
//!
//! clamped so the accumulated λ stays ≥ 0. Friction (Coulomb, |λ_t| ≤ μλ_n) is solved in the
//! relax pass only; restitution, for points that approached faster than
//! `restitution_threshold` at the start of the step and pushed during it, asks for
//! `v_n = −ε v_n(start)`.
//!
//! Sources: E. Catto, "Solver2D" (2024, the soft step against PGS, TGS and XPBD) and
//! Box2D v3 at upstream 56edae7, the revision the `boxdd` 0.6.0 peer bundles:
//! `contact_solver.c` (`b2PrepareContactsTask`, `b2WarmStartContactsTask`,
//! `b2SolveContactsTask`, `b2ApplyRestitutionTask`), `solver.h` (`b2MakeSoft`), `solver.c`
//! (the stage order), `physics_world.c` (the frequency cap), `constraint_graph.c` (the
//! colouring). Read to learn; this is our own code.
//!
//! # Departures from Box2D v3
//!
//! - A two-point contact (with `block_solver`, on by default) is solved as one 2×2 LCP in the
//!   relax and restitution passes (Box2D 2.x's block solver), where Box2D v3 solves its points
//!   one after the other, once: a flat landing then leaves no spurious spin or lift (one
//!   sequential pass left a hexagon landing at 0.6 with an upward 0.011 and a spin of −0.039)
//!   and a flat rebound gets ε (sequentially: 0.052 for 0.058). The soft solve stays
//!   sequential, as in Box2D v3.
//! - Contacts with the box use the same frequency as contacts between particles. Box2D v3
//!   stiffens contacts with static bodies to twice it ("static softness"), which its peer in
//!   `peers/` never gets (its box is a kinematic body); measured here, twice the frequency let
//!   a triangle wedged against a side wall jitter at 0.02–0.03 r per time unit for the whole
//!   20 000-step cap of a Γ = 11.25 tap (`reproduce --preset paper --estimate`, triangles),
//!   where the same tap at one frequency rests after 1142 steps.
//! - Rotations advance by `q + ωh·perp(q)` and one Newton renormalisation (no square root);
//!   Box2D v3 normalises exactly.
//! - No rolling resistance, tangent speed, joints or continuous collision (the scene has none).
//!
//! # Cost
//!
//! Per step and contact point: 2 divisions (effective masses) in the pre-step; per sub-step,
//! two passes of `+ − *` only.

use crate::config::SoftStepParams;
use crate::contact::{Contact, ContactPoint};
use crate::num::{Rot, Scalar, Vec2};
use crate::solver::{self, Bodies};

/// The soft constraint's coefficients for one frequency (Box2D v3's `b2Softness`).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Softness<S> {
    /// `mass_scale · ω / a₁`: velocity bias per unit overlap.
    pub bias_rate: S,
    /// `a₂ a₃`.
    pub mass_scale: S,
    /// `a₃`.
    pub impulse_scale: S,
}

impl<S: Scalar> Softness<S> {
    /// `b2MakeSoft(hertz, zeta, h)`, with the bias rate already multiplied by the mass scale.
    /// Set-up only (one division). A frequency of 0 is a rigid constraint with no push-out.
    pub fn new(hertz: S, zeta: S, h: S) -> Self {
        if hertz <= S::ZERO {
            return Softness {
                bias_rate: S::ZERO,
                mass_scale: S::ZERO,
                impulse_scale: S::ZERO,
            };
        }
        let omega = S::TWO * S::PI * hertz;
        let a1 = S::TWO * zeta + h * omega;
        let a2 = h * omega * a1;
        let a3 = (S::ONE + a2).recip();
        let mass_scale = a2 * a3;
        Softness {
            bias_rate: mass_scale * omega.divide(a1),
            mass_scale,
            impulse_scale: a3,
        }
    }
}

/// Everything the sub-step loop needs that is fixed for a world: the sub-step length, its
/// inverse, the softness and the push-out cap. Computed once when the world is built.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct SoftStep<S> {
    pub substeps: u32,
    pub h: S,
    pub inv_h: S,
    /// Of every contact (particle pairs and particle–box alike).
    pub softness: Softness<S>,
    pub contact_speed: S,
}

impl<S: Scalar> SoftStep<S> {
    /// The sub-step constants for step `dt`. The frequency is capped at an eighth of the
    /// sub-step rate (Box2D v3: "hertz values get reduced for large time steps").
    pub fn new(p: &SoftStepParams<S>, dt: S) -> Self {
        let h = dt.divide(S::from_int(p.substeps.clamp(1, 64) as i32));
        let inv_h = h.recip();
        let hertz = p.contact_hertz.min(inv_h * S::from_ratio(1, 8));
        SoftStep {
            substeps: p.substeps,
            h,
            inv_h,
            softness: Softness::new(hertz, p.damping_ratio, h),
            contact_speed: p.contact_speed,
        }
    }
}

/// Pre-step: anchors (fixed for the step), effective masses, the separation baseline and the
/// approach speed at the start of the step (for restitution).
///
/// `centre` holds the bodies' centres at the start of the step (the box's reference point
/// last); on entry each point's `r_a` holds its world position. The 2.x fields the soft step
/// does not use (bias, block matrices) are left alone.
///
/// With `block` (the scene's `block_solver`), a two-point contact also gets the 2.x block
/// solver's matrices, which the relax and restitution passes use (see the module docs).
pub fn prestep<S: Scalar>(
    contacts: &mut [Contact<S>],
    centre: &[Vec2<S>],
    bodies: &Bodies<S>,
    block: bool,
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
        solver::prepare_factors(c, centre, bodies);
        c.solve_count = c.count;
        c.block = false;
        let n = c.normal;
        for cp in &mut c.points[..c.count as usize] {
            cp.nr_a = n.dot(cp.r_a);
            cp.nr_b = n.dot(cp.r_b);
            // The approach speed at the start of the step, kept for the restitution pass.
            cp.velocity_bias = n.dot(vb - va) + wb * cp.rn_b - wa * cp.rn_a;
            cp.adjusted_separation = cp.separation - (cp.nr_b - cp.nr_a);
            cp.total_normal_impulse = S::ZERO;
        }
        if block && c.count == 2 {
            // Ill-conditioned pairs stay two sequential points (Box2D v3 keeps both).
            solver::prepare_block(c, ma, mb);
        }
    }
}

/// Apply the accumulated impulses (at the start of every sub-step), in `order`.
pub fn warm_start<S: Scalar>(contacts: &mut [Contact<S>], order: &[u32], bodies: &mut Bodies<S>) {
    for &i in order {
        let c = &mut contacts[i as usize];
        for cp in &mut c.points[..c.count as usize] {
            cp.total_normal_impulse += cp.normal_impulse;
        }
        solver::warm_start_contact(c, bodies);
    }
}

/// One pass over all contacts in `order`: the soft solve (`relax == false`) or the relax pass
/// with friction (`relax == true`). `dp`, `dq`: each body's displacement and rotation since
/// the start of the step (the box's last).
///
/// Algorithm (Box2D v3 `b2SolveContactsTask`), per contact and point:
///
/// ```text
/// s  = n·(dp_b − dp_a + q_b r_b − q_a r_a) + base            current separation
/// s > 0:          bias = s/h,                    mass scale 1,  impulse scale 0
/// soft solve:     bias = max(rate·s, −speed),    mass scale a₂a₃, impulse scale a₃
/// relax:          bias = 0,                      mass scale 1,  impulse scale 0
/// vn = n·(v_b − v_a) + ω_b (r_b × n) − ω_a (r_a × n)
/// λ' = max(λ − m_n (scale·vn + bias) − impulse_scale·λ, 0); apply λ' − λ along n
/// relax only, then per point: λt' = clamp(λt − m_t vt, ±μλ); apply λt' − λt along t
/// ```
///
/// `n·(q r) = c·(n·r) + s·(r × n)` for a rotation `q = (c, s)`, so with `n·r` and `r × n`
/// precomputed the separation costs 4 products per point and 2 per contact. Contacts with the
/// box skip its side (its inverse mass and inertia are zero and its rotation the identity, so
/// the skipped products are exact zeros and ones: the same bits).
pub fn solve<S: Scalar>(
    contacts: &mut [Contact<S>],
    order: &[u32],
    bodies: &mut Bodies<S>,
    dp: &[Vec2<S>],
    dq: &[Rot<S>],
    k: &SoftStep<S>,
    relax: bool,
) {
    for &i in order {
        solve_contact(&mut contacts[i as usize], bodies, dp, dq, k, relax);
    }
}

#[inline(always)]
fn solve_contact<S: Scalar>(
    c: &mut Contact<S>,
    bodies: &mut Bodies<S>,
    dp: &[Vec2<S>],
    dq: &[Rot<S>],
    k: &SoftStep<S>,
    relax: bool,
) {
    let (zero, one) = (S::ZERO, S::ONE);
    let wall = c.is_wall();
    let (a, b) = (c.a as usize, c.b as usize);
    let (mut va, mut vb, mut wa, mut wb) = (
        bodies.vel[a],
        bodies.vel[b],
        bodies.angvel[a],
        bodies.angvel[b],
    );
    let soft = if relax {
        Softness {
            bias_rate: zero,
            mass_scale: one,
            impulse_scale: zero,
        }
    } else {
        k.softness
    };
    let n = c.normal;
    let qa = dq[a];
    let qb = dq[b];
    let s0 = n.dot(dp[b] - dp[a]);
    let separation = |cp: &ContactPoint<S>| {
        let side_b = if wall {
            cp.nr_b
        } else {
            qb.c * cp.nr_b + qb.s * cp.rn_b
        };
        s0 + cp.adjusted_separation + side_b - (qa.c * cp.nr_a + qa.s * cp.rn_a)
    };
    let count = c.count as usize;
    if relax && c.block {
        // Both normal impulses at once (the 2.x block LCP) for the targets v_n ≥ −s/h
        // (speculative) or v_n ≥ 0.
        let mut target = [zero; 2];
        for (t, cp) in target.iter_mut().zip(&c.points) {
            let s = separation(cp);
            if s > zero {
                *t = -(s * k.inv_h);
            }
        }
        let old = [c.points[0].normal_impulse, c.points[1].normal_impulse];
        solver::block_solve(c, target, &mut va, &mut vb, &mut wa, &mut wb);
        for (cp, o) in c.points.iter_mut().zip(old) {
            cp.total_normal_impulse += cp.normal_impulse - o;
        }
    } else {
        let min_bias = -k.contact_speed;
        for cp in &mut c.points[..count] {
            let s = separation(cp);
            // Both biases, then a select: whether a point is speculative is data, and a
            // mispredicted branch costs more than the product.
            let speculative_bias = s * k.inv_h;
            let soft_bias = (soft.bias_rate * s).max(min_bias);
            let speculative = s > zero;
            let bias = if speculative {
                speculative_bias
            } else {
                soft_bias
            };
            let mass_scale = if speculative { one } else { soft.mass_scale };
            let impulse_scale = if speculative {
                zero
            } else {
                soft.impulse_scale
            };
            let vn = n.dot(vb - va) + wb * cp.rn_b - wa * cp.rn_a;
            let old = cp.normal_impulse;
            let new =
                (old - cp.normal_mass * (mass_scale * vn + bias) - impulse_scale * old).max(zero);
            let lambda = new - old;
            cp.normal_impulse = new;
            cp.total_normal_impulse += lambda;
            va -= c.n_a.scale(lambda);
            wa -= cp.wn_a * lambda;
            if !wall {
                vb += c.n_b.scale(lambda);
                wb += cp.wn_b * lambda;
            }
        }
    }
    if relax {
        let t = n.rperp();
        for cp in &mut c.points[..count] {
            let vt = t.dot(vb - va) + wb * cp.rt_b - wa * cp.rt_a;
            let max_f = c.friction * cp.normal_impulse;
            let new = (cp.tangent_impulse - cp.tangent_mass * vt).clamp(-max_f, max_f);
            let lambda = new - cp.tangent_impulse;
            cp.tangent_impulse = new;
            va -= c.t_a.scale(lambda);
            wa -= cp.wt_a * lambda;
            if !wall {
                vb += c.t_b.scale(lambda);
                wb += cp.wt_b * lambda;
            }
        }
    }
    bodies.vel[a] = va;
    bodies.angvel[a] = wa;
    if !wall {
        bodies.vel[b] = vb;
        bodies.angvel[b] = wb;
    }
}

/// The greedy graph colouring of Box2D v3 (`constraint_graph.c`, `b2AssignJointColor` and
/// `b2AddContactToGraph`): in key order, each contact takes the lowest of 64 colours that
/// neither of its particles has yet (the box, infinitely heavy, takes none); a contact that
/// finds none goes to an overflow colour after the others. `order` receives the contact
/// indices colour by colour, each colour in key order (a stable counting sort): consecutive
/// contacts of one colour share no particle, so their products need not wait on each other.
/// A pure function of the contact keys, hence deterministic.
pub fn colour<S: Scalar>(
    contacts: &[Contact<S>],
    bodies: usize,
    masks: &mut Vec<u64>,
    colours: &mut Vec<u8>,
    order: &mut Vec<u32>,
) {
    const OVERFLOW: u8 = 64;
    masks.clear();
    masks.resize(bodies, 0);
    colours.clear();
    let mut count = [0u32; OVERFLOW as usize + 1];
    for c in contacts {
        let (a, b) = (c.a as usize, c.b as usize);
        let used = masks[a] | if c.is_wall() { 0 } else { masks[b] };
        let col = if used == u64::MAX {
            OVERFLOW
        } else {
            let col = (!used).trailing_zeros() as u8;
            masks[a] |= 1 << col;
            if !c.is_wall() {
                masks[b] |= 1 << col;
            }
            col
        };
        colours.push(col);
        count[col as usize] += 1;
    }
    let mut start = [0u32; OVERFLOW as usize + 1];
    let mut sum = 0;
    for (s, n) in start.iter_mut().zip(count) {
        *s = sum;
        sum += n;
    }
    order.clear();
    order.resize(contacts.len(), 0);
    for (i, &col) in colours.iter().enumerate() {
        order[start[col as usize] as usize] = i as u32;
        start[col as usize] += 1;
    }
}

/// The restitution pass after the last sub-step (Box2D v3 `b2ApplyRestitutionTask`): a point
/// that approached faster than `threshold` at the start of the step and pushed during it gets
/// the normal velocity `−ε · v_n(start)`, within λ ≥ 0.
pub fn restitution<S: Scalar>(contacts: &mut [Contact<S>], bodies: &mut Bodies<S>, threshold: S) {
    for c in contacts.iter_mut() {
        if c.restitution == S::ZERO {
            continue;
        }
        let (a, b) = (c.a as usize, c.b as usize);
        let (mut va, mut vb, mut wa, mut wb) = (
            bodies.vel[a],
            bodies.vel[b],
            bodies.angvel[a],
            bodies.angvel[b],
        );
        let n = c.normal;
        let hit = |cp: &crate::contact::ContactPoint<S>| {
            cp.velocity_bias <= -threshold && cp.total_normal_impulse != S::ZERO
        };
        let mut touched = false;
        if c.block && hit(&c.points[0]) && hit(&c.points[1]) {
            // Both points rebound together (the 2.x block LCP with targets −ε·v_n(start)).
            touched = true;
            let target = [
                -(c.restitution * c.points[0].velocity_bias),
                -(c.restitution * c.points[1].velocity_bias),
            ];
            solver::block_solve(c, target, &mut va, &mut vb, &mut wa, &mut wb);
        } else {
            for cp in &mut c.points[..c.count as usize] {
                if !hit(cp) {
                    continue;
                }
                touched = true;
                let approach = cp.velocity_bias;
                let vn = n.dot(vb - va) + wb * cp.rn_b - wa * cp.rn_a;
                let old = cp.normal_impulse;
                let new = (old - cp.normal_mass * (vn + c.restitution * approach)).max(S::ZERO);
                let lambda = new - old;
                cp.normal_impulse = new;
                va -= c.n_a.scale(lambda);
                vb += c.n_b.scale(lambda);
                wa -= cp.wn_a * lambda;
                wb += cp.wn_b * lambda;
            }
        }
        if touched {
            bodies.vel[a] = va;
            bodies.angvel[a] = wa;
            bodies.vel[b] = vb;
            bodies.angvel[b] = wb;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;

    #[test]
    fn softness_matches_the_closed_form() {
        // f = 30, ζ = 10, h = 1/240 (Box2D v3 at 60 Hz with 4 sub-steps).
        let (f, z, h) = (30.0_f64, 10.0_f64, 1.0 / 240.0);
        let s = Softness::new(f, z, h);
        let w = 2.0 * core::f64::consts::PI * f;
        let a1 = 2.0 * z + h * w;
        let a2 = h * w * a1;
        let a3 = 1.0 / (1.0 + a2);
        assert!((s.mass_scale - a2 * a3).abs() < 1e-12);
        assert!((s.impulse_scale - a3).abs() < 1e-12);
        assert!((s.bias_rate - a2 * a3 * w / a1).abs() < 1e-9);
        let q = Softness::<Fx>::new(Fx::from_int(30), Fx::from_int(10), Fx::from_f64(h));
        assert!((q.mass_scale.to_f64() - a2 * a3).abs() < 1e-8);
        assert!((q.bias_rate.to_f64() - a2 * a3 * w / a1).abs() < 1e-6);
    }

    #[test]
    fn the_frequency_is_capped_at_an_eighth_of_the_substep_rate() {
        let p = SoftStepParams::<f64>::box2d_v3();
        let dt = 0.035_355_339_059_327_376;
        let k = SoftStep::new(&p, dt);
        let capped = Softness::new(0.125 * 4.0 / dt, 10.0, dt / 4.0);
        assert_eq!(k.softness, capped);
        let k60 = SoftStep::new(&p, 1.0 / 60.0);
        assert_eq!(k60.softness, Softness::new(30.0, 10.0, 1.0 / 240.0));
    }
}
