//! Comparison images of layered animation (issue 9): `layers` (full-body aim skating vs walk
//! on the legs + aim on the upper body, with and without an additive lean), `additive` (an
//! additive lean at weights 0, 0.5 and 1), `props` (the built-in and CesiumMan carrying
//! props at sockets) and `variety` (16 agents without and with per-agent colours and
//! heights).

use super::experiments::cell;
use super::grid::{self, Cell};
use super::{Experiment, Variant};
use crate::anim::Layer;
use crate::asset::props::{builtin_prop, socket_at};
use crate::asset::Model;
use crate::error::{usage, Result};
use crate::frame::FrameTimes;
use crate::gpu::Context;
use crate::jobs::render::{frame_box, frame_constants, View};
use crate::passes::types::InstanceGpu;
use glam::{Mat4, Vec3};
use image::RgbaImage;
use std::sync::Arc;

const WHITE: [f32; 4] = [1.0; 4];

fn clip(m: &Model, name: &str) -> Result<u32> {
    m.find_clip(name).map(|c| c as u32).ok_or_else(|| usage(format!("{}: no clip '{name}'", m.source)))
}

fn mask(m: &Model, name: &str) -> Result<Option<u16>> {
    m.mask_index(name).map(Some).ok_or_else(|| usage(format!("{}: no mask '{name}'", m.source)))
}

fn shoot(
    ctx: &Arc<Context>,
    m: &Model,
    (w, h): (u32, u32),
    view: &View,
    inst: &[InstanceGpu],
) -> Result<(RgbaImage, FrameTimes)> {
    let f = frame_constants(view, w as f32 / h as f32);
    super::experiments::shoot(ctx, m, (w, h), &f, inst, None)
}

fn variant(label: &str, image: RgbaImage, t: &FrameTimes, figures: String) -> Variant {
    eprintln!("  {label}: {figures}");
    Variant {
        label: label.into(),
        image,
        triangles: None,
        draw_ms: t.pass_ms.get(4).copied(),
        frame_ms: Some(t.pass_ms.iter().sum()),
        figures,
    }
}

/// World-space toe positions of `layers` at `world` (oracle).
fn toes(m: &Model, layers: &[Layer], world: Mat4) -> [Vec3; 2] {
    let p = crate::jobs::cpu_pose_layers(m, layers, world);
    let j = |n: &str| m.skeleton.find(n).map_or(Vec3::ZERO, |k| p.model[k as usize].w_axis.truncate());
    let (l, r) = (j("toe.L"), j("toe.R"));
    [world.transform_point3(l), world.transform_point3(r)]
}

/// Full-body aim while moving (the legs stand still: skating), walk on `lower` + aim on
/// `upper` and `head`, and the same plus an additive lean; each a strip of 5 frames over one
/// stride, seen from the side, with the planted foot's sliding speed.
pub fn layers(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let m = crate::runtime::load_asset("builtin:humanoid")?;
    let (walk, aim, lean) = (clip(&m, "walk")?, clip(&m, "aim")?, clip(&m, "lean_left")?);
    let (lower, upper, head) = (mask(&m, "lower")?, mask(&m, "upper")?, mask(&m, "head")?);
    let (period, speed) = (crate::asset::builtin::WALK_CYCLE_S, crate::asset::builtin::WALK_SPEED_MPS);
    let lean_ref = m.additive_index("lean_left");
    let stack = |k: usize, t: f32| -> Vec<Layer> {
        let a = Layer::new(aim, t.rem_euclid(m.clips[aim as usize].duration), 1.0);
        let wl = Layer::new(walk, t.rem_euclid(period), 1.0);
        match k {
            0 => vec![a],
            1 => vec![Layer { mask: lower, ..wl }, Layer { mask: upper, ..a }, Layer { mask: head, ..a }],
            _ => vec![
                Layer { mask: lower, ..wl },
                Layer { mask: upper, ..a },
                Layer { mask: head, ..a },
                Layer { additive: lean_ref, ..Layer::new(lean, 1.0, 0.7) },
            ],
        }
    };
    let labels = [
        "full-body aim while moving (skating)",
        "walk on lower + aim on upper, head",
        "the same + additive lean_left 0.7",
    ];
    let frames = 5;
    let world_at = |t: f32| Mat4::from_translation(Vec3::new(0.0, 0.0, speed * t));
    let span = speed * period;
    let (lo, hi) = (Vec3::new(-0.4, 0.0, -0.4), Vec3::new(0.4, 1.85, span + 0.4));
    let aspect = w as f32 / h as f32;
    let mut view = frame_box(lo, hi, aspect);
    // From the character's left side (+X), a little above and ahead.
    let c = (lo + hi) * 0.5;
    let d = (view.eye - view.target).length();
    view.eye = c + Vec3::new(1.0, 0.25, 0.15).normalize() * d;
    view.target = c;
    let (mut vs, mut medians) = (Vec::new(), Vec::new());
    for (k, label) in labels.iter().enumerate() {
        let ts: Vec<f32> = (0..frames).map(|f| period * f as f32 / (frames - 1) as f32).collect();
        let inst: Vec<InstanceGpu> =
            ts.iter().map(|&t| InstanceGpu::with_layers(world_at(t), &stack(k, t), WHITE)).collect();
        // Sliding: the lower toe's ground speed, sampled at 60 Hz over the stride.
        let mut slide = Vec::new();
        let dt = 1.0 / 60.0;
        let mut t = 0.0;
        while t + dt <= period {
            let (a, b) = (toes(&m, &stack(k, t), world_at(t)), toes(&m, &stack(k, t + dt), world_at(t + dt)));
            let low = if a[0].y < a[1].y { 0 } else { 1 };
            slide.push(((b[low] - a[low]) * Vec3::new(1.0, 0.0, 1.0)).length() / dt);
            t += dt;
        }
        slide.sort_by(f32::total_cmp);
        let median = slide[slide.len() / 2];
        medians.push(median);
        let (img, times) = shoot(ctx, &m, (w, h), &view, &inst)?;
        vs.push(variant(label, img, &times, format!("planted foot slides {median:.2} m/s (median, at {speed} m/s)")));
    }
    let caption = format!(
        "Five frames over one walk stride ({period:.2} s) of a character moving forward at {speed} m/s, seen \
         from its left. Top: the full-body aim clip, whose legs stand in the idle stance, so the body glides \
         and the feet skate (the planted foot moves at {:.2} m/s). Middle: the walk clip on the `lower` mask \
         and aim on `upper` and `head` (Quake 3's legs/torso split): the legs step and the planted foot \
         stays put ({:.2} m/s) while the arms hold the aim. Bottom: the same with the additive `lean_left` \
         at weight 0.7 on top, bending the spine sideways without touching the legs.",
        medians[0], medians[1]
    );
    let rows: Vec<Vec<Cell>> = vs.iter().map(|v| vec![cell(v)]).collect();
    let image = grid::compose("layers: full-body vs masked upper body vs + additive", &rows);
    Ok(Experiment { name: "layers", image, diff: None, caption, variants: vs })
}

/// An additive lean on the idle pose at weights 0, 0.5 and 1, and the base pose alone.
pub fn additive(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let m = crate::runtime::load_asset("builtin:humanoid")?;
    let (idle, lean) = (clip(&m, "idle")?, clip(&m, "lean_left")?);
    let r = m.additive_index("lean_left");
    let base = Layer::new(idle, 0.6, 1.0);
    let (lo, hi) = crate::jobs::posed_bounds(&m, Some(idle as usize), 0.6);
    let aspect = w as f32 / h as f32;
    let mut view = frame_box(lo - Vec3::new(0.3, 0.0, 0.0), hi + Vec3::new(0.3, 0.0, 0.0), aspect);
    let c = (lo + hi) * 0.5;
    view.eye = c + Vec3::new(0.0, 0.15, 1.0).normalize() * (view.eye - view.target).length();
    view.target = c;
    let spine = m.skeleton.find("chest").unwrap_or(0) as usize;
    let head = m.skeleton.find("head").unwrap_or(0) as usize;
    let mut vs = Vec::new();
    let base_pose = crate::jobs::cpu_pose_layers(&m, &[base], Mat4::IDENTITY);
    for (label, weight) in [
        ("base: idle", None),
        ("+ lean_left × 0", Some(0.0)),
        ("+ lean_left × 0.5", Some(0.5)),
        ("+ lean_left × 1", Some(1.0)),
    ] {
        let mut layers = vec![base];
        if let Some(wt) = weight {
            layers.push(Layer { additive: r, ..Layer::new(lean, 1.0, wt) });
        }
        let p = crate::jobs::cpu_pose_layers(&m, &layers, Mat4::IDENTITY);
        let moved = (p.model[head].w_axis - base_pose.model[head].w_axis).truncate().length() * 100.0;
        let tilt = {
            let (a, b) = (p.model[spine].y_axis.truncate(), base_pose.model[spine].y_axis.truncate());
            a.angle_between(b).to_degrees()
        };
        let inst = [InstanceGpu::with_layers(Mat4::IDENTITY, &layers, WHITE)];
        let (img, times) = shoot(ctx, &m, (w, h), &view, &inst)?;
        vs.push(variant(label, img, &times, format!("chest tilted {tilt:.1} deg, head moved {moved:.1} cm")));
    }
    let caption = "The idle pose with the additive clip `lean_left` (a spine bend authored against its own first \
                   key) applied at weights 0, 0.5 and 1: rotation deltas are slerped from the identity by the \
                   weight, so 0 leaves the base exactly (the first two cells are the same image) and 0.5 bends \
                   half as far as 1. The legs, which the clip does not move, stay planted."
        .to_string();
    let rows = vec![vs.iter().map(cell).collect()];
    let image = grid::compose("additive: lean_left at weights 0 / 0.5 / 1", &rows);
    Ok(Experiment { name: "additive", image, diff: None, caption, variants: vs })
}

/// Props at sockets: the built-in aiming a rifle with a hat and backpack, the built-in
/// carrying a box with a sword in the other hand, and CesiumMan with a sword at a hand node
/// and a hat at a socket defined by an offset from its neck.
pub fn props(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let prop = |n: &str| builtin_prop(n).ok_or_else(|| usage(format!("no built-in prop {n}")));
    let mut soldier = crate::runtime::load_asset("builtin:humanoid")?;
    for (p, s) in [("rifle", "hand.R"), ("hat", "head_top"), ("backpack", "back")] {
        soldier.attach(&prop(p)?, s)?;
    }
    let mut porter = crate::runtime::load_asset("builtin:humanoid")?;
    for (p, s) in [("box", "carry"), ("sword", "hand.L")] {
        porter.attach(&prop(p)?, s)?;
    }
    // The shared sample assets beside the repository (a missing file is an error naming it).
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf/CesiumMan/CesiumMan.glb");
    let mut cesium = crate::runtime::load_asset(&path.display().to_string())?;
    cesium.attach(&prop("sword")?, "Skeleton_arm_joint_R__3_")?;
    let neck = cesium.skeleton.find("Skeleton_neck_joint_2").unwrap_or(0);
    // Its neck's local +X points up the head.
    cesium.sockets.push(socket_at("crown", neck, Vec3::new(0.26, 0.0, 0.0), Vec3::new(0.0, 0.0, -90.0)));
    cesium.attach(&prop("hat")?, "crown")?;
    let (walk, aim) = (clip(&soldier, "walk")?, clip(&soldier, "aim")?);
    let aim_layers = vec![
        Layer { mask: mask(&soldier, "lower")?, ..Layer::new(walk, 0.3, 1.0) },
        Layer { mask: mask(&soldier, "upper")?, ..Layer::new(aim, 0.5, 1.0) },
        Layer { mask: mask(&soldier, "head")?, ..Layer::new(aim, 0.5, 1.0) },
    ];
    let carry = vec![Layer::new(clip(&porter, "carry")?, 0.5, 1.0)];
    let cesium_layers = vec![Layer::new(0, 0.8, 1.0)];
    let mut vs = Vec::new();
    let aspect = w as f32 / h as f32;
    for (label, m, layers) in [
        ("built-in: rifle at hand.R, hat, backpack; aim on walk", &soldier, &aim_layers),
        ("built-in: box at carry, sword at hand.L", &porter, &carry),
        ("CesiumMan: sword at a hand node, hat at a neck offset", &cesium, &cesium_layers),
    ] {
        let (lo, hi) = crate::jobs::posed_bounds_layers(m, layers);
        let view = frame_box(lo, hi, aspect);
        let inst = [InstanceGpu::with_layers(Mat4::IDENTITY, layers, WHITE)];
        let (img, times) = shoot(ctx, m, (w, h), &view, &inst)?;
        let tris = m.triangle_count();
        let prop_tris: usize =
            m.primitives.iter().filter(|p| m.materials[p.material].prop.is_some()).map(|p| p.indices.len() / 3).sum();
        vs.push(variant(label, img, &times, format!("{} props, {prop_tris} of {tris} triangles", m.props.len())));
    }
    let caption = "Props carried at sockets (Quake 3's tags). Each prop hangs on a socket node the fk pass \
                   computes as one more palette entry, so it moves with its joint on the GPU with no readback \
                   and is culled and LODed with its character. The built-in's `hand.R` socket points a rifle \
                   where the chest faces in the aim pose; `carry` holds a box between the hands; CesiumMan has \
                   no sockets of its own, so the sword takes a hand node as its socket and the hat a socket \
                   defined by an offset and rotation from the neck, as a scene's [crowd.sockets] would."
        .to_string();
    let rows = vec![vs.iter().map(cell).collect()];
    let image = grid::compose("props: sockets on the built-in and CesiumMan", &rows);
    Ok(Experiment { name: "props", image, diff: None, caption, variants: vs })
}

/// The same 16 agents (idle, a grid) with variety off and on: the default scene's
/// palettes and heights.
pub fn variety(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let m = crate::runtime::load_asset("builtin:humanoid")?;
    let idle = clip(&m, "idle")?;
    let scene = crate::crowd::default_scene();
    let v = scene.crowds[0].variety.as_ref().map(|v| v.variety()).unwrap_or_default();
    let aspect = w as f32 / h as f32;
    let (base, view) = crate::jobs::render::grid_scene(&m, Some(idle as usize), 0.8, 16, aspect);
    let mut vs = Vec::new();
    for (label, on) in
        [("variety off: 16 clones", false), ("variety on: the default scene's palettes and heights", true)]
    {
        let inst: Vec<InstanceGpu> = base
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let mut x = InstanceGpu { tint: WHITE, ..*b };
                if on {
                    let look = v.choose(m.region_colours.as_ref(), 1, i as u64);
                    x.regions = crate::passes::types::pack_ratios(&look.ratios);
                    let world = Mat4::from_cols_array_2d(&b.world) * Mat4::from_scale(Vec3::splat(look.height));
                    x.world = world.to_cols_array_2d();
                }
                x
            })
            .collect();
        let heights: Vec<f32> = inst.iter().map(|x| Mat4::from_cols_array_2d(&x.world).y_axis.length()).collect();
        let (lo, hi) = heights.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let (img, times) = shoot(ctx, &m, (w, h), &view, &inst)?;
        vs.push(variant(label, img, &times, format!("heights {lo:.2}-{hi:.2}")));
    }
    let caption = "The same 16 built-in humanoids idling, without and with the default scene's [crowd.variety]: \
                   each agent draws a skin, shirt, trousers and hair colour from the palettes and a height \
                   scale from 0.92 to 1.08. The built-in's texture carries a region code in its alpha; the \
                   draw pass reads it at the nearest texel and multiplies the texel by the agent's ratio for \
                   that region (palette colour over the region's own colour, in linear light), so stripes \
                   and grain keep their shading while the hue changes, and shoes, belt and eyes stay as \
                   they are."
        .to_string();
    let rows = vec![vs.iter().map(cell).collect()];
    let image = grid::compose("variety: off vs on", &rows);
    Ok(Experiment { name: "variety", image, diff: None, caption, variants: vs })
}
