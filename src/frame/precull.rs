//! The host's half of culling: per batch, the candidate list of the cull pass
//! ([`crate::passes::cull::precull`]) and the instance records of the candidates only. An
//! instance the CPU leaves out is neither uploaded nor tested on the GPU, so 90,000 agents out
//! of view cost a sphere test each on the CPU instead of a 272-byte record and a cull lane.

use super::{Renderer, Slot};
use crate::passes::cull::precull;
use crate::passes::types::{FrameGpu, InstanceGpu};
use std::time::Instant;

impl Renderer {
    /// Batch `b`'s share of its character's `instances`.
    pub(super) fn batch_part<'a>(&self, b: usize, instances: &'a [InstanceGpu]) -> &'a [InstanceGpu] {
        let first = (self.batches[b].first as usize).min(instances.len());
        let end = (first + self.batches[b].max_instances as usize).min(instances.len());
        &instances[first..end]
    }

    /// Batch `b`'s candidate list for `part` (the pre-test, which updates its flags) into
    /// `self.candidates[b]`: count first, then the indices.
    fn precull_batch(&mut self, b: usize, f: &FrameGpu, part: &[InstanceGpu]) {
        let t0 = Instant::now();
        precull(f, part, &mut self.batches[b].tested[..part.len()], &mut self.candidates[b]);
        self.host_ms += t0.elapsed().as_secs_f64() * 1e3;
    }

    /// Run the next frame's pre-test now, for a caller that builds records lazily
    /// (`runtime::SceneRun`): per character, the instances the cull pass will test, the only
    /// ones whose records the GPU reads at all (and beyond their world matrix, only those that
    /// are not leaving the view). Only the world matrices of `instances` need be this frame's
    /// here; the next [`Renderer::submit_with`] must get the same `frame` and counts, and uses
    /// these lists instead of testing again.
    pub fn prepare(&mut self, frame: &FrameGpu, instances: &[&[InstanceGpu]]) -> Vec<Vec<u32>> {
        self.host_ms = 0.0;
        let mut out = vec![Vec::new(); instances.len()];
        for (c, inst) in instances.iter().enumerate() {
            let ch = &self.characters[c];
            let (first_batch, chunks) = (ch.first_batch, ch.plan.chunks() as usize);
            for b in first_batch..first_batch + chunks {
                let part = self.batch_part(b, inst);
                self.precull_batch(b, &self.chunk_constants(b, frame, part.len() as u32), part);
                let first = self.batches[b].first;
                out[c].extend(self.candidates[b][1..].iter().map(|&i| first + i));
                self.prepared_len[b] = part.len();
            }
        }
        self.prepared_for = Some(frame.view_proj);
        out
    }

    /// Slot `k`, batch `b`: the candidate list ([`Renderer::prepare`]'s, or tested now against
    /// `f`'s frustum) and the candidates' records (in runs of consecutive indices: with
    /// everything in view that is one copy, as before the pre-test).
    pub(super) fn write_batch_instances(
        &mut self,
        k: usize,
        b: usize,
        f: &FrameGpu,
        part: &[InstanceGpu],
        prepared: bool,
    ) {
        if prepared {
            assert!(self.prepared_len[b] == part.len(), "submit_with after prepare must get the counts prepare got");
        } else {
            self.precull_batch(b, f, part);
        }
        let t0 = Instant::now();
        let list = &self.candidates[b];
        let s: &mut Slot = &mut self.slots[k];
        s.candidates[b].write(0, bytemuck::cast_slice(list));
        s.tested[b] = list[0];
        let size = std::mem::size_of::<InstanceGpu>();
        let ids = &list[1..];
        let mut r = 0;
        while r < ids.len() {
            let start = ids[r] as usize;
            let mut end = start + 1;
            r += 1;
            while r < ids.len() && ids[r] as usize == end {
                end += 1;
                r += 1;
            }
            s.instances[b].write(start * size, bytemuck::cast_slice(&part[start..end]));
        }
        self.host_ms += t0.elapsed().as_secs_f64() * 1e3;
    }

    /// Host milliseconds the last [`Renderer::submit_with`] (with its [`Renderer::prepare`],
    /// if any) spent pre-culling and writing instance records (not waiting for its slot, not
    /// recording).
    pub fn last_host_ms(&self) -> f64 {
        self.last_host_ms
    }

    /// Instances the last frame's cull pass tested in batch `b` (after the CPU's pre-test).
    pub fn last_tested(&self, b: usize) -> u32 {
        let k = (self.next + super::FRAMES_IN_FLIGHT - 1) % super::FRAMES_IN_FLIGHT;
        self.slots[k].tested[b]
    }
}
