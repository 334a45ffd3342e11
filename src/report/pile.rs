//! A picture of a pile from a checkpoint: every particle drawn as its polygon (or disk),
//! coloured by its number of contacts in the contact cache, the box walls and floor, the φ
//! slab (H/4 ≤ y < 3H/4) shaded, and H, φ and φ_area written on it.

use super::register_font;
use crate::measure::packing_fraction;
use crate::num::{Fx, Scalar, ScalarKind};
use crate::rundir::{self, RunError};
use crate::scene::{Scene, ValidScene};
use crate::state::checkpoint::{self, CheckpointData};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Render the pile saved in `source` (a run directory, or a checkpoint file) to `out` (.svg or
/// .png, by extension).
pub fn render(source: &Path, out: &Path) -> Result<(), RunError> {
    let ckpt_path = if source.is_dir() {
        source.join(rundir::CHECKPOINT_FILE)
    } else {
        source.to_path_buf()
    };
    let bytes = std::fs::read(&ckpt_path)
        .map_err(|e| RunError::Input(format!("cannot read {}: {e}", ckpt_path.display())))?;
    let (_, data) = checkpoint::decode_any(&bytes)
        .map_err(|e| RunError::Input(format!("{}: {e}", ckpt_path.display())))?;
    let scene = Scene::from_toml(&data.scene_toml)
        .map_err(|e| RunError::Input(format!("{}: the scene inside: {e}", ckpt_path.display())))?;
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "svg" && ext != "png" {
        return Err(RunError::Input(format!(
            "--out {}: the picture must end in .svg or .png",
            out.display()
        )));
    }
    match scene.scalar_kind() {
        ScalarKind::Fixed => draw::<Fx>(&scene, &data, out, ext),
        ScalarKind::F64 => draw::<f64>(&scene, &data, out, ext),
    }
}

struct Pile {
    polys: Vec<(Vec<(f64, f64)>, usize)>,
    disks: Vec<((f64, f64), f64, usize)>,
    width: f64,
    top: f64,
    height: f64,
    phi: f64,
    phi_area: f64,
    taps: u64,
    label: String,
}

fn draw<S: Scalar>(
    scene: &ValidScene,
    data: &CheckpointData,
    out: &Path,
    ext: &str,
) -> Result<(), RunError> {
    let mut session = scene.session::<S>()?;
    session
        .restore(data)
        .map_err(|e| RunError::Input(e.to_string()))?;
    let w = session.world();
    let n = w.body_count();
    let mut contacts = vec![0usize; n];
    for c in w.contacts() {
        contacts[c.a as usize] += 1;
        if !c.is_wall() {
            contacts[c.other as usize] += 1;
        }
    }
    let floor = w.container().y.to_f64();
    let mut pile = Pile {
        polys: Vec::new(),
        disks: Vec::new(),
        width: w.config().container.width.to_f64(),
        top: 0.0,
        height: 0.0,
        phi: 0.0,
        phi_area: 0.0,
        taps: data.taps_done,
        label: format!(
            "{} × {}",
            scene.particles.count,
            super::shape_label(scene.shape_kind())
        ),
    };
    for (i, &k) in contacts.iter().enumerate() {
        let s = w.shape_of(i);
        let p = w.positions()[i].to_f64();
        pile.top = pile.top.max(p.y - floor + s.bounding_radius().to_f64());
        if s.is_disk() {
            pile.disks
                .push(((p.x, p.y - floor), s.radius().to_f64(), contacts[i]));
        } else {
            let q = w.rotations()[i];
            let verts = s.vertices().iter().map(|v| {
                let r = q.apply(*v);
                (p.x + r.x.to_f64(), p.y - floor + r.y.to_f64())
            });
            pile.polys.push((verts.collect(), k));
        }
    }
    let pf = packing_fraction(w);
    pile.height = pf.height;
    pile.phi = pf.phi;
    pile.phi_area = pf.phi_area;
    register_font();
    // 32 px per r, or more for a narrow box, so the picture is at least 640 px wide and its
    // caption fits.
    let scale = (600.0 / pile.width).max(32.0);
    let size = (
        (pile.width * scale) as u32 + 40,
        ((pile.top + 3.0) * scale) as u32 + 120,
    );
    let fail = |e: String| RunError::Failed(format!("cannot draw {}: {e}", out.display()));
    if ext == "svg" {
        let root = SVGBackend::new(out, size).into_drawing_area();
        paint(&root, &pile, scale).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    } else {
        let root = BitMapBackend::new(out, size).into_drawing_area();
        paint(&root, &pile, scale).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(())
}

/// Contact count → colour (0 blue … 6+ red).
fn colour(k: usize) -> RGBColor {
    const C: [RGBColor; 7] = [
        RGBColor(70, 90, 200),
        RGBColor(60, 150, 220),
        RGBColor(70, 190, 170),
        RGBColor(140, 200, 90),
        RGBColor(230, 200, 60),
        RGBColor(240, 140, 50),
        RGBColor(220, 60, 50),
    ];
    C[k.min(6)]
}

/// Draws the pile (long, but one picture step by step: box, slab, particles, labels).
fn paint<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Pile,
    scale: f64,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let ox = 20.0;
    let h_px = root.dim_in_pixel().1 as f64 - 20.0;
    let to = |x: f64, y: f64| {
        (
            (ox + x * scale).round() as i32,
            (h_px - y * scale).round() as i32,
        )
    };
    // The φ slab.
    let (lo, hi) = (0.25 * p.height, 0.75 * p.height);
    root.draw(&Rectangle::new(
        [to(0.0, hi), to(p.width, lo)],
        RGBColor(255, 235, 150).mix(0.5).filled(),
    ))
    .map_err(e)?;
    for (verts, k) in &p.polys {
        let pts: Vec<(i32, i32)> = verts.iter().map(|&(x, y)| to(x, y)).collect();
        root.draw(&Polygon::new(pts.clone(), colour(*k).filled()))
            .map_err(e)?;
        let mut closed = pts;
        closed.push(closed[0]);
        root.draw(&PathElement::new(closed, BLACK.stroke_width(1)))
            .map_err(e)?;
    }
    for &((x, y), r, k) in &p.disks {
        let c = to(x, y);
        let rad = (r * scale).round() as i32;
        root.draw(&Circle::new(c, rad, colour(k).filled()))
            .map_err(e)?;
        root.draw(&Circle::new(c, rad, BLACK.stroke_width(1)))
            .map_err(e)?;
    }
    // Walls, floor, H.
    let wall = BLACK.stroke_width(3);
    root.draw(&PathElement::new(
        vec![
            to(0.0, p.top + 2.0),
            to(0.0, 0.0),
            to(p.width, 0.0),
            to(p.width, p.top + 2.0),
        ],
        wall,
    ))
    .map_err(e)?;
    root.draw(&PathElement::new(
        vec![to(0.0, p.height), to(p.width, p.height)],
        RGBColor(200, 0, 0).stroke_width(2),
    ))
    .map_err(e)?;
    for y in [lo, hi] {
        root.draw(&PathElement::new(
            vec![to(0.0, y), to(p.width, y)],
            RGBColor(180, 120, 0).stroke_width(1),
        ))
        .map_err(e)?;
    }
    let font = ("sans-serif", 20).into_font();
    let lines = [
        format!("{} after tap {}", p.label, p.taps),
        format!("H = {:.3} (red line); slab H/4..3H/4 shaded", p.height),
        format!(
            "φ = {:.4}   φ_area = {:.4}   colour: contacts (blue 0 … red 6+)",
            p.phi, p.phi_area
        ),
    ];
    for (i, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.clone(),
            (20, 10 + 28 * i as i32),
            font.clone(),
        ))
        .map_err(e)?;
    }
    Ok(())
}
