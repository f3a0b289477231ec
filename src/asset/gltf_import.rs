//! glTF 2.0 import: a `.glb` or `.gltf` file into a [`Model`].
//!
//! The `gltf` crate parses and validates the JSON (indices in range and so on), but its
//! accessor readers trust byte offsets (out-of-range data trips `debug_assert`s or slice
//! panics), so every accessor is decoded here with explicit bounds checks instead. Malformed
//! input must give an [`AssetError`], never a panic.

use super::{
    tangents, AssetError, Channel, ChannelPath, Clip, Interpolation, Joints, Material, Model, PaletteEntry, Primitive,
    Result, SkelNode, Skeleton, Skin, Texture, Transform, Weights, MAX_INFLUENCES, MAX_NODES, MAX_PALETTE,
    MAX_VERTICES,
};
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use std::collections::HashMap;
use std::path::Path;

#[path = "gltf_accessor.rs"]
mod accessor;
#[path = "gltf_extras.rs"]
mod extras;
#[path = "gltf_morph.rs"]
mod morph;

/// Upper bound on one accessor's element count: far above any legal model (MAX_VERTICES) but
/// low enough that a lying `count` on a view-less accessor cannot make us allocate gigabytes.
const MAX_ACCESSOR_COUNT: usize = 1 << 24;

/// Import a glTF 2.0 file (binary or JSON with embedded or external buffers).
pub fn import(path: &Path) -> Result<Model> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io { path: path.to_path_buf(), source })?;
    import_bytes(path, &bytes)
}

/// Import a glTF file's bytes; `path` names it in errors and locates external files. Without
/// the panic guard of [`crate::asset::load`], so that fuzzing sees any panic that is left.
pub fn import_bytes(path: &Path, bytes: &[u8]) -> Result<Model> {
    let (doc, blob) = parse(path, bytes)?;
    check_uris(path, &doc)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&doc, Some(base), blob)
        .map_err(|e| AssetError::invalid(path, format!("cannot load buffers: {e}")))?;
    let cx = Ctx { path, doc: &doc, buffers: &buffers, base };
    let model = cx.build()?;
    model.validate()?;
    Ok(model)
}

/// Parse and validate the document. Required extensions are checked before the crate's own
/// validation so the error names the extension rather than a generic "unsupported".
fn parse(path: &Path, bytes: &[u8]) -> Result<(gltf::Document, Option<Vec<u8>>)> {
    check_glb_header(path, bytes)?;
    let g = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| AssetError::invalid(path, format!("not a valid glTF file: {e}")))?;
    if let Some(ext) = g.document.extensions_required().next() {
        let msg = format!("requires extension {ext}, which horde does not support");
        return Err(AssetError::invalid(path, msg));
    }
    super::gltf_check::check(g.document.as_json())
        .map_err(|m| AssetError::invalid(path, format!("invalid glTF: {m}")))?;
    let blob = g.blob;
    let doc = gltf::Document::from_json(g.document.into_json())
        .map_err(|e| AssetError::invalid(path, e.to_string().trim_end_matches([';', ' ']).to_string()))?;
    Ok((doc, blob))
}

/// The crate subtracts 12 from the header's length field unchecked (an overflow panic for a
/// forged header), and a short file deserves a clearer message than a chunk-length error.
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<()> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    if bytes.len() < 20 {
        let msg = format!("truncated GLB: {} bytes, shorter than its headers", bytes.len());
        return Err(AssetError::invalid(path, msg));
    }
    let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    if declared < 20 {
        return Err(AssetError::invalid(path, format!("GLB header length {declared} is too small")));
    }
    if declared > bytes.len() {
        let msg = format!("truncated GLB: header says {declared} bytes, file has {}", bytes.len());
        return Err(AssetError::invalid(path, msg));
    }
    Ok(())
}

/// The crate `unwrap`s the percent-decoding of relative URIs: reject undecodable ones first.
fn check_uris(path: &Path, doc: &gltf::Document) -> Result<()> {
    let json = doc.as_json();
    let buffers = json.buffers.iter().filter_map(|b| b.uri.as_deref());
    let images = json.images.iter().filter_map(|i| i.uri.as_deref());
    for uri in buffers.chain(images) {
        if !uri.contains(':') && percent_decode(uri).is_none() {
            return Err(AssetError::invalid(path, format!("URI '{uri}' is not valid percent-encoded UTF-8")));
        }
    }
    Ok(())
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Everything the readers need: the document, its loaded buffers, where the file lives.
struct Ctx<'a> {
    path: &'a Path,
    doc: &'a gltf::Document,
    buffers: &'a [gltf::buffer::Data],
    base: &'a Path,
}

/// How a mesh node's primitives reach the palette.
#[derive(Clone, Copy)]
enum Binding {
    /// Skinned: file joint index + `base`; `joints` is the skin's joint count.
    Skin { base: u16, joints: usize },
    /// Rigid: every vertex on this one palette entry.
    Rigid(u16),
}

/// Skins and palette, plus how each mesh node (by file index) binds to them.
struct SkinSetup {
    skins: Vec<Skin>,
    palette: Vec<PaletteEntry>,
    bindings: HashMap<usize, Binding>,
}

impl<'a> Ctx<'a> {
    /// An error about this file.
    fn err(&self, msg: impl Into<String>) -> AssetError {
        AssetError::invalid(self.path, msg)
    }

    fn build(&self) -> Result<Model> {
        let scene = self.doc.default_scene().or_else(|| self.doc.scenes().next());
        let scene = scene.ok_or_else(|| self.err("the file has no scene"))?;
        let (nodes, map) = self.skeleton_nodes(&scene)?;
        // Nodes that are another node's MSFT_lod level are drawn as that LOD, not on their own.
        let lod_ids = self.lod_ids();
        let is_lod: std::collections::HashSet<usize> = lod_ids.values().flatten().copied().collect();
        // Mesh nodes in skeleton order, so primitives and rigid entries follow the hierarchy.
        let mesh_nodes: Vec<gltf::Node> = nodes
            .iter()
            .map(|n| self.doc.nodes().nth(n.source_node).expect("validated node index"))
            .filter(|n| n.mesh().is_some() && !is_lod.contains(&n.index()))
            .collect();
        let setup = self.skins(&mesh_nodes, &map)?;
        let (mut materials, textures) = self.materials()?;
        let primitives = self.primitives(&mesh_nodes, &setup, materials.len())?;
        let lods = self.authored_lods(&mesh_nodes, &lod_ids, &setup, materials.len(), primitives.len())?;
        if materials.is_empty() || primitives.iter().any(|p| p.material == materials.len()) {
            materials.push(Material::default());
        }
        let clips = self.doc.animations().map(|a| self.clip(&a, &map)).collect::<Result<_>>()?;
        let skeleton = Skeleton { nodes, skins: setup.skins, palette: setup.palette };
        let source = self.path.display().to_string();
        Ok(Model::new(source, skeleton, clips, primitives, materials, textures, lods))
    }

    /// All nodes of the scene, depth-first pre-order (parent before child), and the map from
    /// file node index to skeleton index (`None`: not in the scene). An explicit stack, so a
    /// deep chain cannot overflow ours; a node reached twice (a DAG or cycle) is an error.
    fn skeleton_nodes(&self, scene: &gltf::Scene) -> Result<(Vec<SkelNode>, Vec<Option<u32>>)> {
        let mut map = vec![None; self.doc.nodes().len()];
        let mut nodes = Vec::new();
        let mut stack: Vec<(gltf::Node, Option<u32>)> = scene.nodes().map(|n| (n, None)).collect();
        stack.reverse();
        while let Some((n, parent)) = stack.pop() {
            if map[n.index()].is_some() {
                let msg = format!(
                    "node {} is reached twice from scene {} (node hierarchies must be trees)",
                    n.index(),
                    scene.index()
                );
                return Err(self.err(msg));
            }
            if nodes.len() == MAX_NODES {
                return Err(self.err(format!("scene has more than {MAX_NODES} nodes (the runtime limit)")));
            }
            let me = nodes.len() as u32;
            map[n.index()] = Some(me);
            let name = n.name().filter(|s| !s.is_empty()).map(String::from);
            let name = name.unwrap_or_else(|| format!("node{}", n.index()));
            nodes.push(SkelNode { name, source_node: n.index(), parent, rest: self.rest(&n)? });
            let kids: Vec<_> = n.children().collect();
            stack.extend(kids.into_iter().rev().map(|c| (c, Some(me))));
        }
        Ok((nodes, map))
    }

    /// A node's local TRS; a `matrix` is decomposed (glTF requires it to be decomposable).
    fn rest(&self, n: &gltf::Node) -> Result<Transform> {
        let (t, r, s) = match n.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                let (s, r, t) = Mat4::from_cols_array_2d(&matrix).to_scale_rotation_translation();
                (t, r, s)
            }
            gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                (Vec3::from(translation), Quat::from_array(rotation), Vec3::from(scale))
            }
        };
        // A zero-scale matrix has no defined rotation; any will do.
        let r = if r.is_finite() && r.length() > 1e-6 { r.normalize() } else { Quat::IDENTITY };
        if !(t.is_finite() && s.is_finite()) {
            return Err(self.err(format!("node {} has a non-finite transform", n.index())));
        }
        Ok(Transform { translation: t, rotation: r, scale: s })
    }

    /// Skins used by mesh nodes (file order), then one rigid entry per unskinned mesh node.
    fn skins(&self, mesh_nodes: &[gltf::Node], map: &[Option<u32>]) -> Result<SkinSetup> {
        let mut used: Vec<usize> = mesh_nodes.iter().filter_map(|n| n.skin()).map(|s| s.index()).collect();
        used.sort_unstable();
        used.dedup();
        let mut setup = SkinSetup { skins: Vec::new(), palette: Vec::new(), bindings: HashMap::new() };
        let mut skin_binding = HashMap::new();
        for (si, &file_skin) in used.iter().enumerate() {
            let skin = self.doc.skins().nth(file_skin).expect("validated skin index");
            let s = self.skin(&skin, map)?;
            let base = setup.palette.len();
            let n = s.joints.len();
            setup.palette.extend((0..n as u32).map(|joint| PaletteEntry::Joint { skin: si as u32, joint }));
            skin_binding.insert(file_skin, Binding::Skin { base: base.min(u16::MAX as usize) as u16, joints: n });
            setup.skins.push(s);
            self.check_palette(setup.palette.len())?;
        }
        for n in mesh_nodes {
            let b = match n.skin() {
                Some(s) => skin_binding[&s.index()],
                None => {
                    let node = map[n.index()].expect("mesh node is in the scene");
                    setup.palette.push(PaletteEntry::Rigid { node });
                    self.check_palette(setup.palette.len())?;
                    Binding::Rigid((setup.palette.len() - 1) as u16)
                }
            };
            setup.bindings.insert(n.index(), b);
        }
        Ok(setup)
    }

    fn check_palette(&self, len: usize) -> Result<()> {
        if len > MAX_PALETTE {
            return Err(self.err(format!(
                "needs {len} palette entries (skin joints + rigid mesh nodes); the limit is {MAX_PALETTE}"
            )));
        }
        Ok(())
    }

    /// One skin: joints as skeleton indices, inverse binds (identity when absent, per spec).
    fn skin(&self, skin: &gltf::Skin, map: &[Option<u32>]) -> Result<Skin> {
        let label = format!("skin {}", skin.index());
        let mut joints = Vec::new();
        for j in skin.joints() {
            let s = map[j.index()];
            joints.push(s.ok_or_else(|| self.err(format!("{label}: joint node {} is not in the scene", j.index())))?);
        }
        if joints.is_empty() {
            return Err(self.err(format!("{label} has no joints")));
        }
        let inverse_bind = match skin.inverse_bind_matrices() {
            None => vec![Mat4::IDENTITY; joints.len()],
            Some(acc) => {
                let f = self.floats(&acc, Dimensions::Mat4, &format!("{label} inverseBindMatrices"), false)?;
                if f.len() / 16 < joints.len() {
                    let msg = format!("{label}: {} inverse bind matrices for {} joints", f.len() / 16, joints.len());
                    return Err(self.err(msg));
                }
                f.chunks_exact(16).take(joints.len()).map(Mat4::from_cols_slice).collect()
            }
        };
        let name = skin.name().map(String::from).unwrap_or_else(|| label.clone());
        Ok(Skin { name, joints, inverse_bind })
    }

    /// Every primitive of every mesh node. `no_material` is the index the default material
    /// will get.
    /// MSFT_lod: per node, the node indices of its LOD1, LOD2, ... (the extension's `ids`).
    fn lod_ids(&self) -> HashMap<usize, Vec<usize>> {
        let mut out = HashMap::new();
        for n in self.doc.nodes() {
            let ids = n.extension_value("MSFT_lod").and_then(|v| v.get("ids")).and_then(|v| v.as_array());
            if let Some(ids) = ids {
                let ids: Vec<usize> = ids.iter().filter_map(|i| i.as_u64()).map(|i| i as usize).collect();
                out.insert(n.index(), ids);
            }
        }
        out
    }

    /// The primitives of each authored LOD level, bound like their LOD0 node (its skin or rigid
    /// entry). A level is kept only when every LOD0 primitive has its counterpart there (the
    /// renderer draws each LOD with the same primitives and materials); else LODs are generated
    /// and the file's are ignored (noted in the first primitive's attributes).
    fn authored_lods(
        &self,
        mesh_nodes: &[gltf::Node],
        lod_ids: &HashMap<usize, Vec<usize>>,
        setup: &SkinSetup,
        no_material: usize,
        lod0_prims: usize,
    ) -> Result<Vec<Vec<Primitive>>> {
        let levels = mesh_nodes.iter().filter_map(|n| lod_ids.get(&n.index()).map(|v| v.len())).max().unwrap_or(0);
        let mut out = Vec::new();
        for level in 0..levels.min(3) {
            let mut prims = Vec::new();
            for node in mesh_nodes {
                let Some(&id) = lod_ids.get(&node.index()).and_then(|v| v.get(level)) else { continue };
                let lod_node = self.doc.nodes().nth(id).ok_or_else(|| {
                    self.err(format!("node {}: MSFT_lod names node {id}, which does not exist", node.index()))
                })?;
                let Some(mesh) = lod_node.mesh() else { continue };
                for prim in mesh.primitives() {
                    prims.push(self.primitive(&lod_node, &mesh, &prim, setup.bindings[&node.index()], no_material)?);
                }
            }
            if prims.len() != lod0_prims {
                log::warn!(
                    "{}: MSFT_lod level {} has {} primitives, LOD0 {}: generating LODs instead",
                    self.path.display(),
                    level + 1,
                    prims.len(),
                    lod0_prims
                );
                return Ok(Vec::new());
            }
            out.push(prims);
        }
        Ok(out)
    }

    fn primitives(&self, mesh_nodes: &[gltf::Node], setup: &SkinSetup, no_material: usize) -> Result<Vec<Primitive>> {
        let mut out = Vec::new();
        let mut total = 0usize;
        for node in mesh_nodes {
            let mesh = node.mesh().expect("filtered to mesh nodes");
            for prim in mesh.primitives() {
                let p = self.primitive(node, &mesh, &prim, setup.bindings[&node.index()], no_material)?;
                total += p.positions.len();
                if total > MAX_VERTICES {
                    return Err(self.err(format!("more than {MAX_VERTICES} vertices (the runtime limit)")));
                }
                out.push(p);
            }
        }
        Ok(out)
    }
}

fn mesh_label(mesh: &gltf::Mesh) -> String {
    match mesh.name() {
        Some(n) if !n.is_empty() => format!("mesh {} '{n}'", mesh.index()),
        _ => format!("mesh {}", mesh.index()),
    }
}

fn type_name(ty: DataType) -> &'static str {
    match ty {
        DataType::I8 => "i8",
        DataType::U8 => "u8",
        DataType::I16 => "i16",
        DataType::U16 => "u16",
        DataType::U32 => "u32",
        DataType::F32 => "f32",
    }
}

/// "f32", or "u8 normalized" for quantised data: what `horde info` shows.
fn float_type_name(acc: &gltf::Accessor) -> String {
    match acc.data_type() {
        DataType::F32 => "f32".into(),
        t => format!("{} normalized", type_name(t)),
    }
}

impl<'a> Ctx<'a> {
    /// One triangle-list primitive with every attribute filled (see [`Primitive`]).
    fn primitive(
        &self,
        node: &gltf::Node,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        bind: Binding,
        no_material: usize,
    ) -> Result<Primitive> {
        let label = format!("primitive {} of {}", prim.index(), mesh_label(mesh));
        if prim.mode() != gltf::mesh::Mode::Triangles {
            let msg = format!("{label} uses mode {:?}; only TRIANGLES is supported", prim.mode());
            return Err(self.err(msg));
        }
        let pos = prim.get(&gltf::Semantic::Positions);
        let pos = pos.ok_or_else(|| self.err(format!("{label} has no POSITION")))?;
        let positions = self.floats(&pos, Dimensions::Vec3, &format!("{label} POSITION"), false)?;
        let mut p = Primitive {
            source_node: node.index(),
            source_mesh: mesh.index(),
            source_primitive: prim.index(),
            skinned: matches!(bind, Binding::Skin { .. }),
            positions: positions.chunks_exact(3).map(Vec3::from_slice).collect(),
            material: prim.material().index().unwrap_or(no_material),
            attributes: vec!["POSITION".into()],
            ..Default::default()
        };
        self.read_indices(prim, &label, &mut p)?;
        let normals_from_file = self.read_normals(prim, &label, &mut p)?;
        let has_uvs = self.read_uvs(prim, &label, &mut p)?;
        match bind {
            Binding::Skin { base, joints } => self.read_skin(prim, &label, base, joints, &mut p)?,
            Binding::Rigid(e) => {
                p.joints = vec![[e; MAX_INFLUENCES]; p.positions.len()];
                p.weights = vec![crate::asset::single_weight(); p.positions.len()];
            }
        }
        self.read_tangents(prim, &label, normals_from_file, has_uvs, &mut p)?;
        self.read_morphs(node, mesh, prim, &label, pos.count(), &mut p)?;
        p.detail = self.read_detail(prim, &label, p.indices.len())?;
        note_ignored(prim, &mut p);
        Ok(p)
    }

    /// Indices widened to u32; a non-indexed primitive gets 0..n.
    fn read_indices(&self, prim: &gltf::Primitive, label: &str, p: &mut Primitive) -> Result<()> {
        let n = p.positions.len();
        match prim.indices() {
            Some(acc) => {
                let allowed = [DataType::U8, DataType::U16, DataType::U32];
                p.indices = self.uints(&acc, Dimensions::Scalar, &format!("{label} indices"), &allowed)?;
                p.attributes.push(format!("indices {}", type_name(acc.data_type())));
            }
            None => {
                p.indices = (0..n as u32).collect();
                p.attributes.push("indices (none: drawn as 0..n)".into());
            }
        }
        if !p.indices.len().is_multiple_of(3) {
            return Err(self.err(format!("{label}: {} indices is not a whole number of triangles", p.indices.len())));
        }
        if let Some(&i) = p.indices.iter().find(|&&i| i as usize >= n) {
            return Err(self.err(format!("{label}: index {i} is out of range ({n} vertices)")));
        }
        Ok(())
    }

    /// An accessor for `sem` whose count matches the vertex count, if present.
    fn attr(
        &self,
        prim: &gltf::Primitive<'a>,
        sem: gltf::Semantic,
        label: &str,
        n: usize,
    ) -> Result<Option<gltf::Accessor<'a>>> {
        let Some(acc) = prim.get(&sem) else {
            return Ok(None);
        };
        if acc.count() != n {
            let msg = format!("{label}: {} has {} elements but POSITION has {n}", sem.to_string(), acc.count());
            return Err(self.err(msg));
        }
        Ok(Some(acc))
    }

    /// File normals (renormalised), or generated ones. Returns whether they came from the file.
    fn read_normals(&self, prim: &gltf::Primitive, label: &str, p: &mut Primitive) -> Result<bool> {
        let Some(acc) = self.attr(prim, gltf::Semantic::Normals, label, p.positions.len())? else {
            p.normals = generate_normals(&p.positions, &p.indices);
            p.attributes.push("NORMAL (generated)".into());
            return Ok(false);
        };
        let f = self.floats(&acc, Dimensions::Vec3, &format!("{label} NORMAL"), false)?;
        p.normals = f.chunks_exact(3).map(|c| Vec3::from_slice(c).normalize_or(Vec3::Y)).collect();
        p.attributes.push("NORMAL".into());
        Ok(true)
    }

    /// TEXCOORD_0, or zeros; true when the file has it.
    fn read_uvs(&self, prim: &gltf::Primitive, label: &str, p: &mut Primitive) -> Result<bool> {
        let Some(acc) = self.attr(prim, gltf::Semantic::TexCoords(0), label, p.positions.len())? else {
            p.uvs = vec![Vec2::ZERO; p.positions.len()];
            p.attributes.push("TEXCOORD_0 (missing: zeros)".into());
            return Ok(false);
        };
        let f = self.floats(&acc, Dimensions::Vec2, &format!("{label} TEXCOORD_0"), true)?;
        p.uvs = f.chunks_exact(2).map(Vec2::from_slice).collect();
        p.attributes.push(format!("TEXCOORD_0 {}", float_type_name(&acc)));
        Ok(true)
    }

    /// File tangents (xyz renormalised, w reduced to its sign), else MikkTSpace. The spec says
    /// supplied tangents must be ignored when normals are generated, so those are regenerated.
    fn read_tangents(
        &self,
        prim: &gltf::Primitive,
        label: &str,
        normals_from_file: bool,
        has_uvs: bool,
        p: &mut Primitive,
    ) -> Result<()> {
        let acc = self.attr(prim, gltf::Semantic::Tangents, label, p.positions.len())?;
        match acc.filter(|_| normals_from_file) {
            Some(acc) => {
                let f = self.floats(&acc, Dimensions::Vec4, &format!("{label} TANGENT"), false)?;
                p.tangents = f
                    .chunks_exact(4)
                    .zip(&p.normals)
                    .map(|(c, &n)| {
                        let w = if c[3] < 0.0 { -1.0 } else { 1.0 };
                        let t = Vec3::from_slice(c).try_normalize();
                        t.unwrap_or_else(|| n.any_orthonormal_vector()).extend(w)
                    })
                    .collect();
                p.attributes.push("TANGENT".into());
            }
            // Without TEXCOORD_0 there is no tangent space to derive (MikkTSpace would run
            // on all-zero UVs and split vertices for nothing): any tangent perpendicular to
            // the normal, and no normal mapping to speak of.
            None if !has_uvs => {
                p.tangents = p.normals.iter().map(|&n| tangents::fallback(n)).collect();
                p.attributes.push("TANGENT (none: no TEXCOORD_0)".into());
            }
            None => {
                let before = p.positions.len();
                tangents::generate(p);
                let split = p.positions.len() - before;
                let note = match split {
                    0 => "TANGENT (MikkTSpace)".to_string(),
                    k => format!("TANGENT (MikkTSpace; {k} vertices split where corners disagree)"),
                };
                p.attributes.push(note);
            }
        }
        Ok(())
    }
}

/// One vertex's file joints and weights (4 or 8 of each) as palette indices and weights
/// summing to 1, in [`crate::asset::pack_influences`] order.
fn bind_vertex(j: &[u32], w: &[f32], base: u16, count: usize) -> std::result::Result<(Joints, Weights), String> {
    if w.iter().any(|&x| x < 0.0) {
        return Err("has a negative weight".into());
    }
    let sum: f32 = w.iter().sum();
    if !sum.is_finite() {
        return Err("has weights too large to normalise".into());
    }
    if sum <= 0.0 {
        // glTF 2.0 (3.7.3.3): the weights of a vertex must sum to 1; an all-zero vertex
        // belongs to no joint, and guessing one would hide the exporter's bug.
        return Err("has weights that sum to zero (it belongs to no joint)".into());
    }
    let mut pairs = [(0u16, 0f32); MAX_INFLUENCES];
    for k in 0..j.len() {
        // Out of range is an error even at weight 0 (glTF-Validator's ACCESSOR_JOINTS_INDEX_OOB):
        // the index is still a reference into the skin's joints.
        if j[k] as usize >= count {
            return Err(format!("uses joint {} but its skin has {count} joints", j[k]));
        }
        pairs[k] = (base + j[k] as u16, w[k] / sum);
    }
    Ok(crate::asset::pack_influences(&pairs[..j.len()], base))
}

/// Attributes horde does not use, listed so `horde info` shows what was dropped.
fn note_ignored(prim: &gltf::Primitive, p: &mut Primitive) {
    use gltf::Semantic as S;
    for (sem, _) in prim.attributes() {
        let used = matches!(
            sem,
            S::Positions | S::Normals | S::Tangents | S::TexCoords(0) | S::Joints(0 | 1) | S::Weights(0 | 1)
        );
        if !used {
            p.attributes.push(format!("{} (ignored)", sem.to_string()));
        }
    }
}

/// Area-weighted vertex normals: each triangle adds its unnormalised cross product (length =
/// twice its area) to its three vertices. Vertices shared by index come out smooth; a
/// non-indexed mesh therefore comes out flat, which is what the spec asks for there.
/// Vertices on no (or only degenerate) triangles get +Y so every normal stays unit length.
pub(crate) fn generate_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        acc[a] += n;
        acc[b] += n;
        acc[c] += n;
    }
    acc.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

impl<'a> Ctx<'a> {
    /// JOINTS_0 / WEIGHTS_0, and JOINTS_1 / WEIGHTS_1 when present (8 influences), into
    /// palette indices and weights summing to 1. A vertex whose weights sum to zero is an error.
    fn read_skin(
        &self,
        prim: &gltf::Primitive<'a>,
        label: &str,
        base: u16,
        count: usize,
        p: &mut Primitive,
    ) -> Result<()> {
        let n = p.positions.len();
        let mut sets: Vec<(Vec<u32>, Vec<f32>)> = Vec::new();
        for set in 0..2u32 {
            let (ja, wa) = match (
                self.attr(prim, gltf::Semantic::Joints(set), label, n)?,
                self.attr(prim, gltf::Semantic::Weights(set), label, n)?,
            ) {
                (Some(j), Some(w)) => (j, w),
                (None, None) if set == 1 => break,
                (None, None) => return Err(self.err(format!("{label} is skinned but lacks JOINTS_0 and WEIGHTS_0"))),
                (Some(_), None) => return Err(self.err(format!("{label} has JOINTS_{set} but no WEIGHTS_{set}"))),
                (None, Some(_)) => return Err(self.err(format!("{label} has WEIGHTS_{set} but no JOINTS_{set}"))),
            };
            let joints =
                self.uints(&ja, Dimensions::Vec4, &format!("{label} JOINTS_{set}"), &[DataType::U8, DataType::U16])?;
            let weights = self.floats(&wa, Dimensions::Vec4, &format!("{label} WEIGHTS_{set}"), true)?;
            p.attributes.push(format!("JOINTS_{set} {}", type_name(ja.data_type())));
            p.attributes.push(format!("WEIGHTS_{set} {}", float_type_name(&wa)));
            sets.push((joints, weights));
        }
        let (mut j, mut w) = (Vec::with_capacity(8), Vec::with_capacity(8));
        for v in 0..n {
            j.clear();
            w.clear();
            for (js, ws) in &sets {
                j.extend_from_slice(&js[4 * v..4 * v + 4]);
                w.extend_from_slice(&ws[4 * v..4 * v + 4]);
            }
            let (jv, wv) =
                bind_vertex(&j, &w, base, count).map_err(|m| self.err(format!("{label}: vertex {v} {m}")))?;
            p.joints.push(jv);
            p.weights.push(wv);
        }
        Ok(())
    }

    /// One animation. Channels on nodes outside the scene are skipped, but their key times
    /// still count towards the duration, so the clip keeps the length the file gives it.
    /// Morph-weight channels go to [`Clip::morph_weights`].
    fn clip(&self, a: &gltf::Animation, map: &[Option<u32>]) -> Result<Clip> {
        let label = match a.name() {
            Some(n) if !n.is_empty() => format!("animation {} '{n}'", a.index()),
            _ => format!("animation {}", a.index()),
        };
        let mut duration = 0.0f32;
        let mut channels = Vec::new();
        let mut morph_weights = Vec::new();
        for ch in a.channels() {
            let what = format!("{label} channel {}", ch.index());
            let s = ch.sampler();
            let times = self.key_times(&s.input(), &what)?;
            duration = duration.max(times[times.len() - 1]);
            let Some(node) = map[ch.target().node().index()] else {
                continue;
            };
            let interpolation = match s.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let path = match ch.target().property() {
                gltf::animation::Property::Translation => ChannelPath::Translation,
                gltf::animation::Property::Rotation => ChannelPath::Rotation,
                gltf::animation::Property::Scale => ChannelPath::Scale,
                gltf::animation::Property::MorphTargetWeights => {
                    morph_weights.push(self.weights_channel(&ch, node, interpolation, times, &what)?);
                    continue;
                }
            };
            let values = self.key_values(&s.output(), path, interpolation, times.len(), &what)?;
            channels.push(Channel { node, path, interpolation, times, values });
        }
        let name = a.name().filter(|n| !n.is_empty()).map(String::from);
        Ok(Clip { name, duration, channels, morph_weights })
    }

    /// Sampler input: finite floats, never decreasing. (The spec says strictly increasing;
    /// equal neighbours occur in exported files and sample fine, so they are tolerated.)
    fn key_times(&self, acc: &gltf::Accessor, what: &str) -> Result<Vec<f32>> {
        let times = self.floats(acc, Dimensions::Scalar, &format!("{what} input"), false)?;
        // The spec: time[0] >= 0. (Equal neighbours, which the spec also forbids, are kept:
        // exporters write them for discontinuities, and sampling handles them.)
        if let Some(&t) = times.first().filter(|&&t| t < 0.0) {
            return Err(self.err(format!("{what}: the first key time is {t}, negative")));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] < w[0]) {
            let msg = format!("{what}: key times decrease at key {} ({} after {})", k + 1, times[k + 1], times[k]);
            return Err(self.err(msg));
        }
        Ok(times)
    }

    /// Sampler output as Vec4s; CUBICSPLINE keeps [in, value, out] per key.
    fn key_values(
        &self,
        acc: &gltf::Accessor,
        path: ChannelPath,
        interp: Interpolation,
        keys: usize,
        what: &str,
    ) -> Result<Vec<Vec4>> {
        let w = format!("{what} output");
        let values: Vec<Vec4> = match path {
            ChannelPath::Rotation => {
                let f = self.floats(acc, Dimensions::Vec4, &w, true)?;
                f.chunks_exact(4).map(Vec4::from_slice).collect()
            }
            _ => {
                let f = self.floats(acc, Dimensions::Vec3, &w, false)?;
                f.chunks_exact(3).map(|c| Vec3::from_slice(c).extend(0.0)).collect()
            }
        };
        let per_key = if interp == Interpolation::CubicSpline { 3 } else { 1 };
        if values.len() != keys * per_key {
            let msg = format!("{w}: {} values for {keys} keys ({interp:?} needs {per_key} per key)", values.len());
            return Err(self.err(msg));
        }
        Ok(values)
    }
}

impl<'a> Ctx<'a> {
    /// File materials in order, and the textures they reference (each image decoded once).
    /// Only the base colour and normal images are kept: nothing else reads the others.
    fn materials(&self) -> Result<(Vec<Material>, Vec<Texture>)> {
        let mut textures = Vec::new();
        let mut by_image = HashMap::new();
        let mut materials = Vec::new();
        for (i, m) in self.doc.materials().enumerate() {
            let pbr = m.pbr_metallic_roughness();
            let base_tex = pbr.base_color_texture().map(|t| t.texture());
            let normal = m.normal_texture();
            let mut tex = |t: Option<gltf::Texture>| -> Result<Option<usize>> {
                t.map(|t| self.texture(&t, &mut textures, &mut by_image)).transpose()
            };
            let base_color_texture = tex(base_tex)?;
            let normal_texture = tex(normal.as_ref().map(|n| n.texture()))?;
            let name = m.name().filter(|s| !s.is_empty()).map(String::from);
            materials.push(Material {
                name: name.unwrap_or_else(|| format!("material{i}")),
                base_color: Vec4::from(pbr.base_color_factor()),
                base_color_texture,
                normal_texture,
                normal_scale: normal.map_or(1.0, |n| n.scale()),
                prop: None,
                regions: false,
            });
        }
        Ok((materials, textures))
    }

    /// Index into `textures` of a texture's image, decoding it on first use.
    fn texture(
        &self,
        t: &gltf::Texture,
        textures: &mut Vec<Texture>,
        by_image: &mut HashMap<usize, usize>,
    ) -> Result<usize> {
        let img = t.source().index();
        if let Some(&i) = by_image.get(&img) {
            return Ok(i);
        }
        let (width, height, rgba) = self.decode_image(img)?;
        let json = &self.doc.as_json().images[img];
        let name = json.name.clone().filter(|s| !s.is_empty()).unwrap_or_else(|| format!("image{img}"));
        textures.push(Texture { name, width, height, rgba });
        by_image.insert(img, textures.len() - 1);
        Ok(textures.len() - 1)
    }

    /// Decode an image to RGBA8. Buffer-view images are sliced here (bounds-checked: the
    /// crate indexes unchecked); URI images (data: or files) go through the crate.
    fn decode_image(&self, img: usize) -> Result<(u32, u32, Vec<u8>)> {
        let json = &self.doc.as_json().images[img];
        // Decoders' messages may span lines (the JPEG one ends in a newline): keep one line.
        let fail = |e: &dyn std::fmt::Display| {
            let e = e.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
            self.err(format!("image {img}: cannot decode: {e}"))
        };
        if let Some(v) = json.buffer_view {
            let view = self.doc.views().nth(v.value()).expect("validated view index");
            let rgba = image::load_from_memory(self.view_bytes(&view)?).map_err(|e| fail(&e))?.to_rgba8();
            return Ok((rgba.width(), rgba.height(), rgba.into_raw()));
        }
        let uri = json.uri.as_deref().ok_or_else(|| self.err(format!("image {img} has neither uri nor bufferView")))?;
        let mime_type = json.mime_type.as_ref().map(|m| m.0.as_str());
        let src = gltf::image::Source::Uri { uri, mime_type };
        let data = gltf::image::Data::from_source(src, Some(self.base), self.buffers).map_err(|e| fail(&e))?;
        let rgba = data_to_rgba8(&data);
        Ok((data.width, data.height, rgba))
    }
}

/// The crate's decoded pixels (any of its formats) as RGBA8: grey replicated, missing alpha
/// opaque, 16-bit values by their high byte, floats clamped to [0, 1].
fn data_to_rgba8(d: &gltf::image::Data) -> Vec<u8> {
    use gltf::image::Format as F;
    let (ch, bpc) = match d.format {
        F::R8 => (1, 1),
        F::R8G8 => (2, 1),
        F::R8G8B8 => (3, 1),
        F::R8G8B8A8 => (4, 1),
        F::R16 => (1, 2),
        F::R16G16 => (2, 2),
        F::R16G16B16 => (3, 2),
        F::R16G16B16A16 => (4, 2),
        F::R32G32B32FLOAT => (3, 4),
        F::R32G32B32A32FLOAT => (4, 4),
    };
    let channel = |p: &[u8], k: usize| -> u8 {
        let b = &p[k * bpc..];
        match bpc {
            1 => b[0],
            2 => (u16::from_ne_bytes([b[0], b[1]]) >> 8) as u8,
            _ => (f32::from_ne_bytes([b[0], b[1], b[2], b[3]]).clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
        }
    };
    let mut out = Vec::with_capacity(d.pixels.len() / (ch * bpc) * 4);
    for p in d.pixels.chunks_exact(ch * bpc) {
        let c = |k| channel(p, k);
        out.extend_from_slice(&match ch {
            1 => [c(0), c(0), c(0), 255],
            2 => [c(0), c(0), c(0), c(1)],
            3 => [c(0), c(1), c(2), 255],
            _ => [c(0), c(1), c(2), c(3)],
        });
    }
    out
}

#[cfg(test)]
#[path = "gltf_import_tests.rs"]
pub(crate) mod tests;
