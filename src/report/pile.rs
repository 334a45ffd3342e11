//! Pictures of a pile: a run's last checkpoint, or a stored state (`--tap N`, from
//! `states/`), every particle drawn as its polygon (or disk) coloured by its number of
//! contacts or its speed, the box walls and floor, the φ slab (H/4 ≤ y < 3H/4) shaded, H, φ
//! and φ_area written on it — and, with `--forces`, the force network: a line between the
//! centres of every pair in contact (to the wall, for a wall contact), its width proportional
//! to the normal force. The movie (`movie.rs`) paints its frames with the same [`Frame`].

use super::register_font;
use crate::measure::{impulse_time, packing_fraction};
use crate::num::{Fx, Scalar, ScalarKind};
use crate::rundir::{self, RunError};
use crate::scene::{Scene, ValidScene};
use crate::state::checkpoint::{self, CheckpointData};
use crate::world::World;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// What a particle's colour shows.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Colouring {
    /// Its number of contacts in the contact cache (blue 0 … red 6+).
    Contacts,
    /// Its speed |v| (dark 0 … yellow at the frame's scale).
    Speed,
}

impl Colouring {
    pub fn parse(s: &str) -> Result<Colouring, String> {
        match s {
            "contacts" => Ok(Colouring::Contacts),
            "speed" => Ok(Colouring::Speed),
            _ => Err(format!(
                "--colour {} is not a colouring (allowed: contacts, speed)",
                crate::scene::clip(s)
            )),
        }
    }
}

/// A force line: from, to (world coordinates), the normal force.
pub type ForceLine = ((f64, f64), (f64, f64), f64);

/// A pile, in f64 world coordinates, ready to paint.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Polygons (vertices) and disks (centre, radius), with each particle's colour value.
    pub polys: Vec<(Vec<(f64, f64)>, f64)>,
    pub disks: Vec<((f64, f64), f64, f64)>,
    /// Force lines: from, to, normal force.
    pub forces: Vec<ForceLine>,
    /// The box: floor height (world y) and width.
    pub floor: f64,
    pub width: f64,
    /// The highest particle point above the floor, and H, φ, φ_area of the pile.
    pub top: f64,
    pub height: f64,
    pub phi: f64,
    pub phi_area: f64,
}

impl Frame {
    /// The frame of `w` (force lines if `forces`), coloured by `colouring`.
    pub fn of<S: Scalar>(w: &World<S>, colouring: Colouring, forces: bool) -> Frame {
        let n = w.body_count();
        let mut contacts = vec![0usize; n];
        for c in w.contacts() {
            contacts[c.a as usize] += 1;
            if !c.is_wall() {
                contacts[c.other as usize] += 1;
            }
        }
        let floor = w.container().y.to_f64();
        let pf = packing_fraction(w);
        let mut f = Frame {
            floor,
            width: w.config().container.width.to_f64(),
            height: pf.height,
            phi: pf.phi,
            phi_area: pf.phi_area,
            ..Frame::default()
        };
        for (i, &k) in contacts.iter().enumerate() {
            let s = w.shape_of(i);
            let p = w.positions()[i].to_f64();
            let value = match colouring {
                Colouring::Contacts => k as f64,
                Colouring::Speed => {
                    let v = w.velocities()[i].to_f64();
                    v.x.hypot(v.y)
                }
            };
            f.top = f.top.max(p.y - floor + s.bounding_radius().to_f64());
            if s.is_disk() {
                f.disks.push(((p.x, p.y), s.radius().to_f64(), value));
            } else {
                let q = w.rotations()[i];
                let verts = s.vertices().iter().map(|v| {
                    let r = q.apply(*v);
                    (p.x + r.x.to_f64(), p.y + r.y.to_f64())
                });
                f.polys.push((verts.collect(), value));
            }
        }
        if forces {
            let per = 1.0 / impulse_time(w);
            for c in w.contacts() {
                let force: f64 = c.points[..usize::from(c.count)]
                    .iter()
                    .map(|p| p.normal_impulse.to_f64())
                    .sum::<f64>()
                    * per;
                if force <= 0.0 {
                    continue;
                }
                let a = w.positions()[c.a as usize].to_f64();
                let to = match c.other {
                    crate::contact::WALL_FLOOR => (a.x, floor),
                    crate::contact::WALL_LEFT => (0.0, a.y),
                    crate::contact::WALL_RIGHT => (f.width, a.y),
                    b => {
                        let b = w.positions()[b as usize].to_f64();
                        (b.x, b.y)
                    }
                };
                f.forces.push(((a.x, a.y), to, force));
            }
        }
        f
    }

    /// The largest colour value (the speed scale of a movie).
    pub fn max_value(&self) -> f64 {
        let polys = self.polys.iter().map(|p| p.1);
        let disks = self.disks.iter().map(|d| d.2);
        polys.chain(disks).fold(0.0, f64::max)
    }

    /// The mean normal force of the force lines (0 without them).
    pub fn mean_force(&self) -> f64 {
        if self.forces.is_empty() {
            return 0.0;
        }
        self.forces.iter().map(|l| l.2).sum::<f64>() / self.forces.len() as f64
    }
}

/// How a frame maps onto the picture: pixels per unit length, the world height at the
/// picture's bottom edge (above its caption-free margin), and the colour scale.
#[derive(Copy, Clone, Debug)]
pub struct View {
    pub scale: f64,
    pub bottom: f64,
    pub colouring: Colouring,
    /// The value drawn at the top of the colour map (speed: the movie's fastest particle).
    pub value_max: f64,
    /// The force drawn 1 px wide per unit (the mean force of the picture, or of the movie).
    pub force_unit: f64,
}

/// Render the pile saved in `source` (a run directory's last checkpoint, a checkpoint file,
/// or with `tap` a run directory's stored state after that tap) to `out` (.svg or .png).
pub fn render(
    source: &Path,
    tap: Option<u64>,
    forces: bool,
    colouring: Colouring,
    out: &Path,
) -> Result<(), RunError> {
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "svg" && ext != "png" {
        return Err(RunError::Input(format!(
            "--out {}: the picture must end in .svg or .png",
            out.display()
        )));
    }
    let target = crate::outpath::file_target(out, "--out")?;
    let (scene, data) = match tap {
        Some(t) => stored(source, t)?,
        None => last_checkpoint(source)?,
    };
    match scene.scalar_kind() {
        ScalarKind::Fixed => draw::<Fx>(&scene, &data, forces, colouring, &target, ext),
        ScalarKind::F64 => draw::<f64>(&scene, &data, forces, colouring, &target, ext),
    }
}

/// The scene and the checkpoint of `source` (a run directory or a checkpoint file).
fn last_checkpoint(source: &Path) -> Result<(ValidScene, CheckpointData), RunError> {
    let ckpt_path = if source.is_dir() {
        source.join(rundir::CHECKPOINT_FILE)
    } else {
        source.to_path_buf()
    };
    let bytes =
        crate::bounded::read(&ckpt_path, crate::bounded::Kind::Checkpoint)?.ok_or_else(|| {
            RunError::Input(format!("cannot read {}: not found", ckpt_path.display()))
        })?;
    let (_, data) = checkpoint::decode_any(&bytes)
        .map_err(|e| RunError::Input(format!("{}: {e}", ckpt_path.display())))?;
    let scene = Scene::from_toml(&data.scene_toml)
        .map_err(|e| RunError::Input(format!("{}: the scene inside: {e}", ckpt_path.display())))?;
    Ok((scene, data))
}

/// The scene of the run in `dir` and its stored state after tap `tap`, as a checkpoint.
pub fn stored(dir: &Path, tap: u64) -> Result<(ValidScene, CheckpointData), RunError> {
    if !dir.is_dir() {
        return Err(RunError::Input(format!(
            "--tap needs a run directory with stored states; {} is not a directory",
            dir.display()
        )));
    }
    let scene = rundir::read_scene(dir)?;
    let state = rundir::states::read(dir)?.state(tap)?;
    let data = match scene.scalar_kind() {
        ScalarKind::Fixed => state.checkpoint::<Fx>(scene.to_toml())?,
        ScalarKind::F64 => state.checkpoint::<f64>(scene.to_toml())?,
    };
    Ok((scene, data))
}

fn draw<S: Scalar>(
    scene: &ValidScene,
    data: &CheckpointData,
    forces: bool,
    colouring: Colouring,
    out: &crate::outpath::Target,
    ext: &str,
) -> Result<(), RunError> {
    let mut session = scene.session::<S>()?;
    session
        .restore(data)
        .map_err(|e| RunError::Input(e.to_string()))?;
    let frame = Frame::of(session.world(), colouring, forces);
    register_font();
    // 32 px per r, or more for a narrow box, so the picture is at least 640 px wide and its
    // caption fits.
    let scale = (600.0 / frame.width).max(32.0);
    let size = (
        (frame.width * scale) as u32 + 40,
        ((frame.top + 3.0) * scale) as u32 + 120,
    );
    let view = View {
        scale,
        bottom: frame.floor,
        colouring,
        value_max: frame.max_value().max(1e-9),
        force_unit: frame.mean_force(),
    };
    let label = format!(
        "{} × {}",
        scene.particles.count,
        super::shape_label(scene.shape_kind())
    );
    let mut lines = vec![
        format!("{label} after tap {}", data.taps_done),
        format!(
            "H = {:.3} r (red line); slab H/4..3H/4 shaded",
            frame.height
        ),
        format!(
            "φ = {:.4}   φ_area = {:.4}   {}",
            frame.phi,
            frame.phi_area,
            legend(&view)
        ),
    ];
    if forces {
        lines.push(format!(
            "lines: normal contact forces, width ∝ force (mean {:.3} mg)",
            view.force_unit
        ));
    }
    let fail = |e: String| RunError::Failed(format!("cannot draw {}: {e}", out.shown.display()));
    let size = (size.0, size.1 + 28 * (lines.len() as u32 - 3));
    let bytes = if ext == "svg" {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            paint(&root, &frame, &view, &lines, 20, true).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        svg.into_bytes()
    } else {
        let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
            paint(&root, &frame, &view, &lines, 20, true).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        super::figures::png_bytes(&rgb, size).map_err(fail)?
    };
    crate::outpath::write_atomic(out, &bytes)
}

/// The colour key, as the caption says it.
pub fn legend(view: &View) -> String {
    match view.colouring {
        Colouring::Contacts => "colour: contacts, blue 0 … red 6+".into(),
        Colouring::Speed => format!("colour: speed, dark 0 … yellow {:.2} √(gr)", view.value_max),
    }
}

/// A colour value → colour.
fn colour(view: &View, value: f64) -> RGBColor {
    match view.colouring {
        Colouring::Contacts => {
            const C: [RGBColor; 7] = [
                RGBColor(70, 90, 200),
                RGBColor(60, 150, 220),
                RGBColor(70, 190, 170),
                RGBColor(140, 200, 90),
                RGBColor(230, 200, 60),
                RGBColor(240, 140, 50),
                RGBColor(220, 60, 50),
            ];
            C[(value as usize).min(6)]
        }
        Colouring::Speed => {
            // A viridis-like ramp through five stops.
            const C: [(f64, f64, f64); 5] = [
                (68.0, 1.0, 84.0),
                (59.0, 82.0, 139.0),
                (33.0, 145.0, 140.0),
                (94.0, 201.0, 98.0),
                (253.0, 231.0, 37.0),
            ];
            // In 16 steps: flat colours compress (a movie is mostly its frames' bytes).
            let t = ((value / view.value_max).clamp(0.0, 1.0) * 16.0).round() / 4.0;
            let i = (t.floor() as usize).min(3);
            let u = t - i as f64;
            let mix = |a: f64, b: f64| (a + (b - a) * u).round() as u8;
            let (a, b) = (C[i], C[i + 1]);
            RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
        }
    }
}

/// Paint `f` onto `root` under `view`, with `lines` of caption at the top (`font_px` high);
/// `slab` draws H and the φ slab (a still picture; a movie's frames are mostly not at rest).
pub fn paint<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    f: &Frame,
    view: &View,
    lines: &[String],
    font_px: u32,
    slab: bool,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let ox = 20.0;
    let h_px = root.dim_in_pixel().1 as f64 - 20.0;
    let scale = view.scale;
    let to = |x: f64, y: f64| {
        (
            (ox + x * scale).round() as i32,
            (h_px - (y - view.bottom) * scale).round() as i32,
        )
    };
    let base = f.floor;
    if slab {
        let (lo, hi) = (base + 0.25 * f.height, base + 0.75 * f.height);
        root.draw(&Rectangle::new(
            [to(0.0, hi), to(f.width, lo)],
            RGBColor(255, 235, 150).mix(0.5).filled(),
        ))
        .map_err(e)?;
    }
    // With force lines the particles are drawn pale, so the network stands out.
    let pale = !f.forces.is_empty();
    let fill = |v: f64| {
        let c = colour(view, v);
        if pale { c.mix(0.35) } else { c.mix(1.0) }
    };
    for (verts, v) in &f.polys {
        let pts: Vec<(i32, i32)> = verts.iter().map(|&(x, y)| to(x, y)).collect();
        root.draw(&Polygon::new(pts.clone(), fill(*v).filled()))
            .map_err(e)?;
        let mut closed = pts;
        closed.push(closed[0]);
        let edge = if pale { BLACK.mix(0.3) } else { BLACK.mix(1.0) };
        root.draw(&PathElement::new(closed, edge.stroke_width(1)))
            .map_err(e)?;
    }
    for &((x, y), r, v) in &f.disks {
        let c = to(x, y);
        let rad = (r * scale).round() as i32;
        root.draw(&Circle::new(c, rad, fill(v).filled()))
            .map_err(e)?;
        root.draw(&Circle::new(c, rad, BLACK.stroke_width(1)))
            .map_err(e)?;
    }
    for &(a, b, force) in &f.forces {
        let w = (2.0 * force / view.force_unit.max(1e-12))
            .round()
            .clamp(1.0, 12.0) as u32;
        root.draw(&PathElement::new(
            vec![to(a.0, a.1), to(b.0, b.1)],
            RGBColor(150, 20, 20).stroke_width(w),
        ))
        .map_err(e)?;
    }
    // Walls and floor, H.
    let wall = BLACK.stroke_width(3);
    let wall_top = base + f.top + 2.0;
    root.draw(&PathElement::new(
        vec![
            to(0.0, wall_top),
            to(0.0, base),
            to(f.width, base),
            to(f.width, wall_top),
        ],
        wall,
    ))
    .map_err(e)?;
    if slab {
        let (lo, hi) = (base + 0.25 * f.height, base + 0.75 * f.height);
        root.draw(&PathElement::new(
            vec![to(0.0, base + f.height), to(f.width, base + f.height)],
            RGBColor(200, 0, 0).stroke_width(2),
        ))
        .map_err(e)?;
        for y in [lo, hi] {
            root.draw(&PathElement::new(
                vec![to(0.0, y), to(f.width, y)],
                RGBColor(180, 120, 0).stroke_width(1),
            ))
            .map_err(e)?;
        }
    }
    let font = ("sans-serif", font_px).into_font();
    let step = (font_px + font_px * 2 / 5) as i32;
    for (i, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.clone(),
            (20, 10 + step * i as i32),
            font.clone(),
        ))
        .map_err(e)?;
    }
    Ok(())
}
