//! `horde compare impostor` (issue 14, section 1): the far field as LOD3 meshes against
//! animated impostors. Row 1: a receding crowd, every instance forced to LOD3, then every
//! instance an impostor, and the difference. Row 2: one instance at the switch size (where the
//! cull pass changes a LOD3 mesh for an impostor), cropped and enlarged: mesh, impostor,
//! difference. The transition is a size threshold with hysteresis, no cross-fade: this row is
//! what a viewer would see change at the switch.

use super::experiments::{cell, diff_cell, finish, load};
use super::grid::Cell;
use super::{Experiment, Variant};
use crate::anim::impostor::ImpostorAtlas;
use crate::asset::Model;
use crate::error::{usage, Result};
use crate::frame::{proj_scale, CharacterSpec, CullOptions, FrameTimes, Renderer};
use crate::gpu::Context;
use crate::jobs::render::{frame_constants, View};
use crate::passes::types::{FrameGpu, InstanceGpu};
use glam::{Mat4, Vec3};
use image::RgbaImage;
use std::sync::Arc;

const WHITE: [f32; 4] = [1.0; 4];

/// How every instance of a shot is drawn.
#[derive(Clone, Copy, PartialEq)]
enum Far {
    Lod(usize),
    Impostor,
}

/// Render `inst` with every instance at LOD0, at LOD3 or as an impostor.
fn shoot_far(
    ctx: &Arc<Context>,
    model: &Model,
    atlas: &ImpostorAtlas,
    (w, h): (u32, u32),
    f: &FrameGpu,
    inst: &[InstanceGpu],
    how: Far,
) -> Result<(RgbaImage, FrameTimes)> {
    let impostors = how == Far::Impostor;
    let spec = CharacterSpec {
        model,
        instances: inst.len() as u32,
        skinning: crate::passes::dqs::Skinning::Lbs,
        explicit: None,
        impostor: Some(atlas),
    };
    let opts = CullOptions {
        frustum: false,
        lod: true,
        // Every instance at LOD0, or LOD3, or below the impostor size.
        lod_px: Some(match how {
            Far::Lod(l) => std::array::from_fn(|i| if i < l { f32::MAX } else { -1.0 }),
            Far::Impostor => [f32::MAX; 3],
        }),
        hysteresis: 0.0,
        impostors,
        impostor_px: Some(f32::MAX),
        anim_every: [1; 4],
        ..Default::default()
    };
    let mut r = Renderer::with_characters(ctx, &[spec], w, h, opts)?;
    r.frame(f, inst, true)?;
    let t = r.frame(f, inst, true)?;
    let (lods, _, _, _) = crate::frame::lod_histogram(&t.counters[0]);
    let imp = crate::frame::impostor_count(&t.counters[0]) as usize;
    let got = [lods[0] as usize, lods[1] as usize, lods[2] as usize, lods[3] as usize, imp];
    let mut want = [0; 5];
    want[match how {
        Far::Lod(l) => l,
        Far::Impostor => 4,
    }] = inst.len();
    if got != want {
        return Err(usage(format!("impostor: wanted {want:?} (LOD0..3, impostors), the cull pass chose {got:?}")));
    }
    Ok((r.image(), t))
}

fn variant(label: &str, image: RgbaImage, t: &FrameTimes, what: String) -> Variant {
    let draw = t.pass_ms.get(4).copied().unwrap_or(0.0);
    let figures = format!("{what} · draw {draw:.1} ms");
    eprintln!("  {label}: {figures}");
    Variant { label: label.into(), image, triangles: None, draw_ms: Some(draw), frame_ms: None, figures }
}

/// The `side` x `side` square of `img` centred on `c` (pixels), enlarged `k` times (nearest).
fn crop(img: &RgbaImage, c: (f32, f32), side: u32, k: u32) -> RgbaImage {
    let (x0, y0) = ((c.0 - side as f32 / 2.0).round() as i64, (c.1 - side as f32 / 2.0).round() as i64);
    RgbaImage::from_fn(side * k, side * k, |x, y| {
        let (sx, sy) = (x0 + (x / k) as i64, y0 + (y / k) as i64);
        if sx < 0 || sy < 0 || sx >= img.width() as i64 || sy >= img.height() as i64 {
            image::Rgba([0, 0, 0, 255])
        } else {
            *img.get_pixel(sx as u32, sy as u32)
        }
    })
}

pub fn impostor(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let model = load("builtin:humanoid")?;
    let t0 = std::time::Instant::now();
    let atlas = crate::bake::impostor::cached(&model, &crate::bake::impostor::ImpostorOptions::default())?;
    eprintln!("  atlas: {:.1} MiB, loaded in {:.2} s", atlas.bytes() as f64 / 1048576.0, t0.elapsed().as_secs_f64());
    let walk = model.find_clip("walk").ok_or_else(|| usage(format!("{}: no clip 'walk'", model.source)))? as u32;
    let duration = model.clips[walk as usize].duration;
    let aspect = w as f32 / h as f32;
    let lod_r = crate::passes::character::lod_radius(&model);
    let switch_px = crate::frame::impostor_threshold(&atlas, lod_r);
    // Row 1: the far field: a crowd receding from the distance where an instance shrinks to
    // the switch size, seen from a camera 9 m up, facing every way, at different phases.
    let fov = 30f32.to_radians();
    let near_z = lod_r * proj_scale(fov, h) / switch_px;
    let (cols, rows_n, dx, dz) = (16usize, 16usize, 1.6f32, 2.4f32);
    let crowd: Vec<InstanceGpu> = (0..cols * rows_n)
        .map(|i| {
            let (c, r) = ((i % cols) as f32, (i / cols) as f32);
            let half = (cols as f32 - 1.0) / 2.0;
            // A jittered grid, wider with distance so it fills the view.
            let (jx, jz) = ((i as f32 * 0.618).fract() - 0.5, (i as f32 * 0.382 + 0.3).fract() - 0.5);
            let spread = dx * (1.0 + r * dz / near_z);
            let p = Vec3::new((c - half + jx) * spread, 0.0, 4.0 - near_z - (r + jz) * dz);
            let yaw = (i as f32 * 2.399).rem_euclid(std::f32::consts::TAU);
            let world = Mat4::from_translation(p) * Mat4::from_rotation_y(yaw);
            InstanceGpu::new(world, walk, (i as f32 * 0.137 * duration).rem_euclid(duration), WHITE)
        })
        .collect();
    let view = View {
        eye: Vec3::new(0.0, 9.0, 4.0),
        target: Vec3::new(0.0, 0.5, -near_z - 0.5 * rows_n as f32 * dz),
        fov_y: fov,
        near: 0.1,
        far: 500.0,
    };
    let mut f = frame_constants(&view, aspect);
    f.proj_scale = proj_scale(view.fov_y, h);
    let (full, t0) = shoot_far(ctx, &model, &atlas, (w, h), &f, &crowd, Far::Lod(0))?;
    let (mesh, tm) = shoot_far(ctx, &model, &atlas, (w, h), &f, &crowd, Far::Lod(3))?;
    let (imp, ti) = shoot_far(ctx, &model, &atlas, (w, h), &f, &crowd, Far::Impostor)?;
    let n = crowd.len();
    let lods = crate::passes::character::build_lods(&model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
    let (lod0_tris, lod3_tris) = (lods.levels[0].triangles as usize, lods.levels[3].triangles as usize);
    let v0 = variant("LOD0 meshes (reference)", full, &t0, format!("{n} × {lod0_tris} tris"));
    let vm = variant("LOD3 meshes", mesh, &tm, format!("{n} × {lod3_tris} tris"));
    let vi = variant("impostors", imp, &ti, format!("{n} quads"));
    let (d1, far_ch, far_bg) = diff_cell(&vm, &vi);
    let (d_lod3, lod3_ch, _) = diff_cell(&v0, &vm);
    let (d_imp, imp_ch, _) = diff_cell(&v0, &vi);
    // Row 2: one instance at the switch size of the default derivation (frame::impostor_threshold).
    let one_view = View {
        eye: Vec3::new(0.0, 1.6, 0.0),
        target: Vec3::new(0.0, 0.9, -10.0),
        fov_y: 30f32.to_radians(),
        near: 0.1,
        far: 500.0,
    };
    let mut f1 = frame_constants(&one_view, aspect);
    f1.proj_scale = proj_scale(one_view.fov_y, h);
    let centre_m = atlas.centre;
    let dist = lod_r * f1.proj_scale / switch_px;
    let dir = (one_view.target - one_view.eye).normalize();
    let at = one_view.eye + dir * dist - centre_m;
    let one = [InstanceGpu::new(
        Mat4::from_translation(Vec3::new(at.x, 0.0, at.z)) * Mat4::from_rotation_y(0.6),
        walk,
        0.3 * duration,
        WHITE,
    )];
    // The mesh the instance had just before the switch (above the hysteresis band).
    let t = CullOptions::default().thresholds([lods.levels[1].error, lods.levels[2].error, lods.levels[3].error]);
    let before = (0..3).find(|&l| switch_px * 1.11 > t[l]).unwrap_or(3);
    let (m1, tm1) = shoot_far(ctx, &model, &atlas, (w, h), &f1, &one, Far::Lod(before))?;
    let (i1, ti1) = shoot_far(ctx, &model, &atlas, (w, h), &f1, &one, Far::Impostor)?;
    // Crop around the instance's projected centre: 3 radii, enlarged to about the cell height.
    let cw = Mat4::from_cols_array_2d(&one[0].world).transform_point3(centre_m);
    let clip = Mat4::from_cols_array_2d(&f1.view_proj) * cw.extend(1.0);
    let c = ((clip.x / clip.w * 0.5 + 0.5) * w as f32, (0.5 - clip.y / clip.w * 0.5) * h as f32);
    let side = ((switch_px * 3.0).ceil() as u32).max(8);
    let k = (h / side).max(1);
    let vm1 = variant(
        &format!("LOD{before} mesh at {switch_px:.1} px"),
        crop(&m1, c, side, k),
        &tm1,
        format!("{side}×{side} px crop, ×{k}"),
    );
    let vi1 = variant("impostor at the switch", crop(&i1, c, side, k), &ti1, format!("{side}×{side} px crop, ×{k}"));
    let (d2, one_ch, _) = diff_cell(&vm1, &vi1);
    eprintln!(
        "  far crowd: mean |Δ| LOD3 vs impostors {far_ch:.2} on characters ({far_bg:.2} background); against LOD0: LOD3 {lod3_ch:.2}, impostors {imp_ch:.2}; at the switch: {one_ch:.2}"
    );
    let rows = vec![
        vec![cell(&v0), cell(&vm), cell(&vi)],
        vec![
            Cell { figures: format!("mean |Δ| {far_ch:.2} on characters"), ..d1.clone() },
            Cell { figures: format!("mean |Δ| {lod3_ch:.2} on characters"), ..d_lod3 },
            Cell { figures: format!("mean |Δ| {imp_ch:.2} on characters"), ..d_imp },
        ],
        vec![cell(&vm1), cell(&vi1), Cell { figures: format!("mean |Δ| {one_ch:.2} on the character"), ..d2 }],
    ];
    let l = &atlas.layout;
    let caption = format!(
        "Top: {n} walking built-in humanoids receding from {:.0} to {:.0} m (from the switch size \
         outwards), every one drawn as its full mesh \
         (LOD0, {lod0_tris} triangles, the reference), as its LOD3 mesh ({lod3_tris} triangles), and as an \
         animated impostor (one quad: the nearest of {} pitch rows, the two yaw views of {} around the \
         camera's direction blended, the nearest of {} phase frames of its clip; lit from the baked \
         model-space normals). Middle: |LOD3 − impostor| × 4 (mean over character pixels {far_ch:.2} of \
         255), and each against the reference: LOD3 {lod3_ch:.2}, impostors {imp_ch:.2}. At these sizes \
         (the switch size and below) most character pixels are edge pixels, where a one-pixel shift of a \
         silhouette is a full difference, so even LOD3 differs from LOD0 this much. Bottom: \
         one instance at the switch size ({switch_px:.1} px projected radius, derived so that the atlas's \
         {} px cells are never magnified), as the LOD{before} mesh it has just before the switch and as \
         its impostor, cropped and enlarged ×{k}: what changes when the cull pass swaps the mesh for \
         the impostor (a size threshold with 10 % hysteresis, no cross-fade); mean \
         difference {one_ch:.2}. Look for silhouettes that thicken or thin, legs out of phase, and \
         shading that changes tone.",
        near_z,
        near_z + rows_n as f32 * dz,
        l.pitches.len(),
        l.yaws,
        l.phases,
        l.cell
    );
    Ok(finish("impostor", "LOD3 meshes vs animated impostors", rows, Some(d1), caption, vec![v0, vm, vi, vm1, vi1]))
}
