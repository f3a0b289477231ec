//! `horde compare retarget` (issue 11): motion retargeting, side by side. Rows are the
//! sources (CMU walk and hop from the shared BVH takes, the built-in's run); columns the
//! source's own skeleton, then for each target (CesiumMan, the built-in, Gobot) the naive,
//! adjusted and adjusted + cleanup retargets (crate::retarget, as `horde retarget` makes
//! them). Each cell shows five frames over one stride of the source, from the side, on a
//! ground plane at y = 0; its caption gives the metrics `horde retarget --report` prints for
//! that variant (jobs::retarget::retarget_variants, over the whole clip).

use super::grid::{self, Cell};
use super::sticks::stick_figure;
use super::{Experiment, Variant};
use crate::asset::rig::{self, RigMap};
use crate::asset::{LoadOptions, Model};
use crate::error::{usage, Result};
use crate::frame::Renderer;
use crate::gpu::Context;
use crate::jobs::render::{frame_constants, View};
use crate::jobs::retarget::{retarget_variants, rigged};
use crate::passes::types::InstanceGpu;
use crate::retarget::{self, contacts, metrics::Metrics, Plan, Rigged};
use glam::{Mat4, Vec3};
use image::RgbaImage;
use std::sync::Arc;

const WHITE: [f32; 4] = [1.0; 4];
/// Frames drawn over the stride (its start and end included).
pub const FRAMES: usize = 5;
/// The variants in column order, as jobs::retarget names them.
pub const VARIANTS: [&str; 3] = ["naive", "adjusted", "adjusted+cleanup"];

/// A shared asset beside the repository (`../shared/assets/REL`); loading a missing one is an
/// error naming this path.
pub(super) fn shared(rel: &str) -> String {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel).display().to_string()
}

/// The sources (label, asset, clip: the first when None) and targets (label, asset).
pub fn sources() -> [(&'static str, String, Option<&'static str>); 3] {
    [
        ("CMU walk", shared("bvh/cmu_131_01_start_walk_stop.bvh"), None),
        ("CMU hop", shared("bvh/cmu_131_03_start_hop_stop.bvh"), None),
        ("built-in run", "builtin:humanoid".into(), Some("run")),
    ]
}

pub fn targets() -> [(&'static str, String); 3] {
    [
        ("CesiumMan", shared("gltf/CesiumMan/CesiumMan.glb")),
        ("built-in", "builtin:humanoid".into()),
        ("Gobot", shared("gltf/Gobot/Gobot.glb")),
    ]
}

/// The caption's figures for one variant's metrics.
pub fn figures(m: &Metrics) -> String {
    format!("slide p95 {:.3} u/s · path {:.3} L · pen {:.3} L", m.sliding_p95, m.effector_error_mean, m.penetration)
}

/// Contact runs less than this apart (seconds) are one contact split by noise (the CMU
/// walk's left foot and the hop's right foot lift for a few samples mid-stance).
const MERGE_GAP_S: f32 = 0.15;
/// A stride lasts this long at least and at most (seconds).
const STRIDE_S: [f32; 2] = [0.3, 2.0];

/// The stride shown: from one foot strike to that foot's next (sample indices; runs closer
/// than [`MERGE_GAP_S`] merged), the one over which the body travels furthest against the
/// ground (`travel(a, b)`, horizontal): the steady part of a take that starts and stops, the
/// leap of the hop. The whole clip when no foot strikes twice (a loop of one cycle).
pub fn stride(c: &contacts::Contacts, times: &[f32], travel: impl Fn(usize, usize) -> Vec3) -> (usize, usize) {
    let mut best: Option<(f32, usize, usize)> = None;
    for s in 0..2 {
        let mut strikes: Vec<usize> = Vec::new();
        let mut last_end: Option<usize> = None;
        for (a, z) in c.runs(s) {
            if a > 0 && last_end.is_none_or(|e| times[a] - times[e] >= MERGE_GAP_S) {
                strikes.push(a);
            }
            last_end = Some(z);
        }
        for w in strikes.windows(2) {
            let dt = times[w[1]] - times[w[0]];
            if !(STRIDE_S[0]..=STRIDE_S[1]).contains(&dt) {
                continue;
            }
            let v = travel(w[0], w[1]).length();
            if best.is_none_or(|b| v > b.0) {
                best = Some((v, w[0], w[1]));
            }
        }
    }
    best.map_or((0, times.len() - 1), |b| (b.1, b.2))
}

/// What one row needs from its source.
struct Row {
    times: Vec<f32>,
    /// The sample indices drawn.
    picks: Vec<usize>,
    /// The ground's velocity under the source (contacts::detect), source units a second.
    ground: Vec3,
    /// The body's horizontal travel over the stride against the ground, source model space.
    travel: Vec3,
}

impl Row {
    fn new(src: &Rigged, clip: usize) -> Row {
        let times = retarget::sample_times(src.model.clips[clip].duration);
        let c = contacts::detect(src, clip, &times);
        let hips = src.map.get(rig::HIPS).unwrap_or(0) as usize;
        let sc = &src.model.clips[clip];
        let at: Vec<Vec3> =
            times.iter().map(|&t| retarget::posed_model(src.model, sc, t)[hips].w_axis.truncate()).collect();
        let travel = |a: usize, b: usize| {
            let d = at[b] - at[a] - c.ground_velocity * (times[b] - times[a]);
            Vec3::new(d.x, 0.0, d.z)
        };
        let (a, b) = stride(&c, &times, travel);
        let picks = (0..FRAMES).map(|i| a + (b - a) * i / (FRAMES - 1)).collect();
        Row { picks, ground: c.ground_velocity, travel: travel(a, b), times }
    }
    fn span(&self) -> (f32, f32) {
        (self.times[self.picks[0]], self.times[*self.picks.last().unwrap()])
    }
}

/// The poses of a group of cells (one row, one model: its one or three clips) and the box
/// framing them all. Each frame is drawn at its clip time, moved by the ground's travel since
/// the stride began (`-ground * t`: a clip in place walks forward, a planted foot stands
/// still) and, where the stride is too short for the frames not to overlap, `spread` more
/// per frame along the travel.
struct Layout {
    poses: Vec<(f32, Mat4)>,
    lo: Vec3,
    hi: Vec3,
    spread: f32,
}

fn layout(model: &Model, clips: &[usize], row: &Row, ground: Vec3, travel: Vec3) -> Layout {
    let t0 = row.span().0;
    let dir = travel.normalize_or(Vec3::Z);
    let base: Vec<(f32, Vec3)> = row.picks.iter().map(|&i| (row.times[i], -ground * (row.times[i] - t0))).collect();
    let mut boxes = Vec::new();
    let mut body = 0f32;
    for &c in clips {
        for (k, &(t, off)) in base.iter().enumerate() {
            let (a, b, along) = extent(model, c, t, dir);
            body = body.max(along);
            boxes.push((a + off, b + off, k));
        }
    }
    let step = travel.length() / (FRAMES - 1) as f32;
    let spread = (0.7 * body - step).max(0.0);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (a, b, k) in boxes {
        let d = dir * spread * k as f32;
        lo = lo.min(a + d);
        hi = hi.max(b + d);
    }
    lo.y = lo.y.min(0.0);
    let poses = base
        .iter()
        .enumerate()
        .map(|(k, &(t, off))| (t, Mat4::from_translation(off + dir * spread * k as f32)))
        .collect();
    Layout { poses, lo, hi, spread }
}

/// The box of one pose's skinned vertices (by the CPU oracle), and its length along `dir`.
fn extent(model: &Model, clip: usize, t: f32, dir: Vec3) -> (Vec3, Vec3, f32) {
    let pose = crate::jobs::cpu_pose(model, Some(clip), t, Mat4::IDENTITY);
    let mut out = crate::anim::SkinnedVertices::default();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (mut a, mut b) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in model.primitives.iter().filter(|p| model.materials[p.material].prop.is_none()) {
        crate::anim::skin_primitive(p, &pose.palette, &mut out);
        for v in &out.positions {
            lo = lo.min(*v);
            hi = hi.max(*v);
            a = a.min(v.dot(dir));
            b = b.max(v.dot(dir));
        }
    }
    (lo, hi, (b - a).max(0.0))
}

/// From the side of the travel (the character's left for one walking forward), a little
/// above, as close as frames the box's corners with a small margin; the near plane close,
/// so the ground in front is not cut, and the far one past the ground plane.
fn side_view(lo: Vec3, hi: Vec3, travel: Vec3, aspect: f32) -> View {
    let c = (lo + hi) * 0.5;
    let side = Vec3::Y.cross(travel).normalize_or(Vec3::X);
    let back = (side + Vec3::Y * 0.2).normalize();
    let right = Vec3::Y.cross(back).normalize();
    let up = back.cross(right);
    let fov_y = 35f32.to_radians();
    let (ty, tx) = ((fov_y * 0.5).tan(), (fov_y * 0.5).tan() * aspect);
    let mut dist = 1e-3f32;
    for k in 0..8 {
        let p = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        ) - c;
        let z = p.dot(back);
        dist = dist.max(z + p.dot(right).abs() * 1.08 / tx).max(z + p.dot(up).abs() * 1.08 / ty);
    }
    let reach = 4.0 * (hi - lo).max_element();
    View { eye: c + back * dist, target: c, fov_y, near: dist * 0.05, far: dist + reach }
}

/// The ground plane at y = 0 under the box, reaching well beyond it all round (past the
/// bottom of the view in front, towards the horizon behind).
fn ground_quad(lo: Vec3, hi: Vec3) -> ([Vec3; 4], [Vec3; 4], [u32; 6]) {
    let m = 3.0 * (hi - lo).max_element().max(1e-3);
    let (x0, x1, z0, z1) = (lo.x - m, hi.x + m, lo.z - m, hi.z + m);
    let p = [Vec3::new(x0, 0.0, z0), Vec3::new(x0, 0.0, z1), Vec3::new(x1, 0.0, z0), Vec3::new(x1, 0.0, z1)];
    // Counter-clockwise seen from above.
    (p, [Vec3::Y; 4], [0, 1, 2, 2, 1, 3])
}

/// A cell to draw: the clip, its poses, the shared view and ground box, and its captions.
struct Shot {
    clip: u32,
    poses: Vec<(f32, Mat4)>,
    view: View,
    ground: (Vec3, Vec3),
    label: String,
    figures: String,
    slot: (usize, usize),
}

/// Draw every shot of one model with one renderer.
fn draw(ctx: &Arc<Context>, model: &Model, (w, h): (u32, u32), shots: &[Shot]) -> Result<Vec<RgbaImage>> {
    let mut r = Renderer::new(ctx, model, FRAMES as u32, w, h)?;
    let mut out = Vec::new();
    for s in shots {
        let (p, n, i) = ground_quad(s.ground.0, s.ground.1);
        r.set_terrain(&p, &n, &i)?;
        let f = frame_constants(&s.view, w as f32 / h as f32);
        let inst: Vec<InstanceGpu> = s.poses.iter().map(|&(t, wm)| InstanceGpu::new(wm, s.clip, t, WHITE)).collect();
        r.frame(&f, &inst, true)?;
        out.push(r.image());
    }
    Ok(out)
}

fn pick(m: &Model, clip: Option<&str>) -> Result<usize> {
    match clip {
        None if !m.clips.is_empty() => Ok(0),
        None => Err(usage(format!("{}: has no clips", m.source))),
        Some(c) => m.find_clip(c).ok_or_else(|| usage(format!("{}: no clip '{c}'", m.source))),
    }
}

/// Three sources retargeted onto three targets, naive / adjusted / adjusted + cleanup.
pub fn retarget(ctx: &Arc<Context>, w: u32, h: u32) -> Result<Experiment> {
    let load = LoadOptions::default();
    let aspect = w as f32 / h as f32;
    let tnames = targets();
    let mut tg: Vec<(Model, RigMap)> = tnames.iter().map(|t| rigged(&t.1, None, &load)).collect::<Result<_>>()?;
    let base_clips: Vec<usize> = tg.iter().map(|t| t.0.clips.len()).collect();
    // Per target: the retargeted clips to add (rows x variants) and the shots of them.
    let mut added: Vec<Vec<crate::asset::Clip>> = vec![Vec::new(); tg.len()];
    let mut tshots: Vec<Vec<Shot>> = (0..tg.len()).map(|_| Vec::new()).collect();
    let mut sticks: Vec<(Model, Shot)> = Vec::new();
    let mut table: Vec<Vec<Metrics>> = Vec::new();
    let mut strides = Vec::new();
    for (r, (label, path, clip)) in sources().into_iter().enumerate() {
        let (sm, smap) = rigged(&path, None, &load)?;
        let ci = pick(&sm, clip)?;
        let src = Rigged { model: &sm, map: &smap };
        let row = Row::new(&src, ci);
        let (t0, t1) = row.span();
        strides.push((label, t1 - t0, row.travel.length()));
        // The source's own skeleton.
        let stick = stick_figure(&sm, &smap, smap.leg_length * 0.07);
        let l = layout(&stick, &[ci], &row, row.ground, row.travel);
        let shot = Shot {
            clip: ci as u32,
            view: side_view(l.lo, l.hi, row.travel, aspect),
            poses: l.poses,
            ground: (l.lo, l.hi),
            label: format!("{label}: source skeleton"),
            figures: spread_note(format!("stride {t0:.2}-{t1:.2} s, {:.2} m", row.travel.length()), l.spread),
            slot: (r, 0),
        };
        sticks.push((stick, shot));
        let mut mrow = Vec::new();
        for (j, (tm, tmap)) in tg.iter().enumerate() {
            let tgt = Rigged { model: tm, map: tmap };
            let plan = Plan::new(&src, &tgt);
            let vars = retarget_variants(&src, ci, &tgt, &row.times);
            let ground = plan.c * row.ground * plan.k;
            let first = base_clips[j] + added[j].len();
            let mut probe = tm.clone();
            for v in &vars {
                let name = format!("{label} {}", v.variant);
                probe.clips.push(retarget::frames_to_clip(name, &plan, &tm.skeleton, &row.times, &v.frames));
            }
            // One layout and view for the three variants, framing all of them.
            let travel = plan.c * row.travel * plan.k;
            let clips: Vec<usize> = (0..vars.len()).map(|k| base_clips[j] + k).collect();
            let l = layout(&probe, &clips, &row, ground, travel);
            let view = side_view(l.lo, l.hi, travel, aspect);
            for (k, v) in vars.iter().enumerate() {
                tshots[j].push(Shot {
                    clip: (first + k) as u32,
                    poses: l.poses.clone(),
                    view,
                    ground: (l.lo, l.hi),
                    label: format!("{}: {}", tnames[j].0, v.variant.replace('+', " + ")),
                    figures: figures(&v.metrics),
                    slot: (r, 1 + 3 * j + k),
                });
                mrow.push(v.metrics);
            }
            added[j].extend(probe.clips.drain(base_clips[j]..));
        }
        table.push(mrow);
    }
    let mut grid_v: Vec<Vec<Option<Variant>>> = (0..3).map(|_| vec![None; 10]).collect();
    let mut put = |s: &Shot, image: RgbaImage| {
        eprintln!("  {}: {}", s.label, s.figures);
        grid_v[s.slot.0][s.slot.1] = Some(Variant {
            label: s.label.clone(),
            image,
            triangles: None,
            draw_ms: None,
            frame_ms: None,
            figures: s.figures.clone(),
        });
    };
    for (m, s) in &sticks {
        let img = draw(ctx, m, (w, h), std::slice::from_ref(s))?;
        put(s, img.into_iter().next().unwrap());
    }
    for (j, (tm, _)) in tg.iter_mut().enumerate() {
        tm.clips.append(&mut added[j]);
        let imgs = draw(ctx, tm, (w, h), &tshots[j])?;
        for (s, img) in tshots[j].iter().zip(imgs) {
            put(s, img);
        }
    }
    let variants: Vec<Variant> = grid_v.into_iter().flatten().map(|v| v.expect("every cell drawn")).collect();
    let rows: Vec<Vec<Cell>> = variants.chunks(10).map(|r| r.iter().map(super::experiments::cell).collect()).collect();
    let image = grid::compose(
        "retarget: CMU walk, CMU hop and the built-in's run onto CesiumMan, the built-in and Gobot",
        &rows,
    );
    Ok(Experiment { name: "retarget", image, diff: None, caption: caption(&table, &strides), variants })
}

/// The source cell's figures, with the frames' extra spacing when there is one.
fn spread_note(s: String, spread: f32) -> String {
    if spread > 0.0 {
        format!("{s}, frames +{spread:.2} m apart")
    } else {
        s
    }
}

fn caption(t: &[Vec<Metrics>], strides: &[(&str, f32, f32)]) -> String {
    let s: Vec<String> = strides.iter().map(|(l, d, m)| format!("{l} {d:.2} s, {m:.2} m")).collect();
    // Per target (CesiumMan, built-in, Gobot): naive, adjusted, adjusted + cleanup.
    let (walk, gobot) = (&t[0], 6);
    format!(
        "Rows: the CMU walk and hop takes (BVH, no mesh: drawn as stick figures of their skeleton, left bones \
         blue, right red) and the built-in's run. Columns: the source itself, then the naive, adjusted and \
         adjusted + cleanup retargets onto CesiumMan, the built-in and Gobot, made as `horde retarget` makes \
         them. Each cell shows {FRAMES} frames over one stride of the source, from one foot strike to its next \
         (the stride that covers the most ground: {}), seen from the side on the ground plane y = 0. A clip in \
         place is moved by the ground's travel, so a planted foot stands still; where the frames would overlap \
         they are set further apart along the path (each group of cells by its own amount; the source cell gives \
         its own), so a planted foot then steps forward by that much between frames. Captions: the metrics `horde retarget --report` prints for \
         the variant, over the whole clip: foot sliding p95 during the source's contacts (target units a \
         second: metres for the built-in, the files' own units for CesiumMan and Gobot), the mean hand and \
         foot path error and the ground penetration (ankles and toes below their rest height), both as \
         fractions of the target's leg length L. Naive copies local rotations onto bones whose rest \
         orientations differ, so CesiumMan and Gobot tumble (walk path error {:.2} and {:.2} L) and the feet \
         skate ({:.2} u/s on CesiumMan); adjusted walks upright ({:.2} L, {:.2} u/s) and the cleanup plants \
         the contacts ({:.3} u/s). The built-in's run onto the built-in is the identity (naive = adjusted). \
         Gobot's feet do not hang from its shins, so the cleanup moves them by their own translation; they \
         sink ({:.2} L on the walk) in every adjusted cell.",
        s.join("; "),
        walk[0].effector_error_mean,
        walk[gobot].effector_error_mean,
        walk[0].sliding_p95,
        walk[1].effector_error_mean,
        walk[1].sliding_p95,
        walk[2].sliding_p95,
        walk[1 + gobot].penetration,
    )
}
