//! The tapping protocol: preparation (random placement, settling), taps, the Γ schedule, and
//! the [`session::Session`] that drives them in order without I/O. Drives a `World` and never
//! reaches into its internals; measurement reads the world after each tap.

pub mod deposition;
pub mod schedule;
pub mod session;
pub mod tap;
