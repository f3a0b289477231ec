//! GPU passes against the CPU oracle on every skinned asset, several times per clip.
//!
//! Each (clip, time) pair is one instance of one frame, so a whole asset is checked in a
//! single dispatch of each pass; each instance also gets its own world transform, so the
//! palette's `world *` factor is exercised too.
//!
//! Tolerance: 1e-4 of the model's posed bounding-box diagonal for joint translations and
//! skinned positions, 1e-4 absolute for the rotation/scale part of joint matrices. Both sides
//! do the same f32 operations in the same order except for the GPU's fused multiply-adds and
//! its own sin/acos; the differences measured on these assets are around 1e-7 of the diagonal,
//! so 1e-4 leaves three orders of margin for other drivers and still catches any wrong key,
//! interpolation, parent or weight (which move vertices by whole percents of the model).
//! Normals are octahedral snorm16 on the GPU (in and out), so they are compared by angle:
//! within 0.2 degrees.

mod common;

use bytemuck::Zeroable;
use common::oracle::*;
use glam::{Mat4, Vec3};
use horde::anim::Layer;
use horde::asset::Model;
use horde::frame::Renderer;
use horde::jobs::posed_bounds;
use horde::passes::dqs::Skinning;
use horde::passes::types::{FrameGpu, IkEntryGpu, IkInstanceGpu, InstanceGpu};

#[test]
fn gpu_matches_oracle_fox() {
    check_asset("Fox/Fox.glb");
}

#[test]
fn gpu_matches_oracle_cesium_man() {
    check_asset("CesiumMan/CesiumMan.glb");
}

#[test]
fn gpu_matches_oracle_rigged_figure() {
    check_asset("RiggedFigure/RiggedFigure.glb");
}

#[test]
fn gpu_matches_oracle_rigged_simple() {
    check_asset("RiggedSimple/RiggedSimple.glb");
}

#[test]
fn gpu_matches_oracle_simple_skin() {
    check_asset("SimpleSkin/SimpleSkin.gltf");
}

#[test]
fn gpu_matches_oracle_gobot() {
    check_asset("Gobot/Gobot.glb");
}

#[test]
fn gpu_matches_oracle_interpolation_test() {
    // Not skinned: every mesh node is a rigid palette entry, and the clips use STEP, LINEAR
    // and CUBICSPLINE on translation, rotation and scale.
    check_asset("InterpolationTest/InterpolationTest.glb");
}

#[test]
fn gpu_matches_oracle_builtin_humanoid() {
    check_asset("builtin:humanoid");
}

/// Write `bytes` as a .glb in a fresh temporary folder and import it.
fn import_temp(name: &str, bytes: &[u8]) -> Model {
    let d = std::env::temp_dir().join(format!("horde-gpu-oracle-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let path = d.join(format!("{name}.glb"));
    std::fs::write(&path, bytes).unwrap();
    let m = horde::asset::load(path.to_str().unwrap()).expect("import");
    std::fs::remove_dir_all(&d).ok();
    m
}

#[test]
fn gpu_matches_oracle_8_influences_hand_built() {
    // JOINTS_1/WEIGHTS_1 from a file written by hand: every vertex has 8 influences, so every
    // vertex takes the skin pass's wide path (influences 4-7 in the extra records).
    let model = import_temp("chain8", &common::eight_influence_glb());
    let p = &model.primitives[0];
    assert_eq!(p.influences(), 8, "every vertex of the strip has 8 non-zero weights");
    let joints: std::collections::BTreeSet<u16> = p.joints.iter().flatten().copied().collect();
    assert_eq!(joints.len(), common::CHAIN_JOINTS, "both sets' joints are used");
    let cases = cases(&model);
    check_cases("chain8", &model, &cases);
    check_cases_skinned(common::context(), "chain8", &model, &cases, 1, Skinning::Dqs);
}

#[test]
fn gpu_matches_oracle_builtin_8_influences_exported() {
    // The built-in's 8-influence variant, through horde's exporter and importer (what
    // `export-builtin --influences 8` writes): vertices with more and with fewer than 4
    // influences side by side, at every test time of every clip.
    let built = horde::asset::builtin::build_humanoid_with(8);
    let model = import_temp("humanoid8", &horde::asset::export::to_glb_bytes(&built));
    let p = &model.primitives[0];
    let wide = p.weights.iter().filter(|w| w[4..].iter().any(|&x| x > 0.0)).count();
    assert!(
        p.influences() > 4 && wide > 100 && wide < p.positions.len() / 2,
        "{} influences, {wide} wide vertices",
        p.influences()
    );
    // Renormalised on import, so equal to a few ulps.
    let worst = p
        .weights
        .iter()
        .flatten()
        .zip(built.primitives[0].weights.iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(worst < 1e-6, "the weights survive the glTF round trip (worst {worst})");
    let cases = cases(&model);
    check_cases("humanoid8", &model, &cases);
    check_cases_skinned(common::context(), "humanoid8", &model, &cases, 1, Skinning::Dqs);
}

#[test]
fn gpu_dqs_blend_and_ik_match_oracle_builtin_humanoid() {
    let model = load("builtin:humanoid");
    let mut cases = blend_cases(&model);
    cases.extend(ik_cases(&model));
    check_cases_skinned(common::context(), "builtin:humanoid (blends, IK)", &model, &cases, 1, Skinning::Dqs);
}

/// IK overrides as the CPU solvers write them: a pelvis offset and rotations on leg and neck
/// nodes at assorted weights (including two entries on one node, applied in order).
fn ik_cases(model: &Model) -> Vec<Case> {
    let node = |n: &str| model.skeleton.find(n).unwrap_or_else(|| panic!("no node {n}"));
    let q = |axis: Vec3, deg: f32| glam::Quat::from_axis_angle(axis.normalize(), deg.to_radians()).to_array();
    let e = |n: &str, w: f32, rot: [f32; 4]| IkEntryGpu { node: node(n), weight: w, _pad0: 0, _pad1: 0, rotation: rot };
    let mut cases = Vec::new();
    for (i, (weight, drop)) in [(1.0f32, -0.05f32), (0.5, -0.12), (0.25, 0.0), (0.0, -0.2)].into_iter().enumerate() {
        let mut ik = IkInstanceGpu::NONE;
        let entries = [
            e("thigh.L", weight, q(Vec3::X, -25.0)),
            e("shin.L", weight, q(Vec3::X, 40.0)),
            e("foot.L", weight, q(Vec3::new(1.0, 0.0, 0.3), -15.0)),
            e("thigh.R", weight * 0.8, q(Vec3::new(1.0, 0.2, 0.0), 10.0)),
            e("shin.R", weight, q(Vec3::X, 20.0)),
            e("head", weight, q(Vec3::Y, 30.0)),
            e("head", 0.5, q(Vec3::X, -10.0)),
        ];
        ik.entries[..entries.len()].copy_from_slice(&entries);
        ik.count = entries.len() as u32;
        ik.pelvis_node = node("hips");
        ik.pelvis_offset = [0.01, drop, 0.0, 0.0];
        let clip = model.find_clip("walk").unwrap() as u32;
        cases.push(Case { layers: vec![Layer::new(clip, 0.1 + 0.2 * i as f32, 1.0)], world: world_for(i), ik });
    }
    cases
}

#[test]
fn issue16_gpu_equals_oracle_across_chunk_boundaries_under_an_8_mib_limit() {
    // With maxStorageBufferRange forced to 8 MiB, 300 built-ins at LOD0 (68,460 bytes of
    // skinned vertices each) split into 3 chunks of 100: every pass runs per chunk, the IK
    // list is shared by the chunks, and instances on both sides of each boundary must still be
    // the oracle's. IK cases are placed in every chunk, so chunk-local indexing of the IK list
    // would show.
    let model = load("builtin:humanoid");
    let (plain, ik) = (cases(&model), ik_cases(&model));
    let mut all = Vec::new();
    for i in 0..300 {
        let c = if i % 37 == 5 { &ik[i % ik.len()] } else { &plain[i % plain.len()] };
        // Worlds near the origin (i % 16): at hundreds of metres f32 rounding alone is 1e-5 of
        // the diagonal.
        all.push(Case { layers: c.layers.clone(), world: world_for(i % 16), ik: c.ik });
    }
    let ctx = common::context_with_storage_range(Some(8 << 20));
    assert_eq!(ctx.device_limits.storage_buffer_bytes(), 8 << 20);
    check_cases_in(ctx, "builtin:humanoid (3 chunks)", &model, &all, 3);
}

#[test]
fn gpu_ik_overrides_match_oracle_builtin_humanoid() {
    let model = load("builtin:humanoid");
    check_cases("builtin:humanoid (IK overrides)", &model, &ik_cases(&model));
}

#[test]
fn palette_override_replaces_the_sampled_palette() {
    // The comparison images pose a character with CPU-made palettes (matrix lerp, long-arc
    // slerp): the skinned result must be the oracle's skinning of exactly that palette.
    let model = load("builtin:humanoid");
    let clip = model.find_clip("run").unwrap() as u32;
    let case = Case { layers: vec![Layer::new(clip, 0.31, 1.0)], world: world_for(3), ik: IkInstanceGpu::NONE };
    let (_, palette) = oracle_pose(&model, &case);
    let ctx = common::context();
    {
        let mut r = Renderer::new(&ctx, &model, 1, 64, 64).unwrap();
        r.set_palette_override(Some(&palette)).unwrap();
        // The instance itself samples another clip and time: the override must win.
        let inst = InstanceGpu::new(Mat4::IDENTITY, 0, 1.0, [1.0; 4]);
        r.frame(&FrameGpu::zeroed(), &[inst], true).unwrap();
        let skinned = r.read_skinned(1).unwrap();
        let mut out = horde::anim::SkinnedVertices::default();
        horde::anim::skin_primitive(&model.primitives[0], &palette, &mut out);
        let worst = skinned.iter().zip(&out.positions).map(|(g, c)| (g.position() - *c).length()).fold(0.0, f32::max);
        assert!(worst < 1e-4, "palette override: worst vertex {worst} m from the oracle");
    }
    common::finish(ctx);
}

#[test]
fn gpu_skinning_at_every_lod_matches_oracle() {
    // LOD1..3 are index buffers over subsets of the original vertices (asset::lod): skinned at
    // a LOD, each vertex must land where the oracle puts the original vertex it came from.
    use horde::frame::CullOptions;
    let model = load("builtin:humanoid");
    let (lo, hi) = posed_bounds(&model, Some(0), 0.0);
    let tol = 1e-4 * (hi - lo).length();
    let lods = horde::asset::lod::generate_lods(&model.primitives[0], &horde::asset::lod::DEFAULT_LOD_RATIOS);
    let clip = model.find_clip("run").unwrap() as u32;
    let case = Case { layers: vec![Layer::new(clip, 0.27, 1.0)], world: world_for(2), ik: IkInstanceGpu::NONE };
    let (_, palette) = oracle_pose(&model, &case);
    let mut cpu = horde::anim::SkinnedVertices::default();
    horde::anim::skin_primitive(&model.primitives[0], &palette, &mut cpu);
    let ctx = common::context();
    for level in 1..4u32 {
        // Thresholds that put any visible instance at exactly this level.
        let big = 1e9;
        let t = match level {
            1 => [big, 0.0, 0.0],
            2 => [big, big, 0.0],
            _ => [big, big, big],
        };
        let opts = CullOptions { frustum: false, lod_px: Some(t), anim_every: [1; 4], ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[(&model, 1)], 64, 64, opts).unwrap();
        let mut f = FrameGpu::zeroed();
        f.proj_scale = 500.0;
        f.camera_pos = [0.0, 1.0, 10.0, 1.0];
        r.frame(&f, &[InstanceGpu::with_layers(case.world, &case.layers, [1.0; 4])], false).unwrap();
        let (got_level, skinned) = r.read_skinned_lod(0).unwrap();
        assert_eq!(got_level, level);
        let src = &lods[level as usize - 1].vertices;
        assert_eq!(skinned.len(), src.len(), "LOD{level} vertex count");
        for (k, (g, &orig)) in skinned.iter().zip(src).enumerate() {
            let d = (g.position() - cpu.positions[orig as usize]).length();
            assert!(d <= tol, "LOD{level} vertex {k} (original {orig}): {d} from the oracle");
        }
        drop(r);
    }
    common::finish(ctx);
}

#[test]
fn gpu_matches_oracle_more_than_256_nodes() {
    // The hand-built 8-influence chain with 300 static link nodes inserted above its root
    // joint (each 1 mm up, a slight turn about Y), so 309 nodes: past the old limit of 256,
    // and every joint's global matrix goes through all 300 links. Made by code.
    let (mut j, bin) = common::glb_split(&common::eight_influence_glb());
    const LINKS: usize = 300;
    let base = j["nodes"].as_array().unwrap().len();
    let root = j["scenes"][0]["nodes"][0].clone();
    let (s, c) = (0.001f32.sin(), 0.001f32.cos());
    for k in 0..LINKS {
        let child = if k + 1 < LINKS { serde_json::json!([base + k + 1]) } else { serde_json::json!([root]) };
        let link = serde_json::json!({"name": format!("link{k}"), "translation": [0.0, 0.001, 0.0],
            "rotation": [0.0, s, 0.0, c], "children": child});
        j["nodes"].as_array_mut().unwrap().push(link);
    }
    j["scenes"][0]["nodes"][0] = serde_json::json!(base);
    let model = import_temp("links300", &common::glb_join(&j, &bin));
    assert_eq!(model.skeleton.nodes.len(), base + LINKS);
    assert!(model.skeleton.nodes.len() > 256);
    let cases = cases(&model);
    check_cases("links300", &model, &cases);
}
