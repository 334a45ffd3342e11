//! The Γ schedule: the list of tap intensities, each held for a number of taps, with the
//! branch (decreasing or increasing Γ) each level belongs to.
//!
//! Levels are computed in `Fx` from the scene's decimals (`from − k·step` with integer `k`,
//! exact integer arithmetic), so the same scene gives the same Γ values in both scalars and
//! on every machine; they are printed with four decimals.

use crate::num::{Fx, Scalar};
use core::fmt;

/// Which way Γ was moving when a level was reached.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Branch {
    Down,
    Up,
}

impl Branch {
    pub fn name(self) -> &'static str {
        match self {
            Branch::Down => "down",
            Branch::Up => "up",
        }
    }
    pub fn parse(s: &str) -> Option<Branch> {
        match s {
            "down" => Some(Branch::Down),
            "up" => Some(Branch::Up),
            _ => None,
        }
    }
}

impl fmt::Display for Branch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One level of the schedule.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Level {
    pub gamma: Fx,
    pub branch: Branch,
}

/// The expanded schedule: levels, taps per level, and how many of each level's last taps are
/// averaged.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    pub levels: Vec<Level>,
    pub taps_per_level: u64,
    pub average_last: u64,
}

impl Schedule {
    pub fn total_taps(&self) -> u64 {
        self.levels.len() as u64 * self.taps_per_level
    }

    /// The level and the 1-based position within it of global tap `tap` (1-based).
    pub fn locate(&self, tap: u64) -> (usize, u64) {
        let i = (tap - 1) / self.taps_per_level;
        (i as usize, (tap - 1) % self.taps_per_level + 1)
    }

    /// Whether tap number `within` (1-based) of a level is among the averaged ones.
    pub fn is_averaged(&self, within: u64) -> bool {
        within > self.taps_per_level - self.average_last
    }

    /// The largest Γ of the schedule.
    pub fn max_gamma(&self) -> Fx {
        self.levels
            .iter()
            .map(|l| l.gamma)
            .max()
            .unwrap_or(Fx::ZERO)
    }

    /// A ramp: `from`, `from − step`, … down to the last value ≥ `to` (within a hundredth of a
    /// step), then, if `back`, up again through the same values from the lowest to `from`, so
    /// both branches are measured on the same Γ grid (the lowest and highest values are visited
    /// once on each branch).
    /// A step that rounds to zero gives the single level `from` (scene validation refuses
    /// such steps; this keeps the loop finite regardless).
    pub fn ramp(from: Fx, to: Fx, step: Fx, back: bool) -> Vec<Level> {
        let mut levels = Vec::new();
        let slack = step * Fx::from_ratio(1, 100);
        let mut k = 0;
        loop {
            if k > 0 && step <= Fx::ZERO {
                break;
            }
            let g = from - step * Fx::from_int(k);
            if g < to - slack {
                break;
            }
            levels.push(Level {
                gamma: g,
                branch: Branch::Down,
            });
            k += 1;
        }
        if back {
            let down: Vec<Fx> = levels.iter().map(|l| l.gamma).collect();
            levels.extend(down.into_iter().rev().map(|gamma| Level {
                gamma,
                branch: Branch::Up,
            }));
        }
        levels
    }

    /// Explicit levels; each level's branch is whether Γ went down or up to reach it (the first
    /// level takes the direction of the second; a repeated value keeps the previous branch).
    pub fn explicit(values: &[Fx]) -> Vec<Level> {
        let mut out: Vec<Level> = Vec::with_capacity(values.len());
        for (i, &g) in values.iter().enumerate() {
            let branch = if i == 0 {
                match values.get(1) {
                    Some(&next) if next > g => Branch::Up,
                    _ => Branch::Down,
                }
            } else if g < values[i - 1] {
                Branch::Down
            } else if g > values[i - 1] {
                Branch::Up
            } else {
                out[i - 1].branch
            };
            out.push(Level { gamma: g, branch });
        }
        out
    }
}

/// Γ as printed in outputs: four decimals of the exact Q32.32 value.
pub fn format_gamma(g: Fx) -> String {
    format!("{:.4}", g.to_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(x: f64) -> Fx {
        Fx::from_f64(x)
    }

    #[test]
    fn the_paper_ramp_has_two_hundred_levels_of_250_taps() {
        let levels = Schedule::ramp(fx(15.0), fx(0.15), fx(0.15), true);
        assert_eq!(levels.len(), 200);
        let s = Schedule {
            levels,
            taps_per_level: 250,
            average_last: 150,
        };
        assert_eq!(s.total_taps(), 50_000);
        assert_eq!(format_gamma(s.levels[0].gamma), "15.0000");
        assert_eq!(format_gamma(s.levels[99].gamma), "0.1500");
        assert_eq!(s.levels[99].branch, Branch::Down);
        assert_eq!(format_gamma(s.levels[100].gamma), "0.1500");
        assert_eq!(s.levels[100].branch, Branch::Up);
        assert_eq!(format_gamma(s.levels[199].gamma), "15.0000");
        assert_eq!(s.locate(1), (0, 1));
        assert_eq!(s.locate(250), (0, 250));
        assert_eq!(s.locate(251), (1, 1));
        assert!(!s.is_averaged(100) && s.is_averaged(101));
    }

    /// A step that rounds to zero in Q32.32 (1e-12 < 2⁻³²) cannot loop forever: one level.
    #[test]
    fn a_ramp_whose_step_rounds_to_zero_has_one_level() {
        let levels = Schedule::ramp(fx(0.0), fx(0.0), fx(1e-12), false);
        assert_eq!(levels.len(), 1);
        assert_eq!(Schedule::ramp(fx(2.0), fx(0.0), Fx::ZERO, true).len(), 2);
    }

    #[test]
    fn explicit_levels_get_their_branch_from_the_direction_of_travel() {
        let v: Vec<Fx> = [5.0, 3.0, 3.0, 4.0, 6.0].iter().map(|&x| fx(x)).collect();
        let b: Vec<Branch> = Schedule::explicit(&v).iter().map(|l| l.branch).collect();
        assert_eq!(
            b,
            [
                Branch::Down,
                Branch::Down,
                Branch::Down,
                Branch::Up,
                Branch::Up
            ]
        );
        let b: Vec<Branch> = Schedule::explicit(&[fx(1.0), fx(2.0)])
            .iter()
            .map(|l| l.branch)
            .collect();
        assert_eq!(b, [Branch::Up, Branch::Up]);
    }
}
