//! `Fx`: Q32.32 fixed point, the engine's default scalar: a thin wrapper of
//! `fixed::types::I32F32` that keeps its representation, conversions and formatting and
//! replaces its multiplication and division with equal but cheaper ones (below). All of its
//! arithmetic is integer arithmetic, so every build on every platform produces the same bits.
//!
//! # The multiplication
//!
//! `fixed` forms `a · (b << 32)` as a full 128 × 128-bit product and keeps its high half
//! (three multiply instructions, a double shift and the carries on x86-64); `Fx` forms the
//! 64 × 64 → 128-bit product `a · b` (one `imul`) and shifts it right by 32. Both are
//! `⌊a·b / 2³²⌋` exactly, so the bits are the same; so is the overflow rule (the result must
//! fit 64 bits; checked by a debug assertion, which the `checked` test profile turns on, as
//! `fixed` does). Division likewise keeps `fixed`'s bits through a cheaper instruction
//! sequence ([`div_bits`]). Measured on 500 hexagons (`examples/profile_step`, fastest of 4
//! alternating runs; the numbers are in the message of the commit that made this change): the
//! two together cut a step by ≈ 35 % with the soft step and ≈ 20 % with the 2.x solver; the
//! paper protocol's estimate fell by 19–22 % together with the soft step's batches
//! (docs/performance.md).

use super::Scalar;
use core::fmt;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use fixed::types::I32F32;

/// Q32.32 fixed point: 32 integer bits (range ±2 147 483 648) and 32 fractional bits
/// (resolution 2⁻³² ≈ 2.3 × 10⁻¹⁰).
#[derive(Copy, Clone, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct Fx(I32F32);

impl Fx {
    pub const ZERO: Fx = Fx(I32F32::ZERO);
    pub const ONE: Fx = Fx(I32F32::ONE);
    pub const PI: Fx = Fx(I32F32::PI);
    pub const FRAC_1_SQRT_2: Fx = Fx(I32F32::FRAC_1_SQRT_2);
    /// The smallest positive value, 2⁻³².
    pub const DELTA: Fx = Fx(I32F32::DELTA);

    /// The value whose raw Q32.32 bits are `bits` (`bits / 2³²`).
    #[inline(always)]
    pub const fn from_bits(bits: i64) -> Fx {
        Fx(I32F32::from_bits(bits))
    }

    #[inline(always)]
    pub const fn to_bits(self) -> i64 {
        self.0.to_bits()
    }

    /// `fixed`'s conversion (integers exactly; floats rounded to nearest, ties to even).
    /// A value that does not fit panics with debug assertions on and wraps without them; a
    /// non-finite float always panics.
    #[inline]
    pub fn from_num<T: fixed::traits::ToFixed>(v: T) -> Fx {
        Fx(I32F32::from_num(v))
    }

    /// `fixed`'s conversion, saturating outside the range.
    #[inline]
    pub fn saturating_from_num<T: fixed::traits::ToFixed>(v: T) -> Fx {
        Fx(I32F32::saturating_from_num(v))
    }

    #[inline]
    pub fn to_num<T: fixed::traits::FromFixed>(self) -> T {
        self.0.to_num()
    }

    /// `fixed`'s square root (correctly rounded down); panics on a negative value.
    #[inline]
    pub fn sqrt(self) -> Fx {
        Fx(self.0.sqrt())
    }
}

impl fmt::Display for Fx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl fmt::Debug for Fx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl Add for Fx {
    type Output = Fx;
    #[inline(always)]
    fn add(self, o: Fx) -> Fx {
        Fx(self.0 + o.0)
    }
}

impl Sub for Fx {
    type Output = Fx;
    #[inline(always)]
    fn sub(self, o: Fx) -> Fx {
        Fx(self.0 - o.0)
    }
}

impl Neg for Fx {
    type Output = Fx;
    #[inline(always)]
    fn neg(self) -> Fx {
        Fx(-self.0)
    }
}

impl Mul for Fx {
    type Output = Fx;
    /// `⌊a·b / 2³²⌋` from one 64 × 64 → 128-bit product (see the module docs).
    #[inline(always)]
    fn mul(self, o: Fx) -> Fx {
        let p = (self.to_bits() as i128 * o.to_bits() as i128) >> 32;
        debug_assert!(p == p as i64 as i128, "overflow");
        Fx::from_bits(p as i64)
    }
}

impl Div for Fx {
    type Output = Fx;
    /// `fixed`'s division: `a·2³² / b` rounded toward zero; panics on a zero divisor.
    #[inline]
    fn div(self, o: Fx) -> Fx {
        Fx::from_bits(div_bits(self.to_bits(), o.to_bits()))
    }
}

/// The bits of `a / b` in Q32.32: `a·2³² / b` rounded toward zero, as `fixed` computes it with
/// a 128-bit division (a call into the compiler's software routine). Here the magnitudes go
/// through one 128 ÷ 64-bit hardware division on x86-64 whenever the quotient fits 64 bits
/// (always, unless the result overflows), and through the 128-bit division otherwise and on
/// other targets. Both are exact, so the bits are `fixed`'s (tested against it); the
/// overflow rule is too (a debug assertion).
#[inline]
fn div_bits(a: i64, b: i64) -> i64 {
    assert!(b != 0, "division by zero");
    let (ua, ub) = (a.unsigned_abs(), b.unsigned_abs());
    let negative = (a < 0) != (b < 0);
    let q = quotient(ua, ub);
    let signed = if negative { -(q as i128) } else { q as i128 };
    debug_assert!(signed == signed as i64 as i128, "overflow");
    signed as i64
}

/// `⌊ua·2³² / ub⌋` for `ub > 0` (up to 96 bits).
#[inline]
fn quotient(ua: u64, ub: u64) -> u128 {
    let (hi, lo) = (ua >> 32, ua << 32);
    #[cfg(target_arch = "x86_64")]
    if hi < ub {
        let q: u64;
        // SAFETY: `div` divides rdx:rax by the operand and faults only for a zero divisor or
        // a quotient of more than 64 bits; `ub > 0` and `hi < ub` exclude both. It touches no
        // memory.
        unsafe {
            core::arch::asm!(
                "div {d}",
                d = in(reg) ub,
                inout("rax") lo => q,
                inout("rdx") hi => _,
                options(pure, nomem, nostack),
            );
        }
        return q as u128;
    }
    ((hi as u128) << 64 | lo as u128) / ub as u128
}

impl AddAssign for Fx {
    #[inline(always)]
    fn add_assign(&mut self, o: Fx) {
        *self = *self + o;
    }
}

impl SubAssign for Fx {
    #[inline(always)]
    fn sub_assign(&mut self, o: Fx) {
        *self = *self - o;
    }
}

impl MulAssign for Fx {
    #[inline(always)]
    fn mul_assign(&mut self, o: Fx) {
        *self = *self * o;
    }
}

/// `num/den` for small positive integers, rounded to nearest, usable in constants.
pub(crate) const fn ratio(num: i64, den: i64) -> Fx {
    Fx::from_bits((((num as i128) << 32) + (den as i128) / 2).div_euclid(den as i128) as i64)
}

impl Scalar for Fx {
    #[cfg(target_arch = "x86_64")]
    type Sse2 = super::simd::sse2::FxSse2;
    #[cfg(target_arch = "x86_64")]
    type Avx2 = super::simd::avx2::FxAvx2;
    #[cfg(not(target_arch = "x86_64"))]
    type Sse2 = super::wide::Wide<Fx>;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx2 = super::wide::Wide<Fx>;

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

    fn parse_exact(text: &str) -> Option<Self> {
        text.parse::<I32F32>().ok().map(Fx)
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

    /// Raw Q32.32 values to test arithmetic on: the edges, then `n` xorshift values shifted
    /// right by 0 to `max_shift − 1` bits (magnitudes from about `2^(64 − max_shift)` to `2^63`).
    fn sample_bits(seed: u64, n: usize, max_shift: u64) -> Vec<i64> {
        let mut xs = vec![0i64, 1, -1, 2, -2, -3, 7, i32::MAX as i64, i32::MIN as i64];
        xs.extend([1 << 32, -(1 << 32), (1 << 40) + 12345, -(1 << 40) - 777]);
        xs.extend([0x7fff_ffff_ffff, i64::MAX, i64::MIN + 1]);
        let mut r = seed;
        for _ in 0..n {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            xs.push((r as i64) >> (r % max_shift));
        }
        xs
    }

    #[test]
    fn multiplication_has_fixeds_bits() {
        // Edge values and a spread of magnitudes and signs, against `fixed`'s own product
        // (pairs whose product overflows are skipped: both panic in the checked profile).
        let xs = sample_bits(0x9e37_79b9_7f4a_7c15, 2000, 40);
        let mut checked = 0;
        for &a in &xs {
            for &b in xs.iter().step_by(7) {
                let want = I32F32::from_bits(a).checked_mul(I32F32::from_bits(b));
                let Some(want) = want else { continue };
                assert_eq!(
                    (Fx::from_bits(a) * Fx::from_bits(b)).to_bits(),
                    want.to_bits()
                );
                checked += 1;
            }
        }
        assert!(checked > 100_000, "{checked}");
        assert_eq!((Fx::ZERO * Fx::from_bits(i64::MIN)).to_bits(), 0);
    }

    #[test]
    fn division_has_fixeds_bits() {
        let xs = sample_bits(0x2545_f491_4f6c_dd1d, 3000, 62);
        let mut checked = 0;
        for &a in &xs {
            for &b in xs.iter().step_by(5) {
                let Some(want) = I32F32::from_bits(a).checked_div(I32F32::from_bits(b)) else {
                    continue;
                };
                assert_eq!(
                    (Fx::from_bits(a) / Fx::from_bits(b)).to_bits(),
                    want.to_bits()
                );
                checked += 1;
            }
        }
        assert!(checked > 1_000_000, "{checked}");
        // The quotient that needs more than 64 bits before the sign (the hardware path's edge).
        assert_eq!(quotient(1 << 32, 1), 1 << 64);
        assert_eq!(div_bits(i64::MIN, 1 << 32), i64::MIN);
    }

    #[test]
    fn multiplication_rounds_toward_negative_infinity() {
        let tiny = Fx::from_bits(1);
        assert_eq!((tiny * Fx::HALF).to_bits(), 0);
        assert_eq!(((-tiny) * Fx::HALF).to_bits(), -1);
    }
}
