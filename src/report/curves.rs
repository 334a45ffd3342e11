//! φ(Γ) curves of ensembles: one shape's K independent piles (runs of one scene but for the
//! deposition seed, so their schedules match level for level), held level by level with each
//! pile's mean, τ-corrected SEM, Δφ and averaged taps. Every level statistic a claim uses is
//! computed per pile at level positions chosen on the ensemble's mean curve, then combined
//! across piles ([`ensemble::across_piles`]): with K ≥ 2 its error is the spread between
//! piles, with K = 1 the pile's own (within-pile, labelled, never deciding).
//!
//! For a one-pile curve each level also carries the seed-to-seed spread measured elsewhere
//! ([`spread`]), from which a power statement says how many piles would decide.
#![allow(clippy::float_arithmetic)]

use super::ensemble::{self, Estimate};
use super::spread::{self, PileSpread};
use super::{LevelRow, Role, RunData, shape_label, sides_key};
use crate::protocol::schedule::Branch;
use crate::shape::ShapeKind;

/// One pile's data at one level.
#[derive(Clone, Debug, PartialEq)]
pub struct PileLevel {
    pub mean: f64,
    /// The τ-corrected standard error of `mean` from this pile's taps.
    pub sem: f64,
    /// Δφ: the standard deviation of φ over the level's averaged taps.
    pub std: f64,
    /// The averaged taps' φ, in tap order.
    pub taps: Vec<f64>,
}

/// One level of a curve: the same schedule level in every pile.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveLevel {
    /// The level's index in the schedule.
    pub index: usize,
    pub gamma: f64,
    pub branch: Branch,
    /// Averaged taps per pile (the fewest of any pile).
    pub n: usize,
    pub piles: Vec<PileLevel>,
    /// The seed-to-seed spread assumed for a power statement (see [`spread`]).
    pub prior: PileSpread,
}

impl CurveLevel {
    /// The ensemble's mean φ: the mean of the piles' means.
    pub fn mean(&self) -> f64 {
        self.piles.iter().map(|p| p.mean).sum::<f64>() / self.piles.len() as f64
    }
    /// The ensemble's mean Δφ.
    pub fn std(&self) -> f64 {
        self.piles.iter().map(|p| p.std).sum::<f64>() / self.piles.len() as f64
    }
    /// The level's mean φ with its error.
    pub fn estimate(&self) -> Estimate {
        let (v, w): (Vec<f64>, Vec<f64>) = self.piles.iter().map(|p| (p.mean, p.sem)).unzip();
        ensemble::across_piles(&v, &w)
    }
}

/// A shape's ensemble curve: one role (coarse, fine or anneal), K piles.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub shape: ShapeKind,
    /// The piles' run names, pile order.
    pub runs: Vec<String>,
    /// Levels with an averaged tap in every pile, in schedule order.
    pub levels: Vec<CurveLevel>,
    /// Taps of all piles, and of them unsettled and settled on a pile too thin for φ.
    pub taps: usize,
    pub unsettled: usize,
    pub thin: usize,
    /// Every pile has its taps (taps.csv): the single taps' φ behind each level. False for
    /// data that hold only the levels (a figure set whose taps are not committed): then the
    /// statistics of single taps are not measured and the claims on them are not tested.
    pub per_tap: bool,
}

impl Curve {
    /// The curve of `piles` (runs of one shape and schedule); `None` without a level that
    /// every pile measured.
    pub fn of(piles: &[&RunData]) -> Option<Curve> {
        let first = piles.first()?;
        let row = |r: &RunData, index: usize| -> Option<LevelRow> {
            r.levels
                .iter()
                .find(|l| l.level == index && l.n > 0)
                .cloned()
        };
        let levels: Vec<CurveLevel> = first
            .levels
            .iter()
            .filter(|l| l.n > 0)
            .filter_map(|l| {
                let rows: Vec<LevelRow> = piles
                    .iter()
                    .map(|r| row(r, l.level))
                    .collect::<Option<_>>()?;
                Some(CurveLevel {
                    index: l.level,
                    gamma: l.gamma,
                    branch: l.branch,
                    n: rows.iter().map(|r| r.n).min().unwrap_or(0),
                    piles: rows
                        .iter()
                        .zip(piles)
                        .map(|(row, r)| PileLevel {
                            mean: row.mean,
                            sem: row.sem_corr,
                            std: row.std,
                            taps: r.level_taps(l.level),
                        })
                        .collect(),
                    prior: spread::pile_spread(first.shape, l.gamma),
                })
            })
            .collect();
        if levels.is_empty() {
            return None;
        }
        Some(Curve {
            shape: first.shape,
            runs: piles.iter().map(|r| r.name.clone()).collect(),
            levels,
            taps: piles.iter().map(|r| r.taps.len()).sum(),
            unsettled: piles
                .iter()
                .map(|r| r.taps.iter().filter(|t| !t.settled).count())
                .sum(),
            thin: piles
                .iter()
                .map(|r| r.taps.iter().filter(|t| t.settled && t.thin).count())
                .sum(),
            per_tap: piles.iter().all(|r| !r.taps.is_empty()),
        })
    }

    /// Independent piles.
    pub fn k(&self) -> usize {
        self.levels.first().map_or(0, |l| l.piles.len())
    }
    pub fn label(&self) -> String {
        shape_label(self.shape)
    }
    pub fn sides(&self) -> Option<u8> {
        self.shape.sides()
    }
    /// The first pile's run name, and "× K" for an ensemble.
    pub fn name(&self) -> String {
        match self.k() {
            1 => self.runs[0].clone(),
            k => format!("{} ×{k}", self.runs[0]),
        }
    }

    /// Positions (into `levels`) of one branch, ordered by Γ.
    pub fn branch(&self, b: Branch) -> Vec<usize> {
        let mut v: Vec<usize> = (0..self.levels.len())
            .filter(|&i| self.levels[i].branch == b)
            .collect();
        v.sort_by(|&a, &c| self.levels[a].gamma.total_cmp(&self.levels[c].gamma));
        v
    }

    /// The position of the lowest mean φ (φ_min at Γ_min), the first in schedule order on a
    /// tie.
    pub fn minimum(&self) -> Option<usize> {
        (0..self.levels.len())
            .min_by(|&a, &b| self.levels[a].mean().total_cmp(&self.levels[b].mean()))
    }

    /// The position of the lowest Γ (the decreasing branch's on a tie).
    pub fn lowest(&self) -> Option<usize> {
        (0..self.levels.len()).min_by(|&a, &b| {
            let (x, y) = (&self.levels[a], &self.levels[b]);
            x.gamma
                .total_cmp(&y.gamma)
                .then((x.branch == Branch::Up).cmp(&(y.branch == Branch::Up)))
        })
    }

    /// The position of the highest Γ (the decreasing branch's on a tie).
    pub fn highest(&self) -> Option<usize> {
        (0..self.levels.len()).min_by(|&a, &b| {
            let (x, y) = (&self.levels[a], &self.levels[b]);
            y.gamma
                .total_cmp(&x.gamma)
                .then((x.branch == Branch::Up).cmp(&(y.branch == Branch::Up)))
        })
    }

    /// A linear contrast Σ c·φ(level) per pile, combined across piles, and the standard
    /// deviation one pile's value would have under the assumed seed-to-seed spread (each
    /// level's at least its own within-pile SEM), for a power statement.
    pub fn contrast(&self, terms: &[(usize, f64)]) -> (Estimate, f64) {
        let k = self.k();
        let (values, within): (Vec<f64>, Vec<f64>) = (0..k)
            .map(|p| {
                let v = terms
                    .iter()
                    .map(|&(i, c)| c * self.levels[i].piles[p].mean)
                    .sum::<f64>();
                let w = terms
                    .iter()
                    .map(|&(i, c)| (c * self.levels[i].piles[p].sem).powi(2))
                    .sum::<f64>()
                    .sqrt();
                (v, w)
            })
            .unzip();
        let prior = terms
            .iter()
            .map(|&(i, c)| {
                let l = &self.levels[i];
                let own = l.piles.iter().map(|p| p.sem).fold(0.0, f64::max);
                (c * l.prior.sd_mean.max(own)).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        (ensemble::across_piles(&values, &within), prior)
    }

    /// A statistic computed per pile (`f(pile)` = its value and within-pile error), combined
    /// across piles.
    pub fn per_pile(&self, f: impl Fn(usize) -> (f64, f64)) -> Estimate {
        let (v, w): (Vec<f64>, Vec<f64>) = (0..self.k()).map(f).unzip();
        ensemble::across_piles(&v, &w)
    }

    /// The largest spacing of Γ between neighbouring levels of a branch among `positions`
    /// (ordered by Γ).
    pub fn spacing(&self, positions: &[usize]) -> f64 {
        positions
            .windows(2)
            .map(|w| (self.levels[w[1]].gamma - self.levels[w[0]].gamma).abs())
            .fold(0.0, f64::max)
    }
}

/// What kind of run a curve is made of: the three roles without the realization number.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    Coarse,
    Fine,
    Anneal,
}

impl Kind {
    fn of(r: Role) -> Kind {
        match r {
            Role::Coarse => Kind::Coarse,
            Role::Fine(_) => Kind::Fine,
            Role::Anneal => Kind::Anneal,
        }
    }
}

/// The runs of `kind`, grouped by shape into piles (pile order: the manifest's pile, then a
/// fine run's realization, then the name), shapes ordered by sides (disks last).
pub fn group(runs: &[RunData], kind: Kind) -> Vec<Vec<&RunData>> {
    let mut mine: Vec<&RunData> = runs.iter().filter(|r| Kind::of(r.role) == kind).collect();
    let order = |r: &RunData| match r.role {
        Role::Fine(k) => k,
        _ => r.pile,
    };
    mine.sort_by(|a, b| {
        sides_key(a.shape)
            .cmp(&sides_key(b.shape))
            .then(order(a).cmp(&order(b)))
            .then(a.name.cmp(&b.name))
    });
    let mut out: Vec<Vec<&RunData>> = Vec::new();
    for r in mine {
        match out.last_mut() {
            Some(g) if g[0].shape == r.shape => g.push(r),
            _ => out.push(vec![r]),
        }
    }
    out
}

/// The curves of `kind` among `runs` (shapes with no level every pile measured are left out).
pub fn curves(runs: &[RunData], kind: Kind) -> Vec<Curve> {
    group(runs, kind)
        .iter()
        .filter_map(|g| Curve::of(g))
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A synthetic curve: `gammas[i]` on `branches[i]`, pile p's mean at level i
    /// `means[p][i]`, every SEM `sem`, Δφ `std`, no taps.
    pub(crate) fn curve(
        shape: ShapeKind,
        gammas: &[f64],
        branches: &[Branch],
        means: &[Vec<f64>],
        sem: f64,
        std: f64,
    ) -> Curve {
        Curve {
            shape,
            runs: (1..=means.len()).map(|p| format!("p{p}")).collect(),
            levels: gammas
                .iter()
                .enumerate()
                .map(|(i, &g)| CurveLevel {
                    index: i,
                    gamma: g,
                    branch: branches[i],
                    n: 30,
                    piles: means
                        .iter()
                        .map(|m| PileLevel {
                            mean: m[i],
                            sem,
                            std,
                            taps: vec![],
                        })
                        .collect(),
                    prior: spread::pile_spread(shape, g),
                })
                .collect(),
            taps: 30 * gammas.len() * means.len(),
            unsettled: 0,
            thin: 0,
            per_tap: true,
        }
    }

    #[test]
    fn contrasts_are_per_pile_then_across_piles() {
        let d = Branch::Down;
        let c = curve(
            ShapeKind::Polygon(5),
            &[4.0, 2.0, 1.0],
            &[d, d, d],
            &[vec![0.78, 0.80, 0.82], vec![0.76, 0.79, 0.83]],
            0.001,
            0.005,
        );
        assert_eq!(c.k(), 2);
        assert_eq!(c.minimum(), Some(0));
        assert_eq!((c.lowest(), c.highest()), (Some(2), Some(0)));
        assert_eq!(c.branch(d), vec![2, 1, 0]);
        // φ(Γ 1) − φ(Γ 4): 0.04 and 0.07 per pile.
        let (e, prior) = c.contrast(&[(2, 1.0), (0, -1.0)]);
        assert!((e.value - 0.055).abs() < 1e-12);
        assert!(
            (e.pile_sd - 0.03f64.hypot(0.0) / 2f64.sqrt()).abs() < 1e-12,
            "{e:?}"
        );
        assert!(
            e.source == ensemble::ErrorSource::BetweenPiles { piles: 2 }
                && !e.source.decides()
                && (e.within - 0.001 * 2f64.sqrt() / 2f64.sqrt()).abs() < 1e-12
        );
        assert!(prior > 0.0);
        assert_eq!(c.spacing(&c.branch(d)), 2.0);
    }
}
