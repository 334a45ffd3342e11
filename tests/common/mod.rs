//! Helpers shared by the integration tests (each test binary compiles this module and uses
//! part of it): the polytap binary and scratch directories for the command-line tests;
//! settling a world; and, for the closed-form tests of both solvers (`world_closed_forms.rs`
//! for Box2D 2.x, `soft_step.rs` for the soft step), one body in the paper's box, dropped or
//! resting on a tilted floor, under a given world configuration.
#![allow(clippy::float_arithmetic, dead_code)]

use polytap::collide::Pose;
use polytap::config::{Bounds, Material, WorldConfig};
use polytap::num::{Fx, Rot, Scalar, Vec2};
use polytap::scenes::paper_shape;
use polytap::shape::{Shape, ShapeKind};
use polytap::world::{BodyInit, World};
use std::path::{Path, PathBuf};
use std::process::Command;

pub mod refusal;

/// The polytap binary built for this test run.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_polytap"))
}

/// `<target tmp>/<group>/<name>`, emptied; the directory itself is not created (for tests
/// where polytap must create it), its parent is.
pub fn scratch_path(group: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

/// Copy the tree `from` into `to` (directories and regular files; `to` created).
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let t = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), t).unwrap();
        }
    }
}

/// [`scratch_path`], created empty.
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let d = scratch_path(group, name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Step `w` to rest; the steps taken. Panics (failing the test) on a step error or if the
/// pile is not at rest within `cap` steps.
pub fn settle<S: Scalar>(w: &mut World<S>, cap: usize) -> usize {
    match polytap::scenes::settle(w, cap) {
        Ok(Some(steps)) => steps,
        Ok(None) => panic!("no rest within {cap} steps"),
        Err(e) => panic!("{e}"),
    }
}

pub fn one_body<S: Scalar>(
    config: WorldConfig<S>,
    shape: Shape<S>,
    p: Vec2<S>,
    v: Vec2<S>,
) -> World<S> {
    let b = BodyInit {
        shape: 0,
        pose: Pose::new(p, Rot::IDENTITY),
        vel: v,
        angvel: S::ZERO,
    };
    World::new(config, vec![shape], &[b]).unwrap()
}

/// `k` disks (r = 1) stacked on the floor of a box 2.5 wide, too narrow for a second column,
/// each 0.01 r clear of the one below, so the column falls a little and settles
/// (`tests/force_moment.rs`, `tests/states.rs`).
pub fn disk_column<S: Scalar>(config: WorldConfig<S>, k: usize) -> World<S> {
    let mut config = config;
    config.container.width = S::from_f64(2.5);
    let shape = Shape::from_kind(ShapeKind::Disk, S::ONE, S::ZERO).unwrap();
    let bodies: Vec<BodyInit<S>> = (0..k)
        .map(|i| BodyInit {
            shape: 0,
            pose: Pose::new(
                Vec2::new(S::from_f64(1.25), S::from_f64(1.02 + 2.01 * i as f64)),
                Rot::IDENTITY,
            ),
            vel: Vec2::ZERO,
            angvel: S::ZERO,
        })
        .collect();
    World::new(config, vec![shape], &bodies).unwrap()
}

/// Drop `kind` from rest with its lowest point `drop` above the floor; return the fastest
/// downward speed before the first impact and the fastest upward speed after it.
pub fn drop_test(config: WorldConfig<Fx>, kind: ShapeKind, drop: f64) -> (f64, f64) {
    let shape = paper_shape::<Fx>(kind).unwrap();
    let lowest = shape.inradius() + shape.skin() + config.container.wall_skin;
    let y0 = lowest + Fx::from_num(drop);
    let mut w = one_body(config, shape, Vec2::new(Fx::from_num(12.4), y0), Vec2::ZERO);
    polytap::closed_form::drop_speeds(&mut w, 4000).unwrap()
}

/// A square resting flat on the floor of a wide box, under gravity tilted by θ (tan θ given),
/// particle–floor friction μ = 0.5, starting `sink` below touching (where the solver leaves a
/// resting body). Returns x(t) sampled every step, and δt.
pub fn incline(
    mut config: WorldConfig<Fx>,
    tan_theta: f64,
    steps: usize,
    sink: Fx,
) -> (Vec<f64>, f64) {
    config.materials.particle_wall = Material {
        friction: Fx::from_num(0.5),
        restitution: Fx::from_num(0.058),
    };
    config.container.width = Fx::from_num(200);
    let cos = 1.0 / (1.0 + tan_theta * tan_theta).sqrt();
    let sin = tan_theta * cos;
    config.gravity = Vec2::new(Fx::from_num(sin), Fx::from_num(-cos));
    config.bounds = Bounds::derive(
        config.gravity,
        config.container.height,
        Fx::ONE,
        Fx::ONE,
        Fx::ONE,
    );
    let shape = paper_shape::<Fx>(ShapeKind::Polygon(4)).unwrap();
    let y0 = shape.inradius() + shape.skin() + config.container.wall_skin - sink;
    let dt = config.solver.dt.to_f64();
    let mut w = one_body(config, shape, Vec2::new(Fx::from_num(5), y0), Vec2::ZERO);
    let mut xs = Vec::new();
    for _ in 0..steps {
        w.step().unwrap();
        xs.push(w.positions()[0].x.to_f64());
    }
    (xs, dt)
}

/// Impact speed √(2·12.5) = 5, five times the restitution threshold: disks, squares and
/// hexagons rebound at ε = 0.058 times the approach speed, within 10 %.
pub fn assert_rebounds_at_epsilon(config: WorldConfig<Fx>) {
    for kind in [
        ShapeKind::Disk,
        ShapeKind::Polygon(4),
        ShapeKind::Polygon(6),
    ] {
        let (down, up) = drop_test(config, kind, 12.5);
        let ratio = up / down;
        println!("{kind}: approach {down:.4}, rebound {up:.5}, ratio {ratio:.5}");
        assert!(down > 4.9, "{kind}: approach {down}");
        assert!(
            (ratio / 0.058 - 1.0).abs() < 0.10,
            "{kind}: rebound ratio {ratio} (ε = 0.058; approach {down}, rebound {up})"
        );
    }
}

/// Impact speed √(2·0.2) ≈ 0.63 < 1, below the restitution threshold: no rebound.
pub fn assert_no_rebound_below_threshold(config: WorldConfig<Fx>) {
    for kind in [
        ShapeKind::Disk,
        ShapeKind::Polygon(4),
        ShapeKind::Polygon(6),
    ] {
        let (down, up) = drop_test(config, kind, 0.2);
        println!("{kind}: approach {down:.4}, rebound {up:.3e}");
        assert!(down > 0.6 && down < 1.0, "{kind}: approach {down}");
        assert!(
            up < 1e-3,
            "{kind}: rebound {up} from an approach of {down}, below the threshold"
        );
    }
}
