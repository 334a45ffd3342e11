//! Contract: docs/analysis.md is true of the files polytap writes.
//! - Its table names every column of taps.csv, levels.csv and the states files exactly as
//!   this version writes them.
//! - Its run command, run as written, gives a run whose levels are the ones the page quotes
//!   (q₄ of squares and φ per level, computed here in Rust from polytap's own readers).
//! - Its Python, every `python` block in order, runs on that run and prints the same numbers
//!   as the Rust readers: the φ histogram's taps and mean at Γ = 2, q₄ and φ per level, the
//!   floor's share of the weight. Python with numpy and pandas is needed for this part: when
//!   they are missing it is skipped with a note, unless `POLYTAP_DOCS_PYTHON=require` (CI),
//!   which makes it fail.
#![allow(clippy::float_arithmetic)]

mod common;

use polytap::protocol::schedule::Branch;
use polytap::rundir::levels::LEVELS_HEADER;
use polytap::rundir::states::{self, BODIES_HEADER, CONTACTS_HEADER, INDEX_HEADER};
use polytap::rundir::taps::{self, TAPS_HEADER};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const DOC: &str = include_str!("../docs/analysis.md");

#[test]
fn the_page_names_every_column() {
    for h in [
        TAPS_HEADER,
        LEVELS_HEADER,
        INDEX_HEADER,
        BODIES_HEADER,
        CONTACTS_HEADER,
    ] {
        assert!(
            DOC.contains(&format!("`{h}`")),
            "docs/analysis.md lacks `{h}`"
        );
    }
}

/// The fenced blocks of one language, in order.
fn blocks(lang: &str) -> Vec<&'static str> {
    DOC.split(&format!("```{lang}\n"))
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect()
}

/// The numbers among a line's words, in order ("q4" is a word, not a 4).
fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .filter_map(|w| {
            w.trim_end_matches([',', ':'])
                .trim_start_matches('+')
                .parse()
                .ok()
        })
        .collect()
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 2e-6, "{what}: {a:?} vs {b:?}");
    }
}

/// Per level (≥ 0): Γ, branch, mean q₄ over the slab's squares of each stored tap, mean φ.
fn levels_in_rust(run: &Path) -> BTreeMap<i64, (f64, String, f64, f64)> {
    let stored = states::read(run).unwrap();
    let mut acc: BTreeMap<i64, (f64, String, Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for t in stored.taps() {
        let s = stored.state(t).unwrap();
        let r = &s.row;
        if r.level < 0 {
            continue;
        }
        let slab: Vec<f64> = s
            .bodies
            .iter()
            .filter(|b| {
                let y = b.y - r.box_y;
                y >= 0.25 * r.height && y < 0.75 * r.height
            })
            .map(|b| (4.0 * b.angle).cos())
            .collect();
        let q4 = slab.iter().sum::<f64>() / slab.len() as f64;
        let e = acc
            .entry(r.level)
            .or_insert((r.gamma, r.branch.clone(), vec![], vec![]));
        e.2.push(q4);
        e.3.push(r.phi);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    acc.into_iter()
        .map(|(l, (g, b, q, p))| (l, (g, b, mean(&q), mean(&p))))
        .collect()
}

fn python_ready() -> bool {
    Command::new("python3")
        .args(["-c", "import numpy, pandas"])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn the_pages_run_and_python_agree_with_polytap() {
    // Every command of the page's `sh` blocks, as written (comments dropped), in a scratch
    // directory: the run first, then the exports.
    let root = common::scratch("analysis-doc", "root");
    let commands: Vec<Vec<&str>> = blocks("sh")
        .iter()
        .flat_map(|b| b.lines())
        .map(|l| {
            l.split('#')
                .next()
                .unwrap()
                .split_whitespace()
                .collect::<Vec<_>>()
        })
        .filter(|c| !c.is_empty())
        .collect();
    assert_eq!(&commands[0][..2], ["polytap", "run"], "{commands:?}");
    assert!(commands.len() >= 3, "{commands:?}");
    for cmd in &commands {
        assert_eq!(cmd[0], "polytap", "{cmd:?}");
        let o = common::bin()
            .args(&cmd[1..])
            .current_dir(&root)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{cmd:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let run = root.join("runs/squares");
    assert!(run.join("states.xyz").exists() && root.join("last.xyz").exists());

    // The levels the page quotes.
    let rust = levels_in_rust(&run);
    let quoted: Vec<&str> = blocks("text")
        .iter()
        .flat_map(|b| b.lines())
        .filter(|l| l.starts_with("level "))
        .collect();
    assert!(quoted.len() >= 3, "{quoted:?}");
    for l in &quoted {
        let n = numbers(l);
        let (g, b, q, p) = &rust[&(n[0] as i64)];
        assert!(l.contains(b.as_str()), "{l} vs branch {b}");
        close(
            &n[1..],
            &[*g, *q, *p],
            &format!("docs/analysis.md quotes {l:?}"),
        );
    }

    // And its prose: no order at Γ ≥ 5.
    assert!(DOC.contains("|q₄| < 0.2 at every Γ ≥ 5"));
    for (l, (g, _, q, _)) in &rust {
        assert!(*g < 5.0 || q.abs() < 0.2, "level {l}: Γ {g}, q4 {q}");
    }

    if !python_ready() {
        assert!(
            std::env::var("POLYTAP_DOCS_PYTHON").as_deref() != Ok("require"),
            "python3 with numpy and pandas is required (POLYTAP_DOCS_PYTHON=require)"
        );
        eprintln!("note: python3 with numpy and pandas not found; the page's Python was not run");
        return;
    }
    let script = root.join("analysis.py");
    std::fs::write(&script, blocks("python").join("\n")).unwrap();
    let o = Command::new("python3")
        .arg(&script)
        .current_dir(&root)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "the page's Python failed:\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let line = |start: &str| {
        out.lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no line {start:?} in:\n{out}"))
    };

    // φ at Γ = 2 (down), the averaged taps that settled on a thick enough pile.
    let scene = polytap::rundir::read_scene(&run).unwrap();
    let skip = (scene.protocol.taps_per_level - scene.protocol.average_last) as usize;
    let rows = taps::read(&run).unwrap();
    let mut within: BTreeMap<usize, usize> = BTreeMap::new();
    let mut phis = Vec::new();
    for r in &rows {
        let k = within.entry(r.level).or_default();
        if *k >= skip && r.gamma == 2.0 && r.branch == Branch::Down && r.settled && !r.thin {
            phis.push(r.phi);
        }
        *k += 1;
    }
    let mean = phis.iter().sum::<f64>() / phis.len() as f64;
    close(
        &numbers(line("Gamma 2:")),
        &[2.0, phis.len() as f64, mean],
        "φ at Γ = 2",
    );
    // q₄ and φ per level.
    for (l, (g, _, q, p)) in &rust {
        let got = numbers(line(&format!("level {l}:")));
        close(&got, &[*l as f64, *g, *q, *p], &format!("level {l}"));
    }
    // The floor's share of the last stored tap's weight.
    let stored = states::read(&run).unwrap();
    let last = stored.state(*stored.taps().last().unwrap()).unwrap();
    let floor: f64 = last
        .contacts
        .iter()
        .filter(|c| c.b == -1)
        .map(|c| c.normal_force)
        .sum();
    let p = &scene.particles;
    let weight =
        p.density * 2.0 * p.radius * p.radius * -scene.gravity.y * last.bodies.len() as f64;
    let share = numbers(line("floor carries"));
    assert!(
        (share[0] - floor / weight).abs() < 1e-4,
        "{share:?} vs {}",
        floor / weight
    );
    let members = numbers(line("one member:"));
    close(
        &members,
        &[last.row.tap as f64, last.bodies.len() as f64],
        "one member",
    );
}
