//! The host's half of culling: per batch, the candidate list of the cull pass
//! ([`crate::passes::cull::precull`]) and the instance records of the candidates only. An
//! instance the CPU leaves out is neither uploaded nor tested on the GPU, so 90,000 agents out
//! of view cost a sphere test each on the CPU instead of a 272-byte record and a cull lane.

use super::{Renderer, Slot};
use crate::passes::cull::{precull, PreTest};
use crate::passes::types::{FrameGpu, InstanceGpu};
use std::time::Instant;

impl Renderer {
    /// Slot `k`, batch `b`: test `part` against `f`'s frustum, write the candidate list and
    /// the candidates' records (in runs of consecutive indices: with everything in view that
    /// is one copy, as before the pre-test).
    pub(super) fn write_batch_instances(&mut self, k: usize, b: usize, f: &FrameGpu, part: &[InstanceGpu]) {
        let t0 = Instant::now();
        let list = &mut self.precull_list;
        precull(f, part, &mut self.batches[b].tested[..part.len()], list);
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

    /// Per character, the instances of `instances` whose whole record the GPU may read in a
    /// frame submitted with `frame` ([`crate::passes::cull::PreTest`], with each chunk's own
    /// constants): the others' records are read for their world matrix at most. A caller that
    /// builds records lazily (`runtime::SceneRun`) completes these before submitting.
    pub fn instances_read(&self, frame: &FrameGpu, instances: &[&[InstanceGpu]]) -> Vec<Vec<u32>> {
        let mut out = vec![Vec::new(); instances.len()];
        for (c, inst) in instances.iter().enumerate() {
            let ch = &self.characters[c];
            for j in 0..ch.plan.chunks() as usize {
                let b = ch.first_batch + j;
                let first = self.batches[b].first as usize;
                let end = (first + self.batches[b].max_instances as usize).min(inst.len());
                let part = &inst[first.min(inst.len())..end];
                let test = PreTest::new(&self.chunk_constants(b, frame, part.len() as u32));
                out[c].extend(
                    part.iter().enumerate().filter(|(_, x)| test.keeps(&x.world)).map(|(i, _)| (first + i) as u32),
                );
            }
        }
        out
    }

    /// Host milliseconds the last [`Renderer::submit_with`] spent pre-culling and writing
    /// instance records (not waiting for its slot, not recording).
    pub fn last_host_ms(&self) -> f64 {
        self.last_host_ms
    }

    /// Instances the last frame's cull pass tested in batch `b` (after the CPU's pre-test).
    pub fn last_tested(&self, b: usize) -> u32 {
        let k = (self.next + super::FRAMES_IN_FLIGHT - 1) % super::FRAMES_IN_FLIGHT;
        self.slots[k].tested[b]
    }
}
