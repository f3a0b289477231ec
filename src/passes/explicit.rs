//! Pass 3b, explicit (shaders/explicit.wgsl), recorded in the skin stage for the LODs a crowd
//! plays as baked vertex animation: the two samples around each instance's time, lerped,
//! blended over its two heaviest layers, into the skinned-vertex pool. Those instances skip
//! sample, fk and skin (the cull pass leaves them out of the update and skeletal lists).
//! Oracle: [`crate::anim::explicit::play`].

use super::cull::{skin_args, CullBuffers, LOD_PARAMS_STRIDE};
use super::spirv;
use crate::anim::explicit::{Quantize, VertexAnim};
use crate::asset::Model;
use crate::gpu::pipeline::{
    compute_pipeline, dispatch_indirect, write_buffers, write_dynamic_uniform, Layout, Pipeline,
};
use crate::gpu::{Buffer, Context, GpuError, Result};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use std::sync::Arc;

/// `VaClip` in shaders/explicit.wgsl: one entry per model clip, then the rest pose.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct VaClipGpu {
    pub lod_offset: [u32; 4],
    /// xyz: the Q16 box's minimum corner; w: duration.
    pub bmin: [f32; 4],
    pub step: [f32; 4],
    pub frames: u32,
    pub baked: u32,
    /// 32-bit words per vertex record (4 or 5).
    pub words: u32,
    pub _pad1: u32,
}

/// `ExplicitHeader` in shaders/common.wgsl: what one explicit instance plays this frame,
/// written by the cull pass per visible slot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ExplicitHeaderGpu {
    pub oa: [u32; 4],
    pub fa: [f32; 4],
    pub ob: [u32; 4],
    pub fb: [f32; 4],
    pub bmin_a: [f32; 4],
    pub step_a: [f32; 4],
    pub bmin_b: [f32; 4],
    pub step_b: [f32; 4],
}

/// A character's baked vertex animation on the device.
pub struct GpuVertexAnim {
    pub clips: Buffer,
    pub records: Buffer,
    pub quantize: Quantize,
}

impl GpuVertexAnim {
    /// Upload `va` for `model`: the entry table indexed by model clip (unbaked clips marked),
    /// the rest pose at index `clip_count`, and the records (within the storage-buffer limit).
    pub fn new(ctx: &Arc<Context>, model: &Model, va: &VertexAnim) -> Result<GpuVertexAnim> {
        let limit = ctx.device_limits.storage_buffer_bytes();
        if va.bytes() > limit {
            return Err(GpuError::Limit(format!(
                "{}: its vertex animation takes {} bytes, more than the largest storage buffer this device binds ({limit} bytes: maxStorageBufferRange / maxMemoryAllocationSize); bake fewer clips, a lower fps or 16-bit positions",
                model.source,
                va.bytes()
            )));
        }
        let n = model.clips.len();
        let mut table = vec![VaClipGpu::default(); n + 1];
        for c in &va.clips {
            let at = c.clip.map_or(n, |c| c as usize);
            if at > n {
                return Err(GpuError::Limit(format!(
                    "{}: vertex animation for clip {at}, which the model lacks",
                    model.source
                )));
            }
            table[at] = VaClipGpu {
                lod_offset: c.lod_offset,
                bmin: c.bmin.extend(c.duration).to_array(),
                step: c.step.extend(0.0).to_array(),
                frames: c.frames,
                baked: 1,
                words: va.quantize.words() as u32,
                ..Default::default()
            };
        }
        let s = vk::BufferUsageFlags::STORAGE_BUFFER;
        let name = |w: &str| format!("{}: vertex animation {w}", model.source);
        let records: &[u32] = if va.data.is_empty() { &[0] } else { &va.data };
        Ok(GpuVertexAnim {
            clips: Buffer::with_data(ctx, &name("entries"), bytemuck::cast_slice(&table), s)?,
            records: Buffer::with_data(ctx, &name("records"), bytemuck::cast_slice(records), s)?,
            quantize: va.quantize,
        })
    }

    pub fn bytes(&self) -> u64 {
        self.clips.size + self.records.size
    }
}

pub struct ExplicitPass {
    layout: Layout,
    q16: Pipeline,
    q32: Pipeline,
}

impl ExplicitPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        use vk::DescriptorType as T;
        let s = T::STORAGE_BUFFER;
        let types = [T::UNIFORM_BUFFER, s, s, s, s, T::UNIFORM_BUFFER_DYNAMIC, s, s, s];
        let layout = Layout::new(ctx, "explicit", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let q16 = compute_pipeline(ctx, "explicit (16-bit)", spirv::EXPLICIT, c"main_q16", &layout)?;
        let q32 = compute_pipeline(ctx, "explicit (32-bit)", spirv::EXPLICIT, c"main_q32", &layout)?;
        Ok(ExplicitPass { layout, q16, q32 })
    }

    /// Reads: frame, instances, the visible and per-LOD lists, the headers the cull pass
    /// wrote, the bake's records. Writes: the pool.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        instances: &Buffer,
        cull: &CullBuffers,
        va: &GpuVertexAnim,
        skinned: &Buffer,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
            (1, s, instances),
            (2, s, &cull.visible),
            (3, s, &cull.counters),
            (4, s, &cull.lod_lists),
            (6, s, &cull.explicit_headers),
            (7, s, &va.records),
            (8, s, skinned),
        ];
        write_buffers(ctx, set, &bufs);
        write_dynamic_uniform(ctx, set, 5, &cull.lod_params, 16);
        Ok(set)
    }

    /// One dispatch per explicit LOD (`lods`), on the skin pass's grids.
    pub fn record(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        cull: &CullBuffers,
        q: Quantize,
        lods: std::ops::Range<usize>,
    ) {
        let p = match q {
            Quantize::Q16 => &self.q16,
            Quantize::Q32 => &self.q32,
        };
        for l in lods {
            let off = [(l as u64 * LOD_PARAMS_STRIDE) as u32];
            dispatch_indirect(ctx, cmd, p, &self.layout, set, &off, &cull.indirect, skin_args(l));
        }
    }
}
