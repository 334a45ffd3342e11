//! The run directory: its files, their formats, and the rules for creating, replacing and
//! reading one — the single owner of every file a run writes. `run.rs` drives a session and
//! writes through this module; report, reproduce, slurm, golden and the tests read through it.
//!
//! | file | content | owner | written |
//! |---|---|---|---|
//! | `scene.toml` | the resolved scene (every key explicit) | [`read_scene`], `Scene::to_toml` | at the start |
//! | `taps.csv` | one row per tap: tap, Γ, branch, level, φ, φ_area, H, steps, settled, state hash | [`taps`] | appended after every tap |
//! | `levels.csv` | per level: Γ, branch, n, mean/std/SEM of φ and φ_area over the averaged settled taps, unsettled taps, τ, corrected SEM | [`levels`] | rewritten (atomically) after every level |
//! | `run.json` | versions, build, config hash, fingerprint, status, counts, wall time, the scene | [`info`] | at the start, each state change, the end |
//! | `checkpoint.bin` | the state at the last checkpointed tap boundary, and the marks (length, BLAKE3) of the prefix of taps.csv and `states/` it counts on, which a resume verifies first ([`resume`]) | [`write_checkpoint`], [`read_checkpoint`] (format: `state::checkpoint`) | every `checkpoint_every` taps, at the end, on interruption |
//! | `run.lock` | the pid and host of the process working in the directory | [`lock`] | while a run works in it |
//! | `states/` | with `[output] states`: the microstate (particles, contacts, box) of the deposit and every K-th tap | [`states`] | appended after each stored tap |
//!
//! `taps.csv` and `levels.csv` are a pure function of the scene: an interrupted and resumed
//! run writes the same bytes as an uninterrupted one (statistics are computed from the
//! printed values, so they do not depend on whether a value was just computed or re-read).
//! `run.json` carries wall times and is the one output that differs between runs.

pub mod info;
pub mod levels;
pub mod lock;
pub mod resume;
pub mod states;
pub mod taps;

pub use info::RunStatus;
pub use lock::RunLock;

use crate::bounded::{self, Kind};
use crate::num::ScalarKind;
use crate::scene::{Scene, ValidScene};
use crate::state::checkpoint::{self, CheckpointData, FileMark, write_atomic};
use crate::state::hash::StateHash;
use std::path::Path;

pub const SCENE_FILE: &str = "scene.toml";
pub const TAPS_FILE: &str = "taps.csv";
pub const LEVELS_FILE: &str = "levels.csv";
pub const RUN_FILE: &str = "run.json";
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
pub const LOCK_FILE: &str = "run.lock";
/// Files polytap writes into a run directory (all that `--force` removes, with the temporaries
/// `checkpoint::write_atomic` names `.<file>.<pid>.<n>.tmp` and the `states/` directory once
/// it is empty).
pub const RUN_FILES: [&str; 14] = [
    SCENE_FILE,
    TAPS_FILE,
    LEVELS_FILE,
    RUN_FILE,
    CHECKPOINT_FILE,
    // What older versions' `write_atomic` left if killed mid-write.
    "scene.tmp",
    "taps.tmp",
    "levels.tmp",
    "run.tmp",
    "checkpoint.tmp",
    "states/index.csv",
    "states/index.tmp",
    "states/bodies.csv.gz",
    "states/contacts.csv.gz",
];

/// A running BLAKE3 of the bytes written to a file so far (seeded with the bytes it already
/// held): what a checkpoint records of taps.csv and the states ([`FileMark`]), kept as the
/// rows are appended so that nothing is read back to take the mark.
#[derive(Clone, Debug, Default)]
pub struct Digest {
    len: u64,
    hasher: blake3::Hasher,
}

impl Digest {
    /// The digest of `bytes`.
    pub fn of(bytes: &[u8]) -> Digest {
        let mut d = Digest::default();
        d.update(bytes);
        d
    }

    pub fn update(&mut self, bytes: &[u8]) {
        self.hasher.update(bytes);
        self.len += bytes.len() as u64;
    }

    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn mark(&self) -> FileMark {
        FileMark {
            len: self.len,
            blake3: *self.hasher.finalize().as_bytes(),
        }
    }
}

pub use crate::error::RunError;

pub(crate) fn io_failed(what: &str, path: &Path, e: std::io::Error) -> RunError {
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

/// The resolved scene of an existing run directory.
pub fn read_scene(dir: &Path) -> Result<ValidScene, RunError> {
    let path = dir.join(SCENE_FILE);
    let text = bounded::read_string(&path, Kind::Scene)
        .map_err(|e| RunError::Input(format!("{} is not a run directory: {e}", dir.display())))?
        .ok_or_else(|| {
            RunError::Input(format!(
                "{} is not a run directory: cannot read {}: No such file or directory (os error 2)",
                dir.display(),
                path.display()
            ))
        })?;
    Scene::from_toml(&text).map_err(|e| RunError::Input(format!("{}: {e}", path.display())))
}

/// The checks a new run makes before it places its particles (read-only): `dir` is not a
/// file, no other run holds it, without `force` it holds no run, and with `force` everything
/// it would remove can be removed ([`plan_force`]); `states` is not in the way of a scene
/// that stores states (`states_wanted`).
pub fn check_new(dir: &Path, force: bool, states_wanted: bool) -> Result<(), RunError> {
    refuse_non_directory(dir)?;
    if dir.is_dir() {
        RunLock::check(dir)?;
        if force {
            plan_force(dir, states_wanted)?;
        } else {
            refuse_existing_run(dir)?;
            check_states_entry(dir, states_wanted, false)?;
        }
    }
    Ok(())
}

/// What `--force` removes from a run directory: polytap's files (each a regular file or a
/// link, removed as the link), and `states/` once empty.
#[derive(Debug)]
pub struct Removal {
    /// In the order of removal: checkpoint.bin first (an interrupted removal never leaves a
    /// run that resumes half-cleared), scene.toml last.
    files: Vec<std::path::PathBuf>,
    states_dir: Option<std::path::PathBuf>,
}

/// What `dir`'s `states` is: absent or a real directory are fine; a link never (`--force`
/// would follow it into another run); a file only when the scene stores no states.
fn check_states_entry(dir: &Path, states_wanted: bool, force: bool) -> Result<bool, RunError> {
    let p = dir.join(states::STATES_DIR);
    let refuse = |what: &str| {
        RunError::Input(format!(
            "{} is {what}; {} must be the run's own directory (or absent) — move it away, or choose another --out",
            p.display(),
            p.display()
        ))
    };
    match std::fs::symlink_metadata(&p) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(RunError::Input(format!("cannot read {}: {e}", p.display()))),
        Ok(m) if m.file_type().is_dir() => Ok(true),
        Ok(m) if m.file_type().is_symlink() && (force || states_wanted) => {
            Err(refuse("a symbolic link"))
        }
        Ok(m) if states_wanted => Err(refuse(bounded::type_name(m.file_type()))),
        Ok(_) => Ok(false),
    }
}

/// Plan `--force`'s removal, reading only (lstat, nothing followed): every polytap file and
/// leftover temporary in `dir` and `dir/states` must be a regular file or a link, else the
/// whole `--force` is refused, naming the path and what it is, before anything is removed.
pub fn plan_force(dir: &Path, states_wanted: bool) -> Result<Removal, RunError> {
    let states_dir = check_states_entry(dir, states_wanted, true)?;
    let mut names: Vec<String> = RUN_FILES.iter().map(|f| f.to_string()).collect();
    // The temporaries of this version's write_atomic, beside the files they were for.
    for (sub, of) in [
        (
            "",
            &[
                SCENE_FILE,
                TAPS_FILE,
                LEVELS_FILE,
                RUN_FILE,
                CHECKPOINT_FILE,
            ][..],
        ),
        ("states/", &[states::INDEX_FILE][..]),
    ] {
        if sub.is_empty() || states_dir {
            let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
                continue;
            };
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if of.iter().any(|f| checkpoint::is_temp_of(&n, f)) {
                    names.push(format!("{sub}{n}"));
                }
            }
        }
    }
    names.sort();
    names.dedup();
    // checkpoint.bin first, scene.toml last.
    names.sort_by_key(|n| match n.as_str() {
        CHECKPOINT_FILE => 0,
        SCENE_FILE => 2,
        _ => 1,
    });
    let mut files = Vec::new();
    for n in names {
        if n.starts_with("states/") && !states_dir {
            continue;
        }
        let p = dir.join(&n);
        match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(RunError::Input(format!(
                    "--force cannot remove {}: {e}; nothing was removed",
                    p.display()
                )));
            }
            Ok(m) if m.file_type().is_file() || m.file_type().is_symlink() => files.push(p),
            Ok(m) => {
                return Err(RunError::Input(format!(
                    "--force cannot remove {}: it is {}, not a file polytap wrote; nothing was removed — move it away, or choose another --out",
                    p.display(),
                    bounded::type_name(m.file_type())
                )));
            }
        }
    }
    Ok(Removal {
        files,
        states_dir: states_dir.then(|| dir.join(states::STATES_DIR)),
    })
}

/// Carry out a [`Removal`]: every file is first moved into a staging directory beside them
/// (same file system); if any move fails, the moved ones are put back and nothing is lost.
/// Then the staging directory is removed, and `states/` if it is empty.
fn remove_all(dir: &Path, r: &Removal) -> Result<(), RunError> {
    if r.files.is_empty() {
        return Ok(());
    }
    let stage = dir.join(format!(".polytap-force-{}", std::process::id()));
    std::fs::create_dir(&stage).map_err(|e| {
        RunError::Input(format!(
            "--force cannot stage the removal in {}: {e}; nothing was removed",
            stage.display()
        ))
    })?;
    let mut moved: Vec<(&Path, std::path::PathBuf)> = Vec::new();
    for (k, p) in r.files.iter().enumerate() {
        let to = stage.join(k.to_string());
        if let Err(e) = std::fs::rename(p, &to) {
            for (from, to) in moved.iter().rev() {
                let _ = std::fs::rename(to, from);
            }
            let _ = std::fs::remove_dir(&stage);
            return Err(RunError::Input(format!(
                "--force cannot remove {}: {e}; nothing was removed",
                p.display()
            )));
        }
        moved.push((p, to));
    }
    std::fs::remove_dir_all(&stage)
        .map_err(|e| io_failed("cannot remove the staged files of --force in", &stage, e))?;
    if let Some(s) = &r.states_dir {
        // Only if empty: a user's own files in it are left alone.
        let _ = std::fs::remove_dir(s);
    }
    Ok(())
}

/// Create (or, with `force`, clear) the run directory, lock it, and write the resolved scene
/// and the taps.csv header. Problems with the directory are the user's (`--out`): input errors.
/// A start that fails leaves nothing behind (not even the directory, if it created it).
pub fn create(dir: &Path, scene: &Scene, force: bool) -> Result<RunLock, RunError> {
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
    if let Err(e) = clear(dir, force, scene.output.states.is_some()) {
        drop(lock);
        return Err(e);
    }
    let written = write_atomic(&dir.join(SCENE_FILE), scene.to_toml().as_bytes())
        .map_err(|e| (SCENE_FILE, e))
        .and_then(|()| taps::create(dir).map_err(|e| (TAPS_FILE, e)));
    if let Err((file, e)) = written {
        undo(lock);
        let msg = format!("cannot write {}: {e}", dir.join(file).display());
        // A directory the user cannot write to is theirs to fix; a full or failing disk is the
        // environment's.
        return Err(match e.kind() {
            std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem => {
                RunError::Input(format!("{msg}; choose another --out"))
            }
            _ => RunError::Failed(msg),
        });
    }
    Ok(lock)
}

/// Clear polytap's files from an existing run directory (`--force`: planned, then removed,
/// all or nothing), or refuse it when it holds a run and `force` is off.
fn clear(dir: &Path, force: bool, states_wanted: bool) -> Result<(), RunError> {
    if !force {
        refuse_existing_run(dir)?;
        return check_states_entry(dir, states_wanted, false).map(|_| ());
    }
    let plan = plan_force(dir, states_wanted)?;
    remove_all(dir, &plan)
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

/// Write the run's checkpoint (atomically), stamped with its fingerprint.
pub fn write_checkpoint(dir: &Path, fp: &str, data: &CheckpointData) -> Result<(), RunError> {
    let path = dir.join(CHECKPOINT_FILE);
    write_atomic(&path, &checkpoint::encode(data, fp))
        .map_err(|e| io_failed("cannot write", &path, e))
}

/// The checkpoint a resumed run of `scene` in `dir` continues from: `None` if the run stopped
/// before its first checkpoint (then taps.csv must have no rows — else the checkpoint was
/// lost, and starting over would silently throw the rows away). A checkpoint of another
/// build, scalar or scene is refused with the reason.
pub fn read_checkpoint(dir: &Path, scene: &ValidScene) -> Result<Option<CheckpointData>, RunError> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = bounded::read(&path, Kind::Checkpoint)
        .map_err(|e| RunError::Input(format!("cannot read the checkpoint: {e}")))?;
    match bytes {
        Some(bytes) => {
            let data = checkpoint::decode(&bytes, &fingerprint(scene))
                .map_err(|e| RunError::Input(format!("{}: {e}", path.display())))?;
            if data.scene_toml != scene.to_toml() {
                return Err(RunError::Input(format!(
                    "{}: the checkpoint belongs to a different scene than {}",
                    path.display(),
                    dir.join(SCENE_FILE).display()
                )));
            }
            Ok(Some(data))
        }
        None => {
            let rows = taps::read(dir)?.len();
            if rows > 0 {
                return Err(RunError::Input(format!(
                    "{} is missing but {} has {rows} rows: the run cannot continue from tap {rows}; \
                     restore the checkpoint, or start again with --force (which discards the rows)",
                    path.display(),
                    dir.join(TAPS_FILE).display()
                )));
            }
            Ok(None)
        }
    }
}
