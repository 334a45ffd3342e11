//! Contract: the vector paths change no bit. Every golden scene in `golden/` replays to its
//! committed per-tap state hashes (the BLAKE3 of the whole state's bytes after every tap) on
//! every vector path this processor runs — the scalar lane-by-lane path (vector paths forced
//! off), SSE2 and AVX2 — and each replay is shown to have run its batched passes on the path
//! it forced (`simd::dispatched`), so a dispatcher that ignored the switch would fail here.
//! The process's own path (unless `POLYTAP_SIMD` says otherwise: the scalar path in the
//! `checked` profile, the best the processor runs in release; `Path::default_for_build`) is
//! replayed by `tests/golden_taps.rs`, which checks that its passes ran on it; CI runs the two
//! suites together, so this one replays the others only.
//!
//! CI runs this in the `checked` profile, where every vector operation also recomputes its
//! lanes with the scalar operation and asserts the bits (`num/simd/mod.rs`): SSE2 and AVX2
//! here; and again in `release` with `-C target-cpu=native`: the scalar path and SSE2 here. The per-operation tests (≥ 10⁶ inputs each, the
//! extremes and wrapping included) are in `src/num/simd/tests.rs`. To run one path for a whole
//! process elsewhere: `POLYTAP_SIMD=scalar|sse2|avx2 polytap golden --check`.

use polytap::golden::{self, GoldenOutcome};
use polytap::num::simd::{self, Path};
use std::path::{Path as FsPath, PathBuf};

fn golden_dir() -> PathBuf {
    FsPath::new(env!("CARGO_MANIFEST_DIR")).join("golden")
}

fn replay_on(name: &str, path: Path) {
    if !path.available() {
        eprintln!(
            "{name}: this processor cannot run the {} path; not checked",
            path.name()
        );
        return;
    }
    let scene = golden_dir().join(format!("{name}.toml"));
    let work = FsPath::new(env!("CARGO_TARGET_TMPDIR"))
        .join("vector-paths")
        .join(format!("{name}-{}", path.name()));
    let before = simd::dispatched(path);
    let (outcome, used) = simd::with_path(path, || {
        golden::check_one(name, &scene, &work, false).unwrap_or_else(|e| panic!("{e}"))
    });
    assert_eq!(used, path);
    match outcome {
        GoldenOutcome::Checked(c) => assert!(c.matches(), "{} path: {c}", path.name()),
        GoldenOutcome::Blessed { .. } => unreachable!("never blesses"),
    }
    let ran = simd::dispatched(path) - before;
    assert!(
        ran > 1000,
        "{name}: only {ran} passes ran on the {} path",
        path.name()
    );
}

fn every_path(name: &str) {
    let own = simd::active();
    for path in Path::ALL {
        if path == own {
            eprintln!(
                "{name}: the process's {} path is replayed by tests/golden_taps.rs",
                path.name()
            );
            continue;
        }
        replay_on(name, path);
    }
}

#[test]
fn build_probe_on_every_path() {
    every_path("build_probe");
}
#[test]
fn disks_on_every_path() {
    every_path("disks");
}
#[test]
fn pentagons_on_every_path() {
    every_path("pentagons");
}
#[test]
fn pentagons_f64_on_every_path() {
    every_path("pentagons_f64");
}
#[test]
fn pentagons_soft_on_every_path() {
    every_path("pentagons_soft");
}
#[test]
fn pentagons_soft_f64_on_every_path() {
    every_path("pentagons_soft_f64");
}
#[test]
fn squares_down_up_on_every_path() {
    every_path("squares_down_up");
}
#[test]
fn tetrakaidecagons_on_every_path() {
    every_path("tetrakaidecagons");
}
#[test]
fn triangles_on_every_path() {
    every_path("triangles");
}

#[test]
fn every_golden_scene_is_replayed_on_every_path() {
    let names: Vec<String> = golden::scenes_in(&golden_dir())
        .unwrap()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    let here = include_str!("vector_paths.rs");
    for n in &names {
        assert!(
            here.contains(&format!("every_path(\"{n}\")")),
            "add a test replaying {n} on every path"
        );
    }
}

/// The switch itself: a forced path is the one the passes run on, a path the processor lacks
/// falls back to one it has, and the environment's values are checked.
#[test]
fn the_path_switch_means_what_it_says() {
    for p in Path::ALL {
        let (inner, used) = simd::with_path(p, simd::active);
        assert_eq!(inner, used);
        assert!(used <= p && used.available());
    }
    assert_eq!(Path::parse("avx2"), Some(Some(Path::Avx2)));
    assert_eq!(Path::parse("auto"), Some(None));
    assert_eq!(Path::parse("AVX2"), None);
    assert_eq!(Path::Scalar.or_below(), Path::Scalar);
}

/// A value of `POLYTAP_SIMD` that names no path is a mistake in the input: exit 2, one line
/// naming the value and what is allowed.
#[test]
fn an_unknown_vector_path_is_refused() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_polytap"))
        .args(["scene", "show", "tiny"])
        .env("POLYTAP_SIMD", "avx512")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("\"avx512\"") && err.contains("\"scalar\""),
        "{err}"
    );
}
