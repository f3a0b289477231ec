//! horde: crowds of skinned characters animated and rendered with Vulkan compute, headless,
//! first of all on Mesa's lavapipe.
//!
//! Layers: [`asset`] (import, built-in character) and [`anim`] (the CPU oracle) know nothing of
//! Vulkan; [`gpu`] knows nothing of animation; [`passes`] joins them, one file per GPU pass;
//! [`frame`] orders the passes; [`crowd`] simulates agents (steering, blend space, actions,
//! props, variety, IK); [`runtime`] brings a scene to life and hands each frame from the crowd
//! to the renderer (what `bench`, `stress` and `render` of a scene drive); [`lipsync`] turns a
//! spoken line into face-unit weights (no Vulkan, beside [`anim`]); [`jobs`] is what users run.

pub mod anim;
pub mod asset;
pub mod bake;
pub mod crowd;
pub mod error;
pub mod frame;
pub mod fsio;
pub mod gpu;
pub mod host_memory;
pub mod jobs;
pub mod lipsync;
pub mod passes;
pub mod retarget;
pub mod runtime;

pub use error::{Error, Result};
