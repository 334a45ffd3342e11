//! Contract: the packing-fraction estimators measure what they say. A perfect square lattice
//! that fills the box wall to wall has φ_area = 1 exactly (to f64 rounding) and φ (number
//! density) = 1 within the estimator's resolution — one row of centres entering or leaving
//! the slab, ±s/(H/2) for rows of height s; and on hand-built configurations the two
//! estimators agree where they must (whole rows inside the slab) and differ by the edge
//! rows only.
//!
//! The packing height `H` is the mean height of the top layer's worth of centres (see
//! `polytap::measure::PackingFraction`), which for a full lattice is the top row's centre.
#![allow(clippy::float_arithmetic)]

use polytap::collide::Pose;
use polytap::config::WorldConfig;
use polytap::measure::packing_fraction;
use polytap::num::{Rot, Vec2};
use polytap::shape::Shape;
use polytap::world::{BodyInit, World};

/// `cols × rows` squares of circumradius 1 (side √2) on a lattice, in a box exactly
/// `cols` sides wide; `offset` shifts every row up by a fraction of a side.
fn lattice(cols: usize, rows: usize, offset: f64) -> World<f64> {
    let side = 2f64.sqrt();
    let mut config = WorldConfig::<f64>::paper(15.0);
    config.container.width = side * cols as f64;
    config.container.wall_skin = 0.0;
    let shape = Shape::polygon(4, 1.0, 0.0).unwrap();
    // Face 0 of every polygon is flat at the bottom: a square's edges are axis-aligned as is.
    let q = Rot::<f64>::IDENTITY;
    let mut bodies = Vec::new();
    for j in 0..rows {
        for i in 0..cols {
            let p = Vec2::new(side * (i as f64 + 0.5), side * (j as f64 + 0.5 + offset));
            bodies.push(BodyInit {
                shape: 0,
                pose: Pose::new(p, q),
                vel: Vec2::ZERO,
                angvel: 0.0,
            });
        }
    }
    World::new(config, vec![shape], &bodies).unwrap()
}

#[test]
fn a_perfect_square_lattice_has_unit_packing_fraction() {
    let side = 2f64.sqrt();
    for rows in [20, 33, 40] {
        for offset in [0.0, 0.1, 0.37] {
            let w = lattice(17, rows, offset);
            let pf = packing_fraction(&w);
            let resolution = side / (pf.height / 2.0);
            println!(
                "rows {rows}, offset {offset}: H {:.4}, φ {:.6} (resolution {resolution:.4}), φ_area {:.12}",
                pf.height, pf.phi, pf.phi_area
            );
            assert!((pf.phi - 1.0).abs() <= resolution + 1e-12, "φ = {}", pf.phi);
            assert!(
                (pf.phi_area - 1.0).abs() < 1e-12,
                "φ_area = {}",
                pf.phi_area
            );
        }
    }
}

#[test]
fn the_estimators_agree_when_the_slab_edges_fall_between_rows() {
    // 40 rows: H = top-row centre = 39.5 s (+ offset), the slab spans H/4..3H/4. Choose the
    // offset so that both slab edges fall exactly midway between two row centres (on row
    // boundaries); then whole rows lie inside and the two estimators agree exactly.
    let side = 2f64.sqrt();
    let rows = 40usize;
    // With rows at (j + 0.5 + o)·s, H = (rows − 0.5 + o)·s; we want H/4 = m·s for integer m
    // and 3H/4 = (3m)·s: H = 4m·s → o = 4m − rows + 0.5. Take m = 10: o = 0.5.
    let w = lattice(17, rows, 0.5);
    let pf = packing_fraction(&w);
    assert!((pf.height - 40.0 * side).abs() < 1e-9, "H = {}", pf.height);
    println!(
        "φ {:.12}, φ_area {:.12}, centres in slab {}",
        pf.phi, pf.phi_area, pf.in_slab
    );
    assert_eq!(pf.in_slab, 20 * 17);
    assert!((pf.phi - pf.phi_area).abs() < 1e-12);
    assert!((pf.phi - 1.0).abs() < 1e-12);
}

/// The φ guard: a lattice whose slab (H/2) is lower than two bounding diameters (a pile lower
/// than 8 bounding radii: one to six rows of squares here) is flagged thin; a taller one is
/// not, and reads 1 within the count's resolution of one row against the slab.
#[test]
fn a_pile_too_thin_for_the_slab_is_flagged() {
    let side = 2f64.sqrt();
    for rows in 1..=40 {
        let pf = packing_fraction(&lattice(17, rows, 0.0));
        // H = (rows − 0.5)·√2 < 8 below 6.2 rows.
        assert_eq!(
            pf.thin,
            rows <= 6,
            "{rows} rows: H {:.3}, φ {:.3}",
            pf.height,
            pf.phi
        );
        if !pf.thin {
            let resolution = side / (pf.height / 2.0);
            assert!(
                (pf.phi - 1.0).abs() <= resolution + 1e-12,
                "{rows} rows: φ {}",
                pf.phi
            );
        }
    }
}
