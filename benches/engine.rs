//! Criterion benches of the engine, on the scenes the tests use (`polytap::scenes`):
//! collide per shape pair (random touching directions; resting-like face-to-face pairs), one
//! world step of a settled 500-particle pile (N = 3, 6, 14, 20 and disks, in `Fx` and f64,
//! with each solver: `fixed`/`f64` the paper's Box2D 2.x, `*_soft` the soft step; sleeping
//! off), one complete tap of 500 pentagons at Γ = 2 and Γ = 10 with each solver (from the pile
//! asleep, as a run taps it) — the `fixed` ones also with the vector paths forced off
//! (`*_off`: the lane-by-lane passes, the same bits; ratio within one run) — and the
//! cost of storing one microstate of that pile (`rundir::states`: compress, append, sync —
//! what `[output] states = { every = 1 }` adds to each tap).
//!
//! `cargo bench --bench engine`; results and how to read them: docs/performance.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use polytap::collide::{self, HalfPlane, Pose};
use polytap::config::WorldConfig;
use polytap::num::simd::{self, Path};
use polytap::num::{Fx, Rot, Scalar, Vec2};
use polytap::rng::Pcg32;
use polytap::scenes::{loose_column, paper_shape, settle};
use polytap::shape::{Shape, ShapeKind};
use polytap::world::World;
use std::hint::black_box;

/// 64 touching configurations of two shapes: B placed at random directions around A at a
/// distance of 0.9–1.0 of the sum of their bounding radii, random orientations.
fn touching(a: &Shape<Fx>, b: &Shape<Fx>) -> Vec<(Pose<Fx>, Pose<Fx>)> {
    let mut rng = Pcg32::new(7, 1);
    (0..64)
        .map(|_| {
            let dir = Rot::<Fx>::from_turn_bits(rng.next_u64()).x_axis();
            let d = (a.bounding_radius() + b.bounding_radius())
                * rng.uniform(Fx::from_num(0.9), Fx::ONE);
            let xa = Pose::new(
                Vec2::new(Fx::from_num(10), Fx::from_num(10)),
                Rot::from_turn_bits(rng.next_u64()),
            );
            let xb = Pose::new(xa.p + dir.scale(d), Rot::from_turn_bits(rng.next_u64()));
            (xa, xb)
        })
        .collect()
}

fn collide_pairs(c: &mut Criterion) {
    let mut g = c.benchmark_group("collide");
    let margin = Fx::from_num(0.01);
    let shape = |k| paper_shape::<Fx>(k).unwrap();
    let mut pairs: Vec<(String, Shape<Fx>, Shape<Fx>)> = [3u8, 6, 14, 20]
        .iter()
        .map(|&n| {
            (
                format!("{n}-gon/{n}-gon"),
                shape(ShapeKind::Polygon(n)),
                shape(ShapeKind::Polygon(n)),
            )
        })
        .collect();
    pairs.push((
        "6-gon/disk".into(),
        shape(ShapeKind::Polygon(6)),
        shape(ShapeKind::Disk),
    ));
    pairs.push((
        "disk/disk".into(),
        shape(ShapeKind::Disk),
        shape(ShapeKind::Disk),
    ));
    for (name, a, b) in &pairs {
        let cases = touching(a, b);
        g.bench_function(BenchmarkId::from_parameter(name), |bench| {
            let mut i = 0;
            bench.iter(|| {
                let (xa, xb) = &cases[i & 63];
                i += 1;
                black_box(collide::collide(a, xa, b, xb, margin))
            })
        });
    }
    for (name, k) in [
        ("6-gon/wall", ShapeKind::Polygon(6)),
        ("disk/wall", ShapeKind::Disk),
    ] {
        let s = shape(k);
        let floor = HalfPlane {
            point: Vec2::ZERO,
            normal: Vec2::new(Fx::ZERO, Fx::ONE),
            skin: Fx::from_num(0.01),
        };
        let mut rng = Pcg32::new(3, 3);
        let poses: Vec<Pose<Fx>> = (0..64)
            .map(|_| {
                Pose::new(
                    Vec2::new(
                        Fx::from_num(5),
                        rng.uniform(Fx::from_num(0.8), Fx::from_num(1.02)),
                    ),
                    Rot::from_turn_bits(rng.next_u64()),
                )
            })
            .collect();
        g.bench_function(BenchmarkId::from_parameter(name), |bench| {
            let mut i = 0;
            bench.iter(|| {
                i += 1;
                black_box(collide::wall::collide(&s, &poses[i & 63], &floor, margin))
            })
        });
    }
    g.finish();
}

/// 64 resting-like configurations: a face of B against a face of A, anti-parallel up to a
/// twist of ±0.03 rad, overlapping by up to 0.006 or apart by up to 0.002, slid along the face
/// by up to 0.3 of its length — what a settled pile's narrow phase mostly sees. For a disk B
/// (or A) the same gaps along a random direction. The inputs do not depend on the engine, so
/// two builds compare on the same pairs.
fn face_to_face(a: &Shape<Fx>, b: &Shape<Fx>) -> Vec<(Pose<Fx>, Pose<Fx>)> {
    let mut rng = Pcg32::new(11, 5);
    (0..64)
        .map(|_| {
            let qa = Rot::from_turn_bits(rng.next_u64());
            let xa = Pose::new(Vec2::new(Fx::from_num(10), Fx::from_num(10)), qa);
            let gap = rng.uniform(Fx::from_num(-0.006), Fx::from_num(0.002));
            let twist = Rot::from_angle(rng.uniform(Fx::from_num(-0.03), Fx::from_num(0.03)));
            let slide = rng.uniform(Fx::from_num(-0.3), Fx::from_num(0.3));
            let (n, ha) = if a.is_disk() {
                (
                    Rot::<Fx>::from_turn_bits(rng.next_u64()).x_axis(),
                    a.radius(),
                )
            } else {
                let k = (rng.next_u64() % a.sides() as u64) as usize;
                (qa.apply(a.normals()[k]), a.inradius())
            };
            let t = Vec2::new(-n.y, n.x);
            let (qb, hb) = if b.is_disk() {
                (Rot::from_turn_bits(rng.next_u64()), b.radius())
            } else {
                let j = (rng.next_u64() % b.sides() as u64) as usize;
                let nb = b.normals()[j];
                let target = Rot { c: -n.x, s: -n.y };
                let face = Rot { c: nb.x, s: nb.y };
                let q = target.compose(face.inverse()).compose(twist);
                (q, b.inradius())
            };
            let along = if a.is_disk() {
                Fx::ZERO
            } else {
                a.half_side() + a.half_side()
            };
            let reach = ha + hb + a.skin() + b.skin() + gap;
            let p = xa.p + n.scale(reach) + t.scale(slide * along);
            (xa, Pose::new(p, qb))
        })
        .collect()
}

/// The narrow phase on [`face_to_face`] pairs (`collide_faces/*`); `disk/disk` runs code that
/// no polygon change touches, a control for two builds' timing drift.
fn collide_faces(c: &mut Criterion) {
    let mut g = c.benchmark_group("collide_faces");
    let margin = Fx::from_num(0.01);
    let shape = |k| paper_shape::<Fx>(k).unwrap();
    for (k, name) in SHAPES {
        let s = shape(k);
        let cases = face_to_face(&s, &s);
        let touching = cases
            .iter()
            .filter(|(xa, xb)| !collide::collide(&s, xa, &s, xb, margin).is_empty())
            .count();
        assert_eq!(
            touching, 64,
            "every face-to-face case is a contact ({name})"
        );
        g.bench_function(BenchmarkId::from_parameter(name), |bench| {
            let mut i = 0;
            bench.iter(|| {
                let (xa, xb) = &cases[i & 63];
                i += 1;
                black_box(collide::collide(&s, xa, &s, xb, margin))
            })
        });
    }
    g.finish();
}

/// A settled 500-particle pile of `k` with the paper's settings, or the soft step; with
/// sleeping off, so that a step of the resting pile does the work of one (a sleeping pile's
/// step changes nothing and costs nothing).
fn settled<S: Scalar>(k: ShapeKind, soft: bool) -> World<S> {
    settled_with(k, soft, false)
}

/// A settled pile as a run has it between taps: asleep (velocities zeroed), the presets'
/// setting. The tap benchmarks start from it: from the never-sleeping pile, whose particles
/// keep their sub-threshold velocities, the soft step's first Γ = 10 tap of 500 pentagons
/// happens to be one of its rare long taps (8525 steps: one pentagon low at the left wall runs
/// a 20-step stick-slip cycle peaking at |v| = 0.0121, just above the rest tolerance, for
/// ≈ 7000 steps), where from the sleeping pile it rests after 1261 (docs/performance.md,
/// "The soft step's long taps").
fn asleep<S: Scalar>(k: ShapeKind, soft: bool) -> World<S> {
    settled_with(k, soft, true)
}

fn settled_with<S: Scalar>(k: ShapeKind, soft: bool, sleep: bool) -> World<S> {
    let mut cfg = WorldConfig::<S>::paper(S::from_int(15));
    cfg.rest.sleep = sleep;
    if soft {
        cfg.solver = cfg.solver.soft_step();
    }
    let mut w = loose_column(cfg, paper_shape::<S>(k).unwrap(), 500, 1).unwrap();
    let kind = if soft { "soft step" } else { "2.x" };
    settle(&mut w, 30_000)
        .unwrap()
        .unwrap_or_else(|| panic!("the {k:?} pile ({}, {kind}) settles", S::NAME));
    w
}

const SHAPES: [(ShapeKind, &str); 5] = [
    (ShapeKind::Polygon(3), "n03"),
    (ShapeKind::Polygon(6), "n06"),
    (ShapeKind::Polygon(14), "n14"),
    (ShapeKind::Polygon(20), "n20"),
    (ShapeKind::Disk, "disk"),
];

fn world_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_settled_500");
    g.sample_size(30);
    for (k, name) in SHAPES {
        for (soft, solver) in [(false, ""), (true, "_soft")] {
            let mut w = settled::<Fx>(k, soft);
            g.bench_function(BenchmarkId::new(format!("fixed{solver}"), name), |b| {
                b.iter(|| w.step().unwrap())
            });
            // The same step with the vector paths forced off (the lane-by-lane passes).
            let mut w = settled::<Fx>(k, soft);
            g.bench_function(BenchmarkId::new(format!("fixed{solver}_off"), name), |b| {
                b.iter(|| simd::with_path(Path::Scalar, || w.step().unwrap()))
            });
            let mut w = settled::<f64>(k, soft);
            g.bench_function(BenchmarkId::new(format!("f64{solver}"), name), |b| {
                b.iter(|| w.step().unwrap())
            });
        }
    }
    g.finish();
}

fn one_tap(c: &mut Criterion) {
    let mut g = c.benchmark_group("tap_500_pentagons");
    g.sample_size(10);
    for (soft, solver) in [(false, ""), (true, "_soft")] {
        let w0 = asleep::<Fx>(ShapeKind::Polygon(5), soft);
        for gamma in [2, 10] {
            // With the process's vector path, and with the vector paths forced off.
            for (path, off) in [(None, ""), (Some(Path::Scalar), "_off")] {
                g.bench_function(
                    BenchmarkId::new(format!("fixed{solver}{off}"), format!("gamma{gamma}")),
                    |b| {
                        b.iter_batched(
                            || w0.clone(),
                            |mut w| {
                                let tap = |w: &mut World<Fx>| {
                                    polytap::protocol::tap::tap(
                                        w,
                                        Fx::from_int(gamma),
                                        20_000,
                                        None,
                                    )
                                    .unwrap()
                                };
                                let out = match path {
                                    Some(p) => simd::with_path(p, || tap(&mut w)).0,
                                    None => tap(&mut w),
                                };
                                black_box(out)
                            },
                            criterion::BatchSize::LargeInput,
                        )
                    },
                );
            }
        }
    }
    g.finish();
}

fn store_state(c: &mut Criterion) {
    use polytap::rundir::states::{StatesWriter, TapInfo};
    let mut g = c.benchmark_group("states_500_pentagons");
    g.sample_size(20);
    let dir = std::env::temp_dir().join(format!("polytap-bench-states-{}", std::process::id()));
    for (soft, solver) in [(false, ""), (true, "_soft")] {
        let w = settled::<Fx>(ShapeKind::Polygon(5), soft);
        let info = TapInfo::deposit(&w, polytap::state::state_hash(&w));
        g.bench_function(
            BenchmarkId::new(format!("fixed{solver}"), "append_sync"),
            |b| {
                b.iter_batched(
                    // A fresh, empty states directory each time (not timed).
                    || StatesWriter::open(&dir, 1, None).unwrap(),
                    |mut out| {
                        out.append(&info, &w, (0, 0)).unwrap();
                        out.sync().unwrap();
                        out
                    },
                    criterion::BatchSize::PerIteration,
                )
            },
        );
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(
    benches,
    collide_pairs,
    collide_faces,
    world_step,
    one_tap,
    store_state
);
criterion_main!(benches);
