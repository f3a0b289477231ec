//! `horde bake-impostors`: an asset's animated impostor atlas (views × phase frames of its
//! locomotion clips, through the CPU oracle and a CPU rasteriser) into a `.hia` file (format:
//! `crate::bake::impostor`), with an optional PNG preview.

use crate::anim::impostor::{oct8_decode, ImpostorAtlas, ImpostorLayout};
use crate::bake::impostor::{self, ImpostorOptions};
use crate::error::{usage, write_atomic, write_png, Result};
use glam::Vec2;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

pub struct BakeImpostorsArgs {
    pub asset: String,
    pub out: PathBuf,
    /// None: the default layout's.
    pub yaws: Option<u32>,
    pub pitches: Option<Vec<f32>>,
    pub phases: Option<u32>,
    pub cell: Option<u32>,
    pub clips: Vec<String>,
    pub budget_mib: Option<f32>,
    pub png: Option<PathBuf>,
}

/// Previews taller than this show the first entry only.
const PREVIEW_MAX_ROWS: u32 = 4096;

pub fn run(a: &BakeImpostorsArgs) -> Result<()> {
    let d = ImpostorOptions::default();
    let layout = ImpostorLayout {
        yaws: a.yaws.unwrap_or(d.layout.yaws),
        pitches: a.pitches.clone().unwrap_or(d.layout.pitches),
        phases: a.phases.unwrap_or(d.layout.phases),
        cell: a.cell.unwrap_or(d.layout.cell),
    };
    impostor::validate_layout(&layout).map_err(usage)?;
    let o = ImpostorOptions { layout, clips: a.clips.clone(), budget_mib: a.budget_mib.unwrap_or(d.budget_mib) };
    if let Some(png) = &a.png {
        if png == &a.out {
            return Err(usage(format!("--png {}: the preview cannot be the atlas file", png.display())));
        }
    }
    // Both folders are checked first, so that a failed preview never leaves the atlas alone.
    for (flag, path) in [("--out", Some(&a.out)), ("--png", a.png.as_ref())] {
        let Some(path) = path else { continue };
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            return Err(usage(format!("{flag} {}: folder {} does not exist", path.display(), dir.display())));
        }
    }
    let model = crate::runtime::load_asset(&a.asset)?;
    // Every check that needs no pose before the bake starts.
    impostor::plan(&model, &o)?;
    let t0 = std::time::Instant::now();
    let pb = ProgressBar::new(1);
    pb.set_style(
        ProgressStyle::with_template("bake {prefix} [{bar:30}] {pos}/{len} cells, {elapsed} elapsed, eta {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    pb.set_prefix(model.source.clone());
    let atlas = impostor::bake(&model, &o, &mut |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    let key = impostor::fingerprint(&model, &o)?;
    let bytes = impostor::to_bytes(&atlas, key);
    let preview = a.png.as_ref().map(|_| preview(&atlas));
    write_atomic(&a.out, &bytes)?;
    let l = &atlas.layout;
    let names: Vec<&str> = atlas.entries.iter().map(|e| e.name.as_str()).collect();
    eprintln!(
        "baked {} entries ({}) of {}: {} cells ({} yaws x {} pitches x {} phases each) of {}x{} texels, atlas {}x{}, {:.1} MiB, in {secs:.2} s -> {}",
        atlas.entries.len(),
        names.join(", "),
        model.source,
        l.frames(atlas.entries.len()) * (l.yaws * l.pitches.len() as u32) as u64,
        l.yaws,
        l.pitches.len(),
        l.phases,
        l.cell,
        l.cell,
        atlas.width,
        atlas.height,
        atlas.bytes() as f64 / 1048576.0,
        a.out.display()
    );
    if let (Some(path), Some((img, first_only))) = (&a.png, preview) {
        write_png(path, &img)?;
        let what = if first_only {
            format!("the first entry ('{}') only: the whole atlas is {} rows", atlas.entries[0].name, atlas.height)
        } else {
            "the whole atlas".to_string()
        };
        eprintln!("preview ({what}): albedo over grey, then the normals -> {}", path.display());
    }
    Ok(())
}

/// The preview image: the albedo atlas over grey, and to its right (after an 8-texel gap)
/// the model-space normals as `n · 0.5 + 0.5` inside the silhouette. Only the first entry's
/// rows when the atlas is taller than [`PREVIEW_MAX_ROWS`] (then the flag is true).
pub fn preview(a: &ImpostorAtlas) -> (image::RgbaImage, bool) {
    let l = &a.layout;
    let entry_rows = l.phases * l.pitches.len() as u32 * l.cell;
    let first_only = a.height > PREVIEW_MAX_ROWS;
    let rows = if first_only { entry_rows } else { a.height };
    let gap = 8;
    let grey = image::Rgba([128, 128, 128, 255]);
    let mut img = image::RgbaImage::from_pixel(a.width * 2 + gap, rows, grey);
    for y in 0..rows {
        for x in 0..a.width {
            let o = ((y * a.width + x) * 4) as usize;
            if a.albedo[o + 3] < 128 {
                continue;
            }
            img.put_pixel(x, y, image::Rgba([a.albedo[o], a.albedo[o + 1], a.albedo[o + 2], 255]));
            let n = oct8_decode(Vec2::new(a.normal[o] as f32, a.normal[o + 1] as f32) / 255.0);
            let c = (n * 0.5 + 0.5) * 255.0;
            img.put_pixel(a.width + gap + x, y, image::Rgba([c.x as u8, c.y as u8, c.z as u8, 255]));
        }
    }
    (img, first_only)
}
