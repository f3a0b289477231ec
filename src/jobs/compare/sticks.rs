//! A stick figure of a skeleton, as a [`Model`] the renderer draws: one thin box per bone
//! (joint to parent joint), every vertex skinned wholly to the parent joint, so a motion
//! capture with no mesh (a BVH file) can be shown posed by its own clips. Bones on the
//! character's left are blue, on its right red, the rest grey.

use crate::asset::rig::{self, RigMap};
use crate::asset::{single_weight, Material, Model, Primitive, Skeleton};
use crate::retarget::rest_model;
use glam::{Mat4, Vec2, Vec3, Vec4};

const COLOURS: [[f32; 3]; 3] = [[0.72, 0.72, 0.7], [0.2, 0.42, 0.9], [0.88, 0.25, 0.2]];

/// Which side bone `node` is on: 0 centre, 1 left, 2 right (by the mapped shoulders, upper
/// arms and thighs above it).
fn side(skel: &Skeleton, map: &RigMap, node: u32) -> usize {
    let roots = |s: usize| {
        [rig::SHOULDER, rig::UPPER_ARM, rig::THIGH].into_iter().filter_map(move |b| map.get(rig::side_base(s) + b))
    };
    let mut at = Some(node);
    while let Some(n) = at {
        for s in 0..2 {
            if roots(s).any(|r| r == n) {
                return s + 1;
            }
        }
        at = skel.nodes[n as usize].parent;
    }
    0
}

/// A box from `a` to `b`, `thick` across, its vertices (and normals) taken through `inv`
/// into the joint's bind space.
fn push_box(p: &mut Primitive, a: Vec3, b: Vec3, thick: f32, inv: Mat4, joint: u16) {
    let d = (b - a).normalize();
    let (u, v) = d.any_orthonormal_pair();
    let (u, v) = (u * thick * 0.5, v * thick * 0.5);
    let ring = |end: Vec3| [end + u + v, end - u + v, end - u - v, end + u - v];
    let (ra, rb) = (ring(a), ring(b));
    // Four sides, each a quad with its own normal, and the two end caps.
    let mut quads: Vec<([Vec3; 4], Vec3)> = (0..4)
        .map(|k| {
            let l = (k + 1) % 4;
            ([ra[k], ra[l], rb[l], rb[k]], ((ra[k] + ra[l]) * 0.5 - a).normalize())
        })
        .collect();
    quads.push((rb, d));
    quads.push((ra, -d));
    let (j, _) = crate::asset::pack_influences(&[(joint, 1.0)], joint);
    for (q, n) in quads {
        let n_bind = inv.transform_vector3(n).normalize_or(n);
        let base = p.positions.len() as u32;
        // Wind counter-clockwise seen from outside (along the normal).
        let flip = (q[1] - q[0]).cross(q[2] - q[0]).dot(n) < 0.0;
        for c in q {
            p.positions.push(inv.transform_point3(c));
            p.normals.push(n_bind);
            p.tangents.push(n_bind.any_orthonormal_vector().extend(1.0));
            p.uvs.push(Vec2::ZERO);
            p.joints.push(j);
            p.weights.push(single_weight());
        }
        let tri: [u32; 6] = if flip { [0, 2, 1, 0, 3, 2] } else { [0, 1, 2, 0, 2, 3] };
        p.indices.extend(tri.iter().map(|i| base + i));
    }
}

/// The stick figure of `model` (its skeleton, skins and clips; no mesh of its own needed):
/// a box `thick` model units across per bone between two skin joints.
pub fn stick_figure(model: &Model, map: &RigMap, thick: f32) -> Model {
    let skel = &model.skeleton;
    let rest = rest_model(model);
    let joints = skel.joint_mask();
    let palette_of = |n: u32| skel.palette.iter().position(|&e| skel.palette_node(e) == n);
    let mut prims: Vec<Primitive> =
        (0..3).map(|_| Primitive { skinned: true, source_node: 0, ..Default::default() }).collect();
    for (i, node) in skel.nodes.iter().enumerate() {
        let Some(par) = node.parent.filter(|&p| joints[i] && joints[p as usize]) else { continue };
        let Some(e) = palette_of(par) else { continue };
        let (a, b) = (rest[par as usize].w_axis.truncate(), rest[i].w_axis.truncate());
        if a.distance(b) < thick * 0.25 {
            continue;
        }
        // Bind space of the parent's palette entry: model space at rest through global * ibm.
        let bind = rest[par as usize] * skel.palette_inverse_bind(skel.palette[e]);
        let p = &mut prims[side(skel, map, i as u32)];
        p.material = side(skel, map, i as u32);
        push_box(p, a, b, thick, bind.inverse(), e as u16);
    }
    for (k, p) in prims.iter_mut().enumerate() {
        p.material = k;
        p.attributes = vec!["(built by code: a stick figure of the skeleton)".into()];
    }
    prims.retain(|p| !p.indices.is_empty());
    let materials = ["centre", "left", "right"]
        .iter()
        .zip(COLOURS)
        .map(|(n, c)| Material {
            name: format!("stick {n}"),
            base_color: Vec4::new(c[0], c[1], c[2], 1.0),
            ..Material::default()
        })
        .collect();
    let mut m = Model::new(
        format!("{} (stick figure)", model.source),
        skel.clone(),
        model.clips.clone(),
        prims,
        materials,
        Vec::new(),
        Vec::new(),
    );
    m.notes = model.notes.clone();
    m
}
