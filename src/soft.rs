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
//! asks for the velocity `bias = max(a₂a₃·ω/a₁ · min(s + slop, 0), −contact_speed)` (`slop` =
//! `push_out_slop`: an overlap up to it is not pushed out) and the impulse is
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
//! - The push-out leaves `push_out_slop` (0.001) of overlap alone; Box2D v3 pushes every
//!   overlap out. Without a slop a resting contact sits at an overlap of ≈ 10⁻⁴ (where the
//!   soft push-out balances the load), so a rocking of that size lifts it into the speculative
//!   range (s > 0), where it is rigid and lets the body fall the gap: measured, a pentagon
//!   resting in a V (500 pentagons, seed 4, the first tap at Γ = 4 after four at Γ = 8, `Fx`)
//!   cycled with period 6 steps between a gap of +0.0008 and an overlap of −0.0001 at |v| up
//!   to 0.015 for the whole 20 000-step cap, above the rest tolerance of 0.01 (Box2D v3 would
//!   have put it to sleep: its sleep threshold is 0.05). With a slop the same tap rests (758
//!   steps at 0.005, 565 at 0.001). The slop is what a resting contact overlaps by, so it
//!   costs mean overlap one for one: in the peers bench (500 pentagons / squares, 5 taps at
//!   Γ = 4, `Fx`) the mean overlap was 0.0050 / 0.0059 at slop 0, 0.0059 / 0.0060 at 0.001,
//!   0.0069 / 0.0071 at 0.002 and 0.0097 / 0.0095 at 0.005 (2.x's `linear_slop`), against
//!   Box2D v3's 0.0049 / 0.0057 in the same run. 0.001 is above the rocking measured (0.0008)
//!   and costs the least; `push_out_slop = 0` gives Box2D v3's push-out.
//! - With `deep_warm_start` (on in the presets), a pair none of whose feature ids persists
//!   shares its old impulses at any overlap (`Contact::inherit`), where the 2.x solver does so
//!   only deeper than 4 linear slops. Soft contacts rest deeper (by compliance: 0.005–0.02 r
//!   under a pile's weight), and there a manifold that switches between its face and its
//!   corner form under rounding-size motion renames its points: measured, 500 triangles (the
//!   paper preset with the soft step, the tap at Γ = 3.9 after taps at 11.25 and 3.75) hit the
//!   20 000-step cap in a limit cycle of period 7 steps — two contacts of one triangle flipped
//!   between a 2-point face manifold and a 1-point corner one (and a 1-point contact between
//!   two names for one point) every 7 steps, lost their warm start each time, and dropped the
//!   cluster above them 3·10⁻⁴ r, at |v| up to 0.013 against the rest tolerance of 0.01. With
//!   the impulses shared the same tap rests after 486 steps
//!   (`tests/soft_step.rs::a_contact_that_renames_its_points_keeps_its_impulses_and_the_pile_rests`).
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
//!
//! # Layout
//!
//! The pre-step writes each contact's per-step data (`constraint::Prepared`); the sub-step
//! passes run on `constraint::Constraints`, the contacts packed in batches of four that share
//! no particle (colour by colour, `constraint.rs` says how and why the bits are those of one
//! contact at a time in colour order).

use crate::config::SoftStepParams;
use crate::constraint::{
    self, Bodies, BodyState, Constraints, Kind, Point, Prepared, gather_motion, gather_v, scatter_v,
};
use crate::contact::Contact;
use crate::num::simd::{self, Path};
use crate::num::wide::{Lanes, V2, Wide};
use crate::num::{Scalar, Vec2};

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
    /// Overlap left alone by the push-out (`push_out_slop`; see the module docs).
    pub slop: S,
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
            slop: p.push_out_slop,
        }
    }
}

/// Pre-step: for every contact of the cache, its per-step data (`prepared[i]` for
/// `contacts[i]`): anchors (fixed for the step), effective masses, the separation baseline
/// and the approach speed at the start of the step (for restitution).
///
/// `centre` holds the bodies' centres at the start of the step (the box's reference point
/// last). With `block` (the scene's `block_solver`), a two-point contact also gets the 2.x block
/// solver's matrices, which the relax and restitution passes use (see the module docs); an
/// ill-conditioned pair stays two sequential points (Box2D v3 keeps both).
pub fn prestep<S: Scalar>(
    contacts: &[Contact<S>],
    prepared: &mut Vec<Prepared<S>>,
    centre: &[Vec2<S>],
    bodies: &Bodies<S>,
    block: bool,
) {
    prepared.clear();
    prepared.resize(contacts.len(), Prepared::default());
    for (c, p) in contacts.iter().zip(prepared.iter_mut()) {
        constraint::prepare_factors(c, p, centre, bodies);
        if block && c.count == 2 {
            constraint::prepare_block(
                p,
                bodies.inv_mass[c.a as usize],
                bodies.inv_mass[c.b as usize],
            );
        }
    }
}

/// One pass over all contacts in solve order: the soft solve (`RELAX == false`) or the
/// relax pass with friction (`RELAX == true`), with each body's displacement and rotation
/// since the start of the step in `state`.
///
/// Algorithm (Box2D v3 `b2SolveContactsTask`), per contact and point, lane by lane:
///
/// ```text
/// s  = n·(dp_b − dp_a + q_b r_b − q_a r_a) + base            current separation
/// s > 0:          bias = s/h,                    mass scale 1,  impulse scale 0
/// soft solve:     bias = max(rate·min(s + slop, 0), −speed),
///                                                mass scale a₂a₃, impulse scale a₃
/// relax:          bias = 0,                      mass scale 1,  impulse scale 0
/// vn = n·(v_b − v_a) + ω_b (r_b × n) − ω_a (r_a × n)
/// λ' = max(λ − m_n (scale·vn + bias) − impulse_scale·λ, 0); apply λ' − λ along n
/// relax only, then per point: λt' = clamp(λt − m_t vt, ±μλ); apply λt' − λt along t
/// ```
///
/// `n·(q r) = c·(n·r) + s·(r × n)` for a rotation `q = (c, s)`, so with `n·r` and `r × n`
/// precomputed the separation costs 4 products per point and 2 per contact. Contacts with
/// the box use its side as it is (`n·r_b`, the box does not rotate) and do not change its
/// velocity.
pub fn solve<S: Scalar, const RELAX: bool>(
    cs: &mut Constraints<S>,
    state: &mut [BodyState<S>],
    k: &SoftStep<S>,
) {
    match simd::active() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `active` gives the AVX2 path only where the processor has AVX2.
        Path::Avx2 => unsafe { solve_avx2::<S, RELAX>(cs, state, k) },
        #[cfg(target_arch = "x86_64")]
        Path::Sse2 => solve_with::<S::Sse2, RELAX>(cs, state, k),
        _ => solve_with::<Wide<S>, RELAX>(cs, state, k),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_avx2<S: Scalar, const RELAX: bool>(
    cs: &mut Constraints<S>,
    state: &mut [BodyState<S>],
    k: &SoftStep<S>,
) {
    solve_with::<S::Avx2, RELAX>(cs, state, k)
}

#[inline(always)]
fn solve_with<R: Lanes, const RELAX: bool>(
    cs: &mut Constraints<R::S>,
    state: &mut [BodyState<R::S>],
    k: &SoftStep<R::S>,
) {
    let (zero, one) = (R::zero(), R::splat(R::S::ONE));
    let soft = if RELAX {
        Softness {
            bias_rate: R::S::ZERO,
            mass_scale: R::S::ONE,
            impulse_scale: R::S::ZERO,
        }
    } else {
        k.softness
    };
    let (bias_rate, soft_mass, soft_impulse) = (
        R::splat(soft.bias_rate),
        R::splat(soft.mass_scale),
        R::splat(soft.impulse_scale),
    );
    let min_bias = R::splat(-k.contact_speed);
    let slop = R::splat(k.slop);
    let inv_h = R::splat(k.inv_h);
    for g in &mut cs.batches {
        let wall = R::load_mask(&g.wall);
        let (mut va, mut wa) = gather_v::<R>(state, &g.a);
        let (mut vb, mut wb) = gather_v::<R>(state, &g.b);
        let (dpa, qac, qas) = gather_motion::<R>(state, &g.a);
        let (dpb, qbc, qbs) = gather_motion::<R>(state, &g.b);
        let n = g.n.load::<R>();
        let (n_a, n_b) = (g.n_a.load::<R>(), g.n_b.load::<R>());
        let s0 = n.dot(dpb - dpa);
        let motion = Motion {
            s0,
            wall,
            qac,
            qas,
            qbc,
            qbs,
        };
        let count = g.kind.points();
        if RELAX && g.kind == Kind::Block {
            // Both normal impulses at once (the 2.x block LCP) for the targets v_n ≥ −s/h
            // (speculative) or v_n ≥ 0.
            let (s1, s2) = (motion.separation(&g.p[0]), motion.separation(&g.p[1]));
            let target = [
                R::select(s1.gt(zero), -(s1 * inv_h), zero),
                R::select(s2.gt(zero), -(s2 * inv_h), zero),
            ];
            let x = constraint::block_lcp(g, target, &mut va, &mut vb, &mut wa, &mut wb);
            for (p, x) in g.p.iter_mut().zip(x) {
                (p.total_normal_impulse.get::<R>() + (x - p.normal_impulse.get::<R>()))
                    .store(&mut p.total_normal_impulse);
                x.store(&mut p.normal_impulse);
            }
        } else {
            for p in &mut g.p[..count] {
                let s = motion.separation(p);
                // Both biases, then a select: whether a point is speculative is data.
                let speculative_bias = s * inv_h;
                let soft_bias = (bias_rate * (s + slop).min(zero)).max(min_bias);
                let speculative = s.gt(zero);
                let bias = R::select(speculative, speculative_bias, soft_bias);
                let mass_scale = R::select(speculative, one, soft_mass);
                let impulse_scale = R::select(speculative, zero, soft_impulse);
                let vn = n.dot(vb - va) + wb * p.rn_b.get::<R>() - wa * p.rn_a.get::<R>();
                let old = p.normal_impulse.get::<R>();
                let new = (old
                    - p.normal_mass.get::<R>() * (mass_scale * vn + bias)
                    - impulse_scale * old)
                    .max(zero);
                let lambda = new - old;
                new.store(&mut p.normal_impulse);
                (p.total_normal_impulse.get::<R>() + lambda).store(&mut p.total_normal_impulse);
                va -= n_a.scale(lambda);
                wa = wa - p.wn_a.get::<R>() * lambda;
                vb = V2::select(wall, vb, vb + n_b.scale(lambda));
                wb = R::select(wall, wb, wb + p.wn_b.get::<R>() * lambda);
            }
        }
        if RELAX {
            let t = n.rperp();
            let friction = g.friction.get::<R>();
            let (t_a, t_b) = (g.t_a.load::<R>(), g.t_b.load::<R>());
            for p in &mut g.p[..count] {
                let vt = t.dot(vb - va) + wb * p.rt_b.get::<R>() - wa * p.rt_a.get::<R>();
                let old = p.tangent_impulse.get::<R>();
                let max_f = friction * p.normal_impulse.get::<R>();
                let new = (old - p.tangent_mass.get::<R>() * vt).clamp(-max_f, max_f);
                let lambda = new - old;
                new.store(&mut p.tangent_impulse);
                va -= t_a.scale(lambda);
                wa = wa - p.wt_a.get::<R>() * lambda;
                vb = V2::select(wall, vb, vb + t_b.scale(lambda));
                wb = R::select(wall, wb, wb + p.wt_b.get::<R>() * lambda);
            }
        }
        scatter_v(state, &g.a, va, wa);
        scatter_v(state, &g.b_store, vb, wb);
    }
}

/// What a batch's current separations need: `n·(dp_b − dp_a)` and each lane's two rotations
/// since the start of the step (a wall lane's box side does not rotate).
struct Motion<R: Lanes> {
    s0: R,
    wall: R::Mask,
    qac: R,
    qas: R,
    qbc: R,
    qbs: R,
}

impl<R: Lanes> Motion<R> {
    /// `s0 + base + n·(q_b r_b) − n·(q_a r_a)`.
    #[inline(always)]
    fn separation(&self, p: &Point<R::S>) -> R {
        let (nr_b, rn_b): (R, R) = (p.nr_b.get::<R>(), p.rn_b.get::<R>());
        let side_b = R::select(self.wall, nr_b, self.qbc * nr_b + self.qbs * rn_b);
        self.s0 + p.base.get::<R>() + side_b
            - (self.qac * p.nr_a.get::<R>() + self.qas * p.rn_a.get::<R>())
    }
}

/// The restitution pass after the last sub-step (Box2D v3 `b2ApplyRestitutionTask`), one
/// contact at a time in key order: a point that approached faster than `threshold` at the
/// start of the step and pushed during it gets the normal velocity `−ε · v_n(start)`,
/// within λ ≥ 0.
pub fn restitution<S: Scalar>(cs: &mut Constraints<S>, state: &mut [BodyState<S>], threshold: S) {
    for &(gi, l) in &cs.loc {
        let g = &mut cs.batches[gi as usize];
        let l = l as usize;
        let e = g.restitution.0[l];
        if e == S::ZERO {
            continue;
        }
        let (a, b) = (g.a[l] as usize, g.b[l] as usize);
        let (mut va, mut vb, mut wa, mut wb) = (state[a].v, state[b].v, state[a].w, state[b].w);
        let n = g.n.lane(l);
        let (n_a, n_b) = (g.n_a.lane(l), g.n_b.lane(l));
        let count = g.kind.points();
        let hit =
            |p: &Point<S>| p.approach.0[l] <= -threshold && p.total_normal_impulse.0[l] != S::ZERO;
        let mut touched = false;
        if g.kind == Kind::Block && hit(&g.p[0]) && hit(&g.p[1]) {
            // Both points rebound together (the 2.x block LCP with targets −ε·v_n(start)).
            touched = true;
            let target = [0, 1].map(|j| -(e * g.p[j].approach.0[l]));
            let dirs = constraint::BlockDirs {
                n,
                n_a,
                n_b,
                k: g.k.map(|k| k.0[l]),
                inv_k: g.inv_k.map(|k| k.0[l]),
            };
            let points = [0, 1].map(|j| {
                let p = &g.p[j];
                constraint::BlockPoint {
                    rn_a: p.rn_a.0[l],
                    rn_b: p.rn_b.0[l],
                    wn_a: p.wn_a.0[l],
                    wn_b: p.wn_b.0[l],
                    normal_mass: p.normal_mass.0[l],
                    normal_impulse: p.normal_impulse.0[l],
                }
            });
            let (x1, x2) = constraint::block_lcp_scalar(
                &dirs, points, target, &mut va, &mut vb, &mut wa, &mut wb,
            );
            g.p[0].normal_impulse.0[l] = x1;
            g.p[1].normal_impulse.0[l] = x2;
        } else {
            for j in 0..count {
                if !hit(&g.p[j]) {
                    continue;
                }
                touched = true;
                let p = &mut g.p[j];
                let vn = n.dot(vb - va) + wb * p.rn_b.0[l] - wa * p.rn_a.0[l];
                let old = p.normal_impulse.0[l];
                let new = (old - p.normal_mass.0[l] * (vn + e * p.approach.0[l])).max(S::ZERO);
                let lambda = new - old;
                p.normal_impulse.0[l] = new;
                va -= n_a.scale(lambda);
                vb += n_b.scale(lambda);
                wa -= p.wn_a.0[l] * lambda;
                wb += p.wn_b.0[l] * lambda;
            }
        }
        if touched {
            state[a].v = va;
            state[a].w = wa;
            state[b].v = vb;
            state[b].w = wb;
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
        let p = SoftStepParams::<f64>::defaults();
        let dt = 0.035_355_339_059_327_376;
        let k = SoftStep::new(&p, dt);
        let capped = Softness::new(0.125 * 4.0 / dt, 10.0, dt / 4.0);
        assert_eq!(k.softness, capped);
        let k60 = SoftStep::new(&p, 1.0 / 60.0);
        assert_eq!(k60.softness, Softness::new(30.0, 10.0, 1.0 / 240.0));
    }
}
