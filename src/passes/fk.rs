//! Pass 2, fk (shaders/fk.wgsl): model-space matrices and the skinning palette per instance.
//! Oracle: [`crate::anim::local_to_model`] and [`crate::anim::model_to_palette`].

use super::{spirv, GpuCharacter, WORKGROUP};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch, write_buffers, Layout, Pipeline};
use crate::gpu::{grid_for, Buffer, Context, Result};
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
}

impl FkPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "fk", &[&compute_types(7)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "fk", spirv::FK, c"main", &layout)?;
        Ok(FkPass { layout, pipeline })
    }

    /// Reads: frame, instances, locals, the character's hierarchy and inverse binds.
    /// Writes: globals (scratch, kept for read-back), palette.
    pub fn bind(&self, ctx: &Context, b: &FkBuffers, ch: &GpuCharacter) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        write_buffers(
            ctx,
            set,
            &[
                (0, vk::DescriptorType::UNIFORM_BUFFER, b.frame),
                (1, s, b.instances),
                (2, s, &ch.parents),
                (3, s, b.locals),
                (4, s, b.globals),
                (5, s, &ch.palette_nodes),
                (6, s, &ch.inverse_bind),
                (7, s, b.palette),
            ],
        );
        Ok(set)
    }

    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, instances: u32) {
        dispatch(ctx, cmd, &self.pipeline, &self.layout, set, grid_for(instances as u64, WORKGROUP));
    }
}
