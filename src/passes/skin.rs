//! Pass 3, skin (shaders/skin.wgsl): LBS (`main`) or DQS (`main_dqs`) of every visible
//! instance's vertices at its LOD into its range of the skinned-vertex pool; one indirect
//! dispatch per LOD. For the LODs up to the facial LOD of a character with morph targets, the
//! `_morph` variants apply the instance's active targets first (passes::morph). Oracles:
//! [`crate::anim::morph::morph_primitive`], [`crate::anim::skin_primitive`],
//! [`crate::anim::dqs::skin_primitive_dqs`].

use super::cull::{skin_args, CullBuffers, LOD_PARAMS_STRIDE};
use super::dqs::Skinning;
use super::{spirv, GpuCharacter};
use crate::gpu::pipeline::{
    compute_pipeline, dispatch_indirect, write_buffers, write_dynamic_uniform, Layout, Pipeline,
};
use crate::gpu::table::write_tables;
use crate::gpu::{Buffer, Context, Result, Table};
use ash::vk;
use std::sync::Arc;

pub struct SkinPass {
    layout: Layout,
    /// Per skinning (LBS, DQS), indexed by [`variant`]: without and with the path for
    /// vertices of more than 4 influences (a character uses the wide variant only when it has
    /// such vertices), and without and with the morph stage (only LODs that morph pay for
    /// it). Only the variants some character uses are built (each costs a compile).
    pipelines: [[Option<Pipeline>; 4]; 2],
}

/// One skin pipeline: how it skins, whether it has the wide path, whether it morphs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SkinVariant {
    pub mode: Skinning,
    pub wide: bool,
    pub morph: bool,
}

fn variant(v: SkinVariant) -> (usize, usize) {
    (matches!(v.mode, Skinning::Dqs) as usize, v.wide as usize + 2 * v.morph as usize)
}

/// The buffers one skin set reads and writes.
pub struct SkinBuffers<'a> {
    pub frame: &'a Buffer,
    pub instances: &'a Buffer,
    /// The palette as a table (copied from fk's buffer before the pass).
    pub palette: &'a Table,
    /// DQS: the dual-quaternion palette; LBS binds `palette` here and never reads it.
    pub palette_dq: &'a Buffer,
    pub skinned: &'a Buffer,
    pub cull: &'a CullBuffers,
    /// The frame's compact list of active morph targets of the character.
    pub morph_active: &'a Buffer,
}

impl SkinPass {
    /// The pass with the pipelines of the `used` variants.
    pub fn new(ctx: &Arc<Context>, max_sets: u32, used: &[SkinVariant]) -> Result<Self> {
        use vk::DescriptorType as T;
        let types = [
            T::UNIFORM_BUFFER,
            T::STORAGE_IMAGE,
            T::STORAGE_IMAGE,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::UNIFORM_BUFFER_DYNAMIC,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
        ];
        let layout = Layout::new(ctx, "skin", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let mut pipelines: [[Option<Pipeline>; 4]; 2] = Default::default();
        for &v in used {
            let (m, k) = variant(v);
            if pipelines[m][k].is_some() {
                continue;
            }
            let entry = [
                [c"main", c"main_wide", c"main_morph", c"main_wide_morph"],
                [c"main_dqs", c"main_dqs_wide", c"main_dqs_morph", c"main_dqs_wide_morph"],
            ][m][k];
            let name = format!(
                "skin ({}{}{})",
                ["LBS", "DQS"][m],
                if v.wide { ", 8 influences" } else { "" },
                if v.morph { ", morphs" } else { "" }
            );
            pipelines[m][k] = Some(compute_pipeline(ctx, &name, spirv::SKIN, entry, &layout)?);
        }
        Ok(SkinPass { layout, pipelines })
    }

    /// Reads: frame, palette (and for DQS its dual quaternions), bind-pose vertices of every
    /// LOD, the visible and per-LOD lists, the instances and morph tables. Writes: skinned
    /// vertices (the pool).
    pub fn bind(&self, ctx: &Context, b: &SkinBuffers, ch: &GpuCharacter) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, b.frame),
            (3, s, b.skinned),
            (4, s, &b.cull.visible),
            (5, s, &b.cull.counters),
            (6, s, &b.cull.lod_lists),
            (8, s, &ch.extra_influences),
            (9, s, b.palette_dq),
            (10, s, b.instances),
            (11, s, b.morph_active),
            (12, s, &ch.morph_index),
            (13, s, &ch.morph_deltas),
        ];
        write_buffers(ctx, set, &bufs);
        write_tables(ctx, set, &[(1, b.palette), (2, &ch.vertices)]);
        // The LOD parameters: one 16-byte block per LOD, selected by dynamic offset.
        write_dynamic_uniform(ctx, set, 7, &b.cull.lod_params, 16);
        Ok(set)
    }

    /// One dispatch per skeletal LOD (`lods`), grids from the cull pass; `wide`: the
    /// character has vertices with more than 4 influences; LODs in `morph` apply morph
    /// targets first.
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
        morph: std::ops::Range<usize>,
    ) {
        for l in lods {
            let (m, k) = variant(SkinVariant { mode, wide, morph: morph.contains(&l) });
            let p = self.pipelines[m][k].as_ref().expect("the renderer built the skin variants its characters use");
            let off = [(l as u64 * LOD_PARAMS_STRIDE) as u32];
            dispatch_indirect(ctx, cmd, p, &self.layout, set, &off, &cull.indirect, skin_args(l));
        }
    }
}
