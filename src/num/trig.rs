//! Integer-only trigonometry for set-up: polygon vertex and normal tables, initial
//! orientations, and the rare large rotation increment. No platform libm is involved, so the
//! tables are the same bits everywhere, for both scalars.
//!
//! Angles are *turn fractions*: a `u64` `t` stands for `t / 2^64` of a full turn. Range
//! reduction is then exact integer bit-slicing (the top three bits are the octant), and
//! `k/N` of a turn is one correctly rounded integer division.
//!
//! Algorithm (sketch): split `t` into octant `o` and the position inside it; reflect odd
//! octants so the reduced angle `x` lies in `[0, π/4]`; evaluate the Taylor series of `sin x`
//! (to x¹⁹) and `cos x` (to x²⁰) in Q2.62 with 128-bit products (truncation error
//! < 10⁻¹⁹ at π/4, rounding error a few 2⁻⁶²); then map `(sin x, cos x)` to the octant with
//! the usual swaps and sign changes. Mirror-image angles `t` and `2^64 - t` come out with
//! exactly negated sines and equal cosines.

/// π/4 in Q0.64, correctly rounded.
const PI_OVER_4_Q64: u64 = 0xc90f_daa2_2168_c235;
/// 1/(2π) in Q0.64, correctly rounded.
pub(crate) const INV_TWO_PI_Q64: u64 = 0x28be_60db_9391_054a;
const ONE_Q62: u128 = 1 << 62;

#[inline]
fn mul_q62(a: u128, b: u128) -> u128 {
    (a * b) >> 62
}

/// `num/den` of a full turn as a turn fraction (rounded to nearest). `den` must be positive.
pub fn turn_fraction(num: i64, den: i64) -> u64 {
    assert!(den > 0, "turn_fraction: denominator must be positive");
    let n = num.rem_euclid(den) as u128;
    let d = den as u128;
    let t = ((n << 64) + d / 2) / d;
    t as u64 // 2^64 (a whole turn) wraps to 0, which is the same angle
}

/// Turn fraction of an angle in radians given as Q32.32 bits (any sign, any size).
pub(crate) fn radians_q32_to_turn(bits: i64) -> u64 {
    // turns·2^64 = bits·2^-32 · (2^64/2π) = bits · INV_TWO_PI_Q64 · 2^-32, taken mod 2^64.
    let p = (bits as i128) * (INV_TWO_PI_Q64 as i128);
    (p >> 32) as u64
}

/// Turn fraction of an angle in radians, for any scalar (through its Q32.32 rounding, which
/// resolves 2.3 × 10⁻¹⁰ rad).
pub fn radians_to_turn_bits<S: super::Scalar>(angle: S) -> u64 {
    radians_q32_to_turn(angle.to_q32_bits())
}

/// `(sin, cos)` of the turn fraction `t`, each as a signed Q2.62 integer.
pub fn sin_cos_turn(t: u64) -> (i64, i64) {
    let octant = t >> 61;
    let f = t & ((1 << 61) - 1);
    let g = if octant & 1 == 1 { (1u64 << 61) - f } else { f };
    // x = g/2^61 · π/4, in Q2.62.
    let x = ((g as u128) * (PI_OVER_4_Q64 as u128)) >> 63;
    let x2 = mul_q62(x, x);

    // sin x = x - x³/3! + x⁵/5! - ...  (terms to x¹⁹)
    let mut term = x;
    let mut sin = x as i128;
    for k in 1..=9u128 {
        term = mul_q62(term, x2) / ((2 * k) * (2 * k + 1));
        if k % 2 == 1 {
            sin -= term as i128;
        } else {
            sin += term as i128;
        }
    }
    // cos x = 1 - x²/2! + x⁴/4! - ...  (terms to x²⁰)
    let mut term = ONE_Q62;
    let mut cos = ONE_Q62 as i128;
    for k in 1..=10u128 {
        term = mul_q62(term, x2) / ((2 * k - 1) * (2 * k));
        if k % 2 == 1 {
            cos -= term as i128;
        } else {
            cos += term as i128;
        }
    }
    let one = ONE_Q62 as i128;
    let (s, mut c) = (sin.clamp(0, one) as i64, cos.clamp(0, one) as i64);
    if g == 1 << 61 {
        // x = π/4 exactly (an odd multiple of 1/8 turn): the two series agree only to an ulp
        // of Q2.62, so use one value for both to keep the octant mapping mirror-exact.
        c = s;
    }
    match octant {
        0 => (s, c),
        1 => (c, s),
        2 => (c, -s),
        3 => (s, -c),
        4 => (-s, -c),
        5 => (-c, -s),
        6 => (-c, s),
        _ => (-s, c),
    }
}

#[cfg(test)]
#[allow(clippy::float_arithmetic)]
mod tests {
    use super::*;

    fn f(q: i64) -> f64 {
        q as f64 / (1u64 << 62) as f64
    }

    #[test]
    fn matches_libm_to_1e_15_over_a_dense_sweep() {
        // libm is used here only as an independent check of the integer routine.
        for i in 0..=4096i64 {
            let t = turn_fraction(i, 4096);
            let (s, c) = sin_cos_turn(t);
            let a = 2.0 * core::f64::consts::PI * (i as f64) / 4096.0;
            assert!((f(s) - a.sin()).abs() < 1e-15, "sin at {i}/4096");
            assert!((f(c) - a.cos()).abs() < 1e-15, "cos at {i}/4096");
        }
    }

    #[test]
    fn quarter_turns_are_exact() {
        let one = 1i64 << 62;
        assert_eq!(sin_cos_turn(turn_fraction(0, 4)), (0, one));
        assert_eq!(sin_cos_turn(turn_fraction(1, 4)), (one, 0));
        assert_eq!(sin_cos_turn(turn_fraction(2, 4)), (0, -one));
        assert_eq!(sin_cos_turn(turn_fraction(3, 4)), (-one, 0));
    }

    #[test]
    fn mirror_angles_have_negated_sine_and_equal_cosine() {
        for n in 3..=64i64 {
            for k in 0..n {
                let (s1, c1) = sin_cos_turn(turn_fraction(k, n));
                let (s2, c2) = sin_cos_turn(turn_fraction(-k, n));
                assert_eq!(s1, -s2, "k={k} n={n}");
                assert_eq!(c1, c2, "k={k} n={n}");
            }
        }
    }

    #[test]
    fn radians_to_turns() {
        let half_pi = crate::num::Fx::PI / crate::num::Fx::from_num(2);
        let t = radians_q32_to_turn(half_pi.to_bits());
        let quarter = 1u64 << 62;
        assert!(t.abs_diff(quarter) < (1 << 32), "{t} vs {quarter}");
        let t = radians_q32_to_turn((-half_pi).to_bits());
        assert!(t.abs_diff(3 * quarter) < (1 << 32));
    }
}
