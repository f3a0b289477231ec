//! Tangent generation with MikkTSpace (the tangent space glTF's normal maps are baked in).
//!
//! MikkTSpace writes one tangent per face corner. In an indexed mesh the corners sharing a
//! vertex can disagree, typically across a mirrored UV seam where the handedness flips.
//! Averaging would blend opposite handednesses into a meaningless vector and "last write
//! wins" would break the other side of the seam, so a corner that disagrees with the tangent
//! its vertex already has is given its own copy of the vertex (all attributes duplicated,
//! the index re-pointed). Vertex count may therefore grow a little.

use super::Primitive;
use glam::{Vec3, Vec4};
use std::collections::HashMap;

/// Fill `prim.tangents` with MikkTSpace tangents (xyz unit, w = handedness +1/-1) from
/// positions, normals, uvs and indices, splitting vertices whose corners disagree (see the
/// module comment). Where MikkTSpace has nothing usable (degenerate UVs or triangles,
/// unreferenced vertices) the tangent is any unit vector perpendicular to the normal, w = +1.
pub fn generate(prim: &mut Primitive) {
    let corners = corner_tangents(prim);
    assign(prim, &corners);
}

/// The primitive's triangles as MikkTSpace sees them, collecting per-corner output.
struct Corners<'a> {
    p: &'a Primitive,
    out: Vec<Vec4>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.p.indices[face * 3 + vert] as usize
    }
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.p.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.p.positions[self.vertex(face, vert)].to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.p.normals[self.vertex(face, vert)].to_array()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.p.uvs[self.vertex(face, vert)].to_array()
    }
    fn set_tangent_encoded(&mut self, t: [f32; 4], face: usize, vert: usize) {
        self.out[face * 3 + vert] = Vec4::from_array(t);
    }
}

/// One tangent per index (corner). Zero where MikkTSpace could not run: the caller's
/// clean-up turns those into the fallback.
fn corner_tangents(prim: &Primitive) -> Vec<Vec4> {
    let n = prim.positions.len();
    let usable = prim.normals.len() == n
        && prim.uvs.len() == n
        && prim.indices.len() >= 3
        && prim.indices.iter().all(|&i| (i as usize) < n);
    let mut g = Corners {
        p: prim,
        out: vec![Vec4::ZERO; prim.indices.len()],
    };
    if usable {
        // `false` means "unsuitable geometry"; the zeros left behind become fallbacks.
        let _ = mikktspace::generate_tangents(&mut g);
    }
    g.out
}

/// A unit vector perpendicular to `n`, w = +1: the tangent when nothing better exists.
fn fallback(n: Vec3) -> Vec4 {
    n.try_normalize()
        .unwrap_or(Vec3::Z)
        .any_orthonormal_vector()
        .extend(1.0)
}

/// Make a corner tangent exactly what the renderer expects: perpendicular to the normal
/// (Gram-Schmidt), unit, finite, w exactly +1 or -1.
fn clean(t: Vec4, n: Vec3) -> Vec4 {
    let w = if t.w < 0.0 { -1.0 } else { 1.0 };
    let v = t.truncate();
    let v = v - n * n.dot(v);
    match v.try_normalize() {
        Some(v) => v.extend(w),
        None => fallback(n),
    }
}

/// Corners agree when handedness matches and directions are within ~0.8 degrees.
fn same(a: Vec4, b: Vec4) -> bool {
    a.w == b.w && a.truncate().dot(b.truncate()) > 0.9999
}

/// Per-vertex tangents from per-corner ones, splitting vertices whose corners disagree.
fn assign(prim: &mut Primitive, corners: &[Vec4]) {
    let n = prim.positions.len();
    let normal = |p: &Primitive, v: usize| p.normals.get(v).copied().unwrap_or(Vec3::Z);
    let mut tangents: Vec<Option<Vec4>> = vec![None; n];
    // Copies made so far of each original vertex, so later corners can reuse a match.
    let mut copies: HashMap<usize, Vec<usize>> = HashMap::new();
    for (c, &corner) in corners.iter().enumerate() {
        let v = prim.indices[c] as usize;
        let t = clean(corner, normal(prim, v));
        match tangents[v] {
            None => tangents[v] = Some(t),
            Some(t0) if same(t0, t) => {}
            Some(_) => {
                let list = copies.entry(v).or_default();
                let k = match list
                    .iter()
                    .find(|&&k| tangents[k].is_some_and(|tk| same(tk, t)))
                {
                    Some(&k) => k,
                    None => {
                        let k = duplicate(prim, v);
                        tangents.push(Some(t));
                        list.push(k);
                        k
                    }
                };
                prim.indices[c] = k as u32;
            }
        }
    }
    prim.tangents = (0..tangents.len())
        .map(|i| tangents[i].unwrap_or_else(|| fallback(normal(prim, i))))
        .collect();
}

/// Append a copy of vertex `v` (every per-vertex array that has it) and return its index.
fn duplicate(prim: &mut Primitive, v: usize) -> usize {
    fn dup<T: Copy>(a: &mut Vec<T>, v: usize) {
        if let Some(&x) = a.get(v) {
            a.push(x);
        }
    }
    dup(&mut prim.positions, v);
    dup(&mut prim.normals, v);
    dup(&mut prim.uvs, v);
    dup(&mut prim.joints, v);
    dup(&mut prim.weights, v);
    prim.positions.len() - 1
}
