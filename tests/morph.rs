//! Morph targets end to end (issue 12, section 1): `info` lists them, `pose` applies them
//! (by the clip, or `--weights` by hand) to AnimatedMorphCube, a rigid mesh with no skin,
//! in world space; bad `--weights` are one-line errors.

mod common;

use glam::{Mat4, Vec3};
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

fn horde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_horde")).args(args).env("HORDE_VALIDATE", "1").output().expect("run horde")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-morph-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const CUBE: &str = "AnimatedMorphCube/AnimatedMorphCube.glb";

fn pose(extra: &[&str], name: &str) -> Value {
    let d = scratch(name);
    let out = d.join("pose.json");
    let a = common::asset(CUBE);
    let o = horde(&[&["pose", a.as_str(), "--backend", "cpu", "--json", out.to_str().unwrap()], extra].concat());
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

fn positions(mesh: &Value) -> Vec<Vec3> {
    let p: Vec<f32> = mesh["positions"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    p.chunks_exact(3).map(Vec3::from_slice).collect()
}

#[test]
fn info_lists_targets_with_names_and_vertices_moved() {
    let o = horde(&["info", &common::asset(CUBE)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    let m = horde::asset::load(&common::asset(CUBE)).unwrap();
    let (a, b) = (m.primitives[0].morphs[0].vertices.len(), m.primitives[0].morphs[1].vertices.len());
    let want = format!("morph targets: 2 (default weights [0, 0]): thin ({a} vertices), angle ({b} vertices)");
    assert!(s.contains(&want), "no '{want}' in:\n{s}");
    assert!(s.contains("1 channels: weights LINEAR"), "{s}");
}

#[test]
fn pose_applies_weights_by_hand_in_world_space_unskinned() {
    let m = horde::asset::load(&common::asset(CUBE)).unwrap();
    let p = &m.primitives[0];
    // The node's TRS (rotation and scale 100), applied by hand.
    let n = &m.skeleton.nodes[0];
    let world = Mat4::from_scale_rotation_translation(n.rest.scale, n.rest.rotation, n.rest.translation);
    let json = pose(&["--time", "0", "--weights", "thin=1,angle=0.5"], "hand");
    let mesh = &json["meshes"][0];
    assert_eq!(json["meshes"].as_array().unwrap().len(), 1);
    assert_eq!(mesh["skinned"], false);
    assert_eq!(mesh["morph_weights"], serde_json::json!([1.0, 0.5]));
    assert!(json["joints"].as_array().unwrap().is_empty());
    let got = positions(mesh);
    assert_eq!(got.len(), 24);
    let (thin, angle) = (&p.morphs[0], &p.morphs[1]);
    let delta =
        |t: &horde::asset::MorphTarget, v: u32| t.vertices.binary_search(&v).map_or(Vec3::ZERO, |e| t.positions[e]);
    let mut moved = 0;
    for v in 0..24u32 {
        let local = p.positions[v as usize] + delta(thin, v) + 0.5 * delta(angle, v);
        let want = world.transform_point3(local);
        // Scale 100 on a 0.02-unit cube: positions near 1; f32 rounding of the two paths.
        assert!((got[v as usize] - want).length() < 1e-5, "vertex {v}: {} vs {want}", got[v as usize]);
        moved += (local != p.positions[v as usize]) as usize;
    }
    assert!(moved > 0 && moved < 24, "{moved} vertices moved");
}

#[test]
fn pose_follows_the_clip_weights() {
    let m = horde::asset::load(&common::asset(CUBE)).unwrap();
    let ch = &m.clips[0].morph_weights[0];
    // Between two keys of the 127 (LINEAR): the JSON's weights are the sampler's.
    let t = 0.5 * (ch.times[40] + ch.times[41]);
    let json = pose(&["--time", &t.to_string()], "clip");
    let mut w = [0.0f32; 2];
    horde::anim::sample::sample_morph_weights(ch, json["time"].as_f64().unwrap() as f32, &mut w);
    let got: Vec<f32> =
        json["meshes"][0]["morph_weights"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    assert_eq!(got, w);
    assert!(w.iter().any(|&x| x > 0.01), "the clip moves the cube at {t}: {w:?}");
    let rest = pose(&["--time", &t.to_string(), "--weights", "thin=0,angle=0"], "rest");
    let (a, b) = (positions(&json["meshes"][0]), positions(&rest["meshes"][0]));
    assert!(a.iter().zip(&b).any(|(a, b)| (*a - *b).length() > 1e-3), "the clip's weights change the shape");
}

#[test]
fn bad_weights_are_one_line_errors() {
    let d = scratch("bad");
    let out = d.join("pose.json");
    let a = common::asset(CUBE);
    for (extra, needle) in [
        (vec!["--weights", "wide=1"], "AnimatedMorphCube.glb has no morph target 'wide' (known: thin, angle)"),
        (vec!["--weights", "thin=nan"], "is not a finite number"),
        (vec!["--weights", "thin"], "expected NAME=VALUE"),
        (vec!["--skinning", "explicit", "--weights", "thin=0.5"], "has no morph targets; use lbs or dqs"),
    ] {
        let backend = if extra.contains(&"--backend") { vec![] } else { vec!["--backend", "cpu"] };
        let args =
            [&["pose", a.as_str(), "--time", "0", "--json", out.to_str().unwrap()][..], &backend, &extra].concat();
        let o = horde(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && !err.contains("panicked"), "{extra:?}: {err}");
        let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{extra:?}: {err}");
        assert!(lines[0].contains(needle), "{extra:?}: '{}' lacks '{needle}'", lines[0]);
        assert!(!out.exists());
    }
}

#[test]
fn morph_applies_before_skinning_on_a_hand_built_skinned_file() {
    // The hand-built chain with one sparse morph target (common::skinned_morph_glb).
    let (glb, moved, delta) = common::skinned_morph_glb();
    let d = scratch("skinned-morph");
    let path = d.join("chain-morph.glb");
    std::fs::write(&path, glb).unwrap();
    let model = horde::asset::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let p = &model.primitives[0];
    assert!(p.skinned && p.morphs.len() == 1 && p.morph_weights == [0.8]);
    assert_eq!(p.morphs[0].vertices, moved.iter().map(|&v| v as u32).collect::<Vec<_>>());
    let layers = [horde::anim::Layer::new(0, 1.0, 1.0)];
    let posed = horde::jobs::pose::pose_cpu(&model, &layers, horde::frame::SkinningMode::Lbs, None);
    assert_eq!(posed.morph_weights[0], [0.8]);
    // By hand: the delta is in bind space, so it turns with the joints: skin(base + w d).
    let pose = horde::jobs::cpu_pose_layers(&model, &layers, Mat4::IDENTITY);
    let mut bent = 0;
    for v in 0..p.positions.len() {
        let d = if v % 4 == 0 { 0.8 * delta } else { Vec3::ZERO };
        let mut want = Vec3::ZERO;
        for k in 0..8 {
            want += p.weights[v][k] * pose.palette[p.joints[v][k] as usize].transform_point3(p.positions[v] + d);
        }
        // Sums of 8 weighted matrices in another order: f32 rounding on a 2 m chain.
        let got = posed.positions[0][v];
        assert!((got - want).length() < 1e-5, "vertex {v}: {got} vs {want}");
        let mut after = d;
        for k in 0..8 {
            after += p.weights[v][k] * pose.palette[p.joints[v][k] as usize].transform_point3(p.positions[v]);
        }
        bent += ((got - after).length() > 1e-3) as usize;
    }
    assert!(bent > 0, "the clip bends the chain, so a delta added after skinning would differ");
}

#[test]
fn pose_gpu_equals_cpu_at_clip_times_and_by_hand() {
    // The GPU's morph stage against the oracle through `pose`: the clip's weights at time 0
    // (both 0: the base shape), at a key, between keys, and weights set by hand.
    let d = scratch("gpu");
    let a = common::asset(CUBE);
    let run = |backend: &str, extra: &[&str], tag: &str| -> Value {
        let out = d.join(format!("{backend}-{tag}.json"));
        let o = horde(&[&["pose", a.as_str(), "--backend", backend, "--json", out.to_str().unwrap()], extra].concat());
        assert!(o.status.success(), "{backend} {extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
    };
    for (k, extra) in [
        vec!["--time", "0"],
        vec!["--time", "1.25"],
        vec!["--time", "2.9"],
        vec!["--time", "0", "--weights", "thin=0.7,angle=-0.4"],
    ]
    .iter()
    .enumerate()
    {
        let tag = format!("case{k}");
        let (gpu, cpu) = (run("gpu", extra, &tag), run("cpu", extra, &tag));
        assert_eq!(gpu["meshes"][0]["morph_weights"], cpu["meshes"][0]["morph_weights"], "{extra:?}");
        assert_eq!(gpu["meshes"][0]["skinned"], false);
        let (g, c) = (positions(&gpu["meshes"][0]), positions(&cpu["meshes"][0]));
        assert_eq!(g.len(), 24);
        // Positions near 1 (scale 100); the GPU's 3x4 palette product and fused multiply-adds
        // round differently from the oracle's.
        let worst = g.iter().zip(&c).map(|(g, c)| (*g - *c).length()).fold(0.0, f32::max);
        assert!(worst < 1e-5, "{extra:?}: GPU and CPU differ by {worst}");
    }
}
