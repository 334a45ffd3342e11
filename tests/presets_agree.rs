//! Contract: the paper's parameters have one value wherever they are written down. The
//! scene file's defaults (what a key left out of a file means), the embedded `paper` preset,
//! and `WorldConfig::paper` (what benchmarks and in-code scenes use) give the same world; the
//! `quick` and `tiny` presets are the paper's physics on other schedules; every committed
//! scene file parses, validates and re-serialises to itself (the presets' sweep plans,
//! `scenes/*.sweep.toml`, are tested in `reproduce.rs`).
#![allow(clippy::float_arithmetic)]

use polytap::config::WorldConfig;
use polytap::num::{Fx, Scalar};
use polytap::scene::{Scene, preset_text};
use std::path::Path;

/// The paper preset with every key that has a default removed: what a scene file that gives
/// only the required keys means.
fn paper_required_keys_only() -> (toml::Table, Vec<String>) {
    let mut table: toml::Table = toml::from_str(preset_text("paper").unwrap()).unwrap();
    let mut removed = Vec::new();
    let sections: Vec<String> = table.keys().cloned().collect();
    for section in sections {
        // A top-level key with a default (e.g. `scalar`, whole optional sections).
        let mut trial = table.clone();
        trial.remove(&section);
        if Scene::from_toml(&toml::to_string(&trial).unwrap()).is_ok() {
            table = trial;
            removed.push(section);
            continue;
        }
        let Some(toml::Value::Table(inner)) = table.get(&section).cloned() else {
            continue;
        };
        for key in inner.keys() {
            let mut trial = table.clone();
            if let Some(toml::Value::Table(t)) = trial.get_mut(&section) {
                t.remove(key);
            }
            if Scene::from_toml(&toml::to_string(&trial).unwrap()).is_ok() {
                table = trial;
                removed.push(format!("{section}.{key}"));
            }
        }
    }
    (table, removed)
}

#[test]
fn a_scene_file_without_its_optional_keys_is_the_paper_preset() {
    let paper = Scene::preset("paper").unwrap();
    let (minimal, removed) = paper_required_keys_only();
    println!("keys with a default: {}", removed.join(", "));
    // The defaults must cover the physics: if these are required, the test says nothing.
    for key in [
        "solver",
        "materials",
        "rest",
        "gravity",
        "particles.radius",
        "box.wall_skin",
    ] {
        assert!(
            removed.iter().any(|r| r == key),
            "{key} has no default (removed: {removed:?})"
        );
    }
    let minimal = Scene::from_toml(&toml::to_string(&minimal).unwrap()).unwrap();
    assert_eq!(
        minimal.to_toml(),
        paper.to_toml(),
        "a default differs from the paper preset"
    );
}

fn assert_paper_config<S: Scalar>() {
    let paper = Scene::preset("paper").unwrap();
    let max_gamma = S::from_f64(paper.schedule().max_gamma().to_f64());
    assert_eq!(
        paper.world_config::<S>(),
        WorldConfig::<S>::paper(max_gamma),
        "WorldConfig::paper ({}) differs from the paper preset",
        S::NAME
    );
}

#[test]
fn world_config_paper_is_the_paper_preset_in_both_scalars() {
    assert_paper_config::<Fx>();
    assert_paper_config::<f64>();
}

#[test]
fn quick_and_tiny_are_the_paper_physics_on_other_schedules() {
    let paper = Scene::preset("paper").unwrap();
    for name in ["quick", "tiny"] {
        let s = Scene::preset(name).unwrap();
        let (mut a, b) = (s.into_scene(), paper.clone());
        // What a preset is for: its schedule, its size and its seed.
        a.protocol = b.protocol.clone();
        a.preparation = b.preparation.clone();
        a.particles.count = b.particles.count;
        a.particles.shape = b.particles.shape;
        // tiny's box is narrower, so that its 30 particles make a pile thick enough for φ.
        a.container.width = b.container.width;
        assert_eq!(
            a.to_toml(),
            b.to_toml(),
            "{name}: physics differ from paper"
        );
    }
}

#[test]
fn every_committed_scene_file_parses_validates_and_round_trips() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["scenes", "golden"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            // Scene files; `*.sweep.toml` are the presets' sweep plans (reproduce.rs tests them).
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name.ends_with(".toml") && !name.ends_with(".sweep.toml") {
                files.push(p);
            }
        }
    }
    for e in std::fs::read_dir(root.join("tests/data")).unwrap() {
        let p = e.unwrap().path().join("scene.toml");
        if p.exists() {
            files.push(p);
        }
    }
    files.sort();
    assert!(files.len() >= 12, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let s = Scene::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let again = Scene::from_toml(&s.to_toml()).unwrap();
        assert_eq!(again, s, "{}: to_toml does not round-trip", f.display());
    }
}
