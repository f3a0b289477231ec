//! Dual-quaternion skinning (Kavan, Collins, Žára, O'Sullivan 2007, "Skinning with dual
//! quaternions"). Mirrors shaders/dq.wgsl (palette matrices to dual quaternions) and the
//! `main_dqs` entry of shaders/skin.wgsl (the blend).
//!
//! Each palette matrix `M = [A | t]` is split into a uniform scale `s`, a rotation `R = A / s`
//! and the translation `t`; `(R, t)` becomes a unit dual quaternion `q_r + ε q_d` with
//! `q_d = ½ (t, 0) q_r`. A vertex blends its influences' dual quaternions with its weights
//! (each sign-aligned with the first influence's rotation, the hemisphere rule), divides by
//! the length of the blended rotation, and applies the result to `s_b p`, where `s_b` is the
//! weighted mean of the influences' scales (scale is applied before the rigid motion, as in
//! `M p = R (s p) + t`). Normals and tangents are rotated by the blended rotation.
//!
//! **Scale rule.** A palette matrix counts as rigid-with-uniform-scale when its three columns
//! have lengths within [`UNIFORM_SCALE_TOLERANCE`] of their mean, are orthogonal to within
//! the same tolerance (relative to s²), and its determinant is positive. A vertex with any
//! non-zero influence that is not (non-uniform scale, shear, a mirror) is skinned with LBS
//! instead, exactly as [`super::skin`] does.

use crate::asset::{Primitive, MAX_INFLUENCES};
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

use super::skin::{blend_matrix, SkinnedVertices};

/// Relative tolerance of the uniform-scale test (column lengths and orthogonality).
pub const UNIFORM_SCALE_TOLERANCE: f32 = 1e-3;

/// One palette entry as a dual quaternion: rotation `real`, `dual = ½ (t, 0) real`, the
/// uniform scale, and whether the matrix was rigid with uniform scale at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualQuat {
    pub real: Quat,
    pub dual: Quat,
    pub scale: f32,
    pub uniform: bool,
}

impl DualQuat {
    pub const IDENTITY: DualQuat =
        DualQuat { real: Quat::IDENTITY, dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), scale: 1.0, uniform: true };

    /// Packed as the GPU stores it: real (xyzw), dual (xyzw), (scale, uniform ? 1 : 0, 0, 0).
    pub fn to_rows(&self) -> [[f32; 4]; 3] {
        [self.real.to_array(), self.dual.to_array(), [self.scale, if self.uniform { 1.0 } else { 0.0 }, 0.0, 0.0]]
    }
}

/// Rotation matrix (orthonormal, det +1) to a unit quaternion with w >= 0 where the trace
/// branch is taken. The branch structure (Shepperd's) is the one dq.wgsl uses, so the two
/// pick the same sign.
pub fn quat_from_rotation(m: Mat3) -> Quat {
    let (c0, c1, c2) = (m.x_axis, m.y_axis, m.z_axis);
    // m[col][row]: m00 = c0.x, m01 = c1.x (row 0, column 1), ...
    let (m00, m11, m22) = (c0.x, c1.y, c2.z);
    let tr = m00 + m11 + m22;
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        Vec4::new((c1.z - c2.y) / s, (c2.x - c0.z) / s, (c0.y - c1.x) / s, 0.25 * s)
    } else if m00 > m11 && m00 > m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        Vec4::new(0.25 * s, (c1.x + c0.y) / s, (c2.x + c0.z) / s, (c1.z - c2.y) / s)
    } else if m11 > m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        Vec4::new((c1.x + c0.y) / s, 0.25 * s, (c2.y + c1.z) / s, (c2.x - c0.z) / s)
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        Vec4::new((c2.x + c0.z) / s, (c2.y + c1.z) / s, 0.25 * s, (c0.y - c1.x) / s)
    };
    Quat::from_vec4(q.normalize())
}

/// A palette matrix as a dual quaternion (see the module's scale rule).
pub fn from_matrix(m: Mat4) -> DualQuat {
    let a = Mat3::from_mat4(m);
    let t = m.w_axis.truncate();
    let (l0, l1, l2) = (a.x_axis.length(), a.y_axis.length(), a.z_axis.length());
    let s = (l0 + l1 + l2) / 3.0;
    let tol = UNIFORM_SCALE_TOLERANCE;
    let lengths_ok = s > 0.0 && (l0 - s).abs() <= tol * s && (l1 - s).abs() <= tol * s && (l2 - s).abs() <= tol * s;
    let s2 = s * s;
    let ortho = a.x_axis.dot(a.y_axis).abs() <= tol * s2
        && a.x_axis.dot(a.z_axis).abs() <= tol * s2
        && a.y_axis.dot(a.z_axis).abs() <= tol * s2;
    let uniform = lengths_ok && ortho && a.determinant() > 0.0;
    if !uniform {
        return DualQuat {
            real: Quat::IDENTITY,
            dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            scale: 1.0,
            uniform: false,
        };
    }
    let real = quat_from_rotation(a * (1.0 / s));
    let dual = Quat::from_xyzw(t.x, t.y, t.z, 0.0) * real * 0.5;
    DualQuat { real, dual, scale: s, uniform: true }
}

/// The dual quaternion of every palette matrix (what dq.wgsl writes per visible instance).
pub fn palette_to_dq(palette: &[Mat4], out: &mut Vec<DualQuat>) {
    out.clear();
    out.extend(palette.iter().map(|&m| from_matrix(m)));
}

/// The blended, normalised dual quaternion of one vertex and its blended scale; `None` when
/// an influence is not rigid with uniform scale (the vertex falls back to LBS).
pub fn blend(
    dq: &[DualQuat],
    joints: &[u16; MAX_INFLUENCES],
    weights: &[f32; MAX_INFLUENCES],
) -> Option<(Vec4, Vec4, f32)> {
    let first = dq[joints[0] as usize].real;
    let (mut r, mut d, mut s) = (Vec4::ZERO, Vec4::ZERO, 0.0f32);
    for k in 0..MAX_INFLUENCES {
        let w = weights[k];
        if w == 0.0 {
            continue;
        }
        let e = dq[joints[k] as usize];
        if !e.uniform {
            return None;
        }
        // Hemisphere alignment against the first influence: q and -q are the same rotation,
        // but only the one on the first's side blends along the short way.
        let sw = if Vec4::from(e.real).dot(Vec4::from(first)) < 0.0 { -w } else { w };
        r += Vec4::from(e.real) * sw;
        d += Vec4::from(e.dual) * sw;
        s += e.scale * w;
    }
    let len = r.length();
    if len <= 0.0 {
        return None;
    }
    Some((r / len, d / len, s))
}

/// Apply a normalised blended dual quaternion to a point: rotate, then translate by
/// 2 (w_r d_v - w_d r_v + r_v × d_v) (Kavan et al.'s vertex shader).
pub fn transform_point(r: Vec4, d: Vec4, p: Vec3) -> Vec3 {
    rotate(r, p) + translation(r, d)
}

pub fn rotate(r: Vec4, v: Vec3) -> Vec3 {
    let rv = r.truncate();
    v + 2.0 * rv.cross(rv.cross(v) + r.w * v)
}

fn translation(r: Vec4, d: Vec4) -> Vec3 {
    let (rv, dv) = (r.truncate(), d.truncate());
    2.0 * (r.w * dv - d.w * rv + rv.cross(dv))
}

/// DQS of one primitive. `palette` is the LBS palette (for the fallback) and `dq` its dual
/// quaternions ([`palette_to_dq`]).
pub fn skin_primitive_dqs(prim: &Primitive, palette: &[Mat4], dq: &[DualQuat], out: &mut SkinnedVertices) {
    let n = prim.positions.len();
    out.positions.resize(n, Vec3::ZERO);
    out.normals.resize(n, Vec3::ZERO);
    out.tangents.resize(n, Vec4::ZERO);
    for i in 0..n {
        let t = prim.tangents[i];
        match blend(dq, &prim.joints[i], &prim.weights[i]) {
            Some((r, d, s)) => {
                out.positions[i] = transform_point(r, d, prim.positions[i] * s);
                out.normals[i] = rotate(r, prim.normals[i]).normalize_or_zero();
                out.tangents[i] = rotate(r, t.truncate()).normalize_or_zero().extend(t.w);
            }
            None => {
                let m = blend_matrix(palette, prim.joints[i], prim.weights[i]);
                let m3 = Mat3::from_mat4(m);
                out.positions[i] = m.transform_point3(prim.positions[i]);
                out.normals[i] = (m3 * prim.normals[i]).normalize_or_zero();
                out.tangents[i] = (m3 * t.truncate()).normalize_or_zero().extend(t.w);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_round_trip_rigid_and_uniform_scale() {
        for (axis, angle, t, s) in [
            (Vec3::Y, 0.3, Vec3::new(1.0, 2.0, 3.0), 1.0),
            (Vec3::new(1.0, 1.0, 0.0).normalize(), 2.9, Vec3::new(-4.0, 0.5, 0.0), 0.01),
            (Vec3::Z, std::f32::consts::PI, Vec3::ZERO, 2.5),
            (Vec3::X, -3.1, Vec3::new(0.0, 0.0, 9.0), 1.0),
        ] {
            let m = Mat4::from_scale_rotation_translation(Vec3::splat(s), Quat::from_axis_angle(axis, angle), t);
            let e = from_matrix(m);
            assert!(e.uniform);
            assert!((e.scale - s).abs() <= 1e-5 * s);
            let p = Vec3::new(0.3, -0.7, 1.1);
            let r = Vec4::from(e.real);
            let got = transform_point(r, Vec4::from(e.dual), p * e.scale);
            assert!(
                got.abs_diff_eq(m.transform_point3(p), 1e-4 * (1.0 + t.length())),
                "{got} vs {}",
                m.transform_point3(p)
            );
        }
    }

    #[test]
    fn non_uniform_scale_shear_and_mirror_are_not_uniform() {
        let q = Quat::from_rotation_y(0.4);
        assert!(!from_matrix(Mat4::from_scale_rotation_translation(Vec3::new(1.0, 1.1, 1.0), q, Vec3::ONE)).uniform);
        assert!(!from_matrix(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0))).uniform);
        let mut shear = Mat4::IDENTITY;
        shear.y_axis.x = 0.2;
        assert!(!from_matrix(shear).uniform);
        assert!(from_matrix(Mat4::from_scale_rotation_translation(Vec3::splat(1.0004), q, Vec3::ONE)).uniform);
    }

    fn skin(mode: u8, prim: &Primitive, palette: &[Mat4]) -> SkinnedVertices {
        let mut out = SkinnedVertices::default();
        if mode == 0 {
            super::super::skin::skin_primitive(prim, palette, &mut out);
        } else {
            let mut dq = Vec::new();
            palette_to_dq(palette, &mut dq);
            skin_primitive_dqs(prim, palette, &dq, &mut out);
        }
        out
    }

    /// The twist cylinder's palette with the upper joint turned `deg` about the axis.
    fn twisted(deg: f32) -> (crate::asset::Model, Vec<Mat4>) {
        use crate::anim::{local_to_model, model_to_palette, sample_blended, Layer};
        let m = crate::asset::cylinder::twist_cylinder();
        let mut local = vec![crate::asset::Transform::IDENTITY; 2];
        let layer = Layer::new(0, crate::asset::cylinder::time_for_twist(deg), 1.0);
        sample_blended(&m.skeleton, &m.clips, &[layer], &mut local);
        let mut g = vec![Mat4::IDENTITY; 2];
        local_to_model(&m.skeleton, &local, &mut g);
        let mut pal = vec![Mat4::IDENTITY; 2];
        model_to_palette(&m.skeleton, &g, Mat4::from_scale(Vec3::splat(1.3)), &mut pal);
        (m, pal)
    }

    #[test]
    fn dqs_equals_lbs_for_one_influence_and_for_all_weight_on_one_joint() {
        let (m, pal) = twisted(120.0);
        let mut p = m.primitives[0].clone();
        // One influence per vertex (the nearer joint), and the same joint in every slot.
        for (j, w) in p.joints.iter_mut().zip(p.weights.iter_mut()) {
            let k = if w[0] >= w[1] { j[0] } else { j[1] };
            let single = (0..MAX_INFLUENCES).map(|i| if i < 3 { 1.0 / 3.0 } else { 0.0 }).collect::<Vec<_>>();
            *j = [k; MAX_INFLUENCES];
            w.copy_from_slice(&single);
        }
        let (a, b) = (skin(0, &p, &pal), skin(1, &p, &pal));
        for v in 0..p.positions.len() {
            assert!(
                a.positions[v].abs_diff_eq(b.positions[v], 1e-5),
                "vertex {v}: {} vs {}",
                a.positions[v],
                b.positions[v]
            );
            assert!(a.normals[v].abs_diff_eq(b.normals[v], 1e-5));
        }
        for (j, w) in p.joints.iter_mut().zip(p.weights.iter_mut()) {
            *w = crate::asset::single_weight();
            let other = j[0] ^ 1;
            j[1..].fill(other);
        }
        let (a, b) = (skin(0, &p, &pal), skin(1, &p, &pal));
        assert!(a.positions.iter().zip(&b.positions).all(|(x, y)| x.abs_diff_eq(*y, 1e-5)));
    }

    #[test]
    fn dqs_keeps_the_twisted_cylinders_cross_section_where_lbs_collapses() {
        use crate::asset::cylinder::{cross_section_area, ring_vertex, LENGTH, MIDDLE_RING, SEGMENTS};
        for deg in [90.0, 150.0] {
            let (m, pal) = twisted(deg);
            let p = &m.primitives[0];
            let ring = |out: &SkinnedVertices| -> f32 {
                let pts: Vec<Vec3> = (0..SEGMENTS).map(|s| out.positions[ring_vertex(MIDDLE_RING, s)]).collect();
                cross_section_area(&pts, pal[0].transform_point3(Vec3::Y * LENGTH * 0.5), Vec3::Y)
            };
            let rest: Vec<Vec3> =
                (0..SEGMENTS).map(|s| pal[0].transform_point3(p.positions[ring_vertex(MIDDLE_RING, s)])).collect();
            let a0 = cross_section_area(&rest, pal[0].transform_point3(Vec3::Y * LENGTH * 0.5), Vec3::Y);
            let (lbs, dqs) = (ring(&skin(0, p, &pal)) / a0, ring(&skin(1, p, &pal)) / a0);
            assert!((dqs - 1.0).abs() <= 0.02, "{deg} degrees: DQS keeps {:.1} % of the area", dqs * 100.0);
            if deg >= 150.0 {
                assert!(lbs < 0.7, "{deg} degrees: LBS keeps {:.1} %, expected a collapse", lbs * 100.0);
            }
        }
    }
}
