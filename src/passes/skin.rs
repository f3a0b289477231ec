//! Pass 3, skin (shaders/skin.wgsl): LBS (`main`) or DQS (`main_dqs`) of every visible
//! instance's vertices at its LOD into its range of the skinned-vertex pool; one indirect
//! dispatch per LOD. Oracles: [`crate::anim::skin_primitive`],
//! [`crate::anim::dqs::skin_primitive_dqs`].

use super::cull::{skin_args, CullBuffers, LOD_PARAMS_STRIDE};
use super::dqs::Skinning;
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{
    compute_pipeline, dispatch_indirect, write_buffers, write_dynamic_uniform, Layout, Pipeline,
};
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

pub struct SkinPass {
    layout: Layout,
    /// LBS and DQS, each without and with the path for vertices of more than 4 influences
    /// (a character uses the wide variant only when it has such vertices).
    lbs: [Pipeline; 2],
    dqs: [Pipeline; 2],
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
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
        ];
        let layout = Layout::new(ctx, "skin", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let lbs = [
            compute_pipeline(ctx, "skin", spirv::SKIN, c"main", &layout)?,
            compute_pipeline(ctx, "skin (8 influences)", spirv::SKIN, c"main_wide", &layout)?,
        ];
        let dqs = [
            compute_pipeline(ctx, "skin (DQS)", spirv::SKIN, c"main_dqs", &layout)?,
            compute_pipeline(ctx, "skin (DQS, 8 influences)", spirv::SKIN, c"main_dqs_wide", &layout)?,
        ];
        Ok(SkinPass { layout, lbs, dqs })
    }

    /// Reads: frame, palette (and for DQS its dual quaternions; LBS binds the palette there
    /// too and never reads it), bind-pose vertices of every LOD, the visible and per-LOD lists.
    /// Writes: skinned vertices (the pool).
    #[allow(clippy::too_many_arguments)]
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        palette: &Buffer,
        palette_dq: &Buffer,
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
            (8, s, &ch.extra_influences),
            (9, s, palette_dq),
        ];
        write_buffers(ctx, set, &bufs);
        // The LOD parameters: one 16-byte block per LOD, selected by dynamic offset.
        write_dynamic_uniform(ctx, set, 7, &cull.lod_params, 16);
        Ok(set)
    }

    /// One dispatch per skeletal LOD (`lods`), grids from the cull pass; `wide`: the
    /// character has vertices with more than 4 influences.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        cull: &CullBuffers,
        mode: Skinning,
        wide: bool,
        lods: std::ops::Range<usize>,
    ) {
        let p = match mode {
            Skinning::Lbs => &self.lbs[wide as usize],
            Skinning::Dqs => &self.dqs[wide as usize],
        };
        for l in lods {
            let off = [(l as u64 * LOD_PARAMS_STRIDE) as u32];
            dispatch_indirect(ctx, cmd, p, &self.layout, set, &off, &cull.indirect, skin_args(l));
        }
    }
}
