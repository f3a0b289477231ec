//! Steering: each agent's decisions (walk, stop, goals), the desired direction (wander, goal,
//! terrain edge, avoidance of its neighbours) and the heading and speed controllers that
//! follow it. Every agent reads only the others' state at the start of the step
//! ([`Near`]), so agents can be steered in any order, or in parallel.

use super::agents::{Agent, Params};
use super::grid::SpatialGrid;
use super::rng::Rng;
use super::scene::Behaviour;
use glam::Vec2;
use std::f32::consts::{PI, TAU};

/// Seconds over which the wander turning rate decorrelates.
const WANDER_TAU_S: f32 = 2.5;
/// Typical (one standard deviation) wander turning rate, rad/s.
const WANDER_SIGMA: f32 = 0.1;
/// Largest wander turning rate, rad/s.
const WANDER_MAX: f32 = 0.3;
/// Heading controller gain (1/s): turn rate = gain * angle to the desired direction.
const TURN_GAIN: f32 = 2.0;
/// Seconds ahead the collision avoidance looks.
const LOOKAHEAD_S: f32 = 2.0;
/// Neighbours within this many personal spaces are considered for avoidance.
pub(super) const AVOID_RANGE: f32 = 2.5;
/// Weight of the separation push against the desired direction.
const SEPARATION_GAIN: f32 = 1.0;
/// Slowest fraction of the target speed braking for an agent ahead leaves.
const BRAKE_FLOOR: f32 = 0.3;
/// Fastest sideways correction (m/s) that pushes overlapping agents apart.
/// Neighbours a far agent (simulation LOD) weighs at most: a coarser query.
pub(super) const FAR_NEIGHBOURS: usize = 8;

/// (x, z) direction of a heading: (sin h, cos h).
pub fn forward(heading: f32) -> Vec2 {
    Vec2::new(heading.sin(), heading.cos())
}

/// Heading of a (x, z) direction.
pub(super) fn heading_of(d: Vec2) -> f32 {
    d.x.atan2(d.y)
}

/// `a - b` wrapped to (-pi, pi].
pub(super) fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

pub(super) fn approach(x: f32, target: f32, max_step: f32) -> f32 {
    x + (target - x).clamp(-max_step, max_step)
}

pub(super) fn random_goal(rng: &mut Rng, half: f32) -> Vec2 {
    let h = half.max(0.0);
    Vec2::new(rng.range(-h, h), rng.range(-h, h))
}

/// Behaviour timers: when to stop, when to walk on, which goal.
pub(super) fn decide(a: &mut Agent, p: &Params, dt: f32, half: f32) {
    a.timer -= dt;
    match p.behaviour {
        Behaviour::Idle => {
            a.stopped = true;
            a.target_speed = 0.0;
        }
        Behaviour::Wander => {
            if a.timer <= 0.0 {
                toggle_stop(a, p, !a.stopped);
            }
        }
        Behaviour::Goals => {
            let dist = a.goal.distance(a.pos);
            if !a.stopped && dist < 1.0 * p.scale.max(0.5) {
                a.goal = random_goal(&mut a.rng, half - p.margin);
                toggle_stop(a, p, true);
            } else if a.stopped && a.timer <= 0.0 {
                toggle_stop(a, p, false);
            } else if !a.stopped {
                // Slow down over the last 3 m (never below a stroll).
                a.target_speed = a.cruise * (dist / 3.0).clamp(0.35, 1.0);
            }
        }
    }
}

pub(super) fn toggle_stop(a: &mut Agent, p: &Params, stop: bool) {
    let (lo, hi) = if stop { (p.stop_time[0], p.stop_time[1]) } else { (p.walk_time[0], p.walk_time[1]) };
    if stop && hi <= 0.0 {
        a.timer = a.rng.range(p.walk_time[0], p.walk_time[1]);
        return;
    }
    a.stopped = stop;
    a.timer = a.rng.range(lo, hi);
    a.target_speed = if stop { 0.0 } else { a.cruise };
}

/// The other agents at the start of the step: positions, velocities, and their grid.
pub(super) struct Near<'a> {
    pub pos: &'a [Vec2],
    pub vel: &'a [Vec2],
    pub grid: &'a SpatialGrid,
}

/// Desired direction, avoidance, heading and speed control over `frames` frames of `dt`
/// seconds (1 at full rate; a far agent's step covers the frames it coasted); the move is
/// [`advance`]'s. The neighbours are weighed once per call, at most `cap` of them
/// (`usize::MAX`: all in range); the wander process and the heading controller run once per
/// frame, so a far agent draws the same wander noise a full-rate one would.
#[allow(clippy::too_many_arguments)]
pub(super) fn steer(a: &mut Agent, i: usize, near: &Near, p: &Params, frames: u32, dt: f32, half: f32, cap: usize) {
    let (sep, brake) = neighbours(a, i, near, p, cap);
    let extra = edge_push(a.pos, half, p.margin) + sep * SEPARATION_GAIN;
    let sigma = WANDER_SIGMA * (2.0 / WANDER_TAU_S).sqrt();
    let moving = !a.stopped || a.speed > 0.05;
    for _ in 0..frames.max(1) {
        let wanted = match p.behaviour {
            Behaviour::Wander => {
                let n = a.rng.range(-1.0, 1.0) * 3f32.sqrt();
                a.wander += -a.wander * dt / WANDER_TAU_S + sigma * dt.sqrt() * n;
                a.wander = a.wander.clamp(-WANDER_MAX, WANDER_MAX);
                if extra == Vec2::ZERO {
                    // Nothing else pulls: see `wander_turn` (most of a far agent's coasted
                    // frames, which steering replays one by one).
                    if moving {
                        a.heading = angle_diff(a.heading + wander_turn(a.wander, p.turn_rate) * dt, 0.0);
                    }
                    continue;
                }
                forward(a.heading + a.wander / TURN_GAIN)
            }
            Behaviour::Goals => (a.goal - a.pos).try_normalize().unwrap_or(forward(a.heading)),
            Behaviour::Idle => forward(a.heading),
        };
        if let Some(d) = (wanted + extra).try_normalize() {
            if moving {
                a.heading = angle_diff(a.heading + turn_towards(a.heading, d, p.turn_rate) * dt, 0.0);
            }
        }
    }
    a.dir = forward(a.heading);
    // Braking never slows a walker below a comfortable stroll (a shuffle would slide).
    a.steer_speed = (a.target_speed * brake).max(a.target_speed.min(p.stroll));
}

/// The heading controller: turn rate (rad/s) from `heading` towards direction `d`, at most
/// `rate`.
fn turn_towards(heading: f32, d: Vec2, rate: f32) -> f32 {
    (angle_diff(heading_of(d), heading) * TURN_GAIN).clamp(-rate, rate)
}

/// [`turn_towards`] for a wandering agent that nothing else pulls: the wanted direction is
/// the heading turned by `wander / TURN_GAIN` (under 0.15 rad), so the turn is the wander rate
/// itself, clamped, without the sines and arctangent (tested against `turn_towards`).
fn wander_turn(wander: f32, rate: f32) -> f32 {
    wander.clamp(-rate, rate)
}

/// One frame of `dt` seconds: the speed approaches what steering last asked for (at most
/// `accel` m/s per second, every frame, so a far agent speeds up as smoothly as a near one),
/// then the agent moves along its heading.
pub(super) fn advance(a: &mut Agent, accel: f32, dt: f32) {
    a.speed = approach(a.speed, a.steer_speed, accel * dt).max(0.0);
    a.pos += a.dir * a.speed * dt;
}

/// Inward push near the terrain edge, 0 farther than `margin` (m) inside, growing to 2.
pub(super) fn edge_push(pos: Vec2, half: f32, margin: f32) -> Vec2 {
    let k = |x: f32| {
        let inside = half - x.abs();
        -x.signum() * (2.0 * (1.0 - inside / margin)).clamp(0.0, 2.0)
    };
    Vec2::new(k(pos.x), k(pos.y))
}

/// Avoidance push and braking factor. Push: for each neighbour within
/// `AVOID_RANGE` personal spaces, the offset at the time of closest approach (within
/// `LOOKAHEAD_S`, velocities held) pushes away when it is inside personal space, weighted by
/// how deep and how soon. Brake: a neighbour ahead inside personal space slows the agent.
/// At most `cap` neighbours in range are weighed, the first in the grid's order.
pub(super) fn neighbours(a: &Agent, i: usize, near: &Near, p: &Params, cap: usize) -> (Vec2, f32) {
    let (fwd, me, my_v) = (a.dir, near.pos[i], near.vel[i]);
    let (mut push, mut brake) = (Vec2::ZERO, 1.0f32);
    if cap == 0 {
        return (push, brake);
    }
    let range = AVOID_RANGE * p.space;
    let mut weighed = 0;
    near.grid.visit_near(me, |j| {
        let dp = near.pos[j] - me;
        let d = dp.length();
        if j == i || d >= range || d <= 1e-6 {
            return true;
        }
        weighed += 1;
        let dv = near.vel[j] - my_v;
        let t = (-dp.dot(dv) / dv.length_squared().max(1e-6)).clamp(0.0, LOOKAHEAD_S);
        let closest = dp + dv * t;
        let c = closest.length();
        if c < p.space {
            let away = -closest.try_normalize().unwrap_or(dp / d);
            push += away * (1.0 - c / p.space) * (1.0 - t / LOOKAHEAD_S);
        }
        if d < p.space && fwd.dot(dp / d) > 0.7 {
            let k = ((d - p.min_dist) / (p.space - p.min_dist)).clamp(0.0, 1.0);
            brake = brake.min(BRAKE_FLOOR + (1.0 - BRAKE_FLOOR) * k);
        }
        // The rest would not be weighed: stop the query.
        weighed < cap
    });
    (push, brake)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wander shortcut `steer` takes (no other pull: the turn is the wander rate itself)
    /// is the heading controller's turn towards the wandered direction up to rounding, at every
    /// heading (across the +-pi wrap) and wander rate, clamped or not.
    #[test]
    fn the_wander_shortcut_turns_as_the_trigonometric_path() {
        let mut worst = 0f32;
        for hi in -400..=400 {
            let h = hi as f32 / 400.0 * PI;
            for wi in -30..=30 {
                let w = wi as f32 / 30.0 * WANDER_MAX;
                for rate in [0.2f32, 2.0] {
                    let d = forward(h + w / TURN_GAIN).try_normalize().unwrap();
                    let trig = turn_towards(h, d, rate);
                    let short = wander_turn(w, rate);
                    worst = worst.max((trig - short).abs());
                }
            }
        }
        // Rounding of sin, cos and atan2 near pi, times TURN_GAIN: a few microradians per
        // second of turn, under 1e-7 rad a frame.
        assert!(worst < 5e-6, "worst difference {worst} rad/s");
    }
}
