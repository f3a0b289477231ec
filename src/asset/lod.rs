//! Mesh levels of detail, made with meshoptimizer's edge-collapse simplifier (the `meshopt`
//! crate).
//!
//! # What a LOD is
//!
//! A [`Lod`] is an index buffer over the **original** vertex array of its [`Primitive`]: the
//! simplifier only drops triangles and collapses vertices onto vertices that already exist, so
//! every vertex a LOD draws keeps its position, normal, tangent, UV, joints and weights
//! bit-for-bit. The skinning pass needs nothing new; a LOD can be drawn with the LOD0 vertex
//! buffer and its own [`Lod::indices`]. For a skinning pass that should only skin what a LOD
//! draws, [`Lod::vertices`] lists the original vertices the LOD uses (in first-use order) and
//! [`Lod::local_indices`] is the same triangle list rewritten into that subset.
//!
//! # Seams and borders
//!
//! An indexed mesh has its UV and hard-normal seams as separate vertices that share a position.
//! meshoptimizer detects these itself: it hashes positions (bit-exact) into a "wedge" table, and
//! an edge whose two sides use different vertices at the same positions is classified as an
//! attribute *seam*, not as a border. Seam vertices may only collapse along the seam, and both
//! sides move together onto the same target positions, so the two sides of a seam stay welded
//! in position (no cracks). Vertices where more than two attribute sets meet are locked. The
//! index buffer therefore goes to the simplifier as it is, with no position-only
//! (`generate_shadow_indices`-style) welding: welding by position would hide the seam from the
//! simplifier, and each corner would then take the attributes of whichever duplicate survived.
//! Open borders in position space (a neck hole, a separate eyeball shell) are locked with
//! [`meshopt::SimplifyOptions::LockBorder`], so a LOD never moves an open border either.
//!
//! Strict seams cost reach: on CesiumMan the strict simplifier stops near 600 triangles for a
//! 280 target, on RiggedFigure near 116 for 15, because vertices where three or more attribute
//! sets meet (UV chart corners, hard-edge corners) are locked. When a strict result misses its
//! target by more than an eighth, that LOD is made again with
//! [`meshopt::SimplifyOptions::Permissive`] ([`Lod::permissive`] says so): meshoptimizer may
//! then collapse seam and corner vertices too, but always moves every wedge of a position to
//! the same target position, so the seams still do not crack; what they may lose is attribute
//! exactness across the seam (a UV chart edge can shift by a collapse). Tests check, on every
//! asset and LOD, that the open edges in position space are exactly the original ones.
//!
//! Before simplification the vertices are welded where they are identical in every attribute
//! (`generate_vertex_remap` over a key of all attributes), because more than two identical
//! vertices at one position would make meshoptimizer lock that position.
//!
//! A mesh that was **not indexed** in its file (the Fox: the importer gives it indices `0..n`, and
//! generated flat normals, so no vertex is shared by two triangles) would be all "wedges" and
//! could not collapse at all. Such a mesh is welded on position, UV, joints and weights only
//! (ignoring the per-face normals and tangents), simplified in welded space, and each corner of
//! a LOD triangle is mapped back to the original vertex of its welded group whose normal is the
//! closest to the LOD triangle's own face normal (the LOD stays flat-shaded, with original
//! vertices only). UV seams are still seams there, since the UV is part of the weld key.
//!
//! # Attributes and skin weights
//!
//! The simplifier is given normals and UVs as attributes (`simplify_with_attributes_and_locks`),
//! plus the skin influences: the 4 (joint, weight) pairs are projected to a 4-D vector
//! `Σ wᵢ·e(jointᵢ)`, where `e(j)` is a fixed pseudo-random unit vector per palette entry. Two
//! vertices with the same influences get the same vector, different influences a distant one,
//! so a collapse that would smear a joint's influence across a bend costs attribute error.
//!
//! The reported [`Lod::error`] is meshoptimizer's result error, relative to the mesh extent; with
//! attributes it includes their (weighted) error as well, so it can exceed 1 on a drastic LOD
//! (the Fox at 6 %). [`lod_stats`] also measures a purely geometric deviation in mesh units.

use super::Primitive;
use glam::Vec3;
use meshopt::{SimplifyOptions, VertexDataAdapter};
use std::collections::HashMap;

/// Target triangle ratios of LOD1, LOD2 and LOD3 (LOD0 is the original mesh).
pub const DEFAULT_LOD_RATIOS: [f32; 3] = [0.5, 0.2, 0.06];

/// One level of detail of a primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct Lod {
    /// Triangle list over the primitive's original vertex array.
    pub indices: Vec<u32>,
    /// `indices.len() / 3`: what the simplifier reached (it may stop short of the target).
    pub triangle_count: usize,
    /// The ratio asked for (clamped to `0..=1`).
    pub target_ratio: f32,
    /// The triangle count asked for: `round(original triangles * target_ratio)`.
    pub target_triangles: usize,
    /// meshoptimizer's result error, relative to the mesh extent (includes the weighted
    /// attribute error, so it is not purely geometric and may exceed 1).
    pub error: f32,
    /// `error` times meshoptimizer's error scale: mesh units.
    pub error_abs: f32,
    /// Whether the strict simplification stopped short of the target (seams it may not cross)
    /// and this LOD was made in meshoptimizer's permissive mode instead (see the module doc).
    pub permissive: bool,
    /// The original vertex index of each LOD vertex, in first-use order.
    pub vertices: Vec<u32>,
    /// The triangle list again, as indices into `vertices`.
    pub local_indices: Vec<u32>,
}

/// Knobs of [`generate_lods_with`]. The defaults are what [`generate_lods`] uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodOptions {
    /// Error limit relative to the mesh extent; the default (`f32::MAX`) lets the target ratio
    /// alone decide, and the error reached is recorded.
    pub max_error: f32,
    /// Lock the open borders (in position space).
    pub lock_border: bool,
    /// When the strict simplification stops short of the target by more than an eighth (seam
    /// and wedge vertices it may not move), simplify again in permissive mode.
    pub permissive_fallback: bool,
    /// Attribute weight of each normal component.
    pub normal_weight: f32,
    /// Attribute weight of each UV component.
    pub uv_weight: f32,
    /// Attribute weight of each component of the skin-influence vector.
    pub skin_weight: f32,
}

impl Default for LodOptions {
    fn default() -> Self {
        LodOptions {
            max_error: f32::MAX,
            lock_border: true,
            permissive_fallback: true,
            normal_weight: 0.5,
            uv_weight: 0.5,
            skin_weight: 0.5,
        }
    }
}

/// Analysis of one LOD against its primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodStats {
    pub triangles: usize,
    /// Distinct original vertices the LOD references.
    pub vertices_used: usize,
    /// The LOD's recorded relative error (meshoptimizer's).
    pub error: f32,
    /// Edges used by exactly one triangle, with vertices welded by position (attribute seams
    /// are not boundaries).
    pub boundary_edges: usize,
    /// Triangles with a repeated index.
    pub degenerate_triangles: usize,
    /// Largest distance (mesh units) from a vertex the original mesh uses to the LOD's surface:
    /// a one-sided Hausdorff distance over the vertices, by brute force (O(V·T), for tools and
    /// tests).
    pub max_deviation: f32,
}

/// LODs of `prim` for the given triangle ratios, with [`LodOptions::default`].
pub fn generate_lods(prim: &Primitive, ratios: &[f32]) -> Vec<Lod> {
    generate_lods_with(prim, ratios, &LodOptions::default())
}

/// Welded view of a primitive: what goes to the simplifier.
struct Welded {
    /// Welded index -> original vertex standing for it.
    rep: Vec<u32>,
    /// Welded triangle list.
    indices: Vec<u32>,
    /// Positions of the welded vertices.
    positions: Vec<[f32; 3]>,
    /// `Some(members)` when the weld ignored normals: the original vertices of each welded one.
    groups: Option<Vec<Vec<u32>>>,
}

/// Weld key: every attribute as bits (normal and tangent zeroed when they are ignored).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Key {
    position: [u32; 3],
    uv: [u32; 2],
    weights: [u32; 8],
    normal: [u32; 3],
    tangent: [u32; 4],
    joints: [u16; 8],
}

/// Float bits with -0.0 folded onto +0.0.
fn bits(x: f32) -> u32 {
    (x + 0.0).to_bits()
}

fn weld(prim: &Primitive) -> Welded {
    let n = prim.positions.len();
    // A mesh whose vertices are never shared by two corners was not indexed in its file; its
    // normals are per face, so they must not split the weld.
    let mut uses = vec![0u32; n];
    for &i in &prim.indices {
        uses[i as usize] += 1;
    }
    let unshared = !prim.indices.is_empty() && uses.iter().all(|&u| u <= 1);

    let keys: Vec<Key> = (0..n)
        .map(|v| {
            let (normal, tangent) = if unshared {
                ([0; 3], [0; 4])
            } else {
                (prim.normals[v].to_array().map(bits), prim.tangents[v].to_array().map(bits))
            };
            Key {
                position: prim.positions[v].to_array().map(bits),
                uv: prim.uvs[v].to_array().map(bits),
                weights: prim.weights[v].map(bits),
                normal,
                tangent,
                joints: prim.joints[v],
            }
        })
        .collect();
    let (count, remap) = meshopt::generate_vertex_remap(&keys, Some(&prim.indices));
    let mut rep = vec![u32::MAX; count];
    let mut groups = vec![Vec::new(); if unshared { count } else { 0 }];
    for (v, &w) in remap.iter().enumerate() {
        if w == u32::MAX {
            continue; // not referenced by the index buffer
        }
        if rep[w as usize] == u32::MAX {
            rep[w as usize] = v as u32;
        }
        if unshared {
            groups[w as usize].push(v as u32);
        }
    }
    let indices = prim.indices.iter().map(|&i| remap[i as usize]).collect();
    let positions = rep.iter().map(|&v| prim.positions[v as usize].to_array()).collect();
    Welded { rep, indices, positions, groups: unshared.then_some(groups) }
}

/// Number of floats per welded vertex in the attribute stream: normal 3, UV 2, skin 4.
const ATTRIBUTES: usize = 9;

/// A fixed pseudo-random unit vector in 4-D for palette entry `joint` (splitmix64).
fn joint_embedding(joint: u16) -> [f32; 4] {
    let mut s = joint as u64 ^ 0x9e37_79b9_7f4a_7c15;
    let mut out = [0.0f32; 4];
    for o in &mut out {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        *o = (z >> 40) as f32 / (1u64 << 23) as f32 - 1.0;
    }
    let len = out.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-6);
    out.map(|x| x / len)
}

fn attributes(prim: &Primitive, w: &Welded) -> Vec<f32> {
    // Normals: the vertex's own, or for a welded flat mesh the area-weighted welded normal.
    let normals: Vec<Vec3> = if w.groups.is_some() {
        let mut acc = vec![Vec3::ZERO; w.rep.len()];
        for t in w.indices.as_chunks::<3>().0.iter() {
            let p = t.map(|i| Vec3::from(w.positions[i as usize]));
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            for &i in t {
                acc[i as usize] += n;
            }
        }
        acc.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
    } else {
        w.rep.iter().map(|&v| prim.normals[v as usize]).collect()
    };
    let mut out = Vec::with_capacity(w.rep.len() * ATTRIBUTES);
    for (wi, &v) in w.rep.iter().enumerate() {
        let v = v as usize;
        out.extend_from_slice(&normals[wi].to_array());
        out.extend_from_slice(&prim.uvs[v].to_array());
        let mut skin = [0.0f32; 4];
        for (&j, &wt) in prim.joints[v].iter().zip(&prim.weights[v]) {
            if wt != 0.0 {
                let e = joint_embedding(j);
                for k in 0..4 {
                    skin[k] += wt * e[k];
                }
            }
        }
        out.extend_from_slice(&skin);
    }
    out
}

/// LODs of `prim`, one per ratio (each simplified from the original, not from the previous
/// LOD). Ratios are clamped to `0..=1`; a ratio of 1 (or a mesh with no triangles) gives the
/// original triangles back.
///
/// A primitive with [`crate::asset::Detail`] keeps it up to its `last_lod`; the coarser LODs
/// are made from the triangles before it, at the same ratios of those triangles.
pub fn generate_lods_with(prim: &Primitive, ratios: &[f32], opts: &LodOptions) -> Vec<Lod> {
    let Some(d) = prim.detail.filter(|d| (d.first_index as usize) < prim.indices.len()) else {
        return simplify_levels(prim, ratios, opts);
    };
    let keep = (d.last_lod as usize).min(ratios.len());
    let mut out = simplify_levels(prim, &ratios[..keep], opts);
    if keep < ratios.len() {
        let body = Primitive { indices: prim.indices[..d.first_index as usize].to_vec(), detail: None, ..prim.clone() };
        out.extend(simplify_levels(&body, &ratios[keep..], opts));
    }
    out
}

fn simplify_levels(prim: &Primitive, ratios: &[f32], opts: &LodOptions) -> Vec<Lod> {
    let triangles = prim.indices.len() / 3;
    let welded = weld(prim);
    let attrs = attributes(prim, &welded);
    let weights: Vec<f32> =
        [opts.normal_weight; 3].into_iter().chain([opts.uv_weight; 2]).chain([opts.skin_weight; 4]).collect();
    let locks = vec![false; welded.rep.len()];
    let options = if opts.lock_border { SimplifyOptions::LockBorder } else { SimplifyOptions::None };
    let position_bytes = bytemuck::cast_slice::<[f32; 3], u8>(&welded.positions);
    let scale = if welded.positions.is_empty() {
        0.0
    } else {
        let adapter = VertexDataAdapter::new(position_bytes, 12, 0).expect("12-byte positions");
        meshopt::simplify_scale(&adapter)
    };

    ratios
        .iter()
        .map(|&ratio| {
            let ratio = if ratio.is_nan() { 1.0 } else { ratio.clamp(0.0, 1.0) };
            let target = (triangles as f64 * ratio as f64).round() as usize;
            let mut error = 0.0f32;
            let mut permissive = false;
            let mut indices = if target >= triangles || welded.positions.is_empty() {
                prim.indices
                    .as_chunks::<3>()
                    .0
                    .iter()
                    .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                    .flatten()
                    .copied()
                    .collect()
            } else {
                let run = |options: SimplifyOptions| {
                    let adapter = VertexDataAdapter::new(position_bytes, 12, 0).expect("12-byte positions");
                    let mut error = 0.0f32;
                    let out = meshopt::simplify_with_attributes_and_locks(
                        &welded.indices,
                        &adapter,
                        &attrs,
                        &weights,
                        ATTRIBUTES * 4,
                        &locks,
                        target * 3,
                        opts.max_error,
                        options,
                        Some(&mut error),
                    );
                    (out, error)
                };
                let (mut out, mut e) = run(options);
                if opts.permissive_fallback && out.len() / 3 > target + target / 8 + 2 {
                    let (out2, e2) = run(options | SimplifyOptions::Permissive);
                    if out2.len() < out.len() {
                        (out, e, permissive) = (out2, e2, true);
                    }
                }
                error = e;
                unweld(prim, &welded, &out)
            };
            indices = meshopt::optimize_vertex_cache(&indices, prim.positions.len());
            let (vertices, local_indices) = compact(&indices);
            Lod {
                triangle_count: indices.len() / 3,
                indices,
                target_ratio: ratio,
                target_triangles: target,
                error,
                error_abs: error * scale,
                permissive,
                vertices,
                local_indices,
            }
        })
        .collect()
}

/// Welded triangles back to original vertices, dropping any triangle with a repeated index.
fn unweld(prim: &Primitive, w: &Welded, simplified: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(simplified.len());
    for t in simplified.as_chunks::<3>().0.iter() {
        let tri = match &w.groups {
            None => t.map(|i| w.rep[i as usize]),
            Some(groups) => {
                let p = t.map(|i| Vec3::from(w.positions[i as usize]));
                let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                t.map(|i| {
                    // The member whose (flat) normal is closest to this face; first on ties.
                    let mut best = w.rep[i as usize];
                    let mut best_dot = f32::NEG_INFINITY;
                    for &m in &groups[i as usize] {
                        let d = prim.normals[m as usize].dot(face);
                        if d > best_dot {
                            best_dot = d;
                            best = m;
                        }
                    }
                    best
                })
            }
        };
        if tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2] {
            out.extend_from_slice(&tri);
        }
    }
    out
}

/// The distinct vertices of `indices` in first-use order, and the indices rewritten into them.
fn compact(indices: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut local: HashMap<u32, u32> = HashMap::new();
    let mut vertices = Vec::new();
    let local_indices = indices
        .iter()
        .map(|&i| {
            *local.entry(i).or_insert_with(|| {
                vertices.push(i);
                vertices.len() as u32 - 1
            })
        })
        .collect();
    (vertices, local_indices)
}

/// Canonical vertex per position (bit-exact, -0.0 = +0.0): the first vertex with that position.
fn position_ids(positions: &[Vec3]) -> Vec<u32> {
    let mut first: HashMap<[u32; 3], u32> = HashMap::new();
    positions.iter().enumerate().map(|(i, p)| *first.entry(p.to_array().map(bits)).or_insert(i as u32)).collect()
}

/// Undirected edges used by exactly one triangle, vertices welded by position (`ids` from
/// [`position_ids`]); each edge as (smaller id, larger id), sorted.
fn open_edges(ids: &[u32], indices: &[u32]) -> Vec<(u32, u32)> {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for t in indices.as_chunks::<3>().0.iter() {
        for k in 0..3 {
            let (a, b) = (ids[t[k] as usize], ids[t[(k + 1) % 3] as usize]);
            if a != b {
                *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
    }
    let mut open: Vec<(u32, u32)> = count.into_iter().filter(|&(_, c)| c == 1).map(|(e, _)| e).collect();
    open.sort_unstable();
    open
}

/// Distance from `p` to triangle `abc` (Ericson, Real-Time Collision Detection 5.1.5).
fn point_triangle_distance(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return p.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return p.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return p.distance(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = va + vb + vc;
    if denom.abs() < f32::MIN_POSITIVE {
        // Degenerate (zero-area) triangle: the nearest of its edges' endpoints will do.
        return p.distance(a).min(p.distance(b)).min(p.distance(c));
    }
    let (v, w) = (vb / denom, vc / denom);
    p.distance(a + ab * v + ac * w)
}

/// Analyse one LOD of `prim` (meshoptimizer-analyzer style).
pub fn lod_stats(prim: &Primitive, lod: &Lod) -> LodStats {
    let ids = position_ids(&prim.positions);
    let degenerate_triangles =
        lod.indices.as_chunks::<3>().0.iter().filter(|t| t[0] == t[1] || t[1] == t[2] || t[0] == t[2]).count();
    let mut used = vec![false; prim.positions.len()];
    for &i in &prim.indices {
        used[i as usize] = true;
    }
    let tris: Vec<[Vec3; 3]> =
        lod.indices.as_chunks::<3>().0.iter().map(|t| t.map(|i| prim.positions[i as usize])).collect();
    let mut max_deviation = 0.0f32;
    if !tris.is_empty() {
        // One vertex per position is enough.
        let mut done = vec![false; prim.positions.len()];
        for (v, p) in prim.positions.iter().enumerate() {
            if !used[v] || std::mem::replace(&mut done[ids[v] as usize], true) {
                continue;
            }
            let d = tris.iter().map(|t| point_triangle_distance(*p, t[0], t[1], t[2])).fold(f32::INFINITY, f32::min);
            max_deviation = max_deviation.max(d);
        }
    }
    LodStats {
        triangles: lod.indices.len() / 3,
        vertices_used: {
            let mut seen = vec![false; prim.positions.len()];
            lod.indices.iter().filter(|&&i| !std::mem::replace(&mut seen[i as usize], true)).count()
        },
        error: lod.error,
        boundary_edges: open_edges(&ids, &lod.indices).len(),
        degenerate_triangles,
        max_deviation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::{self, Model};
    use glam::{Vec2, Vec4};

    /// `builtin:humanoid`, or a file under `shared/assets/gltf/`.
    fn load(name: &str) -> Model {
        if name.starts_with("builtin:") {
            return asset::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let path = format!("{}/../shared/assets/gltf/{name}", env!("CARGO_MANIFEST_DIR"));
        assert!(std::path::Path::new(&path).exists(), "test asset missing: {path}");
        asset::load(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    const ASSETS: [&str; 5] = [
        "CesiumMan/CesiumMan.glb",
        "Fox/Fox.glb",
        "Gobot/Gobot.glb",
        "RiggedFigure/RiggedFigure.glb",
        "builtin:humanoid",
    ];

    /// Every primitive of every asset with its LODs at the default ratios.
    fn all_lods() -> Vec<(String, usize, Model, Vec<Lod>)> {
        let mut out = Vec::new();
        for name in ASSETS {
            let model = load(name);
            for pi in 0..model.primitives.len() {
                let lods = generate_lods(&model.primitives[pi], &DEFAULT_LOD_RATIOS);
                out.push((name.to_string(), pi, model.clone(), lods));
            }
        }
        out
    }

    #[test]
    fn lod_triangle_counts_decrease_and_meet_targets() {
        for (name, pi, model, lods) in all_lods() {
            let prim = &model.primitives[pi];
            let t0 = prim.indices.len() / 3;
            assert_eq!(lods.len(), DEFAULT_LOD_RATIOS.len());
            let mut line = format!("{name} prim {pi}: LOD0 {t0} tris");
            let mut prev = t0;
            for (l, lod) in lods.iter().enumerate() {
                let s = lod_stats(prim, lod);
                line += &format!(
                    " | LOD{} {} (target {}){} err {:.4} ({:.4} units, deviation {:.4})",
                    l + 1,
                    lod.triangle_count,
                    lod.target_triangles,
                    if lod.permissive { " permissive" } else { "" },
                    lod.error,
                    lod.error_abs,
                    s.max_deviation
                );
                assert_eq!(lod.triangle_count * 3, lod.indices.len());
                assert_eq!(lod.target_ratio, DEFAULT_LOD_RATIOS[l]);
                // Strictly fewer triangles, unless the previous LOD already stopped short of
                // its own target (the simplifier's floor: locked borders of a tiny piece).
                let floor = l > 0 && lods[l - 1].triangle_count > lods[l - 1].target_triangles;
                assert!(
                    lod.triangle_count < prev || (floor && lod.triangle_count == prev),
                    "{name} prim {pi} LOD{}: {} triangles, not fewer than {prev}",
                    l + 1,
                    lod.triangle_count
                );
                let limit = 1.5 * lod.target_triangles as f32 + 12.0;
                assert!(
                    lod.triangle_count as f32 <= limit,
                    "{name} prim {pi} LOD{}: {} triangles for a target of {}",
                    l + 1,
                    lod.triangle_count,
                    lod.target_triangles
                );
                assert!(lod.triangle_count > 0, "{name} prim {pi}: empty LOD");
                prev = lod.triangle_count;
            }
            eprintln!("{line}");
        }
    }

    #[test]
    fn lod_errors_increase() {
        for (name, pi, _model, lods) in all_lods() {
            let mut prev = 0.0f32;
            for (l, lod) in lods.iter().enumerate() {
                assert!(
                    lod.error.is_finite() && lod.error_abs.is_finite(),
                    "{name} prim {pi} LOD{}: error {}",
                    l + 1,
                    lod.error
                );
                assert!(
                    lod.error >= prev,
                    "{name} prim {pi} LOD{}: error {} below the previous LOD's {prev}",
                    l + 1,
                    lod.error
                );
                assert!(lod.error_abs >= 0.0);
                prev = lod.error;
            }
            assert!(prev > 0.0, "{name} prim {pi}: the last LOD has no error");
        }
    }

    #[test]
    fn lod_indices_vertices_and_skin_weights_are_valid() {
        for (name, pi, model, lods) in all_lods() {
            let prim = &model.primitives[pi];
            let n = prim.positions.len();
            let palette = model.skeleton.palette.len();
            for (l, lod) in lods.iter().enumerate() {
                let ctx = format!("{name} prim {pi} LOD{}", l + 1);
                assert!(lod.indices.iter().all(|&i| (i as usize) < n), "{ctx}");
                assert_eq!(lod_stats(prim, lod).degenerate_triangles, 0, "{ctx}");
                for t in lod.indices.as_chunks::<3>().0.iter() {
                    assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "{ctx}: {t:?}");
                }
                // vertices / local_indices describe the same triangles, with no unused vertex.
                assert_eq!(lod.local_indices.len(), lod.indices.len(), "{ctx}");
                let mut used = vec![false; lod.vertices.len()];
                for (&g, &li) in lod.indices.iter().zip(&lod.local_indices) {
                    assert_eq!(lod.vertices[li as usize], g, "{ctx}");
                    used[li as usize] = true;
                }
                assert!(used.iter().all(|&u| u), "{ctx}: unused compacted vertex");
                let mut sorted = lod.vertices.clone();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), lod.vertices.len(), "{ctx}: repeated vertex");
                assert_eq!(lod_stats(prim, lod).vertices_used, lod.vertices.len());
                // Every vertex is an original one, so its skin binding is the original's.
                for &v in &lod.vertices {
                    let (j, w) = (prim.joints[v as usize], prim.weights[v as usize]);
                    let sum: f32 = w.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-3, "{ctx}: vertex {v} weights {w:?}");
                    assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "{ctx}");
                    assert!(
                        j.iter().all(|&j| (j as usize) < palette),
                        "{ctx}: vertex {v} joints {j:?} (palette {palette})"
                    );
                }
            }
        }
    }

    /// Number of edges (position-welded) where the two triangles use different vertices: the
    /// attribute seams the crack test has to hold across.
    fn seam_edges(prim: &Primitive) -> usize {
        let ids = position_ids(&prim.positions);
        let mut sides: HashMap<(u32, u32), Vec<(u32, u32)>> = HashMap::new();
        for t in prim.indices.as_chunks::<3>().0.iter() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (pa, pb) = (ids[a as usize], ids[b as usize]);
                let key = (pa.min(pb), pa.max(pb));
                let v = if pa < pb { (a, b) } else { (b, a) };
                sides.entry(key).or_default().push(v);
            }
        }
        sides.values().filter(|s| s.len() == 2 && s[0] != s[1]).count()
    }

    #[test]
    fn lod_keeps_seams_and_borders_closed() {
        let mut total_seams = 0;
        for (name, pi, model, lods) in all_lods() {
            let prim = &model.primitives[pi];
            let ids = position_ids(&prim.positions);
            let whole = open_edges(&ids, &prim.indices);
            let seams = seam_edges(prim);
            total_seams += seams;
            eprintln!("{name} prim {pi}: {seams} seam edges, {} open edges in position space", whole.len());
            for (l, lod) in lods.iter().enumerate() {
                // Past its detail's last LOD, a LOD is made from the triangles before the
                // detail: their own borders are the ones to keep.
                let original = match prim.detail {
                    Some(d) if l + 1 > d.last_lod as usize => open_edges(&ids, &prim.indices[..d.first_index as usize]),
                    _ => whole.clone(),
                };
                let open = open_edges(&ids, &lod.indices);
                let cracks: Vec<_> = open.iter().filter(|e| original.binary_search(e).is_err()).collect();
                assert!(
                    cracks.is_empty(),
                    "{name} prim {pi} LOD{}: {} new open edges (cracks), e.g. {:?}",
                    l + 1,
                    cracks.len(),
                    &cracks[..cracks.len().min(4)]
                );
                // Locked borders: every original open edge is still there.
                assert_eq!(open.len(), original.len(), "{name} prim {pi} LOD{}: open borders changed", l + 1);
                assert_eq!(lod_stats(prim, lod).boundary_edges, open.len());
            }
        }
        assert!(total_seams > 100, "the assets should have seams to test");
    }

    #[test]
    fn lod_generation_is_deterministic() {
        for name in ["CesiumMan/CesiumMan.glb", "Fox/Fox.glb", "builtin:humanoid"] {
            let model = load(name);
            let prim = &model.primitives[0];
            assert_eq!(generate_lods(prim, &DEFAULT_LOD_RATIOS), generate_lods(prim, &DEFAULT_LOD_RATIOS), "{name}");
        }
    }

    #[test]
    fn lod_ratio_one_is_the_original_and_ratios_are_configurable() {
        let model = load("RiggedFigure/RiggedFigure.glb");
        let prim = &model.primitives[0];
        let lods = generate_lods(prim, &[1.0, 0.75, 0.3]);
        assert_eq!(lods[0].triangle_count, prim.indices.len() / 3);
        assert_eq!(lods[0].error, 0.0);
        assert!(lods[1].triangle_count < lods[0].triangle_count);
        assert!(lods[2].triangle_count < lods[1].triangle_count);
        let mut a: Vec<[u32; 3]> = lods[0].indices.as_chunks::<3>().0.iter().map(|t| [t[0], t[1], t[2]]).collect();
        let mut b: Vec<[u32; 3]> = prim.indices.as_chunks::<3>().0.iter().map(|t| [t[0], t[1], t[2]]).collect();
        // Vertex-cache optimisation reorders triangles and may rotate them.
        let canon = |t: &mut [u32; 3]| {
            let m = (0..3).min_by_key(|&k| t[k]).unwrap();
            t.rotate_left(m);
        };
        a.iter_mut().for_each(canon);
        b.iter_mut().for_each(canon);
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b);
    }

    /// A planar grid bound to joint 0 on the left, joint 1 on the right and 50/50 on the middle
    /// column: position error is zero everywhere, so only the skin term keeps the simplifier
    /// from stretching triangles from one joint's side to the other's.
    #[test]
    fn lod_skin_influences_steer_collapses() {
        let n = 21usize;
        let mut prim = Primitive { skinned: true, ..Default::default() };
        for y in 0..n {
            for x in 0..n {
                let (fx, fy) = (x as f32 / (n - 1) as f32, y as f32 / (n - 1) as f32);
                prim.positions.push(Vec3::new(fx, fy, 0.0));
                prim.normals.push(Vec3::Z);
                prim.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
                prim.uvs.push(Vec2::ZERO);
                let w = match x.cmp(&(n / 2)) {
                    std::cmp::Ordering::Less => [1.0, 0.0, 0.0, 0.0],
                    std::cmp::Ordering::Equal => [0.5, 0.5, 0.0, 0.0],
                    std::cmp::Ordering::Greater => [0.0, 1.0, 0.0, 0.0],
                };
                prim.joints.push(crate::asset::joints4([0, 1, 0, 0]));
                prim.weights.push(crate::asset::weights4(w));
            }
        }
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let i = (y * n + x) as u32;
                let m = n as u32;
                prim.indices.extend_from_slice(&[i, i + 1, i + m + 1, i, i + m + 1, i + m]);
            }
        }
        let spanning = |lod: &Lod| {
            lod.indices
                .as_chunks::<3>()
                .0
                .iter()
                .filter(|t| {
                    let w0 = t.map(|i| prim.weights[i as usize][0]);
                    w0.contains(&1.0) && w0.contains(&0.0)
                })
                .count()
        };
        let ratios = [0.5, 0.3, 0.2];
        let aware = generate_lods(&prim, &ratios);
        let blind = generate_lods_with(&prim, &ratios, &LodOptions { skin_weight: 0.0, ..LodOptions::default() });
        for l in 0..ratios.len() {
            eprintln!(
                "grid ratio {}: skin-aware {} tris, {} spanning, err {}; skin-blind {} tris, {} spanning",
                ratios[l],
                aware[l].triangle_count,
                spanning(&aware[l]),
                aware[l].error,
                blind[l].triangle_count,
                spanning(&blind[l])
            );
        }
        // Down to 30 % the skin-aware LODs keep the 50/50 column between the two sides (the
        // skin-blind ones stretch triangles across it).
        for lod in &aware[..2] {
            assert_eq!(lod.triangle_count, lod.target_triangles);
            assert_eq!(spanning(lod), 0);
        }
        let blind_spanning: usize = blind[..2].iter().map(spanning).sum();
        assert!(blind_spanning > 0, "the test should need the skin term");
    }

    /// The Fox has no index buffer and flat normals: it is welded (on position, UV and skin)
    /// for simplification, and each LOD corner takes the original vertex whose normal is
    /// closest to the LOD triangle's face.
    #[test]
    fn lod_unindexed_mesh_is_welded_and_stays_flat() {
        let model = load("Fox/Fox.glb");
        let prim = &model.primitives[0];
        assert_eq!(prim.indices, (0..prim.positions.len() as u32).collect::<Vec<_>>());
        let welded = weld(prim);
        assert!(welded.groups.is_some());
        assert!(welded.rep.len() * 3 < prim.positions.len(), "{}", welded.rep.len());
        for lod in generate_lods(prim, &DEFAULT_LOD_RATIOS) {
            let (mut worst, mut sum, mut away) = (1.0f32, 0.0f32, 0);
            for t in lod.indices.as_chunks::<3>().0 {
                let p = t.map(|i| prim.positions[i as usize]);
                let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                for &i in t {
                    let d = prim.normals[i as usize].dot(face);
                    worst = worst.min(d);
                    sum += d;
                    away += usize::from(d <= 0.0);
                }
            }
            let mean = sum / lod.indices.len() as f32;
            eprintln!(
                "Fox LOD {}: corner normal . face normal: mean {mean:.3}, worst {worst:.3}, \
                 {away} of {} corners facing away",
                lod.target_ratio,
                lod.indices.len()
            );
            // Original normals only: at a drastic LOD a big triangle can lie at a steep angle to
            // every original face around one of its corners, so only the mean is bounded.
            assert!(mean > 0.5, "mean {mean}");
            assert!(away * 10 <= lod.indices.len(), "{away} corners face away");
        }
    }

    #[test]
    fn lod_of_empty_primitive_is_empty() {
        let lods = generate_lods(&Primitive::default(), &DEFAULT_LOD_RATIOS);
        assert_eq!(lods.len(), 3);
        assert!(lods.iter().all(|l| l.indices.is_empty() && l.vertices.is_empty()));
    }
}
