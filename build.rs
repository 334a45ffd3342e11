//! Build metadata for run.json and the trade-off's design: the git commit (if built from a git
//! checkout; with `-dirty` when the engine's sources differ from it) and the cargo profile.
//! Nothing here affects the engine.
use std::process::Command;

/// `git <args>`'s trimmed output, if git ran and succeeded.
fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    // What the commit and the dirty mark depend on. A worktree's `.git` is a file, so ask git
    // where HEAD and the branch refs are (the refs live in the common directory).
    const SOURCES: [&str; 4] = ["src", "Cargo.toml", "Cargo.lock", "build.rs"];
    for s in SOURCES {
        println!("cargo:rerun-if-changed={s}");
    }
    for dir in [
        git(&["rev-parse", "--git-dir"]),
        git(&["rev-parse", "--git-common-dir"]),
    ]
    .into_iter()
    .flatten()
    {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/refs/heads");
    }
    let commit = git(&["rev-parse", "--short=12", "HEAD"])
        .filter(|s| !s.is_empty())
        .map(|c| {
            let mut args = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            args.extend(SOURCES);
            let dirty = git(&args).is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}-dirty") } else { c }
        })
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=POLYTAP_GIT_COMMIT={commit}");
    let profile = std::env::var("PROFILE").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=POLYTAP_BUILD_PROFILE={profile}");
    // The same, for integration tests (which cannot read the library's env! values).
    println!("cargo:rustc-env=POLYTAP_BUILD_PROFILE_TEST={profile}");
}
