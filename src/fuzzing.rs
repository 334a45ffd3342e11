//! What the fuzz targets check, shared with the ordinary test that replays the committed fuzz
//! corpus (`tests/fuzz_corpus_replay.rs`), so a regression the fuzzer once found is caught by
//! `cargo test` without nightly. Each check decodes arbitrary bytes into a valid input inside
//! the documented safe range and returns `Err` describing the first broken invariant.

use crate::collide::{self, Manifold, Pose};
use crate::num::{Fx, Rot, Scalar, Vec2};
use crate::shape::{MAX_POLYGON_SIDES, Shape};

/// A little-endian byte reader that yields zeros past the end (every input decodes).
struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
}

/// A shape with log-uniform radius in [2⁻¹⁰, 2¹⁰], 3..=64 sides or a disk, skin up to r/4.
fn shape(b: &mut Bytes) -> Shape<Fx> {
    let sel = b.u8() as u32 % MAX_POLYGON_SIDES; // 0 = disk, else 2 + sel sides (3..=65 → cap)
    let exp = (b.u8() % 21) as i32 - 10; // 2^-10 ..= 2^10
    let mant = b.u16() as i64; // radius = 2^exp · (1 + mant/2^16), capped at 2^10
    let bits = (1i64 << 32) + (mant << 16);
    let bits = if exp >= 0 { bits << exp } else { bits >> -exp };
    let radius = Fx::from_bits(bits.min(1i64 << 42));
    let skin_frac = b.u8() as i64; // skin = radius · frac/255 / 4
    let skin = radius * Fx::from_ratio(skin_frac, 255 * 4);
    if sel == 0 {
        Shape::disk(radius).expect("radius in range")
    } else {
        let sides = (2 + sel).min(MAX_POLYGON_SIDES);
        Shape::polygon(sides, radius, skin).expect("sides, radius and skin in range")
    }
}

/// A centre anywhere in ±2²⁰.
fn position(b: &mut Bytes) -> Vec2<Fx> {
    let x = (b.u64() as i64) >> 11;
    let y = (b.u64() as i64) >> 11;
    Vec2::new(Fx::from_bits(x), Fx::from_bits(y))
}

/// A signed fraction in [-1.5, 1.5).
fn offset_fraction(b: &mut Bytes) -> Fx {
    Fx::from_bits((b.u32() as i32 as i64) * 3)
}

/// Decode two shapes, two poses (B placed near A so contacts are common) and a margin; collide
/// them both ways and check the manifold invariants.
pub fn check_sat(data: &[u8]) -> Result<(), String> {
    let (sa, xa, sb, xb, margin) = decode_sat(data);
    let m = collide::collide(&sa, &xa, &sb, &xb, margin);
    check_manifold(&m, &sa, &xa, &sb, &xb, margin)?;
    let r = collide::collide(&sb, &xb, &sa, &xa, margin);
    check_manifold(&r, &sb, &xb, &sa, &xa, margin)?;
    // Two identical shapes at the identical pose have no "from A to B"; any normal is right
    // and the two calls are literally the same computation.
    let identical = sa == sb && xa == xb;
    if !identical && r != m.flipped() {
        return Err(format!(
            "collide(B, A) is not the flip of collide(A, B):\n{m:?}\n{r:?}"
        ));
    }
    Ok(())
}

/// The input `check_sat` decodes from bytes: two shapes, their poses and a margin.
pub fn decode_sat(data: &[u8]) -> (Shape<Fx>, Pose<Fx>, Shape<Fx>, Pose<Fx>, Fx) {
    let mut b = Bytes { data, at: 0 };
    let sa = shape(&mut b);
    let sb = shape(&mut b);
    let pa = position(&mut b);
    let qa = Rot::<Fx>::from_turn_bits(b.u64());
    let qb = Rot::<Fx>::from_turn_bits(b.u64());
    let margin = Ord::min(sa.radius(), sb.radius()) * Fx::from_ratio(b.u8() as i64, 255 * 4);
    let reach = sa.bounding_radius() + sb.bounding_radius();
    let off = Vec2::new(
        reach * offset_fraction(&mut b),
        reach * offset_fraction(&mut b),
    );
    let far = b.u8() == 0xff; // occasionally anywhere, to exercise far-apart rejection
    let pb = if far { position(&mut b) } else { pa + off };
    (sa, Pose::new(pa, qa), sb, Pose::new(pb, qb), margin)
}

fn check_manifold(
    m: &Manifold<Fx>,
    sa: &Shape<Fx>,
    xa: &Pose<Fx>,
    sb: &Shape<Fx>,
    xb: &Pose<Fx>,
    margin: Fx,
) -> Result<(), String> {
    if m.count > 2 {
        return Err(format!("{} points", m.count));
    }
    if m.count == 0 {
        return Ok(());
    }
    let len2 = m.normal.length_squared();
    if (len2 - Fx::ONE).abs() > Fx::from_ratio(1, 100_000_000) {
        return Err(format!("normal {:?} is not unit (|n|² = {len2})", m.normal));
    }
    let deepest = -(sa.bounding_radius() + sb.bounding_radius()) * Fx::TWO;
    for p in m.points() {
        if p.separation > margin || p.separation < deepest {
            return Err(format!(
                "separation {} outside [{deepest}, {margin}]",
                p.separation
            ));
        }
        for (s, x) in [(sa, xa), (sb, xb)] {
            // The point is midway between the surfaces: within |separation| of each (plus
            // rounding) beyond the bounding circle.
            let reach = s.bounding_radius() + p.separation.abs() + Fx::from_bits(64);
            let d = p.point - x.p;
            if d.max_abs() > reach {
                return Err(format!(
                    "point {:?} is outside the reach {reach} of a shape at {:?}",
                    p.point, x.p
                ));
            }
        }
    }
    Ok(())
}
