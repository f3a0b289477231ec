//! Impostors on the GPU: the cull pass's impostor choice against its CPU twin
//! (passes::cull::cull_lod_cpu) along a camera move, hysteresis included; impostor instances
//! skip sample, fk and skin; and an impostor draws where the mesh it replaces would.

mod common;

use glam::{Mat4, Vec3};
use horde::anim::impostor::{ImpostorAtlas, ImpostorEntry, ImpostorLayout};
use horde::frame::{CharacterSpec, CullOptions, Renderer};
use horde::passes::cull::{cull_lod_cpu, CullResult};
use horde::passes::types::{C_IMPOSTOR, C_UPDATE, C_VISIBLE};
use horde::runtime::{set_total_instances, SceneRun};

use common::{camera, gpu_results};

/// A small atlas of one grey entry whose every texel is covered: enough for the selection
/// tests, which do not look at the image.
fn flat_atlas() -> ImpostorAtlas {
    let layout = ImpostorLayout { yaws: 4, pitches: vec![0.0], phases: 1, cell: 8 };
    let entries = vec![ImpostorEntry { name: "rest".into(), clip: None, duration: 0.0 }];
    let (width, height) = layout.extent(1);
    let n = (width * height) as usize;
    ImpostorAtlas {
        layout,
        centre: Vec3::new(0.0, 0.9, 0.0),
        radius: 1.0,
        entries,
        width,
        height,
        albedo: [128u8, 128, 128, 255].repeat(n),
        normal: [128u8, 128, 255, 0].repeat(n),
    }
}

#[test]
fn gpu_impostor_choice_equals_the_cpu_rule_along_a_camera_move() {
    let mut scene = horde::crowd::default_scene();
    set_total_instances(&mut scene, 1500);
    let run = SceneRun::new(scene).unwrap();
    let inst = &run.instances[0];
    let worlds: Vec<Mat4> = inst.iter().map(|i| Mat4::from_cols_array_2d(&i.world)).collect();
    let atlas = flat_atlas();
    let (w, h) = (320, 180);
    let ctx = common::context();
    {
        let spec = CharacterSpec { impostor: Some(&atlas), ..run.characters()[0] };
        // Small-target thresholds, so the move sees every level; impostors at or below 4 px.
        let opts = CullOptions { lod_px: Some([30.0, 15.0, 6.0]), impostor_px: Some(4.0), ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[spec], w, h, opts).unwrap();
        assert_eq!(r.impostor_px(0), 4.0);
        let mut prev = vec![u32::MAX; inst.len()];
        let mut seen = [0usize; 6];
        let mut flips = 0;
        let mut last: Vec<CullResult> = Vec::new();
        for step in 0..24 {
            // Forward then back, so instances cross the impostor boundary both ways.
            let s = if step < 14 { step } else { 27 - step } as f32;
            let eye = Vec3::new(-40.0 + s * 1.5, 8.0, -60.0 + s * 1.5);
            let f = camera(eye, eye + Vec3::new(0.6, -0.15, 1.0), w, h);
            // Drawn, so the impostor pass runs under validation too.
            let t = r.frame(&f, inst, true).unwrap();
            let consts = r.batch_constants(0, &f, inst.len() as u32);
            assert_eq!(consts.impostor_px, 4.0);
            let cpu = cull_lod_cpu(&consts, &worlds, &mut prev);
            let gpu = gpu_results(&r, inst.len());
            let differ: Vec<usize> = (0..inst.len()).filter(|&i| cpu[i] != gpu[i]).collect();
            assert!(
                differ.is_empty(),
                "step {step}: {} instances differ, e.g. {} cpu {:?} gpu {:?}",
                differ.len(),
                differ[0],
                cpu[differ[0]],
                gpu[differ[0]]
            );
            let c = &t.counters[0];
            let impostors = cpu.iter().filter(|c| **c == CullResult::Impostor).count();
            assert_eq!(c[C_IMPOSTOR] as usize, impostors);
            // Impostors are not visible meshes and are never resampled.
            assert_eq!(c[C_VISIBLE] as usize, cpu.iter().filter(|c| matches!(c, CullResult::Visible(_))).count());
            assert!(c[C_UPDATE] <= c[C_VISIBLE]);
            for (i, c) in cpu.iter().enumerate() {
                match c {
                    CullResult::Culled => seen[5] += 1,
                    CullResult::Visible(l) => seen[*l as usize] += 1,
                    CullResult::Impostor => seen[4] += 1,
                }
                if let Some(p) = last.get(i) {
                    flips += (*p == CullResult::Impostor) as usize ^ (*c == CullResult::Impostor) as usize;
                }
            }
            last = cpu;
        }
        eprintln!(
            "decisions seen: LOD0..3 {:?}, impostor {}, culled {}; impostor switches {flips}",
            &seen[..4],
            seen[4],
            seen[5]
        );
        // The move must have made impostors, meshes, and switches between them.
        assert!(seen[4] > 100 && seen[3] > 100 && seen[5] > 0 && flips > 20, "{seen:?}, {flips} switches");
    }
    common::finish(ctx);
}

/// Pixels of `img` that differ from its top-left pixel (the clear colour).
fn coverage(img: &image::RgbaImage) -> Vec<bool> {
    let bg = *img.get_pixel(0, 0);
    img.pixels().map(|p| *p != bg).collect()
}

#[test]
fn impostor_covers_what_its_mesh_covers_at_the_switch_size() {
    use horde::passes::types::InstanceGpu;
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let atlas = horde::bake::impostor::cached(&model, &Default::default()).unwrap();
    let walk = model.find_clip("walk").unwrap() as u32;
    let duration = model.clips[walk as usize].duration;
    let (w, h) = (256, 256);
    let ctx = common::context();
    {
        // The switch size the renderer derives for this character.
        let probe = CharacterSpec { impostor: Some(&atlas), ..(&model, 1).into() };
        let r = Renderer::with_characters(&ctx, &[probe], w, h, CullOptions::default()).unwrap();
        let switch_px = r.impostor_px(0);
        // The mesh LOD an instance has just before it switches (above the hysteresis band).
        let t = CullOptions::default().thresholds(std::array::from_fn(|l| r.lod_levels(0)[l + 1].2));
        let before = (0..3).find(|&l| switch_px * 1.11 > t[l]).unwrap_or(3);
        drop(r);
        assert!(switch_px > 4.0, "switch size {switch_px} px");
        let eye = Vec3::new(0.0, 3.0, 0.0);
        let f0 = camera(eye, Vec3::new(0.0, 0.9, -10.0), w, h);
        let lod_r = horde::passes::character::lod_radius(&model);
        let d = lod_r * f0.proj_scale / switch_px;
        let target = eye + (Vec3::new(0.0, 0.9, -10.0) - eye).normalize() * d;
        let f = camera(eye, target, w, h);
        let iou = |a: &[bool], b: &[bool]| {
            let both = a.iter().zip(b).filter(|(x, y)| **x && **y).count() as f64;
            both / a.iter().zip(b).filter(|(x, y)| **x || **y).count().max(1) as f64
        };
        let area = |a: &[bool]| a.iter().filter(|x| **x).count() as f64;
        let (mut sum_imp, mut sum_lod3, mut worst_imp, mut worst_area) = (0.0, 0.0, 1.0f64, 0.0f64);
        let cases = 12;
        for k in 0..cases {
            let yaw = k as f32 * 0.83;
            let world = Mat4::from_translation(target - atlas.centre) * Mat4::from_rotation_y(yaw);
            let inst = [InstanceGpu::new(world, walk, duration * k as f32 / cases as f32, [1.0; 4])];
            // lod: the mesh LOD forced, or None for the impostor.
            let shot = |lod: Option<usize>| {
                let spec = CharacterSpec { impostor: Some(&atlas), ..(&model, 1).into() };
                let l = lod.unwrap_or(3);
                let lod_px: [f32; 3] = std::array::from_fn(|i| if i < l { f32::MAX } else { -1.0 });
                let opts = CullOptions {
                    frustum: false,
                    lod_px: Some(lod_px),
                    impostors: lod.is_none(),
                    impostor_px: Some(f32::MAX),
                    hysteresis: 0.0,
                    ..Default::default()
                };
                let mut r = Renderer::with_characters(&ctx, &[spec], w, h, opts).unwrap();
                r.frame(&f, &inst, true).unwrap();
                let t = r.frame(&f, &inst, true).unwrap();
                assert_eq!(t.counters[0][C_IMPOSTOR], lod.is_none() as u32);
                coverage(&r.image())
            };
            let (lod0, mesh, imp) = (shot(Some(0)), shot(Some(before)), shot(None));
            let (a0, a3, ai) = (area(&lod0), area(&mesh), area(&imp));
            let (i_imp, i_lod3) = (iou(&lod0, &imp), iou(&lod0, &mesh));
            eprintln!(
                "yaw {yaw:.2}, phase {k}/{cases}: LOD0 {a0} px, LOD{before} {a3} px, impostor {ai} px; IoU with LOD0: impostor {i_imp:.3}, LOD{before} {i_lod3:.3}"
            );
            assert!(a0 > 50.0, "the mesh covers only {a0} px");
            sum_imp += i_imp;
            sum_lod3 += i_lod3;
            worst_imp = worst_imp.min(i_imp);
            worst_area = worst_area.max((ai / a0 - 1.0).abs());
        }
        let (mean_imp, mean_lod3) = (sum_imp / cases as f64, sum_lod3 / cases as f64);
        eprintln!(
            "switch at {switch_px:.1} px: mean IoU with LOD0 {mean_imp:.3} (impostor) vs {mean_lod3:.3} (LOD{before}); worst impostor IoU {worst_imp:.3}, worst area difference {:.1} %",
            worst_area * 100.0
        );
        // At the switch a silhouette is ~45 px tall, ~250 px in area and ~120 px round, so a
        // one-pixel disagreement all round its edge gives an IoU of about 0.6, and half a pixel
        // on average about 0.8: the impostor must agree with the full mesh to within half a
        // pixel on average and one pixel in the worst case. (The LOD2 mesh it replaces agrees
        // to 0.96; the impostor's 0.83 is view and phase quantisation: with the view and phase
        // exactly on baked ones it is 0.88 to 0.96 (README, impostors).)
        assert!(mean_imp >= 0.8, "mean IoU {mean_imp:.3} (LOD{before}: {mean_lod3:.3})");
        assert!(worst_imp >= 0.7, "worst IoU {worst_imp:.3}");
    }
    common::finish(ctx);
}

/// The 8-bit sRGB label of a cell: red the yaw, green the phase frame, blue the entry and the
/// pitch row.
fn label(j: u32, frame: u32, entry: u32, p: usize) -> [u8; 3] {
    [10 + 20 * j as u8, 10 + 15 * frame as u8, 10 + 100 * entry as u8 + 30 * p as u8]
}

fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    255.0 * if x <= 0.003_130_8 { x * 12.92 } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

#[test]
fn gpu_view_and_phase_choice_equal_the_oracle() {
    use horde::anim::impostor::{oct8_encode, phase_frame, view_blend};
    use horde::passes::types::InstanceGpu;
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let walk = model.find_clip("walk").unwrap() as u32;
    let duration = model.clips[walk as usize].duration;
    // Every cell one flat colour that names it, normals straight up.
    let layout = ImpostorLayout { yaws: 12, pitches: vec![5.0, 28.0, 45.0], phases: 16, cell: 8 };
    let entries = vec![
        ImpostorEntry { name: "walk".into(), clip: Some(walk), duration },
        ImpostorEntry { name: "rest".into(), clip: None, duration: 0.0 },
    ];
    let (width, height) = layout.extent(entries.len());
    let mut albedo = vec![0u8; (width * height * 4) as usize];
    let n = oct8_encode(Vec3::Y);
    let normal = [n[0], n[1], 128, 0].repeat((width * height) as usize);
    for (e, entry) in entries.iter().enumerate() {
        let frames = if entry.clip.is_some() { layout.phases } else { 1 };
        for k in 0..frames {
            for p in 0..layout.pitches.len() {
                for j in 0..layout.yaws {
                    let (x0, y0) = layout.cell_origin(e as u32, k, p, j);
                    let c = label(j, k, e as u32, p);
                    for y in y0..y0 + layout.cell {
                        for x in x0..x0 + layout.cell {
                            let o = ((y * width + x) * 4) as usize;
                            albedo[o..o + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
                        }
                    }
                }
            }
        }
    }
    let atlas = ImpostorAtlas {
        layout: layout.clone(),
        centre: Vec3::new(0.0, 0.9, 0.0),
        radius: 1.0,
        entries,
        width,
        height,
        albedo,
        normal,
    };
    let (w, h) = (64, 64);
    let ctx = common::context();
    {
        let spec = CharacterSpec { impostor: Some(&atlas), ..(&model, 1).into() };
        let opts = CullOptions {
            frustum: false,
            lod_px: Some([f32::MAX; 3]),
            impostor_px: Some(f32::MAX),
            ..Default::default()
        };
        let mut r = Renderer::with_characters(&ctx, &[spec], w, h, opts).unwrap();
        let mut checked = 0;
        for (case, (yaw, pitch_deg, phase)) in [
            (0.0f32, 3.0f32, 0.3f32),
            (0.4, 10.0, 2.3),
            (1.3, 24.0, 5.6),
            (2.61, 33.0, 8.2),
            (3.3, 50.0, 11.4),
            (4.0, 15.0, 13.7),
            (5.2, 40.0, 15.2),
            (6.1, 0.0, 7.9),
        ]
        .into_iter()
        .enumerate()
        {
            // The camera 6 m from the bounds' centre at this pitch, looking at it.
            let c = atlas.centre;
            let eye = c + 6.0 * Vec3::new(0.0, pitch_deg.to_radians().sin(), pitch_deg.to_radians().cos());
            let mut f = camera(eye, c, w, h);
            // No direct light, an ambient that makes the sky hemisphere 1: the pixel is the albedo.
            f.light_color = [0.0; 4];
            f.ambient = [1.0 / 1.1, 1.0 / 1.1, 1.0 / 1.2, 0.0];
            let world = Mat4::from_rotation_y(yaw);
            let t = duration * phase / layout.phases as f32;
            let inst = [InstanceGpu::new(world, walk, t, [1.0; 4])];
            r.frame(&f, &inst, true).unwrap();
            let img = r.image();
            // The oracle: the camera's direction in model space, its views and phase frame.
            let dm = world.inverse().transform_vector3((eye - c).normalize());
            let vb = view_blend(&layout, dm);
            let k = phase_frame(layout.phases, duration, t);
            let (ca, cb) = (label(vb.yaw_a, k, 0, vb.pitch), label(vb.yaw_b, k, 0, vb.pitch));
            let lin = |v: u8| horde::asset::srgb_to_linear(Vec3::splat(v as f32 / 255.0)).x;
            let want: Vec<f32> = (0..3).map(|i| srgb_encode(lin(ca[i]) * (1.0 - vb.w) + lin(cb[i]) * vb.w)).collect();
            let got = img.get_pixel(w / 2, h / 2);
            let what = format!(
                "case {case}: yaw {yaw}, pitch {pitch_deg}, frame {k}, oracle {vb:?}: want {want:?}, got {got:?}"
            );
            // 8-bit rounding of the texels, the blend and the target: within 2 of 255.
            for i in 0..3 {
                assert!((got[i] as f32 - want[i]).abs() <= 2.0, "{what}");
            }
            checked += (vb.w > 0.05 && vb.w < 0.95) as u32;
        }
        // Most cases sit between two views, so the blend weight is checked too.
        assert!(checked >= 5, "only {checked} cases blend two views");
    }
    common::finish(ctx);
}
