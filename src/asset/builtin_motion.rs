//! The built-in humanoid's clips. A pose is the local rotation of every node plus the hips translation; clips sample an
//! analytic pose function of the cycle phase (0..1) at evenly spaced keys.
//! A child of `asset::builtin`.

use super::*;

pub(super) struct Pose {
    pub(super) rot: [Quat; JOINT_COUNT],
    pub(super) hips: Vec3,
}

impl Pose {
    pub(super) fn rest() -> Pose {
        Pose { rot: [Quat::IDENTITY; JOINT_COUNT], hips: Vec3::new(0.0, HIPS_Y, 0.0) }
    }
}

pub(super) fn rot_x(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}
pub(super) fn rot_y(a: f32) -> Quat {
    Quat::from_rotation_y(a)
}
pub(super) fn rot_z(a: f32) -> Quat {
    Quat::from_rotation_z(a)
}
/// Smooth 0..1 ramp with zero slope at both ends.
pub(super) fn ease(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Foot-space offsets (m) from the ankle to the bottom of the heel and of the ball of the foot.
pub(super) const HEEL: Vec3 = Vec3::new(0.0, -0.08, -0.05);
pub(super) const BALL: Vec3 = Vec3::new(0.0, -0.08, 0.12);

/// Parameters of a gait cycle. Angles in radians; pitch > 0 tips the toes down.
pub(super) struct Gait {
    pub(super) period: f32,
    /// Fraction of the cycle a foot is on the ground.
    pub(super) stance: f32,
    /// Forward speed (m/s) at which the stance foot stays fixed in the world.
    pub(super) speed: f32,
    /// Swing lift of the ankle (m) and the shape exponent of the lift curve (<1: earlier peak).
    pub(super) lift: f32,
    pub(super) lift_shape: f32,
    pub(super) heel_pitch: f32,
    pub(super) toe_pitch: f32,
    /// Height of the hips node (m) on average, its bob amplitude and sign (+1: highest at
    /// mid-stance as in walking; -1: lowest at mid-stance as in running).
    pub(super) hips_y: f32,
    pub(super) bob: f32,
    pub(super) bob_sign: f32,
    pub(super) sway: f32,
    pub(super) yaw: f32,
    pub(super) lean: f32,
    pub(super) arm_swing: f32,
    pub(super) elbow: f32,
    pub(super) elbow_swing: f32,
}

pub(super) const WALK: Gait = Gait {
    period: 1.05,
    stance: 0.6,
    speed: 1.4,
    lift: 0.06,
    lift_shape: 1.0,
    heel_pitch: 0.25,
    toe_pitch: 0.55,
    hips_y: 0.905,
    bob: 0.022,
    bob_sign: 1.0,
    sway: 0.02,
    yaw: 0.08,
    lean: 0.04,
    arm_swing: 0.3,
    elbow: 0.25,
    elbow_swing: 0.15,
};

pub(super) const RUN: Gait = Gait {
    period: 0.7,
    stance: 0.38,
    speed: 3.0,
    lift: 0.2,
    lift_shape: 0.6,
    heel_pitch: 0.1,
    toe_pitch: 0.5,
    hips_y: 0.86,
    bob: 0.03,
    bob_sign: -1.0,
    sway: 0.01,
    yaw: 0.12,
    lean: 0.18,
    arm_swing: 0.6,
    elbow: 1.35,
    elbow_swing: 0.2,
};

impl Gait {
    /// Distance (m) the ground moves back under the body during one stance.
    fn stance_len(&self) -> f32 {
        self.speed * self.period * self.stance
    }
    /// Heel z (hip-relative, m) at heel strike, chosen so the ankle's travel is centred 3 cm
    /// ahead of the hip.
    fn strike_z(&self) -> f32 {
        let strike = -(rot_x(-self.heel_pitch) * HEEL).z;
        let toe_off = -self.stance_len() + (BALL - HEEL).z - (rot_x(self.toe_pitch) * BALL).z;
        0.03 - 0.5 * (strike + toe_off)
    }
}

/// Stance phase `s` in [0, 1]: (ankle position relative to the point under the hip, foot
/// pitch, toe bend). Heel rocker for the first 15 %, flat, heel-off about the ball from 55 %.
pub(super) fn stance_foot(g: &Gait, s: f32) -> (Vec3, f32, f32) {
    let heel = Vec3::new(0.0, 0.0, g.strike_z() - g.stance_len() * s);
    if s < 0.15 {
        let pitch = -g.heel_pitch * (1.0 - ease(s / 0.15));
        (heel - rot_x(pitch) * HEEL, pitch, 0.0)
    } else if s < 0.55 {
        (heel - HEEL, 0.0, 0.0)
    } else {
        let u = (s - 0.55) / 0.45;
        let pitch = g.toe_pitch * u * u;
        let ball = heel + Vec3::Z * (BALL - HEEL).z;
        (ball - rot_x(pitch) * BALL, pitch, -pitch)
    }
}

/// Foot at cycle phase `ph` in [0, 1): stance first, then a Hermite swing whose end velocities
/// match the stance (the foot leaves and lands with zero world speed).
pub(super) fn foot_at(g: &Gait, ph: f32) -> (Vec3, f32, f32) {
    if ph < g.stance {
        return stance_foot(g, ph / g.stance);
    }
    let u = (ph - g.stance) / (1.0 - g.stance);
    let (p0, a0, _) = stance_foot(g, 1.0);
    let (p1, a1, _) = stance_foot(g, 0.0);
    let m = -g.stance_len() * (1.0 - g.stance) / g.stance;
    let (u2, u3) = (u * u, u * u * u);
    let z = p0.z * (2.0 * u3 - 3.0 * u2 + 1.0) + m * (u3 - 2.0 * u2 + u) + p1.z * (3.0 * u2 - 2.0 * u3) + m * (u3 - u2);
    let y = p0.y + (p1.y - p0.y) * ease(u) + g.lift * (PI * u.powf(g.lift_shape)).sin();
    let pitch = a0 + (a1 - a0) * ease(u);
    let toe = -g.toe_pitch * (1.0 - ease(u / 0.4));
    (Vec3::new(0.0, y, z), pitch, toe)
}

/// Two-bone leg IK in the hips frame: `rel` = ankle minus hip joint. Returns (thigh, shin)
/// local rotations; the knee bends forward. Out-of-reach targets straighten the leg.
pub(super) fn leg_ik(rel: Vec3) -> (Quat, Quat) {
    let (l1, l2) = (THIGH_LEN, SHIN_LEN);
    let d = rel.length().clamp(0.05, l1 + l2 - 1e-4);
    let knee = PI - ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2)).clamp(-1.0, 1.0).acos();
    let gamma = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0).acos();
    let aim = Quat::from_rotation_arc(-Vec3::Y, rel.normalize());
    (aim * rot_x(-gamma), rot_x(knee))
}

/// Set thigh, shin, foot and toe of side `s` so the ankle reaches `ankle` (model space) with
/// the foot pitched `pitch` in the world, given the hips transform already in `pose`.
pub(super) fn place_leg(pose: &mut Pose, hips_rot: Quat, s: usize, ankle: Vec3, pitch: f32, toe: f32) {
    let hip = pose.hips + hips_rot * mirror(s, HIP_JOINT);
    let (thigh, shin) = leg_ik(hips_rot.inverse() * (ankle - hip));
    let foot = (hips_rot * thigh * shin).inverse() * rot_x(pitch);
    pose.rot[leg(s, 0)] = thigh;
    pose.rot[leg(s, 1)] = shin;
    pose.rot[leg(s, 2)] = foot;
    pose.rot[leg(s, 3)] = rot_x(toe);
}

/// Arm of side `s`: `fwd` radians of swing forward, elbow flexed `elbow` radians.
pub(super) fn place_arm(pose: &mut Pose, s: usize, fwd: f32, elbow: f32, shrug: f32) {
    pose.rot[arm(s, 0)] = rot_z(shrug * side_sign(s));
    pose.rot[arm(s, 1)] = rot_x(-fwd) * rot_z(0.05 * side_sign(s));
    pose.rot[arm(s, 2)] = rot_x(-elbow);
    pose.rot[arm(s, 3)] = rot_x(-0.1);
}

/// Walk / run pose at cycle phase `ph`: left leg stance starts at 0, right leg half a cycle on.
pub(super) fn gait_pose(g: &Gait, ph: f32) -> Pose {
    let mut pose = Pose::rest();
    let c = (TAU * ph).cos();
    let mid = ph - g.stance * 0.5;
    pose.hips = Vec3::new(g.sway * (TAU * mid).cos(), g.hips_y + g.bob_sign * g.bob * (2.0 * TAU * mid).cos(), 0.0);
    // Pelvis yaw brings the forward leg's hip forward; the chest counter-rotates.
    let hips_rot = rot_y(-g.yaw * c) * rot_x(g.lean * 0.3);
    pose.rot[HIPS] = hips_rot;
    pose.rot[SPINE] = rot_x(g.lean * 0.7) * rot_y(g.yaw * c * 0.6);
    pose.rot[CHEST] = rot_y(g.yaw * c * 0.8);
    pose.rot[NECK] = rot_x(-g.lean * 0.5) * rot_y(-g.yaw * c * 0.2);
    pose.rot[HEAD] = rot_x(-g.lean * 0.5) * rot_y(-g.yaw * c * 0.2);
    for s in 0..2 {
        let (a, pitch, toe) = foot_at(g, (ph + 0.5 * s as f32).fract());
        let ankle = Vec3::new(mirror(s, HIP_JOINT).x, a.y, a.z);
        place_leg(&mut pose, hips_rot, s, ankle, pitch, toe);
        // The left arm swings forward with the right leg (phase 0.5).
        let fwd = -g.arm_swing * c * side_sign(s);
        place_arm(&mut pose, s, fwd, g.elbow + g.elbow_swing * fwd.max(0.0) / g.arm_swing.max(1e-3), 0.0);
    }
    pose
}

/// Idle pose: breathing (chest, shoulders), gentle sway over planted feet, looking around.
pub(super) fn idle_pose(ph: f32) -> Pose {
    let mut pose = Pose::rest();
    let (s1, c1) = (TAU * ph).sin_cos();
    pose.hips = Vec3::new(0.012 * s1, 0.935 - 0.004 * c1, 0.0);
    let hips_rot = rot_y(0.03 * s1) * rot_z(-0.015 * s1);
    pose.rot[HIPS] = hips_rot;
    pose.rot[SPINE] = rot_z(0.01 * s1) * rot_x(0.01 * c1);
    pose.rot[CHEST] = rot_x(-0.025 * s1);
    pose.rot[NECK] = rot_x(0.01 * s1);
    pose.rot[HEAD] = rot_y(0.12 * (TAU * ph + 1.0).sin()) * rot_x(0.03 * c1);
    for s in 0..2 {
        let ankle = Vec3::new(0.11 * side_sign(s), 0.08, 0.0);
        place_leg(&mut pose, hips_rot, s, ankle, 0.0, 0.0);
        place_arm(&mut pose, s, 0.04 + 0.03 * s1 * side_sign(s), 0.2 + 0.03 * c1, 0.02 * s1.max(0.0));
    }
    pose
}

/// A looping clip from a pose function of the phase: `keys` intervals, the last key a copy of
/// the first (exact loop), quaternions in the w >= 0 hemisphere (sign-continuous for these
/// small rotations).
pub(super) fn clip_from(name: &str, duration: f32, keys: usize, pose: impl Fn(f32) -> Pose) -> Clip {
    let poses: Vec<Pose> = (0..keys).map(|k| pose(k as f32 / keys as f32)).collect();
    let times: Vec<f32> = (0..=keys).map(|k| duration * k as f32 / keys as f32).collect();
    let key = |k: usize| &poses[k % keys];
    let mut channels = vec![Channel {
        node: HIPS as u32,
        path: ChannelPath::Translation,
        interpolation: Interpolation::Linear,
        times: times.clone(),
        values: (0..=keys).map(|k| key(k).hips.extend(0.0)).collect(),
    }];
    for j in HIPS..JOINT_COUNT {
        let values = (0..=keys)
            .map(|k| {
                let q = key(k).rot[j].normalize();
                Vec4::from(if q.w < 0.0 { -q } else { q })
            })
            .collect();
        channels.push(Channel {
            node: j as u32,
            path: ChannelPath::Rotation,
            interpolation: Interpolation::Linear,
            times: times.clone(),
            values,
        });
    }
    Clip { name: Some(name.into()), duration, channels, morph_weights: Vec::new() }
}

pub(super) fn idle_clip() -> Clip {
    clip_from("idle", IDLE_CYCLE_S, 28, idle_pose)
}

pub(super) fn gait_clip(name: &str, g: &Gait) -> Clip {
    clip_from(name, g.period, if g.period > 0.9 { 26 } else { 20 }, |ph| gait_pose(g, ph))
}
