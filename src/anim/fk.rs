//! Forward kinematics and palettes. Mirrors shaders/fk.wgsl.

use crate::asset::{Skeleton, Transform};
use glam::Mat4;

/// Model-space matrices of every node: `model[i] = model[parent(i)] * local(i)`, roots take
/// their local matrix. One forward loop, since parents precede children.
pub fn local_to_model(skel: &Skeleton, local: &[Transform], out: &mut [Mat4]) {
    assert_eq!(local.len(), skel.nodes.len());
    assert_eq!(out.len(), skel.nodes.len());
    for (i, n) in skel.nodes.iter().enumerate() {
        let l = local[i].to_mat4();
        out[i] = match n.parent {
            Some(p) => out[p as usize] * l,
            None => l,
        };
    }
}

/// Skinning palette: `world * model[joint] * inverse_bind` per skin joint, `world *
/// model[node]` per rigid mesh node (glTF: the skinned mesh node's own transform is ignored).
pub fn model_to_palette(skel: &Skeleton, model: &[Mat4], world: Mat4, out: &mut [Mat4]) {
    assert_eq!(out.len(), skel.palette.len());
    for (o, &e) in out.iter_mut().zip(&skel.palette) {
        let node = skel.palette_node(e) as usize;
        *o = world * model[node] * skel.palette_inverse_bind(e);
    }
}
