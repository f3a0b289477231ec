//! Animated impostors: the data of a baked atlas and the rules that pick what one impostor
//! shows (its view cells, its phase frame, how a texel decodes). No Vulkan: the impostor draw
//! pass (shaders/impostor.wgsl, passes/impostor.rs) mirrors these functions, and the baker
//! (bake/impostor.rs) writes what they read.
//!
//! # Views and cells
//! A view is a direction `d` from the character's centre towards the camera, in model space
//! (y up): yaw `θ = 2π j / yaws` about +y measured from +z towards +x, pitch `φ` above the
//! horizon: `d = (sin θ cos φ, sin φ, cos θ cos φ)`. Its image plane has up
//! `u = normalize(y − d (d·y))` and right `r = u × d`, so the view with θ = 0, φ = 0 looks down
//! −z with +x to the right and +y up. A cell is `cell × cell` texels over the square
//! `[−radius, radius]²` of that plane about `centre`: texel `(x, y)` (row 0 at the top) covers
//! the point `centre + r (2 (x + ½)/cell − 1) radius + u (1 − 2 (y + ½)/cell) radius`.
//!
//! # Atlas
//! One 2-D image per texel kind, cells in a grid: column `j` (yaw), row
//! `(entry · phases + frame) · pitches + p`. `entry` indexes [`ImpostorAtlas::entries`] (one per
//! baked clip, the rest pose last), `frame` the phase frames `0..phases` of that clip at times
//! `duration · frame / phases`. The rest pose, last, has one frame only (frame 0).
//!
//! # Texels
//! * `albedo`, RGBA8: rgb the surface's base colour (texture × material factor) sRGB-encoded,
//!   a the fraction of the texel the silhouette covers (0..255), so that the filtered
//!   coverage tested against 1/2 traces the silhouette between texels. Texels with nothing in
//!   them are filled from the nearest covered texel (so filtering never pulls in black) and
//!   keep a = 0.
//! * `normal`, RGBA8: rg the model-space shading normal (normal map applied) as
//!   [`oct8_encode`]; b the depth towards the camera, `d · (p − centre)`, mapped from
//!   `[−radius, radius]` to 0..255; a the variety region code of the texel as in a base
//!   texture's alpha (0 none, 64/128/191/255 for regions 1-4, `crowd::variety`).

use glam::{Vec2, Vec3};

/// "No entry": a clip without a baked entry plays the rest pose's.
pub const NO_ENTRY: u32 = u32::MAX;

/// How an atlas is laid out: views, phases and cell size.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpostorLayout {
    /// Yaw steps around the character (views per pitch row), at least 1.
    pub yaws: u32,
    /// Pitch of each row of views, in degrees above the horizon, ascending, within [-89, 89].
    pub pitches: Vec<f32>,
    /// Phase frames per baked clip, at least 1.
    pub phases: u32,
    /// Texels per cell side, at least 4.
    pub cell: u32,
}

impl Default for ImpostorLayout {
    fn default() -> Self {
        ImpostorLayout { yaws: 12, pitches: vec![0.0, 20.0, 40.0], phases: 16, cell: 48 }
    }
}

/// One baked clip (or the rest pose).
#[derive(Clone, Debug, PartialEq)]
pub struct ImpostorEntry {
    /// Label, for reports ("walk", "rest").
    pub name: String,
    /// The model's clip index; None: the rest pose (one frame repeated).
    pub clip: Option<u32>,
    /// Seconds; 0 for the rest pose.
    pub duration: f32,
}

/// A baked impostor atlas of one character.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpostorAtlas {
    pub layout: ImpostorLayout,
    /// The square every cell covers: centre (model space) and half-size.
    pub centre: Vec3,
    pub radius: f32,
    /// The baked clips, the rest pose last.
    pub entries: Vec<ImpostorEntry>,
    /// Texels per row of the atlas images: `yaws · cell`.
    pub width: u32,
    /// Rows: `((entries − 1) · phases + 1) · pitches · cell` (the rest pose has one frame).
    pub height: u32,
    /// `width · height · 4` bytes each (see the module's texel formats).
    pub albedo: Vec<u8>,
    pub normal: Vec<u8>,
}

impl ImpostorLayout {
    /// Phase-frame rows of `entries` entries, the last the one-frame rest pose.
    pub fn frames(&self, entries: usize) -> u64 {
        (entries.max(1) as u64 - 1) * self.phases as u64 + 1
    }

    /// Image width and height for `entries` baked entries (the rest pose last). Saturates
    /// at u32::MAX for absurd layouts (bake::impostor::checked_extent refuses those).
    pub fn extent(&self, entries: usize) -> (u32, u32) {
        let w = self.yaws as u64 * self.cell as u64;
        let h = self.frames(entries) * self.pitches.len() as u64 * self.cell as u64;
        (w.min(u32::MAX as u64) as u32, h.min(u32::MAX as u64) as u32)
    }

    /// The unit direction of view (yaw `j`, pitch row `p`), model space.
    pub fn view_dir(&self, j: u32, p: usize) -> Vec3 {
        let th = std::f32::consts::TAU * j as f32 / self.yaws as f32;
        let ph = self.pitches[p].to_radians();
        Vec3::new(th.sin() * ph.cos(), ph.sin(), th.cos() * ph.cos())
    }

    /// The top-left texel of cell (entry, frame, pitch row `p`, yaw `j`).
    pub fn cell_origin(&self, entry: u32, frame: u32, p: usize, j: u32) -> (u32, u32) {
        let row = (entry * self.phases + frame) * self.pitches.len() as u32 + p as u32;
        (j * self.cell, row * self.cell)
    }
}

/// The image plane of view direction `d`: (right, up), as the module defines them.
pub fn view_basis(d: Vec3) -> (Vec3, Vec3) {
    let mut u = Vec3::Y - d * d.dot(Vec3::Y);
    if u.length_squared() < 1e-12 {
        // Straight above or below: up is -z seen from above (towards the character's back).
        u = Vec3::new(0.0, 0.0, -d.y.signum());
    }
    let u = u.normalize();
    (u.cross(d), u)
}

/// What one impostor shows: the pitch row, the two yaw columns around its view and the
/// weight of the second (the first gets `1 − w`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewBlend {
    pub pitch: usize,
    pub yaw_a: u32,
    pub yaw_b: u32,
    pub w: f32,
}

/// The views of a character seen from model-space direction `d` (towards the camera, any
/// length): the nearest pitch row and the two yaws around `d`'s yaw, linearly weighted.
/// Mirrors `view_blend` in shaders/impostor.wgsl.
pub fn view_blend(layout: &ImpostorLayout, d: Vec3) -> ViewBlend {
    let d = d.normalize_or(Vec3::Z);
    let pitch_deg = d.y.clamp(-1.0, 1.0).asin().to_degrees();
    let mut pitch = 0;
    for (p, &v) in layout.pitches.iter().enumerate() {
        if (v - pitch_deg).abs() < (layout.pitches[pitch] - pitch_deg).abs() {
            pitch = p;
        }
    }
    let mut th = d.x.atan2(d.z);
    if th < 0.0 {
        th += std::f32::consts::TAU;
    }
    let f = th / std::f32::consts::TAU * layout.yaws as f32;
    let a = (f.floor() as u32).min(layout.yaws - 1);
    let w = (f - a as f32).clamp(0.0, 1.0);
    ViewBlend { pitch, yaw_a: a, yaw_b: (a + 1) % layout.yaws, w }
}

/// The phase frame shown at clip time `t` of an entry of `duration` seconds: the nearest of
/// the `phases` frames, the clip looping (frame `phases` is frame 0). Mirrors
/// `phase_frame` in shaders/impostor.wgsl.
pub fn phase_frame(phases: u32, duration: f32, t: f32) -> u32 {
    if duration <= 0.0 || !t.is_finite() {
        return 0;
    }
    let u = (t / duration).rem_euclid(1.0);
    ((u * phases as f32).round() as u32) % phases
}

/// Two unit-range values as 8-bit octahedral coordinates (rg of the normal texel).
pub fn oct8_encode(n: Vec3) -> [u8; 2] {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let mut e = if l1 > 0.0 { Vec2::new(n.x, n.y) / l1 } else { Vec2::ZERO };
    if n.z < 0.0 {
        e = Vec2::new((1.0 - e.y.abs()) * e.x.signum(), (1.0 - e.x.abs()) * e.y.signum());
    }
    let q = |v: f32| ((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u8;
    [q(e.x), q(e.y)]
}

/// Inverse of [`oct8_encode`] on unorm values in [0, 1] (what a sampler returns), as
/// `oct8_decode` in shaders/impostor.wgsl.
pub fn oct8_decode(e: Vec2) -> Vec3 {
    let e = e * 2.0 - Vec2::ONE;
    let mut n = Vec3::new(e.x, e.y, 1.0 - e.x.abs() - e.y.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    n.normalize_or(Vec3::Z)
}

/// Depth towards the camera (`d · (p − centre)`, within ±radius) as the normal texel's b.
pub fn depth_encode(t: f32, radius: f32) -> u8 {
    (((t / radius).clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u8
}

/// Inverse of [`depth_encode`] on a unorm value.
pub fn depth_decode(b: f32, radius: f32) -> f32 {
    (b * 2.0 - 1.0) * radius
}

impl ImpostorAtlas {
    /// Bytes of both images.
    pub fn bytes(&self) -> u64 {
        (self.albedo.len() + self.normal.len()) as u64
    }

    /// The entry that plays the model's clip `clip`, else the rest pose's (the last).
    pub fn entry_of(&self, clip: u32) -> u32 {
        self.entries.iter().position(|e| e.clip == Some(clip)).unwrap_or(self.entries.len().saturating_sub(1)) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_cover_the_circle_and_blend_between_neighbours() {
        let l = ImpostorLayout::default();
        for j in 0..l.yaws {
            for p in 0..l.pitches.len() {
                let d = l.view_dir(j, p);
                let b = view_blend(&l, d);
                assert_eq!(b.pitch, p);
                // Exactly on a view: all its weight (or, at the seam, the next view's at w=1
                // when rounding lands just below).
                let shown = if b.w < 0.5 { b.yaw_a } else { b.yaw_b };
                assert_eq!(shown, j, "view {j} {p}: {b:?}");
                assert!(b.w < 1e-4 || b.w > 1.0 - 1e-4, "{b:?}");
            }
        }
        // Half-way between views 2 and 3.
        let th = std::f32::consts::TAU * 2.5 / l.yaws as f32;
        let b = view_blend(&l, Vec3::new(th.sin(), 0.1, th.cos()));
        assert_eq!((b.yaw_a, b.yaw_b), (2, 3));
        assert!((b.w - 0.5).abs() < 1e-4);
        // The last yaw blends into yaw 0.
        let th = std::f32::consts::TAU * (l.yaws as f32 - 0.25) / l.yaws as f32;
        let b = view_blend(&l, Vec3::new(th.sin(), 0.0, th.cos()));
        assert_eq!((b.yaw_a, b.yaw_b), (l.yaws - 1, 0));
        // From above the highest row, the highest row.
        assert_eq!(view_blend(&l, Vec3::Y).pitch, l.pitches.len() - 1);
    }

    #[test]
    fn basis_is_right_handed_and_upright() {
        let (r, u) = view_basis(Vec3::Z);
        assert!((r - Vec3::X).length() < 1e-6 && (u - Vec3::Y).length() < 1e-6);
        let d = Vec3::new(0.3, 0.5, -0.7).normalize();
        let (r, u) = view_basis(d);
        assert!(r.dot(u).abs() < 1e-6 && r.dot(d).abs() < 1e-6 && u.dot(d).abs() < 1e-6);
        assert!(u.y > 0.0 && (r.cross(u) - d).length() < 1e-5);
        let (r, u) = view_basis(Vec3::Y);
        assert!((r.length() - 1.0).abs() < 1e-6 && (u.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn phase_frames_loop_and_round() {
        assert_eq!(phase_frame(16, 1.0, 0.0), 0);
        assert_eq!(phase_frame(16, 1.0, 1.0 / 16.0), 1);
        assert_eq!(phase_frame(16, 1.0, 0.49 / 16.0), 0);
        assert_eq!(phase_frame(16, 1.0, 0.99), 0);
        assert_eq!(phase_frame(16, 1.0, 1.0), 0);
        assert_eq!(phase_frame(16, 2.0, 1.0), 8);
        assert_eq!(phase_frame(16, 0.0, 3.0), 0);
        assert_eq!(phase_frame(16, 1.0, f32::NAN), 0);
    }

    #[test]
    fn oct8_and_depth_round_trip_within_their_steps() {
        for k in 0..200 {
            let a = k as f32 * 0.7;
            let n = Vec3::new(a.sin() * (a * 0.3).cos(), (a * 0.3).sin(), a.cos() * (a * 0.3).cos()).normalize();
            let e = oct8_encode(n);
            let back = oct8_decode(Vec2::new(e[0] as f32, e[1] as f32) / 255.0);
            // 8-bit octahedral: under 1.5 degrees.
            assert!(n.dot(back) > 1.5f32.to_radians().cos(), "{n} -> {back}");
        }
        for k in -10..=10 {
            let t = k as f32 * 0.1;
            let b = depth_encode(t, 1.0) as f32 / 255.0;
            assert!((depth_decode(b, 1.0) - t).abs() <= 1.0 / 255.0 + 1e-6);
        }
    }
}
