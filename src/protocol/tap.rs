//! One tap: launch the box at v0 = Γ and step until it has landed and the pile is at rest,
//! or until the step cap (a capped tap is reported as not settled, never silently accepted).

use crate::num::Scalar;
use crate::world::{StepError, World};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a tap ended.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct TapOutcome {
    /// Steps taken.
    pub steps: u64,
    /// The box landed and the pile came to rest within the cap.
    pub settled: bool,
    /// Stopped early because `stop` was set (the world is mid-tap).
    pub interrupted: bool,
}

/// Tap `w` at intensity `gamma`, at most `cap` steps. `stop` is polled every 256 steps.
pub fn tap<S: Scalar>(
    w: &mut World<S>,
    gamma: S,
    cap: u64,
    stop: Option<&AtomicBool>,
) -> Result<TapOutcome, StepError> {
    w.tap(gamma);
    let mut steps = 0u64;
    while !w.is_at_rest() && steps < cap {
        w.step()?;
        steps += 1;
        if steps % 256 == 0 && stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Ok(TapOutcome {
                steps,
                settled: false,
                interrupted: true,
            });
        }
    }
    Ok(TapOutcome {
        steps,
        settled: w.is_at_rest(),
        interrupted: false,
    })
}
