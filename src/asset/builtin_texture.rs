//! The built-in humanoid's texture: 256x256 RGBA8, each piece's atlas rectangle painted by
//! its clothing region, with the region's code (crowd variety) in alpha. A child of
//! `asset::builtin`.

use super::*;

const TEX: u32 = 256;
const SKIN: [u8; 3] = [224, 172, 138];
const SHIRT: [u8; 3] = [178, 52, 48];
const TROUSERS: [u8; 3] = [52, 62, 92];
const SHOE: [u8; 3] = [70, 44, 30];
const HAIR: [u8; 3] = [58, 38, 24];

/// Small deterministic per-texel noise in [-1, 1] (integer hash), for fabric grain.
fn hash(x: u32, y: u32) -> f32 {
    let mut h = x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 13;
    (h & 0xFFFF) as f32 / 32767.5 - 1.0
}

fn shade(c: [u8; 3], k: f32) -> [u8; 3] {
    c.map(|v| (v as f32 * k).clamp(0.0, 255.0) as u8)
}

/// Colour of a piece at its local (u around, v along the axis from the start pole), both [0, 1].
fn paint(kind: Paint, u: f32, v: f32) -> [u8; 3] {
    match kind {
        Paint::Torso if v < 0.27 => TROUSERS,
        Paint::Torso if v < 0.31 => [40, 28, 20],
        Paint::Torso => shade(SHIRT, if (v * 40.0).fract() < 0.25 { 0.8 } else { 1.0 }),
        Paint::Arm if v < 0.42 => shade(SHIRT, if (v * 40.0).fract() < 0.25 { 0.8 } else { 1.0 }),
        Paint::Neck | Paint::Hand | Paint::Arm => SKIN,
        Paint::Head => head_paint(u, v),
        Paint::Leg => shade(TROUSERS, if (u * 24.0).fract() < 0.5 { 1.0 } else { 0.92 }),
        // The sole is the bottom quarter of the cross-section (angle 3/4 turn, -e2 = down).
        Paint::Foot if (u - 0.75).abs() < 0.15 => [30, 26, 24],
        Paint::Foot => SHOE,
        Paint::Face => face::paint(u, v).0,
        Paint::Eye => face::eye_paint(u, v),
    }
}

/// The region code (crowd::variety) of a painted texel: 0 none, 64 skin, 128 shirt, 191
/// trousers, 255 hair, mirroring [`paint`].
fn region(kind: Paint, u: f32, v: f32) -> u8 {
    const SKIN_R: u8 = 64;
    const SHIRT_R: u8 = 128;
    const TROUSERS_R: u8 = 191;
    const HAIR_R: u8 = 255;
    match kind {
        Paint::Torso if v < 0.27 => TROUSERS_R,
        Paint::Torso if v < 0.31 => 0,
        Paint::Torso => SHIRT_R,
        Paint::Arm if v < 0.42 => SHIRT_R,
        Paint::Neck | Paint::Hand | Paint::Arm => SKIN_R,
        Paint::Head if is_hair(u, v) => HAIR_R,
        Paint::Head => SKIN_R,
        Paint::Leg => TROUSERS_R,
        Paint::Foot | Paint::Eye => 0,
        Paint::Face if face::paint(u, v).1 => HAIR_R,
        Paint::Face => SKIN_R,
    }
}

fn is_hair(u: f32, v: f32) -> bool {
    v > 0.72 || ((u - 0.5).abs() > 0.32 && v > 0.38)
}

/// Linear reference colours of the regions (skin, shirt, trousers, hair).
pub(super) fn region_colours() -> [Vec3; 4] {
    let lin = |c: [u8; 3]| crate::asset::srgb_to_linear(Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0);
    [lin(SKIN), lin(SHIRT), lin(TROUSERS), lin(HAIR)]
}

/// Head: face at u = 0.5 (+Z), under the face mask; hair on top and at the back. Where the
/// head lies deep under the mask it is the dark inside of the mouth and eye sockets.
fn head_paint(u: f32, v: f32) -> [u8; 3] {
    if is_hair(u, v) {
        return HAIR;
    }
    if face::head_is_inside(u, v) {
        [52, 24, 28]
    } else {
        SKIN
    }
}

pub(super) fn texture() -> Texture {
    let mut rgba = vec![128u8; (TEX * TEX * 4) as usize];
    let px = |f: f32| (f * TEX as f32).round() as i32;
    let rects = pieces().iter().map(|p| (p.rect, p.paint)).chain([(face_rect(), Paint::Face)]).collect::<Vec<_>>();
    for (rect, kind) in rects {
        let [u0, v0, u1, v1] = rect;
        // Paint 2 texels past the rectangle (clamped) so filtering at its border stays inside.
        for y in (px(v0) - 2).max(0)..(px(v1) + 2).min(TEX as i32) {
            for x in (px(u0) - 2).max(0)..(px(u1) + 2).min(TEX as i32) {
                let u = (((x as f32 + 0.5) / TEX as f32 - u0) / (u1 - u0)).clamp(0.0, 1.0);
                let v = (((y as f32 + 0.5) / TEX as f32 - v0) / (v1 - v0)).clamp(0.0, 1.0);
                // Fabric and skin grain, except on the face, whose texels are 8 times finer
                // than the head's (grain there would outline the mask) and the eyes.
                let grain = if matches!(kind, Paint::Face | Paint::Eye) { 0.0 } else { 0.04 };
                let c = shade(paint(kind, u, v), 1.0 + grain * hash(x as u32, y as u32));
                let o = ((y as u32 * TEX + x as u32) * 4) as usize;
                rgba[o..o + 4].copy_from_slice(&[c[0], c[1], c[2], region(kind, u, v)]);
            }
        }
    }
    Texture { name: "humanoid_base_color".into(), width: TEX, height: TEX, rgba }
}
