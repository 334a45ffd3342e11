//! The summary: per shape, the numbers the paper's claims are about (Γ_min, φ_min, φ at the
//! ends of the Γ range, branch agreement, the largest jump in mean φ, the Δφ trend on each side
//! of φ_min), then each claim of the paper (`../shared/DESIGN.md` §1) checked against them,
//! with the verdict written as measured. Written as `summary.md` and `summary.json`.

use super::{LevelRow, Role, RunData, shape_label, sides_key};
use crate::protocol::schedule::Branch;
use crate::shape::ShapeKind;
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
    pub gamma_min: f64,
    pub phi_min: f64,
    /// The correlation-corrected standard error of φ_min (`sem_phi_corr`).
    pub phi_min_sem: f64,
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
}

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub shapes: Vec<ShapeSummary>,
    pub claims: Vec<Claim>,
}

fn z(a: &LevelRow, b: &LevelRow) -> f64 {
    let e = (a.sem_corr * a.sem_corr + b.sem_corr * b.sem_corr).sqrt();
    if e > 0.0 {
        (a.mean - b.mean).abs() / e
    } else {
        f64::INFINITY
    }
}

fn summarise(r: &RunData) -> Option<ShapeSummary> {
    let levels: Vec<&LevelRow> = r.levels.iter().filter(|l| l.n > 0).collect();
    let min = *levels.iter().min_by(|a, b| a.mean.total_cmp(&b.mean))?;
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
    for l in &levels {
        pmin = pmin.min(l.mean);
        pmax = pmax.max(l.mean);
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
    let mut largest: Option<Jump> = None;
    for (b, rows) in [(Branch::Down, &down), (Branch::Up, &up)] {
        let mut v: Vec<&&LevelRow> = rows.iter().collect();
        v.sort_by(|a, b| a.gamma.total_cmp(&b.gamma));
        for w in v.windows(2) {
            let (a, c) = (*w[0], *w[1]);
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
    }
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
        sides: match r.shape {
            ShapeKind::Polygon(n) => Some(n),
            ShapeKind::Disk => None,
        },
        levels: levels.len(),
        taps: r.taps.len(),
        unsettled_taps: r.taps.iter().filter(|t| !t.settled).count(),
        gamma_min: min.gamma,
        phi_min: min.mean,
        phi_min_sem: min.sem_corr,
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
    let claims = check_claims(&shapes, runs);
    Summary { shapes, claims }
}

fn claim(claims: &mut Vec<Claim>, c: &str, verdict: &str, evidence: String) {
    claims.push(Claim {
        claim: c.into(),
        verdict: verdict.into(),
        evidence,
    });
}

fn yes_no(ok: bool) -> &'static str {
    if ok { "consistent" } else { "not consistent" }
}

fn check_claims(shapes: &[ShapeSummary], runs: &[RunData]) -> Vec<Claim> {
    let mut out = Vec::new();
    let by = |n: Option<u8>| shapes.iter().find(|s| s.sides == n);
    let polys: Vec<&ShapeSummary> = shapes.iter().filter(|s| s.sides.is_some()).collect();
    let disk = by(None);

    // 1. A minimum for every shape.
    if shapes.is_empty() {
        claim(
            &mut out,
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
            &mut out,
            "φ(Γ) has a minimum φ_min at some Γ_min for every shape (both ends > 2 SEM above it)",
            yes_no(without.is_empty()),
            format!(
                "interior minimum: {}; none: {}",
                list(&with),
                list(&without)
            ),
        );
    }
    // 2. Γ_min independent of N.
    if shapes.len() >= 2 {
        let g: Vec<f64> = shapes.iter().map(|s| s.gamma_min).collect();
        let spread =
            g.iter().cloned().fold(f64::MIN, f64::max) - g.iter().cloned().fold(f64::MAX, f64::min);
        let step = level_step(runs);
        claim(
            &mut out,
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
    } else {
        claim(
            &mut out,
            "Γ_min is the same for every shape",
            "not tested",
            "needs at least two shapes".into(),
        );
    }
    // 3. Reversible branches for N ≤ 12.
    let both: Vec<&ShapeSummary> = shapes
        .iter()
        .filter(|s| s.branch_levels > 0 && s.sides.is_some_and(|n| n <= 12))
        .collect();
    if both.is_empty() {
        claim(
            &mut out,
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
            &mut out,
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
    }
    // 4. Tilers near 1.
    let tilers: Vec<&ShapeSummary> = polys
        .iter()
        .copied()
        .filter(|s| matches!(s.sides, Some(3 | 4 | 6)))
        .collect();
    let others: Vec<&ShapeSummary> = polys
        .iter()
        .copied()
        .filter(|s| !matches!(s.sides, Some(3 | 4 | 6)))
        .collect();
    if tilers.is_empty() {
        claim(
            &mut out,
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
            &mut out,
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
    }
    // 5. Non-tilers like disks at low Γ.
    match disk {
        Some(d) if !others.is_empty() => {
            let worst = others
                .iter()
                .map(|s| (s.phi_at_low_gamma - d.phi_at_low_gamma).abs())
                .fold(0.0, f64::max);
            claim(
                &mut out,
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
        }
        _ => claim(
            &mut out,
            "the other polygons reach packing fractions similar to disks at low Γ",
            "not tested",
            "needs disks and a non-tiling polygon".into(),
        ),
    }
    // 6. φ_min rises with N (non-tilers).
    if others.len() >= 2 {
        let mut ok = true;
        for w in others.windows(2) {
            let tol = 2.0 * w[0].phi_min_sem.hypot(w[1].phi_min_sem);
            if w[1].phi_min < w[0].phi_min - tol {
                ok = false;
            }
        }
        claim(
            &mut out,
            "φ_min rises with N for the non-tiling polygons (monotone within 2 SEM)",
            yes_no(ok),
            others
                .iter()
                .map(|s| format!("{} {:.3}±{:.3}", s.shape, s.phi_min, s.phi_min_sem))
                .collect::<Vec<_>>()
                .join(", "),
        );
        if !tilers.is_empty() {
            claim(
                &mut out,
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
        }
    } else {
        claim(
            &mut out,
            "φ_min rises with N for the non-tiling polygons",
            "not tested",
            "needs at least two non-tiling polygons".into(),
        );
    }
    // 7. Disks narrower.
    match disk {
        Some(d) if !polys.is_empty() => {
            let narrower = polys.iter().all(|s| d.phi_range < s.phi_range);
            claim(
                &mut out,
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
        }
        _ => claim(
            &mut out,
            "disks span a narrower range of φ than every polygon",
            "not tested",
            "needs disks and polygons".into(),
        ),
    }
    // 8. N ≥ 13 discontinuity with a gap 0.80–0.83; 9. none for N ≤ 12 and disks.
    let big: Vec<&ShapeSummary> = polys
        .iter()
        .copied()
        .filter(|s| s.sides.is_some_and(|n| n >= 13))
        .collect();
    if big.is_empty() {
        claim(
            &mut out,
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
            &mut out,
            "N ≥ 13: a discontinuity in mean φ, leaving a gap between ≈ 0.80 and 0.83 (the largest jump between neighbouring levels crosses the band, > 3 SEM)",
            yes_no(ok),
            big.iter()
                .map(|s| jump_text(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
        claim(
            &mut out,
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
    }
    if let Some(d) = disk {
        claim(
            &mut out,
            "disks show no such discontinuity",
            yes_no(
                !d.largest_jump
                    .as_ref()
                    .is_some_and(|j| j.spans_gap && j.z > 3.0),
            ),
            jump_text(d),
        );
    }
    // 10. Δφ trends.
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
        let ss: Vec<&ShapeSummary> = sides.iter().filter_map(|n| by(*n)).collect();
        let measured: Vec<(f64, f64)> = ss.iter().filter_map(|s| trend(s)).collect();
        if measured.is_empty() {
            claim(
                &mut out,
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
            &mut out,
            text,
            yes_no(ok),
            ss.iter()
                .map(|s| describe(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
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
            &mut out,
            "other shapes and disks: at equal φ, Δφ is smaller on the high-Γ side",
            "not tested",
            rest.iter()
                .map(|s| describe(s))
                .collect::<Vec<_>>()
                .join("; "),
        );
    } else {
        claim(
            &mut out,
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
    }
    out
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
    m.push_str("## Per shape\n\n| shape | levels | taps (unsettled) | Γ_min | φ_min ± SEM | φ at lowest Γ | φ at highest Γ | φ range | branches: within 2 SEM / max | largest jump | taps in 0.80–0.83 | Δφ high − low |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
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
            "| {} | {} | {} ({}) | {:.2} | {:.4} ± {:.4} | {:.4} (Γ {:.2}) | {:.4} (Γ {:.2}) | {:.4} | {} | {} | {:.1}% | {} |",
            x.shape,
            x.levels,
            x.taps,
            x.unsettled_taps,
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
    m.push_str(
        "\n## The paper's claims, checked\n\n| claim | verdict | evidence |\n|---|---|---|\n",
    );
    for c in &s.claims {
        let _ = writeln!(m, "| {} | **{}** | {} |", c.claim, c.verdict, c.evidence);
    }
    m
}
