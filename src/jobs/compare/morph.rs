//! `horde compare morph` (issue 12, section 4): the GPU's morph stage against the oracle on
//! AnimatedMorphCube and on the built-in face. Per subject: the base shape, the GPU's morph
//! (the skin pass's stage, before skinning), the oracle's (anim::morph::morphed on the CPU,
//! the result drawn as a plain mesh), and their difference.

use super::experiments::{cell, diff_cell, load, shoot, shoot_morphs};
use super::face::face_view;
use super::grid::Cell;
use super::{Experiment, Variant};
use crate::asset::expressions::FaceTable;
use crate::asset::Model;
use crate::error::{usage, Result};
use crate::gpu::Context;
use crate::jobs::posed_bounds;
use crate::jobs::render::{frame_box, frame_constants, View};
use crate::passes::types::{FrameGpu, InstanceGpu};
use glam::Mat4;
use std::sync::Arc;

const WHITE: [f32; 4] = [1.0; 4];

/// `model` with every primitive's shape replaced by its morph at `weights` (computed by the
/// oracle) and no targets left, so the renderer draws the oracle's result as a base mesh.
fn oracle_model(model: &Model, weights: &[Vec<f32>]) -> Model {
    let mut m = model.clone();
    m.primitives = crate::anim::morph::morph_model(model, weights);
    for p in &mut m.primitives {
        p.morphs.clear();
        p.morph_weights.clear();
    }
    m
}

/// One subject's four cells: base, GPU, oracle, |GPU - oracle|; returns them, the variants
/// and the mean difference on the character.
fn subject(
    ctx: &Arc<Context>,
    model: &Model,
    (w, h): (u32, u32),
    f: &FrameGpu,
    inst: InstanceGpu,
    weights: Vec<Vec<f32>>,
    what: &str,
) -> Result<(Vec<Cell>, Vec<Variant>, f64)> {
    let variant = |label: String, image, figures: String| Variant {
        label,
        image,
        triangles: None,
        draw_ms: None,
        frame_ms: None,
        figures,
    };
    let none: Vec<Vec<f32>> = model.primitives.iter().map(|_| Vec::new()).collect();
    let (base, _) = shoot_morphs(ctx, model, (w, h), f, &[inst], &[none])?;
    let (gpu, _) = shoot_morphs(ctx, model, (w, h), f, &[inst], std::slice::from_ref(&weights))?;
    let (oracle, _) = shoot(ctx, &oracle_model(model, &weights), (w, h), f, &[inst], None)?;
    let active: usize = weights.iter().flatten().filter(|&&x| x != 0.0).count();
    let vs = vec![
        variant(format!("base ({what})"), base, "all weights 0".into()),
        variant(format!("GPU ({what})"), gpu, format!("{active} active targets, skin pass morph stage")),
        variant(format!("oracle ({what})"), oracle, "anim::morph::morphed, drawn as a mesh".into()),
    ];
    let (d, ch, _) = diff_cell(&vs[1], &vs[2]);
    let (_, moved, _) = diff_cell(&vs[0], &vs[1]);
    eprintln!("  {what}: mean |GPU - oracle| {ch:.3} on the character (the morph itself moves {moved:.2})");
    let mut cells: Vec<Cell> = vs.iter().map(cell).collect();
    cells.push(Cell { figures: format!("mean |Δ| {ch:.3} (the morph moves {moved:.1})"), ..d });
    Ok((cells, vs, ch))
}

pub fn morph(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let aspect = w as f32 / h as f32;
    // AnimatedMorphCube at a time of its clip where both targets are on.
    let cube = load(&super::retarget::shared("gltf/AnimatedMorphCube/AnimatedMorphCube.glb"))?;
    let duration = cube.clips.first().map_or(0.0, |c| c.duration);
    let t = (0..200)
        .map(|k| k as f32 * duration / 200.0)
        .max_by(|&a, &b| {
            let score = |t: f32| {
                let w = crate::anim::morph::layer_morph_weights(&cube, &[crate::anim::Layer::new(0, t, 1.0)]);
                w[0].iter().copied().fold(f32::MAX, f32::min)
            };
            score(a).total_cmp(&score(b))
        })
        .ok_or_else(|| usage(format!("{}: no clip", cube.source)))?;
    let layers = [crate::anim::Layer::new(0, t, 1.0)];
    let cube_weights = crate::anim::morph::layer_morph_weights(&cube, &layers);
    let (lo, hi) = posed_bounds(&cube, Some(0), t);
    let span = hi - lo;
    let view = frame_box(lo - 0.25 * span, hi + 0.25 * span, aspect);
    let f = frame_constants(&view, aspect);
    let inst = InstanceGpu::with_layers(Mat4::IDENTITY, &layers, WHITE);
    let (c1, mut vs, d_cube) = subject(ctx, &cube, (w, h), &f, inst, cube_weights.clone(), "cube")?;

    // The built-in face: a smile with a wink and the jaw dropped (brows, lids, cheeks, lips
    // and jaw all move).
    let face = load("builtin:humanoid")?;
    let table = FaceTable::builtin();
    let mut weights: Vec<Vec<f32>> = face.primitives.iter().map(|p| vec![0.0; p.morphs.len()]).collect();
    let smile = table
        .expressions
        .iter()
        .find(|e| e.name == "smile")
        .ok_or_else(|| usage("data/face.toml: no expression 'smile'"))?;
    weights[0] = smile.weights();
    for (unit, w) in [("blink_left", 1.0), ("jaw_drop", 0.35), ("brow_outer_raiser", 0.6)] {
        if let Some(k) = face.primitives[0].morph_index(unit) {
            weights[0][k] = w;
        }
    }
    let idle = face.find_clip("idle").ok_or_else(|| usage("builtin:humanoid: no clip 'idle'"))? as u32;
    let view: View = face_view(&face, idle, 0.0, aspect);
    let f = frame_constants(&view, aspect);
    let inst = InstanceGpu::new(Mat4::IDENTITY, idle, 0.0, WHITE);
    let (c2, v2, d_face) = subject(ctx, &face, (w, h), &f, inst, weights, "face")?;
    vs.extend(v2);
    let caption = format!(
        "The skin pass's morph stage against the oracle. Rows: AnimatedMorphCube at {t:.2} s of its clip (weights \
         {:?}), and the built-in face smiling with a wink, the jaw dropped and the outer brows raised. Columns: the base shape, the GPU's morph \
         (each instance's compacted active targets added before skinning), the oracle's (anim::morph::morphed on \
         the CPU, drawn as a plain mesh), and |GPU − oracle| × 4. Mean difference on the character: cube {d_cube:.3}, \
         face {d_face:.3} (of 255; the GPU and the oracle differ by float rounding, so any visible difference is a \
         bug).",
        cube_weights[0]
    );
    Ok(super::experiments::finish("morph", "morph: GPU morph stage vs oracle", vec![c1, c2], None, caption, vs))
}
