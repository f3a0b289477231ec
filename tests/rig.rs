//! BVH import and humanoid rig mapping from the command line: `info` and `pose` on motion
//! capture, `rig` on every shared humanoid (and the Fox, which is not one).

mod common;

use std::path::PathBuf;
use std::process::{Command, Output};

fn horde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_horde")).args(args).env("HORDE_VALIDATE", "1").output().expect("run horde")
}

fn bvh(name: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/bvh").join(name);
    assert!(p.is_file(), "test asset missing: looked for {}", p.display());
    p.to_string_lossy().into_owned()
}

const WALK: &str = "cmu_131_01_start_walk_stop.bvh";
const HOP: &str = "cmu_131_03_start_hop_stop.bvh";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-rig-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn one_line_error(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "succeeded: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().filter(|l| !l.trim().is_empty()).count(), 1, "{err}");
    err
}

#[test]
fn info_says_the_units_it_read_a_bvh_in() {
    let o = horde(&["info", &bvh(WALK)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("units: CMU mocap units") && out.contains("detected"), "{out}");
    assert!(out.contains("nodes: 38") && out.contains("cmu_131_01_start_walk_stop  duration 8.275 s"), "{out}");
    let o = horde(&["--bvh-scale", "0.01", "info", &bvh(HOP)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("units: 0.01 m per file unit (--bvh-scale)"), "{out}");
    let e = one_line_error(&horde(&["--bvh-scale", "-1", "info", &bvh(HOP)]));
    assert!(e.contains("--bvh-scale") && e.contains(HOP), "{e}");
}

#[test]
fn a_bvh_poses_its_joints_the_same_on_gpu_and_cpu() {
    let d = scratch("pose");
    let mut joints = Vec::new();
    for backend in ["gpu", "cpu"] {
        let out = d.join(format!("{backend}.json"));
        let o = horde(&["pose", &bvh(WALK), "--time", "3.1", "--backend", backend, "--json", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(v["meshes"].as_array().unwrap().len(), 0);
        joints.push(v["joints"].as_array().unwrap().clone());
    }
    assert_eq!(joints[0].len(), 38);
    // Metres: GPU and CPU FK agree to 0.1 mm (float rounding over a 7-joint chain).
    for (g, c) in joints[0].iter().zip(&joints[1]) {
        for (a, b) in g["world"].as_array().unwrap().iter().zip(c["world"].as_array().unwrap()) {
            assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-4, "{} {a} {b}", g["name"]);
        }
    }
    // The walk has moved the hips away from the start by 3.1 s.
    let hips = |t: &str| {
        let out = d.join("t.json");
        let o = horde(&["pose", &bvh(WALK), "--time", t, "--backend", "cpu", "--json", out.to_str().unwrap()]);
        assert!(o.status.success());
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        let w = v["joints"][0]["world"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
        (w[12], w[13], w[14])
    };
    let (a, b) = (hips("0"), hips("5"));
    let moved = ((a.0 - b.0).powi(2) + (a.2 - b.2).powi(2)).sqrt();
    assert!(moved > 1.0 && moved < 10.0, "hips moved {moved} m in 5 s of walking");
}

#[test]
fn a_bvh_has_no_mesh_to_render_and_bad_files_name_the_line() {
    let d = scratch("bad");
    let png = d.join("out.png");
    let e = one_line_error(&horde(&["render", &bvh(HOP), "--out", png.to_str().unwrap()]));
    assert!(e.contains("has no mesh to render"), "{e}");
    assert!(!png.exists());
    let src = std::fs::read_to_string(bvh(WALK)).unwrap();
    // Frame 3 loses its last value.
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    let f = lines.iter().position(|l| l.starts_with("Frame Time")).unwrap() + 4;
    let cut = lines[f].trim_end().rsplit_once(' ').unwrap().0.to_string();
    lines[f] = cut;
    let bad = d.join("short.bvh");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let json = d.join("p.json");
    let e = one_line_error(&horde(&["pose", bad.to_str().unwrap(), "--time", "0", "--json", json.to_str().unwrap()]));
    assert!(e.contains("short.bvh") && e.contains(&format!("line {}", f + 1)) && e.contains("95 values"), "{e}");
    assert!(!json.exists());
    let e = one_line_error(&horde(&["rig", bad.to_str().unwrap()]));
    assert!(e.contains(&format!("line {}", f + 1)), "{e}");
}

fn rig_json(asset: &str) -> (Output, serde_json::Value) {
    let o = horde(&["rig", asset, "--json", "-"]);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o, v)
}

#[test]
fn rig_maps_every_shared_humanoid_and_refuses_the_fox() {
    let assets = [
        "builtin:humanoid".to_string(),
        common::asset("CesiumMan/CesiumMan.glb"),
        common::asset("RiggedFigure/RiggedFigure.glb"),
        common::asset("Gobot/Gobot.glb"),
        bvh(WALK),
        bvh(HOP),
    ];
    for a in &assets {
        let (o, v) = rig_json(a);
        assert!(o.status.success(), "{a}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(v["humanoid"], true, "{a}");
        assert_eq!(v["missing_required"].as_array().unwrap().len(), 0, "{a}: {v}");
        let bones = v["bones"].as_array().unwrap();
        assert_eq!(bones.len(), 22);
        for b in bones.iter().filter(|b| b["required"] == true) {
            assert!(b["node"].is_string() && b["how"].is_string(), "{a}: {b}");
        }
        assert!(v["confidence"].as_f64().unwrap() > 0.5, "{a}: {}", v["confidence"]);
    }
    // The text table names the bones and the checks.
    let o = horde(&["rig", &bvh(WALK)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("humanoid, confidence") && out.contains("upper_arm.L  LeftShoulder"), "{out}");
    assert!(out.contains("check sides: ok"), "{out}");
    // The Fox: the table, then a one-line error and exit 1.
    let fox = common::asset("Fox/Fox.glb");
    let o = horde(&["rig", &fox]);
    let e = one_line_error(&o);
    assert!(e.contains("Fox.glb: not a humanoid: the spine runs"), "{e}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("check upright: FAILED"));
}

#[test]
fn rig_overrides_come_from_a_file_and_its_errors_name_the_line() {
    let d = scratch("override");
    let f = d.join("map.toml");
    std::fs::write(&f, "[bones]\n\"toes.L\" = \"\"\n").unwrap();
    let cm = common::asset("CesiumMan/CesiumMan.glb");
    let o = horde(&["rig", &cm, "--rig", f.to_str().unwrap(), "--json", "-"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let toes = v["bones"].as_array().unwrap().iter().find(|b| b["bone"] == "toes.L").unwrap().clone();
    assert!(toes["node"].is_null(), "{toes}");
    std::fs::write(&f, "[bones]\nhips = \"pelvis\"\n").unwrap();
    let e = one_line_error(&horde(&["rig", &cm, "--rig", f.to_str().unwrap()]));
    assert!(e.contains("map.toml: line 2: hips = \"pelvis\": no node of that name"), "{e}");
}

#[test]
fn retarget_writes_a_glb_that_imports_and_poses_the_same_on_gpu_and_cpu() {
    let d = scratch("retarget");
    let out = d.join("cesium_walk.glb");
    let report = d.join("report.json");
    let cm = common::asset("CesiumMan/CesiumMan.glb");
    let o = horde(&["retarget", &bvh(WALK), &cm, "--out", out.to_str().unwrap(), "--report", report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("adjusted+cleanup"), "{table}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let v = r["clips"][0]["variants"].as_array().unwrap();
    assert_eq!(v.len(), 3);
    // Cleanup plants the feet: less sliding than without; adjusted beats naive on the paths.
    assert!(v[2]["sliding_p95"].as_f64() < v[1]["sliding_p95"].as_f64(), "{v:?}");
    assert!(v[1]["effector_error_mean"].as_f64() < v[0]["effector_error_mean"].as_f64(), "{v:?}");
    // The output is a glTF horde imports, with the new clip named after the source.
    let clip = "cmu_131_01_start_walk_stop@cmu_131_01_start_walk_stop.bvh";
    let o = horde(&["info", out.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains(clip));
    let mut poses = Vec::new();
    for backend in ["gpu", "cpu"] {
        let j = d.join(format!("{backend}.json"));
        let o = horde(&[
            "pose",
            out.to_str().unwrap(),
            "--clip",
            clip,
            "--time",
            "4.2",
            "--backend",
            backend,
            "--json",
            j.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap();
        poses.push(
            v["meshes"][0]["positions"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>(),
        );
    }
    assert_eq!(poses[0].len(), poses[1].len());
    // Skinned positions in metres: GPU and CPU within 0.1 mm (the oracle tests' bound).
    let worst = poses[0].iter().zip(&poses[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "GPU and CPU differ by {worst} m");
}

#[test]
fn retarget_refuses_what_it_cannot_do_in_one_line_and_writes_nothing() {
    let d = scratch("retarget-bad");
    let out = d.join("out.glb");
    let o = out.to_str().unwrap();
    let fox = common::asset("Fox/Fox.glb");
    for (args, needle) in [
        (vec!["retarget", &bvh(WALK), fox.as_str(), "--out", o], "not a humanoid"),
        (vec!["retarget", &bvh(WALK), "builtin:humanoid", "--clip", "dance", "--out", o], "no clip 'dance'"),
        (vec!["retarget", &bvh(WALK), "builtin:humanoid", "--out", "/tmp/x.gltf"], "binary glTF"),
        (vec!["retarget", "/nonexistent.bvh", "builtin:humanoid", "--out", o], "/nonexistent.bvh"),
    ] {
        let e = one_line_error(&horde(&args));
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!out.exists());
    }
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
}

#[test]
fn a_cesium_man_crowd_gets_foot_ik_and_a_measured_walk_speed() {
    let d = scratch("cesium-scene");
    let scene = d.join("cesium.toml");
    let cm = common::asset("CesiumMan/CesiumMan.glb");
    std::fs::write(
        &scene,
        format!(
            "name = \"cesium\"\nresolution = [320, 180]\nframes = 3\nwarmup = 2\n[camera]\nauto = true\n\
             [terrain]\nsize = 30.0\nresolution = 16\nheight = 1.0\nhills = 10.0\n\
             [[crowd]]\ncharacter = \"{cm}\"\ncount = 30\nplacement = \"disc\"\nspacing = 2.0\nspeed = [0.6, 1.0]\n\
             [crowd.clips]\nidle = {{ name = \"#0\" }}\nwalk = {{ name = \"#0\", speed = \"auto\" }}\n"
        ),
    )
    .unwrap();
    let json = d.join("bench.json");
    let o = horde(&["bench", scene.to_str().unwrap(), "--ik", "on", "--json", json.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("no foot IK"), "{err}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["cpu_ik"]["enabled"], true);
    assert!(r["cpu_ik"]["instances"].as_f64().unwrap() > 0.0, "{}", r["cpu_ik"]);
    // The Fox has no humanoid rig: it runs without IK and says so once.
    let fox = common::asset("Fox/Fox.glb");
    std::fs::write(
        &scene,
        format!(
            "name = \"fox\"\nresolution = [320, 180]\nframes = 3\nwarmup = 2\n[camera]\nauto = true\n\
             [[crowd]]\ncharacter = \"{fox}\"\ncount = 10\nscale = 0.01\nfeet = [\"b_LeftFoot02_018\", \"b_RightFoot02_022\"]\n\
             [crowd.clips]\nidle = {{ name = \"Survey\" }}\nwalk = {{ name = \"Walk\", speed = 0.9 }}\n"
        ),
    )
    .unwrap();
    let o = horde(&["bench", scene.to_str().unwrap(), "--ik", "on", "--json", json.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("no foot IK").count(), 1, "{err}");
    assert!(err.contains("not a humanoid"), "{err}");
}

#[test]
fn a_scene_takes_its_walk_from_a_bvh_retargeted_on_load() {
    let d = scratch("bvh-scene");
    let scene = d.join("mocap.toml");
    std::fs::write(
        &scene,
        format!(
            "name = \"mocap\"\nresolution = [320, 180]\nframes = 3\nwarmup = 2\n[camera]\nauto = true\n\
             [[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 20\nplacement = \"disc\"\nspacing = 2.0\nspeed = [0.3, 0.6]\n\
             [crowd.clips]\nwalk = {{ file = \"{}\", clip = \"#0\" }}\n",
            bvh(WALK)
        ),
    )
    .unwrap();
    let json = d.join("bench.json");
    let o = horde(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["instances"], 20);
    // A missing file and a clip without a file are file:line errors.
    std::fs::write(
        &scene,
        "[[crowd]]\ncharacter = \"builtin:humanoid\"\n[crowd.clips]\nwalk = { file = \"nope.bvh\" }\n",
    )
    .unwrap();
    let e = one_line_error(&horde(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()]));
    assert!(e.contains("mocap.toml:4") && e.contains("clips.walk.file") && e.contains("nope.bvh"), "{e}");
    // The Fox cannot take a humanoid's clip.
    let fox = common::asset("Fox/Fox.glb");
    std::fs::write(
        &scene,
        format!(
            "[[crowd]]\ncharacter = \"{fox}\"\nscale = 0.01\n[crowd.clips]\nidle = {{ name = \"Survey\" }}\nwalk = {{ file = \"{}\" }}\n",
            bvh(WALK)
        ),
    )
    .unwrap();
    let e = one_line_error(&horde(&["bench", scene.to_str().unwrap(), "--json", json.to_str().unwrap()]));
    assert!(e.contains("not a humanoid"), "{e}");
}

/// The bench's foot-sliding measure (600 frames, 40 agents) of the first crowd of `scene`.
fn fox_sliding(scene: horde::crowd::scene::Scene) -> (horde::crowd::FootSlideStats, horde::crowd::CrowdDesc) {
    let run = horde::runtime::SceneRun::new(scene).unwrap_or_else(|e| panic!("{e}"));
    let desc = run.scene.crowds[0].clone();
    let st = horde::crowd::measure_foot_sliding(
        &run.models[0],
        &desc,
        run.crowds[0].actions(),
        &run.terrain,
        600,
        run.scene.time_step,
        40,
    )
    .unwrap();
    (st, desc)
}

#[test]
fn the_shipped_fox_scene_measures_its_speeds_finds_its_paws_and_plants_them() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fox.toml");
    let scene = horde::runtime::load_scene(Some(&path)).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.crowds[0].feet.is_empty() && scene.crowds[0].clips.walk.speed.is_none(), "fox.toml is auto");
    assert!(scene.crowds[0].clips.run.speed.is_none() && scene.crowds[0].clips.run.phase.is_none());
    let (auto, desc) = fox_sliding(scene.clone());
    assert_eq!(desc.feet, ["b_RightHand_08", "b_LeftHand_011", "b_LeftFoot02_018", "b_RightFoot02_022"]);
    let (walk, run) = (desc.clips.walk.speed.unwrap(), desc.clips.run.speed.unwrap());
    assert!((0.9..1.2).contains(&walk) && (1.6..2.4).contains(&run), "measured walk {walk}, run {run} m/s");
    // The same crowd with the speeds typed before they were measured (0.9 and 3.5 m/s),
    // watched on the same four paws.
    // Typed speeds this far apart need a wider band: a file:line error says how wide.
    let mut narrow = scene.clone();
    narrow.crowds[0].clips.walk.speed = Some(0.9);
    narrow.crowds[0].clips.run.speed = Some(3.5);
    let e = horde::runtime::SceneRun::new(narrow).err().expect("band too narrow").to_string();
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text.lines().position(|l| l.starts_with("gait_blend")).unwrap() + 1;
    let at = format!("fox.toml:{line}: crowd.clips.gait_blend: 0.3:");
    assert!(e.contains(&at) && e.contains("use at least 0.31"), "{e}");
    let mut typed = scene;
    typed.crowds[0].feet = desc.feet.clone();
    typed.crowds[0].clips.walk.speed = Some(0.9);
    typed.crowds[0].clips.run.speed = Some(3.5);
    typed.crowds[0].clips.run.phase = Some(0.0);
    typed.crowds[0].clips.gait_blend = 1.0;
    let (by_hand, _) = fox_sliding(typed);
    eprintln!("fox sliding p95: measured + planted {:.3} m/s, typed {:.3}", auto.p95_mps, by_hand.p95_mps);
    // Issue 11's bound: 0.15 m/s (measured here 0.124).
    assert!(auto.planted_samples > 1000, "{auto:?}");
    assert!(auto.p95_mps <= 0.15 && auto.p95_mps < 0.5 * by_hand.p95_mps, "auto {auto:?}, typed {by_hand:?}");
}

#[test]
fn a_scene_crowd_takes_its_rig_mapping_from_a_file() {
    let d = scratch("crowd-rig");
    let scene = d.join("cesium.toml");
    let map = d.join("map.toml");
    let cm = common::asset("CesiumMan/CesiumMan.glb");
    let write = |rig: &str| {
        std::fs::write(
            &scene,
            format!(
                "name = \"cesium\"\nresolution = [320, 180]\nframes = 2\nwarmup = 1\n[camera]\nauto = true\n\
                 [[crowd]]\ncharacter = \"{cm}\"\ncount = 8\nplacement = \"disc\"\nspacing = 2.0\nspeed = [0.6, 1.0]\n{rig}\n\
                 [crowd.clips]\nidle = {{ name = \"#0\" }}\nwalk = {{ name = \"#0\", speed = 0.9 }}\n"
            ),
        )
        .unwrap();
    };
    let json = d.join("bench.json");
    let bench = || horde(&["bench", scene.to_str().unwrap(), "--ik", "on", "--json", json.to_str().unwrap()]);
    // Unmapping a left foot takes the crowd's IK away: said once, and it runs without.
    std::fs::write(&map, "[bones]\n\"foot.L\" = \"\"\n").unwrap();
    write("rig = \"map.toml\"");
    let o = bench();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("no foot IK").count(), 1, "{err}");
    assert!(err.contains("foot.L"), "{err}");
    // Without the file the same crowd has IK.
    write("");
    let o = bench();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("no foot IK"), "{err}");
    // A bad line in the file names the file and line; a missing file names the scene's key.
    std::fs::write(&map, "[bones]\nhips = \"pelvis\"\n").unwrap();
    write("rig = \"map.toml\"");
    let e = one_line_error(&bench());
    assert!(e.contains("map.toml: line 2") && e.contains("no node of that name"), "{e}");
    write("rig = \"nope.toml\"");
    let e = one_line_error(&bench());
    assert!(e.contains("cesium.toml:") && e.contains("crowd.rig") && e.contains("nope.toml"), "{e}");
}
