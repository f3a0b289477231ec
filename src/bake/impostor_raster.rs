//! The CPU rasteriser behind [`super::impostor`]: one cell of an impostor atlas from one
//! skinned pose, seen along one view direction (the conventions are
//! [`crate::anim::impostor`]'s).
//!
//! Orthographic along `−d` over the square `[−radius, radius]²` of the view plane about the
//! centre, [`SUPERSAMPLE`]² samples per texel on a regular grid. Every triangle is drawn,
//! back faces too (a closed mesh shows its front faces anyway), with a z-buffer keeping the
//! point nearest the camera (largest `d · (p − centre)`; on a tie, the earlier triangle).
//! Each covered sample is then shaded once: base colour (material factor × base texture,
//! bilinear, REPEAT, in linear light), the shading normal (interpolated skinned normal with
//! the tangent-space normal map applied exactly as `mapped_normal` in shaders/draw.wgsl) and
//! the region code (the base texture's alpha at the nearest texel, as draw.wgsl reads it).
//!
//! A texel averages its covered samples (albedo in linear light, normals summed and
//! normalised), keeps its nearest sample's depth and its samples' majority region code, and
//! stores the fraction of its samples covered as `a` (0..255), so that the filtered coverage
//! against 1/2 traces the silhouette between texel centres. Texels with no covered sample
//! are then grown into from their covered neighbours, ring by ring, until the cell is full
//! (each takes the mean of its already filled 8-neighbours, so it carries the nearest
//! covered texels' values); they keep `a = 0` and region 0.

use crate::anim::impostor::{depth_encode, oct8_encode, view_basis};
use crate::anim::SkinnedVertices;
use crate::asset::{Material, Model, Texture};
use glam::{Vec2, Vec3, Vec4};

/// Samples per texel side.
pub const SUPERSAMPLE: u32 = 4;

/// A texture decoded once for sampling: rgb as the shader's sampler returns it (linear light
/// for a base texture, `rgb · 2 − 1` for a normal map) and the raw alpha.
pub(super) struct Image {
    w: u32,
    h: u32,
    rgb: Vec<Vec3>,
    alpha: Vec<u8>,
}

fn srgb_decode_table() -> [f32; 256] {
    std::array::from_fn(|i| crate::asset::srgb_to_linear(Vec3::splat(i as f32 / 255.0)).x)
}

/// Linear light in [0, 1] to an 8-bit sRGB value.
pub(super) fn srgb_encode(x: f32) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let s = if x <= 0.003_130_8 { x * 12.92 } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round().clamp(0.0, 255.0) as u8
}

impl Image {
    /// A base-colour texture (sRGB texels).
    pub(super) fn base(t: &Texture) -> Option<Image> {
        let lut = srgb_decode_table();
        Image::decode(t, |c| lut[c as usize])
    }

    /// A tangent-space normal map (UNORM texels).
    pub(super) fn normal(t: &Texture) -> Option<Image> {
        Image::decode(t, |c| c as f32 / 255.0 * 2.0 - 1.0)
    }

    fn decode(t: &Texture, f: impl Fn(u8) -> f32) -> Option<Image> {
        let n = t.width as usize * t.height as usize;
        if n == 0 || t.rgba.len() != n * 4 {
            return None;
        }
        let px = t.rgba.chunks_exact(4);
        Some(Image {
            w: t.width,
            h: t.height,
            rgb: px.clone().map(|p| Vec3::new(f(p[0]), f(p[1]), f(p[2]))).collect(),
            alpha: px.map(|p| p[3]).collect(),
        })
    }

    /// Bilinear rgb at `uv`, wrapping (REPEAT), texel centres at half-integers.
    fn bilinear(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.w as i64, self.h as i64);
        let x = uv.x * self.w as f32 - 0.5;
        let y = uv.y * self.h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (fx, fy) = (if fx.is_finite() { fx } else { 0.0 }, if fy.is_finite() { fy } else { 0.0 });
        let at = |i: i64, j: i64| self.rgb[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize];
        let (i, j) = (x0 as i64, y0 as i64);
        let top = at(i, j).lerp(at(i + 1, j), fx);
        let bottom = at(i, j + 1).lerp(at(i + 1, j + 1), fx);
        top.lerp(bottom, fy)
    }

    /// Alpha of the nearest texel, clamped to the edge (draw.wgsl's region lookup).
    fn nearest_alpha(&self, uv: Vec2) -> u8 {
        let x = ((uv.x * self.w as f32).floor() as i64).clamp(0, self.w as i64 - 1);
        let y = ((uv.y * self.h as f32).floor() as i64).clamp(0, self.h as i64 - 1);
        self.alpha[(y * self.w as i64 + x) as usize]
    }
}

/// A base texture's region alpha as its canonical code: 0 none, 64 / 128 / 191 / 255 for
/// regions 1-4 (the draw pass reads `round(a · 4) − 1`).
fn region_code(a: u8) -> u8 {
    [0, 64, 128, 191, 255][(a as f32 / 255.0 * 4.0).round() as usize]
}

/// What is drawn of a model: its primitives without props, their materials and decoded
/// textures.
pub(super) struct Scene<'a> {
    pub model: &'a Model,
    /// Indices into `model.primitives`.
    pub prims: Vec<usize>,
    base: Vec<Option<Image>>,
    normal: Vec<Option<Image>>,
    default_material: Material,
}

impl<'a> Scene<'a> {
    /// The primitives whose material is not a prop's, with their textures decoded.
    pub(super) fn new(model: &'a Model) -> Scene<'a> {
        let is_prop = |p: &crate::asset::Primitive| model.materials.get(p.material).is_some_and(|m| m.prop.is_some());
        let prims: Vec<usize> = (0..model.primitives.len()).filter(|&i| !is_prop(&model.primitives[i])).collect();
        let mut base: Vec<Option<Image>> = (0..model.textures.len()).map(|_| None).collect();
        let mut normal: Vec<Option<Image>> = (0..model.textures.len()).map(|_| None).collect();
        for &i in &prims {
            let Some(m) = model.materials.get(model.primitives[i].material) else { continue };
            if let Some(t) = m.base_color_texture.filter(|&t| t < base.len() && base[t].is_none()) {
                base[t] = Image::base(&model.textures[t]);
            }
            if let Some(t) = m.normal_texture.filter(|&t| t < normal.len() && normal[t].is_none()) {
                normal[t] = Image::normal(&model.textures[t]);
            }
        }
        Scene { model, prims, base, normal, default_material: Material::default() }
    }

    fn material(&self, prim: usize) -> &Material {
        self.model.materials.get(self.model.primitives[prim].material).unwrap_or(&self.default_material)
    }
}

/// One view of a cell: direction towards the camera, its image plane, the square it covers.
#[derive(Clone, Copy, Debug)]
pub struct CellView {
    pub d: Vec3,
    pub r: Vec3,
    pub u: Vec3,
    pub centre: Vec3,
    pub radius: f32,
    pub cell: u32,
}

impl CellView {
    pub fn new(d: Vec3, centre: Vec3, radius: f32, cell: u32) -> CellView {
        let (r, u) = view_basis(d);
        CellView { d, r, u, centre, radius, cell }
    }

    /// A model-space point in texel units of the cell (x right, y down, the square spans
    /// `0..cell` on both) and its depth towards the camera.
    pub fn project(&self, p: Vec3) -> Vec3 {
        let q = p - self.centre;
        let s = 0.5 * self.cell as f32;
        Vec3::new((q.dot(self.r) / self.radius + 1.0) * s, (1.0 - q.dot(self.u) / self.radius) * s, q.dot(self.d))
    }
}

/// The nearest surface at one sample: depth, which triangle, barycentrics of its 2nd and 3rd
/// corners.
#[derive(Clone, Copy)]
struct Hit {
    depth: f32,
    surf: u32,
    tri: u32,
    l1: f32,
    l2: f32,
}

const NO_HIT: Hit = Hit { depth: f32::NEG_INFINITY, surf: u32::MAX, tri: 0, l1: 0.0, l2: 0.0 };

/// Draw every triangle of `pose` (one [`SkinnedVertices`] per `scene.prims`) into a z-buffer
/// of `(cell · SUPERSAMPLE)²` samples.
fn rasterise(scene: &Scene, pose: &[SkinnedVertices], v: &CellView) -> Vec<Hit> {
    let n = (v.cell * SUPERSAMPLE) as usize;
    let mut hits = vec![NO_HIT; n * n];
    let mut proj: Vec<Vec3> = Vec::new();
    for (s, (&pi, sv)) in scene.prims.iter().zip(pose).enumerate() {
        proj.clear();
        proj.extend(sv.positions.iter().map(|&p| {
            let t = v.project(p);
            Vec3::new(t.x * SUPERSAMPLE as f32, t.y * SUPERSAMPLE as f32, t.z)
        }));
        for (t, tri) in scene.model.primitives[pi].indices.chunks_exact(3).enumerate() {
            let (Some(&a), Some(&b), Some(&c)) =
                (proj.get(tri[0] as usize), proj.get(tri[1] as usize), proj.get(tri[2] as usize))
            else {
                continue;
            };
            let area = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            if area.is_nan() || area.abs() <= 1e-12 {
                continue;
            }
            let sign = area.signum();
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            // Samples (i + ½, j + ½) inside the box.
            let first = |x: f32| ((x - 0.5).ceil().max(0.0) as usize).min(n);
            let last = |x: f32| (((x - 0.5).floor() + 1.0).max(0.0) as usize).min(n);
            for j in first(lo.y)..last(hi.y) {
                let py = j as f32 + 0.5;
                for i in first(lo.x)..last(hi.x) {
                    let px = i as f32 + 0.5;
                    let w0 = ((c.x - b.x) * (py - b.y) - (c.y - b.y) * (px - b.x)) * sign;
                    let w1 = ((a.x - c.x) * (py - c.y) - (a.y - c.y) * (px - c.x)) * sign;
                    let w2 = ((b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)) * sign;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let (l1, l2) = (w1 * sign / area, w2 * sign / area);
                    let z = a.z + (b.z - a.z) * l1 + (c.z - a.z) * l2;
                    let h = &mut hits[j * n + i];
                    if z > h.depth {
                        *h = Hit { depth: z, surf: s as u32, tri: t as u32, l1, l2 };
                    }
                }
            }
        }
    }
    hits
}

/// One shaded sample: linear albedo, model-space shading normal, region code.
struct Shaded {
    albedo: Vec3,
    normal: Vec3,
    region: u8,
}

fn shade(scene: &Scene, pose: &[SkinnedVertices], h: &Hit) -> Shaded {
    let pi = scene.prims[h.surf as usize];
    let prim = &scene.model.primitives[pi];
    let sv = &pose[h.surf as usize];
    let t = h.tri as usize * 3;
    let (i0, i1, i2) = (prim.indices[t] as usize, prim.indices[t + 1] as usize, prim.indices[t + 2] as usize);
    let l0 = 1.0 - h.l1 - h.l2;
    let lerp3 = |a: Vec3, b: Vec3, c: Vec3| a * l0 + b * h.l1 + c * h.l2;
    let uv = match (prim.uvs.get(i0), prim.uvs.get(i1), prim.uvs.get(i2)) {
        (Some(&a), Some(&b), Some(&c)) => a * l0 + b * h.l1 + c * h.l2,
        _ => Vec2::ZERO,
    };
    let n = lerp3(sv.normals[i0], sv.normals[i1], sv.normals[i2]);
    let m = scene.material(pi);
    let base_img = m.base_color_texture.and_then(|i| scene.base.get(i)).and_then(Option::as_ref);
    let mut albedo = m.base_color.truncate();
    if let Some(img) = base_img {
        albedo *= img.bilinear(uv);
    }
    let normal = match m.normal_texture.and_then(|i| scene.normal.get(i)).and_then(Option::as_ref) {
        Some(img) => {
            let tg: Vec4 = sv.tangents[i0] * l0 + sv.tangents[i1] * h.l1 + sv.tangents[i2] * h.l2;
            let (tt, b, nn) = super::baker::tangent_frame(n, tg);
            let mut tn = img.bilinear(uv);
            tn.x *= m.normal_scale;
            tn.y *= m.normal_scale;
            (tt * tn.x + b * tn.y + nn * tn.z).normalize_or(nn)
        }
        None => n.normalize_or(Vec3::Z),
    };
    let region = match base_img {
        Some(img) if m.regions => region_code(img.nearest_alpha(uv)),
        _ => 0,
    };
    Shaded { albedo, normal, region }
}

/// Render one cell: `albedo` and `normal` get `cell²` RGBA8 texels each, row-major from the
/// top-left (the atlas's texel formats).
pub(super) fn render_cell(scene: &Scene, pose: &[SkinnedVertices], v: &CellView, albedo: &mut [u8], normal: &mut [u8]) {
    let cell = v.cell as usize;
    let ss = SUPERSAMPLE as usize;
    let n = cell * ss;
    let hits = rasterise(scene, pose, v);
    let texels = cell * cell;
    let mut col = vec![Vec3::ZERO; texels];
    let mut nrm = vec![Vec3::ZERO; texels];
    let mut dep = vec![0f32; texels];
    let mut filled = vec![false; texels];
    let mut cover = vec![0f32; texels];
    let mut region = vec![0u8; texels];
    for ty in 0..cell {
        for tx in 0..cell {
            let (mut count, mut c, mut nsum, mut best) = (0usize, Vec3::ZERO, Vec3::ZERO, None::<(f32, Vec3, u8)>);
            let mut votes = [0u32; 5];
            for sy in 0..ss {
                for sx in 0..ss {
                    let h = &hits[(ty * ss + sy) * n + tx * ss + sx];
                    if h.surf == u32::MAX {
                        continue;
                    }
                    let s = shade(scene, pose, h);
                    count += 1;
                    c += s.albedo;
                    nsum += s.normal;
                    votes[(s.region as f32 / 255.0 * 4.0).round() as usize] += 1;
                    if best.is_none_or(|b| h.depth > b.0) {
                        best = Some((h.depth, s.normal, s.region));
                    }
                }
            }
            let Some((depth, near_normal, near_region)) = best else { continue };
            let k = ty * cell + tx;
            filled[k] = true;
            col[k] = c / count as f32;
            nrm[k] = nsum.normalize_or(near_normal);
            dep[k] = depth;
            cover[k] = count as f32 / (ss * ss) as f32;
            {
                // The majority code; a tie goes to the nearest sample's code if it is among
                // the tied, else to the lowest tied code.
                let top = *votes.iter().max().unwrap();
                let near = (near_region as f32 / 255.0 * 4.0).round() as usize;
                let code = if votes[near] == top { near } else { votes.iter().position(|&x| x == top).unwrap() };
                region[k] = [0, 64, 128, 191, 255][code];
            }
        }
    }
    dilate(cell, &mut filled, &mut col, &mut nrm, &mut dep, v.d);
    for k in 0..texels {
        let a = (cover[k] * 255.0).round() as u8;
        albedo[k * 4..k * 4 + 4].copy_from_slice(&[
            srgb_encode(col[k].x),
            srgb_encode(col[k].y),
            srgb_encode(col[k].z),
            a,
        ]);
        let e = oct8_encode(nrm[k]);
        normal[k * 4..k * 4 + 4].copy_from_slice(&[e[0], e[1], depth_encode(dep[k], v.radius), region[k]]);
    }
}

/// Fill the texels not `filled` from their filled 8-neighbours, one ring per pass, until
/// every texel is filled (a cell with nothing in it gets black, facing the camera, depth 0).
fn dilate(cell: usize, filled: &mut [bool], col: &mut [Vec3], nrm: &mut [Vec3], dep: &mut [f32], d: Vec3) {
    if !filled.iter().any(|&f| f) {
        nrm.iter_mut().for_each(|n| *n = d);
        return;
    }
    let mut todo: Vec<usize> = (0..filled.len()).filter(|&k| !filled[k]).collect();
    let mut ring: Vec<(usize, Vec3, Vec3, f32)> = Vec::new();
    while !todo.is_empty() {
        ring.clear();
        for &k in &todo {
            let (x, y) = ((k % cell) as i64, (k / cell) as i64);
            let (mut m, mut c, mut nn, mut dd) = (0.0f32, Vec3::ZERO, Vec3::ZERO, 0.0f32);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (a, b) = (x + dx, y + dy);
                if a < 0 || b < 0 || a >= cell as i64 || b >= cell as i64 {
                    continue;
                }
                let o = b as usize * cell + a as usize;
                if filled[o] {
                    m += 1.0;
                    c += col[o];
                    nn += nrm[o];
                    dd += dep[o];
                }
            }
            if m > 0.0 {
                ring.push((k, c / m, nn.normalize_or(d), dd / m));
            }
        }
        for &(k, c, nn, dd) in &ring {
            filled[k] = true;
            col[k] = c;
            nrm[k] = nn;
            dep[k] = dd;
        }
        todo.retain(|&k| !filled[k]);
    }
}
