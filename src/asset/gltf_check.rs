//! Checks on the raw glTF JSON before the `gltf` crate validates or reads it: every index
//! into another array in range, the enums the crate would `unwrap`, and `asset.version`.
//!
//! The crate's own validation indexes arrays with unchecked indices (a POSITION accessor
//! index past the end panics in gltf-json's mesh validation) and unwraps enums (an unknown
//! animation target path panics there too; a channel's out-of-range target node panics when
//! the animation is read). So these are checked here first, each error naming the JSON path as
//! the crate's messages do (`meshes[0].primitives[0].attributes.POSITION`).

use gltf::json::validation::Checked;
use gltf::json::{Index, Root};

/// The first problem found, as a message.
pub fn check(root: &Root) -> Result<(), String> {
    check_version(&root.asset.version, "asset.version")?;
    if let Some(v) = &root.asset.min_version {
        check_version(v, "asset.minVersion")?;
    }
    let n = Counts::of(root);
    idx(root.scene, n.scenes, "scene")?;
    for (i, s) in root.scenes.iter().enumerate() {
        for (k, node) in s.nodes.iter().enumerate() {
            idx(Some(*node), n.nodes, &format!("scenes[{i}].nodes[{k}]"))?;
        }
    }
    for (i, node) in root.nodes.iter().enumerate() {
        let p = |f: &str| format!("nodes[{i}].{f}");
        for (k, c) in node.children.iter().flatten().enumerate() {
            idx(Some(*c), n.nodes, &p(&format!("children[{k}]")))?;
        }
        idx(node.mesh, n.meshes, &p("mesh"))?;
        idx(node.skin, n.skins, &p("skin"))?;
        idx(node.camera, n.cameras, &p("camera"))?;
    }
    for (i, s) in root.skins.iter().enumerate() {
        idx(s.inverse_bind_matrices, n.accessors, &format!("skins[{i}].inverseBindMatrices"))?;
        idx(s.skeleton, n.nodes, &format!("skins[{i}].skeleton"))?;
        for (k, j) in s.joints.iter().enumerate() {
            idx(Some(*j), n.nodes, &format!("skins[{i}].joints[{k}]"))?;
        }
    }
    check_meshes(root, &n)?;
    check_accessors(root, &n)?;
    check_animations(root, &n)?;
    check_materials(root, &n)
}

struct Counts {
    scenes: usize,
    nodes: usize,
    meshes: usize,
    skins: usize,
    cameras: usize,
    accessors: usize,
    views: usize,
    buffers: usize,
    materials: usize,
    textures: usize,
    images: usize,
    samplers: usize,
}

impl Counts {
    fn of(r: &Root) -> Counts {
        Counts {
            scenes: r.scenes.len(),
            nodes: r.nodes.len(),
            meshes: r.meshes.len(),
            skins: r.skins.len(),
            cameras: r.cameras.len(),
            accessors: r.accessors.len(),
            views: r.buffer_views.len(),
            buffers: r.buffers.len(),
            materials: r.materials.len(),
            textures: r.textures.len(),
            images: r.images.len(),
            samplers: r.samplers.len(),
        }
    }
}

fn idx<T>(i: Option<Index<T>>, len: usize, path: &str) -> Result<(), String> {
    match i {
        Some(i) if i.value() >= len => Err(format!("{path}: index {} out of range (there are {len})", i.value())),
        _ => Ok(()),
    }
}

/// glTF 2.x only: the major version must be 2 (a minor version above 0 may add features
/// horde ignores, which the spec allows a 2.0 loader to do).
fn check_version(v: &str, path: &str) -> Result<(), String> {
    let major = v.split('.').next().and_then(|m| m.trim().parse::<u32>().ok());
    match major {
        Some(2) => Ok(()),
        Some(m) => Err(format!("{path} is \"{v}\": glTF {m}.x is not supported (horde reads glTF 2.x)")),
        None => Err(format!("{path} \"{v}\" is not a version number like \"2.0\"")),
    }
}

fn check_meshes(root: &Root, n: &Counts) -> Result<(), String> {
    for (i, m) in root.meshes.iter().enumerate() {
        for (k, p) in m.primitives.iter().enumerate() {
            let at = |f: &str| format!("meshes[{i}].primitives[{k}].{f}");
            for (sem, a) in &p.attributes {
                let name = match sem {
                    Checked::Valid(s) => s.to_string(),
                    Checked::Invalid => "(unknown semantic)".into(),
                };
                idx(Some(*a), n.accessors, &at(&format!("attributes.{name}")))?;
            }
            idx(p.indices, n.accessors, &at("indices"))?;
            idx(p.material, n.materials, &at("material"))?;
            for (t, target) in p.targets.iter().flatten().enumerate() {
                for (what, a) in
                    [("POSITION", target.positions), ("NORMAL", target.normals), ("TANGENT", target.tangents)]
                {
                    idx(a, n.accessors, &at(&format!("targets[{t}].{what}")))?;
                }
            }
        }
    }
    Ok(())
}

fn check_accessors(root: &Root, n: &Counts) -> Result<(), String> {
    for (i, a) in root.accessors.iter().enumerate() {
        idx(a.buffer_view, n.views, &format!("accessors[{i}].bufferView"))?;
        if let Some(s) = &a.sparse {
            idx(Some(s.indices.buffer_view), n.views, &format!("accessors[{i}].sparse.indices.bufferView"))?;
            idx(Some(s.values.buffer_view), n.views, &format!("accessors[{i}].sparse.values.bufferView"))?;
        }
    }
    for (i, v) in root.buffer_views.iter().enumerate() {
        idx(Some(v.buffer), n.buffers, &format!("bufferViews[{i}].buffer"))?;
    }
    for (i, im) in root.images.iter().enumerate() {
        idx(im.buffer_view, n.views, &format!("images[{i}].bufferView"))?;
    }
    Ok(())
}

fn check_animations(root: &Root, n: &Counts) -> Result<(), String> {
    for (i, a) in root.animations.iter().enumerate() {
        for (k, c) in a.channels.iter().enumerate() {
            let at = |f: &str| format!("animations[{i}].channels[{k}].{f}");
            idx(Some(c.sampler), a.samplers.len(), &at("sampler"))?;
            idx(Some(c.target.node), n.nodes, &at("target.node"))?;
            if let Checked::Invalid = c.target.path {
                return Err(format!(
                    "{}: unknown value (expected translation, rotation, scale or weights)",
                    at("target.path")
                ));
            }
        }
        for (k, s) in a.samplers.iter().enumerate() {
            idx(Some(s.input), n.accessors, &format!("animations[{i}].samplers[{k}].input"))?;
            idx(Some(s.output), n.accessors, &format!("animations[{i}].samplers[{k}].output"))?;
        }
    }
    Ok(())
}

fn check_materials(root: &Root, n: &Counts) -> Result<(), String> {
    for (i, m) in root.materials.iter().enumerate() {
        let at = |f: &str| format!("materials[{i}].{f}");
        let pbr = &m.pbr_metallic_roughness;
        idx(
            pbr.base_color_texture.as_ref().map(|t| t.index),
            n.textures,
            &at("pbrMetallicRoughness.baseColorTexture"),
        )?;
        let mr = pbr.metallic_roughness_texture.as_ref().map(|t| t.index);
        idx(mr, n.textures, &at("pbrMetallicRoughness.metallicRoughnessTexture"))?;
        idx(m.normal_texture.as_ref().map(|t| t.index), n.textures, &at("normalTexture"))?;
        idx(m.occlusion_texture.as_ref().map(|t| t.index), n.textures, &at("occlusionTexture"))?;
        idx(m.emissive_texture.as_ref().map(|t| t.index), n.textures, &at("emissiveTexture"))?;
    }
    for (i, t) in root.textures.iter().enumerate() {
        idx(Some(t.source), n.images, &format!("textures[{i}].source"))?;
        idx(t.sampler, n.samplers, &format!("textures[{i}].sampler"))?;
    }
    Ok(())
}
