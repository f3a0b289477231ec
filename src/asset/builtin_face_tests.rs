//! Tests of the built-in face: the units exist, move only the face, by stated amounts; the
//! lids close onto the lower lids, the jaw opens the mouth, the rest shape has the lips
//! closed and the eyes open; left and right units are mirror images.

use super::*;
use crate::asset::Model;

fn model() -> Model {
    crate::asset::builtin::build("humanoid").expect("built-in exists")
}

/// The primitive's index of the mask's first vertex (the mask is emitted last, contiguous).
fn face_base(m: &Model) -> usize {
    let r = super::super::face_rect();
    let p = &m.primitives[0];
    p.uvs.iter().position(|t| t.x >= r[0] && t.x <= r[2] && t.y >= r[1] && t.y <= r[3]).expect("face uvs")
}

fn target<'a>(m: &'a Model, name: &str) -> &'a MorphTarget {
    m.primitives[0].morphs.iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no target {name}"))
}

/// Dense delta of a target over the mask (mask-local index).
fn dense(t: &MorphTarget, base: usize, n: usize) -> Vec<Vec3> {
    let mut d = vec![Vec3::ZERO; n];
    for (&v, &p) in t.vertices.iter().zip(&t.positions) {
        let i = v as usize - base;
        if i < n {
            d[i] = p;
        }
    }
    d
}

/// Mirror partner of every mask vertex (x -> -x: same row, mirrored column, same copy).
fn mirror_ids(mask: &Mask) -> Vec<usize> {
    let nc = mask.layout.a.len();
    let mut m = vec![usize::MAX; mask.verts.len()];
    for (i, slot) in m.iter_mut().enumerate().take(mask.layout.ys.len() * nc) {
        let (j, k) = (i / nc, i % nc);
        *slot = j * nc + (nc - 1 - k);
    }
    for (&(j, k), &v) in &mask.lower {
        m[v as usize] = mask.lower[&(j, nc - 1 - k)] as usize;
    }
    m
}

fn flip(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

#[test]
fn every_unit_exists_is_sparse_and_moves_only_the_face_by_bounded_amounts() {
    let m = model();
    let p = &m.primitives[0];
    let base = face_base(&m);
    let n = Mask::new().verts.len();
    let names: Vec<&str> = p.morphs.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, UNITS);
    assert_eq!(p.morph_weights, vec![0.0; UNITS.len()]);
    // Every unit moves at least 1.5 mm somewhere (the smallest, upper_lid_raiser, lifts the
    // lid 2.2 mm) and none more than 25 mm (jaw_drop turns the chin about 2 cm).
    for t in &p.morphs {
        assert!(!t.vertices.is_empty(), "{}", t.name);
        assert!(t.vertices.windows(2).all(|w| w[0] < w[1]), "{}: vertices ascending", t.name);
        assert_eq!(t.positions.len(), t.vertices.len());
        assert_eq!(t.normals.len(), t.vertices.len());
        assert!(t.tangents.is_empty());
        let max = t.positions.iter().map(|d| d.length()).fold(0.0f32, f32::max);
        assert!((0.0015..0.025).contains(&max), "{}: max displacement {max} m", t.name);
        assert!(t.positions.iter().chain(&t.normals).all(|d| d.is_finite()), "{}", t.name);
        // Sparse: only face vertices, and far fewer than the mask.
        assert!(t.vertices.len() < n * 6 / 10, "{}: {} of {n} mask vertices", t.name, t.vertices.len());
        for &v in &t.vertices {
            let v = v as usize;
            let q = p.positions[v];
            assert!((base..base + n).contains(&v) || p.file_vertex.get(v).is_some_and(|&o| o as usize >= base));
            assert!(q.x.abs() < 0.066 && (Y_MIN..=Y_MAX).contains(&q.y) && q.z > 0.05, "{}: vertex {v} at {q}", t.name);
            assert!(p.joints[v][0] == 5 && p.weights[v][0] == 1.0, "face vertices follow the head joint");
        }
        // One-sided units stay on their side.
        let side = if t.name.ends_with("_left") {
            1.0
        } else if t.name.ends_with("_right") {
            -1.0
        } else {
            0.0
        };
        if side != 0.0 {
            assert!(t.vertices.iter().all(|&v| p.positions[v as usize].x * side > 0.0), "{}", t.name);
        }
    }
}

#[test]
fn rest_shape_has_lips_closed_and_eyes_open() {
    let mask = Mask::new();
    let rest = mask.rest();
    let l = &mask.layout;
    let nc = l.a.len();
    let (m0, m1) = l.mouth_cols;
    assert!(m1 - m0 >= 10, "mouth spans {} columns", m1 - m0);
    for k in m0 + 1..m1 {
        let (up, low) = (l.mouth_row * nc + k, mask.lower[&(l.mouth_row, k)] as usize);
        assert_eq!(rest[up], rest[low], "lips meet at column {k}");
    }
    let (e0, e1) = l.eye_cols;
    assert!(e1 - e0 >= 6, "eye spans {} columns", e1 - e0);
    let mid = (e0 + e1) / 2;
    let gap = rest[l.eye_row * nc + mid].y - rest[mask.lower[&(l.eye_row, mid)] as usize].y;
    assert!(gap > 0.006, "eye open by {gap} m");
}

#[test]
fn blink_closes_each_upper_lid_onto_the_lower_lid_over_the_eye() {
    let m = model();
    let base = face_base(&m);
    let mask = Mask::new();
    let rest = mask.rest();
    let l = &mask.layout;
    let nc = l.a.len();
    let (e0, e1) = l.eye_cols;
    for (name, cols) in
        [("blink_left", (e0 + 1..e1).collect::<Vec<_>>()), ("blink_right", (nc - e1..nc - 1 - e0).collect())]
    {
        let d = dense(target(&m, name), base, rest.len());
        for k in cols {
            let (up, low) = (l.eye_row * nc + k, mask.lower[&(l.eye_row, k)] as usize);
            let closed = rest[up] + d[up];
            // 0.05 mm: the closed lid edge is the lower lid's own rest point up to rounding.
            assert!(
                closed.distance(rest[low]) < 5e-5,
                "{name} column {k}: lid edge {closed} vs lower lid {}",
                rest[low]
            );
            assert!(d[low] == Vec3::ZERO, "{name}: lower lid stays");
        }
        // No lid vertex ends inside the eyeball (its lid shell is 1.2 mm outside it; 0.5 mm
        // allows for the triangles' chords).
        for s in 0..2 {
            let c = eye_centre(s);
            for (i, r) in rest.iter().enumerate() {
                let q = *r + d[i];
                assert!(q.distance(c) > EYE_R + 0.0005, "{name}: vertex {i} at {q} inside eye {s}");
            }
        }
    }
}

#[test]
fn jaw_drop_and_lips_part_open_the_mouth() {
    let m = model();
    let base = face_base(&m);
    let mask = Mask::new();
    let rest = mask.rest();
    let l = &mask.layout;
    let nc = l.a.len();
    let mid = nc / 2;
    let (up, low) = (l.mouth_row * nc + mid, mask.lower[&(l.mouth_row, mid)] as usize);
    for (name, min) in [("jaw_drop", 0.012), ("lips_part", 0.005), ("lip_funneler", 0.005)] {
        let d = dense(target(&m, name), base, rest.len());
        let gap = (rest[up] + d[up]).y - (rest[low] + d[low]).y;
        assert!(gap > min, "{name}: mouth open {gap} m at the middle");
    }
    // Units that do not open the mouth keep the lips together along the whole line.
    for name in ["lip_pucker", "lip_stretcher", "lip_corner_puller_left", "lip_corner_depressor", "cheek_raiser"] {
        let d = dense(target(&m, name), base, rest.len());
        let (m0, m1) = l.mouth_cols;
        for k in m0 + 1..m1 {
            let (u, w) = (l.mouth_row * nc + k, mask.lower[&(l.mouth_row, k)] as usize);
            assert!((rest[u] + d[u]).distance(rest[w] + d[w]) < 1e-6, "{name}: lips apart at column {k}");
        }
    }
}

#[test]
fn left_and_right_units_are_mirror_images_and_the_rest_symmetric() {
    let m = model();
    let base = face_base(&m);
    let mask = Mask::new();
    let n = mask.verts.len();
    let mir = mirror_ids(&mask);
    let rest = mask.rest();
    for i in 0..n {
        assert!(rest[mir[i]].abs_diff_eq(flip(rest[i]), 1e-6), "rest vertex {i}");
    }
    let pairs = [("blink_left", "blink_right"), ("lip_corner_puller_left", "lip_corner_puller_right")];
    let mut checks: Vec<(&str, &str)> = pairs.to_vec();
    checks.extend(UNITS.iter().filter(|u| !u.ends_with("_left") && !u.ends_with("_right")).map(|u| (*u, *u)));
    let normal = |t: &MorphTarget| {
        let mut d = vec![Vec3::ZERO; n];
        for (&v, &x) in t.vertices.iter().zip(&t.normals) {
            if (v as usize - base) < n {
                d[v as usize - base] = x;
            }
        }
        d
    };
    for (a, b) in checks {
        let (ta, tb) = (target(&m, a), target(&m, b));
        assert_eq!(ta.vertices.len(), tb.vertices.len(), "{a} / {b}");
        let (da, db) = (dense(ta, base, n), dense(tb, base, n));
        let (na, nb) = (normal(ta), normal(tb));
        for i in 0..n {
            // 1 µm and 1e-4 on normals: the two sides are computed separately in f32.
            assert!(db[mir[i]].abs_diff_eq(flip(da[i]), 1e-6), "{a}/{b} vertex {i}: {} vs {}", da[i], db[mir[i]]);
            assert!(nb[mir[i]].abs_diff_eq(flip(na[i]), 1e-4), "{a}/{b} normal {i}");
        }
    }
}

#[test]
fn mask_stays_in_front_of_the_head_at_rest_and_at_every_unit() {
    // The head's polygon lies inside its dented smooth surface; the mask must keep at least
    // 0.5 mm in front of that at rest and at weight 1 of every unit, or the head would show
    // through the skin.
    let m = model();
    let base = face_base(&m);
    let mask = Mask::new();
    let rest = mask.rest();
    let mut worst = f32::MAX;
    for t in std::iter::once(None).chain(m.primitives[0].morphs.iter().map(Some)) {
        let d = t.map_or(vec![Vec3::ZERO; rest.len()], |t| dense(t, base, rest.len()));
        for (i, r) in rest.iter().enumerate() {
            let q = *r + d[i];
            let head = recess(Vec3::new(q.x, q.y, head_z(q.x, q.y)));
            let gap = q.z - head.z;
            worst = worst.min(gap);
            assert!(gap > -1e-4, "{}: vertex {i} at {q} behind the head by {}", t.map_or("rest", |t| &t.name), -gap);
        }
    }
    eprintln!("closest approach of mask to dented head surface: {worst} m");
}

#[test]
fn normal_deltas_match_recomputed_normals() {
    let m = model();
    let p = &m.primitives[0];
    let base = face_base(&m);
    let mask = Mask::new();
    let t = target(&m, "jaw_drop");
    let pos = mask.positions(|v| mask.layout.rest(v) + units::offset(Unit::JawDrop, v, &mask.layout));
    let nrm = mask.normals(&pos);
    for ((&v, _), dn) in t.vertices.iter().zip(&t.positions).zip(&t.normals) {
        let i = v as usize - base;
        if i < nrm.len() {
            assert!((p.normals[v as usize] + *dn).abs_diff_eq(nrm[i], 1e-5));
            assert!(((p.normals[v as usize] + *dn).length() - 1.0).abs() < 1e-4);
        }
    }
}
