//! Contract: a sweep (`polytap reproduce`, `polytap slurm`) into a directory that holds another
//! sweep — another preset, another particle count, or a run directory of another scene under
//! one of the plan's run names — is refused with exit code 2 and a message naming the
//! conflict, and leaves every file as it was; the same sweep again, or with a prefix of its
//! shape list (a shape's seed is the preset's + its place in the list), reuses its runs.

mod common;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn polytap(args: &[&str]) -> Output {
    common::bin().args(args).output().unwrap()
}

fn scratch(name: &str) -> PathBuf {
    common::scratch_path("sweep-guard", name)
}

/// Every file under `dir`, by relative path.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

fn refused(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

fn tiny(out: &Path, shapes: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "reproduce",
        "--preset",
        "tiny",
        "--shapes",
        shapes,
        "--realizations",
        "0",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    polytap(&args)
}

#[test]
fn another_sweep_in_the_directory_is_refused_and_left_untouched() {
    let out = scratch("other");
    let o = tiny(&out, "4,disk", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&out);
    let dir = out.to_str().unwrap();

    let o = polytap(&[
        "reproduce",
        "--preset",
        "quick",
        "--shapes",
        "4",
        "--realizations",
        "0",
        "--out",
        dir,
    ]);
    refused(&o, "holds a sweep of the \"tiny\" preset");
    assert!(
        snapshot(&out) == before,
        "a refused reproduce changed files"
    );

    let o = tiny(&out, "4,disk", &["--particles", "7"]);
    refused(&o, "30 particles per run, not 7");
    assert!(
        snapshot(&out) == before,
        "a refused reproduce changed files"
    );

    let o = polytap(&["slurm", "--preset", "quick", "--out", dir]);
    refused(&o, "holds a sweep of the \"tiny\" preset");
    assert!(snapshot(&out) == before, "a refused slurm changed files");

    // A prefix of the same sweep: its run is reused as it is, nothing is recomputed.
    let o = tiny(&out, "4", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = snapshot(&out);
    for (p, bytes) in &before {
        if p.starts_with("runs") {
            assert!(after.get(p) == Some(bytes), "{} changed", p.display());
        }
    }
}

#[test]
fn a_run_directory_of_another_scene_is_refused_and_left_untouched() {
    let out = scratch("scene");
    let run_dir = out.join("runs").join("n04");
    let o = polytap(&[
        "run",
        "--preset",
        "tiny",
        "--shape",
        "4",
        "--seed",
        "99",
        "--quiet",
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&out);
    let o = tiny(&out, "4", &[]);
    refused(&o, "holds a run of another scene than this sweep's n04");
    assert!(
        snapshot(&out) == before,
        "a refused reproduce changed files"
    );
}
