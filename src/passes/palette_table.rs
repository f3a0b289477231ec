//! Between fk and skin (shaders/palette_table.wgsl): every skeletal visible slot's palette
//! from fk's buffer into the palette table the skin pass reads (gpu::table). An indirect
//! dispatch on fk's grid, so it costs what is visible: a whole-buffer copy of a 100,000-slot
//! chunk was 105 MB a frame whatever was in view. Timed with the skin stage.

use super::cull::{CullBuffers, FK_ARGS};
use super::spirv;
use crate::gpu::pipeline::{compute_pipeline, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::table::write_tables;
use crate::gpu::{Buffer, Context, Result, Table};
use ash::vk;
use std::sync::Arc;

pub struct PaletteTablePass {
    layout: Layout,
    pipeline: Pipeline,
}

impl PaletteTablePass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        use vk::DescriptorType as T;
        let types = [T::UNIFORM_BUFFER, T::STORAGE_BUFFER, T::STORAGE_IMAGE, T::STORAGE_BUFFER, T::STORAGE_BUFFER];
        let layout = Layout::new(ctx, "palette table", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "palette table", spirv::PALETTE_TABLE, c"main", &layout)?;
        Ok(PaletteTablePass { layout, pipeline })
    }

    /// Reads: frame, palette, the skeletal list and its count. Writes: the palette table.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        palette: &Buffer,
        table: &Table,
        cull: &CullBuffers,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
            (1, s, palette),
            (3, s, &cull.counters),
            (4, s, &cull.fk_list),
        ];
        write_buffers(ctx, set, &bufs);
        write_tables(ctx, set, &[(2, table)]);
        Ok(set)
    }

    /// Grid from the cull pass (fk's): one invocation per skeletal visible slot.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers) {
        dispatch_indirect(ctx, cmd, &self.pipeline, &self.layout, set, &[], &cull.indirect, FK_ARGS);
    }
}
