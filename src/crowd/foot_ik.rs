//! CPU IK corrections for the crowd: foot placement on the terrain and an optional look-at,
//! written as [`IkInstanceGpu`] overrides that the GPU FK pass applies one frame later
//! (exactly as [`apply_overrides`] does on the CPU).
//!
//! Per instance ([`solve`]):
//!
//! 1. The pose is sampled with the oracle ([`sample_blended`] + [`local_to_model`]).
//! 2. **Planted weight.** Per foot, the *contact height* is the lower of two sole points above
//!    the animated ground plane (the agent root's ground, model y = 0): the toe joint (the ball
//!    of the foot, on the sole) and the *sole point*, the point the rest pose puts on the ground
//!    below the ankle, carried rigidly with the foot. Weight 1 up to [`PLANT_FULL`] leg
//!    lengths, fading (smoothstep) to 0 at [`PLANT_NONE`] leg lengths: 1 in stance, 0 in swing.
//! 3. **Target.** The animated foot is moved as a rigid body from the animated ground plane
//!    onto the terrain's tangent plane under the ankle: with `g0` the animated ground point
//!    below the ankle, `g1` the terrain point there and `A` the rotation taking world up onto
//!    the terrain normal, every point `p` of the foot goes to `g1 + A (p - g0)`. The ankle
//!    target is therefore `terrain(x, z) + A (0, animated ankle height, 0)`: the animated
//!    height transferred onto the terrain, measured along the normal (so a flat foot lies flat
//!    on the slope instead of dipping `h (1 - cos slope)` into it), and the foot's orientation
//!    target is `A` times its animated orientation (heel strike and toe-off keep their pitch
//!    relative to the ground).
//! 4. **Pelvis.** The pelvis drops by the largest (planted-weighted) drop either foot needs so
//!    its target is no farther from the hip than the animated leg extension (or `soften` of
//!    the leg length, whichever is longer), never rises, and drops at most
//!    [`MAX_DROP_FRAC`] of the leg length. The world drop is converted into the pelvis node's
//!    parent space (inverse world, then inverse parent model matrix) for `pelvis_offset`.
//! 5. **Legs.** FK again with the offset, then [`TwoBoneJob`] on thigh-shin-foot with the pole
//!    along the animated knee's forward direction (the thigh's rest forward carried by the
//!    animated pose) and the derived hinge; then the foot is turned to its orientation target.
//! 6. **Look-at** (optional): neck-head [`CcdJob`] in aim mode (head forward through the
//!    target), cone limits of [`LOOK_SWING_MAX_DEG`] swing and [`LOOK_TWIST_MAX_DEG`] twist,
//!    measured from the sampled rotations.
//!
//! Entries hold absolute local rotations (`sampled * correction`), thigh, shin and foot per
//! leg with a non-zero planted weight (at most 6), then neck and head (2): at most 8.
//!
//! **FK/IK blend by depth.** Bones near the root stay more FK than bones near the terminals.
//! Each entry's weight is the planted (or look) weight shaped by a per-joint depth factor
//! `k` ([`LEG_DEPTH`], [`LOOK_DEPTH`]):
//!
//! * legs: `weight = w^(1/k)`, thigh `k = 0.8`, shin `0.9`, foot `1.0`. While a foot plants
//!   or lifts (0 < w < 1) the thigh follows the IK less than the shin, the shin less than the
//!   foot; fully planted (w = 1) every leg entry has weight 1, so the foot lands exactly on
//!   the target. (A plain product `k * w` would leave the thigh 20 % FK at full plant: on a
//!   20 degree slope the ankle then misses by several centimetres, which is no foot IK.)
//! * look-at: `weight = k * look_weight`, neck `k = 0.5`, head `1.0`: there is no contact to
//!   keep, so the neck turns half way, the head all the way (relative to its parent). A
//!   weighted correction is the same rotation about the same axis by a smaller angle, so it
//!   stays within the cone limits.
//!
//! Never NaN: non-finite inputs or results give [`IkInstanceGpu::NONE`]. Characters are
//! assumed upright (the crowd's world matrices are), with uniform scale.

use super::agents::Crowd;
use super::terrain::Terrain;
use crate::anim::ik::apply::apply_overrides;
use crate::anim::ik::{rotation_of, shortest_arc, CcdJob, JointLimit, TwoBoneJob};
use crate::anim::{local_to_model, sample_model, Layer, MAX_LAYERS};
use crate::asset::rig::{self, RigMap};
use crate::asset::{Model, Transform};
use crate::passes::types::{IkEntryGpu, IkInstanceGpu, MAX_IK_ENTRIES};
use glam::{Mat4, Quat, Vec3};
use rayon::prelude::*;
use std::time::Instant;

/// Contact height (fraction of leg length) up to which a foot is fully planted.
pub const PLANT_FULL: f32 = 0.02;
/// Contact height (fraction of leg length) from which a foot is fully in swing.
pub const PLANT_NONE: f32 = 0.07;
/// Largest pelvis drop, as a fraction of the (shorter) leg length.
pub const MAX_DROP_FRAC: f32 = 0.3;
/// Depth factors of thigh, shin and foot (see the module docs).
pub const LEG_DEPTH: [f32; 3] = [0.8, 0.9, 1.0];
/// Depth factors of neck and head.
pub const LOOK_DEPTH: [f32; 2] = [0.5, 1.0];
/// Look-at cone limits, per joint, relative to the sampled rotation.
pub const LOOK_SWING_MAX_DEG: f32 = 45.0;
pub const LOOK_TWIST_MAX_DEG: f32 = 60.0;
/// Instances solved per rayon task in [`solve_crowd`].
const CHUNK: usize = 32;

/// One leg of the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    pub thigh: u32,
    pub shin: u32,
    pub foot: u32,
    pub toe: u32,
    /// Thigh plus shin length (model units, rest pose).
    pub length: f32,
    /// Ankle height above the ground in the rest pose (model units).
    pub rest_height: f32,
    /// Ankle to the ground point below it in the rest pose, in the foot's local space.
    pub sole: Vec3,
    /// The character's forward (+Z) in the thigh's local space (rest pose): the knee's pole.
    pub knee_forward: Vec3,
}

/// Joints the IK moves, found by the rig mapping (asset::rig).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkRig {
    /// The node `pelvis_offset` moves (`hips`).
    pub pelvis: u32,
    /// Left, right.
    pub legs: [Leg; 2],
    pub neck: u32,
    pub head: u32,
    /// The head's forward (model +Z at rest), in the head's local space.
    pub head_forward: Vec3,
    /// Twist axes of neck and head (the bone direction, neck to head; the head's up), local.
    pub look_axes: [Vec3; 2],
}

impl IkRig {
    /// The rig of a humanoid, from its rig mapping (asset::rig): hips, thigh, shin, foot and
    /// toes per side (toes optional: the sole point alone then measures contact), neck and
    /// head; each leg and the neck-head pair parent-to-child, poles and forwards along the
    /// mapping's forward. `None` when there is no such rig ([`IkRig::from_model_why`] says why).
    pub fn from_model(model: &Model) -> Option<IkRig> {
        Self::from_model_why(model).ok()
    }

    /// [`IkRig::from_model`], or why the model has no IK rig.
    pub fn from_model_why(model: &Model) -> Result<IkRig, String> {
        Self::from_map_why(model, &crate::asset::rig::map(model))
    }

    /// The IK rig of `model` under the mapping `map`, or why it has none.
    pub fn from_map_why(model: &Model, map: &RigMap) -> Result<IkRig, String> {
        if let Some(r) = map.not_humanoid_reason() {
            return Err(r);
        }
        Self::from_rig(model, map)
    }

    /// The IK rig of a mapped humanoid.
    pub fn from_rig(model: &Model, map: &RigMap) -> Result<IkRig, String> {
        let skel = &model.skeleton;
        let name = |b: usize| rig::BONES[b];
        let get = |b: usize| map.get(b).ok_or_else(|| format!("no {} bone", name(b)));
        let child_of = |c: u32, p: u32| skel.nodes[c as usize].parent == Some(p);
        let local: Vec<Transform> = skel.nodes.iter().map(|n| n.rest).collect();
        let mut rest = vec![Mat4::IDENTITY; local.len()];
        local_to_model(skel, &local, &mut rest);
        let pos = |j: u32| rest[j as usize].w_axis.truncate();
        let inv_rot = |j: u32| rotation_of(&rest[j as usize]).conjugate();
        let forward = Vec3::from(map.forward);
        let leg = |side: usize| -> Result<Leg, String> {
            let b = rig::side_base(side);
            let (thigh, shin, foot) = (get(b + rig::THIGH)?, get(b + rig::SHIN)?, get(b + rig::FOOT)?);
            let toe = map.get(b + rig::TOES).filter(|&t| child_of(t, foot)).unwrap_or(foot);
            for (c, p, cb, pb) in [(shin, thigh, rig::SHIN, rig::THIGH), (foot, shin, rig::FOOT, rig::SHIN)] {
                if !child_of(c, p) {
                    return Err(format!("{} is not a child of {}", name(b + cb), name(b + pb)));
                }
            }
            let length = pos(thigh).distance(pos(shin)) + pos(shin).distance(pos(foot));
            if length.is_nan() || length <= 1e-4 {
                return Err(format!("leg {} has no length", ["L", "R"][side]));
            }
            let rest_height = pos(foot).y.max(0.0);
            Ok(Leg {
                thigh,
                shin,
                foot,
                toe,
                length,
                rest_height,
                sole: inv_rot(foot) * Vec3::new(0.0, -rest_height, 0.0),
                knee_forward: inv_rot(thigh) * forward,
            })
        };
        let legs = [leg(0)?, leg(1)?];
        let (pelvis, neck, head) = (get(rig::HIPS)?, get(rig::NECK)?, get(rig::HEAD)?);
        if !child_of(head, neck) {
            return Err("head is not a child of neck".into());
        }
        let neck_dir = (pos(head) - pos(neck)).normalize_or(Vec3::Y);
        Ok(IkRig {
            pelvis,
            legs,
            neck,
            head,
            head_forward: inv_rot(head) * forward,
            look_axes: [inv_rot(neck) * neck_dir, inv_rot(head) * Vec3::Y],
        })
    }
}

/// What [`solve`] and [`solve_crowd`] do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSettings {
    /// IK only for instances within this distance (m) of the camera.
    pub range_m: f32,
    /// At most this many instances are solved per frame (the first ones in range).
    pub max_instances: usize,
    /// Foot placement and pelvis drop.
    pub foot_ik: bool,
    /// World-space point the heads turn towards (e.g. the camera); `None`: no look-at.
    pub look_at: Option<Vec3>,
    /// Weight of the look-at in [0, 1].
    pub look_weight: f32,
    /// Two-bone soft limit in [0, 1] (see [`TwoBoneJob::soften`]).
    pub soften: f32,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings { range_m: 25.0, max_instances: 512, foot_ik: true, look_at: None, look_weight: 1.0, soften: 0.97 }
    }
}

/// What one [`solve`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkStats {
    /// Planted weight of each foot, in [0, 1].
    pub planted: [f32; 2],
    /// World metres the pelvis was lowered (>= 0).
    pub pelvis_drop_m: f32,
    /// The drop hit [`MAX_DROP_FRAC`] of the leg length.
    pub drop_clamped: bool,
    /// Per leg: the two-bone solve reached its target (false also when not solved).
    pub reached: [bool; 2],
    /// Look-at: remaining angle (radians) between the head's forward and the target, as
    /// solved (before the depth weights).
    pub look_error_rad: Option<f32>,
}

/// Per-thread buffers for [`solve`]; sized on first use.
#[derive(Clone, Debug, Default)]
pub struct IkScratch {
    sampled: Vec<Transform>,
    local: Vec<Transform>,
    anim: Vec<Mat4>,
    model: Vec<Mat4>,
}

impl IkScratch {
    pub fn new(model: &Model) -> IkScratch {
        let mut s = IkScratch::default();
        s.resize(model.skeleton.nodes.len());
        s
    }

    fn resize(&mut self, n: usize) {
        self.sampled.resize(n, Transform::IDENTITY);
        self.local.resize(n, Transform::IDENTITY);
        self.anim.resize(n, Mat4::IDENTITY);
        self.model.resize(n, Mat4::IDENTITY);
    }
}

/// Planted weight from a contact height (world m) and the leg length (world m).
fn plant_weight(contact: f32, leg: f32) -> f32 {
    let (a, b) = (PLANT_FULL * leg, PLANT_NONE * leg);
    let x = ((contact - a) / (b - a)).clamp(0.0, 1.0);
    let w = 1.0 - x * x * (3.0 - 2.0 * x);
    if w.is_finite() {
        w
    } else {
        0.0
    }
}

/// Animated contact of one foot: (contact height above the animated ground, world m), from
/// model-space matrices `m`.
fn contact_height(leg: &Leg, world: &Mat4, m: &[Mat4]) -> f32 {
    let root_y = world.w_axis.y;
    let sole = world.transform_point3(m[leg.foot as usize].transform_point3(leg.sole));
    let toe = world.transform_point3(m[leg.toe as usize].w_axis.truncate());
    sole.y.min(toe.y) - root_y
}

/// The rigid move of an animated foot from the animated ground plane onto the terrain's
/// tangent plane under `ankle` (world): (rotation A, function p -> g1 + A (p - g0)).
fn ground_transfer(terrain: &Terrain, ankle: Vec3, root_y: f32) -> (Quat, Vec3, Vec3) {
    let g1 = Vec3::new(ankle.x, terrain.height(ankle.x, ankle.z), ankle.z);
    let g0 = Vec3::new(ankle.x, root_y, ankle.z);
    let tilt = shortest_arc(Vec3::Y, terrain.normal(ankle.x, ankle.z));
    (tilt, g0, g1)
}

/// Per-foot plan: planted weight, world ankle target, world tilt, the pelvis drop it needs,
/// and the hip-to-target distance the leg may take.
struct FootPlan {
    w: f32,
    target: Vec3,
    tilt: Quat,
    drop: f32,
    allowed: f32,
}

/// IK corrections of one instance. See the module docs.
pub fn solve(
    model: &Model,
    rig: &IkRig,
    world: Mat4,
    layers: &[Layer; MAX_LAYERS],
    terrain: &Terrain,
    settings: &IkSettings,
    s: &mut IkScratch,
) -> (IkInstanceGpu, IkStats) {
    let mut stats = IkStats::default();
    let skel = &model.skeleton;
    s.resize(skel.nodes.len());
    let look = settings.look_at.filter(|t| t.is_finite() && settings.look_weight > 0.0);
    if !world.is_finite() || (!settings.foot_ik && look.is_none()) {
        return (IkInstanceGpu::NONE, stats);
    }
    let inv_world = world.inverse();
    if !inv_world.is_finite() {
        return (IkInstanceGpu::NONE, stats);
    }
    sample_model(model, layers, &mut s.sampled);
    local_to_model(skel, &s.sampled, &mut s.anim);
    s.local.copy_from_slice(&s.sampled);
    let scale = world.y_axis.truncate().length();
    let root_y = world.w_axis.y;
    let soften = if settings.soften.is_finite() { settings.soften.clamp(0.0, 1.0) } else { 1.0 };

    let mut out = IkInstanceGpu::NONE;
    let push = |out: &mut IkInstanceGpu, node: u32, w: f32, q: Quat| {
        if w > 0.0 && (out.count as usize) < MAX_IK_ENTRIES {
            out.entries[out.count as usize] =
                IkEntryGpu { node, weight: w.min(1.0), _pad0: 0, _pad1: 0, rotation: q.normalize().to_array() };
            out.count += 1;
        }
    };

    if settings.foot_ik {
        let plans = rig.legs.map(|leg| {
            let a = &s.anim;
            let chain = leg.length * scale;
            let ankle = world.transform_point3(a[leg.foot as usize].w_axis.truncate());
            let hip = world.transform_point3(a[leg.thigh as usize].w_axis.truncate());
            let w = plant_weight(contact_height(&leg, &world, a), chain);
            let (tilt, g0, g1) = ground_transfer(terrain, ankle, root_y);
            let target = g1 + tilt * (ankle - g0);
            let allowed = hip.distance(ankle).max(soften * chain).min(chain * 0.9999);
            let v = target - hip;
            let h2 = allowed * allowed - (v.x * v.x + v.z * v.z);
            let need = if h2 > 0.0 { -v.y - h2.sqrt() } else { -v.y };
            FootPlan { w, target, tilt, drop: need.max(0.0) * w, allowed }
        });
        let max_drop = MAX_DROP_FRAC * rig.legs[0].length.min(rig.legs[1].length) * scale;
        let want = plans[0].drop.max(plans[1].drop);
        let drop = want.min(max_drop);
        stats.drop_clamped = want > max_drop;
        stats.pelvis_drop_m = drop;
        stats.planted = [plans[0].w, plans[1].w];
        if drop > 0.0 {
            let off_model = inv_world.transform_vector3(Vec3::new(0.0, -drop, 0.0));
            let parent = skel.nodes[rig.pelvis as usize].parent.map_or(Mat4::IDENTITY, |p| s.anim[p as usize]);
            let off = parent.inverse().transform_vector3(off_model);
            if off.is_finite() {
                s.local[rig.pelvis as usize].translation += off;
                out.pelvis_offset = [off.x, off.y, off.z, 0.0];
            }
        }
        local_to_model(skel, &s.local, &mut s.model);
        for (k, (leg, plan)) in rig.legs.iter().zip(&plans).enumerate() {
            if plan.w <= 0.0 {
                continue;
            }
            let m = &s.model;
            let pole = rotation_of(&m[leg.thigh as usize]) * leg.knee_forward;
            let chain = leg.length * scale;
            let job = TwoBoneJob {
                start: m[leg.thigh as usize],
                mid: m[leg.shin as usize],
                end: m[leg.foot as usize],
                target: inv_world.transform_point3(plan.target),
                pole,
                mid_axis: None,
                weight: 1.0,
                soften: soften.max(plan.allowed / chain).min(1.0),
                twist_angle: 0.0,
            };
            if let Ok(c) = job.run() {
                let (t, sh) = (leg.thigh as usize, leg.shin as usize);
                s.local[t].rotation = (s.local[t].rotation * c.start).normalize();
                s.local[sh].rotation = (s.local[sh].rotation * c.mid).normalize();
                stats.reached[k] = c.reached;
            }
        }
        local_to_model(skel, &s.local, &mut s.model);
        let world_rot = rotation_of(&world);
        for (leg, plan) in rig.legs.iter().zip(&plans) {
            if plan.w <= 0.0 {
                continue;
            }
            // Desired model rotation of the foot: the animated one, tilted onto the slope.
            let tilt_ms = world_rot.conjugate() * plan.tilt * world_rot;
            let want = tilt_ms * rotation_of(&s.anim[leg.foot as usize]);
            let parent = rotation_of(&s.model[leg.shin as usize]);
            s.local[leg.foot as usize].rotation = (parent.conjugate() * want).normalize();
            let w = plan.w;
            push(&mut out, leg.thigh, w.powf(1.0 / LEG_DEPTH[0]), s.local[leg.thigh as usize].rotation);
            push(&mut out, leg.shin, w.powf(1.0 / LEG_DEPTH[1]), s.local[leg.shin as usize].rotation);
            push(&mut out, leg.foot, w.powf(1.0 / LEG_DEPTH[2]), s.local[leg.foot as usize].rotation);
        }
        local_to_model(skel, &s.local, &mut s.model);
    } else {
        local_to_model(skel, &s.local, &mut s.model);
    }

    if let Some(target) = look {
        let (neck, head) = (rig.neck as usize, rig.head as usize);
        let root = skel.nodes[neck].parent.map_or(Mat4::IDENTITY, |p| s.model[p as usize]);
        let chain_local = [s.local[neck], s.local[head]];
        let frames = [s.sampled[neck].rotation.normalize(), s.sampled[head].rotation.normalize()];
        let limits = rig.look_axes.map(look_limit);
        let mut rotations = [Quat::IDENTITY; 2];
        let mut chain_model = [Mat4::IDENTITY; 2];
        let mut job = CcdJob {
            root,
            local: &chain_local,
            limits: &limits,
            limit_frames: Some(&frames),
            stiffness: &[1.0, 1.0],
            target: inv_world.transform_point3(target),
            end_offset: Vec3::ZERO,
            aim_axis: Some(rig.head_forward),
            max_iterations: 12,
            tolerance: 1e-3,
            rotations: &mut rotations,
            model: &mut chain_model,
        };
        if let Ok(report) = job.run() {
            stats.look_error_rad = Some(report.error);
            let lw = settings.look_weight.min(1.0);
            push(&mut out, rig.neck, LOOK_DEPTH[0] * lw, rotations[0]);
            push(&mut out, rig.head, LOOK_DEPTH[1] * lw, rotations[1]);
        }
    }

    if out.count == 0 {
        return (IkInstanceGpu::NONE, stats);
    }
    out.pelvis_node = rig.pelvis;
    let finite = out.pelvis_offset.iter().all(|v| v.is_finite())
        && out.entries.iter().all(|e| e.weight.is_finite() && e.rotation.iter().all(|v| v.is_finite()));
    if !finite {
        return (IkInstanceGpu::NONE, IkStats::default());
    }
    (out, stats)
}

/// The look-at cone limit about a joint's twist axis `axis` (local space).
pub fn look_limit(axis: Vec3) -> JointLimit {
    let twist = LOOK_TWIST_MAX_DEG.to_radians();
    JointLimit::Cone {
        twist_axis: axis,
        swing_max: LOOK_SWING_MAX_DEG.to_radians(),
        twist_min: -twist,
        twist_max: twist,
    }
}

/// What [`solve_crowd`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CrowdIkStats {
    /// Instances solved (in range and within `max_instances`).
    pub solved: usize,
    /// Sum of the per-instance solve times (microseconds, summed over threads).
    pub micros_total: f64,
}

/// Which agents [`solve_crowd`] solves, into `out` (ascending): the first `max_instances`, in
/// agent order, whose root is within `range_m` of `camera`, and, given `among` (ascending
/// agent indices: the ones the renderer can draw this frame, `frame::Renderer::prepare`),
/// only agents in it. An agent the renderer leaves out is outside the view, so its IK would
/// change no pixel. Returns how many.
pub fn select_in_range(
    crowd: &Crowd,
    camera: Vec3,
    settings: &IkSettings,
    among: Option<&[u32]>,
    out: &mut Vec<u32>,
) -> usize {
    out.clear();
    let r2 = settings.range_m * settings.range_m;
    let near = |i: &u32| crowd.world(*i as usize).w_axis.truncate().distance_squared(camera) <= r2;
    let cap = settings.max_instances;
    match among {
        Some(ids) => out.extend(ids.iter().copied().filter(|&i| (i as usize) < crowd.len()).filter(near).take(cap)),
        None => out.extend((0..crowd.len() as u32).filter(near).take(cap)),
    }
    out.len()
}

/// IK overrides of the agents [`select_in_range`] picks (with `among`), compact: `out[k]` for
/// agent `agents[k]` (ascending), nothing for the rest, so the cost follows the solved agents,
/// not the crowd. Parallel over chunks (rayon); every result depends only on its own inputs, so
/// the output is the same as a sequential loop's, bit for bit.
pub fn solve_crowd(
    model: &Model,
    rig: &IkRig,
    crowd: &Crowd,
    terrain: &Terrain,
    camera: Vec3,
    settings: &IkSettings,
    among: Option<&[u32]>,
    out: &mut Vec<IkInstanceGpu>,
    agents: &mut Vec<u32>,
) -> CrowdIkStats {
    let solved = select_in_range(crowd, camera, settings, among, agents);
    out.clear();
    out.resize(agents.len(), IkInstanceGpu::NONE);
    let micros_total = out
        .par_chunks_mut(CHUNK)
        .zip(agents.par_chunks(CHUNK))
        .map_init(
            || IkScratch::new(model),
            |scratch, (chunk, ids)| {
                let mut micros = 0.0;
                for (o, &i) in chunk.iter_mut().zip(ids) {
                    let (i, t0) = (i as usize, Instant::now());
                    *o = solve(model, rig, crowd.world(i), &crowd.layers(i), terrain, settings, scratch).0;
                    micros += t0.elapsed().as_secs_f64() * 1e6;
                }
                micros
            },
        )
        .sum();
    CrowdIkStats { solved, micros_total }
}

/// Ground contact of each foot (left, right) posed with `ik` applied (as the GPU applies it):
/// `(error, planted)`, where `planted` is a planted weight of 1 in the animation and `error`
/// (world m) is, for the foot's contact point (of the toe joint and the sole point below the
/// ankle, the one lower in the animation), `|height above the terrain under it - its animated
/// height above the animated ground|`: 0 when the animated contact is transferred exactly
/// onto the terrain. With [`IkInstanceGpu::NONE`]: the error of plain FK.
pub fn foot_contact_errors(
    model: &Model,
    rig: &IkRig,
    world: Mat4,
    layers: &[Layer; MAX_LAYERS],
    terrain: &Terrain,
    ik: &IkInstanceGpu,
) -> Vec<(f32, bool)> {
    let skel = &model.skeleton;
    let n = skel.nodes.len();
    let mut local = vec![Transform::IDENTITY; n];
    let mut anim = vec![Mat4::IDENTITY; n];
    let mut posed = vec![Mat4::IDENTITY; n];
    sample_model(model, layers, &mut local);
    local_to_model(skel, &local, &mut anim);
    apply_overrides(&mut local, ik);
    local_to_model(skel, &local, &mut posed);
    let root_y = world.w_axis.y;
    let scale = world.y_axis.truncate().length();
    rig.legs
        .iter()
        .map(|leg| {
            let sole = |m: &[Mat4]| world.transform_point3(m[leg.foot as usize].transform_point3(leg.sole));
            let toe = |m: &[Mat4]| world.transform_point3(m[leg.toe as usize].w_axis.truncate());
            let (a_sole, a_toe) = (sole(&anim), toe(&anim));
            let planted = plant_weight(a_sole.y.min(a_toe.y) - root_y, leg.length * scale) >= 1.0;
            let (a, p) = if a_toe.y < a_sole.y { (a_toe, toe(&posed)) } else { (a_sole, sole(&posed)) };
            let err = ((p.y - terrain.height(p.x, p.z)) - (a.y - root_y)).abs();
            (err, planted)
        })
        .collect()
}

#[cfg(test)]
#[path = "foot_ik_tests.rs"]
mod tests;
