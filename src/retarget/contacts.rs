//! Foot contacts: found in the source motion, kept planted on the retargeted target.
//!
//! **Detection** ([`detect`]): per side and sample, the source foot's contact point (the
//! lower of the sole point under the ankle and the toe joint: [`FootGeom`]) is low when within [`HEIGHT_FRAC`] leg lengths of the lowest height it visits in the clip
//! (its 5th percentile, so the ground is found from the motion). The *ground velocity* is the
//! median horizontal velocity of the low ankles: about zero for a clip with root motion, minus
//! the walking speed for one in place (the ground slides under a treadmill walk), refined
//! once from the contact runs' own displacement. A low point is in contact when it moves with
//! the ground, within [`SPEED_FRAC`] leg lengths a second.
//! Runs shorter than [`MIN_RUN`] samples are dropped and gaps shorter than it filled.
//!
//! **Planting** ([`plant`]): during a run the foot's slip against the ground (moving with the
//! ground velocity carried into the target's frame and scaled by the leg ratio) is summed
//! outwards from the run's middle sample, per step the slower of its heel and ball points
//! ([`slip`]: a rolling foot keeps one still), and the ankle is moved back by it, by the two-bone IK (anim::ik::TwoBoneJob) on thigh, shin and foot,
//! pole along the knee's forward; the foot keeps its retargeted world rotation. The weight is
//! 1 within the run and ramps linearly to 0 over [`BLEND`] samples before and after it.

use super::{posed_model, Rigged};
use crate::anim::ik::{rotation_of, TwoBoneJob};
use crate::anim::local_to_model;
use crate::asset::rig;
use crate::asset::{Model, Transform};
use glam::{Mat4, Vec3};

pub const HEIGHT_FRAC: f32 = 0.05;
pub const SPEED_FRAC: f32 = 0.25;
pub const MIN_RUN: usize = 3;

pub const BLEND: usize = 4;

/// Per foot (a humanoid's: left, right), per sample: in contact.
#[derive(Clone, Debug, Default)]
pub struct Contacts {
    pub sides: Vec<Vec<bool>>,
    /// The ground's horizontal velocity under the feet, source model units a second.
    pub ground_velocity: Vec3,
}

impl Contacts {
    /// Runs of contact per side: (first, last) sample, inclusive.
    pub fn runs(&self, side: usize) -> Vec<(usize, usize)> {
        runs_where(&self.sides[side], true)
    }
}

/// Runs of samples equal to `value`: (first, last), inclusive.
fn runs_where(v: &[bool], value: bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        if v[i] == value {
            let a = i;
            while i + 1 < v.len() && v[i + 1] == value {
                i += 1;
            }
            out.push((a, i));
        }
        i += 1;
    }
    out
}

/// The `p` quantile (0 to 1, nearest rank) of `v`, sorting it; 0 for none.
pub(super) fn percentile(v: &mut [f32], p: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f32 * p).round() as usize]
}

/// Horizontal velocity of a path sampled at `times` (central differences).
pub fn velocities(path: &[Vec3], times: &[f32]) -> Vec<Vec3> {
    let n = path.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = times[b] - times[a];
            if dt <= 0.0 {
                return Vec3::ZERO;
            }
            let d = (path[b] - path[a]) / dt;
            Vec3::new(d.x, 0.0, d.z)
        })
        .collect()
}

/// Where a foot meets the ground, per rig and side: the foot bone and its toes (if mapped
/// and below it), and the *sole point*: the ground point under the ankle in the rest pose,
/// carried rigidly with the foot. A foot's contact point in a pose is the lower of the sole
/// point and the toe joint (the heel, then the ball of the foot, as it rolls).
#[derive(Clone, Copy, Debug)]
pub struct FootGeom {
    pub foot: u32,
    pub toe: Option<u32>,
    /// Ankle to sole point, in the foot's frame.
    pub sole: Vec3,
}

impl FootGeom {
    pub fn new(r: &Rigged, side: usize) -> Option<FootGeom> {
        let b = rig::side_base(side);
        Some(Self::of(r.model, r.map.get(b + rig::FOOT)?, r.map.get(b + rig::TOES)))
    }
    /// The foot of node `foot` (and its toe joint, if any) of a model.
    pub fn of(model: &Model, foot: u32, toe: Option<u32>) -> FootGeom {
        let rest = super::rest_model(model);
        let p = |i: u32| rest[i as usize].w_axis.truncate();
        let ground = toe.map_or(p(foot).y, |t| p(t).y.min(p(foot).y));
        let h = (p(foot).y - ground).max(0.0);
        let sole = rotation_of(&rest[foot as usize]).conjugate() * Vec3::new(0.0, -h, 0.0);
        FootGeom { foot, toe, sole }
    }
    /// The contact point in a pose (model matrices): the lower of sole point and toe.
    pub fn contact(&self, m: &[Mat4]) -> Vec3 {
        let [sole, toe] = self.points(m);
        if toe.y < sole.y {
            toe
        } else {
            sole
        }
    }
    /// The sole point and the toe joint (the sole point again without toes).
    pub fn points(&self, m: &[Mat4]) -> [Vec3; 2] {
        let f = &m[self.foot as usize];
        let sole = f.w_axis.truncate() + rotation_of(f) * self.sole;
        [sole, self.toe.map_or(sole, |t| m[t as usize].w_axis.truncate())]
    }
}

/// How fast a foot slips against the ground moving at `ground`, between two poses `dt`
/// apart: the slower of its two points (a rolling foot keeps one of them still), and that
/// point's displacement minus the ground's.
pub fn slip(g: &FootGeom, a: &[Mat4], b: &[Mat4], dt: f32, ground: Vec3) -> (f32, Vec3) {
    let (pa, pb) = (g.points(a), g.points(b));
    let mut best = (f32::INFINITY, Vec3::ZERO);
    for k in 0..2 {
        let d = pb[k] - pa[k] - ground * dt;
        let d = Vec3::new(d.x, 0.0, d.z);
        let v = d.length() / dt;
        if v < best.0 {
            best = (v, d);
        }
    }
    best
}

/// Foot contacts of the source clip at `times`.
pub fn detect(source: &Rigged, clip: usize, times: &[f32]) -> Contacts {
    let feet = [FootGeom::new(source, 0), FootGeom::new(source, 1)];
    detect_feet(source.model, clip, &feet, source.map.leg_length, times, false)
}

/// Foot contacts of `clip` of `model` at `times`, for these feet (a humanoid's: left, right;
/// `None`: a foot not there) and a leg length (model units) the thresholds scale with.
/// `by_height`: every low sample is a contact, however the foot moves (a crowd clip: a foot
/// on the ground that moves slides, and planting stops it; hand-made cycles such as the Fox's
/// move a paw on the ground at speeds from a fifth to twice the ground's).
pub fn detect_feet(
    model: &Model,
    clip: usize,
    feet: &[Option<FootGeom>],
    leg: f32,
    times: &[f32],
    by_height: bool,
) -> Contacts {
    let leg = leg.max(1e-6);
    let posed: Vec<Vec<Mat4>> = times.iter().map(|&t| posed_model(model, &model.clips[clip], t)).collect();
    let nf = feet.len();
    let mut low: Vec<Vec<bool>> = vec![vec![false; times.len()]; nf];
    // Per foot and sample: the horizontal velocities of the sole point and the toe.
    let mut vel: Vec<Vec<[Vec3; 2]>> = vec![vec![[Vec3::ZERO; 2]; times.len()]; nf];
    for s in 0..nf {
        let Some(g) = feet[s] else { continue };
        let pts: Vec<[Vec3; 2]> = posed.iter().map(|p| g.points(p)).collect();
        let lowest: Vec<f32> = pts.iter().map(|p| p[0].y.min(p[1].y)).collect();
        let ground = percentile(&mut lowest.clone(), 0.05);
        low[s] = lowest.iter().map(|&y| y < ground + HEIGHT_FRAC * leg).collect();
        let v0 = velocities(&pts.iter().map(|p| p[0]).collect::<Vec<_>>(), times);
        let v1 = velocities(&pts.iter().map(|p| p[1]).collect::<Vec<_>>(), times);
        vel[s] = v0.into_iter().zip(v1).map(|(a, b)| [a, b]).collect();
    }
    // The ground velocity: the median over low samples of the slower point's velocity, first
    // against a still ground, then against that estimate, then over the contacts found.
    let median_of = |g: Vec3, pick: &dyn Fn(usize, usize) -> bool| {
        let (mut xs, mut zs) = (Vec::new(), Vec::new());
        for (s, side) in vel.iter().enumerate() {
            for (k, v) in side.iter().enumerate() {
                if pick(s, k) {
                    let w = if v[0].distance(g) <= v[1].distance(g) { v[0] } else { v[1] };
                    xs.push(w.x);
                    zs.push(w.z);
                }
            }
        }
        Vec3::new(percentile(&mut xs, 0.5), 0.0, percentile(&mut zs, 0.5))
    };
    let mut ground_velocity = median_of(Vec3::ZERO, &|s, k| low[s][k]);
    ground_velocity = median_of(ground_velocity, &|s, k| low[s][k]);
    let mut c = Contacts { sides: vec![Vec::new(); nf], ground_velocity: Vec3::ZERO };
    for pass in 0..2 {
        let bound = if by_height { f32::INFINITY } else { SPEED_FRAC * leg };
        for s in 0..nf {
            let mut on: Vec<bool> = low[s]
                .iter()
                .zip(&vel[s])
                .map(|(&l, v)| l && v[0].distance(ground_velocity).min(v[1].distance(ground_velocity)) < bound)
                .collect();
            clean(&mut on);
            c.sides[s] = on;
        }
        if pass == 0 {
            let sides = c.sides.clone();
            ground_velocity = median_of(ground_velocity, &|s, k| sides[s][k]);
        }
    }
    c.ground_velocity = ground_velocity;
    c
}

/// Fill gaps shorter than [`MIN_RUN`], then drop runs shorter than it.
fn clean(on: &mut [bool]) {
    let n = on.len();
    for (a, b) in runs_where(on, false) {
        if a > 0 && b + 1 < n && b + 1 - a < MIN_RUN {
            on[a..=b].fill(true);
        }
    }
    for (a, b) in runs_where(on, true) {
        if b + 1 - a < MIN_RUN {
            on[a..=b].fill(false);
        }
    }
}

/// A leg to plant: where its end meets the ground, and how the end is moved: by the two-bone
/// IK on `chain` (`upper`, `mid`, then `end`, each the parent of the next), or, with no chain,
/// by the end's own translation (a foot that hangs from elsewhere than its shin, as Gobot's
/// do from the hips).
#[derive(Clone, Copy, Debug)]
pub struct Leg {
    pub end: u32,
    /// (upper, mid) of the IK chain above `end`.
    pub chain: Option<(u32, u32)>,
    pub geom: FootGeom,
    /// The way the knee bends, in `upper`'s frame; `None`: the way it bends in each pose.
    pub knee: Option<Vec3>,
}

impl Leg {
    /// A humanoid's leg on side `side` (thigh, shin, foot, with its toes): a chain when they
    /// are one, else the foot alone (moved by its translation).
    pub fn humanoid(r: &Rigged, side: usize) -> Option<Leg> {
        let b = rig::side_base(side);
        let (upper, mid, end) = (r.map.get(b + rig::THIGH)?, r.map.get(b + rig::SHIN)?, r.map.get(b + rig::FOOT)?);
        let toe = r.map.get(b + rig::TOES);
        let mut leg = Self::chain(r.model, end, toe).filter(|l| l.chain == Some((upper, mid))).unwrap_or(Leg {
            end,
            chain: None,
            geom: FootGeom::of(r.model, end, toe),
            knee: None,
        });
        if leg.chain.is_some() {
            let rest = super::rest_model(r.model);
            leg.knee = Some(rotation_of(&rest[upper as usize]).conjugate() * Vec3::from(r.map.forward));
        }
        Some(leg)
    }

    /// The leg ending at node `end` (its parent and grandparent are the chain), touching the
    /// ground at `end`'s sole point or `toe`; `None` without two ancestors.
    pub fn chain(model: &Model, end: u32, toe: Option<u32>) -> Option<Leg> {
        let skel = &model.skeleton;
        let mid = skel.nodes[end as usize].parent?;
        let upper = skel.nodes[mid as usize].parent?;
        Some(Leg { end, chain: Some((upper, mid)), geom: FootGeom::of(model, end, toe), knee: None })
    }
}

/// Plant the target's feet during the source's contacts (see the module docs). A foot that is
/// not below its shin is moved by its own translation.
pub fn plant(target: &Rigged, plan: &super::Plan, contacts: &Contacts, times: &[f32], frames: &mut [Vec<Transform>]) {
    let ground = plan.c * contacts.ground_velocity * plan.k;
    let legs: Vec<Option<Leg>> = (0..2).map(|s| Leg::humanoid(target, s)).collect();
    plant_legs(&target.model.skeleton, &legs, contacts, ground, times, frames, false);
}

/// Plant `legs[i]` during `contacts.sides[i]` in `frames` (local poses at `times`) against a
/// ground moving at `ground` (model units a second). `cyclic`: the frames are a loop whose
/// last frame repeats the first (a crowd's walk), so a contact that runs over the seam is
/// planted as one and the seam stays closed.
pub fn plant_legs(
    skel: &crate::asset::Skeleton,
    legs: &[Option<Leg>],
    contacts: &Contacts,
    ground: Vec3,
    times: &[f32],
    frames: &mut [Vec<Transform>],
    cyclic: bool,
) {
    let n = times.len().min(frames.len());
    if n < 2 {
        return;
    }
    // Virtual sample indices: in a loop they run on past either end into the next cycle.
    let period = if cyclic { n - 1 } else { n };
    let dur = times[n - 1];
    let frame_of =
        |v: i64| if cyclic { v.rem_euclid(period as i64) as usize } else { v.clamp(0, n as i64 - 1) as usize };
    let time_of = |v: i64| {
        if cyclic {
            times[frame_of(v)] + v.div_euclid(period as i64) as f32 * dur
        } else {
            times[frame_of(v)]
        }
    };
    let mut model = vec![Mat4::IDENTITY; skel.nodes.len()];
    for (s, leg) in legs.iter().enumerate() {
        let (Some(leg), Some(on)) = (leg, contacts.sides.get(s)) else { continue };
        let runs = runs_of(&on[..period.min(on.len())], cyclic);
        // A foot down for the whole loop has no middle to hold it from: the slip would pile
        // up at the seam (a shuffle, a stand). It is left as animated.
        if cyclic && runs.len() == 1 && runs[0] == (0, period - 1) {
            continue;
        }
        for (i, &(a, z)) in runs.iter().enumerate() {
            let (a, z) = (a as i64, z as i64);
            let mid = (a + z) / 2;
            // Blends reach at most half way to the neighbouring runs, so a run's blend never
            // undoes its neighbour's planting (around the loop in a cycle).
            let (p, q) = (period as i64, runs.len());
            let prev_end = match (i, cyclic) {
                (0, true) => runs[q - 1].1 as i64 - p,
                (0, false) => -(2 * BLEND as i64) - 2,
                _ => runs[i - 1].1 as i64,
            };
            let next_start = match (i + 1 == q, cyclic) {
                (true, true) => runs[0].0 as i64 + p,
                (true, false) => n as i64 + 2 * BLEND as i64 + 2,
                _ => runs[i + 1].0 as i64,
            };
            let before = (BLEND as i64).min((a - prev_end - 1) / 2).max(0);
            let after = (BLEND as i64).min((next_start - z - 1) / 2).max(0);
            let (mut lo, mut hi) = (a - before, z + after);
            if !cyclic {
                (lo, hi) = (lo.max(0), hi.min(n as i64 - 1));
            }
            // The poses over the run and its blends, and the slip of the foot's slower point
            // accumulated outwards from the middle: the end is moved back by it, which keeps
            // the heel or ball still while the foot rolls as animated.
            let posed: Vec<Vec<Mat4>> = (lo..=hi)
                .map(|v| {
                    local_to_model(skel, &frames[frame_of(v)], &mut model);
                    model.clone()
                })
                .collect();
            let mut err = vec![Vec3::ZERO; posed.len()];
            let m = (mid - lo) as usize;
            for k in m + 1..posed.len() {
                let dt = time_of(lo + k as i64) - time_of(lo + k as i64 - 1);
                err[k] = err[k - 1] + slip(&leg.geom, &posed[k - 1], &posed[k], dt.max(1e-6), ground).1;
            }
            for k in (0..m).rev() {
                let dt = time_of(lo + k as i64 + 1) - time_of(lo + k as i64);
                err[k] = err[k + 1] - slip(&leg.geom, &posed[k], &posed[k + 1], dt.max(1e-6), ground).1;
            }
            for v in lo..=hi {
                let w = if v < a {
                    1.0 - (a - v) as f32 / (before + 1) as f32
                } else if v > z {
                    1.0 - (v - z) as f32 / (after + 1) as f32
                } else {
                    1.0
                };
                let k = (v - lo) as usize;
                solve_leg(skel, leg, &posed[k], err[k], w, &mut frames[frame_of(v)]);
            }
        }
    }
    if cyclic {
        frames[n - 1] = frames[0].clone();
    }
}

/// Move `leg`'s end back by `err` (weight `w`) in `pose`, keeping the end's world rotation.
fn solve_leg(skel: &crate::asset::Skeleton, leg: &Leg, model: &[Mat4], err: Vec3, w: f32, pose: &mut [Transform]) {
    let e = leg.end as usize;
    let p = |i: usize| model[i].w_axis.truncate();
    let Some((u, m)) = leg.chain.map(|(u, m)| (u as usize, m as usize)) else {
        // No chain: shift the end itself, in its parent's frame.
        let back = match skel.nodes[e].parent {
            Some(parent) => model[parent as usize].inverse().transform_vector3(err * w),
            None => err * w,
        };
        pose[e].translation -= back;
        return;
    };
    let target_pos = p(e) - err;
    let end_rot = rotation_of(&model[e]);
    let pole = match leg.knee {
        Some(k) => rotation_of(&model[u]) * k,
        None => {
            // The knee's side of the hip-to-end line, as it bends in this pose.
            let axis = (p(e) - p(u)).normalize_or_zero();
            let off = p(m) - p(u);
            off - axis * off.dot(axis)
        }
    };
    let mut job = TwoBoneJob::new(model[u], model[m], model[e], target_pos, pole);
    job.weight = w;
    let Ok(corr) = job.run() else { return };
    pose[u].rotation = (pose[u].rotation * corr.start).normalize();
    pose[m].rotation = (pose[m].rotation * corr.mid).normalize();
    let mut after = vec![Mat4::IDENTITY; skel.nodes.len()];
    local_to_model(skel, pose, &mut after);
    let mid_rot = rotation_of(&after[m]);
    pose[e].rotation = (mid_rot.conjugate() * end_rot).normalize();
}

/// Runs of `true` in `on`: (first, last), inclusive. `cyclic`: `on` is one period of a loop,
/// and a run over its end and start is one run, its last index past the end.
pub fn runs_of(on: &[bool], cyclic: bool) -> Vec<(usize, usize)> {
    let mut runs = runs_where(on, true);
    let n = on.len();
    if cyclic && runs.len() >= 2 && runs[0].0 == 0 && runs[runs.len() - 1].1 == n - 1 {
        let first = runs.remove(0);
        let last = runs.last_mut().expect("two runs");
        last.1 = n + first.1;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_gaps_fill_and_short_runs_drop() {
        let mut v = [true, true, true, false, true, true, false, false, false, true, false, false, false];
        clean(&mut v);
        assert_eq!(v, [true, true, true, true, true, true, false, false, false, false, false, false, false]);
        let c = Contacts { sides: vec![v.to_vec(), vec![false; 13]], ground_velocity: Vec3::ZERO };
        assert_eq!(c.runs(0), vec![(0, 5)]);
        assert!(c.runs(1).is_empty());
    }
}
