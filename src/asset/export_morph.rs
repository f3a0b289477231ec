//! Morph targets, their animation channels and horde's primitive extras, for the GLB
//! exporter (a child of `export`: it writes into the exporter's [`Bin`]).
//!
//! glTF 2.0, 3.7.2.2 "Morph Targets": each primitive has `targets`, one object per target of
//! POSITION / NORMAL / TANGENT (xyz) displacement accessors with the vertex count of the
//! primitive, and every primitive of a mesh has the same number of targets. horde stores a
//! target as the vertices it moves, so each attribute is written as a **sparse accessor**
//! (3.6.2.3): no bufferView (zeros), and `sparse` substitutes the moved vertices' deltas; the
//! three attributes of one target share one bufferView of indices. A target that moves
//! nothing substitutes one zero delta at vertex 0 (`sparse.count` must be at least 1, and
//! the spec's accessor of zeros with neither bufferView nor `sparse` fails the `gltf`
//! crate's validation: "bufferView: Missing data"). There is no dense fallback: a sparse element costs its index (2 or
//! 4 bytes) on top of the 12 a dense one would, so only a target moving more than 6/7 (u16
//! indices) of a primitive's vertices would be smaller dense, and the built-in face's units
//! move at most a few hundred of 5,836. POSITION accessors carry `min` and `max` (required),
//! over the whole target, the implicit zeros included.
//!
//! The mesh gets `weights` (the default weights; written even when all 0) and
//! `extras.targetNames` (the convention Blender and three.js use, and what horde's importer
//! reads). An animation channel with path `weights` has as output, per key, one weight per
//! target (STEP, LINEAR), or the in-tangents of all targets, their values, then their
//! out-tangents (CUBICSPLINE): exactly [`MorphWeightsChannel::values`]' layout.
//!
//! [`Detail`] has no glTF equivalent: it is written as the primitive's
//! `extras.hordeDetail = {"firstIndex": I, "lastLod": L}`, which horde's importer reads back
//! (other tools ignore extras, and the triangles are all there for them).

use super::Bin;
use crate::asset::{
    Detail, Interpolation, Mask, Model, MorphTarget, MorphWeightsChannel, Primitive, SkelNode, Transform,
};
use glam::Vec3;
use serde_json::{json, Map, Value};

const U16: u32 = 5123;
const U32: u32 = 5125;
const FLOAT: u32 = 5126;

/// The primitive `extras` key of a [`Detail`].
pub(crate) const DETAIL_EXTRAS: &str = "hordeDetail";

/// The `targets` array of `p`, padded with empty targets to `count` (a rigid node's mesh
/// whose primitives differ in target count: glTF needs the same count on each).
pub(super) fn targets(p: &Primitive, count: usize, bin: &mut Bin) -> Vec<Value> {
    let n = p.positions.len();
    let empty = MorphTarget::default();
    (0..count).map(|k| target(p.morphs.get(k).unwrap_or(&empty), n, bin)).collect()
}

/// One target: sparse POSITION (always), NORMAL and TANGENT (when the target has them).
fn target(m: &MorphTarget, n: usize, bin: &mut Bin) -> Value {
    // A target that moves nothing: one zero delta at vertex 0 (readers drop it again).
    let still = MorphTarget { vertices: vec![0], positions: vec![Vec3::ZERO], ..Default::default() };
    let m = if m.vertices.is_empty() { &still } else { m };
    let mut t = Map::new();
    let (iv, ct) = if n <= u16::MAX as usize + 1 {
        let v: Vec<u16> = m.vertices.iter().map(|&i| i as u16).collect();
        (bin.view(bytemuck::cast_slice(&v), None), U16)
    } else {
        (bin.view(bytemuck::cast_slice(&m.vertices), None), U32)
    };
    let mut attr = |name: &str, d: &[Vec3], bounds: bool| {
        let flat: Vec<f32> = d.iter().flat_map(|v| v.to_array()).collect();
        let vv = bin.view(bytemuck::cast_slice(&flat), None);
        let mut a = json!({"componentType": FLOAT, "count": n, "type": "VEC3", "sparse": {
            "count": d.len(),
            "indices": {"bufferView": iv, "componentType": ct},
            "values": {"bufferView": vv},
        }});
        if bounds {
            // Over every element: the moved ones and, unless all move, the zeros.
            let zero = (d.len() < n).then_some(Vec3::ZERO);
            let all = d.iter().copied().chain(zero);
            let lo = all.clone().fold(Vec3::INFINITY, Vec3::min);
            let hi = all.fold(Vec3::NEG_INFINITY, Vec3::max);
            a["min"] = json!(lo.to_array());
            a["max"] = json!(hi.to_array());
        }
        bin.accessors.push(a);
        t.insert(name.into(), json!(bin.accessors.len() - 1));
    };
    attr("POSITION", &m.positions, true);
    if !m.normals.is_empty() {
        attr("NORMAL", &m.normals, false);
    }
    if !m.tangents.is_empty() {
        attr("TANGENT", &m.tangents, false);
    }
    Value::Object(t)
}

/// The mesh-level fields of a mesh with `count` targets, from its first primitive that has
/// any: `weights` (defaults, 0 where it has none) and `extras.targetNames`.
pub(super) fn mesh_fields(prims: &[&Primitive], count: usize, mesh: &mut Value) {
    let Some(first) = prims.iter().find(|p| !p.morphs.is_empty()) else { return };
    let mut weights = first.morph_weights.clone();
    weights.resize(count, 0.0);
    let mut names: Vec<String> = first.morphs.iter().map(|m| m.name.clone()).collect();
    names.resize(count, String::new());
    mesh["weights"] = json!(weights);
    mesh["extras"] = json!({ "targetNames": names });
}

/// The primitive's `extras` for its [`Detail`], if it has one.
pub(super) fn detail_extras(p: &Primitive) -> Option<Value> {
    let Detail { first_index, last_lod } = p.detail?;
    Some(json!({ DETAIL_EXTRAS: {"firstIndex": first_index, "lastLod": last_lod} }))
}

/// A sampler and a channel (appended to `samplers` / `channels`) per glTF node in `nodes`
/// for a morph-weights channel: the nodes holding the primitives it animates.
pub(super) fn weights_channel(
    ch: &MorphWeightsChannel,
    nodes: &[usize],
    bin: &mut Bin,
    samplers: &mut Vec<Value>,
    channels: &mut Vec<Value>,
) {
    if nodes.is_empty() {
        return;
    }
    let input = bin.floats(&ch.times, "SCALAR", 1, None, true);
    let output = bin.floats(&ch.values, "SCALAR", 1, None, false);
    let interp = match ch.interpolation {
        Interpolation::Step => "STEP",
        Interpolation::Linear => "LINEAR",
        Interpolation::CubicSpline => "CUBICSPLINE",
    };
    let s = samplers.len();
    samplers.push(json!({"input": input, "output": output, "interpolation": interp}));
    for &n in nodes {
        channels.push(json!({"sampler": s, "target": {"node": n, "path": "weights"}}));
    }
}

/// The skeleton node a morph-weights channel on `model`'s primitives from `source_node`
/// animates, added when there is none (the built-in's mesh has no node of its own: the
/// exporter writes it on a new root node, and this is that node, named as the exporter names
/// it). The exporter writes the primitives' mesh on it. Masks get weight 0 for the new node
/// and additive reference poses its rest transform, so they keep one entry per node.
pub fn mesh_node(model: &mut Model, source_node: usize) -> u32 {
    if let Some(i) = model.skeleton.nodes.iter().position(|n| n.source_node == source_node) {
        return i as u32;
    }
    let prim = model.primitives.iter().find(|p| p.source_node == source_node);
    let name = match prim.map(|p| super::binding(model, p)) {
        Some(super::Binding::Skin(s)) => format!("{}_mesh", model.skeleton.skins[s as usize].name),
        _ => "mesh".to_string(),
    };
    let sk = &mut model.skeleton;
    sk.nodes.push(SkelNode { name, source_node, parent: None, rest: Transform::IDENTITY });
    for Mask { weights, .. } in &mut model.masks {
        weights.push(0.0);
    }
    for a in &mut model.additive {
        a.pose.push(Transform::IDENTITY);
    }
    (sk.nodes.len() - 1) as u32
}

#[cfg(test)]
#[path = "export_morph_tests.rs"]
mod tests;
