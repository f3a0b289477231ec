//! The command line end to end, scenes and rendering over time: scene files checked against
//! their character (masks, actions, sockets, props, variety), `render` of a scene to numbered
//! PNGs and a GIF, and lip sync rendered on the face. Good runs produce what they say; bad
//! input gives a one-line error, a non-zero exit, no panic and no output.

mod common;

use common::cli::{expect_error, horde, scratch};
use std::path::{Path, PathBuf};

/// A tiny one-crowd scene of 4 built-ins, one frame, to which tests append tables.
const TINY_SCENE: &str =
    "frames = 1\nwarmup = 0\nresolution = [64, 36]\n[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 4\n";

/// For each (file name, scene text, needles): `bench` of that scene (written in `d`) fails
/// with a one-line error containing every needle and writes no report. Returns the report
/// path for further runs.
fn expect_scene_errors(d: &Path, cases: &[(&str, String, Vec<&str>)]) -> PathBuf {
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let json = out.join("b.json");
    for (name, text, needles) in cases {
        let scene = d.join(name);
        std::fs::write(&scene, text).unwrap();
        expect_error(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()], needles, &json);
    }
    json
}

#[test]
fn scene_masks_and_actions_are_checked_against_the_character() {
    let d = scratch("scene-actions");
    let base = TINY_SCENE;
    let cases = [
        (
            "mask.toml",
            format!("{base}[crowd.masks]\narms = {{ include = [\"wing.L\"] }}\n"),
            vec!["mask.toml:8", "crowd.masks.arms", "unknown joint \"wing.L\""],
        ),
        (
            "clip.toml",
            format!("{base}[[crowd.actions]]\nclip = \"dance\"\n"),
            vec!["clip.toml:8", "crowd.actions[0].clip", "no clip 'dance'"],
        ),
        (
            "amask.toml",
            format!("{base}[[crowd.actions]]\nclip = \"wave\"\nmask = \"torso\"\n"),
            vec!["amask.toml:9", "crowd.actions[0].mask", "no mask 'torso'"],
        ),
    ];
    let json = expect_scene_errors(&d, &cases);
    // A good one runs, its agents' actions included.
    let scene = d.join("good.toml");
    std::fs::write(&scene, format!("{base}[crowd.masks]\narms = {{ include = [\"shoulder.L\", \"shoulder.R\"] }}\n[[crowd.actions]]\nclip = \"wave\"\nmask = \"arms\"\nprobability = 1.0\n")).unwrap();
    let o = horde(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn render_scene_over_time_writes_numbered_pngs_and_a_gif() {
    use image::AnimationDecoder;
    let d = scratch("render-scene");
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        "resolution = [96, 64]\n[camera]\nauto = false\neye = [0.0, 2.0, -8.0]\ntarget = [0.0, 1.0, 0.0]\n[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 4\n[[crowd.actions]]\nclip = \"wave\"\nprobability = 1.0\n",
    )
    .unwrap();
    let (out, gif) = (d.join("frames"), d.join("s.gif"));
    let o = horde(&[
        "render",
        scene.to_str().unwrap(),
        "--frames",
        "7",
        "--every",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["frame_00000.png", "frame_00003.png", "frame_00006.png"]);
    let img = image::open(out.join("frame_00003.png")).unwrap();
    assert_eq!((img.width(), img.height()), (96, 64));
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    assert_eq!(dec.into_frames().count(), 3);
    // Misuse: a scene without --frames, --frames on an asset, no output at all.
    let none = d.join("none");
    std::fs::create_dir_all(&none).unwrap();
    let png = none.join("x.png");
    expect_error(&["render", scene.to_str().unwrap(), "--out", png.to_str().unwrap()], &["give --frames"], &png);
    expect_error(
        &["render", "builtin:humanoid", "--frames", "3", "--out", png.to_str().unwrap()],
        &["for a scene file"],
        &png,
    );
    expect_error(&["render", scene.to_str().unwrap(), "--frames", "3"], &["--out DIR", "--gif"], &png);
}

#[test]
fn scene_sockets_props_and_variety_are_checked_and_a_gltf_prop_runs() {
    let d = scratch("scene-props");
    let base = TINY_SCENE;
    let cases = [
        (
            "sock.toml",
            format!("{base}[crowd.sockets]\ngrip = {{ joint = \"claw.R\" }}\n"),
            vec!["sock.toml:8", "crowd.sockets.grip", "unknown joint \"claw.R\""],
        ),
        (
            "lance.toml",
            format!("{base}[[crowd.props]]\nprop = \"builtin:lance\"\nsocket = \"hand.R\"\nprobability = 0.5\n"),
            vec!["lance.toml:8", "crowd.props[0].prop", "no built-in prop 'lance'"],
        ),
        (
            "tail.toml",
            format!("{base}[[crowd.props]]\nprop = \"builtin:hat\"\nsocket = \"tail\"\nprobability = 0.5\n"),
            vec!["tail.toml:9", "crowd.props[0].socket", "no socket or node 'tail'"],
        ),
    ];
    let json = expect_scene_errors(&d, &cases);
    // Parse-time errors: a probability outside [0, 1], a colour that is not #rrggbb.
    let bad = d.join("p.toml");
    std::fs::write(
        &bad,
        format!("{base}[[crowd.props]]\nprop = \"builtin:hat\"\nsocket = \"head_top\"\nprobability = 2.0\n"),
    )
    .unwrap();
    expect_error(
        &["bench", bad.to_str().unwrap(), "--json", json.to_str().unwrap()],
        &["p.toml:10", "outside [0, 1]"],
        &json,
    );
    std::fs::write(&bad, format!("{base}[crowd.variety]\nshirt = [\"#12345g\"]\n")).unwrap();
    expect_error(
        &["bench", bad.to_str().unwrap(), "--json", json.to_str().unwrap()],
        &["p.toml:8", "crowd.variety.shirt", "not a #rrggbb"],
        &json,
    );
    // A glTF file as a prop (RiggedSimple, flattened at its rest pose) at a scene socket,
    // with variety, runs.
    let prop = common::asset("RiggedSimple/RiggedSimple.glb");
    let scene = d.join("good.toml");
    std::fs::write(
        &scene,
        format!("{base}[crowd.sockets]\ngrip = {{ joint = \"hand.R\", offset = [0.0, -0.08, 0.0], rotation_deg = [90.0, 0.0, 0.0] }}\n[[crowd.props]]\nprop = \"{prop}\"\nsocket = \"grip\"\nprobability = 1.0\n[crowd.variety]\nshirt = [\"#2040c0\"]\nheight = [0.9, 1.1]\n"),
    )
    .unwrap();
    let o = horde(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The lip-sync clip of tests/data/lipsync/moon_pie.txt, written by `horde lipsync`.
fn moon_pie_clip(d: &Path) -> PathBuf {
    let clip = d.join("moon.json");
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/moon_pie.txt");
    let o = horde(&["lipsync", "--phonemes", src.to_str().unwrap(), "--out", clip.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    clip
}

fn read_rgba(p: &Path) -> image::RgbaImage {
    image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).to_rgba8()
}

#[test]
fn render_lipsync_writes_n_frames_that_move_the_mouth_and_rest_equals_plain_render() {
    use glam::{Mat4, Vec4};
    use horde::lipsync::Clip;
    let d = scratch("render-lipsync");
    let clip_path = moon_pie_clip(&d);
    let clip = Clip::load(&clip_path).unwrap();
    // The same clip with every weight 0: the same camera and body, no morphs.
    let zero_path = d.join("zero.json");
    let mut zero = clip.clone();
    zero.weights.iter_mut().flatten().for_each(|w| *w = 0.0);
    std::fs::write(&zero_path, zero.to_json()).unwrap();
    let (fps, n, size) = (10.0, 9u32, 128u32);
    let render = |clip: &Path, out: &Path| {
        let o = horde(&[
            "render",
            "builtin:humanoid",
            "--lipsync",
            clip.to_str().unwrap(),
            "--fps",
            "10",
            "--frames",
            &n.to_string(),
            "--size",
            "128x128",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{err}");
        err
    };
    let (a, z) = (d.join("talk"), d.join("still"));
    let err = render(&clip_path, &a);
    // 9 frames at 10 fps end at 0.8 s of the 1.7 s clip: said, with the count that covers it.
    assert!(err.contains("note:") && err.contains("--frames 18"), "no note on the short sequence: {err}");
    render(&zero_path, &z);
    let mut names: Vec<String> =
        std::fs::read_dir(&a).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    let want: Vec<String> = (0..n).map(horde::jobs::render_lipsync::frame_name).collect();
    assert_eq!(names, want, "one PNG per frame and nothing else (no temporary files)");
    let frame = |dir: &Path, k: u32| read_rgba(&dir.join(horde::jobs::render_lipsync::frame_name(k)));

    // Frame 0 is silence (every weight 0, checked here so the comparison means something):
    // it must equal `render --view face` of the same pose. The morph stage does not run
    // for an empty list and everything else is the same pipeline, so the images should be
    // identical; the bound of 1 level per channel allows only rounding in the PNG path.
    assert!(clip.sample(0.0).iter().all(|&w| w == 0.0), "moon_pie's clip starts at rest");
    let rest = d.join("rest.png");
    let o =
        horde(&["render", "builtin:humanoid", "--view", "face", "--size", "128x128", "--out", rest.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let max_diff = |p: &image::RgbaImage, q: &image::RgbaImage| {
        p.pixels().zip(q.pixels()).map(|(s, t)| (0..3).map(|c| s.0[c].abs_diff(t.0[c])).max().unwrap()).max().unwrap()
    };
    let d0 = max_diff(&frame(&a, 0), &read_rgba(&rest));
    eprintln!("lipsync frame 0 vs plain render --view face: max difference {d0}");
    assert!(d0 <= 1, "frame 0 at rest differs from plain render by {d0} levels");

    // Where frames differ from the all-zero clip's (same body pose and camera): only inside
    // the mouth's box, the projection of every vertex the active targets move, before and
    // after morphing, padded 2 px for rasterisation. Frames 3 (0.3 s, "ou" of M-UW) and 8
    // (0.8 s, "aa" of AY) are different visemes: they differ from each other there too.
    let model = horde::runtime::load_asset("builtin:humanoid").unwrap();
    let prim = &model.primitives[0];
    let names_ok = prim.morphs.iter().map(|t| t.name.as_str()).eq(clip.names.iter().map(|s| s.as_str()));
    assert!(names_ok, "the clip's channels are the built-in's targets, in order");
    let layers0 = [horde::anim::Layer::new(0, 0.0, 1.0)];
    let view = horde::jobs::render::face_view(&model, &layers0, Mat4::IDENTITY, 1.0).unwrap();
    let vp = Mat4::from_cols_array_2d(&horde::jobs::render::frame_constants(&view, 1.0).view_proj);
    let mouth_box = |k: u32| {
        let t = k as f64 / fps;
        let w = clip.sample(t);
        let dur = model.clips[0].duration;
        let layers = [horde::anim::Layer::new(0, horde::anim::wrap_time(t, dur).unwrap(), 1.0)];
        let pose = horde::jobs::cpu_pose_layers(&model, &layers, Mat4::IDENTITY);
        let (mut base, mut moved) = (Default::default(), Default::default());
        horde::anim::skin_primitive(prim, &pose.palette, &mut base);
        horde::anim::skin_primitive(&horde::anim::morph::morphed(prim, &w), &pose.palette, &mut moved);
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        let base: horde::anim::SkinnedVertices = base;
        let moved: horde::anim::SkinnedVertices = moved;
        for (t, _) in prim.morphs.iter().zip(&w).filter(|(_, &w)| w != 0.0) {
            for &v in &t.vertices {
                for p in [base.positions[v as usize], moved.positions[v as usize]] {
                    let c = vp * Vec4::new(p.x, p.y, p.z, 1.0);
                    let xy = [((c.x / c.w) * 0.5 + 0.5) * size as f32, (0.5 - (c.y / c.w) * 0.5) * size as f32];
                    for i in 0..2 {
                        lo[i] = lo[i].min(xy[i] - 2.0);
                        hi[i] = hi[i].max(xy[i] + 2.0);
                    }
                }
            }
        }
        // The box must be a small part of the frame, or "nothing outside it" says little.
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        eprintln!("lipsync frame {k}: mouth box {:.0}x{:.0} px", hi[0] - lo[0], hi[1] - lo[1]);
        assert!(area < 0.25 * (size * size) as f32, "frame {k}: mouth box of {area} px²");
        move |x: u32, y: u32| (lo[0]..=hi[0]).contains(&(x as f32)) && (lo[1]..=hi[1]).contains(&(y as f32))
    };
    let changed = |p: &image::RgbaImage, q: &image::RgbaImage, inside: &dyn Fn(u32, u32) -> bool| {
        let (mut inn, mut out) = (0, 0);
        for (x, y, s) in p.enumerate_pixels() {
            if (0..3).any(|c| s.0[c].abs_diff(q.get_pixel(x, y).0[c]) > 8) {
                if inside(x, y) {
                    inn += 1
                } else {
                    out += 1
                }
            }
        }
        (inn, out)
    };
    assert_eq!(changed(&frame(&a, 0), &frame(&z, 0), &|_, _| false), (0, 0), "frame 0 of both clips");
    for k in [3, 8] {
        let (inn, out) = changed(&frame(&a, k), &frame(&z, k), &mouth_box(k));
        eprintln!("lipsync frame {k}: {inn} pixels changed by the morphs inside the mouth box, {out} outside");
        assert!(inn >= 40, "frame {k}: only {inn} pixels moved");
        assert_eq!(out, 0, "frame {k}: {out} pixels changed outside the mouth region");
    }
    let (b3, b8) = (mouth_box(3), mouth_box(8));
    let (inn, _) = changed(&frame(&a, 3), &frame(&a, 8), &|x, y| b3(x, y) || b8(x, y));
    assert!(inn >= 40, "ou and aa frames differ in only {inn} mouth pixels");
}

#[test]
fn render_lipsync_errors_are_one_line_and_leave_no_folder() {
    let d = scratch("render-lipsync-bad");
    let clip = moon_pie_clip(&d);
    let none = d.join("none");
    std::fs::create_dir_all(&none).unwrap();
    let out = none.join("frames");
    let o = out.to_str().unwrap();
    let run = |clip: &Path, extra: &[&str], needles: &[&str]| {
        let mut args = vec!["render", "builtin:humanoid", "--lipsync", clip.to_str().unwrap(), "--out", o];
        args.extend_from_slice(extra);
        expect_error(&args, needles, &out);
    };
    run(&d.join("missing.json"), &[], &["missing.json"]);
    let bad = d.join("bad.json");
    std::fs::write(&bad, b"{\"format\": \"horde-lipsync/1\", \"names\": [").unwrap();
    run(&bad, &[], &["bad.json", "not a lip-sync clip"]);
    // A clip made for another rig: its channels name targets the built-in lacks.
    let other = d.join("arkit.json");
    let text = std::fs::read_to_string(&clip).unwrap().replace("\"jaw_drop\"", "\"jawOpen\"");
    std::fs::write(&other, text).unwrap();
    run(&other, &[], &["arkit.json", "jawOpen", "not morph targets of builtin:humanoid"]);
    run(&clip, &["--frames", "0"], &["--frames 0"]);
    run(&clip, &["--fps", "0"], &["--fps 0"]);
    run(&clip, &["--skinning", "explicit"], &["--skinning"]);
    // A model without morph targets (a hand-built skinned glb) has nothing for it to drive.
    let plain = d.join("plain.glb");
    std::fs::write(&plain, common::eight_influence_glb()).unwrap();
    expect_error(
        &["render", plain.to_str().unwrap(), "--lipsync", clip.to_str().unwrap(), "--out", o],
        &["moon.json", "no morph targets"],
        &out,
    );
    expect_error(&["render", "builtin:humanoid", "--fps", "10", "--out", o], &["--lipsync"], &out);
}
