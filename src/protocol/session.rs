//! The protocol as one I/O-free session: place the particles, settle the deposit, then tap
//! through a Γ schedule, yielding one [`TapRecord`] per tap (φ, φ_area, height, steps,
//! settled, state hash). It writes no file and prints nothing; a stop flag is polled inside
//! every long loop. `polytap run` writes what it yields (run.rs), and the trade-off, the cost
//! estimate, pile pictures and the tests drive the same session, so there is one protocol
//! path. (The step benchmarks build never-sleeping worlds in code, `scenes.rs`.)
//!
//! The session is a pure function of its scene (and, after [`Session::restore`], of the
//! checkpoint): the records, the hashes and the state at every tap boundary are the same
//! whoever drives it.
//!
//! ```
//! use polytap::num::Fx;
//! use polytap::protocol::session::TapEnd;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = polytap::scene::Scene::preset("tiny")?; // 30 pentagons, 6 taps
//! let mut s = scene.session::<Fx>()?;
//! s.settle(None)?;
//! while let TapEnd::Tap(r) = s.tap(None)? {
//!     println!("tap {} Γ {} φ {:.4} {}", r.tap, r.gamma, r.packing.phi, r.hash);
//! }
//! assert_eq!(s.taps_done(), 6);
//! # Ok(())
//! # }
//! ```

use crate::config::WorldConfig;
use crate::measure::{self, PackingFraction, Tensor};
use crate::num::{Fx, Scalar};
use crate::protocol::deposition::{PlacementError, random_placement_until};
use crate::protocol::schedule::{Branch, Schedule, format_gamma};
use crate::protocol::tap::{settle, tap_watched};
use crate::rng::Pcg32;
use crate::shape::Shape;
use crate::state::checkpoint::{CheckpointData, CheckpointError, WorldSnapshot};
use crate::state::hash::{Encoder, StateHash, encode_world};
use crate::world::{BodyInit, StepError, World};
use core::fmt;
use std::sync::atomic::AtomicBool;

/// Why a session could not go on.
#[derive(Debug)]
pub enum SessionError {
    /// The scene cannot be set up (a bad shape, a world the engine refuses): the user's to
    /// fix; nothing was simulated.
    Input(String),
    /// The particles do not fit the box (`ValidScene::session` names the key to change).
    Placement(PlacementError),
    /// A step failed (`during` says where: the preparation, or which tap at which Γ).
    Step { during: String, error: StepError },
}

impl fmt::Display for SessionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SessionError::Input(m) => f.write_str(m),
            SessionError::Placement(PlacementError::TooNarrow { needed }) => write!(
                f,
                "the box is too narrow to place particles (allowed: wider than {needed})"
            ),
            SessionError::Placement(PlacementError::TooHigh { placed, height }) => write!(
                f,
                "only {placed} particles found a place below the top of the box (the loose column grew to {height:.1})"
            ),
            SessionError::Placement(PlacementError::Interrupted) => {
                f.write_str("interrupted while placing")
            }
            SessionError::Step { during, error } => write!(f, "{during}: {error}"),
        }
    }
}

impl std::error::Error for SessionError {}

/// How the deposit's settling went.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Preparation {
    /// Steps from the loose random column to rest (or to the cap).
    pub steps: u64,
    /// Whether the deposit came to rest within the scene's `settle_step_cap`.
    pub settled: bool,
}

/// What [`Session::settle`] ended with.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Settling {
    Done(Preparation),
    /// The stop flag was set after `steps` steps; the world is mid-settle (a resumed run
    /// settles again from the placement, bit-exactly).
    Interrupted {
        steps: u64,
    },
}

/// One tap, measured at rest (or at the step cap).
#[derive(Clone, Debug, PartialEq)]
pub struct TapRecord {
    /// The tap's number, 1-based over the whole schedule.
    pub tap: u64,
    /// The level's index in the schedule and the tap's 1-based position within it.
    pub level: usize,
    pub within: u64,
    pub gamma: Fx,
    pub branch: Branch,
    /// Whether the schedule averages this tap into its level's statistics.
    pub averaged: bool,
    pub steps: u64,
    /// The box landed and the pile came to rest within the step cap.
    pub settled: bool,
    /// φ, φ_area and the pile height after the tap (`thin` if the pile is too low for φ).
    pub packing: PackingFraction,
    /// The mean stress in φ's slab from the resting contact forces: the force moment tensor
    /// per unit area ([`measure::slab_stress`]; compression positive).
    pub stress: Tensor,
    /// The canonical state hash at this tap boundary ([`tap_hash`]).
    pub hash: StateHash,
}

/// What [`Session::tap`] ended with.
#[derive(Clone, Debug, PartialEq)]
pub enum TapEnd {
    Tap(TapRecord),
    /// The stop flag was set mid-tap after `steps` steps; the world is back at the last tap
    /// boundary and the tap is redone when the session goes on.
    Interrupted {
        steps: u64,
    },
    /// Every tap of the schedule is done.
    Finished,
}

/// Everything a session starts from: the world's configuration and its one shape, how many
/// particles to place with which seed, the schedule, and the step caps of settling and of a
/// tap. Built from a scene by `ValidScene::session`, or by hand.
#[derive(Clone, Debug)]
pub struct Plan<S: Scalar> {
    pub config: WorldConfig<S>,
    pub shape: Shape<S>,
    pub count: usize,
    pub seed: u64,
    pub schedule: Schedule,
    pub settle_cap: u64,
    pub step_cap: u64,
}

/// The protocol's state: the world, the RNG after placement, the schedule and the position in
/// it.
#[derive(Clone)]
pub struct Session<S: Scalar> {
    world: World<S>,
    rng: Pcg32,
    schedule: Schedule,
    settle_cap: u64,
    step_cap: u64,
    taps_done: u64,
    preparation: Option<Preparation>,
}

impl<S: Scalar> Session<S> {
    /// Place the plan's particles (seeded random placement, not yet settled), polling `stop`
    /// while placing; `None` if it was set. (`ValidScene::session` builds the plan of a scene.)
    pub fn place(
        plan: Plan<S>,
        stop: Option<&AtomicBool>,
    ) -> Result<Option<Session<S>>, SessionError> {
        let mut rng = Pcg32::new(plan.seed, 0);
        let poses = match random_placement_until(
            &plan.shape,
            plan.count,
            &plan.config.container,
            &mut rng,
            stop,
        ) {
            Ok(p) => p,
            Err(PlacementError::Interrupted) => return Ok(None),
            Err(e) => return Err(SessionError::Placement(e)),
        };
        let bodies: Vec<BodyInit<S>> = poses
            .into_iter()
            .map(|pose| BodyInit {
                shape: 0,
                pose,
                vel: Default::default(),
                angvel: S::ZERO,
            })
            .collect();
        let world = World::new(plan.config, vec![plan.shape], &bodies)
            .map_err(|e| SessionError::Input(e.to_string()))?;
        Ok(Some(Session {
            world,
            rng,
            schedule: plan.schedule,
            settle_cap: plan.settle_cap,
            step_cap: plan.step_cap,
            taps_done: 0,
            preparation: None,
        }))
    }

    /// Go through `schedule` instead of the scene's (the trade-off and the cost estimate tap
    /// at their own Γ values). Only before the first tap.
    pub fn with_schedule(mut self, schedule: Schedule) -> Session<S> {
        assert_eq!(self.taps_done, 0, "the schedule is chosen before tapping");
        self.schedule = schedule;
        self
    }

    /// Step the deposit until it is at rest, at most the scene's `settle_step_cap` steps.
    /// `stop` is polled after every step.
    pub fn settle(&mut self, stop: Option<&AtomicBool>) -> Result<Settling, SessionError> {
        let out =
            settle(&mut self.world, self.settle_cap, stop).map_err(|error| SessionError::Step {
                during: "preparation".into(),
                error,
            })?;
        if out.interrupted {
            return Ok(Settling::Interrupted { steps: out.steps });
        }
        let p = Preparation {
            steps: out.steps,
            settled: out.settled,
        };
        self.preparation = Some(p);
        Ok(Settling::Done(p))
    }

    /// The next tap of the schedule. `stop` is polled every 256 steps.
    pub fn tap(&mut self, stop: Option<&AtomicBool>) -> Result<TapEnd, SessionError> {
        self.tap_watched(stop, &mut |_| {})
    }

    /// [`Session::tap`], showing the world to `watch` before the launch and after every
    /// step (a movie's frames). Watching changes nothing: the same records and hashes.
    pub fn tap_watched(
        &mut self,
        stop: Option<&AtomicBool>,
        watch: &mut dyn FnMut(&World<S>),
    ) -> Result<TapEnd, SessionError> {
        if self.is_finished() {
            return Ok(TapEnd::Finished);
        }
        let n = self.taps_done + 1;
        let (li, within) = self.schedule.locate(n);
        let level = self.schedule.levels[li];
        // Only a tap that may be interrupted needs its starting point kept.
        let boundary = stop.map(|_| WorldSnapshot::capture(&self.world));
        let out = tap_watched(
            &mut self.world,
            S::from_f64(level.gamma.to_f64()),
            self.step_cap,
            stop,
            watch,
        )
        .map_err(|error| SessionError::Step {
            during: format!("tap {n} (Γ = {})", format_gamma(level.gamma)),
            error,
        })?;
        if out.interrupted {
            if let Some(b) = boundary {
                b.restore(&mut self.world)
                    .expect("a snapshot of this world restores onto it");
            }
            return Ok(TapEnd::Interrupted { steps: out.steps });
        }
        self.taps_done = n;
        let packing = measure::packing_fraction(&self.world);
        Ok(TapEnd::Tap(TapRecord {
            tap: n,
            level: li,
            within,
            gamma: level.gamma,
            branch: level.branch,
            averaged: self.schedule.is_averaged(within),
            steps: out.steps,
            settled: out.settled,
            packing,
            stress: measure::slab_stress(&self.world, &packing),
            hash: tap_hash(&self.world, n, &self.rng),
        }))
    }

    /// Continue from a checkpoint taken by [`Session::checkpoint`] of the same scene (the
    /// caller checks the fingerprint and the scene): the world, the RNG, the taps done and the
    /// preparation's counts.
    pub fn restore(&mut self, c: &CheckpointData) -> Result<(), CheckpointError> {
        c.world.restore(&mut self.world)?;
        self.rng = Pcg32::from_parts(c.rng_state, c.rng_inc);
        self.taps_done = c.taps_done;
        self.preparation = Some(Preparation {
            steps: c.preparation_steps,
            settled: c.preparation_settled,
        });
        Ok(())
    }

    /// Everything that shapes the session's future, at this tap boundary.
    pub fn checkpoint(&self, scene_toml: String) -> CheckpointData {
        let (rng_state, rng_inc) = self.rng.to_parts();
        let p = self.preparation.unwrap_or(Preparation {
            steps: 0,
            settled: false,
        });
        CheckpointData {
            scene_toml,
            taps_done: self.taps_done,
            preparation_steps: p.steps,
            preparation_settled: p.settled,
            rng_state,
            rng_inc,
            world: WorldSnapshot::capture(&self.world),
            files: None,
        }
    }

    pub fn world(&self) -> &World<S> {
        &self.world
    }

    /// The PCG32 state after placement (state, increment): constant while tapping, and part of
    /// [`tap_hash`].
    pub fn rng_parts(&self) -> (u64, u64) {
        self.rng.to_parts()
    }

    /// The canonical hash at this tap boundary (the one a [`TapRecord`] carries).
    pub fn hash(&self) -> StateHash {
        tap_hash(&self.world, self.taps_done, &self.rng)
    }

    pub fn into_world(self) -> World<S> {
        self.world
    }

    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    pub fn taps_done(&self) -> u64 {
        self.taps_done
    }

    pub fn total_taps(&self) -> u64 {
        self.schedule.total_taps()
    }

    pub fn is_finished(&self) -> bool {
        self.taps_done >= self.schedule.total_taps()
    }

    /// The preparation's counts, once settled (or restored).
    pub fn preparation(&self) -> Option<Preparation> {
        self.preparation
    }
}

/// The canonical hash at a tap boundary: the world's state, the taps done, the RNG state.
pub fn tap_hash<S: Scalar>(w: &World<S>, taps_done: u64, rng: &Pcg32) -> StateHash {
    let mut e = Encoder::new();
    encode_world(&mut e, w);
    e.bytes.extend_from_slice(b"protocol");
    e.u64(taps_done);
    let (state, inc) = rng.to_parts();
    e.u64(state);
    e.u64(inc);
    StateHash::of(&e.bytes)
}
