//! The experiments of `horde compare`: each renders its variants (one [`Renderer`] per
//! variant, one shared context) and composes them with captions.

use super::grid::{self, Cell};
use super::interp::{palette, two_key_clip, Interp};
use super::{Experiment, Variant};
use crate::anim::ik::{chain_to_model, rotation_distribution, CcdJob, FabrikJob, JointLimit, TwoBoneJob};
use crate::asset::{Model, Transform};
use crate::error::{usage, Result};
use crate::frame::{proj_scale, CullOptions, FrameTimes, Renderer};
use crate::gpu::Context;
use crate::jobs::posed_bounds;
use crate::jobs::render::{frame_box, frame_constants, View};
use crate::passes::types::InstanceGpu;
use glam::{Mat4, Quat, Vec3};
use image::{Rgba, RgbaImage};
use std::path::Path;
use std::sync::Arc;

const WHITE: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
/// Difference images amplify |a - b| this much.
pub const DIFF_GAIN: f32 = 4.0;

pub(super) fn load(source: &str) -> Result<Model> {
    eprintln!("  loading {source}");
    Ok(crate::runtime::load_asset(source)?)
}

fn clip(model: &Model, name: &str) -> Result<u32> {
    model.find_clip(name).map(|c| c as u32).ok_or_else(|| usage(format!("{}: no clip '{name}'", model.source)))
}

pub(super) use super::shoot::{shoot, shoot_morphs};

fn draw_ms(t: &FrameTimes) -> f64 {
    t.pass_ms.get(4).copied().unwrap_or(0.0)
}

fn frame_ms(t: &FrameTimes) -> f64 {
    t.pass_ms.iter().sum()
}

fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn variant(label: &str, img: RgbaImage, tris: u64, t: &FrameTimes) -> Variant {
    let figures = format!("{} tris · draw {:.1} ms · frame {:.1} ms", thousands(tris), draw_ms(t), frame_ms(t));
    eprintln!("  {label}: {figures}");
    Variant {
        label: label.into(),
        image: img,
        triangles: Some(tris),
        draw_ms: Some(draw_ms(t)),
        frame_ms: Some(frame_ms(t)),
        figures,
    }
}

pub(super) fn cell(v: &Variant) -> Cell {
    Cell { image: v.image.clone(), label: v.label.clone(), figures: v.figures.clone() }
}

/// The labelled difference cell of two variants, and its two mean differences (character
/// pixels, shared background pixels).
pub(super) fn diff_cell(a: &Variant, b: &Variant) -> (Cell, f64, f64) {
    let d = grid::diff_image(&a.image, &b.image, DIFF_GAIN);
    let ch = grid::mean_abs_diff(&a.image, &b.image, &grid::character_mask(&a.image, &b.image));
    let bg = grid::mean_abs_diff(&a.image, &b.image, &grid::shared_background_mask(&a.image, &b.image));
    let c = Cell {
        image: d,
        label: format!("|{} − {}| × {DIFF_GAIN}", short(&a.label), short(&b.label)),
        figures: format!("mean |Δ| {ch:.2} on character, {bg:.2} on background"),
    };
    (c, ch, bg)
}

fn short(label: &str) -> &str {
    label.split([' ', '(']).next().unwrap_or(label)
}

/// A view of the upper `fraction` of the posed character.
fn close_view(model: &Model, clip: u32, t: f32, fraction: f32, aspect: f32) -> View {
    let (mut lo, hi) = posed_bounds(model, Some(clip as usize), t);
    lo.y = hi.y - fraction * (hi.y - lo.y);
    frame_box(lo, hi, aspect)
}

pub(super) fn finish(
    name: &'static str,
    title: &str,
    rows: Vec<Vec<Cell>>,
    diff: Option<Cell>,
    caption: String,
    variants: Vec<Variant>,
) -> Experiment {
    let image = grid::compose(title, &rows);
    let diff = diff.map(|d| grid::compose(&format!("{title}: difference"), &[vec![d]]));
    Experiment { name, image, diff, caption, variants }
}

/// 1. Per-vertex (Gouraud, shading 2) vs per-pixel lighting with the normal map (shading 0).
pub fn lighting(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let model = load("builtin:humanoid")?;
    let (c, t) = (clip(&model, "walk")?, 0.25);
    let aspect = w as f32 / h as f32;
    let view = close_view(&model, c, t, 0.45, aspect);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, c, t, WHITE)];
    let tris = model.triangle_count() as u64;
    let mut vs = Vec::new();
    for (label, shading) in [("per-vertex (Gouraud)", 2), ("per-pixel + normal map", 0)] {
        let mut f = frame_constants(&view, aspect);
        f.shading = shading;
        let (img, times) = shoot(ctx, &model, (w, h), &f, &inst, None)?;
        vs.push(variant(label, img, tris, &times));
    }
    let (d, ch, bg) = diff_cell(&vs[0], &vs[1]);
    let caption = format!(
        "The built-in humanoid close up (walk clip at {t} s), lit once per vertex and interpolated \
         (Gouraud, shading mode 2) and once per pixel with the baked normal map (shading mode 0). \
         Look at the specular highlights and the shading across large triangles: per-vertex lighting \
         smears highlights over whole triangles and loses the normal-map detail; per-pixel lighting keeps \
         them sharp.\n\nMean absolute difference {ch:.2} (of 255) over character pixels and {bg:.2} over \
         the background, which must agree exactly: only the shading differs."
    );
    let rows = vec![vec![cell(&vs[0]), cell(&vs[1]), d.clone()]];
    Ok(finish("lighting", "lighting: per-vertex vs per-pixel", rows, Some(d), caption, vs))
}

/// 2. The low mesh without and with its baked normal map, and the high source mesh.
pub fn normal_map(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let low = load("builtin:humanoid")?;
    let high = load("builtin:humanoid-high")?;
    let (c, t) = (clip(&low, "walk")?, 0.25);
    let aspect = w as f32 / h as f32;
    let view = close_view(&low, c, t, 0.45, aspect);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, c, t, WHITE)];
    let mut vs = Vec::new();
    for (label, model, shading) in
        [("low, no normal map", &low, 1), ("low + baked normal map", &low, 0), ("high source mesh", &high, 1)]
    {
        let mut f = frame_constants(&view, aspect);
        f.shading = shading;
        let (img, times) = shoot(ctx, model, (w, h), &f, &inst, None)?;
        vs.push(variant(label, img, model.triangle_count() as u64, &times));
    }
    let (d, ch, _) = diff_cell(&vs[0], &vs[1]);
    let caption = format!(
        "Same camera and pose (walk at {t} s). Left: the {} -triangle built-in humanoid lit per pixel from \
         its interpolated vertex normals only. Middle: the same mesh with the tangent-space normal map horde \
         bakes from builtin:humanoid-high. Right: builtin:humanoid-high itself ({} triangles). The normal map \
         should bring the middle image's shading detail (seams, folds, bevels) close to the right one at the \
         left one's triangle count; the silhouette stays the low mesh's. Compare the GPU draw times under \
         each cell (lavapipe, this run).\n\nMean absolute difference without vs with the map: {ch:.2} over \
         character pixels.",
        thousands(low.triangle_count() as u64),
        thousands(high.triangle_count() as u64)
    );
    let rows = vec![vs.iter().map(cell).collect()];
    Ok(finish("normal-map", "normal map: low / low + map / high", rows, Some(d), caption, vs))
}

/// The arm sweep shared by `interpolation` and `long-arc`: the built-in humanoid with a clip
/// of two keys on the left upper arm added at the end. Returns (model, clip index).
fn with_arm_clip(a: Quat, b: Quat) -> Result<(Model, u32)> {
    let mut model = load("builtin:humanoid")?;
    let arm = model.skeleton.find("upper_arm.L").ok_or_else(|| usage("builtin:humanoid: no upper_arm.L"))?;
    model.clips.push(two_key_clip("arm sweep", arm, a, b));
    let c = model.clips.len() as u32 - 1;
    Ok((model, c))
}

/// A view of the whole character over the sweep.
fn sweep_view(model: &Model, c: u32, aspect: f32) -> View {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let (l, h) = posed_bounds(model, Some(c as usize), t);
        lo = lo.min(l);
        hi = hi.max(h);
    }
    frame_box(lo, hi, aspect)
}

/// 3. Slerp (GPU) vs component-wise lerp of rotation matrices vs nlerp.
pub fn interpolation(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let angle = 150f32;
    let t = 0.5;
    let (model, c) = with_arm_clip(Quat::IDENTITY, Quat::from_rotation_z(angle.to_radians()))?;
    let aspect = w as f32 / h as f32;
    let view = sweep_view(&model, c, aspect);
    let f = frame_constants(&view, aspect);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, c, t, WHITE)];
    let clip_ref = &model.clips[c as usize];
    let tris = model.triangle_count() as u64;
    let mut vs = Vec::new();
    for (label, how) in [
        ("slerp (GPU sampler)", None),
        ("matrix lerp (CPU)", Some(Interp::MatrixLerp)),
        ("nlerp (CPU)", Some(Interp::Nlerp)),
    ] {
        let pal = how.map(|h| palette(&model, clip_ref, t, h));
        let (img, times) = shoot(ctx, &model, (w, h), &f, &inst, pal.as_deref())?;
        vs.push(variant(label, img, tris, &times));
    }
    let (d, ch_lerp, _) = diff_cell(&vs[0], &vs[1]);
    let nl = grid::mean_abs_diff(&vs[0].image, &vs[2].image, &grid::character_mask(&vs[0].image, &vs[2].image));
    let det = glam::Mat3::from_mat4(
        palette(&model, clip_ref, t, Interp::MatrixLerp)[model.skeleton.find("upper_arm.L").unwrap() as usize],
    )
    .determinant();
    let (k0, k1) = (Quat::IDENTITY, Quat::from_rotation_z(angle.to_radians()));
    let lag = (crate::anim::quat::slerp_short(k0, k1, 0.25).angle_between(k0)
        - crate::anim::quat::nlerp_short(k0, k1, 0.25).angle_between(k0))
    .to_degrees();
    let caption = format!(
        "One joint, one time, three interpolations. The clip: two keys on the left upper arm, the rest pose \
         at 0 s and a {angle:.0}° rotation about the view axis (Z) at 1 s, sampled at t = {t} s (keys far \
         apart on purpose). Left: slerp, what the GPU sampler does (the arm turns {:.0}°). Middle: each key \
         quaternion turned into a 3x3 matrix and the two matrices lerped component-wise, without \
         re-orthonormalising: the result is no rotation, so the arm (and everything below it) shrinks and \
         shears in the plane of the swing (determinant {det:.2} instead of 1). Right: nlerp, which stays a rotation and at the midpoint of two keys equals slerp exactly (both \
         are symmetric); it only runs at a different angular speed elsewhere, {lag:.1}° behind slerp at \
         t = 0.25 on this swing. The matrix-lerp and nlerp poses are computed on the CPU and skinned through the renderer's palette \
         override.\n\nMean absolute difference over character pixels: slerp vs matrix lerp {ch_lerp:.2}, \
         slerp vs nlerp {nl:.2}.",
        angle * t
    );
    let rows = vec![vs.iter().map(cell).chain([d.clone()]).collect()];
    Ok(finish("interpolation", "interpolation: slerp vs matrix lerp vs nlerp", rows, Some(d), caption, vs))
}

/// 4. Slerp the long way round vs the short way, between keys with dot < 0.
pub fn long_arc(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let angle = 100f32;
    let a = Quat::IDENTITY;
    // -b is the same rotation as b, but dot(a, -b) < 0: the short-arc sampler flips it back,
    // slerp_long does not and turns 360 - angle degrees the other way.
    let b = -Quat::from_rotation_z(angle.to_radians());
    let (model, c) = with_arm_clip(a, b)?;
    let clip_ref = &model.clips[c as usize];
    let aspect = w as f32 / h as f32;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for how in [Interp::Slerp, Interp::SlerpLong] {
        for k in 0..=8 {
            let pal = palette(&model, clip_ref, k as f32 / 8.0, how);
            let mut out = crate::anim::SkinnedVertices::default();
            for p in &model.primitives {
                crate::anim::skin_primitive(p, &pal, &mut out);
                for v in &out.positions {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
        }
    }
    let f = frame_constants(&frame_box(lo, hi, aspect), aspect);
    let times = [0.0f32, 0.25, 0.5, 0.75, 1.0];
    let tris = model.triangle_count() as u64;
    let mut rows = Vec::new();
    let mut vs = Vec::new();
    for (name, how, q) in [
        ("short arc", Interp::Slerp, crate::anim::quat::slerp_short as fn(Quat, Quat, f32) -> Quat),
        ("long arc", Interp::SlerpLong, crate::anim::quat::slerp_long),
    ] {
        let inst = [InstanceGpu::new(Mat4::IDENTITY, c, 0.0, WHITE)];
        let mut r = Renderer::new(ctx, &model, 1, w, h)?;
        let mut row = Vec::new();
        for &t in &times {
            r.set_palette_override(Some(&palette(&model, clip_ref, t, how)))?;
            let ft = r.frame(&f, &inst, true)?;
            let rot = q(a, b, t);
            let deg = (2.0 * rot.z.atan2(rot.w)).to_degrees();
            let deg = if deg > 180.0 {
                deg - 360.0
            } else if deg < -180.0 {
                deg + 360.0
            } else {
                deg
            };
            let mut v = variant(&format!("{name}, t = {t}"), r.image(), tris, &ft);
            v.figures = format!("arm turned {deg:+.0}° about Z · draw {:.1} ms", draw_ms(&ft));
            row.push(cell(&v));
            vs.push(v);
        }
        rows.push(row);
    }
    let (d, ch, _) = diff_cell(&vs[2], &vs[7]);
    let caption = format!(
        "Two keys on the left upper arm: the rest pose, and a {angle:.0}° turn about Z stored as the \
         negated quaternion (-q is the same rotation, but now dot(key0, key1) < 0). Top row: slerp on the \
         shorter arc (what the sampler does: it flips the sign of the second key), the arm rises {angle:.0}° \
         outward. Bottom row: slerp without the flip (slerp_long) turns {:.0}° the other way, through the \
         body and over the head, to arrive at the same final pose at t = 1. Both rows are computed on the \
         CPU and skinned through the palette override; each cell names the arm's angle at that time.\n\n\
         Mean absolute difference at t = 0.5 over character pixels: {ch:.2}; at t = 0 and t = 1 the rows agree.",
        360.0 - angle
    );
    Ok(finish("long-arc", "long arc vs short arc (slerp, keys with dot < 0)", rows, Some(d), caption, vs))
}

/// Thresholds that force LOD `l` for any projected size.
fn forced_lod(l: usize) -> [f32; 3] {
    std::array::from_fn(|i| if i < l { f32::MAX } else { -1.0 })
}

const LOD_TINTS: [[f32; 4]; 4] =
    [[1.0, 0.08, 0.08, 1.0], [1.0, 0.95, 0.1, 1.0], [0.1, 1.0, 0.15, 1.0], [0.15, 0.35, 1.0, 1.0]];

/// 5. LOD0..3 of one character, and a crowd tinted by the LOD each instance got.
pub fn lod(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let model = load("builtin:humanoid")?;
    let (c, t) = (clip(&model, "walk")?, 0.25);
    let aspect = w as f32 / h as f32;
    let (lo, hi) = posed_bounds(&model, Some(c as usize), t);
    let view = frame_box(lo, hi, aspect);
    let mut f = frame_constants(&view, aspect);
    f.proj_scale = proj_scale(view.fov_y, h);
    let inst = [InstanceGpu::new(Mat4::IDENTITY, c, t, WHITE)];
    let mut vs = Vec::new();
    let mut levels = Vec::new();
    for l in 0..4 {
        let opts = CullOptions {
            frustum: false,
            lod: true,
            lod_px: Some(forced_lod(l)),
            hysteresis: 0.0,
            ..Default::default()
        };
        let mut r = Renderer::with_characters(ctx, &[(&model, 1)], w, h, opts)?;
        r.frame(&f, &inst, true)?;
        let times = r.frame(&f, &inst, true)?;
        let got = r.read_visible()?.first().map(|v| v.lod).unwrap_or(u32::MAX);
        if got != l as u32 {
            return Err(usage(format!("lod: forced LOD{l} but the cull pass chose LOD{got}")));
        }
        levels = r.lod_levels(0);
        let (verts, tris, err) = levels[l];
        let mut v = variant(&format!("LOD{l}"), r.image(), tris as u64, &times);
        v.figures = format!(
            "{} tris · {} verts · error {:.2} % · draw {:.1} ms",
            thousands(tris as u64),
            thousands(verts as u64),
            err * 100.0,
            draw_ms(&times)
        );
        vs.push(v);
    }
    // The crowd: columns receding from a low camera, thresholds at the quartiles of the
    // projected sizes, so every LOD appears.
    let (cols, rows_n, dx, dz) = (6, 8, 1.0f32, 2.2f32);
    let worlds: Vec<Mat4> = (0..cols * rows_n)
        .map(|i| {
            Mat4::from_translation(Vec3::new(
                ((i % cols) as f32 - (cols as f32 - 1.0) / 2.0) * dx,
                0.0,
                -((i / cols) as f32) * dz,
            ))
        })
        .collect();
    let cview = View {
        eye: Vec3::new(0.0, 2.6, 7.0),
        target: Vec3::new(0.0, 0.4, -(rows_n as f32) * dz * 0.55),
        fov_y: 35f32.to_radians(),
        near: 0.1,
        far: 100.0,
    };
    let mut cf = frame_constants(&cview, aspect);
    cf.proj_scale = proj_scale(cview.fov_y, h);
    let (centre, radius) = crate::passes::character::animated_bounds(&model);
    let mut px: Vec<f32> = worlds
        .iter()
        .map(|m| radius * cf.proj_scale / (m.transform_point3(centre) - cview.eye).length().max(1e-3))
        .collect();
    px.sort_by(|a, b| b.total_cmp(a));
    let n = px.len();
    let q = |k: usize| (px[k * n / 4 - 1] + px[k * n / 4]) * 0.5;
    let thresholds = [q(1), q(2), q(3)];
    let opts =
        CullOptions { frustum: false, lod: true, lod_px: Some(thresholds), hysteresis: 0.0, ..Default::default() };
    let mut r = Renderer::with_characters(ctx, &[(&model, n as u32)], w, h, opts)?;
    let mut crowd: Vec<InstanceGpu> =
        worlds.iter().enumerate().map(|(i, m)| InstanceGpu::new(*m, c, (t + 0.13 * i as f32) % 1.0, WHITE)).collect();
    r.frame(&cf, &crowd, true)?;
    let mut hist = [0u32; 4];
    for v in r.read_visible()? {
        crowd[v.instance as usize].tint = LOD_TINTS[v.lod.min(3) as usize];
        hist[v.lod.min(3) as usize] += 1;
    }
    let times = r.frame(&cf, &crowd, true)?;
    let total_tris: u64 = (0..4).map(|l| hist[l] as u64 * levels[l].1 as u64).sum();
    let mut cv = variant("crowd, tinted by LOD", r.image(), total_tris, &times);
    cv.figures =
        format!("LOD0..3: {} / {} / {} / {} · draw {:.1} ms", hist[0], hist[1], hist[2], hist[3], draw_ms(&times));
    eprintln!("  crowd: {} (thresholds {:.0}/{:.0}/{:.0} px)", cv.figures, thresholds[0], thresholds[1], thresholds[2]);
    let (d, _, _) = diff_cell(&vs[0], &vs[3]);
    let caption = format!(
        "The built-in humanoid at each level of detail (meshoptimizer simplification, forced through the \
         cull pass's thresholds), each labelled with its triangle and vertex counts and the simplifier's \
         error relative to the mesh extent: {}. Look at the silhouette (hands, feet, head) and the facets \
         in the shading. The last cell is a crowd of {n} walking instances, with LOD chosen on the GPU by \
         projected size (thresholds {:.0} / {:.0} / {:.0} px, the quartiles of this view's sizes), each \
         tinted by the LOD it got: red LOD0, yellow LOD1, green LOD2, blue LOD3; the colours should band by \
         distance.",
        levels
            .iter()
            .enumerate()
            .map(|(l, x)| format!("LOD{l} {} tris", thousands(x.1 as u64)))
            .collect::<Vec<_>>()
            .join(", "),
        thresholds[0],
        thresholds[1],
        thresholds[2]
    );
    let rows = vec![vs.iter().map(cell).chain([cell(&cv)]).collect()];
    vs.push(cv);
    Ok(finish("lod", "level of detail", rows, Some(d), caption, vs))
}

/// One solved chain for the drawing: joint positions (shoulder, elbow, wrist...) in model space.
struct Solved {
    label: String,
    points: Vec<Vec3>,
    degrees: Vec<f32>,
    error: f32,
}

/// 6. CCD vs two-bone vs FABRIK on the same target, drawn as 2-D line drawings.
pub fn ccd(_ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let model = crate::asset::builtin::build_humanoid();
    let skel = &model.skeleton;
    let find = |n: &str| skel.find(n).ok_or_else(|| usage(format!("builtin:humanoid: no {n}")));
    let joints = [find("shoulder.L")?, find("upper_arm.L")?, find("forearm.L")?];
    let hand = find("hand.L")?;
    let rest = crate::jobs::cpu_pose(&model, None, 0.0, Mat4::IDENTITY);
    let root = rest.model[skel.nodes[joints[0] as usize].parent.unwrap_or(0) as usize];
    let local: Vec<Transform> = joints.iter().map(|&j| rest.local[j as usize]).collect();
    let end_offset = rest.local[hand as usize].translation;
    let before: Vec<Quat> = local.iter().map(|l| l.rotation).collect();
    let pos = |m: &Mat4| m.w_axis.truncate();
    let upper = pos(&rest.model[joints[1] as usize]);
    let reach = (pos(&rest.model[joints[2] as usize]) - upper).length() + end_offset.length();
    let side = upper.x.signum();
    let dir = Vec3::new(side * 40f32.to_radians().cos(), 40f32.to_radians().sin(), 0.0);
    let target = upper + dir * 0.75 * reach;
    let chain_points = |rot: &[Quat]| {
        let mut m = vec![Mat4::IDENTITY; 3];
        chain_to_model(root, &local, rot, &mut m);
        let mut p: Vec<Vec3> = vec![pos(&root)];
        p.extend(m.iter().map(pos));
        p.push(m[2].transform_point3(end_offset));
        p
    };
    let err_of = |p: &[Vec3]| (p[p.len() - 1] - target).length();
    let mut solved = Vec::new();
    let iters = 10;
    {
        let mut rot = vec![Quat::IDENTITY; 3];
        let mut m = vec![Mat4::IDENTITY; 3];
        let limits = [JointLimit::Free; 3];
        let stiff = [1.0; 3];
        let rep = CcdJob {
            root,
            local: &local,
            limits: &limits,
            limit_frames: None,
            stiffness: &stiff,
            target,
            end_offset,
            aim_axis: None,
            max_iterations: iters,
            tolerance: 1e-4,
            rotations: &mut rot,
            model: &mut m,
        }
        .run()
        .map_err(|e| usage(format!("ccd: {e}")))?;
        let p = chain_points(&rot);
        solved.push(Solved {
            label: format!("CCD ({} it)", rep.iterations),
            error: err_of(&p),
            points: p,
            degrees: rotation_distribution(&before, &rot).iter().map(|r| r.to_degrees()).collect(),
        });
    }
    {
        let (s, mid, end) = (rest.model[joints[1] as usize], rest.model[joints[2] as usize], rest.model[hand as usize]);
        let c = TwoBoneJob::new(s, mid, end, target, Vec3::new(0.0, -1.0, 0.0))
            .run()
            .map_err(|e| usage(format!("two-bone: {e}")))?;
        let rot = vec![before[0], (before[1] * c.start).normalize(), (before[2] * c.mid).normalize()];
        let p = chain_points(&rot);
        solved.push(Solved {
            label: "two-bone (analytic)".into(),
            error: err_of(&p),
            points: p,
            degrees: rotation_distribution(&before, &rot).iter().map(|r| r.to_degrees()).collect(),
        });
    }
    {
        let mut rot = vec![Quat::IDENTITY; 3];
        let mut m = vec![Mat4::IDENTITY; 3];
        let mut positions = vec![Vec3::ZERO; 4];
        let rep = FabrikJob {
            root,
            local: &local,
            target,
            end_offset,
            max_iterations: iters,
            tolerance: 1e-4,
            rotations: &mut rot,
            model: &mut m,
            positions: &mut positions,
        }
        .run()
        .map_err(|e| usage(format!("fabrik: {e}")))?;
        let p = chain_points(&rot);
        solved.push(Solved {
            label: format!("FABRIK ({} it)", rep.iterations),
            error: err_of(&p),
            points: p,
            degrees: rotation_distribution(&before, &rot).iter().map(|r| r.to_degrees()).collect(),
        });
    }
    let rest_points = chain_points(&before);
    // One mapping for every cell: the bounds of everything drawn, uniform scale, y up.
    let (mut lo, mut hi) = (target, target);
    for p in solved.iter().flat_map(|s| s.points.iter()).chain(&rest_points) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let span = (hi - lo).max(Vec3::splat(1e-3));
    let margin = 0.12;
    let scale = ((w as f32 * (1.0 - 2.0 * margin)) / span.x).min((h as f32 * (1.0 - 2.0 * margin)) / span.y);
    let mid = (lo + hi) * 0.5;
    let to_px = |p: Vec3| (w as f32 * 0.5 + (p.x - mid.x) * scale, h as f32 * 0.5 - (p.y - mid.y) * scale);
    let thick = (w.min(h) as f32 / 45.0).max(2.0);
    let colours = [[255, 170, 60], [90, 200, 255], [140, 230, 120]];
    let mut vs = Vec::new();
    for (s, col) in solved.iter().zip(colours) {
        let mut img = RgbaImage::from_pixel(w, h, Rgba([22, 26, 34, 255]));
        for win in rest_points.windows(2) {
            grid::draw_line(&mut img, to_px(win[0]), to_px(win[1]), thick * 0.4, [90, 95, 110]);
        }
        for (i, win) in s.points.windows(2).enumerate() {
            let c = if i == 0 { [150, 150, 160] } else { col };
            grid::draw_line(&mut img, to_px(win[0]), to_px(win[1]), if i == 0 { thick * 0.6 } else { thick }, c);
        }
        for p in &s.points[..s.points.len() - 1] {
            grid::draw_dot(&mut img, to_px(*p), thick * 0.9, [240, 240, 240]);
        }
        grid::draw_dot(&mut img, to_px(s.points[s.points.len() - 1]), thick * 0.6, col);
        grid::draw_cross(&mut img, to_px(target), thick * 2.0, thick * 0.45, [255, 60, 60]);
        let figures =
            format!("Δ shoulder {:.0}° · upper arm {:.0}° · forearm {:.0}°", s.degrees[0], s.degrees[1], s.degrees[2]);
        let label = format!("{}, error {:.1} mm", s.label, s.error * 1000.0);
        eprintln!("  {label}: {figures}");
        vs.push(Variant { label, image: img, triangles: None, draw_ms: None, frame_ms: None, figures });
    }
    let caption = format!(
        "The built-in humanoid's left arm (shoulder → upper arm → forearm → wrist, front view, rest pose in \
         grey) reaching the red cross, {:.0} % of the arm's reach up and out from the shoulder joint. CCD \
         ({iters} sweeps at most) and FABRIK ({iters} iterations at most) move the three joints shoulder, \
         upper arm and forearm; the analytic two-bone solver moves only the upper arm and the forearm, with \
         the elbow bent towards a pole below. Each caption lists how far each joint turned from the rest \
         pose: CCD starts every sweep at the end effector, so the forearm takes most of the turn and the \
         shoulder little; FABRIK spreads the turn more evenly along the chain; two-bone leaves the shoulder \
         alone.",
        75.0
    );
    let rows = vec![vs.iter().map(cell).collect()];
    Ok(finish("ccd", "IK: CCD vs two-bone vs FABRIK", rows, None, caption, vs))
}

/// 7. The crowd standing on a slope, IK off (feet float or sink) and on (two-bone foot
/// placement, pelvis lowered), seen low from the side; the contact error of each is measured.
pub fn ik(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    use crate::crowd::foot_ik::{foot_contact_errors, IkRig, IkSettings};
    use crate::runtime::SceneRun;
    // Steep hills (slopes of 15-35 degrees under the feet), a small group standing still.
    let terrain_toml = "[terrain]\nsize = 80.0\nresolution = 160\nheight = 3.5\nhills = 14.0\nseed = 11\n";
    let desc: crate::crowd::scene::TerrainDesc = {
        let s = crate::crowd::scene::parse(
            &format!("{terrain_toml}[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 1\n"),
            Path::new("ik experiment"),
        )
        .map_err(|e| usage(e.to_string()))?;
        s.terrain
    };
    let terrain = crate::crowd::terrain::Terrain::new(&desc);
    let (cx, cz) = (6.0f32, -4.0f32);
    let gy = terrain.height(cx, cz);
    // Eye 1.1 m above the ground under it (never inside the hill), aimed at the group's feet.
    let (ex, ez) = (cx - 3.4, cz - 4.2);
    let (eye, target) = ([ex, terrain.height(ex, ez).max(gy) + 1.1, ez], [cx, gy + 0.3, cz]);
    let text = format!(
        "resolution = [{w}, {h}]\n[camera]\nauto = false\neye = {eye:?}\ntarget = {target:?}\nfov_y_deg = 40.0\n{terrain_toml}\
         [[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 9\nplacement = \"grid\"\nspacing = 1.3\ncentre = [{cx}, {cz}]\nbehaviour = \"idle\"\n"
    );
    let scene = crate::crowd::scene::parse(&text, Path::new("ik experiment")).map_err(|e| usage(e.to_string()))?;
    let mut run = SceneRun::new(scene)?;
    run.update(1.0 / 60.0);
    run.ik_settings = Some(IkSettings { range_m: 100.0, ..Default::default() });
    run.solve_ik();
    let mesh = run.terrain.mesh();
    let consts = run.frame_constants(w, h);
    let rig = IkRig::from_model(&run.models[0]).ok_or_else(|| usage("builtin:humanoid: no IK rig"))?;
    let mut vs = Vec::new();
    for (label, on) in [("no IK", false), ("foot IK", true)] {
        let mut r = Renderer::with_characters(ctx, &run.characters(), w, h, crate::frame::CullOptions::off())?;
        r.set_terrain(&mesh.positions, &mesh.normals, &mesh.indices)?;
        let lists = run.ik_slices();
        let ik = on.then_some(lists.as_slice());
        // Without IK the instances must not point into an IK list.
        let mut inst = run.instances[0].clone();
        if !on {
            inst.iter_mut().for_each(|i| i.ik = crate::passes::types::NO_IK);
        }
        r.submit_with_ik(&consts, &[&inst], ik, true)?;
        r.wait_all()?;
        r.submit_with_ik(&consts, &[&inst], ik, true)?;
        let t = r.wait_all()?.pop().unwrap_or_default();
        // Contact error of every planted foot, with the overrides this variant used.
        let mut errs: Vec<f32> = Vec::new();
        for i in 0..run.crowds[0].len() {
            let ov = if on { run.ik_of(0, i) } else { crate::passes::types::IkInstanceGpu::NONE };
            let e = foot_contact_errors(
                &run.models[0],
                &rig,
                run.crowds[0].world(i),
                &run.crowds[0].layers(i),
                &run.terrain,
                &ov,
            );
            errs.extend(e.iter().filter(|(_, planted)| *planted).map(|(d, _)| *d));
        }
        errs.sort_by(|a, b| a.total_cmp(b));
        let med = errs.get(errs.len() / 2).copied().unwrap_or(0.0);
        let max = errs.last().copied().unwrap_or(0.0);
        let mut v = variant(label, r.image(), run.models[0].triangle_count() as u64 * 9, &t);
        v.figures = format!("planted feet: median {:.1} cm, max {:.1} cm off the ground", med * 100.0, max * 100.0);
        vs.push(v);
    }
    let (d, ch, _) = diff_cell(&vs[0], &vs[1]);
    let caption = format!(
        "Nine built-in humanoids idling on a hillside (slopes of 15-35 degrees), seen low from the side. \
         The idle clip was authored on flat ground: with IK off each foot keeps its animated height above the \
         agent's own ground point, so on a slope the downhill foot floats and the uphill one sinks. With IK on, \
         the CPU solves two-bone IK per leg onto the terrain under each foot (pelvis lowered so both reach, foot \
         turned to the slope) one frame ahead, and the GPU FK pass applies the corrections. The figures give the \
         distance of planted feet from the ground.\n\nMean absolute difference {ch:.2} over character pixels."
    );
    let rows = vec![vec![cell(&vs[0]), cell(&vs[1]), d.clone()]];
    Ok(finish("ik", "foot IK on a slope: off / on", rows, Some(d), caption, vs))
}
