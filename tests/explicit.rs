//! Explicit (baked vertex) animation: the bake against the skeletal oracle, the explicit pass
//! against its oracle (`anim::explicit::play`), the hybrid crowd (skeletal near, explicit
//! from a LOD on), and the file format.
//!
//! Tolerances: GPU against the explicit oracle as in gpu_oracle.rs (1e-4 of the posed
//! diagonal for positions, 0.2 degrees for normals: the same f32 decode, lerp and matrix, up
//! to fused multiply-adds). A bake at its own sample times against the skeletal oracle: Q32
//! stores the oracle's floats, so 1e-6 of the diagonal (the time-to-sample arithmetic); Q16
//! rounds each axis to the nearest of 65,536 steps over the clip's box, so half a step per
//! axis (|step| / 2 as a vector) plus that 1e-6. Normals are octahedral snorm16 both ways:
//! 0.05 degrees.

mod common;

use bytemuck::Zeroable;
use glam::{Mat4, Vec3};
use horde::anim::explicit::{play, Quantize, VertexAnim};
use horde::anim::{Layer, SkinnedVertices};
use horde::asset::{Model, Transform};
use horde::bake::vertex_anim::{self, VaOptions};
use horde::frame::{CharacterSpec, CullOptions, Explicit, Renderer};
use horde::jobs::posed_bounds;
use horde::passes::dqs::Skinning;
use horde::passes::types::{oct_decode, FrameGpu, InstanceGpu, C_SKELETAL, C_UPDATE};

fn load(rel: &str) -> Model {
    let path = if rel.starts_with("builtin:") { rel.to_string() } else { common::asset(rel) };
    horde::asset::load(&path).expect("load")
}

fn bake(model: &Model, quantize: Quantize, fps: f32, clips: &[&str]) -> VertexAnim {
    let o = VaOptions { fps, quantize, clips: clips.iter().map(|s| s.to_string()).collect(), skinning: Skinning::Lbs };
    vertex_anim::bake(model, &o, &mut |_, _| {}).expect("bake")
}

fn diag(model: &Model) -> f32 {
    let (lo, hi) = posed_bounds(model, Some(0), 0.0);
    (hi - lo).length()
}

/// The skeletal oracle (LBS, world identity) of every LOD0 vertex of `model` under `layers`.
fn skeletal(model: &Model, layers: &[Layer]) -> SkinnedVertices {
    let skel = &model.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    horde::anim::sample_blended(skel, &model.clips, layers, &mut local);
    let mut m = vec![Mat4::IDENTITY; skel.nodes.len()];
    horde::anim::local_to_model(skel, &local, &mut m);
    let mut pal = vec![Mat4::IDENTITY; skel.palette.len()];
    horde::anim::model_to_palette(skel, &m, Mat4::IDENTITY, &mut pal);
    let mut all = SkinnedVertices::default();
    let mut out = SkinnedVertices::default();
    for p in &model.primitives {
        horde::anim::skin_primitive(p, &pal, &mut out);
        all.positions.extend_from_slice(&out.positions);
        all.normals.extend_from_slice(&out.normals);
        all.tangents.extend_from_slice(&out.tangents);
    }
    all
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

fn check_bake_against_skeletal(rel: &str, q: Quantize) {
    let model = load(rel);
    let va = bake(&model, q, 30.0, &[]);
    let d = diag(&model);
    assert_eq!(va.clips.len(), model.clips.len() + 1, "every clip and the rest pose");
    let (mut worst_p, mut worst_n, mut worst_mid) = (0f32, 0f32, 0f32);
    for (slot, c) in va.clips.iter().enumerate() {
        let Some(clip) = c.clip else { continue };
        let bound = match q {
            Quantize::Q16 => 0.5 * c.step.length() + 1e-6 * d,
            Quantize::Q32 => 1e-6 * d,
        };
        for k in 0..=c.frames {
            let t = c.duration * k as f32 / c.frames as f32;
            let cpu = skeletal(&model, &[Layer::new(clip, t, 1.0)]);
            for v in 0..va.lod_vertices[0] {
                let got = va.play_vertex(slot, 0, t, v);
                let e = (got.position - cpu.positions[v as usize]).length();
                assert!(
                    e <= bound,
                    "{rel} {q:?} clip {} sample {k} vertex {v}: {e} m from the skeletal pose (bound {bound})",
                    c.name
                );
                worst_p = worst_p.max(e);
                let a = angle_deg(got.normal, cpu.normals[v as usize]);
                assert!(a <= 0.05, "{rel} clip {} sample {k} vertex {v}: normal {a} degrees off", c.name);
                worst_n = worst_n.max(a);
            }
            // Half-way to the next sample: the lerp of the two neighbours, nothing else.
            if k < c.frames {
                let tm = c.duration * (k as f32 + 0.5) / c.frames as f32;
                for v in (0..va.lod_vertices[0]).step_by(7) {
                    let (a, b) = (va.vertex(slot, 0, k, v), va.vertex(slot, 0, k + 1, v));
                    let mid = va.play_vertex(slot, 0, tm, v).position;
                    let e = (mid - (a.position + b.position) * 0.5).length();
                    assert!(e <= 1e-5 * d, "{rel} clip {} between samples {k} and {}: {e}", c.name, k + 1);
                    worst_mid = worst_mid.max(e);
                }
            }
        }
    }
    eprintln!(
        "{rel} {q:?}: {} KiB, worst {worst_p:.2e} m at samples ({:.2e} of the diagonal), normal {worst_n:.3} deg, mid-sample lerp {worst_mid:.1e} m",
        va.bytes() / 1024,
        worst_p / d
    );
}

#[test]
fn bake_at_its_samples_equals_the_skeletal_pose_within_quantisation_builtin() {
    check_bake_against_skeletal("builtin:humanoid", Quantize::Q16);
    check_bake_against_skeletal("builtin:humanoid", Quantize::Q32);
}

#[test]
fn bake_at_its_samples_equals_the_skeletal_pose_within_quantisation_fox() {
    check_bake_against_skeletal("Fox/Fox.glb", Quantize::Q16);
    check_bake_against_skeletal("Fox/Fox.glb", Quantize::Q32);
}

/// Instances that exercise playback: every clip at assorted times, two-clip blends, a
/// zero-weight layer, no layer (rest pose).
fn cases(model: &Model) -> Vec<(Vec<Layer>, Mat4)> {
    let n = model.clips.len() as u32;
    let mut v = Vec::new();
    for c in 0..n {
        let d = model.clips[c as usize].duration;
        for f in [0.0, 0.013, 0.37, 0.5, 0.999, 1.0] {
            v.push(vec![Layer::new(c, d * f, 1.0)]);
        }
    }
    let l = |c: u32, f: f32, w: f32| Layer::new(c % n, model.clips[(c % n) as usize].duration * f, w);
    v.push(vec![l(0, 0.2, 0.3), l(1, 0.6, 0.7)]);
    v.push(vec![l(1, 0.1, 0.5), l(2, 0.9, 0.25), l(0, 0.4, 0.25)]);
    v.push(vec![l(1, 0.3, 0.0), l(2, 0.45, 2.0)]);
    v.push(vec![]);
    v.into_iter()
        .enumerate()
        .map(|(i, layers)| {
            let w = Mat4::from_rotation_y(0.4 * i as f32) * Mat4::from_translation(Vec3::new(i as f32, 0.0, 0.3));
            (layers, w)
        })
        .collect()
}

fn check_gpu_explicit(rel: &str, q: Quantize, only: &[&str]) {
    let model = load(rel);
    let va = bake(&model, q, 30.0, only);
    let cases = cases(&model);
    let n = cases.len() as u32;
    let d = diag(&model);
    let ctx = common::context();
    {
        let spec = CharacterSpec {
            model: &model,
            instances: n,
            skinning: Skinning::Lbs,
            explicit: Some(Explicit { anim: &va, from_lod: 0 }),
            impostor: None,
        };
        let mut r = Renderer::with_characters(&ctx, &[spec], 64, 64, CullOptions::off()).unwrap();
        let inst: Vec<InstanceGpu> = cases.iter().map(|(l, w)| InstanceGpu::with_layers(*w, l, [1.0; 4])).collect();
        let t = r.frame(&FrameGpu::zeroed(), &inst, true).unwrap();
        let c = t.counters[0];
        assert_eq!((c[C_UPDATE], c[C_SKELETAL]), (0, 0), "explicit instances are neither sampled nor skinned");
        let skinned = r.read_skinned(n).unwrap();
        let verts = model.vertex_count();
        let mut out = SkinnedVertices::default();
        let (mut worst_p, mut worst_n) = (0f32, 0f32);
        for (i, (layers, world)) in cases.iter().enumerate() {
            play(&va, layers, 0, *world, &mut out);
            for v in 0..verts {
                let g = skinned[i * verts + v];
                let e = (g.position() - out.positions[v]).length();
                assert!(
                    e <= 1e-4 * d,
                    "{rel} {q:?} case {i} {layers:?} vertex {v}: gpu {:?} cpu {:?}",
                    g.position(),
                    out.positions[v]
                );
                worst_p = worst_p.max(e / d);
                let a = angle_deg(oct_decode(g.normal), out.normals[v]);
                assert!(a <= 0.2, "{rel} case {i} vertex {v}: normal {a} degrees off");
                worst_n = worst_n.max(a);
            }
        }
        eprintln!("{rel} {q:?} explicit: {n} cases, worst position {worst_p:.2e} x diag, normal {worst_n:.3} deg");
    }
    common::finish(ctx);
}

#[test]
fn gpu_explicit_equals_its_oracle_builtin_q16() {
    check_gpu_explicit("builtin:humanoid", Quantize::Q16, &[]);
}

#[test]
fn gpu_explicit_equals_its_oracle_fox_q32() {
    check_gpu_explicit("Fox/Fox.glb", Quantize::Q32, &[]);
}

#[test]
fn gpu_explicit_ignores_clips_that_were_not_baked() {
    // Only the walk is baked: run and idle layers fall away, a run-only instance shows the rest
    // pose, on the GPU exactly as in the oracle.
    check_gpu_explicit("builtin:humanoid", Quantize::Q16, &["walk"]);
}

#[test]
fn hybrid_crowd_is_skeletal_near_and_explicit_from_lod2() {
    let model = load("builtin:humanoid");
    let va = bake(&model, Quantize::Q16, 30.0, &[]);
    let walk = model.find_clip("walk").unwrap() as u32;
    let (w, h) = (256, 256);
    // A line of instances going away from the camera: LOD0 near, LOD3 far.
    let eye = Vec3::new(0.0, 1.0, 4.0);
    let mut f = FrameGpu::zeroed();
    let fov = 50f32.to_radians();
    let vp = Mat4::perspective_rh(fov, 1.0, 0.1, 500.0) * Mat4::look_at_rh(eye, Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
    f.view_proj = vp.to_cols_array_2d();
    f.camera_pos = eye.extend(1.0).to_array();
    f.proj_scale = horde::frame::proj_scale(fov, h);
    let n = 24u32;
    let worlds: Vec<Mat4> =
        (0..n).map(|i| Mat4::from_translation(Vec3::new(0.0, 0.0, -(i as f32).powf(1.6)))).collect();
    let layers: Vec<Vec<Layer>> = (0..n).map(|i| vec![Layer::new(walk, 0.05 * i as f32, 1.0)]).collect();
    let ctx = common::context();
    {
        let spec = CharacterSpec {
            model: &model,
            instances: n,
            skinning: Skinning::Lbs,
            explicit: Some(Explicit { anim: &va, from_lod: 2 }),
            impostor: None,
        };
        let opts = CullOptions { anim_every: [1; 4], lod_px: Some([50.0, 30.0, 15.0]), ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[spec], w, h, opts).unwrap();
        r.keep_model_matrices().unwrap();
        let inst: Vec<InstanceGpu> =
            (0..n as usize).map(|i| InstanceGpu::with_layers(worlds[i], &layers[i], [1.0; 4])).collect();
        let t = r.frame(&f, &inst, true).unwrap();
        let vis = r.visible_instances(0).unwrap();
        let near = vis.iter().filter(|v| v.1 < 2).count() as u32;
        let far = vis.len() as u32 - near;
        assert!(near >= 2 && far >= 2, "the line spans skeletal and explicit LODs: {vis:?}");
        let c = t.counters[0];
        assert_eq!((c[C_UPDATE], c[C_SKELETAL]), (near, near), "only the skeletal instances are sampled and skinned");
        let d = diag(&model);
        let sources = r.lod_sources(0).to_vec();
        let mut out = SkinnedVertices::default();
        for &(i, lod) in &vis {
            let got = r.read_instance(0, i).unwrap().unwrap();
            let want: Vec<Vec3> = if lod >= 2 {
                play(&va, &layers[i as usize], lod as usize, worlds[i as usize], &mut out);
                out.positions.clone()
            } else {
                let cpu = skeletal(&model, &layers[i as usize]);
                sources[lod as usize]
                    .iter()
                    .map(|s| worlds[i as usize].transform_point3(cpu.positions[s.vertex as usize]))
                    .collect()
            };
            assert_eq!(got.skinned.len(), want.len(), "instance {i} LOD{lod}");
            for (v, (g, c)) in got.skinned.iter().zip(&want).enumerate() {
                let e = (g.position() - *c).length();
                assert!(e <= 1e-4 * d, "instance {i} LOD{lod} vertex {v}: {e} m off");
            }
        }
        eprintln!("hybrid: {near} skeletal, {far} explicit instances");
    }
    common::finish(ctx);
}

#[test]
fn vertex_anim_file_round_trips_and_refuses_damage() {
    let model = load("builtin:humanoid");
    let o = VaOptions { clips: vec!["walk".into()], ..Default::default() };
    let va = vertex_anim::bake(&model, &o, &mut |_, _| {}).unwrap();
    let bytes = vertex_anim::to_bytes(&va, 0x1234_5678_9abc_def0, Skinning::Dqs);
    let p = std::path::Path::new("walk.hva");
    let (back, key, skin) = vertex_anim::from_bytes(&bytes, p).unwrap();
    assert_eq!((back, key, skin), (va, 0x1234_5678_9abc_def0, Skinning::Dqs));
    let err = |b: &[u8]| vertex_anim::from_bytes(b, p).unwrap_err().to_string();
    assert!(err(&bytes[..bytes.len() - 9]).contains("checksum"), "{}", err(&bytes[..bytes.len() - 9]));
    assert!(err(&bytes[..10]).contains("checksum") || err(&bytes[..10]).contains("magic"));
    let mut flipped = bytes.clone();
    flipped[200] ^= 0x40;
    assert!(err(&flipped).contains("walk.hva: checksum mismatch"), "{}", err(&flipped));
    let mut magic = bytes.clone();
    magic[0] = b'X';
    assert!(err(&magic).contains("bad magic"));
    assert!(err(&[]).contains("bad magic"));
}

#[test]
fn explicit_error_against_the_skeletal_pose_single_clips_and_blends() {
    // What explicit playback costs in accuracy on the built-in at 30 samples/s: a single
    // clip between samples (chords instead of arcs) stays within 25 mm (17.4 mm measured, at
    // the run's feet); a walk/run blend
    // (vertex lerp of two poses instead of the pose of the blended skeleton) costs more, and
    // the figure is printed for the README.
    let model = load("builtin:humanoid");
    let va = bake(&model, Quantize::Q16, 30.0, &[]);
    let (walk, run) = (model.find_clip("walk").unwrap() as u32, model.find_clip("run").unwrap() as u32);
    let mut out = SkinnedVertices::default();
    let worst = |layers: &[Layer], out: &mut SkinnedVertices| {
        play(&va, layers, 0, Mat4::IDENTITY, out);
        let cpu = skeletal(&model, layers);
        out.positions.iter().zip(&cpu.positions).map(|(a, b)| (*a - *b).length()).fold(0.0, f32::max)
    };
    let mut single = 0f32;
    for clip in 0..model.clips.len() as u32 {
        let d = model.clips[clip as usize].duration;
        for k in 0..40 {
            let t = d * (k as f32 + 0.5) / 40.0;
            single = single.max(worst(&[Layer::new(clip, t, 1.0)], &mut out));
        }
    }
    let mut blend = 0f32;
    for k in 0..20 {
        let f = k as f32 / 20.0;
        let w = 0.25 + 0.5 * (k % 3) as f32 / 2.0;
        let layers = [
            Layer::new(walk, model.clips[walk as usize].duration * f, w),
            Layer::new(run, model.clips[run as usize].duration * f, 1.0 - w),
        ];
        blend = blend.max(worst(&layers, &mut out));
    }
    eprintln!(
        "explicit vs skeletal LBS, built-in, 30 samples/s: single clips worst {:.1} mm, walk/run blends worst {:.1} mm",
        single * 1e3,
        blend * 1e3
    );
    assert!(single < 0.025, "single clips: {} mm", single * 1e3);
    assert!(blend > single, "a blend of two poses' vertices is not the blended skeleton's pose");
}
