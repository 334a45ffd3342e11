//! A contact: one touching pair (particle–particle or particle–wall) with its manifold points,
//! the impulses accumulated on each point (the warm-start cache), and the per-step solver data
//! derived from them. The list of contacts is kept sorted by key `(a, other)`; each step's new
//! list is matched against the previous one by a merge of the two sorted lists (no hashing),
//! and impulses carry over for every point whose feature id persists.
//!
//! Only the key, the point ids and the two impulses per point shape the future (everything
//! else is recomputed from positions at the start of each step); they are what the state hash
//! and the checkpoint record.

use crate::collide::{FeatureId, Manifold};
use crate::num::{Scalar, Vec2};

/// `other` ids of the three walls (particle ids are below these).
pub const WALL_FLOOR: u32 = u32::MAX - 2;
pub const WALL_LEFT: u32 = u32::MAX - 1;
pub const WALL_RIGHT: u32 = u32::MAX;

/// One manifold point of a contact.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct ContactPoint<S> {
    pub id: FeatureId,
    /// Separation at the start of the step (negative = penetration).
    pub separation: S,
    /// Accumulated normal impulse (warm-start cache).
    pub normal_impulse: S,
    /// Accumulated friction impulse (warm-start cache).
    pub tangent_impulse: S,
    // --- per-step solver data, recomputed in the pre-step ---
    /// Anchor relative to body A's centre (world orientation).
    pub r_a: Vec2<S>,
    /// Anchor relative to body B's centre (or the box's reference point).
    pub r_b: Vec2<S>,
    /// `r_a × n`, `r_b × n`: how a spin moves the anchors along the normal.
    pub rn_a: S,
    pub rn_b: S,
    /// `r_a × t`, `r_b × t`: the same along the tangent.
    pub rt_a: S,
    pub rt_b: S,
    /// Angular velocity change per unit impulse along n (`i_a·rn_a`, `i_b·rn_b`) and along t.
    pub wn_a: S,
    pub wn_b: S,
    pub wt_a: S,
    pub wt_b: S,
    pub normal_mass: S,
    pub tangent_mass: S,
    /// Target normal velocity (restitution) or, for a speculative point, the allowed approach.
    pub velocity_bias: S,
    /// `separation − n·(r_b − r_a)`: with the bodies' displacements since the start of the
    /// step, gives the current separation without re-running the narrow phase.
    pub adjusted_separation: S,
}

/// A touching pair.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Contact<S> {
    /// The particle (the lower index of a particle pair).
    pub a: u32,
    /// The other particle, or `WALL_FLOOR` / `WALL_LEFT` / `WALL_RIGHT`.
    pub other: u32,
    /// Index of body B in the solver's arrays (the box, after the particles, for walls).
    pub b: u32,
    pub normal: Vec2<S>,
    /// Linear velocity change per unit impulse along the normal (`m_a⁻¹·n`, `m_b⁻¹·n`) and
    /// along the tangent `t = (n.y, −n.x)`.
    pub n_a: Vec2<S>,
    pub n_b: Vec2<S>,
    pub t_a: Vec2<S>,
    pub t_b: Vec2<S>,
    pub friction: S,
    pub restitution: S,
    pub count: u8,
    /// Points the velocity solver uses (the block solver may drop a redundant second point).
    pub solve_count: u8,
    pub points: [ContactPoint<S>; 2],
    /// Whether the two normal impulses are solved together this step.
    pub block: bool,
    /// Block solver: `K = [[k11, k12], [k12, k22]]` and its inverse (row-major).
    pub k: [S; 3],
    pub inv_k: [S; 4],
}

impl<S: Scalar> Contact<S> {
    /// A new contact from a manifold, with no impulses yet.
    pub fn from_manifold(
        a: u32,
        other: u32,
        b: u32,
        m: &Manifold<S>,
        friction: S,
        restitution: S,
    ) -> Self {
        let mut c = Contact {
            a,
            other,
            b,
            normal: m.normal,
            friction,
            restitution,
            count: m.count as u8,
            solve_count: m.count as u8,
            ..Default::default()
        };
        for (p, mp) in c.points.iter_mut().zip(m.points()) {
            p.id = mp.id;
            p.separation = mp.separation;
            // r_a temporarily holds the world point; the pre-step turns it into an anchor.
            p.r_a = mp.point;
        }
        c
    }

    #[inline]
    pub fn key(&self) -> u64 {
        ((self.a as u64) << 32) | self.other as u64
    }

    pub fn is_wall(&self) -> bool {
        self.other >= WALL_FLOOR
    }

    /// Carry the accumulated impulses of `old` (the same pair last step) over to every point
    /// whose feature id persists.
    pub fn inherit(&mut self, old: &Contact<S>) {
        for p in &mut self.points[..self.count as usize] {
            if let Some(q) = old.points[..old.count as usize]
                .iter()
                .find(|q| q.id == p.id)
            {
                p.normal_impulse = q.normal_impulse;
                p.tangent_impulse = q.tangent_impulse;
            }
        }
    }
}

/// Match `new` (sorted by key) against `old` (sorted by key), warm-starting every persisting
/// point. A linear merge: O(|new| + |old|), independent of any hashing.
pub fn carry_over<S: Scalar>(new: &mut [Contact<S>], old: &[Contact<S>]) {
    let mut j = 0;
    for c in new.iter_mut() {
        let k = c.key();
        while j < old.len() && old[j].key() < k {
            j += 1;
        }
        if j < old.len() && old[j].key() == k {
            c.inherit(&old[j]);
        }
    }
}
