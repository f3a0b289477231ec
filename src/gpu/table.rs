//! Tables: arrays of 16-byte texels (`[u32; 4]`) kept in a 2-D `R32G32B32A32_UINT` storage
//! image, read by shaders with `textureLoad` (`table_xy` in shaders/common.wgsl). Texel `i` is
//! at `(i % TABLE_WIDTH, i / TABLE_WIDTH)`.
//!
//! Why: on lavapipe a storage-buffer load whose address differs per lane is a scalar loop
//! over the lanes with a bounds check per 32-bit value, while a storage-image load is one
//! gather per texel. `cargo run --release --example lvp_loads` measured, per lane and 16
//! bytes, about 1.2 ns through a storage buffer against 0.1 ns through a storage image (the
//! README's lavapipe notes). Passes write storage buffers (an image store cost twice a buffer
//! store there); the per-frame palette table is filled from fk's buffer by
//! passes/palette_table.rs.

use super::{Buffer, Context, GpuError, Image, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Texels per row (a power of two: the shader splits an index with a shift and a mask).
pub const TABLE_WIDTH: u32 = 4096;
pub const TABLE_FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

/// One table: an image in GENERAL layout (the one storage images are read in), except
/// inside [`Table::record_copy_from`].
pub struct Table {
    pub image: Image,
    /// Texels the table holds (the image's last row may be longer).
    pub texels: u64,
}

/// Rows for `texels` texels, at least one.
fn rows(texels: u64) -> u64 {
    texels.div_ceil(TABLE_WIDTH as u64).max(1)
}

impl Table {
    /// An empty table of `texels` texels (contents undefined until written), usable as a
    /// storage image and a copy destination. Fails with a [`GpuError::Limit`] naming the table
    /// when it needs more rows than the device's image height limit.
    pub fn new(ctx: &Arc<Context>, name: &str, texels: u64) -> Result<Table> {
        let max_rows = ctx.device_limits.max_image_dimension_2d;
        let h = rows(texels);
        if h > max_rows as u64 {
            return Err(GpuError::Limit(format!(
                "{name}: {texels} texels need {h} rows of {TABLE_WIDTH}, more than the device's \
                 {max_rows}-texel image height"
            )));
        }
        let usage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST;
        let extent = vk::Extent2D { width: TABLE_WIDTH, height: h as u32 };
        let image = Image::new(ctx, name, extent, TABLE_FORMAT, usage, 1)?;
        ctx.one_shot(&format!("table '{name}' to GENERAL"), |cmd| {
            super::image::barrier(
                &ctx.device,
                cmd,
                image.raw,
                Image::range(TABLE_FORMAT, 1),
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::GENERAL,
            );
        })?;
        Ok(Table { image, texels })
    }

    /// A table holding `data` (at least one texel is allocated for an empty slice).
    pub fn with_data(ctx: &Arc<Context>, name: &str, data: &[[u32; 4]]) -> Result<Table> {
        let t = Table::new(ctx, name, data.len() as u64)?;
        if data.is_empty() {
            return Ok(t);
        }
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let mut staging = Buffer::new(
            ctx,
            &format!("{name} (staging)"),
            bytes.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.write(0, bytes);
        ctx.one_shot(&format!("upload table '{name}'"), |cmd| {
            t.record_copy_from(ctx, cmd, &staging, 0, data.len() as u64);
        })?;
        Ok(t)
    }

    /// Bytes of device memory the table's image takes (whole rows).
    pub fn bytes(&self) -> u64 {
        rows(self.texels) * TABLE_WIDTH as u64 * 16
    }

    /// Record a copy of the first `texels` texels of `src` (from byte `offset`, a multiple of
    /// 16) into the table, with the layout changes around it (which order the copy after
    /// earlier commands and before later ones, as barriers on every stage). Used by uploads.
    pub fn record_copy_from(&self, ctx: &Context, cmd: vk::CommandBuffer, src: &Buffer, offset: u64, texels: u64) {
        let texels = texels.min(self.texels).min(src.size.saturating_sub(offset) / 16);
        if texels == 0 {
            return;
        }
        let regions = copy_regions(texels, offset);
        let (d, range) = (&ctx.device, Image::range(TABLE_FORMAT, 1));
        let dst = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
        super::image::barrier(d, cmd, self.image.raw, range, vk::ImageLayout::GENERAL, dst);
        // SAFETY: recording (module contract); the barrier above put the image in TRANSFER_DST
        // layout; `src` holds `texels` texels from `offset` (clamped above).
        unsafe { d.cmd_copy_buffer_to_image(cmd, src.raw, self.image.raw, dst, &regions) };
        super::image::barrier(d, cmd, self.image.raw, range, dst, vk::ImageLayout::GENERAL);
    }
}

/// The buffer → image regions of `texels` consecutive texels from byte `offset`: the whole
/// rows, then the partial last one.
fn copy_regions(texels: u64, offset: u64) -> Vec<vk::BufferImageCopy> {
    let w = TABLE_WIDTH as u64;
    let (full, rest) = (texels / w, texels % w);
    let sub = vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1);
    let mut out = Vec::new();
    if full > 0 {
        out.push(
            vk::BufferImageCopy::default().buffer_offset(offset).image_subresource(sub).image_extent(vk::Extent3D {
                width: TABLE_WIDTH,
                height: full as u32,
                depth: 1,
            }),
        );
    }
    if rest > 0 {
        out.push(
            vk::BufferImageCopy::default()
                .buffer_offset(offset + full * w * 16)
                .image_subresource(sub)
                .image_offset(vk::Offset3D { x: 0, y: full as i32, z: 0 })
                .image_extent(vk::Extent3D { width: rest as u32, height: 1, depth: 1 }),
        );
    }
    out
}

/// Point storage-image bindings of `set` at tables: `(binding, table)`.
pub fn write_tables(ctx: &Context, set: vk::DescriptorSet, tables: &[(u32, &Table)]) {
    let infos: Vec<[vk::DescriptorImageInfo; 1]> = tables
        .iter()
        .map(|(_, t)| {
            [vk::DescriptorImageInfo::default().image_view(t.image.view).image_layout(vk::ImageLayout::GENERAL)]
        })
        .collect();
    let writes: Vec<_> = tables
        .iter()
        .zip(&infos)
        .map(|((binding, _), info)| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(*binding)
                .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                .image_info(info)
        })
        .collect();
    // SAFETY: set and image views are live; the layout has storage images at those bindings
    // (caller's contract).
    unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_cover_whole_rows_then_the_rest() {
        assert!(copy_regions(0, 0).is_empty());
        let r = copy_regions(TABLE_WIDTH as u64 * 2 + 5, 32);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].image_extent.width, r[0].image_extent.height, r[0].buffer_offset), (TABLE_WIDTH, 2, 32));
        assert_eq!((r[1].image_extent.width, r[1].image_offset.y), (5, 2));
        assert_eq!(r[1].buffer_offset, 32 + 2 * TABLE_WIDTH as u64 * 16);
        assert_eq!(copy_regions(7, 0).len(), 1);
        assert_eq!(rows(0), 1);
        assert_eq!(rows(TABLE_WIDTH as u64 + 1), 2);
    }
}
