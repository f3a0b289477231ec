//! Host structs against the WGSL structs: size and every member offset as naga computed them
//! in build.rs, so the two sides cannot drift.

use horde::passes::shader_layouts::LAYOUTS;
use horde::passes::types::*;
use std::mem::{offset_of, size_of};

macro_rules! host_layout {
    ($t:ty { $($f:ident),* }) => {
        (size_of::<$t>() as u32, vec![$((stringify!($f), offset_of!($t, $f) as u32)),*])
    };
}

fn check(wgsl_name: &str, host: (u32, Vec<(&str, u32)>)) {
    let found: Vec<_> = LAYOUTS.iter().filter(|l| l.1 == wgsl_name).collect();
    assert!(!found.is_empty(), "struct {wgsl_name} not found in any shader");
    for (pass, name, size, members) in found {
        assert_eq!(*size, host.0, "{pass}.wgsl {name}: WGSL size {size}, host size {}", host.0);
        let wgsl: Vec<(&str, u32)> = members.to_vec();
        assert_eq!(wgsl, host.1, "{pass}.wgsl {name}: member offsets differ (WGSL vs host)");
    }
}

#[test]
fn frame_matches_wgsl() {
    check(
        "Frame",
        host_layout!(FrameGpu {
            view_proj,
            camera_pos,
            light_dir,
            light_color,
            ambient,
            instance_count,
            node_count,
            palette_count,
            vertex_count,
            clip_count,
            shading,
            prim_count,
            max_instances,
            planes,
            lod_px,
            bounds,
            lod_vertex_offset,
            lod_vertex_count,
            proj_scale,
            pool_capacity,
            cull_flags,
            frame_index,
            anim_every,
            instance_base,
            explicit_from,
            lod_radius,
            impostor_px
        }),
    );
}

#[test]
fn visible_matches_wgsl() {
    check("Visible", host_layout!(VisibleGpu { instance, lod, skinned_base, _pad }));
}

#[test]
fn lod_params_matches_wgsl() {
    check("LodParams", host_layout!(LodParamsGpu { lod, morph_targets, morph_vertex_base, _pad }));
}

#[test]
fn instance_matches_wgsl() {
    check(
        "Instance",
        host_layout!(InstanceGpu {
            world,
            tint,
            layers,
            ik,
            normal_layers,
            layer_count,
            props,
            regions,
            morph_first,
            morph_count,
            _morph_pad
        }),
    );
}

#[test]
fn layer_matches_wgsl() {
    check("Layer", host_layout!(LayerGpu { clip, time, weight, flags }));
}

/// shaders/sample.wgsl reads a layer as one vec4 of the instance buffer: `INSTANCE_VEC4S`
/// and `INSTANCE_LAYERS_VEC4` there.
#[test]
fn the_sample_pass_finds_the_layers_where_they_are() {
    assert_eq!(std::mem::size_of::<InstanceGpu>(), 17 * 16);
    assert_eq!(std::mem::offset_of!(InstanceGpu, layers), 5 * 16);
    assert_eq!(std::mem::size_of::<LayerGpu>(), 16);
}

#[test]
fn skin_vertex_matches_wgsl() {
    check(
        "SkinVertex",
        host_layout!(SkinVertexGpu { px, py, pz, normal, tangent, joints01, joints23, w0, w1, w2, w3 }),
    );
}

#[test]
fn explicit_structs_match_wgsl() {
    use horde::passes::explicit::{ExplicitHeaderGpu, VaClipGpu};
    check("VaClip", host_layout!(VaClipGpu { lod_offset, bmin, step, frames, baked, words, _pad1 }));
    check("ExplicitHeader", host_layout!(ExplicitHeaderGpu { oa, fa, ob, fb, bmin_a, step_a, bmin_b, step_b }));
}

#[test]
fn extra_influences_match_wgsl() {
    check("ExtraInfluences", host_layout!(ExtraInfluencesGpu { w3, joints45, joints67, w4, w5, w6, w7, _pad }));
}

#[test]
fn skinned_vertex_matches_wgsl() {
    check("SkinnedVertex", host_layout!(SkinnedVertexGpu { px, py, pz, normal, tangent }));
}

#[test]
fn material_matches_wgsl() {
    check("Material", host_layout!(MaterialGpu { base_color, normal_scale, has_normal_map, prop_bit, regions }));
}

#[test]
fn octahedral_round_trip() {
    // The host encoder (bind-pose vertices) and decoder (tests) against each other:
    // snorm16 octahedral error is below 0.01 degrees.
    for i in 0..2000 {
        let a = i as f32 * 0.7;
        let b = (i as f32 * 0.3141).sin();
        let n = glam::Vec3::new(a.cos() * (1.0 - b * b).sqrt(), b, a.sin() * (1.0 - b * b).sqrt()).normalize();
        let d = oct_decode(oct_encode(n));
        assert!(d.dot(n) > 0.99999, "{n:?} -> {d:?}");
    }
}

#[test]
fn ik_entry_matches_wgsl() {
    check("IkEntry", host_layout!(IkEntryGpu { node, weight, _pad0, _pad1, rotation }));
}

#[test]
fn ik_instance_matches_wgsl() {
    check("IkInstance", host_layout!(IkInstanceGpu { count, pelvis_node, _pad0, _pad1, pelvis_offset, entries }));
}

#[test]
fn morph_structs_match_wgsl() {
    check("MorphActive", host_layout!(MorphActiveGpu { target_index, weight }));
    check("MorphDelta", host_layout!(MorphDeltaGpu { px, py, pz, nx, ny, nz, tx, ty, tz }));
}

#[test]
fn impostor_structs_match_wgsl() {
    use horde::passes::impostor::{ImpostorClipGpu, ImpostorParamsGpu};
    check(
        "ImpostorParams",
        host_layout!(ImpostorParamsGpu { centre, yaws, pitch_count, phases, cell, size, rest_entry, _pad, pitches }),
    );
    check("ImpostorClip", host_layout!(ImpostorClipGpu { entry, duration }));
}
