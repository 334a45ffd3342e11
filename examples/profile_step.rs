//! Steps a settled 500-particle pile through three taps at Γ = 4, for profiling:
//! `perf record -g target/release/examples/profile_step 6` (sides, or "disk"; then "f64" for
//! f64, and "soft" for the soft-step solver, in any order).
use polytap::num::Scalar;
use polytap::scenes::{loose_column, paper_shape, settle};
use polytap::shape::ShapeKind;

fn go<S: Scalar>(kind: ShapeKind, soft: bool) {
    let mut cfg = polytap::config::WorldConfig::<S>::paper(S::from_int(15));
    if soft {
        cfg.solver = cfg.solver.soft_step();
    }
    let mut w = loose_column(cfg, paper_shape::<S>(kind).unwrap(), 500, 1).unwrap();
    settle(&mut w, 20000).unwrap();
    let t = std::time::Instant::now();
    let mut steps = 0;
    for _ in 0..3 {
        steps += polytap::protocol::tap::tap(&mut w, S::from_int(4), 20_000, None)
            .unwrap()
            .steps;
    }
    let points: usize = w.contacts().iter().map(|c| c.count as usize).sum();
    println!(
        "{kind} {} {}: {steps} steps, {:.3} ms/step, {} contacts / {points} points at rest",
        S::NAME,
        if soft { "soft step" } else { "box2d 2.x" },
        t.elapsed().as_secs_f64() * 1e3 / steps as f64,
        w.contacts().len()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = match args.first().map(|s| s.as_str()) {
        Some("disk") => ShapeKind::Disk,
        Some(n) => ShapeKind::Polygon(n.parse().unwrap()),
        None => ShapeKind::Polygon(6),
    };
    let soft = args.iter().any(|a| a == "soft");
    if args.iter().any(|a| a == "f64") {
        go::<f64>(kind, soft)
    } else {
        go::<polytap::num::Fx>(kind, soft)
    }
}
