//! Inverse kinematics: analytic two-bone IK, CCD with joint limits, and FABRIK for comparison.
//! Pure math on glam types; no Vulkan.
//!
//! Spaces. *Model space* is the skeleton's root frame, the space of [`super::local_to_model`]'s
//! output. A joint's *local space* is the frame of its own model matrix (the frame its children's
//! translations are expressed in). Angles are radians; lengths are model-space units.
//!
//! Correction convention, shared by every solver here: a local-space correction `c` is
//! post-multiplied onto the joint's local rotation, `local.rotation = local.rotation * c`, so it
//! rotates the joint about its own axes. The chain solvers ([`ccd`], [`fabrik`]) write the final
//! local rotations directly; [`apply_correction`] is the one place the convention is written.
//!
//! Scale: the solvers read rotations out of model matrices and treat scale as uniform (as
//! ozz-animation's IK jobs do). Non-uniform scale on a chain joint gives an approximate answer,
//! never a NaN.
//!
//! Jobs follow ozz-animation's shape: a struct of inputs and borrowed output slices,
//! `validate()` then `run()`, nothing allocated per call.

pub mod apply;
pub mod ccd;
pub mod fabrik;
pub mod two_bone;

pub use ccd::{CcdJob, IkReport, JointLimit};
pub use fabrik::{rotation_distribution, FabrikJob};
pub use two_bone::{TwoBoneCorrection, TwoBoneJob};

use crate::asset::{Skeleton, Transform};
use glam::{Mat3, Mat4, Quat, Vec3};
use std::f32::consts::PI;

/// Lengths below this (model units) are treated as zero: directions built from them are
/// undefined, and the solvers fall back to "no rotation" rather than divide.
pub const LENGTH_EPSILON: f32 = 1e-6;

/// Why a job refused to run. Every variant is bad input: the job wrote nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error("{what} is not finite")]
    NonFinite { what: &'static str },
    #[error("{what} = {value} is outside [{min}, {max}]")]
    OutOfRange { what: &'static str, value: f32, min: f32, max: f32 },
    #[error("{what} has zero length")]
    ZeroVector { what: &'static str },
    #[error("{what} has {got} entries, the chain has {expected} joints")]
    LengthMismatch { what: &'static str, expected: usize, got: usize },
    #[error("the chain has no joints")]
    EmptyChain,
    #[error("joint {joint}: {problem}")]
    Joint { joint: usize, problem: &'static str },
    #[error("node {child} is not a child of node {parent}")]
    NotAChain { parent: u32, child: u32 },
}

pub type Result<T> = std::result::Result<T, IkError>;

/// Apply a local-space correction: `local.rotation = local.rotation * correction` (renormalised).
pub fn apply_correction(local: &mut Transform, correction: Quat) {
    local.rotation = (local.rotation * correction).normalize();
}

/// The rotation taking direction `from` onto direction `to` by the shortest arc (neither needs
/// to be unit). Identity when either is shorter than [`LENGTH_EPSILON`] or not finite; for
/// opposite vectors a half turn about an axis perpendicular to `from` (any one: the answer is
/// not unique). Built from the half-way quaternion `(from x to, 1 + from . to)`, normalised.
pub fn shortest_arc(from: Vec3, to: Vec3) -> Quat {
    let (lf, lt) = (from.length(), to.length());
    // Written so that NaN lengths also take the identity branch.
    if !(lf > LENGTH_EPSILON && lt > LENGTH_EPSILON) {
        return Quat::IDENTITY;
    }
    let (f, t) = (from / lf, to / lt);
    let d = f.dot(t);
    if d < -1.0 + 1e-6 {
        return Quat::from_axis_angle(f.any_orthonormal_vector(), PI);
    }
    let c = f.cross(t);
    Quat::from_xyzw(c.x, c.y, c.z, 1.0 + d).normalize()
}

/// Swing-twist decomposition `q = swing * twist`: `twist` rotates about `axis` (unit), `swing`
/// about an axis perpendicular to it. When `q` is a half turn about a perpendicular axis the
/// twist is undefined and taken as identity.
pub fn swing_twist(q: Quat, axis: Vec3) -> (Quat, Quat) {
    let p = axis * Vec3::new(q.x, q.y, q.z).dot(axis);
    let t = Quat::from_xyzw(p.x, p.y, p.z, q.w);
    let len = t.length();
    let twist = if len > LENGTH_EPSILON { t / len } else { Quat::IDENTITY };
    ((q * twist.conjugate()).normalize(), twist)
}

/// Signed angle of a rotation about `axis` (unit) that is known to rotate about that axis (a
/// twist from [`swing_twist`]), in [-pi, pi], right-hand rule.
pub fn twist_angle(twist: Quat, axis: Vec3) -> f32 {
    let s = Vec3::new(twist.x, twist.y, twist.z).dot(axis);
    wrap_angle(2.0 * s.atan2(twist.w))
}

/// Unsigned rotation angle of a unit quaternion, in [0, pi] (q and -q give the same angle).
pub fn rotation_angle(q: Quat) -> f32 {
    2.0 * Vec3::new(q.x, q.y, q.z).length().atan2(q.w.abs())
}

/// `a` wrapped into [-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    if (-PI..=PI).contains(&a) {
        return a;
    }
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    w.clamp(-PI, PI)
}

/// `a` wrapped into [-pi, pi], then clamped into [min, max] (radians, min <= max).
pub fn clamp_angle(a: f32, min: f32, max: f32) -> f32 {
    wrap_angle(a).clamp(min, max)
}

/// `q` with its rotation angle scaled by `s` in [0, 1], on the shorter arc: the "fraction of a
/// step" that stiffness applies.
pub fn scale_rotation(q: Quat, s: f32) -> Quat {
    let q = if q.w < 0.0 { -q } else { q };
    let axis = Vec3::new(q.x, q.y, q.z);
    let len = axis.length();
    if len <= LENGTH_EPSILON {
        return Quat::IDENTITY;
    }
    Quat::from_axis_angle(axis / len, rotation_angle(q) * s)
}

/// The rotation part of a model matrix, robust to zero and negative scale: each axis column is
/// normalised (identity when one is shorter than [`LENGTH_EPSILON`]), and a mirrored frame has
/// its x axis flipped. Exact for uniform scale.
pub fn rotation_of(m: &Mat4) -> Quat {
    let cols = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
    if cols.iter().any(|c| !c.is_finite() || c.length() <= LENGTH_EPSILON) {
        return Quat::IDENTITY;
    }
    let mut x = cols[0].normalize();
    let y = cols[1].normalize();
    let z = cols[2].normalize();
    if x.cross(y).dot(z) < 0.0 {
        x = -x;
    }
    let q = Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize();
    if q.is_finite() {
        q
    } else {
        Quat::IDENTITY
    }
}

/// Forward kinematics of a standalone chain: `model[0] = root * local(0)`, `model[i] =
/// model[i - 1] * local(i)`, where `local(i)` is `local[i]` with its rotation replaced by
/// `rotations[i]`. `root` is the model-space matrix of the first joint's parent.
pub fn chain_to_model(root: Mat4, local: &[Transform], rotations: &[Quat], model: &mut [Mat4]) {
    assert!(local.len() == rotations.len() && local.len() == model.len());
    let mut parent = root;
    for i in 0..local.len() {
        let t = Transform { rotation: rotations[i], ..local[i] };
        model[i] = parent * t.to_mat4();
        parent = model[i];
    }
}

/// A run of skeleton nodes, root-most first, each the parent of the next: the joints a chain
/// solver moves. Gathers a standalone chain out of a skeleton pose and scatters the solved
/// rotations back.
#[derive(Clone, Copy, Debug)]
pub struct Chain<'a> {
    /// Skeleton node indices, root-most first.
    pub joints: &'a [u32],
}

impl<'a> Chain<'a> {
    /// Checks that `joints` is non-empty, in range, and that each node is the parent of the next.
    pub fn new(skel: &Skeleton, joints: &'a [u32]) -> Result<Self> {
        if joints.is_empty() {
            return Err(IkError::EmptyChain);
        }
        for &j in joints {
            if j as usize >= skel.nodes.len() {
                return Err(IkError::Joint { joint: j as usize, problem: "node index out of range" });
            }
        }
        for w in joints.windows(2) {
            if skel.nodes[w[1] as usize].parent != Some(w[0]) {
                return Err(IkError::NotAChain { parent: w[0], child: w[1] });
            }
        }
        Ok(Chain { joints })
    }

    /// Model-space matrix of the first joint's parent (identity for a root), from the whole
    /// skeleton's model matrices.
    pub fn root_matrix(&self, skel: &Skeleton, model: &[Mat4]) -> Mat4 {
        match skel.nodes[self.joints[0] as usize].parent {
            Some(p) => model[p as usize],
            None => Mat4::IDENTITY,
        }
    }

    /// Copy the chain joints' local transforms out of a whole-skeleton pose.
    pub fn gather(&self, pose: &[Transform], out: &mut [Transform]) {
        assert_eq!(out.len(), self.joints.len());
        for (o, &j) in out.iter_mut().zip(self.joints) {
            *o = pose[j as usize];
        }
    }

    /// Write solved local rotations back into a whole-skeleton pose.
    pub fn scatter(&self, rotations: &[Quat], pose: &mut [Transform]) {
        assert_eq!(rotations.len(), self.joints.len());
        for (&r, &j) in rotations.iter().zip(self.joints) {
            pose[j as usize].rotation = r;
        }
    }
}

/// Validation shared by the jobs.
pub(crate) fn check_finite(ok: bool, what: &'static str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(IkError::NonFinite { what })
    }
}

pub(crate) fn check_range(value: f32, min: f32, max: f32, what: &'static str) -> Result<()> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(IkError::OutOfRange { what, value, min, max })
    }
}

pub(crate) fn check_len(got: usize, expected: usize, what: &'static str) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(IkError::LengthMismatch { what, expected, got })
    }
}

/// Checks a standalone chain's root and local transforms (finite, unit rotations).
pub(crate) fn check_chain(root: &Mat4, local: &[Transform]) -> Result<()> {
    if local.is_empty() {
        return Err(IkError::EmptyChain);
    }
    check_finite(root.is_finite(), "root matrix")?;
    for (joint, t) in local.iter().enumerate() {
        if !(t.translation.is_finite() && t.rotation.is_finite() && t.scale.is_finite()) {
            return Err(IkError::Joint { joint, problem: "local transform is not finite" });
        }
        if (t.rotation.length() - 1.0).abs() > 1e-3 {
            return Err(IkError::Joint { joint, problem: "local rotation is not a unit quaternion" });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    fn close(a: Quat, b: Quat, eps: f32) -> bool {
        a.dot(b).abs() > 1.0 - eps
    }

    #[test]
    fn shortest_arc_zero_and_nan_vectors_are_identity() {
        assert_eq!(shortest_arc(Vec3::ZERO, Vec3::X), Quat::IDENTITY);
        assert_eq!(shortest_arc(Vec3::X, Vec3::ZERO), Quat::IDENTITY);
        assert_eq!(shortest_arc(Vec3::NAN, Vec3::X), Quat::IDENTITY);
    }

    #[test]
    fn shortest_arc_quarter_turn() {
        let q = shortest_arc(Vec3::X * 3.0, Vec3::Y * 0.5);
        assert!(close(q, Quat::from_rotation_z(FRAC_PI_2), 1e-6));
    }

    #[test]
    fn shortest_arc_opposite_vectors_is_half_turn() {
        for from in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 2.0, -3.0)] {
            let q = shortest_arc(from, -from);
            assert!(q.is_finite());
            assert!((q * from.normalize() + from.normalize()).length() < 1e-5);
        }
        // Nearly opposite: still finite and still maps from onto to.
        let to = Vec3::new(-1.0, 1e-4, 0.0);
        let q = shortest_arc(Vec3::X, to);
        assert!((q * Vec3::X - to.normalize()).length() < 1e-3);
    }

    #[test]
    fn swing_twist_recomposes() {
        let q = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
        let (s, t) = swing_twist(q, Vec3::Y);
        assert!(close(s * t, q, 1e-6));
        // The swing moves no component about the axis, the twist only rotates about it.
        assert!(Vec3::new(s.x, s.y, s.z).dot(Vec3::Y).abs() < 1e-6);
        assert!(Vec3::new(t.x, t.y, t.z).cross(Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn swing_twist_half_turn_swing_has_identity_twist() {
        let q = Quat::from_rotation_x(PI);
        let (s, t) = swing_twist(q, Vec3::Y);
        assert_eq!(t, Quat::IDENTITY);
        assert!(close(s, q, 1e-6));
    }

    #[test]
    fn twist_angle_is_signed_and_wrapped() {
        assert!((twist_angle(Quat::from_rotation_z(0.5), Vec3::Z) - 0.5).abs() < 1e-6);
        assert!((twist_angle(Quat::from_rotation_z(-0.5), Vec3::Z) + 0.5).abs() < 1e-6);
        // -q is the same rotation: same angle.
        assert!((twist_angle(-Quat::from_rotation_z(0.5), Vec3::Z) - 0.5).abs() < 1e-5);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-5 || (wrap_angle(3.0 * PI) + PI).abs() < 1e-5);
        assert_eq!(clamp_angle(2.0, -1.0, 1.0), 1.0);
    }

    #[test]
    fn scale_rotation_fractions() {
        let q = Quat::from_rotation_y(1.0);
        assert!(close(scale_rotation(q, 0.25), Quat::from_rotation_y(0.25), 1e-6));
        assert!(close(scale_rotation(-q, 0.5), Quat::from_rotation_y(0.5), 1e-6));
        assert_eq!(scale_rotation(q, 0.0), Quat::IDENTITY);
    }

    #[test]
    fn rotation_of_zero_and_mirrored_scale() {
        assert_eq!(rotation_of(&Mat4::from_scale(Vec3::ZERO)), Quat::IDENTITY);
        let r = Quat::from_rotation_x(0.4);
        let m = Mat4::from_scale_rotation_translation(Vec3::splat(3.0), r, Vec3::ONE);
        assert!(close(rotation_of(&m), r, 1e-6));
        let mirrored = Mat4::from_scale_rotation_translation(Vec3::new(-1.0, 1.0, 1.0), r, Vec3::ONE);
        assert!(rotation_of(&mirrored).is_finite());
    }
}

/// Chains the solver tests share.
#[cfg(test)]
pub(crate) mod test_chains {
    use crate::asset::Transform;
    use glam::Vec3;

    pub fn at(t: Vec3) -> Transform {
        Transform { translation: t, ..Transform::IDENTITY }
    }

    /// `n` links of length 1 along +X: joint 0 at the origin, the effector (end_offset +X)
    /// at (n, 0, 0).
    ///
    /// ```text
    ///   o----o----o----o - - > effector
    ///   0    1    2    3
    /// ```
    pub fn straight_chain(n: usize) -> Vec<Transform> {
        (0..n).map(|i| at(if i == 0 { Vec3::ZERO } else { Vec3::X })).collect()
    }
}
