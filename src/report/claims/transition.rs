//! The N ≥ 13 transition and the disks (`SCIENCE.md` rows 10 and 12–16): the mean curve's
//! discontinuity (a step) for N ≥ 13 and none for N ≤ 12 or disks, the gap it leaves in mean
//! φ, the φ bounds on either side of it, single taps inside the band, where N = 14's lies,
//! and per-pile bimodality across it.
//!
//! **The step test.** On one branch's levels in a window of Γ, the mean curve is fitted by a
//! smooth polynomial (a quadratic with ≥ 6 levels, a line with 4–5) plus a step between two
//! neighbouring levels, for every such place with two levels on either side (ordinary least
//! squares, so the step is a fixed linear combination of the levels' means). The place with
//! the largest step on the ensemble's mean is chosen; each pile's step there is its own
//! combination of its means, and the piles' steps give the estimate. The statistic is the
//! step beyond what the smooth curve predicts — a steep but smooth change of slope leaves
//! none — against [`STEP`](super::STEP), Bonferroni-corrected for the places it was chosen
//! from. A grid coarser than 0.25 in Γ (or with fewer than 6 levels in the window) cannot
//! tell a step from a steep slope: the verdict is then grid-limited.
#![allow(clippy::float_arithmetic)]

use super::{
    BAND, BAND_CORE, Claim, Comparison, Direction, STEP, Shapes, Spec, Verdict, abs, list, taps_at,
};
use crate::protocol::schedule::Branch;
use crate::report::curves::Curve;
use crate::report::ensemble::{self, ErrorSource, Estimate};

/// The finest level spacing a step test needs, and the fewest levels in its window.
pub const STEP_GRID: f64 = 0.25;
pub const STEP_LEVELS: usize = 6;

/// The transition window of the coarse runs: the paper's [2.8, 4.0] widened to the coarse
/// levels around it.
pub const COARSE_WINDOW: (f64, f64) = (2.0, 6.0);

/// The paper's window for N = 14's jump.
pub const N14_WINDOW: (f64, f64) = (2.8, 4.0);

/// The least-squares weights of the step coefficient: y ≈ Σ_k a_k (Γ − Γ̄)^k + d·[i ≥ j],
/// k ≤ `degree`; d̂ = Σ w_i y_i. `None` if the design is singular.
fn step_weights(gammas: &[f64], j: usize, degree: usize) -> Option<Vec<f64>> {
    let n = gammas.len();
    let p = degree + 2;
    let gm = gammas.iter().sum::<f64>() / n as f64;
    let row = |i: usize| -> Vec<f64> {
        let mut r: Vec<f64> = (0..=degree)
            .map(|k| (gammas[i] - gm).powi(k as i32))
            .collect();
        r.push(if i >= j { 1.0 } else { 0.0 });
        r
    };
    let x: Vec<Vec<f64>> = (0..n).map(row).collect();
    // (XᵀX)⁻¹ by Gauss–Jordan with partial pivoting.
    let mut a = vec![vec![0.0; 2 * p]; p];
    for r in 0..p {
        for c in 0..p {
            a[r][c] = (0..n).map(|i| x[i][r] * x[i][c]).sum();
        }
        a[r][p + r] = 1.0;
    }
    for c in 0..p {
        let piv = (c..p).max_by(|&u, &v| a[u][c].abs().total_cmp(&a[v][c].abs()))?;
        if a[piv][c].abs() < 1e-12 {
            return None;
        }
        a.swap(c, piv);
        let d = a[c][c];
        for v in a[c].iter_mut() {
            *v /= d;
        }
        let pivot = a[c].clone();
        for (r, row) in a.iter_mut().enumerate() {
            let f = row[c];
            if r != c && f != 0.0 {
                for (v, q) in row.iter_mut().zip(&pivot) {
                    *v -= f * q;
                }
            }
        }
    }
    let last = &a[p - 1][p..];
    Some(
        (0..n)
            .map(|i| (0..p).map(|k| last[k] * x[i][k]).sum())
            .collect(),
    )
}

/// One step test of a curve's branch in a window.
pub struct StepTest {
    pub comparison: Comparison,
    /// Whether the grid resolves a step: ≥ 6 levels, spacing ≤ 0.25.
    pub resolved: bool,
    pub spacing: f64,
    pub levels: usize,
    /// Where: between the levels at these Γ.
    pub at: (f64, f64),
}

/// The step test of `c`'s `branch` over Γ in `window`, against [`STEP`] in `direction`
/// (Above: "there is a discontinuity"). `None` with fewer than 4 levels there.
pub fn step_test(
    c: &Curve,
    branch: Branch,
    window: (f64, f64),
    direction: Direction,
) -> Option<StepTest> {
    let pos: Vec<usize> = c
        .branch(branch)
        .into_iter()
        .filter(|&i| c.levels[i].gamma >= window.0 - 1e-9 && c.levels[i].gamma <= window.1 + 1e-9)
        .collect();
    let m = pos.len();
    if m < 4 {
        return None;
    }
    let degree = if m >= STEP_LEVELS { 2 } else { 1 };
    let gammas: Vec<f64> = pos.iter().map(|&i| c.levels[i].gamma).collect();
    let means: Vec<f64> = pos.iter().map(|&i| c.levels[i].mean()).collect();
    let candidates: Vec<(usize, Vec<f64>)> = (2..=m - 2)
        .filter_map(|j| Some((j, step_weights(&gammas, j, degree)?)))
        .collect();
    let (j, w) = candidates.iter().max_by(|a, b| {
        let d = |w: &[f64]| w.iter().zip(&means).map(|(w, y)| w * y).sum::<f64>().abs();
        d(&a.1).total_cmp(&d(&b.1))
    })?;
    let terms: Vec<(usize, f64)> = pos.iter().copied().zip(w.iter().copied()).collect();
    let (e, prior) = c.contrast(&terms);
    let spacing = c.spacing(&pos);
    let at = (gammas[j - 1], gammas[*j]);
    let comparison = Comparison::new(
        format!(
            "{} ({}, Γ {:.2}→{:.2})",
            c.label(),
            branch.name(),
            at.0,
            at.1
        ),
        "|step| beyond a smooth fit across the window",
        abs(e),
        STEP,
        direction,
    )
    .selected_from(candidates.len())
    .prior(prior)
    .taps(taps_at(c, &pos));
    Some(StepTest {
        comparison,
        resolved: m >= STEP_LEVELS && spacing <= STEP_GRID + 1e-9,
        spacing,
        levels: m,
        at,
    })
}

/// The grid a step test would need, for a grid-limited verdict.
fn step_grid(window: (f64, f64)) -> String {
    format!(
        "levels ΔΓ ≤ {STEP_GRID} apart (≥ {STEP_LEVELS} of them) over Γ {:.1}–{:.1}, as the fine runs have",
        window.0, window.1
    )
}

/// A curve's step tests: the fine curves' (both branches) where the shape has fine runs,
/// else the coarse curve's decreasing branch.
fn steps_of(
    sides: Option<u8>,
    coarse: &Shapes,
    fine: &[Curve],
    direction: Direction,
) -> Vec<(StepTest, (f64, f64))> {
    let fines: Vec<&Curve> = fine.iter().filter(|f| f.sides() == sides).collect();
    if !fines.is_empty() {
        let mut out = Vec::new();
        for f in fines {
            let lo = f.levels.iter().map(|l| l.gamma).fold(f64::MAX, f64::min);
            let hi = f.levels.iter().map(|l| l.gamma).fold(f64::MIN, f64::max);
            let tests: Vec<StepTest> = [Branch::Down, Branch::Up]
                .into_iter()
                .filter_map(|b| step_test(f, b, (lo, hi), direction))
                .collect();
            // The branch with the larger step decides: the choice doubles the candidates.
            let n = tests.len();
            if let Some(t) = tests.into_iter().max_by(|a, b| {
                a.comparison
                    .estimate
                    .value
                    .total_cmp(&b.comparison.estimate.value)
            }) {
                let sel = t.comparison.selected_from * n;
                out.push((
                    StepTest {
                        comparison: t.comparison.selected_from(sel),
                        ..t
                    },
                    (lo, hi),
                ));
            }
        }
        return out;
    }
    coarse
        .all
        .iter()
        .filter(|c| c.sides() == sides)
        .filter_map(|c| {
            step_test(c, Branch::Down, COARSE_WINDOW, direction).map(|t| (t, COARSE_WINDOW))
        })
        .collect()
}

/// A step claim over `shapes` (by sides) in `direction`.
fn step_claim(
    spec: &Spec,
    sides: &[Option<u8>],
    coarse: &Shapes,
    fine: &[Curve],
    direction: Direction,
) -> Claim {
    let mut comps = Vec::new();
    let mut unresolved = Vec::new();
    let mut ev = Vec::new();
    for &n in sides {
        for (t, window) in steps_of(n, coarse, fine, direction) {
            ev.push(format!(
                "{}: {:.4} at Γ {:.2}→{:.2} ({} levels, ΔΓ ≤ {:.2})",
                t.comparison.who.split(" (").next().unwrap_or(""),
                t.comparison.estimate.value,
                t.at.0,
                t.at.1,
                t.levels,
                t.spacing
            ));
            if !t.resolved {
                unresolved.push(window);
            }
            comps.push(t.comparison);
        }
    }
    if comps.is_empty() {
        return spec.not_tested("no curve with four levels in the transition window");
    }
    let grid = unresolved.first().map(|&w| step_grid(w));
    spec.decide(comps, grid, ev.join("; "))
}

const JUMP: Spec = Spec {
    row: "12",
    claim: "N ≥ 13: a discontinuity in mean φ",
    null: "every N ≥ 13 curve is smooth across the transition (no step of 0.01 beyond a smooth fit)",
    test: "per shape N ≥ 13 (fine runs where there are any): the largest step beyond a smooth fit across the window > 0.01",
};

const NO_JUMP: Spec = Spec {
    row: "12b",
    claim: "N ≤ 12: no discontinuity",
    null: "some N ≤ 12 curve has a step of 0.01 or more beyond a smooth fit",
    test: "per shape N ≤ 12 (fine runs where there are any): the largest step beyond a smooth fit across the window < 0.01",
};

const DISKS: Spec = Spec {
    row: "16",
    claim: "disks: no discontinuity in the same Γ region",
    null: "the disks' curve has a step of 0.01 or more beyond a smooth fit",
    test: "the largest step beyond a smooth fit across the window < 0.01",
};

const GAP: Spec = Spec {
    row: "12c",
    claim: "N ≥ 13: the jump leaves a gap of mean φ between ≈ 0.80 and 0.83",
    null: "some N ≥ 13 level mean lies inside the band's core 0.81–0.82 (edges ± 0.01)",
    test: "per N ≥ 13 curve (coarse and fine): the level mean nearest the core lies outside it (distance > 0)",
};

const BOUNDS: Spec = Spec {
    row: "10",
    claim: "N ≥ 13: φ_min ≤ 0.80 and low-Γ φ ≥ 0.83 (± 0.01)",
    null: "some N ≥ 13 shape has φ_min ≥ 0.81 or φ at the lowest Γ ≤ 0.82",
    test: "per shape N ≥ 13: φ_min < 0.81 and φ(lowest Γ) > 0.82",
};

const SINGLE_TAPS: Spec = Spec {
    row: "13",
    claim: "N ≥ 13: single taps with 0.80 < φ < 0.83 are common (only the means show the gap)",
    null: "single taps avoid the band: at most 2 % of them fall in it, at levels whose mean lies outside it",
    test: "coarse runs: fraction of the averaged taps in 0.80–0.83 at levels whose mean is outside the band but within 0.02 of it > 0.02 (per shape with K ≥ 2 piles; with one pile per shape, the mean over the N ≥ 13 shapes with its error between shapes)",
};

const WHERE: Spec = Spec {
    row: "14",
    claim: "N = 14: the jump lies inside Γ ∈ [2.8, 4.0]",
    null: "the mean curve crosses the band's centre 0.815 outside [2.8, 4.0]",
    test: "per fine branch: Γ where the mean curve crosses 0.815 (linear between levels), its distance inside [2.8, 4.0] > 0",
};

const BIMODAL: Spec = Spec {
    row: "15",
    claim: "N ≥ 13: across the transition a pile's taps are bimodal (first-order, metastable branches)",
    null: "the taps of a pile across the window are unimodal: Sarle's bimodality coefficient ≤ 5/9 (a uniform distribution's)",
    test: "per fine N ≥ 13 shape: the bimodality coefficient of each pile's averaged taps on the increasing branch within [2.8, 4.0] > 5/9",
};

/// Every claim of this file, in row order.
pub fn claims(s: &Shapes, fine: &[Curve]) -> Vec<Claim> {
    let big: Vec<Option<u8>> = s
        .polys
        .iter()
        .map(|c| c.sides())
        .filter(|n| n.is_some_and(|n| n >= 13))
        .collect();
    let mut big_all = big.clone();
    big_all.extend(
        fine.iter()
            .map(|f| f.sides())
            .filter(|n| n.is_some_and(|n| n >= 13)),
    );
    big_all.sort();
    big_all.dedup();
    let mut small: Vec<Option<u8>> = s
        .polys
        .iter()
        .map(|c| c.sides())
        .filter(|n| n.is_some_and(|n| n <= 12))
        .collect();
    small.extend(
        fine.iter()
            .map(|f| f.sides())
            .filter(|n| n.is_some_and(|n| n <= 12)),
    );
    small.sort();
    small.dedup();
    vec![
        bounds(s),
        if big_all.is_empty() {
            JUMP.not_tested("no runs with N ≥ 13")
        } else {
            step_claim(&JUMP, &big_all, s, fine, Direction::Above)
        },
        if small.is_empty() {
            NO_JUMP.not_tested("no runs with N ≤ 12")
        } else {
            step_claim(&NO_JUMP, &small, s, fine, Direction::Below)
        },
        gap(s, fine),
        single_taps(s, fine),
        where_n14(fine),
        bimodal(fine),
        if s.disk.is_some() || fine.iter().any(|f| f.sides().is_none()) {
            step_claim(&DISKS, &[None], s, fine, Direction::Below)
        } else {
            DISKS.not_tested("no disks")
        },
    ]
}

fn bounds(s: &Shapes) -> Claim {
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    for c in s
        .polys
        .iter()
        .filter(|c| c.sides().is_some_and(|n| n >= 13))
    {
        let (Some(m), Some(lo)) = (c.minimum(), c.lowest()) else {
            continue;
        };
        let (e, p) = c.contrast(&[(m, 1.0)]);
        comps.push(
            Comparison::new(
                format!("{} φ_min", c.label()),
                "φ_min",
                e,
                BAND_CORE.0,
                Direction::Below,
            )
            .prior(p)
            .taps(c.levels[m].n),
        );
        let (e, p) = c.contrast(&[(lo, 1.0)]);
        comps.push(
            Comparison::new(
                format!("{} Γ {:.2}", c.label(), c.levels[lo].gamma),
                "φ at the lowest Γ",
                e,
                BAND_CORE.1,
                Direction::Above,
            )
            .prior(p)
            .taps(c.levels[lo].n),
        );
        ev.push(format!(
            "{}: φ_min {:.4}, φ(lowest Γ) {:.4}",
            c.label(),
            c.levels[m].mean(),
            c.levels[lo].mean()
        ));
    }
    if comps.is_empty() {
        return BOUNDS.not_tested("no runs with N ≥ 13");
    }
    BOUNDS.decide(comps, None, ev.join("; "))
}

/// Signed distance of φ outside the band's core (negative inside it).
fn outside_core(phi: f64) -> f64 {
    (BAND_CORE.0 - phi).max(phi - BAND_CORE.1)
}

fn gap(s: &Shapes, fine: &[Curve]) -> Claim {
    let curves = s
        .polys
        .iter()
        .copied()
        .chain(fine.iter())
        .filter(|c| c.sides().is_some_and(|n| n >= 13));
    let mut comps = Vec::new();
    for c in curves {
        let Some(i) = (0..c.levels.len()).min_by(|&a, &b| {
            outside_core(c.levels[a].mean()).total_cmp(&outside_core(c.levels[b].mean()))
        }) else {
            continue;
        };
        let l = &c.levels[i];
        let e = c.per_pile(|p| (outside_core(l.piles[p].mean), l.piles[p].sem));
        let own = l.piles.iter().map(|p| p.sem).fold(0.0, f64::max);
        comps.push(
            Comparison::new(
                format!(
                    "{} ({}, {} Γ {:.2})",
                    c.label(),
                    c.name(),
                    l.branch.name(),
                    l.gamma
                ),
                "distance of the nearest level mean outside 0.81–0.82",
                e,
                0.0,
                Direction::Above,
            )
            .selected_from(c.levels.len())
            .prior(l.prior.sd_mean.max(own))
            .taps(l.n),
        );
    }
    if comps.is_empty() {
        return GAP.not_tested("no runs with N ≥ 13");
    }
    let ev: Vec<String> = comps
        .iter()
        .map(|c| format!("{}: {:+.4}", c.who, c.estimate.value))
        .collect();
    GAP.decide(comps, None, list(&ev))
}

/// The informative levels of `c` for claim 13: mean outside the band but within 0.02 of it.
fn informative(c: &Curve) -> Vec<usize> {
    (0..c.levels.len())
        .filter(|&i| {
            let m = c.levels[i].mean();
            (m <= BAND.0 && m >= BAND.0 - 0.02) || (m >= BAND.1 && m <= BAND.1 + 0.02)
        })
        .collect()
}

/// The fraction of pile `p`'s taps at `levels` inside the band, and its within-pile error
/// (binomial, the taps' correlation allowed for by the indicator's autocorrelation time).
fn band_fraction(c: &Curve, levels: &[usize], p: usize) -> (f64, f64) {
    let taps: Vec<f64> = levels
        .iter()
        .flat_map(|&i| c.levels[i].piles[p].taps.iter().copied())
        .collect();
    if taps.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let ind: Vec<f64> = taps
        .iter()
        .map(|&x| f64::from(u8::from(x > BAND.0 && x < BAND.1)))
        .collect();
    let n = ind.len() as f64;
    let f = ind.iter().sum::<f64>() / n;
    let tau = crate::measure::autocorrelation_time(&ind);
    (f, (f * (1.0 - f) * 2.0 * tau / n).sqrt().max(0.5 / n))
}

fn single_taps(s: &Shapes, fine: &[Curve]) -> Claim {
    let curves: Vec<&Curve> = s
        .polys
        .iter()
        .copied()
        .filter(|c| c.sides().is_some_and(|n| n >= 13))
        .collect();
    if curves.is_empty() {
        return SINGLE_TAPS.not_tested("no coarse runs with N ≥ 13");
    }
    if let Some(c) = super::needs_taps(
        &SINGLE_TAPS,
        "its statistic (the fraction of single taps in the band)",
        curves.iter().copied(),
    ) {
        return c;
    }
    let measured = |c: &Curve| -> Option<(Estimate, Vec<usize>)> {
        let lv = informative(c);
        if lv.is_empty() {
            return None;
        }
        let e = c.per_pile(|p| band_fraction(c, &lv, p));
        e.value.is_finite().then_some((e, lv))
    };
    let per_curve: Vec<(&Curve, Estimate, Vec<usize>)> = curves
        .iter()
        .filter_map(|c| measured(c).map(|(e, lv)| (*c, e, lv)))
        .collect();
    // The fine runs (reported, not tested: their realizations are few).
    let ev: Vec<String> = curves
        .iter()
        .copied()
        .chain(fine.iter().filter(|c| c.sides().is_some_and(|n| n >= 13)))
        .map(|c| match measured(c) {
            Some((e, lv)) => format!(
                "{}: {:.1} % of the taps at its {} levels near the band",
                c.name(),
                100.0 * e.value,
                lv.len()
            ),
            None => format!("{}: no level mean just outside the band", c.name()),
        })
        .collect();
    if per_curve.is_empty() {
        return SINGLE_TAPS.claim(
            Verdict::Uninformative,
            format!(
                "no level mean lies outside 0.80–0.83 within 0.02 of it: {}",
                list(&ev)
            ),
        );
    }
    let comps = if per_curve.iter().all(|x| x.1.source.decides()) {
        per_curve
            .iter()
            .map(|(c, e, lv)| {
                Comparison::new(
                    c.name(),
                    "fraction of single taps in 0.80–0.83 (levels near the band)",
                    *e,
                    0.02,
                    Direction::Above,
                )
                .taps(taps_at(c, lv))
            })
            .collect()
    } else {
        // One pile per shape: the shapes are independent piles; their mean fraction with the
        // spread between them (which holds their differences too).
        let v: Vec<f64> = per_curve.iter().map(|x| x.1.value).collect();
        let w: Vec<f64> = per_curve.iter().map(|x| x.1.within).collect();
        let mut e = ensemble::across_piles(&v, &w);
        if let ErrorSource::BetweenPiles { piles } = e.source {
            e.source = ErrorSource::BetweenShapes { shapes: piles };
        }
        vec![
            Comparison::new(
                format!("N ≥ 13, {} shapes", v.len()),
                "mean fraction of single taps in 0.80–0.83 (levels near the band)",
                e,
                0.02,
                Direction::Above,
            )
            .taps(
                per_curve
                    .iter()
                    .map(|x| taps_at(x.0, &x.2))
                    .min()
                    .unwrap_or(0),
            ),
        ]
    };
    SINGLE_TAPS.decide(comps, None, ev.join("; "))
}

/// Where pile `p`'s `positions` (ordered by Γ) cross 0.815: Γ and its within-pile error.
fn crossing(c: &Curve, positions: &[usize], p: usize) -> Option<(f64, f64)> {
    let mid = 0.5 * (BAND.0 + BAND.1);
    positions
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (&c.levels[w[0]], &c.levels[w[1]]);
            let (ya, yb) = (a.piles[p].mean - mid, b.piles[p].mean - mid);
            (ya * yb <= 0.0 && ya != yb).then(|| {
                let t = ya / (ya - yb);
                let g = a.gamma + t * (b.gamma - a.gamma);
                let h = (b.gamma - a.gamma).abs();
                let err = h * a.piles[p].sem.hypot(b.piles[p].sem) / (ya - yb).abs();
                (g, err, (ya - yb).abs())
            })
        })
        .max_by(|x, y| x.2.total_cmp(&y.2))
        .map(|(g, e, _)| (g, e))
}

fn where_n14(fine: &[Curve]) -> Claim {
    let f14: Vec<&Curve> = fine.iter().filter(|f| f.sides() == Some(14)).collect();
    if f14.is_empty() {
        return WHERE.not_tested("no N = 14 fine runs");
    }
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    let mut coarse_grid = None;
    for f in &f14 {
        for b in [Branch::Down, Branch::Up] {
            let pos = f.branch(b);
            if pos.len() < 2 {
                continue;
            }
            let per: Option<Vec<(f64, f64)>> = (0..f.k()).map(|p| crossing(f, &pos, p)).collect();
            let Some(per) = per else {
                ev.push(format!(
                    "{} {}: a pile does not cross 0.815",
                    f.name(),
                    b.name()
                ));
                continue;
            };
            let inside = |g: f64| (g - N14_WINDOW.0).min(N14_WINDOW.1 - g);
            let e = f.per_pile(|p| (inside(per[p].0), per[p].1));
            ev.push(format!(
                "{} {}: Γ {}",
                f.name(),
                b.name(),
                per.iter()
                    .map(|x| format!("{:.2}", x.0))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            if f.spacing(&pos) > STEP_GRID + 1e-9 {
                coarse_grid = Some(format!("levels ΔΓ ≤ {STEP_GRID} apart over Γ 2.8–4.0"));
            }
            comps.push(
                Comparison::new(
                    format!("{} ({})", f.name(), b.name()),
                    "distance of the 0.815 crossing inside [2.8, 4.0]",
                    e,
                    0.0,
                    Direction::Above,
                )
                .taps(taps_at(f, &pos)),
            );
        }
    }
    if comps.is_empty() {
        return WHERE.claim(Verdict::NotTested, list(&ev));
    }
    WHERE.decide(comps, coarse_grid, ev.join("; "))
}

/// Sarle's bimodality coefficient of a sample: (g² + 1)/(κ + 3(n − 1)²/((n − 2)(n − 3))),
/// g the skewness and κ the excess kurtosis, both bias-corrected (SAS's definitions); 5/9
/// for a uniform distribution, 1/3 for a normal one, towards 1 for two separated modes.
pub fn bimodality(xs: &[f64]) -> f64 {
    let n = xs.len();
    if n < 4 {
        return f64::NAN;
    }
    let nf = n as f64;
    let m = xs.iter().sum::<f64>() / nf;
    let m2 = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / nf;
    if m2 <= 0.0 {
        return f64::NAN;
    }
    let m3 = xs.iter().map(|x| (x - m).powi(3)).sum::<f64>() / nf;
    let m4 = xs.iter().map(|x| (x - m).powi(4)).sum::<f64>() / nf;
    let g1 = m3 / m2.powf(1.5) * (nf * (nf - 1.0)).sqrt() / (nf - 2.0);
    let k = (nf - 1.0) / ((nf - 2.0) * (nf - 3.0)) * ((nf + 1.0) * (m4 / (m2 * m2) - 3.0) + 6.0);
    (g1 * g1 + 1.0) / (k + 3.0 * (nf - 1.0).powi(2) / ((nf - 2.0) * (nf - 3.0)))
}

fn bimodal(fine: &[Curve]) -> Claim {
    let big = fine.iter().filter(|f| f.sides().is_some_and(|n| n >= 13));
    if let Some(c) = super::needs_taps(
        &BIMODAL,
        "its statistic (the bimodality of a pile's taps)",
        big,
    ) {
        return c;
    }
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    for f in fine.iter().filter(|f| f.sides().is_some_and(|n| n >= 13)) {
        let pos: Vec<usize> = f
            .branch(Branch::Up)
            .into_iter()
            .filter(|&i| {
                let g = f.levels[i].gamma;
                g >= N14_WINDOW.0 - 1e-9 && g <= N14_WINDOW.1 + 1e-9
            })
            .collect();
        if pos.is_empty() {
            continue;
        }
        let e = f.per_pile(|p| {
            let taps: Vec<f64> = pos
                .iter()
                .flat_map(|&i| f.levels[i].piles[p].taps.iter().copied())
                .collect();
            let bc = bimodality(&taps);
            (bc, ensemble::block_bootstrap_se(&taps, 400, 15, bimodality))
        });
        if !e.value.is_finite() {
            continue;
        }
        ev.push(format!("{}: {:.3}", f.name(), e.value));
        comps.push(
            Comparison::new(
                f.name(),
                "bimodality coefficient of the taps, increasing Γ in [2.8, 4.0]",
                e,
                5.0 / 9.0,
                Direction::Above,
            )
            .taps(taps_at(f, &pos)),
        );
    }
    if comps.is_empty() {
        return BIMODAL
            .not_tested("no N ≥ 13 fine runs with taps on the increasing branch in [2.8, 4.0]");
    }
    BIMODAL.decide(comps, None, ev.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_weights_recover_a_step_on_a_quadratic() {
        let g: Vec<f64> = (0..9).map(|i| 2.5 + 0.25 * f64::from(i)).collect();
        let y: Vec<f64> = g
            .iter()
            .enumerate()
            .map(|(i, &x)| 0.8 + 0.01 * x - 0.002 * x * x + if i >= 4 { -0.03 } else { 0.0 })
            .collect();
        let w = step_weights(&g, 4, 2).unwrap();
        let d: f64 = w.iter().zip(&y).map(|(w, y)| w * y).sum();
        assert!((d + 0.03).abs() < 1e-9, "{d}");
        // A smooth quadratic has no step, wherever one is looked for.
        let smooth: Vec<f64> = g.iter().map(|&x| 0.8 + 0.01 * x - 0.002 * x * x).collect();
        for j in 2..=6 {
            let w = step_weights(&g, j, 2).unwrap();
            let d: f64 = w.iter().zip(&smooth).map(|(w, y)| w * y).sum();
            assert!(d.abs() < 1e-9, "{j}: {d}");
        }
    }

    #[test]
    fn the_bimodality_coefficient_of_known_shapes() {
        // Two separated modes: near 1; a line of equally spaced values (uniform): near 5/9.
        let two: Vec<f64> = (0..40)
            .map(|i| if i % 2 == 0 { 0.79 } else { 0.84 } + 1e-4 * f64::from(i % 5))
            .collect();
        assert!(bimodality(&two) > 0.8, "{}", bimodality(&two));
        let uni: Vec<f64> = (0..200).map(|i| f64::from(i) / 200.0).collect();
        assert!(
            (bimodality(&uni) - 5.0 / 9.0).abs() < 0.02,
            "{}",
            bimodality(&uni)
        );
        assert!(bimodality(&[1.0, 2.0]).is_nan());
    }
}
