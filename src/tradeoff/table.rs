//! The trade-off's outputs, all from one [`Tradeoff`]: tradeoff.json (the owner of the
//! format: everything, re-read by `--replot`), tradeoff.csv (one row per cell × Γ),
//! tradeoff.md (the tables and the conclusions, stated by rule) and the Pareto plot.
#![allow(clippy::float_arithmetic)]

use super::{CellResult, Tradeoff, stats::Interval, write_atomic};
use crate::rundir::RunError;
use crate::scene::SOLVER_KINDS;
use std::fmt::Write as _;
use std::path::Path;

/// Write every output into `dir`.
pub fn write_all(t: &Tradeoff, dir: &Path) -> Result<(), RunError> {
    let w = |name: &str, text: String| write_atomic(&dir.join(name), &text);
    w(
        "tradeoff.json",
        serde_json::to_string_pretty(t).expect("serialises") + "\n",
    )?;
    w("tradeoff.csv", csv(t))?;
    w("tradeoff.md", markdown(t))?;
    plot(t, &dir.join("pareto")).map_err(RunError::Failed)
}

fn pm(i: &Interval, scale: f64, digits: usize) -> String {
    if i.mean.is_nan() {
        return "—".into();
    }
    if i.half.is_nan() {
        return format!("{:.*}", digits, i.mean * scale);
    }
    format!(
        "{:.*} ± {:.*}",
        digits,
        i.mean * scale,
        digits,
        i.half * scale
    )
}

fn signed(i: &Interval, scale: f64, digits: usize) -> String {
    if i.mean.is_nan() {
        return "—".into();
    }
    format!(
        "{:+.*} ± {:.*}",
        digits,
        i.mean * scale,
        digits,
        i.half * scale
    )
}

/// One row per cell × Γ, the first-tap part's rows (`protocol` first_taps) then the
/// steady-state part's (steady_state).
pub fn csv(t: &Tradeoff) -> String {
    let mut s = String::from(
        "solver,scalar,dt_factor,velocity_iterations,position_iterations,substeps,gamma,phi,phi_ci95,phi_area,phi_area_ci95,error,error_ci95,error_area,error_area_ci95,delta_phi,delta_phi_ci95,ms_per_tap,ms_per_tap_ci95,ms_per_step,steps_per_tap,taps,capped,piles,overlap_mean,overlap_max,energy_drift,within_paper,reference,paper,protocol,drift,drift_ci95,tau\n",
    );
    let parts = std::iter::once((t, "first_taps"))
        .chain(t.steady.as_deref().map(|st| (st, "steady_state")));
    for (part, protocol) in parts {
        csv_rows(&mut s, part, protocol);
    }
    s
}

fn csv_rows(s: &mut String, t: &Tradeoff, protocol: &str) {
    for c in &t.cells {
        for g in &c.gammas {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.2},{:.2},{:.4},{:.1},{},{},{},{:.6},{:.6},{},{},{},{},{protocol},{:.6},{:.6},{:.2}",
                c.cell.solver,
                c.cell.scalar,
                c.cell.dt_factor,
                c.cell.velocity_iterations,
                c.cell.position_iterations,
                c.cell.substeps,
                g.gamma,
                g.phi.mean,
                g.phi.half,
                g.phi_area.mean,
                g.phi_area.half,
                g.error.mean,
                g.error.half,
                g.error_area.mean,
                g.error_area.half,
                g.delta_phi.mean,
                g.delta_phi.half,
                c.ms_per_tap.mean,
                c.ms_per_tap.half,
                c.ms_per_step,
                c.steps_per_tap,
                c.taps,
                c.capped,
                c.piles,
                c.overlap_mean,
                c.overlap_max,
                c.energy_drift.map_or(String::new(), |e| format!("{e:.3e}")),
                c.within_paper.map_or(String::new(), |b| b.to_string()),
                c.is_reference,
                c.is_paper,
                g.drift.mean,
                g.drift.half,
                g.tau,
            );
        }
    }
}

/// "yes" with the bound the data put on the excess (the largest upper end of its 95 %
/// interval over Γ, × 10⁻³: "yes" says only that the cell is not resolved as worse, the bound
/// says by how much it may still be), or "no" with the reason: the Γ values where the cell is
/// significantly further from the reference than the paper setting (excess × 10⁻³), capped
/// taps, failed piles.
fn verdict(c: &CellResult) -> String {
    match c.within_paper {
        None => "—".into(),
        Some(true) if c.is_paper || c.is_reference => "yes".into(),
        Some(true) => {
            let bound = c
                .gammas
                .iter()
                .map(|g| g.excess_over_paper.hi())
                .fold(f64::NEG_INFINITY, f64::max);
            format!("yes (excess ≤ {:+.1})", bound * 1e3)
        }
        Some(false) => {
            let mut why: Vec<String> = c
                .gammas
                .iter()
                .filter(|g| g.excess_over_paper.lo() > 0.0)
                .map(|g| format!("Γ = {}: {}", g.gamma, signed(&g.excess_over_paper, 1e3, 1)))
                .collect();
            if c.gammas.iter().any(|g| !g.error.is_determined()) {
                why.push("undetermined".into());
            }
            if c.capped > 0 {
                why.push(format!("{} capped", c.capped));
            }
            if c.failed.is_some() {
                why.push("failed pile".into());
            }
            format!("no ({})", why.join("; "))
        }
    }
}

fn mark(c: &CellResult) -> &'static str {
    if c.is_reference {
        " (reference)"
    } else if c.is_paper {
        " (paper)"
    } else {
        ""
    }
}

/// The tables and the conclusions.
///
/// Long: it writes tradeoff.md top to bottom, one table after another; each block is one
/// table's columns, so splitting would only move the column lists apart from their headers.
#[allow(clippy::too_many_lines)]
pub fn markdown(t: &Tradeoff) -> String {
    let d = &t.design;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Design: shape {}, {} particles; K = {} piles per cell (placement seeds {}–{}), each \
         settled and tapped {} times at each Γ in {:?} in that order, the first {} at each Γ \
         discarded: {} measured taps per Γ per cell. Reference: {}. Every ± is a 95 % \
         confidence interval over the K independent piles (Student t, K − 1 degrees of freedom; \
         a pile's taps are correlated, piles are not); errors φ − φ_ref are paired by pile.\n",
        d.shape.label(),
        d.particles,
        d.piles,
        d.seed,
        d.seed + d.piles as u64 - 1,
        d.taps,
        d.gammas,
        d.discard,
        d.piles * (d.taps - d.discard),
        t.reference().map_or("—".into(), |c| c.label.clone()),
    );
    let gh: Vec<String> = d.gammas.iter().map(|g| format!("Γ = {g}")).collect();
    // Cost and error.
    let _ = writeln!(
        s,
        "### Cost and error in φ (× 10⁻³)\n\n| solver | scalar | δt × | iterations / sub-steps | ms/tap | steps/tap | ms/step | {} | within the paper's error (excess × 10⁻³) | in steady state (excess × 10⁻³) | capped taps |\n|---|---|---|---|---|---|---|{}---|---|---|",
        gh.iter()
            .map(|g| format!("φ − φ_ref, {g}"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(d.gammas.len())
    );
    for c in &t.cells {
        let errs: Vec<String> = c
            .gammas
            .iter()
            .map(|g| {
                if c.is_reference {
                    "0".into()
                } else {
                    signed(&g.error, 1e3, 1)
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {} | {} | {} | {:.3} | {} | {} | {} | {}/{}{} |",
            c.cell.solver_label(),
            mark(c),
            c.cell.scalar_label(),
            c.cell.dt_factor,
            c.cell.knob(),
            pm(&c.ms_per_tap, 1.0, 0),
            pm(&c.steps_per_tap_ci, 1.0, 0),
            c.ms_per_step,
            errs.join(" | "),
            verdict(c),
            steady_cell(t, &c.cell).map_or("not measured".into(), verdict),
            c.capped,
            c.taps,
            c.failed
                .as_ref()
                .map(|f| format!(" (failed: {f})"))
                .unwrap_or_default(),
        );
    }
    // φ and Δφ.
    let _ = writeln!(
        s,
        "\n### φ and its fluctuation Δφ\n\n| setting | {} | {} |\n|---|{}{}",
        gh.iter()
            .map(|g| format!("φ, {g}"))
            .collect::<Vec<_>>()
            .join(" | "),
        gh.iter()
            .map(|g| format!("Δφ × 10³, {g}"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(d.gammas.len()),
        "---|".repeat(d.gammas.len())
    );
    for c in &t.cells {
        let phis: Vec<String> = c.gammas.iter().map(|g| pm(&g.phi, 1.0, 4)).collect();
        let dphis: Vec<String> = c.gammas.iter().map(|g| pm(&g.delta_phi, 1e3, 1)).collect();
        let _ = writeln!(
            s,
            "| {}{} | {} | {} |",
            c.label,
            mark(c),
            phis.join(" | "),
            dphis.join(" | ")
        );
    }
    // Contrasts.
    if !t.contrasts.is_empty() {
        let _ = writeln!(
            s,
            "\n### One change at a time (× 10⁻³, paired by pile)\n\nIn brackets, the half-width of the unpaired (Welch) interval of the same difference: where it is not wider than the paired one, pairing by pile buys nothing.\n\n| change | {} |\n|---|{}",
            gh.join(" | "),
            "---|".repeat(d.gammas.len())
        );
        for c in &t.contrasts {
            let _ = writeln!(s, "| {} | {} |", c.what, paired_and_unpaired(c));
        }
    }
    // Overlap, energy, closed forms.
    let _ = writeln!(
        s,
        "\n### Overlap, energy and closed forms\n\nOverlaps in r after each tap: the mean over the piles' mean overlaps, and the mean of the piles' largest overlaps, with their intervals, and in brackets the largest of all. Energy drift: ΔE/(M g r) of pile 0, settled, held awake 10 time units. Closed forms (`closed_form.rs`, sleeping off): rebound ÷ approach speed of a square dropped from 12.5, relative to ε; sliding acceleration on an incline (tan θ = 0.7, μ = 0.5) relative to g(sin θ − μ cos θ); a column of ten squares over 20 time units: mean and largest overlap, creep (sinking speed of the top square, r per time unit).\n\n| setting | overlap mean | overlap max | energy drift | bounce error | incline error | column overlap mean | column overlap max | column creep |\n|---|---|---|---|---|---|---|---|---|"
    );
    for c in &t.cells {
        let p = c.probes;
        let f = |x: Option<f64>, w: &dyn Fn(f64) -> String| {
            x.filter(|v| v.is_finite()).map_or("—".into(), w)
        };
        let _ = writeln!(
            s,
            "| {}{} | {} | {} ({:.4}) | {} | {} | {} | {} | {} | {} |",
            c.label,
            mark(c),
            pm(&c.overlap_mean_ci, 1.0, 5),
            pm(&c.overlap_max_ci, 1.0, 4),
            c.overlap_max,
            f(c.energy_drift, &|e| format!("{e:+.2e}")),
            f(p.map(|p| p.bounce_error), &|e| format!(
                "{:+.1} %",
                100.0 * e
            )),
            f(p.map(|p| p.incline_error), &|e| format!(
                "{:+.2} %",
                100.0 * e
            )),
            f(p.map(|p| p.column_overlap_mean), &|e| format!("{e:.4}")),
            f(p.map(|p| p.column_overlap_max), &|e| format!("{e:.4}")),
            f(p.map(|p| p.column_creep), &|e| format!("{e:+.1e}")),
        );
    }
    for c in t.cells.iter().filter(|c| c.probes_failed.is_some()) {
        let _ = writeln!(
            s,
            "\n{}: the closed-form probes failed: {}.",
            c.label,
            c.probes_failed.as_deref().unwrap_or_default()
        );
    }
    s.push_str(&conclusions(t));
    if let Some(st) = &t.steady {
        s.push_str(&steady_tables(t, st));
        s.push_str(&steady_conclusions(t, st));
    }
    s
}

/// The steady-state column as `polytap tradeoff` prints it: per cell of the steady-state
/// part, φ − φ_ref at each of its Γ and the verdicts of both rulers.
pub fn steady_column(t: &Tradeoff) -> String {
    let Some(st) = &t.steady else {
        return "no steady-state part (--no-steady)".into();
    };
    let mut s = format!(
        "steady state ({} piles × {} taps at Γ = {:?}, the first {} discarded), φ − φ_ref × 10⁻³:",
        st.design.piles, st.design.taps, st.design.gammas, st.design.discard
    );
    for c in &st.cells {
        let errs: Vec<String> = c
            .gammas
            .iter()
            .map(|g| {
                let e = if c.is_reference {
                    "0".into()
                } else {
                    signed(&g.error, 1e3, 1)
                };
                format!("Γ {}: {e}", g.gamma)
            })
            .collect();
        let first = t
            .cells
            .iter()
            .find(|x| x.cell == c.cell)
            .map_or("—".into(), verdict);
        let _ = write!(
            s,
            "\n  {}{}: {}; within the paper's error: first taps {}, steady state {}",
            c.label,
            mark(c),
            errs.join(", "),
            first,
            verdict(c)
        );
    }
    s
}

/// Between these lines of a doc page, `--doc` writes the generated tables.
pub const DOC_BEGIN: &str = "<!-- generated tables begin -->";
pub const DOC_END: &str = "<!-- generated tables end -->";

/// `doc` with the text between its `DOC_BEGIN` and `DOC_END` lines replaced by `tables`.
pub fn splice(doc: &str, tables: &str) -> Result<String, String> {
    splice_between(doc, DOC_BEGIN, DOC_END, tables)
}

/// `doc` with the text between the marker lines `begin` and `end` replaced by `text` (a
/// blank line after `begin`; the rest of the page as it was).
pub fn splice_between(doc: &str, begin: &str, end: &str, text: &str) -> Result<String, String> {
    let (Some(b), Some(e)) = (doc.find(begin), doc.find(end)) else {
        return Err(format!("no lines {begin} and {end} to write between"));
    };
    if e < b {
        return Err(format!("{end} comes before {begin}"));
    }
    let head = &doc[..b + begin.len()];
    Ok(format!("{head}\n\n{}\n{}", text.trim_end(), &doc[e..]))
}

/// The generated part of a doc page (between the markers), if it has one.
pub fn generated_part(doc: &str) -> Option<&str> {
    between(doc, DOC_BEGIN, DOC_END)
}

/// The text between the marker lines `begin` and `end`, trimmed, if both are there.
pub fn between<'a>(doc: &'a str, begin: &str, end: &str) -> Option<&'a str> {
    let b = doc.find(begin)? + begin.len();
    let e = doc.find(end)?;
    (e >= b).then(|| doc[b..e].trim())
}

/// A cell's result in the steady-state part, if it was measured there.
fn steady_cell<'a>(t: &'a Tradeoff, cell: &super::Cell) -> Option<&'a CellResult> {
    t.steady.as_ref()?.cells.iter().find(|c| c.cell == *cell)
}

/// "+12.2 ± 4.6 [± 5.0]" per Γ, joined as table cells: the paired interval and, in brackets,
/// the unpaired one's half-width.
fn paired_and_unpaired(c: &super::Contrast) -> String {
    c.gammas
        .iter()
        .enumerate()
        .map(|(i, (_, d))| match c.unpaired.get(i) {
            Some((_, u)) if u.half.is_finite() => {
                format!("{} [± {:.1}]", signed(d, 1e3, 1), u.half * 1e3)
            }
            _ => signed(d, 1e3, 1),
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The steady-state part's tables: φ and its error against the reference, the drift and τ
/// of the measured window, steady state minus first taps, and the one-change contrasts.
fn steady_tables(t: &Tradeoff, st: &Tradeoff) -> String {
    let d = &st.design;
    let mut s = String::new();
    let gh: Vec<String> = d.gammas.iter().map(|g| format!("Γ = {g}")).collect();
    let cols = |f: &dyn Fn(&str) -> String| gh.iter().map(|g| f(g)).collect::<Vec<_>>().join(" | ");
    let _ = writeln!(
        s,
        "\n## Steady state\n\nDesign: the same piles (shape {}, {} particles, placement seeds {}–{}), K = {} per cell, each settled and tapped {} times at each Γ in {:?} in that order, the first {} at each Γ discarded (the transient from the previous Γ): {} measured taps per Γ per cell, each pile's mean over them one sample. Reference: {}. Every ± is a 95 % interval over the K piles (Student t), errors paired by pile; \"within the paper's error\" is the rule of the first-tap table applied to these means.\n",
        d.shape.label(),
        d.particles,
        d.seed,
        d.seed + d.piles as u64 - 1,
        d.piles,
        d.taps,
        d.gammas,
        d.discard,
        d.piles * (d.taps - d.discard),
        st.reference().map_or("—".into(), |c| c.label.clone()),
    );
    let _ = writeln!(
        s,
        "### Steady-state φ and its error (× 10⁻³)\n\n| setting | {} | {} | within the paper's error (excess × 10⁻³) | capped taps |\n|---|{}{}---|---|",
        cols(&|g| format!("φ, {g}")),
        cols(&|g| format!("φ − φ_ref, {g}")),
        "---|".repeat(d.gammas.len()),
        "---|".repeat(d.gammas.len()),
    );
    for c in &st.cells {
        let phis: Vec<String> = c.gammas.iter().map(|g| pm(&g.phi, 1.0, 4)).collect();
        let errs: Vec<String> = c
            .gammas
            .iter()
            .map(|g| {
                if c.is_reference {
                    "0".into()
                } else {
                    signed(&g.error, 1e3, 1)
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {} | {}/{}{} |",
            c.label,
            mark(c),
            phis.join(" | "),
            errs.join(" | "),
            verdict(c),
            c.capped,
            c.taps,
            c.failed
                .as_ref()
                .map(|f| format!(" (failed: {f})"))
                .unwrap_or_default(),
        );
    }
    s.push_str(&power_table(st));
    let _ = writeln!(
        s,
        "\n### Is the measured window steady? (× 10⁻³)\n\nDrift: per pile, the mean φ of the second half of the measured taps at a Γ minus that of the first half, interval over piles (0 inside: no drift resolved). τ: the integrated autocorrelation time of the measured taps, in taps, averaged over piles (`measure::autocorrelation_time`).\n\n| setting | {} | {} |\n|---|{}{}",
        cols(&|g| format!("drift, {g}")),
        cols(&|g| format!("τ, {g}")),
        "---|".repeat(d.gammas.len()),
        "---|".repeat(d.gammas.len()),
    );
    for c in &st.cells {
        let drift: Vec<String> = c.gammas.iter().map(|g| signed(&g.drift, 1e3, 1)).collect();
        let tau: Vec<String> = c.gammas.iter().map(|g| format!("{:.1}", g.tau)).collect();
        let _ = writeln!(
            s,
            "| {}{} | {} | {} |",
            c.label,
            mark(c),
            drift.join(" | "),
            tau.join(" | ")
        );
    }
    if let Some(first) = t.steady_minus_first.first() {
        let common: Vec<String> = first
            .gammas
            .iter()
            .map(|(g, _)| format!("Γ = {g}"))
            .collect();
        let _ = writeln!(
            s,
            "\n### Steady state − first taps (× 10⁻³, paired by pile)\n\nThe same cell's steady-state φ minus its φ over the first-tap protocol (taps {}–{} after each change of Γ, the table above), pile k of both from the same seed; in brackets the unpaired half-width.\n\n| setting | {} |\n|---|{}",
            t.design.discard + 1,
            t.design.taps,
            common.join(" | "),
            "---|".repeat(common.len())
        );
        for c in &t.steady_minus_first {
            let _ = writeln!(s, "| {} | {} |", c.a, paired_and_unpaired(c));
        }
    }
    if !st.contrasts.is_empty() {
        let _ = writeln!(
            s,
            "\n### Steady state: one change at a time (× 10⁻³, paired by pile; in brackets the unpaired half-width)\n\n| change | {} |\n|---|{}",
            gh.join(" | "),
            "---|".repeat(d.gammas.len())
        );
        for c in &st.contrasts {
            let _ = writeln!(s, "| {} | {} |", c.what, paired_and_unpaired(c));
        }
    }
    s
}

/// A power cell: the smallest difference this design resolves with 80 % power (× 10⁻³), and
/// "resolved" when the interval already excludes 0, else the piles (at the same taps per pile)
/// whose interval would resolve a true difference of the observed size.
fn power_cell(i: &Interval, taps: usize) -> String {
    use super::{MAX_PILES, stats};
    let sd = stats::pile_sd(i);
    if !sd.is_finite() {
        return "—".into();
    }
    let det = stats::detectable_difference(sd, i.n) * 1e3;
    if i.excludes_zero() {
        return format!("{det:.1}; resolved");
    }
    match stats::piles_to_resolve(sd, i.mean, MAX_PILES) {
        Some(k) => format!("{det:.1}; {k} × {taps}"),
        None => format!("{det:.1}; > {MAX_PILES} × {taps}"),
    }
}

/// The steady-state part's power: per cell against the reference and per one-change contrast,
/// at each Γ, what the design can resolve and the piles × taps that would resolve the observed
/// difference.
fn power_table(st: &Tradeoff) -> String {
    let d = &st.design;
    let gh: Vec<String> = d.gammas.iter().map(|g| format!("Γ = {g}")).collect();
    let mut s = format!(
        "\n### Power (× 10⁻³)\n\nPer Γ: the smallest difference the paired interval over these K = {} piles resolves with 80 % power ((t₀.₉₇₅(K − 1) + z₀.₈) s/√K, s the per-pile differences' standard deviation), then \"resolved\" if the interval excludes 0, or the piles × taps per Γ (the same {} taps, {} measured) whose interval would resolve a true difference of the observed size with 80 % power (the per-pile spread taken as measured; more taps per pile shrink only its within-pile part).\n\n| difference | {} |\n|---|{}\n",
        d.piles,
        d.taps,
        d.taps - d.discard,
        gh.join(" | "),
        "---|".repeat(d.gammas.len())
    );
    for c in st.cells.iter().filter(|c| !c.is_reference) {
        let v: Vec<String> = c
            .gammas
            .iter()
            .map(|g| power_cell(&g.error, d.taps))
            .collect();
        let _ = writeln!(s, "| {} − reference | {} |", c.label, v.join(" | "));
    }
    for c in &st.contrasts {
        let v: Vec<String> = c
            .gammas
            .iter()
            .map(|(_, i)| power_cell(i, d.taps))
            .collect();
        let _ = writeln!(s, "| {} | {} |", c.what, v.join(" | "));
    }
    s
}

/// The steady-state conclusions, each decided by a stated rule.
fn steady_conclusions(t: &Tradeoff, st: &Tradeoff) -> String {
    let mut s = String::from("\n### What the steady state decides (by rule)\n\n");
    let mut halves: Vec<f64> = st
        .cells
        .iter()
        .filter(|c| !c.is_reference)
        .flat_map(|c| c.gammas.iter().map(|g| g.error.half))
        .filter(|h| h.is_finite())
        .collect();
    halves.sort_by(f64::total_cmp);
    if !halves.is_empty() {
        let _ = writeln!(
            s,
            "- **Resolution**: the half-width of the 95 % interval of the steady-state φ − φ_ref is {:.4}–{:.4} (median {:.4}).",
            halves[0],
            halves[halves.len() - 1],
            halves[halves.len() / 2]
        );
    }
    // Stationarity of the measured window.
    let drifting: Vec<String> = st
        .cells
        .iter()
        .flat_map(|c| {
            c.gammas
                .iter()
                .filter(|g| g.drift.is_determined() && g.drift.excludes_zero())
                .map(move |g| {
                    format!(
                        "{} at Γ = {} ({})",
                        c.label,
                        g.gamma,
                        signed(&g.drift, 1.0, 4)
                    )
                })
        })
        .collect();
    let _ = writeln!(
        s,
        "- **Stationarity** (rule: the drift interval of every cell and Γ contains 0): {}.",
        if drifting.is_empty() {
            "no drift resolved in the measured window".to_string()
        } else {
            format!(
                "drift resolved in {} of {} cell × Γ: {}",
                drifting.len(),
                st.cells.len() * st.design.gammas.len(),
                drifting.join("; ")
            )
        }
    );
    // Does the first-tap ruler measure the steady state?
    let moved: Vec<String> = t
        .steady_minus_first
        .iter()
        .flat_map(|c| {
            c.gammas
                .iter()
                .filter(|(_, i)| i.is_determined() && i.excludes_zero())
                .map(move |(g, i)| format!("{} at Γ = {g} ({})", c.a, signed(i, 1.0, 4)))
        })
        .collect();
    let _ = writeln!(
        s,
        "- **First taps against steady state** (rule: the paired interval of steady − first excludes 0): {}.",
        if moved.is_empty() {
            "the first taps are not distinguishable from the steady state in any cell".to_string()
        } else {
            format!("they differ in {}", moved.join("; "))
        }
    );
    if let Some(paper) = st.paper() {
        let all: Vec<String> = paper
            .gammas
            .iter()
            .map(|g| format!("Γ = {}: {}", g.gamma, signed(&g.error, 1.0, 4)))
            .collect();
        let _ = writeln!(
            s,
            "- **The paper's setting in steady state**, φ − φ_ref: {}.",
            all.join("; ")
        );
    }
    // Against the reference: what is resolved, and what would decide the rest.
    let (mut resolved, mut open) = (Vec::new(), Vec::new());
    for c in st.cells.iter().filter(|c| !c.is_reference) {
        for g in c.gammas.iter().filter(|g| g.error.is_determined()) {
            let at = format!("{} at Γ = {}", c.label, g.gamma);
            if g.error.excludes_zero() {
                resolved.push(format!("{at} ({})", signed(&g.error, 1.0, 4)));
            } else {
                open.push(format!("{at} ({})", power_cell(&g.error, st.design.taps)));
            }
        }
    }
    let _ = writeln!(
        s,
        "- **Steady-state φ − φ_ref** (rule: resolved when its paired interval excludes 0): resolved in {} of {} cell × Γ{}{}.",
        resolved.len(),
        resolved.len() + open.len(),
        if resolved.is_empty() {
            String::new()
        } else {
            format!(": {}", resolved.join("; "))
        },
        if open.is_empty() {
            String::new()
        } else {
            format!(
                "; not resolved, with the smallest difference resolved at 80 % power × 10⁻³ and the piles × taps that would resolve the observed one (the power table), in {}: {}",
                open.len(),
                open.join("; ")
            )
        }
    );
    for c in &st.contrasts {
        let v: Vec<String> = c
            .gammas
            .iter()
            .map(|(g, i)| format!("Γ = {g}: {}", signed(i, 1.0, 4)))
            .collect();
        let resolved: Vec<String> = c
            .gammas
            .iter()
            .filter(|(_, i)| i.is_determined() && i.excludes_zero())
            .map(|(g, _)| format!("{g}"))
            .collect();
        let _ = writeln!(
            s,
            "- {}: {} ({}).",
            c.what,
            if resolved.is_empty() {
                "no difference resolved at any Γ".to_string()
            } else {
                format!("resolved at Γ = {}", resolved.join(", "))
            },
            v.join("; ")
        );
    }
    let others: Vec<&CellResult> = st
        .cells
        .iter()
        .filter(|c| !c.is_paper && !c.is_reference)
        .collect();
    let pass: Vec<&str> = others
        .iter()
        .filter(|c| c.within_paper == Some(true))
        .map(|c| c.label.as_str())
        .collect();
    let _ = writeln!(
        s,
        "- **Rule for \"equal accuracy\" in steady state** (the first-tap rule on the steady-state means): {} of the {} other cells pass{}.",
        pass.len(),
        others.len(),
        if pass.is_empty() {
            String::new()
        } else {
            format!(": {}", pass.join(", "))
        }
    );
    // Both rulers: within the paper's error on the first taps and in steady state.
    let both: Vec<&CellResult> = t
        .cells
        .iter()
        .filter(|c| !c.is_paper && !c.is_reference && c.within_paper == Some(true))
        .filter(|c| steady_cell(t, &c.cell).is_some_and(|x| x.within_paper == Some(true)))
        .collect();
    let paper_ms = t.paper().map_or(f64::NAN, |p| p.ms_per_tap.mean);
    match both
        .iter()
        .min_by(|a, b| a.ms_per_tap.mean.total_cmp(&b.ms_per_tap.mean))
    {
        Some(c) => {
            let _ = writeln!(
                s,
                "- **Within the paper's error under both rulers** (first taps and steady state): {}; the cheapest, {}, at {:.2}× the paper setting's cost per tap (first-tap run).",
                both.iter().map(|c| c.label.as_str()).collect::<Vec<_>>().join(", "),
                c.label,
                c.ms_per_tap.mean / paper_ms
            );
        }
        None => s.push_str(
            "- **No cell measured in steady state is within the paper's error under both rulers** (first taps and steady state).\n",
        ),
    }
    s
}

/// The conclusions, each decided by a stated rule.
///
/// Long: one paragraph per conclusion, each with its rule beside the numbers it reads.
pub fn conclusions(t: &Tradeoff) -> String {
    let mut s = String::from("\n### What the run decides (by rule)\n\n");
    // The ruler's resolution: how large a difference in φ the design can tell from noise.
    let mut halves: Vec<f64> = t
        .cells
        .iter()
        .filter(|c| !c.is_reference)
        .flat_map(|c| c.gammas.iter().map(|g| g.error.half))
        .filter(|h| h.is_finite())
        .collect();
    halves.sort_by(f64::total_cmp);
    if !halves.is_empty() {
        let _ = writeln!(
            s,
            "- **Resolution**: the half-width of the 95 % interval of φ − φ_ref is {:.4}–{:.4} (median {:.4}) over the cells and Γ values: differences smaller than that are not resolved by this design (the half-width shrinks as 1/√K).",
            halves[0],
            halves[halves.len() - 1],
            halves[halves.len() / 2]
        );
    }
    let Some(paper) = t.paper() else {
        s.push_str("- No paper cell (Box2D 2.x, Fx, δt × 1, 20/20) in this design: nothing to compare with.\n");
        return s;
    };
    // How far is the paper's setting from the reference, and what does δt alone do?
    let all: Vec<String> = paper
        .gammas
        .iter()
        .map(|g| format!("Γ = {}: {}", g.gamma, signed(&g.error, 1.0, 4)))
        .collect();
    let verdict = if paper.gammas.iter().any(|g| !g.error.is_determined()) {
        "cannot be compared with the reference at every Γ (too few piles finished)"
    } else if paper.gammas.iter().any(|g| g.error.excludes_zero()) {
        "differs from the reference (an interval of φ − φ_ref excludes 0)"
    } else {
        "is not distinguishable from the reference at any Γ (every interval of φ − φ_ref contains 0)"
    };
    let _ = writeln!(
        s,
        "- **The paper's setting** (Box2D 2.x, Fx, δt × 1, 20/20) {verdict}: {}.",
        all.join("; ")
    );
    for c in t
        .contrasts
        .iter()
        .filter(|c| c.what.starts_with("δt × 1 − δt × 0.5"))
    {
        let v: Vec<String> = c
            .gammas
            .iter()
            .map(|(g, i)| format!("Γ = {g}: {}", signed(i, 1.0, 4)))
            .collect();
        let verdict = if c.gammas.iter().any(|(_, i)| !i.is_determined()) {
            "undetermined"
        } else if c.gammas.iter().any(|(_, i)| i.excludes_zero()) {
            "**biases φ**"
        } else {
            "does not bias φ detectably"
        };
        let _ = writeln!(
            s,
            "- **δt × 1 against δt × 0.5**, {}: the paper's time step {verdict} ({}).",
            c.what.trim_start_matches("δt × 1 − δt × 0.5 "),
            v.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "- **Rule for \"equal accuracy\"**: a cell is within the paper setting's error when at no Γ it is significantly further from the reference than the paper setting — the 95 % interval of |φ − φ_ref| − |φ_paper − φ_ref|, paired by pile, does not lie wholly above 0 — with every pile finished and no capped tap. {} of the {} other cells (neither the paper's nor the reference) pass.",
        t.cells
            .iter()
            .filter(|c| !c.is_paper && !c.is_reference && c.within_paper == Some(true))
            .count(),
        t.cells
            .iter()
            .filter(|c| !c.is_paper && !c.is_reference)
            .count()
    );
    let paper_ms = paper.ms_per_tap.mean;
    match t.cheapest_within_paper(None) {
        Some(c) => {
            // Others whose cost interval overlaps the cheapest's: a tie within timing noise.
            let ties: Vec<String> = t
                .cells
                .iter()
                .filter(|o| o.within_paper == Some(true) && o.label != c.label)
                .filter(|o| o.ms_per_tap.lo() <= c.ms_per_tap.hi())
                .map(|o| format!("{} ({})", o.label, pm(&o.ms_per_tap, 1.0, 0)))
                .collect();
            let _ = writeln!(
                s,
                "- **The cheapest setting within the paper's error**: {} at {} ms/tap, {:.2}× the paper setting's {:.0} ms/tap{}.",
                c.label,
                pm(&c.ms_per_tap, 1.0, 0),
                c.ms_per_tap.mean / paper_ms,
                paper_ms,
                if ties.is_empty() {
                    String::new()
                } else {
                    format!("; within its timing interval also: {}", ties.join(", "))
                }
            );
        }
        None => s.push_str("- No cell is within the paper's error.\n"),
    }
    for solver in SOLVER_KINDS {
        if let Some(c) = t.cheapest_within_paper(Some(solver)) {
            let _ = writeln!(
                s,
                "- Cheapest {} setting within the paper's error: {} ({} ms/tap, {:.2}× the paper's).",
                c.cell.solver_label(),
                c.label,
                pm(&c.ms_per_tap, 1.0, 0),
                c.ms_per_tap.mean / paper_ms
            );
        } else if t.cells.iter().any(|c| c.cell.solver == solver) {
            let label = if solver == SOLVER_KINDS[1] {
                "soft step"
            } else {
                "2.x"
            };
            let _ = writeln!(s, "- No {label} setting is within the paper's error.");
        }
    }
    s
}

/// The Pareto plot: cost (ms per tap, log) against the largest |φ − φ_ref| over Γ, with the
/// 95 % interval of that error as a bar; one colour per solver, one marker per scalar.
///
/// Long: one chart's drawing, step by step (axes, series per solver, bars, legend).
pub fn plot(t: &Tradeoff, stem: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    crate::report::register_font();
    // (x, y, lo, hi) per cell, y = the |error| at the Γ where it reaches highest.
    let pts: Vec<(f64, f64, f64, f64)> = t
        .cells
        .iter()
        .map(|c| {
            let g = c
                .gammas
                .iter()
                .filter(|g| g.error.is_determined())
                .max_by(|a, b| a.error.abs_upper().total_cmp(&b.error.abs_upper()));
            let (y, h) = g.map_or((0.0, 0.0), |g| (g.error.mean.abs(), g.error.half));
            (c.ms_per_tap.mean.max(1e-3), y, (y - h).max(0.0), y + h)
        })
        .collect();
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, plotters::coord::Shift>,
        t: &Tradeoff,
        pts: &[(f64, f64, f64, f64)],
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max) * 1.4;
        let xmin = pts.iter().map(|p| p.0).fold(f64::MAX, f64::min) * 0.7;
        let ymax = pts.iter().map(|p| p.3).fold(1e-3, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Speed/accuracy trade: cost per tap vs error in mean φ (95 % intervals)",
                ("sans-serif", 26),
            )
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d((xmin..xmax).log_scale(), 0.0..ymax)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("cost: ms of CPU per tap (log scale)")
            .y_desc("largest |φ − φ_ref| over Γ")
            .label_style(("sans-serif", 18))
            .draw()
            .map_err(e)?;
        let colour = |solver: &str| {
            if solver == SOLVER_KINDS[1] {
                RGBColor(0, 130, 60)
            } else {
                RGBColor(190, 0, 0)
            }
        };
        for (c, &(x, y, lo, hi)) in t.cells.iter().zip(pts) {
            let col = colour(&c.cell.solver);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    col.stroke_width(2),
                )))
                .map_err(e)?;
            if c.cell.scalar == "f64" {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        (x, y),
                        8,
                        col.filled(),
                    )))
                    .map_err(e)?;
            } else {
                chart
                    .draw_series(std::iter::once(Circle::new((x, y), 6, col.filled())))
                    .map_err(e)?;
            }
            let label = format!("δt×{} {}{}", c.cell.dt_factor, c.cell.knob(), mark(c));
            let at = EmptyElement::at((x, y))
                + Text::new(label, (9, -6), ("sans-serif", 14).into_font().color(&col));
            chart.draw_series(std::iter::once(at)).map_err(e)?;
        }
        // Legend entries.
        for (name, solver, f64_marker) in [
            ("2.x, Fx", SOLVER_KINDS[0], false),
            ("2.x, f64", SOLVER_KINDS[0], true),
            ("soft step, Fx", SOLVER_KINDS[1], false),
            ("soft step, f64", SOLVER_KINDS[1], true),
        ] {
            let col = colour(solver);
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(e)?
                .label(name)
                .legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                    if f64_marker {
                        TriangleMarker::new((x + 10, y), 8, col.filled()).into_dyn()
                    } else {
                        Circle::new((x + 10, y), 6, col.filled()).into_dyn()
                    }
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .draw()
            .map_err(e)?;
        Ok(())
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1300, 900)).into_drawing_area();
        draw(&root, t, &pts)?;
        root.present().map_err(|e| e.to_string())?;
    }
    super::write_bytes(&stem.with_extension("svg"), svg.as_bytes()).map_err(|e| e.to_string())?;
    let mut rgb = vec![0u8; 3 * 1300 * 900];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (1300, 900)).into_drawing_area();
        draw(&root, t, &pts)?;
        root.present().map_err(|e| e.to_string())?;
    }
    let png = crate::report::figures::png_bytes(&rgb, (1300, 900))?;
    super::write_bytes(&stem.with_extension("png"), &png).map_err(|e| e.to_string())?;
    Ok(())
}
