//! Contract (the ordering rule): a body's index is its identity, and the solver visits
//! contacts in order of their key (lower body index, then the other body or wall). So
//! creating the same particles in another order is, in general, a *different* simulation once
//! particles touch each other (Gauss–Seidel results depend on the visiting order), and the
//! state hash, which lists bodies by index, differs. What must not change with the creation
//! order, and is checked here:
//!
//! - the broad-phase candidate pairs (the same pairs of particles, renamed);
//! - every contact manifold (the same geometry; flipped when the pair's order flips);
//! - the measurement: packing height, φ and φ_area of a configuration, to the bit;
//! - motion before any two particles touch (wall contacts are independent of each other), with
//!   either solver, to the bit, step by step.

use polytap::broadphase::SweepAndPrune;
use polytap::collide;
use polytap::measure::packing_fraction;
use polytap::num::{Fx, Scalar, Vec2};
use polytap::rng::Pcg32;
use polytap::scenes::paper_column;
use polytap::shape::ShapeKind;
use polytap::world::{BodyInit, World};

/// A permutation of 0..n from a seeded shuffle.
fn permutation(n: usize, seed: u64) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    let mut rng = Pcg32::new(seed, 3);
    for i in (1..n).rev() {
        let j = (rng.next_u32() as usize) % (i + 1);
        p.swap(i, j);
    }
    p
}

/// `w`'s bodies re-created so that new body k is old body perm[k].
fn permuted(w: &World<Fx>, perm: &[usize]) -> World<Fx> {
    let bodies: Vec<BodyInit<Fx>> = perm
        .iter()
        .map(|&i| BodyInit {
            shape: w.shape_indices()[i],
            pose: w.pose(i),
            vel: w.velocities()[i],
            angvel: w.angular_velocities()[i],
        })
        .collect();
    World::new(*w.config(), w.shapes().to_vec(), &bodies).unwrap()
}

fn a_pile() -> World<Fx> {
    let mut w = paper_column::<Fx>(ShapeKind::Polygon(5), 300, 21, Fx::from_num(15));
    polytap::scenes::settle(&mut w, 20_000)
        .unwrap()
        .expect("settles");
    w
}

#[test]
fn broad_phase_pairs_are_the_same_pairs_renamed() {
    let w = a_pile();
    let perm = permutation(w.body_count(), 1);
    let v = permuted(&w, &perm);
    let ext = vec![Fx::from_num(1.02); w.body_count()];
    let (mut a, mut b) = (Vec::new(), Vec::new());
    SweepAndPrune::default().pairs(w.positions(), &ext, &mut a);
    SweepAndPrune::default().pairs(v.positions(), &ext, &mut b);
    let rename = |k: u64| {
        let (i, j) = (perm[(k >> 32) as usize], perm[(k & 0xffff_ffff) as usize]);
        ((i.min(j) as u64) << 32) | i.max(j) as u64
    };
    let mut b: Vec<u64> = b.into_iter().map(rename).collect();
    b.sort_unstable();
    assert!(a.len() > 500);
    assert_eq!(a, b);
}

#[test]
fn manifolds_are_the_same_geometry_in_either_order() {
    let w = a_pile();
    let perm = permutation(w.body_count(), 2);
    let v = permuted(&w, &perm);
    let margin = w.config().solver.contact_margin;
    let mut checked = 0;
    for i in 0..v.body_count() {
        for j in i + 1..v.body_count() {
            let m = collide::collide(v.shape_of(i), &v.pose(i), v.shape_of(j), &v.pose(j), margin);
            if m.is_empty() {
                continue;
            }
            let (oi, oj) = (perm[i], perm[j]);
            let o = collide::collide(
                w.shape_of(oi),
                &w.pose(oi),
                w.shape_of(oj),
                &w.pose(oj),
                margin,
            );
            assert_eq!(m, o, "pair ({i}, {j}) = old ({oi}, {oj})");
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked} manifolds compared");
}

#[test]
fn measurement_does_not_depend_on_creation_order() {
    let w = a_pile();
    for seed in 0..4 {
        let v = permuted(&w, &permutation(w.body_count(), seed));
        assert_eq!(
            packing_fraction(&v),
            packing_fraction(&w),
            "permutation {seed}"
        );
    }
}

#[test]
fn motion_before_particles_touch_does_not_depend_on_creation_order() {
    // A loose column: particles fall freely, the lowest ones meet the floor and walls, and
    // only later touch each other.
    before_touching(paper_column::<Fx>(
        ShapeKind::Polygon(5),
        300,
        21,
        Fx::from_num(15),
    ));
}

#[test]
fn the_same_holds_with_the_soft_step() {
    let mut cfg = polytap::config::WorldConfig::<Fx>::paper(Fx::from_num(15));
    cfg.solver = cfg.solver.soft_step();
    let shape = polytap::scenes::paper_shape::<Fx>(ShapeKind::Polygon(5)).unwrap();
    before_touching(polytap::scenes::loose_column(cfg, shape, 300, 21).unwrap());
}

/// Step `w` and a permuted copy until two particles touch: every body's motion, to the bit.
fn before_touching(mut w: World<Fx>) {
    let perm = permutation(w.body_count(), 5);
    let mut v = permuted(&w, &perm);
    let mut steps = 0;
    loop {
        w.step().unwrap();
        v.step().unwrap();
        steps += 1;
        // The contacts solved in this step: once two particles are in contact (even a
        // speculative one), the visiting order may matter and the rule no longer applies.
        if w.contacts().iter().any(|c| !c.is_wall()) || v.contacts().iter().any(|c| !c.is_wall()) {
            break;
        }
        for (k, &i) in perm.iter().enumerate() {
            assert_eq!(v.positions()[k], w.positions()[i], "step {steps}, body {i}");
            assert_eq!(v.rotations()[k], w.rotations()[i]);
            assert_eq!(v.velocities()[k], w.velocities()[i]);
        }
        assert!(steps < 5000);
    }
    let walls = w.contacts().iter().filter(|c| c.is_wall()).count();
    println!("identical for {steps} steps, with {walls} wall contacts at the end");
    assert!(steps > 10 && walls > 0);
    let _ = Vec2::<Fx>::ZERO.x.to_f64();
}
