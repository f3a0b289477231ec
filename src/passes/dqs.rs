//! Pass 2b, dq (shaders/dq.wgsl), recorded in the skin stage of DQS crowds only: each visible
//! instance's palette matrices as dual quaternions with their uniform scale, for the skin
//! pass's `main_dqs`. Oracle: [`crate::anim::dqs::palette_to_dq`].

use super::cull::{CullBuffers, FK_ARGS};
use super::spirv;
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch_indirect, write_buffers, Layout, Pipeline};
use crate::gpu::{Buffer, Context, Result};
use ash::vk;
use std::sync::Arc;

/// How a crowd's skeletal instances move their vertices.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Skinning {
    /// Linear blend skinning (the blended matrix).
    #[default]
    Lbs,
    /// Dual-quaternion skinning (Kavan et al. 2007), LBS for vertices with a non-uniform scale.
    Dqs,
}

impl Skinning {
    pub fn name(self) -> &'static str {
        match self {
            Skinning::Lbs => "lbs",
            Skinning::Dqs => "dqs",
        }
    }
}

pub struct DqPass {
    layout: Layout,
    pipeline: Pipeline,
}

impl DqPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "dq", &[&compute_types(4)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let pipeline = compute_pipeline(ctx, "dq", spirv::DQ, c"main", &layout)?;
        Ok(DqPass { layout, pipeline })
    }

    /// Reads: frame, the palette, the counters. Writes: the dual-quaternion palette.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        palette: &Buffer,
        palette_dq: &Buffer,
        cull: &CullBuffers,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
            (1, s, palette),
            (2, s, palette_dq),
            (3, s, &cull.counters),
            (4, s, &cull.fk_list),
        ];
        write_buffers(ctx, set, &bufs);
        Ok(set)
    }

    /// One invocation per visible instance (the fk pass's grid).
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet, cull: &CullBuffers) {
        dispatch_indirect(ctx, cmd, &self.pipeline, &self.layout, set, &[], &cull.indirect, FK_ARGS);
    }
}
