//! Steps a settled 500-particle pile through taps, for profiling (`perf record`).
use polytap::num::Fx;
use polytap::scenes::{paper_column, settle};
use polytap::shape::ShapeKind;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = match args.get(1).map(|s| s.as_str()) {
        Some("disk") => ShapeKind::Disk,
        Some(n) => ShapeKind::Polygon(n.parse().unwrap()),
        None => ShapeKind::Polygon(6),
    };
    let mut w = paper_column::<Fx>(kind, 500, 1, Fx::from_num(15));
    settle(&mut w, 20000).unwrap();
    let t = std::time::Instant::now();
    let mut steps = 0;
    for _ in 0..3 {
        w.tap(Fx::from_num(4));
        let s = settle(&mut w, 20000).unwrap().unwrap();
        steps += s;
    }
    println!(
        "{kind}: {steps} steps, {:.3} ms/step",
        t.elapsed().as_secs_f64() * 1e3 / steps as f64
    );
}
