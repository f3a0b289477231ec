//! `horde stress verify`: a scene runs on the GPU, and every K-th frame a random sample of the
//! visible instances (spread over every LOD, and over the instances with IK overrides) is read
//! back and compared with the CPU oracle given exactly the inputs the GPU had: the same layers,
//! world matrix and IK overrides. Correctness under load, which a frame-rate demo cannot show.
//!
//! Checked per sampled instance: every node's model-space matrix (the fk pass's output) and
//! every skinned vertex of its LOD (position, and normal by angle). Tolerances are the GPU
//! tests' (tests/gpu_oracle.rs): 1e-4 of the character's posed bounding-box diagonal for joint
//! translations and positions (in world units: times the instance's scale), 1e-4 for the 3x3
//! part of joint matrices, 0.2 degrees for normals. Animation LOD is off in verify (every
//! instance resampled every frame), so that the oracle's pose is the GPU's.

use super::Rng;
use crate::anim::{self, ik::apply::apply_overrides};
use crate::asset::{Model, Transform};
use crate::frame::{CullOptions, Renderer};
use crate::passes::character::VertexSource;
use crate::passes::types::{oct_decode, IkInstanceGpu, InstanceGpu, NO_IK};
use crate::runtime::SceneRun;
use glam::Mat4;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Mismatch {
    pub frame: u32,
    pub character: usize,
    pub instance: u32,
    pub lod: u32,
    /// "node N (name)" or "vertex N", and what differed.
    pub what: String,
    pub error: f32,
    pub tolerance: f32,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct VerifyReport {
    pub frames: u32,
    /// Frames on which a sample was checked.
    pub checks: u32,
    pub instances_checked: u64,
    /// Instances checked at LOD0..LOD3.
    pub per_lod: [u64; 4],
    /// Instances checked that carried IK overrides.
    pub with_ik: u64,
    pub vertices_checked: u64,
    /// Worst errors over everything checked, relative to each tolerance (1 = at the limit).
    pub worst_position_ratio: f32,
    pub worst_joint_ratio: f32,
    pub worst_normal_deg: f32,
    /// The first 20 mismatches.
    pub mismatches: Vec<Mismatch>,
    pub mismatch_count: u64,
}

/// What the oracle says for one instance: model matrices and the skinned LOD0 vertices of
/// every primitive, plus the authored LOD primitives' when the file has them.
struct OraclePose {
    model: Vec<Mat4>,
    skinned: Vec<anim::SkinnedVertices>,
    authored: Vec<Vec<anim::SkinnedVertices>>,
}

/// How a crowd's instances are checked: its skeletal skinning, and its bake with the first
/// explicit LOD (explicit instances are compared with `anim::explicit::play`).
#[derive(Clone, Copy)]
struct Motion<'a> {
    skinning: crate::passes::dqs::Skinning,
    explicit: Option<(&'a crate::anim::explicit::VertexAnim, u32)>,
}

fn oracle(
    m: &Model,
    inst: &InstanceGpu,
    ik: Option<&IkInstanceGpu>,
    skinning: crate::passes::dqs::Skinning,
) -> OraclePose {
    let skel = &m.skeleton;
    let layers = inst.active_layers();
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    anim::sample_model(m, &layers, &mut local);
    if let Some(ik) = ik {
        apply_overrides(&mut local, ik);
    }
    let mut model = vec![Mat4::IDENTITY; skel.nodes.len()];
    anim::local_to_model(skel, &local, &mut model);
    let mut pal = vec![Mat4::IDENTITY; skel.palette.len()];
    anim::model_to_palette(skel, &model, Mat4::from_cols_array_2d(&inst.world), &mut pal);
    let mut dq = Vec::new();
    anim::dqs::palette_to_dq(&pal, &mut dq);
    let skin = |p: &crate::asset::Primitive| {
        let mut out = anim::SkinnedVertices::default();
        match skinning {
            crate::passes::dqs::Skinning::Lbs => anim::skin_primitive(p, &pal, &mut out),
            crate::passes::dqs::Skinning::Dqs => anim::dqs::skin_primitive_dqs(p, &pal, &dq, &mut out),
        }
        out
    };
    OraclePose {
        skinned: m.primitives.iter().map(skin).collect(),
        authored: m.lods.iter().map(|level| level.iter().map(skin).collect()).collect(),
        model,
    }
}

/// Tolerance base per character: its posed bounding-box diagonal (model units).
fn diagonal(m: &Model) -> f32 {
    let (lo, hi) = crate::jobs::posed_bounds(m, (!m.clips.is_empty()).then_some(0), 0.0);
    (hi - lo).length().max(1e-6)
}

fn max_scale(w: Mat4) -> f32 {
    w.x_axis.truncate().length().max(w.y_axis.truncate().length()).max(w.z_axis.truncate().length())
}

/// Pick up to `n` visible instances: round-robin over the LODs present and the instances
/// with IK, so each kind is represented when it exists.
fn pick(visible: &[(u32, u32)], has_ik: impl Fn(u32) -> bool, n: usize, r: &mut Rng) -> Vec<(u32, u32)> {
    let mut groups: Vec<Vec<(u32, u32)>> = vec![Vec::new(); 5];
    for &(i, lod) in visible {
        groups[if has_ik(i) { 4 } else { lod as usize }].push((i, lod));
    }
    for g in &mut groups {
        r.shuffle(g);
    }
    let mut out = Vec::new();
    while out.len() < n && groups.iter().any(|g| !g.is_empty()) {
        for g in &mut groups {
            if let Some(x) = g.pop() {
                if out.len() < n {
                    out.push(x);
                }
            }
        }
    }
    out
}

/// Compare one instance; returns the mismatches (at most a few per instance).
#[allow(clippy::too_many_arguments)]
fn check_instance(
    rep: &mut VerifyReport,
    frame: u32,
    c: usize,
    i: u32,
    m: &Model,
    diag: f32,
    inst: &InstanceGpu,
    ik: Option<&IkInstanceGpu>,
    got: &crate::frame::InstanceReadback,
    sources: &[VertexSource],
    motion: Motion,
) -> Vec<Mismatch> {
    let world = Mat4::from_cols_array_2d(&inst.world);
    if let Some((va, _)) = motion.explicit.filter(|&(_, from)| got.lod >= from) {
        return check_explicit(rep, frame, c, i, diag, inst, got, va);
    }
    let o = oracle(m, inst, ik, motion.skinning);
    let (tol_j, tol_p) = (1e-4 * diag, 1e-4 * diag * max_scale(world));
    let mut bad = Vec::new();
    let mut report = |what: String, error: f32, tolerance: f32| {
        if bad.len() < 3 {
            bad.push(Mismatch { frame, character: c, instance: i, lod: got.lod, what, error, tolerance });
        }
    };
    for (n, (g, e)) in got.globals.iter().zip(&o.model).enumerate() {
        let (ga, ea) = (g.to_cols_array(), e.to_cols_array());
        let rot = (0..12).filter(|k| k % 4 != 3).map(|k| (ga[k] - ea[k]).abs()).fold(0.0, f32::max);
        let tr = (g.w_axis.truncate() - e.w_axis.truncate()).length();
        rep.worst_joint_ratio = rep.worst_joint_ratio.max(tr / tol_j).max(rot / 1e-4);
        if tr > tol_j || rot > 1e-4 || !tr.is_finite() || !rot.is_finite() {
            let name = &m.skeleton.nodes[n].name;
            report(
                format!("node {n} ({name}) model matrix: translation off by {tr}, 3x3 by {rot}"),
                tr.max(rot),
                tol_j,
            );
        }
    }
    for (k, (v, s)) in got.skinned.iter().zip(sources).enumerate() {
        let src = match s.authored_level {
            0 => &o.skinned[s.prim as usize],
            l => &o.authored[l as usize - 1][s.prim as usize],
        };
        let (p, n) = (src.positions[s.vertex as usize], src.normals[s.vertex as usize]);
        let d = (v.position() - p).length();
        rep.worst_position_ratio = rep.worst_position_ratio.max(d / tol_p);
        if d > tol_p || !d.is_finite() {
            report(format!("vertex {k} position {:?}, oracle {p:?}", v.position()), d, tol_p);
        }
        if n.length_squared() > 0.5 {
            let ang = oct_decode(v.normal).dot(n.normalize()).clamp(-1.0, 1.0).acos().to_degrees();
            rep.worst_normal_deg = rep.worst_normal_deg.max(ang);
            if ang > 0.2 {
                report(format!("vertex {k} normal off by {ang} degrees"), ang, 0.2);
            }
        }
    }
    rep.vertices_checked += got.skinned.len() as u64;
    bad
}

/// An explicit instance: no skeleton ran, so only its played-back vertices are compared,
/// with `anim::explicit::play` at its LOD.
#[allow(clippy::too_many_arguments)]
fn check_explicit(
    rep: &mut VerifyReport,
    frame: u32,
    c: usize,
    i: u32,
    diag: f32,
    inst: &InstanceGpu,
    got: &crate::frame::InstanceReadback,
    va: &crate::anim::explicit::VertexAnim,
) -> Vec<Mismatch> {
    let world = Mat4::from_cols_array_2d(&inst.world);
    let tol_p = 1e-4 * diag * max_scale(world);
    let layers = inst.active_layers();
    let mut out = anim::SkinnedVertices::default();
    anim::explicit::play(va, &layers, got.lod as usize, world, &mut out);
    let mut bad = Vec::new();
    for (k, v) in got.skinned.iter().enumerate() {
        let p = out.positions[k];
        let d = (v.position() - p).length();
        rep.worst_position_ratio = rep.worst_position_ratio.max(d / tol_p);
        if (d > tol_p || !d.is_finite()) && bad.len() < 3 {
            let what = format!("explicit vertex {k} position {:?}, oracle {p:?}", v.position());
            bad.push(Mismatch { frame, character: c, instance: i, lod: got.lod, what, error: d, tolerance: tol_p });
        }
        let n = out.normals[k];
        if n.length_squared() > 0.5 {
            let ang = oct_decode(v.normal).dot(n).clamp(-1.0, 1.0).acos().to_degrees();
            rep.worst_normal_deg = rep.worst_normal_deg.max(ang);
            if ang > 0.2 && bad.len() < 3 {
                let what = format!("explicit vertex {k} normal off by {ang} degrees");
                bad.push(Mismatch { frame, character: c, instance: i, lod: got.lod, what, error: ang, tolerance: 0.2 });
            }
        }
    }
    rep.vertices_checked += got.skinned.len() as u64;
    bad
}

/// Sample and check the last completed frame.
fn check_frame(
    r: &Renderer,
    run: &SceneRun,
    frame: u32,
    sample: usize,
    rng: &mut Rng,
    rep: &mut VerifyReport,
    diags: &[f32],
) -> crate::Result<()> {
    rep.checks += 1;
    for (c, m) in run.models.iter().enumerate() {
        let inst = &run.instances[c];
        let ik_list = run.ik.get(c).map(|v| v.as_slice()).unwrap_or(&[]);
        let has_ik = |i: u32| inst.get(i as usize).is_some_and(|x| x.ik != NO_IK);
        let visible = r.visible_instances(c)?;
        for (i, _) in pick(&visible, has_ik, sample, rng) {
            let Some(got) = r.read_instance(c, i)? else { continue };
            let x = &inst[i as usize];
            let ik = (x.ik != NO_IK).then(|| &ik_list[x.ik as usize]);
            let sources = &r.lod_sources(c)[got.lod as usize];
            let desc = &run.scene.crowds[c];
            let motion = Motion {
                skinning: desc.skinning.skeletal(),
                explicit: run.vertex_anims[c].as_ref().map(|va| (va, desc.explicit_from().unwrap_or(0))),
            };
            let bad = check_instance(rep, frame, c, i, m, diags[c], x, ik, &got, sources, motion);
            rep.instances_checked += 1;
            rep.per_lod[got.lod as usize] += 1;
            rep.with_ik += ik.is_some() as u64;
            rep.mismatch_count += bad.len() as u64;
            for b in bad {
                if rep.mismatches.len() < 20 {
                    rep.mismatches.push(b);
                }
            }
        }
    }
    Ok(())
}

pub struct VerifySettings {
    pub frames: u32,
    pub every: u32,
    pub sample: usize,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    /// Test hook: corrupt one palette word on the GPU (see `Renderer::corrupt_palette`).
    pub corrupt_palette: bool,
}

/// Run `frames` frames of `run` and check every `every`-th; the verdict is in the report.
pub fn verify(
    ctx: &std::sync::Arc<crate::gpu::Context>,
    run: &mut SceneRun,
    opts: CullOptions,
    s: &VerifySettings,
    progress: &dyn Fn(u32),
) -> crate::Result<VerifyReport> {
    let opts = CullOptions { anim_every: [1; 4], ..opts };
    let mut r = super::scene_renderer(ctx, run, opts, s.width, s.height)?;
    if s.corrupt_palette {
        r.corrupt_palette = Some(1.0e3);
    }
    let diags: Vec<f32> = run.models.iter().map(diagonal).collect();
    let mut rng = Rng::new(s.seed, 0x5eed);
    let mut rep = VerifyReport { frames: s.frames, ..Default::default() };
    let mut checks = 0u32;
    for f in 0..s.frames {
        let checked = (f + 1) % s.every.max(1) == 0 || f + 1 == s.frames;
        // Every other checked frame runs the FK variant that renders, which keeps only the
        // model matrices it needs (its skinned vertices are checked); the others the read-back
        // variant (model matrices and skinned vertices checked).
        if checked {
            match checks % 2 {
                0 => r.keep_model_matrices()?,
                _ => r.release_model_matrices(),
            }
            checks += 1;
        }
        run.step(&mut r, s.width, s.height)?;
        if checked {
            r.wait_all()?;
            check_frame(&r, run, f, s.sample, &mut rng, &mut rep, &diags)?;
        }
        progress(f + 1);
    }
    r.wait_all()?;
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_covers_every_lod_and_the_ik_instances() {
        let visible: Vec<(u32, u32)> = (0..400).map(|i| (i, i % 4)).collect();
        let mut r = Rng::new(3, 0);
        let got = pick(&visible, |i| i % 50 == 7, 10, &mut r);
        assert_eq!(got.len(), 10);
        for l in 0..4 {
            assert!(got.iter().any(|&(i, lod)| lod == l && i % 50 != 7), "LOD{l} missing: {got:?}");
        }
        assert!(got.iter().any(|&(i, _)| i % 50 == 7), "no IK instance: {got:?}");
        // Fewer visible than asked: all of them, once.
        let few = pick(&visible[..3], |_| false, 64, &mut r);
        assert_eq!(few.len(), 3);
    }
}
