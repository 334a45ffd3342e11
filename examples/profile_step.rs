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
    // Contact points summed over the steps (each step's passes run on the contacts it leaves):
    // per-point costs are a pass's instructions divided by this times the passes per step.
    let mut stepped_points = 0u64;
    for _ in 0..3 {
        let mut first = true;
        steps +=
            polytap::protocol::tap::tap_watched(&mut w, S::from_int(4), 20_000, None, &mut |w| {
                if !std::mem::take(&mut first) {
                    stepped_points += w.contacts().iter().map(|c| c.count as u64).sum::<u64>();
                }
            })
            .unwrap()
            .steps;
    }
    let points: usize = w.contacts().iter().map(|c| c.count as usize).sum();
    println!(
        "{kind} {} {}: {steps} steps, {:.3} ms/step, {} contacts / {points} points at rest, \
         {stepped_points} contact points over the steps, vector path {}",
        S::NAME,
        if soft { "soft step" } else { "box2d 2.x" },
        t.elapsed().as_secs_f64() * 1e3 / steps as f64,
        w.contacts().len(),
        polytap::num::simd::active().name()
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
