//! Agents: placement, steering (wander / goals / idle), separation, terrain following and the
//! locomotion state each frame turns into a world matrix and up to 4 animation layers.
//!
//! Spaces: agents live on the ground plane, `pos` = world (x, z) in metres; their world
//! matrix is translation to (x, height(x, z), z) * rotation about +Y by `heading` (0 faces
//! +Z, the glTF convention) * uniform `scale`. Characters stay upright on slopes.

use super::actions::{Action, Running};
use super::blend_space::{crossfade, BlendSpace};
use super::grid::SpatialGrid;
use super::rng::Rng;
use super::scene::{Behaviour, CrowdDesc, Placement};
use super::terrain::Terrain;
use crate::anim::{Layer, MAX_LAYERS};
use glam::{Mat4, Quat, Vec2, Vec3};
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
const AVOID_RANGE: f32 = 2.5;
/// Weight of the separation push against the desired direction.
const SEPARATION_GAIN: f32 = 1.0;
/// Slowest fraction of the target speed braking for an agent ahead leaves.
const BRAKE_FLOOR: f32 = 0.3;
/// Fastest sideways correction (m/s) that pushes overlapping agents apart.
const PUSH_MPS: f32 = 0.3;

/// One agent's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// World (x, z), metres.
    pub pos: Vec2,
    /// Ground height at `pos` (m), updated with it.
    pub y: f32,
    /// Radians about +Y; 0 faces +Z, pi/2 faces +X.
    pub heading: f32,
    /// Current speed along the heading (m/s).
    pub speed: f32,
    /// This agent's cruising speed (m/s), drawn from the crowd's range.
    pub cruise: f32,
    /// Speed aimed at now (m/s): `cruise` while walking, 0 while stopped.
    pub target_speed: f32,
    /// Whether the agent is standing (a stop, or `idle` behaviour).
    pub stopped: bool,
    /// Seconds until the current walk or stop ends.
    pub timer: f32,
    /// Goal (world x, z) for the `goals` behaviour.
    pub goal: Vec2,
    /// Wander turning rate (rad/s), an Ornstein-Uhlenbeck process.
    pub wander: f32,
    /// Normalised locomotion phase in [0, 1), shared by walk and run.
    pub phase: f32,
    /// Idle clip clock (s).
    pub idle_t: f32,
    /// Blend weights now (per blend-space entry), crossfaded towards the speed's weights.
    pub weights: [f32; MAX_LAYERS],
    /// The action being played, if any (crowd::actions).
    pub action: Option<Running>,
    /// The props this agent carries (crowd::props), one bit each.
    pub props: u32,
    /// Height scale on top of the crowd's `scale` (crowd::variety); 1 without variety.
    pub height: f32,
    /// Colour ratios per texture region, packed for `InstanceGpu::regions`.
    pub regions: [u32; 8],
    rng: Rng,
    /// The actions' own stream, so that a crowd moves the same with and without actions.
    action_rng: Rng,
}

/// Crowd parameters from its description, in the units the update uses.
#[derive(Clone, Debug)]
struct Params {
    behaviour: Behaviour,
    scale: f32,
    crossfade_s: f32,
    accel: f32,
    /// rad/s
    turn_rate: f32,
    /// m
    space: f32,
    /// Slowest speed (m/s) braking leaves: 0.75 of the walk's reference speed.
    stroll: f32,
    /// Distance (m) below which agents are pushed apart.
    min_dist: f32,
    walk_time: [f32; 2],
    stop_time: [f32; 2],
    /// Distance (m) from the terrain edge where agents start turning back.
    margin: f32,
}

/// A crowd: agents sharing one character, blend space and behaviour.
#[derive(Clone, Debug)]
pub struct Crowd {
    agents: Vec<Agent>,
    space: BlendSpace,
    params: Params,
    grid: SpatialGrid,
    /// Half the terrain side (m).
    half: f32,
    scratch: Vec<Vec2>,
    /// Ground-plane velocities (m/s) at the start of the step.
    vel: Vec<Vec2>,
    /// Actions agents play on top of the locomotion.
    actions: Vec<Action>,
}

/// (x, z) direction of a heading: (sin h, cos h).
pub fn forward(heading: f32) -> Vec2 {
    Vec2::new(heading.sin(), heading.cos())
}

/// Heading of a (x, z) direction.
fn heading_of(d: Vec2) -> f32 {
    d.x.atan2(d.y)
}

/// `a - b` wrapped to (-pi, pi].
fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

fn approach(x: f32, target: f32, max_step: f32) -> f32 {
    x + (target - x).clamp(-max_step, max_step)
}

impl Crowd {
    /// Place `desc.count` agents on `terrain` (positions clamped inside it), with random
    /// headings, cruising speeds, phases and staggered stops, all from `seed`.
    pub fn new(desc: &CrowdDesc, terrain: &Terrain, space: BlendSpace, seed: u64) -> Crowd {
        let half = terrain.half_size();
        let params = Params {
            behaviour: desc.behaviour,
            scale: desc.scale,
            crossfade_s: desc.crossfade,
            accel: desc.acceleration,
            turn_rate: desc.turn_rate_deg.to_radians(),
            space: desc.personal_space,
            min_dist: 0.45 * desc.personal_space,
            stroll: 0.75 * space.entries[1].speed,
            walk_time: desc.walk_time,
            stop_time: desc.stop_time,
            margin: (3.0 * desc.personal_space).max(4.0 * desc.scale).min(0.25 * half),
        };
        let mut place_rng = Rng::new(seed, u64::MAX);
        let positions = place(desc, &mut place_rng);
        let agents = positions
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let action_rng = Rng::new(seed ^ 0x4143_5449_4f4e, i as u64);
                new_agent(desc, &params, &space, terrain, p, Rng::new(seed, i as u64), action_rng)
            })
            .collect();
        Crowd {
            agents,
            space,
            params,
            grid: SpatialGrid::default(),
            half,
            scratch: Vec::new(),
            vel: Vec::new(),
            actions: Vec::new(),
        }
    }

    /// The crowd with `actions` its agents start at random (none: pure locomotion).
    pub fn with_actions(mut self, actions: Vec<Action>) -> Crowd {
        self.actions = actions;
        self
    }

    pub fn actions(&self) -> &[Action] {
        &self.actions
    }

    /// Give every agent its look from `variety` (crowd::variety), drawn from `seed`: region
    /// colours where the character has region codes (`reference`), and a height.
    pub fn with_variety(
        mut self,
        variety: &super::variety::Variety,
        reference: Option<&[Vec3; 4]>,
        seed: u64,
    ) -> Crowd {
        for (i, a) in self.agents.iter_mut().enumerate() {
            let look = variety.choose(reference, seed, i as u64);
            a.height = look.height;
            a.regions = super::variety::pack_ratios(&look.ratios);
        }
        self
    }

    /// Give every agent its props from `choices` (crowd::props), drawn from `seed`.
    pub fn with_props(mut self, choices: &[super::props::PropChoice], seed: u64) -> Crowd {
        for (i, a) in self.agents.iter_mut().enumerate() {
            a.props = super::props::choose(choices, seed, i as u64);
        }
        self
    }

    pub fn len(&self) -> usize {
        self.agents.len()
    }

    pub fn is_empty(&self) -> bool {
        self.agents.is_empty()
    }

    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }

    pub fn blend_space(&self) -> &BlendSpace {
        &self.space
    }

    /// Advance every agent by `dt` seconds: decide, steer, move, separate, follow the ground,
    /// then update the animation state. Every agent reads the others' previous positions, so
    /// the result does not depend on the order agents are visited in.
    pub fn update(&mut self, dt: f32, terrain: &Terrain) {
        if dt <= 0.0 {
            return;
        }
        self.scratch.clear();
        self.scratch.extend(self.agents.iter().map(|a| a.pos));
        self.vel.clear();
        self.vel.extend(self.agents.iter().map(|a| forward(a.heading) * a.speed));
        self.grid.build(&self.scratch, AVOID_RANGE * self.params.space);
        let (p, half) = (&self.params, self.half);
        let near = Near { pos: &self.scratch, vel: &self.vel, grid: &self.grid };
        for (i, a) in self.agents.iter_mut().enumerate() {
            decide(a, p, dt, half);
            steer(a, i, &near, p, dt, half);
        }
        self.separate(dt);
        let fade = self.params.crossfade_s;
        for a in &mut self.agents {
            a.y = terrain.height(a.pos.x, a.pos.y);
            animate(a, &self.space, fade, dt);
            super::actions::step(&mut a.action, &self.actions, a.props, &mut a.action_rng, dt);
        }
    }

    /// Push agents closer than `min_dist` apart (half the overlap each, at most
    /// [`PUSH_MPS`] * scale per second), then clamp everyone inside the terrain.
    fn separate(&mut self, dt: f32) {
        self.scratch.clear();
        self.scratch.extend(self.agents.iter().map(|a| a.pos));
        self.grid.build(&self.scratch, self.params.space);
        let (min_d, limit) = (self.params.min_dist, PUSH_MPS * self.params.scale.max(0.3) * dt);
        let inner = self.half - 0.25 * self.params.margin;
        for (i, a) in self.agents.iter_mut().enumerate() {
            let p = self.scratch[i];
            let mut push = Vec2::ZERO;
            self.grid.for_each_near(p, |j| {
                let off = p - self.scratch[j];
                let d = off.length();
                if j != i && d < min_d {
                    let dir = if d > 1e-6 { off / d } else { forward(i as f32 - j as f32) };
                    push += dir * 0.5 * (min_d - d);
                }
            });
            a.pos = (p + push.clamp_length_max(limit)).clamp(Vec2::splat(-inner), Vec2::splat(inner));
        }
    }

    /// World matrix of agent `i`: T(x, ground, z) * R_y(heading) * S(scale).
    pub fn world(&self, i: usize) -> Mat4 {
        let a = &self.agents[i];
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.params.scale * a.height),
            Quat::from_rotation_y(a.heading),
            Vec3::new(a.pos.x, a.y, a.pos.y),
        )
    }

    /// Animation layers of agent `i` (times wrapped into [0, duration], unused slots weight 0).
    pub fn layers(&self, i: usize) -> [Layer; MAX_LAYERS] {
        let a = &self.agents[i];
        let mut l = self.space.layers(&a.weights, a.phase, a.idle_t);
        if let Some(r) = &a.action {
            let locomotion: f32 = l.iter().map(|x| x.weight).sum();
            l[self.space.len()] = r.layer(&self.actions[r.action], locomotion);
        }
        l
    }

    /// Append every agent's (world matrix, layers) to `out` (cleared first).
    pub fn write_instances(&self, out: &mut Vec<(Mat4, [Layer; MAX_LAYERS])>) {
        out.clear();
        out.extend((0..self.len()).map(|i| (self.world(i), self.layers(i))));
    }

    /// Ground-plane bounds (min, max) of all agents (world x, z).
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let lo = self.agents.iter().fold(Vec2::splat(f32::MAX), |m, a| m.min(a.pos));
        let hi = self.agents.iter().fold(Vec2::splat(f32::MIN), |m, a| m.max(a.pos));
        (lo, hi)
    }

    /// Force agent `i` to stop (`true`) or walk on (`false`) now, for `seconds`.
    pub fn set_stopped(&mut self, i: usize, stopped: bool, seconds: f32) {
        let a = &mut self.agents[i];
        a.stopped = stopped;
        a.timer = seconds;
        a.target_speed = if stopped { 0.0 } else { a.cruise };
    }
}

/// Start positions (world x, z) for a crowd, before clamping to the terrain.
fn place(desc: &CrowdDesc, rng: &mut Rng) -> Vec<Vec2> {
    let n = desc.count as usize;
    let c = Vec2::from(desc.centre);
    match desc.placement {
        Placement::Grid => {
            let side = (n as f32).sqrt().ceil() as usize;
            let off = 0.5 * (side as f32 - 1.0) * desc.spacing;
            let jitter = 0.2 * desc.spacing;
            (0..n)
                .map(|i| {
                    let g = Vec2::new((i % side) as f32, (i / side) as f32) * desc.spacing - off;
                    c + g + Vec2::new(rng.range(-jitter, jitter), rng.range(-jitter, jitter))
                })
                .collect()
        }
        Placement::Disc => {
            let r = desc.placement_radius();
            let golden = PI * (3.0 - 5f32.sqrt());
            (0..n).map(|i| c + forward(i as f32 * golden) * r * ((i as f32 + 0.5) / n as f32).sqrt()).collect()
        }
        Placement::Random => {
            let r = desc.placement_radius();
            (0..n).map(|_| c + forward(rng.range(0.0, TAU)) * r * rng.unit().sqrt()).collect()
        }
    }
}

fn new_agent(
    desc: &CrowdDesc,
    p: &Params,
    space: &BlendSpace,
    terrain: &Terrain,
    pos: Vec2,
    mut rng: Rng,
    action_rng: Rng,
) -> Agent {
    let inner = terrain.half_size() - 0.25 * p.margin;
    let pos = pos.clamp(Vec2::splat(-inner), Vec2::splat(inner));
    let cruise = rng.range(desc.speed[0], desc.speed[1]);
    let (wt, st) = (p.walk_time, p.stop_time);
    let stop_share = (st[0] + st[1]) / (st[0] + st[1] + wt[0] + wt[1]).max(1e-6);
    let stopped = p.behaviour == Behaviour::Idle || cruise <= 0.0 || rng.unit() < stop_share;
    let timer = if stopped { rng.range(0.0, st[1]) } else { rng.range(0.0, wt[1]) };
    let speed = if stopped { 0.0 } else { cruise };
    let goal = random_goal(&mut rng, terrain.half_size() - p.margin);
    let mut weights = space.weights(speed);
    weights.iter_mut().skip(space.len()).for_each(|w| *w = 0.0);
    Agent {
        pos,
        y: terrain.height(pos.x, pos.y),
        heading: rng.range(-PI, PI),
        speed,
        cruise,
        target_speed: speed,
        stopped,
        timer,
        goal,
        wander: 0.0,
        phase: rng.unit(),
        idle_t: rng.range(0.0, space.entries[0].duration),
        weights,
        action: None,
        props: 0,
        height: 1.0,
        regions: crate::passes::types::NEUTRAL_REGIONS,
        rng,
        action_rng,
    }
}

fn random_goal(rng: &mut Rng, half: f32) -> Vec2 {
    let h = half.max(0.0);
    Vec2::new(rng.range(-h, h), rng.range(-h, h))
}

/// Behaviour timers: when to stop, when to walk on, which goal.
fn decide(a: &mut Agent, p: &Params, dt: f32, half: f32) {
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

fn toggle_stop(a: &mut Agent, p: &Params, stop: bool) {
    let (lo, hi) = if stop { (p.stop_time[0], p.stop_time[1]) } else { (p.walk_time[0], p.walk_time[1]) };
    if stop && hi <= 0.0 {
        a.timer = a.rng.range(p.walk_time[0], p.walk_time[1]);
        return;
    }
    a.stopped = stop;
    a.timer = a.rng.range(lo, hi);
    a.target_speed = if stop { 0.0 } else { a.cruise };
}

/// Desired direction, separation, heading and speed control, then the move.
/// The other agents at the start of the step: positions, velocities, and their grid.
struct Near<'a> {
    pos: &'a [Vec2],
    vel: &'a [Vec2],
    grid: &'a SpatialGrid,
}

fn steer(a: &mut Agent, i: usize, near: &Near, p: &Params, dt: f32, half: f32) {
    let fwd = forward(a.heading);
    let mut desired = match p.behaviour {
        Behaviour::Wander => {
            let n = a.rng.range(-1.0, 1.0) * 3f32.sqrt();
            let sigma = WANDER_SIGMA * (2.0 / WANDER_TAU_S).sqrt();
            a.wander += -a.wander * dt / WANDER_TAU_S + sigma * dt.sqrt() * n;
            a.wander = a.wander.clamp(-WANDER_MAX, WANDER_MAX);
            forward(a.heading + a.wander / TURN_GAIN)
        }
        Behaviour::Goals => (a.goal - a.pos).try_normalize().unwrap_or(fwd),
        Behaviour::Idle => fwd,
    };
    desired += edge_push(a.pos, half, p.margin);
    let (sep, brake) = neighbours(a, i, near, p);
    desired += sep * SEPARATION_GAIN;
    if let Some(d) = desired.try_normalize() {
        if !a.stopped || a.speed > 0.05 {
            let turn = (angle_diff(heading_of(d), a.heading) * TURN_GAIN).clamp(-p.turn_rate, p.turn_rate);
            a.heading = angle_diff(a.heading + turn * dt, 0.0);
        }
    }
    // Braking never slows a walker below a comfortable stroll (a shuffle would slide).
    let target = (a.target_speed * brake).max(a.target_speed.min(p.stroll));
    a.speed = approach(a.speed, target, p.accel * dt).max(0.0);
    a.pos += forward(a.heading) * a.speed * dt;
}

/// Inward push near the terrain edge, 0 farther than `margin` (m) inside, growing to 2.
fn edge_push(pos: Vec2, half: f32, margin: f32) -> Vec2 {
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
fn neighbours(a: &Agent, i: usize, near: &Near, p: &Params) -> (Vec2, f32) {
    let (fwd, me, my_v) = (forward(a.heading), near.pos[i], near.vel[i]);
    let (mut push, mut brake) = (Vec2::ZERO, 1.0f32);
    let range = AVOID_RANGE * p.space;
    near.grid.for_each_near(me, |j| {
        let dp = near.pos[j] - me;
        let d = dp.length();
        if j == i || d >= range || d <= 1e-6 {
            return;
        }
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
    });
    (push, brake)
}

/// Blend weights follow the speed's weights, crossfaded at most `dt / crossfade_s` per frame;
/// the locomotion phase advances at the stride-matching rate; the idle clock runs on.
fn animate(a: &mut Agent, space: &BlendSpace, crossfade_s: f32, dt: f32) {
    // A taller agent's stride is longer: its clips play as for speed / height, so the
    // planted foot stays fixed at the agent's real speed.
    let v = a.speed / a.height;
    let target = space.weights(v);
    crossfade(&mut a.weights, &target, dt / crossfade_s);
    let rate = space.cycle_rate(v, &a.weights);
    a.phase = (a.phase + rate * dt).rem_euclid(1.0);
    a.idle_t = (a.idle_t + dt).rem_euclid(space.entries[0].duration);
}

#[cfg(test)]
#[path = "agents_tests.rs"]
mod tests;
