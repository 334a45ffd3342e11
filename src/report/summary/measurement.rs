//! What the summary measures of each shape and fine run, before any claim: the numbers of its
//! per-shape and fine-run tables, each level statistic with the error between piles (or, for
//! one pile, that pile's own, labelled).
#![allow(clippy::float_arithmetic)]

use crate::protocol::schedule::Branch;
use crate::report::claims::transition::{self, StepTest};
use crate::report::claims::{BAND, Direction};
use crate::report::curves::Curve;
use crate::report::ensemble::Estimate;
use serde::Serialize;

/// One shape's coarse curve, measured.
#[derive(Clone, Debug, Serialize)]
pub struct ShapeFacts {
    pub run: String,
    pub shape: String,
    pub sides: Option<u8>,
    pub piles: usize,
    pub levels: usize,
    /// Taps of all piles; unsettled; settled on a pile too thin for φ (in no level).
    pub taps: usize,
    pub unsettled_taps: usize,
    pub thin_taps: usize,
    pub gamma_min: f64,
    pub phi_min: Estimate,
    pub gamma_low: f64,
    pub phi_low: Estimate,
    pub gamma_high: f64,
    pub phi_high: Estimate,
    /// max − min of the mean curve.
    pub phi_range: f64,
    /// The largest change of mean φ between neighbouring levels of one branch (by Γ).
    pub largest_jump: Option<Jump>,
    /// Settled, averaged taps of every level with 0.80 < φ < 0.83, as a fraction (NaN, null
    /// in JSON, without per-tap data).
    pub taps_in_band: f64,
    /// The data hold every tap (see [`Curve::per_tap`]); written to JSON only when false.
    #[serde(skip_serializing_if = "is_true")]
    pub per_tap: bool,
}

fn is_true(b: &bool) -> bool {
    *b
}

/// A change of mean φ between neighbouring levels.
#[derive(Clone, Debug, Serialize)]
pub struct Jump {
    pub branch: String,
    pub from_gamma: f64,
    pub to_gamma: f64,
    pub from_phi: f64,
    pub to_phi: f64,
    pub size: f64,
}

/// A fine run's (or fine ensemble's) step tests, per branch.
#[derive(Clone, Debug, Serialize)]
pub struct FineFacts {
    pub run: String,
    pub shape: String,
    pub sides: Option<u8>,
    pub piles: usize,
    pub down: Option<Step>,
    pub up: Option<Step>,
}

/// A step test's outcome, for the table.
#[derive(Clone, Debug, Serialize)]
pub struct Step {
    pub from_gamma: f64,
    pub to_gamma: f64,
    /// The step beyond the smooth fit, with its error.
    pub size: Estimate,
    pub levels: usize,
    pub spacing: f64,
}

impl Step {
    fn of(t: StepTest) -> Step {
        Step {
            from_gamma: t.at.0,
            to_gamma: t.at.1,
            size: t.comparison.estimate,
            levels: t.levels,
            spacing: t.spacing,
        }
    }
}

fn largest_jump(c: &Curve) -> Option<Jump> {
    [Branch::Down, Branch::Up]
        .into_iter()
        .flat_map(|b| {
            let pos = c.branch(b);
            pos.windows(2)
                .map(|w| {
                    let (a, z) = (&c.levels[w[0]], &c.levels[w[1]]);
                    Jump {
                        branch: b.name().into(),
                        from_gamma: a.gamma,
                        to_gamma: z.gamma,
                        from_phi: a.mean(),
                        to_phi: z.mean(),
                        size: (z.mean() - a.mean()).abs(),
                    }
                })
                .collect::<Vec<_>>()
        })
        .fold(None, |best: Option<Jump>, j| match best {
            Some(b) if b.size >= j.size => Some(b),
            _ => Some(j),
        })
}

/// A coarse curve's facts.
pub fn shape(c: &Curve) -> Option<ShapeFacts> {
    let (m, lo, hi) = (c.minimum()?, c.lowest()?, c.highest()?);
    let top =
        (0..c.levels.len()).max_by(|&a, &b| c.levels[a].mean().total_cmp(&c.levels[b].mean()))?;
    let taps: Vec<f64> = c
        .levels
        .iter()
        .flat_map(|l| l.piles.iter().flat_map(|p| p.taps.iter().copied()))
        .collect();
    let in_band = taps.iter().filter(|&&x| x > BAND.0 && x < BAND.1).count();
    Some(ShapeFacts {
        run: c.name(),
        shape: c.label(),
        sides: c.sides(),
        piles: c.k(),
        levels: c.levels.len(),
        taps: c.taps,
        unsettled_taps: c.unsettled,
        thin_taps: c.thin,
        gamma_min: c.levels[m].gamma,
        phi_min: c.levels[m].estimate(),
        gamma_low: c.levels[lo].gamma,
        phi_low: c.levels[lo].estimate(),
        gamma_high: c.levels[hi].gamma,
        phi_high: c.levels[hi].estimate(),
        phi_range: c.levels[top].mean() - c.levels[m].mean(),
        largest_jump: largest_jump(c),
        per_tap: c.per_tap,
        taps_in_band: if !c.per_tap {
            f64::NAN
        } else if taps.is_empty() {
            0.0
        } else {
            in_band as f64 / taps.len() as f64
        },
    })
}

/// A fine curve's facts: the step test of each branch over its whole schedule.
pub fn fine(c: &Curve) -> FineFacts {
    let lo = c.levels.iter().map(|l| l.gamma).fold(f64::MAX, f64::min);
    let hi = c.levels.iter().map(|l| l.gamma).fold(f64::MIN, f64::max);
    let step = |b| transition::step_test(c, b, (lo, hi), Direction::Above).map(Step::of);
    FineFacts {
        run: c.name(),
        shape: c.label(),
        sides: c.sides(),
        piles: c.k(),
        down: step(Branch::Down),
        up: step(Branch::Up),
    }
}
