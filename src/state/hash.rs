//! The canonical state encoding and hash.
//!
//! The encoding lists, in this fixed order and as little-endian raw bits (the Q32.32 integer
//! for `Fx`, the IEEE bits for f64), everything that shapes the world's future:
//!
//! ```text
//! "polytap-state" u32:version  scalar-name-length u8 + name
//! u32 bodies; per body: u16 shape, x, y, cos, sin, vx, vy, ω
//! box: y, vy, u8 phase
//! u64 step, u32 quiet steps
//! u32 contacts; per contact: u32 a, u32 other, u8 points; per point: u16 id, λn, λt
//! ```
//!
//! It is written by hand, independent of serde and bincode, so a change of serialisation never
//! moves a golden hash; the version is bumped whenever the list changes. Everything else in the
//! world (anchors, effective masses, broad-phase order) is recomputed from this at the start
//! of a step. The hash is BLAKE3 over the encoding, truncated to 128 bits and printed as 32
//! hex digits.

use crate::num::Scalar;
use crate::world::World;
use core::fmt;

/// Version of the canonical encoding.
pub const STATE_ENCODING_VERSION: u32 = 1;

/// A 128-bit state hash, printed as 32 lowercase hex digits.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StateHash(pub [u8; 16]);

impl fmt::Display for StateHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl StateHash {
    /// Parse 32 hex digits.
    pub fn parse(s: &str) -> Option<StateHash> {
        if s.len() != 32 || !s.is_ascii() {
            return None;
        }
        let mut out = [0u8; 16];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
        }
        Some(StateHash(out))
    }

    /// The hash of arbitrary bytes (used to extend a world hash with protocol state).
    pub fn of(bytes: &[u8]) -> StateHash {
        let h = blake3::hash(bytes);
        let mut out = [0u8; 16];
        out.copy_from_slice(&h.as_bytes()[..16]);
        StateHash(out)
    }
}

/// Appends values in the canonical form.
pub struct Encoder {
    pub bytes: Vec<u8>,
}

impl Encoder {
    pub fn new() -> Self {
        Encoder { bytes: Vec::new() }
    }
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    pub fn u16(&mut self, v: u16) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn s<S: Scalar>(&mut self, v: S) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn str(&mut self, s: &str) {
        self.u8(s.len() as u8);
        self.bytes.extend_from_slice(s.as_bytes());
    }
}

impl Default for Encoder {
    fn default() -> Self {
        Self::new()
    }
}

/// The canonical encoding of a world's state.
pub fn state_bytes<S: Scalar>(w: &World<S>) -> Vec<u8> {
    let mut e = Encoder::new();
    encode_world(&mut e, w);
    e.bytes
}

/// Append the canonical encoding of a world's state.
pub fn encode_world<S: Scalar>(e: &mut Encoder, w: &World<S>) {
    e.bytes.extend_from_slice(b"polytap-state");
    e.u32(STATE_ENCODING_VERSION);
    e.str(S::NAME);
    e.u32(w.body_count() as u32);
    let (pos, rot, vel, ang) = (
        w.positions(),
        w.rotations(),
        w.velocities(),
        w.angular_velocities(),
    );
    for (i, &shape) in w.shape_indices().iter().enumerate() {
        e.u16(shape);
        e.s(pos[i].x);
        e.s(pos[i].y);
        e.s(rot[i].c);
        e.s(rot[i].s);
        e.s(vel[i].x);
        e.s(vel[i].y);
        e.s(ang[i]);
    }
    let c = w.container();
    e.s(c.y);
    e.s(c.vy);
    e.u8(c.phase as u8);
    e.u64(w.step_count());
    e.u32(w.quiet_steps());
    e.u32(w.contacts().len() as u32);
    for c in w.contacts() {
        e.u32(c.a);
        e.u32(c.other);
        e.u8(c.count);
        for p in &c.points[..c.count as usize] {
            e.u16(p.id.0);
            e.s(p.normal_impulse);
            e.s(p.tangent_impulse);
        }
    }
}

/// BLAKE3 of the canonical encoding, truncated to 128 bits.
pub fn state_hash<S: Scalar>(w: &World<S>) -> StateHash {
    StateHash::of(&state_bytes(w))
}
