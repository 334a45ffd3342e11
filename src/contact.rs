//! The contact cache: one entry per touching pair (particle–particle or particle–wall) with
//! this step's manifold (normal, points, separations) and the impulses accumulated on each
//! point (the warm start). The list is kept sorted by key `(a, other)`; each step's new list is
//! matched against the previous one by a merge of the two sorted lists (no hashing), and
//! impulses carry over for every point whose feature id persists — or, for a deeply
//! overlapping pair none of whose ids persists, as the old points' total shared evenly
//! (`Contact::inherit` says why).
//!
//! Only the key, the point ids and the two impulses per point shape the future (everything
//! else is recomputed from positions at the start of each step); they are what the state hash
//! and the checkpoint record. What the solvers derive from an entry for one step (anchors,
//! effective masses, biases) is not here: it is `constraint::Prepared`, rebuilt every step.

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
    /// The manifold point in world coordinates, at the start of the step.
    pub point: Vec2<S>,
    /// Accumulated normal impulse (warm-start cache).
    pub normal_impulse: S,
    /// Accumulated friction impulse (warm-start cache).
    pub tangent_impulse: S,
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
    pub friction: S,
    pub restitution: S,
    pub count: u8,
    pub points: [ContactPoint<S>; 2],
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
            ..Default::default()
        };
        for (p, mp) in c.points.iter_mut().zip(m.points()) {
            p.id = mp.id;
            p.separation = mp.separation;
            p.point = mp.point;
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

    /// Warm-start from last step's contact of the same pair: each point takes the impulses of
    /// the old point with its feature id. If no id persists and the pair is overlapping by
    /// more than `deep` (when given), the new points share the old points' total impulses
    /// evenly instead.
    ///
    /// Why the fallback: at a deep overlap between many-sided polygons several faces are
    /// within the SAT tie tolerance, so the reference and incident faces — and with them the
    /// feature ids — change from step to step. Matching by id alone then drops the warm start
    /// of exactly the contacts that carry a pile's weight, the solver's 20 sweeps cannot
    /// rebuild the impulse of a 40-layer column each step, and the pile sinks into itself
    /// (measured: 500 14-gons after a Γ = 12 landing kept the id of 12 % of their points
    /// deeper than 0.1 r, against 99.6–100 % of all points in a resting pile, and crept to
    /// φ ≈ 0.97). Shallow contacts keep Box2D 2.x's id-only rule; the fallback uses only the
    /// cached ids and impulses, which the checkpoint and the state hash already cover.
    pub fn inherit(&mut self, old: &Contact<S>, deep: Option<S>) {
        let mut matched = false;
        let mut deepest = S::ZERO;
        for p in &mut self.points[..self.count as usize] {
            deepest = deepest.min(p.separation);
            if let Some(q) = old.points[..old.count as usize]
                .iter()
                .find(|q| q.id == p.id)
            {
                p.normal_impulse = q.normal_impulse;
                p.tangent_impulse = q.tangent_impulse;
                matched = true;
            }
        }
        let Some(deep) = deep else { return };
        if matched || deepest >= -deep || old.count == 0 {
            return;
        }
        let olds = &old.points[..old.count as usize];
        let (mut ln, mut lt) = (S::ZERO, S::ZERO);
        for q in olds {
            ln += q.normal_impulse;
            lt += q.tangent_impulse;
        }
        if self.count == 2 {
            (ln, lt) = (ln * S::HALF, lt * S::HALF);
        }
        for p in &mut self.points[..self.count as usize] {
            p.normal_impulse = ln;
            p.tangent_impulse = lt;
        }
    }
}

/// Match `new` (sorted by key) against `old` (sorted by key), warm-starting every persisting
/// point (see `Contact::inherit`; `deep` is its overlap threshold, `None` for id-only
/// matching). A linear merge: O(|new| + |old|), independent of any hashing.
pub fn carry_over<S: Scalar>(new: &mut [Contact<S>], old: &[Contact<S>], deep: Option<S>) {
    let mut j = 0;
    for c in new.iter_mut() {
        let k = c.key();
        while j < old.len() && old[j].key() < k {
            j += 1;
        }
        if j < old.len() && old[j].key() == k {
            c.inherit(&old[j], deep);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;

    fn contact(ids: &[u16], sep: f64, impulses: &[(f64, f64)]) -> Contact<Fx> {
        let mut c = Contact::<Fx> {
            count: ids.len() as u8,
            ..Default::default()
        };
        for (k, p) in c.points[..ids.len()].iter_mut().enumerate() {
            p.id = FeatureId(ids[k]);
            p.separation = Fx::from_f64(sep);
            if let Some(&(n, t)) = impulses.get(k) {
                p.normal_impulse = Fx::from_f64(n);
                p.tangent_impulse = Fx::from_f64(t);
            }
        }
        c
    }

    fn impulses(c: &Contact<Fx>) -> Vec<(f64, f64)> {
        c.points[..c.count as usize]
            .iter()
            .map(|p| (p.normal_impulse.to_f64(), p.tangent_impulse.to_f64()))
            .collect()
    }

    #[test]
    fn an_entry_holds_the_manifold_and_the_impulses_only() {
        // ARCHITECTURE.md quotes this size (536 bytes with the per-step solver data inside).
        assert_eq!(core::mem::size_of::<Contact<Fx>>(), 144);
    }

    #[test]
    fn a_persisting_id_keeps_its_own_impulses() {
        let old = contact(&[1, 2], -0.3, &[(0.5, 0.125), (0.25, -0.125)]);
        let mut new = contact(&[2, 7], -0.3, &[]);
        new.inherit(&old, Some(Fx::from_f64(0.02)));
        assert_eq!(impulses(&new), vec![(0.25, -0.125), (0.0, 0.0)]);
    }

    #[test]
    fn a_deep_pair_whose_ids_all_changed_shares_the_old_total() {
        let old = contact(&[1, 2], -0.3, &[(0.5, 0.125), (0.25, -0.0625)]);
        let mut two = contact(&[5, 6], -0.3, &[]);
        two.inherit(&old, Some(Fx::from_f64(0.02)));
        assert_eq!(impulses(&two), vec![(0.375, 0.03125), (0.375, 0.03125)]);
        let mut one = contact(&[9], -0.3, &[]);
        one.inherit(&old, Some(Fx::from_f64(0.02)));
        assert_eq!(impulses(&one), vec![(0.75, 0.0625)]);
    }

    #[test]
    fn without_the_deep_rule_a_deep_pair_whose_ids_changed_starts_cold() {
        let old = contact(&[1, 2], -0.3, &[(0.5, 0.125), (0.25, -0.0625)]);
        let mut new = contact(&[5, 6], -0.3, &[]);
        new.inherit(&old, None);
        assert_eq!(impulses(&new), vec![(0.0, 0.0), (0.0, 0.0)]);
        let mut kept = contact(&[2, 6], -0.3, &[]);
        kept.inherit(&old, None);
        assert_eq!(impulses(&kept), vec![(0.25, -0.0625), (0.0, 0.0)]);
    }

    #[test]
    fn a_shallow_pair_whose_ids_changed_starts_cold_as_in_box2d() {
        let old = contact(&[1, 2], -0.01, &[(0.5, 0.125), (0.25, -0.0625)]);
        let mut new = contact(&[5, 6], -0.01, &[]);
        new.inherit(&old, Some(Fx::from_f64(0.02)));
        assert_eq!(impulses(&new), vec![(0.0, 0.0), (0.0, 0.0)]);
    }
}
