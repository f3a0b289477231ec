//! The built-in humanoid's face (issue 12): a dense mask over the front of the head, two
//! eyeballs, and one sparse morph target per muscle unit ([`UNITS`]). A child of
//! `asset::builtin`.
//!
//! # Geometry
//! The mask is a grid laid on the head piece's smooth surface of revolution (the head's own
//! polygon is recessed up to [`RECESS_M`] under it by [`recess`], so the mask can carry eye
//! sockets and keeps in front of the head). Grid columns are `a` in [-1, 1] (x = a * W(y),
//! W a little inside the head's half-width), rows are heights from [`Y_MIN`] to [`Y_MAX`],
//! 3 mm apart over the eyes, nose and mouth. Each vertex keeps its grid point (x0, y0); its
//! position is
//!
//! `z = smax(head_z(x, y) + relief(x0, y0) + dz, lid_shell(x, y))`, at `(x, y) = (x0, y0) + d`,
//!
//! where the relief (nose, brows, sockets, cheeks, lips, chin) travels with the skin, the
//! offset `(d, dz)` is what a muscle unit adds, and the lid shell is a sphere 1.2 mm outside
//! each eyeball, so eyelids slide over the eye and never through it. The jaw turns the lower
//! face about a hinge behind the mouth. Everything fades to nothing at the mask's border
//! (the border never moves, the mask stays on the head).
//!
//! Slits: along the mouth line the vertices between the corners are duplicated (an upper-lip
//! copy and a lower-lip copy, at the same point at rest: the lips are closed); along each
//! eye line likewise between the eye corners, and there the rest shape opens them (upper lid
//! up, lower lid down), so the eyes are open at rest. A unit's morph target is
//! `place(rest + unit) - place(rest)` over the vertices it moves by more than 1 µm, with normal
//! deltas from the morphed mask's recomputed normals.

use super::Primitive;
use crate::asset::MorphTarget;
use glam::{Quat, Vec2, Vec3};

#[cfg(test)]
#[path = "builtin_face_tests.rs"]
mod tests;
#[path = "builtin_face_units.rs"]
mod units;
pub use units::{Unit, UNITS};

/// Bottom and top of the mask (m).
pub const Y_MIN: f32 = 1.550;
pub const Y_MAX: f32 = 1.715;
/// Eyes: centre height, distance of each centre from the mid-line, eyeball radius, how far
/// the eyeball's front stands out of the head's smooth surface, lid thickness.
pub const EYE_Y: f32 = 1.655;
pub const EYE_X: f32 = 0.034;
pub const EYE_R: f32 = 0.012;
const EYE_OUT: f32 = 0.004;
const LID_T: f32 = 0.0012;
/// Half-width of the eye opening (corner to centre, m), before snapping to grid columns.
const EYE_HALF: f32 = 0.0095;
/// Rest opening of the upper lid above and the lower lid below the eye line (m, at the peak).
const OPEN_UP: f32 = 0.0042;
const OPEN_DOWN: f32 = 0.0030;
/// Mouth line height and half-width (corner x, before snapping to grid columns).
pub const MOUTH_Y: f32 = 1.598;
const MOUTH_HALF: f32 = 0.024;
/// Jaw hinge (m, model space) and the jaw_drop angle (rad).
const HINGE: Vec3 = Vec3::new(0.0, 1.645, 0.0);
const JAW_ANGLE: f32 = 0.17;
/// How deep the head's polygon is pushed in under the mask's middle.
pub const RECESS_M: f32 = 0.012;
/// Grid columns (intervals across).
const COLS: usize = 40;

/// Smooth step from 0 at `e0` to 1 at `e1` (either order).
pub(crate) fn ss(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A compact bump: 1 at (cx, cy), 0 outside the ellipse of radii (rx, ry), smooth.
pub(crate) fn ell(x: f32, y: f32, cx: f32, cy: f32, rx: f32, ry: f32) -> f32 {
    let r2 = ((x - cx) / rx).powi(2) + ((y - cy) / ry).powi(2);
    (1.0 - r2).max(0.0).powi(2)
}

/// Smooth maximum (polynomial, blend width `k`).
fn smax(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.max(b) + h * h * k * 0.25
}

/// The head piece's depth (along Z) and half-width (along X) at height `y`, on its smooth
/// surface (the polygon's rings lie on it; the caps are ellipsoidal).
fn head_radii(y: f32) -> (f32, f32) {
    use super::{HEAD_A, HEAD_CAPS, HEAD_LEN, HEAD_TABLE};
    let t = y - HEAD_A.y;
    let (s, k) = if t < 0.0 {
        (0.0, (1.0 - (t / HEAD_CAPS[0]).powi(2)).max(0.0).sqrt())
    } else if t > HEAD_LEN {
        (1.0, (1.0 - ((t - HEAD_LEN) / HEAD_CAPS[1]).powi(2)).max(0.0).sqrt())
    } else {
        (t / HEAD_LEN, 1.0)
    };
    let tb = &HEAD_TABLE;
    let i = if s < tb[1][0] { 0 } else { 1 };
    let u = ((s - tb[i][0]) / (tb[i + 1][0] - tb[i][0])).clamp(0.0, 1.0);
    let lerp = |c: usize| tb[i][c] + (tb[i + 1][c] - tb[i][c]) * u;
    (lerp(1) * k, lerp(2) * k)
}

/// Z of the head's smooth front surface at (x, y).
pub(crate) fn head_z(x: f32, y: f32) -> f32 {
    let (r1, r2) = head_radii(y);
    super::HEAD_A.z + r1 * (1.0 - (x / r2).powi(2)).max(0.0).sqrt()
}

/// Half-width of the mask at height `y`.
fn half_width(y: f32) -> f32 {
    (0.70 * head_radii(y).1).min(0.066)
}

/// How much of the mask's relief and motion survives at grid point (a, b) (b = 0 at the
/// bottom row, 1 at the top): 1 inside, fading to 0 at the border.
fn border(a: f32, b: f32) -> f32 {
    ss(1.0, 0.80, a.abs()) * ss(0.0, 0.12, b) * ss(1.0, 0.88, b)
}

fn grid_ab(x: f32, y: f32) -> (f32, f32) {
    (x / half_width(y), (y - Y_MIN) / (Y_MAX - Y_MIN))
}

/// Centre of eyeball `s` (0 = left, +X).
pub fn eye_centre(s: usize) -> Vec3 {
    let x = if s == 0 { EYE_X } else { -EYE_X };
    Vec3::new(x, EYE_Y, head_z(EYE_X, EYE_Y) + EYE_OUT - EYE_R)
}

/// The head's dent under the mask (a [`super::Piece`] deformation): points on the front
/// move back by up to [`RECESS_M`], fading to 0 before the mask's border.
pub fn recess(p: Vec3) -> Vec3 {
    if p.z < 0.03 || p.y < Y_MIN - 0.01 || p.y > Y_MAX + 0.01 {
        return p;
    }
    let (a, b) = grid_ab(p.x, p.y.clamp(Y_MIN, Y_MAX));
    let k = ss(1.0, 0.72, a.abs()) * ss(-0.05, 0.2, b) * ss(1.05, 0.8, b);
    p - Vec3::Z * (RECESS_M * k)
}

/// The lid shell over both eyes at (x, y), or far below where neither covers.
fn lid_shell(x: f32, y: f32) -> f32 {
    let rl = EYE_R + LID_T;
    let mut z = -1.0f32;
    for s in 0..2 {
        let c = eye_centre(s);
        let r2 = (x - c.x).powi(2) + (y - c.y).powi(2);
        if r2 < rl * rl {
            z = z.max(c.z + (rl * rl - r2).sqrt());
        }
    }
    z
}

/// Piecewise-linear interpolation in a (key, value) table sorted by key.
fn table(t: &[(f32, f32)], x: f32) -> f32 {
    if x <= t[0].0 {
        return t[0].1;
    }
    for w in t.windows(2) {
        if x <= w[1].0 {
            return w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0);
        }
    }
    t[t.len() - 1].1
}

/// The skin's relief over the head surface at grid point (x0, y0), before the border fade.
fn relief(x0: f32, y0: f32, mouth_half: f32) -> f32 {
    let ax = x0.abs();
    let mut h = 0.0;
    h -= 0.006 * ell(ax, y0, EYE_X, EYE_Y, 0.017, 0.013); // socket
    h += 0.003 * ell(ax, y0, 0.030, EYE_Y + 0.013, 0.030, 0.010); // brow ridge, under the brows
                                                                  // Nose: height and half-width along its length, a rounded cross-section, two wings.
    let nh = table(
        &[(1.607, 0.0), (1.615, 0.009), (1.622, 0.017), (1.628, 0.019), (1.645, 0.012), (1.660, 0.005), (1.676, 0.0)],
        y0,
    );
    let nw = table(&[(1.607, 0.009), (1.624, 0.011), (1.650, 0.0075), (1.676, 0.009)], y0);
    h += nh * (1.0 - (x0 / nw).powi(2)).max(0.0).powi(2);
    h += 0.005 * ell(ax, y0, 0.0115, 1.619, 0.0065, 0.006); // nostril wings
    h += 0.004 * ell(ax, y0, 0.037, 1.624, 0.022, 0.020); // cheeks
    h += 0.003 * ell(x0, y0, 0.0, MOUTH_Y, 0.042, 0.030); // muzzle
    h += 0.0035 * ell(x0, y0, 0.0, MOUTH_Y + 0.0035, mouth_half * 1.05, 0.0060); // upper lip
    h += 0.0045 * ell(x0, y0, 0.0, MOUTH_Y - 0.0045, mouth_half * 0.95, 0.0065); // lower lip
    h += 0.004 * ell(x0, y0, 0.0, 1.566, 0.020, 0.012); // chin
    h
}

/// Where a mask vertex sits on the grid, and which side of a slit it belongs to.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FaceVertex {
    pub x0: f32,
    pub y0: f32,
    /// Above the mouth line, or on it as the upper-lip copy.
    pub mouth_up: bool,
    /// Above the eye line, or on it as the upper-lid copy.
    pub lid_up: bool,
    /// [`border`] at the grid point, and its relief (already faded).
    pub fade: f32,
    pub relief: f32,
}

/// A unit's (or the rest shape's) offset at one vertex: slide on the head surface, move out
/// along z, turn the jaw (rad).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Offset {
    pub d: Vec2,
    pub dz: f32,
    pub jaw: f32,
}

impl std::ops::Add for Offset {
    type Output = Offset;
    fn add(self, o: Offset) -> Offset {
        Offset { d: self.d + o.d, dz: self.dz + o.dz, jaw: self.jaw + o.jaw }
    }
}

/// The grid and where its features landed.
pub(crate) struct Layout {
    pub a: Vec<f32>,
    pub ys: Vec<f32>,
    pub mouth_row: usize,
    pub eye_row: usize,
    /// Corner columns of the mouth (left = larger a) and of the left eye (inner, outer).
    pub mouth_cols: (usize, usize),
    pub eye_cols: (usize, usize),
    /// Corner x of the mouth (> 0) and of the left eye (inner, outer), after snapping.
    pub mouth_half: f32,
    pub eye_x: (f32, f32),
}

impl Layout {
    pub fn new() -> Layout {
        // Columns: symmetric, 1.5x finer in the middle than at the sides.
        let mut a = vec![0.0; COLS + 1];
        for k in 0..=COLS / 2 {
            let u = -1.0 + 2.0 * k as f32 / COLS as f32;
            a[k] = u * (0.75 + 0.25 * u * u);
            a[COLS - k] = -a[k];
        }
        // Rows: 6 mm at the chin and forehead, 3 mm from 1.574 to 1.691 (mouth and eye lines
        // fall on rows).
        let mut ys: Vec<f32> = (0..4).map(|i| Y_MIN + 0.006 * i as f32).collect();
        ys.extend((0..=39).map(|i| 1.574 + 0.003 * i as f32));
        ys.extend((1..=4).map(|i| 1.691 + 0.006 * i as f32));
        let row = |y: f32| ys.iter().position(|&r| (r - y).abs() < 1e-4).expect("feature line on a row");
        let (mouth_row, eye_row) = (row(MOUTH_Y), row(EYE_Y));
        let col = |y: f32, x: f32| {
            let w = half_width(y);
            (0..=COLS).min_by(|&i, &j| (a[i] * w - x).abs().total_cmp(&(a[j] * w - x).abs())).unwrap()
        };
        let m = col(MOUTH_Y, MOUTH_HALF);
        let (ei, eo) = (col(EYE_Y, EYE_X - EYE_HALF), col(EYE_Y, EYE_X + EYE_HALF));
        let (wm, we) = (half_width(MOUTH_Y), half_width(EYE_Y));
        Layout {
            mouth_half: a[m] * wm,
            eye_x: (a[ei] * we, a[eo] * we),
            a,
            ys,
            mouth_row,
            eye_row,
            mouth_cols: (COLS - m, m),
            eye_cols: (ei, eo),
        }
    }

    /// Mouth opening profile at x0: 1 in the middle, 0 at and beyond the corners.
    pub fn mouth_bump(&self, x0: f32) -> f32 {
        (1.0 - (x0 / self.mouth_half).powi(2)).max(0.0).sqrt()
    }

    /// Eye opening profile of the upper (`up`) or lower lid at |x0|: 0 at the corners, 1 at
    /// the peak (a little towards the nose for the upper lid, outwards for the lower).
    pub fn eye_bump(&self, ax: f32, up: bool) -> f32 {
        let t = (ax - self.eye_x.0) / (self.eye_x.1 - self.eye_x.0);
        if t <= 0.0 || t >= 1.0 {
            return 0.0;
        }
        let p = if up { 0.85 } else { 1.15 };
        (std::f32::consts::PI * t.powf(p)).sin().powf(0.8)
    }

    /// Upper-lid rows follow the lid edge over 14 mm above the eye line, lower-lid rows over
    /// 9 mm below it.
    pub fn lid_fall(&self, v: &FaceVertex) -> f32 {
        if v.lid_up {
            1.0 - ss(EYE_Y, EYE_Y + 0.014, v.y0)
        } else {
            ss(EYE_Y - 0.009, EYE_Y, v.y0)
        }
    }

    /// The rest shape's offset: the eyes open.
    pub fn rest(&self, v: &FaceVertex) -> Offset {
        let ax = v.x0.abs();
        let dy = if v.lid_up { OPEN_UP * self.eye_bump(ax, true) } else { -OPEN_DOWN * self.eye_bump(ax, false) };
        Offset { d: Vec2::new(0.0, dy * self.lid_fall(v) * v.fade), ..Offset::default() }
    }

    /// Full rest opening of the left eye at |x0| (upper lid edge to lower lid edge).
    pub fn eye_opening(&self, ax: f32) -> f32 {
        OPEN_UP * self.eye_bump(ax, true) + OPEN_DOWN * self.eye_bump(ax, false)
    }
}

/// Position of a mask vertex under an offset (see the module comment).
pub(crate) fn place(v: &FaceVertex, o: Offset) -> Vec3 {
    let (x, y) = (v.x0 + o.d.x, v.y0 + o.d.y);
    let skin = head_z(x, y) + v.relief + o.dz;
    let p = Vec3::new(x, y, smax(skin, lid_shell(x, y), 0.002));
    if o.jaw != 0.0 {
        HINGE + Quat::from_rotation_x(o.jaw) * (p - HINGE)
    } else {
        p
    }
}

/// The mask: vertices, their grid (u along the face's height, v across) and triangles.
pub(crate) struct Mask {
    pub layout: Layout,
    pub verts: Vec<FaceVertex>,
    /// Local texture coordinates in [0, 1]² (u = up the face, v = across, left at 0).
    pub uv: Vec<Vec2>,
    pub tris: Vec<[u32; 3]>,
    /// (row, column) on a slit -> its lower copy (the grid vertex `row * columns + column`
    /// is the upper one).
    #[cfg_attr(not(test), allow(dead_code))]
    pub lower: std::collections::HashMap<(usize, usize), u32>,
}

impl Mask {
    pub fn new() -> Mask {
        let l = Layout::new();
        let (nc, nr) = (l.a.len(), l.ys.len());
        let mut verts = Vec::new();
        let mut uv = Vec::new();
        let mut push = |a: f32, y: f32, mouth_up: bool, lid_up: bool, dv: f32, verts: &mut Vec<FaceVertex>| {
            let x0 = a * half_width(y);
            let b = (y - Y_MIN) / (Y_MAX - Y_MIN);
            let fade = border(a, b);
            verts.push(FaceVertex { x0, y0: y, mouth_up, lid_up, fade, relief: fade * relief(x0, y, l.mouth_half) });
            uv.push(Vec2::new(b + dv, 0.5 - 0.5 * a));
        };
        for (j, &y) in l.ys.iter().enumerate() {
            for &a in &l.a {
                push(a, y, j >= l.mouth_row, j >= l.eye_row, 0.0, &mut verts);
            }
        }
        // Lower copies: a quarter texel lower (u runs up the face over 128 texels), so that
        // the lips' copies differ in UV and LOD generation treats the mouth as a seam.
        let dv = -0.25 / 128.0;
        let mut lower = std::collections::HashMap::new();
        let (m0, m1) = l.mouth_cols;
        for k in m0 + 1..m1 {
            lower.insert((l.mouth_row, k), verts.len() as u32);
            push(l.a[k], l.ys[l.mouth_row], false, l.mouth_row >= l.eye_row, dv, &mut verts);
        }
        let (e0, e1) = l.eye_cols;
        for k in (e0 + 1..e1).chain(nc - e1..nc - 1 - e0) {
            lower.insert((l.eye_row, k), verts.len() as u32);
            push(l.a[k], l.ys[l.eye_row], true, false, dv, &mut verts);
        }
        // Quads; a row on a slit gives its lower copy to the quads below it. Diagonals mirror
        // at the mid-line, so left and right units are exact mirror images.
        let id = |j: usize, k: usize, top_of_quad: bool| -> u32 {
            match lower.get(&(j, k)) {
                Some(&v) if top_of_quad => v,
                _ => (j * nc + k) as u32,
            }
        };
        let mut tris = Vec::new();
        for j in 0..nr - 1 {
            for k in 0..nc - 1 {
                let (p00, p10) = (id(j, k, false), id(j, k + 1, false));
                let (p01, p11) = (id(j + 1, k, true), id(j + 1, k + 1, true));
                if k < (nc - 1) / 2 {
                    tris.push([p00, p10, p11]);
                    tris.push([p00, p11, p01]);
                } else {
                    tris.push([p00, p10, p01]);
                    tris.push([p10, p11, p01]);
                }
            }
        }
        Mask { layout: l, verts, uv, tris, lower }
    }

    /// Positions under a per-vertex offset (the rest shape's offset included by the caller).
    pub fn positions(&self, off: impl Fn(&FaceVertex) -> Offset) -> Vec<Vec3> {
        self.verts.iter().map(|v| place(v, off(v))).collect()
    }

    /// Area-weighted normals of the mask, blended into the head surface's normal at the
    /// border so that the mask's edge shades like the head beneath it.
    pub fn normals(&self, pos: &[Vec3]) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; pos.len()];
        for t in &self.tris {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            let f = (b - a).cross(c - a);
            t.iter().for_each(|&i| n[i as usize] += f);
        }
        let e = 1e-4;
        self.verts
            .iter()
            .zip(n)
            .map(|(v, n)| {
                let (x, y) = (v.x0, v.y0);
                let gx = (head_z(x + e, y) - head_z(x - e, y)) / (2.0 * e);
                let gy = (head_z(x, y + e) - head_z(x, y - e)) / (2.0 * e);
                let head = Vec3::new(-gx, -gy, 1.0).normalize();
                let k = ss(0.0, 0.35, v.fade);
                (head * (1.0 - k) + n.normalize_or_zero() * k).normalize()
            })
            .collect()
    }

    /// The rest positions.
    pub fn rest(&self) -> Vec<Vec3> {
        self.positions(|v| self.layout.rest(v))
    }

    /// One morph target per unit (vertex ids offset by `base`), in [`UNITS`] order.
    pub fn morphs(&self, base: u32) -> Vec<MorphTarget> {
        let rest = self.rest();
        let rest_n = self.normals(&rest);
        Unit::ALL
            .iter()
            .map(|&u| {
                let pos = self.positions(|v| self.layout.rest(v) + units::offset(u, v, &self.layout));
                let nrm = self.normals(&pos);
                let mut t = MorphTarget { name: u.name().into(), ..MorphTarget::default() };
                for (i, (p, r)) in pos.iter().zip(&rest).enumerate() {
                    if (*p - *r).length() > 1e-6 {
                        t.vertices.push(base + i as u32);
                        t.positions.push(*p - *r);
                        t.normals.push(nrm[i] - rest_n[i]);
                    }
                }
                t
            })
            .collect()
    }
}

/// Rows of the grid (for the bake's height fade, which the face does not use).
pub(crate) fn rows() -> usize {
    Layout::new().ys.len()
}

/// Append the mask to `prim` (all on `joint`), texture rectangle `rect`, and set the
/// primitive's morph targets to the face's units.
pub(crate) fn emit(prim: &mut Primitive, rect: [f32; 4], joint: u16) {
    let mask = Mask::new();
    let base = prim.positions.len() as u32;
    let pos = mask.rest();
    let nrm = mask.normals(&pos);
    let [u0, v0, u1, v1] = rect;
    let (j, w) = crate::asset::pack_influences(&[(joint, 1.0)], joint);
    for i in 0..pos.len() {
        prim.positions.push(pos[i]);
        prim.normals.push(nrm[i]);
        let t = mask.uv[i];
        prim.uvs.push(Vec2::new(u0 + (u1 - u0) * t.x, v0 + (v1 - v0) * t.y));
        prim.joints.push(j);
        prim.weights.push(w);
    }
    prim.indices.extend(mask.tris.iter().flatten().map(|&i| base + i));
    prim.morphs = mask.morphs(base);
    prim.morph_weights = vec![0.0; prim.morphs.len()];
}

/// Give vertices that tangent generation split off (`file_vertex[i] = original`) the
/// morph deltas of their originals, keeping each target's vertex list ascending.
pub(crate) fn follow_splits(prim: &mut Primitive, before: usize) {
    if prim.file_vertex.len() <= before {
        return;
    }
    for t in &mut prim.morphs {
        for i in before..prim.file_vertex.len() {
            let o = prim.file_vertex[i];
            if let Ok(k) = t.vertices.binary_search(&o) {
                let (p, n) = (t.positions[k], t.normals[k]);
                t.vertices.push(i as u32);
                t.positions.push(p);
                t.normals.push(n);
            }
        }
    }
}

/// Colour of the face mask at local (u up the face, v across), and whether it is brow hair.
pub(crate) fn paint(u: f32, v: f32) -> ([u8; 3], bool) {
    const SKIN: [u8; 3] = [224, 172, 138];
    const LIP: [u8; 3] = [186, 104, 98];
    const BROW: [u8; 3] = [58, 38, 24];
    let y = Y_MIN + u * (Y_MAX - Y_MIN);
    let x = (1.0 - 2.0 * v) * half_width(y);
    let ax = x.abs();
    // Brows: an arched band over each eye, thinning outwards.
    let arch = EYE_Y + 0.0165 + 0.0035 * (1.0 - ((ax - 0.030) / 0.022).powi(2)).max(0.0);
    let thick = 0.0030 * (1.0 - ss(0.030, 0.054, ax)) + 0.0012;
    // Coverage with a 1 mm soft edge, so the texels blend instead of stepping.
    let brow = ss(thick + 0.0005, thick - 0.0005, (y - arch).abs()) * ss(0.011, 0.014, ax) * ss(0.057, 0.052, ax);
    let mix = |a: [u8; 3], b: [u8; 3], k: f32| [0, 1, 2].map(|i| (a[i] as f32 + (b[i] as f32 - a[i] as f32) * k) as u8);
    // Lips: the upper with a cupid's bow, the lower fuller; the line between them darker.
    let mh = 0.0245;
    let q = (1.0 - (x / mh).powi(2)).max(0.0);
    let up = 0.0050 * q.powf(0.45) - 0.0010 * (-(x / 0.004).powi(2)).exp();
    let down = 0.0062 * q.powf(0.6);
    let edge = if y >= MOUTH_Y { up - (y - MOUTH_Y) } else { down - (MOUTH_Y - y) };
    let lip = ss(-0.0005, 0.0005, edge) * ss(mh, mh - 0.002, ax);
    let line = ss(0.0012, 0.0004, (y - MOUTH_Y).abs()) * ss(mh, mh - 0.003, ax);
    // A little colour on the cheeks.
    let blush = ell(ax, y, 0.040, 1.622, 0.018, 0.014);
    let c = [SKIN[0] as f32 + 8.0 * blush, SKIN[1] as f32 - 14.0 * blush, SKIN[2] as f32 - 10.0 * blush];
    let skin = c.map(|x| x.clamp(0.0, 255.0) as u8);
    let c = mix(mix(mix(skin, LIP, lip), shade(LIP, 0.65), line * 0.8), BROW, brow);
    (c, brow > 0.5)
}

fn shade(c: [u8; 3], k: f32) -> [u8; 3] {
    c.map(|v| (v as f32 * k).clamp(0.0, 255.0) as u8)
}

/// Eyeball colour at local (u around, v from the back pole to the front pole).
pub(crate) fn eye_paint(_u: f32, v: f32) -> [u8; 3] {
    if v > 0.95 {
        [18, 16, 16]
    } else if v > 0.86 {
        [82, 58, 36]
    } else if v > 0.85 {
        [40, 30, 22]
    } else {
        [236, 232, 226]
    }
}

/// Whether a point of the head piece's texture (local u around from the back, v along from
/// the chin pole) lies under the mask deep enough to be painted as the dark inside of the
/// face (seen only through the open mouth and eye slits).
pub(crate) fn head_is_inside(u: f32, v: f32) -> bool {
    // Approximate height from the ring layout (v = (ring + 1) / 16, body rings 2 cm apart).
    let y = 1.50 + 0.32 * v;
    let (_, r2) = head_radii(y);
    let x = r2 * (std::f32::consts::TAU * (u - 0.5)).sin();
    if !(Y_MIN..=Y_MAX).contains(&y) || (u - 0.5).abs() > 0.25 {
        return false;
    }
    let p = recess(Vec3::new(x, y, 0.1));
    p.z < 0.1 - 0.5 * RECESS_M
}
