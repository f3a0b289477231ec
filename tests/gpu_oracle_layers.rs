//! GPU passes against the CPU oracle for blended, masked and additive layer stacks and for
//! props at sockets (the checks and tolerances of tests/gpu_oracle.rs, in common/oracle.rs).

mod common;

use common::oracle::*;
use glam::Vec3;
use horde::anim::Layer;
use horde::asset::Model;
use horde::passes::dqs::Skinning;
use horde::passes::types::IkInstanceGpu;

#[test]
fn gpu_blend_matches_oracle_builtin_humanoid() {
    let model = load("builtin:humanoid");
    check_cases("builtin:humanoid (blend)", &model, &blend_cases(&model));
}

#[test]
fn gpu_blend_matches_oracle_fox() {
    let model = load("Fox/Fox.glb");
    check_cases("Fox (blend)", &model, &blend_cases(&model));
}

#[test]
fn gpu_blend_matches_oracle_gobot() {
    let model = load("Gobot/Gobot.glb");
    check_cases("Gobot (blend)", &model, &blend_cases(&model));
}

/// Masked and additive stacks: `upper` (the subtree at `upper_root`, without `head_root`'s)
/// and `lower` masks from joint names plus a falloff mask, additive layers against each
/// clip's first key and against another clip's pose, 8-layer stacks, zero-weight layers in
/// the middle, and an additive layer alone on the rest pose.
fn layered_cases(model: &mut Model, root: &str, upper_root: &str, head_root: &str) -> Vec<Case> {
    use horde::asset::mask::MaskDef;
    let skel = model.skeleton.clone();
    if model.mask_index("upper").is_none() {
        for (name, def) in [
            ("lower", MaskDef::subtrees(&[root], &[upper_root])),
            ("upper", MaskDef::subtrees(&[upper_root], &[head_root])),
            ("head", MaskDef::subtrees(&[head_root], &[])),
        ] {
            model.masks.push(def.resolve(&skel, name).unwrap());
        }
    }
    let soft = MaskDef { falloff: vec![0.25, 0.6, 1.0], ..MaskDef::subtrees(&[upper_root], &[]) };
    model.masks.push(soft.resolve(&skel, "soft").unwrap());
    let n = model.clips.len() as u32;
    let first = model.additive.len() as u16;
    for c in 0..n {
        let clip = &model.clips[c as usize];
        model.additive.push(horde::anim::blend::additive_reference(&skel, clip, 0.0, &format!("first{c}")));
    }
    let other = &model.clips[(n as usize - 1).min(1)];
    model.additive.push(horde::anim::blend::additive_reference(&skel, other, other.duration * 0.4, "other"));
    let other_ref = model.additive.len() as u16 - 1;
    let m = |name: &str| model.mask_index(name);
    let l = |clip: u32, frac: f32, weight: f32| {
        let clip = clip % n;
        Layer::new(clip, model.clips[clip as usize].duration * frac, weight)
    };
    let add = |clip: u32, frac: f32, weight: f32| Layer {
        additive: Some(first + (clip % n) as u16),
        ..l(clip, frac, weight)
    };
    let sets = vec![
        vec![
            Layer { mask: m("lower"), ..l(1, 0.3, 1.0) },
            Layer { mask: m("upper"), ..l(0, 0.7, 1.0) },
            Layer { mask: m("head"), ..l(2, 0.2, 1.0) },
        ],
        vec![l(1, 0.6, 0.7), Layer { mask: m("soft"), ..l(0, 0.1, 0.9) }],
        vec![l(1, 0.45, 1.0), add(0, 0.6, 1.0)],
        vec![l(2, 0.15, 1.0), add(1, 0.8, 0.35), Layer { mask: m("upper"), ..add(0, 0.3, 0.8) }],
        vec![l(0, 0.5, 1.0), Layer { additive: Some(other_ref), ..l(0, 0.9, 0.6) }],
        vec![add(1, 0.5, 1.0)],
        vec![
            l(0, 0.05, 0.1),
            Layer { mask: m("lower"), ..l(1, 0.35, 0.2) },
            l(2, 0.65, 0.0),
            Layer { mask: m("upper"), ..l(0, 0.95, 0.4) },
            add(1, 0.2, 0.0),
            Layer { mask: m("soft"), ..l(1, 0.75, 0.6) },
            add(2, 0.4, 0.5),
            Layer { mask: m("head"), ..add(0, 0.85, 1.0) },
        ],
        vec![
            l(1, 0.1, 0.0),
            l(0, 0.2, 0.0),
            l(2, 0.3, 0.5),
            l(1, 0.4, 0.0),
            l(0, 0.5, 0.0),
            l(2, 0.6, 0.0),
            l(1, 0.7, 0.5),
            l(0, 0.8, 0.0),
        ],
    ];
    sets.into_iter()
        .enumerate()
        .map(|(i, layers)| Case { layers, world: world_for(i), ik: IkInstanceGpu::NONE })
        .collect()
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_builtin_humanoid() {
    let mut model = load("builtin:humanoid");
    let mut cases = layered_cases(&mut model, "root", "spine", "neck");
    // The built-in's own action and additive clips on their masks and reference poses.
    let c = |n: &str| model.find_clip(n).unwrap() as u32;
    let (upper, lean) = (model.mask_index("upper"), model.additive_index("lean_left"));
    let breathe = model.additive_index("breathe");
    cases.push(Case {
        layers: vec![
            Layer { mask: model.mask_index("lower"), ..Layer::new(c("walk"), 0.3, 1.0) },
            Layer { mask: upper, ..Layer::new(c("aim"), 1.1, 1.0) },
            Layer { mask: model.mask_index("head"), ..Layer::new(c("look_around"), 2.2, 1.0) },
            Layer { additive: lean, ..Layer::new(c("lean_left"), 0.9, 0.7) },
            Layer { additive: breathe, ..Layer::new(c("breathe"), 1.7, 1.0) },
        ],
        world: world_for(9),
        ik: IkInstanceGpu::NONE,
    });
    check_cases("builtin:humanoid (masks, additive)", &model, &cases);
    check_cases_skinned(common::context(), "builtin:humanoid (masks, additive)", &model, &cases, 1, Skinning::Dqs);
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_fox() {
    let mut model = load("Fox/Fox.glb");
    let cases = layered_cases(&mut model, "b_Root_00", "b_Spine01_02", "b_Neck_04");
    check_cases("Fox (masks, additive)", &model, &cases);
}

#[test]
fn gpu_masked_and_additive_layers_match_oracle_cesium_man() {
    let mut model = load("CesiumMan/CesiumMan.glb");
    let cases = layered_cases(&mut model, "Skeleton_torso_joint_1", "Skeleton_torso_joint_2", "Skeleton_neck_joint_1");
    check_cases("CesiumMan (masks, additive)", &model, &cases);
}

/// Props at sockets: the socket nodes' model matrices and the props' vertices (rigid on
/// their socket's palette entry) against the oracle, on the built-in (its sockets) and on
/// CesiumMan (a node name as the socket, and a scene-style socket with an offset).
#[test]
fn gpu_props_at_sockets_match_oracle() {
    use horde::asset::props::{builtin_prop, socket_at};
    let mut model = load("builtin:humanoid");
    for (prop, socket) in
        [("rifle", "hand.R"), ("hat", "head_top"), ("backpack", "back"), ("box", "carry"), ("sword", "hand.L")]
    {
        model.attach(&builtin_prop(prop).unwrap(), socket).unwrap();
    }
    let mut built = cases(&model);
    built.truncate(40);
    check_cases("builtin:humanoid (props)", &model, &built);
    let mut cesium = load("CesiumMan/CesiumMan.glb");
    cesium.attach(&builtin_prop("sword").unwrap(), "Skeleton_arm_joint_R__3_").unwrap();
    let node = cesium.skeleton.find("Skeleton_neck_joint_2").unwrap();
    cesium.sockets.push(socket_at("crown", node, Vec3::new(0.0, 0.0, 0.15), Vec3::new(-90.0, 0.0, 0.0)));
    cesium.attach(&builtin_prop("hat").unwrap(), "crown").unwrap();
    check_cases("CesiumMan (props)", &cesium, &cases(&cesium));
}
