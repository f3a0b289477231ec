//! Tangent-space normal (and optional ambient occlusion) baking from a high mesh onto the UV
//! atlas of a low one.
//!
//! Per texel centre covered by a low triangle in UV space (the first triangle in index order
//! owns a texel two triangles share): interpolate the low position, normal, tangent (xyz and
//! w) barycentrically; cast along the low normal through a [`Bvh`] over the high triangles;
//! take the high mesh's interpolated vertex normal at the hit; express it in the low frame the
//! renderer builds in `shaders/draw.wgsl` (`mapped_normal`): `n` = normalised interpolated
//! normal, `t` = interpolated tangent made perpendicular to `n` and normalised,
//! `b = cross(n, t) * w`, stored as `(N·t, N·b, N·n) * 0.5 + 0.5` in RGBA8 (alpha 255). That is
//! the MikkTSpace per-pixel convention with the vertex tangents of
//! [`crate::asset::tangents::generate`] (generated here when the low mesh has none).
//!
//! Rays, with `D` = [`BakeOptions::max_distance`]:
//! * no cage: two half-rays from the low point, outward and inward along the normal, each up
//!   to `D`; the hit nearer to the low surface wins (outward on a tie);
//! * cage offset `c`: one ray from `p + n c` along `-n` up to `c + D`; the first hit wins.
//!
//! Hits on high surfaces whose interpolated normal faces away from the low normal are passed
//! through: within reach, such a surface is the inside of another part (where pieces
//! interpenetrate, as the built-in's limbs and torso do). A texel with no hit (a miss) gets the flat normal (0, 0, 1). Texels no triangle covers
//! stay (0, 0, 1) too, except the ones within [`BakeOptions::padding`] texels of a covered
//! one: each dilation step gives every empty texel with covered 8-neighbours the average of
//! those neighbours (renormalised), so bilinear filtering and mip-mapping at UV seams read
//! plausible values.
//!
//! Texel (x, y) is UV ((x + 0.5) / size, (y + 0.5) / size): row 0 is v = 0, the top of the
//! image, as glTF and Vulkan sample it. UVs outside [0, 1] are not baked (no wrapping).
//!
//! Deterministic: rows run in parallel (rayon) but each texel's value depends only on its
//! coordinates; the AO rays use a hash of (x, y, ray) as their random numbers.

use super::bvh::Bvh;
use super::BakeError;
use crate::asset::{Primitive, Texture};
use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Default [`BakeOptions::max_distance`] as a fraction of the low mesh's bounding-box diagonal.
pub const AUTO_DISTANCE_FRACTION: f32 = 0.01;
/// Default [`BakeOptions::ao_distance`] as a fraction of the low mesh's bounding-box diagonal.
pub const AUTO_AO_DISTANCE_FRACTION: f32 = 0.05;

#[derive(Clone, Debug)]
pub struct BakeOptions {
    /// Width and height of the maps in texels.
    pub size: u32,
    /// How far (model units) rays look from the low surface, both ways along its normal.
    /// `<= 0`: [`AUTO_DISTANCE_FRACTION`] of the low mesh's bounding-box diagonal.
    pub max_distance: f32,
    /// Cast from a cage this far out along the low normal instead (see the module comment).
    pub cage_offset: Option<f32>,
    /// Dilation, in texels, around the covered texels.
    pub padding: u32,
    /// Also bake ambient occlusion.
    pub ao: bool,
    /// Cosine-weighted hemisphere rays per texel for the occlusion.
    pub ao_rays: u32,
    /// Occluders farther than this do not count. `<= 0`: [`AUTO_AO_DISTANCE_FRACTION`] of the
    /// low mesh's bounding-box diagonal.
    pub ao_distance: f32,
    /// Draw a progress bar on stderr (hidden when stderr is not a terminal).
    pub progress: bool,
    /// Optional part ids, one per triangle: `(low, high)`, the high ones over all high
    /// primitives in order. A texel of a low triangle then only takes hits on high triangles
    /// of the same part ("match by mesh"), which keeps interpenetrating parts (a limb inside
    /// the torso) from printing their intersection curves into each other's maps.
    pub parts: Option<(Vec<u32>, Vec<u32>)>,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            size: 2048,
            max_distance: 0.0,
            cage_offset: None,
            padding: 8,
            ao: false,
            ao_rays: 32,
            ao_distance: 0.0,
            progress: false,
            parts: None,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeStats {
    /// Texels covered by a low triangle (each cast its rays).
    pub texels: u64,
    /// Of those, the ones whose rays found the high mesh.
    pub hits: u64,
    pub misses: u64,
    /// Wall-clock time of the bake (BVH build included).
    pub seconds: f64,
}

#[derive(Clone, Debug)]
pub struct BakeOutput {
    /// Tangent-space normals, RGBA8, `n * 0.5 + 0.5`, alpha 255.
    pub normal: Texture,
    /// Ambient occlusion (grey, 255 = unoccluded), when asked for.
    pub ao: Option<Texture>,
    pub stats: BakeStats,
}

/// The high triangles, all primitives in one soup.
struct High {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    indices: Vec<u32>,
}

impl High {
    fn new(prims: &[&Primitive]) -> High {
        let mut h = High { positions: Vec::new(), normals: Vec::new(), indices: Vec::new() };
        for p in prims {
            let base = h.positions.len() as u32;
            h.positions.extend_from_slice(&p.positions);
            if p.normals.len() == p.positions.len() {
                h.normals.extend_from_slice(&p.normals);
            } else {
                h.normals.extend(face_weighted_normals(p));
            }
            h.indices.extend(p.indices.iter().map(|&i| i + base));
        }
        h
    }

    /// Interpolated unit vertex normal at a hit (the geometric normal where that vanishes).
    fn normal(&self, tri: u32, u: f32, v: f32) -> Vec3 {
        let t = &self.indices[tri as usize * 3..tri as usize * 3 + 3];
        let [a, b, c] = [0, 1, 2].map(|k| t[k] as usize);
        let n = self.normals[a] * (1.0 - u - v) + self.normals[b] * u + self.normals[c] * v;
        n.try_normalize().unwrap_or_else(|| {
            let [pa, pb, pc] = [a, b, c].map(|i| self.positions[i]);
            (pb - pa).cross(pc - pa).normalize_or(Vec3::Z)
        })
    }

    /// Geometric unit normal of a triangle, turned to the side of `towards`.
    fn face_normal(&self, tri: u32, towards: Vec3) -> Vec3 {
        let t = &self.indices[tri as usize * 3..tri as usize * 3 + 3];
        let [pa, pb, pc] = [0, 1, 2].map(|k| self.positions[t[k] as usize]);
        let g = (pb - pa).cross(pc - pa).normalize_or(towards);
        if g.dot(towards) < 0.0 {
            -g
        } else {
            g
        }
    }
}

fn face_weighted_normals(p: &Primitive) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; p.positions.len()];
    for t in p.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| t[k] as usize);
        let f = (p.positions[b] - p.positions[a]).cross(p.positions[c] - p.positions[a]);
        for v in [a, b, c] {
            n[v] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Z)).collect()
}

/// One covered texel's result before dilation.
#[derive(Clone, Copy)]
struct Sample {
    x: u32,
    normal: Vec3,
    ao: f32,
}

/// Deterministic per-texel random numbers in [0, 1) (SplitMix64 of the coordinates).
fn rand2(x: u32, y: u32, i: u32) -> (f32, f32) {
    let mut z = ((x as u64) << 40) ^ ((y as u64) << 20) ^ i as u64;
    let mut next = || {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut r = z;
        r = (r ^ (r >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        r = (r ^ (r >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        r ^= r >> 31;
        (r >> 40) as f32 / (1u64 << 24) as f32
    };
    (next(), next())
}

/// Encode a unit vector (components in [-1, 1]) as RGBA8.
pub(crate) fn encode(n: Vec3) -> [u8; 4] {
    let q = |c: f32| ((c * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8;
    [q(n.x), q(n.y), q(n.z), 255]
}

/// Decode an RGBA8 texel the way the shader does (`rgb * 2 - 1`, with 8-bit UNORM).
pub fn decode(px: [u8; 4]) -> Vec3 {
    Vec3::new(px[0] as f32, px[1] as f32, px[2] as f32) / 255.0 * 2.0 - 1.0
}

/// The renderer's tangent frame at a point: `(t, b, n)` from an interpolated (unnormalised)
/// normal and tangent, exactly as `mapped_normal` in `shaders/draw.wgsl` builds it.
pub fn tangent_frame(normal: Vec3, tangent: Vec4) -> (Vec3, Vec3, Vec3) {
    let n = normal.normalize_or(Vec3::Z);
    let t3 = tangent.truncate();
    let t = (t3 - n * n.dot(t3)).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
    let b = n.cross(t) * tangent.w;
    (t, b, n)
}

/// Bake tangent-space normals (and optionally AO) of `high` onto the UV atlas of `low`
/// (see the module comment). `low` needs TEXCOORD_0; its tangents are generated with
/// MikkTSpace when it has none.
pub fn bake_normals(low: &Primitive, high: &[&Primitive], opts: &BakeOptions) -> Result<BakeOutput, BakeError> {
    let start = Instant::now();
    let n = low.positions.len();
    if low.uvs.is_empty() || low.uvs.len() != n {
        return Err(BakeError::Mesh("low mesh has no TEXCOORD_0".into()));
    }
    if low.normals.len() != n {
        return Err(BakeError::Mesh("low mesh has no NORMAL".into()));
    }
    if low.indices.len() < 3 || low.indices.iter().any(|&i| i as usize >= n) {
        return Err(BakeError::Mesh("low mesh has no triangles (or an index out of range)".into()));
    }
    for (k, p) in high.iter().enumerate() {
        let m = p.positions.len();
        if p.indices.iter().any(|&i| i as usize >= m) {
            return Err(BakeError::Mesh(format!("high mesh primitive {k} has an index out of range")));
        }
    }
    if !(1..=16384).contains(&opts.size) {
        return Err(BakeError::Mesh(format!("bake size {} is not between 1 and 16384", opts.size)));
    }
    let with_tangents;
    let low = if low.tangents.len() == n {
        low
    } else {
        let mut p = low.clone();
        crate::asset::tangents::generate(&mut p);
        with_tangents = p;
        &with_tangents
    };
    let high = High::new(high);
    if high.indices.len() < 3 {
        return Err(BakeError::Mesh("high mesh has no triangles".into()));
    }
    if let Some((lp, hp)) = &opts.parts {
        if lp.len() != low.indices.len() / 3 || hp.len() != high.indices.len() / 3 {
            return Err(BakeError::Mesh(format!(
                "part ids: {} low and {} high for {} low and {} high triangles",
                lp.len(),
                hp.len(),
                low.indices.len() / 3,
                high.indices.len() / 3
            )));
        }
    }
    let bvh = Bvh::build(&high.positions, &high.indices);

    let (lo, hi) = low
        .positions
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(a, b), p| (a.min(*p), b.max(*p)));
    let diag = (hi - lo).length().max(1e-6);
    let dist = if opts.max_distance > 0.0 { opts.max_distance } else { AUTO_DISTANCE_FRACTION * diag };
    let ao_dist = if opts.ao_distance > 0.0 { opts.ao_distance } else { AUTO_AO_DISTANCE_FRACTION * diag };
    let eps = 1e-5 * diag;

    let size = opts.size as usize;
    let sf = opts.size as f32;
    // Triangles in texel space and the rows their texel centres can cover.
    let ntri = low.indices.len() / 3;
    let tri_uv: Vec<[Vec2; 3]> =
        (0..ntri).map(|t| [0, 1, 2].map(|k| low.uvs[low.indices[3 * t + k] as usize] * sf)).collect();
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); size];
    for (t, q) in tri_uv.iter().enumerate() {
        let area2 = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if area2.is_nan() || area2.abs() <= 1e-12 {
            continue; // degenerate in UV space (or NaN)
        }
        let ymin = (q[0].y.min(q[1].y).min(q[2].y) - 0.5).ceil().max(0.0);
        let ymax = (q[0].y.max(q[1].y).max(q[2].y) - 0.5).floor().min(sf - 1.0);
        if ymin > ymax {
            continue;
        }
        for row in &mut rows[ymin as usize..=ymax as usize] {
            row.push(t as u32);
        }
    }

    let bar = opts.progress.then(|| {
        let b = indicatif::ProgressBar::new(size as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("baking {bar:40} {pos}/{len} rows, {elapsed} (eta {eta})")
                .expect("valid template"),
        );
        b
    });
    let hits = AtomicU64::new(0);
    let misses = AtomicU64::new(0);

    let corner = |t: usize, k: usize| low.indices[3 * t + k] as usize;
    let sample_row = |y: usize| -> Vec<Sample> {
        let mut covered = vec![false; size];
        let mut out = Vec::new();
        let cy = y as f32 + 0.5;
        for &t in &rows[y] {
            let t = t as usize;
            let q = tri_uv[t];
            let area2 = (q[1] - q[0]).perp_dot(q[2] - q[0]);
            let xmin = (q[0].x.min(q[1].x).min(q[2].x) - 0.5).ceil().max(0.0);
            let xmax = (q[0].x.max(q[1].x).max(q[2].x) - 0.5).floor().min(sf - 1.0);
            if xmin > xmax {
                continue;
            }
            #[allow(clippy::needless_range_loop)] // x is also the texel coordinate
            for x in xmin as usize..=xmax as usize {
                if covered[x] {
                    continue;
                }
                let c = Vec2::new(x as f32 + 0.5, cy);
                let l1 = (c - q[0]).perp_dot(q[2] - q[0]) / area2;
                let l2 = (q[1] - q[0]).perp_dot(c - q[0]) / area2;
                let l0 = 1.0 - l1 - l2;
                const EPS: f32 = -1e-6;
                if l0 < EPS || l1 < EPS || l2 < EPS {
                    continue;
                }
                covered[x] = true;
                let l = [l0, l1, l2];
                let ids = [0, 1, 2].map(|k| corner(t, k));
                let p: Vec3 = (0..3).map(|k| low.positions[ids[k]] * l[k]).sum();
                let nv: Vec3 = (0..3).map(|k| low.normals[ids[k]] * l[k]).sum();
                let tv: Vec4 = (0..3).map(|k| low.tangents[ids[k]] * l[k]).sum();
                let nv = if nv.length_squared() > 1e-20 {
                    nv
                } else {
                    let [a, b, cc] = ids.map(|i| low.positions[i]);
                    (b - a).cross(cc - a)
                };
                let (tt, bb, nn) = tangent_frame(nv, tv);
                // Only surfaces facing the low normal's way count: one facing away within
                // reach is the inside of another part (where pieces interpenetrate).
                let part = opts.parts.as_ref().map(|(lp, hp)| (lp[t], hp));
                let facing = |h: &super::bvh::Hit| {
                    part.is_none_or(|(want, hp)| hp[h.tri as usize] == want)
                        && high.normal(h.tri, h.u, h.v).dot(nn) > 0.0
                };
                let hit = match opts.cage_offset {
                    Some(cage) => bvh
                        .intersect_filtered(p + nn * cage, -nn, 0.0, cage + dist, facing)
                        .map(|h| (h, p + nn * (cage - h.t))),
                    None => {
                        let up = bvh.intersect_filtered(p, nn, 0.0, dist, facing);
                        let down = bvh.intersect_filtered(p, -nn, 0.0, up.map_or(dist, |h| h.t), facing);
                        match (up, down) {
                            (_, Some(d)) if up.is_none_or(|u| d.t < u.t) => Some((d, p - nn * d.t)),
                            (Some(u), _) => Some((u, p + nn * u.t)),
                            _ => None,
                        }
                    }
                };
                let (normal, ao) = match hit {
                    Some((h, point)) => {
                        hits.fetch_add(1, Ordering::Relaxed);
                        let hn = high.normal(h.tri, h.u, h.v);
                        let ts = Vec3::new(hn.dot(tt), hn.dot(bb), hn.dot(nn)).normalize_or(Vec3::Z);
                        let ao = opts.ao.then(|| {
                            let g = high.face_normal(h.tri, hn);
                            occlusion(&bvh, point + g * eps, hn, x as u32, y as u32, opts.ao_rays, eps, ao_dist)
                        });
                        (ts, ao.unwrap_or(1.0))
                    }
                    None => {
                        misses.fetch_add(1, Ordering::Relaxed);
                        let ao = opts
                            .ao
                            .then(|| occlusion(&bvh, p + nn * eps, nn, x as u32, y as u32, opts.ao_rays, eps, ao_dist));
                        (Vec3::Z, ao.unwrap_or(1.0))
                    }
                };
                out.push(Sample { x: x as u32, normal, ao });
            }
        }
        if let Some(b) = &bar {
            b.inc(1);
        }
        out
    };
    let samples: Vec<Vec<Sample>> = (0..size).into_par_iter().map(sample_row).collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let mut normal = vec![Vec3::Z; size * size];
    let mut ao = vec![1.0f32; size * size];
    let mut filled = vec![false; size * size];
    let mut texels = 0u64;
    for (y, row) in samples.iter().enumerate() {
        for s in row {
            let i = y * size + s.x as usize;
            normal[i] = s.normal;
            ao[i] = s.ao;
            filled[i] = true;
            texels += 1;
        }
    }
    dilate(size, opts.padding, &mut normal, &mut ao, &mut filled);

    let mut rgba = vec![0u8; size * size * 4];
    rgba.par_chunks_mut(4).zip(normal.par_iter()).for_each(|(px, n)| px.copy_from_slice(&encode(*n)));
    let ao_tex = opts.ao.then(|| {
        let mut g = vec![0u8; size * size * 4];
        g.par_chunks_mut(4).zip(ao.par_iter()).for_each(|(px, a)| {
            let v = (a.clamp(0.0, 1.0) * 255.0).round() as u8;
            px.copy_from_slice(&[v, v, v, 255]);
        });
        Texture { name: "ao".into(), width: opts.size, height: opts.size, rgba: g }
    });
    Ok(BakeOutput {
        normal: Texture { name: "normal".into(), width: opts.size, height: opts.size, rgba },
        ao: ao_tex,
        stats: BakeStats {
            texels,
            hits: hits.into_inner(),
            misses: misses.into_inner(),
            seconds: start.elapsed().as_secs_f64(),
        },
    })
}

/// Fraction of `rays` cosine-weighted hemisphere rays about `n` from `o` that escape within
/// `dist`.
#[allow(clippy::too_many_arguments)]
fn occlusion(bvh: &Bvh, o: Vec3, n: Vec3, x: u32, y: u32, rays: u32, eps: f32, dist: f32) -> f32 {
    if rays == 0 {
        return 1.0;
    }
    let (t, b) = n.any_orthonormal_pair();
    let mut open = 0u32;
    for i in 0..rays {
        let (r1, r2) = rand2(x, y, i);
        let phi = std::f32::consts::TAU * r1;
        let r = r2.sqrt();
        let d = t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - r2).max(0.0).sqrt();
        if !bvh.occluded(o, d, eps, dist) {
            open += 1;
        }
    }
    open as f32 / rays as f32
}

/// Grow the filled region by `steps` texels: each step, every empty texel with filled
/// 8-neighbours takes their average (normals renormalised).
fn dilate(size: usize, steps: u32, normal: &mut [Vec3], ao: &mut [f32], filled: &mut [bool]) {
    for _ in 0..steps {
        let updates: Vec<(usize, Vec3, f32)> = (0..size)
            .into_par_iter()
            .flat_map_iter(|y| {
                let (normal, ao, filled) = (&*normal, &*ao, &*filled);
                (0..size).filter_map(move |x| {
                    let i = y * size + x;
                    if filled[i] {
                        return None;
                    }
                    let (mut sn, mut sa, mut k) = (Vec3::ZERO, 0.0f32, 0u32);
                    for dy in -1i32..=1 {
                        for dx in -1i32..=1 {
                            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                            if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= size as i32 || ny >= size as i32 {
                                continue;
                            }
                            let j = ny as usize * size + nx as usize;
                            if filled[j] {
                                sn += normal[j];
                                sa += ao[j];
                                k += 1;
                            }
                        }
                    }
                    (k > 0).then(|| (i, sn.normalize_or(Vec3::Z), sa / k as f32))
                })
            })
            .collect();
        if updates.is_empty() {
            break;
        }
        for (i, n, a) in updates {
            normal[i] = n;
            ao[i] = a;
            filled[i] = true;
        }
    }
}
