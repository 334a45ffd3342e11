//! The allowed range of every numeric parameter, in one table: the scene validation
//! (`scene.rs`, on the file's decimals) and the engine's own check (`config.rs`, on the
//! `Scalar` values a world is built from) both read their bounds from [`RANGES`], so the
//! two cannot disagree about a parameter they both see.
//!
//! Rules that relate two parameters (a skin at most a quarter of the radius, a contact margin
//! at most the radius, gravity pointing down, a box wider than a particle, the mass and step
//! floors derived from Q32.32's resolution) are not ranges; `scene.rs` checks them after
//! these, each with its reason, and names them in its messages.

use crate::num::Scalar;

/// A closed or half-open interval `lo ≤ v ≤ hi` (`lo < v ≤ hi` when `lo_open`).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Range {
    /// The key as a scene file spells it (`solver.dt`), which every message names.
    pub key: &'static str,
    pub lo: f64,
    pub hi: f64,
    pub lo_open: bool,
    /// Whether the value is a whole number (iteration counts, particle counts).
    pub integer: bool,
    /// Said after the interval in a message (e.g. what the paper uses), or "".
    pub note: &'static str,
}

const fn closed(key: &'static str, lo: f64, hi: f64) -> Range {
    Range {
        key,
        lo,
        hi,
        lo_open: false,
        integer: false,
        note: "",
    }
}

const fn positive(key: &'static str, hi: f64) -> Range {
    Range {
        key,
        lo: 0.0,
        hi,
        lo_open: true,
        integer: false,
        note: "",
    }
}

const fn whole(key: &'static str, lo: f64, hi: f64) -> Range {
    Range {
        key,
        lo,
        hi,
        lo_open: false,
        integer: true,
        note: "",
    }
}

const PI: f64 = core::f64::consts::PI;
const TWO_20: f64 = 1_048_576.0;

/// Every range, by key. The order is the order a scene is checked in.
pub const RANGES: &[Range] = &[
    whole("particles.count", 1.0, 100_000.0),
    closed("particles.radius", 1.0 / 1024.0, 1024.0),
    positive("particles.density", 1000.0),
    positive("box.width", 100_000.0),
    positive("box.height", 100_000.0),
    closed("box.wall_skin", 0.0, 1.0),
    closed("gravity.x", -1000.0, 1000.0),
    closed("gravity.y", -1000.0, 1000.0),
    closed("materials.particle_particle.friction", 0.0, 100.0),
    closed("materials.particle_particle.restitution", 0.0, 1.0),
    closed("materials.particle_wall.friction", 0.0, 100.0),
    closed("materials.particle_wall.restitution", 0.0, 1.0),
    Range {
        note: "the paper uses 0.0353553",
        ..positive("solver.dt", 1.0)
    },
    whole("solver.velocity_iterations", 1.0, 1000.0),
    whole("solver.position_iterations", 0.0, 1000.0),
    closed("solver.linear_slop", 0.0, 10.0),
    closed("solver.baumgarte", 0.0, 1.0),
    closed("solver.max_linear_correction", 0.0, 10.0),
    closed("solver.restitution_threshold", 0.0, 10.0),
    closed("solver.contact_margin", 0.0, 10.0),
    positive("solver.max_translation", 100.0),
    Range {
        note: "π",
        ..positive("solver.max_rotation", PI)
    },
    whole("solver.substeps", 1.0, 64.0),
    closed("solver.contact_hertz", 0.0, 1000.0),
    closed("solver.damping_ratio", 0.0, 1000.0),
    positive("solver.contact_speed", 1000.0),
    closed("solver.push_out_slop", 0.0, 10.0),
    closed("rest.linear", 0.0, 1000.0),
    closed("rest.angular", 0.0, 1000.0),
    closed("rest.duration", 0.0, 1000.0),
    whole("preparation.settle_step_cap", 1.0, 100_000_000.0),
    whole("protocol.taps_per_level", 1.0, 100_000_000.0),
    whole("protocol.average_last", 1.0, 100_000_000.0),
    whole("protocol.step_cap", 1.0, 100_000_000.0),
    whole("protocol.checkpoint_every", 1.0, 100_000_000.0),
    whole("output.states.every", 1.0, 100_000_000.0),
    closed("protocol.ramp.from", 0.0, 1000.0),
    closed("protocol.ramp.to", 0.0, 1000.0),
    // Below 10⁻⁶ a step is not resolved by the schedule's Q32.32 Γ values (2⁻³² ≈ 2.3·10⁻¹⁰
    // would round to 0 and the ramp would never advance).
    closed("protocol.ramp.step", 1e-6, 1000.0),
    closed("protocol.levels", 0.0, 1000.0),
    Range {
        note: "derived from gravity, the box and the largest Γ",
        ..positive("bounds.max_speed", TWO_20)
    },
    Range {
        note: "derived from gravity, the box and the largest Γ",
        ..positive("bounds.max_angular_speed", TWO_20)
    },
];

/// The range of `key`. Every key the validators ask for is in [`RANGES`] (a unit test asks
/// for each); an unknown key is a programming error.
pub fn range(key: &str) -> &'static Range {
    RANGES
        .iter()
        .find(|r| r.key == key)
        .unwrap_or_else(|| panic!("no range for {key}"))
}

impl Range {
    /// Whether the decimal `v` is inside (NaN and infinities never are).
    pub fn holds(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        v.is_finite() && above && v <= self.hi
    }

    /// Whether the engine value `v` is inside, comparing in `S` against the bounds as `S`
    /// rounds them (so `max_rotation = π` passes in Q32.32, whose π is 2⁻³⁴ above f64's).
    pub fn holds_in<S: Scalar>(&self, v: S) -> bool {
        let (lo, hi) = (S::from_f64(self.lo), S::from_f64(self.hi));
        let above = if self.lo_open { v > lo } else { v >= lo };
        above && v <= hi
    }

    /// A whole number inside.
    pub fn holds_int(&self, v: i64) -> bool {
        // The bounds are whole numbers below 2⁵³, exact in f64 and in i64.
        let (lo, hi) = (self.lo as i64, self.hi as i64);
        v >= lo && v <= hi
    }

    /// What is allowed, as a message says it: "1 to 1000", "0 < value ≤ 100 (π)".
    pub fn allowed(&self) -> String {
        let show = |x: f64| {
            if x == PI {
                "π".to_string()
            } else if x == TWO_20 {
                "2^20".to_string()
            } else {
                num(x)
            }
        };
        let interval = if self.lo_open {
            format!("0 < value ≤ {}", show(self.hi))
        } else {
            format!("{} to {}", show(self.lo), show(self.hi))
        };
        if self.note.is_empty() || self.note == "π" {
            interval
        } else {
            format!("{interval}; {}", self.note)
        }
    }
}

/// A number as a person reads it: `1e300` and `1e-10` in exponent form (never 301 digits or
/// a rounded 0), everything else as Rust prints it. (The scene's messages use it too.)
#[allow(clippy::float_arithmetic)]
pub fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Fx;

    #[test]
    fn keys_are_unique_and_intervals_nonempty() {
        for (i, r) in RANGES.iter().enumerate() {
            assert!(r.lo < r.hi, "{}", r.key);
            assert!(
                RANGES[i + 1..].iter().all(|o| o.key != r.key),
                "{} twice",
                r.key
            );
            if r.integer {
                assert_eq!(r.lo.fract(), 0.0, "{}", r.key);
                assert_eq!(r.hi.fract(), 0.0, "{}", r.key);
            }
        }
    }

    #[test]
    fn the_bounds_hold_as_their_interval_says() {
        let dt = range("solver.dt");
        assert!(!dt.holds(0.0) && dt.holds(1e-9) && dt.holds(1.0) && !dt.holds(1.0 + 1e-12));
        assert!(!dt.holds(f64::NAN) && !dt.holds(f64::INFINITY));
        assert!(!dt.holds_in(Fx::ZERO) && dt.holds_in(Fx::ONE));
        let rot = range("solver.max_rotation");
        assert!(
            rot.holds_in(Fx::PI),
            "Q32.32's π is the bound as Q32.32 rounds it"
        );
        assert!(rot.holds(PI) && !rot.holds(3.2));
        let it = range("solver.velocity_iterations");
        assert!(!it.holds_int(0) && it.holds_int(1) && it.holds_int(1000) && !it.holds_int(1001));
        assert_eq!(it.allowed(), "1 to 1000");
        assert_eq!(dt.allowed(), "0 < value ≤ 1; the paper uses 0.0353553");
        assert_eq!(rot.allowed(), "0 < value ≤ π");
    }
}
