//! Compiles shaders/*.wgsl to SPIR-V with naga, validating each; a shader error fails the build
//! with naga's message (file, line, column). `shaders/common.wgsl` is prepended to every pass
//! shader (WGSL has no includes); errors name the pass file and say so.
//!
//! Also writes `shader_layouts.rs`: size and member offsets of every struct naga sees, so a
//! test can assert the Rust host structs match (tests/layout.rs).

use std::fmt::Write as _;
use std::path::Path;

const PASSES: &[&str] =
    &["cull", "sample", "fk", "palette_table", "dq", "skin", "explicit", "draw", "impostor", "terrain"];

fn main() {
    let out = std::env::var("OUT_DIR").unwrap();
    let common_path = Path::new("shaders/common.wgsl");
    let common = std::fs::read_to_string(common_path).expect("shaders/common.wgsl");
    println!("cargo:rerun-if-changed=shaders/common.wgsl");
    let mut layouts = String::from("pub const LAYOUTS: &[(&str, &str, u32, &[(&str, u32)])] = &[\n");
    for pass in PASSES {
        let path = format!("shaders/{pass}.wgsl");
        println!("cargo:rerun-if-changed={path}");
        let body = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let src = format!("{common}\n{body}");
        let label = format!("{path} (lines 1-{} are shaders/common.wgsl)", common.lines().count() + 1);
        let (module, bytes) = compile(&src, &label, &path);
        std::fs::write(Path::new(&out).join(format!("{pass}.spv")), bytes).unwrap();
        for (_, ty) in module.types.iter() {
            if let (Some(name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner) {
                let m: Vec<String> = members
                    .iter()
                    .map(|m| format!("(\"{}\", {})", m.name.as_deref().unwrap_or("?"), m.offset))
                    .collect();
                writeln!(layouts, "    (\"{pass}\", \"{name}\", {span}, &[{}]),", m.join(", ")).unwrap();
            }
        }
    }
    layouts.push_str("];\n");
    // The standalone lavapipe reproducer (tools/lvp_inline_leak.rs) has its shader here too.
    // So has the memory-access measurement (tools/lvp_loads.rs).
    for tool in ["lvp_inline_leak", "lvp_loads"] {
        let path = format!("tools/{tool}.wgsl");
        println!("cargo:rerun-if-changed={path}");
        let src = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let (_, bytes) = compile(&src, &path, &path);
        std::fs::write(Path::new(&out).join(format!("{tool}.spv")), bytes).unwrap();
    }
    std::fs::write(Path::new(&out).join("shader_layouts.rs"), layouts).unwrap();
}

/// Parse, validate and write SPIR-V 1.3; a failure stops the build with naga's message.
fn compile(src: &str, label: &str, path: &str) -> (naga::Module, Vec<u8>) {
    let module = match naga::front::wgsl::parse_str(src) {
        Ok(m) => m,
        Err(e) => fail(&e.emit_to_string_with_path(src, label)),
    };
    let mut validator =
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty());
    let info = match validator.validate(&module) {
        Ok(i) => i,
        Err(e) => fail(&e.emit_to_string_with_path(src, label)),
    };
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        flags: naga::back::spv::WriterFlags::empty(),
        force_loop_bounding: false,
        ..Default::default()
    };
    let words = naga::back::spv::write_vec(&module, &info, &options, None)
        .unwrap_or_else(|e| fail(&format!("{path}: SPIR-V: {e}")));
    (module, words.iter().flat_map(|w| w.to_le_bytes()).collect())
}

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    panic!("shader build failed:\n{msg}");
}
