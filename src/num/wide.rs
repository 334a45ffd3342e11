//! `Wide<S>`: [`LANES`] independent values of a [`Scalar`] computed in lockstep, for the soft
//! step's batched passes (`soft.rs`). Every operation is the scalar operation applied lane by
//! lane, in the same order, so a lane's result has exactly the bits the scalar code would give:
//! the gain is only that the lanes' dependency chains are independent, so the processor
//! overlaps their products (in `Fx`, four 128-bit `imul` chains instead of one; in `f64`, the
//! compiler may also use vector instructions, which round exactly as the scalar ones do).
//!
//! Comparisons give a [`Mask`]; `select` replaces branches, so a batch has no data-dependent
//! control flow.

use super::Scalar;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Lanes per batch (Box2D v3's SSE2 width).
pub const LANES: usize = 4;

/// One boolean per lane.
pub type Mask = [bool; LANES];

/// [`LANES`] values of `S`.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Wide<S>(pub [S; LANES]);

impl<S: Scalar> Wide<S> {
    pub const ZERO: Self = Wide([S::ZERO; LANES]);

    #[inline(always)]
    pub fn splat(s: S) -> Self {
        Wide([s; LANES])
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(S, S) -> S) -> Self {
        Wide(core::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    /// `Scalar::max` per lane.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, S::max)
    }

    /// `Scalar::min` per lane.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        self.zip(o, S::min)
    }

    /// `Scalar::clamp` per lane.
    #[inline(always)]
    pub fn clamp(self, lo: Self, hi: Self) -> Self {
        Wide(core::array::from_fn(|l| self.0[l].clamp(lo.0[l], hi.0[l])))
    }

    #[inline(always)]
    pub fn gt(self, o: Self) -> Mask {
        core::array::from_fn(|l| self.0[l] > o.0[l])
    }

    #[inline(always)]
    pub fn ge(self, o: Self) -> Mask {
        core::array::from_fn(|l| self.0[l] >= o.0[l])
    }

    /// Per lane: `a` where `m`, else `b`.
    #[inline(always)]
    pub fn select(m: Mask, a: Self, b: Self) -> Self {
        Wide(core::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
}

/// Per lane `a && b`.
#[inline(always)]
pub fn and(a: Mask, b: Mask) -> Mask {
    core::array::from_fn(|l| a[l] && b[l])
}

impl<S: Scalar> Add for Wide<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl<S: Scalar> Sub for Wide<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl<S: Scalar> Mul for Wide<S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
}

impl<S: Scalar> Neg for Wide<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Wide(core::array::from_fn(|l| -self.0[l]))
    }
}

impl<S: Scalar> AddAssign for Wide<S> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<S: Scalar> SubAssign for Wide<S> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// A 2-vector of lanes, with the operations of [`super::Vec2`] in the same order.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct WideVec<S> {
    pub x: Wide<S>,
    pub y: Wide<S>,
}

impl<S: Scalar> WideVec<S> {
    pub const ZERO: Self = WideVec {
        x: Wide::ZERO,
        y: Wide::ZERO,
    };

    /// `Vec2::dot`: `x·x' + y·y'`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> Wide<S> {
        self.x * o.x + self.y * o.y
    }

    /// `Vec2::scale`.
    #[inline(always)]
    pub fn scale(self, s: Wide<S>) -> Self {
        WideVec {
            x: self.x * s,
            y: self.y * s,
        }
    }

    /// `Vec2::rperp`: `(y, −x)`.
    #[inline(always)]
    pub fn rperp(self) -> Self {
        WideVec {
            x: self.y,
            y: -self.x,
        }
    }

    #[inline(always)]
    pub fn select(m: Mask, a: Self, b: Self) -> Self {
        WideVec {
            x: Wide::select(m, a.x, b.x),
            y: Wide::select(m, a.y, b.y),
        }
    }
}

impl<S: Scalar> Add for WideVec<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        WideVec {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl<S: Scalar> Sub for WideVec<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        WideVec {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl<S: Scalar> AddAssign for WideVec<S> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<S: Scalar> SubAssign for WideVec<S> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::{Fx, Vec2};

    #[test]
    fn lanes_give_the_scalar_bits() {
        let v = |i: i64| Fx::from_bits(i * 0x1234_5679 - 0x3_0000_0000);
        let a = WideVec {
            x: Wide([v(1), v(-7), v(13), v(2)]),
            y: Wide([v(-3), v(5), v(-11), v(17)]),
        };
        let b = WideVec {
            x: Wide([v(19), v(-2), v(4), v(-9)]),
            y: Wide([v(6), v(-8), v(3), v(1)]),
        };
        let s = Wide([v(3), v(-1), v(7), v(-5)]);
        let d = a.dot(b);
        let r = (a - b).scale(s).rperp();
        for l in 0..LANES {
            let (va, vb) = (Vec2::new(a.x.0[l], a.y.0[l]), Vec2::new(b.x.0[l], b.y.0[l]));
            assert_eq!(d.0[l], va.dot(vb));
            let w = (va - vb).scale(s.0[l]).rperp();
            assert_eq!((r.x.0[l], r.y.0[l]), (w.x, w.y));
        }
        let m = d.gt(Wide::ZERO);
        let sel = Wide::select(m, d, -d);
        for l in 0..LANES {
            assert_eq!(sel.0[l], d.0[l].abs());
        }
    }
}
