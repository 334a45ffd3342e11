//! Contract: the ensemble trade-off (`polytap tradeoff`) is a sweep like any other — its
//! results do not depend on the number of workers, an interrupted one resumes to the same
//! results, a directory holding another design is refused and left untouched, and bad options
//! get exit 2 with a line naming the problem. (Its statistics are tested on synthetic data in
//! `tradeoff::stats`; its closed forms in `closed_form`.)

use polytap::scene::ShapeSpec;
use polytap::tradeoff::{Cell, Design, Progress, Tradeoff, run};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("tradeoff_ensemble")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Three cells (the paper's setting, the soft step, the reference) on 3 piles of 30
/// pentagons, 2 taps at each of Γ = 4, 2; a steady-state part of two of them (the soft step
/// and the reference) on 2 piles × 4 taps at Γ = 4, the first 2 discarded.
fn tiny() -> Design {
    Design {
        shape: ShapeSpec::Sides(5),
        particles: 30,
        piles: 3,
        seed: 11,
        gammas: vec![4.0, 2.0],
        taps: 2,
        discard: 1,
        cells: vec![
            Cell::box2d("fixed", 1.0, 20, 20),
            Cell::soft("fixed", 1.0, 4),
            Cell::box2d("f64", 0.5, 50, 50),
        ],
        steady: Some(Box::new(Design {
            shape: ShapeSpec::Sides(5),
            particles: 30,
            piles: 2,
            seed: 11,
            gammas: vec![4.0],
            taps: 4,
            discard: 2,
            cells: vec![Cell::soft("fixed", 1.0, 4), Cell::box2d("f64", 0.5, 50, 50)],
            steady: None,
        })),
    }
}

const QUIET: Progress = Progress {
    quiet: true,
    label: "test",
    stop: None,
};

/// Everything but the CPU times, of both parts.
fn physics(t: &Tradeoff) -> Vec<String> {
    let steady = t.steady.as_deref().map(physics).unwrap_or_default();
    t.cells
        .iter()
        .map(|c| {
            format!(
                "{} {:?} {} {} {} {:?} {:?} {:?}",
                c.label,
                c.gammas,
                c.steps_per_tap,
                c.capped,
                c.overlap_max,
                c.energy_drift,
                c.probes,
                c.within_paper
            )
        })
        .chain(steady)
        .chain(t.steady_minus_first.iter().map(|c| format!("{c:?}")))
        .collect()
}

#[test]
fn one_and_two_workers_and_a_resumed_run_give_the_same_results() {
    let d = tiny();
    let (a, b) = (scratch("one"), scratch("two"));
    let ta = run(&d, &a, 1, &QUIET).unwrap().unwrap();
    let tb = run(&d, &b, 2, &QUIET).unwrap().unwrap();
    assert_eq!(physics(&ta), physics(&tb));
    // The reference's error is zero; the others measured something at every Γ.
    let r = ta.reference().unwrap();
    assert!(r.cell.scalar == "f64" && r.cell.dt_factor == 0.5);
    assert!(r.gammas.iter().all(|g| g.error.mean == 0.0));
    for c in &ta.cells {
        assert_eq!(c.piles, 3, "{}", c.label);
        assert!(c.gammas.iter().all(|g| g.phi.n == 3 && g.phi.mean > 0.3));
        assert!(c.probes.is_some());
    }
    // The steady-state part: its cells, 2 piles each, 2 measured taps of 4 at Γ = 4; its
    // reference is the first part's; steady − first taps for each of its cells at Γ = 4.
    let st = ta.steady.as_deref().unwrap();
    assert_eq!(st.cells.len(), 2);
    assert_eq!(st.reference().unwrap().label, r.label);
    for c in &st.cells {
        assert_eq!((c.piles, c.taps), (2, 8), "{}", c.label);
        assert!(c.gammas.iter().all(|g| g.phi.n == 2 && g.phi.mean > 0.3));
    }
    assert_eq!(ta.steady_minus_first.len(), 2);
    assert!(
        ta.steady_minus_first
            .iter()
            .all(|c| c.gammas.len() == 1 && c.gammas[0].0 == 4.0 && c.gammas[0].1.n == 2)
    );
    // Interrupt: remove two piles' results, a steady-state pile and one cell's probes, and
    // run again.
    let units = a.join("units");
    std::fs::remove_file(units.join("fixed-2x-dt1-20-20").join("pile-1.json")).unwrap();
    std::fs::remove_file(units.join("f64-2x-dt0.5-50-50").join("pile-2.json")).unwrap();
    std::fs::remove_file(units.join("fixed-soft-dt1-s4").join("probes.json")).unwrap();
    std::fs::remove_file(a.join("steady/fixed-soft-dt1-s4/pile-1.json")).unwrap();
    let tc = run(&d, &a, 2, &QUIET).unwrap().unwrap();
    assert_eq!(physics(&ta), physics(&tc));
    // A finished trade-off rerun computes nothing: no unit file is rewritten.
    let unit = units.join("fixed-2x-dt1-20-20").join("pile-0.json");
    let stamp = std::fs::metadata(&unit).unwrap().modified().unwrap();
    let td = run(&d, &a, 1, &QUIET).unwrap().unwrap();
    assert_eq!(physics(&ta), physics(&td));
    assert_eq!(stamp, std::fs::metadata(&unit).unwrap().modified().unwrap());
}

#[test]
fn a_directory_of_another_design_is_refused_and_left_untouched() {
    let d = tiny();
    let dir = scratch("other");
    let mut one = d.clone();
    one.cells.truncate(1);
    one.piles = 2;
    one.steady = None;
    run(&one, &dir, 2, &QUIET).unwrap();
    let before = std::fs::read(dir.join("design.json")).unwrap();
    let table = std::fs::read(dir.join("tradeoff.json")).unwrap();
    let e = run(&d, &dir, 2, &QUIET).unwrap_err().to_string();
    assert!(e.contains("another design"), "{e}");
    assert_eq!(before, std::fs::read(dir.join("design.json")).unwrap());
    assert_eq!(table, std::fs::read(dir.join("tradeoff.json")).unwrap());
}

#[test]
fn bad_options_exit_2_with_a_line_naming_the_problem() {
    let out = scratch("cli");
    for (args, says) in [
        (vec!["--piles", "1"], "piles = 1"),
        (
            vec!["--taps", "2", "--discard", "2"],
            "taps = 2 with discard = 2",
        ),
        (vec!["--gammas", "8,x"], "--gammas"),
        (vec!["--jobs", "0"], "--jobs 0"),
        (vec!["--particles", "0"], "count"),
        (vec!["--shape", "2"], "shape"),
        (vec!["--shape", "seven"], "--shape"),
        (vec!["--piles", "100000"], "piles = 100000"),
        (
            vec!["--steady-taps", "3", "--steady-discard", "3"],
            "steady state: taps = 3 with discard = 3",
        ),
        (vec!["--steady-gammas", "8,x"], "--steady-gammas"),
        (vec!["--steady-piles", "1"], "steady state: piles = 1"),
        (vec!["--no-steady", "--steady-taps", "5"], "--no-steady"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_polytap"))
            .arg("tradeoff")
            .args(&args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left {}", out.display());
    }
}

/// The per-pile data are the whole record: `--replot` recomputes tradeoff.json, .csv and .md
/// from units.json (here gzip'd, as committed) byte for byte, and `--doc` writes the tables
/// into a page between its markers, leaving the rest of it as it was.
#[test]
fn the_tables_are_recomputed_from_the_per_pile_data_byte_for_byte() {
    let d = tiny();
    let dir = scratch("replot");
    run(&d, &dir, 2, &QUIET).unwrap().unwrap();
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
    let before: Vec<Vec<u8>> = ["tradeoff.json", "tradeoff.csv", "tradeoff.md"]
        .iter()
        .map(|f| read(f))
        .collect();
    // The unit files are not needed: units.json holds every pile's values, and it is read
    // gzip'd too (the committed form).
    let json = read("units.json");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    std::io::Write::write_all(&mut gz, &json).unwrap();
    std::fs::write(dir.join("units.json.gz"), gz.finish().unwrap()).unwrap();
    std::fs::remove_file(dir.join("units.json")).unwrap();
    std::fs::remove_dir_all(dir.join("units")).unwrap();
    std::fs::remove_dir_all(dir.join("steady")).unwrap();
    for f in ["tradeoff.json", "tradeoff.csv", "tradeoff.md"] {
        std::fs::remove_file(dir.join(f)).unwrap();
    }
    let page = dir.join("page.md");
    std::fs::write(
        &page,
        "# Title\n\nprose\n\n<!-- generated tables begin -->\nold\n<!-- generated tables end -->\n\nmore prose\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_polytap"))
        .args(["tradeoff", "--replot", "--out"])
        .arg(&dir)
        .arg("--doc")
        .arg(&page)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (f, b) in ["tradeoff.json", "tradeoff.csv", "tradeoff.md"]
        .iter()
        .zip(&before)
    {
        assert!(read(f) == *b, "{f} differs after --replot");
    }
    let text = std::fs::read_to_string(&page).unwrap();
    let md = String::from_utf8(before[2].clone()).unwrap();
    assert!(text.starts_with("# Title\n\nprose\n\n<!-- generated tables begin -->\n\n"));
    assert!(text.ends_with("<!-- generated tables end -->\n\nmore prose\n"));
    assert_eq!(
        polytap::tradeoff::table::generated_part(&text),
        Some(md.trim())
    );
    assert!(!text.contains("old"));
}

/// The committed trade-off (`docs/tradeoff/`) is one run of the standard design, both parts,
/// and its per-pile data are committed (units.json.gz): tradeoff.json, .csv and .md are what
/// `aggregate` and `table` make of them, byte for byte; design.json names the same engine; and
/// `docs/tradeoff.md` shows the tables between its markers.
#[test]
fn the_committed_tables_are_the_committed_per_pile_data() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("docs/tradeoff");
    let data = polytap::tradeoff::read_pile_data(&dir)
        .unwrap()
        .expect("docs/tradeoff holds its per-pile data (units.json.gz)");
    assert_eq!(data.design, Design::standard());
    let stamp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("design.json")).unwrap()).unwrap();
    assert_eq!(stamp["engine"], data.engine.as_str());
    let st = data.design.steady.as_deref().unwrap();
    assert_eq!(
        data.units.len(),
        data.design.cells.len() * data.design.piles
    );
    assert_eq!(data.steady_units.len(), st.cells.len() * st.piles);
    let t = polytap::tradeoff::aggregate(&data);
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let json = serde_json::to_string_pretty(&t).unwrap() + "\n";
    assert!(
        json == read("tradeoff.json"),
        "tradeoff.json is not its units' aggregate"
    );
    assert!(
        polytap::tradeoff::table::csv(&t) == read("tradeoff.csv"),
        "tradeoff.csv is not its units' aggregate"
    );
    let md = polytap::tradeoff::table::markdown(&t);
    assert!(
        md == read("tradeoff.md"),
        "tradeoff.md is not its units' aggregate"
    );
    let doc = std::fs::read_to_string(root.join("docs/tradeoff.md")).unwrap();
    assert_eq!(
        polytap::tradeoff::table::generated_part(&doc),
        Some(md.trim()),
        "docs/tradeoff.md does not show docs/tradeoff/tradeoff.md between its markers (regenerate: polytap tradeoff --replot --out docs/tradeoff --doc docs/tradeoff.md)"
    );
}

/// Every "a ± b" in docs/tradeoff.md's prose (outside the generated tables) is a number the
/// generated tables show — as written, or the same value in units of 10⁻³ as the tables
/// print errors — so no interval in the text comes from anywhere but the committed data. Every
/// ± of the prose must be of that form (a number on each side), so none escapes the check.
#[test]
fn every_interval_in_the_prose_is_one_the_tables_show() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/tradeoff.md"))
        .unwrap()
        .replace('−', "-");
    let tables = polytap::tradeoff::table::generated_part(&doc)
        .expect("docs/tradeoff.md has its generated tables")
        .to_string();
    // The prose with its line breaks and indents as single spaces.
    let prose = doc
        .replace(&tables, "")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let numeric = |c: char| c.is_ascii_digit() || c == '.' || c == '+' || c == '-';
    // `s` occurs in the tables as a whole number pair, not inside a longer number.
    let shows = |s: &str| {
        tables.match_indices(s).any(|(j, _)| {
            let (head, tail) = (&tables[..j], &tables[j + s.len()..]);
            !head.ends_with(|c: char| c.is_ascii_digit() || c == '.')
                && !tail.starts_with(|c: char| c.is_ascii_digit())
        })
    };
    let sep = " ± ";
    assert_eq!(
        prose.matches('±').count(),
        prose.matches(sep).count(),
        "a ± in docs/tradeoff.md's prose without a space on each side"
    );
    let mut checked = 0;
    for (i, _) in prose.match_indices(sep) {
        let head = &prose[..i];
        let before = &head[head.trim_end_matches(numeric).len()..];
        let tail = &prose[i + sep.len()..];
        let after = tail[..tail.len()
            - tail
                .trim_start_matches(|c: char| c.is_ascii_digit() || c == '.')
                .len()]
            .trim_end_matches('.');
        let context: String = {
            let h: Vec<char> = head.chars().rev().take(40).collect();
            h.into_iter()
                .rev()
                .chain(" ± ".chars())
                .chain(tail.chars().take(20))
                .collect()
        };
        let (Ok(a), Ok(b)) = (before.parse::<f64>(), after.parse::<f64>()) else {
            panic!("docs/tradeoff.md: a ± that is not \"number ± number\": …{context}…");
        };
        let verbatim = format!("{before} ± {after}");
        let milli = format!("{:+.1} ± {:.1}", a * 1e3, b * 1e3);
        assert!(
            shows(&verbatim) || shows(&milli),
            "docs/tradeoff.md says {verbatim}, which its generated tables do not show (…{context}…)"
        );
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} intervals found in the prose");
}

/// `polytap tradeoff --quick` prints the steady-state column: the quick design (its five
/// cells, its steady-state part of three), shrunk to 30 pentagons, 2 piles and one Γ so that
/// it takes seconds, prints one line per steady-state cell with its φ − φ_ref at each Γ and
/// both rulers' verdicts — the numbers of its tradeoff.json.
#[test]
fn the_quick_tradeoff_prints_the_steady_state_column() {
    let out = scratch("quick");
    let o = Command::new(env!("CARGO_BIN_EXE_polytap"))
        .args(["tradeoff", "--quick", "--particles", "30", "--piles", "2"])
        .args(["--taps", "2", "--gammas", "4", "--steady-piles", "2"])
        .args(["--steady-taps", "3", "--steady-discard", "1"])
        .args(["--steady-gammas", "4", "--jobs", "2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: Tradeoff =
        serde_json::from_str(&std::fs::read_to_string(out.join("tradeoff.json")).unwrap()).unwrap();
    let quick = Design::quick();
    let st = t.steady.as_deref().expect("a steady-state part");
    assert_eq!(st.design.cells, quick.steady.as_deref().unwrap().cells);
    assert_eq!(t.design.cells, quick.cells);
    assert!(
        text.contains(
            "steady state (2 piles × 3 taps at Γ = [4.0], the first 1 discarded), φ − φ_ref × 10⁻³:"
        ),
        "{text}"
    );
    for c in &st.cells {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("  {}", c.label)))
            .unwrap_or_else(|| panic!("no line for {} in\n{text}", c.label));
        let e = &c.gammas[0].error;
        let shown = if c.is_reference {
            "Γ 4: 0;".to_string()
        } else {
            format!("Γ 4: {:+.1} ± {:.1};", e.mean * 1e3, e.half * 1e3)
        };
        assert!(line.contains(&shown), "{line} does not show {shown}");
        assert!(
            line.contains("within the paper's error: first taps ")
                && line.contains(", steady state "),
            "{line}"
        );
    }
}
