//! glTF 2.0 import (placeholder: being written).
use super::{AssetError, Model, Result};
use std::path::Path;

pub fn import(path: &Path) -> Result<Model> {
    Err(AssetError::invalid(path, "glTF import not written yet"))
}
