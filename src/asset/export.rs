//! Writing a [`Model`] as a glTF 2.0 binary (placeholder: being written).
use super::Model;

/// Placeholder until the exporter lands.
pub fn to_glb_bytes(_m: &Model) -> Vec<u8> {
    Vec::new()
}
