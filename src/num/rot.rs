//! `Rot<S>`: a rotation stored as its (cos, sin) pair. Bodies keep a `Rot`, never an angle, so
//! the step needs no trigonometry: integration multiplies by a small-angle rotation built from
//! a short Taylor series and renormalises with one Newton step, all in `+ - *`.

use super::{Scalar, Vec2, trig};

#[derive(Copy, Clone, Debug, PartialEq)]
#[repr(C)]
pub struct Rot<S> {
    /// cos θ
    pub c: S,
    /// sin θ
    pub s: S,
}

impl<S: Scalar> Default for Rot<S> {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl<S: Scalar> Rot<S> {
    pub const IDENTITY: Self = Rot {
        c: S::ONE,
        s: S::ZERO,
    };

    /// The rotation by `num/den` of a full turn, from the integer-only trigonometry.
    pub fn from_turns(num: i64, den: i64) -> Self {
        let (s, c) = trig::sin_cos_turn(trig::turn_fraction(num, den));
        Rot {
            c: S::from_q62(c),
            s: S::from_q62(s),
        }
    }

    /// The rotation by `t / 2^64` of a full turn (e.g. a random orientation from 64 random bits).
    pub fn from_turn_bits(t: u64) -> Self {
        let (s, c) = trig::sin_cos_turn(t);
        Rot {
            c: S::from_q62(c),
            s: S::from_q62(s),
        }
    }

    /// The rotation by `angle` radians. Small angles use a Taylor series in the scalar's own
    /// arithmetic; larger ones go through the integer trigonometry. Set-up and rare paths only
    /// for large angles; `|angle| ≤ 1/4` is the cheap path used every step.
    pub fn from_angle(angle: S) -> Self {
        if angle.abs() <= S::QUARTER {
            Self::small_angle(angle)
        } else {
            Self::from_turn_bits(trig::radians_to_turn_bits(angle))
        }
    }

    /// Taylor series for |h| ≤ 1/4: cos to h⁸, sin to h⁹ (truncation error below 10⁻¹² there,
    /// under one Q32.32 ulp).
    #[inline]
    fn small_angle(h: S) -> Self {
        let t = S::TAYLOR;
        let h2 = h * h;
        // Horner form: cos h = 1 - h²/2 (1 - h²/12 (1 - h²/30 (1 - h²/56))), and likewise sin.
        let c =
            S::ONE - h2 * t[0] * (S::ONE - h2 * t[1] * (S::ONE - h2 * t[2] * (S::ONE - h2 * t[3])));
        let s = h
            * (S::ONE
                - h2 * t[4] * (S::ONE - h2 * t[5] * (S::ONE - h2 * t[6] * (S::ONE - h2 * t[7]))));
        Rot { c, s }
    }

    /// Rotate a vector: `(c x - s y, s x + c y)`.
    #[inline]
    pub fn apply(self, v: Vec2<S>) -> Vec2<S> {
        Vec2 {
            x: self.c * v.x - self.s * v.y,
            y: self.s * v.x + self.c * v.y,
        }
    }

    /// Rotate a vector by the inverse rotation: `(c x + s y, -s x + c y)`.
    #[inline]
    pub fn apply_inv(self, v: Vec2<S>) -> Vec2<S> {
        Vec2 {
            x: self.c * v.x + self.s * v.y,
            y: self.c * v.y - self.s * v.x,
        }
    }

    /// Composition `self ∘ other` (apply `other` first).
    #[inline]
    pub fn compose(self, o: Self) -> Self {
        Rot {
            c: self.c * o.c - self.s * o.s,
            s: self.s * o.c + self.c * o.s,
        }
    }

    /// `self⁻¹ ∘ other`: the rotation of `other` expressed in `self`'s frame.
    #[inline]
    pub fn inv_mul(self, o: Self) -> Self {
        Rot {
            c: self.c * o.c + self.s * o.s,
            s: self.c * o.s - self.s * o.c,
        }
    }

    /// The inverse rotation (exact).
    #[inline]
    pub fn inverse(self) -> Self {
        Rot {
            c: self.c,
            s: -self.s,
        }
    }

    /// The unit x axis of the rotated frame, `(c, s)`.
    #[inline]
    pub fn x_axis(self) -> Vec2<S> {
        Vec2 {
            x: self.c,
            y: self.s,
        }
    }

    /// One Newton step towards unit length, `q · (3 - |q|²) / 2`, with no square root or
    /// division. For `|q|² = 1 + e` the result has `|q|² = 1 - 3e²/4 + O(e³)`, so a rotation
    /// that is already unit to within 10⁻⁴ comes back unit to within 10⁻⁸, and repeated use
    /// converges quadratically (errors never accumulate).
    #[inline]
    pub fn renormalized(self) -> Self {
        let m = self.c * self.c + self.s * self.s;
        let k = S::HALF * (S::from_int(3) - m);
        Rot {
            c: self.c * k,
            s: self.s * k,
        }
    }

    /// Exact renormalisation through the scalar's own square root (set-up; and a fallback after
    /// a large rotation increment).
    pub fn normalized(self) -> Self {
        let m = (self.c * self.c + self.s * self.s).sqrt();
        if m == S::ZERO {
            return Self::IDENTITY;
        }
        let inv = m.recip();
        Rot {
            c: self.c * inv,
            s: self.s * inv,
        }
    }

    /// Advance by the angle `h` (radians): `from_angle(h) ∘ self`, renormalised.
    #[inline]
    pub fn integrate(self, h: S) -> Self {
        Self::from_angle(h).compose(self).renormalized()
    }

    /// First-order advance by a small angle `h`: `q + h·perp(q)`, not renormalised. The
    /// position solver applies many tiny corrections this way and renormalises once per sweep.
    #[inline]
    pub fn nudge(self, h: S) -> Self {
        Rot {
            c: self.c - h * self.s,
            s: self.s + h * self.c,
        }
    }

    /// `|q|² - 1`, how far from unit length this rotation is.
    pub fn norm_error(self) -> S {
        self.c * self.c + self.s * self.s - S::ONE
    }

    /// The angle in radians (reports only).
    pub fn angle_f64(self) -> f64 {
        self.s.to_f64().atan2(self.c.to_f64())
    }
}
