//! The CPU crowd: scene files, terrain, agents and their locomotion blend space. Produces per
//! instance a world matrix and up to [`crate::anim::MAX_LAYERS`] animation layers, which the
//! GPU passes (and the CPU oracle) blend exactly like [`crate::anim::sample_blended`].

pub mod actions;
pub mod agents;
pub mod blend_space;
pub mod foot_ik;
pub mod grid;
pub mod props;
pub mod rng;
pub mod scene;
pub mod sim_lod;
pub mod sliding;
mod steering;
pub mod talk;
pub mod terrain;
pub mod variety;

pub use agents::{Agent, Crowd};
pub use blend_space::{BlendSpace, ClipError, Entry};
pub use scene::{default_scene, load, parse, CrowdDesc, Scene, SceneError, DEFAULT_SCENE_TOML};
pub use sliding::{measure_foot_sliding, FootSlideStats};
pub use terrain::{Terrain, TerrainMesh};
