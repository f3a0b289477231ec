//! `horde render MODEL --lipsync CLIP.json --out DIR`: a lip-sync clip played on a character
//! as a sequence of PNG frames.
//!
//! Frame k is at k / fps seconds (fps: `--fps`, else the clip's). Its morph weights are the
//! clip's channels sampled there (linear between keys, the last key held past the clip's end),
//! each channel driving the model's morph targets of the same name on every primitive, applied
//! by the skin pass's morph stage on the GPU. Targets no channel names keep the weights the
//! body's clip gives them (its `weights` channels, else the mesh's defaults). The body plays `--clip` (or `--layers`) from `--time`, advancing with the frames.
//! Everything is checked before the folder is made; each frame is written atomically.

use super::render::{face_view, format_times, frame_constants, grid_scene_layers, Framing, RenderArgs};
use super::{close_context, layer_stack, open_context, parse_size};
use crate::anim::Layer;
use crate::asset::Model;
use crate::error::{usage, write_png, Error, Result};
use crate::frame::{FrameLists, Renderer, SkinningMode};
use crate::lipsync::Clip;
use crate::passes::morph::TargetNumbering;
use glam::Mat4;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// Most frames one command renders (at 30 fps, 10 minutes).
pub const MAX_FRAMES: u32 = 18_000;

/// Which clip channel drives each morph target: per primitive, per target, a channel index.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelMap {
    pub targets: Vec<Vec<Option<usize>>>,
}

impl ChannelMap {
    /// Match `clip`'s channels to `model`'s targets by name. Every channel must name a target
    /// of the model (else a one-line error naming `file`, the channel and the targets it has).
    pub fn new(model: &Model, clip: &Clip, file: &Path) -> Result<ChannelMap> {
        let targets: Vec<Vec<Option<usize>>> = model
            .primitives
            .iter()
            .map(|p| p.morphs.iter().map(|t| clip.names.iter().position(|n| *n == t.name)).collect())
            .collect();
        let mut names: Vec<&str> = model.primitives.iter().flat_map(|p| &p.morphs).map(|t| t.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        if names.is_empty() {
            return Err(usage(format!(
                "{}: {} has no morph targets for the clip's channels to drive",
                file.display(),
                model.source
            )));
        }
        let lacking: Vec<&str> =
            clip.names.iter().filter(|n| !names.contains(&n.as_str())).map(|n| n.as_str()).collect();
        if !lacking.is_empty() {
            return Err(usage(format!(
                "{}: {} of its channels are not morph targets of {} ({}{}); its targets: {} (rename them with `horde lipsync --map`)",
                file.display(),
                lacking.len(),
                model.source,
                lacking[..lacking.len().min(5)].join(", "),
                if lacking.len() > 5 { ", ..." } else { "" },
                names.join(", ")
            )));
        }
        Ok(ChannelMap { targets })
    }

    /// The weights per primitive and target for one row of channel weights: the channel's
    /// weight where one drives the target, else `base`'s (the body's layers' weights).
    pub fn weights(&self, row: &[f32], mut base: Vec<Vec<f32>>) -> Vec<Vec<f32>> {
        for (ts, b) in self.targets.iter().zip(base.iter_mut()) {
            for (k, c) in ts.iter().enumerate() {
                if let (Some(c), Some(w)) = (c, b.get_mut(k)) {
                    *w = row[*c];
                }
            }
        }
        base
    }
}

/// `layers` advanced by `dt` seconds, each wrapping at its clip's end (clips loop).
fn advance(model: &Model, layers: &[Layer], dt: f64) -> Vec<Layer> {
    layers
        .iter()
        .map(|l| {
            let d = model.clips[l.clip as usize].duration;
            Layer { time: crate::anim::wrap_time(l.time as f64 + dt, d).unwrap_or(0.0), ..*l }
        })
        .collect()
}

/// The frame's file name in the output folder.
pub fn frame_name(k: u32) -> String {
    format!("frame_{k:05}.png")
}

pub fn run(a: &RenderArgs) -> Result<()> {
    let file = a.lipsync.as_deref().expect("render_lipsync::run is for --lipsync");
    let (w, h) = parse_size(&a.size)?;
    if a.instances == 0 {
        return Err(usage("--instances 0: need at least one instance to render"));
    }
    if a.frames == Some(0) {
        return Err(usage("--frames 0: need at least one frame to render"));
    }
    if let Some(n) = a.frames.filter(|&n| n > MAX_FRAMES) {
        return Err(usage(format!("--frames {n}: at most {MAX_FRAMES} frames a command")));
    }
    if let Some(fps) = a.fps.filter(|f| !(f.is_finite() && *f > 0.0 && *f <= 240.0)) {
        return Err(usage(format!("--fps {fps}: must be more than 0 and at most 240")));
    }
    if a.skinning == SkinningMode::Explicit {
        return Err(usage(
            "--lipsync needs --skinning lbs or dqs: explicit playback replays baked vertices, without morphs",
        ));
    }
    if a.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(usage(format!("{}: with --lipsync, --out is a folder of frames, not a PNG", a.out.display())));
    }
    let clip = Clip::load(file)?;
    let mut model = crate::runtime::load_asset(&a.asset)?;
    if model.primitives.is_empty() {
        return Err(usage(format!("{}: has no mesh to render", a.asset)));
    }
    super::attach_props(&mut model, &a.props)?;
    let map = ChannelMap::new(&model, &clip, file)?;
    let (layers, _) = layer_stack(&mut model, a.clip.as_deref(), a.time, a.layers.as_deref())?;
    let fps = a.fps.unwrap_or(clip.fps);
    let whole = crate::lipsync::clip::frame_count(clip.duration, fps);
    let frames = a.frames.unwrap_or(whole.min(MAX_FRAMES));
    if frames < whole {
        eprintln!(
            "note: {frames} frames at {fps} fps end at {:.3} s, before the clip's end ({:.3} s); all of it takes --frames {whole}",
            (frames - 1) as f64 / fps,
            clip.duration
        );
    }
    let aspect = w as f32 / h as f32;
    let (mut instances, mut view) = grid_scene_layers(&model, &layers, a.instances, aspect);
    if a.view.unwrap_or(Framing::Face) == Framing::Face {
        view = face_view(&model, &layers, Mat4::from_cols_array_2d(&instances[0].world), aspect)?;
    }
    let fc = frame_constants(&view, aspect);
    std::fs::create_dir_all(&a.out).map_err(|e| Error::Output { path: a.out.clone(), msg: e.to_string() })?;
    let numbering = TargetNumbering::new(&model);
    let ctx = open_context(&a.gpu)?;
    let done = (|| {
        let spec = super::character_spec(&model, a.instances, a.skinning, None);
        let mut r = Renderer::with_characters(&ctx, &[spec], w, h, crate::frame::CullOptions::off())?;
        let pb = ProgressBar::new(frames as u64);
        pb.set_style(
            ProgressStyle::with_template("render [{bar:30}] {pos}/{len} frames, {elapsed} elapsed, eta {eta}")
                .unwrap()
                .progress_chars("=> "),
        );
        let mut list = Vec::new();
        let mut last = None;
        for k in 0..frames {
            let t = k as f64 / fps;
            let body = advance(&model, &layers, t);
            let weights = map.weights(&clip.sample(t), crate::anim::morph::layer_morph_weights(&model, &body));
            list.clear();
            for inst in instances.iter_mut() {
                let world = Mat4::from_cols_array_2d(&inst.world);
                let tint = inst.tint;
                *inst = crate::passes::types::InstanceGpu::with_layers(world, &body, tint);
                (inst.morph_first, inst.morph_count) = numbering.push_active(&weights, &mut list);
            }
            r.submit_with(&fc, &[&instances], FrameLists { ik: None, morphs: Some(&[&list]) }, true)?;
            last = r.wait_all()?.pop();
            write_png(&a.out.join(frame_name(k)), &r.image())?;
            pb.inc(1);
        }
        pb.finish_and_clear();
        Ok::<_, Error>(last)
    })();
    close_context(ctx)?;
    let last = done?;
    eprintln!(
        "wrote {frames} frames ({fps} fps, {:.3} s of {}) to {}; last frame: {}",
        (frames - 1) as f64 / fps,
        file.display(),
        a.out.display(),
        last.map_or(String::new(), |t| format_times(&t.pass_ms))
    );
    Ok(())
}
