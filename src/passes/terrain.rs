//! The terrain's draw (shaders/terrain.wgsl), in the same render pass as the characters.
//! Static geometry, uploaded once.

use super::draw::{COLOR_FORMAT, DEPTH_FORMAT};
use super::spirv;
use crate::gpu::pipeline::{graphics_pipeline, write_buffers, GraphicsDesc, Layout, Pipeline};
use crate::gpu::{Buffer, Context, GpuError, Result};
use ash::vk;
use glam::Vec3;
use std::sync::Arc;

pub struct TerrainPass {
    ctx: Arc<Context>,
    layout: Layout,
    pipeline: Pipeline,
    /// Read by the vertex shader through `sets`; kept alive here.
    _vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    sets: Vec<vk::DescriptorSet>,
    pub bytes: u64,
}

/// Device bytes of the terrain mesh of `resolution` cells a side ([`TerrainPass::new`]'s
/// buffers: 24-byte vertices, 32-bit indices), for the memory estimate made before anything
/// is allocated.
pub fn terrain_bytes(resolution: u32) -> u64 {
    let n = resolution as u64;
    (n + 1) * (n + 1) * 24 + n * n * 6 * 4
}

impl TerrainPass {
    /// Upload a triangle mesh (counter-clockwise seen from above); one descriptor set per
    /// frame constants buffer in `frames`.
    pub fn new(
        ctx: &Arc<Context>,
        positions: &[Vec3],
        normals: &[Vec3],
        indices: &[u32],
        frames: &[&Buffer],
    ) -> Result<Self> {
        use vk::DescriptorType as T;
        let layout = Layout::new(
            ctx,
            "terrain",
            &[&[T::UNIFORM_BUFFER, T::STORAGE_BUFFER]],
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            frames.len() as u32,
        )?;
        let desc = GraphicsDesc {
            name: "terrain",
            spirv: spirv::TERRAIN,
            vs_entry: c"vs_main",
            fs_entry: c"fs_main",
            color_format: COLOR_FORMAT,
            depth_format: DEPTH_FORMAT,
            cull: vk::CullModeFlags::BACK,
            depth_compare: vk::CompareOp::LESS,
            depth_write: true,
            color_write: true,
        };
        let pipeline = graphics_pipeline(ctx, &desc, &layout)?;
        let limit = ctx.device_limits.storage_buffer_bytes();
        let vertex_bytes = positions.len() as u64 * 24;
        if vertex_bytes > limit {
            return Err(GpuError::Limit(format!(
                "the terrain's {} vertices take {vertex_bytes} bytes, more than the largest storage buffer this device binds ({limit} bytes); lower terrain.resolution",
                positions.len()
            )));
        }
        let verts: Vec<[f32; 6]> = positions.iter().zip(normals).map(|(p, n)| [p.x, p.y, p.z, n.x, n.y, n.z]).collect();
        let vertices = Buffer::with_data(
            ctx,
            "terrain vertices",
            bytemuck::cast_slice(&verts),
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?;
        let indices_buf = Buffer::with_data(
            ctx,
            "terrain indices",
            bytemuck::cast_slice(indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        let mut sets = Vec::new();
        for f in frames {
            let set = layout.alloc(0)?;
            write_buffers(ctx, set, &[(0, T::UNIFORM_BUFFER, f), (1, T::STORAGE_BUFFER, &vertices)]);
            sets.push(set);
        }
        let bytes = vertices.size + indices_buf.size;
        Ok(TerrainPass {
            ctx: ctx.clone(),
            layout,
            pipeline,
            _vertices: vertices,
            indices: indices_buf,
            index_count: indices.len() as u32,
            sets,
            bytes,
        })
    }

    /// Draw inside the render pass, with the descriptor set of frame slot `slot`.
    pub fn record(&self, cmd: vk::CommandBuffer, slot: usize) {
        use crate::gpu::commands::{bind_graphics_pipeline, bind_graphics_sets, bind_index_u32, draw_indexed};
        let ctx = &self.ctx;
        bind_graphics_pipeline(ctx, cmd, &self.pipeline);
        bind_graphics_sets(ctx, cmd, &self.layout, 0, &[self.sets[slot]]);
        bind_index_u32(ctx, cmd, &self.indices);
        // The index buffer holds the mesh's index_count indices.
        draw_indexed(ctx, cmd, self.index_count);
    }
}
