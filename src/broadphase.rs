//! Broad phase: candidate pairs for a tall narrow box, by sort and sweep along y.
//!
//! Bodies are kept sorted by the bottom of their bounding box; sweeping that order, each body
//! is compared only with the bodies whose bottom lies below its own top, and a pair is a
//! candidate when the boxes also overlap in x. The sort is an insertion sort over the previous
//! step's order, which is nearly sorted, so it costs O(n + moves). Ties are broken by body
//! index, so the order — and the pair list, which is then sorted by (i, j) — is a pure
//! function of the current positions: no history leaks into the result, and nothing here needs
//! to be saved in a checkpoint.

use crate::num::{Scalar, Vec2};

/// Reused buffers of the sort and sweep (nothing here is simulation state).
#[derive(Clone, Debug, Default)]
pub struct SweepAndPrune {
    order: Vec<u32>,
}

impl SweepAndPrune {
    /// All pairs `(i, j)`, `i < j`, whose boxes `centre ± extent` overlap, as keys
    /// `(i << 32) | j`, sorted ascending, written into `out`.
    pub fn pairs<S: Scalar>(&mut self, pos: &[Vec2<S>], extent: &[S], out: &mut Vec<u64>) {
        let n = pos.len();
        out.clear();
        if self.order.len() != n {
            self.order.clear();
            self.order.extend(0..n as u32);
        }
        let bottom = |i: u32| pos[i as usize].y - extent[i as usize];
        let before = |a: u32, b: u32| {
            let (ya, yb) = (bottom(a), bottom(b));
            ya < yb || (ya == yb && a < b)
        };
        // Insertion sort of the previous order.
        for k in 1..n {
            let v = self.order[k];
            let mut j = k;
            while j > 0 && before(v, self.order[j - 1]) {
                self.order[j] = self.order[j - 1];
                j -= 1;
            }
            self.order[j] = v;
        }
        for k in 0..n {
            let i = self.order[k];
            let (pi, ei) = (pos[i as usize], extent[i as usize]);
            let top = pi.y + ei;
            for &j in &self.order[k + 1..] {
                let (pj, ej) = (pos[j as usize], extent[j as usize]);
                if pj.y - ej > top {
                    break;
                }
                if (pj.x - pi.x).abs() <= ei + ej {
                    let (a, b) = if i < j { (i, j) } else { (j, i) };
                    out.push(((a as u64) << 32) | b as u64);
                }
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;
    use crate::rng::Pcg32;

    #[test]
    fn matches_brute_force_and_ignores_history() {
        let mut rng = Pcg32::new(3, 0);
        let mut sap = SweepAndPrune::default();
        for round in 0..20 {
            let n = 200;
            let pos: Vec<Vec2<Fx>> = (0..n)
                .map(|_| {
                    Vec2::new(
                        rng.uniform(Fx::ZERO, Fx::from_int(25)),
                        rng.uniform(Fx::ZERO, Fx::from_int(60)),
                    )
                })
                .collect();
            let ext = vec![Fx::from_f64(1.02); n];
            let mut got = Vec::new();
            sap.pairs(&pos, &ext, &mut got);
            let mut fresh = Vec::new();
            SweepAndPrune::default().pairs(&pos, &ext, &mut fresh);
            assert_eq!(
                got, fresh,
                "round {round}: result depends on the previous order"
            );
            let mut want = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let d = pos[j] - pos[i];
                    if d.x.abs() <= ext[i] + ext[j] && d.y.abs() <= ext[i] + ext[j] {
                        want.push(((i as u64) << 32) | j as u64);
                    }
                }
            }
            assert_eq!(got, want, "round {round}");
        }
    }
}
