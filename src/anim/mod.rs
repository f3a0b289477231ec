//! The CPU oracle: plain Rust versions of every GPU pass's math, and the reference every GPU
//! pass is tested against. No Vulkan here.
//!
//! Jobs follow ozz-animation's shape: borrowed inputs, caller-owned output slices, nothing
//! allocated per call.

pub mod blend;
pub mod dqs;
pub mod explicit;
pub mod fk;
pub mod ik;
pub mod impostor;
pub mod layers;
pub mod morph;
pub mod oct;
pub mod quat;
pub mod sample;
pub mod skin;

pub use blend::{sample_blended, sample_layered, sample_model, Layer, MAX_LAYERS};
pub use fk::{local_to_model, model_to_palette};
pub use sample::{sample_clip, wrap_time};
pub use skin::{skin_primitive, SkinnedVertices};
