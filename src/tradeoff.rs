//! `polytap tradeoff`: the measured trade between speed and accuracy.
//!
//! Axes: scalar (`Fx`, `f64`) × time step (× 0.5, × 1, × 2 of the paper's δt) × solver
//! iterations (velocity/position 4/2, 8/3, 20/20, 50/50). Each cell prepares the same pile
//! (same seed, the paper's physics otherwise), measures the energy drift of the pile at rest,
//! then taps it `taps` times at each of a few Γ values. Per cell:
//!
//! - **cost**: milliseconds per step (stepping only, no measurement), steps per tap, ms per tap;
//! - **accuracy** against the reference cell (f64, δt × 0.5, 50/50 — the finest): the error in
//!   mean φ at each Γ in units of the combined standard error, max and mean overlap after the
//!   taps, the energy drift of the resting pile, the fraction of taps that hit the step cap.
//!
//! The first tap at each Γ is discarded as a transient. Trajectories of different cells
//! diverge (the dynamics are chaotic), so φ errors are statistical: an error below ~2 SEM is
//! indistinguishable from the reference with this many taps.
#![allow(clippy::float_arithmetic)]

use crate::measure;
use crate::num::{Fx, Scalar, ScalarKind};
use crate::protocol::tap::tap;
use crate::run::{self, RunError};
use crate::scene::{Scene, ShapeSpec};
use crate::scenes::settle;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What to measure.
#[derive(Clone, Debug)]
pub struct Options {
    pub shape: ShapeSpec,
    pub particles: i64,
    pub gammas: Vec<f64>,
    pub taps: usize,
    pub seed: u64,
    pub dt_factors: Vec<f64>,
    pub iterations: Vec<(u32, u32)>,
    pub scalars: Vec<ScalarKind>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            shape: ShapeSpec::Sides(5),
            particles: 500,
            gammas: vec![2.0, 6.0],
            taps: 9,
            seed: 1,
            dt_factors: vec![0.5, 1.0, 2.0],
            iterations: vec![(4, 2), (8, 3), (20, 20), (50, 50)],
            scalars: vec![ScalarKind::Fixed, ScalarKind::F64],
        }
    }
}

/// One cell of the table.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CellResult {
    pub scalar: String,
    pub dt_factor: f64,
    pub velocity_iterations: u32,
    pub position_iterations: u32,
    pub ms_per_step: f64,
    pub steps_per_tap: f64,
    pub ms_per_tap: f64,
    pub taps: usize,
    pub capped: usize,
    /// Per Γ: (Γ, mean φ, SEM) over the taps after the first.
    pub phi: Vec<(f64, f64, f64)>,
    /// max over Γ of |φ − φ_ref| / √(SEM² + SEM_ref²), filled in against the reference.
    pub phi_error_sem: f64,
    /// max over Γ of |φ − φ_ref|.
    pub phi_error_abs: f64,
    pub overlap_mean: f64,
    pub overlap_max: f64,
    /// (E(end) − E(start)) / (M g r) over 10 time units of the resting pile.
    pub energy_drift: f64,
    pub settle_steps: usize,
}

fn scene_for(
    o: &Options,
    scalar: ScalarKind,
    dt_factor: f64,
    (vi, pi): (u32, u32),
) -> Result<Scene, RunError> {
    let mut s = Scene::preset("quick").map_err(|e| RunError::Input(e.to_string()))?;
    s.particles.shape = o.shape.clone();
    s.particles.count = o.particles;
    s.preparation.seed = o.seed;
    s.scalar = scalar.name().into();
    s.solver.dt *= dt_factor;
    s.solver.velocity_iterations = vi as i64;
    s.solver.position_iterations = pi as i64;
    // Bounds for the largest Γ measured.
    s.protocol.ramp = None;
    s.protocol.levels = Some(o.gammas.clone());
    s.validate().map_err(|e| RunError::Input(e.to_string()))?;
    Ok(s)
}

fn run_cell<S: Scalar>(
    scene: &Scene,
    o: &Options,
    dt_factor: f64,
    iters: (u32, u32),
) -> Result<CellResult, RunError> {
    let (mut w, _) = run::build_world::<S>(scene)?;
    let fail = |e: crate::world::StepError| RunError::Failed(e.to_string());
    let settle_steps = settle(&mut w, scene.preparation.settle_step_cap as usize)
        .map_err(fail)?
        .unwrap_or(scene.preparation.settle_step_cap as usize);
    // Energy drift of the pile at rest over 10 time units.
    let mass: f64 = w.masses().map(|m| m.to_f64()).sum();
    let g = w.config().gravity.y.to_f64().abs().max(1e-12);
    let r = scene.particles.radius;
    let e0 = measure::kinetic_energy(&w) + measure::potential_energy(&w);
    let hold = (10.0 / scene.solver.dt).ceil() as usize;
    for _ in 0..hold {
        w.step().map_err(fail)?;
    }
    let e1 = measure::kinetic_energy(&w) + measure::potential_energy(&w);
    let cap = scene.protocol.step_cap as u64;
    let (mut stepping, mut steps, mut taps, mut capped) = (0.0f64, 0u64, 0usize, 0usize);
    let (mut ov_sum, mut ov_n, mut ov_max) = (0.0, 0usize, 0.0f64);
    let mut phi = Vec::new();
    for &gamma in &o.gammas {
        let mut values = Vec::new();
        for k in 0..o.taps {
            let t = Instant::now();
            let out =
                tap(&mut w, S::from_f64(Fx::from_f64(gamma).to_f64()), cap, None).map_err(fail)?;
            stepping += t.elapsed().as_secs_f64();
            steps += out.steps;
            taps += 1;
            capped += usize::from(!out.settled);
            let pen = measure::penetration(&w);
            ov_sum += pen.mean * pen.points as f64;
            ov_n += pen.points;
            ov_max = ov_max.max(pen.max);
            if k > 0 && out.settled {
                values.push(measure::packing_fraction(&w).phi);
            }
        }
        let st = measure::stats(&values);
        phi.push((gamma, st.mean, st.sem));
    }
    Ok(CellResult {
        scalar: S::NAME.into(),
        dt_factor,
        velocity_iterations: iters.0,
        position_iterations: iters.1,
        ms_per_step: 1e3 * stepping / steps.max(1) as f64,
        steps_per_tap: steps as f64 / taps.max(1) as f64,
        ms_per_tap: 1e3 * stepping / taps.max(1) as f64,
        taps,
        capped,
        phi,
        phi_error_sem: 0.0,
        phi_error_abs: 0.0,
        overlap_mean: if ov_n > 0 { ov_sum / ov_n as f64 } else { 0.0 },
        overlap_max: ov_max,
        energy_drift: (e1 - e0) / (mass * g * r),
        settle_steps,
    })
}

/// Run every cell (printing a line per cell unless `quiet`) and compare with the reference.
pub fn run_grid(o: &Options, quiet: bool) -> Result<Vec<CellResult>, RunError> {
    let mut cells = Vec::new();
    for &scalar in &o.scalars {
        for &dt in &o.dt_factors {
            for &it in &o.iterations {
                let scene = scene_for(o, scalar, dt, it)?;
                let t = Instant::now();
                let r = match scalar {
                    ScalarKind::Fixed => run_cell::<Fx>(&scene, o, dt, it),
                    ScalarKind::F64 => run_cell::<f64>(&scene, o, dt, it),
                };
                let r = match r {
                    Ok(r) => r,
                    // An unstable cell is a result, not a crash: record it as failed.
                    Err(RunError::Failed(m)) => {
                        if !quiet {
                            eprintln!(
                                "{} δt×{dt} {}/{}: unstable — {m}",
                                scalar.name(),
                                it.0,
                                it.1
                            );
                        }
                        continue;
                    }
                    Err(e) => return Err(e),
                };
                if !quiet {
                    eprintln!(
                        "{:>5} δt×{:<4} {:>2}/{:<2}: {:.3} ms/step, {:.0} steps/tap, {:.0} ms/tap, overlap max {:.4} [{:.0} s]",
                        r.scalar,
                        dt,
                        it.0,
                        it.1,
                        r.ms_per_step,
                        r.steps_per_tap,
                        r.ms_per_tap,
                        r.overlap_max,
                        t.elapsed().as_secs_f64()
                    );
                }
                cells.push(r);
            }
        }
    }
    // The reference: the finest cell available (f64 preferred, smallest δt, most iterations).
    let reference = cells
        .iter()
        .max_by(|a, b| {
            let key = |c: &CellResult| {
                (
                    c.scalar == "f64",
                    -c.dt_factor,
                    c.velocity_iterations + c.position_iterations,
                )
            };
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(ka.2.cmp(&kb.2))
        })
        .cloned();
    if let Some(re) = reference {
        for c in &mut cells {
            let (mut zmax, mut dmax) = (0.0f64, 0.0f64);
            for (p, q) in c.phi.iter().zip(&re.phi) {
                let d = (p.1 - q.1).abs();
                let e = (p.2 * p.2 + q.2 * q.2).sqrt();
                dmax = dmax.max(d);
                zmax = zmax.max(if e > 0.0 { d / e } else { 0.0 });
            }
            c.phi_error_sem = zmax;
            c.phi_error_abs = dmax;
        }
    }
    Ok(cells)
}

pub fn to_csv(cells: &[CellResult]) -> String {
    let mut s = String::from(
        "scalar,dt_factor,velocity_iterations,position_iterations,ms_per_step,steps_per_tap,ms_per_tap,taps,capped,phi_error_sem,phi_error_abs,overlap_mean,overlap_max,energy_drift,phi_by_gamma\n",
    );
    for c in cells {
        let phis: Vec<String> = c
            .phi
            .iter()
            .map(|(g, m, e)| format!("{g}:{m:.5}±{e:.5}"))
            .collect();
        let _ = writeln!(
            s,
            "{},{},{},{},{:.4},{:.1},{:.1},{},{},{:.2},{:.5},{:.5},{:.5},{:.3e},{}",
            c.scalar,
            c.dt_factor,
            c.velocity_iterations,
            c.position_iterations,
            c.ms_per_step,
            c.steps_per_tap,
            c.ms_per_tap,
            c.taps,
            c.capped,
            c.phi_error_sem,
            c.phi_error_abs,
            c.overlap_mean,
            c.overlap_max,
            c.energy_drift,
            phis.join(" ")
        );
    }
    s
}

pub fn to_markdown(cells: &[CellResult], o: &Options) -> String {
    let mut s = format!(
        "Shape {}, {} particles, taps at Γ = {:?} ({} each, the first discarded). Reference: the finest cell (f64, smallest δt, most iterations). φ error = max over Γ of |φ − φ_ref| in combined SEMs (plain std/√n, not corrected for correlation between taps) and absolute. Energy drift: ΔE/(M g r) of the resting pile over 10 time units.\n\n",
        o.shape.label(),
        o.particles,
        o.gammas,
        o.taps
    );
    s.push_str("| scalar | δt × | iterations v/p | ms/step | steps/tap | ms/tap | φ error (SEM) | φ error (abs) | overlap mean | overlap max | energy drift | capped taps |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for c in cells {
        let _ = writeln!(
            s,
            "| {} | {} | {}/{} | {:.3} | {:.0} | {:.0} | {:.2} | {:.4} | {:.4} | {:.4} | {:+.2e} | {}/{} |",
            c.scalar,
            c.dt_factor,
            c.velocity_iterations,
            c.position_iterations,
            c.ms_per_step,
            c.steps_per_tap,
            c.ms_per_tap,
            c.phi_error_sem,
            c.phi_error_abs,
            c.overlap_mean,
            c.overlap_max,
            c.energy_drift,
            c.capped,
            c.taps
        );
    }
    s
}

/// The Pareto plot: cost (ms per tap) vs φ error, one point per cell.
pub fn plot(cells: &[CellResult], stem: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    crate::report::register_font();
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, plotters::coord::Shift>,
        cells: &[CellResult],
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let xmax = cells.iter().map(|c| c.ms_per_tap).fold(1.0, f64::max) * 1.3;
        let xmin = cells
            .iter()
            .map(|c| c.ms_per_tap)
            .fold(f64::MAX, f64::min)
            .max(1e-3)
            * 0.7;
        let ymax = cells.iter().map(|c| c.phi_error_sem).fold(1.0, f64::max) * 1.15 + 0.2;
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Speed/accuracy trade: cost per tap vs error in mean φ",
                ("sans-serif", 26),
            )
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d((xmin..xmax).log_scale(), 0.0..ymax)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("cost: ms of CPU per tap (log scale)")
            .y_desc("error in mean φ vs reference (combined SEMs)")
            .label_style(("sans-serif", 18))
            .draw()
            .map_err(e)?;
        for (name, colour) in [("fixed", RGBColor(200, 0, 0)), ("f64", RGBColor(0, 0, 200))] {
            let pts: Vec<&CellResult> = cells.iter().filter(|c| c.scalar == name).collect();
            chart
                .draw_series(
                    pts.iter()
                        .map(|c| Circle::new((c.ms_per_tap, c.phi_error_sem), 6, colour.filled())),
                )
                .map_err(e)?
                .label(if name == "fixed" {
                    "Fx (Q32.32)"
                } else {
                    "f64"
                })
                .legend(move |(x, y)| Circle::new((x + 10, y), 6, colour.filled()));
            for c in pts {
                let label = format!(
                    "δt×{} {}/{}",
                    c.dt_factor, c.velocity_iterations, c.position_iterations
                );
                // Offset in pixels so the label does not start under its marker.
                let at = EmptyElement::at((c.ms_per_tap, c.phi_error_sem))
                    + Text::new(
                        label,
                        (9, -6),
                        ("sans-serif", 14).into_font().color(&colour),
                    );
                chart.draw_series(std::iter::once(at)).map_err(e)?;
            }
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(xmin, 2.0), (xmax, 2.0)],
                8,
                6,
                BLACK.stroke_width(1),
            ))
            .map_err(e)?
            .label("2 SEM")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .draw()
            .map_err(e)?;
        Ok(())
    }
    let svg = stem.with_extension("svg");
    {
        let root = SVGBackend::new(&svg, (1300, 900)).into_drawing_area();
        draw(&root, cells)?;
        root.present().map_err(|e| e.to_string())?;
    }
    let png = stem.with_extension("png");
    let root = BitMapBackend::new(&png, (1300, 900)).into_drawing_area();
    draw(&root, cells)?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// Redraw tradeoff.md, tradeoff.csv and the Pareto plot from an existing tradeoff.json.
pub fn replot(dir: &Path) -> Result<usize, RunError> {
    let p = dir.join("tradeoff.json");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| RunError::Input(format!("cannot read {}: {e}", p.display())))?;
    let cells: Vec<CellResult> = serde_json::from_str(&text)
        .map_err(|e| RunError::Input(format!("{}: {e}", p.display())))?;
    let o = Options::default();
    let w = |name: &str, text: String| {
        std::fs::write(dir.join(name), text)
            .map_err(|e| RunError::Failed(format!("cannot write {name}: {e}")))
    };
    w("tradeoff.csv", to_csv(&cells))?;
    w("tradeoff.md", to_markdown(&cells, &o))?;
    plot(&cells, &dir.join("pareto")).map_err(RunError::Failed)?;
    Ok(cells.len())
}

/// Run the grid and write tradeoff.csv, tradeoff.md, tradeoff.json and the Pareto plot.
pub fn write(o: &Options, out: &Path, quiet: bool) -> Result<Vec<CellResult>, RunError> {
    let cells = run_grid(o, quiet)?;
    std::fs::create_dir_all(out)
        .map_err(|e| RunError::Failed(format!("cannot create {}: {e}", out.display())))?;
    let w = |name: &str, text: String| {
        std::fs::write(out.join(name), text)
            .map_err(|e| RunError::Failed(format!("cannot write {name}: {e}")))
    };
    w("tradeoff.csv", to_csv(&cells))?;
    w("tradeoff.md", to_markdown(&cells, o))?;
    w(
        "tradeoff.json",
        serde_json::to_string_pretty(&cells).expect("serialises") + "\n",
    )?;
    plot(&cells, &out.join("pareto")).map_err(RunError::Failed)?;
    Ok(cells)
}
