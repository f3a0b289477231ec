//! `horde bench`: frames of a crowd of the built-in character, per-pass GPU times
//! (timestamp queries), medians and p95, a JSON report and the last frame as PNG.

use super::render::{frame_constants, grid_scene};
use super::{close_context, open_context, parse_size, pick_clip, GpuArgs};
use crate::error::{usage, write_atomic, write_png, Result};
use crate::frame::{MemoryUse, Renderer, PASS_NAMES};
use crate::gpu::DeviceInfo;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

pub struct BenchArgs {
    pub asset: String,
    pub clip: Option<String>,
    pub instances: u32,
    pub frames: u32,
    pub warmup: u32,
    pub size: String,
    pub json: Option<PathBuf>,
    pub png: Option<PathBuf>,
    pub gpu: GpuArgs,
}

#[derive(Clone, Debug, Serialize)]
pub struct Stats {
    pub median_ms: f64,
    pub p95_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

/// Median, 95th percentile (nearest rank), min and max of a sample.
pub fn stats(xs: &[f64]) -> Stats {
    let mut v = xs.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return Stats {
            median_ms: 0.0,
            p95_ms: 0.0,
            min_ms: 0.0,
            max_ms: 0.0,
        };
    }
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    let p95 = v[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
    Stats {
        median_ms: median,
        p95_ms: p95,
        min_ms: v[0],
        max_ms: v[n - 1],
    }
}

#[derive(Serialize)]
pub struct Report {
    pub device: DeviceInfo,
    pub scene: String,
    pub instances: u32,
    pub frames: u32,
    pub resolution: [u32; 2],
    pub passes: BTreeMap<String, Stats>,
    pub gpu_total: Stats,
    pub frame_wall: Stats,
    pub memory: MemoryUse,
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let (w, h) = parse_size(&a.size)?;
    if a.instances == 0 || a.frames == 0 {
        return Err(usage("--instances and --frames must be at least 1"));
    }
    let model = crate::asset::load(&a.asset)?;
    let clip = pick_clip(&model, a.clip.as_deref())?;
    let aspect = w as f32 / h as f32;
    let duration = clip.map(|c| model.clips[c].duration).unwrap_or(0.0);
    let (mut instances, view) = grid_scene(&model, clip, 0.0, a.instances, aspect);
    let consts = frame_constants(&view, aspect);
    let ctx = open_context(&a.gpu)?;
    let result = (|| {
        let mut r = Renderer::new(&ctx, &model, a.instances, w, h)?;
        let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); PASS_NAMES.len()];
        let (mut totals, mut walls) = (Vec::new(), Vec::new());
        for f in 0..a.warmup + a.frames {
            let t = f as f32 / 30.0;
            for (i, inst) in instances.iter_mut().enumerate() {
                // Each instance its own phase, so the crowd does not move in lock-step.
                let phase = (i as f32 * 0.6180339).fract() * duration;
                inst.set_time(
                    0,
                    if duration > 0.0 {
                        (t + phase) % duration
                    } else {
                        0.0
                    },
                );
            }
            let start = Instant::now();
            let times = r.frame(&consts, &instances, true)?;
            let wall = start.elapsed().as_secs_f64() * 1e3;
            if f >= a.warmup {
                for (p, ms) in per_pass.iter_mut().zip(&times.pass_ms) {
                    p.push(*ms);
                }
                totals.push(times.pass_ms.iter().sum());
                walls.push(wall);
            }
            eprint!("\rframe {}/{}", f + 1, a.warmup + a.frames);
        }
        eprintln!();
        let passes = PASS_NAMES
            .iter()
            .zip(&per_pass)
            .map(|(n, v)| (n.to_string(), stats(v)))
            .collect();
        let report = Report {
            device: ctx.info.clone(),
            scene: a.asset.clone(),
            instances: a.instances,
            frames: a.frames,
            resolution: [w, h],
            passes,
            gpu_total: stats(&totals),
            frame_wall: stats(&walls),
            memory: r.memory.clone(),
        };
        Ok::<_, crate::Error>((report, r.image()))
    })();
    close_context(ctx)?;
    let (report, img) = result?;
    print_table(&report);
    if let Some(p) = &a.json {
        write_atomic(
            p,
            &serde_json::to_vec_pretty(&report).map_err(|e| usage(e.to_string()))?,
        )?;
    }
    if let Some(p) = &a.png {
        write_png(p, &img)?;
    }
    Ok(())
}

fn print_table(r: &Report) {
    println!(
        "device: {} ({} {}), Vulkan {}",
        r.device.name, r.device.driver_name, r.device.driver_info, r.device.api_version
    );
    println!(
        "{} instances of {}, {}x{}, {} frames",
        r.instances, r.scene, r.resolution[0], r.resolution[1], r.frames
    );
    println!(
        "{:<10} {:>10} {:>10} {:>10} {:>10}",
        "pass", "median ms", "p95 ms", "min ms", "max ms"
    );
    let row = |n: &str, s: &Stats| {
        println!(
            "{n:<10} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            s.median_ms, s.p95_ms, s.min_ms, s.max_ms
        )
    };
    for n in PASS_NAMES {
        row(n, &r.passes[n]);
    }
    row("gpu total", &r.gpu_total);
    row("frame wall", &r.frame_wall);
}
