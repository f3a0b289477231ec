//! A uniform grid over the ground plane (x, z) for neighbour queries: cells of a fixed size
//! (m), filled by counting sort. Building is O(n); a query visits the 3x3 cells around a
//! point.
//!
//! Where the points' bounding box holds at most a few cells per point (a crowd on its
//! terrain), the cells are a dense row-major array over the box, so a query's three cells of
//! a row are one contiguous run of points: three runs a query, no hashing, no collisions.
//! Otherwise (a sparse crowd spread far, or coordinates too large for the array) the cells are
//! hashed into a table about twice the number of points, and a query checks each point's cell.

use glam::Vec2;

/// Dense cells per point allowed before the grid hashes instead.
const DENSE_CELLS_PER_POINT: usize = 4;

/// Where a point's cell is kept.
#[derive(Clone, Copy, Debug, Default)]
struct Layout {
    /// Cell side (m).
    cell: f32,
    /// Dense layout: the box's corner and its size in cells; `None`: hashed.
    dense: Option<(Vec2, i32, i32)>,
    /// Hashed layout: bucket count minus one (a power of two minus one).
    mask: usize,
}

#[derive(Clone, Debug, Default)]
pub struct SpatialGrid {
    layout: Layout,
    /// `start[b]..start[b + 1]` indexes `items` for cell (dense) or bucket (hashed) b.
    start: Vec<u32>,
    /// Point indices sorted by cell or bucket, ascending within one.
    items: Vec<u32>,
    /// Hashed layout: cell coordinates of every point (to skip hash collisions).
    cells: Vec<(i32, i32)>,
}

fn bucket(c: (i32, i32), mask: usize) -> usize {
    let h = (c.0 as u32).wrapping_mul(0x8DA6_B343) ^ (c.1 as u32).wrapping_mul(0xD816_3841);
    (h.wrapping_mul(0x9E37_79B1) >> 7) as usize & mask
}

impl Layout {
    /// Cell coordinates: from the box's corner when dense (a NaN lands in cell 0).
    fn cell_of(&self, p: Vec2) -> (i32, i32) {
        let q = match self.dense {
            Some((lo, _, _)) => (p - lo) / self.cell,
            None => p / self.cell,
        };
        (q.x.floor() as i32, q.y.floor() as i32)
    }

    /// The slot of a point's own cell (inside the box when dense: built from the points).
    fn slot(&self, c: (i32, i32)) -> usize {
        match self.dense {
            Some((_, w, h)) => (c.1.clamp(0, h - 1) * w + c.0.clamp(0, w - 1)) as usize,
            None => bucket(c, self.mask),
        }
    }
}

impl SpatialGrid {
    /// Rebuild for `points` with cells of `cell` metres.
    pub fn build(&mut self, points: &[Vec2], cell: f32) {
        let (lo, hi) =
            points.iter().fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let span = ((hi - lo) / cell).floor() + 1.0;
        let cap = (DENSE_CELLS_PER_POINT * points.len()).max(1024) as f32;
        let dense = (span.is_finite() && span.x >= 1.0 && span.y >= 1.0 && span.x * span.y <= cap).then_some((
            lo,
            span.x as i32,
            span.y as i32,
        ));
        let slots = match dense {
            Some((_, w, h)) => (w * h) as usize,
            None => (2 * points.len()).next_power_of_two().max(16),
        };
        let l = Layout { cell, dense, mask: slots - 1 };
        self.layout = l;
        self.cells.clear();
        self.cells.extend(points.iter().map(|p| l.cell_of(*p)));
        self.start.clear();
        self.start.resize(slots + 1, 0);
        for &c in &self.cells {
            self.start[l.slot(c) + 1] += 1;
        }
        for b in 0..slots {
            self.start[b + 1] += self.start[b];
        }
        let mut fill = self.start.clone();
        self.items.clear();
        self.items.resize(points.len(), 0);
        for (i, &c) in self.cells.iter().enumerate() {
            let b = l.slot(c);
            self.items[fill[b] as usize] = i as u32;
            fill[b] += 1;
        }
    }

    /// Call `f(j)` for every point j in the 3x3 cells around `p` (a superset of those within
    /// one cell size of `p`), in a deterministic order.
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(usize)) {
        self.visit_near(p, |j| {
            f(j);
            true
        });
    }

    /// [`SpatialGrid::for_each_near`] until `f` returns false (a query that needs only the
    /// first few, as a far agent's steering does, stops there).
    pub fn visit_near(&self, p: Vec2, mut f: impl FnMut(usize) -> bool) {
        let (cx, cz) = self.layout.cell_of(p);
        if let Some((_, w, h)) = self.layout.dense {
            // Saturating: a query at an infinite or huge coordinate has a cell at i32's ends.
            let (x0, x1) = (cx.saturating_sub(1).max(0), cx.saturating_add(1).min(w - 1));
            if x0 > x1 {
                return;
            }
            for z in cz.saturating_sub(1).max(0)..=cz.saturating_add(1).min(h - 1) {
                let row = (z * w) as usize;
                let run = self.start[row + x0 as usize] as usize..self.start[row + x1 as usize + 1] as usize;
                for &j in &self.items[run] {
                    if !f(j as usize) {
                        return;
                    }
                }
            }
            return;
        }
        for dz in -1..=1 {
            for dx in -1..=1 {
                let c = (cx.saturating_add(dx), cz.saturating_add(dz));
                let b = bucket(c, self.layout.mask);
                for &j in &self.items[self.start[b] as usize..self.start[b + 1] as usize] {
                    if self.cells[j as usize] == c && !f(j as usize) {
                        return;
                    }
                }
            }
        }
    }

    /// Whether the last build used the dense layout (for tests).
    #[cfg(test)]
    fn is_dense(&self) -> bool {
        self.layout.dense.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::rng::Rng;

    /// Every point within `r` of each query point, by the grid and by brute force.
    fn check(pts: &[Vec2], queries: &[Vec2], r: f32, dense: bool) {
        let mut g = SpatialGrid::default();
        g.build(pts, r);
        assert_eq!(g.is_dense(), dense);
        for q in queries {
            let mut near = Vec::new();
            g.for_each_near(*q, |j| {
                if pts[j].distance(*q) < r {
                    near.push(j)
                }
            });
            let n = near.len();
            near.sort();
            near.dedup();
            assert_eq!(n, near.len(), "a point was visited twice");
            let brute: Vec<usize> = (0..pts.len()).filter(|&j| pts[j].distance(*q) < r).collect();
            assert_eq!(near, brute, "query {q}");
        }
    }

    #[test]
    fn grid_finds_exactly_the_brute_force_neighbours() {
        let mut r = Rng::new(5, 0);
        let pts: Vec<Vec2> = (0..500).map(|_| Vec2::new(r.range(-20.0, 20.0), r.range(-20.0, 20.0))).collect();
        // Queries at the points, and outside the points' box (the dense grid's edges).
        let mut queries = pts.clone();
        queries.extend([Vec2::new(-21.0, 0.0), Vec2::new(20.9, 20.9), Vec2::new(0.0, -25.0), Vec2::new(90.0, 0.0)]);
        check(&pts, &queries, 1.5, true);
    }

    #[test]
    fn a_visit_stops_when_asked_and_keeps_the_order() {
        let mut r = Rng::new(7, 0);
        let pts: Vec<Vec2> = (0..400).map(|_| Vec2::new(r.range(-5.0, 5.0), r.range(-5.0, 5.0))).collect();
        for dense in [true, false] {
            let mut g = SpatialGrid::default();
            // Cells of 1 m over 10 m (dense), or of 0.01 m (too many cells: hashed).
            g.build(&pts, if dense { 1.0 } else { 0.01 });
            assert_eq!(g.is_dense(), dense);
            let mut all = Vec::new();
            g.for_each_near(Vec2::ZERO, |j| all.push(j));
            let mut first = Vec::new();
            g.visit_near(Vec2::ZERO, |j| {
                first.push(j);
                first.len() < 3
            });
            let n = all.len().min(3);
            assert_eq!(first, all[..n], "dense {dense}");
        }
    }

    #[test]
    fn a_sparse_spread_hashes_and_finds_the_same() {
        let mut r = Rng::new(6, 0);
        // 300 points over 10 km: far more cells than points.
        let pts: Vec<Vec2> = (0..300)
            .map(|i| {
                let c = Vec2::new(r.range(-5000.0, 5000.0), r.range(-5000.0, 5000.0));
                // Clusters of three, so that some queries find neighbours.
                c + Vec2::splat((i % 3) as f32 * 0.4)
            })
            .collect();
        check(&pts, &pts, 1.5, false);
    }

    #[test]
    fn non_finite_points_neither_panic_nor_hide_the_others() {
        let mut pts = vec![Vec2::new(0.0, 0.0), Vec2::new(0.5, 0.0), Vec2::new(f32::NAN, 1.0)];
        let mut g = SpatialGrid::default();
        g.build(&pts, 1.0);
        let mut n = 0;
        g.for_each_near(Vec2::ZERO, |j| n += (j < 2) as usize);
        assert_eq!(n, 2);
        pts.push(Vec2::new(f32::INFINITY, 0.0));
        g.build(&pts, 1.0);
        assert!(!g.is_dense(), "an infinite box cannot be dense");
        let mut n = 0;
        g.for_each_near(Vec2::ZERO, |j| n += (j < 2) as usize);
        assert_eq!(n, 2);
        // Queries at the ends of i32's cells, in both layouts (debug builds check overflow).
        for pts in [vec![Vec2::ZERO, Vec2::ONE], pts] {
            g.build(&pts, 1.0);
            for q in [Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY), Vec2::splat(3e9), Vec2::NAN] {
                g.for_each_near(q, |_| {});
            }
        }
    }
}
