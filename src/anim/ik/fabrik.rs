//! FABRIK, forward-and-backward reaching IK (Aristidou & Lasenby, "FABRIK: A fast, iterative
//! solver for the Inverse Kinematics problem", Graphical Models 73(5), 2011), for comparison
//! with [`super::ccd`].
//!
//! The solve works on points: joint positions plus the effector, with the bone lengths between
//! them fixed. A backward pass pins the effector to the target and walks to the root, placing
//! each point at its bone's length from the next; a forward pass pins the root back and walks
//! out again. Unreachable targets straighten the chain towards the target in one pass.
//!
//! The points are then turned back into local rotations, root first: each joint takes the
//! shortest-arc rotation (in its own frame) from its bone's current direction to the solved
//! one, so rotation about the bone axis is never introduced.
//!
//! Limits and stiffness are not supported: FABRIK's position passes have no notion of a
//! joint's rotation (the paper's cone constraints act on positions and have no twist). Use CCD
//! when limits matter.

use super::{
    chain_to_model, check_chain, check_finite, check_len, check_range, rotation_angle, rotation_of, shortest_arc,
    IkReport, Result, LENGTH_EPSILON,
};
use crate::asset::Transform;
use glam::{Mat4, Quat, Vec3};

/// One FABRIK solve over a standalone chain; fields as [`super::CcdJob`]'s.
#[derive(Debug)]
pub struct FabrikJob<'a> {
    /// Model-space matrix of the first joint's parent (identity for a skeleton root).
    pub root: Mat4,
    /// Joint local transforms, root-most first; joint i is the parent of joint i + 1.
    pub local: &'a [Transform],
    /// Target position, in model space.
    pub target: Vec3,
    /// The effector, in the last joint's local space. Zero: the last joint's origin (its
    /// bone then has zero length and the last joint's rotation never changes).
    pub end_offset: Vec3,
    /// Most iterations (one backward plus one forward pass each).
    pub max_iterations: u32,
    /// Stop when the effector is within this distance of the target, model units.
    pub tolerance: f32,
    /// Output: solved local rotations, one per joint.
    pub rotations: &'a mut [Quat],
    /// Output: solved model-space matrices, one per joint.
    pub model: &'a mut [Mat4],
    /// Output (and the solve's working memory): solved model-space positions of the joints,
    /// then the effector; one more entry than joints.
    pub positions: &'a mut [Vec3],
}

/// The bone starting at joint `i`: to the next joint, or to the effector for the last one.
fn bone_end(job: &FabrikJob, i: usize) -> Vec3 {
    match job.local.get(i + 1) {
        Some(next) => job.model[i].transform_point3(next.translation),
        None => job.model[i].transform_point3(job.end_offset),
    }
}

impl FabrikJob<'_> {
    pub fn validate(&self) -> Result<()> {
        check_chain(&self.root, self.local)?;
        let n = self.local.len();
        check_len(self.rotations.len(), n, "rotations")?;
        check_len(self.model.len(), n, "model")?;
        check_len(self.positions.len(), n + 1, "positions (joints + 1)")?;
        check_finite(self.target.is_finite(), "target")?;
        check_finite(self.end_offset.is_finite(), "end_offset")?;
        check_range(self.tolerance, 0.0, f32::MAX, "tolerance")
    }

    /// Validate, then solve into `rotations`, `model` and `positions`. `iterations` counts
    /// position passes (1 for an unreachable target); the error is measured on the final
    /// rotations' FK, not on the points.
    pub fn run(&mut self) -> Result<IkReport> {
        self.validate()?;
        let n = self.local.len();
        for i in 0..n {
            self.rotations[i] = self.local[i].rotation.normalize();
        }
        chain_to_model(self.root, self.local, self.rotations, self.model);
        for i in 0..n {
            self.positions[i] = self.model[i].w_axis.truncate();
        }
        self.positions[n] = bone_end(self, n - 1);
        let iterations = solve_positions(self);
        points_to_rotations(self);
        let error = (bone_end(self, n - 1) - self.target).length();
        Ok(IkReport { iterations, error, reached: error <= self.tolerance })
    }
}

/// Length of bone `i` (point i to point i + 1) before the solve.
fn bone_length(job: &FabrikJob, i: usize) -> f32 {
    match job.local.get(i + 1) {
        Some(next) => job.model[i].transform_vector3(next.translation).length(),
        None => job.model[i].transform_vector3(job.end_offset).length(),
    }
}

/// `from + length * dir(toward - from)`; when `toward` is on top of `from`, keeps the old
/// direction `fallback` (the bone's direction before this pass).
fn place(from: Vec3, toward: Vec3, length: f32, fallback: Vec3) -> Vec3 {
    let d = toward - from;
    let dir = if d.length() > LENGTH_EPSILON { d.normalize() } else { fallback.normalize_or_zero() };
    from + dir * length
}

/// The FABRIK position passes over `job.positions`; returns the passes run.
fn solve_positions(job: &mut FabrikJob) -> u32 {
    let n = job.local.len();
    let base = job.positions[0];
    let total: f32 = (0..n).map(|i| bone_length(job, i)).sum();
    let error = |p: &[Vec3]| (p[n] - job.target).length();
    if (job.target - base).length() >= total {
        // Out of reach: every bone points at the target.
        for i in 0..n {
            let l = bone_length(job, i);
            let old = job.positions[i + 1] - job.positions[i];
            job.positions[i + 1] = place(job.positions[i], job.target, l, old);
        }
        return 1;
    }
    let mut iterations = 0;
    while error(job.positions) > job.tolerance && iterations < job.max_iterations {
        // Backward: effector onto the target, then towards the root.
        job.positions[n] = job.target;
        for i in (0..n).rev() {
            let l = bone_length(job, i);
            let old = job.positions[i] - job.positions[i + 1];
            job.positions[i] = place(job.positions[i + 1], job.positions[i], l, old);
        }
        // Forward: root back onto its base, then out to the effector.
        job.positions[0] = base;
        for i in 0..n {
            let l = bone_length(job, i);
            let old = job.positions[i + 1] - job.positions[i];
            job.positions[i + 1] = place(job.positions[i], job.positions[i + 1], l, old);
        }
        iterations += 1;
    }
    iterations
}

/// Root first, turn each joint so its bone points at the solved next point. The joint's own
/// position comes from the already-corrected parents (not the solved point), so float error
/// does not build up along the chain.
fn points_to_rotations(job: &mut FabrikJob) {
    let n = job.local.len();
    for i in 0..n {
        chain_to_model(job.root, job.local, job.rotations, job.model);
        let pivot = job.model[i].w_axis.truncate();
        let q = rotation_of(&job.model[i]);
        let turn = shortest_arc(bone_end(job, i) - pivot, job.positions[i + 1] - pivot);
        job.rotations[i] = (job.rotations[i] * (q.conjugate() * turn * q)).normalize();
    }
    chain_to_model(job.root, job.local, job.rotations, job.model);
}

/// How much each joint's local rotation changed, in radians (`angle(before^-1 * after)`),
/// one per joint: for comparing how solvers spread a reach along a chain. Allocates the result;
/// an analysis tool, not for per-frame use.
pub fn rotation_distribution(before: &[Quat], after: &[Quat]) -> Vec<f32> {
    assert_eq!(before.len(), after.len());
    before.iter().zip(after).map(|(b, a)| rotation_angle(b.conjugate() * *a)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::ik::test_chains::{at, straight_chain};
    use crate::anim::ik::{CcdJob, IkError, JointLimit};
    use std::f32::consts::FRAC_PI_2;

    struct Out {
        rotations: Vec<Quat>,
        model: Vec<Mat4>,
        positions: Vec<Vec3>,
    }

    impl Out {
        fn new(n: usize) -> Out {
            Out {
                rotations: vec![Quat::IDENTITY; n],
                model: vec![Mat4::IDENTITY; n],
                positions: vec![Vec3::ZERO; n + 1],
            }
        }
    }

    fn job<'a>(local: &'a [Transform], target: Vec3, out: &'a mut Out) -> FabrikJob<'a> {
        FabrikJob {
            root: Mat4::IDENTITY,
            local,
            target,
            end_offset: Vec3::X,
            max_iterations: 100,
            tolerance: 1e-4,
            rotations: &mut out.rotations,
            model: &mut out.model,
            positions: &mut out.positions,
        }
    }

    /// Bone lengths of the solved FK pose (joint to joint, last joint to effector).
    fn fk_lengths(out: &Out) -> Vec<f32> {
        let mut p: Vec<Vec3> = out.model.iter().map(|m| m.w_axis.truncate()).collect();
        p.push(out.model.last().unwrap().transform_point3(Vec3::X));
        p.windows(2).map(|w| (w[1] - w[0]).length()).collect()
    }

    // --- Invalid inputs -------------------------------------------------------------------

    #[test]
    fn rejects_invalid_inputs() {
        let mut out = Out::new(0);
        assert_eq!(job(&[], Vec3::X, &mut out).run(), Err(IkError::EmptyChain));
        let local = straight_chain(2);
        let mut out = Out::new(2);
        out.positions.pop();
        let r = job(&local, Vec3::X, &mut out).run();
        assert!(matches!(r, Err(IkError::LengthMismatch { what: "positions (joints + 1)", .. })));
        let mut out = Out::new(2);
        out.rotations.pop();
        let r = job(&local, Vec3::X, &mut out).run();
        assert!(matches!(r, Err(IkError::LengthMismatch { what: "rotations", .. })));
        let mut out = Out::new(2);
        let r = job(&local, Vec3::NAN, &mut out).run();
        assert_eq!(r, Err(IkError::NonFinite { what: "target" }));
        let mut j = job(&local, Vec3::X, &mut out);
        j.tolerance = -1.0;
        assert!(matches!(j.run(), Err(IkError::OutOfRange { what: "tolerance", .. })));
    }

    // --- Behaviour ------------------------------------------------------------------------

    /// Two links along +X, target (0,3,0) beyond reach 2: one pass straightens the chain up
    /// +Y. Joint 0 turns +90 degrees about Z; joint 1 stays (same direction as its parent).
    #[test]
    fn unreachable_target_straightens_chain() {
        let local = straight_chain(2);
        let mut out = Out::new(2);
        let r = job(&local, Vec3::new(0.0, 3.0, 0.0), &mut out).run().unwrap();
        assert_eq!(r.iterations, 1);
        assert!((r.error - 1.0).abs() < 1e-5);
        assert!(out.rotations[0].dot(Quat::from_rotation_z(FRAC_PI_2)).abs() > 1.0 - 1e-6);
        assert!(out.rotations[1].dot(Quat::IDENTITY).abs() > 1.0 - 1e-6);
    }

    #[test]
    fn converges_and_preserves_bone_lengths() {
        let mut local = straight_chain(5);
        local[2].rotation = Quat::from_rotation_y(0.4);
        local[3].translation = Vec3::new(0.5, 0.2, 0.0);
        let lengths_before = {
            let mut out = Out::new(5);
            let mut j = job(&local, Vec3::ZERO, &mut out);
            j.max_iterations = 0;
            j.run().unwrap();
            fk_lengths(&out)
        };
        for target in [Vec3::new(1.0, 2.0, 0.5), Vec3::new(-1.0, 0.5, 2.0), Vec3::new(0.5, 0.0, 0.0)] {
            let mut out = Out::new(5);
            let r = job(&local, target, &mut out).run().unwrap();
            assert!(r.reached, "{target}: {r:?}");
            let p = &out.positions;
            for (i, l) in fk_lengths(&out).iter().enumerate() {
                assert!((l - lengths_before[i]).abs() < 1e-5, "bone {i}");
                assert!(((p[i + 1] - p[i]).length() - lengths_before[i]).abs() < 1e-5);
            }
        }
    }

    /// Target on the root, and a zero-length bone in the middle: finite output.
    #[test]
    fn target_at_base_and_zero_length_bone() {
        let local = [at(Vec3::ZERO), at(Vec3::ZERO), at(Vec3::X)];
        for target in [Vec3::ZERO, Vec3::new(0.5, 0.5, 0.0)] {
            let mut out = Out::new(3);
            let r = job(&local, target, &mut out).run().unwrap();
            assert!(r.error.is_finite());
            assert!(out.rotations.iter().all(|q| q.is_finite()));
            assert!(out.positions.iter().all(|p| p.is_finite()));
        }
    }

    // --- Comparison with CCD --------------------------------------------------------------

    /// The centre of a rotation distribution along the chain: sum(i * angle) / sum(angle),
    /// 0 at the root, n - 1 at the last joint.
    fn centre(angles: &[f32]) -> f32 {
        let total: f32 = angles.iter().sum();
        angles.iter().enumerate().map(|(i, a)| i as f32 * a).sum::<f32>() / total
    }

    /// Five free links along +X, target (2,3,0) (distance 3.6 of reach 5). CCD starts every
    /// sweep at the end effector, so the last links take most of the turn and the chain curls;
    /// FABRIK moves every point each pass and spreads the turn along the chain. Measured
    /// (radians, joint 0 first): CCD [0.15, 0.31, 0.58, 1.43, 1.31], FABRIK [0.07, 0.20, 0.63,
    /// 0.75, 0.43]. So: CCD's rotation centre sits further out, its last joint takes a larger
    /// share of the total, and it turns more in all (3.8 rad against 2.1). Note FABRIK does not
    /// make the turns equal either: the root moves least in both, since a small turn there
    /// moves the effector most.
    #[test]
    fn ccd_favours_end_links_fabrik_spreads_rotation() {
        let n = 5;
        let local = straight_chain(n);
        let before = vec![Quat::IDENTITY; n];
        let target = Vec3::new(2.0, 3.0, 0.0);

        let mut f = Out::new(n);
        assert!(job(&local, target, &mut f).run().unwrap().reached);
        let fabrik = rotation_distribution(&before, &f.rotations);

        let (mut rot, mut model) = (vec![Quat::IDENTITY; n], vec![Mat4::IDENTITY; n]);
        let mut c = CcdJob {
            root: Mat4::IDENTITY,
            local: &local,
            limits: &[JointLimit::Free; 5],
            limit_frames: None,
            stiffness: &[1.0; 5],
            target,
            end_offset: Vec3::X,
            aim_axis: None,
            max_iterations: 100,
            tolerance: 1e-4,
            rotations: &mut rot,
            model: &mut model,
        };
        assert!(c.run().unwrap().reached);
        let ccd = rotation_distribution(&before, &rot);

        let (cc, fc) = (centre(&ccd), centre(&fabrik));
        assert!(cc > fc, "ccd {ccd:?} (centre {cc}) vs fabrik {fabrik:?} (centre {fc})");
        let total = |a: &[f32]| a.iter().sum::<f32>();
        let last_share = |a: &[f32]| a[n - 1] / total(a);
        assert!(last_share(&ccd) > last_share(&fabrik), "ccd {ccd:?} vs fabrik {fabrik:?}");
        assert!(total(&ccd) > total(&fabrik), "ccd {ccd:?} vs fabrik {fabrik:?}");
    }
}
