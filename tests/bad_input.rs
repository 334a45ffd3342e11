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
        common::copy_tree(&template, &dir);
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

/// A finished tiny run with states stored every 2 taps (for export and render).
fn finished_run_with_states(root: &Path) -> PathBuf {
    let run = root.join("template");
    let o = bin()
        .args([
            "run",
            "--preset",
            "tiny",
            "--states-every",
            "2",
            "--quiet",
            "--out",
        ])
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run
}

/// A finished tiny sweep (one shape) with its figures (for figures and reproduce).
fn finished_sweep(root: &Path) -> PathBuf {
    let sweep = root.join("sweep");
    let o = bin()
        .args([
            "reproduce",
            "--preset",
            "tiny",
            "--shapes",
            "4",
            "--realizations",
            "0",
        ])
        .args(["--quiet", "--jobs", "1", "--out"])
        .arg(&sweep)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    sweep
}

/// What a special node in an output case is.
#[derive(Clone, Copy, Debug)]
enum Node {
    Fifo,
    Socket,
    LinkToDevNull,
    /// A character device made for the test (mknod; only as root).
    Device,
    Directory,
}

/// Make `node` at `p`; false when it cannot be made here (a device when not root).
fn make_node(node: Node, p: &Path, keep: &mut Vec<std::os::unix::net::UnixListener>) -> bool {
    use std::os::unix::ffi::OsStrExt;
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
    match node {
        Node::Fifo => unsafe { libc::mkfifo(c.as_ptr(), 0o644) == 0 },
        Node::Socket => match std::os::unix::net::UnixListener::bind(p) {
            Ok(l) => {
                keep.push(l);
                true
            }
            Err(_) => false,
        },
        Node::LinkToDevNull => std::os::unix::fs::symlink("/dev/null", p).is_ok(),
        // The device numbers of /dev/null (1, 3): harmless if anything wrote to it.
        Node::Device => unsafe {
            libc::geteuid() == 0
                && libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o644, libc::makedev(1, 3)) == 0
        },
        Node::Directory => std::fs::create_dir(p).is_ok(),
    }
}

/// Outputs never replace what they must not: every writing command, pointed at a FIFO, a
/// socket, a symlink to /dev/null, a character device or a directory, is refused with exit
/// 2 and one line — before any work — and the node is still what it was (type, device
/// number, link target); so is every file of the directories involved.
#[test]
fn special_nodes_as_outputs_are_refused_and_left_as_they_were() {
    let root = scratch("special-outputs");
    let run = finished_run_with_states(&root);
    let sweep = finished_sweep(&root);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let mut made = 0;
    let mut keep = Vec::new();
    for node in [
        Node::Fifo,
        Node::Socket,
        Node::LinkToDevNull,
        Node::Device,
        Node::Directory,
    ] {
        // (command, where the node goes, args with {node})
        let cases: Vec<(&str, PathBuf, Vec<String>)> = vec![
            (
                "export --xyz",
                root.join(format!("{node:?}/out.xyz")),
                vec!["export".into(), s(&run), "--xyz".into(), "{node}".into()],
            ),
            (
                "render --out",
                root.join(format!("{node:?}/pic.png")),
                vec!["render".into(), s(&run), "--out".into(), "{node}".into()],
            ),
            (
                "render --movie --out",
                root.join(format!("{node:?}/movie.png")),
                vec![
                    "render".into(),
                    s(&run),
                    "--movie".into(),
                    "--tap".into(),
                    "2".into(),
                    "--frames".into(),
                    "2".into(),
                    "--out".into(),
                    "{node}".into(),
                ],
            ),
            (
                "figures: fig1.svg",
                root.join(format!("{node:?}/figs/figures/fig1.svg")),
                vec![
                    "figures".into(),
                    "--from".into(),
                    s(&sweep),
                    "--out".into(),
                    s(&root.join(format!("{node:?}/figs"))),
                ],
            ),
            (
                "figures: summary.md",
                root.join(format!("{node:?}/figs2/summary.md")),
                vec![
                    "figures".into(),
                    "--from".into(),
                    s(&sweep),
                    "--out".into(),
                    s(&root.join(format!("{node:?}/figs2"))),
                ],
            ),
            (
                "reproduce: sweep.json",
                root.join(format!("{node:?}/rep/sweep.json")),
                vec![
                    "reproduce".into(),
                    "--preset".into(),
                    "tiny".into(),
                    "--shapes".into(),
                    "4".into(),
                    "--realizations".into(),
                    "0".into(),
                    "--quiet".into(),
                    "--out".into(),
                    s(&root.join(format!("{node:?}/rep"))),
                ],
            ),
            (
                "slurm: task.sh",
                root.join(format!("{node:?}/sl/slurm/task.sh")),
                vec![
                    "slurm".into(),
                    "--preset".into(),
                    "tiny".into(),
                    "--binary".into(),
                    "/bin/true".into(),
                    "--out".into(),
                    s(&root.join(format!("{node:?}/sl"))),
                ],
            ),
            (
                "tradeoff: tradeoff.md",
                root.join(format!("{node:?}/tr/tradeoff.md")),
                vec![
                    "tradeoff".into(),
                    "--quick".into(),
                    "--quiet".into(),
                    "--out".into(),
                    s(&root.join(format!("{node:?}/tr"))),
                ],
            ),
        ];
        for (what, at, args) in cases {
            if !make_node(node, &at, &mut keep) {
                println!("{what}: {node:?} row skipped: cannot make one here (not root)");
                continue;
            }
            made += 1;
            let args: Vec<String> = args.iter().map(|a| a.replace("{node}", &s(&at))).collect();
            let name = format!("{what} at a {node:?}");
            common::refusal::expect_refused_watching(
                bin(),
                &name,
                at.parent().unwrap(),
                &[&at, &run, &sweep],
                &args,
                2,
                "",
            );
        }
    }
    assert!(made >= 32, "only {made} rows could be made");
    let _ = std::fs::remove_dir_all(&root);
}

/// Outputs never land in a run's own files: a run-owned name, anything under a run's states/,
/// or a run directory as another command's --out is refused with exit 2; the run unchanged.
/// Files of the user's beside a run stay allowed (the last rows).
#[test]
fn run_owned_targets_are_refused_and_the_run_left_as_it_was() {
    let root = scratch("run-owned");
    let run = finished_run_with_states(&root);
    let r = run.to_str().unwrap().to_string();
    let a = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    let j = |f: &str| format!("{r}/{f}");
    let rows: Vec<(&str, Vec<String>, &str)> = vec![
        (
            "xyz over taps.csv",
            a(&["export", &r, "--xyz", &j("taps.csv")]),
            "belongs to the run",
        ),
        (
            "xyz over checkpoint.bin",
            a(&["export", &r, "--xyz", &j("checkpoint.bin")]),
            "belongs to the run",
        ),
        (
            "xyz over run.json",
            a(&["export", &r, "--xyz", &j("run.json")]),
            "belongs to the run",
        ),
        (
            "xyz over scene.toml",
            a(&["export", &r, "--xyz", &j("scene.toml")]),
            "belongs to the run",
        ),
        (
            "xyz over states/index.csv",
            a(&["export", &r, "--xyz", &j("states/index.csv")]),
            "belongs to the run",
        ),
        (
            "xyz into states/",
            a(&["export", &r, "--xyz", &j("states/new.xyz")]),
            "belongs to the run",
        ),
        (
            "render into states/",
            a(&["render", &r, "--out", &j("states/x.png")]),
            "belongs to the run",
        ),
        (
            "render over levels.csv",
            a(&["render", &r, "--out", &j("levels.svg")]),
            "",
        ),
        (
            "figures into the run itself",
            a(&["figures", "--from", &r]),
            "directory of one run",
        ),
        (
            "figures --out the run",
            a(&["figures", "--from", &r, "--out", &r]),
            "directory of one run",
        ),
        (
            "tradeoff into states/",
            a(&["tradeoff", "--quick", "--out", &j("states")]),
            "inside the run",
        ),
        (
            "tradeoff --out the run",
            a(&["tradeoff", "--quick", "--out", &r]),
            "directory of one run",
        ),
        (
            "reproduce --out the run",
            a(&["reproduce", "--preset", "tiny", "--out", &r]),
            "directory of one run",
        ),
        (
            "reproduce into states/",
            a(&["reproduce", "--preset", "tiny", "--out", &j("states/x")]),
            "inside the run",
        ),
        (
            "slurm --out the run",
            a(&["slurm", "--preset", "tiny", "--out", &r]),
            "directory of one run",
        ),
        (
            "run --out states/",
            a(&["run", "--preset", "tiny", "--out", &j("states")]),
            "inside the run",
        ),
        (
            "run --out states/x",
            a(&["run", "--preset", "tiny", "--out", &j("states/x")]),
            "inside the run",
        ),
    ];
    for (name, args, needle) in rows {
        if needle.is_empty() {
            // Allowed: a picture of the user's beside the run (not a run file).
            let o = bin().args(&args).output().unwrap();
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            std::fs::remove_file(j("levels.svg")).unwrap();
            continue;
        }
        common::refusal::expect_refused_watching(bin(), name, &run, &[], &args, 2, needle);
    }
    let o = bin()
        .args(["export", &r, "--xyz", &j("states.xyz")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&root);
}

/// Path mistakes are exit 2 in every command (a missing directory, a path through a file,
/// /proc), with nothing created.
#[test]
fn path_mistakes_exit_2_in_every_command() {
    let root = scratch("path-mistakes");
    let run = finished_run_with_states(&root);
    let sweep = finished_sweep(&root);
    let r = run.to_str().unwrap().to_string();
    let sw = sweep.to_str().unwrap().to_string();
    std::fs::write(root.join("afile"), "x").unwrap();
    let f = root.join("afile").to_str().unwrap().to_string();
    let a = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    let nodir = format!("{}/nodir/x.png", root.display());
    let rows: Vec<(&str, Vec<String>, &str)> = vec![
        (
            "render into a missing dir",
            a(&["render", &r, "--out", &nodir]),
            "does not exist",
        ),
        (
            "export into a missing dir",
            a(&["export", &r, "--xyz", &nodir.replace(".png", ".xyz")]),
            "does not exist",
        ),
        (
            "render through a file",
            a(&["render", &r, "--out", &format!("{f}/x.png")]),
            "not a directory",
        ),
        (
            "figures --out /proc/x",
            a(&["figures", "--from", &sw, "--out", "/proc/polytap-x"]),
            "/proc/polytap-x",
        ),
        (
            "figures --out through a file",
            a(&["figures", "--from", &sw, "--out", &format!("{f}/o")]),
            "not a directory",
        ),
        (
            "tradeoff --out /proc/x",
            a(&["tradeoff", "--quick", "--out", "/proc/polytap-x"]),
            "/proc/polytap-x",
        ),
        (
            "reproduce --out /proc/x",
            a(&[
                "reproduce",
                "--preset",
                "tiny",
                "--shapes",
                "4",
                "--realizations",
                "0",
                "--out",
                "/proc/polytap-x",
            ]),
            "/proc/polytap-x",
        ),
        (
            "reproduce --out a file",
            a(&["reproduce", "--preset", "tiny", "--out", &f]),
            "not a directory",
        ),
        (
            "run --out a file",
            a(&["run", "--preset", "tiny", "--out", &f]),
            "",
        ),
    ];
    for (name, args, needle) in rows {
        common::refusal::expect_refused_watching(bin(), name, &root, &[], &args, 2, needle);
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// `--out new/.` and `--out x/../new/.` name the directory `new` (they were refused with "No
/// such file").
#[test]
fn dot_and_dot_dot_in_a_new_out_are_accepted() {
    let root = scratch("dots");
    std::fs::create_dir(root.join("x")).unwrap();
    for (out, made) in [("new/.", "new"), ("x/../new2/.", "new2")] {
        let o = bin()
            .current_dir(&root)
            .args(["run", "--preset", "tiny", "--quiet", "--out", out])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{out}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(root.join(made).join("run.json").is_file(), "{out}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// A full or closed stderr is not a panic: the error is lost, the exit code still says 2.
#[test]
fn a_full_or_closed_stderr_is_not_a_panic() {
    use std::os::unix::process::CommandExt;
    let root = scratch("stderr");
    let out = root.join("o");
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let o = bin()
            .args(["run", "--preset", "nope", "--out"])
            .arg(&out)
            .stderr(full)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "stderr on /dev/full");
    }
    let mut c = bin();
    c.args(["run", "--preset", "nope", "--out"]).arg(&out);
    // SAFETY: close(2) in the child before exec; async-signal-safe.
    unsafe {
        c.pre_exec(|| {
            libc::close(2);
            Ok(())
        });
    }
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(2), "stderr closed");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&root);
}

/// A 100 000-character flag value is never echoed whole: each flag's error names it, clipped
/// (one line under 600 bytes).
#[test]
fn long_flag_values_are_clipped_in_every_message() {
    let root = scratch("long-flags");
    let long = "x".repeat(100_000);
    let out = root.join("o").to_str().unwrap().to_string();
    let run = |flag: &str| -> Vec<String> {
        ["run", "--preset", "tiny", flag, &long, "--out", &out]
            .map(String::from)
            .to_vec()
    };
    let rows: Vec<(&str, Vec<String>)> = vec![
        ("--shape", run("--shape")),
        ("--scalar", run("--scalar")),
        (
            "--solver",
            [
                "reproduce",
                "--preset",
                "tiny",
                "--solver",
                &long,
                "--out",
                &out,
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "--shapes",
            [
                "reproduce",
                "--preset",
                "tiny",
                "--shapes",
                &long,
                "--out",
                &out,
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "--preset",
            ["run", "--preset", &long, "--out", &out]
                .map(String::from)
                .to_vec(),
        ),
        (
            "reproduce --preset",
            ["reproduce", "--preset", &long, "--out", &out]
                .map(String::from)
                .to_vec(),
        ),
        (
            "--gammas",
            ["tradeoff", "--gammas", &long, "--out", &out]
                .map(String::from)
                .to_vec(),
        ),
        (
            "--max-wall",
            [
                "run",
                "--preset",
                "tiny",
                "--max-wall",
                &long,
                "--out",
                &out,
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "--colour",
            ["render", &out, "--colour", &long, "--out", "x.png"]
                .map(String::from)
                .to_vec(),
        ),
    ];
    for (name, args) in rows {
        common::refusal::expect_refused_watching(
            bin(),
            name,
            &root,
            &[],
            &args,
            2,
            "100000 characters",
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}
