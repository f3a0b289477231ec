//! Shared test helpers: asset paths, a validated Vulkan context.
#![allow(dead_code)]

pub mod cli;
pub mod oracle;

use horde::gpu::{Context, ContextOptions};
use std::path::PathBuf;
use std::sync::Arc;

/// Path of a shared test asset, `../shared/assets/gltf/<rel>` from the repo root. Panics with
/// the place it looked when the file is missing (a missing asset is a failure, not a skip).
pub fn asset(rel: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf").join(rel);
    assert!(
        p.is_file(),
        "test asset missing: looked for {} (the shared assets must sit beside the repo as ../shared)",
        p.display()
    );
    p.to_string_lossy().into_owned()
}

/// The skinned assets every GPU-vs-oracle test covers.
pub const SKINNED: &[&str] = &[
    "Fox/Fox.glb",
    "CesiumMan/CesiumMan.glb",
    "RiggedFigure/RiggedFigure.glb",
    "RiggedSimple/RiggedSimple.glb",
    "SimpleSkin/SimpleSkin.gltf",
    "Gobot/Gobot.glb",
];

/// A context with validation on (when the layer is installed). Tests must end with
/// [`finish`] so leaks and validation messages fail them.
pub fn context() -> Arc<Context> {
    context_with_storage_range(None)
}

/// [`context`], behaving as if the device's maxStorageBufferRange were `bytes` (the test hook
/// that makes the renderer split small crowds into chunks).
pub fn context_with_storage_range(bytes: Option<u64>) -> Arc<Context> {
    let opts =
        ContextOptions { device: std::env::var("HORDE_DEVICE").ok(), validate: true, storage_range_override: bytes };
    match Context::new(&opts) {
        Ok(c) => {
            if !c.validation_enabled {
                eprintln!("note: VK_LAYER_KHRONOS_validation not installed; running without validation");
            }
            c
        }
        Err(e) => panic!("no Vulkan device for the GPU tests: {e} (run tools/setup-vulkan.sh)"),
    }
}

/// Shut down; fails on leaked allocations or any validation message.
pub fn finish(ctx: Arc<Context>) {
    if let Err(e) = Context::finish(ctx) {
        panic!("GPU shutdown not clean: {e}");
    }
}

/// A GLB's JSON and BIN chunks (the file must be a well-formed GLB with both).
pub fn glb_split(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + len]).unwrap();
    let at = 20 + len;
    let bin_len = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    (json, b[at + 8..at + 8 + bin_len].to_vec())
}

/// A GLB from a JSON value and a BIN chunk, both padded to 4 bytes.
pub fn glb_join(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    horde::asset::export::glb_container(json, bin)
}

/// Joints of [`eight_influence_glb`]'s chain, spacing (m) between them, and vertex rows.
pub const CHAIN_JOINTS: usize = 8;
pub const CHAIN_SPACING: f32 = 0.25;
const CHAIN_ROWS: usize = 29;

/// A hand-built skinned glTF (GLB) with 8 influences per vertex: a chain of 8 joints up +Y, a
/// two-column strip of quads along it, every vertex weighted to all 8 joints by a Gaussian of
/// its distance to each (joints 0-3 in JOINTS_0/WEIGHTS_0, 4-7 in JOINTS_1/WEIGHTS_1, so both
/// sets matter), and a 1 s clip bending every joint about Z (LINEAR) and twisting it about Y.
/// Written by hand, not by horde's exporter, so that the importer's JOINTS_1 path is checked
/// against the spec rather than against itself.
pub fn eight_influence_glb() -> Vec<u8> {
    use serde_json::json;
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add = |bin: &mut Vec<u8>, bytes: &[u8], acc: serde_json::Value| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        let mut a = acc;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let u16s = |v: &[u16]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let height = CHAIN_SPACING * (CHAIN_JOINTS - 1) as f32 + 0.2;
    let (mut pos, mut j0, mut w0, mut j1, mut w1) = (vec![], vec![], vec![], vec![], vec![]);
    for r in 0..CHAIN_ROWS {
        let y = height * r as f32 / (CHAIN_ROWS - 1) as f32;
        let g: Vec<f32> = (0..CHAIN_JOINTS)
            .map(|k| {
                let d = (y - CHAIN_SPACING * k as f32) / 0.3;
                (-d * d).exp() + 1e-3
            })
            .collect();
        let sum: f32 = g.iter().sum();
        for x in [-0.1f32, 0.1] {
            pos.extend_from_slice(&[x, y, 0.0]);
            j0.extend_from_slice(&[0u16, 1, 2, 3]);
            j1.extend_from_slice(&[4u16, 5, 6, 7]);
            w0.extend(g[..4].iter().map(|w| w / sum));
            w1.extend(g[4..].iter().map(|w| w / sum));
        }
    }
    let n = pos.len() / 3;
    let mut idx: Vec<u16> = Vec::new();
    for r in 0..CHAIN_ROWS as u16 - 1 {
        let (a, b, c, d) = (2 * r, 2 * r + 1, 2 * r + 2, 2 * r + 3);
        idx.extend_from_slice(&[a, b, d, a, d, c]);
    }
    let p_acc = add(
        &mut bin,
        &f32s(&pos),
        json!({"componentType": 5126, "count": n, "type": "VEC3", "min": [-0.1, 0.0, 0.0], "max": [0.1, height, 0.0]}),
    );
    let j0_acc = add(&mut bin, &u16s(&j0), json!({"componentType": 5123, "count": n, "type": "VEC4"}));
    let w0_acc = add(&mut bin, &f32s(&w0), json!({"componentType": 5126, "count": n, "type": "VEC4"}));
    let j1_acc = add(&mut bin, &u16s(&j1), json!({"componentType": 5123, "count": n, "type": "VEC4"}));
    let w1_acc = add(&mut bin, &f32s(&w1), json!({"componentType": 5126, "count": n, "type": "VEC4"}));
    let i_acc = add(&mut bin, &u16s(&idx), json!({"componentType": 5123, "count": idx.len(), "type": "SCALAR"}));
    let ibm: Vec<f32> = (0..CHAIN_JOINTS)
        .flat_map(|k| {
            let mut m = [0.0f32; 16];
            m[0] = 1.0;
            m[5] = 1.0;
            m[10] = 1.0;
            m[15] = 1.0;
            m[13] = -CHAIN_SPACING * k as f32;
            m
        })
        .collect();
    let ibm_acc = add(&mut bin, &f32s(&ibm), json!({"componentType": 5126, "count": CHAIN_JOINTS, "type": "MAT4"}));
    let t_acc = add(
        &mut bin,
        &f32s(&[0.0, 1.0]),
        json!({"componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]}),
    );
    // Bend 0.35 rad about Z and twist 0.5 rad about Y at t = 1.
    let (bz, ty) = (0.35f32 / 2.0, 0.5f32 / 2.0);
    let q = glam::Quat::from_xyzw(0.0, 0.0, bz.sin(), bz.cos()) * glam::Quat::from_xyzw(0.0, ty.sin(), 0.0, ty.cos());
    let r_acc = add(
        &mut bin,
        &f32s(&[0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w]),
        json!({"componentType": 5126, "count": 2, "type": "VEC4"}),
    );
    let mut nodes: Vec<serde_json::Value> = (0..CHAIN_JOINTS)
        .map(|k| {
            let mut nd = json!({"name": format!("j{k}")});
            if k > 0 {
                nd["translation"] = json!([0.0, CHAIN_SPACING, 0.0]);
            }
            if k + 1 < CHAIN_JOINTS {
                nd["children"] = json!([k + 1]);
            }
            nd
        })
        .collect();
    nodes.push(json!({"name": "strip", "mesh": 0, "skin": 0}));
    let channels: Vec<_> =
        (0..CHAIN_JOINTS).map(|k| json!({"sampler": 0, "target": {"node": k, "path": "rotation"}})).collect();
    let doc = json!({
        "asset": {"version": "2.0", "generator": "horde tests (by hand)"},
        "scene": 0,
        "scenes": [{"nodes": [0, CHAIN_JOINTS]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {
            "POSITION": p_acc, "JOINTS_0": j0_acc, "WEIGHTS_0": w0_acc, "JOINTS_1": j1_acc, "WEIGHTS_1": w1_acc
        }, "indices": i_acc}]}],
        "skins": [{"joints": (0..CHAIN_JOINTS).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": 0}],
        "animations": [{"name": "bend", "samplers": [{"input": t_acc, "output": r_acc, "interpolation": "LINEAR"}], "channels": channels}],
        "buffers": [{"byteLength": bin.len().div_ceil(4) * 4}],
        "bufferViews": views,
        "accessors": accessors,
    });
    glb_join(&doc, &bin)
}

/// The 8-influence chain ([`eight_influence_glb`]) with one morph target added by hand: a
/// sparse POSITION accessor moving every fourth vertex by (0.05, 0, 0.02) in bind space, and
/// the mesh's default weight 0.8 (the clip animates joints only, so the default applies).
/// Returns the file, the moved vertices and the delta.
pub fn skinned_morph_glb() -> (Vec<u8>, Vec<u16>, glam::Vec3) {
    use serde_json::Value;
    let (mut j, mut bin) = glb_split(&eight_influence_glb());
    let n = j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize]
        ["count"]
        .as_u64()
        .unwrap() as usize;
    let moved: Vec<u16> = (0..n as u16).step_by(4).collect();
    let delta = glam::Vec3::new(0.05, 0.0, 0.02);
    let mut view = |bytes: Vec<u8>, j: &mut Value| -> usize {
        bin.resize(bin.len().div_ceil(4) * 4, 0);
        let views = j["bufferViews"].as_array_mut().unwrap();
        views.push(serde_json::json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(&bytes);
        views.len() - 1
    };
    let iv = view(moved.iter().flat_map(|i| i.to_le_bytes()).collect(), &mut j);
    let vv = view(moved.iter().flat_map(|_| delta.to_array()).flat_map(|x| x.to_le_bytes()).collect(), &mut j);
    let acc = j["accessors"].as_array().unwrap().len();
    j["accessors"].as_array_mut().unwrap().push(serde_json::json!({"componentType": 5126, "count": n, "type": "VEC3",
        "sparse": {"count": moved.len(), "indices": {"bufferView": iv, "componentType": 5123}, "values": {"bufferView": vv}}}));
    j["meshes"][0]["primitives"][0]["targets"] = serde_json::json!([{"POSITION": acc}]);
    j["meshes"][0]["weights"] = serde_json::json!([0.8]);
    j["buffers"][0]["byteLength"] = bin.len().div_ceil(4).saturating_mul(4).into();
    (glb_join(&j, &bin), moved, delta)
}

/// Frame constants for a camera at `eye` looking at `target` (50 degree vertical field of
/// view, depth 0.1 to 500) on a `w` x `h` target, lit from above: what the cull and impostor
/// tests draw with.
pub fn camera(eye: glam::Vec3, target: glam::Vec3, w: u32, h: u32) -> horde::passes::types::FrameGpu {
    use glam::{Mat4, Vec3};
    let mut f: horde::passes::types::FrameGpu = bytemuck::Zeroable::zeroed();
    let fov = 50f32.to_radians();
    let vp = Mat4::perspective_rh(fov, w as f32 / h as f32, 0.1, 500.0) * Mat4::look_at_rh(eye, target, Vec3::Y);
    f.view_proj = vp.to_cols_array_2d();
    f.camera_pos = eye.extend(1.0).to_array();
    f.light_dir = Vec3::new(0.3, 0.8, 0.5).normalize().extend(0.0).to_array();
    f.light_color = [1.0; 4];
    f.ambient = [0.3; 4];
    f.proj_scale = horde::frame::proj_scale(fov, h);
    f
}

/// Character 0's GPU decision per instance after the last frame, from the visible and
/// impostor lists: culled, a mesh at a LOD, or an impostor (each instance listed once).
pub fn gpu_results(r: &horde::frame::Renderer, n: usize) -> Vec<horde::passes::cull::CullResult> {
    use horde::passes::cull::CullResult;
    let mut out = vec![CullResult::Culled; n];
    for v in r.read_visible().unwrap() {
        assert_eq!(out[v.instance as usize], CullResult::Culled, "instance {} listed twice", v.instance);
        out[v.instance as usize] = CullResult::Visible(v.lod);
    }
    for i in r.read_impostors().unwrap() {
        assert_eq!(out[i as usize], CullResult::Culled, "instance {i} both a mesh and an impostor");
        out[i as usize] = CullResult::Impostor;
    }
    out
}
