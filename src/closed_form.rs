//! Closed-form probes of a world configuration: scenes whose exact answer is known, run under
//! any solver setting, measured as an error against that answer. The trade-off table reports
//! them next to its statistical accuracy (`tradeoff`); the closed-form tests assert the same
//! physics for the paper's settings.
//!
//! All three use a square of circumradius 1 with the paper's skin, flat on the floor of the
//! paper's box (or a wide one), with sleeping off so that the solver, not the rest criterion,
//! decides what a resting body does:
//!
//! - **bounce**: dropped from 12.5 above the floor (impact speed 5, five times the restitution
//!   threshold), the rebound speed over the approach speed against ε (the wall restitution);
//! - **incline**: gravity tilted by tan θ = 0.7 > μ = 0.5, the fitted sliding acceleration
//!   against g (sin θ − μ cos θ);
//! - **column**: ten squares stacked flat, just touching; after 10 time units, over the next 20:
//!   the mean and largest overlap, how fast the top square sinks (creep), and the drift of the
//!   column's energy in units of M g r.
#![allow(clippy::float_arithmetic)]

use crate::collide::Pose;
use crate::config::{Material, WorldConfig};
use crate::measure;
use crate::num::{Rot, Scalar, Vec2};
use crate::shape::{Shape, ShapeKind};
use crate::world::{BodyInit, StepError, World};
use serde::{Deserialize, Serialize};

/// What the three probes measured for one configuration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Probes {
    /// Rebound ÷ approach speed, ÷ ε, minus 1.
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub bounce_error: f64,
    /// Fitted acceleration ÷ g (sin θ − μ cos θ), minus 1.
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub incline_error: f64,
    /// Mean overlap of the column's contact points, in r.
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub column_overlap_mean: f64,
    /// Largest overlap in the column over the measured 20 time units, in r.
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub column_overlap_max: f64,
    /// Sinking speed of the top square, r per time unit (positive = sinking).
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub column_creep: f64,
    /// (E(end) − E(start)) / (M g r) of the column over the measured 20 time units.
    #[serde(with = "crate::tradeoff::stats::nan_null")]
    pub column_energy_drift: f64,
}

fn square<S: Scalar>() -> Shape<S> {
    Shape::from_kind(ShapeKind::Polygon(4), S::ONE, S::from_f64(0.01)).expect("a valid square")
}

fn world_of<S: Scalar>(mut config: WorldConfig<S>, shape: Shape<S>, at: &[Vec2<S>]) -> World<S> {
    config.rest.sleep = false;
    let bodies: Vec<BodyInit<S>> = at
        .iter()
        .map(|&p| BodyInit {
            shape: 0,
            pose: Pose::new(p, Rot::IDENTITY),
            vel: Vec2::ZERO,
            angvel: S::ZERO,
        })
        .collect();
    World::new(config, vec![shape], &bodies).expect("a probe's world is valid")
}

/// Step `w` (body 0 falling) at most `steps` times: the fastest downward speed before the
/// first impact and the fastest upward speed after it, stopping once the rebound is over.
pub fn drop_speeds<S: Scalar>(w: &mut World<S>, steps: usize) -> Result<(f64, f64), StepError> {
    let (mut down, mut up, mut hit) = (0.0f64, 0.0f64, false);
    for _ in 0..steps {
        w.step()?;
        let vy = w.velocities()[0].y.to_f64();
        if !hit {
            if vy < 0.0 {
                down = down.max(-vy);
            } else if down > 0.0 {
                hit = true;
            }
        }
        if hit {
            up = up.max(vy);
            if vy < 0.0 {
                break;
            }
        }
    }
    Ok((down, up))
}

/// Rebound ratio of a square dropped flat from 12.5 above the floor, relative to ε.
pub fn bounce<S: Scalar>(config: WorldConfig<S>) -> Result<f64, StepError> {
    let eps = config.materials.particle_wall.restitution.to_f64();
    let shape = square::<S>();
    let lowest = shape.inradius() + shape.skin() + config.container.wall_skin;
    let x = config.container.width.to_f64() / 2.0;
    let p = Vec2::new(S::from_f64(x), lowest + S::from_f64(12.5));
    let mut w = world_of(config, shape, &[p]);
    let (down, up) = drop_speeds(&mut w, (12.0 / config.solver.dt.to_f64()).ceil() as usize)?;
    Ok(if down > 0.0 && eps > 0.0 {
        up / down / eps - 1.0
    } else {
        f64::NAN
    })
}

/// The least-squares acceleration 2·c₂ of x = c₀ + c₁ t + c₂ t² through `pts` (Cramer's rule
/// on the normal equations of the basis 1, t, t²).
pub fn fit_acceleration(pts: &[(f64, f64)]) -> f64 {
    let mut s = [0.0f64; 5];
    let mut r = [0.0f64; 3];
    for &(t, x) in pts {
        let mut tp = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += tp;
            if k < 3 {
                r[k] += tp * x;
            }
            tp *= t;
        }
    }
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let mut m2 = m;
    for (row, rk) in m2.iter_mut().zip(r) {
        row[2] = rk;
    }
    2.0 * det(m2) / det(m)
}

/// Sliding acceleration of a square on a floor under gravity tilted by tan θ = 0.7
/// (μ = 0.5 against the floor), relative to g (sin θ − μ cos θ). Fitted over t ∈ [3.5, 21].
pub fn incline<S: Scalar>(mut config: WorldConfig<S>) -> Result<f64, StepError> {
    let (tan, mu) = (0.7f64, 0.5f64);
    config.materials.particle_wall = Material {
        friction: S::from_f64(mu),
        restitution: config.materials.particle_wall.restitution,
    };
    config.container.width = S::from_int(200);
    let cos = 1.0 / (1.0 + tan * tan).sqrt();
    let sin = tan * cos;
    let g = config.gravity.y.to_f64().abs();
    config.gravity = Vec2::new(S::from_f64(g * sin), S::from_f64(-g * cos));
    let shape = square::<S>();
    let y0 = shape.inradius() + shape.skin() + config.container.wall_skin;
    let dt = config.solver.dt.to_f64();
    let mut w = world_of(config, shape, &[Vec2::new(S::from_int(5), y0)]);
    let steps = (21.0 / dt).ceil() as usize;
    let mut pts = Vec::with_capacity(steps);
    for k in 0..steps {
        w.step()?;
        let t = (k + 1) as f64 * dt;
        if t >= 3.5 {
            pts.push((t, w.positions()[0].x.to_f64()));
        }
    }
    let expected = g * (sin - mu * cos);
    Ok(fit_acceleration(&pts) / expected - 1.0)
}

/// Ten squares stacked flat, just touching, on the paper's floor: overlap, creep and energy
/// drift over t ∈ [10, 30].
pub fn column<S: Scalar>(config: WorldConfig<S>) -> Result<Probes, StepError> {
    let shape = square::<S>();
    let half = shape.inradius() + shape.skin();
    let x = S::from_f64(config.container.width.to_f64() / 2.0);
    let base = half + config.container.wall_skin;
    let at: Vec<Vec2<S>> = (0..10)
        .map(|k| Vec2::new(x, base + S::from_int(2 * k) * half))
        .collect();
    let dt = config.solver.dt.to_f64();
    let g = config.gravity.y.to_f64().abs().max(1e-12);
    let mut w = world_of(config, shape, &at);
    for _ in 0..(10.0 / dt).ceil() as usize {
        w.step()?;
    }
    let mass: f64 = w.masses().map(|m| m.to_f64()).sum();
    let energy = |w: &World<S>| measure::kinetic_energy(w) + measure::potential_energy(w);
    let (e0, y0) = (energy(&w), w.positions()[9].y.to_f64());
    let steps = (20.0 / dt).ceil() as usize;
    let (mut sum, mut n, mut max) = (0.0f64, 0usize, 0.0f64);
    for _ in 0..steps {
        w.step()?;
        let pen = measure::penetration(&w);
        sum += pen.mean * pen.points as f64;
        n += pen.points;
        max = max.max(pen.max);
    }
    let t = steps as f64 * dt;
    Ok(Probes {
        column_overlap_mean: if n > 0 { sum / n as f64 } else { 0.0 },
        column_overlap_max: max,
        column_creep: (y0 - w.positions()[9].y.to_f64()) / t,
        column_energy_drift: (energy(&w) - e0) / (mass * g),
        ..Probes::default()
    })
}

/// All three probes under `config`.
pub fn probes<S: Scalar>(config: WorldConfig<S>) -> Result<Probes, StepError> {
    Ok(Probes {
        bounce_error: bounce(config)?,
        incline_error: incline(config)?,
        ..column(config)?
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;

    #[test]
    fn the_fit_recovers_a_parabola() {
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|k| {
                let t = k as f64 * 0.1;
                (t, 1.0 + 2.0 * t + 0.5 * 0.37 * t * t)
            })
            .collect();
        assert!((fit_acceleration(&pts) - 0.37).abs() < 1e-9);
    }

    /// The paper's settings pass the closed forms that `tests/world_closed_forms.rs` asserts
    /// with its own scenes (rebound within 10 % of ε, Coulomb sliding within 5 %), and a
    /// stacked column does not creep.
    #[test]
    fn the_paper_setting_meets_the_closed_forms() {
        let p = probes(WorldConfig::<Fx>::paper(Fx::from_num(15))).unwrap();
        println!("{p:?}");
        assert!(p.bounce_error.abs() < 0.10, "{p:?}");
        assert!(p.incline_error.abs() < 0.05, "{p:?}");
        assert!(p.column_overlap_max < 0.02, "{p:?}");
        assert!(p.column_creep.abs() < 1e-3, "{p:?}");
    }
}
