//! polytap's peers (README.md): `bench`, the speed bench against rapier2d and Box2D v3, and
//! `fidelity` / `fidelity-report`, the φ(Γ) comparison against Box2D 2.3.1, the paper's engine.
#![allow(clippy::float_arithmetic)]

mod bench;
mod box2d231;
mod fidelity;

use clap::{Parser, Subcommand};
use polytap::shape::ShapeKind;
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "polytap against other engines, in the same run")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Cost per tap and per step, overlaps and φ: polytap, rapier2d and Box2D v3 (RESULTS.md).
    Bench {
        /// Shapes: numbers of sides or "disk", comma-separated.
        #[arg(long, default_value = "3,4,6,8,disk", value_delimiter = ',', value_parser = shape)]
        shapes: Vec<ShapeKind>,
        /// Taps per engine, averaged (after settling).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        taps: u64,
        /// The vector path of polytap's rows ("auto", "avx2", "sse2" or "scalar"), e.g. sse2
        /// beside Box2D v3's SSE2 build; the rows marked "vector paths off" always run the
        /// scalar path.
        #[arg(long, default_value = "auto", value_parser = vector_path)]
        polytap_path: VectorPath,
    },
    /// φ(Γ) descents in Box2D 2.3.1 and in polytap, one CSV per engine × shape × seed
    /// (FIDELITY.md). Resumes: runs already on disk are skipped.
    Fidelity {
        /// Engine labels: "box2d[:sleep=off,ccd=off,warm=off]" and
        /// "polytap[:scene.key=value,...]", separated by ";".
        #[arg(long, default_value = "box2d;polytap", value_delimiter = ';')]
        engines: Vec<String>,
        #[arg(long, default_value = "3,5,6,14,disk", value_delimiter = ',', value_parser = shape)]
        shapes: Vec<ShapeKind>,
        /// Placement seeds, comma-separated.
        #[arg(long, default_value = "1,2,3", value_delimiter = ',')]
        seeds: Vec<u64>,
        /// The Γ levels, in order.
        #[arg(long, default_value = "8,5,3.5,2,1", value_delimiter = ',')]
        levels: Vec<f64>,
        /// Taps per level.
        #[arg(long, default_value_t = 30)]
        taps: usize,
        #[arg(long, default_value = "fidelity-runs")]
        out: PathBuf,
        /// Runs at a time.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
    },
    /// Compare every engine under --out with the reference, level by level.
    FidelityReport {
        #[arg(long, default_value = "fidelity-runs")]
        out: PathBuf,
        #[arg(long, default_value = "box2d")]
        reference: String,
        /// The last taps of each level that are averaged.
        #[arg(long, default_value_t = 20)]
        keep: usize,
    },
}

fn shape(s: &str) -> Result<ShapeKind, String> {
    if s == "disk" {
        return Ok(ShapeKind::Disk);
    }
    s.parse::<u8>()
        .ok()
        .filter(|n| (3..=64).contains(n))
        .map(ShapeKind::Polygon)
        .ok_or_else(|| format!("{s:?}: a number of sides 3..=64, or disk"))
}

/// A `--polytap-path` value: a path, or `None` for "auto".
#[derive(Clone, Copy, Debug)]
struct VectorPath(Option<polytap::num::simd::Path>);

fn vector_path(s: &str) -> Result<VectorPath, String> {
    polytap::num::simd::Path::parse(s).map(VectorPath).ok_or_else(|| {
        format!(
            "{s:?} is not a vector path (allowed: {})",
            polytap::num::simd::PATH_NAMES
        )
    })
}

fn main() {
    let result = match Cli::parse().command {
        Command::Bench {
            shapes,
            taps,
            polytap_path,
        } => {
            bench::bench(&shapes, taps as usize, polytap_path.0);
            Ok(())
        }
        Command::Fidelity {
            engines,
            shapes,
            seeds,
            levels,
            taps,
            out,
            jobs,
        } => fidelity::run(&fidelity::Plan {
            engines,
            shapes,
            seeds,
            levels,
            taps,
            out,
            jobs,
        }),
        Command::FidelityReport {
            out,
            reference,
            keep,
        } => fidelity::report(&out, &reference, keep).map(|r| print!("{r}")),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
