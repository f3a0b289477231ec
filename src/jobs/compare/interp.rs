//! CPU poses with rotation interpolation methods the GPU sampler does not implement, for the
//! `interpolation` and `long-arc` experiments: the palette goes to the renderer through
//! [`crate::frame::Renderer::set_palette_override`].

use crate::anim::quat::{nlerp_short, slerp_long, slerp_short};
use crate::anim::sample::{find_key, sample_channel};
use crate::asset::{Channel, ChannelPath, Clip, Interpolation, Model};
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

/// How a rotation channel is interpolated between its two neighbouring keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Shorter-arc slerp: what the GPU sampler does.
    Slerp,
    /// Slerp without the sign flip: the long way round when dot(a, b) < 0.
    SlerpLong,
    /// Normalised lerp on the shorter arc.
    Nlerp,
    /// Both keys as 3x3 rotation matrices, lerped component-wise, NOT re-orthonormalised.
    MatrixLerp,
}

/// The local rotation (as a 3x3, possibly not orthonormal) of one rotation channel at `t`.
fn rotation_at(ch: &Channel, t: f32, how: Interp) -> Mat3 {
    let (k, u) = find_key(&ch.times, t);
    if ch.interpolation != Interpolation::Linear || k + 1 >= ch.times.len() {
        return Mat3::from_quat(Quat::from_vec4(sample_channel(ch, t)));
    }
    let (a, b) = (Quat::from_vec4(ch.values[k]).normalize(), Quat::from_vec4(ch.values[k + 1]).normalize());
    match how {
        Interp::Slerp => Mat3::from_quat(slerp_short(a, b, u)),
        Interp::SlerpLong => Mat3::from_quat(slerp_long(a, b, u)),
        Interp::Nlerp => Mat3::from_quat(nlerp_short(a, b, u)),
        Interp::MatrixLerp => Mat3::from_quat(a) * (1.0 - u) + Mat3::from_quat(b) * u,
    }
}

/// Skinning palette (world = identity) of `model` under `clip` at time `t`, rotations
/// interpolated by `how`: local matrices T * R * S, forward kinematics, inverse binds.
pub fn palette(model: &Model, clip: &Clip, t: f32, how: Interp) -> Vec<Mat4> {
    let skel = &model.skeleton;
    let mut parts: Vec<(Vec3, Mat3, Vec3)> =
        skel.nodes.iter().map(|n| (n.rest.translation, Mat3::from_quat(n.rest.rotation), n.rest.scale)).collect();
    for ch in &clip.channels {
        let p = &mut parts[ch.node as usize];
        match ch.path {
            ChannelPath::Translation => p.0 = sample_channel(ch, t).truncate(),
            ChannelPath::Scale => p.2 = sample_channel(ch, t).truncate(),
            ChannelPath::Rotation => p.1 = rotation_at(ch, t, how),
        }
    }
    let mut model_m = vec![Mat4::IDENTITY; skel.nodes.len()];
    for (i, n) in skel.nodes.iter().enumerate() {
        let (tr, r, s) = parts[i];
        let local = Mat4::from_translation(tr) * Mat4::from_mat3(r) * Mat4::from_scale(s);
        model_m[i] = match n.parent {
            Some(p) => model_m[p as usize] * local,
            None => local,
        };
    }
    skel.palette.iter().map(|&e| model_m[skel.palette_node(e) as usize] * skel.palette_inverse_bind(e)).collect()
}

/// A one-second clip of two linear rotation keys on one node: `a` at t = 0, `b` at t = 1.
pub fn two_key_clip(name: &str, node: u32, a: Quat, b: Quat) -> Clip {
    Clip {
        name: Some(name.into()),
        duration: 1.0,
        channels: vec![Channel {
            node,
            path: ChannelPath::Rotation,
            interpolation: Interpolation::Linear,
            times: vec![0.0, 1.0],
            values: vec![Vec4::from(a), Vec4::from(b)],
        }],
        morph_weights: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slerp_palette_matches_the_oracle_and_matrix_lerp_shrinks() {
        let mut m = crate::asset::builtin::build_humanoid();
        let arm = m.skeleton.find("upper_arm.L").unwrap();
        let clip = two_key_clip("t", arm, Quat::IDENTITY, Quat::from_rotation_z(150f32.to_radians()));
        m.clips.push(clip.clone());
        let c = m.clips.len() - 1;
        let oracle = crate::jobs::cpu_pose(&m, Some(c), 0.3, Mat4::IDENTITY).palette;
        let ours = palette(&m, &clip, 0.3, Interp::Slerp);
        for (a, b) in oracle.iter().zip(&ours) {
            assert!(a.abs_diff_eq(*b, 1e-4), "{a} vs {b}");
        }
        let lerp = palette(&m, &clip, 0.3, Interp::MatrixLerp);
        let det = Mat3::from_mat4(lerp[arm as usize]).determinant();
        assert!(det < 0.5, "matrix lerp of 150 degrees should shrink the arm (det {det})");
    }
}
