//! `horde export-builtin`: a built-in character as a glTF 2.0 binary.

use crate::error::{usage, write_atomic, Result};
use std::path::Path;

pub fn run(name: &str, out: &Path) -> Result<()> {
    let model = crate::asset::builtin::build(name).ok_or_else(|| {
        usage(format!("unknown built-in '{name}' (known: {})", crate::asset::builtin::NAMES.join(", ")))
    })?;
    write_atomic(out, &crate::asset::export::to_glb_bytes(&model))
}
