//! Every claim function on synthetic ensembles built to pass it, to fail it and to sit at its
//! threshold (a knob `x` is the distance from the threshold on the claim's side: +, −, 0), a
//! one-pile version of a passing case (never decided), and the property that no margin is
//! fixed by construction: redrawing the taps moves every margin.
#![allow(clippy::float_arithmetic)]

use super::*;
use crate::protocol::schedule::Branch::{self, Down, Up};
use crate::report::curves::{CurveLevel, PileLevel};
use crate::report::ensemble::tests::normal;
use crate::report::spread;
use crate::rng::Pcg32;
use crate::shape::ShapeKind;
use proptest::prelude::*;

/// Pile p's offset at level i (× the curve's spread): every level has the same four offsets
/// (mean 0), in a Latin order, so piles differ and contrasts between levels have a spread.
const OFF: [f64; 4] = [-1.5, -0.5, 0.5, 1.5];

fn poly(n: u8) -> ShapeKind {
    ShapeKind::Polygon(n)
}
const DISK: ShapeKind = ShapeKind::Disk;

/// A curve of `k` piles with levels (Γ, branch, mean, Δφ); pile p's mean and Δφ are offset by
/// `spread`·OFF and `spread`/5·OFF (K = 1: the values themselves); SEM 0.0005; no taps.
fn mk(shape: ShapeKind, k: usize, spread: f64, lv: &[(f64, Branch, f64, f64)]) -> Curve {
    let off = |p: usize, i: usize| if k == 1 { 0.0 } else { OFF[(p + i) % 4] };
    Curve {
        shape,
        runs: (1..=k).map(|p| format!("p{p}")).collect(),
        levels: lv
            .iter()
            .enumerate()
            .map(|(i, &(gamma, branch, mean, std))| CurveLevel {
                index: i,
                gamma,
                branch,
                n: 30,
                piles: (0..k)
                    .map(|p| PileLevel {
                        mean: mean + spread * off(p, i),
                        sem: 0.0005,
                        std: std + spread / 5.0 * off(p, i),
                        taps: vec![],
                    })
                    .collect(),
                prior: spread::pile_spread(shape, gamma),
            })
            .collect(),
        taps: 30 * lv.len() * k,
        unsettled: 0,
        thin: 0,
        per_tap: true,
    }
}

const DOWN: [f64; 8] = [12.0, 8.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0];
const UP: [f64; 7] = [2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0];

/// The survey's schedule (both branches or down only), mean φmin + 0.002 (Γ − Γm)² +
/// `adjust(Γ, branch)`, Δφ `std(Γ, branch)`.
fn v_curve(
    shape: ShapeKind,
    k: usize,
    phimin: f64,
    gm: f64,
    both: bool,
    adjust: impl Fn(f64, Branch) -> f64,
    std: impl Fn(f64, Branch) -> f64,
) -> Curve {
    let lv: Vec<(f64, Branch, f64, f64)> = DOWN
        .iter()
        .map(|&g| (g, Down))
        .chain(UP.iter().filter(|_| both).map(|&g| (g, Up)))
        .map(|(g, b)| {
            (
                g,
                b,
                phimin + 0.002 * (g - gm).powi(2) + adjust(g, b),
                std(g, b),
            )
        })
        .collect();
    mk(shape, k, 0.001, &lv)
}

fn plain(shape: ShapeKind, k: usize, phimin: f64) -> Curve {
    v_curve(shape, k, phimin, 6.0, true, |_, _| 0.0, |_, _| 0.005)
}

/// The claims of `row` for these curves.
fn claim(row: &str, coarse: &[Curve], fine: &[Curve]) -> Claim {
    all(coarse, fine)
        .into_iter()
        .find(|c| c.row == row)
        .unwrap_or_else(|| panic!("no claim {row}"))
}

fn all(coarse: &[Curve], fine: &[Curve]) -> Vec<Claim> {
    let s = Shapes::of(coarse);
    let mut v = curve::claims(&s);
    v.extend(trend::claims(&s));
    v.extend(transition::claims(&s, fine));
    v.extend(fluctuations::claims(&s));
    v
}

/// `build(x)` at x = +big, −big, 0: supported, contradicted, underpowered (margin ≈ 0).
fn three_ways(row: &str, big: f64, build: impl Fn(f64) -> (Vec<Curve>, Vec<Curve>)) {
    for (x, want) in [
        (big, Verdict::Supported),
        (-big, Verdict::Contradicted),
        (0.0, Verdict::Underpowered),
    ] {
        let (c, f) = build(x);
        let cl = claim(row, &c, &f);
        assert_eq!(
            cl.verdict, want,
            "row {row}, x = {x}: margin {:?} (critical {:?}); {}",
            cl.margin, cl.critical, cl.evidence
        );
        if x == 0.0 {
            // At its threshold, up to the piles' scatter about it.
            assert!(
                cl.margin.unwrap().abs() < 0.5,
                "row {row} at its threshold: {:?}",
                cl.margin
            );
            assert!(
                cl.power.is_some(),
                "row {row}: an undecided claim says what would decide"
            );
        }
    }
}

#[test]
fn row_2_branches_coincide() {
    three_ways("2", 0.01, |x| {
        let c = v_curve(
            poly(5),
            4,
            0.76,
            6.0,
            true,
            |g, b| {
                if g == 4.0 && b == Up {
                    (0.005 - x).max(0.0)
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        (vec![c], vec![])
    });
}

#[test]
fn row_3_an_interior_minimum_and_row_8_for_pentagons() {
    for row in ["3", "8"] {
        three_ways(row, 0.02, |x| {
            // φ(1) is the lower end (+0.05 above φ_min at Γ 6): moved to φ_min + x.
            (
                vec![v_curve(
                    poly(5),
                    4,
                    0.76,
                    6.0,
                    true,
                    |g, b| if g == 1.0 && b == Down { x - 0.05 } else { 0.0 },
                    |_, _| 0.005,
                )],
                vec![],
            )
        });
    }
}

#[test]
fn row_3b_the_plateau_below_the_low_gamma_value() {
    three_ways("3b", 0.02, |x| {
        // φ(12) = φ(1) − x (φ(1) = φ_min + 0.05, φ(12) = φ_min + 0.072 before).
        (
            vec![v_curve(
                poly(5),
                4,
                0.76,
                6.0,
                false,
                |g, _| if g == 12.0 { 0.05 - x - 0.072 } else { 0.0 },
                |_, _| 0.005,
            )],
            vec![],
        )
    });
}

#[test]
fn rows_4_and_4b_the_low_gamma_maximum_of_disks_only() {
    // φ(2) = φ(1) + x on the decreasing branch (φ(2) − φ(1) = −0.018 before).
    three_ways("4", 0.02, |x| {
        (
            vec![v_curve(
                DISK,
                4,
                0.80,
                6.0,
                true,
                |g, b| {
                    if g == 2.0 && b == Down {
                        0.05 + x - 0.032
                    } else {
                        0.0
                    }
                },
                |_, _| 0.005,
            )],
            vec![],
        )
    });
    three_ways("4b", 0.02, |x| {
        (
            vec![v_curve(
                poly(5),
                4,
                0.76,
                6.0,
                true,
                |g, b| {
                    if g == 2.0 && b == Down {
                        0.05 + 0.005 - x - 0.032
                    } else {
                        0.0
                    }
                },
                |_, _| 0.005,
            )],
            vec![],
        )
    });
}

#[test]
fn row_5_disks_narrowest() {
    three_ways("5", 0.02, |x| {
        // The pentagons' range is 0.072; the disks' 0.072 − x.
        let scale = (0.072 - x) / 0.072;
        let disk = v_curve(
            DISK,
            4,
            0.80,
            6.0,
            true,
            |g, _| 0.002 * (g - 6.0).powi(2) * (scale - 1.0),
            |_, _| 0.005,
        );
        (vec![plain(poly(5), 4, 0.76), disk], vec![])
    });
}

#[test]
fn row_6_tilers_near_one_and_above_the_others() {
    three_ways("6", 0.02, |x| {
        // φ(1): squares 0.90 + x, pentagons 0.85 (so the lead is 0.05 + x).
        let sq = v_curve(
            poly(4),
            4,
            0.78,
            6.0,
            true,
            |g, b| {
                if g == 1.0 && b == Down {
                    0.90 + x - 0.78 - 0.05
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        let pe = v_curve(
            poly(5),
            4,
            0.76,
            6.0,
            true,
            |g, b| {
                if g == 1.0 && b == Down {
                    0.85 - 0.76 - 0.05
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        (vec![sq, pe], vec![])
    });
}

#[test]
fn row_7_non_tilers_like_disks() {
    three_ways("7", 0.01, |x| {
        // φ(1): pentagons 0.81, disks 0.81 + 0.03 − x.
        let pe = v_curve(
            poly(5),
            4,
            0.76,
            6.0,
            true,
            |g, b| {
                if g == 1.0 && b == Down {
                    0.81 - 0.76 - 0.05
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        let d = v_curve(
            DISK,
            4,
            0.78,
            6.0,
            true,
            |g, b| {
                if g == 1.0 && b == Down {
                    0.84 - x - 0.78 - 0.05
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        (vec![pe, d], vec![])
    });
}

/// Non-tilers N = 5, 7…20 with φ_min = 0.70 + slope·N + a scatter of ±0.002 whose
/// regression on N is zero; tilers 3, 4, 6 at the line + `above`.
fn trend_shapes(slope: f64, above: f64) -> Vec<Curve> {
    let ns: Vec<u8> = (5..=20).filter(|n| *n != 6).collect();
    // ±0.002 in the order + − − + (zero sum of (N − N̄)·e over each block of four is not
    // guaranteed; the residual slope is measured below).
    let e = |i: usize| 0.002 * [1.0, -1.0, -1.0, 1.0][i % 4];
    let mut v: Vec<Curve> = ns
        .iter()
        .enumerate()
        .map(|(i, &n)| plain(poly(n), 4, 0.70 + slope * f64::from(n) + e(i)))
        .collect();
    for n in [3u8, 4, 6] {
        v.push(plain(poly(n), 4, 0.70 + slope * f64::from(n) + above));
    }
    v.sort_by_key(|c| c.sides());
    v
}

#[test]
fn rows_9a_and_9b_the_trend_fit() {
    for (slope, want) in [(0.003, Verdict::Supported), (-0.003, Verdict::Contradicted)] {
        let cl = claim("9a", &trend_shapes(slope, 0.0), &[]);
        assert_eq!(
            cl.verdict, want,
            "slope {slope}: {:?} {}",
            cl.margin, cl.evidence
        );
    }
    // Slope 0 with a scatter that fits a small slope: within its (inflated) error.
    let cl = claim("9a", &trend_shapes(0.0, 0.0), &[]);
    assert_eq!(
        cl.verdict,
        Verdict::Underpowered,
        "{:?} {}",
        cl.margin,
        cl.evidence
    );
    assert!(
        cl.comparisons[0].estimate.se > 0.0
            && matches!(
                cl.comparisons[0].estimate.source,
                ErrorSource::TrendResiduals { points: 15 }
            )
    );
    // The inflation: the scatter (±0.002) is larger than the errors (0.0006) → factor > 1.
    assert!(
        cl.evidence.contains("errors ×") && !cl.evidence.contains("errors × 1.00"),
        "{}",
        cl.evidence
    );
    for (above, want) in [
        (0.03, Verdict::Supported),
        (-0.03, Verdict::Contradicted),
        (0.0, Verdict::Underpowered),
    ] {
        let cl = claim("9b", &trend_shapes(0.001, above), &[]);
        assert_eq!(
            cl.verdict, want,
            "above {above}: {:?} {}",
            cl.margin, cl.evidence
        );
    }
    // The paper's claim, not the old one: a tiler above the trend at its own N but below the
    // best non-tiler (icosagons at 0.72 + 0.02) is above the trend.
    let cl = claim("9b", &trend_shapes(0.001, 0.01), &[]);
    let sq = cl.comparisons.iter().find(|c| c.who == "squares").unwrap();
    assert!(
        sq.distance() > 0.0 && 0.70 + 0.004 + 0.01 < 0.70 + 0.020,
        "{:?}",
        sq
    );
}

#[test]
fn row_10_the_phi_bounds_of_n_13_and_more() {
    three_ways("10", 0.02, |x| {
        let c = v_curve(
            poly(14),
            4,
            0.81 - x,
            6.0,
            false,
            move |g, _| {
                if g == 1.0 {
                    0.82 + x - (0.81 - x) - 0.05
                } else {
                    0.0
                }
            },
            |_, _| 0.005,
        );
        (vec![c], vec![])
    });
}

#[test]
fn row_11_a_common_gamma_min() {
    // Fine grids (ΔΓ 0.25, curvature 0.5): Γ_min 4.0 and 4.0 + 0.3 − x.
    let fine_v = |shape: ShapeKind, gm: f64| {
        let lv: Vec<(f64, Branch, f64, f64)> = (0..17)
            .map(|i| 6.0 - 0.25 * f64::from(i))
            .map(|g| (g, Down, 0.78 + 0.5 * (g - gm).powi(2), 0.005))
            .collect();
        mk(shape, 4, 0.0002, &lv)
    };
    three_ways("11", 0.2, |x| {
        (vec![fine_v(poly(5), 4.0), fine_v(poly(7), 4.3 - x)], vec![])
    });
    // On the survey's coarse grid it is grid-limited, whatever the margin.
    let cl = claim(
        "11",
        &[plain(poly(5), 4, 0.76), plain(poly(7), 4, 0.76)],
        &[],
    );
    assert_eq!(cl.verdict, Verdict::GridLimited);
    assert!(
        cl.grid.as_deref().unwrap().contains("ΔΓ ≤ 0.3"),
        "{:?}",
        cl.grid
    );
}

/// A fine curve (Γ 2.5…4.5 by 0.25, both branches): smooth + a step of `step` at Γ ≥ 3.5,
/// level means offset by `spread`·OFF per pile.
fn fine_curve(shape: ShapeKind, k: usize, step: f64, spread: f64) -> Curve {
    let g: Vec<f64> = (0..9).map(|i| 4.5 - 0.25 * f64::from(i)).collect();
    let lv: Vec<(f64, Branch, f64, f64)> = g
        .iter()
        .map(|&g| (g, Down))
        .chain(g.iter().rev().skip(1).map(|&g| (g, Up)))
        .map(|(g, b)| {
            (
                g,
                b,
                0.80 + 0.01 * (g - 3.5)
                    - 0.004 * (g - 3.5).powi(2)
                    - if g >= 3.5 { step } else { 0.0 },
                0.005,
            )
        })
        .collect();
    mk(shape, k, spread, &lv)
}

#[test]
fn rows_12_12b_and_16_the_step_test() {
    three_ways("12", 0.02, |x| {
        (
            vec![],
            vec![fine_curve(poly(14), 4, (0.01 + x).max(0.0), 0.0005)],
        )
    });
    three_ways("12b", 0.01, |x| {
        (
            vec![],
            vec![fine_curve(poly(12), 4, (0.01 - x).max(0.0), 0.0005)],
        )
    });
    three_ways("16", 0.01, |x| {
        (
            vec![],
            vec![fine_curve(DISK, 4, (0.01 - x).max(0.0), 0.0005)],
        )
    });
    // A steep smooth curve is not a step: a slope of 0.1 per unit Γ, no step.
    let lv: Vec<(f64, Branch, f64, f64)> = (0..9)
        .map(|i| 4.5 - 0.25 * f64::from(i))
        .map(|g| (g, Down, 0.80 - 0.1 * (g - 3.5), 0.005))
        .collect();
    let cl = claim("12", &[], &[mk(poly(14), 4, 0.0005, &lv)]);
    assert_eq!(
        cl.verdict,
        Verdict::Contradicted,
        "{:?} {}",
        cl.margin,
        cl.evidence
    );
    // On the coarse grid (ΔΓ = 1): grid-limited, with the grid that would decide.
    let c = v_curve(
        poly(14),
        4,
        0.77,
        6.0,
        false,
        |g, _| if g <= 3.0 { 0.05 } else { 0.0 },
        |_, _| 0.005,
    );
    let cl = claim("12", &[c], &[]);
    assert_eq!(cl.verdict, Verdict::GridLimited);
    assert!(
        cl.grid.as_deref().unwrap().contains("ΔΓ ≤ 0.25"),
        "{:?}",
        cl.grid
    );
}

#[test]
fn row_12c_no_mean_inside_the_band() {
    three_ways("12c", 0.003, |x| {
        // One level at 0.82 + x (the core is 0.81–0.82; x = −0.003 puts it inside), the rest
        // far from it.
        let lv: Vec<(f64, Branch, f64, f64)> = DOWN
            .iter()
            .map(|&g| {
                (
                    g,
                    Down,
                    if g == 3.0 {
                        0.82 + x
                    } else if g < 3.0 {
                        0.86
                    } else {
                        0.77
                    },
                    0.005,
                )
            })
            .collect();
        (vec![mk(poly(14), 4, 0.0002, &lv)], vec![])
    });
}

/// A coarse N = 14 curve whose Γ = 4 level has mean 0.79 and 50 taps per pile, `inband` of
/// them at 0.805 (the rest spread around 0.79 outside the band).
fn band_curve(sides: u8, k: usize, inband: usize) -> Curve {
    let mut c = v_curve(
        poly(sides),
        k,
        0.77,
        6.0,
        false,
        |g, _| {
            if g == 4.0 {
                0.79 - 0.778
            } else if g < 4.0 {
                0.08
            } else {
                0.0
            }
        },
        |_, _| 0.005,
    );
    let i = c.levels.iter().position(|l| l.gamma == 4.0).unwrap();
    for p in &mut c.levels[i].piles {
        // The band's taps spread evenly through the level (every ⌊50/inband⌋-th).
        let every = 50usize.checked_div(inband).unwrap_or(51);
        p.taps = (0..50)
            .map(|j| {
                if j % every == 0 && j / every < inband {
                    0.805
                } else {
                    0.785 + 0.0002 * (j % 5) as f64
                }
            })
            .collect();
        p.mean = crate::measure::stats(&p.taps).mean;
    }
    c
}

#[test]
fn row_13_single_taps_in_the_band() {
    for (inband, want) in [
        (10, Verdict::Supported),
        (0, Verdict::Contradicted),
        (1, Verdict::Underpowered),
    ] {
        let cl = claim("13", &[band_curve(14, 4, inband)], &[]);
        assert_eq!(
            cl.verdict, want,
            "{inband} taps in the band: {:?} {}",
            cl.margin, cl.evidence
        );
    }
    // Informative only when a mean lies just outside the band: a curve far from it says so.
    let far = v_curve(poly(14), 4, 0.70, 6.0, false, |_, _| 0.0, |_, _| 0.005);
    assert_eq!(claim("13", &[far], &[]).verdict, Verdict::Uninformative);
    // One pile per shape: the shapes' mean fraction, with the spread between shapes.
    let cl = claim(
        "13",
        &[
            band_curve(13, 1, 10),
            band_curve(14, 1, 8),
            band_curve(15, 1, 12),
            band_curve(16, 1, 9),
        ],
        &[],
    );
    assert!(
        matches!(
            cl.comparisons[0].estimate.source,
            ErrorSource::BetweenShapes { shapes: 4 }
        ),
        "{:?}",
        cl.comparisons[0].estimate
    );
    assert_eq!(cl.verdict, Verdict::Supported, "{:?}", cl.margin);
}

#[test]
fn row_14_where_n14_jumps() {
    // A line through 0.815 at Γ*: inside the window by 0.6 − |Γ* − 3.4|.
    for (gstar, want) in [
        (3.4, Verdict::Supported),
        (4.3, Verdict::Contradicted),
        (4.0, Verdict::Underpowered),
    ] {
        let g: Vec<f64> = (0..9).map(|i| 4.5 - 0.25 * f64::from(i)).collect();
        let lv: Vec<(f64, Branch, f64, f64)> = g
            .iter()
            .map(|&x| (x, Down, 0.815 - 0.02 * (x - gstar), 0.005))
            .collect();
        let cl = claim("14", &[], &[mk(poly(14), 4, 0.0002, &lv)]);
        assert_eq!(
            cl.verdict, want,
            "Γ* {gstar}: {:?} {}",
            cl.margin, cl.evidence
        );
    }
}

#[test]
fn row_15_bimodal_piles_across_the_transition() {
    let with_taps = |f: &dyn Fn(usize, usize) -> f64| {
        let mut c = fine_curve(poly(14), 4, 0.0, 0.0005);
        for (i, l) in c.levels.iter_mut().enumerate() {
            for (p, pl) in l.piles.iter_mut().enumerate() {
                pl.taps = (0..12).map(|t| f(p, 12 * i + t)).collect();
            }
        }
        c
    };
    let mut rng = Pcg32::new(15, 1);
    let noise: Vec<f64> = (0..4000).map(|_| normal(&mut rng)).collect();
    // Two states (0.79 and 0.84) visited in runs of taps: bimodal.
    let two = with_taps(&|p, t| if (t / 6 + p) % 2 == 0 { 0.79 } else { 0.84 } + 0.002 * noise[(p * 997 + t) % 4000]);
    assert_eq!(claim("15", &[], &[two]).verdict, Verdict::Supported);
    // One normal state: unimodal.
    let one = with_taps(&|p, t| 0.81 + 0.005 * noise[(p * 997 + t) % 4000]);
    assert_eq!(claim("15", &[], &[one]).verdict, Verdict::Contradicted);
    // At the edge: uniform taps, whose bimodality coefficient is the threshold 5/9.
    let uniform: Vec<f64> = (0..4000)
        .map(|_| f64::from(rng.next_u32()) / f64::from(u32::MAX))
        .collect();
    let flat = with_taps(&|p, t| 0.79 + 0.05 * uniform[(p * 997 + t) % 4000]);
    let cl = claim("15", &[], &[flat]);
    assert_eq!(
        cl.verdict,
        Verdict::Underpowered,
        "{:?} {}",
        cl.margin,
        cl.evidence
    );
    assert!(
        cl.margin
            .zip(cl.critical)
            .is_some_and(|(m, c)| m.is_finite() && m.abs() < c),
        "{:?} {:?}",
        cl.margin,
        cl.critical
    );
}

/// Data holding only the levels (no taps): the claims whose statistic is a function of single
/// taps (13, 15) are not tested, and so are the Δφ claims (17–20) with one pile, whose only
/// error is a bootstrap of its taps; with K ≥ 2 piles they keep their between-pile errors,
/// and no other claim changes.
#[test]
fn claims_on_single_taps_are_not_tested_without_them() {
    let set = |k: usize, per_tap: bool| {
        let mut coarse: Vec<Curve> = [3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 20]
            .iter()
            .map(|&n| plain(poly(n), k, 0.76 + 0.001 * f64::from(n)))
            .chain([band_curve(17, k, 10), plain(DISK, k, 0.80)])
            .collect();
        let mut fine = vec![fine_curve(poly(14), k, 0.03, 0.001)];
        for c in coarse.iter_mut().chain(fine.iter_mut()) {
            c.per_tap = per_tap;
        }
        (coarse, fine)
    };
    for k in [1, 4] {
        let (c, f) = set(k, true);
        let with = all(&c, &f);
        let (c, f) = set(k, false);
        let without = all(&c, &f);
        for (a, b) in with.iter().zip(&without) {
            let taps = matches!(b.row.as_str(), "13" | "15")
                || (k == 1 && matches!(b.row.as_str(), "17" | "18" | "19" | "20"));
            if taps {
                assert_eq!(b.verdict, Verdict::NotTested, "row {} K {k}", b.row);
                assert!(b.evidence.contains("taps.csv"), "{}", b.evidence);
            } else {
                assert_eq!(
                    (a.verdict.clone(), a.margin),
                    (b.verdict.clone(), b.margin),
                    "row {} K {k}",
                    b.row
                );
            }
        }
    }
}

#[test]
fn rows_17_to_20_delta_phi() {
    // Disks: the Γ = 3 level's Δφ = the ends' + x, the other interior levels 0.002 below the ends.
    three_ways("17", 0.002, |x| {
        (
            vec![v_curve(
                DISK,
                4,
                0.80,
                6.0,
                false,
                |_, _| 0.0,
                move |g, _| match g {
                    3.0 => 0.005 + x,
                    6.0 | 12.0 => 0.005,
                    _ => 0.003,
                },
            )],
            vec![],
        )
    });
    // D = Δφ(Γ 8) − Δφ(Γ 5): the high side's Γ = 8 (φ_min + 0.008) against the low side's
    // Γ = 5 (the same φ), both branches' Γ = 8 set to 0.005 + D.
    let d_curve = |sides: u8, d: f64| {
        v_curve(
            poly(sides),
            4,
            0.76,
            6.0,
            true,
            |_, _| 0.0,
            move |g, _| if g == 8.0 { 0.005 + d } else { 0.005 },
        )
    };
    three_ways("18", 0.002, |x| (vec![d_curve(7, -x)], vec![]));
    three_ways("19", 0.001, |x| {
        (vec![d_curve(5, (0.001 - x).max(0.0))], vec![])
    });
    three_ways("20", 0.002, |x| {
        (vec![d_curve(3, x), d_curve(4, x)], vec![])
    });
}

/// A within-pile error never decides: the passing case of row 3 with one pile is
/// underpowered, with the piles that would decide it from the assumed seed-to-seed spread.
#[test]
fn one_pile_never_decides_and_says_how_many_would() {
    let c = v_curve(
        poly(5),
        1,
        0.76,
        6.0,
        true,
        |g, b| {
            if g == 1.0 && b == Down {
                0.02 - 0.05
            } else {
                0.0
            }
        },
        |_, _| 0.005,
    );
    let cl = claim("3", &[c], &[]);
    assert_eq!(cl.verdict, Verdict::Underpowered);
    assert!(
        cl.margin.unwrap() > 10.0,
        "a large within-pile margin: {:?}",
        cl.margin
    );
    let p = cl.power.unwrap();
    assert!(
        p.piles.is_some_and(|k| k >= 2) && p.from.contains("fidelity-data"),
        "{p:?}"
    );
}

/// A random survey-like data set: every shape's coarse curve (K piles, 30 taps per level),
/// fine curves of N = 12, 14 and disks; level statistics computed from the taps.
fn random_set(seed: u64, k: usize) -> (Vec<Curve>, Vec<Curve>) {
    let mut rng = Pcg32::new(seed, 7);
    let mut u = || f64::from(rng.next_u32()) / 4_294_967_296.0;
    let mut shapes: Vec<ShapeKind> = (3..=20).map(poly).collect();
    shapes.push(DISK);
    let coarse: Vec<Curve> = shapes
        .iter()
        .map(|&s| {
            let n = s.sides().unwrap_or(30);
            let both = n <= 12 || s == DISK;
            // N ≥ 13 with their minimum just below the band, so taps of the levels near it
            // fall in the band (claim 13 counts them).
            let phimin = if (13..=20).contains(&n) {
                0.785 + 0.005 * u()
            } else {
                0.75 + 0.001 * f64::from(n.min(20)) + 0.01 * u()
            };
            let gm = [5.0, 6.0, 8.0][(u() * 3.0) as usize];
            let amp = 0.0015 + 0.001 * u();
            let lv: Vec<(f64, Branch, f64, f64)> = DOWN
                .iter()
                .map(|&g| (g, Down))
                .chain(UP.iter().filter(|_| both).map(|&g| (g, Up)))
                .map(|(g, b)| (g, b, phimin + amp * (g - gm).powi(2), 0.003 + 0.004 * u()))
                .collect();
            mk(s, k, 0.002, &lv)
        })
        .collect();
    let fine = [poly(12), poly(14), DISK]
        .iter()
        .map(|&s| fine_curve(s, k.max(2), 0.02 * u(), 0.001))
        .collect();
    (coarse, fine)
}

/// Every pile's taps drawn afresh (N(mean, Δφ), 30 per level), and the level statistics
/// recomputed from them.
fn redraw(curves: &mut [Curve], rng: &mut Pcg32) {
    for c in curves {
        for l in &mut c.levels {
            for p in &mut l.piles {
                let (m, s) = (p.mean, p.std.max(1e-4));
                p.taps = (0..30).map(|_| m + s * normal(rng)).collect();
                let st = crate::measure::stats(&p.taps);
                (p.mean, p.std, p.sem) = (st.mean, st.std, st.sem_corr);
            }
        }
    }
}

fn margins(coarse: &[Curve], fine: &[Curve]) -> Vec<(String, Option<f64>, Option<f64>)> {
    all(coarse, fine)
        .into_iter()
        .map(|c| (c.row, c.margin, c.critical))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// No margin is fixed by construction: on random ensembles (one pile or four per shape),
    /// redrawing the taps moves the margin of every claim that has one, and no margin is the
    /// critical value itself (as a pass/fail check scored 0 ± 1 against 3 would be: ±3.0
    /// whatever the data).
    #[test]
    fn no_margin_is_fixed_by_construction(seed in 0u64..1_000_000, four in any::<bool>()) {
        let k = if four { 4 } else { 1 };
        let (mut coarse, mut fine) = random_set(seed, k);
        let mut rng = Pcg32::new(seed, 8);
        redraw(&mut coarse, &mut rng);
        redraw(&mut fine, &mut rng);
        let before = margins(&coarse, &fine);
        redraw(&mut coarse, &mut rng);
        redraw(&mut fine, &mut rng);
        let after = margins(&coarse, &fine);
        let mut with_margin = 0;
        for ((row, a, crit), (_, b, _)) in before.iter().zip(&after) {
            if let (Some(a), Some(b)) = (a, b) {
                with_margin += 1;
                prop_assert!(a.is_finite() && b.is_finite(), "row {row}: margins {a} and {b}");
                prop_assert!(a != b, "row {row}: the margin {a} did not move when the data did");
                if let Some(c) = crit {
                    prop_assert!((a.abs() - c).abs() > 1e-9, "row {row}: margin {a} is its critical value");
                }
            }
        }
        // Nearly every claim has a margin on such data (only those missing their shapes not).
        prop_assert!(with_margin >= 20, "only {with_margin} claims with a margin");
    }
}
