//! Foot IK on the built-in: the rig, contacts on slopes, flat ground, unreachable targets,
//! look-at limits, determinism.

use super::*;

/// `layers` padded with empty layers to a full stack.
fn pad(layers: &[Layer]) -> [Layer; MAX_LAYERS] {
    std::array::from_fn(|k| layers.get(k).copied().unwrap_or_default())
}
use crate::asset::builtin;
use crate::crowd::blend_space::BlendSpace;
use crate::crowd::rng::Rng;
use crate::crowd::scene::{parse, Scene, TerrainDesc};
use std::path::Path;

const DT: f32 = 1.0 / 60.0;

fn scene(terrain: &str, extra: &str) -> Scene {
    let text = format!("[terrain]\n{terrain}\n[[crowd]]\ncharacter = \"builtin:humanoid\"\n{extra}");
    parse(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// A crowd of the built-in on hills with slopes of roughly 10-25 degrees where it walks.
fn hilly() -> (Model, IkRig, Scene, Terrain, Crowd) {
    let s = scene(
        "size = 80.0\nheight = 3.5\nhills = 14.0\nseed = 11",
        "count = 120\nplacement = \"disc\"\nspacing = 2.2\nspeed = [1.0, 1.6]\nstop_time = [1.0, 2.0]\n\
         walk_time = [20.0, 30.0]",
    );
    let model = builtin::build_humanoid();
    let rig = IkRig::from_model(&model).unwrap();
    let terrain = Terrain::new(&s.terrain);
    let space = BlendSpace::from_model(&model, &s.crowds[0]).unwrap();
    let crowd = Crowd::new(&s.crowds[0], &terrain, space, 3);
    (model, rig, s, terrain, crowd)
}

fn stats(mut v: Vec<f32>) -> (f32, f32, f32) {
    v.sort_by(f32::total_cmp);
    let at = |q: f32| v[((v.len() - 1) as f32 * q).round() as usize];
    (at(0.5), at(0.95), v[v.len() - 1])
}

fn slope_deg(t: &Terrain, p: Vec3) -> f32 {
    t.normal(p.x, p.z).dot(Vec3::Y).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn foot_ik_rig_from_builtin_names() {
    let model = builtin::build_humanoid();
    let rig = IkRig::from_model(&model).unwrap();
    let skel = &model.skeleton;
    assert_eq!(skel.nodes[rig.pelvis as usize].name, "hips");
    assert_eq!(skel.nodes[rig.legs[0].foot as usize].name, "foot.L");
    assert_eq!(skel.nodes[rig.legs[1].toe as usize].name, "toe.R");
    assert!((rig.legs[0].length - 0.84).abs() < 1e-4, "{}", rig.legs[0].length);
    assert!((rig.legs[1].rest_height - 0.08).abs() < 1e-4);
    let mut broken = model.clone();
    broken.skeleton.nodes[rig.neck as usize].name = "collar".into();
    assert!(IkRig::from_model(&broken).is_none());
}

#[test]
fn foot_ik_contact_on_slopes_beats_ik_off() {
    let (model, rig, _s, terrain, mut crowd) = hilly();
    let settings = IkSettings { range_m: 25.0, ..IkSettings::default() };
    let camera = Vec3::new(0.0, terrain.height(0.0, 0.0) + 1.7, 0.0);
    let mut scratch = IkScratch::new(&model);
    let (mut on, mut off, mut on_slope, mut off_slope, mut slopes) = (vec![], vec![], vec![], vec![], vec![]);
    let mut micros = 0.0;
    let mut solves = 0usize;
    let mut clamped = 0usize;
    let mut bad = Vec::new();
    let leg = rig.legs[0].length;
    for _ in 0..60 {
        crowd.update(DT, &terrain);
    }
    for _ in 0..12 {
        for _ in 0..7 {
            crowd.update(DT, &terrain);
        }
        for i in 0..crowd.len() {
            let (world, layers) = (crowd.world(i), crowd.layers(i));
            if world.w_axis.truncate().distance(camera) > settings.range_m {
                continue;
            }
            let t0 = Instant::now();
            let (ik, st) = solve(&model, &rig, world, &layers, &terrain, &settings, &mut scratch);
            micros += t0.elapsed().as_secs_f64() * 1e6;
            solves += 1;
            clamped += st.drop_clamped as usize;
            let e_on = foot_contact_errors(&model, &rig, world, &layers, &terrain, &ik);
            let e_off = foot_contact_errors(&model, &rig, world, &layers, &terrain, &IkInstanceGpu::NONE);
            for (f, (&(a, planted), &(b, _))) in e_on.iter().zip(&e_off).enumerate() {
                if !planted {
                    continue;
                }
                let ankle = world.transform_point3(scratch.anim[rig.legs[f].foot as usize].w_axis.truncate());
                let slope = slope_deg(&terrain, ankle);
                if !(a < 0.01 && a / leg < 0.012) {
                    bad.push((i, f, a, slope));
                }
                on.push(a);
                off.push(b);
                slopes.push(slope);
                if slope >= 10.0 {
                    on_slope.push(a);
                    off_slope.push(b);
                }
            }
        }
    }
    assert!(on.len() > 500 && on_slope.len() > 100, "{} planted samples, {} on slopes", on.len(), on_slope.len());
    let cm = |(a, b, c): (f32, f32, f32)| {
        format!(
            "median {:.2} cm, p95 {:.2} cm, max {:.2} cm (leg fraction {:.4} / {:.4} / {:.4})",
            a * 100.0,
            b * 100.0,
            c * 100.0,
            a / leg,
            b / leg,
            c / leg
        )
    };
    let (s_on, s_off) = (stats(on.clone()), stats(off.clone()));
    let (ss_on, ss_off) = (stats(on_slope.clone()), stats(off_slope.clone()));
    let sl = stats(slopes);
    println!(
        "planted samples: {} ({} on slopes >= 10 deg); slope under planted feet median {:.1} deg, p95 {:.1}, max {:.1}",
        on.len(),
        on_slope.len(),
        sl.0,
        sl.1,
        sl.2
    );
    println!("IK on,  all planted:   {}", cm(s_on));
    println!("IK off, all planted:   {}", cm(s_off));
    println!("IK on,  slopes >= 10:  {}", cm(ss_on));
    println!("IK off, slopes >= 10:  {}", cm(ss_off));
    println!("solve: {:.1} us per instance over {solves} solves (release, shared machine)", micros / solves as f64);
    println!("drop clamped in {clamped} of {solves} solves; feet over the error bound: {bad:?}");
    assert!(bad.is_empty() && s_on.2 < 0.01);
    assert!(ss_on.0 < ss_off.0 && ss_on.1 < ss_off.1 && ss_on.2 < ss_off.2);
    assert!(ss_off.0 > 5.0 * ss_on.0.max(1e-3), "IK off should be clearly worse on slopes");
}

#[test]
fn foot_ik_flat_ground_keeps_the_animation() {
    let s = scene("height = 0.0", "count = 30\nspeed = [1.2, 1.6]");
    let model = builtin::build_humanoid();
    let rig = IkRig::from_model(&model).unwrap();
    let terrain = Terrain::new(&s.terrain);
    let space = BlendSpace::from_model(&model, &s.crowds[0]).unwrap();
    let mut crowd = Crowd::new(&s.crowds[0], &terrain, space, 1);
    let mut scratch = IkScratch::new(&model);
    let n = model.skeleton.nodes.len();
    for _ in 0..40 {
        crowd.update(DT, &terrain);
        for i in 0..crowd.len() {
            let (world, layers) = (crowd.world(i), crowd.layers(i));
            let (ik, st) = solve(&model, &rig, world, &layers, &terrain, &IkSettings::default(), &mut scratch);
            assert!(st.pelvis_drop_m < 1e-5, "{st:?}");
            let mut local = scratch.sampled.clone();
            apply_overrides(&mut local, &ik);
            let mut m = vec![Mat4::IDENTITY; n];
            local_to_model(&model.skeleton, &local, &mut m);
            for (j, (a, b)) in m.iter().zip(&scratch.anim).enumerate() {
                let d = a.w_axis.distance(b.w_axis);
                assert!(d < 2e-3, "agent {i} joint {j} moved {d} m on flat ground");
            }
        }
    }
}

#[test]
fn foot_ik_unreachable_targets_extend_legs_without_nan() {
    let model = builtin::build_humanoid();
    let rig = IkRig::from_model(&model).unwrap();
    let terrain = Terrain::new(&TerrainDesc { size: 50.0, resolution: 8, height: 3.0, hills: 10.0, seed: 2 });
    let walk = model.find_clip("walk").unwrap() as u32;
    let dur = model.clips[walk as usize].duration;
    let mut scratch = IkScratch::new(&model);
    let n = model.skeleton.nodes.len();
    for (k, lift) in [5.0f32, 50.0, -5.0, 1e6].into_iter().enumerate() {
        for step in 0..8 {
            let layers = pad(&[Layer::new(walk, dur * step as f32 / 8.0, 1.0)]);
            let (x, z) = (3.0 * k as f32, -2.0 + step as f32);
            let world = Mat4::from_rotation_translation(
                Quat::from_rotation_y(0.3 * step as f32),
                Vec3::new(x, terrain.height(x, z) + lift, z),
            );
            let (ik, st) = solve(&model, &rig, world, &layers, &terrain, &IkSettings::default(), &mut scratch);
            let bits: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&ik));
            assert!(bits.iter().all(|v| v.is_finite()), "lift {lift}: NaN in {ik:?}");
            let off = Vec3::from_slice(&ik.pelvis_offset[..3]);
            assert!(off.length() <= MAX_DROP_FRAC * rig.legs[0].length + 1e-4, "lift {lift}: offset {off}");
            if lift > 0.0 {
                assert!(st.drop_clamped, "lift {lift}: {st:?}");
                let mut local = scratch.sampled.clone();
                apply_overrides(&mut local, &ik);
                let mut m = vec![Mat4::IDENTITY; n];
                local_to_model(&model.skeleton, &local, &mut m);
                for (f, leg) in rig.legs.iter().enumerate() {
                    if st.planted[f] < 1.0 {
                        continue;
                    }
                    let hip = m[leg.thigh as usize].w_axis.truncate();
                    let ankle = m[leg.foot as usize].w_axis.truncate();
                    let ext = hip.distance(ankle) / leg.length;
                    assert!(ext > 0.99, "lift {lift} foot {f}: leg extended to {ext} of its length");
                    assert!(ankle.y < hip.y, "leg points down");
                }
            } else {
                assert_eq!(st.pelvis_drop_m, 0.0);
            }
        }
    }
}

#[test]
fn foot_ik_look_at_stays_within_joint_limits() {
    let model = builtin::build_humanoid();
    let rig = IkRig::from_model(&model).unwrap();
    let terrain = Terrain::new(&TerrainDesc { size: 50.0, resolution: 8, height: 2.0, hills: 10.0, seed: 4 });
    let walk = model.find_clip("walk").unwrap() as u32;
    let idle = model.find_clip("idle").unwrap() as u32;
    let mut rng = Rng::new(9, 1);
    let mut scratch = IkScratch::new(&model);
    let limits = rig.look_axes.map(look_limit);
    let (mut worst, mut turned) = (0.0f32, 0);
    for trial in 0..400 {
        let layers = pad(&[
            Layer::new(walk, rng.range(0.0, 1.0), rng.range(0.0, 1.0)),
            Layer::new(idle, rng.range(0.0, 2.0), rng.range(0.01, 1.0)),
        ]);
        let (x, z) = (rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
        let world = Mat4::from_rotation_translation(
            Quat::from_rotation_y(rng.range(-3.0, 3.0)),
            Vec3::new(x, terrain.height(x, z), z),
        );
        let dir = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize_or(Vec3::Z);
        let target = world.transform_point3(Vec3::new(0.0, 1.6, 0.0)) + dir * rng.range(0.3, 15.0);
        let settings = IkSettings {
            look_at: Some(target),
            look_weight: rng.range(0.2, 1.0),
            foot_ik: trial % 2 == 0,
            ..IkSettings::default()
        };
        let (ik, st) = solve(&model, &rig, world, &layers, &terrain, &settings, &mut scratch);
        assert!(st.look_error_rad.is_some());
        let mut local = scratch.sampled.clone();
        apply_overrides(&mut local, &ik);
        for (k, j) in [rig.neck, rig.head].into_iter().enumerate() {
            let c = scratch.sampled[j as usize].rotation.conjugate() * local[j as usize].rotation;
            assert!(limits[k].contains(c, 1e-3), "trial {trial}: joint {j} correction {c} outside {:?}", limits[k]);
            worst = worst.max(crate::anim::ik::rotation_angle(c));
        }
        turned += (ik.count > 0) as usize;
    }
    println!("look-at: largest applied correction {:.1} deg", worst.to_degrees());
    assert!(turned > 350 && worst > 0.5, "the look-at should turn the head");
    // In reach: a target 20 degrees to the side at 3 m is looked at (head weight 1).
    let layers = pad(&[Layer::new(idle, 0.0, 1.0)]);
    let world = Mat4::from_translation(Vec3::new(0.0, terrain.height(0.0, 0.0), 0.0));
    let head = |ik: &IkInstanceGpu, s: &IkScratch| {
        let mut local = s.sampled.clone();
        apply_overrides(&mut local, ik);
        let mut m = vec![Mat4::IDENTITY; local.len()];
        local_to_model(&model.skeleton, &local, &mut m);
        m[rig.head as usize]
    };
    let eye = world.transform_point3(Vec3::new(0.0, 1.57, 0.0));
    let target = eye + Vec3::new(20f32.to_radians().sin(), 0.0, 20f32.to_radians().cos()) * 3.0;
    let settings = IkSettings { look_at: Some(target), foot_ik: false, ..IkSettings::default() };
    let (ik, _) = solve(&model, &rig, world, &layers, &terrain, &settings, &mut scratch);
    let h = head(&ik, &scratch);
    let fwd = (world * h).transform_vector3(rig.head_forward);
    let to = target - world.transform_point3(h.w_axis.truncate());
    let before = world.transform_vector3(scratch.anim[rig.head as usize].transform_vector3(rig.head_forward));
    assert!(
        fwd.angle_between(to) < 0.5 * before.angle_between(to),
        "{} vs {}",
        fwd.angle_between(to),
        before.angle_between(to)
    );
}

#[test]
fn foot_ik_crowd_is_deterministic_and_matches_sequential() {
    let (model, rig, _s, terrain, mut crowd) = hilly();
    for _ in 0..30 {
        crowd.update(DT, &terrain);
    }
    let camera = Vec3::new(2.0, 3.0, -1.0);
    let settings = IkSettings { look_at: Some(camera), ..IkSettings::default() };
    let (mut a, mut b, mut ids_a, mut ids_b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let sa = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, None, &mut a, &mut ids_a);
    let sb = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, None, &mut b, &mut ids_b);
    assert_eq!((a.len(), ids_a.len()), (sa.solved, sa.solved));
    assert_eq!(ids_a, ids_b);
    assert!(sa.solved > 20 && sa.solved == sb.solved, "{sa:?}");
    let bytes = |v: &[IkInstanceGpu]| bytemuck::cast_slice::<IkInstanceGpu, u8>(v).to_vec();
    assert_eq!(bytes(&a), bytes(&b));
    let mut sel = Vec::new();
    select_in_range(&crowd, camera, &settings, None, &mut sel);
    let mut scratch = IkScratch::new(&model);
    let seq: Vec<IkInstanceGpu> = sel
        .iter()
        .map(|&i| i as usize)
        .map(|i| solve(&model, &rig, crowd.world(i), &crowd.layers(i), &terrain, &settings, &mut scratch).0)
        .collect();
    // The selection is the first agents in range, in agent order.
    let r2 = settings.range_m * settings.range_m;
    let near = |i: &u32| crowd.world(*i as usize).w_axis.truncate().distance_squared(camera) <= r2;
    let in_range: Vec<u32> = (0..crowd.len() as u32).filter(near).take(settings.max_instances).collect();
    assert_eq!(sel, in_range);
    assert_eq!(ids_a, sel);
    assert_eq!(bytes(&a), bytes(&seq));
    println!(
        "crowd: {} solved, {:.1} us per instance (rayon, release, shared machine)",
        sa.solved,
        sa.micros_total / sa.solved as f64
    );
}

#[test]
fn foot_ik_out_of_range_is_none() {
    let (model, rig, _s, terrain, mut crowd) = hilly();
    crowd.update(DT, &terrain);
    let (mut out, mut ids) = (Vec::new(), Vec::new());
    let far = Vec3::new(1e4, 0.0, 1e4);
    let st = solve_crowd(&model, &rig, &crowd, &terrain, far, &IkSettings::default(), None, &mut out, &mut ids);
    assert_eq!((st.solved, out.len(), ids.len()), (0, 0, 0));
    // Camera on agent 0 with a 6 m range: only agents within 6 m are solved.
    let camera = crowd.world(0).w_axis.truncate();
    let settings = IkSettings { range_m: 6.0, ..IkSettings::default() };
    let st = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, None, &mut out, &mut ids);
    assert!(st.solved >= 1);
    for i in 0..crowd.len() {
        let d = crowd.world(i).w_axis.truncate().distance(camera);
        match ids.iter().position(|&a| a as usize == i) {
            Some(k) => assert!(d <= 6.0 && out[k].count > 0, "agent {i} at {d} m solved"),
            None => assert!(d > 6.0, "agent {i} at {d} m in range but not solved"),
        }
    }
    // max_instances: only the first 3 in range.
    let settings = IkSettings { range_m: 1e3, max_instances: 3, ..IkSettings::default() };
    let st = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, None, &mut out, &mut ids);
    assert_eq!(st.solved, 3);
    assert_eq!(ids, [0, 1, 2], "the first three in range, in agent order");
    assert!(out.iter().all(|o| o.count > 0));
}

#[test]
fn foot_ik_solves_only_agents_among_those_the_renderer_can_draw() {
    let (model, rig, _s, terrain, mut crowd) = hilly();
    crowd.update(DT, &terrain);
    let camera = crowd.world(0).w_axis.truncate();
    let (mut out, mut ids) = (Vec::new(), Vec::new());
    // Every other agent is "in view"; one index past the crowd is ignored.
    let n = crowd.len() as u32;
    let among: Vec<u32> = (0..n).step_by(2).chain([n]).collect();
    let settings = IkSettings { range_m: 1e3, ..IkSettings::default() };
    let st = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, Some(&among), &mut out, &mut ids);
    assert_eq!(ids, among[..among.len() - 1], "in range and among, in agent order");
    assert_eq!(st.solved, ids.len());
    // The cap counts only agents among them: the first three even ones.
    let capped = IkSettings { max_instances: 3, ..settings };
    solve_crowd(&model, &rig, &crowd, &terrain, camera, &capped, Some(&among), &mut out, &mut ids);
    assert_eq!(ids, [0, 2, 4]);
    // Each solved agent's corrections are those of a solve over everyone.
    let (mut all, mut all_ids) = (Vec::new(), Vec::new());
    solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, None, &mut all, &mut all_ids);
    for (k, &i) in ids.iter().enumerate() {
        let j = all_ids.iter().position(|&a| a == i).unwrap();
        assert_eq!(bytemuck::bytes_of(&out[k]), bytemuck::bytes_of(&all[j]), "agent {i}");
    }
    // Among none: nothing solved.
    let st = solve_crowd(&model, &rig, &crowd, &terrain, camera, &settings, Some(&[]), &mut out, &mut ids);
    assert_eq!((st.solved, out.len()), (0, 0));
}
