//! A run: one scene driven through its whole protocol in a run directory — preparation
//! (random placement, settling), the taps of the Γ schedule, measurement after each tap, and
//! the outputs, with checkpoints so an interrupted run resumes bit-exactly. `polytap run`,
//! `polytap reproduce` and cluster tasks all come through here, so every sweep uses the same
//! engine path.
//!
//! A run directory holds:
//!
//! | file | content | written |
//! |---|---|---|
//! | `scene.toml` | the resolved scene (every key explicit) | at the start |
//! | `taps.csv` | one row per tap: tap, Γ, branch, level, φ, φ_area, H, steps, settled, state hash | appended after every tap |
//! | `levels.csv` | per level: Γ, branch, n, mean/std/SEM of φ and φ_area over the averaged settled taps, unsettled taps | rewritten (atomically) after every level |
//! | `run.json` | scene, versions, config hash, build, status, counts, wall time, steps/s | at the start and the end |
//! | `checkpoint.bin` | the state at the last checkpointed tap boundary | every `checkpoint_every` taps, at the end, on interruption |
//!
//! `taps.csv` and `levels.csv` are a pure function of the scene: an interrupted and resumed
//! run writes the same bytes as an uninterrupted one (statistics are computed from the
//! printed values, so they do not depend on whether a value was just computed or re-read).
//! `run.json` carries wall times and is the one output that differs between runs.
#![allow(clippy::float_arithmetic)]

use crate::measure::{self, Stats};
use crate::num::{Fx, Scalar, ScalarKind};
use crate::protocol::deposition::{PlacementError, random_placement_until};
use crate::protocol::schedule::{Branch, Schedule, format_gamma};
use crate::rng::Pcg32;
use crate::scene::Scene;
use crate::state::checkpoint::{
    self, CheckpointData, CheckpointError, WorldSnapshot, write_atomic,
};
use crate::state::hash::{Encoder, StateHash, encode_world};
use crate::world::{BodyInit, World};
use core::fmt;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub const SCENE_FILE: &str = "scene.toml";
pub const TAPS_FILE: &str = "taps.csv";
pub const LEVELS_FILE: &str = "levels.csv";
pub const RUN_FILE: &str = "run.json";
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Files polytap writes into a run directory (all that `--force` removes).
pub const RUN_FILES: [&str; 10] = [
    SCENE_FILE,
    TAPS_FILE,
    LEVELS_FILE,
    RUN_FILE,
    CHECKPOINT_FILE,
    // What `write_atomic` leaves if killed mid-write.
    "scene.tmp",
    "taps.tmp",
    "levels.tmp",
    "run.tmp",
    "checkpoint.tmp",
];

pub const TAPS_HEADER: &str = "tap,gamma,branch,level,phi,phi_area,height,steps,settled,hash";
pub const LEVELS_HEADER: &str = "level,gamma,branch,n,mean_phi,std_phi,sem_phi,mean_phi_area,std_phi_area,sem_phi_area,unsettled,tau_phi,sem_phi_corr";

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

/// Why a run could not go on.
#[derive(Debug)]
pub enum RunError {
    /// A user mistake: bad scene, existing directory, bad checkpoint. Nothing was changed.
    Input(String),
    /// The simulation or the file system failed during the run.
    Failed(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Input(m) | RunError::Failed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RunError {}

fn io_failed(what: &str, path: &Path, e: std::io::Error) -> RunError {
    RunError::Failed(format!("{what} {}: {e}", path.display()))
}

/// The version string that goes into fingerprints and run.json.
pub fn polytap_version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// BLAKE3 of the resolved scene TOML, 32 hex digits: identifies a configuration.
pub fn config_hash(scene: &Scene) -> String {
    StateHash::of(scene.to_toml().as_bytes()).to_string()
}

/// The determinism fingerprint of a run: what must match for a checkpoint to be resumed.
pub fn fingerprint(scene: &Scene) -> String {
    let q = match scene.scalar_kind() {
        ScalarKind::Fixed => "Q32.32",
        ScalarKind::F64 => "f64",
    };
    format!(
        "polytap {}; {q}; state encoding v{}; config {}",
        polytap_version(),
        crate::state::hash::STATE_ENCODING_VERSION,
        config_hash(scene)
    )
}

/// Start a new run of `scene` in `dir`. The particles are placed before anything is written,
/// so a scene whose box cannot hold them leaves no file behind.
pub fn start(scene: &Scene, dir: &Path, opts: &RunOptions) -> Result<RunEnd, RunError> {
    scene
        .validate()
        .map_err(|e| RunError::Input(e.to_string()))?;
    // The directory's refusals first (read-only), so they do not wait for the placement;
    // `begin` checks again under the lock.
    refuse_non_directory(dir)?;
    if dir.is_dir() {
        RunLock::check(dir)?;
        if !opts.force {
            refuse_existing_run(dir)?;
        }
    }
    dispatch(scene, dir, None, opts, None)
}

/// Create (or, with `force`, clear) the run directory, lock it, and write the resolved scene
/// and the taps.csv header. Problems with the directory are the user's (`--out`): input errors.
fn begin(dir: &Path, scene: &Scene, force: bool) -> Result<RunLock, RunError> {
    refuse_non_directory(dir)?;
    let created = !dir.exists();
    if created {
        std::fs::create_dir_all(dir).map_err(|e| {
            RunError::Input(format!(
                "cannot create the run directory {}: {e}; choose another --out",
                dir.display()
            ))
        })?;
    }
    let undo = |lock: RunLock| {
        // Leave nothing of a start that failed: the files written so far, the lock, and the
        // directory if this run created it.
        for f in [SCENE_FILE, "scene.tmp", TAPS_FILE, "taps.tmp"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        drop(lock);
        if created {
            let _ = std::fs::remove_dir(dir);
        }
    };
    let lock = match RunLock::acquire(dir) {
        Ok(l) => l,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            return Err(e);
        }
    };
    if let Err(e) = prepare_directory(dir, force) {
        drop(lock);
        return Err(e);
    }
    for (file, text) in [
        (SCENE_FILE, scene.to_toml()),
        (TAPS_FILE, format!("{TAPS_HEADER}\n")),
    ] {
        if let Err(e) = write_atomic(&dir.join(file), text.as_bytes()) {
            undo(lock);
            let msg = format!("cannot write {}: {e}", dir.join(file).display());
            // A directory the user cannot write to is theirs to fix; a full or failing disk
            // is the environment's.
            return Err(match e.kind() {
                std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem => {
                    RunError::Input(format!("{msg}; choose another --out"))
                }
                _ => RunError::Failed(msg),
            });
        }
    }
    Ok(lock)
}

/// Continue the run in `dir` from its last checkpoint (or from the start, if it stopped before
/// the first one).
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunEnd, RunError> {
    let scene = read_scene(dir)?;
    let lock = RunLock::acquire(dir)?;
    let ckpt_path = dir.join(CHECKPOINT_FILE);
    let ckpt = match std::fs::read(&ckpt_path) {
        Ok(bytes) => {
            let data = checkpoint::decode(&bytes, &fingerprint(&scene))
                .map_err(|e| RunError::Input(format!("{}: {e}", ckpt_path.display())))?;
            if data.scene_toml != scene.to_toml() {
                return Err(RunError::Input(format!(
                    "{}: the checkpoint belongs to a different scene than {}",
                    ckpt_path.display(),
                    dir.join(SCENE_FILE).display()
                )));
            }
            Some(data)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // Without a checkpoint only a run that never finished a tap can go on (from the
            // start); rows in taps.csv mean the checkpoint was lost, and starting over would
            // silently throw them away.
            let rows = read_tap_rows(&dir.join(TAPS_FILE))?.len();
            if rows > 0 {
                return Err(RunError::Input(format!(
                    "{} is missing but {} has {rows} rows: the run cannot continue from tap {rows}; \
                     restore the checkpoint, or start again with --force (which discards the rows)",
                    ckpt_path.display(),
                    dir.join(TAPS_FILE).display()
                )));
            }
            None
        }
        Err(e) => {
            return Err(RunError::Input(format!(
                "cannot read the checkpoint {}: {e}",
                ckpt_path.display()
            )));
        }
    };
    let taps_done = ckpt.as_ref().map_or(0, |c| c.taps_done);
    truncate_taps(dir, taps_done)?;
    dispatch(&scene, dir, ckpt, opts, Some(lock))
}

pub const LOCK_FILE: &str = "run.lock";

/// The run directory's lock: `run.lock`, created exclusively, holding the owner's pid and
/// host, removed when the run ends (also by an error or Ctrl-C). A lock of this host whose
/// pid is no longer running (the run was killed) is stale: it is replaced, with a note. A
/// lock from another host (a shared file system) cannot be checked and is respected.
pub struct RunLock {
    path: PathBuf,
}

/// Who holds a lock, as its file says.
enum Holder {
    Running(String),
    Stale(String),
}

impl RunLock {
    fn holder(path: &Path) -> Option<Holder> {
        let text = std::fs::read_to_string(path).ok()?;
        let mut it = text.split_whitespace();
        let pid = it.next().and_then(|p| p.parse::<u32>().ok());
        let host = it.next().unwrap_or("").to_string();
        let who = |p: &dyn fmt::Display| {
            if host.is_empty() {
                format!("pid {p}")
            } else {
                format!("pid {p} on {host}")
            }
        };
        Some(match pid {
            Some(p) if !host.is_empty() && host != hostname() => Holder::Running(who(&p)),
            Some(p) if pid_running(p) => Holder::Running(who(&p)),
            Some(p) => Holder::Stale(who(&p)),
            None => Holder::Stale("no pid in it".into()),
        })
    }

    fn in_use(dir: &Path, path: &Path, who: &str) -> RunError {
        RunError::Input(format!(
            "{} is in use by another polytap run ({who}); wait for it to end or stop it (if no run uses the directory, remove {})",
            dir.display(),
            path.display()
        ))
    }

    /// Refuse a directory another run holds (read-only; `acquire` decides under the lock).
    pub fn check(dir: &Path) -> Result<(), RunError> {
        let path = dir.join(LOCK_FILE);
        match Self::holder(&path) {
            Some(Holder::Running(who)) => Err(Self::in_use(dir, &path, &who)),
            _ => Ok(()),
        }
    }

    pub fn acquire(dir: &Path) -> Result<RunLock, RunError> {
        let path = dir.join(LOCK_FILE);
        for _ in 0..2 {
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let me = format!("{} {}\n", std::process::id(), hostname());
                    if let Err(e) = f.write_all(me.as_bytes()).and_then(|()| f.sync_all()) {
                        let _ = std::fs::remove_file(&path);
                        return Err(RunError::Input(format!(
                            "cannot write the lock {}: {e}",
                            path.display()
                        )));
                    }
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    match Self::holder(&path) {
                        Some(Holder::Running(who)) => return Err(Self::in_use(dir, &path, &who)),
                        Some(Holder::Stale(who)) => {
                            eprintln!(
                                "note: {} was left by a run that is no longer running ({who}); taking it over",
                                path.display()
                            );
                            let _ = std::fs::remove_file(&path);
                        }
                        None => {} // removed meanwhile: try again
                    }
                }
                Err(e) => {
                    return Err(RunError::Input(format!(
                        "cannot lock the run directory ({}): {e}",
                        path.display()
                    )));
                }
            }
        }
        Err(RunError::Input(format!(
            "cannot lock the run directory: {} keeps reappearing (another run is starting in it)",
            path.display()
        )))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// This machine's host name (empty if it cannot be read).
fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is valid for its length; gethostname writes at most that many bytes.
    let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if r != 0 {
        return String::new();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end])
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_string()
}

/// Whether process `pid` exists (signal 0 probes without sending anything).
fn pid_running(pid: u32) -> bool {
    let Ok(p) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if p <= 0 {
        return false;
    }
    // SAFETY: kill with signal 0 only checks that the process exists and may be signalled.
    let r = unsafe { libc::kill(p, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Where a run directory stands, from its `run.json` and `taps.csv`.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// No run here yet.
    NotStarted,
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

/// The status of the run in `dir`.
pub fn status(dir: &Path) -> RunStatus {
    let Ok(text) = std::fs::read_to_string(dir.join(RUN_FILE)) else {
        return if dir.join(SCENE_FILE).exists() {
            RunStatus::Partial {
                taps_done: 0,
                total: 0,
                state: "starting".into(),
            }
        } else {
            RunStatus::NotStarted
        };
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return RunStatus::Failed {
            taps_done: 0,
            error: format!("{} is unreadable", dir.join(RUN_FILE).display()),
        };
    };
    let taps_done = v["taps_done"].as_u64().unwrap_or(0);
    let total = v["total_taps"].as_u64().unwrap_or(0);
    match v["status"].as_str().unwrap_or("") {
        "done" if taps_done == total => RunStatus::Done { taps: total },
        "failed" => RunStatus::Failed {
            taps_done,
            error: v["error"].as_str().unwrap_or("unknown error").to_string(),
        },
        s => RunStatus::Partial {
            taps_done,
            total,
            state: s.to_string(),
        },
    }
}

/// The resolved scene of an existing run directory.
pub fn read_scene(dir: &Path) -> Result<Scene, RunError> {
    let path = dir.join(SCENE_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        RunError::Input(format!(
            "{} is not a run directory: cannot read {}: {e}",
            dir.display(),
            path.display()
        ))
    })?;
    Scene::from_toml(&text).map_err(|e| RunError::Input(format!("{}: {e}", path.display())))
}

/// Drive the run (`lock`: the directory's lock when resuming; a new run takes it once its
/// particles are placed). A failure during the run is recorded in run.json (`failed`, with the
/// reason, while the lock is held), so the directory never claims to be running after an
/// error.
fn dispatch(
    scene: &Scene,
    dir: &Path,
    ckpt: Option<CheckpointData>,
    opts: &RunOptions,
    lock: Option<RunLock>,
) -> Result<RunEnd, RunError> {
    match scene.scalar_kind() {
        ScalarKind::Fixed => drive::<Fx>(scene, dir, ckpt, opts, lock),
        ScalarKind::F64 => drive::<f64>(scene, dir, ckpt, opts, lock),
    }
}

/// Clear polytap's files from an existing run directory (`--force`), or refuse it when it
/// holds a run and `force` is off.
fn prepare_directory(dir: &Path, force: bool) -> Result<(), RunError> {
    if !force {
        return refuse_existing_run(dir);
    }
    for p in RUN_FILES.iter().map(|f| dir.join(f)).filter(|p| p.exists()) {
        std::fs::remove_file(&p)
            .map_err(|e| RunError::Input(format!("--force cannot remove {}: {e}", p.display())))?;
    }
    Ok(())
}

/// Refuse a `--out` that exists and is not a directory.
fn refuse_non_directory(dir: &Path) -> Result<(), RunError> {
    if dir.exists() && !dir.is_dir() {
        return Err(RunError::Input(format!(
            "{} exists and is not a directory; choose another --out",
            dir.display()
        )));
    }
    Ok(())
}

/// Refuse a directory that holds polytap's files (without `--force`).
fn refuse_existing_run(dir: &Path) -> Result<(), RunError> {
    match RUN_FILES.iter().find(|f| dir.join(f).exists()) {
        Some(f) => Err(RunError::Input(format!(
            "{} already holds a run (found {f}); use --resume to continue it, or --force to replace it",
            dir.display()
        ))),
        None => Ok(()),
    }
}

/// Keep the header and the rows of taps `1..=taps_done` (the rest is redone bit-exactly).
fn truncate_taps(dir: &Path, taps_done: u64) -> Result<(), RunError> {
    let path = dir.join(TAPS_FILE);
    let rows = read_tap_rows(&path)?;
    let mut out = format!("{TAPS_HEADER}\n");
    for r in rows.iter().filter(|r| r.tap <= taps_done) {
        out.push_str(&r.line);
        out.push('\n');
    }
    let kept = rows.iter().filter(|r| r.tap <= taps_done).count() as u64;
    if kept != taps_done {
        return Err(RunError::Input(format!(
            "{} has {kept} rows up to tap {taps_done} but the checkpoint is at tap {taps_done}; the run directory was edited",
            path.display()
        )));
    }
    write_atomic(&path, out.as_bytes()).map_err(|e| io_failed("cannot write", &path, e))
}

/// One parsed row of taps.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct TapRow {
    pub tap: u64,
    pub gamma: f64,
    pub branch: Branch,
    pub level: usize,
    pub phi: f64,
    pub phi_area: f64,
    pub height: f64,
    pub steps: u64,
    pub settled: bool,
    pub hash: String,
    pub line: String,
}

impl TapRow {
    pub fn parse(line: &str) -> Option<TapRow> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 10 {
            return None;
        }
        Some(TapRow {
            tap: f[0].parse().ok()?,
            gamma: f[1].parse().ok()?,
            branch: Branch::parse(f[2])?,
            level: f[3].parse().ok()?,
            phi: f[4].parse().ok()?,
            phi_area: f[5].parse().ok()?,
            height: f[6].parse().ok()?,
            steps: f[7].parse().ok()?,
            settled: f[8].parse().ok()?,
            hash: f[9].to_string(),
            line: line.to_string(),
        })
    }
}

/// All rows of a taps.csv (a missing file has none; a malformed row is an error).
pub fn read_tap_rows(path: &Path) -> Result<Vec<TapRow>, RunError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_failed("cannot read", path, e)),
    };
    let mut rows = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(|e| io_failed("cannot read", path, e))?;
        if i == 0 || line.is_empty() {
            continue;
        }
        match TapRow::parse(&line) {
            Some(r) => rows.push(r),
            // A partial last line (a crash while writing) is dropped; the tap is redone.
            None => break,
        }
    }
    Ok(rows)
}

/// Statistics of one level over its averaged, settled taps.
#[derive(Clone, Debug, Default)]
struct LevelAcc {
    phi: Vec<f64>,
    phi_area: Vec<f64>,
    unsettled: u64,
}

/// The number as it is printed, read back: statistics use exactly the printed values.
fn printed(x: f64, decimals: usize) -> (String, f64) {
    let s = format!("{x:.decimals$}");
    let v = s.parse().expect("a formatted float parses");
    (s, v)
}

/// The canonical hash at a tap boundary: the world's state, the taps done, the RNG state.
pub fn tap_hash<S: Scalar>(w: &World<S>, taps_done: u64, rng: &Pcg32) -> StateHash {
    let mut e = Encoder::new();
    encode_world(&mut e, w);
    e.bytes.extend_from_slice(b"protocol");
    e.u64(taps_done);
    let (state, inc) = rng.to_parts();
    e.u64(state);
    e.u64(inc);
    StateHash::of(&e.bytes)
}

#[derive(serde::Serialize)]
struct RunInfo<'a> {
    polytap_version: &'a str,
    git_commit: &'a str,
    build_profile: &'a str,
    debug_assertions: bool,
    scalar: &'a str,
    config_hash: String,
    fingerprint: String,
    status: &'a str,
    error: Option<String>,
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

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
    last_line: Instant,
    label: String,
}

impl Progress {
    fn new(opts: &RunOptions, total: u64, done: u64) -> Progress {
        use std::io::IsTerminal;
        let label = opts
            .label
            .clone()
            .map(|l| format!("{l}: "))
            .unwrap_or_default();
        let bar = (!opts.quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix}{bar:30} {pos}/{len} taps  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_prefix(label.clone());
            b.set_position(done);
            b
        });
        Progress {
            bar,
            quiet: opts.quiet,
            last_line: Instant::now(),
            label,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn tap(
        &mut self,
        tap: u64,
        total: u64,
        gamma: &str,
        branch: Branch,
        phi: &str,
        elapsed: Duration,
        done_this_session: u64,
    ) {
        if let Some(b) = &self.bar {
            b.set_position(tap);
            b.set_message(format!("Γ {gamma} {branch}  φ {phi}"));
        } else if !self.quiet
            && (self.last_line.elapsed() >= Duration::from_secs(10) || tap == total)
        {
            self.last_line = Instant::now();
            let eta = if done_this_session > 0 {
                let per = elapsed.as_secs_f64() / done_this_session as f64;
                format!("{:.0}s", per * (total - tap) as f64)
            } else {
                "?".into()
            };
            eprintln!(
                "{}tap {tap}/{total}  Γ {gamma} {branch}  φ {phi}  ETA {eta}",
                self.label
            );
        }
    }

    fn message(&self, m: &str) {
        if let Some(b) = &self.bar {
            b.println(format!("{}{m}", self.label));
        } else if !self.quiet {
            eprintln!("{}{m}", self.label);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// The world a scene starts from — particles placed at random (seeded), not yet settled — and
/// the RNG after placement. A checkpoint's snapshot restores onto this.
pub fn build_world<S: Scalar>(scene: &Scene) -> Result<(World<S>, Pcg32), RunError> {
    build_world_until(scene, None)?.ok_or_else(|| RunError::Failed("interrupted".into()))
}

/// [`build_world`], polling `stop` while placing; `None` if it was set. A box that cannot
/// hold the particles is an input error.
pub fn build_world_until<S: Scalar>(
    scene: &Scene,
    stop: Option<&AtomicBool>,
) -> Result<Option<(World<S>, Pcg32)>, RunError> {
    let shape = scene
        .shape::<S>()
        .map_err(|e| RunError::Input(e.to_string()))?;
    let config = scene.world_config::<S>();
    let mut rng = Pcg32::new(scene.preparation.seed, 0);
    let poses = match random_placement_until(
        &shape,
        scene.particles.count as usize,
        &config.container,
        &mut rng,
        stop,
    ) {
        Ok(p) => p,
        Err(PlacementError::Interrupted) => return Ok(None),
        Err(PlacementError::TooNarrow { needed }) => {
            return Err(RunError::Input(format!(
                "box.width: {} is too narrow to place particles (allowed: more than {needed})",
                scene.container.width
            )));
        }
        Err(PlacementError::TooHigh { placed, height }) => {
            return Err(RunError::Input(format!(
                "box.height: only {placed} of {} particles found a place below {} (the loose column grew to {height:.1}); allowed: a taller or wider box, or fewer particles",
                scene.particles.count, scene.container.height
            )));
        }
    };
    let bodies: Vec<BodyInit<S>> = poses
        .into_iter()
        .map(|pose| BodyInit {
            shape: 0,
            pose,
            vel: Default::default(),
            angvel: S::ZERO,
        })
        .collect();
    let world =
        World::new(config, vec![shape], &bodies).map_err(|e| RunError::Input(e.to_string()))?;
    Ok(Some((world, rng)))
}

#[allow(clippy::too_many_lines)]
fn drive<S: Scalar>(
    scene: &Scene,
    dir: &Path,
    ckpt: Option<CheckpointData>,
    opts: &RunOptions,
    lock: Option<RunLock>,
) -> Result<RunEnd, RunError> {
    let started = Instant::now();
    let fp = fingerprint(scene);
    let total = scene.schedule().total_taps();
    let Some((mut world, mut rng)) = build_world_until::<S>(scene, Some(&opts.stop))? else {
        if !opts.quiet {
            eprintln!(
                "{}interrupted while placing the particles; {}",
                opts.label
                    .as_deref()
                    .map(|l| format!("{l}: "))
                    .unwrap_or_default(),
                if lock.is_some() {
                    format!(
                        "nothing was lost; continue with: polytap run --resume {}",
                        dir.display()
                    )
                } else {
                    "nothing was written".to_string()
                }
            );
        }
        return Ok(RunEnd::Interrupted);
    };
    // A new run takes its directory now that the particles are placed; held to the end.
    let _lock = match lock {
        Some(l) => l,
        None => begin(dir, scene, opts.force)?,
    };
    let mut info = RunInfoState::default();
    let r = drive_locked(
        scene, dir, ckpt, opts, &mut world, &mut rng, &mut info, started,
    );
    if let Err(RunError::Failed(m)) = &r {
        // Still holding the lock: run.json says why the run stopped (best effort; the error
        // is reported either way).
        let _ = write_run_json(
            dir,
            scene,
            &fp,
            "failed",
            Some(m.clone()),
            info.taps_done,
            total,
            &info,
            started,
        );
    }
    r
}

/// The run proper, with the directory locked and the world built: preparation (or the
/// checkpoint), then the taps. `info` holds the counts so far (for run.json on failure).
#[allow(clippy::too_many_lines, clippy::too_many_arguments)]
fn drive_locked<S: Scalar>(
    scene: &Scene,
    dir: &Path,
    ckpt: Option<CheckpointData>,
    opts: &RunOptions,
    world: &mut World<S>,
    rng: &mut Pcg32,
    info: &mut RunInfoState,
    started: Instant,
) -> Result<RunEnd, RunError> {
    let fp = fingerprint(scene);
    let schedule = scene.schedule();
    let total = schedule.total_taps();
    let mut progress = Progress::new(opts, total, ckpt.as_ref().map_or(0, |c| c.taps_done));
    let mut taps_done;
    match ckpt {
        Some(c) => {
            c.world.restore(world).map_err(|e| {
                RunError::Input(format!("{}: {e}", dir.join(CHECKPOINT_FILE).display()))
            })?;
            *rng = Pcg32::from_parts(c.rng_state, c.rng_inc);
            taps_done = c.taps_done;
            info.taps_done = taps_done;
            info.prep_steps = c.preparation_steps;
            info.prep_settled = c.preparation_settled;
        }
        None => {
            progress.message("preparing: random placement, settling");
            write_run_json(dir, scene, &fp, "preparing", None, 0, total, info, started)?;
            let cap = scene.preparation.settle_step_cap as u64;
            let mut steps = 0u64;
            while !world.is_at_rest() && steps < cap {
                world
                    .step()
                    .map_err(|e| RunError::Failed(format!("preparation: {e}")))?;
                steps += 1;
                if opts.stop.load(Ordering::Relaxed) {
                    // Nothing to keep: the preparation is redone (bit-exactly) on resume.
                    info.steps += steps;
                    write_run_json(
                        dir,
                        scene,
                        &fp,
                        "interrupted",
                        None,
                        0,
                        total,
                        info,
                        started,
                    )?;
                    progress.finish();
                    progress.message(&format!(
                        "interrupted while settling the deposit (step {steps}); continue with: polytap run --resume {} (settling starts again)",
                        dir.display()
                    ));
                    return Ok(RunEnd::Interrupted);
                }
            }
            info.prep_steps = steps;
            info.prep_settled = world.is_at_rest();
            info.steps += steps;
            if !info.prep_settled {
                progress.message(&format!(
                    "warning: the deposit did not come to rest within {cap} steps; tapping anyway"
                ));
            }
            taps_done = 0;
            write_checkpoint(
                dir,
                scene,
                &fp,
                0,
                info,
                rng,
                &WorldSnapshot::capture(world),
            )?;
        }
    }

    // Per-level statistics so far, from the rows already written (exactly the printed values).
    let mut levels: Vec<LevelAcc> = vec![LevelAcc::default(); schedule.levels.len()];
    for r in read_tap_rows(&dir.join(TAPS_FILE))? {
        let (_, within) = schedule.locate(r.tap);
        if r.level < levels.len() && schedule.is_averaged(within) {
            add_to_level(&mut levels[r.level], r.phi, r.phi_area, r.settled);
        }
        info.unsettled += u64::from(!r.settled);
    }
    write_run_json(
        dir, scene, &fp, "running", None, taps_done, total, info, started,
    )?;

    let taps_path = dir.join(TAPS_FILE);
    let mut taps_file = OpenOptions::new()
        .append(true)
        .open(&taps_path)
        .map_err(|e| io_failed("cannot open", &taps_path, e))?;
    let every = scene.protocol.checkpoint_every as u64;
    let cap = scene.protocol.step_cap as u64;
    let session_start = taps_done;
    let mut end = RunEnd::Finished;
    let mut last_checkpoint = taps_done;
    let mut boundary = WorldSnapshot::capture(world);
    while taps_done < total {
        // Stop before starting a tap that might not finish within the wall-time limit.
        if let Some(limit) = opts.max_wall {
            let done = taps_done - session_start;
            let per_tap = if done > 0 {
                started.elapsed() / done as u32
            } else {
                Duration::ZERO
            };
            if started.elapsed() + per_tap * 2 >= limit {
                end = RunEnd::WallLimit;
                break;
            }
        }
        if opts.stop.load(Ordering::Relaxed) || opts.stop_after.is_some_and(|k| taps_done >= k) {
            end = RunEnd::Interrupted;
            break;
        }
        let tap = taps_done + 1;
        let (li, within) = schedule.locate(tap);
        let level = schedule.levels[li];
        let outcome = match crate::protocol::tap::tap(
            world,
            S::from_f64(level.gamma.to_f64()),
            cap,
            Some(&opts.stop),
        ) {
            Ok(o) => o,
            Err(e) => {
                let msg = format!("tap {tap} (Γ = {}): {e}", format_gamma(level.gamma));
                let _ = write_run_json(
                    dir,
                    scene,
                    &fp,
                    "failed",
                    Some(msg.clone()),
                    taps_done,
                    total,
                    info,
                    started,
                );
                progress.finish();
                return Err(RunError::Failed(msg));
            }
        };
        let steps = outcome.steps;
        info.steps += steps;
        if outcome.interrupted {
            // Back to the last tap boundary; the tap in flight is redone on resume.
            boundary
                .restore(world)
                .map_err(|e| RunError::Failed(e.to_string()))?;
            end = RunEnd::Interrupted;
            break;
        }
        let settled = outcome.settled;
        let pf = measure::packing_fraction(world);
        let hash = tap_hash(world, tap, rng);
        let (phi_s, phi) = printed(pf.phi, 10);
        let (area_s, phi_area) = printed(pf.phi_area, 10);
        let (height_s, _) = printed(pf.height, 6);
        let gamma_s = format_gamma(level.gamma);
        let line = format!(
            "{tap},{gamma_s},{},{li},{phi_s},{area_s},{height_s},{steps},{settled},{hash}\n",
            level.branch
        );
        taps_file
            .write_all(line.as_bytes())
            .map_err(|e| io_failed("cannot append to", &taps_path, e))?;
        taps_done = tap;
        info.taps_done = taps_done;
        info.unsettled += u64::from(!settled);
        if schedule.is_averaged(within) {
            add_to_level(&mut levels[li], phi, phi_area, settled);
        }
        if within == schedule.taps_per_level {
            write_levels(dir, &schedule, &levels, li + 1)?;
        }
        if taps_done % every == 0 || taps_done == total {
            taps_file
                .sync_data()
                .map_err(|e| io_failed("cannot sync", &taps_path, e))?;
            boundary = WorldSnapshot::capture(world);
            write_checkpoint(dir, scene, &fp, taps_done, info, rng, &boundary)?;
            last_checkpoint = taps_done;
        } else {
            boundary = WorldSnapshot::capture(world);
        }
        progress.tap(
            tap,
            total,
            &gamma_s,
            level.branch,
            &phi_s,
            started.elapsed(),
            taps_done - session_start,
        );
    }
    if taps_done != last_checkpoint {
        taps_file
            .sync_data()
            .map_err(|e| io_failed("cannot sync", &taps_path, e))?;
        write_checkpoint(dir, scene, &fp, taps_done, info, rng, &boundary)?;
    }
    let completed = (taps_done / schedule.taps_per_level) as usize;
    write_levels(dir, &schedule, &levels, completed)?;
    let status = match end {
        RunEnd::Finished => "done",
        RunEnd::Interrupted => "interrupted",
        RunEnd::WallLimit => "wall-limit",
    };
    write_run_json(
        dir, scene, &fp, status, None, taps_done, total, info, started,
    )?;
    progress.finish();
    match end {
        RunEnd::Finished => {}
        RunEnd::Interrupted => progress.message(&format!(
            "interrupted after tap {taps_done}; continue with: polytap run --resume {}",
            dir.display()
        )),
        RunEnd::WallLimit => progress.message(&format!(
            "wall-time limit reached after tap {taps_done}; continue with: polytap run --resume {}",
            dir.display()
        )),
    }
    Ok(end)
}

#[derive(Default)]
struct RunInfoState {
    taps_done: u64,
    prep_steps: u64,
    prep_settled: bool,
    unsettled: u64,
    steps: u64,
}

fn add_to_level(acc: &mut LevelAcc, phi: f64, phi_area: f64, settled: bool) {
    if settled {
        acc.phi.push(phi);
        acc.phi_area.push(phi_area);
    } else {
        acc.unsettled += 1;
    }
}

/// levels.csv for the first `completed` levels.
fn write_levels(
    dir: &Path,
    schedule: &Schedule,
    levels: &[LevelAcc],
    completed: usize,
) -> Result<(), RunError> {
    let mut out = format!("{LEVELS_HEADER}\n");
    for (i, acc) in levels.iter().enumerate().take(completed) {
        let l = schedule.levels[i];
        let (a, b): (Stats, Stats) = (measure::stats(&acc.phi), measure::stats(&acc.phi_area));
        out.push_str(&format!(
            "{i},{},{},{},{:.10},{:.10},{:.10},{:.10},{:.10},{:.10},{},{:.4},{:.10}\n",
            format_gamma(l.gamma),
            l.branch,
            a.n,
            a.mean,
            a.std,
            a.sem,
            b.mean,
            b.std,
            b.sem,
            acc.unsettled,
            a.tau,
            a.sem_corr
        ));
    }
    let path = dir.join(LEVELS_FILE);
    write_atomic(&path, out.as_bytes()).map_err(|e| io_failed("cannot write", &path, e))
}

fn write_checkpoint(
    dir: &Path,
    scene: &Scene,
    fp: &str,
    taps_done: u64,
    info: &RunInfoState,
    rng: &Pcg32,
    world: &WorldSnapshot,
) -> Result<(), RunError> {
    let (state, inc) = rng.to_parts();
    let data = CheckpointData {
        scene_toml: scene.to_toml(),
        taps_done,
        preparation_steps: info.prep_steps,
        preparation_settled: info.prep_settled,
        rng_state: state,
        rng_inc: inc,
        world: world.clone(),
    };
    let path = dir.join(CHECKPOINT_FILE);
    write_atomic(&path, &checkpoint::encode(&data, fp))
        .map_err(|e| io_failed("cannot write", &path, e))
}

#[allow(clippy::too_many_arguments)]
fn write_run_json(
    dir: &Path,
    scene: &Scene,
    fp: &str,
    status: &str,
    error: Option<String>,
    taps_done: u64,
    total: u64,
    info: &RunInfoState,
    started: Instant,
) -> Result<(), RunError> {
    let wall = started.elapsed().as_secs_f64();
    let ri = RunInfo {
        polytap_version: polytap_version(),
        git_commit: env!("POLYTAP_GIT_COMMIT"),
        build_profile: env!("POLYTAP_BUILD_PROFILE"),
        debug_assertions: cfg!(debug_assertions),
        scalar: &scene.scalar,
        config_hash: config_hash(scene),
        fingerprint: fp.to_string(),
        status,
        error,
        taps_done,
        total_taps: total,
        unsettled_taps: info.unsettled,
        preparation_steps: info.prep_steps,
        preparation_settled: info.prep_settled,
        steps_this_session: info.steps,
        wall_time_s: wall,
        steps_per_s: if wall > 0.0 {
            info.steps as f64 / wall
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

/// Checkpoint problems surface as input errors (the user pointed at a bad file).
impl From<CheckpointError> for RunError {
    fn from(e: CheckpointError) -> Self {
        RunError::Input(e.to_string())
    }
}
