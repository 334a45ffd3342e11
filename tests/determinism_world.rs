//! Contract: the world step is a pure function of the state. The same scene stepped twice in
//! one process, and in two separate processes, reaches identical canonical state bytes after
//! 2000 steps (in `Fx`, and in f64 on one platform and build; with either solver); and the canonical state hash
//! covers every part of the state that shapes the future — bodies, the contact cache (ids and
//! accumulated impulses), the box and the counters — so changing any of them by one ulp
//! changes the hash.
//!
//! The two-process check re-runs this test binary with `POLYTAP_CHILD_STATE=1`, which makes
//! the otherwise ignored `child_prints_state_hash` print the hash it reaches.

use polytap::num::{Fx, Scalar};
use polytap::scenes::paper_column;
use polytap::shape::ShapeKind;
use polytap::state::{state_bytes, state_hash};
use polytap::world::World;

const STEPS: usize = 2000;

fn run<S: Scalar>() -> World<S> {
    steps(paper_column::<S>(
        ShapeKind::Polygon(7),
        300,
        42,
        S::from_int(15),
    ))
}

/// The same scene with the soft-step solver (`src/soft.rs`).
fn run_soft<S: Scalar>() -> World<S> {
    let mut cfg = polytap::config::WorldConfig::<S>::paper(S::from_int(15));
    cfg.solver = cfg.solver.soft_step();
    let shape = polytap::scenes::paper_shape::<S>(ShapeKind::Polygon(7)).unwrap();
    steps(polytap::scenes::loose_column(cfg, shape, 300, 42).unwrap())
}

fn steps<S: Scalar>(mut w: World<S>) -> World<S> {
    for k in 0..STEPS {
        if k == 1200 {
            w.tap(S::from_int(3));
        }
        w.step().unwrap();
    }
    w
}

#[test]
fn same_scene_twice_in_one_process_gives_identical_state_bytes() {
    let (a, b) = (run::<Fx>(), run::<Fx>());
    assert!(
        a.contacts().len() > 100,
        "the pile must be in contact for the test to mean anything"
    );
    assert_eq!(state_bytes(&a), state_bytes(&b));
    let (a, b) = (run::<f64>(), run::<f64>());
    assert_eq!(state_bytes(&a), state_bytes(&b));
    let (a, b) = (run_soft::<Fx>(), run_soft::<Fx>());
    assert!(a.contacts().len() > 100, "the soft-step pile is in contact");
    assert_eq!(state_bytes(&a), state_bytes(&b));
    let (a, b) = (run_soft::<f64>(), run_soft::<f64>());
    assert_eq!(state_bytes(&a), state_bytes(&b));
}

#[test]
#[ignore = "run by two_processes_reach_the_same_state_hash in a child process"]
fn child_prints_state_hash() {
    if std::env::var("POLYTAP_CHILD_STATE").is_ok() {
        println!("STATE_HASH={}", state_hash(&run::<Fx>()));
    }
}

#[test]
fn two_processes_reach_the_same_state_hash() {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "--exact",
            "child_prints_state_hash",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("POLYTAP_CHILD_STATE", "1")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let child = text
        .split_whitespace()
        .find_map(|w| w.strip_prefix("STATE_HASH="))
        .unwrap_or_else(|| panic!("child printed no hash:\n{text}"));
    assert_eq!(child, state_hash(&run::<Fx>()).to_string());
}

#[test]
fn the_hash_covers_bodies_contacts_box_and_counters() {
    let w = run::<Fx>();
    let h = state_hash(&w);
    const ULP: Fx = Fx::from_bits(1);
    let restore = |edit: &Edit| {
        let mut p = Parts::of(&w);
        edit(&mut p);
        let mut v = w.clone();
        v.restore_state(
            p.pos,
            p.rot,
            p.vel,
            p.angvel,
            p.container,
            p.contacts,
            p.step,
            p.quiet,
        );
        state_hash(&v)
    };
    assert_eq!(
        restore(&|_| {}),
        h,
        "restoring the same state keeps the hash"
    );
    let cases: [(&str, &Edit); 9] = [
        ("position", &|p| p.pos[17].x += ULP),
        ("rotation", &|p| p.rot[17].s += ULP),
        ("velocity", &|p| p.vel[17].y += ULP),
        ("angular velocity", &|p| p.angvel[17] += ULP),
        ("normal impulse", &|p| {
            p.contacts[5].points[0].normal_impulse += ULP
        }),
        ("tangent impulse", &|p| {
            p.contacts[5].points[0].tangent_impulse += ULP
        }),
        ("feature id", &|p| p.contacts[5].points[0].id.0 ^= 1),
        ("box velocity", &|p| p.container.vy += ULP),
        ("step counter", &|p| p.step += 1),
    ];
    for (what, edit) in cases {
        assert_ne!(restore(edit), h, "changing the {what} must change the hash");
    }
    assert_ne!(
        restore(&|p| p.quiet += 1),
        h,
        "changing the quiet-step counter must change the hash"
    );
}

/// A change to one part of the state.
type Edit = dyn Fn(&mut Parts);

struct Parts {
    pos: Vec<polytap::num::Vec2<Fx>>,
    rot: Vec<polytap::num::Rot<Fx>>,
    vel: Vec<polytap::num::Vec2<Fx>>,
    angvel: Vec<Fx>,
    container: polytap::container::Container<Fx>,
    contacts: Vec<polytap::contact::Contact<Fx>>,
    step: u64,
    quiet: u32,
}

impl Parts {
    fn of(w: &World<Fx>) -> Parts {
        Parts {
            pos: w.positions().to_vec(),
            rot: w.rotations().to_vec(),
            vel: w.velocities().to_vec(),
            angvel: w.angular_velocities().to_vec(),
            container: *w.container(),
            contacts: w.contacts().to_vec(),
            step: w.step_count(),
            quiet: w.quiet_steps(),
        }
    }
}
