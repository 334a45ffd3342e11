//! `states/`: the microstates of a run (`[output] states = { every = K }`) — the one place
//! that writes and reads them. After the settled deposit (tap 0) and after every K-th tap,
//! three append-only files get that tap's state:
//!
//! | file | one row per | columns |
//! |---|---|---|
//! | `states/index.csv` | stored tap | `tap,level,gamma,branch,phi,phi_area,height,thin,box_width,box_y,box_vy,box_phase,step,quiet_steps,rng_state,rng_inc,bodies_end,contacts_end,hash` |
//! | `states/bodies.csv.gz` | particle and stored tap | `tap,body,sides,x,y,angle,cos,sin,vx,vy,omega` |
//! | `states/contacts.csv.gz` | contact point and stored tap | `tap,a,b,point,id,x,y,nx,ny,separation,normal_impulse,tangent_impulse,normal_force,tangent_force` |
//!
//! Units are the scene's (length r, time √(r/g), mass of a unit disk); positions are in the
//! world frame, whose floor is at `box_y` (0 at rest) and whose walls are at x = 0 and
//! x = `box_width`. `angle` is the orientation in radians (atan2 of `sin`, `cos`); `sides` is
//! 0 for disks. In the contacts, `b` is the other particle, or −1 the floor, −2 the left
//! wall, −3 the right wall; (`nx`, `ny`) is the unit normal from `a` towards `b`, and the
//! force on `b` is `normal_force`·n + `tangent_force`·t with t = (ny, −nx) (`a` feels the
//! opposite): the solver's accumulated impulses divided by the time they act over (the step
//! for Box2D 2.x, the sub-step for the soft step) — the resting forces, since the pile is at
//! rest. `x, y, separation` are the contact point and gap at the start of the last step.
//! Level −1, Γ 0 and branch `deposit` mark tap 0. The state hash is taps.csv's.
//!
//! **Exact.** The state's values (`x, y, cos, sin, vx, vy, omega`, the impulses, `box_y`,
//! `box_vy`) are written as the shortest decimal that reads back to the same bits in the
//! run's scalar ([`Scalar::parse_exact`]: Q32.32 through `fixed`'s parse, f64 through Rust's),
//! so the files hold the state bit for bit, at any magnitude; read as an `f64` (numpy,
//! pandas) a Q32.32 value is within 2⁻³³ of the state. Derived values (`angle`, from libm's
//! pure-Rust atan2 so its digits are the same on every machine; the contact point, normal,
//! gap and forces) are rounded to 8–10 decimals. So: [`StoredState::checkpoint`] rebuilds it, and it
//! replays to the hashes of taps.csv (`tests/states.rs`). `index.csv`'s φ columns are
//! printed like taps.csv's.
//!
//! **Readable without polytap.** Each `.csv.gz` is a sequence of gzip members, one per
//! stored tap, the first starting with the header: any gzip reader (Python's `gzip`, numpy's
//! `loadtxt`, pandas' `read_csv`) reads the whole file as one CSV (docs/analysis.md).
//! `bodies_end`/`contacts_end` are the byte offsets where each tap's member ends, so one tap
//! can be read without the others.
//!
//! **Crash-safe and resumable.** A tap's members are appended before its index row; before
//! every checkpoint the three files are synced (members first). A resumed run keeps exactly
//! the index rows up to the checkpoint's tap, cuts both `.csv.gz` files at the last kept
//! row's offsets (dropping a torn member or one of a tap to be redone), and appends from
//! there: the files are byte-identical to an uninterrupted run's (compression is
//! deterministic: a fixed gzip header, and the deflate of flate2 1.1.11 over miniz_oxide
//! 0.9.1 as Cargo.lock pins them).
#![allow(clippy::float_arithmetic)]

use super::{Digest, RunError, io_failed};
use crate::bounded::{self, Kind};
use crate::contact::{WALL_FLOOR, WALL_LEFT, WALL_RIGHT};
use crate::measure::{PackingFraction, impulse_time};
use crate::num::{Fx, Scalar};
use crate::protocol::schedule::{Branch, format_gamma};
use crate::protocol::session::TapRecord;
use crate::state::checkpoint::{
    BodySnapshot, CheckpointData, ContactSnapshot, PointSnapshot, StatesMark, WorldSnapshot, bits,
    write_atomic,
};
use crate::state::hash::StateHash;
use crate::world::World;
use flate2::Compression;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

pub const STATES_DIR: &str = "states";
pub const INDEX_FILE: &str = "index.csv";
pub const BODIES_FILE: &str = "bodies.csv.gz";
pub const CONTACTS_FILE: &str = "contacts.csv.gz";

pub const INDEX_HEADER: &str = "tap,level,gamma,branch,phi,phi_area,height,thin,box_width,box_y,box_vy,box_phase,step,quiet_steps,rng_state,rng_inc,bodies_end,contacts_end,hash";
pub const BODIES_HEADER: &str = "tap,body,sides,x,y,angle,cos,sin,vx,vy,omega";
pub const CONTACTS_HEADER: &str = "tap,a,b,point,id,x,y,nx,ny,separation,normal_impulse,tangent_impulse,normal_force,tangent_force";

/// The taps whose states a run with `every` has stored once `taps_done` taps are done after
/// its deposit settled: 0, then every `every`-th.
pub fn stored_taps(every: u64, taps_done: u64) -> impl Iterator<Item = u64> {
    (0..=taps_done).filter(move |t| t % every == 0)
}

/// What the index says of a tap besides the world: which tap, where in the schedule, its φ
/// and its state hash.
#[derive(Clone, Debug)]
pub struct TapInfo {
    pub tap: u64,
    /// The level's index and branch (`None` for the deposit, tap 0).
    pub level: Option<(usize, Branch)>,
    pub gamma: Fx,
    pub packing: PackingFraction,
    pub hash: StateHash,
}

impl TapInfo {
    pub fn of(r: &TapRecord) -> TapInfo {
        TapInfo {
            tap: r.tap,
            level: Some((r.level, r.branch)),
            gamma: r.gamma,
            packing: r.packing,
            hash: r.hash,
        }
    }

    /// The settled deposit.
    pub fn deposit<S: Scalar>(w: &World<S>, hash: StateHash) -> TapInfo {
        TapInfo {
            tap: 0,
            level: None,
            gamma: Fx::ZERO,
            packing: crate::measure::packing_fraction(w),
            hash,
        }
    }
}

fn dir_of(run: &Path) -> PathBuf {
    run.join(STATES_DIR)
}

/// The CSV of one stored tap's particles (with the header first when `header`).
fn bodies_csv<S: Scalar>(tap: u64, w: &World<S>, header: bool) -> String {
    let mut s = String::with_capacity(120 * w.body_count() + 64);
    if header {
        s.push_str(BODIES_HEADER);
        s.push('\n');
    }
    let (pos, rot, vel, ang) = (
        w.positions(),
        w.rotations(),
        w.velocities(),
        w.angular_velocities(),
    );
    for i in 0..w.body_count() {
        let shape = w.shape_of(i);
        let sides = if shape.is_disk() {
            0
        } else {
            shape.vertices().len()
        };
        let (x, y, c, sn) = (pos[i].x, pos[i].y, rot[i].c, rot[i].s);
        let (vx, vy, om) = (vel[i].x, vel[i].y, ang[i]);
        // libm's atan2 (pure Rust), not the platform's: the same digits on every machine.
        let angle = libm::atan2(sn.to_f64(), c.to_f64());
        s.push_str(&format!(
            "{tap},{i},{sides},{x},{y},{angle:.10},{c},{sn},{vx},{vy},{om}\n"
        ));
    }
    s
}

/// The `b` column: the other particle, or −1/−2/−3 for the floor, the left and right wall.
fn other_column(other: u32) -> i64 {
    match other {
        WALL_FLOOR => -1,
        WALL_LEFT => -2,
        WALL_RIGHT => -3,
        b => i64::from(b),
    }
}

fn other_of_column(b: i64) -> Option<u32> {
    match b {
        -1 => Some(WALL_FLOOR),
        -2 => Some(WALL_LEFT),
        -3 => Some(WALL_RIGHT),
        b => u32::try_from(b).ok().filter(|&b| b < WALL_FLOOR),
    }
}

/// The CSV of one stored tap's contact points (the whole contact cache).
fn contacts_csv<S: Scalar>(tap: u64, w: &World<S>, header: bool) -> String {
    let mut s = String::with_capacity(160 * w.contacts().len() + 128);
    if header {
        s.push_str(CONTACTS_HEADER);
        s.push('\n');
    }
    let per = 1.0 / impulse_time(w);
    for c in w.contacts() {
        let (nx, ny) = (c.normal.x.to_f64(), c.normal.y.to_f64());
        let b = other_column(c.other);
        for (k, p) in c.points[..usize::from(c.count)].iter().enumerate() {
            let (ln, lt) = (p.normal_impulse, p.tangent_impulse);
            let (x, y, sep) = (
                p.point.x.to_f64(),
                p.point.y.to_f64(),
                p.separation.to_f64(),
            );
            s.push_str(&format!(
                "{tap},{},{b},{k},{},{x:.8},{y:.8},{nx:.10},{ny:.10},{sep:.10},{ln},{lt},{:.10},{:.10}\n",
                c.a,
                p.id.0,
                ln.to_f64() * per,
                lt.to_f64() * per
            ));
        }
    }
    s
}

/// One gzip member holding `text` (a fixed header: no name, no time, OS "unknown", so the
/// bytes are the same on every machine).
fn member(text: &str) -> Vec<u8> {
    let mut gz = flate2::GzBuilder::new()
        .mtime(0)
        .operating_system(255)
        .write(Vec::with_capacity(text.len() / 3), Compression::fast());
    gz.write_all(text.as_bytes())
        .and_then(|()| gz.try_finish())
        .expect("compressing into memory cannot fail");
    gz.finish().expect("compressing into memory cannot fail")
}

/// The stored states a resume keeps: the index's bytes, and the lengths the two `.csv.gz`
/// files are cut to, each with the digest of what is kept.
#[derive(Debug)]
pub struct StatesPlan {
    pub index: Vec<u8>,
    pub index_digest: Digest,
    pub bodies: Digest,
    pub contacts: Digest,
}

impl StatesPlan {
    /// Nothing stored yet (a run without a checkpoint).
    pub fn fresh() -> StatesPlan {
        let index = format!("{INDEX_HEADER}\n").into_bytes();
        StatesPlan {
            index_digest: Digest::of(&index),
            index,
            bodies: Digest::default(),
            contacts: Digest::default(),
        }
    }
}

/// Appends the states of a run (see the module's documentation for the layout), keeping the
/// running digests of its three files (the marks a checkpoint records).
pub struct StatesWriter {
    dir: PathBuf,
    every: u64,
    bodies: File,
    contacts: File,
    index: File,
    digests: [Digest; 3],
}

impl StatesWriter {
    /// Go on from what a resume verified (`plan`): the index rewritten to the verified rows,
    /// the `.csv.gz` files cut to the verified bytes (created only when nothing is stored).
    pub fn resume(run: &Path, every: u64, plan: StatesPlan) -> Result<StatesWriter, RunError> {
        let dir = dir_of(run);
        let fresh = plan.bodies.is_empty() && plan.contacts.is_empty();
        if fresh {
            std::fs::create_dir_all(&dir).map_err(|e| io_failed("cannot create", &dir, e))?;
        }
        let index_path = dir.join(INDEX_FILE);
        let bodies = cut(&dir.join(BODIES_FILE), plan.bodies.len(), fresh)?;
        let contacts = cut(&dir.join(CONTACTS_FILE), plan.contacts.len(), fresh)?;
        write_atomic(&index_path, &plan.index)
            .map_err(|e| io_failed("cannot write", &index_path, e))?;
        let index = OpenOptions::new()
            .append(true)
            .open(&index_path)
            .map_err(|e| io_failed("cannot open", &index_path, e))?;
        Ok(StatesWriter {
            dir,
            every,
            bodies,
            contacts,
            index,
            digests: [plan.bodies, plan.contacts, plan.index_digest],
        })
    }

    /// The length and digest of each file's bytes so far (durable after [`StatesWriter::sync`]).
    pub fn mark(&self) -> StatesMark {
        StatesMark {
            bodies: self.digests[0].mark(),
            contacts: self.digests[1].mark(),
            index: self.digests[2].mark(),
        }
    }

    /// Whether tap `tap`'s state is to be stored.
    pub fn wants(&self, tap: u64) -> bool {
        tap % self.every == 0
    }

    /// Append the state of `w` after the tap `info` describes; `rng` is the session's
    /// [`crate::protocol::session::Session::rng_parts`].
    pub fn append<S: Scalar>(
        &mut self,
        info: &TapInfo,
        w: &World<S>,
        rng: (u64, u64),
    ) -> Result<(), RunError> {
        let b = member(&bodies_csv(info.tap, w, self.digests[0].is_empty()));
        let c = member(&contacts_csv(info.tap, w, self.digests[1].is_empty()));
        let box_ = w.container();
        let (box_y, box_vy) = (box_.y, box_.vy);
        self.write(BODIES_FILE, &b)?;
        self.write(CONTACTS_FILE, &c)?;
        let (level, branch) = match info.level {
            Some((l, br)) => (l.to_string(), br.name()),
            None => ("-1".to_string(), "deposit"),
        };
        let p = &info.packing;
        let line = format!(
            "{},{level},{},{branch},{:.10},{:.10},{:.6},{},{},{box_y},{box_vy},{},{},{},{},{},{},{},{}\n",
            info.tap,
            format_gamma(info.gamma),
            p.phi,
            p.phi_area,
            p.height,
            p.thin,
            w.config().container.width.to_f64(),
            box_.phase as u8,
            w.step_count(),
            w.quiet_steps(),
            rng.0,
            rng.1,
            self.digests[0].len(),
            self.digests[1].len(),
            info.hash
        );
        self.write(INDEX_FILE, line.as_bytes())
    }

    fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        let (f, d) = match name {
            BODIES_FILE => (&mut self.bodies, &mut self.digests[0]),
            CONTACTS_FILE => (&mut self.contacts, &mut self.digests[1]),
            _ => (&mut self.index, &mut self.digests[2]),
        };
        f.write_all(bytes)
            .map_err(|e| io_failed("cannot write", &self.dir.join(name), e))?;
        d.update(bytes);
        Ok(())
    }

    /// Make everything appended so far durable, the members before the index (called before
    /// each checkpoint).
    pub fn sync(&mut self) -> Result<(), RunError> {
        for (f, name) in [
            (&self.bodies, BODIES_FILE),
            (&self.contacts, CONTACTS_FILE),
            (&self.index, INDEX_FILE),
        ] {
            f.sync_data()
                .map_err(|e| io_failed("cannot sync", &self.dir.join(name), e))?;
        }
        Ok(())
    }
}

/// Open `path` for appending, cut to `len` bytes (which it must have); created if absent only
/// when `fresh` (nothing stored yet).
fn cut(path: &Path, len: u64, fresh: bool) -> Result<File, RunError> {
    let f = OpenOptions::new()
        .create(fresh)
        .read(true)
        .append(true)
        .open(path)
        .map_err(|e| io_failed("cannot open", path, e))?;
    let have = f
        .metadata()
        .map_err(|e| io_failed("cannot read", path, e))?
        .len();
    if have < len {
        return Err(RunError::Input(format!(
            "{} has {have} bytes but its index says the stored taps end at byte {len}: the file was truncated or replaced; start the run again with --force",
            path.display()
        )));
    }
    f.set_len(len)
        .map_err(|e| io_failed("cannot truncate", path, e))?;
    Ok(f)
}

/// One row of `states/index.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexRow {
    pub tap: u64,
    /// The level's index (−1 for the deposit).
    pub level: i64,
    pub gamma: f64,
    pub branch: String,
    pub phi: f64,
    /// The pile's height H above the floor (φ's slab is H/4 ≤ y < 3H/4).
    pub height: f64,
    pub box_y: f64,
    pub box_vy: f64,
    /// `box_y`, `box_vy` as written (exact in the run's scalar).
    box_text: (String, String),
    pub box_phase: u8,
    pub step: u64,
    pub quiet_steps: u32,
    pub rng: (u64, u64),
    /// Where this tap's members lie in bodies.csv.gz and contacts.csv.gz.
    pub bodies: std::ops::Range<u64>,
    pub contacts: std::ops::Range<u64>,
    pub hash: String,
    /// The row as written.
    pub line: String,
}

/// The complete rows of an index file (a torn last line — no newline — is left out).
fn read_index(path: &Path) -> Result<Vec<IndexRow>, RunError> {
    let bytes = bounded::read(path, Kind::StatesIndex)?
        .ok_or_else(|| io_failed("cannot read", path, std::io::ErrorKind::NotFound.into()))?;
    parse_index(path, &bytes)
}

/// The stored taps up to `done` that `rows` (an index's) list must be those a run storing every
/// `every`-th state has stored: the rows kept, or an error naming the taps missing or extra.
pub(super) fn check_stored(
    index_path: &Path,
    rows: Vec<IndexRow>,
    every: u64,
    done: u64,
) -> Result<Vec<IndexRow>, RunError> {
    let kept: Vec<IndexRow> = rows.into_iter().filter(|r| r.tap <= done).collect();
    let expected: Vec<u64> = stored_taps(every, done).collect();
    let found: Vec<u64> = kept.iter().map(|r| r.tap).collect();
    if found != expected {
        let missing: Vec<String> = expected
            .iter()
            .filter(|t| !found.contains(t))
            .map(u64::to_string)
            .collect();
        return Err(RunError::Input(format!(
            "{}: the run's checkpoint is at tap {done} and every {every}-th state should be stored, but {}; the states directory was edited or lost — start the run again with --force (or start a new run without [output] states)",
            index_path.display(),
            if missing.is_empty() {
                format!("the index lists taps {found:?}")
            } else {
                format!("taps {} are missing", missing.join(", "))
            }
        )));
    }
    Ok(kept)
}

/// The complete rows of an index file's bytes (see [`read_index`]).
pub(super) fn parse_index(path: &Path, bytes: &[u8]) -> Result<Vec<IndexRow>, RunError> {
    let text = String::from_utf8_lossy(bytes);
    if let Some(l) = text
        .lines()
        .find(|l| l.len() > Kind::StatesIndex.line_cap())
    {
        return Err(RunError::Input(format!(
            "{}: a line of {} bytes, more than the {} a line of {} can have",
            path.display(),
            l.len(),
            Kind::StatesIndex.line_cap(),
            Kind::StatesIndex.name()
        )));
    }
    let bad = |what: String| RunError::Input(format!("{}: {what}", path.display()));
    let mut lines = text.split_inclusive('\n');
    let header: Vec<&str> = lines
        .next()
        .map(|h| h.trim_end().split(',').collect())
        .unwrap_or_default();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| bad(format!("no column {name} in the header")))
    };
    let names = [
        "tap",
        "level",
        "gamma",
        "branch",
        "phi",
        "box_y",
        "box_vy",
        "box_phase",
        "step",
        "quiet_steps",
        "rng_state",
        "rng_inc",
        "bodies_end",
        "contacts_end",
        "hash",
        "height",
    ];
    let at: Vec<usize> = names.iter().map(|n| col(n)).collect::<Result<_, _>>()?;
    let mut rows: Vec<IndexRow> = Vec::new();
    for (k, raw) in lines.enumerate() {
        if !raw.ends_with('\n') {
            break; // torn by a kill: the tap is redone
        }
        let line = raw.trim_end().to_string();
        let f: Vec<&str> = line.split(',').collect();
        let row_bad = || bad(format!("row {} cannot be read: {line:?}", k + 1));
        let get = |i: usize| f.get(at[i]).copied().ok_or_else(row_bad);
        let num = |i: usize| get(i)?.parse::<f64>().map_err(|_| row_bad());
        let int = |i: usize| get(i)?.parse::<u64>().map_err(|_| row_bad());
        let (b0, c0) = rows
            .last()
            .map_or((0, 0), |r| (r.bodies.end, r.contacts.end));
        let row = IndexRow {
            tap: int(0)?,
            level: get(1)?.parse().map_err(|_| row_bad())?,
            gamma: num(2)?,
            branch: get(3)?.to_string(),
            phi: num(4)?,
            box_y: num(5)?,
            box_vy: num(6)?,
            box_text: (get(5)?.to_string(), get(6)?.to_string()),
            box_phase: get(7)?.parse().map_err(|_| row_bad())?,
            step: int(8)?,
            quiet_steps: get(9)?.parse().map_err(|_| row_bad())?,
            rng: (int(10)?, int(11)?),
            bodies: b0..int(12)?,
            contacts: c0..int(13)?,
            hash: get(14)?.to_string(),
            height: num(15)?,
            line: line.clone(),
        };
        if rows.last().is_some_and(|r| r.tap >= row.tap)
            || row.bodies.end <= b0
            || row.contacts.end <= c0
        {
            return Err(bad(format!(
                "row {} (tap {}) is out of order: rows were reordered, duplicated or removed, or their offsets edited",
                k + 1,
                row.tap
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// One particle of a stored state.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyRow {
    pub body: usize,
    pub sides: u32,
    pub x: f64,
    pub y: f64,
    pub angle: f64,
    pub cos: f64,
    pub sin: f64,
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
}

/// One contact point of a stored state.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactRow {
    pub a: u32,
    /// The other particle, or −1 floor, −2 left wall, −3 right wall.
    pub b: i64,
    pub point: u8,
    pub id: u16,
    pub x: f64,
    pub y: f64,
    pub nx: f64,
    pub ny: f64,
    pub separation: f64,
    pub normal_impulse: f64,
    pub tangent_impulse: f64,
    pub normal_force: f64,
    pub tangent_force: f64,
}

/// The states of a run directory, to read.
pub struct States {
    dir: PathBuf,
    pub rows: Vec<IndexRow>,
}

/// One stored tap.
#[derive(Clone, Debug)]
pub struct StoredState {
    pub row: IndexRow,
    pub bodies: Vec<BodyRow>,
    pub contacts: Vec<ContactRow>,
    /// The rows as written (the exact state values are read from these).
    body_text: Vec<Vec<String>>,
    contact_text: Vec<Vec<String>>,
}

/// The stored states of the run in `run`, or an error saying it stores none.
pub fn read(run: &Path) -> Result<States, RunError> {
    let dir = dir_of(run);
    let index = dir.join(INDEX_FILE);
    if !index.exists() {
        return Err(RunError::Input(format!(
            "{} stores no states (no {}); run it with [output] states = {{ every = K }} in its scene (or polytap run --states-every K)",
            run.display(),
            index.display()
        )));
    }
    Ok(States {
        rows: read_index(&index)?,
        dir,
    })
}

/// The CSV rows of the gzip member at `range` of `path`, header dropped.
fn member_rows(
    path: &Path,
    range: &std::ops::Range<u64>,
    header: &str,
) -> Result<Vec<Vec<String>>, RunError> {
    let mut f = bounded::open(path, Kind::StatesMember)?.ok_or_else(|| {
        RunError::Input(format!(
            "cannot open {}: No such file or directory (os error 2)",
            path.display()
        ))
    })?;
    let len = f.metadata().map_or(0, |m| m.len());
    if range.end > len {
        return Err(RunError::Input(format!(
            "{}: the index puts a stored tap at bytes {}..{} but the file has {len}: it was truncated or the index edited",
            path.display(),
            range.start,
            range.end
        )));
    }
    f.seek(SeekFrom::Start(range.start))
        .map_err(|e| io_failed("cannot read", path, e))?;
    let mut raw = vec![0u8; (range.end - range.start) as usize];
    f.read_exact(&mut raw)
        .map_err(|e| io_failed("cannot read", path, e))?;
    let mut text = String::new();
    bounded::decompressed(&raw[..], Kind::StatesMember)
        .read_to_string(&mut text)
        .map_err(|e| {
            RunError::Input(format!(
                "{}: a stored tap cannot be read: {e}",
                path.display()
            ))
        })?;
    Ok(text
        .lines()
        .filter(|l| *l != header)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect())
}

impl States {
    /// The stored taps, in order.
    pub fn taps(&self) -> Vec<u64> {
        self.rows.iter().map(|r| r.tap).collect()
    }

    /// The state stored after tap `tap`, or an error listing what is stored.
    pub fn state(&self, tap: u64) -> Result<StoredState, RunError> {
        let Some(row) = self.rows.iter().find(|r| r.tap == tap) else {
            let taps = self.taps();
            return Err(RunError::Input(format!(
                "tap {tap} is not stored (stored: {})",
                describe(&taps)
            )));
        };
        let path = self.dir.join(BODIES_FILE);
        let bad = |p: &Path| RunError::Input(format!("{}: tap {tap} cannot be read", p.display()));
        let f = |v: &[String], i: usize| v.get(i).and_then(|s| s.parse::<f64>().ok());
        let body_text = member_rows(&path, &row.bodies, BODIES_HEADER)?;
        let bodies = body_text
            .iter()
            .map(|v| {
                Some(BodyRow {
                    body: v.get(1)?.parse().ok()?,
                    sides: v.get(2)?.parse().ok()?,
                    x: f(v, 3)?,
                    y: f(v, 4)?,
                    angle: f(v, 5)?,
                    cos: f(v, 6)?,
                    sin: f(v, 7)?,
                    vx: f(v, 8)?,
                    vy: f(v, 9)?,
                    omega: f(v, 10)?,
                })
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad(&path))?;
        let cpath = self.dir.join(CONTACTS_FILE);
        let contact_text = member_rows(&cpath, &row.contacts, CONTACTS_HEADER)?;
        let contacts = contact_text
            .iter()
            .map(|v| {
                Some(ContactRow {
                    a: v.get(1)?.parse().ok()?,
                    b: v.get(2)?.parse().ok()?,
                    point: v.get(3)?.parse().ok()?,
                    id: v.get(4)?.parse().ok()?,
                    x: f(v, 5)?,
                    y: f(v, 6)?,
                    nx: f(v, 7)?,
                    ny: f(v, 8)?,
                    separation: f(v, 9)?,
                    normal_impulse: f(v, 10)?,
                    tangent_impulse: f(v, 11)?,
                    normal_force: f(v, 12)?,
                    tangent_force: f(v, 13)?,
                })
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad(&cpath))?;
        Ok(StoredState {
            row: row.clone(),
            bodies,
            contacts,
            body_text,
            contact_text,
        })
    }
}

/// "0, 10, 20 … 600 (61 taps)".
fn describe(taps: &[u64]) -> String {
    match taps {
        [] => "none".into(),
        [a] => a.to_string(),
        [a, b] => format!("{a}, {b}"),
        [a, b, .., z] => format!("{a}, {b} … {z} ({} taps)", taps.len()),
    }
}

impl StoredState {
    /// The checkpoint this state is (for `Session::restore` of the run's scene): the world bit
    /// for bit, read from the exact decimals as written, the taps done and the RNG. The
    /// preparation's counts are not stored (they shape nothing): 0 steps, settled.
    pub fn checkpoint<S: Scalar>(&self, scene_toml: String) -> Result<CheckpointData, RunError> {
        let tap = self.row.tap;
        let exact = |text: &str, what: &str| {
            S::parse_exact(text).map(bits::<S>).ok_or_else(|| {
                RunError::Input(format!(
                    "states: tap {tap}: {what} {text:?} is not a {} value",
                    S::NAME
                ))
            })
        };
        let field = |row: &[String], i: usize, what: &str| {
            let text = row.get(i).ok_or_else(|| {
                RunError::Input(format!("states: tap {tap}: a row has no {what}"))
            })?;
            exact(text, what)
        };
        let bodies = self
            .body_text
            .iter()
            .map(|t| {
                Ok(BodySnapshot {
                    shape: 0,
                    x: field(t, 3, "x")?,
                    y: field(t, 4, "y")?,
                    cos: field(t, 6, "cos")?,
                    sin: field(t, 7, "sin")?,
                    vx: field(t, 8, "vx")?,
                    vy: field(t, 9, "vy")?,
                    angvel: field(t, 10, "omega")?,
                })
            })
            .collect::<Result<Vec<_>, RunError>>()?;
        let mut contacts: Vec<ContactSnapshot> = Vec::new();
        for (c, t) in self.contacts.iter().zip(&self.contact_text) {
            let other = other_of_column(c.b).ok_or_else(|| {
                RunError::Input(format!(
                    "states: tap {tap}: contact b = {} is neither a particle nor a wall (-1, -2, -3)",
                    c.b
                ))
            })?;
            let p = PointSnapshot {
                id: c.id,
                normal_impulse: field(t, 10, "normal_impulse")?,
                tangent_impulse: field(t, 11, "tangent_impulse")?,
            };
            match contacts.last_mut() {
                Some(last) if c.point > 0 && last.a == c.a && last.other == other => {
                    last.points.push(p)
                }
                _ => contacts.push(ContactSnapshot {
                    a: c.a,
                    other,
                    points: vec![p],
                }),
            }
        }
        let r = &self.row;
        Ok(CheckpointData {
            scene_toml,
            taps_done: r.tap,
            preparation_steps: 0,
            preparation_settled: true,
            rng_state: r.rng.0,
            rng_inc: r.rng.1,
            world: WorldSnapshot {
                scalar: S::NAME.into(),
                bodies,
                box_y: exact(&r.box_text.0, "box_y")?,
                box_vy: exact(&r.box_text.1, "box_vy")?,
                box_phase: r.box_phase,
                step: r.step,
                quiet_steps: r.quiet_steps,
                contacts,
            },
            files: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Pcg32;

    /// The exact columns: `Display` of a value reads back to the same bits at any magnitude
    /// (f64 holds a Q32.32 value exactly only below 2²¹; the files do not rely on it).
    #[test]
    fn state_values_read_back_to_their_bits() {
        let mut rng = Pcg32::new(19, 1);
        let mut fx: Vec<i64> = vec![i64::MIN, i64::MAX, 0, 1, -1, 1 << 53, (1 << 53) + 1];
        fx.extend((0..20_000).map(|_| rng.next_u64() as i64));
        for b in fx {
            let v = Fx::from_bits(b);
            assert_eq!(Fx::parse_exact(&v.to_string()), Some(v), "{b:#x}");
        }
        for _ in 0..20_000 {
            let v = f64::from_bits(rng.next_u64());
            if v.is_finite() {
                assert_eq!(
                    f64::parse_exact(&v.to_string()).map(f64::to_bits),
                    Some(v.to_bits())
                );
            }
        }
        assert_eq!(Fx::parse_exact("1e400"), None);
        assert_eq!(Fx::parse_exact("x"), None);
    }

    #[test]
    fn walls_and_particles_keep_their_ids() {
        for other in [WALL_FLOOR, WALL_LEFT, WALL_RIGHT, 0, 7, WALL_FLOOR - 1] {
            assert_eq!(other_of_column(other_column(other)), Some(other));
        }
        assert_eq!(other_of_column(-4), None);
        assert_eq!(describe(&[0, 10, 20, 30]), "0, 10 … 30 (4 taps)");
        assert_eq!(describe(&[]), "none");
    }
}
