//! `horde compare face` (issue 12, section 4): every muscle unit of the built-in face at
//! weight 1, close up, then the expressions of `data/face.toml`.
//!
//! Each cell is one instance posed at idle (0 s) whose morph weights the skin pass's morph
//! stage applies on the GPU (`compare morph` checks that stage against the oracle).

use super::experiments::{cell, shoot_morphs};
use super::grid::Cell;
use super::{Experiment, Variant};
use crate::asset::builtin::face::UNITS;
use crate::asset::expressions::FaceTable;
use crate::asset::Model;
use crate::error::{usage, Result};
use crate::gpu::Context;
use crate::jobs::render::{frame_constants, View};
use crate::passes::types::InstanceGpu;
use glam::{Mat4, Vec3};
use std::sync::Arc;

/// A view of the face from slightly to its left and above, the head's pose applied.
pub(super) fn face_view(model: &Model, clip: u32, t: f32, aspect: f32) -> View {
    let pose = crate::jobs::cpu_pose(model, Some(clip as usize), t, Mat4::IDENTITY);
    let head = model.skeleton.find("head").map_or(Mat4::IDENTITY, |h| pose.palette[h as usize]);
    let centre = head.transform_point3(Vec3::new(0.0, 1.632, 0.10));
    let dir = head.transform_vector3(Vec3::new(0.28, 0.10, 1.0)).normalize();
    let fov_y = 30f32.to_radians();
    // Frame a 0.2 m tall face (wider cells frame the same height).
    let dist = 0.11 / (fov_y * 0.5).tan() * aspect.recip().max(1.0);
    View { eye: centre + dir * dist, target: centre, fov_y, near: dist * 0.3, far: dist * 3.0 }
}

pub(super) fn shoot_weights(
    ctx: &Arc<Context>,
    base: &Model,
    (w, h): (u32, u32),
    weights: &[f32],
    label: &str,
    figures: String,
) -> Result<Variant> {
    let clip = base.find_clip("idle").ok_or_else(|| usage("builtin:humanoid: no clip 'idle'"))? as u32;
    let aspect = w as f32 / h as f32;
    let f = frame_constants(&face_view(base, clip, 0.0, aspect), aspect);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, clip, 0.0, [1.0; 4])];
    let mut all: Vec<Vec<f32>> = base.primitives.iter().map(|_| Vec::new()).collect();
    all[0] = weights.to_vec();
    let (image, _) = shoot_morphs(ctx, base, (w, h), &f, &inst, &[all])?;
    eprintln!("  {label}: {figures}");
    Ok(Variant { label: label.into(), image, triangles: None, draw_ms: None, frame_ms: None, figures })
}

pub fn face(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let base = crate::runtime::load_asset("builtin:humanoid")?;
    let prim = &base.primitives[0];
    if prim.morphs.len() != UNITS.len() {
        return Err(usage(format!(
            "builtin:humanoid has {} morph targets, expected {}",
            prim.morphs.len(),
            UNITS.len()
        )));
    }
    let mut vs = Vec::new();
    vs.push(shoot_weights(ctx, &base, (w, h), &vec![0.0; UNITS.len()], "rest", "all units 0".into())?);
    for (k, t) in prim.morphs.iter().enumerate() {
        let mut wts = vec![0.0; UNITS.len()];
        wts[k] = 1.0;
        let max = t.positions.iter().map(|d| d.length()).fold(0.0f32, f32::max);
        let figures = format!("{} vertices, max {:.1} mm", t.vertices.len(), max * 1000.0);
        vs.push(shoot_weights(ctx, &base, (w, h), &wts, &t.name, figures)?);
    }
    let table = FaceTable::builtin();
    for e in &table.expressions {
        let figures = e.units.iter().map(|&(u, x)| format!("{} {x}", UNITS[u])).collect::<Vec<_>>().join(", ");
        vs.push(shoot_weights(ctx, &base, (w, h), &e.weights(), &e.name, figures)?);
    }
    let cells: Vec<Cell> = vs.iter().map(cell).collect();
    let rows: Vec<Vec<Cell>> = cells.chunks(6).map(|c| c.to_vec()).collect();
    let caption = format!(
        "The built-in humanoid's face close up (idle at 0 s): the rest shape, each of its {} muscle units at \
         weight 1, then the expressions of data/face.toml as weighted sums of units, morphed on the GPU \
         (the skin pass's morph stage, before skinning). Look for: lids that close onto the lower lid without passing through \
         the eye, a mouth that opens without tearing at the corners, lips closed at rest, left and right \
         units that mirror each other, no spikes or holes at the mask's border.",
        UNITS.len()
    );
    Ok(super::experiments::finish("face", "face: muscle units and expressions", rows, None, caption, vs))
}
