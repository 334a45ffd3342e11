//! The AVX2 path: four lanes in one 256-bit register, for `Fx` ([`FxAvx2`], the Q32.32
//! product from four `vpmuludq` as in `sse2.rs`, with AVX2's own signed 64-bit compare) and
//! `f64` ([`F64Avx2`]).
//!
//! Every function here is `#[inline(always)]` and only ever runs inlined into a function
//! compiled with `#[target_feature(enable = "avx2")]`, which the dispatchers call only after
//! [`super::active`] saw the processor report AVX2 (`num/simd/mod.rs`). That is the safety
//! argument of every `unsafe` block below: the intrinsics need AVX2 (or AVX) and nothing else.
#![allow(unused_unsafe)]
#![allow(clippy::float_arithmetic)]

use super::{verify, verify_mask};
use crate::num::Fx;
use crate::num::wide::{LANES, Lanes, Wide, WideMask};
use core::arch::x86_64::*;
use core::ops::{Add, Mul, Neg, Sub};

/// Four `Fx` in one AVX2 register.
#[derive(Copy, Clone, Debug)]
pub struct FxAvx2(__m256i);

/// Four `f64` in one AVX register.
#[derive(Copy, Clone, Debug)]
pub struct F64Avx2(__m256d);

/// A mask of [`FxAvx2`]: all ones per true lane.
#[derive(Copy, Clone, Debug)]
pub struct MaskI(__m256i);

/// A mask of [`F64Avx2`].
#[derive(Copy, Clone, Debug)]
pub struct MaskD(__m256d);

#[inline(always)]
fn ld(p: *const i64) -> __m256i {
    // SAFETY (callers): `p` points to four readable i64.
    unsafe { _mm256_loadu_si256(p as *const __m256i) }
}

#[inline(always)]
fn st(v: __m256i, p: *mut i64) {
    // SAFETY (callers): `p` points to four writable i64.
    unsafe { _mm256_storeu_si256(p as *mut __m256i, v) }
}

#[inline(always)]
fn bits(v: __m256i) -> [i64; LANES] {
    let mut out = [0i64; LANES];
    st(v, out.as_mut_ptr());
    out
}

/// `⌊a·b / 2³²⌋` per lane, wrapping, on the operands biased to unsigned (`sse2.rs` has the
/// derivation).
#[inline(always)]
fn mul4(a: __m256i, b: __m256i) -> __m256i {
    unsafe {
        let bias = _mm256_set1_epi64x(i64::MIN);
        let (au, bu) = (_mm256_xor_si256(a, bias), _mm256_xor_si256(b, bias));
        let ah = _mm256_srli_epi64::<32>(au);
        let bh = _mm256_srli_epi64::<32>(bu);
        let p0 = _mm256_mul_epu32(au, bu);
        let p1 = _mm256_mul_epu32(ah, bu);
        let p2 = _mm256_mul_epu32(au, bh);
        let p3 = _mm256_mul_epu32(ah, bh);
        let corr = _mm256_add_epi64(_mm256_slli_epi64::<31>(au), _mm256_slli_epi64::<31>(bu));
        _mm256_sub_epi64(
            _mm256_add_epi64(
                _mm256_add_epi64(_mm256_srli_epi64::<32>(p0), _mm256_add_epi64(p1, p2)),
                _mm256_slli_epi64::<32>(p3),
            ),
            corr,
        )
    }
}

#[inline(always)]
fn transpose_i(m: [__m256i; 4]) -> [__m256i; 4] {
    let [r0, r1, r2, r3] = m;
    unsafe {
        let t0 = _mm256_unpacklo_epi64(r0, r1);
        let t1 = _mm256_unpackhi_epi64(r0, r1);
        let t2 = _mm256_unpacklo_epi64(r2, r3);
        let t3 = _mm256_unpackhi_epi64(r2, r3);
        [
            _mm256_permute2x128_si256::<0x20>(t0, t2),
            _mm256_permute2x128_si256::<0x20>(t1, t3),
            _mm256_permute2x128_si256::<0x31>(t0, t2),
            _mm256_permute2x128_si256::<0x31>(t1, t3),
        ]
    }
}

impl MaskI {
    #[inline(always)]
    fn flags(self) -> [bool; LANES] {
        bits(self.0).map(|x| x != 0)
    }
}

impl Add for FxAvx2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let r = FxAvx2(unsafe { _mm256_add_epi64(self.0, o.0) });
        verify(r.lanes(), |l| self.lanes()[l] + o.lanes()[l], "Fx add");
        r
    }
}

impl Sub for FxAvx2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let r = FxAvx2(unsafe { _mm256_sub_epi64(self.0, o.0) });
        verify(r.lanes(), |l| self.lanes()[l] - o.lanes()[l], "Fx sub");
        r
    }
}

impl Mul for FxAvx2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let r = FxAvx2(mul4(self.0, o.0));
        verify(r.lanes(), |l| self.lanes()[l] * o.lanes()[l], "Fx mul");
        r
    }
}

impl Neg for FxAvx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let r = FxAvx2(unsafe { _mm256_sub_epi64(_mm256_setzero_si256(), self.0) });
        verify(r.lanes(), |l| -self.lanes()[l], "Fx neg");
        r
    }
}

impl Lanes for FxAvx2 {
    type S = Fx;
    type Mask = MaskI;

    #[inline(always)]
    fn splat(s: Fx) -> Self {
        FxAvx2(unsafe { _mm256_set1_epi64x(s.to_bits()) })
    }
    #[inline(always)]
    fn load(w: &Wide<Fx>) -> Self {
        FxAvx2(ld(w.0.as_ptr() as *const i64))
    }
    #[inline(always)]
    fn store(self, w: &mut Wide<Fx>) {
        st(self.0, w.0.as_mut_ptr() as *mut i64)
    }
    #[inline(always)]
    fn load_row(r: &[Fx; LANES]) -> Self {
        FxAvx2(ld(r.as_ptr() as *const i64))
    }
    #[inline(always)]
    fn store_row(self, r: &mut [Fx; LANES]) {
        st(self.0, r.as_mut_ptr() as *mut i64)
    }
    #[inline(always)]
    fn transpose(m: [Self; 4]) -> [Self; 4] {
        let [FxAvx2(a), FxAvx2(b), FxAvx2(c), FxAvx2(d)] = m;
        let [a, b, c, d] = transpose_i([a, b, c, d]);
        [FxAvx2(a), FxAvx2(b), FxAvx2(c), FxAvx2(d)]
    }
    #[inline(always)]
    fn lanes(self) -> [Fx; LANES] {
        bits(self.0).map(Fx::from_bits)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let r = FxAvx2(unsafe { _mm256_blendv_epi8(self.0, o.0, _mm256_cmpgt_epi64(o.0, self.0)) });
        verify(
            r.lanes(),
            |l| crate::num::Scalar::max(self.lanes()[l], o.lanes()[l]),
            "Fx max",
        );
        r
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let r = FxAvx2(unsafe { _mm256_blendv_epi8(self.0, o.0, _mm256_cmpgt_epi64(self.0, o.0)) });
        verify(
            r.lanes(),
            |l| crate::num::Scalar::min(self.lanes()[l], o.lanes()[l]),
            "Fx min",
        );
        r
    }
    #[inline(always)]
    fn gt(self, o: Self) -> MaskI {
        let m = MaskI(unsafe { _mm256_cmpgt_epi64(self.0, o.0) });
        verify_mask(m.flags(), |l| self.lanes()[l] > o.lanes()[l], "Fx gt");
        m
    }
    #[inline(always)]
    fn ge(self, o: Self) -> MaskI {
        let m = MaskI(unsafe {
            _mm256_xor_si256(_mm256_cmpgt_epi64(o.0, self.0), _mm256_set1_epi64x(-1))
        });
        verify_mask(m.flags(), |l| self.lanes()[l] >= o.lanes()[l], "Fx ge");
        m
    }
    #[inline(always)]
    fn select(m: MaskI, a: Self, b: Self) -> Self {
        FxAvx2(unsafe { _mm256_blendv_epi8(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn and(a: MaskI, b: MaskI) -> MaskI {
        MaskI(unsafe { _mm256_and_si256(a.0, b.0) })
    }
    #[inline(always)]
    fn all(m: MaskI) -> bool {
        unsafe { _mm256_movemask_pd(_mm256_castsi256_pd(m.0)) == 0b1111 }
    }
    #[inline(always)]
    fn load_mask(m: &WideMask) -> MaskI {
        MaskI(ld(m.0.as_ptr()))
    }
}

// ---- f64 ----------------------------------------------------------------------------------

impl MaskD {
    #[inline(always)]
    fn flags(self) -> [bool; LANES] {
        bits(unsafe { _mm256_castpd_si256(self.0) }).map(|x| x != 0)
    }
}

impl F64Avx2 {
    #[inline(always)]
    fn from_ptr(p: *const f64) -> Self {
        // SAFETY (callers): `p` points to four readable f64.
        F64Avx2(unsafe { _mm256_loadu_pd(p) })
    }

    #[inline(always)]
    fn to_ptr(self, p: *mut f64) {
        // SAFETY (callers): `p` points to four writable f64.
        unsafe { _mm256_storeu_pd(p, self.0) }
    }
}

impl Add for F64Avx2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let r = F64Avx2(unsafe { _mm256_add_pd(self.0, o.0) });
        verify(r.lanes(), |l| self.lanes()[l] + o.lanes()[l], "f64 add");
        r
    }
}

impl Sub for F64Avx2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let r = F64Avx2(unsafe { _mm256_sub_pd(self.0, o.0) });
        verify(r.lanes(), |l| self.lanes()[l] - o.lanes()[l], "f64 sub");
        r
    }
}

impl Mul for F64Avx2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let r = F64Avx2(unsafe { _mm256_mul_pd(self.0, o.0) });
        verify(r.lanes(), |l| self.lanes()[l] * o.lanes()[l], "f64 mul");
        r
    }
}

impl Neg for F64Avx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let r = F64Avx2(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) });
        verify(r.lanes(), |l| -self.lanes()[l], "f64 neg");
        r
    }
}

impl Lanes for F64Avx2 {
    type S = f64;
    type Mask = MaskD;

    #[inline(always)]
    fn splat(s: f64) -> Self {
        F64Avx2(unsafe { _mm256_set1_pd(s) })
    }
    #[inline(always)]
    fn load(w: &Wide<f64>) -> Self {
        F64Avx2::from_ptr(w.0.as_ptr())
    }
    #[inline(always)]
    fn store(self, w: &mut Wide<f64>) {
        self.to_ptr(w.0.as_mut_ptr())
    }
    #[inline(always)]
    fn load_row(r: &[f64; LANES]) -> Self {
        F64Avx2::from_ptr(r.as_ptr())
    }
    #[inline(always)]
    fn store_row(self, r: &mut [f64; LANES]) {
        self.to_ptr(r.as_mut_ptr())
    }
    #[inline(always)]
    fn transpose(m: [Self; 4]) -> [Self; 4] {
        let [F64Avx2(r0), F64Avx2(r1), F64Avx2(r2), F64Avx2(r3)] = m;
        unsafe {
            let t0 = _mm256_unpacklo_pd(r0, r1);
            let t1 = _mm256_unpackhi_pd(r0, r1);
            let t2 = _mm256_unpacklo_pd(r2, r3);
            let t3 = _mm256_unpackhi_pd(r2, r3);
            [
                F64Avx2(_mm256_permute2f128_pd::<0x20>(t0, t2)),
                F64Avx2(_mm256_permute2f128_pd::<0x20>(t1, t3)),
                F64Avx2(_mm256_permute2f128_pd::<0x31>(t0, t2)),
                F64Avx2(_mm256_permute2f128_pd::<0x31>(t1, t3)),
            ]
        }
    }
    #[inline(always)]
    fn lanes(self) -> [f64; LANES] {
        let mut out = [0.0; LANES];
        self.to_ptr(out.as_mut_ptr());
        out
    }
    /// `vmaxpd(o, self)` is `o > self ? o : self`: [`Scalar::max`](crate::num::Scalar::max).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let r = F64Avx2(unsafe { _mm256_max_pd(o.0, self.0) });
        verify(
            r.lanes(),
            |l| crate::num::Scalar::max(self.lanes()[l], o.lanes()[l]),
            "f64 max",
        );
        r
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let r = F64Avx2(unsafe { _mm256_min_pd(o.0, self.0) });
        verify(
            r.lanes(),
            |l| crate::num::Scalar::min(self.lanes()[l], o.lanes()[l]),
            "f64 min",
        );
        r
    }
    #[inline(always)]
    fn gt(self, o: Self) -> MaskD {
        let m = MaskD(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) });
        verify_mask(m.flags(), |l| self.lanes()[l] > o.lanes()[l], "f64 gt");
        m
    }
    #[inline(always)]
    fn ge(self, o: Self) -> MaskD {
        let m = MaskD(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) });
        verify_mask(m.flags(), |l| self.lanes()[l] >= o.lanes()[l], "f64 ge");
        m
    }
    #[inline(always)]
    fn select(m: MaskD, a: Self, b: Self) -> Self {
        F64Avx2(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn and(a: MaskD, b: MaskD) -> MaskD {
        MaskD(unsafe { _mm256_and_pd(a.0, b.0) })
    }
    #[inline(always)]
    fn all(m: MaskD) -> bool {
        unsafe { _mm256_movemask_pd(m.0) == 0b1111 }
    }
    #[inline(always)]
    fn load_mask(m: &WideMask) -> MaskD {
        MaskD(unsafe { _mm256_castsi256_pd(ld(m.0.as_ptr())) })
    }
}

/// The raw product of four pairs on this path (tests: the wrapping behaviour).
#[cfg(test)]
#[target_feature(enable = "avx2")]
pub(crate) fn raw_mul(a: [i64; 4], b: [i64; 4]) -> [i64; 4] {
    bits(mul4(ld(a.as_ptr()), ld(b.as_ptr())))
}
