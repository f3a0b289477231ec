//! What users run. Each job checks its inputs before it creates anything, and writes its
//! outputs only once everything has succeeded.

pub mod bake_impostors;
pub mod bake_vertex_anim;
pub mod bench;
pub mod compare;
pub mod devices;
pub mod export;
pub mod info;
pub mod lipsync;
pub mod plot;
pub mod pose;
pub mod render;
pub mod render_lipsync;
pub mod render_scene;
pub mod retarget;
pub mod rig;
pub mod stress;

use crate::anim;
use crate::asset::{Model, Transform};
use crate::error::{usage, Result};
use crate::gpu::{Context, ContextOptions};
use glam::{Mat4, Vec3};
use std::sync::Arc;

/// How to reach the GPU, from the command line.
#[derive(Clone, Debug, Default)]
pub struct GpuArgs {
    pub device: Option<String>,
    pub validate: bool,
}

pub fn open_context(g: &GpuArgs) -> Result<Arc<Context>> {
    Ok(Context::new(&ContextOptions::from_env(g.device.clone(), g.validate))?)
}

/// Shut the context down, turning leaks and validation messages into an error.
pub fn close_context(ctx: Arc<Context>) -> Result<()> {
    Ok(Context::finish(ctx)?)
}

/// "1280x720" → (1280, 720); each side 16..=16384.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || usage(format!("--size '{s}': expected WIDTHxHEIGHT, e.g. 1280x720, each 16 to 16384"));
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(16..=16384).contains(&w) || !(16..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// A clip by name or index; `None`: clip 0. Errors list the clips there are.
pub fn pick_clip(model: &Model, clip: Option<&str>) -> Result<Option<usize>> {
    if model.clips.is_empty() {
        return match clip {
            Some(c) => Err(usage(format!("{}: has no animations, so no clip '{c}'", model.source))),
            None => Ok(None),
        };
    }
    match clip {
        None => Ok(Some(0)),
        Some(c) => model.find_clip(c).map(Some).ok_or_else(|| {
            let names: Vec<String> =
                model.clips.iter().enumerate().map(|(i, c)| format!("{} ({i})", c.label(i))).collect();
            usage(format!("{}: no clip '{c}'; clips: {}", model.source, names.join(", ")))
        }),
    }
}

/// The layer stack `pose` and `render` play: `--layers FILE` (its masks and reference poses
/// added to `model`), else `--clip` at `--time` (no clip on a model without animations: the
/// rest pose, an empty stack). Also the clip that names the pose (the first layer's).
pub fn layer_stack(
    model: &mut Model,
    clip: Option<&str>,
    time: f64,
    layers: Option<&std::path::Path>,
) -> Result<(Vec<anim::Layer>, Option<usize>)> {
    if let Some(path) = layers {
        let l = anim::layers::load(path, model).map_err(usage)?;
        let first = l.first().map(|l| l.clip as usize);
        return Ok((l, first));
    }
    let c = pick_clip(model, clip)?;
    let t = clip_time(model, c, time)?;
    Ok((c.map(|c| vec![anim::Layer::new(c as u32, t, 1.0)]).unwrap_or_default(), c))
}

/// Attach `--prop SOCKET=PROP` props (each repeatable) to `model`: a built-in prop
/// (`builtin:rifle`) or a glTF file.
pub fn attach_props(model: &mut Model, specs: &[String]) -> Result<()> {
    for s in specs {
        let (socket, prop) = s
            .split_once('=')
            .filter(|(a, b)| !a.is_empty() && !b.is_empty())
            .ok_or_else(|| usage(format!("--prop {s}: expected SOCKET=PROP, e.g. hand.R=builtin:rifle")))?;
        let mesh = crate::asset::props::load_prop(prop)?;
        model.attach(&mesh, socket)?;
    }
    Ok(())
}

/// The sampling time for a requested time: NaN, infinite and negative are errors; past the end
/// wraps (clips loop).
pub fn clip_time(model: &Model, clip: Option<usize>, time: f64) -> Result<f32> {
    let d = clip.map(|c| model.clips[c].duration).unwrap_or(0.0);
    anim::wrap_time(time, d).ok_or_else(|| usage(format!("--time {time}: must be a finite number of seconds >= 0")))
}

/// CPU pose of one instance: local transforms, model matrices and palette.
pub struct CpuPose {
    pub local: Vec<Transform>,
    pub model: Vec<Mat4>,
    pub palette: Vec<Mat4>,
}

pub fn cpu_pose(model: &Model, clip: Option<usize>, t: f32, world: Mat4) -> CpuPose {
    let skel = &model.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    match clip {
        Some(c) => anim::sample_clip(skel, &model.clips[c], t, &mut local),
        None => local.iter_mut().zip(&skel.nodes).for_each(|(l, n)| *l = n.rest),
    }
    pose_from_local(model, local, world)
}

/// [`cpu_pose`] of a layer stack (the blend the sample pass does).
pub fn cpu_pose_layers(model: &Model, layers: &[anim::Layer], world: Mat4) -> CpuPose {
    let mut local = vec![Transform::IDENTITY; model.skeleton.nodes.len()];
    anim::sample_model(model, layers, &mut local);
    pose_from_local(model, local, world)
}

fn pose_from_local(model: &Model, local: Vec<Transform>, world: Mat4) -> CpuPose {
    let skel = &model.skeleton;
    let mut m = vec![Mat4::IDENTITY; skel.nodes.len()];
    anim::local_to_model(skel, &local, &mut m);
    let mut palette = vec![Mat4::IDENTITY; skel.palette.len()];
    anim::model_to_palette(skel, &m, world, &mut palette);
    CpuPose { local, model: m, palette }
}

/// World-space bounds of one instance (identity world) posed at `t`, by the oracle.
pub fn posed_bounds(model: &Model, clip: Option<usize>, t: f32) -> (Vec3, Vec3) {
    bounds_of(model, &cpu_pose(model, clip, t, Mat4::IDENTITY))
}

/// [`posed_bounds`] of a layer stack.
pub fn posed_bounds_layers(model: &Model, layers: &[anim::Layer]) -> (Vec3, Vec3) {
    bounds_of(model, &cpu_pose_layers(model, layers, Mat4::IDENTITY))
}

fn bounds_of(model: &Model, pose: &CpuPose) -> (Vec3, Vec3) {
    let mut out = anim::SkinnedVertices::default();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &model.primitives {
        anim::skin_primitive(p, &pose.palette, &mut out);
        for v in &out.positions {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if lo.x > hi.x {
        (Vec3::ZERO, Vec3::ZERO)
    } else {
        (lo, hi)
    }
}

/// The baked vertex animation a `--skinning explicit` command plays (baked on first use and
/// cached, 30 samples per second, 16-bit positions), or None for the skeletal modes.
pub fn vertex_anim_for(
    model: &crate::asset::Model,
    mode: crate::frame::SkinningMode,
) -> Result<Option<crate::anim::explicit::VertexAnim>> {
    if mode != crate::frame::SkinningMode::Explicit {
        return Ok(None);
    }
    Ok(Some(crate::bake::vertex_anim::cached(model, &crate::bake::vertex_anim::VaOptions::default())?))
}

/// One character for a renderer under `mode` (explicit: every LOD plays `va`).
pub fn character_spec<'a>(
    model: &'a crate::asset::Model,
    instances: u32,
    mode: crate::frame::SkinningMode,
    va: Option<&'a crate::anim::explicit::VertexAnim>,
) -> crate::frame::CharacterSpec<'a> {
    crate::frame::CharacterSpec {
        model,
        instances,
        skinning: mode.skeletal(),
        explicit: va.map(|anim| crate::frame::Explicit { anim, from_lod: 0 }),
        impostor: None,
    }
}
