//! One frame: the order of the passes, the barriers between them, the timestamps around each,
//! and two frames in flight.
//!
//! ```text
//!  CPU: write slot k's Frame + Instance[] (mapped)          CPU: prepare frame n+1 in slot k^1
//!        │                                                        while the GPU runs frame n
//!  GPU:  ├ wait: previous frame's draw done with shared buffers (execution barrier)
//!        ├ sample (all characters) ─ compute→compute ─ fk ─ compute→compute ─ skin
//!        ├ compute→vertex+transfer
//!        └ draw: terrain + every character (dynamic rendering) ─ copy colour to slot k read-back
//! ```
//!
//! Host-written data (frame constants, instance parameters) and the read-back live per slot,
//! so the CPU fills one slot while the GPU reads the other. The GPU-only intermediates (local
//! poses, model matrices, palettes, skinned vertices) are shared: one copy, protected by the
//! barrier at the start of each frame, which orders this frame's compute writes after the
//! previous frame's reads on the same queue.

use crate::asset::Model;
use crate::gpu::buffer::download;
use crate::gpu::image::barrier;
use crate::gpu::pipeline::memory_barrier;
use crate::gpu::{Buffer, Context, Image, Result, Timestamps, VkContext};
use crate::passes::draw::{begin_rendering, end_rendering, DrawPass, COLOR_FORMAT, DEPTH_FORMAT};
use crate::passes::fk::{FkBuffers, FkPass};
use crate::passes::sample::SamplePass;
use crate::passes::skin::SkinPass;
use crate::passes::terrain::TerrainPass;
use crate::passes::types::{FrameGpu, InstanceGpu, SkinnedVertexGpu};
use crate::passes::GpuCharacter;
use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Names of the timed passes, in order.
pub const PASS_NAMES: [&str; 4] = ["sample", "fk", "skin", "draw"];
/// Frames the CPU may have submitted before it waits for the oldest.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// GPU milliseconds per pass of one frame (timestamp queries), in [`PASS_NAMES`] order.
#[derive(Clone, Debug, Default)]
pub struct FrameTimes {
    pub pass_ms: Vec<f64>,
}

/// Device memory by category, bytes.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MemoryUse {
    /// Skeletons, clips, bind-pose meshes, textures, terrain: uploaded once.
    pub character: u64,
    /// Frame constants and instance parameters (per slot), local poses, model matrices, palettes.
    pub per_frame: u64,
    /// The skinned-vertex buffer the draw pass pulls from.
    pub skinned_vertices: u64,
    /// Colour and depth targets and the read-backs.
    pub targets: u64,
}

impl MemoryUse {
    pub fn total(&self) -> u64 {
        self.character + self.per_frame + self.skinned_vertices + self.targets
    }
}

/// Bytes the per-frame buffers of one character need (the same sizes `Batch::new` allocates).
fn batch_sizes(nodes: u64, palette: u64, vertices: u64, n: u64) -> (u64, u64, u64, u64, u64) {
    let inst = n * std::mem::size_of::<InstanceGpu>() as u64;
    let skinned = n * vertices * std::mem::size_of::<SkinnedVertexGpu>() as u64;
    (inst, n * nodes * 48, n * nodes * 64, n * palette * 48, skinned)
}

/// Device memory a renderer for these characters and target size will allocate, computed
/// before anything is allocated (so a scene that does not fit fails with a clear message).
pub fn estimate_memory(chars: &[(&Model, u32)], width: u32, height: u32) -> MemoryUse {
    let mut m =
        MemoryUse { targets: width as u64 * height as u64 * (8 + 4 * FRAMES_IN_FLIGHT as u64), ..Default::default() };
    for (model, n) in chars {
        let (nodes, pal, verts) =
            (model.skeleton.nodes.len() as u64, model.skeleton.palette.len() as u64, model.vertex_count() as u64);
        let (inst, locals, globals, palette, skinned) = batch_sizes(nodes, pal, verts, (*n).max(1) as u64);
        m.per_frame += inst * FRAMES_IN_FLIGHT as u64 + locals + globals + palette;
        m.skinned_vertices += skinned;
        m.character += verts * 60
            + model.triangle_count() as u64 * 12
            + model.textures.iter().map(|t| t.width as u64 * t.height as u64 * 16 / 3).sum::<u64>();
    }
    m
}

const STORAGE_SRC: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw() | vk::BufferUsageFlags::TRANSFER_SRC.as_raw(),
);

/// One character type: its static data, its shared intermediates, its descriptor sets.
struct Batch {
    character: GpuCharacter,
    max_instances: u32,
    locals: Buffer,
    globals: Buffer,
    palette: Buffer,
    skinned: Buffer,
    /// Per slot: sample, fk, skin, draw sets.
    sets: Vec<[vk::DescriptorSet; 4]>,
    material_sets: Vec<vk::DescriptorSet>,
}

/// What the CPU writes for one frame, and how it learns the frame is done.
struct Slot {
    /// Frame constants, one buffer per batch (the counts differ per character).
    frames: Vec<Buffer>,
    /// Instance parameters, one buffer per batch.
    instances: Vec<Buffer>,
    counts: Vec<u32>,
    readback: Buffer,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    timestamps: Timestamps,
    pending: bool,
}

pub struct Renderer {
    ctx: Arc<Context>,
    pub extent: vk::Extent2D,
    sample: SamplePass,
    fk: FkPass,
    skin: SkinPass,
    draw: DrawPass,
    terrain: Option<TerrainPass>,
    batches: Vec<Batch>,
    slots: Vec<Slot>,
    next: usize,
    last_drawn: Option<usize>,
    color: Image,
    depth: Image,
    pub memory: MemoryUse,
}

/// Storage writes of one compute pass made visible to the next compute pass.
fn compute_to_compute(ctx: &Context, cmd: vk::CommandBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    memory_barrier(ctx, cmd, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, S::COMPUTE_SHADER, A::SHADER_STORAGE_READ);
}

/// Skinned vertices (and every other compute result) to the vertex shader and to transfers.
fn compute_to_vertex_and_transfer(ctx: &Context, cmd: vk::CommandBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    let dst_access = A::SHADER_STORAGE_READ | A::TRANSFER_READ;
    memory_barrier(ctx, cmd, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, S::VERTEX_SHADER | S::TRANSFER, dst_access);
}

/// Start of a frame: the previous frame's readers of the shared intermediates (vertex
/// shader, transfers, compute) finish before this frame's compute writes them (WAR).
fn previous_frame_to_compute(ctx: &Context, cmd: vk::CommandBuffer) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    let src = S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER | S::TRANSFER;
    memory_barrier(ctx, cmd, src, A::NONE, S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE | A::SHADER_STORAGE_READ);
}

impl Batch {
    fn new(ctx: &Arc<Context>, model: &Model, n: u32) -> Result<Batch> {
        let character = GpuCharacter::new(ctx, model)?;
        let (nodes, pal, verts) =
            (character.node_count as u64, character.palette_count as u64, character.vertex_count as u64);
        let (_, locals, globals, palette, skinned) = batch_sizes(nodes, pal, verts, n as u64);
        let gpu = |name: &str, bytes: u64| {
            Buffer::new(ctx, &format!("{}: {name}", model.source), bytes, STORAGE_SRC, MemoryLocation::GpuOnly)
        };
        Ok(Batch {
            max_instances: n,
            locals: gpu("local poses", locals)?,
            globals: gpu("model matrices", globals)?,
            palette: gpu("skinning palettes", palette)?,
            skinned: gpu("skinned vertices", skinned)?,
            character,
            sets: Vec::new(),
            material_sets: Vec::new(),
        })
    }
}

fn new_slot(ctx: &Arc<Context>, i: usize, chars: &[(&Model, u32)], extent: vk::Extent2D) -> Result<Slot> {
    let frames = chars
        .iter()
        .map(|(m, _)| {
            let bytes = std::mem::size_of::<FrameGpu>() as u64;
            Buffer::new(
                ctx,
                &format!("{}: frame constants [{i}]", m.source),
                bytes,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let instances = chars
        .iter()
        .map(|(m, n)| {
            let bytes = *n as u64 * std::mem::size_of::<InstanceGpu>() as u64;
            Buffer::new(
                ctx,
                &format!("{}: instances [{i}]", m.source),
                bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let readback = Buffer::new(
        ctx,
        &format!("colour read-back [{i}]"),
        extent.width as u64 * extent.height as u64 * 4,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    let pool = *ctx.command_pool.lock().unwrap_or_else(|p| p.into_inner());
    let ai = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
    // SAFETY: pool access serialised by the context's mutex (held above only for the copy of
    // the handle; allocation is externally synchronised by this single-threaded owner).
    let cmd = unsafe { ctx.device.allocate_command_buffers(&ai) }.what("frame command buffer")?[0];
    // SAFETY: live device.
    let fence = unsafe { ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) }.what("frame fence")?;
    Ok(Slot {
        frames,
        instances,
        counts: vec![0; chars.len()],
        readback,
        cmd,
        fence,
        timestamps: Timestamps::new(ctx, 8)?,
        pending: false,
    })
}

impl Renderer {
    /// A renderer for up to `max_instances` instances of one character.
    pub fn new(ctx: &Arc<Context>, model: &Model, max_instances: u32, width: u32, height: u32) -> Result<Renderer> {
        Self::with_characters(ctx, &[(model, max_instances.max(1))], width, height)
    }

    /// A renderer for several character types, each with its instance capacity.
    pub fn with_characters(ctx: &Arc<Context>, chars: &[(&Model, u32)], width: u32, height: u32) -> Result<Renderer> {
        let chars: Vec<(&Model, u32)> = chars.iter().map(|(m, n)| (*m, (*n).max(1))).collect();
        let extent = vk::Extent2D { width, height };
        let mut batches = chars.iter().map(|(m, n)| Batch::new(ctx, m, *n)).collect::<Result<Vec<_>>>()?;
        let slots = (0..FRAMES_IN_FLIGHT).map(|i| new_slot(ctx, i, &chars, extent)).collect::<Result<Vec<_>>>()?;
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            1,
        )?;
        let depth =
            Image::new(ctx, "depth target", extent, DEPTH_FORMAT, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT, 1)?;
        let sets_per = (FRAMES_IN_FLIGHT * batches.len()) as u32;
        let materials: usize = batches.iter().map(|b| b.character.materials.len()).sum();
        let (sample, fk, skin) =
            (SamplePass::new(ctx, sets_per)?, FkPass::new(ctx, sets_per)?, SkinPass::new(ctx, sets_per)?);
        let draw = DrawPass::new(ctx, sets_per.max(materials as u32))?;
        for (bi, b) in batches.iter_mut().enumerate() {
            for s in &slots {
                let (inst, frame) = (&s.instances[bi], &s.frames[bi]);
                let fb =
                    FkBuffers { frame, instances: inst, locals: &b.locals, globals: &b.globals, palette: &b.palette };
                b.sets.push([
                    sample.bind(ctx, frame, inst, &b.character, &b.locals)?,
                    fk.bind(ctx, &fb, &b.character)?,
                    skin.bind(ctx, frame, &b.palette, &b.character, &b.skinned)?,
                    draw.bind_frame(frame, &b.skinned, &b.character, inst)?,
                ]);
            }
            b.material_sets = draw.bind_materials(&b.character)?;
        }
        let mut memory = estimate_memory(&chars, width, height);
        memory.character = batches.iter().map(|b| b.character.bytes).sum();
        Ok(Renderer {
            ctx: ctx.clone(),
            extent,
            sample,
            fk,
            skin,
            draw,
            terrain: None,
            batches,
            slots,
            next: 0,
            last_drawn: None,
            color,
            depth,
            memory,
        })
    }

    /// Draw this static mesh (counter-clockwise seen from above) under the characters.
    pub fn set_terrain(&mut self, positions: &[Vec3], normals: &[Vec3], indices: &[u32]) -> Result<()> {
        self.wait_all()?;
        // The terrain reads only the camera and light, the same in every batch's constants.
        let frames: Vec<&Buffer> = self.slots.iter().map(|s| &s.frames[0]).collect();
        let t = TerrainPass::new(&self.ctx, positions, normals, indices, &frames)?;
        self.memory.character += t.bytes;
        self.terrain = Some(t);
        Ok(())
    }

    pub fn max_instances(&self, batch: usize) -> u32 {
        self.batches[batch].max_instances
    }

    /// Submit one frame without waiting for it: `instances[b]` for batch `b`. Waits first for
    /// the frame that last used the slot, and returns that frame's times (if there was one).
    pub fn submit(&mut self, frame: &FrameGpu, instances: &[&[InstanceGpu]], draw: bool) -> Result<Option<FrameTimes>> {
        assert_eq!(instances.len(), self.batches.len(), "one instance list per character");
        let k = self.next;
        let done = self.wait_slot(k)?;
        let s = &mut self.slots[k];
        for (b, (inst, batch)) in instances.iter().zip(&self.batches).enumerate() {
            assert!(inst.len() <= batch.max_instances as usize, "more instances than the renderer was built for");
            s.instances[b].write(0, bytemuck::cast_slice(inst));
            s.counts[b] = inst.len() as u32;
            let ch = &batch.character;
            let f = FrameGpu {
                instance_count: inst.len() as u32,
                node_count: ch.node_count,
                palette_count: ch.palette_count,
                vertex_count: ch.vertex_count,
                clip_count: ch.clip_count,
                ..*frame
            };
            s.frames[b].write(0, bytemuck::bytes_of(&f));
        }
        self.record_and_submit(k, draw)?;
        if draw {
            self.last_drawn = Some(k);
        }
        self.next = (k + 1) % FRAMES_IN_FLIGHT;
        Ok(done)
    }

    /// Wait for every submitted frame; returns their times, oldest first.
    pub fn wait_all(&mut self) -> Result<Vec<FrameTimes>> {
        let mut out = Vec::new();
        for i in 0..FRAMES_IN_FLIGHT {
            let k = (self.next + i) % FRAMES_IN_FLIGHT;
            if let Some(t) = self.wait_slot(k)? {
                out.push(t);
            }
        }
        Ok(out)
    }

    /// Submit one frame of one character and wait for it.
    pub fn frame(&mut self, frame: &FrameGpu, instances: &[InstanceGpu], draw: bool) -> Result<FrameTimes> {
        self.submit(frame, &[instances], draw)?;
        Ok(self.wait_all()?.pop().unwrap_or_default())
    }

    fn wait_slot(&mut self, k: usize) -> Result<Option<FrameTimes>> {
        let s = &mut self.slots[k];
        if !s.pending {
            return Ok(None);
        }
        let d = &self.ctx.device;
        // SAFETY: the fence belongs to a submitted frame.
        unsafe {
            d.wait_for_fences(&[s.fence], true, u64::MAX).what("wait for frame")?;
            d.reset_fences(&[s.fence]).what("reset frame fence")?;
        }
        s.pending = false;
        Ok(Some(FrameTimes { pass_ms: s.timestamps.intervals_ms()? }))
    }
}

impl Renderer {
    /// Record slot `k`'s command buffer and submit it (signals the slot's fence).
    ///
    /// Timestamp placement follows what lavapipe does (Mesa 22.3, lvp_execute.c): a timestamp
    /// is captured at the next flush, and a pipeline barrier flushes and waits; so each mark is
    /// followed at once by a barrier, which makes interval i exactly pass i there. On other
    /// drivers an ALL_COMMANDS timestamp waits for earlier work, which gives the same split.
    fn record_and_submit(&mut self, k: usize, draw: bool) -> Result<()> {
        let ctx = self.ctx.clone();
        let d = &ctx.device;
        let cmd = self.slots[k].cmd;
        // SAFETY: the slot's previous submission completed (waited in `submit`).
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()).what("reset frame commands")?;
            let bi = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &bi).what("begin frame commands")?;
        }
        self.record_compute(k);
        if draw {
            self.record_draw(k);
        }
        // SAFETY: recording finished; fence unsignalled.
        unsafe {
            d.end_command_buffer(cmd).what("end frame commands")?;
            let cmds = [cmd];
            d.queue_submit(ctx.queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], self.slots[k].fence)
                .what("submit frame")?;
        }
        self.slots[k].pending = true;
        Ok(())
    }

    fn record_compute(&mut self, k: usize) {
        let ctx = &*self.ctx;
        let s = &mut self.slots[k];
        let cmd = s.cmd;
        s.timestamps.reset(cmd);
        s.timestamps.mark(cmd);
        previous_frame_to_compute(ctx, cmd);
        for (b, batch) in self.batches.iter().enumerate() {
            self.sample.record(ctx, cmd, batch.sets[k][0], s.counts[b], batch.character.node_count);
        }
        s.timestamps.mark(cmd);
        compute_to_compute(ctx, cmd);
        for (b, batch) in self.batches.iter().enumerate() {
            self.fk.record(ctx, cmd, batch.sets[k][1], s.counts[b]);
        }
        s.timestamps.mark(cmd);
        compute_to_compute(ctx, cmd);
        for (b, batch) in self.batches.iter().enumerate() {
            self.skin.record(ctx, cmd, batch.sets[k][2], s.counts[b], batch.character.vertex_count);
        }
        s.timestamps.mark(cmd);
        compute_to_vertex_and_transfer(ctx, cmd);
    }

    fn record_draw(&mut self, k: usize) {
        let ctx = &*self.ctx;
        let s = &mut self.slots[k];
        let cmd = s.cmd;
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
        for (b, batch) in self.batches.iter().enumerate() {
            self.draw.record(cmd, batch.sets[k][3], &batch.material_sets, &batch.character, s.counts[b]);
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
        // SAFETY: image in TRANSFER_SRC layout; the read-back holds w*h*4 bytes.
        unsafe {
            ctx.device.cmd_copy_image_to_buffer(
                cmd,
                self.color.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                s.readback.raw,
                &[copy],
            )
        };
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        // transfer → host: the read-back is mapped and read after the fence.
        memory_barrier(ctx, cmd, S::TRANSFER, A::TRANSFER_WRITE, S::HOST, A::HOST_READ);
    }

    /// The last drawn frame as RGBA8 (sRGB-encoded), top row first. Call after the frame
    /// completed ([`Renderer::frame`] or [`Renderer::wait_all`]).
    pub fn image(&self) -> image::RgbaImage {
        let (w, h) = (self.extent.width, self.extent.height);
        let k = self.last_drawn.expect("no frame was drawn");
        assert!(!self.slots[k].pending, "frame still in flight: call wait_all first");
        let bytes = self.slots[k].readback.mapped()[..(w * h * 4) as usize].to_vec();
        image::RgbaImage::from_raw(w, h, bytes).expect("read-back size")
    }

    /// Model-space matrices of every node of the first `n` instances of batch 0
    /// (instance-major), from the last completed frame.
    pub fn read_globals(&self, n: u32) -> Result<Vec<Mat4>> {
        let b = &self.batches[0];
        let bytes = download(&self.ctx, &b.globals, 0, n as u64 * b.character.node_count as u64 * 64)?;
        Ok(bytemuck::pod_collect_to_vec::<u8, [f32; 16]>(&bytes).iter().map(Mat4::from_cols_array).collect())
    }

    /// Palette matrices (affine, as 4x4) of the first `n` instances of batch 0.
    pub fn read_palette(&self, n: u32) -> Result<Vec<Mat4>> {
        let b = &self.batches[0];
        let bytes = download(&self.ctx, &b.palette, 0, n as u64 * b.character.palette_count as u64 * 48)?;
        let rows: Vec<[f32; 12]> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(rows
            .iter()
            .map(|r| {
                Mat4::from_cols_array(&[
                    r[0], r[4], r[8], 0.0, r[1], r[5], r[9], 0.0, r[2], r[6], r[10], 0.0, r[3], r[7], r[11], 1.0,
                ])
            })
            .collect())
    }

    /// Skinned vertices of the first `n` instances of batch 0 (instance-major, vertex order).
    pub fn read_skinned(&self, n: u32) -> Result<Vec<SkinnedVertexGpu>> {
        let b = &self.batches[0];
        let sz = std::mem::size_of::<SkinnedVertexGpu>() as u64;
        let bytes = download(&self.ctx, &b.skinned, 0, n as u64 * b.character.vertex_count as u64 * sz)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        self.ctx.wait_idle();
        let pool = *self.ctx.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        // SAFETY: device idle; handles owned by us.
        unsafe {
            for s in &self.slots {
                self.ctx.device.destroy_fence(s.fence, None);
                self.ctx.device.free_command_buffers(pool, &[s.cmd]);
            }
        }
    }
}
