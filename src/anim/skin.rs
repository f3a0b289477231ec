//! Linear blend skinning of positions, normals and tangents. Mirrors shaders/skin.wgsl.

use crate::asset::{Joints, Primitive, Weights, MAX_INFLUENCES};
use glam::{Mat3, Mat4, Vec3, Vec4};

/// Output of skinning one primitive: world-space positions, unit normals, unit tangents
/// (w = the source handedness).
#[derive(Clone, Debug, Default)]
pub struct SkinnedVertices {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub tangents: Vec<Vec4>,
}

/// The blended matrix of one vertex: sum of weight * palette[joint] over its (up to 8)
/// influences, in slot order (the skin pass's order: slots 0-3, then 4-7 when present).
pub fn blend_matrix(palette: &[Mat4], joints: Joints, weights: Weights) -> Mat4 {
    let mut m = Mat4::ZERO;
    for k in 0..MAX_INFLUENCES {
        if weights[k] != 0.0 {
            m += palette[joints[k] as usize] * weights[k];
        }
    }
    m
}

/// LBS: position by the blended matrix; normal and tangent by its upper 3x3, renormalised.
/// (The 3x3 rather than its inverse transpose: exact for rotations and uniform scale, which is
/// what skeletons carry; the GPU does the same, so the two agree.)
pub fn skin_primitive(prim: &Primitive, palette: &[Mat4], out: &mut SkinnedVertices) {
    let n = prim.positions.len();
    out.positions.resize(n, Vec3::ZERO);
    out.normals.resize(n, Vec3::ZERO);
    out.tangents.resize(n, Vec4::ZERO);
    for i in 0..n {
        let m = blend_matrix(palette, prim.joints[i], prim.weights[i]);
        let m3 = Mat3::from_mat4(m);
        out.positions[i] = m.transform_point3(prim.positions[i]);
        out.normals[i] = (m3 * prim.normals[i]).normalize_or_zero();
        let t = prim.tangents[i];
        let tv = (m3 * t.truncate()).normalize_or_zero();
        out.tangents[i] = tv.extend(t.w);
    }
}
