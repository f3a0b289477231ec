//! The GPU-against-oracle checks that tests/gpu_oracle.rs and tests/gpu_oracle_layers.rs
//! share: the cases (one instance per clip layer set, each with its own world transform), the
//! oracle's pose and skinning, and the comparison with its tolerances (stated and defended in
//! tests/gpu_oracle.rs).

use bytemuck::Zeroable;
use glam::{Mat4, Vec3};
use horde::anim::Layer;
use horde::asset::Model;
use horde::asset::Transform;
use horde::frame::{CharacterSpec, CullOptions, Renderer};
use horde::jobs::posed_bounds;
use horde::passes::dqs::Skinning;
use horde::passes::types::{oct_decode, FrameGpu, IkInstanceGpu, InstanceGpu};

/// Times to test for a clip: 0, up to 6 key times of its longest channel, the midpoints
/// after them, the clip end, and a time past the end (wraps).
pub fn test_times(model: &Model, clip: usize) -> Vec<f64> {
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

pub struct Case {
    pub layers: Vec<Layer>,
    pub world: Mat4,
    pub ik: IkInstanceGpu,
}

pub fn world_for(i: usize) -> Mat4 {
    let i = i as f32;
    Mat4::from_rotation_y(0.3 * i) * Mat4::from_translation(Vec3::new(i, 0.0, -0.5 * i))
}

pub fn cases(model: &Model) -> Vec<Case> {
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

pub fn load(rel: &str) -> Model {
    let path = if rel.starts_with("builtin:") { rel.to_string() } else { super::asset(rel) };
    horde::asset::load(&path).expect("load")
}

/// Every clip at its test times, skinned with LBS and with DQS.
pub fn check_asset(rel: &str) {
    let model = load(rel);
    let cases = cases(&model);
    check_cases(rel, &model, &cases);
    check_cases_skinned(super::context(), rel, &model, &cases, 1, Skinning::Dqs);
}

/// The oracle's pose for one case: blend, FK, palette.
pub fn oracle_pose(model: &Model, c: &Case) -> (Vec<Mat4>, Vec<Mat4>) {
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

pub fn check_cases(rel: &str, model: &Model, cases: &[Case]) {
    check_cases_in(super::context(), rel, model, cases, 1);
}

/// Run every case as one instance of one frame and compare with the oracle; the renderer must
/// have split the instances into at least `min_chunks` chunks.
pub fn check_cases_in(
    ctx: std::sync::Arc<horde::gpu::Context>,
    rel: &str,
    model: &Model,
    cases: &[Case],
    min_chunks: u32,
) {
    check_cases_skinned(ctx, rel, model, cases, min_chunks, Skinning::Lbs);
}

/// The oracle's skinned vertices of one primitive under `mode`.
pub fn oracle_skin(
    p: &horde::asset::Primitive,
    palette: &[Mat4],
    mode: Skinning,
    out: &mut horde::anim::SkinnedVertices,
) {
    match mode {
        Skinning::Lbs => horde::anim::skin_primitive(p, palette, out),
        Skinning::Dqs => {
            let mut dq = Vec::new();
            horde::anim::dqs::palette_to_dq(palette, &mut dq);
            horde::anim::dqs::skin_primitive_dqs(p, palette, &dq, out);
        }
    }
}

pub fn check_cases_skinned(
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
    super::finish(ctx);
}

/// Largest absolute difference in the 3x3 part and in the translation column.
pub fn matrix_diff(a: Mat4, b: Mat4) -> (f32, f32) {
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

/// Blended layers: pairs and triples of clips at assorted weights and times, a zero-weight
/// layer among live ones, all weights zero (rest pose), and four layers at once.
pub fn blend_cases(model: &Model) -> Vec<Case> {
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
