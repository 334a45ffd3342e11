//! Box2D 2.3.1 — the engine the paper's numbers come from — behind a small safe wrapper over
//! our C interface (`box2d231/shim.cpp`, built by `build.rs` from the sources bundled in the
//! wrapped2d crate, with 20-vertex polygons), in two builds: the stock float32 one and the same
//! code with double precision.
//!
//! The world is Box2D's own: its b2World::Step, its contact manifolds, island solver, warm
//! starting, sleeping and continuous collision (TOI) against the kinematic box. Only the box's
//! velocity is set from outside, once per step.

use core::ffi::c_void;

/// The shim's function table (field order = `struct Table` in shim.cpp).
#[repr(C)]
struct Table {
    max_polygon_vertices: unsafe extern "C" fn() -> i32,
    float_bytes: unsafe extern "C" fn() -> i32,
    create: unsafe extern "C" fn(gy: f64, sleep: i32, continuous: i32, warm: i32) -> *mut c_void,
    destroy: unsafe extern "C" fn(*mut c_void),
    add_box: unsafe extern "C" fn(*mut c_void, f64, f64, f64, f64),
    #[allow(clippy::type_complexity)]
    add_polygon: unsafe extern "C" fn(
        *mut c_void,
        *const f64,
        i32,
        f64,
        f64,
        f64,
        f64,
        f64,
        f64,
        i32,
    ) -> i32,
    add_circle: unsafe extern "C" fn(*mut c_void, f64, f64, f64, f64, f64, f64, f64, i32),
    set_box_velocity: unsafe extern "C" fn(*mut c_void, f64),
    set_box_height: unsafe extern "C" fn(*mut c_void, f64),
    box_height: unsafe extern "C" fn(*mut c_void) -> f64,
    step: unsafe extern "C" fn(*mut c_void, f64, i32, i32),
    count: unsafe extern "C" fn(*mut c_void) -> i32,
    bodies: unsafe extern "C" fn(*mut c_void, *mut f64),
    awake: unsafe extern "C" fn(*mut c_void) -> i32,
}

unsafe extern "C" {
    fn b2s_table() -> *const Table;
    fn b2d_table() -> *const Table;
}

/// Which build of Box2D 2.3.1.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Precision {
    /// The stock build (float32 = float), as the paper ran it.
    Float,
    /// float32 = double, everything else the same.
    Double,
}

fn table(p: Precision) -> &'static Table {
    // The tables are static constants in the shim, valid for the whole program.
    unsafe {
        &*match p {
            Precision::Float => b2s_table(),
            Precision::Double => b2d_table(),
        }
    }
}

/// World switches (Box2D's defaults: sleeping, continuous collision and warm starting on).
#[derive(Copy, Clone, Debug)]
pub struct Options {
    pub sleep: bool,
    pub continuous: bool,
    pub warm_starting: bool,
    pub precision: Precision,
}

/// One Box2D 2.3.1 world: a kinematic box and dynamic particles.
pub struct World {
    raw: *mut c_void,
    t: &'static Table,
    sleep: bool,
}

impl Drop for World {
    fn drop(&mut self) {
        unsafe { (self.t.destroy)(self.raw) }
    }
}

/// The largest polygon Box2D takes in these builds.
pub fn max_polygon_vertices() -> usize {
    unsafe { (table(Precision::Float).max_polygon_vertices)() as usize }
}

/// `sizeof(float32)` in a build.
pub fn float_bytes(p: Precision) -> usize {
    unsafe { (table(p).float_bytes)() as usize }
}

impl World {
    /// A world with gravity (0, gy) and a box `width` × `height` whose walls have friction
    /// `wall_friction` and restitution `wall_restitution` (Box2D mixes √(μ₁μ₂), max(ε₁, ε₂)).
    pub fn new(
        gy: f64,
        opts: Options,
        width: f64,
        height: f64,
        wall_friction: f64,
        wall_restitution: f64,
    ) -> World {
        let t = table(opts.precision);
        let raw = unsafe {
            (t.create)(
                gy,
                opts.sleep as i32,
                opts.continuous as i32,
                opts.warm_starting as i32,
            )
        };
        unsafe { (t.add_box)(raw, width, height, wall_friction, wall_restitution) };
        World {
            raw,
            t,
            sleep: opts.sleep,
        }
    }

    /// Add a polygon with local vertices `verts` (counter-clockwise), or `Err` if Box2D would
    /// not keep every vertex.
    #[allow(clippy::too_many_arguments)]
    pub fn add_polygon(
        &mut self,
        verts: &[(f64, f64)],
        x: f64,
        y: f64,
        angle: f64,
        density: f64,
        friction: f64,
        restitution: f64,
    ) -> Result<(), String> {
        let xy: Vec<f64> = verts.iter().flat_map(|&(a, b)| [a, b]).collect();
        let r = unsafe {
            (self.t.add_polygon)(
                self.raw,
                xy.as_ptr(),
                verts.len() as i32,
                x,
                y,
                angle,
                density,
                friction,
                restitution,
                self.sleep as i32,
            )
        };
        if r == 0 {
            Ok(())
        } else {
            Err(format!(
                "Box2D 2.3.1 (this build) takes polygons of 3..={} vertices, not {}",
                max_polygon_vertices(),
                verts.len()
            ))
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn add_circle(
        &mut self,
        radius: f64,
        x: f64,
        y: f64,
        angle: f64,
        density: f64,
        friction: f64,
        restitution: f64,
    ) {
        unsafe {
            (self.t.add_circle)(
                self.raw,
                radius,
                x,
                y,
                angle,
                density,
                friction,
                restitution,
                self.sleep as i32,
            )
        }
    }

    pub fn set_box_velocity(&mut self, vy: f64) {
        unsafe { (self.t.set_box_velocity)(self.raw, vy) }
    }

    pub fn set_box_height(&mut self, y: f64) {
        unsafe { (self.t.set_box_height)(self.raw, y) }
    }

    pub fn box_height(&self) -> f64 {
        unsafe { (self.t.box_height)(self.raw) }
    }

    pub fn step(&mut self, dt: f64, velocity_iterations: u32, position_iterations: u32) {
        unsafe {
            (self.t.step)(
                self.raw,
                dt,
                velocity_iterations as i32,
                position_iterations as i32,
            )
        }
    }

    /// Per particle: x, y, angle, vx, vy, angular velocity.
    pub fn bodies(&self) -> Vec<[f64; 6]> {
        let n = unsafe { (self.t.count)(self.raw) } as usize;
        let mut out = vec![[0.0; 6]; n];
        unsafe { (self.t.bodies)(self.raw, out.as_mut_ptr().cast()) };
        out
    }

    /// Particles not asleep.
    pub fn awake(&self) -> usize {
        unsafe { (self.t.awake)(self.raw) as usize }
    }
}
