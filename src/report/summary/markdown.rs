//! `summary.md`: the summary as Markdown — one owner of its layout. Deterministic: the same
//! summary gives the same bytes.
#![allow(clippy::float_arithmetic)]

use super::Summary;
use super::measurement::Step;
use crate::report::claims::{Claim, MAX_PILES_STATED, Verdict};
use crate::report::ensemble::{CONFIDENCE, ErrorSource, Estimate};
use std::fmt::Write as _;

/// A table cell's text: a `|` inside it (an absolute value, |D|) escaped for Markdown.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// `value ± error` with the error's source when it is not between piles.
fn est(e: &Estimate) -> String {
    match e.source {
        ErrorSource::BetweenPiles { .. } => format!("{:.4} ± {:.4}", e.value, e.se),
        ErrorSource::WithinPile => format!("{:.4} ± {:.4}†", e.value, e.se),
        _ => format!("{:.4} ± {:.4} ({})", e.value, e.se, e.source.label()),
    }
}

fn step(s: &Option<Step>) -> String {
    s.as_ref().map_or("—".into(), |s| {
        format!(
            "{} at Γ {:.2}→{:.2} ({} levels, ΔΓ {:.2})",
            est(&s.size),
            s.from_gamma,
            s.to_gamma,
            s.levels,
            s.spacing
        )
    })
}

/// What would decide a claim, or "decided".
fn decides(c: &Claim) -> String {
    match c.verdict {
        Verdict::Supported | Verdict::Contradicted => "decided".into(),
        Verdict::GridLimited => format!("a finer grid: {}", c.grid.as_deref().unwrap_or("—")),
        Verdict::BeyondData => "a run as long as the claim (its taps), not a fit".into(),
        Verdict::Uninformative => "levels whose mean lies just outside the band".into(),
        Verdict::NotTested => "—".into(),
        Verdict::Underpowered => match &c.power {
            Some(p) if p.pile_sd.is_finite() => {
                let k = match p.piles {
                    Some(k) => {
                        format!("≈ {k} piles per shape × {} averaged taps per level", p.taps)
                    }
                    None => format!("more than {MAX_PILES_STATED} piles per shape at this effect"),
                };
                format!(
                    "{k} (one pile's σ {:.4}, {}){}",
                    p.pile_sd,
                    p.from,
                    if p.piles_not_taps {
                        "; more taps alone would not: the spread between piles dominates"
                    } else {
                        ""
                    }
                )
            }
            Some(p) => format!("underpowered, needs K piles: {}", p.from),
            None => "—".into(),
        },
    }
}

/// The summary as Markdown.
pub fn to_markdown(s: &Summary) -> String {
    let mut m = format!("# {}\n\n", s.title);
    for (k, v) in &s.provenance {
        let _ = writeln!(m, "- {k}: {v}");
    }
    if !s.provenance.is_empty() {
        m.push('\n');
    }
    let _ = write!(
        m,
        "{} A pile is one sample of a history-dependent system: a level's error comes from the spread between independent piles (K = {} per shape here), and decides a claim only with K ≥ 4. With one pile per shape (K = 1) the error shown is that pile's own τ-corrected SEM, std·√(2τ/n), marked †: it is reported, and it never decides a claim. Each claim is tested at {:.0} % confidence (Student t on the piles' degrees of freedom; a failing comparison Bonferroni-corrected over the claim's comparisons and any candidates it was selected from). Margins are (statistic − threshold)/error, positive on the claim's side.\n\n",
        s.source.as_deref().unwrap_or("Every number below is computed from the run directories this summary was made from (`polytap figures --from DIR` regenerates it byte for byte)."),
        s.piles,
        100.0 * CONFIDENCE
    );
    m.push_str("## Per shape\n\n| shape | piles | levels | taps (unsettled; thin) | Γ_min | φ_min | φ at lowest Γ | φ at highest Γ | φ range | largest jump between neighbouring levels | taps in 0.80–0.83 |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for x in &s.shapes {
        let jump = x.largest_jump.as_ref().map_or("—".into(), |j| {
            format!(
                "{:.4} at Γ {:.2}→{:.2} ({})",
                j.size, j.from_gamma, j.to_gamma, j.branch
            )
        });
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {:.2} | {} | {} (Γ {:.2}) | {} (Γ {:.2}) | {:.4} | {} | {} |",
            x.shape,
            x.piles,
            x.levels,
            if x.per_tap {
                format!(
                    "{} ({}{})",
                    x.taps,
                    x.unsettled_taps,
                    if x.thin_taps > 0 {
                        format!("; {} thin", x.thin_taps)
                    } else {
                        String::new()
                    }
                )
            } else {
                "— (no per-tap data)".into()
            },
            x.gamma_min,
            est(&x.phi_min),
            est(&x.phi_low),
            x.gamma_low,
            est(&x.phi_high),
            x.gamma_high,
            x.phi_range,
            jump,
            if x.per_tap {
                format!("{:.1} %", 100.0 * x.taps_in_band)
            } else {
                "—".into()
            }
        );
    }
    if !s.fine.is_empty() {
        m.push_str("\n## Fine runs (the transition)\n\nThe step of mean φ beyond a smooth fit across each branch's whole fine schedule (a quadratic plus a step between two neighbouring levels, placed where it is largest; `claims/transition.rs`).\n\n| runs | shape | piles | step, decreasing Γ | step, increasing Γ |\n|---|---|---|---|---|\n");
        for f in &s.fine {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} |",
                f.run,
                f.shape,
                f.piles,
                step(&f.down),
                step(&f.up)
            );
        }
    }
    if !s.anneals.is_empty() {
        m.push_str("\n## Slow anneals\n\nφ of the settled taps fitted as a + b·ln(tap); errors allow for correlated taps (within one pile). The value at 25 000 taps is the fit extrapolated beyond the data: reported, never decided.\n\n| run | shape | Γ | taps | φ, first tenth | φ, last tenth | rise per decade of taps | φ at 25 000 taps (extrapolated) |\n|---|---|---|---|---|---|---|---|\n");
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
        m.push_str("\nLeft out:\n\n");
        for l in &s.left_out {
            let _ = writeln!(m, "- {l}");
        }
    }
    m.push_str("\n## The paper's claims, tested\n\nRows are those of `SCIENCE.md` §1. The deciding comparison is the one that decides (or, undecided, the weakest); its error's source is named unless it is between piles († one pile's own).\n\n| row | claim | null hypothesis | test | deciding comparison | margin (critical) | verdict | what would decide it | evidence |\n|---|---|---|---|---|---|---|---|---|\n");
    for c in &s.claims {
        let (cmp, margin) = match (
            c.deciding.and_then(|i| c.comparisons.get(i)),
            c.margin,
            c.critical,
        ) {
            (Some(d), Some(mg), Some(cr)) => (
                format!(
                    "{}: {} = {} (within-pile SEM {:.4}) vs {:.4}, {}",
                    d.who,
                    d.measures,
                    est(&d.estimate),
                    d.estimate.within,
                    d.threshold,
                    match d.direction {
                        crate::report::claims::Direction::Above => "above",
                        crate::report::claims::Direction::Below => "below",
                    }
                ),
                format!("{mg:+.1} ({cr:.2})"),
            ),
            _ => ("—".into(), "—".into()),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {margin} | **{}** | {} | {} |",
            c.row,
            cell(&c.claim),
            cell(&c.null),
            cell(&c.test),
            cell(&cmp),
            c.verdict.label(),
            cell(&decides(c)),
            cell(&c.evidence)
        );
    }
    m
}
