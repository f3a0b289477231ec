//! The command line end to end: good runs produce what they say, bad input gives a one-line
//! error naming the file and the problem, a non-zero exit, no panic and no output file.

mod common;

use common::cli::{expect_error, horde, max_diff, scratch};
use std::path::Path;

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
