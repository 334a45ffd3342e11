//! Reading polytap's inputs: regular files only, with a size cap per kind.
//!
//! Every file polytap reads that a user could have replaced (a run directory's files, a
//! scene, a sweep's manifest, …) is opened here: without blocking (`O_NONBLOCK`, so a FIFO
//! opens at once instead of waiting for a writer), then checked on the open descriptor
//! (`fstat`, no race with a rename): it must be a regular file, no larger than its kind's
//! cap. Reads are then bounded too (the file could grow while read), lines by their kind's
//! longest line, and a gzip member's decompressed size by [`Kind::StatesMember`]'s cap. A
//! refusal is a [`RunError::Input`] (exit 2) naming the file, what it is, and what is allowed:
//! a symlink to /dev/zero is "a character device", not an endless read.

use crate::error::RunError;
use std::fs::File;
use std::io::{BufRead, Read};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

const KIB: u64 = 1 << 10;
const MIB: u64 = 1 << 20;
const GIB: u64 = 1 << 30;

/// The kinds of file polytap reads, each with its caps.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    Scene,
    Checkpoint,
    Taps,
    Levels,
    RunJson,
    StatesIndex,
    /// One of `states/*.csv.gz` (the cap is per decompressed member; the file itself is
    /// bounded by [`Kind::cap`] too).
    StatesMember,
    Manifest,
    Tasks,
    TradeoffJson,
    Hashes,
    Lock,
}

impl Kind {
    /// The largest file of this kind polytap reads.
    pub const fn cap(self) -> u64 {
        match self {
            Kind::Scene => 4 * MIB,
            Kind::Checkpoint => 512 * MIB,
            Kind::Taps => 8 * GIB,
            Kind::Levels => GIB,
            Kind::RunJson => 16 * MIB,
            Kind::StatesIndex => GIB,
            Kind::StatesMember => 64 * GIB,
            Kind::Manifest | Kind::Tasks | Kind::Hashes => 64 * MIB,
            Kind::TradeoffJson => 256 * MIB,
            Kind::Lock => 4 * KIB,
        }
    }

    /// The longest line (bytes, without the newline) a line-oriented file of this kind has.
    pub const fn line_cap(self) -> usize {
        match self {
            Kind::Taps | Kind::Levels | Kind::StatesIndex => 4 * KIB as usize,
            Kind::Tasks => 16 * KIB as usize,
            _ => self.cap() as usize,
        }
    }

    /// The largest decompressed gzip member of this kind.
    pub const fn member_cap(self) -> u64 {
        256 * MIB
    }

    /// What the file is, for messages: "a taps.csv".
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Scene => "a scene file",
            Kind::Checkpoint => "a checkpoint",
            Kind::Taps => "a taps.csv",
            Kind::Levels => "a levels.csv",
            Kind::RunJson => "a run.json",
            Kind::StatesIndex => "a states/index.csv",
            Kind::StatesMember => "a stored-states file",
            Kind::Manifest => "a sweep.json",
            Kind::Tasks => "a tasks.tsv",
            Kind::TradeoffJson => "a tradeoff.json",
            Kind::Hashes => "a golden hashes file",
            Kind::Lock => "a run.lock",
        }
    }
}

/// "a FIFO", "a character device", … : what a non-regular file is.
pub fn type_name(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

fn input(path: &Path, what: impl std::fmt::Display) -> RunError {
    RunError::Input(format!("cannot read {}: {what}", path.display()))
}

/// Open `path` to read, as a file of `kind`: `None` if it does not exist. Anything but a
/// regular file within the cap is refused, without blocking and without reading it. The file
/// is returned in blocking mode; reading it past the cap (it grew) is [`read`]'s business.
pub fn open(path: &Path, kind: Kind) -> Result<Option<File>, RunError> {
    let f = match std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(input(path, e)),
    };
    let m = f.metadata().map_err(|e| input(path, e))?;
    if !m.file_type().is_file() {
        return Err(RunError::Input(format!(
            "{} is {}; {} must be a regular file",
            path.display(),
            type_name(m.file_type()),
            kind.name()
        )));
    }
    if m.len() > kind.cap() {
        return Err(RunError::Input(format!(
            "{} has {} bytes, more than the {} {} can have",
            path.display(),
            m.len(),
            kind.cap(),
            kind.name()
        )));
    }
    // Back to blocking reads (a regular file never blocks, but say what we mean).
    use std::os::fd::AsRawFd;
    let fd = f.as_raw_fd();
    // SAFETY: fcntl on a descriptor this function owns, with integer arguments only.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags >= 0 {
            libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
        }
    }
    Ok(Some(f))
}

/// [`open`] a file that must exist.
pub fn open_existing(path: &Path, kind: Kind) -> Result<File, RunError> {
    open(path, kind)?.ok_or_else(|| input(path, "No such file or directory (os error 2)"))
}

/// The whole of `path` (a file of `kind`), `None` if it does not exist.
pub fn read(path: &Path, kind: Kind) -> Result<Option<Vec<u8>>, RunError> {
    let Some(f) = open(path, kind)? else {
        return Ok(None);
    };
    let mut bytes = Vec::new();
    f.take(kind.cap() + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| input(path, e))?;
    if bytes.len() as u64 > kind.cap() {
        return Err(too_big(path, kind));
    }
    Ok(Some(bytes))
}

fn too_big(path: &Path, kind: Kind) -> RunError {
    RunError::Input(format!(
        "{} has more than the {} bytes {} can have",
        path.display(),
        kind.cap(),
        kind.name()
    ))
}

/// [`read`] as UTF-8 text.
pub fn read_string(path: &Path, kind: Kind) -> Result<Option<String>, RunError> {
    match read(path, kind)? {
        None => Ok(None),
        Some(b) => String::from_utf8(b)
            .map(Some)
            .map_err(|_| input(path, format_args!("{} must be UTF-8 text", kind.name()))),
    }
}

/// The lines of `r` (a file of `kind` at `path`), each at most [`Kind::line_cap`] bytes, and
/// no more than [`Kind::cap`] bytes in all; a final line without its newline is yielded too.
pub fn lines<'a, R: BufRead + 'a>(
    r: R,
    kind: Kind,
    path: &'a Path,
) -> impl Iterator<Item = Result<String, RunError>> + 'a {
    let mut r = r.take(kind.cap() + 1);
    let mut done = false;
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let mut buf = Vec::new();
        let cap = kind.line_cap() as u64 + 1;
        match (&mut r).take(cap).read_until(b'\n', &mut buf) {
            Err(e) => {
                done = true;
                Some(Err(input(path, e)))
            }
            Ok(0) => {
                done = true;
                if r.limit() == 0 {
                    return Some(Err(too_big(path, kind)));
                }
                None
            }
            Ok(_) => {
                if buf.last() == Some(&b'\n') {
                    buf.pop();
                } else if buf.len() as u64 >= cap {
                    done = true;
                    return Some(Err(input(
                        path,
                        format_args!(
                            "a line is longer than the {} bytes a line of {} can have",
                            kind.line_cap(),
                            kind.name()
                        ),
                    )));
                }
                if r.limit() == 0 {
                    done = true;
                    return Some(Err(too_big(path, kind)));
                }
                match String::from_utf8(buf) {
                    Ok(s) => Some(Ok(s)),
                    Err(_) => {
                        done = true;
                        Some(Err(input(path, "a line is not UTF-8 text")))
                    }
                }
            }
        }
    })
}

/// `r` decompressed (gzip, all members), failing once more than `kind`'s
/// [`Kind::member_cap`] bytes came out (a gzip bomb is an error, not a memory exhaustion).
pub fn decompressed<R: Read>(r: R, kind: Kind) -> impl Read {
    capped(r, kind.member_cap(), kind)
}

fn capped<R: Read>(r: R, cap: u64, kind: Kind) -> Capped<flate2::read::MultiGzDecoder<R>> {
    Capped {
        inner: flate2::read::MultiGzDecoder::new(r),
        left: cap,
        cap,
        kind,
    }
}

struct Capped<R> {
    inner: R,
    left: u64,
    cap: u64,
    kind: Kind,
}

impl<R: Read> Read for Capped<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n as u64 > self.left {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "it decompresses to more than the {} bytes {} can hold",
                    self.cap,
                    self.kind.name()
                ),
            ));
        }
        self.left -= n as u64;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::BufReader;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("polytap-bounded-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn special_files_are_refused_by_type_without_blocking() {
        let d = scratch("types");
        let fifo = d.join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: mkfifo on a path we own.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let e = open(&fifo, Kind::Checkpoint).unwrap_err().to_string();
        assert!(e.contains("a FIFO") && e.contains("regular file"), "{e}");
        let e = read(Path::new("/dev/zero"), Kind::Taps)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a character device"), "{e}");
        let e = read(&d, Kind::Scene).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        assert!(read(&d.join("none"), Kind::Scene).unwrap().is_none());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn sizes_lines_and_members_are_capped() {
        let d = scratch("caps");
        let big = d.join("lock");
        std::fs::write(&big, vec![b'x'; 5000]).unwrap();
        let e = read(&big, Kind::Lock).unwrap_err().to_string();
        assert!(e.contains("5000 bytes, more than the 4096"), "{e}");
        let long = d.join("taps");
        std::fs::write(&long, format!("a\n{}\nb", "y".repeat(5000))).unwrap();
        let got: Vec<_> = lines(
            BufReader::new(File::open(&long).unwrap()),
            Kind::Taps,
            &long,
        )
        .collect();
        assert_eq!(got[0].as_ref().unwrap(), "a");
        assert!(
            got[1]
                .as_ref()
                .unwrap_err()
                .to_string()
                .contains("longer than the 4096")
        );
        assert_eq!(got.len(), 2);
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut gz, &[0u8; 100_000]).unwrap();
        let bomb = gz.finish().unwrap();
        let mut sink = std::io::sink();
        let e = std::io::copy(
            &mut capped(&bomb[..], 50_000, Kind::StatesMember),
            &mut sink,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("decompresses to more than the 50000"), "{e}");
        assert_eq!(
            std::io::copy(
                &mut capped(&bomb[..], 100_000, Kind::StatesMember),
                &mut sink
            )
            .unwrap(),
            100_000
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
