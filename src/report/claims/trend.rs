//! φ_min against N (`SCIENCE.md` row 9): it rises with N over the non-tiling polygons
//! (N = 5, 7, 8 … 20), and the tilers (N = 3, 4, 6) lie above that trend *at their own N* —
//! not above every non-tiler.
//!
//! Both from one weighted straight-line fit of φ_min over the non-tilers (weights 1/σ², σ the
//! error of each shape's φ_min: between piles, or one pile's own), its errors inflated by
//! max(1, √(χ²/dof)): each shape is its own pile, so the scatter about the trend measures the
//! pile-to-pile noise the within-pile errors miss. Row 9a: the slope > 0. Row 9b, per tiler:
//! φ_min(tiler) − trend(N_tiler) > 0, the error the trend's prediction and the tiler's own
//! (inflated alike) in quadrature, with the fit's n − 2 degrees of freedom.
#![allow(clippy::float_arithmetic)]

use super::{Claim, Comparison, Direction, Shapes, Spec, list, taps_at};
use crate::report::curves::Curve;
use crate::report::ensemble::{self, ErrorSource, Estimate, LineFit};

/// No error below this enters the fit's weights (a frozen level's SEM would take them all).
const MIN_ERROR: f64 = 1e-4;

/// A shape's φ_min (at its mean curve's lowest level) and its error.
fn phi_min(c: &Curve) -> Option<(Estimate, usize)> {
    let m = c.minimum()?;
    Some((c.contrast(&[(m, 1.0)]).0, m))
}

/// The fit over the non-tilers: (fit, points, the piles per shape).
fn fit(s: &Shapes) -> Option<(LineFit, usize, usize)> {
    let pts: Vec<(f64, Estimate)> = s
        .others
        .iter()
        .filter_map(|c| Some((f64::from(c.sides()?), phi_min(c)?.0)))
        .collect();
    let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.1.value).collect();
    let e: Vec<f64> = pts.iter().map(|p| p.1.se.max(MIN_ERROR)).collect();
    let piles = s.others.iter().map(|c| c.k()).min().unwrap_or(1);
    Some((ensemble::line_fit(&x, &y, &e)?, pts.len(), piles))
}

/// An estimate with the trend's residual errors (n − 2 degrees of freedom); one pile's
/// standard deviation √K × the error (the fit's points would shrink as 1/√K).
fn trend_estimate(
    value: f64,
    se: f64,
    within: f64,
    f: &LineFit,
    points: usize,
    piles: usize,
) -> Estimate {
    Estimate {
        value,
        se,
        df: f.dof as f64,
        source: ErrorSource::TrendResiduals { points },
        within,
        pile_sd: se * (piles as f64).sqrt(),
    }
}

const RISES: Spec = Spec {
    row: "9a",
    claim: "φ_min rises with N for the non-tiling polygons",
    null: "the slope of φ_min against N over N = 5, 7…20 is not positive",
    test: "weighted linear fit of φ_min over the non-tilers, errors inflated by √(χ²/dof): slope > 0",
};

const ABOVE: Spec = Spec {
    row: "9b",
    claim: "the tilers' φ_min lies above the non-tilers' trend at their own N",
    null: "some tiler's φ_min is not above the trend's value at its N",
    test: "per tiler: φ_min − trend(N) > 0, errors of trend and tiler inflated by √(χ²/dof)",
};

/// Rows 9a and 9b.
pub fn claims(s: &Shapes) -> Vec<Claim> {
    let Some((f, points, piles)) = fit(s) else {
        let why = "needs three non-tiling polygons with a minimum";
        return vec![RISES.not_tested(why), ABOVE.not_tested(why)];
    };
    let taps = s
        .others
        .iter()
        .filter_map(|c| Some(taps_at(c, &[phi_min(c)?.1])))
        .min()
        .unwrap_or(0);
    let evidence = format!(
        "fit over {points} non-tilers: φ_min = {:.4} + {:.5}·N, χ²/dof = {:.2}/{} (errors × {:.2}); {}",
        f.intercept,
        f.slope,
        f.chi2,
        f.dof,
        f.inflation,
        list(
            &s.others
                .iter()
                .filter_map(|c| Some(format!("{} {:.4}", c.label(), phi_min(c)?.0.value)))
                .collect::<Vec<_>>()
        )
    );
    let slope = trend_estimate(
        f.slope,
        f.slope_se(),
        f.slope_se() / f.inflation,
        &f,
        points,
        piles,
    );
    let rises = RISES.decide(
        vec![
            Comparison::new(
                "non-tilers",
                "slope of φ_min against N (per vertex)",
                slope,
                0.0,
                Direction::Above,
            )
            .taps(taps),
        ],
        None,
        evidence.clone(),
    );
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    for t in &s.tilers {
        let (Some(n), Some((e, m))) = (t.sides(), phi_min(t)) else {
            continue;
        };
        let (pred, pred_se) = f.predict(f64::from(n));
        let se = (f.inflation * e.se).hypot(pred_se);
        ev.push(format!(
            "{} {:.4} against the trend's {pred:.4}",
            t.label(),
            e.value
        ));
        comps.push(
            Comparison::new(
                t.label(),
                "φ_min(tiler) − trend(N)",
                trend_estimate(e.value - pred, se, e.within, &f, points, piles),
                0.0,
                Direction::Above,
            )
            .taps(taps_at(t, &[m])),
        );
    }
    let above = if comps.is_empty() {
        ABOVE.not_tested("no tiler runs")
    } else {
        ABOVE.decide(comps, None, format!("{}; {evidence}", ev.join(", ")))
    };
    vec![rises, above]
}
