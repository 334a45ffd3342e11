//! Statistics that can decide: errors from independent piles.
//!
//! Tapping is history-dependent. The taps of one pile are correlated samples of *that pile's*
//! trajectory, not of the ensemble of piles the paper's claims are about: in the committed
//! fidelity runs the seed-to-seed spread of a level's mean is 3–10× the within-run,
//! τ-corrected SEM (`SCIENCE.md` §7). So every number that enters a verdict here is an
//! [`Estimate`] whose error says where it comes from ([`ErrorSource`]):
//!
//! - **between piles**: K ≥ 2 independent piles (different deposition seeds) each give one
//!   value of the statistic; the estimate is their mean, its error the standard deviation of
//!   the K values over √K, with K − 1 degrees of freedom (Student t). This is the batch-means
//!   method with one batch per pile: valid whatever the correlation within a pile.
//! - **trend residuals**: one value per shape, each from its own pile, fitted by a smooth
//!   trend in N; the residual scatter about the trend measures the pile-to-pile noise (plus
//!   any shape-to-shape structure the trend misses, which only makes the error larger), so
//!   the fit's errors are inflated by √(χ²/dof) (claim 9's test).
//! - **within pile**: the τ-corrected SEM of one pile, std·√(2τ/n) — reported, labelled, and
//!   never deciding alone.
//! - **resolution**: a Γ level spacing; more taps do not shrink it, a finer grid does.
//!
//! Also here: Student's t distribution (CDF and quantiles, for any degrees of freedom), a
//! difference of independent estimates (Welch–Satterthwaite), a weighted straight-line fit
//! with the inflation above, a moving-block bootstrap with a fixed seed for statistics of one
//! pile's correlated taps (Δφ), and the piles a comparison would need to be decided.
#![allow(clippy::float_arithmetic)]

use crate::rng::Pcg32;
use serde::Serialize;

/// The fewest independent piles whose spread decides a claim (issue 34: K ≥ 4 where a claim
/// compares levels or shapes — here every claim does): with 2 or 3 the spread itself is too
/// poorly known (1–2 degrees of freedom), so a verdict waits, with the piles it would need.
pub const MIN_PILES: usize = 4;

/// Where an estimate's error comes from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ErrorSource {
    /// The spread of K ≥ 2 independent piles' values (Student t, K − 1 degrees of freedom).
    BetweenPiles { piles: usize },
    /// The spread of one value per shape over `shapes` shapes, each from its own pile: a
    /// class's mean (e.g. N ≥ 13) with an error from independent piles that also holds the
    /// shapes' differences (so it is no smaller than the piles' alone).
    BetweenShapes { shapes: usize },
    /// The residual scatter of one value per shape (each its own pile) about a fitted trend,
    /// `points` values, 2 parameters.
    TrendResiduals { points: usize },
    /// One pile's τ-corrected standard error: reported, never deciding.
    WithinPile,
    /// A Γ level spacing: a finer grid, not more taps, shrinks it.
    Resolution,
}

impl ErrorSource {
    /// Whether an error of this kind may decide a verdict: a spread between at least
    /// [`MIN_PILES`] piles (or shapes), or trend residuals.
    pub fn decides(self) -> bool {
        match self {
            ErrorSource::BetweenPiles { piles: k } | ErrorSource::BetweenShapes { shapes: k } => {
                k >= MIN_PILES
            }
            ErrorSource::TrendResiduals { .. } => true,
            ErrorSource::WithinPile | ErrorSource::Resolution => false,
        }
    }

    /// A short label for tables.
    pub fn label(self) -> String {
        match self {
            ErrorSource::BetweenPiles { piles } => format!("between {piles} piles"),
            ErrorSource::BetweenShapes { shapes } => {
                format!("between {shapes} shapes, one pile each")
            }
            ErrorSource::TrendResiduals { points } => {
                format!("trend residuals, {points} shapes")
            }
            ErrorSource::WithinPile => "within one pile".into(),
            ErrorSource::Resolution => "grid spacing".into(),
        }
    }
}

/// A value with its standard error, the degrees of freedom of that error, and its source.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    /// The standard error that decides (between piles, trend residuals) or, where
    /// [`ErrorSource::WithinPile`], the within-pile one.
    pub se: f64,
    /// Degrees of freedom of `se` (infinite for a within-pile or resolution error).
    pub df: f64,
    pub source: ErrorSource,
    /// The within-pile, τ-corrected standard error of `value` (the piles' SEMs combined),
    /// always reported beside the deciding one.
    pub within: f64,
    /// The standard deviation of one pile's value (√K · se between piles; NaN when not
    /// measured): what a power statement is computed from.
    pub pile_sd: f64,
}

impl Estimate {
    /// An estimate whose error is a grid spacing.
    pub fn resolution(value: f64, spacing: f64) -> Estimate {
        Estimate {
            value,
            se: spacing,
            df: f64::INFINITY,
            source: ErrorSource::Resolution,
            within: f64::NAN,
            pile_sd: f64::NAN,
        }
    }

    /// One pile's value with its within-pile error (never decides).
    pub fn within_pile(value: f64, sem: f64) -> Estimate {
        Estimate {
            value,
            se: sem,
            df: f64::INFINITY,
            source: ErrorSource::WithinPile,
            within: sem,
            pile_sd: f64::NAN,
        }
    }

    /// The same estimate with `f` applied to the value (an affine change: `f(x) = a + s·x`,
    /// `|s|` scales the errors).
    pub fn affine(self, a: f64, s: f64) -> Estimate {
        Estimate {
            value: a + s * self.value,
            se: s.abs() * self.se,
            within: s.abs() * self.within,
            pile_sd: s.abs() * self.pile_sd,
            ..self
        }
    }

    /// The two-sided confidence interval at `level` (e.g. 0.95) from Student t.
    pub fn interval(&self, level: f64) -> (f64, f64) {
        let h = t_quantile(0.5 + level / 2.0, self.df) * self.se;
        (self.value - h, self.value + h)
    }
}

/// The estimate of a statistic from each pile's value of it (`values[k]`) and each pile's
/// within-pile error of that value (`within[k]`): with K ≥ 2 piles, their mean with the
/// between-pile error; with one, that pile's value with its within-pile error.
///
/// The between-pile error is never taken below the piles' own errors combined, √(Σ w²)/K: a
/// few piles can agree by chance (or, for a count such as taps in a band, exactly), and the
/// spread between piles always holds each pile's own noise.
pub fn across_piles(values: &[f64], within: &[f64]) -> Estimate {
    let k = values.len();
    let within_mean = (within.iter().map(|w| w * w).sum::<f64>()).sqrt() / k.max(1) as f64;
    match k {
        0 => Estimate {
            value: f64::NAN,
            se: f64::NAN,
            df: f64::NAN,
            source: ErrorSource::WithinPile,
            within: f64::NAN,
            pile_sd: f64::NAN,
        },
        1 => Estimate::within_pile(values[0], within.first().copied().unwrap_or(f64::NAN)),
        _ => {
            let kf = k as f64;
            let mean = values.iter().sum::<f64>() / kf;
            let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (kf - 1.0);
            let sd = var.sqrt();
            let se = (sd / kf.sqrt()).max(if within_mean.is_nan() {
                0.0
            } else {
                within_mean
            });
            Estimate {
                value: mean,
                se,
                df: kf - 1.0,
                source: ErrorSource::BetweenPiles { piles: k },
                within: within_mean,
                pile_sd: sd,
            }
        }
    }
}

/// a − b for independent estimates (different shapes' piles): errors in quadrature, degrees
/// of freedom by Welch–Satterthwaite. The source is the weaker of the two (a within-pile
/// error on either side makes the difference within-pile).
pub fn difference(a: &Estimate, b: &Estimate) -> Estimate {
    let (va, vb) = (a.se * a.se, b.se * b.se);
    let se = (va + vb).sqrt();
    let df = if va + vb > 0.0 {
        let term = |v: f64, df: f64| if df.is_finite() { v * v / df } else { 0.0 };
        let den = term(va, a.df) + term(vb, b.df);
        if den > 0.0 {
            (va + vb) * (va + vb) / den
        } else {
            f64::INFINITY
        }
    } else {
        a.df.min(b.df)
    };
    let source = match (a.source, b.source) {
        (ErrorSource::Resolution, _) | (_, ErrorSource::Resolution) => ErrorSource::Resolution,
        (ErrorSource::WithinPile, _) | (_, ErrorSource::WithinPile) => ErrorSource::WithinPile,
        (x @ ErrorSource::BetweenPiles { piles: p }, ErrorSource::BetweenPiles { piles: q }) => {
            if p <= q { x } else { b.source }
        }
        (x, _) => x,
    };
    Estimate {
        value: a.value - b.value,
        se,
        df: if source.decides() { df } else { f64::INFINITY },
        source,
        within: a.within.hypot(b.within),
        pile_sd: a.pile_sd.hypot(b.pile_sd),
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error < 10⁻¹³).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized incomplete beta function I_x(a, b), by its continued fraction (modified
/// Lentz), using the symmetry I_x(a, b) = 1 − I_{1−x}(b, a) where it converges faster
/// (Numerical Recipes, 3rd ed., §6.4).
fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    let cf = |a: f64, b: f64, x: f64| {
        const TINY: f64 = 1e-300;
        let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
        let mut c = 1.0;
        let mut d = 1.0 - qab * x / qap;
        if d.abs() < TINY {
            d = TINY;
        }
        d = 1.0 / d;
        let mut h = d;
        for m in 1..400 {
            let m = m as f64;
            let m2 = 2.0 * m;
            let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
            d = 1.0 + aa * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + aa / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
            let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
            d = 1.0 + aa * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + aa / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        h
    };
    if x < (a + 1.0) / (a + b + 2.0) {
        front * cf(a, b, x) / a
    } else {
        1.0 - front * cf(b, a, 1.0 - x) / b
    }
}

/// The standard normal CDF (the t distribution with infinite degrees of freedom), from the
/// complementary error function's Chebyshev fit (Numerical Recipes, 2nd ed., `erfcc`;
/// fractional error < 1.2 × 10⁻⁷ everywhere).
fn normal_cdf(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * x);
    let poly = -x * x - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let erfc = t * poly.exp();
    if z >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

/// P(T ≤ t) for Student's t with `df` degrees of freedom (df may be fractional, as Welch's
/// is; infinite gives the normal distribution).
pub fn t_cdf(t: f64, df: f64) -> f64 {
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if !df.is_finite() || df > 1e7 {
        return normal_cdf(t);
    }
    let x = df / (df + t * t);
    let tail = 0.5 * beta_inc(0.5 * df, 0.5, x);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// The p-quantile of Student's t with `df` degrees of freedom (bisection on [`t_cdf`] to
/// 10⁻¹⁰; NaN for p outside (0, 1) or df ≤ 0).
pub fn t_quantile(p: f64, df: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if p < 0.5 {
        return -t_quantile(1.0 - p, df);
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while t_cdf(hi, df) < p {
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    while hi - lo > 1e-10 * hi.max(1.0) {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A weighted straight-line fit y = a + b·x.
#[derive(Clone, Debug, Serialize)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    /// Covariance of (a, b) from the weights alone (the points' own errors).
    pub cov: [[f64; 2]; 2],
    pub chi2: f64,
    pub dof: usize,
    /// max(1, √(χ²/dof)): the factor the errors are inflated by when the points scatter more
    /// than their own errors say.
    pub inflation: f64,
}

impl LineFit {
    /// The fitted value at `x` and its standard error (inflated).
    pub fn predict(&self, x: f64) -> (f64, f64) {
        let v = self.cov[0][0] + 2.0 * x * self.cov[0][1] + x * x * self.cov[1][1];
        (
            self.intercept + self.slope * x,
            self.inflation * v.max(0.0).sqrt(),
        )
    }
    /// The slope's standard error (inflated).
    pub fn slope_se(&self) -> f64 {
        self.inflation * self.cov[1][1].max(0.0).sqrt()
    }
}

/// Weighted least squares of y on x with weights 1/σ², the errors inflated by
/// max(1, √(χ²/dof)) (the PDG's scale factor): when the points scatter about the line more
/// than their errors allow, the scatter is the measure of their error.
///
/// ```text
/// S = Σ w, Sx = Σ w x, Sxx = Σ w x², Sy = Σ w y, Sxy = Σ w x y,  Δ = S Sxx − Sx²
/// b = (S Sxy − Sx Sy)/Δ,  a = (Sxx Sy − Sx Sxy)/Δ
/// var a = Sxx/Δ,  var b = S/Δ,  cov(a, b) = −Sx/Δ;   χ² = Σ w (y − a − b x)²,  dof = n − 2
/// ```
/// (Numerical Recipes, 3rd ed., §15.2.) `None` with fewer than 3 points or a zero error.
pub fn line_fit(x: &[f64], y: &[f64], sigma: &[f64]) -> Option<LineFit> {
    let n = x.len();
    if n < 3 || y.len() != n || sigma.len() != n || sigma.iter().any(|s| s.is_nan() || *s <= 0.0) {
        return None;
    }
    let (mut s, mut sx, mut sxx, mut sy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let w = 1.0 / (sigma[i] * sigma[i]);
        s += w;
        sx += w * x[i];
        sxx += w * x[i] * x[i];
        sy += w * y[i];
        sxy += w * x[i] * y[i];
    }
    let d = s * sxx - sx * sx;
    if d.is_nan() || d <= 0.0 {
        return None;
    }
    let b = (s * sxy - sx * sy) / d;
    let a = (sxx * sy - sx * sxy) / d;
    let chi2: f64 = (0..n)
        .map(|i| ((y[i] - a - b * x[i]) / sigma[i]).powi(2))
        .sum();
    let dof = n - 2;
    Some(LineFit {
        intercept: a,
        slope: b,
        cov: [[sxx / d, -sx / d], [-sx / d, s / d]],
        chi2,
        dof,
        inflation: (chi2 / dof as f64).sqrt().max(1.0),
    })
}

/// The standard error of `stat` over one pile's correlated series `xs`, by a moving-block
/// bootstrap: `replicates` series of ⌈n/b⌉ blocks of `b` consecutive values drawn with
/// replacement (b = ⌈2τ⌉, at least 1, τ the series' integrated autocorrelation time), seeded
/// with `seed` so the same data give the same error on every machine (Künsch 1989; Lahiri,
/// "Resampling Methods for Dependent Data", 2003, §2.5). A within-pile error: it says how
/// well this pile's own taps fix the statistic, not how piles differ.
pub fn block_bootstrap_se(
    xs: &[f64],
    replicates: usize,
    seed: u64,
    stat: impl Fn(&[f64]) -> f64,
) -> f64 {
    let n = xs.len();
    if n < 2 || replicates < 2 {
        return f64::NAN;
    }
    let tau = crate::measure::autocorrelation_time(xs);
    let b = ((2.0 * tau).ceil() as usize).clamp(1, n);
    let starts = n - b + 1;
    let mut rng = Pcg32::new(seed, 54);
    let mut values = Vec::with_capacity(replicates);
    let mut sample = Vec::with_capacity(n + b);
    for _ in 0..replicates {
        sample.clear();
        while sample.len() < n {
            let s = ((rng.next_u32() as u64 * starts as u64) >> 32) as usize;
            sample.extend_from_slice(&xs[s..s + b]);
        }
        sample.truncate(n);
        values.push(stat(&sample));
    }
    let m = values.iter().sum::<f64>() / replicates as f64;
    (values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (replicates - 1) as f64).sqrt()
}

/// The two-sided confidence of every decision: a claim's comparison passes when its 95 %
/// interval lies on the claim's side of the threshold.
pub const CONFIDENCE: f64 = 0.95;

/// The critical margin (in standard errors) for a comparison with `df` degrees of freedom,
/// one of `m` that must all hold (`m` = 1) or of which one failing decides (Bonferroni: the
/// 1 − α/(2m) quantile), at [`CONFIDENCE`].
pub fn critical(df: f64, m: usize) -> f64 {
    let alpha = 1.0 - CONFIDENCE;
    t_quantile(1.0 - alpha / (2.0 * m.max(1) as f64), df)
}

/// The smallest number of piles K (2 ≤ K ≤ `max`) at which an effect `delta` (distance from
/// the threshold, as measured) would be decided at [`CONFIDENCE`], one pile's value having
/// the standard deviation `pile_sd`: the smallest K with |δ|·√K/σ ≥ t(K − 1). `None` when
/// even `max` piles would not, or when δ or σ is not a number.
pub fn piles_needed(delta: f64, pile_sd: f64, max: usize) -> Option<usize> {
    if !(delta.is_finite() && pile_sd.is_finite() && pile_sd > 0.0) || delta == 0.0 {
        return None;
    }
    (2..=max).find(|&k| delta.abs() * (k as f64).sqrt() / pile_sd >= critical(k as f64 - 1.0, 1))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A standard normal deviate (Box–Muller on two PCG32 draws).
    pub(crate) fn normal(rng: &mut Pcg32) -> f64 {
        let u1 = (rng.next_u32() as f64 + 1.0) / 4_294_967_297.0;
        let u2 = rng.next_u32() as f64 / 4_294_967_296.0;
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// One pile: `n` taps of a stationary AR(1) series x_t = a·x_{t−1} + e_t of standard
    /// deviation `sigma` about the pile's own level `mu + offset`.
    pub(crate) fn ar1_pile(
        rng: &mut Pcg32,
        mu: f64,
        offset: f64,
        a: f64,
        sigma: f64,
        n: usize,
    ) -> Vec<f64> {
        let innov = sigma * (1.0 - a * a).sqrt();
        let mut x = sigma * normal(rng);
        (0..n)
            .map(|_| {
                let v = mu + offset + x;
                x = a * x + innov * normal(rng);
                v
            })
            .collect()
    }

    #[test]
    fn t_quantiles_match_the_table() {
        for (df, want) in [
            (1.0, 12.706),
            (2.0, 4.303),
            (3.0, 3.182),
            (5.0, 2.571),
            (10.0, 2.228),
            (30.0, 2.042),
            (120.0, 1.980),
        ] {
            let q = t_quantile(0.975, df);
            assert!((q - want).abs() < 1e-3, "df {df}: {q}");
        }
        assert!((t_quantile(0.975, f64::INFINITY) - 1.960).abs() < 1e-3);
        assert!((t_quantile(0.995, 4.0) - 4.604).abs() < 1e-3);
        assert!((t_cdf(0.0, 3.0) - 0.5).abs() < 1e-12);
        assert!((t_cdf(-2.0, 7.0) + t_cdf(2.0, 7.0) - 1.0).abs() < 1e-12);
        assert!(t_quantile(1.0, 3.0).is_nan() && t_quantile(0.9, 0.0).is_nan());
    }

    /// The machinery's contract, on synthetic ensembles with a known mean: K = 6 piles, each
    /// an AR(1) series (τ ≈ 9.5 taps) of 30 taps about its own level, the levels spread by a
    /// pile offset twice the taps' own spread. The between-pile 95 % interval covers the true
    /// mean in ≥ 90 % of 2000 ensembles; the interval from the within-pile, τ-corrected SEM
    /// (the one the old summary decided with) covers it far less often — so a test built on
    /// it would pass claims it should not.
    #[test]
    fn between_pile_intervals_cover_and_within_pile_ones_do_not() {
        let mut rng = Pcg32::new(34, 1);
        let (mu, trials, k) = (0.8, 2000, 6);
        let (mut between_hits, mut within_hits) = (0, 0);
        for _ in 0..trials {
            let mut means = Vec::new();
            let mut sems = Vec::new();
            for _ in 0..k {
                let offset = 0.01 * normal(&mut rng);
                let xs = ar1_pile(&mut rng, mu, offset, 0.9, 0.005, 30);
                let s = crate::measure::stats(&xs);
                means.push(s.mean);
                sems.push(s.sem_corr);
            }
            let e = across_piles(&means, &sems);
            assert_eq!(e.source, ErrorSource::BetweenPiles { piles: k });
            let (lo, hi) = e.interval(0.95);
            between_hits += usize::from(lo <= mu && mu <= hi);
            let h = 1.96 * e.within;
            within_hits += usize::from(e.value - h <= mu && mu <= e.value + h);
        }
        let cover = |h: usize| h as f64 / trials as f64;
        eprintln!(
            "coverage of 95 % intervals: between piles {:.3}, within-pile SEM {:.3}",
            cover(between_hits),
            cover(within_hits)
        );
        assert!(
            cover(between_hits) >= 0.90,
            "between-pile coverage {}",
            cover(between_hits)
        );
        assert!(
            cover(between_hits) <= 0.98,
            "between-pile coverage {}",
            cover(between_hits)
        );
        assert!(
            cover(within_hits) < 0.60,
            "within-pile coverage {}",
            cover(within_hits)
        );
    }

    /// With no pile offset and independent taps, both intervals cover: the test above fails
    /// the within-pile SEM for the right reason (the piles differ), not by construction.
    #[test]
    fn without_pile_offsets_the_within_pile_error_covers_too() {
        let mut rng = Pcg32::new(35, 1);
        let (mu, trials) = (0.8, 1000);
        let mut within_hits = 0;
        for _ in 0..trials {
            let piles: Vec<Vec<f64>> = (0..4)
                .map(|_| ar1_pile(&mut rng, mu, 0.0, 0.0, 0.005, 30))
                .collect();
            let stats: Vec<_> = piles.iter().map(|p| crate::measure::stats(p)).collect();
            let e = across_piles(
                &stats.iter().map(|s| s.mean).collect::<Vec<_>>(),
                &stats.iter().map(|s| s.sem_corr).collect::<Vec<_>>(),
            );
            let h = 1.96 * e.within;
            within_hits += usize::from(e.value - h <= mu && mu <= e.value + h);
        }
        assert!(within_hits as f64 / trials as f64 >= 0.88, "{within_hits}");
    }

    /// A difference of two shapes' ensembles (Welch) covers the true difference.
    #[test]
    fn welch_differences_cover() {
        let mut rng = Pcg32::new(36, 1);
        let trials = 1000;
        let mut hits = 0;
        for _ in 0..trials {
            let ens = |rng: &mut Pcg32, mu: f64, spread: f64, k: usize| {
                let m: Vec<f64> = (0..k)
                    .map(|_| {
                        let offset = spread * normal(rng);
                        crate::measure::stats(&ar1_pile(rng, mu, offset, 0.8, 0.004, 30)).mean
                    })
                    .collect();
                across_piles(&m, &vec![0.001; k])
            };
            let a = ens(&mut rng, 0.80, 0.01, 4);
            let b = ens(&mut rng, 0.77, 0.003, 7);
            let d = difference(&a, &b);
            let (lo, hi) = d.interval(0.95);
            hits += usize::from(lo <= 0.03 && 0.03 <= hi);
        }
        assert!(hits as f64 / trials as f64 >= 0.92, "{hits}");
    }

    /// The inflated line fit: points with extra scatter beyond their stated errors (as one
    /// pile per shape has) — the slope's interval still covers, the uninflated one does not.
    #[test]
    fn an_inflated_line_fit_covers_the_slope() {
        let mut rng = Pcg32::new(37, 1);
        let x: Vec<f64> = (5..=20).map(f64::from).collect();
        let (trials, mut hits, mut raw_hits) = (1000, 0, 0);
        for _ in 0..trials {
            let y: Vec<f64> = x
                .iter()
                .map(|&n| 0.75 + 0.0015 * n + 0.004 * normal(&mut rng))
                .collect();
            let f = line_fit(&x, &y, &vec![0.001; x.len()]).unwrap();
            let c = t_quantile(0.975, f.dof as f64);
            hits += usize::from((f.slope - 0.0015).abs() <= c * f.slope_se());
            raw_hits += usize::from((f.slope - 0.0015).abs() <= c * f.slope_se() / f.inflation);
        }
        assert!(hits as f64 / trials as f64 >= 0.90, "{hits}");
        assert!((raw_hits as f64 / trials as f64) < 0.6, "{raw_hits}");
        // An exact line: χ² = 0, no inflation below 1.
        let y: Vec<f64> = x.iter().map(|&n| 1.0 + 2.0 * n).collect();
        let f = line_fit(&x, &y, &vec![0.1; x.len()]).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-12 && f.inflation == 1.0);
        assert!(line_fit(&x[..2], &y[..2], &[0.1, 0.1]).is_none());
    }

    /// The block bootstrap's error of a correlated pile's std is of the size of the spread of
    /// that std over independent piles (within a factor of 1.5), and the same data give the
    /// same error.
    #[test]
    fn the_block_bootstrap_sees_the_correlation() {
        let mut rng = Pcg32::new(38, 1);
        let std = |xs: &[f64]| crate::measure::stats(xs).std;
        let stds: Vec<f64> = (0..400)
            .map(|_| std(&ar1_pile(&mut rng, 0.8, 0.0, 0.7, 0.005, 200)))
            .collect();
        let truth = crate::measure::stats(&stds).std;
        let xs = ar1_pile(&mut rng, 0.8, 0.0, 0.7, 0.005, 200);
        let se = block_bootstrap_se(&xs, 500, 7, std);
        assert!(
            se > truth / 1.5 && se < truth * 1.5,
            "bootstrap {se}, spread {truth}"
        );
        assert_eq!(se, block_bootstrap_se(&xs, 500, 7, std), "seeded");
        assert!(block_bootstrap_se(&xs[..1], 500, 7, std).is_nan());
    }

    #[test]
    fn piles_needed_grows_as_the_effect_shrinks() {
        // δ = σ: t(K−1)/√K ≤ 1 first at K = 7 (t₆ = 2.447, √7 = 2.646).
        assert_eq!(piles_needed(1.0, 1.0, 1000), Some(7));
        assert_eq!(piles_needed(-1.0, 1.0, 1000), Some(7));
        assert!(piles_needed(0.5, 1.0, 1000).unwrap() > 7);
        // δ = 10σ: 10·√2 = 14.1 ≥ t₁ = 12.706 already at K = 2.
        assert_eq!(piles_needed(10.0, 1.0, 1000), Some(2));
        assert_eq!(piles_needed(0.001, 1.0, 1000), None);
        assert_eq!(piles_needed(0.0, 1.0, 1000), None);
        assert_eq!(piles_needed(1.0, f64::NAN, 1000), None);
    }

    #[test]
    fn one_pile_gives_a_within_pile_estimate_that_does_not_decide() {
        let e = across_piles(&[0.8], &[0.002]);
        assert_eq!(e.source, ErrorSource::WithinPile);
        assert!(!e.source.decides() && e.se == 0.002 && e.pile_sd.is_nan());
        let b = across_piles(&[0.8, 0.81, 0.79, 0.805], &[0.002; 4]);
        let d = difference(&b, &e);
        assert_eq!(
            d.source,
            ErrorSource::WithinPile,
            "a difference with one pile's value"
        );
        let d = difference(&b, &b);
        assert!(d.source.decides() && d.df > 2.9 && d.df <= 6.0, "{d:?}");
        // Three piles' spread is measured but does not decide (K ≥ 4).
        let three = across_piles(&[0.8, 0.81, 0.79], &[0.002; 3]);
        assert!(three.pile_sd.is_finite() && !three.source.decides());
    }
}
