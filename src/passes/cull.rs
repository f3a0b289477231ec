//! Pass 0, cull_lod (shaders/cull.wgsl): frustum culling, LOD choice with hysteresis, pool
//! allocation and compaction, all on the GPU, then `finalize`, which turns the counters into
//! indirect dispatch and draw arguments. [`cull_lod_cpu`] is the same rule on the CPU, for
//! tests (the GPU lists are compared with it as sets, since atomics order them arbitrarily).

use super::character::{GpuCharacter, LOD_LEVELS};
use super::types::{FrameGpu, LodParamsGpu, VisibleGpu, COUNTERS, CULL_FRUSTUM, CULL_LOD, IMPOSTOR_LEVEL};
use super::{spirv, WORKGROUP};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch, write_buffers, Layout, Pipeline};
use crate::gpu::{grid_for, Buffer, Context, Result};
use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Word offset of the draw commands in the indirect buffer (after 6 dispatch triples).
pub const INDIRECT_DRAWS: usize = 18;
/// Byte offsets of the dispatch arguments.
pub const SAMPLE_ARGS: u64 = 0;
pub const FK_ARGS: u64 = 12;
pub fn skin_args(lod: usize) -> u64 {
    24 + 12 * lod as u64
}
/// Word offset of the impostor draw (a `VkDrawIndirectCommand`) for `prims` primitives per
/// LOD: after the mesh draws (as `finalize` in shaders/cull.wgsl writes it).
pub fn impostor_draw_word(prims: usize) -> usize {
    INDIRECT_DRAWS + 5 * LOD_LEVELS * prims
}
/// Dynamic-offset stride of the per-LOD skin parameters (>= minUniformBufferOffsetAlignment).
pub const LOD_PARAMS_STRIDE: u64 = 256;

/// The per-character buffers the cull pass writes and later passes read.
pub struct CullBuffers {
    pub lod_state: Buffer,
    pub counters: Buffer,
    pub visible: Buffer,
    pub lod_lists: Buffer,
    pub indirect: Buffer,
    pub lod_params: Buffer,
    /// Instances whose local pose the sample pass recomputes this frame.
    pub update_list: Buffer,
    /// Visible slots whose skeleton runs (fk, dq): all but the explicit ones.
    pub fk_list: Buffer,
    /// Placed-instance indices of this frame's impostors (`C_IMPOSTOR` of them).
    pub impostor_list: Buffer,
    /// Per visible slot, what an explicit instance plays (`ExplicitHeaderGpu`); a 16-byte
    /// placeholder for characters without vertex animation.
    pub explicit_headers: Buffer,
}

const SRC: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::TRANSFER_DST.as_raw(),
);

impl CullBuffers {
    pub fn new(ctx: &Arc<Context>, ch: &GpuCharacter, name: &str, n: u32, explicit: bool) -> Result<CullBuffers> {
        let n = n.max(1) as u64;
        let gpu =
            |what: &str, bytes: u64| Buffer::new(ctx, &format!("{name}: {what}"), bytes, SRC, MemoryLocation::GpuOnly);
        // Draw commands: the static fields now; instance counts are written by `finalize`.
        let prims = ch.lods[0].draws.len();
        let mut words = vec![0u32; impostor_draw_word(prims) + 4];
        for (l, level) in ch.lods.iter().enumerate() {
            for (p, d) in level.draws.iter().enumerate() {
                let o = INDIRECT_DRAWS + 5 * (l * prims + p);
                words[o..o + 5].copy_from_slice(&[
                    d.index_count,
                    0,
                    d.first_index,
                    d.vertex_offset as u32,
                    l as u32 * n as u32,
                ]);
            }
        }
        // The impostor draw: 6 vertices (two triangles) per instance; the count from finalize.
        words[impostor_draw_word(prims)] = 6;
        let usage = SRC | vk::BufferUsageFlags::INDIRECT_BUFFER;
        let indirect =
            Buffer::with_data(ctx, &format!("{name}: indirect arguments"), bytemuck::cast_slice(&words), usage)?;
        let mut params = vec![0u8; LOD_PARAMS_STRIDE as usize * LOD_LEVELS];
        for l in 0..LOD_LEVELS {
            let p = LodParamsGpu {
                lod: l as u32,
                morph_targets: ch.morph_targets,
                morph_vertex_base: ch.morph_vertex_base,
                _pad: 0,
            };
            params[l * LOD_PARAMS_STRIDE as usize..][..16].copy_from_slice(bytemuck::bytes_of(&p));
        }
        let lod_params =
            Buffer::with_data(ctx, &format!("{name}: LOD parameters"), &params, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        let lod_state = Buffer::with_data(ctx, &format!("{name}: LOD state"), &vec![0xffu8; n as usize * 4], SRC)?;
        Ok(CullBuffers {
            lod_state,
            counters: gpu("cull counters", COUNTERS as u64 * 4)?,
            visible: gpu("visible instances", n * std::mem::size_of::<VisibleGpu>() as u64)?,
            lod_lists: gpu("per-LOD lists", n * LOD_LEVELS as u64 * 4)?,
            indirect,
            lod_params,
            update_list: gpu("animation update list", n * 4)?,
            fk_list: gpu("skeletal visible list", n * 4)?,
            impostor_list: gpu("impostor list", n * 4)?,
            explicit_headers: match explicit {
                true => gpu("explicit headers", n * std::mem::size_of::<super::explicit::ExplicitHeaderGpu>() as u64)?,
                false => gpu("explicit headers (none)", 16)?,
            },
        })
    }

    pub fn bytes(&self) -> u64 {
        [
            &self.lod_state,
            &self.counters,
            &self.visible,
            &self.lod_lists,
            &self.indirect,
            &self.lod_params,
            &self.update_list,
            &self.fk_list,
            &self.impostor_list,
            &self.explicit_headers,
        ]
        .iter()
        .map(|b| b.size)
        .sum()
    }
}

pub struct CullPass {
    layout: Layout,
    /// For characters with baked vertex animation, and without (no explicit-header code).
    cull: Pipeline,
    skeletal: Pipeline,
    finalize: Pipeline,
}

impl CullPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "cull_lod", &[&compute_types(11)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let cull = compute_pipeline(ctx, "cull_lod", spirv::CULL, c"main", &layout)?;
        let skeletal = compute_pipeline(ctx, "cull_lod (no vertex animation)", spirv::CULL, c"main_skeletal", &layout)?;
        let finalize = compute_pipeline(ctx, "cull_lod finalize", spirv::CULL, c"finalize", &layout)?;
        Ok(CullPass { layout, cull, skeletal, finalize })
    }

    /// Reads: frame, instances, the vertex animation's entry table (`va_clips`; None: the
    /// character has none). Writes: LOD state, counters, visible list, per-LOD lists,
    /// indirect arguments, explicit headers.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        instances: &Buffer,
        b: &CullBuffers,
        va_clips: Option<&Buffer>,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let u = vk::DescriptorType::UNIFORM_BUFFER;
        write_buffers(
            ctx,
            set,
            &[
                (0, u, frame),
                (1, s, instances),
                (2, s, &b.lod_state),
                (3, s, &b.counters),
                (4, s, &b.visible),
                (5, s, &b.lod_lists),
                (6, s, &b.indirect),
                (7, s, &b.update_list),
                (8, s, &b.fk_list),
                (9, s, va_clips.unwrap_or(&b.explicit_headers)),
                (10, s, &b.explicit_headers),
                (11, s, &b.impostor_list),
            ],
        );
        Ok(set)
    }

    /// `explicit`: the character has baked vertex animation.
    pub fn record_cull(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        instances: u32,
        explicit: bool,
    ) {
        let p = if explicit { &self.cull } else { &self.skeletal };
        dispatch(ctx, cmd, p, &self.layout, set, grid_for(instances as u64, WORKGROUP));
    }

    pub fn record_finalize(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet) {
        dispatch(ctx, cmd, &self.finalize, &self.layout, set, [1, 1, 1]);
    }
}

/// World-space frustum planes of a view-projection matrix with depth in [0, 1]
/// (Gribb and Hartmann 2001), normalised, pointing inside.
pub fn frustum_planes(view_proj: Mat4) -> [[f32; 4]; 6] {
    let m = view_proj.transpose();
    let (r0, r1, r2, r3) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
    let planes = [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2];
    planes.map(|p: Vec4| (p / p.truncate().length()).to_array())
}

/// The LOD rule, as `select_lod` in shaders/cull.wgsl: thresholds `t[0..3]` in projected
/// pixels and the hysteresis `t[3]`; the impostor level ([`IMPOSTOR_LEVEL`]) at or below
/// `impostor_px` when that is > 0. A change of level needs the size to pass the boundary next
/// to the previous level by the hysteresis fraction (`prev` past the last level: none).
pub fn select_lod(px: f32, prev: u32, t: [f32; 4], impostor_px: f32) -> u32 {
    let boundary = |l: u32| if l >= 3 { impostor_px } else { t[l as usize] };
    let top = if impostor_px > 0.0 { IMPOSTOR_LEVEL } else { 3 };
    let raw = if px > t[0] {
        0
    } else if px > t[1] {
        1
    } else if px > t[2] {
        2
    } else if impostor_px > 0.0 && px <= impostor_px {
        IMPOSTOR_LEVEL
    } else {
        3
    };
    if prev > top || raw == prev {
        return raw;
    }
    let h = t[3];
    if raw > prev {
        return if px > boundary(prev) * (1.0 - h) { prev } else { raw };
    }
    if px < boundary(prev - 1) * (1.0 + h) {
        prev
    } else {
        raw
    }
}

/// What the CPU rule decides for one instance: culled, or visible at a LOD.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CullResult {
    Culled,
    /// Drawn as a mesh at this LOD.
    Visible(u32),
    /// Drawn as an impostor.
    Impostor,
}

/// The cull pass's decision for every instance, on the CPU (no pool limit: pass a pool large
/// enough in tests). `prev` is updated like the GPU's LOD state.
pub fn cull_lod_cpu(f: &FrameGpu, worlds: &[Mat4], prev: &mut [u32]) -> Vec<CullResult> {
    let b = Vec3::new(f.bounds[0], f.bounds[1], f.bounds[2]);
    let cam = Vec3::new(f.camera_pos[0], f.camera_pos[1], f.camera_pos[2]);
    worlds
        .iter()
        .zip(prev.iter_mut())
        .map(|(w, prev)| {
            let c = w.transform_point3(b);
            let s = w
                .x_axis
                .truncate()
                .length_squared()
                .max(w.y_axis.truncate().length_squared())
                .max(w.z_axis.truncate().length_squared());
            let r = f.bounds[3] * s.sqrt();
            if f.cull_flags & CULL_FRUSTUM != 0
                && f.planes.iter().any(|p| Vec3::new(p[0], p[1], p[2]).dot(c) + p[3] < -r)
            {
                *prev = u32::MAX;
                return CullResult::Culled;
            }
            let lod = if f.cull_flags & CULL_LOD != 0 {
                let rl = if f.lod_radius > 0.0 { f.lod_radius * s.sqrt() } else { r };
                select_lod(rl * f.proj_scale / (c - cam).length().max(1e-3), *prev, f.lod_px, f.impostor_px)
            } else {
                0
            };
            *prev = lod;
            if lod == IMPOSTOR_LEVEL {
                return CullResult::Impostor;
            }
            CullResult::Visible(lod)
        })
        .collect()
}
