//! The one random number generator: PCG32 (O'Neill's `pcg32`, XSH-RR output on a 64-bit LCG
//! with a selectable stream), implemented here so the algorithm is pinned to this file and
//! its reference vectors (tested below against the published `pcg32-demo` output) rather than
//! to a crate version. Used only at preparation (placement, orientations); seeds come from
//! the scene.

use crate::num::{Fx, Scalar};

/// PCG32 state: the LCG state and its (odd) increment.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

const MULTIPLIER: u64 = 6_364_136_223_846_793_005;

impl Pcg32 {
    /// `pcg32_srandom_r(seed, stream)`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut r = Pcg32 {
            state: 0,
            inc: (stream << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(seed);
        r.next_u32();
        r
    }

    /// `pcg32_random_r`.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(MULTIPLIER).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    pub fn next_u64(&mut self) -> u64 {
        let hi = self.next_u32() as u64;
        let lo = self.next_u32() as u64;
        (hi << 32) | lo
    }

    /// Uniform in [0, 1) with 32 random bits: exactly a Q32.32 fraction, so the same value
    /// in every scalar.
    pub fn unit_fx(&mut self) -> Fx {
        Fx::from_bits(self.next_u32() as i64)
    }

    /// Uniform in [lo, hi) in the scalar `S`, from one 32-bit draw (through `Fx`, so a fixed
    /// and an f64 world prepared from the same seed start from the same values up to the
    /// f64 rounding of each product).
    pub fn uniform<S: Scalar>(&mut self, lo: S, hi: S) -> S {
        let u = S::from_q62((self.next_u32() as i64) << 30);
        lo + (hi - lo) * u
    }

    /// The raw state, for the canonical state hash and checkpoints.
    pub fn to_parts(&self) -> (u64, u64) {
        (self.state, self.inc)
    }

    pub fn from_parts(state: u64, inc: u64) -> Self {
        Pcg32 {
            state,
            inc: inc | 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs of the reference implementation's demo, `pcg32-demo` in
    /// pcg-c-basic: `pcg32_srandom_r(&rng, 42u, 54u)`.
    #[test]
    fn matches_the_reference_demo_output() {
        let mut r = Pcg32::new(42, 54);
        let got: Vec<u32> = (0..6).map(|_| r.next_u32()).collect();
        assert_eq!(
            got,
            [
                0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e
            ]
        );
    }

    #[test]
    fn unit_values_are_in_range_and_identical_across_scalars() {
        let mut a = Pcg32::new(7, 1);
        let mut b = a.clone();
        for _ in 0..1000 {
            let x: Fx = a.uniform(Fx::ZERO, Fx::ONE);
            let y: f64 = b.uniform(0.0, 1.0);
            assert!(x >= Fx::ZERO && x < Fx::ONE);
            assert_eq!(x.to_f64(), y);
        }
    }
}
