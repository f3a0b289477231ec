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

/// A GLB's JSON and BIN chunks.
fn glb_chunks(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let jlen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&bytes[20..20 + jlen]).unwrap();
    let bin_start = 20 + jlen + 8;
    (json, bytes[bin_start..].to_vec())
}

fn glb_pack(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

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
