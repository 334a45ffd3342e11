//! Contract: bad input never crashes polytap and never costs the user a file. A catalogue of
//! bad inputs — scene keys and values, scene files, run directories, checkpoints, flags — each
//! run through the real binary: the exit code is 2 (a user mistake), stderr is one line that
//! names the problem (the needle), holds no panic or backtrace and stays short, and the
//! directory the command was pointed at is byte-identical afterwards (a new `--out` is not
//! created at all).
//!
//! And: every numeric scene key at the ends of its allowed range either is refused by
//! validation or runs (placement, a few steps, one tap) without a panic.
#![allow(clippy::float_arithmetic)]

mod common;
use common::bin;
use polytap::num::{Fx, Scalar};
use polytap::scene::{Scene, preset_text};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("bad_input", name)
}

/// The tiny preset with `key` (dotted path) set to `value` (a TOML value as text), or removed
/// when `value` is `None`.
fn tiny_with(key: &str, value: Option<&str>) -> String {
    tiny_with_all(&[(key, value)])
}

/// The tiny preset with several keys set or removed.
fn tiny_with_all(changes: &[(&str, Option<&str>)]) -> String {
    let mut t: toml::Table = preset_text("tiny").unwrap().parse().unwrap();
    for (key, value) in changes {
        let parts: Vec<&str> = key.split('.').collect();
        let mut at = &mut t;
        for p in &parts[..parts.len() - 1] {
            at = at
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .unwrap();
        }
        let last = parts[parts.len() - 1];
        match value {
            Some(v) => {
                let parsed: toml::Table = format!("x = {v}").parse().unwrap();
                at.insert(last.to_string(), parsed["x"].clone());
            }
            None => {
                at.remove(last);
            }
        }
    }
    toml::to_string(&t).unwrap()
}

/// Run polytap with `args` (`{dir}` replaced by the case's directory) and check the contract
/// (exit 2, one short line with `needle`, `dir` unchanged; under the watchdog).
fn expect_refused(name: &str, dir: &Path, args: &[String], needle: &str) {
    common::refusal::expect_refused_watching(bin(), name, dir, &[], args, 2, needle);
}

/// Scene keys and values: (case, key, value or None to remove it, needle).
const SCENE_CASES: &[(&str, &str, Option<&str>, &str)] = &[
    ("scalar unknown", "scalar", Some("\"f32\""), "scalar"),
    ("scalar not a string", "scalar", Some("5"), "scalar"),
    (
        "shape 2 sides",
        "particles.shape",
        Some("2"),
        "particles.shape",
    ),
    (
        "shape 65 sides",
        "particles.shape",
        Some("65"),
        "particles.shape",
    ),
    (
        "shape as a float",
        "particles.shape",
        Some("5.0"),
        "whole number of sides",
    ),
    (
        "shape as a bool",
        "particles.shape",
        Some("true"),
        "particles.shape",
    ),
    (
        "shape name",
        "particles.shape",
        Some("\"hexagon\""),
        "is not a shape",
    ),
    ("count 0", "particles.count", Some("0"), "particles.count"),
    (
        "count too many",
        "particles.count",
        Some("100001"),
        "particles.count",
    ),
    (
        "count not placeable",
        "particles.count",
        Some("20000"),
        "box.height",
    ),
    (
        "radius the old minimum, skin left at 0.01",
        "particles.radius",
        Some("0.0009765625"),
        "particles.skin",
    ),
    (
        "radius too small for Q32.32",
        "particles.radius",
        Some("0.05"),
        "moment of inertia",
    ),
    (
        "radius wider than the box",
        "particles.radius",
        Some("1000.0"),
        "box.width",
    ),
    (
        "radius nan",
        "particles.radius",
        Some("nan"),
        "particles.radius",
    ),
    (
        "skin negative",
        "particles.skin",
        Some("-0.1"),
        "particles.skin",
    ),
    (
        "skin > r/4",
        "particles.skin",
        Some("0.3"),
        "particles.skin",
    ),
    (
        "density 0",
        "particles.density",
        Some("0.0"),
        "particles.density",
    ),
    ("density 1e300", "particles.density", Some("1e300"), "1e300"),
    ("width 2.06", "box.width", Some("2.06"), "box.width"),
    ("width huge", "box.width", Some("1e6"), "box.width"),
    ("height 0", "box.height", Some("0.0"), "box.height"),
    ("wall skin 2", "box.wall_skin", Some("2.0"), "box.wall_skin"),
    ("gravity zero", "gravity.y", Some("0.0"), "gravity.y"),
    ("gravity up", "gravity.y", Some("1.0"), "gravity.y"),
    ("gravity 1e301", "gravity.x", Some("1e301"), "1e301"),
    (
        "friction negative",
        "materials.particle_particle.friction",
        Some("-1.0"),
        "friction",
    ),
    (
        "restitution > 1",
        "materials.particle_wall.restitution",
        Some("1.5"),
        "restitution",
    ),
    ("dt 0", "solver.dt", Some("0.0"), "solver.dt"),
    ("dt 1e-10", "solver.dt", Some("1e-10"), "1e-10"),
    ("dt 2", "solver.dt", Some("2.0"), "solver.dt"),
    (
        "velocity iterations 0",
        "solver.velocity_iterations",
        Some("0"),
        "velocity_iterations",
    ),
    (
        "position iterations 1001",
        "solver.position_iterations",
        Some("1001"),
        "position_iterations",
    ),
    (
        "slop negative",
        "solver.linear_slop",
        Some("-1.0"),
        "linear_slop",
    ),
    ("baumgarte 2", "solver.baumgarte", Some("2.0"), "baumgarte"),
    (
        "margin > radius",
        "solver.contact_margin",
        Some("5.0"),
        "contact_margin",
    ),
    (
        "max rotation 4",
        "solver.max_rotation",
        Some("4.0"),
        "max_rotation",
    ),
    ("solver kind", "solver.kind", Some("\"pgs\""), "solver.kind"),
    (
        "soft knob on 2.x",
        "solver.substeps",
        Some("4"),
        "soft-step knob",
    ),
    (
        "rest linear negative",
        "rest.linear",
        Some("-1.0"),
        "rest.linear",
    ),
    ("seed missing", "preparation.seed", None, "seed"),
    (
        "settle cap 0",
        "preparation.settle_step_cap",
        Some("0"),
        "settle_step_cap",
    ),
    (
        "taps per level 0",
        "protocol.taps_per_level",
        Some("0"),
        "taps_per_level",
    ),
    (
        "average more than tapped",
        "protocol.average_last",
        Some("4"),
        "average_last",
    ),
    ("step cap 0", "protocol.step_cap", Some("0"), "step_cap"),
    (
        "checkpoint every 0",
        "protocol.checkpoint_every",
        Some("0"),
        "checkpoint_every",
    ),
    (
        "levels empty",
        "protocol.levels",
        Some("[]"),
        "protocol.levels",
    ),
    (
        "level negative",
        "protocol.levels",
        Some("[-1.0]"),
        "protocol.levels",
    ),
    (
        "both ramp and levels",
        "protocol.ramp",
        Some("{ from = 1.0, to = 0.0, step = 0.5 }"),
        "both `ramp` and `levels`",
    ),
    ("unknown key", "particles.colour", Some("\"red\""), "colour"),
    ("unknown section", "foo.bar", Some("1"), "foo"),
    (
        "count as a string",
        "particles.count",
        Some("\"500\""),
        "count",
    ),
];

/// Scenes wrong in a combination of keys: (case, changes, needle).
type Changes = &'static [(&'static str, Option<&'static str>)];
const MULTI_CASES: &[(&str, Changes, &str)] = &[
    (
        "ramp step too small",
        &[
            ("protocol.levels", None),
            (
                "protocol.ramp",
                Some("{ from = 1.0, to = 0.0, step = 1e-12 }"),
            ),
        ],
        "protocol.ramp.step",
    ),
    (
        "radius too large for Q32.32 in a box that fits it",
        &[
            ("particles.radius", Some("30.0")),
            ("box.width", Some("1000.0")),
        ],
        "moment of inertia",
    ),
    (
        "a column whose area Q32.32 cannot hold",
        &[
            ("particles.radius", Some("90.0")),
            ("particles.density", Some("0.001")),
            ("particles.count", Some("100000")),
            ("box.width", Some("100000.0")),
            ("box.height", Some("100000.0")),
        ],
        "particles.count",
    ),
    (
        "gravity too weak for the step",
        &[("gravity.y", Some("-0.001")), ("solver.dt", Some("0.0005"))],
        "|gravity|",
    ),
    (
        "soft step with 0 substeps",
        &[
            ("solver.kind", Some("\"soft_step\"")),
            ("solver.substeps", Some("0")),
        ],
        "solver.substeps",
    ),
    (
        "soft step with a negative stiffness",
        &[
            ("solver.kind", Some("\"soft_step\"")),
            ("solver.contact_hertz", Some("-1.0")),
        ],
        "contact_hertz",
    ),
    (
        "soft step with a push-out slop beyond the radius",
        &[
            ("solver.kind", Some("\"soft_step\"")),
            ("solver.push_out_slop", Some("2.0")),
        ],
        "push_out_slop",
    ),
];

#[test]
fn bad_scenes_are_refused_with_one_line_and_no_file() {
    let root = scratch("scenes");
    let cases = SCENE_CASES
        .iter()
        .map(|(name, key, value, needle)| (*name, tiny_with(key, *value), *needle))
        .chain(
            MULTI_CASES
                .iter()
                .map(|(name, changes, needle)| (*name, tiny_with_all(changes), *needle)),
        );
    for (i, (name, text, needle)) in cases.enumerate() {
        let dir = root.join(format!("case{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("bad.toml"), text).unwrap();
        for cmd in [
            vec!["scene", "validate", "{dir}/bad.toml"],
            vec!["run", "--scene", "{dir}/bad.toml", "--out", "{dir}/out"],
        ] {
            let args: Vec<String> = cmd.iter().map(|s| s.to_string()).collect();
            expect_refused(name, &dir, &args, needle);
        }
    }
}

/// Scene files that are not scenes, and flags.
#[test]
fn bad_files_and_flags_are_refused_with_one_line_and_no_file() {
    let root = scratch("files");
    let long_value = format!("particles.shape = {:?}", "x".repeat(1_000_000));
    let cases: Vec<(&str, Option<String>, Vec<&str>, &str)> = vec![
        (
            "toml syntax",
            Some("scalar = \n[particles\n".into()),
            vec!["run", "--scene", "{dir}/s.toml", "--out", "{dir}/out"],
            "s.toml",
        ),
        (
            "empty scene",
            Some(String::new()),
            vec!["run", "--scene", "{dir}/s.toml", "--out", "{dir}/out"],
            "s.toml",
        ),
        (
            "a megabyte value is not echoed whole",
            Some(tiny_with(
                "particles.shape",
                Some(&format!("{:?}", "x".repeat(1_000_000))),
            )),
            vec!["scene", "validate", "{dir}/s.toml"],
            "1000000 characters",
        ),
        (
            "dotted key holding a megabyte",
            Some(long_value),
            vec!["scene", "validate", "{dir}/s.toml"],
            "s.toml",
        ),
        (
            "a megabyte key name is not echoed whole",
            Some(format!("{} = 1\n", "k".repeat(1_000_000))),
            vec!["scene", "validate", "{dir}/s.toml"],
            "s.toml",
        ),
        (
            "scene file missing",
            None,
            vec!["run", "--scene", "{dir}/none.toml", "--out", "{dir}/out"],
            "cannot read scene file",
        ),
        (
            "scene file is a directory",
            None,
            vec!["run", "--scene", "{dir}", "--out", "{dir}/out"],
            "cannot read scene file",
        ),
        (
            "preset unknown",
            None,
            vec!["run", "--preset", "nope", "--out", "{dir}/out"],
            "no preset named",
        ),
        (
            "preset and scene",
            Some(preset_text("tiny").unwrap().into()),
            vec![
                "run",
                "--preset",
                "tiny",
                "--scene",
                "{dir}/s.toml",
                "--out",
                "{dir}/out",
            ],
            "error",
        ),
        (
            "--shape 2",
            None,
            vec![
                "run",
                "--preset",
                "tiny",
                "--shape",
                "2",
                "--out",
                "{dir}/out",
            ],
            "shape",
        ),
        (
            "--max-wall a year and a day",
            None,
            vec![
                "run",
                "--preset",
                "tiny",
                "--max-wall",
                "367d",
                "--out",
                "{dir}/out",
            ],
            "at most 366d",
        ),
        (
            "--max-wall not a duration",
            None,
            vec![
                "run",
                "--preset",
                "tiny",
                "--max-wall",
                "soon",
                "--out",
                "{dir}/out",
            ],
            "--max-wall",
        ),
        (
            "--jobs 0",
            None,
            vec!["reproduce", "--jobs", "0", "--out", "{dir}/out"],
            "--jobs 0",
        ),
        (
            "--piles 0",
            None,
            vec!["reproduce", "--piles", "0", "--out", "{dir}/out"],
            "--piles = 0 is not a number of piles (allowed: 1 to 99)",
        ),
        (
            "--piles 100 for slurm",
            None,
            vec![
                "slurm",
                "--preset",
                "tiny",
                "--piles",
                "100",
                "--out",
                "{dir}/out",
            ],
            "--piles = 100 is not a number of piles (allowed: 1 to 99)",
        ),
        (
            "--realizations 100",
            None,
            vec![
                "reproduce",
                "--preset",
                "tiny",
                "--realizations",
                "100",
                "--out",
                "{dir}/out",
            ],
            "--realizations 100 is too many (allowed: 0 to 99)",
        ),
        (
            "--out is a file",
            Some(preset_text("tiny").unwrap().into()),
            vec!["run", "--preset", "tiny", "--out", "{dir}/s.toml"],
            "not a directory",
        ),
        (
            "--out cannot be created",
            None,
            vec![
                "run",
                "--preset",
                "tiny",
                "--out",
                "/proc/polytap-cannot-be-here",
            ],
            "cannot create the run directory",
        ),
        (
            "--out name too long",
            None,
            vec!["run", "--preset", "tiny", "--out", "{dir}/LONG"],
            "cannot create the run directory",
        ),
        (
            "figures from nowhere",
            None,
            vec!["figures", "--from", "{dir}/nowhere"],
            "nowhere",
        ),
    ];
    let long = "n".repeat(300);
    for (i, (name, file, args, needle)) in cases.into_iter().enumerate() {
        let dir = root.join(format!("case{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        if let Some(text) = file {
            std::fs::write(dir.join("s.toml"), text).unwrap();
        }
        let args: Vec<String> = args.iter().map(|s| s.replace("LONG", &long)).collect();
        expect_refused(name, &dir, &args, needle);
    }
}

/// A finished tiny run to damage, copied per case.
fn finished_run(root: &Path) -> PathBuf {
    let run = root.join("template");
    let o = bin()
        .args(["run", "--preset", "tiny", "--quiet", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// Run directories and checkpoints that cannot be continued.
#[test]
fn damaged_run_directories_are_refused_and_left_as_they_were() {
    let root = scratch("runs");
    let template = finished_run(&root);
    let ckpt = std::fs::read(template.join("checkpoint.bin")).unwrap();
    let other = {
        let d = root.join("other");
        let o = bin()
            .args(["run", "--preset", "tiny", "--seed", "2", "--quiet", "--out"])
            .arg(&d)
            .output()
            .unwrap();
        assert!(o.status.success());
        std::fs::read(d.join("checkpoint.bin")).unwrap()
    };
    type Damage = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Damage, Vec<&str>, &str)> = vec![
        (
            "run into a run without --force",
            Box::new(|_| {}),
            vec!["run", "--preset", "tiny", "--out", "{dir}"],
            "already holds a run",
        ),
        (
            "resume a directory that is no run",
            Box::new(|d| std::fs::remove_file(d.join("scene.toml")).unwrap()),
            vec!["run", "--resume", "{dir}"],
            "not a run directory",
        ),
        (
            "resume with checkpoint.bin a directory",
            Box::new(|d| {
                std::fs::remove_file(d.join("checkpoint.bin")).unwrap();
                std::fs::create_dir(d.join("checkpoint.bin")).unwrap();
            }),
            vec!["run", "--resume", "{dir}"],
            "cannot read the checkpoint",
        ),
        (
            "resume with a checkpoint cut inside its header",
            {
                let c = ckpt.clone();
                Box::new(move |d| std::fs::write(d.join("checkpoint.bin"), &c[..10]).unwrap())
            },
            vec!["run", "--resume", "{dir}"],
            "ends inside its header",
        ),
        (
            "resume with a checkpoint cut in its payload",
            {
                let c = ckpt.clone();
                Box::new(move |d| {
                    std::fs::write(d.join("checkpoint.bin"), &c[..c.len() - 100]).unwrap()
                })
            },
            vec!["run", "--resume", "{dir}"],
            "truncated",
        ),
        (
            "resume with a checkpoint that is not one",
            Box::new(|d| {
                std::fs::write(d.join("checkpoint.bin"), b"hello world, not a ckpt").unwrap()
            }),
            vec!["run", "--resume", "{dir}"],
            "not a polytap checkpoint",
        ),
        (
            "resume with a corrupted checkpoint",
            {
                let mut c = ckpt.clone();
                let n = c.len() - 7;
                c[n] ^= 0x55;
                Box::new(move |d| std::fs::write(d.join("checkpoint.bin"), &c).unwrap())
            },
            vec!["run", "--resume", "{dir}"],
            "corrupted",
        ),
        (
            "resume with another run's checkpoint",
            {
                let c = other.clone();
                Box::new(move |d| std::fs::write(d.join("checkpoint.bin"), &c).unwrap())
            },
            vec!["run", "--resume", "{dir}"],
            "checkpoint",
        ),
        (
            "resume with the checkpoint gone but rows kept",
            Box::new(|d| std::fs::remove_file(d.join("checkpoint.bin")).unwrap()),
            vec!["run", "--resume", "{dir}"],
            "is missing but",
        ),
        (
            "resume with an override",
            Box::new(|_| {}),
            vec!["run", "--resume", "{dir}", "--seed", "3"],
            "takes no overrides",
        ),
        (
            "resume a directory another run holds",
            Box::new(|d| {
                std::fs::write(d.join("run.lock"), format!("{}\n", std::process::id())).unwrap()
            }),
            vec!["run", "--resume", "{dir}"],
            "in use by another polytap run",
        ),
        (
            "resume with taps.csv edited",
            Box::new(|d| {
                let t = std::fs::read_to_string(d.join("taps.csv")).unwrap();
                let kept: Vec<&str> = t.lines().take(3).collect();
                std::fs::write(d.join("taps.csv"), kept.join("\n") + "\n").unwrap();
            }),
            vec!["run", "--resume", "{dir}"],
            "taps.csv",
        ),
        (
            "resume with scene.toml edited",
            Box::new(|d| {
                let t = std::fs::read_to_string(d.join("scene.toml")).unwrap();
                std::fs::write(d.join("scene.toml"), t.replace("seed = 1", "seed = 9")).unwrap();
            }),
            vec!["run", "--resume", "{dir}"],
            "checkpoint",
        ),
    ];
    for (i, (name, damage, args, needle)) in cases.into_iter().enumerate() {
        let dir = root.join(format!("case{i}"));
        copy_dir(&template, &dir);
        damage(&dir);
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        expect_refused(name, &dir, &args, needle);
    }
}

/// Numeric keys at the ends of their allowed ranges: refused by validation, or they run.
#[test]
fn every_numeric_key_at_its_extremes_is_refused_or_runs() {
    let keys: &[(&str, &str, &str)] = &[
        ("particles.count", "1", "100000"),
        ("particles.radius", "0.0009765625", "1024.0"),
        ("particles.skin", "0.0", "0.25"),
        ("particles.density", "1e-6", "1000.0"),
        ("box.width", "2.0", "100000.0"),
        ("box.height", "0.001", "100000.0"),
        ("box.wall_skin", "0.0", "1.0"),
        ("gravity.x", "-1000.0", "1000.0"),
        ("gravity.y", "-1000.0", "-0.001"),
        ("materials.particle_particle.friction", "0.0", "100.0"),
        ("materials.particle_particle.restitution", "0.0", "1.0"),
        ("materials.particle_wall.friction", "0.0", "100.0"),
        ("materials.particle_wall.restitution", "0.0", "1.0"),
        ("solver.dt", "1e-9", "1.0"),
        ("solver.velocity_iterations", "1", "1000"),
        ("solver.position_iterations", "0", "1000"),
        ("solver.linear_slop", "0.0", "10.0"),
        ("solver.baumgarte", "0.0", "1.0"),
        ("solver.max_linear_correction", "0.0", "10.0"),
        ("solver.restitution_threshold", "0.0", "10.0"),
        ("solver.contact_margin", "0.0", "1.0"),
        ("solver.max_translation", "1e-9", "100.0"),
        ("solver.max_rotation", "1e-9", "3.141592653589793"),
        ("rest.linear", "0.0", "1000.0"),
        ("rest.angular", "0.0", "1000.0"),
        ("rest.duration", "0.0", "1000.0"),
        ("preparation.settle_step_cap", "1", "100000000"),
        ("protocol.step_cap", "1", "100000000"),
        ("protocol.levels", "[0.0]", "[1000.0]"),
    ];
    let mut ran = 0;
    let mut refused = 0;
    for (key, lo, hi) in keys {
        for v in [lo, hi] {
            let text = tiny_with(key, Some(v));
            let scene = match Scene::from_toml(&text) {
                Ok(s) => s,
                Err(e) => {
                    let m = e.to_string();
                    assert!(!m.is_empty() && m.len() < 600, "{key} = {v}: {m}");
                    refused += 1;
                    continue;
                }
            };
            // Runs: placement, 50 steps and one short tap; a clean error is allowed, a panic
            // is not (the test would fail with it).
            let mut w = scene
                .session::<Fx>()
                .unwrap_or_else(|e| panic!("{key} = {v} validated but cannot be built: {e}"))
                .into_world();
            for _ in 0..50 {
                if w.step().is_err() {
                    break;
                }
            }
            let g = scene.protocol.levels.as_ref().map_or(2.0, |l| l[0]);
            let _ = polytap::protocol::tap::tap(&mut w, Fx::from_f64(g), 200, None);
            ran += 1;
        }
    }
    println!("{ran} settings ran, {refused} were refused");
    assert!(ran > 20 && refused > 3, "{ran} ran, {refused} refused");
}

/// A stdout that cannot be written (a full device) ends the command with one line and exit 1,
/// not `println!`'s panic.
#[test]
fn a_full_stdout_is_an_error_line_not_a_panic() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        println!("no /dev/full here; nothing to check");
        return;
    };
    let o = bin()
        .args(["scene", "show", "paper"])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
