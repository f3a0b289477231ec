//! The GPU's culling and LOD choice against the same rule on the CPU
//! (passes::cull::cull_lod_cpu), frame by frame along a slow camera move, on a real scene;
//! an instance straddling the frustum edge is kept; hysteresis holds; an instance that leaves
//! the view and returns has lost its LOD state, as the rule says, though the CPU's pre-test
//! left it out while it was away.

mod common;

use glam::{Mat4, Vec3};
use horde::frame::{CullOptions, Renderer};
use horde::passes::cull::{cull_lod_cpu, select_lod, CullResult};
use horde::passes::types::InstanceGpu;
use horde::runtime::{set_total_instances, SceneRun};

use common::{camera, gpu_results};

#[test]
fn gpu_cull_and_lod_equal_the_cpu_rule_along_a_camera_move() {
    let mut scene = horde::crowd::default_scene();
    set_total_instances(&mut scene, 1500);
    let run = SceneRun::new(scene).unwrap();
    let inst = &run.instances[0];
    let worlds: Vec<Mat4> = inst.iter().map(|i| Mat4::from_cols_array_2d(&i.world)).collect();
    let (w, h) = (320, 180);
    let ctx = common::context();
    {
        // Thresholds for this small target, so the move sees every LOD.
        let opts = CullOptions { lod_px: Some([30.0, 15.0, 6.0]), ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &run.characters(), w, h, opts).unwrap();
        let mut prev = vec![u32::MAX; inst.len()];
        let mut seen = [0usize; 5];
        // Whether the CPU's pre-test (passes::cull::precull) left instances out of the GPU's.
        let mut tested_fewer = false;
        // Walk the camera slowly into the crowd: instances cross LOD boundaries and the
        // frustum edges, and hysteresis state carries from frame to frame.
        for step in 0..24 {
            let eye = Vec3::new(-40.0 + step as f32 * 1.5, 8.0, -60.0 + step as f32 * 1.5);
            let f = camera(eye, eye + Vec3::new(0.6, -0.15, 1.0), w, h);
            r.frame(&f, inst, false).unwrap();
            tested_fewer |= r.last_tested(0) < inst.len() as u32;
            let consts = r.batch_constants(0, &f, inst.len() as u32);
            let cpu = cull_lod_cpu(&consts, &worlds, &mut prev);
            let gpu = gpu_results(&r, inst.len());
            let differ: Vec<usize> = (0..inst.len()).filter(|&i| cpu[i] != gpu[i]).collect();
            assert!(
                differ.is_empty(),
                "step {step}: {} instances differ, e.g. {} cpu {:?} gpu {:?}",
                differ.len(),
                differ[0],
                cpu[differ[0]],
                gpu[differ[0]]
            );
            for c in &cpu {
                match c {
                    CullResult::Culled => seen[4] += 1,
                    CullResult::Visible(l) => seen[*l as usize] += 1,
                    CullResult::Impostor => unreachable!("no atlas was given"),
                }
            }
        }
        // The move must have exercised culling and several LODs, or the test proves little.
        eprintln!("decisions seen: LOD0..3 {:?}, culled {}", &seen[..4], seen[4]);
        assert!(seen[4] > 0 && seen.iter().filter(|&&n| n > 0).count() >= 4, "{seen:?}");
        assert!(tested_fewer, "the CPU pre-test never left an instance out");
    }
    common::finish(ctx);
}

#[test]
fn instance_straddling_the_frustum_edge_is_kept() {
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let (w, h) = (256, 256);
    let f = camera(Vec3::new(0.0, 1.0, 10.0), Vec3::new(0.0, 1.0, 0.0), w, h);
    let ctx = common::context();
    {
        let mut r = Renderer::with_characters(&ctx, &[(&model, 3)], w, h, CullOptions::default()).unwrap();
        let consts = r.batch_constants(0, &f, 3);
        let radius = consts.bounds[3];
        // The left plane at z = 0 is at x = -10 tan(25 deg) (square view); put the sphere's
        // centre outside it by half its radius, well outside by three radii, and inside.
        let edge = -10.0 * 25f32.to_radians().tan();
        let cx = consts.bounds[0];
        let xs = [edge - 0.5 * radius - cx, edge - 3.0 * radius - cx, 0.0];
        let inst: Vec<InstanceGpu> = xs
            .iter()
            .map(|&x| InstanceGpu::new(Mat4::from_translation(Vec3::new(x, 0.0, 0.0)), 1, 0.3, [1.0; 4]))
            .collect();
        r.frame(&f, &inst, false).unwrap();
        let got = gpu_results(&r, 3);
        assert!(matches!(got[0], CullResult::Visible(_)), "straddling instance culled: {got:?}");
        assert_eq!(got[1], CullResult::Culled, "instance three radii outside was kept");
        assert!(matches!(got[2], CullResult::Visible(_)));
    }
    common::finish(ctx);
}

#[test]
fn an_instance_back_in_view_has_no_stale_lod_state() {
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let (w, h) = (256, 256);
    let eye = Vec3::new(0.0, 1.0, 10.0);
    let f = camera(eye, Vec3::new(0.0, 1.0, 0.0), w, h);
    let ctx = common::context();
    {
        let mut r = Renderer::with_characters(&ctx, &[(&model, 1)], w, h, CullOptions::default()).unwrap();
        let c = r.batch_constants(0, &f, 1);
        let rl = if c.lod_radius > 0.0 { c.lod_radius } else { c.bounds[3] };
        let centre = Vec3::new(c.bounds[0], c.bounds[1], c.bounds[2]);
        // On the view axis at a projected size `px`: centre at eye + (0, 0, -d).
        let at = |px: f32| {
            let d = rl * c.proj_scale / px;
            let p = eye - Vec3::Z * d - centre;
            InstanceGpu::new(Mat4::from_translation(p), 1, 0.3, [1.0; 4])
        };
        let behind = InstanceGpu::new(Mat4::from_translation(eye + Vec3::Z * 30.0), 1, 0.3, [1.0; 4]);
        let (t0, band) = (c.lod_px[0], c.lod_px[3]);
        // Inside the band below LOD0's threshold: LOD0 holds there, a fresh instance is LOD1.
        let inside_band = t0 * (1.0 - 0.5 * band);
        assert_eq!(select_lod(inside_band, 0, c.lod_px, 0.0), 0);
        assert_eq!(select_lod(inside_band, u32::MAX, c.lod_px, 0.0), 1);
        let seq = [
            (at(2.0 * t0), 1, CullResult::Visible(0)),
            // Leaving: tested once more (the GPU resets its LOD state), then left out.
            (behind, 1, CullResult::Culled),
            (behind, 0, CullResult::Culled),
            (behind, 0, CullResult::Culled),
            (at(inside_band), 1, CullResult::Visible(1)),
        ];
        for (k, (inst, tested, want)) in seq.iter().enumerate() {
            r.frame(&f, std::slice::from_ref(inst), false).unwrap();
            assert_eq!(r.last_tested(0), *tested, "frame {k}: instances the GPU tested");
            assert_eq!(gpu_results(&r, 1)[0], *want, "frame {k}");
        }
    }
    common::finish(ctx);
}

#[test]
fn hysteresis_holds_near_a_boundary() {
    // Thresholds 100 / 50 / 20 px, 10 % band. A size wandering within the band around 50 px
    // keeps its LOD; it changes only when it leaves the band.
    let t = [100.0, 50.0, 20.0, 0.1];
    let mut lod = select_lod(60.0, u32::MAX, t, 0.0);
    assert_eq!(lod, 1);
    for px in [52.0, 49.0, 47.0, 51.0, 46.0, 53.0, 45.5] {
        lod = select_lod(px, lod, t, 0.0);
        assert_eq!(lod, 1, "flickered at {px} px");
    }
    lod = select_lod(44.0, lod, t, 0.0);
    assert_eq!(lod, 2, "did not switch below the band");
    for px in [46.0, 52.0, 54.0, 49.0] {
        lod = select_lod(px, lod, t, 0.0);
        assert_eq!(lod, 2, "flickered back at {px} px");
    }
    lod = select_lod(56.0, lod, t, 0.0);
    assert_eq!(lod, 1, "did not switch above the band");
    // From nothing (first frame) the raw rule applies.
    assert_eq!(select_lod(150.0, u32::MAX, t, 0.0), 0);
    assert_eq!(select_lod(5.0, u32::MAX, t, 0.0), 3);
}

#[test]
fn hysteresis_holds_at_the_impostor_boundary() {
    // LOD3 above 8 px, impostors at or below; 10 % band: 7.2 to 8.8 px.
    let (t, imp) = ([100.0, 50.0, 20.0, 0.1], 8.0);
    let mut lod = select_lod(12.0, u32::MAX, t, imp);
    assert_eq!(lod, 3);
    for px in [8.5, 7.9, 7.5, 8.7, 7.3] {
        lod = select_lod(px, lod, t, imp);
        assert_eq!(lod, 3, "flickered to an impostor at {px} px");
    }
    lod = select_lod(7.1, lod, t, imp);
    assert_eq!(lod, 4, "did not become an impostor below the band");
    for px in [7.5, 8.2, 8.7, 7.9] {
        lod = select_lod(px, lod, t, imp);
        assert_eq!(lod, 4, "flickered back to a mesh at {px} px");
    }
    lod = select_lod(8.9, lod, t, imp);
    assert_eq!(lod, 3, "did not return to LOD3 above the band");
    // From nothing: the raw rule (at the boundary itself: an impostor).
    assert_eq!(select_lod(8.0, u32::MAX, t, imp), 4);
    assert_eq!(select_lod(8.01, u32::MAX, t, imp), 3);
    // A far jump from an impostor to LOD1 needs no band of its own.
    assert_eq!(select_lod(70.0, 4, t, imp), 1);
    // Without impostors (size 0) an old impostor state counts as none.
    assert_eq!(select_lod(5.0, 4, t, 0.0), 3);
}

#[test]
fn pool_shortage_demotes_instead_of_dropping() {
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let (w, h) = (128, 128);
    let f = camera(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 1.0, 0.0), w, h);
    let ctx = common::context();
    {
        // Four close instances all want LOD0 (5,836 vertices); the pool has room for one at
        // LOD0 plus 3,973 vertices: then LOD1 (3,173), and LOD3 (369) twice, as LOD2 (955)
        // no longer fits in the 800 left.
        let lod0 = 5836u64;
        assert_eq!(model.vertex_count() as u64, lod0);
        let opts =
            CullOptions { pool_vertices: Some(lod0 + 3973), lod_px: Some([10.0, 5.0, 2.0]), ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[(&model, 4)], w, h, opts).unwrap();
        let inst: Vec<InstanceGpu> = (0..4)
            .map(|i| InstanceGpu::new(Mat4::from_translation(Vec3::new(i as f32 * 0.01, 0.0, 0.0)), 1, 0.3, [1.0; 4]))
            .collect();
        let t = r.frame(&f, &inst, true).unwrap();
        let (per_lod, culled, demoted, dropped) = horde::frame::lod_histogram(&t.counters[0]);
        assert_eq!(culled, 0);
        assert_eq!(per_lod.iter().sum::<u32>() + dropped, 4);
        assert_eq!(per_lod[0], 1, "{per_lod:?}");
        assert_eq!((demoted, dropped), (3, 0), "{per_lod:?}");
        assert_eq!(per_lod, [1, 1, 0, 2]);
    }
    common::finish(ctx);
}

#[test]
fn pool_ranges_never_overlap_when_the_pool_runs_short() {
    // 3,000 instances near the camera all want LOD0, the pool holds about a third of that:
    // most are demoted, the rest dropped, and however the GPU's threads interleave their
    // allocations, no two visible instances may share a vertex of the pool.
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let (w, h) = (128, 128);
    let f = camera(Vec3::new(0.0, 1.0, 12.0), Vec3::new(0.0, 1.0, 0.0), w, h);
    let ctx = common::context();
    {
        let n = 3000u32;
        let pool = model.vertex_count() as u64 * n as u64 / 3 + 1500;
        let opts = CullOptions {
            frustum: false,
            pool_vertices: Some(pool),
            lod_px: Some([1.0, 0.5, 0.2]),
            ..Default::default()
        };
        let mut r = Renderer::with_characters(&ctx, &[(&model, n)], w, h, opts).unwrap();
        let counts: Vec<u64> = r.lod_levels(0).iter().map(|l| l.0 as u64).collect();
        let inst: Vec<InstanceGpu> = (0..n)
            .map(|i| {
                let p = Vec3::new((i % 60) as f32 * 0.2 - 6.0, 0.0, -((i / 60) as f32) * 0.2);
                InstanceGpu::new(Mat4::from_translation(p), 1, 0.3, [1.0; 4])
            })
            .collect();
        for _ in 0..3 {
            let t = r.frame(&f, &inst, false).unwrap();
            let (per_lod, _, demoted, _) = horde::frame::lod_histogram(&t.counters[0]);
            assert!(demoted > 0 && per_lod[0] > 0, "the pool must run short: {per_lod:?}");
            let mut ranges: Vec<(u64, u64)> =
                r.read_visible().unwrap().iter().map(|v| (v.skinned_base as u64, counts[v.lod as usize])).collect();
            ranges.sort();
            for w in ranges.windows(2) {
                assert!(w[0].0 + w[0].1 <= w[1].0, "overlapping pool ranges {:?} and {:?}", w[0], w[1]);
            }
            let (b, c) = *ranges.last().unwrap();
            assert!(b + c <= r.pool_vertices(0), "range past the pool");
        }
    }
    common::finish(ctx);
}

#[test]
fn animation_lod_resamples_every_nth_frame_staggered() {
    // Every instance at every LOD resamples every 2nd frame: on frame 1 the instances with
    // (1 + i) % 2 == 0 take the new time, the others keep the pose sampled on frame 0.
    let model = horde::asset::load("builtin:humanoid").unwrap();
    let walk = model.find_clip("walk").unwrap() as u32;
    let (w, h) = (64, 64);
    let f = camera(Vec3::new(0.0, 1.0, 30.0), Vec3::new(0.0, 1.0, 0.0), w, h);
    let ctx = common::context();
    {
        let opts = CullOptions { frustum: false, anim_every: [2; 4], ..Default::default() };
        let mut r = Renderer::with_characters(&ctx, &[(&model, 4)], w, h, opts).unwrap();
        r.keep_model_matrices().unwrap();
        let inst = |t: f32| -> Vec<InstanceGpu> {
            (0..4)
                .map(|i| InstanceGpu::new(Mat4::from_translation(Vec3::new(i as f32, 0.0, 0.0)), walk, t, [1.0; 4]))
                .collect()
        };
        r.frame(&f, &inst(0.1), false).unwrap();
        r.frame(&f, &inst(0.6), false).unwrap();
        let globals = r.read_globals(4).unwrap();
        let nodes = model.skeleton.nodes.len();
        for i in 0..4usize {
            let t = if (1 + i) % 2 == 0 { 0.6 } else { 0.1 };
            let world = Mat4::from_translation(Vec3::new(i as f32, 0.0, 0.0));
            let want = horde::jobs::cpu_pose(&model, Some(walk as usize), t, world);
            for j in 0..nodes {
                let d = (globals[i * nodes + j].w_axis - want.model[j].w_axis).length();
                assert!(d < 1e-4, "instance {i} node {j}: pose not from t = {t} ({d})");
            }
        }
    }
    common::finish(ctx);
}

/// Two runs of `scene` with IK `ik`, each with its own renderer (default culling) at `w` x `h`.
fn twin_runs(
    ctx: &std::sync::Arc<horde::gpu::Context>,
    scene: &horde::crowd::Scene,
    ik: horde::crowd::foot_ik::IkSettings,
    w: u32,
    h: u32,
) -> [(SceneRun, Renderer); 2] {
    [0, 1].map(|_| {
        let mut run = SceneRun::new(scene.clone()).unwrap();
        run.ik_settings = Some(ik);
        let r = Renderer::with_characters(ctx, &run.characters(), w, h, CullOptions::default()).unwrap();
        (run, r)
    })
}

/// `SceneRun::advance` leaves the records of agents the renderer's pre-test drops partial
/// (world matrix only) and completes the rest in `submit`: the frames must be the frames of
/// whole records, pixel for pixel, while some records really are partial.
#[test]
fn partial_records_render_the_frames_of_whole_ones() {
    let mut scene = horde::crowd::default_scene();
    set_total_instances(&mut scene, 3000);
    let (w, h) = (320, 180);
    let ctx = common::context();
    {
        // IK on, so that completing a record must keep its IK slot.
        let ik = horde::crowd::foot_ik::IkSettings { range_m: 500.0, ..Default::default() };
        let [(mut whole, mut rw), (mut lazy, mut rl)] = twin_runs(&ctx, &scene, ik, w, h);
        let (mut stale_seen, mut ik_seen) = (0, 0);
        for frame in 0..6 {
            let dt = whole.scene.time_step;
            whole.set_view_size(w, h);
            lazy.set_view_size(w, h);
            whole.update(dt);
            lazy.advance(dt);
            whole.solve_ik();
            lazy.solve_ik();
            let consts = whole.frame_constants(w, h);
            whole.submit(&mut rw, &consts).unwrap();
            lazy.submit(&mut rl, &consts).unwrap();
            rw.wait_all().unwrap();
            rl.wait_all().unwrap();
            let (a, b) = (&whole.instances[0], &lazy.instances[0]);
            assert!(
                a.iter().zip(b).all(|(x, y)| x.world == y.world && x.ik == y.ik && x.morph_count == y.morph_count),
                "frame {frame}: worlds, IK or morph fields differ"
            );
            ik_seen += b.iter().filter(|x| x.ik != horde::passes::types::NO_IK).count();
            stale_seen += a.iter().zip(b).filter(|(x, y)| bytemuck::bytes_of(*x) != bytemuck::bytes_of(*y)).count();
            // Every record the GPU drew from is whole, byte for byte, agents that walked into
            // view since the last frame included.
            let mut drawn: Vec<u32> = rl.read_visible().unwrap().iter().map(|v| v.instance).collect();
            drawn.extend(rl.read_impostors().unwrap());
            for i in drawn {
                let i = i as usize;
                assert!(
                    bytemuck::bytes_of(&a[i]) == bytemuck::bytes_of(&b[i]),
                    "frame {frame}: agent {i}'s record is drawn but not whole"
                );
            }
            assert!(rw.image() == rl.image(), "frame {frame}: the images differ");
            let mut vw: Vec<u32> = rw.read_visible().unwrap().iter().map(|v| v.instance).collect();
            let mut vl: Vec<u32> = rl.read_visible().unwrap().iter().map(|v| v.instance).collect();
            vw.sort();
            vl.sort();
            assert_eq!(vw, vl, "frame {frame}: visible instances differ");
        }
        assert!(stale_seen > 0, "no record was left partial: the test proves nothing");
        assert!(ik_seen > 0, "no agent had IK: the IK slot's survival is untested");
        eprintln!("records left partial over 6 frames: {stale_seen}");
    }
    common::finish(ctx);
}

/// IK only for the instances the renderer's pre-test keeps (`SceneRun::prepare_read`, then
/// `solve_ik_among`, as `step` and the benchmark run it) renders the frames of IK for every
/// agent in range, pixel for pixel, while agents in range but out of view really go without.
#[test]
fn ik_for_the_instances_in_view_renders_the_frames_of_ik_for_all() {
    let mut scene = horde::crowd::default_scene();
    set_total_instances(&mut scene, 2000);
    // From inside the crowd, looking along +z: agents behind and beside the camera are in IK
    // range but out of view.
    scene.camera.auto = false;
    scene.camera.eye = [0.0, 2.5, 0.0];
    scene.camera.target = [0.0, 1.0, 12.0];
    scene.camera.fov_y_deg = 50.0;
    let (w, h) = (320, 180);
    let ctx = common::context();
    {
        let ik = horde::crowd::foot_ik::IkSettings { range_m: 30.0, max_instances: 100_000, ..Default::default() };
        let [(mut all, mut ra), (mut seen, mut rs)] = twin_runs(&ctx, &scene, ik, w, h);
        let (mut solved_all, mut solved_seen) = (0, 0);
        for frame in 0..4 {
            let dt = all.scene.time_step;
            all.set_view_size(w, h);
            seen.set_view_size(w, h);
            all.advance(dt);
            seen.advance(dt);
            let consts = all.frame_constants(w, h);
            solved_all += all.solve_ik().solved;
            all.submit(&mut ra, &consts).unwrap();
            let read = seen.prepare_read(&mut rs, &consts);
            let s = seen.solve_ik_among(Some(&read));
            solved_seen += s.solved;
            seen.complete(&read);
            seen.submit_completed(&mut rs, &consts).unwrap();
            ra.wait_all().unwrap();
            rs.wait_all().unwrap();
            assert!(ra.image() == rs.image(), "frame {frame}: the images differ");
            // Only instances the renderer tests got IK; every drawn one got the same as with
            // IK for all.
            for &a in &seen.ik_agents[0] {
                assert!(read[0].binary_search(&a).is_ok(), "frame {frame}: agent {a} got IK out of view");
            }
            let mut drawn: Vec<u32> = rs.read_visible().unwrap().iter().map(|v| v.instance).collect();
            drawn.extend(rs.read_impostors().unwrap());
            for i in drawn {
                let i = i as usize;
                assert!(
                    bytemuck::bytes_of(&all.ik_of(0, i)) == bytemuck::bytes_of(&seen.ik_of(0, i)),
                    "frame {frame}: drawn agent {i}'s IK differs"
                );
            }
        }
        eprintln!("IK solved over 4 frames: {solved_all} for all in range, {solved_seen} in view");
        assert!(solved_seen > 0, "nothing in view got IK: the test proves nothing");
        assert!(solved_seen < solved_all, "no agent in range was out of view: the test proves nothing");
    }
    common::finish(ctx);
}

/// A terrain mesh larger than the device binds is a one-line `Limit` error naming the terrain
/// and its key, before anything is drawn (and the memory estimate counts the terrain).
#[test]
fn a_terrain_over_the_storage_buffer_limit_is_refused() {
    let mut scene = horde::crowd::default_scene();
    set_total_instances(&mut scene, 10);
    // 601 x 601 vertices of 24 bytes: 8.7 MB, over an 8 MiB limit.
    scene.terrain.resolution = 600;
    let run = SceneRun::new(scene).unwrap();
    let ctx = common::context_with_storage_range(Some(8 << 20));
    {
        let mut r = Renderer::with_characters(&ctx, &run.characters(), 64, 36, CullOptions::default()).unwrap();
        let mesh = run.terrain.mesh();
        let e = r.set_terrain(&mesh.positions, &mesh.normals, &mesh.indices).unwrap_err().to_string();
        assert!(e.contains("terrain") && e.contains("terrain.resolution"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(horde::passes::terrain::terrain_bytes(600) > 8 << 20);
    }
    common::finish(ctx);
}
