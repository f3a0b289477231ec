//! The GPU passes, one file each, each owning its pipeline and descriptor layout; and the
//! per-character GPU data they all read. Each pass names the oracle function it mirrors.

pub mod character;
pub mod cull;
pub mod dqs;
pub mod draw;
pub mod explicit;
pub mod fk;
pub mod impostor;
pub mod morph;
pub mod palette_table;
pub mod sample;
pub mod skin;
pub mod tables;
pub mod terrain;
pub mod types;

pub use character::GpuCharacter;

/// Workgroup size of every compute shader (`WG` in shaders/common.wgsl).
pub const WORKGROUP: u32 = 64;

/// SPIR-V built from shaders/*.wgsl by build.rs.
pub mod spirv {
    pub const CULL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/cull.spv"));
    pub const SAMPLE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/sample.spv"));
    pub const FK: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/fk.spv"));
    pub const PALETTE_TABLE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/palette_table.spv"));
    pub const DQ: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/dq.spv"));
    pub const EXPLICIT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/explicit.spv"));
    pub const SKIN: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/skin.spv"));
    pub const DRAW: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/draw.spv"));
    pub const IMPOSTOR: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/impostor.spv"));
    pub const TERRAIN: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/terrain.spv"));
}

/// Struct sizes and member offsets naga computed for the WGSL structs (build.rs).
pub mod shader_layouts {
    include!(concat!(env!("OUT_DIR"), "/shader_layouts.rs"));
}
