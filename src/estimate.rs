//! `polytap reproduce --estimate`: what a sweep would cost, in core-hours, for each contact
//! solver, from per-tap costs measured on the sweep's own runs — before committing a cluster
//! allocation to it.
//!
//! # Method
//!
//! For every run of the plan (`reproduce::plan`, the runs the sweep itself would start) and
//! every solver: build the run's world from its scene, settle the deposit, then tap it `taps`
//! times at each of `points` Γ values taken at evenly spaced positions along the run's
//! schedule (position (k + ½)/points of its taps, so the sample weights Γ as the schedule
//! does), timing each tap with this thread's CPU time, stepping only. The run's cost is
//!
//! ```text
//! cost = settle + total_taps × mean(ms per sampled tap)
//! ```
//!
//! with a standard error from the spread of the sampled taps (over the points, which is what
//! varies most: a Γ = 15 tap flies 30 time units, a Γ = 1 tap 2). Totals add the runs; errors
//! add in quadrature. Runs are calibrated on `workers` threads at once; each measures its own
//! CPU time, so the estimate is in core-hours whatever `workers` is (on a loaded machine, CPU
//! time still grows with cache contention, so calibrate on an idle one).
//!
//! The sampled piles are young (a few taps after deposition, not the steady state of each Γ),
//! so steps per tap — the larger part of the cost's variation — can differ from a long run's
//! by tens of percent; the estimate is for planning, not a benchmark (those are `benches/` and
//! `peers/`).
#![allow(clippy::float_arithmetic)]

use crate::num::{Fx, Scalar, ScalarKind};
use crate::protocol::schedule::Schedule;
use crate::protocol::session::TapEnd;
use crate::rundir::RunError;
use crate::scene::{SOLVER_KINDS, Scene, ValidScene};
use crate::sweep::Job;
use std::fmt::Write as _;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// CPU time of the calling thread, in milliseconds (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_ms() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `clock_gettime` writes one `timespec` through the pointer, which is valid and
    // exclusively borrowed for the call.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}

/// A solver to estimate: its `solver.kind` name and how a scene is switched to it.
#[derive(Clone, Debug)]
pub struct SolverChoice {
    pub name: &'static str,
}

impl SolverChoice {
    /// Both solvers: the preset's Box2D 2.x and the soft step at its defaults (with Box2D
    /// v3's speculative distance, 0.02, as contact margin).
    pub fn both() -> Vec<SolverChoice> {
        SOLVER_KINDS
            .iter()
            .map(|&name| SolverChoice { name })
            .collect()
    }

    fn apply(&self, scene: &mut Scene) {
        scene.use_solver(
            crate::config::SolverKind::parse(self.name).expect("a name of SOLVER_KINDS"),
        );
    }
}

/// One run × solver, measured.
#[derive(Clone, Debug)]
pub struct RunCost {
    pub run: String,
    pub solver: &'static str,
    pub total_taps: u64,
    pub sampled_taps: usize,
    pub ms_per_tap: f64,
    pub sem_ms_per_tap: f64,
    pub steps_per_tap: f64,
    pub settle_ms: f64,
    /// Sampled taps that hit the step cap.
    pub capped: usize,
}

impl RunCost {
    pub fn core_hours(&self) -> f64 {
        (self.settle_ms + self.total_taps as f64 * self.ms_per_tap) / 3.6e6
    }
    pub fn sem_core_hours(&self) -> f64 {
        self.total_taps as f64 * self.sem_ms_per_tap / 3.6e6
    }
}

/// The Γ values sampled from a schedule: `points` evenly spaced positions along its taps.
pub fn sample_gammas(scene: &ValidScene, points: usize) -> Vec<Fx> {
    let s = scene.schedule();
    let total = s.total_taps().max(1);
    (0..points)
        .map(|k| {
            let tap = ((2 * k as u64 + 1) * total / (2 * points as u64)).clamp(1, total);
            s.levels[s.locate(tap).0].gamma
        })
        .collect()
}

fn measure<S: Scalar>(
    job: &Job,
    solver: &SolverChoice,
    points: usize,
    taps: usize,
) -> Result<RunCost, RunError> {
    let mut scene = job.scene.clone().into_scene();
    solver.apply(&mut scene);
    let scene = scene
        .check()
        .map_err(|e| RunError::Input(format!("run {}: {e}", job.name)))?;
    let failed = |e: &dyn std::fmt::Display| {
        RunError::Failed(format!("run {} ({}): {e}", job.name, solver.name))
    };
    // The sampled Γ values, `taps` taps each, through the same session as a run.
    let schedule = Schedule {
        levels: Schedule::explicit(&sample_gammas(&scene, points)),
        taps_per_level: taps as u64,
        average_last: 0,
    };
    let mut session = scene.session::<S>()?.with_schedule(schedule);
    let t0 = thread_cpu_ms();
    session.settle(None).map_err(|e| failed(&e))?;
    let settle_ms = thread_cpu_ms() - t0;
    let (mut per_point, mut steps, mut capped) = (vec![0.0; points], 0u64, 0usize);
    loop {
        let t = thread_cpu_ms();
        let rec = match session.tap(None).map_err(|e| failed(&e))? {
            TapEnd::Tap(r) => r,
            TapEnd::Finished | TapEnd::Interrupted { .. } => break,
        };
        per_point[rec.level] += (thread_cpu_ms() - t) / taps as f64;
        steps += rec.steps;
        capped += usize::from(!rec.settled);
    }
    let n = per_point.len() as f64;
    let mean = per_point.iter().sum::<f64>() / n;
    let var = per_point.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    Ok(RunCost {
        run: job.name.clone(),
        solver: solver.name,
        total_taps: scene.schedule().total_taps(),
        sampled_taps: points * taps,
        ms_per_tap: mean,
        sem_ms_per_tap: (var / n).sqrt(),
        steps_per_tap: steps as f64 / (points * taps) as f64,
        settle_ms,
        capped,
    })
}

/// Measure every job × solver on `workers` threads; results in plan order, solver by solver.
pub fn estimate(
    jobs: &[Job],
    solvers: &[SolverChoice],
    points: usize,
    taps: usize,
    workers: usize,
    progress: bool,
) -> Result<Vec<RunCost>, RunError> {
    let tasks: Vec<(usize, usize)> = (0..jobs.len())
        .flat_map(|j| (0..solvers.len()).map(move |s| (j, s)))
        .collect();
    let results: Mutex<Vec<Option<Result<RunCost, RunError>>>> =
        Mutex::new((0..tasks.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, tasks.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(j, s)) = tasks.get(i) else { break };
                    let job = &jobs[j];
                    let r = match job.scene.scalar_kind() {
                        ScalarKind::Fixed => measure::<Fx>(job, &solvers[s], points, taps),
                        ScalarKind::F64 => measure::<f64>(job, &solvers[s], points, taps),
                    };
                    if progress {
                        if let Ok(c) = &r {
                            warn!(
                                "estimate: {} {}: {:.0} ms per tap ({:.0} steps)",
                                c.run, c.solver, c.ms_per_tap, c.steps_per_tap
                            );
                        }
                    }
                    results.lock().expect("no worker panics")[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no worker panics")
        .into_iter()
        .map(|r| r.expect("every task ran"))
        .collect()
}

/// The estimate as a markdown table: one row per run, a column pair per solver, and totals.
pub fn table(costs: &[RunCost], solvers: &[SolverChoice], points: usize, taps: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Estimated cost, from {taps} timed taps at each of {points} Γ values per run (thread CPU time, stepping only):\n"
    );
    let mut head = "| run | taps |".to_string();
    let mut rule = "|---|---|".to_string();
    for v in solvers {
        let _ = write!(head, " {0} ms/tap | {0} core-hours |", v.name);
        rule.push_str("---|---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    let runs: Vec<&str> = costs
        .iter()
        .filter(|c| c.solver == solvers[0].name)
        .map(|c| c.run.as_str())
        .collect();
    for run in &runs {
        let row: Vec<&RunCost> = solvers
            .iter()
            .filter_map(|v| costs.iter().find(|c| c.run == *run && c.solver == v.name))
            .collect();
        let _ = write!(s, "| {run} | {} |", row[0].total_taps);
        for c in &row {
            let capped = if c.capped > 0 {
                format!(" ({} of {} sampled taps capped)", c.capped, c.sampled_taps)
            } else {
                String::new()
            };
            let _ = write!(
                s,
                " {:.0} ± {:.0}{capped} | {:.2} |",
                c.ms_per_tap,
                c.sem_ms_per_tap,
                c.core_hours()
            );
        }
        s.push('\n');
    }
    let _ = write!(s, "| **total** | {} |", {
        costs
            .iter()
            .filter(|c| c.solver == solvers[0].name)
            .map(|c| c.total_taps)
            .sum::<u64>()
    });
    for v in solvers {
        let mine: Vec<&RunCost> = costs.iter().filter(|c| c.solver == v.name).collect();
        let total: f64 = mine.iter().map(|c| c.core_hours()).sum();
        let err: f64 = mine
            .iter()
            .map(|c| c.sem_core_hours().powi(2))
            .sum::<f64>()
            .sqrt();
        let _ = write!(s, " | **{total:.1} ± {err:.1}** |");
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_gammas_follow_the_schedule() {
        let mut s = Scene::preset("quick").unwrap().into_scene();
        s.protocol.ramp = None;
        s.protocol.levels = Some(vec![8.0, 4.0, 2.0, 1.0]);
        let s = s.check().unwrap();
        let g: Vec<f64> = sample_gammas(&s, 4).iter().map(|g| g.to_f64()).collect();
        assert_eq!(g, vec![8.0, 4.0, 2.0, 1.0]);
        let g: Vec<f64> = sample_gammas(&s, 2).iter().map(|g| g.to_f64()).collect();
        assert_eq!(g, vec![8.0, 2.0]);
    }
}
