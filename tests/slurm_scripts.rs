//! Contract: `polytap slurm` writes a complete, correct job array for a sweep without needing
//! Slurm (array size, time, partition, account, CPUs, the per-task script with --max-wall,
//! the dependent collect job), refuses bad options with exit 2, and when `sbatch` is missing
//! says so clearly, exits 1 and keeps every file it wrote; `polytap collect` reports every run
//! of a sweep that has not started. The run on a real Slurm is `tests/slurm/cluster_test.sh`.

mod common;
use common::bin;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("slurm_scripts")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_array_scripts_carry_every_option() {
    let out = scratch("scripts");
    let o = bin()
        .args([
            "slurm",
            "--preset",
            "tiny",
            "--shapes",
            "3,4,disk",
            "--realizations",
            "1",
            "--partition",
            "gpu",
            "--account",
            "proj42",
        ])
        .args([
            "--time",
            "1-02:00:00",
            "--cpus-per-task",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("4-task array") && said.contains("sbatch --dependency=afterok:$jid"),
        "{said}"
    );
    let sweep = std::fs::read_to_string(out.join("slurm/sweep.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-3",
        "#SBATCH --time=26:00:00",
        "#SBATCH --partition=gpu",
        "#SBATCH --account=proj42",
        "#SBATCH --cpus-per-task=2",
        "task.sh",
    ] {
        assert!(
            sweep.contains(want),
            "sweep.sbatch lacks {want:?}:\n{sweep}"
        );
    }
    let collect = std::fs::read_to_string(out.join("slurm/collect.sbatch")).unwrap();
    assert!(
        collect.contains("collect")
            && collect.contains("--resubmit")
            && collect.contains("#SBATCH --account=proj42")
    );
    let task = std::fs::read_to_string(out.join("slurm/task.sh")).unwrap();
    // --time 26 h → --max-wall 26 h − 10 % = 84 240 s.
    assert!(task.contains("--max-wall 84240s"), "{task}");
    assert!(task.contains("--resume") && task.contains("--scene"));
    let tasks = std::fs::read_to_string(out.join("slurm/tasks.tsv")).unwrap();
    let names: Vec<&str> = tasks
        .lines()
        .map(|l| l.split('\t').nth(1).unwrap())
        .collect();
    assert_eq!(names, ["n03", "n04", "disk", "n14-fine-1"]);
    for l in tasks.lines() {
        let scene = l.split('\t').nth(2).unwrap();
        assert!(
            Path::new(scene).is_absolute() && Path::new(scene).exists(),
            "{scene}"
        );
    }
    // Nothing has run: collect lists every run as not started, exit 3.
    let o = bin()
        .args(["collect", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout)
            .matches("not started")
            .count(),
        4
    );
}

#[test]
fn a_missing_sbatch_is_a_clear_error_and_keeps_the_files() {
    let out = scratch("nosbatch");
    let empty = scratch("empty-path");
    std::fs::create_dir_all(&empty).unwrap();
    let o = bin()
        .args([
            "slurm",
            "--preset",
            "tiny",
            "--shapes",
            "4",
            "--realizations",
            "0",
            "--submit",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("cannot run sbatch") && e.contains("Nothing was submitted"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(out.join("slurm/sweep.sbatch").exists() && out.join("slurm/task.sh").exists());
}

#[test]
fn bad_slurm_options_exit_2() {
    let out = scratch("bad");
    for (args, needle) in [
        (vec!["--time", "soon"], "--time"),
        (
            vec!["--time", "00:01:00", "--max-wall", "2h"],
            "--max-wall is longer than --time",
        ),
        (vec!["--cpus-per-task", "0"], "--cpus-per-task"),
        (vec!["--preset", "nope"], "no preset named"),
        (vec!["--shapes", "2"], "--shapes"),
    ] {
        let o = bin()
            .arg("slurm")
            .args(&args)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: {e}");
    }
    let o = bin()
        .args(["collect", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// `--piles K` reaches the array: K tasks per coarse run and fine shape (pile k named `-p<k>`, its scene's
/// seed 10 000·(k − 1) above pile 1's), recorded in the sweep's manifest for `collect`.
#[test]
fn the_array_carries_k_piles_per_shape() {
    let out = scratch("piles");
    let o = bin()
        .args([
            "slurm",
            "--preset",
            "tiny",
            "--shapes",
            "4",
            "--realizations",
            "0",
        ])
        .args(["--piles", "3", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tasks = std::fs::read_to_string(out.join("slurm/tasks.tsv")).unwrap();
    let names: Vec<&str> = tasks
        .lines()
        .map(|l| l.split('\t').nth(1).unwrap())
        .collect();
    // The fine N = 14 shape: max(--realizations, K) realizations.
    assert_eq!(
        names,
        [
            "n04",
            "n04-p2",
            "n04-p3",
            "n14-fine-1",
            "n14-fine-2",
            "n14-fine-3"
        ],
        "{tasks}"
    );
    let seed = |name: &str| -> u64 {
        let t = std::fs::read_to_string(out.join(format!("slurm/scenes/{name}.toml"))).unwrap();
        let line = t
            .lines()
            .find(|l| l.trim_start().starts_with("seed"))
            .unwrap();
        line.split('=').nth(1).unwrap().trim().parse().unwrap()
    };
    assert_eq!(seed("n04-p3"), seed("n04") + 20_000);
    let m = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    assert!(m.contains("\"pile\": 3"), "{m}");
}
