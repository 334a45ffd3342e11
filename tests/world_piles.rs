//! Contract: 500 particles of each of N = 3, 4, 6, 14, 20 and disks, dropped from a loose
//! random placement into the paper's box with the paper's materials and solver settings
//! (`Fx`), come to rest within a step cap; at rest the deepest overlap is below a stated bound;
//! the pile then sleeps (frozen, velocities zero, as Box2D 2.x puts a resting island to sleep)
//! until a tap wakes it; and without sleeping it stays quiet for 2000 more steps with bounded
//! creep and no energy gain beyond what the position correction can release.
//!
//! Bounds, and why:
//! - rest within 20 000 steps (the fall from the loose column takes ≈ 650 steps);
//! - deepest overlap at rest ≤ 0.012 r: the target is 0.01 r (Box2D's piles reach 0.03–0.05 r
//!   at most); over seeds 1–3 and the six shapes the largest value seen was 0.0109 r (squares,
//!   seed 2), the typical one 0.005–0.010 r. Position correction ignores overlaps below the
//!   linear slop (0.005 r) and stops iterating once every overlap is below 3 slops, as Box2D 2.x;
//! - asleep: 2000 steps change no bit of any pose, and every velocity is zero; a tap wakes it;
//! - awake (sleeping off), over 2000 steps, the pile jitters but goes nowhere: no particle
//!   faster than 0.25, creep (largest displacement of any particle) ≤ 0.1 r, and the energy
//!   bounds below. Without speculative contact points (Box2D 2.x has none, and since the
//!   fidelity comparison, peers/FIDELITY.md, neither has the paper preset) a resting contact
//!   opens and closes with the jitter of the position correction, so single particles cross
//!   the rest threshold 0.01 now and then. Seen with seed 1: 4–79 of the 2000 steps with some
//!   particle above it, the fastest particle at 0.016–0.144 (disks: one particle rolling off
//!   a gap), creep 0.003–0.059 r (triangles). With the former 0.01 margin the pile stayed below
//!   the threshold throughout and crept ≤ 0.026 r; that margin lowered φ by up to 0.03 against
//!   Box2D 2.3.1. Box2D answers the jitter by putting a resting island to sleep, and so does
//!   the paper preset — the strict contract is the frozen one above;
//! - energy: kinetic energy at the end stays at the rest level, and the total mechanical
//!   energy rises by at most M·g·slop (the centre of mass rises by less than one linear slop).
//!   The split-impulse position correction moves bodies without giving them velocity; while it
//!   removes overlap beyond the slop it can lift the pile slightly. Any instability that fed
//!   energy in would exceed this bound by orders of magnitude.
//!
//! Seed 1 is the one tested.
#![allow(clippy::float_arithmetic)]

mod common;
use polytap::measure::{self, Penetration};
use polytap::num::{Fx, Scalar};
use polytap::scenes::paper_column;
use polytap::shape::ShapeKind;
use polytap::world::{BodyInit, World};

const COUNT: usize = 500;
const SEED: u64 = 1;
const STEP_CAP: usize = 20_000;
const HOLD: usize = 2000;
const MAX_OVERLAP: f64 = 0.012;
const MAX_CREEP: f64 = 0.1;
const MAX_JITTER: f64 = 0.25;

fn settle(w: &mut World<Fx>) -> usize {
    common::settle(w, STEP_CAP)
}

fn energy(w: &World<Fx>) -> (f64, f64) {
    (measure::kinetic_energy(w), measure::potential_energy(w))
}

fn check(kind: ShapeKind) {
    let mut w = paper_column::<Fx>(kind, COUNT, SEED, Fx::from_num(15));
    let steps = settle(&mut w);
    let Penetration { max, mean, .. } = measure::penetration(&w);
    assert!(max <= MAX_OVERLAP, "{kind}: deepest overlap {max} at rest");

    // Asleep: frozen bit for bit, until a tap.
    assert!(w.is_asleep(), "{kind}: at rest but not asleep");
    let (pos, rot) = (w.positions().to_vec(), w.rotations().to_vec());
    for _ in 0..HOLD {
        w.step().unwrap_or_else(|e| panic!("{e}"));
    }
    assert!(w.is_asleep() && w.positions() == pos && w.rotations() == rot);
    assert!(
        w.velocities()
            .iter()
            .all(|v| v.x == Fx::ZERO && v.y == Fx::ZERO)
    );
    assert!(w.angular_velocities().iter().all(|&a| a == Fx::ZERO));

    // Awake: the same pile with sleeping off.
    let mut w = awake_copy(&w);
    let (k0, u0) = energy(&w);
    let start: Vec<_> = w.positions().to_vec();
    let (mut not_quiet, mut fastest) = (0, 0.0f64);
    for _ in 0..HOLD {
        w.step().unwrap_or_else(|e| panic!("{e}"));
        let v = w
            .velocities()
            .iter()
            .map(|v| v.x.to_f64().hypot(v.y.to_f64()))
            .fold(0.0, f64::max);
        fastest = fastest.max(v);
        if v > w.config().rest.linear.to_f64() {
            not_quiet += 1;
        }
    }
    let (k1, u1) = energy(&w);
    let creep = w
        .positions()
        .iter()
        .zip(&start)
        .map(|(a, b)| (a.x.to_f64() - b.x.to_f64()).hypot(a.y.to_f64() - b.y.to_f64()))
        .fold(0.0, f64::max);
    let mass: f64 = w.masses().map(|m| m.to_f64()).sum();
    let slop = w.config().solver.linear_slop.to_f64();
    let rest_ke = 0.5 * mass * w.config().rest.linear.to_f64().powi(2);
    println!(
        "{kind}: rest after {steps} steps; overlap max {max:.4} mean {mean:.5}; awake over {HOLD} more steps: \
         {not_quiet} steps with a particle above the rest speed, fastest {fastest:.4}, creep {creep:.2e}, \
         ΔE {:.3e} (bound {:.3}), KE {k1:.2e} (rest level {rest_ke:.2e})",
        (k1 + u1) - (k0 + u0),
        mass * slop
    );
    assert!(
        fastest <= MAX_JITTER,
        "{kind}: a particle reached speed {fastest}"
    );
    assert!(creep <= MAX_CREEP, "{kind}: creep {creep}");
    assert!(
        (k1 + u1) - (k0 + u0) <= mass * slop,
        "{kind}: energy rose by {}",
        (k1 + u1) - (k0 + u0)
    );
    assert!(
        k1 <= rest_ke,
        "{kind}: kinetic energy {k1} above the rest level {rest_ke}"
    );
}

/// The sleeping pile `w` as a world with sleeping off (same poses, contacts and counters).
fn awake_copy(w: &World<Fx>) -> World<Fx> {
    let mut cfg = *w.config();
    cfg.rest.sleep = false;
    let bodies: Vec<BodyInit<Fx>> = (0..w.body_count())
        .map(|i| BodyInit {
            shape: w.shape_indices()[i],
            pose: w.pose(i),
            vel: w.velocities()[i],
            angvel: w.angular_velocities()[i],
        })
        .collect();
    let mut a = World::new(cfg, w.shapes().to_vec(), &bodies).unwrap();
    a.restore_state(
        w.positions().to_vec(),
        w.rotations().to_vec(),
        w.velocities().to_vec(),
        w.angular_velocities().to_vec(),
        *w.container(),
        w.contacts().to_vec(),
        w.step_count(),
        w.quiet_steps(),
    );
    a
}

#[test]
fn a_tap_wakes_a_sleeping_pile() {
    let mut w = paper_column::<Fx>(ShapeKind::Polygon(5), 200, SEED, Fx::from_num(15));
    settle(&mut w);
    assert!(w.is_asleep());
    let before = w.positions().to_vec();
    w.tap(Fx::from_int(2));
    assert!(!w.is_asleep());
    w.step().unwrap();
    assert_ne!(w.positions(), &before[..], "a tapped pile must move");
}

#[test]
fn triangles_settle_and_stay_at_rest() {
    check(ShapeKind::Polygon(3));
}

#[test]
fn squares_settle_and_stay_at_rest() {
    check(ShapeKind::Polygon(4));
}

#[test]
fn hexagons_settle_and_stay_at_rest() {
    check(ShapeKind::Polygon(6));
}

#[test]
fn tetrakaidecagons_settle_and_stay_at_rest() {
    check(ShapeKind::Polygon(14));
}

#[test]
fn icosagons_settle_and_stay_at_rest() {
    check(ShapeKind::Polygon(20));
}

#[test]
fn disks_settle_and_stay_at_rest() {
    check(ShapeKind::Disk);
}
