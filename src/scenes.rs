//! Built-in scenes in code, shared by tests, benchmarks and (through the scene files) the CLI,
//! so a benchmarked scene is the tested one.

use crate::config::WorldConfig;
use crate::num::{Scalar, Vec2};
use crate::protocol::deposition::{PlacementError, random_placement_until};
use crate::rng::Pcg32;
use crate::shape::{Shape, ShapeError, ShapeKind};
use crate::world::{BodyInit, StepError, World, WorldError};

/// The paper's shape for `kind`: circumradius 1, polygons with Box2D's skin of 0.01.
pub fn paper_shape<S: Scalar>(kind: ShapeKind) -> Result<Shape<S>, ShapeError> {
    Shape::from_kind(kind, S::ONE, S::from_f64(0.01))
}

/// `count` copies of `shape` placed at random (seeded) in a loose column, at rest, in a world
/// with configuration `config`.
pub fn loose_column<S: Scalar>(
    config: WorldConfig<S>,
    shape: Shape<S>,
    count: usize,
    seed: u64,
) -> Result<World<S>, WorldError> {
    let mut rng = Pcg32::new(seed, 0);
    let poses =
        random_placement_until(&shape, count, &config.container, &mut rng, None).map_err(|e| {
            match e {
                PlacementError::TooNarrow { needed } => WorldError::ShapeWiderThanBox {
                    shape: 0,
                    diameter: needed,
                    width: config.container.width.to_f64(),
                },
                PlacementError::TooHigh { placed, height } => {
                    WorldError::ColumnTooHigh { placed, height }
                }
                PlacementError::Interrupted => unreachable!("no stop flag"),
            }
        })?;
    let bodies: Vec<BodyInit<S>> = poses
        .into_iter()
        .map(|pose| BodyInit {
            shape: 0,
            pose,
            vel: Vec2::ZERO,
            angvel: S::ZERO,
        })
        .collect();
    World::new(config, vec![shape], &bodies)
}

/// The paper's world (box 24.8 × 2000, its materials and δt) with `count` particles of `kind`
/// in a loose random column, bounds for taps up to Γ = `max_gamma`.
pub fn paper_column<S: Scalar>(kind: ShapeKind, count: usize, seed: u64, max_gamma: S) -> World<S> {
    let shape = paper_shape(kind).expect("paper shapes are valid");
    loose_column(WorldConfig::paper(max_gamma), shape, count, seed).expect("paper scene is valid")
}

/// Step until the pile is at rest, at most `cap` steps; the number of steps taken, or `None`
/// if the cap was hit.
pub fn settle<S: Scalar>(w: &mut World<S>, cap: usize) -> Result<Option<usize>, StepError> {
    let out = crate::protocol::tap::settle(w, cap as u64, None)?;
    Ok(out.settled.then_some(out.steps as usize))
}
