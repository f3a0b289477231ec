//! `horde compare`: the comparison images differ between variants where they should and agree
//! where they should, and `compare all` writes every PNG and an index.html linking them.
//! Library tests use a validated context (tests/common); the CLI test sets HORDE_VALIDATE=1.

mod common;

use horde::jobs::compare::{experiments, grid, Experiment, EXPERIMENTS};
use std::path::PathBuf;
use std::process::Command;

const CELL: u32 = 192;

fn run(f: fn(&std::sync::Arc<horde::gpu::Context>, u32, u32) -> horde::Result<Experiment>) -> Experiment {
    let ctx = common::context();
    let x = f(&ctx, CELL, CELL).expect("experiment");
    common::finish(ctx);
    x
}

fn on_character(x: &Experiment, a: usize, b: usize) -> f64 {
    let (p, q) = (&x.variants[a].image, &x.variants[b].image);
    grid::mean_abs_diff(p, q, &grid::character_mask(p, q))
}

fn on_background(x: &Experiment, a: usize, b: usize) -> (f64, usize) {
    let (p, q) = (&x.variants[a].image, &x.variants[b].image);
    let m = grid::shared_background_mask(p, q);
    (grid::mean_abs_diff(p, q, &m), m.iter().filter(|b| **b).count())
}

#[test]
fn lighting_per_vertex_and_per_pixel_differ_on_the_character_only() {
    let x = run(experiments::lighting);
    assert_eq!(x.variants.len(), 2);
    let ch = on_character(&x, 0, 1);
    let (bg, n) = on_background(&x, 0, 1);
    eprintln!("lighting: character {ch:.3}, background {bg:.3} over {n} pixels");
    assert!(ch > 1.0, "per-vertex vs per-pixel: mean difference {ch} over character pixels");
    assert!(n > 1000, "too little background to compare ({n} pixels)");
    assert_eq!(bg, 0.0, "the background must not change with the shading mode");
    assert!(x.diff.is_some(), "lighting writes a difference image");
    assert!(x.image.width() >= 3 * CELL && x.image.height() > CELL, "grid of three cells with captions");
}

#[test]
fn normal_map_on_and_off_differ_and_the_high_mesh_has_more_triangles() {
    let x = run(experiments::normal_map);
    assert_eq!(x.variants.len(), 3);
    let ch = on_character(&x, 0, 1);
    eprintln!("normal-map: off vs on {ch:.3}");
    assert!(ch > 0.5, "normal map on vs off: mean difference {ch}");
    assert_eq!(on_background(&x, 0, 1).0, 0.0);
    let tris: Vec<u64> = x.variants.iter().map(|v| v.triangles.unwrap()).collect();
    assert_eq!(tris[0], tris[1]);
    assert!(tris[2] > 100 * tris[0], "high mesh: {} vs {} triangles", tris[2], tris[0]);
    assert!(x.variants.iter().all(|v| v.draw_ms.unwrap() > 0.0), "every cell has a draw time");
}

#[test]
fn slerp_and_nlerp_nearly_agree_while_matrix_lerp_differs_more() {
    let x = run(experiments::interpolation);
    let (lerp, nlerp) = (on_character(&x, 0, 1), on_character(&x, 0, 2));
    eprintln!("interpolation: slerp vs matrix lerp {lerp:.3}, slerp vs nlerp {nlerp:.3}");
    assert!(lerp > 2.0 * nlerp.max(0.1), "matrix lerp {lerp} should differ from slerp far more than nlerp {nlerp}");
    assert!(lerp > 1.0);
    assert_eq!(on_background(&x, 0, 1).0, 0.0);
}

#[test]
fn long_and_short_arc_agree_at_the_keys_and_differ_between() {
    let x = run(experiments::long_arc);
    assert_eq!(x.variants.len(), 10, "two rows of five times");
    let (start, mid, end) = (on_character(&x, 0, 5), on_character(&x, 2, 7), on_character(&x, 4, 9));
    eprintln!("long-arc: t=0 {start:.3}, t=0.5 {mid:.3}, t=1 {end:.3}");
    assert!(start < 0.05 && end < 0.05, "the rows must agree at the keys ({start}, {end})");
    assert!(mid > 1.0, "long vs short at t = 0.5: {mid}");
}

#[test]
fn lod_levels_differ_in_triangles_and_the_crowd_uses_every_lod() {
    let x = run(experiments::lod);
    assert_eq!(x.variants.len(), 5, "four LODs and the crowd");
    let tris: Vec<u64> = x.variants[..4].iter().map(|v| v.triangles.unwrap()).collect();
    assert!(tris.windows(2).all(|w| w[1] < w[0]), "triangles must fall with the LOD: {tris:?}");
    assert!(tris[3] * 4 < tris[0], "LOD3 {} vs LOD0 {}", tris[3], tris[0]);
    assert!(on_character(&x, 0, 3) > 0.5, "LOD0 and LOD3 render differently");
    let crowd = &x.variants[4].figures;
    assert!(crowd.starts_with("LOD0..3:"), "{crowd}");
    let counts: Vec<u32> =
        crowd["LOD0..3:".len()..].split('·').next().unwrap().split('/').map(|s| s.trim().parse().unwrap()).collect();
    assert!(counts.iter().all(|&c| c > 0), "every LOD should appear in the crowd: {counts:?}");
}

#[test]
fn ccd_draws_three_solvers_and_reports_joint_rotations() {
    let ctx = common::context();
    let x = experiments::ccd(&ctx, CELL, CELL).expect("ccd");
    common::finish(ctx);
    assert_eq!(x.variants.len(), 3);
    for v in &x.variants {
        assert!(v.figures.contains("shoulder") && v.figures.contains("forearm"), "{}", v.figures);
        let red = v.image.pixels().filter(|p| p.0[0] > 200 && p.0[1] < 100).count();
        assert!(red > 20, "{}: the target cross is drawn", v.label);
        let mm: f32 = v.label.split("error ").nth(1).unwrap().trim_end_matches(" mm").parse().unwrap();
        assert!(mm < 5.0, "{} misses the target by {mm} mm", v.label);
    }
    let deg = |v: &horde::jobs::compare::Variant| -> Vec<f32> {
        v.figures.split('°').filter_map(|s| s.split(' ').next_back().and_then(|n| n.parse().ok())).collect()
    };
    let (ccd, two) = (deg(&x.variants[0]), deg(&x.variants[1]));
    assert_eq!(ccd.len(), 3);
    assert!(ccd[2] > ccd[0], "CCD turns the forearm more than the shoulder: {ccd:?}");
    assert!(two[0] < 0.5, "two-bone leaves the shoulder alone: {two:?}");
}

/// The number after `key` in a caption line ("area kept 6.7 %" -> 6.7).
fn figure(text: &str, key: &str) -> f32 {
    let rest = text.split(key).nth(1).unwrap_or_else(|| panic!("no '{key}' in {text}"));
    rest.trim_start().split(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("{text}"))
}

#[test]
fn skinning_dqs_keeps_the_twisted_sections_that_lbs_and_its_bake_lose() {
    // Measured on the vertices the GPU skinned for the images (issue 10: DQS within 2 % of
    // the rest cross-section where LBS loses more than 30 %).
    let ctx = common::context();
    let x = horde::jobs::compare::skinning::skinning(&ctx, CELL, CELL).expect("skinning");
    common::finish(ctx);
    assert_eq!(x.variants.len(), 6);
    for row in x.variants.chunks(3) {
        let kept: Vec<f32> = row.iter().map(|v| figure(&v.figures, "area kept")).collect();
        assert!(kept[0] < 70.0, "{}: LBS keeps {} %", row[0].label, kept[0]);
        assert!((kept[1] - 100.0).abs() <= 2.0, "{}: DQS keeps {} %", row[1].label, kept[1]);
        assert!((kept[2] - kept[0]).abs() < 0.5, "{}: the LBS bake keeps what LBS keeps", row[2].label);
    }
}

#[test]
fn explicit_error_grows_as_the_sample_rate_falls() {
    let ctx = common::context();
    let x = horde::jobs::compare::skinning::explicit(&ctx, CELL, CELL).expect("explicit");
    common::finish(ctx);
    assert_eq!(x.variants.len(), 4);
    let mm: Vec<f32> = x.variants[1..].iter().map(|v| figure(&v.figures, "worst")).collect();
    assert!(mm[0] < 15.0 && mm[0] < mm[1] && mm[1] < mm[2], "30 / 10 / 5 samples/s: {mm:?} mm");
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("compare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn compare_all_writes_every_png_and_an_index_linking_them() {
    let out = scratch("all");
    let o = Command::new(env!("CARGO_BIN_EXE_horde"))
        .args(["compare", "all", "--size", "128x128", "--out", out.to_str().unwrap()])
        .env("HORDE_VALIDATE", "1")
        .output()
        .expect("run horde");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "compare all failed: {err}");
    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
    for e in EXPERIMENTS {
        let png = out.join(format!("{}.png", e.name));
        let img = image::open(&png).unwrap_or_else(|_| panic!("{} missing or unreadable", png.display()));
        assert!(img.width() >= 128 && img.height() > 128);
        assert!(html.contains(&format!("src=\"{}.png\"", e.name)), "index.html does not show {}", e.name);
        let diff = out.join(format!("{}-diff.png", e.name));
        if diff.exists() {
            assert!(html.contains(&format!("src=\"{}-diff.png\"", e.name)), "index.html misses {}-diff", e.name);
        }
    }
    for with_diff in ["lighting", "normal-map", "interpolation", "long-arc", "lod"] {
        assert!(out.join(format!("{with_diff}-diff.png")).is_file(), "{with_diff}-diff.png missing");
    }
    assert!(!html.contains("<script"), "plain HTML, no scripts");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn unknown_experiment_is_a_one_line_error_and_writes_nothing() {
    let out = scratch("bad");
    let o = Command::new(env!("CARGO_BIN_EXE_horde"))
        .args(["compare", "shadows", "--out", out.to_str().unwrap()])
        .output()
        .expect("run horde");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one-line error, got: {err}");
    assert!(lines[0].contains("shadows") && lines[0].contains("lighting"), "{}", lines[0]);
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn foot_ik_changes_the_legs_and_nothing_else() {
    // IK off and on differ where the legs are (knees bend, feet move onto the slope); every
    // pixel that is background in both stays identical.
    let x = run(experiments::ik);
    assert_eq!(x.variants.len(), 2);
    let ch = on_character(&x, 0, 1);
    let (bg, _) = on_background(&x, 0, 1);
    eprintln!("ik: character {ch:.3}, background {bg:.3}");
    assert!(ch > 0.3, "IK off vs on: mean difference {ch}");
    assert_eq!(bg, 0.0);
    assert!(x.variants[1].figures.contains("median 0.0 cm"), "IK on: {}", x.variants[1].figures);
}

#[test]
fn layers_mask_stops_the_skating_and_additive_scales_with_weight() {
    let x = run(horde::jobs::compare::layers::layers);
    let slide: Vec<f32> = x.variants.iter().map(|v| figure(&v.figures, "slides")).collect();
    assert!(slide[0] > 1.0, "full-body aim while moving must skate: {slide:?}");
    assert!(slide[1] < 0.1 && slide[2] < 0.1, "the masked walk keeps the planted foot: {slide:?}");
    let a = run(horde::jobs::compare::layers::additive);
    let tilt: Vec<f32> = a.variants.iter().map(|v| figure(&v.figures, "tilted")).collect();
    assert_eq!((tilt[0], tilt[1]), (0.0, 0.0), "weight 0 changes nothing");
    assert!((tilt[2] - 0.5 * tilt[3]).abs() < 0.2 && tilt[3] > 5.0, "half weight, half the bend: {tilt:?}");
    assert_eq!(a.variants[0].image, a.variants[1].image, "weight 0 renders the base exactly");
    let p = run(horde::jobs::compare::layers::props);
    assert_eq!(p.variants.len(), 3);
    assert!(p.variants.iter().all(|v| v.figures.contains("props")));
}

/// Pixels of a cell that are neither sky (the clear colour) nor ground (green-dominant grass).
fn figure_pixels(img: &image::RgbaImage) -> usize {
    let sky = grid::background_mask(img);
    let grass = |p: &image::Rgba<u8>| p.0[1] > p.0[0] && p.0[1] > p.0[2];
    img.pixels().zip(sky).filter(|&(p, s)| !s && !grass(p)).count()
}

#[test]
fn stick_figure_follows_the_skeleton_it_is_built_from() {
    use horde::asset::rig;
    let b = horde::asset::load("builtin:humanoid").unwrap();
    let map = rig::map(&b).require_humanoid(&b).unwrap();
    let s = horde::jobs::compare::sticks::stick_figure(&b, &map, 0.04);
    s.validate().unwrap();
    assert_eq!(s.primitives.len(), 3, "centre, left and right bones");
    // Posed by the run, the sticks span the skeleton's joints (the mesh is a little larger).
    let run = b.find_clip("run").unwrap();
    let (lo, hi) = horde::jobs::posed_bounds(&s, Some(run), 0.2);
    let (blo, bhi) = horde::jobs::posed_bounds(&b, Some(run), 0.2);
    assert!((hi.y - bhi.y).abs() < 0.25 && (lo.y - blo.y).abs() < 0.15, "sticks {lo} {hi}, mesh {blo} {bhi}");
    assert!((hi.z - lo.z) > 0.5 * (bhi.z - blo.z), "the legs' stride shows: sticks {lo} {hi}, mesh {blo} {bhi}");
}

#[test]
fn retarget_cells_show_each_variant_with_the_reports_metrics() {
    use horde::jobs::compare::retarget::{figures, sources, targets, VARIANTS};
    use horde::jobs::retarget::{measure_variants, rigged};
    use horde::retarget::Rigged;
    let x = run(horde::jobs::compare::retarget::retarget);
    assert_eq!(x.variants.len(), 30, "3 rows of source + 3 targets x 3 variants");
    let cell = |r: usize, c: usize| &x.variants[r * 10 + c];
    for v in &x.variants {
        // 2 % of the cell: well above what the anti-aliased horizon line alone gives.
        let n = figure_pixels(&v.image);
        assert!(n > (CELL * CELL / 50) as usize, "{}: only {n} figure pixels", v.label);
    }
    // The captions are what `horde retarget --report` computes.
    let load = horde::asset::LoadOptions::default();
    let tg: Vec<_> = targets().iter().map(|t| rigged(&t.1, None, &load).unwrap()).collect();
    for (r, (label, path, clip)) in sources().into_iter().enumerate() {
        let (m, map) = rigged(&path, None, &load).unwrap();
        let ci = clip.map_or(0, |c| m.find_clip(c).unwrap());
        let src = Rigged { model: &m, map: &map };
        assert!(cell(r, 0).label.starts_with(label) && cell(r, 0).figures.starts_with("stride "));
        for (j, (tm, tmap)) in tg.iter().enumerate() {
            let rep = measure_variants(&src, ci, &Rigged { model: tm, map: tmap });
            for (k, v) in rep.iter().enumerate() {
                assert_eq!(v.variant, VARIANTS[k]);
                let c = cell(r, 1 + 3 * j + k);
                assert_eq!(c.figures, figures(&v.metrics), "{label} onto {}: {}", targets()[j].0, c.label);
            }
        }
    }
    // Naive and adjusted differ on every target with rest orientations unlike the source's
    // (CesiumMan, Gobot; the built-in onto itself is the identity), and the cleanup moves the
    // feet of CesiumMan (by IK) and of Gobot (its feet, which hang from the hips, by their
    // own translation) on the mocap rows.
    let diff = |a: &horde::jobs::compare::Variant, b: &horde::jobs::compare::Variant| {
        grid::mean_abs_diff(&a.image, &b.image, &grid::character_mask(&a.image, &b.image))
    };
    for r in 0..3 {
        for j in [0, 2] {
            let d = diff(cell(r, 1 + 3 * j), cell(r, 2 + 3 * j));
            assert!(d > 5.0, "row {r}, {}: naive vs adjusted differ by {d}", cell(r, 1 + 3 * j).label);
        }
        if r < 2 {
            let d = diff(cell(r, 2), cell(r, 3));
            assert!(d > 0.05, "row {r}: CesiumMan's cleanup changes nothing visible ({d})");
            let d = diff(cell(r, 8), cell(r, 9));
            assert!(d > 0.05, "row {r}: Gobot's cleanup changes nothing visible ({d})");
        }
    }
    let same = diff(cell(2, 4), cell(2, 5));
    eprintln!("retarget: the built-in's run onto itself, naive vs adjusted: {same:.3}");
    assert!(same < 0.5, "the built-in's run onto itself: naive and adjusted differ by {same}");
    // The walk's stride is a whole gait cycle of the steady part, not a contact split by noise.
    let f = &cell(0, 0).figures;
    let metres: f32 = f.split(", ").nth(1).and_then(|s| s.strip_suffix(" m")).unwrap().parse().unwrap();
    assert!(metres > 1.0, "walk stride: {f}");
}

/// Pixels where some channel differs by more than `by` between variants `a` and `b`.
fn changed_pixels(x: &Experiment, a: usize, b: usize, by: u8) -> usize {
    let (p, q) = (&x.variants[a].image, &x.variants[b].image);
    p.pixels().zip(q.pixels()).filter(|(s, t)| (0..3).any(|c| s.0[c].abs_diff(t.0[c]) > by)).count()
}

#[test]
fn face_draws_every_unit_and_expression_and_each_changes_the_face() {
    use horde::asset::builtin::face::UNITS;
    use horde::asset::expressions::FaceTable;
    let x = run(horde::jobs::compare::face::face);
    let exprs = FaceTable::builtin().expressions.len();
    assert_eq!(x.variants.len(), 1 + UNITS.len() + exprs);
    assert_eq!(x.variants[0].label, "rest");
    for (i, v) in x.variants.iter().enumerate().skip(1) {
        if i <= UNITS.len() {
            assert_eq!(v.label, UNITS[i - 1]);
        }
        // At 192x192 the smallest unit (upper_lid_raiser, 2.2 mm) changes a few dozen pixels.
        let n = changed_pixels(&x, 0, i, 24);
        eprintln!("face: {} changes {n} pixels", v.label);
        assert!(n >= 20, "{}: only {n} pixels differ from the rest shape", v.label);
        assert_eq!(on_background(&x, 0, i).0, 0.0, "{}: background changed", v.label);
    }
}

#[test]
fn morph_gpu_equals_the_oracle_drawn_and_the_morph_is_visible() {
    // Variants: base, GPU, oracle for the cube, then for the face. The GPU's and the oracle's
    // images may differ by float rounding at a few edge pixels (the same triangles rasterised
    // from positions 1e-6 apart): under 0.05 of 255 on average. The morph itself moves them
    // by whole units (measured 23 for the cube, 4.3 for the face at 192 px).
    let x = run(horde::jobs::compare::morph::morph);
    assert_eq!(x.variants.len(), 6);
    for (what, at) in [("cube", 0), ("face", 3)] {
        let gpu_oracle = on_character(&x, at + 1, at + 2);
        let morph = on_character(&x, at, at + 1);
        eprintln!("morph {what}: |GPU - oracle| {gpu_oracle:.4}, |base - GPU| {morph:.2}");
        assert!(gpu_oracle < 0.05, "{what}: the GPU's morph differs from the oracle's by {gpu_oracle}");
        assert!(morph > 1.0, "{what}: the morph changes the image by only {morph}");
        assert!(changed_pixels(&x, at, at + 1, 24) > 50);
    }
}

#[test]
fn visemes_draws_each_viseme_then_one_frame_per_twelfth_of_a_second_of_the_word() {
    use horde::jobs::compare::visemes::{word_frames, WORD, WORD_FILE};
    use horde::lipsync::{clip::frame_count, phonemes::parse_timing, Viseme};
    let x = run(horde::jobs::compare::visemes::visemes);
    // The frames follow the phoneme file: one every 1/12 s from 0 to its end (0.92 s: 12),
    // each labelled with its time, the file's phoneme there and the viseme it maps to.
    let file = parse_timing(WORD, WORD_FILE).unwrap();
    let n = frame_count(file.duration, 12.0) as usize;
    assert_eq!(n, 12);
    assert_eq!(x.variants.len(), Viseme::ALL.len() + n);
    for (v, want) in x.variants.iter().zip(Viseme::ALL) {
        assert_eq!(v.label, want.name());
    }
    let frames = word_frames().unwrap();
    assert_eq!(frames.len(), n);
    for (k, (v, f)) in x.variants[Viseme::ALL.len()..].iter().zip(&frames).enumerate() {
        let t = k as f64 / 12.0;
        let p = file.phonemes.iter().find(|p| p.start <= t && t < p.end).map_or("(gap)", |p| p.name.as_str());
        assert_eq!(v.label, format!("{t:.3} s  {p} → {}", f.viseme.name()), "frame {k}");
    }
    // sil and PP have no units: both the rest shape, to the pixel. Every other viseme opens
    // or shapes the mouth: at 192x192 the smallest (nn, lips part 0.3) changes well over 50
    // pixels by more than 24 levels, and never the background.
    let pp = Viseme::PP as usize;
    assert_eq!(changed_pixels(&x, 0, pp, 0), 0, "PP differs from sil");
    for (i, v) in x.variants.iter().enumerate().take(Viseme::ALL.len()).skip(2) {
        let n = changed_pixels(&x, 0, i, 24);
        eprintln!("visemes: {} changes {n} pixels", v.label);
        assert!(n >= 50, "{}: only {n} pixels differ from sil", v.label);
        assert_eq!(on_background(&x, 0, i).0, 0.0, "{}: background changed", v.label);
    }
    // In the word: the P frame (0.25 s, in the closure's core) has jaw and lips-part at
    // exactly 0 yet pucker already on (rounding anticipated); it differs from the open UW
    // frame after it, and the first frame (silence) is the rest shape.
    let at = |t: f64| frames.iter().position(|f| (f.time - t).abs() < 1e-9).unwrap();
    let p = &frames[at(0.25)];
    let unit = |n: &str| horde::lipsync::unit_index(n).unwrap();
    assert_eq!((p.phoneme.as_str(), p.viseme), ("P", Viseme::PP));
    assert_eq!((p.weights[unit("jaw_drop")], p.weights[unit("lips_part")]), (0.0, 0.0));
    assert!(p.weights[unit("lip_pucker")] > 0.2, "P frame pucker {}", p.weights[unit("lip_pucker")]);
    let base = Viseme::ALL.len();
    assert_eq!(changed_pixels(&x, 0, base, 0), 0, "the word's first frame is not the rest shape");
    assert!(changed_pixels(&x, base + at(0.25), base + at(0.5), 24) >= 50, "P and UW frames look alike");
}
