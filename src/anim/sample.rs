//! Keyframe sampling exactly as glTF 2.0 defines it (specification, Appendix C "Animation
//! Sampler Interpolation Modes"). Mirrors shaders/sample.wgsl.

use super::quat::slerp_short;
use crate::asset::{Channel, ChannelPath, Clip, Interpolation, MorphWeightsChannel, Skeleton, Transform};
use glam::{Quat, Vec3, Vec4};

/// The time a clip is sampled at for a requested time: clips loop, so a time past the end
/// wraps (`t mod duration`); the end itself (`t == duration`) samples the last keys. Returns
/// `None` for NaN, infinite or negative times. Computed in f64 so long run times stay exact.
pub fn wrap_time(time: f64, duration: f32) -> Option<f32> {
    if !time.is_finite() || time < 0.0 {
        return None;
    }
    let d = duration as f64;
    if d <= 0.0 {
        return Some(0.0);
    }
    if time <= d {
        return Some(time as f32);
    }
    Some((time % d) as f32)
}

/// Find the key interval holding `t`: returns `(k, u)` with `times[k] <= t < times[k+1]` and
/// `u` the normalised position in it. Before the first key: `(0, 0)`; at or after the last
/// key: `(last, 0)` (glTF clamps outside the sampler's range). Binary search, as the shader.
pub fn find_key(times: &[f32], t: f32) -> (usize, f32) {
    let n = times.len();
    if n == 0 || t <= times[0] {
        return (0, 0.0);
    }
    if t >= times[n - 1] {
        return (n - 1, 0.0);
    }
    // Invariant: times[lo] <= t < times[hi].
    let (mut lo, mut hi) = (0usize, n - 1);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if times[mid] <= t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let u = (t - times[lo]) / (times[hi] - times[lo]);
    (lo, u)
}

/// [`find_key`] by the key grid the sample pass uses (`find_key` in shaders/sample.wgsl, same
/// arithmetic): keys per second `rate` (passes::tables::key_grid: keys evenly spaced within
/// a quarter key), the bracket from the time, corrected by one key either way. Must return
/// exactly what [`find_key`] does.
pub fn find_key_on_grid(times: &[f32], t: f32, rate: f32) -> (usize, f32) {
    let n = times.len();
    if n == 0 || t <= times[0] {
        return (0, 0.0);
    }
    if t >= times[n - 1] {
        return (n - 1, 0.0);
    }
    // As the shader: u32 conversion of a non-negative float truncates (saturating).
    let mut k = (((t - times[0]) * rate) as u32 as usize).min(n - 2);
    if times[k + 1] <= t {
        k += 1;
    } else if times[k] > t {
        k -= 1;
    }
    let u = (t - times[k]) / (times[k + 1] - times[k]);
    (k, u)
}

/// Hermite basis of the glTF cubic spline: p(u) = h00 v0 + h10 m0 + h01 v1 + h11 m1,
/// with m0 = dt * out_tangent(k) and m1 = dt * in_tangent(k+1).
fn hermite(v0: Vec4, m0: Vec4, v1: Vec4, m1: Vec4, u: f32) -> Vec4 {
    let u2 = u * u;
    let u3 = u2 * u;
    v0 * (2.0 * u3 - 3.0 * u2 + 1.0) + m0 * (u3 - 2.0 * u2 + u) + v1 * (-2.0 * u3 + 3.0 * u2) + m1 * (u3 - u2)
}

/// Value of one channel at time `t` (seconds, already wrapped). Rotations come back unit length.
pub fn sample_channel(ch: &Channel, t: f32) -> Vec4 {
    let (k, u) = find_key(&ch.times, t);
    let last = ch.times.len() - 1;
    let rotation = ch.path == ChannelPath::Rotation;
    let v = match ch.interpolation {
        Interpolation::Step => ch.values[k],
        Interpolation::Linear => {
            if k == last {
                ch.values[k]
            } else if rotation {
                let a = Quat::from_vec4(ch.values[k]);
                let b = Quat::from_vec4(ch.values[k + 1]);
                Vec4::from(slerp_short(a, b, u))
            } else {
                ch.values[k].lerp(ch.values[k + 1], u)
            }
        }
        Interpolation::CubicSpline => {
            // values: [in_0, v_0, out_0, in_1, v_1, out_1, ...]
            if k == last {
                ch.values[3 * k + 1]
            } else {
                let dt = ch.times[k + 1] - ch.times[k];
                let v0 = ch.values[3 * k + 1];
                let m0 = ch.values[3 * k + 2] * dt;
                let v1 = ch.values[3 * (k + 1) + 1];
                let m1 = ch.values[3 * (k + 1)] * dt;
                hermite(v0, m0, v1, m1, u)
            }
        }
    };
    if rotation {
        let l = v.length();
        if l > 0.0 {
            v / l
        } else {
            Vec4::W
        }
    } else {
        v
    }
}

/// Local transforms of every skeleton node at time `t` (seconds, already wrapped): the rest
/// transform, overwritten by each channel of `clip`. `out.len()` must equal the node count.
pub fn sample_clip(skel: &Skeleton, clip: &Clip, t: f32, out: &mut [Transform]) {
    assert_eq!(out.len(), skel.nodes.len(), "sample_clip: output size");
    for (o, n) in out.iter_mut().zip(&skel.nodes) {
        *o = n.rest;
    }
    for ch in &clip.channels {
        let v = sample_channel(ch, t);
        let o = &mut out[ch.node as usize];
        match ch.path {
            ChannelPath::Translation => o.translation = Vec3::new(v.x, v.y, v.z),
            ChannelPath::Rotation => o.rotation = Quat::from_vec4(v),
            ChannelPath::Scale => o.scale = Vec3::new(v.x, v.y, v.z),
        }
    }
}

/// The weights of one morph-weights channel at time `t` (seconds, already wrapped) into
/// `out` (`ch.targets` long), per glTF 2.0 Appendix C on each weight: STEP holds the key's
/// value, LINEAR is `a + (b - a) u`, CUBICSPLINE the Hermite spline with tangents scaled by
/// the key interval. Before the first key the first value, from the last key on the last
/// value. Weights are not clamped (the spec leaves them unbounded).
pub fn sample_morph_weights(ch: &MorphWeightsChannel, t: f32, out: &mut [f32]) {
    let n = ch.targets as usize;
    assert_eq!(out.len(), n, "sample_morph_weights: output size");
    let (k, u) = find_key(&ch.times, t);
    let last = ch.times.len() - 1;
    match ch.interpolation {
        Interpolation::Step => out.copy_from_slice(&ch.values[k * n..(k + 1) * n]),
        Interpolation::Linear if k == last => out.copy_from_slice(&ch.values[k * n..(k + 1) * n]),
        Interpolation::Linear => {
            let (a, b) = (&ch.values[k * n..(k + 1) * n], &ch.values[(k + 1) * n..(k + 2) * n]);
            for i in 0..n {
                out[i] = a[i] + (b[i] - a[i]) * u;
            }
        }
        // values per key: [in_0..in_n, v_0..v_n, out_0..out_n]
        Interpolation::CubicSpline if k == last => out.copy_from_slice(&ch.values[(3 * k + 1) * n..(3 * k + 2) * n]),
        Interpolation::CubicSpline => {
            let dt = ch.times[k + 1] - ch.times[k];
            let key = |j: usize, part: usize, i: usize| ch.values[(3 * j + part) * n + i];
            let (u2, u3) = (u * u, u * u * u);
            let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
            for (i, o) in out.iter_mut().enumerate() {
                let (v0, m0) = (key(k, 1, i), key(k, 2, i) * dt);
                let (v1, m1) = (key(k + 1, 1, i), key(k + 1, 0, i) * dt);
                *o = v0 * h00 + m0 * h10 + v1 * h01 + m1 * h11;
            }
        }
    }
}
