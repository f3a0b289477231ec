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
use super::sim_lod::SimView;
use super::steering::{advance, decide, random_goal, steer, Near, AVOID_RANGE, FAR_NEIGHBOURS};
use super::terrain::Terrain;
use crate::anim::{Layer, MAX_LAYERS};
use glam::{Mat4, Vec2, Vec3, Vec4};
use rayon::prelude::*;
use std::f32::consts::{PI, TAU};

pub use super::steering::forward;

/// Crowds at least this large are updated on rayon's workers (smaller ones cost less than
/// handing them out). Measured with the GPU busy: see the README's crowd-update figures.
pub(crate) const PARALLEL_MIN: usize = 4096;

const PUSH_MPS: f32 = 0.3;

/// One agent's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// World (x, z), metres.
    pub pos: Vec2,
    /// Ground height at `pos` (m), updated with it.
    pub y: f32,
    /// Radians about +Y; 0 faces +Z, pi/2 faces +X (set by steering, with `dir`).
    pub heading: f32,
    /// `forward(heading)`, kept with it: the move, the neighbours' velocities and the world
    /// matrix read it every frame, steering changes it only when the agent steers.
    pub(super) dir: Vec2,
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
    pub(super) rng: Rng,
    /// The actions' own stream, so that a crowd moves the same with and without actions.
    action_rng: Rng,
    /// Seconds of steering not yet applied (simulation LOD: a far agent coasts between its
    /// steering frames, then steers over the time it coasted).
    pending: f32,
    /// Seconds the separation push covers this frame: the steering step just taken, 0 when
    /// the agent coasted.
    sep_dt: f32,
    /// Separation drift (m/s) until the agent next steers.
    drift: Vec2,
    /// The speed steering last asked for (m/s), braking included; `speed` approaches it.
    pub(super) steer_speed: f32,
    /// Where the ground was last evaluated, its height there and its gradient: between its
    /// steering frames a far agent's height follows that tangent plane (see `ground`).
    ground_at: Vec2,
    ground_h: f32,
    ground_g: Vec2,
    /// The clip speed (`speed / height`) at which `weights` last reached the speed's own
    /// weights (NaN: not settled), and the locomotion rate they give: while the speed stays
    /// there, `animate` has nothing to blend or recompute (most agents, most frames).
    settled_v: f32,
    settled_rate: f32,
}

/// Crowd parameters from its description, in the units the update uses.
#[derive(Clone, Debug)]
pub(super) struct Params {
    pub behaviour: Behaviour,
    pub scale: f32,
    pub crossfade_s: f32,
    pub accel: f32,
    /// rad/s
    pub turn_rate: f32,
    /// m
    pub space: f32,
    /// Slowest speed (m/s) braking leaves: 0.75 of the walk's reference speed.
    pub stroll: f32,
    /// Distance (m) below which agents are pushed apart.
    pub min_dist: f32,
    /// Fastest cruising speed (m/s): no agent moves faster.
    pub top_speed: f32,
    pub walk_time: [f32; 2],
    pub stop_time: [f32; 2],
    /// Distance (m) from the terrain edge where agents start turning back.
    pub margin: f32,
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
    /// Positions at the start of the step (what the grid holds), then after the move.
    scratch: Vec<Vec2>,
    moved: Vec<Vec2>,
    /// Ground-plane velocities (m/s) at the start of the step.
    vel: Vec<Vec2>,
    /// Steps taken (the simulation LOD's stagger).
    frame: u64,
    /// Actions agents play on top of the locomotion.
    actions: Vec<Action>,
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
            top_speed: desc.speed[0].max(desc.speed[1]).max(0.0),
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
            moved: Vec::new(),
            vel: Vec::new(),
            frame: 0,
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
    /// the result does not depend on the order agents are visited in (large crowds are
    /// updated in parallel).
    pub fn update(&mut self, dt: f32, terrain: &Terrain) {
        self.update_in_view(dt, terrain, None);
    }

    /// As [`Crowd::update`], with the simulation LOD of `view` (crowd::sim_lod): agents it
    /// finds far or off screen steer every `view.every()` frames, staggered, weighing at most
    /// [`FAR_NEIGHBOURS`] neighbours, and coast between; everything else about them (move,
    /// ground, blend weights, phase, actions) advances every frame. `None`: full rate.
    pub fn update_in_view(&mut self, dt: f32, terrain: &Terrain, view: Option<&SimView>) {
        if dt <= 0.0 {
            return;
        }
        self.frame = self.frame.wrapping_add(1);
        self.scratch.clear();
        self.scratch.extend(self.agents.iter().map(|a| a.pos));
        self.vel.clear();
        self.vel.extend(self.agents.iter().map(|a| a.dir * a.speed));
        // One grid of the start positions serves both queries: avoidance looks within its
        // cell size, and separation (closer than `min_dist` after the move) finds every pair
        // in the 3x3 cells as long as a cell is at least `min_dist` plus one frame's move.
        let p = &self.params;
        let cell = (AVOID_RANGE * p.space).max(p.min_dist + p.top_speed * dt * 1.01 + 1e-4);
        self.grid.build(&self.scratch, cell);
        let (half, frame) = (self.half, self.frame);
        let every = view.map_or(1, SimView::every) as u64;
        let near = Near { pos: &self.scratch, vel: &self.vel, grid: &self.grid };
        let steer_one = |(i, (a, moved)): (usize, (&mut Agent, &mut Vec2))| {
            a.pending += dt;
            let full = match view {
                None => true,
                Some(v) => v.full_rate(Vec3::new(a.pos.x, a.y, a.pos.y), p.scale * a.height),
            };
            // A far agent also steers on the frame its walk or stop ends (or it reaches its
            // goal), so it starts and stops on time, as it would at full rate.
            let event = match p.behaviour {
                Behaviour::Wander => a.timer <= a.pending,
                Behaviour::Goals if a.stopped => a.timer <= a.pending,
                Behaviour::Goals => a.goal.distance(a.pos) < p.scale.max(0.5),
                Behaviour::Idle => false,
            };
            if full || event || (i as u64).wrapping_add(frame) % every == 0 {
                // Timers take all the time that passed; the controllers (turn, speed, wander)
                // take one frame when the agent is at full rate, so coming into view turns
                // and accelerates it no more than any other frame does.
                let step = std::mem::take(&mut a.pending);
                let frames = if full { 1 } else { ((step / dt).round() as u32).max(1) };
                decide(a, p, step, half);
                steer(a, i, &near, p, frames, dt, half, if full { usize::MAX } else { FAR_NEIGHBOURS });
                a.sep_dt = dt * frames as f32;
            } else {
                a.sep_dt = 0.0;
            }
            advance(a, p.accel, dt);
            // The moved position, which separation reads for every agent.
            *moved = a.pos;
        };
        self.moved.resize(self.agents.len(), Vec2::ZERO);
        if self.agents.len() >= PARALLEL_MIN {
            self.agents.par_iter_mut().zip(self.moved.par_iter_mut()).enumerate().for_each(steer_one);
        } else {
            self.agents.iter_mut().zip(self.moved.iter_mut()).enumerate().for_each(steer_one);
        }
        self.separate(dt, terrain);
    }

    /// Separation: agents that steered this step and are closer than `min_dist` apart take a
    /// push (half the overlap each, at most [`PUSH_MPS`] * scale per second of their step) as
    /// a drift velocity until they next steer, so a far agent's push is spread over the frames
    /// it coasts; then everyone is clamped inside the terrain, follows the ground and advances
    /// its animation state (one pass over the agents: those steps read only the agent's own
    /// state). The grid holds the start positions (see `update_in_view`), `moved` the
    /// positions after the move.
    fn separate(&mut self, dt: f32, terrain: &Terrain) {
        let (min_d, rate) = (self.params.min_dist, PUSH_MPS * self.params.scale.max(0.3));
        let inner = self.half - 0.25 * self.params.margin;
        let (grid, moved) = (&self.grid, &self.moved);
        let (space, actions, fade) = (&self.space, &self.actions, self.params.crossfade_s);
        let push_one = |(i, a): (usize, &mut Agent)| {
            let p = moved[i];
            if a.sep_dt > 0.0 {
                let mut push = Vec2::ZERO;
                grid.for_each_near(p, |j| {
                    let off = p - moved[j];
                    let d = off.length();
                    if j != i && d < min_d {
                        let dir = if d > 1e-6 { off / d } else { forward(i as f32 - j as f32) };
                        push += dir * 0.5 * (min_d - d);
                    }
                });
                a.drift = push.clamp_length_max(rate * a.sep_dt) / a.sep_dt;
            }
            a.pos = (p + a.drift * dt).clamp(Vec2::splat(-inner), Vec2::splat(inner));
            a.y = ground(a, terrain);
            animate(a, space, fade, dt);
            super::actions::step(&mut a.action, actions, a.props, &mut a.action_rng, dt);
        };
        if self.agents.len() >= PARALLEL_MIN {
            self.agents.par_iter_mut().enumerate().for_each(push_one);
        } else {
            self.agents.iter_mut().enumerate().for_each(push_one);
        }
    }

    /// World matrix of agent `i`: T(x, ground, z) * R_y(heading) * S(scale), the rotation's
    /// sine and cosine taken from the agent's direction.
    pub fn world(&self, i: usize) -> Mat4 {
        let a = &self.agents[i];
        let s = self.params.scale * a.height;
        let (sin, cos) = (a.dir.x * s, a.dir.y * s);
        Mat4::from_cols(
            Vec4::new(cos, 0.0, -sin, 0.0),
            Vec4::new(0.0, s, 0.0, 0.0),
            Vec4::new(sin, 0.0, cos, 0.0),
            Vec4::new(a.pos.x, a.y, a.pos.y, 1.0),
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
        Placement::Sector => {
            // Even in area: agent i at the radius that holds a share (i + 0.5) / n of the
            // ring's area, at the golden-ratio angle sequence (a low-discrepancy spread).
            let (a, b) = (desc.inner_radius, desc.placement_radius());
            let half = desc.half_angle_deg.to_radians();
            let phi = 0.5 * (5f32.sqrt() - 1.0);
            (0..n)
                .map(|i| {
                    let u = (i as f32 + 0.5) / n as f32;
                    let r = (a * a + u * (b * b - a * a)).sqrt();
                    let t = (i as f32 * phi).fract() * 2.0 - 1.0;
                    c + forward(desc.heading_deg.to_radians() + t * half) * r
                })
                .collect()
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
    let (ground_h, ground_g) = terrain.height_and_gradient(pos.x, pos.y);
    let heading = rng.range(-PI, PI);
    Agent {
        pos,
        y: ground_h,
        heading,
        dir: forward(heading),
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
        pending: 0.0,
        sep_dt: 0.0,
        drift: Vec2::ZERO,
        steer_speed: speed,
        ground_at: pos,
        ground_h,
        ground_g,
        settled_v: f32::NAN,
        settled_rate: 0.0,
    }
}

/// The ground height under an agent: exact on every frame it steers (every frame at full
/// rate), on its last exact point's tangent plane in between, up to half a metre from it. A
/// far agent moves at most about 10 cm a frame, so over the 3 frames it coasts by default the plane is off by the hills' curvature
/// times a few centimetres squared: under 2 mm on the test terrain, a hundredth of a pixel on
/// an agent small enough to coast (`a_coasting_agent_stays_on_the_ground`); a far agent
/// coming into view steers on that frame and lands on the exact height. The terrain's four
/// octaves of noise are 16 hashes a call, paid now once per steering frame.
fn ground(a: &mut Agent, terrain: &Terrain) -> f32 {
    // Exact again past half a metre from the last exact point (a long `steer_every`, or a
    // position set from outside), where the plane's error would grow with the distance squared.
    if a.sep_dt > 0.0 || a.pos.distance_squared(a.ground_at) > 0.25 {
        let (h, g) = terrain.height_and_gradient(a.pos.x, a.pos.y);
        (a.ground_at, a.ground_h, a.ground_g) = (a.pos, h, g);
        return h;
    }
    a.ground_h + a.ground_g.dot(a.pos - a.ground_at)
}

/// Blend weights follow the speed's weights, crossfaded at most `dt / crossfade_s` per frame;
/// the locomotion phase advances at the stride-matching rate; the idle clock runs on.
fn animate(a: &mut Agent, space: &BlendSpace, crossfade_s: f32, dt: f32) {
    // A taller agent's stride is longer: its clips play as for speed / height, so the
    // planted foot stays fixed at the agent's real speed.
    let v = a.speed / a.height;
    // Weights that reached the speed's weights stay there (crossfade returns the target),
    // and the rate is a function of the two: the same arithmetic's result, kept.
    let rate = if v == a.settled_v {
        a.settled_rate
    } else {
        let target = space.weights(v);
        crossfade(&mut a.weights, &target, dt / crossfade_s);
        let rate = space.cycle_rate(v, &a.weights);
        (a.settled_v, a.settled_rate) = (if a.weights == target { v } else { f32::NAN }, rate);
        rate
    };
    a.phase = wrap(a.phase + rate * dt, 1.0);
    a.idle_t = wrap(a.idle_t + dt, space.entries[0].duration);
}

/// `x.rem_euclid(d)` for `d > 0`, without the `fmod` call where `x` is in [0, 2d) (a clock
/// advanced by less than its period): there `x - d` is exact (Sterbenz), as `fmod` is.
fn wrap(x: f32, d: f32) -> f32 {
    if x >= 0.0 && x < d {
        x
    } else if x >= d && x < d + d {
        x - d
    } else {
        x.rem_euclid(d)
    }
}

#[cfg(test)]
#[path = "agents_tests.rs"]
mod tests;
