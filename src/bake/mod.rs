//! Normal-map baking: project a high-poly mesh's normals into the tangent space of a low-poly
//! mesh's UV atlas (see [`baker`] for the method and conventions), plus the built-in
//! character's map (`builtin:humanoid-high` onto `builtin:humanoid`) with an on-disk cache,
//! and the job behind `horde bake`.
//!
//! * [`bake_normals`]: any low primitive with UVs against any set of high primitives.
//! * [`bake_builtin_normal_map`] / [`cached_builtin_normal_map`]: the built-in's map.
//! * [`run_bake`]: load two assets (glTF paths or `builtin:...`), bake, write PNGs.

pub mod baker;
pub mod bvh;
mod container;
pub mod impostor;
mod impostor_file;
mod impostor_raster;
pub mod vertex_anim;

pub use baker::{
    bake_normals, decode, tangent_frame, BakeOptions, BakeOutput, BakeStats, AUTO_AO_DISTANCE_FRACTION,
    AUTO_DISTANCE_FRACTION,
};

use crate::asset::{self, AssetError, Model, PaletteEntry, Primitive, Texture, Transform};
use glam::{Mat3, Mat4, Vec3};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// A problem with the meshes or options handed to [`bake_normals`] (no file involved).
    #[error("{0}")]
    Mesh(String),
    #[error(transparent)]
    Asset(#[from] AssetError),
    /// A problem with a named input or output file.
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
}

impl BakeError {
    fn file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        BakeError::File { path: path.into(), msg: msg.into() }
    }
}

/// Bumped whenever the high mesh, the baker or their options change what the built-in map
/// looks like: part of the cache key.
pub const BUILTIN_BAKE_VERSION: u32 = 5;

/// Options the built-in map is baked with (besides its size): rays reach 2 cm (the PN
/// surface plus displacement stays within ~8 mm of the low mesh) and each piece only sees
/// its own high piece (the limbs and the head go into the torso).
fn builtin_options(low: &Primitive, size: u32) -> BakeOptions {
    BakeOptions { size, max_distance: 0.02, parts: Some(asset::builtin_high::part_ids(low)), ..BakeOptions::default() }
}

/// Bake the built-in humanoid's tangent-space normal map at `size` x `size` (no cache).
pub fn bake_builtin_normal_map(size: u32) -> Texture {
    let low = asset::builtin::build_humanoid();
    let high = asset::builtin_high::build_humanoid_high();
    bake_builtin_with(&low, &high, size).expect("the built-ins are valid bake inputs").normal
}

fn bake_builtin_with(low: &Model, high: &Model, size: u32) -> Result<BakeOutput, BakeError> {
    let mut t = bake_normals(&low.primitives[0], &[&high.primitives[0]], &builtin_options(&low.primitives[0], size))?;
    t.normal.name = format!("humanoid-normal-{size}");
    flatten_face(&mut t.normal);
    Ok(t)
}

/// Feed a skeleton to a bake fingerprint: every node's rest TRS and parent, every skin's
/// inverse binds and joints (the part of a model every baked artefact depends on).
pub(crate) fn hash_skeleton(sk: &crate::asset::Skeleton, f: &mut impl FnMut(f32)) {
    for n in &sk.nodes {
        let r = &n.rest;
        r.translation.to_array().into_iter().chain(r.rotation.to_array()).chain(r.scale.to_array()).for_each(&mut *f);
        f(n.parent.map_or(-1.0, |p| p as f32));
    }
    for s in &sk.skins {
        s.inverse_bind.iter().flat_map(|m| m.to_cols_array()).for_each(&mut *f);
        s.joints.iter().for_each(|&j| f(j as f32));
    }
}

/// The model's clips named in `names` (names or `#index`), in that order, each once; a name
/// it does not have is an error listing the clips it has.
pub(crate) fn named_clips(model: &Model, names: &[String]) -> Result<Vec<u32>, BakeError> {
    let mut out = Vec::new();
    for n in names {
        let Some(c) = model.find_clip(n) else {
            let known: Vec<String> = model.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
            return Err(BakeError::Mesh(format!(
                "{}: no clip '{n}' to bake (clips: {})",
                model.source,
                if known.is_empty() { "none".to_string() } else { known.join(", ") }
            )));
        };
        if !out.contains(&(c as u32)) {
            out.push(c as u32);
        }
    }
    Ok(out)
}

/// FNV-1a, 64 bits (stable across runs and Rust versions, unlike `DefaultHasher`).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// Cache folder: `$HORDE_CACHE`, else `target/horde-cache` when `./target` exists, else
/// `~/.cache/horde`, else `horde-cache` in the system temp folder.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("HORDE_CACHE").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    if Path::new("target").is_dir() {
        return PathBuf::from("target").join("horde-cache");
    }
    if let Some(home) = std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(home).join(".cache").join("horde");
    }
    std::env::temp_dir().join("horde-cache")
}

/// The face mask and eyeballs get the flat normal: their shape is all in the low mesh, and
/// their morph targets move it, which a map baked at the rest shape would not follow (it
/// shows as ripples on a closed lid).
fn flatten_face(tex: &mut Texture) {
    let flat = baker::encode(glam::Vec3::Z);
    let (w, h) = (tex.width as usize, tex.height as usize);
    for (rect, paint, _) in asset::builtin::piece_atlas() {
        if !matches!(paint, asset::builtin::Paint::Face | asset::builtin::Paint::Eye) {
            continue;
        }
        // The rectangle and its 2-texel (at 256) padding, which the bake's dilation fills.
        let pad = 2.0 / 256.0;
        let px = |f: f32, n: usize| ((f * n as f32).round() as usize).min(n);
        for y in px(rect[1] - pad, h)..px(rect[3] + pad, h) {
            for x in px(rect[0] - pad, w)..px(rect[2] + pad, w) {
                let o = (y * w + x) * 4;
                tex.rgba[o..o + 4].copy_from_slice(&flat);
            }
        }
    }
}

/// File name of the built-in map of `size` in the cache: keyed by a hash of the generator
/// version, the high mesh's subdivision and the size.
pub fn builtin_cache_name(size: u32) -> String {
    let key = format!("horde-builtin-normal:v{BUILTIN_BAKE_VERSION}:subdiv{}:size{size}", asset::builtin_high::SUBDIV);
    format!("humanoid-normal-{size}-{:016x}.png", fnv1a(key.as_bytes()))
}

/// The built-in humanoid's normal map at `size`, from the cache folder ([`cache_dir`]) when it
/// is there, else baked and stored (PNG, written atomically: temp file + rename). The bake is
/// deterministic, so the file holds the same bytes whoever wrote it.
pub fn cached_builtin_normal_map(size: u32) -> Result<Texture, BakeError> {
    cached_in(&cache_dir(), size, || Ok(bake_builtin_normal_map(size)))
}

fn cached_in(dir: &Path, size: u32, bake: impl FnOnce() -> Result<Texture, BakeError>) -> Result<Texture, BakeError> {
    let path = dir.join(builtin_cache_name(size));
    if let Ok(bytes) = std::fs::read(&path) {
        match image::load_from_memory_with_format(&bytes, image::ImageFormat::Png) {
            Ok(img) if img.width() == size && img.height() == size => {
                return Ok(Texture {
                    name: format!("humanoid-normal-{size}"),
                    width: size,
                    height: size,
                    rgba: img.to_rgba8().into_raw(),
                });
            }
            _ => log::warn!("{}: unreadable cache entry, baking again", path.display()),
        }
    }
    let tex = bake()?;
    let write = std::fs::create_dir_all(dir)
        .map_err(|e| BakeError::file(dir, e.to_string()))
        .and_then(|_| write_png_atomic(&path, &tex));
    if let Err(e) = write {
        // The cache is only a shortcut: the map is still good.
        log::warn!("cannot cache the built-in normal map: {e}");
    }
    Ok(tex)
}

/// PNG bytes of an RGBA8 texture (deterministic).
pub fn png_bytes(tex: &Texture) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    image::write_buffer_with_format(
        &mut std::io::Cursor::new(&mut bytes),
        &tex.rgba,
        tex.width,
        tex.height,
        image::ExtendedColorType::Rgba8,
        image::ImageFormat::Png,
    )
    .map_err(|e| e.to_string())?;
    Ok(bytes)
}

/// Write a texture as PNG through a temporary file in the same folder and a rename.
pub fn write_png_atomic(path: &Path, tex: &Texture) -> Result<(), BakeError> {
    let bytes = png_bytes(tex).map_err(|m| BakeError::file(path, m))?;
    crate::fsio::write_atomic(path, &bytes).map_err(|e| BakeError::File { path: e.path, msg: e.msg })
}

/// Rest-pose (bind) global matrix of every skeleton node.
fn rest_globals(m: &Model) -> Vec<Mat4> {
    let rest: Vec<Transform> = m.skeleton.nodes.iter().map(|n| n.rest).collect();
    let mut g = vec![Mat4::IDENTITY; rest.len()];
    crate::anim::local_to_model(&m.skeleton, &rest, &mut g);
    g
}

/// A primitive in model space: skinned primitives are already (bind pose); a rigid one is
/// moved by its node's rest global transform.
fn model_space(m: &Model, globals: &[Mat4], p: &Primitive) -> Primitive {
    let mut q = p.clone();
    if p.skinned {
        return q;
    }
    let Some(&entry) = p.joints.first().and_then(|j| m.skeleton.palette.get(j[0] as usize)) else {
        return q;
    };
    let node = match entry {
        PaletteEntry::Rigid { node } => node,
        e @ PaletteEntry::Joint { .. } => m.skeleton.palette_node(e),
    } as usize;
    let Some(&g) = globals.get(node) else {
        return q;
    };
    if g == Mat4::IDENTITY {
        return q;
    }
    let lin = Mat3::from_mat4(g);
    let nrm = lin.inverse().transpose();
    for v in &mut q.positions {
        *v = g.transform_point3(*v);
    }
    for n in &mut q.normals {
        *n = (nrm * *n).normalize_or(Vec3::Z);
    }
    let flip = if lin.determinant() < 0.0 { -1.0 } else { 1.0 };
    for t in &mut q.tangents {
        let xyz = (lin * t.truncate()).normalize_or(Vec3::X);
        *t = xyz.extend(t.w * flip);
    }
    q
}

/// What of the low model is baked: the primitives with TEXCOORD_0, merged into one atlas if
/// they all use the same material (so the same textures, the usual one-atlas character),
/// otherwise the first of them only (a warning names the others).
fn low_target(m: &Model) -> Result<Primitive, String> {
    let globals = rest_globals(m);
    let with_uv: Vec<&Primitive> =
        m.primitives.iter().filter(|p| !p.uvs.is_empty() && p.uvs.len() == p.positions.len()).collect();
    let Some(first) = with_uv.first() else {
        return Err("low mesh has no TEXCOORD_0".into());
    };
    if with_uv.iter().all(|p| p.material == first.material) {
        let mut out = Primitive { material: first.material, ..Default::default() };
        for p in &with_uv {
            append(&mut out, &model_space(m, &globals, p));
        }
        return Ok(out);
    }
    log::warn!("{}: primitives with different materials: baking only the first one with TEXCOORD_0", m.source);
    Ok(model_space(m, &globals, first))
}

/// Append `p`'s geometry (positions, normals, tangents, uvs, indices) to `out`.
fn append(out: &mut Primitive, p: &Primitive) {
    let base = out.positions.len() as u32;
    out.positions.extend_from_slice(&p.positions);
    out.normals.extend_from_slice(&p.normals);
    out.uvs.extend_from_slice(&p.uvs);
    out.tangents.extend_from_slice(&p.tangents);
    out.indices.extend(p.indices.iter().map(|&i| i + base));
}

/// Everything of the high model, in model space.
fn high_target(m: &Model) -> Primitive {
    let globals = rest_globals(m);
    let mut out = Primitive::default();
    for p in &m.primitives {
        let q = model_space(m, &globals, p);
        let base = out.positions.len() as u32;
        out.positions.extend_from_slice(&q.positions);
        out.normals.extend_from_slice(&q.normals);
        out.indices.extend(q.indices.iter().map(|&i| i + base));
    }
    out
}

/// The `horde bake` job: bake `high` (every primitive, model space, bind pose) onto the UV
/// atlas of `low` (see [`low_target`] for which primitives), both loaded with
/// [`asset::load`] (a `.glb` / `.gltf` path or `builtin:...`), and write the tangent-space
/// normal map to `out` (PNG, atomically) and, with `ao`, the occlusion map there. A progress
/// bar is drawn on stderr when it is a terminal. `max_distance`: see
/// [`BakeOptions::max_distance`] (default: automatic).
pub fn run_bake(
    high: &str,
    low: &str,
    out: &Path,
    size: u32,
    ao: Option<&Path>,
    max_distance: Option<f32>,
) -> Result<BakeStats, BakeError> {
    if let Some(d) = max_distance.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(BakeError::Mesh(format!("max distance {d} must be a positive number")));
    }
    let high_model = asset::load(high)?;
    let low_model = asset::load(low)?;
    let low_prim = low_target(&low_model).map_err(|m| BakeError::file(low, m))?;
    let high_prim = high_target(&high_model);
    if high_prim.indices.is_empty() {
        return Err(BakeError::file(high, "high mesh has no triangles"));
    }
    let opts = BakeOptions {
        size,
        max_distance: max_distance.unwrap_or(0.0),
        ao: ao.is_some(),
        progress: true,
        ..BakeOptions::default()
    };
    let result = bake_normals(&low_prim, &[&high_prim], &opts).map_err(|e| match e {
        BakeError::Mesh(m) if m.starts_with("high") => BakeError::file(high, m),
        BakeError::Mesh(m) if m.starts_with("low") => BakeError::file(low, m),
        other => other,
    })?;
    write_png_atomic(out, &result.normal)?;
    if let (Some(path), Some(tex)) = (ao, &result.ao) {
        write_png_atomic(path, tex)?;
    }
    Ok(result.stats)
}

#[cfg(test)]
mod impostor_tests;
#[cfg(test)]
mod tests;
