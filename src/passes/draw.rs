//! Pass 4, draw (shaders/draw.wgsl): every instance of every primitive from the skinned-vertex
//! buffer (vertex pulling), textured and normal-mapped, into the offscreen colour target.

use super::cull::{CullBuffers, INDIRECT_DRAWS};
use super::{spirv, GpuCharacter};
use crate::gpu::commands::{
    bind_graphics_pipeline, bind_graphics_sets, bind_index_u32, draw_indexed_indirect, update_descriptor_sets, Sampler,
};
use crate::gpu::pipeline::{graphics_pipeline, write_buffers, GraphicsDesc, Layout, Pipeline};
use crate::gpu::{Buffer, Context, Image, Result};
use ash::vk;
use std::sync::Arc;

pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// Linear clear colour (a pale sky).
pub const CLEAR: [f32; 4] = [0.42, 0.52, 0.64, 1.0];

/// What the draw pass runs, for measuring where its time goes (`horde bench --draw-probe`):
/// everything, or one part taken away.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrawProbe {
    /// The real pass: textured, normal-mapped, lit.
    #[default]
    Full,
    /// A constant-colour fragment shader: the same vertices, triangles and pixels, no shading.
    Flat,
    /// Depth only: the constant fragment shader with colour writes off.
    DepthOnly,
    /// The vertex shader pulls and transforms every vertex, then sends it behind the far
    /// plane: vertex work and primitive assembly, no rasterisation.
    NoRaster,
}

impl DrawProbe {
    pub const ALL: [DrawProbe; 4] = [DrawProbe::Full, DrawProbe::Flat, DrawProbe::DepthOnly, DrawProbe::NoRaster];

    pub fn name(self) -> &'static str {
        match self {
            DrawProbe::Full => "full",
            DrawProbe::Flat => "flat",
            DrawProbe::DepthOnly => "depth-only",
            DrawProbe::NoRaster => "no-raster",
        }
    }
}

pub struct DrawPass {
    ctx: Arc<Context>,
    layout: Layout,
    pipeline: Pipeline,
    sampler: Sampler,
}

impl DrawPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32, probe: DrawProbe) -> Result<Self> {
        use vk::DescriptorType as T;
        let set0: &[T] = &[
            T::UNIFORM_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_BUFFER,
        ];
        // Binding 6 of set 0 and 4 of set 1 alias the frame constants and the material as
        // storage buffers: what the shaders branch on is read from those (see draw.wgsl on
        // lavapipe's inlined uniforms).
        let set1: &[T] = &[T::UNIFORM_BUFFER, T::SAMPLED_IMAGE, T::SAMPLED_IMAGE, T::SAMPLER, T::STORAGE_BUFFER];
        let layout = Layout::new(
            ctx,
            "draw",
            &[set0, set1],
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            max_sets,
        )?;
        let desc = GraphicsDesc {
            name: "draw",
            spirv: spirv::DRAW,
            vs_entry: if probe == DrawProbe::NoRaster { c"vs_noraster" } else { c"vs_main" },
            fs_entry: if matches!(probe, DrawProbe::Flat | DrawProbe::DepthOnly) { c"fs_flat" } else { c"fs_main" },
            color_format: COLOR_FORMAT,
            depth_format: DEPTH_FORMAT,
            cull: vk::CullModeFlags::BACK,
            depth_compare: vk::CompareOp::LESS,
            depth_write: true,
            color_write: probe != DrawProbe::DepthOnly,
        };
        let pipeline = graphics_pipeline(ctx, &desc, &layout)?;
        let sci = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .address_mode_u(vk::SamplerAddressMode::REPEAT)
            .address_mode_v(vk::SamplerAddressMode::REPEAT)
            .max_lod(vk::LOD_CLAMP_NONE);
        let sampler = Sampler::new(ctx, &sci)?;
        Ok(DrawPass { ctx: ctx.clone(), layout, pipeline, sampler })
    }

    /// Set 0: frame, skinned vertices, static attributes, instances.
    pub fn bind_frame(
        &self,
        frame: &Buffer,
        skinned: &Buffer,
        ch: &GpuCharacter,
        instances: &Buffer,
        cull: &CullBuffers,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let bufs = [
            (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
            (1, s, skinned),
            (2, s, &ch.attrs),
            (3, s, instances),
            (4, s, &cull.visible),
            (5, s, &cull.lod_lists),
            (6, s, frame),
        ];
        write_buffers(&self.ctx, set, &bufs);
        Ok(set)
    }

    /// Set 1 per material: uniform, base colour, normal map, sampler.
    pub fn bind_materials(&self, ch: &GpuCharacter) -> Result<Vec<vk::DescriptorSet>> {
        ch.materials
            .iter()
            .map(|m| {
                let set = self.layout.alloc(1)?;
                let flags = (4, vk::DescriptorType::STORAGE_BUFFER, &m.uniform);
                write_buffers(&self.ctx, set, &[(0, vk::DescriptorType::UNIFORM_BUFFER, &m.uniform), flags]);
                let img = |v: vk::ImageView| {
                    [vk::DescriptorImageInfo::default()
                        .image_view(v)
                        .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]
                };
                let (b, n) = (img(m.base.view), img(m.normal.view));
                let s = [vk::DescriptorImageInfo::default().sampler(self.sampler.raw)];
                let w = [
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(1)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(&b),
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(2)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(&n),
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(3)
                        .descriptor_type(vk::DescriptorType::SAMPLER)
                        .image_info(&s),
                ];
                // The set, views and sampler are live; the types match the layout.
                update_descriptor_sets(&self.ctx, &w);
                Ok(set)
            })
            .collect()
    }

    /// One instanced indexed draw per primitive, inside [`begin_rendering`].
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        material_sets: &[vk::DescriptorSet],
        ch: &GpuCharacter,
        cull: &CullBuffers,
    ) {
        let ctx = &self.ctx;
        let prims = ch.lods[0].draws.len();
        // The indirect buffer holds 4 x prims DrawIndexedIndirectCommands from word
        // INDIRECT_DRAWS (written by the cull pass).
        bind_graphics_pipeline(ctx, cmd, &self.pipeline);
        bind_graphics_sets(ctx, cmd, &self.layout, 0, &[frame_set]);
        bind_index_u32(ctx, cmd, &ch.indices);
        for (l, level) in ch.lods.iter().enumerate() {
            for (p, r) in level.draws.iter().enumerate() {
                bind_graphics_sets(ctx, cmd, &self.layout, 1, &[material_sets[r.material]]);
                let off = ((INDIRECT_DRAWS + 5 * (l * prims + p)) * 4) as u64;
                draw_indexed_indirect(ctx, cmd, &cull.indirect, off, 1, 20);
            }
        }
    }
}

/// Begin dynamic rendering into `color` (cleared to [`CLEAR`]) and `depth` (cleared to 1),
/// with the viewport flipped (negative height) so clip-space y points up as in glTF/OpenGL
/// and counter-clockwise triangles are front faces. `color` must be in
/// COLOR_ATTACHMENT_OPTIMAL, `depth` in DEPTH_ATTACHMENT_OPTIMAL.
pub fn begin_rendering(ctx: &Context, cmd: vk::CommandBuffer, color: &Image, depth: &Image) {
    let ext = color.extent;
    let ca = [vk::RenderingAttachmentInfo::default()
        .image_view(color.view)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: CLEAR } })];
    let da = vk::RenderingAttachmentInfo::default()
        .image_view(depth.view)
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 } });
    let ri = vk::RenderingInfo::default()
        .render_area(ext.into())
        .layer_count(1)
        .color_attachments(&ca)
        .depth_attachment(&da);
    let (w, h) = (ext.width as f32, ext.height as f32);
    let vp = vk::Viewport { x: 0.0, y: h, width: w, height: -h, min_depth: 0.0, max_depth: 1.0 };
    // The attachments are in the documented layouts (the caller's barriers).
    crate::gpu::commands::begin_rendering(ctx, cmd, &ri, vp, ext.into());
}

pub fn end_rendering(ctx: &Context, cmd: vk::CommandBuffer) {
    crate::gpu::commands::end_rendering(ctx, cmd);
}
