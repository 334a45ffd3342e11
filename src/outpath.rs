//! Where a command may write, and how: the one owner of output targets and atomic writes for
//! every command that writes outside its own run directory (export, render, figures,
//! tradeoff, reproduce, slurm, golden --bless).
//!
//! The rule, checked before any work is done (so a refusal costs nothing and changes nothing):
//! - a path is normalised first — the deepest ancestor that exists is resolved (symlinks
//!   included), the rest applied lexically — so `new/.`, `x/../new/.` and `a//b/` are accepted;
//! - an output file is a regular file or absent: never a directory, symlink, FIFO, socket or
//!   device (an atomic write would replace the node, not write into it);
//! - nothing is written over a file a run directory owns (scene.toml, taps.csv, levels.csv,
//!   run.json, checkpoint.bin, run.lock, their temporaries) nor anywhere under a run's
//!   `states/`; a run directory is not another command's `--out`;
//! - a file is written atomically: a temporary created exclusively beside the target
//!   (`.<name>.<pid>.<n>.tmp`, `create_new`, so it never follows or truncates an existing
//!   file), synced, the target checked again, then renamed over it.
//!
//! And [`io_error`], the one rule that turns an I/O error into an exit code: a mistake in the
//! path the user gave (missing parent, not a directory, permission, read-only file system,
//! bad name) is [`RunError::Input`] (exit 2); anything else that fails while writing — a full
//! disk, an I/O error — is [`RunError::Failed`] (exit 1).

use crate::error::RunError;
use crate::rundir::RUN_FILES;
use std::fs::{self, File, OpenOptions};
use std::io::{self, ErrorKind, Write};
use std::path::{Component, Path, PathBuf};

/// A checked output path: `abs` is where the bytes go, `shown` the path as the user gave it
/// (for messages).
#[derive(Clone, Debug)]
pub struct Target {
    pub abs: PathBuf,
    pub shown: PathBuf,
}

impl Target {
    /// The target `name` inside this (directory) target, checked as a file target.
    pub fn file_in(&self, name: impl AsRef<Path>, flag: &str) -> Result<Target, RunError> {
        let t = Target {
            abs: self.abs.join(name.as_ref()),
            shown: self.shown.join(name.as_ref()),
        };
        check_file(&t, flag)?;
        Ok(t)
    }
}

/// The names a run directory owns besides `states/` (which it owns whole).
fn run_owned(name: &str) -> bool {
    RUN_FILES.contains(&name)
        || matches!(name, "run.lock" | "taps.csv.gz" | "states")
        || (name.starts_with('.') && name.ends_with(".tmp"))
}

/// Is `dir` a live run directory (one `polytap run` made or is making)?
fn is_run_dir(dir: &Path) -> bool {
    ["run.json", "checkpoint.bin", "run.lock"]
        .iter()
        .any(|f| fs::symlink_metadata(dir.join(f)).is_ok())
        && fs::symlink_metadata(dir.join("scene.toml")).is_ok()
}

/// What kind of node `m` is, in words, for a refusal.
fn node_kind(m: &fs::Metadata) -> &'static str {
    crate::bounded::type_name(m.file_type())
}

/// `p` made absolute and normalised: the deepest prefix of it that exists is canonicalised
/// (its symlinks resolved), the rest applied lexically (`.` dropped, `..` popping a component
/// that does not exist yet, so no symlink is involved). With `keep_last`, the last component
/// is never resolved (an output file that is itself a symlink stays visible as one).
pub fn normalise(p: &Path, keep_last: bool) -> io::Result<PathBuf> {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()?.join(p)
    };
    let comps: Vec<Component> = abs.components().collect();
    let limit = if keep_last {
        comps.len().saturating_sub(1).max(1)
    } else {
        comps.len()
    };
    // The deepest existing prefix (the root always exists).
    let mut base = PathBuf::from("/");
    let mut rest_from = 1;
    for i in (1..=limit).rev() {
        let prefix: PathBuf = comps[..i].iter().collect();
        if let Ok(c) = fs::canonicalize(&prefix) {
            base = c;
            rest_from = i;
            break;
        }
    }
    for c in &comps[rest_from..] {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                base.pop();
            }
            Component::Normal(n) => base.push(n),
            Component::RootDir | Component::Prefix(_) => {}
        }
    }
    Ok(base)
}

/// The live run directory that owns `abs`, if any: `abs` is a run-owned name in a run
/// directory, or lies under a run's `states/`.
fn owning_run(abs: &Path) -> Option<PathBuf> {
    let parent = abs.parent()?;
    let name = abs.file_name()?.to_str().unwrap_or("");
    if run_owned(name) && is_run_dir(parent) {
        return Some(parent.to_path_buf());
    }
    for a in abs.ancestors().skip(1) {
        if a.file_name().is_some_and(|n| n == "states")
            && let Some(run) = a.parent()
            && is_run_dir(run)
        {
            return Some(run.to_path_buf());
        }
    }
    None
}

fn check_file(t: &Target, flag: &str) -> Result<(), RunError> {
    let shown = show(&t.shown);
    if let Some(run) = owning_run(&t.abs) {
        return Err(RunError::Input(format!(
            "{flag} {shown}: that file belongs to the run in {} (polytap never writes over a run's own files); choose a path outside it",
            show(&run)
        )));
    }
    match fs::symlink_metadata(&t.abs) {
        Ok(m) if m.file_type().is_file() => {}
        Ok(m) => {
            return Err(RunError::Input(format!(
                "{flag} {shown} is {}; give the path of a regular file (or of one to create)",
                node_kind(&m)
            )));
        }
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        Err(e) => return Err(io_error(&format!("{flag}: cannot inspect"), &t.shown, e)),
    }
    if let Some(parent) = t.abs.parent() {
        match fs::metadata(parent) {
            Ok(m) if m.is_dir() => {}
            Ok(m) => {
                return Err(RunError::Input(format!(
                    "{flag} {shown}: {} is {}, not a directory",
                    show(parent),
                    node_kind(&m)
                )));
            }
            // Created later by `create_dirs`, if the command creates directories.
            Err(_) => {}
        }
    }
    Ok(())
}

/// An output file (`--xyz`, `render --out`, …): checked, not created. Its directory must exist.
pub fn file_target(p: &Path, flag: &str) -> Result<Target, RunError> {
    if p.as_os_str().is_empty() {
        return Err(RunError::Input(format!(
            "{flag} is empty; give the path of a file"
        )));
    }
    let last = p.components().next_back();
    if matches!(last, Some(Component::CurDir | Component::ParentDir) | None)
        || p.as_os_str().to_string_lossy().ends_with('/')
    {
        return Err(RunError::Input(format!(
            "{flag} {} names a directory; give the path of a file",
            show(p)
        )));
    }
    let abs = normalise(p, true).map_err(|e| io_error(flag, p, e))?;
    let t = Target {
        abs,
        shown: p.to_path_buf(),
    };
    check_file(&t, flag)?;
    if let Some(parent) = t.abs.parent()
        && fs::metadata(parent).is_err()
    {
        return Err(RunError::Input(format!(
            "{flag} {}: the directory {} does not exist",
            show(p),
            show(parent)
        )));
    }
    Ok(t)
}

/// An output directory (`--out` of reproduce, slurm, tradeoff, figures): may exist; must not be
/// a non-directory, a live run directory, or under a run's `states/`.
pub fn dir_target(p: &Path, flag: &str) -> Result<Target, RunError> {
    if p.as_os_str().is_empty() {
        return Err(RunError::Input(format!(
            "{flag} is empty; give a directory"
        )));
    }
    let abs = normalise(p, false).map_err(|e| io_error(flag, p, e))?;
    let shown = show(p);
    if is_run_dir(&abs) {
        return Err(RunError::Input(format!(
            "{flag} {shown} is the directory of one run (it holds scene.toml and run.json); give a directory of its own"
        )));
    }
    if let Some(run) = owning_run(&abs) {
        return Err(RunError::Input(format!(
            "{flag} {shown} is inside the run in {}; choose a directory outside it",
            show(&run)
        )));
    }
    match fs::metadata(&abs) {
        Ok(m) if m.is_dir() => {}
        Ok(m) => {
            return Err(RunError::Input(format!(
                "{flag} {shown} is {}, not a directory",
                node_kind(&m)
            )));
        }
        Err(e) if e.kind() == ErrorKind::NotFound => {
            // The deepest existing ancestor must be a directory, or creating it fails later.
            if let Some(a) = abs.ancestors().skip(1).find(|a| fs::metadata(a).is_ok())
                && !a.is_dir()
            {
                return Err(RunError::Input(format!(
                    "{flag} {shown}: {} is not a directory",
                    show(a)
                )));
            }
        }
        Err(e) => return Err(io_error(flag, p, e)),
    }
    Ok(Target {
        abs,
        shown: p.to_path_buf(),
    })
}

/// `polytap run --out`: the run directory to create (or, with `--force`, replace), normalised.
/// Refused under another run's `states/` or as a run's own file; a run directory itself is
/// allowed (the run command owns it).
pub fn run_target(p: &Path) -> Result<Target, RunError> {
    if p.as_os_str().is_empty() {
        return Err(RunError::Input("--out is empty; give a directory".into()));
    }
    let abs = normalise(p, false).map_err(|e| io_error("--out", p, e))?;
    if let Some(run) = owning_run(&abs) {
        return Err(RunError::Input(format!(
            "--out {} is inside the run in {}; choose a directory outside it",
            show(p),
            show(&run)
        )));
    }
    Ok(Target {
        abs,
        shown: p.to_path_buf(),
    })
}

/// Create the directory `t` (and its parents), once every check has passed.
pub fn create_dirs(t: &Target) -> Result<(), RunError> {
    fs::create_dir_all(&t.abs).map_err(|e| io_error("cannot create", &t.shown, e))
}

/// The one rule from an I/O error to an exit code (see the module's `//!`).
pub fn io_error(what: &str, path: &Path, e: io::Error) -> RunError {
    let msg = if e.kind() == ErrorKind::NotADirectory {
        format!(
            "{what} {}: a part of that path is a file, not a directory",
            show(path)
        )
    } else {
        format!("{what} {}: {e}", show(path))
    };
    match e.kind() {
        ErrorKind::NotFound
        | ErrorKind::PermissionDenied
        | ErrorKind::AlreadyExists
        | ErrorKind::NotADirectory
        | ErrorKind::IsADirectory
        | ErrorKind::ReadOnlyFilesystem
        | ErrorKind::InvalidFilename
        | ErrorKind::InvalidInput
        | ErrorKind::DirectoryNotEmpty => RunError::Input(msg),
        _ => RunError::Failed(msg),
    }
}

/// A path as a message shows it: cut after 160 characters (with the length), so a path of
/// 100 000 characters is never echoed whole.
fn show(p: &Path) -> String {
    let s = p.display().to_string();
    if s.chars().count() <= 160 {
        s
    } else {
        let head: String = s.chars().take(160).collect();
        format!("{head}… ({} characters)", s.chars().count())
    }
}

/// A file being written beside its target, renamed over it by [`Staged::commit`]; removed if
/// dropped uncommitted.
pub struct Staged {
    tmp: PathBuf,
    file: Option<File>,
    target: Target,
}

impl Staged {
    /// A fresh temporary beside `t` (created exclusively: never an existing file).
    pub fn create(t: &Target) -> Result<Staged, RunError> {
        loop {
            // The temporary's name is the project's one (`checkpoint::temp_path`), so `--force`
            // and `is_temp_of` know it; a fresh `n` on every call.
            let tmp = crate::state::checkpoint::temp_path(&t.abs)
                .map_err(|e| io_error("cannot write", &t.shown, e))?;
            match OpenOptions::new().write(true).create_new(true).open(&tmp) {
                Ok(file) => {
                    return Ok(Staged {
                        tmp,
                        file: Some(file),
                        target: t.clone(),
                    });
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(io_error("cannot write", &t.shown, e)),
            }
        }
    }

    /// The temporary's absolute path (for a tool that writes it, e.g. ffmpeg).
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The temporary, open for writing.
    pub fn file(&mut self) -> &mut File {
        self.file
            .as_mut()
            .expect("a staged file is open until commit")
    }

    /// Sync the temporary, check the target is still absent or a regular file, and rename.
    pub fn commit(mut self) -> Result<(), RunError> {
        let shown = self.target.shown.clone();
        // The temporary may have been rewritten by another program (ffmpeg): sync by path.
        drop(self.file.take());
        File::open(&self.tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| io_error("cannot write", &shown, e))?;
        match fs::symlink_metadata(&self.target.abs) {
            Ok(m) if !m.file_type().is_file() => {
                return Err(RunError::Input(format!(
                    "{} became {} while it was being written; nothing was replaced",
                    show(&shown),
                    node_kind(&m)
                )));
            }
            _ => {}
        }
        fs::rename(&self.tmp, &self.target.abs).map_err(|e| io_error("cannot write", &shown, e))?;
        if let Some(dir) = self.target.abs.parent()
            && let Ok(d) = File::open(dir)
        {
            let _ = d.sync_all();
        }
        // Committed: nothing left to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Write `bytes` to the checked target `t` atomically.
pub fn write_atomic(t: &Target, bytes: &[u8]) -> Result<(), RunError> {
    let mut s = Staged::create(t)?;
    s.file()
        .write_all(bytes)
        .map_err(|e| io_error("cannot write", &t.shown, e))?;
    s.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("polytap-outpath-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        fs::canonicalize(d).unwrap()
    }

    #[test]
    fn dot_and_dot_dot_in_new_paths_are_normalised() {
        let d = scratch("norm");
        fs::create_dir(d.join("x")).unwrap();
        assert_eq!(normalise(&d.join("new/."), false).unwrap(), d.join("new"));
        assert_eq!(
            normalise(&d.join("x/../new/."), false).unwrap(),
            d.join("new")
        );
        assert_eq!(normalise(&d.join("a//b/"), false).unwrap(), d.join("a/b"));
        assert_eq!(normalise(&d.join("new/../y"), false).unwrap(), d.join("y"));
        // A symlinked directory resolves; a symlinked last component is kept.
        std::os::unix::fs::symlink(d.join("x"), d.join("lx")).unwrap();
        assert_eq!(normalise(&d.join("lx/f"), true).unwrap(), d.join("x/f"));
        assert_eq!(normalise(&d.join("lx"), true).unwrap(), d.join("lx"));
        assert_eq!(normalise(&d.join("lx"), false).unwrap(), d.join("x"));
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn special_nodes_and_run_files_are_refused_as_targets() {
        let d = scratch("targets");
        let run = d.join("run");
        fs::create_dir_all(run.join("states")).unwrap();
        for f in ["scene.toml", "run.json", "taps.csv"] {
            fs::write(run.join(f), "x").unwrap();
        }
        std::os::unix::fs::symlink("/dev/null", d.join("null")).unwrap();
        fs::create_dir(d.join("sub")).unwrap();
        fs::write(d.join("plain"), "x").unwrap();
        let refused = [
            (d.join("null"), "symbolic link"),
            (d.join("sub"), "directory"),
            (run.join("taps.csv"), "belongs to the run"),
            (run.join("checkpoint.bin"), "belongs to the run"),
            (run.join("states/x.png"), "belongs to the run"),
            (d.join("missing/x.png"), "does not exist"),
        ];
        for (p, needle) in refused {
            let e = file_target(&p, "--out").unwrap_err().to_string();
            assert!(e.contains(needle), "{}: {e}", p.display());
        }
        assert!(file_target(&d.join("plain"), "--out").is_ok());
        assert!(file_target(&run.join("my.xyz"), "--out").is_ok());
        assert!(dir_target(&run, "--out").is_err());
        assert!(dir_target(&run.join("states"), "--out").is_err());
        assert!(dir_target(&d.join("plain"), "--out").is_err());
        assert!(dir_target(&d.join("new/."), "--out").is_ok());
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_temporary_never_truncates_an_existing_file_and_is_removed_on_failure() {
        let d = scratch("atomic");
        let t = file_target(&d.join("out.txt"), "--out").unwrap();
        fs::write(d.join("out.tmp"), "user's").unwrap();
        fs::write(d.join("out.txt.tmp"), "user's").unwrap();
        write_atomic(&t, b"new").unwrap();
        assert_eq!(fs::read(d.join("out.txt")).unwrap(), b"new");
        assert_eq!(fs::read(d.join("out.tmp")).unwrap(), b"user's");
        assert_eq!(fs::read(d.join("out.txt.tmp")).unwrap(), b"user's");
        // A staged file dropped without commit leaves nothing behind.
        let s = Staged::create(&t).unwrap();
        let tmp = s.path().to_path_buf();
        assert!(tmp.exists());
        drop(s);
        assert!(!tmp.exists());
        // The target turned into a directory meanwhile: refused, nothing replaced.
        let t2 = file_target(&d.join("later"), "--out").unwrap();
        let s = Staged::create(&t2).unwrap();
        fs::create_dir(d.join("later")).unwrap();
        assert!(s.commit().is_err());
        assert!(d.join("later").is_dir());
        let names: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 4, "{names:?}");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn io_kinds_map_to_exit_codes() {
        let input = [
            ErrorKind::NotFound,
            ErrorKind::PermissionDenied,
            ErrorKind::NotADirectory,
        ];
        for k in input {
            assert!(matches!(
                io_error("w", Path::new("p"), k.into()),
                RunError::Input(_)
            ));
        }
        let failed = [
            ErrorKind::StorageFull,
            ErrorKind::Other,
            ErrorKind::Interrupted,
        ];
        for k in failed {
            assert!(matches!(
                io_error("w", Path::new("p"), k.into()),
                RunError::Failed(_)
            ));
        }
    }
}
