//! Blending an instance's layer stack into one local pose. Mirrors shaders/sample.wgsl.
//!
//! Rule (as ozz-animation's BlendingJob): per node and path, the normal layers give the
//! weighted mean of their values, each layer's weight multiplied by its mask's weight at that
//! node; rotations are summed after flipping each into the hemisphere of the first
//! contributing layer's rotation (q and -q are the same rotation), then normalised (nlerp
//! blend). A node no normal layer covers keeps its rest pose. Additive layers then apply, in
//! layer order, their delta against a reference pose scaled by weight × mask: rotation
//! `r * slerp(1, q_ref^-1 q, w)`, translation `t + w (t_clip - t_ref)`, scale
//! `s * lerp(1, s_clip / s_ref, w)`. A layer with weight 0 contributes nothing.

use super::sample::sample_channel;
use crate::asset::{AdditivePose, ChannelPath, Clip, Mask, Model, Skeleton, Transform};
use glam::{Quat, Vec3, Vec4};

/// Most layers one instance can blend (`MAX_LAYERS` in shaders/common.wgsl).
pub const MAX_LAYERS: usize = 8;

/// One clip layer: which clip, at what (already wrapped) time, with what weight, through
/// which mask, and whether it is additive.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Layer {
    pub clip: u32,
    pub time: f32,
    pub weight: f32,
    /// Index into the model's masks ([`Model::masks`]); None: every node at weight 1.
    pub mask: Option<u16>,
    /// Index into the model's additive reference poses ([`Model::additive`]); None: a
    /// normal layer.
    pub additive: Option<u16>,
}

impl Layer {
    /// A normal, unmasked layer.
    pub const fn new(clip: u32, time: f32, weight: f32) -> Layer {
        Layer { clip, time, weight, mask: None, additive: None }
    }
}

/// The value of one node's path under one clip: its channel's sample, else the rest value.
fn layer_value(skel: &Skeleton, clip: &Clip, node: usize, path: ChannelPath, t: f32) -> Vec4 {
    match clip.channels.iter().find(|c| c.node as usize == node && c.path == path) {
        Some(ch) => sample_channel(ch, t),
        None => rest_value(skel, node, path),
    }
}

fn rest_value(skel: &Skeleton, node: usize, path: ChannelPath) -> Vec4 {
    let r = skel.nodes[node].rest;
    match path {
        ChannelPath::Translation => r.translation.extend(0.0),
        ChannelPath::Rotation => Vec4::from(r.rotation),
        ChannelPath::Scale => r.scale.extend(0.0),
    }
}

/// Blend normal, unmasked `layers` (at most [`MAX_LAYERS`]) into `out` (one transform per
/// node). Layers with a mask or an additive reference need [`sample_model`].
pub fn sample_blended(skel: &Skeleton, clips: &[Clip], layers: &[Layer], out: &mut [Transform]) {
    sample_layered(skel, clips, &[], &[], layers, out)
}

/// Blend `layers` with the model's masks and additive reference poses.
pub fn sample_model(model: &Model, layers: &[Layer], out: &mut [Transform]) {
    sample_layered(&model.skeleton, &model.clips, &model.masks, &model.additive, layers, out)
}

/// The weight of `l` at `node`: its weight times its mask's.
fn node_weight(l: &Layer, masks: &[Mask], node: usize) -> f32 {
    match l.mask {
        None => l.weight,
        Some(m) => l.weight * masks[m as usize].weights[node],
    }
}

/// Shortest-arc slerp from the identity to `q` by `w` (anim::quat::slerp_short).
fn scale_rotation(q: Quat, w: f32) -> Quat {
    super::quat::slerp_short(Quat::IDENTITY, q, w)
}

/// Blend `layers` (at most [`MAX_LAYERS`]; masks and additive poses indexed by the layers).
pub fn sample_layered(
    skel: &Skeleton,
    clips: &[Clip],
    masks: &[Mask],
    additive: &[AdditivePose],
    layers: &[Layer],
    out: &mut [Transform],
) {
    assert!(layers.len() <= MAX_LAYERS);
    assert_eq!(out.len(), skel.nodes.len());
    for (node, o) in out.iter_mut().enumerate() {
        let (mut t, mut r, mut s) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
        let mut total = 0.0;
        let mut first: Option<Vec4> = None;
        for l in layers.iter().filter(|l| l.additive.is_none()) {
            let w = node_weight(l, masks, node);
            if w <= 0.0 {
                continue;
            }
            let clip = &clips[l.clip as usize];
            total += w;
            t += layer_value(skel, clip, node, ChannelPath::Translation, l.time) * w;
            s += layer_value(skel, clip, node, ChannelPath::Scale, l.time) * w;
            let q = layer_value(skel, clip, node, ChannelPath::Rotation, l.time);
            let f = *first.get_or_insert(q);
            r += if q.dot(f) < 0.0 { -q } else { q } * w;
        }
        *o = if total <= 0.0 {
            skel.nodes[node].rest
        } else {
            Transform {
                translation: Vec3::new(t.x, t.y, t.z) / total,
                rotation: Quat::from_vec4(r.normalize()),
                scale: Vec3::new(s.x, s.y, s.z) / total,
            }
        };
        for l in layers.iter().filter(|l| l.additive.is_some()) {
            let w = node_weight(l, masks, node);
            if w <= 0.0 {
                continue;
            }
            let reference = additive[l.additive.unwrap() as usize].pose[node];
            let clip = &clips[l.clip as usize];
            let ct = layer_value(skel, clip, node, ChannelPath::Translation, l.time).truncate();
            let cs = layer_value(skel, clip, node, ChannelPath::Scale, l.time).truncate();
            let cq = Quat::from_vec4(layer_value(skel, clip, node, ChannelPath::Rotation, l.time));
            let dq = (reference.rotation.inverse() * cq).normalize();
            o.rotation = (o.rotation * scale_rotation(dq, w)).normalize();
            o.translation += (ct - reference.translation) * w;
            o.scale *= Vec3::ONE + (scale_ratio(cs, reference.scale) - Vec3::ONE) * w;
        }
    }
}

/// `a / b` per component, 1 where `b` is 0 (a degenerate reference scale adds nothing).
fn scale_ratio(a: Vec3, b: Vec3) -> Vec3 {
    let r = |a: f32, b: f32| if b != 0.0 { a / b } else { 1.0 };
    Vec3::new(r(a.x, b.x), r(a.y, b.y), r(a.z, b.z))
}

/// The reference pose of an additive layer: `clip` sampled at `time` (0 gives every
/// channel's first key).
pub fn additive_reference(skel: &Skeleton, clip: &Clip, time: f32, name: &str) -> AdditivePose {
    let mut pose = vec![Transform::IDENTITY; skel.nodes.len()];
    super::sample::sample_clip(skel, clip, time, &mut pose);
    AdditivePose { name: name.to_string(), pose }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin::build_humanoid;

    fn pose(m: &Model, layers: &[Layer]) -> Vec<Transform> {
        let mut out = vec![Transform::IDENTITY; m.skeleton.nodes.len()];
        sample_model(m, layers, &mut out);
        out
    }

    fn same(a: &[Transform], b: &[Transform], tol: f32) -> bool {
        a.iter().zip(b).all(|(x, y)| {
            x.translation.abs_diff_eq(y.translation, tol)
                && x.scale.abs_diff_eq(y.scale, tol)
                && x.rotation.dot(y.rotation).abs() >= 1.0 - tol
        })
    }

    #[test]
    fn builtin_masks_partition_the_skeleton() {
        let m = build_humanoid();
        let idx = |n: &str| m.mask_index(n).unwrap() as usize;
        for node in 0..m.skeleton.nodes.len() {
            let sum: f32 = ["lower", "upper", "head"].iter().map(|n| m.masks[idx(n)].weights[node]).sum();
            assert_eq!(sum, 1.0, "node {}", m.skeleton.nodes[node].name);
            assert_eq!(m.masks[idx("full")].weights[node], 1.0);
        }
    }

    #[test]
    fn additive_properties() {
        let m = build_humanoid();
        let clip = |n: &str| m.find_clip(n).unwrap() as u32;
        let walk = Layer::new(clip("walk"), 0.4, 1.0);
        let base = pose(&m, &[walk]);
        // An additive clip against itself (at the reference's own time) changes nothing.
        let lean = m.additive_index("lean_left");
        let at_ref = Layer { additive: lean, ..Layer::new(clip("lean_left"), 0.0, 1.0) };
        assert!(same(&pose(&m, &[walk, at_ref]), &base, 1e-6));
        // Against a reference taken from the same clip at the same time: nothing either.
        let mut m2 = m.clone();
        m2.additive.push(additive_reference(&m.skeleton, &m.clips[clip("aim") as usize], 1.3, "aim@1.3"));
        let self_ref = Layer { additive: Some(m2.additive.len() as u16 - 1), ..Layer::new(clip("aim"), 1.3, 1.0) };
        assert!(same(&pose(&m2, &[walk, self_ref]), &base, 1e-5));
        // Weight 0 changes nothing, and a full lean changes the spine.
        let leaned = Layer { additive: lean, ..Layer::new(clip("lean_left"), 1.0, 1.0) };
        assert!(same(&pose(&m, &[walk, Layer { weight: 0.0, ..leaned }]), &base, 0.0));
        let spine = m.skeleton.find("spine").unwrap() as usize;
        let full = pose(&m, &[walk, leaned]);
        assert!(full[spine].rotation.angle_between(base[spine].rotation) > 0.1);
        // Half weight is half the angle (slerp from the identity).
        let half = pose(&m, &[walk, Layer { weight: 0.5, ..leaned }]);
        let (a1, a5) = (
            full[spine].rotation.angle_between(base[spine].rotation),
            half[spine].rotation.angle_between(base[spine].rotation),
        );
        assert!((a5 - 0.5 * a1).abs() < 1e-3, "{a5} vs {a1}");
    }

    #[test]
    fn masks_select_nodes() {
        let m = build_humanoid();
        let clip = |n: &str| m.find_clip(n).unwrap() as u32;
        let (walk, aim) = (Layer::new(clip("walk"), 0.4, 1.0), Layer::new(clip("aim"), 0.9, 1.0));
        let mask = |n: &str| m.mask_index(n);
        // A mask of all zeros leaves the other layers' result.
        let mut mz = m.clone();
        mz.masks.push(Mask { name: "none".into(), weights: vec![0.0; m.skeleton.nodes.len()] });
        let zero = Layer { mask: Some(mz.masks.len() as u16 - 1), ..aim };
        assert!(same(&pose(&mz, &[walk, zero]), &pose(&m, &[walk]), 0.0));
        // Walk on lower and aim on upper + head: each node takes exactly one clip.
        let split = pose(
            &m,
            &[
                Layer { mask: mask("lower"), ..walk },
                Layer { mask: mask("upper"), ..aim },
                Layer { mask: mask("head"), ..aim },
            ],
        );
        let (pw, pa) = (pose(&m, &[walk]), pose(&m, &[aim]));
        for node in 0..m.skeleton.nodes.len() {
            let lower = m.masks[mask("lower").unwrap() as usize].weights[node] == 1.0;
            let want = if lower { pw[node] } else { pa[node] };
            assert!(same(&[split[node]], &[want], 1e-6), "node {node}");
        }
        // A node no layer covers keeps its rest pose.
        let only_upper = pose(&m, &[Layer { mask: mask("upper"), ..aim }]);
        let thigh = m.skeleton.find("thigh.L").unwrap() as usize;
        assert_eq!(only_upper[thigh], m.skeleton.nodes[thigh].rest);
    }
}
