//! The built-in humanoid's upper-body action clips (`wave`, `aim`, `carry`, `look_around`),
//! its additive clips (`breathe`, `lean_left`, `lean_right`, `flinch`), and its named masks
//! (`lower`, `upper`, `head`, `full`). A child of `asset::builtin`.
//!
//! The action clips stand in the idle stance below the waist, so played full-body they show
//! the "skating" that a mask avoids; on the `upper` (or `head`) mask they ride on any
//! locomotion. The additive clips start at their reference pose (their own first key), so
//! their deltas are zero at time 0.

use super::super::mask::{self, MaskDef};
use super::super::props::Socket;
use super::super::{AdditivePose, Mask};
use super::motion::{clip_from, ease, idle_pose, rot_x, rot_y, rot_z, Pose};
use super::*;

/// Action clips, appended after the locomotion clips in this order.
pub const ACTION_CLIPS: &[&str] = &["wave", "aim", "carry", "look_around"];
/// Additive clips, after the action clips, each with a reference pose of the same name.
pub const ADDITIVE_CLIPS: &[&str] = &["breathe", "lean_left", "lean_right", "flinch"];
/// The built-in's masks: `lower` + `upper` + `head` is 1 on every node.
pub const MASKS: &[&str] = &["lower", "upper", "head", "full"];

/// Point arm `s` of `p`: the upper arm along `upper` and the forearm along `fore` (model-space
/// directions, the minimal rotations from the bind pose's hanging arm), given the pose's
/// torso rotations; the hand bent by `hand`.
fn point_arm(p: &mut Pose, s: usize, upper: Vec3, fore: Vec3, hand: Quat) {
    let torso = p.rot[HIPS] * p.rot[SPINE] * p.rot[CHEST] * p.rot[arm(s, 0)];
    let bind = arm_dir(s);
    let u = Quat::from_rotation_arc(bind, upper.normalize());
    let f = Quat::from_rotation_arc(bind, fore.normalize());
    p.rot[arm(s, 1)] = torso.inverse() * u;
    p.rot[arm(s, 2)] = u.inverse() * f;
    p.rot[arm(s, 3)] = hand;
}

/// Right arm raised to the side, elbow bent so the forearm points up, waving side to side
/// twice a second.
fn wave_pose(ph: f32) -> Pose {
    let mut p = idle_pose(0.0);
    let w = (TAU * 2.0 * ph).sin();
    let r = 1;
    p.rot[arm(r, 0)] = rot_z(-0.2);
    let fore = Vec3::new(-0.35 * w - 0.1, 1.0, 0.15);
    point_arm(&mut p, r, Vec3::new(-0.95, 0.25, 0.1), fore, rot_z(-0.15 * w));
    p.rot[HEAD] = rot_y(-0.15) * rot_x(-0.05);
    p
}

/// Both arms forward as if holding a rifle: the left (support) hand reaching forward under
/// the barrel, the right (trigger) elbow out and its hand at the chest, the head tilted onto
/// the stock; a slow sway of the aim.
fn aim_pose(ph: f32) -> Pose {
    let mut p = idle_pose(0.0);
    let (s, c) = (TAU * ph).sin_cos();
    p.rot[SPINE] = rot_y(-0.10) * rot_x(0.05);
    p.rot[CHEST] = rot_y(-0.08 + 0.02 * s) * rot_x(0.02 * c);
    p.rot[arm(0, 0)] = Quat::IDENTITY;
    p.rot[arm(1, 0)] = Quat::IDENTITY;
    point_arm(&mut p, 0, Vec3::new(-0.30, -0.30, 0.90), Vec3::new(-0.35, 0.15, 0.92), rot_z(0.3));
    point_arm(&mut p, 1, Vec3::new(-0.45, -0.55, 0.50), Vec3::new(0.50, 0.45, 0.74), rot_z(-0.2));
    p.rot[NECK] = rot_y(0.08) * rot_x(0.08);
    p.rot[HEAD] = rot_y(0.10) * rot_z(0.15) * rot_x(0.10);
    p
}

/// Arms bent with the forearms level, hands a box's width apart in front of the belly;
/// leaning back a little against the load.
fn carry_pose(ph: f32) -> Pose {
    let mut p = idle_pose(0.0);
    let b = 0.015 * (TAU * ph).sin();
    p.rot[SPINE] = rot_x(-0.06);
    p.rot[CHEST] = rot_x(-0.03 + b);
    for s in 0..2 {
        let x = if s == 0 { 1.0 } else { -1.0 };
        p.rot[arm(s, 0)] = rot_z(0.03 * x);
        point_arm(&mut p, s, Vec3::new(0.10 * x, -0.92, 0.30), Vec3::new(-0.12 * x, 0.06, 0.99), rot_z(-0.35 * x));
    }
    p.rot[HEAD] = rot_x(0.12);
    p
}

/// Head only: a slow look left, right and up over four seconds.
fn look_around_pose(ph: f32) -> Pose {
    let mut p = Pose::rest();
    let yaw = 0.75 * (TAU * ph).sin();
    let pitch = -0.18 * (TAU * 2.0 * ph).sin().max(0.0);
    p.rot[NECK] = rot_y(0.35 * yaw) * rot_x(0.3 * pitch);
    p.rot[HEAD] = rot_y(0.65 * yaw) * rot_x(0.7 * pitch);
    p
}

/// Additive: a deep breath (chest up, shoulders raised), zero at the start of the loop.
fn breathe_pose(ph: f32) -> Pose {
    let mut p = Pose::rest();
    let b = 0.5 - 0.5 * (TAU * ph).cos();
    p.rot[SPINE] = rot_x(-0.04 * b);
    p.rot[CHEST] = rot_x(-0.07 * b);
    p.rot[NECK] = rot_x(0.06 * b);
    for s in 0..2 {
        let side = if s == 0 { 1.0 } else { -1.0 };
        p.rot[arm(s, 0)] = rot_z(0.10 * b * side);
        p.rot[arm(s, 1)] = rot_z(-0.06 * b * side);
    }
    p
}

/// Additive: bend sideways (towards +X for left), reached at half the clip and held.
fn lean_pose(side: f32, ph: f32) -> Pose {
    let mut p = Pose::rest();
    let a = ease(ph * 2.0) * side;
    p.rot[SPINE] = rot_z(-0.14 * a);
    p.rot[CHEST] = rot_z(-0.14 * a);
    p.rot[NECK] = rot_z(0.08 * a);
    p.rot[HEAD] = rot_z(0.06 * a);
    p
}

/// Additive: a startled hunch: head down, shoulders up, arms drawn in, peaking at 20 % of
/// the clip and easing back to nothing.
fn flinch_pose(ph: f32) -> Pose {
    let mut p = Pose::rest();
    let a = if ph < 0.2 { ease(ph / 0.2) } else { 1.0 - ease((ph - 0.2) / 0.8) };
    p.rot[SPINE] = rot_x(0.18 * a);
    p.rot[CHEST] = rot_x(0.12 * a);
    p.rot[NECK] = rot_x(0.25 * a);
    p.rot[HEAD] = rot_x(0.2 * a) * rot_y(0.15 * a);
    for s in 0..2 {
        let side = if s == 0 { 1.0 } else { -1.0 };
        p.rot[arm(s, 0)] = rot_z(0.25 * a * side);
        p.rot[arm(s, 1)] = rot_x(-0.7 * a) * rot_z(-0.2 * a * side);
        p.rot[arm(s, 2)] = rot_x(-1.1 * a);
    }
    p
}

/// A clip that does not loop: `keys` + 1 keys from phase 0 to 1 inclusive.
fn clip_once(name: &str, duration: f32, keys: usize, pose: impl Fn(f32) -> Pose + Copy) -> Clip {
    let mut c = clip_from(name, duration, keys, pose);
    // clip_from repeats the first key at the end (a loop); overwrite it with phase 1.
    let last = pose(1.0);
    for ch in &mut c.channels {
        let v = match ch.path {
            ChannelPath::Translation => last.hips.extend(0.0),
            _ => {
                let q = last.rot[ch.node as usize].normalize();
                Vec4::from(if q.w < 0.0 { -q } else { q })
            }
        };
        *ch.values.last_mut().unwrap() = v;
    }
    c
}

/// The action clips, in [`ACTION_CLIPS`] order.
pub(super) fn action_clips() -> Vec<Clip> {
    vec![
        clip_from("wave", 1.0, 20, wave_pose),
        clip_from("aim", 3.0, 12, aim_pose),
        clip_from("carry", 2.0, 8, carry_pose),
        clip_from("look_around", 4.0, 24, look_around_pose),
    ]
}

/// The additive clips, in [`ADDITIVE_CLIPS`] order.
pub(super) fn additive_clips() -> Vec<Clip> {
    vec![
        clip_from("breathe", 4.0, 16, breathe_pose),
        clip_once("lean_left", 1.0, 10, |ph| lean_pose(1.0, ph)),
        clip_once("lean_right", 1.0, 10, |ph| lean_pose(-1.0, ph)),
        clip_once("flinch", 0.6, 12, flinch_pose),
    ]
}

/// The built-in's masks, in [`MASKS`] order.
pub(super) fn masks(skel: &Skeleton) -> Vec<Mask> {
    let defs = [
        MaskDef::subtrees(&["root"], &["spine"]),
        MaskDef::subtrees(&["spine"], &["neck"]),
        MaskDef::subtrees(&["neck"], &[]),
    ];
    let mut out: Vec<Mask> =
        defs.iter().zip(MASKS).map(|(d, n)| d.resolve(skel, n).expect("built-in mask names")).collect();
    out.push(mask::full(skel));
    out
}

/// Reference poses of the additive clips: each its own first key (its pose at phase 0),
/// named as the clip.
pub(super) fn additive_poses(skel: &Skeleton) -> Vec<AdditivePose> {
    let firsts = [breathe_pose(0.0), lean_pose(1.0, 0.0), lean_pose(-1.0, 0.0), flinch_pose(0.0)];
    ADDITIVE_CLIPS
        .iter()
        .zip(firsts)
        .map(|(n, p)| AdditivePose { name: n.to_string(), pose: pose_transforms(skel, &p) })
        .collect()
}

/// A pose as local transforms: the rest transform with the pose's rotation (w >= 0, as the
/// clips store it), and the hips translation.
fn pose_transforms(skel: &Skeleton, p: &Pose) -> Vec<Transform> {
    skel.nodes
        .iter()
        .enumerate()
        .map(|(j, n)| {
            let q = p.rot[j].normalize();
            let mut t = Transform { rotation: if q.w < 0.0 { -q } else { q }, ..n.rest };
            if j == HIPS {
                t.translation = p.hips;
            }
            t
        })
        .collect()
}

/// Model-space (rotation, position) of every joint of `p` (FK over the pose's rotations and
/// the skeleton's rest translations, the hips at the pose's height).
fn pose_globals(skel: &Skeleton, p: &Pose) -> Vec<(Quat, Vec3)> {
    let mut g: Vec<(Quat, Vec3)> = Vec::with_capacity(skel.nodes.len());
    for (j, n) in skel.nodes.iter().enumerate() {
        let t = if j == HIPS { p.hips } else { n.rest.translation };
        g.push(match n.parent {
            None => (p.rot[j], t),
            Some(q) => {
                let (pr, pp) = g[q as usize];
                (pr * p.rot[j], pp + pr * t)
            }
        });
    }
    g
}

/// A socket on `node` whose world rotation is `want` and position `at` when the body is in
/// pose `g`.
fn socket_for(name: &str, g: &[(Quat, Vec3)], node: usize, want: Quat, at: Vec3) -> Socket {
    let (r, p) = g[node];
    let offset =
        Transform { translation: r.inverse() * (at - p), rotation: (r.inverse() * want).normalize(), scale: Vec3::ONE };
    Socket { name: name.into(), node: node as u32, offset }
}

/// The built-in's sockets: `hand.R` holds a rifle or sword pointing where the chest faces
/// in the `aim` pose; `hand.L` holds a sword raised forward in the idle stance; `head_top`
/// (a hat), `back` (a backpack hanging from the shoulders) and `carry` (a box between the
/// hands in the `carry` pose, moving with the right hand).
pub(super) fn sockets(skel: &Skeleton) -> Vec<Socket> {
    let palm = |s: usize| arm_dir(s) * 0.075;
    let aim = pose_globals(skel, &aim_pose(0.0));
    let idle = pose_globals(skel, &idle_pose(0.0));
    let carry = pose_globals(skel, &carry_pose(0.0));
    let (hr, hl) = (arm(1, 3), arm(0, 3));
    let grip_r = aim[hr].1 + aim[hr].0 * palm(1);
    let grip_l = idle[hl].1 + idle[hl].0 * palm(0);
    let between = 0.5 * (carry[arm(0, 3)].1 + carry[hr].1) + carry[CHEST].0 * Vec3::new(0.0, -0.02, 0.06);
    vec![
        socket_for("hand.R", &aim, hr, aim[CHEST].0, grip_r),
        socket_for("hand.L", &idle, hl, idle[CHEST].0 * rot_x(-0.8), grip_l),
        Socket {
            name: "head_top".into(),
            node: HEAD as u32,
            offset: Transform { translation: Vec3::new(0.0, 0.195, -0.005), ..Transform::IDENTITY },
        },
        Socket {
            name: "back".into(),
            node: CHEST as u32,
            offset: Transform { translation: Vec3::new(0.0, 0.19, -0.115), ..Transform::IDENTITY },
        },
        socket_for("carry", &carry, hr, carry[CHEST].0, between),
    ]
}
