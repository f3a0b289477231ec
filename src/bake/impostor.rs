//! Baking animated impostor atlases on the CPU: a character's locomotion clips (and its rest
//! pose) posed through the skeletal CPU oracle at each phase frame and rasterised from every
//! view of an [`ImpostorLayout`], into the atlas [`crate::anim::impostor`] defines (which the
//! impostor draw pass samples); its file format and its cache.
//!
//! Far impostors carry no props: primitives whose material belongs to an attached prop
//! (`Material::prop`) are left out of the bake, and of the bounding sphere. Morph targets are
//! not applied (the skeletal oracle's pose, as `bake-vertex-anim` bakes it). The rasteriser
//! and the texel rules are [`super::impostor_raster`]'s; the file is
//! [`super::impostor_file`]'s.
//!
//! # File format (`.hia`, little-endian)
//!
//! ```text
//! magic      8 bytes  "HORDEIA\0"
//! version    u32      2
//! model key  u64      fingerprint of the model, layout and clips (see `fingerprint`)
//! yaws       u32
//! phases     u32
//! cell       u32
//! pitches    u32      count, then that many f32 (degrees, ascending)
//! centre     f32 x 3
//! radius     f32
//! entries    u32      count (at least 1, the rest pose last)
//! per entry: name_len u32, name (UTF-8, zero-padded to 4 bytes), clip u32 (0xFFFFFFFF:
//!            the rest pose), duration f32
//! width      u32      yaws * cell
//! height     u32      ((entries - 1) * phases + 1) * pitches * cell (the rest pose: 1 frame)
//! albedo     width * height * 4 bytes (RGBA8, rows top to bottom)
//! normal     width * height * 4 bytes (RGBA8)
//! checksum   u64      FNV-1a 64 of every byte before it
//! ```

use super::impostor_raster::{render_cell, CellView, Scene};
use super::{cache_dir, BakeError};
use crate::anim::impostor::{ImpostorAtlas, ImpostorEntry, ImpostorLayout};
use crate::anim::{self, Layer, SkinnedVertices};
use crate::asset::{Model, Transform};
use glam::{Mat4, Vec3};
use rayon::prelude::*;

pub use super::impostor_file::{fingerprint, from_bytes, to_bytes, BAKER_VERSION, FORMAT_VERSION};
pub use super::impostor_raster::SUPERSAMPLE;

/// The largest image side a GPU is sure to take (Vulkan's `maxImageDimension2D` on the
/// devices horde targets).
pub const MAX_DIMENSION: u32 = 16384;

/// The clips baked when none are named, those of them the model has (any case).
pub const LOCOMOTION: [&str; 3] = ["idle", "walk", "run"];

/// What to bake.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpostorOptions {
    pub layout: ImpostorLayout,
    /// Clips by name or `#index`; empty: the model's [`LOCOMOTION`] clips, or every clip
    /// when it has none of them.
    pub clips: Vec<String>,
    /// The most both images may take together, in MiB.
    pub budget_mib: f32,
}

impl Default for ImpostorOptions {
    fn default() -> Self {
        ImpostorOptions { layout: ImpostorLayout::default(), clips: Vec::new(), budget_mib: 64.0 }
    }
}

/// Check a layout: at least one yaw and one phase, cells of 4 texels or more, pitches
/// ascending within [-89, 89] degrees. One-line errors naming the flag.
pub fn validate_layout(l: &ImpostorLayout) -> Result<(), String> {
    if l.yaws < 1 {
        return Err(format!("impostor layout: yaws {} (--yaws) must be at least 1", l.yaws));
    }
    if l.phases < 1 {
        return Err(format!("impostor layout: phases {} (--phases) must be at least 1", l.phases));
    }
    if l.cell < 4 {
        return Err(format!("impostor layout: cell {} (--cell) must be at least 4 texels", l.cell));
    }
    if l.pitches.is_empty() {
        return Err("impostor layout: no pitches (--pitches); give at least one, e.g. 0".into());
    }
    if let Some(p) = l.pitches.iter().find(|p| !(p.is_finite() && (-89.0..=89.0).contains(*p))) {
        return Err(format!("impostor layout: pitch {p} (--pitches) must be a number of degrees within -89 to 89"));
    }
    if l.pitches.windows(2).any(|w| w[1] <= w[0]) {
        let list: Vec<String> = l.pitches.iter().map(|p| p.to_string()).collect();
        return Err(format!("impostor layout: pitches {} (--pitches) must be strictly ascending", list.join(",")));
    }
    Ok(())
}

/// Image width and height of `layout` with `entries` entries, checked against
/// [`MAX_DIMENSION`] (in 64 bits, so that no knob overflows). Errors name the knobs.
pub fn checked_extent(l: &ImpostorLayout, entries: usize) -> Result<(u32, u32), String> {
    validate_layout(l)?;
    let w = l.yaws as u64 * l.cell as u64;
    let h = l.frames(entries) * l.pitches.len() as u64 * l.cell as u64;
    if w > MAX_DIMENSION as u64 {
        return Err(format!(
            "impostor atlas {w} texels wide (yaws {} x cell {}), over the {MAX_DIMENSION} an image may have; lower --yaws or --cell",
            l.yaws, l.cell
        ));
    }
    if h > MAX_DIMENSION as u64 {
        return Err(format!(
            "impostor atlas {h} texels tall ({} clips x phases {} + 1 rest frame, x {} pitches x cell {}), over the {MAX_DIMENSION} an image may have; lower --phases, --cell, the number of --pitches or of --clips",
            entries.saturating_sub(1),
            l.phases,
            l.pitches.len(),
            l.cell
        ));
    }
    Ok((w as u32, h as u32))
}

/// The clips to bake (model clip indices): the named ones (names or `#index`), else the
/// model's [`LOCOMOTION`] clips in the model's order, else every clip.
pub fn clip_list(model: &Model, names: &[String]) -> Result<Vec<u32>, BakeError> {
    if names.is_empty() {
        let is_loco =
            |n: &Option<String>| n.as_deref().is_some_and(|n| LOCOMOTION.iter().any(|l| l.eq_ignore_ascii_case(n)));
        let loco: Vec<u32> =
            (0..model.clips.len() as u32).filter(|&c| is_loco(&model.clips[c as usize].name)).collect();
        return Ok(if loco.is_empty() { (0..model.clips.len() as u32).collect() } else { loco });
    }
    super::named_clips(model, names)
}

/// Everything [`bake`] checks before it poses anything: the layout, the clips, the image
/// size and the budget. Returns the clips and the image extent.
pub fn plan(model: &Model, o: &ImpostorOptions) -> Result<(Vec<u32>, (u32, u32)), BakeError> {
    validate_layout(&o.layout).map_err(BakeError::Mesh)?;
    if !(o.budget_mib.is_finite() && o.budget_mib > 0.0) {
        return Err(BakeError::Mesh(format!(
            "impostor budget {} MiB (--budget-mib) must be a positive number",
            o.budget_mib
        )));
    }
    let clips = clip_list(model, &o.clips)?;
    let (w, h) =
        checked_extent(&o.layout, clips.len() + 1).map_err(|m| BakeError::Mesh(format!("{}: {m}", model.source)))?;
    let bytes = w as u64 * h as u64 * 8;
    if bytes as f64 > o.budget_mib as f64 * 1048576.0 {
        return Err(BakeError::Mesh(format!(
            "{}: the impostor atlas needs {bytes} bytes ({:.1} MiB: {w}x{h} texels, albedo and normal), over the budget of {} MiB; lower --cell, --phases, --yaws, the number of --pitches or --clips, or raise --budget-mib",
            model.source,
            bytes as f64 / 1048576.0,
            o.budget_mib
        )));
    }
    Ok((clips, (w, h)))
}

/// The entries an atlas of `clips` holds: one per clip, then the rest pose.
fn entries(model: &Model, clips: &[u32]) -> Vec<ImpostorEntry> {
    let mut e: Vec<ImpostorEntry> = clips
        .iter()
        .map(|&c| ImpostorEntry {
            name: model.clips[c as usize].label(c as usize),
            clip: Some(c),
            duration: model.clips[c as usize].duration,
        })
        .collect();
    e.push(ImpostorEntry { name: "rest".into(), clip: None, duration: 0.0 });
    e
}

/// The drawn primitives of `scene` posed at `t` of `clip` (None: the rest pose) by the
/// oracle, LBS, exactly as `vertex_anim::bake_with` poses its samples.
fn pose(scene: &Scene, clip: Option<u32>, t: f32) -> Vec<SkinnedVertices> {
    let model = scene.model;
    let skel = &model.skeleton;
    let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
    let mut mats = vec![Mat4::IDENTITY; skel.nodes.len()];
    let mut pal = vec![Mat4::IDENTITY; skel.palette.len()];
    let layers: Vec<Layer> = clip.map(|c| Layer::new(c, t, 1.0)).into_iter().collect();
    anim::sample_blended(skel, &model.clips, &layers, &mut local);
    anim::local_to_model(skel, &local, &mut mats);
    anim::model_to_palette(skel, &mats, Mat4::IDENTITY, &mut pal);
    scene
        .prims
        .iter()
        .map(|&p| {
            let mut out = SkinnedVertices::default();
            anim::skin_primitive(&model.primitives[p], &pal, &mut out);
            out
        })
        .collect()
}

/// Bake `model`'s atlas for `o`. `progress(done, total)` is called after each batch of
/// cells. Parallel over cells (rayon); every cell depends only on its own inputs, so the
/// bytes are the same whatever the thread count.
pub fn bake(
    model: &Model,
    o: &ImpostorOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ImpostorAtlas, BakeError> {
    let (clips, (w, h)) = plan(model, o)?;
    let l = &o.layout;
    let entries = entries(model, &clips);
    let scene = Scene::new(model);
    if scene.prims.iter().all(|&p| model.primitives[p].indices.len() < 3) {
        return Err(BakeError::Mesh(format!(
            "{}: no triangles to bake an impostor of (props are left out)",
            model.source
        )));
    }
    // The rest pose's frames all show its pose at time 0.
    let time = |e: u32, f: u32| match entries[e as usize].clip {
        Some(_) => entries[e as usize].duration * f as f32 / l.phases as f32,
        None => 0.0,
    };
    let posed = |(e, f): (u32, u32)| pose(&scene, entries[e as usize].clip, time(e, f));
    // Poses are made again where they are needed rather than kept (a long layout has
    // thousands): for the sphere, the distinct ones, then each batch's.
    let distinct: Vec<(u32, u32)> = (0..entries.len() as u32)
        .flat_map(|e| (0..if entries[e as usize].clip.is_some() { l.phases } else { 1 }).map(move |f| (e, f)))
        .collect();
    let (centre, radius) = bounding_sphere(&distinct, &posed)
        .ok_or_else(|| BakeError::Mesh(format!("{}: the posed mesh has no finite extent to bake", model.source)))?;
    // Every cell the atlas has: the clips' phase frames, the rest pose's one frame.
    let frames = distinct;
    let mut albedo = vec![0u8; w as usize * h as usize * 4];
    let mut normal = vec![0u8; albedo.len()];
    let per_pose = l.yaws as usize * l.pitches.len();
    let total = frames.len() * per_pose;
    let mut done = 0;
    let texels = (l.cell * l.cell) as usize;
    // Batches of at least 64 cells, so both workers stay busy on small layouts too.
    for batch in frames.chunks((64 / per_pose).max(1)) {
        let poses: Vec<Vec<SkinnedVertices>> = batch.par_iter().map(|&k| posed(k)).collect();
        let jobs: Vec<(u32, u32, usize, usize, u32)> = (0..batch.len())
            .flat_map(|i| (0..l.pitches.len()).flat_map(move |p| (0..l.yaws).map(move |j| (i, p, j))))
            .map(|(i, p, j)| (batch[i].0, batch[i].1, i, p, j))
            .collect();
        let cells: Vec<(Vec<u8>, Vec<u8>)> = jobs
            .par_iter()
            .map(|&(_, _, i, p, j)| {
                let v = CellView::new(l.view_dir(j, p), centre, radius, l.cell);
                let (mut a, mut n) = (vec![0u8; texels * 4], vec![0u8; texels * 4]);
                render_cell(&scene, &poses[i], &v, &mut a, &mut n);
                (a, n)
            })
            .collect();
        for (&(e, f, _, p, j), (a, n)) in jobs.iter().zip(&cells) {
            let (ox, oy) = l.cell_origin(e, f, p, j);
            let row = l.cell as usize * 4;
            for y in 0..l.cell as usize {
                let at = ((oy as usize + y) * w as usize + ox as usize) * 4;
                albedo[at..at + row].copy_from_slice(&a[y * row..(y + 1) * row]);
                normal[at..at + row].copy_from_slice(&n[y * row..(y + 1) * row]);
            }
        }
        done += jobs.len();
        progress(done, total);
    }
    Ok(ImpostorAtlas { layout: l.clone(), centre, radius, entries, width: w, height: h, albedo, normal })
}

/// Centre (of the box) and radius (to the farthest vertex, plus 3 %) of the vertices of the
/// poses `posed` makes of `frames`; None when there are none or they are not finite. (Min
/// and max are exact, so the parallel reduction gives the same sphere in any order.)
fn bounding_sphere(
    frames: &[(u32, u32)],
    posed: &(dyn Fn((u32, u32)) -> Vec<SkinnedVertices> + Sync),
) -> Option<(Vec3, f32)> {
    let points = |k: (u32, u32)| posed(k).into_iter().flat_map(|s| s.positions);
    let (lo, hi) = frames
        .par_iter()
        .map(|&k| points(k).fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p))))
        .reduce(|| (Vec3::INFINITY, Vec3::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let centre = (lo + hi) * 0.5;
    let far = frames
        .par_iter()
        .map(|&k| points(k).map(|p| (p - centre).length()).fold(0.0f32, f32::max))
        .reduce(|| 0.0, f32::max);
    let radius = far * 1.03;
    (centre.is_finite() && radius.is_finite() && radius > 0.0).then_some((centre, radius))
}

/// The model's atlas for `o` from the cache folder ([`cache_dir`]), else baked and stored
/// atomically (the bake time goes to the log).
pub fn cached(model: &Model, o: &ImpostorOptions) -> Result<ImpostorAtlas, BakeError> {
    cached_in(&cache_dir(), model, o)
}

/// [`cached`] in the folder `dir`.
pub(super) fn cached_in(dir: &std::path::Path, model: &Model, o: &ImpostorOptions) -> Result<ImpostorAtlas, BakeError> {
    let key = fingerprint(model, o)?;
    let path = dir.join(format!("impostor-{key:016x}.hia"));
    if let Ok(bytes) = std::fs::read(&path) {
        match from_bytes(&bytes, &path) {
            Ok((atlas, k)) if k == key => return Ok(atlas),
            Ok(_) => log::warn!("{}: cache entry for another key, baking again", path.display()),
            Err(e) => log::warn!("{e}; baking again"),
        }
    }
    let t0 = std::time::Instant::now();
    let atlas = bake(model, o, &mut |_, _| {})?;
    log::info!(
        "baked the impostor atlas of {} ({}x{}, {:.1} MiB) in {:.2} s",
        model.source,
        atlas.width,
        atlas.height,
        atlas.bytes() as f64 / 1048576.0,
        t0.elapsed().as_secs_f64()
    );
    let write = std::fs::create_dir_all(dir)
        .map_err(|e| e.to_string())
        .and_then(|_| crate::fsio::write_atomic(&path, &to_bytes(&atlas, key)).map_err(|e| e.to_string()));
    if let Err(e) = write {
        log::warn!("cannot cache the impostor atlas: {e}");
    }
    Ok(atlas)
}
