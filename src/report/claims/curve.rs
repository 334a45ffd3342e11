//! Claims about the shape of φ(Γ) (`SCIENCE.md` rows 2–8 and 11): the branches coincide, a
//! minimum for every shape (pentagons included) with a plateau below the low-Γ value, the
//! disks' weak low-Γ maximum, the disks' narrow φ range, the tilers near 1, the other
//! polygons near the disks, and a Γ_min common to every shape.
#![allow(clippy::float_arithmetic)]

use super::{Claim, Comparison, Direction, PHI_TOLERANCE, Shapes, Spec, abs, list, taps_at};
use crate::protocol::schedule::Branch;
use crate::report::curves::Curve;
use crate::report::ensemble::{self, Estimate};

/// Every claim of this file, in row order.
pub fn claims(s: &Shapes) -> Vec<Claim> {
    vec![
        branches_coincide(s),
        minimum(s, &s.all, &MINIMUM),
        plateau_below_low_gamma(s),
        disks_low_gamma_maximum(s),
        polygons_no_low_gamma_maximum(s),
        disks_narrowest(s),
        tilers_near_one(s),
        others_like_disks(s),
        minimum(
            s,
            &s.all
                .iter()
                .copied()
                .filter(|c| c.sides() == Some(5))
                .collect::<Vec<_>>(),
            &PENTAGONS,
        ),
        gamma_min_common(s),
    ]
}

/// `c`'s contrast as a comparison (its prior and taps attached).
fn compare(
    c: &Curve,
    who: String,
    measures: &str,
    terms: &[(usize, f64)],
    threshold: f64,
    direction: Direction,
) -> Comparison {
    let (e, prior) = c.contrast(terms);
    let positions: Vec<usize> = terms.iter().map(|t| t.0).collect();
    Comparison::new(who, measures, e, threshold, direction)
        .prior(prior)
        .taps(taps_at(c, &positions))
}

const BRANCHES: Spec = Spec {
    row: "2",
    claim: "decreasing and increasing branches coincide for N ≤ 12",
    null: "the branches differ by more than the tolerance at some shared Γ",
    test: "per shape N ≤ 12 and shared Γ: |φ_down − φ_up|, paired by pile, below 0.005",
};

fn branches_coincide(s: &Shapes) -> Claim {
    let mut comps = Vec::new();
    let mut notes = Vec::new();
    for c in s
        .polys
        .iter()
        .filter(|c| c.sides().is_some_and(|n| n <= 12))
    {
        let up = c.branch(Branch::Up);
        let mut worst: Option<(f64, f64)> = None;
        for d in c.branch(Branch::Down) {
            let g = c.levels[d].gamma;
            let Some(&u) = up.iter().find(|&&u| (c.levels[u].gamma - g).abs() < 1e-9) else {
                continue;
            };
            let x = compare(
                c,
                format!("{} Γ {g:.2}", c.label()),
                "|φ_down − φ_up|",
                &[(d, 1.0), (u, -1.0)],
                PHI_TOLERANCE,
                Direction::Below,
            );
            let x = Comparison {
                estimate: abs(x.estimate),
                ..x
            };
            if worst.is_none_or(|w| x.estimate.value > w.1) {
                worst = Some((g, x.estimate.value));
            }
            comps.push(x);
        }
        if let Some((g, v)) = worst {
            notes.push(format!("{}: largest |Δ| {v:.4} at Γ {g:.2}", c.label()));
        }
    }
    if comps.is_empty() {
        return BRANCHES.not_tested("no run of N ≤ 12 with both branches");
    }
    BRANCHES.decide(comps, None, notes.join("; "))
}

const MINIMUM: Spec = Spec {
    row: "3",
    claim: "φ(Γ) has an interior minimum φ_min for every shape",
    null: "for some shape the lower end of the Γ range is not above the lowest interior level",
    test: "per shape: φ(lower end) − min φ(interior levels) > 0",
};

const PENTAGONS: Spec = Spec {
    row: "8",
    claim: "pentagons have a minimum (unlike pseudo-dynamic pentagons)",
    null: "the pentagons' lower end of the Γ range is not above their lowest interior level",
    test: "φ(lower end) − min φ(interior levels) > 0",
};

/// Row 3 (or row 8 for `curves` = the pentagons): the lower of the two ends of the Γ range
/// against the lowest of the levels strictly between them.
fn minimum(_s: &Shapes, curves: &[&Curve], spec: &Spec) -> Claim {
    let mut comps = Vec::new();
    let mut notes = Vec::new();
    for c in curves {
        let (Some(lo), Some(hi)) = (c.lowest(), c.highest()) else {
            continue;
        };
        let (glo, ghi) = (c.levels[lo].gamma, c.levels[hi].gamma);
        let interior: Vec<usize> = (0..c.levels.len())
            .filter(|&i| c.levels[i].gamma > glo + 1e-9 && c.levels[i].gamma < ghi - 1e-9)
            .collect();
        let Some(&m) = interior
            .iter()
            .min_by(|&&a, &&b| c.levels[a].mean().total_cmp(&c.levels[b].mean()))
        else {
            notes.push(format!("{}: no level inside the Γ range", c.label()));
            continue;
        };
        let end = if c.levels[lo].mean() <= c.levels[hi].mean() {
            lo
        } else {
            hi
        };
        notes.push(format!(
            "{}: φ_min {:.4} at Γ {:.2}, ends {:.4} (Γ {:.2}) and {:.4} (Γ {:.2})",
            c.label(),
            c.levels[m].mean(),
            c.levels[m].gamma,
            c.levels[lo].mean(),
            glo,
            c.levels[hi].mean(),
            ghi
        ));
        comps.push(
            compare(
                c,
                c.label(),
                "φ(lower end) − φ_min(interior)",
                &[(end, 1.0), (m, -1.0)],
                0.0,
                Direction::Above,
            )
            .selected_from(interior.len()),
        );
    }
    if comps.is_empty() {
        return spec.not_tested("no curve with interior levels");
    }
    spec.decide(comps, None, notes.join("; "))
}

const PLATEAU: Spec = Spec {
    row: "3b",
    claim: "the high-Γ plateau lies below the low-Γ value",
    null: "for some shape φ(highest Γ) is not below φ(lowest Γ)",
    test: "per shape: φ(lowest Γ) − φ(highest Γ) > 0",
};

fn plateau_below_low_gamma(s: &Shapes) -> Claim {
    let comps: Vec<Comparison> = s
        .all
        .iter()
        .filter_map(|c| {
            let (lo, hi) = (c.lowest()?, c.highest()?);
            (lo != hi).then(|| {
                compare(
                    c,
                    c.label(),
                    "φ(lowest Γ) − φ(highest Γ)",
                    &[(lo, 1.0), (hi, -1.0)],
                    0.0,
                    Direction::Above,
                )
            })
        })
        .collect();
    if comps.is_empty() {
        return PLATEAU.not_tested("no runs");
    }
    let ev = comps
        .iter()
        .map(|c| format!("{} {:+.4}", c.who, c.estimate.value))
        .collect::<Vec<_>>();
    PLATEAU.decide(comps, None, list(&ev))
}

/// The largest φ among the decreasing branch's levels strictly between the lowest Γ and
/// Γ_min, minus φ at the lowest Γ: positive for a maximum at low Γ above the lowest level.
fn low_gamma_maximum(c: &Curve) -> Option<(Comparison, usize)> {
    let down = c.branch(Branch::Down);
    let lo = *down.first()?;
    let m = c.minimum()?;
    let gmin = c.levels[m].gamma;
    let cand: Vec<usize> = down
        .iter()
        .copied()
        .filter(|&i| i != lo && c.levels[i].gamma < gmin - 1e-9)
        .collect();
    let &top = cand
        .iter()
        .max_by(|&&a, &&b| c.levels[a].mean().total_cmp(&c.levels[b].mean()))?;
    Some((
        compare(
            c,
            format!(
                "{} (Γ {:.2} vs {:.2})",
                c.label(),
                c.levels[top].gamma,
                c.levels[lo].gamma
            ),
            "max φ(lowest Γ < Γ < Γ_min) − φ(lowest Γ)",
            &[(top, 1.0), (lo, -1.0)],
            0.0,
            Direction::Above,
        )
        .selected_from(cand.len()),
        cand.len(),
    ))
}

const DISK_MAXIMUM: Spec = Spec {
    row: "4",
    claim: "disks: a weak maximum of φ at low Γ",
    null: "no level between the lowest Γ and Γ_min lies above the lowest Γ's",
    test: "disks: max φ(lowest Γ < Γ < Γ_min) − φ(lowest Γ) > 0 (decreasing branch)",
};

fn disks_low_gamma_maximum(s: &Shapes) -> Claim {
    let Some(d) = s.disk else {
        return DISK_MAXIMUM.not_tested("no disks");
    };
    match low_gamma_maximum(d) {
        Some((x, _)) => {
            let ev = format!("{}: {:+.4}", x.who, x.estimate.value);
            DISK_MAXIMUM.decide(vec![x], None, ev)
        }
        None => {
            DISK_MAXIMUM.not_tested("no decreasing-branch level between the lowest Γ and Γ_min")
        }
    }
}

const POLYGON_MAXIMUM: Spec = Spec {
    row: "4b",
    claim: "polygons: no maximum of φ at low Γ (absent, unlike disks)",
    null: "some polygon has a level between the lowest Γ and Γ_min more than 0.005 above the lowest Γ's",
    test: "per polygon: max φ(lowest Γ < Γ < Γ_min) − φ(lowest Γ) < 0.005",
};

fn polygons_no_low_gamma_maximum(s: &Shapes) -> Claim {
    let comps: Vec<Comparison> = s
        .polys
        .iter()
        .filter_map(|c| low_gamma_maximum(c))
        .map(|(x, _)| Comparison {
            threshold: PHI_TOLERANCE,
            direction: Direction::Below,
            ..x
        })
        .collect();
    if comps.is_empty() {
        return POLYGON_MAXIMUM
            .not_tested("no polygon with a level between the lowest Γ and Γ_min");
    }
    let ev: Vec<String> = comps
        .iter()
        .map(|c| format!("{} {:+.4}", c.who, c.estimate.value))
        .collect();
    POLYGON_MAXIMUM.decide(comps, None, list(&ev))
}

/// max − min of the mean curve, as a contrast at the ensemble's extreme levels.
fn range(c: &Curve) -> Option<(Estimate, f64)> {
    let hi =
        (0..c.levels.len()).max_by(|&a, &b| c.levels[a].mean().total_cmp(&c.levels[b].mean()))?;
    let lo = c.minimum()?;
    Some(c.contrast(&[(hi, 1.0), (lo, -1.0)]))
}

const NARROW: Spec = Spec {
    row: "5",
    claim: "disks span a narrower φ range than every polygon",
    null: "some polygon's φ range is not wider than the disks'",
    test: "per polygon: range(polygon) − range(disks) > 0, range = max − min of the mean curve",
};

fn disks_narrowest(s: &Shapes) -> Claim {
    let Some((dr, dp)) = s.disk.and_then(range) else {
        return NARROW.not_tested("needs disks and polygons");
    };
    let comps: Vec<Comparison> = s
        .polys
        .iter()
        .filter_map(|c| {
            let (r, p) = range(c)?;
            Some(
                Comparison::new(
                    c.label(),
                    "φ range (polygon) − φ range (disks)",
                    ensemble::difference(&r, &dr),
                    0.0,
                    Direction::Above,
                )
                .prior(p.hypot(dp))
                .taps(c.levels.iter().map(|l| l.n).min().unwrap_or(0)),
            )
        })
        .collect();
    if comps.is_empty() {
        return NARROW.not_tested("needs disks and polygons");
    }
    let mut ev = vec![format!("disks {:.4}", dr.value)];
    ev.extend(
        comps
            .iter()
            .map(|c| format!("{} {:.4}", c.who, c.estimate.value + dr.value)),
    );
    NARROW.decide(comps, None, list(&ev))
}

const TILERS: Spec = Spec {
    row: "6",
    claim: "triangles, squares and hexagons reach φ ≈ 1 at the lowest Γ (≥ 0.90, and > 0.05 above every non-tiler)",
    null: "some tiler's φ at the lowest Γ is not above 0.90, or not 0.05 above the best non-tiler",
    test: "per tiler: φ(lowest Γ) > 0.90 and φ(lowest Γ) − φ(best non-tiler) > 0.05",
};

fn tilers_near_one(s: &Shapes) -> Claim {
    if s.tilers.is_empty() {
        return TILERS.not_tested("no tiler runs");
    }
    let best = s
        .others
        .iter()
        .copied()
        .filter_map(|c| Some((c, c.lowest()?)))
        .max_by(|a, b| a.0.levels[a.1].mean().total_cmp(&b.0.levels[b.1].mean()));
    let mut comps = Vec::new();
    let mut ev = Vec::new();
    for t in &s.tilers {
        let Some(lo) = t.lowest() else { continue };
        ev.push(format!(
            "{} {:.4} at Γ {:.2}",
            t.label(),
            t.levels[lo].mean(),
            t.levels[lo].gamma
        ));
        comps.push(compare(
            t,
            t.label(),
            "φ at the lowest Γ",
            &[(lo, 1.0)],
            0.90,
            Direction::Above,
        ));
        if let Some((o, olo)) = best {
            let (a, pa) = t.contrast(&[(lo, 1.0)]);
            let (b, pb) = o.contrast(&[(olo, 1.0)]);
            comps.push(
                Comparison::new(
                    format!("{} − {}", t.label(), o.label()),
                    "φ(tiler) − φ(best non-tiler) at the lowest Γ",
                    ensemble::difference(&a, &b),
                    0.05,
                    Direction::Above,
                )
                .prior(pa.hypot(pb))
                .selected_from(s.others.len())
                .taps(t.levels[lo].n.min(o.levels[olo].n)),
            );
        }
    }
    if let Some((o, olo)) = best {
        ev.push(format!(
            "best non-tiler {} {:.4}",
            o.label(),
            o.levels[olo].mean()
        ));
    }
    TILERS.decide(comps, None, list(&ev))
}

const LIKE_DISKS: Spec = Spec {
    row: "7",
    claim: "the non-tiling polygons reach packing fractions similar to disks at low Γ (within 0.03)",
    null: "some non-tiler's φ at the lowest Γ differs from the disks' by 0.03 or more",
    test: "per non-tiler: |φ − φ(disks)| at the lowest Γ < 0.03",
};

fn others_like_disks(s: &Shapes) -> Claim {
    let Some((d, dlo)) = s.disk.and_then(|d| Some((d, d.lowest()?))) else {
        return LIKE_DISKS.not_tested("needs disks and a non-tiling polygon");
    };
    let (de, dp) = d.contrast(&[(dlo, 1.0)]);
    let comps: Vec<Comparison> = s
        .others
        .iter()
        .filter_map(|c| {
            let lo = c.lowest()?;
            let (e, p) = c.contrast(&[(lo, 1.0)]);
            Some(
                Comparison::new(
                    c.label(),
                    "|φ − φ(disks)| at the lowest Γ",
                    abs(ensemble::difference(&e, &de)),
                    0.03,
                    Direction::Below,
                )
                .prior(p.hypot(dp))
                .taps(c.levels[lo].n.min(d.levels[dlo].n)),
            )
        })
        .collect();
    if comps.is_empty() {
        return LIKE_DISKS.not_tested("needs disks and a non-tiling polygon");
    }
    let mut ev = vec![format!("disks {:.4}", de.value)];
    ev.extend(
        s.others
            .iter()
            .filter_map(|c| Some(format!("{} {:.4}", c.label(), c.levels[c.lowest()?].mean()))),
    );
    LIKE_DISKS.decide(comps, None, list(&ev))
}

/// The tolerance of a common Γ_min: 2 ΔΓ of the paper's schedule (ΔΓ ≈ 0.15).
pub const GAMMA_MIN_TOLERANCE: f64 = 0.3;

const GAMMA_MIN: Spec = Spec {
    row: "11",
    claim: "Γ_min is the same for every shape",
    null: "the Γ_min of two shapes differ by more than 0.3 (2 ΔΓ of the paper)",
    test: "Γ_min per pile from a parabola through the decreasing branch's lowest level and its neighbours; max − min over shapes < 0.3",
};

/// The vertex of the parabola through three points, clamped to their Γ range.
fn vertex(g: [f64; 3], p: [f64; 3]) -> f64 {
    let (a, b) = (g[1] - g[0], g[1] - g[2]);
    let (fa, fb) = (p[1] - p[0], p[1] - p[2]);
    let den = a * fb - b * fa;
    let v = if den.abs() > 1e-300 {
        g[1] - 0.5 * (a * a * fb - b * b * fa) / den
    } else {
        g[1]
    };
    v.clamp(g[0].min(g[2]), g[0].max(g[2]))
}

/// Γ_min of `c` (per pile, combined) and the half-width of its bracket, from the decreasing
/// branch; `None` when its lowest level is at an end.
fn gamma_min(c: &Curve) -> Option<(Estimate, f64)> {
    let down = c.branch(Branch::Down);
    let k = (0..down.len()).min_by(|&a, &b| {
        c.levels[down[a]]
            .mean()
            .total_cmp(&c.levels[down[b]].mean())
    })?;
    if k == 0 || k + 1 == down.len() {
        return None;
    }
    let idx = [down[k - 1], down[k], down[k + 1]];
    let g = idx.map(|i| c.levels[i].gamma);
    let e = c.per_pile(|p| {
        let phi = idx.map(|i| c.levels[i].piles[p].mean);
        let v = vertex(g, phi);
        // Within-pile error: the vertex's sensitivity to each level's mean × its SEM.
        let w = (0..3)
            .map(|j| {
                let h = 1e-6;
                let mut q = phi;
                q[j] += h;
                ((vertex(g, q) - v) / h * c.levels[idx[j]].piles[p].sem).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        (v, w)
    });
    Some((e, 0.5 * (g[2] - g[0]).abs().max(0.0)))
}

fn gamma_min_common(s: &Shapes) -> Claim {
    let found: Vec<(&Curve, Estimate, f64)> = s
        .all
        .iter()
        .filter_map(|c| {
            let (e, h) = gamma_min(c)?;
            Some((*c, e, h))
        })
        .collect();
    if found.len() < 2 {
        return GAMMA_MIN
            .not_tested("needs two shapes with an interior minimum on the decreasing branch");
    }
    let hi = found
        .iter()
        .max_by(|a, b| a.1.value.total_cmp(&b.1.value))
        .unwrap();
    let lo = found
        .iter()
        .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
        .unwrap();
    let spread = ensemble::difference(&hi.1, &lo.1);
    let cmp = Comparison::new(
        format!("{} − {}", hi.0.label(), lo.0.label()),
        "Γ_min spread over shapes (max − min)",
        spread,
        GAMMA_MIN_TOLERANCE,
        Direction::Below,
    )
    .selected_from(found.len())
    .taps(
        found
            .iter()
            .map(|f| f.0.levels.iter().map(|l| l.n).min().unwrap_or(0))
            .min()
            .unwrap_or(0),
    );
    let bracket = found.iter().map(|f| f.2).fold(0.0, f64::max);
    let grid = (bracket > GAMMA_MIN_TOLERANCE).then(|| {
        let (a, b) = found.iter().fold((f64::MAX, f64::MIN), |(a, b), f| {
            (a.min(f.1.value - f.2), b.max(f.1.value + f.2))
        });
        format!("levels ΔΓ ≤ {GAMMA_MIN_TOLERANCE} apart over Γ {a:.1}–{b:.1} (now up to {:.1} either side of the minima)", bracket)
    });
    let ev: Vec<String> = found
        .iter()
        .map(|f| format!("{} {:.2}", f.0.label(), f.1.value))
        .collect();
    let mut missing: Vec<String> = s
        .all
        .iter()
        .filter(|c| !found.iter().any(|f| std::ptr::eq(f.0, **c)))
        .map(|c| c.label())
        .collect();
    if !missing.is_empty() {
        missing.insert(0, "no interior minimum on the decreasing branch:".into());
    }
    GAMMA_MIN.decide(
        vec![cmp],
        grid,
        format!(
            "Γ_min {}{}",
            list(&ev),
            if missing.is_empty() {
                String::new()
            } else {
                format!("; {}", missing.join(" "))
            }
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vertex_of_a_parabola() {
        // φ = (Γ − 5)² through Γ = 4, 6, 8: vertex 5.
        assert!((vertex([4.0, 6.0, 8.0], [1.0, 1.0, 9.0]) - 5.0).abs() < 1e-12);
        // A straight line: the middle point; beyond the bracket: clamped.
        assert_eq!(vertex([4.0, 6.0, 8.0], [1.0, 1.0, 1.0]), 6.0);
        assert!(vertex([4.0, 6.0, 8.0], [1.0, 2.0, 3.0]) <= 8.0);
    }
}
