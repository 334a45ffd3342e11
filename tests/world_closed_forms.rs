//! Contract: single-body motion in the world matches closed forms — free fall is symplectic
//! Euler to the bit in `Fx` (and to rounding in f64); an impact above the restitution
//! threshold rebounds at ε times the approach speed, one below it does not rebound; a square on
//! an incline sticks when tan θ < μ and slides with a = g(sin θ − μ cos θ) when tan θ > μ.
#![allow(clippy::float_arithmetic)]

mod common;
use common::one_body;

use polytap::config::WorldConfig;
use polytap::num::{Fx, Vec2};
use polytap::scenes::paper_shape;
use polytap::shape::ShapeKind;

#[test]
fn free_fall_is_symplectic_euler_to_the_bit_in_fixed_point() {
    let config = WorldConfig::<Fx>::paper(Fx::from_num(15));
    let dt = config.solver.dt;
    let shape = paper_shape::<Fx>(ShapeKind::Polygon(5)).unwrap();
    let (x0, y0, v0) = (Fx::from_num(12.4), Fx::from_num(1500), Fx::from_num(3.25));
    let mut w = one_body(config, shape, Vec2::new(x0, y0), Vec2::new(Fx::ZERO, v0));
    // Closed form in raw Q32.32 integers: v_k = v0 + k·(g δt) exactly, and each step adds
    // floor(v_k · δt / 2^32) to y (the fixed crate's product rounds toward −∞).
    let gdt = (Fx::from_num(-1) * dt).to_bits() as i128;
    let dtb = dt.to_bits() as i128;
    let mut y = y0.to_bits() as i128;
    for k in 1..=1000i128 {
        w.step().unwrap();
        let v = v0.to_bits() as i128 + k * gdt;
        y += (v * dtb) >> 32;
        assert_eq!(
            w.velocities()[0].y.to_bits() as i128,
            v,
            "velocity at step {k}"
        );
        assert_eq!(
            w.positions()[0].y.to_bits() as i128,
            y,
            "height at step {k}"
        );
        assert_eq!(w.positions()[0].x, x0);
    }
}

#[test]
fn free_fall_matches_the_closed_form_to_rounding_in_f64() {
    let config = WorldConfig::<f64>::paper(15.0);
    let dt = config.solver.dt;
    let shape = paper_shape::<f64>(ShapeKind::Disk).unwrap();
    let (y0, v0) = (1500.0, 3.25);
    let mut w = one_body(config, shape, Vec2::new(12.4, y0), Vec2::new(0.0, v0));
    for n in 1..=1000u32 {
        w.step().unwrap();
        let nf = n as f64;
        // v_n = v0 − n g δt;  y_n = y0 + δt Σ_{k=1..n} v_k = y0 + n v0 δt − g δt² n(n+1)/2
        let v = v0 - nf * dt;
        let y = y0 + nf * v0 * dt - dt * dt * nf * (nf + 1.0) / 2.0;
        assert!(
            (w.velocities()[0].y - v).abs() < 1e-12 * n as f64,
            "velocity at step {n}"
        );
        assert!(
            (w.positions()[0].y - y).abs() < 1e-11 * y0,
            "height at step {n}"
        );
    }
}

#[test]
fn impact_above_the_threshold_rebounds_at_epsilon() {
    common::assert_rebounds_at_epsilon(WorldConfig::<Fx>::paper(Fx::from_num(15)));
}

#[test]
fn impact_below_the_threshold_does_not_rebound() {
    common::assert_no_rebound_below_threshold(WorldConfig::<Fx>::paper(Fx::from_num(15)));
}

/// The square on an incline (`common::incline`), starting one linear slop deep: where
/// position correction leaves a resting body.
fn incline(tan_theta: f64, steps: usize) -> (Vec<f64>, f64) {
    let config = WorldConfig::<Fx>::paper(Fx::from_num(15));
    let sink = config.solver.linear_slop;
    common::incline(config, tan_theta, steps, sink)
}

#[test]
fn square_on_an_incline_sticks_below_the_friction_angle() {
    let (xs, _) = incline(0.4, 2000);
    let drift = (xs[xs.len() - 1] - 5.0).abs();
    println!("drift over 2000 steps: {drift:.3e}");
    assert!(
        drift < 1e-3,
        "drift {drift} over 2000 steps with tan θ = 0.4 < μ = 0.5"
    );
}

#[test]
fn square_on_an_incline_slides_with_the_coulomb_acceleration() {
    let tan_theta = 0.7;
    let (xs, dt) = incline(tan_theta, 600);
    let cos = 1.0 / (1.0 + tan_theta * tan_theta).sqrt();
    let sin = tan_theta * cos;
    let expected = sin - 0.5 * cos;
    // Least-squares fit of x = x0 + v0 t + a t²/2 over steps 100..600 (after settling).
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .enumerate()
        .skip(100)
        .map(|(i, &x)| ((i + 1) as f64 * dt, x))
        .collect();
    let a = polytap::closed_form::fit_acceleration(&pts);
    println!(
        "acceleration {a:.5}, expected {expected:.5}, error {:.3}%",
        100.0 * (a / expected - 1.0)
    );
    assert!(
        (a / expected - 1.0).abs() < 0.05,
        "acceleration {a}, expected g(sin θ − μ cos θ) = {expected}"
    );
}
