//! `horde compare visemes` (issue 12, section 4): each of the 15 visemes on the built-in face
//! (the mouth close up), then the frames of one spoken word at 12 fps with the phoneme and viseme under
//! each frame.
//!
//! The viseme cells show the unit targets lip sync uses (`data/lipsync/units.toml`). The word
//! is `data/lipsync/spoon.txt` (embedded, so the command needs neither espeak-ng nor the
//! source tree), run through the whole lip-sync pipeline: phonemes to viseme keys by
//! `data/lipsync/visemes.toml`, then coarticulation (overlap, bilabial closure, anticipated
//! rounding). Every cell is morphed on the GPU (the skin pass's morph stage).

use super::experiments::{cell, shoot_morphs};
use super::grid::Cell;
use super::{Experiment, Variant};
use crate::anim::Layer;
use crate::asset::builtin::face::UNITS;
use crate::asset::Model;
use crate::error::{usage, Result};
use crate::gpu::Context;
use crate::jobs::render::{frame_constants, region_view, View};
use crate::lipsync::phonemes::{parse_timing, PhonemeFile};
use crate::lipsync::{Coarticulation, Viseme, VisemeKey, VisemeTable};
use crate::passes::types::InstanceGpu;
use glam::Mat4;
use std::sync::Arc;

/// The spoken word's phoneme timing file, and the name it goes by in captions and errors.
pub const WORD_FILE: &str = "data/lipsync/spoon.txt";
pub const WORD: &str = include_str!("../../../data/lipsync/spoon.txt");
/// What the word says.
pub const WORD_TEXT: &str = "spoon";
/// Frames per second of the word's frames.
pub const FPS: f64 = 12.0;
/// Cells per row.
const COLS: usize = 6;
/// The units that shape the mouth: the close-up frames the vertices they move.
pub const MOUTH_UNITS: &[&str] = &[
    "jaw_drop",
    "lips_part",
    "lip_pucker",
    "lip_funneler",
    "lip_stretcher",
    "upper_lip_raiser",
    "lip_corner_puller_left",
    "lip_corner_puller_right",
    "lip_corner_depressor",
];

/// One cell: the built-in at idle 0 s (the pose `compare face` uses), its face morphed by
/// `weights` on the GPU, seen by `view`.
fn shoot(
    ctx: &Arc<Context>,
    base: &Model,
    size: (u32, u32),
    view: &View,
    weights: &[f32],
    label: &str,
    figures: String,
) -> Result<Variant> {
    let clip = base.find_clip("idle").ok_or_else(|| usage("builtin:humanoid: no clip 'idle'"))? as u32;
    let f = frame_constants(view, size.0 as f32 / size.1 as f32);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, clip, 0.0, [1.0; 4])];
    let mut all: Vec<Vec<f32>> = base.primitives.iter().map(|_| Vec::new()).collect();
    all[0] = weights.to_vec();
    let (image, _) = shoot_morphs(ctx, base, size, &f, &inst, &[all])?;
    eprintln!("  {label}: {figures}");
    Ok(Variant { label: label.into(), image, triangles: None, draw_ms: None, frame_ms: None, figures })
}

/// One frame of the spoken word.
#[derive(Clone, Debug)]
pub struct WordFrame {
    pub time: f64,
    /// The phoneme of the timing file at `time` ("" in a gap).
    pub phoneme: String,
    /// The viseme key holding at `time`.
    pub viseme: Viseme,
    /// Unit weights after coarticulation, indexed as [`UNITS`].
    pub weights: Vec<f32>,
}

/// The phoneme file's phoneme at `t` (the one whose [start, end) holds it), or "".
pub fn phoneme_at(file: &PhonemeFile, t: f64) -> String {
    file.phonemes.iter().find(|p| p.start <= t && t < p.end).map_or(String::new(), |p| p.name.clone())
}

/// The word's frames: every 1/12 s from 0 to the file's end, through the lip-sync pipeline.
pub fn word_frames() -> Result<Vec<WordFrame>> {
    let file = parse_timing(WORD, WORD_FILE).map_err(|e| usage(e.0))?;
    let keys: Vec<VisemeKey> =
        VisemeTable::builtin().keys(&file.phonemes, file.alphabet, file.duration, WORD_FILE).map_err(|e| usage(e.0))?;
    let coart = Coarticulation::builtin();
    Ok((0..crate::lipsync::clip::frame_count(file.duration, FPS))
        .map(|k| {
            let time = k as f64 / FPS;
            let viseme = keys.iter().rev().find(|v| v.start <= time).map_or(Viseme::Sil, |v| v.viseme);
            WordFrame {
                time,
                phoneme: phoneme_at(&file, time),
                viseme,
                weights: coart.weights_at(&keys, time).to_vec(),
            }
        })
        .collect())
}

/// Non-zero unit weights, largest first: "lip_pucker 0.80, lip_funneler 0.30".
fn weights_text(w: &[f32], none: &str) -> String {
    let mut on: Vec<(usize, f32)> = w.iter().copied().enumerate().filter(|&(_, x)| x >= 0.005).collect();
    if on.is_empty() {
        return none.into();
    }
    on.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    on.iter().map(|&(u, x)| format!("{} {x:.2}", UNITS[u])).collect::<Vec<_>>().join(", ")
}

pub fn visemes(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let base = crate::runtime::load_asset("builtin:humanoid")?;
    if base.primitives.first().map_or(0, |p| p.morphs.len()) != UNITS.len() {
        return Err(usage(format!("builtin:humanoid: its face needs the {} unit targets", UNITS.len())));
    }
    let idle = base.find_clip("idle").ok_or_else(|| usage("builtin:humanoid: no clip 'idle'"))? as u32;
    let layers = [Layer::new(idle, 0.0, 1.0)];
    let view = region_view(&base, &layers, Mat4::IDENTITY, w as f32 / h as f32, &|n| MOUTH_UNITS.contains(&n), 1.25)?;
    let coart = Coarticulation::builtin();
    let mut vs: Vec<Variant> = Vec::new();
    for v in Viseme::ALL {
        let wts = coart.targets[v as usize].to_vec();
        let figures = weights_text(&wts, "no units: the rest shape, lips closed");
        vs.push(shoot(ctx, &base, (w, h), &view, &wts, v.name(), figures)?);
    }
    let frames = word_frames()?;
    for f in &frames {
        let ph = if f.phoneme.is_empty() { "(gap)" } else { f.phoneme.as_str() };
        let label = format!("{:.3} s  {ph} → {}", f.time, f.viseme.name());
        vs.push(shoot(ctx, &base, (w, h), &view, &f.weights, &label, weights_text(&f.weights, "all units 0"))?);
    }
    let cells: Vec<Cell> = vs.iter().map(cell).collect();
    let (vis, word) = cells.split_at(Viseme::ALL.len());
    let mut rows: Vec<Vec<Cell>> = vis.chunks(COLS).map(|c| c.to_vec()).collect();
    rows.extend(word.chunks(COLS).map(|c| c.to_vec()));
    let caption = format!(
        "The built-in's mouth close up (idle at 0 s; the region the mouth's units move), morphed on the GPU. First the 15 visemes, each at its unit \
         targets in data/lipsync/units.toml (sil and PP have none: the rest shape, lips closed). Then \
         \"{WORD_TEXT}\" ({WORD_FILE}, ARPAbet, hand-timed) through the lip-sync pipeline at {FPS} fps, {n} frames, \
         each labelled with its time, the phoneme of the file and the viseme it maps to, with the weights \
         after coarticulation. Look for: the lips fully closed in the P frame (bilabial closure: jaw and \
         lips-part forced to 0 in the closure's core), yet already puckered there (the rounding of UW \
         anticipated 0.15 s ahead of the vowel); neighbouring frames blending into each other rather than \
         snapping (attack 0.06 s, release 0.08 s); SS spread, ou rounded and nearly closed, aa wide open; \
         the mouth back at rest by the final silence.",
        n = frames.len()
    );
    Ok(super::experiments::finish("visemes", "visemes, then \"spoon\" at 12 fps", rows, None, caption, vs))
}
