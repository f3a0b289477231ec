//! Pass 2, fk (shaders/fk.wgsl): model-space matrices and the skinning palette per visible
//! instance. Oracle: [`crate::anim::local_to_model`] and [`crate::anim::model_to_palette`].

use super::cull::{CullBuffers, FK_ARGS};
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct FkPass {
    layout: Layout,
    pipeline: Pipeline,
}

pub struct FkBuffers<'a> {
    pub frame: &'a Buffer,
    pub instances: &'a Buffer,
    pub locals: &'a Buffer,
    pub globals: &'a Buffer,
    pub palette: &'a Buffer,
    pub cull: &'a CullBuffers,
    pub ik: &'a Buffer,
}

impl FkPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "fk", &[&compute_types(11)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "fk", spirv::FK, c"main", &layout)?;
        Ok(FkPass { layout, pipeline })
    }

    /// Reads: frame, instances, locals, the hierarchy and inverse binds, the visible list, the
    /// IK overrides.
    /// Writes: globals (scratch, kept for read-back), palette.
    pub fn bind(&self, ctx: &Context, b: &FkBuffers, ch: &GpuCharacter) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, b.frame),
            (1, s, b.instances),
            (2, s, &ch.parents),
            (3, s, b.locals),
            (4, s, b.globals),
            (5, s, &ch.palette_nodes),
            (6, s, &ch.inverse_bind),
            (7, s, b.palette),
            (8, s, &b.cull.visible),
            (9, s, &b.cull.counters),
            (10, s, b.ik),
            (11, s, &b.cull.fk_list),
        ];
        write_buffers(ctx, set, &bufs);
        Ok(set)
    }

    /// Grid from the cull pass: one invocation per visible skeletal instance.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers) {
        dispatch_indirect(ctx, cmd, &self.pipeline, &self.layout, set, &[], &cull.indirect, FK_ARGS);
    }
}
