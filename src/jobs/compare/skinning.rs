//! `horde compare skinning` and `horde compare explicit`: how vertices move. LBS against
//! dual quaternions against explicit (baked vertex) playback on the candy-wrapper cases, and
//! explicit playback at falling sample rates against the skeletal pose on a fast swing.

use super::grid::{self, Cell};
use super::{Experiment, Variant};
use crate::anim::explicit::{Quantize, VertexAnim};
use crate::anim::{self, Layer};
use crate::asset::cylinder::{self, cross_section_area, ring_vertex, MIDDLE_RING, SEGMENTS};
use crate::asset::{Channel, ChannelPath, Clip, Interpolation, Model, Transform};
use crate::bake::vertex_anim::{self, VaOptions};
use crate::error::{usage, Result};
use crate::frame::{CharacterSpec, CullOptions, Explicit, FrameTimes, Renderer};
use crate::gpu::Context;
use crate::jobs::render::{frame_box, frame_constants};
use crate::passes::dqs::Skinning;
use crate::passes::types::{InstanceGpu, SkinnedVertexGpu};
use glam::{Mat4, Quat, Vec3, Vec4};
use image::RgbaImage;
use std::sync::Arc;

/// One variant: how its vertices move.
#[derive(Clone, Copy)]
enum How<'a> {
    Skeletal(Skinning),
    Explicit(&'a VertexAnim),
}

/// Render one instance of `model` under `how` at (clip, t); returns the image, the times and
/// the skinned vertices (LOD0) the draw used.
#[allow(clippy::too_many_arguments)]
fn shoot(
    ctx: &Arc<Context>,
    model: &Model,
    how: How,
    (w, h): (u32, u32),
    view: &crate::jobs::render::View,
    clip: u32,
    t: f32,
) -> Result<(RgbaImage, FrameTimes, Vec<SkinnedVertexGpu>)> {
    let (skinning, explicit) = match how {
        How::Skeletal(s) => (s, None),
        How::Explicit(anim) => (Skinning::Lbs, Some(Explicit { anim, from_lod: 0 })),
    };
    let spec = CharacterSpec { model, instances: 1, skinning, explicit, impostor: None };
    let mut r = Renderer::with_characters(ctx, &[spec], w, h, CullOptions::off())?;
    let f = frame_constants(view, w as f32 / h as f32);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, clip, t, [1.0; 4])];
    r.frame(&f, &inst, true)?;
    let times = r.frame(&f, &inst, true)?;
    let skinned = r.read_skinned(1)?;
    Ok((r.image(), times, skinned))
}

fn bake(model: &Model, clip: &str, fps: f32) -> Result<VertexAnim> {
    let o = VaOptions { fps, quantize: Quantize::Q32, clips: vec![clip.to_string()], skinning: Skinning::Lbs };
    Ok(vertex_anim::bake(model, &o, &mut |_, _| {})?)
}

fn skin_ms(t: &FrameTimes) -> f64 {
    t.pass_ms.get(3).copied().unwrap_or(0.0)
}

fn cell(label: &str, image: RgbaImage, figures: String) -> (Cell, Variant) {
    eprintln!("  {label}: {figures}");
    let v = Variant {
        label: label.into(),
        image: image.clone(),
        triangles: None,
        draw_ms: None,
        frame_ms: None,
        figures: figures.clone(),
    };
    (Cell { image, label: label.into(), figures }, v)
}

/// The built-in with a clip that turns the left forearm about its own axis from 0 to `deg`
/// over one second (keys every 10 degrees). Returns the model, the clip and the elbow data
/// (joint, axis) for the cross-section.
fn forearm_twist(deg: f32) -> Result<(Model, u32, u32, Vec3)> {
    let mut m = crate::runtime::load_asset("builtin:humanoid")?;
    let fore = m.skeleton.find("forearm.L").ok_or_else(|| usage("builtin:humanoid: no forearm.L"))?;
    let hand = m.skeleton.find("hand.L").ok_or_else(|| usage("builtin:humanoid: no hand.L"))?;
    // Rest pose: translation-only locals, so the bone's model-space direction is its axis.
    let rest: Vec<Transform> = m.skeleton.nodes.iter().map(|n| n.rest).collect();
    let mut g = vec![Mat4::IDENTITY; rest.len()];
    anim::local_to_model(&m.skeleton, &rest, &mut g);
    let axis = (g[hand as usize].w_axis - g[fore as usize].w_axis).truncate().normalize();
    let keys = (deg / 10.0).ceil() as usize;
    let times: Vec<f32> = (0..=keys).map(|k| k as f32 / keys as f32).collect();
    let values = times.iter().map(|t| Vec4::from(Quat::from_axis_angle(axis, (deg * t).to_radians()))).collect();
    m.clips.push(Clip {
        name: Some("forearm twist".into()),
        duration: 1.0,
        channels: vec![Channel {
            node: fore,
            path: ChannelPath::Rotation,
            interpolation: Interpolation::Linear,
            times,
            values,
        }],
        morph_weights: Vec::new(),
    });
    let clip = m.clips.len() as u32 - 1;
    Ok((m, clip, fore, axis))
}

/// Cross-section area at the elbow: the arm vertices within 1.5 cm of the plane through the
/// forearm joint (bind pose), at `pos`, in that plane (a twist about the bone's own axis
/// leaves the elbow where it was).
fn elbow_area(m: &Model, fore: u32, axis: Vec3, pos: &[Vec3], elbow: Vec3) -> f32 {
    let p = &m.primitives[0];
    let pts: Vec<Vec3> = (0..p.positions.len())
        .filter(|&v| (p.positions[v] - elbow).dot(axis).abs() < 0.015 && (p.positions[v] - elbow).length() < 0.1)
        .filter(|&v| {
            p.joints[v].iter().zip(&p.weights[v]).any(|(&j, &w)| w > 0.0 && (j as u32 == fore || j as u32 + 1 == fore))
        })
        .map(|v| pos[v])
        .collect();
    cross_section_area(&pts, elbow, axis)
}

/// `horde compare skinning`: the twisted cylinder at 150 degrees and the built-in's forearm
/// twisted 150 degrees, under LBS, DQS and explicit playback (a bake made with LBS).
pub fn skinning(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let deg = 150.0;
    let mut rows = Vec::new();
    let mut variants = Vec::new();
    let mut figures = Vec::new();
    // Row 1: the cylinder.
    let cyl = cylinder::twist_cylinder();
    let t = cylinder::time_for_twist(deg);
    let va = bake(&cyl, "twist", 30.0)?;
    let aspect = w as f32 / h as f32;
    let half = Vec3::new(cylinder::RADIUS, 0.0, cylinder::RADIUS) * 1.3;
    let view = frame_box(-half, half + Vec3::Y * cylinder::LENGTH, aspect);
    let centre = Vec3::Y * (cylinder::LENGTH * 0.5);
    let ring: Vec<Vec3> = (0..SEGMENTS).map(|s| cyl.primitives[0].positions[ring_vertex(MIDDLE_RING, s)]).collect();
    let a0 = cross_section_area(&ring, centre, Vec3::Y);
    let mut row = Vec::new();
    for (label, how) in [
        ("LBS", How::Skeletal(Skinning::Lbs)),
        ("DQS", How::Skeletal(Skinning::Dqs)),
        ("explicit (LBS bake, 30 fps)", How::Explicit(&va)),
    ] {
        let (img, times, sk) = shoot(ctx, &cyl, how, (w, h), &view, 0, t)?;
        let pts: Vec<Vec3> = (0..SEGMENTS).map(|s| sk[ring_vertex(MIDDLE_RING, s)].position()).collect();
        let keep = cross_section_area(&pts, centre, Vec3::Y) / a0;
        figures.push((format!("cylinder {label}"), keep));
        let (c, v) = cell(
            &format!("cylinder, {label}"),
            img,
            format!("area kept {:.1} % · skin {:.2} ms", keep * 100.0, skin_ms(&times)),
        );
        row.push(c);
        variants.push(v);
    }
    rows.push(row);
    // Row 2: the built-in's forearm.
    let (m, clip, fore, axis) = forearm_twist(deg)?;
    let va = bake(&m, "forearm twist", 30.0)?;
    let rest: Vec<Transform> = m.skeleton.nodes.iter().map(|n| n.rest).collect();
    let mut g = vec![Mat4::IDENTITY; rest.len()];
    anim::local_to_model(&m.skeleton, &rest, &mut g);
    let elbow = g[fore as usize].w_axis.truncate();
    let rest_area = elbow_area(&m, fore, axis, &m.primitives[0].positions, elbow);
    let view = frame_box(elbow - Vec3::new(0.2, 0.32, 0.2), elbow + Vec3::new(0.2, 0.12, 0.2), aspect);
    let mut row = Vec::new();
    for (label, how) in [
        ("LBS", How::Skeletal(Skinning::Lbs)),
        ("DQS", How::Skeletal(Skinning::Dqs)),
        ("explicit (LBS bake, 30 fps)", How::Explicit(&va)),
    ] {
        let (img, times, sk) = shoot(ctx, &m, how, (w, h), &view, clip, 1.0)?;
        let pos: Vec<Vec3> = sk.iter().map(|v| v.position()).collect();
        let keep = elbow_area(&m, fore, axis, &pos, elbow) / rest_area.max(1e-12);
        figures.push((format!("forearm {label}"), keep));
        let (c, v) = cell(
            &format!("forearm 150°, {label}"),
            img,
            format!("area kept {:.1} % · skin {:.2} ms", keep * 100.0, skin_ms(&times)),
        );
        row.push(c);
        variants.push(v);
    }
    rows.push(row);
    let f = |k: &str| figures.iter().find(|(n, _)| n == k).map_or(0.0, |x| (1.0 - x.1) * 100.0);
    let caption = format!(
        "The candy wrapper. Top: a cylinder on two joints, weighted from the lower to the upper joint across its middle, \
         with the upper joint turned {deg:.0}° about the axis. Bottom: the built-in's left forearm turned {deg:.0}° about \
         its own axis. LBS blends the two joints' matrices, and a blend of two rotations {deg:.0}° apart is no rotation: \
         the middle shrinks towards the axis (cross-section lost: cylinder {:.1} %, elbow {:.1} %). DQS blends the \
         joints' dual quaternions and renormalises, which stays a rigid motion: lost {:.1} % and {:.1} %. Explicit \
         playback shows what its bake stored, here an LBS bake at 30 samples/s, so it keeps LBS's collapse exactly \
         (lost {:.1} % and {:.1} %); a bake made with --skinning dqs keeps DQS's shape. Areas are measured on the \
         vertices the GPU skinned for these images.",
        f("cylinder LBS"),
        f("forearm LBS"),
        f("cylinder DQS"),
        f("forearm DQS"),
        f("cylinder explicit (LBS bake, 30 fps)"),
        f("forearm explicit (LBS bake, 30 fps)"),
    );
    let image = grid::compose("skinning: LBS vs DQS vs explicit at a 150° twist", &rows);
    Ok(Experiment { name: "skinning", image, diff: None, caption, variants })
}

/// The built-in with a fast swing: the left upper arm turning 160° about Z in 0.5 s
/// (smoothstep, keys every 0.05 s). Returns the model and the clip.
fn fast_swing() -> Result<(Model, u32)> {
    let mut m = crate::runtime::load_asset("builtin:humanoid")?;
    let arm = m.skeleton.find("upper_arm.L").ok_or_else(|| usage("builtin:humanoid: no upper_arm.L"))?;
    let times: Vec<f32> = (0..=10).map(|k| 0.05 * k as f32).collect();
    let values = times
        .iter()
        .map(|&t| {
            let x = t / 0.5;
            let s = x * x * (3.0 - 2.0 * x);
            Vec4::from(Quat::from_rotation_z((160.0 * s).to_radians()))
        })
        .collect();
    m.clips.push(Clip {
        name: Some("fast swing".into()),
        duration: 0.5,
        channels: vec![Channel {
            node: arm,
            path: ChannelPath::Rotation,
            interpolation: Interpolation::Linear,
            times,
            values,
        }],
        morph_weights: Vec::new(),
    });
    let clip = m.clips.len() as u32 - 1;
    Ok((m, clip))
}

/// `horde compare explicit`: explicit playback at 30, 10 and 5 samples/s against the skeletal
/// pose, half-way between samples of a fast swing.
pub fn explicit(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let (m, clip) = fast_swing()?;
    let t = 0.25;
    let aspect = w as f32 / h as f32;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for k in 0..=4 {
        let (l, u) = crate::jobs::posed_bounds(&m, Some(clip as usize), 0.125 * k as f32);
        lo = lo.min(l);
        hi = hi.max(u);
    }
    let view = frame_box(lo, hi, aspect);
    let vp = Mat4::from_cols_array_2d(&frame_constants(&view, aspect).view_proj);
    // The skeletal oracle at t, for the error figures.
    let skel = &m.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    anim::sample_blended(skel, &m.clips, &[Layer::new(clip, t, 1.0)], &mut local);
    let mut g = vec![Mat4::IDENTITY; skel.nodes.len()];
    anim::local_to_model(skel, &local, &mut g);
    let mut pal = vec![Mat4::IDENTITY; skel.palette.len()];
    anim::model_to_palette(skel, &g, Mat4::IDENTITY, &mut pal);
    let mut cpu = anim::SkinnedVertices::default();
    anim::skin_primitive(&m.primitives[0], &pal, &mut cpu);
    let (img, times, _) = shoot(ctx, &m, How::Skeletal(Skinning::Lbs), (w, h), &view, clip, t)?;
    let mut cells = Vec::new();
    let mut variants = Vec::new();
    let (c, v) =
        cell("skeletal (LBS)", img, format!("sample + fk + skin {:.2} ms", times.pass_ms[1..4].iter().sum::<f64>()));
    cells.push(c);
    variants.push(v);
    let mut errs = Vec::new();
    for fps in [30.0, 10.0, 5.0] {
        let va = bake(&m, "fast swing", fps)?;
        let (mut img, times, sk) = shoot(ctx, &m, How::Explicit(&va), (w, h), &view, clip, t)?;
        let (wi, worst) = sk
            .iter()
            .zip(&cpu.positions)
            .map(|(g, c)| (g.position() - *c).length())
            .enumerate()
            .fold((0, 0.0f32), |a, (i, e)| if e > a.1 { (i, e) } else { a });
        // Where the worst vertex should be (cross) and where the lerp put it (dot).
        let to_px = |p: Vec3| {
            let c = vp * p.extend(1.0);
            ((c.x / c.w + 1.0) * 0.5 * w as f32, (1.0 - c.y / c.w) * 0.5 * h as f32)
        };
        let size = (w.min(h) as f32 / 40.0).max(3.0);
        grid::draw_line(&mut img, to_px(cpu.positions[wi]), to_px(sk[wi].position()), size * 0.25, [255, 230, 80]);
        grid::draw_cross(&mut img, to_px(cpu.positions[wi]), size, size * 0.3, [60, 220, 90]);
        grid::draw_dot(&mut img, to_px(sk[wi].position()), size * 0.45, [255, 230, 80]);
        let c0 = &va.clips[0];
        let (_, a) = va.frame_at(0, t);
        errs.push((fps, worst));
        let (c, v) = cell(
            &format!("explicit, {fps:.0} samples/s"),
            img,
            format!(
                "worst {:.1} mm · a = {a:.2} of {:.0} ms · skin {:.2} ms",
                worst * 1e3,
                c0.duration / c0.frames as f32 * 1e3,
                skin_ms(&times)
            ),
        );
        cells.push(c);
        variants.push(v);
    }
    let e = |fps: f32| errs.iter().find(|x| x.0 == fps).map_or(0.0, |x| x.1 * 1e3);
    let caption = format!(
        "Explicit playback stores vertices, not rotations, so between two samples it can only lerp positions. The clip \
         swings the left arm 160° in 0.5 s; each image is taken at t = {t} s, half-way between two samples of every \
         bake. The swing peaks at 480°/s at mid-swing. At 30 samples/s (16° of swing between samples there) the lerp stays close to the arc: worst vertex {:.1} mm from the \
         skeletal pose. At 10 samples/s (48° between samples) the hand cuts inside the arc and the \
         arm shortens: {:.1} mm. At 5 samples/s (the 0.5 s clip keeps 3 intervals of 167 ms, 80° apart) the arm visibly shrinks towards its chord: {:.1} mm, \
         the same failure as component-wise matrix lerp (compare interpolation), now in vertex space. The green cross          marks where the worst vertex belongs, the yellow dot where the lerp put it. Memory scales \
         with the rate (every vertex of every LOD per sample), the error with the square of the angle between samples.",
        e(30.0),
        e(10.0),
        e(5.0)
    );
    let image = grid::compose("explicit: vertex keyframes at 30 / 10 / 5 samples per second vs skeletal", &[cells]);
    Ok(Experiment { name: "explicit", image, diff: None, caption, variants })
}
