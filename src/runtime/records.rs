//! The instance records the renderer reads, per crowd and frame. [`SceneRun::update`] builds
//! every record whole. [`SceneRun::advance`], what a frame bound for a renderer uses, writes
//! every agent's world matrix (and clears its IK and morph fields) and leaves the rest of the
//! record from an earlier frame; [`SceneRun::prepare_read`] then runs the renderer's
//! pre-test (`Renderer::prepare`, with each chunk's constants; the submit uses its lists), and
//! [`SceneRun::complete`] completes the records of the instances it will test, the only ones
//! the GPU reads ([`SceneRun::submit`] does both).

use super::{tint, SceneRun};
use crate::crowd::agents::{Crowd, PARALLEL_MIN};
use crate::passes::types::{FrameGpu, InstanceGpu, NO_IK};
use rayon::prelude::*;

/// Agent `i`'s whole record in crowd `ci`.
fn record(c: &Crowd, ci: usize, i: usize) -> InstanceGpu {
    let a = &c.agents()[i];
    InstanceGpu {
        props: a.props,
        regions: a.regions,
        ..InstanceGpu::with_layers(c.world(i), &c.layers(i), tint(i as u32 + ci as u32 * 7919))
    }
}

impl SceneRun {
    /// Every agent's whole record, and this frame's morph lists.
    pub(super) fn write_instances(&mut self) {
        for (ci, c) in self.crowds.iter().enumerate() {
            let out = &mut self.instances[ci];
            out.clear();
            if c.len() >= PARALLEL_MIN {
                out.par_extend((0..c.len()).into_par_iter().map(|i| record(c, ci, i)));
            } else {
                out.extend((0..c.len()).map(|i| record(c, ci, i)));
            }
            self.partial[ci] = false;
        }
        self.write_morphs();
    }

    /// Every agent's world matrix, with its IK and morph fields cleared (solve_ik and the morph
    /// lists fill them), the rest of each record left as it was; a crowd whose record count
    /// does not match its agents is written whole. Then this frame's morph lists.
    pub(super) fn write_worlds(&mut self) {
        for (ci, c) in self.crowds.iter().enumerate() {
            let out = &mut self.instances[ci];
            if out.len() != c.len() {
                out.clear();
                out.extend((0..c.len()).map(|i| record(c, ci, i)));
                self.partial[ci] = false;
                continue;
            }
            let one = |(i, g): (usize, &mut InstanceGpu)| {
                g.world = c.world(i).to_cols_array_2d();
                g.ik = NO_IK;
                (g.morph_first, g.morph_count) = (0, 0);
            };
            if c.len() >= PARALLEL_MIN {
                out.par_iter_mut().enumerate().for_each(one);
            } else {
                out.iter_mut().enumerate().for_each(one);
            }
            self.partial[ci] = true;
        }
        self.write_morphs();
    }

    /// Complete the records of agents `ids` of crowd `ci`: everything but the world matrix,
    /// IK and morph fields, which are this frame's already.
    fn complete_ids(&mut self, ci: usize, ids: &[u32]) {
        let (c, out) = (&self.crowds[ci], &mut self.instances[ci]);
        for &i in ids {
            let g = &mut out[i as usize];
            let (world, ik, morph) = (g.world, g.ik, (g.morph_first, g.morph_count));
            *g = record(c, ci, i as usize);
            (g.world, g.ik) = (world, ik);
            (g.morph_first, g.morph_count) = morph;
        }
    }

    /// Complete every partial record (for readers of all of them: the CPU path).
    pub(super) fn complete_all(&mut self) {
        for ci in 0..self.crowds.len() {
            if self.partial[ci] {
                let ids: Vec<u32> = (0..self.instances[ci].len() as u32).collect();
                self.complete_ids(ci, &ids);
                self.partial[ci] = false;
            }
        }
    }

    /// Run `r`'s pre-test for a frame submitted with `consts` ([`crate::frame::Renderer::prepare`];
    /// its host time counts as the renderer's upload time): per crowd, the instances the cull
    /// pass will test, the only ones whose records the GPU reads ([`SceneRun::complete`]) and
    /// whose IK can show ([`SceneRun::solve_ik_among`]). The next submit to `r` must be this
    /// frame's, with `consts`.
    pub fn prepare_read(&self, r: &mut crate::frame::Renderer, consts: &FrameGpu) -> Vec<Vec<u32>> {
        r.prepare(consts, &self.instance_slices())
    }

    /// Complete the partial records of `read`'s instances ([`SceneRun::prepare_read`]'s lists).
    /// Returns the milliseconds it took.
    pub fn complete(&mut self, read: &[Vec<u32>]) -> f64 {
        let t0 = std::time::Instant::now();
        for (ci, ids) in read.iter().enumerate() {
            if self.partial[ci] {
                self.complete_ids(ci, ids);
            }
        }
        t0.elapsed().as_secs_f64() * 1e3
    }

    /// [`SceneRun::prepare_read`], then [`SceneRun::complete`]: what [`SceneRun::submit`] does
    /// before [`SceneRun::submit_completed`].
    pub fn complete_read(&mut self, r: &mut crate::frame::Renderer, consts: &FrameGpu) -> f64 {
        let read = self.prepare_read(r, consts);
        self.complete(&read)
    }
}
