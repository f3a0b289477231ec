//! Morph-target import: AnimatedMorphCube (../shared/assets/gltf), small files written here by
//! hand (sparse accessors, node weights, every interpolation), and the malformed cases.

use crate::anim::sample::sample_morph_weights;
use crate::asset::gltf_import::tests::{asset, load};
use crate::asset::{gltf_import::import, Interpolation, Model, MAX_MORPH_TARGETS};
use glam::Vec3;
use serde_json::{json, Value};
use std::path::PathBuf;

/// A GLB from JSON and a BIN chunk (both padded to 4 bytes).
fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    crate::asset::export::glb_container(doc, bin)
}

fn split(b: &[u8]) -> (Value, Vec<u8>) {
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + len]).unwrap();
    let at = 20 + len;
    let bin_len = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    (json, b[at + 8..at + 8 + bin_len].to_vec())
}

/// Buffer views and accessors appended to one BIN chunk.
#[derive(Default)]
struct Bin {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn view(&mut self, bytes: &[u8]) -> usize {
        self.bin.resize(self.bin.len().div_ceil(4) * 4, 0);
        self.views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }
    fn floats(&mut self, v: &[f32], ty: &str) -> usize {
        let view = self.view(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
        let comps = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            _ => 4,
        };
        let mut a = json!({"bufferView": view, "componentType": 5126, "count": v.len() / comps, "type": ty});
        if ty == "SCALAR" {
            a["min"] = json!([v.iter().cloned().fold(f32::INFINITY, f32::min)]);
            a["max"] = json!([v.iter().cloned().fold(f32::NEG_INFINITY, f32::max)]);
        }
        if ty == "VEC3" {
            let c = |k: usize| v.iter().skip(k).step_by(3).cloned();
            a["min"] = json!((0..3).map(|k| c(k).fold(f32::INFINITY, f32::min)).collect::<Vec<_>>());
            a["max"] = json!((0..3).map(|k| c(k).fold(f32::NEG_INFINITY, f32::max)).collect::<Vec<_>>());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }
    /// A VEC3 accessor of `count` zeros with no buffer view, `deltas` substituted sparsely.
    fn sparse_vec3(&mut self, count: usize, deltas: &[(u16, Vec3)]) -> usize {
        let idx = self.view(&deltas.iter().flat_map(|d| d.0.to_le_bytes()).collect::<Vec<u8>>());
        let val =
            self.view(&deltas.iter().flat_map(|d| d.1.to_array()).flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
        self.accessors.push(json!({"componentType": 5126, "count": count, "type": "VEC3", "sparse": {
            "count": deltas.len(),
            "indices": {"bufferView": idx, "componentType": 5123},
            "values": {"bufferView": val}
        }}));
        self.accessors.len() - 1
    }
    fn u16s(&mut self, v: &[u16]) -> usize {
        let view = self.view(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
        self.accessors.push(json!({"bufferView": view, "componentType": 5123, "count": v.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }
}

/// The grid's vertices: 3 x 3 in z = 0, 1 unit apart, normals +Z.
const GRID: usize = 9;

/// A hand-written file: a 3 x 3 grid (mesh node 0, translated by (10, 0, 0)) with two morph
/// targets: "up" moves vertex 4 by +Z (a dense POSITION accessor, zeros elsewhere) and
/// "side" moves vertices 1 and 7 by +X / -X through a sparse accessor with no buffer view.
/// Mesh weights [0.5, 0], node weights `node_weights` when given; one animation "w" of the
/// two weights with `interp` over keys `times` and `values` (per key, as the file stores).
fn grid_glb(node_weights: Option<[f32; 2]>, interp: &str, times: &[f32], values: &[f32]) -> Vec<u8> {
    let mut b = Bin::default();
    let pos: Vec<f32> = (0..GRID).flat_map(|i| [(i % 3) as f32, (i / 3) as f32, 0.0]).collect();
    let nrm: Vec<f32> = (0..GRID).flat_map(|_| [0.0, 0.0, 1.0]).collect();
    let mut up = vec![0.0; GRID * 3];
    up[4 * 3 + 2] = 1.0;
    let p = b.floats(&pos, "VEC3");
    let n = b.floats(&nrm, "VEC3");
    let t0 = b.floats(&up, "VEC3");
    let t1 = b.sparse_vec3(GRID, &[(1, Vec3::X), (7, -Vec3::X)]);
    let mut idx = Vec::new();
    for r in 0..2u16 {
        for c in 0..2u16 {
            let a = r * 3 + c;
            idx.extend_from_slice(&[a, a + 1, a + 4, a, a + 4, a + 3]);
        }
    }
    let i = b.u16s(&idx);
    let input = b.floats(times, "SCALAR");
    let output = b.floats(values, "SCALAR");
    let mut node = json!({"name": "grid", "mesh": 0, "translation": [10.0, 0.0, 0.0]});
    if let Some(w) = node_weights {
        node["weights"] = json!(w);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "horde tests (by hand)"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [node],
        "meshes": [{"name": "grid", "weights": [0.5, 0.0], "extras": {"targetNames": ["up", "side"]},
            "primitives": [{"attributes": {"POSITION": p, "NORMAL": n}, "indices": i,
                "targets": [{"POSITION": t0}, {"POSITION": t1}]}]}],
        "animations": [{"name": "w", "samplers": [{"input": input, "output": output, "interpolation": interp}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}],
        "buffers": [{"byteLength": b.bin.len().div_ceil(4) * 4}],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    glb(&doc, &b.bin)
}

fn temp(name: &str, bytes: &[u8]) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-morph-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(format!("{name}.glb"));
    std::fs::write(&p, bytes).unwrap();
    p
}

fn import_ok(name: &str, bytes: &[u8]) -> Model {
    import(&temp(name, bytes)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The import fails with one line that names the file and contains `needle`.
fn assert_one_line_err(name: &str, bytes: &[u8], needle: &str) {
    let p = temp(name, bytes);
    let e = import(&p).err().unwrap_or_else(|| panic!("{name}: imported without error")).to_string();
    assert!(e.starts_with(&p.display().to_string()), "{name}: path missing from '{e}'");
    assert!(e.contains(needle), "{name}: expected '{needle}' in '{e}'");
    assert!(!e.contains('\n'), "{name}: not one line: '{e}'");
}

const LINEAR_TIMES: [f32; 3] = [0.0, 1.0, 3.0];
const LINEAR_VALUES: [f32; 6] = [0.0, 1.0, 1.0, 0.0, 0.5, -0.5];

#[test]
fn sparse_targets_names_and_default_weights() {
    let m = import_ok("grid", &grid_glb(None, "LINEAR", &LINEAR_TIMES, &LINEAR_VALUES));
    let p = &m.primitives[0];
    assert_eq!(p.morphs.len(), 2);
    assert_eq!((p.morphs[0].name.as_str(), p.morphs[1].name.as_str()), ("up", "side"));
    // Stored sparsely: only the vertices each target moves (the dense accessor's zeros and
    // the sparse accessor's untouched elements are dropped).
    assert_eq!(p.morphs[0].vertices, [4]);
    assert_eq!(p.morphs[0].positions, [Vec3::Z]);
    assert!(p.morphs[0].normals.is_empty() && p.morphs[0].tangents.is_empty());
    assert_eq!(p.morphs[1].vertices, [1, 7]);
    assert_eq!(p.morphs[1].positions, [Vec3::X, -Vec3::X]);
    // No node weights: the mesh's.
    assert_eq!(p.morph_weights, [0.5, 0.0]);
    assert_eq!(p.morph_index("side"), Some(1));
    assert!(p.attributes.iter().any(|a| a == "2 morph targets (3 vertex deltas)"), "{:?}", p.attributes);
    let c = &m.clips[0];
    assert!(c.channels.is_empty() && c.morph_weights.len() == 1);
    let ch = &c.morph_weights[0];
    assert_eq!((ch.node, ch.targets, ch.interpolation), (0, 2, Interpolation::Linear));
    assert_eq!(ch.values, LINEAR_VALUES);
    assert_eq!(c.duration, 3.0);
}

#[test]
fn node_weights_override_the_mesh_weights() {
    let m = import_ok("grid-node", &grid_glb(Some([0.25, 1.0]), "LINEAR", &LINEAR_TIMES, &LINEAR_VALUES));
    assert_eq!(m.primitives[0].morph_weights, [0.25, 1.0]);
    // And the morphed rest shape follows them: vertex 4 up by 0.25, vertices 1 and 7 by +-X.
    let p = crate::anim::morph::morphed(&m.primitives[0], &m.primitives[0].morph_weights);
    assert_eq!(p.positions[4], Vec3::new(1.0, 1.0, 0.25));
    assert_eq!(p.positions[1], Vec3::new(2.0, 0.0, 0.0));
    assert_eq!(p.positions[7], Vec3::new(0.0, 2.0, 0.0));
    assert_eq!(p.positions[0], m.primitives[0].positions[0]);
}

/// Sample a one-channel clip at `t`.
fn at(m: &Model, t: f32) -> [f32; 2] {
    let mut w = [0.0; 2];
    sample_morph_weights(&m.clips[0].morph_weights[0], t, &mut w);
    w
}

#[test]
fn weights_sampled_per_spec_step_linear() {
    let m = import_ok("grid-linear", &grid_glb(None, "LINEAR", &LINEAR_TIMES, &LINEAR_VALUES));
    // At keys: the key's values exactly; between: the straight line; outside: clamped.
    assert_eq!(at(&m, 0.0), [0.0, 1.0]);
    assert_eq!(at(&m, 1.0), [1.0, 0.0]);
    assert_eq!(at(&m, 3.0), [0.5, -0.5]);
    assert_eq!(at(&m, 0.25), [0.25, 0.75]);
    assert_eq!(at(&m, 2.0), [0.75, -0.25]);
    assert_eq!(at(&m, 7.0), [0.5, -0.5]);
    let m = import_ok("grid-step", &grid_glb(None, "STEP", &LINEAR_TIMES, &LINEAR_VALUES));
    assert_eq!(m.clips[0].morph_weights[0].interpolation, Interpolation::Step);
    assert_eq!(at(&m, 0.0), [0.0, 1.0]);
    assert_eq!(at(&m, 0.999), [0.0, 1.0]);
    assert_eq!(at(&m, 1.0), [1.0, 0.0]);
    assert_eq!(at(&m, 2.9), [1.0, 0.0]);
    assert_eq!(at(&m, 3.0), [0.5, -0.5]);
}

#[test]
fn weights_sampled_per_spec_cubic_spline() {
    // Two keys 2 s apart; per key in-tangents (2), values (2), out-tangents (2).
    let times = [1.0, 3.0];
    let values = [9.0, 9.0, 0.0, 1.0, 0.5, -1.0, /* key 1 */ 0.25, 2.0, 1.0, 0.0, 9.0, 9.0];
    let m = import_ok("grid-cubic", &grid_glb(None, "CUBICSPLINE", &times, &values));
    let ch = &m.clips[0].morph_weights[0];
    assert_eq!((ch.interpolation, ch.values.len()), (Interpolation::CubicSpline, 12));
    assert_eq!(at(&m, 0.0), [0.0, 1.0], "before the first key: its value");
    assert_eq!(at(&m, 1.0), [0.0, 1.0]);
    assert_eq!(at(&m, 3.0), [1.0, 0.0]);
    assert_eq!(at(&m, 5.0), [1.0, 0.0], "after the last key: its value");
    // u = 1/2: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8; m0 = dt * out_0, m1 = dt * in_1 (dt = 2).
    // Weight 0: 0/2 + 1/2 + (2 * 0.5 - 2 * 0.25) / 8 = 0.5625.
    // Weight 1: 1/2 + 0/2 + (2 * -1 - 2 * 2) / 8 = -0.25.
    let w = at(&m, 2.0);
    assert!((w[0] - 0.5625).abs() < 1e-6 && (w[1] + 0.25).abs() < 1e-6, "{w:?}");
}

#[test]
fn animated_morph_cube_targets_and_keys() {
    let m = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    let p = &m.primitives[0];
    // No extras.targetNames in this file: the POSITION accessors' names.
    let names: Vec<&str> = p.morphs.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["thin", "angle"]);
    assert_eq!(p.morph_weights, [0.0, 0.0]);
    for t in &p.morphs {
        assert!(!t.vertices.is_empty() && t.vertices.len() < p.positions.len(), "sparse: {}", t.vertices.len());
        assert_eq!(t.normals.len(), t.vertices.len(), "NORMAL deltas kept (the file's normals)");
        assert_eq!(t.tangents.len(), t.vertices.len(), "TANGENT deltas kept (the file's tangents)");
    }
    let ch = &m.clips[0].morph_weights[0];
    assert_eq!((ch.targets, ch.times.len(), ch.interpolation), (2, 127, Interpolation::Linear));
    // The raw output accessor (11) straight from the BIN chunk: at every key time the
    // sampler returns the file's values exactly.
    let (json, bin) = split(&std::fs::read(asset("AnimatedMorphCube/AnimatedMorphCube.glb")).unwrap());
    let raw = |acc: usize| -> Vec<f32> {
        let a = &json["accessors"][acc];
        let v = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let off = v["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0);
        let n = a["count"].as_u64().unwrap();
        (0..n).map(|i| f32::from_le_bytes(bin[(off + 4 * i) as usize..][..4].try_into().unwrap())).collect()
    };
    let (times, out) = (raw(10), raw(11));
    let mut w = [0.0; 2];
    for (k, &t) in times.iter().enumerate() {
        sample_morph_weights(ch, t, &mut w);
        assert_eq!(w, [out[2 * k], out[2 * k + 1]], "key {k} at {t}");
    }
    // Midway between keys 10 and 11: the mean (LINEAR), within an f32 rounding.
    let t = (times[10] + times[11]) / 2.0;
    sample_morph_weights(ch, t, &mut w);
    let want = [(out[20] + out[22]) / 2.0, (out[21] + out[23]) / 2.0];
    assert!((w[0] - want[0]).abs() < 1e-6 && (w[1] - want[1]).abs() < 1e-6, "{w:?} vs {want:?}");
}

/// AnimatedMorphCube with its JSON edited.
fn cube_edited(edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let (mut json, bin) = split(&std::fs::read(asset("AnimatedMorphCube/AnimatedMorphCube.glb")).unwrap());
    edit(&mut json);
    glb(&json, &bin)
}

#[test]
fn malformed_morph_data_gives_one_line_errors() {
    // A target whose accessor count differs from the primitive's vertex count.
    let b = cube_edited(|j| j["accessors"][7]["count"] = 20.into());
    assert_one_line_err("target-count", &b, "morph target 1 POSITION has 20 elements but POSITION has 24");
    // A weights channel whose output count is not keys x targets.
    let b = cube_edited(|j| j["accessors"][11]["count"] = 253.into());
    assert_one_line_err("weights-count", &b, "253 morph weights for 127 keys x 2 targets = 254");
    // CUBICSPLINE needs three per target per key.
    let b = cube_edited(|j| j["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE".into());
    assert_one_line_err("weights-cubic", &b, "254 morph weights for 127 keys x 2 targets x 3");
    // A weights channel on a mesh without targets.
    let b = cube_edited(|j| {
        j["meshes"][0]["primitives"][0].as_object_mut().unwrap().remove("targets");
        j["meshes"][0].as_object_mut().unwrap().remove("weights");
    });
    assert_one_line_err("no-targets", &b, "animates the morph weights of node 0, whose mesh has no morph targets");
    // On a node with no mesh at all.
    let b = cube_edited(|j| {
        j["nodes"].as_array_mut().unwrap().push(json!({"name": "empty"}));
        j["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(1));
        j["animations"][0]["channels"][0]["target"]["node"] = 1.into();
    });
    assert_one_line_err("no-mesh", &b, "morph weights of node 1, which has no mesh");
    // Default weights of the wrong length.
    let b = cube_edited(|j| j["nodes"][0]["weights"] = json!([1.0, 0.0, 0.0]));
    assert_one_line_err("node-weights", &b, "node 0 has 3 morph weights for primitive 0 of mesh 0 'Cube''s 2 targets");
}

#[test]
fn more_targets_than_the_limit_is_an_error() {
    let targets = |n: usize| -> Vec<u8> {
        cube_edited(|j| {
            let t = j["meshes"][0]["primitives"][0]["targets"][0].clone();
            j["meshes"][0]["primitives"][0]["targets"] = Value::Array(vec![t; n]);
            j["meshes"][0]["weights"] = json!(vec![0.0; n]);
            j.as_object_mut().unwrap().remove("animations");
        })
    };
    let m = import_ok("targets-max", &targets(MAX_MORPH_TARGETS));
    assert_eq!(m.primitives[0].morphs.len(), MAX_MORPH_TARGETS);
    let over = MAX_MORPH_TARGETS + 1;
    assert_one_line_err(
        "targets-over",
        &targets(over),
        &format!("has {over} morph targets; the limit is {MAX_MORPH_TARGETS}"),
    );
}

#[test]
fn split_vertices_take_their_file_vertex_delta() {
    // The grid with UVs mirrored at its middle row (v = |y - 1|): the triangles above and
    // below give the middle row's vertices tangents of opposite handedness, so MikkTSpace
    // splits them (as tests/corpus.rs does to SimpleSkin). Vertex 4, which "up" moves, is one.
    let (mut j, mut bin) = split(&grid_glb(None, "LINEAR", &LINEAR_TIMES, &LINEAR_VALUES));
    let uv: Vec<f32> = (0..GRID).flat_map(|i| [(i % 3) as f32 / 2.0, ((i / 3) as f32 - 1.0).abs()]).collect();
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let at = bin.len();
    bin.extend(uv.iter().flat_map(|x| x.to_le_bytes()));
    let views = j["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": uv.len() * 4}));
    let view = views.len() - 1;
    let accs = j["accessors"].as_array_mut().unwrap();
    accs.push(json!({"bufferView": view, "componentType": 5126, "count": GRID, "type": "VEC2"}));
    j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(accs.len() - 1);
    j["buffers"][0]["byteLength"] = bin.len().into();
    let m = import_ok("grid-split", &glb(&j, &bin));
    let p = &m.primitives[0];
    assert!(p.positions.len() > GRID, "MikkTSpace split vertices: {:?}", p.attributes);
    let copies_of = |f: u32| (0..p.positions.len() as u32).filter(move |&v| p.file_vertex_of(v) == f);
    assert!(copies_of(4).count() > 1, "vertex 4 is split");
    // Each target lists every copy of the file vertices it moves, with their deltas.
    let up: Vec<u32> = copies_of(4).collect();
    assert_eq!(p.morphs[0].vertices, up);
    assert!(p.morphs[0].positions.iter().all(|&d| d == Vec3::Z));
    let side: Vec<u32> = {
        let mut v: Vec<u32> = copies_of(1).chain(copies_of(7)).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(p.morphs[1].vertices, side);
    for (e, &v) in p.morphs[1].vertices.iter().enumerate() {
        let want = if p.file_vertex_of(v) == 1 { Vec3::X } else { -Vec3::X };
        assert_eq!(p.morphs[1].positions[e], want, "vertex {v}");
    }
}
