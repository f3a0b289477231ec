//! `horde render`: N instances of one character on a grid, at one exact time, to PNG.

use super::{close_context, layer_stack, open_context, parse_size, posed_bounds_layers, GpuArgs};
use crate::anim::Layer;
use crate::asset::Model;
use crate::error::{usage, write_png, Result};
use crate::frame::Renderer;
use crate::passes::types::{FrameGpu, InstanceGpu};
use bytemuck::Zeroable;
use glam::{Mat4, Vec3};
use std::path::PathBuf;

pub struct RenderArgs {
    pub asset: String,
    pub clip: Option<String>,
    pub time: f64,
    pub layers: Option<PathBuf>,
    /// `SOCKET=PROP` attachments.
    pub props: Vec<String>,
    pub instances: u32,
    pub size: String,
    pub out: PathBuf,
    pub skinning: crate::frame::SkinningMode,
    /// The camera; None: [`Framing::Face`] with a lip-sync clip, else [`Framing::Full`].
    pub view: Option<Framing>,
    /// A lip-sync clip (`horde-lipsync/1` JSON): `out` is then a folder of frames
    /// (see [`super::render_lipsync`]).
    pub lipsync: Option<PathBuf>,
    /// With `lipsync`: frames to render (None: the whole clip) and their rate (None: the clip's).
    pub frames: Option<u32>,
    pub fps: Option<f64>,
    pub gpu: GpuArgs,
}

/// What the camera frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Framing {
    /// Every instance, from in front and above.
    Full,
    /// A close-up of the first instance's face: the region its morph targets move.
    Face,
}

/// Where the camera is and what it sees.
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub eye: Vec3,
    pub target: Vec3,
    pub fov_y: f32,
    pub near: f32,
    pub far: f32,
}

pub use crate::runtime::tint;

/// `n` instances on a square grid in the XZ plane, centred on the origin, `spacing` apart,
/// all facing +Z. Returns world matrices.
pub fn grid(n: u32, spacing: f32, lift: f32) -> Vec<Mat4> {
    let cols = (n as f32).sqrt().ceil().max(1.0) as u32;
    let rows = n.div_ceil(cols);
    (0..n)
        .map(|i| {
            let (c, r) = ((i % cols) as f32, (i / cols) as f32);
            let x = (c - (cols as f32 - 1.0) / 2.0) * spacing;
            let z = (r - (rows as f32 - 1.0) / 2.0) * spacing;
            Mat4::from_translation(Vec3::new(x, lift, z))
        })
        .collect()
}

/// A view from in front of (+Z) and above the box, framing all of it.
pub fn frame_box(lo: Vec3, hi: Vec3, aspect: f32) -> View {
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let fov_y = 35f32.to_radians();
    let fov = if aspect < 1.0 { 2.0 * ((fov_y * 0.5).tan() * aspect).atan() } else { fov_y };
    let dist = radius / (fov * 0.5).sin() * 1.02;
    let dir = Vec3::new(0.3, 0.42, 1.0).normalize();
    View {
        eye: centre + dir * dist,
        target: centre,
        fov_y,
        near: (dist - radius * 1.5).max(dist * 0.01),
        far: dist + radius * 1.5,
    }
}

/// The frame constants for a view: camera, a warm key light from the upper right, ambient.
pub fn frame_constants(v: &View, aspect: f32) -> FrameGpu {
    let view = Mat4::look_at_rh(v.eye, v.target, Vec3::Y);
    let proj = Mat4::perspective_rh(v.fov_y, aspect, v.near, v.far);
    let mut f = FrameGpu::zeroed();
    f.view_proj = (proj * view).to_cols_array_2d();
    f.camera_pos = v.eye.extend(1.0).to_array();
    f.light_dir = Vec3::new(0.45, 0.8, 0.55).normalize().extend(0.0).to_array();
    f.light_color = [1.5, 1.42, 1.3, 0.0];
    f.ambient = [0.27, 0.29, 0.33, 0.0];
    // proj_scale stays 0: `render` and `pose` draw every instance at LOD0 (Renderer::new).
    f
}

/// Instances on a grid and a view framing them, for `model` posed at `t`.
pub fn grid_scene(model: &Model, clip: Option<usize>, t: f32, n: u32, aspect: f32) -> (Vec<InstanceGpu>, View) {
    let layers: Vec<Layer> = clip.map(|c| vec![Layer::new(c as u32, t, 1.0)]).unwrap_or_default();
    grid_scene_layers(model, &layers, n, aspect)
}

/// [`grid_scene`] for a layer stack.
pub fn grid_scene_layers(model: &Model, layers: &[Layer], n: u32, aspect: f32) -> (Vec<InstanceGpu>, View) {
    let (lo, hi) = posed_bounds_layers(model, layers);
    let size = hi - lo;
    let spacing = size.x.max(size.z).max(size.y * 0.35) * 1.3;
    let worlds = grid(n, spacing, 0.0);
    let instances: Vec<InstanceGpu> =
        worlds.iter().enumerate().map(|(i, w)| InstanceGpu::with_layers(*w, layers, tint(i as u32))).collect();
    let cols = (n as f32).sqrt().ceil();
    let rows = (n as f32 / cols).ceil();
    let half = Vec3::new((cols - 1.0) * spacing * 0.5, 0.0, (rows - 1.0) * spacing * 0.5);
    (instances, frame_box(lo - half, hi + half, aspect))
}

pub fn run(a: &RenderArgs) -> Result<()> {
    if a.lipsync.is_some() {
        return super::render_lipsync::run(a);
    }
    if a.frames.is_some() || a.fps.is_some() {
        return Err(usage("--frames and --fps render a sequence: they need --lipsync CLIP.json (or a scene file)"));
    }
    let (w, h) = parse_size(&a.size)?;
    if a.instances == 0 {
        return Err(usage("--instances 0: need at least one instance to render"));
    }
    let mut model = crate::runtime::load_asset(&a.asset)?;
    if model.primitives.is_empty() {
        return Err(usage(format!(
            "{}: has no mesh to render (a BVH file is a skeleton and motion: pose it, or use it as a clip source)",
            a.asset
        )));
    }
    super::attach_props(&mut model, &a.props)?;
    let (layers, _) = layer_stack(&mut model, a.clip.as_deref(), a.time, a.layers.as_deref())?;
    let aspect = w as f32 / h as f32;
    let (instances, mut view) = grid_scene_layers(&model, &layers, a.instances, aspect);
    if a.view == Some(Framing::Face) {
        view = face_view(&model, &layers, Mat4::from_cols_array_2d(&instances[0].world), aspect)?;
    }
    let va = super::vertex_anim_for(&model, a.skinning)?;
    let ctx = open_context(&a.gpu)?;
    let img = (|| {
        let spec = super::character_spec(&model, a.instances, a.skinning, va.as_ref());
        let mut r = Renderer::with_characters(&ctx, &[spec], w, h, crate::frame::CullOptions::off())?;
        let times = r.frame(&frame_constants(&view, aspect), &instances, true)?;
        eprintln!("{} instances, {}x{}: {}", a.instances, w, h, format_times(&times.pass_ms));
        Ok::<_, crate::Error>(r.image())
    })();
    close_context(ctx)?;
    write_png(&a.out, &img?)
}

/// A close-up of one instance's face: the region its morph targets move (every target of
/// every primitive, posed by `layers` at `world`), seen from in front (+Z), a little to its
/// left and above, as `compare face` sees the built-in. An error for a model without targets.
pub fn face_view(model: &Model, layers: &[Layer], world: Mat4, aspect: f32) -> Result<View> {
    region_view(model, layers, world, aspect, &|_| true, 1.45)
}

/// [`face_view`] of the targets whose names `pick` accepts, `margin` times the region's
/// larger extent high (`compare visemes` frames the mouth's targets).
pub fn region_view(
    model: &Model,
    layers: &[Layer],
    world: Mat4,
    aspect: f32,
    pick: &dyn Fn(&str) -> bool,
    margin: f32,
) -> Result<View> {
    let pose = super::cpu_pose_layers(model, layers, world);
    let mut skinned = crate::anim::SkinnedVertices::default();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in model.primitives.iter().filter(|p| !p.morphs.is_empty()) {
        crate::anim::skin_primitive(p, &pose.palette, &mut skinned);
        for &v in p.morphs.iter().filter(|t| pick(&t.name)).flat_map(|t| &t.vertices) {
            let x = skinned.positions[v as usize];
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if lo.x > hi.x {
        return Err(usage(format!(
            "{}: has no morph targets, so no face to frame (--view face frames the region they move)",
            model.source
        )));
    }
    let centre = (lo + hi) * 0.5;
    let fov_y = 30f32.to_radians();
    // Half the frame's height: the region's larger extent with a margin around it (wider
    // frames keep the height; narrower ones keep the width).
    let half = 0.5 * (hi - lo).x.max((hi - lo).y) * margin;
    let dist = half / (fov_y * 0.5).tan() * aspect.recip().max(1.0);
    let dir = Vec3::new(0.28, 0.10, 1.0).normalize();
    Ok(View { eye: centre + dir * dist, target: centre, fov_y, near: dist * 0.3, far: dist * 3.0 })
}

pub fn format_times(ms: &[f64]) -> String {
    crate::frame::PASS_NAMES.iter().zip(ms).map(|(n, t)| format!("{n} {t:.3} ms")).collect::<Vec<_>>().join(", ")
}
