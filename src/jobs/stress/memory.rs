//! `horde stress memory`: running out of device memory. Three ways in, each of which must end
//! cleanly (no crash, no allocation left behind, no validation message):
//!
//! 1. **Allocation failure at the N-th allocation** (a test hook in `gpu::Context`): a
//!    renderer for the scene is built and runs a frame while allocation N fails, for N over
//!    every allocation the build makes (or 48 spread over them). Each must fail with a
//!    one-line out-of-memory error, and leave no live allocation behind.
//! 2. **A pool too small** for every instance at LOD0: the frame must degrade (coarser LODs,
//!    instances dropped) and say so.
//! 3. **More instances than the budget allows**: refused before anything is allocated, with
//!    the message `bench` gives.

use super::super::bench::check_memory;
use crate::frame::{lod_histogram, CullOptions, Renderer};
use crate::gpu::GpuError;
use crate::runtime::{set_total_instances, SceneRun};
use serde::Serialize;
use std::sync::Arc;

#[derive(Clone, Debug, Serialize)]
pub struct MemoryCase {
    pub what: String,
    /// What happened: the error, or what degraded.
    pub outcome: String,
    pub clean: bool,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct MemoryReport {
    /// Buffers and images one renderer of the scene allocates, terrain included.
    pub allocations_per_renderer: u64,
    /// The allocation numbers made to fail.
    pub failure_points: Vec<u64>,
    pub cases: Vec<MemoryCase>,
    pub failures: Vec<String>,
}

/// Build a renderer with terrain and run one frame.
fn build_and_run(
    ctx: &Arc<crate::gpu::Context>,
    run: &mut SceneRun,
    opts: CullOptions,
    w: u32,
    h: u32,
) -> crate::Result<Renderer> {
    let mut r = super::scene_renderer(ctx, run, opts, w, h)?;
    run.step(&mut r, w, h)?;
    r.wait_all()?;
    Ok(r)
}

/// The allocation numbers to fail: all of 1..=k when few, else 48 spread over them (the
/// first and the last included).
pub fn failure_points(k: u64) -> Vec<u64> {
    if k <= 64 {
        return (1..=k).collect();
    }
    let mut v: Vec<u64> = (0..48).map(|i| 1 + i * (k - 1) / 47).collect();
    v.dedup();
    v
}

pub fn memory(
    ctx: &Arc<crate::gpu::Context>,
    run: &mut SceneRun,
    base: &crate::crowd::Scene,
    opts: CullOptions,
    w: u32,
    h: u32,
    progress: &dyn Fn(String),
) -> crate::Result<MemoryReport> {
    let mut rep = MemoryReport::default();
    let validation_before = ctx.validation_messages().len();
    // How many allocations a renderer makes.
    let before = ctx.fail_allocation_after(0);
    drop(build_and_run(ctx, run, opts, w, h)?);
    rep.allocations_per_renderer = ctx.fail_allocation_after(0) - before;
    // 1. Fail the N-th allocation.
    rep.failure_points = failure_points(rep.allocations_per_renderer);
    for &n in &rep.failure_points {
        progress(format!("allocation {n} of {} fails", rep.allocations_per_renderer));
        ctx.fail_allocation_after(n);
        let r =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| build_and_run(ctx, run, opts, w, h).map(drop)));
        ctx.fail_allocation_after(0);
        let live = ctx.live_allocations();
        let (outcome, clean) = match r {
            Err(_) => ("panicked".to_string(), false),
            Ok(Ok(())) => ("ran although an allocation failed".to_string(), false),
            Ok(Err(crate::Error::Gpu(e @ GpuError::Alloc { .. }))) => {
                let msg = e.to_string();
                (msg.clone(), live == 0 && !msg.contains('\n'))
            }
            Ok(Err(e)) => (format!("unexpected error: {e}"), false),
        };
        let what = format!("allocation {n} of {} fails", rep.allocations_per_renderer);
        if !clean {
            rep.failures.push(format!("{what}: {outcome} ({live} allocations left)"));
        } else if live != 0 {
            rep.failures.push(format!("{what}: {live} allocations left behind"));
        }
        rep.cases.push(MemoryCase { what, outcome, clean: clean && live == 0 });
    }
    // 2. A pool a quarter of what every instance at LOD0 needs.
    let lod0: u64 = run.models.iter().zip(&run.crowds).map(|(m, c)| m.vertex_count() as u64 * c.len() as u64).sum();
    // Thresholds of 0 px: every visible instance wants LOD0.
    let short = CullOptions { pool_vertices: Some((lod0 / 4).max(1)), lod_px: Some([0.0, 0.0, 0.0]), ..opts };
    progress("a pool a quarter of LOD0's needs".into());
    let mut r = build_and_run(ctx, run, short, w, h)?;
    run.step(&mut r, w, h)?;
    let t = r.wait_all()?.pop().unwrap_or_default();
    drop(r);
    let (mut demoted, mut dropped) = (0, 0);
    for c in &t.counters {
        let (_, _, d, x) = lod_histogram(c);
        demoted += d;
        dropped += x;
    }
    let degraded = demoted + dropped > 0;
    let outcome = format!("{demoted} instances drawn at a coarser LOD, {dropped} not drawn, frame completed");
    if degraded {
        eprintln!("warning: skinned-vertex pool short ({} of {lod0} vertices): {outcome}", lod0 / 4);
    } else {
        rep.failures.push(format!("a quarter-size pool did not degrade anything: {outcome}"));
    }
    rep.cases.push(MemoryCase { what: "pool at a quarter of every instance at LOD0".into(), outcome, clean: degraded });
    // 3. Ten times the instances, under a budget of half what they need: refused before
    // anything is allocated.
    let mut big = base.clone();
    let total: u32 = big.crowds.iter().map(|c| c.count).sum();
    set_total_instances(&mut big, total.saturating_mul(10).min(1_000_000));
    let big_run = SceneRun::new(big)?;
    let limit = ctx.device_limits.storage_buffer_bytes();
    let need = crate::frame::estimate_memory(&big_run.characters(), w, h, &opts, limit)?;
    let budget_mib = (need.total() >> 21).max(1);
    let live = ctx.live_allocations();
    let outcome = match check_memory(ctx, &big_run, w, h, Some(budget_mib), &opts) {
        Ok(_) => None,
        Err(e) => Some(e.to_string()),
    };
    let clean = outcome.as_ref().is_some_and(|m| m.contains("--memory-budget")) && ctx.live_allocations() == live;
    if !clean {
        rep.failures.push(format!("10x instances over a {budget_mib} MiB budget: {outcome:?}"));
    }
    rep.cases.push(MemoryCase {
        what: format!("{} instances under a {budget_mib} MiB budget", big_run.total_instances()),
        outcome: outcome.unwrap_or_else(|| "accepted".into()),
        clean,
    });
    let v = ctx.validation_messages();
    if v.len() > validation_before {
        rep.failures.push(format!(
            "{} validation messages, first: {}",
            v.len() - validation_before,
            v[validation_before]
        ));
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
    #[test]
    fn failure_points_cover_small_builds_and_spread_over_large_ones() {
        assert_eq!(super::failure_points(5), vec![1, 2, 3, 4, 5]);
        let v = super::failure_points(500);
        assert_eq!((v.len(), v[0], *v.last().unwrap()), (48, 1, 500));
    }
}
