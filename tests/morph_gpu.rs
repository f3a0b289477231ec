//! The skin pass's morph stage against the oracle (issue 12, sections 1 and 5): every
//! instance morphed by its own compacted list of active targets, then skinned, equals
//! anim::morph::morphed followed by the oracle's skinning; on AnimatedMorphCube (rigid, its
//! clip's weights at key times, between keys and past the end), on the hand-built skinned and
//! morphed chain, and on the built-in's face (17 units) under LBS and DQS; at LOD1 the deltas
//! follow the LOD's vertex subset; past the facial LOD the base shape is drawn.
//!
//! Tolerances are those of tests/gpu_oracle.rs and for the same reason: positions within 1e-4
//! of the posed bounding-box diagonal (both sides add the same deltas in the same order, the
//! GPU may fuse multiply-adds; measured differences are around 1e-7 of the diagonal), normals
//! and tangents within 0.2 degrees (octahedral snorm16 in and out on the GPU: the base
//! normal the deltas are added to is the decoded one, about 0.003 degrees from the oracle's).

mod common;

use bytemuck::Zeroable;
use glam::{Mat4, Vec3, Vec4Swizzles};
use horde::anim::Layer;
use horde::asset::Model;
use horde::frame::{CharacterSpec, CullOptions, FrameLists, Renderer};
use horde::jobs::posed_bounds;
use horde::passes::dqs::Skinning;
use horde::passes::morph::TargetNumbering;
use horde::passes::types::{oct_decode, FrameGpu, InstanceGpu, SkinnedVertexGpu};

/// One instance: its layers, world transform and morph weights (one list per primitive).
struct Case {
    layers: Vec<Layer>,
    world: Mat4,
    weights: Vec<Vec<f32>>,
}

/// The same instance with every weight 0: the base shape.
fn unmorphed(c: &Case) -> Case {
    Case { layers: c.layers.clone(), world: c.world, weights: vec![Vec::new(); c.weights.len()] }
}

/// The oracle's vertices of every primitive of one case: morphed, then skinned.
fn oracle(model: &Model, c: &Case, mode: Skinning) -> Vec<horde::anim::SkinnedVertices> {
    let pose = horde::jobs::cpu_pose_layers(model, &c.layers, c.world);
    let mut dq = Vec::new();
    horde::anim::dqs::palette_to_dq(&pose.palette, &mut dq);
    model
        .primitives
        .iter()
        .zip(&c.weights)
        .map(|(p, w)| {
            let m = horde::anim::morph::morphed(p, w);
            let mut out = horde::anim::SkinnedVertices::default();
            match mode {
                Skinning::Lbs => horde::anim::skin_primitive(&m, &pose.palette, &mut out),
                Skinning::Dqs => horde::anim::dqs::skin_primitive_dqs(&m, &pose.palette, &dq, &mut out),
            }
            out
        })
        .collect()
}

/// Instances and the frame's compact morph list for `cases`.
fn instances(model: &Model, cases: &[Case]) -> (Vec<InstanceGpu>, Vec<horde::passes::types::MorphActiveGpu>) {
    let numbering = TargetNumbering::new(model);
    let mut list = Vec::new();
    let inst = cases
        .iter()
        .map(|c| {
            let mut i = InstanceGpu::with_layers(c.world, &c.layers, [1.0; 4]);
            (i.morph_first, i.morph_count) = numbering.push_active(&c.weights, &mut list);
            i
        })
        .collect();
    (inst, list)
}

fn tolerance(model: &Model) -> f32 {
    let (lo, hi) = posed_bounds(model, Some(0), 0.0);
    1e-4 * (hi - lo).length().max(1e-3)
}

/// Worst (position, normal degrees, tangent degrees) of `got` against `want`'s vertex `v`.
fn compare(got: &SkinnedVertexGpu, want: &horde::anim::SkinnedVertices, v: usize) -> (f32, f32, f32) {
    let d = (got.position() - want.positions[v]).length();
    let ang = |enc: u32, w: Vec3| {
        if w.length_squared() < 0.5 {
            return 0.0; // a degenerate normal in the file: nothing to compare
        }
        oct_decode(enc).dot(w).clamp(-1.0, 1.0).acos().to_degrees()
    };
    (d, ang(got.normal, want.normals[v]), ang(got.tangent, want.tangents[v].xyz()))
}

/// Every case at LOD0 on the GPU against the oracle; returns the vertices the morphs moved
/// (so a test can check it exercised them).
fn check(name: &str, model: &Model, cases: &[Case], mode: Skinning) -> usize {
    let ctx = common::context();
    let tol = tolerance(model);
    let mut moved = 0;
    {
        let n = cases.len() as u32;
        let spec = CharacterSpec { model, instances: n, skinning: mode, explicit: None, impostor: None };
        let mut r = Renderer::with_characters(&ctx, &[spec], 64, 64, CullOptions::off()).expect("renderer");
        let (inst, list) = instances(model, cases);
        let lists = FrameLists { ik: None, morphs: Some(&[&list]) };
        r.submit_with(&FrameGpu::zeroed(), &[&inst], lists, false).expect("frame");
        r.wait_all().expect("frame");
        let skinned = r.read_skinned(n).unwrap();
        let verts = model.vertex_count();
        let (mut wp, mut wn, mut wt) = (0f32, 0f32, 0f32);
        for (i, c) in cases.iter().enumerate() {
            let want = oracle(model, c, mode);
            let base_shape = oracle(model, &unmorphed(c), mode);
            let mut at = i * verts;
            for (pi, w) in want.iter().enumerate() {
                for v in 0..w.positions.len() {
                    let (d, an, at_) = compare(&skinned[at + v], w, v);
                    assert!(d <= tol, "{name} case {i} primitive {pi} vertex {v}: position off by {d} (tol {tol})");
                    assert!(
                        an <= 0.2 && at_ <= 0.2,
                        "{name} case {i} primitive {pi} vertex {v}: normal {an} / tangent {at_} degrees off"
                    );
                    (wp, wn, wt) = (wp.max(d), wn.max(an), wt.max(at_));
                    moved += ((w.positions[v] - base_shape[pi].positions[v]).length() > 10.0 * tol) as usize;
                }
                at += w.positions.len();
            }
        }
        eprintln!("{name} ({}): {} cases, worst position {wp:.2e} (tol {tol:.1e}), normal {wn:.3} deg, tangent {wt:.3} deg, {moved} vertices moved by morphs", mode.name(), cases.len());
    }
    common::finish(ctx);
    moved
}

fn load(rel: &str) -> Model {
    let path = if rel.starts_with("builtin:") { rel.to_string() } else { common::asset(rel) };
    horde::asset::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn gpu_morphs_animated_morph_cube_as_the_clip_weights_say() {
    // The clip's weights channel (LINEAR, 0..4.2 s) sampled by the oracle at its key times,
    // between keys and past the end (wraps); each time is one instance with its own world.
    let model = load("AnimatedMorphCube/AnimatedMorphCube.glb");
    let ch = &model.clips[0].morph_weights[0];
    let mut times: Vec<f32> = ch.times.iter().step_by((ch.times.len() / 6).max(1)).copied().collect();
    times.extend(ch.times.windows(2).step_by((ch.times.len() / 6).max(1)).map(|w| 0.5 * (w[0] + w[1])));
    times.push(model.clips[0].duration + 0.3);
    let cases: Vec<Case> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let layers = vec![Layer::new(0, t % model.clips[0].duration, 1.0)];
            let weights = horde::anim::morph::layer_morph_weights(&model, &layers);
            let world = Mat4::from_translation(Vec3::new(i as f32 * 0.1, 0.0, 0.0));
            Case { layers, world, weights }
        })
        .collect();
    assert!(
        cases.iter().any(|c| c.weights[0].iter().filter(|&&w| w != 0.0).count() == 2),
        "some time has both targets on"
    );
    assert!(check("AnimatedMorphCube", &model, &cases, Skinning::Lbs) > 0);
}

#[test]
fn gpu_morphs_before_skinning_on_the_hand_built_chain() {
    let (glb, _, _) = common::skinned_morph_glb();
    let path = std::env::temp_dir().join(format!("horde-morph-gpu-{}-chain.glb", std::process::id()));
    std::fs::write(&path, glb).unwrap();
    let model = horde::asset::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_file(&path);
    let cases: Vec<Case> = [0.0, 0.8, -0.5, 1.7]
        .iter()
        .enumerate()
        .map(|(i, &w)| Case {
            layers: vec![Layer::new(0, 0.25 * i as f32, 1.0)],
            world: Mat4::from_rotation_y(0.3 * i as f32),
            weights: vec![vec![w]],
        })
        .collect();
    assert!(check("hand-built chain", &model, &cases, Skinning::Lbs) > 0);
}

/// The built-in's face: instances with no unit active, one, three, and all 17 at different
/// weights (some negative, some past 1), walking and running.
fn face_cases(model: &Model) -> Vec<Case> {
    let targets = model.primitives[0].morphs.len();
    assert!(targets >= 17, "builtin:humanoid has its 17 face units ({targets})");
    let walk = model.find_clip("walk").unwrap() as u32;
    let run = model.find_clip("run").unwrap() as u32;
    let weights_of = |f: &dyn Fn(usize) -> f32| {
        let mut w: Vec<Vec<f32>> = model.primitives.iter().map(|p| vec![0.0; p.morphs.len()]).collect();
        for (k, x) in w[0].iter_mut().enumerate() {
            *x = f(k);
        }
        w
    };
    let sets = [
        weights_of(&|_| 0.0),
        weights_of(&|k| if k == 5 { 1.0 } else { 0.0 }),
        weights_of(&|k| [0.7, 0.0, -0.4][k % 3] * (k < 9) as u8 as f32),
        weights_of(&|k| 0.2 + 0.05 * k as f32),
        weights_of(&|k| if k % 2 == 0 { 1.3 } else { 0.5 }),
    ];
    sets.into_iter()
        .enumerate()
        .map(|(i, weights)| Case {
            layers: vec![Layer::new(if i % 2 == 0 { walk } else { run }, 0.13 * i as f32, 1.0)],
            world: Mat4::from_rotation_translation(
                glam::Quat::from_rotation_y(0.7 * i as f32),
                Vec3::new(i as f32, 0.0, -(i as f32)),
            ),
            weights,
        })
        .collect()
}

#[test]
fn gpu_morphs_the_builtin_face_lbs_and_dqs() {
    let model = load("builtin:humanoid");
    let cases = face_cases(&model);
    let moved = check("builtin face", &model, &cases, Skinning::Lbs);
    assert!(moved > 1000, "the face units moved only {moved} vertices");
    check("builtin face", &model, &cases, Skinning::Dqs);
}

#[test]
fn gpu_facial_lod_morphs_lod1_subset_and_keeps_the_base_shape_beyond() {
    // LOD1 holds part of the face (its deltas follow LOD1's vertex subset); LOD2 has no face
    // (asset::Detail). With the facial LOD at 0, LOD1 draws the base shape; at 1 (default), the
    // morphed one.
    use horde::passes::character::build_lods;
    let model = load("builtin:humanoid");
    let c = face_cases(&model).swap_remove(4);
    let lods = build_lods(&model, &horde::asset::lod::DEFAULT_LOD_RATIOS);
    let tol = tolerance(&model);
    let want = oracle(&model, &c, Skinning::Lbs);
    let base = oracle(&model, &unmorphed(&c), Skinning::Lbs);
    let ctx = common::context();
    for (level, morph_lod, morphed) in [(1u32, 1u32, true), (1, 0, false), (2, 1, false)] {
        let big = 1e9;
        let t = match level {
            1 => [big, 0.0, 0.0],
            _ => [big, big, 0.0],
        };
        let opts = CullOptions { frustum: false, lod_px: Some(t), anim_every: [1; 4], morph_lod, ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[(&model, 1)], 64, 64, opts).unwrap();
        let mut f = FrameGpu::zeroed();
        f.proj_scale = 500.0;
        f.camera_pos = [0.0, 1.0, 10.0, 1.0];
        let (inst, list) = instances(&model, std::slice::from_ref(&c));
        r.submit_with(&f, &[&inst], FrameLists { ik: None, morphs: Some(&[&list]) }, false).unwrap();
        r.wait_all().unwrap();
        let (got_level, skinned) = r.read_skinned_lod(0).unwrap();
        assert_eq!(got_level, level);
        let src = &lods.sources[level as usize];
        assert_eq!(skinned.len(), src.len());
        let oracle = if morphed { &want } else { &base };
        let mut differs = 0;
        for (k, (g, s)) in skinned.iter().zip(src).enumerate() {
            let (p, v) = (s.prim as usize, s.vertex as usize);
            let (d, an, _) = compare(g, &oracle[p], v);
            assert!(d <= tol && an <= 0.2, "LOD{level} (facial LOD {morph_lod}) vertex {k} (primitive {p} vertex {v}): {d} / {an} deg from the oracle");
            differs += ((want[p].positions[v] - base[p].positions[v]).length() > 10.0 * tol) as usize;
        }
        // The check means something only where the morphed and base shapes differ.
        if level == 1 {
            assert!(differs > 100, "LOD1 keeps {differs} face vertices the units move");
        } else {
            assert_eq!(differs, 0, "LOD2 has no face vertices");
        }
        drop(r);
    }
    common::finish(ctx);
}

#[test]
fn a_morph_list_that_does_not_fit_is_an_error_not_a_hang() {
    let model = load("builtin:humanoid");
    let ctx = common::context();
    {
        let mut r = Renderer::with_characters(&ctx, &[(&model, 1)], 16, 16, CullOptions::off()).unwrap();
        let mut inst = InstanceGpu::new(Mat4::IDENTITY, 0, 0.0, [1.0; 4]);
        (inst.morph_first, inst.morph_count) = (0, 3);
        let one = [horde::passes::types::MorphActiveGpu { target_index: 0, weight: 1.0 }];
        let e = r.submit_with(&FrameGpu::zeroed(), &[&[inst]], FrameLists { ik: None, morphs: Some(&[&one]) }, false);
        assert!(e.unwrap_err().to_string().contains("reads morph entries 0..3 of a list of 1"));
        let bad = [horde::passes::types::MorphActiveGpu { target_index: 9999, weight: 1.0 }];
        (inst.morph_first, inst.morph_count) = (0, 1);
        let e = r.submit_with(&FrameGpu::zeroed(), &[&[inst]], FrameLists { ik: None, morphs: Some(&[&bad]) }, false);
        assert!(e.unwrap_err().to_string().contains("active morph target 9999"));
    }
    common::finish(ctx);
}

/// A scene of `count` built-in humanoids around the camera, talking within `within` m.
fn talk_scene(count: u32, within: f32, talk_extra: &str) -> String {
    let moon = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lipsync/moon_pie.txt");
    format!(
        r#"name = "talk-test"
resolution = [160, 90]
[camera]
auto = false
eye = [0.0, 1.7, -6.0]
target = [0.0, 1.4, 0.0]
[terrain]
size = 60.0
resolution = 8
height = 0.0
[[crowd]]
character = "builtin:humanoid"
count = {count}
placement = "disc"
spacing = 1.5
speed = [0.5, 1.0]
[[crowd.talk]]
within = {within}
phonemes = ["{moon}"]
pause = [0.2, 0.4]
{talk_extra}
"#
    )
}

#[test]
fn a_talking_crowd_morphs_the_agents_near_the_camera_only() {
    let text = talk_scene(60, 6.0, "");
    let scene = horde::crowd::parse(&text, std::path::Path::new("talk-test.toml")).unwrap_or_else(|e| panic!("{e}"));
    let mut run = horde::runtime::SceneRun::new(scene).unwrap_or_else(|e| panic!("{e}"));
    let ctx = common::context();
    {
        let mut r = Renderer::with_characters(&ctx, &run.characters(), 160, 90, CullOptions::default()).unwrap();
        let eye = run.camera_eye();
        let (mut talked, mut far) = (0, 0);
        for _ in 0..40 {
            run.step(&mut r, 160, 90).unwrap();
            let (talking, active, deltas) = run.morph_load();
            assert!(active >= talking && deltas >= active);
            talked += talking;
            for inst in &run.instances[0] {
                let d = Vec3::new(inst.world[3][0], inst.world[3][1], inst.world[3][2]).distance(eye);
                if d > 6.0 {
                    far += 1;
                    assert_eq!(inst.morph_count, 0, "an agent {d:.1} m away talks");
                }
            }
        }
        r.wait_all().unwrap();
        assert!(talked > 40, "agents within 6 m talked {talked} agent-frames in 40 frames");
        assert!(far > 0, "the test needs agents beyond the talk distance");
    }
    common::finish(ctx);
}

#[test]
fn talk_errors_name_the_scene_line_or_the_character() {
    let missing = talk_scene(4, 6.0, "").replace("moon_pie.txt", "no_such_file.txt");
    let e = horde::crowd::parse(&missing, std::path::Path::new("t.toml")).unwrap_err().to_string();
    assert!(e.contains("t.toml:") && e.contains("crowd.talk[0].phonemes") && e.contains("no such file"), "{e}");
    let bad = talk_scene(4, -1.0, "");
    let e = horde::crowd::parse(&bad, std::path::Path::new("t.toml")).unwrap_err().to_string();
    assert!(e.contains("crowd.talk[0].within"), "{e}");
    // A character without morph targets cannot talk: the error names it.
    let fox = talk_scene(4, 6.0, "").replace("builtin:humanoid", &common::asset("Fox/Fox.glb")).replace(
        "[[crowd.talk]]",
        "[crowd.clips]\nidle = { name = \"Survey\" }\nwalk = { name = \"Walk\" }\nrun = { name = \"Run\" }\n[[crowd.talk]]",
    );
    let scene = horde::crowd::parse(&fox, std::path::Path::new("t.toml")).unwrap();
    let e = horde::runtime::SceneRun::new(scene).err().expect("Fox has no morph targets").to_string();
    assert!(e.contains("needs morph targets") && e.contains("Fox.glb") && !e.contains('\n'), "{e}");
}
