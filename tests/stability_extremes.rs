//! Contract: at the extremes of every knob the world never panics, never overflows (this suite
//! runs in the `checked` profile), never loses a particle through a wall, and reports physical
//! instability through its bounds error rather than producing garbage. Each case deposits a
//! pile (200 pentagons unless the case is about the shape or the count), lets it settle, taps
//! it once, and lets it settle again; the outcome of each case is recorded in the table in
//! ARCHITECTURE.md ("Stability at the extremes").
#![allow(clippy::float_arithmetic)]

use polytap::config::WorldConfig;
use polytap::measure;
use polytap::num::Fx;
use polytap::scenes::{loose_column, paper_shape, settle};
use polytap::shape::ShapeKind;

struct Outcome {
    settle_steps: Option<usize>,
    tap_steps: Option<usize>,
    overlap_after_tap: f64,
}

/// Deposit, settle (≤ 30 000 steps), tap at `gamma`, settle again (≤ `tap_cap` steps). A step
/// error (a bounds violation) fails the test with its message; so would a panic or overflow.
fn run(
    kind: ShapeKind,
    count: usize,
    gamma: f64,
    tap_cap: usize,
    edit: impl Fn(&mut WorldConfig<Fx>),
) -> Outcome {
    let mut config = WorldConfig::<Fx>::paper(Fx::from_num(gamma.max(15.0)));
    edit(&mut config);
    let mut w = loose_column(config, paper_shape(kind).unwrap(), count, 1).unwrap();
    let settle_steps = settle(&mut w, 30_000).unwrap_or_else(|e| panic!("{e}"));
    let mut tap_steps = None;
    if settle_steps.is_some() {
        w.tap(Fx::from_num(gamma));
        tap_steps = settle(&mut w, tap_cap).unwrap_or_else(|e| panic!("{e}"));
    }
    // Every particle is still inside the box (the bounds check enforces it every step; this
    // states it once more at the end).
    let width = w.config().container.width;
    for p in w.positions() {
        assert!(
            p.x > Fx::ZERO && p.x < width && p.y > w.container().y,
            "particle at {p:?} outside the box"
        );
    }
    let overlap_after_tap = measure::penetration(&w).max;
    let name = std::thread::current().name().unwrap_or("?").to_string();
    println!(
        "{name}: settle {settle_steps:?}, tap Γ = {gamma}: rest {tap_steps:?}, overlap {overlap_after_tap:.4}"
    );
    Outcome {
        settle_steps,
        tap_steps,
        overlap_after_tap,
    }
}

fn pentagons(gamma: f64, edit: impl Fn(&mut WorldConfig<Fx>)) -> Outcome {
    run(ShapeKind::Polygon(5), 200, gamma, 30_000, edit)
}

fn settles(o: &Outcome) {
    assert!(
        o.settle_steps.is_some() && o.tap_steps.is_some(),
        "did not come to rest"
    );
}

#[test]
fn tiny_tap_gamma_0_01() {
    let o = pentagons(0.01, |_| {});
    settles(&o);
    assert!(o.overlap_after_tap < 0.012);
}

/// At the extremes that slam particles together, deep overlaps can get jammed: a pair pressed
/// by the pile's weight from both sides, which Gauss–Seidel position correction cannot separate
/// without pushing the neighbours in. The assertion is that no particle ends up half inside
/// another (they have not passed through each other); the measured value is in the table.
const JAMMED: f64 = 0.5;

#[test]
fn huge_tap_gamma_100() {
    // The box flies 200 time units to an apex of 5000; on landing the particles hit the floor
    // at up to 100 (clamped to the 2-per-step translation limit).
    let o = pentagons(100.0, |_| {});
    settles(&o);
    assert!(o.overlap_after_tap < JAMMED);
}

#[test]
fn frictionless_mu_0() {
    // Without friction sliding costs no energy, so a frictionless pile takes far longer to
    // come to rest (seen: 8000 steps for the deposit, 4000+ after a tap, and in one solver
    // variant not within 8000); whether it rests within the cap is not asserted — the
    // protocol's per-tap cap reports such taps.
    let o = run(ShapeKind::Polygon(5), 200, 5.0, 8000, |cfg| {
        cfg.materials.particle_particle.friction = Fx::ZERO;
        cfg.materials.particle_wall.friction = Fx::ZERO;
    });
    assert!(o.settle_steps.is_some(), "the deposit settles");
    assert!(o.overlap_after_tap < 0.05);
}

#[test]
fn sticky_mu_10() {
    let o = pentagons(5.0, |c| {
        c.materials.particle_particle.friction = Fx::from_num(10);
        c.materials.particle_wall.friction = Fx::from_num(10);
    });
    settles(&o);
}

#[test]
fn perfectly_inelastic_epsilon_0() {
    let o = pentagons(5.0, |c| {
        c.materials.particle_particle.restitution = Fx::ZERO;
        c.materials.particle_wall.restitution = Fx::ZERO;
    });
    settles(&o);
}

#[test]
fn perfectly_elastic_epsilon_1() {
    // Elastic above the restitution threshold only: slow impacts still dissipate, so the pile
    // does settle, later than at ε = 0.058.
    let o = pentagons(5.0, |c| {
        c.materials.particle_particle.restitution = Fx::ONE;
        c.materials.particle_wall.restitution = Fx::ONE;
    });
    settles(&o);
}

#[test]
fn fewest_sides_n_3() {
    settles(&run(ShapeKind::Polygon(3), 200, 5.0, 30_000, |_| {}));
}

#[test]
fn most_sides_n_64() {
    settles(&run(ShapeKind::Polygon(64), 200, 5.0, 30_000, |_| {}));
}

#[test]
fn one_particle() {
    settles(&run(ShapeKind::Polygon(5), 1, 5.0, 30_000, |_| {}));
}

#[test]
fn two_thousand_particles() {
    let o = run(ShapeKind::Polygon(5), 2000, 5.0, 30_000, |_| {});
    settles(&o);
    assert!(o.overlap_after_tap < 0.02);
}

#[test]
fn quarter_time_step() {
    let o = pentagons(5.0, |c| c.solver.dt *= Fx::from_num(0.25));
    settles(&o);
    assert!(o.overlap_after_tap < 0.012);
}

#[test]
fn four_times_the_time_step() {
    // δt = 0.141: falling particles move up to the 2-per-step translation limit; the pile is
    // stable but rests with deep overlaps.
    let o = pentagons(5.0, |c| c.solver.dt *= Fx::from_num(4));
    settles(&o);
    assert!(o.overlap_after_tap < JAMMED);
}

#[test]
fn one_iteration() {
    let o = pentagons(5.0, |c| {
        c.solver.velocity_iterations = 1;
        c.solver.position_iterations = 1;
    });
    settles(&o);
    assert!(o.overlap_after_tap < 0.1);
}

#[test]
fn fifty_iterations() {
    let o = pentagons(5.0, |c| {
        c.solver.velocity_iterations = 50;
        c.solver.position_iterations = 50;
    });
    settles(&o);
    assert!(o.overlap_after_tap < 0.012);
}

/// A genuinely unstable setting must be reported by the bounds check, not wrap: a time step
/// of 1 (28 × the paper's) with the translation clamp lifted lets particles overshoot whole
/// diameters per step.
#[test]
fn an_unstable_step_is_reported_as_a_bounds_error() {
    let mut config = WorldConfig::<Fx>::paper(Fx::from_num(15));
    config.solver.dt = Fx::ONE;
    config.solver.max_translation = Fx::from_num(100);
    config.bounds.max_speed = Fx::from_num(30);
    let mut w = loose_column(config, paper_shape(ShapeKind::Polygon(5)).unwrap(), 200, 1).unwrap();
    let mut err = None;
    for _ in 0..5000 {
        if let Err(e) = w.step() {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("a step of 1 time unit must leave the bounds");
    let msg = e.to_string();
    println!("{msg}");
    assert!(
        msg.contains("step ") && msg.contains("body ") && msg.contains("allowed"),
        "{msg}"
    );
    assert!(e.step > 0);
}
