//! Per-step constraint data, shared by both contact solvers: what an entry of the contact cache
//! becomes for one step ([`Prepared`]: anchors, the factors of an impulse, effective masses,
//! the bias; one per cache entry, same order) and the layout the solvers' passes run on
//! ([`Constraints`]: per colour of the contact graph, batches of [`LANES`] contacts that share
//! no particle). Both are rebuilt every step from positions and velocities; only the impulses
//! go back to the cache ([`Constraints::store_impulses`]), so nothing here is state.
//!
//! One step with either solver:
//!
//! ```text
//! cache (contact.rs) ──pre-step (solver.rs / soft.rs)──▶ Prepared ──build──▶ Constraints
//!        ▲                                                                    │ passes on
//!        └──────────────────────── store_impulses ◀───────────────────────────┘ BodyState
//! ```
//!
//! # Batches
//!
//! The contacts are coloured with Box2D v3's greedy colouring ([`colour`]) and packed, per
//! colour, into batches of [`LANES`] contacts of one `Kind`, each field a [`Wide`] of one
//! value per lane, the bodies packed into one [`BodyState`] record each. A batch is solved lane
//! by lane in lockstep, with selects for the data-dependent cases, so its lanes' products are
//! independent chains. The bits are those of solving the contacts one at a time in colour
//! order: contacts of one colour touch disjoint particles (the box, which they may share, is
//! only read), so solving them in any order or all at once gives the same bits; batches keep
//! the colours' order, and the overflow colour (whose contacts may share particles) goes one
//! contact per batch, in key order.
//!
//! [`Wide`]: crate::num::wide::Wide

use crate::contact::Contact;
use crate::num::simd::{self, Path};
use crate::num::wide::{LANES, Lanes, V2, Wide, WideMask, WideVec};
use crate::num::{Rot, Scalar, Vec2};

/// The colouring's overflow colour: contacts that found none of the 64 free.
pub(crate) const OVERFLOW: u8 = 64;

/// The solvers' view of the bodies at the start of the step: velocities and inverse masses
/// of the particles, followed by one entry for the box (inverse mass and inertia zero,
/// velocity = the walls' velocity).
pub struct Bodies<'a, S> {
    pub vel: &'a [Vec2<S>],
    pub angvel: &'a [S],
    pub inv_mass: &'a [S],
    pub inv_inertia: &'a [S],
}

/// One point of a [`Prepared`] contact.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct PreparedPoint<S> {
    /// `r_a × n`, `r_b × n` (r: the anchor relative to the body's centre, world orientation):
    /// how a spin moves the anchors along the normal.
    pub rn_a: S,
    pub rn_b: S,
    /// `n · r_a`, `n · r_b`: with `rn_a`, `rn_b`, a rotated anchor's normal offset and its
    /// cross product with n in two products each.
    pub nr_a: S,
    pub nr_b: S,
    /// `r_a × t`, `r_b × t`: the same along the tangent `t = (n.y, −n.x)`.
    pub rt_a: S,
    pub rt_b: S,
    /// Angular velocity change per unit impulse along n (`i_a·rn_a`, `i_b·rn_b`) and along t.
    pub wn_a: S,
    pub wn_b: S,
    pub wt_a: S,
    pub wt_b: S,
    pub normal_mass: S,
    pub tangent_mass: S,
    /// The 2.x solver: the target normal velocity (restitution, or for a speculative point
    /// the allowed approach). The soft step: the approach speed at the start of the step.
    pub velocity_bias: S,
    /// `separation − (n·r_b − n·r_a)`: with the bodies' displacements and rotations since the
    /// start of the step, gives the current separation without re-running the narrow phase.
    pub adjusted_separation: S,
}

/// A contact of the cache prepared for one step.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Prepared<S> {
    /// Linear velocity change per unit impulse along the normal (`m_a⁻¹·n`, `m_b⁻¹·n`) and
    /// along the tangent.
    pub n_a: Vec2<S>,
    pub n_b: Vec2<S>,
    pub t_a: Vec2<S>,
    pub t_b: Vec2<S>,
    /// The inverse inertias (the position pass turns bodies with them).
    pub i_a: S,
    pub i_b: S,
    /// Points the velocity passes use (the 2.x block solver may drop a redundant second
    /// point; every point takes part in position correction).
    pub solve_count: u8,
    /// Whether the two normal impulses are solved together (the 2.x block LCP).
    pub block: bool,
    /// Block solver: `K = [[k11, k12], [k12, k22]]` and its inverse (row-major).
    pub k: [S; 3],
    pub inv_k: [S; 4],
    pub points: [PreparedPoint<S>; 2],
}

/// The per-step factors both solvers share: the mass-weighted directions `m⁻¹ n`, `m⁻¹ t`; per
/// point the anchors' cross and dot products with n and t, the angular factors `i⁻¹ (r × n)`,
/// `i⁻¹ (r × t)`, the two effective masses (two divisions), the separation baseline and the
/// approach speed `n·(v_b − v_a) + ω_b (r_b × n) − ω_a (r_a × n)` (in `velocity_bias`).
/// `centre` holds the bodies' centres at the start of the step (the box's reference point
/// last). Leaves `solve_count = count` and no block.
pub(crate) fn prepare_factors<S: Scalar>(
    c: &Contact<S>,
    p: &mut Prepared<S>,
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
    let (va, vb, wa, wb) = (
        bodies.vel[a],
        bodies.vel[b],
        bodies.angvel[a],
        bodies.angvel[b],
    );
    let n = c.normal;
    let t = n.rperp();
    p.n_a = n.scale(ma);
    p.n_b = n.scale(mb);
    p.t_a = t.scale(ma);
    p.t_b = t.scale(mb);
    p.i_a = ia;
    p.i_b = ib;
    p.solve_count = c.count;
    p.block = false;
    let dv = n.dot(vb - va);
    for (q, cp) in p.points.iter_mut().zip(&c.points[..c.count as usize]) {
        let r_a = cp.point - centre[a];
        let r_b = cp.point - centre[b];
        q.rn_a = r_a.cross(n);
        q.rn_b = r_b.cross(n);
        q.nr_a = n.dot(r_a);
        q.nr_b = n.dot(r_b);
        q.rt_a = r_a.cross(t);
        q.rt_b = r_b.cross(t);
        q.wn_a = ia * q.rn_a;
        q.wn_b = ib * q.rn_b;
        q.wt_a = ia * q.rt_a;
        q.wt_b = ib * q.rt_b;
        let kn = ma + mb + q.wn_a * q.rn_a + q.wn_b * q.rn_b;
        q.normal_mass = if kn > S::ZERO { kn.recip() } else { S::ZERO };
        let kt = ma + mb + q.wt_a * q.rt_a + q.wt_b * q.rt_b;
        q.tangent_mass = if kt > S::ZERO { kt.recip() } else { S::ZERO };
        q.velocity_bias = dv + wb * q.rn_b - wa * q.rn_a;
        q.adjusted_separation = cp.separation - (q.nr_b - q.nr_a);
    }
}

/// The two-point block solver's matrices `K = [[k11, k12], [k12, k22]]` and `K⁻¹` for a
/// two-point contact whose per-point factors are prepared; sets `p.block` and returns true, or
/// returns false when the two points are nearly redundant (Box2D's condition-number guard,
/// k_maxConditionNumber = 1000: `k11² ≥ 1000 det K`). One division.
pub(crate) fn prepare_block<S: Scalar>(p: &mut Prepared<S>, ma: S, mb: S) -> bool {
    let (p1, p2) = (&p.points[0], &p.points[1]);
    let k11 = ma + mb + p1.wn_a * p1.rn_a + p1.wn_b * p1.rn_b;
    let k22 = ma + mb + p2.wn_a * p2.rn_a + p2.wn_b * p2.rn_b;
    let k12 = ma + mb + p1.wn_a * p2.rn_a + p1.wn_b * p2.rn_b;
    let det = k11 * k22 - k12 * k12;
    if k11 * k11 < S::from_int(1000) * det {
        let inv = det.recip();
        p.k = [k11, k12, k22];
        p.inv_k = [k22 * inv, -(k12 * inv), -(k12 * inv), k11 * inv];
        p.block = true;
        true
    } else {
        false
    }
}

/// A body as the passes see it (Box2D v3's `b2BodyState`): velocity, spin, and the
/// displacement and rotation since the start of the step, packed in one record so that a
/// contact reads each of its bodies from one place. The world gathers its arrays into these
/// before the passes and commits from them after.
///
/// Laid out as two rows of four values, `[v.x, v.y, w, spare]` and `[dp.x, dp.y, dq.c, dq.s]`,
/// 32-byte aligned: a batch gathers a row of each of its four bodies with one load each and
/// transposes them into fields of four lanes ([`gather_v`], [`gather_motion`]).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct BodyState<S: Scalar> {
    pub v: Vec2<S>,
    pub w: S,
    /// Unused: completes the velocity row (the passes write it with zero).
    pub spare: S,
    pub dp: Vec2<S>,
    pub dq: Rot<S>,
}

impl<S: Scalar> BodyState<S> {
    /// `[v.x, v.y, w, spare]`.
    #[inline(always)]
    fn vel_row(&self) -> &[S; 4] {
        // SAFETY: `repr(C)` of `Vec2<S>` (two `S`), `S`, `S`, `Vec2<S>`, `Rot<S>` (two `S`):
        // eight `S` in a row with no padding between fields of one type, so the first four
        // are a `[S; 4]` at the record's start.
        unsafe { &*(self as *const Self as *const [S; 4]) }
    }

    #[inline(always)]
    fn vel_row_mut(&mut self) -> &mut [S; 4] {
        // SAFETY: as `vel_row`.
        unsafe { &mut *(self as *mut Self as *mut [S; 4]) }
    }

    /// `[dp.x, dp.y, dq.c, dq.s]`.
    #[inline(always)]
    fn motion_row(&self) -> &[S; 4] {
        // SAFETY: as `vel_row`; the last four of the eight.
        unsafe { &*(self as *const Self as *const [S; 4]).add(1) }
    }

    #[inline(always)]
    fn motion_row_mut(&mut self) -> &mut [S; 4] {
        // SAFETY: as `motion_row`.
        unsafe { &mut *(self as *mut Self as *mut [S; 4]).add(1) }
    }
}

/// How a batch's contacts are solved: all contacts of a batch have the same number of points
/// and the same path, so a batch has no per-lane control flow.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub(crate) enum Kind {
    #[default]
    One,
    /// Two points solved one after the other (no block, or, in the soft step, an
    /// ill-conditioned pair).
    Two,
    /// Two points whose normal impulses are solved together (the 2.x block LCP).
    Block,
    /// The 2.x solver's ill-conditioned pair: the velocity passes use the first point only,
    /// position correction both (Box2D 2.x drops the redundant point from the velocity solve).
    Dropped,
}

impl Kind {
    pub(crate) fn of<S: Scalar>(c: &Contact<S>, p: &Prepared<S>) -> Kind {
        match (c.count, p.solve_count, p.block) {
            (2, 2, true) => Kind::Block,
            (2, 2, false) => Kind::Two,
            (2, _, _) => Kind::Dropped,
            _ => Kind::One,
        }
    }

    /// Points of the velocity passes.
    pub(crate) fn points(self) -> usize {
        match self {
            Kind::One | Kind::Dropped => 1,
            Kind::Two | Kind::Block => 2,
        }
    }

    /// Points of the contact (position correction, and the impulses stored back).
    pub(crate) fn all_points(self) -> usize {
        if self == Kind::One { 1 } else { 2 }
    }
}

/// One contact point in each lane: the fields of [`PreparedPoint`] the passes read, and the
/// impulses they accumulate (copied back to the contact cache after the step).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct Point<S> {
    pub rn_a: Wide<S>,
    pub rn_b: Wide<S>,
    pub nr_a: Wide<S>,
    pub nr_b: Wide<S>,
    /// The separation baseline (`adjusted_separation`).
    pub base: Wide<S>,
    pub normal_mass: Wide<S>,
    pub wn_a: Wide<S>,
    pub wn_b: Wide<S>,
    pub normal_impulse: Wide<S>,
    /// The normal impulse applied during this step, warm starts included (Box2D v3's
    /// `totalNormalImpulse`; zero when the batch is built): the soft step's restitution skips
    /// a point that pushed nothing. Per-step only, so it never goes back to the cache.
    pub total_normal_impulse: Wide<S>,
    pub rt_a: Wide<S>,
    pub rt_b: Wide<S>,
    pub tangent_mass: Wide<S>,
    pub wt_a: Wide<S>,
    pub wt_b: Wide<S>,
    pub tangent_impulse: Wide<S>,
    /// `velocity_bias`: the 2.x target normal velocity, or the soft step's approach speed.
    pub approach: Wide<S>,
}

/// Up to [`LANES`] contacts of one colour and one [`Kind`], solved in lockstep. An idle lane
/// (the colour had fewer contacts of that kind left) reads and writes the scratch body after
/// the box, with all coefficients zero.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct Batch<S> {
    pub kind: Kind,
    pub a: [u32; LANES],
    pub b: [u32; LANES],
    /// Where the passes write lane B's state: `b`, or the scratch body for a wall contact (the
    /// box moves as planned; no pass changes it) and an idle lane.
    pub b_store: [u32; LANES],
    /// The contact in the cache per lane (`u32::MAX`: idle).
    pub contact: [u32; LANES],
    pub wall: WideMask,
    pub n: WideVec<S>,
    pub n_a: WideVec<S>,
    pub n_b: WideVec<S>,
    pub t_a: WideVec<S>,
    pub t_b: WideVec<S>,
    pub i_a: Wide<S>,
    pub i_b: Wide<S>,
    pub friction: Wide<S>,
    pub restitution: Wide<S>,
    pub p: [Point<S>; 2],
    /// Block LCP: `K = [[k11, k12], [k12, k22]]` and `K⁻¹` (row-major).
    pub k: [Wide<S>; 3],
    pub inv_k: [Wide<S>; 4],
}

/// This step's contacts in batches of [`LANES`] contacts of one colour (so no two contacts of a
/// batch share a particle), in colour order, only the fields the passes use. Rebuilt each step
/// from the prepared contacts ([`Constraints::build`]); the impulses go back to the cache after
/// the step ([`Constraints::store_impulses`]), which is all of it that outlives the step.
#[derive(Clone, Debug, Default)]
pub struct Constraints<S: Scalar> {
    pub(crate) batches: Vec<Batch<S>>,
    /// Contact → (batch, lane).
    pub(crate) loc: Vec<(u32, u8)>,
    order: Vec<u32>,
    masks: Vec<u64>,
    colours: Vec<u8>,
    run: Vec<u32>,
}

/// The velocity and spin of each lane's body: one row per body, transposed.
#[inline(always)]
pub(crate) fn gather_v<R: Lanes>(state: &[BodyState<R::S>], idx: &[u32; LANES]) -> (V2<R>, R) {
    let row = |l: usize| state[idx[l] as usize].vel_row();
    let [x, y, w, _] = R::transpose([
        R::load_row(row(0)),
        R::load_row(row(1)),
        R::load_row(row(2)),
        R::load_row(row(3)),
    ]);
    (V2 { x, y }, w)
}

/// The displacement and rotation since the start of the step of each lane's body.
#[inline(always)]
pub(crate) fn gather_motion<R: Lanes>(
    state: &[BodyState<R::S>],
    idx: &[u32; LANES],
) -> (V2<R>, R, R) {
    let row = |l: usize| state[idx[l] as usize].motion_row();
    let [x, y, c, s] = R::transpose([
        R::load_row(row(0)),
        R::load_row(row(1)),
        R::load_row(row(2)),
        R::load_row(row(3)),
    ]);
    (V2 { x, y }, c, s)
}

/// Each lane's velocity and spin back to its body, lanes in order (idle lanes all write the
/// scratch body; nothing reads what they leave there).
#[inline(always)]
pub(crate) fn scatter_v<R: Lanes>(
    state: &mut [BodyState<R::S>],
    idx: &[u32; LANES],
    v: V2<R>,
    w: R,
) {
    let rows = R::transpose([v.x, v.y, w, R::zero()]);
    for (row, &i) in rows.into_iter().zip(idx) {
        row.store_row(state[i as usize].vel_row_mut());
    }
}

#[inline(always)]
pub(crate) fn scatter_motion<R: Lanes>(
    state: &mut [BodyState<R::S>],
    idx: &[u32; LANES],
    dp: V2<R>,
    c: R,
    s: R,
) {
    let rows = R::transpose([dp.x, dp.y, c, s]);
    for (row, &i) in rows.into_iter().zip(idx) {
        row.store_row(state[i as usize].motion_row_mut());
    }
}

impl<S: Scalar> Constraints<S> {
    /// Colour the contacts (see [`colour`]) and pack the prepared ones into batches: per colour,
    /// its contacts of each `Kind` in key order, [`LANES`] at a time; the overflow colour one
    /// contact per batch, in key order. `prepared[i]` belongs to `contacts[i]`. `bodies` is the
    /// number of particles; the state the passes get must hold them, the box, and one scratch
    /// body.
    pub fn build(&mut self, contacts: &[Contact<S>], prepared: &[Prepared<S>], bodies: usize) {
        debug_assert_eq!(contacts.len(), prepared.len());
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
        let kind_of = |i: u32| Kind::of(&contacts[i as usize], &prepared[i as usize]);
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
                &[
                    Some(Kind::One),
                    Some(Kind::Two),
                    Some(Kind::Block),
                    Some(Kind::Dropped),
                ]
            };
            let width = if col == OVERFLOW { 1 } else { LANES };
            for &kind in kinds {
                self.run.clear();
                self.run.extend(
                    self.order[start..end]
                        .iter()
                        .copied()
                        .filter(|&i| kind.is_none_or(|k| kind_of(i) == k)),
                );
                for chunk in self.run.chunks(width) {
                    // Filled in place: a batch is ≈ 2 KB, and building one on the stack cost
                    // a copy of it per batch.
                    let at = self.batches.len() as u32;
                    self.batches.push(Batch::default());
                    let g = &mut self.batches[at as usize];
                    g.kind = kind.unwrap_or_else(|| kind_of(chunk[0]));
                    g.a = [scratch; LANES];
                    g.b = [scratch; LANES];
                    g.b_store = [scratch; LANES];
                    g.contact = [u32::MAX; LANES];
                    for (l, &i) in chunk.iter().enumerate() {
                        self.loc[i as usize] = (at, l as u8);
                        pack(g, l, i, &contacts[i as usize], &prepared[i as usize]);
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
                for (cp, p) in c.points[..g.kind.all_points()].iter_mut().zip(&g.p) {
                    cp.normal_impulse = p.normal_impulse.0[l];
                    cp.tangent_impulse = p.tangent_impulse.0[l];
                }
            }
        }
    }

    /// Apply the accumulated impulses (the 2.x solver once per step, the soft step at the
    /// start of every sub-step), in solve order.
    pub fn warm_start(&mut self, state: &mut [BodyState<S>]) {
        match simd::active() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `active` gives the AVX2 path only where the processor has AVX2.
            Path::Avx2 => unsafe { warm_start_avx2(self, state) },
            #[cfg(target_arch = "x86_64")]
            Path::Sse2 => warm_start_with::<S::Sse2>(self, state),
            _ => warm_start_with::<Wide<S>>(self, state),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn warm_start_avx2<S: Scalar>(cs: &mut Constraints<S>, state: &mut [BodyState<S>]) {
    warm_start_with::<S::Avx2>(cs, state)
}

#[inline(always)]
fn warm_start_with<R: Lanes>(cs: &mut Constraints<R::S>, state: &mut [BodyState<R::S>]) {
    for g in &mut cs.batches {
        let (mut va, mut wa) = gather_v::<R>(state, &g.a);
        let (mut vb, mut wb) = gather_v::<R>(state, &g.b);
        let (n_a, n_b, t_a, t_b) = (g.n_a.load(), g.n_b.load(), g.t_a.load(), g.t_b.load());
        for p in &mut g.p[..g.kind.points()] {
            let (ln, lt): (R, R) = (p.normal_impulse.get::<R>(), p.tangent_impulse.get::<R>());
            (p.total_normal_impulse.get::<R>() + ln).store(&mut p.total_normal_impulse);
            va -= n_a.scale(ln) + t_a.scale(lt);
            vb += n_b.scale(ln) + t_b.scale(lt);
            wa = wa - (p.wn_a.get::<R>() * ln + p.wt_a.get::<R>() * lt);
            wb = wb + (p.wn_b.get::<R>() * ln + p.wt_b.get::<R>() * lt);
        }
        scatter_v(state, &g.a, va, wa);
        scatter_v(state, &g.b_store, vb, wb);
    }
}

/// Contact `i` of the cache, prepared, into lane `l` of a batch. A dropped second point (Box2D
/// 2.x) starts, and goes back to the cache, with zero impulses.
fn pack<S: Scalar>(g: &mut Batch<S>, l: usize, i: u32, c: &Contact<S>, q: &Prepared<S>) {
    let wall = c.is_wall();
    g.a[l] = c.a;
    g.b[l] = c.b;
    if !wall {
        g.b_store[l] = c.b;
    }
    g.contact[l] = i;
    g.wall.set(l, wall);
    g.n.set(l, c.normal);
    g.n_a.set(l, q.n_a);
    g.n_b.set(l, q.n_b);
    g.t_a.set(l, q.t_a);
    g.t_b.set(l, q.t_b);
    g.i_a.0[l] = q.i_a;
    g.i_b.0[l] = q.i_b;
    g.friction.0[l] = c.friction;
    g.restitution.0[l] = c.restitution;
    for (k, &v) in g.k.iter_mut().zip(&q.k) {
        k.0[l] = v;
    }
    for (k, &v) in g.inv_k.iter_mut().zip(&q.inv_k) {
        k.0[l] = v;
    }
    let solved = q.solve_count as usize;
    for (j, ((p, cp), qp)) in
        g.p.iter_mut()
            .zip(&c.points[..c.count as usize])
            .zip(&q.points)
            .enumerate()
    {
        p.rn_a.0[l] = qp.rn_a;
        p.rn_b.0[l] = qp.rn_b;
        p.nr_a.0[l] = qp.nr_a;
        p.nr_b.0[l] = qp.nr_b;
        p.base.0[l] = qp.adjusted_separation;
        p.normal_mass.0[l] = qp.normal_mass;
        p.wn_a.0[l] = qp.wn_a;
        p.wn_b.0[l] = qp.wn_b;
        p.rt_a.0[l] = qp.rt_a;
        p.rt_b.0[l] = qp.rt_b;
        p.tangent_mass.0[l] = qp.tangent_mass;
        p.wt_a.0[l] = qp.wt_a;
        p.wt_b.0[l] = qp.wt_b;
        p.approach.0[l] = qp.velocity_bias;
        if j < solved {
            p.normal_impulse.0[l] = cp.normal_impulse;
            p.tangent_impulse.0[l] = cp.tangent_impulse;
        }
    }
}

/// The 2.x two-point LCP ([`block_lcp_scalar`]) lane by lane, with selects in place of its
/// enumeration's early exits (each lane takes the first valid case, as the scalar code does),
/// for the target normal velocities `bias`: applies the change of the two normal impulses to
/// the velocities (a wall contact's B side changes by exact zeros and is not stored) and
/// returns the new impulses.
#[inline(always)]
pub(crate) fn block_lcp<R: Lanes>(
    g: &Batch<R::S>,
    bias: [R; 2],
    va: &mut V2<R>,
    vb: &mut V2<R>,
    wa: &mut R,
    wb: &mut R,
) -> [R; 2] {
    let z = R::zero();
    let [p1, p2] = &g.p;
    let (a1, a2) = (p1.normal_impulse.get::<R>(), p2.normal_impulse.get::<R>());
    let dv = g.n.load().dot(*vb - *va);
    let vn1 = dv + *wb * p1.rn_b.get::<R>() - *wa * p1.rn_a.get::<R>();
    let vn2 = dv + *wb * p2.rn_b.get::<R>() - *wa * p2.rn_a.get::<R>();
    let (k11, k12, k22) = (g.k[0].get::<R>(), g.k[1].get::<R>(), g.k[2].get::<R>());
    let (i11, i12, i21, i22) = (
        g.inv_k[0].get::<R>(),
        g.inv_k[1].get::<R>(),
        g.inv_k[2].get::<R>(),
        g.inv_k[3].get::<R>(),
    );
    let bx = vn1 - bias[0] - (k11 * a1 + k12 * a2);
    let by = vn2 - bias[1] - (k12 * a1 + k22 * a2);
    // Both active; point 1 only; point 2 only; neither; else keep the impulses. A resting
    // flat contact has both points active in every lane, and then the other cases' selects
    // would all pick the first: skip them.
    let both = (-(i11 * bx + i12 * by), -(i21 * bx + i22 * by));
    let ok_both = R::and(both.0.ge(z), both.1.ge(z));
    let (x1, x2) = if R::all(ok_both) {
        both
    } else {
        let only1 = -(p1.normal_mass.get::<R>() * bx);
        let ok1 = R::and(only1.ge(z), (k12 * only1 + by).ge(z));
        let only2 = -(p2.normal_mass.get::<R>() * by);
        let ok2 = R::and(only2.ge(z), (k12 * only2 + bx).ge(z));
        let ok0 = R::and(bx.ge(z), by.ge(z));
        (
            R::select(
                ok_both,
                both.0,
                R::select(ok1, only1, R::select(ok2, z, R::select(ok0, z, a1))),
            ),
            R::select(
                ok_both,
                both.1,
                R::select(ok1, z, R::select(ok2, only2, R::select(ok0, z, a2))),
            ),
        )
    };
    let (d1, d2) = (x1 - a1, x2 - a2);
    let d = d1 + d2;
    *va -= g.n_a.load().scale(d);
    *vb += g.n_b.load().scale(d);
    *wa = *wa - (p1.wn_a.get::<R>() * d1 + p2.wn_a.get::<R>() * d2);
    *wb = *wb + (p1.wn_b.get::<R>() * d1 + p2.wn_b.get::<R>() * d2);
    [x1, x2]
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

/// The two-point normal LCP on plain values (the soft step's restitution pass, one contact at a
/// time; [`block_lcp`] is the same lane by lane): applies the change of the two normal impulses
/// to the velocities and returns the new impulses.
#[inline(always)]
pub(crate) fn block_lcp_scalar<S: Scalar>(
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
    fn crowded_contacts() -> (Vec<Contact<Fx>>, Vec<Prepared<Fx>>) {
        let mut cs = Vec::new();
        for b in 1..=70u32 {
            let c = Contact::<Fx> {
                a: 0,
                other: b,
                b,
                count: if b % 3 == 0 { 1 } else { 2 },
                ..Default::default()
            };
            let p = Prepared::<Fx> {
                block: c.count == 2 && b % 2 == 0,
                solve_count: if c.count == 2 && b % 5 == 1 {
                    1
                } else {
                    c.count
                },
                ..Default::default()
            };
            cs.push((c, p));
        }
        for a in 1..=10u32 {
            let c = Contact::<Fx> {
                a,
                other: crate::contact::WALL_FLOOR,
                b: 71,
                count: 1,
                ..Default::default()
            };
            cs.push((
                c,
                Prepared {
                    solve_count: 1,
                    ..Default::default()
                },
            ));
        }
        cs.sort_by_key(|(c, _)| c.key());
        cs.into_iter().unzip()
    }

    #[test]
    fn batches_share_no_particle_and_the_overflow_colour_keeps_key_order() {
        let (cs, ps) = crowded_contacts();
        let mut k = Constraints::<Fx>::default();
        k.build(&cs, &ps, 71);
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
                assert_eq!(g.kind, Kind::of(&cs[i], &ps[i]));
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
            .map(|&i| Kind::of(&cs[i as usize], &ps[i as usize]))
            .collect();
        assert!(
            kinds.contains(&Kind::One) && kinds.contains(&Kind::Block),
            "{kinds:?}"
        );
        assert!(k.batches.iter().any(|g| g.kind == Kind::Dropped));
    }
}
