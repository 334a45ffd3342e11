//! Sweeps: many independent runs, each in its own run directory, in parallel across worker
//! threads (rayon). Parallelism is only ever across runs — a run is single-threaded and its
//! outputs are a pure function of its scene — so a sweep with 1 worker and with 2 writes the
//! same bytes. A run directory that is already finished is skipped, one with a checkpoint is
//! resumed, so an interrupted sweep continues where it stopped.

use crate::run::{self, RunEnd, RunOptions};
use crate::rundir::{self, RunError, RunStatus};
use crate::scene::Scene;
use std::path::PathBuf;

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Job {
    pub name: String,
    pub scene: Scene,
    pub dir: PathBuf,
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
    let result = if matches!(status, RunStatus::NotStarted) {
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
