#![allow(clippy::approx_constant)] // hand-worked values (1/sqrt 2 and the like) are written out as numbers on purpose
//! The CPU oracle (`horde::anim`) pinned to answers worked out by hand.
//!
//! Every GPU pass is tested against the oracle, so the oracle itself is tested here against
//! numbers that do not come from the code: each expected value has its formula and its
//! arithmetic written next to it. Shape follows ozz-animation's tests: invalid inputs first,
//! then behaviour on tiny skeletons (drawn as trees), then degenerate cases by name.
//!
//! Tolerances:
//!   EXACT = 1e-6: results of exact arithmetic (sums and products of short binary fractions,
//!                 values copied unchanged from a key).
//!   TRIG  = 1e-5: results through sin/cos/acos/sqrt/normalise, or hand arithmetic rounded
//!                 to 7-8 significant digits, or f32 key times whose `u` is only close to the
//!                 intended fraction.
//!
//! Conventions: glam matrices are column-major with column vectors, so `Mat4::from_cols`
//! takes (x_axis, y_axis, z_axis, w_axis), w_axis being the translation. A rotation of `a`
//! about unit axis n is the quaternion (n sin(a/2), cos(a/2)), written (x, y, z, w).
//! Rz(a) below is such a rotation about +Z: it maps +X to (cos a, sin a, 0).

use glam::{Mat4, Quat, Vec3, Vec4};
use horde::anim::fk::{local_to_model, model_to_palette};
use horde::anim::quat::{nlerp_short, slerp_long, slerp_short};
use horde::anim::sample::{find_key, sample_channel, sample_clip, wrap_time};
use horde::anim::skin::{blend_matrix, skin_primitive, SkinnedVertices};
use horde::asset::{
    Channel, ChannelPath, Clip, Interpolation, Model, PaletteEntry, Primitive, SkelNode, Skeleton, Skin, Transform,
};

const EXACT: f32 = 1e-6;
const TRIG: f32 = 1e-5;

// sin and cos of the angles used below, to 8-9 digits (from tables / a calculator, not code):
const S45: f32 = 0.707_106_78; // sin 45° = cos 45° = 1/√2
const S22_5: f32 = 0.382_683_43; // sin 22.5°  = cos 67.5°
const C22_5: f32 = 0.923_879_5; // cos 22.5°  = sin 67.5°
const S11_25: f32 = 0.195_090_32; // sin 11.25° = cos 78.75°
const C11_25: f32 = 0.980_785_28; // cos 11.25° = sin 78.75°
const S33_75: f32 = 0.555_570_23; // sin 33.75°
const C33_75: f32 = 0.831_469_6; // cos 33.75°

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

#[track_caller]
fn close(what: &str, got: f32, want: f32, tol: f32) {
    assert!((got - want).abs() <= tol, "{what}: got {got}, want {want} (tolerance {tol})");
}

#[track_caller]
fn close3(what: &str, got: Vec3, want: Vec3, tol: f32) {
    assert!(got.abs_diff_eq(want, tol), "{what}: got {got}, want {want} (tolerance {tol})");
}

#[track_caller]
fn close4(what: &str, got: Vec4, want: Vec4, tol: f32) {
    assert!(got.abs_diff_eq(want, tol), "{what}: got {got}, want {want} (tolerance {tol})");
}

#[track_caller]
fn closeq(what: &str, got: Quat, want: [f32; 4], tol: f32) {
    close4(what, Vec4::from(got), Vec4::from_array(want), tol);
}

/// Same rotation: q and -q are equal as rotations, so compare |dot| with 1.
#[track_caller]
fn same_rotation(what: &str, got: Quat, want: Quat, tol: f32) {
    let d = Vec4::from(got).dot(Vec4::from(want)).abs();
    assert!((d - 1.0).abs() <= tol, "{what}: {got} and {want} are not the same rotation (|dot| = {d})");
}

#[track_caller]
fn close_mat(what: &str, got: Mat4, want: Mat4, tol: f32) {
    assert!(got.abs_diff_eq(want, tol), "{what}:\n got  {got}\n want {want} (tolerance {tol})");
}

fn v4(x: f32, y: f32, z: f32) -> Vec4 {
    Vec4::new(x, y, z, 0.0)
}

fn q4(q: [f32; 4]) -> Vec4 {
    Vec4::from_array(q)
}

/// Rotation of `deg` degrees about +Z (glam builds it; expected values are never built so).
fn rz(deg: f32) -> Quat {
    Quat::from_rotation_z(deg.to_radians())
}

fn trs(t: Vec3, r: Quat, s: Vec3) -> Transform {
    Transform { translation: t, rotation: r, scale: s }
}

fn at(t: Vec3) -> Transform {
    trs(t, Quat::IDENTITY, Vec3::ONE)
}

fn node(name: &str, parent: Option<u32>, rest: Transform) -> SkelNode {
    SkelNode { name: name.into(), source_node: 0, parent, rest }
}

fn skeleton(nodes: Vec<SkelNode>) -> Skeleton {
    Skeleton { nodes, skins: vec![], palette: vec![] }
}

fn channel(path: ChannelPath, interpolation: Interpolation, times: &[f32], values: &[Vec4]) -> Channel {
    Channel { node: 0, path, interpolation, times: times.to_vec(), values: values.to_vec() }
}

fn rest_locals(skel: &Skeleton) -> Vec<Transform> {
    skel.nodes.iter().map(|n| n.rest).collect()
}

fn model_of(skel: &Skeleton, local: &[Transform]) -> Vec<Mat4> {
    let mut out = vec![Mat4::ZERO; skel.nodes.len()];
    local_to_model(skel, local, &mut out);
    out
}

fn palette_of(skel: &Skeleton, model: &[Mat4], world: Mat4) -> Vec<Mat4> {
    let mut out = vec![Mat4::ZERO; skel.palette.len()];
    model_to_palette(skel, model, world, &mut out);
    out
}

/// Rotation angle of a unit quaternion in degrees, in [0, 360): 2 acos(w).
fn angle_deg(q: Quat) -> f32 {
    2.0 * q.w.clamp(-1.0, 1.0).acos().to_degrees()
}

// ---------------------------------------------------------------------------------------------
// wrap_time
// ---------------------------------------------------------------------------------------------

#[test]
fn wrap_time_rejects_nan_infinite_and_negative_times() {
    assert_eq!(wrap_time(f64::NAN, 2.0), None);
    assert_eq!(wrap_time(f64::INFINITY, 2.0), None);
    assert_eq!(wrap_time(f64::NEG_INFINITY, 2.0), None);
    assert_eq!(wrap_time(-0.5, 2.0), None);
    assert_eq!(wrap_time(-1e-12, 2.0), None);
}

#[test]
fn wrap_time_zero_is_zero() {
    assert_eq!(wrap_time(0.0, 2.0), Some(0.0));
}

#[test]
fn wrap_time_inside_the_clip_is_unchanged() {
    // 0.75 < 2: no wrap. 0.75 is exact in binary.
    assert_eq!(wrap_time(0.75, 2.0), Some(0.75));
}

#[test]
fn wrap_time_at_duration_is_duration_so_the_end_samples_the_last_keys() {
    // t == d must not wrap to 0: the last frame of a clip shows the last keys.
    assert_eq!(wrap_time(2.0, 2.0), Some(2.0));
    // Also for a duration that is not a short binary fraction (the f32 nearest 5/3).
    let d = 1.666_666_6_f32;
    assert_eq!(wrap_time(d as f64, d), Some(d));
}

#[test]
fn wrap_time_past_the_end_wraps_modulo_duration() {
    // t = 2.5 d with d = 2: 5.0 mod 2.0 = 1.0 = 0.5 d (all exact in binary).
    assert_eq!(wrap_time(5.0, 2.0), Some(1.0));
    // d = 0.25, t = 2.5 d = 0.625: 0.625 - 2 * 0.25 = 0.125 = 0.5 d.
    assert_eq!(wrap_time(0.625, 0.25), Some(0.125));
    // Long run times stay exact (computed in f64): 1e6 + 0.5 seconds into a 2 s clip is
    // 1e6 = 500000 * 2 whole loops plus 0.5.
    assert_eq!(wrap_time(1_000_000.5, 2.0), Some(0.5));
}

#[test]
fn wrap_time_zero_duration_is_zero() {
    // A clip of one key at t = 0 (or no keys): every time samples t = 0.
    assert_eq!(wrap_time(0.0, 0.0), Some(0.0));
    assert_eq!(wrap_time(3.7, 0.0), Some(0.0));
    assert_eq!(wrap_time(1e9, 0.0), Some(0.0));
}

// ---------------------------------------------------------------------------------------------
// find_key
// ---------------------------------------------------------------------------------------------

// Keys at 0, 1, 3, 6 (intervals of 1, 2 and 3 seconds).
const TIMES: [f32; 4] = [0.0, 1.0, 3.0, 6.0];

#[test]
fn find_key_empty_times_is_key_zero() {
    // Not a valid channel (validate() refuses it), but find_key must not index out of range.
    assert_eq!(find_key(&[], 1.0), (0, 0.0));
}

#[test]
fn find_key_before_first_key_clamps_to_key_zero() {
    assert_eq!(find_key(&TIMES, -1.0), (0, 0.0));
    assert_eq!(find_key(&[0.5, 1.0], 0.25), (0, 0.0));
}

#[test]
fn find_key_exactly_on_each_key() {
    // On key k: interval k, u = 0; on the last key: (last, 0).
    assert_eq!(find_key(&TIMES, 0.0), (0, 0.0));
    assert_eq!(find_key(&TIMES, 1.0), (1, 0.0));
    assert_eq!(find_key(&TIMES, 3.0), (2, 0.0));
    assert_eq!(find_key(&TIMES, 6.0), (3, 0.0));
}

#[test]
fn find_key_between_keys_gives_normalised_u() {
    // u = (t - t_k) / (t_{k+1} - t_k)
    // t = 0.25: (0.25 - 0) / 1 = 0.25
    // t = 2.0:  (2 - 1) / 2   = 0.5
    // t = 4.5:  (4.5 - 3) / 3 = 0.5
    // t = 5.25: (5.25 - 3) / 3 = 0.75
    let (k, u) = find_key(&TIMES, 0.25);
    assert_eq!(k, 0);
    close("u at 0.25", u, 0.25, EXACT);
    let (k, u) = find_key(&TIMES, 2.0);
    assert_eq!(k, 1);
    close("u at 2", u, 0.5, EXACT);
    let (k, u) = find_key(&TIMES, 4.5);
    assert_eq!(k, 2);
    close("u at 4.5", u, 0.5, EXACT);
    let (k, u) = find_key(&TIMES, 5.25);
    assert_eq!(k, 2);
    close("u at 5.25", u, 0.75, EXACT);
}

#[test]
fn find_key_at_or_after_last_key_clamps_to_last() {
    assert_eq!(find_key(&TIMES, 6.0), (3, 0.0));
    assert_eq!(find_key(&TIMES, 100.0), (3, 0.0));
}

#[test]
fn find_key_many_keys_agrees_with_a_linear_scan() {
    // 100 keys at t_i = i * 0.5 (exact). For t = j * 0.5 + 0.125 the interval is j and
    // u = 0.125 / 0.5 = 0.25.
    let times: Vec<f32> = (0..100).map(|i| i as f32 * 0.5).collect();
    for j in 0..99 {
        let (k, u) = find_key(&times, j as f32 * 0.5 + 0.125);
        assert_eq!(k, j);
        close("u", u, 0.25, EXACT);
    }
}

#[test]
fn find_key_single_key() {
    assert_eq!(find_key(&[2.0], 1.0), (0, 0.0));
    assert_eq!(find_key(&[2.0], 2.0), (0, 0.0));
    assert_eq!(find_key(&[2.0], 3.0), (0, 0.0));
}

#[test]
fn find_key_repeated_key_time_has_no_zero_length_interval() {
    // Keys 0, 1, 1, 2 (the importer tolerates equal neighbours). At t = 1 the interval must be
    // [1, 2) (k = 2), never the empty [1, 1), whose u would be 0/0.
    let times = [0.0, 1.0, 1.0, 2.0];
    assert_eq!(find_key(&times, 1.0), (2, 0.0));
    let (k, u) = find_key(&times, 0.5);
    assert_eq!((k, u), (0, 0.5));
    let (k, u) = find_key(&times, 1.5);
    assert_eq!((k, u), (2, 0.5));
}

// ---------------------------------------------------------------------------------------------
// Quaternion interpolation
// ---------------------------------------------------------------------------------------------

#[test]
fn slerp_short_endpoints_are_exact() {
    // q0 = Rz(30°) = (0, 0, sin 15°, cos 15°), q1 = Rz(100°) = (0, 0, sin 50°, cos 50°).
    // sin 15° = 0.25881905, cos 15° = 0.96592583, sin 50° = 0.76604444, cos 50° = 0.64278761.
    // Slerp weights at t = 0: sin(Ω)/sin(Ω) = 1 and sin(0) = 0, so the result is q0; at t = 1
    // it is q1.
    let (q0, q1) = (rz(30.0), rz(100.0));
    closeq("t=0", slerp_short(q0, q1, 0.0), [0.0, 0.0, 0.258_819_05, 0.965_925_8], EXACT);
    closeq("t=1", slerp_short(q0, q1, 1.0), [0.0, 0.0, 0.766_044_44, 0.642_787_61], EXACT);
}

#[test]
fn slerp_short_endpoint_of_a_negated_target_is_the_same_rotation() {
    // dot(q0, -q1) < 0, so slerp_short goes to q1 instead: at t = 1 it returns +q1, which is
    // the same rotation as -q1.
    let (q0, q1) = (rz(30.0), rz(100.0));
    closeq("t=1", slerp_short(q0, -q1, 1.0), [0.0, 0.0, 0.766_044_44, 0.642_787_61], EXACT);
}

#[test]
fn slerp_short_90_to_180_about_z_halfway_is_135_about_z() {
    // q0 = Rz(90°)  = (0, 0, sin 45°, cos 45°) = (0, 0, 0.70710678, 0.70710678)
    // q1 = Rz(180°) = (0, 0, 1, 0)
    // cos Ω = q0·q1 = 0.70710678, Ω = 45°. At t = 1/2 both weights are
    //   sin(22.5°) / sin(45°) = 0.38268343 / 0.70710678 = 0.54119610
    // z = (0.70710678 + 1) * 0.54119610 = 0.92387953 = sin 67.5°
    // w = (0.70710678 + 0) * 0.54119610 = 0.38268343 = cos 67.5°
    // i.e. Rz(135°).
    let q0 = Quat::from_xyzw(0.0, 0.0, S45, S45);
    let q1 = Quat::from_xyzw(0.0, 0.0, 1.0, 0.0);
    let m = slerp_short(q0, q1, 0.5);
    closeq("Rz(135°)", m, [0.0, 0.0, C22_5, S22_5], TRIG);
    // Applied to +X: (cos 135°, sin 135°, 0) = (-0.70710678, 0.70710678, 0).
    close3("x axis", m * Vec3::X, Vec3::new(-S45, S45, 0.0), TRIG);
}

#[test]
fn slerp_short_quarter_of_90_about_z_is_22_5() {
    // Identity to Rz(90°) at t = 1/4: the rotation angle grows linearly, 90° / 4 = 22.5°:
    // (0, 0, sin 11.25°, cos 11.25°) = (0, 0, 0.19509032, 0.98078528).
    let m = slerp_short(Quat::IDENTITY, rz(90.0), 0.25);
    closeq("Rz(22.5°)", m, [0.0, 0.0, S11_25, C11_25], TRIG);
}

#[test]
fn slerp_short_q_and_minus_q_give_the_same_rotation_at_all_t() {
    // -q1 is the same rotation as q1, so interpolating q0 -> -q1 on the shorter arc must be
    // the same rotation as q0 -> q1 at every t (and likewise -q0 -> q1). Since slerp_short
    // negates the target when the dot is negative, q0 -> -q1 is in fact the identical
    // quaternion; -q0 -> q1 is its negation.
    let q0 = Quat::from_rotation_z(0.5);
    let q1 = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 2.0) / 3.0, 1.9);
    for i in 0..=10 {
        let t = i as f32 / 10.0;
        let a = slerp_short(q0, q1, t);
        let b = slerp_short(q0, -q1, t);
        let c = slerp_short(-q0, q1, t);
        same_rotation("q0 -> -q1", b, a, TRIG);
        same_rotation("-q0 -> q1", c, a, TRIG);
        // Same rotation: same image of a test vector.
        let v = Vec3::new(0.3, -1.0, 2.0);
        close3("q0 -> -q1 rotates alike", b * v, a * v, TRIG);
        close3("-q0 -> q1 rotates alike", c * v, a * v, TRIG);
    }
}

#[test]
fn slerp_short_takes_the_shorter_arc_for_a_negative_dot() {
    // q0 = identity, q1 = -Rz(90°) = (0, 0, -0.70710678, -0.70710678); dot = -0.707 < 0.
    // The shorter arc is the 90° one, so halfway is Rz(45°) = (0, 0, sin 22.5°, cos 22.5°),
    // rotation angle 45°.
    let q1 = Quat::from_xyzw(0.0, 0.0, -S45, -S45);
    let m = slerp_short(Quat::IDENTITY, q1, 0.5);
    closeq("Rz(45°)", m, [0.0, 0.0, S22_5, C22_5], TRIG);
    close("angle", angle_deg(m), 45.0, 1e-3);
}

#[test]
fn slerp_long_goes_the_long_way_for_a_negative_dot() {
    // Same inputs as above: q0 = (0,0,0,1), q1 = (0,0,-0.70710678,-0.70710678).
    // Without the sign flip cos Ω = -0.70710678, Ω = 135°. At t = 1/2 both weights are
    //   sin(67.5°) / sin(135°) = 0.92387953 / 0.70710678 = 1.30656296
    // z = (0 - 0.70710678) * 1.30656296 = -0.92387953 = -sin 67.5°
    // w = (1 - 0.70710678) * 1.30656296 =  0.38268343 =  cos 67.5°
    // i.e. a rotation of 135° about -Z (Rz(-135°)), not the 45° of the shorter arc.
    let q1 = Quat::from_xyzw(0.0, 0.0, -S45, -S45);
    let m = slerp_long(Quat::IDENTITY, q1, 0.5);
    closeq("Rz(-135°)", m, [0.0, 0.0, -C22_5, S22_5], TRIG);
    close("angle", angle_deg(m), 135.0, 1e-3);
    // +X goes to (cos -135°, sin -135°, 0) = (-0.70710678, -0.70710678, 0); the short arc
    // sends it to (cos 45°, sin 45°, 0).
    close3("x long", m * Vec3::X, Vec3::new(-S45, -S45, 0.0), TRIG);
    let s = slerp_short(Quat::IDENTITY, q1, 0.5);
    close3("x short", s * Vec3::X, Vec3::new(S45, S45, 0.0), TRIG);
}

#[test]
fn slerp_long_equals_slerp_short_for_a_positive_dot() {
    // dot >= 0: no flip in either, so the two are the same formula. Rz(0) -> Rz(90) at 1/4
    // is Rz(22.5°) (see slerp_short_quarter_of_90_about_z_is_22_5).
    let m = slerp_long(Quat::IDENTITY, rz(90.0), 0.25);
    closeq("Rz(22.5°)", m, [0.0, 0.0, S11_25, C11_25], TRIG);
}

#[test]
fn slerp_long_endpoints_are_exact() {
    // t = 0: q0; t = 1: q1 itself (not -q1), even with a negative dot.
    let q1 = Quat::from_xyzw(0.0, 0.0, -S45, -S45);
    closeq("t=0", slerp_long(Quat::IDENTITY, q1, 0.0), [0.0, 0.0, 0.0, 1.0], EXACT);
    closeq("t=1", slerp_long(Quat::IDENTITY, q1, 1.0), [0.0, 0.0, -S45, -S45], EXACT);
}

#[test]
fn slerp_long_near_antipodal_goes_the_long_way_at_constant_speed() {
    // q0 = identity, q1 = -Rz(2°) = (0, 0, -sin 1°, -cos 1°) = (0, 0, -0.01745241, -0.99984770).
    // dot = -0.99984770, so the long arc is Ω = 180° - 1° = 179° on the 4-sphere (a rotation
    // of 358° about -Z). A quarter of the way along it the quaternion is 179°/4 = 44.75° from
    // q0, i.e. a rotation of 89.5° about -Z:
    //   (0, 0, -sin 44.75°, cos 44.75°) = (0, 0, -0.70401433, 0.71018534)
    // (Slerp: weights sin(134.25°)/sin(179°) = 0.71630256/0.01745241 = 41.0430 and
    //  sin(44.75°)/sin(179°) = 0.70401433/0.01745241 = 40.3389;
    //  z = 40.3389 * -0.01745241 = -0.70401, w = 41.0430 - 40.3389 * 0.99984770 = 0.71018.)
    let q1 = Quat::from_xyzw(0.0, 0.0, -0.017_452_41, -0.999_847_7);
    let m = slerp_long(Quat::IDENTITY, q1, 0.25);
    closeq("89.5° about -Z", m, [0.0, 0.0, -0.704_014_3, 0.710_185_34], 1e-4);
    close("angle", angle_deg(m), 89.5, 1e-2);
}

#[test]
fn nlerp_short_halfway_is_the_slerp_midpoint() {
    // By symmetry nlerp and slerp agree at t = 1/2. Identity -> Rz(90°):
    // (0, 0, 0.70710678, 1.70710678) / 2, normalised: length² = 0.5 + 2.91421356 = 3.41421356
    // (/4), so the result is (0, 0, 0.70710678, 1.70710678) / 1.84775907
    //  = (0, 0, 0.38268343, 0.92387953) = Rz(45°).
    let m = nlerp_short(Quat::IDENTITY, rz(90.0), 0.5);
    closeq("Rz(45°)", m, [0.0, 0.0, S22_5, C22_5], TRIG);
    // And with the target negated it still takes the shorter arc.
    let m = nlerp_short(Quat::IDENTITY, -rz(90.0), 0.5);
    closeq("Rz(45°) via -q", m, [0.0, 0.0, S22_5, C22_5], TRIG);
}

#[test]
fn slerp_short_nearly_identical_quaternions_stay_unit() {
    // Rz(0.01°) and Rz(0.02°): dot = cos(0.005°) > 0.9995, the nlerp fallback. The result must
    // be unit length and lie between them: Rz(0.015°) at t = 1/2, i.e. z = sin(0.0075°)
    // = 1.3089969e-4 (0.0075° = 1.3089969e-4 rad; sin x ≈ x here).
    let (a, b) = (rz(0.01), rz(0.02));
    for i in 0..=8 {
        let t = i as f32 / 8.0;
        let m = slerp_short(a, b, t);
        close("unit", m.length(), 1.0, EXACT);
        assert!(m.z >= a.z - EXACT && m.z <= b.z + EXACT, "outside the arc at t={t}: {m}");
    }
    close("z at 1/2", slerp_short(a, b, 0.5).z, 1.308_996_9e-4, 1e-7);
    // Identical inputs: the same quaternion at every t (no 0/0 from sin Ω = 0).
    let q = rz(37.0);
    for t in [0.0, 0.3, 1.0] {
        let m = slerp_short(q, q, t);
        assert!(m.is_finite());
        same_rotation("q with itself", m, q, EXACT);
        close("unit", m.length(), 1.0, EXACT);
    }
    // q with -q: the same rotation, so the shorter arc has zero length.
    let m = slerp_short(q, -q, 0.5);
    assert!(m.is_finite());
    same_rotation("q with -q", m, q, EXACT);
}

// ---------------------------------------------------------------------------------------------
// Channel sampling
// ---------------------------------------------------------------------------------------------

#[test]
fn step_holds_the_previous_key_and_jumps_exactly_at_key_times() {
    // Keys at 0, 1, 3 (non-uniform), values A, B, C.
    let (a, b, c) = (v4(1.0, 2.0, 3.0), v4(4.0, 5.0, 6.0), v4(7.0, 8.0, 9.0));
    let ch = channel(ChannelPath::Translation, Interpolation::Step, &[0.0, 1.0, 3.0], &[a, b, c]);
    assert_eq!(sample_channel(&ch, -1.0), a, "before the first key");
    assert_eq!(sample_channel(&ch, 0.0), a);
    assert_eq!(sample_channel(&ch, 0.999), a, "just before key 1 still holds key 0");
    assert_eq!(sample_channel(&ch, 1.0), b, "jumps exactly at key 1");
    assert_eq!(sample_channel(&ch, 2.9), b);
    assert_eq!(sample_channel(&ch, 3.0), c, "the last key");
    assert_eq!(sample_channel(&ch, 10.0), c, "after the last key");
}

#[test]
fn linear_translation_lerps() {
    // Keys: t=1 (0, 0, 0), t=3 (4, -2, 8), t=4 (4, 6, 8).
    // t = 1.5: u = 0.5/2 = 0.25, 0.25 * (4, -2, 8) = (1, -0.5, 2)
    // t = 3.5: u = 0.5, (4, -2, 8) + 0.5 * (0, 8, 0) = (4, 2, 8)
    let ch = channel(
        ChannelPath::Translation,
        Interpolation::Linear,
        &[1.0, 3.0, 4.0],
        &[v4(0.0, 0.0, 0.0), v4(4.0, -2.0, 8.0), v4(4.0, 6.0, 8.0)],
    );
    close4("t=1.5", sample_channel(&ch, 1.5), v4(1.0, -0.5, 2.0), EXACT);
    close4("t=3.5", sample_channel(&ch, 3.5), v4(4.0, 2.0, 8.0), EXACT);
    close4("on key 1", sample_channel(&ch, 3.0), v4(4.0, -2.0, 8.0), EXACT);
    close4("before", sample_channel(&ch, 0.0), v4(0.0, 0.0, 0.0), EXACT);
    close4("after", sample_channel(&ch, 9.0), v4(4.0, 6.0, 8.0), EXACT);
}

#[test]
fn linear_scale_lerps() {
    // Keys: t=0 (1, 1, 1), t=1 (2, 2, 2), t=3 (0.5, 1, 4).
    // t = 0.5: (1.5, 1.5, 1.5)
    // t = 2:   u = (2-1)/2 = 0.5: ((2+0.5)/2, (2+1)/2, (2+4)/2) = (1.25, 1.5, 3)
    // t = 2.5: u = 0.75: 2 + 0.75*(-1.5, -1, 2) = (0.875, 1.25, 3.5)
    let ch = channel(
        ChannelPath::Scale,
        Interpolation::Linear,
        &[0.0, 1.0, 3.0],
        &[v4(1.0, 1.0, 1.0), v4(2.0, 2.0, 2.0), v4(0.5, 1.0, 4.0)],
    );
    close4("t=0.5", sample_channel(&ch, 0.5), v4(1.5, 1.5, 1.5), EXACT);
    close4("t=2", sample_channel(&ch, 2.0), v4(1.25, 1.5, 3.0), EXACT);
    close4("t=2.5", sample_channel(&ch, 2.5), v4(0.875, 1.25, 3.5), EXACT);
}

#[test]
fn linear_rotation_slerps() {
    // Keys: t=0 identity, t=2 Rz(90°) = (0, 0, 0.70710678, 0.70710678).
    // t = 0.5: u = 0.25, angle 22.5°: (0, 0, sin 11.25°, cos 11.25°) = (0,0,0.19509032,0.98078528)
    // t = 1:   u = 0.5,  angle 45°:   (0, 0, sin 22.5°, cos 22.5°)   = (0,0,0.38268343,0.92387953)
    // (A plain lerp normalised would give 22.98° at u = 0.25, z = 0.19891237; slerp is
    //  what the spec asks for.)
    let ch = channel(
        ChannelPath::Rotation,
        Interpolation::Linear,
        &[0.0, 2.0],
        &[q4([0.0, 0.0, 0.0, 1.0]), q4([0.0, 0.0, S45, S45])],
    );
    close4("t=0.5", sample_channel(&ch, 0.5), q4([0.0, 0.0, S11_25, C11_25]), TRIG);
    close4("t=1", sample_channel(&ch, 1.0), q4([0.0, 0.0, S22_5, C22_5]), TRIG);
    // Second key stored as -Rz(90°): the same rotation; the shorter arc gives the same values.
    let ch = channel(
        ChannelPath::Rotation,
        Interpolation::Linear,
        &[0.0, 2.0],
        &[q4([0.0, 0.0, 0.0, 1.0]), q4([0.0, 0.0, -S45, -S45])],
    );
    close4("t=0.5, -q", sample_channel(&ch, 0.5), q4([0.0, 0.0, S11_25, C11_25]), TRIG);
}

#[test]
fn linear_rotation_keys_that_are_not_unit_come_back_unit() {
    // A key of (0, 0, 0, 2) is identity scaled by 2; on the key the sample is (0, 0, 0, 1).
    let ch = channel(
        ChannelPath::Rotation,
        Interpolation::Linear,
        &[0.0, 1.0],
        &[q4([0.0, 0.0, 0.0, 2.0]), q4([0.0, 0.0, S45, S45])],
    );
    close4("on key 0", sample_channel(&ch, 0.0), q4([0.0, 0.0, 0.0, 1.0]), EXACT);
    close("unit between", sample_channel(&ch, 0.3).length(), 1.0, EXACT);
}

/// Cubic spline channel used below. Key times 0, 2, 3 (dt = 2 then 1). Per key, in glTF order
/// (in-tangent a_k, value v_k, out-tangent b_k), x component:
///   key 0: a0 = 0,  v0 = 1, b0 = 2
///   key 1: a1 = -1, v1 = 3, b1 = 0.5
///   key 2: a2 = 4,  v2 = 0, b2 = 9 (never used: nothing follows key 2)
/// y is 5 at every key with zero tangents; z is 0.
fn cubic_x() -> Channel {
    channel(
        ChannelPath::Translation,
        Interpolation::CubicSpline,
        &[0.0, 2.0, 3.0],
        &[
            v4(0.0, 0.0, 0.0),
            v4(1.0, 5.0, 0.0),
            v4(2.0, 0.0, 0.0),
            v4(-1.0, 0.0, 0.0),
            v4(3.0, 5.0, 0.0),
            v4(0.5, 0.0, 0.0),
            v4(4.0, 0.0, 0.0),
            v4(0.0, 5.0, 0.0),
            v4(9.0, 0.0, 0.0),
        ],
    )
}

#[test]
fn cubic_translation_first_interval_uses_dt() {
    // glTF 2.0 Appendix C: p(t) = (2t³-3t²+1) v_k + (t³-2t²+t) dt b_k + (-2t³+3t²) v_{k+1}
    //                             + (t³-t²) dt a_{k+1}
    // Interval 0, dt = 2, at time 1: t = 0.5, t² = 0.25, t³ = 0.125:
    //   h00 = 0.25 - 0.75 + 1 = 0.5,  h10 = 0.125 - 0.5 + 0.5 = 0.125,
    //   h01 = -0.25 + 0.75 = 0.5,     h11 = 0.125 - 0.25 = -0.125
    //   x = 0.5*1 + 0.125*2*2 + 0.5*3 + (-0.125)*2*(-1) = 0.5 + 0.5 + 1.5 + 0.25 = 2.75
    //   (with dt left out it would be 0.5 + 0.25 + 1.5 + 0.125 = 2.375)
    //   y = (h00 + h01) * 5 = 5
    close4("t=1", sample_channel(&cubic_x(), 1.0), v4(2.75, 5.0, 0.0), EXACT);
}

#[test]
fn cubic_translation_second_interval_uses_its_own_dt() {
    // Interval 1, dt = 1, at time 2.25: t = 0.25, t² = 0.0625, t³ = 0.015625:
    //   h00 = 0.03125 - 0.1875 + 1 = 0.84375,  h10 = 0.015625 - 0.125 + 0.25 = 0.140625,
    //   h01 = -0.03125 + 0.1875 = 0.15625,     h11 = 0.015625 - 0.0625 = -0.046875
    //   x = 0.84375*3 + 0.140625*1*0.5 + 0.15625*0 + (-0.046875)*1*4
    //     = 2.53125 + 0.0703125 + 0 - 0.1875 = 2.4140625
    close4("t=2.25", sample_channel(&cubic_x(), 2.25), v4(2.414_062_5, 5.0, 0.0), EXACT);
    // Time 2.5 (t = 0.5): h = (0.5, 0.125, 0.5, -0.125):
    //   x = 0.5*3 + 0.125*0.5 + 0 + (-0.125)*4 = 1.5 + 0.0625 - 0.5 = 1.0625
    close4("t=2.5", sample_channel(&cubic_x(), 2.5), v4(1.0625, 5.0, 0.0), EXACT);
}

#[test]
fn cubic_translation_on_keys_and_outside_is_the_key_value_not_a_tangent() {
    let ch = cubic_x();
    close4("before", sample_channel(&ch, -1.0), v4(1.0, 5.0, 0.0), EXACT);
    close4("key 0", sample_channel(&ch, 0.0), v4(1.0, 5.0, 0.0), EXACT);
    close4("key 1", sample_channel(&ch, 2.0), v4(3.0, 5.0, 0.0), EXACT);
    close4("key 2", sample_channel(&ch, 3.0), v4(0.0, 5.0, 0.0), EXACT);
    close4("after", sample_channel(&ch, 7.0), v4(0.0, 5.0, 0.0), EXACT);
}

#[test]
fn cubic_rotation_is_normalised() {
    // Keys t=0 identity, t=1 Rz(90°) = (0,0,0.70710678,0.70710678), all tangents zero.
    // At time 0.5: h00 = h01 = 0.5, the tangent terms vanish:
    //   p = 0.5*(0,0,0,1) + 0.5*(0,0,0.70710678,0.70710678) = (0, 0, 0.35355339, 0.85355339)
    //   |p| = sqrt(0.125 + 0.72855339) = sqrt(0.85355339) = 0.92387953
    //   p/|p| = (0, 0, 0.38268343, 0.92387953) = Rz(45°)
    let z = Vec4::ZERO;
    let ch = channel(
        ChannelPath::Rotation,
        Interpolation::CubicSpline,
        &[0.0, 1.0],
        &[z, q4([0.0, 0.0, 0.0, 1.0]), z, z, q4([0.0, 0.0, S45, S45]), z],
    );
    let m = sample_channel(&ch, 0.5);
    close4("Rz(45°)", m, q4([0.0, 0.0, S22_5, C22_5]), TRIG);
    close("unit", m.length(), 1.0, EXACT);
}

#[test]
fn sample_clip_writes_animated_paths_over_the_rest_pose() {
    // Skeleton:
    //   0 root   rest T=(1,2,3)
    //   └── 1 arm  rest T=(0,1,0), S=(2,2,2)
    // Clip: a LINEAR translation on root, t=0 (0,0,0) -> t=2 (2,0,0); a STEP rotation on arm.
    // At t = 1: root.translation = (1,0,0), root rotation/scale stay rest;
    //           arm.rotation = key 0 = Rz(90°), arm translation/scale stay rest.
    let skel = skeleton(vec![
        node("root", None, at(Vec3::new(1.0, 2.0, 3.0))),
        node("arm", Some(0), trs(Vec3::Y, Quat::IDENTITY, Vec3::splat(2.0))),
    ]);
    let mut tr =
        channel(ChannelPath::Translation, Interpolation::Linear, &[0.0, 2.0], &[v4(0.0, 0.0, 0.0), v4(2.0, 0.0, 0.0)]);
    tr.node = 0;
    let mut rot = channel(
        ChannelPath::Rotation,
        Interpolation::Step,
        &[0.0, 1.5],
        &[q4([0.0, 0.0, S45, S45]), q4([0.0, 0.0, 1.0, 0.0])],
    );
    rot.node = 1;
    let clip = Clip { name: Some("c".into()), duration: 2.0, channels: vec![tr, rot], morph_weights: vec![] };
    let mut out = vec![Transform::IDENTITY; 2];
    sample_clip(&skel, &clip, 1.0, &mut out);
    close3("root t", out[0].translation, Vec3::new(1.0, 0.0, 0.0), EXACT);
    closeq("root r", out[0].rotation, [0.0, 0.0, 0.0, 1.0], EXACT);
    close3("root s", out[0].scale, Vec3::ONE, EXACT);
    close3("arm t", out[1].translation, Vec3::Y, EXACT);
    closeq("arm r", out[1].rotation, [0.0, 0.0, S45, S45], EXACT);
    close3("arm s", out[1].scale, Vec3::splat(2.0), EXACT);
}

// ---------------------------------------------------------------------------------------------
// Forward kinematics
// ---------------------------------------------------------------------------------------------

#[test]
#[should_panic]
fn local_to_model_refuses_a_local_array_of_the_wrong_size() {
    let skel = skeleton(vec![node("a", None, Transform::IDENTITY)]);
    let mut out = vec![Mat4::ZERO; 1];
    local_to_model(&skel, &[Transform::IDENTITY; 2], &mut out);
}

#[test]
#[should_panic]
fn sample_clip_refuses_an_output_of_the_wrong_size() {
    let skel = skeleton(vec![node("a", None, Transform::IDENTITY)]);
    let clip = Clip { name: None, duration: 0.0, channels: vec![], morph_weights: vec![] };
    sample_clip(&skel, &clip, 0.0, &mut [Transform::IDENTITY; 3]);
}

#[test]
fn fk_three_node_chain_with_a_90_degree_root_rotation() {
    // 0 root        T=(1,0,0), R=Rz(90°)
    // └── 1 child   T=(2,0,0)
    //     └── 2 tip T=(0,1,0)
    //
    // Rz(90°) maps +X -> +Y, +Y -> -X, +Z -> +Z, so its columns are (0,1,0), (-1,0,0), (0,0,1).
    // model(root)  = T(1,0,0) Rz(90°): origin (1,0,0)
    // model(child) = model(root) T(2,0,0): origin = Rz(90°)(2,0,0) + (1,0,0) = (0,2,0) + (1,0,0)
    //              = (1,2,0); axes those of Rz(90°)
    // model(tip)   = model(child) T(0,1,0): origin = Rz(90°)(0,1,0) + (1,2,0) = (-1,0,0)+(1,2,0)
    //              = (0,2,0)
    // The point (1,0,0) in the tip's space lands at Rz(90°)(1,0,0) + (0,2,0) = (0,3,0).
    let skel = skeleton(vec![
        node("root", None, trs(Vec3::X, rz(90.0), Vec3::ONE)),
        node("child", Some(0), at(Vec3::new(2.0, 0.0, 0.0))),
        node("tip", Some(1), at(Vec3::Y)),
    ]);
    let m = model_of(&skel, &rest_locals(&skel));
    let cols = |o: [f32; 3]| {
        Mat4::from_cols(
            Vec4::new(0.0, 1.0, 0.0, 0.0),
            Vec4::new(-1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 1.0, 0.0),
            Vec4::new(o[0], o[1], o[2], 1.0),
        )
    };
    close_mat("root", m[0], cols([1.0, 0.0, 0.0]), TRIG);
    close_mat("child", m[1], cols([1.0, 2.0, 0.0]), TRIG);
    close_mat("tip", m[2], cols([0.0, 2.0, 0.0]), TRIG);
    close3("tip point", m[2].transform_point3(Vec3::X), Vec3::new(0.0, 3.0, 0.0), TRIG);
}

#[test]
fn fk_two_roots_do_not_chain() {
    // Two trees, interleaved in the node array (parents still first):
    // 0 A T=(5,0,0)         1 B S=(2,2,2)
    // └── 2 A1 T=(0,1,0)    └── 3 B1 T=(1,1,1)
    // model(A1) = T(5,0,0) T(0,1,0): origin (5,1,0)
    // model(B)  = S(2): a root takes its own local, nothing of A
    // model(B1) = S(2) T(1,1,1): origin (2,2,2), axes scaled by 2
    let skel = skeleton(vec![
        node("A", None, at(Vec3::new(5.0, 0.0, 0.0))),
        node("B", None, trs(Vec3::ZERO, Quat::IDENTITY, Vec3::splat(2.0))),
        node("A1", Some(0), at(Vec3::Y)),
        node("B1", Some(1), at(Vec3::ONE)),
    ]);
    let m = model_of(&skel, &rest_locals(&skel));
    close_mat("A1", m[2], Mat4::from_translation(Vec3::new(5.0, 1.0, 0.0)), EXACT);
    close_mat("B", m[1], Mat4::from_diagonal(Vec4::new(2.0, 2.0, 2.0, 1.0)), EXACT);
    close_mat(
        "B1",
        m[3],
        Mat4::from_cols(
            Vec4::new(2.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 2.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 2.0, 0.0),
            Vec4::new(2.0, 2.0, 2.0, 1.0),
        ),
        EXACT,
    );
}

#[test]
fn fk_non_uniform_scale_at_a_parent_scales_the_child_in_parent_space() {
    // 0 P     S=(2,1,1)
    // └── 1 C T=(1,1,0), R=Rz(90°)
    // glTF composes matrices: model(C) = S(2,1,1) T(1,1,0) Rz(90°).
    //   origin = S(2,1,1)(1,1,0) = (2,1,0)
    //   x axis = S(2,1,1) Rz(90°)(1,0,0) = S(2,1,1)(0,1,0)  = (0,1,0)
    //   y axis = S(2,1,1) Rz(90°)(0,1,0) = S(2,1,1)(-1,0,0) = (-2,0,0)
    //   z axis = (0,0,1)
    // So the child's own y axis is stretched (P's x), its x axis is not.
    // Point (0,1,0) of C: (2,1,0) + (-2,0,0) = (0,1,0); point (1,0,0) of C: (2,2,0).
    let skel = skeleton(vec![
        node("P", None, trs(Vec3::ZERO, Quat::IDENTITY, Vec3::new(2.0, 1.0, 1.0))),
        node("C", Some(0), trs(Vec3::new(1.0, 1.0, 0.0), rz(90.0), Vec3::ONE)),
    ]);
    let m = model_of(&skel, &rest_locals(&skel));
    close_mat(
        "C",
        m[1],
        Mat4::from_cols(
            Vec4::new(0.0, 1.0, 0.0, 0.0),
            Vec4::new(-2.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 1.0, 0.0),
            Vec4::new(2.0, 1.0, 0.0, 1.0),
        ),
        TRIG,
    );
    close3("C y point", m[1].transform_point3(Vec3::Y), Vec3::new(0.0, 1.0, 0.0), TRIG);
    close3("C x point", m[1].transform_point3(Vec3::X), Vec3::new(2.0, 2.0, 0.0), TRIG);
}

#[test]
fn fk_local_is_scale_then_rotation_then_translation() {
    // One node, T=(1,2,3), R=Rz(90°), S=(2,3,4). T R S applied to (1,1,1):
    //   S: (2,3,4); R: (x,y,z) -> (-y,x,z) = (-3,2,4); T: (-2,4,7)
    let skel = skeleton(vec![node("n", None, trs(Vec3::new(1.0, 2.0, 3.0), rz(90.0), Vec3::new(2.0, 3.0, 4.0)))]);
    let m = model_of(&skel, &rest_locals(&skel));
    close3("TRS", m[0].transform_point3(Vec3::ONE), Vec3::new(-2.0, 4.0, 7.0), TRIG);
}

// ---------------------------------------------------------------------------------------------
// Palette and linear blend skinning
// ---------------------------------------------------------------------------------------------

/// 0 mesh          T=(0,0,50), S=3   the skinned mesh node (its transform must be ignored)
/// 1 hip           T=(0,1,0)
/// └── 2 knee      T=(0,1,0)         bind pose: knee at (0,2,0)
///     └── 3 prop  T=(1,0,0)         a rigid mesh node attached to the knee
///
/// Skin joints in the order [knee, hip] (palette order follows the skin, not the skeleton);
/// inverse binds: knee T(0,-2,0), hip T(0,-1,0). Palette: [knee, hip, prop (rigid)].
fn leg() -> Skeleton {
    let mut s = skeleton(vec![
        node("mesh", None, trs(Vec3::new(0.0, 0.0, 50.0), Quat::IDENTITY, Vec3::splat(3.0))),
        node("hip", None, at(Vec3::Y)),
        node("knee", Some(1), at(Vec3::Y)),
        node("prop", Some(2), at(Vec3::X)),
    ]);
    s.skins = vec![Skin {
        name: "leg".into(),
        joints: vec![2, 1],
        inverse_bind: vec![
            Mat4::from_translation(Vec3::new(0.0, -2.0, 0.0)),
            Mat4::from_translation(Vec3::new(0.0, -1.0, 0.0)),
        ],
    }];
    s.palette = vec![
        PaletteEntry::Joint { skin: 0, joint: 0 },
        PaletteEntry::Joint { skin: 0, joint: 1 },
        PaletteEntry::Rigid { node: 3 },
    ];
    s
}

/// The leg posed with the knee bent 90° about Z, placed in the world at T(10,0,0).
fn bent_leg_palette(skel: &Skeleton) -> Vec<Mat4> {
    let mut local = rest_locals(skel);
    local[2].rotation = rz(90.0);
    let model = model_of(skel, &local);
    palette_of(skel, &model, Mat4::from_translation(Vec3::new(10.0, 0.0, 0.0)))
}

#[test]
fn palette_is_world_times_global_joint_times_inverse_bind() {
    // W = T(10,0,0).
    // hip:  W * T(0,1,0) * T(0,-1,0) = W                       (the hip did not move)
    // knee: W * [T(0,1,0) T(0,1,0) Rz(90°)] * T(0,-2,0) = W T(0,2,0) Rz(90°) T(0,-2,0)
    //       columns: Rz(90°) axes (0,1,0), (-1,0,0), (0,0,1); origin:
    //       Rz(90°)(0,-2,0) + (0,2,0) + (10,0,0) = (2,0,0) + (0,2,0) + (10,0,0) = (12,2,0)
    // prop (rigid, no inverse bind): W * T(0,2,0) Rz(90°) T(1,0,0):
    //       origin Rz(90°)(1,0,0) + (0,2,0) + (10,0,0) = (10,3,0), axes those of Rz(90°)
    let skel = leg();
    let p = bent_leg_palette(&skel);
    let rz90 = |o: [f32; 3]| {
        Mat4::from_cols(
            Vec4::new(0.0, 1.0, 0.0, 0.0),
            Vec4::new(-1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 1.0, 0.0),
            Vec4::new(o[0], o[1], o[2], 1.0),
        )
    };
    close_mat("knee", p[0], rz90([12.0, 2.0, 0.0]), TRIG);
    close_mat("hip", p[1], Mat4::from_translation(Vec3::new(10.0, 0.0, 0.0)), EXACT);
    close_mat("prop", p[2], rz90([10.0, 3.0, 0.0]), TRIG);
}

#[test]
fn palette_ignores_the_skinned_mesh_nodes_transform() {
    // glTF: a skinned mesh is placed by its joints alone; the node holding the mesh does not
    // move it. None of the joints descends from node 0, so moving node 0 anywhere (and
    // rotating and scaling it) must leave every palette entry as it was; the hand values of
    // palette_is_world_times_global_joint_times_inverse_bind contain no T(0,0,50) or S(3).
    let skel = leg();
    let before = bent_leg_palette(&skel);
    let mut moved = skel.clone();
    moved.nodes[0].rest = trs(Vec3::new(-7.0, 3.0, 1.0), rz(33.0), Vec3::new(0.5, 4.0, 2.0));
    let after = bent_leg_palette(&moved);
    for (i, (a, b)) in before.iter().zip(&after).enumerate() {
        close_mat(&format!("palette {i}"), *b, *a, EXACT);
    }
    // And in the bind pose with W = identity every joint's palette entry is the identity
    // (global(joint) * inverse_bind = I), whatever node 0 holds.
    let model = model_of(&moved, &rest_locals(&moved));
    let p = palette_of(&moved, &model, Mat4::IDENTITY);
    close_mat("knee bind", p[0], Mat4::IDENTITY, EXACT);
    close_mat("hip bind", p[1], Mat4::IDENTITY, EXACT);
}

/// One vertex at bind position (0,3,0) (a unit above the knee), normal +X, tangent +Y (w=-1).
fn shin_vertex(joints: [u16; 4], weights: [f32; 4]) -> Primitive {
    Primitive {
        skinned: true,
        positions: vec![Vec3::new(0.0, 3.0, 0.0)],
        normals: vec![Vec3::X],
        tangents: vec![Vec4::new(0.0, 1.0, 0.0, -1.0)],
        uvs: vec![glam::Vec2::ZERO],
        joints: vec![horde::asset::joints4(joints)],
        weights: vec![horde::asset::weights4(weights)],
        indices: vec![],
        ..Default::default()
    }
}

fn skin_one(prim: &Primitive, palette: &[Mat4]) -> SkinnedVertices {
    let mut out = SkinnedVertices::default();
    skin_primitive(prim, palette, &mut out);
    out
}

#[test]
fn lbs_vertex_weighted_half_and_half_between_a_rotated_and_a_still_joint() {
    // Palette (see above): knee = W T(0,2,0) Rz(90°) T(0,-2,0), hip = W, W = T(10,0,0).
    // Position (0,3,0):
    //   knee: T(0,-2,0) -> (0,1,0); Rz(90°) -> (-1,0,0); T(0,2,0) -> (-1,2,0); W -> (9,2,0)
    //   hip:  (10,3,0)
    //   blend 0.5/0.5: (9.5, 2.5, 0)
    // Normal +X through the blended 3x3 0.5 (Rz(90°) + I): 0.5((0,1,0) + (1,0,0)) = (0.5,0.5,0),
    //   normalised (0.70710678, 0.70710678, 0).
    // Tangent +Y: 0.5((-1,0,0) + (0,1,0)) = (-0.5,0.5,0) -> (-0.70710678, 0.70710678, 0), w -1.
    let skel = leg();
    let p = bent_leg_palette(&skel);
    let out = skin_one(&shin_vertex([0, 1, 0, 0], [0.5, 0.5, 0.0, 0.0]), &p);
    close3("position", out.positions[0], Vec3::new(9.5, 2.5, 0.0), TRIG);
    close3("normal", out.normals[0], Vec3::new(S45, S45, 0.0), TRIG);
    close4("tangent", out.tangents[0], Vec4::new(-S45, S45, 0.0, -1.0), TRIG);
}

#[test]
fn lbs_vertex_with_weight_one_follows_its_joint_exactly() {
    // Weight 1 on the knee: the blended matrix is the knee's palette matrix, so the vertex is
    // palette[knee] * (0,3,0) = (9,2,0) (see above) and the normal Rz(90°) +X = +Y.
    let skel = leg();
    let p = bent_leg_palette(&skel);
    let v = shin_vertex([0, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]);
    let out = skin_one(&v, &p);
    close3("position", out.positions[0], Vec3::new(9.0, 2.0, 0.0), TRIG);
    close3("= palette", out.positions[0], p[0].transform_point3(v.positions[0]), EXACT);
    close3("normal", out.normals[0], Vec3::Y, TRIG);
    close4("tangent", out.tangents[0], Vec4::new(-1.0, 0.0, 0.0, -1.0), TRIG);
    // The weight-one slot need not be the first.
    let out = skin_one(&shin_vertex([1, 1, 0, 1], [0.0, 0.0, 1.0, 0.0]), &p);
    close3("slot 2", out.positions[0], Vec3::new(9.0, 2.0, 0.0), TRIG);
}

#[test]
fn blend_matrix_is_the_weighted_sum_and_skips_zero_weights() {
    // Weights 0.25 on palette[0] = 4 I and 0.75 on palette[1] = 8 I: 1 I + 6 I = 7 I.
    // Joint index 9 has weight 0: it must not be read (it is out of range).
    let pal = [Mat4::IDENTITY * 4.0, Mat4::IDENTITY * 8.0];
    let m = blend_matrix(&pal, horde::asset::joints4([0, 1, 9, 9]), horde::asset::weights4([0.25, 0.75, 0.0, 0.0]));
    close_mat("7 I", m, Mat4::IDENTITY * 7.0, EXACT);
}

#[test]
fn lbs_bind_pose_with_identity_world_leaves_vertices_where_they_are() {
    // In the bind pose every joint's palette is identity, so any weights give back the
    // bind-pose vertex, normal and tangent.
    let skel = leg();
    let model = model_of(&skel, &rest_locals(&skel));
    let p = palette_of(&skel, &model, Mat4::IDENTITY);
    let out = skin_one(&shin_vertex([0, 1, 0, 0], [0.3, 0.7, 0.0, 0.0]), &p);
    close3("position", out.positions[0], Vec3::new(0.0, 3.0, 0.0), EXACT);
    close3("normal", out.normals[0], Vec3::X, EXACT);
    close4("tangent", out.tangents[0], Vec4::new(0.0, 1.0, 0.0, -1.0), EXACT);
}

// ---------------------------------------------------------------------------------------------
// Degenerate cases
// ---------------------------------------------------------------------------------------------

#[test]
fn single_key_channel_is_constant_in_every_mode() {
    let v = v4(1.0, -2.0, 3.0);
    for interp in [Interpolation::Step, Interpolation::Linear] {
        let ch = channel(ChannelPath::Translation, interp, &[0.5], &[v]);
        for t in [0.0, 0.5, 9.0] {
            assert_eq!(sample_channel(&ch, t), v, "{interp:?} at {t}");
        }
    }
    // Cubic: [in, value, out]; the value, never a tangent.
    let ch = channel(
        ChannelPath::Translation,
        Interpolation::CubicSpline,
        &[0.5],
        &[v4(9.0, 9.0, 9.0), v, v4(7.0, 7.0, 7.0)],
    );
    for t in [0.0, 0.5, 9.0] {
        assert_eq!(sample_channel(&ch, t), v, "cubic at {t}");
    }
}

#[test]
fn repeated_key_time_jumps_to_the_later_key() {
    // LINEAR keys (0: 0), (1: 10), (1: 20), (2: 30) in x: a discontinuity at t = 1.
    // t = 0.5: 5; t = 1: the later key, 20; t = 1.5: 25. Never NaN.
    let ch = channel(
        ChannelPath::Translation,
        Interpolation::Linear,
        &[0.0, 1.0, 1.0, 2.0],
        &[v4(0.0, 0.0, 0.0), v4(10.0, 0.0, 0.0), v4(20.0, 0.0, 0.0), v4(30.0, 0.0, 0.0)],
    );
    close4("t=0.5", sample_channel(&ch, 0.5), v4(5.0, 0.0, 0.0), EXACT);
    close4("t=1", sample_channel(&ch, 1.0), v4(20.0, 0.0, 0.0), EXACT);
    close4("t=1.5", sample_channel(&ch, 1.5), v4(25.0, 0.0, 0.0), EXACT);
}

#[test]
fn cubic_rotation_through_zero_falls_back_to_identity() {
    // Keys q = Rz(90°) and -q with zero tangents: at t = 1/2, p = 0.5 q + 0.5 (-q) = 0, which
    // has no direction; the oracle returns the identity (0,0,0,1) rather than NaN.
    let z = Vec4::ZERO;
    let q = q4([0.0, 0.0, S45, S45]);
    let ch = channel(ChannelPath::Rotation, Interpolation::CubicSpline, &[0.0, 1.0], &[z, q, z, z, -q, z]);
    assert_eq!(sample_channel(&ch, 0.5), Vec4::W);
}

#[test]
fn empty_skeleton_runs_every_job_on_nothing() {
    let skel = Skeleton::default();
    let clip = Clip { name: None, duration: 0.0, channels: vec![], morph_weights: vec![] };
    let mut local: Vec<Transform> = vec![];
    sample_clip(&skel, &clip, 0.0, &mut local);
    let model = model_of(&skel, &local);
    assert!(palette_of(&skel, &model, Mat4::IDENTITY).is_empty());
    let out = skin_one(&Primitive::default(), &[]);
    assert!(out.positions.is_empty());
}

// ---------------------------------------------------------------------------------------------
// InterpolationTest.glb (Khronos sample): each clip samples like a plain reading of the spec
// ---------------------------------------------------------------------------------------------

fn interpolation_test() -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets/gltf/InterpolationTest/InterpolationTest.glb");
    assert!(p.is_file(), "InterpolationTest.glb missing: looked for {}", p.display());
    horde::asset::load(p.to_str().expect("utf-8 path")).unwrap_or_else(|e| panic!("loading {}: {e}", p.display()))
}

/// The single channel of the clip named `name`.
fn only_channel<'a>(m: &'a Model, name: &str) -> &'a Channel {
    let i = m.find_clip(name).unwrap_or_else(|| panic!("no clip named {name:?}"));
    let c = &m.clips[i];
    assert_eq!(c.channels.len(), 1, "{name}: channels");
    &c.channels[0]
}

// An independent reading of glTF 2.0 Appendix C, in f64, written from the formulas (no horde
// code): linear scan for the interval, lerp, slerp with the sign flip for the shorter path,
// the Hermite form for CUBICSPLINE; rotations normalised at the end.

type V = [f64; 4];

fn to_v(x: Vec4) -> V {
    [x.x as f64, x.y as f64, x.z as f64, x.w as f64]
}

fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

fn mul(a: V, s: f64) -> V {
    [a[0] * s, a[1] * s, a[2] * s, a[3] * s]
}

fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

fn spec_lerp(a: V, b: V, t: f64) -> V {
    add(mul(a, 1.0 - t), mul(b, t))
}

/// slerp(q_a, q_b, t) = sin(a (1-t))/sin(a) q_a + s sin(a t)/sin(a) q_b, a = acos|d|,
/// s = sign(d), d = q_a·q_b; a plain lerp when sin(a) is ~0.
fn spec_slerp(qa: V, qb: V, t: f64) -> V {
    let d = dot(qa, qb);
    let s = if d < 0.0 { -1.0 } else { 1.0 };
    let a = d.abs().min(1.0).acos();
    if a.sin().abs() < 1e-9 {
        return spec_lerp(qa, mul(qb, s), t);
    }
    add(mul(qa, (a * (1.0 - t)).sin() / a.sin()), mul(qb, s * (a * t).sin() / a.sin()))
}

/// p(t) = (2t³-3t²+1) v_k + (t³-2t²+t) dt b_k + (-2t³+3t²) v_{k+1} + (t³-t²) dt a_{k+1}
fn spec_cubic(vk: V, bk: V, vk1: V, ak1: V, dt: f64, t: f64) -> V {
    let (t2, t3) = (t * t, t * t * t);
    let mut p = mul(vk, 2.0 * t3 - 3.0 * t2 + 1.0);
    p = add(p, mul(bk, (t3 - 2.0 * t2 + t) * dt));
    p = add(p, mul(vk1, -2.0 * t3 + 3.0 * t2));
    add(p, mul(ak1, (t3 - t2) * dt))
}

fn normalise(q: V) -> V {
    mul(q, 1.0 / dot(q, q).sqrt())
}

fn spec_sample(ch: &Channel, t: f32) -> V {
    let times: Vec<f64> = ch.times.iter().map(|&x| x as f64).collect();
    let t = t as f64;
    let n = times.len();
    let cubic = ch.interpolation == Interpolation::CubicSpline;
    let value = |k: usize| to_v(ch.values[if cubic { 3 * k + 1 } else { k }]);
    // Outside the key range the sampler clamps to the first / last key value.
    let raw = if t <= times[0] {
        value(0)
    } else if t >= times[n - 1] {
        value(n - 1)
    } else {
        let mut k = 0;
        while !(times[k] <= t && t < times[k + 1]) {
            k += 1;
        }
        let dt = times[k + 1] - times[k];
        let u = (t - times[k]) / dt;
        match ch.interpolation {
            Interpolation::Step => value(k),
            Interpolation::Linear if ch.path == ChannelPath::Rotation => spec_slerp(value(k), value(k + 1), u),
            Interpolation::Linear => spec_lerp(value(k), value(k + 1), u),
            Interpolation::CubicSpline => {
                let b_k = to_v(ch.values[3 * k + 2]);
                let a_k1 = to_v(ch.values[3 * (k + 1)]);
                spec_cubic(value(k), b_k, value(k + 1), a_k1, dt, u)
            }
        }
    };
    if ch.path == ChannelPath::Rotation {
        normalise(raw)
    } else {
        raw
    }
}

/// Times to probe a channel at: before the first key, on every key, at u = 0.25 / 0.5 / 0.9
/// in every interval, and after the last key.
fn probe_times(ch: &Channel) -> Vec<f32> {
    let mut ts = vec![ch.times[0] - 0.5];
    for w in ch.times.windows(2) {
        ts.push(w[0]);
        for u in [0.25, 0.5, 0.9] {
            ts.push(w[0] + (w[1] - w[0]) * u);
        }
    }
    ts.push(*ch.times.last().unwrap());
    ts.push(ch.times.last().unwrap() + 1.0);
    ts
}

#[test]
fn interpolation_test_has_the_nine_clips_each_with_one_channel() {
    let m = interpolation_test();
    assert_eq!(m.clips.len(), 9);
    for interp in ["Step", "Linear", "CubicSpline"] {
        for path in ["Scale", "Rotation", "Translation"] {
            let name = format!("{interp} {path}");
            let ch = only_channel(&m, &name);
            let want_interp = match interp {
                "Step" => Interpolation::Step,
                "Linear" => Interpolation::Linear,
                _ => Interpolation::CubicSpline,
            };
            let want_path = match path {
                "Scale" => ChannelPath::Scale,
                "Rotation" => ChannelPath::Rotation,
                _ => ChannelPath::Translation,
            };
            assert_eq!(ch.interpolation, want_interp, "{name}");
            assert_eq!(ch.path, want_path, "{name}");
            // The file has five keys per channel.
            assert_eq!(ch.times.len(), 5, "{name}");
        }
    }
}

#[test]
fn interpolation_test_every_clip_matches_the_spec_formulas() {
    let m = interpolation_test();
    for c in &m.clips {
        let name = c.name.clone().unwrap_or_default();
        let ch = &c.channels[0];
        for t in probe_times(ch) {
            let got = sample_channel(ch, t);
            let want = spec_sample(ch, t);
            let want = Vec4::new(want[0] as f32, want[1] as f32, want[2] as f32, want[3] as f32);
            let (got, want) = if ch.path == ChannelPath::Rotation && got.dot(want) < 0.0 {
                (got, -want) // q and -q: the same rotation
            } else {
                (got, want)
            };
            close4(&format!("{name} at t={t}"), got, want, TRIG);
        }
    }
}

// Hand-read values. The keys below were read from the file (printed once with
// `cargo test --release --test oracle -- --nocapture` from the loaded Model's channels):
//   Step/Linear Scale: times 0.041666668, 0.41666666, 0.875, 1.25, 1.6666666,
//                      values 1, 0.5, 1, 0.5, 1 (all three components)
//   CubicSpline Scale: same times and values, all tangents 0
//   Step/Linear Rotation: times 0, 0.41666666, 0.875, 1.25, 1.7083334, values Rz(0°), Rz(-45°),
//                      Rz(-90°), Rz(-135°), Rz(-180°): (0,0,-0.38268346,0.92387956),
//                      (0,0,-0.7071068,0.7071068), (0,0,-0.9238795,0.3826835),
//                      (0,0,-1,-4.371139e-8)
//   CubicSpline Rotation: same times and values; key 0 out-tangent (0,0,0,1),
//                      key 1 in-tangent (0,0,-0.0478909,0.99885267)
//   Step Translation:  times 0, 0.45833334, 0.8333333, 1.2916666, 1.7083334,
//                      values y = 6.6652265, 10, 6, 10, 6 (x = 0, z = 0)
//   Linear Translation: times 0, 0.41666666, 0.8333333, 1.25, 1.6666666,
//                      x = -3.2975807, y = 6.6210146, 10, 6, 10, 6
//   CubicSpline Translation: same times, x = 3.3051798, y = 6.640117, 10, 6, 10, 6,
//                      all tangents 0

#[test]
fn interpolation_test_step_translation_holds_key_1_at_0_6() {
    // 0.6 is between key 1 (0.45833334) and key 2 (0.8333333): key 1's value (0, 10, 0).
    let m = interpolation_test();
    let ch = only_channel(&m, "Step Translation");
    close4("t=0.6", sample_channel(ch, 0.6), v4(0.0, 10.0, 0.0), EXACT);
    // Exactly on key 2 it has jumped to key 2's (0, 6, 0).
    close4("on key 2", sample_channel(ch, ch.times[2]), v4(0.0, 6.0, 0.0), EXACT);
}

#[test]
fn interpolation_test_step_scale_before_first_and_between() {
    // Before key 0 (t = 0 < 0.041666668): key 0's 1. At 0.5 (after key 1 at 0.41666666): 0.5.
    // After the last key (1.6666666): 1.
    let m = interpolation_test();
    let ch = only_channel(&m, "Step Scale");
    close4("t=0", sample_channel(ch, 0.0), v4(1.0, 1.0, 1.0), EXACT);
    close4("t=0.5", sample_channel(ch, 0.5), v4(0.5, 0.5, 0.5), EXACT);
    close4("t=3", sample_channel(ch, 3.0), v4(1.0, 1.0, 1.0), EXACT);
}

#[test]
fn interpolation_test_linear_translation_midpoint_of_keys_0_and_1() {
    // Keys 0 (t=0, y=6.6210146) and 1 (t=0.41666666, y=10); t = 0.20833333, u = 0.5:
    // y = (6.6210146 + 10) / 2 = 8.3105073; x stays -3.2975807.
    let m = interpolation_test();
    let ch = only_channel(&m, "Linear Translation");
    close4("t=0.2083", sample_channel(ch, 0.208_333_33), v4(-3.297_580_7, 8.310_508, 0.0), TRIG);
}

#[test]
fn interpolation_test_linear_scale_midpoint_of_keys_1_and_2() {
    // Keys 1 (0.41666666: 0.5) and 2 (0.875: 1); t = (0.41666666 + 0.875)/2 = 0.64583333,
    // u = 0.5: (0.5 + 1)/2 = 0.75.
    let m = interpolation_test();
    let ch = only_channel(&m, "Linear Scale");
    close4("t=0.6458", sample_channel(ch, 0.645_833_3), v4(0.75, 0.75, 0.75), TRIG);
}

#[test]
fn interpolation_test_linear_rotation_midpoints() {
    // Keys 1 and 2: Rz(-45°) and Rz(-90°); halfway is Rz(-67.5°) = (0,0,-sin 33.75°, cos 33.75°)
    // = (0, 0, -0.55557023, 0.83146961); t = (0.41666666 + 0.875)/2 = 0.64583333.
    // Keys 3 and 4: Rz(-135°) and Rz(-180°) (dot = 0.9238795 > 0, no flip); halfway is
    // Rz(-157.5°) = (0,0,-sin 78.75°, cos 78.75°) = (0, 0, -0.98078528, 0.19509032);
    // t = (1.25 + 1.7083334)/2 = 1.4791667.
    let m = interpolation_test();
    let ch = only_channel(&m, "Linear Rotation");
    close4("Rz(-67.5°)", sample_channel(ch, 0.645_833_3), q4([0.0, 0.0, -S33_75, C33_75]), TRIG);
    close4("Rz(-157.5°)", sample_channel(ch, 1.479_166_7), q4([0.0, 0.0, -C11_25, S11_25]), TRIG);
}

#[test]
fn interpolation_test_step_rotation_holds_key_2() {
    // t = 1.0 is between key 2 (0.875) and key 3 (1.25): key 2, Rz(-90°) = (0,0,-0.7071068,0.7071068).
    let m = interpolation_test();
    let ch = only_channel(&m, "Step Rotation");
    close4("t=1", sample_channel(ch, 1.0), q4([0.0, 0.0, -0.707_106_8, 0.707_106_8]), EXACT);
}

#[test]
fn interpolation_test_cubic_translation_with_zero_tangents() {
    // Keys 0 (t=0, y=6.640117) and 1 (t=0.41666666, y=10), tangents 0, so only the value terms:
    // u = 0.5: h00 = h01 = 0.5, y = (6.640117 + 10)/2 = 8.3200585
    // u = 0.25 (t = 0.10416667): h00 = 0.84375, h01 = 0.15625,
    //   y = 0.84375 * 6.640117 + 0.15625 * 10 = 5.6025987 + 1.5625 = 7.1650987
    // x = 3.3051798 throughout.
    let m = interpolation_test();
    let ch = only_channel(&m, "CubicSpline Translation");
    close4("u=0.5", sample_channel(ch, 0.208_333_33), v4(3.305_179_8, 8.320_059, 0.0), TRIG);
    close4("u=0.25", sample_channel(ch, 0.104_166_67), v4(3.305_179_8, 7.165_098_7, 0.0), TRIG);
}

#[test]
fn interpolation_test_cubic_scale_on_a_key_and_after_the_last() {
    // On key 1 (0.41666666): 0.5. After the last key: the last value 1 (not its tangent 0).
    let m = interpolation_test();
    let ch = only_channel(&m, "CubicSpline Scale");
    close4("key 1", sample_channel(ch, ch.times[1]), v4(0.5, 0.5, 0.5), EXACT);
    close4("after", sample_channel(ch, 5.0), v4(1.0, 1.0, 1.0), EXACT);
}

#[test]
fn interpolation_test_cubic_rotation_between_keys_0_and_1() {
    // Keys 0 (t=0) and 1 (t=0.41666666), dt = 0.41666666:
    //   v0 = (0,0,0,1), b0 = out-tangent of key 0 = (0,0,0,1),
    //   v1 = (0,0,-0.38268346,0.92387956), a1 = in-tangent of key 1 = (0,0,-0.0478909,0.99885267)
    // u = 0.5: h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125; 0.125 dt = 0.052083333
    //   z = 0.5*(-0.38268346) - 0.052083333*(-0.0478909) = -0.19134173 + 0.00249432
    //     = -0.18884741
    //   w = 0.5 + 0.052083333*1 + 0.5*0.92387956 - 0.052083333*0.99885267
    //     = 0.5 + 0.05208333 + 0.46193978 - 0.05202358 = 0.96199953
    //   |p| = sqrt(0.18884741² + 0.96199953²) = sqrt(0.03566335 + 0.92544310) = 0.98036043
    //   p/|p| = (0, 0, -0.1926306, 0.9812713)
    let m = interpolation_test();
    let ch = only_channel(&m, "CubicSpline Rotation");
    close4("u=0.5", sample_channel(ch, 0.208_333_33), q4([0.0, 0.0, -0.192_630_6, 0.981_271_3]), TRIG);
    // On key 1 it is the key's value.
    close4("key 1", sample_channel(ch, ch.times[1]), q4([0.0, 0.0, -0.382_683_46, 0.923_879_56]), EXACT);
}
