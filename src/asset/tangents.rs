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

/// The primitive's usable triangles as MikkTSpace sees them, collecting per-corner output.
struct Corners<'a> {
    p: &'a Primitive,
    /// Triangle numbers (into `p.indices` / 3) handed to MikkTSpace.
    faces: Vec<usize>,
    out: Vec<Vec4>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.p.indices[self.faces[face] * 3 + vert] as usize
    }
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.faces.len()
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
        let c = self.faces[face] * 3 + vert;
        self.out[c] = Vec4::from_array(t);
    }
}

/// Triangles with three distinct vertices and non-zero, finite area. The crate (a machine
/// translation of the C original) indexes past its hash grid when every position coincides
/// or the extent overflows, so only triangles with real extent are handed to it.
fn usable_faces(p: &Primitive) -> Vec<usize> {
    let n = p.positions.len();
    if p.normals.len() != n || p.uvs.len() != n || p.indices.iter().any(|&i| i as usize >= n) {
        return Vec::new();
    }
    let ok = |t: &[u32]| {
        let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
        let (pa, pb, pc) = (p.positions[a], p.positions[b], p.positions[c]);
        let area = (pb - pa).cross(pc - pa).length_squared();
        let extent = pa.max(pb).max(pc) - pa.min(pb).min(pc);
        a != b && b != c && a != c && area > 0.0 && area.is_finite() && extent.is_finite()
    };
    let faces: Vec<usize> = (0..p.indices.len() / 3).filter(|&f| ok(&p.indices[f * 3..f * 3 + 3])).collect();
    // The grid spans all faces together, so their combined extent must be finite too.
    let (lo, hi) = faces
        .iter()
        .flat_map(|&f| &p.indices[f * 3..f * 3 + 3])
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &i| {
            (lo.min(p.positions[i as usize]), hi.max(p.positions[i as usize]))
        });
    if faces.is_empty() || !(hi - lo).is_finite() {
        return Vec::new();
    }
    faces
}

/// One tangent per index (corner). Zero where MikkTSpace did not run or gave nothing: the
/// clean-up turns those into the fallback.
fn corner_tangents(prim: &Primitive) -> Vec<Vec4> {
    let faces = usable_faces(prim);
    let out = vec![Vec4::ZERO; prim.indices.len()];
    if faces.is_empty() {
        return out;
    }
    let mut g = Corners { p: prim, faces, out };
    // Belt and braces: should the translated C still index out of bounds on some input,
    // fall back to perpendicular tangents rather than abort the import.
    let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // `false` means "unsuitable geometry"; the zeros left behind become fallbacks.
        let _ = mikktspace::generate_tangents(&mut g);
    }));
    match ran {
        Ok(()) => g.out,
        Err(_) => vec![Vec4::ZERO; prim.indices.len()],
    }
}

/// A unit vector perpendicular to `n`, w = +1: the tangent when nothing better exists.
pub fn fallback(n: Vec3) -> Vec4 {
    n.try_normalize().unwrap_or(Vec3::Z).any_orthonormal_vector().extend(1.0)
}

/// Make a corner tangent exactly what the renderer expects: perpendicular to the normal
/// (Gram-Schmidt), unit, finite, w exactly +1 or -1.
///
/// The handedness is MikkTSpace's sign negated: MikkTSpace's bitangent follows +v, but glTF
/// puts v = 0 at the top of the image, so a normal map's +Y (up in the image) is -v. With the
/// sign flipped, bitangent = cross(normal, tangent) * w points where the map's +Y does, which
/// is what files exported from Blender carry (NormalTangentMirrorTest: every supplied w is
/// the negation of MikkTSpace's on the same UVs) and what the renderer and baker assume.
fn clean(t: Vec4, n: Vec3) -> Vec4 {
    let w = if t.w < 0.0 { 1.0 } else { -1.0 };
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
                let k = match list.iter().find(|&&k| tangents[k].is_some_and(|tk| same(tk, t))) {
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
    prim.tangents = (0..tangents.len()).map(|i| tangents[i].unwrap_or_else(|| fallback(normal(prim, i)))).collect();
}

/// Append a copy of vertex `v` (every per-vertex array that has it) and return its index.
fn duplicate(prim: &mut Primitive, v: usize) -> usize {
    fn dup<T: Copy>(a: &mut Vec<T>, v: usize) {
        if let Some(&x) = a.get(v) {
            a.push(x);
        }
    }
    let n = prim.positions.len();
    if prim.file_vertex.len() != n {
        prim.file_vertex = (0..n as u32).collect();
    }
    let original = prim.file_vertex[v];
    prim.file_vertex.push(original);
    dup(&mut prim.positions, v);
    dup(&mut prim.normals, v);
    dup(&mut prim.uvs, v);
    dup(&mut prim.joints, v);
    dup(&mut prim.weights, v);
    prim.positions.len() - 1
}

#[cfg(test)]
mod tests {
    use super::generate;
    use crate::asset::gltf_import::tests::load;
    use crate::asset::Primitive;
    use glam::{Vec2, Vec3, Vec4};

    /// Unit, perpendicular to the normal, handedness exactly +-1, finite.
    fn assert_well_formed(p: &Primitive) {
        assert_eq!(p.tangents.len(), p.positions.len());
        for (t, n) in p.tangents.iter().zip(&p.normals) {
            assert!(t.is_finite(), "tangent {t}");
            assert!((t.truncate().length() - 1.0).abs() < 1e-4, "tangent {t} not unit");
            assert!(t.truncate().dot(*n).abs() < 1e-3, "tangent {t} not perpendicular to {n}");
            assert!(t.w == 1.0 || t.w == -1.0, "w = {}", t.w);
        }
    }

    /// Per triangle, dP/du and dP/dv from positions and UVs (None for degenerate UVs).
    fn uv_gradients(p: &Primitive, tri: &[u32]) -> Option<(Vec3, Vec3)> {
        let [a, b, c] = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        let (e1, e2) = (p.positions[b] - p.positions[a], p.positions[c] - p.positions[a]);
        let (d1, d2) = (p.uvs[b] - p.uvs[a], p.uvs[c] - p.uvs[a]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-8 {
            return None;
        }
        Some(((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det))
    }

    #[test]
    fn normal_tangent_test_tangents_follow_uvs() {
        let m = load("NormalTangentTest/NormalTangentTest.glb");
        let p = &m.primitives[0];
        assert_well_formed(p);
        // Direction: tangent along dP/du (projected off the normal); handedness: the glTF
        // bitangent cross(n, t) * w along -dP/dv (image up; glTF's v runs down the image).
        let (mut along_u, mut along_v, mut corners) = (0, 0, 0);
        for tri in p.indices.chunks_exact(3) {
            let Some((du, dv)) = uv_gradients(p, tri) else {
                continue;
            };
            for &i in tri {
                let (t, n) = (p.tangents[i as usize], p.normals[i as usize]);
                let u_dir = (du - n * n.dot(du)).normalize_or_zero();
                corners += 1;
                along_u += (t.truncate().dot(u_dir) > 0.7) as usize;
                along_v += (n.cross(t.truncate()).dot(dv) * t.w < 0.0) as usize;
            }
        }
        assert!(corners > 20_000, "{corners} corners with usable UVs");
        assert!(along_u * 100 > corners * 97, "{along_u} of {corners} tangents along dP/du");
        assert!(along_v * 100 > corners * 97, "{along_v} of {corners} handedness signs agree");
    }

    fn quad(uvs: [Vec2; 4]) -> Primitive {
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        Primitive {
            normals: vec![Vec3::Z; 4],
            uvs: uvs.to_vec(),
            joints: vec![[0; crate::asset::MAX_INFLUENCES]; 4],
            weights: vec![crate::asset::single_weight(); 4],
            indices: vec![0, 1, 2, 0, 2, 3],
            positions,
            ..Default::default()
        }
    }

    #[test]
    fn flat_quad_tangent_is_plus_x() {
        let mut p = quad([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        generate(&mut p);
        assert_well_formed(&p);
        // v grows with +y here, so the map's +Y (image up, -v) is -y: w = -1.
        assert!(p.tangents.iter().all(|t| t.abs_diff_eq(Vec4::new(1.0, 0.0, 0.0, -1.0), 1e-5)));
        assert_eq!(p.positions.len(), 4, "nothing to split");
    }

    #[test]
    fn degenerate_uvs_give_perpendicular_fallback() {
        let mut p = quad([Vec2::ZERO; 4]);
        generate(&mut p);
        assert_well_formed(&p);
        // Also a zero-area triangle and an unreferenced vertex.
        let mut p = quad([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        p.indices = vec![0, 0, 0];
        generate(&mut p);
        assert_well_formed(&p);
    }

    #[test]
    fn collapsed_or_huge_geometry_does_not_reach_the_crate_grid() {
        // Every position equal: the crate's hash grid has zero extent (it would index out of
        // bounds); an overflowing extent is the same failure.
        for positions in
            [vec![Vec3::ONE; 4], vec![Vec3::splat(-3e38), Vec3::new(3e38, -3e38, 0.0), Vec3::splat(3e38), Vec3::ZERO]]
        {
            let mut p = quad([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
            p.positions = positions;
            assert!(super::usable_faces(&p).is_empty());
            generate(&mut p);
            assert_well_formed(&p);
        }
    }

    #[test]
    fn mirrored_corners_split_the_shared_vertices() {
        // Two triangles on a shared edge (vertices 0 and 2) whose UVs run in opposite
        // directions: one corner set is right-handed, the other left-handed.
        // Triangle 0,1,2 has u growing along +x, triangle 0,2,3 has it growing along -x.
        let mut p = quad([Vec2::new(0.5, 0.0), Vec2::X, Vec2::new(0.5, 1.0), Vec2::ONE]);
        generate(&mut p);
        assert_well_formed(&p);
        let w: Vec<f32> = p.indices.iter().map(|&i| p.tangents[i as usize].w).collect();
        assert!(w[..3].iter().all(|&x| x == w[0]) && w[3..].iter().all(|&x| x == w[3]));
        assert_ne!(w[0], w[3], "mirrored halves must differ in handedness");
        assert_eq!(p.positions.len(), 6, "the two shared vertices are split");
        assert_eq!(p.weights.len(), 6);
        assert_eq!(p.positions[4], p.positions[p.indices[3] as usize]);
    }
}
