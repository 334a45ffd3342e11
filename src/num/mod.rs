//! Numbers: the [`Scalar`] trait and its two implementations, [`Fx`] (Q32.32 fixed point, the
//! default and the only bit-reproducible one) and `f64` (a numerical reference for the
//! speed/accuracy study), plus the small linear algebra built on them ([`Vec2`], [`Rot`]) and
//! integer-only trigonometry for set-up ([`trig`]).
//!
//! # The number contract
//!
//! Everything the engine does inside a step is `+ - *` and comparisons on a `Scalar`.
//! Division and square root exist (`divide`, `recip`, `sqrt`) but are slow in `Fx`, so they are
//! kept out of per-iteration loops: the solver precomputes inverse masses and effective masses
//! once per step. In `Fx`:
//!
//! - addition and subtraction are exact (integer addition of the raw bits);
//! - multiplication rounds toward negative infinity (the `fixed` crate's rule: the 128-bit
//!   product is shifted right by 32), so `(-a) * b` can differ from `-(a * b)` by one ulp;
//!   code that must be sign-symmetric works on magnitudes or canonicalises argument order;
//! - overflow panics in the `checked` test profile (overflow checks + debug assertions) and
//!   wraps in `release`; the world's bounds check keeps state far inside the range, see the
//!   number-contract table in ARCHITECTURE.md.
//!
//! Floats may cross into a fixed-point computation only through the named boundary
//! [`Scalar::from_f64`] (scene loading: a decimal in a TOML file becomes the nearest Q32.32
//! value, a deterministic conversion) and leave it only through [`Scalar::to_f64`] (reports).

mod float;
mod fx;
pub mod rot;
pub mod simd;
pub mod trig;
pub mod vec2;
pub mod wide;

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Mul, MulAssign, Neg, Sub, SubAssign};

pub use fx::Fx;
pub use rot::Rot;
pub use vec2::Vec2;

/// A real-number representation the engine can run on.
///
/// Implemented by [`Fx`] (Q32.32, bit-reproducible everywhere) and `f64` (reproducible on one
/// platform and build only). The engine is generic over it; nothing in the step names a
/// concrete type.
pub trait Scalar:
    Copy
    + PartialEq
    + PartialOrd
    + Debug
    + Display
    + Default
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Short name used in scene files, reports and the determinism fingerprint.
    const NAME: &'static str;
    /// Whether results are bit-identical across platforms and builds.
    const BIT_REPRODUCIBLE: bool;
    const ZERO: Self;
    const ONE: Self;
    const HALF: Self;
    const TWO: Self;
    /// π, correctly rounded to the representation.
    const PI: Self;
    /// The smallest positive step of the representation near 1 (2⁻³² for `Fx`, 2⁻⁵² for f64).
    const EPSILON: Self;
    /// 1/4.
    const QUARTER: Self;
    /// 1/√2, correctly rounded.
    const FRAC_1_SQRT_2: Self;
    /// The Horner factors of the small-angle Taylor series used by [`Rot::integrate`]:
    /// 1/2, 1/12, 1/30, 1/56 (cosine) and 1/6, 1/20, 1/42, 1/72 (sine), each correctly rounded.
    const TAYLOR: [Self; 8];

    /// Four lanes of this scalar in SSE2 registers (`num/simd/sse2.rs`; `Wide<Self>` on
    /// targets other than x86-64).
    type Sse2: wide::Lanes<S = Self>;
    /// Four lanes of this scalar in one AVX2 register (`num/simd/avx2.rs`; `Wide<Self>` on
    /// targets other than x86-64). Only ever run after `simd::active` found AVX2.
    type Avx2: wide::Lanes<S = Self>;

    /// Exact conversion of a small integer.
    fn from_int(i: i32) -> Self;
    /// `num / den`, rounded to nearest. Set-up only (uses division).
    fn from_ratio(num: i64, den: i64) -> Self;
    /// A value given as a signed Q2.62 integer (`bits / 2^62`), rounded to nearest with ties
    /// away from zero, so `from_q62(-b) == -from_q62(b)`. Used for trigonometric tables.
    fn from_q62(bits: i64) -> Self;
    /// The named float boundary: the nearest representable value (scene loading).
    fn from_f64(x: f64) -> Self;
    /// For measurement and reports only.
    fn to_f64(self) -> f64;
    /// The nearest Q32.32 value's raw bits (identity for `Fx`; no float in the `Fx` path).
    fn to_q32_bits(self) -> i64;
    /// The raw representation as 8 little-endian bytes, for the canonical state hash.
    fn to_le_bytes(self) -> [u8; 8];
    /// Inverse of [`Scalar::to_le_bytes`].
    fn from_le_bytes(bytes: [u8; 8]) -> Self;
    /// The value a decimal written by `Display` stands for: `Display` prints the shortest
    /// decimal that this reads back to the same bits (Q32.32: `fixed`'s round-to-nearest
    /// parse; f64: Rust's). `None` for text that is not a number in range. Files only.
    fn parse_exact(text: &str) -> Option<Self>;

    /// Square root of a non-negative value (0 for negative input). Not for inner loops in `Fx`.
    fn sqrt(self) -> Self;
    /// `self / rhs`. Slow in `Fx`: set-up and per-step work only, never per iteration.
    fn divide(self, rhs: Self) -> Self;
    /// `1 / self`. Same caveat as [`Scalar::divide`].
    fn recip(self) -> Self {
        Self::ONE.divide(self)
    }
    /// Largest integer not greater than `self`, saturating to the `i64` range.
    fn floor_to_i64(self) -> i64;

    #[inline]
    fn abs(self) -> Self {
        if self < Self::ZERO { -self } else { self }
    }
    #[inline]
    fn min(self, other: Self) -> Self {
        if other < self { other } else { self }
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        if other > self { other } else { self }
    }
    #[inline]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    /// Multiply by a small integer (exact in `Fx` unless it overflows).
    #[inline]
    fn mul_int(self, k: i32) -> Self {
        self * Self::from_int(k)
    }
    /// `self * self`.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
}

/// Which scalar a scene or run uses (the engine is monomorphised for each).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ScalarKind {
    /// Q32.32 fixed point, bit-reproducible on every platform and build.
    Fixed,
    /// IEEE-754 binary64; a same-platform reference only.
    F64,
}

impl ScalarKind {
    /// "fixed" or "f64", as scene files write it.
    pub fn name(self) -> &'static str {
        match self {
            ScalarKind::Fixed => <Fx as Scalar>::NAME,
            ScalarKind::F64 => <f64 as Scalar>::NAME,
        }
    }

    /// The scalar a name means; `None` for anything but "fixed" and "f64".
    pub fn parse(name: &str) -> Option<ScalarKind> {
        [ScalarKind::Fixed, ScalarKind::F64]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// What a scene file allows for `scalar`.
pub const SCALAR_NAMES: &str = "\"fixed\" or \"f64\"";

impl serde::Serialize for ScalarKind {
    fn serialize<Z: serde::Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
        s.serialize_str(self.name())
    }
}

/// Only the two names; anything else is refused with what is allowed.
impl<'de> serde::Deserialize<'de> for ScalarKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = ScalarKind;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(f, "scalar: {SCALAR_NAMES}")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ScalarKind, E> {
                ScalarKind::parse(v).ok_or_else(|| {
                    E::custom(format!(
                        "scalar: {v:?} is not a scalar (allowed: {SCALAR_NAMES})"
                    ))
                })
            }
        }
        d.deserialize_str(V)
    }
}
