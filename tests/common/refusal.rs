//! The bad-input contract as a harness shared by the refusal tests (`bad_input.rs`, the
//! resume-tamper and `--force` tests, the Slurm script tests): run the real binary under a
//! watchdog (a hang fails the test instead of hanging CI), and check that it exits with the
//! expected code, prints one short `error:` line with no panic, and leaves every watched path
//! exactly as it was — compared by type, without reading anything but regular files (a FIFO or
//! /dev/zero in a case must not block the snapshot).

use std::collections::BTreeMap;
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// How long a refused command may take before the test calls it hung.
pub const WATCHDOG: Duration = Duration::from_secs(20);

/// One entry of a [`snapshot`]: what is there, by type. Regular files by content; nothing but
/// regular files is opened.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Entry {
    File(Vec<u8>),
    Dir,
    Symlink(PathBuf),
    Fifo,
    Socket,
    Device { block: bool, rdev: u64 },
    Missing,
}

/// What `p` is, without following a symlink at `p` itself.
pub fn entry(p: &Path) -> Entry {
    let Ok(m) = std::fs::symlink_metadata(p) else {
        return Entry::Missing;
    };
    let t = m.file_type();
    if t.is_symlink() {
        Entry::Symlink(std::fs::read_link(p).unwrap_or_default())
    } else if t.is_dir() {
        Entry::Dir
    } else if t.is_fifo() {
        Entry::Fifo
    } else if t.is_socket() {
        Entry::Socket
    } else if t.is_block_device() || t.is_char_device() {
        Entry::Device {
            block: t.is_block_device(),
            rdev: m.rdev(),
        }
    } else {
        Entry::File(std::fs::read(p).unwrap_or_default())
    }
}

/// `dir` itself and everything under it (relative path → entry; "" is `dir`). Symlinks are
/// recorded, not followed; a missing `dir` is one `Missing` entry.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Entry> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Entry>) {
        let Ok(rd) = std::fs::read_dir(d) else {
            return;
        };
        for e in rd {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            let en = entry(&p);
            let is_dir = en == Entry::Dir;
            out.insert(rel, en);
            if is_dir {
                walk(root, &p, out);
            }
        }
    }
    let mut m = BTreeMap::new();
    let top = entry(dir);
    let is_dir = top == Entry::Dir;
    m.insert(PathBuf::new(), top);
    if is_dir {
        walk(dir, dir, &mut m);
    }
    m
}

/// Run `cmd` with no stdin, its output captured, killed after `limit`: `None` when it had to
/// be killed (hung).
pub fn output_within(mut cmd: Command, limit: Duration) -> Option<Output> {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn polytap");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    // Read both pipes while waiting, so a chatty child cannot block on a full pipe.
    let t_out = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = out.read_to_end(&mut b);
        b
    });
    let t_err = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = err.read_to_end(&mut b);
        b
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stdout = t_out.join().unwrap();
    let stderr = t_err.join().unwrap();
    status.map(|status| Output {
        status,
        stdout,
        stderr,
    })
}

/// Check stderr is one short line of ours starting `error: ` and containing `needle`, with no
/// panic or backtrace. clap's own usage block and `note:` lines are allowed around it.
pub fn assert_one_error_line(name: &str, err: &str, needle: &str) {
    assert!(
        err.contains(needle),
        "{name}: expected {needle:?} in\n{err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{name}: {err}"
    );
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| {
            !(l.is_empty()
                || l.starts_with("note:")
                || l.starts_with("Usage:")
                || l.starts_with("For more information"))
        })
        .collect();
    assert_eq!(lines.len(), 1, "{name}: not one line:\n{err}");
    assert!(err.len() < 600, "{name}: {} bytes of message", err.len());
    assert!(err.starts_with("error: "), "{name}: {err}");
}

/// Run polytap (`bin`) with `args` (`{dir}` replaced by `dir`) under the watchdog and check the
/// contract: exit `code`, one line with `needle`, and `dir` plus every path of `watch`
/// unchanged (by type and content, symlinks not followed).
pub fn expect_refused_watching(
    bin: Command,
    name: &str,
    dir: &Path,
    watch: &[&Path],
    args: &[String],
    code: i32,
    needle: &str,
) {
    let before = snapshot(dir);
    let before_w: Vec<Entry> = watch.iter().map(|p| entry(p)).collect();
    let args: Vec<String> = args
        .iter()
        .map(|a| a.replace("{dir}", dir.to_str().unwrap()))
        .collect();
    let mut cmd = bin;
    cmd.args(&args);
    let Some(o) = output_within(cmd, WATCHDOG) else {
        panic!("{name}: hung (killed after {WATCHDOG:?}): {args:?}");
    };
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{name}: {args:?}\n{err}");
    assert_one_error_line(name, &err, needle);
    assert_eq!(
        snapshot(dir),
        before,
        "{name}: the directory changed ({args:?})"
    );
    for (p, b) in watch.iter().zip(&before_w) {
        assert_eq!(&entry(p), b, "{name}: {} changed ({args:?})", p.display());
    }
}
