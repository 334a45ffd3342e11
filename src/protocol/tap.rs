//! Stepping to rest: one tap (launch the box at v0 = Γ and step until it has landed and the
//! pile is at rest), and settling a pile, each up to a step cap (a capped tap or deposit is
//! reported as not settled, never silently accepted). The one place the protocol steps a world.

use crate::num::Scalar;
use crate::world::{StepError, World};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a tap (or a settling) ended.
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
    tap_watched(w, gamma, cap, stop, &mut |_| {})
}

/// [`tap`], showing the world to `watch` before the launch and after every step.
pub fn tap_watched<S: Scalar>(
    w: &mut World<S>,
    gamma: S,
    cap: u64,
    stop: Option<&AtomicBool>,
    watch: &mut dyn FnMut(&World<S>),
) -> Result<TapOutcome, StepError> {
    watch(w);
    w.tap(gamma);
    step_to_rest(w, cap, stop, 256, watch)
}

/// Step `w` until it is at rest, at most `cap` steps (none if it already is). `stop` is polled
/// after every step.
pub fn settle<S: Scalar>(
    w: &mut World<S>,
    cap: u64,
    stop: Option<&AtomicBool>,
) -> Result<TapOutcome, StepError> {
    step_to_rest(w, cap, stop, 1, &mut |_| {})
}

/// Step until at rest or `cap` steps, polling `stop` every `poll` steps, showing each step's
/// world to `watch`.
fn step_to_rest<S: Scalar>(
    w: &mut World<S>,
    cap: u64,
    stop: Option<&AtomicBool>,
    poll: u64,
    watch: &mut dyn FnMut(&World<S>),
) -> Result<TapOutcome, StepError> {
    let mut steps = 0u64;
    while !w.is_at_rest() && steps < cap {
        w.step()?;
        steps += 1;
        watch(w);
        if steps % poll == 0 && stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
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
