//! `horde lipsync` end to end: espeak-ng speaks a sentence (audio and timing from one
//! synthesis), the clip lasts as long as the WAV within one frame; phoneme files and the
//! amplitude fallback through the command line; bad input gives one-line errors.
//!
//! espeak-ng is required (tools/setup-vulkan.sh installs it): without it these tests fail
//! with horde's message saying where the library was looked for; they do not skip.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn horde(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_horde"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run horde")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-lipsync-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(args: &[&str]) -> String {
    let o = horde(args, &[]);
    assert!(o.status.success(), "horde {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// Samples and rate of a mono 16-bit WAV with the canonical 44-byte header (what horde
/// writes), read independently of horde's reader.
fn wav_seconds(p: &Path) -> f64 {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[0..4], b"RIFF");
    assert_eq!(&b[8..16], b"WAVEfmt ");
    assert_eq!(u16::from_le_bytes([b[20], b[21]]), 1, "PCM");
    assert_eq!(u16::from_le_bytes([b[22], b[23]]), 1, "mono");
    let rate = u32::from_le_bytes(b[24..28].try_into().unwrap());
    assert_eq!(rate, 22_050, "espeak-ng's rate");
    assert_eq!(&b[36..40], b"data");
    let len = u32::from_le_bytes(b[40..44].try_into().unwrap()) as usize;
    assert_eq!(len, b.len() - 44);
    (len / 2) as f64 / rate as f64
}

#[test]
fn espeak_sentence_clip_matches_wav_length() {
    let d = scratch("espeak");
    let (out, wav) = (d.join("line.json"), d.join("line.wav"));
    let fps = 30.0;
    ok(&[
        "lipsync",
        "--text",
        "The quick brown fox jumps over the lazy dog.",
        "--out",
        out.to_str().unwrap(),
        "--wav-out",
        wav.to_str().unwrap(),
        "--fps",
        "30",
    ]);
    let secs = wav_seconds(&wav);
    let j = read_json(&out);
    let duration = j["duration"].as_f64().unwrap();
    assert!(secs > 1.0 && secs < 6.0, "a nine-word sentence: {secs} s");
    assert!((duration - secs).abs() <= 1.0 / fps, "clip {duration} s vs WAV {secs} s");
    let times: Vec<f64> = j["times"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
    assert!((times.last().unwrap() - duration).abs() < 1e-9);
    // One key a frame at least.
    assert!(times.len() as f64 >= (secs * fps).floor());
    // The visemes tile the clip, and the sentence's sounds are there: b/m/p close (brown,
    // jumps), "over" and "fox" round, f/v, th (the).
    let keys = j["visemes"].as_array().unwrap();
    let mut at = 0.0;
    for k in keys {
        assert!((k["start"].as_f64().unwrap() - at).abs() < 1e-9, "keys do not tile: {k}");
        at = k["end"].as_f64().unwrap();
    }
    assert!((at - duration).abs() < 1e-9);
    let shown: Vec<&str> = keys.iter().map(|k| k["viseme"].as_str().unwrap()).collect();
    for v in ["PP", "FF", "TH", "oh", "kk", "SS", "aa"] {
        assert!(shown.contains(&v), "no {v} in {shown:?}");
    }
    // The jaw moves: somewhere open, and shut at a bilabial's core.
    let jaw = j["names"].as_array().unwrap().iter().position(|n| n == "jaw_drop").unwrap();
    let w: Vec<f64> = j["weights"].as_array().unwrap().iter().map(|r| r[jaw].as_f64().unwrap()).collect();
    assert!(w.iter().cloned().fold(0.0, f64::max) > 0.4);
    assert!(w.iter().filter(|&&x| x == 0.0).count() > 2);
}

#[test]
fn missing_espeak_library_says_what_to_install_and_where_it_looked() {
    let d = scratch("noespeak");
    let out = d.join("x.json");
    let o = horde(
        &["lipsync", "--text", "hello", "--out", out.to_str().unwrap()],
        &[("HORDE_ESPEAK_LIB", "/nonexistent/libespeak-ng.so.1")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("espeak-ng not found: install espeak-ng (apt-get install espeak-ng libespeak-ng-dev)"),
        "{err}"
    );
    assert!(err.contains("/nonexistent/libespeak-ng.so.1"), "{err}");
    assert!(!out.exists());
}

#[test]
fn phoneme_file_and_papagayo_through_the_command_line() {
    let d = scratch("files");
    let out = d.join("moon.json");
    ok(&["lipsync", "--phonemes", "tests/data/lipsync/moon_pie.txt", "--out", out.to_str().unwrap(), "--fps", "24"]);
    let j = read_json(&out);
    assert!((j["duration"].as_f64().unwrap() - 1.7).abs() < 1e-9);
    assert_eq!(j["visemes"].as_array().unwrap().len(), 12);
    let dat = d.join("hello.json");
    ok(&["lipsync", "--phonemes", "tests/data/lipsync/hello.dat", "--out", dat.to_str().unwrap()]);
    let j = read_json(&dat);
    assert!((j["duration"].as_f64().unwrap() - 16.0 / 24.0).abs() < 1e-9);
    let shown: Vec<&str> = j["visemes"].as_array().unwrap().iter().map(|k| k["viseme"].as_str().unwrap()).collect();
    assert_eq!(shown, ["sil", "E", "nn", "oh", "sil"]);
    // A map renames the channels.
    let map = d.join("map.toml");
    std::fs::write(&map, "[targets]\njaw_drop = \"jawOpen\"\nlip_pucker = \"mouthPucker\"\n").unwrap();
    let mapped = d.join("mapped.json");
    ok(&[
        "lipsync",
        "--phonemes",
        "tests/data/lipsync/hello.dat",
        "--map",
        map.to_str().unwrap(),
        "--out",
        mapped.to_str().unwrap(),
    ]);
    assert_eq!(read_json(&mapped)["names"], serde_json::json!(["mouthPucker", "jawOpen"]));
}

#[test]
fn wav_alone_is_the_amplitude_fallback() {
    let d = scratch("fallback");
    let wav = d.join("tone.wav");
    // 0.5 s of silence then 0.5 s of a 300 Hz tone, 8 kHz mono 16-bit.
    let mut b = Vec::new();
    let n = 8000u32;
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + n * 2).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&[16, 0, 0, 0, 1, 0, 1, 0]);
    b.extend_from_slice(&8000u32.to_le_bytes());
    b.extend_from_slice(&16000u32.to_le_bytes());
    b.extend_from_slice(&[2, 0, 16, 0]);
    b.extend_from_slice(b"data");
    b.extend_from_slice(&(n * 2).to_le_bytes());
    for i in 0..n {
        let s = if i < 4000 { 0.0 } else { (i as f64 / 8000.0 * 300.0 * std::f64::consts::TAU).sin() * 12000.0 };
        b.extend_from_slice(&(s as i16).to_le_bytes());
    }
    std::fs::write(&wav, &b).unwrap();
    let out = d.join("fb.json");
    let o = horde(&["lipsync", "--wav", wav.to_str().unwrap(), "--out", out.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fallback"));
    let j = read_json(&out);
    assert!(j["source"].as_str().unwrap().contains("fallback"));
    assert!((j["duration"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    let jaw = j["names"].as_array().unwrap().iter().position(|n| n == "jaw_drop").unwrap();
    let rows = j["weights"].as_array().unwrap();
    assert_eq!(rows[3][jaw].as_f64().unwrap(), 0.0, "silent at 0.1 s");
    assert!(rows[24][jaw].as_f64().unwrap() > 0.5, "open at 0.8 s");
}

/// Bad input: one line naming the file (and line) or flag, non-zero exit, no output.
#[test]
fn bad_input_is_one_line_error() {
    let d = scratch("bad");
    let out = d.join("o.json");
    let o_ = out.to_str().unwrap();
    let bad = d.join("bad.txt");
    std::fs::write(&bad, "# header\n0.0 0.1 AA\n0.1 oops B\n").unwrap();
    let bad_dat = d.join("bad.dat");
    std::fs::write(&bad_dat, "Moho\n1 rest\n").unwrap();
    let b_ = bad.to_str().unwrap().to_string();
    let glb = d.join("o.glb").to_str().unwrap().to_string();
    // A 1 s WAV (silence) that the 1.7 s moon_pie.txt runs past.
    let short = d.join("short.wav");
    let mut w = b"RIFF\0\0\0\0WAVEfmt ".to_vec();
    w.extend_from_slice(&[16, 0, 0, 0, 1, 0, 1, 0, 0x40, 0x1f, 0, 0, 0x80, 0x3e, 0, 0, 2, 0, 16, 0]);
    w.extend_from_slice(b"data");
    w.extend_from_slice(&16000u32.to_le_bytes());
    w.resize(w.len() + 16000, 0);
    std::fs::write(&short, &w).unwrap();
    let s_ = short.to_str().unwrap().to_string();
    let map = d.join("map.toml");
    std::fs::write(&map, "[targets]\njaw_drop = \"jawOpen\"\n").unwrap();
    let m_ = map.to_str().unwrap().to_string();
    let inputs = std::fs::read_dir(&d).unwrap().count();
    let cases: Vec<(Vec<&str>, Vec<String>)> = vec![
        (
            vec!["--phonemes", "tests/data/lipsync/moon_pie.txt", "--wav", &s_, "--out", o_],
            vec!["moon_pie.txt: phonemes run to 1.700 s, past the end of".into(), "(1.000 s)".into()],
        ),
        (vec!["--text", "hi", "--out", o_, "--wav-out", "/nonexistent/dir/a.wav"], vec!["/nonexistent/dir".into()]),
        (vec!["--phonemes", &b_, "--out", o_], vec![format!("{b_}:3: end 'oops'")]),
        (
            vec!["--phonemes", bad_dat.to_str().unwrap(), "--out", o_],
            vec!["bad.dat:1: expected the header 'MohoSwitch1'".into()],
        ),
        (vec!["--phonemes", "/nonexistent/p.txt", "--out", o_], vec!["/nonexistent/p.txt".into()]),
        (
            vec!["--phonemes", "tests/data/lipsync/hello.dat", "--map", &m_, "--out", &glb],
            vec!["builtin:humanoid: no mesh has morph targets named".into(), "missing: jawOpen".into()],
        ),
        (vec!["--phonemes", "tests/data/lipsync/hello.dat", "--model", "x.glb", "--out", o_], vec!["--model".into()]),
        (
            vec!["--phonemes", "tests/data/lipsync/hello.dat", "--model", "/nonexistent/m.glb", "--out", &glb],
            vec!["/nonexistent/m.glb".into()],
        ),
        (vec!["--phonemes", "tests/data/lipsync/hello.dat", "--out", o_, "--fps", "NaN"], vec!["--fps NaN".into()]),
        (
            vec!["--phonemes", "tests/data/lipsync/hello.dat", "--out", o_, "--wav-out", "x.wav"],
            vec!["--wav-out".into()],
        ),
        (vec!["--out", o_], vec!["--text".into()]),
    ];
    for (args, needles) in cases {
        let mut all = vec!["lipsync"];
        all.extend(args.iter().copied());
        let o = horde(&all, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{all:?} succeeded");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{all:?}: {err}");
        for n in &needles {
            assert!(err.contains(n.as_str()), "{all:?}: '{}' lacks '{n}'", err.trim());
        }
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), inputs, "{all:?} left a file in {}", d.display());
    }
}

/// The lip-sync clip (JSON) and the morph-weights channel of the .glb, read back by horde's
/// importer: `(times, values)` per key and target, for `targets` (the glb mesh's target
/// names) and the JSON's channel names.
fn json_keys(j: &serde_json::Value) -> (Vec<String>, Vec<f32>, Vec<Vec<f32>>) {
    let names = j["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect();
    let times = j["times"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap() as f32).collect();
    let rows = j["weights"].as_array().unwrap();
    let rows =
        rows.iter().map(|r| r.as_array().unwrap().iter().map(|w| w.as_f64().unwrap() as f32).collect()).collect();
    (names, times, rows)
}

/// `horde lipsync ... --out OUT.glb` read back: one animation `lipsync`, one LINEAR weights
/// channel whose keys equal the JSON clip's (times as f32, as glTF stores them; weights
/// exactly), on the node of the primitive whose targets the channel drives; targets the JSON
/// does not name stay at their default (0).
fn assert_glb_matches_json(glb: &Path, json: &Path) -> horde::asset::Model {
    let m = horde::asset::gltf_import::import(glb).unwrap_or_else(|e| panic!("{e}"));
    m.validate().unwrap();
    let (names, times, rows) = json_keys(&read_json(json));
    assert_eq!(m.clips.len(), 1);
    let c = &m.clips[0];
    assert_eq!(c.name.as_deref(), Some("lipsync"));
    assert!(c.channels.is_empty());
    assert_eq!(c.morph_weights.len(), 1);
    let ch = &c.morph_weights[0];
    assert_eq!(ch.interpolation, horde::asset::Interpolation::Linear);
    assert_eq!(ch.times, times);
    assert_eq!(c.duration, *times.last().unwrap());
    let src = m.skeleton.nodes[ch.node as usize].source_node;
    let p = m.primitives.iter().find(|p| p.source_node == src).expect("the channel's mesh");
    assert_eq!(ch.targets as usize, p.morphs.len());
    let t = p.morphs.len();
    for (k, row) in rows.iter().enumerate() {
        for (i, target) in p.morphs.iter().enumerate() {
            let want = names.iter().position(|n| *n == target.name).map_or(0.0, |c| row[c]);
            assert_eq!(ch.values[k * t + i], want, "key {k} target {}", target.name);
        }
    }
    m
}

#[test]
fn lipsync_to_glb_keys_equal_the_json() {
    let d = scratch("glb");
    let (json, glb) = (d.join("moon.json"), d.join("moon.glb"));
    let src = "tests/data/lipsync/moon_pie.txt";
    ok(&["lipsync", "--phonemes", src, "--out", json.to_str().unwrap()]);
    let said = ok(&["lipsync", "--phonemes", src, "--out", glb.to_str().unwrap()]);
    assert!(said.contains("moon.glb"), "{said}");
    let m = assert_glb_matches_json(&glb, &json);
    // The built-in, whole: its 17 units in order, its mesh, skin and texture.
    let p = &m.primitives[0];
    let units: Vec<&str> = p.morphs.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        units,
        read_json(&json)["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect::<Vec<_>>()
    );
    assert_eq!(units.len(), 17);
    assert!(m.has_skin() && m.textures.len() == 1 && p.detail.is_some());
    let jaw = units.iter().position(|&u| u == "jaw_drop").unwrap();
    let ch = &m.clips[0].morph_weights[0];
    assert!((0..ch.times.len()).any(|k| ch.values[k * 17 + jaw] > 0.3), "the jaw opens");

    // Another model through a map: AnimatedMorphCube's "thin" and "angle" driven by two units.
    let cube =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf/AnimatedMorphCube/AnimatedMorphCube.glb");
    assert!(cube.is_file(), "test asset missing: {}", cube.display());
    let map = d.join("cube.toml");
    std::fs::write(&map, "[targets]\njaw_drop = \"thin\"\nlip_pucker = \"angle\"\n").unwrap();
    let (mj, mg) = (d.join("cube.json"), d.join("cube.glb"));
    let args = ["lipsync", "--phonemes", src, "--map", map.to_str().unwrap(), "--out"];
    ok(&[&args[..], &[mj.to_str().unwrap()]].concat());
    ok(&[&args[..], &[mg.to_str().unwrap(), "--model", cube.to_str().unwrap()]].concat());
    let m = assert_glb_matches_json(&mg, &mj);
    assert_eq!(m.primitives[0].morphs.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["thin", "angle"]);
    assert_eq!(m.primitives[0].positions.len(), 24);
}
