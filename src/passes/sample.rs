//! Pass 1, sample (shaders/sample.wgsl): local TRS per (visible instance, node), each
//! instance's clip layers sampled and blended through their masks, additive layers on top.
//! Oracle: [`crate::anim::sample_layered`].

use super::cull::{CullBuffers, SAMPLE_ARGS};
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::table::write_tables;
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SamplePass {
    layout: Layout,
    /// With the additive stage, and without it (for batches without additive layers).
    pipeline: Pipeline,
    no_additive: Pipeline,
}

impl SamplePass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let mut types = compute_types(5);
        types[2] = vk::DescriptorType::STORAGE_IMAGE;
        let layout = Layout::new(ctx, "sample", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "sample", spirv::SAMPLE, c"main", &layout)?;
        let no_additive = compute_pipeline(ctx, "sample (no additive)", spirv::SAMPLE, c"main_no_additive", &layout)?;
        Ok(SamplePass { layout, pipeline, no_additive })
    }

    /// Reads: frame, instances, the character's clip table (clips, rest pose, masks,
    /// additive references), the update list.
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
            (3, s, locals),
            (4, s, &cull.update_list),
            (5, s, &cull.counters),
        ];
        write_buffers(ctx, set, &bufs);
        write_tables(ctx, set, &[(2, &ch.clips)]);
        Ok(set)
    }

    /// Grid from the cull pass: visible instances x nodes. `additive`: some instance of the
    /// batch has an additive layer (else the variant without the additive stage runs).
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers, additive: bool) {
        let p = if additive { &self.pipeline } else { &self.no_additive };
        dispatch_indirect(ctx, cmd, p, &self.layout, set, &[], &cull.indirect, SAMPLE_ARGS);
    }
}
