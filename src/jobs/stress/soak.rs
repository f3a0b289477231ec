//! `horde stress soak`: a scene runs for minutes; four times a second the host's resident memory,
//! the device memory gpu-allocator holds, the Vulkan objects horde holds, and the frame times
//! are recorded. Memory must not grow.
//!
//! The host criterion is sustained growth to new highs. The second half is cut in two quarters;
//! in each, the largest RSS minus the largest of everything before it, per frame of that
//! quarter; the smaller of the two is the rate judged, at most 4 KiB a frame (the leak test's
//! bound, tests/host_memory.rs). A leak keeps setting new highs, in both quarters; a process
//! that has settled moves within a band and reaches its ceiling once. lavapipe's queue thread
//! allocates and frees 5-8 MiB of small blocks every frame (heaptrack, small scene), and the
//! first time that churn lands on untouched pages RSS steps up by ~4 MiB, once, a few hundred
//! frames in; a six-second soak on a slow machine used to see that step in its second half and
//! fail with nothing leaking. A least-squares slope can mistake the same band for growth; it is
//! reported for information. The first second is left out of the judgement (warm-up: its
//! transient highs could hide a leak for seconds). Device memory must not change at all after the first frame (horde
//! allocates everything up front), and nothing may be left at shutdown.
use super::median;
use crate::frame::CullOptions;
use crate::host_memory::{resident_bytes, slope};
use crate::jobs::plot::{line_plot, Series};
use crate::runtime::SceneRun;
use serde::Serialize;
use std::time::Instant;

/// Host growth allowed over the second half, bytes per frame.
pub const HOST_BOUND_BYTES_PER_FRAME: f64 = 4096.0;
/// Seconds between samples: four a second, so each quarter of even a short run has several.
pub const SAMPLE_S: f64 = 0.25;
/// Seconds of warm-up the judge leaves out.
pub const WARMUP_S: f64 = 1.0;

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
    /// Sustained growth to new highs, bytes per frame: for each quarter of the second half, its
    /// largest RSS minus the largest before it, per frame of that quarter; the smaller of the two.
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
    // The first second is warm-up: loading and pipeline builds leave transient highs that a
    // leak would have to climb over before it set a new one (a 6-second run with a 64 KiB a
    // frame leak passed that way), so the reference starts after it.
    let skip = rep.samples.iter().position(|x| x.t >= WARMUP_S).unwrap_or(rep.samples.len());
    let s = &rep.samples[skip..];
    if s.len() < 4 {
        rep.failures.push(format!("only {} samples after warm-up: run longer (at least 3 seconds)", s.len()));
        return;
    }
    let half = s.len() / 2;
    let second = &s[half..];
    let max = |v: &[SoakSample]| v.iter().map(|x| x.host_rss_bytes).max().unwrap_or(0) as f64;
    // The frames a span of samples covers: from the sample before it to its last.
    let frames_to = |from: usize, to: usize| (s[to - 1].frames - s[from - 1].frames).max(1) as f64;
    let quarter = half + (s.len() - half) / 2;
    let rate = |from: usize, to: usize| (max(&s[from..to]) - max(&s[..from])).max(0.0) / frames_to(from, to);
    rep.second_half_new_high_bytes_per_frame = rate(half, quarter).min(rate(quarter, s.len()));
    let frames = (second.last().unwrap().frames - second[0].frames).max(1) as f64;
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
    (seconds, leak_kib): (f64, u32),
    progress: &dyn Fn(f64, String),
) -> crate::Result<SoakReport> {
    let mut r = super::scene_renderer(ctx, run, opts, w, h)?;
    let mut rep =
        SoakReport { descriptor_sets: r.descriptor_sets(), command_buffers: r.command_buffers(), ..Default::default() };
    let start = Instant::now();
    let (mut next, mut frames, mut last) = (SAMPLE_S, 0u64, Instant::now());
    // The test hook: `leak_kib` a frame written (so resident) and never freed, by a thread of
    // its own. Its allocator arena holds nothing else, so every block is fresh memory; from
    // the render thread, blocks were carved from the heap lavapipe's per-frame churn leaves
    // free, and a 64 KiB a frame leak measured anywhere from 0 to 60 KiB a frame.
    // The render thread waits for each frame's block to be written, so a loaded machine that
    // starves the thread cannot leave part of the leak for after the run (a run beside three
    // builds measured 112 KiB a frame of a 256 KiB leak with a queue instead).
    let leaker = (leak_kib > 0).then(|| {
        let (tx, rx) = std::sync::mpsc::channel::<usize>();
        let (done_tx, done) = std::sync::mpsc::channel::<()>();
        std::thread::spawn(move || {
            while let Ok(n) = rx.recv() {
                std::hint::black_box(Vec::leak(vec![1u8; n]));
                if done_tx.send(()).is_err() {
                    break;
                }
            }
        });
        (tx, done)
    });
    let mut times = Vec::new();
    loop {
        run.step(&mut r, w, h)?;
        if let Some((tx, done)) = &leaker {
            if tx.send(leak_kib as usize * 1024).is_ok() {
                let _ = done.recv();
            }
        }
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
            next += SAMPLE_S;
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
        // One step of 4 MiB in the second half, flat after it (lavapipe's churn reaching new
        // pages once): a pass, wherever in the second half the step falls.
        for at in 10..20 {
            let mut step = samples(|i| (150 << 20) + if i >= at { 4 << 20 } else { 0 });
            judge(&mut step);
            assert!(step.failures.is_empty(), "step at {at}: {:?}", step.failures);
        }
        // A leak that sets new highs in steps (malloc growing its heap 1 MiB at a time, every
        // other second) still fails.
        let mut steps = samples(|i| (400 << 20) + (i / 2) * (1 << 20));
        judge(&mut steps);
        assert_eq!(steps.failures.len(), 1, "{:?}", steps.failures);
        // A transient high in the warm-up second does not hide a leak after it.
        let mut hidden = samples(|i| if i == 0 { 900 << 20 } else { (400 << 20) + i * 100 * 10240 });
        judge(&mut hidden);
        assert_eq!(hidden.failures.len(), 1, "{:?}", hidden.failures);
        let mut short = samples(|_| 0);
        short.samples.truncate(3);
        judge(&mut short);
        assert!(short.failures[0].contains("samples"));
    }
}
