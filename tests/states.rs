//! Contract: the microstates a run stores (`[output] states`, `rundir::states`) are
//! - the same bytes whether the run went through uninterrupted, was stopped and resumed, or
//!   was killed after storing states its checkpoint does not cover, with a torn member and a
//!   torn index row left behind;
//! - the run's states bit for bit: each stored state restores to the hash taps.csv has for
//!   that tap, and tapping on from it gives taps.csv's next hash (both scalars);
//! - the resting forces: the contact forces of a resting column of disks, read back from
//!   contacts.csv.gz, carry the column's weight (the floor all K disks, the contact above
//!   disk k the K − k disks above it).
#![allow(clippy::float_arithmetic)]

mod common;

use common::scratch;
use polytap::config::WorldConfig;
use polytap::num::{Fx, Scalar, ScalarKind};
use polytap::protocol::session::TapEnd;
use polytap::run::{self, RunEnd, RunOptions};
use polytap::rundir::states::{self, BODIES_FILE, CONTACTS_FILE, INDEX_FILE, STATES_DIR};
use polytap::rundir::{CHECKPOINT_FILE, TAPS_FILE, taps};
use polytap::scene::{Scene, StatesOutput, ValidScene};
use polytap::state::state_hash;
use std::io::Write;
use std::path::Path;

/// The tiny preset (30 pentagons, 6 taps) storing every `every`-th state.
fn scene(every: i64, checkpoint_every: i64, scalar: ScalarKind) -> ValidScene {
    let mut s = Scene::preset("tiny").unwrap().into_scene();
    s.scalar = scalar;
    s.output.states = Some(StatesOutput { every });
    s.protocol.checkpoint_every = checkpoint_every;
    s.check().unwrap()
}

fn opts(stop_after: Option<u64>) -> RunOptions {
    RunOptions {
        quiet: true,
        stop_after,
        ..Default::default()
    }
}

fn states_files(dir: &Path) -> Vec<Vec<u8>> {
    [INDEX_FILE, BODIES_FILE, CONTACTS_FILE]
        .iter()
        .map(|f| std::fs::read(dir.join(STATES_DIR).join(f)).unwrap())
        .collect()
}

fn append(path: &Path, bytes: &[u8]) {
    std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .unwrap()
        .write_all(bytes)
        .unwrap();
}

#[test]
fn killed_and_resumed_runs_store_the_same_states() {
    for (every, ckpt) in [(1, 1), (2, 3)] {
        let s = scene(every, ckpt, ScalarKind::Fixed);
        let name = |what: &str| format!("{what}-every{every}-ckpt{ckpt}");
        let whole = scratch("states", &name("whole"));
        assert_eq!(
            run::start(&s, &whole, &opts(None)).unwrap(),
            RunEnd::Finished
        );
        let expected = states_files(&whole);
        let stored = states::read(&whole).unwrap().taps();
        let want: Vec<u64> = states::stored_taps(every as u64, 6).collect();
        assert_eq!(stored, want);

        // Stopped cleanly after tap 3 (a checkpoint there), then resumed.
        let stopped = scratch("states", &name("stopped"));
        assert_eq!(
            run::start(&s, &stopped, &opts(Some(3))).unwrap(),
            RunEnd::Interrupted
        );
        assert_eq!(
            run::resume(&stopped, &opts(None)).unwrap(),
            RunEnd::Finished
        );
        assert_eq!(states_files(&stopped), expected, "stopped and resumed");

        // Killed: the states of taps 3 and 4 were stored but the checkpoint is still the one
        // of tap 2 (as when a run dies between checkpoints), and the process died inside the
        // next tap's writes — half a gzip member in each .csv.gz, half an index row.
        let killed = scratch("states", &name("killed"));
        assert_eq!(
            run::start(&s, &killed, &opts(Some(2))).unwrap(),
            RunEnd::Interrupted
        );
        let ckpt_at_2 = std::fs::read(killed.join(CHECKPOINT_FILE)).unwrap();
        let taps_at_2 = std::fs::read(killed.join(TAPS_FILE)).unwrap();
        assert_eq!(
            run::resume(&killed, &opts(Some(4))).unwrap(),
            RunEnd::Interrupted
        );
        std::fs::write(killed.join(CHECKPOINT_FILE), ckpt_at_2).unwrap();
        std::fs::write(killed.join(TAPS_FILE), taps_at_2).unwrap();
        let sd = killed.join(STATES_DIR);
        let bodies = std::fs::read(sd.join(BODIES_FILE)).unwrap();
        append(&sd.join(BODIES_FILE), &bodies[..bodies.len() / 3]);
        append(&sd.join(CONTACTS_FILE), &[0x1f, 0x8b, 8, 0, 0]);
        append(&sd.join(INDEX_FILE), b"5,1,2.0000,down,0.61");
        assert_eq!(run::resume(&killed, &opts(None)).unwrap(), RunEnd::Finished);
        assert_eq!(states_files(&killed), expected, "killed and resumed");
    }
}

#[test]
fn a_lost_stored_tap_is_refused_on_resume() {
    let s = scene(1, 1, ScalarKind::Fixed);
    let dir = scratch("states", "lost");
    assert_eq!(
        run::start(&s, &dir, &opts(Some(3))).unwrap(),
        RunEnd::Interrupted
    );
    // Cut the index after tap 1: taps 2 and 3 are gone but the checkpoint is at 3.
    let index = dir.join(STATES_DIR).join(INDEX_FILE);
    let text = std::fs::read_to_string(&index).unwrap();
    let kept: String = text.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(&index, kept).unwrap();
    let e = run::resume(&dir, &opts(None)).unwrap_err().to_string();
    assert!(
        e.contains("taps 2, 3 are missing") && e.contains("--force"),
        "{e}"
    );
}

/// Every stored state restores to the hash taps.csv has for its tap, and the next tap from it
/// gives the next row's hash.
fn replays<S: Scalar>(scalar: ScalarKind) {
    let s = scene(1, 2, scalar);
    let dir = scratch("states", &format!("replay-{}", S::NAME));
    assert_eq!(run::start(&s, &dir, &opts(None)).unwrap(), RunEnd::Finished);
    let rows = taps::read(&dir).unwrap();
    let hash_of = |t: u64| rows.iter().find(|r| r.tap == t).unwrap().hash.clone();
    let stored = states::read(&dir).unwrap();
    assert_eq!(stored.taps(), vec![0, 1, 2, 3, 4, 5, 6]);
    for &t in &stored.taps() {
        let state = stored.state(t).unwrap();
        assert_eq!(state.bodies.len(), 30);
        let mut session = s.session::<S>().unwrap();
        session
            .restore(&state.checkpoint::<S>(s.to_toml()).unwrap())
            .unwrap();
        let h = session.hash().to_string();
        assert_eq!(h, state.row.hash, "{}: tap {t}: the index's hash", S::NAME);
        if t > 0 {
            assert_eq!(
                h,
                hash_of(t),
                "{}: tap {t} restores to taps.csv's hash",
                S::NAME
            );
        }
        if t < 6 {
            let TapEnd::Tap(r) = session.tap(None).unwrap() else {
                panic!("tap {} did not run", t + 1)
            };
            assert_eq!(
                r.hash.to_string(),
                hash_of(t + 1),
                "{}: tap {} replayed from tap {t}'s state",
                S::NAME,
                t + 1
            );
        }
    }
}

#[test]
fn stored_states_replay_to_the_hashes_of_taps_csv() {
    replays::<Fx>(ScalarKind::Fixed);
    replays::<f64>(ScalarKind::F64);
}

const K: usize = 10;

fn column_forces<S: Scalar>(config: WorldConfig<S>, what: &str) {
    let mut w = common::disk_column(config, K);
    common::settle(&mut w, 20_000);
    // Held awake until the impulses are the static weights (`tests/force_moment.rs`).
    w.set_sleep(false);
    for _ in 0..4000 {
        w.step().unwrap();
    }
    let dir = scratch(
        "states",
        &format!("column-{}", what.replace([' ', ','], "")),
    );
    let mut out = states::StatesWriter::open(&dir, 1, None).unwrap();
    out.append(&states::TapInfo::deposit(&w, state_hash(&w)), &w, (0, 0))
        .unwrap();
    out.sync().unwrap();
    let state = states::read(&dir).unwrap().state(0).unwrap();
    // The disks in order of height; the force each contact carries (on its b side, along n).
    let mut order: Vec<usize> = (0..K).collect();
    order.sort_by(|&i, &j| state.bodies[i].y.total_cmp(&state.bodies[j].y));
    let mut floor = 0.0;
    let mut carried = vec![0.0; K]; // by the contact above the k-th disk from the bottom
    for c in &state.contacts {
        // n points from a to b; the force on b along n is normal_force (compression > 0).
        let f = c.normal_force;
        assert!(
            (c.normal_impulse / f - polytap::measure::impulse_time(&w)).abs() < 1e-9,
            "{what}: force = impulse / the time it acts over"
        );
        match c.b {
            -1 => floor += f,
            -2 | -3 => assert!(f.abs() < 1e-6, "{what}: a wall pushes with {f}"),
            b => {
                let (lo, hi) = (c.a as usize, b as usize);
                let below = if state.bodies[lo].y < state.bodies[hi].y {
                    lo
                } else {
                    hi
                };
                let k = order.iter().position(|&i| i == below).unwrap();
                carried[k] += f;
            }
        }
    }
    assert!(
        (floor - K as f64).abs() < 1e-4,
        "{what}: the floor carries {floor}, the column weighs {K}"
    );
    for (k, &f) in carried[..K - 1].iter().enumerate() {
        let above = (K - 1 - k) as f64;
        assert!(
            (f - above).abs() < 1e-4,
            "{what}: the contact above disk {k} carries {f}, the disks above weigh {above}"
        );
    }
    println!("{what}: floor {floor:.6} (K = {K}); contacts {carried:.5?}");
}

#[test]
fn a_resting_columns_stored_forces_carry_its_weight() {
    column_forces(WorldConfig::<Fx>::paper(Fx::ONE), "Fx, Box2D 2.x");
    column_forces(WorldConfig::<f64>::paper(1.0), "f64, Box2D 2.x");
    let soft = |c: WorldConfig<Fx>| WorldConfig {
        solver: c.solver.soft_step(),
        ..c
    };
    column_forces(soft(WorldConfig::<Fx>::paper(Fx::ONE)), "Fx, soft step");
}

/// The PNG chunks of `bytes`: (type, data).
fn chunks(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let mut at = 8;
    let mut out = Vec::new();
    while at + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        let kind = String::from_utf8_lossy(&bytes[at + 4..at + 8]).into_owned();
        out.push((kind, bytes[at + 8..at + 8 + len].to_vec()));
        at += 12 + len;
    }
    out
}

fn polytap(args: &[&str]) -> std::process::Output {
    common::bin().args(args).output().unwrap()
}

/// A tiny run storing every state, through the command line.
/// A tiny-preset run storing every `every`-th state.
fn tiny_run(name: &str, every: u64) -> std::path::PathBuf {
    let dir = common::scratch_path("states-cli", name);
    let d = dir.to_str().unwrap();
    let every = every.to_string();
    let o = polytap(&[
        "run",
        "--preset",
        "tiny",
        "--states-every",
        &every,
        "--quiet",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir
}

#[test]
fn render_draws_a_stored_state_with_its_force_network() {
    let dir = tiny_run("forces", 1);
    let d = dir.to_str().unwrap();
    let plain = dir.join("plain.png");
    let forces = dir.join("forces.png");
    for (out, extra) in [(&plain, None), (&forces, Some("--forces"))] {
        let mut args = vec!["render", d, "--tap", "4", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = polytap(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // The force lines are drawn in one colour (150, 20, 20): many such pixels with --forces,
    // none without.
    let count_lines = |p: &Path| {
        let decoder = png::Decoder::new(std::fs::File::open(p).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let step = info.color_type.samples();
        buf[..info.buffer_size()]
            .chunks_exact(step)
            .filter(|px| px[..3] == [150, 20, 20])
            .count()
    };
    let (none, some) = (count_lines(&plain), count_lines(&forces));
    assert!(
        none < 50 && some > 2000,
        "force-line pixels: {none} without, {some} with"
    );
    // Errors name the problem and what is allowed.
    let o = polytap(&["render", d, "--tap", "99", "--out", plain.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("tap 99 is not stored (stored: 0, 1 … 6 (7 taps))"),
        "{e}"
    );
}

#[test]
fn a_movie_replays_a_tap_bit_exactly() {
    let dir = tiny_run("movie", 1);
    let d = dir.to_str().unwrap();
    let movie = dir.join("tap3.png");
    let o = polytap(&[
        "render",
        d,
        "--movie",
        "--tap",
        "3",
        "--frames",
        "30",
        "--out",
        movie.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&o.stdout);
    // Success means the replay ended on taps.csv's hash (an edited hash is refused below).
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(said.contains("from the state after tap 2"), "{said}");
    // An APNG: acTL with the frame count, one fcTL per frame.
    let c = chunks(&std::fs::read(&movie).unwrap());
    let actl = &c.iter().find(|c| c.0 == "acTL").expect("an animated PNG").1;
    let frames = u32::from_be_bytes(actl[..4].try_into().unwrap()) as usize;
    assert!((20..=31).contains(&frames), "{frames} frames");
    assert_eq!(c.iter().filter(|c| c.0 == "fcTL").count(), frames);
    assert!(said.contains(&format!("{frames} frames")), "{said}");

    // Through ffmpeg when it is on PATH: a stand-in ffmpeg receives the raw RGB frames.
    let bin_dir = dir.join("fake-bin");
    std::fs::create_dir_all(&bin_dir).unwrap();
    let fake = bin_dir.join("ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\nif [ \"$1\" = -version ]; then exit 0; fi\nfor a; do last=$a; done\ncat > \"$last\"\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let mp4 = dir.join("tap3.mp4");
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = common::bin()
        .env("PATH", path)
        .args([
            "render",
            d,
            "--movie",
            "--tap",
            "3",
            "--frames",
            "30",
            "--out",
            mp4.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    let size = said
        .split(" frames of ")
        .nth(1)
        .unwrap()
        .split(" px")
        .next()
        .unwrap();
    let (w, h) = size.split_once('×').unwrap();
    let (w, h): (u64, u64) = (w.parse().unwrap(), h.parse().unwrap());
    assert_eq!(w % 2 + h % 2, 0, "an even size for yuv420p");
    let got = std::fs::metadata(&mp4).unwrap().len();
    assert_eq!(
        got,
        frames as u64 * w * h * 3,
        "ffmpeg got every frame, rgb24"
    );

    // A replay that does not reach taps.csv's hash is refused (here: an edited taps.csv).
    let taps = dir.join("taps.csv");
    let text = std::fs::read_to_string(&taps).unwrap();
    let row = text.lines().nth(3).unwrap();
    let hash = row.split(',').nth(9).unwrap();
    std::fs::write(
        &taps,
        text.replace(hash, "00000000000000000000000000000000"),
    )
    .unwrap();
    let o = polytap(&[
        "render",
        d,
        "--movie",
        "--tap",
        "3",
        "--out",
        movie.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("does not reproduce the run"),
        "{e}"
    );
    // What a movie needs.
    let o = polytap(&["render", d, "--movie", "--out", movie.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("give --tap N"), "{e}");
    let o = polytap(&[
        "render",
        d,
        "--frames",
        "10",
        "--out",
        movie.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("allowed with --movie only"), "{e}");
    // With every 2nd state stored, tap 4 is replayed from tap 2's state through tap 3.
    let sparse = tiny_run("movie-sparse", 2);
    let sp = sparse.to_str().unwrap();
    let o = polytap(&[
        "render",
        sp,
        "--movie",
        "--tap",
        "4",
        "--frames",
        "5",
        "--out",
        sparse.join("m.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("tap 4 replayed from the state after tap 2"),
        "{said}"
    );
    let o = polytap(&[
        "render",
        d,
        "--movie",
        "--tap",
        "2",
        "--out",
        dir.join("m.gif").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("an animated .png, or an .mp4"), "{e}");
}

#[test]
fn stored_states_export_as_extended_xyz() {
    let dir = tiny_run("xyz", 1);
    let xyz = dir.join("states.xyz");
    let o = polytap(&[
        "export",
        dir.to_str().unwrap(),
        "--xyz",
        xyz.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&xyz).unwrap();
    let stored = states::read(&dir).unwrap();
    let mut lines = text.lines();
    for t in stored.taps() {
        let state = stored.state(t).unwrap();
        assert_eq!(lines.next().unwrap(), "30");
        let comment = lines.next().unwrap();
        assert!(
            comment.starts_with("Lattice=\"8 0 0 0 ")
                && comment.contains("Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:sides:I:1:angle:R:1:orientation:R:4")
                && comment.contains(&format!("Time={t} tap={t} ")),
            "{comment}"
        );
        for b in &state.bodies {
            let f: Vec<&str> = lines.next().unwrap().split(' ').collect();
            assert_eq!(f.len(), 14, "{f:?}");
            assert_eq!(f[0], "X");
            let v: Vec<f64> = f[1..].iter().map(|x| x.parse().unwrap()).collect();
            assert!((v[0] - b.x).abs() < 1e-8 && (v[1] - (b.y - state.row.box_y)).abs() < 1e-8);
            assert_eq!((v[2], v[5], v[7] as u32), (0.0, 0.0, 5));
            assert!((v[8] - b.angle).abs() < 1e-9);
            // The quaternion is the rotation by `angle` about z.
            let turn = 2.0 * v[11].atan2(v[12]);
            let d = (turn - b.angle).rem_euclid(std::f64::consts::TAU);
            assert!(
                d.min(std::f64::consts::TAU - d) < 1e-8,
                "{turn} vs {}",
                b.angle
            );
            assert!((v[9].hypot(v[10]).hypot(v[11].hypot(v[12])) - 1.0).abs() < 1e-8);
        }
    }
    assert!(lines.next().is_none());
    let o = polytap(&[
        "export",
        dir.to_str().unwrap(),
        "--xyz",
        xyz.to_str().unwrap(),
        "--taps",
        "0,7",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("tap 7 is not stored"),
        "{e}"
    );
}
