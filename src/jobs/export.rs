//! `horde export-builtin`: a built-in character as a glTF 2.0 binary.

use crate::error::{usage, write_atomic, Result};
use std::path::Path;

/// `influences`: 4, or 8 for the humanoid's 8-influence variant (JOINTS_1/WEIGHTS_1).
pub fn run(name: &str, influences: usize, out: &Path) -> Result<()> {
    let model = match (name, influences) {
        (_, 4) => crate::asset::builtin::build(name).ok_or_else(|| {
            usage(format!("unknown built-in '{name}' (known: {})", crate::asset::builtin::NAMES.join(", ")))
        })?,
        ("humanoid", 8) => crate::asset::builtin::build_humanoid_with(8),
        (_, 8) => {
            return Err(usage(format!("--influences 8: only the humanoid has an 8-influence variant, not '{name}'")))
        }
        (_, n) => return Err(usage(format!("--influences {n}: must be 4 or 8"))),
    };
    write_atomic(out, &crate::asset::export::to_glb_bytes(&model))
}
