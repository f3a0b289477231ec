//! One frame: the order of the passes, the barriers between them, the timestamps around each,
//! and two frames in flight.
//!
//! ```text
//!  CPU: crowd update, write slot k's Frame + Instance[] (mapped)   (frame n+1 is prepared in
//!        │                                                          slot k^1 while the GPU
//!  GPU:  ├ wait: the previous frame is done with the shared buffers    runs frame n)
//!        ├ cull_lod: clear counters ─ cull (frustum, LOD, pool, lists) ─ finalize (indirect args)
//!        ├ sample (indirect) ─ compute→compute ─ fk (indirect) ─ compute→compute ─ skin (per LOD)
//!        ├ compute→vertex+transfer
//!        └ draw: terrain + every character's LODs (drawIndexedIndirect) ─ copy colour + counters
//! ```
//!
//! Host-written data (frame constants, instance parameters) and the read-backs live per slot,
//! so the CPU fills one slot while the GPU reads the other. The GPU-only intermediates (cull
//! lists, local poses, model matrices, palettes, the skinned-vertex pool) are shared: one copy,
//! protected by the barrier at the start of each frame, which orders this frame's compute after
//! the previous frame's reads on the same queue.
//!
//! Here: the renderer's types and per-chunk constants. `build.rs` builds it, `submit.rs`
//! submits frames (and `precull.rs` writes their candidate lists and instance records),
//! `record.rs` records a frame's command buffer, `chunks.rs` splits crowds within the device's
//! limits, `readback.rs` reads results back.

mod build;
mod chunks;
mod options;
mod precull;
mod readback;
mod record;
mod spec;
mod submit;

pub use chunks::{estimate_memory, ChunkPlan, MemoryUse};
pub use options::{impostor_threshold, CullOptions, DEFAULT_POOL_VERTICES};
pub use readback::InstanceReadback;
pub use spec::{CharacterSpec, Explicit, SkinningMode};
pub use submit::FrameLists;

use crate::asset::Model;
use crate::gpu::{Buffer, Context, GpuError, Image, Result, Table, Timestamps};
use crate::passes::character::LOD_LEVELS;
use crate::passes::cull::{frustum_planes, CullBuffers, CullPass};
use crate::passes::dqs::{DqPass, Skinning};
use crate::passes::draw::{DrawPass, COLOR_FORMAT, DEPTH_FORMAT};
use crate::passes::explicit::{ExplicitPass, GpuVertexAnim};
use crate::passes::fk::{FkBuffers, FkPass};
use crate::passes::impostor::{GpuImpostor, ImpostorPass};
use crate::passes::palette_table::PaletteTablePass;
use crate::passes::sample::SamplePass;
use crate::passes::skin::{SkinBuffers, SkinPass, SkinVariant};
use crate::passes::terrain::TerrainPass;
use crate::passes::types::*;
use crate::passes::GpuCharacter;
use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Names of the timed passes, in order.
pub const PASS_NAMES: [&str; 5] = ["cull", "sample", "fk", "skin", "draw"];
/// Frames the CPU may have submitted before it waits for the oldest.
pub const FRAMES_IN_FLIGHT: usize = 2;
/// GPU milliseconds per pass of one frame (timestamp queries), in [`PASS_NAMES`] order, and
/// the cull counters of each character (visible per LOD, pool, demoted, dropped, culled).
#[derive(Clone, Debug, Default)]
pub struct FrameTimes {
    pub pass_ms: Vec<f64>,
    pub counters: Vec<[u32; COUNTERS]>,
}

/// Storage buffers the host may read back (TRANSFER_SRC) or overwrite (TRANSFER_DST).
const STORAGE_SRC: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::TRANSFER_DST.as_raw(),
);

/// One character type: its static data (uploaded once, read by all its chunks), its
/// material sets and how its instances are split into chunks.
struct Character {
    gpu: Arc<GpuCharacter>,
    plan: ChunkPlan,
    /// Its chunks: `batches[first_batch..first_batch + plan.chunks()]`.
    first_batch: usize,
    material_sets: Vec<vk::DescriptorSet>,
    skinning: Skinning,
    /// Baked vertex animation and the first LOD that plays it (LOD_LEVELS: none).
    vertex_anim: Option<GpuVertexAnim>,
    explicit_from: u32,
    /// Its impostor atlas and the atlas's descriptor set, and the impostor size (0: none).
    impostor: Option<(GpuImpostor, vk::DescriptorSet)>,
    impostor_px: f32,
}

/// Descriptor sets per batch and slot: cull, sample, fk, skin, draw, dq, explicit, impostor.
const SETS: usize = 9;

/// One chunk of one character's instances (all of them when they fit the device's limits):
/// its shared intermediates and its descriptor sets. See [`chunks`].
struct Batch {
    /// Index into `Renderer::characters`.
    character: usize,
    /// The character's first instance in this chunk.
    first: u32,
    max_instances: u32,
    pool_vertices: u64,
    cull: CullBuffers,
    locals: Buffer,
    globals: Buffer,
    palette: Buffer,
    /// The palette as the skin pass reads it (gpu::table), copied from `palette` after FK.
    palette_table: Table,
    /// DQS crowds: the palette as dual quaternions (shaders/dq.wgsl), same size as `palette`.
    palette_dq: Option<Buffer>,
    skinned: Buffer,
    /// Per slot: cull, sample, fk, skin, draw sets, the dq set (null for LBS crowds), the
    /// explicit set (null without vertex animation) and the impostor set (null without).
    sets: Vec<[vk::DescriptorSet; SETS]>,
    /// A palette computed on the CPU for visible slot 0, copied over the FK result (for
    /// comparisons of interpolation methods the GPU does not implement).
    palette_override: Option<Buffer>,
    /// Per instance: was it not outside last frame ([`crate::passes::cull::precull`]'s `was`).
    tested: Vec<bool>,
}

/// What the CPU writes for one frame, and how it learns the frame is done.
struct Slot {
    /// Frame constants, one buffer per batch (the counts differ per chunk).
    frames: Vec<Buffer>,
    /// Instance parameters, one buffer per batch (only the candidates' records are written).
    instances: Vec<Buffer>,
    /// The cull pass's candidates per batch (passes::cull::precull), and their counts.
    candidates: Vec<Buffer>,
    tested: Vec<u32>,
    /// IK overrides, compact (addressed by `InstanceGpu::ik`), one buffer per character,
    /// bound by every chunk of it.
    ik: Vec<Buffer>,
    /// Active morph targets, compact (addressed by `InstanceGpu::morph_first`), one buffer
    /// per character, bound by every chunk of it.
    morphs: Vec<Buffer>,
    /// Per character: does this frame's list have entries (else its LODs skip the morph
    /// stage, so a crowd that does not talk pays nothing for its faces).
    morphing: Vec<bool>,
    /// Per character: does this frame's IK list have entries (else FK runs without IK).
    ik_on: Vec<bool>,
    /// Per batch: does any of its instances have an additive layer (else the sample pass
    /// runs without the additive stage).
    additive: Vec<bool>,
    counts: Vec<u32>,
    readback: Buffer,
    /// The cull counters of every batch, copied at the end of the frame.
    stats: Buffer,
    /// The slot's command buffer and fence; it knows whether a frame is in flight.
    sync: crate::gpu::FrameCommands,
    timestamps: Timestamps,
}

pub struct Renderer {
    ctx: Arc<Context>,
    pub extent: vk::Extent2D,
    pub options: CullOptions,
    cull: CullPass,
    sample: SamplePass,
    fk: FkPass,
    dq: DqPass,
    explicit: ExplicitPass,
    skin: SkinPass,
    draw: DrawPass,
    impostor: ImpostorPass,
    palette_table: PaletteTablePass,
    terrain: Option<TerrainPass>,
    characters: Vec<Character>,
    batches: Vec<Batch>,
    slots: Vec<Slot>,
    next: usize,
    last_drawn: Option<usize>,
    /// Frames submitted so far (staggers animation updates).
    frame_index: u32,
    /// Test hook: after FK, overwrite visible slot 0's palette in the first batch with this
    /// value, as a driver bug would (`stress verify` must catch it).
    pub corrupt_palette: Option<f32>,
    /// Every node's model matrix of every visible instance is kept for read-back
    /// ([`Renderer::keep_model_matrices`]).
    keep_models: bool,
    /// Per batch, this frame's candidate list (count, then indices), and, after
    /// [`Renderer::prepare`], the view and instance counts it was made for; host time of this
    /// and the last submit.
    candidates: Vec<Vec<u32>>,
    prepared_for: Option<[[f32; 4]; 4]>,
    prepared_len: Vec<usize>,
    host_ms: f64,
    last_host_ms: f64,
    color: Image,
    depth: Image,
    pub memory: MemoryUse,
}

impl Renderer {
    /// Keep every node's model matrix of every visible instance for read-back
    /// ([`Renderer::read_globals`], [`Renderer::read_instance`]) from the next frame on; by
    /// default FK keeps only the matrices it needs itself.
    pub fn keep_model_matrices(&mut self) -> Result<()> {
        self.fk.build_models(&self.ctx)?;
        self.keep_models = true;
        Ok(())
    }

    /// Back to the FK variant that keeps only the matrices it needs, from the next frame on
    /// (`stress verify` checks both); [`Renderer::read_instance`] then reads no model matrices.
    pub fn release_model_matrices(&mut self) {
        self.keep_models = false;
    }

    /// Draw this static mesh (counter-clockwise seen from above) under the characters.
    pub fn set_terrain(&mut self, positions: &[Vec3], normals: &[Vec3], indices: &[u32]) -> Result<()> {
        self.wait_all()?;
        // The terrain reads only the camera and light, the same in every batch's constants.
        let frames: Vec<&Buffer> = self.slots.iter().map(|s| &s.frames[0]).collect();
        let t = TerrainPass::new(&self.ctx, positions, normals, indices, &frames)?;
        self.memory.character += t.bytes;
        self.terrain = Some(t);
        Ok(())
    }

    /// Skinned-vertex pool of character `c`, vertices (all its chunks').
    pub fn pool_vertices(&self, c: usize) -> u64 {
        let ch = &self.characters[c];
        ch.plan.pool_vertices * ch.plan.chunks() as u64
    }

    pub fn max_instances(&self, c: usize) -> u32 {
        self.characters[c].plan.instances
    }

    /// Descriptor sets this renderer holds (allocated once, at creation).
    pub fn descriptor_sets(&self) -> usize {
        self.batches
            .iter()
            .map(|b| b.sets.iter().flatten().filter(|s| **s != vk::DescriptorSet::null()).count())
            .sum::<usize>()
            + self.characters.iter().map(|c| c.material_sets.len()).sum::<usize>()
    }

    /// Command buffers this renderer holds (one per frame in flight).
    pub fn command_buffers(&self) -> usize {
        self.slots.len()
    }

    /// How character `c`'s instances are split into chunks.
    pub fn chunk_plan(&self, c: usize) -> ChunkPlan {
        self.characters[c].plan
    }

    /// Character `c`'s impostor size in projected pixels (the LOD measure); 0: no impostors.
    pub fn impostor_px(&self, c: usize) -> f32 {
        self.characters[c].impostor_px
    }

    /// Per LOD of character `c`: (vertices, triangles, simplifier error).
    pub fn lod_levels(&self, c: usize) -> Vec<(u32, u32, f32)> {
        self.characters[c].gpu.lods.iter().map(|l| (l.vertex_count, l.triangles, l.error)).collect()
    }

    /// The frame constants of character `c`'s first chunk holding `n` instances: the caller's
    /// camera and light, plus the character's counts, bounds, LOD ranges, the chunk's pool and
    /// the cull options. What the CPU cull rule needs is the same in every chunk.
    pub fn batch_constants(&self, c: usize, frame: &FrameGpu, n: u32) -> FrameGpu {
        self.chunk_constants(self.characters[c].first_batch, frame, n)
    }

    /// The frame constants of batch (chunk) `b` holding `n` instances.
    fn chunk_constants(&self, b: usize, frame: &FrameGpu, n: u32) -> FrameGpu {
        let batch = &self.batches[b];
        let ch = &self.characters[batch.character].gpu;
        let o = &self.options;
        let flags = if o.frustum { CULL_FRUSTUM } else { 0 } | if o.lod { CULL_LOD } else { 0 };
        // The impostor size (0: none; impostors are a LOD, so none without LOD selection).
        let imp = if o.lod { self.characters[batch.character].impostor_px } else { 0.0 };
        FrameGpu {
            instance_count: n,
            node_count: ch.node_count,
            palette_count: ch.palette_count,
            vertex_count: ch.vertex_count,
            clip_count: ch.clip_count,
            prim_count: ch.lods[0].draws.len() as u32,
            max_instances: batch.max_instances,
            planes: frustum_planes(Mat4::from_cols_array_2d(&frame.view_proj)),
            lod_px: {
                // An impostor size above a LOD threshold empties that LOD's band (the
                // thresholds stay ordered, and impostors take every size at or below it).
                let t = o.thresholds([ch.lods[1].error, ch.lods[2].error, ch.lods[3].error]);
                [t[0].max(imp), t[1].max(imp), t[2].max(imp), o.hysteresis]
            },
            bounds: ch.bounds,
            lod_radius: ch.lod_radius,
            lod_vertex_offset: std::array::from_fn(|l| ch.lods[l].vertex_offset),
            lod_vertex_count: std::array::from_fn(|l| ch.lods[l].vertex_count),
            pool_capacity: batch.pool_vertices.min(u32::MAX as u64) as u32,
            cull_flags: flags,
            frame_index: self.frame_index,
            anim_every: o.anim_every,
            instance_base: batch.first,
            explicit_from: self.characters[batch.character].explicit_from,
            impostor_px: imp,
            ..*frame
        }
    }
}

/// Pixels per world unit at distance 1 for a perspective projection with vertical field of
/// view `fov_y` (radians) on a viewport `height` pixels high: what LOD selection needs.
pub fn proj_scale(fov_y: f32, height: u32) -> f32 {
    height as f32 * 0.5 / (fov_y * 0.5).tan()
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // The slots (command buffers, fences) and buffers are freed after this, as fields.
        self.ctx.wait_idle();
    }
}

/// Instances drawn as impostors in one frame's counters.
pub fn impostor_count(c: &[u32; COUNTERS]) -> u32 {
    c[C_IMPOSTOR]
}

/// How many instances of each LOD (and culled, demoted, dropped) one frame's counters say.
pub fn lod_histogram(c: &[u32; COUNTERS]) -> ([u32; LOD_LEVELS], u32, u32, u32) {
    ([c[0], c[1], c[2], c[3]], c[C_CULLED], c[C_DEMOTED], c[C_DROPPED])
}
