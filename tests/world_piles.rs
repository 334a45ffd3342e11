//! Contract: 500 particles of each of N = 3, 4, 6, 14, 20 and disks, dropped from a loose
//! random placement into the paper's box with the paper's materials and solver settings
//! (`Fx`), come to rest within a step cap; at rest the deepest overlap is below a stated bound;
//! and the pile then stays at rest for 2000 more steps with bounded creep and no energy gain
//! beyond what the position correction can release.
//!
//! Bounds, and why:
//! - rest within 20 000 steps (the fall from the loose column takes ≈ 650 steps);
//! - deepest overlap at rest ≤ 0.012 r: the target is 0.01 r (Box2D's piles reach 0.03–0.05 r
//!   at most); over seeds 1–3 and the six shapes the largest value seen was 0.0109 r (squares,
//!   seed 2), the typical one 0.005–0.008 r. Position correction ignores overlaps below the
//!   linear slop (0.005 r) and stops iterating once every overlap is below 3 slops, as Box2D 2.x;
//! - at rest at every one of the 2000 steps (every |v| ≤ 0.01, r|ω| ≤ 0.0349);
//! - creep (largest displacement of any particle over the 2000 steps) ≤ 0.03 r; seen: ≤ 0.014 r
//!   with seed 1, ≤ 0.026 r over seeds 1–3;
//! - energy: kinetic energy at the end stays at the rest level, and the total mechanical
//!   energy rises by at most M·g·slop (the centre of mass rises by less than one linear slop).
//!   The split-impulse position correction moves bodies without giving them velocity; while it
//!   removes overlap beyond the slop it can lift the pile slightly (seen: centre-of-mass rise
//!   ≤ 1.9 × 10⁻³ r over seeds 1–3). Any instability that fed energy in would exceed this bound
//!   by orders of magnitude.
//!
//! Seed 1 is the one tested; the figures for seeds 2 and 3 above were measured with
//! `examples`-style runs of the same code and are recorded in the issue notes.
#![allow(clippy::float_arithmetic)]

use polytap::measure::{self, Penetration};
use polytap::num::{Fx, Scalar};
use polytap::scenes::paper_column;
use polytap::shape::ShapeKind;
use polytap::world::World;

const COUNT: usize = 500;
const SEED: u64 = 1;
const STEP_CAP: usize = 20_000;
const HOLD: usize = 2000;
const MAX_OVERLAP: f64 = 0.012;
const MAX_CREEP: f64 = 0.03;

fn settle(w: &mut World<Fx>) -> usize {
    for k in 0..STEP_CAP {
        if w.is_at_rest() {
            return k;
        }
        w.step().unwrap_or_else(|e| panic!("{e}"));
    }
    panic!("no rest within {STEP_CAP} steps");
}

fn energy(w: &World<Fx>) -> (f64, f64) {
    (measure::kinetic_energy(w), measure::potential_energy(w))
}

fn check(kind: ShapeKind) {
    let mut w = paper_column::<Fx>(kind, COUNT, SEED, Fx::from_num(15));
    let steps = settle(&mut w);
    let Penetration { max, mean, .. } = measure::penetration(&w);
    let (k0, u0) = energy(&w);
    let start: Vec<_> = w.positions().to_vec();
    let mut not_at_rest = 0;
    for _ in 0..HOLD {
        w.step().unwrap_or_else(|e| panic!("{e}"));
        if !w.is_at_rest() {
            not_at_rest += 1;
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
        "{kind}: rest after {steps} steps; overlap max {max:.4} mean {mean:.5}; over {HOLD} more steps: \
         {not_at_rest} steps not at rest, creep {creep:.2e}, ΔE {:.3e} (bound {:.3}), KE {k1:.2e} (rest level {rest_ke:.2e})",
        (k1 + u1) - (k0 + u0),
        mass * slop
    );
    assert!(max <= MAX_OVERLAP, "{kind}: deepest overlap {max} at rest");
    assert_eq!(not_at_rest, 0, "{kind}: the pile left rest");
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
