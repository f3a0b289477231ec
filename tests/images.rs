//! Rendered images against reference PNGs made by horde (tests/reference/), and a check that
//! every character is where the camera says it should be.
//!
//! Tolerance: at most 0.5 % of pixels may differ by more than 24 (of 255) in any channel, and
//! the mean absolute difference must stay below 1.5. lavapipe renders the same image bit for
//! bit on the same build; the margin is for other rasterisers (edge coverage rules, texture
//! filtering precision), while a misplaced limb, a wrong texture or wrong lighting changes
//! several percent of the character's pixels. On failure the test writes the rendered image and
//! a difference image (red where pixels differ) to target/image-failures/. Set HORDE_BLESS=1 to
//! rewrite the references after a deliberate change, then look at them.

mod common;

use glam::{Mat4, Vec3, Vec4};
use horde::frame::Renderer;
use horde::jobs::render::{frame_constants, grid_scene};
use horde::passes::draw::CLEAR;
use image::RgbaImage;
use std::path::PathBuf;

const MAX_BAD_FRACTION: f64 = 0.005;
const BAD_DELTA: u8 = 24;
const MAX_MEAN_DIFF: f64 = 1.5;

fn render(asset: &str, clip: &str, time: f32, n: u32, w: u32, h: u32) -> (RgbaImage, Vec<Vec3>, Mat4) {
    let model = horde::runtime::load_asset(asset).expect("load");
    let clip = model.find_clip(clip);
    let aspect = w as f32 / h as f32;
    let (instances, view) = grid_scene(&model, clip, time, n, aspect);
    let consts = frame_constants(&view, aspect);
    let ctx = common::context();
    let img = {
        let mut r = Renderer::new(&ctx, &model, n, w, h).expect("renderer");
        r.frame(&consts, &instances, true).expect("frame");
        r.image()
    };
    common::finish(ctx);
    let (lo, hi) = horde::jobs::posed_bounds(&model, clip, time);
    let centres =
        instances.iter().map(|i| Mat4::from_cols_array_2d(&i.world).transform_point3((lo + hi) * 0.5)).collect();
    (img, centres, Mat4::from_cols_array_2d(&consts.view_proj))
}

fn srgb_clear() -> [u8; 3] {
    let enc = |c: f32| {
        let s = if c <= 0.0031308 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0).round() as u8
    };
    [enc(CLEAR[0]), enc(CLEAR[1]), enc(CLEAR[2])]
}

/// Every instance's posed centre projects onto character pixels (not background).
fn assert_characters_where_expected(img: &RgbaImage, centres: &[Vec3], view_proj: Mat4) {
    let bg = srgb_clear();
    let (w, h) = (img.width() as f32, img.height() as f32);
    for (i, c) in centres.iter().enumerate() {
        let p = view_proj * Vec4::new(c.x, c.y, c.z, 1.0);
        let (x, y) = (((p.x / p.w) * 0.5 + 0.5) * w, (0.5 - (p.y / p.w) * 0.5) * h);
        assert!(x >= 0.0 && x < w && y >= 0.0 && y < h, "instance {i} projects outside the image ({x}, {y})");
        // Look in a small window: the centre of the bounds may fall between the legs.
        let r = (w.min(h) * 0.01).max(2.0) as i32;
        let hit = (-r..=r).flat_map(|dy| (-r..=r).map(move |dx| (dx, dy))).any(|(dx, dy)| {
            let (px, py) =
                ((x as i32 + dx).clamp(0, w as i32 - 1) as u32, (y as i32 + dy).clamp(0, h as i32 - 1) as u32);
            let q = img.get_pixel(px, py).0;
            (0..3).any(|k| (q[k] as i32 - bg[k] as i32).abs() > 3)
        });
        assert!(hit, "no character pixels around instance {i}'s centre at ({x:.0}, {y:.0})");
    }
}

fn compare_with_reference(name: &str, img: &RgbaImage) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let reference = root.join("tests/reference").join(format!("{name}.png"));
    if std::env::var("HORDE_BLESS").is_ok_and(|v| v == "1") {
        img.save(&reference).unwrap();
        eprintln!("wrote {}", reference.display());
        return;
    }
    let want = image::open(&reference)
        .unwrap_or_else(|e| panic!("reference {}: {e} (make it with HORDE_BLESS=1)", reference.display()))
        .to_rgba8();
    assert_eq!(want.dimensions(), img.dimensions(), "{name}: size differs from the reference");
    let mut diff = RgbaImage::new(img.width(), img.height());
    let (mut bad, mut sum) = (0usize, 0u64);
    for (x, y, p) in img.enumerate_pixels() {
        let q = want.get_pixel(x, y);
        let d = (0..3).map(|k| (p[k] as i32 - q[k] as i32).unsigned_abs() as u8).max().unwrap();
        sum += d as u64;
        if d > BAD_DELTA {
            bad += 1;
        }
        let g = p[1] / 3;
        diff.put_pixel(x, y, if d > BAD_DELTA { image::Rgba([255, 0, 0, 255]) } else { image::Rgba([g, g, g, 255]) });
    }
    let total = (img.width() * img.height()) as f64;
    let (frac, mean) = (bad as f64 / total, sum as f64 / total);
    eprintln!("{name}: {:.4} % of pixels differ by more than {BAD_DELTA}, mean difference {mean:.3}", frac * 100.0);
    if frac > MAX_BAD_FRACTION || mean > MAX_MEAN_DIFF {
        let out = root.join("target/image-failures");
        std::fs::create_dir_all(&out).unwrap();
        img.save(out.join(format!("{name}.png"))).unwrap();
        diff.save(out.join(format!("{name}.diff.png"))).unwrap();
        panic!(
            "{name}: differs from {} ({:.3} % bad pixels, mean {mean:.3}); see {}",
            reference.display(),
            frac * 100.0,
            out.display()
        );
    }
}

#[test]
fn builtin_crowd_matches_reference() {
    let (img, centres, vp) = render("builtin:humanoid", "walk", 0.35, 16, 480, 270);
    assert_characters_where_expected(&img, &centres, vp);
    compare_with_reference("builtin_crowd", &img);
}

#[test]
fn gobot_normal_mapped_matches_reference() {
    let (img, centres, vp) = render(&common::asset("Gobot/Gobot.glb"), "Idle", 0.5, 1, 320, 320);
    assert_characters_where_expected(&img, &centres, vp);
    compare_with_reference("gobot", &img);
}

#[test]
fn cesium_man_crowd_matches_reference() {
    let (img, centres, vp) = render(&common::asset("CesiumMan/CesiumMan.glb"), "0", 1.0, 4, 320, 240);
    assert_characters_where_expected(&img, &centres, vp);
    compare_with_reference("cesium_man", &img);
}

#[test]
fn normal_tangent_test_matches_reference() {
    // Generated (MikkTSpace) tangents: each pair's normal-mapped hemisphere (right) must look
    // like the geometric one (left) in every row, whatever the UV rotation of its quad.
    let (img, _, _) = render(&common::asset("NormalTangentTest/NormalTangentTest.glb"), "0", 0.0, 1, 320, 320);
    compare_with_reference("normal_tangent_test", &img);
}

#[test]
fn normal_tangent_mirror_test_matches_reference() {
    // Supplied tangents, with w = -1 on the mirrored columns: honoured, so U- and V-mirrored
    // maps shade like the unmirrored ones.
    let (img, _, _) =
        render(&common::asset("NormalTangentMirrorTest/NormalTangentMirrorTest.glb"), "0", 0.0, 1, 320, 320);
    compare_with_reference("normal_tangent_mirror_test", &img);
}

#[test]
fn generated_tangents_match_the_supplied_ones() {
    // NormalTangentMirrorTest carries Blender's MikkTSpace tangents; ours, generated on the
    // same mesh and UVs, must agree in handedness everywhere and in direction within 2 deg.
    let m = horde::asset::load(&common::asset("NormalTangentMirrorTest/NormalTangentMirrorTest.glb")).unwrap();
    let p = &m.primitives[0];
    assert!(p.tangents.iter().any(|t| t.w < 0.0), "the file's mirrored tangents (w = -1) were not kept");
    let mut q = p.clone();
    horde::asset::tangents::generate(&mut q);
    assert_eq!(q.positions.len(), p.positions.len());
    for (i, (a, b)) in p.tangents.iter().zip(&q.tangents).enumerate() {
        assert_eq!(a.w, b.w, "vertex {i}: handedness {} supplied, {} generated", a.w, b.w);
        let ang = a.truncate().dot(b.truncate()).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(ang < 2.0, "vertex {i}: tangents {ang} degrees apart");
    }
}

/// Props land at their sockets: a box at `carry` and a hat at `head_top` on 2 built-ins in
/// the `carry` pose (side by side, so neither hides the other's); each prop's centre, from the oracle's socket matrix, projects onto
/// pixels of the prop's own colour (cardboard brown, felt blue-grey), not the character's.
#[test]
fn props_land_at_their_sockets() {
    let mut model = horde::runtime::load_asset("builtin:humanoid").unwrap();
    let box_bit = model.attach(&horde::asset::props::builtin_prop("box").unwrap(), "carry").unwrap();
    let hat_bit = model.attach(&horde::asset::props::builtin_prop("hat").unwrap(), "head_top").unwrap();
    let clip = model.find_clip("carry");
    let (w, h) = (480, 360);
    let aspect = w as f32 / h as f32;
    let (instances, view) = grid_scene(&model, clip, 0.5, 2, aspect);
    let consts = frame_constants(&view, aspect);
    let ctx = common::context();
    let img = {
        let mut r = Renderer::new(&ctx, &model, 2, w, h).expect("renderer");
        r.frame(&consts, &instances, true).expect("frame");
        r.image()
    };
    common::finish(ctx);
    let pose = horde::jobs::cpu_pose(&model, clip, 0.5, Mat4::IDENTITY);
    let vp = Mat4::from_cols_array_2d(&consts.view_proj);
    let colour_at = |p: Vec3| {
        let c = vp * p.extend(1.0);
        let (x, y) = (((c.x / c.w) * 0.5 + 0.5) * w as f32, (0.5 - (c.y / c.w) * 0.5) * h as f32);
        // The mean of a 5x5 window.
        let mut s = [0f32; 3];
        for dy in -2..=2 {
            for dx in -2..=2 {
                let q = img
                    .get_pixel(
                        (x as i32 + dx).clamp(0, w as i32 - 1) as u32,
                        (y as i32 + dy).clamp(0, h as i32 - 1) as u32,
                    )
                    .0;
                (0..3).for_each(|k| s[k] += q[k] as f32 / 25.0);
            }
        }
        s
    };
    for (i, inst) in instances.iter().enumerate() {
        let world = Mat4::from_cols_array_2d(&inst.world);
        let node = |bit: u32| model.props[bit as usize].node as usize;
        let box_c = colour_at(world.transform_point3(pose.model[node(box_bit)].w_axis.truncate()));
        let hat_c =
            colour_at(world.transform_point3(pose.model[node(hat_bit)].transform_point3(Vec3::new(0.0, 0.08, 0.0))));
        let brown =
            box_c[0] > box_c[1] && box_c[1] > box_c[2] && box_c[1] / box_c[0] > 0.55 && box_c[2] / box_c[0] < 0.7;
        assert!(brown, "instance {i}: the box's centre shows {box_c:?}, not cardboard");
        assert!(hat_c[2] > hat_c[0] && hat_c[0] < 120.0, "instance {i}: the hat's centre shows {hat_c:?}, not felt");
    }
}

/// Variety recolours only its region: the built-in with its shirt ratio set to turn the red
/// shirt blue; the chest's pixels turn blue, the trousers and the background do not change.
#[test]
fn variety_recolours_the_shirt_region_only() {
    let model = horde::runtime::load_asset("builtin:humanoid").unwrap();
    let clip = model.find_clip("idle");
    let (w, h) = (240, 360);
    let aspect = w as f32 / h as f32;
    let (mut instances, view) = grid_scene(&model, clip, 0.5, 1, aspect);
    let consts = frame_constants(&view, aspect);
    let reference = model.region_colours.expect("the built-in has texture regions");
    let blue = horde::crowd::variety::parse_hex("#2040c0").unwrap();
    let mut ratios = [Vec3::ONE; 4];
    ratios[1] = blue / reference[1];
    let ctx = common::context();
    let shots: Vec<RgbaImage> = [false, true]
        .iter()
        .map(|&on| {
            instances[0].tint = [1.0; 4];
            if on {
                instances[0].regions = horde::passes::types::pack_ratios(&ratios);
            }
            let mut r = Renderer::new(&ctx, &model, 1, w, h).expect("renderer");
            r.frame(&consts, &instances, true).expect("frame");
            r.image()
        })
        .collect();
    common::finish(ctx);
    let pose = horde::jobs::cpu_pose(&model, clip, 0.5, Mat4::IDENTITY);
    let vp = Mat4::from_cols_array_2d(&consts.view_proj);
    let at = |img: &RgbaImage, node: &str, up: f32| {
        let n = model.skeleton.find(node).unwrap() as usize;
        let p = pose.model[n].w_axis.truncate() + Vec3::new(0.0, up, 0.12);
        let c = vp * p.extend(1.0);
        let (x, y) = (((c.x / c.w) * 0.5 + 0.5) * w as f32, (0.5 - (c.y / c.w) * 0.5) * h as f32);
        img.get_pixel(x as u32, y as u32).0
    };
    let (off, on) = (at(&shots[0], "chest", 0.0), at(&shots[1], "chest", 0.0));
    assert!(off[0] > off[2] + 40, "the shirt starts red: {off:?}");
    assert!(on[2] > on[0] + 40, "and turns blue: {on:?}");
    let (l0, l1) = (at(&shots[0], "shin.L", 0.0), at(&shots[1], "shin.L", 0.0));
    assert_eq!(l0, l1, "the trousers keep their colour");
    assert_eq!(shots[0].get_pixel(2, 2), shots[1].get_pixel(2, 2), "the background too");
}
