//! `run.json`: the run's identity (versions, build, config hash, fingerprint, the scene), its
//! status and counts, and the wall time of the last session — the one place that writes and
//! reads it. Written at the start, at each state change and at the end; the one output that
//! differs between otherwise identical runs (wall times). `run_format` versions the layout.
#![allow(clippy::float_arithmetic)]

use super::{RUN_FILE, RunError, SCENE_FILE, config_hash, io_failed, polytap_version};
use crate::bounded::{self, Kind};
use crate::scene::Scene;
use crate::state::checkpoint::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The version of run.json's layout (absent in files written before it was recorded: 1).
pub const RUN_FORMAT: u32 = 1;

/// What a run is doing, as run.json says.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum State {
    Preparing,
    Running,
    Done,
    Interrupted,
    WallLimit,
    Failed,
}

/// The counts a run keeps for run.json.
#[derive(Clone, Debug, Default)]
pub struct Counts {
    pub taps_done: u64,
    pub total_taps: u64,
    pub unsettled_taps: u64,
    pub preparation_steps: u64,
    pub preparation_settled: bool,
    /// Steps taken by this process (since start or resume).
    pub steps_this_session: u64,
}

#[derive(Serialize)]
struct RunInfo<'a> {
    run_format: u32,
    polytap_version: &'a str,
    git_commit: &'a str,
    build_profile: &'a str,
    debug_assertions: bool,
    scalar: &'a str,
    config_hash: String,
    fingerprint: &'a str,
    status: State,
    error: Option<&'a str>,
    taps_done: u64,
    total_taps: u64,
    unsettled_taps: u64,
    preparation_steps: u64,
    preparation_settled: bool,
    steps_this_session: u64,
    wall_time_s: f64,
    steps_per_s: f64,
    scene: &'a Scene,
}

/// The part of run.json that [`status`] reads.
#[derive(Deserialize)]
struct StatusFields {
    #[serde(default)]
    status: String,
    #[serde(default)]
    error: Option<String>,
    #[serde(default)]
    taps_done: u64,
    #[serde(default)]
    total_taps: u64,
}

/// Write run.json (atomically).
pub fn write(
    dir: &Path,
    scene: &Scene,
    fingerprint: &str,
    state: State,
    error: Option<&str>,
    counts: &Counts,
    wall_time_s: f64,
) -> Result<(), RunError> {
    let ri = RunInfo {
        run_format: RUN_FORMAT,
        polytap_version: polytap_version(),
        git_commit: env!("POLYTAP_GIT_COMMIT"),
        build_profile: env!("POLYTAP_BUILD_PROFILE"),
        debug_assertions: cfg!(debug_assertions),
        scalar: scene.scalar.name(),
        config_hash: config_hash(scene),
        fingerprint,
        status: state,
        error,
        taps_done: counts.taps_done,
        total_taps: counts.total_taps,
        unsettled_taps: counts.unsettled_taps,
        preparation_steps: counts.preparation_steps,
        preparation_settled: counts.preparation_settled,
        steps_this_session: counts.steps_this_session,
        wall_time_s,
        steps_per_s: if wall_time_s > 0.0 {
            counts.steps_this_session as f64 / wall_time_s
        } else {
            0.0
        },
        scene,
    };
    let path = dir.join(RUN_FILE);
    let text = serde_json::to_string_pretty(&ri).expect("run info serialises");
    write_atomic(&path, format!("{text}\n").as_bytes())
        .map_err(|e| io_failed("cannot write", &path, e))
}

/// Where a run directory stands, from its `run.json`.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// No run here: the path is missing, not a directory, a directory without scene.toml, or
    /// its run.json is not a file polytap reads (a device, a FIFO, …) — `why` says which.
    NoRun { why: String },
    /// A run directory (scene.toml) whose run has not started (no run.json yet).
    NotStarted,
    /// run.json is unreadable or invalid: the counts are taps.csv's rows and the scene's
    /// schedule. `polytap run --resume` continues it (and rewrites run.json).
    Damaged {
        taps_done: u64,
        total: u64,
        why: String,
    },
    /// Finished: every tap done.
    Done { taps: u64 },
    /// Started, not finished (running now, interrupted, stopped at a wall-time limit, or
    /// killed), with the taps written so far.
    Partial {
        taps_done: u64,
        total: u64,
        state: String,
    },
    /// Stopped by an error; the message is the last error line.
    Failed { taps_done: u64, error: String },
}

impl RunStatus {
    /// One line for people: "done (40 taps)", "interrupted: 12/40 taps", …
    pub fn describe(&self) -> String {
        match self {
            RunStatus::NoRun { why } => format!("no run here: {why}"),
            RunStatus::NotStarted => "not started".into(),
            RunStatus::Damaged {
                taps_done,
                total,
                why,
            } => format!(
                "{why}; {taps_done}/{total} taps in taps.csv; continue with polytap run --resume, which rewrites it"
            ),
            RunStatus::Done { taps } => format!("done ({taps} taps)"),
            RunStatus::Partial {
                taps_done,
                total,
                state,
            } => {
                let what = match state.as_str() {
                    "running" => "running (or killed)",
                    "wall-limit" => "stopped at the wall-time limit",
                    s => s,
                };
                format!("{what}: {taps_done}/{total} taps")
            }
            RunStatus::Failed { taps_done, error } => {
                format!("failed after {taps_done} taps: {error}")
            }
        }
    }
}

/// The status of a run a sweep plans in `dir` (`collect`): as [`status`], but a directory
/// that does not hold a scene yet (or is not there yet) is a run not started, not a mistake.
pub fn planned_status(dir: &Path) -> RunStatus {
    match status(dir) {
        RunStatus::NoRun { .. } if std::fs::symlink_metadata(dir.join(SCENE_FILE)).is_err() => {
            RunStatus::NotStarted
        }
        s => s,
    }
}

/// The status of the run in `dir` (reading only: run.json, and for a damaged run.json
/// scene.toml and taps.csv, each bounded).
pub fn status(dir: &Path) -> RunStatus {
    let no_run = |why: String| RunStatus::NoRun { why };
    match std::fs::metadata(dir) {
        Err(e) => return no_run(format!("cannot read {}: {e}", dir.display())),
        Ok(m) if !m.is_dir() => {
            return no_run(format!(
                "{} is {}, not a run directory",
                dir.display(),
                bounded::type_name(m.file_type())
            ));
        }
        Ok(_) => {}
    }
    let text = match bounded::read_string(&dir.join(RUN_FILE), Kind::RunJson) {
        Err(e) => return no_run(e.to_string()),
        Ok(Some(t)) => t,
        Ok(None) => {
            return if std::fs::symlink_metadata(dir.join(SCENE_FILE)).is_ok() {
                RunStatus::NotStarted
            } else {
                no_run(format!("{} holds no run (no {SCENE_FILE})", dir.display()))
            };
        }
    };
    let v = match serde_json::from_str::<StatusFields>(&text) {
        Ok(v) => v,
        Err(e) => {
            let taps_done = super::taps::read(dir).map_or(0, |r| r.len() as u64);
            let total = super::read_scene(dir)
                .ok()
                .map(|s| s.schedule().total_taps())
                .unwrap_or(0);
            return RunStatus::Damaged {
                taps_done,
                total,
                why: format!("{} is unreadable ({e})", dir.join(RUN_FILE).display()),
            };
        }
    };
    match v.status.as_str() {
        "done" if v.taps_done == v.total_taps => RunStatus::Done { taps: v.total_taps },
        "failed" => RunStatus::Failed {
            taps_done: v.taps_done,
            error: v.error.unwrap_or_else(|| "unknown error".into()),
        },
        _ => RunStatus::Partial {
            taps_done: v.taps_done,
            total: v.total_taps,
            state: v.status,
        },
    }
}
