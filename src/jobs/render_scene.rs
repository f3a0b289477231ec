//! `horde render SCENE.toml --frames N`: a scene over time, as numbered PNGs and/or an
//! animated GIF, through the same runtime the benchmark drives (crowd update, CPU IK,
//! culling and LOD), so layered motion, LOD switches and foot sliding can be judged in
//! motion.

use super::{close_context, open_context, parse_size, GpuArgs};
use crate::error::{usage, write_atomic, write_png, Error, Result};
use crate::frame::Renderer;
use crate::runtime::{load_scene, SceneRun};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

pub struct SceneRenderArgs {
    pub scene: PathBuf,
    pub frames: u32,
    /// Keep every K-th frame (the first always).
    pub every: u32,
    /// Folder for `frame_NNNNN.png` (created if missing).
    pub out: Option<PathBuf>,
    pub gif: Option<PathBuf>,
    /// Overrides the scene's resolution.
    pub size: Option<String>,
    pub ik: bool,
    pub gpu: GpuArgs,
}

/// Largest GIF side: bigger frames are scaled down (GIFs of 1280x720 crowds are slow to
/// encode and huge); the PNGs keep the full size.
const GIF_MAX_SIDE: u32 = 640;

pub fn run(a: &SceneRenderArgs) -> Result<()> {
    if a.frames == 0 || a.every == 0 {
        return Err(usage("--frames and --every must be at least 1"));
    }
    if a.out.is_none() && a.gif.is_none() {
        return Err(usage("render of a scene needs --out DIR (numbered PNGs) and/or --gif OUT.gif"));
    }
    let scene = load_scene(Some(&a.scene))?;
    let (w, h) = match &a.size {
        Some(s) => parse_size(s)?,
        None => (scene.resolution[0], scene.resolution[1]),
    };
    if let Some(g) = &a.gif {
        let dir = g.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            return Err(Error::Output { path: g.clone(), msg: format!("folder {} does not exist", dir.display()) });
        }
    }
    if let Some(d) = &a.out {
        std::fs::create_dir_all(d).map_err(|e| Error::Output { path: d.clone(), msg: e.to_string() })?;
    }
    let dt = scene.time_step;
    let mut run = SceneRun::new(scene)?;
    run.set_view_size(w, h);
    if a.ik {
        run.ik_settings = Some(Default::default());
    }
    let ctx = open_context(&a.gpu)?;
    let kept = (|| {
        let (opts, _, _) = super::bench::LodChoice::default().resolve(&run.scene)?;
        if opts.impostors && opts.lod {
            run.load_impostors()?;
        }
        let mut r = Renderer::with_characters(&ctx, &run.characters(), w, h, opts)?;
        let mesh = run.terrain.mesh();
        r.set_terrain(&mesh.positions, &mesh.normals, &mesh.indices)?;
        let pb = ProgressBar::new(a.frames as u64);
        pb.set_style(
            ProgressStyle::with_template("render [{bar:30}] {pos}/{len} frames, {elapsed} elapsed, eta {eta}")
                .unwrap()
                .progress_chars("=> "),
        );
        let mut gif_frames = Vec::new();
        let mut written = 0;
        for f in 0..a.frames {
            run.step(&mut r, w, h)?;
            if f % a.every == 0 {
                r.wait_all()?;
                let img = r.image();
                if let Some(d) = &a.out {
                    write_png(&d.join(format!("frame_{f:05}.png")), &img)?;
                    written += 1;
                }
                if a.gif.is_some() {
                    gif_frames.push(shrink(img));
                }
            }
            pb.inc(1);
        }
        r.wait_all()?;
        pb.finish_and_clear();
        Ok::<_, Error>((gif_frames, written))
    })();
    close_context(ctx)?;
    let (gif_frames, written) = kept?;
    if let Some(g) = &a.gif {
        let delay_ms = (dt * a.every as f32 * 1000.0).round().max(10.0) as u32;
        write_atomic(g, &encode_gif(g, gif_frames, delay_ms)?)?;
        eprintln!("wrote {} ({} frames, {} ms each)", g.display(), a.frames.div_ceil(a.every), delay_ms);
    }
    if let Some(d) = &a.out {
        eprintln!("wrote {written} frames to {}", d.display());
    }
    Ok(())
}

fn shrink(img: image::RgbaImage) -> image::RgbaImage {
    let (w, h) = img.dimensions();
    let s = (GIF_MAX_SIDE as f32 / w.max(h) as f32).min(1.0);
    if s >= 1.0 {
        return img;
    }
    let (nw, nh) = (((w as f32 * s).round() as u32).max(1), ((h as f32 * s).round() as u32).max(1));
    image::imageops::resize(&img, nw, nh, image::imageops::FilterType::Triangle)
}

fn encode_gif(path: &std::path::Path, frames: Vec<image::RgbaImage>, delay_ms: u32) -> Result<Vec<u8>> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let err = |e: image::ImageError| Error::Output { path: path.to_path_buf(), msg: e.to_string() };
    let mut bytes = Vec::new();
    {
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite).map_err(err)?;
        let delay = image::Delay::from_numer_denom_ms(delay_ms, 1);
        enc.encode_frames(frames.into_iter().map(|f| image::Frame::from_parts(f, 0, 0, delay))).map_err(err)?;
    }
    Ok(bytes)
}
