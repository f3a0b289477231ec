//! How a character's instances are split into chunks so that every buffer bound as one
//! storage descriptor stays within the device's limits (maxStorageBufferRange and
//! maxMemoryAllocationSize), and the device memory all of it takes.
//!
//! A chunk is a contiguous range of a character's instances with its own per-instance buffers
//! (instance parameters, cull lists, local poses, model matrices, palettes) and its own part of
//! the skinned-vertex pool; it runs the same passes as a whole crowd did (its own cull,
//! sample, fk, skin dispatches and draws), reading the character's static data, which is
//! uploaded once. The cull pass allocates an instance's vertices inside its chunk's pool, so
//! no range ever straddles two buffers. Chunks are as few as the limits allow and equal in
//! size; a crowd that fits in one buffer is one chunk, as before.

use super::{CharacterSpec, CullOptions, FRAMES_IN_FLIGHT};
use crate::asset::Model;
use crate::gpu::{GpuError, Result};
use crate::passes::dqs::Skinning;
use crate::passes::types::{IkInstanceGpu, InstanceGpu, MorphActiveGpu, SkinnedVertexGpu, VisibleGpu};
use std::mem::size_of;

/// Bytes per instance of a chunk's per-instance buffers, each bound as one storage
/// descriptor, with their names (for errors).
fn per_instance(nodes: u64, palette: u64, pool_per_instance: u64) -> [(&'static str, u64); 6] {
    [
        ("instance parameters", size_of::<InstanceGpu>() as u64),
        ("local poses", nodes * 48),
        ("model matrices", nodes * 64),
        ("skinning palettes", palette * 48),
        ("visible list", size_of::<VisibleGpu>() as u64),
        ("skinned-vertex pool", pool_per_instance),
    ]
}

/// The split of one character's instances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChunkPlan {
    /// Instances of the character (the renderer's capacity).
    pub instances: u32,
    /// Instances per chunk; the last chunk may hold fewer.
    pub per_chunk: u32,
    /// Skinned-vertex pool of each chunk, vertices.
    pub pool_vertices: u64,
    /// Capacity of the character's IK list (compact: only corrected instances have an entry).
    pub ik_capacity: u32,
    /// Capacity of the character's list of active morph targets (compact: only instances
    /// with non-zero weights have entries): every target of every instance, up to
    /// [`MORPH_ACTIVE_CAP`] entries (1 for a character without targets).
    pub morph_capacity: u32,
}

/// The bytes a table holds on any Vulkan device: 4,096 rows of 4,096 texels of 16 bytes.
const TABLE_MIN_BYTES: u64 = 4096 * 4096 * 16;

/// The most active morph-target entries one character's per-frame list holds (8 MiB): a
/// thousand instances with every one of the built-in's 17 units active are 17,000.
pub const MORPH_ACTIVE_CAP: u64 = 1 << 20;

impl ChunkPlan {
    pub fn chunks(&self) -> u32 {
        self.instances.div_ceil(self.per_chunk)
    }

    /// Instances in chunk `j`.
    pub fn chunk_len(&self, j: u32) -> u32 {
        (self.instances - j * self.per_chunk).min(self.per_chunk)
    }

    /// Plan the chunks of `n` instances of `model` for buffers of at most `limit` bytes.
    /// Fails, naming the limit, when a single instance does not fit.
    pub fn new(model: &Model, n: u32, opts: &CullOptions, limit: u64) -> Result<ChunkPlan> {
        let n = n.max(1);
        let (nodes, pal) = (model.skeleton.nodes.len() as u64, model.skeleton.palette.len() as u64);
        let vsize = size_of::<SkinnedVertexGpu>() as u64;
        let pool_total = opts.pool(n as u64, model.vertex_count() as u64);
        let pool_per_instance = (pool_total * vsize).div_ceil(n as u64);
        let mut k = n as u64;
        for (what, bytes) in per_instance(nodes, pal, pool_per_instance) {
            if bytes > limit {
                return Err(over_limit(model, what, bytes, limit));
            }
            k = k.min(limit / bytes.max(1));
        }
        // The palette table (gpu::table) of a chunk must fit an image no taller than every
        // device allows (maxImageDimension2D is at least 4,096): 256 MiB.
        k = k.min(TABLE_MIN_BYTES / (pal * 48).max(1)).max(1);
        // As few chunks as the limit allows, equal in size.
        let chunks = (n as u64).div_ceil(k);
        let per_chunk = (n as u64).div_ceil(chunks) as u32;
        let pool_vertices = (pool_total * per_chunk as u64).div_ceil(n as u64).min(limit / vsize).max(1);
        let ik_capacity = (n as u64).min(limit / size_of::<IkInstanceGpu>() as u64) as u32;
        let targets: u64 = model.primitives.iter().map(|p| p.morphs.len() as u64).sum();
        let morph_capacity =
            (n as u64 * targets).min(MORPH_ACTIVE_CAP).min(limit / size_of::<MorphActiveGpu>() as u64).max(1) as u32;
        Ok(ChunkPlan { instances: n, per_chunk, pool_vertices, ik_capacity, morph_capacity })
    }
}

fn over_limit(model: &Model, what: &str, bytes: u64, limit: u64) -> GpuError {
    GpuError::Limit(format!(
        "{}: one instance needs {bytes} bytes of {what}, more than the largest storage buffer this device binds ({limit} bytes: maxStorageBufferRange / maxMemoryAllocationSize), so no split into chunks fits it",
        model.source
    ))
}

/// Device memory by category, bytes.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MemoryUse {
    /// Skeletons, clips, bind-pose meshes of every LOD, textures, terrain: uploaded once.
    pub character: u64,
    /// Frame constants and instance parameters (per slot), IK lists (per slot), cull lists,
    /// local poses, model matrices, palettes.
    pub per_frame: u64,
    /// The skinned-vertex pools the draw pass pulls from (every chunk's).
    pub skinned_vertices: u64,
    /// Baked vertex animation (explicit mode), every LOD's records.
    pub vertex_animation: u64,
    /// Impostor atlases (both images) and their tables.
    pub impostors: u64,
    /// Colour and depth targets and the read-backs.
    pub targets: u64,
    /// Chunks, over every character (1 per character when its buffers fit the limits).
    pub chunks: u32,
}

impl MemoryUse {
    pub fn total(&self) -> u64 {
        self.character + self.per_frame + self.skinned_vertices + self.vertex_animation + self.impostors + self.targets
    }
}

/// Bytes of one chunk's per-frame buffers for `n` instances: (instances and the cull
/// candidate list, per slot; locals, globals, palette, cull lists).
pub(super) fn chunk_sizes(nodes: u64, palette: u64, n: u64) -> (u64, u64, u64, u64, u64) {
    let inst = n * size_of::<InstanceGpu>() as u64 + (n + 1) * 4;
    // LOD state, visible list, per-LOD lists, update list, skeletal list, impostor list;
    // counters, indirect arguments and LOD parameters fit in the 4 KiB.
    let cull = n * (4 + 16 + 16 + 4 + 4 + 4) + 4096;
    (inst, n * nodes * 48, n * nodes * 64, n * palette * 48, cull)
}

/// Device memory a renderer for these characters will allocate, chunks included, computed
/// before anything is allocated so that a scene that does not fit fails with a clear message.
/// `limit`: the largest storage buffer ([`crate::gpu::DeviceLimits::storage_buffer_bytes`]).
/// The character data is estimated from LOD0 (LOD1..3 add about a third).
pub fn estimate_memory<'a, C>(chars: &[C], width: u32, height: u32, opts: &CullOptions, limit: u64) -> Result<MemoryUse>
where
    for<'c> &'c C: Into<CharacterSpec<'a>>,
{
    let slots = FRAMES_IN_FLIGHT as u64;
    let mut m = MemoryUse { targets: width as u64 * height as u64 * (8 + 4 * slots), ..Default::default() };
    for c in chars {
        let spec: CharacterSpec = c.into();
        let (model, n) = (spec.model, spec.instances);
        let dq = spec.skinning == Skinning::Dqs;
        let plan = ChunkPlan::new(model, n, opts, limit)?;
        let (nodes, pal, verts) =
            (model.skeleton.nodes.len() as u64, model.skeleton.palette.len() as u64, model.vertex_count() as u64);
        for j in 0..plan.chunks() {
            let (inst, locals, globals, palette, cull) = chunk_sizes(nodes, pal, plan.chunk_len(j) as u64);
            // The palettes, their dual quaternions (DQS), and the table the skin pass reads
            // (gpu::table: whole rows of 4,096 texels).
            let table = palette.div_ceil(4096 * 16).max(1) * 4096 * 16;
            m.per_frame += inst * slots + locals + globals + palette * if dq { 2 } else { 1 } + table + cull;
            m.skinned_vertices += plan.pool_vertices * size_of::<SkinnedVertexGpu>() as u64;
        }
        m.per_frame += plan.ik_capacity as u64 * size_of::<IkInstanceGpu>() as u64 * slots;
        m.per_frame += plan.morph_capacity as u64 * size_of::<MorphActiveGpu>() as u64 * slots;
        if let Some(e) = spec.explicit {
            // The bake, its entry table, and a 128-byte header per instance (cull lists).
            m.vertex_animation += e.anim.bytes() + (model.clips.len() as u64 + 1) * 48 + n as u64 * 128;
        }
        m.chunks += plan.chunks();
        let tex: u64 = model.textures.iter().map(|t| t.width as u64 * t.height as u64 * 16 / 3).sum();
        // Bind-pose vertices (a 48-byte table record) and attributes (16), indices, over the
        // four LODs; the vertex, skeleton and clip tables round up to whole 64 KiB rows.
        m.character += (verts * 64 + model.triangle_count() as u64 * 12) * 4 / 3 + tex + 3 * 4096 * 16;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn humanoid() -> Model {
        crate::asset::builtin::build_humanoid()
    }

    #[test]
    fn one_chunk_when_everything_fits() {
        let m = humanoid();
        let p = ChunkPlan::new(&m, 50, &CullOptions::off(), 128 << 20).unwrap();
        assert_eq!((p.chunks(), p.per_chunk), (1, 50));
        assert_eq!(p.pool_vertices, 50 * m.vertex_count() as u64);
    }

    #[test]
    fn the_pool_is_split_into_equal_chunks_within_the_limit() {
        // 5,000 built-ins at LOD0 need 5,000 x 5,836 x 20 = 583,600,000 bytes of pool: five
        // 128 MiB chunks (lavapipe's maxStorageBufferRange) of 1,000 (at most 1,149 fit one).
        let m = humanoid();
        assert_eq!(m.vertex_count(), 5836, "the figures below are for the built-in with its face");
        let limit = 134_217_728;
        let p = ChunkPlan::new(&m, 5000, &CullOptions::off(), limit).unwrap();
        assert_eq!((p.chunks(), p.per_chunk), (5, 1000));
        assert_eq!(p.chunk_len(4), 1000);
        assert!(p.pool_vertices * 20 <= limit);
        assert!(p.pool_vertices >= 1000 * m.vertex_count() as u64, "each chunk holds all its instances at LOD0");
        let est = estimate_memory(&[(&m, 5000)], 64, 64, &CullOptions::off(), limit).unwrap();
        assert_eq!(est.chunks, 5);
        assert!(est.skinned_vertices >= 583_600_000);
    }

    #[test]
    fn a_budgeted_pool_is_shared_out_by_instances() {
        let m = humanoid();
        let opts = CullOptions { pool_vertices: Some(1_000_000), ..Default::default() };
        let p = ChunkPlan::new(&m, 100_000, &opts, 8 << 20).unwrap();
        // 1 M vertices x 20 bytes = 20 MB over 8 MiB chunks: at least 3 chunks.
        assert!(p.chunks() >= 3, "{p:?}");
        assert!(p.pool_vertices * 20 <= 8 << 20);
        assert!(p.pool_vertices * p.chunks() as u64 >= 1_000_000);
    }

    #[test]
    fn an_instance_larger_than_the_limit_is_refused_naming_it() {
        let m = humanoid();
        let e = ChunkPlan::new(&m, 10, &CullOptions::off(), 32 << 10).unwrap_err().to_string();
        assert!(e.contains("builtin:humanoid") && e.contains("skinned-vertex pool"), "{e}");
        assert!(e.contains("maxStorageBufferRange") && e.contains("32768 bytes"), "{e}");
    }
}
