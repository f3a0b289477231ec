//! Active-target compaction and the morph sum, on a primitive of 200 random sparse targets.

use super::*;
use crate::asset::MorphTarget;

/// xorshift64: reproducible pseudo-random numbers in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next())
    }
}

const VERTICES: usize = 500;
const TARGETS: usize = 200;

/// 500 vertices with unit normals and tangents, 200 targets each moving a random ~5 % of
/// them (position, normal and tangent deltas).
fn primitive() -> Primitive {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    let mut p = Primitive::default();
    for _ in 0..VERTICES {
        p.positions.push(r.vec3());
        let n = r.vec3().normalize();
        p.normals.push(n);
        p.tangents.push(n.any_orthonormal_vector().extend(if r.next() < 0.0 { -1.0 } else { 1.0 }));
    }
    for k in 0..TARGETS {
        let mut m = MorphTarget { name: format!("t{k}"), ..Default::default() };
        for v in 0..VERTICES as u32 {
            if r.next() > 0.9 {
                m.vertices.push(v);
                m.positions.push(r.vec3() * 0.1);
                m.normals.push(r.vec3() * 0.2);
                m.tangents.push(r.vec3() * 0.2);
            }
        }
        p.morphs.push(m);
    }
    p.morph_weights = vec![0.0; TARGETS];
    p
}

/// The dense sum written independently of [`morph_primitive`]: every target expanded to one
/// delta per vertex (zeros where it has no entry), summed over all targets in order.
fn dense(p: &Primitive, weights: &[f32]) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec4>) {
    let (mut pos, mut nrm, mut tan) = (p.positions.clone(), p.normals.clone(), p.tangents.clone());
    let mut moved = vec![false; VERTICES];
    for (k, m) in p.morphs.iter().enumerate() {
        let mut dp = vec![Vec3::ZERO; VERTICES];
        let (mut dn, mut dt) = (dp.clone(), dp.clone());
        for (e, &v) in m.vertices.iter().enumerate() {
            dp[v as usize] = m.positions[e];
            dn[v as usize] = m.normals[e];
            dt[v as usize] = m.tangents[e];
            moved[v as usize] |= weights[k] != 0.0;
        }
        for v in 0..VERTICES {
            pos[v] += weights[k] * dp[v];
            nrm[v] += weights[k] * dn[v];
            tan[v] = (tan[v].truncate() + weights[k] * dt[v]).extend(tan[v].w);
        }
    }
    for v in (0..VERTICES).filter(|&v| moved[v]) {
        nrm[v] = nrm[v].normalize();
        tan[v] = tan[v].truncate().normalize().extend(tan[v].w);
    }
    (pos, nrm, tan)
}

#[test]
fn no_active_target_is_the_base_mesh_exactly() {
    let p = primitive();
    let mut active = vec![ActiveTarget { target: 9, weight: 1.0 }];
    compact(&p.morph_weights, &mut active);
    assert!(active.is_empty(), "0 of 200 targets active");
    let mut out = MorphedVertices::default();
    morph_primitive(&p, &active, &mut out);
    assert_eq!(out.positions, p.positions);
    assert_eq!(out.normals, p.normals);
    assert_eq!(out.tangents, p.tangents);
    assert_eq!(out.touched_count(), 0);
}

#[test]
fn three_active_targets_equal_the_dense_sum() {
    let p = primitive();
    let mut w = vec![0.0; TARGETS];
    w[3] = 0.7;
    w[101] = -0.4;
    w[199] = 1.3;
    let mut active = Vec::new();
    compact(&w, &mut active);
    let want = [(3, 0.7), (101, -0.4), (199, 1.3)].map(|(target, weight)| ActiveTarget { target, weight });
    assert_eq!(active, want);
    let mut out = MorphedVertices::default();
    morph_primitive(&p, &active, &mut out);
    // Exactly equal: per vertex both add the same non-zero terms in the same order (a zero
    // weight times a finite delta adds an exact zero), and renormalise the same vertices.
    let (pos, nrm, tan) = dense(&p, &w);
    assert_eq!(out.positions, pos);
    assert_eq!(out.normals, nrm);
    assert_eq!(out.tangents, tan);
    let touched: std::collections::BTreeSet<u32> =
        active.iter().flat_map(|a| p.morphs[a.target as usize].vertices.iter().copied()).collect();
    assert_eq!(out.touched_count(), touched.len());
    assert!(touched.len() > 50 && touched.len() < VERTICES / 2, "{} vertices moved", touched.len());
    for v in 0..VERTICES {
        assert!((out.normals[v].length() - 1.0).abs() < 1e-5, "normal {v} renormalised");
        assert!((out.tangents[v].truncate().length() - 1.0).abs() < 1e-5);
        assert_eq!(out.tangents[v].w, p.tangents[v].w, "handedness kept");
    }
}

#[test]
fn a_lod_subset_keeps_the_deltas_of_its_vertices() {
    let p = primitive();
    // A subset in arbitrary (first-use) order, as asset::lod's Lod::vertices.
    let subset: Vec<u32> = (0..VERTICES as u32).rev().step_by(3).collect();
    for m in &p.morphs[..20] {
        let s = m.subset(&subset);
        assert!(s.vertices.windows(2).all(|w| w[0] < w[1]), "ascending");
        for (e, &i) in s.vertices.iter().enumerate() {
            let v = subset[i as usize];
            let k = m.vertices.binary_search(&v).expect("a moved vertex");
            assert_eq!((s.positions[e], s.normals[e], s.tangents[e]), (m.positions[k], m.normals[k], m.tangents[k]));
        }
        let kept = m.vertices.iter().filter(|v| subset.contains(v)).count();
        assert_eq!(s.vertices.len(), kept);
    }
}
