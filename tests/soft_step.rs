//! Contract: the soft-step solver (`solver.kind = "soft_step"`, `src/soft.rs`) against closed
//! forms and in a pile — free fall is sub-stepped symplectic Euler to the bit in `Fx` (and to
//! rounding in f64); an impact above the restitution threshold rebounds at ε times the approach
//! speed, one below it does not rebound; a square on an incline sticks when tan θ < μ and slides
//! with a = g(sin θ − μ cos θ) when tan θ > μ; a resting contact keeps `push_out_slop` of overlap
//! and is still; a 500-particle pile comes to rest with bounded overlap and sleeps.
#![allow(clippy::float_arithmetic)]

mod common;
use common::one_body;

use polytap::config::WorldConfig;
use polytap::measure;
use polytap::num::{Fx, Rot, Scalar, Vec2};
use polytap::scenes::{loose_column, paper_shape, settle};
use polytap::shape::ShapeKind;

fn soft<S: Scalar>() -> WorldConfig<S> {
    let mut c = WorldConfig::<S>::paper(S::from_int(15));
    c.solver = c.solver.soft_step();
    c
}

#[test]
fn free_fall_is_substepped_symplectic_euler_to_the_bit_in_fixed_point() {
    let config = soft::<Fx>();
    let k = config.solver.soft.substeps;
    // The sub-step length, as the world computes it once (set-up division).
    let h = config.solver.dt.divide(Fx::from_int(k as i32));
    let hb = h.to_bits() as i128;
    let shape = paper_shape::<Fx>(ShapeKind::Polygon(5)).unwrap();
    let (x0, y0, v0) = (Fx::from_num(12.4), Fx::from_num(1500), Fx::from_num(3.25));
    let mut w = one_body(config, shape, Vec2::new(x0, y0), Vec2::new(Fx::ZERO, v0));
    // Per sub-step: v += g·h (g = −1: exactly −h), then y += floor(v·h / 2^32).
    let (mut v, mut y) = (v0.to_bits() as i128, y0.to_bits() as i128);
    for step in 1..=1000 {
        w.step().unwrap();
        for _ in 0..k {
            v -= hb;
            y += (v * hb) >> 32;
        }
        assert_eq!(
            w.velocities()[0].y.to_bits() as i128,
            v,
            "velocity, step {step}"
        );
        assert_eq!(
            w.positions()[0].y.to_bits() as i128,
            y,
            "height, step {step}"
        );
        assert_eq!(w.positions()[0].x, x0);
        assert_eq!(w.rotations()[0], Rot::IDENTITY);
    }
}

#[test]
fn free_fall_matches_the_closed_form_to_rounding_in_f64() {
    let config = soft::<f64>();
    let h = config.solver.dt / config.solver.soft.substeps as f64;
    let shape = paper_shape::<f64>(ShapeKind::Disk).unwrap();
    let (y0, v0) = (1500.0, 3.25);
    let mut w = one_body(config, shape, Vec2::new(12.4, y0), Vec2::new(0.0, v0));
    for n in 1..=1000u32 {
        w.step().unwrap();
        // m sub-steps: v_m = v0 − m h;  y_m = y0 + m v0 h − h² m(m+1)/2.
        let m = (n * config.solver.soft.substeps) as f64;
        let v = v0 - m * h;
        let y = y0 + m * v0 * h - h * h * m * (m + 1.0) / 2.0;
        assert!(
            (w.velocities()[0].y - v).abs() < 1e-12 * m,
            "velocity, step {n}"
        );
        assert!(
            (w.positions()[0].y - y).abs() < 1e-11 * y0,
            "height, step {n}"
        );
    }
}

#[test]
fn impact_above_the_threshold_rebounds_at_epsilon() {
    common::assert_rebounds_at_epsilon(soft::<Fx>());
}

#[test]
fn impact_below_the_threshold_does_not_rebound() {
    common::assert_no_rebound_below_threshold(soft::<Fx>());
}

/// The square on an incline (`common::incline`), starting just touching.
fn incline(tan_theta: f64, steps: usize) -> (Vec<f64>, f64) {
    common::incline(soft::<Fx>(), tan_theta, steps, Fx::ZERO)
}

#[test]
fn square_on_an_incline_sticks_below_the_friction_angle() {
    let (xs, _) = incline(0.4, 2000);
    let drift = (xs[xs.len() - 1] - 5.0).abs();
    println!("drift over 2000 steps: {drift:.3e}");
    assert!(drift < 1e-3, "drift {drift} with tan θ = 0.4 < μ = 0.5");
}

#[test]
fn square_on_an_incline_slides_with_the_coulomb_acceleration() {
    let tan_theta = 0.7;
    let (xs, dt) = incline(tan_theta, 600);
    let cos = 1.0 / (1.0 + tan_theta * tan_theta).sqrt();
    let expected = tan_theta * cos - 0.5 * cos;
    // Second differences of x over steps 100..600 (after settling): a = Δ²x / δt².
    let (i0, i1) = (100, 599);
    let v0 = (xs[i0 + 1] - xs[i0 - 1]) / (2.0 * dt);
    let v1 = (xs[i1] - xs[i1 - 2]) / (2.0 * dt);
    let a = (v1 - v0) / ((i1 - 1 - i0) as f64 * dt);
    println!(
        "acceleration {a:.5}, expected {expected:.5}, error {:.3}%",
        100.0 * (a / expected - 1.0)
    );
    assert!(
        (a / expected - 1.0).abs() < 0.05,
        "acceleration {a}, expected g(sin θ − μ cos θ) = {expected}"
    );
}

#[test]
fn a_pile_of_500_comes_to_rest_with_bounded_overlap_and_sleeps() {
    for kind in [ShapeKind::Polygon(5), ShapeKind::Disk] {
        let shape = paper_shape::<Fx>(kind).unwrap();
        let mut w = loose_column(soft::<Fx>(), shape, 500, 1).unwrap();
        let steps = settle(&mut w, 20_000).unwrap();
        let pen = measure::penetration(&w);
        let phi = measure::packing_fraction(&w).phi;
        println!(
            "{kind}: rest after {steps:?} steps, φ {phi:.4}, overlap max {:.4} mean {:.5}",
            pen.max, pen.mean
        );
        assert!(steps.is_some(), "{kind}: no rest within 20 000 steps");
        assert!(pen.max <= 0.05, "{kind}: deepest overlap {} r", pen.max);
        assert!(w.is_asleep());
        let pos = w.positions().to_vec();
        for _ in 0..100 {
            w.step().unwrap();
        }
        assert_eq!(w.positions(), &pos[..]);
    }
}

/// A square resting flat on the floor, kept awake: the push-out leaves `push_out_slop` of
/// overlap alone, so the contact settles at an overlap just beyond the slop (where the soft
/// push-out balances the load) and stays there, still. Box2D v3's push-out (no slop) leaves a
/// resting contact ≈ 10⁻⁴ deep, within reach of the speculative range, where a rocking pile
/// cycled without end (`src/soft.rs`).
#[test]
fn a_resting_contact_keeps_the_slop_and_is_still() {
    let cfg = soft::<Fx>();
    let slop = cfg.solver.soft.push_out_slop.to_f64();
    let shape = paper_shape::<Fx>(ShapeKind::Polygon(4)).unwrap();
    let lowest = shape.inradius() + shape.skin() + cfg.container.wall_skin;
    let mut w = one_body(
        cfg,
        shape,
        Vec2::new(Fx::from_num(12.4), lowest),
        Vec2::ZERO,
    );
    w.set_sleep(false);
    let mut depth = Vec::new();
    for _ in 0..2000 {
        w.step().unwrap();
        depth.push(measure::penetration(&w).max);
    }
    let (last, v) = (depth[depth.len() - 1], w.velocities()[0]);
    let spread = depth[1000..]
        .iter()
        .fold(0.0_f64, |m, d| m.max((d - last).abs()));
    println!(
        "overlap at rest {last:.6} (slop {slop}), spread over the last 1000 steps {spread:.2e}, v {v:?}"
    );
    assert!(
        last >= slop && last <= slop + 0.0005,
        "overlap at rest {last}, expected just beyond the slop {slop}"
    );
    assert!(spread < 1e-6, "the resting overlap still moves by {spread}");
    assert!(
        v.x.to_f64().abs() < 1e-6 && v.y.to_f64().abs() < 1e-6,
        "still moving: {v:?}"
    );
}

/// A saved pile (`tests/data/soft_triangles_renaming`: 500 triangles, the paper preset with the
/// soft step, after taps at Γ = 11.25 and 3.75, saved by b4aff28) whose next tap, at Γ = 3.9,
/// hit the 20 000-step cap there: two contacts of one triangle switched between a face and a
/// corner manifold every 7 steps, renaming their points, so id-only warm starting dropped their
/// impulses and the cluster above fell 3·10⁻⁴ r each time (`src/soft.rs`, departures). With
/// the soft step's rule (an overlapping pair whose ids all changed shares its old impulses) the
/// same tap rests after 486 steps. A replay of one saved state: any change of the trajectory
/// can move this tap either way, so a failure here after an unrelated engine change means
/// "look at this tap", not necessarily a regression of the rule.
#[test]
fn a_contact_that_renames_its_points_keeps_its_impulses_and_the_pile_rests() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/soft_triangles_renaming");
    let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    let (_, data) = polytap::state::checkpoint::decode_any(&bytes).unwrap();
    let scene = polytap::rundir::read_scene(&dir).unwrap();
    let mut w = scene.session::<Fx>().unwrap().into_world();
    data.world.restore(&mut w).unwrap();
    let o = polytap::protocol::tap::tap(&mut w, Fx::from_f64(3.9), 1000, None).unwrap();
    assert!(o.settled, "rests within 1000 steps: {} steps", o.steps);
    assert_eq!(o.steps, 486);
}
