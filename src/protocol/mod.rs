//! The tapping protocol: preparation (random placement, settling), taps, the Γ schedule.
//! Drives a `World` and never reaches into its internals; measurement reads the world after
//! each tap.

pub mod deposition;
pub mod schedule;
pub mod tap;
