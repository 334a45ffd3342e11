//! Density fluctuations Δφ (the standard deviation of φ over a level's averaged taps;
//! `SCIENCE.md` rows 17–20): the disks' Δφ(φ) has a maximum; at equal φ, Δφ is smaller on the
//! high-Γ side of Γ_min for most shapes, equal for pentagons, larger for triangles and
//! squares.
//!
//! **At equal φ** (`D`): per pile, Δφ on the low-Γ side (Γ < Γ_min) is interpolated linearly
//! in φ, and D is the mean over the high-Γ levels (Γ > Γ_min) whose φ falls in the low side's
//! range of Δφ(high) − Δφ(low, interpolated); Γ_min is the ensemble's. Piles give D's error;
//! one pile's own is a moving-block bootstrap of its taps level by level (seeded, within-pile,
//! never deciding) — not the s/√(2(n − 1)) of independent taps.
#![allow(clippy::float_arithmetic)]

use super::{Claim, Comparison, Direction, Shapes, Spec, list, taps_at};
use crate::report::curves::{Curve, PileLevel};
use crate::report::ensemble::{self, Estimate};
use crate::rng::Pcg32;

/// A Δφ difference a claim of equal Δφ tolerates: a tenth of the survey's typical Δφ (0.01).
pub const DPHI_TOLERANCE: f64 = 0.001;

/// Bootstrap replicates of a pile's D.
const REPLICATES: usize = 200;

/// D of one pile from its (gamma, mean, std) levels, or `None` without an overlap in φ.
fn d_of(levels: &[(f64, f64, f64)], gamma_min: f64) -> Option<(f64, usize)> {
    let mut low: Vec<(f64, f64)> = levels
        .iter()
        .filter(|l| l.0 < gamma_min - 1e-9)
        .map(|l| (l.1, l.2))
        .collect();
    low.sort_by(|a, b| a.0.total_cmp(&b.0));
    if low.len() < 2 {
        return None;
    }
    let interp = |x: f64| {
        low.windows(2)
            .find(|w| x >= w[0].0 && x <= w[1].0)
            .map(|w| {
                let t = if w[1].0 > w[0].0 {
                    (x - w[0].0) / (w[1].0 - w[0].0)
                } else {
                    0.0
                };
                w[0].1 + t * (w[1].1 - w[0].1)
            })
    };
    let diffs: Vec<f64> = levels
        .iter()
        .filter(|l| l.0 > gamma_min + 1e-9)
        .filter_map(|l| Some(l.2 - interp(l.1)?))
        .collect();
    (!diffs.is_empty()).then(|| (diffs.iter().sum::<f64>() / diffs.len() as f64, diffs.len()))
}

/// The block length of a level's bootstrap: ⌈2τ⌉ taps.
fn block(xs: &[f64]) -> usize {
    ((2.0 * crate::measure::autocorrelation_time(xs)).ceil() as usize).clamp(1, xs.len().max(1))
}

/// One level resampled: `n` values in blocks of `b` drawn from `xs`.
fn resample(xs: &[f64], b: usize, rng: &mut Pcg32) -> Vec<f64> {
    let n = xs.len();
    let starts = (n - b + 1) as u64;
    let mut out = Vec::with_capacity(n + b);
    while out.len() < n {
        let s = ((u64::from(rng.next_u32()) * starts) >> 32) as usize;
        out.extend_from_slice(&xs[s..s + b]);
    }
    out.truncate(n);
    out
}

/// D of `c` across piles (with each pile's bootstrap error) and the taps behind it; the prior
/// one-pile standard deviation from the assumed spread of Δφ.
fn equal_phi(c: &Curve) -> Option<(Estimate, f64, usize)> {
    let gmin = c.levels[c.minimum()?].gamma;
    let per: Vec<(f64, f64)> = (0..c.k())
        .map(|p| {
            let lv: Vec<(f64, f64, f64)> = c
                .levels
                .iter()
                .map(|l| (l.gamma, l.piles[p].mean, l.piles[p].std))
                .collect();
            let (d, _) = d_of(&lv, gmin)?;
            let piles: Vec<&PileLevel> = c.levels.iter().map(|l| &l.piles[p]).collect();
            let se = if piles.iter().all(|q| q.taps.len() >= 2) {
                let blocks: Vec<usize> = piles.iter().map(|q| block(&q.taps)).collect();
                let mut rng = Pcg32::new(1917, p as u64);
                let reps: Vec<f64> = (0..REPLICATES)
                    .filter_map(|_| {
                        let lv: Vec<(f64, f64, f64)> = c
                            .levels
                            .iter()
                            .zip(piles.iter().zip(&blocks))
                            .map(|(l, (q, &b))| {
                                let xs = resample(&q.taps, b, &mut rng);
                                let n = xs.len() as f64;
                                let m = xs.iter().sum::<f64>() / n;
                                let v =
                                    xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
                                (l.gamma, m, v.sqrt())
                            })
                            .collect();
                        Some(d_of(&lv, gmin)?.0)
                    })
                    .collect();
                crate::measure::stats(&reps).std
            } else {
                f64::NAN
            };
            Some((d, se))
        })
        .collect::<Option<_>>()?;
    let (v, w): (Vec<f64>, Vec<f64>) = per.into_iter().unzip();
    let lv: Vec<(f64, f64, f64)> = c
        .levels
        .iter()
        .map(|l| (l.gamma, l.mean(), l.std()))
        .collect();
    let (_, terms) = d_of(&lv, gmin)?;
    let sd_std = c.levels.iter().map(|l| l.prior.sd_std).sum::<f64>() / c.levels.len() as f64;
    let prior = sd_std * (2.0 / terms as f64).sqrt();
    Some((
        ensemble::across_piles(&v, &w),
        prior,
        c.levels.iter().map(|l| l.n).min().unwrap_or(0),
    ))
}

/// With one pile a Δφ contrast's only error is that pile's block bootstrap over its taps.
const ONE_PILE_ERROR: &str =
    "with one pile per shape its error (a block bootstrap of the pile's taps)";

const MAXIMUM: Spec = Spec {
    row: "17",
    claim: "disks: Δφ has a clear maximum as a function of φ",
    null: "the largest Δφ lies at an end of the φ range (no interior maximum)",
    test: "disks: max Δφ over the levels strictly inside the φ range − the larger of Δφ at its two ends > 0",
};

fn disks_maximum(s: &Shapes) -> Claim {
    let Some(c) = s.disk else {
        return MAXIMUM.not_tested("no disks");
    };
    if let Some(c) = super::needs_taps(
        &MAXIMUM,
        ONE_PILE_ERROR,
        [c].into_iter().filter(|c| c.k() < 2),
    ) {
        return c;
    }
    let mut by_phi: Vec<usize> = (0..c.levels.len()).collect();
    by_phi.sort_by(|&a, &b| c.levels[a].mean().total_cmp(&c.levels[b].mean()));
    if by_phi.len() < 3 {
        return MAXIMUM.not_tested("fewer than three disk levels");
    }
    let (lo, hi) = (by_phi[0], by_phi[by_phi.len() - 1]);
    let end = if c.levels[lo].std() >= c.levels[hi].std() {
        lo
    } else {
        hi
    };
    let inner = &by_phi[1..by_phi.len() - 1];
    let top = *inner
        .iter()
        .max_by(|&&a, &&b| c.levels[a].std().total_cmp(&c.levels[b].std()))
        .unwrap();
    let std_se = |taps: &[f64]| {
        ensemble::block_bootstrap_se(taps, 400, 17, |x| crate::measure::stats(x).std)
    };
    let e = c.per_pile(|p| {
        let (a, b) = (&c.levels[top].piles[p], &c.levels[end].piles[p]);
        (a.std - b.std, std_se(&a.taps).hypot(std_se(&b.taps)))
    });
    let prior = c.levels[top].prior.sd_std.hypot(c.levels[end].prior.sd_std);
    let x = Comparison::new(
        format!(
            "disks (φ {:.4} vs {:.4})",
            c.levels[top].mean(),
            c.levels[end].mean()
        ),
        "max interior Δφ − Δφ at an end of the φ range",
        e,
        0.0,
        Direction::Above,
    )
    .selected_from(inner.len())
    .prior(prior)
    .taps(taps_at(c, &[top, end]));
    let ev = format!(
        "Δφ {:.4} at φ {:.4} (Γ {:.2}); ends {:.4} and {:.4}",
        c.levels[top].std(),
        c.levels[top].mean(),
        c.levels[top].gamma,
        c.levels[lo].std(),
        c.levels[hi].std()
    );
    MAXIMUM.decide(vec![x], None, ev)
}

const SMALLER: Spec = Spec {
    row: "18",
    claim: "other polygons and disks: at equal φ, Δφ is smaller on the high-Γ side",
    null: "for some shape Δφ(high Γ) − Δφ(low Γ) at equal φ is not negative",
    test: "per shape (not N = 3, 4, 5): D = Δφ(high Γ) − Δφ(low Γ) at equal φ < 0",
};

const EQUAL: Spec = Spec {
    row: "19",
    claim: "pentagons: equal Δφ on both sides of φ_min",
    null: "the pentagons' |D| is 0.001 or more",
    test: "|D| < 0.001",
};

const REVERSED: Spec = Spec {
    row: "20",
    claim: "triangles and squares: at equal φ, Δφ is larger on the high-Γ side (reversed)",
    null: "for triangles or squares D is not positive",
    test: "per shape N = 3, 4: D > 0",
};

/// D comparisons for the curves `which` selects, against `threshold` in `direction` (|D| for
/// the pentagons' equality).
fn d_claim(
    spec: &Spec,
    s: &Shapes,
    which: impl Fn(Option<u8>) -> bool,
    threshold: f64,
    direction: Direction,
    absolute: bool,
) -> Claim {
    if let Some(c) = super::needs_taps(
        spec,
        ONE_PILE_ERROR,
        s.all
            .iter()
            .copied()
            .filter(|c| which(c.sides()) && c.k() < 2),
    ) {
        return c;
    }
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    for c in s.all.iter().filter(|c| which(c.sides())) {
        match equal_phi(c) {
            Some((e, prior, taps)) => {
                ev.push(format!("{} D = {:+.4}", c.label(), e.value));
                let e = if absolute { super::abs(e) } else { e };
                comps.push(
                    Comparison::new(
                        c.label(),
                        if absolute {
                            "|Δφ(high Γ) − Δφ(low Γ)| at equal φ"
                        } else {
                            "Δφ(high Γ) − Δφ(low Γ) at equal φ"
                        },
                        e,
                        threshold,
                        direction,
                    )
                    .prior(prior)
                    .taps(taps),
                );
            }
            None => ev.push(format!(
                "{}: no levels of equal φ on both sides of Γ_min",
                c.label()
            )),
        }
    }
    if comps.is_empty() {
        return spec.not_tested(if ev.is_empty() {
            "shape not run".to_string()
        } else {
            list(&ev)
        });
    }
    spec.decide(comps, None, list(&ev))
}

/// Every claim of this file, in row order.
pub fn claims(s: &Shapes) -> Vec<Claim> {
    vec![
        disks_maximum(s),
        d_claim(
            &SMALLER,
            s,
            |n| !matches!(n, Some(3..=5)),
            0.0,
            Direction::Below,
            false,
        ),
        d_claim(
            &EQUAL,
            s,
            |n| n == Some(5),
            DPHI_TOLERANCE,
            Direction::Below,
            true,
        ),
        d_claim(
            &REVERSED,
            s,
            |n| matches!(n, Some(3 | 4)),
            0.0,
            Direction::Above,
            false,
        ),
    ]
}
