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
