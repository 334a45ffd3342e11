//! Contract: a tap launches the box ballistically; it lands on its zero-restitution base after
//! 2Γ/g time units (to one step) and stops dead at its rest height; the particles inside are
//! carried up with it and fall back to rest on its floor.
#![allow(clippy::float_arithmetic)]

mod common;
use common::settle;
use polytap::container::BoxPhase;
use polytap::num::{Fx, Scalar};
use polytap::scenes::paper_column;
use polytap::shape::ShapeKind;

#[test]
fn tapped_box_lands_after_two_gamma_over_g_and_stops_dead() {
    let mut w = paper_column::<Fx>(ShapeKind::Polygon(6), 60, 11, Fx::from_num(15));
    settle(&mut w, 20_000);
    let dt = w.config().solver.dt.to_f64();
    for gamma in [0.5, 2.0, 7.5] {
        let y_before: Vec<f64> = w.positions().iter().map(|p| p.y.to_f64()).collect();
        let top_before = y_before.iter().cloned().fold(f64::MIN, f64::max);
        w.tap(Fx::from_num(gamma));
        let mut steps = 0usize;
        let mut apex = 0.0f64;
        let mut highest_particle = top_before;
        while w.container().phase == BoxPhase::Flight {
            w.step().unwrap();
            steps += 1;
            apex = apex.max(w.container().y.to_f64());
            highest_particle = highest_particle.max(
                w.positions()
                    .iter()
                    .map(|p| p.y.to_f64())
                    .fold(f64::MIN, f64::max),
            );
            assert!(steps < 100_000);
        }
        let expected = 2.0 * gamma / dt; // flight time 2Γ/g in steps
        println!(
            "Γ = {gamma}: landed after {steps} steps (2Γ/g = {expected:.2}), apex {apex:.4} (Γ²/2g = {:.4})",
            gamma * gamma / 2.0
        );
        assert!(
            (steps as f64 - expected).abs() <= 1.0,
            "Γ = {gamma}: {steps} steps, expected {expected:.2}"
        );
        assert!(
            (apex - gamma * gamma / 2.0).abs() < gamma * dt,
            "apex {apex}"
        );
        let c = w.container();
        assert_eq!(
            (c.y, c.vy),
            (Fx::ZERO, Fx::ZERO),
            "the box stops dead at its rest height"
        );
        // Carried up: the top particle rose at least as high as the box did.
        assert!(
            highest_particle - top_before > 0.9 * gamma * gamma / 2.0,
            "particles rose {}",
            highest_particle - top_before
        );
        // And fall back: after settling, every particle is inside the box and the pile's mean
        // centre height is back near where it was. (The highest single particle is not a
        // measure of this: after Γ = 7.5 one hexagon rests on another against the left wall,
        // 3.4 above the previous top, while the mean height moved by 0.16.)
        settle(&mut w, 40_000);
        assert_eq!(w.container().y, Fx::ZERO);
        let width = w.container().spec.width.to_f64();
        for p in w.positions() {
            let (x, y) = (p.x.to_f64(), p.y.to_f64());
            assert!(
                x > 0.0 && x < width && y > 0.0,
                "particle at ({x}, {y}) outside the box"
            );
        }
        let mean = |ys: &mut dyn Iterator<Item = f64>| {
            let (sum, n) = ys.fold((0.0, 0usize), |(s, n), y| (s + y, n + 1));
            sum / n as f64
        };
        let mean_before = mean(&mut y_before.iter().copied());
        let mean_after = mean(&mut w.positions().iter().map(|p| p.y.to_f64()));
        println!("mean centre height {mean_before:.4} -> {mean_after:.4}");
        assert!(
            (mean_after - mean_before).abs() < 0.5,
            "pile's mean height moved from {mean_before} to {mean_after}"
        );
    }
}
