//! Contract: the state hashes do not depend on how polytap was built — debug (unoptimised,
//! debug assertions and overflow checks on), `checked`, `release`, and `release` with
//! `RUSTFLAGS="-C target-cpu=native"` all replay the goldens to the same committed hashes.
//! Integer arithmetic has no dependence on optimisation level or target features, and the
//! f64 code paths of the fixed-point scalar (none in the step) are not used.
//!
//! How it is run: `.ci/run` runs this file in a debug build (`cargo test --test
//! build_independence`) and in a `release` build with `-C target-cpu=native`, and the whole
//! golden suite (`tests/golden_taps.rs`) in the `checked` profile and in the native release
//! build. This file replays `golden/build_probe`, a scene small enough for an unoptimised
//! build, and prints the build it ran in.

use polytap::golden::{self, GoldenOutcome};
use std::path::Path;

#[test]
fn the_build_probe_golden_matches_in_this_build() {
    println!(
        "build: profile {}, debug assertions {}, avx2 {}, fma {}",
        env!("POLYTAP_BUILD_PROFILE_TEST"),
        cfg!(debug_assertions),
        cfg!(target_feature = "avx2"),
        cfg!(target_feature = "fma")
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("build_probe");
    match golden::check_one("build_probe", &dir.join("build_probe.toml"), &work, false).unwrap() {
        GoldenOutcome::Checked(c) => assert!(c.matches(), "{c}"),
        GoldenOutcome::Blessed { .. } => unreachable!(),
    }
}
