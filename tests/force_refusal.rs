//! Contract: `run --force` checks everything it would remove before removing anything. When
//! one of the files it would remove is not a file polytap wrote (a directory where
//! checkpoint.bin or taps.csv should be), `states` is a link to another run's states (which
//! `--force` must never follow) or a regular file where a scene storing states needs its
//! directory, or another run holds the directory, `--force` is refused with exit 2 and one
//! line, and the directory — and the other run — are exactly as they were. `--force` also
//! removes what it should: the leftover temporaries of an interrupted write, old names and new.

mod common;

use common::refusal::expect_refused_watching;
use common::{bin, scratch};
use polytap::run::{self, RunEnd, RunOptions};
use polytap::rundir::states::{INDEX_FILE, STATES_DIR};
use polytap::scene::{Scene, StatesOutput};
use std::path::{Path, PathBuf};

/// A finished tiny run storing every 2nd state.
fn finished(dir: &Path) {
    let mut s = Scene::preset("tiny").unwrap().into_scene();
    s.output.states = Some(StatesOutput { every: 2 });
    let s = s.check().unwrap();
    let o = RunOptions {
        quiet: true,
        ..Default::default()
    };
    assert_eq!(run::start(&s, dir, &o).unwrap(), RunEnd::Finished);
}

fn args(states: bool) -> Vec<String> {
    let mut a: Vec<String> = [
        "run", "--preset", "tiny", "--quiet", "--out", "{dir}", "--force",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if states {
        a.extend(["--states-every".to_string(), "2".to_string()]);
    }
    a
}

#[test]
fn a_refused_force_removes_nothing() {
    let root = scratch("force_refusal", "refused");
    let template = root.join("template");
    finished(&template);
    let other = root.join("other");
    common::copy_tree(&template, &other);
    let other_states: PathBuf = other.join(STATES_DIR);
    type Damage = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Damage, bool, &str)> = vec![
        (
            "checkpoint.bin a non-empty directory",
            Box::new(|d| {
                std::fs::remove_file(d.join("checkpoint.bin")).unwrap();
                std::fs::create_dir(d.join("checkpoint.bin")).unwrap();
                std::fs::write(d.join("checkpoint.bin/x"), "mine").unwrap();
            }),
            false,
            "checkpoint.bin: it is a directory",
        ),
        (
            "taps.csv a directory",
            Box::new(|d| {
                std::fs::remove_file(d.join("taps.csv")).unwrap();
                std::fs::create_dir(d.join("taps.csv")).unwrap();
            }),
            false,
            "taps.csv: it is a directory",
        ),
        (
            "states/index.csv a directory",
            Box::new(|d| {
                let p = d.join(STATES_DIR).join(INDEX_FILE);
                std::fs::remove_file(&p).unwrap();
                std::fs::create_dir(&p).unwrap();
            }),
            true,
            "index.csv: it is a directory",
        ),
        (
            "states a symlink to another run's states",
            Box::new({
                let o = other_states.clone();
                move |d| {
                    std::fs::remove_dir_all(d.join(STATES_DIR)).unwrap();
                    std::os::unix::fs::symlink(&o, d.join(STATES_DIR)).unwrap();
                }
            }),
            true,
            "is a symbolic link",
        ),
        (
            "states a symlink, the new scene storing none",
            Box::new({
                let o = other_states.clone();
                move |d| {
                    std::fs::remove_dir_all(d.join(STATES_DIR)).unwrap();
                    std::os::unix::fs::symlink(&o, d.join(STATES_DIR)).unwrap();
                }
            }),
            false,
            "is a symbolic link",
        ),
        (
            "states a regular file, with states stored",
            Box::new(|d| {
                std::fs::remove_dir_all(d.join(STATES_DIR)).unwrap();
                std::fs::write(d.join(STATES_DIR), "mine").unwrap();
            }),
            true,
            "is a regular file",
        ),
        (
            "run.lock held by a running process",
            Box::new(|d| {
                std::fs::write(d.join("run.lock"), format!("{}\n", std::process::id())).unwrap()
            }),
            false,
            "in use by another polytap run",
        ),
    ];
    let watch: Vec<PathBuf> = ["", "index.csv", "bodies.csv.gz", "contacts.csv.gz"]
        .iter()
        .map(|f| other_states.join(f))
        .collect();
    let watch: Vec<&Path> = watch.iter().map(PathBuf::as_path).collect();
    for (i, (name, damage, states, needle)) in cases.into_iter().enumerate() {
        let dir = root.join(format!("case{i}"));
        common::copy_tree(&template, &dir);
        damage(&dir);
        expect_refused_watching(bin(), name, &dir, &watch, &args(states), 2, needle);
    }
}

#[test]
fn force_removes_the_leftover_temporaries_and_keeps_other_files() {
    let root = scratch("force_refusal", "temps");
    let dir = root.join("run");
    finished(&dir);
    for f in [
        "taps.tmp",
        ".taps.csv.999.3.tmp",
        "states/.index.csv.12.0.tmp",
    ] {
        std::fs::write(dir.join(f), "left").unwrap();
    }
    // Not ours: kept.
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(dir.join(".taps.csv.mine.tmp"), "mine").unwrap();
    let o = bin()
        .args(["run", "--preset", "tiny", "--quiet", "--force", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [
            ".taps.csv.mine.tmp",
            "checkpoint.bin",
            "levels.csv",
            "notes.txt",
            "run.json",
            "scene.toml",
            "taps.csv"
        ]
    );
}
