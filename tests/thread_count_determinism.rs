//! Contract: a sweep of several independent runs writes byte-identical outputs with 1 worker
//! thread and with 2 (parallelism is only across runs; each run is single-threaded and a pure
//! function of its scene). Compared: taps.csv, levels.csv, scene.toml and checkpoint.bin of
//! every run; run.json differs by design (wall times) and is excluded. One run (hexagons) uses
//! the soft-step solver.

use polytap::run::RunOptions;
use polytap::scene::{Scene, ShapeSpec};
use polytap::sweep::{Job, JobOutcome, run_jobs};
use std::path::{Path, PathBuf};

fn jobs(root: &Path) -> Vec<Job> {
    let shapes = [
        ShapeSpec::Sides(3),
        ShapeSpec::Sides(6),
        ShapeSpec::Sides(14),
        ShapeSpec::Disk,
    ];
    shapes
        .into_iter()
        .enumerate()
        .map(|(i, shape)| {
            let mut s = Scene::preset("quick").unwrap().into_scene();
            s.particles.shape = shape;
            s.particles.count = 50;
            s.preparation.seed = 10 + i as u64;
            s.protocol.taps_per_level = 3;
            s.protocol.average_last = 2;
            s.protocol.ramp = None;
            s.protocol.levels = Some(vec![4.0, 2.0]);
            if i == 1 {
                // One run with the soft-step solver.
                s.solver.kind = polytap::config::SolverKind::SoftStep;
                s.solver.contact_margin = 0.02;
            }
            Job {
                name: format!("run{i}"),
                scene: s.check().unwrap(),
                dir: root.join(format!("run{i}")),
                role: polytap::sweep::Role::Coarse,
                pile: None,
            }
        })
        .collect()
}

fn sweep(workers: usize) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("threads-{workers}"));
    let _ = std::fs::remove_dir_all(&root);
    let outcomes = run_jobs(
        &jobs(&root),
        workers,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    );
    for o in outcomes {
        assert!(
            matches!(o, JobOutcome::Ran(polytap::run::RunEnd::Finished)),
            "{o:?}"
        );
    }
    root
}

#[test]
fn one_worker_and_two_workers_write_identical_bytes() {
    let (one, two) = (sweep(1), sweep(2));
    for i in 0..4 {
        for f in ["taps.csv", "levels.csv", "scene.toml", "checkpoint.bin"] {
            let a = std::fs::read(one.join(format!("run{i}")).join(f)).unwrap();
            let b = std::fs::read(two.join(format!("run{i}")).join(f)).unwrap();
            assert!(!a.is_empty());
            assert_eq!(a, b, "run{i}/{f} differs between 1 and 2 workers");
        }
    }
}
