//! `polytap reproduce`: the paper's samples as one sweep — one run per shape on the preset's
//! schedule, plus independent N = 14 realizations on a fine schedule over Γ ∈ [2.8, 4.0] for
//! Fig. 4 — each in its own run directory, in parallel across runs, then the figures and the
//! summary. Re-running the same command resumes: finished runs are skipped, interrupted ones
//! continue from their checkpoints.
//!
//! Layout of the output directory:
//!
//! ```text
//! DIR/sweep.json          the plan: preset, runs (name, role, shape, seed, taps, particles)
//! DIR/runs/<name>/        one run directory per run (see run.rs)
//! DIR/figures/fig1..5.*   SVG, PNG and the CSV behind each figure
//! DIR/summary.md, .json   the paper's claims checked against the data
//! ```

use crate::report::{self, figures, summary};
use crate::run::{RunEnd, RunOptions};
use crate::rundir::RunError;
use crate::scene::{Ramp, Scene, ShapeSpec};
use crate::shape::{MAX_POLYGON_SIDES, MIN_POLYGON_SIDES};
use crate::sweep::{self, Job, JobOutcome};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The fine Γ schedule of the Fig. 4 runs for a preset: (ramp, taps per level, averaged).
fn fine_schedule(preset: &str) -> (Ramp, i64, i64) {
    match preset {
        // The paper does not give its fine ΔΓ; 0.05 gives 25 levels per branch over
        // [2.8, 4.0] at the paper's 250 taps per level (150 averaged).
        "paper" => (
            Ramp {
                from: 4.0,
                to: 2.8,
                step: 0.05,
                back: true,
            },
            250,
            150,
        ),
        "tiny" => (
            Ramp {
                from: 3.4,
                to: 2.8,
                step: 0.3,
                back: true,
            },
            2,
            1,
        ),
        _ => (
            Ramp {
                from: 4.0,
                to: 2.8,
                step: 0.3,
                back: true,
            },
            6,
            4,
        ),
    }
}

/// The default shapes of a preset.
pub fn default_shapes(preset: &str) -> Vec<ShapeSpec> {
    match preset {
        "paper" => (3..=20)
            .map(ShapeSpec::Sides)
            .chain([ShapeSpec::Name("disk".into())])
            .collect(),
        "tiny" => vec![ShapeSpec::Sides(4), ShapeSpec::Name("disk".into())],
        _ => [3, 4, 5, 6, 14]
            .into_iter()
            .map(ShapeSpec::Sides)
            .chain([ShapeSpec::Name("disk".into())])
            .collect(),
    }
}

/// Parse `--shapes 3,4,5,disk`.
pub fn parse_shapes(s: &str) -> Result<Vec<ShapeSpec>, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let spec = ShapeSpec::parse_cli(part)
            .map_err(|_| format!("--shapes: {part:?} is not a shape (allowed: numbers of sides {MIN_POLYGON_SIDES}..={MAX_POLYGON_SIDES} and \"disk\", comma-separated)"))?;
        if let ShapeSpec::Sides(n) = spec {
            if n < MIN_POLYGON_SIDES as i64 || n > MAX_POLYGON_SIDES as i64 {
                return Err(format!(
                    "--shapes: {n} sides is out of range (allowed: {MIN_POLYGON_SIDES}..={MAX_POLYGON_SIDES}, or \"disk\")"
                ));
            }
        }
        if !out.contains(&spec) {
            out.push(spec);
        }
    }
    if out.is_empty() {
        return Err("--shapes: no shapes given".into());
    }
    Ok(out)
}

fn slug(spec: &ShapeSpec) -> String {
    match spec {
        ShapeSpec::Sides(n) => format!("n{n:02}"),
        ShapeSpec::Name(_) => "disk".into(),
    }
}

#[derive(Serialize, Deserialize)]
struct PlanEntry {
    name: String,
    role: String,
    shape: String,
    seed: u64,
    taps: u64,
    /// Absent in plans written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    particles: Option<i64>,
}

#[derive(Serialize, Deserialize)]
struct PlanFile {
    preset: String,
    runs: Vec<PlanEntry>,
}

/// The sweep for a preset: the coarse runs of `shapes`, and `realizations` fine N = 14 runs,
/// each with `particles` particles if given (the preset's otherwise).
pub fn plan(
    preset: &str,
    shapes: &[ShapeSpec],
    realizations: u32,
    particles: Option<i64>,
    out: &Path,
) -> Result<Vec<Job>, String> {
    let base = Scene::preset(preset).map_err(|e| e.to_string())?;
    let mut jobs = Vec::new();
    for (i, spec) in shapes.iter().enumerate() {
        let mut s = base.clone();
        s.particles.shape = spec.clone();
        // The i-th shape of --shapes gets seed base + i. (Seeding by shape, base + N, would let
        // sweeps of different shape lists share runs; trying it exposed the deep-contact
        // warm-start collapse fixed in contact.rs. Not changed yet: it renews every sample.)
        s.preparation.seed = base.preparation.seed + i as u64;
        if preset == "paper" && matches!(spec, ShapeSpec::Name(_)) {
            // The paper ran disks on the decreasing branch only.
            if let Some(r) = &mut s.protocol.ramp {
                r.back = false;
            }
        }
        s.validate()
            .map_err(|e| format!("run {}: {e}", slug(spec)))?;
        let name = slug(spec);
        jobs.push(Job {
            dir: out.join("runs").join(&name),
            name,
            scene: s,
        });
    }
    let (ramp, taps, avg) = fine_schedule(preset);
    for r in 1..=realizations {
        let mut s = base.clone();
        s.particles.shape = ShapeSpec::Sides(14);
        s.preparation.seed = base.preparation.seed + 1000 + r as u64;
        s.protocol.ramp = Some(ramp.clone());
        s.protocol.levels = None;
        s.protocol.taps_per_level = taps;
        s.protocol.average_last = avg;
        s.validate().map_err(|e| format!("fine run {r}: {e}"))?;
        let name = format!("n14-fine-{r}");
        jobs.push(Job {
            dir: out.join("runs").join(&name),
            name,
            scene: s,
        });
    }
    if let Some(n) = particles {
        for j in &mut jobs {
            j.scene.particles.count = n;
            j.scene
                .validate()
                .map_err(|e| format!("--particles {n}: {e}"))?;
        }
    }
    Ok(jobs)
}

/// Refuse, before anything is written or run, an output directory that holds another sweep:
/// a `sweep.json` of another preset or particle count (its figures would mix the two), or a
/// run directory of the plan's whose scene is not the plan's (a finished one would be taken
/// as done, an unfinished one continued). The same sweep again, or with more shapes, passes.
pub fn check_existing(preset: &str, jobs: &[Job], out: &Path) -> Result<(), String> {
    let plan_path = out.join("sweep.json");
    let remedy = "choose another --out, or remove it";
    if plan_path.exists() {
        let old: PlanFile = std::fs::read_to_string(&plan_path)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
            .map_err(|e| {
                format!(
                    "{} is not a polytap sweep plan ({e}): {remedy}",
                    plan_path.display()
                )
            })?;
        if old.preset != preset {
            return Err(format!(
                "{} holds a sweep of the {:?} preset, not {preset:?}: {remedy}",
                out.display(),
                old.preset
            ));
        }
        let count = jobs.first().map(|j| j.scene.particles.count);
        if let Some(n) = old
            .runs
            .iter()
            .find_map(|r| r.particles)
            .filter(|n| Some(*n) != count)
        {
            return Err(format!(
                "{} holds a sweep of {n} particles per run, not {}: {remedy}",
                out.display(),
                count.unwrap_or(0)
            ));
        }
    }
    for j in jobs {
        if !j.dir.join(crate::rundir::SCENE_FILE).exists() {
            continue;
        }
        match crate::rundir::read_scene(&j.dir) {
            Ok(existing) if existing == j.scene => {}
            Ok(_) => {
                return Err(format!(
                    "{} holds a run of another scene than this sweep's {}: {remedy}",
                    j.dir.display(),
                    j.name
                ));
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    Ok(())
}

/// Write `sweep.json`: the plan's preset and runs (call `check_existing` first).
pub fn write_plan_file(preset: &str, jobs: &[Job], out: &Path) -> Result<(), String> {
    let file = PlanFile {
        preset: preset.into(),
        runs: jobs
            .iter()
            .map(|j| PlanEntry {
                name: j.name.clone(),
                role: if j.name.contains("-fine-") {
                    "fine".into()
                } else {
                    "coarse".into()
                },
                shape: j.scene.particles.shape.label(),
                seed: j.scene.preparation.seed,
                taps: j.scene.schedule().total_taps(),
                particles: Some(j.scene.particles.count),
            })
            .collect(),
    };
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let text = serde_json::to_string_pretty(&file).expect("plan serialises");
    std::fs::write(out.join("sweep.json"), format!("{text}\n"))
        .map_err(|e| format!("cannot write {}: {e}", out.join("sweep.json").display()))
}

/// How a reproduce ended.
#[derive(Debug)]
pub enum ReproduceEnd {
    Done { figures: Vec<PathBuf> },
    Interrupted,
    Failed(Vec<String>),
}

/// Run the sweep (resuming what is there) and, when every run is done, write figures and
/// summary.
pub fn reproduce(
    preset: &str,
    shapes: &[ShapeSpec],
    realizations: u32,
    particles: Option<i64>,
    out: &Path,
    workers: usize,
    opts: &RunOptions,
) -> Result<ReproduceEnd, RunError> {
    let jobs = plan(preset, shapes, realizations, particles, out).map_err(RunError::Input)?;
    check_existing(preset, &jobs, out).map_err(RunError::Input)?;
    write_plan_file(preset, &jobs, out).map_err(RunError::Failed)?;
    if !opts.quiet {
        let plural =
            |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        eprintln!(
            "reproduce --preset {preset}: {} + {}, {}, into {}",
            plural(shapes.len(), "shape", "shapes"),
            plural(realizations as usize, "fine N = 14 run", "fine N = 14 runs"),
            plural(workers, "worker", "workers"),
            out.display()
        );
    }
    let outcomes = sweep::run_jobs(&jobs, workers, opts);
    let mut failures = Vec::new();
    let mut interrupted = false;
    for (job, o) in jobs.iter().zip(&outcomes) {
        match o {
            JobOutcome::Skipped | JobOutcome::Ran(RunEnd::Finished) => {}
            JobOutcome::Ran(_) => interrupted = true,
            JobOutcome::Failed(RunError::Input(m)) => {
                return Err(RunError::Input(format!("run {}: {m}", job.name)));
            }
            JobOutcome::Failed(RunError::Failed(m)) => {
                failures.push(format!("run {}: {m}", job.name))
            }
        }
    }
    if !failures.is_empty() {
        return Ok(ReproduceEnd::Failed(failures));
    }
    if interrupted {
        return Ok(ReproduceEnd::Interrupted);
    }
    let figures = write_reports(
        out,
        out,
        &format!("polytap reproduce --preset {preset}: summary"),
    )?;
    Ok(ReproduceEnd::Done { figures })
}

/// Figures (into `out/figures`) and summary (into `out`) from the runs under `from`.
pub fn write_reports(from: &Path, out: &Path, title: &str) -> Result<Vec<PathBuf>, RunError> {
    let runs = report::load_runs(from)?;
    let files = figures::write_all(&runs, &out.join("figures")).map_err(RunError::Failed)?;
    let s = summary::summarise_runs(&runs);
    let md = summary::to_markdown(&s, title);
    std::fs::write(out.join("summary.md"), md)
        .map_err(|e| RunError::Failed(format!("cannot write summary.md: {e}")))?;
    let json = serde_json::to_string_pretty(&s).expect("summary serialises");
    std::fs::write(out.join("summary.json"), format!("{json}\n"))
        .map_err(|e| RunError::Failed(format!("cannot write summary.json: {e}")))?;
    Ok(files)
}
