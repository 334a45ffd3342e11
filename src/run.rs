//! A run: one scene driven through its whole protocol in a run directory, resumable
//! bit-exactly. The protocol itself is a [`Session`] (no I/O); this module writes what the
//! session yields — a row of taps.csv per tap, levels.csv per level, run.json at each change
//! of state, a checkpoint every `checkpoint_every` taps — through [`crate::rundir`], which owns
//! those files, and handles what a session does not: the directory's lock, Ctrl-C, the
//! wall-time budget, progress. `polytap run`, `polytap reproduce`, the golden harness and
//! cluster tasks all come through here, so every sweep uses the same engine path.

use crate::num::{Fx, Scalar, ScalarKind};
use crate::progress::Progress;
use crate::protocol::session::{Session, SessionError, Settling, TapEnd};
use crate::rundir::info::{self, Counts, State};
use crate::rundir::levels::Levels;
use crate::rundir::resume::{self, ResumePlan, StatesPlan};
use crate::rundir::states::{StatesWriter, TapInfo};
use crate::rundir::taps::{self, TapRow};
use crate::rundir::{self, CHECKPOINT_FILE, Digest, RunError, RunLock};
use crate::scene::ValidScene;
use crate::state::checkpoint::{CheckpointData, FilesMark};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a run is driven.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Replace the polytap files of an existing run directory.
    pub force: bool,
    /// No progress output.
    pub quiet: bool,
    /// Set (by a signal handler) to stop at the next tap boundary with a checkpoint.
    pub stop: Arc<AtomicBool>,
    /// Stop cleanly, with a checkpoint, before this much wall time has passed.
    pub max_wall: Option<Duration>,
    /// A prefix for progress lines (used by sweeps).
    pub label: Option<String>,
    /// Stop (as if interrupted, with a checkpoint) once this many taps are done: a fixed
    /// checkpoint boundary for tests and the golden harness.
    pub stop_after: Option<u64>,
}

/// How a run ended (when it did not fail).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum RunEnd {
    Finished,
    Interrupted,
    WallLimit,
}

/// A scene that cannot be set up is the user's to fix; a step that fails is the run's failure.
impl From<SessionError> for RunError {
    fn from(e: SessionError) -> Self {
        match e {
            SessionError::Input(m) => RunError::Input(m),
            e @ SessionError::Placement(_) => RunError::Input(e.to_string()),
            e @ SessionError::Step { .. } => RunError::Failed(e.to_string()),
        }
    }
}

/// Start a new run of `scene` in `dir`. The particles are placed before anything is written,
/// so a scene whose box cannot hold them leaves no file behind.
pub fn start(scene: &ValidScene, dir: &Path, opts: &RunOptions) -> Result<RunEnd, RunError> {
    // The directory's refusals first (read-only), so they do not wait for the placement;
    // `rundir::create` checks again under the lock.
    rundir::check_new(dir, opts.force, scene.output.states.is_some())?;
    dispatch(scene, dir, None, opts)
}

/// Continue the run in `dir` from its last checkpoint (or from the start, if it stopped before
/// the first one). Everything the resume trusts is verified first
/// ([`rundir::resume::verify_resume`]), and the restored state against taps.csv's hash at the
/// checkpoint's tap, before anything in the directory is written.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunEnd, RunError> {
    let scene = rundir::read_scene(dir)?;
    let lock = RunLock::acquire(dir)?;
    let ckpt = rundir::read_checkpoint(dir, &scene)?;
    let plan = resume::verify_resume(dir, &scene, ckpt.as_ref())?;
    // A finished run (its checkpoint at the last tap, run.json saying done) is left exactly
    // as it is: nothing placed, nothing rewritten. (Killed between the last checkpoint and
    // run.json, it goes on below, which writes levels.csv and run.json.)
    let total = scene.schedule().total_taps();
    if ckpt.as_ref().is_some_and(|c| c.taps_done == total)
        && rundir::info::status(dir) == (rundir::RunStatus::Done { taps: total })
    {
        if !opts.quiet {
            warn!(
                "{}: already finished ({total} taps); nothing to do",
                dir.display()
            );
        }
        return Ok(RunEnd::Finished);
    }
    let resumed = Resumed { lock, ckpt, plan };
    dispatch(&scene, dir, Some(resumed), opts)
}

/// What a resume brings to [`drive`]: the directory's lock, the checkpoint, and what was
/// verified of the files.
struct Resumed {
    lock: RunLock,
    ckpt: Option<CheckpointData>,
    plan: ResumePlan,
}

fn dispatch(
    scene: &ValidScene,
    dir: &Path,
    resumed: Option<Resumed>,
    opts: &RunOptions,
) -> Result<RunEnd, RunError> {
    match scene.scalar_kind() {
        ScalarKind::Fixed => drive::<Fx>(scene, dir, resumed, opts),
        ScalarKind::F64 => drive::<f64>(scene, dir, resumed, opts),
    }
}

/// Drive the run (`resumed`: the lock, checkpoint and verified files when resuming; a new run
/// takes its directory once its particles are placed). A failure during the run is recorded
/// in run.json (`failed`, with the reason, while the lock is held), so the directory never
/// claims to be running after an error.
fn drive<S: Scalar>(
    scene: &ValidScene,
    dir: &Path,
    resumed: Option<Resumed>,
    opts: &RunOptions,
) -> Result<RunEnd, RunError> {
    let started = Instant::now();
    let Some(mut session) = scene.session_until::<S>(Some(&opts.stop))? else {
        if !opts.quiet {
            let label = opts.label.as_deref().map(|l| format!("{l}: "));
            let after = if resumed.is_some() {
                format!(
                    "nothing was lost; continue with: polytap run --resume {}",
                    dir.display()
                )
            } else {
                "nothing was written".to_string()
            };
            warn!(
                "{}interrupted while placing the particles; {after}",
                label.unwrap_or_default()
            );
        }
        return Ok(RunEnd::Interrupted);
    };
    let every = scene.output.states.map(|o| o.every as u64);
    // The directory, held to the end; the files to go on from.
    let (_lock, ckpt, taps_digest, states) = match resumed {
        None => {
            let lock = rundir::create(dir, scene, opts.force)?;
            let states = every.map(|e| StatesWriter::resume(dir, e, StatesPlan::fresh()));
            (lock, None, Digest::of(&taps::header_bytes()), states)
        }
        Some(Resumed { lock, ckpt, plan }) => {
            // The checkpoint's state must be the one taps.csv records at its tap: checked
            // before anything is written.
            if let Some(c) = &ckpt {
                restore(&mut session, c, dir, plan.expect_hash.as_deref())?;
            }
            if let Some(note) = &plan.note {
                // Even when quiet: the check was weaker than a resume's.
                warn!("{note}");
            }
            taps::rewrite(dir, &plan.taps)?;
            let states = match (every, plan.states) {
                (Some(e), Some(p)) => Some(StatesWriter::resume(dir, e, p)),
                _ => None,
            };
            (lock, ckpt, plan.taps_digest, states)
        }
    };
    let states = states.transpose()?;
    let done = ckpt.as_ref().map_or(0, |c| c.taps_done);
    let mut run = Writer {
        scene,
        dir,
        opts,
        fp: rundir::fingerprint(scene),
        counts: Counts {
            total_taps: session.total_taps(),
            ..Counts::default()
        },
        started,
        taps: taps::Appender::open(dir, taps_digest)?,
        states,
        progress: Progress::new(
            opts.label.as_deref(),
            opts.quiet,
            session.total_taps(),
            done,
        ),
    };
    let r = match run.begin(&mut session, ckpt) {
        Ok(Some(end)) => Ok(end),
        Ok(None) => run.taps(&mut session),
        Err(e) => Err(e),
    };
    if let Err(RunError::Failed(m)) = &r {
        // Still holding the lock: run.json says why the run stopped (best effort; the error is
        // reported either way).
        let _ = run.info(State::Failed, Some(m));
        run.progress.finish();
    }
    r
}

/// Restore the session to checkpoint `c`; its state hash must be `expect` (taps.csv's at the
/// checkpoint's tap, when there is one to compare with).
fn restore<S: Scalar>(
    s: &mut Session<S>,
    c: &CheckpointData,
    dir: &Path,
    expect: Option<&str>,
) -> Result<(), RunError> {
    let path = dir.join(CHECKPOINT_FILE);
    s.restore(c)
        .map_err(|e| RunError::Input(format!("{}: {e}", path.display())))?;
    let got = s.hash().to_string();
    match expect {
        Some(want) if want != got => Err(RunError::Input(format!(
            "{}: the checkpoint's state is not the one {} records after tap {} (hash {got}, recorded {want}); the run directory was edited — restore it, or start again with --force",
            path.display(),
            dir.join(rundir::TAPS_FILE).display(),
            c.taps_done
        ))),
        _ => Ok(()),
    }
}

/// What a run writes while its session goes on, and the counts for run.json.
struct Writer<'a> {
    scene: &'a ValidScene,
    dir: &'a Path,
    opts: &'a RunOptions,
    fp: String,
    counts: Counts,
    started: Instant,
    /// taps.csv, appended to.
    taps: taps::Appender,
    /// The microstates, when the scene asks for them (`[output] states`).
    states: Option<StatesWriter>,
    progress: Progress,
}

impl Writer<'_> {
    fn info(&self, state: State, error: Option<&str>) -> Result<(), RunError> {
        let wall = self.started.elapsed().as_secs_f64();
        info::write(
            self.dir,
            self.scene,
            &self.fp,
            state,
            error,
            &self.counts,
            wall,
        )
    }

    /// The checkpoint, after the rows and states so far are durable, with the marks of what
    /// it counts on (each file's length and digest, taken after the sync).
    fn checkpoint<S: Scalar>(&mut self, s: &Session<S>) -> Result<(), RunError> {
        self.taps.sync()?;
        if let Some(st) = &mut self.states {
            st.sync()?;
        }
        let mut data = s.checkpoint(self.scene.to_toml());
        data.files = Some(FilesMark {
            taps: self.taps.mark(),
            states: self.states.as_ref().map(StatesWriter::mark),
        });
        rundir::write_checkpoint(self.dir, &self.fp, &data)
    }

    /// Store the state after tap `info.tap`, if the scene asks for it.
    fn store<S: Scalar>(
        &mut self,
        s: &Session<S>,
        info: impl FnOnce() -> TapInfo,
    ) -> Result<(), RunError> {
        match &mut self.states {
            Some(st) if st.wants(s.taps_done()) => st.append(&info(), s.world(), s.rng_parts()),
            _ => Ok(()),
        }
    }

    /// The session's start: the checkpoint's state, or the preparation (settling the
    /// deposit, then the tap-0 checkpoint). `Some(end)` if it was interrupted.
    fn begin<S: Scalar>(
        &mut self,
        s: &mut Session<S>,
        ckpt: Option<CheckpointData>,
    ) -> Result<Option<RunEnd>, RunError> {
        if let Some(c) = ckpt {
            // Restored (and checked) by `drive`.
            self.counts.taps_done = c.taps_done;
            self.counts.preparation_steps = c.preparation_steps;
            self.counts.preparation_settled = c.preparation_settled;
            return Ok(None);
        }
        self.progress
            .message("preparing: random placement, settling");
        self.info(State::Preparing, None)?;
        match s.settle(Some(&self.opts.stop))? {
            Settling::Interrupted { steps } => {
                // Nothing to keep: the preparation is redone (bit-exactly) on resume.
                self.counts.steps_this_session += steps;
                self.info(State::Interrupted, None)?;
                self.progress.finish();
                self.progress.message(&format!(
                    "interrupted while settling the deposit (step {steps}); continue with: polytap run --resume {} (settling starts again)",
                    self.dir.display()
                ));
                Ok(Some(RunEnd::Interrupted))
            }
            Settling::Done(p) => {
                self.counts.preparation_steps = p.steps;
                self.counts.preparation_settled = p.settled;
                self.counts.steps_this_session += p.steps;
                if !p.settled {
                    self.progress.message(&format!(
                        "warning: the deposit did not come to rest within {} steps; tapping anyway",
                        self.scene.preparation.settle_step_cap
                    ));
                }
                self.store(s, || TapInfo::deposit(s.world(), s.hash()))?;
                self.checkpoint(s)?;
                Ok(None)
            }
        }
    }

    /// Whether to stop before the next tap: a stop request, the `stop_after` boundary, or a
    /// wall-time budget that the next tap might overrun (`done` taps so far this session).
    fn should_stop(&self, taps_done: u64, done: u64) -> Option<RunEnd> {
        if let Some(limit) = self.opts.max_wall {
            let elapsed = self.started.elapsed();
            let per_tap = if done > 0 {
                elapsed / done as u32
            } else {
                Duration::ZERO
            };
            if elapsed + per_tap * 2 >= limit {
                return Some(RunEnd::WallLimit);
            }
        }
        let stop_after = self.opts.stop_after.is_some_and(|k| taps_done >= k);
        (self.opts.stop.load(Ordering::Relaxed) || stop_after).then_some(RunEnd::Interrupted)
    }

    /// The taps, from the session's position to the end of the schedule or a stop; then the
    /// last checkpoint, levels.csv and run.json.
    fn taps<S: Scalar>(&mut self, s: &mut Session<S>) -> Result<RunEnd, RunError> {
        let schedule = s.schedule().clone();
        let total = schedule.total_taps();
        // Per-level statistics so far, from the rows already written (the printed values).
        let mut levels = Levels::new(&schedule);
        for r in taps::read(self.dir)? {
            levels.add(&schedule, &r);
            self.counts.unsettled_taps += u64::from(!r.settled);
        }
        self.info(State::Running, None)?;
        let every = self.scene.protocol.checkpoint_every as u64;
        let first = s.taps_done();
        let mut last_checkpoint = first;
        let end = loop {
            if s.is_finished() {
                break RunEnd::Finished;
            }
            if let Some(end) = self.should_stop(s.taps_done(), s.taps_done() - first) {
                break end;
            }
            let rec = match s.tap(Some(&self.opts.stop))? {
                TapEnd::Tap(r) => r,
                TapEnd::Finished => break RunEnd::Finished,
                TapEnd::Interrupted { steps } => {
                    // The session is back at the last tap boundary; the tap is redone on resume.
                    self.counts.steps_this_session += steps;
                    break RunEnd::Interrupted;
                }
            };
            let row = TapRow::of(&rec);
            self.taps.append(&row)?;
            self.store(s, || TapInfo::of(&rec))?;
            self.counts.steps_this_session += rec.steps;
            self.counts.taps_done = rec.tap;
            self.counts.unsettled_taps += u64::from(!rec.settled);
            levels.add(&schedule, &row);
            if rec.within == schedule.taps_per_level {
                levels.write(self.dir, &schedule, rec.level + 1)?;
            }
            if rec.tap % every == 0 || rec.tap == total {
                self.checkpoint(s)?;
                last_checkpoint = rec.tap;
            }
            let elapsed = self.started.elapsed();
            self.progress.tap(&row, total, elapsed, rec.tap - first);
        };
        if s.taps_done() != last_checkpoint {
            self.checkpoint(s)?;
        }
        let completed = (s.taps_done() / schedule.taps_per_level) as usize;
        levels.write(self.dir, &schedule, completed)?;
        self.finish(end, s.taps_done())?;
        Ok(end)
    }

    fn finish(&mut self, end: RunEnd, taps_done: u64) -> Result<(), RunError> {
        let state = match end {
            RunEnd::Finished => State::Done,
            RunEnd::Interrupted => State::Interrupted,
            RunEnd::WallLimit => State::WallLimit,
        };
        self.info(state, None)?;
        self.progress.finish();
        let why = match end {
            RunEnd::Finished => return Ok(()),
            RunEnd::Interrupted => "interrupted",
            RunEnd::WallLimit => "wall-time limit reached",
        };
        self.progress.message(&format!(
            "{why} after tap {taps_done}; continue with: polytap run --resume {}",
            self.dir.display()
        ));
        Ok(())
    }
}
