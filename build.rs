//! Build metadata for run.json: the git commit (if built from a git checkout) and the cargo
//! profile. Nothing here affects the engine.
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=POLYTAP_GIT_COMMIT={commit}");
    let profile = std::env::var("PROFILE").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=POLYTAP_BUILD_PROFILE={profile}");
    // The same, for integration tests (which cannot read the library's env! values).
    println!("cargo:rustc-env=POLYTAP_BUILD_PROFILE_TEST={profile}");
}
