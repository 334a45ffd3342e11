//! Contract: a pile that lands hard keeps carrying its weight. 500 14-gons of the quick preset,
//! placed with seed 15 and tapped four times at Γ = 12 (`Fx`, the paper's solver), settle after
//! every tap, and at rest φ stays below 0.85 and the deepest overlap below 0.05 r.
//!
//! This exact scene is the regression: with warm starting matched by feature id alone, its
//! fourth landing left contacts deeper than 0.1 r whose SAT faces — hence ids — changed every
//! step (12 % kept their id, against 99.6–100 % in a resting pile), so they lost their warm
//! start, the 20 velocity sweeps could not rebuild the impulse of the 40-layer column each
//! step, and the pile sank into itself: φ 0.967 with overlaps up to 0.7 r, and the tap hit the
//! 20 000-step cap (and so did every later tap). `Contact::inherit` now hands a deep pair whose
//! ids all changed the old points' total impulses (`solver.deep_warm_start`, on in the
//! presets). Measured after the fix: the four taps settled in 1709–1833 steps at φ 0.772–0.785;
//! with the paper preset as it is since the fidelity comparison (no speculative points,
//! sleeping), in 1632–1842 steps at φ 0.781–0.803, deepest overlap ≤ 0.0091 r. Box2D 2.3.1 on
//! the same placement: 1428–1816 steps, φ 0.769–0.820, ≤ 0.010 r. With the rule off at that
//! preset the pile collapses again (tap 2: 0.094 r; taps 3–4 capped at φ 0.99, 0.78 r), which
//! is why the preset keeps it (peers/FIDELITY.md, "The deep-pair rule").
#![allow(clippy::float_arithmetic)]

use polytap::measure;
use polytap::num::{Fx, Scalar};
use polytap::protocol::tap::tap;
use polytap::scene::{Scene, ShapeSpec};

#[test]
fn a_hard_landing_does_not_collapse_the_pile() {
    let mut scene = Scene::preset("quick").unwrap().into_scene();
    scene.particles.shape = ShapeSpec::Sides(14);
    scene.preparation.seed = 15;
    let scene = scene.check().unwrap();
    let mut w = scene.session::<Fx>().unwrap().into_world();
    assert!(
        polytap::scenes::settle(&mut w, 20_000).unwrap().is_some(),
        "the deposit did not settle"
    );
    for t in 1..=4 {
        let o = tap(&mut w, Fx::from_int(12), 20_000, None).unwrap();
        let phi = measure::packing_fraction(&w).phi;
        let overlap = measure::penetration(&w).max;
        println!(
            "tap {t}: {} steps, settled {}, φ {phi:.4}, deepest overlap {overlap:.4} r",
            o.steps, o.settled
        );
        assert!(
            o.settled,
            "tap {t} hit the step cap (φ {phi:.4}, overlap {overlap:.3} r)"
        );
        assert!(
            phi < 0.85,
            "tap {t}: φ = {phi:.4}: the pile sank into itself"
        );
        assert!(overlap < 0.05, "tap {t}: deepest overlap {overlap:.4} r");
    }
}
