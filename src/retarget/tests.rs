//! Retargeting on real skeletons: onto itself (identity), onto a built-in with longer legs,
//! and the CMU takes onto CesiumMan.

use super::*;
use crate::asset::rig;

fn shared(rel: &str) -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel);
    assert!(p.exists(), "test asset missing: looked for {}", p.display());
    crate::asset::load(p.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

/// Every node's model-space position, source vs retargeted target, at each sample.
fn worst_joint_error(source: &Rigged, clip: usize, target: &Rigged, frames: &[Vec<Transform>], times: &[f32]) -> f32 {
    let mut m = vec![Mat4::IDENTITY; target.model.skeleton.nodes.len()];
    let mut worst = 0f32;
    for (f, &t) in frames.iter().zip(times) {
        local_to_model(&target.model.skeleton, f, &mut m);
        let src = posed_model(source.model, &source.model.clips[clip], t);
        for (a, b) in src.iter().zip(&m) {
            worst = worst.max(a.w_axis.truncate().distance(b.w_axis.truncate()));
        }
    }
    worst
}

#[test]
fn a_clip_retargeted_onto_its_own_skeleton_is_reproduced() {
    let builtin = crate::asset::builtin::build_humanoid();
    let cesium = shared("gltf/CesiumMan/CesiumMan.glb");
    let cmu = shared("bvh/cmu_131_03_start_hop_stop.bvh");
    for (m, clip) in [(&builtin, "walk"), (&builtin, "run"), (&builtin, "wave"), (&cesium, "0"), (&cmu, "0")] {
        let map = rig::map(m);
        let r = Rigged { model: m, map: &map };
        let ci = m.find_clip(clip).unwrap();
        let times = sample_times(m.clips[ci].duration.min(3.0));
        let frames = retarget_frames(&r, ci, &r, Mode::Adjusted, &times);
        let e = worst_joint_error(&r, ci, &r, &frames, &times);
        assert!(e < 1e-5 * map.leg_length, "{} {clip}: worst joint {e} (leg {})", m.source, map.leg_length);
    }
}

/// The built-in with shins and feet 1.3 times as long (the ankle and the knee further down
/// the leg), standing on the ground, through the glTF exporter and importer.
fn long_legged() -> Model {
    let mut m = crate::asset::builtin::build_humanoid();
    let map = rig::map(&m);
    let rest = rest_model(&m);
    let low = |m: &Model| {
        let r = rest_model(m);
        (0..2)
            .map(|s| r[map.get(rig::side_base(s) + rig::TOES).unwrap() as usize].w_axis.y)
            .fold(f32::INFINITY, f32::min)
    };
    let before = low(&m);
    for s in 0..2 {
        for b in [rig::SHIN, rig::FOOT] {
            let n = map.get(rig::side_base(s) + b).unwrap() as usize;
            m.skeleton.nodes[n].rest.translation *= 1.3;
        }
    }
    let hips = map.get(rig::HIPS).unwrap() as usize;
    m.skeleton.nodes[hips].rest.translation.y += before - low(&m);
    let _ = rest;
    m.clips.clear();
    let bytes = crate::asset::export::to_glb_bytes(&m);
    crate::asset::gltf_import::import_bytes(std::path::Path::new("long-legged.glb"), &bytes).unwrap()
}

#[test]
fn longer_legs_keep_their_lengths_scale_the_stride_and_stay_planted() {
    let src = crate::asset::builtin::build_humanoid();
    let smap = rig::map(&src);
    let tgt = long_legged();
    let tmap = rig::map(&tgt);
    assert!(tmap.is_humanoid(), "{:?}", tmap.not_humanoid_reason());
    let (s, t) = (Rigged { model: &src, map: &smap }, Rigged { model: &tgt, map: &tmap });
    let plan = Plan::new(&s, &t);
    let leg_ratio = plan.k;
    assert!((leg_ratio - 1.3).abs() < 0.05, "leg ratio {leg_ratio}");
    for clip in ["walk", "run"] {
        let ci = src.find_clip(clip).unwrap();
        let times = sample_times(src.clips[ci].duration);
        let c = contacts::detect(&s, ci, &times);
        let adjusted = retarget_frames(&s, ci, &t, Mode::Adjusted, &times);
        let mut frames = adjusted.clone();
        contacts::plant(&t, &plan, &c, &times, &mut frames);
        let m = metrics::measure(&s, ci, &t, &plan, &c, &times, &frames);
        assert!(m.bone_length_error < 1e-5, "{clip}: bone lengths change by {} leg lengths", m.bone_length_error);
        assert!(
            m.contact_samples > times.len() / 2,
            "{clip}: {} contact samples of {}",
            m.contact_samples,
            times.len()
        );
        assert!(m.sliding_p95 < 0.05, "{clip}: sliding p95 {} m/s with cleanup", m.sliding_p95);
        // The stride (fore-aft range of each ankle) of the adjusted retarget scales by the leg
        // ratio within 2 % (the cleanup then moves the feet by up to a few centimetres).
        for side in 0..2 {
            let range = |r: &Rigged, f: &dyn Fn(usize) -> Vec<Mat4>| {
                let n = r.map.get(rig::side_base(side) + rig::FOOT).unwrap() as usize;
                let z: Vec<f32> = (0..times.len()).map(|k| f(k)[n].w_axis.z).collect();
                z.iter().cloned().fold(f32::NEG_INFINITY, f32::max) - z.iter().cloned().fold(f32::INFINITY, f32::min)
            };
            let src_range = range(&s, &|k| posed_model(&src, &src.clips[ci], times[k]));
            let tgt_range = range(&t, &|k| {
                let mut m = vec![Mat4::IDENTITY; tgt.skeleton.nodes.len()];
                local_to_model(&tgt.skeleton, &adjusted[k], &mut m);
                m
            });
            let r = tgt_range / src_range;
            assert!((r / leg_ratio - 1.0).abs() < 0.02, "{clip} side {side}: stride ratio {r}, leg ratio {leg_ratio}");
        }
    }
}

#[test]
fn the_cmu_walk_on_cesium_man_adjusted_beats_naive_and_cleanup_plants_the_feet() {
    let src = shared("bvh/cmu_131_01_start_walk_stop.bvh");
    let tgt = shared("gltf/CesiumMan/CesiumMan.glb");
    let (smap, tmap) = (rig::map(&src), rig::map(&tgt));
    let (s, t) = (Rigged { model: &src, map: &smap }, Rigged { model: &tgt, map: &tmap });
    let plan = Plan::new(&s, &t);
    let times = sample_times(src.clips[0].duration);
    let c = contacts::detect(&s, 0, &times);
    // The take starts and stops standing: most samples have a foot down, and the ground
    // does not move (root motion).
    assert!(c.ground_velocity.length() < 0.05, "{:?}", c.ground_velocity);
    let run = |mode, clean| {
        let mut f = retarget_frames(&s, 0, &t, mode, &times);
        if clean {
            contacts::plant(&t, &plan, &c, &times, &mut f);
        }
        metrics::measure(&s, 0, &t, &plan, &c, &times, &f)
    };
    let (naive, adjusted, cleaned) = (run(Mode::Naive, false), run(Mode::Adjusted, false), run(Mode::Adjusted, true));
    assert!(adjusted.effector_error_mean < naive.effector_error_mean / 3.0, "{naive:?} {adjusted:?}");
    assert!(adjusted.penetration < naive.penetration, "{naive:?} {adjusted:?}");
    assert!(cleaned.sliding_p95 < adjusted.sliding_p95 / 2.0, "{adjusted:?} {cleaned:?}");
    assert!(cleaned.bone_length_error < 1e-5, "{cleaned:?}");
}

#[test]
fn measured_speeds_of_the_builtin_match_the_authored_ones() {
    let b = crate::asset::builtin::build_humanoid();
    let map = rig::map(&b);
    let feet = locomotion::feet_of(&b, Some(&map), &[]).unwrap();
    for (clip, authored) in [("walk", 1.4), ("run", 3.0)] {
        let a = locomotion::analyse(&b, b.find_clip(clip).unwrap(), &feet).unwrap();
        assert!((a.speed / authored - 1.0).abs() < 0.03, "{clip}: measured {} m/s, authored {authored}", a.speed);
        assert!(!a.root_motion, "{clip} is in place");
        // Left and right strike half a cycle apart.
        let (l, r) = (a.strike[0].unwrap(), a.strike[1].unwrap());
        assert!(((r - l).rem_euclid(1.0) - 0.5).abs() < 0.05, "{clip}: strikes at {l} and {r}");
    }
    // The CMU walk moves itself (root motion): the same analysis measures its travel.
    let cmu = shared("bvh/cmu_131_01_start_walk_stop.bvh");
    let cmap = rig::map(&cmu);
    let feet = locomotion::feet_of(&cmu, Some(&cmap), &[]).unwrap();
    let a = locomotion::analyse(&cmu, 0, &feet).unwrap();
    assert!(a.root_motion && a.speed > 0.1 && a.speed < 1.5, "{a:?}");
}

#[test]
fn the_fox_has_four_paws_and_its_planted_walk_holds_them_to_the_ground_speed() {
    let fox = shared("gltf/Fox/Fox.glb");
    let found: Vec<&str> =
        locomotion::find_feet(&fox).iter().map(|&j| fox.skeleton.nodes[j as usize].name.as_str()).collect();
    assert_eq!(found, ["b_RightHand_08", "b_LeftHand_011", "b_LeftFoot02_018", "b_RightFoot02_022"]);
    let feet = locomotion::feet_of(&fox, Some(&rig::map(&fox)), &[]).unwrap();
    assert_eq!(feet.how, "found");
    assert!(feet.legs.iter().all(|l| l.is_some()), "every paw has a leg: {:?}", feet.legs);
    for name in ["Walk", "Run"] {
        let ci = fox.find_clip(name).unwrap();
        let before = locomotion::analyse(&fox, ci, &feet).unwrap();
        let planted = locomotion::plant_clip(&fox, ci, &feet).unwrap();
        let clip = &fox.clips[ci];
        let times = sample_times(clip.duration);
        let opt: Vec<Option<contacts::FootGeom>> = feet.geoms.iter().copied().map(Some).collect();
        let c = contacts::detect_feet(&fox, ci, &opt, feet.leg_length, &times, true);
        let posed: Vec<Vec<Mat4>> = times.iter().map(|&t| posed_model(&fox, &planted, t)).collect();
        // Within each contact run (cyclic, as planted), the planted paw moves with the ground.
        let period = times.len() - 1;
        let mut slips = Vec::new();
        for (s, g) in feet.geoms.iter().enumerate() {
            for (a, z) in contacts::runs_of(&c.sides[s][..period], true) {
                for v in a + 1..=z {
                    let (p, q) = ((v - 1) % period, v % period);
                    let dt = if q == 0 { times[period] - times[p] } else { times[q] - times[p] };
                    let (pa, pb) = (&posed[p], if q == 0 { &posed[period] } else { &posed[q] });
                    slips.push(contacts::slip(g, pa, pb, dt, c.ground_velocity).0);
                }
            }
        }
        // Fox units are centimetres. Most planted samples hold still to float rounding; the
        // rest are where the IK cannot reach: the front legs are straight in the rest pose,
        // and a paw held back over a long contact runs out of leg (it then slides as little
        // as the leg allows).
        let n = slips.len();
        let still = slips.iter().filter(|&&v| v < 0.5).count();
        let p95 = contacts::percentile(&mut slips, 0.95);
        eprintln!("{name}: {still} of {n} planted samples still; p95 {p95} units/s, authored {}", before.slip_p95);
        assert!(n > 20 && still * 4 >= n * 3, "{name}: {still} of {n} planted samples hold still");
        assert!(p95 < 0.5 * before.slip_p95, "{name}: planted p95 {p95} units/s, authored {}", before.slip_p95);
        assert!(before.slip_p95 > 20.0, "{name}: the authored clip slips ({})", before.slip_p95);
        // No jump at the seam: stepping from the last distinct sample into the loop's start
        // moves no joint further than the largest step anywhere else in the planted clip
        // (a seam planted as two separate runs jumps by the slip of the whole contact).
        let step =
            |a: &[Mat4], b: &[Mat4]| a.iter().zip(b).map(|(x, y)| x.w_axis.distance(y.w_axis)).fold(0f32, f32::max);
        let seam = step(&posed[period - 1], &posed[period]);
        let inner = (1..period).map(|k| step(&posed[k - 1], &posed[k])).fold(0f32, f32::max);
        assert!(seam <= inner, "{name}: seam step {seam} units, largest other step {inner}");
        // The speed is the authored one: planting turns the legs' joints only.
        let after = {
            let mut m = fox.clone();
            m.clips[ci] = planted.clone();
            locomotion::analyse(&m, ci, &feet).unwrap()
        };
        assert!((after.speed / before.speed - 1.0).abs() < 0.02, "{name}: speed {} -> {}", before.speed, after.speed);
    }
}

#[test]
fn a_foot_down_for_the_whole_loop_is_left_as_animated() {
    let fox = shared("gltf/Fox/Fox.glb");
    let feet = locomotion::feet_of(&fox, None, &[]).unwrap();
    let ci = fox.find_clip("Walk").unwrap();
    let times = sample_times(fox.clips[ci].duration);
    let frames: Vec<Vec<Transform>> = times
        .iter()
        .map(|&t| {
            let mut l = vec![Transform::IDENTITY; fox.skeleton.nodes.len()];
            crate::anim::sample_clip(&fox.skeleton, &fox.clips[ci], t, &mut l);
            l
        })
        .collect();
    // Every paw "in contact" on every sample against a moving ground: nothing to hold.
    let c =
        contacts::Contacts { sides: vec![vec![true; times.len()]; 4], ground_velocity: Vec3::new(0.0, 0.0, -100.0) };
    let mut planted = frames.clone();
    contacts::plant_legs(&fox.skeleton, &feet.legs, &c, c.ground_velocity, &times, &mut planted, true);
    assert_eq!(planted[..times.len() - 1], frames[..times.len() - 1]);
}
