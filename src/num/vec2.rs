//! `Vec2<S>`: a 2D vector over any [`Scalar`]. Plain data; every operation is a handful of
//! `+ - *`, so in `Fx` it is exact integer arithmetic apart from the rounding of each product.

use super::Scalar;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Vec2<S> {
    pub x: S,
    pub y: S,
}

impl<S: Scalar> Vec2<S> {
    pub const ZERO: Self = Vec2 {
        x: S::ZERO,
        y: S::ZERO,
    };

    #[inline]
    pub const fn new(x: S, y: S) -> Self {
        Vec2 { x, y }
    }
    #[inline]
    pub fn dot(self, o: Self) -> S {
        self.x * o.x + self.y * o.y
    }
    /// The scalar 2D cross product `self.x * o.y - self.y * o.x`.
    #[inline]
    pub fn cross(self, o: Self) -> S {
        self.x * o.y - self.y * o.x
    }
    /// `w × self` for a scalar angular quantity `w` (the velocity of a point at `self` on a body
    /// spinning at `w`): `(-w y, w x)`.
    #[inline]
    pub fn cross_scalar_left(self, w: S) -> Self {
        Vec2 {
            x: -(w * self.y),
            y: w * self.x,
        }
    }
    /// Left perpendicular `(-y, x)` (rotation by +90°, exact).
    #[inline]
    pub fn perp(self) -> Self {
        Vec2 {
            x: -self.y,
            y: self.x,
        }
    }
    /// Right perpendicular `(y, -x)` (rotation by -90°, exact).
    #[inline]
    pub fn rperp(self) -> Self {
        Vec2 {
            x: self.y,
            y: -self.x,
        }
    }
    #[inline]
    pub fn length_squared(self) -> S {
        self.dot(self)
    }
    /// Euclidean length (uses `sqrt`; not for inner loops in `Fx`).
    #[inline]
    pub fn length(self) -> S {
        self.length_squared().sqrt()
    }
    /// The unit vector along `self` and `|self|`, or `None` for the zero vector.
    ///
    /// The vector is first scaled by exact powers of two until its largest component is in
    /// [1, 2), so its squared length `q` is in [1, 8) and keeps full relative precision in `Fx`
    /// (a vector of length 10⁻³ would otherwise square to a number with 10 significant bits).
    /// Then `1/√q` comes from Newton's iteration `y ← y (3 − q y²)/2`, which needs neither a
    /// square root nor a division: a quadratic first guess on each octave of `q` is within 6 %,
    /// and four iterations take that below 10⁻¹⁶ (under one Q32.32 ulp). The normal is `v·y`
    /// and the length `q·y`. Per contact, not per iteration.
    pub fn normalize_and_length(self) -> Option<(Self, S)> {
        if self.max_abs() == S::ZERO {
            return None;
        }
        let mut v = self;
        let mut to_true = S::ONE; // |self| = |v| · to_true
        while v.max_abs() < S::ONE {
            v = v.scale(S::TWO);
            to_true *= S::HALF;
        }
        while v.max_abs() >= S::TWO {
            v = v.scale(S::HALF);
            to_true *= S::TWO;
        }
        let q = v.length_squared();
        let y = rsqrt_1_8(q);
        Some((v.scale(y), q * y * to_true))
    }

    #[inline]
    pub fn scale(self, s: S) -> Self {
        Vec2 {
            x: self.x * s,
            y: self.y * s,
        }
    }
    /// Largest absolute component (a cheap bound on the length, with no multiplication).
    #[inline]
    pub fn max_abs(self) -> S {
        self.x.abs().max(self.y.abs())
    }
    /// Convert to another scalar through f64 (reports and tests only).
    pub fn to_f64(self) -> Vec2<f64> {
        Vec2 {
            x: self.x.to_f64(),
            y: self.y.to_f64(),
        }
    }
}

/// `1/√q` for `q` in [1, 8), with `+ - *` only (see [`Vec2::normalize_and_length`]).
#[inline]
pub(crate) fn rsqrt_1_8<S: Scalar>(q: S) -> S {
    // Octave: q = t · 2^o with t in [1, 2); 1/√q = 1/√t · 2^(-o/2).
    let four = S::from_int(4);
    let (t, scale) = if q >= four {
        (q * S::QUARTER, S::HALF)
    } else if q >= S::TWO {
        (q * S::HALF, S::FRAC_1_SQRT_2)
    } else {
        (q, S::ONE)
    };
    // 1/√t ≈ 1.5 − 0.625 t + 0.125 t² on [1, 2] (exact at t = 1, within 6 % at t = 2).
    let y0 = S::from_int(3) * S::HALF
        - t * (S::from_int(5) * S::QUARTER * S::HALF - t * S::QUARTER * S::HALF);
    let mut y = y0 * scale;
    let half_q = q * S::HALF;
    for _ in 0..4 {
        y = y * (S::from_int(3) * S::HALF - half_q * y * y);
    }
    y
}

impl<S: Scalar> Add for Vec2<S> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Vec2 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}
impl<S: Scalar> Sub for Vec2<S> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Vec2 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}
impl<S: Scalar> Neg for Vec2<S> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Vec2 {
            x: -self.x,
            y: -self.y,
        }
    }
}
impl<S: Scalar> Mul<S> for Vec2<S> {
    type Output = Self;
    #[inline]
    fn mul(self, s: S) -> Self {
        self.scale(s)
    }
}
impl<S: Scalar> AddAssign for Vec2<S> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl<S: Scalar> SubAssign for Vec2<S> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        self.x -= o.x;
        self.y -= o.y;
    }
}
