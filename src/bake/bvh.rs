//! A bounding volume hierarchy over a triangle soup: binned-SAH build, stack traversal with
//! near-child-first ordering, two-sided Möller–Trumbore intersection.
//!
//! Deterministic: the build is sequential over a fixed order; queries are pure.

use glam::Vec3;
use rayon::prelude::*;

/// Triangles per leaf at most (a node with this many or fewer is made a leaf when the SAH
/// does not pay for a split).
const MAX_LEAF: usize = 4;
const BINS: usize = 16;
/// Tree depth limit; the traversal stack holds `MAX_DEPTH + 1` entries.
const MAX_DEPTH: usize = 96;
const STACK: usize = MAX_DEPTH + 2;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle in [`Bvh::tris`]; inner: index of the left child (right = +1).
    start: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// One triangle, stored as vertex 0 and two edges, with its index in the input.
#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    id: u32,
}

/// The nearest intersection along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (distance when the direction is a unit vector).
    pub t: f32,
    /// Triangle index in the input index list (`indices[3 * tri..]`).
    pub tri: u32,
    /// Barycentric weights of vertices 1 and 2 (vertex 0 gets `1 - u - v`).
    pub u: f32,
    pub v: f32,
}

pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
}

/// Two-sided Möller–Trumbore: `(t, u, v)` for `t` in `[tmin, tmax]`.
#[inline]
fn intersect_tri(o: Vec3, d: Vec3, v0: Vec3, e1: Vec3, e2: Vec3, tmin: f32, tmax: f32) -> Option<(f32, f32, f32)> {
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-20 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= tmin && t <= tmax).then_some((t, u, v))
}

/// Slab test: entry distance if the ray hits the box within `[tmin, tmax]`.
#[inline]
fn hit_box(lo: Vec3, hi: Vec3, o: Vec3, inv_d: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
    let t0 = (lo - o) * inv_d;
    let t1 = (hi - o) * inv_d;
    let near = t0.min(t1).max_element().max(tmin);
    // Widened by a few ulps so a hit exactly on a box face (a shared vertex or edge) is
    // never lost to rounding.
    let far = t0.max(t1).min_element().min(tmax) * (1.0 + 4.0 * f32::EPSILON);
    (near <= far).then_some(near)
}

fn area(lo: Vec3, hi: Vec3) -> f32 {
    let e = (hi - lo).max(Vec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

impl Bvh {
    /// Build over the triangles `indices[3i..3i+3]` of `positions`. Degenerate triangles are
    /// kept (they are never hit).
    pub fn build(positions: &[Vec3], indices: &[u32]) -> Bvh {
        let n = indices.len() / 3;
        let corners = |i: usize| [0, 1, 2].map(|k| positions[indices[3 * i + k] as usize]);
        let boxes: Vec<(Vec3, Vec3, Vec3)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let [a, b, c] = corners(i);
                let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
                (lo, hi, (lo + hi) * 0.5)
            })
            .collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let bounds = |ids: &[u32]| {
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for &i in ids {
                lo = lo.min(boxes[i as usize].0);
                hi = hi.max(boxes[i as usize].1);
            }
            (lo, hi)
        };
        let (lo, hi) = bounds(&order);
        let mut nodes = vec![Node { lo, hi, start: 0, count: n as u32 }];
        let mut stack = vec![(0usize, 0usize)];
        while let Some((ni, depth)) = stack.pop() {
            let node = nodes[ni];
            let (start, count) = (node.start as usize, node.count as usize);
            if count <= 1 {
                continue;
            }
            let ids = &mut order[start..start + count];
            let mut clo = Vec3::splat(f32::INFINITY);
            let mut chi = Vec3::splat(f32::NEG_INFINITY);
            for &i in ids.iter() {
                clo = clo.min(boxes[i as usize].2);
                chi = chi.max(boxes[i as usize].2);
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            if ext[axis] <= 0.0 {
                continue; // all centroids coincide: a leaf, however large
            }
            let scale = BINS as f32 / ext[axis];
            let bin_of =
                |i: u32| -> usize { (((boxes[i as usize].2[axis] - clo[axis]) * scale) as usize).min(BINS - 1) };
            let mut bin_n = [0usize; BINS];
            let mut bin_lo = [Vec3::splat(f32::INFINITY); BINS];
            let mut bin_hi = [Vec3::splat(f32::NEG_INFINITY); BINS];
            for &i in ids.iter() {
                let b = bin_of(i);
                bin_n[b] += 1;
                bin_lo[b] = bin_lo[b].min(boxes[i as usize].0);
                bin_hi[b] = bin_hi[b].max(boxes[i as usize].1);
            }
            // Sweep: cost of splitting after bin s (left = bins 0..=s).
            let mut right_area = [0f32; BINS];
            let (mut rlo, mut rhi, mut rn) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY), 0usize);
            let mut right_n = [0usize; BINS];
            for s in (1..BINS).rev() {
                rlo = rlo.min(bin_lo[s]);
                rhi = rhi.max(bin_hi[s]);
                rn += bin_n[s];
                right_area[s] = area(rlo, rhi);
                right_n[s] = rn;
            }
            let (mut llo, mut lhi, mut ln) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY), 0usize);
            let mut best = (f32::INFINITY, 0usize);
            for s in 0..BINS - 1 {
                llo = llo.min(bin_lo[s]);
                lhi = lhi.max(bin_hi[s]);
                ln += bin_n[s];
                if ln == 0 || right_n[s + 1] == 0 {
                    continue;
                }
                let c = area(llo, lhi) * ln as f32 + right_area[s + 1] * right_n[s + 1] as f32;
                if c < best.0 {
                    best = (c, s);
                }
            }
            let parent_area = area(node.lo, node.hi).max(1e-30);
            let split_cost = 1.0 + best.0 / parent_area;
            let binned = best.0.is_finite();
            if count <= MAX_LEAF && (!binned || split_cost >= count as f32) {
                continue; // a leaf is cheaper
            }
            if depth + 1 >= MAX_DEPTH {
                continue; // keeps the traversal stack bounded, whatever the input
            }
            let mid = if best.0.is_infinite() {
                ids.sort_by(|&a, &b| boxes[a as usize].2[axis].total_cmp(&boxes[b as usize].2[axis]).then(a.cmp(&b)));
                count / 2
            } else {
                // Stable-order partition (deterministic).
                let (mut left, mut right): (Vec<u32>, Vec<u32>) = ids.iter().partition(|&&i| bin_of(i) <= best.1);
                let m = left.len();
                left.append(&mut right);
                ids.copy_from_slice(&left);
                m
            };
            let (l, r) = ids.split_at(mid);
            let (l_lo, l_hi) = bounds(l);
            let (r_lo, r_hi) = bounds(r);
            let li = nodes.len();
            nodes.push(Node { lo: l_lo, hi: l_hi, start: start as u32, count: mid as u32 });
            nodes.push(Node { lo: r_lo, hi: r_hi, start: (start + mid) as u32, count: (count - mid) as u32 });
            nodes[ni].start = li as u32;
            nodes[ni].count = 0;
            stack.push((li + 1, depth + 1));
            stack.push((li, depth + 1));
        }
        let tris = order
            .par_iter()
            .map(|&i| {
                let [a, b, c] = corners(i as usize);
                Tri { v0: a, e1: b - a, e2: c - a, id: i }
            })
            .collect();
        Bvh { nodes, tris }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Nearest hit with `t` in `[tmin, tmax]` along `o + t d` (both faces count).
    pub fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        self.intersect_filtered(o, d, tmin, tmax, |_| true)
    }

    /// Nearest hit that `accept` takes (the others are passed through).
    pub fn intersect_filtered(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax: f32,
        accept: impl Fn(&Hit) -> bool,
    ) -> Option<Hit> {
        if self.tris.is_empty() {
            return None;
        }
        let inv_d = d.recip();
        let mut best: Option<Hit> = None;
        let mut tbest = tmax;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let root = &self.nodes[0];
        hit_box(root.lo, root.hi, o, inv_d, tmin, tbest)?;
        stack[sp] = 0;
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if hit_box(node.lo, node.hi, o, inv_d, tmin, tbest).is_none() {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for tri in &self.tris[s..s + node.count as usize] {
                    if let Some((t, u, v)) = intersect_tri(o, d, tri.v0, tri.e1, tri.e2, tmin, tbest) {
                        // Ties (shared edges): the smaller triangle id wins, deterministically.
                        let better = match best {
                            Some(b) => t < b.t || (t == b.t && tri.id < b.tri),
                            None => true,
                        };
                        let hit = Hit { t, tri: tri.id, u, v };
                        if better && accept(&hit) {
                            tbest = t;
                            best = Some(hit);
                        }
                    }
                }
                continue;
            }
            let (a, b) = (node.start, node.start + 1);
            let (na, nb) = (&self.nodes[a as usize], &self.nodes[b as usize]);
            let ta = hit_box(na.lo, na.hi, o, inv_d, tmin, tbest);
            let tb = hit_box(nb.lo, nb.hi, o, inv_d, tmin, tbest);
            // Push the far child first so the near one is visited next.
            match (ta, tb) {
                (Some(x), Some(y)) => {
                    let (near, far) = if x <= y { (a, b) } else { (b, a) };
                    stack[sp] = far;
                    stack[sp + 1] = near;
                    sp += 2;
                }
                (Some(_), None) => {
                    stack[sp] = a;
                    sp += 1;
                }
                (None, Some(_)) => {
                    stack[sp] = b;
                    sp += 1;
                }
                (None, None) => {}
            }
        }
        best
    }

    /// Whether anything is hit with `t` in `[tmin, tmax]` (any hit, for occlusion).
    pub fn occluded(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> bool {
        if self.tris.is_empty() {
            return false;
        }
        let inv_d = d.recip();
        let mut stack = [0u32; STACK];
        stack[0] = 0;
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if hit_box(node.lo, node.hi, o, inv_d, tmin, tmax).is_none() {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                if self.tris[s..s + node.count as usize]
                    .iter()
                    .any(|t| intersect_tri(o, d, t.v0, t.e1, t.e2, tmin, tmax).is_some())
                {
                    return true;
                }
                continue;
            }
            stack[sp] = node.start;
            stack[sp + 1] = node.start + 1;
            sp += 2;
        }
        false
    }

    /// Reference: nearest hit by testing every triangle (for tests).
    #[cfg(test)]
    pub fn brute_force(positions: &[Vec3], indices: &[u32], o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (i, t) in indices.chunks_exact(3).enumerate() {
            let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
            let lim = best.map_or(tmax, |h| h.t);
            if let Some((t, u, v)) = intersect_tri(o, d, a, b - a, c - a, tmin, lim) {
                if best.is_none_or(|h| t < h.t || (t == h.t && (i as u32) < h.tri)) {
                    best = Some(Hit { t, tri: i as u32, u, v });
                }
            }
        }
        best
    }

    /// Depth of the tree (for tests: the traversal stack holds 64 entries).
    #[cfg(test)]
    fn depth(&self) -> usize {
        fn rec(b: &Bvh, i: usize) -> usize {
            let n = &b.nodes[i];
            if n.count > 0 {
                1
            } else {
                1 + rec(b, n.start as usize).max(rec(b, n.start as usize + 1))
            }
        }
        rec(self, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic generator (SplitMix64).
    pub(crate) struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 40) as f32 / (1u64 << 24) as f32
        }
        fn unit(&mut self) -> Vec3 {
            loop {
                let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0;
                if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                    return v.normalize();
                }
            }
        }
    }

    #[test]
    fn bvh_matches_brute_force_on_humanoid() {
        let m = crate::asset::builtin::build("humanoid").unwrap();
        let p = &m.primitives[0];
        let bvh = Bvh::build(&p.positions, &p.indices);
        assert_eq!(bvh.len(), p.indices.len() / 3);
        assert!(bvh.depth() < MAX_DEPTH, "depth {}", bvh.depth());
        let (lo, hi) = m.bind_bounds();
        let mut rng = Rng(7);
        let mut hits = 0;
        for k in 0..400 {
            // Half the rays start outside and aim at a random vertex, half start anywhere.
            let o = lo - 0.2 + (hi - lo + 0.4) * Vec3::new(rng.next(), rng.next(), rng.next());
            let d = if k % 2 == 0 {
                // Aim at a random point of a random triangle.
                let t = (rng.next() * (p.indices.len() / 3) as f32) as usize % (p.indices.len() / 3);
                let (u, v) = (rng.next(), rng.next());
                let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
                let [a, b, c] = [0, 1, 2].map(|q| p.positions[p.indices[3 * t + q] as usize]);
                (a + (b - a) * u + (c - a) * v - o).normalize()
            } else {
                rng.unit()
            };
            let got = bvh.intersect(o, d, 0.0, 10.0);
            let want = Bvh::brute_force(&p.positions, &p.indices, o, d, 0.0, 10.0);
            // Same distance; the same triangle unless two tie (a shared edge or vertex).
            assert_eq!(got.map(|h| h.t), want.map(|h| h.t), "ray {k}");
            if let (Some(g), Some(w)) = (got, want) {
                let tie = Bvh::brute_force(
                    &p.positions,
                    &p.indices[3 * g.tri as usize..3 * g.tri as usize + 3],
                    o,
                    d,
                    0.0,
                    10.0,
                )
                .is_some_and(|h| h.t == w.t);
                assert!(g.tri == w.tri || tie, "ray {k}: {g:?} vs {w:?}");
            }
            assert_eq!(bvh.occluded(o, d, 0.0, 10.0), want.is_some(), "ray {k}");
            hits += got.is_some() as usize;
        }
        assert!(hits > 150, "{hits} of 400 rays hit");
    }

    #[test]
    fn empty_and_degenerate() {
        let bvh = Bvh::build(&[], &[]);
        assert!(bvh.is_empty());
        assert!(bvh.intersect(Vec3::ZERO, Vec3::X, 0.0, 1.0).is_none());
        let pos = [Vec3::ZERO; 3];
        let bvh = Bvh::build(&pos, &[0, 1, 2]);
        assert!(bvh.intersect(Vec3::new(0.0, 0.0, -1.0), Vec3::Z, 0.0, 2.0).is_none());
    }
}
