//! The fidelity comparison: the same φ(Γ) descent in Box2D 2.3.1 (the paper's engine) and in
//! polytap, several shapes and seeds, and the per-level differences with standard errors
//! over seeds (FIDELITY.md).
//!
//! Both engines start from polytap's random placement for the seed, settle, then tap through
//! the levels; the box follows polytap's motion (symplectic Euler flight, a dead stop on its
//! base) and φ, φ_area and overlaps are measured by polytap's own code on each engine's pile.
//! A tap ends when the pile is at rest: for polytap, by its rest criterion; for Box2D, when
//! Box2D has put every particle to sleep (its own rule: an island sleeps once all its bodies
//! have been slower than 0.01 and 2°/s for 0.5 time units) or, with `sleep=off`, by polytap's
//! criterion applied to Box2D's velocities.
//!
//! Engines are named by labels: `box2d` (Box2D 2.3.1 with its defaults) or
//! `box2d:sleep=off,ccd=off,warm=off,double=on` (any of the switches; `double` is the same
//! Box2D with float32 = double), and `polytap` (the `paper`
//! preset) or `polytap:solver.contact_margin=0,scalar="f64"` (any scene keys, TOML values).
//! Every run (engine × shape × seed) is one CSV file under `--out`, written when the run
//! ends; a finished file is skipped, so an interrupted comparison resumes where it stopped.

use crate::box2d231;
use polytap::collide::Pose;
use polytap::estimate::thread_cpu_ms;
use polytap::measure;
use polytap::num::{Fx, Rot, Scalar, ScalarKind, Vec2};
use polytap::protocol::tap::tap;
use polytap::scene::{Scene, ValidScene, preset_text};
use polytap::shape::ShapeKind;
use polytap::world::{BodyInit, World};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What one comparison runs.
#[derive(Clone, Debug)]
pub struct Plan {
    pub engines: Vec<String>,
    pub shapes: Vec<ShapeKind>,
    pub seeds: Vec<u64>,
    pub levels: Vec<f64>,
    pub taps: usize,
    pub out: PathBuf,
    pub jobs: usize,
}

/// An engine, parsed from its label.
#[derive(Clone, Debug)]
enum EngineSpec {
    Polytap { overrides: Vec<(String, String)> },
    Box2d(box2d231::Options),
}

fn parse_label(label: &str) -> Result<EngineSpec, String> {
    let (kind, rest) = label.split_once(':').unwrap_or((label, ""));
    let pairs: Vec<(String, String)> = rest
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| format!("{label}: {kv:?} is not key=value"))
        })
        .collect::<Result<_, _>>()?;
    match kind {
        "polytap" => Ok(EngineSpec::Polytap { overrides: pairs }),
        "box2d" => {
            let mut o = box2d231::Options {
                sleep: true,
                continuous: true,
                warm_starting: true,
                precision: box2d231::Precision::Float,
            };
            for (k, v) in pairs {
                let on = match v.as_str() {
                    "on" | "true" => true,
                    "off" | "false" => false,
                    _ => return Err(format!("{label}: {k}={v} (allowed: on or off)")),
                };
                match k.as_str() {
                    "sleep" => o.sleep = on,
                    "ccd" => o.continuous = on,
                    "warm" => o.warm_starting = on,
                    "double" => {
                        o.precision = if on {
                            box2d231::Precision::Double
                        } else {
                            box2d231::Precision::Float
                        }
                    }
                    _ => {
                        return Err(format!(
                            "{label}: unknown switch {k} (allowed: sleep, ccd, warm, double)"
                        ));
                    }
                }
            }
            Ok(EngineSpec::Box2d(o))
        }
        _ => Err(format!(
            "{label}: unknown engine {kind:?} (allowed: polytap[:key=value,...] or box2d[:sleep=on|off,ccd=on|off,warm=on|off,double=on|off])"
        )),
    }
}

/// The `paper` scene for `shape` and `seed`, with the levels as its schedule and `overrides`
/// (dotted scene keys, TOML values) applied.
fn scene_for(
    shape: ShapeKind,
    seed: u64,
    levels: &[f64],
    overrides: &[(String, String)],
) -> Result<ValidScene, String> {
    let mut t: toml::Table = preset_text("paper")
        .map_err(|e| e.to_string())?
        .parse()
        .map_err(|e| format!("the paper preset: {e}"))?;
    let shape_value = match shape {
        ShapeKind::Disk => toml::Value::String("disk".into()),
        ShapeKind::Polygon(n) => toml::Value::Integer(n as i64),
    };
    set(&mut t, "particles.shape", shape_value);
    set(
        &mut t,
        "preparation.seed",
        toml::Value::Integer(seed as i64),
    );
    let protocol = t["protocol"].as_table_mut().unwrap();
    protocol.remove("ramp");
    protocol.insert(
        "levels".into(),
        toml::Value::Array(levels.iter().map(|&g| toml::Value::Float(g)).collect()),
    );
    for (k, v) in overrides {
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .map_err(|e| format!("{k}={v}: not a TOML value ({e})"))?
            .remove("v")
            .unwrap();
        set(&mut t, k, value);
    }
    Scene::from_toml(&toml::to_string(&t).unwrap()).map_err(|e| e.to_string())
}

fn set(t: &mut toml::Table, dotted: &str, v: toml::Value) {
    let mut parts: Vec<&str> = dotted.split('.').collect();
    let last = parts.pop().unwrap();
    let mut cur = t;
    for p in parts {
        cur = cur
            .entry(p)
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .expect("a scene section");
    }
    cur.insert(last.into(), v);
}

// --- one tap's record ---------------------------------------------------------------------

#[derive(Clone, Debug, Default)]
struct Record {
    phi: f64,
    phi_area: f64,
    steps: u64,
    settled: bool,
    overlap_max: f64,
    overlap_mean: f64,
    cpu_ms: f64,
}

fn measured<S: Scalar>(w: &World<S>, steps: u64, settled: bool, cpu_ms: f64) -> Record {
    let pf = measure::packing_fraction(w);
    let pen = measure::penetration(w);
    Record {
        phi: pf.phi,
        phi_area: pf.phi_area,
        steps,
        settled,
        overlap_max: pen.max,
        overlap_mean: pen.mean,
        cpu_ms,
    }
}

// --- the engines ----------------------------------------------------------------------------

trait Engine {
    /// Step the fresh deposit until it is at rest (or `cap` steps).
    fn settle(&mut self, cap: u64) -> Record;
    /// Tap at `gamma` until the pile is at rest (or `cap` steps).
    fn tap(&mut self, gamma: f64, cap: u64) -> Record;
}

struct Polytap<S: Scalar> {
    w: World<S>,
}

impl<S: Scalar> Engine for Polytap<S> {
    fn settle(&mut self, cap: u64) -> Record {
        let t0 = thread_cpu_ms();
        let mut steps = 0;
        while !self.w.is_at_rest() && steps < cap {
            self.w.step().expect("polytap step");
            steps += 1;
        }
        measured(&self.w, steps, self.w.is_at_rest(), thread_cpu_ms() - t0)
    }
    fn tap(&mut self, gamma: f64, cap: u64) -> Record {
        let t0 = thread_cpu_ms();
        let out = tap(&mut self.w, S::from_f64(gamma), cap, None).expect("polytap tap");
        measured(&self.w, out.steps, out.settled, thread_cpu_ms() - t0)
    }
}

struct Box2d {
    b2: box2d231::World,
    opts: box2d231::Options,
    /// The scene's world in f64, into which Box2D's poses are copied for measurement.
    probe: World<f64>,
    dt: f64,
    gy: f64,
    iterations: (u32, u32),
    rest: (f64, f64, u32),
    rims: f64,
}

impl Box2d {
    fn new(scene: &ValidScene, opts: box2d231::Options) -> Result<Box2d, String> {
        if (scene.particles.skin - 0.01).abs() > 1e-12 && scene.shape_kind() != ShapeKind::Disk {
            return Err("Box2D 2.3.1's polygon skin is fixed at 0.01 (b2_polygonRadius)".into());
        }
        let cfg = scene.world_config::<f64>();
        let m = &scene.materials;
        let (mu_pp, mu_pw) = (m.particle_particle.friction, m.particle_wall.friction);
        // Box2D mixes √(μ₁μ₂) and max(ε₁, ε₂): the walls get μ_pw²/μ_pp so that the pair's
        // friction is μ_pw, and the particles' restitution must not exceed the walls'.
        if m.particle_particle.restitution > m.particle_wall.restitution {
            return Err(
                "Box2D mixes restitution by max: particle–particle ≤ particle–wall needed".into(),
            );
        }
        let mut b2 = box2d231::World::new(
            scene.gravity.y,
            opts,
            scene.container.width,
            scene.container.height,
            if mu_pp > 0.0 {
                mu_pw * mu_pw / mu_pp
            } else {
                0.0
            },
            m.particle_wall.restitution,
        );
        // Placement: polytap's, in the default scalar (the Fx run starts from the same poses).
        let start = scene.session::<Fx>().map_err(|e| e.to_string())?.into_world();
        let shape = scene.shape::<f64>();
        let verts: Vec<(f64, f64)> = shape.vertices().iter().map(|v| (v.x, v.y)).collect();
        for i in 0..start.body_count() {
            let p = start.positions()[i].to_f64();
            let a = start.rotations()[i].angle_f64();
            let (rho, e) = (scene.particles.density, m.particle_particle.restitution);
            match scene.shape_kind() {
                ShapeKind::Disk => {
                    b2.add_circle(scene.particles.radius, p.x, p.y, a, rho, mu_pp, e)
                }
                ShapeKind::Polygon(_) => b2.add_polygon(&verts, p.x, p.y, a, rho, mu_pp, e)?,
            }
        }
        let probe = World::new(cfg, vec![shape], &poses_of(&start)).map_err(|e| e.to_string())?;
        let dt = cfg.solver.dt;
        Ok(Box2d {
            b2,
            opts,
            probe,
            dt,
            gy: cfg.gravity.y,
            iterations: (
                cfg.solver.velocity_iterations,
                cfg.solver.position_iterations,
            ),
            rest: (
                cfg.rest.linear,
                cfg.rest.angular,
                (cfg.rest.duration / dt).ceil().max(1.0) as u32,
            ),
            rims: scene.particles.radius,
        })
    }

    /// Step until at rest; `gamma` > 0 launches the box first.
    fn run(&mut self, gamma: f64, cap: u64) -> Record {
        let t0 = thread_cpu_ms();
        let (mut flying, mut v) = (gamma > 0.0, gamma);
        let (mut steps, mut quiet, mut settled) = (0u64, 0u32, false);
        while steps < cap {
            let mut vstep = 0.0;
            let mut landed = false;
            if flying {
                let y = self.b2.box_height();
                v += self.gy * self.dt;
                if y + v * self.dt <= 0.0 && v <= 0.0 {
                    vstep = -y / self.dt;
                    landed = true;
                } else {
                    vstep = v;
                }
            }
            self.b2.set_box_velocity(vstep);
            self.b2.step(self.dt, self.iterations.0, self.iterations.1);
            steps += 1;
            if landed {
                self.b2.set_box_velocity(0.0);
                self.b2.set_box_height(0.0);
                flying = false;
            }
            if flying {
                continue;
            }
            if self.opts.sleep {
                if self.b2.awake() == 0 {
                    settled = true;
                    break;
                }
            } else {
                let (lin, ang, need) = self.rest;
                let still = self
                    .b2
                    .bodies()
                    .iter()
                    .all(|b| b[3].hypot(b[4]) <= lin && (self.rims * b[5]).abs() <= ang);
                quiet = if still { quiet + 1 } else { 0 };
                if quiet >= need {
                    settled = true;
                    break;
                }
            }
        }
        let cpu = thread_cpu_ms() - t0;
        self.load_probe();
        measured(&self.probe, steps, settled, cpu)
    }

    /// Copy Box2D's poses (relative to its floor) into the measurement world.
    fn load_probe(&mut self) {
        let floor = self.b2.box_height();
        let bodies = self.b2.bodies();
        let pos: Vec<Vec2<f64>> = bodies
            .iter()
            .map(|b| Vec2::new(b[0], (b[1] - floor).max(1e-3)))
            .collect();
        let rot: Vec<Rot<f64>> = bodies
            .iter()
            .map(|b| Rot {
                c: b[2].cos(),
                s: b[2].sin(),
            })
            .collect();
        let n = pos.len();
        let c = *self.probe.container();
        let contacts = Vec::new();
        self.probe.restore_state(
            pos,
            rot,
            vec![Vec2::ZERO; n],
            vec![0.0; n],
            polytap::container::Container::at_rest(c.spec),
            contacts,
            0,
            0,
        );
    }
}

impl Engine for Box2d {
    fn settle(&mut self, cap: u64) -> Record {
        self.run(0.0, cap)
    }
    fn tap(&mut self, gamma: f64, cap: u64) -> Record {
        self.run(gamma, cap)
    }
}

fn poses_of(w: &World<Fx>) -> Vec<BodyInit<f64>> {
    (0..w.body_count())
        .map(|i| {
            let p = w.positions()[i].to_f64();
            let a = w.rotations()[i].angle_f64();
            BodyInit {
                shape: 0,
                pose: Pose::new(
                    Vec2::new(p.x, p.y),
                    Rot {
                        c: a.cos(),
                        s: a.sin(),
                    },
                ),
                vel: Vec2::ZERO,
                angvel: 0.0,
            }
        })
        .collect()
}

fn engine(spec: &EngineSpec, scene: &ValidScene) -> Result<Box<dyn Engine>, String> {
    Ok(match spec {
        EngineSpec::Polytap { .. } => match scene.scalar_kind() {
            ScalarKind::Fixed => Box::new(Polytap {
                w: scene.session::<Fx>().map_err(|e| e.to_string())?.into_world(),
            }),
            ScalarKind::F64 => Box::new(Polytap {
                w: scene.session::<f64>().map_err(|e| e.to_string())?.into_world(),
            }),
        },
        EngineSpec::Box2d(o) => Box::new(Box2d::new(scene, *o)?),
    })
}

// --- runs and their files -------------------------------------------------------------------

fn dir_name(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn shape_name(s: ShapeKind) -> String {
    match s {
        ShapeKind::Disk => "disk".into(),
        ShapeKind::Polygon(n) => n.to_string(),
    }
}

fn header(label: &str, shape: ShapeKind, seed: u64, levels: &[f64], taps: usize) -> String {
    let lv: Vec<String> = levels.iter().map(|g| g.to_string()).collect();
    format!(
        "# engine={label} shape={} seed={seed} levels={} taps={taps}",
        shape_name(shape),
        lv.join(",")
    )
}

const COLUMNS: &str = "level,gamma,tap,phi,phi_area,steps,settled,overlap_max,overlap_mean,cpu_ms";

fn row(level: i64, gamma: f64, tap: usize, r: &Record) -> String {
    format!(
        "{level},{gamma},{tap},{:.10},{:.10},{},{},{:.6},{:.6},{:.1}\n",
        r.phi, r.phi_area, r.steps, r.settled, r.overlap_max, r.overlap_mean, r.cpu_ms
    )
}

/// One run: settle, then `taps` taps at each level. Returns the file's text.
fn run_one(
    label: &str,
    shape: ShapeKind,
    seed: u64,
    levels: &[f64],
    taps: usize,
) -> Result<String, String> {
    let spec = parse_label(label)?;
    let overrides = match &spec {
        EngineSpec::Polytap { overrides } => overrides.clone(),
        EngineSpec::Box2d(_) => Vec::new(),
    };
    let scene = scene_for(shape, seed, levels, &overrides)?;
    let mut e = engine(&spec, &scene)?;
    let mut text = header(label, shape, seed, levels, taps) + "\n" + COLUMNS + "\n";
    let r = e.settle(scene.preparation.settle_step_cap as u64);
    text += &row(-1, 0.0, 0, &r);
    let cap = scene.protocol.step_cap as u64;
    for (l, &g) in levels.iter().enumerate() {
        for t in 0..taps {
            let r = e.tap(g, cap);
            text += &row(l as i64, g, t, &r);
        }
    }
    Ok(text)
}

/// Run every engine × shape × seed not yet on disk, `jobs` at a time.
pub fn run(plan: &Plan) -> Result<(), String> {
    for label in &plan.engines {
        parse_label(label)?;
    }
    if let Some(&ShapeKind::Polygon(n)) = plan.shapes.iter().find(
        |s| matches!(s, ShapeKind::Polygon(n) if *n as usize > box2d231::max_polygon_vertices()),
    ) {
        return Err(format!(
            "Box2D 2.3.1 (this build) takes at most {} vertices, not {n}",
            box2d231::max_polygon_vertices()
        ));
    }
    let mut todo = Vec::new();
    for label in &plan.engines {
        let dir = plan.out.join(dir_name(label));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for &shape in &plan.shapes {
            for &seed in &plan.seeds {
                let path = dir.join(format!("{}-s{seed}.csv", shape_name(shape)));
                let want = header(label, shape, seed, &plan.levels, plan.taps);
                if let Ok(old) = std::fs::read_to_string(&path) {
                    if old.lines().next() == Some(want.as_str()) {
                        continue;
                    }
                    return Err(format!(
                        "{} holds another run ({}); choose another --out",
                        path.display(),
                        old.lines().next().unwrap_or("")
                    ));
                }
                todo.push((label.clone(), shape, seed, path));
            }
        }
    }
    eprintln!(
        "fidelity: Box2D 2.3.1 built with {}-byte float32 (double=on: {}) and polygons of up to {} vertices",
        box2d231::float_bytes(box2d231::Precision::Float),
        box2d231::float_bytes(box2d231::Precision::Double),
        box2d231::max_polygon_vertices()
    );
    eprintln!(
        "fidelity: {} runs to do ({} engines × {} shapes × {} seeds, {} already on disk)",
        todo.len(),
        plan.engines.len(),
        plan.shapes.len(),
        plan.seeds.len(),
        plan.engines.len() * plan.shapes.len() * plan.seeds.len() - todo.len()
    );
    let next = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..plan.jobs.max(1) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((label, shape, seed, path)) = todo.get(i) else {
                        break;
                    };
                    let t0 = std::time::Instant::now();
                    match run_one(label, *shape, *seed, &plan.levels, plan.taps) {
                        Ok(text) => {
                            let tmp = path.with_extension("csv.tmp");
                            std::fs::write(&tmp, text)
                                .and_then(|_| std::fs::rename(&tmp, path))
                                .unwrap_or_else(|e| {
                                    failed
                                        .lock()
                                        .unwrap()
                                        .push(format!("{}: {e}", path.display()))
                                });
                            eprintln!(
                                "  {label} {} seed {seed}: {:.0} s",
                                shape_name(*shape),
                                t0.elapsed().as_secs_f64()
                            );
                        }
                        Err(e) => failed
                            .lock()
                            .unwrap()
                            .push(format!("{label} {shape} {seed}: {e}")),
                    }
                }
            });
        }
    });
    let failed = failed.into_inner().unwrap();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(failed.join("\n"))
    }
}

// --- the report -----------------------------------------------------------------------------

/// One run read back.
struct RunData {
    shape: String,
    levels: Vec<f64>,
    /// Per level, the φ of every tap in order.
    phi: Vec<Vec<f64>>,
    unsettled: usize,
    steps: Vec<Vec<u64>>,
    overlap_max: f64,
    cpu_ms: Vec<Vec<f64>>,
}

fn read_run(path: &Path) -> Result<RunData, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let head = text.lines().next().unwrap_or("");
    let field = |k: &str| {
        head.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{k}=")))
            .map(str::to_string)
            .ok_or_else(|| format!("{}: no {k}= in the header", path.display()))
    };
    let levels: Vec<f64> = field("levels")?
        .split(',')
        .map(|g| {
            g.parse()
                .map_err(|_| format!("{}: bad levels", path.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut d = RunData {
        shape: field("shape")?,
        phi: vec![Vec::new(); levels.len()],
        steps: vec![Vec::new(); levels.len()],
        cpu_ms: vec![Vec::new(); levels.len()],
        levels,
        unsettled: 0,
        overlap_max: 0.0,
    };
    for line in text.lines().skip(2) {
        let f: Vec<&str> = line.split(',').collect();
        let level: i64 = f[0]
            .parse()
            .map_err(|_| format!("{}: bad row", path.display()))?;
        let num = |k: usize| f[k].parse::<f64>().unwrap_or(f64::NAN);
        d.overlap_max = d.overlap_max.max(num(7));
        if level < 0 {
            continue;
        }
        let l = level as usize;
        d.phi[l].push(num(3));
        d.steps[l].push(num(5) as u64);
        d.cpu_ms[l].push(num(9));
        if f[6] != "true" {
            d.unsettled += 1;
        }
    }
    Ok(d)
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Mean and standard error of the mean over independent values.
fn mean_se(xs: &[f64]) -> (f64, f64) {
    let m = mean(xs);
    if xs.len() < 2 {
        return (m, f64::NAN);
    }
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64;
    (m, (var / xs.len() as f64).sqrt())
}

/// Per engine label: shape → seed runs.
type Runs = Vec<(String, Vec<RunData>)>;

fn load(out: &Path) -> Result<Vec<(String, Runs)>, String> {
    let mut engines = Vec::new();
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for dir in dirs {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| e.to_string())?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        files.sort();
        let mut label = None;
        let mut by_shape: Runs = Vec::new();
        for f in files {
            let text = std::fs::read_to_string(&f).map_err(|e| e.to_string())?;
            let head = text.lines().next().unwrap_or("");
            label = head
                .split_whitespace()
                .find_map(|w| w.strip_prefix("engine="))
                .map(str::to_string);
            let d = read_run(&f)?;
            match by_shape.iter_mut().find(|(s, _)| *s == d.shape) {
                Some((_, v)) => v.push(d),
                None => by_shape.push((d.shape.clone(), vec![d])),
            }
        }
        if let Some(l) = label {
            engines.push((l, by_shape));
        }
    }
    Ok(engines)
}

/// One level of one engine and shape, over its seeds.
struct Cell {
    /// Mean over seeds of each run's mean φ over its last `keep` taps.
    mean: f64,
    /// Standard error of `mean` from the spread over seeds.
    se: f64,
    /// The standard error `mean` would have if the runs differed by tap-to-tap noise alone:
    /// each run's std·√(2τ/n), combined over seeds. Well below `se` means the runs differ by
    /// history (where the descent has taken each pile), which more taps per level do not cure.
    tap_se: f64,
    /// Mean integrated autocorrelation time of the kept taps, in taps.
    tau: f64,
    seeds: usize,
}

fn level_stats(runs: &[RunData], keep: usize) -> Vec<Cell> {
    let nl = runs[0].levels.len();
    (0..nl)
        .map(|l| {
            let kept: Vec<&[f64]> = runs
                .iter()
                .map(|r| &r.phi[l][r.phi[l].len().saturating_sub(keep)..])
                .collect();
            let per_seed: Vec<f64> = kept.iter().map(|p| mean(p)).collect();
            let taus: Vec<f64> = kept
                .iter()
                .map(|p| measure::autocorrelation_time(p))
                .collect();
            let within: Vec<f64> = kept
                .iter()
                .zip(&taus)
                .map(|(p, t)| {
                    let (_, se) = mean_se(p);
                    // mean_se gives std/√n; the correlated error is std·√(2τ/n).
                    se * se * 2.0 * t
                })
                .collect();
            let (m, se) = mean_se(&per_seed);
            Cell {
                mean: m,
                se,
                tap_se: (mean(&within) / runs.len() as f64).sqrt(),
                tau: mean(&taus),
                seeds: runs.len(),
            }
        })
        .collect()
}

/// The report: every engine against `reference`, per shape and level.
pub fn report(out: &Path, reference: &str, keep: usize) -> Result<String, String> {
    let engines = load(out)?;
    let Some((_, refruns)) = engines.iter().find(|(l, _)| l == reference) else {
        let names: Vec<&str> = engines.iter().map(|(l, _)| l.as_str()).collect();
        return Err(format!(
            "no runs of {reference:?} under {} (found: {})",
            out.display(),
            names.join(", ")
        ));
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "φ is each run's mean over the last {keep} taps of a level, averaged over seeds; ± is the standard error over seeds; z = difference / combined standard error; τ the mean integrated autocorrelation time of those taps (in taps); tap SE the standard error the cell would have from tap-to-tap noise alone (std·√(2τ/n) per run, over seeds).\n"
    );
    for (label, runs) in &engines {
        if label == reference {
            continue;
        }
        let _ = writeln!(s, "### `{label}` − `{reference}`\n");
        let mut zs = Vec::new();
        // Seed counts per cell (reference, other): the null depends on them.
        let mut sizes: Vec<(usize, usize)> = Vec::new();
        let mut compact = String::new();
        let mut header_done = false;
        let _ = writeln!(
            s,
            "| shape | Γ | {reference} φ | {label} φ | difference | z | τ ref / other | tap SE ref / other | seeds |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
        for (shape, theirs) in runs {
            let Some((_, ours)) = refruns.iter().find(|(s, _)| s == shape) else {
                continue;
            };
            let (a, b) = (level_stats(ours, keep), level_stats(theirs, keep));
            if !header_done {
                let gs: Vec<String> = ours[0].levels.iter().map(|g| format!("Γ = {g}")).collect();
                let _ = writeln!(compact, "| shape | {} |", gs.join(" | "));
                let _ = writeln!(compact, "|---|{}", "---|".repeat(gs.len()));
                header_done = true;
            }
            let mut cells = Vec::new();
            for (l, (ra, rb)) in a.iter().zip(&b).enumerate() {
                let d = rb.mean - ra.mean;
                let se = (ra.se * ra.se + rb.se * rb.se).sqrt();
                let z = d / se;
                zs.push(z);
                sizes.push((ra.seeds, rb.seeds));
                let _ = writeln!(
                    s,
                    "| {shape} | {} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:+.4} | {:+.1} | {:.1} / {:.1} | {:.4} / {:.4} | {} / {} |",
                    ours[0].levels[l],
                    ra.mean,
                    ra.se,
                    rb.mean,
                    rb.se,
                    d,
                    z,
                    ra.tau,
                    rb.tau,
                    ra.tap_se,
                    rb.tap_se,
                    ra.seeds,
                    rb.seeds
                );
                cells.push(format!("{d:+.3} ({z:+.1})"));
            }
            let _ = writeln!(compact, "| {shape} | {} |", cells.join(" | "));
        }
        let beyond = zs.iter().filter(|z| z.abs() > 2.0).count();
        let chi2: f64 = zs.iter().map(|z| z * z).sum();
        let neg = zs.iter().filter(|z| **z < 0.0).count();
        // The yardstick: the null of Σz² and of the count beyond 2 SE for these seed counts
        // (each SE estimated from the seeds, so z is not normal: with 3 + 3 seeds it is t₄).
        let null = polytap::tradeoff::stats::z_null_normal(
            &sizes,
            polytap::tradeoff::fidelity::TRIALS,
            34,
        );
        let _ = writeln!(
            s,
            "\nDifference (z) per cell:\n\n{compact}\n{} cells: {beyond} beyond 2 combined SE (engines that agree: {:.1} on average, p = {:.2}), {neg} negative, Σz² = {chi2:.1} (engines that agree, with these seed counts: median {:.0}, 5–95 % {:.0}–{:.0}; p = {:.3}).",
            zs.len(),
            null.mean_beyond(),
            null.p_beyond(beyond),
            null.sum_quantile(0.5),
            null.sum_quantile(0.05),
            null.sum_quantile(0.95),
            null.p_sum(chi2),
        );
        // Cost and settling, per shape.
        let _ = writeln!(
            s,
            "\n| shape | engine | steps/tap | CPU ms/tap | unsettled taps | max overlap |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        for (shape, theirs) in runs {
            let Some((_, ours)) = refruns.iter().find(|(s, _)| s == shape) else {
                continue;
            };
            for (name, rs) in [(reference, ours), (label.as_str(), theirs)] {
                let steps: Vec<f64> = rs
                    .iter()
                    .flat_map(|r| r.steps.iter().flatten().map(|&x| x as f64))
                    .collect();
                let cpu: Vec<f64> = rs
                    .iter()
                    .flat_map(|r| r.cpu_ms.iter().flatten().copied())
                    .collect();
                let _ = writeln!(
                    s,
                    "| {shape} | {name} | {:.0} | {:.0} | {} | {:.4} |",
                    mean(&steps),
                    mean(&cpu),
                    rs.iter().map(|r| r.unsettled).sum::<usize>(),
                    rs.iter().map(|r| r.overlap_max).fold(0.0, f64::max)
                );
            }
        }
        s.push('\n');
    }
    Ok(s)
}
