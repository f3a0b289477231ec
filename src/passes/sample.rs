//! Pass 1, sample (shaders/sample.wgsl): local TRS per (visible instance, node), each
//! instance's clip layers sampled and blended through their masks, additive layers on top.
//! Oracle: [`crate::anim::sample_layered`].

use super::cull::{CullBuffers, SAMPLE_ARGS};
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SamplePass {
    layout: Layout,
    pipeline: Pipeline,
}

impl SamplePass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "sample", &[&compute_types(10)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "sample", spirv::SAMPLE, c"main", &layout)?;
        Ok(SamplePass { layout, pipeline })
    }

    /// Reads: frame, instances, the character's clips and rest pose, the visible list.
    /// Writes: locals.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        instances: &Buffer,
        ch: &GpuCharacter,
        locals: &Buffer,
        cull: &CullBuffers,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let u = vk::DescriptorType::UNIFORM_BUFFER;
        let bufs = [
            (0, u, frame),
            (1, s, instances),
            (2, s, &ch.channels),
            (3, s, &ch.times),
            (4, s, &ch.values),
            (5, s, &ch.rest),
            (6, s, locals),
            (7, s, &cull.update_list),
            (8, s, &cull.counters),
            (9, s, &ch.masks),
            (10, s, &ch.additive_refs),
        ];
        write_buffers(ctx, set, &bufs);
        Ok(set)
    }

    /// Grid from the cull pass: visible instances x nodes.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers) {
        dispatch_indirect(ctx, cmd, &self.pipeline, &self.layout, set, &[], &cull.indirect, SAMPLE_ARGS);
    }
}
