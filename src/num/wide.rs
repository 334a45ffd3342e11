//! Four lanes of a [`Scalar`] for the solvers' batched passes (`constraint.rs`, `solver.rs`,
//! `soft.rs`): [`Wide<S>`], four values in memory, and [`Lanes`], the operations on four values
//! in a register, with one implementation per instruction set (`num/simd/`).
//!
//! # Why the lanes give the scalar bits
//!
//! Every [`Lanes`] operation is the scalar operation applied to each lane: a lane's result has
//! exactly the bits the scalar code would give, on every implementation. For `Fx` that is
//! integer arithmetic (the Q32.32 product `⌊a·b / 2³²⌋` assembled from 32 × 32 → 64-bit
//! products, exact and wrapping like the scalar's `imul`, `num/simd/`); for `f64` the IEEE
//! operations round the same in a vector as in a scalar register (no fused multiply-add is
//! ever formed). `min`, `max` and comparisons follow [`Scalar::min`], [`Scalar::max`] and
//! `PartialOrd` exactly, NaN and signed zeros included. The tests in `num/simd/` check each
//! operation of each implementation against the scalar one on ≥ 10⁶ inputs, and in the
//! `checked` profile every vector operation recomputes its lanes with the scalar operation
//! and asserts the bits (so an overflow panics there, as the scalar code's does).
//!
//! Comparisons give a mask (`Lanes::Mask`); [`Lanes::select`] replaces branches, so a batch
//! has no data-dependent control flow.
//!
//! `Wide<S>` itself implements [`Lanes`] lane by lane (the portable path: what every target
//! runs when the vector paths are forced off, and what targets other than x86-64 run).

use super::Scalar;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Lanes per batch (Box2D v3's SSE2 width).
pub const LANES: usize = 4;

/// One boolean per lane (the portable path's mask).
pub type Mask = [bool; LANES];

/// [`LANES`] values of `S` in memory, aligned for one 256-bit load.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct Wide<S>(pub [S; LANES]);

/// A mask in memory: all ones (−1) for true, 0 for false, per lane.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct WideMask(pub [i64; LANES]);

impl WideMask {
    /// Lane `l` set to `on`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, on: bool) {
        self.0[l] = -(on as i64);
    }

    #[inline(always)]
    pub fn get(&self, l: usize) -> bool {
        self.0[l] != 0
    }
}

/// Four values of `S` in a register, and the operations the passes use, each with the scalar
/// operation's bits per lane (see the module docs). Implemented by [`Wide<S>`] (portable) and
/// per instruction set in `num/simd/`; a pass is written once, generic over `R: Lanes<S>`, and
/// compiled for each.
pub trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// The scalar of each lane.
    type S: Scalar;
    /// The result of a comparison, one flag per lane.
    type Mask: Copy;

    fn splat(s: Self::S) -> Self;
    /// Four values from memory.
    fn load(w: &Wide<Self::S>) -> Self;
    fn store(self, w: &mut Wide<Self::S>);
    /// Four consecutive values from memory (no alignment needed).
    fn load_row(r: &[Self::S; LANES]) -> Self;
    fn store_row(self, r: &mut [Self::S; LANES]);
    /// The 4 × 4 transpose: lane `l` of output `j` is lane `j` of input `l` (turns four
    /// records loaded with [`Lanes::load_row`] into four fields of four lanes, and back).
    fn transpose(m: [Self; 4]) -> [Self; 4];
    /// The lanes' values.
    fn lanes(self) -> [Self::S; LANES];

    /// [`Scalar::max`] per lane: `o` where `o > self`, else `self`.
    fn max(self, o: Self) -> Self;
    /// [`Scalar::min`] per lane: `o` where `o < self`, else `self`.
    fn min(self, o: Self) -> Self;
    /// [`Scalar::clamp`] per lane: `self.max(lo).min(hi)`.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    /// Per lane: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Per lane `a && b`.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether every lane is set (lets a pass skip work whose selects would all pick one
    /// side: the same bits, fewer operations).
    fn all(m: Self::Mask) -> bool;
    fn load_mask(m: &WideMask) -> Self::Mask;

    #[inline(always)]
    fn zero() -> Self {
        Self::splat(<Self::S as Scalar>::ZERO)
    }
    /// The smallest lane ([`Scalar::min`] folded from `start`, lanes in order).
    #[inline(always)]
    fn fold_min(self, start: Self::S) -> Self::S {
        self.lanes()
            .into_iter()
            .fold(start, <Self::S as Scalar>::min)
    }
}

impl<S: Scalar> Wide<S> {
    pub const ZERO: Self = Wide([S::ZERO; LANES]);

    /// The four values into a register (`R::load`; a method, so that the passes read their
    /// fields without closures, which the vector paths must not put between a
    /// `#[target_feature]` function and its intrinsics).
    #[inline(always)]
    pub fn get<R: Lanes<S = S>>(&self) -> R {
        R::load(self)
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(S, S) -> S) -> Self {
        Wide(core::array::from_fn(|l| f(self.0[l], o.0[l])))
    }
}

/// The portable path: each operation lane by lane with the scalar operation.
impl<S: Scalar> Lanes for Wide<S> {
    type S = S;
    type Mask = Mask;

    #[inline(always)]
    fn splat(s: S) -> Self {
        Wide([s; LANES])
    }
    #[inline(always)]
    fn load(w: &Wide<S>) -> Self {
        *w
    }
    #[inline(always)]
    fn store(self, w: &mut Wide<S>) {
        *w = self;
    }
    #[inline(always)]
    fn load_row(r: &[S; LANES]) -> Self {
        Wide(*r)
    }
    #[inline(always)]
    fn store_row(self, r: &mut [S; LANES]) {
        *r = self.0;
    }
    #[inline(always)]
    fn transpose(m: [Self; 4]) -> [Self; 4] {
        core::array::from_fn(|j| Wide(core::array::from_fn(|l| m[l].0[j])))
    }
    #[inline(always)]
    fn lanes(self) -> [S; LANES] {
        self.0
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, S::max)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, S::min)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        Wide(core::array::from_fn(|l| self.0[l].clamp(lo.0[l], hi.0[l])))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Mask {
        core::array::from_fn(|l| self.0[l] > o.0[l])
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Mask {
        core::array::from_fn(|l| self.0[l] >= o.0[l])
    }
    #[inline(always)]
    fn select(m: Mask, a: Self, b: Self) -> Self {
        Wide(core::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
    #[inline(always)]
    fn and(a: Mask, b: Mask) -> Mask {
        core::array::from_fn(|l| a[l] && b[l])
    }
    #[inline(always)]
    fn all(m: Mask) -> bool {
        m.iter().all(|&b| b)
    }
    #[inline(always)]
    fn load_mask(m: &WideMask) -> Mask {
        core::array::from_fn(|l| m.0[l] != 0)
    }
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

/// Two fields of four lanes in memory (a 2-vector per lane).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct WideVec<S> {
    pub x: Wide<S>,
    pub y: Wide<S>,
}

impl<S: Scalar> WideVec<S> {
    /// The four 2-vectors into registers.
    #[inline(always)]
    pub fn load<R: Lanes<S = S>>(&self) -> V2<R> {
        V2 {
            x: R::load(&self.x),
            y: R::load(&self.y),
        }
    }

    /// Lane `l`'s vector.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> super::Vec2<S> {
        super::Vec2::new(self.x.0[l], self.y.0[l])
    }

    /// Lane `l` set to `v`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: super::Vec2<S>) {
        self.x.0[l] = v.x;
        self.y.0[l] = v.y;
    }
}

/// A 2-vector per lane in registers, with the operations of [`super::Vec2`] in the same order.
#[derive(Copy, Clone, Debug)]
pub struct V2<R> {
    pub x: R,
    pub y: R,
}

impl<R: Copy + Add<Output = R> + Sub<Output = R> + Mul<Output = R> + Neg<Output = R>> V2<R> {
    /// `Vec2::dot`: `x·x' + y·y'`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y
    }

    /// `Vec2::scale`.
    #[inline(always)]
    pub fn scale(self, s: R) -> Self {
        V2 {
            x: self.x * s,
            y: self.y * s,
        }
    }

    /// `Vec2::rperp`: `(y, −x)`.
    #[inline(always)]
    pub fn rperp(self) -> Self {
        V2 {
            x: self.y,
            y: -self.x,
        }
    }
}

impl<R> V2<R> {
    /// Per lane: `a` where `m`, else `b`.
    #[inline(always)]
    pub fn select(m: R::Mask, a: Self, b: Self) -> Self
    where
        R: Lanes,
    {
        V2 {
            x: R::select(m, a.x, b.x),
            y: R::select(m, a.y, b.y),
        }
    }
}

impl<R: Add<Output = R>> Add for V2<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V2 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl<R: Sub<Output = R>> Sub for V2<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V2 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl<R: Copy + Add<Output = R>> AddAssign for V2<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<R: Copy + Sub<Output = R>> SubAssign for V2<R> {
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
        let a = V2 {
            x: Wide([v(1), v(-7), v(13), v(2)]),
            y: Wide([v(-3), v(5), v(-11), v(17)]),
        };
        let b = V2 {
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

    #[test]
    fn the_transpose_is_its_own_inverse() {
        let m: [Wide<Fx>; 4] = core::array::from_fn(|r| {
            Wide(core::array::from_fn(|c| Fx::from_int((4 * r + c) as i32)))
        });
        let t = Wide::transpose(m);
        assert_eq!(t[1].0[2], Fx::from_int(9));
        assert_eq!(Wide::transpose(t), m);
    }
}
