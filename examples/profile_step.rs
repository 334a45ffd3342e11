//! Steps a settled 500-particle pile through three taps at Γ = 4, for profiling:
//! `perf record -g target/release/examples/profile_step 6` (sides, or "disk"; "f64" second).
use polytap::num::Scalar;
use polytap::scenes::{paper_column, settle};
use polytap::shape::ShapeKind;

fn go<S: Scalar>(kind: ShapeKind) {
    let mut w = paper_column::<S>(kind, 500, 1, S::from_int(15));
    settle(&mut w, 20000).unwrap();
    let t = std::time::Instant::now();
    let mut steps = 0;
    for _ in 0..3 {
        steps += polytap::protocol::tap::tap(&mut w, S::from_int(4), 20_000, None)
            .unwrap()
            .steps;
    }
    println!(
        "{kind} {}: {steps} steps, {:.3} ms/step",
        S::NAME,
        t.elapsed().as_secs_f64() * 1e3 / steps as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = match args.get(1).map(|s| s.as_str()) {
        Some("disk") => ShapeKind::Disk,
        Some(n) => ShapeKind::Polygon(n.parse().unwrap()),
        None => ShapeKind::Polygon(6),
    };
    if args.get(2).map(|s| s.as_str()) == Some("f64") {
        go::<f64>(kind)
    } else {
        go::<polytap::num::Fx>(kind)
    }
}
