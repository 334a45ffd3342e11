//! The summary: per shape, the numbers the paper's claims are about (Γ_min, φ_min, φ at the
//! ends of the Γ range, branch agreement, the largest jump in mean φ, the Δφ trend on each side
//! of φ_min), then each claim of the paper (`../shared/DESIGN.md` §1) checked against them,
//! with the verdict written as measured. Written as `summary.md` and `summary.json`.

use super::anneal::{self, AnnealSummary};
use super::{LevelRow, Role, RunData, shape_label, sides_key};
use crate::protocol::schedule::Branch;
use serde::Serialize;
use std::fmt::Write as _;

/// The measured facts about one shape.
#[derive(Clone, Debug, Serialize)]
pub struct ShapeSummary {
    pub run: String,
    pub shape: String,
    pub sides: Option<u8>,
    pub levels: usize,
    pub taps: usize,
    pub unsettled_taps: usize,
    /// Settled taps on a pile too thin for φ (left out of every level).
    pub thin_taps: usize,
    pub gamma_min: f64,
    pub phi_min: f64,
    /// The correlation-corrected standard error of φ_min (`sem_phi_corr`).
    pub phi_min_sem: f64,
    /// The same errors of φ at the lowest and the highest Γ.
    pub phi_low_sem: f64,
    pub phi_high_sem: f64,
    /// The error of the φ range: those of its highest and lowest level combined.
    pub phi_range_sem: f64,
    /// The minimum is inside the Γ range and both ends lie more than 2 SEM above it.
    pub interior_minimum: bool,
    pub gamma_low: f64,
    pub phi_at_low_gamma: f64,
    pub gamma_high: f64,
    pub phi_at_high_gamma: f64,
    pub phi_range: f64,
    /// Levels present on both branches, the largest |φ_down − φ_up| in combined SEMs, where,
    /// and the fraction of levels that agree within 2 SEM.
    pub branch_levels: usize,
    pub branch_max_z: Option<f64>,
    pub branch_max_z_gamma: Option<f64>,
    pub branch_within_2sem: Option<f64>,
    /// The largest change of mean φ between neighbouring Γ levels of one branch.
    pub largest_jump: Option<Jump>,
    /// Per-tap φ values (settled taps) in (0.80, 0.83), as a fraction.
    pub taps_in_gap: f64,
    /// mean(Δφ on the high-Γ side − Δφ on the low-Γ side) at equal φ, and its error.
    pub dphi_high_minus_low: Option<f64>,
    pub dphi_error: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Jump {
    pub branch: String,
    pub from_gamma: f64,
    pub to_gamma: f64,
    pub from_phi: f64,
    pub to_phi: f64,
    pub size: f64,
    /// Size in combined SEMs.
    pub z: f64,
    /// Whether the jump crosses the paper's forbidden band 0.80–0.83.
    pub spans_gap: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    pub claim: String,
    pub verdict: String,
    pub evidence: String,
    /// The statistic that decides the verdict (absent when not tested).
    pub stat: Option<Stat>,
}

/// One comparison a claim makes: `effect ± error` against `threshold`, for `who`.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub who: String,
    /// What `effect` is (e.g. "φ(lowest Γ) − φ_min").
    pub measures: String,
    pub effect: f64,
    /// The correlation-corrected standard error of `effect` (or, where said, a resolution).
    pub error: f64,
    pub threshold: f64,
    /// The claim holds for `who` when `effect > threshold` (true) or `effect < threshold`.
    pub above: bool,
    /// `error` is a resolution (a level spacing), not a statistical error: more taps do not
    /// shrink it; a finer Γ grid does.
    pub resolution: bool,
}

impl Check {
    /// (effect − threshold) / error, positive when the claim holds for `who`.
    pub fn margin(&self) -> f64 {
        let d = if self.above {
            self.effect - self.threshold
        } else {
            self.threshold - self.effect
        };
        if self.error > 0.0 {
            d / self.error
        } else if d > 0.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// The deciding comparison of a claim over several shapes or pairs: the one with the smallest
/// signed margin — the weakest pass when all pass (all must), the strongest failure otherwise
/// (one suffices) — and whether it decides the verdict at 3 errors.
#[derive(Clone, Debug, Serialize)]
pub struct Stat {
    pub deciding: Check,
    /// The test: the rule each comparison applies.
    pub test: String,
    pub margin: f64,
    /// |margin| ≥ 3 (and not frozen).
    pub decided: bool,
    /// The deciding comparison's error is below 10⁻⁴: a level whose taps left the same φ.
    pub frozen: bool,
    /// When not decided: how many times the averaged taps per level would bring the margin to
    /// 3 errors, if the effect stayed as measured (errors fall as 1/√taps): (3/|margin|)².
    pub taps_factor: Option<f64>,
}

/// Below this error a level is taken as frozen (see [`decide`]).
const FROZEN_ERROR: f64 = 1e-4;

/// The statistic of a claim made of `checks` under `test`; `None` without a check.
fn decide(checks: Vec<Check>, test: &str) -> Option<Stat> {
    let deciding = checks
        .into_iter()
        .min_by(|a, b| a.margin().total_cmp(&b.margin()))?;
    let margin = deciding.margin();
    // An error below 10⁻⁴ comes from a level whose taps left (almost) the same φ — a frozen
    // pile at low Γ, where φ moves by less than one particle's worth of the slab (≈ 0.006):
    // its mean is one microstate, and no number of taps changes that, so a comparison it
    // decides is reported as frozen, not as decided.
    let frozen = deciding.error < FROZEN_ERROR;
    let decided = !frozen && margin.abs() >= 3.0;
    let by_taps = !decided && !frozen && !deciding.resolution;
    Some(Stat {
        deciding,
        test: test.into(),
        margin,
        decided,
        frozen,
        taps_factor: by_taps.then(|| (3.0 / margin.abs().max(1e-3)).powi(2)),
    })
}

/// `decide`, attached to the claim just pushed.
fn attach(out: &mut [Claim], checks: Vec<Check>, test: &str) {
    if let Some(c) = out.last_mut() {
        c.stat = decide(checks, test);
    }
}

/// A check of `who`'s `effect ± error` against `threshold`.
fn check(who: &str, measures: &str, effect: f64, error: f64, threshold: f64, above: bool) -> Check {
    Check {
        who: who.into(),
        measures: measures.into(),
        effect,
        error,
        threshold,
        above,
        resolution: false,
    }
}

/// A check whose error is the Γ grid's resolution (see [`Check::resolution`]).
fn on_grid(c: Check) -> Check {
    Check {
        resolution: true,
        ..c
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub shapes: Vec<ShapeSummary>,
    /// The fine runs (Fig. 4's N = 14 and a preset's other transition runs).
    pub fine: Vec<FineSummary>,
    /// The slow anneals.
    pub anneals: Vec<AnnealSummary>,
    pub claims: Vec<Claim>,
    /// Runs with no level to summarise, and why (e.g. every tap on a pile too thin for φ).
    pub left_out: Vec<String>,
}

fn z(a: &LevelRow, b: &LevelRow) -> f64 {
    let e = (a.sem_corr * a.sem_corr + b.sem_corr * b.sem_corr).sqrt();
    if e > 0.0 {
        (a.mean - b.mean).abs() / e
    } else if a.mean == b.mean {
        0.0 // two frozen levels in the same state
    } else {
        f64::INFINITY
    }
}

/// One shape's numbers for the summary table, computed in the order it lists them (long, but
/// one straight line of computation).
fn summarise(r: &RunData) -> Option<ShapeSummary> {
    let levels: Vec<&LevelRow> = r.levels.iter().filter(|l| l.n > 0).collect();
    let min = r.minimum()?;
    let lowest = *levels
        .iter()
        .min_by(|a, b| a.gamma.total_cmp(&b.gamma).then(branch_pref(a, b)))?;
    let highest = *levels
        .iter()
        .max_by(|a, b| a.gamma.total_cmp(&b.gamma).then(branch_pref(b, a)))?;
    let interior = min.gamma > lowest.gamma
        && min.gamma < highest.gamma
        && lowest.mean - min.mean > 2.0 * (lowest.sem_corr.hypot(min.sem_corr))
        && highest.mean - min.mean > 2.0 * (highest.sem_corr.hypot(min.sem_corr));
    let (mut pmin, mut pmax) = (f64::MAX, f64::MIN);
    let (mut sem_at_min, mut sem_at_max) = (0.0, 0.0);
    for l in &levels {
        if l.mean < pmin {
            (pmin, sem_at_min) = (l.mean, l.sem_corr);
        }
        if l.mean > pmax {
            (pmax, sem_at_max) = (l.mean, l.sem_corr);
        }
    }
    // Branch agreement on shared Γ values.
    let down = r.branch(Branch::Down);
    let up = r.branch(Branch::Up);
    let mut pairs = Vec::new();
    for d in &down {
        if let Some(u) = up.iter().find(|u| (u.gamma - d.gamma).abs() < 1e-9) {
            pairs.push((d.gamma, z(d, u)));
        }
    }
    let (branch_max_z, branch_max_z_gamma, branch_within_2sem) = if pairs.is_empty() {
        (None, None, None)
    } else {
        let m = pairs
            .iter()
            .cloned()
            .fold((0.0, 0.0), |acc, p| if p.1 > acc.1 { p } else { acc });
        let within = pairs.iter().filter(|p| p.1 <= 2.0).count() as f64 / pairs.len() as f64;
        (Some(m.1), Some(m.0), Some(within))
    };
    // Largest jump between neighbouring levels of a branch (ordered by Γ).
    let largest = [
        largest_jump(&down, Branch::Down),
        largest_jump(&up, Branch::Up),
    ]
    .into_iter()
    .flatten()
    .fold(None, |best: Option<Jump>, j| match best {
        Some(b) if b.size >= j.size => Some(b),
        _ => Some(j),
    });
    let settled: Vec<f64> = r.taps.iter().filter(|t| t.settled).map(|t| t.phi).collect();
    let in_gap = if settled.is_empty() {
        0.0
    } else {
        settled.iter().filter(|p| **p > 0.80 && **p < 0.83).count() as f64 / settled.len() as f64
    };
    let (dphi, dphi_err) = dphi_trend(&levels, min.gamma);
    Some(ShapeSummary {
        run: r.name.clone(),
        shape: shape_label(r.shape),
        sides: r.shape.sides(),
        levels: levels.len(),
        taps: r.taps.len(),
        unsettled_taps: r.taps.iter().filter(|t| !t.settled).count(),
        thin_taps: r.taps.iter().filter(|t| t.settled && t.thin).count(),
        gamma_min: min.gamma,
        phi_min: min.mean,
        phi_min_sem: min.sem_corr,
        phi_low_sem: lowest.sem_corr,
        phi_high_sem: highest.sem_corr,
        phi_range_sem: f64::hypot(sem_at_min, sem_at_max),
        interior_minimum: interior,
        gamma_low: lowest.gamma,
        phi_at_low_gamma: lowest.mean,
        gamma_high: highest.gamma,
        phi_at_high_gamma: highest.mean,
        phi_range: pmax - pmin,
        branch_levels: pairs.len(),
        branch_max_z,
        branch_max_z_gamma,
        branch_within_2sem,
        largest_jump: largest,
        taps_in_gap: in_gap,
        dphi_high_minus_low: dphi,
        dphi_error: dphi_err,
    })
}

/// Prefer the decreasing branch when two levels share a Γ.
/// The largest change of mean φ between neighbouring levels (ordered by Γ) of one branch.
fn largest_jump(rows: &[&LevelRow], b: Branch) -> Option<Jump> {
    let mut v: Vec<&LevelRow> = rows.to_vec();
    v.sort_by(|a, b| a.gamma.total_cmp(&b.gamma));
    let mut largest: Option<Jump> = None;
    for w in v.windows(2) {
        let (a, c) = (w[0], w[1]);
        let size = (c.mean - a.mean).abs();
        if largest.as_ref().is_none_or(|j| size > j.size) {
            let (lo, hi) = (a.mean.min(c.mean), a.mean.max(c.mean));
            largest = Some(Jump {
                branch: b.name().into(),
                from_gamma: a.gamma,
                to_gamma: c.gamma,
                from_phi: a.mean,
                to_phi: c.mean,
                size,
                z: z(a, c),
                spans_gap: lo <= 0.805 && hi >= 0.825,
            });
        }
    }
    largest
}

/// A fine run (a preset's transition runs): its largest jump on each branch.
#[derive(Clone, Debug, Serialize)]
pub struct FineSummary {
    pub run: String,
    pub shape: String,
    pub sides: Option<u8>,
    pub down: Option<Jump>,
    pub up: Option<Jump>,
}

impl FineSummary {
    /// The larger of the two branches' jumps.
    fn largest(&self) -> Option<&Jump> {
        match (&self.down, &self.up) {
            (Some(d), Some(u)) => Some(if d.size >= u.size { d } else { u }),
            (d, u) => d.as_ref().or(u.as_ref()),
        }
    }
}

fn summarise_fine(r: &RunData) -> FineSummary {
    FineSummary {
        run: r.name.clone(),
        shape: shape_label(r.shape),
        sides: r.shape.sides(),
        down: largest_jump(&r.branch(Branch::Down), Branch::Down),
        up: largest_jump(&r.branch(Branch::Up), Branch::Up),
    }
}

fn branch_pref(a: &LevelRow, b: &LevelRow) -> core::cmp::Ordering {
    (a.branch == Branch::Up).cmp(&(b.branch == Branch::Up))
}

/// Δφ at equal φ on the two sides of Γ_min: Δφ(φ) is interpolated linearly on the low-Γ side
/// (Γ < Γ_min) and on the high-Γ side (Γ > Γ_min), and the difference high − low is averaged
/// over the φ values of the high side that fall in the range both sides cover. The error is
/// the typical standard error of a sample standard deviation, Δφ/√(2(n−1)), over √(points).
fn dphi_trend(levels: &[&LevelRow], gamma_min: f64) -> (Option<f64>, Option<f64>) {
    let side = |f: &dyn Fn(f64) -> bool| {
        let mut v: Vec<(f64, f64, usize)> = levels
            .iter()
            .filter(|l| l.n > 1 && f(l.gamma))
            .map(|l| (l.mean, l.std, l.n))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let low = side(&|g| g < gamma_min);
    let high = side(&|g| g > gamma_min);
    if low.len() < 2 || high.is_empty() {
        return (None, None);
    }
    let interp = |x: f64| -> Option<f64> {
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
    let diffs: Vec<(f64, f64)> = high
        .iter()
        .filter_map(|&(p, s, n)| interp(p).map(|l| (s - l, s / (2.0 * (n as f64 - 1.0)).sqrt())))
        .collect();
    if diffs.is_empty() {
        return (None, None);
    }
    let m = diffs.iter().map(|d| d.0).sum::<f64>() / diffs.len() as f64;
    let e =
        (diffs.iter().map(|d| d.1 * d.1).sum::<f64>()).sqrt() / diffs.len() as f64 * 2f64.sqrt();
    (Some(m), Some(e))
}

/// The summary of a set of runs.
pub fn summarise_runs(runs: &[RunData]) -> Summary {
    let mut coarse: Vec<&RunData> = runs.iter().filter(|r| r.role == Role::Coarse).collect();
    coarse.sort_by_key(|r| sides_key(r.shape));
    let shapes: Vec<ShapeSummary> = coarse.iter().filter_map(|r| summarise(r)).collect();
    let left_out = coarse
        .iter()
        .filter(|r| !shapes.iter().any(|s| s.run == r.name))
        .map(|r| {
            let thin = r.taps.iter().filter(|t| t.settled && t.thin).count();
            format!(
                "{}: no level with a measured φ ({} taps, {thin} on a pile too thin for the slab estimator)",
                r.name,
                r.taps.len()
            )
        })
        .collect();
    let fine: Vec<FineSummary> = runs
        .iter()
        .filter(|r| matches!(r.role, Role::Fine(_)))
        .map(summarise_fine)
        .collect();
    let anneals = anneal::summarise(runs);
    let mut claims = check_claims(&shapes, runs);
    claim_fine_transition(&mut claims, &fine);
    claim_anneal(&mut claims, &anneals);
    Summary {
        shapes,
        fine,
        anneals,
        claims,
        left_out,
    }
}

fn claim(claims: &mut Vec<Claim>, c: &str, verdict: &str, evidence: String) {
    claims.push(Claim {
        claim: c.into(),
        verdict: verdict.into(),
        evidence,
        stat: None,
    });
}

fn yes_no(ok: bool) -> &'static str {
    if ok { "consistent" } else { "not consistent" }
}

/// The shapes of a summary, by the classes the claims speak of.
struct Classes<'a> {
    all: &'a [ShapeSummary],
    polys: Vec<&'a ShapeSummary>,
    disk: Option<&'a ShapeSummary>,
    /// N = 3, 4, 6: the polygons that tile the plane.
    tilers: Vec<&'a ShapeSummary>,
    /// The other polygons.
    others: Vec<&'a ShapeSummary>,
}

impl<'a> Classes<'a> {
    fn of(shapes: &'a [ShapeSummary]) -> Classes<'a> {
        let polys: Vec<&ShapeSummary> = shapes.iter().filter(|s| s.sides.is_some()).collect();
        let tiles = |s: &&ShapeSummary| matches!(s.sides, Some(3 | 4 | 6));
        Classes {
            all: shapes,
            disk: shapes.iter().find(|s| s.sides.is_none()),
            tilers: polys.iter().copied().filter(tiles).collect(),
            others: polys.iter().copied().filter(|s| !tiles(s)).collect(),
            polys,
        }
    }

    fn by(&self, n: Option<u8>) -> Option<&'a ShapeSummary> {
        self.all.iter().find(|s| s.sides == n)
    }
}

/// The paper's claims checked one by one, in the order of SCIENCE.md, one function per claim
/// (each pushes its verdict: "consistent", "not consistent" or "not tested", with the
/// evidence). `step`: the typical ΔΓ of the coarse runs.
fn check_claims(shapes: &[ShapeSummary], runs: &[RunData]) -> Vec<Claim> {
    let c = Classes::of(shapes);
    let mut out = Vec::new();
    claim_minimum(&mut out, &c);
    claim_gamma_min_shared(&mut out, &c, level_step(runs));
    claim_branches_coincide(&mut out, &c);
    claim_tilers_near_one(&mut out, &c);
    claim_like_disks(&mut out, &c);
    claim_phi_min_rises(&mut out, &c);
    claim_disks_narrower(&mut out, &c);
    claim_discontinuity(&mut out, &c);
    claim_dphi_trends(&mut out, &c);
    out
}

/// 1. φ(Γ) has an interior minimum for every shape.
fn claim_minimum(out: &mut Vec<Claim>, c: &Classes) {
    let shapes = c.all;
    if shapes.is_empty() {
        claim(
            out,
            "φ(Γ) has a minimum φ_min at some Γ_min for every shape",
            "not tested",
            "no runs".into(),
        );
    } else {
        let with: Vec<String> = shapes
            .iter()
            .filter(|s| s.interior_minimum)
            .map(|s| s.shape.clone())
            .collect();
        let without: Vec<String> = shapes
            .iter()
            .filter(|s| !s.interior_minimum)
            .map(|s| {
                format!(
                    "{} (Γ_min {:.2} in [{:.2}, {:.2}])",
                    s.shape, s.gamma_min, s.gamma_low, s.gamma_high
                )
            })
            .collect();
        claim(
            out,
            "φ(Γ) has a minimum φ_min at some Γ_min for every shape (both ends > 2 SEM above it)",
            yes_no(without.is_empty()),
            format!(
                "interior minimum: {}; none: {}",
                list(&with),
                list(&without)
            ),
        );
        let checks = shapes
            .iter()
            .map(|s| {
                let (end, e_end) = if s.phi_at_low_gamma <= s.phi_at_high_gamma {
                    (s.phi_at_low_gamma, s.phi_low_sem)
                } else {
                    (s.phi_at_high_gamma, s.phi_high_sem)
                };
                let e = e_end.hypot(s.phi_min_sem);
                check(
                    &s.shape,
                    "φ(lower end) − φ_min",
                    end - s.phi_min,
                    e,
                    2.0 * e,
                    true,
                )
            })
            .collect();
        attach(
            out,
            checks,
            "per shape: the lower end of the Γ range more than 2 SEM above φ_min",
        );
    }
}

/// 2. Γ_min is the same for every shape (spread ≤ 2 ΔΓ).
fn claim_gamma_min_shared(out: &mut Vec<Claim>, c: &Classes, step: f64) {
    let shapes = c.all;
    if shapes.len() >= 2 {
        let g: Vec<f64> = shapes.iter().map(|s| s.gamma_min).collect();
        let spread =
            g.iter().cloned().fold(f64::MIN, f64::max) - g.iter().cloned().fold(f64::MAX, f64::min);
        claim(
            out,
            "Γ_min is the same for every shape (spread ≤ 2 ΔΓ)",
            yes_no(spread <= 2.0 * step + 1e-9),
            format!(
                "Γ_min: {}; spread {spread:.2}, ΔΓ {step:.2}",
                shapes
                    .iter()
                    .map(|s| format!("{} {:.2}", s.shape, s.gamma_min))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
        let measures = "spread of Γ_min over shapes (error: the level spacing ΔΓ, a resolution)";
        attach(
            out,
            vec![on_grid(check(
                "all shapes",
                measures,
                spread,
                step,
                2.0 * step,
                false,
            ))],
            "spread ≤ 2 ΔΓ",
        );
    } else {
        claim(
            out,
            "Γ_min is the same for every shape",
            "not tested",
            "needs at least two shapes".into(),
        );
    }
}

/// 3. The decreasing and increasing branches coincide for N ≤ 12.
fn claim_branches_coincide(out: &mut Vec<Claim>, c: &Classes) {
    let shapes = c.all;
    let both: Vec<&ShapeSummary> = shapes
        .iter()
        .filter(|s| s.branch_levels > 0 && s.sides.is_some_and(|n| n <= 12))
        .collect();
    if both.is_empty() {
        claim(
            out,
            "decreasing and increasing branches coincide for N ≤ 12",
            "not tested",
            "no run with both branches (the quick preset runs the decreasing branch only)".into(),
        );
    } else {
        let ok = both.iter().all(|s| {
            s.branch_within_2sem.unwrap_or(0.0) >= 0.85
                && s.branch_max_z.unwrap_or(f64::INFINITY) < 4.0
        });
        claim(
            out,
            "decreasing and increasing branches coincide for N ≤ 12 (≥ 85% of levels within 2 SEM, none beyond 4)",
            yes_no(ok),
            both.iter()
                .map(|s| {
                    format!(
                        "{}: {:.0}% within 2 SEM, max {:.1} SEM at Γ {:.2}",
                        s.shape,
                        100.0 * s.branch_within_2sem.unwrap_or(0.0),
                        s.branch_max_z.unwrap_or(0.0),
                        s.branch_max_z_gamma.unwrap_or(0.0)
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        );
        let measures = "largest |φ_down − φ_up| over shared Γ, in combined SEM";
        let checks = both
            .iter()
            .map(|s| {
                check(
                    &s.shape,
                    measures,
                    s.branch_max_z.unwrap_or(0.0),
                    1.0,
                    4.0,
                    false,
                )
            })
            .collect();
        attach(
            out,
            checks,
            "per shape: no level beyond 4 SEM (and ≥ 85% within 2)",
        );
    }
}

/// 4. The tilers reach φ ≈ 1 at the lowest Γ.
fn claim_tilers_near_one(out: &mut Vec<Claim>, c: &Classes) {
    let (tilers, others) = (&c.tilers, &c.others);
    if tilers.is_empty() {
        claim(
            out,
            "triangles, squares and hexagons reach φ ≈ 1 at the lowest Γ",
            "not tested",
            "no tiler runs".into(),
        );
    } else {
        let best_other = others
            .iter()
            .map(|s| s.phi_at_low_gamma)
            .fold(f64::MIN, f64::max);
        let ok = tilers.iter().all(|s| {
            s.phi_at_low_gamma >= 0.90
                && (others.is_empty() || s.phi_at_low_gamma > best_other + 0.05)
        });
        claim(
            out,
            "triangles, squares and hexagons reach φ ≈ 1 at the lowest Γ (≥ 0.90, and > 0.05 above every non-tiler)",
            yes_no(ok),
            format!(
                "{}; best non-tiler {}",
                tilers
                    .iter()
                    .map(|s| format!(
                        "{} φ = {:.3} at Γ {:.2}",
                        s.shape, s.phi_at_low_gamma, s.gamma_low
                    ))
                    .collect::<Vec<_>>()
                    .join(", "),
                if others.is_empty() {
                    "—".into()
                } else {
                    format!("{best_other:.3}")
                }
            ),
        );
        let best = others
            .iter()
            .max_by(|a, b| a.phi_at_low_gamma.total_cmp(&b.phi_at_low_gamma));
        let mut checks = Vec::new();
        for t in tilers {
            checks.push(check(
                &t.shape,
                "φ at the lowest Γ",
                t.phi_at_low_gamma,
                t.phi_low_sem,
                0.90,
                true,
            ));
            if let Some(o) = best {
                checks.push(check(
                    &format!("{} − {}", t.shape, o.shape),
                    "φ(tiler) − φ(best non-tiler) at the lowest Γ",
                    t.phi_at_low_gamma - o.phi_at_low_gamma,
                    t.phi_low_sem.hypot(o.phi_low_sem),
                    0.05,
                    true,
                ));
            }
        }
        attach(
            out,
            checks,
            "per tiler: φ(lowest Γ) > 0.90 and > best non-tiler + 0.05",
        );
    }
}

/// 5. The other polygons reach φ similar to disks at low Γ.
fn claim_like_disks(out: &mut Vec<Claim>, c: &Classes) {
    let (disk, others) = (c.disk, &c.others);
    match disk {
        Some(d) if !others.is_empty() => {
            let worst = others
                .iter()
                .map(|s| (s.phi_at_low_gamma - d.phi_at_low_gamma).abs())
                .fold(0.0, f64::max);
            claim(
                out,
                "the other polygons reach packing fractions similar to disks at low Γ (within 0.03)",
                yes_no(worst <= 0.03),
                format!(
                    "disks {:.3}; {}",
                    d.phi_at_low_gamma,
                    others
                        .iter()
                        .map(|s| format!("{} {:.3}", s.shape, s.phi_at_low_gamma))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
            let checks = others
                .iter()
                .map(|s| {
                    check(
                        &s.shape,
                        "|φ − φ(disks)| at the lowest Γ",
                        (s.phi_at_low_gamma - d.phi_at_low_gamma).abs(),
                        s.phi_low_sem.hypot(d.phi_low_sem),
                        0.03,
                        false,
                    )
                })
                .collect();
            attach(
                out,
                checks,
                "per non-tiler: |φ − φ(disks)| < 0.03 at the lowest Γ",
            );
        }
        _ => claim(
            out,
            "the other polygons reach packing fractions similar to disks at low Γ",
            "not tested",
            "needs disks and a non-tiling polygon".into(),
        ),
    }
}

/// 6. φ_min rises with N for the non-tilers; the tilers lie above their trend.
fn claim_phi_min_rises(out: &mut Vec<Claim>, c: &Classes) {
    let (tilers, others) = (&c.tilers, &c.others);
    if others.len() >= 2 {
        let mut ok = true;
        for w in others.windows(2) {
            let tol = 2.0 * w[0].phi_min_sem.hypot(w[1].phi_min_sem);
            if w[1].phi_min < w[0].phi_min - tol {
                ok = false;
            }
        }
        claim(
            out,
            "φ_min rises with N for the non-tiling polygons (monotone within 2 SEM)",
            yes_no(ok),
            others
                .iter()
                .map(|s| format!("{} {:.3}±{:.3}", s.shape, s.phi_min, s.phi_min_sem))
                .collect::<Vec<_>>()
                .join(", "),
        );
        let checks = others
            .windows(2)
            .map(|w| {
                let e = w[0].phi_min_sem.hypot(w[1].phi_min_sem);
                check(
                    &format!("{} → {}", w[0].shape, w[1].shape),
                    "φ_min(next N) − φ_min(N)",
                    w[1].phi_min - w[0].phi_min,
                    e,
                    -2.0 * e,
                    true,
                )
            })
            .collect();
        attach(
            out,
            checks,
            "per neighbouring pair: φ_min(next N) > φ_min(N) − 2 SEM",
        );
        if !tilers.is_empty() {
            claim(
                out,
                "the tilers' φ_min lies above the non-tilers' trend",
                yes_no(
                    tilers
                        .iter()
                        .all(|t| others.iter().all(|o| t.phi_min > o.phi_min)),
                ),
                format!(
                    "tilers {}; non-tilers up to {:.3}",
                    tilers
                        .iter()
                        .map(|s| format!("{} {:.3}", s.shape, s.phi_min))
                        .collect::<Vec<_>>()
                        .join(", "),
                    others.iter().map(|s| s.phi_min).fold(f64::MIN, f64::max)
                ),
            );
            let mut checks = Vec::new();
            for t in tilers {
                for o in others {
                    checks.push(check(
                        &format!("{} − {}", t.shape, o.shape),
                        "φ_min(tiler) − φ_min(non-tiler)",
                        t.phi_min - o.phi_min,
                        t.phi_min_sem.hypot(o.phi_min_sem),
                        0.0,
                        true,
                    ));
                }
            }
            attach(
                out,
                checks,
                "per tiler and non-tiler: φ_min(tiler) > φ_min(non-tiler)",
            );
        }
    } else {
        claim(
            out,
            "φ_min rises with N for the non-tiling polygons",
            "not tested",
            "needs at least two non-tiling polygons".into(),
        );
    }
}

/// 7. Disks span a narrower range of φ than every polygon.
fn claim_disks_narrower(out: &mut Vec<Claim>, c: &Classes) {
    let (disk, polys) = (c.disk, &c.polys);
    match disk {
        Some(d) if !polys.is_empty() => {
            let narrower = polys.iter().all(|s| d.phi_range < s.phi_range);
            claim(
                out,
                "disks span a narrower range of φ than every polygon",
                yes_no(narrower),
                format!(
                    "disks {:.3}; {}",
                    d.phi_range,
                    polys
                        .iter()
                        .map(|s| format!("{} {:.3}", s.shape, s.phi_range))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
            let checks = polys
                .iter()
                .map(|s| {
                    check(
                        &s.shape,
                        "φ range (polygon) − φ range (disks)",
                        s.phi_range - d.phi_range,
                        s.phi_range_sem.hypot(d.phi_range_sem),
                        0.0,
                        true,
                    )
                })
                .collect();
            attach(
                out,
                checks,
                "per polygon: its φ range wider than the disks'",
            );
        }
        _ => claim(
            out,
            "disks span a narrower range of φ than every polygon",
            "not tested",
            "needs disks and polygons".into(),
        ),
    }
}

/// 8. N ≥ 13: a discontinuity in mean φ across 0.80–0.83, and single taps in the band.
/// 9. None for disks.
fn claim_discontinuity(out: &mut Vec<Claim>, c: &Classes) {
    let (disk, polys) = (c.disk, &c.polys);
    let big: Vec<&ShapeSummary> = polys
        .iter()
        .copied()
        .filter(|s| s.sides.is_some_and(|n| n >= 13))
        .collect();
    if big.is_empty() {
        claim(
            out,
            "N ≥ 13: a discontinuity in mean φ, leaving a gap between ≈ 0.80 and 0.83",
            "not tested",
            "no runs with N ≥ 13".into(),
        );
    } else {
        let ok = big.iter().all(|s| {
            s.largest_jump
                .as_ref()
                .is_some_and(|j| j.spans_gap && j.z > 3.0)
        });
        claim(
            out,
            "N ≥ 13: a discontinuity in mean φ, leaving a gap between ≈ 0.80 and 0.83 (the largest jump between neighbouring levels crosses the band, > 3 SEM)",
            yes_no(ok),
            big.iter()
                .map(|s| jump_text(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
        attach(
            out,
            big.iter().map(|s| jump_check(s, true)).collect(),
            "per shape N ≥ 13: the largest jump crosses 0.80–0.83 and exceeds 3 SEM",
        );
        claim(
            out,
            "N ≥ 13: single taps with 0.80 < φ < 0.83 are common (only the means show the gap)",
            yes_no(big.iter().all(|s| s.taps_in_gap >= 0.02)),
            big.iter()
                .map(|s| {
                    format!(
                        "{}: {:.1}% of settled taps in the band",
                        s.shape,
                        100.0 * s.taps_in_gap
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        );
        let checks = big
            .iter()
            .map(|s| {
                let (p, n) = (s.taps_in_gap, s.taps.max(1) as f64);
                // The binomial error of a fraction (uncorrelated taps; a lower bound).
                let e = (p * (1.0 - p) / n).sqrt().max(0.5 / n);
                check(
                    &s.shape,
                    "fraction of settled taps with 0.80 < φ < 0.83",
                    p,
                    e,
                    0.02,
                    true,
                )
            })
            .collect();
        attach(
            out,
            checks,
            "per shape N ≥ 13: at least 2% of settled taps in the band",
        );
    }
    if let Some(d) = disk {
        claim(
            out,
            "disks show no such discontinuity",
            yes_no(
                !d.largest_jump
                    .as_ref()
                    .is_some_and(|j| j.spans_gap && j.z > 3.0),
            ),
            jump_text(d),
        );
        attach(
            out,
            vec![jump_check(d, false)],
            "the disks' largest jump does not both cross 0.80–0.83 and exceed 3 SEM",
        );
    }
}

/// What the Δφ claims compare.
const DPHI: &str = "Δφ(high Γ) − Δφ(low Γ) at equal φ";

/// 10. The Δφ trends at equal φ on the two sides of φ_min.
fn claim_dphi_trends(out: &mut Vec<Claim>, c: &Classes) {
    let shapes = c.all;
    let trend =
        |s: &ShapeSummary| -> Option<(f64, f64)> { Some((s.dphi_high_minus_low?, s.dphi_error?)) };
    let describe = |s: &ShapeSummary| match trend(s) {
        Some((m, e)) => format!("{}: Δφ(high Γ) − Δφ(low Γ) = {m:+.4} ± {e:.4}", s.shape),
        None => format!(
            "{}: not measurable (needs levels with equal φ on both sides of Γ_min)",
            s.shape
        ),
    };
    for (sides, text, want) in [
        (
            vec![Some(3u8), Some(4)],
            "triangles and squares: at equal φ, Δφ is larger on the high-Γ side (reversed)",
            1i8,
        ),
        (
            vec![Some(5)],
            "pentagons: equal Δφ on both sides of φ_min",
            0,
        ),
    ] {
        let ss: Vec<&ShapeSummary> = sides.iter().filter_map(|n| c.by(*n)).collect();
        let measured: Vec<(f64, f64)> = ss.iter().filter_map(|s| trend(s)).collect();
        if measured.is_empty() {
            claim(
                out,
                text,
                "not tested",
                if ss.is_empty() {
                    "shape not run".into()
                } else {
                    ss.iter()
                        .map(|s| describe(s))
                        .collect::<Vec<_>>()
                        .join("; ")
                },
            );
            continue;
        }
        let ok = measured.iter().all(|&(m, e)| match want {
            1 => m > 0.0,
            _ => m.abs() <= 2.0 * e.max(1e-4),
        });
        claim(
            out,
            text,
            yes_no(ok),
            ss.iter()
                .map(|s| describe(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
        let checks = ss
            .iter()
            .filter_map(|s| Some((s, trend(s)?)))
            .map(|(s, (m, e))| match want {
                1 => check(&s.shape, DPHI, m, e, 0.0, true),
                _ => {
                    let e = e.max(1e-4);
                    check(
                        &s.shape,
                        "|Δφ(high Γ) − Δφ(low Γ)|",
                        m.abs(),
                        e,
                        2.0 * e,
                        false,
                    )
                }
            })
            .collect();
        let test = match want {
            1 => "per shape: Δφ(high Γ) − Δφ(low Γ) > 0",
            _ => "per shape: |Δφ(high Γ) − Δφ(low Γ)| within 2 errors",
        };
        attach(out, checks, test);
    }
    let rest: Vec<&ShapeSummary> = shapes
        .iter()
        .filter(|s| !matches!(s.sides, Some(3..=5)))
        .collect();
    let measured: Vec<&ShapeSummary> = rest
        .iter()
        .copied()
        .filter(|s| trend(s).is_some())
        .collect();
    if measured.is_empty() {
        claim(
            out,
            "other shapes and disks: at equal φ, Δφ is smaller on the high-Γ side",
            "not tested",
            rest.iter()
                .map(|s| describe(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
    } else {
        claim(
            out,
            "other shapes and disks: at equal φ, Δφ is smaller on the high-Γ side",
            yes_no(
                measured
                    .iter()
                    .all(|s| trend(s).is_some_and(|(m, _)| m < 0.0)),
            ),
            rest.iter()
                .map(|s| describe(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
        let checks = measured
            .iter()
            .filter_map(|s| Some((s, trend(s)?)))
            .map(|(s, (m, e))| check(&s.shape, DPHI, m, e, 0.0, false))
            .collect();
        attach(out, checks, "per shape: Δφ(high Γ) − Δφ(low Γ) < 0");
    }
}

/// The largest jump of `s` as a check against 3 SEM (a jump that does not cross the band
/// counts as 0): `above` for "there is a discontinuity", not for "there is none".
fn jump_check(s: &ShapeSummary, above: bool) -> Check {
    let z = s
        .largest_jump
        .as_ref()
        .map_or(0.0, |j| if j.spans_gap { j.z } else { 0.0 });
    check(
        &s.shape,
        "largest jump in mean φ between neighbouring levels across 0.80–0.83, in SEM",
        z,
        1.0,
        3.0,
        above,
    )
}

/// Claim 11, on the fine schedule: a discontinuity for every N ≥ 13 and none for N ≤ 12;
/// N = 14's inside Γ ∈ [2.8, 4.0]. (Only where the preset has fine runs.)
fn claim_fine_transition(out: &mut Vec<Claim>, fine: &[FineSummary]) {
    if fine.is_empty() {
        return;
    }
    let text = |f: &FineSummary| match f.largest() {
        Some(j) => format!(
            "{} ({}): {:.3} ({:.1} SEM) at Γ {:.2}→{:.2} on the {} branch{}",
            f.shape,
            f.run,
            j.size,
            j.z,
            j.from_gamma,
            j.to_gamma,
            j.branch,
            if j.spans_gap {
                ", across 0.80–0.83"
            } else {
                ""
            }
        ),
        None => format!("{} ({}): fewer than two levels", f.shape, f.run),
    };
    // A discontinuity on either branch: the larger z of the branches' largest jumps that
    // cross the band.
    let jump_z = |f: &FineSummary| {
        [&f.down, &f.up]
            .into_iter()
            .flatten()
            .filter(|j| j.spans_gap)
            .map(|j| j.z)
            .fold(0.0, f64::max)
    };
    let onset = |f: &FineSummary| f.sides.is_some_and(|n| n >= 13);
    let ok = fine.iter().all(|f| (jump_z(f) > 3.0) == onset(f));
    claim(
        out,
        "on a fine ΔΓ: a discontinuity across 0.80–0.83 (> 3 SEM) for every N ≥ 13, none for N ≤ 12",
        yes_no(ok),
        fine.iter().map(text).collect::<Vec<_>>().join("; "),
    );
    let measures = "largest jump in mean φ across 0.80–0.83 on the fine schedule, in SEM";
    let checks = fine
        .iter()
        .map(|f| check(&f.run, measures, jump_z(f), 1.0, 3.0, onset(f)))
        .collect();
    attach(
        out,
        checks,
        "per fine run: a jump > 3 SEM across the band if N ≥ 13, none if N ≤ 12",
    );
    let n14: Vec<&FineSummary> = fine.iter().filter(|f| f.sides == Some(14)).collect();
    let located: Vec<(&FineSummary, &Jump)> = n14
        .iter()
        .filter_map(|f| Some((*f, f.largest()?)))
        .collect();
    if located.is_empty() {
        return;
    }
    let inside = |j: &Jump| {
        let (lo, hi) = (j.from_gamma.min(j.to_gamma), j.from_gamma.max(j.to_gamma));
        lo >= 2.8 - 1e-9 && hi <= 4.0 + 1e-9
    };
    claim(
        out,
        "N = 14: the jump lies inside Γ ∈ [2.8, 4.0]",
        yes_no(located.iter().all(|(_, j)| inside(j))),
        located
            .iter()
            .map(|(f, _)| text(f))
            .collect::<Vec<_>>()
            .join("; "),
    );
    let checks = located
        .iter()
        .map(|(f, j)| {
            let mid = 0.5 * (j.from_gamma + j.to_gamma);
            let half_step = 0.5 * (j.to_gamma - j.from_gamma).abs();
            on_grid(check(
                &f.run,
                "|Γ of the jump − 3.4| (error: half the level spacing, a resolution)",
                (mid - 3.4).abs() + half_step,
                half_step.max(1e-3),
                0.6,
                false,
            ))
        })
        .collect();
    attach(
        out,
        checks,
        "per N = 14 fine run: the jump's two levels within [2.8, 4.0]",
    );
}

/// Claim 12, the tilers' slow anneal: would the paper's 25 000-tap descent reach φ ≥ 0.90 on
/// the measured growth law? (Only where the preset has anneals.)
fn claim_anneal(out: &mut Vec<Claim>, anneals: &[AnnealSummary]) {
    if anneals.is_empty() {
        return;
    }
    claim(
        out,
        "tilers annealed at low Γ approach φ ≈ 1: a 25 000-tap descent would reach φ ≥ 0.90 (φ = a + b·ln tap, fitted to the anneal)",
        yes_no(anneals.iter().all(|a| a.at_paper_taps >= 0.90)),
        anneals
            .iter()
            .map(|a| {
                format!(
                    "{} at Γ {:.2}: φ {:.3} → {:.3} over {} taps, {:+.4} ± {:.4} per decade, {:.3} ± {:.3} at 25 000",
                    a.shape,
                    a.gamma,
                    a.phi_first,
                    a.phi_last,
                    a.taps,
                    a.per_decade,
                    a.per_decade_error,
                    a.at_paper_taps,
                    a.at_paper_taps_error
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
    );
    let checks = anneals
        .iter()
        .map(|a| {
            check(
                &a.run,
                "φ at 25 000 taps on the fitted law",
                a.at_paper_taps,
                a.at_paper_taps_error,
                0.90,
                true,
            )
        })
        .collect();
    attach(
        out,
        checks,
        "per anneal: φ(25 000 taps) extrapolated ≥ 0.90",
    );
}

fn jump_text(s: &ShapeSummary) -> String {
    match &s.largest_jump {
        Some(j) => format!(
            "{}: largest jump {:.3} ({:.1} SEM) from φ {:.3} at Γ {:.2} to {:.3} at Γ {:.2} ({} branch){}",
            s.shape,
            j.size,
            j.z,
            j.from_phi,
            j.from_gamma,
            j.to_phi,
            j.to_gamma,
            j.branch,
            if j.spans_gap {
                ", across 0.80–0.83"
            } else {
                ""
            }
        ),
        None => format!("{}: fewer than two levels", s.shape),
    }
}

fn list(v: &[String]) -> String {
    if v.is_empty() {
        "—".into()
    } else {
        v.join(", ")
    }
}

/// The typical spacing of Γ levels of the coarse runs.
fn level_step(runs: &[RunData]) -> f64 {
    let mut steps: Vec<f64> = Vec::new();
    for r in runs.iter().filter(|r| r.role == Role::Coarse) {
        let mut g: Vec<f64> = r.branch(Branch::Down).iter().map(|l| l.gamma).collect();
        g.sort_by(f64::total_cmp);
        steps.extend(g.windows(2).map(|w| w[1] - w[0]));
    }
    steps.sort_by(f64::total_cmp);
    steps.get(steps.len() / 2).copied().unwrap_or(0.0)
}

/// The summary as Markdown.
pub fn to_markdown(s: &Summary, title: &str) -> String {
    let mut m = format!("# {title}\n\n");
    m.push_str("Measured from the run directories; every verdict below is computed from the data in this directory, not assumed.\n\n");
    m.push_str("SEM is the standard error of a level's mean φ corrected for the correlation between successive taps: std·√(2τ/n), τ the integrated autocorrelation time of the level's averaged taps (`tau_phi` in levels.csv; 1/2 for independent taps, when this is std/√n). The figures' error bars are the plain std/√n.\n\n");
    m.push_str("## Per shape\n\n| shape | levels | taps (unsettled; thin) | Γ_min | φ_min ± SEM | φ at lowest Γ | φ at highest Γ | φ range | branches: within 2 SEM / max | largest jump | taps in 0.80–0.83 | Δφ high − low |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for x in &s.shapes {
        let br = match (x.branch_within_2sem, x.branch_max_z) {
            (Some(w), Some(z)) => format!("{:.0}% / {z:.1}", 100.0 * w),
            _ => "one branch".into(),
        };
        let jump = x.largest_jump.as_ref().map_or("—".into(), |j| {
            format!(
                "{:.3} at Γ {:.2}→{:.2} ({:.1} SEM)",
                j.size, j.from_gamma, j.to_gamma, j.z
            )
        });
        let dphi = match (x.dphi_high_minus_low, x.dphi_error) {
            (Some(d), Some(e)) => format!("{d:+.4} ± {e:.4}"),
            _ => "—".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} ({}{}) | {:.2} | {:.4} ± {:.4} | {:.4} (Γ {:.2}) | {:.4} (Γ {:.2}) | {:.4} | {} | {} | {:.1}% | {} |",
            x.shape,
            x.levels,
            x.taps,
            x.unsettled_taps,
            if x.thin_taps > 0 {
                format!("; {} thin", x.thin_taps)
            } else {
                String::new()
            },
            x.gamma_min,
            x.phi_min,
            x.phi_min_sem,
            x.phi_at_low_gamma,
            x.gamma_low,
            x.phi_at_high_gamma,
            x.gamma_high,
            x.phi_range,
            br,
            jump,
            100.0 * x.taps_in_gap,
            dphi
        );
    }
    if !s.fine.is_empty() {
        m.push_str("\n## Fine runs (the transition)\n\n| run | shape | largest jump, decreasing Γ | largest jump, increasing Γ |\n|---|---|---|---|\n");
        let j = |j: &Option<Jump>| {
            j.as_ref().map_or("—".into(), |j| {
                format!(
                    "{:.3} ({:.1} SEM) at Γ {:.2}→{:.2}, φ {:.3}→{:.3}{}",
                    j.size,
                    j.z,
                    j.from_gamma,
                    j.to_gamma,
                    j.from_phi,
                    j.to_phi,
                    if j.spans_gap {
                        ", across 0.80–0.83"
                    } else {
                        ""
                    }
                )
            })
        };
        for f in &s.fine {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} |",
                f.run,
                f.shape,
                j(&f.down),
                j(&f.up)
            );
        }
    }
    if !s.anneals.is_empty() {
        m.push_str("\n## Slow anneals\n\nφ of the settled taps fitted as a + b·ln(tap); errors allow for correlated taps.\n\n| run | shape | Γ | taps | φ, first tenth | φ, last tenth | rise per decade of taps | φ at 25 000 taps |\n|---|---|---|---|---|---|---|---|\n");
        for a in &s.anneals {
            let _ = writeln!(
                m,
                "| {} | {} | {:.2} | {} | {:.4} | {:.4} | {:+.4} ± {:.4} | {:.3} ± {:.3} |",
                a.run,
                a.shape,
                a.gamma,
                a.taps,
                a.phi_first,
                a.phi_last,
                a.per_decade,
                a.per_decade_error,
                a.at_paper_taps,
                a.at_paper_taps_error
            );
        }
    }
    if !s.left_out.is_empty() {
        m.push_str("\nLeft out (φ is not measured on a pile whose slab is lower than two particle diameters):\n\n");
        for l in &s.left_out {
            let _ = writeln!(m, "- {l}");
        }
    }
    m.push_str("\n## The paper's claims, checked\n\nEach claim is a set of comparisons (the test); the deciding one is the weakest pass when all pass, the strongest failure otherwise. Its margin is (effect − threshold)/error, positive when the claim holds: a verdict is **decided** at a margin of 3 errors or more, otherwise it is underpowered and the table says how many times the averaged taps per level would decide it (errors fall as 1/√taps, the effect as measured).\n\n| claim | verdict | deciding comparison: effect ± error (threshold) | margin | power | test | evidence |\n|---|---|---|---|---|---|---|\n");
    for c in &s.claims {
        let (cmp, margin, power, test) = match &c.stat {
            Some(st) => {
                let d = &st.deciding;
                (
                    format!(
                        "{}: {} = {:.4} ± {:.4} ({:.4})",
                        d.who, d.measures, d.effect, d.error, d.threshold
                    ),
                    format!("{:+.1}", st.margin),
                    match st.taps_factor {
                        None if st.deciding.resolution && !st.decided => {
                            "resolution-limited: a finer Γ grid would decide it".to_string()
                        }
                        None if st.frozen => {
                            "frozen: a level's taps left φ within 10⁻⁴ (one microstate)".to_string()
                        }
                        None => "decided".to_string(),
                        Some(k) if k > 100.0 => "underpowered: > 100× the taps".to_string(),
                        Some(k) => format!("underpowered: ≈ {k:.1}× the taps"),
                    },
                    st.test.clone(),
                )
            }
            None => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        let _ = writeln!(
            m,
            "| {} | **{}** | {cmp} | {margin} | {power} | {test} | {} |",
            c.claim, c.verdict, c.evidence
        );
    }
    m
}

#[cfg(test)]
mod tests {
    //! Each claim's function on synthetic shapes built to pass it, to fail it, and at the edge
    //! of its threshold.
    use super::*;

    fn shape(sides: Option<u8>) -> ShapeSummary {
        ShapeSummary {
            run: "r".into(),
            shape: sides.map_or("disks".into(), |n| format!("N = {n}")),
            sides,
            levels: 10,
            taps: 100,
            unsettled_taps: 0,
            thin_taps: 0,
            gamma_min: 4.0,
            phi_min: 0.75,
            phi_min_sem: 0.002,
            phi_low_sem: 0.002,
            phi_high_sem: 0.002,
            phi_range_sem: 0.003,
            interior_minimum: true,
            gamma_low: 1.0,
            phi_at_low_gamma: 0.84,
            gamma_high: 12.0,
            phi_at_high_gamma: 0.78,
            phi_range: 0.09,
            branch_levels: 0,
            branch_max_z: None,
            branch_max_z_gamma: None,
            branch_within_2sem: None,
            largest_jump: None,
            taps_in_gap: 0.0,
            dphi_high_minus_low: None,
            dphi_error: None,
        }
    }

    /// The verdicts `f` gives for `shapes`.
    fn verdicts(shapes: &[ShapeSummary], f: fn(&mut Vec<Claim>, &Classes)) -> Vec<String> {
        let mut out = Vec::new();
        f(&mut out, &Classes::of(shapes));
        out.into_iter().map(|c| c.verdict).collect()
    }

    const OK: &str = "consistent";
    const NO: &str = "not consistent";
    const NT: &str = "not tested";

    #[test]
    fn minimum() {
        let mut s = vec![shape(Some(5)), shape(None)];
        assert_eq!(verdicts(&s, claim_minimum), [OK]);
        s[1].interior_minimum = false;
        assert_eq!(verdicts(&s, claim_minimum), [NO]);
        assert_eq!(verdicts(&[], claim_minimum), [NT]);
    }

    #[test]
    fn gamma_min_shared_up_to_two_steps() {
        let mut s = vec![shape(Some(5)), shape(Some(7))];
        s[1].gamma_min = 4.6;
        let mut out = Vec::new();
        claim_gamma_min_shared(&mut out, &Classes::of(&s), 0.3);
        assert_eq!(out[0].verdict, OK, "spread 0.6 = 2 ΔΓ: at the edge");
        s[1].gamma_min = 4.61;
        out.clear();
        claim_gamma_min_shared(&mut out, &Classes::of(&s), 0.3);
        assert_eq!(out[0].verdict, NO);
        out.clear();
        claim_gamma_min_shared(&mut out, &Classes::of(&s[..1]), 0.3);
        assert_eq!(out[0].verdict, NT);
    }

    #[test]
    fn branches_coincide_for_n_up_to_12() {
        let mut s = vec![shape(Some(5))];
        assert_eq!(verdicts(&s, claim_branches_coincide), [NT], "one branch");
        s[0].branch_levels = 20;
        s[0].branch_within_2sem = Some(0.85);
        s[0].branch_max_z = Some(3.9);
        assert_eq!(
            verdicts(&s, claim_branches_coincide),
            [OK],
            "85 %: at the edge"
        );
        s[0].branch_within_2sem = Some(0.84);
        assert_eq!(verdicts(&s, claim_branches_coincide), [NO]);
        s[0].branch_within_2sem = Some(1.0);
        s[0].branch_max_z = Some(4.0);
        assert_eq!(
            verdicts(&s, claim_branches_coincide),
            [NO],
            "a level 4 SEM apart"
        );
        s[0].sides = Some(14);
        assert_eq!(
            verdicts(&s, claim_branches_coincide),
            [NT],
            "N = 14 is not claimed"
        );
    }

    #[test]
    fn tilers_near_one_and_above_the_others() {
        let mut s = vec![shape(Some(4)), shape(Some(5))];
        s[0].phi_at_low_gamma = 0.90;
        s[1].phi_at_low_gamma = 0.849;
        assert_eq!(
            verdicts(&s, claim_tilers_near_one),
            [OK],
            "0.90, and 0.051 above"
        );
        s[0].phi_at_low_gamma = 0.899;
        assert_eq!(verdicts(&s, claim_tilers_near_one), [NO], "below 0.90");
        s[0].phi_at_low_gamma = 0.95;
        s[1].phi_at_low_gamma = 0.91;
        assert_eq!(verdicts(&s, claim_tilers_near_one), [NO], "not 0.05 above");
        assert_eq!(verdicts(&s[1..], claim_tilers_near_one), [NT]);
    }

    /// The statistic: the deciding comparison is the weakest pass or the strongest failure,
    /// its margin (effect − threshold)/error, decided at 3, with the taps that would decide it.
    #[test]
    fn each_verdict_carries_its_deciding_comparison_and_power() {
        let stat = |s: &[ShapeSummary]| {
            let mut out = Vec::new();
            claim_tilers_near_one(&mut out, &Classes::of(s));
            out[0].stat.clone().unwrap()
        };
        let mut s = vec![shape(Some(4)), shape(Some(6)), shape(Some(5))];
        (
            s[0].phi_at_low_gamma,
            s[1].phi_at_low_gamma,
            s[2].phi_at_low_gamma,
        ) = (0.93, 0.91, 0.80);
        // Both tilers pass; squares by 0.03 = 15 errors, hexagons by 0.01 = 5: hexagons decide.
        let st = stat(&s);
        assert_eq!(st.deciding.who, "N = 6");
        assert!((st.margin - 5.0).abs() < 1e-9 && st.decided && st.taps_factor.is_none());
        // Hexagons 0.001 below 0.90: a failure by half an error, not decided; (3/0.5)² = 36×.
        s[1].phi_at_low_gamma = 0.899;
        let st = stat(&s);
        assert_eq!(st.deciding.who, "N = 6");
        assert!((st.margin + 0.5).abs() < 1e-9 && !st.decided);
        assert!((st.taps_factor.unwrap() - 36.0).abs() < 1e-6);
        // A clear failure of one decides against the claim whatever the others do.
        s[1].phi_at_low_gamma = 0.85;
        let st = stat(&s);
        assert!(st.margin <= -3.0 && st.decided, "{st:?}");
        // A frozen level (error below 10⁻⁴) that fails is reported as such, not as decided.
        s[1].phi_low_sem = 5e-5;
        let st = stat(&s);
        assert!(
            st.frozen && !st.decided && st.taps_factor.is_none(),
            "{st:?}"
        );
        s[1].phi_low_sem = 0.002;
        // A comparison on the Γ grid is not decided by more taps.
        let mut g = vec![shape(Some(5)), shape(Some(7))];
        g[1].gamma_min = 4.5;
        let mut out = Vec::new();
        claim_gamma_min_shared(&mut out, &Classes::of(&g), 0.3);
        let st = out[0].stat.clone().unwrap();
        assert!(
            st.deciding.resolution && !st.decided && st.taps_factor.is_none(),
            "{st:?}"
        );
        // Not tested: no statistic.
        let mut out = Vec::new();
        claim_tilers_near_one(&mut out, &Classes::of(&s[2..]));
        assert!(out[0].stat.is_none());
        // Every claim with data carries one, and the table shows it.
        let all = vec![
            shape(Some(3)),
            shape(Some(4)),
            shape(Some(5)),
            shape(Some(14)),
            shape(None),
        ];
        let claims = check_claims(&all, &[]);
        for c in claims.iter().filter(|c| c.verdict != NT) {
            assert!(c.stat.is_some(), "{}: no statistic", c.claim);
        }
        let md = to_markdown(
            &Summary {
                shapes: all,
                fine: vec![],
                anneals: vec![],
                claims,
                left_out: vec![],
            },
            "t",
        );
        assert!(
            md.contains("| margin | power | test |") && md.contains("decided"),
            "{md}"
        );
    }

    fn fine(sides: u8, z: f64, from: f64, to: f64, spans: bool) -> FineSummary {
        FineSummary {
            run: format!("n{sides}-fine-1"),
            shape: format!("N = {sides}"),
            sides: Some(sides),
            down: Some(Jump {
                branch: "down".into(),
                from_gamma: from,
                to_gamma: to,
                from_phi: 0.84,
                to_phi: 0.79,
                size: 0.05,
                z,
                spans_gap: spans,
            }),
            up: None,
        }
    }

    #[test]
    fn fine_transition_for_n_at_least_13_only_and_n14_inside_its_window() {
        let verdicts = |f: &[FineSummary]| {
            let mut out = Vec::new();
            claim_fine_transition(&mut out, f);
            out.into_iter().map(|c| c.verdict).collect::<Vec<_>>()
        };
        assert!(verdicts(&[]).is_empty(), "no fine runs: no claim");
        let mut f = vec![
            fine(12, 1.0, 3.0, 3.25, true),
            fine(14, 3.1, 3.0, 3.25, true),
        ];
        assert_eq!(verdicts(&f), [OK, OK]);
        f[0].down.as_mut().unwrap().z = 3.1;
        assert_eq!(verdicts(&f), [NO, OK], "N = 12 with a jump");
        f[0].down.as_mut().unwrap().z = 1.0;
        f[1].down.as_mut().unwrap().z = 3.0;
        assert_eq!(verdicts(&f), [NO, OK], "N = 14 at 3 SEM: not beyond");
        f[1].down.as_mut().unwrap().z = 5.0;
        f[1].down.as_mut().unwrap().spans_gap = false;
        assert_eq!(verdicts(&f)[0], NO, "a jump that does not cross the band");
        let mut g = fine(14, 5.0, 3.0, 3.25, false);
        g.up = Some(Jump {
            size: 0.02,
            branch: "up".into(),
            spans_gap: true,
            ..g.down.clone().unwrap()
        });
        assert_eq!(
            verdicts(&[g])[0],
            OK,
            "a crossing jump on the other branch counts"
        );
        let f = vec![fine(14, 5.0, 4.0, 4.25, true)];
        assert_eq!(verdicts(&f), [OK, NO], "N = 14's jump outside [2.8, 4.0]");
        let f = vec![fine(14, 5.0, 3.75, 4.0, true)];
        assert_eq!(verdicts(&f), [OK, OK], "at the window's edge");
    }

    #[test]
    fn anneal_reaches_0_90_at_the_papers_taps() {
        let a = |at: f64| AnnealSummary {
            run: "n04-anneal".into(),
            shape: "squares".into(),
            gamma: 0.5,
            taps: 400,
            phi_first: 0.85,
            phi_last: 0.87,
            per_decade: 0.01,
            per_decade_error: 0.002,
            at_paper_taps: at,
            at_paper_taps_error: 0.004,
        };
        let v = |x: &[AnnealSummary]| {
            let mut out = Vec::new();
            claim_anneal(&mut out, x);
            out
        };
        assert!(v(&[]).is_empty());
        assert_eq!(v(&[a(0.90)])[0].verdict, OK, "at the edge");
        assert_eq!(v(&[a(0.8999)])[0].verdict, NO);
        let c = &v(&[a(0.92), a(0.91)])[0];
        let st = c.stat.as_ref().unwrap();
        assert!((st.margin - 2.5).abs() < 1e-9 && !st.decided, "{st:?}");
    }

    #[test]
    fn non_tilers_like_disks_within_0_03() {
        let mut s = vec![shape(Some(5)), shape(None)];
        s[0].phi_at_low_gamma = 0.84;
        s[1].phi_at_low_gamma = 0.8125;
        assert_eq!(verdicts(&s, claim_like_disks), [OK], "0.0275 apart");
        s[1].phi_at_low_gamma = 0.8075;
        assert_eq!(verdicts(&s, claim_like_disks), [NO], "0.0325 apart");
        assert_eq!(verdicts(&s[..1], claim_like_disks), [NT], "no disks");
    }

    #[test]
    fn phi_min_rises_within_two_sem() {
        let mut s = vec![shape(Some(5)), shape(Some(7)), shape(Some(4))];
        s[0].phi_min = 0.75;
        s[1].phi_min = 0.76;
        s[2].phi_min = 0.80;
        assert_eq!(verdicts(&s, claim_phi_min_rises), [OK, OK]);
        // A fall of 2.5 SEM (combined SEM 0.002·√2 ≈ 0.0028, tolerance 0.0057).
        s[1].phi_min = 0.75 - 0.007;
        assert_eq!(verdicts(&s, claim_phi_min_rises)[0], NO);
        s[1].phi_min = 0.75 - 0.005;
        assert_eq!(verdicts(&s, claim_phi_min_rises)[0], OK, "within 2 SEM");
        s[2].phi_min = 0.70;
        assert_eq!(
            verdicts(&s, claim_phi_min_rises)[1],
            NO,
            "a tiler below the trend"
        );
        assert_eq!(verdicts(&s[..1], claim_phi_min_rises), [NT]);
    }

    #[test]
    fn disks_narrower_than_every_polygon() {
        let mut s = vec![shape(Some(5)), shape(None)];
        s[1].phi_range = 0.05;
        assert_eq!(verdicts(&s, claim_disks_narrower), [OK]);
        s[1].phi_range = 0.09;
        assert_eq!(
            verdicts(&s, claim_disks_narrower),
            [NO],
            "equal is not narrower"
        );
        assert_eq!(verdicts(&s[..1], claim_disks_narrower), [NT]);
    }

    fn jump(z: f64, spans_gap: bool) -> Jump {
        Jump {
            branch: "down".into(),
            from_gamma: 3.4,
            to_gamma: 3.1,
            from_phi: 0.79,
            to_phi: 0.84,
            size: 0.05,
            z,
            spans_gap,
        }
    }

    #[test]
    fn discontinuity_for_n_at_least_13_and_none_for_disks() {
        let mut s = vec![shape(Some(14)), shape(None)];
        s[0].largest_jump = Some(jump(3.01, true));
        s[0].taps_in_gap = 0.02;
        s[1].largest_jump = Some(jump(3.01, false));
        assert_eq!(verdicts(&s, claim_discontinuity), [OK, OK, OK]);
        s[0].largest_jump = Some(jump(3.0, true));
        assert_eq!(
            verdicts(&s, claim_discontinuity)[0],
            NO,
            "3 SEM is not beyond 3"
        );
        s[0].taps_in_gap = 0.019;
        assert_eq!(verdicts(&s, claim_discontinuity)[1], NO);
        s[1].largest_jump = Some(jump(5.0, true));
        assert_eq!(
            verdicts(&s, claim_discontinuity)[2],
            NO,
            "disks with a jump"
        );
        assert_eq!(verdicts(&s[1..], claim_discontinuity)[0], NT, "no N ≥ 13");
    }

    #[test]
    fn dphi_trends_by_shape() {
        let mut s = vec![shape(Some(3)), shape(Some(5)), shape(Some(8))];
        assert_eq!(verdicts(&s, claim_dphi_trends), [NT, NT, NT]);
        s[0].dphi_high_minus_low = Some(0.001);
        s[0].dphi_error = Some(0.0005);
        s[1].dphi_high_minus_low = Some(0.0019);
        s[1].dphi_error = Some(0.001);
        s[2].dphi_high_minus_low = Some(-0.001);
        s[2].dphi_error = Some(0.0005);
        assert_eq!(verdicts(&s, claim_dphi_trends), [OK, OK, OK]);
        s[0].dphi_high_minus_low = Some(-0.001);
        s[1].dphi_high_minus_low = Some(0.0021);
        s[2].dphi_high_minus_low = Some(0.001);
        assert_eq!(verdicts(&s, claim_dphi_trends), [NO, NO, NO]);
    }
}
