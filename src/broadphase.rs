//! Broad phase: candidate pairs for a tall narrow box, by sort and sweep along y.
//!
//! Bodies are kept sorted by the bottom of their bounding box; sweeping that order, each body
//! is compared only with the bodies whose bottom lies below its own top, and a pair is a
//! candidate when the boxes also overlap in x. The sort is an insertion sort over the previous
//! step's order, which is nearly sorted, so it costs O(n + moves). Ties are broken by body
//! index, so the order — and the pair list, which is then sorted by (i, j) — is a pure
//! function of the current positions: no history leaks into the result, and nothing here needs
//! to be saved in a checkpoint.
//!
//! The pairs come out of the sweep in sweep order and leave sorted by key: a counting sort by
//! the first body (one count per body, prefix sums, one scatter), then an insertion sort of each
//! body's few partners. It gives exactly the order `sort_unstable` gave (keys are distinct) in
//! O(n + pairs): measured under callgrind, the general sort was 2.8 % of a soft step's
//! instructions (500 hexagons, f64).

use crate::num::{Scalar, Vec2};

/// Reused buffers of the sort and sweep (nothing here is simulation state).
#[derive(Clone, Debug, Default)]
pub struct SweepAndPrune<S> {
    order: Vec<u32>,
    /// Each body's bottom `y − extent`, by body.
    bottom: Vec<S>,
    /// In sweep order: the bottom, the centre's x and the extent of each body, so that the
    /// sweep reads contiguous memory.
    sorted: Vec<(S, S, S)>,
    /// The sweep's pairs, unsorted, and per body the start of its run in the sorted list.
    swept: Vec<u64>,
    start: Vec<u32>,
}

impl<S: Scalar> SweepAndPrune<S> {
    /// All pairs `(i, j)`, `i < j`, whose boxes `centre ± extent` overlap, as keys
    /// `(i << 32) | j`, sorted ascending, written into `out`.
    pub fn pairs(&mut self, pos: &[Vec2<S>], extent: &[S], out: &mut Vec<u64>) {
        let n = pos.len();
        if self.order.len() != n {
            self.order.clear();
            self.order.extend(0..n as u32);
        }
        self.bottom.clear();
        self.bottom
            .extend(pos.iter().zip(extent).map(|(p, &e)| p.y - e));
        let bottom = &self.bottom;
        let before = |a: u32, b: u32| {
            let (ya, yb) = (bottom[a as usize], bottom[b as usize]);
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
        self.sorted.clear();
        self.sorted.extend(
            self.order
                .iter()
                .map(|&i| (bottom[i as usize], pos[i as usize].x, extent[i as usize])),
        );
        self.swept.clear();
        for k in 0..n {
            let i = self.order[k];
            let (pi, ei) = (pos[i as usize], extent[i as usize]);
            let top = pi.y + ei;
            for (m, &(bj, xj, ej)) in self.sorted[k + 1..].iter().enumerate() {
                if bj > top {
                    break;
                }
                if (xj - pi.x).abs() <= ei + ej {
                    let j = self.order[k + 1 + m];
                    let (a, b) = if i < j { (i, j) } else { (j, i) };
                    self.swept.push(((a as u64) << 32) | b as u64);
                }
            }
        }
        sort_keys(&self.swept, n, &mut self.start, out);
    }
}

/// `keys` (distinct `(i << 32) | j` with `i < n`) into `out`, ascending.
///
/// Counting sort by `i` (stable scatter into per-`i` runs), then insertion sort within each
/// run by `j`; a body has a handful of partners, so the second pass is linear in practice.
fn sort_keys(keys: &[u64], n: usize, start: &mut Vec<u32>, out: &mut Vec<u64>) {
    start.clear();
    start.resize(n + 1, 0);
    for &k in keys {
        start[(k >> 32) as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    out.clear();
    out.resize(keys.len(), 0);
    // Scatter: `start[i]` is the next free slot of run i while filling...
    for &k in keys {
        let slot = &mut start[(k >> 32) as usize];
        out[*slot as usize] = k;
        *slot += 1;
    }
    // ...and then the end of run i, which is the start of run i + 1.
    let mut begin = 0;
    for &end in &start[..n] {
        let run = &mut out[begin..end as usize];
        for m in 1..run.len() {
            let v = run[m];
            let mut j = m;
            while j > 0 && run[j - 1] > v {
                run[j] = run[j - 1];
                j -= 1;
            }
            run[j] = v;
        }
        begin = end as usize;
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

    #[test]
    fn the_key_sort_is_the_general_sort() {
        let mut rng = Pcg32::new(9, 1);
        let (mut start, mut out) = (Vec::new(), Vec::new());
        for n in [1usize, 2, 7, 300] {
            for len in [0usize, 1, 5, 2000] {
                let mut keys: Vec<u64> = (0..len)
                    .map(|_| {
                        let i = rng.next_u32() as u64 % n as u64;
                        (i << 32) | rng.next_u32() as u64
                    })
                    .collect();
                keys.sort_unstable();
                keys.dedup();
                // A scrambled order (reversed, then every other key swapped with its neighbour).
                keys.reverse();
                for m in (1..keys.len()).step_by(2) {
                    keys.swap(m - 1, m);
                }
                let mut want = keys.clone();
                want.sort_unstable();
                sort_keys(&keys, n, &mut start, &mut out);
                assert_eq!(out, want, "n {n}, {len} keys");
            }
        }
    }
}
