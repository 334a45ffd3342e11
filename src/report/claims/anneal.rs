//! The tilers' slow anneal (`SCIENCE.md` row 6, "packing fractions of nearly 1"): the
//! anneal runs' φ against ln(tap) is reported with its extrapolation to the paper's 25 000
//! taps, and never decided — an extrapolation far beyond the data's taps is not a measurement.
//! What the data do show is the trend within their own taps.
#![allow(clippy::float_arithmetic)]

use super::{Claim, Spec, Verdict};
use crate::report::anneal::{AnnealSummary, PAPER_DESCENT_TAPS};

const ANNEAL: Spec = Spec {
    row: "6 (anneal)",
    claim: "tilers annealed at low Γ approach φ ≈ 1 (the paper's 25 000-tap descent)",
    null: "—",
    test: "φ = a + b·ln(tap) fitted to each anneal; its value at 25 000 taps is an extrapolation and decides nothing",
};

/// The claim when the sweep planned anneals the data do not hold (`why`).
pub fn absent(why: impl Into<String>) -> Claim {
    ANNEAL.not_tested(why)
}

pub fn claim(anneals: &[AnnealSummary]) -> Option<Claim> {
    if anneals.is_empty() {
        return None;
    }
    let ev = anneals
        .iter()
        .map(|a| {
            format!(
                "{} at Γ {:.2}: φ {:.4} → {:.4} over its {} taps, {:+.4} ± {:.4} per decade of taps (within the data); {:.3} ± {:.3} at {} taps if the law held ({:.0}× beyond the data)",
                a.shape,
                a.gamma,
                a.phi_first,
                a.phi_last,
                a.taps,
                a.per_decade,
                a.per_decade_error,
                a.at_paper_taps,
                a.at_paper_taps_error,
                PAPER_DESCENT_TAPS,
                PAPER_DESCENT_TAPS / a.taps.max(1) as f64
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    Some(ANNEAL.claim(Verdict::BeyondData, ev))
}
