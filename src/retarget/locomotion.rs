//! Locomotion analysis: a clip's ground speed and foot contact phases, from the motion itself.
//!
//! Contacts and the ground velocity come from contacts.rs ([`detect_feet`]). The body's own
//! velocity is the average horizontal velocity of the two feet's contact points over the clip
//! (a cycle in place comes back to where it started: zero; a clip with root motion: its
//! travel). The clip's *speed* is the body's velocity against the ground's, so one number
//! serves both kinds of clip: the ground runs at minus the walking speed under a clip in
//! place, stands still under one with root motion. Contact phases are the contact runs as
//! fractions of the clip; the *strike* of a foot is where its first run starts that is not
//! the clip's first sample (a run at the start of a loop is the tail of the last one).
//!
//! Feet: the rig mapping's (foot bone with its toes) for a humanoid, else the crowd's `feet`
//! joints (the Fox's toe ends), each its own contact point.

use super::contacts::{detect_feet, FootGeom};
use crate::asset::rig::{self, RigMap};
use crate::asset::Model;
use glam::Vec3;

/// What [`analyse`] measured of one clip.
#[derive(Clone, Debug, PartialEq)]
pub struct Locomotion {
    /// Ground speed at which the planted feet do not slide, model units a second.
    pub speed: f32,
    /// The clip moves the character itself (root motion) rather than the ground.
    pub root_motion: bool,
    /// Per foot (left, right), contact runs as (start, end) fractions of the clip.
    pub contacts: [Vec<(f32, f32)>; 2],
    /// Per foot, the phase (0 to 1) of its strike, if it has one.
    pub strike: [Option<f32>; 2],
}

/// The feet a model's clips are analysed with, and the leg length thresholds scale by: the
/// rig's for a humanoid, else the named joints (exactly two). `None` without either.
pub fn feet_of(model: &Model, map: Option<&RigMap>, names: &[String]) -> Option<([Option<FootGeom>; 2], f32)> {
    if let Some(m) = map.filter(|m| m.is_humanoid()) {
        let f = |s: usize| {
            let b = rig::side_base(s);
            Some(FootGeom::of(model, m.get(b + rig::FOOT)?, m.get(b + rig::TOES)))
        };
        return Some(([f(0), f(1)], m.leg_length));
    }
    if names.len() != 2 {
        return None;
    }
    let skel = &model.skeleton;
    let nodes: Vec<u32> = names.iter().map(|n| skel.find(n)).collect::<Option<_>>()?;
    // Thresholds scale with the two bones above each foot (its "leg").
    let rest = super::rest_model(model);
    let p = |i: u32| rest[i as usize].w_axis.truncate();
    let leg = |n: u32| {
        let mut len = 0.0;
        let mut at = n;
        for _ in 0..2 {
            let Some(up) = skel.nodes[at as usize].parent else { break };
            len += p(at).distance(p(up));
            at = up;
        }
        len
    };
    let l = 0.5 * (leg(nodes[0]) + leg(nodes[1]));
    Some(([Some(FootGeom::of(model, nodes[0], None)), Some(FootGeom::of(model, nodes[1], None))], l))
}

/// Analyse clip `clip` with these feet (see the module docs). `None` when no foot has a contact.
pub fn analyse(model: &Model, clip: usize, feet: &[Option<FootGeom>; 2], leg: f32) -> Option<Locomotion> {
    let dur = model.clips[clip].duration;
    if dur <= 0.0 {
        return None;
    }
    let times = super::sample_times(dur);
    let c = detect_feet(model, clip, feet, leg, &times);
    if c.sides.iter().all(|s| !s.iter().any(|&x| x)) {
        return None;
    }
    let (first, last) =
        (super::posed_model(model, &model.clips[clip], 0.0), super::posed_model(model, &model.clips[clip], dur));
    let mut body = Vec3::ZERO;
    let mut n = 0.0;
    for g in feet.iter().flatten() {
        body += (g.contact(&last) - g.contact(&first)) / dur;
        n += 1.0;
    }
    let body = if n > 0.0 { body / n } else { Vec3::ZERO };
    let body = Vec3::new(body.x, 0.0, body.z);
    let speed = body.distance(c.ground_velocity);
    let root_motion = body.length() > c.ground_velocity.length();
    let mut contacts: [Vec<(f32, f32)>; 2] = Default::default();
    let mut strike = [None, None];
    for s in 0..2 {
        let runs = c.runs(s);
        contacts[s] = runs.iter().map(|&(a, z)| (times[a] / dur, times[z] / dur)).collect();
        strike[s] = runs.iter().find(|r| r.0 > 0).or(runs.first()).map(|r| times[r.0] / dur);
    }
    Some(Locomotion { speed, root_motion, contacts, strike })
}
