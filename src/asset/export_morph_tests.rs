//! Morph export round trips: the built-in humanoid's 17 face units and AnimatedMorphCube
//! (../shared/assets/gltf) written as GLB and read back by horde's importer give the same
//! targets (vertex lists and deltas bit for bit), names, default weights, weight channels
//! (every interpolation) and, for the built-in, its face's `Detail`. The written files load
//! through the `gltf` crate with its validation, and its own readers (independent of horde's
//! importer, sparse accessors included) see the same deltas and weights.

use super::super::to_glb_bytes;
use super::mesh_node;
use crate::asset::gltf_import::{import_bytes, tests::load};
use crate::asset::{builtin, Clip, Interpolation, Model, MorphTarget, MorphWeightsChannel};
use glam::Vec3;
use serde_json::Value;
use std::path::Path;

fn reimport(m: &Model, name: &str) -> Model {
    let r = import_bytes(Path::new(name), &to_glb_bytes(m)).unwrap_or_else(|e| panic!("re-import {name}: {e}"));
    r.validate().unwrap_or_else(|e| panic!("re-imported {name} is invalid: {e}"));
    r
}

fn bits3(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter().map(|d| d.to_array().map(f32::to_bits)).collect()
}

/// Equal targets: names, vertex lists, and every delta component bit for bit.
fn assert_same_targets(a: &[MorphTarget], b: &[MorphTarget], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: target count");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.name, y.name, "{what}: target {k} name");
        assert_eq!(x.vertices, y.vertices, "{what}: target {k} '{}' vertices", x.name);
        assert_eq!(bits3(&x.positions), bits3(&y.positions), "{what}: target {k} POSITION deltas");
        assert_eq!(bits3(&x.normals), bits3(&y.normals), "{what}: target {k} NORMAL deltas");
        assert_eq!(bits3(&x.tangents), bits3(&y.tangents), "{what}: target {k} TANGENT deltas");
    }
}

/// Equal morph-weight channels (times and values bit for bit), the re-imported one on a node
/// whose primitives are the ones `prim_source` (the re-import's primitive source node) names.
fn assert_same_channels(a: &Clip, b: &Clip, r: &Model, prim_source: usize) {
    assert_eq!(a.name, b.name);
    assert_eq!(a.morph_weights.len(), b.morph_weights.len(), "clip {:?}: weight channels", a.name);
    for (x, y) in a.morph_weights.iter().zip(&b.morph_weights) {
        assert_eq!((x.interpolation, x.targets), (y.interpolation, y.targets));
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&x.times), bits(&y.times), "clip {:?}: key times", a.name);
        assert_eq!(bits(&x.values), bits(&y.values), "clip {:?}: key values", a.name);
        assert_eq!(r.skeleton.nodes[y.node as usize].source_node, prim_source);
    }
}

/// A clip of one morph-weights channel on `node` for `targets` targets: keys at 0, 0.5, 1.25 s
/// with distinct values (three per target and key for CUBICSPLINE).
fn weights_clip(name: &str, node: u32, targets: u32, interpolation: Interpolation) -> Clip {
    let times = vec![0.0, 0.5, 1.25];
    let per = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    let n = times.len() * targets as usize * per;
    let values = (0..n).map(|i| ((i * 7919) % 101) as f32 / 100.0 - 0.2).collect();
    let ch = MorphWeightsChannel { node, interpolation, times, targets, values };
    Clip { name: Some(name.into()), duration: 1.25, channels: Vec::new(), morph_weights: vec![ch] }
}

/// The model with one clip per interpolation animating the morph targets of primitive 0.
fn with_weight_clips(mut m: Model) -> Model {
    let source = m.primitives[0].source_node;
    let node = mesh_node(&mut m, source);
    let t = m.primitives[0].morphs.len() as u32;
    for (name, i) in [("w_step", Interpolation::Step), ("w_linear", Interpolation::Linear)] {
        m.clips.push(weights_clip(name, node, t, i));
    }
    m.clips.push(weights_clip("w_cubic", node, t, Interpolation::CubicSpline));
    m.validate().expect("test model");
    m
}

#[test]
fn builtin_face_round_trips_targets_detail_and_weight_channels() {
    let plain = builtin::build_humanoid();
    let p = &plain.primitives[0];
    assert_eq!(p.morphs.len(), builtin::face::UNITS.len());
    assert_eq!(p.morphs.len(), 17);
    // Every stored entry moves its vertex, so the importer (which keeps the vertices a target
    // moves) gives back the same lists.
    assert!(p.morphs.iter().all(|t| t.positions.iter().all(|d| *d != Vec3::ZERO)));
    let m = with_weight_clips(plain.clone());
    let mut defaults = m.clone();
    defaults.primitives[0].morph_weights[3] = 0.25;
    defaults.primitives[0].morph_weights[16] = 1.0;
    for (model, what) in [(&plain, "export-builtin"), (&m, "with weight clips"), (&defaults, "with default weights")] {
        let r = reimport(model, what);
        assert_eq!(r.primitives.len(), 1, "{what}");
        let (a, b) = (&model.primitives[0], &r.primitives[0]);
        assert_eq!(b.positions.len(), a.positions.len(), "{what}: vertices (no split on re-import)");
        assert_same_targets(&a.morphs, &b.morphs, what);
        assert_eq!(b.morphs.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), builtin::face::UNITS);
        assert_eq!(b.morph_weights, a.morph_weights, "{what}: default weights");
        assert_eq!(b.detail, a.detail, "{what}: the face's Detail");
        assert_eq!(b.detail, Some(crate::asset::Detail { first_index: a.detail.unwrap().first_index, last_lod: 1 }));
        // The mesh goes on the node `mesh_node` added (or that the exporter appends): one
        // node more than the built-in's joints either way.
        assert_eq!(r.skeleton.nodes.len(), plain.skeleton.nodes.len() + 1, "{what}");
        assert_eq!(r.clips.len(), model.clips.len());
        for (x, y) in model.clips.iter().zip(&r.clips) {
            assert_same_channels(x, y, &r, b.source_node);
        }
    }
}

#[test]
fn animated_morph_cube_round_trips() {
    let mut m = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    let node = m.clips[0].morph_weights[0].node;
    m.clips.push(weights_clip("w_step", node, 2, Interpolation::Step));
    m.clips.push(weights_clip("w_cubic", node, 2, Interpolation::CubicSpline));
    let r = reimport(&m, "cube");
    assert_eq!(r.primitives.len(), m.primitives.len());
    for (a, b) in m.primitives.iter().zip(&r.primitives) {
        assert_same_targets(&a.morphs, &b.morphs, "cube");
        assert_eq!(b.morph_weights, a.morph_weights);
    }
    let p = &r.primitives[0];
    assert_eq!(p.morphs.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["thin", "angle"]);
    assert!(p.morphs.iter().all(|t| !t.normals.is_empty() && !t.tangents.is_empty()), "NORMAL and TANGENT deltas");
    assert_eq!(r.clips.len(), 3);
    assert_eq!(r.clips[0].morph_weights[0].interpolation, Interpolation::Linear);
    for (x, y) in m.clips.iter().zip(&r.clips) {
        assert_same_channels(x, y, &r, p.source_node);
    }
}

#[test]
fn a_target_that_moves_nothing_is_written_as_zeros_and_comes_back_empty() {
    let mut m = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    m.primitives[0].morphs[1] = MorphTarget { name: "still".into(), ..Default::default() };
    check_gltf_crate(&m);
    let r = reimport(&m, "cube-still");
    assert_same_targets(&m.primitives[0].morphs, &r.primitives[0].morphs, "cube-still");
}

#[test]
fn written_files_pass_gltf_validation_and_its_readers_agree() {
    check_gltf_crate(&with_weight_clips(builtin::build_humanoid()));
    let mut cube = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    let node = cube.clips[0].morph_weights[0].node;
    cube.clips.push(weights_clip("w_cubic", node, 2, Interpolation::CubicSpline));
    check_gltf_crate(&cube);
}

fn chunks(b: &[u8]) -> (Value, Vec<u8>) {
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + len]).unwrap();
    let at = 20 + len;
    let bin_len = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    (json, b[at + 8..at + 8 + bin_len].to_vec())
}

/// `m`'s GLB through `gltf::Gltf::from_slice` (which validates the document) and
/// `gltf::import_slice`; then, per primitive, the `gltf` crate's morph-target reader gives
/// each target's deltas densely and they equal `m`'s sparse ones with zeros elsewhere; each
/// target accessor is sparse (no bufferView) with strictly ascending indices below the
/// vertex count, POSITION has min/max bounding it; the mesh's `weights` and
/// `extras.targetNames` have one entry per target; every `weights` channel's output has
/// keys x targets (x 3 for CUBICSPLINE) values equal to `m`'s.
fn check_gltf_crate(m: &Model) {
    let bytes = to_glb_bytes(m);
    gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: gltf validation: {e}", m.source));
    let (doc, buffers, _) = gltf::import_slice(&bytes).expect("gltf::import_slice");
    let (json, bin) = chunks(&bytes);
    let view_ints = |view: usize, ct: u64, count: usize| -> Vec<u32> {
        let v = &json["bufferViews"][view];
        let off = v["byteOffset"].as_u64().unwrap() as usize;
        let b = &bin[off..off + v["byteLength"].as_u64().unwrap() as usize];
        match ct {
            5123 => b.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]]) as u32).take(count).collect(),
            5125 => b.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).take(count).collect(),
            _ => panic!("sparse index type {ct}"),
        }
    };
    let mut seen = 0;
    for mesh in doc.meshes() {
        let counts: Vec<usize> = mesh.primitives().map(|p| p.morph_targets().count()).collect();
        let targets = counts[0];
        assert!(counts.iter().all(|&c| c == targets), "every primitive of a mesh has the same targets");
        if targets == 0 {
            continue;
        }
        assert_eq!(mesh.weights().map(<[f32]>::len), Some(targets));
        let names = &json["meshes"][mesh.index()]["extras"]["targetNames"];
        assert_eq!(names.as_array().map(Vec::len), Some(targets));
        for gp in mesh.primitives() {
            let n = gp.get(&gltf::Semantic::Positions).unwrap().count();
            let p = m.primitives.iter().find(|p| p.positions.len() == n && p.morphs.len() == targets).unwrap();
            seen += 1;
            let reader = gp.reader(|b| Some(&buffers[b.index()]));
            for (k, (pos, nrm, tan)) in reader.read_morph_targets().enumerate() {
                let t = &p.morphs[k];
                assert_eq!(names[k], t.name.as_str());
                let dense = |d: &[Vec3]| {
                    let mut out = vec![Vec3::ZERO; n];
                    for (&v, &x) in t.vertices.iter().zip(d) {
                        out[v as usize] = x;
                    }
                    bits3(&out)
                };
                let got = |it: Option<gltf::mesh::util::ReadPositions>| {
                    it.map(|i| bits3(&i.map(Vec3::from).collect::<Vec<_>>()))
                };
                assert_eq!(got(pos), Some(dense(&t.positions)), "target {k} POSITION");
                let nrm = nrm.map(|i| bits3(&i.map(Vec3::from).collect::<Vec<_>>()));
                assert_eq!(nrm, (!t.normals.is_empty()).then(|| dense(&t.normals)), "target {k} NORMAL");
                let tan = tan.map(|i| bits3(&i.map(Vec3::from).collect::<Vec<_>>()));
                assert_eq!(tan, (!t.tangents.is_empty()).then(|| dense(&t.tangents)), "target {k} TANGENT");
            }
            for (k, target) in
                json["meshes"][mesh.index()]["primitives"][gp.index()]["targets"].as_array().unwrap().iter().enumerate()
            {
                let t = &p.morphs[k];
                for (attr, acc) in target.as_object().unwrap() {
                    let a = &json["accessors"][acc.as_u64().unwrap() as usize];
                    assert_eq!(a["count"].as_u64(), Some(n as u64));
                    assert!(a.get("bufferView").is_none(), "target {k} {attr}: sparse, no bufferView");
                    let s = &a["sparse"];
                    let count = s["count"].as_u64().unwrap() as usize;
                    // A target that moves nothing substitutes one zero at vertex 0.
                    assert_eq!(count, t.vertices.len().max(1));
                    let idx = &s["indices"];
                    let iv = view_ints(
                        idx["bufferView"].as_u64().unwrap() as usize,
                        idx["componentType"].as_u64().unwrap(),
                        count,
                    );
                    assert!(iv.windows(2).all(|w| w[0] < w[1]) && iv.iter().all(|&i| (i as usize) < n));
                    if t.vertices.is_empty() {
                        assert_eq!(iv, [0]);
                    }
                    if attr == "POSITION" {
                        let (lo, hi) = (&a["min"], &a["max"]);
                        for c in 0..3 {
                            let (lo, hi) = (lo[c].as_f64().unwrap() as f32, hi[c].as_f64().unwrap() as f32);
                            let all = t.positions.iter().map(|d| d[c]).chain(std::iter::once(0.0));
                            assert!(all.clone().all(|x| lo <= x && x <= hi), "target {k} POSITION bounds");
                        }
                    }
                }
            }
        }
    }
    assert_eq!(seen, m.primitives.iter().filter(|p| !p.morphs.is_empty()).count(), "every morphed primitive written");
    let mut channels = 0;
    for (a, clip) in doc.animations().zip(&m.clips) {
        let weights: Vec<_> =
            a.channels().filter(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights).collect();
        assert_eq!(weights.len(), clip.morph_weights.len());
        for (g, ch) in weights.iter().zip(&clip.morph_weights) {
            let targets = g.target().node().mesh().unwrap().primitives().next().unwrap().morph_targets().count();
            let per = if g.sampler().interpolation() == gltf::animation::Interpolation::CubicSpline { 3 } else { 1 };
            let r = g.reader(|b| Some(&buffers[b.index()]));
            let keys = r.read_inputs().unwrap().count();
            let gltf::animation::util::ReadOutputs::MorphTargetWeights(w) = r.read_outputs().unwrap() else {
                panic!("weights channel output")
            };
            let w: Vec<f32> = w.into_f32().collect();
            assert_eq!(w.len(), keys * targets * per, "output = keys x targets (x 3 for CUBICSPLINE)");
            assert_eq!(w, ch.values);
            channels += 1;
        }
    }
    assert_eq!(channels, m.clips.iter().map(|c| c.morph_weights.len()).sum::<usize>());
}

#[test]
fn malformed_detail_extras_is_a_one_line_error() {
    let (mut json, bin) = chunks(&to_glb_bytes(&builtin::build_humanoid()));
    json["meshes"][0]["primitives"][0]["extras"]["hordeDetail"]["firstIndex"] = serde_json::json!(4);
    let bytes = crate::asset::export::glb_container(&json, &bin);
    let e = import_bytes(Path::new("bad-detail.glb"), &bytes).expect_err("refused").to_string();
    assert!(e.starts_with("bad-detail.glb: primitive 0 of mesh 0"), "{e}");
    assert!(e.contains("hordeDetail") && e.contains("triangle boundary") && !e.contains('\n'), "{e}");
}

/// Two skinned primitives on one skin with different targets (the built-in's face, and a copy
/// from another node with only its first 3 units) need two glTF meshes (a mesh's primitives
/// share their targets); each weight channel goes to its own mesh's node.
#[test]
fn skinned_primitives_with_different_targets_get_their_own_meshes() {
    let mut m = with_weight_clips(builtin::build_humanoid());
    let mut other = m.primitives[0].clone();
    other.source_node = 99;
    other.morphs.truncate(3);
    other.morph_weights = vec![0.5, 0.0, 1.0];
    m.primitives.push(other);
    let node = mesh_node(&mut m, 99);
    m.clips.push(weights_clip("other", node, 3, Interpolation::Linear));
    m.validate().expect("test model");
    check_gltf_crate(&m);
    let (json, _) = chunks(&to_glb_bytes(&m));
    assert_eq!(json["meshes"].as_array().unwrap().len(), 2);
    let r = reimport(&m, "two meshes");
    assert_eq!(r.primitives.len(), 2);
    assert_ne!(r.primitives[0].source_node, r.primitives[1].source_node);
    for (a, b) in m.primitives.iter().zip(&r.primitives) {
        assert_same_targets(&a.morphs, &b.morphs, "two meshes");
        assert_eq!(b.morph_weights, a.morph_weights);
    }
    for (i, (x, y)) in m.clips.iter().zip(&r.clips).enumerate() {
        let p = if i + 1 == m.clips.len() { 1 } else { 0 };
        if !x.morph_weights.is_empty() {
            assert_same_channels(x, y, &r, r.primitives[p].source_node);
        }
    }
}
