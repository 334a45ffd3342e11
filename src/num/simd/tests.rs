//! Every vector operation of every path against the scalar operation, on ≥ 10⁶ inputs each:
//! random raw values over the whole range and at every magnitude, the edges (0, ±1 ulp, ±1,
//! the extremes, `i64::MIN`), and for `f64` the special values (±0, ±∞, NaN, subnormals). The
//! raw Q32.32 product and sum are also checked where they wrap (the scalar `Fx` wraps the
//! same way in release builds and panics in the `checked` profile, so there the reference is
//! the wrapping formula itself).
#![allow(clippy::float_arithmetic)]

use crate::num::wide::{LANES, Lanes, Wide, WideMask};
use crate::num::{Fx, Scalar};

/// xorshift64*: the test inputs (deterministic).
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

const EDGES_I: [i64; 16] = [
    0,
    1,
    -1,
    2,
    -2,
    1 << 31,
    -(1 << 31),
    1 << 32,
    -(1 << 32),
    (1 << 32) - 1,
    i32::MAX as i64,
    i32::MIN as i64,
    i64::MAX,
    i64::MIN,
    i64::MAX - 1,
    i64::MIN + 1,
];

/// Raw Q32.32 values: the edges, then random values shifted right by 0–62 bits (every
/// magnitude), either sign.
fn raw_values(n: usize, seed: u64) -> Vec<i64> {
    let mut g = Gen(seed);
    let mut v: Vec<i64> = EDGES_I.to_vec();
    while v.len() < n {
        let r = g.next();
        v.push((r as i64) >> (g.next() % 63));
    }
    v
}

/// `f64` values: the special ones, then random bit patterns and random values of every
/// magnitude.
fn f64_values(n: usize, seed: u64) -> Vec<f64> {
    let mut g = Gen(seed);
    let mut v = vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::NAN,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
    ];
    while v.len() < n {
        let r = g.next();
        if r % 4 == 0 {
            v.push(f64::from_bits(g.next()));
        } else {
            let m = (g.next() >> 11) as f64 / (1u64 << 53) as f64;
            let e = (g.next() % 80) as i32 - 40;
            let s = if r & 8 == 0 { 1.0 } else { -1.0 };
            v.push(s * m * 2f64.powi(e));
        }
    }
    v
}

/// The Q32.32 product kept to 64 bits (what the scalar `Fx` product gives in release builds).
fn wrapping_mul_q32(a: i64, b: i64) -> i64 {
    ((a as i128 * b as i128) >> 32) as i64
}

fn same<S: Scalar>(a: S, b: S) -> bool {
    #[allow(clippy::eq_op)]
    let both_nan = a != a && b != b;
    a.to_le_bytes() == b.to_le_bytes() || both_nan
}

/// Every operation of `R` on `pairs` of inputs, four pairs at a time, against `S`'s scalar
/// operation. `overflows(a, b)` tells which pairs the scalar product would panic on in the
/// `checked` profile (they are checked by [`raw_mul_wraps`] instead). Returns the number of
/// pairs checked.
#[inline(always)]
fn ops_match_scalar<R: Lanes>(
    xs: &[R::S],
    ys: &[R::S],
    mask_of: impl Fn(R::Mask) -> [bool; 4],
    mul_ok: impl Fn(R::S, R::S) -> bool,
) -> usize {
    let mut n = 0;
    for (a4, b4) in xs.chunks_exact(LANES).zip(ys.chunks_exact(LANES)) {
        let a: [R::S; LANES] = a4.try_into().unwrap();
        let b: [R::S; LANES] = b4.try_into().unwrap();
        let (va, vb) = (R::load(&Wide(a)), R::load(&Wide(b)));
        let lane = |v: R, l: usize| v.lanes()[l];
        let sums = va + vb;
        let diffs = va - vb;
        let negs = -va;
        let maxs = va.max(vb);
        let mins = va.min(vb);
        let clamps = va.clamp(vb.min(va), vb);
        let gts = mask_of(va.gt(vb));
        let ges = mask_of(va.ge(vb));
        let sel = R::select(va.gt(vb), va, vb);
        let both = mask_of(R::and(va.gt(vb), vb.ge(va)));
        assert_eq!(R::all(va.gt(vb)), gts.iter().all(|&g| g));
        assert_eq!(R::all(va.ge(vb)), ges.iter().all(|&g| g));
        for l in 0..LANES {
            let (x, y) = (a[l], b[l]);
            assert!(same(lane(sums, l), x + y), "{x:?} + {y:?}");
            assert!(same(lane(diffs, l), x - y), "{x:?} - {y:?}");
            assert!(same(lane(negs, l), -x), "-{x:?}");
            assert!(same(lane(maxs, l), x.max(y)), "max {x:?} {y:?}");
            assert!(same(lane(mins, l), x.min(y)), "min {x:?} {y:?}");
            assert!(
                same(lane(clamps, l), x.clamp(y.min(x), y)),
                "clamp {x:?} {y:?}"
            );
            assert_eq!(gts[l], x > y, "{x:?} > {y:?}");
            assert_eq!(ges[l], x >= y, "{x:?} >= {y:?}");
            assert!(same(lane(sel, l), if x > y { x } else { y }));
            assert!(!both[l]);
        }
        if (0..LANES).all(|l| mul_ok(a[l], b[l])) {
            let prods = va * vb;
            for l in 0..LANES {
                assert!(same(lane(prods, l), a[l] * b[l]), "{:?} * {:?}", a[l], b[l]);
            }
        }
        n += LANES;
    }
    n
}

/// The data movements: load/store, rows, the transpose, masks, splat.
#[inline(always)]
fn moves_match<R: Lanes>(xs: &[R::S]) {
    for m in xs.chunks_exact(16) {
        let rows: [[R::S; 4]; 4] = core::array::from_fn(|r| core::array::from_fn(|c| m[4 * r + c]));
        let t = R::transpose(rows.map(|r| R::load_row(&r)));
        for (j, col) in t.iter().enumerate() {
            for (v, row) in col.lanes().into_iter().zip(&rows) {
                assert!(same(v, row[j]));
            }
        }
        let back = R::transpose(t);
        for (r, row) in back.iter().enumerate() {
            let mut out = [R::S::ZERO; 4];
            row.store_row(&mut out);
            for c in 0..4 {
                assert!(same(out[c], rows[r][c]));
            }
        }
        let mut w = Wide([R::S::ZERO; 4]);
        R::load(&Wide(rows[0])).store(&mut w);
        assert!((0..4).all(|c| same(w.0[c], rows[0][c])));
        assert!(R::splat(m[5]).lanes().iter().all(|&v| same(v, m[5])));
    }
    assert!(R::all(R::splat(R::S::ONE).gt(R::zero())));
    assert!(!R::all(R::zero().gt(R::zero())));
    let mut mask = WideMask::default();
    mask.set(1, true);
    mask.set(3, true);
    let one = R::splat(R::S::ONE);
    let picked = R::select(R::load_mask(&mask), one, R::zero()).lanes();
    assert!(same(picked[0], R::S::ZERO) && same(picked[1], R::S::ONE));
    assert!(same(picked[2], R::S::ZERO) && same(picked[3], R::S::ONE));
}

fn fx_inputs() -> (Vec<Fx>, Vec<Fx>) {
    let xs: Vec<Fx> = raw_values(1 << 20, 0x9e37_79b9_7f4a_7c15)
        .into_iter()
        .map(Fx::from_bits)
        .collect();
    let mut ys = raw_values(1 << 20, 0x2545_f491_4f6c_dd1d);
    ys.rotate_left(5);
    (xs, ys.into_iter().map(Fx::from_bits).collect())
}

fn f64_inputs() -> (Vec<f64>, Vec<f64>) {
    let xs = f64_values(1 << 20, 7);
    let mut ys = f64_values(1 << 20, 11);
    ys.rotate_left(3);
    (xs, ys)
}

/// In the `checked` profile the scalar operations panic on overflow, and so do the vector
/// ones (they recompute their lanes with the scalar operation there): keep those pairs out.
fn fx_pairs_without_overflow(xs: &[Fx], ys: &[Fx]) -> (Vec<Fx>, Vec<Fx>) {
    xs.iter()
        .zip(ys)
        .filter(|(a, b)| {
            let (a, b) = (a.to_bits(), b.to_bits());
            a.checked_add(b).is_some()
                && a.checked_sub(b).is_some()
                && a != i64::MIN
                && b != i64::MIN
        })
        .map(|(a, b)| (*a, *b))
        .unzip()
}

fn fx_mul_ok(a: Fx, b: Fx) -> bool {
    let p = (a.to_bits() as i128 * b.to_bits() as i128) >> 32;
    p == p as i64 as i128
}

#[test]
fn the_portable_path_is_the_scalar_code() {
    let (xs, ys) = fx_inputs();
    let (xs, ys) = fx_pairs_without_overflow(&xs, &ys);
    assert!(ops_match_scalar::<Wide<Fx>>(&xs, &ys, |m| m, fx_mul_ok) >= 1_000_000);
    moves_match::<Wide<Fx>>(&xs);
    let (xs, ys) = f64_inputs();
    assert!(ops_match_scalar::<Wide<f64>>(&xs, &ys, |m| m, |_, _| true) >= 1_000_000);
    moves_match::<Wide<f64>>(&xs);
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::num::simd::Path;
    use crate::num::simd::avx2::{F64Avx2, FxAvx2};
    use crate::num::simd::sse2::{F64Sse2, FxSse2};

    fn flags<R: Lanes>(m: R::Mask) -> [bool; 4] {
        // A mask selects ONE where set: the flags without knowing the mask's representation.
        let v = R::select(m, R::splat(R::S::ONE), R::zero()).lanes();
        v.map(|x| x == R::S::ONE)
    }

    #[test]
    fn sse2_operations_have_the_scalar_bits() {
        let (xs, ys) = fx_inputs();
        let (fx, fy) = fx_pairs_without_overflow(&xs, &ys);
        assert!(ops_match_scalar::<FxSse2>(&fx, &fy, flags::<FxSse2>, fx_mul_ok) >= 1_000_000);
        moves_match::<FxSse2>(&fx);
        let (xs, ys) = f64_inputs();
        assert!(ops_match_scalar::<F64Sse2>(&xs, &ys, flags::<F64Sse2>, |_, _| true) >= 1_000_000);
        moves_match::<F64Sse2>(&xs);
    }

    /// Runs with AVX2 enabled, as the dispatchers run the passes.
    #[target_feature(enable = "avx2")]
    fn avx2_checks() {
        let (xs, ys) = fx_inputs();
        let (fx, fy) = fx_pairs_without_overflow(&xs, &ys);
        assert!(ops_match_scalar::<FxAvx2>(&fx, &fy, flags::<FxAvx2>, fx_mul_ok) >= 1_000_000);
        moves_match::<FxAvx2>(&fx);
        let (xs, ys) = f64_inputs();
        assert!(ops_match_scalar::<F64Avx2>(&xs, &ys, flags::<F64Avx2>, |_, _| true) >= 1_000_000);
        moves_match::<F64Avx2>(&xs);
    }

    #[test]
    fn avx2_operations_have_the_scalar_bits() {
        if !Path::Avx2.available() {
            eprintln!("this processor has no AVX2: the AVX2 path is not checked here");
            return;
        }
        // SAFETY: the processor reports AVX2.
        unsafe { avx2_checks() }
    }

    /// The raw products and sums over the whole range, wrapping included, against the
    /// wrapping formula (the scalar `Fx`'s release-build behaviour).
    #[test]
    fn raw_products_wrap_as_the_scalar_product_does() {
        let xs = raw_values(1 << 20, 3);
        let mut ys = raw_values(1 << 20, 5);
        ys.rotate_left(1);
        let mut wrapped = 0;
        for (a, b) in xs.chunks_exact(4).zip(ys.chunks_exact(4)) {
            let (a, b): ([i64; 4], [i64; 4]) = (a.try_into().unwrap(), b.try_into().unwrap());
            let got = super::super::sse2::raw_mul(a, b);
            let sums = super::super::sse2::raw_add(a, b);
            for l in 0..4 {
                assert_eq!(got[l], wrapping_mul_q32(a[l], b[l]), "{} * {}", a[l], b[l]);
                assert_eq!(sums[l], a[l].wrapping_add(b[l]));
                wrapped += !fx_mul_ok(Fx::from_bits(a[l]), Fx::from_bits(b[l])) as usize;
            }
            if Path::Avx2.available() {
                // SAFETY: the processor reports AVX2.
                let got = unsafe { super::super::avx2::raw_mul(a, b) };
                for l in 0..4 {
                    assert_eq!(got[l], wrapping_mul_q32(a[l], b[l]));
                }
            }
        }
        assert!(wrapped > 100_000, "{wrapped} wrapping products");
    }
}
