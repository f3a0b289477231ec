//! Command buffers and the commands the layers above record, as safe wrappers: a frame
//! slot's command buffer with its fence ([`FrameCommands`]), transfers, dynamic rendering,
//! graphics binds and draws, and samplers. `passes` and `frame` record through these and
//! hold no `unsafe` of their own.
//!
//! The contract every recording wrapper relies on, as the compute ones in pipeline.rs do:
//! `cmd` is in the recording state (between [`FrameCommands::begin`] and
//! [`FrameCommands::submit`]), and the resources passed in are alive until the submission
//! completes; their types (`Buffer`, `Pipeline`, `Layout`) keep the handles valid while held.

use super::pipeline::{Layout, Pipeline};
use super::{Buffer, Context, Result, VkContext};
use ash::vk;
use std::sync::Arc;

/// A primary command buffer and the fence its submission signals, freed when dropped (also
/// when a renderer's construction fails half-way: running out of memory must not leak them).
pub(crate) struct FrameCommands {
    ctx: Arc<Context>,
    pub cmd: vk::CommandBuffer,
    fence: vk::Fence,
    /// Submitted and not yet waited for.
    pending: bool,
}

impl FrameCommands {
    pub fn new(ctx: &Arc<Context>) -> Result<FrameCommands> {
        let pool = *ctx.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        let ai = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
        // SAFETY: the pool is only used from the thread that owns the renderer and the context.
        let cmd = unsafe { ctx.device.allocate_command_buffers(&ai) }.what("frame command buffer")?[0];
        let mut out = FrameCommands { ctx: ctx.clone(), cmd, fence: vk::Fence::null(), pending: false };
        // SAFETY: live device; on failure `out` frees the command buffer (a null fence is ignored).
        out.fence = unsafe { ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) }.what("frame fence")?;
        Ok(out)
    }

    /// Reset the command buffer and begin a one-time recording, first waiting for the last
    /// submission if it is still in flight.
    pub fn begin(&mut self) -> Result<()> {
        self.wait()?;
        let d = &self.ctx.device;
        // SAFETY: no submission of this buffer is in flight (waited above); the buffer is ours.
        unsafe {
            d.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty()).what("reset frame commands")?;
            let bi = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(self.cmd, &bi).what("begin frame commands")
        }
    }

    /// End the recording begun by [`FrameCommands::begin`] and submit it; the fence signals
    /// when the device is done.
    pub fn submit(&mut self) -> Result<()> {
        let d = &self.ctx.device;
        let cmds = [self.cmd];
        // SAFETY: recording began in `begin` (callers record between the two); the fence is
        // unsignalled (new, or reset in `wait`) and nothing else is pending on it.
        unsafe {
            d.end_command_buffer(self.cmd).what("end frame commands")?;
            d.queue_submit(self.ctx.queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], self.fence)
                .what("submit frame")?;
        }
        self.pending = true;
        Ok(())
    }

    /// Whether a submission is in flight (not yet waited for).
    pub fn pending(&self) -> bool {
        self.pending
    }

    /// Wait for the submission in flight, if any, and reset the fence for the next.
    pub fn wait(&mut self) -> Result<()> {
        if !self.pending {
            return Ok(());
        }
        let d = &self.ctx.device;
        // SAFETY: the fence belongs to the submission in flight.
        unsafe {
            d.wait_for_fences(&[self.fence], true, u64::MAX).what("wait for frame")?;
            d.reset_fences(&[self.fence]).what("reset frame fence")?;
        }
        self.pending = false;
        Ok(())
    }
}

impl Drop for FrameCommands {
    fn drop(&mut self) {
        let pool = *self.ctx.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        // SAFETY: the owner waited for the device (Renderer::drop) or never submitted; the
        // handles are ours, and a null fence is ignored by vkDestroyFence.
        unsafe {
            self.ctx.device.destroy_fence(self.fence, None);
            self.ctx.device.free_command_buffers(pool, &[self.cmd]);
        }
    }
}

/// Fill `size` bytes of `buf` from `offset` (both multiples of 4, or `vk::WHOLE_SIZE`) with
/// the word `value`. `buf` was created with TRANSFER_DST.
pub(crate) fn fill_buffer(ctx: &Context, cmd: vk::CommandBuffer, buf: &Buffer, offset: u64, size: u64, value: u32) {
    // SAFETY: recording (module contract); the buffer is live and a transfer destination.
    unsafe { ctx.device.cmd_fill_buffer(cmd, buf.raw, offset, size, value) };
}

/// Copy `regions` from `src` to `dst` (TRANSFER_SRC and TRANSFER_DST buffers holding them).
pub(crate) fn copy_buffer(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    dst: &Buffer,
    regions: &[vk::BufferCopy],
) {
    // SAFETY: recording (module contract); both buffers live and large enough (caller's sizes).
    unsafe { ctx.device.cmd_copy_buffer(cmd, src.raw, dst.raw, regions) };
}

/// Copy `regions` of `image` (in TRANSFER_SRC_OPTIMAL) into `dst`.
pub(crate) fn copy_image_to_buffer(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    image: &super::Image,
    dst: &Buffer,
    regions: &[vk::BufferImageCopy],
) {
    // SAFETY: recording (module contract); the image is live in TRANSFER_SRC_OPTIMAL (the
    // caller's barrier put it there) and `dst` holds the regions.
    unsafe {
        ctx.device.cmd_copy_image_to_buffer(cmd, image.raw, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, dst.raw, regions)
    };
}

/// Begin dynamic rendering with `info`, and set the viewport and scissor.
pub(crate) fn begin_rendering(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    info: &vk::RenderingInfo,
    viewport: vk::Viewport,
    scissor: vk::Rect2D,
) {
    // SAFETY: recording (module contract); the attachments in `info` are live image views in
    // the layouts it names (the caller's barriers).
    unsafe {
        ctx.device.cmd_begin_rendering(cmd, info);
        ctx.device.cmd_set_viewport(cmd, 0, &[viewport]);
        ctx.device.cmd_set_scissor(cmd, 0, &[scissor]);
    }
}

/// End the dynamic rendering scope [`begin_rendering`] opened.
pub(crate) fn end_rendering(ctx: &Context, cmd: vk::CommandBuffer) {
    // SAFETY: matches begin_rendering in the same command buffer.
    unsafe { ctx.device.cmd_end_rendering(cmd) };
}

/// Bind a graphics pipeline.
pub(crate) fn bind_graphics_pipeline(ctx: &Context, cmd: vk::CommandBuffer, p: &Pipeline) {
    // SAFETY: recording (module contract); the pipeline is live.
    unsafe { ctx.device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.raw) };
}

/// Bind descriptor sets for graphics from set number `first`.
pub(crate) fn bind_graphics_sets(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    layout: &Layout,
    first: u32,
    sets: &[vk::DescriptorSet],
) {
    // SAFETY: recording (module contract); the sets were allocated from `layout`'s pool for
    // those set numbers and written (the caller's contract, as for compute dispatches).
    unsafe {
        ctx.device.cmd_bind_descriptor_sets(
            cmd,
            vk::PipelineBindPoint::GRAPHICS,
            layout.pipeline_layout,
            first,
            sets,
            &[],
        )
    };
}

/// Bind `buf` as the 32-bit index buffer.
pub(crate) fn bind_index_u32(ctx: &Context, cmd: vk::CommandBuffer, buf: &Buffer) {
    // SAFETY: recording (module contract); the buffer is live and an index buffer.
    unsafe { ctx.device.cmd_bind_index_buffer(cmd, buf.raw, 0, vk::IndexType::UINT32) };
}

/// One indexed draw of `index_count` indices from the first, one instance.
pub(crate) fn draw_indexed(ctx: &Context, cmd: vk::CommandBuffer, index_count: u32) {
    // SAFETY: recording inside a rendering scope with a pipeline and index buffer bound
    // (module contract); the bound index buffer holds `index_count` indices.
    unsafe { ctx.device.cmd_draw_indexed(cmd, index_count, 1, 0, 0, 0) };
}

/// `count` indexed draws read from `args` at `offset` bytes, `stride` bytes apart (each a
/// VkDrawIndexedIndirectCommand, written by an earlier pass).
pub(crate) fn draw_indexed_indirect(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    args: &Buffer,
    offset: u64,
    count: u32,
    stride: u32,
) {
    // SAFETY: recording inside a rendering scope with a pipeline and index buffer bound
    // (module contract); `args` was created with INDIRECT_BUFFER and holds the commands.
    unsafe { ctx.device.cmd_draw_indexed_indirect(cmd, args.raw, offset, count, stride) };
}

pub(crate) fn draw_indirect(ctx: &Context, cmd: vk::CommandBuffer, args: &Buffer, offset: u64) {
    // SAFETY: recording inside a rendering scope with a pipeline bound (module contract);
    // `args` was created with INDIRECT_BUFFER and holds a VkDrawIndirectCommand at `offset`.
    unsafe { ctx.device.cmd_draw_indirect(cmd, args.raw, offset, 1, 16) };
}

/// A sampler, destroyed when dropped.
pub(crate) struct Sampler {
    ctx: Arc<Context>,
    pub raw: vk::Sampler,
}

impl Sampler {
    pub fn new(ctx: &Arc<Context>, info: &vk::SamplerCreateInfo) -> Result<Sampler> {
        // SAFETY: live device; the create info is a plain value.
        let raw = unsafe { ctx.device.create_sampler(info, None) }.what("vkCreateSampler")?;
        Ok(Sampler { ctx: ctx.clone(), raw })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: not in use (owners wait for the device before dropping what records with it).
        unsafe { self.ctx.device.destroy_sampler(self.raw, None) };
    }
}

/// Write descriptor sets (the sets, buffers, views and samplers they name are live, and the
/// types match the sets' layouts: the caller's contract, as for [`super::pipeline::write_buffers`]).
pub(crate) fn update_descriptor_sets(ctx: &Context, writes: &[vk::WriteDescriptorSet]) {
    // SAFETY: as documented above; the write structs borrow their infos for this call.
    unsafe { ctx.device.update_descriptor_sets(writes, &[]) };
}
