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
use glam::{Mat4, Vec3};
use horde::anim::Layer;
use horde::asset::Model;
use horde::asset::Transform;
use horde::frame::{CharacterSpec, CullOptions, Renderer};
use horde::jobs::posed_bounds;
use horde::passes::dqs::Skinning;
use horde::passes::types::{oct_decode, FrameGpu, IkEntryGpu, IkInstanceGpu, InstanceGpu};

/// Times to test for a clip: 0, up to 6 key times of its longest channel, the midpoints
/// after them, the clip end, and a time past the end (wraps).
fn test_times(model: &Model, clip: usize) -> Vec<f64> {
    let c = &model.clips[clip];
    let keys = c.channels.iter().max_by_key(|ch| ch.times.len()).map(|ch| ch.times.clone()).unwrap_or_default();
    let mut ts = vec![0.0f64];
    let step = (keys.len() / 6).max(1);
    for k in (0..keys.len()).step_by(step).take(6) {
        ts.push(keys[k] as f64);
        if k + 1 < keys.len() {
            ts.push(0.5 * (keys[k] as f64 + keys[k + 1] as f64));
        }
    }
    ts.push(c.duration as f64);
    ts.push(c.duration as f64 * 2.37);
    ts
}

struct Case {
    layers: Vec<Layer>,
    world: Mat4,
    ik: IkInstanceGpu,
}

fn world_for(i: usize) -> Mat4 {
    let i = i as f32;
    Mat4::from_rotation_y(0.3 * i) * Mat4::from_translation(Vec3::new(i, 0.0, -0.5 * i))
}

fn cases(model: &Model) -> Vec<Case> {
    let mut v = Vec::new();
    for clip in 0..model.clips.len() {
        for t in test_times(model, clip) {
            let time = horde::anim::wrap_time(t, model.clips[clip].duration).unwrap();
            let world = world_for(v.len());
            v.push(Case { layers: vec![Layer::new(clip as u32, time, 1.0)], world, ik: IkInstanceGpu::NONE });
        }
    }
    v
}

fn load(rel: &str) -> Model {
    let path = if rel.starts_with("builtin:") { rel.to_string() } else { common::asset(rel) };
    horde::asset::load(&path).expect("load")
}

/// Every clip at its test times, skinned with LBS and with DQS.
fn check_asset(rel: &str) {
    let model = load(rel);
    let cases = cases(&model);
    check_cases(rel, &model, &cases);
    check_cases_skinned(common::context(), rel, &model, &cases, 1, Skinning::Dqs);
}

/// The oracle's pose for one case: blend, FK, palette.
fn oracle_pose(model: &Model, c: &Case) -> (Vec<Mat4>, Vec<Mat4>) {
    let skel = &model.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    horde::anim::sample_model(model, &c.layers, &mut local);
    horde::anim::ik::apply::apply_overrides(&mut local, &c.ik);
    let mut m = vec![Mat4::IDENTITY; skel.nodes.len()];
    horde::anim::local_to_model(skel, &local, &mut m);
    let mut palette = vec![Mat4::IDENTITY; skel.palette.len()];
    horde::anim::model_to_palette(skel, &m, c.world, &mut palette);
    (m, palette)
}

fn check_cases(rel: &str, model: &Model, cases: &[Case]) {
    check_cases_in(common::context(), rel, model, cases, 1);
}

/// Run every case as one instance of one frame and compare with the oracle; the renderer must
/// have split the instances into at least `min_chunks` chunks.
fn check_cases_in(ctx: std::sync::Arc<horde::gpu::Context>, rel: &str, model: &Model, cases: &[Case], min_chunks: u32) {
    check_cases_skinned(ctx, rel, model, cases, min_chunks, Skinning::Lbs);
}

/// The oracle's skinned vertices of one primitive under `mode`.
fn oracle_skin(p: &horde::asset::Primitive, palette: &[Mat4], mode: Skinning, out: &mut horde::anim::SkinnedVertices) {
    match mode {
        Skinning::Lbs => horde::anim::skin_primitive(p, palette, out),
        Skinning::Dqs => {
            let mut dq = Vec::new();
            horde::anim::dqs::palette_to_dq(palette, &mut dq);
            horde::anim::dqs::skin_primitive_dqs(p, palette, &dq, out);
        }
    }
}

fn check_cases_skinned(
    ctx: std::sync::Arc<horde::gpu::Context>,
    rel: &str,
    model: &Model,
    cases: &[Case],
    min_chunks: u32,
    mode: Skinning,
) {
    let rel = &format!("{rel} ({})", mode.name());
    let (lo, hi) = posed_bounds(model, Some(0), 0.0);
    let diag = (hi - lo).length();
    let tol_pos = 1e-4 * diag;
    let n = cases.len() as u32;
    // Twice: with the FK variant that renders (it keeps only the model matrices it needs, so
    // only the skinned vertices are compared), then with the one that keeps every node's
    // model matrix for read-back (model matrices and skinned vertices compared).
    for keep in [false, true] {
        let rel = &format!("{rel}{}", if keep { ", model matrices kept" } else { "" });
        let spec = CharacterSpec { model, instances: n, skinning: mode, explicit: None, impostor: None };
        let mut r = Renderer::with_characters(&ctx, &[spec], 64, 64, CullOptions::off()).expect("renderer");
        if keep {
            r.keep_model_matrices().unwrap();
        }
        let chunks = r.chunk_plan(0).chunks();
        assert!(chunks >= min_chunks, "{rel}: {n} instances in {chunks} chunks, wanted at least {min_chunks}");
        let inst: Vec<_> = cases.iter().map(|c| InstanceGpu::with_layers(c.world, &c.layers, [1.0; 4])).collect();
        // Compact IK list: an entry only for the cases that have corrections.
        let mut inst = inst;
        let mut ik: Vec<IkInstanceGpu> = Vec::new();
        for (i, c) in cases.iter().enumerate() {
            if c.ik.count > 0 {
                inst[i].ik = ik.len() as u32;
                ik.push(c.ik);
            }
        }
        r.submit_with_ik(&FrameGpu::zeroed(), &[&inst], Some(&[&ik]), true).expect("frame");
        r.wait_all().expect("frame");
        let globals = if keep { r.read_globals(n).unwrap() } else { Vec::new() };
        let skinned = r.read_skinned(n).unwrap();
        let nodes = model.skeleton.nodes.len();
        let verts = model.vertex_count();
        let (mut worst_m, mut worst_p, mut worst_n) = (0f32, 0f32, 0f32);
        for (i, c) in cases.iter().enumerate() {
            let (pose_model, pose_palette) = oracle_pose(model, c);
            for j in (0..nodes).filter(|_| keep) {
                let (g, o) = (globals[i * nodes + j], pose_model[j]);
                let (dr, dt) = matrix_diff(g, o);
                assert!(dr <= 1e-4 && dt <= tol_pos, "{rel}: layers {:?} node {j} ({}): model matrix differs by {dr} (3x3) / {dt} (translation, tol {tol_pos})\ngpu {g:?}\ncpu {o:?}", c.layers, model.skeleton.nodes[j].name);
                worst_m = worst_m.max(dt / diag);
            }
            let mut out = horde::anim::SkinnedVertices::default();
            let mut base = i * verts;
            for (pi, p) in model.primitives.iter().enumerate() {
                oracle_skin(p, &pose_palette, mode, &mut out);
                for v in 0..p.positions.len() {
                    let g = skinned[base + v];
                    let d = (g.position() - out.positions[v]).length();
                    assert!(
                        d <= tol_pos,
                        "{rel}: layers {:?} primitive {pi} vertex {v}: gpu {:?} vs cpu {:?} ({d} > {tol_pos})",
                        c.layers,
                        g.position(),
                        out.positions[v]
                    );
                    worst_p = worst_p.max(d / diag);
                    let cn = out.normals[v];
                    if cn.length_squared() > 0.5 {
                        let ang = oct_decode(g.normal).dot(cn).clamp(-1.0, 1.0).acos().to_degrees();
                        assert!(
                            ang <= 0.2,
                            "{rel}: layers {:?} primitive {pi} vertex {v}: normal off by {ang} degrees",
                            c.layers
                        );
                        worst_n = worst_n.max(ang);
                    }
                }
                base += p.positions.len();
            }
        }
        eprintln!("{rel}: {} cases, worst joint translation {worst_m:.2e} x diag, worst position {worst_p:.2e} x diag, worst normal {worst_n:.3} deg", cases.len());
    }
    common::finish(ctx);
}

/// Largest absolute difference in the 3x3 part and in the translation column.
fn matrix_diff(a: Mat4, b: Mat4) -> (f32, f32) {
    let (a, b) = (a.to_cols_array(), b.to_cols_array());
    let mut r = 0f32;
    for c in 0..3 {
        for k in 0..3 {
            r = r.max((a[c * 4 + k] - b[c * 4 + k]).abs());
        }
    }
    let t = (0..3).map(|k| (a[12 + k] - b[12 + k]).abs()).fold(0.0, f32::max);
    (r, t)
}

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

/// Blended layers: pairs and triples of clips at assorted weights and times, a zero-weight
/// layer among live ones, all weights zero (rest pose), and four layers at once.
fn blend_cases(model: &Model) -> Vec<Case> {
    let n = model.clips.len() as u32;
    let l = |clip: u32, frac: f32, weight: f32| {
        let clip = clip % n;
        Layer::new(clip, model.clips[clip as usize].duration * frac, weight)
    };
    let sets = vec![
        vec![l(0, 0.1, 0.3), l(1, 0.6, 0.7)],
        vec![l(1, 0.25, 0.5), l(2, 0.25, 0.5)],
        vec![l(0, 0.9, 0.2), l(1, 0.4, 0.3), l(2, 0.7, 0.5)],
        vec![l(1, 0.3, 0.0), l(2, 0.8, 2.0)],
        vec![l(0, 0.5, 0.0), l(1, 0.5, 0.0)],
        vec![l(0, 0.05, 0.1), l(1, 0.35, 0.2), l(2, 0.65, 0.3), l(0, 0.95, 0.4)],
    ];
    sets.into_iter()
        .enumerate()
        .map(|(i, layers)| Case { layers, world: world_for(i), ik: IkInstanceGpu::NONE })
        .collect()
}

#[test]
fn gpu_blend_matches_oracle_builtin_humanoid() {
    let model = load("builtin:humanoid");
    check_cases("builtin:humanoid (blend)", &model, &blend_cases(&model));
}

#[test]
fn gpu_blend_matches_oracle_fox() {
    let model = load("Fox/Fox.glb");
    check_cases("Fox (blend)", &model, &blend_cases(&model));
}

#[test]
fn gpu_blend_matches_oracle_gobot() {
    let model = load("Gobot/Gobot.glb");
    check_cases("Gobot (blend)", &model, &blend_cases(&model));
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

/// Masked and additive stacks: `upper` (the subtree at `upper_root`, without `head_root`'s)
/// and `lower` masks from joint names plus a falloff mask, additive layers against each
/// clip's first key and against another clip's pose, 8-layer stacks, zero-weight layers in
/// the middle, and an additive layer alone on the rest pose.
fn layered_cases(model: &mut Model, root: &str, upper_root: &str, head_root: &str) -> Vec<Case> {
    use horde::asset::mask::MaskDef;
    let skel = model.skeleton.clone();
    if model.mask_index("upper").is_none() {
        for (name, def) in [
            ("lower", MaskDef::subtrees(&[root], &[upper_root])),
            ("upper", MaskDef::subtrees(&[upper_root], &[head_root])),
            ("head", MaskDef::subtrees(&[head_root], &[])),
        ] {
            model.masks.push(def.resolve(&skel, name).unwrap());
        }
    }
    let soft = MaskDef { falloff: vec![0.25, 0.6, 1.0], ..MaskDef::subtrees(&[upper_root], &[]) };
    model.masks.push(soft.resolve(&skel, "soft").unwrap());
    let n = model.clips.len() as u32;
    let first = model.additive.len() as u16;
    for c in 0..n {
        let clip = &model.clips[c as usize];
        model.additive.push(horde::anim::blend::additive_reference(&skel, clip, 0.0, &format!("first{c}")));
    }
    let other = &model.clips[(n as usize - 1).min(1)];
    model.additive.push(horde::anim::blend::additive_reference(&skel, other, other.duration * 0.4, "other"));
    let other_ref = model.additive.len() as u16 - 1;
    let m = |name: &str| model.mask_index(name);
    let l = |clip: u32, frac: f32, weight: f32| {
        let clip = clip % n;
        Layer::new(clip, model.clips[clip as usize].duration * frac, weight)
    };
    let add = |clip: u32, frac: f32, weight: f32| Layer {
        additive: Some(first + (clip % n) as u16),
        ..l(clip, frac, weight)
    };
    let sets = vec![
        vec![
            Layer { mask: m("lower"), ..l(1, 0.3, 1.0) },
            Layer { mask: m("upper"), ..l(0, 0.7, 1.0) },
            Layer { mask: m("head"), ..l(2, 0.2, 1.0) },
        ],
        vec![l(1, 0.6, 0.7), Layer { mask: m("soft"), ..l(0, 0.1, 0.9) }],
        vec![l(1, 0.45, 1.0), add(0, 0.6, 1.0)],
        vec![l(2, 0.15, 1.0), add(1, 0.8, 0.35), Layer { mask: m("upper"), ..add(0, 0.3, 0.8) }],
        vec![l(0, 0.5, 1.0), Layer { additive: Some(other_ref), ..l(0, 0.9, 0.6) }],
        vec![add(1, 0.5, 1.0)],
        vec![
            l(0, 0.05, 0.1),
            Layer { mask: m("lower"), ..l(1, 0.35, 0.2) },
            l(2, 0.65, 0.0),
            Layer { mask: m("upper"), ..l(0, 0.95, 0.4) },
            add(1, 0.2, 0.0),
            Layer { mask: m("soft"), ..l(1, 0.75, 0.6) },
            add(2, 0.4, 0.5),
            Layer { mask: m("head"), ..add(0, 0.85, 1.0) },
        ],
        vec![
            l(1, 0.1, 0.0),
            l(0, 0.2, 0.0),
            l(2, 0.3, 0.5),
            l(1, 0.4, 0.0),
            l(0, 0.5, 0.0),
            l(2, 0.6, 0.0),
            l(1, 0.7, 0.5),
            l(0, 0.8, 0.0),
        ],
    ];
    sets.into_iter()
        .enumerate()
        .map(|(i, layers)| Case { layers, world: world_for(i), ik: IkInstanceGpu::NONE })
        .collect()
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_builtin_humanoid() {
    let mut model = load("builtin:humanoid");
    let mut cases = layered_cases(&mut model, "root", "spine", "neck");
    // The built-in's own action and additive clips on their masks and reference poses.
    let c = |n: &str| model.find_clip(n).unwrap() as u32;
    let (upper, lean) = (model.mask_index("upper"), model.additive_index("lean_left"));
    let breathe = model.additive_index("breathe");
    cases.push(Case {
        layers: vec![
            Layer { mask: model.mask_index("lower"), ..Layer::new(c("walk"), 0.3, 1.0) },
            Layer { mask: upper, ..Layer::new(c("aim"), 1.1, 1.0) },
            Layer { mask: model.mask_index("head"), ..Layer::new(c("look_around"), 2.2, 1.0) },
            Layer { additive: lean, ..Layer::new(c("lean_left"), 0.9, 0.7) },
            Layer { additive: breathe, ..Layer::new(c("breathe"), 1.7, 1.0) },
        ],
        world: world_for(9),
        ik: IkInstanceGpu::NONE,
    });
    check_cases("builtin:humanoid (masks, additive)", &model, &cases);
    check_cases_skinned(common::context(), "builtin:humanoid (masks, additive)", &model, &cases, 1, Skinning::Dqs);
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_fox() {
    let mut model = load("Fox/Fox.glb");
    let cases = layered_cases(&mut model, "b_Root_00", "b_Spine01_02", "b_Neck_04");
    check_cases("Fox (masks, additive)", &model, &cases);
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_cesium_man() {
    let mut model = load("CesiumMan/CesiumMan.glb");
    let cases = layered_cases(&mut model, "Skeleton_torso_joint_1", "Skeleton_torso_joint_2", "Skeleton_neck_joint_1");
    check_cases("CesiumMan (masks, additive)", &model, &cases);
}

/// Props at sockets: the socket nodes' model matrices and the props' vertices (rigid on
/// their socket's palette entry) against the oracle, on the built-in (its sockets) and on
/// CesiumMan (a node name as the socket, and a scene-style socket with an offset).
#[test]
fn gpu_props_at_sockets_match_oracle() {
    use horde::asset::props::{builtin_prop, socket_at};
    let mut model = load("builtin:humanoid");
    for (prop, socket) in
        [("rifle", "hand.R"), ("hat", "head_top"), ("backpack", "back"), ("box", "carry"), ("sword", "hand.L")]
    {
        model.attach(&builtin_prop(prop).unwrap(), socket).unwrap();
    }
    let mut built = cases(&model);
    built.truncate(40);
    check_cases("builtin:humanoid (props)", &model, &built);
    let mut cesium = load("CesiumMan/CesiumMan.glb");
    cesium.attach(&builtin_prop("sword").unwrap(), "Skeleton_arm_joint_R__3_").unwrap();
    let node = cesium.skeleton.find("Skeleton_neck_joint_2").unwrap();
    cesium.sockets.push(socket_at("crown", node, Vec3::new(0.0, 0.0, 0.15), Vec3::new(-90.0, 0.0, 0.0)));
    cesium.attach(&builtin_prop("hat").unwrap(), "crown").unwrap();
    check_cases("CesiumMan (props)", &cesium, &cases(&cesium));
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
