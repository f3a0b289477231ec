//! Locomotion analysis: a clip's ground speed and foot contact phases, from the motion itself,
//! and the clip's feet planted to agree with that speed.
//!
//! Contacts and the ground velocity come from contacts.rs ([`detect_feet`]). The body's own
//! velocity is the average horizontal velocity of the feet's contact points over the clip
//! (a cycle in place comes back to where it started: zero; a clip with root motion: its
//! travel). The clip's *speed* is the body's velocity against the ground's, so one number
//! serves both kinds of clip: the ground runs at minus the walking speed under a clip in
//! place, stands still under one with root motion. Contact phases are the contact runs as
//! fractions of the clip; the *strike* of a foot is where its first run starts that is not
//! the clip's first sample (a run at the start of a loop is the tail of the last one).
//!
//! Feet ([`feet_of`]): the rig mapping's (foot bone with its toes) for a humanoid; else the
//! named joints (a scene crowd's `feet`); else found ([`find_feet`]): the skeleton's leaf
//! joints near the ground in the rest pose (a quadruped's four paws). Each is its own contact
//! point, and the joint and its two ancestors are the leg that plants it.
//!
//! **Planting** ([`plant_clip`]): few hand-made cycles move a planted foot at one steady
//! speed (the glTF Fox's paws speed up and slow down by ±40 % over a contact), so no ground
//! speed makes them stand still. The clip is resampled at [`super::RATE`] and each foot held
//! to the measured ground velocity over its contacts with the two-bone IK on its leg
//! (contacts.rs, [`plant_legs`], as a loop), blended in and out; the rest of the clip is kept.

use super::contacts::{detect_feet, percentile, plant_legs, slip, FootGeom, Leg};
use crate::anim::sample_clip;
use crate::asset::rig::{self, RigMap};
use crate::asset::{Channel, ChannelPath, Clip, Model, Transform};
use glam::{Mat4, Vec3};

/// Leaf joints lower than this fraction of the skeleton's rest height (above its lowest
/// joint) are feet, for a character that is not a humanoid.
pub const FOOT_HEIGHT_FRAC: f32 = 0.15;

/// The feet a model's clips are analysed and planted with.
#[derive(Clone, Debug)]
pub struct Feet {
    /// Per foot: where it meets the ground.
    pub geoms: Vec<FootGeom>,
    /// Per foot: the leg that plants it, when its joints are a chain.
    pub legs: Vec<Option<Leg>>,
    /// The length of the leg (model units) the thresholds scale with.
    pub leg_length: f32,
    /// How they were found: "rig", "named" or "found".
    pub how: &'static str,
}

impl Feet {
    /// Per foot: the joint a crowd's foot-sliding measure watches (the foot bone).
    pub fn joints(&self) -> Vec<u32> {
        self.geoms.iter().map(|g| g.foot).collect()
    }
}

/// The feet of a model: the rig's for a humanoid, else the joints `names` (a scene crowd's
/// `feet`), else [`find_feet`]. The error says why there are none.
pub fn feet_of(model: &Model, map: Option<&RigMap>, names: &[String]) -> Result<Feet, String> {
    if let Some(m) = map.filter(|m| m.is_humanoid()) {
        let r = super::Rigged { model, map: m };
        let mut geoms = Vec::new();
        let mut legs = Vec::new();
        for s in 0..2 {
            let b = rig::side_base(s);
            if let Some(foot) = m.get(b + rig::FOOT) {
                geoms.push(FootGeom::of(model, foot, m.get(b + rig::TOES)));
                legs.push(Leg::humanoid(&r, s));
            }
        }
        return Ok(Feet { geoms, legs, leg_length: m.leg_length, how: "rig" });
    }
    let skel = &model.skeleton;
    let (nodes, how) = if names.is_empty() {
        (find_feet(model), "found")
    } else {
        let n = names.iter().map(|n| skel.find(n).ok_or_else(|| format!("no joint '{n}' (crowd.feet)")));
        (n.collect::<Result<Vec<u32>, String>>()?, "named")
    };
    if nodes.is_empty() {
        let why = map.and_then(|m| m.not_humanoid_reason()).unwrap_or_else(|| "no humanoid rig".into());
        return Err(format!("{why}, and no leaf joint is near the ground in the rest pose"));
    }
    let rest = super::rest_model(model);
    let p = |i: u32| rest[i as usize].w_axis.truncate();
    let legs: Vec<Option<Leg>> = nodes.iter().map(|&n| Leg::chain(model, n, None)).collect();
    // Thresholds scale with the two bones above each foot (its leg).
    let lens: Vec<f32> = legs
        .iter()
        .flatten()
        .filter_map(|l| l.chain.map(|(u, m)| (u, m, l.end)))
        .map(|(u, m, e)| p(e).distance(p(m)) + p(m).distance(p(u)))
        .collect();
    let leg_length = if lens.is_empty() {
        let (lo, hi) = model.bind_bounds();
        0.5 * (hi.y - lo.y).max(1e-3)
    } else {
        lens.iter().sum::<f32>() / lens.len() as f32
    };
    let geoms = nodes.iter().map(|&n| FootGeom::of(model, n, None)).collect();
    Ok(Feet { geoms, legs, leg_length, how })
}

/// The skin's leaf joints (no joint below them) within [`FOOT_HEIGHT_FRAC`] of the rest
/// skeleton's height above its lowest joint, and with two joints above them, in node order;
/// of several under one joint, the lowest.
pub fn find_feet(model: &Model) -> Vec<u32> {
    let skel = &model.skeleton;
    let joint = skel.joint_mask();
    let rest = super::rest_model(model);
    let y = |i: usize| rest[i].w_axis.y;
    let joints: Vec<usize> = (0..skel.nodes.len()).filter(|&i| joint[i]).collect();
    let (lo, hi) = joints.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &i| (a.min(y(i)), b.max(y(i))));
    if joints.is_empty() || hi <= lo {
        return Vec::new();
    }
    let mut has_child = vec![false; skel.nodes.len()];
    for &i in &joints {
        if let Some(p) = skel.nodes[i].parent {
            has_child[p as usize] = true;
        }
    }
    let is_joint = |i: Option<u32>| i.is_some_and(|i| joint[i as usize]);
    let low: Vec<usize> = joints
        .into_iter()
        .filter(|&i| !has_child[i] && y(i) <= lo + FOOT_HEIGHT_FRAC * (hi - lo))
        .filter(|&i| {
            let p = skel.nodes[i].parent;
            is_joint(p) && is_joint(p.and_then(|p| skel.nodes[p as usize].parent))
        })
        .collect();
    // Two leaves of one joint (a heel and a toe) are one foot: its lowest, so no two legs
    // share the joints the planting turns.
    low.iter()
        .copied()
        .filter(|&i| {
            !low.iter().any(|&j| j != i && skel.nodes[j].parent == skel.nodes[i].parent && (y(j), j) < (y(i), i))
        })
        .map(|i| i as u32)
        .collect()
}

/// What [`analyse`] measured of one clip.
#[derive(Clone, Debug, PartialEq)]
pub struct Locomotion {
    /// Ground speed at which the planted feet do not slide, model units a second.
    pub speed: f32,
    /// The clip moves the character itself (root motion) rather than the ground.
    pub root_motion: bool,
    /// Per foot (a humanoid's: left, right), contact runs as (start, end) fractions of the clip.
    pub contacts: Vec<Vec<(f32, f32)>>,
    /// Per foot, the phase (0 to 1) of its strike, if it has one.
    pub strike: Vec<Option<f32>>,
    /// How fast the feet slip against the measured ground during their contacts, as
    /// animated (model units a second, p95 over feet and samples).
    pub slip_p95: f32,
}

/// Analyse clip `clip` with these feet (see the module docs). `None` when no foot has a contact.
pub fn analyse(model: &Model, clip: usize, feet: &Feet) -> Option<Locomotion> {
    let dur = model.clips[clip].duration;
    if dur <= 0.0 {
        return None;
    }
    let times = super::sample_times(dur);
    let opt: Vec<Option<FootGeom>> = feet.geoms.iter().copied().map(Some).collect();
    let c = detect_feet(model, clip, &opt, feet.leg_length, &times, true);
    if c.sides.iter().all(|s| !s.iter().any(|&x| x)) {
        return None;
    }
    let posed: Vec<Vec<Mat4>> = times.iter().map(|&t| super::posed_model(model, &model.clips[clip], t)).collect();
    let (first, last) = (&posed[0], &posed[posed.len() - 1]);
    let mut body = Vec3::ZERO;
    for g in &feet.geoms {
        body += (g.contact(last) - g.contact(first)) / dur;
    }
    let body = body / feet.geoms.len().max(1) as f32;
    let body = Vec3::new(body.x, 0.0, body.z);
    let speed = body.distance(c.ground_velocity);
    let root_motion = body.length() > c.ground_velocity.length();
    let mut slips = Vec::new();
    let mut contacts = Vec::new();
    let mut strike = Vec::new();
    for (s, g) in feet.geoms.iter().enumerate() {
        let runs = c.runs(s);
        contacts.push(runs.iter().map(|&(a, z)| (times[a] / dur, times[z] / dur)).collect());
        strike.push(runs.iter().find(|r| r.0 > 0).or(runs.first()).map(|r| times[r.0] / dur));
        for k in 1..times.len() {
            if c.sides[s][k] && c.sides[s][k - 1] {
                let dt = (times[k] - times[k - 1]).max(1e-6);
                slips.push(slip(g, &posed[k - 1], &posed[k], dt, c.ground_velocity).0);
            }
        }
    }
    let slip_p95 = percentile(&mut slips, 0.95);
    Some(Locomotion { speed, root_motion, contacts, strike, slip_p95 })
}

/// Clip `clip` with its feet planted over their contacts at the measured ground velocity,
/// as a loop (see the module docs): the rotations of the legs' joints resampled at
/// [`super::RATE`], every other channel as it was. `None` when no foot has a contact or no
/// foot has a leg to plant it.
pub fn plant_clip(model: &Model, clip: usize, feet: &Feet) -> Option<Clip> {
    let src = &model.clips[clip];
    let skel = &model.skeleton;
    if src.duration <= 0.0 || feet.legs.iter().all(|l| l.is_none()) {
        return None;
    }
    let times = super::sample_times(src.duration);
    let opt: Vec<Option<FootGeom>> = feet.geoms.iter().copied().map(Some).collect();
    let c = detect_feet(model, clip, &opt, feet.leg_length, &times, true);
    if c.sides.iter().all(|s| !s.iter().any(|&x| x)) {
        return None;
    }
    let mut frames: Vec<Vec<Transform>> = times
        .iter()
        .map(|&t| {
            let mut local = vec![Transform::IDENTITY; skel.nodes.len()];
            sample_clip(skel, src, t, &mut local);
            local
        })
        .collect();
    plant_legs(skel, &feet.legs, &c, c.ground_velocity, &times, &mut frames, true);
    // Rotations of the chains' joints; translations of ends with no chain.
    let mut moved: Vec<u32> =
        feet.legs.iter().flatten().flat_map(|l| l.chain.map_or(vec![], |(u, m)| vec![u, m, l.end])).collect();
    let shifted: Vec<u32> = feet.legs.iter().flatten().filter(|l| l.chain.is_none()).map(|l| l.end).collect();
    moved.sort_unstable();
    moved.dedup();
    let mut channels: Vec<Channel> = src
        .channels
        .iter()
        .filter(|ch| !(ch.path == ChannelPath::Rotation && moved.contains(&ch.node)))
        .filter(|ch| !(ch.path == ChannelPath::Translation && shifted.contains(&ch.node)))
        .cloned()
        .collect();
    channels.extend(moved.iter().map(|&n| super::rotation_channel(n, &times, &frames)));
    channels.extend(shifted.iter().map(|&n| super::translation_channel(n, &times, &frames)));
    Some(Clip { name: src.name.clone(), duration: src.duration, channels, morph_weights: Vec::new() })
}
