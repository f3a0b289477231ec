//! Tests of `asset::builtin`: skeleton, mesh, atlas, seamless loops, feet that do not slide.

use super::*;
use crate::anim::{local_to_model, model_to_palette, sample_clip, skin_primitive, SkinnedVertices};
use std::collections::HashMap;

fn model() -> Model {
    build("humanoid").expect("built-in exists")
}

#[test]
fn skeleton_names_order_and_bind() {
    let m = model();
    let sk = &m.skeleton;
    assert!((20..=30).contains(&sk.nodes.len()));
    for name in ["hips", "spine", "chest", "neck", "head"] {
        assert!(sk.find(name).is_some(), "{name}");
    }
    for part in ["shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe"] {
        for side in ["L", "R"] {
            assert!(sk.find(&format!("{part}.{side}")).is_some(), "{part}.{side}");
        }
    }
    for (i, n) in sk.nodes.iter().enumerate() {
        assert_eq!(n.source_node, i);
        assert!(n.parent.is_none_or(|p| (p as usize) < i));
    }
    assert_eq!(sk.skins.len(), 1);
    assert_eq!(sk.skins[0].joints.len(), sk.nodes.len());
    assert_eq!(sk.palette.len(), sk.nodes.len());
    let rest: Vec<Transform> = sk.nodes.iter().map(|n| n.rest).collect();
    let mut g = vec![Mat4::IDENTITY; rest.len()];
    local_to_model(sk, &rest, &mut g);
    for (gm, ib) in g.iter().zip(&sk.skins[0].inverse_bind) {
        assert!((*gm * *ib).abs_diff_eq(Mat4::IDENTITY, 1e-6));
    }
}

#[test]
fn mesh_counts_weights_normals_uvs() {
    let m = model();
    assert_eq!(m.primitives.len(), 1);
    let p = &m.primitives[0];
    assert!(p.skinned);
    let tris = m.triangle_count();
    assert!((2000..=12000).contains(&tris), "{tris} triangles (with the face)");
    let n = p.positions.len();
    for v in [p.normals.len(), p.uvs.len(), p.joints.len(), p.weights.len(), p.tangents.len()] {
        assert_eq!(v, n);
    }
    for i in 0..n {
        let w = p.weights[i];
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(w.iter().all(|&x| x >= 0.0));
        assert!(p.joints[i].iter().all(|&j| (j as usize) < m.skeleton.palette.len()));
        assert!((p.normals[i].length() - 1.0).abs() < 1e-4);
        let uv = p.uvs[i];
        assert!((0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y));
    }
    assert!(p.indices.iter().all(|&i| (i as usize) < n));
    let (lo, hi) = m.bind_bounds();
    assert!(lo.y.abs() < 0.01, "feet on the ground: {lo}");
    assert!((1.7..1.9).contains(&hi.y), "height {hi}");
}

/// Vertex ids welded by position (seams and poles are duplicated for UVs).
fn weld(p: &Primitive) -> Vec<usize> {
    let mut map = HashMap::new();
    p.positions
        .iter()
        .map(|v| {
            let k = (v * 1e5).round().as_ivec3().to_array();
            let next = map.len();
            *map.entry(k).or_insert(next)
        })
        .collect()
}

/// Whether a triangle belongs to the face mask (an open sheet over the head, its own tests
/// in `builtin_face_tests`).
fn on_face(p: &Primitive, t: &[u32]) -> bool {
    let r = face_rect();
    let c = t.iter().map(|&i| p.uvs[i as usize]).sum::<Vec2>() / 3.0;
    c.x >= r[0] && c.x <= r[2] && c.y >= r[1] && c.y <= r[3]
}

#[test]
fn pieces_closed_and_outward() {
    let p = &model().primitives[0];
    let w = weld(p);
    let mut edges: HashMap<(usize, usize), i32> = HashMap::new();
    let body: Vec<&[u32]> = p.indices.chunks(3).filter(|t| !on_face(p, t)).collect();
    assert!(body.len() < p.indices.len() / 3, "the face is there");
    for t in body.iter().copied() {
        for k in 0..3 {
            let (a, b) = (w[t[k] as usize], w[t[(k + 1) % 3] as usize]);
            assert_ne!(a, b, "degenerate triangle");
            // Each directed edge once and its reverse once: closed and consistently wound.
            *edges.entry((a, b)).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &edges {
        assert_eq!(c, 1, "edge {a}-{b} used {c} times in one direction");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} not shared");
    }
    // Signed volume of each connected piece (union-find over welded vertices).
    let mut up: Vec<usize> = (0..w.len()).collect();
    fn root(up: &mut [usize], mut x: usize) -> usize {
        while up[x] != x {
            up[x] = up[up[x]];
            x = up[x];
        }
        x
    }
    for t in body.iter().copied() {
        for k in 1..3 {
            let (a, b) = (root(&mut up, w[t[0] as usize]), root(&mut up, w[t[k] as usize]));
            up[a] = b;
        }
    }
    let mut vol: HashMap<usize, f64> = HashMap::new();
    for t in body.iter().copied() {
        let [a, b, c] = [t[0], t[1], t[2]].map(|k| p.positions[k as usize].as_dvec3());
        *vol.entry(root(&mut up, w[t[0] as usize])).or_default() += a.dot(b.cross(c)) / 6.0;
    }
    for v in vol.values() {
        // The smallest pieces are the eyeballs, 7.2e-6 m³ each (radius 12 mm).
        assert!(*v > 5e-6, "piece volume {v}");
    }
    let pieces = vol.len();
    assert_eq!(pieces, 13, "11 body pieces and two eyeballs");
}

#[test]
fn atlas_rectangles_do_not_overlap() {
    let ps: Vec<[f32; 4]> = pieces().iter().map(|p| p.rect).chain([face_rect()]).collect();
    for (i, &ra) in ps.iter().enumerate() {
        for &rb in &ps[i + 1..] {
            let apart = ra[2] <= rb[0] || rb[2] <= ra[0] || ra[3] <= rb[1] || rb[3] <= ra[1];
            assert!(apart, "{ra:?} overlaps {rb:?}");
        }
    }
    let t = texture();
    assert_eq!((t.width, t.height, t.rgba.len()), (256, 256, 256 * 256 * 4));
}

#[test]
fn clips_loop_seamlessly() {
    let m = model();
    let sk = &m.skeleton;
    let want = [("idle", 2.0, 3.0), ("walk", 1.0, 1.1), ("run", 0.6, 0.8)];
    for (name, lo, hi) in want {
        let c = &m.clips[m.find_clip(name).expect(name)];
        assert!((lo..=hi).contains(&c.duration), "{name} {}", c.duration);
        let n = sk.nodes.len();
        let (mut l0, mut l1) = (vec![Transform::IDENTITY; n], vec![Transform::IDENTITY; n]);
        let (mut g0, mut g1) = (vec![Mat4::IDENTITY; n], vec![Mat4::IDENTITY; n]);
        sample_clip(sk, c, 0.0, &mut l0);
        sample_clip(sk, c, c.duration, &mut l1);
        local_to_model(sk, &l0, &mut g0);
        local_to_model(sk, &l1, &mut g1);
        for (a, b) in g0.iter().zip(&g1) {
            assert!(a.abs_diff_eq(*b, 1e-5), "{name}");
        }
        for ch in &c.channels {
            assert!((15..=31).contains(&ch.times.len()));
            assert_eq!(ch.values.first(), ch.values.last());
            if ch.path == ChannelPath::Rotation {
                for w in ch.values.windows(2) {
                    assert!((w[0].length() - 1.0).abs() < 1e-5);
                    assert!(w[0].dot(w[1]) > 0.0, "{name}: quaternion sign flip");
                }
            }
        }
    }
}

/// Skinned (model-space) positions of the primitive at time `t` of clip `clip`.
fn skinned(m: &Model, clip: usize, t: f32) -> Vec<Vec3> {
    let sk = &m.skeleton;
    let n = sk.nodes.len();
    let mut l = vec![Transform::IDENTITY; n];
    let mut g = vec![Mat4::IDENTITY; n];
    let mut pal = vec![Mat4::IDENTITY; sk.palette.len()];
    sample_clip(sk, &m.clips[clip], t, &mut l);
    local_to_model(sk, &l, &mut g);
    model_to_palette(sk, &g, Mat4::IDENTITY, &mut pal);
    let mut out = SkinnedVertices::default();
    skin_primitive(&m.primitives[0], &pal, &mut out);
    out.positions
}

/// Index of the lowest vertex of each foot (vertices whose main joint is foot or toe).
fn lowest(m: &Model, pos: &[Vec3]) -> [usize; 2] {
    let p = &m.primitives[0];
    let mut low = [usize::MAX; 2];
    for (i, v) in pos.iter().enumerate() {
        for s in 0..2 {
            let j = p.joints[i][0] as usize;
            let on_foot = j == leg(s, 2) || j == leg(s, 3);
            if on_foot && (low[s] == usize::MAX || v.y < pos[low[s]].y) {
                low[s] = i;
            }
        }
    }
    low
}

#[test]
fn feet_touch_ground_and_do_not_slide() {
    let m = model();
    for (name, speed) in [("idle", 0.0), ("walk", WALK_SPEED_MPS), ("run", RUN_SPEED_MPS)] {
        let c = m.find_clip(name).unwrap();
        let steps = 100;
        let dt = m.clips[c].duration / steps as f32;
        let mut prev = skinned(&m, c, 0.0);
        let mut worst: f32 = 0.0;
        for k in 1..=steps {
            let pos = skinned(&m, c, dt * k as f32);
            let low = lowest(&m, &pos).map(|i| pos[i].y);
            let y = low[0].min(low[1]);
            assert!(y > -0.03, "{name} step {k}: foot sinks to {y}");
            if name != "run" {
                assert!(y < 0.03, "{name} step {k}: both feet in the air ({y})");
            }
            // A vertex on the ground moves back at the body's speed (fixed in the world).
            for i in lowest(&m, &prev) {
                if prev[i].y < 0.002 && pos[i].y < 0.002 {
                    let v = (pos[i].z - prev[i].z) / dt;
                    worst = worst.max((v + speed).abs());
                }
            }
            prev = pos;
        }
        // Rolling over heel and ball moves the lowest vertex a little around the pivot.
        assert!(worst < 0.15 * speed.max(1.0), "{name}: ground contact slides at {worst} m/s");
    }
}

#[test]
fn deterministic() {
    let (a, b) = (model(), model());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert!(build("nope").is_none());
}
