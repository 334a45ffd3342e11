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
//! # Layout: batches
//!
//! The pre-step works on the contact cache (`Contact`, shared with the 2.x solver); the
//! sub-step passes work on [`Constraints`]: the contacts packed, per colour of the contact
//! graph (Box2D v3's greedy colouring, [`colour`]), into batches of [`LANES`] contacts that
//! share no particle, each field a [`Wide`] of one value per lane, and the bodies packed into
//! one [`BodyState`] record each. A batch is solved lane by lane in lockstep with selects for
//! the data-dependent cases, so its lanes' products are independent chains. The bits are those
//! of solving the contacts one at a time in colour order (see [`Constraints`]); the golden
//! scenes of the soft step did not move when the batches replaced that loop.
//!
//! [`LANES`]: crate::num::wide::LANES
//! [`Wide`]: crate::num::wide::Wide

use crate::config::SoftStepParams;
use crate::contact::Contact;
use crate::num::wide::{self, LANES, Mask, Wide, WideVec};
use crate::num::{Rot, Scalar, Vec2};
use crate::solver::{self, Bodies};

/// The colouring's overflow colour: contacts that found none of the 64 free.
const OVERFLOW: u8 = 64;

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
        }
        if block && c.count == 2 {
            // Ill-conditioned pairs stay two sequential points (Box2D v3 keeps both).
            solver::prepare_block(c, ma, mb);
        }
    }
}

/// A body as the sub-step passes see it (Box2D v3's `b2BodyState`): velocity, spin, and the
/// displacement and rotation since the start of the step, packed in one record so that a
/// contact reads each of its bodies from one place. The world gathers its arrays into these
/// before the sub-steps and scatters them back after.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct BodyState<S: Scalar> {
    pub v: Vec2<S>,
    pub w: S,
    pub dp: Vec2<S>,
    pub dq: Rot<S>,
}

/// How a batch's contacts are solved: all contacts of a batch have the same number of points
/// and the same relax path, so a batch has no per-lane control flow.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
enum Kind {
    #[default]
    One,
    /// Two points solved one after the other (no block, or an ill-conditioned pair).
    Two,
    /// Two points whose relax and restitution use the 2.x block LCP.
    Block,
}

impl Kind {
    fn of<S: Scalar>(c: &Contact<S>) -> Kind {
        match (c.count, c.block) {
            (2, true) => Kind::Block,
            (2, false) => Kind::Two,
            _ => Kind::One,
        }
    }

    fn points(self) -> usize {
        if self == Kind::One { 1 } else { 2 }
    }
}

/// One contact point in each lane: the fields of [`ContactPoint`] the passes read, and the
/// impulses they accumulate (copied back to the contact cache after the step).
///
/// [`ContactPoint`]: crate::contact::ContactPoint
#[derive(Copy, Clone, Debug, Default, PartialEq)]
struct Point<S> {
    rn_a: Wide<S>,
    rn_b: Wide<S>,
    nr_a: Wide<S>,
    nr_b: Wide<S>,
    /// The separation baseline (`adjusted_separation`).
    base: Wide<S>,
    normal_mass: Wide<S>,
    wn_a: Wide<S>,
    wn_b: Wide<S>,
    normal_impulse: Wide<S>,
    /// The normal impulse applied during this step, warm starts included (Box2D v3's
    /// `totalNormalImpulse`; zero when the batch is built): restitution skips a point that
    /// pushed nothing. Per-step only, so it never goes back to the cache.
    total_normal_impulse: Wide<S>,
    rt_a: Wide<S>,
    rt_b: Wide<S>,
    tangent_mass: Wide<S>,
    wt_a: Wide<S>,
    wt_b: Wide<S>,
    tangent_impulse: Wide<S>,
    /// The approach speed at the start of the step (for restitution).
    approach: Wide<S>,
}

/// Up to [`LANES`] contacts of one colour and one [`Kind`], solved in lockstep. An idle lane
/// (the colour had fewer contacts of that kind left) reads and writes the scratch body after
/// the box, with all coefficients zero.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
struct Batch<S> {
    kind: Kind,
    a: [u32; LANES],
    b: [u32; LANES],
    /// Where the sub-step passes write lane B's velocity: `b`, or the scratch body for a wall
    /// contact (the box moves as planned; the sub-step passes never change its velocity) and
    /// an idle lane.
    b_store: [u32; LANES],
    /// The contact in the cache per lane (`u32::MAX`: idle).
    contact: [u32; LANES],
    wall: Mask,
    n: WideVec<S>,
    n_a: WideVec<S>,
    n_b: WideVec<S>,
    t_a: WideVec<S>,
    t_b: WideVec<S>,
    friction: Wide<S>,
    restitution: Wide<S>,
    p: [Point<S>; 2],
    /// Block LCP: `K = [[k11, k12], [k12, k22]]` and `K⁻¹` (row-major).
    k: [Wide<S>; 3],
    inv_k: [Wide<S>; 4],
}

/// The soft step's per-step constraint data: this step's contacts in batches of [`LANES`]
/// contacts of one colour (so no two contacts of a batch share a particle), in colour order,
/// only the fields the passes use. Rebuilt each step from the prepared contacts
/// ([`Constraints::build`]); the impulses go back to the cache after the step
/// ([`Constraints::store_impulses`]), which is all of it that outlives the step.
///
/// Why the results are the bits of one contact at a time in colour order: contacts of one
/// colour touch disjoint particles (the box, which they may share, is only read), so solving
/// them in any order or all at once gives the same bits; batches keep the colours' order and
/// the overflow colour (whose contacts may share particles) goes one contact per batch, in
/// order.
#[derive(Clone, Debug, Default)]
pub struct Constraints<S: Scalar> {
    batches: Vec<Batch<S>>,
    /// Contact → (batch, lane).
    loc: Vec<(u32, u8)>,
    order: Vec<u32>,
    masks: Vec<u64>,
    colours: Vec<u8>,
    run: Vec<u32>,
}

/// The velocity and spin of each lane's body.
#[inline(always)]
fn gather_v<S: Scalar>(state: &[BodyState<S>], idx: &[u32; LANES]) -> (WideVec<S>, Wide<S>) {
    let mut v = WideVec::ZERO;
    let mut w = Wide::ZERO;
    for l in 0..LANES {
        let s = &state[idx[l] as usize];
        v.x.0[l] = s.v.x;
        v.y.0[l] = s.v.y;
        w.0[l] = s.w;
    }
    (v, w)
}

/// The displacement and rotation since the start of the step of each lane's body.
#[inline(always)]
fn gather_motion<S: Scalar>(
    state: &[BodyState<S>],
    idx: &[u32; LANES],
) -> (WideVec<S>, Wide<S>, Wide<S>) {
    let mut dp = WideVec::ZERO;
    let (mut c, mut s) = (Wide::ZERO, Wide::ZERO);
    for l in 0..LANES {
        let b = &state[idx[l] as usize];
        dp.x.0[l] = b.dp.x;
        dp.y.0[l] = b.dp.y;
        c.0[l] = b.dq.c;
        s.0[l] = b.dq.s;
    }
    (dp, c, s)
}

#[inline(always)]
fn scatter_v<S: Scalar>(state: &mut [BodyState<S>], idx: &[u32; LANES], v: WideVec<S>, w: Wide<S>) {
    for l in 0..LANES {
        let s = &mut state[idx[l] as usize];
        s.v = Vec2::new(v.x.0[l], v.y.0[l]);
        s.w = w.0[l];
    }
}

impl<S: Scalar> Constraints<S> {
    /// Colour the prepared contacts (see [`colour`]) and pack them into batches: per colour,
    /// its contacts of each [`Kind`] in key order, [`LANES`] at a time; the overflow colour
    /// one contact per batch, in key order. `bodies` is the number of particles; the state the passes get
    /// must hold them, the box, and one scratch body.
    pub fn build(&mut self, contacts: &[Contact<S>], bodies: usize) {
        colour(
            contacts,
            bodies,
            &mut self.masks,
            &mut self.colours,
            &mut self.order,
        );
        self.batches.clear();
        self.loc.clear();
        self.loc.resize(contacts.len(), (0, 0));
        let scratch = bodies as u32 + 1;
        let mut start = 0;
        while start < self.order.len() {
            let col = self.colours[self.order[start] as usize];
            let mut end = start + 1;
            while end < self.order.len() && self.colours[self.order[end] as usize] == col {
                end += 1;
            }
            // Per kind in key order, LANES at a time; the overflow colour's contacts, which may
            // share particles, one per batch in the colouring's (key) order, whatever their kind.
            let kinds: &[Option<Kind>] = if col == OVERFLOW {
                &[None]
            } else {
                &[Some(Kind::One), Some(Kind::Two), Some(Kind::Block)]
            };
            let width = if col == OVERFLOW { 1 } else { LANES };
            for &kind in kinds {
                self.run.clear();
                self.run.extend(
                    self.order[start..end]
                        .iter()
                        .copied()
                        .filter(|&i| kind.is_none_or(|k| Kind::of(&contacts[i as usize]) == k)),
                );
                for chunk in self.run.chunks(width) {
                    // Filled in place: a batch is ≈ 2 KB, and building one on the stack cost
                    // a copy of it per batch.
                    let at = self.batches.len() as u32;
                    self.batches.push(Batch::default());
                    let g = &mut self.batches[at as usize];
                    g.kind = kind.unwrap_or_else(|| Kind::of(&contacts[chunk[0] as usize]));
                    g.a = [scratch; LANES];
                    g.b = [scratch; LANES];
                    g.b_store = [scratch; LANES];
                    g.contact = [u32::MAX; LANES];
                    for (l, &i) in chunk.iter().enumerate() {
                        self.loc[i as usize] = (at, l as u8);
                        pack(g, l, i, &contacts[i as usize]);
                    }
                }
            }
            start = end;
        }
    }

    /// The accumulated impulses back into the contact cache (after the step).
    pub fn store_impulses(&self, contacts: &mut [Contact<S>]) {
        for g in &self.batches {
            for l in 0..LANES {
                let Some(c) = contacts.get_mut(g.contact[l] as usize) else {
                    continue;
                };
                for (cp, p) in c.points[..g.kind.points()].iter_mut().zip(&g.p) {
                    cp.normal_impulse = p.normal_impulse.0[l];
                    cp.tangent_impulse = p.tangent_impulse.0[l];
                }
            }
        }
    }

    /// Apply the accumulated impulses (at the start of every sub-step), in solve order.
    pub fn warm_start(&mut self, state: &mut [BodyState<S>]) {
        for g in &mut self.batches {
            let (mut va, mut wa) = gather_v(state, &g.a);
            let (mut vb, mut wb) = gather_v(state, &g.b);
            for p in &mut g.p[..g.kind.points()] {
                p.total_normal_impulse += p.normal_impulse;
                let (ln, lt) = (p.normal_impulse, p.tangent_impulse);
                va -= g.n_a.scale(ln) + g.t_a.scale(lt);
                vb += g.n_b.scale(ln) + g.t_b.scale(lt);
                wa -= p.wn_a * ln + p.wt_a * lt;
                wb += p.wn_b * ln + p.wt_b * lt;
            }
            scatter_v(state, &g.a, va, wa);
            scatter_v(state, &g.b_store, vb, wb);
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
    pub fn solve<const RELAX: bool>(&mut self, state: &mut [BodyState<S>], k: &SoftStep<S>) {
        let (zero, one) = (Wide::ZERO, Wide::splat(S::ONE));
        let soft = if RELAX {
            Softness {
                bias_rate: S::ZERO,
                mass_scale: S::ONE,
                impulse_scale: S::ZERO,
            }
        } else {
            k.softness
        };
        let (bias_rate, soft_mass, soft_impulse) = (
            Wide::splat(soft.bias_rate),
            Wide::splat(soft.mass_scale),
            Wide::splat(soft.impulse_scale),
        );
        let min_bias = Wide::splat(-k.contact_speed);
        let slop = Wide::splat(k.slop);
        let inv_h = Wide::splat(k.inv_h);
        for g in &mut self.batches {
            let wall = g.wall;
            let (mut va, mut wa) = gather_v(state, &g.a);
            let (mut vb, mut wb) = gather_v(state, &g.b);
            let (dpa, qac, qas) = gather_motion(state, &g.a);
            let (dpb, qbc, qbs) = gather_motion(state, &g.b);
            let n = g.n;
            let s0 = n.dot(dpb - dpa);
            let separation = |p: &Point<S>| {
                let side_b = Wide::select(wall, p.nr_b, qbc * p.nr_b + qbs * p.rn_b);
                s0 + p.base + side_b - (qac * p.nr_a + qas * p.rn_a)
            };
            let count = g.kind.points();
            if RELAX && g.kind == Kind::Block {
                // Both normal impulses at once (the 2.x block LCP) for the targets v_n ≥ −s/h
                // (speculative) or v_n ≥ 0.
                let target = [0, 1].map(|j| {
                    let s = separation(&g.p[j]);
                    Wide::select(s.gt(zero), -(s * inv_h), zero)
                });
                let x = block_lcp(g, target, &mut va, &mut vb, &mut wa, &mut wb);
                for (p, x) in g.p.iter_mut().zip(x) {
                    p.total_normal_impulse += x - p.normal_impulse;
                    p.normal_impulse = x;
                }
            } else {
                for p in &mut g.p[..count] {
                    let s = separation(p);
                    // Both biases, then a select: whether a point is speculative is data.
                    let speculative_bias = s * inv_h;
                    let soft_bias = (bias_rate * (s + slop).min(zero)).max(min_bias);
                    let speculative = s.gt(zero);
                    let bias = Wide::select(speculative, speculative_bias, soft_bias);
                    let mass_scale = Wide::select(speculative, one, soft_mass);
                    let impulse_scale = Wide::select(speculative, zero, soft_impulse);
                    let vn = n.dot(vb - va) + wb * p.rn_b - wa * p.rn_a;
                    let old = p.normal_impulse;
                    let new =
                        (old - p.normal_mass * (mass_scale * vn + bias) - impulse_scale * old)
                            .max(zero);
                    let lambda = new - old;
                    p.normal_impulse = new;
                    p.total_normal_impulse += lambda;
                    va -= g.n_a.scale(lambda);
                    wa -= p.wn_a * lambda;
                    vb = WideVec::select(wall, vb, vb + g.n_b.scale(lambda));
                    wb = Wide::select(wall, wb, wb + p.wn_b * lambda);
                }
            }
            if RELAX {
                let t = n.rperp();
                for p in &mut g.p[..count] {
                    let vt = t.dot(vb - va) + wb * p.rt_b - wa * p.rt_a;
                    let max_f = g.friction * p.normal_impulse;
                    let new = (p.tangent_impulse - p.tangent_mass * vt).clamp(-max_f, max_f);
                    let lambda = new - p.tangent_impulse;
                    p.tangent_impulse = new;
                    va -= g.t_a.scale(lambda);
                    wa -= p.wt_a * lambda;
                    vb = WideVec::select(wall, vb, vb + g.t_b.scale(lambda));
                    wb = Wide::select(wall, wb, wb + p.wt_b * lambda);
                }
            }
            scatter_v(state, &g.a, va, wa);
            scatter_v(state, &g.b_store, vb, wb);
        }
    }

    /// The restitution pass after the last sub-step (Box2D v3 `b2ApplyRestitutionTask`), one
    /// contact at a time in key order: a point that approached faster than `threshold` at the
    /// start of the step and pushed during it gets the normal velocity `−ε · v_n(start)`,
    /// within λ ≥ 0.
    pub fn restitution(&mut self, state: &mut [BodyState<S>], threshold: S) {
        for &(gi, l) in &self.loc {
            let g = &mut self.batches[gi as usize];
            let l = l as usize;
            let e = g.restitution.0[l];
            if e == S::ZERO {
                continue;
            }
            let (a, b) = (g.a[l] as usize, g.b[l] as usize);
            let (mut va, mut vb, mut wa, mut wb) = (state[a].v, state[b].v, state[a].w, state[b].w);
            let lane = |w: &WideVec<S>| Vec2::new(w.x.0[l], w.y.0[l]);
            let n = lane(&g.n);
            let (n_a, n_b) = (lane(&g.n_a), lane(&g.n_b));
            let count = g.kind.points();
            let hit = |p: &Point<S>| {
                p.approach.0[l] <= -threshold && p.total_normal_impulse.0[l] != S::ZERO
            };
            let mut touched = false;
            if g.kind == Kind::Block && hit(&g.p[0]) && hit(&g.p[1]) {
                // Both points rebound together (the 2.x block LCP with targets −ε·v_n(start)).
                touched = true;
                let target = [0, 1].map(|j| -(e * g.p[j].approach.0[l]));
                let dirs = solver::BlockDirs {
                    n,
                    n_a,
                    n_b,
                    k: g.k.map(|k| k.0[l]),
                    inv_k: g.inv_k.map(|k| k.0[l]),
                };
                let points = [0, 1].map(|j| {
                    let p = &g.p[j];
                    solver::BlockPoint {
                        rn_a: p.rn_a.0[l],
                        rn_b: p.rn_b.0[l],
                        wn_a: p.wn_a.0[l],
                        wn_b: p.wn_b.0[l],
                        normal_mass: p.normal_mass.0[l],
                        normal_impulse: p.normal_impulse.0[l],
                    }
                });
                let (x1, x2) =
                    solver::block_lcp(&dirs, points, target, &mut va, &mut vb, &mut wa, &mut wb);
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
}

/// Contact `i` of the cache into lane `l` of a batch.
fn pack<S: Scalar>(g: &mut Batch<S>, l: usize, i: u32, c: &Contact<S>) {
    let wall = c.is_wall();
    g.a[l] = c.a;
    g.b[l] = c.b;
    if !wall {
        g.b_store[l] = c.b;
    }
    g.contact[l] = i;
    g.wall[l] = wall;
    let put = |w: &mut WideVec<S>, v: Vec2<S>| {
        w.x.0[l] = v.x;
        w.y.0[l] = v.y;
    };
    put(&mut g.n, c.normal);
    put(&mut g.n_a, c.n_a);
    put(&mut g.n_b, c.n_b);
    put(&mut g.t_a, c.t_a);
    put(&mut g.t_b, c.t_b);
    g.friction.0[l] = c.friction;
    g.restitution.0[l] = c.restitution;
    for (k, &v) in g.k.iter_mut().zip(&c.k) {
        k.0[l] = v;
    }
    for (k, &v) in g.inv_k.iter_mut().zip(&c.inv_k) {
        k.0[l] = v;
    }
    for (p, cp) in g.p.iter_mut().zip(&c.points[..c.count as usize]) {
        p.rn_a.0[l] = cp.rn_a;
        p.rn_b.0[l] = cp.rn_b;
        p.nr_a.0[l] = cp.nr_a;
        p.nr_b.0[l] = cp.nr_b;
        p.base.0[l] = cp.adjusted_separation;
        p.normal_mass.0[l] = cp.normal_mass;
        p.wn_a.0[l] = cp.wn_a;
        p.wn_b.0[l] = cp.wn_b;
        p.normal_impulse.0[l] = cp.normal_impulse;
        p.rt_a.0[l] = cp.rt_a;
        p.rt_b.0[l] = cp.rt_b;
        p.tangent_mass.0[l] = cp.tangent_mass;
        p.wt_a.0[l] = cp.wt_a;
        p.wt_b.0[l] = cp.wt_b;
        p.tangent_impulse.0[l] = cp.tangent_impulse;
        p.approach.0[l] = cp.velocity_bias;
    }
}

/// The 2.x two-point LCP (`solver::block_lcp`) lane by lane, with selects in place of its
/// enumeration's early exits (each lane takes the first valid case, as the scalar code does):
/// applies the change of the two normal impulses to the velocities (a wall contact's B side
/// changes by exact zeros and is not stored) and returns the new impulses.
#[inline(always)]
fn block_lcp<S: Scalar>(
    g: &Batch<S>,
    bias: [Wide<S>; 2],
    va: &mut WideVec<S>,
    vb: &mut WideVec<S>,
    wa: &mut Wide<S>,
    wb: &mut Wide<S>,
) -> [Wide<S>; 2] {
    let z = Wide::ZERO;
    let [p1, p2] = &g.p;
    let (a1, a2) = (p1.normal_impulse, p2.normal_impulse);
    let dv = g.n.dot(*vb - *va);
    let vn1 = dv + *wb * p1.rn_b - *wa * p1.rn_a;
    let vn2 = dv + *wb * p2.rn_b - *wa * p2.rn_a;
    let [k11, k12, k22] = g.k;
    let [i11, i12, i21, i22] = g.inv_k;
    let bx = vn1 - bias[0] - (k11 * a1 + k12 * a2);
    let by = vn2 - bias[1] - (k12 * a1 + k22 * a2);
    // Both active; point 1 only; point 2 only; neither; else keep the impulses.
    let both = (-(i11 * bx + i12 * by), -(i21 * bx + i22 * by));
    let ok_both = wide::and(both.0.ge(z), both.1.ge(z));
    let only1 = -(p1.normal_mass * bx);
    let ok1 = wide::and(only1.ge(z), (k12 * only1 + by).ge(z));
    let only2 = -(p2.normal_mass * by);
    let ok2 = wide::and(only2.ge(z), (k12 * only2 + bx).ge(z));
    let ok0 = wide::and(bx.ge(z), by.ge(z));
    let x1 = Wide::select(
        ok_both,
        both.0,
        Wide::select(ok1, only1, Wide::select(ok2, z, Wide::select(ok0, z, a1))),
    );
    let x2 = Wide::select(
        ok_both,
        both.1,
        Wide::select(ok1, z, Wide::select(ok2, only2, Wide::select(ok0, z, a2))),
    );
    let (d1, d2) = (x1 - a1, x2 - a2);
    let d = d1 + d2;
    *va -= g.n_a.scale(d);
    *vb += g.n_b.scale(d);
    *wa -= p1.wn_a * d1 + p2.wn_a * d2;
    *wb += p1.wn_b * d1 + p2.wn_b * d2;
    [x1, x2]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;

    /// Particle 0 touches particles 1..=70 (one or two points, block or not, in turn) and
    /// particles 1..=10 also touch the floor: six of particle 0's contacts find no free colour.
    fn crowded_contacts() -> Vec<Contact<Fx>> {
        let mut cs = Vec::new();
        for b in 1..=70u32 {
            let mut c = Contact::<Fx> {
                a: 0,
                other: b,
                b,
                count: if b % 3 == 0 { 1 } else { 2 },
                ..Default::default()
            };
            c.block = c.count == 2 && b % 2 == 0;
            cs.push(c);
        }
        for a in 1..=10u32 {
            cs.push(Contact::<Fx> {
                a,
                other: crate::contact::WALL_FLOOR,
                b: 71,
                count: 1,
                ..Default::default()
            });
        }
        cs.sort_by_key(|c| c.key());
        cs
    }

    #[test]
    fn batches_share_no_particle_and_the_overflow_colour_keeps_key_order() {
        let cs = crowded_contacts();
        let mut k = Constraints::<Fx>::default();
        k.build(&cs, 71);
        let overflow: Vec<u32> = k
            .order
            .iter()
            .copied()
            .filter(|&i| k.colours[i as usize] == OVERFLOW)
            .collect();
        assert_eq!(overflow.len(), 6, "70 contacts of one particle, 64 colours");
        let mut seen = vec![0; cs.len()];
        let mut in_overflow = Vec::new();
        for (gi, g) in k.batches.iter().enumerate() {
            let lanes: Vec<usize> = (0..LANES).filter(|&l| g.contact[l] != u32::MAX).collect();
            assert!(!lanes.is_empty());
            let mut touched = Vec::new();
            for &l in &lanes {
                let i = g.contact[l] as usize;
                seen[i] += 1;
                assert_eq!(k.loc[i], (gi as u32, l as u8));
                assert_eq!(g.kind, Kind::of(&cs[i]));
                touched.push(cs[i].a);
                if !cs[i].is_wall() {
                    touched.push(cs[i].b);
                }
            }
            let n = touched.len();
            touched.sort();
            touched.dedup();
            assert_eq!(touched.len(), n, "batch {gi} shares a particle");
            if k.colours[g.contact[lanes[0]] as usize] == OVERFLOW {
                assert_eq!(lanes, [0], "one overflow contact per batch");
                in_overflow.push(g.contact[0]);
            }
        }
        assert!(
            seen.iter().all(|&s| s == 1),
            "every contact in exactly one lane"
        );
        assert_eq!(in_overflow, overflow, "overflow contacts in key order");
        let kinds: Vec<Kind> = in_overflow
            .iter()
            .map(|&i| Kind::of(&cs[i as usize]))
            .collect();
        assert!(
            kinds.contains(&Kind::One) && kinds.contains(&Kind::Block),
            "{kinds:?}"
        );
    }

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
