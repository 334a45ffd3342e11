//! Versioned checkpoints: everything a run needs to continue bit-exactly from a tap boundary.
//!
//! File layout (little-endian):
//!
//! ```text
//! 8 bytes   magic "polytap\x01"
//! u32       checkpoint format version (CHECKPOINT_VERSION)
//! u32, n    determinism fingerprint: polytap version, scalar (Q format), state-encoding
//!           version and the scene's config hash (which covers every solver knob)
//! 32 bytes  BLAKE3 checksum of the payload
//! u64       payload length
//! payload   bincode 2 (standard config) of `CheckpointData` via serde
//! ```
//!
//! Version 2 adds [`CheckpointData::files`], the marks of the run's files (length and BLAKE3
//! of the durable prefix of taps.csv and, when states are stored, of the three files of
//! `states/`), so a resume can check that nothing it trusts was edited. Version 1 (without
//! the marks) is still read, with `files: None`; what is written is always version 2. The
//! marks are not part of any state hash.
//!
//! The world part of the payload is a [`WorldSnapshot`]: the same fields the canonical state
//! hash covers, as raw integer bits, so it is exact for both scalars and restoring it gives
//! back the same state hash. Files are written atomically (temporary file, fsync, rename,
//! fsync of the directory); a file that fails any check is refused with a message saying
//! which check, and is never modified.

use crate::collide::FeatureId;
use crate::contact::{Contact, ContactPoint, WALL_FLOOR};
use crate::container::{BoxPhase, Container};
use crate::num::{Rot, Scalar, Vec2};
use crate::world::World;
use core::fmt;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

pub const CHECKPOINT_MAGIC: &[u8; 8] = b"polytap\x01";
pub const CHECKPOINT_VERSION: u32 = 2;
/// The first version, without the file marks: still read.
pub const CHECKPOINT_VERSION_V1: u32 = 1;

/// A world's dynamic state as raw bits.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub scalar: String,
    pub bodies: Vec<BodySnapshot>,
    pub box_y: u64,
    pub box_vy: u64,
    pub box_phase: u8,
    pub step: u64,
    pub quiet_steps: u32,
    pub contacts: Vec<ContactSnapshot>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BodySnapshot {
    pub shape: u16,
    pub x: u64,
    pub y: u64,
    pub cos: u64,
    pub sin: u64,
    pub vx: u64,
    pub vy: u64,
    pub angvel: u64,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContactSnapshot {
    pub a: u32,
    pub other: u32,
    pub points: Vec<PointSnapshot>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointSnapshot {
    pub id: u16,
    pub normal_impulse: u64,
    pub tangent_impulse: u64,
}

/// A value's bits as a snapshot holds them (the inverse of `val`).
pub(crate) fn bits<S: Scalar>(v: S) -> u64 {
    u64::from_le_bytes(v.to_le_bytes())
}
fn val<S: Scalar>(b: u64) -> S {
    S::from_le_bytes(b.to_le_bytes())
}

impl WorldSnapshot {
    pub fn capture<S: Scalar>(w: &World<S>) -> WorldSnapshot {
        let (pos, rot, vel, ang) = (
            w.positions(),
            w.rotations(),
            w.velocities(),
            w.angular_velocities(),
        );
        let bodies = (0..w.body_count())
            .map(|i| BodySnapshot {
                shape: w.shape_indices()[i],
                x: bits(pos[i].x),
                y: bits(pos[i].y),
                cos: bits(rot[i].c),
                sin: bits(rot[i].s),
                vx: bits(vel[i].x),
                vy: bits(vel[i].y),
                angvel: bits(ang[i]),
            })
            .collect();
        let contacts = w
            .contacts()
            .iter()
            .map(|c| ContactSnapshot {
                a: c.a,
                other: c.other,
                points: c.points[..c.count as usize]
                    .iter()
                    .map(|p| PointSnapshot {
                        id: p.id.0,
                        normal_impulse: bits(p.normal_impulse),
                        tangent_impulse: bits(p.tangent_impulse),
                    })
                    .collect(),
            })
            .collect();
        let c = w.container();
        WorldSnapshot {
            scalar: S::NAME.into(),
            bodies,
            box_y: bits(c.y),
            box_vy: bits(c.vy),
            box_phase: c.phase as u8,
            step: w.step_count(),
            quiet_steps: w.quiet_steps(),
            contacts,
        }
    }

    /// Overwrite `w`'s dynamic state with this snapshot. `w` must have been built from the same
    /// scene (same bodies and shapes); anything inconsistent is an error, not a panic.
    pub fn restore<S: Scalar>(&self, w: &mut World<S>) -> Result<(), CheckpointError> {
        let bad = |what: String| Err(CheckpointError::Inconsistent(what));
        if self.scalar != S::NAME {
            return bad(format!(
                "it holds a {} state but the run uses {}",
                self.scalar,
                S::NAME
            ));
        }
        let n = w.body_count();
        if self.bodies.len() != n {
            return bad(format!(
                "it holds {} bodies but the scene has {n}",
                self.bodies.len()
            ));
        }
        let mut pos = Vec::with_capacity(n);
        let mut rot = Vec::with_capacity(n);
        let mut vel = Vec::with_capacity(n);
        let mut ang = Vec::with_capacity(n);
        for (i, b) in self.bodies.iter().enumerate() {
            if b.shape != w.shape_indices()[i] {
                return bad(format!(
                    "body {i} has shape {} but the scene gives it shape {}",
                    b.shape,
                    w.shape_indices()[i]
                ));
            }
            pos.push(Vec2::new(val(b.x), val(b.y)));
            rot.push(Rot {
                c: val(b.cos),
                s: val(b.sin),
            });
            vel.push(Vec2::new(val(b.vx), val(b.vy)));
            ang.push(val(b.angvel));
        }
        let phase = match self.box_phase {
            0 => BoxPhase::Rest,
            1 => BoxPhase::Flight,
            p => return bad(format!("box phase {p} is not a phase")),
        };
        let container = Container {
            spec: w.container().spec,
            y: val(self.box_y),
            vy: val(self.box_vy),
            phase,
        };
        let mut contacts = Vec::with_capacity(self.contacts.len());
        let mut last_key = None;
        for c in &self.contacts {
            let wall = c.other >= WALL_FLOOR;
            if c.a as usize >= n
                || (!wall && (c.other as usize >= n || c.other <= c.a))
                || c.points.len() > 2
            {
                return bad(format!(
                    "contact ({}, {}) does not fit the scene",
                    c.a, c.other
                ));
            }
            let key = ((c.a as u64) << 32) | c.other as u64;
            if last_key.is_some_and(|k| k >= key) {
                return bad("contacts are not in key order".into());
            }
            last_key = Some(key);
            let mut contact = Contact::<S> {
                a: c.a,
                other: c.other,
                b: if wall { n as u32 } else { c.other },
                count: c.points.len() as u8,
                ..Default::default()
            };
            for (slot, p) in contact.points.iter_mut().zip(&c.points) {
                *slot = ContactPoint {
                    id: FeatureId(p.id),
                    normal_impulse: val(p.normal_impulse),
                    tangent_impulse: val(p.tangent_impulse),
                    ..Default::default()
                };
            }
            contacts.push(contact);
        }
        w.restore_state(
            pos,
            rot,
            vel,
            ang,
            container,
            contacts,
            self.step,
            self.quiet_steps,
        );
        Ok(())
    }
}

/// Everything a run checkpoint holds.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckpointData {
    /// The resolved scene (TOML), to check the checkpoint belongs to the run.
    pub scene_toml: String,
    /// Taps completed at this checkpoint (0 = just after preparation).
    pub taps_done: u64,
    /// Steps the preparation took and whether it came to rest.
    pub preparation_steps: u64,
    pub preparation_settled: bool,
    /// The PCG32 state after preparation.
    pub rng_state: u64,
    pub rng_inc: u64,
    pub world: WorldSnapshot,
    /// The run's files as they were when the checkpoint was written (`None` only for a
    /// version-1 checkpoint, or data not written by a run).
    pub files: Option<FilesMark>,
}

/// A file's durable prefix: its first `len` bytes and their BLAKE3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileMark {
    pub len: u64,
    pub blake3: [u8; 32],
}

/// The run's files a checkpoint counts on: taps.csv, and the states when they are stored.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FilesMark {
    pub taps: FileMark,
    pub states: Option<StatesMark>,
}

/// `states/index.csv`, `states/bodies.csv.gz`, `states/contacts.csv.gz`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StatesMark {
    pub index: FileMark,
    pub bodies: FileMark,
    pub contacts: FileMark,
}

/// Version 1's payload: [`CheckpointData`] without the file marks.
#[derive(Serialize, Deserialize)]
struct CheckpointDataV1 {
    scene_toml: String,
    taps_done: u64,
    preparation_steps: u64,
    preparation_settled: bool,
    rng_state: u64,
    rng_inc: u64,
    world: WorldSnapshot,
}

/// Why a checkpoint was refused.
#[derive(Debug)]
pub enum CheckpointError {
    Io(std::io::Error),
    NotACheckpoint,
    WrongVersion {
        found: u32,
    },
    Truncated {
        expected: u64,
        found: u64,
    },
    /// The file ends inside the header (`found` bytes in all, `needed` for the header so far).
    TruncatedHeader {
        needed: u64,
        found: u64,
    },
    Corrupted,
    WrongFingerprint {
        found: String,
        expected: String,
    },
    Decode(String),
    Inconsistent(String),
}

impl fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CheckpointError::Io(e) => write!(f, "cannot read the checkpoint: {e}"),
            CheckpointError::NotACheckpoint => {
                write!(f, "not a polytap checkpoint (bad magic bytes)")
            }
            CheckpointError::WrongVersion { found } => write!(
                f,
                "checkpoint format version {found}, but this polytap reads versions {CHECKPOINT_VERSION_V1} and {CHECKPOINT_VERSION}; rerun the run from the start with this version"
            ),
            CheckpointError::Truncated { expected, found } => {
                write!(
                    f,
                    "checkpoint is truncated ({found} of {expected} payload bytes); it was not written completely"
                )
            }
            CheckpointError::TruncatedHeader { needed, found } => write!(
                f,
                "checkpoint is truncated: the file has {found} bytes and ends inside its header (which needs at least {needed}); it was not written completely"
            ),
            CheckpointError::Corrupted => write!(f, "checkpoint is corrupted (checksum mismatch)"),
            CheckpointError::WrongFingerprint { found, expected } => write!(
                f,
                "checkpoint was written by a different engine or scene ({found}); this run needs ({expected}), and continuing would not be bit-exact"
            ),
            CheckpointError::Decode(e) => write!(f, "checkpoint payload cannot be decoded: {e}"),
            CheckpointError::Inconsistent(what) => {
                write!(f, "checkpoint does not match the run: {what}")
            }
        }
    }
}

impl std::error::Error for CheckpointError {}

impl From<std::io::Error> for CheckpointError {
    fn from(e: std::io::Error) -> Self {
        CheckpointError::Io(e)
    }
}

/// Encode a checkpoint file (version 2).
pub fn encode(data: &CheckpointData, fingerprint: &str) -> Vec<u8> {
    let payload = bincode::serde::encode_to_vec(data, bincode::config::standard())
        .expect("checkpoint data always encodes");
    frame(CHECKPOINT_VERSION, &payload, fingerprint)
}

/// Encode a checkpoint as version 1 wrote it (without the file marks): for the tests of
/// reading old checkpoints.
#[doc(hidden)]
pub fn encode_v1(data: &CheckpointData, fingerprint: &str) -> Vec<u8> {
    let v1 = CheckpointDataV1 {
        scene_toml: data.scene_toml.clone(),
        taps_done: data.taps_done,
        preparation_steps: data.preparation_steps,
        preparation_settled: data.preparation_settled,
        rng_state: data.rng_state,
        rng_inc: data.rng_inc,
        world: data.world.clone(),
    };
    let payload = bincode::serde::encode_to_vec(&v1, bincode::config::standard())
        .expect("checkpoint data always encodes");
    frame(CHECKPOINT_VERSION_V1, &payload, fingerprint)
}

fn frame(version: u32, payload: &[u8], fingerprint: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 64 + fingerprint.len());
    out.extend_from_slice(CHECKPOINT_MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(fingerprint.len() as u32).to_le_bytes());
    out.extend_from_slice(fingerprint.as_bytes());
    out.extend_from_slice(blake3::hash(payload).as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// Decode and check a checkpoint file's bytes against the expected fingerprint.
pub fn decode(bytes: &[u8], expected_fingerprint: &str) -> Result<CheckpointData, CheckpointError> {
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8], CheckpointError> {
        let s = bytes
            .get(at..at + n)
            .ok_or(CheckpointError::TruncatedHeader {
                needed: (at + n) as u64,
                found: bytes.len() as u64,
            })?;
        at += n;
        Ok(s)
    };
    if take(8).map_err(|_| CheckpointError::NotACheckpoint)? != CHECKPOINT_MAGIC {
        return Err(CheckpointError::NotACheckpoint);
    }
    let version = u32::from_le_bytes(take(4)?.try_into().unwrap());
    if version != CHECKPOINT_VERSION && version != CHECKPOINT_VERSION_V1 {
        return Err(CheckpointError::WrongVersion { found: version });
    }
    let flen = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
    if flen > 4096 {
        return Err(CheckpointError::Corrupted);
    }
    let fingerprint = String::from_utf8_lossy(take(flen)?).into_owned();
    let checksum: [u8; 32] = take(32)?.try_into().unwrap();
    let plen = u64::from_le_bytes(take(8)?.try_into().unwrap());
    let rest = &bytes[at..];
    if (rest.len() as u64) < plen {
        return Err(CheckpointError::Truncated {
            expected: plen,
            found: rest.len() as u64,
        });
    }
    if rest.len() as u64 != plen {
        return Err(CheckpointError::Corrupted);
    }
    if *blake3::hash(rest).as_bytes() != checksum {
        return Err(CheckpointError::Corrupted);
    }
    if fingerprint != expected_fingerprint {
        return Err(CheckpointError::WrongFingerprint {
            found: fingerprint,
            expected: expected_fingerprint.into(),
        });
    }
    let cfg = bincode::config::standard();
    let bad = |e: bincode::error::DecodeError| CheckpointError::Decode(e.to_string());
    let (data, used): (CheckpointData, usize) = if version == CHECKPOINT_VERSION_V1 {
        let (v1, used): (CheckpointDataV1, usize) =
            bincode::serde::decode_from_slice(rest, cfg).map_err(bad)?;
        let data = CheckpointData {
            scene_toml: v1.scene_toml,
            taps_done: v1.taps_done,
            preparation_steps: v1.preparation_steps,
            preparation_settled: v1.preparation_settled,
            rng_state: v1.rng_state,
            rng_inc: v1.rng_inc,
            world: v1.world,
            files: None,
        };
        (data, used)
    } else {
        bincode::serde::decode_from_slice(rest, cfg).map_err(bad)?
    };
    if used != rest.len() {
        return Err(CheckpointError::Decode(
            "trailing bytes after the payload".into(),
        ));
    }
    Ok(data)
}

/// Decode without checking the fingerprint (for tools that only inspect a checkpoint).
pub fn decode_any(bytes: &[u8]) -> Result<(String, CheckpointData), CheckpointError> {
    match decode(bytes, "") {
        Err(CheckpointError::WrongFingerprint { found, .. }) => {
            decode(bytes, &found).map(|d| (found, d))
        }
        Ok(d) => Ok((String::new(), d)),
        Err(e) => Err(e),
    }
}

/// Write `bytes` to `path` atomically: a temporary file beside it (see [`temp_path`]),
/// created exclusively (so an existing file of that name is never truncated or followed),
/// fsync, rename, fsync of the directory. A crash leaves either the old file or the new one,
/// never a mixture (and at worst a temporary that `--force` recognises).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = temp_path(path)?;
    let written = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// The temporary [`write_atomic`] writes `path` through: `<dir>/.<name>.<pid>.<n>.tmp`, `n`
/// counting this process's writes (no two writes share one, even of files whose names differ
/// only in the extension).
pub fn temp_path(path: &Path) -> std::io::Result<std::path::PathBuf> {
    static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} names no file", path.display()),
        )
    })?;
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".{}.{n}.tmp", std::process::id()));
    Ok(path.with_file_name(tmp))
}

/// Whether `file` (a file name) is a temporary [`write_atomic`] left for the file `of`:
/// `.<of>.<pid>.<n>.tmp`, or the `<stem>.tmp` older versions used.
pub fn is_temp_of(file: &str, of: &str) -> bool {
    let old = Path::new(of).with_extension("tmp");
    if old.to_str() == Some(file) {
        return true;
    }
    let Some(rest) = file
        .strip_prefix('.')
        .and_then(|r| r.strip_prefix(of))
        .and_then(|r| r.strip_prefix('.'))
        .and_then(|r| r.strip_suffix(".tmp"))
    else {
        return false;
    };
    let mut parts = rest.split('.');
    let digits =
        |p: Option<&str>| p.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    digits(parts.next()) && digits(parts.next()) && parts.next().is_none()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_recognised_old_and_new() {
        let t = temp_path(Path::new("run/taps.csv")).unwrap();
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(".taps.csv.") && name.ends_with(".tmp"),
            "{name}"
        );
        assert!(is_temp_of(name, "taps.csv"));
        assert!(is_temp_of("taps.tmp", "taps.csv"));
        assert!(!is_temp_of(name, "scene.toml"));
        assert!(!is_temp_of(".taps.csv.x.1.tmp", "taps.csv"));
        assert!(!is_temp_of(".taps.csv.1.tmp", "taps.csv"));
        assert_ne!(
            temp_path(Path::new("a")).unwrap(),
            temp_path(Path::new("a")).unwrap()
        );
    }

    #[test]
    fn an_existing_file_named_like_the_temporary_is_not_truncated() {
        let d = std::env::temp_dir().join(format!("polytap-wa-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let target = d.join("x.txt");
        write_atomic(&target, b"one").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"one");
        // Someone's file where the old scheme put its temporary is left alone.
        std::fs::write(d.join("x.tmp"), b"theirs").unwrap();
        write_atomic(&target, b"two").unwrap();
        assert_eq!(std::fs::read(d.join("x.tmp")).unwrap(), b"theirs");
        assert_eq!(std::fs::read(&target).unwrap(), b"two");
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 2, "{left:?}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
