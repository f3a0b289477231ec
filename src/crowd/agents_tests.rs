//! Tests of `crowd::agents`.

use super::super::steering::heading_of;
use super::*;
use crate::anim::{local_to_model, sample_blended};
use crate::asset::{builtin, Model, Transform};
use crate::crowd::scene::{parse, Scene};
use std::path::Path;

const DT: f32 = 1.0 / 60.0;

fn scene(extra: &str) -> Scene {
    let text = format!(
        "[terrain]\nsize = 60.0\nheight = 2.0\nhills = 20.0\n[[crowd]]\ncharacter = \"builtin:humanoid\"\n{extra}"
    );
    parse(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn crowd(s: &Scene, seed: u64) -> (Crowd, Terrain) {
    let terrain = Terrain::new(&s.terrain);
    let model = builtin::build_humanoid();
    let space = BlendSpace::from_model(&model, &s.crowds[0]).unwrap();
    (Crowd::new(&s.crowds[0], &terrain, space, seed), terrain)
}

/// Model-space joint positions of the built-in posed with `layers`, by the oracle.
fn joints(m: &Model, layers: &[Layer]) -> Vec<Vec3> {
    let n = m.skeleton.nodes.len();
    let mut local = vec![Transform::IDENTITY; n];
    let mut model = vec![Mat4::IDENTITY; n];
    sample_blended(&m.skeleton, &m.clips, layers, &mut local);
    local_to_model(&m.skeleton, &local, &mut model);
    model.iter().map(|x| x.w_axis.truncate()).collect()
}

fn max_jump(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

#[test]
fn agents_stay_inside_terrain_and_on_surface() {
    let s = scene("count = 300\nplacement = \"random\"\nspacing = 2.5\nspeed = [1.0, 3.0]\n");
    let (mut c, t) = crowd(&s, 3);
    for frame in 0..1800 {
        c.update(DT, &t);
        for i in 0..c.len() {
            let w = c.world(i).w_axis;
            assert!(t.contains(w.x, w.z, 0.0), "frame {frame}: agent {i} at {w}");
            assert_eq!(w.y, t.height(w.x, w.z));
            // Upright: the character's up axis stays world up.
            assert!((c.world(i).y_axis.truncate() - Vec3::Y).length() < 1e-5);
        }
    }
}

#[test]
fn agents_separation_keeps_minimum_distance() {
    let s = scene("count = 400\nplacement = \"disc\"\nspacing = 1.2\nspeed = [1.0, 2.0]\n");
    let (mut c, t) = crowd(&s, 5);
    let (mut close, mut total) = (0usize, 0usize);
    for frame in 0..900 {
        c.update(DT, &t);
        if frame % 30 != 29 {
            continue;
        }
        for (i, a) in c.agents().iter().enumerate() {
            let near = c.agents().iter().enumerate().filter(|(j, b)| *j != i && b.pos.distance(a.pos) < 0.35);
            close += near.count().min(1);
            total += 1;
        }
    }
    let share = close as f32 / total as f32;
    assert!(share < 0.02, "{:.1} % of agents closer than 0.35 m to another", share * 100.0);
}

#[test]
fn agents_are_deterministic() {
    let s = scene("count = 200\nplacement = \"random\"\nbehaviour = \"goals\"\n");
    let run = |seed| {
        let (mut c, t) = crowd(&s, seed);
        (0..300).for_each(|_| c.update(DT, &t));
        c.agents().to_vec()
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}

#[test]
fn agents_stop_and_start_when_wandering() {
    let s = scene("count = 100\nwalk_time = [2.0, 4.0]\nstop_time = [1.0, 2.0]\n");
    let (mut c, t) = crowd(&s, 1);
    let (mut stops, mut starts) = (0, 0);
    let mut prev: Vec<bool> = c.agents().iter().map(|a| a.speed > 0.0).collect();
    for _ in 0..600 {
        c.update(DT, &t);
        for (a, p) in c.agents().iter().zip(&mut prev) {
            let moving = a.speed > 0.0;
            stops += (*p && !moving) as usize;
            starts += (!*p && moving) as usize;
            *p = moving;
        }
    }
    assert!(stops > 50 && starts > 50, "{stops} stops, {starts} starts");
}

#[test]
fn agents_phase_sync_across_speed_changes() {
    let s = scene("count = 50\nspeed = [0.5, 3.5]\nwalk_time = [1.0, 3.0]\nstop_time = [0.5, 1.0]\n");
    let (mut c, t) = crowd(&s, 2);
    let (wd, rd) = (builtin::WALK_CYCLE_S, builtin::RUN_CYCLE_S);
    let mut blended = 0;
    for _ in 0..600 {
        c.update(DT, &t);
        for i in 0..c.len() {
            let l = c.layers(i);
            let off = s.crowds[0].roles()[2].phase;
            let d = (l[2].time / rd - l[1].time / wd - off).rem_euclid(1.0);
            assert!(!(1e-4..=1.0 - 1e-4).contains(&d), "{l:?}");
            let sum: f32 = l.iter().map(|l| l.weight).sum();
            assert!((sum - 1.0).abs() < 1e-5);
            assert!(l.iter().zip([builtin::IDLE_CYCLE_S, wd, rd, 0.0]).all(|(l, d)| l.time >= 0.0 && l.time <= d));
            blended += (l[1].weight > 0.0 && l[2].weight > 0.0) as usize;
        }
    }
    assert!(blended > 1000, "walk/run blends seen: {blended}");
}

/// Max per-frame joint jump of one agent over `frames`, and the weights' largest step.
fn track(c: &mut Crowd, t: &Terrain, m: &Model, frames: usize) -> (f32, f32) {
    let (mut jump, mut dw) = (0.0f32, 0.0f32);
    let mut prev = (joints(m, &c.layers(0)), c.agents()[0].weights);
    for _ in 0..frames {
        c.update(DT, t);
        let now = (joints(m, &c.layers(0)), c.agents()[0].weights);
        jump = jump.max(max_jump(&prev.0, &now.0));
        dw = dw.max(prev.1.iter().zip(&now.1).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max));
        prev = now;
    }
    (jump, dw)
}

#[test]
fn agents_crossfade_has_no_pop() {
    let m = builtin::build_humanoid();
    // Fast acceleration, so the crossfade (not the speed ramp) limits the transition.
    let s = scene("count = 1\nspeed = [1.4, 1.4]\nacceleration = 50.0\ncrossfade = 0.25\nstop_time = [0.0, 0.0]\n");
    let (mut c, t) = crowd(&s, 4);
    c.set_stopped(0, false, 100.0);
    let (walk_jump, _) = track(&mut c, &t, &m, 120);
    c.set_stopped(0, true, 100.0);
    let (stop_jump, stop_dw) = track(&mut c, &t, &m, 120);
    c.set_stopped(0, false, 100.0);
    let (start_jump, start_dw) = track(&mut c, &t, &m, 120);
    // An instant switch between the idle and walk poses at the same clocks.
    let mut l = c.layers(0);
    let mut instant: f32 = 0.0;
    for k in 0..40 {
        l[1].time = k as f32 / 40.0 * builtin::WALK_CYCLE_S;
        let idle = [Layer { weight: 1.0, ..l[0] }];
        let walk = [Layer { weight: 1.0, ..l[1] }];
        instant = instant.max(max_jump(&joints(&m, &idle), &joints(&m, &walk)));
    }
    let limit = DT / 0.25 + 1e-5;
    assert!(stop_dw <= limit && start_dw <= limit, "weights step {stop_dw} / {start_dw}");
    for (what, j) in [("stop", stop_jump), ("start", start_jump)] {
        assert!(j < 1.5 * walk_jump, "{what}: {j} m per frame, walking alone {walk_jump}");
        assert!(j < 0.25 * instant, "{what}: {j} m per frame vs an instant switch's {instant}");
    }
}

#[test]
fn agents_fox_scene_resolves_clips_and_runs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut s = crate::crowd::load(&dir.join("fox.toml")).unwrap();
    // The shipped scene's speeds are measured on load (runtime::resolve; tests/rig.rs).
    s.crowds[0].clips.walk.speed = Some(1.0);
    s.crowds[0].clips.run.speed = Some(1.9);
    let model = crate::asset::load(&s.crowds[0].character).unwrap();
    let space = BlendSpace::from_model(&model, &s.crowds[0]).unwrap();
    assert_eq!(space.len(), 3);
    let t = Terrain::new(&s.terrain);
    let mut c = Crowd::new(&s.crowds[0], &t, space, s.crowd_seed(0));
    (0..60).for_each(|_| c.update(DT, &t));
    let mut out = Vec::new();
    c.write_instances(&mut out);
    assert_eq!(out.len(), 200);
    assert!((out[0].0.x_axis.length() - 0.01).abs() < 1e-6);
}

/// A view that finds every agent far (every agent is shorter than `far_px` = infinity),
/// steering every `every` frames.
fn all_far(every: u32) -> SimView {
    use super::super::sim_lod::SimLod;
    let eye = Vec3::new(0.0, 30.0, -40.0);
    let vp = Mat4::perspective_rh(1.0, 1.0, 0.1, 500.0) * Mat4::look_at_rh(eye, Vec3::ZERO, Vec3::Y);
    SimView::new(vp, eye, 500.0, SimLod { every, far_px: f32::INFINITY })
}

#[test]
fn sim_lod_far_agents_steer_every_nth_frame_staggered() {
    let s = scene("count = 40\nplacement = \"disc\"\nspacing = 3.0\nspeed = [1.0, 2.0]\nwalk_time = [20.0, 30.0]\n");
    let (mut c, t) = crowd(&s, 11);
    // Agents whose walk or stop ends within the test also steer on that frame (an event):
    // leave them out.
    let quiet: Vec<bool> = c.agents().iter().map(|a| a.timer > 1.0).collect();
    assert!(quiet.iter().filter(|&&q| q).count() >= 30, "too few agents without an event");
    let v = all_far(4);
    let mut steps: Vec<Vec<u64>> = vec![Vec::new(); c.len()];
    for _ in 0..40 {
        c.update_in_view(DT, &t, Some(&v));
        for (i, a) in c.agents().iter().enumerate() {
            if a.sep_dt > 0.0 && quiet[i] {
                steps[i].push(c.frame);
                // The step covers the frames the agent coasted: 4 of them (fewer the first time).
                assert!((a.sep_dt - 4.0 * DT).abs() < 1e-6 || steps[i].len() == 1, "agent {i}: {}", a.sep_dt);
            }
        }
    }
    for (i, f) in steps.iter().enumerate().filter(|(i, _)| quiet[*i]) {
        // Every 4th frame, and staggered: agent i on the frames where i + frame is a multiple
        // of 4, so a quarter of the crowd steers each frame.
        assert_eq!(f.len(), 10, "agent {i} steered on frames {f:?}");
        assert!(f.iter().all(|&k| (i as u64 + k) % 4 == 0), "agent {i} steered on frames {f:?}");
    }
}

/// Over `frames`, the largest per-frame step of any agent's position (m), phase (cycles) and
/// heading (rad), on the frames `check` says.
fn largest_steps(
    c: &mut Crowd,
    t: &Terrain,
    views: &[Option<SimView>],
    frames: usize,
    check: impl Fn(usize) -> bool,
) -> (f32, f32, f32) {
    let (mut dp, mut dphase, mut dh) = (0f32, 0f32, 0f32);
    for f in 0..frames {
        let before: Vec<(Vec2, f32, f32)> = c.agents().iter().map(|a| (a.pos, a.phase, a.heading)).collect();
        c.update_in_view(DT, t, views[f % views.len()].as_ref());
        if !check(f) {
            continue;
        }
        for (a, (p, ph, h)) in c.agents().iter().zip(before) {
            dp = dp.max(a.pos.distance(p));
            let d = (a.phase - ph).rem_euclid(1.0);
            dphase = dphase.max(d.min(1.0 - d));
            dh = dh.max(super::super::steering::angle_diff(a.heading, h).abs());
        }
    }
    (dp, dphase, dh)
}

#[test]
fn sim_lod_agents_come_into_view_without_a_jump() {
    // Agents alternate between far (coasting, steering every 4th frame) and full rate every
    // 7 frames: each switch must look like any other frame of motion. The bounds: for the
    // position, the fastest any agent can move; for phase and heading, what a full-rate
    // crowd itself does in a frame (measured alongside), plus 1 %.
    let s = scene("count = 200\nplacement = \"disc\"\nspacing = 1.5\nspeed = [1.0, 3.0]\n");
    let (mut full, t) = crowd(&s, 4);
    let mut lod = full.clone();
    let (p_full, ph_full, h_full) = largest_steps(&mut full, &t, &[None], 600, |_| true);
    let mut views: Vec<Option<SimView>> = (0..7).map(|_| Some(all_far(4))).collect();
    views.extend((0..7).map(|_| None));
    // Position and phase on every frame; the heading on the frames at full rate (the first
    // of them is the switch), as a far agent turns in steps of 4 frames while it is far.
    let (p_lod, ph_lod, _) = largest_steps(&mut lod.clone(), &t, &views, 600, |_| true);
    let (_, _, h_lod) = largest_steps(&mut lod, &t, &views, 600, |f| f % 14 >= 7);
    // Nobody moves faster than the top cruising speed plus the separation push (0.3 m/s).
    let most = (3.0 + 0.3) * DT + 1e-5;
    assert!(p_full <= most && p_lod <= most, "position step {p_lod} m (full rate {p_full} m), limit {most} m");
    assert!(ph_lod <= ph_full * 1.01 + 1e-5, "phase step {ph_lod} vs full rate {ph_full}");
    assert!(h_lod <= h_full * 1.01 + 1e-5, "heading step {h_lod} rad vs full rate {h_full}");
}

#[test]
fn sim_lod_keeps_phase_and_position_close_to_full_rate() {
    // Two seconds of a spread-out crowd (no neighbours in range, so the difference is the
    // staggered steering alone) all far, steering every 4th frame, against full rate. The
    // heading controller sees a 4x longer step (turns, accelerations and wander land in one
    // go every 67 ms instead of spread over 4 frames), so positions drift by a few cm a
    // second and phases by the speed difference that causes; bounds: 0.25 m and 0.05 cycles
    // after 2 s (measured: see the assertion messages).
    let s = scene("count = 60\nplacement = \"disc\"\nspacing = 6.0\nspeed = [1.0, 3.0]\nwalk_time = [30.0, 40.0]\n");
    let (mut full, t) = crowd(&s, 8);
    let mut lod = full.clone();
    let v = all_far(4);
    for _ in 0..120 {
        full.update(DT, &t);
        lod.update_in_view(DT, &t, Some(&v));
    }
    let (mut dp, mut dph) = (0f32, 0f32);
    for (a, b) in full.agents().iter().zip(lod.agents()) {
        dp = dp.max(a.pos.distance(b.pos));
        let d = (a.phase - b.phase).rem_euclid(1.0);
        dph = dph.max(d.min(1.0 - d));
    }
    assert!(dp < 0.25, "largest position difference after 2 s: {dp} m");
    assert!(dph < 0.05, "largest phase difference after 2 s: {dph} cycles");
    assert!(dp > 0.0, "the simulation LOD changed nothing: the test would not see it");
}

#[test]
fn a_coasting_agent_stays_on_the_ground() {
    // Far agents take their height from the tangent plane of their last steering frame: over
    // 3 s of the test terrain's hills every agent, on every frame, is within 5 mm of the exact
    // height (measured 1.9 mm at 3 m/s; a far agent is at most 12 px tall, about 6 px per
    // metre, so that is a hundredth of a pixel), and exactly on it on the frames it steers.
    let s = scene("count = 100\nplacement = \"disc\"\nspacing = 3.0\nspeed = [1.0, 3.0]\n");
    let (mut c, t) = crowd(&s, 21);
    let v = all_far(4);
    let mut worst = 0f32;
    for _ in 0..90 {
        c.update_in_view(DT, &t, Some(&v));
        for a in c.agents() {
            let exact = t.height(a.pos.x, a.pos.y);
            if a.sep_dt > 0.0 {
                assert_eq!(a.y, exact, "a steering agent is on the exact height");
            }
            worst = worst.max((a.y - exact).abs());
        }
    }
    assert!(worst < 5e-3, "largest height error of a coasting agent: {worst} m");
    assert!(worst > 0.0, "no agent coasted: the test would not see the plane");
}

#[test]
fn sector_placement_fills_its_wedge_evenly() {
    let s = scene(
        "count = 2000\nplacement = \"sector\"\nheading_deg = 90.0\nhalf_angle_deg = 20.0\ninner_radius = 5.0\nradius = 25.0\n",
    );
    let (c, _) = crowd(&s, 1);
    let (mut near_half, mut left) = (0, 0);
    let mid = ((25f32 * 25.0 + 5.0 * 5.0) / 2.0).sqrt();
    for a in c.agents() {
        let r = a.pos.length();
        let ang = heading_of(a.pos).to_degrees();
        assert!((4.99..=25.01).contains(&r), "radius {r}");
        assert!((ang - 90.0).abs() <= 20.001, "angle {ang}");
        near_half += (r < mid) as usize;
        left += (ang < 90.0) as usize;
    }
    // Even in area: half the agents inside the radius that halves the ring's area, half on
    // each side of the heading (+-2 % for the discrete sequences).
    assert!((960..=1040).contains(&near_half), "{near_half} of 2000 inside the area's median radius");
    assert!((960..=1040).contains(&left), "{left} of 2000 left of the heading");
}

/// `wrap` is `rem_euclid` bit for bit: on [0, 2d) by Sterbenz's lemma, elsewhere by calling it.
#[test]
fn wrap_is_rem_euclid_bit_for_bit() {
    let mut r = crate::crowd::rng::Rng::new(9, 0);
    for d in [1.0f32, 0.8, 1.1333, 2.5, 1e-3] {
        for k in 0..20_000 {
            let x = match k % 4 {
                0 => r.range(0.0, 2.0 * d),
                1 => r.range(-3.0 * d, 5.0 * d),
                2 => d * (k as f32 / 10_000.0),
                _ => f32::from_bits(d.to_bits().wrapping_add(k as u32 % 7).wrapping_sub(3)),
            };
            assert_eq!(super::wrap(x, d).to_bits(), x.rem_euclid(d).to_bits(), "x {x}, d {d}");
        }
    }
}
