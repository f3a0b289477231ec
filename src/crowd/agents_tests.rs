//! Tests of `crowd::agents`.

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
