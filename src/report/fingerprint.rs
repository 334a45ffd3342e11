//! What ties a figure set to the engine and the plan that made it.
//!
//! - **The engine**: a digest of the golden hashes files (`golden/*.hashes`, embedded here).
//!   Any change of the engine that moves a trajectory must re-bless the goldens (the golden
//!   test fails otherwise), so two engines with the same digest tap the golden scenes to the
//!   same states, and a digest that moved means the engine moved. `reproduce` and `slurm`
//!   record the digest of the binary that runs in `sweep.json`; the summary shows it; the
//!   test `tests/figure_sets.rs` fails when a committed figure set's digest is not the
//!   engine's of today (the figures were not regenerated after the engine moved).
//! - **The plan**: a digest of every run's name and config hash (its resolved scene), which
//!   the same test holds against what the preset plans today.

use super::RunData;
use crate::state::hash::StateHash;

/// The golden hashes files, by name (a test holds the list equal to `golden/`).
pub const GOLDENS: [(&str, &str); 9] = [
    (
        "build_probe",
        include_str!("../../golden/build_probe.hashes"),
    ),
    ("disks", include_str!("../../golden/disks.hashes")),
    ("pentagons", include_str!("../../golden/pentagons.hashes")),
    (
        "pentagons_f64",
        include_str!("../../golden/pentagons_f64.hashes"),
    ),
    (
        "pentagons_soft",
        include_str!("../../golden/pentagons_soft.hashes"),
    ),
    (
        "pentagons_soft_f64",
        include_str!("../../golden/pentagons_soft_f64.hashes"),
    ),
    (
        "squares_down_up",
        include_str!("../../golden/squares_down_up.hashes"),
    ),
    (
        "tetrakaidecagons",
        include_str!("../../golden/tetrakaidecagons.hashes"),
    ),
    ("triangles", include_str!("../../golden/triangles.hashes")),
];

/// The engine's fingerprint: BLAKE3 (32 hex digits) of the golden files, each as its name, a
/// newline, its text, in name order.
pub fn engine() -> String {
    let mut text = String::new();
    for (name, body) in GOLDENS {
        text.push_str(name);
        text.push('\n');
        text.push_str(body);
    }
    StateHash::of(text.as_bytes()).to_string()
}

/// The plan's fingerprint of a set of runs: BLAKE3 of "name config-hash" per run, in name
/// order.
pub fn plan(runs: &[RunData]) -> String {
    let mut lines: Vec<String> = runs
        .iter()
        .map(|r| format!("{} {}", r.name, crate::rundir::config_hash(&r.scene)))
        .collect();
    lines.sort();
    StateHash::of(lines.join("\n").as_bytes()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_golden_file_is_in_the_fingerprint() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.strip_suffix(".hashes").map(str::to_string)
            })
            .collect();
        on_disk.sort();
        let listed: Vec<String> = GOLDENS.iter().map(|g| g.0.to_string()).collect();
        assert_eq!(
            listed, on_disk,
            "list every golden/*.hashes in report/fingerprint.rs"
        );
        for (name, body) in GOLDENS {
            assert_eq!(
                std::fs::read_to_string(dir.join(format!("{name}.hashes"))).unwrap(),
                body
            );
        }
        assert_eq!(engine().len(), 32);
    }
}
