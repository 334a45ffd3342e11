//! Contract: a world restored from a checkpoint continues exactly like the uninterrupted one.
//! Restore from a checkpoint taken at tap k (encoded to bytes and decoded, as on disk) and
//! step it side by side with the world that never stopped, comparing the full state hash at
//! every step for several taps — the contact cache (ids and warm-start impulses) must be in
//! the snapshot. A negative control shows the comparison has teeth: the same restore with the
//! contact cache dropped diverges within the first step.
//!
//! This is the bug users of Rapier and Box2D hit most: a restored world that looks identical
//! but diverges later because a solver cache was not saved.

use polytap::num::{Fx, Scalar};
use polytap::scenes::{paper_column, settle};
use polytap::shape::ShapeKind;
use polytap::state::checkpoint::{self, CheckpointData, WorldSnapshot};
use polytap::state::state_hash;
use polytap::world::World;

fn tapped_world<S: Scalar>(taps: usize) -> World<S> {
    let mut w = paper_column::<S>(ShapeKind::Polygon(6), 200, 9, S::from_int(15));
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

fn fresh_like<S: Scalar>() -> World<S> {
    // A world built from the same scene, before any step: restoring overwrites its dynamics.
    paper_column::<S>(ShapeKind::Polygon(6), 200, 9, S::from_int(15))
}

#[test]
fn a_restored_world_steps_identically_to_the_uninterrupted_one() {
    let mut original = tapped_world::<Fx>(3);
    let snap = through_bytes(&WorldSnapshot::capture(&original));
    let mut restored = fresh_like::<Fx>();
    snap.restore(&mut restored).unwrap();
    assert_eq!(state_hash(&restored), state_hash(&original));
    assert!(original.contacts().len() > 300, "a pile in contact");
    let steps_before = original.step_count();
    assert_eq!(lockstep(&mut original, &mut restored, 3), None);
    assert!(
        original.step_count() - steps_before > 1000,
        "several taps were compared step by step"
    );
}

#[test]
fn the_same_holds_in_f64() {
    let mut original = tapped_world::<f64>(2);
    let snap = through_bytes(&WorldSnapshot::capture(&original));
    let mut restored = fresh_like::<f64>();
    snap.restore(&mut restored).unwrap();
    assert_eq!(lockstep(&mut original, &mut restored, 2), None);
}

#[test]
fn without_the_contact_cache_the_restored_world_diverges() {
    let mut original = tapped_world::<Fx>(3);
    let mut snap = WorldSnapshot::capture(&original);
    snap.contacts.clear();
    let mut restored = fresh_like::<Fx>();
    snap.restore(&mut restored).unwrap();
    let diverged = lockstep(&mut original, &mut restored, 1);
    assert!(
        diverged.is_some(),
        "dropping the warm-start cache must change the future"
    );
    println!(
        "without the contact cache: diverged at step {}",
        diverged.unwrap()
    );
}
