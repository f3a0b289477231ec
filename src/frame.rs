//! One frame: the order of the passes, the barriers between them, and the timestamps around
//! each. Owns the per-frame buffers for up to `max_instances` instances of one character.
//!
//! ```text
//! host: write Frame + Instance[] (mapped) ─► sample ─► fk ─► skin ─► draw ─► copy colour to read-back
//!                                          compute→compute→compute→vertex   (barriers named below)
//! ```

use crate::asset::Model;
use crate::gpu::buffer::download;
use crate::gpu::image::barrier;
use crate::gpu::pipeline::memory_barrier;
use crate::gpu::{Buffer, Context, Image, Result, Timestamps, VkContext};
use crate::passes::draw::{DrawPass, COLOR_FORMAT, DEPTH_FORMAT};
use crate::passes::fk::{FkBuffers, FkPass};
use crate::passes::sample::SamplePass;
use crate::passes::skin::SkinPass;
use crate::passes::types::{FrameGpu, InstanceGpu, SkinnedVertexGpu};
use crate::passes::GpuCharacter;
use ash::vk;
use glam::Mat4;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Names of the timed passes, in order.
pub const PASS_NAMES: [&str; 4] = ["sample", "fk", "skin", "draw"];

/// GPU milliseconds per pass of one frame (timestamp queries), in [`PASS_NAMES`] order.
#[derive(Clone, Debug, Default)]
pub struct FrameTimes {
    pub pass_ms: Vec<f64>,
}

/// Device memory by category, bytes.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MemoryUse {
    pub character: u64,
    pub per_frame: u64,
    pub skinned_vertices: u64,
    pub targets: u64,
}

struct FrameBuffers {
    frame: Buffer,
    instances: Buffer,
    locals: Buffer,
    globals: Buffer,
    palette: Buffer,
    skinned: Buffer,
}

pub struct Renderer {
    ctx: Arc<Context>,
    pub character: GpuCharacter,
    pub max_instances: u32,
    pub extent: vk::Extent2D,
    sample: SamplePass,
    fk: FkPass,
    skin: SkinPass,
    draw: DrawPass,
    bufs: FrameBuffers,
    color: Image,
    depth: Image,
    readback: Buffer,
    sets: [vk::DescriptorSet; 4],
    material_sets: Vec<vk::DescriptorSet>,
    timestamps: Timestamps,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    pub memory: MemoryUse,
}

const STORAGE_SRC: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw() | vk::BufferUsageFlags::TRANSFER_SRC.as_raw(),
);

fn frame_buffers(ctx: &Arc<Context>, ch: &GpuCharacter, n: u64) -> Result<FrameBuffers> {
    let (nodes, pal, verts) = (
        ch.node_count as u64,
        ch.palette_count as u64,
        ch.vertex_count as u64,
    );
    let gpu = |name: &str, bytes: u64| {
        Buffer::new(ctx, name, bytes, STORAGE_SRC, MemoryLocation::GpuOnly)
    };
    Ok(FrameBuffers {
        frame: Buffer::new(
            ctx,
            "frame constants",
            std::mem::size_of::<FrameGpu>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?,
        instances: Buffer::new(
            ctx,
            "instances",
            n * std::mem::size_of::<InstanceGpu>() as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?,
        locals: gpu("local poses", n * nodes * 48)?,
        globals: gpu("model matrices", n * nodes * 64)?,
        palette: gpu("skinning palettes", n * pal * 48)?,
        skinned: gpu(
            "skinned vertices",
            n * verts * std::mem::size_of::<SkinnedVertexGpu>() as u64,
        )?,
    })
}

/// Storage writes of one compute pass made visible to the next compute pass.
fn compute_to_compute(ctx: &Context, cmd: vk::CommandBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    memory_barrier(
        ctx,
        cmd,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_WRITE,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_READ,
    );
}

/// Skinned vertices (and every other compute result) to the vertex shader and to transfers.
fn compute_to_vertex_and_transfer(ctx: &Context, cmd: vk::CommandBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    let dst_access = A::SHADER_STORAGE_READ | A::TRANSFER_READ;
    memory_barrier(
        ctx,
        cmd,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_WRITE,
        S::VERTEX_SHADER | S::TRANSFER,
        dst_access,
    );
}

impl Renderer {
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        max_instances: u32,
        width: u32,
        height: u32,
    ) -> Result<Renderer> {
        let character = GpuCharacter::new(ctx, model)?;
        let n = max_instances.max(1) as u64;
        let bufs = frame_buffers(ctx, &character, n)?;
        let extent = vk::Extent2D { width, height };
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            1,
        )?;
        let depth = Image::new(
            ctx,
            "depth target",
            extent,
            DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            1,
        )?;
        let readback = Buffer::new(
            ctx,
            "colour read-back",
            width as u64 * height as u64 * 4,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let sample = SamplePass::new(ctx, 1)?;
        let fk = FkPass::new(ctx, 1)?;
        let skin = SkinPass::new(ctx, 1)?;
        let draw = DrawPass::new(ctx, character.materials.len().max(1) as u32)?;
        let sets = [
            sample.bind(ctx, &bufs.frame, &bufs.instances, &character, &bufs.locals)?,
            fk.bind(
                ctx,
                &FkBuffers {
                    frame: &bufs.frame,
                    instances: &bufs.instances,
                    locals: &bufs.locals,
                    globals: &bufs.globals,
                    palette: &bufs.palette,
                },
                &character,
            )?,
            skin.bind(ctx, &bufs.frame, &bufs.palette, &character, &bufs.skinned)?,
            draw.bind_frame(&bufs.frame, &bufs.skinned, &character, &bufs.instances)?,
        ];
        let material_sets = draw.bind_materials(&character)?;
        let pool = *ctx.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        let ai = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .command_buffer_count(1);
        // SAFETY: pool access is serialised by the renderer owning its command buffer.
        let cmd =
            unsafe { ctx.device.allocate_command_buffers(&ai) }.what("frame command buffer")?[0];
        // SAFETY: live device.
        let fence = unsafe {
            ctx.device
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .what("frame fence")?;
        let memory = MemoryUse {
            character: character.bytes,
            per_frame: bufs.frame.size
                + bufs.instances.size
                + bufs.locals.size
                + bufs.globals.size
                + bufs.palette.size,
            skinned_vertices: bufs.skinned.size,
            targets: width as u64 * height as u64 * 8 + readback.size,
        };
        Ok(Renderer {
            ctx: ctx.clone(),
            character,
            max_instances: n as u32,
            extent,
            sample,
            fk,
            skin,
            draw,
            bufs,
            color,
            depth,
            readback,
            sets,
            material_sets,
            timestamps: Timestamps::new(ctx, 8)?,
            cmd,
            fence,
            memory,
        })
    }

    /// Run one frame for `instances` (at most `max_instances`). `draw`: also render and copy the
    /// colour target to the read-back buffer. Blocks until the GPU is done.
    pub fn frame(
        &mut self,
        frame: &FrameGpu,
        instances: &[InstanceGpu],
        draw: bool,
    ) -> Result<FrameTimes> {
        assert!(
            instances.len() <= self.max_instances as usize,
            "more instances than the renderer was built for"
        );
        let ch = &self.character;
        let mut f = *frame;
        f.instance_count = instances.len() as u32;
        f.node_count = ch.node_count;
        f.palette_count = ch.palette_count;
        f.vertex_count = ch.vertex_count;
        f.clip_count = ch.clip_count;
        self.bufs.frame.write(0, bytemuck::bytes_of(&f));
        self.bufs
            .instances
            .write(0, bytemuck::cast_slice(instances));
        let ctx = self.ctx.clone();
        let d = &ctx.device;
        // SAFETY: the previous submission of `cmd` completed (we waited on the fence).
        unsafe {
            d.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())
                .what("reset frame commands")?;
            d.begin_command_buffer(
                self.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .what("begin frame commands")?;
        }
        self.record(instances.len() as u32, draw);
        // SAFETY: recording finished.
        unsafe { d.end_command_buffer(self.cmd) }.what("end frame commands")?;
        let cmds = [self.cmd];
        // SAFETY: fence unsignalled (reset after each wait); command buffer complete.
        unsafe {
            d.queue_submit(
                ctx.queue,
                &[vk::SubmitInfo::default().command_buffers(&cmds)],
                self.fence,
            )
            .what("submit frame")?;
            d.wait_for_fences(&[self.fence], true, u64::MAX)
                .what("wait for frame")?;
            d.reset_fences(&[self.fence]).what("reset frame fence")?;
        }
        Ok(FrameTimes {
            pass_ms: self.timestamps.intervals_ms()?,
        })
    }

    fn record(&mut self, n: u32, draw: bool) {
        let (ctx, cmd, ch) = (&*self.ctx, self.cmd, &self.character);
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        self.timestamps.reset(cmd);
        // Each timestamp follows the barrier that ends its pass, so a driver that completes
        // work at barriers (lavapipe) charges it to the pass that did it.
        self.timestamps.mark(cmd);
        self.sample.record(ctx, cmd, self.sets[0], n, ch.node_count);
        // sample → fk: local poses written, read by the hierarchy walk.
        compute_to_compute(ctx, cmd);
        self.timestamps.mark(cmd);
        self.fk.record(ctx, cmd, self.sets[1], n);
        // fk → skin: palettes written, read per vertex.
        compute_to_compute(ctx, cmd);
        self.timestamps.mark(cmd);
        self.skin.record(ctx, cmd, self.sets[2], n, ch.vertex_count);
        // skin → draw: skinned vertices written by compute, pulled by the vertex shader;
        // also makes every compute result visible to transfers (read-back).
        compute_to_vertex_and_transfer(ctx, cmd);
        self.timestamps.mark(cmd);
        if draw {
            let (cr, dr) = (Image::range(COLOR_FORMAT, 1), Image::range(DEPTH_FORMAT, 1));
            barrier(
                &ctx.device,
                cmd,
                self.color.raw,
                cr,
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            );
            barrier(
                &ctx.device,
                cmd,
                self.depth.raw,
                dr,
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            );
            self.draw.record(
                cmd,
                &self.color,
                &self.depth,
                self.sets[3],
                &self.material_sets,
                ch,
                n,
            );
            self.timestamps.mark(cmd);
            barrier(
                &ctx.device,
                cmd,
                self.color.raw,
                cr,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            );
            let copy = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .layer_count(1),
                )
                .image_extent(vk::Extent3D {
                    width: self.extent.width,
                    height: self.extent.height,
                    depth: 1,
                });
            // SAFETY: image in TRANSFER_SRC layout; read-back holds w*h*4 bytes.
            unsafe {
                ctx.device.cmd_copy_image_to_buffer(
                    cmd,
                    self.color.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    self.readback.raw,
                    &[copy],
                )
            };
            // transfer → host: the read-back is mapped and read after the fence.
            memory_barrier(
                ctx,
                cmd,
                S::TRANSFER,
                A::TRANSFER_WRITE,
                S::HOST,
                A::HOST_READ,
            );
        }
    }

    /// The last drawn frame as RGBA8 (sRGB-encoded), top row first.
    pub fn image(&self) -> image::RgbaImage {
        let (w, h) = (self.extent.width, self.extent.height);
        image::RgbaImage::from_raw(
            w,
            h,
            self.readback.mapped()[..(w * h * 4) as usize].to_vec(),
        )
        .expect("read-back size")
    }

    /// Model-space matrices of every node of the first `n` instances (instance-major).
    pub fn read_globals(&self, n: u32) -> Result<Vec<Mat4>> {
        let bytes = download(
            &self.ctx,
            &self.bufs.globals,
            0,
            n as u64 * self.character.node_count as u64 * 64,
        )?;
        Ok(bytemuck::pod_collect_to_vec::<u8, [f32; 16]>(&bytes)
            .iter()
            .map(Mat4::from_cols_array)
            .collect())
    }

    /// Palette matrices (affine, as 4x4) of the first `n` instances.
    pub fn read_palette(&self, n: u32) -> Result<Vec<Mat4>> {
        let bytes = download(
            &self.ctx,
            &self.bufs.palette,
            0,
            n as u64 * self.character.palette_count as u64 * 48,
        )?;
        let rows: Vec<[f32; 12]> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(rows
            .iter()
            .map(|r| {
                Mat4::from_cols_array(&[
                    r[0], r[4], r[8], 0.0, r[1], r[5], r[9], 0.0, r[2], r[6], r[10], 0.0, r[3],
                    r[7], r[11], 1.0,
                ])
            })
            .collect())
    }

    /// Skinned vertices of the first `n` instances (instance-major, character vertex order).
    pub fn read_skinned(&self, n: u32) -> Result<Vec<SkinnedVertexGpu>> {
        let sz = std::mem::size_of::<SkinnedVertexGpu>() as u64;
        let bytes = download(
            &self.ctx,
            &self.bufs.skinned,
            0,
            n as u64 * self.character.vertex_count as u64 * sz,
        )?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        self.ctx.wait_idle();
        let pool = *self
            .ctx
            .command_pool
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        // SAFETY: device idle; handles owned by us.
        unsafe {
            self.ctx.device.destroy_fence(self.fence, None);
            self.ctx.device.free_command_buffers(pool, &[self.cmd]);
        }
    }
}
