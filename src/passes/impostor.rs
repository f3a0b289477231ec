//! Pass 4b, impostors (shaders/impostor.wgsl): the far instances the cull pass listed as
//! impostors, one camera-facing quad each, drawn from the character's baked atlas
//! (bake/impostor.rs) inside the same render pass as the meshes, depth-tested and writing the
//! depth of the surface they show. The rules it mirrors are anim::impostor's.

use super::cull::{impostor_draw_word, CullBuffers};
use super::spirv;
use crate::anim::impostor::ImpostorAtlas;
use crate::asset::Model;
use crate::gpu::commands::{
    bind_graphics_pipeline, bind_graphics_sets, draw_indirect, update_descriptor_sets, Sampler,
};
use crate::gpu::pipeline::{graphics_pipeline, write_buffers, GraphicsDesc, Layout, Pipeline};
use crate::gpu::{Buffer, Context, GpuError, Image, Result};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use std::sync::Arc;

/// Pitch rows an atlas may have (`ImpostorParams::pitches` in the shader).
pub const MAX_PITCHES: usize = 8;

/// `ImpostorParams` in shaders/impostor.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ImpostorParamsGpu {
    pub centre: [f32; 4],
    pub yaws: u32,
    pub pitch_count: u32,
    pub phases: u32,
    pub cell: u32,
    pub size: [f32; 2],
    pub rest_entry: u32,
    pub _pad: u32,
    pub pitches: [[f32; 4]; 2],
}

/// `ImpostorClip` in shaders/impostor.wgsl: per model clip, its entry and duration.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ImpostorClipGpu {
    pub entry: u32,
    pub duration: f32,
}

/// A character's atlas on the GPU: both images, the layout and the clip table.
pub struct GpuImpostor {
    pub params: Buffer,
    pub clips: Buffer,
    /// Per view (pitch row · yaws + yaw), the part of its cells any texel covers.
    pub rects: Buffer,
    pub albedo: Image,
    pub normal: Image,
    /// Device bytes of the images and tables.
    pub bytes: u64,
}

impl GpuImpostor {
    pub fn new(ctx: &Arc<Context>, model: &Model, atlas: &ImpostorAtlas) -> Result<GpuImpostor> {
        let l = &atlas.layout;
        let bad = |msg: String| Err(GpuError::Limit(format!("{}: impostor atlas: {msg}", model.source)));
        if l.pitches.is_empty() || l.pitches.len() > MAX_PITCHES {
            return bad(format!("{} pitch rows; 1 to {MAX_PITCHES} are drawn", l.pitches.len()));
        }
        if atlas.entries.is_empty() || l.yaws == 0 || l.phases == 0 || l.cell == 0 {
            return bad("empty layout".into());
        }
        let (w, h) = l.extent(atlas.entries.len());
        let texels = w as usize * h as usize * 4;
        if (w, h) != (atlas.width, atlas.height) || atlas.albedo.len() != texels || atlas.normal.len() != texels {
            return bad(format!("images of {}x{} do not match the layout's {w}x{h}", atlas.width, atlas.height));
        }
        let max = ctx.device_limits.max_image_dimension_2d;
        if w > max || h > max {
            return bad(format!("{w}x{h} texels, more than this device's maxImageDimension2D ({max})"));
        }
        let mut pitches = [[0f32; 4]; 2];
        for (p, &v) in l.pitches.iter().enumerate() {
            pitches[p / 4][p % 4] = v;
        }
        let params = ImpostorParamsGpu {
            centre: atlas.centre.extend(atlas.radius).to_array(),
            yaws: l.yaws,
            pitch_count: l.pitches.len() as u32,
            phases: l.phases,
            cell: l.cell,
            size: [w as f32, h as f32],
            rest_entry: atlas.entries.len() as u32 - 1,
            _pad: 0,
            pitches,
        };
        let mut table: Vec<ImpostorClipGpu> = (0..model.clips.len() as u32)
            .map(|c| {
                let entry = atlas.entry_of(c);
                ImpostorClipGpu { entry, duration: atlas.entries[entry as usize].duration }
            })
            .collect();
        table.resize(table.len().max(1), ImpostorClipGpu::default());
        let s = vk::BufferUsageFlags::STORAGE_BUFFER;
        let name = &model.source;
        let params = Buffer::with_data(ctx, &format!("{name}: impostor parameters"), bytemuck::bytes_of(&params), s)?;
        let clips = Buffer::with_data(ctx, &format!("{name}: impostor clips"), bytemuck::cast_slice(&table), s)?;
        let albedo =
            Image::texture_rgba8_levels(ctx, &format!("{name}: impostor albedo"), w, h, &atlas.albedo, true, false)?;
        let normal =
            Image::texture_rgba8_levels(ctx, &format!("{name}: impostor normals"), w, h, &atlas.normal, false, false)?;
        let rects = Buffer::with_data(
            ctx,
            &format!("{name}: impostor view rectangles"),
            bytemuck::cast_slice(&covered_rects(atlas)),
            s,
        )?;
        let bytes = params.size + clips.size + rects.size + 2 * texels as u64;
        Ok(GpuImpostor { params, clips, rects, albedo, normal, bytes })
    }
}

/// Per view (pitch row `p`, yaw `j`, at `p * yaws + j`), the part of its cells (every entry
/// and phase frame) that any texel covers, as (x0, y0, x1, y1) in 0..1 of a cell (y down),
/// half a texel larger all round for filtering; the whole cell for a view with nothing
/// covered. The impostor quad spans the union of its two views' rectangles (a front view is
/// much narrower than a cell).
pub fn covered_rects(atlas: &ImpostorAtlas) -> Vec<[f32; 4]> {
    let l = &atlas.layout;
    let (cell, w, pitches) = (l.cell as usize, atlas.width as usize, l.pitches.len());
    let mut boxes = vec![(cell, cell, 0usize, 0usize); pitches * l.yaws as usize];
    for (i, px) in atlas.albedo.chunks_exact(4).enumerate() {
        if px[3] != 0 {
            let (tx, ty) = (i % w, i / w);
            let view = ((ty / cell) % pitches) * l.yaws as usize + tx / cell;
            let (x, y) = (tx % cell, ty % cell);
            let b = &mut boxes[view];
            *b = (b.0.min(x), b.1.min(y), b.2.max(x + 1), b.3.max(y + 1));
        }
    }
    let f = |t: usize, pad: f32| ((t as f32 + pad) / cell as f32).clamp(0.0, 1.0);
    boxes
        .into_iter()
        .map(|(x0, y0, x1, y1)| match x0 < x1 {
            true => [f(x0, -0.5), f(y0, -0.5), f(x1, 0.5), f(y1, 0.5)],
            false => [0.0, 0.0, 1.0, 1.0],
        })
        .collect()
}

pub struct ImpostorPass {
    ctx: Arc<Context>,
    layout: Layout,
    /// Coverage into depth, then shading where the depth is equal (shaders/impostor.wgsl).
    depth: Pipeline,
    pipeline: Pipeline,
    sampler: Sampler,
}

impl ImpostorPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32, color: vk::Format, depth: vk::Format) -> Result<Self> {
        use vk::DescriptorType as T;
        let set0: &[T] = &[T::UNIFORM_BUFFER, T::STORAGE_BUFFER, T::STORAGE_BUFFER, T::STORAGE_BUFFER];
        let set1: &[T] =
            &[T::STORAGE_BUFFER, T::STORAGE_BUFFER, T::SAMPLED_IMAGE, T::SAMPLED_IMAGE, T::SAMPLER, T::STORAGE_BUFFER];
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let layout = Layout::new(ctx, "impostor", &[set0, set1], stages, max_sets)?;
        let desc = GraphicsDesc {
            name: "impostor depth",
            spirv: spirv::IMPOSTOR,
            vs_entry: c"vs_main",
            fs_entry: c"fs_depth",
            color_format: color,
            depth_format: depth,
            cull: vk::CullModeFlags::NONE,
            depth_compare: vk::CompareOp::LESS,
            depth_write: true,
            color_write: false,
        };
        let depth_pipeline = graphics_pipeline(ctx, &desc, &layout)?;
        let shade = GraphicsDesc {
            name: "impostor",
            fs_entry: c"fs_main",
            depth_compare: vk::CompareOp::EQUAL,
            depth_write: false,
            color_write: true,
            ..desc
        };
        let pipeline = graphics_pipeline(ctx, &shade, &layout)?;
        let sci = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        let sampler = Sampler::new(ctx, &sci)?;
        Ok(ImpostorPass { ctx: ctx.clone(), layout, depth: depth_pipeline, pipeline, sampler })
    }

    /// Set 0 of one chunk and slot: frame, instances, the chunk's impostor list.
    pub fn bind_frame(&self, frame: &Buffer, instances: &Buffer, cull: &CullBuffers) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        write_buffers(
            &self.ctx,
            set,
            &[
                (0, vk::DescriptorType::UNIFORM_BUFFER, frame),
                (1, s, instances),
                (2, s, &cull.impostor_list),
                (3, s, frame),
            ],
        );
        Ok(set)
    }

    /// Set 1 of a character: its atlas.
    pub fn bind_atlas(&self, atlas: &GpuImpostor) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(1)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        write_buffers(&self.ctx, set, &[(0, s, &atlas.params), (1, s, &atlas.clips), (5, s, &atlas.rects)]);
        let img = |v: vk::ImageView| {
            [vk::DescriptorImageInfo::default().image_view(v).image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]
        };
        let (a, n) = (img(atlas.albedo.view), img(atlas.normal.view));
        let smp = [vk::DescriptorImageInfo::default().sampler(self.sampler.raw)];
        let write = |binding: u32, ty: vk::DescriptorType| {
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(binding).descriptor_type(ty)
        };
        let w = [
            write(2, vk::DescriptorType::SAMPLED_IMAGE).image_info(&a),
            write(3, vk::DescriptorType::SAMPLED_IMAGE).image_info(&n),
            write(4, vk::DescriptorType::SAMPLER).image_info(&smp),
        ];
        update_descriptor_sets(&self.ctx, &w);
        Ok(set)
    }

    /// The chunk's impostors, inside the render pass: the depth draw, then the shading draw,
    /// each one indirect draw of 6 vertices per listed instance (the instance count comes
    /// from the cull pass's `finalize`).
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        atlas_set: vk::DescriptorSet,
        cull: &CullBuffers,
        prims: usize,
    ) {
        let ctx = &self.ctx;
        let at = (impostor_draw_word(prims) * 4) as u64;
        bind_graphics_sets(ctx, cmd, &self.layout, 0, &[frame_set, atlas_set]);
        for p in [&self.depth, &self.pipeline] {
            bind_graphics_pipeline(ctx, cmd, p);
            draw_indirect(ctx, cmd, &cull.indirect, at);
        }
    }
}
