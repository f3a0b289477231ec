//! Blending several clip layers of one instance into one local pose. Mirrors the layer loop
//! in shaders/sample.wgsl.
//!
//! Rule (as ozz-animation's BlendingJob for normal layers): per node and path, the weighted
//! sum of the layers' values divided by the sum of weights; rotations are summed after
//! flipping each into the hemisphere of the first layer's rotation (q and -q are the same
//! rotation), then normalised (nlerp blend). A layer with weight 0 contributes nothing; when
//! all weights are 0 the rest pose results.

use super::sample::sample_channel;
use crate::asset::{ChannelPath, Clip, Skeleton, Transform};
use glam::{Quat, Vec3, Vec4};

/// Most layers one instance can blend (`MAX_LAYERS` in shaders/common.wgsl).
pub const MAX_LAYERS: usize = 4;

/// One clip layer: which clip, at what (already wrapped) time, with what weight.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Layer {
    pub clip: u32,
    pub time: f32,
    pub weight: f32,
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

/// Blend `layers` (at most [`MAX_LAYERS`]) into `out` (one transform per node).
pub fn sample_blended(skel: &Skeleton, clips: &[Clip], layers: &[Layer], out: &mut [Transform]) {
    assert!(layers.len() <= MAX_LAYERS);
    assert_eq!(out.len(), skel.nodes.len());
    let total: f32 = layers.iter().map(|l| l.weight).sum();
    for (node, o) in out.iter_mut().enumerate() {
        if total <= 0.0 {
            *o = skel.nodes[node].rest;
            continue;
        }
        let (mut t, mut r, mut s) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
        let mut first: Option<Vec4> = None;
        for l in layers.iter().filter(|l| l.weight > 0.0) {
            let clip = &clips[l.clip as usize];
            t += layer_value(skel, clip, node, ChannelPath::Translation, l.time) * l.weight;
            s += layer_value(skel, clip, node, ChannelPath::Scale, l.time) * l.weight;
            let q = layer_value(skel, clip, node, ChannelPath::Rotation, l.time);
            let f = *first.get_or_insert(q);
            r += if q.dot(f) < 0.0 { -q } else { q } * l.weight;
        }
        *o = Transform {
            translation: Vec3::new(t.x, t.y, t.z) / total,
            rotation: Quat::from_vec4(r.normalize()),
            scale: Vec3::new(s.x, s.y, s.z) / total,
        };
    }
}
