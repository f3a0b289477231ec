//! Writing a [`Model`] as a glTF 2.0 binary (`.glb`).
//!
//! Layout of the file: skeleton node `i` is glTF node `i` (same names and rest transforms,
//! children arrays rebuilt from the parents); one extra root node per skin that skinned
//! primitives use carries that mesh and skin. Rigid primitives become a mesh on the node of
//! their palette entry. Every accessor has its own tightly packed bufferView (no byteStride),
//! textures are embedded as PNG. The material's metallic factor is written as 0 (the runtime
//! model has no metallic / roughness; glTF's default metallic of 1 would look like chrome).
//! Morph targets, morph-weight channels and [`super::Detail`] are written by `export_morph`.

use super::{ChannelPath, Interpolation, Model, PaletteEntry, Primitive};
use glam::{Vec3, Vec4};
use serde_json::{json, Map, Value};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;

const FLOAT: u32 = 5126;
const U16: u32 = 5123;
const U32: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

#[path = "export_morph.rs"]
mod morph;
pub use morph::mesh_node;
pub(crate) use morph::DETAIL_EXTRAS;

/// Write `model` to `path` as GLB. Goes through a temporary file in the same directory and a
/// rename, so a failure never leaves a partial file at `path`.
pub fn write_glb(model: &Model, path: &Path) -> std::io::Result<()> {
    let bytes = to_glb_bytes(model);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The GLB file of `model`: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded).
pub fn to_glb_bytes(model: &Model) -> Vec<u8> {
    let mut bin = Bin::default();
    let doc = document(model, &mut bin);
    glb_container(&doc, &bin.data)
}

/// A GLB container of a glTF JSON document and its binary chunk: the 12-byte header, the JSON
/// chunk padded with spaces and the BIN chunk padded with zeros to 4 bytes.
pub fn glb_container(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).expect("JSON of plain values");
    json.resize(json.len().div_ceil(4) * 4, b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    for w in [2, total as u32, json.len() as u32] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// The binary chunk being built, with its bufferViews and accessors.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    /// Append bytes as a new bufferView (4-byte aligned, as every component type needs).
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        let offset = self.data.len();
        self.data.extend_from_slice(bytes);
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.views.push(v);
        self.views.len() - 1
    }

    /// An accessor over a fresh bufferView; `comps` floats per element of glTF type `ty`.
    fn floats(&mut self, data: &[f32], ty: &str, comps: usize, target: Option<u32>, bounds: bool) -> usize {
        let view = self.view(bytemuck::cast_slice(data), target);
        let count = data.len() / comps;
        let mut a = json!({"bufferView": view, "componentType": FLOAT, "count": count, "type": ty});
        if bounds && count > 0 {
            let (mut lo, mut hi) = (vec![f32::INFINITY; comps], vec![f32::NEG_INFINITY; comps]);
            for e in data.chunks(comps) {
                for k in 0..comps {
                    lo[k] = lo[k].min(e[k]);
                    hi[k] = hi[k].max(e[k]);
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// An integer accessor (u16 or u32 components) of glTF type `ty`.
    fn ints(&mut self, data: &[u32], ty: &str, comps: usize, wide: bool, target: Option<u32>) -> usize {
        let view = if wide {
            self.view(bytemuck::cast_slice(data), target)
        } else {
            let narrow: Vec<u16> = data.iter().map(|&v| v as u16).collect();
            self.view(bytemuck::cast_slice(&narrow), target)
        };
        let ct = if wide { U32 } else { U16 };
        let count = data.len() / comps;
        self.accessors.push(json!({"bufferView": view, "componentType": ct, "count": count, "type": ty}));
        self.accessors.len() - 1
    }
}

/// The whole JSON document; fills `bin` as it goes.
fn document(model: &Model, bin: &mut Bin) -> Value {
    let mut nodes = skeleton_nodes(model);
    let (meshes, morph_nodes) = meshes(model, bin, &mut nodes);
    let skins = skins(model, bin);
    let animations: Vec<Value> = model.clips.iter().map(|c| animation(model, c, &morph_nodes, bin)).collect();
    let (images, textures) = images(model, bin);
    let materials: Vec<Value> = model.materials.iter().map(material).collect();
    let roots: Vec<usize> = (0..nodes.len()).filter(|&i| !is_child(&nodes, i)).collect();
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "horde export"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "buffers": [{"byteLength": bin.data.len()}],
    });
    let o = doc.as_object_mut().expect("object");
    let mut put = |k: &str, v: Vec<Value>| {
        if !v.is_empty() {
            o.insert(k.into(), Value::Array(v));
        }
    };
    put("meshes", meshes);
    put("skins", skins);
    put("animations", animations);
    put("materials", materials);
    put("images", images);
    if !textures.is_empty() {
        put("textures", textures);
        // Trilinear, repeating: what the renderer samples with.
        put("samplers", vec![json!({"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497})]);
    }
    put("bufferViews", std::mem::take(&mut bin.views));
    put("accessors", std::mem::take(&mut bin.accessors));
    doc
}

fn is_child(nodes: &[Value], i: usize) -> bool {
    nodes.iter().any(|n| n["children"].as_array().is_some_and(|c| c.iter().any(|v| v.as_u64() == Some(i as u64))))
}

/// One glTF node per skeleton node: name, non-default TRS, children.
fn skeleton_nodes(model: &Model) -> Vec<Value> {
    let sk = &model.skeleton;
    let mut nodes: Vec<Value> = sk
        .nodes
        .iter()
        .map(|n| {
            let mut v = json!({"name": n.name});
            let r = n.rest;
            if r.translation != Vec3::ZERO {
                v["translation"] = json!(r.translation.to_array());
            }
            if r.rotation != glam::Quat::IDENTITY {
                v["rotation"] = json!(r.rotation.to_array());
            }
            if r.scale != Vec3::ONE {
                v["scale"] = json!(r.scale.to_array());
            }
            v
        })
        .collect();
    for (i, n) in sk.nodes.iter().enumerate() {
        if let Some(p) = n.parent {
            let c = nodes[p as usize].as_object_mut().expect("object").entry("children").or_insert(json!([]));
            c.as_array_mut().expect("array").push(json!(i));
        }
    }
    nodes
}

/// Where a primitive goes: the skin it is bound to, or the node it rigidly follows.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Binding {
    Skin(u32),
    Rigid(u32),
}

fn binding(model: &Model, p: &Primitive) -> Binding {
    let entry = p.joints.first().map_or(0, |j| j[0] as usize);
    match model.skeleton.palette.get(entry) {
        Some(PaletteEntry::Joint { skin, .. }) => Binding::Skin(*skin),
        Some(PaletteEntry::Rigid { node }) => Binding::Rigid(*node),
        None => Binding::Rigid(0),
    }
}

/// What primitives share a glTF mesh: the binding, and for skinned primitives with morph
/// targets the node they came from and their target count (every primitive of a glTF mesh has
/// the same targets, and a `weights` channel animates one node's). Rigid primitives go on
/// their palette node, which holds one mesh, so they are never split.
type Group = (Binding, Option<(usize, usize)>);

fn group(model: &Model, p: &Primitive) -> Group {
    let b = binding(model, p);
    let morphs = (matches!(b, Binding::Skin(_)) && !p.morphs.is_empty()).then_some((p.source_node, p.morphs.len()));
    (b, morphs)
}

/// Morphed primitives' source node -> the glTF nodes their meshes are on, with the mesh's
/// target count (what a morph-weights channel on that source node targets).
type MorphNodes = HashMap<usize, Vec<(usize, usize)>>;

/// One mesh per [`Group`]. Skinned meshes go on a new root node with `mesh` and `skin`, or,
/// for morphed ones, on the skeleton node they came from when there is one and it is no
/// joint ([`mesh_node`] adds it to the built-in); rigid meshes are set on their node
/// (appending a root node if the model has no nodes).
fn meshes(model: &Model, bin: &mut Bin, nodes: &mut Vec<Value>) -> (Vec<Value>, MorphNodes) {
    let mut groups: BTreeMap<Group, Vec<&Primitive>> = BTreeMap::new();
    for p in &model.primitives {
        groups.entry(group(model, p)).or_default().push(p);
    }
    let joints = model.skeleton.joint_mask();
    let mut meshes = Vec::new();
    let mut morph_nodes = MorphNodes::new();
    for ((b, morph_key), prims) in groups {
        let skin = match b {
            Binding::Skin(s) => Some(&model.skeleton.skins[s as usize]),
            Binding::Rigid(_) => None,
        };
        let targets = prims.iter().map(|p| p.morphs.len()).max().unwrap_or(0);
        let body: Vec<Value> = prims.iter().map(|p| primitive(model, p, skin.is_some(), targets, bin)).collect();
        let m = meshes.len();
        let node = match b {
            Binding::Skin(s) => {
                let name = format!("{}_mesh", skin.map_or("skin", |k| k.name.as_str()));
                let mut mesh = json!({"name": name, "primitives": body});
                morph::mesh_fields(&prims, targets, &mut mesh);
                meshes.push(mesh);
                let own = morph_key.and_then(|(src, _)| {
                    let i = model.skeleton.nodes.iter().position(|n| n.source_node == src)?;
                    (!joints[i] && nodes[i].get("mesh").is_none()).then_some(i)
                });
                match own {
                    Some(i) => {
                        nodes[i]["mesh"] = json!(m);
                        nodes[i]["skin"] = json!(s);
                        i
                    }
                    None => {
                        nodes.push(json!({"name": name, "mesh": m, "skin": s}));
                        nodes.len() - 1
                    }
                }
            }
            Binding::Rigid(n) => {
                let mut mesh = json!({"primitives": body});
                morph::mesh_fields(&prims, targets, &mut mesh);
                meshes.push(mesh);
                if nodes.is_empty() {
                    nodes.push(json!({"name": "mesh"}));
                }
                let last = nodes.len() - 1;
                let at = (n as usize).min(last);
                nodes[at]["mesh"] = json!(m);
                at
            }
        };
        if targets > 0 {
            for p in &prims {
                let v = morph_nodes.entry(p.source_node).or_default();
                if !v.contains(&(node, targets)) {
                    v.push((node, targets));
                }
            }
        }
    }
    (meshes, morph_nodes)
}

/// A primitive's attributes and indices, its `targets` (padded to the mesh's `targets`) and
/// its [`super::Detail`]. Skinned joints are converted from palette indices to the skin's
/// joint indices.
fn primitive(model: &Model, p: &Primitive, skinned: bool, targets: usize, bin: &mut Bin) -> Value {
    let n = p.positions.len();
    let mut attr = Map::new();
    let pos: Vec<f32> = p.positions.iter().flat_map(|v| v.to_array()).collect();
    attr.insert("POSITION".into(), json!(bin.floats(&pos, "VEC3", 3, Some(ARRAY_BUFFER), true)));
    if p.normals.len() == n {
        let v: Vec<f32> = p.normals.iter().flat_map(|v| v.to_array()).collect();
        attr.insert("NORMAL".into(), json!(bin.floats(&v, "VEC3", 3, Some(ARRAY_BUFFER), false)));
    }
    if p.tangents.len() == n {
        let v: Vec<f32> = p.tangents.iter().flat_map(|v| v.to_array()).collect();
        attr.insert("TANGENT".into(), json!(bin.floats(&v, "VEC4", 4, Some(ARRAY_BUFFER), false)));
    }
    if p.uvs.len() == n {
        let v: Vec<f32> = p.uvs.iter().flat_map(|v| v.to_array()).collect();
        attr.insert("TEXCOORD_0".into(), json!(bin.floats(&v, "VEC2", 2, Some(ARRAY_BUFFER), false)));
    }
    if skinned && p.joints.len() == n && p.weights.len() == n {
        let pal = &model.skeleton.palette;
        let joint = |e: u16| match pal.get(e as usize) {
            Some(PaletteEntry::Joint { joint, .. }) => *joint,
            _ => 0,
        };
        // JOINTS_1 / WEIGHTS_1 only when some vertex has more than 4 influences.
        let sets = if p.influences() > 4 { 2 } else { 1 };
        for set in 0..sets {
            let r = 4 * set..4 * set + 4;
            let j: Vec<u32> = p.joints.iter().flat_map(|v| v[r.clone()].iter().map(|&e| joint(e))).collect();
            let w: Vec<f32> = p.weights.iter().flat_map(|v| v[r.clone()].iter().copied()).collect();
            attr.insert(format!("JOINTS_{set}"), json!(bin.ints(&j, "VEC4", 4, false, Some(ARRAY_BUFFER))));
            attr.insert(format!("WEIGHTS_{set}"), json!(bin.floats(&w, "VEC4", 4, Some(ARRAY_BUFFER), false)));
        }
    }
    let wide = n > u16::MAX as usize;
    let idx = bin.ints(&p.indices, "SCALAR", 1, wide, Some(ELEMENT_ARRAY_BUFFER));
    let mut v = json!({"attributes": attr, "indices": idx, "mode": 4});
    if p.material < model.materials.len() {
        v["material"] = json!(p.material);
    }
    if targets > 0 {
        v["targets"] = json!(morph::targets(p, targets, bin));
    }
    if let Some(e) = morph::detail_extras(p) {
        v["extras"] = e;
    }
    v
}

/// One glTF skin per model skin; `skeleton` is the joints' deepest common ancestor.
fn skins(model: &Model, bin: &mut Bin) -> Vec<Value> {
    let sk = &model.skeleton;
    let chain = |mut n: u32| {
        let mut c = vec![n];
        while let Some(p) = sk.nodes[n as usize].parent {
            c.push(p);
            n = p;
        }
        c.reverse();
        c
    };
    sk.skins
        .iter()
        .map(|s| {
            let m: Vec<f32> = s.inverse_bind.iter().flat_map(|m| m.to_cols_array()).collect();
            let ibm = bin.floats(&m, "MAT4", 16, None, false);
            let mut v = json!({"name": s.name, "joints": s.joints, "inverseBindMatrices": ibm});
            let mut common = s.joints.first().map(|&j| chain(j)).unwrap_or_default();
            for &j in &s.joints {
                let c = chain(j);
                let k = common.iter().zip(&c).take_while(|(a, b)| a == b).count();
                common.truncate(k);
            }
            if let Some(root) = common.last() {
                v["skeleton"] = json!(root);
            }
            v
        })
        .collect()
}

/// One animation: a sampler per channel (times with min/max, values as given), then the
/// morph-weight channels, on the nodes [`meshes`] put the animated primitives on (a channel
/// whose node has no morphed primitive with its target count is left out: `Model::validate`
/// refuses such a model).
fn animation(model: &Model, clip: &super::Clip, morph_nodes: &MorphNodes, bin: &mut Bin) -> Value {
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (i, ch) in clip.channels.iter().enumerate() {
        let input = bin.floats(&ch.times, "SCALAR", 1, None, true);
        let (ty, comps, path) = match ch.path {
            ChannelPath::Translation => ("VEC3", 3, "translation"),
            ChannelPath::Rotation => ("VEC4", 4, "rotation"),
            ChannelPath::Scale => ("VEC3", 3, "scale"),
        };
        let vals: Vec<f32> = ch.values.iter().flat_map(|v: &Vec4| v.to_array()[..comps].to_vec()).collect();
        let output = bin.floats(&vals, ty, comps, None, false);
        let interp = match ch.interpolation {
            Interpolation::Step => "STEP",
            Interpolation::Linear => "LINEAR",
            Interpolation::CubicSpline => "CUBICSPLINE",
        };
        samplers.push(json!({"input": input, "output": output, "interpolation": interp}));
        channels.push(json!({"sampler": i, "target": {"node": ch.node, "path": path}}));
    }
    for ch in &clip.morph_weights {
        let src = model.skeleton.nodes.get(ch.node as usize).map(|n| n.source_node);
        let on = src.and_then(|s| morph_nodes.get(&s)).map(Vec::as_slice).unwrap_or_default();
        let nodes: Vec<usize> = on.iter().filter(|&&(_, t)| t == ch.targets as usize).map(|&(n, _)| n).collect();
        morph::weights_channel(ch, &nodes, bin, &mut samplers, &mut channels);
    }
    let mut v = json!({"samplers": samplers, "channels": channels});
    if let Some(n) = &clip.name {
        v["name"] = json!(n);
    }
    v
}

fn material(m: &super::Material) -> Value {
    let mut pbr = json!({"baseColorFactor": m.base_color.to_array(), "metallicFactor": 0.0, "roughnessFactor": 1.0});
    if let Some(t) = m.base_color_texture {
        pbr["baseColorTexture"] = json!({"index": t});
    }
    let mut v = json!({"name": m.name, "pbrMetallicRoughness": pbr});
    if let Some(t) = m.normal_texture {
        v["normalTexture"] = json!({"index": t, "scale": m.normal_scale});
    }
    v
}

/// Images as embedded PNGs and one texture per image, all with sampler 0.
fn images(model: &Model, bin: &mut Bin) -> (Vec<Value>, Vec<Value>) {
    let mut images = Vec::new();
    let mut textures = Vec::new();
    for (i, t) in model.textures.iter().enumerate() {
        let view = bin.view(&png(t), None);
        images.push(json!({"name": t.name, "bufferView": view, "mimeType": "image/png"}));
        textures.push(json!({"source": i, "sampler": 0}));
    }
    (images, textures)
}

fn png(t: &super::Texture) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::write_buffer_with_format(
        &mut out,
        &t.rgba,
        t.width,
        t.height,
        image::ExtendedColorType::Rgba8,
        image::ImageFormat::Png,
    )
    .expect("PNG encoding of an in-memory RGBA8 image");
    out.into_inner()
}

#[cfg(test)]
#[path = "export_tests.rs"]
mod tests;
