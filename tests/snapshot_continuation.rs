//! Contract: a world restored from a checkpoint continues exactly like the uninterrupted one.
//! Restore from a checkpoint taken at tap k (encoded to bytes and decoded, as on disk) and
//! step it side by side with the world that never stopped, comparing the full state hash at
//! every step for several taps — the contact cache (ids and warm-start impulses) must be in
//! the snapshot. A negative control shows the comparison has teeth: the same restore with the
//! contact cache dropped diverges within the first step.
//!
//! This is the bug users of Rapier and Box2D hit most: a restored world that looks identical
//! but diverges later because a solver cache was not saved.
//!
//! Both solvers: the Box2D 2.x solver (the paper preset's) and the soft step (`src/soft.rs`),
//! whose warm start is applied in every sub-step, so a lost impulse would show at once.

use polytap::config::WorldConfig;
use polytap::num::{Fx, Scalar};
use polytap::scenes::{loose_column, paper_shape, settle};
use polytap::shape::ShapeKind;
use polytap::state::checkpoint::{self, CheckpointData, WorldSnapshot};
use polytap::state::state_hash;
use polytap::world::World;

/// The pile before any step: 200 hexagons of the paper's world, with its solver or the soft
/// step (with the soft-step presets' contact margin, 0.02).
fn column<S: Scalar>(soft: bool) -> World<S> {
    let mut cfg = WorldConfig::<S>::paper(S::from_int(15));
    if soft {
        cfg.solver = cfg.solver.soft_step();
    }
    let shape = paper_shape::<S>(ShapeKind::Polygon(6)).unwrap();
    loose_column(cfg, shape, 200, 9).unwrap()
}

fn tapped_world<S: Scalar>(taps: usize, soft: bool) -> World<S> {
    let mut w = column::<S>(soft);
    settle(&mut w, 20_000).unwrap().expect("settles");
    for k in 0..taps {
        w.tap(S::from_int(2 + k as i32));
        settle(&mut w, 20_000).unwrap().expect("settles");
    }
    w
}

fn through_bytes(snap: &WorldSnapshot) -> WorldSnapshot {
    let data = CheckpointData {
        scene_toml: String::new(),
        taps_done: 3,
        preparation_steps: 0,
        preparation_settled: true,
        rng_state: 1,
        rng_inc: 1,
        world: snap.clone(),
        files: None,
    };
    let bytes = checkpoint::encode(&data, "test");
    checkpoint::decode(&bytes, "test").unwrap().world
}

/// Step `a` and `b` through `taps` taps, comparing hashes every step; the first differing step.
fn lockstep<S: Scalar>(a: &mut World<S>, b: &mut World<S>, taps: usize) -> Option<u64> {
    for k in 0..taps {
        let g = S::from_int(3 + k as i32);
        a.tap(g);
        b.tap(g);
        for _ in 0..20_000 {
            a.step().unwrap();
            b.step().unwrap();
            if state_hash(a) != state_hash(b) {
                return Some(a.step_count());
            }
            if a.is_at_rest() {
                break;
            }
        }
    }
    None
}

fn fresh_like<S: Scalar>(soft: bool) -> World<S> {
    // A world built from the same scene, before any step: restoring overwrites its dynamics.
    column::<S>(soft)
}

/// Restore from the bytes of a checkpoint after `taps` taps and compare `more` taps step by
/// step; the steps compared.
fn continues_identically<S: Scalar>(taps: usize, more: usize, soft: bool) -> u64 {
    let mut original = tapped_world::<S>(taps, soft);
    let snap = through_bytes(&WorldSnapshot::capture(&original));
    let mut restored = fresh_like::<S>(soft);
    snap.restore(&mut restored).unwrap();
    assert_eq!(state_hash(&restored), state_hash(&original));
    assert!(original.contacts().len() > 300, "a pile in contact");
    let before = original.step_count();
    assert_eq!(lockstep(&mut original, &mut restored, more), None);
    original.step_count() - before
}

#[test]
fn a_restored_world_steps_identically_to_the_uninterrupted_one() {
    let steps = continues_identically::<Fx>(3, 3, false);
    assert!(steps > 1000, "several taps were compared step by step");
}

#[test]
fn the_same_holds_in_f64() {
    continues_identically::<f64>(2, 2, false);
}

#[test]
fn the_same_holds_with_the_soft_step() {
    let steps = continues_identically::<Fx>(2, 2, true);
    assert!(
        steps > 500,
        "two taps were compared step by step ({steps} steps)"
    );
    continues_identically::<f64>(2, 2, true);
}

/// The negative control: the same restore with the contact cache dropped, after `taps` taps;
/// the step at which it diverges.
fn diverges_without_the_cache(taps: usize, soft: bool) -> Option<u64> {
    let mut original = tapped_world::<Fx>(taps, soft);
    let mut snap = WorldSnapshot::capture(&original);
    snap.contacts.clear();
    let mut restored = fresh_like::<Fx>(soft);
    snap.restore(&mut restored).unwrap();
    lockstep(&mut original, &mut restored, 1)
}

#[test]
fn without_the_contact_cache_the_restored_world_diverges() {
    let diverged = diverges_without_the_cache(3, false);
    assert!(
        diverged.is_some(),
        "dropping the warm-start cache must change the future"
    );
    println!(
        "without the contact cache: diverged at step {}",
        diverged.unwrap()
    );
}

#[test]
fn without_the_contact_cache_the_soft_step_diverges_too() {
    assert!(
        diverges_without_the_cache(2, true).is_some(),
        "dropping the warm-start cache must change the soft step's future"
    );
}
