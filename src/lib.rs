//! polytap: a bit-reproducible 2D rigid-body engine in fixed-point arithmetic, built for one
//! job — the tapping protocol of Carlevaro & Pugnaloni, "Steady state of tapped granular
//! polygons" — and for regenerating that paper's figures exactly.
#![deny(clippy::float_arithmetic)]

pub mod broadphase;
pub mod cli;
pub mod closed_form;
pub mod collide;
pub mod config;
pub mod contact;
pub mod container;
pub mod estimate;
#[doc(hidden)]
pub mod fuzzing;
pub mod golden;
pub mod measure;
pub mod num;
pub mod protocol;
pub mod report;
pub mod reproduce;
pub mod rng;
pub mod run;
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
