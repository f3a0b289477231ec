//! Buffers on gpu-allocator memory, asked for by intent (`GpuOnly`, `CpuToGpu`, `GpuToCpu`).

use super::{Context, GpuError, Result, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Buffer {
    ctx: Arc<Context>,
    pub raw: vk::Buffer,
    pub size: u64,
    pub name: String,
    allocation: Option<Allocation>,
}

impl Buffer {
    /// A buffer of `size` bytes (at least 4). Host-visible locations come back mapped.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let size = size.max(4);
        ctx.count_allocation(name, size)?;
        let ci = vk::BufferCreateInfo::default().size(size).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: live device, valid create info.
        let raw = unsafe { ctx.device.create_buffer(&ci, None) }.what(format!("vkCreateBuffer '{name}'"))?;
        // SAFETY: raw is a live buffer.
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
        let alloc = ctx.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match alloc {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: the buffer has no memory bound and is not in use.
                unsafe { ctx.device.destroy_buffer(raw, None) };
                return Err(GpuError::Alloc { name: name.into(), bytes: size, msg: e.to_string() });
            }
        };
        // SAFETY: memory from the allocator matches the buffer's requirements.
        unsafe { ctx.device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }
            .what(format!("vkBindBufferMemory '{name}'"))?;
        Ok(Buffer { ctx: ctx.clone(), raw, size, name: name.into(), allocation: Some(allocation) })
    }

    /// A device-local buffer filled with `data` through a staging copy.
    pub fn with_data(ctx: &Arc<Context>, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
        let dst = Buffer::new(
            ctx,
            name,
            data.len() as u64,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        if data.is_empty() {
            return Ok(dst);
        }
        let mut staging = Buffer::new(
            ctx,
            &format!("{name} (staging)"),
            data.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.write(0, data);
        ctx.one_shot(&format!("upload '{name}'"), |cmd| {
            let region = vk::BufferCopy::default().size(data.len() as u64);
            // SAFETY: both buffers are live and large enough.
            unsafe { ctx.device.cmd_copy_buffer(cmd, staging.raw, dst.raw, &[region]) };
        })?;
        Ok(dst)
    }

    /// The mapped bytes of a host-visible buffer.
    pub fn mapped(&self) -> &[u8] {
        self.allocation.as_ref().and_then(|a| a.mapped_slice()).expect("buffer is not host-visible")
    }

    pub fn mapped_mut(&mut self) -> &mut [u8] {
        self.allocation.as_mut().and_then(|a| a.mapped_slice_mut()).expect("buffer is not host-visible")
    }

    /// Copy `data` into a host-visible buffer at `offset` bytes.
    pub fn write(&mut self, offset: usize, data: &[u8]) {
        self.mapped_mut()[offset..offset + data.len()].copy_from_slice(data);
    }

    pub fn descriptor(&self) -> vk::DescriptorBufferInfo {
        vk::DescriptorBufferInfo::default().buffer(self.raw).offset(0).range(vk::WHOLE_SIZE)
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: owners wait for the GPU before dropping resources it may use.
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
    }
}

/// Copy `size` bytes at `offset` of a device buffer (created with TRANSFER_SRC) back to the
/// host. Blocks until done. For tests, `horde pose` and one-off read-backs, not per frame.
pub fn download(ctx: &Arc<Context>, src: &Buffer, offset: u64, size: u64) -> Result<Vec<u8>> {
    if size == 0 {
        // Nothing to copy (a model with no mesh has no skinned vertices), and a zero-sized
        // copy region is invalid (VUID-VkBufferCopy-size-01988).
        return Ok(Vec::new());
    }
    let dst = Buffer::new(
        ctx,
        &format!("{} (read-back)", src.name),
        size,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    ctx.one_shot(&format!("download '{}'", src.name), |cmd| {
        let region = vk::BufferCopy::default().src_offset(offset).size(size);
        // SAFETY: both buffers live; the range lies inside `src` (caller's contract).
        unsafe { ctx.device.cmd_copy_buffer(cmd, src.raw, dst.raw, &[region]) };
    })?;
    Ok(dst.mapped()[..size as usize].to_vec())
}
