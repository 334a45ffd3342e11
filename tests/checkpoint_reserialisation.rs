//! Contract: a checkpoint is a fixed point of save → load → save: the bytes written after
//! loading a checkpoint and saving it again are identical to the original file, for both
//! scalars and both solvers, and the loaded world has the same state hash as the saved one.

use polytap::run::{self, RunOptions};
use polytap::scene::{Scene, ValidScene};
use polytap::state::checkpoint::{self, WorldSnapshot};
use polytap::state::state_hash;
use std::path::Path;

fn scene(scalar: &str, soft: bool) -> ValidScene {
    let mut s = Scene::preset("quick").unwrap().into_scene();
    s.scalar = polytap::num::ScalarKind::parse(scalar).unwrap();
    if soft {
        // The soft step as the trade-off and the survey run it (Box2D v3's contact margin).
        s.solver.kind = polytap::config::SolverKind::SoftStep;
        s.solver.contact_margin = 0.02;
    }
    s.particles.count = 60;
    s.protocol.taps_per_level = 2;
    s.protocol.average_last = 1;
    s.protocol.checkpoint_every = 2;
    s.protocol.ramp = None;
    s.protocol.levels = Some(vec![3.0, 2.0]);
    s.check().unwrap()
}

fn roundtrip(scalar: &str, soft: bool) {
    let s = scene(scalar, soft);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "reserialise-{scalar}{}",
        if soft { "-soft" } else { "" }
    ));
    run::start(
        &s,
        &dir,
        &RunOptions {
            force: true,
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap();
    let fp = polytap::rundir::fingerprint(&s);
    let original = std::fs::read(dir.join(polytap::rundir::CHECKPOINT_FILE)).unwrap();
    let data = checkpoint::decode(&original, &fp).unwrap();
    assert_eq!(data.taps_done, 4);
    assert!(
        data.world
            .contacts
            .iter()
            .any(|c| c.points.iter().any(|p| p.normal_impulse != 0)),
        "the checkpoint holds a warm-start cache"
    );
    // Through a live world and back: load into the scene's world, capture again.
    if scalar == "fixed" {
        through_world::<polytap::num::Fx>(&s, &data.world);
    } else {
        through_world::<f64>(&s, &data.world);
    }
    let resaved = checkpoint::encode(&data, &fp);
    assert_eq!(resaved, original, "save → load → save changed the bytes");
}

fn through_world<S: polytap::num::Scalar>(s: &ValidScene, snap: &WorldSnapshot) {
    let mut w = s.session::<S>().unwrap().into_world();
    snap.restore(&mut w).unwrap();
    let again = WorldSnapshot::capture(&w);
    assert_eq!(&again, snap);
    let mut w2 = s.session::<S>().unwrap().into_world();
    again.restore(&mut w2).unwrap();
    assert_eq!(state_hash(&w2), state_hash(&w));
}

#[test]
fn fixed_point_checkpoints_reserialise_to_identical_bytes() {
    roundtrip("fixed", false);
}

#[test]
fn f64_checkpoints_reserialise_to_identical_bytes() {
    roundtrip("f64", false);
}

#[test]
fn soft_step_checkpoints_reserialise_to_identical_bytes() {
    roundtrip("fixed", true);
    roundtrip("f64", true);
}
