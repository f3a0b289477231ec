//! Issue 13, sections 2 and 3: a corpus of malformed inputs, generated here from the shared
//! assets and from a scene file, run through the binary. Every case must end in a one-line
//! error that names the file (exit code 1, no panic, no output file), or in a clean run where
//! the spec allows the input. Families: GLB truncation at every chunk boundary and forged
//! headers; dangling indices; unknown enum values; unsupported versions; accessor offsets,
//! strides and counts out of range (huge counts included); index, joint and weight values out
//! of range; cycles and two parents; NaN and infinite keys, times and transforms; decreasing
//! key times; output counts that do not match the interpolation; bad data URIs and missing
//! external files; images that are not images; deep node chains; hostile scene files.

mod common;

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

enum Expect {
    /// A one-line error containing this text.
    Error(&'static str),
    /// A clean run (the spec allows the input).
    Ok,
}

struct Case {
    name: String,
    /// File name (its extension picks the format) and bytes.
    file: String,
    bytes: Vec<u8>,
    expect: Expect,
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-corpus-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// --- GLB and base64 helpers -------------------------------------------------------------

use common::{glb_join, glb_split};

const B64: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn b64_encode(data: &[u8]) -> String {
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(B64[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn b64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| B64.iter().position(|&b| b == c).map(|p| p as u32);
    let digits: Vec<u32> = s.bytes().filter_map(val).collect();
    let mut out = Vec::new();
    for c in digits.chunks(4) {
        let n = c.iter().enumerate().fold(0u32, |n, (k, &d)| n | d << (18 - 6 * k));
        out.extend_from_slice(&n.to_be_bytes()[1..c.len()]);
    }
    out
}

/// Byte offset in `bin` of element `i`, component `c`, of accessor `a` (component size `size`).
fn element_at(j: &Value, a: usize, i: usize, c: usize, size: usize) -> usize {
    let acc = &j["accessors"][a];
    let view = &j["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
    let comps = match acc["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        t => panic!("type {t}"),
    };
    let stride = view["byteStride"].as_u64().map(|s| s as usize).unwrap_or(comps * size);
    view["byteOffset"].as_u64().unwrap_or(0) as usize
        + acc["byteOffset"].as_u64().unwrap_or(0) as usize
        + i * stride
        + c * size
}

fn put_f32(bin: &mut [u8], at: usize, v: f32) {
    bin[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u16(bin: &mut [u8], at: usize, v: u16) {
    bin[at..at + 2].copy_from_slice(&v.to_le_bytes());
}

// --- the corpus -------------------------------------------------------------------------

fn rigged_simple() -> Vec<u8> {
    std::fs::read(common::asset("RiggedSimple/RiggedSimple.glb")).unwrap()
}

/// JSON mutations of RiggedSimple.glb (the BIN chunk kept).
fn json_cases(out: &mut Vec<Case>) {
    let (j0, bin) = glb_split(&rigged_simple());
    type Mutate = fn(&mut Value);
    let list: Vec<(&str, Mutate, &'static str)> = vec![
        // Dangling indices.
        (
            "position-accessor",
            |j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99),
            "attributes.POSITION",
        ),
        (
            "normal-accessor",
            |j| j["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = json!(1000),
            "attributes.NORMAL",
        ),
        ("indices-accessor", |j| j["meshes"][0]["primitives"][0]["indices"] = json!(50), "indices"),
        ("material-index", |j| j["meshes"][0]["primitives"][0]["material"] = json!(9), "material"),
        ("scene-node", |j| j["scenes"][0]["nodes"] = json!([0, 40]), "scenes[0].nodes"),
        ("default-scene", |j| j["scene"] = json!(3), "scene"),
        ("child-node", |j| j["nodes"][0]["children"] = json!([1, 77]), "children"),
        ("node-mesh", |j| j["nodes"][2]["mesh"] = json!(5), "nodes[2].mesh"),
        ("node-skin", |j| j["nodes"][2]["skin"] = json!(5), "nodes[2].skin"),
        ("node-camera", |j| j["nodes"][2]["camera"] = json!(0), "nodes[2].camera"),
        ("skin-joint", |j| j["skins"][0]["joints"] = json!([3, 44]), "joints"),
        // A second influence set needs both halves (glTF 2.0 3.7.3.3).
        (
            "joints1-without-weights1",
            |j| {
                let a = j["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"].clone();
                j["meshes"][0]["primitives"][0]["attributes"]["JOINTS_1"] = a;
            },
            "has JOINTS_1 but no WEIGHTS_1",
        ),
        ("skin-skeleton", |j| j["skins"][0]["skeleton"] = json!(12), "skeleton"),
        ("skin-ibm", |j| j["skins"][0]["inverseBindMatrices"] = json!(70), "inverseBindMatrices"),
        ("channel-sampler", |j| j["animations"][0]["channels"][0]["sampler"] = json!(8), "sampler"),
        ("channel-node", |j| j["animations"][0]["channels"][1]["target"]["node"] = json!(99), "target.node"),
        ("sampler-input", |j| j["animations"][0]["samplers"][0]["input"] = json!(99), "input"),
        ("sampler-output", |j| j["animations"][0]["samplers"][1]["output"] = json!(99), "output"),
        ("accessor-view", |j| j["accessors"][0]["bufferView"] = json!(40), "bufferView"),
        ("view-buffer", |j| j["bufferViews"][0]["buffer"] = json!(4), "buffer"),
        (
            "sparse-view",
            |j| {
                j["accessors"][3]["sparse"] = json!({"count": 1, "indices": {"bufferView": 30, "componentType": 5123}, "values": {"bufferView": 2}})
            },
            "sparse.indices.bufferView",
        ),
        (
            "texture-source",
            |j| {
                j["textures"] = json!([{"source": 4}]);
                j["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
            },
            "source",
        ),
        ("material-texture", |j| j["materials"] = json!([{"normalTexture": {"index": 6}}]), "normalTexture"),
        // Unknown enum values.
        ("component-type", |j| j["accessors"][2]["componentType"] = json!(9999), "componentType"),
        ("accessor-type", |j| j["accessors"][2]["type"] = json!("VEC7"), "type"),
        ("primitive-mode", |j| j["meshes"][0]["primitives"][0]["mode"] = json!(42), "mode"),
        ("interpolation", |j| j["animations"][0]["samplers"][0]["interpolation"] = json!("SMOOTH"), "interpolation"),
        ("target-path", |j| j["animations"][0]["channels"][0]["target"]["path"] = json!("position"), "target.path"),
        ("points-mode", |j| j["meshes"][0]["primitives"][0]["mode"] = json!(0), "only TRIANGLES"),
        // Versions.
        ("version-3", |j| j["asset"]["version"] = json!("3.0"), "asset.version"),
        ("version-1", |j| j["asset"]["version"] = json!("1.0"), "asset.version"),
        ("version-text", |j| j["asset"]["version"] = json!("two"), "asset.version"),
        ("min-version-3", |j| j["asset"]["minVersion"] = json!("3.0"), "asset.minVersion"),
        // Offsets, strides and counts.
        ("huge-count", |j| j["accessors"][3]["count"] = json!(2147483647u32), ""),
        ("count-past-view", |j| j["accessors"][3]["count"] = json!(161), ""),
        ("offset-past-view", |j| j["accessors"][3]["byteOffset"] = json!(4000), ""),
        ("stride-too-small", |j| j["bufferViews"][2]["byteStride"] = json!(4), ""),
        ("view-past-buffer", |j| j["bufferViews"][2]["byteLength"] = json!(400000), ""),
        ("view-offset-past-buffer", |j| j["bufferViews"][2]["byteOffset"] = json!(20000), ""),
        ("buffer-longer-than-bin", |j| j["buffers"][0]["byteLength"] = json!(50000), ""),
        (
            "view-less-huge-count",
            |j| {
                j["accessors"][3].as_object_mut().unwrap().remove("bufferView");
                j["accessors"][3]["count"] = json!(1u64 << 30);
            },
            "",
        ),
        // Graph.
        ("self-child", |j| j["nodes"][4]["children"] = json!([4]), ""),
        ("cycle", |j| j["nodes"][4]["children"] = json!([3]), ""),
        ("two-parents", |j| j["nodes"][0]["children"] = json!([1, 4]), ""),
        // Non-finite transforms (1e39 overflows f32 to infinity).
        ("node-translation-inf", |j| j["nodes"][4]["translation"] = json!([1e39, 0.0, 0.0]), ""),
        ("node-scale-inf", |j| j["nodes"][4]["scale"] = json!([1.0, -1e300, 1.0]), ""),
        ("node-matrix-inf", |j| j["nodes"][3]["matrix"][12] = json!(3e38 * 10.0), ""),
        // Output count that does not match the interpolation: CUBICSPLINE needs 3 per key.
        ("cubic-outputs", |j| j["animations"][0]["samplers"][0]["interpolation"] = json!("CUBICSPLINE"), ""),
        ("step-fewer-outputs", |j| j["animations"][0]["samplers"][1]["output"] = json!(5), ""),
        // URIs.
        ("missing-external-file", |j| j["buffers"][0]["uri"] = json!("no-such-file.bin"), ""),
        ("bad-data-uri", |j| j["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@!"), ""),
        ("bad-percent-uri", |j| j["buffers"][0]["uri"] = json!("a%ZZb.bin"), ""),
        // Images that are not images.
        (
            "image-not-png",
            |j| {
                j["images"] =
                    json!([{"uri": format!("data:image/png;base64,{}", b64_encode(b"this is not a PNG file at all"))}]);
                j["textures"] = json!([{"source": 0}]);
                j["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
            },
            "",
        ),
        (
            "image-not-jpeg",
            |j| {
                j["images"] =
                    json!([{"uri": format!("data:image/jpeg;base64,{}", b64_encode(&[0xff, 0xd8, 0xff, 0, 1, 2, 3]))}]);
                j["textures"] = json!([{"source": 0}]);
                j["materials"] = json!([{"normalTexture": {"index": 0}}]);
            },
            "",
        ),
        (
            "image-view-garbage",
            |j| {
                j["images"] = json!([{"bufferView": 0, "mimeType": "image/png"}]);
                j["textures"] = json!([{"source": 0}]);
                j["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
            },
            "",
        ),
        (
            "required-extension",
            |j| j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]),
            "KHR_draco_mesh_compression",
        ),
    ];
    for (name, f, want) in list {
        let mut j = j0.clone();
        f(&mut j);
        out.push(Case {
            name: name.into(),
            file: format!("{name}.glb"),
            bytes: glb_join(&j, &bin),
            expect: Expect::Error(want),
        });
    }
}

/// Binary mutations of RiggedSimple.glb (the JSON kept): values out of range, NaN keys.
fn binary_cases(out: &mut Vec<Case>) {
    let (j, bin0) = glb_split(&rigged_simple());
    let a = |k: &str| j["meshes"][0]["primitives"][0]["attributes"][k].as_u64().unwrap() as usize;
    let (joints, weights, positions) = (a("JOINTS_0"), a("WEIGHTS_0"), a("POSITION"));
    let times = j["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
    let rot = j["animations"][0]["samplers"][1]["output"].as_u64().unwrap() as usize;
    let ibm = j["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize;
    let mut add = |name: &str, want: &'static str, f: &dyn Fn(&mut Vec<u8>)| {
        let mut bin = bin0.clone();
        f(&mut bin);
        out.push(Case {
            name: name.into(),
            file: format!("{name}.glb"),
            bytes: glb_join(&j, &bin),
            expect: Expect::Error(want),
        });
    };
    add("index-past-vertices", "", &|b| put_u16(b, element_at(&j, 0, 7, 0, 2), 5000));
    add("joint-past-skin", "joint", &|b| put_u16(b, element_at(&j, joints, 3, 0, 2), 9));
    // Out of range even where its weight is 0 (glTF-Validator: ACCESSOR_JOINTS_INDEX_OOB).
    add("joint-past-skin-zero-weight", "joint", &|b| put_u16(b, element_at(&j, joints, 3, 3, 2), 9));
    add("negative-weight", "negative weight", &|b| put_f32(b, element_at(&j, weights, 2, 0, 4), -0.5));
    add("nan-weight", "", &|b| put_f32(b, element_at(&j, weights, 2, 1, 4), f32::NAN));
    // glTF 2.0 3.7.3.3: weights sum to 1; a vertex that belongs to no joint names its primitive.
    add("zero-weight-vertex", "primitive 0 of mesh 0 'Cylinder': vertex 4 has weights that sum to zero", &|b| {
        (0..4).for_each(|k| put_f32(b, element_at(&j, weights, 4, k, 4), 0.0))
    });
    add("nan-position", "", &|b| put_f32(b, element_at(&j, positions, 5, 1, 4), f32::NAN));
    add("inf-position", "", &|b| put_f32(b, element_at(&j, positions, 5, 2, 4), f32::INFINITY));
    add("nan-key-time", "", &|b| put_f32(b, element_at(&j, times, 1, 0, 4), f32::NAN));
    add("inf-key-time", "", &|b| put_f32(b, element_at(&j, times, 2, 0, 4), f32::INFINITY));
    add("decreasing-key-times", "", &|b| {
        put_f32(b, element_at(&j, times, 1, 0, 4), 10.0);
        put_f32(b, element_at(&j, times, 2, 0, 4), 0.5);
    });
    add("negative-key-time", "", &|b| put_f32(b, element_at(&j, times, 0, 0, 4), -1.0));
    add("nan-rotation-key", "", &|b| put_f32(b, element_at(&j, rot, 1, 2, 4), f32::NAN));
    add("nan-inverse-bind", "", &|b| put_f32(b, element_at(&j, ibm, 1, 5, 4), f32::NAN));
}

/// GLB truncated at every chunk boundary (and inside each chunk), and forged headers.
fn truncation_cases(out: &mut Vec<Case>) {
    let b = rigged_simple();
    let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let bin_at = 20 + json_len;
    let cuts = [
        0,
        3,
        4,
        11,
        12,
        15,
        16,
        19,
        20,
        20 + json_len / 2,
        bin_at,
        bin_at + 4,
        bin_at + 7,
        bin_at + 8,
        (bin_at + b.len()) / 2,
        b.len() - 1,
    ];
    for cut in cuts {
        out.push(Case {
            name: format!("truncated-at-{cut}"),
            file: format!("cut{cut}.glb"),
            bytes: b[..cut].to_vec(),
            expect: Expect::Error(""),
        });
    }
    let forged = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut x = b.clone();
        f(&mut x);
        x
    };
    let header = [
        ("glb-version-1", forged(&|x| x[4..8].copy_from_slice(&1u32.to_le_bytes()))),
        ("glb-length-huge", forged(&|x| x[8..12].copy_from_slice(&u32::MAX.to_le_bytes()))),
        ("glb-length-tiny", forged(&|x| x[8..12].copy_from_slice(&3u32.to_le_bytes()))),
        ("glb-json-length-huge", forged(&|x| x[12..16].copy_from_slice(&0x7fff_fff0u32.to_le_bytes()))),
        ("glb-json-chunk-type", forged(&|x| x[16..20].copy_from_slice(b"XXXX"))),
        ("glb-json-garbage", forged(&|x| x[20..28].copy_from_slice(b"\xff\xfe{[}]\x00\x01"))),
        ("glb-bin-length-huge", forged(&|x| x[bin_at..bin_at + 4].copy_from_slice(&0x7fff_fff0u32.to_le_bytes()))),
    ];
    for (name, bytes) in header {
        out.push(Case { name: name.into(), file: format!("{name}.glb"), bytes, expect: Expect::Error("") });
    }
    out.push(Case {
        name: "empty-gltf".into(),
        file: "empty.gltf".into(),
        bytes: Vec::new(),
        expect: Expect::Error(""),
    });
    out.push(Case {
        name: "not-json".into(),
        file: "garbage.gltf".into(),
        bytes: b"\x00\x01garbage".to_vec(),
        expect: Expect::Error(""),
    });
}

/// A chain of `n` nodes, the last one a skinned mesh node (SimpleSkin's data, embedded).
fn chain(n: usize) -> Vec<u8> {
    let src: Value =
        serde_json::from_slice(&std::fs::read(common::asset("SimpleSkin/SimpleSkin.gltf")).unwrap()).unwrap();
    let mut j = src.clone();
    let base = src["nodes"].as_array().unwrap().len();
    let mut nodes = src["nodes"].as_array().unwrap().clone();
    for k in 0..n {
        let mut node = json!({"name": format!("link{k}")});
        if k + 1 < n {
            node["children"] = json!([base + k + 1]);
        } else {
            node["children"] = json!(src["scenes"][0]["nodes"]);
        }
        nodes.push(node);
    }
    j["nodes"] = Value::Array(nodes);
    j["scenes"][0]["nodes"] = json!([base]);
    serde_json::to_vec(&j).unwrap()
}

fn graph_cases(out: &mut Vec<Case>) {
    // Within the node limit (1,024), a deep chain loads: the spec allows any depth. 300 is
    // past the old limit of 256; 1,100 (+ SimpleSkin's 3 nodes) is past the current one.
    out.push(Case { name: "chain-200".into(), file: "chain200.gltf".into(), bytes: chain(200), expect: Expect::Ok });
    out.push(Case { name: "chain-300".into(), file: "chain300.gltf".into(), bytes: chain(300), expect: Expect::Ok });
    out.push(Case {
        name: "chain-1100".into(),
        file: "chain1100.gltf".into(),
        bytes: chain(1100),
        expect: Expect::Error("more than 1024 nodes"),
    });
    // 100,000 nested nodes: an error, not a stack overflow.
    out.push(Case {
        name: "chain-100000".into(),
        file: "chain100000.gltf".into(),
        bytes: chain(100_000),
        expect: Expect::Error(""),
    });
}

/// Hostile scene files, run through `bench`.
fn scene_cases(out: &mut Vec<Case>) {
    let ok =
        "name = \"x\"\nframes = 1\nwarmup = 0\nresolution = [64, 36]\n[[crowd]]\ncharacter = \"builtin:humanoid\"\n";
    let list: Vec<(&str, String, &'static str)> = vec![
        ("count-huge", format!("{ok}count = 1000000000000\n"), "count"),
        ("count-negative", format!("{ok}count = -5\n"), "count"),
        ("count-nan", format!("{ok}count = nan\n"), "count"),
        ("spacing-nan", format!("{ok}count = 4\nspacing = nan\n"), "spacing"),
        ("speed-inf", format!("{ok}count = 4\nspeed = [inf, 1.0]\n"), "speed"),
        ("scale-zero", format!("{ok}count = 4\nscale = 0.0\n"), "scale"),
        ("resolution-zero", ok.replace("[64, 36]", "[0, 0]") + "count = 4\n", "resolution"),
        ("resolution-huge", ok.replace("[64, 36]", "[4000000000, 2]") + "count = 4\n", "resolution"),
        ("name-10mb", format!("name2 = \"{}\"\n{ok}count = 4\n", "x".repeat(10 << 20)), "name2"),
        ("deep-nesting", format!("deep = {}1{}\n{ok}count = 4\n", "[".repeat(20000), "]".repeat(20000)), ""),
        ("unknown-character", "[[crowd]]\ncharacter = \"builtin:dragon\"\ncount = 3\n".to_string(), "dragon"),
        ("missing-character", "[[crowd]]\ncharacter = \"missing.glb\"\ncount = 3\n".to_string(), "missing.glb"),
        ("not-toml", "[[crowd\ncharacter = ".to_string(), ""),
        ("binary-garbage", String::from_utf8_lossy(&[0xc3, 0x28, 0, 1, 2, 0xff]).into_owned(), ""),
    ];
    for (name, text, want) in list {
        out.push(Case {
            name: format!("scene-{name}"),
            file: format!("{name}.toml"),
            bytes: text.into_bytes(),
            expect: Expect::Error(want),
        });
    }
}

fn run(dir: &Path, c: &Case) -> Result<(), String> {
    let input = dir.join(&c.file);
    std::fs::write(&input, &c.bytes).unwrap();
    let output = dir.join(format!("{}.out.json", c.name));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_horde"));
    if c.file.ends_with(".toml") {
        cmd.args(["bench"])
            .arg(&input)
            .args(["--frames", "1", "--warmup", "0", "--size", "64x36", "--json"])
            .arg(&output);
    } else {
        cmd.args(["pose"]).arg(&input).args(["--time", "0.5", "--backend", "cpu", "--json"]).arg(&output);
    }
    let o = cmd.output().expect("run horde");
    let err = String::from_utf8_lossy(&o.stderr);
    let short: String = err.chars().take(400).collect();
    if err.contains("panicked") || o.status.code().is_none() {
        return Err(format!("crashed ({:?}): {short}", o.status));
    }
    match c.expect {
        Expect::Ok => {
            if !o.status.success() || !output.exists() {
                return Err(format!("should load cleanly: {short}"));
            }
        }
        Expect::Error(want) => {
            let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
            if o.status.code() != Some(1) {
                return Err(format!("exit code {:?}, wanted 1: {short}", o.status.code()));
            }
            if lines.len() != 1 || !lines[0].starts_with("horde: error: ") {
                return Err(format!("not a one-line error: {short}"));
            }
            if !lines[0].contains(&c.file) {
                return Err(format!("the error does not name the file {}: {short}", c.file));
            }
            if !lines[0].contains(want) {
                return Err(format!("the error does not mention '{want}': {short}"));
            }
            if output.exists() {
                return Err("an output file was written".into());
            }
            eprintln!("{}: {}", c.name, lines[0].chars().take(200).collect::<String>());
        }
    }
    Ok(())
}

/// SimpleSkin with a TEXCOORD_0 mirrored about y = 1: the middle row's vertices get
/// tangents of opposite handedness from the triangles above and below, so tangent generation
/// splits them. `pose` must still report the file's 10 vertices, in the file's order.
#[test]
fn issue13_pose_reports_the_files_vertices_when_the_importer_splits_some() {
    let mut j: Value =
        serde_json::from_slice(&std::fs::read(common::asset("SimpleSkin/SimpleSkin.gltf")).unwrap()).unwrap();
    let uri = j["buffers"][0]["uri"].as_str().unwrap();
    let buf0 = b64_decode(&uri[uri.find(',').unwrap() + 1..]);
    let pos: Vec<f32> = buf0[48..168].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    let uv: Vec<u8> =
        pos.chunks_exact(3).flat_map(|p| [p[0] + 0.5, (p[1] - 1.0).abs()]).flat_map(|f: f32| f.to_le_bytes()).collect();
    j["buffers"].as_array_mut().unwrap().push(
        json!({"byteLength": uv.len(), "uri": format!("data:application/gltf-buffer;base64,{}", b64_encode(&uv))}),
    );
    j["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 4, "byteLength": uv.len()}));
    j["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 5, "componentType": 5126, "count": 10, "type": "VEC2"}));
    j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(7);
    let dir = scratch("split");
    let file = dir.join("mirrored.gltf");
    std::fs::write(&file, serde_json::to_vec(&j).unwrap()).unwrap();
    let model = horde::asset::load(file.to_str().unwrap()).unwrap();
    let p = &model.primitives[0];
    assert!(p.positions.len() > 10, "the mirrored UVs must make the importer split vertices: {:?}", p.attributes);
    assert_eq!(p.file_vertex_count(), 10);
    for backend in ["cpu", "gpu"] {
        let out = dir.join(format!("pose-{backend}.json"));
        let obj = dir.join(format!("pose-{backend}.obj"));
        let o = Command::new(env!("CARGO_BIN_EXE_horde"))
            .env("HORDE_VALIDATE", "1")
            .arg("pose")
            .arg(&file)
            .args(["--time", "1.0", "--backend", backend, "--json"])
            .arg(&out)
            .arg("--obj")
            .arg(&obj)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        let mesh = &r["meshes"][0];
        assert_eq!(mesh["vertex_count"], 10, "{backend}");
        assert_eq!(mesh["positions"].as_array().unwrap().len(), 30, "{backend}");
        // The OBJ: 10 vertices and faces that only use them.
        let text = std::fs::read_to_string(&obj).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 10, "{backend}");
        for f in text.lines().filter(|l| l.starts_with("f ")) {
            assert!(f.split_whitespace().skip(1).all(|i| (1..=10).contains(&i.parse::<usize>().unwrap())), "{f}");
        }
    }
}

#[test]
fn issue13_malformed_corpus_gives_one_line_errors_and_no_output() {
    let mut cases = Vec::new();
    json_cases(&mut cases);
    binary_cases(&mut cases);
    truncation_cases(&mut cases);
    graph_cases(&mut cases);
    scene_cases(&mut cases);
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let dir = scratch("cases");
    let failures: Vec<String> =
        cases.iter().filter_map(|c| run(&dir, c).err().map(|e| format!("{}: {e}", c.name))).collect();
    eprintln!("{} malformed cases, {} failed", cases.len(), failures.len());
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}
