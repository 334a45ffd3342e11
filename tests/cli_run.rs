//! Contract: `polytap run` writes a complete run directory (every file, every column), every
//! bad input is refused with exit code 2 and one line naming the problem, an existing run is
//! never overwritten without `--force`, an interrupted run (SIGINT, or SIGKILL) resumed with
//! `--resume` produces the same `taps.csv` bytes — every state hash — as an uninterrupted
//! run, and a corrupted, truncated or wrong-version checkpoint is refused and left untouched.

mod common;
use common::bin;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run polytap")
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli_run", name)
}

/// The quick preset's physics with few particles and a tiny schedule.
fn tiny_scene(dir: &Path, taps_per_level: u32, levels: &str) -> PathBuf {
    let quick = String::from_utf8(run(&["scene", "show", "quick"]).stdout).unwrap();
    let mut text: String = quick
        .lines()
        .map(|l| {
            if l.starts_with("count =") {
                "count = 40".to_string()
            } else if l.starts_with("width =") {
                // As the tiny preset: 40 particles in the paper's box are one layer, too thin
                // for φ (the guard would flag every tap); in a box 8 r wide they are not.
                "width = 8.0".to_string()
            } else if l.starts_with("taps_per_level =") {
                format!("taps_per_level = {taps_per_level}")
            } else if l.starts_with("average_last =") {
                "average_last = 2".to_string()
            } else if l.starts_with("checkpoint_every =") {
                "checkpoint_every = 2".to_string()
            } else if l.starts_with("levels =") {
                format!("levels = {levels}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    text.push('\n');
    let p = dir.join("tiny.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_run_writes_every_output_file_and_column() {
    let d = scratch("outputs");
    let scene = tiny_scene(&d, 3, "[3.0, 2.0, 3.0]");
    let out = d.join("run");
    let o = run(&[
        "run",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));

    let taps = std::fs::read_to_string(out.join("taps.csv")).unwrap();
    let mut lines = taps.lines();
    assert_eq!(
        lines.next().unwrap(),
        "tap,gamma,branch,level,phi,phi_area,height,steps,settled,hash,thin,sigma_xx,sigma_xy,sigma_yy"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 9);
    let expect = [
        ("3.0000", "down", 0),
        ("2.0000", "down", 1),
        ("3.0000", "up", 2),
    ];
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 14, "row {i}: {r:?}");
        assert_eq!(r[0].parse::<usize>().unwrap(), i + 1);
        let (g, b, l) = expect[i / 3];
        assert_eq!((r[1], r[2], r[3].parse::<usize>().unwrap()), (g, b, l));
        let phi: f64 = r[4].parse().unwrap();
        let phi_area: f64 = r[5].parse().unwrap();
        assert!(
            phi > 0.3 && phi < 1.0 && phi_area > 0.3 && phi_area < 1.0,
            "φ {phi}, φ_area {phi_area}"
        );
        assert!(r[6].parse::<f64>().unwrap() > 1.0, "height");
        assert!(r[7].parse::<u64>().unwrap() > 10, "steps");
        assert_eq!(r[8], "true", "settled");
        assert!(
            r[9].len() == 32 && r[9].chars().all(|c| c.is_ascii_hexdigit()),
            "hash {}",
            r[9]
        );
        assert_eq!(r[10], "false", "thin");
        let (sxx, syy): (f64, f64) = (r[11].parse().unwrap(), r[13].parse().unwrap());
        // Compressed both ways (in a box 8 r wide the walls carry part of the weight and the
        // horizontal stress can exceed the vertical one: measured σ_xx 2.05, σ_yy 1.87).
        assert!(
            sxx > 0.0 && syy > 0.0,
            "a resting pile is compressed: σ_xx {sxx}, σ_yy {syy}"
        );
        assert!(r[12].parse::<f64>().unwrap().abs() < sxx.max(syy), "σ_xy");
    }

    let levels = std::fs::read_to_string(out.join("levels.csv")).unwrap();
    let lv: Vec<&str> = levels.lines().collect();
    assert_eq!(
        lv[0],
        "level,gamma,branch,n,mean_phi,std_phi,sem_phi,mean_phi_area,std_phi_area,sem_phi_area,unsettled,tau_phi,sem_phi_corr,thin,mean_sigma_xx,mean_sigma_xy,mean_sigma_yy,mean_pressure,std_pressure,sem_pressure_corr"
    );
    assert_eq!(lv.len(), 4);
    for (i, l) in lv[1..].iter().enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 20);
        assert_eq!(f[13], "0", "no thin taps");
        let (sxx, syy, p): (f64, f64, f64) = (
            f[14].parse().unwrap(),
            f[16].parse().unwrap(),
            f[17].parse().unwrap(),
        );
        assert!(
            (p - (sxx + syy) / 2.0).abs() < 1e-6,
            "pressure = half the trace"
        );
        assert_eq!(f[0].parse::<usize>().unwrap(), i);
        assert_eq!(f[3], "2", "n = average_last settled taps");
        // The mean is the mean of the level's last two φ values in taps.csv.
        let phis: Vec<f64> = rows[i * 3 + 1..i * 3 + 3]
            .iter()
            .map(|r| r[4].parse().unwrap())
            .collect();
        let mean: f64 = f[4].parse().unwrap();
        assert!((mean - (phis[0] + phis[1]) / 2.0).abs() < 1e-9);
        for v in &f[4..10] {
            assert!(v.parse::<f64>().unwrap() >= 0.0);
        }
        assert_eq!(f[10], "0");
        // Two averaged taps are too few to see a correlation: τ = 1/2, corrected SEM = SEM.
        assert_eq!(f[11], "0.5000", "tau_phi");
        let (sem, sem_corr): (f64, f64) = (f[6].parse().unwrap(), f[12].parse().unwrap());
        assert!(
            (sem_corr - sem).abs() < 1e-9,
            "sem_phi_corr {sem_corr} vs sem_phi {sem}"
        );
    }

    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "done");
    assert_eq!(info["taps_done"], 9);
    assert_eq!(info["total_taps"], 9);
    assert_eq!(info["run_format"], 1);
    // `polytap status` reads the same file: exit 0 only for a finished run.
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", stderr(&st));
    assert!(
        String::from_utf8_lossy(&st.stdout).contains("done (9 taps)"),
        "{}",
        String::from_utf8_lossy(&st.stdout)
    );
    assert_eq!(info["unsettled_taps"], 0);
    assert_eq!(info["scalar"], "fixed");
    assert_eq!(info["scene"]["particles"]["count"], 40);
    for key in [
        "polytap_version",
        "git_commit",
        "build_profile",
        "config_hash",
        "fingerprint",
    ] {
        assert!(
            info[key].as_str().is_some_and(|s| !s.is_empty()),
            "run.json {key}"
        );
    }
    assert!(info["wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(info["steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(info["preparation_settled"].as_bool().unwrap());

    let scene_text = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    let resolved = polytap::scene::Scene::from_toml(&scene_text).unwrap();
    let bytes = std::fs::read(out.join("checkpoint.bin")).unwrap();
    let ck = polytap::state::checkpoint::decode(&bytes, &polytap::rundir::fingerprint(&resolved))
        .unwrap();
    assert_eq!(ck.taps_done, 9);
    assert_eq!(ck.world.bodies.len(), 40);
}

#[test]
fn the_quick_preset_runs_with_few_particles() {
    let d = scratch("quick");
    let out = d.join("run");
    let o = run(&[
        "run",
        "--preset",
        "quick",
        "--particles",
        "16",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let taps = std::fs::read_to_string(out.join("taps.csv")).unwrap();
    assert_eq!(taps.lines().count(), 1 + 108);
    let levels = std::fs::read_to_string(out.join("levels.csv")).unwrap();
    assert_eq!(levels.lines().count(), 1 + 9);
    // Not a terminal: plain progress lines on stderr, ending with the last tap.
    assert!(stderr(&o).contains("tap 108/108"), "{}", stderr(&o));
}

/// (arguments, scene edit, text the one-line error must contain)
#[test]
fn every_bad_input_exits_2_with_a_message_naming_the_problem() {
    let d = scratch("bad");
    let scene = tiny_scene(&d, 2, "[2.0]");
    let good = std::fs::read_to_string(&scene).unwrap();
    let out = d.join("out");
    let out_s = out.to_str().unwrap().to_string();
    let edit = |from: &str, to: &str| -> PathBuf {
        assert!(good.contains(from), "scene has no {from:?}");
        let p = d.join(format!(
            "edit-{}.toml",
            blake3_short(&(from.to_string() + to))
        ));
        std::fs::write(&p, good.replacen(from, to, 1)).unwrap();
        p
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--shape".into(),
                "2".into(),
            ],
            "--shape \"2\": 2 sides is out of range",
        ),
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--shape".into(),
                "65".into(),
            ],
            "3..=64",
        ),
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--shape".into(),
                "circle".into(),
            ],
            "--shape",
        ),
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--particles".into(),
                "0".into(),
            ],
            "particles.count",
        ),
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--scalar".into(),
                "f32".into(),
            ],
            "scalar",
        ),
        (vec!["--preset".into(), "nope".into()], "no preset named"),
        (
            vec![
                "--preset".into(),
                "quick".into(),
                "--max-wall".into(),
                "5124095576030431h".into(),
            ],
            "--max-wall",
        ),
        (
            vec!["--scene".into(), "/no/such/file.toml".into()],
            "cannot read scene file",
        ),
        (
            vec![
                "--scene".into(),
                edit("width = 8.0", "width = 1.5").display().to_string(),
            ],
            "box.width",
        ),
        (
            vec![
                "--scene".into(),
                edit(
                    "levels = [2.0]",
                    "ramp = { from = 0.0, to = 0.0, step = 1e-12 }",
                )
                .display()
                .to_string(),
            ],
            "protocol.ramp.step",
        ),
        (
            vec![
                "--scene".into(),
                edit("y = -1.0", "y = 1.0").display().to_string(),
            ],
            "gravity.y",
        ),
        (
            vec![
                "--scene".into(),
                edit("y = -1.0", "y = 0.0").display().to_string(),
            ],
            "gravity must point down",
        ),
        (
            vec![
                "--scene".into(),
                edit("friction = 0.5", "friction = -0.5")
                    .display()
                    .to_string(),
            ],
            "materials.particle_particle.friction",
        ),
        (
            vec![
                "--scene".into(),
                edit("restitution = 0.058", "restitution = 1.5")
                    .display()
                    .to_string(),
            ],
            "restitution",
        ),
        (
            vec![
                "--scene".into(),
                edit("kind = \"box2d_2x\"", "kind = \"pgs\"")
                    .display()
                    .to_string(),
            ],
            "solver.kind",
        ),
        (
            vec![
                "--scene".into(),
                edit(
                    "dt = 0.035355339059327376",
                    "dt = 0.035355339059327376\nsubsteps = 4",
                )
                .display()
                .to_string(),
            ],
            "solver.substeps: is a soft-step knob",
        ),
        (
            vec![
                "--scene".into(),
                edit("kind = \"box2d_2x\"", "kind = \"soft_step\"\nsubsteps = 0")
                    .display()
                    .to_string(),
            ],
            "solver.substeps",
        ),
        (
            vec![
                "--scene".into(),
                edit(
                    "kind = \"box2d_2x\"",
                    "kind = \"soft_step\"\ncontact_speed = 0",
                )
                .display()
                .to_string(),
            ],
            "solver.contact_speed",
        ),
        (
            vec![
                "--scene".into(),
                edit("dt = 0.035355339059327376", "dt = 0")
                    .display()
                    .to_string(),
            ],
            "solver.dt",
        ),
        (
            vec![
                "--scene".into(),
                edit("dt = 0.035355339059327376", "dt = -1.0")
                    .display()
                    .to_string(),
            ],
            "solver.dt",
        ),
        (
            vec![
                "--scene".into(),
                edit("levels = [2.0]", "levels = []").display().to_string(),
            ],
            "no taps",
        ),
        (
            vec![
                "--scene".into(),
                edit("levels = [2.0]", "").display().to_string(),
            ],
            "no schedule",
        ),
        (
            vec![
                "--scene".into(),
                edit("seed = 1", "seed = 1\nsede = 2").display().to_string(),
            ],
            "unknown field `sede`",
        ),
        (
            vec![
                "--scene".into(),
                edit("count = 40", "").display().to_string(),
            ],
            "missing field `count`",
        ),
        (
            vec![
                "--scene".into(),
                edit("count = 40", "count = \"many\"").display().to_string(),
            ],
            "line",
        ),
        (
            vec![
                "--scene".into(),
                edit("shape = 5", "shape = \"hexagon\"")
                    .display()
                    .to_string(),
            ],
            "particles.shape",
        ),
        (
            vec![
                "--scene".into(),
                edit("average_last = 2", "average_last = 5")
                    .display()
                    .to_string(),
            ],
            "protocol.average_last",
        ),
        (vec![], "give a scene"),
    ];
    for (mut args, needle) in cases {
        let mut full = vec!["run".to_string()];
        full.append(&mut args);
        if !full.iter().any(|a| a == "--out") && full.len() > 1 {
            full.push("--out".into());
            full.push(out_s.clone());
        }
        let refs: Vec<&str> = full.iter().map(|s| s.as_str()).collect();
        let o = run(&refs);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{full:?}: {e}");
        assert!(e.contains(needle), "{full:?}: expected {needle:?} in {e:?}");
        assert_eq!(
            e.trim_end().lines().count(),
            1,
            "{full:?}: more than one line: {e}"
        );
        assert!(!e.contains("panicked") && !e.contains("backtrace"), "{e}");
        assert!(!out.join("taps.csv").exists(), "{full:?} started a run");
    }
    // Missing --out.
    let o = run(&["run", "--preset", "quick"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"));
    // A duration that is not one.
    let o = run(&[
        "run",
        "--preset",
        "quick",
        "--out",
        &out_s,
        "--max-wall",
        "soon",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--max-wall"));
    // scene validate / show.
    let o = run(&[
        "scene",
        "validate",
        edit("width = 8.0", "width = 1.5").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("box.width"));
    let o = run(&["scene", "validate", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["scene", "show", "paper"]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("taps_per_level = 250")
    );
}

fn blake3_short(s: &str) -> String {
    polytap::state::StateHash::of(s.as_bytes()).to_string()[..12].to_string()
}

#[test]
fn an_existing_run_is_not_overwritten_without_force() {
    let d = scratch("exists");
    let scene = tiny_scene(&d, 2, "[2.0]");
    let out = d.join("run");
    let args = [
        "run",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    assert!(run(&args).status.success());
    let before = std::fs::read(out.join("taps.csv")).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("already holds a run") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(out.join("taps.csv")).unwrap(), before);
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(run(&forced).status.success());
    assert_eq!(
        std::fs::read(out.join("taps.csv")).unwrap(),
        before,
        "same scene, same bytes"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine",
        "--force touches only polytap's files"
    );
}

fn wait_for_rows(path: &Path, rows: usize, child: &mut Child) {
    let t = Instant::now();
    loop {
        let n = std::fs::read_to_string(path)
            .map(|s| s.lines().count().saturating_sub(1))
            .unwrap_or(0);
        if n >= rows {
            return;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {rows} taps"
        );
        assert!(t.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn interrupted_then_resumed(signal: &str) {
    let d = scratch(&format!("resume-{signal}"));
    let scene = tiny_scene(&d, 4, "[3.0, 2.0, 1.0]");
    let whole = d.join("whole");
    let s = scene.to_str().unwrap();
    let o = run(&[
        "run",
        "--scene",
        s,
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));

    let cut = d.join("cut");
    let mut child = bin()
        .args([
            "run",
            "--scene",
            s,
            "--out",
            cut.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_rows(&cut.join("taps.csv"), 5, &mut child);
    let k = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let status = child.wait().unwrap();
    if signal == "-INT" {
        assert_eq!(status.code(), Some(3), "interrupted runs exit 3");
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(cut.join("run.json")).unwrap()).unwrap();
        assert_eq!(info["status"], "interrupted");
        let st = run(&["status", cut.to_str().unwrap()]);
        assert_eq!(st.status.code(), Some(3), "an unfinished run: exit 3");
        assert!(String::from_utf8_lossy(&st.stdout).contains("interrupted: "));
    } else {
        assert!(!status.success());
    }
    let partial = std::fs::read_to_string(cut.join("taps.csv")).unwrap();
    assert!(partial.lines().count() - 1 < 12, "the run was cut short");

    let o = run(&["run", "--resume", cut.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(cut.join("taps.csv")).unwrap(),
        std::fs::read_to_string(whole.join("taps.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(cut.join("levels.csv")).unwrap(),
        std::fs::read(whole.join("levels.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(cut.join("checkpoint.bin")).unwrap(),
        std::fs::read(whole.join("checkpoint.bin")).unwrap()
    );
}

/// Ctrl-C while the deposit settles (3000 particles: several seconds of settling) stops the
/// run within a second or two, exit 3, run.json "interrupted", the lock released; while it
/// runs, a second run into the same directory is refused (the lock), changing nothing.
#[test]
fn a_signal_during_preparation_is_honoured_and_a_running_directory_is_locked() {
    let d = scratch("prep-signal");
    let out = d.join("run");
    let mut child = bin()
        .args([
            "run",
            "--preset",
            "quick",
            "--particles",
            "3000",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !out.join("run.json").exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(t.elapsed() < Duration::from_secs(60), "no run.json");
        std::thread::sleep(Duration::from_millis(20));
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "preparing");
    assert!(out.join("run.lock").exists());
    let o = run(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("in use by another polytap run"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "run",
        "--preset",
        "tiny",
        "--force",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        out.join("scene.toml").exists(),
        "--force did not touch a running run"
    );

    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let signalled = Instant::now();
    let status = child.wait().unwrap();
    let took = signalled.elapsed();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(took < Duration::from_secs(5), "took {took:?} to stop");
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "interrupted");
    assert_eq!(info["taps_done"], 0);
    assert!(!out.join("run.lock").exists(), "the lock outlived the run");
}

/// A run that fails while running (here: δt = 1 with the translation clamp lifted, which
/// throws a particle out of the box within a few steps of settling) exits 1 and leaves
/// run.json saying "failed" with the reason — never "running" or "preparing".
#[test]
fn a_failed_run_says_so_in_run_json() {
    let d = scratch("failed");
    let scene = d.join("s.toml");
    let text = String::from_utf8(run(&["scene", "show", "tiny"]).stdout).unwrap();
    let text = text
        .lines()
        .map(|l| {
            if l.starts_with("dt =") {
                "dt = 1.0".to_string()
            } else if l.starts_with("max_translation =") {
                "max_translation = 100.0".to_string()
            } else if l.starts_with("count =") {
                "count = 200".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&scene, text).unwrap();
    let out = d.join("run");
    let o = run(&[
        "run",
        "--scene",
        scene.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "failed", "{info}");
    let reason = info["error"].as_str().unwrap_or("");
    assert!(
        reason.contains("preparation") || reason.contains("tap"),
        "{reason}"
    );
    assert!(stderr(&o).contains(reason), "{} / {reason}", stderr(&o));
    assert!(!out.join("run.lock").exists());
}

#[test]
fn a_run_interrupted_by_sigint_resumes_to_the_same_hashes() {
    interrupted_then_resumed("-INT");
}

#[test]
fn a_run_killed_hard_resumes_to_the_same_hashes() {
    interrupted_then_resumed("-KILL");
}

#[test]
fn a_bad_checkpoint_is_refused_and_left_untouched() {
    let d = scratch("badckpt");
    let scene = tiny_scene(&d, 2, "[2.0]");
    let out = d.join("run");
    assert!(
        run(&[
            "run",
            "--scene",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet"
        ])
        .status
        .success()
    );
    let path = out.join("checkpoint.bin");
    let good = std::fs::read(&path).unwrap();
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (
            {
                let mut b = good.clone();
                let n = b.len();
                b[n - 10] ^= 0x40;
                b
            },
            "corrupted",
        ),
        (good[..good.len() - 100].to_vec(), "truncated"),
        (
            {
                let mut b = good.clone();
                b[8] = 99;
                b
            },
            "format version 99",
        ),
        (
            b"not a checkpoint at all".to_vec(),
            "not a polytap checkpoint",
        ),
        (Vec::new(), "not a polytap checkpoint"),
    ];
    for (bytes, needle) in cases {
        std::fs::write(&path, &bytes).unwrap();
        let taps_before = std::fs::read(out.join("taps.csv")).unwrap();
        let o = run(&["run", "--resume", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(needle),
            "expected {needle:?} in {}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read(&path).unwrap(),
            bytes,
            "the checkpoint must be left as it was"
        );
        assert_eq!(std::fs::read(out.join("taps.csv")).unwrap(), taps_before);
    }
    // A checkpoint of a different scene (another seed) is refused by its fingerprint.
    let other = d.join("other");
    assert!(
        run(&[
            "run",
            "--scene",
            scene.to_str().unwrap(),
            "--seed",
            "7",
            "--out",
            other.to_str().unwrap(),
            "--quiet"
        ])
        .status
        .success()
    );
    std::fs::copy(other.join("checkpoint.bin"), &path).unwrap();
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("different engine or scene"),
        "{}",
        stderr(&o)
    );
    // Resume takes no overrides.
    let o = run(&["run", "--resume", out.to_str().unwrap(), "--seed", "3"]);
    assert_eq!(o.status.code(), Some(2));
    // And a directory that is not a run.
    let o = run(&["run", "--resume", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a run directory"), "{}", stderr(&o));
}

/// Resuming a finished run is a no-op: nothing placed, nothing rewritten (run.json keeps the
/// steps and wall time of the run that did the work).
#[test]
fn a_finished_run_resumed_changes_nothing() {
    let d = scratch("finished-resume");
    let out = d.join("run");
    let o = run(&[
        "run",
        "--preset",
        "tiny",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = common::refusal::snapshot(&out);
    let t = Instant::now();
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("already finished"), "{}", stderr(&o));
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    assert_eq!(
        common::refusal::snapshot(&out),
        before,
        "the directory changed"
    );
}

/// `status` tells "no run here" (exit 2) from "not started" (3), and a damaged run.json
/// (3, "unreadable", resumable) from a failed run (1).
#[test]
fn status_tells_no_run_from_not_started_and_damaged_from_failed() {
    let d = scratch("status-kinds");
    let done = d.join("done");
    let o = run(&[
        "run",
        "--preset",
        "tiny",
        "--quiet",
        "--out",
        done.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info = std::fs::read_to_string(done.join("run.json")).unwrap();
    let with_status = |name: &str, status: &str| {
        let dir = d.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["scene.toml", "taps.csv", "levels.csv", "checkpoint.bin"] {
            std::fs::copy(done.join(f), dir.join(f)).unwrap();
        }
        let text = info.replace("\"status\": \"done\"", &format!("\"status\": \"{status}\""));
        assert!(text.contains(status));
        std::fs::write(dir.join("run.json"), text).unwrap();
        dir
    };
    let failed = with_status("failed", "failed");
    let partial = with_status("partial", "interrupted");
    let damaged = with_status("damaged", "done");
    std::fs::write(damaged.join("run.json"), "garbage").unwrap();
    let file = done.join("taps.csv");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let scene_only = d.join("scene-only");
    std::fs::create_dir_all(&scene_only).unwrap();
    std::fs::copy(done.join("scene.toml"), scene_only.join("scene.toml")).unwrap();
    let cases: Vec<(&str, PathBuf, i32, &str)> = vec![
        ("missing", d.join("nowhere"), 2, "no run here"),
        ("a file", file, 2, "no run here"),
        ("an empty directory", empty, 2, "no run here"),
        ("scene.toml only", scene_only, 3, "not started"),
        ("run.json garbage", damaged.clone(), 3, "unreadable"),
        ("failed", failed, 1, "failed"),
        ("done", done, 0, "done"),
        ("partial", partial, 3, "interrupted"),
    ];
    for (name, dir, code, needle) in cases {
        let o = run(&["status", dir.to_str().unwrap()]);
        let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
        assert_eq!(o.status.code(), Some(code), "{name}: {all}");
        assert!(all.contains(needle), "{name}: {all}");
        if code == 2 {
            common::refusal::assert_one_error_line(name, &stderr(&o), needle);
        }
    }
    // The damaged run.json's counts come from taps.csv (6 of the tiny preset's 6 taps), and
    // it resumes.
    let o = run(&["status", damaged.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("6/6 taps"));
}
