//! The run directory's lock, `run.lock`: one polytap process works in a run directory at a
//! time. Created exclusively, holding the owner's pid and host, removed when the run ends
//! (also by an error or Ctrl-C). A lock of this host whose pid is no longer running (the run
//! was killed) is stale: it is replaced, with a note. A lock from another host (a shared file
//! system) cannot be checked and is respected.

use super::{LOCK_FILE, RunError};
use core::fmt;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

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
        // Bounded (a lock is a line; a FIFO or device in its place is not waited on): a lock
        // that cannot be read is one that holds nobody, replaced by `acquire`.
        let text = crate::bounded::read_string(path, crate::bounded::Kind::Lock)
            .ok()
            .flatten()?;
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
                            warn!(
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
