//! Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist), after ozz-animation's
//! `IKTwoBoneJob`: the law of cosines gives the mid joint's bend, a shortest-arc rotation of
//! the start joint aims the limb at the target, and a roll about the start-to-target axis puts
//! the bend plane through the pole vector.
//!
//! ```text
//!   pole ^        mid (knee)
//!        |        o
//!        |   l1 /   \ l2
//!        |     /     \
//!   start o----------->o end, moved onto target
//!              d
//! ```
//!
//! Outputs are two local-space corrections, post-multiplied: `start_local.rotation =
//! start_local.rotation * out.start` and `mid_local.rotation = mid_local.rotation * out.mid`
//! ([`super::apply_correction`]). The mid correction is computed in the mid joint's own frame,
//! so it stays valid after the start correction moves that frame.
//!
//! Differences from ozz: the soft limit eases with `1 - exp(-x)` (ozz approximates it with a
//! rational function to stay in SIMD); ours has slope 1 where softening begins, so the reach is
//! C1-continuous as the target moves out. The hinge axis is optional. Out-of-range weight and
//! soften are errors rather than clamped.

use super::{check_finite, check_range, rotation_of, shortest_arc, IkError, Result, LENGTH_EPSILON};
use crate::anim::quat::nlerp_short;
use glam::{Mat4, Quat, Vec3};

/// Inputs of one two-bone solve. Inputs are small and `Copy`, so the job holds them by value
/// and returns its output by value; nothing is allocated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneJob {
    /// Model-space matrix of the start joint (hip, shoulder).
    pub start: Mat4,
    /// Model-space matrix of the mid joint (knee, elbow), a child of `start`.
    pub mid: Mat4,
    /// Model-space matrix of the end joint (ankle, wrist), a child of `mid`; only its position
    /// is read.
    pub end: Mat4,
    /// Where the end joint should go, in model space.
    pub target: Vec3,
    /// Direction the mid joint should bend towards, in model space (any length). The bend plane
    /// is rotated to contain it. Zero, or parallel to start-to-target: no preference, the plane
    /// stays where the shortest aiming rotation leaves it.
    pub pole: Vec3,
    /// The mid joint's hinge axis, in mid-joint local space (any non-zero length). The limb
    /// bends the way that keeps `cross(axis, start-to-mid)` on the pole's side, as in ozz.
    /// It should be the limb's true hinge (perpendicular to both bones); any other axis bends
    /// the limb out of its plane and the end misses the target, as in ozz.
    /// `None`: the axis is the normal of the current bend (`(mid - start) x (end - mid)` turned
    /// round to ozz's sign), or for a straight limb `(mid - start) x pole`.
    pub mid_axis: Option<Vec3>,
    /// Blend of the solve with no correction, in [0, 1] (nlerp of each correction from identity).
    pub weight: f32,
    /// Soft limit, in [0, 1]: beyond `soften * (l1 + l2)` of the start joint the reach is eased
    /// so the limb approaches full extension smoothly rather than snapping straight. 1: off.
    pub soften: f32,
    /// Roll of the bend plane about the start-to-target axis after pole alignment, radians,
    /// right-hand rule about start-to-target.
    pub twist_angle: f32,
}

/// Result of [`TwoBoneJob::run`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneCorrection {
    /// Correction of the start joint, in its local space: `local.rotation *= start`.
    pub start: Quat,
    /// Correction of the mid joint, in its local space: `local.rotation *= mid`.
    pub mid: Quat,
    /// The end joint lands on the target: the target lies between `|l1 - l2|` and
    /// `soften * (l1 + l2)` of the start joint (within 1e-5 of the chain length) and weight is 1.
    pub reached: bool,
}

impl TwoBoneCorrection {
    const IDENTITY: TwoBoneCorrection =
        TwoBoneCorrection { start: Quat::IDENTITY, mid: Quat::IDENTITY, reached: false };
}

/// The limb's geometry in model space, computed once per run.
struct Setup {
    start_pos: Vec3,
    /// Model-space rotations of the start and mid joints.
    start_rot: Quat,
    mid_rot: Quat,
    /// start -> mid and mid -> end, model space, and their lengths.
    upper: Vec3,
    lower: Vec3,
    l1: f32,
    l2: f32,
}

impl Setup {
    /// `None` when the start or mid matrix has a zero-length axis (zero scale): such a limb has
    /// no frame to correct in, and the job answers identity (ozz's `ZeroScale` behaviour).
    fn new(job: &TwoBoneJob) -> Option<Setup> {
        let degenerate =
            |m: &Mat4| [m.x_axis, m.y_axis, m.z_axis].iter().any(|c| c.truncate().length() <= LENGTH_EPSILON);
        if degenerate(&job.start) || degenerate(&job.mid) {
            return None;
        }
        let start_pos = job.start.w_axis.truncate();
        let mid_pos = job.mid.w_axis.truncate();
        let upper = mid_pos - start_pos;
        let lower = job.end.w_axis.truncate() - mid_pos;
        Some(Setup {
            start_pos,
            start_rot: rotation_of(&job.start),
            mid_rot: rotation_of(&job.mid),
            upper,
            lower,
            l1: upper.length(),
            l2: lower.length(),
        })
    }
}

impl TwoBoneJob {
    /// A job with full weight, no softening, no twist and a derived hinge axis.
    pub fn new(start: Mat4, mid: Mat4, end: Mat4, target: Vec3, pole: Vec3) -> Self {
        TwoBoneJob { start, mid, end, target, pole, mid_axis: None, weight: 1.0, soften: 1.0, twist_angle: 0.0 }
    }

    pub fn validate(&self) -> Result<()> {
        check_finite(self.start.is_finite(), "start matrix")?;
        check_finite(self.mid.is_finite(), "mid matrix")?;
        check_finite(self.end.is_finite(), "end matrix")?;
        check_finite(self.target.is_finite(), "target")?;
        check_finite(self.pole.is_finite(), "pole")?;
        check_finite(self.twist_angle.is_finite(), "twist_angle")?;
        if let Some(a) = self.mid_axis {
            check_finite(a.is_finite(), "mid_axis")?;
            if a.length() <= LENGTH_EPSILON {
                return Err(IkError::ZeroVector { what: "mid_axis" });
            }
        }
        check_range(self.weight, 0.0, 1.0, "weight")?;
        check_range(self.soften, 0.0, 1.0, "soften")
    }

    /// Validate, then solve. Never produces NaN: every degenerate limb (zero-length bones,
    /// target at the start joint, pole parallel to the target, straight limb) has a defined
    /// answer, documented on the helper that meets it.
    pub fn run(&self) -> Result<TwoBoneCorrection> {
        self.validate()?;
        if self.weight <= 0.0 {
            return Ok(TwoBoneCorrection::IDENTITY);
        }
        let Some(setup) = Setup::new(self) else {
            return Ok(TwoBoneCorrection::IDENTITY);
        };
        let (to_target, reached) = soften_target(self, &setup);
        let axis_ms = mid_axis_model(self, &setup);
        let mid_ms = compute_mid_joint(&setup, axis_ms, to_target.length());
        let start_ms = compute_start_joint(self, &setup, axis_ms, mid_ms, to_target);
        // Model-space rotations about a joint become local corrections by conjugating with the
        // joint's model rotation: Q * c = D * Q.
        let start = setup.start_rot.conjugate() * start_ms * setup.start_rot;
        let mid = setup.mid_rot.conjugate() * mid_ms * setup.mid_rot;
        Ok(TwoBoneCorrection {
            start: nlerp_short(Quat::IDENTITY, start.normalize(), self.weight),
            mid: nlerp_short(Quat::IDENTITY, mid.normalize(), self.weight),
            reached: reached && self.weight >= 1.0,
        })
    }
}

/// The start-to-target vector (model space) the limb will actually reach for, and whether the
/// real target is reached. Beyond `da = soften * (l1 + l2)` the distance is eased:
/// `d' = da + ds * (1 - exp(-(d - da) / ds))`, `ds = (l1 + l2) - da`, which is continuous with
/// slope 1 at `d = da` and tends to full extension as `d` grows (Lomas's soft IK, as ozz's
/// `SoftenTarget`).
fn soften_target(job: &TwoBoneJob, s: &Setup) -> (Vec3, bool) {
    let to_target = job.target - s.start_pos;
    let d = to_target.length();
    let chain = s.l1 + s.l2;
    let da = chain * job.soften;
    let ds = chain - da;
    let slack = 1e-5 * chain.max(LENGTH_EPSILON);
    let reached = d >= (s.l1 - s.l2).abs() - slack && d <= da + slack;
    if d > da && ds > LENGTH_EPSILON {
        let eased = da + ds * (1.0 - (-(d - da) / ds).exp());
        (to_target * (eased / d), reached)
    } else {
        (to_target, reached)
    }
}

/// The mid joint's hinge axis in model space, unit length. Derived when not given; see
/// [`TwoBoneJob::mid_axis`]. A straight limb with the pole along it (or no pole) takes any
/// axis perpendicular to the limb.
fn mid_axis_model(job: &TwoBoneJob, s: &Setup) -> Vec3 {
    if let Some(a) = job.mid_axis {
        return s.mid_rot * a.normalize();
    }
    // ozz's sign: the valid bend puts `lower` on the side of `cross(upper, axis)`, which
    // `cross(lower, upper)` satisfies.
    let bend = s.lower.cross(s.upper);
    if bend.length() > 1e-4 * s.l1 * s.l2 {
        return bend.normalize();
    }
    let along = if s.l1 > LENGTH_EPSILON {
        s.upper / s.l1
    } else if s.l2 > LENGTH_EPSILON {
        s.lower / s.l2
    } else {
        (job.target - s.start_pos).normalize_or(Vec3::X)
    };
    let from_pole = along.cross(job.pole);
    if from_pole.length() > 1e-4 * job.pole.length() && from_pole.length() > LENGTH_EPSILON {
        from_pole.normalize()
    } else {
        along.any_orthonormal_vector()
    }
}

/// Model-space rotation of the mid joint about `axis` (model space, unit) that makes the angle
/// at the knee the one whose opposite side is `d` (law of cosines: `cos C = (l1^2 + l2^2 - d^2)
/// / (2 l1 l2)`, clamped, so unreachable targets give a straight or fully folded limb). The
/// current angle is signed: negative when the limb bends backward about the axis. A zero-length
/// bone has no angle to set: identity.
fn compute_mid_joint(s: &Setup, axis: Vec3, d: f32) -> Quat {
    if s.l1 <= LENGTH_EPSILON || s.l2 <= LENGTH_EPSILON {
        return Quat::IDENTITY;
    }
    let cos_of = |side2: f32| ((s.l1 * s.l1 + s.l2 * s.l2 - side2) / (2.0 * s.l1 * s.l2)).clamp(-1.0, 1.0);
    let wanted = cos_of(d * d).acos();
    let mut current = cos_of((s.upper + s.lower).length_squared()).acos();
    if s.upper.cross(axis).dot(s.lower) < 0.0 {
        current = -current;
    }
    Quat::from_axis_angle(axis, wanted - current)
}

/// Model-space rotation of the start joint: the shortest arc taking start-to-end (after the mid
/// correction) onto start-to-target, then a roll about start-to-target that puts the hinge
/// axis along `target x pole` (bending the mid joint towards the pole), then `twist_angle`
/// about the same axis. Target at the start joint: no aiming, identity. Pole zero or parallel
/// to the target: no roll.
fn compute_start_joint(job: &TwoBoneJob, s: &Setup, axis: Vec3, mid_ms: Quat, to_target: Vec3) -> Quat {
    let to_end = s.upper + mid_ms * s.lower;
    let aim = shortest_arc(to_end, to_target);
    let len = to_target.length();
    if len <= LENGTH_EPSILON {
        return aim;
    }
    let t = to_target / len;
    let wanted = t.cross(job.pole);
    let hinge = aim * axis;
    let hinge = hinge - t * t.dot(hinge);
    let mut roll = Quat::IDENTITY;
    if wanted.length() > 1e-4 * job.pole.length() && hinge.length() > 1e-4 {
        let angle = hinge.cross(wanted).dot(t).atan2(hinge.dot(wanted));
        roll = Quat::from_axis_angle(t, angle);
    }
    Quat::from_axis_angle(t, job.twist_angle) * roll * aim
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::fk::local_to_model;
    use crate::anim::ik::apply_correction;
    use crate::asset::{SkelNode, Skeleton, Transform};
    use std::f32::consts::{FRAC_PI_2, PI};

    /// A three-node limb: start (child of nothing), mid, end.
    fn limb_skeleton() -> Skeleton {
        let node =
            |name: &str, parent| SkelNode { name: name.into(), source_node: 0, parent, rest: Transform::IDENTITY };
        Skeleton { nodes: vec![node("start", None), node("mid", Some(0)), node("end", Some(1))], ..Default::default() }
    }

    fn at(t: Vec3) -> Transform {
        Transform { translation: t, ..Transform::IDENTITY }
    }

    /// The straight limb used by most tests: two bones of length 1 along +X.
    ///
    /// ```text
    ///   start o-----o-----o end
    ///       (0,0,0) (1,0,0) (2,0,0)
    /// ```
    fn straight_x() -> [Transform; 3] {
        [at(Vec3::ZERO), at(Vec3::X), at(Vec3::X)]
    }

    fn fk(pose: &[Transform; 3]) -> [Mat4; 3] {
        let mut m = [Mat4::IDENTITY; 3];
        local_to_model(&limb_skeleton(), pose, &mut m);
        m
    }

    fn job_for(pose: &[Transform; 3], target: Vec3, pole: Vec3) -> TwoBoneJob {
        let m = fk(pose);
        TwoBoneJob::new(m[0], m[1], m[2], target, pole)
    }

    /// Run, apply the corrections to the pose, and return the corrected model matrices.
    fn solve(job: &TwoBoneJob, pose: &[Transform; 3]) -> (TwoBoneCorrection, [Mat4; 3]) {
        let out = job.run().expect("valid job");
        assert!(out.start.is_finite() && out.mid.is_finite(), "{out:?}");
        let mut p = *pose;
        apply_correction(&mut p[0], out.start);
        apply_correction(&mut p[1], out.mid);
        (out, fk(&p))
    }

    fn pos(m: &Mat4) -> Vec3 {
        m.w_axis.truncate()
    }

    fn near(a: Vec3, b: Vec3, eps: f32) -> bool {
        (a - b).length() < eps
    }

    fn same_rotation(a: Quat, b: Quat) -> bool {
        a.dot(b).abs() > 1.0 - 1e-6
    }

    /// Interior angle at the mid joint, radians (pi: straight).
    fn knee_angle(m: &[Mat4; 3]) -> f32 {
        (pos(&m[0]) - pos(&m[1])).angle_between(pos(&m[2]) - pos(&m[1]))
    }

    // --- Invalid inputs -------------------------------------------------------------------

    #[test]
    fn rejects_non_finite_matrices() {
        let base = job_for(&straight_x(), Vec3::ONE, Vec3::Y);
        let mut bad = Mat4::IDENTITY;
        bad.w_axis.x = f32::NAN;
        for (i, what) in ["start matrix", "mid matrix", "end matrix"].iter().enumerate() {
            let mut j = base;
            match i {
                0 => j.start = bad,
                1 => j.mid = bad,
                _ => j.end = bad,
            }
            assert_eq!(j.run(), Err(IkError::NonFinite { what }));
        }
    }

    #[test]
    fn rejects_non_finite_target_pole_twist() {
        let base = job_for(&straight_x(), Vec3::ONE, Vec3::Y);
        let j = TwoBoneJob { target: Vec3::new(f32::INFINITY, 0.0, 0.0), ..base };
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "target" }));
        let j = TwoBoneJob { pole: Vec3::NAN, ..base };
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "pole" }));
        let j = TwoBoneJob { twist_angle: f32::NAN, ..base };
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "twist_angle" }));
    }

    #[test]
    fn rejects_zero_or_non_finite_mid_axis() {
        let base = job_for(&straight_x(), Vec3::ONE, Vec3::Y);
        let j = TwoBoneJob { mid_axis: Some(Vec3::ZERO), ..base };
        assert_eq!(j.run(), Err(IkError::ZeroVector { what: "mid_axis" }));
        let j = TwoBoneJob { mid_axis: Some(Vec3::NAN), ..base };
        assert_eq!(j.run(), Err(IkError::NonFinite { what: "mid_axis" }));
    }

    #[test]
    fn rejects_weight_and_soften_out_of_range() {
        let base = job_for(&straight_x(), Vec3::ONE, Vec3::Y);
        for w in [-0.1, 1.1, f32::NAN] {
            let j = TwoBoneJob { weight: w, ..base };
            assert!(matches!(j.run(), Err(IkError::OutOfRange { what: "weight", .. })));
            let j = TwoBoneJob { soften: w, ..base };
            assert!(matches!(j.run(), Err(IkError::OutOfRange { what: "soften", .. })));
        }
    }

    // --- Behaviour, worked by hand --------------------------------------------------------

    /// ```text
    ///        y
    ///        |  knee (0,1) o----o target (1,1)
    ///   pole ^             |
    ///        |             |
    ///        o----o----o   o start
    ///   start  mid  end
    /// ```
    /// d = sqrt(2), so cos(knee) = (1 + 1 - 2) / 2 = 0: a right angle. The two points at
    /// distance 1 from both start and target are (1,0,0) and (0,1,0); the pole's component
    /// perpendicular to start-to-target is (-0.5, 0.5, 0), so the knee is (0,1,0). The start
    /// joint turns +90 degrees about Z, and the mid joint -90 degrees about its Z (the shin
    /// points along +X again in model space).
    #[test]
    fn right_angle_knee_towards_pole() {
        let pose = straight_x();
        let job = job_for(&pose, Vec3::new(1.0, 1.0, 0.0), Vec3::Y);
        let (out, m) = solve(&job, &pose);
        assert!(out.reached);
        assert!(near(pos(&m[1]), Vec3::Y, 1e-5), "{:?}", pos(&m[1]));
        assert!(near(pos(&m[2]), Vec3::new(1.0, 1.0, 0.0), 1e-5));
        assert!(same_rotation(out.start, Quat::from_rotation_z(FRAC_PI_2)));
        assert!(same_rotation(out.mid, Quat::from_rotation_z(-FRAC_PI_2)));
        assert!((knee_angle(&m) - FRAC_PI_2).abs() < 1e-5);
    }

    /// Same target, pole -Y: the knee is the other solution, (1,0,0), which is where it already
    /// is; the start joint stays put and the mid joint turns +90 degrees about Z.
    #[test]
    fn pole_picks_the_other_knee() {
        let pose = straight_x();
        let job = job_for(&pose, Vec3::new(1.0, 1.0, 0.0), -Vec3::Y);
        let (out, m) = solve(&job, &pose);
        assert!(near(pos(&m[1]), Vec3::X, 1e-5));
        assert!(near(pos(&m[2]), Vec3::new(1.0, 1.0, 0.0), 1e-5));
        assert!(same_rotation(out.start, Quat::IDENTITY));
        assert!(same_rotation(out.mid, Quat::from_rotation_z(FRAC_PI_2)));
    }

    /// A given hinge axis changes nothing about where the knee goes (the pole decides), only
    /// how the rotation is split: with -Z the mid joint folds the other way round its axis and
    /// the start joint rolls half a turn about start-to-target to bring the knee to the pole.
    #[test]
    fn explicit_mid_axis_either_sign() {
        let pose = straight_x();
        for axis in [Vec3::Z, -Vec3::Z] {
            let job = TwoBoneJob { mid_axis: Some(axis * 2.0), ..job_for(&pose, Vec3::new(1.0, 1.0, 0.0), Vec3::Y) };
            let (_, m) = solve(&job, &pose);
            assert!(near(pos(&m[1]), Vec3::Y, 1e-5), "{axis}: {:?}", pos(&m[1]));
            assert!(near(pos(&m[2]), Vec3::new(1.0, 1.0, 0.0), 1e-5));
        }
    }

    /// The start joint has a parent rotation and every joint is scaled by 2 (bones of length
    /// 2 in model space): the local-space convention still lands the end on the target, with
    /// the knee on the pole's side.
    #[test]
    fn rotated_and_uniformly_scaled_limb() {
        let mut pose = straight_x();
        pose[0].rotation = Quat::from_euler(glam::EulerRot::YXZ, 0.7, -0.3, 0.2);
        pose[0].translation = Vec3::new(0.5, 1.0, -2.0);
        pose[0].scale = Vec3::splat(2.0);
        pose[1].rotation = Quat::from_rotation_z(-0.4);
        let m0 = fk(&pose);
        let start = pos(&m0[0]);
        for target in [Vec3::new(1.0, 2.0, 0.5), Vec3::new(-2.0, 0.0, 1.0), Vec3::new(0.0, -3.0, -1.0)] {
            let pole = Vec3::new(0.0, 0.0, 1.0);
            let job = job_for(&pose, start + target, pole);
            let (out, m) = solve(&job, &pose);
            assert!(out.reached);
            assert!(near(pos(&m[2]), start + target, 1e-4), "{:?}", pos(&m[2]));
            let t = target.normalize();
            let knee = pos(&m[1]) - start;
            let side = pole - t * t.dot(pole);
            assert!((knee - t * t.dot(knee)).dot(side) > 0.0);
        }
    }

    /// Twisting by +90 degrees about start-to-target rolls the knee of
    /// `right_angle_knee_towards_pole` from (0,1,0) to the midpoint (0.5,0.5,0) plus
    /// t x (-0.5,0.5,0) = (0,0,sqrt(0.5)).
    #[test]
    fn twist_angle_rolls_bend_plane() {
        let pose = straight_x();
        let job = TwoBoneJob { twist_angle: FRAC_PI_2, ..job_for(&pose, Vec3::new(1.0, 1.0, 0.0), Vec3::Y) };
        let (_, m) = solve(&job, &pose);
        assert!(near(pos(&m[1]), Vec3::new(0.5, 0.5, 0.5f32.sqrt()), 1e-5));
        assert!(near(pos(&m[2]), Vec3::new(1.0, 1.0, 0.0), 1e-5));
    }

    #[test]
    fn weight_half_is_between() {
        let pose = straight_x();
        let job = TwoBoneJob { weight: 0.5, ..job_for(&pose, Vec3::new(1.0, 1.0, 0.0), Vec3::Y) };
        let out = job.run().unwrap();
        assert!(!out.reached);
        assert!((super::super::rotation_angle(out.start) - PI / 4.0).abs() < 1e-5);
        assert!((super::super::rotation_angle(out.mid) - PI / 4.0).abs() < 1e-5);
    }

    // --- Degenerate cases -----------------------------------------------------------------

    #[test]
    fn weight_zero_is_identity() {
        let pose = straight_x();
        let job = TwoBoneJob { weight: 0.0, ..job_for(&pose, Vec3::new(1.0, 1.0, 0.0), Vec3::Y) };
        assert_eq!(job.run(), Ok(TwoBoneCorrection::IDENTITY));
    }

    /// Target straight along +Y, pole +Y too: no roll is defined. The end still reaches, and
    /// nothing is NaN.
    #[test]
    fn pole_parallel_to_target() {
        let mut pose = straight_x();
        pose[1].rotation = Quat::from_rotation_z(0.5); // a bent limb, so there is a bend plane
        for pole in [Vec3::Y, -Vec3::Y * 3.0, Vec3::ZERO] {
            let job = job_for(&pose, Vec3::new(0.0, 1.5, 0.0), pole);
            let (out, m) = solve(&job, &pose);
            assert!(out.reached);
            assert!(near(pos(&m[2]), Vec3::new(0.0, 1.5, 0.0), 1e-5));
        }
    }

    /// Target exactly at the start joint: the limb folds (knee angle 0, end on the start), the
    /// start joint has no direction to aim along, and nothing is NaN. Equal bones can reach it.
    #[test]
    fn target_at_start() {
        let pose = straight_x();
        let job = job_for(&pose, Vec3::ZERO, Vec3::Y);
        let (out, m) = solve(&job, &pose);
        assert!(out.reached);
        assert!(knee_angle(&m) < 1e-3);
        assert!(near(pos(&m[2]), Vec3::ZERO, 1e-3));
    }

    /// Target at (5,3,0), beyond reach 2: the limb straightens along start-to-target.
    #[test]
    fn unreachable_target_extends_limb() {
        let pose = straight_x();
        let target = Vec3::new(5.0, 3.0, 0.0);
        let job = job_for(&pose, target, Vec3::Y);
        let (out, m) = solve(&job, &pose);
        assert!(!out.reached);
        let dir = target.normalize();
        assert!(near(pos(&m[1]), dir, 1e-3));
        assert!(near(pos(&m[2]), dir * 2.0, 1e-3));
        // Too close to reach with unequal bones (|l1 - l2| = 1): fully folded, aimed at it.
        let uneven = [at(Vec3::ZERO), at(Vec3::X * 2.0), at(Vec3::X)];
        let job = job_for(&uneven, Vec3::new(0.0, 0.5, 0.0), Vec3::Z);
        let (out, m) = solve(&job, &uneven);
        assert!(!out.reached);
        assert!(knee_angle(&m) < 1e-3);
        assert!(near(pos(&m[2]), Vec3::Y, 1e-3));
    }

    /// With soften 0.8, moving the target outward from 1.0 to 3.0 in steps of 0.01: the knee
    /// angle grows monotonically, never jumps (per-step change bounded by the change a
    /// rigid-limb solve would make), stays short of straight, and `reached` turns false past
    /// 0.8 * 2 = 1.6.
    #[test]
    fn soften_eases_near_full_extension() {
        let pose = straight_x();
        let mut prev: Option<f32> = None;
        let mut max_step = 0.0f32;
        for k in 0..=200 {
            let d = 1.0 + k as f32 * 0.01;
            let target = Vec3::new(d, 0.0, 0.0) * 0.6 + Vec3::new(0.0, d, 0.0) * 0.8;
            let job = TwoBoneJob { soften: 0.8, ..job_for(&pose, target, Vec3::Z) };
            let (out, m) = solve(&job, &pose);
            assert_eq!(out.reached, d <= 1.6 + 1e-5, "d = {d}");
            let angle = knee_angle(&m);
            assert!(angle < PI - 1e-3, "d = {d}: straight");
            if let Some(p) = prev {
                assert!(angle >= p - 1e-5, "d = {d}: knee angle fell");
                max_step = max_step.max(angle - p);
            }
            prev = Some(angle);
        }
        // Unsoftened, the step from d = 1.99 to 2.0 alone is acos(0.9801) - 0 ~ 0.2 rad; the
        // eased limb never turns more than a few hundredths per 0.01 of target motion.
        assert!(max_step < 0.03, "max step {max_step}");
    }

    /// The start joint has a zero-length upper bone (mid on top of start), then the lower
    /// bone is also zero: the job answers without NaN, aiming what bone is left.
    #[test]
    fn zero_length_bone() {
        let pose = [at(Vec3::ZERO), at(Vec3::ZERO), at(Vec3::X)];
        let job = job_for(&pose, Vec3::new(0.0, 3.0, 0.0), Vec3::Z);
        let (out, m) = solve(&job, &pose);
        assert!(!out.reached);
        assert!(near(pos(&m[2]), Vec3::Y, 1e-5));
        let pose = [at(Vec3::ZERO), at(Vec3::X), at(Vec3::ZERO)];
        let (_, m) = solve(&job_for(&pose, Vec3::new(0.0, 1.0, 0.0), Vec3::Z), &pose);
        assert!(near(pos(&m[2]), Vec3::Y, 1e-5));
        let pose = [at(Vec3::ZERO), at(Vec3::ZERO), at(Vec3::ZERO)];
        let (out, _) = solve(&job_for(&pose, Vec3::ONE, Vec3::Z), &pose);
        assert!(!out.reached);
    }

    /// Start, mid, end and target all on the X axis (target at 1.5): with no hinge axis the
    /// bend plane comes from the pole, the knee bends towards +Y. With the pole on the axis as
    /// well, any bend is accepted but the end still reaches.
    #[test]
    fn aligned_joints_and_target() {
        let pose = straight_x();
        let target = Vec3::new(1.5, 0.0, 0.0);
        let (out, m) = solve(&job_for(&pose, target, Vec3::Y), &pose);
        assert!(out.reached);
        assert!(near(pos(&m[2]), target, 1e-5));
        assert!(pos(&m[1]).y > 0.5 && pos(&m[1]).z.abs() < 1e-5);
        let (out, m) = solve(&job_for(&pose, target, Vec3::X), &pose);
        assert!(out.reached);
        assert!(near(pos(&m[2]), target, 1e-5));
        // Target on the axis behind the start joint: a half-turn aim.
        let (_, m) = solve(&job_for(&pose, -target, Vec3::Y), &pose);
        assert!(near(pos(&m[2]), -target, 1e-5));
    }

    /// A zero-scale start or mid matrix has no frame: identity corrections, as ozz.
    #[test]
    fn zero_scale_gives_identity() {
        let pose = straight_x();
        let mut job = job_for(&pose, Vec3::ONE, Vec3::Y);
        job.mid = Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0));
        assert_eq!(job.run(), Ok(TwoBoneCorrection::IDENTITY));
    }

    /// Deterministic sweep of poses, targets and poles (including ones on top of joints):
    /// corrections are always finite unit quaternions, and reachable targets are reached.
    #[test]
    fn never_nan_on_swept_inputs() {
        struct Lcg(u32);
        impl Lcg {
            fn f(&mut self) -> f32 {
                self.0 = self.0.wrapping_mul(1664525).wrapping_add(1013904223);
                (self.0 >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
            }
            fn v(&mut self) -> Vec3 {
                Vec3::new(self.f(), self.f(), self.f())
            }
        }
        let mut r = Lcg(7);
        for _ in 0..2000 {
            let mut pose = straight_x();
            pose[0].rotation = Quat::from_scaled_axis(r.v() * 3.0);
            pose[1].rotation = Quat::from_scaled_axis(r.v() * 3.0);
            pose[1].translation = r.v();
            pose[2].translation = r.v();
            let target = r.v() * 3.0;
            let pole = if r.f() > 0.8 { Vec3::ZERO } else { r.v() };
            let job = TwoBoneJob {
                soften: r.f().abs(),
                twist_angle: r.f() * 4.0,
                mid_axis: if r.f() > 0.0 { Some(r.v() + Vec3::X * 0.01) } else { None },
                ..job_for(&pose, target, pole)
            };
            let (out, m) = solve(&job, &pose);
            assert!((out.start.length() - 1.0).abs() < 1e-4);
            assert!((out.mid.length() - 1.0).abs() < 1e-4);
            // An arbitrary given axis is not the limb's hinge, so only derived axes must reach.
            if out.reached && job.mid_axis.is_none() {
                assert!(near(pos(&m[2]), target, 1e-3), "{job:?}");
            }
        }
    }
}
