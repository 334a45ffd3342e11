//! The calibrated yardstick of `peers/FIDELITY.md`: how surprising a comparison of two engines
//! cell by cell is, given how its errors were estimated.
//!
//! The fidelity runs (`peers/fidelity-data/`, written by `peers/src/fidelity.rs`, which owns
//! the format: a header line `# engine=… shape=… seed=… levels=… taps=…`, a column line, then
//! one row per tap `level,gamma,tap,phi,…`, level −1 the settling) give per engine, shape and
//! Γ one value per seed: the mean φ of the last `keep` taps of the level. A cell is scored by
//! `stats::two_sample_z` (difference over the combined standard error over seeds), a
//! comparison by Σz² over its cells and the number of cells with |z| > 2. With 3 seeds per
//! engine z is Student's t with 4 degrees of freedom, not normal, so the normal yardstick
//! ("Σz² ≈ cells ± √(2 cells)", 5 % beyond 2) is wrong; the null here is the Monte Carlo
//! of the statistic as computed (`stats::z_null_normal`), with the permutation null
//! (`stats::z_null_permutation`) beside it. The smallest difference each cell can detect
//! (80 % power at the 5 % level) is `stats::detectable_shift` times the cell's seed-to-seed
//! standard deviation. `examples/fidelity_null.rs` prints the block FIDELITY.md shows;
//! `tests/fidelity_null.rs` checks FIDELITY.md against the committed runs.
#![allow(clippy::float_arithmetic)]

use super::stats::{self, ZNull};
use std::fmt::Write as _;
use std::path::Path;

/// Monte-Carlo draws behind every null and power figure (fixed seeds: the same text each time).
pub const TRIALS: usize = 20_000;

/// One engine's runs: per shape (in the order shapes sort: by number of sides, disks last),
/// per level, one value per seed.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineRuns {
    pub label: String,
    pub levels: Vec<f64>,
    /// (shape, per level: the seeds' means over the kept taps, by seed).
    pub shapes: Vec<(String, Vec<Vec<f64>>)>,
}

fn shape_key(s: &str) -> (u32, String) {
    s.parse::<u32>()
        .map_or((u32::MAX, s.to_string()), |n| (n, String::new()))
}

/// Read every `*.csv` of `dir` (one engine's runs), each run's level means over its last `keep`
/// taps. Errors name the file and what is wrong.
pub fn read_engine(dir: &Path, keep: usize) -> Result<EngineRuns, String> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let mut label = None;
    let mut levels: Option<Vec<f64>> = None;
    let mut runs: Vec<(String, u64, Vec<f64>)> = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
        let head = text.lines().next().unwrap_or("");
        let field = |k: &str| {
            head.split_whitespace()
                .find_map(|w| w.strip_prefix(&format!("{k}=")))
                .map(str::to_string)
                .ok_or_else(|| format!("{}: no {k}= in the header line", f.display()))
        };
        let lv: Vec<f64> = field("levels")?
            .split(',')
            .map(|g| {
                g.parse()
                    .map_err(|_| format!("{}: levels {g:?}", f.display()))
            })
            .collect::<Result<_, _>>()?;
        match &levels {
            None => levels = Some(lv.clone()),
            Some(l) if *l != lv => {
                return Err(format!(
                    "{}: levels differ from the other runs'",
                    f.display()
                ));
            }
            Some(_) => {}
        }
        label = Some(field("engine")?);
        let seed: u64 = field("seed")?
            .parse()
            .map_err(|_| format!("{}: bad seed", f.display()))?;
        let mut phi: Vec<Vec<f64>> = vec![Vec::new(); lv.len()];
        for (i, line) in text.lines().enumerate().skip(2) {
            let cols: Vec<&str> = line.split(',').collect();
            let bad = || format!("{}: line {}: not a tap row", f.display(), i + 1);
            let level: i64 = cols.first().and_then(|x| x.parse().ok()).ok_or_else(bad)?;
            let p: f64 = cols.get(3).and_then(|x| x.parse().ok()).ok_or_else(bad)?;
            if level >= 0 {
                phi.get_mut(level as usize).ok_or_else(bad)?.push(p);
            }
        }
        let means = phi
            .iter()
            .map(|p| {
                let k = &p[p.len().saturating_sub(keep)..];
                k.iter().sum::<f64>() / k.len() as f64
            })
            .collect();
        runs.push((field("shape")?, seed, means));
    }
    let (Some(label), Some(levels)) = (label, levels) else {
        return Err(format!("{}: no runs (*.csv)", dir.display()));
    };
    runs.sort_by(|a, b| shape_key(&a.0).cmp(&shape_key(&b.0)).then(a.1.cmp(&b.1)));
    let mut shapes: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    for (shape, _, means) in runs {
        if shapes.last().is_none_or(|(s, _)| *s != shape) {
            shapes.push((shape.clone(), vec![Vec::new(); levels.len()]));
        }
        let cur = &mut shapes.last_mut().expect("pushed").1;
        for (l, m) in means.into_iter().enumerate() {
            cur[l].push(m);
        }
    }
    Ok(EngineRuns {
        label,
        levels,
        shapes,
    })
}

/// One cell compared: shape, Γ, the reference's and the other engine's seed values.
#[derive(Clone, Debug, PartialEq)]
pub struct CellPair {
    pub shape: String,
    pub gamma: f64,
    pub reference: Vec<f64>,
    pub other: Vec<f64>,
}

impl CellPair {
    pub fn z(&self) -> f64 {
        stats::two_sample_z(&self.reference, &self.other)
    }
    /// The seed-to-seed standard deviation, pooled over the two engines (equal spreads: the
    /// null's assumption).
    pub fn sigma(&self) -> f64 {
        let var = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64
        };
        let (na, nb) = (self.reference.len() as f64, self.other.len() as f64);
        (((na - 1.0) * var(&self.reference) + (nb - 1.0) * var(&self.other)) / (na + nb - 2.0))
            .sqrt()
    }
}

/// The cells both engines ran (shape and Γ), with at least two seeds on each side.
pub fn pair_cells(reference: &EngineRuns, other: &EngineRuns) -> Vec<CellPair> {
    let mut cells = Vec::new();
    for (shape, theirs) in &other.shapes {
        let Some((_, ours)) = reference.shapes.iter().find(|(s, _)| s == shape) else {
            continue;
        };
        for (l, &gamma) in other.levels.iter().enumerate() {
            let Some(rl) = reference.levels.iter().position(|&g| g == gamma) else {
                continue;
            };
            let (a, b) = (&ours[rl], &theirs[l]);
            if a.len() >= 2 && b.len() >= 2 {
                cells.push(CellPair {
                    shape: shape.clone(),
                    gamma,
                    reference: a.clone(),
                    other: b.clone(),
                });
            }
        }
    }
    cells
}

/// One comparison scored against its calibrated null.
#[derive(Clone, Debug)]
pub struct Scored {
    pub cells: Vec<CellPair>,
    pub sum_z2: f64,
    pub beyond: usize,
    pub null: ZNull,
    pub permutation: ZNull,
}

/// Score a comparison: Σz², cells beyond 2, the normal Monte-Carlo null for its seed counts
/// and the permutation null of its own values.
pub fn score(cells: Vec<CellPair>) -> Scored {
    let zs: Vec<f64> = cells.iter().map(CellPair::z).collect();
    let sizes: Vec<(usize, usize)> = cells
        .iter()
        .map(|c| (c.reference.len(), c.other.len()))
        .collect();
    let values: Vec<(Vec<f64>, Vec<f64>)> = cells
        .iter()
        .map(|c| (c.reference.clone(), c.other.clone()))
        .collect();
    Scored {
        sum_z2: zs.iter().map(|z| z * z).sum(),
        beyond: zs.iter().filter(|z| z.abs() > 2.0).count(),
        null: stats::z_null_normal(&sizes, TRIALS, 34),
        permutation: stats::z_null_permutation(&values, TRIALS, 34),
        cells,
    }
}

/// Seed counts as a table shows them: "3", or "9 / 5" when they differ, or a range.
fn seeds(cells: &[CellPair]) -> String {
    let mut v: Vec<(usize, usize)> = cells
        .iter()
        .map(|c| (c.reference.len(), c.other.len()))
        .collect();
    v.sort_unstable();
    v.dedup();
    v.iter()
        .map(|&(a, b)| {
            if a == b {
                format!("{a}")
            } else {
                format!("{a} / {b}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A p-value as a table shows it: two significant digits, "< 0.0001" beyond the draws.
fn p(x: f64) -> String {
    if x <= 0.0 {
        format!("< {}", 1.0 / TRIALS as f64)
    } else if x < 0.01 {
        format!("{x:.4}")
    } else {
        format!("{x:.2}")
    }
}

/// One row of the yardstick table.
pub fn row(data: &str, s: &Scored, reference: &str, other: &str) -> String {
    format!(
        "| {data} | `{other}` − `{reference}` | {} ({}) | {:.1} | {:.0} ({:.0}–{:.0}) | {} | {} | {} ({:.1}) | {} |",
        s.cells.len(),
        seeds(&s.cells),
        s.sum_z2,
        s.null.sum_quantile(0.5),
        s.null.sum_quantile(0.05),
        s.null.sum_quantile(0.95),
        p(s.null.p_sum(s.sum_z2)),
        p(s.permutation.p_sum(s.sum_z2)),
        s.beyond,
        s.null.mean_beyond(),
        p(s.null.p_beyond(s.beyond)),
    )
}

/// The header of the yardstick table.
pub const TABLE_HEAD: &str = "| data | comparison | cells (seeds per engine) | Σz² | null median (5–95 %) | p | p, permutation | beyond 2 SE (null mean) | p, beyond |\n|---|---|---|---|---|---|---|---|---|";

/// Seeds per engine tried when saying how many would resolve a difference.
const SEED_COUNTS: [usize; 14] = [3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 48, 64, 96];

/// Per Γ of `s`'s cells: the smallest difference detectable with their seeds (80 % power, 5 %
/// level, each cell's pooled seed-to-seed σ): the median and the range over shapes; and the
/// seeds per engine that would detect `target` in the median and in the worst shape.
pub fn detectable(s: &Scored, target: f64) -> String {
    let mut k_cache: Vec<(usize, f64)> = Vec::new();
    let mut k = |n: usize| -> f64 {
        if let Some(&(_, v)) = k_cache.iter().find(|(m, _)| *m == n) {
            return v;
        }
        let v = stats::detectable_shift(n, n, 0.05, 0.8, TRIALS / 4);
        k_cache.push((n, v));
        v
    };
    let mut gammas: Vec<f64> = s.cells.iter().map(|c| c.gamma).collect();
    gammas.sort_by(|a, b| b.total_cmp(a));
    gammas.dedup();
    let mut out = format!(
        "| Γ | smallest detectable difference, median shape (range) | seed-to-seed σ, median (range) | seeds per engine to detect {target}: median shape, worst shape |\n|---|---|---|---|\n"
    );
    for g in gammas {
        let cells: Vec<&CellPair> = s.cells.iter().filter(|c| c.gamma == g).collect();
        let mut d: Vec<f64> = cells
            .iter()
            .map(|c| {
                let n = c.reference.len().min(c.other.len());
                k(n) * c.sigma()
            })
            .collect();
        let mut sig: Vec<f64> = cells.iter().map(|c| c.sigma()).collect();
        d.sort_by(f64::total_cmp);
        sig.sort_by(f64::total_cmp);
        let med = |v: &[f64]| v[v.len() / 2];
        let needed = |sigma: f64, k: &mut dyn FnMut(usize) -> f64| -> String {
            SEED_COUNTS
                .iter()
                .find(|&&n| k(n) * sigma <= target)
                .map_or(format!("> {}", SEED_COUNTS[SEED_COUNTS.len() - 1]), |n| {
                    n.to_string()
                })
        };
        let _ = writeln!(
            out,
            "| {g} | {:.4} ({:.4}–{:.4}) | {:.4} ({:.4}–{:.4}) | {}, {} |",
            med(&d),
            d[0],
            d[d.len() - 1],
            med(&sig),
            sig[0],
            sig[sig.len() - 1],
            needed(med(&sig), &mut k),
            needed(sig[sig.len() - 1], &mut k),
        );
    }
    out
}

/// The comparisons FIDELITY.md decides on Σz², as (data directory under `fidelity-data/`,
/// reference engine's directory, other engine's directory).
pub const COMPARISONS: [(&str, &str, &str); 12] = [
    ("final", "box2d", "polytap"),
    ("final", "box2d", "polytap_solver.deep_warm_start=false"),
    ("before", "box2d", "polytap@65d20ca"),
    (
        "diagnostics",
        "box2d",
        "polytap@65d20ca_solver.contact_margin=0",
    ),
    (
        "diagnostics",
        "box2d",
        "polytap@65d20ca_solver.contact_margin=0_solver.deep_warm_start=false",
    ),
    ("diagnostics", "box2d", "box2d_sleep=off"),
    ("diagnostics", "box2d", "box2d_ccd=off"),
    ("high", "box2d", "polytap"),
    ("high", "box2d", "polytap_solver.deep_warm_start=false"),
    ("high", "box2d", "polytap-side-planes+skins"),
    ("high", "box2d", "polytap-reverse-order"),
    ("high", "box2d", "box2d_double=on"),
];

/// The block FIDELITY.md shows: every comparison of `COMPARISONS` under `root`
/// (`peers/fidelity-data`) against its calibrated null, and the smallest detectable difference
/// per Γ of the final comparison (polytap's `paper` preset against Box2D 2.3.1).
pub fn yardstick(root: &Path, keep: usize) -> Result<String, String> {
    let mut s = format!(
        "Each run's level value is its mean φ over the last {keep} taps; a cell's z is the difference of the seed means over the combined standard error over seeds; the null is \"the engines agree\" (each cell's seed values of both engines from one normal law), simulated {TRIALS} times with the comparison's own seed counts; p is the fraction of null comparisons with a Σz² (or a count beyond 2 SE) at least the observed one; the permutation null relabels each cell's pooled seed values at random (no normal law assumed). Computed by `src/tradeoff/fidelity.rs` from the committed runs (`cargo run --release --example fidelity_null -- --doc peers/FIDELITY.md` writes this block).\n\n{TABLE_HEAD}\n"
    );
    let mut final_scored = None;
    for (data, reference, other) in COMPARISONS {
        let dir = root.join(data);
        let (a, b) = (
            read_engine(&dir.join(reference), keep)?,
            read_engine(&dir.join(other), keep)?,
        );
        let scored = score(pair_cells(&a, &b));
        let _ = writeln!(s, "{}", row(data, &scored, &a.label, &b.label));
        if data == "final" && other == "polytap" {
            final_scored = Some(scored);
        }
    }
    if let Some(f) = final_scored {
        let _ = write!(
            s,
            "\nWhat the final comparison (`polytap` − `box2d`, 3 seeds per engine) can detect, per Γ (80 % power at the 5 % level of its own null, each cell's seed-to-seed σ pooled over both engines; σ from 3 + 3 seeds is itself uncertain by a factor of about 2):\n\n{}",
            detectable(&f, 0.01)
        );
    }
    Ok(s)
}

/// Between these lines of FIDELITY.md stands the generated block.
pub const DOC_BEGIN: &str = "<!-- calibrated yardstick begin -->";
pub const DOC_END: &str = "<!-- calibrated yardstick end -->";
