//! The CPU path beside the GPU: the oracle (blend sampling, FK, palette, LBS) run over the
//! same instances as the GPU frame, multithreaded with rayon, each stage timed on its own.
//! It is the honest answer to "why not do it on the CPU?": the bench reports it even where
//! the CPU wins.

use crate::anim::{self, Layer, MAX_LAYERS};
use crate::asset::{Model, Transform};
use crate::passes::types::{oct_encode, SkinnedVertexGpu};
use glam::{Mat3, Mat4};
use rayon::prelude::*;
use std::time::Instant;

/// Stage names, in the order the GPU passes of the same work are named.
pub const CPU_STAGES: [&str; 3] = ["sample", "fk", "skin"];

/// One instance's inputs, exactly what the GPU frame gets.
#[derive(Clone, Copy, Debug)]
pub struct CpuInstance {
    pub world: Mat4,
    pub layers: [Layer; MAX_LAYERS],
}

/// Scratch owned by the caller, allocated once for `capacity` instances of one model.
/// The skinned output has the GPU's 20-byte layout, so both write the same bytes per vertex.
pub struct CpuCrowd {
    nodes: usize,
    palette: usize,
    vertices: usize,
    locals: Vec<Transform>,
    models: Vec<Mat4>,
    palettes: Vec<Mat4>,
    skinned: Vec<SkinnedVertexGpu>,
}

impl CpuCrowd {
    pub fn new(model: &Model, capacity: usize) -> CpuCrowd {
        let (nodes, palette, vertices) =
            (model.skeleton.nodes.len(), model.skeleton.palette.len(), model.vertex_count());
        CpuCrowd {
            nodes,
            palette,
            vertices,
            locals: vec![Transform::IDENTITY; capacity * nodes],
            models: vec![Mat4::IDENTITY; capacity * nodes],
            palettes: vec![Mat4::IDENTITY; capacity * palette],
            skinned: vec![bytemuck::Zeroable::zeroed(); capacity * vertices],
        }
    }

    /// Run the three stages over `inst`; returns milliseconds per stage ([`CPU_STAGES`]).
    pub fn run(&mut self, model: &Model, inst: &[CpuInstance]) -> [f64; 3] {
        let n = inst.len();
        let skel = &model.skeleton;
        let (nodes, pal, verts) = (self.nodes, self.palette, self.vertices);
        let t0 = Instant::now();
        self.locals[..n * nodes].par_chunks_mut(nodes).zip(inst).for_each(|(out, i)| {
            anim::sample_model(model, &i.layers, out);
        });
        let t1 = Instant::now();
        let locals = &self.locals;
        self.models[..n * nodes]
            .par_chunks_mut(nodes)
            .zip(self.palettes[..n * pal].par_chunks_mut(pal))
            .enumerate()
            .for_each(|(k, (m, p))| {
                anim::local_to_model(skel, &locals[k * nodes..(k + 1) * nodes], m);
                anim::model_to_palette(skel, m, inst[k].world, p);
            });
        let t2 = Instant::now();
        let palettes = &self.palettes;
        self.skinned[..n * verts].par_chunks_mut(verts).enumerate().for_each(|(k, out)| {
            skin_into(model, &palettes[k * pal..(k + 1) * pal], out);
        });
        let t3 = Instant::now();
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        [ms(t0, t1), ms(t1, t2), ms(t2, t3)]
    }

    /// Skinned vertices of instance `i` from the last run (for checks).
    pub fn skinned(&self, i: usize) -> &[SkinnedVertexGpu] {
        &self.skinned[i * self.vertices..(i + 1) * self.vertices]
    }
}

/// LBS of every primitive of one instance, written in the GPU's packed layout (same math as
/// [`anim::skin_primitive`], without its intermediate vectors).
fn skin_into(model: &Model, palette: &[Mat4], out: &mut [SkinnedVertexGpu]) {
    let mut o = 0;
    for p in &model.primitives {
        for v in 0..p.positions.len() {
            let m = anim::skin::blend_matrix(palette, p.joints[v], p.weights[v]);
            let m3 = Mat3::from_mat4(m);
            let pos = m.transform_point3(p.positions[v]);
            let n = (m3 * p.normals[v]).normalize_or_zero();
            let t = (m3 * p.tangents[v].truncate()).normalize_or_zero();
            out[o] =
                SkinnedVertexGpu { px: pos.x, py: pos.y, pz: pos.z, normal: oct_encode(n), tangent: oct_encode(t) };
            o += 1;
        }
    }
}
