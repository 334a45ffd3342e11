//! A tap you can watch: `polytap render RUN --movie --tap N` replays tap N of a run from its
//! stored states (`states/`, `rundir::states`) — from the state after tap N − 1, or the
//! latest stored state before it, tapping forward bit-exactly — and draws the world every few
//! steps into an animated PNG (any browser plays it), or an MP4 when the output ends in .mp4
//! and ffmpeg is on PATH (raw RGB frames piped to it). Particles are coloured by speed or by
//! their number of contacts; time since the launch, Γ and φ are written in the corner. The
//! replay is checked: the replayed tap must end on the state hash taps.csv has for it.
#![allow(clippy::float_arithmetic)]

use super::pile::{Colouring, Frame, View, legend, paint};
use super::register_font;
use crate::num::{Fx, Scalar, ScalarKind};
use crate::protocol::session::TapEnd;
use crate::rundir::{self, RunError, states, taps};
use crate::scene::ValidScene;
use plotters::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What to film.
#[derive(Clone, Debug)]
pub struct MovieRequest {
    pub run: PathBuf,
    pub tap: u64,
    pub out: PathBuf,
    pub colouring: Colouring,
    pub forces: bool,
    /// Frames over the tap (about; one every ⌈steps / frames⌉ steps, and the last).
    pub frames: u32,
    pub fps: u32,
}

/// What was filmed.
#[derive(Clone, Debug)]
pub struct Movie {
    pub frames: usize,
    pub steps: u64,
    pub size: (u32, u32),
    /// The stored state the replay started from.
    pub from_tap: u64,
    pub bytes: u64,
}

pub const FRAMES_ALLOWED: (u32, u32) = (2, 2000);
pub const FPS_ALLOWED: (u32, u32) = (1, 100);

/// Film the tap `req` names.
pub fn movie(req: &MovieRequest) -> Result<Movie, RunError> {
    let ext = req.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "png" && ext != "mp4" {
        return Err(RunError::Input(format!(
            "--out {}: a movie is an animated .png, or an .mp4 (with ffmpeg on PATH)",
            req.out.display()
        )));
    }
    if ext == "mp4" && !ffmpeg_available() {
        return Err(RunError::Input(format!(
            "--out {}: writing .mp4 needs ffmpeg on PATH, and it was not found; write an animated .png instead",
            req.out.display()
        )));
    }
    for (name, v, (lo, hi)) in [
        ("--frames", req.frames, FRAMES_ALLOWED),
        ("--fps", req.fps, FPS_ALLOWED),
    ] {
        if !(lo..=hi).contains(&v) {
            return Err(RunError::Input(format!(
                "{name} {v} is out of range (allowed: {lo} to {hi})"
            )));
        }
    }
    let target = crate::outpath::file_target(&req.out, "--out")?;
    let scene = rundir::read_scene(&req.run)?;
    match scene.scalar_kind() {
        ScalarKind::Fixed => film::<Fx>(&scene, req, &target),
        ScalarKind::F64 => film::<f64>(&scene, req, &target),
    }
}

fn ffmpeg_available() -> bool {
    std::process::Command::new("ffmpeg")
        .arg("-version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// One frame: the pile and what the corner says.
struct Shot {
    frame: Frame,
    time: f64,
}

fn film<S: Scalar>(
    scene: &ValidScene,
    req: &MovieRequest,
    target: &crate::outpath::Target,
) -> Result<Movie, RunError> {
    let rows = taps::read(&req.run)?;
    let Some(row) = rows.iter().find(|r| r.tap == req.tap && req.tap > 0) else {
        return Err(RunError::Input(match rows.last() {
            None => format!(
                "--tap {}: the run has done no taps yet; a movie replays one of them",
                req.tap
            ),
            Some(last) => format!(
                "--tap {}: the run has done taps 1 to {}; a movie replays one of them",
                req.tap, last.tap
            ),
        }));
    };
    let stored = states::read(&req.run)?;
    let Some(from) = stored.taps().into_iter().filter(|&t| t < req.tap).max() else {
        return Err(RunError::Input(format!(
            "{}: no state stored before tap {}",
            req.run.display(),
            req.tap
        )));
    };
    let state = stored.state(from)?;
    let mut session = scene.session::<S>()?;
    session
        .restore(&state.checkpoint::<S>(scene.to_toml())?)
        .map_err(|e| RunError::Input(e.to_string()))?;
    // Forward, bit-exactly, to the state before the tap to film.
    while session.taps_done() + 1 < req.tap {
        if session.tap(None)? == TapEnd::Finished {
            return Err(RunError::Input(format!(
                "--tap {}: the scene's schedule has only {} taps (taps.csv was edited?)",
                req.tap,
                session.total_taps()
            )));
        }
    }
    let stride = row.steps.div_ceil(u64::from(req.frames)).max(1);
    let dt = session.world().config().solver.dt.to_f64();
    let (mut k, mut shots) = (0u64, Vec::new());
    let mut last = None;
    let end = session.tap_watched(None, &mut |w| {
        let shot = || Shot {
            frame: Frame::of(w, req.colouring, req.forces),
            time: k as f64 * dt,
        };
        if k % stride == 0 {
            shots.push(shot());
            last = None;
        } else {
            last = Some(shot());
        }
        k += 1;
    })?;
    shots.extend(last);
    let TapEnd::Tap(rec) = end else {
        return Err(RunError::Failed(format!(
            "tap {} did not replay (the schedule ended)",
            req.tap
        )));
    };
    if rec.hash.to_string() != row.hash {
        return Err(RunError::Failed(format!(
            "the replay of tap {} ended on state {} but taps.csv has {}: this build does not reproduce the run (another polytap version or build?)",
            req.tap, rec.hash, row.hash
        )));
    }
    let caption = |s: &Shot, view: &View| {
        vec![
            format!(
                "{} × {}: tap {}, Γ = {} ({})",
                scene.particles.count,
                super::shape_label(scene.shape_kind()),
                req.tap,
                crate::protocol::schedule::format_gamma(rec.gamma),
                rec.branch.name()
            ),
            format!("t = {:.2} √(r/g)   φ = {:.4}", s.time, s.frame.phi),
            legend(view),
        ]
    };
    let (view, size) = layout(&shots, req.colouring);
    // The frames are held in memory (RGB, then indexed): refuse a movie that would not fit.
    let bytes = shots.len() as u64 * u64::from(size.0) * u64::from(size.1) * 4;
    if bytes > MAX_MOVIE_BYTES {
        let most = MAX_MOVIE_BYTES / (u64::from(size.0) * u64::from(size.1) * 4);
        return Err(RunError::Input(format!(
            "--frames {}: {} frames of {}×{} px need {} MB of memory (allowed: at most {most} frames of this view)",
            req.frames,
            shots.len(),
            size.0,
            size.1,
            bytes / 1_000_000
        )));
    }
    register_font();
    let fail = |e: String| RunError::Failed(format!("cannot draw {}: {e}", req.out.display()));
    let mut images = Vec::with_capacity(shots.len());
    for s in &shots {
        let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            paint(
                &root,
                &s.frame,
                &view,
                &caption(s, &view),
                CAPTION_PX,
                false,
            )
            .map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        images.push(buf);
    }
    // The temporary's path is absolute (ffmpeg never takes it for an option).
    let staged = crate::outpath::Staged::create(target)?;
    let written = if req.out.extension().is_some_and(|e| e == "mp4") {
        encode_mp4(staged.path(), &images, size, req.fps)
    } else {
        encode_apng(staged.path(), &images, size, req.fps)
    };
    written.map_err(fail)?;
    staged.commit()?;
    Ok(Movie {
        frames: shots.len(),
        steps: rec.steps,
        size,
        from_tap: from,
        bytes: std::fs::metadata(&req.out).map_or(0, |m| m.len()),
    })
}

/// The most memory a movie's frames may take (RGB and indexed copies): 2 GB.
const MAX_MOVIE_BYTES: u64 = 2_000_000_000;

/// The caption's font size in a movie, in pixels.
const CAPTION_PX: u32 = 15;

/// The view every frame shares: the box's whole width, from just below the lowest floor to
/// above the highest particle of the tap, at most 640 px each way unless that would be under
/// 4 px per unit (a box wider or a tap higher than 160 units),
/// at least 340 px wide (for the caption), an even size (for the MP4 encoder); the colour
/// scale is the tap's fastest particle.
fn layout(shots: &[Shot], colouring: Colouring) -> (View, (u32, u32)) {
    let width = shots[0].frame.width;
    let bottom = shots
        .iter()
        .map(|s| s.frame.floor)
        .fold(f64::INFINITY, f64::min)
        - 0.5;
    let top = shots
        .iter()
        .map(|s| s.frame.floor + s.frame.top)
        .fold(f64::NEG_INFINITY, f64::max)
        + 2.5;
    let scale = (640.0 / width).min(640.0 / (top - bottom)).max(4.0);
    let even = |v: f64| ((v.ceil() as u32) + 1) & !1;
    let caption = 3 * (CAPTION_PX + 6) + 10;
    let size = (
        even(width * scale + 40.0).max(340),
        even((top - bottom) * scale + 20.0 + f64::from(caption)),
    );
    let value_max = shots
        .iter()
        .map(|s| s.frame.max_value())
        .fold(0.0, f64::max)
        .max(1e-9);
    let force_unit = {
        let f: Vec<f64> = shots.iter().map(|s| s.frame.mean_force()).collect();
        f.iter().sum::<f64>() / f.len() as f64
    };
    (
        View {
            scale,
            bottom,
            colouring,
            value_max,
            force_unit,
        },
        size,
    )
}

/// The palette index of "unchanged since the last frame" (transparent, blended over it).
const UNCHANGED: u8 = 255;

/// The movie's palette: its 255 most frequent colours (ties by colour, so the bytes do not
/// depend on hashing), every other colour — the anti-aliased edges and text — mapped to the
/// nearest of them. The frames are flat fills, so this costs no visible detail and makes the
/// file about a third of RGB's.
fn quantise(images: &[Vec<u8>]) -> (Vec<u8>, Vec<Vec<u8>>) {
    use std::collections::HashMap;
    let mut count: HashMap<[u8; 3], u64> = HashMap::new();
    for img in images {
        for px in img.chunks_exact(3) {
            *count.entry([px[0], px[1], px[2]]).or_default() += 1;
        }
    }
    let mut by_use: Vec<([u8; 3], u64)> = count.into_iter().collect();
    by_use.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let palette: Vec<[u8; 3]> = by_use
        .iter()
        .take(usize::from(UNCHANGED))
        .map(|c| c.0)
        .collect();
    let mut index: HashMap<[u8; 3], u8> = palette
        .iter()
        .enumerate()
        .map(|(i, c)| (*c, i as u8))
        .collect();
    let nearest = |c: [u8; 3]| {
        let d = |p: &[u8; 3]| {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
                .sum::<i32>()
        };
        (0..palette.len())
            .min_by_key(|&i| (d(&palette[i]), i))
            .expect("a frame has pixels") as u8
    };
    let frames = images
        .iter()
        .map(|img| {
            img.chunks_exact(3)
                .map(|px| {
                    let c = [px[0], px[1], px[2]];
                    *index.entry(c).or_insert_with(|| nearest(c))
                })
                .collect()
        })
        .collect();
    let mut palette = palette.concat();
    palette.resize(3 * 256, 0);
    (palette, frames)
}

/// An animated PNG (APNG) of indexed colour ([`quantise`]): every frame `1/fps` s, the last
/// one held for a second, looping. After the first frame each frame is the rectangle where it
/// differs from the one before, its unchanged pixels transparent and blended over it (long
/// runs of one index, which deflate to almost nothing).
fn encode_apng(path: &Path, images: &[Vec<u8>], size: (u32, u32), fps: u32) -> Result<(), String> {
    let (palette, images) = quantise(images);
    let mut trns = vec![255u8; 256];
    trns[usize::from(UNCHANGED)] = 0;
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Indexed);
    enc.set_palette(palette);
    enc.set_trns(trns);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    enc.set_animated(images.len() as u32, 0)
        .map_err(|e| e.to_string())?;
    enc.set_frame_delay(1, fps as u16)
        .map_err(|e| e.to_string())?;
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    let e = |e: png::EncodingError| e.to_string();
    let (width, height) = (size.0 as usize, size.1 as usize);
    for (i, img) in images.iter().enumerate() {
        if i + 1 == images.len() {
            w.set_frame_delay(1, 1).map_err(e)?;
        }
        if i == 0 {
            w.write_image_data(img).map_err(e)?;
            continue;
        }
        let prev = &images[i - 1];
        let changed = |p: usize| img[p] != prev[p];
        let rows: Vec<usize> = (0..height)
            .filter(|&y| (0..width).any(|x| changed(y * width + x)))
            .collect();
        let cols: Vec<usize> = (0..width)
            .filter(|&x| rows.iter().any(|&y| changed(y * width + x)))
            .collect();
        let (x0, x1, y0, y1) = match (cols.first(), cols.last(), rows.first(), rows.last()) {
            (Some(&x0), Some(&x1), Some(&y0), Some(&y1)) => (x0, x1, y0, y1),
            _ => (0, 0, 0, 0), // nothing changed: one transparent pixel
        };
        let mut part = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = y * width + x;
                part.push(if changed(p) { img[p] } else { UNCHANGED });
            }
        }
        w.set_frame_position(0, 0).map_err(e)?;
        w.set_frame_dimension((x1 - x0 + 1) as u32, (y1 - y0 + 1) as u32)
            .map_err(e)?;
        w.set_frame_position(x0 as u32, y0 as u32).map_err(e)?;
        w.set_blend_op(png::BlendOp::Over).map_err(e)?;
        w.write_image_data(&part).map_err(e)?;
    }
    w.finish().map_err(e)
}

/// An MP4 (H.264 by ffmpeg's default, yuv420p so every player takes it).
fn encode_mp4(path: &Path, images: &[Vec<u8>], size: (u32, u32), fps: u32) -> Result<(), String> {
    let mut child = std::process::Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
        ])
        .arg(format!("{}x{}", size.0, size.1))
        .args([
            "-r",
            &fps.to_string(),
            "-i",
            "-",
            "-pix_fmt",
            "yuv420p",
            "-f",
            "mp4",
        ])
        .arg(path)
        .stdin(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start ffmpeg: {e}"))?;
    {
        let mut stdin = child.stdin.take().expect("piped");
        for img in images {
            stdin
                .write_all(img)
                .map_err(|e| format!("ffmpeg stopped reading: {e}"))?;
        }
    }
    let status = child.wait().map_err(|e| e.to_string())?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("ffmpeg failed ({status})"))
    }
}
