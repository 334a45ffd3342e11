//! Contract: a resume verifies what it trusts. A partial run (the tiny preset stopped after
//! tap 3, its states stored every 2 taps) whose taps.csv or stored states were edited after
//! its checkpoint — a value changed, a hash zeroed (also the checkpoint's own tap's), rows
//! swapped, duplicated or removed, a byte of a stored state flipped, a file removed, `states`
//! replaced by a file or a link — is refused by `polytap run --resume` with exit 2, one line
//! naming the kind of damage, and the directory (and the other run a link points to) left
//! exactly as it was: no rewritten taps.csv, no empty file created. A version-1 checkpoint
//! (no file marks) is checked by count, order and the last hash, and resumes with a note.
//! An untampered partial run resumes to the bytes of the uninterrupted run.

mod common;

use common::refusal::{WATCHDOG, expect_refused_watching, output_within};
use common::{bin, scratch};
use polytap::run::{self, RunEnd, RunOptions};
use polytap::rundir::states::{BODIES_FILE, CONTACTS_FILE, INDEX_FILE, STATES_DIR};
use polytap::rundir::{self, CHECKPOINT_FILE, LEVELS_FILE, TAPS_FILE};
use polytap::scene::{Scene, StatesOutput, ValidScene};
use polytap::state::checkpoint;
use std::path::{Path, PathBuf};

/// The tiny preset storing every 2nd state.
fn scene() -> ValidScene {
    let mut s = Scene::preset("tiny").unwrap().into_scene();
    s.output.states = Some(StatesOutput { every: 2 });
    s.check().unwrap()
}

fn opts(stop_after: Option<u64>) -> RunOptions {
    RunOptions {
        quiet: true,
        stop_after,
        ..Default::default()
    }
}

/// A partial run (checkpoint at tap 3; states of taps 0 and 2) and the uninterrupted run.
fn templates(root: &Path) -> (PathBuf, PathBuf) {
    let s = scene();
    let partial = root.join("partial");
    assert_eq!(
        run::start(&s, &partial, &opts(Some(3))).unwrap(),
        RunEnd::Interrupted
    );
    let whole = root.join("whole");
    assert_eq!(
        run::start(&s, &whole, &opts(None)).unwrap(),
        RunEnd::Finished
    );
    (partial, whole)
}

/// The lines of a file, each with its newline.
fn lines(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p)
        .unwrap()
        .split_inclusive('\n')
        .map(str::to_string)
        .collect()
}

fn set_lines(p: &Path, l: &[String]) {
    std::fs::write(p, l.concat()).unwrap();
}

/// Replace field `k` (0-based) of line `row` of a CSV.
fn edit_field(p: &Path, row: usize, k: usize, to: &str) {
    let mut l = lines(p);
    let mut f: Vec<String> = l[row].trim_end().split(',').map(str::to_string).collect();
    assert_ne!(f[k], to, "the edit changes something");
    f[k] = to.to_string();
    l[row] = f.join(",") + "\n";
    set_lines(p, &l);
}

fn col(p: &Path, name: &str) -> usize {
    lines(p)[0]
        .trim_end()
        .split(',')
        .position(|c| c == name)
        .unwrap()
}

fn taps(d: &Path) -> PathBuf {
    d.join(TAPS_FILE)
}

fn index(d: &Path) -> PathBuf {
    d.join(STATES_DIR).join(INDEX_FILE)
}

fn resume_args() -> Vec<String> {
    vec!["run".into(), "--resume".into(), "{dir}".into()]
}

fn v1(dir: &Path) {
    let p = dir.join(CHECKPOINT_FILE);
    let fp = rundir::fingerprint(&scene());
    let data = checkpoint::decode(&std::fs::read(&p).unwrap(), &fp).unwrap();
    assert!(data.files.is_some(), "a run writes the file marks");
    std::fs::write(&p, checkpoint::encode_v1(&data, &fp)).unwrap();
}

#[test]
fn a_resume_refuses_every_kind_of_edit_and_changes_nothing() {
    let root = scratch("resume_tamper", "refused");
    let (partial, _) = templates(&root);
    let other = root.join("other");
    common::copy_tree(&partial, &other);
    let other_states = other.join(STATES_DIR);
    assert_eq!(lines(&taps(&partial)).len(), 4, "header and taps 1..=3");
    assert_eq!(lines(&index(&partial)).len(), 3, "header and taps 0, 2");
    let phi = col(&taps(&partial), "phi");
    let hash = col(&taps(&partial), "hash");
    let iphi = col(&index(&partial), "phi");
    let zero = "0".repeat(32);
    type Damage = Box<dyn Fn(&Path)>;
    let flip = |name: &'static str| -> Damage {
        Box::new(move |d: &Path| {
            let p = d.join(STATES_DIR).join(name);
            let mut b = std::fs::read(&p).unwrap();
            let k = b.len() / 2;
            b[k] ^= 0x20;
            std::fs::write(&p, b).unwrap();
        })
    };
    let cases: Vec<(&str, Damage, &str)> = vec![
        (
            "phi edited in row 2",
            Box::new(move |d| edit_field(&taps(d), 2, phi, "0.9000000000")),
            "edited",
        ),
        (
            "hash zeroed in row 1",
            Box::new({
                let z = zero.clone();
                move |d| edit_field(&taps(d), 1, hash, &z)
            }),
            "edited",
        ),
        (
            "hash zeroed in row 3, the checkpoint's tap",
            Box::new({
                let z = zero.clone();
                move |d| edit_field(&taps(d), 3, hash, &z)
            }),
            "edited",
        ),
        (
            "rows 1 and 2 swapped",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l.swap(1, 2);
                set_lines(&taps(d), &l);
            }),
            "reordered",
        ),
        (
            "row 2 duplicated over row 3",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l[3] = l[2].clone();
                set_lines(&taps(d), &l);
            }),
            "duplicated",
        ),
        (
            "row 2 removed",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l.remove(2);
                set_lines(&taps(d), &l);
            }),
            "removed",
        ),
        (
            "row 3 removed",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l.pop();
                set_lines(&taps(d), &l);
            }),
            "removed",
        ),
        (
            "a space appended to row 1",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l[1] = l[1].replace('\n', " \n");
                set_lines(&taps(d), &l);
            }),
            "edited",
        ),
        (
            "a column of the header renamed",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l[0] = l[0].replace("height", "heigth");
                set_lines(&taps(d), &l);
            }),
            "edited",
        ),
        (
            "header columns swapped (still readable)",
            Box::new(|d| {
                let mut l = lines(&taps(d));
                l[0] = l[0].replace("phi,phi_area", "phi_area,phi");
                set_lines(&taps(d), &l);
            }),
            "edited",
        ),
        (
            "taps.csv removed",
            Box::new(|d| std::fs::remove_file(taps(d)).unwrap()),
            "missing",
        ),
        (
            "index.csv: phi edited",
            Box::new(move |d| edit_field(&index(d), 2, iphi, "0.9000000000")),
            "edited",
        ),
        (
            "index.csv: rows swapped",
            Box::new(|d| {
                let mut l = lines(&index(d));
                l.swap(1, 2);
                set_lines(&index(d), &l);
            }),
            "reordered",
        ),
        (
            "index.csv: a row duplicated",
            Box::new(|d| {
                let mut l = lines(&index(d));
                l[2] = l[1].clone();
                set_lines(&index(d), &l);
            }),
            "duplicated",
        ),
        (
            "index.csv: a row removed",
            Box::new(|d| {
                let mut l = lines(&index(d));
                l.pop();
                set_lines(&index(d), &l);
            }),
            "taps 2 are missing",
        ),
        (
            "bodies.csv.gz: a byte flipped",
            flip(BODIES_FILE),
            "edited or damaged",
        ),
        (
            "contacts.csv.gz: a byte flipped",
            flip(CONTACTS_FILE),
            "edited or damaged",
        ),
        (
            "bodies.csv.gz removed",
            Box::new(|d| std::fs::remove_file(d.join(STATES_DIR).join(BODIES_FILE)).unwrap()),
            "missing",
        ),
        (
            "bodies.csv.gz cut short",
            Box::new(|d| {
                let p = d.join(STATES_DIR).join(BODIES_FILE);
                let b = std::fs::read(&p).unwrap();
                std::fs::write(&p, &b[..b.len() - 10]).unwrap();
            }),
            "truncated",
        ),
        (
            "states a regular file",
            Box::new(|d| {
                std::fs::remove_dir_all(d.join(STATES_DIR)).unwrap();
                std::fs::write(d.join(STATES_DIR), "x").unwrap();
            }),
            "is a regular file",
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
            "symbolic link",
        ),
        (
            "states removed",
            Box::new(|d| std::fs::remove_dir_all(d.join(STATES_DIR)).unwrap()),
            "missing",
        ),
        (
            "v1 checkpoint, hash zeroed in row 3",
            Box::new({
                let z = zero.clone();
                move |d| {
                    v1(d);
                    edit_field(&taps(d), 3, hash, &z);
                }
            }),
            "not the one",
        ),
        (
            "v1 checkpoint, rows 1 and 2 swapped",
            Box::new(|d| {
                v1(d);
                let mut l = lines(&taps(d));
                l.swap(1, 2);
                set_lines(&taps(d), &l);
            }),
            "reordered",
        ),
    ];
    for (i, (name, damage, needle)) in cases.into_iter().enumerate() {
        let dir = root.join(format!("case{i}"));
        common::copy_tree(&partial, &dir);
        damage(&dir);
        expect_refused_watching(
            bin(),
            name,
            &dir,
            &[&other_states, &other_states.join(INDEX_FILE)],
            &resume_args(),
            2,
            needle,
        );
    }
}

fn outputs(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = vec![];
    for f in [TAPS_FILE, LEVELS_FILE, CHECKPOINT_FILE] {
        v.push((f.to_string(), std::fs::read(d.join(f)).unwrap()));
    }
    for f in [INDEX_FILE, BODIES_FILE, CONTACTS_FILE] {
        v.push((
            f.to_string(),
            std::fs::read(d.join(STATES_DIR).join(f)).unwrap(),
        ));
    }
    v
}

#[test]
fn an_untampered_partial_run_resumes_to_the_uninterrupted_run() {
    let root = scratch("resume_tamper", "untampered");
    let (partial, whole) = templates(&root);
    let mut cmd = bin();
    cmd.args(["run", "--resume", partial.to_str().unwrap(), "--quiet"]);
    let o = output_within(cmd, WATCHDOG).expect("resume hung");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // taps, levels, the stored states and even the last checkpoint (its marks included).
    assert_eq!(outputs(&partial), outputs(&whole));
}

#[test]
fn a_v1_checkpoint_resumes_with_a_note() {
    let root = scratch("resume_tamper", "v1");
    let (partial, whole) = templates(&root);
    v1(&partial);
    let mut cmd = bin();
    cmd.args(["run", "--resume", partial.to_str().unwrap(), "--quiet"]);
    let o = output_within(cmd, WATCHDOG).expect("resume hung");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let notes: Vec<&str> = err.lines().filter(|l| l.starts_with("note:")).collect();
    assert_eq!(notes.len(), 1, "{err}");
    assert!(notes[0].contains("version-1 checkpoint"), "{err}");
    // The next checkpoint written is version 2, and the run is the uninterrupted one.
    let ck = std::fs::read(partial.join(CHECKPOINT_FILE)).unwrap();
    assert_eq!(u32::from_le_bytes(ck[8..12].try_into().unwrap()), 2);
    assert_eq!(outputs(&partial), outputs(&whole));
}
