//! The summary: per shape the numbers the paper's claims are about (`measurement.rs`), then
//! each claim of `SCIENCE.md` §1 tested against them (`../claims/`), written as `summary.md`
//! (`markdown.rs`) and `summary.json`. Every number in it is a function of the run
//! directories it was made from, so `polytap figures` regenerates it byte for byte from a
//! committed figure set's data.
#![allow(clippy::float_arithmetic)]

pub mod markdown;
pub mod measurement;

use super::RunData;
use super::anneal::{self, AnnealSummary};
use super::claims::{self, Claim, Shapes};
use super::curves::{self, Kind};
use measurement::{FineFacts, ShapeFacts};
use serde::Serialize;

pub use markdown::to_markdown;

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub title: String,
    /// What made the data: the engine fingerprint and the plan (see `report::fingerprint`).
    pub provenance: Vec<(String, String)>,
    /// Independent piles per shape of the coarse runs (the fewest).
    pub piles: usize,
    pub shapes: Vec<ShapeFacts>,
    /// The fine runs (Fig. 4's N = 14 and a preset's other transition runs), one per shape's
    /// ensemble of realizations.
    pub fine: Vec<FineFacts>,
    /// The slow anneals.
    pub anneals: Vec<AnnealSummary>,
    pub claims: Vec<Claim>,
    /// Runs with no level to summarise, and why (e.g. every tap on a pile too thin for φ).
    pub left_out: Vec<String>,
    /// What the numbers are computed from, when not run directories (`None`: run directories,
    /// which `polytap figures --from DIR` regenerates it from).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Why this is a draft (`figures --partial`: unfinished, duplicated, unreadable or
    /// unplanned runs); empty for a finished set, and then not written.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub partial: Vec<String>,
}

/// The summary of a set of runs.
pub fn summarise_runs(runs: &[RunData], title: &str, provenance: Vec<(String, String)>) -> Summary {
    let coarse = curves::curves(runs, Kind::Coarse);
    let fine = curves::curves(runs, Kind::Fine);
    let shapes: Vec<ShapeFacts> = coarse.iter().filter_map(measurement::shape).collect();
    let left_out = curves::group(runs, Kind::Coarse)
        .iter()
        .filter(|g| !coarse.iter().any(|c| c.shape == g[0].shape))
        .flatten()
        .map(|r| {
            let thin = r.taps.iter().filter(|t| t.settled && t.thin).count();
            format!(
                "{}: no level with a measured φ in every pile ({} taps, {thin} on a pile too thin for the slab estimator)",
                r.name,
                r.taps.len()
            )
        })
        .collect();
    let anneals = anneal::summarise(runs);
    let s = Shapes::of(&coarse);
    let mut claims = claims::curve::claims(&s);
    claims.extend(claims::trend::claims(&s));
    claims.extend(claims::transition::claims(&s, &fine));
    claims.extend(claims::fluctuations::claims(&s));
    claims.extend(claims::anneal::claim(&anneals));
    claims.sort_by_key(|c| claims::row_order(&c.row));
    Summary {
        title: title.into(),
        provenance,
        piles: coarse.iter().map(|c| c.k()).min().unwrap_or(0),
        shapes,
        fine: fine.iter().map(measurement::fine).collect(),
        anneals,
        claims,
        left_out,
        source: None,
        partial: Vec::new(),
    }
}
