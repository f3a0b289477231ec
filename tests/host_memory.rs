//! Issue 15: the GPU path must not grow host memory frame after frame. On lavapipe (Mesa
//! 22.3) it grew ~1.1 MB a frame, because the draw shaders branched on uniform-buffer values
//! and lavapipe compiled (and kept) a new inlined variant at every bind (README, lavapipe
//! notes; tools/lvp_inline_leak.rs reproduces it without horde).
//!
//! A memory bound, not a timing: the benchmark samples its own resident set after every
//! measured frame and reports the least-squares slope. Bound: 4 KiB per frame. Justification:
//! measured here (Mesa 22.3.6, 2 vCPUs) the fixed path gives 0.2 KiB/frame over these 1,500
//! frames, run to run; one-off growth (malloc arenas of lavapipe's threads filling, ~4 MiB in
//! the first few hundred frames) is kept out by the 300 warm-up frames, and if one such step
//! fell inside the window it would add at most ~1.5 * 4 MiB / 1500 = 4 KiB to the slope. The
//! leak this pins was 1,100 KiB/frame, 275 times the bound; a leak of 4 KiB a frame is still
//! 14 MB a minute at 60 fps, the smallest growth worth failing a test for.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

const BOUND_BYTES_PER_FRAME: f64 = 4096.0;

#[test]
fn issue15_gpu_path_host_memory_is_flat_over_1500_frames() {
    let dir = std::env::temp_dir().join(format!("horde-hostmem-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("bench.json");
    let scene = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/small.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_horde"))
        .args(["--validate", "bench"])
        .arg(&scene)
        .args(["--warmup", "300", "--frames", "1500", "--ik", "off", "--size", "160x90", "--json"])
        .arg(&json)
        .output()
        .expect("run horde");
    assert!(o.status.success(), "bench failed: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let h = &r["host_memory"];
    let growth = h["growth_bytes_per_frame"].as_f64().unwrap_or_else(|| panic!("no host_memory in the report: {h}"));
    let (start, end, peak) =
        (h["start_bytes"].as_u64().unwrap(), h["final_bytes"].as_u64().unwrap(), h["peak_bytes"].as_u64().unwrap());
    assert_eq!(h["frames"], 1500);
    assert!(start > 0 && end > 0 && peak >= end, "{h}");
    eprintln!(
        "host RSS {:.1} -> {:.1} MiB, growth {:.2} KiB/frame",
        start as f64 / 1048576.0,
        end as f64 / 1048576.0,
        growth / 1024.0
    );
    assert!(
        growth < BOUND_BYTES_PER_FRAME,
        "host memory grows {:.1} KiB per frame on the GPU path (bound {:.1} KiB): RSS {start} -> {end} bytes",
        growth / 1024.0,
        BOUND_BYTES_PER_FRAME / 1024.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
