//! What the benchmark measures besides time: how far a crowd's own skinning is from LBS, the
//! pose error of animation LOD, and foot sliding. Each runs the CPU oracle on its own copy of
//! the scene (or on the main run's final state).

use super::{AnimLodError, SlidingReport};
use crate::error::Result;
use crate::frame::SkinningMode;
use crate::runtime::SceneRun;

/// Worst vertex distance (mm, world) between LBS and crowd 0's own skinning, over up to 64
/// agents at their current layers (LOD0 meshes, CPU oracles).
pub(super) fn worst_vs_lbs_mm(run: &SceneRun) -> f64 {
    use crate::anim::{self, Layer};
    let (model, desc) = (&run.models[0], &run.scene.crowds[0]);
    let explicit = run.vertex_anims[0].as_ref();
    let skel = &model.skeleton;
    let mut local = vec![crate::asset::Transform::IDENTITY; skel.nodes.len()];
    let mut mats = vec![glam::Mat4::IDENTITY; skel.nodes.len()];
    let mut pal = vec![glam::Mat4::IDENTITY; skel.palette.len()];
    let (mut dq, mut a, mut b) = (Vec::new(), anim::SkinnedVertices::default(), anim::SkinnedVertices::default());
    let n = run.crowds[0].len();
    let mut worst = 0f32;
    for i in (0..n).step_by((n / 64).max(1)).take(64) {
        let layers: Vec<Layer> = run.crowds[0].layers(i).to_vec();
        anim::sample_model(model, &layers, &mut local);
        anim::local_to_model(skel, &local, &mut mats);
        anim::model_to_palette(skel, &mats, glam::Mat4::IDENTITY, &mut pal);
        let mut at = 0;
        if let Some(va) = explicit {
            anim::explicit::play(va, &layers, 0, glam::Mat4::IDENTITY, &mut b);
        } else if desc.skinning == SkinningMode::Dqs {
            anim::dqs::palette_to_dq(&pal, &mut dq);
        }
        for p in &model.primitives {
            anim::skin_primitive(p, &pal, &mut a);
            if explicit.is_none() {
                match desc.skinning {
                    SkinningMode::Dqs => anim::dqs::skin_primitive_dqs(p, &pal, &dq, &mut b),
                    _ => anim::skin_primitive(p, &pal, &mut b),
                }
            }
            let off = if explicit.is_some() { at } else { 0 };
            for v in 0..p.positions.len() {
                worst = worst.max((a.positions[v] - b.positions[off + v]).length());
            }
            at += p.positions.len();
        }
    }
    worst as f64 * desc.scale as f64 * 1e3
}

pub(super) fn anim_lod_errors(scene: &crate::crowd::Scene, every: &[u32]) -> Result<Vec<AnimLodError>> {
    use crate::anim::{local_to_model, sample_model};
    let mut sc = scene.clone();
    sc.crowds.truncate(1);
    let agents = 24usize.min(sc.crowds[0].count as usize);
    sc.crowds[0].count = agents as u32;
    let scale = sc.crowds[0].scale;
    let mut run = SceneRun::new(sc)?;
    let model = run.models[0].clone();
    let skel = &model.skeleton;
    let frames = 240;
    // Per frame, per agent: model-space joint positions of the full update.
    let mut history: Vec<Vec<Vec<glam::Vec3>>> = Vec::new();
    let mut local = vec![crate::asset::Transform::IDENTITY; skel.nodes.len()];
    let mut mats = vec![glam::Mat4::IDENTITY; skel.nodes.len()];
    for _ in 0..frames {
        run.update(run.scene.time_step);
        let per_agent = (0..agents)
            .map(|a| {
                sample_model(&model, &run.crowds[0].layers(a), &mut local);
                local_to_model(skel, &local, &mut mats);
                mats.iter().map(|m| m.w_axis.truncate()).collect()
            })
            .collect();
        history.push(per_agent);
    }
    let mut out = Vec::new();
    for &k in every.iter().filter(|&&k| k > 1) {
        let mut errs = Vec::new();
        for f in k as usize..frames {
            for d in 1..k as usize {
                for a in 0..agents {
                    let e = history[f][a]
                        .iter()
                        .zip(&history[f - d][a])
                        .map(|(p, q)| (*p - *q).length())
                        .fold(0.0, f32::max);
                    // Model units to metres: the crowd's uniform scale (0.01 for the Fox).
                    errs.push(e * scale);
                }
            }
            // Offset 0 (the frame of the update) has no error.
            errs.extend(std::iter::repeat_n(0.0, agents));
        }
        errs.sort_by(|a, b| a.total_cmp(b));
        let n = errs.len().max(1);
        out.push(AnimLodError {
            every: k,
            mean_m: errs.iter().sum::<f32>() / n as f32,
            p95_m: errs[((0.95 * n as f32) as usize).min(n - 1)],
            max_m: *errs.last().unwrap_or(&0.0),
            samples: errs.len(),
        });
    }
    Ok(out)
}

/// The foot-sliding measure simulates the first crowd for 600 frames, all of it, since agents
/// steer around each other. Past this many agents it simulates a crowd of this many at the
/// same density instead (100,000 agents took 42 s of a one-frame benchmark).
const SLIDING_MAX_AGENTS: u32 = 2000;

pub(super) fn sliding(run: &SceneRun) -> Option<SlidingReport> {
    let (model, desc) = (run.models.first()?, run.scene.crowds.first()?);
    let mut desc = desc.clone();
    if desc.count > SLIDING_MAX_AGENTS {
        let f = SLIDING_MAX_AGENTS as f32 / desc.count as f32;
        desc.radius = desc.radius.map(|r| r * f.sqrt());
        desc.count = SLIDING_MAX_AGENTS;
    }
    let (frames, agents) = (600usize, 40usize.min(desc.count as usize));
    let st = crate::crowd::measure_foot_sliding(
        model,
        &desc,
        run.crowds[0].actions(),
        &run.terrain,
        frames,
        run.scene.time_step,
        agents,
    )
    .ok()?;
    Some(SlidingReport {
        median_mps: st.median_mps,
        p95_mps: st.p95_mps,
        max_mps: st.max_mps,
        planted_samples: st.planted_samples,
        agents,
        crowd_agents: desc.count as usize,
        seconds: frames as f32 * run.scene.time_step,
    })
}
