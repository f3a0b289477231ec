//! What `horde bench` reports: the JSON schema (every struct here is serialised as is) and the
//! printed table and sweep plot.

use super::super::plot::{line_plot, Series};
use super::BenchBackend;
use crate::error::Result;
use crate::frame::{MemoryUse, PASS_NAMES};
use crate::gpu::{DeviceInfo, DeviceLimits};
use crate::host_memory::HostMemoryReport;
use crate::runtime::cpu_path::CPU_STAGES;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Default, Serialize)]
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
        return Stats::default();
    }
    let n = v.len();
    let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    let p95 = v[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
    Stats { median_ms: median, p95_ms: p95, min_ms: v[0], max_ms: v[n - 1] }
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameMs {
    pub median: f64,
    pub p95: f64,
}

/// The CPU path's figures for one run.
#[derive(Clone, Debug, Serialize)]
pub struct CpuReport {
    pub threads: usize,
    pub stages: BTreeMap<String, Stats>,
    pub total: Stats,
    /// GPU median / CPU median per stage: below 1, the GPU is faster.
    pub gpu_over_cpu: BTreeMap<String, f64>,
}

/// What one measured run (one instance count) produced.
#[derive(Clone, Debug, Serialize)]
pub struct PointReport {
    pub instances: u32,
    pub frames: u32,
    /// Side of the terrain the run's crowds stood on (m): the scene's, or grown so that the
    /// crowds fit at their spacing (`runtime::fit_terrain`).
    pub terrain_m: f32,
    pub passes: BTreeMap<String, Stats>,
    pub gpu_total: Stats,
    pub frame_ms: FrameMs,
    pub frame_wall: Stats,
    pub cpu_crowd_update: Stats,
    pub cpu_instance_upload: Stats,
    pub cpu_ik: IkReport,
    pub cpu: Option<CpuReport>,
    pub memory: MemoryReport,
    pub lod: LodReport,
    /// Talking agents' morph targets (`[[crowd.talk]]`), means per measured frame; absent
    /// when no crowd talks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub morphs: Option<MorphReport>,
    /// Resident host memory over the measured frames (None where /proc is missing).
    pub host_memory: Option<HostMemoryReport>,
}

/// The morph stage's load, averaged over the measured frames.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MorphReport {
    /// Agents with at least one active target.
    pub talking: f64,
    /// Active (instance, target) pairs: the entries of the compact lists.
    pub active_targets: f64,
    /// Vertex deltas those targets carry at LOD0 (an upper bound of what the GPU adds: a
    /// talker drawn at LOD1 has fewer, one past the facial LOD none).
    pub deltas_lod0: f64,
}

/// What the cull_lod pass decided, averaged over the measured frames.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LodReport {
    pub frustum_culling: bool,
    pub lod_selection: bool,
    /// Mean instances drawn at LOD0..LOD3 per frame.
    pub instances_per_lod: [f64; 4],
    /// Mean instances drawn as impostors per frame (the level after LOD3).
    pub impostors: f64,
    /// The first character's impostor size: projected radius in pixels (the LOD measure) at
    /// or below which an instance is an impostor; 0: no impostors.
    pub impostor_px: f32,
    /// Mean instances culled by the frustum per frame.
    pub culled: f64,
    /// Mean instances that got a coarser LOD than wanted because the pool was short.
    pub demoted: f64,
    /// Mean instances not drawn at all for lack of pool (even at LOD3).
    pub dropped: f64,
    /// Mean skinned vertices per frame (pool vertices used).
    pub skinned_vertices: f64,
    /// Mean triangles drawn per frame (characters only).
    pub triangles: f64,
    pub pool_vertices: u64,
    /// Per LOD of the first character: vertices, triangles, simplifier error.
    pub levels: Vec<LodLevelReport>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LodLevelReport {
    pub vertices: u32,
    pub triangles: u32,
    pub error: f32,
}

#[derive(Clone, Debug, Serialize)]
pub struct IkReport {
    /// IK corrections were computed (two-bone foot placement, CCD look-at) and applied.
    pub enabled: bool,
    /// CPU IK wall time per frame (rayon workers), ms.
    pub median_ms: f64,
    pub p95_ms: f64,
    /// Mean instances solved per frame (in range of the camera, at most --ik-max).
    pub instances: f64,
    /// Median IK time per solved instance, microseconds.
    pub per_instance_us: f64,
}

/// How much of the CPU IK work the GPU hides: the same scene run with IK and without.
#[derive(Clone, Debug, Serialize)]
pub struct IkOverlapReport {
    pub frame_with_ik_ms: f64,
    pub frame_without_ik_ms: f64,
    pub ik_ms: f64,
    /// 1 - (frame with IK - frame without IK) / IK time: 1 = fully hidden, 0 = fully added.
    pub overlap: f64,
}

/// One point of the sweep over the number of IK instances.
#[derive(Clone, Debug, Serialize)]
pub struct IkSweepPoint {
    pub max_instances: usize,
    pub instances: f64,
    pub ik_ms: f64,
    pub frame_ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct MemoryReport {
    pub character: u64,
    pub per_frame: u64,
    pub skinned_vertices: u64,
    /// Baked vertex animation (explicit LODs).
    pub vertex_animation: u64,
    /// Impostor atlases.
    pub impostors: u64,
    pub targets: u64,
    pub total: u64,
    /// Chunks the crowds were split into so that no storage buffer passes the device's limits
    /// (1 per character when everything fits).
    pub chunks: u32,
}

impl From<&MemoryUse> for MemoryReport {
    fn from(m: &MemoryUse) -> Self {
        MemoryReport {
            character: m.character,
            per_frame: m.per_frame,
            skinned_vertices: m.skinned_vertices,
            vertex_animation: m.vertex_animation,
            impostors: m.impostors,
            targets: m.targets,
            total: m.total(),
            chunks: m.chunks,
        }
    }
}

/// What animation LOD costs visually: joint positions (model space, metres) of a pose kept
/// for up to `every - 1` frames against the pose a full update would give, over every stagger
/// offset, for a sample of agents walking the scene.
#[derive(Clone, Debug, Serialize)]
pub struct AnimLodError {
    pub every: u32,
    pub mean_m: f32,
    pub p95_m: f32,
    pub max_m: f32,
    pub samples: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct SlidingReport {
    pub median_mps: f32,
    pub p95_mps: f32,
    pub max_mps: f32,
    pub planted_samples: usize,
    /// Agents whose feet were tracked.
    pub agents: usize,
    /// Agents simulated around them (the crowd, capped at 2,000 at the same density).
    pub crowd_agents: usize,
    pub seconds: f32,
}

#[derive(Serialize)]
pub struct Report {
    pub horde_version: &'static str,
    pub device: String,
    pub driver: String,
    pub vulkan: String,
    pub device_info: DeviceInfo,
    /// The limits buffers and dispatches were sized by (maxStorageBufferRange, ...).
    pub device_limits: DeviceLimits,
    pub cpu_model: String,
    pub scene: String,
    pub backend: BenchBackend,
    pub instances: u32,
    pub frames: u32,
    /// The main run's terrain side (m), as in [`PointReport::terrain_m`].
    pub terrain_m: f32,
    pub warmup: u32,
    pub resolution: [u32; 2],
    pub passes: BTreeMap<String, Stats>,
    pub gpu_total: Stats,
    pub frame_ms: FrameMs,
    pub frame_wall: Stats,
    pub cpu_crowd_update: Stats,
    /// Host time of the renderer's frustum pre-test and the upload of the tested instances'
    /// records (passes::cull::precull), per frame.
    pub cpu_instance_upload: Stats,
    pub cpu_ik: IkReport,
    pub cpu: Option<CpuReport>,
    pub memory: MemoryReport,
    /// Resident host memory of the main run: start, end, peak, growth per frame.
    pub host_memory: Option<HostMemoryReport>,
    pub foot_sliding: Option<SlidingReport>,
    /// Joint-position error of animation LOD (a pose kept for `every - 1` frames) against a
    /// full update, per update interval used by the scene's LODs.
    pub animation_lod: Vec<AnimLodError>,
    pub sweep: Vec<PointReport>,
    /// The cull_lod pass of the main run.
    pub lod: LodReport,
    /// Talking agents' morph targets (`[[crowd.talk]]`); absent when no crowd talks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub morphs: Option<MorphReport>,
    /// How far instances were drawn in the main run: `impostors` or `mesh` (LOD3).
    pub far: String,
    /// The first character's impostor atlas, when the main run drew impostors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub impostor_atlas: Option<AtlasReport>,
    /// With --far compare: the same scene with the far field as meshes, and the ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub far_compare: Option<FarCompareReport>,
    /// What the main run's mesh draw ran (`full` unless --draw-probe said otherwise).
    pub draw_probe: String,
    /// With --draw-probe compare: the main run (full), then flat, depth-only and no-raster.
    pub draw_probes: Vec<DrawProbePoint>,
    /// With --lod compare: the same scene with culling and LOD off.
    pub lod_off: Option<PointReport>,
    /// Frame wall median with LOD off / with LOD on.
    pub lod_speedup: Option<f64>,
    /// With --ik compare: the run without IK and the overlap.
    pub ik_overlap: Option<IkOverlapReport>,
    /// With --ik-sweep: IK cost against the number of IK instances.
    pub ik_sweep: Vec<IkSweepPoint>,
    /// How each crowd's vertices moved in the main run (`lbs`, `dqs`, `explicit`, or
    /// `lbs, explicit from LOD2` for a hybrid).
    pub skinning: Vec<String>,
    /// With --skinning compare: the scene all LBS (the main run), all DQS, and hybrid
    /// (LBS, explicit from LOD2), in one process.
    pub skinning_compare: Vec<SkinningPoint>,
}

/// One run of `bench --draw-probe compare`.
#[derive(Clone, Debug, Serialize)]
pub struct DrawProbePoint {
    pub probe: String,
    /// Median and p95 GPU ms of the draw pass (terrain and impostors included).
    pub draw_ms: f64,
    pub draw_p95_ms: f64,
    pub frame_ms: f64,
    /// Mean character triangles per frame.
    pub triangles: f64,
}

/// An impostor atlas as the benchmark used it.
#[derive(Clone, Debug, Serialize)]
pub struct AtlasReport {
    pub entries: Vec<String>,
    pub yaws: u32,
    pub pitches: Vec<f32>,
    pub phases: u32,
    pub cell: u32,
    pub width: u32,
    pub height: u32,
    /// Both images, host bytes (the device holds the same).
    pub bytes: u64,
    /// Seconds to load it from the cache or bake it (first use).
    pub load_s: f64,
}

/// `bench --far compare`: the main run (impostors) against the same scene with the far field
/// drawn as LOD3 meshes, in one process.
#[derive(Clone, Debug, Serialize)]
pub struct FarCompareReport {
    /// The run with impostors off.
    pub mesh: PointReport,
    /// Frame wall median with meshes / with impostors (above 1: impostors are faster).
    pub frame_ratio: f64,
    /// The same per pass (mesh / impostors).
    pub pass_ratio: BTreeMap<String, f64>,
}

/// One variant of `bench --skinning compare`.
#[derive(Clone, Debug, Serialize)]
pub struct SkinningPoint {
    pub mode: String,
    /// Median GPU ms of every pass (`cull`, `sample`, `fk`, `skin`, `draw`).
    pub passes: BTreeMap<String, f64>,
    /// Median GPU ms of the skin stage (skin pass, plus the dq and explicit passes it holds).
    pub skin_ms: f64,
    /// Medians of sample + fk (what explicit instances skip).
    pub sample_fk_ms: f64,
    pub gpu_total_ms: f64,
    pub frame_ms: f64,
    /// Frame wall median over the all-LBS run's.
    pub frame_ratio: f64,
    /// Vertices written to the pool per frame (every LOD), mean.
    pub skinned_vertices: f64,
    pub memory: MemoryReport,
    /// Worst vertex distance (mm, world) from LBS over a sample of the crowd's agents at the
    /// end of the run (LOD0 meshes; explicit: the bake's playback at the agents' layers).
    pub worst_vs_lbs_mm: f64,
}

pub fn write_sweep_plot(path: &std::path::Path, r: &Report) -> Result<()> {
    let mut series: Vec<Series> = PASS_NAMES
        .iter()
        .map(|n| Series {
            name: format!("{n} (GPU)"),
            points: r.sweep.iter().map(|p| (p.instances as f64, p.passes[*n].median_ms)).collect(),
        })
        .collect();
    series.push(Series {
        name: "crowd update (CPU)".into(),
        points: r.sweep.iter().map(|p| (p.instances as f64, p.cpu_crowd_update.median_ms)).collect(),
    });
    series.push(Series {
        name: "frame wall".into(),
        points: r.sweep.iter().map(|p| (p.instances as f64, p.frame_wall.median_ms)).collect(),
    });
    let title =
        format!("horde: median ms per pass vs instances ({}, {}x{})", r.device, r.resolution[0], r.resolution[1]);
    line_plot(path, &title, "instances", "milliseconds (median)", &series)
}

pub fn print_report(r: &Report) {
    println!("device: {} ({}), Vulkan {}; CPU: {}", r.device, r.driver, r.vulkan, r.cpu_model);
    println!(
        "scene {}: {} instances, {}x{}, {} frames after {} warm-up",
        r.scene, r.instances, r.resolution[0], r.resolution[1], r.frames, r.warmup
    );
    println!("{:<18} {:>10} {:>10} {:>10} {:>10}", "", "median ms", "p95 ms", "min ms", "max ms");
    let row = |n: &str, s: &Stats| {
        println!("{n:<18} {:>10.3} {:>10.3} {:>10.3} {:>10.3}", s.median_ms, s.p95_ms, s.min_ms, s.max_ms)
    };
    for n in PASS_NAMES {
        if let Some(s) = r.passes.get(n) {
            row(&format!("gpu {n}"), s);
        }
    }
    row("gpu total", &r.gpu_total);
    row("frame wall", &r.frame_wall);
    row("cpu crowd update", &r.cpu_crowd_update);
    row("cpu upload", &r.cpu_instance_upload);
    let ik = &r.cpu_ik;
    if ik.enabled {
        println!(
            "{:<18} {:>10.3} {:>10.3}   ({:.1} instances, {:.1} us each)",
            "cpu ik", ik.median_ms, ik.p95_ms, ik.instances, ik.per_instance_us
        );
    } else {
        println!("{:<18} {:>10} (IK off)", "cpu ik", "-");
    }
    if let Some(m) = &r.morphs {
        println!(
            "morphs: {:.1} talking agents, {:.1} active targets, {:.0} vertex deltas at LOD0 per frame",
            m.talking, m.active_targets, m.deltas_lod0
        );
    }
    let l = &r.lod;
    if l.lod_selection || l.frustum_culling {
        let per = l.instances_per_lod.map(|x| format!("{x:.0}")).join(" / ");
        println!("lod: instances per LOD0..3 {per}, impostors {:.0}, culled {:.0}, demoted {:.0}, dropped {:.0}; {:.0} skinned vertices, {:.0} triangles per frame", l.impostors, l.culled, l.demoted, l.dropped, l.skinned_vertices, l.triangles);
    }
    if let Some(a) = &r.impostor_atlas {
        println!(
            "impostors: below {:.1} px; atlas {} x {} views x {} phases x {} entries ({}) of {} px cells, {}x{}, {:.1} MiB, loaded in {:.2} s",
            r.lod.impostor_px,
            a.yaws,
            a.pitches.len(),
            a.phases,
            a.entries.len(),
            a.entries.join(", "),
            a.cell,
            a.width,
            a.height,
            a.bytes as f64 / 1048576.0,
            a.load_s
        );
    }
    if r.draw_probe != "full" {
        println!("draw probe: {} (the draw pass is not the real one)", r.draw_probe);
    }
    if let Some(full) = r.draw_probes.first() {
        for p in &r.draw_probes {
            println!(
                "draw probe {:<11} draw {:>8.2} ms (p95 {:>8.2}), {:>5.1} % of full; frame {:>8.2} ms",
                p.probe,
                p.draw_ms,
                p.draw_p95_ms,
                100.0 * p.draw_ms / full.draw_ms.max(1e-9),
                p.frame_ms
            );
        }
    }
    if let Some(f) = &r.far_compare {
        let g = |n: &str| f.pass_ratio.get(n).copied().unwrap_or(0.0);
        println!(
            "far compare: frame {:.1} ms with LOD3 meshes vs {:.1} ms with impostors: {:.2}x (draw {:.2}x, skin {:.2}x)",
            f.mesh.frame_wall.median_ms,
            r.frame_wall.median_ms,
            f.frame_ratio,
            g("draw"),
            g("skin")
        );
    }
    if let (Some(off), Some(x)) = (&r.lod_off, r.lod_speedup) {
        println!(
            "lod off: frame {:.1} ms (vs {:.1} ms on): LOD and culling {x:.2}x faster",
            off.frame_wall.median_ms, r.frame_wall.median_ms
        );
    }
    if let Some(o) = &r.ik_overlap {
        println!(
            "ik overlap: frame {:.1} ms with IK, {:.1} ms without, IK {:.2} ms: overlap {:.2}",
            o.frame_with_ik_ms, o.frame_without_ik_ms, o.ik_ms, o.overlap
        );
    }
    for p in &r.ik_sweep {
        println!(
            "ik sweep: cap {:>5}: {:.1} instances, IK {:.2} ms, frame {:.1} ms",
            p.max_instances, p.instances, p.ik_ms, p.frame_ms
        );
    }
    if let Some(c) = &r.cpu {
        for (n, s) in CPU_STAGES.iter().filter_map(|n| c.stages.get(*n).map(|s| (n, s))) {
            let ratio = c.gpu_over_cpu.get(*n).map(|x| format!("  gpu/cpu {x:.2}")).unwrap_or_default();
            println!(
                "{:<18} {:>10.3} {:>10.3} {:>10.3} {:>10.3}{ratio}",
                format!("cpu {n} ({}t)", c.threads),
                s.median_ms,
                s.p95_ms,
                s.min_ms,
                s.max_ms
            );
        }
    }
    let mib = |b: u64| b as f64 / 1048576.0;
    if !r.skinning_compare.is_empty() {
        println!(
            "{:<26} {:>9} {:>9} {:>9} {:>9} {:>7} {:>11} {:>9} {:>11}",
            "skinning", "skin ms", "samp+fk", "gpu ms", "frame ms", "ratio", "vertices", "MiB", "vs LBS mm"
        );
        for p in &r.skinning_compare {
            println!(
                "{:<26} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>7.2} {:>11.0} {:>9.1} {:>11.2}",
                p.mode,
                p.skin_ms,
                p.sample_fk_ms,
                p.gpu_total_ms,
                p.frame_ms,
                p.frame_ratio,
                p.skinned_vertices,
                mib(p.memory.total),
                p.worst_vs_lbs_mm
            );
        }
    }
    let m = &r.memory;
    println!(
        "memory MiB: character {:.1}, per-frame {:.1}, skinned vertices {:.1}, vertex animation {:.1}, impostors {:.1}, targets {:.1}, total {:.1}; {} chunk{} within the storage-buffer limit",
        mib(m.character),
        mib(m.per_frame),
        mib(m.skinned_vertices),
        mib(m.vertex_animation),
        mib(m.impostors),
        mib(m.targets),
        mib(m.total),
        m.chunks,
        if m.chunks == 1 { "" } else { "s" }
    );
    match &r.host_memory {
        Some(h) => println!(
            "host memory MiB: RSS {:.1} at the first measured frame, {:.1} at the end, peak {:.1}; growth {:.1} KiB/frame over {} frames",
            mib(h.start_bytes),
            mib(h.final_bytes),
            mib(h.peak_bytes),
            h.growth_bytes_per_frame / 1024.0,
            h.frames
        ),
        None => println!("host memory: not measured (no /proc/self/status)"),
    }
    for e in &r.animation_lod {
        println!(
            "animation LOD every {} frames: joint error mean {:.1} mm, p95 {:.1} mm, max {:.1} mm",
            e.every,
            e.mean_m * 1e3,
            e.p95_m * 1e3,
            e.max_m * 1e3
        );
    }
    if let Some(s) = &r.foot_sliding {
        println!(
            "foot sliding (planted feet, {} agents, {:.0} s): median {:.3} m/s, p95 {:.3} m/s",
            s.agents, s.seconds, s.median_mps, s.p95_mps
        );
    }
    if !r.sweep.is_empty() {
        println!("sweep (median ms):");
        println!(
            "{:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10}",
            "instances", "sample", "fk", "skin", "draw", "update", "frame", "terrain m"
        );
        for p in &r.sweep {
            let g = |n: &str| p.passes.get(n).map(|s| s.median_ms).unwrap_or(0.0);
            println!(
                "{:>10} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>10.2} {:>10.0}",
                p.instances,
                g("sample"),
                g("fk"),
                g("skin"),
                g("draw"),
                p.cpu_crowd_update.median_ms,
                p.frame_wall.median_ms,
                p.terrain_m
            );
        }
    }
}
