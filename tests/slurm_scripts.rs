//! Contract: `polytap slurm` writes a complete, correct job array for a sweep without needing
//! Slurm (array size, time, partition, account, CPUs, the per-task script with --max-wall,
//! the dependent collect job), refuses bad options with exit 2, and when `sbatch` is missing
//! says so clearly, exits 1 and keeps every file it wrote; `polytap collect` reports every run
//! of a sweep that has not started. The run on a real Slurm is `tests/slurm/cluster_test.sh`.

mod common;
use common::bin;
use common::refusal::{WATCHDOG, expect_refused_watching, output_within, snapshot};
use std::path::{Path, PathBuf};
use std::process::Command;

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
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    for (args, needle) in [
        (vec!["--time", "soon"], "--time"),
        (
            vec!["--time", "00:01:00", "--max-wall", "2h"],
            "--max-wall is longer than --time",
        ),
        (vec!["--cpus-per-task", "0"], "(allowed: 1 to 256)"),
        (vec!["--cpus-per-task", "100000"], "(allowed: 1 to 256)"),
        (vec!["--cpus-per-task", "257"], "(allowed: 1 to 256)"),
        (vec!["--preset", "nope"], "no preset named"),
        (vec!["--shapes", "2"], "--shapes"),
        // Overflows u64 seconds: refused, not a panic or a wrapped time.
        (
            vec!["--time", "9999999999999999:00:00"],
            "(allowed: at most 366 days)",
        ),
        (
            vec!["--time", "367-00:00:00"],
            "(allowed: at most 366 days)",
        ),
        (vec!["--time", "99999999999999999999"], "at most 366 days"),
        (vec!["--time", "527041"], "(allowed: at most 366 days)"),
    ] {
        let mut a: Vec<String> = vec!["slurm".into()];
        a.extend(args.iter().map(|s| s.to_string()));
        a.extend(["--out".into(), "{dir}/out".into()]);
        expect_refused_watching(bin(), &format!("{args:?}"), &dir, &[], &a, 2, needle);
    }
    // 366 days exactly is allowed.
    let ok = dir.join("year");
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
        .args(["--time", "366-00:00:00", "--cpus-per-task", "256", "--out"])
        .arg(&ok)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep = std::fs::read_to_string(ok.join("slurm/sweep.sbatch")).unwrap();
    assert!(
        sweep.contains("#SBATCH --time=8784:00:00\n")
            && sweep.contains("#SBATCH --cpus-per-task=256\n"),
        "{sweep}"
    );
    let o = bin()
        .args(["collect", dir.join("out").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The tiny one-run sweep's arguments before the options under test.
fn tiny_sweep() -> Vec<String> {
    [
        "slurm",
        "--preset",
        "tiny",
        "--shapes",
        "4",
        "--realizations",
        "0",
    ]
    .map(String::from)
    .to_vec()
}

/// Every file named `pwned` anywhere under `dir`.
fn pwned_under(dir: &Path) -> Vec<PathBuf> {
    snapshot(dir)
        .into_keys()
        .filter(|p| p.file_name().is_some_and(|n| n == "pwned"))
        .collect()
}

/// The `#SBATCH` header of a script as (key, value) pairs, checking that it is one block
/// right after the `#!` line (sbatch stops reading directives at the first command, so a
/// directive after a command is silently dropped) and that every line of it has the strict
/// form `^#SBATCH --(job-name|time|cpus-per-task|partition|account|qos|array|output)=[^\s'"`$\\]+$`.
fn sbatch_header(name: &str, text: &str) -> Vec<(String, String)> {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("#!/usr/bin/env bash"), "{name}");
    let mut pairs = Vec::new();
    let mut ended = false;
    for l in lines {
        if let Some(rest) = l.strip_prefix("#SBATCH") {
            assert!(
                !ended,
                "{name}: a directive after the header: {l:?}\n{text}"
            );
            let (key, value) = rest
                .strip_prefix(" --")
                .and_then(|r| r.split_once('='))
                .unwrap_or_else(|| panic!("{name}: not `#SBATCH --key=value`: {l:?}"));
            assert!(
                [
                    "job-name",
                    "time",
                    "cpus-per-task",
                    "partition",
                    "account",
                    "qos",
                    "array",
                    "output"
                ]
                .contains(&key),
                "{name}: {l:?}"
            );
            assert!(
                !value.is_empty()
                    && !value
                        .chars()
                        .any(|c| c.is_whitespace() || "'\"`$\\".contains(c)),
                "{name}: {l:?}"
            );
            pairs.push((key.to_string(), value.to_string()));
        } else {
            ended = true;
        }
    }
    pairs
}

/// `bash` with nothing of this process's environment but a plain PATH, in `cwd`.
fn clean_bash(cwd: &Path) -> Command {
    let mut c = Command::new("bash");
    c.env_clear().env("PATH", "/usr/bin:/bin").current_dir(cwd);
    c
}

/// Issue 36: every value that reaches a generated script is checked against a strict grammar
/// (refused with exit 2, one short line naming the character and what is allowed, nothing
/// written), or single-quoted (`--binary`) — and the scripts, parsed back, do what they say
/// and nothing more.
#[test]
fn values_reaching_the_scripts_are_refused_or_quoted() {
    let dir = scratch("inject");
    std::fs::create_dir_all(&dir).unwrap();
    let long = "p".repeat(100_000);
    // (value, what the message says about it)
    let bad: [(&str, &str); 9] = [
        ("a\nb", "is \\n (U+000A), which"),
        ("a'b", "is ' (U+0027), which"),
        ("a\"b", "is \" (U+0022), which"),
        ("$(touch pwned)", "is $ (U+0024), which"),
        ("`touch pwned`", "is ` (U+0060), which"),
        ("a b", "is a space (U+0020), which"),
        ("a;b", "is ; (U+003B), which"),
        ("a%j", "is % (U+0025), which"),
        (&long, "(allowed: "),
    ];
    for flag in ["--partition", "--account", "--qos", "--out"] {
        for (v, said) in &bad {
            let mut args = tiny_sweep();
            if flag == "--out" {
                args.extend(["--out".into(), format!("{{dir}}/{v}")]);
            } else {
                args.extend([
                    "--out".into(),
                    "{dir}/out".into(),
                    flag.into(),
                    v.to_string(),
                ]);
            }
            let name = format!("{flag} {:?}", &v[..v.len().min(20)]);
            // The contract: exit 2, one short line naming the flag, nothing under dir.
            expect_refused_watching(
                bin(),
                &name,
                &dir,
                &[],
                &args,
                2,
                &format!("error: {flag} "),
            );
            // …and the line names the character and what is allowed.
            let args: Vec<String> = args
                .iter()
                .map(|a| a.replace("{dir}", dir.to_str().unwrap()))
                .collect();
            let mut c = bin();
            c.args(&args);
            let o = output_within(c, WATCHDOG).expect("hung");
            let e = String::from_utf8_lossy(&o.stderr);
            assert!(e.contains(said) && e.contains("(allowed: "), "{name}: {e}");
        }
    }
    // A control character in --binary (shown in task logs) is refused too.
    let mut args = tiny_sweep();
    args.extend(["--out".into(), "{dir}/out".into()]);
    args.extend(["--binary".into(), "{dir}/a\nb".into()]);
    expect_refused_watching(
        bin(),
        "--binary newline",
        &dir,
        &[],
        &args,
        2,
        "control character",
    );
    assert!(pwned_under(&dir).is_empty());

    // Accepted: a --binary whose path holds every shell metacharacter (it is single-quoted),
    // and names and a path at the edges of their grammars.
    let bindir = dir.join("it's \"q\" $(touch pwned) `touch pwned` x");
    std::fs::create_dir_all(&bindir).unwrap();
    let record = dir.join("argv");
    let recorder = bindir.join("recorder");
    std::fs::write(
        &recorder,
        format!(
            "#!/bin/sh\nprintf '%s\\0' \"$@\" > '{}'\n",
            record.display()
        ),
    )
    .unwrap();
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&recorder, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let out = dir.join("sweep-é,v2=1@a:b~c+d");
    let (partition, account, qos) = ("gpu,debug-2,a.b+c", "proj_42.x", &*"q".repeat(64));
    let o = bin()
        .args(tiny_sweep())
        .args(["--partition", partition, "--account", account, "--qos", qos])
        .args(["--time", "1-02:03:04", "--cpus-per-task", "3", "--out"])
        .arg(&out)
        .arg("--binary")
        .arg(&recorder)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out_abs = out.to_str().unwrap();
    let sl = out.join("slurm");
    for script in ["task.sh", "sweep.sbatch", "collect.sbatch"] {
        let o = clean_bash(&dir)
            .arg("-n")
            .arg(sl.join(script))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "bash -n {script}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let read = |f: &str| std::fs::read_to_string(sl.join(f)).unwrap();
    let want = |tail: &[(&str, String)]| -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = [
            ("job-name", "polytap".to_string()),
            ("time", "26:03:04".into()),
            ("cpus-per-task", "3".into()),
            ("partition", partition.into()),
            ("account", account.into()),
            ("qos", qos.to_string()),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
        v.extend(tail.iter().map(|(k, v)| (k.to_string(), v.clone())));
        v
    };
    assert_eq!(
        sbatch_header("sweep.sbatch", &read("sweep.sbatch")),
        want(&[
            ("array", "0-0".into()),
            ("output", format!("{out_abs}/slurm/logs/task_%A_%a.out")),
        ])
    );
    assert_eq!(
        sbatch_header("collect.sbatch", &read("collect.sbatch")),
        want(&[("output", format!("{out_abs}/slurm/logs/collect_%j.out"))])
    );
    let argv = || -> Vec<String> {
        let b = std::fs::read(&record).unwrap();
        let _ = std::fs::remove_file(&record);
        b.split(|&c| c == 0)
            .filter(|s| !s.is_empty())
            .map(|s| String::from_utf8(s.to_vec()).unwrap())
            .collect()
    };
    // Outside an array task the sweep script stops at once, having run nothing.
    let o = clean_bash(&dir)
        .arg(sl.join("sweep.sbatch"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("not inside a Slurm array task"), "{e}");
    assert!(
        !record.exists(),
        "sweep.sbatch ran the binary outside a task"
    );
    // Task 0 reads its line of tasks.tsv back and asks the binary for that run's status.
    let o = clean_bash(&dir)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .arg(sl.join("task.sh"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(argv(), ["status", &format!("{out_abs}/runs/n04")]);
    // The collect job runs exactly `BINARY collect OUT --resubmit`.
    let o = clean_bash(&dir)
        .arg(sl.join("collect.sbatch"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(argv(), ["collect", out_abs, "--resubmit"]);
    assert_eq!(pwned_under(&dir), Vec::<PathBuf>::new());
}

/// `--out new/.` and `--out x/../new/.` name `new` (the scripts say so), created.
#[test]
fn a_dotted_out_names_the_directory_it_makes() {
    let dir = scratch("dotted");
    std::fs::create_dir_all(&dir).unwrap();
    for (given, made) in [("new/.", "new"), ("x/../other/.", "other")] {
        let o = bin()
            .args(tiny_sweep())
            .args(["--out", given])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{given}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let collect = std::fs::read_to_string(dir.join(made).join("slurm/collect.sbatch")).unwrap();
        let abs = std::fs::canonicalize(dir.join(made)).unwrap();
        assert!(
            collect.contains(&format!(" collect '{}' --resubmit", abs.display())),
            "{given}: {collect}"
        );
    }
    assert!(!dir.join("x").exists());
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
