//! Reports: the paper's figures (`figures.rs`), the claim-by-claim summary (`summary.rs`),
//! pictures of a pile and its force network (`pile.rs`), movies of a tap (`movie.rs`) and the
//! extended XYZ export of stored states (`xyz.rs`),
//! all read from run directories — never from a live world during a run (a movie replays its
//! tap from a stored state). Report code: f64 throughout.
//!
//! Text in PNGs is drawn with DejaVu Sans, bundled in the binary (`assets/fonts/`, Bitstream
//! Vera licence), so figures render the same on a machine with no fonts installed.
#![allow(clippy::float_arithmetic)]

pub mod anneal;
pub mod claims;
pub mod curves;
pub mod ensemble;
pub mod figures;
pub mod fingerprint;
pub mod movie;
pub mod pile;
pub mod spread;
pub mod summary;
pub mod xyz;

use crate::protocol::schedule::Branch;
pub use crate::rundir::levels::LevelRow;
use crate::rundir::taps::{self, TapRow};
use crate::rundir::{self, RunError};
use crate::scene::ValidScene;
use crate::shape::ShapeKind;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the bundled font as "sans-serif" (once per process).
pub fn register_font() {
    REGISTER.call_once(|| {
        use plotters::style::FontStyle;
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            assert!(
                plotters::style::register_font("sans-serif", style, FONT).is_ok(),
                "the bundled font is valid"
            );
        }
    });
}

pub use crate::sweep::Role;

/// One run directory's data.
#[derive(Clone, Debug)]
pub struct RunData {
    pub name: String,
    pub dir: PathBuf,
    pub shape: ShapeKind,
    pub role: Role,
    /// Which of the sweep's independent piles of this run it is (1-based; 1 in a one-pile
    /// sweep). Fine runs count their realizations in `role` instead.
    pub pile: u32,
    /// The run's resolved scene (its schedule says which taps each level averaged).
    pub scene: ValidScene,
    pub levels: Vec<LevelRow>,
    pub taps: Vec<TapRow>,
}

impl RunData {
    /// "triangles", "N = 14", "disks", … as in the paper's captions.
    pub fn label(&self) -> String {
        shape_label(self.shape)
    }
    /// The level of lowest mean φ (φ_min, at Γ_min) among those with an averaged tap; the
    /// first in schedule order on a tie.
    pub fn minimum(&self) -> Option<&LevelRow> {
        self.levels
            .iter()
            .filter(|l| l.n > 0)
            .min_by(|a, b| a.mean.total_cmp(&b.mean))
    }

    /// The φ of the averaged, settled, thick taps of level `level` (the taps its levels.csv
    /// row is computed from), in tap order.
    pub fn level_taps(&self, level: usize) -> Vec<f64> {
        let schedule = self.scene.schedule();
        self.taps
            .iter()
            .filter(|t| t.level == level && t.settled && !t.thin)
            .filter(|t| schedule.is_averaged(schedule.locate(t.tap).1))
            .map(|t| t.phi)
            .collect()
    }

    /// Levels of one branch, in schedule order, with at least one averaged tap.
    pub fn branch(&self, b: Branch) -> Vec<&LevelRow> {
        self.levels
            .iter()
            .filter(|l| l.branch == b && l.n > 0)
            .collect()
    }
}

pub fn shape_label(s: ShapeKind) -> String {
    match s {
        ShapeKind::Disk => "disks".into(),
        ShapeKind::Polygon(3) => "triangles".into(),
        ShapeKind::Polygon(4) => "squares".into(),
        ShapeKind::Polygon(5) => "pentagons".into(),
        ShapeKind::Polygon(6) => "hexagons".into(),
        ShapeKind::Polygon(7) => "heptagons".into(),
        ShapeKind::Polygon(8) => "octagons".into(),
        ShapeKind::Polygon(9) => "nonagons".into(),
        ShapeKind::Polygon(n) => format!("N = {n}"),
    }
}

/// Sides for ordering (disks after every polygon).
pub fn sides_key(s: ShapeKind) -> u32 {
    match s {
        ShapeKind::Polygon(n) => n as u32,
        ShapeKind::Disk => 1000,
    }
}

/// Read one run directory (its scene and levels.csv, and taps.csv — or a committed figure
/// set's taps.csv.gz — for per-tap data) with the role and pile the sweep's manifest gives it.
pub fn load_run(dir: &Path, role: Role, pile: u32) -> Result<RunData, RunError> {
    let scene = rundir::read_scene(dir)?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let levels = rundir::levels::read(dir)?;
    let taps = taps::read_any(dir)?;
    Ok(RunData {
        name,
        dir: dir.to_path_buf(),
        shape: scene.shape_kind(),
        role,
        pile,
        scene,
        levels,
        taps,
    })
}

/// What makes a set of runs unfit to decide the paper's claims: `figures` and `collect` refuse
/// such a set; `figures --partial` draws it as a draft with every problem printed on it.
#[derive(Clone, Debug, PartialEq)]
pub enum RunProblem {
    /// Its taps.csv does not hold exactly the taps 1..=total of its schedule.
    Unfinished {
        name: String,
        done: usize,
        total: u64,
    },
    /// The same configuration (scene) as an earlier run: one pile counted twice.
    Duplicate { name: String, of: String },
    /// Its run.json cannot be read (the run may resume; it is not known finished).
    RunJsonUnreadable { name: String, why: String },
    /// A run the plan lists with no run directory.
    MissingFromPlan { name: String },
}

impl std::fmt::Display for RunProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunProblem::Unfinished { name, done, total } => {
                write!(f, "{name} is unfinished ({done} of {total} taps)")
            }
            RunProblem::Duplicate { name, of } => {
                write!(f, "{name} is the same scene as {of} (a pile counted twice)")
            }
            RunProblem::RunJsonUnreadable { name, why } => {
                write!(
                    f,
                    "{name}: run.json is unreadable ({})",
                    crate::scene::clip(why)
                )
            }
            RunProblem::MissingFromPlan { name } => {
                write!(f, "{name} is in the sweep's plan but has no run directory")
            }
        }
    }
}

/// The runs under `from` and what is wrong with them as a set (see [`load_runs_checked`]).
pub struct Loaded {
    pub runs: Vec<RunData>,
    pub problems: Vec<RunProblem>,
    /// Run directories the sweep's plan does not list (left over from another plan, or copied
    /// in): left out of the set, not a problem of it.
    pub not_in_plan: Vec<String>,
}

/// The problems as one line: the first three, then "and K more".
pub fn problems_line(problems: &[RunProblem]) -> String {
    let mut s: Vec<String> = problems.iter().take(3).map(|p| p.to_string()).collect();
    if problems.len() > 3 {
        s.push(format!("and {} more", problems.len() - 3));
    }
    s.join("; ")
}

/// [`load_runs_checked`], refusing a set with any [`RunProblem`] (an input error naming the
/// first three).
pub fn load_runs(from: &Path) -> Result<Vec<RunData>, RunError> {
    let l = load_runs_checked(from)?;
    note_not_in_plan(from, &l.not_in_plan);
    if l.problems.is_empty() {
        Ok(l.runs)
    } else {
        Err(RunError::Input(format!(
            "{}: not a finished set of runs: {} (figures are drawn from finished runs only; `polytap figures --partial` draws a marked draft)",
            from.display(),
            problems_line(&l.problems)
        )))
    }
}

/// One `note:` line on stderr for the run directories left out as not in the plan.
pub fn note_not_in_plan(from: &Path, names: &[String]) {
    if !names.is_empty() {
        warn!(
            "note: {} not in {}'s plan (sweep.json), left out: {}",
            if names.len() == 1 {
                "a run directory is"
            } else {
                "run directories are"
            },
            from.display(),
            names.join(", ")
        );
    }
}

/// The run directories under `from`: `from/runs/*` if it exists (a `reproduce` output), else
/// the subdirectories of `from` that hold a run, else `from` itself if it is one. Sorted by
/// name. With a plan (`from/sweep.json`) only its runs are loaded (the others are listed in
/// `not_in_plan`). Each run is checked: finished (taps 1..=total), not a duplicate (equal
/// config hash), run.json readable where there is one; what fails is listed in `problems`,
/// the run kept (a duplicate is left out).
pub fn load_runs_checked(from: &Path) -> Result<Loaded, RunError> {
    let base = if from.join("runs").is_dir() {
        from.join("runs")
    } else {
        from.to_path_buf()
    };
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&base)
        .map_err(|e| RunError::Input(format!("cannot read {}: {e}", base.display())))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.join(rundir::SCENE_FILE).exists())
        .collect();
    if dirs.is_empty() && base.join(rundir::SCENE_FILE).exists() {
        dirs.push(base.clone());
    }
    dirs.sort();
    if dirs.is_empty() {
        return Err(RunError::Input(format!(
            "no run directories in {} (expected runs/*/scene.toml)",
            from.display()
        )));
    }
    // Roles from the sweep's manifest (`from/sweep.json`). A directory of run directories
    // without one (assembled by hand) falls back to the naming `reproduce` uses:
    // `<shape>-fine-<k>` is fine realization k, anything else a coarse run.
    // Piles likewise: the manifest's, else `<run>-p<k>` is pile k.
    let manifest = crate::sweep::Manifest::read(from).map_err(RunError::Input)?;
    let roles = manifest.as_ref().map(|m| m.roles());
    let piles = manifest.as_ref().map(|m| m.piles());
    let name_of = |d: &Path| {
        d.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut problems = Vec::new();
    let mut not_in_plan = Vec::new();
    if let Some(r) = &roles {
        for name in r.keys() {
            if !dirs.iter().any(|d| name_of(d) == *name) {
                problems.push(RunProblem::MissingFromPlan { name: name.clone() });
            }
        }
        dirs.retain(|d| {
            let name = name_of(d);
            let planned = r.contains_key(&name);
            if !planned {
                not_in_plan.push(name);
            }
            planned
        });
    }
    let mut runs: Vec<RunData> = Vec::new();
    let mut seen: Vec<(String, String)> = Vec::new();
    for d in &dirs {
        let name = name_of(d);
        let role = match &roles {
            Some(r) => r.get(&name).copied().unwrap_or(Role::Coarse),
            None => match name.rsplit_once("-fine-").and_then(|(_, k)| k.parse().ok()) {
                Some(k) => Role::Fine(k),
                None => Role::Coarse,
            },
        };
        let pile = match &piles {
            Some(p) => p.get(&name).copied().unwrap_or(1),
            None => name
                .rsplit_once("-p")
                .and_then(|(_, k)| k.parse().ok())
                .unwrap_or(1),
        };
        let run = load_run(d, role, pile)?;
        let hash = rundir::config_hash(&run.scene);
        if let Some((of, _)) = seen.iter().find(|(_, h)| *h == hash) {
            problems.push(RunProblem::Duplicate {
                name,
                of: of.clone(),
            });
            continue;
        }
        seen.push((name.clone(), hash));
        let total = run.scene.schedule().total_taps();
        let complete =
            run.taps.len() as u64 == total && run.taps.iter().zip(1u64..).all(|(t, k)| t.tap == k);
        if !complete {
            problems.push(RunProblem::Unfinished {
                name: name.clone(),
                done: run.taps.len(),
                total,
            });
        }
        let rj = d.join(rundir::RUN_FILE);
        if rj.exists() {
            let why = match std::fs::read_to_string(&rj) {
                Ok(t) => serde_json::from_str::<serde_json::Value>(&t)
                    .err()
                    .map(|e| e.to_string()),
                Err(e) => Some(e.to_string()),
            };
            if let Some(why) = why {
                problems.push(RunProblem::RunJsonUnreadable { name, why });
            }
        }
        runs.push(run);
    }
    Ok(Loaded {
        runs,
        problems,
        not_in_plan,
    })
}
