//! polytap: a bit-reproducible 2D rigid-body engine in fixed-point arithmetic, built for one
//! job — the tapping protocol of Carlevaro & Pugnaloni, "Steady state of tapped granular
//! polygons" — and for regenerating that paper's figures exactly.
#![deny(clippy::float_arithmetic)]

/// `println!` for polytap's own output: a closed or full stdout ends the process with one line
/// on stderr and exit 1 (`cli::say_line`), never a panic.
#[cfg(feature = "app")]
macro_rules! say {
    ($($t:tt)*) => { $crate::cli::say_line(format_args!($($t)*)) };
}

/// `eprintln!` for polytap's messages: a stderr that cannot be written (full, closed) is
/// ignored — there is nowhere left to report it — never a panic (`cli::warn_line`).
#[cfg(feature = "app")]
macro_rules! warn {
    ($($t:tt)*) => { $crate::cli::warn_line(format_args!($($t)*)) };
}

#[cfg(feature = "app")]
pub mod bounded;
pub mod broadphase;
#[cfg(feature = "app")]
pub mod cli;
#[cfg(feature = "app")]
pub mod closed_form;
pub mod collide;
pub mod config;
pub mod constraint;
pub mod contact;
pub mod container;
#[cfg(feature = "app")]
pub mod error;
#[cfg(feature = "app")]
pub mod estimate;
#[doc(hidden)]
pub mod fuzzing;
#[cfg(feature = "app")]
pub mod golden;
pub mod measure;
pub mod num;
#[cfg(feature = "app")]
pub mod outpath;
#[cfg(feature = "app")]
pub mod progress;
pub mod protocol;
pub mod ranges;
#[cfg(feature = "app")]
pub mod report;
#[cfg(feature = "app")]
pub mod reproduce;
pub mod rng;
#[cfg(feature = "app")]
pub mod run;
#[cfg(feature = "app")]
pub mod rundir;
pub mod scene;
pub mod scenes;
pub mod shape;
#[cfg(feature = "app")]
pub mod slurm;
pub mod soft;
pub mod solver;
pub mod state;
#[cfg(feature = "app")]
pub mod sweep;
#[cfg(feature = "app")]
pub mod tradeoff;
pub mod world;
