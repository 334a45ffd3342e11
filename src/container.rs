//! The box: a floor and two side walls that move together, vertically only. It is at rest on
//! its base, or in ballistic flight after a tap; when its flight brings it back to its rest
//! height it lands on a zero-restitution base and stops dead. The box is kinematic (infinitely
//! heavy): particles never move it.

use crate::collide::HalfPlane;
use crate::config::BoxSpec;
use crate::num::{Scalar, Vec2};

/// Whether the box is resting on its base or flying.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum BoxPhase {
    Rest = 0,
    Flight = 1,
}

/// The box's motion state: the height of its floor above the rest height, and its velocity.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Container<S> {
    pub spec: BoxSpec<S>,
    /// Height of the floor above its rest position (≥ 0).
    pub y: S,
    /// Vertical velocity.
    pub vy: S,
    pub phase: BoxPhase,
}

/// What the box does during one step.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BoxMotion<S> {
    /// The walls' velocity during this step's solve: the displacement this step divided by δt.
    pub velocity: S,
    /// The floor height at the end of the step.
    pub y_end: S,
    /// The box reached its base during this step.
    pub landed: bool,
}

impl<S: Scalar> Container<S> {
    pub fn at_rest(spec: BoxSpec<S>) -> Self {
        Container {
            spec,
            y: S::ZERO,
            vy: S::ZERO,
            phase: BoxPhase::Rest,
        }
    }

    /// A tap: the box (resting on its base) is given the upward velocity `v0`.
    pub fn launch(&mut self, v0: S) {
        self.vy = v0;
        self.phase = BoxPhase::Flight;
    }

    /// The motion over the next step under vertical acceleration `gy`, by symplectic Euler like
    /// the particles (velocity first, then position), with landing: if the step would take the
    /// floor below its rest height, the floor moves exactly to it and the box stops.
    pub fn plan(&self, gy: S, dt: S, inv_dt: S) -> BoxMotion<S> {
        match self.phase {
            BoxPhase::Rest => BoxMotion {
                velocity: S::ZERO,
                y_end: self.y,
                landed: false,
            },
            BoxPhase::Flight => {
                let v = self.vy + gy * dt;
                let y = self.y + v * dt;
                if y <= S::ZERO && v <= S::ZERO {
                    BoxMotion {
                        velocity: -(self.y * inv_dt),
                        y_end: S::ZERO,
                        landed: true,
                    }
                } else {
                    BoxMotion {
                        velocity: v,
                        y_end: y,
                        landed: false,
                    }
                }
            }
        }
    }

    /// Apply a planned motion.
    pub fn apply(&mut self, m: &BoxMotion<S>, gy: S, dt: S) {
        if self.phase == BoxPhase::Flight {
            if m.landed {
                self.y = S::ZERO;
                self.vy = S::ZERO;
                self.phase = BoxPhase::Rest;
            } else {
                self.vy += gy * dt;
                self.y = m.y_end;
            }
        }
    }

    /// The floor, left wall and right wall as half-planes (inward normals).
    pub fn walls(&self) -> [HalfPlane<S>; 3] {
        let skin = self.spec.wall_skin;
        [
            HalfPlane {
                point: Vec2::new(S::ZERO, self.y),
                normal: Vec2::new(S::ZERO, S::ONE),
                skin,
            },
            HalfPlane {
                point: Vec2::new(S::ZERO, self.y),
                normal: Vec2::new(S::ONE, S::ZERO),
                skin,
            },
            HalfPlane {
                point: Vec2::new(self.spec.width, self.y),
                normal: Vec2::new(-S::ONE, S::ZERO),
                skin,
            },
        ]
    }

    /// A reference point of the box (the middle of its floor), used as the box's "centre" for
    /// contact anchors.
    pub fn reference_point(&self) -> Vec2<S> {
        Vec2::new(self.spec.width * S::HALF, self.y)
    }
}
