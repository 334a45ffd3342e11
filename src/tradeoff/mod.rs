//! `polytap tradeoff`: the measured trade between speed and accuracy, as an ensemble.
//!
//! A **cell** is one setting: scalar (`Fx`, `f64`) × solver (Box2D 2.x with velocity/position
//! iterations, or the soft step with sub-steps) × time step (a factor of the paper's δt); the
//! rest is the `paper` preset's physics. Every cell runs the same **ensemble**: K piles
//! (placement seeds `seed`, `seed + 1`, …), each deposited and settled, then tapped `taps`
//! times at each Γ in turn (high to low), the first `discard` taps at each Γ left out. A
//! **unit** of work is one cell × one pile; units are independent, run on `--jobs` workers and
//! are written one file each as they finish, so an interrupted trade-off resumes where it
//! stopped (a kill costs at most the units in progress) and its results do not depend on the
//! number of workers (only the CPU times do).
//!
//! Per cell (`CellResult`): ensemble-mean φ and φ_area at each Γ with 95 % intervals over piles
//! (`stats`: piles are independent, taps within one are not), the difference to the
//! reference cell paired by pile, Δφ (the fluctuation over taps), overlaps, the energy drift
//! of a resting pile held awake, steps and CPU milliseconds per tap, capped taps, and the
//! closed-form probes (`closed_form`). The **reference** is the finest cell of the design
//! (f64, Box2D 2.x, the smallest δt, the most iterations). A cell is **within the paper
//! setting's error** (the speed issue's "equal accuracy") when at no Γ it is significantly
//! further from the reference than the paper setting (Box2D 2.x, `Fx`, δt × 1, 20/20): the
//! 95 % interval of |φ − φ_ref| − |φ_paper − φ_ref|, paired by pile, does not lie wholly
//! above 0; and every pile finished with no capped tap. Contrasts (one setting changed at a
//! time) say which part of an error comes from which change. Output (`table`): tradeoff.md, tradeoff.csv, tradeoff.json and
//! the Pareto plot.
#![allow(clippy::float_arithmetic)]

pub mod fidelity;
pub mod stats;
pub mod table;

use crate::closed_form::{self, Probes};
use crate::estimate::thread_cpu_ms;
use crate::measure;
use crate::num::{Fx, Scalar};
use crate::protocol::schedule::Schedule;
use crate::protocol::session::{SessionError, Settling, TapEnd};
use crate::rundir::{self, RunError};
use crate::scene::{SOLVER_KINDS, Scene, ShapeSpec, ValidScene};
use serde::{Deserialize, Serialize};
use stats::Interval;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Largest ensemble a design may ask for (beyond these, a typo, not an experiment).
pub const MAX_PILES: usize = 1000;
pub const MAX_TAPS: usize = 10_000;
pub const MAX_GAMMAS: usize = 100;

/// What the trade-off's results depend on besides the design: the engine that computed them.
pub fn engine_id() -> String {
    format!(
        "polytap {}, commit {}",
        rundir::polytap_version(),
        env!("POLYTAP_GIT_COMMIT")
    )
}

/// design.json: the design and the engine that computes its units. A resumed trade-off must
/// match both (units of another engine would be silently mixed in).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Stamp {
    engine: String,
    design: Design,
}

/// A cell's closed-form probes, or why they could not be measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeResult {
    pub probes: Option<Probes>,
    pub failed: Option<String>,
}

/// One setting of the trade.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// "fixed" or "f64".
    pub scalar: String,
    /// "box2d_2x" or "soft_step".
    pub solver: String,
    /// Factor of the paper's δt.
    pub dt_factor: f64,
    /// Box2D 2.x: velocity and position iterations (the soft step: 0).
    pub velocity_iterations: u32,
    pub position_iterations: u32,
    /// Soft step: sub-steps per step (Box2D 2.x: 0).
    pub substeps: u32,
}

impl Cell {
    pub fn box2d(scalar: &str, dt_factor: f64, v: u32, p: u32) -> Cell {
        Cell {
            scalar: scalar.into(),
            solver: SOLVER_KINDS[0].into(),
            dt_factor,
            velocity_iterations: v,
            position_iterations: p,
            substeps: 0,
        }
    }

    pub fn soft(scalar: &str, dt_factor: f64, substeps: u32) -> Cell {
        Cell {
            scalar: scalar.into(),
            solver: SOLVER_KINDS[1].into(),
            dt_factor,
            velocity_iterations: 0,
            position_iterations: 0,
            substeps,
        }
    }

    pub fn is_soft(&self) -> bool {
        self.solver == SOLVER_KINDS[1]
    }

    /// The paper's setting: Box2D 2.x in `Fx` at δt × 1, 20/20.
    pub fn is_paper(&self) -> bool {
        *self == Cell::box2d("fixed", 1.0, 20, 20)
    }

    /// File-name-safe identifier, e.g. `fixed-2x-dt1-20-20`, `f64-soft-dt0.5-s4`.
    pub fn id(&self) -> String {
        if self.is_soft() {
            format!(
                "{}-soft-dt{}-s{}",
                self.scalar, self.dt_factor, self.substeps
            )
        } else {
            format!(
                "{}-2x-dt{}-{}-{}",
                self.scalar, self.dt_factor, self.velocity_iterations, self.position_iterations
            )
        }
    }

    /// The solver's knob as a table shows it: "20/20" or "4 sub".
    pub fn knob(&self) -> String {
        if self.is_soft() {
            format!("{} sub", self.substeps)
        } else {
            format!("{}/{}", self.velocity_iterations, self.position_iterations)
        }
    }

    pub fn solver_label(&self) -> &'static str {
        if self.is_soft() { "soft step" } else { "2.x" }
    }

    pub fn scalar_label(&self) -> &'static str {
        if self.scalar == "fixed" { "Fx" } else { "f64" }
    }

    /// Human label, e.g. "Fx 2.x δt×1 20/20".
    pub fn label(&self) -> String {
        format!(
            "{} {} δt×{} {}",
            self.scalar_label(),
            self.solver_label(),
            self.dt_factor,
            self.knob()
        )
    }
}

/// The whole experiment: the ensemble every cell runs, and the cells. Written to
/// `design.json`; a resumed trade-off must have the same design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    pub shape: ShapeSpec,
    pub particles: i64,
    /// K: independent piles per cell (seeds `seed .. seed + K`).
    pub piles: usize,
    pub seed: u64,
    /// The Γ values, in the order each pile is tapped.
    pub gammas: Vec<f64>,
    /// Taps per Γ per pile.
    pub taps: usize,
    /// The first taps at each Γ, left out of the statistics (the transient from the last Γ).
    pub discard: usize,
    pub cells: Vec<Cell>,
    /// The steady-state part: some of the cells again, on a protocol long enough to reach the
    /// steady state at each Γ (many taps per Γ, the transient discarded), from the same
    /// placement seeds; its own K, Γ values, taps and discard. `None`: first taps only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady: Option<Box<Design>>,
}

impl Design {
    /// The default trade: 500 pentagons, K = 12 piles × 4 taps at Γ = 8, 4, 2 (the first at
    /// each discarded); Box2D 2.x at δt × 0.5, 1, 2 with 4/2, 8/3, 20/20 in both scalars, the
    /// soft step at δt × 1, 2 with 2 and 4 sub-steps in both, and the reference (f64, δt ×
    /// 0.5, 50/50).
    pub fn standard() -> Design {
        let mut cells = Vec::new();
        for scalar in ["fixed", "f64"] {
            for dt in [0.5, 1.0, 2.0] {
                for (v, p) in [(4, 2), (8, 3), (20, 20)] {
                    cells.push(Cell::box2d(scalar, dt, v, p));
                }
            }
            for dt in [1.0, 2.0] {
                for s in [2, 4] {
                    cells.push(Cell::soft(scalar, dt, s));
                }
            }
        }
        cells.push(Cell::box2d("f64", 0.5, 50, 50));
        Design {
            shape: ShapeSpec::Sides(5),
            particles: 500,
            piles: 12,
            seed: 1,
            gammas: vec![8.0, 4.0, 2.0],
            taps: 4,
            discard: 1,
            cells,
            steady: Some(Box::new(Design::standard_steady())),
        }
    }

    /// The standard design's steady-state part: the two surveys' settings (Box2D 2.x 20/20 and
    /// the soft step with 4 sub-steps, both at δt × 1, in both scalars) and the reference, on
    /// K = 12 piles (the same placement seeds) × 30 taps at each of Γ = 12, 8, 4, 2, the first
    /// 10 discarded. Sized from the correlation time: the survey's pentagons (its levels.csv
    /// τ = n (SEM_corrected / std)² / 2, backed out of docs/figures/survey*/fig1.csv and
    /// fig6.csv, both branches) have τ ≤ 1.3 taps at Γ ≥ 5 and 0.6–3.5 at Γ = 2–4, and φ
    /// settles into a new level within about 10 taps (peers/FIDELITY.md, "How many taps"); 10
    /// discarded taps are ≥ 2.9 τ, and 20 kept ones ≥ 5.7 τ. Its taps took 1.16 CPU-hours in
    /// the committed run (docs/tradeoff.md), the first-tap part's 0.46.
    pub fn standard_steady() -> Design {
        Design {
            shape: ShapeSpec::Sides(5),
            particles: 500,
            piles: 12,
            seed: 1,
            gammas: vec![12.0, 8.0, 4.0, 2.0],
            taps: 30,
            discard: 10,
            cells: vec![
                Cell::box2d("fixed", 1.0, 20, 20),
                Cell::box2d("f64", 1.0, 20, 20),
                Cell::soft("fixed", 1.0, 4),
                Cell::soft("f64", 1.0, 4),
                Cell::box2d("f64", 0.5, 50, 50),
            ],
            steady: None,
        }
    }

    /// A few minutes: 500 pentagons, K = 8 × 3 taps at Γ = 8, 4, 2; the paper setting, the
    /// cheapest 2.x setting, the soft step at its defaults, and the reference.
    pub fn quick() -> Design {
        Design {
            shape: ShapeSpec::Sides(5),
            particles: 500,
            piles: 8,
            seed: 1,
            gammas: vec![8.0, 4.0, 2.0],
            taps: 3,
            discard: 1,
            cells: vec![
                Cell::box2d("fixed", 1.0, 20, 20),
                Cell::box2d("fixed", 2.0, 8, 3),
                Cell::soft("fixed", 1.0, 4),
                Cell::soft("f64", 1.0, 4),
                Cell::box2d("f64", 0.5, 50, 50),
            ],
            // The steady-state column in small: 4 piles × 10 taps at Γ = 8, 4, the first 4
            // discarded (a demonstration of the column, too short to decide anything).
            steady: Some(Box::new(Design {
                shape: ShapeSpec::Sides(5),
                particles: 500,
                piles: 4,
                seed: 1,
                gammas: vec![8.0, 4.0],
                taps: 10,
                discard: 4,
                cells: vec![
                    Cell::box2d("fixed", 1.0, 20, 20),
                    Cell::soft("fixed", 1.0, 4),
                    Cell::box2d("f64", 0.5, 50, 50),
                ],
                steady: None,
            })),
        }
    }

    /// The finest cell: f64 preferred, Box2D 2.x, the smallest δt, the most iterations.
    pub fn reference(&self) -> usize {
        let key = |c: &Cell| {
            (
                c.scalar == "f64",
                !c.is_soft(),
                -c.dt_factor,
                c.velocity_iterations + c.position_iterations + c.substeps,
            )
        };
        (0..self.cells.len())
            .max_by(|&a, &b| {
                let (ka, kb) = (key(&self.cells[a]), key(&self.cells[b]));
                ka.0.cmp(&kb.0)
                    .then(ka.1.cmp(&kb.1))
                    .then(ka.2.total_cmp(&kb.2))
                    .then(ka.3.cmp(&kb.3))
            })
            .unwrap_or(0)
    }

    /// Check what a run relies on; the error names the problem and what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        if !(2..=MAX_PILES).contains(&self.piles) {
            return Err(format!(
                "piles = {}: allowed 2 to {MAX_PILES} (the intervals are over piles)",
                self.piles
            ));
        }
        if self.taps > MAX_TAPS {
            return Err(format!(
                "taps = {}: allowed 1 to {MAX_TAPS} per Γ",
                self.taps
            ));
        }
        if self.taps <= self.discard {
            return Err(format!(
                "taps = {} with discard = {}: at least one tap per Γ must be measured",
                self.taps, self.discard
            ));
        }
        if self.gammas.is_empty() || self.gammas.len() > MAX_GAMMAS {
            return Err(format!(
                "{} Γ values: allowed 1 to {MAX_GAMMAS}",
                self.gammas.len()
            ));
        }
        if self.cells.is_empty() {
            return Err("no cells".into());
        }
        // What every cell shares (pile, Γ values) is checked once, under the paper's setting,
        // so that its error names the value and not the first cell.
        self.scene(&Cell::box2d("fixed", 1.0, 20, 20), 0)?;
        for (i, c) in self.cells.iter().enumerate() {
            if self.cells[..i].contains(c) {
                return Err(format!("cell {} appears twice", c.label()));
            }
            self.scene(c, 0)
                .map_err(|e| format!("cell {}: {e}", c.label()))?;
        }
        if let Some(st) = &self.steady {
            self.validate_steady(st)?;
        }
        Ok(())
    }

    /// The steady-state part: the same piles (shape, particles, seeds), a subset of the cells
    /// that holds the reference (errors are against the same cell), its own protocol valid.
    fn validate_steady(&self, st: &Design) -> Result<(), String> {
        if st.steady.is_some() {
            return Err("steady state: a steady-state part cannot have its own".into());
        }
        if st.shape != self.shape || st.particles != self.particles || st.seed != self.seed {
            return Err(
                "steady state: the piles must be the first-tap part's (shape, particles, seed)"
                    .into(),
            );
        }
        if let Some(c) = st.cells.iter().find(|c| !self.cells.contains(c)) {
            return Err(format!(
                "steady state: cell {} is not in the design's cells",
                c.label()
            ));
        }
        let reference = &self.cells[self.reference()];
        if st.cells.get(st.reference()) != Some(reference) {
            return Err(format!(
                "steady state: the cells must include the reference, {}",
                reference.label()
            ));
        }
        st.validate().map_err(|e| format!("steady state: {e}"))
    }

    /// The scene of `cell`'s pile `k`: the `paper` preset with this design's pile, Γ values and
    /// the cell's settings (the soft step with Box2D v3's speculative distance, 0.02, as
    /// contact margin, as `estimate` uses it).
    pub fn scene(&self, cell: &Cell, k: usize) -> Result<ValidScene, String> {
        let mut s = Scene::preset("paper")
            .map_err(|e| e.to_string())?
            .into_scene();
        s.particles.shape = self.shape;
        s.particles.count = self.particles;
        s.preparation.seed = self.seed + k as u64;
        s.scalar = crate::num::ScalarKind::parse(&cell.scalar).ok_or_else(|| {
            format!(
                "{}: scalar {:?} (allowed: {})",
                cell.label(),
                cell.scalar,
                crate::num::SCALAR_NAMES
            )
        })?;
        s.solver.dt *= cell.dt_factor;
        s.solver.kind = crate::config::SolverKind::parse(&cell.solver).ok_or_else(|| {
            format!(
                "{}: solver {:?} (allowed: {})",
                cell.label(),
                cell.solver,
                crate::config::SOLVER_KINDS_ALLOWED
            )
        })?;
        if cell.is_soft() {
            s.solver.substeps = Some(i64::from(cell.substeps));
            s.solver.contact_margin = s.solver.contact_margin.max(0.02);
        } else {
            s.solver.velocity_iterations = i64::from(cell.velocity_iterations);
            s.solver.position_iterations = i64::from(cell.position_iterations);
        }
        s.protocol.ramp = None;
        s.protocol.levels = Some(self.gammas.clone());
        s.protocol.taps_per_level = self.taps as i64;
        s.protocol.average_last = (self.taps - self.discard) as i64;
        s.check().map_err(|e| e.to_string())
    }
}

/// What one pile of one cell measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitResult {
    pub cell: String,
    pub pile: usize,
    pub settle_steps: u64,
    /// Per Γ (design order): φ of each measured tap that settled.
    pub phi: Vec<Vec<f64>>,
    pub phi_area: Vec<Vec<f64>>,
    /// Per Γ: every tap in order, the discarded and any capped ones included (the transient
    /// into each Γ and the correlation time can be read from it).
    #[serde(default)]
    pub per_tap: Vec<GammaTaps>,
    pub taps: usize,
    pub steps: u64,
    /// Thread CPU time of the taps' stepping.
    pub tap_ms: f64,
    pub capped: usize,
    pub overlap_sum: f64,
    pub overlap_points: usize,
    pub overlap_max: f64,
    /// Pile 0 only: (E(end) − E(start)) / (M g r) of the settled pile held awake for 10 time
    /// units (a copy of it, with sleeping off).
    pub energy_drift: Option<f64>,
    /// Why this pile ended early (a step error, or a deposit that never came to rest), if it
    /// did.
    pub failed: Option<String>,
}

/// One pile's taps at one Γ, in order: φ, steps, CPU ms and the mean and largest overlap (in
/// r) after each tap, and whether it came to rest before the step cap.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GammaTaps {
    pub phi: Vec<f64>,
    pub steps: Vec<u64>,
    pub ms: Vec<f64>,
    pub overlap_mean: Vec<f64>,
    pub overlap_max: Vec<f64>,
    pub settled: Vec<bool>,
}

fn run_unit<S: Scalar>(design: &Design, cell: &Cell, pile: usize) -> Result<UnitResult, String> {
    let scene = design.scene(cell, pile)?;
    // The design's Γ values in order, `taps` taps each, the first `discard` not measured:
    // the same session as a run, on the design's schedule.
    let gammas: Vec<Fx> = design.gammas.iter().map(|&g| Fx::from_f64(g)).collect();
    let schedule = Schedule {
        levels: Schedule::explicit(&gammas),
        taps_per_level: design.taps as u64,
        average_last: (design.taps - design.discard.min(design.taps)) as u64,
    };
    let mut session = scene
        .session::<S>()
        .map_err(|e| e.to_string())?
        .with_schedule(schedule);
    let mut u = UnitResult {
        cell: cell.id(),
        pile,
        settle_steps: 0,
        phi: vec![Vec::new(); design.gammas.len()],
        phi_area: vec![Vec::new(); design.gammas.len()],
        per_tap: vec![GammaTaps::default(); design.gammas.len()],
        taps: 0,
        steps: 0,
        tap_ms: 0.0,
        capped: 0,
        overlap_sum: 0.0,
        overlap_points: 0,
        overlap_max: 0.0,
        energy_drift: None,
        failed: None,
    };
    let cap = scene.preparation.settle_step_cap;
    match session.settle(None) {
        Ok(Settling::Done(p)) if p.settled => u.settle_steps = p.steps,
        Ok(_) => {
            u.failed = Some(format!("the deposit did not come to rest in {cap} steps"));
            return Ok(u);
        }
        Err(SessionError::Step { error, .. }) => {
            u.failed = Some(format!("while settling: {error}"));
            return Ok(u);
        }
        Err(e) => return Err(e.to_string()),
    }
    if pile == 0 {
        u.energy_drift = energy_drift(session.world(), &scene);
    }
    loop {
        let t = thread_cpu_ms();
        let out = session.tap(None);
        let ms = thread_cpu_ms() - t;
        u.tap_ms += ms;
        let rec = match out {
            Ok(TapEnd::Tap(r)) => r,
            Ok(TapEnd::Finished | TapEnd::Interrupted { .. }) => break,
            Err(SessionError::Step { error, .. }) => {
                let gamma = design.gammas[session.schedule().locate(session.taps_done() + 1).0];
                u.failed = Some(format!("tap at Γ = {gamma}: {error}"));
                return Ok(u);
            }
            Err(e) => return Err(e.to_string()),
        };
        u.steps += rec.steps;
        u.taps += 1;
        u.capped += usize::from(!rec.settled);
        let pen = measure::penetration(session.world());
        u.overlap_sum += pen.mean * pen.points as f64;
        u.overlap_points += pen.points;
        u.overlap_max = u.overlap_max.max(pen.max);
        let g = &mut u.per_tap[rec.level];
        g.phi.push(rec.packing.phi);
        g.steps.push(rec.steps);
        g.ms.push(ms);
        g.overlap_mean.push(pen.mean);
        g.overlap_max.push(pen.max);
        g.settled.push(rec.settled);
        if rec.averaged && rec.settled {
            u.phi[rec.level].push(rec.packing.phi);
            u.phi_area[rec.level].push(rec.packing.phi_area);
        }
    }
    Ok(u)
}

/// (E(end) − E(start)) / (M g r) of a copy of the settled pile `w` held awake (sleeping off)
/// for 10 time units; `None` if a step fails.
fn energy_drift<S: Scalar>(w: &crate::world::World<S>, scene: &ValidScene) -> Option<f64> {
    let mut awake = w.clone();
    awake.set_sleep(false);
    let mass: f64 = awake.masses().map(|m| m.to_f64()).sum();
    let g = awake.config().gravity.y.to_f64().abs().max(1e-12);
    let energy =
        |w: &crate::world::World<S>| measure::kinetic_energy(w) + measure::potential_energy(w);
    let e0 = energy(&awake);
    let hold = (10.0 / scene.solver.dt).ceil() as usize;
    for _ in 0..hold {
        awake.step().ok()?;
    }
    Some((energy(&awake) - e0) / (mass * g * scene.particles.radius.max(1e-12)))
}

/// The closed-form probes under one cell's settings (a step error is a result: the setting is
/// unstable there).
fn run_probes(design: &Design, cell: &Cell) -> Result<ProbeResult, String> {
    let scene = design.scene(cell, 0)?;
    let r = if cell.scalar == "f64" {
        closed_form::probes(scene.world_config::<f64>())
    } else {
        closed_form::probes(scene.world_config::<Fx>())
    };
    Ok(match r {
        Ok(p) => ProbeResult {
            probes: Some(p),
            failed: None,
        },
        Err(e) => ProbeResult {
            probes: None,
            failed: Some(e.to_string()),
        },
    })
}

/// Serde's value for a missing float (a trade-off of an older version): unknown.
fn nan() -> f64 {
    f64::NAN
}

/// One Γ of a cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GammaResult {
    pub gamma: f64,
    pub phi: Interval,
    pub phi_area: Interval,
    /// φ − φ_ref, paired by pile.
    pub error: Interval,
    pub error_area: Interval,
    /// Δφ: the standard deviation of φ over the measured taps of all piles.
    pub delta_phi: Interval,
    /// |φ − φ_ref| − |φ_paper − φ_ref|, paired by pile (`stats::paired_excess`): positive
    /// when this cell is further from the reference than the paper setting.
    pub excess_over_paper: Interval,
    /// Drift within the measured taps: per pile, the mean φ of the second half of its measured
    /// taps minus that of the first half, interval over piles. Contains 0 when the measured
    /// window has reached its steady state (at this resolution).
    #[serde(default = "Interval::undetermined")]
    pub drift: Interval,
    /// The mean over piles of the integrated autocorrelation time of the measured taps
    /// (`measure::autocorrelation_time`, in taps; uncertain with few taps).
    #[serde(default = "nan", with = "stats::nan_null")]
    pub tau: f64,
}

/// One cell, aggregated over its piles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub cell: Cell,
    pub label: String,
    pub piles: usize,
    /// The first failure among the piles, if any.
    pub failed: Option<String>,
    pub ms_per_tap: Interval,
    pub ms_per_step: f64,
    pub steps_per_tap: f64,
    /// Steps per tap, interval over the piles' own means.
    pub steps_per_tap_ci: Interval,
    pub taps: usize,
    pub capped: usize,
    pub gammas: Vec<GammaResult>,
    /// Mean overlap of all contact points after all taps of all piles, and its interval over
    /// the piles' own means.
    pub overlap_mean: f64,
    pub overlap_mean_ci: Interval,
    /// Largest overlap after any tap of any pile, and the interval of the piles' largest.
    pub overlap_max: f64,
    pub overlap_max_ci: Interval,
    /// Pile 0 only (one measurement, no interval).
    pub energy_drift: Option<f64>,
    /// Mean steps to settle the deposit, over the piles that did.
    pub settle_steps: f64,
    pub probes: Option<Probes>,
    /// Why the probes could not be measured (a step error), if so.
    pub probes_failed: Option<String>,
    pub is_reference: bool,
    pub is_paper: bool,
    /// At no Γ significantly further from the reference than the paper setting (the 95 %
    /// interval of `excess_over_paper` does not lie wholly above 0), every pile finished, no
    /// capped tap; `None` without a paper cell in the design.
    pub within_paper: Option<bool>,
}

/// The difference of two cells' φ at each Γ, paired by pile: one change of setting at a time
/// (δt, scalar, iterations, solver), to say which part of a cell's error comes from which.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contrast {
    /// What changes, e.g. "δt × 1 − δt × 0.5 (Fx, 2.x 20/20)".
    pub what: String,
    pub a: String,
    pub b: String,
    /// Per Γ: (Γ, φ_a − φ_b), paired by pile.
    pub gammas: Vec<(f64, Interval)>,
    /// Per Γ: the same difference unpaired (Welch), to show what the pairing buys.
    #[serde(default)]
    pub unpaired: Vec<(f64, Interval)>,
}

/// The contrasts computed when both cells are in the design: (what, a, b).
pub fn contrast_pairs() -> Vec<(&'static str, Cell, Cell)> {
    vec![
        (
            "δt × 1 − δt × 0.5 (Fx, 2.x 20/20)",
            Cell::box2d("fixed", 1.0, 20, 20),
            Cell::box2d("fixed", 0.5, 20, 20),
        ),
        (
            "δt × 1 − δt × 0.5 (f64, 2.x 20/20)",
            Cell::box2d("f64", 1.0, 20, 20),
            Cell::box2d("f64", 0.5, 20, 20),
        ),
        (
            "δt × 2 − δt × 1 (Fx, 2.x 20/20)",
            Cell::box2d("fixed", 2.0, 20, 20),
            Cell::box2d("fixed", 1.0, 20, 20),
        ),
        (
            "Fx − f64 (2.x δt × 1, 20/20)",
            Cell::box2d("fixed", 1.0, 20, 20),
            Cell::box2d("f64", 1.0, 20, 20),
        ),
        (
            "20/20 − 50/50 iterations (f64, 2.x δt × 0.5)",
            Cell::box2d("f64", 0.5, 20, 20),
            Cell::box2d("f64", 0.5, 50, 50),
        ),
        (
            "8/3 − 20/20 iterations (Fx, 2.x δt × 1)",
            Cell::box2d("fixed", 1.0, 8, 3),
            Cell::box2d("fixed", 1.0, 20, 20),
        ),
        (
            "soft step 4 sub − 2.x 20/20 (Fx, δt × 1)",
            Cell::soft("fixed", 1.0, 4),
            Cell::box2d("fixed", 1.0, 20, 20),
        ),
        (
            "soft step 4 sub − 2.x 20/20 (f64, δt × 1)",
            Cell::soft("f64", 1.0, 4),
            Cell::box2d("f64", 1.0, 20, 20),
        ),
    ]
}

/// The whole trade.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tradeoff {
    pub design: Design,
    pub cells: Vec<CellResult>,
    pub contrasts: Vec<Contrast>,
    /// The steady-state part (`design.steady`), aggregated the same way on its own design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady: Option<Box<Tradeoff>>,
    /// Per steady-state cell, at each Γ both parts measure: steady-state φ minus first-tap φ,
    /// paired by pile (pile k of both parts starts from the same seed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub steady_minus_first: Vec<Contrast>,
}

impl Tradeoff {
    pub fn reference(&self) -> Option<&CellResult> {
        self.cells.iter().find(|c| c.is_reference)
    }
    pub fn paper(&self) -> Option<&CellResult> {
        self.cells.iter().find(|c| c.is_paper)
    }
    /// The cheapest cell (ms per tap) within the paper setting's error, of `solver` if given.
    pub fn cheapest_within_paper(&self, solver: Option<&str>) -> Option<&CellResult> {
        self.cells
            .iter()
            .filter(|c| c.within_paper == Some(true))
            .filter(|c| solver.is_none_or(|s| c.cell.solver == s))
            .min_by(|a, b| a.ms_per_tap.mean.total_cmp(&b.ms_per_tap.mean))
    }
}

/// units.json: everything the tables are computed from — per cell and pile, the φ of every
/// tap at each Γ, steps, CPU time, overlaps and the energy drift (`UnitResult`), and each
/// cell's closed-form probes — with the design and the engine that computed them. `--replot`
/// recomputes every table from it (`aggregate`), so every interval can be recomputed from
/// committed data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PileData {
    pub engine: String,
    pub design: Design,
    /// The first-tap part's units, in design order of cells, then by pile.
    pub units: Vec<UnitResult>,
    /// Per cell (design order), its probes if measured.
    pub probes: Vec<Option<ProbeResult>>,
    /// The steady-state part's units (`design.steady`), in its order of cells, then by pile.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub steady_units: Vec<UnitResult>,
}

/// Aggregate both parts of the per-pile data (any order; missing units are simply absent).
pub fn aggregate(data: &PileData) -> Tradeoff {
    let design = &data.design;
    let mut t = aggregate_part(design, &data.units, &data.probes);
    if let Some(st) = &design.steady {
        let s = aggregate_part(st, &data.steady_units, &[]);
        // Steady-state minus first-tap φ, per cell, at the Γ values both parts have.
        t.steady_minus_first = st
            .cells
            .iter()
            .map(|cell| {
                let (uf, us) = (
                    units_of(&data.units, cell),
                    units_of(&data.steady_units, cell),
                );
                let both: Vec<(f64, usize, usize)> = st
                    .gammas
                    .iter()
                    .enumerate()
                    .filter_map(|(si, &g)| {
                        let fi = design.gammas.iter().position(|&x| x == g)?;
                        Some((g, si, fi))
                    })
                    .collect();
                let diff = |paired: bool| -> Vec<(f64, Interval)> {
                    both.iter()
                        .map(|&(g, si, fi)| {
                            let (a, b) =
                                (by_pile(st, &us, si, false), by_pile(design, &uf, fi, false));
                            let d = if paired {
                                stats::paired_difference(&a, &b)
                            } else {
                                stats::unpaired_difference(&a, &b)
                            };
                            (g, d)
                        })
                        .collect()
                };
                Contrast {
                    what: format!("{}: steady state − first taps", cell.label()),
                    a: cell.label(),
                    b: cell.label(),
                    gammas: diff(true),
                    unpaired: diff(false),
                }
            })
            .collect();
        t.steady = Some(Box::new(s));
    }
    t
}

/// Aggregate one part's units (any order; missing units are simply absent) into cell results.
fn aggregate_part(
    design: &Design,
    units: &[UnitResult],
    probes: &[Option<ProbeResult>],
) -> Tradeoff {
    let r = design.reference();
    let ref_units = units_of(units, &design.cells[r]);
    let mut cells: Vec<CellResult> = design
        .cells
        .iter()
        .enumerate()
        .map(|(ci, cell)| {
            let probe = probes.get(ci).cloned().flatten();
            let mut c = cell_result(design, cell, &units_of(units, cell), &ref_units, probe);
            c.is_reference = ci == r;
            c
        })
        .collect();
    if let Some(p) = design.cells.iter().position(Cell::is_paper) {
        mark_within_paper(design, units, &mut cells, p, &ref_units);
    }
    let contrasts = contrast_pairs()
        .into_iter()
        .filter(|(_, a, b)| design.cells.contains(a) && design.cells.contains(b))
        .map(|(what, a, b)| {
            let (ua, ub) = (units_of(units, &a), units_of(units, &b));
            // Per Γ, the two cells' pile means, once for both differences.
            let (mut gammas, mut unpaired) = (Vec::new(), Vec::new());
            for (gi, &g) in design.gammas.iter().enumerate() {
                let pa = by_pile(design, &ua, gi, false);
                let pb = by_pile(design, &ub, gi, false);
                gammas.push((g, stats::paired_difference(&pa, &pb)));
                unpaired.push((g, stats::unpaired_difference(&pa, &pb)));
            }
            Contrast {
                what: what.into(),
                a: a.label(),
                b: b.label(),
                gammas,
                unpaired,
            }
        })
        .collect();
    Tradeoff {
        design: design.clone(),
        cells,
        contrasts,
        steady: None,
        steady_minus_first: Vec::new(),
    }
}

/// A cell's units, by pile.
fn units_of<'a>(units: &'a [UnitResult], cell: &Cell) -> Vec<&'a UnitResult> {
    let id = cell.id();
    let mut v: Vec<&UnitResult> = units.iter().filter(|u| u.cell == id).collect();
    v.sort_by_key(|u| u.pile);
    v
}

/// Per pile index (0..K), the φ (or φ_area) values at Γ index `gi`, or empty when the pile is
/// missing or failed.
fn by_pile(design: &Design, us: &[&UnitResult], gi: usize, area: bool) -> Vec<Vec<f64>> {
    (0..design.piles)
        .map(|k| {
            us.iter()
                .find(|u| u.pile == k && u.failed.is_none())
                .map(|u| {
                    if area {
                        u.phi_area[gi].clone()
                    } else {
                        u.phi[gi].clone()
                    }
                })
                .unwrap_or_default()
        })
        .collect()
}

/// One cell's results from its units (`within_paper` and `is_reference` are set by the caller).
fn cell_result(
    design: &Design,
    cell: &Cell,
    us: &[&UnitResult],
    ref_units: &[&UnitResult],
    probe: Option<ProbeResult>,
) -> CellResult {
    let failed = us.iter().find_map(|u| u.failed.clone());
    let ok: Vec<&UnitResult> = us.iter().copied().filter(|u| u.failed.is_none()).collect();
    let taps: usize = us.iter().map(|u| u.taps).sum();
    let steps: u64 = us.iter().map(|u| u.steps).sum();
    let ms: f64 = us.iter().map(|u| u.tap_ms).sum();
    let per_pile_ms: Vec<f64> = us
        .iter()
        .filter(|u| u.taps > 0)
        .map(|u| u.tap_ms / u.taps as f64)
        .collect();
    let points: usize = us.iter().map(|u| u.overlap_points).sum();
    let interval = |f: &dyn Fn(&UnitResult) -> Option<f64>| {
        stats::mean_interval(&ok.iter().filter_map(|u| f(u)).collect::<Vec<_>>())
    };
    let gammas = design
        .gammas
        .iter()
        .enumerate()
        .map(|(gi, &gamma)| {
            let (p, pa) = (
                by_pile(design, us, gi, false),
                by_pile(design, us, gi, true),
            );
            let (q, qa) = (
                by_pile(design, ref_units, gi, false),
                by_pile(design, ref_units, gi, true),
            );
            GammaResult {
                gamma,
                phi: stats::ensemble_mean(&p),
                phi_area: stats::ensemble_mean(&pa),
                error: stats::paired_difference(&p, &q),
                error_area: stats::paired_difference(&pa, &qa),
                delta_phi: stats::pooled_std(&p),
                excess_over_paper: Interval::default(),
                drift: stats::half_drift(&p),
                tau: {
                    let t: Vec<f64> = p
                        .iter()
                        .filter(|x| !x.is_empty())
                        .map(|x| measure::autocorrelation_time(x))
                        .collect();
                    t.iter().sum::<f64>() / t.len().max(1) as f64
                },
            }
        })
        .collect();
    let settle: Vec<f64> = ok.iter().map(|u| u.settle_steps as f64).collect();
    CellResult {
        cell: cell.clone(),
        label: cell.label(),
        piles: ok.len(),
        failed,
        ms_per_tap: stats::mean_interval(&per_pile_ms),
        ms_per_step: if steps > 0 { ms / steps as f64 } else { 0.0 },
        steps_per_tap: steps as f64 / taps.max(1) as f64,
        steps_per_tap_ci: interval(&|u| (u.taps > 0).then(|| u.steps as f64 / u.taps as f64)),
        overlap_mean_ci: interval(&|u| {
            (u.overlap_points > 0).then(|| u.overlap_sum / u.overlap_points as f64)
        }),
        overlap_max_ci: interval(&|u| Some(u.overlap_max)),
        taps,
        capped: us.iter().map(|u| u.capped).sum(),
        gammas,
        overlap_mean: if points > 0 {
            us.iter().map(|u| u.overlap_sum).sum::<f64>() / points as f64
        } else {
            0.0
        },
        overlap_max: us.iter().map(|u| u.overlap_max).fold(0.0, f64::max),
        energy_drift: us.iter().find(|u| u.pile == 0).and_then(|u| u.energy_drift),
        settle_steps: settle.iter().sum::<f64>() / settle.len().max(1) as f64,
        probes: probe.clone().and_then(|p| p.probes),
        probes_failed: probe.and_then(|p| p.failed),
        is_reference: false,
        is_paper: cell.is_paper(),
        within_paper: None,
    }
}

/// Equal accuracy: at no Γ significantly further from the reference than the paper setting
/// (cell `p`) — the interval of |e_c| − |e_paper| does not lie wholly above 0 — with every pile
/// done and no tap capped.
fn mark_within_paper(
    design: &Design,
    units: &[UnitResult],
    cells: &mut [CellResult],
    p: usize,
    ref_units: &[&UnitResult],
) {
    let paper_units = units_of(units, &design.cells[p]);
    let paper_err: Vec<f64> = cells[p].gammas.iter().map(|g| g.error.mean).collect();
    for (ci, cell) in design.cells.iter().enumerate() {
        let us = units_of(units, cell);
        let c = &mut cells[ci];
        for (gi, g) in c.gammas.iter_mut().enumerate() {
            g.excess_over_paper = stats::paired_excess(
                &by_pile(design, &us, gi, false),
                &by_pile(design, &paper_units, gi, false),
                &by_pile(design, ref_units, gi, false),
                g.error.mean,
                paper_err[gi],
            );
        }
        let ok = c.failed.is_none()
            && c.capped == 0
            && c.piles == design.piles
            && c.gammas.iter().all(|g| {
                g.error.is_determined()
                    && g.excess_over_paper.is_determined()
                    && g.excess_over_paper.lo() <= 0.0
            });
        c.within_paper = Some(ok);
    }
}

/// How `run` reports progress.
pub struct Progress<'a> {
    pub quiet: bool,
    pub label: &'a str,
    /// Set by Ctrl-C / SIGTERM: take no further unit (those in progress finish and are kept).
    pub stop: Option<&'a AtomicBool>,
}

fn unit_path(out: &Path, cell: &Cell, pile: usize) -> PathBuf {
    out.join("units")
        .join(cell.id())
        .join(format!("pile-{pile}.json"))
}

fn steady_unit_path(out: &Path, cell: &Cell, pile: usize) -> PathBuf {
    out.join("steady")
        .join(cell.id())
        .join(format!("pile-{pile}.json"))
}

fn probe_path(out: &Path, cell: &Cell) -> PathBuf {
    out.join("units").join(cell.id()).join("probes.json")
}

/// Write `text` to `path` atomically through [`crate::outpath`] (a temporary created
/// exclusively beside it, fsync, the target checked again, rename), creating the directory
/// first: a kill leaves either the whole file or none.
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<(), RunError> {
    write_bytes(path, text.as_bytes())
}

/// [`write_atomic`] for bytes.
pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let (dir, name) = match (path.parent(), path.file_name()) {
        (Some(d), Some(n)) => (d, n),
        _ => {
            return Err(RunError::Input(format!(
                "{} is not a file path",
                path.display()
            )));
        }
    };
    let d = crate::outpath::dir_target(
        if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        },
        "--out",
    )?;
    let t = d.file_in(name, "--out")?;
    crate::outpath::create_dirs(&d)?;
    crate::outpath::write_atomic(&t, bytes)
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Option<T>, RunError> {
    match crate::bounded::read_string(path, crate::bounded::Kind::TradeoffJson)? {
        Some(t) => serde_json::from_str(&t).map(Some).map_err(|e| {
            RunError::Input(format!(
                "{} is not a trade-off result of this version ({e}); remove it to recompute it",
                path.display()
            ))
        }),
        None => Ok(None),
    }
}

/// One piece of pending work: a cell's probes, one of its piles, or one of its piles in the
/// steady-state part (the cell's index there).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Work {
    Probes(usize),
    Pile(usize, usize),
    Steady(usize, usize),
}

/// Run every unit not already in `out` on `jobs` workers, then aggregate and write the
/// results (tradeoff.json, .csv, .md, pareto.svg/.png). `out` keeps design.json (the design
/// and the engine) and one file per unit; a directory holding another design or another
/// engine's units is refused, never overwritten or mixed. `None`: stopped by
/// `progress.stop` before every unit was done (the finished units are kept; rerun to go on).
pub fn run(
    design: &Design,
    out: &Path,
    jobs: usize,
    progress: &Progress,
) -> Result<Option<Tradeoff>, RunError> {
    design.validate().map_err(RunError::Input)?;
    // Every output file checked before any work (a refusal costs nothing).
    let out_t = crate::outpath::dir_target(out, "--out")?;
    for name in [
        "design.json",
        "tradeoff.json",
        "tradeoff.csv",
        "tradeoff.md",
        "pareto.svg",
        "pareto.png",
    ] {
        out_t.file_in(name, "--out")?;
    }
    claim_directory(design, out)?;
    let mut pending = pending_work(design, out)?;
    // Costliest first (taps per unit over δt: the steady-state piles, then the finest δt), so
    // no long unit is left for the end; workers take the next unit from one shared counter.
    // The order changes no result.
    let cost = |w: &Work| match *w {
        Work::Probes(c) => 1.0 / design.cells[c].dt_factor,
        Work::Pile(c, _) => (design.gammas.len() * design.taps) as f64 / design.cells[c].dt_factor,
        Work::Steady(c, _) => design.steady.as_ref().map_or(0.0, |st| {
            (st.gammas.len() * st.taps) as f64 / st.cells[c].dt_factor
        }),
    };
    pending.sort_by(|a, b| cost(b).total_cmp(&cost(a)).then(a.cmp(b)));
    let total = pending.len();
    let next = AtomicUsize::new(0);
    let first_error: Mutex<Option<RunError>> = Mutex::new(None);
    let worker = || {
        loop {
            if progress.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                return;
            }
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= total || first_error.lock().expect("not poisoned").is_some() {
                return;
            }
            let t = std::time::Instant::now();
            match do_work(design, out, pending[i]) {
                Ok(what) => {
                    if !progress.quiet {
                        warn!(
                            "{} [{}/{total}] {what} [{:.0} s]",
                            progress.label,
                            i + 1,
                            t.elapsed().as_secs_f64()
                        );
                    }
                }
                Err(e) => {
                    first_error.lock().expect("not poisoned").get_or_insert(e);
                }
            }
        }
    };
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, total.max(1)) {
            s.spawn(worker);
        }
    });
    if let Some(e) = first_error.into_inner().expect("not poisoned") {
        return Err(e);
    }
    // Stopped before every unit was taken (a stop after the last one changes nothing).
    if next.load(Ordering::Relaxed) < total {
        return Ok(None);
    }
    // Aggregate from the files, whether computed now or before, so that a resumed trade-off
    // and an uninterrupted one read the same bits; units.json keeps them all.
    let mut data = PileData {
        engine: engine_id(),
        design: design.clone(),
        units: Vec::new(),
        probes: vec![None; design.cells.len()],
        steady_units: Vec::new(),
    };
    for (ci, cell) in design.cells.iter().enumerate() {
        data.probes[ci] = read_json::<ProbeResult>(&probe_path(out, cell))?;
        for k in 0..design.piles {
            data.units
                .extend(read_json::<UnitResult>(&unit_path(out, cell, k))?);
        }
    }
    if let Some(st) = &design.steady {
        for cell in &st.cells {
            for k in 0..st.piles {
                data.steady_units
                    .extend(read_json::<UnitResult>(&steady_unit_path(out, cell, k))?);
            }
        }
    }
    write_atomic(
        &out.join("units.json"),
        &(serde_json::to_string(&data).expect("serialises") + "\n"),
    )?;
    let t = aggregate(&data);
    table::write_all(&t, out)?;
    Ok(Some(t))
}

/// Take `out` for `design`: write design.json (the design and this engine), or accept the same
/// one; refuse another design's, another engine's, or results without a design.json.
fn claim_directory(design: &Design, out: &Path) -> Result<(), RunError> {
    let stamp = Stamp {
        engine: engine_id(),
        design: design.clone(),
    };
    let design_path = out.join("design.json");
    match read_json::<Stamp>(&design_path)? {
        Some(d) if d == stamp => Ok(()),
        Some(d) if d.design == *design => Err(RunError::Input(format!(
            "{} holds units computed by {}, not by this build ({}); choose another --out",
            out.display(),
            d.engine,
            stamp.engine
        ))),
        Some(_) => Err(RunError::Input(format!(
            "{} holds a trade-off of another design; choose another --out, or rerun with the options that made it",
            out.display()
        ))),
        None => {
            if ["tradeoff.json", "units", "steady", "units.json"]
                .iter()
                .any(|f| out.join(f).exists())
            {
                return Err(RunError::Input(format!(
                    "{} holds trade-off results without design.json; choose another --out",
                    out.display()
                )));
            }
            write_atomic(
                &design_path,
                &(serde_json::to_string_pretty(&stamp).expect("serialises") + "\n"),
            )
        }
    }
}

/// Every (cell, pile) without a file, and every cell's probes without one.
fn pending_work(design: &Design, out: &Path) -> Result<Vec<Work>, RunError> {
    let mut pending: Vec<Work> = Vec::new();
    for (ci, cell) in design.cells.iter().enumerate() {
        if read_json::<ProbeResult>(&probe_path(out, cell))?.is_none() {
            pending.push(Work::Probes(ci));
        }
        for k in 0..design.piles {
            match read_json::<UnitResult>(&unit_path(out, cell, k))? {
                Some(u) if u.cell == cell.id() && u.pile == k => {}
                Some(_) => {
                    return Err(RunError::Input(format!(
                        "{} holds another unit's result; remove it to recompute it",
                        unit_path(out, cell, k).display()
                    )));
                }
                None => pending.push(Work::Pile(ci, k)),
            }
        }
    }
    if let Some(st) = &design.steady {
        for (ci, cell) in st.cells.iter().enumerate() {
            for k in 0..st.piles {
                let path = steady_unit_path(out, cell, k);
                match read_json::<UnitResult>(&path)? {
                    Some(u) if u.cell == cell.id() && u.pile == k => {}
                    Some(_) => {
                        return Err(RunError::Input(format!(
                            "{} holds another unit's result; remove it to recompute it",
                            path.display()
                        )));
                    }
                    None => pending.push(Work::Steady(ci, k)),
                }
            }
        }
    }
    Ok(pending)
}

/// Compute one piece of work and write its file (atomically); a line saying what was done.
fn do_work(design: &Design, out: &Path, work: Work) -> Result<String, RunError> {
    let failed = |f: Option<String>| f.map(|f| format!(" — failed: {f}")).unwrap_or_default();
    match work {
        Work::Probes(ci) => {
            let cell = &design.cells[ci];
            let p = run_probes(design, cell)
                .map_err(|m| RunError::Failed(format!("{}: {m}", cell.label())))?;
            write_atomic(
                &probe_path(out, cell),
                &(serde_json::to_string_pretty(&p).expect("serialises") + "\n"),
            )?;
            Ok(format!(
                "{}: closed-form probes{}",
                cell.label(),
                failed(p.failed)
            ))
        }
        Work::Pile(ci, k) | Work::Steady(ci, k) => {
            let (part, path, what) = match work {
                Work::Steady(..) => {
                    let st = design
                        .steady
                        .as_deref()
                        .expect("steady work has a steady part");
                    (
                        st,
                        steady_unit_path(out, &st.cells[ci], k),
                        "steady state, ",
                    )
                }
                _ => (design, unit_path(out, &design.cells[ci], k), ""),
            };
            let cell = &part.cells[ci];
            let u = if cell.scalar == "f64" {
                run_unit::<f64>(part, cell, k)
            } else {
                run_unit::<Fx>(part, cell, k)
            }
            .map_err(|m| RunError::Failed(format!("{}: {m}", cell.label())))?;
            write_atomic(
                &path,
                &(serde_json::to_string_pretty(&u).expect("serialises") + "\n"),
            )?;
            Ok(format!(
                "{}: {what}pile {k}: {} taps, {:.0} ms/tap{}",
                cell.label(),
                u.taps,
                u.tap_ms / u.taps.max(1) as f64,
                failed(u.failed)
            ))
        }
    }
}

/// Write `dir`'s tradeoff.md into the doc page `doc`, between its marker lines
/// (`table::DOC_BEGIN`, `table::DOC_END`); the rest of the page is left as it is.
pub fn write_doc(dir: &Path, doc: &Path) -> Result<(), RunError> {
    let read = |p: &Path| {
        std::fs::read_to_string(p)
            .map_err(|e| RunError::Input(format!("cannot read {}: {e}", p.display())))
    };
    let tables = read(&dir.join("tradeoff.md"))?;
    let page = read(doc)?;
    let text = table::splice(&page, &tables)
        .map_err(|e| RunError::Input(format!("{}: {e}", doc.display())))?;
    write_atomic(doc, &text)
}

/// The per-pile data of `dir`: its units.json, or else units.json.gz (the committed form,
/// `gzip -9n units.json`), if it has either.
pub fn read_pile_data(dir: &Path) -> Result<Option<PileData>, RunError> {
    if let Some(d) = read_json(&dir.join("units.json"))? {
        return Ok(Some(d));
    }
    let gz = dir.join("units.json.gz");
    let raw = match std::fs::read(&gz) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(RunError::Failed(format!(
                "cannot read {}: {e}",
                gz.display()
            )));
        }
    };
    let mut text = String::new();
    std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(&raw[..]), &mut text)
        .map_err(|e| RunError::Input(format!("{} is not gzip'd text: {e}", gz.display())))?;
    serde_json::from_str(&text).map(Some).map_err(|e| {
        RunError::Input(format!(
            "{} is not a trade-off's per-pile data of this version ({e})",
            gz.display()
        ))
    })
}

/// Recompute tradeoff.json, .csv, .md and the Pareto plot from `dir`'s per-pile data
/// (units.json or units.json.gz, `read_pile_data`); a directory without either (a trade-off
/// of an older version) is redrawn from its tradeoff.json.
pub fn replot(dir: &Path) -> Result<usize, RunError> {
    if let Some(data) = read_pile_data(dir)? {
        let t = aggregate(&data);
        table::write_all(&t, dir)?;
        return Ok(t.cells.len());
    }
    let p = dir.join("tradeoff.json");
    let t: Tradeoff = read_json(&p)?.ok_or_else(|| {
        RunError::Input(format!(
            "{} does not exist: run the trade-off first",
            p.display()
        ))
    })?;
    table::write_all(&t, dir)?;
    Ok(t.cells.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard and quick designs are valid, their steady-state parts tap the same piles
    /// and hold the reference; a steady-state part that would compare against another
    /// reference, tap other piles or hold a cell the design lacks is refused by name.
    #[test]
    fn the_steady_state_part_is_checked_against_its_design() {
        for d in [Design::standard(), Design::quick()] {
            d.validate().unwrap();
            let st = d.steady.as_deref().unwrap();
            assert_eq!(st.cells[st.reference()], d.cells[d.reference()]);
            assert!(st.cells.iter().any(Cell::is_paper));
        }
        let with = |f: &dyn Fn(&mut Design)| {
            let mut d = Design::quick();
            f(d.steady.as_deref_mut().unwrap());
            d.validate().unwrap_err()
        };
        let e = with(&|s| s.cells.retain(|c| c.dt_factor != 0.5));
        assert!(e.contains("must include the reference"), "{e}");
        let e = with(&|s| s.seed = 7);
        assert!(e.contains("the piles must be"), "{e}");
        let e = with(&|s| s.cells.push(Cell::soft("f64", 2.0, 2)));
        assert!(e.contains("is not in the design's cells"), "{e}");
        let e = with(&|s| s.discard = s.taps);
        assert!(
            e.starts_with("steady state: taps = 10 with discard = 10"),
            "{e}"
        );
        let e = with(&|s| s.steady = Some(Box::new(Design::quick())));
        assert!(e.contains("cannot have its own"), "{e}");
    }

    /// The doc splice replaces only what stands between the markers, and refuses a page
    /// without them.
    #[test]
    fn tables_are_spliced_between_the_markers_only() {
        let page = format!("a\n{}\nold\n{}\nb\n", table::DOC_BEGIN, table::DOC_END);
        let out = table::splice(&page, "new tables\n").unwrap();
        assert_eq!(
            out,
            format!(
                "a\n{}\n\nnew tables\n{}\nb\n",
                table::DOC_BEGIN,
                table::DOC_END
            )
        );
        assert_eq!(table::generated_part(&out), Some("new tables"));
        assert_eq!(table::splice(&out, "new tables\n").unwrap(), out);
        assert!(table::splice("no markers", "x").is_err());
    }
}
