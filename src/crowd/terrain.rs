//! The terrain: a square height field of hills, centred on the origin, Y up, metres.
//!
//! Height = `height` * (sum of 4 octaves of value noise with quintic fades, plus a gentle
//! tilt), feature scale `hills`. The noise and its derivative are analytic, so heights are
//! C2-continuous and [`Terrain::normal`] is exact; the mesh samples the same function.

use super::rng::hash01;
use super::scene::TerrainDesc;
use glam::{Vec2, Vec3};

/// Octave amplitudes (sum 1.0 with the tilt below): large hills first.
const OCTAVES: [f32; 4] = [0.55, 0.25, 0.12, 0.05];
/// Amplitude of a planar slope across the terrain, relative to `height`.
const TILT: f32 = 0.03;

/// A height field, queried anywhere (outside the square it continues the same function).
#[derive(Clone, Debug)]
pub struct Terrain {
    desc: TerrainDesc,
    /// Direction of the planar tilt (unit, xz).
    tilt: Vec2,
}

/// Render mesh of the terrain: world-space vertices on a regular grid.
#[derive(Clone, Debug, Default)]
pub struct TerrainMesh {
    pub positions: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// (0,0) at (-size/2, -size/2) to (1,1) at (size/2, size/2), u along x, v along z.
    pub uvs: Vec<Vec2>,
    /// Triangle list, counter-clockwise seen from above (+Y).
    pub indices: Vec<u32>,
}

/// Quintic fade 6t^5 - 15t^4 + 10t^3 and its derivative.
fn fade(t: f32) -> (f32, f32) {
    let f = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let d = 30.0 * t * t * (t * (t - 2.0) + 1.0);
    (f, d)
}

/// Value noise in [-1, 1] at lattice coordinates `p`, and its gradient (per lattice unit).
fn value_noise(p: Vec2, seed: u64) -> (f32, Vec2) {
    let (ix, iz) = (p.x.floor(), p.y.floor());
    let (fx, fz) = (p.x - ix, p.y - iz);
    let (ix, iz) = (ix as i32, iz as i32);
    let v = |dx: i32, dz: i32| 2.0 * hash01(ix + dx, iz + dz, seed) - 1.0;
    let (a, b, c, d) = (v(0, 0), v(1, 0), v(0, 1), v(1, 1));
    let (u, du) = fade(fx);
    let (w, dw) = fade(fz);
    let k = a - b - c + d;
    let n = a + (b - a) * u + (c - a) * w + k * u * w;
    let g = Vec2::new(du * ((b - a) + k * w), dw * ((c - a) + k * u));
    (n, g)
}

impl Terrain {
    pub fn new(desc: &TerrainDesc) -> Terrain {
        let a = hash01(17, 29, desc.seed) * std::f32::consts::TAU;
        Terrain { desc: desc.clone(), tilt: Vec2::new(a.cos(), a.sin()) }
    }

    pub fn desc(&self) -> &TerrainDesc {
        &self.desc
    }

    /// Half the side length (m): the terrain covers [-half, half] in x and z.
    pub fn half_size(&self) -> f32 {
        0.5 * self.desc.size
    }

    /// Height (m) and its gradient (dh/dx, dh/dz) at world (x, z).
    pub fn height_and_gradient(&self, x: f32, z: f32) -> (f32, Vec2) {
        let d = &self.desc;
        let p = Vec2::new(x, z);
        let (mut h, mut g) = (0.0, Vec2::ZERO);
        let mut freq = 1.0 / d.hills;
        for (k, amp) in OCTAVES.iter().enumerate() {
            let (n, dn) = value_noise(p * freq, d.seed.wrapping_add(k as u64 * 1013));
            h += amp * n;
            g += dn * (amp * freq);
            freq *= 2.03;
        }
        let half = self.half_size().max(1e-3);
        h += TILT * p.dot(self.tilt) / half;
        g += self.tilt * (TILT / half);
        (d.height * h, g * d.height)
    }

    /// Height (m) of the ground at world (x, z).
    pub fn height(&self, x: f32, z: f32) -> f32 {
        self.height_and_gradient(x, z).0
    }

    /// Unit upward normal at world (x, z): normalise(-dh/dx, 1, -dh/dz).
    pub fn normal(&self, x: f32, z: f32) -> Vec3 {
        let (_, g) = self.height_and_gradient(x, z);
        Vec3::new(-g.x, 1.0, -g.y).normalize()
    }

    /// `true` if (x, z) is on the terrain, at least `margin` metres inside its edge.
    pub fn contains(&self, x: f32, z: f32, margin: f32) -> bool {
        let h = self.half_size() - margin;
        x.abs() <= h && z.abs() <= h
    }

    /// The grid mesh: (resolution + 1)^2 vertices on `height()`, 2 triangles per cell.
    pub fn mesh(&self) -> TerrainMesh {
        let n = self.desc.resolution as usize;
        let step = self.desc.size / n as f32;
        let half = self.half_size();
        let mut m = TerrainMesh::default();
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (-half + i as f32 * step, -half + j as f32 * step);
                m.positions.push(Vec3::new(x, self.height(x, z), z));
                m.normals.push(self.normal(x, z));
                m.uvs.push(Vec2::new(i as f32 / n as f32, j as f32 / n as f32));
            }
        }
        let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                // (i, j) -> (i, j+1) -> (i+1, j) turns counter-clockwise seen from +Y.
                m.indices.extend([v(i, j), v(i, j + 1), v(i + 1, j)]);
                m.indices.extend([v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)]);
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terrain() -> Terrain {
        Terrain::new(&TerrainDesc { size: 100.0, resolution: 16, height: 5.0, hills: 30.0, seed: 3 })
    }

    #[test]
    fn terrain_normal_matches_finite_differences() {
        let t = terrain();
        let e = 1e-2;
        let mut range = (f32::MAX, f32::MIN);
        for k in 0..400 {
            let (x, z) = ((k % 20) as f32 * 4.9 - 48.0, (k / 20) as f32 * 5.1 - 49.0);
            let dx = (t.height(x + e, z) - t.height(x - e, z)) / (2.0 * e);
            let dz = (t.height(x, z + e) - t.height(x, z - e)) / (2.0 * e);
            let fd = Vec3::new(-dx, 1.0, -dz).normalize();
            let n = t.normal(x, z);
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!(n.dot(fd) > 0.9999, "at ({x}, {z}): {n} vs {fd}");
            let h = t.height(x, z);
            range = (range.0.min(h), range.1.max(h));
        }
        assert!(range.1 - range.0 > 1.0, "hills expected, got {range:?}");
    }

    #[test]
    fn terrain_height_is_continuous_and_deterministic() {
        let t = terrain();
        for k in 0..2000 {
            let x = -50.0 + k as f32 * 0.05;
            let (a, b) = (t.height(x, 0.3 * x), t.height(x + 1e-3, 0.3 * (x + 1e-3)));
            assert!((a - b).abs() < 1e-2, "jump at {x}: {a} -> {b}");
        }
        assert_eq!(t.height(1.5, -2.5), terrain().height(1.5, -2.5));
    }

    #[test]
    fn terrain_mesh_on_surface_and_ccw_from_above() {
        let t = terrain();
        let m = t.mesh();
        assert_eq!(m.positions.len(), 17 * 17);
        assert_eq!(m.indices.len(), 16 * 16 * 6);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert_eq!(p.y, t.height(p.x, p.z));
            assert!(p.x.abs() <= 50.0 + 1e-4 && p.z.abs() <= 50.0 + 1e-4);
            assert!((n.length() - 1.0).abs() < 1e-5);
        }
        for tri in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| m.positions[tri[k] as usize]);
            assert!((b - a).cross(c - a).y > 0.0, "triangle {tri:?} is clockwise");
        }
    }
}
