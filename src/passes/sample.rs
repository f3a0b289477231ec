//! Pass 1, sample (shaders/sample.wgsl): local TRS per (instance, node) from each instance's
//! clip and time. Oracle: [`crate::anim::sample_clip`].

use super::{spirv, GpuCharacter, WORKGROUP};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch, write_buffers, Layout, Pipeline};
use crate::gpu::{grid_for, Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SamplePass {
    layout: Layout,
    pipeline: Pipeline,
}

impl SamplePass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "sample", &[&compute_types(6)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "sample", spirv::SAMPLE, c"main", &layout)?;
        Ok(SamplePass { layout, pipeline })
    }

    /// Reads: frame, instances, the character's clips and rest pose. Writes: locals.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        instances: &Buffer,
        ch: &GpuCharacter,
        locals: &Buffer,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        write_buffers(
            ctx,
            set,
            &[
                (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
                (1, s, instances),
                (2, s, &ch.channels),
                (3, s, &ch.times),
                (4, s, &ch.values),
                (5, s, &ch.rest),
                (6, s, locals),
            ],
        );
        Ok(set)
    }

    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, instances: u32, nodes: u32) {
        dispatch(ctx, cmd, &self.pipeline, &self.layout, set, grid_for(instances as u64 * nodes as u64, WORKGROUP));
    }
}
