//! Measurement: quantities read off a world for tests, reports and figures (energy,
//! penetration; packing height and φ with the protocol issue). This is report code: it may use
//! f64, and it never mutates the world.
#![allow(clippy::float_arithmetic)]

use crate::collide::{self, Pose};
use crate::num::Scalar;
use crate::world::World;

/// Kinetic energy (translational + rotational), in f64.
pub fn kinetic_energy<S: Scalar>(w: &World<S>) -> f64 {
    let density = w.config().density.to_f64();
    let mut e = 0.0;
    for i in 0..w.body_count() {
        let s = w.shape_of(i);
        let m = s.area().to_f64() * density;
        let inertia = m * s.unit_inertia().to_f64();
        let v = w.velocities()[i].to_f64();
        let om = w.angular_velocities()[i].to_f64();
        e += 0.5 * m * (v.x * v.x + v.y * v.y) + 0.5 * inertia * om * om;
    }
    e
}

/// Potential energy −m g·x summed over the particles, in f64.
pub fn potential_energy<S: Scalar>(w: &World<S>) -> f64 {
    let density = w.config().density.to_f64();
    let g = w.config().gravity.to_f64();
    let mut e = 0.0;
    for i in 0..w.body_count() {
        let m = w.shape_of(i).area().to_f64() * density;
        let p = w.positions()[i].to_f64();
        e -= m * (g.x * p.x + g.y * p.y);
    }
    e
}

/// Penetration statistics at the current poses (a fresh narrow phase, margin zero):
/// the deepest overlap and the mean over overlapping points, counting particle pairs and
/// particle–wall contacts.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Penetration {
    pub max: f64,
    pub mean: f64,
    pub points: usize,
}

pub fn penetration<S: Scalar>(w: &World<S>) -> Penetration {
    let n = w.body_count();
    let walls = w.container().walls();
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    let mut count = 0;
    let mut add = |m: &collide::Manifold<S>| {
        for p in m.points() {
            let d = -p.separation.to_f64();
            if d > 0.0 {
                sum += d;
                max = max.max(d);
                count += 1;
            }
        }
    };
    // Brute force over pairs whose centres are close (measurement, not the hot path).
    let pos = w.positions();
    for i in 0..n {
        let (si, xi) = (w.shape_of(i), Pose::new(pos[i], w.rotations()[i]));
        for j in i + 1..n {
            let sj = w.shape_of(j);
            let reach = si.bounding_radius() + sj.bounding_radius();
            let d = pos[j] - pos[i];
            if d.max_abs() > reach {
                continue;
            }
            add(&collide::collide(
                si,
                &xi,
                sj,
                &Pose::new(pos[j], w.rotations()[j]),
                S::ZERO,
            ));
        }
        for wall in &walls {
            add(&collide::wall::collide(si, &xi, wall, S::ZERO));
        }
    }
    Penetration {
        max,
        mean: if count > 0 { sum / count as f64 } else { 0.0 },
        points: count,
    }
}
