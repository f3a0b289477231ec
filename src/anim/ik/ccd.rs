//! Cyclic coordinate descent with joint limits (Wang & Chen 1991; the limit handling follows
//! the swing-twist practice of game IK, e.g. Blow, "Inverse Kinematics with Joint Limits",
//! Game Developer 2002).
//!
//! One iteration walks the chain from the joint nearest the end effector to the root. Each
//! joint turns, about its own model-space position, by the rotation that brings the effector's
//! direction onto the target's (projected onto the hinge plane for a hinge), scaled by its
//! stiffness, and is then clamped back into its limits. Iteration stops when the effector is
//! within `tolerance` of the target or after `max_iterations`.
//!
//! The chain is standalone: `local[i]` is joint i's local transform relative to joint i - 1,
//! joint 0's relative to `root` (see [`super::Chain`] to take one out of a skeleton pose).

use super::{
    chain_to_model, check_chain, check_finite, check_len, check_range, rotation_of, scale_rotation, shortest_arc,
    swing_twist, twist_angle, IkError, Result, LENGTH_EPSILON,
};
use crate::asset::Transform;
use glam::{Mat4, Quat, Vec3};
use std::f32::consts::PI;

/// What a joint's local rotation may be, measured as `q = frame^-1 * local.rotation`, where
/// `frame` is the joint's limit frame ([`CcdJob::limit_frames`], identity by default). Axes are
/// in that frame (for the identity frame: the joint's local space, which for a rotation about
/// the axis is also the parent's). Angles in radians, right-hand rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointLimit {
    /// Any rotation.
    Free,
    /// Rotation about `axis` only, by an angle in `[min_angle, max_angle]` within [-pi, pi].
    Hinge { axis: Vec3, min_angle: f32, max_angle: f32 },
    /// Swing-twist limit, `q = swing * twist`: the twist about `twist_axis` is in
    /// `[twist_min, twist_max]` within [-pi, pi]; the swing (which tilts `twist_axis` away from
    /// itself) is at most `swing_max` in [0, pi].
    Cone { twist_axis: Vec3, swing_max: f32, twist_min: f32, twist_max: f32 },
}

impl JointLimit {
    /// The nearest allowed rotation, in the swing-twist sense: a hinge keeps only the twist
    /// about its axis and clamps its angle; a cone clamps twist angle and swing angle
    /// separately (keeping the swing's direction).
    pub fn clamp(&self, q: Quat) -> Quat {
        match *self {
            JointLimit::Free => q,
            JointLimit::Hinge { axis, min_angle, max_angle } => {
                let a = axis.normalize();
                let (_, twist) = swing_twist(q, a);
                Quat::from_axis_angle(a, twist_angle(twist, a).clamp(min_angle, max_angle))
            }
            JointLimit::Cone { twist_axis, swing_max, twist_min, twist_max } => {
                let a = twist_axis.normalize();
                let (swing, twist) = swing_twist(q, a);
                let twist = Quat::from_axis_angle(a, twist_angle(twist, a).clamp(twist_min, twist_max));
                (clamp_swing(swing, swing_max) * twist).normalize()
            }
        }
    }

    /// Whether `q` is within the limit, allowing `slack` radians.
    pub fn contains(&self, q: Quat, slack: f32) -> bool {
        match *self {
            JointLimit::Free => true,
            JointLimit::Hinge { axis, min_angle, max_angle } => {
                let a = axis.normalize();
                let (swing, twist) = swing_twist(q, a);
                let t = twist_angle(twist, a);
                super::rotation_angle(swing) <= slack && t >= min_angle - slack && t <= max_angle + slack
            }
            JointLimit::Cone { twist_axis, swing_max, twist_min, twist_max } => {
                let a = twist_axis.normalize();
                let (swing, twist) = swing_twist(q, a);
                let t = twist_angle(twist, a);
                super::rotation_angle(swing) <= swing_max + slack && t >= twist_min - slack && t <= twist_max + slack
            }
        }
    }

    fn validate(&self, joint: usize) -> Result<()> {
        let bad = |problem| Err(IkError::Joint { joint, problem });
        let in_circle = |a: f32| a.is_finite() && (-PI..=PI).contains(&a);
        match *self {
            JointLimit::Free => Ok(()),
            JointLimit::Hinge { axis, min_angle, max_angle } => {
                if !axis.is_finite() || axis.length() <= LENGTH_EPSILON {
                    return bad("hinge axis is zero or not finite");
                }
                if !in_circle(min_angle) || !in_circle(max_angle) || min_angle > max_angle {
                    return bad("hinge angles are not min <= max within [-pi, pi]");
                }
                Ok(())
            }
            JointLimit::Cone { twist_axis, swing_max, twist_min, twist_max } => {
                if !twist_axis.is_finite() || twist_axis.length() <= LENGTH_EPSILON {
                    return bad("cone twist axis is zero or not finite");
                }
                if !(swing_max.is_finite() && (0.0..=PI).contains(&swing_max)) {
                    return bad("cone swing_max is outside [0, pi]");
                }
                if !in_circle(twist_min) || !in_circle(twist_max) || twist_min > twist_max {
                    return bad("cone twist angles are not min <= max within [-pi, pi]");
                }
                Ok(())
            }
        }
    }
}

/// `swing` with its angle limited to `max` radians, axis kept.
fn clamp_swing(swing: Quat, max: f32) -> Quat {
    if super::rotation_angle(swing) <= max {
        return swing;
    }
    let s = if swing.w < 0.0 { -swing } else { swing };
    let axis = Vec3::new(s.x, s.y, s.z).normalize_or_zero();
    if axis == Vec3::ZERO {
        return Quat::IDENTITY;
    }
    Quat::from_axis_angle(axis, max)
}

/// One CCD solve over a standalone chain.
#[derive(Debug)]
pub struct CcdJob<'a> {
    /// Model-space matrix of the first joint's parent (identity for a skeleton root).
    pub root: Mat4,
    /// Joint local transforms, root-most first; joint i is the parent of joint i + 1. Only the
    /// rotations are changed; translations and scales are read.
    pub local: &'a [Transform],
    /// Per joint, what its local rotation may be.
    pub limits: &'a [JointLimit],
    /// Per joint, the local rotation limits are measured from (usually the rest rotation), so
    /// the constrained rotation is `frame^-1 * rotation`. `None`: identity frames.
    pub limit_frames: Option<&'a [Quat]>,
    /// Per joint, in [0, 1]: the fraction of each step's rotation the joint takes (1: all of it,
    /// 0: the joint never moves). Stiff joints leave more of the work to the others.
    pub stiffness: &'a [f32],
    /// Target position, in model space.
    pub target: Vec3,
    /// The effector, in the last joint's local space: the point that should reach the target
    /// (zero: the last joint's origin, which its own rotation cannot move).
    pub end_offset: Vec3,
    /// Aim (look-at) mode: when set, a forward axis in the last joint's local space (any
    /// non-zero length). The chain then turns so that the ray from the effector along this
    /// axis passes through the target, instead of moving the effector onto it.
    pub aim_axis: Option<Vec3>,
    /// Most iterations (full end-to-root sweeps); 0 only clamps the input into the limits.
    pub max_iterations: u32,
    /// Stop when the error is at most this: a distance in model units, or in aim mode an
    /// angle in radians between the forward axis and the direction to the target.
    pub tolerance: f32,
    /// Output: the solved local rotations, one per joint.
    pub rotations: &'a mut [Quat],
    /// Output: the solved model-space matrices, one per joint.
    pub model: &'a mut [Mat4],
}

/// What a chain solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkReport {
    /// Sweeps run.
    pub iterations: u32,
    /// Final error: distance from effector to target (model units), or in aim mode the angle
    /// (radians) between the forward axis and the direction to the target.
    pub error: f32,
    /// `error <= tolerance`.
    pub reached: bool,
}

/// The effector and, in aim mode, the forward direction, in model space.
#[derive(Clone, Copy)]
struct Effector {
    point: Vec3,
    forward: Option<Vec3>,
}

impl Effector {
    fn of(job: &CcdJob) -> Effector {
        let last = job.model[job.model.len() - 1];
        Effector {
            point: last.transform_point3(job.end_offset),
            forward: job.aim_axis.map(|a| last.transform_vector3(a).normalize_or_zero()),
        }
    }

    /// The point to swing onto the target. In aim mode, the point on the forward ray at the
    /// target's distance: as the ray turns onto the target, this point converges onto it.
    fn goal_point(&self, target: Vec3) -> Vec3 {
        match self.forward {
            None => self.point,
            Some(f) => self.point + f * (target - self.point).length(),
        }
    }

    fn error(&self, target: Vec3) -> f32 {
        match self.forward {
            None => (target - self.point).length(),
            Some(f) => {
                let to = target - self.point;
                if to.length() <= LENGTH_EPSILON || f == Vec3::ZERO {
                    0.0
                } else {
                    f.angle_between(to)
                }
            }
        }
    }

    /// Turn by model-space rotation `d` about `pivot`.
    fn rotate(&mut self, d: Quat, pivot: Vec3) {
        self.point = pivot + d * (self.point - pivot);
        self.forward = self.forward.map(|f| d * f);
    }
}

impl CcdJob<'_> {
    pub fn validate(&self) -> Result<()> {
        check_chain(&self.root, self.local)?;
        let n = self.local.len();
        check_len(self.limits.len(), n, "limits")?;
        check_len(self.stiffness.len(), n, "stiffness")?;
        check_len(self.rotations.len(), n, "rotations")?;
        check_len(self.model.len(), n, "model")?;
        if let Some(frames) = self.limit_frames {
            check_len(frames.len(), n, "limit_frames")?;
            if frames.iter().any(|f| !f.is_finite() || (f.length() - 1.0).abs() > 1e-3) {
                return Err(IkError::NonFinite { what: "limit frame (must be a finite unit quaternion)" });
            }
        }
        for (joint, (limit, &s)) in self.limits.iter().zip(self.stiffness).enumerate() {
            limit.validate(joint)?;
            if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
                return Err(IkError::Joint { joint, problem: "stiffness is outside [0, 1]" });
            }
        }
        check_finite(self.target.is_finite(), "target")?;
        check_finite(self.end_offset.is_finite(), "end_offset")?;
        if let Some(a) = self.aim_axis {
            check_finite(a.is_finite(), "aim_axis")?;
            if a.length() <= LENGTH_EPSILON {
                return Err(IkError::ZeroVector { what: "aim_axis" });
            }
        }
        check_range(self.tolerance, 0.0, f32::MAX, "tolerance")
    }

    /// Validate, then solve into `rotations` and `model`. The input rotations are first
    /// clamped into the limits, so every output rotation is within them even when no
    /// iteration runs.
    pub fn run(&mut self) -> Result<IkReport> {
        self.validate()?;
        for i in 0..self.local.len() {
            self.rotations[i] = self.clamp_joint(i, self.local[i].rotation.normalize());
        }
        chain_to_model(self.root, self.local, self.rotations, self.model);
        let mut error = Effector::of(self).error(self.target);
        let mut iterations = 0;
        while error > self.tolerance && iterations < self.max_iterations {
            self.sweep();
            chain_to_model(self.root, self.local, self.rotations, self.model);
            error = Effector::of(self).error(self.target);
            iterations += 1;
        }
        Ok(IkReport { iterations, error, reached: error <= self.tolerance })
    }

    /// `rotation` moved into joint `i`'s limits, through its limit frame.
    fn clamp_joint(&self, i: usize, rotation: Quat) -> Quat {
        let frame = self.limit_frames.map_or(Quat::IDENTITY, |f| f[i]);
        (frame * self.limits[i].clamp(frame.conjugate() * rotation)).normalize()
    }

    /// One end-to-root pass. `model` holds the matrices from before the pass: joint i's is
    /// still exact when it is reached, since only its descendants have moved; the effector is
    /// carried along rigidly with each turn.
    fn sweep(&mut self) {
        let mut eff = Effector::of(self);
        for i in (0..self.local.len()).rev() {
            let pivot = self.model[i].w_axis.truncate();
            let frame_rot = rotation_of(&self.model[i]);
            let from = eff.goal_point(self.target) - pivot;
            let to = self.target - pivot;
            let step = joint_step(&self.limits[i], frame_rot, from, to);
            let step = scale_rotation(step, self.stiffness[i]);
            let old = self.rotations[i];
            let new = self.clamp_joint(i, old * step);
            self.rotations[i] = new;
            // The local change actually made, in model space: Q * (old^-1 new) * Q^-1.
            let applied = frame_rot * (old.conjugate() * new) * frame_rot.conjugate();
            eff.rotate(applied.normalize(), pivot);
        }
    }
}

/// The local-space rotation of one CCD step for a joint whose model rotation is `q`: the turn
/// taking `from` onto `to` (both relative to the joint, model space). A hinge turns about its
/// axis by the signed angle between the two projected onto its plane; identity when either
/// projection vanishes.
fn joint_step(limit: &JointLimit, q: Quat, from: Vec3, to: Vec3) -> Quat {
    match *limit {
        JointLimit::Hinge { axis, .. } => {
            let local_axis = axis.normalize();
            let a = q * local_axis;
            let f = from - a * a.dot(from);
            let t = to - a * a.dot(to);
            if f.length() <= LENGTH_EPSILON || t.length() <= LENGTH_EPSILON {
                return Quat::IDENTITY;
            }
            let angle = f.cross(t).dot(a).atan2(f.dot(t));
            Quat::from_axis_angle(local_axis, angle)
        }
        _ => (q.conjugate() * shortest_arc(from, to) * q).normalize(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::fk::local_to_model;
    use crate::anim::ik::test_chains::{at, straight_chain};
    use crate::anim::ik::Chain;
    use crate::asset::{SkelNode, Skeleton};
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};

    struct Out {
        rotations: Vec<Quat>,
        model: Vec<Mat4>,
    }

    impl Out {
        fn new(n: usize) -> Out {
            Out { rotations: vec![Quat::IDENTITY; n], model: vec![Mat4::IDENTITY; n] }
        }
        fn effector(&self) -> Vec3 {
            self.model.last().unwrap().transform_point3(Vec3::X)
        }
    }

    /// A job over `local` with free joints, stiffness 1, effector +X on the last joint.
    fn job<'a>(
        local: &'a [Transform],
        limits: &'a [JointLimit],
        stiffness: &'a [f32],
        target: Vec3,
        out: &'a mut Out,
    ) -> CcdJob<'a> {
        CcdJob {
            root: Mat4::IDENTITY,
            local,
            limits,
            limit_frames: None,
            stiffness,
            target,
            end_offset: Vec3::X,
            aim_axis: None,
            max_iterations: 50,
            tolerance: 1e-4,
            rotations: &mut out.rotations,
            model: &mut out.model,
        }
    }

    fn free(n: usize) -> Vec<JointLimit> {
        vec![JointLimit::Free; n]
    }

    // --- Invalid inputs -------------------------------------------------------------------

    #[test]
    fn rejects_empty_chain() {
        let mut out = Out::new(0);
        let mut j = job(&[], &[], &[], Vec3::X, &mut out);
        assert_eq!(j.run(), Err(IkError::EmptyChain));
    }

    #[test]
    fn rejects_length_mismatches() {
        let local = straight_chain(3);
        let (limits, stiff) = (free(3), [1.0; 3]);
        let mut out = Out::new(3);
        let mut j = job(&local, &limits[..2], &stiff, Vec3::X, &mut out);
        assert!(matches!(j.run(), Err(IkError::LengthMismatch { what: "limits", .. })));
        let mut j = job(&local, &limits, &stiff[..1], Vec3::X, &mut out);
        assert!(matches!(j.run(), Err(IkError::LengthMismatch { what: "stiffness", .. })));
        let frames = [Quat::IDENTITY; 2];
        let mut j = job(&local, &limits, &stiff, Vec3::X, &mut out);
        j.limit_frames = Some(&frames);
        assert!(matches!(j.run(), Err(IkError::LengthMismatch { what: "limit_frames", .. })));
        let mut short = Out::new(2);
        let mut j = job(&local, &limits, &stiff, Vec3::X, &mut short);
        assert!(matches!(j.run(), Err(IkError::LengthMismatch { what: "rotations", .. })));
        short.rotations.push(Quat::IDENTITY);
        let mut j = job(&local, &limits, &stiff, Vec3::X, &mut short);
        assert!(matches!(j.run(), Err(IkError::LengthMismatch { what: "model", .. })));
    }

    #[test]
    fn rejects_non_finite_inputs() {
        let mut local = straight_chain(2);
        let (limits, stiff) = (free(2), [1.0; 2]);
        let mut out = Out::new(2);
        let mut j = job(&local, &limits, &stiff, Vec3::NAN, &mut out);
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "target" }));
        j.target = Vec3::X;
        j.end_offset = Vec3::INFINITY;
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "end_offset" }));
        j.end_offset = Vec3::X;
        j.root = Mat4::NAN;
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "root matrix" }));
        local[1].translation.y = f32::NAN;
        let mut j = job(&local, &limits, &stiff, Vec3::X, &mut out);
        assert!(matches!(j.run(), Err(IkError::Joint { joint: 1, .. })));
        local[1] = at(Vec3::X);
        local[0].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 2.0);
        let mut j = job(&local, &limits, &stiff, Vec3::X, &mut out);
        assert!(matches!(j.run(), Err(IkError::Joint { joint: 0, .. })));
    }

    #[test]
    fn rejects_bad_stiffness_tolerance_and_aim_axis() {
        let local = straight_chain(2);
        let limits = free(2);
        let mut out = Out::new(2);
        for s in [-0.5, 1.5, f32::NAN] {
            let stiffness = [1.0, s];
            let mut j = job(&local, &limits, &stiffness, Vec3::X, &mut out);
            assert!(matches!(j.run(), Err(IkError::Joint { joint: 1, .. })));
        }
        let mut j = job(&local, &limits, &[1.0; 2], Vec3::X, &mut out);
        j.tolerance = -1.0;
        assert!(matches!(j.run(), Err(IkError::OutOfRange { what: "tolerance", .. })));
        j.tolerance = f32::NAN;
        assert!(matches!(j.run(), Err(IkError::OutOfRange { what: "tolerance", .. })));
        j.tolerance = 0.0;
        j.aim_axis = Some(Vec3::ZERO);
        assert_eq!(j.run(), Err(IkError::ZeroVector { what: "aim_axis" }));
    }

    #[test]
    fn rejects_invalid_limits() {
        let local = straight_chain(1);
        let mut out = Out::new(1);
        let bad = [
            JointLimit::Hinge { axis: Vec3::ZERO, min_angle: 0.0, max_angle: 1.0 },
            JointLimit::Hinge { axis: Vec3::Z, min_angle: 1.0, max_angle: 0.0 },
            JointLimit::Hinge { axis: Vec3::Z, min_angle: -4.0, max_angle: 0.0 },
            JointLimit::Cone { twist_axis: Vec3::X, swing_max: -0.1, twist_min: 0.0, twist_max: 0.0 },
            JointLimit::Cone { twist_axis: Vec3::X, swing_max: 4.0, twist_min: 0.0, twist_max: 0.0 },
            JointLimit::Cone { twist_axis: Vec3::X, swing_max: 1.0, twist_min: 0.5, twist_max: -0.5 },
            JointLimit::Cone { twist_axis: Vec3::NAN, swing_max: 1.0, twist_min: 0.0, twist_max: 0.0 },
        ];
        for limit in bad {
            let mut j = job(&local, std::slice::from_ref(&limit), &[1.0], Vec3::X, &mut out);
            assert!(matches!(j.run(), Err(IkError::Joint { joint: 0, .. })), "{limit:?}");
        }
    }

    // --- Behaviour, worked by hand --------------------------------------------------------

    /// One free joint at the origin, effector at (1,0,0), target (0,2,0): out of reach. One
    /// sweep turns the joint +90 degrees about Z, leaving the effector at (0,1,0), error 1;
    /// the next sweep changes nothing, and iteration stops at the cap.
    #[test]
    fn single_joint_points_at_unreachable_target() {
        let local = straight_chain(1);
        let mut out = Out::new(1);
        let limits = free(1);
        let mut j = job(&local, &limits, &[1.0], Vec3::new(0.0, 2.0, 0.0), &mut out);
        j.max_iterations = 3;
        let r = j.run().unwrap();
        assert_eq!(r.iterations, 3);
        assert!((r.error - 1.0).abs() < 1e-5 && !r.reached);
        assert!(out.rotations[0].dot(Quat::from_rotation_z(FRAC_PI_2)).abs() > 1.0 - 1e-6);
        assert!((out.effector() - Vec3::Y).length() < 1e-5);
    }

    /// Two free links along +X, effector at (2,0,0), target (1,1,0).
    ///
    /// ```text
    ///        o target (1,1)
    ///        |
    ///   o----o----o
    ///   0    1    effector
    /// ```
    /// The sweep starts at joint 1, at (1,0,0): effector direction +X, target direction +Y, so
    /// it turns +90 degrees about Z and the effector lands on the target. Joint 0 then has
    /// nothing left to do: one iteration, joint 0 untouched.
    #[test]
    fn first_sweep_turns_the_end_joint_first() {
        let local = straight_chain(2);
        let limits = free(2);
        let mut out = Out::new(2);
        let r = job(&local, &limits, &[1.0; 2], Vec3::new(1.0, 1.0, 0.0), &mut out).run().unwrap();
        assert_eq!(r.iterations, 1);
        assert!(r.reached && r.error < 1e-5);
        assert!(out.rotations[0].dot(Quat::IDENTITY).abs() > 1.0 - 1e-6);
        assert!(out.rotations[1].dot(Quat::from_rotation_z(FRAC_PI_2)).abs() > 1.0 - 1e-6);
    }

    /// A hinge about Z limited to [0, 45] degrees, target (0,1,0): the joint stops at 45
    /// degrees, effector at (cos 45, sin 45, 0).
    #[test]
    fn hinge_stops_at_its_limit() {
        let local = straight_chain(1);
        let limit = [JointLimit::Hinge { axis: Vec3::Z, min_angle: 0.0, max_angle: FRAC_PI_4 }];
        let mut out = Out::new(1);
        let r = job(&local, &limit, &[1.0], Vec3::Y, &mut out).run().unwrap();
        assert!(!r.reached);
        let e = Vec3::new(FRAC_PI_4.cos(), FRAC_PI_4.sin(), 0.0);
        assert!((out.effector() - e).length() < 1e-5, "{}", out.effector());
    }

    /// Three free links along +X, effector at (3,0,0); target (1,2,0) at distance sqrt(5) <
    /// 3 is reachable and the solve gets within the tolerance.
    #[test]
    fn converges_for_reachable_target() {
        let local = straight_chain(3);
        let mut out = Out::new(3);
        let target = Vec3::new(1.0, 2.0, 0.0);
        let r = job(&local, &free(3), &[1.0; 3], target, &mut out).run().unwrap();
        assert!(r.reached, "{r:?}");
        assert!(r.iterations < 50);
        assert!((out.effector() - target).length() <= 1e-4);
    }

    /// A target that is already reached: zero iterations, rotations untouched.
    #[test]
    fn already_reached_runs_no_iteration() {
        let local = straight_chain(2);
        let mut out = Out::new(2);
        let r = job(&local, &free(2), &[1.0; 2], Vec3::new(2.0, 0.0, 0.0), &mut out).run().unwrap();
        assert_eq!(r.iterations, 0);
        assert_eq!(out.rotations, vec![Quat::IDENTITY; 2]);
    }

    /// Rotations outside their limits on input come out clamped, even with no iterations.
    #[test]
    fn input_outside_limits_is_clamped() {
        let mut local = straight_chain(1);
        local[0].rotation = Quat::from_rotation_z(1.0) * Quat::from_rotation_x(0.3);
        let limit = [JointLimit::Hinge { axis: Vec3::Z, min_angle: -0.5, max_angle: 0.5 }];
        let mut out = Out::new(1);
        let mut j = job(&local, &limit, &[1.0], Vec3::X, &mut out);
        j.max_iterations = 0;
        j.run().unwrap();
        assert!(out.rotations[0].dot(Quat::from_rotation_z(0.5)).abs() > 1.0 - 1e-6);
    }

    /// Limit frames: a hinge measured from a rest rotation of +90 degrees about Z, allowed
    /// [-0.1, 0.1] around it. Target on -X: the joint can only reach rest + 0.1.
    #[test]
    fn limits_measured_from_limit_frame() {
        let local = straight_chain(1);
        let limit = [JointLimit::Hinge { axis: Vec3::Z, min_angle: -0.1, max_angle: 0.1 }];
        let frames = [Quat::from_rotation_z(FRAC_PI_2)];
        let mut out = Out::new(1);
        let mut j = job(&local, &limit, &[1.0], -Vec3::X * 0.5, &mut out);
        j.limit_frames = Some(&frames);
        j.run().unwrap();
        let want = Quat::from_rotation_z(FRAC_PI_2 + 0.1);
        assert!(out.rotations[0].dot(want).abs() > 1.0 - 1e-6);
    }

    /// A skeleton whose arm chain sits under a rotated, translated body: the chain is taken
    /// out with `Chain`, solved, put back, and the skeleton's own FK puts the hand on target.
    ///
    /// ```text
    ///   body -> shoulder -> elbow -> wrist (effector +X of wrist)
    /// ```
    #[test]
    fn skeleton_chain_round_trip() {
        let node = |name: &str, parent, rest| SkelNode { name: name.into(), source_node: 0, parent, rest };
        let body =
            Transform { translation: Vec3::new(0.0, 1.0, 0.0), rotation: Quat::from_rotation_y(0.8), scale: Vec3::ONE };
        let skel = Skeleton {
            nodes: vec![
                node("body", None, body),
                node("shoulder", Some(0), at(Vec3::new(0.2, 0.3, 0.0))),
                node("elbow", Some(1), at(Vec3::X)),
                node("wrist", Some(2), at(Vec3::X)),
            ],
            ..Default::default()
        };
        let mut pose: Vec<Transform> = skel.nodes.iter().map(|n| n.rest).collect();
        let mut model = vec![Mat4::IDENTITY; 4];
        local_to_model(&skel, &pose, &mut model);
        assert!(matches!(Chain::new(&skel, &[1, 3]), Err(IkError::NotAChain { .. })));
        let chain = Chain::new(&skel, &[1, 2, 3]).unwrap();
        let mut local = vec![Transform::IDENTITY; 3];
        chain.gather(&pose, &mut local);
        let target = Vec3::new(1.0, 2.5, -1.0);
        let mut out = Out::new(3);
        let mut j = job(&local, &[JointLimit::Free; 3], &[1.0; 3], target, &mut out);
        j.root = chain.root_matrix(&skel, &model);
        assert!(j.run().unwrap().reached);
        chain.scatter(&out.rotations, &mut pose);
        local_to_model(&skel, &pose, &mut model);
        assert!((model[3].transform_point3(Vec3::X) - target).length() < 1e-3);
    }

    /// Look-at over a neck-head chain: the head's local +Z (eyes at 0.1 up the head) turns
    /// to face a target off to the side and above.
    #[test]
    fn aim_points_forward_axis_at_target() {
        let local = [at(Vec3::ZERO), at(Vec3::Y * 0.2)];
        let limits = [
            JointLimit::Cone { twist_axis: Vec3::Y, swing_max: 0.6, twist_min: -0.8, twist_max: 0.8 },
            JointLimit::Cone { twist_axis: Vec3::Y, swing_max: 0.6, twist_min: -0.8, twist_max: 0.8 },
        ];
        let target = Vec3::new(1.0, 1.0, 2.0);
        let mut out = Out::new(2);
        let mut j = job(&local, &limits, &[0.5, 1.0], target, &mut out);
        j.end_offset = Vec3::Y * 0.1;
        j.aim_axis = Some(Vec3::Z);
        j.tolerance = 1e-3;
        let r = j.run().unwrap();
        assert!(r.reached, "{r:?}");
        let head = out.model[1];
        let eyes = head.transform_point3(Vec3::Y * 0.1);
        let forward = head.transform_vector3(Vec3::Z);
        assert!(forward.angle_between(target - eyes) <= 1e-3);
    }

    // --- Degenerate cases and properties --------------------------------------------------

    /// Targets on top of a joint, the root, and the effector's own line: finite output.
    #[test]
    fn target_at_joint() {
        let local = straight_chain(3);
        for target in [Vec3::ZERO, Vec3::X, Vec3::X * 2.0, -Vec3::X * 3.0] {
            let mut out = Out::new(3);
            let r = job(&local, &free(3), &[1.0; 3], target, &mut out).run().unwrap();
            assert!(r.error.is_finite());
            assert!(out.rotations.iter().all(|q| q.is_finite()));
        }
    }

    #[test]
    fn zero_length_links_and_zero_offset() {
        let local = [at(Vec3::ZERO), at(Vec3::ZERO), at(Vec3::X)];
        let mut out = Out::new(3);
        let limits = free(3);
        let mut j = job(&local, &limits, &[1.0; 3], Vec3::new(0.3, 0.4, 0.0), &mut out);
        j.end_offset = Vec3::ZERO;
        let r = j.run().unwrap();
        assert!(r.error.is_finite() && out.rotations.iter().all(|q| q.is_finite()));
    }

    /// Stiffness 0 freezes a joint: with the root frozen the rest of the chain does the work.
    #[test]
    fn stiffness_zero_freezes_joint() {
        let local = straight_chain(3);
        let mut out = Out::new(3);
        let r = job(&local, &free(3), &[0.0, 1.0, 1.0], Vec3::new(2.0, 1.0, 0.0), &mut out).run().unwrap();
        assert!(r.reached);
        assert_eq!(out.rotations[0], Quat::IDENTITY);
    }

    /// Lower stiffness everywhere: larger error after one sweep and more sweeps to converge.
    #[test]
    fn stiffness_slows_convergence() {
        let local = straight_chain(4);
        let target = Vec3::new(1.0, 2.5, 0.5);
        let solve = |s: f32, iters: u32| {
            let (mut out, limits, stiffness) = (Out::new(4), free(4), [s; 4]);
            let mut j = job(&local, &limits, &stiffness, target, &mut out);
            j.max_iterations = iters;
            j.tolerance = 1e-3;
            j.run().unwrap()
        };
        let (stiff, loose) = (solve(0.3, 1), solve(1.0, 1));
        assert!(stiff.error > loose.error, "{stiff:?} vs {loose:?}");
        let (stiff, loose) = (solve(0.3, 500), solve(1.0, 500));
        assert!(stiff.reached && loose.reached);
        assert!(stiff.iterations > loose.iterations, "{stiff:?} vs {loose:?}");
    }

    /// A 4-joint chain mixing hinges, cones and a free joint, 1,000 pseudo-random targets in
    /// and out of reach, random limit frames and stiffness: every output rotation is within
    /// its limits (1e-4 rad slack) and nothing is NaN.
    #[test]
    fn limits_never_exceeded_over_random_targets() {
        let mut seed = 12345u32;
        let mut rnd = move || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let limits = [
            JointLimit::Cone { twist_axis: Vec3::X, swing_max: 0.9, twist_min: -0.4, twist_max: 0.2 },
            JointLimit::Hinge { axis: Vec3::Z, min_angle: -1.2, max_angle: 0.1 },
            JointLimit::Hinge { axis: Vec3::new(0.0, 1.0, 1.0), min_angle: 0.0, max_angle: 2.0 },
            JointLimit::Cone { twist_axis: Vec3::new(1.0, 0.5, 0.0), swing_max: 0.3, twist_min: -3.0, twist_max: 3.0 },
        ];
        let frames = [Quat::IDENTITY, Quat::from_rotation_y(0.3), Quat::IDENTITY, Quat::from_rotation_x(-0.7)];
        let mut local = straight_chain(4);
        for _ in 0..1000 {
            for t in local.iter_mut() {
                t.rotation = Quat::from_scaled_axis(Vec3::new(rnd(), rnd(), rnd()) * 2.0);
            }
            let target = Vec3::new(rnd(), rnd(), rnd()) * 5.0;
            let stiffness = [rnd().abs(), rnd().abs(), 1.0, rnd().abs()];
            let mut out = Out::new(4);
            let mut j = job(&local, &limits, &stiffness, target, &mut out);
            j.limit_frames = Some(&frames);
            j.max_iterations = 20;
            let r = j.run().unwrap();
            assert!(r.error.is_finite());
            for (i, limit) in limits.iter().enumerate() {
                let q = frames[i].conjugate() * out.rotations[i];
                assert!(q.is_finite());
                assert!(limit.contains(q, 1e-4), "joint {i}: {q:?} outside {limit:?}");
            }
        }
    }
}
