//! Contract: the force moment tensor Σ (`measure::force_moment`, `measure::slab_stress`) is the
//! hydrostatic closed form on a resting column, for both solvers and both scalars.
//!
//! K disks of radius r = 1 and mass m = 1 (density 1/π) stacked on the floor of a box too
//! narrow for a second column, gravity g = 1: the contact between disks k and k + 1 (from the
//! bottom) carries the weight of the K − k disks above it, the floor all K. Per disk k the
//! moment −Σ_c (p_c − x_k) ⊗ F_c is r·(K − k + 1)·mg (from below) + r·(K − k)·mg (from above)
//! = mg·r·(2(K − k) + 1), so over the column Σ_yy = K²·mg·r; nothing pushes sideways, so
//! Σ_xx = Σ_xy = Σ_yx = 0. The disks overlap by about the linear slop (0.005 r) at rest, which
//! moves a contact point by half of it, and the step a pile falls asleep on has not quite reached
//! the static impulses (see `check`).

mod common;

use common::settle;
use polytap::config::WorldConfig;
use polytap::measure::{force_moment, packing_fraction, slab_stress};
use polytap::num::{Fx, Scalar};

const K: usize = 10;

fn check<S: Scalar>(config: WorldConfig<S>, what: &str) {
    let mut w = common::disk_column(config, K);
    settle(&mut w, 20_000);
    let expected = (K * K) as f64; // K²·m·g·r with m = g = r = 1
    // The step the column fell asleep on: its impulses are within 1 % of the static weights
    // (the sleep criterion lets the column still creep below 0.01 r/τ; measured 0.9 % low with
    // Box2D 2.x, 0.4 % high with the soft step).
    let asleep = force_moment(&w, f64::NEG_INFINITY, f64::INFINITY);
    assert!(
        (asleep.yy - expected).abs() < 0.02 * expected,
        "{what}: Σ_yy {} at sleep vs K²mgr {expected}",
        asleep.yy
    );
    // Held awake for 4000 more steps, the impulses are the static weights to 5 digits; what is
    // left is the contact points' offset by half the slop-sized overlaps (≈ 0.25 %).
    w.set_sleep(false);
    for _ in 0..4000 {
        w.step().unwrap();
    }
    let all = force_moment(&w, f64::NEG_INFINITY, f64::INFINITY);
    assert!(
        (all.yy - expected).abs() < 0.005 * expected,
        "{what}: Σ_yy {} vs K²mgr {expected}",
        all.yy
    );
    for (name, v) in [("xx", all.xx), ("xy", all.xy), ("yx", all.yx)] {
        assert!(v.abs() < 1e-6 * expected, "{what}: Σ_{name} = {v}");
    }
    // The slab: the disks whose centres lie in [H/4, 3H/4), each mg·r·(2(K − k) + 1), per
    // unit slab area.
    let pf = packing_fraction(&w);
    let (lo, hi) = (0.25 * pf.height, 0.75 * pf.height);
    let floor = w.container().y.to_f64();
    let mut moment = 0.0;
    let mut n = 0;
    for (k, p) in w.positions().iter().enumerate() {
        let y = p.y.to_f64() - floor;
        if y >= lo && y < hi {
            moment += (2 * (K - (k + 1)) + 1) as f64;
            n += 1;
        }
    }
    assert!(n >= 3, "{what}: {n} disks in the slab");
    let area = 2.5 * (hi - lo);
    let sigma = slab_stress(&w, &pf);
    assert!(
        (sigma.yy - moment / area).abs() < 0.005 * moment / area,
        "{what}: slab σ_yy {} vs {}",
        sigma.yy,
        moment / area
    );
    assert!(sigma.pressure() > 0.0, "compression is positive");
    println!(
        "{what}: Σ_yy {:.5} at sleep, {:.5} held (K² = {expected}), Σ_xx {:.2e}; slab: {n} disks, σ_yy {:.5} vs {:.5}",
        asleep.yy,
        all.yy,
        all.xx,
        sigma.yy,
        moment / area
    );
}

#[test]
fn a_resting_column_has_the_hydrostatic_force_moment() {
    check(WorldConfig::<Fx>::paper(Fx::ONE), "Fx, Box2D 2.x");
    check(WorldConfig::<f64>::paper(1.0), "f64, Box2D 2.x");
    let soft = |c: WorldConfig<Fx>| WorldConfig {
        solver: c.solver.soft_step(),
        ..c
    };
    check(soft(WorldConfig::<Fx>::paper(Fx::ONE)), "Fx, soft step");
}
