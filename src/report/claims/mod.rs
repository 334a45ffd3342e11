//! The paper's claims (`SCIENCE.md` §1, by row) as functions of data: each states its null
//! hypothesis, computes a statistic per comparison ([`Comparison`]: an estimate with its
//! error and where that error comes from, a threshold, a direction), and decides at 95 %
//! confidence with Student t — a claim is **supported** when every comparison's interval lies
//! on the claim's side of its threshold, **contradicted** when one comparison's lies on the
//! other side (Bonferroni-corrected over the comparisons and over the candidates a statistic
//! was selected from), and otherwise **underpowered** (with the piles × taps that would decide
//! it, from the measured spread between piles or, for one pile per shape, the seed-to-seed
//! spread of [`super::spread`]) or **grid-limited** (with the grid that would decide it).
//! A within-pile error never decides: with one pile per shape a level comparison is
//! underpowered whatever its within-pile margin. An extrapolation never decides either: it is
//! reported as "not decided beyond the data".
//!
//! Every margin is (statistic − threshold)/error with the sign of the claim, a continuous
//! function of the data: no margin is fixed by construction (the property test in
//! `tests.rs` moves the data and watches every margin move).
//!
//! By concept: [`curve`] (the shape of φ(Γ): rows 2–8, 11), [`trend`] (φ_min against N:
//! row 9), [`transition`] (the N ≥ 13 transition and the disks: rows 10, 12–16),
//! [`fluctuations`] (Δφ: rows 17–20), [`anneal`] (the tilers' slow anneal: row 6's
//! extrapolation).
#![allow(clippy::float_arithmetic)]

pub mod anneal;
pub mod curve;
pub mod fluctuations;
#[cfg(test)]
mod tests;
pub mod transition;
pub mod trend;

use super::ensemble::{self, ErrorSource, Estimate};
use serde::Serialize;

/// The smallest difference of mean φ a claim of equality tolerates: about one particle's
/// worth of the slab's φ (a 500-particle pile has ≈ 170 particles in its slab, 1/170 ≈ 0.006).
pub const PHI_TOLERANCE: f64 = 0.005;

/// The smallest step of mean φ between neighbouring levels, beyond what a smooth curve
/// predicts, that counts as a discontinuity: a third of the paper's forbidden band
/// 0.80–0.83.
pub const STEP: f64 = 0.01;

/// The paper's forbidden band of mean φ for N ≥ 13, and its core (each edge ± 0.01, the
/// tolerance of `SCIENCE.md` rows 10 and 12): no mean may lie in the core.
pub const BAND: (f64, f64) = (0.80, 0.83);
pub const BAND_CORE: (f64, f64) = (0.81, 0.82);

/// Which side of the threshold the claim needs.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Above,
    Below,
}

/// One comparison of a claim: `estimate` against `threshold`, for `who`.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub who: String,
    /// What the estimate is (e.g. "φ(lowest Γ) − φ_min").
    pub measures: String,
    pub estimate: Estimate,
    pub threshold: f64,
    pub direction: Direction,
    /// The statistic is the most extreme of this many candidates (the largest step, the level
    /// of largest Δφ, …): its critical margin is Bonferroni-corrected for them.
    pub selected_from: usize,
    /// One pile's standard deviation of this statistic under the seed-to-seed spread assumed
    /// for one-pile sweeps (for the power statement only).
    pub prior_pile_sd: Option<f64>,
    /// Averaged taps per level behind the statistic (the fewest).
    pub taps: usize,
}

impl Comparison {
    pub fn new(
        who: impl Into<String>,
        measures: impl Into<String>,
        estimate: Estimate,
        threshold: f64,
        direction: Direction,
    ) -> Comparison {
        Comparison {
            who: who.into(),
            measures: measures.into(),
            estimate,
            threshold,
            direction,
            selected_from: 1,
            prior_pile_sd: None,
            taps: 0,
        }
    }
    pub fn selected_from(self, n: usize) -> Comparison {
        Comparison {
            selected_from: n.max(1),
            ..self
        }
    }
    pub fn prior(self, sd: f64) -> Comparison {
        Comparison {
            prior_pile_sd: sd.is_finite().then_some(sd),
            ..self
        }
    }
    pub fn taps(self, n: usize) -> Comparison {
        Comparison { taps: n, ..self }
    }

    /// How far the statistic is on the claim's side of the threshold (negative: the other).
    pub fn distance(&self) -> f64 {
        match self.direction {
            Direction::Above => self.estimate.value - self.threshold,
            Direction::Below => self.threshold - self.estimate.value,
        }
    }

    /// The distance in standard errors.
    pub fn margin(&self) -> f64 {
        let d = self.distance();
        let e = self.estimate.se;
        if e > 0.0 {
            d / e
        } else if d > 0.0 {
            f64::INFINITY
        } else if d < 0.0 {
            f64::NEG_INFINITY
        } else {
            0.0
        }
    }

    /// Whether its error may decide (between piles or trend residuals, finite).
    pub fn can_decide(&self) -> bool {
        self.estimate.source.decides() && self.estimate.se.is_finite() && self.estimate.df >= 1.0
    }
}

/// A claim's verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Every comparison's 95 % interval on the claim's side of its threshold.
    Supported,
    /// One comparison's (Bonferroni-corrected) interval on the other side.
    Contradicted,
    /// Neither, or its errors are one pile's: the power statement says what would decide.
    Underpowered,
    /// The Γ grid cannot resolve it: `Claim::grid` says what grid would.
    GridLimited,
    /// An extrapolation beyond the data: reported, never decided.
    BeyondData,
    /// The data hold no case the claim speaks of (e.g. no level mean outside the band).
    Uninformative,
    /// The shapes or runs it needs are absent.
    NotTested,
}

impl Verdict {
    pub fn label(&self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::Contradicted => "contradicted",
            Verdict::Underpowered => "underpowered",
            Verdict::GridLimited => "grid-limited",
            Verdict::BeyondData => "not decided beyond the data",
            Verdict::Uninformative => "uninformative",
            Verdict::NotTested => "not tested",
        }
    }
}

/// What would decide an underpowered claim.
#[derive(Clone, Debug, Serialize)]
pub struct Power {
    /// Independent piles per shape that would decide it at the effect measured (`None`: more
    /// than [`MAX_PILES_STATED`], or no spread to compute it from).
    pub piles: Option<usize>,
    /// Averaged taps per level those piles would each have (as now).
    pub taps: usize,
    /// One pile's standard deviation of the deciding statistic the estimate used.
    pub pile_sd: f64,
    /// Where that standard deviation comes from.
    pub from: String,
    /// More taps alone would not decide it: the spread between piles dominates the taps' noise.
    pub piles_not_taps: bool,
}

/// Beyond this many piles the power statement says "more than".
pub const MAX_PILES_STATED: usize = 1000;

/// One claim of the paper, tested.
#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    /// The row of `SCIENCE.md` §1 ("9b": its second half).
    pub row: String,
    pub claim: String,
    /// The hypothesis the test starts from.
    pub null: String,
    /// The rule each comparison applies.
    pub test: String,
    pub comparisons: Vec<Comparison>,
    pub verdict: Verdict,
    /// The comparison that decides (or, undecided, the weakest).
    pub deciding: Option<usize>,
    /// Its margin and the critical margin it was held to.
    pub margin: Option<f64>,
    pub critical: Option<f64>,
    pub power: Option<Power>,
    /// When grid-limited: the grid that would decide it.
    pub grid: Option<String>,
    pub evidence: String,
}

/// The text of a claim before its data: row, claim, null, test.
pub struct Spec {
    pub row: &'static str,
    pub claim: &'static str,
    pub null: &'static str,
    pub test: &'static str,
}

impl Spec {
    /// The claim decided from `comparisons` (see the module docs); `grid`: the grid that
    /// would resolve it, when the data's cannot (then grid-limited whatever the margins).
    pub fn decide(
        &self,
        comparisons: Vec<Comparison>,
        grid: Option<String>,
        evidence: String,
    ) -> Claim {
        let mut c = self.claim(Verdict::NotTested, evidence);
        c.comparisons = comparisons;
        if c.comparisons.is_empty() {
            return c;
        }
        let m = c.comparisons.len();
        let margins: Vec<f64> = c.comparisons.iter().map(Comparison::margin).collect();
        let pass: Vec<f64> = (c.comparisons.iter())
            .map(|x| ensemble::critical(x.estimate.df, x.selected_from))
            .collect();
        let fail: Vec<f64> = (c.comparisons.iter())
            .map(|x| ensemble::critical(x.estimate.df, x.selected_from * m))
            .collect();
        let weakest = (0..m)
            .min_by(|&a, &b| margins[a].total_cmp(&margins[b]))
            .unwrap_or(0);
        let failing = (0..m)
            .filter(|&i| c.comparisons[i].can_decide() && margins[i] <= -fail[i])
            .min_by(|&a, &b| margins[a].total_cmp(&margins[b]));
        let all_pass = (0..m).all(|i| c.comparisons[i].can_decide() && margins[i] >= pass[i]);
        let (verdict, deciding, critical) = if grid.is_some()
            || c.comparisons[weakest].estimate.source == ErrorSource::Resolution
        {
            (Verdict::GridLimited, weakest, pass[weakest])
        } else if let Some(i) = failing {
            (Verdict::Contradicted, i, fail[i])
        } else if all_pass {
            (Verdict::Supported, weakest, pass[weakest])
        } else {
            (Verdict::Underpowered, weakest, pass[weakest])
        };
        c.verdict = verdict;
        c.deciding = Some(deciding);
        c.margin = Some(margins[deciding]);
        c.critical = Some(critical);
        c.grid = grid;
        if c.verdict == Verdict::Underpowered {
            c.power = Some(power(&c.comparisons, &margins, weakest));
        }
        c
    }

    /// The claim with a verdict set by its function (not tested, uninformative, beyond the
    /// data) and no decision.
    pub fn claim(&self, verdict: Verdict, evidence: String) -> Claim {
        Claim {
            row: self.row.into(),
            claim: self.claim.into(),
            null: self.null.into(),
            test: self.test.into(),
            comparisons: Vec::new(),
            verdict,
            deciding: None,
            margin: None,
            critical: None,
            power: None,
            grid: None,
            evidence,
        }
    }

    /// A claim that could not be tested, and why.
    pub fn not_tested(&self, why: impl Into<String>) -> Claim {
        self.claim(Verdict::NotTested, why.into())
    }
}

/// The piles that would decide an undecided claim: toward a contradiction (the weakest
/// comparison fails) the piles that would decide that comparison; toward support, the most
/// any comparison not yet passing would need.
fn power(comparisons: &[Comparison], margins: &[f64], weakest: usize) -> Power {
    let need = |x: &Comparison| -> (Option<usize>, f64, String, bool) {
        let e = &x.estimate;
        let (sd, from) = if e.pile_sd.is_finite() && e.pile_sd > 0.0 {
            (e.pile_sd, format!("measured ({})", e.source.label()))
        } else if let Some(p) = x.prior_pile_sd {
            (p, super::spread::SOURCE.to_string())
        } else {
            (f64::NAN, "no spread between piles measured or assumed for this statistic: an ensemble (K ≥ 4) would measure it".into())
        };
        let k = ensemble::piles_needed(x.distance(), sd, MAX_PILES_STATED);
        // The taps' share of one pile's variance: a pile's within-pile error (√K × the
        // ensemble's) against the pile standard deviation.
        let piles = match e.source {
            ErrorSource::BetweenPiles { piles } => piles,
            _ => 1,
        };
        let within_pile = e.within * (piles as f64).sqrt();
        (k, sd, from, sd.is_finite() && sd > 2.0 * within_pile)
    };
    let chosen: Vec<usize> = if margins[weakest] < 0.0 {
        vec![weakest]
    } else {
        (0..comparisons.len())
            .filter(|&i| {
                !(comparisons[i].can_decide()
                    && margins[i]
                        >= ensemble::critical(
                            comparisons[i].estimate.df,
                            comparisons[i].selected_from,
                        ))
            })
            .collect()
    };
    let mut best: Option<(Option<usize>, f64, String, bool, usize)> = None;
    for i in chosen {
        let (k, sd, from, pn) = need(&comparisons[i]);
        let worse = match &best {
            None => true,
            Some((bk, ..)) => match (k, bk) {
                (None, _) => bk.is_some() || sd.is_finite(),
                (Some(_), None) => false,
                (Some(a), Some(b)) => a > *b,
            },
        };
        if worse {
            best = Some((k, sd, from, pn, comparisons[i].taps));
        }
    }
    let (piles, pile_sd, from, piles_not_taps, taps) =
        best.unwrap_or((None, f64::NAN, String::new(), false, 0));
    Power {
        piles,
        taps,
        pile_sd,
        from,
        piles_not_taps,
    }
}

/// The order of `SCIENCE.md`'s rows: "9b" after "9a", "6 (anneal)" after "6", "10" after "9b".
pub fn row_order(row: &str) -> (u32, String) {
    let digits: String = row.chars().take_while(char::is_ascii_digit).collect();
    (
        digits.parse().unwrap_or(u32::MAX),
        row[digits.len()..].to_string(),
    )
}

/// `spec` not tested when any of `curves` lacks the single taps (`what`) its test needs (data
/// that hold only the levels, e.g. a figure set whose taps.csv is not committed); `None` when
/// all have them.
pub(crate) fn needs_taps<'a>(
    spec: &Spec,
    what: &str,
    curves: impl IntoIterator<Item = &'a Curve>,
) -> Option<Claim> {
    let missing: Vec<String> = (curves.into_iter())
        .filter(|c| !c.per_tap)
        .map(|c| c.name())
        .collect();
    (!missing.is_empty()).then(|| {
        spec.not_tested(format!(
            "{what} needs each tap's φ (taps.csv), which the data of {} do not hold",
            list(&missing)
        ))
    })
}

/// A list for evidence texts ("—" when empty).
pub(crate) fn list(v: &[String]) -> String {
    if v.is_empty() {
        "—".into()
    } else {
        v.join(", ")
    }
}

/// The coarse curves by the classes the claims speak of.
pub struct Shapes<'a> {
    pub all: Vec<&'a Curve>,
    pub polys: Vec<&'a Curve>,
    pub disk: Option<&'a Curve>,
    /// N = 3, 4, 6: the polygons that tile the plane.
    pub tilers: Vec<&'a Curve>,
    /// The other polygons.
    pub others: Vec<&'a Curve>,
}

impl<'a> Shapes<'a> {
    pub fn of(curves: &'a [Curve]) -> Shapes<'a> {
        let polys: Vec<&Curve> = curves.iter().filter(|c| c.sides().is_some()).collect();
        let tiles = |c: &&Curve| matches!(c.sides(), Some(3 | 4 | 6));
        Shapes {
            all: curves.iter().collect(),
            disk: curves.iter().find(|c| c.sides().is_none()),
            tilers: polys.iter().copied().filter(tiles).collect(),
            others: polys.iter().copied().filter(|c| !tiles(c)).collect(),
            polys,
        }
    }
    pub fn by(&self, sides: u8) -> Option<&'a Curve> {
        self.all.iter().copied().find(|c| c.sides() == Some(sides))
    }
}

/// |x| of an estimate (the error unchanged): for "equal within a tolerance" claims.
pub(crate) fn abs(e: Estimate) -> Estimate {
    Estimate {
        value: e.value.abs(),
        ..e
    }
}

/// The fewest averaged taps per level among `positions` of `c`.
pub(crate) fn taps_at(c: &Curve, positions: &[usize]) -> usize {
    positions.iter().map(|&i| c.levels[i].n).min().unwrap_or(0)
}

use super::curves::Curve;
