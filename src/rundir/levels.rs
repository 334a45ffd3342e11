//! `levels.csv`: per level of the schedule, the statistics of φ and φ_area over the level's
//! averaged, settled taps — the one place that computes, writes and reads it. Rewritten
//! atomically after every completed level. Columns, found by name when read:
//!
//! `level,gamma,branch,n,mean_phi,std_phi,sem_phi,mean_phi_area,std_phi_area,sem_phi_area,unsettled,tau_phi,sem_phi_corr,thin,mean_sigma_xx,mean_sigma_xy,mean_sigma_yy,mean_pressure,std_pressure,sem_pressure_corr`
//!
//! `n` counts the averaged taps that settled on a pile thick enough for φ; `thin` the settled
//! ones whose pile was too low (`measure::PackingFraction`), which no statistic includes.
//! The stress columns average the slab's mean stress σ over the same `n` taps (pressure =
//! (σ_xx + σ_yy)/2, its error corrected for correlated taps as φ's is).
//!
//! (`tau_phi` and `sem_phi_corr` are absent in run directories written before the
//! autocorrelation time was recorded; readers then take `sem_phi`. `thin` and the stress
//! columns are absent in those written before they were recorded: read as 0 and none.)
#![allow(clippy::float_arithmetic)]

use super::taps::TapRow;
use super::{LEVELS_FILE, RunError, io_failed};
use crate::bounded::{self, Kind};
use crate::measure::{self, Stats};
use crate::protocol::schedule::{Branch, Schedule, format_gamma};
use crate::state::checkpoint::write_atomic;
use std::path::Path;

pub const LEVELS_HEADER: &str = "level,gamma,branch,n,mean_phi,std_phi,sem_phi,mean_phi_area,std_phi_area,sem_phi_area,unsettled,tau_phi,sem_phi_corr,thin,mean_sigma_xx,mean_sigma_xy,mean_sigma_yy,mean_pressure,std_pressure,sem_pressure_corr";

/// The columns every levels.csv has.
const REQUIRED: [&str; 11] = [
    "level",
    "gamma",
    "branch",
    "n",
    "mean_phi",
    "std_phi",
    "sem_phi",
    "mean_phi_area",
    "std_phi_area",
    "sem_phi_area",
    "unsettled",
];
/// The columns added later (both or neither).
const OPTIONAL: [&str; 2] = ["tau_phi", "sem_phi_corr"];
/// The columns added after those (all or none).
const STRESS: [&str; 7] = [
    "thin",
    "mean_sigma_xx",
    "mean_sigma_xy",
    "mean_sigma_yy",
    "mean_pressure",
    "std_pressure",
    "sem_pressure_corr",
];

/// A level's mean stress in the slab.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LevelStress {
    pub xx: f64,
    pub xy: f64,
    pub yy: f64,
    pub pressure: f64,
    pub std_pressure: f64,
    /// The correlation-corrected standard error of the mean pressure.
    pub sem_pressure: f64,
}

/// One row of a levels.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelRow {
    pub level: usize,
    pub gamma: f64,
    pub branch: Branch,
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    pub sem: f64,
    pub mean_area: f64,
    pub std_area: f64,
    pub sem_area: f64,
    pub unsettled: u64,
    /// Integrated autocorrelation time of φ over the averaged taps (absent in run
    /// directories written before it was recorded).
    pub tau: Option<f64>,
    /// The correlation-corrected standard error of the mean φ; `sem` where `tau` is absent.
    pub sem_corr: f64,
    /// Settled averaged taps left out because the pile was too low for φ (0 where absent).
    pub thin: u64,
    /// The level's mean stress (None where absent).
    pub stress: Option<LevelStress>,
}

/// The per-level accumulation of a run's taps: the printed φ and φ_area of each level's
/// averaged, settled taps, and its unsettled count.
#[derive(Clone, Debug)]
pub struct Levels {
    acc: Vec<Acc>,
}

#[derive(Clone, Debug, Default)]
struct Acc {
    phi: Vec<f64>,
    phi_area: Vec<f64>,
    /// σ_xx, σ_xy, σ_yy and the pressure of the same taps.
    sigma: [Vec<f64>; 4],
    unsettled: u64,
    thin: u64,
}

impl Levels {
    pub fn new(schedule: &Schedule) -> Levels {
        Levels {
            acc: vec![Acc::default(); schedule.levels.len()],
        }
    }

    /// Count one written row (only the schedule's averaged taps enter a level).
    pub fn add(&mut self, schedule: &Schedule, row: &TapRow) {
        let (_, within) = schedule.locate(row.tap);
        let Some(acc) = self.acc.get_mut(row.level) else {
            return;
        };
        if !schedule.is_averaged(within) {
            return;
        }
        if !row.settled {
            acc.unsettled += 1;
        } else if row.thin {
            acc.thin += 1;
        } else {
            acc.phi.push(row.phi);
            acc.phi_area.push(row.phi_area);
            // Rows written before σ was recorded (a run resumed across versions) have none.
            if let Some([xx, xy, yy]) = row.sigma {
                for (v, x) in acc.sigma.iter_mut().zip([xx, xy, yy, 0.5 * (xx + yy)]) {
                    v.push(x);
                }
            }
        }
    }

    /// Write levels.csv with the first `completed` levels.
    pub fn write(&self, dir: &Path, schedule: &Schedule, completed: usize) -> Result<(), RunError> {
        let out = self.text(schedule, completed);
        let path = dir.join(LEVELS_FILE);
        write_atomic(&path, out.as_bytes()).map_err(|e| io_failed("cannot write", &path, e))
    }

    /// levels.csv's text with the first `completed` levels.
    pub fn text(&self, schedule: &Schedule, completed: usize) -> String {
        let mut out = format!("{LEVELS_HEADER}\n");
        for (i, acc) in self.acc.iter().enumerate().take(completed) {
            let l = schedule.levels[i];
            let (a, b): (Stats, Stats) = (measure::stats(&acc.phi), measure::stats(&acc.phi_area));
            let [sx, sxy, sy, p] = acc.sigma.each_ref().map(|v| measure::stats(v));
            out.push_str(&format!(
                "{i},{},{},{},{:.10},{:.10},{:.10},{:.10},{:.10},{:.10},{},{:.4},{:.10},{},{:.8},{:.8},{:.8},{:.8},{:.8},{:.8}\n",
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
                a.sem_corr,
                acc.thin,
                sx.mean,
                sxy.mean,
                sy.mean,
                p.mean,
                p.std,
                p.sem_corr
            ));
        }
        out
    }
}

/// The rows of the levels.csv in `dir`.
pub fn read(dir: &Path) -> Result<Vec<LevelRow>, RunError> {
    let path = dir.join(LEVELS_FILE);
    let f = bounded::open_existing(&path, Kind::Levels)?;
    let mut lines = bounded::lines(std::io::BufReader::new(f), Kind::Levels, &path);
    let header = match lines.next() {
        Some(h) => h?,
        None => return Ok(Vec::new()),
    };
    let names: Vec<&str> = header.trim_end().split(',').collect();
    let find = |want: &str| names.iter().position(|n| *n == want);
    let mut req = [0usize; REQUIRED.len()];
    for (slot, want) in req.iter_mut().zip(REQUIRED) {
        *slot = find(want).ok_or_else(|| {
            RunError::Input(format!(
                "{}: the header has no column '{want}' (expected: {LEVELS_HEADER})",
                path.display()
            ))
        })?;
    }
    let opt = match (find(OPTIONAL[0]), find(OPTIONAL[1])) {
        (Some(t), Some(s)) => Some((t, s)),
        _ => None,
    };
    let stress: Option<Vec<usize>> = STRESS.iter().map(|w| find(w)).collect();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let line = line?;
        if line.is_empty() {
            continue;
        }
        let row = parse(&line, &req, opt, stress.as_deref()).ok_or_else(|| {
            RunError::Input(format!("{}: line {} is malformed", path.display(), i + 2))
        })?;
        rows.push(row);
    }
    Ok(rows)
}

fn parse(
    line: &str,
    req: &[usize; 11],
    opt: Option<(usize, usize)>,
    stress: Option<&[usize]>,
) -> Option<LevelRow> {
    let f: Vec<&str> = line.split(',').collect();
    let get = |k: usize| f.get(req[k]).copied();
    let (thin, stress) = match stress {
        Some(at) => {
            let v = |k: usize| f.get(at[k])?.parse::<f64>().ok();
            (
                f.get(at[0])?.parse().ok()?,
                Some(LevelStress {
                    xx: v(1)?,
                    xy: v(2)?,
                    yy: v(3)?,
                    pressure: v(4)?,
                    std_pressure: v(5)?,
                    sem_pressure: v(6)?,
                }),
            )
        }
        None => (0, None),
    };
    let sem: f64 = get(6)?.parse().ok()?;
    let (tau, sem_corr) = match opt {
        Some((t, s)) => (Some(f.get(t)?.parse().ok()?), f.get(s)?.parse().ok()?),
        None => (None, sem),
    };
    Some(LevelRow {
        level: get(0)?.parse().ok()?,
        gamma: get(1)?.parse().ok()?,
        branch: Branch::parse(get(2)?)?,
        n: get(3)?.parse().ok()?,
        mean: get(4)?.parse().ok()?,
        std: get(5)?.parse().ok()?,
        sem,
        mean_area: get(7)?.parse().ok()?,
        std_area: get(8)?.parse().ok()?,
        sem_area: get(9)?.parse().ok()?,
        unsettled: get(10)?.parse().ok()?,
        tau,
        sem_corr,
        thin,
        stress,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir()
            .join(format!("polytap-rundir-levels-{}", std::process::id()))
            .join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const ROW: &str = "0,4.0000,down,6,0.7800000000,0.0100000000,0.0040824829,0.7790000000,0.0110000000,0.0044907312,1,0.9000,0.0054772256,2,10.5,0.25,20.5,15.5,0.5,0.3";

    #[test]
    fn old_files_without_tau_and_reordered_files_read_the_same_levels() {
        let d = scratch("levels");
        std::fs::write(d.join(LEVELS_FILE), format!("{LEVELS_HEADER}\n{ROW}\n")).unwrap();
        let now = read(&d).unwrap();
        assert_eq!(now.len(), 1);
        assert_eq!((now[0].n, now[0].unsettled), (6, 1));
        assert_eq!((now[0].tau, now[0].sem_corr), (Some(0.9), 0.0054772256));
        assert_eq!(now[0].thin, 2);
        assert_eq!(
            now[0].stress.map(|s| (s.yy, s.sem_pressure)),
            Some((20.5, 0.3))
        );
        // Before τ was recorded: 11 columns; the corrected SEM is the plain one.
        let old_header: Vec<&str> = LEVELS_HEADER.split(',').take(11).collect();
        let old_row: Vec<&str> = ROW.split(',').take(11).collect();
        std::fs::write(
            d.join(LEVELS_FILE),
            format!("{}\n{}\n", old_header.join(","), old_row.join(",")),
        )
        .unwrap();
        let old = read(&d).unwrap();
        assert_eq!((old[0].tau, old[0].sem_corr), (None, now[0].sem));
        assert_eq!((old[0].thin, old[0].stress), (0, None));
        assert_eq!(old[0].mean, now[0].mean);
        // Reversed columns.
        let names: Vec<&str> = LEVELS_HEADER.split(',').rev().collect();
        let values: Vec<&str> = ROW.split(',').rev().collect();
        std::fs::write(
            d.join(LEVELS_FILE),
            format!("{}\n{}\n", names.join(","), values.join(",")),
        )
        .unwrap();
        assert_eq!(read(&d).unwrap(), now);
        // A row that does not parse is an error naming its line.
        std::fs::write(
            d.join(LEVELS_FILE),
            format!("{LEVELS_HEADER}\n{ROW}\n1,x\n"),
        )
        .unwrap();
        let e = read(&d).unwrap_err().to_string();
        assert!(e.contains("line 3 is malformed"), "{e}");
    }

    /// The φ guard: a settled tap on a pile too thin for the slab estimator is counted in
    /// `thin` and enters no statistic, so a level of thin taps has n = 0 (and the figures,
    /// which draw levels with n > 0, never show its φ).
    #[test]
    fn thin_taps_are_counted_and_left_out_of_the_statistics() {
        use crate::num::{Fx, Scalar};
        let schedule = Schedule {
            levels: Schedule::explicit(&[Fx::TWO, Fx::ONE]),
            taps_per_level: 3,
            average_last: 3,
        };
        let row = |tap: u64, level: usize, phi: f64, thin: bool, settled: bool| TapRow {
            tap,
            gamma: 2.0,
            branch: Branch::Down,
            level,
            phi,
            phi_area: phi,
            height: if thin { 2.9 } else { 40.0 },
            steps: 100,
            settled,
            hash: String::new(),
            thin,
            sigma: Some([1.0, 0.0, 3.0]),
            line: String::new(),
        };
        let mut levels = Levels::new(&schedule);
        for r in [
            row(1, 0, 0.80, false, true),
            row(2, 0, 1.31, true, true),
            row(3, 0, 0.82, false, false),
            row(4, 1, 1.20, true, true),
            row(5, 1, 0.97, true, true),
            row(6, 1, 1.10, true, true),
        ] {
            levels.add(&schedule, &r);
        }
        let d = scratch("thin");
        levels.write(&d, &schedule, 2).unwrap();
        let got = read(&d).unwrap();
        assert_eq!((got[0].n, got[0].thin, got[0].unsettled), (1, 1, 1));
        assert_eq!(got[0].mean, 0.80, "only the thick, settled tap");
        assert_eq!(got[0].stress.unwrap().pressure, 2.0);
        assert_eq!((got[1].n, got[1].thin), (0, 3));
        assert!(
            got.iter().all(|l| l.mean <= 1.0),
            "no φ above 1 reaches a level"
        );
    }
}
