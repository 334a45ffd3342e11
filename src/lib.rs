//! polytap: a bit-reproducible 2D rigid-body engine in fixed-point arithmetic, built for one
//! job — the tapping protocol of Carlevaro & Pugnaloni, "Steady state of tapped granular
//! polygons" — and for regenerating that paper's figures exactly.
#![deny(clippy::float_arithmetic)]

/// `println!` for polytap's own output: a closed or full stdout ends the process with one line
/// on stderr and exit 1 (`cli::say_line`), never a panic.
macro_rules! say {
    ($($t:tt)*) => { $crate::cli::say_line(format_args!($($t)*)) };
}

pub mod broadphase;
pub mod cli;
pub mod closed_form;
pub mod collide;
pub mod config;
pub mod constraint;
pub mod contact;
pub mod container;
pub mod estimate;
#[doc(hidden)]
pub mod fuzzing;
pub mod golden;
pub mod measure;
pub mod num;
pub mod progress;
pub mod protocol;
pub mod report;
pub mod reproduce;
pub mod rng;
pub mod run;
pub mod rundir;
pub mod scene;
pub mod scenes;
pub mod shape;
pub mod slurm;
pub mod soft;
pub mod solver;
pub mod state;
pub mod sweep;
pub mod tradeoff;
pub mod world;
