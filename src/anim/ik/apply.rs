//! Applying IK overrides to a sampled local pose: the CPU half of what the FK pass does
//! (shaders/fk.wgsl `apply_ik`). The overrides come from the CPU solvers, one frame ahead.

use crate::asset::Transform;
use crate::passes::types::IkInstanceGpu;
use glam::{Quat, Vec3, Vec4};

/// Blend `to` into `from` by `w` on the shorter arc, normalised (nlerp); mirrors `blend_rot`
/// in shaders/fk.wgsl.
pub fn blend_rotation(from: Quat, to: Quat, w: f32) -> Quat {
    let a = Vec4::from(from);
    let mut b = Vec4::from(to);
    if a.dot(b) < 0.0 {
        b = -b;
    }
    let r = a + (b - a) * w;
    if r.length_squared() > 0.0 {
        Quat::from_vec4(r.normalize())
    } else {
        from
    }
}

/// Apply `ik` to `local` (one transform per skeleton node), in place: the pelvis offset,
/// then each entry's rotation blended by its weight. Entries naming nodes out of range are
/// ignored (the GPU does the same).
pub fn apply_overrides(local: &mut [Transform], ik: &IkInstanceGpu) {
    if ik.count == 0 {
        return;
    }
    if let Some(p) = local.get_mut(ik.pelvis_node as usize) {
        p.translation += Vec3::new(ik.pelvis_offset[0], ik.pelvis_offset[1], ik.pelvis_offset[2]);
    }
    for e in ik.entries.iter().take(ik.count as usize) {
        if let Some(t) = local.get_mut(e.node as usize) {
            t.rotation = blend_rotation(t.rotation, Quat::from_array(e.rotation), e.weight);
        }
    }
}
