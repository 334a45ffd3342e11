//! Extended XYZ export of a run's stored states (`polytap export RUN --xyz OUT`), the one
//! writer of that format: one frame per stored tap, which OVITO, ASE and most particle
//! viewers read as a trajectory.
//!
//! Each frame is the particle count, a comment line of `key=value` pairs, and one line per
//! particle:
//!
//! ```text
//! 30
//! Lattice="8 0 0 0 14.2 0 0 0 1" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:sides:I:1:angle:R:1:orientation:R:4 Time=4 tap=4 gamma=2.0000 branch=down phi=0.6199943012 pbc="F F F"
//! X 6.694722038 0.824453796 0 0.000000000 0.000000000 0 1 5 -1.2558365044 0 0 -0.587461373 0.809252207
//! ```
//!
//! `species` is `X` for every particle (ASE's dummy element, so ASE reads the file too; a run
//! has one shape, which `sides` — 0 for a disk — and `radius` give); positions are relative to the
//! box's floor (the cell's origin is the bottom-left corner of the box, which is `box_width`
//! wide; the cell reaches 2 radii above the highest particle centre of any frame); z is 0.
//! `orientation` is the unit quaternion (x, y, z, w) of the rotation by `angle` about z —
//! OVITO's `Orientation` — so a polygon shape given to the particle type turns with its
//! particle. `Time` is the tap number.
#![allow(clippy::float_arithmetic)]

use crate::rundir::RunError;
use crate::rundir::states::{self, StoredState};
use std::path::Path;

/// Write every stored state of the run in `run` (or only the taps in `taps`) to `out`. The
/// number of frames written.
pub fn export(run: &Path, taps: Option<&[u64]>, out: &Path) -> Result<usize, RunError> {
    let target = crate::outpath::file_target(out, "--xyz")?;
    let stored = states::read(run)?;
    let chosen: Vec<u64> = match taps {
        Some(t) => t.to_vec(),
        None => stored.taps(),
    };
    let frames: Vec<StoredState> = chosen
        .iter()
        .map(|&t| stored.state(t))
        .collect::<Result<_, _>>()?;
    if frames.is_empty() {
        return Err(RunError::Input(format!(
            "{}: no state is stored yet (the run stopped before its deposit settled)",
            run.display()
        )));
    }
    let scene = crate::rundir::read_scene(run)?;
    let r = scene.particles.radius;
    let height = frames
        .iter()
        .flat_map(|f| f.bodies.iter().map(move |b| b.y - f.row.box_y))
        .fold(0.0, f64::max)
        + 2.0 * r;
    let width = scene.container.width;
    let mut text = String::new();
    for f in &frames {
        text.push_str(&frame(f, width, height, r));
    }
    crate::outpath::write_atomic(&target, text.as_bytes())?;
    Ok(frames.len())
}

/// One frame of extended XYZ.
fn frame(f: &StoredState, width: f64, height: f64, radius: f64) -> String {
    let row = &f.row;
    let mut s = format!(
        "{}\nLattice=\"{width} 0 0 0 {height:.6} 0 0 0 1\" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:sides:I:1:angle:R:1:orientation:R:4 Time={} tap={} gamma={:.4} branch={} phi={:.10} pbc=\"F F F\"\n",
        f.bodies.len(),
        row.tap,
        row.tap,
        row.gamma,
        row.branch,
        row.phi
    );
    for b in &f.bodies {
        let half = 0.5 * b.angle;
        s.push_str(&format!(
            "X {:.9} {:.9} 0 {:.9} {:.9} 0 {radius} {} {:.10} 0 0 {:.9} {:.9}\n",
            b.x,
            b.y - row.box_y,
            b.vx,
            b.vy,
            b.sides,
            b.angle,
            half.sin(),
            half.cos()
        ));
    }
    s
}
