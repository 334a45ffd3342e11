//! The world's parameters: gravity, materials (a pair table), the box, solver knobs, the rest
//! criterion and the state bounds, each with the paper's value (or Box2D 2.x's, where the
//! paper relies on the library's default) and a validation that names the bad value and says
//! what is allowed. Built from a scene file by `scene.rs`; the solver never reads a file.

use crate::num::{Scalar, Vec2};
use crate::ranges::{Range, range};
use core::fmt;

/// Friction and restitution of one pair type. Static and dynamic friction are equal (the
/// paper: μs = μd), as in Box2D.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Material<S> {
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: S,
    /// Normal restitution ε ∈ [0, 1].
    pub restitution: S,
}

/// The pair table: particle–particle and particle–wall values are given directly (no mixing
/// rule; Box2D 2.x would mix √(μ₁μ₂) and max(ε₁, ε₂), which cannot produce the paper's pair).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Materials<S> {
    pub particle_particle: Material<S>,
    pub particle_wall: Material<S>,
}

impl<S: Scalar> Materials<S> {
    /// μ = 0.5 / ε = 0.058 between particles, μ = 0.07 / ε = 0.058 against the box.
    pub fn paper() -> Self {
        Materials {
            particle_particle: Material {
                friction: S::from_f64(0.5),
                restitution: S::from_f64(0.058),
            },
            particle_wall: Material {
                friction: S::from_f64(0.07),
                restitution: S::from_f64(0.058),
            },
        }
    }
}

/// The box: a floor and two side walls (half-planes) that move together, vertically only.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BoxSpec<S> {
    /// Inner width; the walls are the planes x = 0 and x = width.
    pub width: S,
    /// Height of the side walls above the floor (the box has no ceiling; a particle above it is
    /// out of bounds).
    pub height: S,
    /// Rounding radius of the walls and floor, like a Box2D polygon's skin.
    pub wall_skin: S,
}

impl<S: Scalar> BoxSpec<S> {
    /// 24.8 × 2000, walls with Box2D's polygon skin of 0.01.
    pub fn paper() -> Self {
        BoxSpec {
            width: S::from_f64(24.8),
            height: S::from_int(2000),
            wall_skin: S::from_f64(0.01),
        }
    }
}

/// Every knob of the contact solver. Defaults (`paper`) are the paper's δt and iteration count
/// and Box2D 2.x's constants in the paper's units (r = 1, g = 1); see ARCHITECTURE.md.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SolverParams<S> {
    /// Time step δt. Paper: 0.025·√(d/g) with d = 2r, i.e. 0.025·√2 ≈ 0.035355.
    pub dt: S,
    /// Velocity sweeps per step. Paper: "typically 20".
    pub velocity_iterations: u32,
    /// Position-correction sweeps per step (at most; they stop early once every contact is
    /// within 3 slops). Box2D 2.0 used one count for both; the paper's 20 is taken for both.
    pub position_iterations: u32,
    /// Penetration allowed before position correction pushes (b2_linearSlop = 0.005); the
    /// soft step's push-out leaves the same overlap alone (`soft.rs`).
    pub linear_slop: S,
    /// Fraction of the remaining overlap corrected per position sweep (b2_baumgarte = 0.2).
    pub baumgarte: S,
    /// Largest position correction of one contact in one sweep (b2_maxLinearCorrection = 0.2).
    pub max_linear_correction: S,
    /// Restitution acts only on impacts faster than this (b2_velocityThreshold = 1.0).
    pub restitution_threshold: S,
    /// Contact points are kept up to this positive separation, as speculative constraints.
    /// Box2D 2.x keeps none (0, the paper preset): measured against Box2D 2.3.1, a margin of
    /// 0.01 lowers φ by 0.003–0.033 (peers/FIDELITY.md).
    pub contact_margin: S,
    /// Largest displacement of a body in one step (b2_maxTranslation = 2.0).
    pub max_translation: S,
    /// Largest rotation of a body in one step (b2_maxRotation = π/2).
    pub max_rotation: S,
    /// Solve the two normal impulses of a two-point manifold together (Box2D 2.x block
    /// solver, on by default there).
    pub block_solver: bool,
    /// Warm-start a pair overlapping by more than 4 linear slops whose feature ids all changed
    /// from its old points' total impulses (`Contact::inherit`). Box2D 2.x has no such rule: it
    /// matches points by id only (off). On lowers φ at Γ = 5 by 0.002–0.004 against Box2D
    /// 2.3.1 (peers/FIDELITY.md).
    pub deep_warm_start: bool,
    /// Which contact solver steps the world: Box2D 2.x's (the paper's; the default) or the
    /// soft step of Box2D v3's lineage (`soft`).
    pub kind: SolverKind,
    /// The soft step's knobs (used only when `kind` is [`SolverKind::SoftStep`]).
    pub soft: SoftStepParams<S>,
}

/// The two contact solvers (ARCHITECTURE.md, "One step, two solvers").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// Sequential impulses with `velocity_iterations` sweeps, then `position_iterations` of
    /// position correction: Box2D 2.x, whose numbers the paper reports (`solver.rs`).
    #[default]
    Box2d2x,
    /// Box2D v3's soft step: `substeps` sub-steps of warm start, one soft solve and one relax
    /// pass, then one restitution pass; no position correction (`soft.rs`).
    SoftStep,
}

/// What a scene file allows for `solver.kind`.
pub const SOLVER_KINDS_ALLOWED: &str =
    "\"box2d_2x\" (the paper's solver) or \"soft_step\" (Box2D v3's)";

impl SolverKind {
    /// As scene files write it: "box2d_2x" or "soft_step".
    pub const fn name(self) -> &'static str {
        match self {
            SolverKind::Box2d2x => "box2d_2x",
            SolverKind::SoftStep => "soft_step",
        }
    }

    pub fn parse(name: &str) -> Option<SolverKind> {
        [SolverKind::Box2d2x, SolverKind::SoftStep]
            .into_iter()
            .find(|k| k.name() == name)
    }

    /// The paper's solver (which a resolved scene leaves implicit).
    pub fn is_box2d_2x(&self) -> bool {
        *self == SolverKind::Box2d2x
    }
}

impl serde::Serialize for SolverKind {
    fn serialize<Z: serde::Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
        s.serialize_str(self.name())
    }
}

/// Only the two names; anything else is refused with what is allowed.
impl<'de> serde::Deserialize<'de> for SolverKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = SolverKind;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(f, "solver.kind: {SOLVER_KINDS_ALLOWED}")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SolverKind, E> {
                SolverKind::parse(v).ok_or_else(|| {
                    E::custom(format!(
                        "solver.kind: {v:?} is not a solver (allowed: {SOLVER_KINDS_ALLOWED})"
                    ))
                })
            }
        }
        d.deserialize_str(V)
    }
}

/// Knobs of the soft step. Defaults ([`SoftStepParams::defaults`]): Box2D v3's
/// (`b2DefaultWorldDef`) in the paper's units, and polytap's push-out slop.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SoftStepParams<S> {
    /// Sub-steps per step (Box2D v3's recommended 4). Contacts are found once per step.
    pub substeps: u32,
    /// Contact stiffness in cycles per time unit (`contactHertz` = 30), capped at an eighth
    /// of the sub-step rate as Box2D v3 does; the same for contacts with the box (`soft.rs`
    /// says why Box2D v3's doubling for static bodies is not taken).
    pub contact_hertz: S,
    /// Contact damping ratio ζ (`contactDampingRatio` = 10).
    pub damping_ratio: S,
    /// Largest speed at which an overlap is pushed apart (`contactSpeed` = 3 r per time unit).
    pub contact_speed: S,
    /// Overlap the push-out leaves alone (Box2D v3: none; `soft.rs` says why polytap keeps
    /// some).
    pub push_out_slop: S,
}

impl<S: Scalar> SoftStepParams<S> {
    /// Box2D v3's knobs, with 0.001 of push-out slop where Box2D v3 has none (`soft.rs`).
    pub fn defaults() -> Self {
        SoftStepParams {
            substeps: 4,
            contact_hertz: S::from_int(30),
            damping_ratio: S::from_int(10),
            contact_speed: S::from_int(3),
            push_out_slop: S::from_f64(0.001),
        }
    }
}

impl<S: Scalar> SolverParams<S> {
    pub fn paper() -> Self {
        SolverParams {
            dt: S::from_f64(0.035_355_339_059_327_376),
            velocity_iterations: 20,
            position_iterations: 20,
            linear_slop: S::from_f64(0.005),
            baumgarte: S::from_f64(0.2),
            max_linear_correction: S::from_f64(0.2),
            restitution_threshold: S::ONE,
            contact_margin: S::ZERO,
            max_translation: S::TWO,
            max_rotation: S::PI * S::HALF,
            block_solver: true,
            deep_warm_start: true,
            kind: SolverKind::Box2d2x,
            soft: SoftStepParams::defaults(),
        }
    }

    /// These parameters with the soft step at its defaults, and Box2D v3's speculative
    /// distance (4 linear slops = 0.02) as the contact margin: the soft step finds contacts
    /// once per step, so it needs points a little ahead of touching.
    pub fn soft_step(mut self) -> Self {
        self.kind = SolverKind::SoftStep;
        self.soft = SoftStepParams::defaults();
        self.contact_margin = self.linear_slop * S::from_int(4);
        self
    }
}

/// When a pile counts as at rest: every particle's speed |v| ≤ `linear` and rim speed
/// r·|ω| ≤ `angular`, continuously for `duration` time units. Box2D 2.x puts a body to sleep
/// after b2_timeToSleep = 0.5 s below b2_linearSleepTolerance = 0.01 m/s and
/// b2_angularSleepTolerance = 2°/s; in the paper's units (r = 1) those are the defaults, with
/// the angular tolerance applied to the rim speed (0.0349 r/time) so it means the same for
/// every particle size.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RestCriterion<S> {
    pub linear: S,
    pub angular: S,
    pub duration: S,
    /// Put the pile to sleep once it is at rest, as Box2D 2.x does with an island whose bodies
    /// have all been slow for `duration`: every velocity is set to zero and the pile stays
    /// frozen (steps change nothing) until the next tap wakes it.
    pub sleep: bool,
}

impl<S: Scalar> RestCriterion<S> {
    pub fn paper() -> Self {
        RestCriterion {
            linear: S::from_f64(0.01),
            angular: S::from_f64(0.034_906_585_039_886_59), // 2°/s in rad/s, times r = 1
            duration: S::HALF,
            sleep: true,
        }
    }
}

/// State bounds checked every step: beyond them the world stops with an error naming the body
/// and the step, long before any Q32.32 quantity could overflow.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Bounds<S> {
    /// Largest |vx|, |vy| of any particle.
    pub max_speed: S,
    /// Largest |ω| of any particle.
    pub max_angular_speed: S,
    /// How far outside the box (beyond walls, below the floor, above the wall tops) a centre
    /// may be before it counts as escaped.
    pub escape_margin: S,
}

impl<S: Scalar> Bounds<S> {
    /// Bounds from the scene: nothing in a tapped box should move faster than twice the sum of
    /// the fastest box speed and free fall from the top of the box, plus one unit; nothing
    /// should spin faster than that speed over the smallest radius; a centre more than one
    /// particle diameter outside the box has escaped.
    pub fn derive(
        gravity: Vec2<S>,
        box_height: S,
        max_box_speed: S,
        min_radius: S,
        max_radius: S,
    ) -> Self {
        let g = gravity.x.abs().max(gravity.y.abs());
        let fall = (S::TWO * g * box_height).sqrt();
        let max_speed = S::TWO * (fall + max_box_speed.abs()) + S::ONE;
        Bounds {
            max_speed,
            max_angular_speed: max_speed.divide(min_radius),
            escape_margin: max_radius * S::TWO,
        }
    }
}

/// Everything that parameterises a world (but not its bodies).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct WorldConfig<S> {
    pub gravity: Vec2<S>,
    pub materials: Materials<S>,
    pub container: BoxSpec<S>,
    pub solver: SolverParams<S>,
    pub rest: RestCriterion<S>,
    pub bounds: Bounds<S>,
    /// Material density of every particle. 1/π makes a unit disk's mass 1 (the paper's unit).
    pub density: S,
}

impl<S: Scalar> WorldConfig<S> {
    /// The paper's world for particles of radius 1, with bounds for taps up to `max_gamma`.
    pub fn paper(max_gamma: S) -> Self {
        let gravity = Vec2::new(S::ZERO, -S::ONE);
        let container = BoxSpec::paper();
        WorldConfig {
            gravity,
            materials: Materials::paper(),
            container,
            solver: SolverParams::paper(),
            rest: RestCriterion::paper(),
            bounds: Bounds::derive(gravity, container.height, max_gamma, S::ONE, S::ONE),
            density: S::ONE.divide(S::PI),
        }
    }

    /// Check every value against its range in [`crate::ranges::RANGES`] (the table the scene
    /// validation reads too); the error names the parameter and says what is allowed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.solver;
        let soft = &s.soft;
        let count = |v: u32| i64::from(v);
        for (key, v) in [
            ("solver.velocity_iterations", count(s.velocity_iterations)),
            ("solver.position_iterations", count(s.position_iterations)),
            ("solver.substeps", count(soft.substeps)),
        ] {
            let r = range(key);
            if !r.holds_int(v) {
                return Err(ConfigError::new(r, v as f64));
            }
        }
        let pp = &self.materials.particle_particle;
        let pw = &self.materials.particle_wall;
        let (c, rest, b) = (&self.container, &self.rest, &self.bounds);
        for (key, v) in [
            ("solver.dt", s.dt),
            ("solver.linear_slop", s.linear_slop),
            ("solver.baumgarte", s.baumgarte),
            ("solver.max_linear_correction", s.max_linear_correction),
            ("solver.restitution_threshold", s.restitution_threshold),
            ("solver.contact_margin", s.contact_margin),
            ("solver.max_translation", s.max_translation),
            ("solver.max_rotation", s.max_rotation),
            ("solver.contact_hertz", soft.contact_hertz),
            ("solver.damping_ratio", soft.damping_ratio),
            ("solver.contact_speed", soft.contact_speed),
            ("solver.push_out_slop", soft.push_out_slop),
            ("materials.particle_particle.friction", pp.friction),
            ("materials.particle_particle.restitution", pp.restitution),
            ("materials.particle_wall.friction", pw.friction),
            ("materials.particle_wall.restitution", pw.restitution),
            ("gravity.x", self.gravity.x),
            ("gravity.y", self.gravity.y),
            ("box.width", c.width),
            ("box.height", c.height),
            ("box.wall_skin", c.wall_skin),
            ("rest.linear", rest.linear),
            ("rest.angular", rest.angular),
            ("rest.duration", rest.duration),
            ("particles.density", self.density),
            ("bounds.max_speed", b.max_speed),
            ("bounds.max_angular_speed", b.max_angular_speed),
        ] {
            let r = range(key);
            if !r.holds_in(v) {
                return Err(ConfigError::new(r, v.to_f64()));
            }
        }
        Ok(())
    }
}

/// A parameter outside its allowed range.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub name: &'static str,
    pub value: f64,
    pub allowed: String,
}

impl ConfigError {
    fn new(r: &Range, value: f64) -> ConfigError {
        ConfigError {
            name: r.key,
            value,
            allowed: r.allowed(),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is not allowed (allowed: {})",
            self.name, self.value, self.allowed
        )
    }
}

impl std::error::Error for ConfigError {}
