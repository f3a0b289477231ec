//! Pass 3, skin (shaders/skin.wgsl): LBS of every visible instance's vertices at its LOD into
//! its range of the skinned-vertex pool; one indirect dispatch per LOD.
//! Oracle: [`crate::anim::skin_primitive`].

use super::character::LOD_LEVELS;
use super::cull::{skin_args, CullBuffers, LOD_PARAMS_STRIDE};
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{compute_pipeline, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SkinPass {
    layout: Layout,
    pipeline: Pipeline,
}

impl SkinPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        use vk::DescriptorType as T;
        let types = [
            T::UNIFORM_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::UNIFORM_BUFFER_DYNAMIC,
        ];
        let layout = Layout::new(ctx, "skin", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "skin", spirv::SKIN, c"main", &layout)?;
        Ok(SkinPass { layout, pipeline })
    }

    /// Reads: frame, palette, bind-pose vertices of every LOD, the visible and per-LOD lists.
    /// Writes: skinned vertices (the pool).
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        palette: &Buffer,
        ch: &GpuCharacter,
        skinned: &Buffer,
        cull: &CullBuffers,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
            (1, s, palette),
            (2, s, &ch.vertices),
            (3, s, skinned),
            (4, s, &cull.visible),
            (5, s, &cull.counters),
            (6, s, &cull.lod_lists),
        ];
        write_buffers(ctx, set, &bufs);
        // The LOD parameters: one 16-byte block per LOD, selected by dynamic offset.
        let info = [vk::DescriptorBufferInfo::default().buffer(cull.lod_params.raw).offset(0).range(16)];
        let w = [vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(7)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC)
            .buffer_info(&info)];
        // SAFETY: set and buffer live; the type matches the layout.
        unsafe { ctx.device.update_descriptor_sets(&w, &[]) };
        Ok(set)
    }

    /// One dispatch per LOD, grids from the cull pass.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers) {
        for l in 0..LOD_LEVELS {
            let off = [(l as u64 * LOD_PARAMS_STRIDE) as u32];
            dispatch_indirect(ctx, cmd, &self.pipeline, &self.layout, set, &off, &cull.indirect, skin_args(l));
        }
    }
}
