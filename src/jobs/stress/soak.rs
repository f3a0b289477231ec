//! `horde stress soak`: a scene runs for minutes; once a second the host's resident memory,
//! the device memory gpu-allocator holds, the Vulkan objects horde holds, and the frame times
//! are recorded. Memory must not grow.
//!
//! The host criterion is growth to new highs: the largest RSS of the second half minus the
//! largest of the first half, per frame of the second half, at most 4 KiB (the leak test's
//! bound, tests/host_memory.rs). A leak keeps setting new highs; a process that has settled
//! moves within a band (lavapipe's binning memory and malloc's arenas rise and fall by tens of
//! MiB with what is on screen), which a least-squares slope over a few minutes can mistake for
//! growth. The slope is reported too. Device memory must not change at all after the first
//! frame (horde allocates everything up front), and nothing may be left at shutdown.

use super::median;
use crate::frame::CullOptions;
use crate::host_memory::{resident_bytes, slope};
use crate::jobs::plot::{line_plot, Series};
use crate::runtime::SceneRun;
use serde::Serialize;
use std::time::Instant;

/// Host growth allowed over the second half, bytes per frame.
pub const HOST_BOUND_BYTES_PER_FRAME: f64 = 4096.0;

#[derive(Clone, Debug, Serialize)]
pub struct SoakSample {
    /// Seconds since the first frame.
    pub t: f64,
    pub frames: u64,
    pub host_rss_bytes: u64,
    /// Bytes gpu-allocator has handed out (its report), and in how many allocations.
    pub device_bytes: u64,
    pub device_allocations: usize,
    /// Median frame wall time over the last second, ms.
    pub frame_ms: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct SoakReport {
    pub seconds: f64,
    pub frames: u64,
    pub samples: Vec<SoakSample>,
    /// Max RSS of the second half minus max RSS of the first, per second-half frame.
    pub second_half_new_high_bytes_per_frame: f64,
    /// Least-squares slope of RSS against frames over the second half (information only).
    pub second_half_slope_bytes_per_frame: f64,
    pub device_bytes_start: u64,
    pub device_bytes_end: u64,
    /// Descriptor sets and command buffers horde holds (fixed at renderer creation).
    pub descriptor_sets: usize,
    pub command_buffers: usize,
    pub failures: Vec<String>,
}

fn device_use(ctx: &crate::gpu::Context) -> (u64, usize) {
    let r = ctx.allocator().generate_report();
    (r.total_allocated_bytes, r.allocations.len())
}

/// Judge the samples (split out for tests).
pub fn judge(rep: &mut SoakReport) {
    let s = &rep.samples;
    if s.len() < 4 {
        rep.failures.push(format!("only {} samples: run longer (at least 4 seconds)", s.len()));
        return;
    }
    let half = s.len() / 2;
    let (first, second) = (&s[..half], &s[half..]);
    let max = |v: &[SoakSample]| v.iter().map(|x| x.host_rss_bytes).max().unwrap_or(0) as f64;
    let frames = (second.last().unwrap().frames - second[0].frames).max(1) as f64;
    rep.second_half_new_high_bytes_per_frame = (max(second) - max(first)).max(0.0) / frames;
    let per_frame: Vec<u64> = second.iter().map(|x| x.host_rss_bytes).collect();
    let frames_per_sample = frames / (second.len() - 1).max(1) as f64;
    rep.second_half_slope_bytes_per_frame = slope(&per_frame) / frames_per_sample.max(1e-9);
    if rep.second_half_new_high_bytes_per_frame > HOST_BOUND_BYTES_PER_FRAME {
        rep.failures.push(format!(
            "host memory grows: {:.1} KiB/frame to new highs over the second half (bound {:.0} KiB)",
            rep.second_half_new_high_bytes_per_frame / 1024.0,
            HOST_BOUND_BYTES_PER_FRAME / 1024.0
        ));
    }
    if rep.device_bytes_end != rep.device_bytes_start {
        rep.failures.push(format!(
            "device memory changed from {} to {} bytes during the run",
            rep.device_bytes_start, rep.device_bytes_end
        ));
    }
}

pub fn soak(
    ctx: &std::sync::Arc<crate::gpu::Context>,
    run: &mut SceneRun,
    opts: CullOptions,
    w: u32,
    h: u32,
    seconds: f64,
    progress: &dyn Fn(f64, String),
) -> crate::Result<SoakReport> {
    let mut r = super::scene_renderer(ctx, run, opts, w, h)?;
    let mut rep =
        SoakReport { descriptor_sets: r.descriptor_sets(), command_buffers: r.command_buffers(), ..Default::default() };
    let start = Instant::now();
    let (mut next, mut frames, mut last) = (1.0, 0u64, Instant::now());
    let mut times = Vec::new();
    loop {
        run.step(&mut r, w, h)?;
        frames += 1;
        times.push(last.elapsed().as_secs_f64() * 1e3);
        last = Instant::now();
        if frames == 1 {
            rep.device_bytes_start = device_use(ctx).0;
        }
        let t = start.elapsed().as_secs_f64();
        if t >= next {
            let (device_bytes, device_allocations) = device_use(ctx);
            let s = SoakSample {
                t,
                frames,
                host_rss_bytes: resident_bytes().unwrap_or(0),
                device_bytes,
                device_allocations,
                frame_ms: median(&mut times),
            };
            times.clear();
            progress(
                t.min(seconds),
                format!("{:.0} MiB host, {:.1} ms/frame", s.host_rss_bytes as f64 / 1048576.0, s.frame_ms),
            );
            rep.samples.push(s);
            next += 1.0;
        }
        if t >= seconds {
            break;
        }
    }
    r.wait_all()?;
    rep.seconds = start.elapsed().as_secs_f64();
    rep.frames = frames;
    rep.device_bytes_end = device_use(ctx).0;
    judge(&mut rep);
    Ok(rep)
}

/// Host RSS (MiB) and frame time (ms) against time, on one plot.
pub fn plot(path: &std::path::Path, s: &SoakReport, device: &str) -> crate::Result<()> {
    let rss = Series {
        name: "host RSS (MiB)".into(),
        points: s.samples.iter().map(|x| (x.t, x.host_rss_bytes as f64 / 1048576.0)).collect(),
    };
    let dev = Series {
        name: "device memory (MiB)".into(),
        points: s.samples.iter().map(|x| (x.t, x.device_bytes as f64 / 1048576.0)).collect(),
    };
    let ms = Series { name: "frame (ms)".into(), points: s.samples.iter().map(|x| (x.t, x.frame_ms)).collect() };
    line_plot(path, &format!("horde stress soak ({device})"), "seconds", "MiB / ms", &[rss, dev, ms])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(rss: impl Fn(u64) -> u64) -> SoakReport {
        let samples = (0..20)
            .map(|i| SoakSample {
                t: i as f64,
                frames: i * 100,
                host_rss_bytes: rss(i),
                device_bytes: 0,
                device_allocations: 0,
                frame_ms: 10.0,
            })
            .collect();
        SoakReport { samples, ..Default::default() }
    }

    #[test]
    fn a_band_passes_and_a_leak_fails() {
        // Rising and falling by 40 MiB around a plateau: no new highs, a pass.
        let mut band = samples(|i| (400 << 20) + if i % 3 == 0 { 40 << 20 } else { 0 });
        judge(&mut band);
        assert!(band.failures.is_empty(), "{:?}", band.failures);
        // 10 KiB a frame, 100 frames a second: a fail.
        let mut leak = samples(|i| (400 << 20) + i * 100 * 10240);
        judge(&mut leak);
        assert_eq!(leak.failures.len(), 1, "{:?}", leak.failures);
        let g = leak.second_half_new_high_bytes_per_frame;
        assert!(g > 4096.0 && g < 12000.0, "{g}");
        let mut short = samples(|_| 0);
        short.samples.truncate(2);
        judge(&mut short);
        assert!(short.failures[0].contains("samples"));
    }
}
