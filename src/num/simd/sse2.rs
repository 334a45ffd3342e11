//! The SSE2 path (x86-64's baseline, so it needs no detection): four lanes in two 128-bit
//! registers, for `Fx` ([`FxSse2`]) and `f64` ([`F64Sse2`]).
//!
//! # The Q32.32 product in 32-bit pieces
//!
//! `Fx`'s product is `⌊a·b / 2³²⌋` of the signed 128-bit `a·b`, kept to 64 bits (two's
//! complement, as its `imul` and shift keep it). `pmuludq` multiplies unsigned 32-bit halves
//! into 64 bits, so the operands are first biased to unsigned: `aᵘ = a + 2⁶³` (the top bit
//! flipped), `aᵘ = aₕ·2³² + aₗ` with both halves unsigned. Then `a·b = aᵘbᵘ − 2⁶³(aᵘ + bᵘ) + 2¹²⁶`,
//! and since `2⁶³(aᵘ + bᵘ)` and `2¹²⁶` are multiples of 2³² (the latter of 2⁹⁶, which vanishes
//! mod 2⁶⁴ after the shift), per lane, exactly and wrapping:
//!
//! ```text
//! p₀ = aₗbₗ, p₁ = aₕbₗ, p₂ = aₗbₕ, p₃ = aₕbₕ              (four pmuludq)
//! ⌊a·b / 2³²⌋ = (p₀ >> 32) + p₁ + p₂ + (p₃ << 32) − (aᵘ << 31) − (bᵘ << 31)   (mod 2⁶⁴)
//! ```
//!
//! (the floor only touches the one term below 2³²). The bias and the shifted halves of an
//! operand used in several products are computed once (the compiler shares them).
//!
//! Signed 64-bit comparisons are not in SSE2 (`pcmpgtq` is SSE4.2): `a > b` is
//! `aₕ > bₕ (signed) or (aₕ = bₕ and aₗ > bₗ (unsigned))` from 32-bit compares.
#![allow(unused_unsafe)]
#![allow(clippy::float_arithmetic)]

use super::{verify, verify_mask};
use crate::num::Fx;
use crate::num::wide::{LANES, Lanes, Wide, WideMask};
use core::arch::x86_64::*;
use core::ops::{Add, Mul, Neg, Sub};

/// Four `Fx` in two SSE2 registers (lanes 0–1, 2–3).
#[derive(Copy, Clone, Debug)]
pub struct FxSse2([__m128i; 2]);

/// Four `f64` in two SSE2 registers (lanes 0–1, 2–3).
#[derive(Copy, Clone, Debug)]
pub struct F64Sse2([__m128d; 2]);

/// A mask of [`FxSse2`]: all ones per true lane.
#[derive(Copy, Clone, Debug)]
pub struct MaskI([__m128i; 2]);

/// A mask of [`F64Sse2`].
#[derive(Copy, Clone, Debug)]
pub struct MaskD([__m128d; 2]);

/// `[e(0), e(1)]` for the two registers of four lanes, written out (no closure between a
/// pass and its intrinsics).
macro_rules! pair {
    (|$i:ident| $e:expr) => {
        [
            {
                let $i = 0;
                $e
            },
            {
                let $i = 1;
                $e
            },
        ]
    };
}

// ---- Fx primitives, two lanes -------------------------------------------------------------

#[inline(always)]
fn mul2(a: __m128i, b: __m128i) -> __m128i {
    unsafe {
        let bias = _mm_set1_epi64x(i64::MIN);
        let (au, bu) = (_mm_xor_si128(a, bias), _mm_xor_si128(b, bias));
        let ah = _mm_srli_epi64::<32>(au);
        let bh = _mm_srli_epi64::<32>(bu);
        let p0 = _mm_mul_epu32(au, bu);
        let p1 = _mm_mul_epu32(ah, bu);
        let p2 = _mm_mul_epu32(au, bh);
        let p3 = _mm_mul_epu32(ah, bh);
        let corr = _mm_add_epi64(_mm_slli_epi64::<31>(au), _mm_slli_epi64::<31>(bu));
        _mm_sub_epi64(
            _mm_add_epi64(
                _mm_add_epi64(_mm_srli_epi64::<32>(p0), _mm_add_epi64(p1, p2)),
                _mm_slli_epi64::<32>(p3),
            ),
            corr,
        )
    }
}

/// Signed 64-bit `a > b` per lane, from 32-bit compares.
#[inline(always)]
fn gt2(a: __m128i, b: __m128i) -> __m128i {
    unsafe {
        let hi_gt = _mm_cmpgt_epi32(a, b);
        let eq = _mm_cmpeq_epi32(a, b);
        let flip = _mm_set1_epi64x(0x8000_0000);
        let lo_gt = _mm_cmpgt_epi32(_mm_xor_si128(a, flip), _mm_xor_si128(b, flip));
        let r = _mm_or_si128(hi_gt, _mm_and_si128(eq, _mm_shuffle_epi32::<0xA0>(lo_gt)));
        _mm_shuffle_epi32::<0xF5>(r)
    }
}

#[inline(always)]
fn sel2(m: __m128i, a: __m128i, b: __m128i) -> __m128i {
    unsafe { _mm_or_si128(_mm_and_si128(m, a), _mm_andnot_si128(m, b)) }
}

#[inline(always)]
fn not2(m: __m128i) -> __m128i {
    unsafe { _mm_xor_si128(m, _mm_set1_epi32(-1)) }
}

impl FxSse2 {
    #[inline(always)]
    fn bits(self) -> [i64; LANES] {
        let mut out = [0i64; LANES];
        unsafe {
            _mm_storeu_si128(out.as_mut_ptr() as *mut __m128i, self.0[0]);
            _mm_storeu_si128(out.as_mut_ptr().add(2) as *mut __m128i, self.0[1]);
        }
        out
    }

    #[inline(always)]
    fn from_ptr(p: *const i64) -> Self {
        // SAFETY (callers): `p` points to four readable i64.
        unsafe {
            FxSse2([
                _mm_loadu_si128(p as *const __m128i),
                _mm_loadu_si128(p.add(2) as *const __m128i),
            ])
        }
    }

    #[inline(always)]
    fn to_ptr(self, p: *mut i64) {
        // SAFETY (callers): `p` points to four writable i64.
        unsafe {
            _mm_storeu_si128(p as *mut __m128i, self.0[0]);
            _mm_storeu_si128(p.add(2) as *mut __m128i, self.0[1]);
        }
    }
}

impl MaskI {
    #[inline(always)]
    fn flags(self) -> [bool; LANES] {
        let mut out = [0i64; LANES];
        unsafe {
            _mm_storeu_si128(out.as_mut_ptr() as *mut __m128i, self.0[0]);
            _mm_storeu_si128(out.as_mut_ptr().add(2) as *mut __m128i, self.0[1]);
        }
        out.map(|x| x != 0)
    }
}

impl Add for FxSse2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let r = FxSse2(pair!(|i| unsafe { _mm_add_epi64(self.0[i], o.0[i]) }));
        verify(r.lanes(), |l| self.lanes()[l] + o.lanes()[l], "Fx add");
        r
    }
}

impl Sub for FxSse2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let r = FxSse2(pair!(|i| unsafe { _mm_sub_epi64(self.0[i], o.0[i]) }));
        verify(r.lanes(), |l| self.lanes()[l] - o.lanes()[l], "Fx sub");
        r
    }
}

impl Mul for FxSse2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let r = FxSse2(pair!(|i| mul2(self.0[i], o.0[i])));
        verify(r.lanes(), |l| self.lanes()[l] * o.lanes()[l], "Fx mul");
        r
    }
}

impl Neg for FxSse2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let r = FxSse2(pair!(|i| unsafe {
            _mm_sub_epi64(_mm_setzero_si128(), self.0[i])
        }));
        verify(r.lanes(), |l| -self.lanes()[l], "Fx neg");
        r
    }
}

impl Lanes for FxSse2 {
    type S = Fx;
    type Mask = MaskI;

    #[inline(always)]
    fn splat(s: Fx) -> Self {
        let v = unsafe { _mm_set1_epi64x(s.to_bits()) };
        FxSse2([v, v])
    }
    #[inline(always)]
    fn load(w: &Wide<Fx>) -> Self {
        FxSse2::from_ptr(w.0.as_ptr() as *const i64)
    }
    #[inline(always)]
    fn store(self, w: &mut Wide<Fx>) {
        self.to_ptr(w.0.as_mut_ptr() as *mut i64)
    }
    #[inline(always)]
    fn load_row(r: &[Fx; LANES]) -> Self {
        FxSse2::from_ptr(r.as_ptr() as *const i64)
    }
    #[inline(always)]
    fn store_row(self, r: &mut [Fx; LANES]) {
        self.to_ptr(r.as_mut_ptr() as *mut i64)
    }
    #[inline(always)]
    fn transpose(m: [Self; 4]) -> [Self; 4] {
        let [FxSse2(r0), FxSse2(r1), FxSse2(r2), FxSse2(r3)] = m;
        unsafe {
            [
                FxSse2([
                    _mm_unpacklo_epi64(r0[0], r1[0]),
                    _mm_unpacklo_epi64(r2[0], r3[0]),
                ]),
                FxSse2([
                    _mm_unpackhi_epi64(r0[0], r1[0]),
                    _mm_unpackhi_epi64(r2[0], r3[0]),
                ]),
                FxSse2([
                    _mm_unpacklo_epi64(r0[1], r1[1]),
                    _mm_unpacklo_epi64(r2[1], r3[1]),
                ]),
                FxSse2([
                    _mm_unpackhi_epi64(r0[1], r1[1]),
                    _mm_unpackhi_epi64(r2[1], r3[1]),
                ]),
            ]
        }
    }
    #[inline(always)]
    fn lanes(self) -> [Fx; LANES] {
        self.bits().map(Fx::from_bits)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let r = FxSse2(pair!(|i| sel2(gt2(o.0[i], self.0[i]), o.0[i], self.0[i])));
        verify(
            r.lanes(),
            |l| crate::num::Scalar::max(self.lanes()[l], o.lanes()[l]),
            "Fx max",
        );
        r
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let r = FxSse2(pair!(|i| sel2(gt2(self.0[i], o.0[i]), o.0[i], self.0[i])));
        verify(
            r.lanes(),
            |l| crate::num::Scalar::min(self.lanes()[l], o.lanes()[l]),
            "Fx min",
        );
        r
    }
    #[inline(always)]
    fn gt(self, o: Self) -> MaskI {
        let m = MaskI(pair!(|i| gt2(self.0[i], o.0[i])));
        verify_mask(m.flags(), |l| self.lanes()[l] > o.lanes()[l], "Fx gt");
        m
    }
    #[inline(always)]
    fn ge(self, o: Self) -> MaskI {
        let m = MaskI(pair!(|i| not2(gt2(o.0[i], self.0[i]))));
        verify_mask(m.flags(), |l| self.lanes()[l] >= o.lanes()[l], "Fx ge");
        m
    }
    #[inline(always)]
    fn select(m: MaskI, a: Self, b: Self) -> Self {
        FxSse2(pair!(|i| sel2(m.0[i], a.0[i], b.0[i])))
    }
    #[inline(always)]
    fn and(a: MaskI, b: MaskI) -> MaskI {
        MaskI(pair!(|i| unsafe { _mm_and_si128(a.0[i], b.0[i]) }))
    }
    #[inline(always)]
    fn all(m: MaskI) -> bool {
        unsafe { _mm_movemask_pd(_mm_castsi128_pd(_mm_and_si128(m.0[0], m.0[1]))) == 0b11 }
    }
    #[inline(always)]
    fn load_mask(m: &WideMask) -> MaskI {
        MaskI(FxSse2::from_ptr(m.0.as_ptr()).0)
    }
}

// ---- f64 ----------------------------------------------------------------------------------

impl F64Sse2 {
    #[inline(always)]
    fn from_ptr(p: *const f64) -> Self {
        // SAFETY (callers): `p` points to four readable f64.
        unsafe { F64Sse2([_mm_loadu_pd(p), _mm_loadu_pd(p.add(2))]) }
    }

    #[inline(always)]
    fn to_ptr(self, p: *mut f64) {
        // SAFETY (callers): `p` points to four writable f64.
        unsafe {
            _mm_storeu_pd(p, self.0[0]);
            _mm_storeu_pd(p.add(2), self.0[1]);
        }
    }
}

impl MaskD {
    #[inline(always)]
    fn flags(self) -> [bool; LANES] {
        let mut out = [0i64; LANES];
        unsafe {
            _mm_storeu_si128(
                out.as_mut_ptr() as *mut __m128i,
                _mm_castpd_si128(self.0[0]),
            );
            _mm_storeu_si128(
                out.as_mut_ptr().add(2) as *mut __m128i,
                _mm_castpd_si128(self.0[1]),
            );
        }
        out.map(|x| x != 0)
    }
}

impl Add for F64Sse2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe { _mm_add_pd(self.0[i], o.0[i]) }));
        verify(r.lanes(), |l| self.lanes()[l] + o.lanes()[l], "f64 add");
        r
    }
}

impl Sub for F64Sse2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe { _mm_sub_pd(self.0[i], o.0[i]) }));
        verify(r.lanes(), |l| self.lanes()[l] - o.lanes()[l], "f64 sub");
        r
    }
}

impl Mul for F64Sse2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe { _mm_mul_pd(self.0[i], o.0[i]) }));
        verify(r.lanes(), |l| self.lanes()[l] * o.lanes()[l], "f64 mul");
        r
    }
}

impl Neg for F64Sse2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe {
            _mm_xor_pd(self.0[i], _mm_set1_pd(-0.0))
        }));
        verify(r.lanes(), |l| -self.lanes()[l], "f64 neg");
        r
    }
}

impl Lanes for F64Sse2 {
    type S = f64;
    type Mask = MaskD;

    #[inline(always)]
    fn splat(s: f64) -> Self {
        let v = unsafe { _mm_set1_pd(s) };
        F64Sse2([v, v])
    }
    #[inline(always)]
    fn load(w: &Wide<f64>) -> Self {
        F64Sse2::from_ptr(w.0.as_ptr())
    }
    #[inline(always)]
    fn store(self, w: &mut Wide<f64>) {
        self.to_ptr(w.0.as_mut_ptr())
    }
    #[inline(always)]
    fn load_row(r: &[f64; LANES]) -> Self {
        F64Sse2::from_ptr(r.as_ptr())
    }
    #[inline(always)]
    fn store_row(self, r: &mut [f64; LANES]) {
        self.to_ptr(r.as_mut_ptr())
    }
    #[inline(always)]
    fn transpose(m: [Self; 4]) -> [Self; 4] {
        let [F64Sse2(r0), F64Sse2(r1), F64Sse2(r2), F64Sse2(r3)] = m;
        unsafe {
            [
                F64Sse2([_mm_unpacklo_pd(r0[0], r1[0]), _mm_unpacklo_pd(r2[0], r3[0])]),
                F64Sse2([_mm_unpackhi_pd(r0[0], r1[0]), _mm_unpackhi_pd(r2[0], r3[0])]),
                F64Sse2([_mm_unpacklo_pd(r0[1], r1[1]), _mm_unpacklo_pd(r2[1], r3[1])]),
                F64Sse2([_mm_unpackhi_pd(r0[1], r1[1]), _mm_unpackhi_pd(r2[1], r3[1])]),
            ]
        }
    }
    #[inline(always)]
    fn lanes(self) -> [f64; LANES] {
        let mut out = [0.0; LANES];
        self.to_ptr(out.as_mut_ptr());
        out
    }
    /// `maxpd(o, self)` is `o > self ? o : self` (its second operand on ties and NaN), which
    /// is [`Scalar::max`](crate::num::Scalar::max).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe { _mm_max_pd(o.0[i], self.0[i]) }));
        verify(
            r.lanes(),
            |l| crate::num::Scalar::max(self.lanes()[l], o.lanes()[l]),
            "f64 max",
        );
        r
    }
    /// `minpd(o, self)` is `o < self ? o : self`.
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let r = F64Sse2(pair!(|i| unsafe { _mm_min_pd(o.0[i], self.0[i]) }));
        verify(
            r.lanes(),
            |l| crate::num::Scalar::min(self.lanes()[l], o.lanes()[l]),
            "f64 min",
        );
        r
    }
    #[inline(always)]
    fn gt(self, o: Self) -> MaskD {
        let m = MaskD(pair!(|i| unsafe { _mm_cmpgt_pd(self.0[i], o.0[i]) }));
        verify_mask(m.flags(), |l| self.lanes()[l] > o.lanes()[l], "f64 gt");
        m
    }
    #[inline(always)]
    fn ge(self, o: Self) -> MaskD {
        let m = MaskD(pair!(|i| unsafe { _mm_cmpge_pd(self.0[i], o.0[i]) }));
        verify_mask(m.flags(), |l| self.lanes()[l] >= o.lanes()[l], "f64 ge");
        m
    }
    #[inline(always)]
    fn select(m: MaskD, a: Self, b: Self) -> Self {
        F64Sse2(pair!(|i| unsafe {
            _mm_or_pd(_mm_and_pd(m.0[i], a.0[i]), _mm_andnot_pd(m.0[i], b.0[i]))
        }))
    }
    #[inline(always)]
    fn and(a: MaskD, b: MaskD) -> MaskD {
        MaskD(pair!(|i| unsafe { _mm_and_pd(a.0[i], b.0[i]) }))
    }
    #[inline(always)]
    fn all(m: MaskD) -> bool {
        unsafe { _mm_movemask_pd(_mm_and_pd(m.0[0], m.0[1])) == 0b11 }
    }
    #[inline(always)]
    fn load_mask(m: &WideMask) -> MaskD {
        let i = FxSse2::from_ptr(m.0.as_ptr()).0;
        MaskD(pair!(|k| unsafe { _mm_castsi128_pd(i[k]) }))
    }
}

/// The raw product of four pairs on this path (tests: the wrapping behaviour).
#[cfg(test)]
pub(crate) fn raw_mul(a: [i64; 4], b: [i64; 4]) -> [i64; 4] {
    let (x, y) = (FxSse2::from_ptr(a.as_ptr()), FxSse2::from_ptr(b.as_ptr()));
    FxSse2(pair!(|i| mul2(x.0[i], y.0[i]))).bits()
}

/// The raw sum of four pairs on this path (tests: the wrapping behaviour).
#[cfg(test)]
pub(crate) fn raw_add(a: [i64; 4], b: [i64; 4]) -> [i64; 4] {
    let (x, y) = (FxSse2::from_ptr(a.as_ptr()), FxSse2::from_ptr(b.as_ptr()));
    FxSse2(pair!(|i| unsafe { _mm_add_epi64(x.0[i], y.0[i]) })).bits()
}
