//! Pass 3, skin (shaders/skin.wgsl): LBS of every instance's vertices into the skinned-vertex
//! buffer. Oracle: [`crate::anim::skin_primitive`].

use super::{spirv, GpuCharacter, WORKGROUP};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch, write_buffers, Layout, Pipeline};
use crate::gpu::{grid_for, Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SkinPass {
    layout: Layout,
    pipeline: Pipeline,
}

impl SkinPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "skin", &[&compute_types(3)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "skin", spirv::SKIN, c"main", &layout)?;
        Ok(SkinPass { layout, pipeline })
    }

    /// Reads: frame, palette, bind-pose vertices. Writes: skinned vertices.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        palette: &Buffer,
        ch: &GpuCharacter,
        skinned: &Buffer,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        write_buffers(
            ctx,
            set,
            &[(0, vk::DescriptorType::UNIFORM_BUFFER, frame), (1, s, palette), (2, s, &ch.vertices), (3, s, skinned)],
        );
        Ok(set)
    }

    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, instances: u32, vertices: u32) {
        dispatch(ctx, cmd, &self.pipeline, &self.layout, set, grid_for(instances as u64 * vertices as u64, WORKGROUP));
    }
}
