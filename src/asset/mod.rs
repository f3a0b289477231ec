//! Asset import: runtime types every later stage reads, the glTF importer, and the built-in
//! procedural character.
//!
//! Nothing past this module sees `gltf` crate types. A [`Model`] is immutable once built:
//! the skeleton is stored so that a parent always precedes its children (FK is one forward
//! loop), clips are flat per-channel arrays, and every primitive is already expanded into the
//! vertex layout the skinning pass and the oracle read.

pub mod builtin;
pub mod builtin_high;
pub mod bvh;
pub mod contain;
pub mod cylinder;
pub mod export;
pub mod expressions;
mod gltf_check;
pub mod gltf_import;
pub mod lod;
pub mod mask;
pub mod props;
pub mod rig;
pub mod tangents;

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use std::path::{Path, PathBuf};

/// Hard limits of the runtime. Documented in the README; exceeding them is an [`AssetError`].
/// Skeleton nodes per model (every node of the scene: joints, mesh and helper nodes). Facial
/// rigs carry hundreds of joints, and real files have more than 256 nodes. Nothing on the GPU
/// is sized by it (buffers follow the model's own node count).
pub const MAX_NODES: usize = 1024;
/// Palette entries (skin joints plus rigid mesh nodes) per model. Joint indices are 15 bits on
/// the GPU (passes::types asserts the bound), so this could go higher.
pub const MAX_PALETTE: usize = 1024;
/// Morph targets per primitive (glTF: every primitive of a mesh has the same targets).
pub const MAX_MORPH_TARGETS: usize = 256;
/// Vertices per model (all primitives together).
pub const MAX_VERTICES: usize = 1 << 22;
/// Skin influences per vertex: JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1.
pub const MAX_INFLUENCES: usize = 8;

/// One vertex's palette indices; unused slots (weight 0) repeat a valid index.
pub type Joints = [u16; MAX_INFLUENCES];
/// One vertex's weights, summing to 1, non-zero ones first and in decreasing order.
pub type Weights = [f32; MAX_INFLUENCES];

/// Four joints widened to [`Joints`] (the rest repeat the first).
pub const fn joints4(j: [u16; 4]) -> Joints {
    [j[0], j[1], j[2], j[3], j[0], j[0], j[0], j[0]]
}

/// Four weights widened to [`Weights`] (the rest zero).
pub const fn weights4(w: [f32; 4]) -> Weights {
    [w[0], w[1], w[2], w[3], 0.0, 0.0, 0.0, 0.0]
}

/// All weight on the first influence (a rigidly bound vertex).
pub const fn single_weight() -> Weights {
    let mut w = [0.0; MAX_INFLUENCES];
    w[0] = 1.0;
    w
}

/// A vertex's influences from up to 8 (joint, weight) pairs: non-zero weights first, largest
/// first (stable), the rest zero on `fill`'s joint. The 4 largest are then the 4 first, so a
/// vertex with at most 4 takes the skin pass's short path whichever set its weights came from.
pub fn pack_influences(pairs: &[(u16, f32)], fill: u16) -> (Joints, Weights) {
    let mut v: Vec<(u16, f32)> = pairs.iter().copied().filter(|p| p.1 > 0.0).collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    let (mut j, mut w) = ([fill; MAX_INFLUENCES], [0.0; MAX_INFLUENCES]);
    for (k, &(jk, wk)) in v.iter().take(MAX_INFLUENCES).enumerate() {
        j[k] = jk;
        w[k] = wk;
    }
    (j, w)
}

#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error("{path}: {msg}")]
    Invalid { path: PathBuf, msg: String },
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl AssetError {
    pub fn invalid(path: &Path, msg: impl Into<String>) -> Self {
        AssetError::Invalid { path: path.to_path_buf(), msg: msg.into() }
    }
}

pub type Result<T> = std::result::Result<T, AssetError>;

/// A local transform: translation, rotation, scale (applied S, then R, then T: glTF order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Transform {
    pub const IDENTITY: Transform = Transform { translation: Vec3::ZERO, rotation: Quat::IDENTITY, scale: Vec3::ONE };

    /// The matrix T * R * S (column-major, column vectors), as glTF defines a node's local matrix.
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One node of a skeleton. `parent` is an index into [`Skeleton::nodes`] and is always smaller
/// than this node's own index.
#[derive(Clone, Debug)]
pub struct SkelNode {
    pub name: String,
    /// Index of the node in the source glTF document (for built-ins: its index in the exported file).
    pub source_node: usize,
    pub parent: Option<u32>,
    /// Rest (bind-file) local transform, used for every path a clip does not animate.
    pub rest: Transform,
}

/// A glTF skin: which skeleton nodes are its joints and their inverse bind matrices.
#[derive(Clone, Debug)]
pub struct Skin {
    pub name: String,
    /// Skeleton node index of each joint, in the skin's joint order.
    pub joints: Vec<u32>,
    /// Model-space-to-joint-space matrices, one per joint.
    pub inverse_bind: Vec<Mat4>,
}

/// A rigid (non-skinned) mesh node: its vertices follow the node's global transform.
#[derive(Clone, Debug)]
pub struct RigidBinding {
    pub node: u32,
}

/// What one palette entry is computed from. The palette is the per-instance array of matrices
/// the skinning pass reads: `world * global(joint) * inverse_bind` for a skin joint,
/// `world * global(node)` for a rigid mesh node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PaletteEntry {
    Joint { skin: u32, joint: u32 },
    Rigid { node: u32 },
}

/// All nodes of the model's scene, parent before child.
#[derive(Clone, Debug, Default)]
pub struct Skeleton {
    pub nodes: Vec<SkelNode>,
    pub skins: Vec<Skin>,
    /// Palette layout: skins' joints first (in skin order, joint order), then rigid mesh nodes.
    pub palette: Vec<PaletteEntry>,
}

impl Skeleton {
    /// Palette matrix for one entry given the nodes' global (model-space) matrices.
    pub fn palette_node(&self, e: PaletteEntry) -> u32 {
        match e {
            PaletteEntry::Joint { skin, joint } => self.skins[skin as usize].joints[joint as usize],
            PaletteEntry::Rigid { node } => node,
        }
    }
    pub fn palette_inverse_bind(&self, e: PaletteEntry) -> Mat4 {
        match e {
            PaletteEntry::Joint { skin, joint } => self.skins[skin as usize].inverse_bind[joint as usize],
            PaletteEntry::Rigid { .. } => Mat4::IDENTITY,
        }
    }
    pub fn find(&self, name: &str) -> Option<u32> {
        self.nodes.iter().position(|n| n.name == name).map(|i| i as u32)
    }
    /// Per node: is it a joint of some skin (every node, when there is no skin: a BVH or an
    /// unskinned hierarchy). Mesh and helper nodes of a skinned file are not.
    pub fn joint_mask(&self) -> Vec<bool> {
        if self.skins.is_empty() {
            return vec![true; self.nodes.len()];
        }
        let mut j = vec![false; self.nodes.len()];
        for s in &self.skins {
            for &x in &s.joints {
                j[x as usize] = true;
            }
        }
        j
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    #[default]
    Linear,
    CubicSpline,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelPath {
    Translation,
    Rotation,
    Scale,
}

/// One animated property of one node.
#[derive(Clone, Debug)]
pub struct Channel {
    /// Skeleton node index.
    pub node: u32,
    pub path: ChannelPath,
    pub interpolation: Interpolation,
    /// Key times in seconds, strictly increasing.
    pub times: Vec<f32>,
    /// Key values: xyz (w = 0) for translation and scale, xyzw quaternion for rotation.
    /// For CUBICSPLINE there are three per key, in glTF order: in-tangent, value, out-tangent.
    pub values: Vec<Vec4>,
}

/// The morph-target weights of one mesh node (glTF path `weights`): `targets` floats per key.
/// Sampled by [`crate::anim::sample::sample_morph_weights`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MorphWeightsChannel {
    /// Skeleton node index of the mesh node; its primitives (`Primitive::source_node` is the
    /// node's `source_node`) take these weights.
    pub node: u32,
    pub interpolation: Interpolation,
    /// Key times in seconds, never decreasing.
    pub times: Vec<f32>,
    /// Targets of the node's mesh: the number of weights per key.
    pub targets: u32,
    /// Key values, key-major: `targets` weights per key; for CUBICSPLINE `3 * targets` per key
    /// in glTF order: the in-tangents of all targets, their values, their out-tangents.
    pub values: Vec<f32>,
}

#[derive(Clone, Debug, Default)]
pub struct Clip {
    /// The clip's name in the file; `None` for unnamed clips (address them by index).
    pub name: Option<String>,
    /// Seconds: the largest key time over all channels.
    pub duration: f32,
    pub channels: Vec<Channel>,
    /// Morph-weight channels (at most one per mesh node).
    pub morph_weights: Vec<MorphWeightsChannel>,
}

impl Clip {
    pub fn label(&self, index: usize) -> String {
        match &self.name {
            Some(n) if !n.is_empty() => n.clone(),
            _ => format!("#{index}"),
        }
    }
}

/// Vertices of one primitive, after import: every attribute present for every vertex.
/// Joint indices are palette indices (already offset for the primitive's skin).
#[derive(Clone, Debug, Default)]
pub struct Primitive {
    /// glTF node / mesh / primitive indices this came from.
    pub source_node: usize,
    pub source_mesh: usize,
    pub source_primitive: usize,
    /// `true` if it came from a skinned mesh node (else bound rigidly to one palette entry).
    pub skinned: bool,
    /// Mesh-space (bind pose) positions.
    pub positions: Vec<Vec3>,
    /// Unit normals (generated as area-weighted face normals when the file has none).
    pub normals: Vec<Vec3>,
    /// Unit tangents with handedness in w (+1 or -1).
    pub tangents: Vec<Vec4>,
    pub uvs: Vec<Vec2>,
    /// Palette indices, [`MAX_INFLUENCES`] per vertex (see [`pack_influences`] for the order).
    pub joints: Vec<Joints>,
    /// Weights, summing to 1, non-zero ones first.
    pub weights: Vec<Weights>,
    /// Triangle list, indices into this primitive's vertices.
    pub indices: Vec<u32>,
    pub material: usize,
    /// Names of the attributes as the file had them (for `horde info`), plus "(generated)" notes.
    pub attributes: Vec<String>,
    /// For each vertex, the file's vertex it is (a copy of). Vertices the importer splits (for
    /// tangents that disagree at a corner) are appended after the file's own, which keep
    /// their order; empty means no split (every vertex is the file's own).
    pub file_vertex: Vec<u32>,
    /// Morph targets (blend shapes), each stored sparsely as the vertices it moves; empty for
    /// a primitive without any. Applied before skinning: v = base + sum_k w_k * delta_k.
    pub morphs: Vec<MorphTarget>,
    /// Default weight per morph target (the mesh's `weights`, or the node's when it overrides
    /// them); empty means all 0. Same length as `morphs` otherwise.
    pub morph_weights: Vec<f32>,
    /// Triangles drawn only at the finer LODs (the built-in's face): see [`Detail`].
    pub detail: Option<Detail>,
}

/// Fine detail of a primitive: the triangles from `first_index` (an offset into `indices`,
/// a multiple of 3) to the end are kept up to LOD `last_lod`; coarser LODs are simplified
/// from the triangles before them alone. The built-in's face mask and eyes are detail up to
/// LOD1: a few pixels tall, the head's own surface stands in for them, and they would cost a
/// coarse LOD as many triangles as the rest of the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Detail {
    pub first_index: u32,
    pub last_lod: u32,
}

/// One morph target of a primitive, sparse: only the vertices it moves, in ascending order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MorphTarget {
    /// `extras.targetNames[k]` from the file, or a unit name on the built-in; may be empty.
    pub name: String,
    /// Ascending vertex indices into the primitive's vertices (after any import split).
    pub vertices: Vec<u32>,
    /// Position deltas (mesh space), one per entry of `vertices`.
    pub positions: Vec<Vec3>,
    /// Normal deltas, one per entry of `vertices`, or empty when the target has none.
    pub normals: Vec<Vec3>,
    /// Tangent (xyz) deltas, one per entry of `vertices`, or empty when the target has none.
    pub tangents: Vec<Vec3>,
}

impl MorphTarget {
    /// This target on a subset of the primitive's vertices (a LOD's: `subset[i]` is the
    /// primitive vertex that subset vertex `i` is, asset::lod's `Lod::vertices`): the entries
    /// of the vertices in the subset, renumbered into it, ascending.
    pub fn subset(&self, subset: &[u32]) -> MorphTarget {
        let mut order: Vec<(u32, u32)> = subset.iter().enumerate().map(|(i, &v)| (v, i as u32)).collect();
        order.sort_unstable();
        let mut entries: Vec<(u32, usize)> = Vec::new();
        for (v, i) in order {
            if let Ok(e) = self.vertices.binary_search(&v) {
                entries.push((i, e));
            }
        }
        entries.sort_unstable();
        let pick = |d: &[Vec3]| if d.is_empty() { Vec::new() } else { entries.iter().map(|&(_, e)| d[e]).collect() };
        MorphTarget {
            name: self.name.clone(),
            vertices: entries.iter().map(|&(i, _)| i).collect(),
            positions: pick(&self.positions),
            normals: pick(&self.normals),
            tangents: pick(&self.tangents),
        }
    }
}

impl Primitive {
    /// The index of the morph target named `name`.
    pub fn morph_index(&self, name: &str) -> Option<usize> {
        self.morphs.iter().position(|m| m.name == name)
    }

    /// The most non-zero influences any vertex has (0 for an empty primitive).
    pub fn influences(&self) -> usize {
        self.weights.iter().map(|w| w.iter().filter(|&&x| x != 0.0).count()).max().unwrap_or(0)
    }

    /// How many of the vertices are the file's own (the first ones, in the file's order).
    pub fn file_vertex_count(&self) -> usize {
        if self.file_vertex.is_empty() {
            self.positions.len()
        } else {
            self.file_vertex.iter().enumerate().filter(|&(i, &f)| i as u32 == f).count()
        }
    }

    /// The file's vertex that vertex `v` is (a copy of).
    pub fn file_vertex_of(&self, v: u32) -> u32 {
        self.file_vertex.get(v as usize).copied().unwrap_or(v)
    }
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub base_color: Vec4,
    pub base_color_texture: Option<usize>,
    pub normal_texture: Option<usize>,
    pub normal_scale: f32,
    /// The bit of the attached prop this material belongs to (asset::props), if any.
    pub prop: Option<u32>,
    /// The base texture's alpha holds region codes (crowd::variety): 0 none, 1-4 skin, shirt,
    /// trousers, hair (as 64, 128, 191, 255).
    pub regions: bool,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec4::new(0.8, 0.8, 0.8, 1.0),
            base_color_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            prop: None,
            regions: false,
        }
    }
}

/// An RGBA8 image (not yet colour-space tagged: the material slot says sRGB or linear).
#[derive(Clone, Debug)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// Everything horde needs from one asset.
#[derive(Clone, Debug)]
pub struct Model {
    /// What the user named: a path or `builtin:humanoid`.
    pub source: String,
    pub skeleton: Skeleton,
    pub clips: Vec<Clip>,
    pub primitives: Vec<Primitive>,
    /// Always at least one (a default material is added when the file has none).
    pub materials: Vec<Material>,
    /// LODs authored in the file (MSFT_lod): `lods[k]` replaces `primitives` at LOD k+1, one
    /// primitive per primitive of LOD0, same skin and materials. Empty: LODs are generated.
    pub lods: Vec<Vec<Primitive>>,
    pub textures: Vec<Texture>,
    /// Named per-node layer masks (anim::mask): the built-in's `lower`, `upper`, `head` and
    /// `full`; a glTF model gets them from the scene or a layers file. A layer names one by
    /// index ([`crate::anim::Layer::mask`]).
    pub masks: Vec<Mask>,
    /// Reference poses of additive layers ([`crate::anim::Layer::additive`]): the built-in's
    /// additive clips against their first key; others from the scene or a layers file.
    pub additive: Vec<AdditivePose>,
    /// Named sockets (asset::props): the built-in's `hand.L`, `hand.R`, `head_top`, `back`
    /// and `carry`; others from a scene. Any node name is a socket too.
    pub sockets: Vec<props::Socket>,
    /// Props attached at sockets, one bit each in an instance's `props` mask.
    pub props: Vec<props::AttachedProp>,
    /// Props are drawn at LODs below this one and dropped from it on (4: never dropped).
    pub prop_lods: u32,
    /// Linear reference colours of the texture regions (skin, shirt, trousers, hair) when
    /// a material has region codes (the built-in): what crowd variety recolours from.
    pub region_colours: Option<[Vec3; 4]>,
    /// What the importer decided and a user should hear (`info` prints them): a BVH file's
    /// detected units, for one.
    pub notes: Vec<String>,
}

/// An sRGB-encoded colour (components 0 to 1) in linear light.
pub fn srgb_to_linear(c: Vec3) -> Vec3 {
    let f = |x: f32| if x <= 0.04045 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) };
    Vec3::new(f(c.x), f(c.y), f(c.z))
}

/// A layer mask: a weight in [0, 1] per skeleton node (anim::mask builds them from subtrees).
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    pub name: String,
    pub weights: Vec<f32>,
}

/// The reference pose an additive layer's deltas are taken against: delta rotation
/// q_ref^-1 q_clip, delta translation t_clip - t_ref, delta scale s_clip / s_ref.
#[derive(Clone, Debug, PartialEq)]
pub struct AdditivePose {
    /// What it is called where layers name it (the additive clip's own name for the
    /// built-in's, or `clip@reference` for one a layers file made).
    pub name: String,
    /// One local transform per skeleton node.
    pub pose: Vec<Transform>,
}

/// Most masks and additive reference poses one model can hold (the 16-bit fields of the
/// GPU's layer record, with 0xffff meaning none).
pub const MAX_MASKS: usize = 256;
pub const MAX_ADDITIVE_POSES: usize = 256;

impl Model {
    /// A model of these parts, with no masks, additive poses, sockets, props or texture
    /// regions (what a file brings; scenes and the built-in add the rest).
    pub fn new(
        source: String,
        skeleton: Skeleton,
        clips: Vec<Clip>,
        primitives: Vec<Primitive>,
        materials: Vec<Material>,
        textures: Vec<Texture>,
        lods: Vec<Vec<Primitive>>,
    ) -> Model {
        Model {
            source,
            skeleton,
            clips,
            primitives,
            materials,
            lods,
            textures,
            masks: Vec::new(),
            additive: Vec::new(),
            sockets: Vec::new(),
            props: Vec::new(),
            prop_lods: 3,
            region_colours: None,
            notes: Vec::new(),
        }
    }

    /// The index of the mask named `name`.
    pub fn mask_index(&self, name: &str) -> Option<u16> {
        self.masks.iter().position(|m| m.name == name).map(|i| i as u16)
    }
    /// The index of the additive reference pose named `name`.
    pub fn additive_index(&self, name: &str) -> Option<u16> {
        self.additive.iter().position(|m| m.name == name).map(|i| i as u16)
    }
    pub fn vertex_count(&self) -> usize {
        self.primitives.iter().map(|p| p.positions.len()).sum()
    }
    pub fn triangle_count(&self) -> usize {
        self.primitives.iter().map(|p| p.indices.len() / 3).sum()
    }
    pub fn has_skin(&self) -> bool {
        !self.skeleton.skins.is_empty()
    }
    /// Bind-pose bounding box of the body: every primitive but attached props (mesh space).
    pub fn bind_bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in self.primitives.iter().filter(|p| self.materials[p.material].prop.is_none()) {
            for v in &p.positions {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        (lo, hi)
    }

    /// Find a clip by name, or by index written as a number (unnamed clips), or `#N`.
    pub fn find_clip(&self, key: &str) -> Option<usize> {
        if let Some(i) = self.clips.iter().position(|c| c.name.as_deref() == Some(key)) {
            return Some(i);
        }
        let k = key.strip_prefix('#').unwrap_or(key);
        k.parse::<usize>().ok().filter(|&i| i < self.clips.len())
    }
}

/// How [`load_with`] reads files whose format leaves something open.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// BVH: metres per file unit (`None`: detected from the skeleton's height).
    pub bvh_scale: Option<f32>,
}

/// Load an asset: `builtin:humanoid`, a `.glb` / `.gltf` path, or a `.bvh` motion capture
/// (skeleton and clip, no mesh), with default [`LoadOptions`]. Nothing baked is attached (the
/// built-in humanoid's normal map: `runtime::load::load_asset`).
pub fn load(source: &str) -> Result<Model> {
    load_with(source, &LoadOptions::default())
}

/// [`load`] with options.
pub fn load_with(source: &str, opts: &LoadOptions) -> Result<Model> {
    let path = Path::new(source);
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
        return contain::contain_panics(path, || bvh::import(path, opts.bvh_scale));
    }
    if source == "builtin:humanoid" {
        return Ok(builtin::build_humanoid());
    }
    if let Some(name) = source.strip_prefix("builtin:") {
        return builtin::build(name).ok_or_else(|| {
            AssetError::invalid(
                Path::new(source),
                format!("unknown built-in '{name}' (known: {})", builtin::NAMES.join(", ")),
            )
        });
    }
    contain::contain_panics(path, || gltf_import::import(path))
}

impl Model {
    /// Check the invariants every later stage relies on (so the GPU passes and the oracle can
    /// index without checks): parents precede children, every index in range, attribute
    /// arrays of equal length, triangle lists, weights that sum to 1, limits respected.
    pub fn validate(&self) -> Result<()> {
        let err = |msg: String| AssetError::invalid(Path::new(&self.source), msg);
        self.skeleton.validate().map_err(err)?;
        let nodes = self.skeleton.nodes.len();
        for (ci, clip) in self.clips.iter().enumerate() {
            validate_clip(clip, nodes).map_err(|m| err(format!("clip {}: {m}", clip.label(ci))))?;
        }
        if self.materials.is_empty() {
            return Err(err("no materials (a default one must be added)".into()));
        }
        for (mi, m) in self.materials.iter().enumerate() {
            for t in [m.base_color_texture, m.normal_texture].into_iter().flatten() {
                if t >= self.textures.len() {
                    return Err(err(format!("material {mi} uses texture {t} of {}", self.textures.len())));
                }
            }
        }
        for (ti, t) in self.textures.iter().enumerate() {
            if t.rgba.len() != t.width as usize * t.height as usize * 4 {
                return Err(err(format!("texture {ti} has {} bytes for {}x{} RGBA8", t.rgba.len(), t.width, t.height)));
            }
        }
        for (ci, clip) in self.clips.iter().enumerate() {
            for (i, ch) in clip.morph_weights.iter().enumerate() {
                let file_node = self.skeleton.nodes[ch.node as usize].source_node;
                let mut prims = self.primitives.iter().filter(|p| p.source_node == file_node).peekable();
                if prims.peek().is_none() || prims.any(|p| p.morphs.len() != ch.targets as usize) {
                    let msg = format!(
                        "clip {}: morph-weights channel {i} has {} weights per key, but node {} '{}' has no primitive with that many morph targets",
                        clip.label(ci),
                        ch.targets,
                        ch.node,
                        self.skeleton.nodes[ch.node as usize].name
                    );
                    return Err(err(msg));
                }
            }
        }
        let palette = self.skeleton.palette.len();
        for (pi, p) in self.primitives.iter().enumerate() {
            validate_primitive(p, palette, self.materials.len()).map_err(|m| err(format!("primitive {pi}: {m}")))?;
        }
        for (l, level) in self.lods.iter().enumerate() {
            for (pi, p) in level.iter().enumerate() {
                validate_primitive(p, palette, self.materials.len())
                    .map_err(|m| err(format!("LOD{} (MSFT_lod) primitive {pi}: {m}", l + 1)))?;
            }
        }
        if self.vertex_count() > MAX_VERTICES {
            return Err(err(format!("{} vertices; the limit is {MAX_VERTICES}", self.vertex_count())));
        }
        Ok(())
    }
}

impl Skeleton {
    /// Node order, skin and palette references, limits. Errors are bare messages; the caller
    /// adds the path.
    fn validate(&self) -> std::result::Result<(), String> {
        let n = self.nodes.len();
        if n > MAX_NODES {
            return Err(format!("{n} nodes; the limit is {MAX_NODES}"));
        }
        for (i, node) in self.nodes.iter().enumerate() {
            if node.parent.is_some_and(|p| p as usize >= i) {
                return Err(format!("node {i} '{}' does not come after its parent", node.name));
            }
        }
        for (si, s) in self.skins.iter().enumerate() {
            if s.joints.len() != s.inverse_bind.len() {
                return Err(format!("skin {si}: {} joints, {} inverse binds", s.joints.len(), s.inverse_bind.len()));
            }
            if s.joints.iter().any(|&j| j as usize >= n) {
                return Err(format!("skin {si} has a joint outside the skeleton"));
            }
        }
        if self.palette.len() > MAX_PALETTE {
            return Err(format!("{} palette entries; the limit is {MAX_PALETTE}", self.palette.len()));
        }
        for (i, &e) in self.palette.iter().enumerate() {
            let ok = match e {
                PaletteEntry::Joint { skin, joint } => {
                    self.skins.get(skin as usize).is_some_and(|s| (joint as usize) < s.joints.len())
                }
                PaletteEntry::Rigid { node } => (node as usize) < n,
            };
            if !ok {
                return Err(format!("palette entry {i} ({e:?}) points nowhere"));
            }
        }
        Ok(())
    }
}

fn validate_clip(clip: &Clip, nodes: usize) -> std::result::Result<(), String> {
    if !(clip.duration.is_finite() && clip.duration >= 0.0) {
        return Err(format!("duration {} is not a finite non-negative number", clip.duration));
    }
    for (i, ch) in clip.channels.iter().enumerate() {
        if ch.node as usize >= nodes {
            return Err(format!("channel {i} targets node {} of {nodes}", ch.node));
        }
        if ch.times.is_empty() || ch.times.iter().any(|t| !t.is_finite()) {
            return Err(format!("channel {i} has no keys or a non-finite key time"));
        }
        if ch.times.windows(2).any(|w| w[1] < w[0]) {
            return Err(format!("channel {i} has decreasing key times"));
        }
        let per_key = if ch.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
        if ch.values.len() != ch.times.len() * per_key {
            return Err(format!("channel {i}: {} values for {} keys", ch.values.len(), ch.times.len()));
        }
        if ch.values.iter().any(|v| !v.is_finite()) {
            return Err(format!("channel {i} has a non-finite value"));
        }
    }
    for (i, ch) in clip.morph_weights.iter().enumerate() {
        if ch.node as usize >= nodes {
            return Err(format!("morph-weights channel {i} targets node {} of {nodes}", ch.node));
        }
        if ch.times.is_empty() || ch.times.iter().any(|t| !t.is_finite()) || ch.times.windows(2).any(|w| w[1] < w[0]) {
            return Err(format!("morph-weights channel {i} has no keys, a non-finite or a decreasing key time"));
        }
        let per_key = if ch.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
        let want = ch.times.len() * ch.targets as usize * per_key;
        if ch.targets == 0 || ch.values.len() != want {
            let (n, k, t) = (ch.values.len(), ch.times.len(), ch.targets);
            return Err(format!("morph-weights channel {i}: {n} values for {k} keys x {t} targets (x {per_key})"));
        }
        if ch.values.iter().any(|v| !v.is_finite()) {
            return Err(format!("morph-weights channel {i} has a non-finite value"));
        }
    }
    Ok(())
}

fn validate_primitive(p: &Primitive, palette: usize, materials: usize) -> std::result::Result<(), String> {
    let n = p.positions.len();
    let lens = [p.normals.len(), p.tangents.len(), p.uvs.len(), p.joints.len(), p.weights.len()];
    if lens.iter().any(|&l| l != n) {
        return Err(format!(
            "attribute arrays differ in length: {n} positions, [normals, tangents, uvs, joints, weights] = {lens:?}"
        ));
    }
    if !p.indices.len().is_multiple_of(3) {
        return Err(format!("{} indices is not a triangle list", p.indices.len()));
    }
    if let Some(i) = p.indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {i} >= vertex count {n}"));
    }
    if p.material >= materials {
        return Err(format!("material {} of {materials}", p.material));
    }
    if p.joints.iter().flatten().any(|&j| j as usize >= palette) {
        return Err(format!("a joint index is outside the palette ({palette} entries)"));
    }
    for (v, w) in p.weights.iter().enumerate() {
        let sum: f32 = w.iter().sum();
        if w.iter().any(|x| !x.is_finite()) || (sum - 1.0).abs() > 1e-3 {
            return Err(format!("vertex {v} has weights {w:?} (must be finite and sum to 1)"));
        }
    }
    validate_morphs(p)
}

/// Sparse targets well formed (ascending vertices in range, one delta per vertex, finite),
/// within [`MAX_MORPH_TARGETS`], and default weights for each (or none).
fn validate_morphs(p: &Primitive) -> std::result::Result<(), String> {
    let n = p.positions.len();
    if p.morphs.len() > MAX_MORPH_TARGETS {
        return Err(format!("{} morph targets; the limit is {MAX_MORPH_TARGETS}", p.morphs.len()));
    }
    if !p.morph_weights.is_empty() && p.morph_weights.len() != p.morphs.len() {
        return Err(format!("{} morph weights for {} morph targets", p.morph_weights.len(), p.morphs.len()));
    }
    if p.morph_weights.iter().any(|w| !w.is_finite()) {
        return Err("a morph weight is not finite".into());
    }
    for (k, m) in p.morphs.iter().enumerate() {
        let e = m.vertices.len();
        if m.positions.len() != e || ![0, e].contains(&m.normals.len()) || ![0, e].contains(&m.tangents.len()) {
            return Err(format!(
                "morph target {k}: {e} vertices but {} / {} / {} position / normal / tangent deltas",
                m.positions.len(),
                m.normals.len(),
                m.tangents.len()
            ));
        }
        if m.vertices.windows(2).any(|w| w[1] <= w[0]) || m.vertices.last().is_some_and(|&v| v as usize >= n) {
            return Err(format!("morph target {k}: vertices not ascending or outside the {n} vertices"));
        }
        if m.positions.iter().chain(&m.normals).chain(&m.tangents).any(|d| !d.is_finite()) {
            return Err(format!("morph target {k} has a non-finite delta"));
        }
    }
    Ok(())
}
