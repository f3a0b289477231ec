//! Issue 13: `horde stress` modes, each on a tiny scene for seconds. No timing assertions.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-stress-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/small.toml").to_string_lossy().into_owned()
}

fn stress(args: &[&str]) -> (std::process::Output, Value) {
    let d = scratch(&args.join("-").replace(['/', '.'], ""));
    let json = d.join("report.json");
    let o =
        Command::new(env!("CARGO_BIN_EXE_horde")).arg("stress").args(args).arg("--json").arg(&json).output().unwrap();
    let r = std::fs::read(&json).map(|b| serde_json::from_slice(&b).unwrap()).unwrap_or(Value::Null);
    (o, r)
}

#[test]
fn verify_passes_on_a_small_scene_with_every_kind_of_instance() {
    // Thresholds that put the small scene's instances at every LOD at 320x180.
    let (o, r) =
        stress(&["verify", &small(), "--frames", "20", "--every", "10", "--size", "320x180", "--lod-px", "13,10,8"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    assert!(out.lines().last().unwrap().starts_with("PASS: "), "{out}");
    assert_eq!(r["verdict"], "PASS");
    assert_eq!(r["validation"], true, "validation is on by default");
    let v = &r["verify"];
    assert_eq!(v["checks"], 2);
    assert_eq!(v["instances_checked"], 100, "all 50 visible instances, twice: {v}");
    assert!(v["with_ik"].as_u64().unwrap() > 0, "{v}");
    for l in 0..4 {
        assert!(v["per_lod"][l].as_u64().unwrap() > 0, "no instance checked at LOD{l}: {v}");
    }
    assert!(v["vertices_checked"].as_u64().unwrap() > 10_000);
    assert_eq!(v["mismatch_count"], 0);
}

#[test]
fn verify_checks_dqs_near_and_explicit_far_against_their_oracles() {
    // The small scene as a hybrid DQS crowd: instances at LOD0-1 are DQS-skinned, those at
    // LOD2-3 play the bake; each is compared with its own oracle.
    let d = scratch("verify-hybrid");
    let scene = d.join("hybrid.toml");
    let text = std::fs::read_to_string(small()).unwrap() + "skinning = \"dqs\"\nexplicit_from_lod = 2\n";
    std::fs::write(&scene, text).unwrap();
    let (o, r) = stress(&[
        "verify",
        scene.to_str().unwrap(),
        "--frames",
        "10",
        "--every",
        "5",
        "--size",
        "320x180",
        "--lod-px",
        "13,10,8",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let v = &r["verify"];
    for l in 0..4 {
        assert!(v["per_lod"][l].as_u64().unwrap() > 0, "no instance checked at LOD{l}: {v}");
    }
    assert_eq!(v["mismatch_count"], 0, "{v}");
}

#[test]
fn verify_reports_a_palette_corrupted_on_the_gpu() {
    let (o, r) =
        stress(&["verify", &small(), "--frames", "10", "--every", "5", "--size", "160x90", "--test-corrupt-palette"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let last = out.lines().last().unwrap();
    assert!(last.starts_with("FAIL: ") && last.contains("mismatches against the oracle"), "{last}");
    assert!(last.contains("instance 0") && last.contains("frame"), "names the instance and frame: {last}");
    assert_eq!(r["verdict"], "FAIL");
    assert!(r["verify"]["mismatch_count"].as_u64().unwrap() > 0);
}

#[test]
fn soak_of_a_few_seconds_passes_with_flat_memory() {
    let d = scratch("soakplot");
    let plot = d.join("soak.png");
    let (o, r) = stress(&["soak", &small(), "--seconds", "6", "--size", "160x90", "--plot", plot.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let s = &r["soak"];
    assert!(s["samples"].as_array().unwrap().len() >= 5, "{s}");
    assert_eq!(s["device_bytes_start"], s["device_bytes_end"]);
    assert!(s["command_buffers"].as_u64().unwrap() == 2 && s["descriptor_sets"].as_u64().unwrap() > 0);
    assert!(image::open(&plot).unwrap().width() > 100);
}

#[test]
fn soak_fails_on_a_host_leak() {
    // 256 KiB a frame, written so it is resident, never freed: 64 times the bound. (At 64 KiB
    // a frame a six-second run measured anywhere from 15 to 62 KiB: the allocator trimming
    // and reusing a few MiB in a quarter of the run hides that much of a small leak; 256 KiB
    // measured 192 to 254 in six runs.)
    let (o, r) = stress(&["soak", &small(), "--seconds", "6", "--size", "160x90", "--test-leak-kib", "256"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let last = out.lines().last().unwrap();
    assert!(last.starts_with("FAIL: ") && last.contains("host memory grows"), "{last}");
    let g = r["soak"]["second_half_new_high_bytes_per_frame"].as_f64().unwrap();
    assert!(g > 128.0 * 1024.0 && g < 384.0 * 1024.0, "measured {g} bytes/frame for a 256 KiB leak");
}

#[test]
fn stress_rejects_bad_arguments_in_one_line() {
    let (o, _) = stress(&["soak", &small(), "--seconds", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.lines().count() == 1 && err.contains("--seconds"), "{err}");
}

#[test]
fn threads_gives_bit_identical_images_and_poses_for_1_and_2_threads() {
    let (o, r) = stress(&["threads", &small(), "--frames", "4", "--size", "160x90"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let t = &r["threads"];
    let points = t["points"].as_array().unwrap();
    assert!(points.len() >= 2 && points[0]["threads"] == 1 && points[1]["threads"] == 2, "{t}");
    for p in points {
        assert_eq!(p["image_identical"], true, "{p}");
        assert_eq!(p["poses_identical"], true, "{p}");
        assert!(p["frame_median_ms"].as_f64().unwrap() > 0.0);
    }
    assert!(t["instances_dumped"].as_u64().unwrap() > 0);
}

#[test]
fn ramp_finds_a_count_within_the_budget_and_its_curve() {
    let d = scratch("rampplot");
    let plot = d.join("ramp.png");
    let (o, r) = stress(&[
        "ramp",
        &small(),
        "--size",
        "160x90",
        "--budget-ms",
        "25",
        "--frames",
        "3",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let rp = &r["ramp"];
    let curve = rp["curve"].as_array().unwrap();
    assert!(curve.len() >= 2, "{rp}");
    let n: Vec<u64> = curve.iter().map(|p| p["instances"].as_u64().unwrap()).collect();
    assert!(n.windows(2).all(|w| w[0] <= w[1]), "curve sorted by instances: {n:?}");
    // Whatever the speed of the machine: the answer is a measured point within the budget,
    // and every larger measured point is over it.
    let best = rp["largest_within_budget"].as_u64().unwrap();
    for p in curve {
        let (k, ms) = (p["instances"].as_u64().unwrap(), p["frame_median_ms"].as_f64().unwrap());
        if k == best {
            assert!(ms <= 25.0, "{p}");
        }
        if k > best {
            assert!(ms > 25.0, "a larger count within budget was not reported: {p}");
        }
    }
    assert!(image::open(&plot).unwrap().width() > 100);
}

#[test]
fn memory_exhaustion_at_every_allocation_ends_cleanly() {
    // Every allocation a renderer of the small scene makes is made to fail in turn (the test
    // hook); each must end in a one-line out-of-memory error with nothing left allocated and
    // no Vulkan object alive at shutdown (the validation layer reports those at
    // vkDestroyDevice, which fails the run). Before this mode existed, a renderer that failed
    // after its frame slots were made leaked their fences.
    let (o, r) = stress(&["memory", &small(), "--size", "160x90"]);
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out} {err}");
    assert!(!err.contains("validation"), "{err}");
    let m = &r["memory"];
    let k = m["allocations_per_renderer"].as_u64().unwrap();
    assert!(k >= 10, "{m}");
    // Every allocation when there are at most 64, else 48 spread over them.
    let tried = m["failure_points"].as_array().unwrap().len() as u64;
    assert_eq!(tried, if k <= 64 { k } else { 48 }, "{m}");
    let cases = m["cases"].as_array().unwrap();
    assert!(cases.iter().all(|c| c["clean"] == true), "{m}");
    assert!(cases.iter().any(|c| c["outcome"].as_str().unwrap().contains("out of device memory")));
    assert!(cases.iter().any(|c| c["outcome"].as_str().unwrap().contains("coarser LOD")), "the short pool degrades");
    assert!(cases.last().unwrap()["outcome"].as_str().unwrap().contains("--memory-budget"), "{m}");
}

#[test]
fn churn_creates_and_destroys_renderers_and_contexts_without_leaks() {
    let (o, r) = stress(&["churn", &small(), "--seconds", "20"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let c = &r["churn"];
    assert!(c["iterations"].as_u64().unwrap() >= 8 && c["contexts"].as_u64().unwrap() >= 3, "{c}");
    assert!(c["failures"].as_array().unwrap().is_empty(), "{c}");
}

#[test]
fn chaos_runs_random_scenes_and_a_seed_replays_the_same_scene() {
    let (o, r) = stress(&["chaos", "--seed", "7", "--runs", "3"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let runs = r["chaos"]["runs"].as_array().unwrap().clone();
    assert_eq!(runs.len(), 3);
    assert!(runs.iter().map(|x| x["instances_checked"].as_u64().unwrap()).sum::<u64>() > 0);
    // Seed 8 alone is the second scene again: same instances, resolution and checks.
    let (o2, r2) = stress(&["chaos", "--seed", "8", "--runs", "1"]);
    assert!(o2.status.success());
    let again = &r2["chaos"]["runs"][0];
    for k in ["seed", "instances", "resolution", "lod", "ik", "instances_checked"] {
        assert_eq!(again[k], runs[1][k], "{k}: {again} vs {}", runs[1]);
    }
}

#[test]
fn all_runs_every_mode_and_passes_when_each_does() {
    let (o, r) = stress(&["all", &small(), "--size", "160x90", "--minutes", "0.2"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out} {}", String::from_utf8_lossy(&o.stderr));
    let modes: Vec<&str> = r["modes"].as_array().unwrap().iter().map(|m| m["mode"].as_str().unwrap()).collect();
    assert_eq!(modes, ["verify", "soak", "threads", "ramp", "memory", "churn", "chaos"]);
    assert!(
        r["modes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|m| m["passed"] == true && m["verdict"].as_str().unwrap().starts_with("PASS")),
        "{r}"
    );
}
