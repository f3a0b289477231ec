//! `horde bench`: the main job. Frames of a crowd scene with the CPU crowd update, per-pass
//! GPU times from timestamp queries, frame wall time, the CPU path beside the GPU, device
//! memory by category, foot sliding, and a sweep over instance counts with a plot.

mod quality;
mod report;

use quality::{anim_lod_errors, sliding, worst_vs_lbs_mm};

pub use report::*;

use super::{close_context, open_context, parse_size, GpuArgs};
use crate::error::{usage, write_atomic, write_png, Result};
use crate::frame::{
    estimate_memory, lod_histogram, CullOptions, FrameTimes, MemoryUse, Renderer, SkinningMode, PASS_NAMES,
};
use crate::gpu::Context;
use crate::host_memory::RssSampler;
use crate::runtime::cpu_path::{CpuCrowd, CpuInstance, CPU_STAGES};
use crate::runtime::{load_scene, scene_label, set_total_instances, SceneRun};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchBackend {
    Gpu,
    Cpu,
    Both,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LodMode {
    On,
    Off,
    Compare,
}

/// `bench --far`: how instances below the impostor size are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FarMode {
    /// Animated impostors from the character's baked atlas (baked on first use, cached).
    Impostors,
    /// LOD3 meshes (impostors off).
    Mesh,
    /// Impostors (the main run), then the same scene with LOD3 meshes, in one process.
    Compare,
}

/// What the command line says about culling and LOD; `None` fields defer to the scene.
#[derive(Clone, Debug, Default)]
pub struct LodChoice {
    pub mode: Option<LodMode>,
    pub far: Option<FarMode>,
    pub impostor_px: Option<f32>,
    pub lod_px: Option<[f32; 3]>,
    pub error_px: Option<f32>,
    pub anim_every: Option<[u32; 4]>,
    pub pool_vertices: Option<u64>,
}

impl LodChoice {
    /// The cull options for `scene`, whether to also run with LOD off, and whether to also
    /// run with the far field as meshes, for comparison.
    pub fn resolve(&self, scene: &crate::crowd::Scene) -> Result<(CullOptions, bool, bool)> {
        let l = &scene.lod;
        let mode = self.mode.unwrap_or(if l.enabled { LodMode::On } else { LodMode::Off });
        let far = self.far.unwrap_or(if l.impostors { FarMode::Impostors } else { FarMode::Mesh });
        if mode == LodMode::Off {
            if self.far == Some(FarMode::Compare) {
                return Err(usage("--far compare needs LOD selection (impostors are a LOD): drop --lod off"));
            }
            return Ok((CullOptions::off(), false, false));
        }
        let impostor_px = self.impostor_px.or(l.impostor_px);
        if let Some(p) = impostor_px {
            if !(p.is_finite() && p >= 0.0) {
                return Err(usage(format!("--impostor-px {p}: must be a number of pixels >= 0")));
            }
        }
        let error_px = self.error_px.unwrap_or(l.error_px);
        if !(error_px.is_finite() && error_px > 0.0) {
            return Err(usage(format!("--lod-error-px {error_px}: must be > 0")));
        }
        let anim_every = self.anim_every.unwrap_or(l.animation_every);
        if anim_every.iter().any(|n| !(1..=16).contains(n)) {
            return Err(usage("--anim-every: each must be 1 to 16 frames"));
        }
        let opts = CullOptions {
            lod_px: self.lod_px,
            lod_error_px: error_px,
            anim_every,
            pool_vertices: self.pool_vertices,
            impostors: far != FarMode::Mesh,
            impostor_px,
            ..Default::default()
        };
        Ok((opts, mode == LodMode::Compare, far == FarMode::Compare))
    }
}

pub struct BenchArgs {
    pub scene: Option<PathBuf>,
    pub frames: Option<u32>,
    pub warmup: Option<u32>,
    pub instances: Option<u32>,
    pub sweep: Vec<u32>,
    pub sweep_frames: u32,
    pub size: Option<String>,
    pub json: Option<PathBuf>,
    pub png: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    pub backend: BenchBackend,
    pub memory_budget_mib: Option<u64>,
    /// Culling and LOD: command-line choices over the scene's `[lod]`.
    pub lod: LodChoice,
    /// CPU IK corrections: None = off; Some = on with these settings.
    pub ik: Option<crate::crowd::foot_ik::IkSettings>,
    /// Also run without IK to measure how much of it the GPU hides.
    pub ik_compare: bool,
    /// Also run with these IK instance caps (frames: --sweep-frames).
    pub ik_sweep: Vec<usize>,
    /// Every crowd's skinning over the scene's, or the three-way comparison.
    pub skinning: Option<BenchSkinning>,
    /// What the mesh draw runs (a measurement aid), or every probe in one process.
    pub draw_probe: Option<BenchDrawProbe>,
    pub gpu: GpuArgs,
}

/// `bench --draw-probe`: one probe of the draw pass (passes::draw::DrawProbe), or all four.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchDrawProbe {
    Full,
    Flat,
    DepthOnly,
    NoRaster,
    /// The main run (full), then flat, depth-only and no-raster, each measured like it.
    Compare,
}

/// `bench --skinning`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchSkinning {
    Lbs,
    Dqs,
    Explicit,
    /// All LBS (the main run), all DQS, and hybrid (LBS, explicit from LOD2), one process.
    Compare,
}

/// Every crowd of `scene` skinned with `mode`, explicit from `from` (None: not at all).
fn set_skinning(scene: &mut crate::crowd::Scene, mode: SkinningMode, from: Option<u32>) {
    for c in &mut scene.crowds {
        c.skinning = mode;
        c.explicit_from_lod = from;
    }
}

/// How a crowd's vertices move, for the report.
fn skinning_label(c: &crate::crowd::scene::CrowdDesc) -> String {
    match (c.skinning, c.explicit_from_lod) {
        (m, Some(l)) if m != SkinningMode::Explicit => format!("{}, explicit from LOD{l}", m.name()),
        (m, _) => m.name().to_string(),
    }
}

fn skinning_point(mode: &str, p: &PointReport, lbs_frame: f64, worst_mm: f64) -> SkinningPoint {
    let med = |n: &str| p.passes.get(n).map_or(0.0, |s| s.median_ms);
    SkinningPoint {
        mode: mode.to_string(),
        passes: p.passes.iter().map(|(k, s)| (k.clone(), s.median_ms)).collect(),
        skin_ms: med("skin"),
        sample_fk_ms: med("sample") + med("fk"),
        gpu_total_ms: p.gpu_total.median_ms,
        frame_ms: p.frame_wall.median_ms,
        frame_ratio: p.frame_wall.median_ms / lbs_frame.max(1e-9),
        skinned_vertices: p.lod.skinned_vertices,
        memory: p.memory.clone(),
        worst_vs_lbs_mm: worst_mm,
    }
}

pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Refuse before allocating when the renderer would not fit the budget.
pub(crate) fn check_memory(
    ctx: &Context,
    run: &SceneRun,
    w: u32,
    h: u32,
    budget_mib: Option<u64>,
    opts: &CullOptions,
) -> Result<MemoryUse> {
    let mut need = estimate_memory(&run.characters(), w, h, opts, ctx.device_limits.storage_buffer_bytes())?;
    // The terrain, which the renderer counts with the characters once uploaded.
    need.character += crate::passes::terrain::terrain_bytes(run.scene.terrain.resolution);
    let heap = ctx.device_local_heap();
    let budget = budget_mib.map(|m| m << 20).unwrap_or(heap / 10 * 9);
    if need.total() > budget {
        return Err(usage(format!(
            "{} instances at {w}x{h} need {:.0} MiB of device memory (skinned vertices {:.0} MiB, per-frame {:.0} MiB, vertex animation {:.1} MiB), over the budget of {:.0} MiB{}",
            run.total_instances(),
            need.total() as f64 / 1048576.0,
            need.skinned_vertices as f64 / 1048576.0,
            need.per_frame as f64 / 1048576.0,
            need.vertex_animation as f64 / 1048576.0,
            budget as f64 / 1048576.0,
            if budget_mib.is_some() { " (--memory-budget)" } else { " (90 % of the device-local heap)" }
        )));
    }
    Ok(need)
}

struct Measured {
    point: PointReport,
    image: Option<image::RgbaImage>,
}

fn progress(total: u64, label: String) -> ProgressBar {
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} frames, {elapsed} elapsed, eta {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    pb.set_prefix(label);
    pb
}

/// Run `warmup + frames` frames of `run` and measure them.
#[allow(clippy::too_many_arguments)]
fn measure(
    ctx: &Arc<Context>,
    run: &mut SceneRun,
    a: &BenchArgs,
    opts: CullOptions,
    frames: u32,
    warmup: u32,
    w: u32,
    h: u32,
    want_image: bool,
) -> Result<Measured> {
    let memory = check_memory(ctx, run, w, h, a.memory_budget_mib, &opts)?;
    run.set_view_size(w, h);
    let gpu_on = a.backend != BenchBackend::Cpu;
    let cpu_on = a.backend != BenchBackend::Gpu;
    let dt = run.scene.time_step;
    let mut renderer = if gpu_on { Some(Renderer::with_characters(ctx, &run.characters(), w, h, opts)?) } else { None };
    if let Some(r) = renderer.as_mut() {
        let mesh = run.terrain.mesh();
        r.set_terrain(&mesh.positions, &mesh.normals, &mesh.indices)?;
    }
    let mut cpu: Vec<CpuCrowd> = if cpu_on {
        run.models.iter().zip(&run.crowds).map(|(m, c)| CpuCrowd::new(m, c.len())).collect()
    } else {
        Vec::new()
    };
    let mut cpu_inst: Vec<CpuInstance> = Vec::new();
    let (mut ik_ms, mut ik_solved) = (Vec::new(), Vec::new());
    let mut morph_load = Vec::new();
    let (mut gpu_times, mut starts, mut updates) = (Vec::<FrameTimes>::new(), Vec::new(), Vec::new());
    let mut uploads = Vec::new();
    let mut cpu_stage: Vec<Vec<f64>> = vec![Vec::new(); CPU_STAGES.len()];
    let pb = progress((warmup + frames) as u64, format!("{} instances", run.total_instances()));
    let mut rss = RssSampler::new(frames as usize);
    for f in 0..warmup + frames {
        let measured = f >= warmup;
        let t0 = Instant::now();
        starts.push(t0);
        // A frame for the GPU alone builds whole records only where the renderer reads them
        // (completed in submit, timed with the update below); the CPU path reads them all.
        if cpu_on {
            run.update(dt);
        } else {
            run.advance(dt);
        }
        let mut t_update = t0.elapsed().as_secs_f64() * 1e3;
        let consts = run.frame_constants(w, h);
        // The renderer's pre-test (timed with the upload, cpu_instance_upload): which
        // instances it reads, the only ones worth IK or a whole record.
        let read = renderer.as_mut().map(|r| run.prepare_read(r, &consts));
        // The IK for this frame runs while the GPU still works on the previous one (two
        // frames in flight): that is the overlap the report measures.
        let ikf = run.solve_ik_among(read.as_deref());
        if measured {
            ik_ms.push(ikf.ms);
            ik_solved.push(ikf.solved as f64);
            morph_load.push(run.morph_load());
        }
        if let Some(r) = renderer.as_mut() {
            // The records' completion counts with the update.
            t_update += run.complete(read.as_deref().unwrap_or_default());
            // A frame's times arrive when its slot is reused (two frames in flight), or at the
            // final wait; frame f's submit returns frame f-2's times.
            if let Some(t) = run.submit_completed(r, &consts)? {
                if f >= warmup + 2 {
                    gpu_times.push(t);
                }
            }
            if measured {
                uploads.push(r.last_host_ms());
            }
        }
        if cpu_on {
            if let Some(r) = renderer.as_mut() {
                // Keep the CPU path off the cores while the GPU (lavapipe) works: wait first.
                for t in r.wait_all()? {
                    if f >= warmup {
                        gpu_times.push(t);
                    }
                }
            }
            let mut stage = [0.0; 3];
            for (ci, c) in cpu.iter_mut().enumerate() {
                run.cpu_instances(ci, &mut cpu_inst);
                let s = c.run(&run.models[ci], &cpu_inst);
                for k in 0..3 {
                    stage[k] += s[k];
                }
            }
            if measured {
                for k in 0..3 {
                    cpu_stage[k].push(stage[k]);
                }
            }
        }
        if measured {
            updates.push(t_update);
            rss.sample();
        }
        pb.inc(1);
    }
    let mut image = None;
    if let Some(r) = renderer.as_mut() {
        for t in r.wait_all()? {
            gpu_times.push(t);
        }
        if want_image {
            image = Some(r.image());
        }
    }
    pb.finish_and_clear();
    starts.push(Instant::now());
    // Frame wall time: from one frame's start to the next one's. With two frames in flight
    // that is the steady-state frame period; the last frame, which drains the pipeline, is
    // left out unless it is the only one.
    let periods: Vec<f64> = starts.windows(2).map(|w| (w[1] - w[0]).as_secs_f64() * 1e3).collect();
    let walls: Vec<f64> = match frames {
        1 => periods[warmup as usize..].to_vec(),
        _ => periods[warmup as usize..periods.len() - 1].to_vec(),
    };
    gpu_times.truncate(frames as usize);
    let per_pass: Vec<Vec<f64>> =
        (0..PASS_NAMES.len()).map(|p| gpu_times.iter().filter_map(|t| t.pass_ms.get(p).copied()).collect()).collect();
    let passes: BTreeMap<String, Stats> =
        PASS_NAMES.iter().zip(&per_pass).map(|(n, v)| (n.to_string(), stats(v))).collect();
    let totals: Vec<f64> = gpu_times.iter().map(|t| t.pass_ms.iter().sum()).collect();
    let wall = stats(&walls);
    let cpu_report = cpu_on.then(|| {
        let st: BTreeMap<String, Stats> =
            CPU_STAGES.iter().zip(&cpu_stage).map(|(n, v)| (n.to_string(), stats(v))).collect();
        let sums: Vec<f64> = (0..cpu_stage[0].len()).map(|i| cpu_stage.iter().map(|v| v[i]).sum()).collect();
        let ratio = CPU_STAGES
            .iter()
            .filter(|_| gpu_on)
            .map(|n| (n.to_string(), passes[*n].median_ms / st[*n].median_ms.max(1e-9)))
            .collect();
        CpuReport { threads: rayon::current_num_threads(), stages: st, total: stats(&sums), gpu_over_cpu: ratio }
    });
    let point = PointReport {
        instances: run.total_instances(),
        frames,
        terrain_m: run.scene.terrain.size,
        passes,
        gpu_total: stats(&totals),
        frame_ms: FrameMs { median: wall.median_ms, p95: wall.p95_ms },
        frame_wall: wall,
        cpu_crowd_update: stats(&updates),
        cpu_instance_upload: stats(&uploads),
        cpu_ik: {
            let st = stats(&ik_ms);
            let n = ik_solved.iter().sum::<f64>() / ik_solved.len().max(1) as f64;
            IkReport {
                enabled: run.ik_settings.is_some(),
                median_ms: st.median_ms,
                p95_ms: st.p95_ms,
                instances: n,
                per_instance_us: if n > 0.0 { st.median_ms * 1e3 / n } else { 0.0 },
            }
        },
        cpu: cpu_report,
        memory: MemoryReport::from(renderer.as_ref().map(|r| &r.memory).unwrap_or(&memory)),
        lod: lod_report(renderer.as_ref(), &gpu_times, &opts),
        morphs: run.talks().then(|| {
            let n = morph_load.len().max(1) as f64;
            let mean = |f: fn(&(usize, usize, usize)) -> usize| morph_load.iter().map(f).sum::<usize>() as f64 / n;
            report::MorphReport { talking: mean(|m| m.0), active_targets: mean(|m| m.1), deltas_lod0: mean(|m| m.2) }
        }),
        host_memory: rss.report(),
    };
    Ok(Measured { point, image })
}

fn lod_report(r: Option<&Renderer>, times: &[FrameTimes], opts: &CullOptions) -> LodReport {
    let Some(r) = r else { return LodReport::default() };
    let mut rep = LodReport { frustum_culling: opts.frustum, lod_selection: opts.lod, ..Default::default() };
    let n = times.len().max(1) as f64;
    let levels = r.lod_levels(0);
    for t in times {
        for c in &t.counters {
            let (per, culled, demoted, dropped) = lod_histogram(c);
            for l in 0..4 {
                rep.instances_per_lod[l] += per[l] as f64 / n;
            }
            rep.impostors += crate::frame::impostor_count(c) as f64 / n;
            rep.culled += culled as f64 / n;
            rep.demoted += demoted as f64 / n;
            rep.dropped += dropped as f64 / n;
            rep.skinned_vertices += c[crate::passes::types::C_POOL] as f64 / n;
        }
        if let Some(c) = t.counters.first() {
            rep.triangles += (0..4).map(|l| c[l] as f64 * levels[l].1 as f64).sum::<f64>() / n;
        }
    }
    rep.pool_vertices = r.pool_vertices(0);
    rep.impostor_px = r.impostor_px(0);
    rep.levels =
        levels.iter().map(|&(vertices, triangles, error)| LodLevelReport { vertices, triangles, error }).collect();
    rep
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let mut scene = load_scene(a.scene.as_deref())?;
    let label = scene_label(a.scene.as_deref());
    // The scene's own terrain, which each sweep point fits afresh (not the main run's).
    let scene_terrain = scene.terrain.clone();
    if let Some(n) = a.instances {
        if n == 0 {
            return Err(usage("--instances 0: need at least one instance"));
        }
        if let Some((from, to)) = set_total_instances(&mut scene, n) {
            eprintln!(
                "note: --instances {n}: terrain.size {from:.0} -> {to:.0} m (resolution {}), so that the crowds fit at their spacing",
                scene.terrain.resolution
            );
        }
    }
    let (w, h) = match &a.size {
        Some(s) => parse_size(s)?,
        None => (scene.resolution[0], scene.resolution[1]),
    };
    let frames = a.frames.unwrap_or(scene.frames).max(1);
    let warmup = a.warmup.unwrap_or(scene.warmup);
    if a.sweep.contains(&0) {
        return Err(usage("--sweep: instance counts must be at least 1"));
    }
    let (mut cull, compare_lod_off, compare_far) = a.lod.resolve(&scene)?;
    use crate::passes::draw::DrawProbe;
    cull.draw_probe = match a.draw_probe {
        Some(BenchDrawProbe::Flat) => DrawProbe::Flat,
        Some(BenchDrawProbe::DepthOnly) => DrawProbe::DepthOnly,
        Some(BenchDrawProbe::NoRaster) => DrawProbe::NoRaster,
        _ => DrawProbe::Full,
    };
    match a.skinning {
        Some(BenchSkinning::Lbs | BenchSkinning::Compare) => set_skinning(&mut scene, SkinningMode::Lbs, None),
        Some(BenchSkinning::Dqs) => set_skinning(&mut scene, SkinningMode::Dqs, None),
        Some(BenchSkinning::Explicit) => set_skinning(&mut scene, SkinningMode::Explicit, None),
        None => {}
    }
    let base = scene.clone();
    let mut run = SceneRun::new(scene)?;
    run.ik_settings = a.ik;
    // Impostor atlases: from the cache, or baked on first use.
    let t_atlas = Instant::now();
    if cull.impostors && cull.lod {
        run.load_impostors()?;
    }
    let atlas_s = t_atlas.elapsed().as_secs_f64();
    let atlases = run.impostors.clone();
    let new_run = |sc: crate::crowd::Scene| -> Result<SceneRun> {
        let mut r = SceneRun::new(sc)?;
        r.impostors = atlases.clone();
        Ok(r)
    };
    let ctx = open_context(&a.gpu)?;
    let result = (|| {
        let main = measure(&ctx, &mut run, a, cull, frames, warmup, w, h, true)?;
        let mut sweep = Vec::new();
        for &n in &a.sweep {
            let mut sc = base.clone();
            sc.terrain = scene_terrain.clone();
            set_total_instances(&mut sc, n);
            let mut r = new_run(sc)?;
            sweep.push(measure(&ctx, &mut r, a, cull, a.sweep_frames.max(1), warmup.min(2), w, h, false)?.point);
        }
        let ik_overlap = match (a.ik_compare, a.ik) {
            (true, Some(_)) => {
                let mut r = new_run(base.clone())?;
                let without = measure(&ctx, &mut r, a, cull, frames, warmup, w, h, false)?.point;
                let (with, ik_ms) = (main.point.frame_wall.median_ms, main.point.cpu_ik.median_ms);
                let overlap = if ik_ms > 0.0 { 1.0 - (with - without.frame_wall.median_ms) / ik_ms } else { 1.0 };
                Some(IkOverlapReport {
                    frame_with_ik_ms: with,
                    frame_without_ik_ms: without.frame_wall.median_ms,
                    ik_ms,
                    overlap,
                })
            }
            _ => None,
        };
        let mut ik_sweep = Vec::new();
        for &n in &a.ik_sweep {
            let mut r = new_run(base.clone())?;
            r.ik_settings = Some(crate::crowd::foot_ik::IkSettings { max_instances: n, ..a.ik.unwrap_or_default() });
            let p = measure(&ctx, &mut r, a, cull, a.sweep_frames.max(1), warmup.min(2), w, h, false)?.point;
            ik_sweep.push(IkSweepPoint {
                max_instances: n,
                instances: p.cpu_ik.instances,
                ik_ms: p.cpu_ik.median_ms,
                frame_ms: p.frame_wall.median_ms,
            });
        }
        let off = if compare_lod_off {
            let mut r = SceneRun::new(base.clone())?;
            Some(measure(&ctx, &mut r, a, CullOptions::off(), frames, warmup, w, h, false)?.point)
        } else {
            None
        };
        let far = if compare_far {
            let mut r = new_run(base.clone())?;
            r.ik_settings = a.ik;
            let mesh =
                measure(&ctx, &mut r, a, CullOptions { impostors: false, ..cull }, frames, warmup, w, h, false)?.point;
            let ratio = |m: f64, i: f64| m / i.max(1e-9);
            Some(FarCompareReport {
                frame_ratio: ratio(mesh.frame_wall.median_ms, main.point.frame_wall.median_ms),
                pass_ratio: mesh
                    .passes
                    .iter()
                    .map(|(k, s)| {
                        (k.clone(), ratio(s.median_ms, main.point.passes.get(k).map_or(0.0, |x| x.median_ms)))
                    })
                    .collect(),
                mesh,
            })
        } else {
            None
        };
        let mut draw_probes = Vec::new();
        if a.draw_probe == Some(BenchDrawProbe::Compare) {
            let point = |probe: DrawProbe, p: &PointReport| DrawProbePoint {
                probe: probe.name().to_string(),
                draw_ms: p.passes["draw"].median_ms,
                draw_p95_ms: p.passes["draw"].p95_ms,
                frame_ms: p.frame_wall.median_ms,
                triangles: p.lod.triangles,
            };
            draw_probes.push(point(DrawProbe::Full, &main.point));
            for probe in [DrawProbe::Flat, DrawProbe::DepthOnly, DrawProbe::NoRaster] {
                let mut r = new_run(base.clone())?;
                r.ik_settings = a.ik;
                let p =
                    measure(&ctx, &mut r, a, CullOptions { draw_probe: probe, ..cull }, frames, warmup, w, h, false)?;
                draw_probes.push(point(probe, &p.point));
            }
        }
        let mut skinning_compare = Vec::new();
        if a.skinning == Some(BenchSkinning::Compare) {
            let lbs_frame = main.point.frame_wall.median_ms;
            skinning_compare.push(skinning_point("lbs", &main.point, lbs_frame, 0.0));
            for (label, mode, from) in
                [("dqs", SkinningMode::Dqs, None), ("lbs, explicit from LOD2", SkinningMode::Lbs, Some(2))]
            {
                let mut sc = base.clone();
                set_skinning(&mut sc, mode, from);
                let mut r = new_run(sc)?;
                r.ik_settings = a.ik;
                let p = measure(&ctx, &mut r, a, cull, frames, warmup, w, h, false)?.point;
                skinning_compare.push(skinning_point(label, &p, lbs_frame, worst_vs_lbs_mm(&r)));
            }
        }
        Ok::<_, crate::Error>((main, sweep, off, ik_overlap, ik_sweep, skinning_compare, far, draw_probes))
    })();
    let (info, device_limits) = (ctx.info.clone(), ctx.device_limits);
    close_context(ctx)?;
    let (main, sweep, lod_off, ik_overlap, ik_sweep, skinning_compare, far_compare, draw_probes) = result?;
    let lod_speedup = lod_off.as_ref().map(|o| o.frame_wall.median_ms / main.point.frame_wall.median_ms.max(1e-9));
    let p = main.point;
    let report = Report {
        horde_version: env!("CARGO_PKG_VERSION"),
        device: info.name.clone(),
        driver: format!("{} {}", info.driver_name, info.driver_info),
        vulkan: info.api_version.clone(),
        device_info: info,
        device_limits,
        cpu_model: cpu_model(),
        scene: label,
        backend: a.backend,
        instances: p.instances,
        frames,
        terrain_m: p.terrain_m,
        warmup,
        resolution: [w, h],
        passes: p.passes,
        gpu_total: p.gpu_total,
        frame_ms: p.frame_ms,
        frame_wall: p.frame_wall,
        cpu_crowd_update: p.cpu_crowd_update,
        cpu_instance_upload: p.cpu_instance_upload,
        cpu_ik: p.cpu_ik,
        cpu: p.cpu,
        memory: p.memory,
        host_memory: p.host_memory,
        lod: p.lod,
        morphs: p.morphs,
        far: if cull.lod && cull.impostors && run.impostors.iter().any(|a| a.is_some()) { "impostors" } else { "mesh" }
            .to_string(),
        impostor_atlas: run.impostors.first().and_then(|a| a.as_ref()).filter(|_| cull.impostors && cull.lod).map(
            |a| AtlasReport {
                entries: a.entries.iter().map(|e| e.name.clone()).collect(),
                yaws: a.layout.yaws,
                pitches: a.layout.pitches.clone(),
                phases: a.layout.phases,
                cell: a.layout.cell,
                width: a.width,
                height: a.height,
                bytes: a.bytes(),
                load_s: atlas_s,
            },
        ),
        far_compare,
        draw_probe: cull.draw_probe.name().to_string(),
        draw_probes,
        lod_off,
        lod_speedup,
        ik_overlap,
        ik_sweep,
        foot_sliding: sliding(&run),
        animation_lod: if cull.lod { anim_lod_errors(&base, &[2, 4])? } else { Vec::new() },
        sweep,
        skinning: base.crowds.iter().map(skinning_label).collect(),
        skinning_compare,
    };
    print_report(&report);
    if let Some(path) = &a.json {
        write_atomic(path, &serde_json::to_vec_pretty(&report).map_err(|e| usage(e.to_string()))?)?;
    }
    if let (Some(path), Some(img)) = (&a.png, &main.image) {
        write_png(path, img)?;
    }
    // A sweep always gets its plot: --plot, else beside the JSON report as NAME-sweep.png.
    let plot = a.plot.clone().or_else(|| {
        a.json
            .as_ref()
            .map(|j| j.with_file_name(format!("{}-sweep.png", j.file_stem().unwrap_or_default().to_string_lossy())))
    });
    match (&plot, report.sweep.len()) {
        (Some(path), n) if n >= 2 => write_sweep_plot(path, &report)?,
        (None, n) if n >= 2 => eprintln!("note: no --plot or --json given, so the sweep plot was not written"),
        _ => {}
    }
    Ok(())
}
