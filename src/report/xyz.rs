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

/// The largest extended XYZ file `export` writes (it is built in memory): 4 GiB.
pub const MAX_XYZ_BYTES: u64 = 4 << 30;
/// A particle line's length, generously (they are 90 to 130 bytes), for the size estimate.
const BYTES_PER_PARTICLE: u64 = 130;
/// A frame's count and comment lines, generously.
const BYTES_PER_FRAME: u64 = 400;

/// Write every stored state of the run in `run` (or only the taps in `taps`) to `out`. The
/// number of frames written. `taps` must be distinct stored taps, and the file's estimated
/// size at most [`MAX_XYZ_BYTES`]; both are checked before any state is read.
pub fn export(run: &Path, taps: Option<&[u64]>, out: &Path) -> Result<usize, RunError> {
    let target = crate::outpath::file_target(out, "--xyz")?;
    let stored = states::read(run)?;
    let chosen = chosen_taps(&stored.taps(), taps)?;
    let scene = crate::rundir::read_scene(run)?;
    check_size(chosen.len(), scene.particles.count)?;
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

/// The taps to export: all of `stored`, or `taps`, which must not name a tap twice nor more
/// taps than are stored (whether each is stored is checked when it is read).
fn chosen_taps(stored: &[u64], taps: Option<&[u64]>) -> Result<Vec<u64>, RunError> {
    let Some(taps) = taps else {
        return Ok(stored.to_vec());
    };
    if taps.len() > stored.len() {
        return Err(RunError::Input(format!(
            "--taps lists {} taps, but the run stores {} (allowed: distinct stored taps, at most {})",
            taps.len(),
            stored.len(),
            stored.len()
        )));
    }
    let mut seen = std::collections::BTreeSet::new();
    if let Some(t) = taps.iter().find(|&&t| !seen.insert(t)) {
        return Err(RunError::Input(format!(
            "--taps lists tap {t} more than once (allowed: distinct stored taps)"
        )));
    }
    Ok(taps.to_vec())
}

/// Refuse an export whose file would exceed [`MAX_XYZ_BYTES`] (estimated from the frame and
/// particle counts), before any state is read.
fn check_size(frames: usize, particles: i64) -> Result<(), RunError> {
    let frames = frames as u64;
    let particles = u64::try_from(particles).unwrap_or(0);
    let bytes = particles
        .saturating_mul(BYTES_PER_PARTICLE)
        .saturating_add(BYTES_PER_FRAME)
        .saturating_mul(frames);
    if bytes > MAX_XYZ_BYTES {
        return Err(RunError::Input(format!(
            "the export would be about {:.1} GiB ({frames} frames × {particles} particles × ~{BYTES_PER_PARTICLE} B; allowed: at most {} GiB): choose fewer --taps",
            bytes as f64 / f64::from(1u32 << 30),
            MAX_XYZ_BYTES >> 30
        )));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_must_be_distinct_and_no_more_than_stored() {
        let stored = [0, 1, 2, 3];
        assert_eq!(chosen_taps(&stored, None).unwrap(), stored);
        assert_eq!(chosen_taps(&stored, Some(&[3, 0])).unwrap(), [3, 0]);
        let e = chosen_taps(&stored, Some(&[0, 2, 0]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("tap 0 more than once"), "{e}");
        let e = chosen_taps(&stored, Some(&[0; 5])).unwrap_err().to_string();
        assert!(e.contains("lists 5 taps, but the run stores 4"), "{e}");
    }

    #[test]
    fn an_export_above_4_gib_is_refused_before_reading() {
        // 30 particles × 1000 frames is 4.3 MB; 150 particles × 250 000 frames is ~4.6 GiB.
        assert!(check_size(1000, 30).is_ok());
        assert!(check_size(200_000, 150).is_ok());
        let e = check_size(250_000, 150).unwrap_err().to_string();
        assert!(
            e.contains("at most 4 GiB") && e.contains("250000 frames"),
            "{e}"
        );
        let e = check_size(usize::MAX, i64::MAX).unwrap_err().to_string();
        assert!(e.contains("at most 4 GiB"), "{e}");
    }
}
