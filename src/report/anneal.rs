//! The slow anneals (a preset's `[anneal]` runs): how φ grows with the number of taps at one
//! low Γ, fitted as φ = a + b·ln(tap), and what the paper's 25 000-tap descent would reach on
//! that law.
#![allow(clippy::float_arithmetic)]

use super::{RunData, shape_label};
use crate::measure;
use crate::sweep::Role;
use serde::Serialize;

/// The paper's descent: 25 000 taps from Γ ≈ 15 down to its lowest Γ.
pub const PAPER_DESCENT_TAPS: f64 = 25_000.0;

/// One anneal run, measured.
#[derive(Clone, Debug, Serialize)]
pub struct AnnealSummary {
    pub run: String,
    pub shape: String,
    pub gamma: f64,
    /// Settled taps with a measured φ (not thin).
    pub taps: usize,
    /// Mean φ of the first and of the last tenth of those taps.
    pub phi_first: f64,
    pub phi_last: f64,
    /// b·ln 10: the rise of φ per tenfold number of taps, and its error (the least-squares
    /// error inflated by √(2τ) for the residuals' correlation time τ).
    pub per_decade: f64,
    pub per_decade_error: f64,
    /// a + b·ln 25 000 and its error.
    pub at_paper_taps: f64,
    pub at_paper_taps_error: f64,
}

/// The anneal runs among `runs`, each fitted.
pub fn summarise(runs: &[RunData]) -> Vec<AnnealSummary> {
    runs.iter()
        .filter(|r| r.role == Role::Anneal)
        .filter_map(fit)
        .collect()
}

/// Least squares of φ on x = ln(tap) over the run's settled, thick taps:
///
/// ```text
/// b = Σ (x − x̄)(φ − φ̄) / Σ (x − x̄)²,   a = φ̄ − b x̄
/// s² = Σ r² / (n − 2),  r = φ − a − b x;   var b = s² / Sxx,  var a = s² (1/n + x̄²/Sxx)
/// cov(a, b) = −x̄ s² / Sxx;   each inflated by 2τ (τ of the residuals, 1/2 if independent)
/// φ(X) = a + b X,  var φ(X) = var a + X² var b + 2 X cov(a, b)
/// ```
fn fit(r: &RunData) -> Option<AnnealSummary> {
    let pts: Vec<(f64, f64)> = r
        .taps
        .iter()
        .filter(|t| t.settled && !t.thin)
        .map(|t| ((t.tap as f64).ln(), t.phi))
        .collect();
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let nf = n as f64;
    let xm = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let ym = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - xm).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - xm) * (p.1 - ym)).sum();
    let b = sxy / sxx;
    let a = ym - b * xm;
    let resid: Vec<f64> = pts.iter().map(|p| p.1 - a - b * p.0).collect();
    let s2 = resid.iter().map(|e| e * e).sum::<f64>() / (nf - 2.0);
    let inflate = 2.0 * measure::autocorrelation_time(&resid);
    let var_b = inflate * s2 / sxx;
    let var_a = inflate * s2 * (1.0 / nf + xm * xm / sxx);
    let cov = -inflate * xm * s2 / sxx;
    let x = PAPER_DESCENT_TAPS.ln();
    let tenth = (n / 10).max(1);
    let mean = |s: &[(f64, f64)]| s.iter().map(|p| p.1).sum::<f64>() / s.len() as f64;
    Some(AnnealSummary {
        run: r.name.clone(),
        shape: shape_label(r.shape),
        gamma: r.levels.first().map_or(f64::NAN, |l| l.gamma),
        taps: n,
        phi_first: mean(&pts[..tenth]),
        phi_last: mean(&pts[n - tenth..]),
        per_decade: b * std::f64::consts::LN_10,
        per_decade_error: var_b.sqrt() * std::f64::consts::LN_10,
        at_paper_taps: a + b * x,
        at_paper_taps_error: (var_a + x * x * var_b + 2.0 * x * cov).max(0.0).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::schedule::Branch;
    use crate::rundir::taps::TapRow;
    use crate::shape::ShapeKind;

    fn run(phi: impl Fn(f64) -> f64, taps: u64) -> RunData {
        RunData {
            name: "n04-anneal".into(),
            dir: Default::default(),
            shape: ShapeKind::Polygon(4),
            role: Role::Anneal,
            pile: 1,
            scene: crate::scene::Scene::preset("tiny").unwrap(),
            levels: vec![],
            taps: (1..=taps)
                .map(|t| TapRow {
                    tap: t,
                    gamma: 0.5,
                    branch: Branch::Down,
                    level: 0,
                    phi: phi(t as f64),
                    phi_area: 0.0,
                    height: 40.0,
                    steps: 100,
                    settled: true,
                    hash: String::new(),
                    thin: false,
                    sigma: None,
                    line: String::new(),
                })
                .collect(),
        }
    }

    /// An exact logarithmic law is recovered, and extrapolated to the paper's 25 000 taps.
    #[test]
    fn a_logarithmic_growth_is_fitted_and_extrapolated() {
        // φ = 0.80 + 0.01 ln t, with a deterministic ±0.002 wiggle.
        let law = |t: f64| 0.80 + 0.01 * t.ln() + if (t as u64) % 2 == 0 { 0.002 } else { -0.002 };
        let s = fit(&run(law, 400)).unwrap();
        assert!(
            (s.per_decade - 0.01 * std::f64::consts::LN_10).abs() < 1e-3,
            "{s:?}"
        );
        let want = 0.80 + 0.01 * PAPER_DESCENT_TAPS.ln();
        assert!((s.at_paper_taps - want).abs() < 5e-3, "{s:?}");
        assert!(s.per_decade_error > 0.0 && s.at_paper_taps_error > 0.0);
        assert!(s.phi_last > s.phi_first);
        // Flat φ: no growth within its error.
        let flat = fit(&run(
            |t| 0.85 + if (t as u64) % 2 == 0 { 0.002 } else { -0.002 },
            400,
        ))
        .unwrap();
        assert!(
            flat.per_decade.abs() < 3.0 * flat.per_decade_error.max(1e-9),
            "{flat:?}"
        );
        // Too few taps: no fit.
        assert!(fit(&run(law, 5)).is_none());
    }
}
