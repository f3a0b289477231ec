//! Exporter tests: GLB layout, the built-in and a rigid model read back by the `gltf` crate,
//! atomic writes. Morph export: `export_morph_tests.rs`.

use super::*;
use crate::asset::{builtin, Channel, Clip, Material, SkelNode, Skeleton, Transform};
use glam::{Mat4, Quat, Vec2};

fn parse(bytes: &[u8]) -> (gltf::Document, Vec<gltf::buffer::Data>, Vec<gltf::image::Data>) {
    gltf::Gltf::from_slice(bytes).expect("GLB parses");
    gltf::import_slice(bytes).expect("GLB imports")
}

#[test]
fn glb_layout_is_aligned() {
    let b = to_glb_bytes(&builtin::build_humanoid());
    assert_eq!(&b[0..4], b"glTF");
    assert_eq!(u32::from_le_bytes(b[8..12].try_into().unwrap()) as usize, b.len());
    let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    assert_eq!(json_len % 4, 0);
    assert_eq!(b.len() % 4, 0);
    let json: Value = serde_json::from_slice(&b[20..20 + json_len]).unwrap();
    assert_eq!(json["asset"]["version"], "2.0");
    for v in json["bufferViews"].as_array().unwrap() {
        assert!(v.get("byteStride").is_none());
        assert_eq!(v["byteOffset"].as_u64().unwrap() % 4, 0);
    }
}

#[test]
fn builtin_round_trips() {
    let m = builtin::build_humanoid();
    let (doc, buffers, images) = parse(&to_glb_bytes(&m));
    let sk = &m.skeleton;
    assert_eq!(doc.nodes().count(), sk.nodes.len() + 1);
    for (n, s) in doc.nodes().zip(&sk.nodes) {
        assert_eq!(n.name(), Some(s.name.as_str()));
        let (t, r, sc) = n.transform().decomposed();
        assert_eq!(Vec3::from(t), s.rest.translation);
        assert_eq!(Quat::from_array(r), s.rest.rotation);
        assert_eq!(Vec3::from(sc), s.rest.scale);
        for c in n.children() {
            assert_eq!(sk.nodes[c.index()].parent, Some(n.index() as u32));
        }
    }
    let skin = doc.skins().next().unwrap();
    assert_eq!(skin.joints().count(), sk.skins[0].joints.len());
    assert_eq!(skin.skeleton().map(|n| n.index()), Some(0));
    let ibm: Vec<Mat4> = skin
        .reader(|b| Some(&buffers[b.index()]))
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|c| Mat4::from_cols_array_2d(&c))
        .collect();
    for (a, b) in ibm.iter().zip(&sk.skins[0].inverse_bind) {
        assert!(a.abs_diff_eq(*b, 1e-6));
    }
    let mesh_node = doc.nodes().last().unwrap();
    assert!(mesh_node.mesh().is_some() && mesh_node.skin().is_some());
    check_primitive(&m.primitives[0], &mesh_node.mesh().unwrap().primitives().next().unwrap(), &buffers);
    check_clips(&m.clips, &doc, &buffers);
    assert_eq!(images.len(), 1);
    assert_eq!((images[0].width, images[0].height), (256, 256));
    assert_eq!(images[0].pixels, m.textures[0].rgba);
    let mat = doc.materials().next().unwrap();
    assert_eq!(mat.pbr_metallic_roughness().base_color_texture().map(|t| t.texture().index()), Some(0));
}

fn check_primitive(p: &Primitive, g: &gltf::Primitive, buffers: &[gltf::buffer::Data]) {
    let r = g.reader(|b| Some(&buffers[b.index()]));
    let pos: Vec<Vec3> = r.read_positions().unwrap().map(Vec3::from).collect();
    assert_eq!(pos.len(), p.positions.len());
    assert!(pos.iter().zip(&p.positions).all(|(a, b)| a.abs_diff_eq(*b, 1e-6)));
    let nrm: Vec<Vec3> = r.read_normals().unwrap().map(Vec3::from).collect();
    assert!(nrm.iter().zip(&p.normals).all(|(a, b)| a.abs_diff_eq(*b, 1e-6)));
    let uv: Vec<Vec2> = r.read_tex_coords(0).map_or(vec![], |i| i.into_f32().map(Vec2::from).collect());
    assert_eq!(uv.len(), p.uvs.len());
    assert!(uv.iter().zip(&p.uvs).all(|(a, b)| a.abs_diff_eq(*b, 1e-6)));
    let tan: Vec<Vec4> = r.read_tangents().map_or(vec![], |i| i.map(Vec4::from).collect());
    assert_eq!(tan, p.tangents);
    let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx, p.indices);
    if p.skinned {
        let j: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
        let w: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
        for v in 0..p.joints.len() {
            assert_eq!(w[v], p.weights[v][..4]);
            let used = (0..4).filter(|&k| w[v][k] > 0.0);
            assert!(used.clone().all(|k| j[v][k] == p.joints[v][k]));
        }
    }
}

fn check_clips(clips: &[Clip], doc: &gltf::Document, buffers: &[gltf::buffer::Data]) {
    assert_eq!(doc.animations().count(), clips.len());
    for (a, c) in doc.animations().zip(clips) {
        assert_eq!(a.name(), c.name.as_deref());
        assert_eq!(a.channels().count(), c.channels.len());
        for (g, ch) in a.channels().zip(&c.channels) {
            assert_eq!(g.target().node().index(), ch.node as usize);
            let r = g.reader(|b| Some(&buffers[b.index()]));
            let t: Vec<f32> = r.read_inputs().unwrap().collect();
            assert_eq!(t, ch.times);
            let v: Vec<Vec4> = match r.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Translations(i) => i.map(|v| Vec3::from(v).extend(0.0)).collect(),
                gltf::animation::util::ReadOutputs::Scales(i) => i.map(|v| Vec3::from(v).extend(0.0)).collect(),
                gltf::animation::util::ReadOutputs::Rotations(i) => i.into_f32().map(Vec4::from).collect(),
                _ => panic!("morph weights"),
            };
            assert_eq!(v.len(), ch.values.len());
            assert!(v.iter().zip(&ch.values).all(|(a, b)| a.abs_diff_eq(*b, 1e-6)));
            let want = match ch.interpolation {
                Interpolation::Step => gltf::animation::Interpolation::Step,
                Interpolation::Linear => gltf::animation::Interpolation::Linear,
                Interpolation::CubicSpline => gltf::animation::Interpolation::CubicSpline,
            };
            assert_eq!(g.sampler().interpolation(), want);
        }
    }
}

/// An unnamed clip on node 1 with a STEP scale and a CUBICSPLINE rotation channel.
fn step_and_spline_clip() -> Clip {
    let ch = |path, interpolation, times: Vec<f32>, values: Vec<Vec4>| Channel {
        node: 1,
        path,
        interpolation,
        times,
        values,
    };

    Clip {
        name: None,
        duration: 1.0,
        channels: vec![
            ch(
                ChannelPath::Scale,
                Interpolation::Step,
                vec![0.0, 1.0],
                vec![Vec4::new(1.0, 1.0, 1.0, 0.0), Vec4::new(2.0, 2.0, 2.0, 0.0)],
            ),
            ch(
                ChannelPath::Rotation,
                Interpolation::CubicSpline,
                vec![0.0, 1.0],
                vec![Vec4::ZERO, Vec4::W, Vec4::ZERO, Vec4::ZERO, Vec4::W, Vec4::ZERO],
            ),
        ],
        morph_weights: Vec::new(),
    }
}

/// A model with no skin: a rigid box on node 1, an unnamed clip with STEP and
/// CUBICSPLINE channels, a normal texture slot, no textures.
fn rigid_model() -> Model {
    let node = |name: &str, parent, t: Vec3| SkelNode {
        name: name.into(),
        source_node: 0,
        parent,
        rest: Transform { translation: t, rotation: Quat::from_rotation_y(0.3), scale: Vec3::splat(2.0) },
    };
    let skeleton = Skeleton {
        nodes: vec![node("base", None, Vec3::ZERO), node("arm", Some(0), Vec3::Y)],
        skins: vec![],
        palette: vec![PaletteEntry::Rigid { node: 1 }],
    };
    let prim = Primitive {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: vec![Vec3::Z; 3],
        joints: vec![[0; crate::asset::MAX_INFLUENCES]; 3],
        weights: vec![crate::asset::single_weight(); 3],
        indices: vec![0, 1, 2],
        ..Default::default()
    };
    let clip = step_and_spline_clip();
    let mat = Material { normal_texture: None, ..Default::default() };
    Model::new("test".into(), skeleton, vec![clip], vec![prim], vec![mat], vec![], Vec::new())
}

#[test]
fn rigid_model_round_trips() {
    let m = rigid_model();
    let (doc, buffers, _) = parse(&to_glb_bytes(&m));
    assert_eq!(doc.nodes().count(), 2);
    assert_eq!(doc.skins().count(), 0);
    let arm = doc.nodes().nth(1).unwrap();
    assert!(arm.mesh().is_some() && arm.skin().is_none());
    assert_eq!(doc.scenes().next().unwrap().nodes().map(|n| n.index()).collect::<Vec<_>>(), vec![0]);
    check_primitive(&m.primitives[0], &arm.mesh().unwrap().primitives().next().unwrap(), &buffers);
    check_clips(&m.clips, &doc, &buffers);
}

#[test]
fn write_glb_replaces_atomically() {
    let dir = std::env::temp_dir().join(format!("horde_export_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rigid.glb");
    write_glb(&rigid_model(), &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes, to_glb_bytes(&rigid_model()));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left");
    assert!(write_glb(&rigid_model(), &dir.join("missing/x.glb")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
