//! What tests, `horde pose` and `compare` read back from the renderer after a frame: the
//! image, character 0's visible list, model matrices and skinned vertices (chunk by chunk,
//! addressed by the character's own instance numbers), and the CPU palette override.
//! One-off downloads, not per frame.

use super::{Batch, Renderer};
use crate::gpu::buffer::download;
use crate::gpu::{Buffer, Result};
use crate::passes::types::{SkinnedVertexGpu, VisibleGpu, COUNTERS, C_IMPOSTOR, C_VISIBLE};
use ash::vk;
use glam::Mat4;

/// One instance as the GPU left it.
pub struct InstanceReadback {
    pub lod: u32,
    /// Model-space matrix of every node.
    pub globals: Vec<Mat4>,
    /// World-space skinned vertices of its LOD, in the LOD's vertex order.
    pub skinned: Vec<SkinnedVertexGpu>,
}

/// Where one instance of character 0 ended up after the last frame.
struct Placed {
    /// Its chunk (index into `Renderer::batches`).
    batch: usize,
    /// Its slot in the chunk's visible list (indexes the chunk's matrices and palettes).
    slot: usize,
    visible: VisibleGpu,
}

impl Renderer {
    /// Skin character 0's single instance with this palette (one matrix per palette entry,
    /// world space: world * global * inverse bind) instead of the sampled one; None: back to
    /// normal. Only for one instance with culling off (its visible slot is 0).
    pub fn set_palette_override(&mut self, palette: Option<&[Mat4]>) -> Result<()> {
        self.wait_all()?;
        let count = self.characters[0].gpu.palette_count as usize;
        let single = self.characters[0].plan.instances == 1 && !self.options.frustum;
        let ctx = self.ctx.clone();
        let b = &mut self.batches[self.characters[0].first_batch];
        b.palette_override = match palette {
            None => None,
            Some(p) => {
                assert_eq!(p.len(), count, "one matrix per palette entry");
                assert!(single, "palette override: one instance, culling off");
                let rows: Vec<[f32; 12]> = p
                    .iter()
                    .map(|m| {
                        let t = m.transpose().to_cols_array();
                        [t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11]]
                    })
                    .collect();
                Some(Buffer::with_data(
                    &ctx,
                    "palette override",
                    bytemuck::cast_slice(&rows),
                    vk::BufferUsageFlags::TRANSFER_SRC,
                )?)
            }
        };
        Ok(())
    }

    /// The last drawn frame as RGBA8 (sRGB-encoded), top row first. Call after the frame
    /// completed ([`Renderer::frame`] or [`Renderer::wait_all`]).
    pub fn image(&self) -> image::RgbaImage {
        let (w, h) = (self.extent.width, self.extent.height);
        let k = self.last_drawn.expect("no frame was drawn");
        assert!(!self.slots[k].sync.pending(), "frame still in flight: call wait_all first");
        let bytes = self.slots[k].readback.mapped()[..(w * h * 4) as usize].to_vec();
        image::RgbaImage::from_raw(w, h, bytes).expect("read-back size")
    }

    /// One chunk's visible list, in GPU order (instance numbers local to the chunk).
    fn chunk_visible(&self, b: &Batch) -> Result<Vec<VisibleGpu>> {
        let counters: Vec<u32> =
            bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.cull.counters, 0, (COUNTERS * 4) as u64)?);
        let n = counters[C_VISIBLE] as u64;
        if n == 0 {
            return Ok(Vec::new());
        }
        Ok(bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.cull.visible, 0, n * 16)?))
    }

    /// Character 0's visible instances after the last completed frame, chunk after chunk (GPU
    /// order within a chunk). `instance` is the character's instance number; `skinned_base`
    /// is local to the instance's chunk's pool.
    pub fn read_visible(&self) -> Result<Vec<VisibleGpu>> {
        let mut out = Vec::new();
        for b in self.character_batches(0) {
            out.extend(self.chunk_visible(b)?.into_iter().map(|v| VisibleGpu { instance: v.instance + b.first, ..v }));
        }
        Ok(out)
    }

    /// Character 0's impostors after the last completed frame: their instance numbers, chunk
    /// after chunk (GPU order within a chunk).
    pub fn read_impostors(&self) -> Result<Vec<u32>> {
        let mut out = Vec::new();
        for b in self.character_batches(0) {
            let counters: Vec<u32> =
                bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.cull.counters, 0, (COUNTERS * 4) as u64)?);
            let n = counters[C_IMPOSTOR] as u64;
            if n > 0 {
                let local: Vec<u32> =
                    bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.cull.impostor_list, 0, n * 4)?);
                out.extend(local.into_iter().map(|i| i + b.first));
            }
        }
        Ok(out)
    }

    fn character_batches(&self, c: usize) -> &[Batch] {
        let ch = &self.characters[c];
        &self.batches[ch.first_batch..ch.first_batch + ch.plan.chunks() as usize]
    }

    /// Where instances 0..n of character 0 were placed (panics if one was culled).
    fn placed(&self, n: u32) -> Result<Vec<Placed>> {
        let first = self.characters[0].first_batch;
        let mut by_instance: Vec<Option<Placed>> = (0..n).map(|_| None).collect();
        for (j, b) in self.character_batches(0).iter().enumerate() {
            for (slot, v) in self.chunk_visible(b)?.into_iter().enumerate() {
                let i = (v.instance + b.first) as usize;
                if i < n as usize {
                    by_instance[i] = Some(Placed { batch: first + j, slot, visible: v });
                }
            }
        }
        Ok(by_instance
            .into_iter()
            .enumerate()
            .map(|(i, p)| p.unwrap_or_else(|| panic!("instance {i} was culled")))
            .collect())
    }

    fn expect_models(&self) {
        assert!(
            self.keep_models,
            "model matrices are read back only after Renderer::keep_model_matrices, from the next frame on"
        );
    }

    /// Model-space matrices of every node of instances 0..n of character 0 (instance-major).
    pub fn read_globals(&self, n: u32) -> Result<Vec<Mat4>> {
        self.expect_models();
        let nodes = self.characters[0].gpu.node_count as u64;
        let mut out = Vec::new();
        for p in self.placed(n)? {
            let b = &self.batches[p.batch];
            let bytes = download(&self.ctx, &b.globals, p.slot as u64 * nodes * 64, nodes * 64)?;
            let m: Vec<[f32; 16]> = bytemuck::pod_collect_to_vec(&bytes);
            out.extend(m.iter().map(Mat4::from_cols_array));
        }
        Ok(out)
    }

    /// The LOD instance `i` of character 0 was drawn at and its skinned vertices, in that
    /// LOD's vertex order (LOD0: the character's; LOD1..3: see `passes::character::build_lods`).
    pub fn read_skinned_lod(&self, i: u32) -> Result<(u32, Vec<SkinnedVertexGpu>)> {
        let ch = &self.characters[0];
        let batch = ch.first_batch + (i / ch.plan.per_chunk) as usize;
        let b = &self.batches[batch];
        let slot = self.chunk_visible(b)?.into_iter().position(|v| v.instance + b.first == i);
        let slot = slot.unwrap_or_else(|| panic!("instance {i} was culled"));
        let p = Placed { batch, slot, visible: self.chunk_visible(b)?[slot] };
        let count = self.characters[0].gpu.lods[p.visible.lod as usize].vertex_count as u64;
        Ok((p.visible.lod, self.skinned_range(&self.batches[p.batch], p.visible.skinned_base, count)?))
    }

    /// Skinned vertices of instances 0..n of character 0 at LOD0 (instance-major, vertex order).
    pub fn read_skinned(&self, n: u32) -> Result<Vec<SkinnedVertexGpu>> {
        let verts = self.characters[0].gpu.vertex_count as u64;
        let mut out = Vec::new();
        for (i, p) in self.placed(n)?.iter().enumerate() {
            assert_eq!(p.visible.lod, 0, "instance {i} is at LOD{}", p.visible.lod);
            out.extend(self.skinned_range(&self.batches[p.batch], p.visible.skinned_base, verts)?);
        }
        Ok(out)
    }

    /// Instance `i` of character `c` after the last completed frame: its LOD, model-space
    /// matrices of every node (none unless that frame kept them:
    /// [`Renderer::keep_model_matrices`]) and skinned vertices in its LOD's vertex order; None
    /// when it was culled or dropped. For `stress verify`.
    pub fn read_instance(&self, c: usize, i: u32) -> Result<Option<InstanceReadback>> {
        let ch = &self.characters[c];
        let batch = ch.first_batch + (i / ch.plan.per_chunk) as usize;
        let b = &self.batches[batch];
        let vis = self.chunk_visible(b)?;
        let Some(slot) = vis.iter().position(|v| v.instance + b.first == i) else { return Ok(None) };
        let v = vis[slot];
        let nodes = ch.gpu.node_count as u64;
        let m: Vec<[f32; 16]> = match self.keep_models {
            true => {
                bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.globals, slot as u64 * nodes * 64, nodes * 64)?)
            }
            false => Vec::new(),
        };
        let count = ch.gpu.lods[v.lod as usize].vertex_count as u64;
        Ok(Some(InstanceReadback {
            lod: v.lod,
            globals: m.iter().map(Mat4::from_cols_array).collect(),
            skinned: self.skinned_range(b, v.skinned_base, count)?,
        }))
    }

    /// Character `c`'s visible instances after the last completed frame (numbers over the
    /// whole crowd), with their LODs.
    pub fn visible_instances(&self, c: usize) -> Result<Vec<(u32, u32)>> {
        let mut out = Vec::new();
        for b in self.character_batches(c) {
            out.extend(self.chunk_visible(b)?.into_iter().map(|v| (v.instance + b.first, v.lod)));
        }
        Ok(out)
    }

    /// Per LOD of character `c`, where each vertex comes from.
    pub fn lod_sources(&self, c: usize) -> &[Vec<crate::passes::character::VertexSource>] {
        &self.characters[c].gpu.lod_sources
    }

    fn skinned_range(&self, b: &Batch, base: u32, count: u64) -> Result<Vec<SkinnedVertexGpu>> {
        let sz = std::mem::size_of::<SkinnedVertexGpu>() as u64;
        Ok(bytemuck::pod_collect_to_vec(&download(&self.ctx, &b.skinned, base as u64 * sz, count * sz)?))
    }
}
