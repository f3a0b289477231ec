//! Importer tests on the sample assets in ../shared/assets/gltf (counts from its README) and
//! on deliberately broken files.

use super::import;
use crate::asset::{AssetError, ChannelPath, Interpolation, Model, PaletteEntry};
use glam::Vec3;
use std::path::{Path, PathBuf};

pub(crate) fn asset(rel: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf").join(rel);
    assert!(p.is_file(), "test asset missing: looked for {}", p.display());
    p
}

pub(crate) fn load(rel: &str) -> Model {
    import(&asset(rel)).unwrap_or_else(|e| panic!("import {rel}: {e}"))
}

fn has_attr(m: &Model, prefix: &str) -> bool {
    m.primitives.iter().all(|p| p.attributes.iter().any(|a| a.starts_with(prefix)))
}

fn clip_names(m: &Model) -> Vec<Option<&str>> {
    m.clips.iter().map(|c| c.name.as_deref()).collect()
}

fn approx(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-3
}

#[test]
fn fox_counts_non_indexed_and_generated_normals() {
    let m = load("Fox/Fox.glb");
    assert_eq!(m.primitives.len(), 1);
    assert_eq!(m.skeleton.skins.len(), 1);
    assert_eq!(m.skeleton.skins[0].joints.len(), 24);
    assert_eq!(m.skeleton.palette.len(), 24);
    let p = &m.primitives[0];
    assert!(p.skinned);
    // Non-indexed: indices made up as 0..n. Tangents may split vertices, so compare the
    // original 1,728 through the split count noted in the attributes.
    assert!(p.attributes.iter().any(|a| a.starts_with("indices (none")), "{:?}", p.attributes);
    assert_eq!(p.indices.len(), 1728);
    assert_eq!(m.vertex_count() - split_count(&m), 1728);
    assert!(has_attr(&m, "NORMAL (generated)") && has_attr(&m, "JOINTS_0 u16"));
    assert_eq!(clip_names(&m), [Some("Survey"), Some("Walk"), Some("Run")]);
    for (c, d) in m.clips.iter().zip([3.417, 0.708, 1.158]) {
        assert!((c.duration - d).abs() < 2e-3, "{:?} {}", c.name, c.duration);
        assert_eq!(c.channels.len(), 21);
    }
    assert_eq!(m.textures.len(), 1);
    assert_eq!(m.materials[p.material].base_color_texture, Some(0));
    assert_outward_unit_normals(&m);
}

/// Generated normals are unit and mostly point away from the mesh centre (winding is CCW).
fn assert_outward_unit_normals(m: &Model) {
    let (lo, hi) = m.bind_bounds();
    let centre = (lo + hi) * 0.5;
    let (mut out, mut all) = (0, 0);
    for p in &m.primitives {
        for (n, v) in p.normals.iter().zip(&p.positions) {
            assert!((n.length() - 1.0).abs() < 1e-4, "normal {n} not unit");
            all += 1;
            out += (n.dot(*v - centre) > 0.0) as usize;
        }
    }
    assert!(out * 10 > all * 7, "only {out} of {all} normals point outwards");
}

/// Vertices added by tangent generation, as noted in the attributes.
fn split_count(m: &Model) -> usize {
    let split = |a: &String| a.strip_prefix("TANGENT (MikkTSpace; ")?.split(' ').next()?.parse::<usize>().ok();
    m.primitives.iter().flat_map(|p| p.attributes.iter().filter_map(split)).sum::<usize>()
}

#[test]
fn cesium_man_unnamed_clip_and_jpeg() {
    let m = load("CesiumMan/CesiumMan.glb");
    assert_eq!(m.vertex_count() - split_count(&m), 3273);
    assert_eq!(m.skeleton.skins[0].joints.len(), 19);
    assert_eq!(clip_names(&m), [None]);
    assert!(approx(m.clips[0].duration, 2.0));
    assert_eq!(m.clips[0].channels.len(), 57);
    assert_eq!(m.find_clip("0"), Some(0));
    let t = &m.textures[0];
    assert_eq!(t.rgba.len(), (t.width * t.height * 4) as usize);
    assert!(t.width > 0 && has_attr(&m, "NORMAL") && has_attr(&m, "TEXCOORD_0 f32"));
}

#[test]
fn rigged_figure_and_simple() {
    let m = load("RiggedFigure/RiggedFigure.glb");
    assert_eq!(m.vertex_count() - split_count(&m), 370);
    assert_eq!(m.skeleton.skins[0].joints.len(), 19);
    assert_eq!(clip_names(&m), [None]);
    assert!(approx(m.clips[0].duration, 1.25) && m.clips[0].channels.len() == 57);
    assert!(m.textures.is_empty());
    let m = load("RiggedSimple/RiggedSimple.glb");
    assert_eq!(m.vertex_count() - split_count(&m), 160);
    assert_eq!(m.skeleton.skins[0].joints.len(), 2);
    assert!(approx(m.clips[0].duration, 2.083) && m.clips[0].channels.len() == 3);
}

#[test]
fn simple_skin_gets_default_material_and_normals() {
    let m = load("SimpleSkin/SimpleSkin.gltf");
    assert_eq!(m.vertex_count() - split_count(&m), 10);
    assert_eq!(m.skeleton.skins[0].joints.len(), 2);
    assert_eq!(m.materials.len(), 1);
    assert_eq!(m.materials[0].name, "default");
    assert_eq!(m.primitives[0].material, 0);
    assert!(has_attr(&m, "NORMAL (generated)") && has_attr(&m, "TEXCOORD_0 (missing"));
    let c = &m.clips[0];
    assert!(c.name.is_none() && approx(c.duration, 5.5));
    assert_eq!(c.channels.len(), 1);
    assert_eq!(c.channels[0].path, ChannelPath::Rotation);
    // Parents precede children: the whole skeleton's order invariant.
    for (i, n) in m.skeleton.nodes.iter().enumerate() {
        assert!(n.parent.is_none_or(|p| (p as usize) < i));
    }
}

#[test]
fn morph_cube_is_rigid_and_imports_targets() {
    let m = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    assert_eq!(m.vertex_count(), 24);
    assert!(!m.has_skin());
    let p = &m.primitives[0];
    assert!(!p.skinned);
    assert_eq!(m.skeleton.palette, [PaletteEntry::Rigid { node: p.joints[0][0] as u32 }]);
    assert!(p.attributes.iter().any(|a| a == "2 morph targets (20 vertex deltas)"), "{:?}", p.attributes);
    assert!(p.attributes.iter().any(|a| a == "TANGENT"));
    assert!(p.weights.iter().all(|w| *w == crate::asset::single_weight()));
    // The only channel animates morph weights (asset::gltf_morph's tests check its keys).
    assert_eq!(clip_names(&m), [Some("Square")]);
    assert!(m.clips[0].channels.is_empty() && approx(m.clips[0].duration, 4.2));
    assert_eq!(m.clips[0].morph_weights.len(), 1);
}

#[test]
fn interpolation_test_u8_indices_and_all_modes() {
    let m = load("InterpolationTest/InterpolationTest.glb");
    assert_eq!(m.primitives.len(), 10);
    assert_eq!(m.vertex_count() - split_count(&m), 220);
    assert!(has_attr(&m, "indices u8"));
    assert_eq!(m.clips.len(), 9);
    for interp in ["Step", "Linear", "CubicSpline"] {
        for path in ["Scale", "Rotation", "Translation"] {
            let name = format!("{interp} {path}");
            assert!(m.find_clip(&name).is_some(), "no clip '{name}' in {:?}", clip_names(&m));
        }
    }
    for c in &m.clips {
        assert!(c.duration > 1.66 && c.duration < 1.71, "{:?} {}", c.name, c.duration);
        assert_eq!(c.channels.len(), 1);
        let ch = &c.channels[0];
        let per_key = if ch.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
        assert_eq!(ch.values.len(), ch.times.len() * per_key);
        let want = c.name.as_deref().unwrap().split(' ').next().unwrap();
        assert_eq!(format!("{:?}", ch.interpolation), want);
    }
}

#[test]
fn gobot_three_primitives_normal_map_u8_joints() {
    let m = load("Gobot/Gobot.glb");
    assert_eq!(m.primitives.len(), 3);
    assert_eq!(m.vertex_count() - split_count(&m), 7001);
    assert_eq!(m.skeleton.skins[0].joints.len(), 25);
    assert!(has_attr(&m, "JOINTS_0 u8") && has_attr(&m, "TANGENT (MikkTSpace"));
    let mat = &m.materials[m.primitives[0].material];
    assert_eq!(mat.name, "GobotMat");
    let nt = mat.normal_texture.expect("Gobot has a normal map");
    assert!(m.textures[nt].width > 0);
    let mut names: Vec<_> = m.clips.iter().map(|c| c.name.clone().unwrap()).collect();
    names.sort();
    let want = ["EdgeGrab", "Fall", "Flip", "Idle", "Jump", "Run", "VictorySign", "Walk", "WallSlide"];
    assert_eq!(names, want);
    for (name, d) in [("Idle", 2.0), ("Run", 0.6), ("Walk", 0.8), ("Flip", 0.533), ("Jump", 0.133)] {
        let c = &m.clips[m.find_clip(name).unwrap()];
        assert!((c.duration - d).abs() < 2e-3, "{name} {}", c.duration);
        assert_eq!(c.channels.len(), 75);
    }
}

#[test]
fn mirror_test_keeps_supplied_tangents() {
    let m = load("NormalTangentMirrorTest/NormalTangentMirrorTest.glb");
    assert_eq!(m.vertex_count(), 2770, "supplied tangents: no vertex may be split");
    assert!(has_attr(&m, "TANGENT") && !has_attr(&m, "TANGENT (MikkTSpace"));
    let t = &m.primitives[0].tangents;
    assert!(t.iter().any(|t| t.w == -1.0) && t.iter().any(|t| t.w == 1.0));
    assert!(t.iter().all(|t| (t.truncate().length() - 1.0).abs() < 1e-4));
    let mat = &m.materials[m.primitives[0].material];
    assert_eq!(mat.name, "Material");
    assert!(mat.normal_texture.is_some());
}

#[test]
fn normal_tangent_test_generates_tangents() {
    let m = load("NormalTangentTest/NormalTangentTest.glb");
    assert_eq!(m.vertex_count() - split_count(&m), 3983);
    assert!(has_attr(&m, "TANGENT (MikkTSpace"));
    assert!(m.materials[m.primitives[0].material].normal_texture.is_some());
}

// ---- Broken input: every case must be an Err naming the file, never a panic. ----

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-import-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn import_bytes(name: &str, bytes: &[u8]) -> (PathBuf, Result<Model, AssetError>) {
    let p = temp_dir(name).join(format!("{name}.glb"));
    std::fs::write(&p, bytes).unwrap();
    let r = import(&p);
    (p, r)
}

fn assert_err_names(name: &str, bytes: &[u8], needle: &str) {
    let (p, r) = import_bytes(name, bytes);
    let e = r.err().unwrap_or_else(|| panic!("{name}: imported without error")).to_string();
    assert!(e.contains(&p.display().to_string()), "{name}: path missing from '{e}'");
    assert!(e.contains(needle), "{name}: expected '{needle}' in '{e}'");
}

/// Split a GLB into its JSON (parsed) and BIN chunk.
fn split_glb(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    let jlen = u32_at(12);
    let json = serde_json::from_slice(&b[20..20 + jlen]).unwrap();
    let bin_at = 20 + jlen;
    let blen = u32_at(bin_at);
    (json, b[bin_at + 8..bin_at + 8 + blen].to_vec())
}

fn pack_glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for w in [0x4654_6c67u32, 2, total as u32, j.len() as u32, 0x4e4f_534a] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// RiggedSimple with its JSON edited by `edit`.
fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let b = std::fs::read(asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    let (mut json, bin) = split_glb(&b);
    edit(&mut json);
    pack_glb(&json, &bin)
}

#[test]
fn repacked_glb_still_imports() {
    let (_, r) = import_bytes("repack", &edited(|_| {}));
    r.expect("an unedited repack must import");
}

#[test]
fn missing_file_is_io_error() {
    let p = temp_dir("missing").join("nope.glb");
    match import(&p) {
        Err(e @ AssetError::Io { .. }) => assert!(e.to_string().contains(&p.display().to_string())),
        other => panic!("expected Io error, got {other:?}"),
    }
}

#[test]
fn truncated_and_garbage_files_fail_cleanly() {
    let b = std::fs::read(asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    assert_err_names("half", &b[..b.len() / 2], "truncated");
    assert_err_names("header", &b[..10], "truncated");
    assert_err_names("garbage", &[0x5a; 4000], "not a valid glTF");
    let mut forged = b.clone();
    forged[8..12].copy_from_slice(&3u32.to_le_bytes());
    assert_err_names("forged-length", &forged, "too small");
    // Every cut point: Err or (for none) Ok, but never a panic.
    for cut in (0..b.len()).step_by(251) {
        assert!(import_bytes("cuts", &b[..cut]).1.is_err(), "cut at {cut} imported");
    }
}

#[test]
fn accessor_outside_buffer_is_rejected() {
    let bytes = edited(|j| j["accessors"][0]["byteOffset"] = 1_000_000.into());
    assert_err_names("acc-offset", &bytes, "accessor 0 points outside buffer view");
    // Grow the POSITION accessor (it sets the vertex count, so no count mismatch fires first).
    let mut pos = 0;
    let bytes = edited(|j| {
        pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let c = j["accessors"][pos]["count"].as_u64().unwrap();
        j["accessors"][pos]["count"] = (c * 50).into();
    });
    assert_err_names("acc-count", &bytes, &format!("accessor {pos} points outside"));
    let bytes = edited(|j| j["bufferViews"][0]["byteLength"] = 10_000_000.into());
    assert_err_names("view-length", &bytes, "outside buffer 0");
    let bytes = edited(|j| j["accessors"][0]["count"] = 0.into());
    let (_, r) = import_bytes("acc-zero", &bytes);
    assert!(r.is_err());
}

#[test]
fn unsupported_features_are_named() {
    let bytes = edited(|j| j["meshes"][0]["primitives"][0]["mode"] = 1.into());
    assert_err_names("lines", &bytes, "uses mode Lines; only TRIANGLES is supported");
    let bytes = edited(|j| {
        j["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
        j["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    });
    assert_err_names("ext", &bytes, "KHR_draco_mesh_compression");
}

#[test]
fn wrong_accessor_types_are_errors() {
    // POSITION pointing at the JOINTS_0 accessor (u16 VEC4): a type error, not a misread.
    let bytes = edited(|j| {
        let attrs = &mut j["meshes"][0]["primitives"][0]["attributes"];
        attrs["POSITION"] = attrs["JOINTS_0"].clone();
    });
    assert_err_names("pos-type", &bytes, "POSITION");
}

#[test]
fn corrupted_bin_chunks_never_panic() {
    let b = std::fs::read(asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    let (json, bin) = split_glb(&b);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for round in 0..60 {
        let mut bin = bin.clone();
        for _ in 0..8 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let i = (seed % bin.len() as u64) as usize;
            bin[i] = (seed >> 32) as u8;
        }
        // Ok or Err are both fine; a panic fails the test. Validation must hold if Ok.
        if let (_, Ok(m)) = import_bytes("bitflip", &pack_glb(&json, &bin)) {
            m.validate().unwrap_or_else(|e| panic!("round {round}: {e}"));
        }
    }
}

#[test]
fn generated_normals_are_area_weighted() {
    // Two triangles sharing an edge: a big one in z=0 and a small one tilted up.
    let pos = [Vec3::ZERO, Vec3::X * 10.0, Vec3::Y * 10.0, Vec3::new(0.0, -1.0, 1.0)];
    let n = super::generate_normals(&pos, &[0, 1, 2, 0, 3, 1]);
    assert!(n[2].abs_diff_eq(Vec3::Z, 1e-6));
    // Cross products (0,0,100) and (0,10,10): the big face dominates.
    assert!(n[0].abs_diff_eq(Vec3::new(0.0, 10.0, 110.0).normalize(), 1e-6));
    assert!(n[3].abs_diff_eq(Vec3::new(0.0, 1.0, 1.0).normalize(), 1e-6));
}

#[test]
fn hierarchy_errors_and_skipped_targets() {
    let bytes = edited(|j| j["nodes"][4]["children"] = serde_json::json!([1]));
    assert_err_names("cycle", &bytes, "node 1 is reached twice");
    let bytes = edited(|j| {
        j.as_object_mut().unwrap().remove("scene");
        j.as_object_mut().unwrap().remove("scenes");
    });
    assert_err_names("no-scene", &bytes, "no scene");
    // A channel on a node outside the scene is skipped; unnamed nodes get `node{index}`.
    let bytes = edited(|j| {
        j["nodes"].as_array_mut().unwrap().push(serde_json::json!({ "name": "outside" }));
        j["animations"][0]["channels"][0]["target"]["node"] = 5.into();
        j["nodes"][4].as_object_mut().unwrap().remove("name");
    });
    let (_, r) = import_bytes("outside", &bytes);
    let m = r.unwrap();
    assert_eq!(m.clips[0].channels.len(), 2);
    assert!(m.skeleton.find("outside").is_none() && m.skeleton.find("node4").is_some());
    assert_eq!(m.skeleton.nodes.iter().map(|n| n.source_node).collect::<Vec<_>>(), [0, 1, 3, 4, 2]);
}

#[test]
fn skin_and_animation_data_errors() {
    let bytes = edited(|j| j["skins"][0]["joints"] = serde_json::json!([3]));
    assert_err_names("joint-range", &bytes, "uses joint 1 but its skin has 1 joints");
    let bytes = edited(|j| {
        let out = j["animations"][0]["samplers"][0]["output"].as_u64().unwrap() as usize;
        let c = j["accessors"][out]["count"].as_u64().unwrap();
        j["accessors"][out]["count"] = (c - 1).into();
    });
    assert_err_names("key-count", &bytes, "values for");
    // Second key time of the first sampler set below the first one.
    let b = std::fs::read(asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    let (json, mut bin) = split_glb(&b);
    let input = &json["accessors"][json["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize];
    let view = &json["bufferViews"][input["bufferView"].as_u64().unwrap() as usize];
    let at = view["byteOffset"].as_u64().unwrap_or(0) + input["byteOffset"].as_u64().unwrap_or(0) + 4;
    bin[at as usize..at as usize + 4].copy_from_slice(&(-1.0f32).to_le_bytes());
    assert_err_names("key-order", &pack_glb(&json, &bin), "key times decrease at key 1");
    bin[at as usize..at as usize + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_err_names("key-nan", &pack_glb(&json, &bin), "non-finite");
}
