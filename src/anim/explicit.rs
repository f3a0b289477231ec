//! Explicit (vertex-keyframe) animation: every vertex of every LOD stored at every baked frame,
//! the way Quake 1/2 models and today's vertex-animation textures move, and its playback.
//! Mirrors shaders/explicit.wgsl. The bake (through the skeletal oracle) is in
//! `crate::bake::vertex_anim`; this module holds the data and the playback rule.
//!
//! **Frames.** A clip of duration `d` baked at `fps` keeps `N = max(1, round(d * fps))`
//! intervals: `N + 1` samples at `t_k = k d / N`, so the last sample is the clip's end and
//! a looping clip's time in `[0, d]` always has two neighbours. Playback at time `t`:
//! `u = t / d * N`, `k = min(floor(u), N - 1)`, `a = u - k`; positions are lerped between
//! samples `k` and `k + 1`, normals and tangents nlerped.
//!
//! **Layers.** An explicit instance plays at most two clips: the two unmasked normal layers
//! with the largest weights (earlier layer on ties) whose clips are baked (masked and additive
//! layers need a skeleton, which explicit instances do not run); the results are lerped by their
//! normalised weights (positions) and nlerped (normals). Without such a layer it shows the
//! rest pose (a one-interval "rest" entry baked with the clips).
//!
//! **Records.** Per vertex per sample, [`Quantize::Q16`]: `x | y << 16`, `z`, octahedral
//! normal, octahedral tangent (4 words, positions as unorm16 of the clip's bounding box:
//! error at most half a step, `|extent| / 65535 / 2`); [`Quantize::Q32`]: `x`, `y`, `z` as f32
//! bits, normal, tangent (5 words).

use super::oct::{oct_decode, oct_encode};
use super::Layer;
use glam::{Mat3, Mat4, Vec3, Vec4};

/// Word layout of a baked vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quantize {
    /// Positions as unorm16 of the clip's bounding box (16 bytes a vertex).
    #[default]
    Q16,
    /// Positions as f32 (20 bytes a vertex).
    Q32,
}

impl Quantize {
    pub fn bits(self) -> u32 {
        match self {
            Quantize::Q16 => 16,
            Quantize::Q32 => 32,
        }
    }
    pub fn from_bits(b: u32) -> Option<Quantize> {
        match b {
            16 => Some(Quantize::Q16),
            32 => Some(Quantize::Q32),
            _ => None,
        }
    }
    /// 32-bit words per vertex record.
    pub fn words(self) -> usize {
        match self {
            Quantize::Q16 => 4,
            Quantize::Q32 => 5,
        }
    }
}

/// Number of LOD levels a bake covers (passes::character::LOD_LEVELS).
pub const BAKED_LODS: usize = 4;

/// One baked clip (or the rest pose).
#[derive(Clone, Debug, PartialEq)]
pub struct BakedClip {
    pub name: String,
    /// The model's clip index; `None` for the rest-pose entry.
    pub clip: Option<u32>,
    pub duration: f32,
    /// Intervals N (N + 1 samples).
    pub frames: u32,
    /// Q16: the bounding box's minimum corner and the step per unorm16 unit (extent / 65535).
    pub bmin: Vec3,
    pub step: Vec3,
    /// Word offset in [`VertexAnim::data`] of sample 0 of each LOD (samples follow each other).
    pub lod_offset: [u32; BAKED_LODS],
}

/// A character's baked vertex animation, every LOD.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexAnim {
    pub fps: f32,
    pub quantize: Quantize,
    /// Vertices of each LOD (as the renderer lays them out).
    pub lod_vertices: [u32; BAKED_LODS],
    /// Baked clips, then the rest-pose entry (always last).
    pub clips: Vec<BakedClip>,
    pub data: Vec<u32>,
}

/// One decoded vertex of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakedVertex {
    pub position: Vec3,
    pub normal: Vec3,
    pub tangent: Vec3,
}

impl VertexAnim {
    /// Device bytes of the records.
    pub fn bytes(&self) -> u64 {
        self.data.len() as u64 * 4
    }

    /// The entry playing model clip `clip`, if it was baked.
    pub fn slot_of(&self, clip: u32) -> Option<usize> {
        self.clips.iter().position(|c| c.clip == Some(clip))
    }

    /// The rest-pose entry.
    pub fn rest_slot(&self) -> usize {
        self.clips.len() - 1
    }

    /// Vertex `v` of LOD `lod` at sample `k` of entry `slot`.
    pub fn vertex(&self, slot: usize, lod: usize, k: u32, v: u32) -> BakedVertex {
        let c = &self.clips[slot];
        let w = self.quantize.words();
        let at = c.lod_offset[lod] as usize + (k as usize * self.lod_vertices[lod] as usize + v as usize) * w;
        let r = &self.data[at..at + w];
        let position = match self.quantize {
            Quantize::Q16 => {
                let q = Vec3::new((r[0] & 0xffff) as f32, (r[0] >> 16) as f32, (r[1] & 0xffff) as f32);
                c.bmin + q * c.step
            }
            Quantize::Q32 => Vec3::new(f32::from_bits(r[0]), f32::from_bits(r[1]), f32::from_bits(r[2])),
        };
        let o = w - 2;
        BakedVertex { position, normal: oct_decode(r[o]), tangent: oct_decode(r[o + 1]) }
    }

    /// Where time `t` falls: (sample k, fraction a towards k + 1). See the module notes.
    pub fn frame_at(&self, slot: usize, t: f32) -> (u32, f32) {
        let c = &self.clips[slot];
        let n = c.frames.max(1);
        let u = if c.duration > 0.0 { (t / c.duration).clamp(0.0, 1.0) * n as f32 } else { 0.0 };
        let k = (u.floor() as u32).min(n - 1);
        (k, u - k as f32)
    }

    /// Entry `slot` at time `t`, LOD `lod`, vertex `v`: the lerp of the two samples around it.
    pub fn play_vertex(&self, slot: usize, lod: usize, t: f32, v: u32) -> BakedVertex {
        let (k, a) = self.frame_at(slot, t);
        let (p, q) = (self.vertex(slot, lod, k, v), self.vertex(slot, lod, k + 1, v));
        BakedVertex {
            position: p.position + (q.position - p.position) * a,
            normal: p.normal * (1.0 - a) + q.normal * a,
            tangent: p.tangent * (1.0 - a) + q.tangent * a,
        }
    }
}

/// The (entry, time, weight) pairs an explicit instance plays (see the module notes), weights
/// normalised.
pub fn explicit_layers(va: &VertexAnim, layers: &[Layer]) -> [(usize, f32, f32); 2] {
    let mut best: [Option<(usize, f32, f32)>; 2] = [None, None];
    for l in layers {
        if l.weight <= 0.0 || l.additive.is_some() || l.mask.is_some() {
            continue;
        }
        let Some(slot) = va.slot_of(l.clip) else { continue };
        let e = Some((slot, l.time, l.weight));
        if best[0].is_none_or(|b| l.weight > b.2) {
            best[1] = best[0];
            best[0] = e;
        } else if best[1].is_none_or(|b| l.weight > b.2) {
            best[1] = e;
        }
    }
    match best {
        [Some(a), Some(b)] => {
            let s = a.2 + b.2;
            [(a.0, a.1, a.2 / s), (b.0, b.1, b.2 / s)]
        }
        [Some(a), None] => [(a.0, a.1, 1.0), (a.0, a.1, 0.0)],
        _ => [(va.rest_slot(), 0.0, 1.0), (va.rest_slot(), 0.0, 0.0)],
    }
}

/// Explicit playback of one instance at LOD `lod` into world space (the oracle of the
/// explicit pass): positions, unit normals, unit tangents (w = 0: the handedness stays in the
/// character's static attributes).
pub fn play(va: &VertexAnim, layers: &[Layer], lod: usize, world: Mat4, out: &mut super::SkinnedVertices) {
    let n = va.lod_vertices[lod] as usize;
    out.positions.resize(n, Vec3::ZERO);
    out.normals.resize(n, Vec3::ZERO);
    out.tangents.resize(n, Vec4::ZERO);
    let [(sa, ta, wa), (sb, tb, wb)] = explicit_layers(va, layers);
    let m3 = Mat3::from_mat4(world);
    for v in 0..n {
        let a = va.play_vertex(sa, lod, ta, v as u32);
        let (mut p, mut nn, mut tt) = (a.position * wa, a.normal * wa, a.tangent * wa);
        if wb > 0.0 {
            let b = va.play_vertex(sb, lod, tb, v as u32);
            p += b.position * wb;
            nn += b.normal * wb;
            tt += b.tangent * wb;
        }
        out.positions[v] = world.transform_point3(p);
        out.normals[v] = (m3 * nn).normalize_or_zero();
        out.tangents[v] = (m3 * tt).normalize_or_zero().extend(0.0);
    }
}

/// Encode one vertex record (see the module notes); `bmin` and `step` are the clip's Q16 box.
pub fn encode(q: Quantize, p: Vec3, n: Vec3, t: Vec3, bmin: Vec3, step: Vec3, out: &mut Vec<u32>) {
    match q {
        Quantize::Q16 => {
            let u =
                |x: f32, lo: f32, s: f32| if s > 0.0 { ((x - lo) / s).round().clamp(0.0, 65535.0) as u32 } else { 0 };
            out.push(u(p.x, bmin.x, step.x) | u(p.y, bmin.y, step.y) << 16);
            out.push(u(p.z, bmin.z, step.z));
        }
        Quantize::Q32 => out.extend_from_slice(&[p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]),
    }
    out.push(oct_encode(n));
    out.push(oct_encode(t));
}
