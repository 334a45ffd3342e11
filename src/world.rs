//! `World<S>`: the particles (struct of arrays), the box, the contact cache, and `step()`.
//!
//! One step, with either contact solver (`solver.kind`):
//!
//! ```text
//! narrow phase at the current poses → match the contact cache (warm start)
//! box: plan this step's motion (wall velocity)
//! Box2D 2.x (solver.rs, the paper's):            soft step (soft.rs, Box2D v3's):
//!   v += g·δt                                      pre-step at the starting velocities
//!   pre-step → warm start → velocity sweeps        substeps × [ v += g·h → warm start
//!   → integrate (symplectic Euler)                   → soft solve → integrate (dp, dq)
//!   → position sweeps (stop within 3 slops)          → relax ]  → restitution
//! → commit poses → bounds check → rest check
//! ```
//!
//! Both solvers read and write the same persistent contact cache (`contact.rs`: keys, feature
//! ids, the two impulses per point — what the state hash and the checkpoint cover), derive
//! this step's constraint data from it (`constraint.rs`: prepared per contact, then batched by
//! colour), run their passes on one packed record per body, and leave each body's velocity,
//! displacement and rotation for the step there, which the commit applies.
//!
//! At rest the pile is put to sleep, as Box2D 2.x puts an island to sleep (with sleeping on,
//! the paper preset's default): velocities are zeroed and later steps change nothing until a
//! tap wakes it. Box2D's kinematic box joins every island it touches, so a resting pile is one
//! island, and "asleep" is derived from the rest counter the state already holds.
//!
//! Solver arrays have one entry more than there are particles: the box, with zero inverse
//! mass and inertia, the walls' velocity, and the middle of its floor as its centre, so
//! particle–wall contacts run through exactly the same code as particle pairs.
//!
//! The world owns no randomness and reads no files; the protocol builds it from a scene and
//! drives it tap by tap. Nothing is allocated per step once the buffers have grown.

use crate::broadphase::SweepAndPrune;
use crate::collide::{self, Pose};
use crate::config::{ConfigError, SolverKind, WorldConfig};
use crate::constraint::{Bodies, BodyState, Constraints, Prepared};
use crate::contact::{self, Contact, WALL_FLOOR};
use crate::container::{BoxMotion, BoxPhase, Container};
use crate::num::{Rot, Scalar, Vec2};
use crate::shape::Shape;
use crate::soft::{self, SoftStep};
use crate::solver;
use core::fmt;

/// A particle to create.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BodyInit<S> {
    /// Index into the world's shape table.
    pub shape: u16,
    pub pose: Pose<S>,
    pub vel: Vec2<S>,
    pub angvel: S,
}

/// A world that cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldError {
    Config(ConfigError),
    NoShapes,
    UnknownShape {
        body: usize,
        shape: u16,
        shapes: usize,
    },
    TooManyBodies(usize),
    /// A shape does not fit between the walls.
    ShapeWiderThanBox {
        shape: usize,
        diameter: f64,
        width: f64,
    },
    /// A body starts outside the box.
    BodyOutsideBox {
        body: usize,
        x: f64,
        y: f64,
    },
    /// The random placement's column grew above the box before every particle found a place.
    ColumnTooHigh {
        placed: usize,
        height: f64,
    },
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WorldError::Config(e) => write!(f, "{e}"),
            WorldError::NoShapes => write!(f, "the world needs at least one shape"),
            WorldError::UnknownShape {
                body,
                shape,
                shapes,
            } => {
                write!(
                    f,
                    "body {body} uses shape {shape}, but there are only {shapes} shapes (allowed: 0..{shapes})"
                )
            }
            WorldError::TooManyBodies(n) => {
                write!(f, "{n} bodies is too many (allowed: up to 1000000)")
            }
            WorldError::ShapeWiderThanBox {
                shape,
                diameter,
                width,
            } => write!(
                f,
                "shape {shape} is {diameter} across but the box is only {width} wide (allowed: box width larger than every particle)"
            ),
            WorldError::BodyOutsideBox { body, x, y } => {
                write!(
                    f,
                    "body {body} starts at ({x}, {y}), outside the box (allowed: inside the walls, above the floor)"
                )
            }
            WorldError::ColumnTooHigh { placed, height } => write!(
                f,
                "only {placed} particles found a place below the box's top (the loose column grew to {height:.1}); allowed: a taller or wider box, or fewer particles"
            ),
        }
    }
}

impl std::error::Error for WorldError {}

impl From<ConfigError> for WorldError {
    fn from(e: ConfigError) -> Self {
        WorldError::Config(e)
    }
}

/// The state left its bounds during a step: the simulation is no longer trustworthy (an
/// unstable time step, a solver blow-up, a particle through a wall). The world's state after
/// this error is the state at the end of the failing step, for inspection only.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    /// The step that failed (counting from 1 for the world's first step).
    pub step: u64,
    pub body: usize,
    pub kind: BoundKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum BoundKind {
    Escaped {
        x: f64,
        y: f64,
        width: f64,
        floor: f64,
        top: f64,
        margin: f64,
    },
    TooFast {
        vx: f64,
        vy: f64,
        limit: f64,
    },
    SpinningTooFast {
        angvel: f64,
        limit: f64,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (s, b) = (self.step, self.body);
        match &self.kind {
            BoundKind::Escaped {
                x,
                y,
                width,
                floor,
                top,
                margin,
            } => write!(
                f,
                "step {s}: body {b} left the box at ({x:.6}, {y:.6}) (allowed: x in [0, {width}] and y in [{floor}, {top}], each within {margin})"
            ),
            BoundKind::TooFast { vx, vy, limit } => write!(
                f,
                "step {s}: body {b} moves at ({vx:.6}, {vy:.6}) (allowed: each component within ±{limit}); the step is unstable — reduce the time step or raise the iterations"
            ),
            BoundKind::SpinningTooFast { angvel, limit } => write!(
                f,
                "step {s}: body {b} spins at {angvel:.6} rad per time unit (allowed: within ±{limit}); the step is unstable"
            ),
        }
    }
}

impl std::error::Error for StepError {}

/// Buffers reused from step to step (not simulation state).
#[derive(Clone, Debug, Default)]
struct Scratch<S: Scalar> {
    sap: SweepAndPrune<S>,
    pairs: Vec<u64>,
    next: Vec<Contact<S>>,
    /// This step's constraint data: per contact, then in batches in solve order.
    prepared: Vec<Prepared<S>>,
    constraints: Constraints<S>,
    /// The bodies' packed state for the passes: the particles, the box, one scratch body.
    state: Vec<BodyState<S>>,
}

/// The simulated system: particles in a box. See the module docs.
#[derive(Clone, Debug)]
pub struct World<S: Scalar> {
    config: WorldConfig<S>,
    shapes: Vec<Shape<S>>,
    n: usize,
    shape_of: Vec<u16>,
    /// Particle centres; one more entry for the box's reference point.
    pos: Vec<Vec2<S>>,
    rot: Vec<Rot<S>>,
    /// Particle velocities; one more entry for the box.
    vel: Vec<Vec2<S>>,
    angvel: Vec<S>,
    inv_mass: Vec<S>,
    inv_inertia: Vec<S>,
    /// Half size of each particle's broad-phase box: bounding radius + margin.
    extent: Vec<S>,
    /// Rim radius used by the rest criterion.
    rim: Vec<S>,
    container: Container<S>,
    contacts: Vec<Contact<S>>,
    step: u64,
    quiet_steps: u32,
    rest_steps: u32,
    inv_dt: S,
    /// The soft step's sub-step constants (unused by the 2.x solver).
    soft: SoftStep<S>,
    scratch: Scratch<S>,
}

impl<S: Scalar> World<S> {
    /// Build a world; every value is validated.
    pub fn new(
        config: WorldConfig<S>,
        shapes: Vec<Shape<S>>,
        bodies: &[BodyInit<S>],
    ) -> Result<Self, WorldError> {
        config.validate()?;
        if shapes.is_empty() {
            return Err(WorldError::NoShapes);
        }
        if bodies.len() > 1_000_000 {
            return Err(WorldError::TooManyBodies(bodies.len()));
        }
        let spec = config.container;
        for (i, s) in shapes.iter().enumerate() {
            let diameter = s.bounding_radius() * S::TWO + spec.wall_skin * S::TWO;
            if diameter >= spec.width {
                return Err(WorldError::ShapeWiderThanBox {
                    shape: i,
                    diameter: diameter.to_f64(),
                    width: spec.width.to_f64(),
                });
            }
        }
        let n = bodies.len();
        let density = config.density;
        let mut w = World {
            config,
            n,
            shape_of: Vec::with_capacity(n),
            pos: Vec::with_capacity(n + 1),
            rot: Vec::with_capacity(n),
            vel: Vec::with_capacity(n + 1),
            angvel: Vec::with_capacity(n + 1),
            inv_mass: Vec::with_capacity(n + 1),
            inv_inertia: Vec::with_capacity(n + 1),
            extent: Vec::with_capacity(n),
            rim: Vec::with_capacity(n),
            container: Container::at_rest(spec),
            contacts: Vec::new(),
            step: 0,
            quiet_steps: 0,
            rest_steps: 0,
            inv_dt: config.solver.dt.recip(),
            soft: SoftStep::new(&config.solver.soft, config.solver.dt),
            scratch: Scratch::default(),
            shapes,
        };
        let margin = w.config.solver.contact_margin;
        for (i, b) in bodies.iter().enumerate() {
            let Some(shape) = w.shapes.get(b.shape as usize) else {
                return Err(WorldError::UnknownShape {
                    body: i,
                    shape: b.shape,
                    shapes: w.shapes.len(),
                });
            };
            let p = b.pose.p;
            if p.x <= S::ZERO || p.x >= spec.width || p.y <= S::ZERO || p.y >= spec.height {
                return Err(WorldError::BodyOutsideBox {
                    body: i,
                    x: p.x.to_f64(),
                    y: p.y.to_f64(),
                });
            }
            w.shape_of.push(b.shape);
            w.pos.push(p);
            w.rot.push(b.pose.q);
            w.vel.push(b.vel);
            w.angvel.push(b.angvel);
            w.inv_mass.push(shape.mass(density).recip());
            w.inv_inertia.push(shape.inertia(density).recip());
            w.extent.push(shape.bounding_radius() + margin);
            w.rim.push(shape.radius());
        }
        w.pos.push(w.container.reference_point());
        w.vel.push(Vec2::ZERO);
        w.angvel.push(S::ZERO);
        w.inv_mass.push(S::ZERO);
        w.inv_inertia.push(S::ZERO);
        w.rest_steps = Self::steps_for(w.config.rest.duration, w.config.solver.dt);
        Ok(w)
    }

    /// `ceil(duration / dt)`, at least 1.
    fn steps_for(duration: S, dt: S) -> u32 {
        let q = duration.divide(dt);
        let f = q.floor_to_i64();
        let steps = if S::from_int(f.clamp(0, i32::MAX as i64) as i32) < q {
            f + 1
        } else {
            f
        };
        steps.clamp(1, u32::MAX as i64) as u32
    }

    /// Advance by one time step. A sleeping pile (see [`RestCriterion::sleep`]) does not move:
    /// only the step counter advances.
    ///
    /// [`RestCriterion::sleep`]: crate::config::RestCriterion::sleep
    pub fn step(&mut self) -> Result<(), StepError> {
        if self.is_asleep() {
            self.step += 1;
            return Ok(());
        }
        let n = self.n;
        let params = self.config.solver;
        let (dt, inv_dt) = (params.dt, self.inv_dt);
        let gravity = self.config.gravity;

        self.pos[n] = self.container.reference_point();
        self.narrow_phase();

        let motion = self.container.plan(gravity.y, dt, inv_dt);
        self.vel[n] = Vec2::new(S::ZERO, motion.velocity);
        self.angvel[n] = S::ZERO;

        match params.kind {
            SolverKind::Box2d2x => self.solve_box2d_2x(&motion),
            SolverKind::SoftStep => self.solve_soft_step(&motion),
        }

        for (i, s) in self.scratch.state[..n].iter().enumerate() {
            self.vel[i] = s.v;
            self.angvel[i] = s.w;
            self.pos[i] += s.dp;
            self.rot[i] = s.dq.compose(self.rot[i]).renormalized();
        }
        self.container.apply(&motion, gravity.y, dt);
        self.pos[n] = self.container.reference_point();
        self.vel[n] = Vec2::new(S::ZERO, self.container.vy);
        self.step += 1;

        self.check_bounds()?;
        self.update_rest();
        Ok(())
    }

    /// The bodies' packed state at the start of the step's passes: velocities, no motion yet;
    /// the box, then the scratch body that idle lanes and wall contacts' box side write to.
    fn gather_state(&mut self) {
        let st = &mut self.scratch.state;
        st.clear();
        st.extend((0..=self.n).map(|i| BodyState {
            v: self.vel[i],
            w: self.angvel[i],
            spare: S::ZERO,
            dp: Vec2::ZERO,
            dq: Rot::IDENTITY,
        }));
        st.push(BodyState::default());
    }

    /// Box2D 2.x: gravity, pre-step, warm start, velocity sweeps, integration, position
    /// sweeps. Leaves each body's velocity, displacement and rotation for the step in the
    /// scratch state.
    fn solve_box2d_2x(&mut self, motion: &BoxMotion<S>) {
        let n = self.n;
        let params = self.config.solver;
        let (dt, inv_dt) = (params.dt, self.inv_dt);
        let gdt = self.config.gravity.scale(dt);
        for v in &mut self.vel[..n] {
            *v += gdt;
        }
        let bodies = Bodies {
            vel: &self.vel,
            angvel: &self.angvel,
            inv_mass: &self.inv_mass,
            inv_inertia: &self.inv_inertia,
        };
        let sc = &mut self.scratch;
        solver::prestep(
            &self.contacts,
            &mut sc.prepared,
            &self.pos,
            &bodies,
            &params,
            inv_dt,
        );
        sc.constraints.build(&self.contacts, &sc.prepared, n);
        self.gather_state();
        let sc = &mut self.scratch;
        let state = &mut sc.state;
        sc.constraints.warm_start(state);
        for _ in 0..params.velocity_iterations {
            solver::solve_velocity(&mut sc.constraints, state);
        }

        // Integrate (symplectic Euler: the new velocities move the bodies).
        let max_t2 = params.max_translation * params.max_translation;
        for s in &mut state[..n] {
            let mut v = s.v;
            let d = v.scale(dt);
            if d.max_abs() > params.max_translation || d.length_squared() > max_t2 {
                // Box2D's b2_maxTranslation clamp (a rare path: one sqrt and division).
                v = v.scale(params.max_translation.divide(d.length()));
                s.v = v;
            }
            let mut h = s.w * dt;
            if h.abs() > params.max_rotation {
                let lim = if h > S::ZERO {
                    params.max_rotation
                } else {
                    -params.max_rotation
                };
                s.w = lim * inv_dt;
                h = lim;
            }
            s.dp = v.scale(dt);
            s.dq = Rot::from_angle(h);
        }
        state[n].dp = Vec2::new(S::ZERO, motion.y_end - self.container.y);

        // Position correction.
        let stop = -(params.linear_slop * S::from_int(3));
        for _ in 0..params.position_iterations {
            let min_sep = solver::solve_position(&sc.constraints, state, &params);
            for s in &mut state[..n] {
                s.dq = s.dq.renormalized();
            }
            if min_sep >= stop {
                break;
            }
        }
        sc.constraints.store_impulses(&mut self.contacts);
    }

    /// The soft step (`soft.rs`): pre-step at the step's starting velocities, then per
    /// sub-step gravity, warm start, soft solve, position integration and relax; then
    /// restitution. Leaves each body's velocity, displacement and rotation for the step in the
    /// scratch state (the box's: the planned motion, exactly).
    ///
    /// Speeds are capped per sub-step as Box2D v3 caps them: |v| by `max_translation / δt`
    /// (a rare path with one square root and division), |ω| by `max_rotation / δt`.
    fn solve_soft_step(&mut self, motion: &BoxMotion<S>) {
        let n = self.n;
        let params = self.config.solver;
        let k = self.soft;
        let h = k.h;
        let gh = self.config.gravity.scale(h);
        let max_v = params.max_translation * self.inv_dt;
        let max_v2 = max_v * max_v;
        let max_w = params.max_rotation * self.inv_dt;
        let box_dy = motion.velocity * h;
        let bodies = Bodies {
            vel: &self.vel,
            angvel: &self.angvel,
            inv_mass: &self.inv_mass,
            inv_inertia: &self.inv_inertia,
        };
        let sc = &mut self.scratch;
        soft::prestep(
            &self.contacts,
            &mut sc.prepared,
            &self.pos,
            &bodies,
            params.block_solver,
        );
        sc.constraints.build(&self.contacts, &sc.prepared, n);
        self.gather_state();
        let sc = &mut self.scratch;
        let state = &mut sc.state;
        let cs = &mut sc.constraints;
        for _ in 0..k.substeps {
            for s in &mut state[..n] {
                s.v += gh;
            }
            cs.warm_start(state);
            soft::solve::<S, false>(cs, state, &k);
            for s in &mut state[..n] {
                let mut v = s.v;
                if v.max_abs() > max_v || v.length_squared() > max_v2 {
                    v = v.scale(max_v.divide(v.length()));
                    s.v = v;
                }
                let w = s.w.clamp(-max_w, max_w);
                s.w = w;
                s.dp += v.scale(h);
                s.dq = s.dq.nudge(w * h).renormalized();
            }
            state[n].dp.y += box_dy;
            soft::solve::<S, true>(cs, state, &k);
        }
        soft::restitution(cs, state, params.restitution_threshold);
        cs.store_impulses(&mut self.contacts);
    }

    /// Build this step's contact list (sorted by key) and warm-start it from the last one.
    fn narrow_phase(&mut self) {
        let n = self.n;
        let margin = self.config.solver.contact_margin;
        let pp = self.config.materials.particle_particle;
        let pw = self.config.materials.particle_wall;
        let sc = &mut self.scratch;
        sc.sap.pairs(&self.pos[..n], &self.extent, &mut sc.pairs);
        sc.next.clear();
        let walls = self.container.walls();
        let mut k = 0;
        for a in 0..n {
            let (sa, xa) = (
                &self.shapes[self.shape_of[a] as usize],
                Pose::new(self.pos[a], self.rot[a]),
            );
            while k < sc.pairs.len() && (sc.pairs[k] >> 32) as usize == a {
                let b = (sc.pairs[k] & 0xffff_ffff) as usize;
                k += 1;
                let sb = &self.shapes[self.shape_of[b] as usize];
                let m = collide::collide(sa, &xa, sb, &Pose::new(self.pos[b], self.rot[b]), margin);
                if !m.is_empty() {
                    sc.next.push(Contact::from_manifold(
                        a as u32,
                        b as u32,
                        b as u32,
                        &m,
                        pp.friction,
                        pp.restitution,
                    ));
                }
            }
            for (w, wall) in walls.iter().enumerate() {
                let m = collide::wall::collide(sa, &xa, wall, margin);
                if !m.is_empty() {
                    sc.next.push(Contact::from_manifold(
                        a as u32,
                        WALL_FLOOR + w as u32,
                        n as u32,
                        &m,
                        pw.friction,
                        pw.restitution,
                    ));
                }
            }
        }
        // When no feature id of a pair persists, an overlapping pair shares its old impulses
        // (`Contact::inherit`). The 2.x solver: only deeper than 4 linear slops, beyond the
        // overlaps of a resting pile (≤ 0.012 r), so that shallow contacts keep Box2D 2.x's
        // id-only rule. The soft step: any overlapping pair (see `soft.rs`, departures).
        let params = &self.config.solver;
        let deep = params.deep_warm_start.then(|| match params.kind {
            SolverKind::Box2d2x => params.linear_slop * S::from_int(4),
            SolverKind::SoftStep => S::ZERO,
        });
        contact::carry_over(&mut sc.next, &self.contacts, deep);
        core::mem::swap(&mut self.contacts, &mut sc.next);
    }

    fn check_bounds(&self) -> Result<(), StepError> {
        let b = &self.config.bounds;
        let spec = &self.container.spec;
        let floor = self.container.y;
        let top = floor + spec.height;
        let m = b.escape_margin;
        for i in 0..self.n {
            let (p, v, w) = (self.pos[i], self.vel[i], self.angvel[i]);
            if p.x < -m || p.x > spec.width + m || p.y < floor - m || p.y > top + m {
                let kind = BoundKind::Escaped {
                    x: p.x.to_f64(),
                    y: p.y.to_f64(),
                    width: spec.width.to_f64(),
                    floor: floor.to_f64(),
                    top: top.to_f64(),
                    margin: m.to_f64(),
                };
                return Err(StepError {
                    step: self.step,
                    body: i,
                    kind,
                });
            }
            if v.max_abs() > b.max_speed {
                let kind = BoundKind::TooFast {
                    vx: v.x.to_f64(),
                    vy: v.y.to_f64(),
                    limit: b.max_speed.to_f64(),
                };
                return Err(StepError {
                    step: self.step,
                    body: i,
                    kind,
                });
            }
            if w.abs() > b.max_angular_speed {
                let kind = BoundKind::SpinningTooFast {
                    angvel: w.to_f64(),
                    limit: b.max_angular_speed.to_f64(),
                };
                return Err(StepError {
                    step: self.step,
                    body: i,
                    kind,
                });
            }
        }
        Ok(())
    }

    fn update_rest(&mut self) {
        if self.container.phase != BoxPhase::Rest {
            self.quiet_steps = 0;
            return;
        }
        let lin2 = self.config.rest.linear * self.config.rest.linear;
        let ang = self.config.rest.angular;
        let quiet = (0..self.n).all(|i| {
            let v = self.vel[i];
            // Cheap reject before squaring: a component above the threshold is not quiet.
            if v.max_abs() > self.config.rest.linear {
                return false;
            }
            let rim = self.rim[i] * self.angvel[i];
            v.length_squared() <= lin2 && rim.abs() <= ang
        });
        self.quiet_steps = if quiet {
            self.quiet_steps.saturating_add(1)
        } else {
            0
        };
        if self.is_asleep() {
            // Box2D 2.x's b2Body::SetAwake(false): a body put to sleep loses its velocity.
            self.vel[..self.n].fill(Vec2::ZERO);
            self.angvel[..self.n].fill(S::ZERO);
        }
    }

    /// Tap: launch the box (resting on its base) with upward velocity `v0`.
    pub fn tap(&mut self, v0: S) {
        self.container.launch(v0);
        self.quiet_steps = 0;
    }

    /// The box is on its base and every particle has been quiet for the rest duration.
    pub fn is_at_rest(&self) -> bool {
        self.container.phase == BoxPhase::Rest && self.quiet_steps >= self.rest_steps
    }

    /// Turn sleeping on or off from the next step on: a measurement's choice (the trade-off's
    /// energy-drift probe holds a copy of a resting pile awake); it changes the physics.
    pub fn set_sleep(&mut self, on: bool) {
        self.config.rest.sleep = on;
    }

    /// At rest with sleeping on: frozen until the next tap. Derived from the rest counter, so
    /// the state hash and the checkpoint cover it without a field of its own.
    pub fn is_asleep(&self) -> bool {
        self.config.rest.sleep && self.is_at_rest()
    }

    // --- read access -------------------------------------------------------------------------

    pub fn config(&self) -> &WorldConfig<S> {
        &self.config
    }
    pub fn body_count(&self) -> usize {
        self.n
    }
    pub fn shapes(&self) -> &[Shape<S>] {
        &self.shapes
    }
    pub fn shape_of(&self, body: usize) -> &Shape<S> {
        &self.shapes[self.shape_of[body] as usize]
    }
    pub fn shape_indices(&self) -> &[u16] {
        &self.shape_of
    }
    pub fn positions(&self) -> &[Vec2<S>] {
        &self.pos[..self.n]
    }
    pub fn rotations(&self) -> &[Rot<S>] {
        &self.rot
    }
    pub fn velocities(&self) -> &[Vec2<S>] {
        &self.vel[..self.n]
    }
    pub fn angular_velocities(&self) -> &[S] {
        &self.angvel[..self.n]
    }
    pub fn pose(&self, body: usize) -> Pose<S> {
        Pose::new(self.pos[body], self.rot[body])
    }
    pub fn container(&self) -> &Container<S> {
        &self.container
    }
    /// The contact cache: this step's contacts, sorted by key.
    pub fn contacts(&self) -> &[Contact<S>] {
        &self.contacts
    }
    /// Steps taken since the world was built.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Consecutive quiet steps so far (see [`World::is_at_rest`]).
    pub fn quiet_steps(&self) -> u32 {
        self.quiet_steps
    }
    /// Quiet steps needed for rest: ⌈duration / δt⌉.
    pub fn rest_steps(&self) -> u32 {
        self.rest_steps
    }
    pub fn masses(&self) -> impl Iterator<Item = S> + '_ {
        self.inv_mass[..self.n].iter().map(|m| m.recip())
    }

    // --- restoring a saved state (checkpoints) -----------------------------------------------

    /// Overwrite the dynamic state: poses, velocities, box, contact cache and counters. The
    /// caller guarantees the arrays belong to a world with the same configuration and bodies.
    #[allow(clippy::too_many_arguments)]
    pub fn restore_state(
        &mut self,
        pos: Vec<Vec2<S>>,
        rot: Vec<Rot<S>>,
        vel: Vec<Vec2<S>>,
        angvel: Vec<S>,
        container: Container<S>,
        contacts: Vec<Contact<S>>,
        step: u64,
        quiet_steps: u32,
    ) {
        assert_eq!(pos.len(), self.n);
        let n = self.n;
        self.pos[..n].copy_from_slice(&pos);
        self.rot.copy_from_slice(&rot);
        self.vel[..n].copy_from_slice(&vel);
        self.angvel[..n].copy_from_slice(&angvel);
        self.container = container;
        self.pos[n] = container.reference_point();
        self.vel[n] = Vec2::new(S::ZERO, container.vy);
        self.contacts = contacts;
        self.step = step;
        self.quiet_steps = quiet_steps;
    }
}
