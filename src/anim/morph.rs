//! Morph targets (blend shapes), the oracle: `v = base + sum_k w_k * delta_k` over the
//! targets with a non-zero weight, applied to the bind-pose vertices before skinning.
//!
//! Only active targets cost anything: [`compact`] turns a weight per target into the
//! per-instance list of (target, weight) with w != 0, in ascending target order, and
//! [`morph_primitive`] walks each active target's sparse entries (the vertices it moves).
//! Per vertex the deltas are added in that ascending order, which is the order a dense sum
//! over all targets would add the non-zero terms in, so the two agree bit for bit (a zero
//! weight adds an exact 0). Normals are renormalised after morphing, and tangents likewise
//! (their handedness w is kept), but only on vertices an active target moved: an untouched
//! vertex keeps its base attributes exactly.

use super::sample::sample_morph_weights;
use crate::asset::{Clip, Model, Primitive};
use glam::{Vec3, Vec4};

/// One target with a non-zero weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveTarget {
    pub target: u32,
    pub weight: f32,
}

/// The compacted list of active targets of `weights` (one per target) into `out`.
pub fn compact(weights: &[f32], out: &mut Vec<ActiveTarget>) {
    out.clear();
    out.extend(
        weights
            .iter()
            .enumerate()
            .filter(|(_, &w)| w != 0.0)
            .map(|(k, &w)| ActiveTarget { target: k as u32, weight: w }),
    );
}

/// A primitive's morphed bind-pose attributes (mesh space), and which vertices moved.
#[derive(Clone, Debug, Default)]
pub struct MorphedVertices {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub tangents: Vec<Vec4>,
    /// Per vertex: did an active target carry an entry for it.
    pub touched: Vec<bool>,
}

impl MorphedVertices {
    /// Vertices an active target moved.
    pub fn touched_count(&self) -> usize {
        self.touched.iter().filter(|&&t| t).count()
    }
}

/// `prim`'s vertices morphed by the `active` targets into `out` (buffers reused).
pub fn morph_primitive(prim: &Primitive, active: &[ActiveTarget], out: &mut MorphedVertices) {
    let n = prim.positions.len();
    out.positions.clear();
    out.positions.extend_from_slice(&prim.positions);
    out.normals.clear();
    out.normals.extend_from_slice(&prim.normals);
    out.tangents.clear();
    out.tangents.extend_from_slice(&prim.tangents);
    out.touched.clear();
    out.touched.resize(n, false);
    for a in active {
        let m = &prim.morphs[a.target as usize];
        let w = a.weight;
        for (e, &v) in m.vertices.iter().enumerate() {
            let v = v as usize;
            out.touched[v] = true;
            out.positions[v] += w * m.positions[e];
            if let Some(d) = m.normals.get(e) {
                out.normals[v] += w * *d;
            }
            if let Some(d) = m.tangents.get(e) {
                let t = &mut out.tangents[v];
                *t = (t.truncate() + w * *d).extend(t.w);
            }
        }
    }
    for v in (0..n).filter(|&v| out.touched[v]) {
        out.normals[v] = out.normals[v].normalize_or(prim.normals[v]);
        let t = out.tangents[v];
        out.tangents[v] = t.truncate().normalize_or(prim.tangents[v].truncate()).extend(t.w);
    }
}

/// A copy of `prim` with its bind-pose attributes morphed by `weights` (one per target;
/// empty or shorter: the rest 0), ready for [`super::skin_primitive`].
pub fn morphed(prim: &Primitive, weights: &[f32]) -> Primitive {
    let mut p = prim.clone();
    if prim.morphs.is_empty() {
        return p;
    }
    let mut active = Vec::new();
    compact(&weights[..weights.len().min(prim.morphs.len())], &mut active);
    let mut out = MorphedVertices::default();
    morph_primitive(prim, &active, &mut out);
    p.positions = out.positions;
    p.normals = out.normals;
    p.tangents = out.tangents;
    p
}

/// Each primitive's morph weights at time `t` (already wrapped) of `clip`: its default
/// weights, replaced where a channel animates its node.
pub fn clip_morph_weights(model: &Model, clip: &Clip, t: f32) -> Vec<Vec<f32>> {
    let mut out: Vec<Vec<f32>> = model.primitives.iter().map(default_weights).collect();
    for ch in &clip.morph_weights {
        let mut w = vec![0.0; ch.targets as usize];
        sample_morph_weights(ch, t, &mut w);
        let node = model.skeleton.nodes[ch.node as usize].source_node;
        for (p, o) in model.primitives.iter().zip(out.iter_mut()) {
            if p.source_node == node {
                o.clone_from(&w);
            }
        }
    }
    out
}

/// A primitive's default weights, one per target.
pub fn default_weights(p: &Primitive) -> Vec<f32> {
    let mut w = p.morph_weights.clone();
    w.resize(p.morphs.len(), 0.0);
    w
}

/// Morph weights of a layer stack: the normal layers' weighted mean of each clip's weights
/// (the blend rule of anim::blend for translations; a primitive's defaults stand in for a
/// clip that does not animate it). Masks and additive layers do not touch morph weights
/// (they are per-node; a face's weights are one set per mesh). No normal layer with weight:
/// the defaults.
pub fn layer_morph_weights(model: &Model, layers: &[super::Layer]) -> Vec<Vec<f32>> {
    let normal: Vec<&super::Layer> = layers.iter().filter(|l| l.additive.is_none() && l.weight > 0.0).collect();
    let total: f32 = normal.iter().map(|l| l.weight).sum();
    let mut out: Vec<Vec<f32>> = model.primitives.iter().map(|p| vec![0.0; p.morphs.len()]).collect();
    if total <= 0.0 {
        return model.primitives.iter().map(default_weights).collect();
    }
    for l in normal {
        let w = clip_morph_weights(model, &model.clips[l.clip as usize], l.time);
        for (o, w) in out.iter_mut().zip(w) {
            for (o, w) in o.iter_mut().zip(w) {
                *o += w * (l.weight / total);
            }
        }
    }
    out
}

/// Every primitive morphed by its weights (`weights[p]`, one list per primitive).
pub fn morph_model(model: &Model, weights: &[Vec<f32>]) -> Vec<Primitive> {
    model.primitives.iter().zip(weights).map(|(p, w)| morphed(p, w)).collect()
}

#[cfg(test)]
#[path = "morph_tests.rs"]
mod tests;
