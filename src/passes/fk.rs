//! Pass 2, fk (shaders/fk.wgsl): model-space matrices and the skinning palette per visible
//! instance. Oracle: [`crate::anim::local_to_model`] and [`crate::anim::model_to_palette`].

use super::cull::{CullBuffers, FK_ARGS};
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::table::write_tables;
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct FkPass {
    layout: Layout,
    /// With the IK overrides, without them (for frames whose character has none), and with
    /// them writing every node's model matrix (for renderers that read them back).
    pipeline: Pipeline,
    no_ik: Pipeline,
    models: Option<Pipeline>,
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
        let mut types = compute_types(9);
        types[2] = vk::DescriptorType::STORAGE_IMAGE;
        let layout = Layout::new(ctx, "fk", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "fk", spirv::FK, c"main", &layout)?;
        let no_ik = compute_pipeline(ctx, "fk (no IK)", spirv::FK, c"main_no_ik", &layout)?;
        Ok(FkPass { layout, pipeline, no_ik, models: None })
    }

    /// Build the variant that keeps every model matrix (only renderers that read them back
    /// pay for its creation).
    pub fn build_models(&mut self, ctx: &Arc<Context>) -> Result<()> {
        if self.models.is_none() {
            self.models = Some(compute_pipeline(ctx, "fk (model matrices)", spirv::FK, c"main_models", &self.layout)?);
        }
        Ok(())
    }

    /// Reads: frame, instances, locals, the skeleton table, the visible list, the IK overrides.
    /// Writes: globals (the model matrices FK keeps, every node's when the frame asks for
    /// read-back), palette.
    pub fn bind(&self, ctx: &Context, b: &FkBuffers, ch: &GpuCharacter) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, b.frame),
            (1, s, b.instances),
            (3, s, b.locals),
            (4, s, b.globals),
            (5, s, b.palette),
            (6, s, &b.cull.visible),
            (7, s, &b.cull.counters),
            (8, s, b.ik),
            (9, s, &b.cull.fk_list),
        ];
        write_buffers(ctx, set, &bufs);
        write_tables(ctx, set, &[(2, &ch.skeleton)]);
        Ok(set)
    }

    /// Grid from the cull pass: one invocation per visible skeletal instance. `ik`: the
    /// frame has IK corrections for this character (else the variant without IK runs);
    /// `models`: keep every node's model matrix (`Renderer::keep_models`).
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        cull: &CullBuffers,
        ik: bool,
        models: bool,
    ) {
        let p = match (models, ik) {
            (true, _) => self.models.as_ref().expect("Renderer::keep_model_matrices built it"),
            (false, true) => &self.pipeline,
            (false, false) => &self.no_ik,
        };
        dispatch_indirect(ctx, cmd, p, &self.layout, set, &[], &cull.indirect, FK_ARGS);
    }
}
