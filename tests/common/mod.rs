//! Shared test helpers: asset paths, a validated Vulkan context.
#![allow(dead_code)]

use horde::gpu::{Context, ContextOptions};
use std::path::PathBuf;
use std::sync::Arc;

/// Path of a shared test asset, `../shared/assets/gltf/<rel>` from the repo root. Panics with
/// the place it looked when the file is missing (a missing asset is a failure, not a skip).
pub fn asset(rel: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf").join(rel);
    assert!(
        p.is_file(),
        "test asset missing: looked for {} (the shared assets must sit beside the repo as ../shared)",
        p.display()
    );
    p.to_string_lossy().into_owned()
}

/// The skinned assets every GPU-vs-oracle test covers.
pub const SKINNED: &[&str] = &[
    "Fox/Fox.glb",
    "CesiumMan/CesiumMan.glb",
    "RiggedFigure/RiggedFigure.glb",
    "RiggedSimple/RiggedSimple.glb",
    "SimpleSkin/SimpleSkin.gltf",
    "Gobot/Gobot.glb",
];

/// A context with validation on (when the layer is installed). Tests must end with
/// [`finish`] so leaks and validation messages fail them.
pub fn context() -> Arc<Context> {
    context_with_storage_range(None)
}

/// [`context`], behaving as if the device's maxStorageBufferRange were `bytes` (the test hook
/// that makes the renderer split small crowds into chunks).
pub fn context_with_storage_range(bytes: Option<u64>) -> Arc<Context> {
    let opts =
        ContextOptions { device: std::env::var("HORDE_DEVICE").ok(), validate: true, storage_range_override: bytes };
    match Context::new(&opts) {
        Ok(c) => {
            if !c.validation_enabled {
                eprintln!("note: VK_LAYER_KHRONOS_validation not installed; running without validation");
            }
            c
        }
        Err(e) => panic!("no Vulkan device for the GPU tests: {e} (run tools/setup-vulkan.sh)"),
    }
}

/// Shut down; fails on leaked allocations or any validation message.
pub fn finish(ctx: Arc<Context>) {
    if let Err(e) = Context::finish(ctx) {
        panic!("GPU shutdown not clean: {e}");
    }
}

/// A GLB's JSON and BIN chunks (the file must be a well-formed GLB with both).
pub fn glb_split(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + len]).unwrap();
    let at = 20 + len;
    let bin_len = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    (json, b[at + 8..at + 8 + bin_len].to_vec())
}

/// A GLB from a JSON value and a BIN chunk, both padded to 4 bytes.
pub fn glb_join(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    j.resize(j.len().div_ceil(4) * 4, b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let total = (28 + j.len() + bin.len()) as u32;
    let mut out = b"glTF".to_vec();
    for w in [2, total, j.len() as u32] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
