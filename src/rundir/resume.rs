//! What a resume trusts, verified before it writes anything: [`verify_resume`] reads (never
//! writes) taps.csv and the stored states and checks them against the checkpoint's record
//! of them ([`FilesMark`]: the length and BLAKE3 of each file's durable prefix when the
//! checkpoint was written). An edited, reordered, duplicated or removed row, a changed byte in
//! a stored state, a missing file or a `states` that is not a real directory is refused with
//! the kind of damage named, and the directory is left exactly as it was. What passes is a
//! [`ResumePlan`]: the verified bytes to keep (the rest is redone bit-exactly), with their
//! digests to go on from, and the state hash the restored checkpoint must have (taps.csv's
//! hash at the checkpoint's tap — checked by `run` after the restore, before any write).
//!
//! A version-1 checkpoint has no marks: its rows are checked by count and order, its
//! states as before (the taps stored, the members long enough), and the restored state
//! against the last row's hash, with a note saying so.

use super::states::{self, BODIES_FILE, CONTACTS_FILE, INDEX_FILE, INDEX_HEADER, STATES_DIR};
use super::taps::{Layout, TAPS_HEADER};
use super::{Digest, RunError, TAPS_FILE};
use crate::bounded::{self, Kind};
use crate::scene::ValidScene;
use crate::state::checkpoint::{CheckpointData, FileMark};
use std::io::Read;
use std::path::Path;

/// What a verified resume keeps, and what the restored state must be.
#[derive(Debug)]
pub struct ResumePlan {
    /// The bytes of taps.csv to keep (header and the rows up to the checkpoint).
    pub taps: Vec<u8>,
    pub taps_digest: Digest,
    /// The stored states to keep, when the scene stores states.
    pub states: Option<StatesPlan>,
    /// taps.csv's (or, at tap 0, the index's) hash at the checkpoint's tap.
    pub expect_hash: Option<String>,
    /// A line to tell the user (a version-1 checkpoint's weaker check).
    pub note: Option<String>,
}

pub use super::states::StatesPlan;

/// [`StatesWriter::open`] lives here, beside the check it runs, so that `states.rs` (the
/// writer) does not depend on this module (which reads the states' format).
impl states::StatesWriter {
    /// Open the states of the run in `run` for appending: `done` is the checkpoint's tap
    /// count (`None` when the run has no checkpoint yet: nothing is stored). Checked as a
    /// version-1 checkpoint's states are ([`verify_states`]): rows beyond `done` are
    /// dropped and the `.csv.gz` files cut to match; missing or duplicated rows up to it (an
    /// edited directory) are refused, naming the taps.
    pub fn open(
        run: &Path,
        every: u64,
        done: Option<u64>,
    ) -> Result<states::StatesWriter, RunError> {
        let plan = verify_states(run, every, done, None)?;
        Self::resume(run, every, plan)
    }
}

fn edited(path: &Path, what: impl std::fmt::Display) -> RunError {
    RunError::Input(format!(
        "{}: {what}; the run directory was edited since its checkpoint — restore it, or start again with --force",
        path.display()
    ))
}

/// Check the run directory `dir` of `scene` against its checkpoint `ckpt` (`None`: the run
/// stopped before its first checkpoint), reading only. See the module's documentation.
pub fn verify_resume(
    dir: &Path,
    scene: &ValidScene,
    ckpt: Option<&CheckpointData>,
) -> Result<ResumePlan, RunError> {
    let path = dir.join(TAPS_FILE);
    let bytes = bounded::read(&path, Kind::Taps)?;
    let n = ckpt.map_or(0, |c| c.taps_done);
    let marks = ckpt.and_then(|c| c.files.as_ref());
    let (taps, last_hash, note) = match (ckpt, bytes) {
        (None, bytes) => {
            // No checkpoint: no rows (read_checkpoint refuses rows without one); keep the
            // file's own header.
            let bytes = bytes.unwrap_or_default();
            let header = match bytes.iter().position(|&b| b == b'\n') {
                Some(k) if k > 0 => bytes[..=k].to_vec(),
                _ => format!("{TAPS_HEADER}\n").into_bytes(),
            };
            (header, None, None)
        }
        (Some(_), None) => {
            return Err(edited(
                &path,
                format_args!("it is missing but the checkpoint is at tap {n}"),
            ));
        }
        (Some(_), Some(bytes)) => match marks {
            Some(m) => {
                if !prefix_matches(&bytes, &m.taps) {
                    return Err(diagnose_taps(&path, &bytes, n));
                }
                let keep = bytes[..m.taps.len as usize].to_vec();
                let rows = rows_in_order(&path, &keep, n)?;
                (keep, rows, None)
            }
            None => {
                let (keep, last) = v1_prefix(&path, &bytes, n)?;
                let note = format!(
                    "note: {}: a version-1 checkpoint: the rows up to tap {n} were verified by count, order and the last hash only",
                    dir.display()
                );
                (keep, last, Some(note))
            }
        },
    };
    let taps_digest = Digest::of(&taps);
    let states = match scene.output.states {
        None => None,
        Some(o) => Some(verify_states(
            dir,
            o.every as u64,
            ckpt.map(|c| c.taps_done),
            marks.and_then(|m| m.states.as_ref()),
        )?),
    };
    let expect_hash = match (n, &states) {
        (0, Some(st)) if ckpt.is_some() => index_hash_at_0(dir, &st.index)?,
        (0, _) => None,
        _ => last_hash,
    };
    Ok(ResumePlan {
        taps,
        taps_digest,
        states,
        expect_hash,
        note,
    })
}

/// Whether `bytes` starts with the prefix `mark` records.
fn prefix_matches(bytes: &[u8], mark: &FileMark) -> bool {
    bytes.len() as u64 >= mark.len
        && *blake3::hash(&bytes[..mark.len as usize]).as_bytes() == mark.blake3
}

/// The complete lines of `text`, each with its newline (a torn last line is left out).
fn complete_lines(text: &[u8]) -> impl Iterator<Item = &[u8]> {
    text.split_inclusive(|&b| b == b'\n')
        .take_while(|l| l.ends_with(b"\n"))
}

/// The rows 1..=n of a taps.csv's `text` must hold taps 1..=n in order: the hash of row n (or
/// an error naming the first row that does not).
fn rows_in_order(path: &Path, text: &[u8], n: u64) -> Result<Option<String>, RunError> {
    let mut lines = complete_lines(text);
    let header = lines
        .next()
        .map(String::from_utf8_lossy)
        .unwrap_or_default();
    let layout = Layout::of(&header, path)
        .map_err(|e| edited(path, format_args!("its header was edited ({e})")))?;
    let mut last = None;
    for k in 1..=n {
        let Some(line) = lines.next() else {
            return Err(edited(
                path,
                format_args!(
                    "it has {} rows up to tap {n} but the checkpoint is at tap {n}: rows were removed",
                    k - 1
                ),
            ));
        };
        let line = String::from_utf8_lossy(line);
        let Some(row) = layout.parse(line.trim_end_matches('\n')) else {
            return Err(edited(
                path,
                format_args!("row {k} cannot be read: a value was edited"),
            ));
        };
        if row.tap != k {
            return Err(edited(
                path,
                format_args!(
                    "row {k} holds tap {} (expected {k}): rows were reordered, duplicated or removed",
                    row.tap
                ),
            ));
        }
        last = Some(row.hash);
    }
    Ok(last)
}

/// Why taps.csv does not start with the bytes the checkpoint recorded.
fn diagnose_taps(path: &Path, bytes: &[u8], n: u64) -> RunError {
    match rows_in_order(path, bytes, n) {
        Err(e) => e,
        Ok(_) => edited(
            path,
            format_args!(
                "a value in its header or rows 1..={n} was edited (they are not the bytes the checkpoint recorded)"
            ),
        ),
    }
}

/// A version-1 checkpoint's taps.csv: the header and rows 1..=n in order (the rest dropped),
/// and row n's hash.
fn v1_prefix(path: &Path, bytes: &[u8], n: u64) -> Result<(Vec<u8>, Option<String>), RunError> {
    let last = rows_in_order(path, bytes, n)?;
    let len: usize = complete_lines(bytes)
        .take(n as usize + 1)
        .map(<[u8]>::len)
        .sum();
    Ok((bytes[..len].to_vec(), last))
}

/// The hash in the index row of tap 0 (the first row), to check a tap-0 checkpoint by.
fn index_hash_at_0(dir: &Path, index: &[u8]) -> Result<Option<String>, RunError> {
    let path = dir.join(STATES_DIR).join(INDEX_FILE);
    let rows = states::parse_index(&path, index)?;
    Ok(rows.first().map(|r| r.hash.clone()))
}

/// The stored states of a resume from a checkpoint at tap `done` (`None`: no checkpoint):
/// `states` a real directory, and its three files the checkpoint's (with `mark`, by digest;
/// without, as a version-1 checkpoint: by the taps listed and the lengths).
pub fn verify_states(
    dir: &Path,
    every: u64,
    done: Option<u64>,
    mark: Option<&crate::state::checkpoint::StatesMark>,
) -> Result<StatesPlan, RunError> {
    let sd = dir.join(STATES_DIR);
    match std::fs::symlink_metadata(&sd) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if let Some(d) = done {
                return Err(edited(
                    &sd,
                    format_args!(
                        "it is missing but the checkpoint at tap {d} counts on its stored states"
                    ),
                ));
            }
        }
        Err(e) => {
            return Err(RunError::Input(format!(
                "cannot read {}: {e}",
                sd.display()
            )));
        }
        Ok(m) if m.file_type().is_dir() => {}
        Ok(m) => {
            return Err(RunError::Input(format!(
                "{} is {}; the stored states must be a directory of the run (not a link or a file) — move it away, or start again with --force",
                sd.display(),
                bounded::type_name(m.file_type())
            )));
        }
    }
    let Some(done) = done else {
        return Ok(StatesPlan::fresh());
    };
    let index_path = sd.join(INDEX_FILE);
    let index = bounded::read(&index_path, Kind::StatesIndex)?.ok_or_else(|| {
        edited(
            &index_path,
            format_args!("it is missing but the checkpoint at tap {done} counts on it"),
        )
    })?;
    if let Some(m) = mark {
        if !prefix_matches(&index, &m.index) {
            // Name what is wrong if the rows say it; else a value was edited.
            let rows = states::parse_index(&index_path, &index)?;
            states::check_stored(&index_path, rows, every, done)?;
            return Err(edited(
                &index_path,
                format_args!(
                    "a value in its rows up to tap {done} was edited (they are not the bytes the checkpoint recorded)"
                ),
            ));
        }
        let keep = index[..m.index.len as usize].to_vec();
        let bodies = member_prefix(&sd.join(BODIES_FILE), Some(&m.bodies), 0, done)?;
        let contacts = member_prefix(&sd.join(CONTACTS_FILE), Some(&m.contacts), 0, done)?;
        return Ok(StatesPlan {
            index_digest: Digest::of(&keep),
            index: keep,
            bodies,
            contacts,
        });
    }
    // Version 1: the taps listed, and the members long enough.
    let rows = states::parse_index(&index_path, &index)?;
    let kept = states::check_stored(&index_path, rows, every, done)?;
    let (b_end, c_end) = kept
        .last()
        .map_or((0, 0), |r| (r.bodies.end, r.contacts.end));
    let mut text = format!("{INDEX_HEADER}\n");
    for r in &kept {
        text.push_str(&r.line);
        text.push('\n');
    }
    let index = text.into_bytes();
    Ok(StatesPlan {
        index_digest: Digest::of(&index),
        index,
        bodies: member_prefix(&sd.join(BODIES_FILE), None, b_end, done)?,
        contacts: member_prefix(&sd.join(CONTACTS_FILE), None, c_end, done)?,
    })
}

/// The digest of the first bytes of a `.csv.gz` of the states (`mark`'s length, or `len`),
/// which must be the bytes `mark` records.
fn member_prefix(
    path: &Path,
    mark: Option<&FileMark>,
    len: u64,
    done: u64,
) -> Result<Digest, RunError> {
    let len = mark.map_or(len, |m| m.len);
    let f = bounded::open(path, Kind::StatesMember)?.ok_or_else(|| {
        edited(
            path,
            format_args!(
                "it is missing but the checkpoint at tap {done} counts on its stored taps"
            ),
        )
    })?;
    let have = f.metadata().map_or(0, |m| m.len());
    if have < len {
        return Err(edited(
            path,
            format_args!(
                "it has {have} bytes but the stored taps up to tap {done} end at byte {len}: it was truncated or replaced"
            ),
        ));
    }
    let mut d = Digest::default();
    let mut r = f.take(len);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let k = r
            .read(&mut buf)
            .map_err(|e| RunError::Input(format!("cannot read {}: {e}", path.display())))?;
        if k == 0 {
            break;
        }
        d.update(&buf[..k]);
    }
    if d.len() != len {
        return Err(edited(path, "it changed while being read"));
    }
    if let Some(m) = mark
        && d.mark() != *m
    {
        return Err(edited(
            path,
            format_args!(
                "a stored tap up to tap {done} was edited or damaged (its bytes are not the ones the checkpoint recorded)"
            ),
        ));
    }
    Ok(d)
}
