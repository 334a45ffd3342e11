//! The speed bench: the same tapped 500-particle scene in polytap, rapier2d and Box2D v3
//! (RESULTS.md). Prints a markdown table per shape: cost (ms per step during the tap, steps to
//! settle, steps per tap), the physics (φ of the settled and of the tapped pile, mean and max
//! overlap), and polytap's time per tap over each peer's as a ratio.

use polytap::collide::Pose;
use polytap::config::{SolverKind, WorldConfig};
use polytap::estimate::thread_cpu_ms;
use polytap::measure;
use polytap::num::simd::{self, Path};
use polytap::num::{Fx, Rot, Scalar, Vec2};
use polytap::protocol::deposition::random_placement;
use polytap::rng::Pcg32;
use polytap::scenes::paper_shape;
use polytap::shape::{Shape, ShapeKind};
use polytap::world::{BodyInit, World};

const N: usize = 500;
const WIDTH: f64 = 24.8;
const HEIGHT: f64 = 2000.0;
const SKIN: f64 = 0.01;
const DT: f64 = 0.035_355_339_059_327_376;
const MU_PP: f64 = 0.5;
const MU_PW: f64 = 0.07;
const EPS: f64 = 0.058;
const GAMMA: f64 = 4.0;
const CAP: usize = 20_000;
const DENSITY: f64 = std::f64::consts::FRAC_1_PI;

/// A particle state as the measurement needs it.
#[derive(Clone, Copy, Debug)]
struct Body {
    x: f64,
    y: f64,
    angle: f64,
    vx: f64,
    vy: f64,
    w: f64,
}

/// An engine stepping the scene: the box (three walls) is a kinematic body whose vertical
/// velocity for the next step the driver sets.
trait Engine {
    fn name(&self) -> String;
    /// A tap begins (polytap moves its own box; the peers' box follows `step`'s velocity).
    fn tap_start(&mut self, _gamma: f64) {}
    fn step(&mut self, box_vy: f64);
    fn bodies(&mut self) -> Vec<Body>;
    fn box_y(&mut self) -> f64;
}

// --- the scene ------------------------------------------------------------------------------

/// Initial poses from polytap's deposition (same seed for every engine).
fn initial(kind: ShapeKind) -> Vec<(f64, f64, f64)> {
    let shape = paper_shape::<Fx>(kind).unwrap();
    let spec = WorldConfig::<Fx>::paper(Fx::from_num(15)).container;
    let mut rng = Pcg32::new(1, 0);
    random_placement(&shape, N, &spec, &mut rng)
        .into_iter()
        .map(|p| (p.p.x.to_f64(), p.p.y.to_f64(), p.q.angle_f64()))
        .collect()
}

/// The polygon's vertices (circumradius 1, face 0 at the bottom) as f64.
fn vertices(n: u8) -> Vec<(f64, f64)> {
    let s = Shape::<f64>::polygon(n as u32, 1.0, 0.0).unwrap();
    s.vertices().iter().map(|v| (v.x, v.y)).collect()
}

// --- polytap ----------------------------------------------------------------------------------

struct Polytap<S: Scalar> {
    w: World<S>,
    label: String,
    /// The vector path its steps run on (`None`: the process's choice).
    path: Option<Path>,
}

/// Which polytap solver a row runs.
#[derive(Clone, Copy)]
enum Solver {
    /// Box2D 2.x with (velocity, position) iterations.
    Box2d2x(u32, u32),
    /// The soft step at its defaults (`SoftStepParams::defaults`: 4 sub-steps, 30 Hz, ζ = 10,
    /// push-out speed 3, push-out slop 0.001), with Box2D v3's speculative distance (4 linear
    /// slops) as contact margin.
    SoftStep,
}

impl<S: Scalar> Polytap<S> {
    /// The row on vector path `path` (`None`: the process's choice, "auto"); `Path::Scalar`
    /// rows are labelled "vector paths off".
    fn on(kind: ShapeKind, solver: Solver, path: Option<Path>) -> Self {
        let mut p = Self::new(kind, solver);
        p.path = path.map(Path::or_below);
        match p.path {
            Some(Path::Scalar) => p.label.push_str(" (vector paths off)"),
            Some(q) => p.label.push_str(&format!(" ({})", q.name())),
            None => {}
        }
        p
    }

    fn new(kind: ShapeKind, solver: Solver) -> Self {
        let mut cfg = WorldConfig::<S>::paper(S::from_int(15));
        let label = match solver {
            Solver::Box2d2x(v, p) => {
                cfg.solver.velocity_iterations = v;
                cfg.solver.position_iterations = p;
                format!("polytap {} {v}/{p}", S::NAME)
            }
            Solver::SoftStep => {
                cfg.solver.kind = SolverKind::SoftStep;
                cfg.solver.contact_margin = cfg.solver.linear_slop * S::from_int(4);
                format!("polytap {} soft step {}", S::NAME, cfg.solver.soft.substeps)
            }
        };
        // The peers' walls are not rounded; give polytap's none either.
        cfg.container.wall_skin = S::ZERO;
        let shape = paper_shape::<S>(kind).unwrap();
        let bodies: Vec<BodyInit<S>> = initial(kind)
            .into_iter()
            .map(|(x, y, a)| BodyInit {
                shape: 0,
                pose: Pose::new(
                    Vec2::new(S::from_f64(x), S::from_f64(y)),
                    Rot::from_turn_bits(polytap::num::trig::radians_to_turn_bits(S::from_f64(a))),
                ),
                vel: Vec2::ZERO,
                angvel: S::ZERO,
            })
            .collect();
        Polytap {
            w: World::new(cfg, vec![shape], &bodies).unwrap(),
            label,
            path: None,
        }
    }
}

impl<S: Scalar> Engine for Polytap<S> {
    fn name(&self) -> String {
        self.label.clone()
    }
    fn tap_start(&mut self, gamma: f64) {
        self.w.tap(S::from_f64(gamma));
    }
    fn step(&mut self, _box_vy: f64) {
        match self.path {
            Some(p) => simd::with_path(p, || self.w.step()).0.unwrap(),
            None => self.w.step().unwrap(),
        }
    }
    fn bodies(&mut self) -> Vec<Body> {
        (0..self.w.body_count())
            .map(|i| {
                let (p, v) = (
                    self.w.positions()[i].to_f64(),
                    self.w.velocities()[i].to_f64(),
                );
                Body {
                    x: p.x,
                    y: p.y,
                    angle: self.w.rotations()[i].angle_f64(),
                    vx: v.x,
                    vy: v.y,
                    w: self.w.angular_velocities()[i].to_f64(),
                }
            })
            .collect()
    }
    fn box_y(&mut self) -> f64 {
        self.w.container().y.to_f64()
    }
}

// --- rapier2d -----------------------------------------------------------------------------------

mod rapier {
    use super::*;
    use rapier2d::prelude::*;

    pub struct Rapier {
        bodies: RigidBodySet,
        colliders: ColliderSet,
        params: IntegrationParameters,
        pipeline: PhysicsPipeline,
        islands: IslandManager,
        broad: BroadPhaseBvh,
        narrow: NarrowPhase,
        joints: ImpulseJointSet,
        multibody: MultibodyJointSet,
        soft: SoftBodySet,
        ccd: CCDSolver,
        handles: Vec<RigidBodyHandle>,
        container: RigidBodyHandle,
        iterations: usize,
    }

    impl Rapier {
        pub fn new(kind: ShapeKind, iterations: usize) -> Self {
            let mut bodies = RigidBodySet::new();
            let mut colliders = ColliderSet::new();
            let container = bodies.insert(RigidBodyBuilder::kinematic_velocity_based().build());
            let walls = [
                (WIDTH / 2.0, -0.5, WIDTH / 2.0 + 1.0, 0.5),
                (-0.5, HEIGHT / 2.0, 0.5, HEIGHT / 2.0),
                (WIDTH + 0.5, HEIGHT / 2.0, 0.5, HEIGHT / 2.0),
            ];
            for (x, y, hx, hy) in walls {
                let c = ColliderBuilder::cuboid(hx as f32, hy as f32)
                    .translation(Vector::new(x as f32, y as f32))
                    .friction(MU_PW as f32)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(EPS as f32)
                    .build();
                colliders.insert_with_parent(c, container, &mut bodies);
            }
            let mut handles = Vec::with_capacity(N);
            for (x, y, a) in initial(kind) {
                let rb = RigidBodyBuilder::dynamic()
                    .translation(Vector::new(x as f32, y as f32))
                    .rotation(a as f32)
                    .can_sleep(false)
                    .build();
                let h = bodies.insert(rb);
                let builder = match kind {
                    ShapeKind::Disk => ColliderBuilder::ball(1.0),
                    ShapeKind::Polygon(n) => {
                        // The core N-gon with a 0.01 rounding border, as polytap's skin.
                        let pts: Vec<Vector> = vertices(n)
                            .into_iter()
                            .map(|(x, y)| Vector::new(x as f32, y as f32))
                            .collect();
                        ColliderBuilder::round_convex_hull(&pts, SKIN as f32)
                            .expect("a convex polygon")
                    }
                };
                let c = builder
                    .density(DENSITY as f32)
                    .friction(MU_PP as f32)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(EPS as f32)
                    .build();
                colliders.insert_with_parent(c, h, &mut bodies);
                handles.push(h);
            }
            let params = IntegrationParameters {
                dt: DT as f32,
                num_solver_iterations: iterations,
                ..Default::default()
            };
            Rapier {
                bodies,
                colliders,
                params,
                pipeline: PhysicsPipeline::new(),
                islands: IslandManager::new(),
                broad: BroadPhaseBvh::new(),
                narrow: NarrowPhase::new(),
                joints: ImpulseJointSet::new(),
                multibody: MultibodyJointSet::new(),
                soft: SoftBodySet::new(),
                ccd: CCDSolver::new(),
                handles,
                container,
                iterations,
            }
        }
    }

    impl Engine for Rapier {
        fn name(&self) -> String {
            format!("rapier2d {} iterations", self.iterations)
        }
        fn step(&mut self, box_vy: f64) {
            self.bodies[self.container].set_linvel(Vector::new(0.0, box_vy as f32), true);
            self.pipeline.step(
                Vector::new(0.0, -1.0),
                &self.params,
                &mut self.islands,
                &mut self.broad,
                &mut self.narrow,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.joints,
                &mut self.multibody,
                &mut self.soft,
                &mut self.ccd,
                &(),
                &(),
            );
        }
        fn bodies(&mut self) -> Vec<Body> {
            self.handles
                .iter()
                .map(|h| {
                    let b = &self.bodies[*h];
                    let (p, v) = (b.translation(), b.linvel());
                    Body {
                        x: p.x as f64,
                        y: p.y as f64,
                        angle: b.rotation().angle() as f64,
                        vx: v.x as f64,
                        vy: v.y as f64,
                        w: b.angvel() as f64,
                    }
                })
                .collect()
        }
        fn box_y(&mut self) -> f64 {
            self.bodies[self.container].translation().y as f64
        }
    }
}

// --- Box2D v3 -------------------------------------------------------------------------------------

mod box2d {
    use super::{
        Body, DENSITY, DT, EPS, Engine, HEIGHT, MU_PP, MU_PW, N, SKIN, ShapeKind, WIDTH, initial,
        vertices,
    };
    use boxdd::prelude::{BodyBuilder, BodyId, BodyType, ShapeDef, SurfaceMaterial, shapes};

    pub struct Box2d {
        world: boxdd::World,
        ids: Vec<BodyId>,
        container: BodyId,
        _foundation: &'static boxdd::Foundation,
    }

    impl Box2d {
        pub fn new(kind: ShapeKind) -> Self {
            let foundation: &'static boxdd::Foundation =
                Box::leak(Box::new(boxdd::Foundation::initialize_default().unwrap()));
            let def = boxdd::WorldBuilder::from(foundation.world_def())
                .gravity([0.0_f32, -1.0])
                .restitution_threshold(1.0)
                .enable_sleep(false)
                .build()
                .unwrap();
            let mut world = foundation.create_world(def).unwrap();
            let container = world
                .create_body(
                    BodyBuilder::from(foundation.body_def())
                        .body_type(BodyType::Kinematic)
                        .build()
                        .unwrap(),
                )
                .unwrap();
            // √(μ₁μ₂) mixing: walls at μ_w with √(0.5 μ_w) = 0.07.
            let wall_mu = (MU_PW * MU_PW / MU_PP) as f32;
            let wdef = ShapeDef::builder()
                .material(
                    SurfaceMaterial::new()
                        .with_friction(wall_mu)
                        .unwrap()
                        .with_restitution(EPS as f32)
                        .unwrap(),
                )
                .build()
                .unwrap();
            for (x, y, hx, hy) in [
                (WIDTH / 2.0, -0.5, WIDTH / 2.0 + 1.0, 0.5),
                (-0.5, HEIGHT / 2.0, 0.5, HEIGHT / 2.0),
                (WIDTH + 0.5, HEIGHT / 2.0, 0.5, HEIGHT / 2.0),
            ] {
                let pts = [
                    (x - hx, y - hy),
                    (x + hx, y - hy),
                    (x + hx, y + hy),
                    (x - hx, y + hy),
                ];
                let poly = shapes::Polygon::from_points(
                    pts.iter().map(|&(a, b)| [a as f32, b as f32]),
                    0.0,
                )
                .unwrap();
                world
                    .body(container)
                    .unwrap()
                    .create_polygon(&wdef, &poly)
                    .unwrap();
            }
            let pdef = ShapeDef::builder()
                .density(DENSITY as f32)
                .material(
                    SurfaceMaterial::new()
                        .with_friction(MU_PP as f32)
                        .unwrap()
                        .with_restitution(EPS as f32)
                        .unwrap(),
                )
                .build()
                .unwrap();
            let mut ids = Vec::with_capacity(N);
            for (x, y, a) in initial(kind) {
                let id = world
                    .create_body(
                        BodyBuilder::from(foundation.body_def())
                            .body_type(BodyType::Dynamic)
                            .position([x as f32, y as f32])
                            .angle(a as f32)
                            .enable_sleep(false)
                            .build()
                            .unwrap(),
                    )
                    .unwrap();
                match kind {
                    ShapeKind::Disk => {
                        world
                            .body(id)
                            .unwrap()
                            .create_circle(&pdef, &shapes::circle([0.0_f32, 0.0], 1.0).unwrap())
                            .unwrap();
                    }
                    ShapeKind::Polygon(n) => {
                        let poly = shapes::Polygon::from_points(
                            vertices(n).into_iter().map(|(a, b)| [a as f32, b as f32]),
                            SKIN as f32,
                        )
                        .unwrap();
                        world
                            .body(id)
                            .unwrap()
                            .create_polygon(&pdef, &poly)
                            .unwrap();
                    }
                }
                ids.push(id);
            }
            Box2d {
                world,
                ids,
                container,
                _foundation: foundation,
            }
        }
    }

    impl Engine for Box2d {
        fn name(&self) -> String {
            "Box2D v3 4 substeps".into()
        }
        fn step(&mut self, box_vy: f64) {
            self.world
                .body(self.container)
                .unwrap()
                .set_linear_velocity([0.0_f32, box_vy as f32])
                .unwrap();
            drop(self.world.step(DT as f32, 4).unwrap());
        }
        fn bodies(&mut self) -> Vec<Body> {
            let w = &mut self.world;
            self.ids
                .iter()
                .map(|id| {
                    let b = w.body(*id).unwrap();
                    let (p, v) = (b.position().unwrap(), b.linear_velocity().unwrap());
                    Body {
                        x: p.x as f64,
                        y: p.y as f64,
                        angle: b.rotation().unwrap().angle() as f64,
                        vx: v.x as f64,
                        vy: v.y as f64,
                        w: b.angular_velocity().unwrap() as f64,
                    }
                })
                .collect()
        }
        fn box_y(&mut self) -> f64 {
            self.world
                .body(self.container)
                .unwrap()
                .position()
                .unwrap()
                .y as f64
        }
    }
}

// --- driver -----------------------------------------------------------------------------------

/// The rest criterion polytap uses, applied to any engine's bodies.
fn quiet(b: &[Body]) -> bool {
    b.iter()
        .all(|b| b.vx.hypot(b.vy) <= 0.01 && b.w.abs() <= 0.0349)
}

struct Measured {
    phi: f64,
    overlap_mean: f64,
    overlap_max: f64,
}

/// φ and overlaps of an engine's pile, by polytap's measurement code.
fn measure(kind: ShapeKind, bodies: &[Body], floor: f64) -> Measured {
    let mut cfg = WorldConfig::<f64>::paper(15.0);
    cfg.container.wall_skin = 0.0;
    let shape = paper_shape::<f64>(kind).unwrap();
    let init: Vec<BodyInit<f64>> = bodies
        .iter()
        .map(|b| BodyInit {
            shape: 0,
            pose: Pose::new(
                Vec2::new(b.x, (b.y - floor).max(1e-3)),
                Rot {
                    c: b.angle.cos(),
                    s: b.angle.sin(),
                },
            ),
            vel: Vec2::ZERO,
            angvel: 0.0,
        })
        .collect();
    let w = World::new(cfg, vec![shape], &init).unwrap();
    let pen = measure::penetration(&w);
    Measured {
        phi: measure::packing_fraction(&w).phi,
        overlap_mean: pen.mean,
        overlap_max: pen.max,
    }
}

struct Row {
    name: String,
    settle_steps: usize,
    settled: Measured,
    /// Mean over the taps.
    tap_steps: f64,
    /// φ: mean over the taps; overlaps: mean of the means, and the largest seen.
    tapped: Measured,
    ms_per_step: f64,
    /// Mean over the taps.
    ms_per_tap: f64,
}

/// Steps until every body has been quiet for 0.5 time units (or CAP), after `tap_start`
/// when `gamma` > 0: the box flies ballistically and stops dead on landing. Returns the
/// steps taken and the seconds spent inside `step`.
fn until_rest(e: &mut dyn Engine, gamma: f64) -> (usize, f64) {
    let need = (0.5 / DT).ceil() as usize;
    let (mut v, mut y) = (gamma, 0.0f64);
    let mut flying = gamma > 0.0;
    if flying {
        e.tap_start(gamma);
    }
    let (mut steps, mut run_quiet, mut stepping) = (0, 0, 0.0);
    while steps < CAP {
        let mut vstep = 0.0;
        if flying {
            v -= DT;
            let next = y + v * DT;
            if next <= 0.0 && v <= 0.0 {
                vstep = -y / DT;
                flying = false;
                y = 0.0;
                v = 0.0;
            } else {
                vstep = v;
                y = next;
            }
        }
        let t = thread_cpu_ms();
        e.step(vstep);
        stepping += (thread_cpu_ms() - t) * 1e-3;
        steps += 1;
        if !flying {
            run_quiet = if quiet(&e.bodies()) { run_quiet + 1 } else { 0 };
            if run_quiet >= need {
                break;
            }
        }
    }
    (steps, stepping)
}

/// Settle every engine's deposit, tap each once untimed (warm-up: caches, branch predictors,
/// the allocator), then `taps` rounds of one tap at Γ = GAMMA per engine, each until rest.
/// The engines take turns tap by tap, so a machine whose speed drifts (a shared host) slows
/// them alike and the ratios stay comparable. Per-tap cost varies from tap to tap (the steps
/// to come to rest do), so it is averaged over the taps. Time is this thread's CPU time
/// inside `step` only.
fn run_all(kind: ShapeKind, engines: &mut [Box<dyn Engine>], taps: usize) -> Vec<Row> {
    let mut rows: Vec<Row> = engines
        .iter_mut()
        .map(|e| {
            let (settle_steps, _) = until_rest(e.as_mut(), 0.0);
            let settled = measure(kind, &e.bodies(), e.box_y());
            until_rest(e.as_mut(), GAMMA);
            Row {
                name: e.name(),
                settle_steps,
                settled,
                tap_steps: 0.0,
                tapped: Measured {
                    phi: 0.0,
                    overlap_mean: 0.0,
                    overlap_max: 0.0,
                },
                ms_per_step: 0.0,
                ms_per_tap: 0.0,
            }
        })
        .collect();
    let mut steps = vec![0usize; engines.len()];
    let mut seconds = vec![0.0f64; engines.len()];
    for _ in 0..taps {
        for (i, e) in engines.iter_mut().enumerate() {
            let (n, s) = until_rest(e.as_mut(), GAMMA);
            steps[i] += n;
            seconds[i] += s;
            let m = measure(kind, &e.bodies(), e.box_y());
            let t = &mut rows[i].tapped;
            t.phi += m.phi / taps as f64;
            t.overlap_mean += m.overlap_mean / taps as f64;
            t.overlap_max = t.overlap_max.max(m.overlap_max);
        }
    }
    for (i, r) in rows.iter_mut().enumerate() {
        r.tap_steps = steps[i] as f64 / taps as f64;
        r.ms_per_step = 1e3 * seconds[i] / steps[i] as f64;
        r.ms_per_tap = 1e3 * seconds[i] / taps as f64;
    }
    rows
}

/// Run the bench for `shapes`, averaging `taps` taps per engine, and print the tables.
pub fn bench(shapes: &[ShapeKind], taps: usize, path: Option<Path>) {
    let used = path.map_or_else(simd::active, Path::or_below);
    println!(
        "Same scene, same run: 500 particles, {taps} taps at Γ = {GAMMA} after settling, δt = {DT:.6}. Per tap: the mean over the taps (after one untimed warm-up tap; the engines take turns tap by tap); time is thread CPU time inside the engine's step. Ratio = polytap Fx 20/20 ms per tap / engine ms per tap. polytap's rows run on its {} vector path unless marked.\n",
        used.name()
    );
    let off = Some(Path::Scalar);
    for &kind in shapes {
        let mut engines: Vec<Box<dyn Engine>> = vec![
            Box::new(Polytap::<Fx>::on(kind, Solver::Box2d2x(20, 20), path)),
            Box::new(Polytap::<Fx>::on(kind, Solver::Box2d2x(8, 3), path)),
            Box::new(Polytap::<Fx>::on(kind, Solver::SoftStep, path)),
            Box::new(Polytap::<f64>::on(kind, Solver::Box2d2x(20, 20), path)),
            Box::new(Polytap::<f64>::on(kind, Solver::Box2d2x(8, 3), path)),
            Box::new(Polytap::<f64>::on(kind, Solver::SoftStep, path)),
            Box::new(Polytap::<Fx>::on(kind, Solver::Box2d2x(20, 20), off)),
            Box::new(Polytap::<Fx>::on(kind, Solver::SoftStep, off)),
            Box::new(Polytap::<f64>::on(kind, Solver::SoftStep, off)),
            Box::new(rapier::Rapier::new(kind, 4)),
            Box::new(rapier::Rapier::new(kind, 20)),
        ];
        if matches!(kind, ShapeKind::Disk | ShapeKind::Polygon(3..=8)) {
            engines.push(Box::new(box2d::Box2d::new(kind)));
        }
        let rows = run_all(kind, &mut engines, taps);
        let base = rows[0].ms_per_tap;
        println!("### {kind}\n");
        println!(
            "| engine | ms/step | steps to settle | steps/tap | ms/tap | polytap Fx 20/20 ÷ this | φ settled | φ tapped (mean) | overlap mean | overlap max |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            println!(
                "| {} | {:.3} | {} | {:.0} | {:.0} | {:.2} | {:.4} | {:.4} | {:.4} | {:.4} |",
                r.name,
                r.ms_per_step,
                r.settle_steps,
                r.tap_steps,
                r.ms_per_tap,
                base / r.ms_per_tap,
                r.settled.phi,
                r.tapped.phi,
                r.tapped.overlap_mean.max(r.settled.overlap_mean),
                r.tapped.overlap_max.max(r.settled.overlap_max)
            );
        }
        println!();
    }
}
