//! Issue 13, section 4: a seeded, structure-aware mutation fuzzer for the glTF importer and the
//! scene parser, in process. No coverage-guided fuzzer is set up here (cargo-fuzz needs a
//! nightly toolchain; cargo-afl was not installed in this session), so this mutates the
//! shared assets' JSON values, binary chunks and sizes, and scene files' text, and calls the
//! importer directly (`gltf_import::import_bytes`, without the panic guard users get), so a
//! panic is a finding. A finding prints its seed and iteration; save the input with
//! `HORDE_FUZZ_SAVE=dir` and turn it into a case in tests/corpus.rs.
//!
//! `make test` runs a fixed slice (seed 1, 3,000 glTF inputs and 1,000 scenes); `make fuzz`
//! runs for `FUZZ_SECONDS` (default 60) with a seed from the clock, printing it.

mod common;

use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use horde::crowd::rng::Rng;

/// One in `n` chances.
fn chance(r: &mut Rng, one_in: u64) -> bool {
    r.next_u64().is_multiple_of(one_in)
}

/// Values that break readers: boundaries, wrong types, non-finite-ish numbers.
fn nasty(r: &mut Rng) -> Value {
    let ints: [i64; 12] = [-1, 0, 1, 2, 3, 255, 256, 65535, 65536, 2147483647, 4294967295, -2147483648];
    match r.below(8) {
        0..=3 => Value::from(ints[r.below(ints.len())]),
        4 => Value::from([1e39, -1e39, 1e-45, -0.0, 3.4e38][r.below(5)]),
        5 => Value::from(["", "POSITION", "CUBICSPLINE", "weights", "data:,", "%", "image/png"][r.below(7)]),
        6 => Value::Null,
        _ => serde_json::json!([]),
    }
}

/// Replace, remove or duplicate one value somewhere in the JSON tree.
fn mutate_json(v: &mut Value, r: &mut Rng, depth: usize) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = &keys[r.below(keys.len())];
            if depth > 0 && chance(r, 8) {
                m.remove(k);
            } else if chance(r, 3) || depth > 8 {
                m.insert(k.clone(), nasty(r));
            } else {
                mutate_json(m.get_mut(k).unwrap(), r, depth + 1);
            }
        }
        Value::Array(a) if !a.is_empty() => {
            let i = r.below(a.len());
            match r.below(6) {
                0 => {
                    let x = a[i].clone();
                    a.push(x);
                }
                1 => {
                    a.remove(i);
                }
                2 => a[i] = nasty(r),
                _ => mutate_json(&mut a[i], r, depth + 1),
            }
        }
        _ => *v = nasty(r),
    }
}

use common::{glb_join as glb, glb_split as glb_parts};

/// One mutated GLB: JSON edits, binary edits (special floats and integers in place), or a
/// truncation, one to three of them.
fn mutate_glb(json: &Value, bin: &[u8], r: &mut Rng) -> Vec<u8> {
    let (mut j, mut b) = (json.clone(), bin.to_vec());
    for _ in 0..1 + r.below(3) {
        match r.below(10) {
            0..=5 => mutate_json(&mut j, r, 0),
            6..=8 if b.len() >= 4 => {
                let at = r.below(b.len() / 4) * 4;
                let words: [u32; 8] =
                    [f32::NAN.to_bits(), f32::INFINITY.to_bits(), (-1.0f32).to_bits(), 0, u32::MAX, 0xffff, 1 << 31, 7];
                b[at..at + 4].copy_from_slice(&words[r.below(8)].to_le_bytes());
            }
            _ => {
                let n = r.below(b.len().max(1));
                b.truncate(n);
            }
        }
    }
    let mut out = glb(&j, &b);
    if chance(r, 12) {
        let n = r.below(out.len());
        out.truncate(n);
    }
    out
}

fn mutate_text(text: &str, r: &mut Rng) -> String {
    let mut s: Vec<u8> = text.as_bytes().to_vec();
    let tokens: [&[u8]; 10] =
        [b"nan", b"inf", b"-1", b"1e999", b"[", b"]", b"\"", b"=", b"\n[[crowd]]\n", b"4294967296"];
    for _ in 0..1 + r.below(3) {
        if s.is_empty() {
            break;
        }
        let at = r.below(s.len());
        match r.below(3) {
            0 => s.insert(at, tokens[r.below(tokens.len())][0]),
            1 => {
                let t = tokens[r.below(tokens.len())];
                let end = (at + r.below(6)).min(s.len());
                s.splice(at..end, t.iter().copied());
            }
            _ => {
                s.remove(at);
            }
        }
    }
    String::from_utf8_lossy(&s).into_owned()
}

struct Budget {
    until: Option<Instant>,
    iterations: usize,
}

impl Budget {
    fn from_env(default_iterations: usize) -> Budget {
        let secs = std::env::var("HORDE_FUZZ_SECONDS").ok().and_then(|s| s.parse::<u64>().ok());
        Budget { until: secs.map(|s| Instant::now() + Duration::from_secs(s)), iterations: default_iterations }
    }
    fn more(&self, i: usize) -> bool {
        match self.until {
            Some(t) => Instant::now() < t,
            None => i < self.iterations,
        }
    }
}

fn seed() -> u64 {
    match std::env::var("HORDE_FUZZ_SECONDS") {
        Ok(_) => std::env::var("HORDE_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or_else(|| {
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64
        }),
        Err(_) => 1,
    }
}

fn save(name: &str, bytes: &[u8]) {
    if let Ok(dir) = std::env::var("HORDE_FUZZ_SAVE") {
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(PathBuf::from(dir).join(name), bytes);
    }
}

#[test]
fn issue13_fuzz_gltf_importer() {
    let assets = [
        "RiggedSimple/RiggedSimple.glb",
        "CesiumMan/CesiumMan.glb",
        "InterpolationTest/InterpolationTest.glb",
        "AnimatedMorphCube/AnimatedMorphCube.glb",
    ];
    let parts: Vec<(Value, Vec<u8>)> =
        assets.iter().map(|a| glb_parts(&std::fs::read(common::asset(a)).unwrap())).collect();
    let seed = seed();
    let mut r = Rng::new(seed, 0);
    let budget = Budget::from_env(3000);
    let (mut i, mut errors, mut loaded) = (0usize, 0usize, 0usize);
    let mut findings = Vec::new();
    // Keep the mutated models from printing their panics twice.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    while budget.more(i) {
        let (j, b) = &parts[r.below(parts.len())];
        let bytes = mutate_glb(j, b, &mut r);
        let path = Path::new("fuzz.glb");
        match catch_unwind(AssertUnwindSafe(|| horde::asset::gltf_import::import_bytes(path, &bytes))) {
            Ok(Ok(_)) => loaded += 1,
            Ok(Err(e)) => {
                errors += 1;
                let msg = e.to_string();
                if msg.contains('\n') {
                    findings.push(format!("seed {seed} iteration {i}: multi-line error: {msg}"));
                }
            }
            Err(p) => {
                let what = p.downcast_ref::<String>().cloned().or(p.downcast_ref::<&str>().map(|s| s.to_string()));
                save(&format!("panic-{seed}-{i}.glb"), &bytes);
                findings.push(format!("seed {seed} iteration {i}: panic: {}", what.unwrap_or_default()));
            }
        }
        i += 1;
    }
    std::panic::set_hook(hook);
    eprintln!("glTF fuzz: seed {seed}, {i} inputs: {errors} errors, {loaded} loaded, {} findings", findings.len());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
}

#[test]
fn issue13_fuzz_scene_parser() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let texts: Vec<String> = ["default.toml", "fox.toml", "small.toml", "huge.toml"]
        .iter()
        .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
        .collect();
    let seed = seed();
    let mut r = Rng::new(seed, 0x5ce7e);
    let budget = Budget::from_env(1000);
    let (mut i, mut errors) = (0usize, 0usize);
    let mut findings = Vec::new();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    while budget.more(i) {
        let text = mutate_text(&texts[r.below(texts.len())], &mut r);
        let path = dir.join("fuzz.toml");
        match catch_unwind(AssertUnwindSafe(|| horde::crowd::scene::parse(&text, &path))) {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => {
                errors += 1;
                if e.to_string().contains('\n') {
                    findings.push(format!("seed {seed} iteration {i}: multi-line error: {e}"));
                }
            }
            Err(_) => {
                save(&format!("panic-{seed}-{i}.toml"), text.as_bytes());
                findings.push(format!("seed {seed} iteration {i}: panic on:\n{text}"));
            }
        }
        i += 1;
    }
    std::panic::set_hook(hook);
    eprintln!("scene fuzz: seed {seed}, {i} inputs: {errors} errors, {} findings", findings.len());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
}

/// The fuzzer's one finding so far (seed 1797373102534837620, iteration 17480): a truncated
/// JPEG's decoder message ended in a newline, so the error was not one line. Kept as a case.
#[test]
fn issue13_fuzz_finding_jpeg_error_is_one_line() {
    let (mut j, bin) = glb_parts(&std::fs::read(common::asset("RiggedSimple/RiggedSimple.glb")).unwrap());
    let jpeg: &[u8] = &[0xff, 0xd8, 0xff, 0, 1, 2, 3];
    let mut b = bin.clone();
    let at = b.len();
    b.extend_from_slice(jpeg);
    j["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"buffer": 0, "byteOffset": at, "byteLength": jpeg.len()}));
    let view = j["bufferViews"].as_array().unwrap().len() - 1;
    j["buffers"][0]["byteLength"] = serde_json::json!(b.len().div_ceil(4) * 4);
    j["images"] = serde_json::json!([{"bufferView": view, "mimeType": "image/jpeg"}]);
    j["textures"] = serde_json::json!([{"source": 0}]);
    j["materials"] = serde_json::json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    let e = horde::asset::gltf_import::import_bytes(Path::new("jpeg.glb"), &glb(&j, &b)).unwrap_err().to_string();
    assert!(e.contains("cannot decode") && !e.contains('\n'), "{e:?}");
}
