//! Contract: every golden scene in `golden/` replays — through `polytap run`'s engine path,
//! with a checkpoint/resume boundary at its middle tap — to exactly the committed per-tap
//! state hashes and φ values. A replay that differs fails at the first differing tap, printing
//! the tap, the expected and actual hash and φ, and how many later taps differ.
//!
//! Build independence: CI runs this suite in the `checked` profile (optimised, debug
//! assertions on) and again in `release` with `RUSTFLAGS="-C target-cpu=native"`; both must
//! match the same files (see `tests/build_independence.rs` for the debug build). Each replay
//! runs its batched passes on the process's vector path (`POLYTAP_SIMD`, else the build's
//! default: the scalar path in the `checked` profile, the best the processor runs in release)
//! and checks that it did; `tests/vector_paths.rs`, run beside this suite in
//! both CI builds, replays every golden on the other paths.
//!
//! Blessing is explicit: `POLYTAP_BLESS=1 cargo test --profile checked --test golden_taps`
//! (or `polytap golden --bless`) rewrites the `.hashes` files and prints which φ values moved;
//! the commit message must say which moved, by how much, and why that is right.
//! `pentagons_f64` and `pentagons_soft_f64` are f64 and same-platform only; `pentagons_soft`
//! and `pentagons_soft_f64` step with the soft-step solver (`src/soft.rs`).

use polytap::golden::{self, GoldenFile, GoldenOutcome};
use polytap::num::simd;
use polytap::scene::Scene;
use std::path::{Path, PathBuf};

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("golden")
}

fn work(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("golden")
        .join(name)
}

fn check(name: &str) {
    let bless = std::env::var("POLYTAP_BLESS").is_ok_and(|v| v == "1");
    let scene = golden_dir().join(format!("{name}.toml"));
    // The process's path, which tests/vector_paths.rs leaves to this suite.
    let path = simd::active();
    let before = simd::dispatched(path);
    match golden::check_one(name, &scene, &work(name), bless).unwrap_or_else(|e| panic!("{e}")) {
        GoldenOutcome::Checked(c) => assert!(c.matches(), "{} path: {c}", path.name()),
        GoldenOutcome::Blessed { name, moved, .. } => {
            println!("{}", golden::moved_table(&name, &moved))
        }
    }
    let ran = simd::dispatched(path) - before;
    assert!(
        ran > 1000,
        "{name}: only {ran} passes ran on the process's {} path",
        path.name()
    );
}

const GOLDENS: [&str; 9] = [
    "build_probe",
    "disks",
    "pentagons",
    "pentagons_f64",
    "pentagons_soft",
    "pentagons_soft_f64",
    "squares_down_up",
    "tetrakaidecagons",
    "triangles",
];

#[test]
fn golden_build_probe() {
    check("build_probe");
}
#[test]
fn golden_disks() {
    check("disks");
}
#[test]
fn golden_pentagons() {
    check("pentagons");
}
#[test]
fn golden_pentagons_f64() {
    check("pentagons_f64");
}
#[test]
fn golden_pentagons_soft() {
    check("pentagons_soft");
}
#[test]
fn golden_pentagons_soft_f64() {
    check("pentagons_soft_f64");
}
#[test]
fn golden_squares_down_up() {
    check("squares_down_up");
}
#[test]
fn golden_tetrakaidecagons() {
    check("tetrakaidecagons");
}
#[test]
fn golden_triangles() {
    check("triangles");
}

#[test]
fn every_golden_scene_has_a_test() {
    let names: Vec<String> = golden::scenes_in(&golden_dir())
        .unwrap()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(names, GOLDENS, "add a #[test] for each golden scene");
}

/// The harness is not blind: changing one engine constant by one ulp — the linear slop,
/// 0.005 → 0.005 + 2⁻³² — through the scene (not by editing the engine) makes the comparison
/// fail with the first-divergence message.
#[test]
fn a_one_ulp_change_of_the_linear_slop_is_caught_at_the_first_differing_tap() {
    let path = golden_dir().join("pentagons.toml");
    let mut scene = Scene::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let before = polytap::num::Fx::from_num(scene.solver.linear_slop);
    scene.solver.linear_slop += 2f64.powi(-32);
    let after = polytap::num::Fx::from_num(scene.solver.linear_slop);
    assert_eq!(
        after.to_bits() - before.to_bits(),
        1,
        "exactly one Q32.32 ulp"
    );
    let golden =
        GoldenFile::parse(&std::fs::read_to_string(path.with_extension("hashes")).unwrap())
            .unwrap();
    let scene = scene.check().unwrap();
    let actual = golden::replay(&scene, &work("pentagons-slop-ulp")).unwrap();
    // Compare taps only: the fingerprint differs too (the scene changed), and that is reported,
    // but the point is the tap-level divergence.
    let c = golden::compare(
        "pentagons (slop + 1 ulp)",
        &golden,
        &golden.fingerprint,
        &actual,
    );
    let msg = c.to_string();
    println!("{msg}");
    assert!(!c.matches(), "a one-ulp change must be detected");
    assert!(msg.contains("first divergence at tap "), "{msg}");
    assert!(
        msg.contains("expected Γ") && msg.contains("actual   Γ"),
        "{msg}"
    );
    assert!(
        msg.matches("hash ").count() >= 2 && msg.matches("φ ").count() >= 2,
        "{msg}"
    );
    assert!(msg.contains("later taps differ"), "{msg}");
}
