//! Contract: polytap reads its inputs bounded (`polytap::bounded`): a file of a run directory
//! (or a scene) that is a FIFO, a device or a link to one is refused by type — exit 2, one
//! line naming what it is and that a regular file is expected, within the watchdog (an open
//! FIFO or /dev/zero never blocks or reads without end), and nothing in the directory changed.

mod common;

use common::refusal::{WATCHDOG, expect_refused_watching, output_within, snapshot};
use common::{bin, scratch};
use polytap::run::{self, RunEnd, RunOptions};
use polytap::scene::Scene;
use std::path::Path;

fn finished(dir: &Path) {
    let s = Scene::preset("tiny").unwrap().into_scene().check().unwrap();
    let o = RunOptions {
        quiet: true,
        ..Default::default()
    };
    assert_eq!(run::start(&s, dir, &o).unwrap(), RunEnd::Finished);
}

fn mkfifo(p: &Path) {
    let _ = std::fs::remove_file(p);
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a path of the test's own scratch directory.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
}

fn to_dev_zero(p: &Path) {
    let _ = std::fs::remove_file(p);
    std::os::unix::fs::symlink("/dev/zero", p).unwrap();
}

fn strings(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

#[test]
fn special_files_in_a_run_directory_are_refused_not_read() {
    let root = scratch("special_files", "reads");
    let template = root.join("template");
    finished(&template);
    type Make = Box<dyn Fn(&Path)>;
    let resume = strings(&["run", "--resume", "{dir}"]);
    let status = strings(&["status", "{dir}"]);
    let figures = strings(&["figures", "--from", "{dir}", "--out", "{dir}/figs"]);
    let cases: Vec<(&str, Make, Vec<String>, &str)> = vec![
        (
            "taps.csv -> /dev/zero, resume",
            Box::new(|d| to_dev_zero(&d.join("taps.csv"))),
            resume.clone(),
            "taps.csv is a character device",
        ),
        (
            "taps.csv -> /dev/zero, figures",
            Box::new(|d| to_dev_zero(&d.join("taps.csv"))),
            figures.clone(),
            "taps.csv is a character device",
        ),
        (
            "taps.csv a FIFO, resume",
            Box::new(|d| mkfifo(&d.join("taps.csv"))),
            resume.clone(),
            "taps.csv is a FIFO",
        ),
        (
            "checkpoint.bin a FIFO, resume",
            Box::new(|d| mkfifo(&d.join("checkpoint.bin"))),
            resume.clone(),
            "checkpoint.bin is a FIFO",
        ),
        (
            "checkpoint.bin a FIFO, render",
            Box::new(|d| mkfifo(&d.join("checkpoint.bin"))),
            strings(&["render", "{dir}", "--out", "{dir}/x.png"]),
            "checkpoint.bin is a FIFO",
        ),
        (
            "scene.toml a FIFO, resume",
            Box::new(|d| mkfifo(&d.join("scene.toml"))),
            resume.clone(),
            "scene.toml is a FIFO",
        ),
        (
            "run.json -> /dev/zero, status",
            Box::new(|d| to_dev_zero(&d.join("run.json"))),
            status.clone(),
            "run.json is a character device",
        ),
        (
            "levels.csv a FIFO, figures",
            Box::new(|d| mkfifo(&d.join("levels.csv"))),
            figures.clone(),
            "levels.csv is a FIFO",
        ),
        (
            "a taps.csv line of 10 MB, figures",
            Box::new(|d| {
                let mut t = std::fs::read(d.join("taps.csv")).unwrap();
                t.extend(std::iter::repeat_n(b'7', 10 << 20));
                t.push(b'\n');
                std::fs::write(d.join("taps.csv"), t).unwrap();
            }),
            figures.clone(),
            "longer than the 4096 bytes",
        ),
        (
            "scene validate /dev/zero",
            Box::new(|_| {}),
            strings(&["scene", "validate", "/dev/zero"]),
            "/dev/zero is a character device",
        ),
        (
            "run --scene a FIFO",
            Box::new(|d| mkfifo(&d.join("s.toml"))),
            strings(&["run", "--scene", "{dir}/s.toml", "--out", "{dir}/out"]),
            "s.toml is a FIFO",
        ),
    ];
    for (i, (name, make, args, needle)) in cases.into_iter().enumerate() {
        let dir = root.join(format!("case{i}"));
        common::copy_tree(&template, &dir);
        make(&dir);
        expect_refused_watching(bin(), name, &dir, &[], &args, 2, needle);
    }
}

/// `status` reads taps.csv only to count the rows of a run whose run.json is damaged; a
/// taps.csv linked to /dev/zero then does not block it either.
#[test]
fn status_of_a_damaged_run_json_is_not_blocked_by_a_special_taps_csv() {
    let root = scratch("special_files", "status");
    let dir = root.join("run");
    finished(&dir);
    std::fs::write(dir.join("run.json"), "garbage").unwrap();
    to_dev_zero(&dir.join("taps.csv"));
    let before = snapshot(&dir);
    let mut cmd = bin();
    cmd.arg("status").arg(&dir);
    let o = output_within(cmd, WATCHDOG).expect("status hung");
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{out}");
    assert!(out.contains("unreadable"), "{out}");
    assert_eq!(snapshot(&dir), before);
}
