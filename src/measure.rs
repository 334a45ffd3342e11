//! Measurement: quantities read off a world for tests, reports and figures (energy,
//! penetration; packing height and φ with the protocol issue). This is report code: it may use
//! f64, and it never mutates the world.
#![allow(clippy::float_arithmetic)]

use crate::collide::{self, Pose};
use crate::num::Scalar;
use crate::world::World;

/// Kinetic energy (translational + rotational), in f64.
pub fn kinetic_energy<S: Scalar>(w: &World<S>) -> f64 {
    let density = w.config().density.to_f64();
    let mut e = 0.0;
    for i in 0..w.body_count() {
        let s = w.shape_of(i);
        let m = s.area().to_f64() * density;
        let inertia = m * s.unit_inertia().to_f64();
        let v = w.velocities()[i].to_f64();
        let om = w.angular_velocities()[i].to_f64();
        e += 0.5 * m * (v.x * v.x + v.y * v.y) + 0.5 * inertia * om * om;
    }
    e
}

/// Potential energy −m g·x summed over the particles, in f64.
pub fn potential_energy<S: Scalar>(w: &World<S>) -> f64 {
    let density = w.config().density.to_f64();
    let g = w.config().gravity.to_f64();
    let mut e = 0.0;
    for i in 0..w.body_count() {
        let m = w.shape_of(i).area().to_f64() * density;
        let p = w.positions()[i].to_f64();
        e -= m * (g.x * p.x + g.y * p.y);
    }
    e
}

/// Penetration statistics at the current poses (a fresh narrow phase, margin zero):
/// the deepest overlap and the mean over overlapping points, counting particle pairs and
/// particle–wall contacts.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Penetration {
    pub max: f64,
    pub mean: f64,
    pub points: usize,
}

pub fn penetration<S: Scalar>(w: &World<S>) -> Penetration {
    let n = w.body_count();
    let walls = w.container().walls();
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    let mut count = 0;
    let mut add = |m: &collide::Manifold<S>| {
        for p in m.points() {
            let d = -p.separation.to_f64();
            if d > 0.0 {
                sum += d;
                max = max.max(d);
                count += 1;
            }
        }
    };
    // Brute force over pairs whose centres are close (measurement, not the hot path).
    let pos = w.positions();
    for i in 0..n {
        let (si, xi) = (w.shape_of(i), Pose::new(pos[i], w.rotations()[i]));
        for j in i + 1..n {
            let sj = w.shape_of(j);
            let reach = si.bounding_radius() + sj.bounding_radius();
            let d = pos[j] - pos[i];
            if d.max_abs() > reach {
                continue;
            }
            add(&collide::collide(
                si,
                &xi,
                sj,
                &Pose::new(pos[j], w.rotations()[j]),
                S::ZERO,
            ));
        }
        for wall in &walls {
            add(&collide::wall::collide(si, &xi, wall, S::ZERO));
        }
    }
    Penetration {
        max,
        mean: if count > 0 { sum / count as f64 } else { 0.0 },
        points: count,
    }
}

// --- packing height and packing fraction -------------------------------------------------------

/// The packing fraction of a pile, by the paper's estimator and by exact areas.
///
/// Definitions (all heights measured from the box floor):
///
/// - **packing height** `H`: the mean height of the `k` highest particle centres, with
///   `k = round(W / 2R)` (one layer's worth: 12 for the paper's box and unit particles),
///   `W` the box width and `R` the particles' bounding radius. Averaging over a layer keeps one
///   particle perched on top from moving `H`.
/// - **slab**: `H/4 ≤ y < 3H/4` across the full inner width `[0, W]` — half the packing
///   height, centred at mid-height, as in the paper.
/// - **φ (number density)**: `n · A / (W · H/2)` with `n` the number of particle centres in the
///   slab and `A` the area of one particle (the core N-gon or disk).
/// - **φ_area**: the total area of the particles clipped to the slab, divided by the slab's
///   area; a second estimator that does not count whole particles at the slab's edges.
///
/// **Thin piles**: a slab less than [`MIN_SLAB_DIAMETERS`] particle diameters high holds
/// centres of one or two rows only, and the estimator is not a bulk density (30 pentagons in
/// the paper's box, H ≈ 2.9 r, read φ = 0.97–1.31). Such a measurement is flagged `thin`; the
/// level statistics leave it out and count it (`levels.csv`'s `thin`), so no figure or
/// verdict uses it. Above that, the count's resolution is one row against the slab, ±s/(H/2)
/// for rows of height s (a perfect lattice of squares reads 1 ± 0.07 at 8 rows, ± 0.013 at
/// 40: `tests/packing_fraction.rs`); in a disordered pile it averages out over the taps.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct PackingFraction {
    pub phi: f64,
    pub phi_area: f64,
    pub height: f64,
    pub in_slab: usize,
    /// The slab (H/2) is lower than [`MIN_SLAB_DIAMETERS`] bounding diameters.
    pub thin: bool,
}

/// The lowest slab, in particle (bounding) diameters, whose φ is taken as a bulk density: 2,
/// i.e. a pile at least 8 bounding radii high (the paper's piles: ≈ 40 r).
pub const MIN_SLAB_DIAMETERS: f64 = 2.0;

/// φ and φ_area of the current pile (see [`PackingFraction`]).
pub fn packing_fraction<S: Scalar>(w: &World<S>) -> PackingFraction {
    let n = w.body_count();
    if n == 0 {
        return PackingFraction::default();
    }
    let floor = w.container().y.to_f64();
    let width = w.config().container.width.to_f64();
    let mut heights: Vec<f64> = w.positions().iter().map(|p| p.y.to_f64() - floor).collect();
    heights.sort_by(|a, b| b.total_cmp(a));
    let bound = w
        .shapes()
        .iter()
        .map(|s| s.bounding_radius().to_f64())
        .fold(0.0, f64::max);
    let k = ((width / (2.0 * bound)).round() as usize).clamp(1, n);
    // heights is sorted (descending), so this sum is order-independent too.
    let height = heights[..k].iter().sum::<f64>() / k as f64;
    let (lo, hi) = (0.25 * height, 0.75 * height);
    let slab_area = width * (hi - lo);
    // Sums are taken over sorted terms so the result does not depend on the order in which
    // the particles were created (f64 addition is not associative).
    let mut counted: Vec<f64> = Vec::new();
    let mut clipped: Vec<f64> = Vec::with_capacity(n);
    for i in 0..n {
        let y = w.positions()[i].y.to_f64() - floor;
        if y >= lo && y < hi {
            counted.push(w.shape_of(i).area().to_f64());
        }
        clipped.push(area_in_band(w, i, floor + lo, floor + hi));
    }
    let in_slab = counted.len();
    let count_area = sorted_sum(&mut counted);
    let clipped_area = sorted_sum(&mut clipped);
    let thin = hi - lo < MIN_SLAB_DIAMETERS * 2.0 * bound;
    if slab_area <= 0.0 {
        return PackingFraction {
            phi: 0.0,
            phi_area: 0.0,
            height,
            in_slab,
            thin: true,
        };
    }
    PackingFraction {
        phi: count_area / slab_area,
        phi_area: clipped_area / slab_area,
        height,
        in_slab,
        thin,
    }
}

/// A 2×2 tensor, row-major: `xy` is the x row's y column.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Tensor {
    pub xx: f64,
    pub xy: f64,
    pub yx: f64,
    pub yy: f64,
}

impl Tensor {
    /// The tensor times `k`.
    pub fn scaled(self, k: f64) -> Tensor {
        Tensor {
            xx: self.xx * k,
            xy: self.xy * k,
            yx: self.yx * k,
            yy: self.yy * k,
        }
    }

    /// The pressure, half the trace (compression positive).
    pub fn pressure(&self) -> f64 {
        0.5 * (self.xx + self.yy)
    }
}

/// The time the solver's stored impulses act over: a step for Box2D 2.x, a sub-step for the
/// soft step (whose accumulated impulse is applied, warm-started, in every sub-step).
pub fn impulse_time<S: Scalar>(w: &World<S>) -> f64 {
    let s = &w.config().solver;
    match s.kind {
        crate::config::SolverKind::Box2d2x => s.dt.to_f64(),
        crate::config::SolverKind::SoftStep => s.dt.to_f64() / f64::from(s.soft.substeps.max(1)),
    }
}

/// The force moment tensor of the particles whose centres lie at heights `lo ≤ y < hi` above
/// the floor, from the solver's accumulated contact impulses (forces = impulse / the time they
/// act over, exact for a pile at rest):
///
/// ```text
/// Σ = − Σ_{i : lo ≤ y_i < hi}  Σ_{contacts c of i}  (p_c − x_i) ⊗ F_{c→i}
/// ```
///
/// with `p_c` the contact point, `x_i` the particle's centre and `F_{c→i}` the force the
/// contact exerts on particle `i` (normal and friction parts; the walls' contacts included).
/// Compression is positive: a column of `K` touching disks of radius `r` and weight `mg`
/// resting on the floor has Σ_yy = K²·mg·r over all its particles (per particle `k` from
/// the bottom, `mg·r·(2(K − k) + 1)`). Divided by the region's area it is the mean stress
/// (Love–Weber); Pugnaloni et al. (PRE 2010, the paper's ref. for disks) use it to tell
/// packings of equal φ apart. Sums are taken over sorted terms, so the result does not depend
/// on the order the particles were created in.
pub fn force_moment<S: Scalar>(w: &World<S>, lo: f64, hi: f64) -> Tensor {
    let floor = w.container().y.to_f64();
    let per = 1.0 / impulse_time(w);
    let inside = |i: usize| {
        let y = w.positions()[i].y.to_f64() - floor;
        y >= lo && y < hi
    };
    let n_bodies = w.body_count();
    let mut terms: [Vec<f64>; 4] = Default::default();
    for c in w.contacts() {
        let n = c.normal.to_f64();
        let (n, t) = ((n.x, n.y), (n.y, -n.x)); // t = `rperp(n)`, the solvers' tangent
        let a = c.a as usize;
        let b = (c.other as usize) < n_bodies;
        for p in &c.points[..usize::from(c.count)] {
            let (ln, lt) = (p.normal_impulse.to_f64(), p.tangent_impulse.to_f64());
            // The force on the contact's B side (the other particle, or the wall); A gets −F.
            let f = ((ln * n.0 + lt * t.0) * per, (ln * n.1 + lt * t.1) * per);
            let at = p.point.to_f64();
            let at = (at.x, at.y);
            let mut add = |i: usize, sign: f64| {
                let x = w.positions()[i].to_f64();
                let (dx, dy) = (at.0 - x.x, at.1 - x.y);
                let (fx, fy) = (sign * f.0, sign * f.1);
                for (k, v) in [-dx * fx, -dx * fy, -dy * fx, -dy * fy]
                    .into_iter()
                    .enumerate()
                {
                    terms[k].push(v);
                }
            };
            if inside(a) {
                add(a, -1.0);
            }
            if b && inside(c.other as usize) {
                add(c.other as usize, 1.0);
            }
        }
    }
    let [xx, xy, yx, yy] = terms.map(|mut v| sorted_sum(&mut v));
    Tensor { xx, xy, yx, yy }
}

/// The mean stress in the slab φ is measured in (`H/4 ≤ y < 3H/4`, [`PackingFraction`]'s
/// `height`): [`force_moment`] of the slab's particles per unit slab area.
pub fn slab_stress<S: Scalar>(w: &World<S>, packing: &PackingFraction) -> Tensor {
    let (lo, hi) = (0.25 * packing.height, 0.75 * packing.height);
    let area = w.config().container.width.to_f64() * (hi - lo);
    if area <= 0.0 {
        return Tensor::default();
    }
    force_moment(w, lo, hi).scaled(1.0 / area)
}

/// Sum in ascending order: the same result for any permutation of the terms.
fn sorted_sum(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.iter().sum()
}

/// Area of body `i`'s core shape between the horizontal lines `y0 < y1` (world heights).
pub fn area_in_band<S: Scalar>(w: &World<S>, i: usize, y0: f64, y1: f64) -> f64 {
    let shape = w.shape_of(i);
    let p = w.positions()[i].to_f64();
    if shape.is_disk() {
        let r = shape.radius().to_f64();
        return disk_area_below(p.y, r, y1) - disk_area_below(p.y, r, y0);
    }
    let q = w.rotations()[i];
    let (c, s) = (q.c.to_f64(), q.s.to_f64());
    let mut poly: Vec<(f64, f64)> = shape
        .vertices()
        .iter()
        .map(|v| {
            let (x, y) = (v.x.to_f64(), v.y.to_f64());
            (p.x + c * x - s * y, p.y + s * x + c * y)
        })
        .collect();
    poly = clip_below(&poly, y1);
    poly = clip_above(&poly, y0);
    shoelace(&poly)
}

/// Keep the part of a polygon with `y ≤ line`.
fn clip_below(poly: &[(f64, f64)], line: f64) -> Vec<(f64, f64)> {
    clip(poly, |p| line - p.1, line)
}

/// Keep the part of a polygon with `y ≥ line`.
fn clip_above(poly: &[(f64, f64)], line: f64) -> Vec<(f64, f64)> {
    clip(poly, |p| p.1 - line, line)
}

/// Sutherland–Hodgman against one horizontal line: keep `inside(p) ≥ 0`.
fn clip(poly: &[(f64, f64)], inside: impl Fn(&(f64, f64)) -> f64, line: f64) -> Vec<(f64, f64)> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 2);
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let (da, db) = (inside(&a), inside(&b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push((a.0 + t * (b.0 - a.0), line));
        }
    }
    out
}

fn shoelace(poly: &[(f64, f64)]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let mut twice = 0.0;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        twice += a.0 * b.1 - b.0 * a.1;
    }
    0.5 * twice.abs()
}

/// Area of the disk of radius `r` centred at height `cy` lying below the line `y`.
fn disk_area_below(cy: f64, r: f64, y: f64) -> f64 {
    let u = ((y - cy) / r).clamp(-1.0, 1.0);
    r * r * (u * (1.0 - u * u).sqrt() + asin(u) + core::f64::consts::FRAC_PI_2)
}

/// arcsin in plain IEEE arithmetic (no libm, so φ_area is the same on every platform): the
/// Taylor series on |x| ≤ 1/2 (terms to x⁶¹, error < 10⁻¹⁷), and
/// asin x = π/2 − 2 asin √((1 − x)/2) above.
pub fn asin(x: f64) -> f64 {
    let a = x.abs();
    let r = if a <= 0.5 {
        asin_series(a)
    } else {
        core::f64::consts::FRAC_PI_2 - 2.0 * asin_series(((1.0 - a) * 0.5).sqrt())
    };
    if x < 0.0 { -r } else { r }
}

fn asin_series(x: f64) -> f64 {
    // Σ c_k x^(2k+1), c_0 = 1, c_k = c_{k−1} · (2k−1)² / ((2k)(2k+1)) · ... written by term
    // ratio: t_k = t_{k−1} · x² · (2k−1)² / ((2k)(2k+1)).
    let x2 = x * x;
    let mut term = x;
    let mut sum = x;
    for k in 1..31 {
        let k = k as f64;
        term *= x2 * (2.0 * k - 1.0) * (2.0 * k - 1.0) / ((2.0 * k) * (2.0 * k + 1.0));
        sum += term;
    }
    sum
}

/// Statistics of a sample: size, mean, sample standard deviation (n − 1), standard error of
/// the mean (std / √n), and the same error corrected for correlation between successive taps.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    /// std / √n: right only for independent taps.
    pub sem: f64,
    /// Integrated autocorrelation time of the series, in taps (≥ 1/2; 1/2 = uncorrelated).
    pub tau: f64,
    /// std · √(2τ / n): the standard error of the mean of a correlated series (≥ `sem`).
    pub sem_corr: f64,
}

pub fn stats(xs: &[f64]) -> Stats {
    let n = xs.len();
    if n == 0 {
        return Stats::default();
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Stats {
            n,
            mean,
            std: 0.0,
            sem: 0.0,
            tau: 0.5,
            sem_corr: 0.0,
        };
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    let std = var.sqrt();
    let tau = autocorrelation_time(xs);
    Stats {
        n,
        mean,
        std,
        sem: std / (n as f64).sqrt(),
        tau,
        sem_corr: std * (2.0 * tau / n as f64).sqrt(),
    }
}

/// The integrated autocorrelation time τ = 1/2 + Σ_{t≥1} ρ(t) of a series, in steps of the
/// series, by Geyer's initial positive sequence estimator; at least 1/2.
///
/// Taps at low Γ change the pile little, so successive φ are correlated and std/√n
/// underestimates the error of their mean; the variance of the mean is 2τ σ²/n instead.
///
/// ```text
/// ρ(t) = C(t)/C(0),  C(t) = (1/n) Σ_{i<n−t} (x_i − x̄)(x_{i+t} − x̄)
/// Γ_k = ρ(2k) + ρ(2k+1),  k = 0, 1, …  while Γ_k > 0 (and 2k+1 < n)
/// τ = −1/2 + Σ Γ_k
/// ```
///
/// (C. J. Geyer, "Practical Markov chain Monte Carlo", Statistical Science 7 (1992) 473, §3.3;
/// the same estimator Stan uses for its effective sample size.) Summing only while the pair
/// sums stay positive cuts the noisy tail of ρ; with a handful of taps (the quick preset's 8)
/// τ is itself uncertain, with the paper's 150 it is a fair estimate.
pub fn autocorrelation_time(xs: &[f64]) -> f64 {
    let n = xs.len();
    if n < 3 {
        return 0.5;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = xs.iter().map(|x| x - mean).collect();
    let c = |t: usize| {
        d[..n - t]
            .iter()
            .zip(&d[t..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
    };
    let c0 = c(0);
    // Constant to 12 digits (a pile that did not change): nothing to correlate, only the
    // rounding of the mean.
    let scale = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if c0 <= n as f64 * (1e-12 * scale).powi(2) {
        return 0.5;
    }
    let mut tau = -0.5;
    let mut k = 0;
    while 2 * k + 1 < n {
        let pair = (c(2 * k) + c(2 * k + 1)) / c0;
        if pair <= 0.0 {
            break;
        }
        tau += pair;
        k += 1;
    }
    tau.max(0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asin_matches_libm() {
        for i in -1000..=1000 {
            let x = i as f64 / 1000.0;
            assert!(
                (asin(x) - x.asin()).abs() < 2e-15,
                "{x}: {} vs {}",
                asin(x),
                x.asin()
            );
        }
    }

    #[test]
    fn disk_band_areas_add_up() {
        let r = 1.3;
        assert!((disk_area_below(0.0, r, 5.0) - core::f64::consts::PI * r * r).abs() < 1e-14);
        assert!((disk_area_below(0.0, r, 0.0) - 0.5 * core::f64::consts::PI * r * r).abs() < 1e-14);
        assert_eq!(disk_area_below(0.0, r, -2.0), 0.0);
    }

    /// A seeded AR(1) series x_{i+1} = a x_i + noise (noise: sum of 12 uniforms − 6).
    fn ar1(a: f64, n: usize) -> Vec<f64> {
        let mut rng = crate::rng::Pcg32::new(7, 1);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let e: f64 = (0..12).map(|_| rng.next_u32() as f64 / 4294967296.0).sum();
                x = a * x + (e - 6.0);
                x
            })
            .collect()
    }

    #[test]
    fn autocorrelation_time_of_independent_samples_is_one_half() {
        let tau = autocorrelation_time(&ar1(0.0, 100_000));
        assert!((tau - 0.5).abs() < 0.05, "τ = {tau}");
    }

    #[test]
    fn autocorrelation_time_of_an_ar1_series_matches_its_closed_form() {
        // τ = (1 + a) / (2 (1 − a)) for an AR(1) process.
        for (a, want) in [(0.5, 1.5), (0.9, 9.5)] {
            let tau = autocorrelation_time(&ar1(a, 200_000));
            assert!(
                (tau / want - 1.0).abs() < 0.1,
                "a = {a}: τ = {tau}, want {want}"
            );
        }
    }

    #[test]
    fn correlated_error_is_never_below_the_plain_one_and_degenerate_series_are_handled() {
        let s = stats(&ar1(0.9, 150));
        assert!(s.sem_corr >= s.sem && s.tau > 1.0, "{s:?}");
        let flat = stats(&[0.8; 10]);
        assert_eq!(flat.tau, 0.5);
        assert!(flat.sem_corr < 1e-15, "{flat:?}");
        assert_eq!(autocorrelation_time(&[1.0, 2.0]), 0.5);
        let alternating: Vec<f64> = (0..50).map(|i| (i % 2) as f64).collect();
        assert_eq!(autocorrelation_time(&alternating), 0.5);
    }

    #[test]
    fn stats_of_a_known_sample() {
        let s = stats(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((s.n, s.mean), (4, 2.5));
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.sem - s.std / 2.0).abs() < 1e-15);
    }
}
