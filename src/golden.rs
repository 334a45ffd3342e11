//! Golden files: record, compare and bless the per-tap state hashes of small scenes, so any
//! engine change that moves a φ(Γ) curve is caught at the first tap it changes.
//!
//! `golden/<name>.toml` is a scene; `golden/<name>.hashes` lists, after a header line with the
//! golden format version and the determinism fingerprint, one line per tap:
//! `tap Γ φ hash`. A replay runs the scene through the same engine path as `polytap run`
//! (in a scratch run directory), stopping at the middle tap and resuming from the checkpoint,
//! so every golden also proves that a checkpoint boundary changes nothing.
//!
//! Blessing is explicit (`polytap golden --bless`, or `POLYTAP_BLESS=1` for the test): it
//! rewrites the `.hashes` files and reports which φ values moved and by how much.
#![allow(clippy::float_arithmetic)]

use crate::num::ScalarKind;
use crate::run::{self, RunEnd, RunOptions};
use crate::scene::{Scene, ValidScene};
use core::fmt;
use std::path::{Path, PathBuf};

pub const GOLDEN_FORMAT: u32 = 1;

/// One tap of a golden file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GoldenTap {
    pub tap: u64,
    pub gamma: String,
    pub phi: String,
    pub hash: String,
}

/// A parsed `.hashes` file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GoldenFile {
    pub fingerprint: String,
    pub taps: Vec<GoldenTap>,
}

/// The fingerprint a golden file records: what must match for its hashes to be comparable.
/// (Not the crate version: a release that changes no number keeps its goldens.)
pub fn fingerprint(scene: &ValidScene) -> String {
    let q = match scene.scalar_kind() {
        ScalarKind::Fixed => "Q32.32",
        ScalarKind::F64 => "f64 (same platform only)",
    };
    format!(
        "polytap golden v{GOLDEN_FORMAT}; state encoding v{}; {q}; config {}",
        crate::state::hash::STATE_ENCODING_VERSION,
        crate::rundir::config_hash(scene)
    )
}

impl GoldenFile {
    pub fn parse(text: &str) -> Result<GoldenFile, String> {
        let mut lines = text.lines();
        let header = lines.next().ok_or("empty golden file")?;
        let fingerprint = header
            .strip_prefix("# ")
            .ok_or("the first line must be '# <fingerprint>'")?
            .to_string();
        let mut taps = Vec::new();
        for (i, l) in lines.enumerate() {
            if l.starts_with('#') || l.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() != 4 {
                return Err(format!(
                    "line {}: expected 'tap Γ φ hash', got {l:?}",
                    i + 2
                ));
            }
            let tap = f[0]
                .parse()
                .map_err(|_| format!("line {}: bad tap number {:?}", i + 2, f[0]))?;
            taps.push(GoldenTap {
                tap,
                gamma: f[1].into(),
                phi: f[2].into(),
                hash: f[3].into(),
            });
        }
        Ok(GoldenFile { fingerprint, taps })
    }

    pub fn render(&self) -> String {
        let mut s = format!("# {}\n# tap gamma phi hash\n", self.fingerprint);
        for t in &self.taps {
            s.push_str(&format!("{} {} {} {}\n", t.tap, t.gamma, t.phi, t.hash));
        }
        s
    }
}

/// Replay a scene through `polytap run`'s engine path in `work`, with a checkpoint/resume
/// boundary at the middle tap, and return its taps.
pub fn replay(scene: &ValidScene, work: &Path) -> Result<Vec<GoldenTap>, String> {
    let total = scene.schedule().total_taps();
    let opts = RunOptions {
        force: true,
        quiet: true,
        stop_after: Some(total / 2),
        ..Default::default()
    };
    match run::start(scene, work, &opts).map_err(|e| e.to_string())? {
        RunEnd::Interrupted => {}
        other => {
            return Err(format!(
                "expected a pause at tap {}, got {other:?}",
                total / 2
            ));
        }
    }
    let opts = RunOptions {
        quiet: true,
        ..Default::default()
    };
    match run::resume(work, &opts).map_err(|e| e.to_string())? {
        RunEnd::Finished => {}
        other => return Err(format!("the resumed replay ended with {other:?}")),
    }
    let rows = crate::rundir::taps::read(work).map_err(|e| e.to_string())?;
    Ok(rows
        .into_iter()
        .map(|r| GoldenTap {
            tap: r.tap,
            gamma: format!("{:.4}", r.gamma),
            phi: format!("{:.10}", r.phi),
            hash: r.hash,
        })
        .collect())
}

/// The result of comparing a replay with a golden file.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    pub name: String,
    pub fingerprint_expected: String,
    pub fingerprint_actual: String,
    /// The first tap whose hash (or φ, or Γ) differs: (expected, actual).
    pub first: Option<(Option<GoldenTap>, Option<GoldenTap>)>,
    /// How many taps after the first differ.
    pub later_differing: usize,
    pub taps: usize,
}

impl Comparison {
    pub fn matches(&self) -> bool {
        self.first.is_none() && self.fingerprint_expected == self.fingerprint_actual
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.matches() {
            return write!(f, "golden {}: {} taps match", self.name, self.taps);
        }
        if self.fingerprint_expected != self.fingerprint_actual {
            writeln!(
                f,
                "golden {}: fingerprint differs — expected '{}', got '{}' (the scene file or the state encoding changed)",
                self.name, self.fingerprint_expected, self.fingerprint_actual
            )?;
        }
        if let Some((e, a)) = &self.first {
            let show = |t: &Option<GoldenTap>| match t {
                Some(t) => format!("Γ {} φ {} hash {}", t.gamma, t.phi, t.hash),
                None => "(no such tap)".into(),
            };
            let tap = e.as_ref().or(a.as_ref()).map_or(0, |t| t.tap);
            write!(
                f,
                "golden {}: first divergence at tap {tap}\n  expected {}\n  actual   {}\n  {} of the {} later taps differ too",
                self.name,
                show(e),
                show(a),
                self.later_differing,
                self.taps.saturating_sub(tap as usize)
            )?;
        }
        Ok(())
    }
}

/// Compare a replay with a golden file, tap by tap.
pub fn compare(
    name: &str,
    golden: &GoldenFile,
    fingerprint_actual: &str,
    actual: &[GoldenTap],
) -> Comparison {
    let n = golden.taps.len().max(actual.len());
    let mut first = None;
    let mut later = 0;
    for i in 0..n {
        let (e, a) = (golden.taps.get(i), actual.get(i));
        if e != a {
            if first.is_none() {
                first = Some((e.cloned(), a.cloned()));
            } else {
                later += 1;
            }
        }
    }
    Comparison {
        name: name.into(),
        fingerprint_expected: golden.fingerprint.clone(),
        fingerprint_actual: fingerprint_actual.into(),
        first,
        later_differing: later,
        taps: n,
    }
}

/// The golden scenes in a directory, sorted by name: (name, scene file).
pub fn scenes_in(dir: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read golden directory {}: {e}", dir.display()))?;
    let mut out: Vec<(String, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), p))
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(format!("no golden scenes (*.toml) in {}", dir.display()));
    }
    Ok(out)
}

/// Check (or bless) one golden scene. `work` is a scratch directory for the replay.
pub fn check_one(
    name: &str,
    scene_path: &Path,
    work: &Path,
    bless: bool,
) -> Result<GoldenOutcome, String> {
    let text = crate::bounded::read_string(scene_path, crate::bounded::Kind::Scene)
        .map_err(|e| e.to_string())?
        .ok_or_else(|| format!("cannot read {}: not found", scene_path.display()))?;
    let scene = Scene::from_toml(&text).map_err(|e| format!("{}: {e}", scene_path.display()))?;
    let actual = replay(&scene, work)?;
    let fp = fingerprint(&scene);
    let hashes_path = scene_path.with_extension("hashes");
    let existing = match crate::bounded::read_string(&hashes_path, crate::bounded::Kind::Hashes)
        .map_err(|e| e.to_string())?
        .ok_or(())
    {
        Ok(t) => {
            Some(GoldenFile::parse(&t).map_err(|e| format!("{}: {e}", hashes_path.display()))?)
        }
        Err(_) => None,
    };
    if bless {
        let moved = existing
            .as_ref()
            .map(|g| moved_phi(g, &actual))
            .unwrap_or_default();
        let file = GoldenFile {
            fingerprint: fp,
            taps: actual,
        };
        crate::outpath::file_target(&hashes_path, "golden --bless")
            .and_then(|t| crate::outpath::write_atomic(&t, file.render().as_bytes()))
            .map_err(|e| e.to_string())?;
        return Ok(GoldenOutcome::Blessed {
            name: name.into(),
            moved,
            new: existing.is_none(),
        });
    }
    let Some(golden) = existing else {
        return Err(format!(
            "{} is missing; create it with: polytap golden --bless",
            hashes_path.display()
        ));
    };
    Ok(GoldenOutcome::Checked(compare(name, &golden, &fp, &actual)))
}

/// A φ value that moved under blessing: (tap, Γ, old φ, new φ).
pub type Moved = (u64, String, String, String);

fn moved_phi(old: &GoldenFile, new: &[GoldenTap]) -> Vec<Moved> {
    old.taps
        .iter()
        .zip(new)
        .filter(|(o, n)| o.phi != n.phi)
        .map(|(o, n)| (o.tap, o.gamma.clone(), o.phi.clone(), n.phi.clone()))
        .collect()
}

#[derive(Clone, Debug)]
pub enum GoldenOutcome {
    Checked(Comparison),
    Blessed {
        name: String,
        moved: Vec<Moved>,
        new: bool,
    },
}

/// The table of moved φ values printed when blessing.
pub fn moved_table(name: &str, moved: &[Moved]) -> String {
    if moved.is_empty() {
        return format!("golden {name}: no φ value moved");
    }
    let mut s = format!(
        "golden {name}: {} φ values moved\n  tap      Γ        old φ          new φ            Δφ\n",
        moved.len()
    );
    for (tap, g, o, n) in moved {
        let d = n.parse::<f64>().unwrap_or(f64::NAN) - o.parse::<f64>().unwrap_or(f64::NAN);
        s.push_str(&format!("  {tap:>4} {g:>8} {o:>14} {n:>14} {d:>+14.10}\n"));
    }
    s
}
