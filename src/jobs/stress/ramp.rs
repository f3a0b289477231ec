//! `horde stress ramp`: double the instance count, then bisect, until the frame median
//! crosses `--budget-ms`; report the largest count within budget, the per-pass times there,
//! and the curve. Each point is a fresh scene (the scene's crowds scaled to the count, as
//! `bench --instances` does) run for 2 warm-up and `frames` measured frames with two frames in
//! flight; the frame time is the start-to-start period, as in bench.

use super::median;
use crate::frame::{CullOptions, PASS_NAMES};
use crate::jobs::plot::{line_plot, Series};
use crate::runtime::{set_total_instances, SceneRun};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct RampPoint {
    pub instances: u32,
    pub frame_median_ms: f64,
    /// Median GPU ms per pass.
    pub passes: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RampReport {
    pub budget_ms: f64,
    /// The largest count measured within the budget (0: not even 1 instance fits).
    pub largest_within_budget: u32,
    /// Its point (per-pass times).
    pub at_largest: Option<RampPoint>,
    /// The smallest count measured over the budget.
    pub smallest_over_budget: Option<u32>,
    /// Every point measured, in increasing instance count.
    pub curve: Vec<RampPoint>,
}

/// Measure one count.
fn point(
    ctx: &std::sync::Arc<crate::gpu::Context>,
    base: &crate::crowd::Scene,
    n: u32,
    opts: CullOptions,
    w: u32,
    h: u32,
    frames: u32,
) -> crate::Result<RampPoint> {
    let mut sc = base.clone();
    set_total_instances(&mut sc, n);
    let mut run = SceneRun::new(sc)?;
    run.ik_settings = Some(crate::crowd::foot_ik::IkSettings::default());
    let mut r = super::scene_renderer(ctx, &run, opts, w, h)?;
    let (warmup, mut starts, mut times) = (2u32, Vec::new(), Vec::new());
    for f in 0..warmup + frames {
        starts.push(Instant::now());
        if let Some(t) = run.step(&mut r, w, h)? {
            if f >= warmup + 2 {
                times.push(t);
            }
        }
    }
    times.extend(r.wait_all()?);
    starts.push(Instant::now());
    let periods: Vec<f64> =
        starts.windows(2).skip(warmup as usize).map(|p| (p[1] - p[0]).as_secs_f64() * 1e3).collect();
    let passes = PASS_NAMES
        .iter()
        .enumerate()
        .map(|(i, p)| {
            (p.to_string(), median(&mut times.iter().filter_map(|t| t.pass_ms.get(i).copied()).collect::<Vec<_>>()))
        })
        .collect();
    // The last period drains the pipeline: leave it out, as bench does.
    let steady = &periods[..periods.len().saturating_sub(1).max(1)];
    Ok(RampPoint { instances: run.total_instances(), frame_median_ms: median(&mut steady.to_vec()), passes })
}

#[allow(clippy::too_many_arguments)]
pub fn ramp(
    ctx: &std::sync::Arc<crate::gpu::Context>,
    base: &crate::crowd::Scene,
    opts: CullOptions,
    w: u32,
    h: u32,
    budget_ms: f64,
    frames: u32,
    progress: &dyn Fn(u32, f64),
) -> crate::Result<RampReport> {
    let mut rep = RampReport { budget_ms, ..Default::default() };
    let measure = |n: u32, rep: &mut RampReport| -> crate::Result<bool> {
        let p = point(ctx, base, n, opts, w, h, frames)?;
        progress(n, p.frame_median_ms);
        let within = p.frame_median_ms <= budget_ms;
        if within && n > rep.largest_within_budget {
            rep.largest_within_budget = n;
            rep.at_largest = Some(p.clone());
        }
        if !within {
            rep.smallest_over_budget = Some(rep.smallest_over_budget.map_or(n, |s| s.min(n)));
        }
        rep.curve.push(p);
        Ok(within)
    };
    // Double from 100 until over budget (or 1,000,000, the scene limit).
    let (mut good, mut bad) = (0u32, None);
    let mut n = 100u32;
    loop {
        if measure(n, &mut rep)? {
            good = n;
            if n >= 1_000_000 {
                break;
            }
            n = (n * 2).min(1_000_000);
        } else {
            bad = Some(n);
            break;
        }
    }
    // Bisect to within 1/16 of the count.
    if let Some(mut b) = bad {
        while b - good > (good / 16).max(1) {
            let mid = good + (b - good) / 2;
            if measure(mid, &mut rep)? {
                good = mid;
            } else {
                b = mid;
            }
        }
    }
    rep.curve.sort_by_key(|p| p.instances);
    Ok(rep)
}

pub fn plot(path: &std::path::Path, r: &RampReport, device: &str) -> crate::Result<()> {
    let frame = Series {
        name: "frame (median ms)".into(),
        points: r.curve.iter().map(|p| (p.instances as f64, p.frame_median_ms)).collect(),
    };
    let xmax = r.curve.last().map(|p| p.instances as f64).unwrap_or(1.0);
    let budget =
        Series { name: format!("budget {} ms", r.budget_ms), points: vec![(0.0, r.budget_ms), (xmax, r.budget_ms)] };
    line_plot(path, &format!("horde stress ramp ({device})"), "instances", "milliseconds", &[frame, budget])
}
