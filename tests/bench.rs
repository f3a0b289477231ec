//! The benchmark end to end on a tiny scene: every documented report key is there with sane
//! values, the images are written, and a scene that does not fit fails before allocating.
//! No timing assertions: speed is the benchmark's business, not the tests'.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn horde(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_horde")).args(args).env("HORDE_VALIDATE", "1").output().expect("run horde")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-bench-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scene(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).to_string_lossy().into_owned()
}

fn assert_stats(v: &Value, what: &str) {
    for k in ["median_ms", "p95_ms", "min_ms", "max_ms"] {
        let x = v[k].as_f64().unwrap_or_else(|| panic!("{what}.{k} missing in {v}"));
        assert!(x.is_finite() && x >= 0.0, "{what}.{k} = {x}");
    }
    let (min, med, p95, max) = (
        v["min_ms"].as_f64().unwrap(),
        v["median_ms"].as_f64().unwrap(),
        v["p95_ms"].as_f64().unwrap(),
        v["max_ms"].as_f64().unwrap(),
    );
    assert!(min <= med && med <= p95 && p95 <= max, "{what}: min {min} <= median {med} <= p95 {p95} <= max {max}");
}

#[test]
fn tiny_benchmark_report_has_every_documented_key() {
    let d = scratch("tiny");
    let (json, png, plot) = (d.join("bench.json"), d.join("frame.png"), d.join("sweep.png"));
    let o = horde(&[
        "bench",
        &scene("small.toml"),
        "--instances",
        "50",
        "--frames",
        "5",
        "--warmup",
        "1",
        "--size",
        "320x180",
        "--backend",
        "both",
        "--sweep",
        "10,30",
        "--sweep-frames",
        "2",
        "--json",
        json.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "bench failed: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(r["device"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(r["driver"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(r["vulkan"].as_str().is_some_and(|s| s.starts_with("1.")));
    assert!(r["cpu_model"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(r["scene"].as_str().unwrap().ends_with("small.toml"));
    assert_eq!(r["instances"], 50);
    assert_eq!(r["frames"], 5);
    assert_eq!(r["terrain_m"], 40.0, "small.toml's terrain, which holds its 50 agents");
    assert_eq!(r["resolution"], serde_json::json!([320, 180]));
    for p in ["cull", "sample", "fk", "skin", "draw"] {
        assert_stats(&r["passes"][p], &format!("passes.{p}"));
        assert!(r["passes"][p]["median_ms"].as_f64().unwrap() > 0.0, "pass {p} took no time");
    }
    assert_stats(&r["gpu_total"], "gpu_total");
    assert_stats(&r["frame_wall"], "frame_wall");
    assert!(r["frame_ms"]["median"].as_f64().unwrap() > 0.0);
    assert!(r["frame_ms"]["p95"].as_f64().unwrap() >= r["frame_ms"]["median"].as_f64().unwrap());
    assert_stats(&r["cpu_crowd_update"], "cpu_crowd_update");
    assert_stats(&r["cpu_instance_upload"], "cpu_instance_upload");
    assert!(r["cpu_instance_upload"]["median_ms"].as_f64().unwrap() > 0.0, "no upload time was measured");
    // IK is on by default for instances near the camera: the small scene's view has some.
    let ik = &r["cpu_ik"];
    assert_eq!(ik["enabled"], true);
    assert!(ik["instances"].as_f64().unwrap() > 0.0, "no instance was in IK range: {ik}");
    assert!(ik["median_ms"].as_f64().unwrap() > 0.0 && ik["per_instance_us"].as_f64().unwrap() > 0.0);
    let cpu = &r["cpu"];
    for s in ["sample", "fk", "skin"] {
        assert_stats(&cpu["stages"][s], &format!("cpu.stages.{s}"));
        assert!(cpu["gpu_over_cpu"][s].as_f64().unwrap() > 0.0);
    }
    assert!(cpu["threads"].as_u64().unwrap() >= 1);
    let m = &r["memory"];
    let parts: u64 = ["character", "per_frame", "skinned_vertices", "impostors", "targets"]
        .iter()
        .map(|k| m[k].as_u64().unwrap())
        .sum();
    // Scenes draw far instances as impostors by default: the built-in's atlas is on the device.
    assert!(m["impostors"].as_u64().unwrap() > 1 << 20, "impostor atlas: {m}");
    assert_eq!(r["far"], "impostors");
    assert!(r["impostor_atlas"]["bytes"].as_u64().unwrap() > 1 << 20);
    assert_eq!(parts, m["total"].as_u64().unwrap());
    // The pool: 50 instances x 5,836 vertices (LOD0, the built-in with its face) x 20 bytes.
    assert_eq!(m["skinned_vertices"].as_u64().unwrap(), 50 * 5836 * 20);
    let hm = &r["host_memory"];
    for k in ["start_bytes", "final_bytes", "peak_bytes"] {
        assert!(hm[k].as_u64().is_some_and(|b| b > 1 << 20), "host_memory.{k}: {hm}");
    }
    assert!(hm["growth_bytes_per_frame"].as_f64().is_some_and(f64::is_finite), "{hm}");
    assert_eq!(hm["frames"], 5);
    let lod = &r["lod"];
    let per_lod: f64 = lod["instances_per_lod"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
    let culled = lod["culled"].as_f64().unwrap();
    let impostors = lod["impostors"].as_f64().unwrap();
    assert!(
        (per_lod + impostors + culled + lod["dropped"].as_f64().unwrap() - 50.0).abs() < 1e-6,
        "instances per LOD {per_lod} + impostors {impostors} + culled {culled} != 50"
    );
    assert!(lod["impostor_px"].as_f64().unwrap() > 0.0);
    // At 320x180 most of the small scene is at or below the impostor size (22 px); what is
    // drawn as a mesh was skinned.
    assert!(impostors > 0.0, "no impostors at 320x180");
    assert_eq!(lod["skinned_vertices"].as_f64().unwrap() > 0.0, per_lod > 0.0, "{lod}");
    assert_eq!(lod["levels"].as_array().unwrap().len(), 4);
    let fs = &r["foot_sliding"];
    assert!(fs["planted_samples"].as_u64().unwrap() > 0);
    assert!(fs["median_mps"].as_f64().unwrap() < 0.1, "median foot sliding {}", fs["median_mps"]);
    let sweep = r["sweep"].as_array().unwrap();
    assert_eq!(sweep.len(), 2);
    assert_eq!(sweep[0]["instances"], 10);
    assert_eq!(sweep[1]["instances"], 30);
    for p in sweep {
        assert_eq!(p["terrain_m"], 40.0);
        assert_stats(&p["passes"]["skin"], "sweep.passes.skin");
        assert!(p["memory"]["total"].as_u64().unwrap() > 0);
    }
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (320, 180));
    let plot_img = image::open(&plot).unwrap();
    assert!(plot_img.width() > 100);
}

#[test]
fn scene_that_does_not_fit_fails_before_allocating() {
    let d = scratch("budget");
    let json = d.join("bench.json");
    let o = horde(&[
        "bench",
        &scene("small.toml"),
        "--instances",
        "20000",
        "--memory-budget",
        "64",
        "--json",
        json.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("20000 instances") && err.contains("MiB") && err.contains("--memory-budget"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!json.exists());
}

#[test]
fn twenty_thousand_instances_fit_in_4_gib() {
    // The estimate the benchmark checks before allocating, at 1280x720 (issue 3, section 6).
    let mut scene = horde::crowd::default_scene();
    horde::runtime::set_total_instances(&mut scene, 20_000);
    let run = horde::runtime::SceneRun::new(scene).unwrap();
    for opts in [horde::frame::CullOptions::default(), horde::frame::CullOptions::off()] {
        // Chunked as on lavapipe (maxStorageBufferRange 128 MiB).
        let m = horde::frame::estimate_memory(&run.characters(), 1280, 720, &opts, 128 << 20).unwrap();
        assert!(m.total() < 4 << 30, "20,000 instances need {} bytes ({opts:?})", m.total());
    }
}

#[test]
fn bad_scene_file_names_file_line_and_key() {
    let d = scratch("badscene");
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 10\nspeeed = [1, 2]\n")
        .unwrap();
    let o = horde(&["bench", bad.to_str().unwrap(), "--frames", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("bad.toml:5") && err.contains("speeed"), "{err}");
    assert_eq!(err.lines().filter(|l| !l.trim().is_empty()).count(), 1, "{err}");
}

#[test]
fn lod_and_ik_comparisons_report_their_keys() {
    let d = scratch("compare");
    let json = d.join("bench.json");
    let o = horde(&[
        "bench",
        &scene("small.toml"),
        "--instances",
        "40",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--lod",
        "compare",
        "--ik",
        "compare",
        "--ik-sweep",
        "0,8",
        "--sweep-frames",
        "2",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "bench failed: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let off = &r["lod_off"];
    assert_eq!(off["lod"]["lod_selection"], false);
    assert_eq!(off["lod"]["instances_per_lod"][0].as_f64().unwrap(), 40.0, "LOD off draws all at LOD0");
    assert!(r["lod_speedup"].as_f64().unwrap() > 0.0);
    let ov = &r["ik_overlap"];
    for k in ["frame_with_ik_ms", "frame_without_ik_ms", "ik_ms", "overlap"] {
        assert!(ov[k].as_f64().is_some_and(f64::is_finite), "ik_overlap.{k}: {ov}");
    }
    let sweep = r["ik_sweep"].as_array().unwrap();
    assert_eq!(sweep.len(), 2);
    assert_eq!(sweep[0]["instances"].as_f64().unwrap(), 0.0);
    assert!(sweep[1]["instances"].as_f64().unwrap() <= 8.0);
    let anim = r["animation_lod"].as_array().unwrap();
    assert_eq!(anim.len(), 2, "errors for every 2nd and every 4th frame");
    assert!(anim[1]["mean_m"].as_f64().unwrap() >= anim[0]["mean_m"].as_f64().unwrap(), "staler poses err more");
}

#[test]
fn far_compare_runs_impostors_then_meshes() {
    let d = scratch("far");
    let json = d.join("bench.json");
    let args = ["bench", &scene("small.toml"), "--frames", "2", "--warmup", "1", "--size", "320x180", "--ik", "off"];
    let o = horde(&[&args[..], &["--far", "compare", "--json", json.to_str().unwrap()]].concat());
    assert!(o.status.success(), "bench failed: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let placed = |lod: &Value| {
        let per: f64 = lod["instances_per_lod"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
        per + lod["impostors"].as_f64().unwrap() + lod["culled"].as_f64().unwrap()
    };
    assert_eq!(r["far"], "impostors");
    assert!(r["lod"]["impostors"].as_f64().unwrap() > 0.0, "no impostors in the main run: {}", r["lod"]);
    let f = &r["far_compare"];
    assert_eq!(f["mesh"]["lod"]["impostors"].as_f64().unwrap(), 0.0, "the mesh run drew impostors");
    assert_eq!(placed(&f["mesh"]["lod"]), placed(&r["lod"]), "both runs place every instance");
    assert_eq!(f["mesh"]["memory"]["impostors"], 0);
    let ratio = f["frame_ratio"].as_f64().unwrap();
    let want = f["mesh"]["frame_wall"]["median_ms"].as_f64().unwrap() / r["frame_wall"]["median_ms"].as_f64().unwrap();
    assert!((ratio - want).abs() < 1e-9 && f["pass_ratio"]["draw"].as_f64().unwrap() > 0.0, "{f}");
    // --far compare needs LOD selection; --far mesh draws no impostors and loads no atlas.
    let e = horde(&[&args[..], &["--far", "compare", "--lod", "off"]].concat());
    assert!(!e.status.success() && String::from_utf8_lossy(&e.stderr).contains("--far compare needs LOD"));
    let o = horde(&[&args[..], &["--far", "mesh", "--json", json.to_str().unwrap()]].concat());
    assert!(o.status.success(), "bench failed: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!((r["far"].as_str(), r["lod"]["impostors"].as_f64()), (Some("mesh"), Some(0.0)));
    assert!(r.get("impostor_atlas").is_none() && r.get("far_compare").is_none());
}

#[test]
fn skinning_compare_reports_lbs_dqs_and_hybrid_explicit() {
    let d = scratch("skinning");
    let json = d.join("bench.json");
    let o = horde(&[
        "bench",
        &scene("small.toml"),
        "--instances",
        "60",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--size",
        "320x180",
        "--skinning",
        "compare",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let c = r["skinning_compare"].as_array().unwrap();
    let modes: Vec<&str> = c.iter().map(|p| p["mode"].as_str().unwrap()).collect();
    assert_eq!(modes, ["lbs", "dqs", "lbs, explicit from LOD2"]);
    assert_eq!(r["skinning"][0], "lbs");
    for p in c {
        for k in [
            "skin_ms",
            "sample_fk_ms",
            "gpu_total_ms",
            "frame_ms",
            "frame_ratio",
            "skinned_vertices",
            "worst_vs_lbs_mm",
        ] {
            let x = p[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {p}"));
            assert!(x.is_finite() && x >= 0.0, "{k} = {x}");
        }
    }
    for p in c {
        for pass in ["cull", "sample", "fk", "skin", "draw"] {
            assert!(p["passes"][pass].as_f64().is_some_and(|x| x >= 0.0), "passes.{pass} in {p}");
        }
    }
    assert_eq!(c[0]["memory"]["vertex_animation"], 0);
    assert!(c[2]["memory"]["vertex_animation"].as_u64().unwrap() > 1 << 20, "the hybrid run holds the bake");
    assert!(c[1]["worst_vs_lbs_mm"].as_f64().unwrap() > 0.1, "DQS moves vertices LBS does not");
}

#[test]
fn explicit_bake_over_the_memory_budget_is_refused_before_allocating() {
    // A budget the skeletal run fits in and the explicit run does not: the refusal must come
    // from the bake, named, and nothing may be written.
    use horde::runtime::{load_scene, set_total_instances, SceneRun};
    let path = PathBuf::from(scene("small.toml"));
    let mut sc = load_scene(Some(&path)).unwrap();
    set_total_instances(&mut sc, 20);
    sc.crowds.iter_mut().for_each(|c| c.skinning = horde::frame::SkinningMode::Explicit);
    let run = SceneRun::new(sc).unwrap();
    let opts = horde::frame::CullOptions::default();
    let m = horde::frame::estimate_memory(&run.characters(), 320, 180, &opts, 128 << 20).unwrap();
    assert!(m.vertex_animation > 4 << 20, "{m:?}");
    let budget_mib = (m.total() - m.vertex_animation / 2) >> 20;
    let d = scratch("explicit-budget");
    let json = d.join("bench.json");
    let budget = budget_mib.to_string();
    let args = ["bench", &scene("small.toml"), "--instances", "20", "--frames", "1", "--size", "320x180"];
    let more = ["--skinning", "explicit", "--memory-budget", &budget, "--json", json.to_str().unwrap()];
    let o = horde(&[&args[..], &more[..]].concat());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("vertex animation") && err.contains("over the budget"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!json.exists());
    // The same budget is enough without the bake.
    let o = horde(&[&args[..], &["--skinning", "lbs", "--memory-budget", &budget][..]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn more_instances_than_the_terrain_holds_grow_it_with_a_note() {
    // small.toml: 50 agents on a 40 m terrain; 2,000 at its spacing need about 100 m.
    let d = scratch("fit-terrain");
    let json = d.join("bench.json");
    let args = ["bench", &scene("small.toml"), "--instances", "2000", "--frames", "1", "--size", "64x36"];
    let o = horde(&[&args[..], &["--json", json.to_str().unwrap()][..]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("note: --instances 2000: terrain.size 40 -> "), "{err}");
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let side = r["terrain_m"].as_f64().unwrap();
    assert!(side > 90.0 && side < 130.0, "terrain {side} m");
}
