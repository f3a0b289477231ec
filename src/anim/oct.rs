//! Octahedral encoding of unit vectors into two snorm16 (Cigolle et al. 2014), as
//! `oct_encode` / `oct_decode` in shaders/common.wgsl: how normals and tangents are stored in
//! the bind-pose vertices, the skinned-vertex pool and baked vertex animation.

use glam::Vec3;

fn snorm16(v: f32) -> u32 {
    ((v.clamp(-1.0, 1.0) * 32767.0).round() as i16) as u16 as u32
}

fn from_snorm16(v: u32) -> f32 {
    ((v as u16 as i16) as f32 / 32767.0).max(-1.0)
}

/// Octahedral encoding into two snorm16, as `oct_encode` in shaders/common.wgsl.
pub fn oct_encode(n: Vec3) -> u32 {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    if l1 == 0.0 {
        return snorm16(0.0) | (snorm16(0.0) << 16);
    }
    let (mut x, mut y) = (n.x / l1, n.y / l1);
    if n.z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * if ox >= 0.0 { 1.0 } else { -1.0 };
        y = (1.0 - ox.abs()) * if oy >= 0.0 { 1.0 } else { -1.0 };
    }
    snorm16(x) | (snorm16(y) << 16)
}

/// Inverse of [`oct_encode`], as `oct_decode` in shaders/common.wgsl.
pub fn oct_decode(v: u32) -> Vec3 {
    let (ex, ey) = (from_snorm16(v & 0xffff), from_snorm16(v >> 16));
    let mut n = Vec3::new(ex, ey, 1.0 - ex.abs() - ey.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    n.normalize()
}
