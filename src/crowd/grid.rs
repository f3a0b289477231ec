//! A uniform spatial hash grid over the ground plane (x, z) for neighbour queries: cells of a
//! fixed size (m) hashed into a table about twice the number of points, filled by counting
//! sort. Building is O(n); a query visits the 3x3 cells around a point.

use glam::Vec2;

#[derive(Clone, Debug, Default)]
pub struct SpatialGrid {
    /// Cell side (m).
    cell: f32,
    /// Bucket count minus one (a power of two minus one).
    mask: usize,
    /// `start[b]..start[b + 1]` indexes `items` for bucket b.
    start: Vec<u32>,
    /// Point indices sorted by bucket.
    items: Vec<u32>,
    /// Cell coordinates of every point (to skip hash collisions).
    cells: Vec<(i32, i32)>,
}

fn bucket(c: (i32, i32), mask: usize) -> usize {
    let h = (c.0 as u32).wrapping_mul(0x8DA6_B343) ^ (c.1 as u32).wrapping_mul(0xD816_3841);
    (h.wrapping_mul(0x9E37_79B1) >> 7) as usize & mask
}

impl SpatialGrid {
    /// Rebuild for `points` with cells of `cell` metres.
    pub fn build(&mut self, points: &[Vec2], cell: f32) {
        self.cell = cell;
        let buckets = (2 * points.len()).next_power_of_two().max(16);
        self.mask = buckets - 1;
        let cells: Vec<(i32, i32)> = points.iter().map(|p| self.cell_of(*p)).collect();
        self.cells = cells;
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        for &c in &self.cells {
            self.start[bucket(c, self.mask) + 1] += 1;
        }
        for b in 0..buckets {
            self.start[b + 1] += self.start[b];
        }
        let mut fill = self.start.clone();
        self.items.clear();
        self.items.resize(points.len(), 0);
        for (i, &c) in self.cells.iter().enumerate() {
            let b = bucket(c, self.mask);
            self.items[fill[b] as usize] = i as u32;
            fill[b] += 1;
        }
    }

    fn cell_of(&self, p: Vec2) -> (i32, i32) {
        ((p.x / self.cell).floor() as i32, (p.y / self.cell).floor() as i32)
    }

    /// Call `f(j)` for every point j in the 3x3 cells around `p` (a superset of those within
    /// one cell size of `p`), in a deterministic order.
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(usize)) {
        let (cx, cz) = self.cell_of(p);
        for dz in -1..=1 {
            for dx in -1..=1 {
                let c = (cx + dx, cz + dz);
                let b = bucket(c, self.mask);
                for &j in &self.items[self.start[b] as usize..self.start[b + 1] as usize] {
                    if self.cells[j as usize] == c {
                        f(j as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::rng::Rng;

    #[test]
    fn grid_finds_exactly_the_brute_force_neighbours() {
        let mut r = Rng::new(5, 0);
        let pts: Vec<Vec2> = (0..500).map(|_| Vec2::new(r.range(-20.0, 20.0), r.range(-20.0, 20.0))).collect();
        let mut g = SpatialGrid::default();
        g.build(&pts, 1.5);
        for (i, p) in pts.iter().enumerate() {
            let mut near = Vec::new();
            g.for_each_near(*p, |j| {
                if j != i && pts[j].distance(*p) < 1.5 {
                    near.push(j)
                }
            });
            near.sort();
            let brute: Vec<usize> = (0..pts.len()).filter(|&j| j != i && pts[j].distance(*p) < 1.5).collect();
            assert_eq!(near, brute);
        }
    }
}
