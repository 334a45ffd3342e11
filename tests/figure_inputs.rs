//! Contract: figures are drawn from finished sets of runs only. `figures` (and `collect`, and
//! `reproduce`'s own report) refuse a set with an unfinished run, a run counted twice, an
//! unreadable run.json or a planned run missing — exit 2, naming the run, nothing written —
//! and `figures --partial` draws it as a draft marked on every figure and atop the summary.
//! Run directories the sweep's plan does not list are left out with a note.

mod common;
use common::bin;
use common::refusal::expect_refused_watching;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("figure_inputs", name)
}

/// A finished tiny sweep of two shapes.
fn sweep(root: &Path) -> PathBuf {
    let s = root.join("template");
    let o = bin()
        .args([
            "reproduce",
            "--preset",
            "tiny",
            "--shapes",
            "4,disk",
            "--realizations",
            "0",
        ])
        .args(["--quiet", "--jobs", "1", "--out"])
        .arg(&s)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    s
}

/// Keep the header and the first `k` rows of a run's taps.csv.
fn keep_taps(run: &Path, k: usize) {
    let p = run.join("taps.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let kept: Vec<&str> = text.lines().take(k + 1).collect();
    std::fs::write(&p, kept.join("\n") + "\n").unwrap();
}

type Damage = fn(&Path);

const CASES: &[(&str, Damage, &str)] = &[
    (
        "an unfinished run",
        |s| keep_taps(&s.join("runs/n04"), 5),
        "n04 is unfinished (5 of",
    ),
    (
        "an unreadable run.json",
        |s| std::fs::write(s.join("runs/disk/run.json"), "{ garbage").unwrap(),
        "disk: run.json is unreadable",
    ),
    (
        "a planned run missing",
        |s| std::fs::remove_dir_all(s.join("runs/disk")).unwrap(),
        "disk is in the sweep's plan but has no run directory",
    ),
    (
        "a run counted twice (no plan)",
        |s| {
            std::fs::remove_file(s.join("sweep.json")).unwrap();
            common::copy_tree(&s.join("runs/n04"), &s.join("runs/n04-copy"));
        },
        "n04-copy is the same scene as n04",
    ),
];

#[test]
fn figures_refuse_unfinished_duplicated_and_unreadable_runs() {
    let root = scratch("refuse");
    let template = sweep(&root);
    for (i, (name, damage, needle)) in CASES.iter().enumerate() {
        let s = root.join(format!("case{i}"));
        common::copy_tree(&template, &s);
        damage(&s);
        let out = root.join(format!("out{i}"));
        let args: Vec<String> = ["figures", "--from", s.to_str().unwrap(), "--out"]
            .iter()
            .map(|a| a.to_string())
            .chain([out.to_str().unwrap().to_string()])
            .collect();
        expect_refused_watching(bin(), name, &s, &[&out], &args, 2, needle);
        // In place (the sweep's own report, as reproduce and collect write it): refused too.
        let args = ["figures", "--from", s.to_str().unwrap()].map(String::from);
        expect_refused_watching(bin(), name, &s, &[], &args, 2, needle);

        // --partial: drawn, and marked as a draft everywhere.
        let o = bin()
            .args(["figures", "--partial", "--from"])
            .arg(&s)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
        assert!(
            md.lines().next().unwrap().contains("PARTIAL DRAFT"),
            "{name}: {md}"
        );
        assert!(
            md.contains(needle),
            "{name}: the summary does not name the problem"
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let partial = json["partial"]
            .as_array()
            .expect("summary.json lists the problems");
        assert!(
            partial.iter().any(|p| p.as_str().unwrap().contains(needle)),
            "{name}: {partial:?}"
        );
        for k in 1..=6 {
            let svg = std::fs::read_to_string(out.join(format!("figures/fig{k}.svg"))).unwrap();
            assert!(
                svg.contains("PARTIAL DRAFT"),
                "{name}: fig{k}.svg is not marked"
            );
        }
    }
    // A finished set: no mark, no `partial` in summary.json, with or without --partial.
    let out = root.join("clean");
    let o = bin()
        .args(["figures", "--partial", "--from"])
        .arg(&template)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(!md.contains("PARTIAL"), "{md}");
    let json = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(!json.contains("\"partial\""));
    assert_eq!(
        std::fs::read(out.join("summary.md")).unwrap(),
        std::fs::read(template.join("summary.md")).unwrap(),
        "figures of a finished set are reproduce's own"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// A run directory copied into a planned sweep is left out with a note: the figures and the
/// summary are the plan's runs' alone (collect and figures alike).
#[test]
fn runs_outside_the_plan_are_left_out_with_a_note() {
    let root = scratch("plan");
    let template = sweep(&root);
    let s = root.join("extra");
    common::copy_tree(&template, &s);
    common::copy_tree(&s.join("runs/n04"), &s.join("runs/n04-extra"));
    for args in [
        vec![
            "figures".to_string(),
            "--from".into(),
            s.to_str().unwrap().into(),
        ],
        vec!["collect".to_string(), s.to_str().unwrap().into()],
    ] {
        let o = bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {err}");
        assert!(err.contains("n04-extra"), "{args:?}: no note in {err}");
        for f in ["summary.md", "figures/fig1.csv", "figures/fig5.csv"] {
            assert_eq!(
                std::fs::read(s.join(f)).unwrap(),
                std::fs::read(template.join(f)).unwrap(),
                "{args:?}: {f} changed"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
