//! `horde stress MODE`: stress tests of the Vulkan driver as a product. Each mode writes a
//! JSON report and prints a one-line verdict, `PASS: ...` or `FAIL: reason`; the command
//! exits 0 on pass and 1 on fail. Validation is on unless `--no-validate`, and any
//! validation message, leaked allocation or leaked Vulkan object fails the run.
//!
//! Modes: `verify` (GPU results against the CPU oracle under load), `soak` (memory and frame
//! time over minutes), `threads` (bit-identical across lavapipe thread counts), `ramp` (the
//! most instances within a frame budget), `memory` (out of device memory), `churn` (create
//! and destroy in a loop), `chaos` (random scenes) and `all`; one file each.

mod chaos;
mod churn;
mod memory;
mod ramp;
mod soak;
mod threads;
mod verify;

pub use chaos::{ChaosReport, ChaosRun};
pub use churn::ChurnReport;
pub use memory::{MemoryCase, MemoryReport};
pub use ramp::{RampPoint, RampReport};
pub use soak::{SoakReport, SoakSample};
pub use threads::{ThreadsPoint, ThreadsReport};
pub use verify::{Mismatch, VerifyReport};

use super::{parse_size, GpuArgs};
use crate::error::{usage, write_atomic, Result};
use crate::gpu::{Context, ContextOptions};
use crate::runtime::{load_scene, scene_label, SceneRun};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StressMode {
    Verify,
    Soak,
    Threads,
    Ramp,
    Memory,
    Churn,
    Chaos,
    All,
    /// The child process of `threads` (not for users).
    #[value(hide = true)]
    ThreadsChild,
}

pub struct StressArgs {
    pub mode: StressMode,
    pub scene: Option<PathBuf>,
    /// soak: how long (default 10 minutes); `seconds` wins when given.
    pub minutes: Option<f64>,
    pub seconds: Option<f64>,
    pub seed: u64,
    pub json: PathBuf,
    pub plot: Option<PathBuf>,
    /// verify: check every K-th frame, `sample` instances each time, for `frames` frames.
    pub every: u32,
    pub sample: usize,
    pub frames: Option<u32>,
    pub size: Option<String>,
    /// chaos: how many random scenes (seeds seed, seed + 1, ...).
    pub runs: u32,
    /// ramp: the frame-time budget, ms.
    pub budget_ms: f64,
    /// LOD thresholds in projected pixels (None: derived, as in bench).
    pub lod_px: Option<[f32; 3]>,
    pub validate: bool,
    /// Test hook: corrupt one palette word on the GPU (verify must fail).
    pub corrupt_palette: bool,
    /// Test hook: soak leaks this many KiB of touched host memory a frame (soak must fail).
    pub leak_kib: u32,
    /// threads-child: where to write the image, poses and times.
    pub child_dir: Option<PathBuf>,
    pub gpu: GpuArgs,
}

/// The random samples' generator (seeded, so a run can be replayed).
pub use crate::crowd::rng::Rng;

/// A renderer for the scene's characters with its terrain: what every mode draws with.
pub fn scene_renderer(
    ctx: &std::sync::Arc<Context>,
    run: &SceneRun,
    opts: crate::frame::CullOptions,
    w: u32,
    h: u32,
) -> Result<crate::frame::Renderer> {
    let mut r = crate::frame::Renderer::with_characters(ctx, &run.characters(), w, h, opts)?;
    let mesh = run.terrain.mesh();
    r.set_terrain(&mesh.positions, &mesh.normals, &mesh.indices)?;
    Ok(r)
}

/// Median of a sample (the upper one of the middle two for an even count; 0 when empty).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

#[derive(Serialize)]
pub struct StressReport {
    pub horde_version: &'static str,
    pub mode: StressMode,
    /// "PASS" or "FAIL".
    pub verdict: &'static str,
    /// Why it failed, or what passed.
    pub reason: String,
    pub device: String,
    pub driver: String,
    pub scene: String,
    pub resolution: [u32; 2],
    pub instances: u32,
    pub validation: bool,
    pub seed: u64,
    pub verify: Option<VerifyReport>,
    pub soak: Option<SoakReport>,
    pub threads: Option<ThreadsReport>,
    pub ramp: Option<RampReport>,
    pub memory: Option<MemoryReport>,
    pub churn: Option<ChurnReport>,
    pub chaos: Option<ChaosReport>,
}

fn progress_bar(total: u64, what: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(total);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}, {elapsed} elapsed")
            .unwrap()
            .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// Run one mode; returns whether it passed (the verdict has been printed and the report
/// written either way).
pub fn run(a: &StressArgs) -> Result<bool> {
    let scene = load_scene(a.scene.as_deref())?;
    let label = scene_label(a.scene.as_deref());
    let (w, h) = match &a.size {
        Some(s) => parse_size(s)?,
        None => (scene.resolution[0], scene.resolution[1]),
    };
    if a.every == 0 || a.sample == 0 {
        return Err(usage("--every and --sample must be at least 1"));
    }
    let seconds = a.seconds.or(a.minutes.map(|m| m * 60.0)).unwrap_or(600.0);
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(usage(format!("--minutes/--seconds: {seconds} is not a positive duration")));
    }
    let choice = super::bench::LodChoice { lod_px: a.lod_px, ..Default::default() };
    let (cull, _, _) = choice.resolve(&scene)?;
    let frames = a.frames.unwrap_or(scene.frames.max(30));
    if a.mode == StressMode::Threads {
        return run_threads(a, &label, w, h, frames);
    }
    if a.mode == StressMode::All {
        return run_all(a, seconds);
    }
    let base = scene.clone();
    let mut run = SceneRun::new(scene)?;
    run.set_view_size(w, h);
    run.ik_settings = Some(crate::crowd::foot_ik::IkSettings::default());
    let opts = ContextOptions { validate: a.validate, ..ContextOptions::from_env(a.gpu.device.clone(), a.validate) };
    if a.mode == StressMode::Churn {
        return run_churn(a, &opts, &mut run, cull, &label, seconds);
    }
    let ctx = Context::new(&opts)?;
    let (info, validation) = (ctx.info.clone(), ctx.validation_enabled);
    if a.mode == StressMode::ThreadsChild {
        let dir = a.child_dir.as_deref().ok_or_else(|| usage("threads-child needs --child-dir"))?;
        let r = threads::child(&mut run, &ctx, cull, w, h, frames, dir);
        Context::finish(ctx)?;
        return r.map(|_| true);
    }
    let outcome = match a.mode {
        StressMode::Verify => {
            let pb = progress_bar(frames as u64, "verify");
            let s = verify::VerifySettings {
                frames,
                every: a.every,
                sample: a.sample,
                seed: a.seed,
                width: w,
                height: h,
                corrupt_palette: a.corrupt_palette,
            };
            let r = verify::verify(&ctx, &mut run, cull, &s, &|f| pb.set_position(f as u64));
            pb.finish_and_clear();
            r.map(|v| (Some(v), None, None, None, None))
        }
        StressMode::Soak => {
            let pb = progress_bar(seconds.ceil() as u64, "soak");
            let r = soak::soak(&ctx, &mut run, cull, w, h, (seconds, a.leak_kib), &|s, msg| {
                pb.set_position(s as u64);
                pb.set_message(msg);
            });
            pb.finish_and_clear();
            r.map(|s| (None, Some(s), None, None, None))
        }
        StressMode::Ramp => {
            if !(a.budget_ms.is_finite() && a.budget_ms > 0.0) {
                return Err(usage(format!("--budget-ms {}: must be a positive number of ms", a.budget_ms)));
            }
            let pb = progress_bar(0, "ramp");
            let r = ramp::ramp(&ctx, &base, cull, w, h, a.budget_ms, a.frames.unwrap_or(5).max(2), &|n, ms| {
                pb.set_message(format!("{n} instances: {ms:.1} ms"))
            });
            pb.finish_and_clear();
            r.map(|r| (None, None, Some(r), None, None))
        }
        StressMode::Memory => {
            let pb = progress_bar(0, "memory");
            let r = memory::memory(&ctx, &mut run, &base, cull, w, h, &|m| pb.set_message(m));
            pb.finish_and_clear();
            r.map(|m| (None, None, None, Some(m), None))
        }
        StressMode::Chaos => {
            let pb = progress_bar(a.runs as u64, "chaos");
            let dir = a.json.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
            let r = chaos::chaos(&ctx, a.seed, a.runs.max(1), dir, &|k| pb.set_position(k as u64));
            pb.finish_and_clear();
            r.map(|c| (None, None, None, None, Some(c)))
        }
        StressMode::Threads | StressMode::ThreadsChild | StressMode::Churn | StressMode::All => {
            unreachable!("handled above")
        }
    };
    // Shutdown is part of the verdict: leaks and validation messages fail the run.
    let shutdown = Context::finish(ctx);
    let (verify, soak, ramp, memory, chaos) = outcome?;
    let mut fail = Vec::new();
    if let Err(e) = &shutdown {
        fail.push(format!("shutdown: {e}"));
    }
    let mut pass_what = String::new();
    if let Some(v) = &verify {
        if v.mismatch_count > 0 {
            let m = &v.mismatches[0];
            fail.push(format!(
                "{} mismatches against the oracle; first: frame {}, character {}, instance {}, LOD{}, {} (error {:.3e}, tolerance {:.3e})",
                v.mismatch_count, m.frame, m.character, m.instance, m.lod, m.what, m.error, m.tolerance
            ));
        } else if v.instances_checked == 0 {
            fail.push("no instance was visible to check".into());
        }
        pass_what = format!(
            "{} instances checked on {} frames (LOD0..3: {:?}, {} with IK), {} vertices, all within tolerance",
            v.instances_checked, v.checks, v.per_lod, v.with_ik, v.vertices_checked
        );
    }
    if let Some(s) = &soak {
        fail.extend(s.failures.iter().cloned());
        pass_what = format!(
            "{} frames in {:.0} s; host memory {:+.1} KiB/frame over the second half (bound {:.0}), device memory flat at {:.1} MiB",
            s.frames,
            s.seconds,
            s.second_half_new_high_bytes_per_frame / 1024.0,
            soak::HOST_BOUND_BYTES_PER_FRAME / 1024.0,
            s.device_bytes_end as f64 / 1048576.0
        );
        if let Some(p) = &a.plot {
            soak::plot(p, s, &info.name)?;
        }
    }
    if let Some(r) = &ramp {
        let at = r.at_largest.as_ref();
        pass_what = format!(
            "largest within {} ms: {} instances (frame {:.1} ms; over budget at {}); {} points",
            r.budget_ms,
            r.largest_within_budget,
            at.map(|p| p.frame_median_ms).unwrap_or(0.0),
            r.smallest_over_budget.map(|n| n.to_string()).unwrap_or_else(|| "none measured".into()),
            r.curve.len()
        );
        if let Some(p) = &a.plot {
            ramp::plot(p, r, &info.name)?;
        }
    }
    if let Some(m) = &memory {
        fail.extend(m.failures.iter().cloned());
        pass_what = format!(
            "{} allocation failures out of {} allocations each ended in a clean error with nothing left allocated; a quarter-size pool degraded ({}); {} was refused before allocating",
            m.failure_points.len(),
            m.allocations_per_renderer,
            m.cases.iter().rev().nth(1).map(|c| c.outcome.as_str()).unwrap_or(""),
            m.cases.last().map(|c| c.what.as_str()).unwrap_or("")
        );
    }
    if let Some(c) = &chaos {
        fail.extend(c.failures.iter().cloned());
        let checked: u64 = c.runs.iter().map(|r| r.instances_checked).sum();
        pass_what = format!(
            "{} random scenes (seeds {}..{}), {} instances checked against the oracle, no mismatch",
            c.runs.len(),
            a.seed,
            a.seed + c.runs.len() as u64 - 1,
            checked
        );
    }
    let passed = fail.is_empty();
    let reason = if passed { pass_what } else { fail.join("; ") };
    let report = StressReport {
        horde_version: env!("CARGO_PKG_VERSION"),
        mode: a.mode,
        verdict: if passed { "PASS" } else { "FAIL" },
        reason: reason.clone(),
        device: info.name.clone(),
        driver: format!("{} {}", info.driver_name, info.driver_info),
        scene: label,
        resolution: [w, h],
        instances: run.total_instances(),
        validation,
        seed: a.seed,
        verify,
        soak,
        threads: None,
        ramp,
        memory,
        churn: None,
        chaos,
    };
    finish_report(a, report)
}

impl StressReport {
    /// A report for `a` with its verdict and no mode's section filled in.
    fn new(a: &StressArgs, passed: bool, reason: String, scene: &str, resolution: [u32; 2], instances: u32) -> Self {
        StressReport {
            horde_version: env!("CARGO_PKG_VERSION"),
            mode: a.mode,
            verdict: if passed { "PASS" } else { "FAIL" },
            reason,
            device: String::new(),
            driver: String::new(),
            scene: scene.to_string(),
            resolution,
            instances,
            validation: a.validate,
            seed: a.seed,
            verify: None,
            soak: None,
            threads: None,
            ramp: None,
            memory: None,
            churn: None,
            chaos: None,
        }
    }
}

fn finish_report(a: &StressArgs, report: StressReport) -> Result<bool> {
    write_atomic(&a.json, &serde_json::to_vec_pretty(&report).map_err(|e| usage(e.to_string()))?)?;
    println!("{}: {}", report.verdict, report.reason);
    Ok(report.verdict == "PASS")
}

/// `threads`: children do the GPU work (each opens its own device with its LP_NUM_THREADS).
fn run_threads(a: &StressArgs, label: &str, w: u32, h: u32, frames: u32) -> Result<bool> {
    let mut args: Vec<String> = Vec::new();
    if let Some(s) = &a.scene {
        args.push(s.display().to_string());
    }
    args.extend(["--frames".into(), frames.to_string(), "--size".into(), format!("{w}x{h}")]);
    if let Some(p) = a.lod_px {
        args.extend(["--lod-px".into(), format!("{},{},{}", p[0], p[1], p[2])]);
    }
    if !a.validate {
        args.push("--no-validate".into());
    }
    if let Some(d) = &a.gpu.device {
        args.splice(0..0, ["--device".to_string(), d.clone()]);
    }
    // Children's files go beside the report.
    let out = a.json.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new(".")).to_path_buf();
    let dir = out.join(format!(
        "{}-threads",
        a.json.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "stress".into())
    ));
    let pb = progress_bar(
        threads::counts(std::thread::available_parallelism().map(|n| n.get() as u32).unwrap_or(1)).len() as u64,
        "threads",
    );
    let rep = threads::threads(&args, frames, &dir, &|k| pb.set_message(format!("LP_NUM_THREADS={k}")));
    pb.finish_and_clear();
    let rep = rep?;
    let passed = rep.failures.is_empty() && !rep.points.is_empty();
    let curve: Vec<String> = rep
        .points
        .iter()
        .map(|p| {
            format!(
                "{} thread{}: {:.1} ms ({:.2}x)",
                p.threads,
                if p.threads == 1 { "" } else { "s" },
                p.frame_median_ms,
                p.speedup
            )
        })
        .collect();
    let reason = if passed {
        format!(
            "images and poses of {} instances bit-identical across thread counts; {}",
            rep.instances_dumped,
            curve.join(", ")
        )
    } else {
        rep.failures.join("; ")
    };
    let report = StressReport { threads: Some(rep), ..StressReport::new(a, passed, reason, label, [w, h], 0) };
    finish_report(a, report)
}

/// `churn`: it opens and closes its own contexts.
fn run_churn(
    a: &StressArgs,
    opts: &ContextOptions,
    run: &mut SceneRun,
    cull: crate::frame::CullOptions,
    label: &str,
    seconds: f64,
) -> Result<bool> {
    let pb = progress_bar(seconds.ceil() as u64, "churn");
    let rep = churn::churn(opts, run, cull, seconds, &|s, m| {
        pb.set_position(s as u64);
        pb.set_message(m);
    });
    pb.finish_and_clear();
    let rep = rep?;
    let passed = rep.failures.is_empty();
    let reason = if passed {
        format!(
            "{} renderers and {} contexts created and destroyed in {:.0} s ({:.0} ms each), nothing left behind; host memory {:+.1} KiB per iteration to new highs (bound {:.0})",
            rep.iterations,
            rep.contexts,
            rep.seconds,
            rep.iteration_median_ms,
            rep.second_half_new_high_bytes_per_iteration / 1024.0,
            churn::HOST_BOUND_BYTES_PER_ITERATION / 1024.0
        )
    } else {
        rep.failures.join("; ")
    };
    let report =
        StressReport { churn: Some(rep), ..StressReport::new(a, passed, reason, label, [0, 0], run.total_instances()) };
    finish_report(a, report)
}

/// `all`: every mode, one after the other in child processes, shortened to fit `seconds`
/// (soak 40 % of it, churn 30 %; the others are short by their own settings). Each child's
/// report is written beside this one as NAME-MODE.json; the verdict is PASS when all passed.
fn run_all(a: &StressArgs, seconds: f64) -> Result<bool> {
    let exe = std::env::current_exe().map_err(|e| usage(format!("cannot find horde's own binary: {e}")))?;
    let stem = a.json.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "stress".into());
    let dir = a.json.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new(".")).to_path_buf();
    let soak = format!("{:.0}", (seconds * 0.4).max(5.0));
    let churn = format!("{:.0}", (seconds * 0.3).max(20.0));
    let modes: Vec<(&str, Vec<String>)> = vec![
        ("verify", vec!["--frames".into(), "30".into()]),
        ("soak", vec!["--seconds".into(), soak]),
        ("threads", vec!["--frames".into(), "6".into()]),
        ("ramp", vec!["--frames".into(), "3".into()]),
        ("memory", vec![]),
        ("churn", vec!["--seconds".into(), churn]),
        ("chaos", vec!["--runs".into(), "5".into(), "--seed".into(), a.seed.to_string()]),
    ];
    let mut results = Vec::new();
    let pb = progress_bar(modes.len() as u64, "all");
    for (k, (mode, extra)) in modes.iter().enumerate() {
        pb.set_message(mode.to_string());
        pb.set_position(k as u64);
        let json = dir.join(format!("{stem}-{mode}.json"));
        let mut cmd = std::process::Command::new(&exe);
        if let Some(d) = &a.gpu.device {
            cmd.args(["--device", d]);
        }
        cmd.args(["stress", mode]);
        // chaos makes its own scenes; the others run the given one.
        if let (Some(s), false) = (&a.scene, *mode == "chaos") {
            cmd.arg(s);
        }
        if let Some(sz) = a.size.as_ref().filter(|_| *mode != "chaos") {
            cmd.args(["--size", sz]);
        }
        if !a.validate {
            cmd.arg("--no-validate");
        }
        cmd.args(extra).arg("--json").arg(&json);
        let o = cmd.output().map_err(|e| usage(format!("cannot run stress {mode}: {e}")))?;
        let out = String::from_utf8_lossy(&o.stdout);
        let verdict = out.lines().last().unwrap_or("").to_string();
        let line = if verdict.starts_with("PASS") || verdict.starts_with("FAIL") {
            verdict
        } else {
            format!("FAIL: {}", String::from_utf8_lossy(&o.stderr).trim())
        };
        results.push((mode.to_string(), o.status.success(), line, json.display().to_string()));
    }
    pb.finish_and_clear();
    let failed: Vec<String> = results.iter().filter(|r| !r.1).map(|r| format!("{}: {}", r.0, r.2)).collect();
    let passed = failed.is_empty();
    let reason = if passed {
        format!(
            "all {} modes passed ({})",
            results.len(),
            results.iter().map(|r| r.0.as_str()).collect::<Vec<_>>().join(", ")
        )
    } else {
        failed.join("; ")
    };
    let report = serde_json::json!({
        "horde_version": env!("CARGO_PKG_VERSION"),
        "mode": "all",
        "verdict": if passed { "PASS" } else { "FAIL" },
        "reason": reason,
        "modes": results.iter().map(|r| serde_json::json!({"mode": r.0, "passed": r.1, "verdict": r.2, "report": r.3})).collect::<Vec<_>>(),
    });
    write_atomic(&a.json, &serde_json::to_vec_pretty(&report).map_err(|e| usage(e.to_string()))?)?;
    println!("{}: {reason}", if passed { "PASS" } else { "FAIL" });
    Ok(passed)
}
