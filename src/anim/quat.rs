//! Quaternion interpolation. Quaternions are glam's `Quat` (x, y, z, w), unit length.

use glam::{Quat, Vec4};

/// Spherical linear interpolation on the shorter arc (Shoemake 1985): `q` and `-q` are the
/// same rotation, so when `dot(a, b) < 0` we interpolate towards `-b`. Near-parallel inputs
/// (angle below ~0.06 degrees) fall back to normalised lerp, where slerp's `sin` ratio loses
/// precision. `t` in [0, 1]. Mirrors `slerp_short` in shaders/common.wgsl.
pub fn slerp_short(a: Quat, b: Quat, t: f32) -> Quat {
    let a = Vec4::from(a);
    let mut b = Vec4::from(b);
    let mut d = a.dot(b);
    if d < 0.0 {
        b = -b;
        d = -d;
    }
    if d > 0.9995 {
        return Quat::from_vec4(a.lerp(b, t).normalize());
    }
    let theta = d.min(1.0).acos();
    let s = theta.sin();
    let wa = ((1.0 - t) * theta).sin() / s;
    let wb = (t * theta).sin() / s;
    Quat::from_vec4((a * wa + b * wb).normalize())
}

/// Slerp that does not flip the sign: for `dot(a, b) < 0` it travels the long way round.
/// Only for the `long-arc` comparison; never used for sampling.
pub fn slerp_long(a: Quat, b: Quat, t: f32) -> Quat {
    let a = Vec4::from(a);
    let b = Vec4::from(b);
    let d = a.dot(b).clamp(-1.0, 1.0);
    // Only near-parallel inputs are a short arc where lerp is close to slerp; near-antipodal
    // ones (d near -1) are an arc of almost 180 degrees, which lerp would cut straight across.
    if d > 0.9995 {
        return Quat::from_vec4(a.lerp(b, t).normalize());
    }
    let theta = d.acos();
    let s = theta.sin();
    let wa = ((1.0 - t) * theta).sin() / s;
    let wb = (t * theta).sin() / s;
    Quat::from_vec4((a * wa + b * wb).normalize())
}

/// Normalised lerp on the shorter arc.
pub fn nlerp_short(a: Quat, b: Quat, t: f32) -> Quat {
    let a = Vec4::from(a);
    let mut b = Vec4::from(b);
    if a.dot(b) < 0.0 {
        b = -b;
    }
    Quat::from_vec4(a.lerp(b, t).normalize())
}
