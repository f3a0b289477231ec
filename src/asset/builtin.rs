//! The built-in procedural character (placeholder: being written).
use super::Model;

pub const NAMES: &[&str] = &["humanoid"];

pub fn build(_name: &str) -> Option<Model> {
    None
}
