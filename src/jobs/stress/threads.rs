//! `horde stress threads`: the same frames rendered with lavapipe's thread count set
//! (`LP_NUM_THREADS` = 1, 2, 4, ... up to the cores), each in a child process. The images and
//! the read-back poses (every node's model matrix and every skinned vertex of a sample of
//! instances, by instance number) must be bit-identical across thread counts; the frame times
//! give the scaling curve. A difference fails, with a difference image beside the report.
//!
//! The child is `horde stress threads-child`, hidden: it runs the frames and writes its
//! image, its pose dump and its timings into a folder.

use super::median;
use crate::error::{usage, write_png, Result};
use crate::frame::CullOptions;
use crate::runtime::SceneRun;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct ThreadsPoint {
    pub threads: u32,
    pub frame_median_ms: f64,
    /// frame_median_ms at 1 thread / at this count.
    pub speedup: f64,
    pub image_identical: bool,
    pub poses_identical: bool,
    /// Pixels that differ from the 1-thread image.
    pub differing_pixels: u64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct ThreadsReport {
    pub frames: u32,
    pub instances_dumped: usize,
    pub points: Vec<ThreadsPoint>,
    pub failures: Vec<String>,
}

/// Instances whose poses the child dumps (the first visible ones by instance number).
const DUMP_INSTANCES: usize = 16;

/// The child: `frames` frames of the scene, then the last image, a dump of the poses of the
/// first visible instances and the frame times, into `dir`.
pub fn child(
    run: &mut SceneRun,
    ctx: &std::sync::Arc<crate::gpu::Context>,
    opts: CullOptions,
    w: u32,
    h: u32,
    frames: u32,
    dir: &Path,
) -> Result<()> {
    let mut r = super::scene_renderer(ctx, run, opts, w, h)?;
    r.keep_model_matrices()?;
    let mut times = Vec::new();
    for _ in 0..frames {
        let t0 = Instant::now();
        run.step(&mut r, w, h)?;
        // One frame at a time, so each frame's time is the whole frame on this thread count.
        r.wait_all()?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    write_png(&dir.join("frame.png"), &r.image())?;
    let mut visible = r.visible_instances(0)?;
    visible.sort();
    let mut dump = Vec::new();
    for &(i, _) in visible.iter().take(DUMP_INSTANCES) {
        if let Some(x) = r.read_instance(0, i)? {
            dump.extend_from_slice(&i.to_le_bytes());
            dump.extend_from_slice(&x.lod.to_le_bytes());
            for m in &x.globals {
                dump.extend_from_slice(bytemuck::cast_slice(&m.to_cols_array()));
            }
            dump.extend_from_slice(bytemuck::cast_slice(&x.skinned));
        }
    }
    crate::error::write_atomic(&dir.join("poses.bin"), &dump)?;
    let n = visible.len().min(DUMP_INSTANCES);
    let json = serde_json::json!({ "frame_ms": times, "instances": n });
    crate::error::write_atomic(&dir.join("times.json"), json.to_string().as_bytes())?;
    Ok(())
}

/// Thread counts to try: 1, 2, 4, ... up to the cores (and the cores themselves).
pub fn counts(cores: u32) -> Vec<u32> {
    let mut v = Vec::new();
    let mut k = 1;
    while k < cores {
        v.push(k);
        k *= 2;
    }
    v.push(cores.max(1));
    v
}

/// The parent: one child per thread count, then the comparison.
pub fn threads(child_args: &[String], frames: u32, out_dir: &Path, progress: &dyn Fn(u32)) -> Result<ThreadsReport> {
    let cores = std::thread::available_parallelism().map(|n| n.get() as u32).unwrap_or(1);
    let exe = std::env::current_exe().map_err(|e| usage(format!("cannot find horde's own binary: {e}")))?;
    let mut rep = ThreadsReport { frames, ..Default::default() };
    let mut base: Option<(image::RgbaImage, Vec<u8>, f64)> = None;
    // At least 1 and 2 threads, even on one core (the comparison is the point).
    for k in counts(cores.max(2)) {
        progress(k);
        let dir = out_dir.join(format!("threads-{k}"));
        std::fs::create_dir_all(&dir).map_err(|e| usage(format!("{}: {e}", dir.display())))?;
        let o = std::process::Command::new(&exe)
            .env("LP_NUM_THREADS", k.to_string())
            .args(["stress", "threads-child"])
            .args(child_args)
            .arg("--json")
            .arg(dir.join("unused.json"))
            .arg("--child-dir")
            .arg(&dir)
            .output()
            .map_err(|e| usage(format!("cannot run the child for {k} threads: {e}")))?;
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            rep.failures.push(format!("the child with {k} threads failed: {}", err.trim()));
            break;
        }
        let read = |f: &str| std::fs::read(dir.join(f)).map_err(|e| usage(format!("{}: {e}", dir.join(f).display())));
        let img = image::load_from_memory(&read("frame.png")?).map_err(|e| usage(e.to_string()))?.to_rgba8();
        let poses = read("poses.bin")?;
        let t: serde_json::Value = serde_json::from_slice(&read("times.json")?).map_err(|e| usage(e.to_string()))?;
        rep.instances_dumped = t["instances"].as_u64().unwrap_or(0) as usize;
        let ms: Vec<f64> =
            t["frame_ms"].as_array().map(|a| a.iter().filter_map(|x| x.as_f64()).collect()).unwrap_or_default();
        // The first frame compiles shaders: leave it out of the median.
        let med = median(&mut ms.iter().skip(1).copied().collect::<Vec<_>>());
        let point = match &base {
            None => {
                base = Some((img, poses, med));
                ThreadsPoint {
                    threads: k,
                    frame_median_ms: med,
                    speedup: 1.0,
                    image_identical: true,
                    poses_identical: true,
                    differing_pixels: 0,
                }
            }
            Some((bimg, bposes, bms)) => {
                let differing = bimg.pixels().zip(img.pixels()).filter(|(a, b)| a != b).count() as u64
                    + (bimg.dimensions() != img.dimensions()) as u64;
                let poses_identical = *bposes == poses;
                if differing > 0 {
                    let diff = image::RgbaImage::from_fn(img.width(), img.height(), |x, y| {
                        let (a, b) = (bimg.get_pixel(x, y), img.get_pixel(x, y));
                        let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
                        image::Rgba([d.saturating_mul(8), 0, 0, 255])
                    });
                    let path: PathBuf = out_dir.join(format!("threads-diff-1-vs-{k}.png"));
                    write_png(&path, &diff)?;
                    rep.failures
                        .push(format!("{differing} pixels differ between 1 and {k} threads (see {})", path.display()));
                }
                if !poses_identical {
                    rep.failures.push(format!("read-back poses differ between 1 and {k} threads"));
                }
                ThreadsPoint {
                    threads: k,
                    frame_median_ms: med,
                    speedup: bms / med.max(1e-9),
                    image_identical: differing == 0,
                    poses_identical,
                    differing_pixels: differing,
                }
            }
        };
        rep.points.push(point);
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
    #[test]
    fn thread_counts_double_up_to_the_cores() {
        assert_eq!(super::counts(1), vec![1]);
        assert_eq!(super::counts(2), vec![1, 2]);
        assert_eq!(super::counts(16), vec![1, 2, 4, 8, 16]);
        assert_eq!(super::counts(6), vec![1, 2, 4, 6]);
    }
}
