//! Motion retargeting: a clip of one humanoid skeleton played on another, through the two
//! skeletons' rig mappings (asset::rig).
//!
//! **Frames.** Each rig has a character frame (left = up x forward, up +Y, forward from the
//! feet to the toes); `C = R_target * R_source^-1` takes the source's into the target's, so a
//! character facing +X drives one facing +Z.
//!
//! **Adjusted** ([`Mode::Adjusted`]): for each mapped bone, the source's world rotation
//! relative to its rest, `D = G_s(t) G_s0^-1`, is carried into the target's frame and applied
//! on top of the target's rest rotation, after a reference-pose alignment `A` that turns the
//! target's rest bone direction (towards its canonical child: thigh to shin, upper arm to
//! forearm...) onto the source's: `G_t(t) = C D C^-1 A G_t0`. A T-posed source then drives an
//! A-posed target into a T-pose, not into its A-pose plus the source's deltas. Bones with no
//! child direction (hips, head, hands, feet without toes) take `A = 1`.
//!
//! **Naive** ([`Mode::Naive`]): the source's local rotations copied onto the mapped bones
//! (the "improper reference pose" retarget, for comparison).
//!
//! **Root.** The hips' model-space position is `C p_s(t)` scaled horizontally by `k`, the
//! ratio of leg lengths (thigh + shin, rest pose, each in its own model units), and
//! vertically by the ratio of hip heights (hips above the feet at rest: the same for most
//! humanoids, not for Gobot's stubby legs under a tall pelvis), ground at y = 0 in both. When a
//! mapped bone sits above the hips (Gobot's `Body`), that bone is moved instead so that the
//! hips land there. Every other bone keeps the target's own rest translation, so its bone
//! lengths are kept exactly, plus the source's own translation animation of that bone if it
//! has any (its change from the source's rest, carried over and scaled by the leg ratio: none
//! in BVH takes and the built-in's clips, millimetres in CesiumMan's keyframes, and what lets
//! a clip retargeted onto its own skeleton come back unchanged); unmapped target bones keep
//! their rest pose, unmapped source
//! bones are ignored. A mapped bone whose node is not below its canonical parent (Gobot's
//! separate feet) is carried rigidly by that parent, as in the rest pose.
//!
//! **Cleanup** (contacts.rs): foot contacts found in the source are kept planted on the
//! target with two-bone IK, blended in and out.
//!
//! The output is a clip of the target skeleton sampled at [`RATE`] Hz: rotation keys for
//! every mapped bone, translation keys for the moved root and carried bones.

pub mod contacts;
pub mod locomotion;
pub mod metrics;

use crate::anim::ik::{rotation_of, shortest_arc};
use crate::anim::{local_to_model, sample_clip};
use crate::asset::rig::{self, Bone, RigMap, BONES};
use crate::asset::{Channel, ChannelPath, Clip, Interpolation, Model, Transform};
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

/// Samples per second of a retargeted clip.
pub const RATE: f32 = 60.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Naive,
    Adjusted,
}

/// One side of a retarget: a model and its mapping.
pub struct Rigged<'a> {
    pub model: &'a Model,
    pub map: &'a RigMap,
}

/// The canonical bones whose position gives bone `b`'s direction (the first one mapped).
fn direction_child(b: Bone) -> Vec<Bone> {
    use rig::*;
    if b >= BONES.len() {
        return Vec::new();
    }
    match b {
        SPINE => vec![CHEST, UPPER_CHEST, NECK, HEAD],
        CHEST => vec![UPPER_CHEST, NECK, HEAD],
        UPPER_CHEST => vec![NECK, HEAD],
        NECK => vec![HEAD],
        _ if b >= side_base(0) => {
            let base = if b >= side_base(1) { side_base(1) } else { side_base(0) };
            let local: &[Bone] = match b - base {
                SHOULDER => &[UPPER_ARM],
                UPPER_ARM => &[FOREARM],
                FOREARM => &[HAND],
                THIGH => &[SHIN],
                SHIN => &[FOOT],
                FOOT => &[TOES],
                _ => &[],
            };
            local.iter().map(|x| base + x).collect()
        }
        _ => Vec::new(),
    }
}

/// The canonical parents of bone `b` (the first one mapped is used), for carrying detached
/// bones.
pub fn canonical_parent(b: Bone) -> Vec<Bone> {
    use rig::*;
    if b >= BONES.len() {
        return Vec::new();
    }
    match b {
        SPINE => vec![HIPS],
        CHEST => vec![SPINE],
        UPPER_CHEST => vec![CHEST, SPINE],
        NECK => vec![UPPER_CHEST, CHEST, SPINE],
        HEAD => vec![NECK, UPPER_CHEST, CHEST, SPINE],
        _ if b >= side_base(0) => {
            let base = if b >= side_base(1) { side_base(1) } else { side_base(0) };
            let (local, centre): (&[Bone], &[Bone]) = match b - base {
                SHOULDER => (&[], &[UPPER_CHEST, CHEST, SPINE]),
                UPPER_ARM => (&[SHOULDER], &[UPPER_CHEST, CHEST, SPINE]),
                FOREARM => (&[UPPER_ARM], &[]),
                HAND => (&[FOREARM], &[]),
                THIGH => (&[], &[HIPS]),
                SHIN => (&[THIGH], &[]),
                FOOT => (&[SHIN], &[]),
                TOES => (&[FOOT], &[]),
                _ => (&[], &[]),
            };
            local.iter().map(|x| base + x).chain(centre.iter().copied()).collect()
        }
        _ => Vec::new(),
    }
}

/// Model-space rest matrices of a model.
pub fn rest_model(model: &Model) -> Vec<Mat4> {
    let local: Vec<Transform> = model.skeleton.nodes.iter().map(|n| n.rest).collect();
    let mut m = vec![Mat4::IDENTITY; local.len()];
    local_to_model(&model.skeleton, &local, &mut m);
    m
}

/// Model-space matrices of a model posed by `clip` at `t`.
pub fn posed_model(model: &Model, clip: &Clip, t: f32) -> Vec<Mat4> {
    let mut local = vec![Transform::IDENTITY; model.skeleton.nodes.len()];
    sample_clip(&model.skeleton, clip, t, &mut local);
    let mut m = vec![Mat4::IDENTITY; local.len()];
    local_to_model(&model.skeleton, &local, &mut m);
    m
}

/// The rig's character frame as a rotation (columns left, up, forward).
fn character_frame(map: &RigMap) -> Quat {
    let up = Vec3::from(map.up).normalize();
    let fwd = Vec3::from(map.forward);
    let fwd = (fwd - up * fwd.dot(up)).normalize_or(Vec3::Z);
    let left = up.cross(fwd);
    Quat::from_mat3(&Mat3::from_cols(left, up, fwd)).normalize()
}

/// What the retarget of one clip needs, computed once.
pub struct Plan {
    /// Target-model rotation of the source's character frame.
    pub c: Quat,
    /// Leg-length ratio, target over source (horizontal root motion, ground velocity).
    pub k: f32,
    /// Hip-height ratio, target over source (the hips' height above the ground).
    pub k_height: f32,
    /// Per canonical bone with both sides mapped: (bone, source node, target node); then
    /// same-named joints, with bone `usize::MAX`.
    pub pairs: Vec<(Bone, u32, u32)>,
    /// Per pair: the rest alignment A (target model space).
    pub align: Vec<Quat>,
    /// Source and target rest model matrices.
    pub source_rest: Vec<Mat4>,
    pub target_rest: Vec<Mat4>,
    /// The target node the root position is applied to, and whether it is the hips' parent.
    pub root: u32,
    pub root_is_hips_parent: bool,
    /// Target nodes carried rigidly by a canonical parent: (node, parent node, offset in the
    /// parent's frame at rest: rotation and position).
    pub carried: Vec<(u32, u32, Quat, Vec3)>,
}

impl Plan {
    pub fn new(source: &Rigged, target: &Rigged) -> Plan {
        let source_rest = rest_model(source.model);
        let target_rest = rest_model(target.model);
        let c = character_frame(target.map) * character_frame(source.map).conjugate();
        let k = if source.map.leg_length > 0.0 { target.map.leg_length / source.map.leg_length } else { 1.0 };
        let k_height = if source.map.hip_height > 0.0 { target.map.hip_height / source.map.hip_height } else { k };
        let mut pairs: Vec<(Bone, u32, u32)> =
            (0..BONES.len()).filter_map(|b| Some((b, source.map.get(b)?, target.map.get(b)?))).collect();
        // Beyond the canonical bones, joints of the same name on both sides pair up (fingers,
        // CMU's hip joints and lower neck on another CMU take, every joint of a variant of the
        // same rig), so that a skeleton onto itself loses nothing.
        let (sj, tj) = (source.model.skeleton.joint_mask(), target.model.skeleton.joint_mask());
        for (t, node) in target.model.skeleton.nodes.iter().enumerate() {
            if !tj[t] || pairs.iter().any(|p| p.2 == t as u32) {
                continue;
            }
            if let Some(s) = source.model.skeleton.find(&node.name).filter(|&s| sj[s as usize]) {
                if !pairs.iter().any(|p| p.1 == s) {
                    pairs.push((usize::MAX, s, t as u32));
                }
            }
        }
        let first_mapped = |map: &RigMap, list: &[Bone]| list.iter().find_map(|&x| map.get(x));
        let align = pairs
            .iter()
            .map(|&(b, s, t)| {
                let (Some(sc), Some(tc)) =
                    (first_mapped(source.map, &direction_child(b)), first_mapped(target.map, &direction_child(b)))
                else {
                    return Quat::IDENTITY;
                };
                let pos = |m: &[Mat4], i: u32| m[i as usize].w_axis.truncate();
                let ds = pos(&source_rest, sc) - pos(&source_rest, s);
                let dt = pos(&target_rest, tc) - pos(&target_rest, t);
                shortest_arc(dt, c * ds)
            })
            .collect();
        let skel = &target.model.skeleton;
        let is_ancestor = |a: u32, d: u32| {
            std::iter::successors(skel.nodes[d as usize].parent, |&p| skel.nodes[p as usize].parent).any(|x| x == a)
        };
        let hips = target.map.get(rig::HIPS).unwrap_or(0);
        // The highest mapped bone above the hips, if any, carries the root motion.
        let above: Option<u32> =
            pairs.iter().filter(|p| p.0 < BONES.len()).map(|p| p.2).filter(|&n| is_ancestor(n, hips)).min_by_key(
                |&n| std::iter::successors(skel.nodes[n as usize].parent, |&p| skel.nodes[p as usize].parent).count(),
            );
        let (root, root_is_hips_parent) = match above {
            Some(a) if skel.nodes[hips as usize].parent == Some(a) => (a, true),
            _ => (hips, false),
        };
        let mut carried = Vec::new();
        for &(b, _, t) in &pairs {
            let Some(p) = first_mapped(target.map, &canonical_parent(b)) else { continue };
            if !is_ancestor(p, t) && !is_ancestor(t, p) && t != root {
                let (rp, rt) = (&target_rest[p as usize], &target_rest[t as usize]);
                let qp = rotation_of(rp);
                let off_r = qp.conjugate() * rotation_of(rt);
                let off_p = qp.conjugate() * (rt.w_axis.truncate() - rp.w_axis.truncate());
                carried.push((t, p, off_r, off_p));
            }
        }
        Plan { c, k, k_height, pairs, align, source_rest, target_rest, root, root_is_hips_parent, carried }
    }
}

/// Target local transforms (every node) for the source posed with model matrices `src` and
/// local transforms `src_local`.
pub fn retarget_pose(
    plan: &Plan,
    source: &Rigged,
    target: &Rigged,
    mode: Mode,
    src: &[Mat4],
    src_local: &[Transform],
) -> Vec<Transform> {
    let skel = &target.model.skeleton;
    let n = skel.nodes.len();
    // Desired world rotations of mapped target nodes.
    let mut want: Vec<Option<Quat>> = vec![None; n];
    for (i, &(_, s, t)) in plan.pairs.iter().enumerate() {
        let d = rotation_of(&src[s as usize]) * rotation_of(&plan.source_rest[s as usize]).conjugate();
        let q = plan.c * d * plan.c.conjugate() * plan.align[i] * rotation_of(&plan.target_rest[t as usize]);
        want[t as usize] = Some(q.normalize());
    }
    let mut src_of: Vec<Option<u32>> = vec![None; n];
    for &(_, s, t) in &plan.pairs {
        src_of[t as usize] = Some(s);
    }
    let hips_s = source.map.get(rig::HIPS).unwrap_or(0);
    let hips_pos = plan.c * src[hips_s as usize].w_axis.truncate();
    let hips_pos = Vec3::new(hips_pos.x * plan.k, hips_pos.y * plan.k_height, hips_pos.z * plan.k);
    let mut local: Vec<Transform> = skel.nodes.iter().map(|x| x.rest).collect();
    if mode == Mode::Naive {
        for &(_, s, t) in &plan.pairs {
            local[t as usize].rotation = src_local[s as usize].rotation;
        }
    }
    // World rotation and position per node, parents first; carried nodes after their carrier.
    let mut rot = vec![Quat::IDENTITY; n];
    let mut pos = vec![Vec3::ZERO; n];
    let mut scale = vec![Vec3::ONE; n];
    let mut done = vec![false; n];
    let carried_of = |i: usize| plan.carried.iter().find(|c| c.0 as usize == i);
    // Carried nodes and their subtrees wait for their carrier; a few sweeps settle any order.
    for _ in 0..4 {
        for i in 0..n {
            if done[i] {
                continue;
            }
            let parent = skel.nodes[i].parent.map(|p| p as usize);
            if parent.is_some_and(|p| !done[p]) {
                continue;
            }
            let (prot, ppos, pscale) =
                parent.map_or((Quat::IDENTITY, Vec3::ZERO, Vec3::ONE), |p| (rot[p], pos[p], scale[p]));
            let carrier = carried_of(i);
            if carrier.is_some_and(|c| !done[c.1 as usize]) {
                continue;
            }
            let rest = skel.nodes[i].rest;
            scale[i] = pscale * rest.scale;
            // Rotation: the wanted world rotation of a mapped bone (adjusted), else the
            // local rotation (rest, or the source's copied in naive mode) under the parent.
            rot[i] = match want[i] {
                Some(q) if mode == Mode::Adjusted => q,
                _ => (prot * local[i].rotation).normalize(),
            };
            // Position.
            pos[i] = if i as u32 == plan.root {
                if plan.root_is_hips_parent {
                    let h = target.map.get(rig::HIPS).unwrap() as usize;
                    let lt = skel.nodes[h].rest.translation;
                    hips_pos - rot[i] * (scale[i] * lt)
                } else {
                    hips_pos
                }
            } else if let Some(&(_, p, _, off_p)) = carrier {
                pos[p as usize] + rot[p as usize] * off_p
            } else {
                // The source's own translation animation of the bone (its change from the
                // source's rest, in world terms), carried over scaled by the leg ratio: none
                // for BVH and the built-in, millimetres for CesiumMan's keyed joints.
                let mut t = rest.translation;
                if let Some(s) = src_of[i].filter(|&s| s != hips_s) {
                    let d =
                        src_local[s as usize].translation - source.model.skeleton.nodes[s as usize].rest.translation;
                    if d != Vec3::ZERO {
                        let sp =
                            source.model.skeleton.nodes[s as usize].parent.map_or(Mat4::IDENTITY, |p| src[p as usize]);
                        let world = sp.transform_vector3(d);
                        t += (prot.conjugate() * (plan.c * world * plan.k)) / pscale;
                    }
                }
                local[i].translation = t;
                ppos + prot * (pscale * t)
            };
            local[i].rotation = (prot.conjugate() * rot[i]).normalize();
            if i as u32 == plan.root || carrier.is_some() {
                local[i].translation = (prot.conjugate() * (pos[i] - ppos)) / pscale;
            }
            done[i] = true;
        }
    }
    local
}

/// The moved nodes of a retargeted clip: rotation for mapped ones, translation for the root
/// and carried ones.
fn animated_nodes(plan: &Plan, skel: &crate::asset::Skeleton, frames: &[Vec<Transform>]) -> (Vec<u32>, Vec<u32>) {
    let rot: Vec<u32> = plan.pairs.iter().map(|p| p.2).collect();
    let mut tr = vec![plan.root];
    tr.extend(plan.carried.iter().map(|c| c.0));
    for &n in &rot {
        let rest = skel.nodes[n as usize].rest.translation;
        if !tr.contains(&n) && frames.iter().any(|f| f[n as usize].translation != rest) {
            tr.push(n);
        }
    }
    (rot, tr)
}

/// Sample times of a retarget of a clip of `duration` seconds.
pub fn sample_times(duration: f32) -> Vec<f32> {
    let n = (duration * RATE).ceil().max(0.0) as usize;
    let mut t: Vec<f32> = (0..=n).map(|i| (i as f32 / RATE).min(duration)).collect();
    t.dedup();
    t
}

/// The target poses (local transforms per node) at each sample time.
pub fn retarget_frames(
    source: &Rigged,
    clip: usize,
    target: &Rigged,
    mode: Mode,
    times: &[f32],
) -> Vec<Vec<Transform>> {
    let plan = Plan::new(source, target);
    let sclip = &source.model.clips[clip];
    let mut src_local = vec![Transform::IDENTITY; source.model.skeleton.nodes.len()];
    let mut src = vec![Mat4::IDENTITY; src_local.len()];
    times
        .iter()
        .map(|&t| {
            sample_clip(&source.model.skeleton, sclip, t, &mut src_local);
            local_to_model(&source.model.skeleton, &src_local, &mut src);
            retarget_pose(&plan, source, target, mode, &src, &src_local)
        })
        .collect()
}

/// A clip of the target skeleton from per-time local poses: LINEAR rotation keys for the
/// mapped nodes, translation keys for the root and carried nodes.
pub fn frames_to_clip(
    name: String,
    plan: &Plan,
    skel: &crate::asset::Skeleton,
    times: &[f32],
    frames: &[Vec<Transform>],
) -> Clip {
    let (rot, tr) = animated_nodes(plan, skel, frames);
    let mut channels = Vec::new();
    for &n in &rot {
        channels.push(rotation_channel(n, times, frames));
    }
    for &n in &tr {
        channels.push(translation_channel(n, times, frames));
    }
    Clip { name: Some(name), duration: times.last().copied().unwrap_or(0.0), channels, morph_weights: Vec::new() }
}

/// A LINEAR rotation channel of node `n` keyed at `times` from per-time local poses, each key
/// on the same hemisphere as the last (so interpolation takes the short way).
pub fn rotation_channel(n: u32, times: &[f32], frames: &[Vec<Transform>]) -> Channel {
    let mut prev = Quat::IDENTITY;
    let values = frames
        .iter()
        .map(|f| {
            let mut q = f[n as usize].rotation;
            if q.dot(prev) < 0.0 {
                q = -q;
            }
            prev = q;
            Vec4::from(q)
        })
        .collect();
    Channel {
        node: n,
        path: ChannelPath::Rotation,
        interpolation: Interpolation::Linear,
        times: times.to_vec(),
        values,
    }
}

/// A LINEAR translation channel of node `n` keyed at `times` from per-time local poses.
pub fn translation_channel(n: u32, times: &[f32], frames: &[Vec<Transform>]) -> Channel {
    let values = frames.iter().map(|f| f[n as usize].translation.extend(0.0)).collect();
    Channel {
        node: n,
        path: ChannelPath::Translation,
        interpolation: Interpolation::Linear,
        times: times.to_vec(),
        values,
    }
}

/// Retarget clip `clip` of `source` onto `target` (adjusted, with contact cleanup when
/// `cleanup`), as a clip of the target named `name`.
pub fn retarget_clip(source: &Rigged, clip: usize, target: &Rigged, mode: Mode, cleanup: bool, name: String) -> Clip {
    let plan = Plan::new(source, target);
    let times = sample_times(source.model.clips[clip].duration);
    let mut frames = retarget_frames(source, clip, target, mode, &times);
    if cleanup {
        let c = contacts::detect(source, clip, &times);
        contacts::plant(target, &plan, &c, &times, &mut frames);
    }
    frames_to_clip(name, &plan, &target.model.skeleton, &times, &frames)
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
