//! Scene files: the TOML schema of a run (particles, box, gravity, materials, solver knobs,
//! rest criterion, preparation, protocol, scalar), its validation, and the built-in presets.
//!
//! Parsing rejects unknown keys and missing required keys with the parser's message (which
//! names the key, the line and the column); validation then rejects impossible values with a
//! message that names the key and says what is allowed. A scene converts into a
//! [`WorldConfig`] for either scalar at this boundary — the only place decimals from a file
//! enter the engine (`Scalar::from_f64`, the nearest representable value).
//!
//! Float arithmetic is allowed here for validating decimals (range checks such as
//! `skin ≤ radius/4`); no value computed here enters the engine — only the file's own
//! decimals, through `Scalar::from_f64`.
#![allow(clippy::float_arithmetic)]

use crate::config::{
    Bounds, BoxSpec, Material, Materials, RestCriterion, SoftStepParams, SolverKind, SolverParams,
    WorldConfig,
};
use crate::num::{Fx, Scalar, ScalarKind, Vec2};
use crate::protocol::deposition::{ColumnStart, PlacementError, column_start};
use crate::protocol::schedule::{Level, Schedule};
use crate::protocol::session::{Plan, Session, SessionError};
pub use crate::ranges::num;
use crate::ranges::range;
use crate::shape::{MAX_POLYGON_SIDES, MIN_POLYGON_SIDES, Shape, ShapeError, ShapeKind};
use core::fmt;
use serde::{Deserialize, Serialize};

/// The built-in presets, embedded in the binary.
pub const PRESETS: [(&str, &str); 4] = [
    ("paper", include_str!("../scenes/paper.toml")),
    ("quick", include_str!("../scenes/quick.toml")),
    ("survey", include_str!("../scenes/survey.toml")),
    ("tiny", include_str!("../scenes/tiny.toml")),
];

/// A scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// "fixed" (Q32.32, bit-reproducible; the default) or "f64" (same-platform reference).
    #[serde(default = "default_scalar")]
    pub scalar: ScalarKind,
    pub particles: Particles,
    #[serde(rename = "box")]
    pub container: BoxSection,
    #[serde(default)]
    pub gravity: Gravity,
    #[serde(default)]
    pub materials: MaterialsSection,
    #[serde(default)]
    pub solver: SolverSection,
    #[serde(default)]
    pub rest: RestSection,
    pub preparation: Preparation,
    pub protocol: Protocol,
    /// Optional outputs beyond taps.csv and levels.csv (they change no physics).
    #[serde(default, skip_serializing_if = "OutputSection::is_empty")]
    pub output: OutputSection,
}

/// `[output]`: what a run writes besides its taps and levels.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// `states = { every = K }`: the microstate after every K-th tap (and the settled
    /// deposit, tap 0) into the run's `states/` directory (`rundir::states`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub states: Option<StatesOutput>,
}

impl OutputSection {
    pub fn is_empty(&self) -> bool {
        self.states.is_none()
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "output.states: a table { every = K }, K a whole number of taps (1 to 100000000)"
)]
pub struct StatesOutput {
    /// Store the state after every `every`-th tap.
    pub every: i64,
}

fn default_scalar() -> ScalarKind {
    ScalarKind::Fixed
}

/// A shape in a scene file: a number of sides in `MIN_POLYGON_SIDES..=MAX_POLYGON_SIDES`, or
/// the word "disk" (any case). Only valid shapes exist: the parser and `--shape` refuse the
/// rest with what is allowed.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ShapeSpec {
    Sides(u8),
    Disk,
}

/// What a scene file allows for `particles.shape`.
const SHAPES_ALLOWED: &str =
    "a whole number of sides 3..=64 (written without a decimal point), or \"disk\"";

impl ShapeSpec {
    /// A polygon of `n` sides, if `n` is in range.
    pub fn sides(n: i64) -> Result<ShapeSpec, String> {
        match u8::try_from(n) {
            Ok(k) if (MIN_POLYGON_SIDES..=MAX_POLYGON_SIDES).contains(&u32::from(k)) => {
                Ok(ShapeSpec::Sides(k))
            }
            _ => Err(format!(
                "{n} sides is out of range (allowed: {SHAPES_ALLOWED})"
            )),
        }
    }

    /// "disk" (any case), or an error naming the word.
    pub fn named(s: &str) -> Result<ShapeSpec, String> {
        if s.eq_ignore_ascii_case("disk") {
            Ok(ShapeSpec::Disk)
        } else {
            Err(format!(
                "{} is not a shape (allowed: {SHAPES_ALLOWED})",
                clip(s)
            ))
        }
    }

    /// `--shape` and `--shapes` items: a number of sides or "disk".
    pub fn parse_cli(s: &str) -> Result<ShapeSpec, String> {
        let r = match s.parse::<i64>() {
            Ok(n) => ShapeSpec::sides(n),
            Err(_) => ShapeSpec::named(s),
        };
        r.map_err(|e| format!("--shape {}: {e}", clip(s)))
    }

    pub fn label(&self) -> String {
        match self {
            ShapeSpec::Sides(n) => n.to_string(),
            ShapeSpec::Disk => "disk".into(),
        }
    }

    pub fn kind(self) -> ShapeKind {
        match self {
            ShapeSpec::Sides(n) => ShapeKind::Polygon(n),
            ShapeSpec::Disk => ShapeKind::Disk,
        }
    }
}

/// As the file writes it: an integer, or "disk".
impl Serialize for ShapeSpec {
    fn serialize<Z: serde::Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
        match self {
            ShapeSpec::Sides(n) => s.serialize_i64(i64::from(*n)),
            ShapeSpec::Disk => s.serialize_str("disk"),
        }
    }
}

/// An integer in range or "disk"; anything else (`2`, `5.0`, `true`, "hexagon", a table) is
/// refused with what is allowed, naming the key.
impl<'de> Deserialize<'de> for ShapeSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = ShapeSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "particles.shape: {SHAPES_ALLOWED}")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ShapeSpec, E> {
                ShapeSpec::sides(v).map_err(|e| E::custom(format!("particles.shape: {e}")))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ShapeSpec, E> {
                self.visit_i64(i64::try_from(v).unwrap_or(i64::MAX))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ShapeSpec, E> {
                ShapeSpec::named(v).map_err(|e| E::custom(format!("particles.shape: {e}")))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    pub shape: ShapeSpec,
    pub count: i64,
    #[serde(default = "one")]
    pub radius: f64,
    #[serde(default = "default_skin")]
    pub skin: f64,
    #[serde(default = "default_density")]
    pub density: f64,
}

fn one() -> f64 {
    1.0
}
fn default_skin() -> f64 {
    0.01
}
fn default_density() -> f64 {
    core::f64::consts::FRAC_1_PI
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSection {
    pub width: f64,
    pub height: f64,
    #[serde(default = "default_skin")]
    pub wall_skin: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gravity {
    pub x: f64,
    pub y: f64,
}

impl Default for Gravity {
    fn default() -> Self {
        Gravity { x: 0.0, y: -1.0 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialPair {
    pub friction: f64,
    pub restitution: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialsSection {
    pub particle_particle: MaterialPair,
    pub particle_wall: MaterialPair,
}

impl Default for MaterialsSection {
    fn default() -> Self {
        MaterialsSection {
            particle_particle: MaterialPair {
                friction: 0.5,
                restitution: 0.058,
            },
            particle_wall: MaterialPair {
                friction: 0.07,
                restitution: 0.058,
            },
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSection {
    pub dt: f64,
    pub velocity_iterations: i64,
    pub position_iterations: i64,
    pub linear_slop: f64,
    pub baumgarte: f64,
    pub max_linear_correction: f64,
    pub restitution_threshold: f64,
    pub contact_margin: f64,
    pub max_translation: f64,
    pub max_rotation: f64,
    pub block_solver: bool,
    pub deep_warm_start: bool,
    /// "box2d_2x" (the paper's solver; the default, left out of a written scene) or
    /// "soft_step" (Box2D v3's; `soft.rs`).
    #[serde(skip_serializing_if = "SolverKind::is_box2d_2x")]
    pub kind: SolverKind,
    /// Soft step only: sub-steps per step (default 4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub substeps: Option<i64>,
    /// Soft step only: contact stiffness in cycles per time unit (default 30, capped at an
    /// eighth of the sub-step rate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_hertz: Option<f64>,
    /// Soft step only: contact damping ratio (default 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// Soft step only: largest push-out speed of an overlap (default 3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_speed: Option<f64>,
    /// Soft step only: overlap the push-out leaves alone (default 0.001;
    /// Box2D v3's is 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub push_out_slop: Option<f64>,
}

/// The solver names a scene file accepts for `solver.kind`.
pub const SOLVER_KINDS: [&str; 2] = [SolverKind::Box2d2x.name(), SolverKind::SoftStep.name()];

impl SolverSection {
    /// The solver this section names.
    pub fn solver_kind(&self) -> SolverKind {
        self.kind
    }
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            dt: 0.035_355_339_059_327_376,
            velocity_iterations: 20,
            position_iterations: 20,
            linear_slop: 0.005,
            baumgarte: 0.2,
            max_linear_correction: 0.2,
            restitution_threshold: 1.0,
            contact_margin: 0.0,
            max_translation: 2.0,
            max_rotation: core::f64::consts::FRAC_PI_2,
            block_solver: true,
            deep_warm_start: true,
            kind: SolverKind::Box2d2x,
            substeps: None,
            contact_hertz: None,
            damping_ratio: None,
            contact_speed: None,
            push_out_slop: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestSection {
    pub linear: f64,
    pub angular: f64,
    pub duration: f64,
    pub sleep: bool,
}

impl Default for RestSection {
    fn default() -> Self {
        RestSection {
            linear: 0.01,
            angular: 0.034_906_585_039_886_59,
            duration: 0.5,
            sleep: true,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preparation {
    pub seed: u64,
    #[serde(default = "default_settle_cap")]
    pub settle_step_cap: i64,
}

fn default_settle_cap() -> i64 {
    100_000
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    pub from: f64,
    pub to: f64,
    pub step: f64,
    #[serde(default = "yes")]
    pub back: bool,
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    pub taps_per_level: i64,
    pub average_last: i64,
    #[serde(default = "default_step_cap")]
    pub step_cap: i64,
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp: Option<Ramp>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<Vec<f64>>,
}

fn default_step_cap() -> i64 {
    20_000
}
/// After every tap: a checkpoint of 500 particles is 39.7 KB and costs 1.7–1.9 ms (capture,
/// encode, write, fsync, rename, directory fsync), 0.2 % of a tap, so a kill costs at most the
/// tap in flight.
fn default_checkpoint_every() -> i64 {
    1
}

/// A scene that cannot be used: which key, what is wrong, what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub message: String,
}

impl SceneError {
    fn key(key: &str, problem: impl fmt::Display, allowed: &str) -> SceneError {
        SceneError {
            message: format!("{key}: {problem} (allowed: {allowed})"),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SceneError {}

/// A scene whose every value has passed [`Scene::check`]: the only kind that places
/// particles, builds a world or starts a run. Read its keys through `Deref`; to change one,
/// take the [`Scene`] back out ([`ValidScene::into_scene`]) and check it again.
///
/// The engine's values (`WorldConfig<S>`, `Shape<S>`, the Q32.32 schedule) are formed from
/// its decimals here, on demand, for the scalar the caller names: a pure function of the
/// checked decimals (`Scalar::from_f64`, the nearest representable value), so forming them
/// twice gives the same bits and storing both scalars' copies would only duplicate them.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidScene(Scene);

impl core::ops::Deref for ValidScene {
    type Target = Scene;
    fn deref(&self) -> &Scene {
        &self.0
    }
}

impl Scene {
    /// Parse a scene from TOML text without checking its values (unknown and missing keys
    /// are refused here; values by [`Scene::check`]).
    pub fn parse(text: &str) -> Result<Scene, SceneError> {
        toml::from_str(text).map_err(|e| SceneError {
            message: one_line(&e.to_string()),
        })
    }

    /// Parse and check a scene from TOML text.
    pub fn from_toml(text: &str) -> Result<ValidScene, SceneError> {
        Scene::parse(text)?.check()
    }

    /// A built-in preset by name, checked.
    pub fn preset(name: &str) -> Result<ValidScene, SceneError> {
        let text = preset_text(name)?;
        Scene::from_toml(text).map_err(|e| SceneError {
            message: format!("built-in preset {name}: {e}"),
        })
    }

    /// The resolved scene as TOML (every key explicit).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    pub fn scalar_kind(&self) -> ScalarKind {
        self.scalar
    }

    pub fn shape_kind(&self) -> ShapeKind {
        self.particles.shape.kind()
    }

    /// The same scene under another contact solver, set up as polytap recommends it: the soft
    /// step with Box2D v3's speculative distance (contact margin at least 0.02, its knobs at
    /// their defaults unless given); Box2D 2.x as the paper's (no speculative margin, no
    /// soft-step knobs). Unchanged if `kind` is the scene's solver already.
    pub fn use_solver(&mut self, kind: SolverKind) {
        let s = &mut self.solver;
        if s.solver_kind() == kind {
            return;
        }
        s.kind = kind;
        match kind {
            SolverKind::SoftStep => s.contact_margin = s.contact_margin.max(0.02),
            SolverKind::Box2d2x => {
                s.contact_margin = 0.0;
                (s.substeps, s.contact_hertz, s.damping_ratio) = (None, None, None);
                (s.contact_speed, s.push_out_slop) = (None, None);
            }
        }
    }

    /// Check every value (the ranges of [`crate::ranges::RANGES`], then the rules that relate
    /// two values); the error names the key and says what is allowed.
    pub fn check(self) -> Result<ValidScene, SceneError> {
        self.validate()?;
        Ok(ValidScene(self))
    }
}

impl ValidScene {
    /// The scene, to edit (and check again).
    pub fn into_scene(self) -> Scene {
        self.0
    }

    /// The protocol session of this scene: its particles placed (seeded), on its schedule.
    pub fn session<S: Scalar>(&self) -> Result<Session<S>, SessionError> {
        self.session_until(None)?
            .ok_or_else(|| SessionError::Input("interrupted while placing".into()))
    }

    /// [`ValidScene::session`], polling `stop` while placing; `None` if it was set. A box that
    /// cannot hold the particles is an input error naming the key to change.
    pub fn session_until<S: Scalar>(
        &self,
        stop: Option<&core::sync::atomic::AtomicBool>,
    ) -> Result<Option<Session<S>>, SessionError> {
        let plan = Plan {
            config: self.world_config::<S>(),
            shape: self.shape::<S>(),
            count: self.particles.count as usize,
            seed: self.preparation.seed,
            schedule: self.schedule(),
            settle_cap: self.preparation.settle_step_cap as u64,
            step_cap: self.protocol.step_cap as u64,
        };
        Session::place(plan, stop).map_err(|e| match e {
            SessionError::Placement(PlacementError::TooNarrow { needed }) => {
                SessionError::Input(format!(
                    "box.width: {} is too narrow to place particles (allowed: more than {needed})",
                    self.container.width
                ))
            }
            SessionError::Placement(PlacementError::TooHigh { placed, height }) => {
                SessionError::Input(format!(
                    "box.height: only {placed} of {} particles found a place below {} (the loose column grew to {height:.1}); allowed: a taller or wider box, or fewer particles",
                    self.particles.count, self.container.height
                ))
            }
            e => e,
        })
    }

    /// The particle shape in scalar `S` (the check formed it once already, so it exists).
    pub fn shape<S: Scalar>(&self) -> Shape<S> {
        self.0
            .shape_unchecked::<S>()
            .expect("a checked scene's shape exists")
    }

    /// The expanded Γ schedule.
    pub fn schedule(&self) -> Schedule {
        self.0.schedule_unchecked()
    }

    /// The world configuration in scalar `S`, with state bounds for the schedule's largest Γ.
    pub fn world_config<S: Scalar>(&self) -> WorldConfig<S> {
        self.0.world_config_unchecked::<S>()
    }
}

impl Scene {
    /// Check every value; the error names the key and says what is allowed.
    fn validate(&self) -> Result<(), SceneError> {
        self.validate_ranges()?;
        self.validate_relations()?;
        // The engine-level checks too, so nothing reaches the world unvalidated.
        self.world_config_unchecked::<Fx>()
            .validate()
            .map_err(|e| SceneError {
                message: e.to_string(),
            })?;
        self.shape_unchecked::<Fx>()
            .map_err(|e| SceneError::key("particles", e, "see the message"))?;
        self.validate_derived()
    }

    /// Every key against its range in [`crate::ranges::RANGES`] (the table `config.rs` checks the engine's
    /// values against too), in the table's order.
    fn validate_ranges(&self) -> Result<(), SceneError> {
        let (p, b, s, pr) = (
            &self.particles,
            &self.container,
            &self.solver,
            &self.protocol,
        );
        let (pp, pw) = (
            &self.materials.particle_particle,
            &self.materials.particle_wall,
        );
        for (key, v) in [
            ("particles.count", p.count),
            ("solver.velocity_iterations", s.velocity_iterations),
            ("solver.position_iterations", s.position_iterations),
            (
                "preparation.settle_step_cap",
                self.preparation.settle_step_cap,
            ),
            ("protocol.taps_per_level", pr.taps_per_level),
            ("protocol.average_last", pr.average_last),
            ("protocol.step_cap", pr.step_cap),
            ("protocol.checkpoint_every", pr.checkpoint_every),
        ]
        .into_iter()
        .chain(s.substeps.map(|k| ("solver.substeps", k)))
        .chain(self.output.states.map(|o| ("output.states.every", o.every)))
        {
            if !range(key).holds_int(v) {
                return Err(SceneError::key(key, v, &range(key).allowed()));
            }
        }
        let soft = [
            ("solver.contact_hertz", s.contact_hertz),
            ("solver.damping_ratio", s.damping_ratio),
            ("solver.contact_speed", s.contact_speed),
            ("solver.push_out_slop", s.push_out_slop),
        ];
        let ramp = pr.ramp.as_ref();
        for (key, v) in [
            ("particles.radius", p.radius),
            ("particles.density", p.density),
            ("box.width", b.width),
            ("box.height", b.height),
            ("box.wall_skin", b.wall_skin),
            ("gravity.x", self.gravity.x),
            ("gravity.y", self.gravity.y),
            ("materials.particle_particle.friction", pp.friction),
            ("materials.particle_particle.restitution", pp.restitution),
            ("materials.particle_wall.friction", pw.friction),
            ("materials.particle_wall.restitution", pw.restitution),
            ("solver.dt", s.dt),
            ("solver.linear_slop", s.linear_slop),
            ("solver.baumgarte", s.baumgarte),
            ("solver.max_linear_correction", s.max_linear_correction),
            ("solver.restitution_threshold", s.restitution_threshold),
            ("solver.contact_margin", s.contact_margin),
            ("solver.max_translation", s.max_translation),
            ("solver.max_rotation", s.max_rotation),
            ("rest.linear", self.rest.linear),
            ("rest.angular", self.rest.angular),
            ("rest.duration", self.rest.duration),
        ]
        .into_iter()
        .chain(soft.into_iter().filter_map(|(k, v)| v.map(|v| (k, v))))
        .chain(ramp.map(|r| ("protocol.ramp.from", r.from)))
        .chain(ramp.map(|r| ("protocol.ramp.to", r.to)))
        .chain(ramp.map(|r| ("protocol.ramp.step", r.step)))
        {
            if !range(key).holds(v) {
                return Err(SceneError::key(key, num(v), &range(key).allowed()));
            }
        }
        let levels = range("protocol.levels");
        for (i, &g) in pr.levels.iter().flatten().enumerate() {
            if !levels.holds(g) {
                return Err(SceneError::key(
                    &format!("protocol.levels[{i}]"),
                    num(g),
                    &levels.allowed(),
                ));
            }
        }
        Ok(())
    }

    /// The rules that relate two values: a skin within a quarter of the radius, a box wider
    /// than one particle, gravity pointing down, margins within the radius, soft-step knobs
    /// only under the soft step, averaging within a level, one schedule that descends.
    fn validate_relations(&self) -> Result<(), SceneError> {
        let (p, b, s) = (&self.particles, &self.container, &self.solver);
        finite_in("particles.skin", p.skin, 0.0, p.radius / 4.0, "radius/4")?;
        let diameter = 2.0
            * (p.radius
                + if self.shape_kind() == ShapeKind::Disk {
                    0.0
                } else {
                    p.skin
                }
                + b.wall_skin);
        if b.width <= diameter {
            return Err(SceneError::key(
                "box.width",
                format!(
                    "{} does not fit a particle {} across",
                    num(b.width),
                    num(diameter)
                ),
                "wider than one particle (2·(radius + skin + wall_skin)), at most 100000",
            ));
        }
        // The pile rests on the floor and a tap lifts the box against gravity: gravity must
        // point down (a sideways component is allowed), or no pile ever comes to rest.
        if self.gravity.y > -1e-3 {
            return Err(SceneError::key(
                "gravity.y",
                num(self.gravity.y),
                "-1000 ≤ y ≤ -0.001 (gravity must point down, towards the floor)",
            ));
        }
        // A margin or slop wider than a particle would let contacts form between particles
        // that are far apart (and Box2D's scale is the particle).
        finite_in(
            "solver.contact_margin",
            s.contact_margin,
            0.0,
            p.radius,
            "particles.radius",
        )?;
        if let Some(slop) = s.push_out_slop {
            finite_in(
                "solver.push_out_slop",
                slop,
                0.0,
                p.radius,
                "particles.radius",
            )?;
        }
        self.validate_soft_step()?;
        self.validate_step()?;
        self.validate_schedule()
    }

    /// The soft step's knobs are refused under "box2d_2x" (they would be silently ignored).
    fn validate_soft_step(&self) -> Result<(), SceneError> {
        let s = &self.solver;
        if s.solver_kind() == SolverKind::Box2d2x {
            for (key, given) in [
                ("solver.substeps", s.substeps.is_some()),
                ("solver.contact_hertz", s.contact_hertz.is_some()),
                ("solver.damping_ratio", s.damping_ratio.is_some()),
                ("solver.contact_speed", s.contact_speed.is_some()),
                ("solver.push_out_slop", s.push_out_slop.is_some()),
            ] {
                if given {
                    return Err(SceneError::key(
                        key,
                        "is a soft-step knob, but solver.kind is \"box2d_2x\"",
                        "set solver.kind = \"soft_step\", or remove the key",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Averaging within a level, exactly one schedule, a ramp that descends in ≤ 10⁶ levels.
    fn validate_schedule(&self) -> Result<(), SceneError> {
        let pr = &self.protocol;
        if pr.average_last > pr.taps_per_level {
            return Err(SceneError::key(
                "protocol.average_last",
                pr.average_last,
                &format!("1 to protocol.taps_per_level = {}", pr.taps_per_level),
            ));
        }
        let one = "exactly one of `ramp = { from, to, step, back }` or `levels = [Γ, ...]`";
        match (&pr.ramp, &pr.levels) {
            (Some(_), Some(_)) => Err(SceneError::key(
                "protocol",
                "both `ramp` and `levels` are given",
                one,
            )),
            (None, None) => Err(SceneError::key(
                "protocol",
                "no schedule (a schedule with no taps)",
                one,
            )),
            (Some(r), None) => {
                finite_in("protocol.ramp.to", r.to, 0.0, r.from, "protocol.ramp.from")?;
                if (r.from - r.to) / r.step > 1_000_000.0 {
                    return Err(SceneError::key(
                        "protocol.ramp.step",
                        num(r.step),
                        "at most 10⁶ levels",
                    ));
                }
                Ok(())
            }
            (None, Some(l)) if l.is_empty() => Err(SceneError::key(
                "protocol.levels",
                "the list is empty (a schedule with no taps)",
                "at least one Γ value",
            )),
            (None, Some(_)) => Ok(()),
        }
    }

    /// The checks derived from what the engine forms from the scene, so that a scene that
    /// validates can run (`ARCHITECTURE.md`, "Reliability"):
    ///
    /// - **Mass and moment of inertia** `m = ρA`, `I = m·k²` in `[2⁻¹⁶, 2¹⁶]`: the world holds
    ///   `1/m` and `1/I` in Q32.32 (resolution 2⁻³²), so each of the four keeps ≥ 16
    ///   significant bits and none is 0 (a radius of 1/1024 at ρ = 1/π has I ≈ 10⁻¹³, which
    ///   Q32.32 rounds to 0 and `1/I` divided by).
    /// - **Time step**: the (sub-)step h = dt / substeps ≥ 2⁻²⁰ and the speed gravity adds in
    ///   it, |g|·h ≥ 2⁻²⁰, so both have ≥ 12 significant bits (dt = 10⁻¹⁰ is 0 in Q32.32).
    /// - **Placement** (`protocol/deposition.rs`): centres are drawn `e` = bounding radius +
    ///   wall skin + radius/100 from the walls, so the box must be wider than 2e; the region
    ///   starts `H = N·πe²/(0.3·(W − 2e))` high, and must start below the box's top.
    fn validate_derived(&self) -> Result<(), SceneError> {
        const LO: f64 = 1.0 / 65536.0;
        const HI: f64 = 65536.0;
        let p = &self.particles;
        let shape = self
            .shape_unchecked::<f64>()
            .map_err(|e| SceneError::key("particles", e, "see the message"))?;
        let (m, i) = (shape.mass(p.density), shape.inertia(p.density));
        for (what, v) in [("mass", m), ("moment of inertia", i)] {
            if !(LO..=HI).contains(&v) {
                return Err(SceneError::key(
                    "particles.radius",
                    format!(
                        "radius {} at density {} gives a particle {what} of {}",
                        num(p.radius),
                        num(p.density),
                        num(v)
                    ),
                    "a radius and density whose mass and moment of inertia lie in 2⁻¹⁶ … 2¹⁶, \
                     so Q32.32 holds them and their inverses to 16 bits (at the paper's density \
                     1/π: radius from 0.075 (disks) or 0.111 (triangles) to 19)",
                ));
            }
        }
        let b = &self.container;
        let spec = self.world_config_unchecked::<f64>().container;
        let ColumnStart {
            e,
            area: column_area,
            height: start,
        } = column_start(&shape, p.count as usize, &spec).map_err(|err| {
            let needed = match err {
                PlacementError::TooNarrow { needed } => needed,
                _ => f64::NAN, // column_start refuses nothing else
            };
            SceneError::key(
                "box.width",
                format!("{} does not fit a particle with its margins", num(b.width)),
                &format!(
                    "more than 2·(radius + skin + wall_skin + radius/100) = {}",
                    num(needed)
                ),
            )
        })?;
        // The placement computes N·πe² in Q32.32 (then divides): it must stay below 2³¹.
        if column_area >= 1_073_741_824.0 {
            return Err(SceneError::key(
                "particles.count",
                format!(
                    "{} particles of radius {} cover {} (N·π·e², e = radius + skin + wall_skin + radius/100)",
                    p.count,
                    num(p.radius),
                    num(column_area)
                ),
                "N·π·e² < 2³⁰ ≈ 1.07e9, which the placement computes in Q32.32",
            ));
        }
        if e + start >= b.height {
            return Err(SceneError::key(
                "box.height",
                format!(
                    "{} cannot hold the loose column {} particles are placed in ({:.1} high)",
                    num(b.height),
                    p.count,
                    e + start
                ),
                "a box taller than the placement region (count · π e² / (0.3 · (width − 2e)), \
                 e = radius + skin + wall_skin + radius/100), or fewer particles, or a wider box",
            ));
        }
        Ok(())
    }

    /// The time-step bounds of [`Scene::validate_derived`], checked with `solver.dt` (before
    /// the engine's own check, which sees dt already rounded to Q32.32).
    fn validate_step(&self) -> Result<(), SceneError> {
        let s = &self.solver;
        let substeps = match s.solver_kind() {
            SolverKind::SoftStep => s.substeps.unwrap_or(4).max(1) as f64,
            SolverKind::Box2d2x => 1.0,
        };
        let h = s.dt / substeps;
        let floor = 1.0 / 1_048_576.0;
        if h < floor {
            return Err(SceneError::key(
                "solver.dt",
                num(s.dt),
                &format!(
                    "dt / substeps ≥ 2⁻²⁰ ≈ 9.5e-7 (substeps = {substeps}), so Q32.32 holds the step to 12 bits"
                ),
            ));
        }
        let g = self.gravity.x.hypot(self.gravity.y);
        if g * h < floor {
            return Err(SceneError::key(
                "solver.dt",
                format!("{} with |gravity| {}", num(s.dt), num(g)),
                "|gravity| · dt / substeps ≥ 2⁻²⁰ ≈ 9.5e-7, so the speed gravity adds each \
                 (sub-)step has 12 significant bits in Q32.32",
            ));
        }
        Ok(())
    }

    /// The particle shape in scalar `S`, formed from unchecked decimals.
    fn shape_unchecked<S: Scalar>(&self) -> Result<Shape<S>, ShapeError> {
        let p = &self.particles;
        Shape::from_kind(
            self.shape_kind(),
            S::from_f64(p.radius),
            S::from_f64(p.skin),
        )
    }

    /// The expanded Γ schedule of unchecked decimals.
    fn schedule_unchecked(&self) -> Schedule {
        let pr = &self.protocol;
        let levels: Vec<Level> = match (&pr.ramp, &pr.levels) {
            (Some(r), _) => Schedule::ramp(
                Fx::from_f64(r.from),
                Fx::from_f64(r.to),
                Fx::from_f64(r.step),
                r.back,
            ),
            (None, Some(l)) => {
                Schedule::explicit(&l.iter().map(|&g| Fx::from_f64(g)).collect::<Vec<_>>())
            }
            (None, None) => Vec::new(),
        };
        Schedule {
            levels,
            taps_per_level: pr.taps_per_level as u64,
            average_last: pr.average_last as u64,
        }
    }

    /// The world configuration of unchecked decimals (the check's last step validates it).
    fn world_config_unchecked<S: Scalar>(&self) -> WorldConfig<S> {
        let f = S::from_f64;
        let gravity = Vec2::new(f(self.gravity.x), f(self.gravity.y));
        let container = BoxSpec {
            width: f(self.container.width),
            height: f(self.container.height),
            wall_skin: f(self.container.wall_skin),
        };
        let m = |pair: &MaterialPair| Material {
            friction: f(pair.friction),
            restitution: f(pair.restitution),
        };
        let s = &self.solver;
        let solver = SolverParams {
            dt: f(s.dt),
            velocity_iterations: s.velocity_iterations.clamp(0, u32::MAX as i64) as u32,
            position_iterations: s.position_iterations.clamp(0, u32::MAX as i64) as u32,
            linear_slop: f(s.linear_slop),
            baumgarte: f(s.baumgarte),
            max_linear_correction: f(s.max_linear_correction),
            restitution_threshold: f(s.restitution_threshold),
            contact_margin: f(s.contact_margin),
            max_translation: f(s.max_translation),
            max_rotation: f(s.max_rotation),
            block_solver: s.block_solver,
            deep_warm_start: s.deep_warm_start,
            kind: s.solver_kind(),
            soft: {
                let d = SoftStepParams::<S>::defaults();
                SoftStepParams {
                    substeps: s
                        .substeps
                        .map_or(d.substeps, |k| k.clamp(0, u32::MAX as i64) as u32),
                    contact_hertz: s.contact_hertz.map_or(d.contact_hertz, f),
                    damping_ratio: s.damping_ratio.map_or(d.damping_ratio, f),
                    contact_speed: s.contact_speed.map_or(d.contact_speed, f),
                    push_out_slop: s.push_out_slop.map_or(d.push_out_slop, f),
                }
            },
        };
        let radius = f(self.particles.radius);
        let max_gamma = S::from_f64(self.schedule_unchecked().max_gamma().to_f64());
        WorldConfig {
            gravity,
            materials: Materials {
                particle_particle: m(&self.materials.particle_particle),
                particle_wall: m(&self.materials.particle_wall),
            },
            container,
            solver,
            rest: RestCriterion {
                linear: f(self.rest.linear),
                angular: f(self.rest.angular),
                duration: f(self.rest.duration),
                sleep: self.rest.sleep,
            },
            bounds: Bounds::derive(gravity, container.height, max_gamma, radius, radius),
            density: f(self.particles.density),
        }
    }
}

/// A relation: `lo ≤ v ≤ hi`, where `hi` is another key's value (`hi_is` names it).
fn finite_in(key: &str, v: f64, lo: f64, hi: f64, hi_is: &str) -> Result<(), SceneError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(SceneError::key(
            key,
            num(v),
            &format!("{} to {hi_is} = {}", num(lo), num(hi)),
        ))
    }
}

/// A string value from a file as a message shows it: quoted, and cut after 40 characters.
pub fn clip(s: &str) -> String {
    clip_to(s, 40)
}

/// A user's value as a message shows it: quoted with escapes, cut after `keep` characters
/// (with the length said).
pub fn clip_to(s: &str, keep: usize) -> String {
    let n = s.chars().count();
    if n <= keep {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(keep).collect();
        format!("{head:?}… ({n} characters)")
    }
}

/// The text of a built-in preset.
pub fn preset_text(name: &str) -> Result<&'static str, SceneError> {
    PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
            SceneError {
                message: format!(
                    "no preset named {} (allowed: {})",
                    clip(name),
                    names.join(", ")
                ),
            }
        })
}

/// Parser messages span several lines (position, the echoed source line, a caret, the
/// message); keep the position, the source line (it names the key; cut after 60
/// characters, so a huge value is not echoed back) and the message, on one line.
fn one_line(s: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    for l in s.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if l.starts_with('|') {
            continue; // the caret line
        }
        match l.split_once('|') {
            Some((n, src)) if !n.is_empty() && n.trim().chars().all(|c| c.is_ascii_digit()) => {
                let src = src.trim();
                let shown: String = src.chars().take(60).collect();
                let cut = if src.chars().count() > 60 { "…" } else { "" };
                parts.push(format!("in `{shown}{cut}`"));
            }
            _ => {
                // serde echoes unknown keys and bad values whole: cut a part after 200 characters.
                let shown: String = l.chars().take(200).collect();
                let cut = if l.chars().count() > 200 { "…" } else { "" };
                parts.push(format!("{shown}{cut}"));
            }
        }
    }
    parts.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--shape DISK` is accepted, so a scene file's `shape = "DISK"` is too.
    #[test]
    fn disk_is_accepted_in_any_case_as_on_the_command_line() {
        let text = preset_text("quick")
            .unwrap()
            .replacen("shape = 5 ", "shape = \"DISK\" ", 1);
        let s = Scene::from_toml(&text).unwrap();
        s.validate().unwrap();
        assert_eq!(s.shape_kind(), ShapeKind::Disk);
    }

    /// The one rule set: every key of `ranges::RANGES` a scene holds is refused just outside
    /// its interval, on either side, with the table's "allowed" text; and where the engine's
    /// `WorldConfig` holds the value too, the engine's own check refuses the same value under
    /// the same key (so the two paths cannot drift apart again, as `contact_margin` once did).
    #[test]
    fn scene_and_engine_refuse_each_range_alike() {
        let paper = Scene::preset("paper").unwrap().into_scene();
        let base: toml::Table = toml::from_str(&paper.to_toml()).unwrap();
        let mut tried = 0;
        for r in crate::ranges::RANGES {
            if r.key.starts_with("bounds.") {
                continue; // derived from other keys, never in a file
            }
            let step = if r.integer { 1.0 } else { r.hi.abs().max(1.0) };
            let below = if r.lo_open {
                r.lo
            } else if r.integer || r.lo <= 0.0 {
                r.lo - step
            } else {
                r.lo / 2.0
            };
            for v in [below, r.hi + step] {
                let mut t = base.clone();
                let path: Vec<&str> = r.key.split('.').collect();
                if path[0] == "solver" && r.key != "solver.dt" {
                    let solver = t["solver"].as_table_mut().unwrap();
                    if [
                        "substeps",
                        "contact_hertz",
                        "damping_ratio",
                        "contact_speed",
                        "push_out_slop",
                    ]
                    .contains(&path[1])
                    {
                        solver.insert("kind".into(), "soft_step".into());
                        solver.insert("contact_margin".into(), 0.02.into());
                    }
                }
                let value = if r.integer {
                    toml::Value::Integer(v as i64)
                } else {
                    toml::Value::Float(v)
                };
                if r.key == "protocol.levels" {
                    let pr = t["protocol"].as_table_mut().unwrap();
                    pr.remove("ramp");
                    pr.insert("levels".into(), toml::Value::Array(vec![value]));
                } else {
                    let mut at = &mut t;
                    for k in &path[..path.len() - 1] {
                        at = at
                            .entry(k.to_string())
                            .or_insert_with(|| toml::Value::Table(Default::default()))
                            .as_table_mut()
                            .unwrap();
                    }
                    at.insert(path[path.len() - 1].to_string(), value);
                }
                let raw: Scene = toml::from_str(&toml::to_string(&t).unwrap()).unwrap();
                let e = raw
                    .clone()
                    .check()
                    .expect_err(&format!("{} = {v}", r.key))
                    .to_string();
                assert!(
                    e.starts_with(r.key) && e.contains(&r.allowed()),
                    "{} = {v}: {e}",
                    r.key
                );
                let engine_holds = ["solver.", "materials.", "gravity.", "box.", "rest."]
                    .iter()
                    .any(|p| r.key.starts_with(p))
                    || r.key == "particles.density";
                // A negative count has no u32 for the engine to hold (the scene refuses it).
                if engine_holds && !(r.integer && v < 0.0) {
                    let c = raw.world_config_unchecked::<Fx>().validate();
                    assert_eq!(c.map_err(|e| e.name), Err(r.key), "{} = {v}", r.key);
                }
                tried += 1;
            }
        }
        assert!(tried >= 70, "{tried}");
    }
}
