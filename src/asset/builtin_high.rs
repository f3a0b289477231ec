//! `builtin:humanoid-high`: the built-in humanoid with over a million triangles of procedural
//! surface detail, the high-poly source the normal-map baker ([`crate::bake`]) projects onto
//! `builtin:humanoid`.
//!
//! Construction, per triangle of the low mesh (each one belongs to exactly one piece and so
//! one atlas rectangle):
//! 1. split it into [`SUBDIV`]² triangles by barycentric subdivision;
//! 2. move every new vertex onto the PN-triangle (curved point-normal triangle, Vlachos et
//!    al. 2001) surface of the low triangle's welded positions and normals, which is close to
//!    the smooth surface of revolution the piece was sampled from;
//! 3. displace it along the PN normal by [`height`], a function of the piece's paint and
//!    its local (u around, v along) atlas coordinates: muscle bulges, cloth folds and
//!    wrinkles, seams and panel grooves, buttons, rivets, laces, tread (a few millimetres).
//!
//! Vertices on the low mesh's edges and corners are computed once per welded low edge or
//! vertex, so the high mesh is watertight where the low one is; they are duplicated only
//! where the UVs differ (the pieces' seams and poles), like the low mesh. The height fades
//! out over the first and last ring row of each piece, where the pole copies' UVs disagree,
//! and its `u` terms are periodic, so both sides of a seam get the same displacement.
//! Normals are area-weighted face normals over the welded high mesh (smooth across low
//! edges and seams); tangents are the low triangle's interpolated MikkTSpace tangents made
//! perpendicular to the high normal (the UV mapping is the low one's, so they stay close to
//! what MikkTSpace would produce, at a fraction of the cost). Skin weights are the low
//! vertices' weights interpolated barycentrically, top 4 kept, renormalised.
//!
//! Same skeleton, clips, material and texture as `builtin:humanoid`. Deterministic: every
//! value depends only on the low mesh; rayon only parallelises pure per-item maps.

use super::builtin::{build_humanoid, piece_atlas, Paint};
use super::{Model, Primitive};
use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f32::consts::TAU;

/// Every low triangle becomes `SUBDIV * SUBDIV` triangles (14² x 5,800 ≈ 1.14 M).
pub const SUBDIV: usize = 14;

/// Build `builtin:humanoid-high` (see the module comment).
pub fn build_humanoid_high() -> Model {
    let mut m = build_humanoid();
    let atlas = piece_atlas();
    let high = subdivide(&m.primitives[0], &atlas, SUBDIV);
    m.source = "builtin:humanoid-high".into();
    m.primitives = vec![high];
    m
}

/// One output vertex: position, normal, tangent, uv, joints, weights.
type Vertex = (Vec3, Vec3, Vec4, Vec2, crate::asset::Joints, crate::asset::Weights);

/// Per-triangle piece ids `(low, high)` of `builtin:humanoid` and `builtin:humanoid-high`
/// (the index of the body piece each triangle belongs to), for the baker's part matching.
/// High triangles come in low-triangle order, `SUBDIV²` each.
pub fn part_ids(low: &Primitive) -> (Vec<u32>, Vec<u32>) {
    let atlas = piece_atlas();
    let lp: Vec<u32> = low
        .indices
        .chunks_exact(3)
        .map(|t| {
            let c = t.iter().map(|&i| low.uvs[i as usize]).sum::<Vec2>() / 3.0;
            piece_of(&atlas, c) as u32
        })
        .collect();
    let hp = lp.iter().flat_map(|&p| std::iter::repeat_n(p, SUBDIV * SUBDIV)).collect();
    (lp, hp)
}

/// A point of the subdivision grid of low triangle `tri`: `i` steps towards corner 1, `j`
/// towards corner 2 (of `k`).
#[derive(Clone, Copy)]
struct GridPoint {
    tri: u32,
    i: u16,
    j: u16,
}

impl GridPoint {
    fn bary(&self, k: usize) -> [f32; 3] {
        let kf = k as f32;
        let (i, j) = (self.i as usize, self.j as usize);
        [(k - i - j) as f32 / kf, i as f32 / kf, j as f32 / kf]
    }
}

/// Which piece (index into the atlas list) a low triangle belongs to, from its UV centroid.
fn piece_of(atlas: &[([f32; 4], Paint, usize)], uv: Vec2) -> usize {
    atlas.iter().position(|(r, _, _)| uv.x >= r[0] && uv.x <= r[2] && uv.y >= r[1] && uv.y <= r[3]).unwrap_or(0)
}

/// Subdivide, smooth and displace `low` (see the module comment). `k` splits per edge.
fn subdivide(low: &Primitive, atlas: &[([f32; 4], Paint, usize)], k: usize) -> Primitive {
    assert!(k >= 2);
    let ntri = low.indices.len() / 3;
    // Weld the low vertices by exact position (the built-in duplicates seam and pole vertices
    // from one welded position, so the bits agree).
    let mut weld_map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut first_of_weld: Vec<u32> = Vec::new();
    let welded: Vec<u32> = low
        .positions
        .iter()
        .enumerate()
        .map(|(v, p)| {
            let key = p.to_array().map(f32::to_bits);
            *weld_map.entry(key).or_insert_with(|| {
                first_of_weld.push(v as u32);
                first_of_weld.len() as u32 - 1
            })
        })
        .collect();
    let nw = first_of_weld.len();
    let corner = |t: usize, c: usize| low.indices[t * 3 + c] as usize;
    let wid = |t: usize, c: usize| welded[corner(t, c)];
    let tri_piece: Vec<usize> = (0..ntri)
        .map(|t| {
            let c = (0..3).map(|c| low.uvs[corner(t, c)]).sum::<Vec2>() / 3.0;
            piece_of(atlas, c)
        })
        .collect();

    // Position ids: welded corners, then k-1 points per welded edge (counted from the endpoint
    // with the smaller welded id), then (k-1)(k-2)/2 interior points per triangle.
    let mut edge_map: HashMap<(u32, u32), u32> = HashMap::new();
    for t in 0..ntri {
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let (x, y) = (wid(t, a), wid(t, b));
            let n = edge_map.len() as u32;
            edge_map.entry((x.min(y), x.max(y))).or_insert(n);
        }
    }
    let nedge = edge_map.len();
    let nint = (k - 1) * (k - 2) / 2;
    let edge_base = nw;
    let int_base = nw + nedge * (k - 1);
    let npos = int_base + ntri * nint;
    let interior_local = |i: usize, j: usize| -> usize {
        // Rows j = 1..k-2, each with i = 1..k-1-j.
        let row_start: usize = (1..j).map(|r| k - 1 - r).sum();
        row_start + (i - 1)
    };
    // Where a grid point of triangle t lies: its position id, and a key for its UV copy
    // (`None` for interior points, which have one copy each).
    let classify = |t: usize, i: usize, j: usize| -> (usize, Option<[u32; 5]>) {
        let uvbits = |c: usize| low.uvs[corner(t, c)].to_array().map(f32::to_bits);
        let on_edge = |a: usize, b: usize, s: usize| {
            let (x, y) = (wid(t, a), wid(t, b));
            let e = edge_map[&(x.min(y), x.max(y))] as usize;
            let (s_min, ua, ub) = if x < y { (s, uvbits(a), uvbits(b)) } else { (k - s, uvbits(b), uvbits(a)) };
            let pid = edge_base + e * (k - 1) + (s_min - 1);
            (pid, Some([pid as u32, ua[0], ua[1], ub[0], ub[1]]))
        };
        let at_corner = |c: usize| {
            let pid = wid(t, c) as usize;
            let u = uvbits(c);
            (pid, Some([pid as u32, u[0], u[1], 0, 0]))
        };
        match (i, j) {
            (0, 0) => at_corner(0),
            (i, 0) if i == k => at_corner(1),
            (0, j) if j == k => at_corner(2),
            (i, 0) => on_edge(0, 1, i),
            (0, j) => on_edge(0, 2, j),
            (i, j) if i + j == k => on_edge(1, 2, j),
            (i, j) => (int_base + t * nint + interior_local(i, j), None),
        }
    };

    // Sequential pass (deterministic numbering): a representative grid point per boundary
    // position id, and output vertices for each distinct (position, UV) boundary copy.
    let unset = GridPoint { tri: u32::MAX, i: 0, j: 0 };
    let mut pos_rep = vec![unset; int_base];
    let mut copy_map: HashMap<[u32; 5], u32> = HashMap::new();
    let mut out_rep: Vec<(u32, GridPoint)> = Vec::new();
    // Per triangle, the output ids of its 3k boundary grid points, in `boundary_points` order.
    let boundary_points: Vec<(usize, usize)> = (0..=k)
        .flat_map(|j| (0..=k - j).map(move |i| (i, j)))
        .filter(|&(i, j)| i == 0 || j == 0 || i + j == k)
        .collect();
    debug_assert_eq!(boundary_points.len(), 3 * k);
    let mut tri_boundary: Vec<u32> = Vec::with_capacity(ntri * 3 * k);
    for t in 0..ntri {
        for &(i, j) in &boundary_points {
            let (pid, key) = classify(t, i, j);
            let gp = GridPoint { tri: t as u32, i: i as u16, j: j as u16 };
            if pos_rep[pid].tri == u32::MAX {
                pos_rep[pid] = gp;
            }
            let key = key.expect("boundary point");
            let next = out_rep.len() as u32;
            let id = *copy_map.entry(key).or_insert_with(|| {
                out_rep.push((pid as u32, gp));
                next
            });
            tri_boundary.push(id);
        }
    }
    let nboundary_out = out_rep.len();
    let interior_points: Vec<(usize, usize)> = (1..k).flat_map(|j| (1..k - j).map(move |i| (i, j))).collect();
    debug_assert_eq!(interior_points.len(), nint);

    // Displaced positions, one per position id (computed once: watertight).
    let rep_of = |pid: usize| -> GridPoint {
        if pid < int_base {
            pos_rep[pid]
        } else {
            let t = (pid - int_base) / nint;
            let (i, j) = interior_points[(pid - int_base) % nint];
            GridPoint { tri: t as u32, i: i as u16, j: j as u16 }
        }
    };
    let welded_pos = |t: usize, c: usize| low.positions[first_of_weld[wid(t, c) as usize] as usize];
    let welded_nrm = |t: usize, c: usize| low.normals[first_of_weld[wid(t, c) as usize] as usize];
    let positions: Vec<Vec3> = (0..npos)
        .into_par_iter()
        .map(|pid| {
            let gp = rep_of(pid);
            let t = gp.tri as usize;
            let b = gp.bary(k);
            let p = [0, 1, 2].map(|c| welded_pos(t, c));
            let n = [0, 1, 2].map(|c| welded_nrm(t, c));
            let (sp, sn) = pn_triangle(p, n, b);
            let uv = (0..3).map(|c| low.uvs[corner(t, c)] * b[c]).sum::<Vec2>();
            let (rect, paint, rings) = atlas[tri_piece[t]];
            let lu = (uv.x - rect[0]) / (rect[2] - rect[0]);
            let lv = (uv.y - rect[1]) / (rect[3] - rect[1]);
            let rows = (rings + 1) as f32;
            let env = smoothstep(1.0 / rows, 2.0 / rows, lv) * smoothstep(1.0 / rows, 2.0 / rows, 1.0 - lv);
            sp + sn * (height(paint, lu, lv) * env)
        })
        .collect();

    // Output vertex -> position id.
    let nout = nboundary_out + ntri * nint;
    let out_pid = |o: usize| -> usize {
        if o < nboundary_out {
            out_rep[o].0 as usize
        } else {
            int_base + (o - nboundary_out)
        }
    };
    let out_gp = |o: usize| -> GridPoint {
        if o < nboundary_out {
            out_rep[o].1
        } else {
            rep_of(int_base + (o - nboundary_out))
        }
    };

    // Triangles, per low triangle, same winding as the low triangle.
    let indices: Vec<u32> = (0..ntri)
        .into_par_iter()
        .flat_map_iter(|t| {
            let bnd = &tri_boundary[t * 3 * k..(t + 1) * 3 * k];
            let mut local = vec![0u32; (k + 1) * (k + 2) / 2];
            let lid = |i: usize, j: usize| -> usize {
                // Row j holds k + 1 - j points.
                let row_start: usize = (0..j).map(|r| k + 1 - r).sum();
                row_start + i
            };
            for (b, &(i, j)) in boundary_points.iter().enumerate() {
                local[lid(i, j)] = bnd[b];
            }
            for (n, &(i, j)) in interior_points.iter().enumerate() {
                local[lid(i, j)] = (nboundary_out + t * nint + n) as u32;
            }
            let mut out = Vec::with_capacity(k * k * 3);
            for j in 0..k {
                for i in 0..k - j {
                    out.extend([local[lid(i, j)], local[lid(i + 1, j)], local[lid(i, j + 1)]]);
                    if i + j + 1 < k {
                        out.extend([local[lid(i + 1, j)], local[lid(i + 1, j + 1)], local[lid(i, j + 1)]]);
                    }
                }
            }
            out
        })
        .collect();

    // Area-weighted face normals, accumulated per position id (smooth over seams and edges).
    let mut acc = vec![Vec3::ZERO; npos];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|q| out_pid(tri[q] as usize));
        let f = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        acc[a] += f;
        acc[b] += f;
        acc[c] += f;
    }
    let pos_normals: Vec<Vec3> = acc
        .par_iter()
        .enumerate()
        .map(|(pid, v)| {
            v.try_normalize().unwrap_or_else(|| {
                let gp = rep_of(pid);
                let t = gp.tri as usize;
                let b = gp.bary(k);
                let n: Vec3 = (0..3).map(|c| welded_nrm(t, c) * b[c]).sum();
                n.normalize_or(Vec3::Y)
            })
        })
        .collect();

    // Output vertex attributes.
    let verts: Vec<Vertex> = (0..nout)
        .into_par_iter()
        .map(|o| {
            let pid = out_pid(o);
            let gp = out_gp(o);
            let t = gp.tri as usize;
            let b = gp.bary(k);
            let c = [0, 1, 2].map(|q| corner(t, q));
            let n = pos_normals[pid];
            let uv = (0..3).map(|q| low.uvs[c[q]] * b[q]).sum::<Vec2>();
            let lt: Vec3 = (0..3).map(|q| low.tangents[c[q]].truncate() * b[q]).sum();
            let w = if (0..3).map(|q| low.tangents[c[q]].w * b[q]).sum::<f32>() < 0.0 { -1.0 } else { 1.0 };
            let tan = (lt - n * n.dot(lt)).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
            // Same weights for every copy of a position: from the position's representative.
            let rp = rep_of(pid);
            let rc = [0, 1, 2].map(|q| corner(rp.tri as usize, q));
            let (joints, weights) = blend_weights(low, rc, rp.bary(k));
            (positions[pid], n, tan.extend(w), uv, joints, weights)
        })
        .collect();

    let mut prim = Primitive {
        source_node: low.source_node,
        source_mesh: low.source_mesh,
        source_primitive: low.source_primitive,
        skinned: low.skinned,
        material: low.material,
        indices,
        attributes: ["POSITION", "NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0", "TANGENT (from the low mesh)"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    };
    prim.positions.reserve(nout);
    for (p, n, t, uv, j, w) in verts {
        prim.positions.push(p);
        prim.normals.push(n);
        prim.tangents.push(t);
        prim.uvs.push(uv);
        prim.joints.push(j);
        prim.weights.push(w);
    }
    prim
}

/// Skin weights at a position: the low corner weights of the position's representative grid
/// point blended barycentrically, merged per joint, top 4 (ties by joint), renormalised.
fn blend_weights(low: &Primitive, c: [usize; 3], b: [f32; 3]) -> (crate::asset::Joints, crate::asset::Weights) {
    let mut acc: Vec<(u16, f32)> = Vec::with_capacity(12);
    for q in 0..3 {
        if b[q] == 0.0 {
            continue;
        }
        for s in 0..4 {
            let (j, w) = (low.joints[c[q]][s], low.weights[c[q]][s] * b[q]);
            if w <= 0.0 {
                continue;
            }
            match acc.iter_mut().find(|e| e.0 == j) {
                Some(e) => e.1 += w,
                None => acc.push((j, w)),
            }
        }
    }
    acc.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
    acc.truncate(4);
    let sum: f32 = acc.iter().map(|e| e.1).sum();
    let (mut jo, mut we) = ([0u16; 4], [0f32; 4]);
    if sum <= 0.0 {
        we[0] = 1.0;
        jo[0] = low.joints[c[0]][0];
        return (crate::asset::joints4(jo), crate::asset::weights4(we));
    }
    for (s, e) in acc.iter().enumerate() {
        jo[s] = e.0;
        we[s] = e.1 / sum;
    }
    (crate::asset::joints4(jo), crate::asset::weights4(we))
}

/// PN-triangle position and (unit) normal at barycentric `b` of the patch over corners `p`
/// with normals `n`.
fn pn_triangle(p: [Vec3; 3], n: [Vec3; 3], b: [f32; 3]) -> (Vec3, Vec3) {
    let [p1, p2, p3] = p;
    let [n1, n2, n3] = n;
    let w = |i: Vec3, j: Vec3, ni: Vec3| (j - i).dot(ni);
    let b210 = (2.0 * p1 + p2 - w(p1, p2, n1) * n1) / 3.0;
    let b120 = (2.0 * p2 + p1 - w(p2, p1, n2) * n2) / 3.0;
    let b021 = (2.0 * p2 + p3 - w(p2, p3, n2) * n2) / 3.0;
    let b012 = (2.0 * p3 + p2 - w(p3, p2, n3) * n3) / 3.0;
    let b102 = (2.0 * p3 + p1 - w(p3, p1, n3) * n3) / 3.0;
    let b201 = (2.0 * p1 + p3 - w(p1, p3, n1) * n1) / 3.0;
    let e = (b210 + b120 + b021 + b012 + b102 + b201) / 6.0;
    let v = (p1 + p2 + p3) / 3.0;
    let b111 = e + (e - v) / 2.0;
    let [s, u, t] = b; // weights of p1, p2, p3
    let pos = p1 * (s * s * s)
        + p2 * (u * u * u)
        + p3 * (t * t * t)
        + b210 * (3.0 * s * s * u)
        + b120 * (3.0 * s * u * u)
        + b201 * (3.0 * s * s * t)
        + b021 * (3.0 * u * u * t)
        + b102 * (3.0 * s * t * t)
        + b012 * (3.0 * u * t * t)
        + b111 * (6.0 * s * u * t);
    let nv = |i: Vec3, j: Vec3, ni: Vec3, nj: Vec3| {
        let d = j - i;
        let l2 = d.dot(d);
        let v = if l2 > 0.0 { 2.0 * d.dot(ni + nj) / l2 } else { 0.0 };
        (ni + nj - v * d).normalize_or(ni)
    };
    let n110 = nv(p1, p2, n1, n2);
    let n011 = nv(p2, p3, n2, n3);
    let n101 = nv(p3, p1, n3, n1);
    let nrm = n1 * (s * s) + n2 * (u * u) + n3 * (t * t) + n110 * (s * u) + n011 * (u * t) + n101 * (s * t);
    (pos, nrm.normalize_or(n1))
}

pub(crate) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Signed distance in `u` (around the piece, period 1) from `x` to `c`, in [-0.5, 0.5).
fn du(x: f32, c: f32) -> f32 {
    (x - c + 0.5).rem_euclid(1.0) - 0.5
}

/// A groove of depth `depth` (m) and Gaussian half-width `w` at distance `d` (m).
fn groove(d: f32, w: f32, depth: f32) -> f32 {
    -depth * (-(d / w) * (d / w)).exp()
}

/// A smooth dome of radius `r` (m) and height `h` (m) at distance `d` (m) from its centre.
fn dome(d: f32, r: f32, h: f32) -> f32 {
    let x = (1.0 - (d / r) * (d / r)).max(0.0);
    h * x * x
}

/// A Gaussian bump of height `h` and width `w` at distance `d`.
fn bulge(d: f32, w: f32, h: f32) -> f32 {
    h * (-(d / w) * (d / w)).exp()
}

/// Approximate metres per unit of local u (around) and v (along) for each paint.
fn scale(p: Paint) -> (f32, f32) {
    match p {
        Paint::Torso => (0.82, 0.73),
        Paint::Neck => (0.34, 0.24),
        Paint::Head => (0.62, 0.27),
        Paint::Arm => (0.27, 0.63),
        Paint::Hand => (0.20, 0.19),
        Paint::Leg => (0.40, 0.96),
        Paint::Foot => (0.30, 0.27),
        Paint::Face | Paint::Eye => (0.13, 0.165),
    }
}

/// Displacement (m, along the smooth normal) of a piece with paint `p` at local `(u, v)`:
/// u around the piece (period 1, all terms periodic), v along its axis from the start pole.
pub(crate) fn height(p: Paint, u: f32, v: f32) -> f32 {
    let (su, sv) = scale(p);
    // Distance in metres between (u, v) and a point (cu, cv).
    let dist = |cu: f32, cv: f32| {
        let x = du(u, cu) * su;
        let y = (v - cv) * sv;
        (x * x + y * y).sqrt()
    };
    let ring = |c: f32| (v - c) * sv; // metres from a ring line v = c
    let line = |c: f32| du(u, c) * su; // metres from a line u = c
    let s = |f: f32| (TAU * f).sin();
    match p {
        // The face carries its shape in the low mesh; no detail on it or the eyes.
        Paint::Face | Paint::Eye => 0.0,
        Paint::Torso => {
            // u = 0: left side (+X), 0.25: back, 0.5: right side, 0.75: front.
            let trousers = 1.0 - smoothstep(0.25, 0.27, v);
            let belt = smoothstep(0.265, 0.275, v) * (1.0 - smoothstep(0.305, 0.315, v));
            let shirt = smoothstep(0.30, 0.32, v);
            let mut h = 0.0;
            // Trousers: radial folds at the waist, fly seam at the front.
            h += trousers * (0.0010 * s(7.0 * u + 0.8 * s(3.0 * v)) + 0.0005 * s(13.0 * u));
            h += trousers * groove(line(0.75), 0.003, 0.0010);
            // Belt: raised band with edge grooves, buckle and loops.
            h += belt * 0.0018;
            h += groove(ring(0.27), 0.0025, 0.0008) + groove(ring(0.31), 0.0025, 0.0008);
            h += belt * dome(dist(0.75, 0.29), 0.022, 0.0020);
            for c in [0.1, 0.4, 0.6, 0.9] {
                h += belt * bulge(line(c), 0.004, 0.0010);
            }
            // Shirt: pectorals, abdominals and shoulder blades (low frequency).
            for d in [-0.07, 0.07] {
                h += shirt * bulge(dist(0.75 + d, 0.74), 0.06, 0.0035);
                h += shirt * bulge(dist(0.25 + d, 0.80), 0.05, 0.0022);
            }
            for (cu, cv) in [(0.72, 0.50), (0.78, 0.50), (0.72, 0.58), (0.78, 0.58)] {
                h += shirt * bulge(dist(cu, cv), 0.028, 0.0012);
            }
            // Cloth folds and wrinkles (medium), horizontal creases matching the stripes.
            h += shirt * (0.0009 * s(5.0 * u + 2.0 * v) * s(6.0 * v + 3.0 * u));
            h += shirt * 0.0005 * s(9.0 * u - 1.5 * s(4.0 * v)) * s(11.0 * v);
            h += shirt * 0.0004 * (TAU * 40.0 * v).cos();
            // Side seams, shoulder seams (ring near the top), placket and buttons.
            h += shirt * (groove(line(0.0), 0.003, 0.0012) + groove(line(0.5), 0.003, 0.0012));
            h += groove(ring(0.90), 0.003, 0.0010) * shirt;
            h += shirt * groove(line(0.75 - 0.018), 0.0025, 0.0008);
            h += shirt * groove(line(0.75 + 0.018), 0.0025, 0.0008);
            for b in 0..7 {
                h += shirt * dome(dist(0.75, 0.40 + 0.075 * b as f32), 0.007, 0.0022);
            }
            // Back yoke panel line.
            h += shirt * groove(ring(0.84) + 0.02 * s(u), 0.003, 0.0007);
            h
        }
        Paint::Neck => {
            let mut h = 0.0;
            for d in [-0.09, 0.09] {
                h += bulge(line(0.75 + d), 0.012, 0.0018); // tendons (front is u = 0.75)
            }
            h += bulge(dist(0.75, 0.45), 0.015, 0.0025);
            h += 0.0003 * s(3.0 * u) * s(5.0 * v);
            h
        }
        Paint::Head => {
            // Seam at the back: u = 0.5 is the face.
            let mut h = 0.0;
            h += bulge(dist(0.5, 0.48), 0.018, 0.0045); // nose
            h += bulge(dist(0.5, 0.62), 0.05, 0.0015); // brow
            for d in [-0.07, 0.07] {
                h += groove(dist(0.5 + d, 0.56), 0.012, 0.0020); // eye sockets
                h += bulge(dist(0.5 + d, 0.42), 0.025, 0.0012); // cheeks
            }
            h += groove(ring(0.36), 0.002, 0.0012) * (1.0 - smoothstep(0.02, 0.04, line(0.5).abs())); // mouth
            for c in [0.25, 0.75] {
                h += dome(dist(c, 0.52), 0.03, 0.0040); // ears
            }
            // Hair: fine strands over the top and back.
            let hair = smoothstep(0.62, 0.70, v).max(1.0 - smoothstep(0.1, 0.2, du(u, 0.0).abs()));
            h += hair * 0.0006 * s(31.0 * u + 3.0 * s(2.0 * v));
            h
        }
        Paint::Arm => {
            // Sleeve above v = 0.42, skin below.
            let sleeve = 1.0 - smoothstep(0.40, 0.43, v);
            let skin = 1.0 - sleeve;
            let mut h = 0.0;
            h += sleeve * 0.0012 * s(3.0 * u + 12.0 * v) * s(4.0 * v);
            h += sleeve * 0.0006 * s(5.0 * u - 25.0 * v);
            h += sleeve * groove(line(0.5), 0.003, 0.0010); // inside-arm seam
            h += groove(ring(0.42), 0.003, 0.0015); // cuff hem
            h += bulge(ring(0.40), 0.006, 0.0010) * sleeve;
            h += skin * bulge(ring(0.58), 0.06, 0.0025) * (0.6 + 0.4 * s(u + 0.25)); // forearm
            h += skin * 0.0002 * s(4.0 * u) * s(20.0 * v); // skin creases
            h
        }
        Paint::Hand => {
            let mut h = 0.0;
            for c in [0.0, 0.1, 0.2, 0.3] {
                h += dome(dist(c - 0.05, 0.70), 0.012, 0.0020); // knuckles
            }
            let fingers = smoothstep(0.72, 0.78, v);
            for c in [0.0, 0.1, 0.2, 0.5, 0.6, 0.7] {
                h += fingers * groove(line(c + 0.0), 0.002, 0.0012);
            }
            h += bulge(dist(0.75, 0.35), 0.03, 0.0015); // palm
            h
        }
        Paint::Leg => {
            // u = 0: front, 0.25 / 0.75: sides, 0.5: back.
            let mut h = 0.0;
            h += bulge(dist(0.0, 0.22), 0.08, 0.0020) + bulge(dist(0.5, 0.62), 0.06, 0.0015);
            h += bulge(line(0.0), 0.003, 0.0008) * smoothstep(0.05, 0.1, v); // crease
            h += groove(line(0.25), 0.003, 0.0012) + groove(line(0.75), 0.003, 0.0012);
            let knee = bulge(ring(0.47), 0.05, 1.0);
            h += knee * 0.0012 * s(2.0 * u + 0.5) * (TAU * v * 30.0).cos();
            h += 0.0007 * s(5.0 * u + 3.0 * v) * s(7.0 * v);
            h += groove(ring(0.92), 0.003, 0.0012); // hem stitching
            h += groove(ring(0.89), 0.002, 0.0005);
            for r in 0..4 {
                let cv = 0.06 + 0.05 * r as f32;
                h += dome(dist(0.25, cv), 0.004, 0.0012) + dome(dist(0.75, cv), 0.004, 0.0012);
            }
            // Front pocket opening.
            h += groove(((du(u, 0.12) * 0.40).powi(2) + (ring(0.04)).powi(2)).sqrt() - 0.05, 0.002, 0.001)
                * (1.0 - smoothstep(0.1, 0.15, v));
            h
        }
        Paint::Foot => {
            // u = 0.25: top (+Y), 0.75: sole; v along the foot to the toe.
            let mut h = 0.0;
            let top = 1.0 - smoothstep(0.08, 0.14, du(u, 0.25).abs());
            for r in 0..5 {
                let cv = 0.30 + 0.08 * r as f32;
                h += top * dome(((line(0.25) * 0.3).powi(2) + ring(cv).powi(2)).sqrt(), 0.005, 0.0020);
                for d in [-0.06, 0.06] {
                    h += dome(dist(0.25 + d, cv), 0.003, 0.0010); // eyelets
                }
            }
            h += groove(line(0.60), 0.003, 0.0015) + groove(line(0.90), 0.003, 0.0015); // welt
            let sole = 1.0 - smoothstep(0.12, 0.15, du(u, 0.75).abs());
            h += sole * 0.0012 * (TAU * 18.0 * v).cos().max(0.0);
            h += groove(ring(0.85) + 0.01 * s(u), 0.003, 0.0008); // toe cap
            h
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin;

    fn position_hash(p: &Primitive) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in &p.positions {
            for x in v.to_array() {
                for byte in x.to_bits().to_le_bytes() {
                    h ^= byte as u64;
                    h = h.wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        h
    }

    #[test]
    fn bake_source_counts_weights_skeleton_determinism() {
        let start = std::time::Instant::now();
        let high = builtin::build("humanoid-high").expect("registered");
        let secs = start.elapsed().as_secs_f32();
        let low = builtin::build("humanoid").unwrap();
        high.validate().expect("valid model");
        let tris = high.triangle_count();
        assert!(tris >= 1_000_000, "{tris} triangles");
        assert_eq!(tris, low.triangle_count() * SUBDIV * SUBDIV);
        assert!(secs < 10.0, "generation took {secs} s");
        let p = &high.primitives[0];
        let palette = high.skeleton.palette.len();
        for (j, w) in p.joints.iter().zip(&p.weights) {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{w:?}");
            assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
            assert!(j.iter().all(|&j| (j as usize) < palette));
        }
        for n in &p.normals {
            assert!((n.length() - 1.0).abs() < 1e-3);
        }
        assert_eq!(format!("{:?}", high.skeleton), format!("{:?}", low.skeleton));
        assert_eq!(format!("{:?}", high.clips), format!("{:?}", low.clips));
        // Displacements stay within a few millimetres of the PN surface, which stays within a
        // few millimetres of the low mesh.
        let (llo, lhi) = low.bind_bounds();
        let (hlo, hhi) = high.bind_bounds();
        assert!(llo.abs_diff_eq(hlo, 0.01) && lhi.abs_diff_eq(hhi, 0.01));
        let again = build_humanoid_high();
        assert_eq!(position_hash(p), position_hash(&again.primitives[0]));
        assert_eq!(p.indices, again.primitives[0].indices);
    }

    #[test]
    fn bake_source_watertight_where_low_is() {
        // Every directed edge of the welded high mesh has its reverse exactly once.
        let low = builtin::build("humanoid").unwrap();
        let p = subdivide(&low.primitives[0], &piece_atlas(), 3);
        let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
        let w: Vec<u32> = p
            .positions
            .iter()
            .map(|v| {
                let n = ids.len() as u32;
                *ids.entry(v.to_array().map(f32::to_bits)).or_insert(n)
            })
            .collect();
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        // The face mask is an open sheet over the head (open where the low one is: its
        // border and the eye slits), so it is left out; every other piece is closed.
        let r = builtin::face_rect();
        let on_face = |t: &[u32]| {
            let c = t.iter().map(|&i| p.uvs[i as usize]).sum::<Vec2>() / 3.0;
            c.x >= r[0] && c.x <= r[2] && c.y >= r[1] && c.y <= r[3]
        };
        for t in p.indices.chunks(3).filter(|t| !on_face(t)) {
            for q in 0..3 {
                *edges.entry((w[t[q] as usize], w[t[(q + 1) % 3] as usize])).or_default() += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "open edge {a}-{b}");
        }
    }
}
