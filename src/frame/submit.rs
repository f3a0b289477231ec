//! Submitting frames: the instance lists and the per-character compact lists (IK overrides,
//! active morph targets) written into a free slot, two frames in flight, waiting and the
//! frame's times.

use super::{chunks, FrameTimes, Renderer, FRAMES_IN_FLIGHT};
use crate::gpu::{GpuError, Result};
use crate::passes::types::{FrameGpu, IkInstanceGpu, InstanceGpu, MorphActiveGpu, COUNTERS};

/// The per-character compact lists of one frame ([`Renderer::submit_with`]).
#[derive(Clone, Copy, Default)]
pub struct FrameLists<'a> {
    pub ik: Option<&'a [&'a [IkInstanceGpu]]>,
    pub morphs: Option<&'a [&'a [MorphActiveGpu]]>,
}

impl Renderer {
    /// Submit one frame without waiting for it: `instances[b]` for batch `b`. Waits first for
    /// the frame that last used the slot, and returns that frame's times (if there was one).
    /// `frame.proj_scale` must be set when LOD selection is on (see [`super::proj_scale`]).
    pub fn submit(&mut self, frame: &FrameGpu, instances: &[&[InstanceGpu]], draw: bool) -> Result<Option<FrameTimes>> {
        self.submit_with_ik(frame, instances, None, draw)
    }

    /// [`Renderer::submit`] with IK overrides: `ik[b]` is batch b's compact list, entry k for
    /// the instances whose `InstanceGpu::ik` is k (others: [`NO_IK`]). The FK pass applies them.
    /// With `None` (or for a batch without a list) every instance must carry [`NO_IK`].
    pub fn submit_with_ik(
        &mut self,
        frame: &FrameGpu,
        instances: &[&[InstanceGpu]],
        ik: Option<&[&[IkInstanceGpu]]>,
        draw: bool,
    ) -> Result<Option<FrameTimes>> {
        self.submit_with(frame, instances, FrameLists { ik, morphs: None }, draw)
    }

    /// [`Renderer::submit`] with the per-character compact lists: IK overrides (as
    /// [`Renderer::submit_with_ik`]) and active morph targets, `morphs[c]` for character c, an
    /// instance's `morph_count` entries from its `InstanceGpu::morph_first`
    /// ([`crate::passes::morph::MorphTables::push_active`] builds them). Without a list, every
    /// instance must have `morph_count` 0.
    pub fn submit_with(
        &mut self,
        frame: &FrameGpu,
        instances: &[&[InstanceGpu]],
        lists: FrameLists,
        draw: bool,
    ) -> Result<Option<FrameTimes>> {
        let FrameLists { ik, morphs } = lists;
        assert_eq!(instances.len(), self.characters.len(), "one instance list per character");
        let k = self.next;
        let done = self.wait_slot(k)?;
        // The IK lists are compact (only corrected instances, addressed by Instance.ik), so
        // only they are written; instances without IK carry NO_IK and read nothing. One list
        // per character, which every chunk of it reads.
        if let Some(lists) = ik {
            for (c, list) in lists.iter().enumerate() {
                let cap = self.characters[c].plan.ik_capacity as usize;
                if list.len() > cap {
                    return Err(GpuError::Limit(format!(
                        "{} IK entries for one character, more than its IK list holds ({cap}: the instance count, within maxStorageBufferRange)",
                        list.len()
                    )));
                }
                self.slots[k].ik[c].write(0, bytemuck::cast_slice(list));
            }
        }
        if let Some(lists) = morphs {
            for (c, list) in lists.iter().enumerate() {
                let cap = self.characters[c].plan.morph_capacity as usize;
                if list.len() > cap {
                    return Err(GpuError::Limit(format!(
                        "{} active morph targets for one character, more than its list holds ({cap}: instances x targets, at most {})",
                        list.len(),
                        chunks::MORPH_ACTIVE_CAP
                    )));
                }
                let targets = self.characters[c].gpu.morph_targets;
                if let Some(a) = list.iter().find(|a| a.target_index >= targets) {
                    return Err(GpuError::Limit(format!(
                        "active morph target {} of a character with {targets} targets",
                        a.target_index
                    )));
                }
                self.slots[k].morphs[c].write(0, bytemuck::cast_slice(list));
            }
        }
        for c in 0..self.characters.len() {
            self.slots[k].ik_on[c] = ik.is_some_and(|m| m.get(c).is_some_and(|l| !l.is_empty()));
            self.slots[k].morphing[c] = morphs.is_some_and(|m| m.get(c).is_some_and(|l| !l.is_empty()));
        }
        for (c, inst) in instances.iter().enumerate() {
            let n = morphs.map_or(0, |m| m.get(c).map_or(0, |l| l.len()));
            if let Some(i) = inst.iter().position(|i| i.morph_count > 0 && (i.morph_first + i.morph_count) as usize > n)
            {
                return Err(GpuError::Limit(format!(
                    "instance {i} reads morph entries {}..{} of a list of {n}",
                    inst[i].morph_first,
                    inst[i].morph_first + inst[i].morph_count
                )));
            }
        }
        // A prepared frame (Renderer::prepare) has its candidate lists, and their time counted.
        let prepared = self.prepared_for.take().is_some_and(|vp| {
            assert!(vp == frame.view_proj, "submit_with after prepare must get the frame prepare got");
            true
        });
        if !prepared {
            self.host_ms = 0.0;
        }
        for (c, inst) in instances.iter().enumerate() {
            let (plan, first_batch) = (&self.characters[c].plan, self.characters[c].first_batch);
            assert!(inst.len() <= plan.instances as usize, "more instances than the renderer was built for");
            for j in 0..plan.chunks() as usize {
                let b = first_batch + j;
                let part = self.batch_part(b, inst);
                let f = self.chunk_constants(b, frame, part.len() as u32);
                self.write_batch_instances(k, b, &f, part, prepared);
                let s = &mut self.slots[k];
                s.counts[b] = part.len() as u32;
                s.additive[b] = part.iter().any(|i| i.layer_count > i.normal_layers);
                s.frames[b].write(0, bytemuck::bytes_of(&f));
            }
        }
        self.last_host_ms = self.host_ms;
        self.record_and_submit(k, draw)?;
        if draw {
            self.last_drawn = Some(k);
        }
        self.next = (k + 1) % FRAMES_IN_FLIGHT;
        self.frame_index = self.frame_index.wrapping_add(1);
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
        if !s.sync.pending() {
            return Ok(None);
        }
        s.sync.wait()?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&s.stats.mapped()[..self.batches.len() * COUNTERS * 4]);
        // Per character: its chunks' counters added up (every counter is a count).
        let mut counters = vec![[0u32; COUNTERS]; self.characters.len()];
        for (b, c) in words.chunks_exact(COUNTERS).enumerate() {
            let sum = &mut counters[self.batches[b].character];
            for (x, y) in sum.iter_mut().zip(c) {
                *x += y;
            }
        }
        Ok(Some(FrameTimes { pass_ms: s.timestamps.intervals_ms()?, counters }))
    }
}
