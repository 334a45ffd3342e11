//! polytap: a bit-reproducible 2D rigid-body engine in fixed-point arithmetic, built for one
//! job — the tapping protocol of Carlevaro & Pugnaloni, "Steady state of tapped granular
//! polygons" — and for regenerating that paper's figures exactly.
#![deny(clippy::float_arithmetic)]

pub mod collide;
#[doc(hidden)]
pub mod fuzzing;
pub mod num;
pub mod shape;
