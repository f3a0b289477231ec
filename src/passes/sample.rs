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
    /// Indexed [grid][additive][scale][cubic]: with and without the binary key search
    /// (characters whose every channel is on a key grid need none: `GpuCharacter::key_grid`),
    /// without and with the additive stage (batches without additive layers skip it), without
    /// and with sampled scales (`GpuCharacter::animates_scale`), without and with the
    /// CUBICSPLINE stage (`GpuCharacter::cubic`). Only the kinds some character uses are built.
    pipelines: Vec<Option<Pipeline>>,
}

/// What a character's clips need of the sample pass (its variant, with or without the
/// additive stage per batch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleKind {
    /// Every channel on a key grid: no binary search.
    pub key_grid: bool,
    /// Some clip animates scale.
    pub scale: bool,
    /// Some channel is CUBICSPLINE.
    pub cubic: bool,
}

impl SampleKind {
    pub fn of(ch: &GpuCharacter) -> SampleKind {
        SampleKind { key_grid: ch.key_grid, scale: ch.animates_scale, cubic: ch.cubic }
    }

    fn index(self, additive: bool) -> usize {
        (self.key_grid as usize) << 3 | (additive as usize) << 2 | (self.scale as usize) << 1 | self.cubic as usize
    }
}

impl SamplePass {
    /// The pass with the variants of the `used` kinds, each with and without the additive
    /// stage.
    pub fn new(ctx: &Arc<Context>, max_sets: u32, used: &[SampleKind]) -> Result<Self> {
        let mut types = compute_types(6);
        types[2] = vk::DescriptorType::STORAGE_IMAGE;
        let layout = Layout::new(ctx, "sample", &[&types], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let mut pipelines = Vec::new();
        for i in 0..16 {
            let (g, a, s, c) = (i >> 3, (i >> 2) & 1, (i >> 1) & 1, i & 1);
            let kind = SampleKind { key_grid: g == 1, scale: s == 1, cubic: c == 1 };
            if !used.contains(&kind) {
                pipelines.push(None);
                continue;
            }
            let entry = std::ffi::CString::new(format!("sample_g{g}_a{a}_s{s}_c{c}")).expect("no NUL");
            let name = format!("sample (key grid {g}, additive {a}, scale {s}, cubic {c})");
            pipelines.push(Some(compute_pipeline(ctx, &name, spirv::SAMPLE, &entry, &layout)?));
        }
        Ok(SamplePass { layout, pipelines })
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
            (6, s, instances),
        ];
        write_buffers(ctx, set, &bufs);
        write_tables(ctx, set, &[(2, &ch.clips)]);
        Ok(set)
    }

    /// Grid from the cull pass: visible instances x nodes. `kind`: the character's
    /// ([`SampleKind::of`]); `additive`: some instance of the batch has an additive layer (else
    /// the variant without the additive stage runs).
    pub fn record(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        cull: &CullBuffers,
        kind: SampleKind,
        additive: bool,
    ) {
        let p = self.pipelines[kind.index(additive)]
            .as_ref()
            .expect("the renderer built the sample variants of its characters");
        dispatch_indirect(ctx, cmd, p, &self.layout, set, &[], &cull.indirect, SAMPLE_ARGS);
    }
}
