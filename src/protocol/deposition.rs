//! Preparation: particles placed at random without overlaps in a loose column above the
//! floor, from the seeded PCG32 stream, with random orientations.
//!
//! Each particle is drawn uniformly in a region `x ∈ [e, W − e]`, `y ∈ [e, e + H]` (e = the
//! bounding radius plus the wall skin plus a gap of 1 % of the radius) and kept if its bounding
//! circle clears every one placed before (then the shapes cannot overlap, whatever their
//! orientations). The region's height `H` is chosen for a bounding-circle area fraction of
//! 0.3; after 1000 rejected draws for one particle the region grows by 10 % (deterministically)
//! and drawing continues. Orientation: a random 64-bit turn fraction.

use crate::collide::Pose;
use crate::config::BoxSpec;
use crate::num::{Rot, Scalar, Vec2};
use crate::rng::Pcg32;
use crate::shape::Shape;
use std::sync::atomic::{AtomicBool, Ordering};

/// How far from the walls and floor a centre is drawn, and the least centre distance / 2:
/// the bounding radius, the wall skin and a gap of 1 % of the radius.
pub fn placement_margin<S: Scalar>(shape: &Shape<S>, spec: &BoxSpec<S>) -> S {
    shape.bounding_radius() + spec.wall_skin + shape.radius() * S::from_ratio(1, 100)
}

/// Where the loose column starts: the margin `e`, the area `N·π·e²` its bounding circles
/// cover, and the starting height of the region.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ColumnStart<S> {
    pub e: S,
    pub area: S,
    pub height: S,
}

/// The loose column's start (see the module docs), or why the box is too narrow for it.
/// Scene validation calls this in f64 to refuse what the placement would.
pub fn column_start<S: Scalar>(
    shape: &Shape<S>,
    count: usize,
    spec: &BoxSpec<S>,
) -> Result<ColumnStart<S>, PlacementError> {
    let e = placement_margin(shape, spec);
    let usable = (spec.width - e) - e;
    if usable <= S::ZERO {
        return Err(PlacementError::TooNarrow {
            needed: (e * S::TWO).to_f64(),
        });
    }
    // H = count · π e² / (0.3 · usable)
    let area = S::PI * e * e * S::from_int(count.min(i32::MAX as usize) as i32);
    let height = area.divide(S::from_ratio(3, 10) * usable).max(e * S::TWO);
    Ok(ColumnStart { e, area, height })
}

/// Why a placement could not be made.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum PlacementError {
    /// The box is not wider than one particle with its margins (`2e`).
    TooNarrow { needed: f64 },
    /// The region grew above the box before every particle found a place.
    TooHigh { placed: usize, height: f64 },
    /// Stopped by the caller's flag.
    Interrupted,
}

/// Poses of `count` non-overlapping copies of `shape` (see the module docs).
pub fn random_placement<S: Scalar>(
    shape: &Shape<S>,
    count: usize,
    spec: &BoxSpec<S>,
    rng: &mut Pcg32,
) -> Vec<Pose<S>> {
    random_placement_until(shape, count, spec, rng, None).expect("placement in a box that fits it")
}

/// [`random_placement`], refusing a box that cannot hold the particles (too narrow for one, or
/// the region grown above the box's height) instead of looping or dividing by zero, and
/// polling `stop` every 1024 draws. The draws are those of [`random_placement`].
pub fn random_placement_until<S: Scalar>(
    shape: &Shape<S>,
    count: usize,
    spec: &BoxSpec<S>,
    rng: &mut Pcg32,
    stop: Option<&AtomicBool>,
) -> Result<Vec<Pose<S>>, PlacementError> {
    let ColumnStart { e, height, .. } = column_start(shape, count, spec)?;
    let mut height = height;
    let min_d2 = (e * S::TWO) * (e * S::TWO);
    let (x_lo, x_hi) = (e, spec.width - e);
    let mut placed: Vec<Vec2<S>> = Vec::with_capacity(count);
    let mut poses = Vec::with_capacity(count);
    let mut draws = 0u32;
    while placed.len() < count {
        let mut tries = 0;
        let p = loop {
            draws = draws.wrapping_add(1);
            if draws % 1024 == 0 && stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                return Err(PlacementError::Interrupted);
            }
            let cand = Vec2::new(rng.uniform(x_lo, x_hi), rng.uniform(e, e + height));
            let clear = placed.iter().all(|q| {
                let d = cand - *q;
                d.max_abs() >= e * S::TWO || d.length_squared() >= min_d2
            });
            if clear {
                break cand;
            }
            tries += 1;
            if tries == 1000 {
                height = height + height * S::from_ratio(1, 10);
                tries = 0;
                if e + height >= spec.height {
                    return Err(PlacementError::TooHigh {
                        placed: placed.len(),
                        height: (e + height).to_f64(),
                    });
                }
            }
        };
        placed.push(p);
        poses.push(Pose::new(p, Rot::from_turn_bits(rng.next_u64())));
    }
    Ok(poses)
}
