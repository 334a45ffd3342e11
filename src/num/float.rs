//! `f64` as a [`Scalar`]: the numerical reference for the speed/accuracy study. IEEE-754
//! arithmetic without fused multiply-add is reproducible on one platform and build; it is not
//! promised across platforms, compilers or libm versions (it uses no libm in the step).
#![allow(clippy::float_arithmetic)]

use super::Scalar;

impl Scalar for f64 {
    #[cfg(target_arch = "x86_64")]
    type Sse2 = super::simd::sse2::F64Sse2;
    #[cfg(target_arch = "x86_64")]
    type Avx2 = super::simd::avx2::F64Avx2;
    #[cfg(not(target_arch = "x86_64"))]
    type Sse2 = super::wide::Wide<f64>;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx2 = super::wide::Wide<f64>;

    const NAME: &'static str = "f64";
    const BIT_REPRODUCIBLE: bool = false;
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const HALF: Self = 0.5;
    const TWO: Self = 2.0;
    const PI: Self = core::f64::consts::PI;
    const EPSILON: Self = f64::EPSILON;
    const QUARTER: Self = 0.25;
    const FRAC_1_SQRT_2: Self = core::f64::consts::FRAC_1_SQRT_2;
    const TAYLOR: [Self; 8] = [
        1.0 / 2.0,
        1.0 / 12.0,
        1.0 / 30.0,
        1.0 / 56.0,
        1.0 / 6.0,
        1.0 / 20.0,
        1.0 / 42.0,
        1.0 / 72.0,
    ];

    #[inline]
    fn from_int(i: i32) -> Self {
        i as f64
    }
    fn from_ratio(num: i64, den: i64) -> Self {
        num as f64 / den as f64
    }
    #[inline]
    fn from_q62(bits: i64) -> Self {
        // 2^-62 is a power of two: the scaling is exact, only the i64 -> f64 rounding remains.
        bits as f64 * (1.0 / 4_611_686_018_427_387_904.0)
    }
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn to_q32_bits(self) -> i64 {
        <crate::num::Fx as Scalar>::from_f64(self).to_bits()
    }
    #[inline]
    fn to_le_bytes(self) -> [u8; 8] {
        self.to_bits().to_le_bytes()
    }
    #[inline]
    fn from_le_bytes(bytes: [u8; 8]) -> Self {
        f64::from_bits(u64::from_le_bytes(bytes))
    }
    fn parse_exact(text: &str) -> Option<Self> {
        text.parse().ok()
    }
    #[inline]
    fn sqrt(self) -> Self {
        if self <= 0.0 { 0.0 } else { f64::sqrt(self) }
    }
    #[inline]
    fn divide(self, rhs: Self) -> Self {
        self / rhs
    }
    #[inline]
    fn floor_to_i64(self) -> i64 {
        self.floor() as i64
    }
}
