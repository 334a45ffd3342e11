//! Contract: `polytap reproduce` on the tiny preset (30 particles; pentagons, 14-gons and
//! disks, and one N = 14 fine realization, so every figure has data) writes every figure as a valid SVG and PNG of sensible size with the CSV
//! behind it (and the CSVs agree with the runs' levels.csv), writes the summary, and an
//! interrupted reproduce re-run with the same command resumes: finished runs are not touched,
//! finished taps are not recomputed, and the final data are byte-identical to an
//! uninterrupted reproduce with a different number of workers.

mod common;
use common::bin;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    common::scratch_path("reproduce", name)
}

const ARGS: [&str; 7] = [
    "reproduce",
    "--preset",
    "tiny",
    "--shapes",
    "5,14,disk",
    "--realizations",
    "1",
];

fn reproduce(out: &Path, jobs: &str) -> std::process::Output {
    bin()
        .args(ARGS)
        .args(["--jobs", jobs, "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

const RUNS: [&str; 4] = ["n05", "n14", "disk", "n14-fine-1"];

fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

#[test]
fn reproduce_writes_every_figure_and_the_summary() {
    let out = scratch("full");
    let o = reproduce(&out, "2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let figs = out.join("figures");
    for i in 1..=6 {
        let svg = std::fs::read_to_string(figs.join(format!("fig{i}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "fig{i}.svg is not an SVG document"
        );
        assert!(svg.len() > 5_000, "fig{i}.svg is only {} bytes", svg.len());
        assert!(svg.contains("<text"), "fig{i}.svg has no text");
        let png = std::fs::read(figs.join(format!("fig{i}.png"))).unwrap();
        let (w, h) = png_size(&png);
        assert!(w >= 1000 && h >= 600, "fig{i}.png is {w}×{h}");
        assert!(
            png.len() > 20_000,
            "fig{i}.png is only {} bytes (text and data missing?)",
            png.len()
        );
        assert!(figs.join(format!("fig{i}.csv")).exists());
    }
    // fig1.csv carries exactly the levels of the coarse runs it shows.
    let fig1 = std::fs::read_to_string(figs.join("fig1.csv")).unwrap();
    for run in ["n05", "disk"] {
        let levels =
            std::fs::read_to_string(out.join("runs").join(run).join("levels.csv")).unwrap();
        let from_levels: Vec<(String, String, String)> = levels
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[2].to_string(), f[1].to_string(), f[4].to_string())
            })
            .collect();
        let from_fig: Vec<(String, String, String)> = fig1
            .lines()
            .skip(1)
            .filter(|l| l.starts_with(&format!("{run},")))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[2].to_string(), f[3].to_string(), f[5].to_string())
            })
            .collect();
        assert!(!from_levels.is_empty());
        assert_eq!(
            from_fig, from_levels,
            "fig1.csv vs {run}/levels.csv (branch, Γ, mean φ)"
        );
    }
    // fig4.csv has the fine realization and the coarse N = 14; fig3.csv the 14-gons and disks.
    let fig4 = std::fs::read_to_string(figs.join("fig4.csv")).unwrap();
    assert!(
        fig4.lines().any(|l| l.starts_with("n14-fine-1,"))
            && fig4.lines().any(|l| l.starts_with("n14,"))
    );
    let fig3 = std::fs::read_to_string(figs.join("fig3.csv")).unwrap();
    assert!(
        fig3.lines().any(|l| l.starts_with("n14,")) && fig3.lines().any(|l| l.starts_with("disk,"))
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("## The paper's claims, tested")
            && summary.contains("pentagons")
            && summary.contains("disks")
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["shapes"].as_array().unwrap().len(), 3);
    assert!(json["claims"].as_array().unwrap().len() >= 8);
}

/// `--piles 2`: every coarse run twice (pile 2 from the seed + 10 000, named `-p2`), the
/// manifest recording each pile; the figures' curves are the piles' mean with the error
/// between them (a `piles` column), and the summary's errors come from the two piles.
#[test]
fn reproduce_with_two_piles_per_shape_shows_errors_between_piles() {
    let out = scratch("piles");
    let o = bin()
        .args([
            "reproduce",
            "--preset",
            "tiny",
            "--shapes",
            "5",
            "--realizations",
            "0",
            "--piles",
            "2",
        ])
        .args(["--jobs", "2", "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let runs = m["runs"].as_array().unwrap();
    let seed = |name: &str| {
        runs.iter().find(|r| r["name"] == name).unwrap()["seed"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(seed("n05-p2"), seed("n05") + 10_000);
    assert_eq!(
        runs.iter().find(|r| r["name"] == "n05-p2").unwrap()["pile"],
        2
    );
    let level_means = |run: &str| -> Vec<f64> {
        std::fs::read_to_string(out.join("runs").join(run).join("levels.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
            .collect()
    };
    let (a, b) = (level_means("n05"), level_means("n05-p2"));
    let fig1 = std::fs::read_to_string(out.join("figures/fig1.csv")).unwrap();
    assert!(fig1.lines().next().unwrap().ends_with(",piles"), "{fig1}");
    let rows: Vec<Vec<&str>> = fig1
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), a.len());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], "n05 ×2");
        assert_eq!(r[10], "2");
        let mean: f64 = r[5].parse().unwrap();
        assert!((mean - 0.5 * (a[i] + b[i])).abs() < 1e-9, "{r:?}");
        // The error between two piles: |a − b|/2 (at least the piles' own errors combined).
        let sem: f64 = r[6].parse().unwrap();
        assert!(sem >= 0.5 * (a[i] - b[i]).abs() - 1e-9, "{r:?}");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("2 piles per shape") && summary.contains("| pentagons | 2 |"),
        "{summary}"
    );
}

fn taps_rows(out: &Path, run: &str) -> usize {
    std::fs::read_to_string(out.join("runs").join(run).join("taps.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn an_interrupted_reproduce_resumes_without_recomputing() {
    let whole = scratch("whole");
    assert!(reproduce(&whole, "1").status.success());

    let out = scratch("cut");
    let mut child = bin()
        .args(ARGS)
        .args(["--jobs", "1", "--quiet", "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // With one worker the runs go in order: wait until the first is done and the second
    // has started, then interrupt.
    let t = Instant::now();
    while !(taps_rows(&out, "n05") == 6 && taps_rows(&out, "n14") >= 2) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "reproduce ended before it could be interrupted"
        );
        assert!(t.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3), "an interrupted reproduce exits 3");
    let first_json = std::fs::read(out.join("runs/n05/run.json")).unwrap();
    let partial = std::fs::read_to_string(out.join("runs/n14/taps.csv")).unwrap();
    let done_before = partial.lines().count() - 1;
    assert!(done_before < 6, "n14 was cut short ({done_before} taps)");

    let o = reproduce(&out, "2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The finished run was skipped, not redone.
    assert_eq!(
        std::fs::read(out.join("runs/n05/run.json")).unwrap(),
        first_json
    );
    // The interrupted run kept its taps and only computed the rest.
    let resumed = std::fs::read_to_string(out.join("runs/n14/taps.csv")).unwrap();
    assert!(resumed.starts_with(&partial[..partial.rfind('\n').unwrap() + 1]));
    let steps = |dir: &Path| -> u64 {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("runs/n14/run.json")).unwrap())
                .unwrap();
        v["steps_this_session"].as_u64().unwrap()
    };
    assert!(
        steps(&out) < steps(&whole),
        "the resumed run recomputed from scratch ({} vs {} steps)",
        steps(&out),
        steps(&whole)
    );
    // And the data are those of the uninterrupted reproduce (1 worker there, 2 here).
    for run in RUNS {
        for f in ["taps.csv", "levels.csv", "checkpoint.bin"] {
            assert_eq!(
                std::fs::read(out.join("runs").join(run).join(f)).unwrap(),
                std::fs::read(whole.join("runs").join(run).join(f)).unwrap(),
                "{run}/{f}"
            );
        }
    }
    for f in [
        "fig1.csv", "fig2.csv", "fig3.csv", "fig4.csv", "fig5.csv", "fig6.csv",
    ] {
        assert_eq!(
            std::fs::read(out.join("figures").join(f)).unwrap(),
            std::fs::read(whole.join("figures").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_reproduce_arguments_exit_2() {
    let out = scratch("bad");
    for (args, needle) in [
        (vec!["reproduce", "--preset", "nope"], "no preset named"),
        (vec!["reproduce", "--shapes", "4,hexagon"], "--shapes"),
        (vec!["reproduce", "--shapes", "2"], "--shapes"),
        (vec!["reproduce", "--jobs", "0"], "--jobs"),
        (
            vec!["reproduce", "--solver", "pgs"],
            "--solver \"pgs\" is not a solver",
        ),
        (
            vec!["reproduce", "--estimate", "--estimate-taps", "0"],
            "--estimate-taps",
        ),
        (
            vec!["reproduce", "--estimate", "--estimate-points", "101"],
            "--estimate-points",
        ),
    ] {
        let o = bin()
            .args(&args)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: {e}");
    }
    let o = bin()
        .args(["figures", "--from", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin()
        .args(["render", out.to_str().unwrap(), "--out", "/tmp/x.png"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn estimate_prints_the_cost_of_every_run_for_both_solvers_and_writes_nothing() {
    let out = scratch("estimate");
    let o = bin()
        .args(ARGS)
        .args([
            "--estimate",
            "--estimate-taps",
            "1",
            "--estimate-points",
            "2",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        text.contains("box2d_2x core-hours") && text.contains("soft_step core-hours"),
        "{text}"
    );
    for run in ["n05", "n14", "disk", "n14-fine-1", "**total**"] {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| {run} |")))
            .unwrap_or_else(|| panic!("no row for {run}: {text}"));
        // | run | taps | ms ± err | core-h | ms ± err | core-h |  (the total row: taps, two totals)
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let taps: u64 = cells[2].parse().unwrap();
        assert!(taps > 0, "{row}");
    }
    assert!(!out.exists(), "--estimate wrote {}", out.display());
}

#[test]
fn render_draws_a_pile_from_a_run_directory() {
    let out = scratch("render");
    let o = bin()
        .args([
            "run",
            "--preset",
            "tiny",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    for ext in ["svg", "png"] {
        let pic = out.join(format!("pile.{ext}"));
        let o = bin()
            .args([
                "render",
                out.to_str().unwrap(),
                "--out",
                pic.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&pic).unwrap();
        assert!(bytes.len() > 5_000);
        if ext == "png" {
            let (w, h) = png_size(&bytes);
            assert!(w > 500 && h > 300, "{w}×{h}");
        } else {
            let s = String::from_utf8(bytes).unwrap();
            assert!(
                s.contains("<polygon") && s.contains("φ = "),
                "the SVG shows particles and φ"
            );
        }
    }
    let o = bin()
        .args([
            "render",
            out.to_str().unwrap(),
            "--out",
            out.join("pile.jpg").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
