//! `polytap reproduce`: the paper's samples as one sweep — one run per shape on the preset's
//! schedule, plus independent N = 14 realizations on a fine schedule over Γ ∈ [2.8, 4.0] for
//! Fig. 4 (and, if the preset's sweep plan says so, fine runs of other shapes and long anneals
//! at one Γ) — each in its own run directory, in parallel across runs, then the figures and the
//! summary. Re-running the same command resumes: finished runs are skipped, interrupted ones
//! continue from their checkpoints.
//!
//! Layout of the output directory:
//!
//! ```text
//! DIR/sweep.json          the plan: preset, runs (name, role, shape, seed, taps, particles; sweep.rs)
//! DIR/runs/<name>/        one run directory per run (see run.rs)
//! DIR/figures/fig1..6.*   SVG, PNG and the CSV behind each figure (6: stress vs φ, beyond the paper)
//! DIR/summary.md, .json   the paper's claims checked against the data
//! ```

use crate::config::SolverKind;
use crate::outpath;
use crate::report::{self, figures, summary};
use crate::run::{RunEnd, RunOptions};
use crate::rundir::RunError;
use crate::scene::{Ramp, Scene, ShapeSpec};
use crate::sweep::{self, Job, JobOutcome, Manifest, Role};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The sweep plans of the built-in presets, embedded: `scenes/<preset>.sweep.toml`.
const SWEEP_PLANS: [(&str, &str); 4] = [
    ("paper", include_str!("../scenes/paper.sweep.toml")),
    ("quick", include_str!("../scenes/quick.sweep.toml")),
    ("survey", include_str!("../scenes/survey.sweep.toml")),
    ("tiny", include_str!("../scenes/tiny.sweep.toml")),
];

/// What a preset's sweep runs beside its scene: the shapes of the coarse runs, which of them
/// go down the Γ ramp only, and the fine runs of Fig. 4. Data, in `scenes/<preset>.sweep.toml`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPlan {
    /// Independent piles per shape (1 to [`MAX_PILES`]; default 1): pile k (1-based) of every
    /// run gets its seed + 10 000·(k − 1), so pile 1 is the run a one-pile sweep makes (see
    /// [`plan`]).
    #[serde(default = "one_pile")]
    pub piles: i64,
    /// One coarse run per shape; the i-th gets the preset's seed + i.
    pub shapes: Vec<ShapeSpec>,
    /// Shapes run on the decreasing branch only (the paper ran disks so).
    #[serde(default)]
    pub decreasing_only: Vec<ShapeSpec>,
    pub fine: FinePlan,
    /// Slow anneals at one low Γ (the tilers' approach to φ ≈ 1), if the preset has any.
    #[serde(default)]
    pub anneal: Option<AnnealPlan>,
}

/// The fine runs: realization r of `shape` gets the preset's seed + `seed_offset` + r and this
/// schedule.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinePlan {
    pub shape: ShapeSpec,
    pub seed_offset: u64,
    pub taps_per_level: i64,
    pub average_last: i64,
    pub ramp: Ramp,
    /// Other shapes run once each on the same fine schedule (the transition's onset: N = 12,
    /// 13, 16, 20 beside Fig. 4's N = 14), as realization 1 with seed + `seed_offset` + 100·k
    /// for the k-th (1-based).
    #[serde(default)]
    pub also: Vec<ShapeSpec>,
}

/// Anneal runs: each shape tapped `taps` times at one Γ (seed + `seed_offset` + i for the
/// i-th shape), the last `average_last` averaged.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnealPlan {
    pub shapes: Vec<ShapeSpec>,
    pub gamma: f64,
    pub taps: i64,
    pub average_last: i64,
    pub seed_offset: u64,
}

fn one_pile() -> i64 {
    1
}

/// The most piles per shape a sweep may run (and realizations of the fine shape): the seeds
/// of pile k are offset by 10 000·(k − 1), and the fine runs' by up to 100 per shape within
/// each block of 10 000, so these stay distinct.
pub const MAX_PILES: i64 = 99;

/// The seed offset between pile k and pile k + 1 of a run.
pub const PILE_SEED_STRIDE: u64 = 10_000;

/// `piles` checked against its range, for the plan's key or the `--piles` flag (`what`).
pub fn check_piles(piles: i64, what: &str) -> Result<u32, String> {
    if (1..=MAX_PILES).contains(&piles) {
        Ok(piles as u32)
    } else {
        Err(format!(
            "{what} = {piles} is not a number of piles (allowed: 1 to {MAX_PILES})"
        ))
    }
}

/// A built-in preset's sweep plan.
pub fn sweep_plan(preset: &str) -> Result<SweepPlan, String> {
    parse_sweep_plan(preset, sweep_plan_text(preset)?)
}

/// A sweep plan's text parsed and checked (`preset` names it in errors).
pub fn parse_sweep_plan(preset: &str, text: &str) -> Result<SweepPlan, String> {
    let plan: SweepPlan =
        toml::from_str(text).map_err(|e| format!("scenes/{preset}.sweep.toml: {e}"))?;
    check_piles(plan.piles, &format!("scenes/{preset}.sweep.toml: piles"))?;
    Ok(plan)
}

/// A built-in preset's sweep plan as embedded.
fn sweep_plan_text(preset: &str) -> Result<&'static str, String> {
    let (_, text) = SWEEP_PLANS
        .iter()
        .find(|(n, _)| *n == preset)
        .ok_or_else(|| {
            let names: Vec<&str> = SWEEP_PLANS.iter().map(|(n, _)| *n).collect();
            format!(
                "--preset {} has no sweep plan (allowed: {})",
                crate::scene::clip(preset),
                names.join(", ")
            )
        })?;
    Ok(text)
}

/// The default shapes of a preset's sweep.
pub fn default_shapes(preset: &str) -> Result<Vec<ShapeSpec>, String> {
    Ok(sweep_plan(preset)?.shapes)
}

/// Parse `--shapes 3,4,5,disk`.
pub fn parse_shapes(s: &str) -> Result<Vec<ShapeSpec>, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let spec = match part.parse::<i64>() {
            Ok(n) => ShapeSpec::sides(n),
            Err(_) => ShapeSpec::named(part),
        }
        .map_err(|e| format!("--shapes: {e}; comma-separated"))?;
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
        ShapeSpec::Disk => "disk".into(),
    }
}

/// What the command line chooses of a preset's sweep: the coarse runs' shapes, the number of
/// N = 14 fine realizations, and optionally every run's particle count and contact solver.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepChoice {
    pub shapes: Vec<ShapeSpec>,
    pub realizations: u32,
    pub particles: Option<i64>,
    /// Every run under this solver instead of the preset's (`Scene::use_solver`).
    pub solver: Option<SolverKind>,
    /// Independent piles per shape instead of the plan's `piles` (`--piles`).
    pub piles: Option<u32>,
}

impl SweepChoice {
    /// The preset's own sweep with `realizations` fine N = 14 runs.
    pub fn preset(preset: &str, realizations: u32) -> Result<SweepChoice, String> {
        Ok(SweepChoice {
            shapes: default_shapes(preset)?,
            realizations,
            particles: None,
            solver: None,
            piles: None,
        })
    }
}

/// The sweep for a preset: the coarse runs of `choice.shapes`, `choice.realizations` fine
/// N = 14 runs, the sweep plan's other fine runs and its anneals, each with the chosen particle
/// count and solver if given (the preset's otherwise).
///
/// With K piles (`choice.piles`, else the plan's `piles`), every coarse run, every other fine
/// shape and every anneal is run K times: pile k (1-based) gets the one-pile seed +
/// 10 000·(k − 1) and the name `<run>-p<k>` (pile 1 keeps the one-pile name, so a one-pile
/// sweep's runs are pile 1 of a K-pile sweep of the same preset, and K = 1 plans exactly the
/// runs it always planned); the fine N = 14 shape gets max(realizations, K) realizations.
pub fn plan(preset: &str, choice: &SweepChoice, out: &Path) -> Result<Vec<Job>, String> {
    let (shapes, particles) = (&choice.shapes, choice.particles);
    let sweep = sweep_plan(preset)?;
    let piles = match choice.piles {
        Some(k) => check_piles(i64::from(k), "--piles")?,
        None => sweep.piles as u32,
    };
    if i64::from(choice.realizations) > MAX_PILES {
        return Err(format!(
            "--realizations {} is too many (allowed: 0 to {MAX_PILES})",
            choice.realizations
        ));
    }
    let realizations = choice.realizations.max(if piles > 1 { piles } else { 0 });
    // Pile k of a run: its seed offset and its name.
    let pile_seed = |k: u32| PILE_SEED_STRIDE * u64::from(k - 1);
    let pile_name = |name: &str, k: u32| {
        if k == 1 {
            name.to_string()
        } else {
            format!("{name}-p{k}")
        }
    };
    let pile_of = |k: u32| (piles > 1).then_some(k);
    let mut base = Scene::preset(preset)
        .map_err(|e| e.to_string())?
        .into_scene();
    if let Some(kind) = choice.solver {
        base.use_solver(kind);
    }
    // Each run's scene is checked once, after --particles (which names itself in the error).
    let check = |mut s: Scene, run: String| match particles {
        Some(n) => {
            s.particles.count = n;
            s.check().map_err(|e| format!("--particles {n}: {e}"))
        }
        None => s.check().map_err(|e| format!("{run}: {e}")),
    };
    let mut jobs = Vec::new();
    for (i, spec) in shapes.iter().enumerate() {
        let mut s = base.clone();
        s.particles.shape = *spec;
        // The i-th shape of --shapes gets seed base + i. (Seeding by shape, base + N, would let
        // sweeps of different shape lists share runs; trying it exposed the deep-contact
        // warm-start collapse fixed in contact.rs. Not changed yet: it renews every sample.)
        s.preparation.seed = base.preparation.seed + i as u64;
        if sweep.decreasing_only.contains(spec) {
            if let Some(r) = &mut s.protocol.ramp {
                r.back = false;
            }
            // An explicit list: up to its lowest Γ (where the increasing branch starts).
            if let Some(l) = &mut s.protocol.levels {
                if let Some(k) = (1..l.len()).find(|&k| l[k] > l[k - 1]) {
                    l.truncate(k);
                }
            }
        }
        for k in 1..=piles {
            let mut s = s.clone();
            s.preparation.seed += pile_seed(k);
            let name = pile_name(&slug(spec), k);
            jobs.push(Job {
                dir: out.join("runs").join(&name),
                scene: check(s, format!("run {name}"))?,
                name,
                role: Role::Coarse,
                pile: pile_of(k),
            });
        }
    }
    let fine = &sweep.fine;
    let fine_runs = (1..=realizations)
        .map(|r| (fine.shape, r, fine.seed_offset + u64::from(r)))
        .chain((fine.also.iter().enumerate()).flat_map(|(k, spec)| {
            (1..=piles).map(move |r| {
                let offset = fine.seed_offset + 100 * (k as u64 + 1);
                (*spec, r, offset + PILE_SEED_STRIDE * u64::from(r - 1))
            })
        }));
    for (spec, r, offset) in fine_runs {
        let mut s = base.clone();
        s.particles.shape = spec;
        s.preparation.seed = base.preparation.seed + offset;
        s.protocol.ramp = Some(fine.ramp.clone());
        s.protocol.levels = None;
        s.protocol.taps_per_level = fine.taps_per_level;
        s.protocol.average_last = fine.average_last;
        let name = format!("{}-fine-{r}", slug(&spec));
        jobs.push(Job {
            dir: out.join("runs").join(&name),
            scene: check(s, format!("fine run {name}"))?,
            name,
            role: Role::Fine(r),
            pile: None,
        });
    }
    let anneals = sweep
        .anneal
        .iter()
        .flat_map(|a| a.shapes.iter().map(move |s| (a, s)));
    for (i, (a, spec)) in anneals.enumerate() {
        let mut s = base.clone();
        s.particles.shape = *spec;
        s.preparation.seed = base.preparation.seed + a.seed_offset + i as u64;
        s.protocol.ramp = None;
        s.protocol.levels = Some(vec![a.gamma]);
        s.protocol.taps_per_level = a.taps;
        s.protocol.average_last = a.average_last;
        for k in 1..=piles {
            let mut s = s.clone();
            s.preparation.seed += pile_seed(k);
            let name = pile_name(&format!("{}-anneal", slug(spec)), k);
            jobs.push(Job {
                dir: out.join("runs").join(&name),
                scene: check(s, format!("anneal run {name}"))?,
                name,
                role: Role::Anneal,
                pile: pile_of(k),
            });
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
        let old = Manifest::read(out)
            .and_then(|m| m.ok_or_else(|| "it vanished".to_string()))
            .map_err(|e| format!("{e}: {remedy}"))?;
        if old.preset != preset {
            return Err(format!(
                "{} holds a sweep of the {:?} preset, not {preset:?}: {remedy}",
                out.display(),
                old.preset
            ));
        }
        // Runs of another engine are not this engine's results (a finished one would be taken
        // as done). A manifest written before the engine was recorded cannot say: its
        // finished runs are taken as this engine's, as they always were.
        let engine = crate::report::fingerprint::engine();
        if let Some(e) = old.engine.as_ref().filter(|e| **e != engine) {
            return Err(format!(
                "{} holds runs of another engine (golden digest {e}; this one's is {engine}): {remedy}",
                out.display()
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
    choice: &SweepChoice,
    out: &Path,
    workers: usize,
    opts: &RunOptions,
) -> Result<ReproduceEnd, RunError> {
    let shapes = &choice.shapes;
    // Every output path checked before anything runs (the figures' too: they come hours later).
    let out_t = outpath::dir_target(out, "--out")?;
    out_t.file_in(crate::sweep::MANIFEST_FILE, "--out")?;
    report_targets(out)?;
    let jobs = plan(preset, choice, out).map_err(RunError::Input)?;
    check_existing(preset, &jobs, out).map_err(RunError::Input)?;
    Manifest::of(preset, &jobs).write_to(&out_t)?;
    if !opts.quiet {
        let plural =
            |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        let count = |f: fn(&Role) -> bool| jobs.iter().filter(|j| f(&j.role)).count();
        let fine = count(|r| matches!(r, Role::Fine(_)));
        let anneal = count(|r| *r == Role::Anneal);
        warn!(
            "reproduce --preset {preset}: {} + {}{}, {} taps, {}, into {}",
            plural(shapes.len(), "shape", "shapes"),
            plural(fine, "fine run", "fine runs"),
            if anneal > 0 {
                format!(" + {}", plural(anneal, "anneal", "anneals"))
            } else {
                String::new()
            },
            jobs.iter()
                .map(|j| j.scene.schedule().total_taps())
                .sum::<u64>(),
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
    let figures = write_reports(out, out)?;
    Ok(ReproduceEnd::Done { figures })
}

/// The summary's title and provenance lines for the runs under `from`, from its sweep.json:
/// the same whichever command writes them (`reproduce`, `figures`, `collect`), so a summary
/// regenerated from the same data is the same bytes.
pub fn provenance(
    from: &Path,
    runs: &[report::RunData],
) -> Result<(String, Vec<(String, String)>), RunError> {
    let manifest = Manifest::read(from).map_err(RunError::Input)?;
    let solver = runs
        .first()
        .map(|r| r.scene.solver.solver_kind().name())
        .unwrap_or("?");
    let taps: usize = runs.iter().map(|r| r.taps.len()).sum();
    let plan = report::fingerprint::plan(runs);
    Ok(match manifest {
        Some(m) => {
            let k = m.pile_count();
            let piles = if k == 1 {
                "1 pile".to_string()
            } else {
                format!("{k} piles")
            };
            (
                format!(
                    "polytap summary: the {} preset, {solver} solver, {piles} per shape",
                    m.preset
                ),
                vec![
                    (
                        "sweep".into(),
                        format!(
                            "`scenes/{p}.toml` and `scenes/{p}.sweep.toml`{}: {} runs, {taps} taps",
                            if m.solver.is_some() {
                                format!(" with `--solver {solver}`")
                            } else {
                                String::new()
                            },
                            runs.len(),
                            p = m.preset
                        ),
                    ),
                    (
                        "engine".into(),
                        match &m.engine {
                            Some(e) => format!(
                                "golden digest `{e}` (`report::fingerprint::engine`: the golden hashes of the engine that ran the sweep, as sweep.json records it)"
                            ),
                            None => {
                                "not recorded (sweep.json written before the engine was recorded)"
                                    .into()
                            }
                        },
                    ),
                    (
                        "plan".into(),
                        format!("digest `{plan}` (every run's name and config hash)"),
                    ),
                ],
            )
        }
        None => (
            format!("polytap summary: {} runs without a sweep plan", runs.len()),
            vec![(
                "plan".into(),
                format!("digest `{plan}` (every run's name and config hash)"),
            )],
        ),
    })
}

/// Copy what the figures and summary are computed from into `out` (a figure set to commit):
/// `sweep.json`, and per run `runs/<name>/` with its scene.toml, levels.csv and taps.csv
/// compressed as taps.csv.gz (a committed set's own taps.csv.gz is copied as it is). Nothing
/// else of a run directory (checkpoints, run.json with its wall times) is needed to
/// regenerate them: `polytap figures --from OUT` reads exactly these.
pub fn export_data(from: &Path, out: &Path) -> Result<usize, RunError> {
    let out_t = outpath::dir_target(out, "--out")?;
    if std::fs::canonicalize(from).ok().as_deref() == Some(out_t.abs.as_path()) {
        return Ok(report::load_runs(from)?.len());
    }
    let runs = report::load_runs(from)?;
    let manifest = from.join(crate::sweep::MANIFEST_FILE);
    let read = |p: &Path| std::fs::read(p).map_err(|e| outpath::io_error("cannot read", p, e));
    // Every target checked before anything is written.
    let m_t = out_t.file_in(crate::sweep::MANIFEST_FILE, "--out")?;
    let gz = crate::rundir::taps::TAPS_GZ_FILE;
    let mut plan = Vec::new();
    for r in &runs {
        let dest = outpath::dir_target(&out.join("runs").join(&r.name), "--out")?;
        let files = [crate::rundir::SCENE_FILE, crate::rundir::LEVELS_FILE, gz]
            .map(|f| dest.file_in(f, "--out"));
        let [scene, levels, taps] = files;
        plan.push((r, dest, scene?, levels?, taps?));
    }
    if manifest.exists() {
        outpath::create_dirs(&out_t)?;
        outpath::write_atomic(&m_t, &read(&manifest)?)?;
    }
    for (r, dest, scene, levels, taps) in &plan {
        outpath::create_dirs(dest)?;
        outpath::write_atomic(scene, &read(&r.dir.join(crate::rundir::SCENE_FILE))?)?;
        outpath::write_atomic(levels, &read(&r.dir.join(crate::rundir::LEVELS_FILE))?)?;
        if r.dir.join(crate::rundir::TAPS_FILE).exists() {
            crate::rundir::taps::write_gz(&r.dir, &taps.abs)?;
        } else {
            outpath::write_atomic(taps, &read(&r.dir.join(gz))?)?;
        }
    }
    Ok(runs.len())
}

/// The targets of [`write_reports`] under `out`, checked: the figures directory, summary.md,
/// summary.json (every figure file in the directory checked too).
pub fn report_targets(
    out: &Path,
) -> Result<(outpath::Target, outpath::Target, outpath::Target), RunError> {
    let out_t = outpath::dir_target(out, "--out")?;
    let fig_t = outpath::dir_target(&out.join("figures"), "--out")?;
    for n in figures::output_names() {
        fig_t.file_in(n, "--out")?;
    }
    let md_t = out_t.file_in("summary.md", "--out")?;
    let json_t = out_t.file_in("summary.json", "--out")?;
    Ok((fig_t, md_t, json_t))
}

/// Figures (into `out/figures`) and summary (into `out`) from the runs under `from`. Every
/// output path is checked before the runs are read.
pub fn write_reports(from: &Path, out: &Path) -> Result<Vec<PathBuf>, RunError> {
    write_reports_with(from, out, false)
}

/// [`write_reports`]; with `partial`, a set of runs with problems ([`report::RunProblem`]) is
/// drawn as a draft instead of refused: "PARTIAL DRAFT" on every figure and atop the summary,
/// the problems in its provenance and in summary.json's `partial`.
pub fn write_reports_with(
    from: &Path,
    out: &Path,
    partial: bool,
) -> Result<Vec<PathBuf>, RunError> {
    let (fig_t, md_t, json_t) = report_targets(out)?;
    let (runs, problems) = if partial {
        let l = report::load_runs_checked(from)?;
        report::note_not_in_plan(from, &l.not_in_plan);
        (l.runs, l.problems)
    } else {
        (report::load_runs(from)?, Vec::new())
    };
    let banner = (!problems.is_empty()).then(|| {
        format!(
            "PARTIAL DRAFT ({} problems): {}",
            problems.len(),
            report::problems_line(&problems)
        )
    });
    let files = figures::write_all(&runs, &fig_t, banner.as_deref())?;
    let (title, mut prov) = provenance(from, &runs)?;
    let title = match &banner {
        Some(_) => {
            prov.push(("partial".into(), report::problems_line(&problems)));
            format!("PARTIAL DRAFT: {title}")
        }
        None => title,
    };
    let mut s = summary::summarise_runs(&runs, &title, prov);
    s.partial = problems.iter().map(|p| p.to_string()).collect();
    let md = summary::to_markdown(&s);
    outpath::write_atomic(&md_t, md.as_bytes())?;
    let json = serde_json::to_string_pretty(&s).expect("summary serialises");
    outpath::write_atomic(&json_t, format!("{json}\n").as_bytes())?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every job of a preset's default sweep (2 fine realizations): name and the config hash
    /// of its scene, so any change of what a preset's sweep runs shows here.
    fn digest(preset: &str) -> String {
        let choice = SweepChoice::preset(preset, 2).unwrap();
        let jobs = plan(preset, &choice, Path::new("/x")).unwrap();
        let mut text = String::new();
        for j in &jobs {
            text.push_str(&format!(
                "{} {}\n",
                j.name,
                crate::rundir::config_hash(&j.scene)
            ));
        }
        crate::state::hash::StateHash::of(text.as_bytes()).to_string()
    }

    #[test]
    fn every_preset_has_a_sweep_plan() {
        for (name, _) in crate::scene::PRESETS {
            let p = sweep_plan(name).unwrap_or_else(|e| panic!("{e}"));
            assert!(!p.shapes.is_empty(), "{name}");
        }
        let e = sweep_plan("nope").unwrap_err();
        assert!(e.contains("paper, quick, survey, tiny"), "{e}");
    }

    /// `--solver`: every run of the plan under the other solver, set up as `use_solver` does.
    #[test]
    fn a_chosen_solver_replaces_the_presets_in_every_run() {
        let mut c = SweepChoice::preset("survey", 2).unwrap();
        c.solver = Some(SolverKind::Box2d2x);
        let jobs = plan("survey", &c, Path::new("/x")).unwrap();
        assert_eq!(jobs.len(), 28);
        for j in &jobs {
            assert_eq!(
                j.scene.solver.solver_kind(),
                SolverKind::Box2d2x,
                "{}",
                j.name
            );
            assert_eq!(j.scene.solver.contact_margin, 0.0, "{}", j.name);
        }
        let mut c = SweepChoice::preset("quick", 1).unwrap();
        c.solver = Some(SolverKind::SoftStep);
        for j in plan("quick", &c, Path::new("/x")).unwrap() {
            assert_eq!(
                j.scene.solver.solver_kind(),
                SolverKind::SoftStep,
                "{}",
                j.name
            );
            assert_eq!(j.scene.solver.contact_margin, 0.02, "{}", j.name);
        }
    }

    /// The survey's plan: 19 coarse runs (both branches for N ≤ 12 and disks, the decreasing
    /// half for N ≥ 13), the fine runs (N = 14 twice, N = 12, 13, 16, 20 once), three anneals.
    #[test]
    fn the_survey_plans_every_sample_the_transition_and_the_anneals() {
        let jobs = plan(
            "survey",
            &SweepChoice::preset("survey", 2).unwrap(),
            Path::new("/x"),
        )
        .unwrap();
        let names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
        let count = |r: fn(&Role) -> bool| jobs.iter().filter(|j| r(&j.role)).count();
        assert_eq!(count(|r| *r == Role::Coarse), 19, "{names:?}");
        assert_eq!(count(|r| matches!(r, Role::Fine(_))), 6, "{names:?}");
        assert_eq!(count(|r| *r == Role::Anneal), 3, "{names:?}");
        for n in [
            "n14-fine-1",
            "n14-fine-2",
            "n12-fine-1",
            "n20-fine-1",
            "n03-anneal",
            "n06-anneal",
        ] {
            assert!(names.contains(&n), "{n}: {names:?}");
        }
        let levels = |name: &str| {
            let j = jobs.iter().find(|j| j.name == name).unwrap();
            j.scene.schedule().levels.len()
        };
        assert_eq!(
            (levels("n12"), levels("disk"), levels("n13"), levels("n20")),
            (15, 15, 8, 8)
        );
        assert_eq!((levels("n14-fine-1"), levels("n04-anneal")), (18, 1));
        let seeds: std::collections::BTreeSet<u64> =
            jobs.iter().map(|j| j.scene.preparation.seed).collect();
        assert_eq!(seeds.len(), jobs.len(), "every run its own seed");
        let taps: u64 = jobs.iter().map(|j| j.scene.schedule().total_taps()).sum();
        assert_eq!(taps, 11 * 15 * 40 + 8 * 8 * 40 + 6 * 18 * 12 + 3 * 400);
    }

    /// `piles = K`: every coarse run, other fine shape and anneal K times, pile k from the
    /// one-pile seed + 10 000·(k − 1); pile 1 is the one-pile sweep's run (same name, same
    /// scene); every seed distinct; the fine N = 14 shape gets max(realizations, K).
    #[test]
    fn k_piles_per_shape_extend_the_one_pile_sweep() {
        let one = plan(
            "survey",
            &SweepChoice::preset("survey", 2).unwrap(),
            Path::new("/x"),
        )
        .unwrap();
        let mut c = SweepChoice::preset("survey", 2).unwrap();
        c.piles = Some(3);
        let three = plan("survey", &c, Path::new("/x")).unwrap();
        // 19 coarse × 3, N = 14 fine × 3, 4 other fine shapes × 3, 3 anneals × 3.
        assert_eq!(three.len(), 19 * 3 + 3 + 4 * 3 + 3 * 3);
        for j in &one {
            let k = three.iter().find(|t| t.name == j.name).unwrap();
            assert_eq!(k.scene, j.scene, "{}: pile 1 is the one-pile run", j.name);
        }
        let p3 = three.iter().find(|j| j.name == "n05-p3").unwrap();
        let p1 = three.iter().find(|j| j.name == "n05").unwrap();
        assert_eq!(
            p3.scene.preparation.seed,
            p1.scene.preparation.seed + 20_000
        );
        assert_eq!((p1.pile, p3.pile), (Some(1), Some(3)));
        assert!(
            one.iter().all(|j| j.pile.is_none()),
            "one pile: none recorded"
        );
        let f = three.iter().find(|j| j.name == "n12-fine-2").unwrap();
        assert_eq!(f.role, Role::Fine(2));
        assert!(three.iter().any(|j| j.name == "n14-fine-3"));
        assert!(three.iter().any(|j| j.name == "n04-anneal-p2"));
        let seeds: std::collections::BTreeSet<u64> =
            three.iter().map(|j| j.scene.preparation.seed).collect();
        assert_eq!(seeds.len(), three.len(), "every run its own seed");
        // The manifest of one pile is as it always was (no `pile` key).
        let m = serde_json::to_string(&Manifest::of("survey", &one)).unwrap();
        assert!(!m.contains("\"pile\""), "{m}");
        let m = serde_json::to_string(&Manifest::of("survey", &three)).unwrap();
        assert!(m.contains("\"pile\":3"), "{m}");
    }

    /// A bad `piles` in a plan or on the command line names the key and the allowed range.
    #[test]
    fn piles_out_of_range_are_refused_with_the_range() {
        let text = sweep_plan_text("tiny").unwrap();
        for bad in ["0", "100", "-1"] {
            let e = parse_sweep_plan("tiny", &format!("piles = {bad}\n{text}")).unwrap_err();
            assert!(
                e.contains("scenes/tiny.sweep.toml: piles") && e.contains("allowed: 1 to 99"),
                "{e}"
            );
        }
        let e = parse_sweep_plan("tiny", &format!("piles = \"four\"\n{text}")).unwrap_err();
        assert!(e.contains("piles") && e.contains("tiny.sweep.toml"), "{e}");
        assert_eq!(
            parse_sweep_plan("tiny", &format!("piles = 4\n{text}"))
                .unwrap()
                .piles,
            4
        );
        let mut c = SweepChoice::preset("tiny", 1).unwrap();
        c.piles = Some(0);
        let e = plan("tiny", &c, Path::new("/x")).unwrap_err();
        assert!(e.contains("--piles = 0") && e.contains("1 to 99"), "{e}");
        let mut c = SweepChoice::preset("tiny", 100).unwrap();
        c.piles = None;
        let e = plan("tiny", &c, Path::new("/x")).unwrap_err();
        assert!(e.contains("--realizations 100"), "{e}");
    }

    #[test]
    fn each_preset_plans_the_sweep_it_always_planned() {
        // Recorded at 53d3689, before the sweep plans moved from code into scenes/*.sweep.toml;
        // tiny's again when its box narrowed to 8 r (a pile thick enough for φ), survey's when
        // it was added.
        for (preset, want) in [
            ("paper", "1df0ddf720a939cc5ba8e243ba855b3a"),
            ("quick", "7b6fcbee52a36fc1f85c02f1fd501ad8"),
            ("tiny", "566a54eea12467e6e982e830998d1923"),
            ("survey", "1500a7dbb510de0154ac558b54ecda49"),
        ] {
            assert_eq!(digest(preset), want, "{preset}");
        }
    }
}
