//! Tests of the baker: known answers (sphere onto cube, flat onto flat), padding, the
//! built-in map (hits, determinism, cache) and the CLI job.

use super::baker::encode;
use super::*;
use crate::asset::tangents;
use glam::{Vec2, Vec4};
use std::sync::OnceLock;

fn high_model() -> &'static Model {
    static HIGH: OnceLock<Model> = OnceLock::new();
    HIGH.get_or_init(asset::builtin_high::build_humanoid_high)
}

fn low_model() -> &'static Model {
    static LOW: OnceLock<Model> = OnceLock::new();
    LOW.get_or_init(asset::builtin::build_humanoid)
}

fn px(t: &Texture, x: u32, y: u32) -> [u8; 4] {
    let i = ((y * t.width + x) * 4) as usize;
    [t.rgba[i], t.rgba[i + 1], t.rgba[i + 2], t.rgba[i + 3]]
}

fn close(a: [u8; 4], b: [u8; 4], tol: i32) -> bool {
    a.iter().zip(&b).all(|(x, y)| (*x as i32 - *y as i32).abs() <= tol)
}

const FLAT: [u8; 4] = [128, 128, 255, 255];

/// A primitive from positions, normals, uvs and indices, with MikkTSpace tangents.
fn prim(pos: Vec<Vec3>, nrm: Vec<Vec3>, uvs: Vec<Vec2>, indices: Vec<u32>) -> Primitive {
    let n = pos.len();
    let mut p = Primitive {
        positions: pos,
        normals: nrm,
        uvs,
        indices,
        joints: vec![[0; crate::asset::MAX_INFLUENCES]; n],
        weights: vec![crate::asset::single_weight(); n],
        ..Default::default()
    };
    tangents::generate(&mut p);
    p
}

/// UV sphere of radius 1 with exact (radial) vertex normals.
fn sphere(stacks: usize, slices: usize) -> Primitive {
    let mut pos = Vec::new();
    for i in 0..=stacks {
        let th = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..=slices {
            let ph = std::f32::consts::TAU * j as f32 / slices as f32;
            pos.push(Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()));
        }
    }
    let id = |i: usize, j: usize| (i * (slices + 1) + j) as u32;
    let mut idx = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            idx.extend([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
            idx.extend([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    let uvs = vec![Vec2::ZERO; pos.len()];
    Primitive { normals: pos.clone(), positions: pos, uvs, indices: idx, ..Default::default() }
}

/// One face of the cube test mesh: outward normal, in-plane axes (u x v = normal), UV cell
/// origin, and whether its UVs are mirrored (handedness w = -1).
struct Face {
    n: Vec3,
    u: Vec3,
    v: Vec3,
    cell: Vec2,
    mirrored: bool,
}

const HALF: f32 = 0.8;
const CELL: Vec2 = Vec2::new(1.0 / 3.0, 0.5);
const MARGIN: f32 = 0.03;

fn cube_faces() -> Vec<Face> {
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut faces = Vec::new();
    for (a, &n0) in axes.iter().enumerate() {
        for s in [1.0f32, -1.0] {
            let n = n0 * s;
            let u = axes[(a + 1) % 3];
            let v = n.cross(u);
            let f = faces.len();
            faces.push(Face { n, u, v, cell: Vec2::new((f % 3) as f32, (f / 3) as f32) * CELL, mirrored: s < 0.0 });
        }
    }
    faces
}

/// Local (i, j) in [0, 1]² of a face -> UV.
fn face_uv(f: &Face, i: f32, j: f32) -> Vec2 {
    let i = if f.mirrored { 1.0 - i } else { i };
    f.cell + Vec2::splat(MARGIN) + Vec2::new(i, j) * (CELL - 2.0 * MARGIN)
}

fn cube() -> Primitive {
    let (mut pos, mut nrm, mut uvs, mut idx) = (vec![], vec![], vec![], vec![]);
    for f in cube_faces() {
        let base = pos.len() as u32;
        for (i, j) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            pos.push(f.n * HALF + f.u * ((2.0 * i - 1.0) * HALF) + f.v * ((2.0 * j - 1.0) * HALF));
            nrm.push(f.n);
            uvs.push(face_uv(&f, i, j));
        }
        idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    prim(pos, nrm, uvs, idx)
}

#[test]
fn sphere_onto_cube_matches_analytic_normals() {
    // Tolerance 2 degrees: 8-bit quantisation is at most ~0.4 degree (half a step, 1/255, on
    // each of three components), the 48x96 sphere's facets put the interpolated normal
    // within ~0.2 degree of the radial direction, and the ray meets the facets up to ~0.1%
    // of the radius inside the analytic sphere, shifting the hit point slightly.
    let low = cube();
    let high = sphere(48, 96);
    let size = 64;
    let opts = BakeOptions { size, max_distance: 0.3, padding: 2, ..BakeOptions::default() };
    let out = bake_normals(&low, &[&high], &opts).unwrap();
    assert_eq!(out.normal.width, size);
    let faces = cube_faces();
    let (mut checked, mut misses, mut worst) = (0, 0, 0.0f32);
    for y in 0..size {
        for x in 0..size {
            let uv = (Vec2::new(x as f32, y as f32) + 0.5) / size as f32;
            for (fi, f) in faces.iter().enumerate() {
                let local = (uv - f.cell - Vec2::splat(MARGIN)) / (CELL - 2.0 * MARGIN);
                // Skip the texels nearest the island's edge (shared by two triangles' edges
                // or reached only by dilation).
                let inset = 1.5 / (size as f32 * (CELL.y - 2.0 * MARGIN));
                if local.min_element() < inset || local.max_element() > 1.0 - inset {
                    continue;
                }
                let i = if f.mirrored { 1.0 - local.x } else { local.x };
                let p = f.n * HALF + f.u * ((2.0 * i - 1.0) * HALF) + f.v * ((2.0 * local.y - 1.0) * HALF);
                let r2 = (p - f.n * HALF).length_squared();
                let got = px(&out.normal, x, y);
                if r2 > 1.0 {
                    assert!(close(got, FLAT, 1), "face {fi} texel {x},{y}: {got:?}");
                    misses += 1;
                    continue;
                }
                let h = (1.0 - r2).sqrt();
                if h < 0.55 {
                    continue; // near the 0.3 search limit: may or may not hit
                }
                let hit = p - f.n * (HALF - h);
                let want = hit.normalize();
                let tan: Vec4 = low.tangents[fi * 4];
                // glTF handedness (asset::tangents): UVs whose v grows with the face's +v
                // axis give w = -1, the mirrored faces w = +1.
                assert_eq!(tan.w, if f.mirrored { 1.0 } else { -1.0 }, "face {fi}");
                let (t, b, n) = tangent_frame(f.n, tan);
                let ts = decode(got);
                let obj = (t * ts.x + b * ts.y + n * ts.z).normalize();
                let deg = obj.dot(want).clamp(-1.0, 1.0).acos().to_degrees();
                assert!(deg < 2.0, "face {fi} texel {x},{y}: {deg} degrees off ({obj} vs {want})");
                worst = worst.max(deg);
                checked += 1;
            }
        }
    }
    assert!(checked > 6 * 200, "{checked} texels checked");
    eprintln!("{misses} texels outside the sphere's shadow");
    assert!(out.stats.hits > 0 && out.stats.misses > 0);
    assert_eq!(out.stats.hits + out.stats.misses, out.stats.texels);
    eprintln!("sphere onto cube: {checked} texels, worst {worst:.3} degrees");
}

/// A quad z = `z(x)` over [x0, x1] x [y0, y1] with UV = `uv0 + (x - x0, y - y0) * k`.
fn quad(lo: Vec2, hi: Vec2, z: impl Fn(f32) -> f32, normal: Vec3, uv0: Vec2, k: f32) -> Primitive {
    let corners = [Vec2::new(lo.x, lo.y), Vec2::new(hi.x, lo.y), Vec2::new(hi.x, hi.y), Vec2::new(lo.x, hi.y)];
    let pos = corners.iter().map(|c| Vec3::new(c.x, c.y, z(c.x))).collect();
    let uvs = corners.iter().map(|c| uv0 + (*c - lo) * k).collect();
    prim(pos, vec![normal.normalize(); 4], uvs, vec![0, 1, 2, 0, 2, 3])
}

#[test]
fn flat_high_over_flat_low_bakes_flat() {
    let low = quad(Vec2::ZERO, Vec2::ONE, |_| 0.0, Vec3::Z, Vec2::ZERO, 1.0);
    let high = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |_| 0.01, Vec3::Z, Vec2::ZERO, 1.0);
    let opts = BakeOptions { size: 16, max_distance: 0.05, ..BakeOptions::default() };
    let out = bake_normals(&low, &[&high], &opts).unwrap();
    assert_eq!(out.stats.texels, 256);
    assert_eq!(out.stats.hits, 256);
    for y in 0..16 {
        for x in 0..16 {
            assert!(close(px(&out.normal, x, y), FLAT, 1), "{x},{y}");
        }
    }
    // Below instead of above, and through a cage: the same.
    let below = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |_| -0.01, Vec3::Z, Vec2::ZERO, 1.0);
    let caged = BakeOptions { cage_offset: Some(0.03), ..opts.clone() };
    for (h, o) in [(&below, &opts), (&high, &caged), (&below, &caged)] {
        let out = bake_normals(&low, &[h], o).unwrap();
        assert_eq!(out.stats.hits, 256);
        assert!(out.normal.rgba.chunks(4).all(|p| close([p[0], p[1], p[2], p[3]], FLAT, 1)));
    }
}

#[test]
fn padding_fills_a_border_and_no_more() {
    // Island: UV [0.25, 0.5]^2 at 64 texels = texels 16..32; tilted high plane.
    let size = 64u32;
    let pad = 3;
    let low = quad(Vec2::splat(0.25), Vec2::splat(0.5), |_| 0.0, Vec3::Z, Vec2::splat(0.25), 1.0);
    let slope = 0.3;
    let tilted = Vec3::new(-slope, 0.0, 1.0);
    let high = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |x| slope * (x - 0.375), tilted, Vec2::ZERO, 1.0);
    let opts = BakeOptions { size, max_distance: 0.1, padding: pad, ao: true, ao_rays: 4, ..BakeOptions::default() };
    let out = bake_normals(&low, &[&high], &opts).unwrap();
    assert_eq!(out.stats.texels, 16 * 16);
    assert_eq!(out.stats.hits, 16 * 16);
    let island = px(&out.normal, 20, 20);
    let want = encode(tilted.normalize());
    assert!(close(island, want, 1), "{island:?} vs {want:?}");
    let ao = out.ao.as_ref().expect("ao asked for");
    // A plane occludes nothing above itself.
    assert_eq!(px(ao, 20, 20), [255, 255, 255, 255]);
    for y in 0..size as i32 {
        for x in 0..size as i32 {
            let d = (16 - x).max(x - 31).max(16 - y).max(y - 31).max(0);
            let got = px(&out.normal, x as u32, y as u32);
            if d <= pad as i32 {
                assert!(close(got, want, 1), "{x},{y} (distance {d}): {got:?}");
            } else {
                assert_eq!(got, FLAT, "{x},{y} (distance {d})");
            }
        }
    }
}

#[test]
fn low_without_uvs_is_an_error() {
    let mut low = cube();
    low.uvs.clear();
    let high = sphere(8, 16);
    let err = bake_normals(&low, &[&high], &BakeOptions::default()).unwrap_err();
    assert_eq!(err.to_string(), "low mesh has no TEXCOORD_0");
    let low = cube();
    let err = bake_normals(&low, &[], &BakeOptions::default()).unwrap_err();
    assert_eq!(err.to_string(), "high mesh has no triangles");
}

#[test]
fn ambient_occlusion_in_a_corner() {
    // Low: floor quad; high: the floor plus a wall 0.1 high at x = 0.5 facing -x.
    let low = quad(Vec2::ZERO, Vec2::ONE, |_| 0.0, Vec3::Z, Vec2::ZERO, 1.0);
    let floor = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |_| 0.0, Vec3::Z, Vec2::ZERO, 1.0);
    let wall = prim(
        vec![Vec3::new(0.5, -1.0, 0.0), Vec3::new(0.5, 2.0, 0.0), Vec3::new(0.5, 2.0, 0.1), Vec3::new(0.5, -1.0, 0.1)],
        vec![-Vec3::X; 4],
        vec![Vec2::ZERO; 4],
        vec![0, 1, 2, 0, 2, 3],
    );
    let opts = BakeOptions {
        size: 32,
        max_distance: 0.05,
        ao: true,
        ao_rays: 256,
        ao_distance: 10.0,
        ..BakeOptions::default()
    };
    let out = bake_normals(&low, &[&floor, &wall], &opts).unwrap();
    let ao = out.ao.unwrap();
    let g = |x: u32| px(&ao, x, 16)[0] as f32 / 255.0;
    // Right at the wall (1.6 cm away) about 40% of the cosine-weighted hemisphere is blocked
    // (0.5 * (1 - d / sqrt(d² + h²))); 42 cm away about 1.5%.
    assert!((0.45..0.72).contains(&g(15)), "next to the wall: {}", g(15));
    assert!(g(2) > 0.93, "away from the wall: {}", g(2));
    assert!(out.normal.rgba.chunks(4).all(|p| close([p[0], p[1], p[2], p[3]], FLAT, 1)));
}

#[test]
fn builtin_bake_hits_and_is_deterministic() {
    let (low, high) = (low_model(), high_model());
    let size = 256;
    let a = bake_builtin_with(low, high, size).unwrap();
    let s = a.stats;
    let frac = s.hits as f64 / s.texels as f64;
    eprintln!("built-in at {size}: {s:?} ({:.2}% hits)", frac * 100.0);
    assert!(s.texels > (size * size / 5) as u64, "{s:?}");
    assert!(frac > 0.95, "{s:?}");
    // The detail shows: many texels are far from flat, and blue dominates.
    let bent = a.normal.rgba.chunks(4).filter(|p| !close([p[0], p[1], p[2], p[3]], FLAT, 6)).count();
    assert!(bent as u64 > s.texels / 5, "{bent} bent texels of {}", s.texels);
    let away = a.normal.rgba.chunks(4).filter(|p| p[2] < 128).count();
    assert_eq!(away, 0, "texels with normals facing away");
    let b = bake_builtin_with(low, high, size).unwrap();
    assert_eq!(a.normal.rgba, b.normal.rgba);
    assert_eq!((a.stats.hits, a.stats.texels), (b.stats.hits, b.stats.texels));
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("horde-bake-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn builtin_cache_writes_then_reads_same_bytes() {
    let dir = temp_dir("cache");
    let size = 64;
    let tex = cached_in(&dir, size, || bake_builtin_with(low_model(), high_model(), size).map(|o| o.normal)).unwrap();
    let file = dir.join(builtin_cache_name(size));
    let bytes = std::fs::read(&file).expect("cache file written");
    assert_eq!(bytes, png_bytes(&tex).unwrap());
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "no temporary files left: {names:?}");
    let again = cached_in(&dir, size, || panic!("must come from the cache")).unwrap();
    assert_eq!(again.rgba, tex.rgba);
    assert_eq!((again.width, again.height), (size, size));
    assert_ne!(builtin_cache_name(64), builtin_cache_name(128));
    // A corrupt entry is baked again and replaced.
    std::fs::write(&file, b"not a png").unwrap();
    let fixed = cached_in(&dir, size, || Ok(tex.clone())).unwrap();
    assert_eq!(fixed.rgba, tex.rgba);
    assert_eq!(std::fs::read(&file).unwrap(), bytes);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn run_bake_writes_pngs_and_names_bad_files() {
    let dir = temp_dir("job");
    std::fs::create_dir_all(&dir).unwrap();
    let (out, ao) = (dir.join("n.png"), dir.join("ao.png"));
    let stats = run_bake("builtin:humanoid", "builtin:humanoid", &out, 32, Some(&ao), None).unwrap();
    assert!(stats.texels > 0 && stats.hits as f64 > 0.99 * stats.texels as f64, "{stats:?}");
    for p in [&out, &ao] {
        let img = image::open(p).unwrap();
        assert_eq!((img.width(), img.height()), (32, 32));
    }
    let err = run_bake("missing.glb", "builtin:humanoid", &out, 32, None, None).unwrap_err();
    assert!(err.to_string().contains("missing.glb"), "{err}");
    let err =
        run_bake("builtin:humanoid", "builtin:humanoid", &dir.join("no/such/dir.png"), 8, None, None).unwrap_err();
    assert!(err.to_string().contains("dir.png"), "{err}");
    assert!(!err.to_string().contains('\n'));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn part_matching_skips_other_parts() {
    let low = quad(Vec2::ZERO, Vec2::ONE, |_| 0.0, Vec3::Z, Vec2::ZERO, 1.0);
    let near_tilted = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |_| 0.005, Vec3::new(0.3, 0.0, 1.0), Vec2::ZERO, 1.0);
    let far_flat = quad(Vec2::splat(-1.0), Vec2::splat(2.0), |_| 0.01, Vec3::Z, Vec2::ZERO, 1.0);
    let mut opts = BakeOptions { size: 8, max_distance: 0.05, ..BakeOptions::default() };
    let tilted = encode(Vec3::new(0.3, 0.0, 1.0).normalize());
    let out = bake_normals(&low, &[&near_tilted, &far_flat], &opts).unwrap();
    assert!(close(px(&out.normal, 3, 3), tilted, 1));
    opts.parts = Some((vec![0, 0], vec![1, 1, 0, 0]));
    let out = bake_normals(&low, &[&near_tilted, &far_flat], &opts).unwrap();
    assert_eq!(out.stats.hits, 64);
    assert!(out.normal.rgba.chunks(4).all(|p| close([p[0], p[1], p[2], p[3]], FLAT, 1)));
    opts.parts = Some((vec![0], vec![1, 1, 0, 0]));
    let err = bake_normals(&low, &[&near_tilted, &far_flat], &opts).unwrap_err();
    assert!(err.to_string().starts_with("part ids"), "{err}");
}
