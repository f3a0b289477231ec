//! horde: crowds of skinned characters animated and rendered with Vulkan compute.
pub mod anim;
pub mod asset;
