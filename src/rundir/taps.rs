//! `taps.csv`: one row per tap, appended after every tap — the one place that writes and
//! reads it. Columns (the header names them; readers find columns by name, so a column added
//! later does not break an old reader, and a missing one is named in the error):
//!
//! `tap,gamma,branch,level,phi,phi_area,height,steps,settled,hash,thin,sigma_xx,sigma_xy,sigma_yy`
//!
//! `thin`: the pile was too low for the slab estimator (`measure::PackingFraction`); its φ is
//! written but left out of the level's statistics. `sigma_*`: the mean stress in the slab,
//! the force moment tensor per unit area (`measure::slab_stress`; `sigma_xy` the symmetric
//! part, (Σ_xy + Σ_yx)/2). These four are absent in run directories written before they
//! were recorded (read as not thin, no stress).
//!
//! Values are printed with fixed decimals (Γ 4, φ and φ_area 10, H 6, σ 8); statistics are computed
//! from the printed values read back, so a resumed run writes the same bytes as an
//! uninterrupted one.
#![allow(clippy::float_arithmetic)]

use super::{Digest, RunError, TAPS_FILE, io_failed};
use crate::bounded::{self, Kind};
use crate::protocol::schedule::{Branch, format_gamma};
use crate::protocol::session::TapRecord;
use crate::state::checkpoint::FileMark;
use crate::state::checkpoint::write_atomic;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

pub const TAPS_HEADER: &str =
    "tap,gamma,branch,level,phi,phi_area,height,steps,settled,hash,thin,sigma_xx,sigma_xy,sigma_yy";

/// The columns every taps.csv has, in the order this version writes them.
const COLUMNS: [&str; 10] = [
    "tap", "gamma", "branch", "level", "phi", "phi_area", "height", "steps", "settled", "hash",
];
/// The columns added later (all or none), written after [`COLUMNS`].
const ADDED: [&str; 4] = ["thin", "sigma_xx", "sigma_xy", "sigma_yy"];

/// One row of taps.csv.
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
    /// The pile was too low for φ (false in files written before this was recorded).
    pub thin: bool,
    /// σ_xx, σ_xy, σ_yy in the slab (None in files written before they were recorded).
    pub sigma: Option<[f64; 3]>,
    /// The row as written (without its newline).
    pub line: String,
}

/// The number as it is printed, read back: statistics use exactly the printed values.
fn printed(x: f64, decimals: usize) -> (String, f64) {
    let s = format!("{x:.decimals$}");
    let v = s.parse().expect("a formatted float parses");
    (s, v)
}

impl TapRow {
    /// The row a session's tap record is written as (its values as printed).
    pub fn of(r: &TapRecord) -> TapRow {
        let (phi_s, phi) = printed(r.packing.phi, 10);
        let (area_s, phi_area) = printed(r.packing.phi_area, 10);
        let (height_s, height) = printed(r.packing.height, 6);
        let gamma_s = format_gamma(r.gamma);
        let hash = r.hash.to_string();
        let st = &r.stress;
        let (xx_s, xx) = printed(st.xx, 8);
        let (xy_s, xy) = printed(0.5 * (st.xy + st.yx), 8);
        let (yy_s, yy) = printed(st.yy, 8);
        let thin = r.packing.thin;
        let line = format!(
            "{},{gamma_s},{},{},{phi_s},{area_s},{height_s},{},{},{hash},{thin},{xx_s},{xy_s},{yy_s}",
            r.tap, r.branch, r.level, r.steps, r.settled
        );
        TapRow {
            tap: r.tap,
            gamma: gamma_s.parse().expect("a formatted float parses"),
            branch: r.branch,
            level: r.level,
            phi,
            phi_area,
            height,
            steps: r.steps,
            settled: r.settled,
            hash,
            thin,
            sigma: Some([xx, xy, yy]),
            line,
        }
    }

    /// A column of a row this version wrote (e.g. "phi"), exactly as printed.
    pub fn field(&self, column: &str) -> &str {
        COLUMNS
            .iter()
            .chain(ADDED.iter())
            .position(|c| *c == column)
            .and_then(|k| self.line.split(',').nth(k))
            .unwrap_or("")
    }
}

/// Where each column is in a file's rows, from its header.
pub(super) struct Layout([usize; COLUMNS.len()], Option<[usize; ADDED.len()]>);

impl Layout {
    pub(super) fn of(header: &str, path: &Path) -> Result<Layout, RunError> {
        let names: Vec<&str> = header.trim_end().split(',').collect();
        let mut idx = [0; COLUMNS.len()];
        for (slot, want) in idx.iter_mut().zip(COLUMNS) {
            *slot = names.iter().position(|n| *n == want).ok_or_else(|| {
                RunError::Input(format!(
                    "{}: the header has no column '{want}' (expected: {TAPS_HEADER})",
                    path.display()
                ))
            })?;
        }
        let added: Option<Vec<usize>> = ADDED
            .iter()
            .map(|want| names.iter().position(|n| n == want))
            .collect();
        Ok(Layout(idx, added.map(|v| [v[0], v[1], v[2], v[3]])))
    }

    pub(super) fn parse(&self, line: &str) -> Option<TapRow> {
        let f: Vec<&str> = line.split(',').collect();
        let get = |k: usize| f.get(self.0[k]).copied();
        let (thin, sigma) = match self.1 {
            Some(a) => {
                let v = |k: usize| f.get(a[k])?.parse::<f64>().ok();
                (f.get(a[0])?.parse().ok()?, Some([v(1)?, v(2)?, v(3)?]))
            }
            None => (false, None),
        };
        Some(TapRow {
            tap: get(0)?.parse().ok()?,
            gamma: get(1)?.parse().ok()?,
            branch: Branch::parse(get(2)?)?,
            level: get(3)?.parse().ok()?,
            phi: get(4)?.parse().ok()?,
            phi_area: get(5)?.parse().ok()?,
            height: get(6)?.parse().ok()?,
            steps: get(7)?.parse().ok()?,
            settled: get(8)?.parse().ok()?,
            hash: get(9)?.to_string(),
            thin,
            sigma,
            line: line.to_string(),
        })
    }
}

/// All rows of the taps.csv in `dir` (a missing file has none). A partial last line (a crash
/// while writing) is dropped: that tap is redone on resume.
pub fn read(dir: &Path) -> Result<Vec<TapRow>, RunError> {
    read_file(&dir.join(TAPS_FILE))
}

/// The compressed copy of a taps.csv that a committed figure set keeps beside its run's
/// scene.toml and levels.csv (`docs/figures/*/runs/*/`): read when there is no taps.csv.
pub const TAPS_GZ_FILE: &str = "taps.csv.gz";

/// The rows of `dir`'s taps.csv, or of its taps.csv.gz when there is no taps.csv (a committed
/// figure set's data); none when there is neither.
pub fn read_any(dir: &Path) -> Result<Vec<TapRow>, RunError> {
    let plain = dir.join(TAPS_FILE);
    let gz = dir.join(TAPS_GZ_FILE);
    if plain.exists() || !gz.exists() {
        return read_file(&plain);
    }
    let f = bounded::open_existing(&gz, Kind::Taps)?;
    read_lines(BufReader::new(bounded::decompressed(f, Kind::Taps)), &gz)
}

/// Write `dir`'s taps.csv compressed to `dest` (a committed figure set's copy): gzip with a
/// fixed header (no name, time 0) at the best compression, so the same taps give the same
/// bytes. Written atomically.
pub fn write_gz(dir: &Path, dest: &Path) -> Result<(), RunError> {
    let src = dir.join(TAPS_FILE);
    let text = bounded::read(&src, Kind::Taps)?
        .ok_or_else(|| io_failed("cannot read", &src, std::io::ErrorKind::NotFound.into()))?;
    let mut gz = flate2::GzBuilder::new()
        .mtime(0)
        .write(Vec::new(), flate2::Compression::best());
    gz.write_all(&text)
        .and_then(|_| gz.try_finish())
        .map_err(|e| io_failed("cannot compress", &src, e))?;
    let bytes = gz
        .finish()
        .map_err(|e| io_failed("cannot compress", &src, e))?;
    write_atomic(dest, &bytes).map_err(|e| io_failed("cannot write", dest, e))
}

/// All rows of a taps.csv file (see [`read`]).
pub fn read_file(path: &Path) -> Result<Vec<TapRow>, RunError> {
    match bounded::open(path, Kind::Taps)? {
        Some(f) => read_lines(BufReader::new(f), path),
        None => Ok(Vec::new()),
    }
}

/// The rows of a taps.csv's text read from `r` (`path` names it in errors).
fn read_lines(r: impl BufRead, path: &Path) -> Result<Vec<TapRow>, RunError> {
    let mut lines = bounded::lines(r, Kind::Taps, path);
    let layout = match lines.next() {
        None => return Ok(Vec::new()),
        Some(h) => Layout::of(&h?, path)?,
    };
    let mut rows = Vec::new();
    for line in lines {
        let line = line?;
        if line.is_empty() {
            continue;
        }
        match layout.parse(&line) {
            Some(r) => rows.push(r),
            None => break,
        }
    }
    Ok(rows)
}

/// Replace taps.csv with `prefix`: the header and rows a resume verified
/// ([`super::resume::verify_resume`]); the rows after it are redone bit-exactly.
pub fn rewrite(dir: &Path, prefix: &[u8]) -> Result<(), RunError> {
    let path = dir.join(TAPS_FILE);
    write_atomic(&path, prefix).map_err(|e| io_failed("cannot write", &path, e))
}

/// The bytes of a new taps.csv: the header only.
pub fn header_bytes() -> Vec<u8> {
    format!("{TAPS_HEADER}\n").into_bytes()
}

/// A new taps.csv: the header only.
pub fn create(dir: &Path) -> std::io::Result<()> {
    write_atomic(&dir.join(TAPS_FILE), &header_bytes())
}

/// Appends rows to an existing taps.csv, keeping the running digest of its bytes (the mark a
/// checkpoint records).
pub struct Appender {
    file: File,
    path: PathBuf,
    digest: Digest,
}

impl Appender {
    /// `digest`: of the bytes the file holds now (its header, or the prefix a resume verified
    /// and wrote).
    pub fn open(dir: &Path, digest: Digest) -> Result<Appender, RunError> {
        let path = dir.join(TAPS_FILE);
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| io_failed("cannot open", &path, e))?;
        Ok(Appender { file, path, digest })
    }

    pub fn append(&mut self, row: &TapRow) -> Result<(), RunError> {
        let bytes = format!("{}\n", row.line);
        self.file
            .write_all(bytes.as_bytes())
            .map_err(|e| io_failed("cannot append to", &self.path, e))?;
        self.digest.update(bytes.as_bytes());
        Ok(())
    }

    /// The length and digest of everything written so far (durable after [`Appender::sync`]).
    pub fn mark(&self) -> FileMark {
        self.digest.mark()
    }

    /// Make the rows so far durable (before a checkpoint that counts them is written).
    pub fn sync(&mut self) -> Result<(), RunError> {
        self.file
            .sync_data()
            .map_err(|e| io_failed("cannot sync", &self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir()
            .join(format!("polytap-rundir-taps-{}", std::process::id()))
            .join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const ROW: &str = "1,4.0000,down,0,0.7812345678,0.7798765432,51.234567,812,true,0123456789abcdef0123456789abcdef,false,1.50000000,0.01000000,2.50000000";

    #[test]
    fn rows_are_read_by_column_name_whatever_the_order_or_extra_columns() {
        let d = scratch("order");
        std::fs::write(d.join(TAPS_FILE), format!("{TAPS_HEADER}\n{ROW}\n")).unwrap();
        let plain = read(&d).unwrap();
        assert_eq!(plain.len(), 1);
        assert_eq!(plain[0].phi, 0.7812345678);
        assert_eq!(plain[0].steps, 812);
        assert_eq!(plain[0].field("height"), "51.234567");
        assert_eq!(plain[0].field("sigma_yy"), "2.50000000");
        assert_eq!(
            (plain[0].thin, plain[0].sigma),
            (false, Some([1.5, 0.01, 2.5]))
        );
        // A file written before thin and σ were recorded: the first ten columns.
        let old_header: Vec<&str> = TAPS_HEADER.split(',').take(10).collect();
        let old_row: Vec<&str> = ROW.split(',').take(10).collect();
        std::fs::write(
            d.join(TAPS_FILE),
            format!("{}\n{}\n", old_header.join(","), old_row.join(",")),
        )
        .unwrap();
        let old = read(&d).unwrap();
        assert_eq!(
            (old[0].thin, old[0].sigma, old[0].phi),
            (false, None, plain[0].phi)
        );
        // The same row with the columns reversed and a column this version does not know.
        let names: Vec<&str> = TAPS_HEADER.split(',').rev().collect();
        let values: Vec<&str> = ROW.split(',').rev().collect();
        std::fs::write(
            d.join(TAPS_FILE),
            format!("extra,{}\nx,{}\n", names.join(","), values.join(",")),
        )
        .unwrap();
        let other = read(&d).unwrap();
        let strip = |r: &TapRow| TapRow {
            line: String::new(),
            ..r.clone()
        };
        assert_eq!(strip(&other[0]), strip(&plain[0]));
    }

    #[test]
    fn a_missing_column_is_named_and_a_partial_last_row_is_dropped() {
        let d = scratch("missing");
        let header = TAPS_HEADER.replace(",settled", "");
        let row: Vec<&str> = ROW.split(',').filter(|f| *f != "true").collect();
        std::fs::write(d.join(TAPS_FILE), format!("{header}\n{}\n", row.join(","))).unwrap();
        let e = read(&d).unwrap_err().to_string();
        assert!(e.contains("no column 'settled'"), "{e}");
        std::fs::write(
            d.join(TAPS_FILE),
            format!("{TAPS_HEADER}\n{ROW}\n2,4.0000,do"),
        )
        .unwrap();
        assert_eq!(read(&d).unwrap().len(), 1);
    }
}
