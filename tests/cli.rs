//! The command line end to end: good runs produce what they say, bad input gives a one-line
//! error naming the file and the problem, a non-zero exit, no panic and no output file.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn horde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_horde")).args(args).env("HORDE_VALIDATE", "1").output().expect("run horde")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run, expect failure with a one-line message containing every `needle`, and no `out` file.
fn expect_error(args: &[&str], needles: &[&str], out: &Path) {
    let o = horde(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded; stderr: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{args:?}: expected a one-line error, got:\n{err}");
    for n in needles {
        assert!(lines[0].contains(n), "{args:?}: error '{}' does not mention '{n}'", lines[0]);
    }
    assert!(!out.exists(), "{args:?} left an output file {}", out.display());
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap()).unwrap().collect();
    assert!(leftovers.is_empty(), "{args:?} left files behind: {leftovers:?}");
}

use common::{glb_join as glb_pack, glb_split as glb_chunks};

#[test]
fn missing_file_is_one_line_error() {
    let d = scratch("missing");
    let out = d.join("pose.json");
    expect_error(
        &["pose", "/nonexistent/model.glb", "--time", "0", "--json", out.to_str().unwrap()],
        &["/nonexistent/model.glb"],
        &out,
    );
}

#[test]
fn truncated_glb_is_rejected() {
    let d = scratch("truncated");
    let src = std::fs::read(common::asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    let bad = d.join("in").join("truncated.glb");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    std::fs::write(&bad, &src[..src.len() / 2]).unwrap();
    let out = d.join("out").join("pose.json");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    expect_error(
        &["pose", bad.to_str().unwrap(), "--time", "0", "--json", out.to_str().unwrap()],
        &["truncated.glb"],
        &out,
    );
}

#[test]
fn accessor_outside_buffer_is_rejected() {
    let d = scratch("accessor");
    let src = std::fs::read(common::asset("RiggedSimple/RiggedSimple.glb")).unwrap();
    let (mut json, bin) = glb_chunks(&src);
    json["accessors"][0]["byteOffset"] = serde_json::json!(10_000_000);
    let bad = d.join("in").join("accessor.glb");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    std::fs::write(&bad, glb_pack(&json, &bin)).unwrap();
    let out = d.join("out").join("x.png");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    expect_error(
        &["render", bad.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &["accessor.glb", "accessor"],
        &out,
    );
}

#[test]
fn pose_of_model_without_skin_is_rejected() {
    let d = scratch("noskin");
    let out = d.join("pose.json");
    let a = common::asset("InterpolationTest/InterpolationTest.glb");
    expect_error(
        &["pose", &a, "--time", "0", "--json", out.to_str().unwrap()],
        &["InterpolationTest.glb", "no skin"],
        &out,
    );
}

#[test]
fn unknown_clip_is_rejected() {
    let d = scratch("clip");
    let out = d.join("pose.json");
    let a = common::asset("Fox/Fox.glb");
    expect_error(
        &["pose", &a, "--clip", "Moonwalk", "--time", "0", "--json", out.to_str().unwrap()],
        &["Fox.glb", "Moonwalk", "Survey"],
        &out,
    );
}

#[test]
fn nan_and_negative_times_are_rejected() {
    let d = scratch("time");
    let out = d.join("pose.json");
    let a = common::asset("Fox/Fox.glb");
    for t in ["nan", "NaN", "-1", "inf", "-0.001"] {
        expect_error(&["pose", &a, "--time", t, "--json", out.to_str().unwrap()], &["--time"], &out);
    }
}

#[test]
fn zero_instances_is_rejected() {
    let d = scratch("zero");
    let out = d.join("x.png");
    expect_error(
        &["render", "builtin:humanoid", "--instances", "0", "--out", out.to_str().unwrap()],
        &["--instances"],
        &out,
    );
}

#[test]
fn unknown_device_is_rejected() {
    let d = scratch("device");
    let out = d.join("x.png");
    expect_error(
        &["--device", "no-such-gpu-9000", "render", "builtin:humanoid", "--out", out.to_str().unwrap()],
        &["no-such-gpu-9000", "llvmpipe"],
        &out,
    );
}

#[test]
fn bad_size_is_rejected() {
    let d = scratch("size");
    let out = d.join("x.png");
    expect_error(&["render", "builtin:humanoid", "--size", "12x", "--out", out.to_str().unwrap()], &["--size"], &out);
}

#[test]
fn output_into_missing_folder_is_rejected() {
    let d = scratch("folder");
    let out = d.join("nope").join("x.json");
    let o = horde(&["pose", "builtin:humanoid", "--time", "0", "--backend", "cpu", "--json", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
}

fn pose_json(asset: &str, clip: &str, time: &str, backend: &str, dir: &Path) -> serde_json::Value {
    let out = dir.join(format!("{backend}.json"));
    let o =
        horde(&["pose", asset, "--clip", clip, "--time", time, "--backend", backend, "--json", out.to_str().unwrap()]);
    assert!(o.status.success(), "pose failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

fn max_diff(a: &serde_json::Value, b: &serde_json::Value) -> f64 {
    match (a, b) {
        (serde_json::Value::Number(x), serde_json::Value::Number(y)) => {
            (x.as_f64().unwrap() - y.as_f64().unwrap()).abs()
        }
        (serde_json::Value::Array(x), serde_json::Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| max_diff(p, q)).fold(0.0, f64::max)
        }
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
            x.iter().filter(|(k, _)| *k != "backend").map(|(k, v)| max_diff(v, &y[k])).fold(0.0, f64::max)
        }
        (p, q) => {
            assert_eq!(p, q);
            0.0
        }
    }
}

#[test]
fn pose_json_has_schema_and_gpu_equals_cpu() {
    let d = scratch("pose");
    let a = common::asset("CesiumMan/CesiumMan.glb");
    let gpu = pose_json(&a, "0", "3.3", "gpu", &d);
    let cpu = pose_json(&a, "0", "3.3", "cpu", &d);
    assert_eq!(gpu["backend"], "gpu");
    assert_eq!(cpu["backend"], "cpu");
    assert_eq!(gpu["clip_index"], 0);
    // 3.3 s wraps to 1.3 s in the 2 s clip.
    assert!((gpu["time"].as_f64().unwrap() - 1.3).abs() < 1e-5, "time {}", gpu["time"]);
    assert_eq!(gpu["joints"].as_array().unwrap().len(), 19);
    assert_eq!(gpu["joints"][0]["world"].as_array().unwrap().len(), 16);
    let m = &gpu["meshes"][0];
    assert_eq!(m["vertex_count"], 3273);
    assert_eq!(m["positions"].as_array().unwrap().len(), 3 * 3273);
    let d = max_diff(&gpu, &cpu);
    assert!(d < 1e-4, "GPU and CPU poses differ by {d}");
}

#[test]
fn pose_skinning_modes_agree_on_gpu_and_cpu() {
    let d = scratch("pose-skinning");
    for mode in ["lbs", "dqs", "explicit"] {
        let run = |backend: &str| {
            let out = d.join(format!("{mode}-{backend}.json"));
            let args = ["pose", "builtin:humanoid", "--clip", "run", "--time", "0.37", "--backend", backend];
            let o = horde(&[&args[..], &["--skinning", mode, "--json", out.to_str().unwrap()]].concat());
            assert!(o.status.success(), "{mode} {backend}: {}", String::from_utf8_lossy(&o.stderr));
            serde_json::from_slice::<serde_json::Value>(&std::fs::read(&out).unwrap()).unwrap()
        };
        let (gpu, cpu) = (run("gpu"), run("cpu"));
        assert_eq!(gpu["skinning"], mode);
        // Explicit playback has no skeleton at run time: no joints, on either backend.
        assert_eq!(gpu["joints"].as_array().unwrap().is_empty(), mode == "explicit");
        let diff = max_diff(&gpu["meshes"], &cpu["meshes"]);
        assert!(diff < 1e-4, "{mode}: GPU and CPU differ by {diff}");
    }
    let o = horde(&["pose", "builtin:humanoid", "--time", "0", "--skinning", "quat", "--json", "x.json"]);
    assert!(!o.status.success());
}

#[test]
fn export_builtin_8_influences_and_bake_vertex_anim() {
    let d = scratch("export8");
    let glb = d.join("humanoid8.glb");
    let o = horde(&["export-builtin", "--influences", "8", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&horde(&["info", glb.to_str().unwrap()]).stdout).into_owned();
    assert!(info.contains("JOINTS_1") && info.contains("vertices with more than 4"), "{info}");
    let o = horde(&["export-builtin", "--influences", "6", d.join("x.glb").to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("must be 4 or 8"));
    assert!(!d.join("x.glb").exists());
    let hva = d.join("h8.hva");
    let o = horde(&[
        "bake-vertex-anim",
        glb.to_str().unwrap(),
        "--clip",
        "walk",
        "--fps",
        "12",
        "--out",
        hva.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (va, _, _) = horde::bake::vertex_anim::from_bytes(&std::fs::read(&hva).unwrap(), &hva).unwrap();
    assert_eq!(va.clips.len(), 2, "walk and the rest pose");
    assert_eq!(va.fps, 12.0);
    for bad in [&["--fps", "0"][..], &["--quantize", "8"], &["--clip", "nope"]] {
        let out = d.join("bad.hva");
        let o =
            horde(&[&["bake-vertex-anim", "builtin:humanoid"][..], bad, &["--out", out.to_str().unwrap()]].concat());
        assert!(!o.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{bad:?}: {err}");
        assert!(!out.exists(), "{bad:?} left a file");
    }
}

#[test]
fn bake_impostors_writes_atlas_and_preview_and_rejects_bad_flags() {
    let d = scratch("impostors");
    let (hia, png) = (d.join("h.hia"), d.join("h.png"));
    let layout = ["--yaws", "4", "--pitches", "-10,30", "--phases", "2", "--cell", "16"];
    let o = horde(
        &[
            &["bake-impostors", "builtin:humanoid", "--out", hia.to_str().unwrap()][..],
            &layout,
            &["--clips", "walk,idle", "--png", png.to_str().unwrap()],
        ]
        .concat(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("3 entries (walk, idle, rest)") && err.contains("atlas 64x160"), "{err}");
    let (a, _) = horde::bake::impostor::from_bytes(&std::fs::read(&hia).unwrap(), &hia).unwrap();
    assert_eq!(a.layout.pitches, vec![-10.0, 30.0]);
    assert_eq!((a.width, a.height), (64, 160)); // (2 clips x 2 phases + 1 rest frame) x 2 pitches x 16
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (2 * 64 + 8, 160), "albedo, gap, normals; every row");
    let bad: [(&[&str], &str); 6] = [
        (&["--yaws", "0"], "--yaws"),
        (&["--pitches", "0,95"], "-89 to 89"),
        (&["--cell", "2"], "--cell"),
        (&["--clips", "nope"], "no clip 'nope'"),
        (&["--budget-mib", "0.5"], "--budget-mib"),
        (&["--phases", "2000"], "--phases"),
    ];
    for (flags, needle) in bad {
        let b = scratch("impostors-bad");
        let (out, preview) = (b.join("x.hia"), b.join("x.png"));
        let args = [
            &["bake-impostors", "builtin:humanoid", "--out", out.to_str().unwrap()][..],
            flags,
            &["--png", preview.to_str().unwrap()],
        ]
        .concat();
        expect_error(&args, &[needle], &out);
    }
    // A preview that cannot be written: no atlas either.
    let b = scratch("impostors-bad");
    let out = b.join("x.hia");
    let preview = b.join("missing").join("x.png");
    let args =
        ["bake-impostors", "builtin:humanoid", "--out", out.to_str().unwrap(), "--png", preview.to_str().unwrap()];
    expect_error(&args, &["--png", "does not exist"], &out);
}

#[test]
fn export_builtin_round_trips_through_the_importer() {
    let d = scratch("export");
    let glb = d.join("humanoid.glb");
    let o = horde(&["export-builtin", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let builtin = pose_json("builtin:humanoid", "walk", "0.4", "cpu", &d);
    let exported = pose_json(glb.to_str().unwrap(), "walk", "0.4", "cpu", &d);
    let a = &builtin["meshes"][0]["positions"];
    let b = &exported["meshes"][0]["positions"];
    let diff = max_diff(a, b);
    assert!(diff < 1e-5, "exported model poses differently: {diff}");
    let info = horde(&["info", glb.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(text.contains("walk") && text.contains("hips"), "{text}");
}

#[test]
fn info_describes_every_asset() {
    for rel in common::SKINNED {
        let o = horde(&["info", &common::asset(rel)]);
        assert!(o.status.success(), "{rel}: {}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(s.contains("clips:") && s.contains("joint") && s.contains("triangles"), "{rel}: {s}");
    }
}

#[test]
fn devices_lists_lavapipe() {
    let o = horde(&["devices"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("usable"));
}

#[test]
fn msft_lod_levels_in_the_file_are_used() {
    // The exported built-in, with an MSFT_lod LOD1 added by hand: a second mesh over the same
    // vertex accessors drawing the first half of the triangles, on a node outside the scene.
    let d = scratch("msftlod");
    let model = horde::asset::builtin::build_humanoid();
    let (mut json, bin) = glb_chunks(&horde::asset::export::to_glb_bytes(&model));
    let mesh_node = json["nodes"].as_array().unwrap().iter().position(|n| n.get("skin").is_some()).unwrap();
    let prim0 = json["meshes"][0]["primitives"][0].clone();
    let idx = prim0["indices"].as_u64().unwrap() as usize;
    let mut acc = json["accessors"][idx].clone();
    let half = acc["count"].as_u64().unwrap() / 6 * 3;
    acc["count"] = serde_json::json!(half);
    acc.as_object_mut().unwrap().remove("min");
    acc.as_object_mut().unwrap().remove("max");
    let new_acc = json["accessors"].as_array().unwrap().len();
    json["accessors"].as_array_mut().unwrap().push(acc);
    let mut prim = prim0.clone();
    prim["indices"] = serde_json::json!(new_acc);
    // The face's Detail (extras.hordeDetail) starts past this half list: not this LOD's.
    prim.as_object_mut().unwrap().remove("extras");
    let new_mesh = json["meshes"].as_array().unwrap().len();
    json["meshes"].as_array_mut().unwrap().push(serde_json::json!({"name": "lod1", "primitives": [prim]}));
    let new_node = json["nodes"].as_array().unwrap().len();
    let skin = json["nodes"][mesh_node]["skin"].clone();
    json["nodes"].as_array_mut().unwrap().push(serde_json::json!({"name": "lod1", "mesh": new_mesh, "skin": skin}));
    json["nodes"][mesh_node]["extensions"] = serde_json::json!({"MSFT_lod": {"ids": [new_node]}});
    json["extensionsUsed"] = serde_json::json!(["MSFT_lod"]);
    let path = d.join("lod.glb");
    std::fs::write(&path, glb_pack(&json, &bin)).unwrap();

    let m = horde::asset::load(path.to_str().unwrap()).unwrap();
    assert_eq!(m.primitives.len(), 1, "the LOD node must not be drawn as a primitive of its own");
    assert_eq!(m.lods.len(), 1);
    assert_eq!(m.lods[0][0].indices.len() as u64, half);
    let lods = horde::passes::character::build_lods(&m, &horde::asset::lod::DEFAULT_LOD_RATIOS);
    assert_eq!(lods.levels[1].triangles as u64, half / 3, "LOD1 is the file's");
    assert_eq!(lods.levels[1].vertex_count as usize, m.lods[0][0].positions.len());
    assert!(lods.levels[2].triangles < lods.levels[1].triangles, "LOD2 and LOD3 are generated");
    let info = horde(&["info", path.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&info.stdout).contains("MSFT_lod"), "{}", String::from_utf8_lossy(&info.stdout));

    // On the GPU, an instance forced to LOD1 is skinned from the file's LOD vertices.
    use horde::frame::{CullOptions, Renderer};
    use horde::passes::types::{FrameGpu, InstanceGpu};
    let ctx = common::context();
    {
        let opts =
            CullOptions { frustum: false, lod_px: Some([1e9, 0.0, 0.0]), anim_every: [1; 4], ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[(&m, 1)], 64, 64, opts).unwrap();
        let mut f: FrameGpu = bytemuck::Zeroable::zeroed();
        f.proj_scale = 500.0;
        f.camera_pos = [0.0, 1.0, 10.0, 1.0];
        let walk = m.find_clip("walk").unwrap();
        r.frame(&f, &[InstanceGpu::new(glam::Mat4::IDENTITY, walk as u32, 0.2, [1.0; 4])], true).unwrap();
        let (level, skinned) = r.read_skinned_lod(0).unwrap();
        assert_eq!(level, 1);
        let pose = horde::jobs::cpu_pose(&m, Some(walk), 0.2, glam::Mat4::IDENTITY);
        let mut cpu = horde::anim::SkinnedVertices::default();
        horde::anim::skin_primitive(&m.lods[0][0], &pose.palette, &mut cpu);
        assert_eq!(skinned.len(), cpu.positions.len());
        let worst = skinned.iter().zip(&cpu.positions).map(|(g, c)| (g.position() - *c).length()).fold(0.0, f32::max);
        assert!(worst < 1e-4, "authored LOD1 skinned {worst} m from the oracle");
    }
    common::finish(ctx);
}

#[test]
fn pose_layers_file_gpu_equals_cpu_and_bad_layers_are_one_line_errors() {
    let d = scratch("layers");
    let layers = d.join("aim_walk.toml");
    std::fs::write(
        &layers,
        "[[layer]]\nclip = \"walk\"\ntime = 0.2\nmask = \"lower\"\n\n[[layer]]\nclip = \"aim\"\ntime = 0.5\nmask = \"upper\"\n\n[[layer]]\nclip = \"lean_left\"\ntime = 1.0\nweight = 0.6\nadditive = true\n",
    )
    .unwrap();
    let run = |backend: &str| {
        let out = d.join(format!("{backend}.json"));
        let o = horde(&[
            "pose",
            "builtin:humanoid",
            "--layers",
            layers.to_str().unwrap(),
            "--prop",
            "hand.R=builtin:rifle",
            "--backend",
            backend,
            "--json",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(&out).unwrap()).unwrap()
    };
    let (gpu, cpu) = (run("gpu"), run("cpu"));
    assert!(max_diff(&gpu, &cpu) < 1e-4);
    let l = gpu["layers"].as_array().unwrap();
    assert_eq!(l.len(), 3);
    assert_eq!((l[0]["mask"].as_str(), l[2]["additive"].as_str()), (Some("lower"), Some("lean_left")));
    // Sockets: the built-in's five and the rifle's socket node (GPU = CPU checked above).
    let sockets = gpu["sockets"].as_array().unwrap();
    let names: Vec<&str> = sockets.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["hand.R", "hand.L", "head_top", "back", "carry", "hand.R (builtin:rifle)"]);
    let (a, b) = (&sockets[0]["world"], &sockets[5]["world"]);
    assert!(max_diff(a, b) < 1e-5, "the prop's socket node is its socket");
    // The stack differs from walk alone (the upper body aims).
    let walk = pose_json("builtin:humanoid", "walk", "0.2", "cpu", &d);
    assert!(max_diff(&gpu["meshes"], &walk["meshes"]) > 0.05);
    let bad_dir = scratch("layers-bad");
    let out = bad_dir.join("p.json");
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[[layer]]\nclip = \"walk\"\nmask = \"legs\"\n").unwrap();
    expect_error(
        &["pose", "builtin:humanoid", "--layers", bad.to_str().unwrap(), "--json", out.to_str().unwrap()],
        &["bad.toml:3", "no mask 'legs'"],
        &out,
    );
}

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
