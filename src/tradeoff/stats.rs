//! Confidence intervals for an ensemble of independent piles.
//!
//! Taps of one pile are correlated (a tap rearranges only part of the pile, so φ remembers the
//! previous taps); piles prepared from different seeds are independent. So every interval here
//! treats the pile, not the tap, as the sample: a pile's mean over its measured taps is one
//! independent value, and K piles give a Student-t interval with K − 1 degrees of freedom. This
//! is the batch-means method with one batch per pile; it needs no estimate of the
//! autocorrelation time, and it stays valid whatever the correlation within a pile.
//! Differences against the reference are paired by pile (pile k of every cell starts from the
//! same seed), which is valid whether or not the two piles' taps are correlated.
//! The fluctuation Δφ (the standard deviation of φ over taps, the paper's Fig. 5) is pooled
//! over every measured tap of every pile, with a delete-one-pile jackknife interval.
#![allow(clippy::float_arithmetic)]

use serde::{Deserialize, Serialize};

/// Serde for an f64 that may be NaN: JSON has no NaN, so a non-finite value is written as
/// `null` and `null` is read back as NaN (`#[serde(with = "nan_null")]`).
pub mod nan_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// A value with the half-width of its 95 % confidence interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// NaN when there are no samples.
    #[serde(with = "nan_null")]
    pub mean: f64,
    /// Half-width of the 95 % interval (NaN when there are fewer than two samples).
    #[serde(with = "nan_null")]
    pub half: f64,
    /// Independent samples (piles) behind it.
    pub n: usize,
}

impl Interval {
    /// No samples: mean and half-width unknown.
    pub fn undetermined() -> Interval {
        Interval {
            mean: f64::NAN,
            half: f64::NAN,
            n: 0,
        }
    }
    pub fn lo(&self) -> f64 {
        self.mean - self.half
    }
    pub fn hi(&self) -> f64 {
        self.mean + self.half
    }
    /// The largest |value| the interval allows: |mean| + half (NaN if undetermined).
    pub fn abs_upper(&self) -> f64 {
        self.mean.abs() + self.half
    }
    /// Both the mean and the half-width are known.
    pub fn is_determined(&self) -> bool {
        self.mean.is_finite() && self.half.is_finite()
    }
    /// The interval excludes zero.
    pub fn excludes_zero(&self) -> bool {
        self.lo() > 0.0 || self.hi() < 0.0
    }
}

/// The two-sided 95 % quantile of Student's t with `df` degrees of freedom (t₀.₉₇₅): exact to
/// three decimals from the table for df ≤ 30, the Cornish–Fisher expansion beyond (error
/// < 10⁻³ there).
pub fn t975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => {
            let z = 1.959_963_984_540_054_f64;
            let n = df as f64;
            let (z3, z5) = (z.powi(3), z.powi(5));
            z + (z3 + z) / (4.0 * n) + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
        }
    }
}

/// Mean and sample standard deviation.
fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (m, f64::NAN);
    }
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    (m, v.sqrt())
}

/// The 95 % t-interval of the mean of independent samples.
pub fn mean_interval(xs: &[f64]) -> Interval {
    let (m, s) = mean_std(xs);
    let n = xs.len();
    Interval {
        mean: m,
        half: if n >= 2 {
            t975(n - 1) * s / (n as f64).sqrt()
        } else {
            f64::NAN
        },
        n,
    }
}

/// The mean of each pile's values (piles with no values are left out).
pub fn pile_means(piles: &[Vec<f64>]) -> Vec<Option<f64>> {
    piles
        .iter()
        .map(|p| (!p.is_empty()).then(|| p.iter().sum::<f64>() / p.len() as f64))
        .collect()
}

/// Ensemble mean over piles: the t-interval of the pile means.
pub fn ensemble_mean(piles: &[Vec<f64>]) -> Interval {
    let means: Vec<f64> = pile_means(piles).into_iter().flatten().collect();
    mean_interval(&means)
}

/// Mean of `a − b`, paired by pile: the t-interval of the per-pile differences of pile means
/// (a pile is used only if both have values).
pub fn paired_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> Interval {
    let d: Vec<f64> = pile_means(a)
        .into_iter()
        .zip(pile_means(b))
        .filter_map(|(x, y)| Some(x? - y?))
        .collect();
    mean_interval(&d)
}

/// Mean of `a − b` unpaired: the difference of the ensemble means with Welch's interval
/// (Satterthwaite's degrees of freedom, rounded down). Shown beside the paired interval to say
/// what pairing by pile buys: nothing once the piles have forgotten their common start.
pub fn unpaired_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> Interval {
    let ma: Vec<f64> = pile_means(a).into_iter().flatten().collect();
    let mb: Vec<f64> = pile_means(b).into_iter().flatten().collect();
    let ((xa, sa), (xb, sb)) = (mean_std(&ma), mean_std(&mb));
    let (na, nb) = (ma.len(), mb.len());
    let n = na.min(nb);
    if na < 2 || nb < 2 {
        return Interval {
            mean: xa - xb,
            half: f64::NAN,
            n,
        };
    }
    let (va, vb) = (sa * sa / na as f64, sb * sb / nb as f64);
    let df = if va + vb > 0.0 {
        (va + vb).powi(2) / (va * va / (na - 1) as f64 + vb * vb / (nb - 1) as f64)
    } else {
        (na + nb - 2) as f64
    };
    Interval {
        mean: xa - xb,
        half: t975((df.floor() as usize).max(1)) * (va + vb).sqrt(),
        n,
    }
}

/// Drift within each pile's values: the mean of the second half minus that of the first half
/// (the middle value of an odd count left out), as a t-interval over the piles with at least
/// two values. An interval containing 0 says the window is stationary at this resolution.
pub fn half_drift(piles: &[Vec<f64>]) -> Interval {
    let avg = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let d: Vec<f64> = piles
        .iter()
        .filter(|p| p.len() >= 2)
        .map(|p| {
            let h = p.len() / 2;
            avg(&p[p.len() - h..]) - avg(&p[..h])
        })
        .collect();
    mean_interval(&d)
}

/// How much further from the reference a cell is than a baseline, paired by pile:
/// the interval of |e_c| − |e_b| estimated pile by pile as s_c (c_k − r_k) − s_b (b_k − r_k),
/// where c_k, b_k, r_k are pile k's means in the cell, the baseline and the reference and
/// s_c, s_b the signs of the cell's and the baseline's ensemble errors (+1 for 0). Piles
/// missing from any of the three are left out.
pub fn paired_excess(
    c: &[Vec<f64>],
    b: &[Vec<f64>],
    r: &[Vec<f64>],
    sign_c: f64,
    sign_b: f64,
) -> Interval {
    let sign = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
    let (sc, sb) = (sign(sign_c), sign(sign_b));
    let d: Vec<f64> = pile_means(c)
        .into_iter()
        .zip(pile_means(b))
        .zip(pile_means(r))
        .filter_map(|((x, y), z)| {
            let (x, y, z) = (x?, y?, z?);
            Some(sc * (x - z) - sb * (y - z))
        })
        .collect();
    mean_interval(&d)
}

/// Standard deviation over all values of all piles, with a delete-one-pile jackknife 95 %
/// interval (t with K − 1 degrees of freedom, K = piles with values).
pub fn pooled_std(piles: &[Vec<f64>]) -> Interval {
    let used: Vec<&Vec<f64>> = piles.iter().filter(|p| !p.is_empty()).collect();
    let all: Vec<f64> = used.iter().flat_map(|p| p.iter().copied()).collect();
    let (_, s) = mean_std(&all);
    let k = used.len();
    if k < 2 {
        return Interval {
            mean: s,
            half: f64::NAN,
            n: k,
        };
    }
    let loo: Vec<f64> = (0..k)
        .map(|i| {
            let rest: Vec<f64> = used
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .flat_map(|(_, p)| p.iter().copied())
                .collect();
            mean_std(&rest).1
        })
        .collect();
    let (lm, _) = mean_std(&loo);
    let var = (k - 1) as f64 / k as f64 * loo.iter().map(|x| (x - lm) * (x - lm)).sum::<f64>();
    Interval {
        mean: s,
        half: t975(k - 1) * var.sqrt(),
        n: k,
    }
}

/// A standard normal deviate (Box–Muller on two PCG32 draws).
pub fn normal(rng: &mut crate::rng::Pcg32) -> f64 {
    let u = (f64::from(rng.next_u32()) + 0.5) / 4_294_967_296.0;
    let v = f64::from(rng.next_u32()) / 4_294_967_296.0;
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// The two-sample z of a cell compared between two engines: the difference of the means over
/// independent seeds divided by the combined standard error, (x̄_b − x̄_a) / √(s_a²/n_a +
/// s_b²/n_b), each s the sample standard deviation over that engine's seeds (Welch's form;
/// with n_a = n_b it equals the pooled two-sample t). NaN with fewer than two seeds on a side.
pub fn two_sample_z(a: &[f64], b: &[f64]) -> f64 {
    let ((ma, sa), (mb, sb)) = (mean_std(a), mean_std(b));
    (mb - ma) / (sa * sa / a.len() as f64 + sb * sb / b.len() as f64).sqrt()
}

/// The null distribution of a comparison of many cells, each scored by [`two_sample_z`]: per
/// simulated comparison, Σz² over the cells and the number of cells with |z| > 2. Both
/// sorted, so quantiles and tail fractions are read off directly.
///
/// Why it is needed: with each standard error estimated from a few seeds, z is not normal.
/// With 3 seeds per engine and equal spreads, z is Student's t with 4 degrees of freedom, so
/// E z² = 2 (not 1) and P(|z| > 2) = 0.116 (not 0.046): Σz² over 25 cells has median ≈ 42,
/// not 25 ± 7. A yardstick must come from the statistic as it is computed.
#[derive(Clone, Debug, PartialEq)]
pub struct ZNull {
    pub sum_z2: Vec<f64>,
    pub beyond: Vec<usize>,
}

impl ZNull {
    fn from_draws(mut sum_z2: Vec<f64>, mut beyond: Vec<usize>) -> ZNull {
        sum_z2.sort_by(f64::total_cmp);
        beyond.sort_unstable();
        ZNull { sum_z2, beyond }
    }

    /// The q-quantile of Σz² (nearest rank).
    pub fn sum_quantile(&self, q: f64) -> f64 {
        let n = self.sum_z2.len();
        if n == 0 {
            return f64::NAN;
        }
        let i = ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
        self.sum_z2[i]
    }

    /// The fraction of null draws with Σz² at least `observed`: the comparison's p-value.
    pub fn p_sum(&self, observed: f64) -> f64 {
        let below = self.sum_z2.partition_point(|&x| x < observed);
        (self.sum_z2.len() - below) as f64 / self.sum_z2.len().max(1) as f64
    }

    /// The mean number of cells beyond 2 under the null.
    pub fn mean_beyond(&self) -> f64 {
        self.beyond.iter().sum::<usize>() as f64 / self.beyond.len().max(1) as f64
    }

    /// The fraction of null draws with at least `observed` cells beyond 2.
    pub fn p_beyond(&self, observed: usize) -> f64 {
        let below = self.beyond.partition_point(|&x| x < observed);
        (self.beyond.len() - below) as f64 / self.beyond.len().max(1) as f64
    }
}

/// Monte-Carlo null of a comparison of cells with (n_a, n_b) seeds each, under "the engines
/// agree": in every cell both engines' seed values come from one normal law. z is then free of
/// the cell's mean and spread, so only the seed counts matter. `trials` comparisons, from a
/// fixed PCG32 seed (the same null every time).
pub fn z_null_normal(sizes: &[(usize, usize)], trials: usize, seed: u64) -> ZNull {
    let mut rng = crate::rng::Pcg32::new(seed, 0x5eed);
    let (mut sums, mut beyond) = (Vec::with_capacity(trials), Vec::with_capacity(trials));
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..trials {
        let (mut s, mut k) = (0.0, 0);
        for &(na, nb) in sizes {
            a.clear();
            b.clear();
            a.extend((0..na).map(|_| normal(&mut rng)));
            b.extend((0..nb).map(|_| normal(&mut rng)));
            let z = two_sample_z(&a, &b);
            s += z * z;
            k += usize::from(z.abs() > 2.0);
        }
        sums.push(s);
        beyond.push(k);
    }
    ZNull::from_draws(sums, beyond)
}

/// Permutation null of the same comparison: in every cell the two engines' seed values pooled
/// and split again at random into groups of the original sizes (exact under "the engines'
/// seed values are exchangeable", with no assumption of normality; with 3 + 3 seeds a cell has
/// 20 splits). `cells`: per cell, (engine a's values, engine b's values).
pub fn z_null_permutation(cells: &[(Vec<f64>, Vec<f64>)], trials: usize, seed: u64) -> ZNull {
    let mut rng = crate::rng::Pcg32::new(seed, 0x9e3);
    let (mut sums, mut beyond) = (Vec::with_capacity(trials), Vec::with_capacity(trials));
    let mut pool = Vec::new();
    for _ in 0..trials {
        let (mut s, mut k) = (0.0, 0);
        for (a, b) in cells {
            pool.clear();
            pool.extend(a.iter().chain(b).copied());
            // Fisher–Yates: the first a.len() values after the shuffle are engine a's.
            for i in (1..pool.len()).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                pool.swap(i, j);
            }
            let z = two_sample_z(&pool[..a.len()], &pool[a.len()..]);
            s += z * z;
            k += usize::from(z.abs() > 2.0);
        }
        sums.push(s);
        beyond.push(k);
    }
    ZNull::from_draws(sums, beyond)
}

/// The smallest difference a cell's comparison detects, in units of the seed-to-seed standard
/// deviation σ (taken equal in both engines): the shift δ/σ at which |z| exceeds the null's
/// two-sided critical value at level `alpha` with probability `power`, with (n_a, n_b) seeds.
/// Monte Carlo (`trials` draws, fixed seed; the same normal draws at every shift, so the power
/// curve is smooth in it) and bisection. With 3 + 3 seeds, 5 % and 80 % it is ≈ 3.2:
/// the critical value is Student t₄'s 2.78, not 1.96.
pub fn detectable_shift(n_a: usize, n_b: usize, alpha: f64, power: f64, trials: usize) -> f64 {
    let mut rng = crate::rng::Pcg32::new(0xde7ec7, 1);
    let draws: Vec<(Vec<f64>, Vec<f64>)> = (0..trials)
        .map(|_| {
            (
                (0..n_a).map(|_| normal(&mut rng)).collect(),
                (0..n_b).map(|_| normal(&mut rng)).collect(),
            )
        })
        .collect();
    let mut null: Vec<f64> = draws
        .iter()
        .map(|(a, b)| two_sample_z(a, b).abs())
        .collect();
    null.sort_by(f64::total_cmp);
    let crit = null[(((1.0 - alpha) * trials as f64).ceil() as usize).clamp(1, trials) - 1];
    let power_at = |delta: f64| {
        draws
            .iter()
            .filter(|(a, b)| {
                let b: Vec<f64> = b.iter().map(|x| x + delta).collect();
                two_sample_z(a, &b).abs() > crit
            })
            .count() as f64
            / trials as f64
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while power_at(hi) < power {
        hi *= 2.0;
        if hi > 1e3 {
            return f64::INFINITY;
        }
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if power_at(mid) < power {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// One-sided z quantile of 80 % power (Φ⁻¹(0.8)).
const Z_POWER_80: f64 = 0.841_621_233_572_914_3;

/// The smallest true difference a paired interval over `k` piles resolves (excludes 0 at 95 %)
/// with 80 % power, when the per-pile differences have standard deviation `sd`:
/// (t₀.₉₇₅(k − 1) + z₀.₈) · sd / √k (the normal approximation for the power quantile; NaN
/// for k < 2 or an unknown sd).
pub fn detectable_difference(sd: f64, k: usize) -> f64 {
    if k < 2 || !sd.is_finite() {
        return f64::NAN;
    }
    (t975(k - 1) + Z_POWER_80) * sd / (k as f64).sqrt()
}

/// The per-pile standard deviation behind a t-interval over its `n` piles (half · √n / t).
pub fn pile_sd(i: &Interval) -> f64 {
    if i.n < 2 || !i.half.is_finite() {
        return f64::NAN;
    }
    i.half * (i.n as f64).sqrt() / t975(i.n - 1)
}

/// The fewest piles (2 to `max`) whose paired interval would resolve a true difference `d`
/// with 80 % power, per-pile differences of standard deviation `sd`
/// ([`detectable_difference`] ≤ |d|); `None` if more than `max` would be needed (or d = 0).
pub fn piles_to_resolve(sd: f64, d: f64, max: usize) -> Option<usize> {
    if !sd.is_finite() || !d.is_finite() || d == 0.0 {
        return None;
    }
    (2..=max).find(|&k| detectable_difference(sd, k) <= d.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Pcg32;

    /// K independent AR(1) series x_{t+1} = μ + a (x_t − μ) + σ ξ, each started in its
    /// stationary law, M values each: one ensemble like a cell's piles at one Γ.
    fn ensemble(rng: &mut Pcg32, k: usize, m: usize, mu: f64, a: f64) -> Vec<Vec<f64>> {
        let sigma = 0.01;
        let stationary = sigma / (1.0 - a * a).sqrt();
        (0..k)
            .map(|_| {
                let mut x = mu + stationary * normal(rng);
                (0..m)
                    .map(|_| {
                        let out = x;
                        x = mu + a * (x - mu) + sigma * normal(rng);
                        out
                    })
                    .collect()
            })
            .collect()
    }

    /// The power arithmetic: with sd 1 and 12 piles a difference of (2.201 + 0.842) / √12 =
    /// 0.878 is the smallest resolved; halving it takes about 4× the piles (the t quantile
    /// shrinks a little too); the sd is backed out of an interval exactly; no piles resolve 0.
    #[test]
    fn the_piles_needed_follow_the_detectable_difference() {
        let d12 = detectable_difference(1.0, 12);
        assert!(
            (d12 - (2.201 + 0.8416) / 12f64.sqrt()).abs() < 1e-3,
            "{d12}"
        );
        assert_eq!(piles_to_resolve(1.0, d12, 1000), Some(12));
        assert_eq!(piles_to_resolve(1.0, d12 * 0.999, 1000), Some(13));
        let k = piles_to_resolve(1.0, d12 / 2.0, 1000).unwrap();
        assert!((42..=46).contains(&k), "{k}");
        assert_eq!(piles_to_resolve(1.0, 0.0, 1000), None);
        assert_eq!(piles_to_resolve(1.0, 0.01, 1000), None);
        let xs: Vec<f64> = (0..12).map(|i| f64::from(i) * 0.1).collect();
        let i = mean_interval(&xs);
        let (_, s) = mean_std(&xs);
        assert!((pile_sd(&i) - s).abs() < 1e-12);
        assert!(detectable_difference(1.0, 1).is_nan());
    }

    #[test]
    fn t_quantiles_match_the_tables() {
        assert_eq!(t975(7), 2.365);
        assert!((t975(31) - 2.040).abs() < 1e-3, "{}", t975(31));
        assert!((t975(60) - 2.000).abs() < 1e-3, "{}", t975(60));
        assert!((t975(120) - 1.980).abs() < 1e-3, "{}", t975(120));
    }

    /// The interval covers the true mean of strongly correlated taps (AR(1) with a = 0.8:
    /// integrated autocorrelation time τ = (1 + a) / (2 (1 − a)) = 4.5 taps) at its stated
    /// rate: of 400 intervals at 95 %, at least 90 % contain μ. The plain std/√n of all taps
    /// pooled, which ignores the correlation, covers far less often — so the check can fail.
    #[test]
    fn intervals_cover_the_true_mean_of_correlated_taps() {
        let mut rng = Pcg32::new(2026, 7);
        let (mu, trials) = (0.75, 400);
        let (mut covered, mut naive) = (0, 0);
        for _ in 0..trials {
            let e = ensemble(&mut rng, 8, 12, mu, 0.8);
            let ci = ensemble_mean(&e);
            covered += usize::from(ci.lo() <= mu && mu <= ci.hi());
            let all: Vec<f64> = e.iter().flatten().copied().collect();
            let (m, s) = mean_std(&all);
            let h = 1.96 * s / (all.len() as f64).sqrt();
            naive += usize::from(m - h <= mu && mu <= m + h);
        }
        let (rate, naive_rate) = (covered as f64 / trials as f64, naive as f64 / trials as f64);
        println!("coverage {rate:.3}, naive std/√n {naive_rate:.3}");
        assert!(rate >= 0.90, "coverage {rate}");
        assert!(naive_rate < 0.85, "naive coverage {naive_rate}");
    }

    /// Paired differences cover the true shift, and pairing removes what two cells' piles
    /// share: with a per-pile offset common to both (pile k of every cell starts from the
    /// same seed), the paired interval is narrower than the unpaired one and detects a shift
    /// that the unpaired one mostly misses.
    #[test]
    fn paired_differences_cover_the_true_shift_and_remove_the_shared_part() {
        let mut rng = Pcg32::new(99, 1);
        let (trials, shift) = (400, 0.015);
        let (mut covered, mut detected, mut unpaired_detected, mut narrower) = (0, 0, 0, 0);
        for _ in 0..trials {
            let mut a = ensemble(&mut rng, 8, 12, 0.75 + shift, 0.8);
            let mut b = ensemble(&mut rng, 8, 12, 0.75, 0.8);
            for (pa, pb) in a.iter_mut().zip(&mut b) {
                let shared = 0.02 * normal(&mut rng);
                pa.iter_mut().for_each(|x| *x += shared);
                pb.iter_mut().for_each(|x| *x += shared);
            }
            let d = paired_difference(&a, &b);
            covered += usize::from(d.lo() <= shift && shift <= d.hi());
            detected += usize::from(d.excludes_zero());
            let (ia, ib) = (ensemble_mean(&a), ensemble_mean(&b));
            let unpaired = Interval {
                mean: ia.mean - ib.mean,
                half: (ia.half * ia.half + ib.half * ib.half).sqrt(),
                n: 8,
            };
            unpaired_detected += usize::from(unpaired.excludes_zero());
            narrower += usize::from(d.half < unpaired.half);
        }
        let rate = |n: usize| n as f64 / trials as f64;
        println!(
            "coverage {:.3}, detected {:.3} paired vs {:.3} unpaired, narrower {:.3}",
            rate(covered),
            rate(detected),
            rate(unpaired_detected),
            rate(narrower)
        );
        assert!(rate(covered) >= 0.90, "coverage {}", rate(covered));
        assert!(rate(narrower) >= 0.95, "narrower {}", rate(narrower));
        assert!(
            rate(detected) > 2.0 * rate(unpaired_detected),
            "paired {} unpaired {}",
            rate(detected),
            rate(unpaired_detected)
        );
    }

    /// The excess |e_c| − |e_b| is positive (and resolved) for a cell twice as far from the
    /// reference as the baseline, on either side, and contains 0 for a cell as far as it.
    #[test]
    fn paired_excess_tells_a_worse_cell_from_an_equal_one() {
        let mut rng = Pcg32::new(17, 2);
        let (mut worse, mut worse_other_side, mut equal) = (0, 0, 0);
        let trials = 200;
        for _ in 0..trials {
            let r = ensemble(&mut rng, 12, 3, 0.75, 0.5);
            let shift = |rng: &mut Pcg32, d: f64| -> Vec<Vec<f64>> {
                r.iter()
                    .map(|p| p.iter().map(|x| x + d + 0.004 * normal(rng)).collect())
                    .collect()
            };
            let b = shift(&mut rng, 0.02);
            let c2 = shift(&mut rng, 0.04);
            let c3 = shift(&mut rng, -0.04);
            let c1 = shift(&mut rng, 0.02);
            let e = |x: &[Vec<f64>]| paired_difference(x, &r).mean;
            worse += usize::from(paired_excess(&c2, &b, &r, e(&c2), e(&b)).lo() > 0.0);
            worse_other_side += usize::from(paired_excess(&c3, &b, &r, e(&c3), e(&b)).lo() > 0.0);
            let x = paired_excess(&c1, &b, &r, e(&c1), e(&b));
            equal += usize::from(x.lo() <= 0.0 && 0.0 <= x.hi());
        }
        let rate = |n: usize| n as f64 / trials as f64;
        println!(
            "worse detected {:.3}, on the other side {:.3}, equal covered {:.3}",
            rate(worse),
            rate(worse_other_side),
            rate(equal)
        );
        assert!(rate(worse) > 0.95 && rate(worse_other_side) > 0.95);
        assert!(rate(equal) >= 0.90, "{}", rate(equal));
    }

    /// Piles with no values (failed or not run) are left out, not counted as zeros.
    #[test]
    fn empty_piles_are_left_out() {
        let piles = vec![vec![0.7, 0.72], vec![], vec![0.74]];
        let m = ensemble_mean(&piles);
        assert_eq!(m.n, 2);
        assert!((m.mean - 0.725).abs() < 1e-12, "{m:?}");
        let d = paired_difference(&piles, &[vec![0.7], vec![0.8], vec![]]);
        assert_eq!((d.n, d.half.is_nan()), (1, true), "{d:?}");
        assert!((d.mean - 0.01).abs() < 1e-12, "{d:?}");
        let s = pooled_std(&piles);
        assert_eq!(s.n, 2);
        assert!(ensemble_mean(&[vec![], vec![]]).mean.is_nan());
        // NaN survives a JSON round trip as null.
        let json = serde_json::to_string(&d).unwrap();
        assert!(json.contains("null"), "{json}");
        let back: Interval = serde_json::from_str(&json).unwrap();
        assert!(back.half.is_nan() && back.mean == d.mean);
    }

    /// The pooled standard deviation of stationary AR(1) piles estimates the stationary σ, and
    /// its jackknife interval covers it at roughly the stated rate.
    #[test]
    fn pooled_std_estimates_the_stationary_fluctuation() {
        let mut rng = Pcg32::new(5, 3);
        let a: f64 = 0.5;
        let truth = 0.01 / (1.0 - a * a).sqrt();
        let (trials, mut covered) = (400, 0);
        for _ in 0..trials {
            let e = ensemble(&mut rng, 8, 12, 0.75, a);
            let s = pooled_std(&e);
            covered += usize::from(s.lo() <= truth && truth <= s.hi());
        }
        let rate = covered as f64 / trials as f64;
        println!("coverage {rate:.3}");
        assert!(rate >= 0.85, "coverage {rate}");
    }

    /// The calibrated null of Σz² with 3 seeds per engine is what Student t with 4 degrees of
    /// freedom gives (P(|t₄| > 2) = 0.1161, E t₄² = 2), far from the normal yardstick
    /// (25 ± 7.1, 1.2 beyond 2); with 30 seeds per engine it approaches the normal one. So the
    /// null depends on how the errors were estimated, and the check can tell.
    #[test]
    fn the_null_of_sum_z2_follows_how_the_errors_were_estimated() {
        let few = z_null_normal(&[(3, 3); 25], 20_000, 1);
        let (m, lo, hi) = (
            few.sum_quantile(0.5),
            few.sum_quantile(0.05),
            few.sum_quantile(0.95),
        );
        println!(
            "3 seeds: median {m:.1}, 5-95 % {lo:.1}-{hi:.1}, beyond {:.2}",
            few.mean_beyond()
        );
        assert!((38.0..46.0).contains(&m), "median {m}");
        assert!(
            (18.0..25.0).contains(&lo) && (85.0..120.0).contains(&hi),
            "{lo} {hi}"
        );
        assert!(
            (few.mean_beyond() - 25.0 * 0.1161).abs() < 0.1,
            "{}",
            few.mean_beyond()
        );
        let many = z_null_normal(&[(30, 30); 25], 5_000, 2);
        let m = many.sum_quantile(0.5);
        println!("30 seeds: median {m:.1}, beyond {:.2}", many.mean_beyond());
        assert!((22.0..28.0).contains(&m), "median {m}");
        assert!(many.mean_beyond() < 1.6, "{}", many.mean_beyond());
        // Tail fractions: p of the median is about one half, of the 95 % point about 5 %.
        assert!((few.p_sum(few.sum_quantile(0.5)) - 0.5).abs() < 0.01);
        assert!((few.p_sum(few.sum_quantile(0.95)) - 0.05).abs() < 0.01);
        assert_eq!(few.p_sum(f64::INFINITY), 0.0);
        assert_eq!(few.p_beyond(0), 1.0);
    }

    /// Comparisons of engines that agree (each cell: both engines' 3 seed values from one
    /// normal law of its own mean and spread) reach p < 0.05 on the calibrated null about 5 % of
    /// the time, and most of the time on the normal yardstick's "2 σ above 25"; engines that
    /// differ by 3 σ in every cell are found nearly always. The permutation null, which assumes
    /// no normal law, gives about the same median.
    #[test]
    fn the_calibrated_null_holds_its_level_and_detects_a_shift() {
        let null = z_null_normal(&[(3, 3); 25], 20_000, 3);
        let mut rng = Pcg32::new(41, 5);
        type Cells = Vec<(Vec<f64>, Vec<f64>)>;
        let comparison = |rng: &mut Pcg32, shift: f64| -> (f64, Cells) {
            let cells: Cells = (0..25)
                .map(|c| {
                    let (mu, sigma) = (0.75 + 0.004 * c as f64, 0.001 * (1 + c % 7) as f64);
                    (
                        (0..3).map(|_| mu + sigma * normal(rng)).collect(),
                        (0..3).map(|_| mu + sigma * (shift + normal(rng))).collect(),
                    )
                })
                .collect();
            let s = cells.iter().map(|(a, b)| two_sample_z(a, b).powi(2)).sum();
            (s, cells)
        };
        let trials = 400;
        let (mut calibrated, mut naive, mut detected) = (0, 0, 0);
        let mut perm_medians = Vec::new();
        for t in 0..trials {
            let (s, cells) = comparison(&mut rng, 0.0);
            calibrated += usize::from(null.p_sum(s) < 0.05);
            naive += usize::from(s > 25.0 + 2.0 * 50f64.sqrt());
            if t < 20 {
                perm_medians.push(z_null_permutation(&cells, 2_000, t as u64).sum_quantile(0.5));
            }
            let (s, _) = comparison(&mut rng, 3.0);
            detected += usize::from(null.p_sum(s) < 0.05);
        }
        let rate = |n: usize| n as f64 / trials as f64;
        perm_medians.sort_by(f64::total_cmp);
        let pm = perm_medians[perm_medians.len() / 2];
        println!(
            "false alarms: calibrated {:.3}, normal yardstick {:.3}; 3 σ found {:.3}; permutation median {pm:.1}",
            rate(calibrated),
            rate(naive),
            rate(detected)
        );
        assert!(rate(calibrated) <= 0.08, "{}", rate(calibrated));
        assert!(rate(naive) > 0.4, "{}", rate(naive));
        assert!(rate(detected) > 0.95, "{}", rate(detected));
        assert!((30.0..50.0).contains(&pm), "{pm}");
    }

    /// The smallest detectable shift: with many seeds, the normal answer (1.96 + 0.84) √(2/n);
    /// with 3 + 3, the critical value is t₄'s and the shift much larger.
    #[test]
    fn the_detectable_shift_grows_as_the_seeds_get_few() {
        let many = detectable_shift(30, 30, 0.05, 0.8, 20_000);
        let normal_answer = (1.96 + 0.8416) * (2.0f64 / 30.0).sqrt();
        let few = detectable_shift(3, 3, 0.05, 0.8, 20_000);
        println!("30 + 30: {many:.3} (normal {normal_answer:.3}); 3 + 3: {few:.3}");
        assert!((many / normal_answer - 1.0).abs() < 0.05, "{many}");
        assert!((2.9..3.8).contains(&few), "{few}");
        assert!(detectable_shift(9, 9, 0.05, 0.8, 20_000) < few);
    }
}
