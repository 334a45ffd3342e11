//! Sweeps: many independent runs, each in its own run directory, in parallel across worker
//! threads (rayon). Parallelism is only ever across runs — a run is single-threaded and its
//! outputs are a pure function of its scene — so a sweep with 1 worker and with 2 writes the
//! same bytes. A run directory that is already finished is skipped, one with a checkpoint is
//! resumed, so an interrupted sweep continues where it stopped.

use crate::run::{self, RunEnd, RunOptions};
use crate::rundir::{self, RunError, RunStatus};
use crate::scene::ValidScene;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a run contributes to the figures.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Role {
    /// A sample of one shape on the main schedule (Figs 1, 2, 3, 5).
    Coarse,
    /// A realization on the fine schedule across the N ≥ 13 transition (Fig. 4 for N = 14).
    Fine(u32),
    /// A long run at one low Γ (how φ grows with taps; no figure of the paper's).
    Anneal,
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Job {
    pub name: String,
    pub scene: ValidScene,
    pub dir: PathBuf,
    pub role: Role,
    /// Which of the sweep's K independent piles of this run it is (1-based); `None` in a
    /// one-pile sweep and for fine runs (whose realization is in their role).
    pub pile: Option<u32>,
}

impl Role {
    /// As the manifest records it.
    pub fn name(self) -> &'static str {
        match self {
            Role::Coarse => "coarse",
            Role::Fine(_) => "fine",
            Role::Anneal => "anneal",
        }
    }
}

pub const MANIFEST_FILE: &str = "sweep.json";

/// `sweep.json`, the sweep's manifest — written by `reproduce` and `slurm`, read by them, by
/// `collect` and by the reports (a run's role comes from here). This is its one owner.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub preset: String,
    /// The contact solver every run uses, when it is not the preset's (`--solver`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<String>,
    /// The engine that planned and ran the sweep: the digest of its golden hashes
    /// (`report::fingerprint::engine`). Absent in manifests written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<String>,
    pub runs: Vec<ManifestEntry>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ManifestEntry {
    pub name: String,
    /// "coarse", "fine" or "anneal".
    pub role: String,
    pub shape: String,
    pub seed: u64,
    pub taps: u64,
    /// Absent in manifests written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<i64>,
    /// A fine run's realization number (absent for coarse runs, and in manifests written
    /// before it was recorded: then the number after "-fine-" in the name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realization: Option<u32>,
    /// The run's pile (1-based) in a sweep of K > 1 independent piles per shape; absent in a
    /// one-pile sweep (and in manifests written before piles existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pile: Option<u32>,
}

impl Manifest {
    /// The manifest of a sweep's jobs.
    pub fn of(preset: &str, jobs: &[Job]) -> Manifest {
        let runs = jobs
            .iter()
            .map(|j| ManifestEntry {
                name: j.name.clone(),
                role: j.role.name().into(),
                shape: j.scene.particles.shape.label(),
                seed: j.scene.preparation.seed,
                taps: j.scene.schedule().total_taps(),
                particles: Some(j.scene.particles.count),
                realization: match j.role {
                    Role::Fine(r) => Some(r),
                    Role::Coarse | Role::Anneal => None,
                },
                pile: j.pile,
            })
            .collect();
        let preset_solver = crate::scene::Scene::preset(preset)
            .ok()
            .map(|s| s.solver.solver_kind());
        let solver = jobs
            .first()
            .map(|j| j.scene.solver.solver_kind())
            .filter(|k| Some(*k) != preset_solver)
            .map(|k| k.name().to_string());
        Manifest {
            preset: preset.into(),
            solver,
            engine: Some(crate::report::fingerprint::engine()),
            runs,
        }
    }

    /// Piles per shape of the coarse runs (the most recorded; 1 when none is).
    pub fn pile_count(&self) -> u32 {
        self.runs
            .iter()
            .filter(|r| r.role == "coarse")
            .filter_map(|r| r.pile)
            .max()
            .unwrap_or(1)
    }

    /// The manifest in `dir` (`None` if there is none; an unreadable one is an error).
    pub fn read(dir: &Path) -> Result<Option<Manifest>, String> {
        let path = dir.join(MANIFEST_FILE);
        let text = match crate::bounded::read_string(&path, crate::bounded::Kind::Manifest) {
            Ok(Some(t)) => t,
            Ok(None) => return Ok(None),
            Err(e) => return Err(e.to_string()),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| format!("{} is not a polytap sweep plan ({e})", path.display()))
    }

    pub fn write(&self, dir: &Path) -> Result<(), String> {
        let t = crate::outpath::dir_target(dir, "--out").map_err(|e| e.to_string())?;
        self.write_to(&t).map_err(|e| e.to_string())
    }

    /// Write the plan into the checked directory target `dir` (created if missing), atomically.
    pub fn write_to(&self, dir: &crate::outpath::Target) -> Result<(), RunError> {
        let path = dir.file_in(MANIFEST_FILE, "--out")?;
        crate::outpath::create_dirs(dir)?;
        let text = serde_json::to_string_pretty(self).expect("plan serialises");
        crate::outpath::write_atomic(&path, format!("{text}\n").as_bytes())
    }

    /// Each run's pile (1 where the manifest records none), by run name.
    pub fn piles(&self) -> BTreeMap<String, u32> {
        self.runs
            .iter()
            .map(|r| (r.name.clone(), r.pile.unwrap_or(1)))
            .collect()
    }

    /// Each run's role, by run name.
    pub fn roles(&self) -> BTreeMap<String, Role> {
        self.runs
            .iter()
            .map(|r| {
                let role = match (r.role.as_str(), r.realization) {
                    ("fine", Some(k)) => Role::Fine(k),
                    // Manifests before the realization was recorded: its number is the name's.
                    ("fine", None) => Role::Fine(
                        r.name
                            .rsplit("-fine-")
                            .next()
                            .and_then(|k| k.parse().ok())
                            .unwrap_or(0),
                    ),
                    ("anneal", _) => Role::Anneal,
                    _ => Role::Coarse,
                };
                (r.name.clone(), role)
            })
            .collect()
    }
}

/// What happened to a job.
#[derive(Debug)]
pub enum JobOutcome {
    /// Already finished before this sweep started.
    Skipped,
    Ran(RunEnd),
    Failed(RunError),
}

/// Run every job with `workers` threads (0 = one per core). Results are in job order.
pub fn run_jobs(jobs: &[Job], workers: usize, opts: &RunOptions) -> Vec<JobOutcome> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let mut o = opts.clone();
                o.label = Some(job.name.clone());
                run_one(job, &o)
            })
            .collect()
    })
}

fn run_one(job: &Job, opts: &RunOptions) -> JobOutcome {
    let status = rundir::info::status(&job.dir);
    let result = if matches!(status, RunStatus::NoRun { .. }) {
        run::start(&job.scene, &job.dir, opts)
    } else {
        // A finished run is kept and a partial or failed one continued from its checkpoint, if
        // it is this job's scene; a directory holding another scene is an error, never
        // overwritten or taken for this job.
        match rundir::read_scene(&job.dir) {
            Ok(existing) if existing == job.scene => match status {
                RunStatus::Done { .. } => return JobOutcome::Skipped,
                _ => run::resume(&job.dir, opts),
            },
            Ok(_) => Err(RunError::Input(format!(
                "{} holds a run of a different scene; remove it or choose another output directory",
                job.dir.display()
            ))),
            Err(e) => Err(e),
        }
    };
    match result {
        Ok(end) => JobOutcome::Ran(end),
        Err(e) => JobOutcome::Failed(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_come_from_the_manifest_and_old_manifests_from_the_fine_runs_names() {
        let entry = |name: &str, role: &str, realization| ManifestEntry {
            name: name.into(),
            role: role.into(),
            shape: "14".into(),
            seed: 1,
            taps: 10,
            particles: None,
            realization,
            pile: None,
        };
        let m = Manifest {
            preset: "quick".into(),
            solver: None,
            engine: None,
            runs: vec![
                entry("n05", "coarse", None),
                entry("x-fine-9", "coarse", None),
                entry("anything", "fine", Some(2)),
                entry("n14-fine-3", "fine", None),
            ],
        };
        let r = m.roles();
        assert_eq!(r["n05"], Role::Coarse);
        assert_eq!(r["x-fine-9"], Role::Coarse, "the manifest, not the name");
        assert_eq!(r["anything"], Role::Fine(2));
        assert_eq!(
            r["n14-fine-3"],
            Role::Fine(3),
            "a manifest from before `realization`"
        );
    }
}
