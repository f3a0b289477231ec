//! `horde stress churn`: renderers, characters and contexts created and destroyed in a loop,
//! varying the resolution and LOD on/off, with memory tracked as in soak, for the time given
//! and at least 96 iterations. Each iteration
//! builds a renderer for the scene's characters (uploading them again), runs two frames and
//! drops it; every fourth iteration also opens a new Vulkan context and shuts it down with the
//! full check (leaks, objects left alive, validation messages).
//!
//! Fails when an iteration leaves a device allocation behind, a context's shutdown is not
//! clean, or host memory grows to new highs: after a warm-up (a quarter, at least 48
//! iterations), in each quarter of the second half its largest RSS minus the largest before
//! it, per iteration of that quarter, the smaller of the two (as soak judges), over 1 MiB. Why so loose: an iteration allocates and frees tens of MiB (the
//! small scene's renderer alone holds 13 MiB), and over 20-second runs here that noise
//! reached 200 KiB per iteration with nothing leaking; what the bound must catch is a leaked
//! renderer, character upload or context, each several MiB. Small leaks of Vulkan objects are
//! caught by the validation layer at each context's shutdown instead.

use super::median;
use crate::frame::CullOptions;
use crate::gpu::{Context, ContextOptions};
use crate::host_memory::resident_bytes;
use crate::runtime::SceneRun;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

pub const HOST_BOUND_BYTES_PER_ITERATION: f64 = 1048576.0;

/// Iterations run at the least (48 of warm-up and 48 judged), whatever `--seconds` says.
pub const MIN_ITERATIONS: u64 = 96;

#[derive(Clone, Debug, Default, Serialize)]
pub struct ChurnReport {
    pub iterations: u64,
    pub contexts: u64,
    pub seconds: f64,
    /// RSS after each iteration, bytes.
    pub host_rss_bytes: Vec<u64>,
    pub second_half_new_high_bytes_per_iteration: f64,
    /// Median time of one iteration, ms.
    pub iteration_median_ms: f64,
    pub failures: Vec<String>,
}

const SIZES: [(u32, u32); 3] = [(64, 36), (160, 90), (320, 180)];

fn one(ctx: &Arc<Context>, run: &mut SceneRun, opts: CullOptions, (w, h): (u32, u32)) -> crate::Result<()> {
    let mut r = super::scene_renderer(ctx, run, opts, w, h)?;
    for _ in 0..2 {
        run.step(&mut r, w, h)?;
    }
    r.wait_all()?;
    Ok(())
}

pub fn churn(
    opts_ctx: &ContextOptions,
    run: &mut SceneRun,
    lod: CullOptions,
    seconds: f64,
    progress: &dyn Fn(f64, String),
) -> crate::Result<ChurnReport> {
    let mut rep = ChurnReport::default();
    let start = Instant::now();
    let mut ctx = Context::new(opts_ctx)?;
    rep.contexts = 1;
    let mut times = Vec::new();
    // At least MIN_ITERATIONS, so that enough are left after the warm-up to judge host
    // memory by, however slow the machine is.
    while start.elapsed().as_secs_f64() < seconds || rep.iterations < MIN_ITERATIONS {
        let i = rep.iterations;
        let t0 = Instant::now();
        let opts = if i % 2 == 0 { lod } else { CullOptions::off() };
        one(&ctx, run, opts, SIZES[i as usize % SIZES.len()])?;
        let live = ctx.live_allocations();
        if live != 0 {
            rep.failures.push(format!("iteration {i}: {live} device allocations left after the renderer was dropped"));
        }
        if i % 4 == 3 {
            let next = Context::new(opts_ctx)?;
            if let Err(e) = Context::finish(std::mem::replace(&mut ctx, next)) {
                rep.failures.push(format!("iteration {i}: context shutdown: {e}"));
            }
            rep.contexts += 1;
        }
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        rep.host_rss_bytes.push(resident_bytes().unwrap_or(0));
        rep.iterations += 1;
        progress(
            start.elapsed().as_secs_f64().min(seconds),
            format!("{} iterations, {} contexts", rep.iterations, rep.contexts),
        );
        if !rep.failures.is_empty() {
            break;
        }
    }
    if let Err(e) = Context::finish(ctx) {
        rep.failures.push(format!("final context shutdown: {e}"));
    }
    rep.seconds = start.elapsed().as_secs_f64();
    rep.iteration_median_ms = median(&mut times);
    judge(&mut rep);
    Ok(rep)
}

pub fn judge(rep: &mut ChurnReport) {
    // The first quarter, and at least the first 48 iterations (12 contexts), warm up: RSS
    // rose by about 50 MiB over the first dozen contexts here and then stayed in a band
    // (caches in Mesa and the validation layer, and malloc's mmap threshold adapting to the
    // large buffers each renderer frees). They are left out.
    let skip = (rep.host_rss_bytes.len() / 4).max(48).min(rep.host_rss_bytes.len());
    let s = &rep.host_rss_bytes[skip..];
    if s.len() < 4 {
        return;
    }
    // As soak judges it: each quarter of the second half, its largest RSS minus the largest
    // before it, per iteration of that quarter; the smaller of the two. A leak sets new highs
    // in both; RSS still settling after the warm-up (here it rose until iteration 70-90 in
    // some runs, at the start commit too) steps up once and fails only the halves test this
    // replaced (it failed two full runs of the stress suite in three, under its parallel load).
    let half = s.len() / 2;
    let quarter = half + (s.len() - half) / 2;
    let max = |v: &[u64]| v.iter().copied().max().unwrap_or(0) as f64;
    let rate = |from: usize, to: usize| (max(&s[from..to]) - max(&s[..from])).max(0.0) / (to - from) as f64;
    rep.second_half_new_high_bytes_per_iteration = rate(half, quarter).min(rate(quarter, s.len()));
    if rep.second_half_new_high_bytes_per_iteration > HOST_BOUND_BYTES_PER_ITERATION {
        rep.failures.push(format!(
            "host memory grows: {:.0} KiB per iteration to new highs over the second half (bound {:.0} KiB)",
            rep.second_half_new_high_bytes_per_iteration / 1024.0,
            HOST_BOUND_BYTES_PER_ITERATION / 1024.0
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn judged(rss: impl Fn(u64) -> u64) -> ChurnReport {
        let mut rep = ChurnReport { host_rss_bytes: (0..96).map(rss).collect(), ..Default::default() };
        judge(&mut rep);
        rep
    }

    #[test]
    fn a_leak_fails_a_settling_step_passes() {
        // A leaked renderer's worth, 4 MiB an iteration: a fail.
        let leak = judged(|i| (150 << 20) + i * (4 << 20));
        assert_eq!(leak.failures.len(), 1, "{:?}", leak.failures);
        // 3 MiB every other iteration (a leak malloc hands out in steps): still a fail.
        assert_eq!(judged(|i| (150 << 20) + (i / 2) * (3 << 20)).failures.len(), 1);
        // One step of 40 MiB anywhere in the second half, flat after it (RSS settling): a pass.
        for at in 48..96 {
            let step = judged(|i| (150 << 20) + if i >= at { 40 << 20 } else { 0 });
            assert!(step.failures.is_empty(), "step at {at}: {:?}", step.failures);
        }
        // A band: a pass.
        assert!(judged(|i| (200 << 20) + (i % 5) * (8 << 20)).failures.is_empty());
    }
}
