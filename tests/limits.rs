//! Issue 16: every storage-buffer binding stays within the device's maxStorageBufferRange
//! (and maxMemoryAllocationSize), because crowds are split into chunks. On lavapipe the limit
//! is 128 MiB; the default scene's skinned-vertex pool alone is 342,300,000 bytes.
//!
//! - every shipped scene, at its real instance count and resolution, runs one frame with the
//!   validation layer on and not one message (the layer checks every descriptor's range);
//! - under a forced 1 MiB limit (the test hook) the small scene splits into chunks and renders
//!   what the unchunked renderer renders;
//! - GPU = oracle across chunk boundaries is in tests/gpu_oracle.rs (issue16_...).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-limits-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `horde --validate bench [scene] --frames 1 --warmup 1 ...`: its report, after checking it
/// succeeded and printed no validation message.
fn bench_one_frame(scene: Option<&Path>, extra: &[&str], env: &[(&str, &str)], out: &Path) -> Value {
    let json = out.join("bench.json");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_horde"));
    cmd.args(["--validate", "bench"]);
    if let Some(s) = scene {
        cmd.arg(s);
    }
    cmd.args(["--frames", "1", "--warmup", "1", "--json"]).arg(&json).args(extra);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("run horde");
    let err = String::from_utf8_lossy(&o.stderr);
    let label = scene.map(|s| s.display().to_string()).unwrap_or_else(|| "the built-in default scene".into());
    assert!(o.status.success(), "{label}: bench failed: {err}");
    assert!(!err.contains("validation"), "{label}: validation messages: {err}");
    serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap()
}

#[test]
fn issue16_every_shipped_scene_runs_a_frame_without_a_validation_message() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 6, "shipped scenes: {scenes:?}");
    let out = scratch("scenes");
    let mut lines = Vec::new();
    for s in scenes.iter().map(Some).chain([None]) {
        let r = bench_one_frame(s.map(|p| p.as_path()), &[], &[], &out);
        let scene: toml::Value = match s {
            Some(p) => toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap(),
            None => toml::Value::Table(Default::default()),
        };
        // Its real instance count and resolution, not a reduced one.
        if let Some(crowds) = scene.get("crowd").and_then(|c| c.as_array()) {
            let n: i64 = crowds.iter().map(|c| c["count"].as_integer().unwrap()).sum();
            assert_eq!(r["instances"].as_i64().unwrap(), n, "{s:?}");
            let res = scene["resolution"].as_array().unwrap();
            assert_eq!(r["resolution"][0].as_i64(), res[0].as_integer(), "{s:?}");
        }
        let m = &r["memory"];
        lines.push(format!(
            "{}: {} instances, {} chunks, pool {:.0} MiB",
            r["scene"].as_str().unwrap(),
            r["instances"],
            m["chunks"],
            m["skinned_vertices"].as_f64().unwrap() / 1048576.0
        ));
    }
    eprintln!("{}", lines.join("\n"));
}

#[test]
fn issue16_a_small_scene_split_into_chunks_renders_what_one_chunk_renders() {
    let small = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/small.toml");
    let (one, many) = (scratch("one"), scratch("many"));
    let png = |d: &Path| d.join("frame.png").to_string_lossy().into_owned();
    let a = bench_one_frame(Some(&small), &["--png", &png(&one), "--ik", "on"], &[], &one);
    // 50 instances x 116,720 bytes of skinned vertices (5,836 at LOD0 x 20): 1 MiB holds 8, so
    // 7 chunks.
    let per_instance = horde::asset::load("builtin:humanoid").unwrap().vertex_count() * 20;
    let chunks = 50usize.div_ceil(1048576 / per_instance);
    assert_eq!(chunks, 7);
    let b = bench_one_frame(
        Some(&small),
        &["--png", &png(&many), "--ik", "on"],
        &[("HORDE_MAX_STORAGE_BUFFER_RANGE", "1048576")],
        &many,
    );
    assert_eq!(a["memory"]["chunks"], 1);
    assert_eq!(b["memory"]["chunks"], chunks as u64, "{}", b["memory"]);
    assert_eq!(a["lod"]["instances_per_lod"], b["lod"]["instances_per_lod"]);
    assert_eq!(a["lod"]["skinned_vertices"], b["lod"]["skinned_vertices"]);
    assert_eq!(a["cpu_ik"]["instances"], b["cpu_ik"]["instances"]);
    let (ia, ib) = (image::open(png(&one)).unwrap().to_rgba8(), image::open(png(&many)).unwrap().to_rgba8());
    assert_eq!(ia.dimensions(), ib.dimensions());
    let differ = ia.pixels().zip(ib.pixels()).filter(|(p, q)| p != q).count();
    eprintln!("{differ} of {} pixels differ between 1 and 4 chunks", ia.width() * ia.height());
    assert_eq!(differ, 0, "chunking changed {differ} pixels");
}
