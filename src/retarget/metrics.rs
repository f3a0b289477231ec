//! How good a retarget is, measured on the target's poses against the source's.
//!
//! * **Foot sliding**: the horizontal speed of the target foot's slower contact point (heel
//!   or ball: contacts.rs, [`slip`]) relative to the ground (the
//!   source's ground velocity carried over: zero with root motion, the walking speed in
//!   place) during the source's detected contacts (target units a second; metres for a glTF
//!   in metres), median and p95.
//! * **Bone lengths**: the largest change of any target bone's length (node to parent) from
//!   its rest length (all but the root and carried bones, whose translation is set), as a fraction of the target's leg length. Retargeting keeps the target's
//!   own lengths, so this is float rounding.
//! * **End-effector path error**: hands and feet against the source's, carried into the
//!   target's frame and scaled by the leg ratio, as a fraction of the target's leg length
//!   (mean and p95 over samples and effectors).
//! * **Ground penetration**: how far the target's ankle and toe joints go below their rest
//!   heights (the rest pose stands on the ground), largest, as a fraction of the leg length.

use super::contacts::{percentile, slip, Contacts, FootGeom};
use super::{posed_model, Plan, Rigged};
use crate::anim::local_to_model;
use crate::asset::rig;
use crate::asset::Transform;
use glam::Mat4;
use serde::Serialize;

#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Metrics {
    pub sliding_median: f32,
    pub sliding_p95: f32,
    /// Samples in contact, both feet together.
    pub contact_samples: usize,
    pub bone_length_error: f32,
    pub effector_error_mean: f32,
    pub effector_error_p95: f32,
    pub penetration: f32,
}

/// Measure target poses `frames` (local transforms at `times`) retargeted from `clip` of
/// `source` with `plan`, given the source's contacts.
pub fn measure(
    source: &Rigged,
    clip: usize,
    target: &Rigged,
    plan: &Plan,
    contacts: &Contacts,
    times: &[f32],
    frames: &[Vec<Transform>],
) -> Metrics {
    let skel = &target.model.skeleton;
    let leg = target.map.leg_length.max(1e-6);
    let rest = &plan.target_rest;
    let mut model = vec![Mat4::IDENTITY; skel.nodes.len()];
    let posed: Vec<Vec<Mat4>> = frames
        .iter()
        .map(|f| {
            local_to_model(skel, f, &mut model);
            model.clone()
        })
        .collect();
    let pos = |m: &[Mat4], i: u32| m[i as usize].w_axis.truncate();
    let mut m = Metrics::default();
    // Sliding: the contact point's velocity against the ground's, between consecutive
    // samples both in contact.
    let mut slide = Vec::new();
    let ground = plan.c * contacts.ground_velocity * plan.k;
    for s in 0..2 {
        let Some(g) = FootGeom::new(target, s) else { continue };
        let on = &contacts.sides[s];
        for k in 1..posed.len() {
            if on[k] && on[k - 1] && times[k] > times[k - 1] {
                slide.push(slip(&g, &posed[k - 1], &posed[k], times[k] - times[k - 1], ground).0);
            }
        }
    }
    m.contact_samples = slide.len();
    m.sliding_median = percentile(&mut slide, 0.5);
    m.sliding_p95 = percentile(&mut slide, 0.95);
    // Bone lengths.
    // Bones whose translation the retarget sets (the root, carried ones) have no fixed length.
    let moved: Vec<u32> = std::iter::once(plan.root).chain(plan.carried.iter().map(|c| c.0)).collect();
    let mut worst = 0f32;
    for p in &posed {
        for (i, n) in skel.nodes.iter().enumerate() {
            if moved.contains(&(i as u32)) {
                continue;
            }
            if let Some(par) = n.parent {
                let l0 = pos(rest, i as u32).distance(pos(rest, par));
                let l = pos(p, i as u32).distance(pos(p, par));
                worst = worst.max((l - l0).abs());
            }
        }
    }
    m.bone_length_error = worst / leg;
    // End effectors.
    let effectors: Vec<(u32, u32)> = (0..2)
        .flat_map(|s| [rig::HAND, rig::FOOT].map(|b| rig::side_base(s) + b))
        .filter_map(|b| Some((source.map.get(b)?, target.map.get(b)?)))
        .collect();
    let mut err = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        let src = posed_model(source.model, &source.model.clips[clip], t);
        for &(s, tg) in &effectors {
            let want = plan.c * pos(&src, s) * plan.k;
            err.push(pos(&posed[k], tg).distance(want) / leg);
        }
    }
    m.effector_error_mean = if err.is_empty() { 0.0 } else { err.iter().sum::<f32>() / err.len() as f32 };
    m.effector_error_p95 = percentile(&mut err, 0.95);
    // Penetration.
    let mut pen = 0f32;
    for s in 0..2 {
        for b in [rig::FOOT, rig::TOES] {
            let Some(j) = target.map.get(rig::side_base(s) + b) else { continue };
            let h0 = pos(rest, j).y;
            for p in &posed {
                pen = pen.max(h0 - pos(p, j).y);
            }
        }
    }
    m.penetration = pen.max(0.0) / leg;
    m
}
