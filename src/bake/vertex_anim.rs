//! Baking explicit (vertex-keyframe) animation through the skeletal CPU oracle, its file
//! format, and its cache. The data and the playback rule are [`crate::anim::explicit`].
//!
//! # File format (`.hva`, little-endian)
//!
//! ```text
//! magic      8 bytes  "HORDEVA\0"
//! version    u32      1
//! quantize   u32      16 or 32
//! fps        f32
//! skinning   u32      0 LBS, 1 DQS (what the samples were skinned with)
//! model key  u64      fingerprint of the model the bake belongs to (see `fingerprint`)
//! lods       u32 x 4  vertices per LOD level
//! clips      u32      entries, the rest-pose entry last
//! per entry: name_len u32, name (UTF-8, zero-padded to 4 bytes), clip i32 (-1: rest),
//!            duration f32, intervals u32, bmin f32 x 3, step f32 x 3, lod_offset u32 x 4
//! words      u32      number of record words, then the records (u32 each)
//! checksum   u64      FNV-1a 64 of every byte before it
//! ```
//!
//! Records (see `anim::explicit`): per entry, per LOD, per sample, per vertex, 4 words (Q16)
//! or 5 (Q32), at `lod_offset[lod] + (sample * lod_vertices + vertex) * words`.

use super::container::{header, open, put_name, put_u32, seal};
use super::{cache_dir, fnv1a, BakeError};
use crate::anim::explicit::{encode, BakedClip, Quantize, VertexAnim, BAKED_LODS};
use crate::anim::{self, Layer};
use crate::asset::{Model, Transform};
use crate::passes::character::{build_lods, LodMeshes};
use crate::passes::dqs::Skinning;
use glam::{Mat4, Vec3};
use std::path::Path;

const MAGIC: &[u8; 8] = b"HORDEVA\0";
pub const FORMAT_VERSION: u32 = 1;
/// Sample rates a bake accepts.
pub const FPS_RANGE: std::ops::RangeInclusive<f32> = 1.0..=240.0;

/// What to bake.
#[derive(Clone, Debug, PartialEq)]
pub struct VaOptions {
    /// Samples per second (1 to 240).
    pub fps: f32,
    pub quantize: Quantize,
    /// Clips by name or `#index`; empty: every clip.
    pub clips: Vec<String>,
    /// How the samples are skinned (so that a DQS crowd's far field matches its near field).
    pub skinning: Skinning,
}

impl Default for VaOptions {
    fn default() -> Self {
        VaOptions { fps: 30.0, quantize: Quantize::Q16, clips: Vec::new(), skinning: Skinning::Lbs }
    }
}

/// A stable fingerprint of everything a bake depends on: the model's skeleton, skins, clips,
/// meshes and authored LODs, the LOD layout the renderer builds, the options and the format.
pub fn fingerprint(model: &Model, lods: &LodMeshes, o: &VaOptions) -> u64 {
    let mut b: Vec<u8> = Vec::new();
    let mut f = |x: f32| b.extend_from_slice(&x.to_bits().to_le_bytes());
    super::hash_skeleton(&model.skeleton, &mut f);
    for c in &model.clips {
        f(c.duration);
        for ch in &c.channels {
            f(ch.node as f32);
            f(ch.path as u32 as f32);
            f(ch.interpolation as u32 as f32);
            ch.times.iter().copied().for_each(&mut f);
            ch.values.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        }
    }
    let prims = model.primitives.iter().chain(model.lods.iter().flatten());
    for p in prims {
        p.positions.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.normals.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.tangents.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.weights.iter().flatten().copied().for_each(&mut f);
        p.joints.iter().flatten().for_each(|&j| f(j as f32));
    }
    for (l, s) in lods.sources.iter().enumerate() {
        f(l as f32);
        s.iter().for_each(|v| {
            f(v.prim as f32);
            f(v.vertex as f32);
            f(v.authored_level as f32);
        });
    }
    f(o.fps);
    f(o.quantize.bits() as f32);
    f(o.skinning as u32 as f32);
    o.clips.iter().for_each(|c| b.extend_from_slice(c.as_bytes()));
    b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    fnv1a(&b)
}

/// The clips to bake: every clip, or the named ones (names or `#index`).
fn clip_list(model: &Model, names: &[String]) -> Result<Vec<u32>, BakeError> {
    if names.is_empty() {
        return Ok((0..model.clips.len() as u32).collect());
    }
    super::named_clips(model, names)
}

/// Bake `model`'s clips (and its rest pose) at every LOD level the renderer builds.
/// `progress(done, total)` is called after each sample.
pub fn bake(model: &Model, o: &VaOptions, progress: &mut dyn FnMut(usize, usize)) -> Result<VertexAnim, BakeError> {
    if !FPS_RANGE.contains(&o.fps) {
        return Err(BakeError::Mesh(format!("--fps {}: must be 1 to 240", o.fps)));
    }
    let lods = build_lods(model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
    bake_with(model, &lods, o, progress)
}

fn intervals(duration: f32, fps: f32) -> u32 {
    ((duration * fps).round() as u32).max(1)
}

pub(crate) fn bake_with(
    model: &Model,
    lods: &LodMeshes,
    o: &VaOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<VertexAnim, BakeError> {
    let clips = clip_list(model, &o.clips)?;
    let mut entries: Vec<(Option<u32>, f32)> =
        clips.iter().map(|&c| (Some(c), model.clips[c as usize].duration)).collect();
    entries.push((None, 0.0));
    let total: usize = entries.iter().map(|e| intervals(e.1, o.fps) as usize + 1).sum();
    let lod_vertices: [u32; BAKED_LODS] = std::array::from_fn(|l| lods.sources[l].len() as u32);
    let skel = &model.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    let mut mats = vec![Mat4::IDENTITY; skel.nodes.len()];
    let mut pal = vec![Mat4::IDENTITY; skel.palette.len()];
    let mut dq = Vec::new();
    let mut skinned = anim::SkinnedVertices::default();
    let mut data = Vec::new();
    let mut out_clips = Vec::new();
    let mut done = 0;
    for (clip, duration) in entries {
        let n = intervals(duration, o.fps);
        // Samples first in f32 (every LOD), then the box, then the records.
        let mut samples: Vec<Vec<(Vec3, Vec3, Vec3)>> = Vec::with_capacity(n as usize + 1);
        for k in 0..=n {
            let t = duration * k as f32 / n as f32;
            let layers: Vec<Layer> = clip.map(|c| Layer::new(c, t, 1.0)).into_iter().collect();
            anim::sample_blended(skel, &model.clips, &layers, &mut local);
            anim::local_to_model(skel, &local, &mut mats);
            anim::model_to_palette(skel, &mats, Mat4::IDENTITY, &mut pal);
            if o.skinning == Skinning::Dqs {
                anim::dqs::palette_to_dq(&pal, &mut dq);
            }
            // Skin LOD0's primitives and every authored LOD's once per sample.
            let skin = |p: &crate::asset::Primitive, out: &mut anim::SkinnedVertices| match o.skinning {
                Skinning::Lbs => anim::skin_primitive(p, &pal, out),
                Skinning::Dqs => anim::dqs::skin_primitive_dqs(p, &pal, &dq, out),
            };
            let mut per_level: Vec<Vec<anim::SkinnedVertices>> = Vec::new();
            per_level.push(
                model
                    .primitives
                    .iter()
                    .map(|p| {
                        skin(p, &mut skinned);
                        skinned.clone()
                    })
                    .collect(),
            );
            for lv in &model.lods {
                per_level.push(
                    lv.iter()
                        .map(|p| {
                            skin(p, &mut skinned);
                            skinned.clone()
                        })
                        .collect(),
                );
            }
            let mut s = Vec::new();
            for src in &lods.sources {
                for v in src {
                    let sv = &per_level[v.authored_level as usize][v.prim as usize];
                    let i = v.vertex as usize;
                    s.push((sv.positions[i], sv.normals[i], sv.tangents[i].truncate()));
                }
            }
            samples.push(s);
            done += 1;
            progress(done, total);
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for s in &samples {
            for (p, _, _) in s {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        if samples.iter().all(|s| s.is_empty()) {
            (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
        }
        let step = (hi - lo) / 65535.0;
        let mut lod_offset = [0u32; BAKED_LODS];
        let mut first = 0usize;
        for l in 0..BAKED_LODS {
            lod_offset[l] = u32::try_from(data.len()).map_err(|_| too_big(model))?;
            let count = lod_vertices[l] as usize;
            for s in &samples {
                for &(p, nn, tt) in &s[first..first + count] {
                    encode(o.quantize, p, nn, tt, lo, step, &mut data);
                }
            }
            first += count;
        }
        let name = clip.map_or("rest".to_string(), |c| model.clips[c as usize].label(c as usize));
        out_clips.push(BakedClip { name, clip, duration, frames: n, bmin: lo, step, lod_offset });
    }
    u32::try_from(data.len()).map_err(|_| too_big(model))?;
    Ok(VertexAnim { fps: o.fps, quantize: o.quantize, lod_vertices, clips: out_clips, data })
}

fn too_big(model: &Model) -> BakeError {
    BakeError::Mesh(format!(
        "{}: the vertex animation needs more than 16 GiB of records; bake fewer clips or a lower --fps",
        model.source
    ))
}

/// The file bytes of a bake (see the module's format).
pub fn to_bytes(va: &VertexAnim, key: u64, skinning: Skinning) -> Vec<u8> {
    let mut b = header(MAGIC, FORMAT_VERSION, va.data.len() * 4 + 256);
    let u = put_u32;
    u(&mut b, va.quantize.bits());
    u(&mut b, va.fps.to_bits());
    u(&mut b, skinning as u32);
    b.extend_from_slice(&key.to_le_bytes());
    va.lod_vertices.iter().for_each(|&v| u(&mut b, v));
    u(&mut b, va.clips.len() as u32);
    for c in &va.clips {
        put_name(&mut b, &c.name);
        u(&mut b, c.clip.map_or(u32::MAX, |c| c));
        u(&mut b, c.duration.to_bits());
        u(&mut b, c.frames);
        c.bmin.to_array().into_iter().chain(c.step.to_array()).for_each(|x| u(&mut b, x.to_bits()));
        c.lod_offset.iter().for_each(|&o| u(&mut b, o));
    }
    u(&mut b, va.data.len() as u32);
    for &w in &va.data {
        u(&mut b, w);
    }
    seal(b)
}

/// Read a bake, checking every field: `path` names the file in errors. Returns the bake,
/// the model key and the skinning it was made with.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<(VertexAnim, u64, Skinning), BakeError> {
    let bad = |m: String| BakeError::file(path, m);
    let mut r = open(bytes, path, MAGIC, "vertex-animation file", FORMAT_VERSION)?;
    let qb = r.u32()?;
    let quantize = Quantize::from_bits(qb).ok_or_else(|| bad(format!("quantize {qb}: must be 16 or 32")))?;
    let fps = r.f32()?;
    if !FPS_RANGE.contains(&fps) {
        return Err(bad(format!("fps {fps}: must be 1 to 240")));
    }
    let skinning = match r.u32()? {
        0 => Skinning::Lbs,
        1 => Skinning::Dqs,
        s => return Err(bad(format!("skinning {s}: must be 0 (LBS) or 1 (DQS)"))),
    };
    let key = r.u64()?;
    let mut lod_vertices = [0u32; BAKED_LODS];
    for v in &mut lod_vertices {
        *v = r.u32()?;
    }
    let n_clips = r.u32()? as usize;
    if n_clips == 0 || n_clips > 65536 {
        return Err(bad(format!("{n_clips} entries (needs the rest pose and at most 65,535 clips)")));
    }
    let mut heads = Vec::new();
    for e in 0..n_clips {
        let name = r.name(&format!("entry {e}"))?;
        let clip = match r.u32()? {
            u32::MAX => None,
            c => Some(c),
        };
        let duration = r.f32()?;
        let frames = r.u32()?;
        let mut f = [0f32; 6];
        for x in &mut f {
            *x = r.f32()?;
        }
        let mut lod_offset = [0u32; BAKED_LODS];
        for o in &mut lod_offset {
            *o = r.u32()?;
        }
        if !duration.is_finite() || duration < 0.0 || frames == 0 || f.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("entry {e} '{name}': bad duration {duration}, intervals {frames} or box")));
        }
        heads.push(BakedClip {
            name,
            clip,
            duration,
            frames,
            bmin: Vec3::new(f[0], f[1], f[2]),
            step: Vec3::new(f[3], f[4], f[5]),
            lod_offset,
        });
    }
    if heads.last().is_some_and(|c| c.clip.is_some()) {
        return Err(bad("the last entry must be the rest pose".into()));
    }
    let words = r.u32()? as usize;
    let rest = r.left();
    if rest != words * 4 {
        return Err(bad(format!("{words} record words declared, {rest} bytes present")));
    }
    let data: Vec<u32> = r.rest().chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect();
    let w = quantize.words() as u64;
    for (e, c) in heads.iter().enumerate() {
        for (l, &count) in lod_vertices.iter().enumerate() {
            let end = c.lod_offset[l] as u64 + (c.frames as u64 + 1) * count as u64 * w;
            if end > data.len() as u64 {
                return Err(bad(format!("entry {e} '{}' LOD{l}: records past the end of the data", c.name)));
            }
        }
    }
    Ok((VertexAnim { fps, quantize, lod_vertices, clips: heads, data }, key, skinning))
}

/// Check a bake against the model it is for (the LOD layout must match the renderer's).
pub fn check_matches(
    va: &VertexAnim,
    key: u64,
    model: &Model,
    lods: &LodMeshes,
    o: &VaOptions,
    path: &Path,
) -> Result<(), BakeError> {
    let want = fingerprint(model, lods, o);
    if key != want {
        return Err(BakeError::file(
            path,
            format!(
                "baked for another model or other options (key {key:016x}, {} needs {want:016x}); bake it again",
                model.source
            ),
        ));
    }
    for l in 0..BAKED_LODS {
        if va.lod_vertices[l] as usize != lods.sources[l].len() {
            return Err(BakeError::file(
                path,
                format!("LOD{l} has {} vertices, the model {}", va.lod_vertices[l], lods.sources[l].len()),
            ));
        }
    }
    Ok(())
}

/// The model's bake for `o` from the cache folder, else baked (with a progress line on
/// stderr for long bakes) and stored atomically.
pub fn cached(model: &Model, o: &VaOptions) -> Result<VertexAnim, BakeError> {
    if !FPS_RANGE.contains(&o.fps) {
        return Err(BakeError::Mesh(format!("fps {}: must be 1 to 240", o.fps)));
    }
    let lods = build_lods(model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
    let key = fingerprint(model, &lods, o);
    let dir = cache_dir();
    let path = dir.join(format!("vertex-anim-{key:016x}.hva"));
    if let Ok(bytes) = std::fs::read(&path) {
        match from_bytes(&bytes, &path) {
            Ok((va, k, _)) if k == key => return Ok(va),
            Ok(_) => log::warn!("{}: cache entry for another key, baking again", path.display()),
            Err(e) => log::warn!("{e}; baking again"),
        }
    }
    let t0 = std::time::Instant::now();
    let va = bake_with(model, &lods, o, &mut |_, _| {})?;
    log::info!("baked the vertex animation of {} in {:.2} s", model.source, t0.elapsed().as_secs_f64());
    let write = std::fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|_| crate::fsio::write_atomic(&path, &to_bytes(&va, key, o.skinning)).map_err(|e| e.to_string()));
    if let Err(e) = write {
        log::warn!("cannot cache the vertex animation: {e}");
    }
    Ok(va)
}
