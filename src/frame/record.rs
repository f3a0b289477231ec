//! Recording one frame's command buffer: the passes in order, the barriers between them
//! (each hand-over written once, here), the timestamps, the read-back copies, and the
//! submission.

use super::{Batch, Renderer};
use crate::gpu::commands::{copy_buffer, copy_image_to_buffer, fill_buffer};
use crate::gpu::image::barrier;
use crate::gpu::pipeline::memory_barrier;
use crate::gpu::{Context, Image, Result};
use crate::passes::character::LOD_LEVELS;
use crate::passes::draw::{begin_rendering, end_rendering, COLOR_FORMAT, DEPTH_FORMAT};
use crate::passes::sample::SampleKind;
use crate::passes::types::COUNTERS;
use ash::vk;

use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};

/// Storage writes of one compute pass made visible to the next compute pass.
fn compute_to_compute(ctx: &Context, cmd: vk::CommandBuffer) {
    memory_barrier(
        ctx,
        cmd,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_WRITE,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
    );
}

/// The cull pass's lists and indirect arguments to the indirect dispatches and draws and to
/// the compute passes that read the lists.
fn cull_to_indirect(ctx: &Context, cmd: vk::CommandBuffer) {
    let dst = S::DRAW_INDIRECT | S::COMPUTE_SHADER;
    memory_barrier(
        ctx,
        cmd,
        S::COMPUTE_SHADER,
        A::SHADER_STORAGE_WRITE,
        dst,
        A::INDIRECT_COMMAND_READ | A::SHADER_STORAGE_READ,
    );
}

/// Skinned vertices (and every other compute result) to the vertex shader and to transfers.
fn compute_to_vertex_and_transfer(ctx: &Context, cmd: vk::CommandBuffer) {
    let dst_access = A::SHADER_STORAGE_READ | A::TRANSFER_READ;
    memory_barrier(ctx, cmd, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, S::VERTEX_SHADER | S::TRANSFER, dst_access);
}

/// Start of a frame: the previous frame's readers of the shared intermediates (vertex
/// shader, indirect draws, transfers, compute) finish before this frame writes them (WAR).
fn previous_frame_to_compute(ctx: &Context, cmd: vk::CommandBuffer) {
    let src = S::DRAW_INDIRECT | S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER | S::TRANSFER;
    memory_barrier(
        ctx,
        cmd,
        src,
        A::NONE,
        S::COMPUTE_SHADER | S::TRANSFER,
        A::SHADER_STORAGE_WRITE | A::TRANSFER_WRITE,
    );
}

impl Renderer {
    /// Record slot `k`'s command buffer and submit it (signals the slot's fence).
    ///
    /// Timestamp placement follows what lavapipe does (Mesa 22.3, lvp_execute.c): a timestamp
    /// is captured at the next flush, and a pipeline barrier flushes and waits; so each mark is
    /// followed at once by a barrier, which makes interval i exactly pass i there. On other
    /// drivers an ALL_COMMANDS timestamp waits for earlier work, which gives the same split.
    pub(super) fn record_and_submit(&mut self, k: usize, draw: bool) -> Result<()> {
        // The slot's previous submission completed (waited in `submit`).
        self.slots[k].sync.begin()?;
        self.record_compute(k);
        if draw {
            self.record_draw(k);
        }
        self.record_stats_copy(k);
        self.slots[k].sync.submit()?;
        Ok(())
    }

    fn record_compute(&mut self, k: usize) {
        let ctx = &*self.ctx;
        let s = &mut self.slots[k];
        let cmd = s.sync.cmd;
        s.timestamps.reset(cmd);
        s.timestamps.mark(cmd);
        previous_frame_to_compute(ctx, cmd);
        for b in &self.batches {
            fill_buffer(ctx, cmd, &b.cull.counters, 0, vk::WHOLE_SIZE, 0);
        }
        memory_barrier(
            ctx,
            cmd,
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
        );
        for (b, batch) in self.batches.iter().enumerate() {
            let explicit = self.characters[batch.character].vertex_anim.is_some();
            self.cull.record_cull(ctx, cmd, batch.sets[k][0], s.tested[b], explicit);
        }
        compute_to_compute(ctx, cmd);
        for batch in &self.batches {
            self.cull.record_finalize(ctx, cmd, batch.sets[k][0]);
        }
        s.timestamps.mark(cmd);
        cull_to_indirect(ctx, cmd);
        for (b, batch) in self.batches.iter().enumerate() {
            let g = &self.characters[batch.character].gpu;
            self.sample.record(ctx, cmd, batch.sets[k][1], &batch.cull, SampleKind::of(g), s.additive[b]);
        }
        s.timestamps.mark(cmd);
        compute_to_compute(ctx, cmd);
        for batch in &self.batches {
            self.fk.record(ctx, cmd, batch.sets[k][2], &batch.cull, s.ik_on[batch.character], self.keep_models);
        }
        record_palette_overrides(ctx, &self.batches, cmd);
        if let (Some(v), Some(b)) = (self.corrupt_palette, self.batches.first()) {
            memory_barrier(ctx, cmd, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, S::TRANSFER, A::TRANSFER_WRITE);
            // Slot 0's whole palette (a row of a matrix that no vertex used would show nothing).
            let bytes = self.characters[b.character].gpu.palette_count as u64 * 48;
            // The palette buffer holds at least one instance's palette.
            fill_buffer(ctx, cmd, &b.palette, 0, bytes, v.to_bits());
            memory_barrier(ctx, cmd, S::TRANSFER, A::TRANSFER_WRITE, S::COMPUTE_SHADER, A::SHADER_STORAGE_READ);
        }
        s.timestamps.mark(cmd);
        // The visible palettes into the tables the skin pass reads (timed with the skin
        // stage: it is the price of the table's faster reads). DQS crowds read their dual
        // quaternions instead (a DQS vertex falls back to LBS only for non-rigid influences,
        // and reads the table then), so every skeletal batch copies.
        memory_barrier(
            ctx,
            cmd,
            S::COMPUTE_SHADER | S::TRANSFER,
            A::SHADER_STORAGE_WRITE | A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_STORAGE_READ,
        );
        for batch in &self.batches {
            self.palette_table.record(ctx, cmd, batch.sets[k][8], &batch.cull);
        }
        compute_to_compute(ctx, cmd);
        // DQS crowds: palettes to dual quaternions first (timed with the skin stage).
        let mut dq = false;
        for batch in self.batches.iter().filter(|b| b.palette_dq.is_some()) {
            self.dq.record(ctx, cmd, batch.sets[k][5], &batch.cull);
            dq = true;
        }
        if dq {
            compute_to_compute(ctx, cmd);
        }
        for batch in &self.batches {
            let c = &self.characters[batch.character];
            let from = (c.explicit_from as usize).min(LOD_LEVELS);
            // The facial LOD: morphs up to `morph_lod` (and not on explicit LODs).
            let morph = match s.morphing[batch.character] {
                true => 0..(self.options.morph_lod as usize + 1).min(from),
                false => 0..0,
            };
            let (mode, wide) = (c.skinning, c.gpu.wide_influences);
            self.skin.record(ctx, cmd, batch.sets[k][3], &batch.cull, mode, wide, 0..from, morph);
            if let Some(va) = &c.vertex_anim {
                self.explicit.record(ctx, cmd, batch.sets[k][6], &batch.cull, va.quantize, from..LOD_LEVELS);
            }
        }
        s.timestamps.mark(cmd);
        compute_to_vertex_and_transfer(ctx, cmd);
    }

    fn record_draw(&mut self, k: usize) {
        let ctx = &*self.ctx;
        let s = &mut self.slots[k];
        let cmd = s.sync.cmd;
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
        begin_rendering(ctx, cmd, &self.color, &self.depth);
        if let Some(t) = &self.terrain {
            t.record(cmd, k);
        }
        for batch in &self.batches {
            let c = &self.characters[batch.character];
            self.draw.record(cmd, batch.sets[k][4], &c.material_sets, &c.gpu, &batch.cull);
        }
        // Impostors after the meshes (they are far, so the near meshes' depth rejects most of
        // what they hide).
        for batch in &self.batches {
            let c = &self.characters[batch.character];
            if let Some((_, atlas_set)) = &c.impostor {
                self.impostor.record(cmd, batch.sets[k][7], *atlas_set, &batch.cull, c.gpu.lods[0].draws.len());
            }
        }
        end_rendering(ctx, cmd);
        s.timestamps.mark(cmd);
        // The layout barrier right after the mark also makes lavapipe capture it here.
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
                vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
            )
            .image_extent(vk::Extent3D { width: self.extent.width, height: self.extent.height, depth: 1 });
        // The image is in TRANSFER_SRC layout (the barrier above); the read-back holds w*h*4 bytes.
        copy_image_to_buffer(ctx, cmd, &self.color, &s.readback, &[copy]);
    }
}

/// Overwrite visible slot 0's palette with the CPU's, after FK and before skinning.
fn record_palette_overrides(ctx: &Context, batches: &[Batch], cmd: vk::CommandBuffer) {
    {
        for b in batches.iter() {
            let Some(src) = &b.palette_override else { continue };
            memory_barrier(ctx, cmd, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, S::TRANSFER, A::TRANSFER_WRITE);
            let region = vk::BufferCopy::default().size(src.size);
            // The palette buffer holds at least one instance's palette.
            copy_buffer(ctx, cmd, src, &b.palette, &[region]);
            memory_barrier(ctx, cmd, S::TRANSFER, A::TRANSFER_WRITE, S::COMPUTE_SHADER, A::SHADER_STORAGE_READ);
        }
    }
}

impl Renderer {
    /// Copy every batch's counters to the slot's read-back, then make transfers host-visible.
    fn record_stats_copy(&mut self, k: usize) {
        let ctx = &*self.ctx;
        let s = &self.slots[k];
        for (b, batch) in self.batches.iter().enumerate() {
            let region = vk::BufferCopy::default().dst_offset((b * COUNTERS * 4) as u64).size((COUNTERS * 4) as u64);
            copy_buffer(ctx, s.sync.cmd, &batch.cull.counters, &s.stats, &[region]);
        }
        memory_barrier(ctx, s.sync.cmd, S::TRANSFER, A::TRANSFER_WRITE, S::HOST, A::HOST_READ);
    }
}
