//! 2-D images with one view: colour and depth targets, sampled textures.

use super::{Buffer, Context, GpuError, Result, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Image {
    ctx: Arc<Context>,
    pub raw: vk::Image,
    pub view: vk::ImageView,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub mip_levels: u32,
    allocation: Option<Allocation>,
}

fn aspect_of(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::D32_SFLOAT | vk::Format::D16_UNORM => vk::ImageAspectFlags::DEPTH,
        _ => vk::ImageAspectFlags::COLOR,
    }
}

impl Image {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        mip_levels: u32,
    ) -> Result<Image> {
        ctx.count_allocation(name, extent.width as u64 * extent.height as u64 * 4)?;
        let ci = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 })
            .mip_levels(mip_levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: live device, valid create info.
        let raw = unsafe { ctx.device.create_image(&ci, None) }.what(format!("vkCreateImage '{name}'"))?;
        // SAFETY: raw is live.
        let requirements = unsafe { ctx.device.get_image_memory_requirements(raw) };
        let allocation = ctx
            .allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| {
                // SAFETY: no memory bound, not in use.
                unsafe { ctx.device.destroy_image(raw, None) };
                GpuError::Alloc { name: name.into(), bytes: requirements.size, msg: e.to_string() }
            })?;
        // SAFETY: memory matches requirements.
        unsafe { ctx.device.bind_image_memory(raw, allocation.memory(), allocation.offset()) }
            .what(format!("vkBindImageMemory '{name}'"))?;
        let vci = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(Self::range(format, mip_levels));
        // SAFETY: raw has memory bound.
        let view = unsafe { ctx.device.create_image_view(&vci, None) }.what(format!("vkCreateImageView '{name}'"))?;
        Ok(Image { ctx: ctx.clone(), raw, view, format, extent, mip_levels, allocation: Some(allocation) })
    }

    pub fn range(format: vk::Format, mips: u32) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange::default().aspect_mask(aspect_of(format)).level_count(mips).layer_count(1)
    }

    /// A sampled RGBA8 texture with a full mip chain (built with blits), in
    /// SHADER_READ_ONLY_OPTIMAL layout. `srgb` picks the format: colour textures are sRGB,
    /// normal maps linear.
    pub fn texture_rgba8(
        ctx: &Arc<Context>,
        name: &str,
        width: u32,
        height: u32,
        rgba: &[u8],
        srgb: bool,
    ) -> Result<Image> {
        Self::texture_rgba8_levels(ctx, name, width, height, rgba, srgb, true)
    }

    /// As [`Image::texture_rgba8`]; `mipmapped` false: level 0 only (an atlas of cells that
    /// is always sampled at level 0).
    pub fn texture_rgba8_levels(
        ctx: &Arc<Context>,
        name: &str,
        width: u32,
        height: u32,
        rgba: &[u8],
        srgb: bool,
        mipmapped: bool,
    ) -> Result<Image> {
        let format = if srgb { vk::Format::R8G8B8A8_SRGB } else { vk::Format::R8G8B8A8_UNORM };
        let mips = if mipmapped { 32 - width.max(height).max(1).leading_zeros() } else { 1 };
        let usage =
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
        let img = Image::new(ctx, name, vk::Extent2D { width, height }, format, usage, mips)?;
        let mut staging = Buffer::new(
            ctx,
            &format!("{name} (staging)"),
            rgba.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.write(0, rgba);
        ctx.one_shot(&format!("upload texture '{name}'"), |cmd| {
            let d = &ctx.device;
            barrier(
                d,
                cmd,
                img.raw,
                Self::range(format, mips),
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            );
            let copy = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
                )
                .image_extent(vk::Extent3D { width, height, depth: 1 });
            // SAFETY: image in TRANSFER_DST layout, staging holds width*height*4 bytes.
            unsafe {
                d.cmd_copy_buffer_to_image(cmd, staging.raw, img.raw, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &[copy])
            };
            build_mips(d, cmd, &img);
        })?;
        Ok(img)
    }
}

/// Image layout transition, all commands to all commands (used only in one-shot uploads and
/// the per-frame target hand-overs, where precision costs nothing measurable).
pub fn barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    old: vk::ImageLayout,
    new: vk::ImageLayout,
) {
    let b = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        .src_access_mask(vk::AccessFlags2::MEMORY_WRITE)
        .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        .dst_access_mask(vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE)
        .old_layout(old)
        .new_layout(new)
        .image(image)
        .subresource_range(range)];
    // SAFETY: recording command buffer; image is live.
    unsafe { d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&b)) };
}

/// Downsample mip i-1 into mip i with linear blits; leaves every level SHADER_READ_ONLY.
fn build_mips(d: &ash::Device, cmd: vk::CommandBuffer, img: &Image) {
    let (mut w, mut h) = (img.extent.width as i32, img.extent.height as i32);
    let level = |l: u32| {
        vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .base_mip_level(l)
            .level_count(1)
            .layer_count(1)
    };
    for l in 1..img.mip_levels {
        barrier(
            d,
            cmd,
            img.raw,
            level(l - 1),
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        );
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let sub = |m: u32| {
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).mip_level(m).layer_count(1)
        };
        let blit = vk::ImageBlit::default()
            .src_subresource(sub(l - 1))
            .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: w, y: h, z: 1 }])
            .dst_subresource(sub(l))
            .dst_offsets([vk::Offset3D::default(), vk::Offset3D { x: nw, y: nh, z: 1 }]);
        // SAFETY: levels in the layouts set by the barriers above.
        unsafe {
            d.cmd_blit_image(
                cmd,
                img.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                img.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[blit],
                vk::Filter::LINEAR,
            )
        };
        barrier(
            d,
            cmd,
            img.raw,
            level(l - 1),
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        );
        w = nw;
        h = nh;
    }
    barrier(
        d,
        cmd,
        img.raw,
        level(img.mip_levels - 1),
        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    );
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: owners wait for the GPU before dropping.
        unsafe {
            self.ctx.device.destroy_image_view(self.view, None);
            self.ctx.device.destroy_image(self.raw, None);
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
    }
}
