//! The `.hia` file of an impostor atlas (format: [`super::impostor`]'s module doc) and the
//! fingerprint that keys it to a model.

use super::container::{header, open, put_name, put_u32, seal};
use super::impostor::{checked_extent, clip_list, ImpostorOptions};
use super::impostor_raster::SUPERSAMPLE;
use super::{fnv1a, BakeError};
use crate::anim::impostor::{ImpostorAtlas, ImpostorEntry, ImpostorLayout};
use crate::asset::{Model, PaletteEntry};
use glam::Vec3;
use std::path::Path;

const MAGIC: &[u8; 8] = b"HORDEIA\0";
pub const FORMAT_VERSION: u32 = 2;
/// Bumped whenever the baker makes other bytes of the same inputs (rasteriser, texel
/// rules, dilation): part of the fingerprint, so that caches bake again.
pub const BAKER_VERSION: u32 = 2;

/// A stable fingerprint of everything an atlas depends on: the skeleton and skins, the baked
/// clips, the primitives drawn (props left out), their materials and textures, the layout,
/// the clips asked for, the supersampling, the baker and format versions (not the budget, which
/// changes nothing in the bytes).
pub fn fingerprint(model: &Model, o: &ImpostorOptions) -> Result<u64, BakeError> {
    let clips = clip_list(model, &o.clips)?;
    let mut b: Vec<u8> = Vec::new();
    let mut f = |x: f32| b.extend_from_slice(&x.to_bits().to_le_bytes());
    let sk = &model.skeleton;
    super::hash_skeleton(sk, &mut f);
    for e in &sk.palette {
        match *e {
            PaletteEntry::Joint { skin, joint } => [0.0, skin as f32, joint as f32].into_iter().for_each(&mut f),
            PaletteEntry::Rigid { node } => [1.0, node as f32, 0.0].into_iter().for_each(&mut f),
        }
    }
    for &c in &clips {
        let clip = &model.clips[c as usize];
        f(c as f32);
        f(clip.duration);
        for ch in &clip.channels {
            f(ch.node as f32);
            f(ch.path as u32 as f32);
            f(ch.interpolation as u32 as f32);
            ch.times.iter().copied().for_each(&mut f);
            ch.values.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        }
    }
    let mut textures = Vec::new();
    for p in &model.primitives {
        let Some(m) = model.materials.get(p.material) else { continue };
        if m.prop.is_some() {
            continue;
        }
        p.positions.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.normals.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.tangents.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.uvs.iter().flat_map(|v| v.to_array()).for_each(&mut f);
        p.weights.iter().flatten().copied().for_each(&mut f);
        p.joints.iter().flatten().for_each(|&j| f(j as f32));
        p.indices.iter().for_each(|&i| f(i as f32));
        m.base_color.to_array().into_iter().for_each(&mut f);
        f(m.normal_scale);
        f(m.regions as u32 as f32);
        for (role, t) in [(0.0, m.base_color_texture), (1.0, m.normal_texture)] {
            f(role);
            f(t.map_or(-1.0, |t| t as f32));
            textures.extend(t);
        }
    }
    textures.sort_unstable();
    textures.dedup();
    for t in textures.into_iter().filter_map(|t| model.textures.get(t)) {
        f(t.width as f32);
        f(t.height as f32);
        let h = fnv1a(&t.rgba);
        f(f32::from_bits(h as u32));
        f(f32::from_bits((h >> 32) as u32));
    }
    let l = &o.layout;
    [l.yaws, l.phases, l.cell, SUPERSAMPLE].into_iter().for_each(|x| f(x as f32));
    l.pitches.iter().copied().for_each(&mut f);
    f(clips.len() as f32);
    b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    b.extend_from_slice(&BAKER_VERSION.to_le_bytes());
    Ok(fnv1a(&b))
}

/// The file bytes of an atlas with its model key (see the format).
pub fn to_bytes(a: &ImpostorAtlas, key: u64) -> Vec<u8> {
    let mut b = header(MAGIC, FORMAT_VERSION, a.albedo.len() + a.normal.len() + 256);
    let u = put_u32;
    b.extend_from_slice(&key.to_le_bytes());
    let l = &a.layout;
    u(&mut b, l.yaws);
    u(&mut b, l.phases);
    u(&mut b, l.cell);
    u(&mut b, l.pitches.len() as u32);
    l.pitches.iter().for_each(|p| u(&mut b, p.to_bits()));
    a.centre.to_array().into_iter().chain([a.radius]).for_each(|x| u(&mut b, x.to_bits()));
    u(&mut b, a.entries.len() as u32);
    for e in &a.entries {
        put_name(&mut b, &e.name);
        u(&mut b, e.clip.unwrap_or(u32::MAX));
        u(&mut b, e.duration.to_bits());
    }
    u(&mut b, a.width);
    u(&mut b, a.height);
    b.extend_from_slice(&a.albedo);
    b.extend_from_slice(&a.normal);
    seal(b)
}

/// Read an atlas, checking every field: `path` names the file in errors. Returns the atlas
/// and its model key.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<(ImpostorAtlas, u64), BakeError> {
    let bad = |m: String| BakeError::file(path, m);
    let mut r = open(bytes, path, MAGIC, "impostor atlas", FORMAT_VERSION)?;
    let key = r.u64()?;
    let (yaws, phases, cell) = (r.u32()?, r.u32()?, r.u32()?);
    let n_pitches = r.u32()? as usize;
    if n_pitches > r.left() / 4 {
        return Err(bad(format!("{n_pitches} pitches declared, the file is too short for them")));
    }
    let pitches = (0..n_pitches).map(|_| r.f32()).collect::<Result<Vec<f32>, _>>()?;
    let layout = ImpostorLayout { yaws, pitches, phases, cell };
    let centre = Vec3::new(r.f32()?, r.f32()?, r.f32()?);
    let radius = r.f32()?;
    if !(centre.is_finite() && radius.is_finite() && radius > 0.0) {
        return Err(bad(format!("centre {centre} / radius {radius}: must be finite, the radius positive")));
    }
    let n_entries = r.u32()? as usize;
    if n_entries == 0 || n_entries > r.left() / 12 {
        return Err(bad(format!("{n_entries} entries (needs at least the rest pose, and bytes for each)")));
    }
    let mut entries = Vec::new();
    for e in 0..n_entries {
        let name = r.name(&format!("entry {e}"))?;
        let clip = match r.u32()? {
            u32::MAX => None,
            c => Some(c),
        };
        let duration = r.f32()?;
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(bad(format!("entry {e} '{name}': duration {duration} must be a finite number >= 0")));
        }
        entries.push(ImpostorEntry { name, clip, duration });
    }
    if entries.last().is_some_and(|e| e.clip.is_some()) {
        return Err(bad("the last entry must be the rest pose".into()));
    }
    let (width, height) = (r.u32()?, r.u32()?);
    let (w, h) = checked_extent(&layout, n_entries).map_err(bad)?;
    if (width, height) != (w, h) {
        return Err(bad(format!("atlas {width}x{height}, its layout and {n_entries} entries make {w}x{h}")));
    }
    let n = w as usize * h as usize * 4;
    let rest = r.left();
    if rest != 2 * n {
        return Err(bad(format!("{} image bytes declared, {rest} present", 2 * n)));
    }
    let albedo = r.bytes(n)?.to_vec();
    let normal = r.bytes(n)?.to_vec();
    Ok((ImpostorAtlas { layout, centre, radius, entries, width, height, albedo, normal }, key))
}
