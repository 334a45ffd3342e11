//! `Fx`: Q32.32 fixed point (`fixed::types::I32F32`), the engine's default scalar. All of its
//! arithmetic is integer arithmetic, so every build on every platform produces the same bits.

use super::Scalar;

/// Q32.32 fixed point: 32 integer bits (range ±2 147 483 648) and 32 fractional bits
/// (resolution 2⁻³² ≈ 2.3 × 10⁻¹⁰).
pub type Fx = fixed::types::I32F32;

/// `num/den` for small positive integers, rounded to nearest, usable in constants.
pub(crate) const fn ratio(num: i64, den: i64) -> Fx {
    Fx::from_bits((((num as i128) << 32) + (den as i128) / 2).div_euclid(den as i128) as i64)
}

impl Scalar for Fx {
    const NAME: &'static str = "fixed";
    const BIT_REPRODUCIBLE: bool = true;
    const ZERO: Self = Fx::ZERO;
    const ONE: Self = Fx::ONE;
    const HALF: Self = Fx::from_bits(1 << 31);
    const TWO: Self = Fx::from_bits(2 << 32);
    const PI: Self = Fx::PI;
    const EPSILON: Self = Fx::DELTA;
    const QUARTER: Self = Fx::from_bits(1 << 30);
    const FRAC_1_SQRT_2: Self = Fx::FRAC_1_SQRT_2;
    const TAYLOR: [Self; 8] = [
        ratio(1, 2),
        ratio(1, 12),
        ratio(1, 30),
        ratio(1, 56),
        ratio(1, 6),
        ratio(1, 20),
        ratio(1, 42),
        ratio(1, 72),
    ];

    #[inline]
    fn from_int(i: i32) -> Self {
        Fx::from_bits((i as i64) << 32)
    }

    fn from_ratio(num: i64, den: i64) -> Self {
        assert!(den != 0, "from_ratio: zero denominator");
        // Round half away from zero on the magnitude so the result is sign-symmetric.
        let neg = (num < 0) != (den < 0);
        let (n, d) = ((num as i128).unsigned_abs(), (den as i128).unsigned_abs());
        let q = ((n << 32) + d / 2) / d;
        let q = i64::try_from(q).expect("from_ratio: result outside the Q32.32 range");
        Fx::from_bits(if neg { -q } else { q })
    }

    #[inline]
    fn from_q62(bits: i64) -> Self {
        let mag = bits.unsigned_abs();
        let r = ((mag + (1 << 29)) >> 30) as i64;
        Fx::from_bits(if bits < 0 { -r } else { r })
    }

    fn from_f64(x: f64) -> Self {
        if x.is_nan() {
            Fx::ZERO
        } else {
            // Rounds to nearest, ties to even; saturates outside the range. Scene validation
            // rejects out-of-range values before they get here.
            Fx::saturating_from_num(x)
        }
    }

    #[inline]
    fn to_f64(self) -> f64 {
        self.to_num::<f64>()
    }

    #[inline]
    fn to_q32_bits(self) -> i64 {
        self.to_bits()
    }

    #[inline]
    fn to_le_bytes(self) -> [u8; 8] {
        self.to_bits().to_le_bytes()
    }

    #[inline]
    fn from_le_bytes(bytes: [u8; 8]) -> Self {
        Fx::from_bits(i64::from_le_bytes(bytes))
    }

    #[inline]
    fn sqrt(self) -> Self {
        if self <= Fx::ZERO {
            Fx::ZERO
        } else {
            Fx::sqrt(self)
        }
    }

    #[inline]
    fn divide(self, rhs: Self) -> Self {
        self / rhs
    }

    #[inline]
    fn floor_to_i64(self) -> i64 {
        self.to_bits() >> 32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_q62_is_sign_symmetric_and_rounds_to_nearest() {
        for bits in [
            0i64,
            1,
            (1 << 29) - 1,
            1 << 29,
            (1 << 30) + (1 << 29),
            1 << 62,
            12345678901234567,
        ] {
            assert_eq!(Fx::from_q62(-bits), -Fx::from_q62(bits));
        }
        assert_eq!(Fx::from_q62(1 << 62), Fx::ONE);
        assert_eq!(Fx::from_q62((1 << 29) - 1).to_bits(), 0);
        assert_eq!(Fx::from_q62(1 << 29).to_bits(), 1);
    }

    #[test]
    fn from_ratio_rounds_to_nearest_symmetrically() {
        assert_eq!(Fx::from_ratio(1, 2), Fx::HALF);
        assert_eq!(Fx::from_ratio(-1, 3), -Fx::from_ratio(1, 3));
        assert_eq!(Fx::from_ratio(1, 3).to_bits(), 1431655765); // round(2^32 / 3)
        assert_eq!(Fx::from_ratio(2, 3).to_bits(), 2863311531); // round(2^33 / 3)
    }

    #[test]
    fn newton_rsqrt_matches_the_square_root_to_a_few_ulp() {
        use crate::num::vec2::rsqrt_1_8;
        for i in 0..=7000 {
            let q = Fx::ONE + Fx::from_ratio(i, 1000);
            if q >= Fx::from_int(8) {
                break;
            }
            let y = rsqrt_1_8(q);
            // y·√q = 1 to a few ulp.
            let err = (y * y * q - Fx::ONE).abs();
            assert!(
                err <= Fx::from_bits(16),
                "q = {q}: y = {y}, y²q − 1 = {err}"
            );
        }
    }

    #[test]
    fn multiplication_rounds_toward_negative_infinity() {
        let tiny = Fx::from_bits(1);
        assert_eq!((tiny * Fx::HALF).to_bits(), 0);
        assert_eq!(((-tiny) * Fx::HALF).to_bits(), -1);
    }
}
