//! Simulation LOD: agents off screen, or so far that they are only a few pixels tall, steer
//! every N-th frame (staggered, so a crowd's work is spread evenly over the frames) with a
//! coarser neighbour query, and coast on their heading and speed in between. Their position,
//! ground height, blend weights and clip phase still advance every frame at the speed they
//! really move at, so an agent that comes into view has no jump to make: it switches to
//! full-rate steering on the frame it is first seen.
//!
//! The test is the camera frustum widened by a margin, and a projected height, on the CPU
//! (the GPU's cull decides what is drawn; this only decides how often an agent thinks).

use glam::{Mat4, Vec3, Vec4};

/// The scene's settings (`[lod] steer_every`, `steer_far_px`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimLod {
    /// Far and off-screen agents steer every this many frames (1: everyone, every frame).
    pub every: u32,
    /// A visible agent shorter than this on screen (pixels) counts as far.
    pub far_px: f32,
}

impl Default for SimLod {
    fn default() -> Self {
        SimLod { every: 4, far_px: 12.0 }
    }
}

/// Metres an agent's test sphere extends beyond its body's: room for the frames it coasts
/// and for a body (arms, props) wider than the sphere.
const MARGIN_M: f32 = 1.0;
/// Height of the test sphere's centre, and its radius, per metre of agent scale: a 1.8 m
/// humanoid's body fits in a 1 m sphere centred 0.9 m up.
const CENTRE_PER_SCALE: f32 = 0.9;
const RADIUS_PER_SCALE: f32 = 1.0;

/// One frame's view, as the simulation LOD sees it.
#[derive(Clone, Debug)]
pub struct SimView {
    planes: [Vec4; 6],
    eye: Vec3,
    /// Pixels per metre at 1 m distance (`frame::proj_scale`).
    proj_scale: f32,
    lod: SimLod,
}

impl SimView {
    /// The view of `view_proj` (depth in [0, 1]) from `eye`, with `proj_scale` pixels per
    /// metre at unit distance.
    pub fn new(view_proj: Mat4, eye: Vec3, proj_scale: f32, lod: SimLod) -> SimView {
        let planes = crate::passes::cull::frustum_planes(view_proj).map(Vec4::from_array);
        SimView { planes, eye, proj_scale, lod }
    }

    /// Frames between steering updates of a far agent.
    pub fn every(&self) -> u32 {
        self.lod.every.max(1)
    }

    /// Whether an agent standing at `foot` (world) with overall scale `scale` steers at full
    /// rate: it is in (or near) the view and at least `far_px` tall on screen.
    pub fn full_rate(&self, foot: Vec3, scale: f32) -> bool {
        if self.every() == 1 {
            return true;
        }
        let c = foot + Vec3::Y * (CENTRE_PER_SCALE * scale);
        let r = RADIUS_PER_SCALE * scale + MARGIN_M;
        if self.planes.iter().any(|p| p.truncate().dot(c) + p.w < -r) {
            return false;
        }
        let d = (c - self.eye).length().max(1e-3);
        2.0 * RADIUS_PER_SCALE * scale * self.proj_scale / d >= self.lod.far_px
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> SimView {
        let eye = Vec3::new(0.0, 10.0, 0.0);
        let v = Mat4::look_at_rh(eye, Vec3::new(0.0, 4.0, 60.0), Vec3::Y);
        let fov = 24f32.to_radians();
        let p = Mat4::perspective_rh(fov, 16.0 / 9.0, 0.5, 2000.0);
        SimView::new(p * v, eye, crate::frame::proj_scale(fov, 720), SimLod::default())
    }

    #[test]
    fn behind_and_beside_the_camera_is_far_in_view_near_is_full() {
        let v = view();
        assert!(v.full_rate(Vec3::new(0.0, 0.0, 60.0), 1.0), "straight ahead, 60 m");
        assert!(!v.full_rate(Vec3::new(0.0, 0.0, -20.0), 1.0), "behind");
        assert!(!v.full_rate(Vec3::new(200.0, 0.0, 60.0), 1.0), "far off to the side");
        // 12 px for a 2 m sphere at 1693 px/m: about 282 m away.
        assert!(v.full_rate(Vec3::new(0.0, 0.0, 250.0), 1.0));
        assert!(!v.full_rate(Vec3::new(0.0, 0.0, 320.0), 1.0), "in view but a few pixels tall");
    }

    #[test]
    fn every_one_is_always_full_rate() {
        let mut v = view();
        v.lod.every = 1;
        assert!(v.full_rate(Vec3::new(0.0, 0.0, -20.0), 1.0));
    }
}
