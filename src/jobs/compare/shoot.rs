//! Rendering one variant of an experiment: a fresh renderer, a warm-up frame, then the
//! measured frame; with a palette override or per-instance morph weights.

use crate::asset::Model;
use crate::error::Result;
use crate::frame::{FrameTimes, Renderer};
use crate::gpu::Context;
use crate::passes::types::{FrameGpu, InstanceGpu};
use glam::Mat4;
use image::RgbaImage;
use std::sync::Arc;

/// Render one variant: a fresh renderer, a warm-up frame, then the measured frame.
pub(super) fn shoot(
    ctx: &Arc<Context>,
    model: &Model,
    size: (u32, u32),
    frame: &FrameGpu,
    inst: &[InstanceGpu],
    pal: Option<&[Mat4]>,
) -> Result<(RgbaImage, FrameTimes)> {
    shoot_with(ctx, model, size, frame, inst, pal, &[])
}

/// [`shoot`] with morph targets: instance i morphed by `weights[i]` (one list per primitive)
/// on the GPU (the skin pass's morph stage).
pub(super) fn shoot_morphs(
    ctx: &Arc<Context>,
    model: &Model,
    size: (u32, u32),
    frame: &FrameGpu,
    inst: &[InstanceGpu],
    weights: &[Vec<Vec<f32>>],
) -> Result<(RgbaImage, FrameTimes)> {
    shoot_with(ctx, model, size, frame, inst, None, weights)
}

/// [`shoot`] and [`shoot_morphs`]: an optional palette override, and morph weights for the
/// first `weights.len()` instances.
fn shoot_with(
    ctx: &Arc<Context>,
    model: &Model,
    (w, h): (u32, u32),
    frame: &FrameGpu,
    inst: &[InstanceGpu],
    pal: Option<&[Mat4]>,
    weights: &[Vec<Vec<f32>>],
) -> Result<(RgbaImage, FrameTimes)> {
    let numbering = crate::passes::morph::TargetNumbering::new(model);
    let mut list = Vec::new();
    let mut inst = inst.to_vec();
    for (i, w) in inst.iter_mut().zip(weights) {
        (i.morph_first, i.morph_count) = numbering.push_active(w, &mut list);
    }
    let mut r = Renderer::new(ctx, model, inst.len() as u32, w, h)?;
    if pal.is_some() {
        r.set_palette_override(pal)?;
    }
    let lists = crate::frame::FrameLists { ik: None, morphs: Some(&[&list]) };
    r.submit_with(frame, &[&inst], lists, true)?;
    r.submit_with(frame, &[&inst], lists, true)?;
    let t = r.wait_all()?.pop().unwrap_or_default();
    Ok((r.image(), t))
}
