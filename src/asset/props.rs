//! Sockets and props, Quake 3's tags: a socket is a node plus a local offset; a prop is a
//! mesh carried rigidly at a socket.
//!
//! Attaching a prop appends to the character a socket node (a child of the socket's node,
//! its rest transform the socket's offset, never animated) and the prop's primitives, bound
//! rigidly to that node through a new palette entry. So the fk pass computes the socket's
//! world matrix as one more palette entry, the skin pass moves the prop with its character,
//! the cull pass culls it with its character and the LODs include it (props are dropped at
//! [`Model::prop_lods`] and coarser), with no readback. Each attached prop has a bit; an
//! instance's `props` mask says which of them it carries, and the draw pass drops the
//! triangles of the others.
//!
//! Props come from a glTF file (its meshes at their rest pose, materials and textures, normal
//! maps included) or are built in: `builtin:sword`, `builtin:rifle`, `builtin:box`,
//! `builtin:hat`, `builtin:backpack`, generated here with UVs and a small texture. A built-in
//! prop's origin is where it is held (grip, bottom of a hat, front of a backpack, centre of a
//! box), +Z is its forward (a blade or barrel) and +Y its up.

use super::{
    single_weight, AssetError, Material, Model, PaletteEntry, Primitive, SkelNode, Texture, Transform, MAX_NODES,
    MAX_PALETTE,
};
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};

/// Most props one character can carry (the bits of an instance's `props` mask).
pub const MAX_PROPS: usize = 32;
/// Names of the built-in props (`builtin:NAME`).
pub const BUILTIN_PROPS: &[&str] = &["sword", "rifle", "box", "hat", "backpack"];

/// A named attachment point: `node` and a local offset from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Socket {
    pub name: String,
    pub node: u32,
    pub offset: Transform,
}

/// A prop attached to the character at a socket.
#[derive(Clone, Debug, PartialEq)]
pub struct AttachedProp {
    /// What it was made from (`builtin:rifle`, a path).
    pub source: String,
    pub socket: String,
    /// The socket node added for it.
    pub node: u32,
    /// Its bit in an instance's `props` mask.
    pub bit: u32,
}

/// A prop's geometry in its own space, before it is attached.
#[derive(Clone, Debug)]
pub struct PropMesh {
    pub source: String,
    pub primitives: Vec<Primitive>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
}

impl Model {
    /// The socket named `name`: a defined socket, else any node of that name (offset
    /// identity: every named node is a socket).
    pub fn socket(&self, name: &str) -> Option<Socket> {
        if let Some(s) = self.sockets.iter().find(|s| s.name == name) {
            return Some(s.clone());
        }
        self.skeleton.find(name).map(|node| Socket { name: name.to_string(), node, offset: Transform::IDENTITY })
    }

    /// Attach `prop` at the socket `socket`; returns its bit. Fails naming the socket or the
    /// limit that does not allow it.
    pub fn attach(&mut self, prop: &PropMesh, socket: &str) -> Result<u32, AssetError> {
        let err = |msg: String| AssetError::Invalid { path: self.source.clone().into(), msg };
        let s = self.socket(socket).ok_or_else(|| {
            let mut names: Vec<&str> = self.sockets.iter().map(|s| s.name.as_str()).collect();
            names.truncate(12);
            err(format!("no socket or node '{socket}' (sockets: {}; any node name is one too)", names.join(", ")))
        })?;
        if self.props.len() >= MAX_PROPS {
            return Err(err(format!("more than {MAX_PROPS} props on one character")));
        }
        if self.skeleton.nodes.len() >= MAX_NODES || self.skeleton.palette.len() >= MAX_PALETTE {
            return Err(err(format!("no room for a socket node ({MAX_NODES} nodes / {MAX_PALETTE} palette entries)")));
        }
        let node = self.skeleton.nodes.len() as u32;
        self.skeleton.nodes.push(SkelNode {
            name: format!("{socket}:{}", prop.source),
            source_node: usize::MAX,
            parent: Some(s.node),
            rest: s.offset,
        });
        // The new node is covered by the masks as its parent is, and keeps its rest pose in
        // every additive reference (it is never animated).
        for m in &mut self.masks {
            let w = m.weights[s.node as usize];
            m.weights.push(w);
        }
        for a in &mut self.additive {
            a.pose.push(s.offset);
        }
        let palette = self.skeleton.palette.len() as u16;
        self.skeleton.palette.push(PaletteEntry::Rigid { node });
        let bit = self.props.len() as u32;
        let (tex0, mat0) = (self.textures.len(), self.materials.len());
        self.textures.extend(prop.textures.iter().cloned());
        self.materials.extend(prop.materials.iter().map(|m| Material {
            base_color_texture: m.base_color_texture.map(|t| t + tex0),
            normal_texture: m.normal_texture.map(|t| t + tex0),
            prop: Some(bit),
            ..m.clone()
        }));
        for p in &prop.primitives {
            let n = p.positions.len();
            self.primitives.push(Primitive {
                source_node: usize::MAX,
                skinned: false,
                joints: vec![[palette; super::MAX_INFLUENCES]; n],
                weights: vec![single_weight(); n],
                material: p.material + mat0,
                ..p.clone()
            });
        }
        self.props.push(AttachedProp { source: prop.source.clone(), socket: socket.to_string(), node, bit });
        Ok(bit)
    }
}

/// A prop by name: `builtin:NAME` or a glTF file (flattened at its rest pose).
pub fn load_prop(name: &str) -> Result<PropMesh, AssetError> {
    if let Some(b) = name.strip_prefix("builtin:") {
        return builtin_prop(b).ok_or_else(|| AssetError::Invalid {
            path: name.into(),
            msg: format!("no built-in prop '{b}' (built-in props: {})", BUILTIN_PROPS.join(", ")),
        });
    }
    let m = super::load(name)?;
    Ok(flatten(&m))
}

/// A model's primitives at its rest pose in its own model space (skinned ones skinned with
/// the rest palette, rigid ones moved by their node), with its materials and textures.
pub fn flatten(m: &Model) -> PropMesh {
    let skel = &m.skeleton;
    let mut global = vec![Mat4::IDENTITY; skel.nodes.len()];
    for (i, n) in skel.nodes.iter().enumerate() {
        let local = n.rest.to_mat4();
        global[i] = n.parent.map_or(local, |p| global[p as usize] * local);
    }
    let palette: Vec<Mat4> =
        skel.palette.iter().map(|&e| global[skel.palette_node(e) as usize] * skel.palette_inverse_bind(e)).collect();
    let primitives = m
        .primitives
        .iter()
        .map(|p| {
            let mut q = p.clone();
            for v in 0..p.positions.len() {
                let mut mat = Mat4::ZERO;
                for k in 0..super::MAX_INFLUENCES {
                    if p.weights[v][k] > 0.0 {
                        mat += palette[p.joints[v][k] as usize] * p.weights[v][k];
                    }
                }
                q.positions[v] = mat.transform_point3(p.positions[v]);
                q.normals[v] = mat.transform_vector3(p.normals[v]).normalize_or(Vec3::Y);
                if let Some(t) = q.tangents.get_mut(v) {
                    let d = mat.transform_vector3(t.truncate()).normalize_or(Vec3::X);
                    *t = d.extend(t.w);
                }
            }
            q.joints = vec![[0; super::MAX_INFLUENCES]; p.positions.len()];
            q.weights = vec![single_weight(); p.positions.len()];
            q
        })
        .collect();
    PropMesh { source: m.source.clone(), primitives, materials: m.materials.clone(), textures: m.textures.clone() }
}

// ---------------------------------------------------------------------------------------------
// Built-in props: boxes and cylinders, each face mapped to a colour cell of a small texture.
// ---------------------------------------------------------------------------------------------

/// Texture cells (4 x 4 grid over a 32 x 32 texture): which colour a part is painted with.
#[derive(Clone, Copy)]
enum Paint {
    Steel = 0,
    DarkSteel = 1,
    Wood = 2,
    Leather = 3,
    Cardboard = 4,
    Tape = 5,
    Felt = 6,
    Band = 7,
    Canvas = 8,
    Strap = 9,
    Brass = 10,
}

const COLOURS: [[u8; 3]; 11] = [
    [188, 192, 198],
    [70, 74, 80],
    [120, 78, 44],
    [74, 44, 26],
    [176, 134, 84],
    [210, 190, 140],
    [44, 52, 70],
    [140, 40, 34],
    [86, 104, 60],
    [52, 40, 30],
    [196, 160, 70],
];

const CELLS: u32 = 4;
const CELL_PX: u32 = 8;

fn prop_texture(name: &str) -> Texture {
    let side = CELLS * CELL_PX;
    let mut rgba = vec![255u8; (side * side * 4) as usize];
    for y in 0..side {
        for x in 0..side {
            let cell = ((y / CELL_PX) * CELLS + x / CELL_PX) as usize;
            let c = COLOURS.get(cell).copied().unwrap_or([128, 128, 128]);
            // A faint grain so flat parts are not perfectly flat in colour.
            let g = 1.0 + 0.05 * (((x * 7 + y * 13) % 5) as f32 / 4.0 - 0.5);
            let o = ((y * side + x) * 4) as usize;
            for k in 0..3 {
                rgba[o + k] = (c[k] as f32 * g).clamp(0.0, 255.0) as u8;
            }
        }
    }
    Texture { name: format!("{name}_base_color"), width: side, height: side, rgba }
}

/// The UV centre of a paint's cell (each face samples one flat colour).
fn cell_uv(p: Paint) -> Vec2 {
    let i = p as u32;
    Vec2::new(((i % CELLS) as f32 + 0.5) / CELLS as f32, ((i / CELLS) as f32 + 0.5) / CELLS as f32)
}

#[derive(Default)]
struct Builder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    indices: Vec<u32>,
}

impl Builder {
    /// One quad, counter-clockwise seen from `n`, its UVs spread a little around the cell
    /// centre (so tangents are defined) within the cell.
    fn quad(&mut self, c: [Vec3; 4], n: Vec3, paint: Paint) {
        let base = self.positions.len() as u32;
        let uv = cell_uv(paint);
        let d = 0.3 / CELLS as f32;
        let corners = [Vec2::new(-d, -d), Vec2::new(d, -d), Vec2::new(d, d), Vec2::new(-d, d)];
        for (k, p) in c.iter().enumerate() {
            self.positions.push(*p);
            self.normals.push(n);
            self.uvs.push(uv + corners[k]);
        }
        self.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// An axis-aligned box from `lo` to `hi`.
    fn cuboid(&mut self, lo: Vec3, hi: Vec3, paint: Paint) {
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let (a, b) = (lo, hi);
        self.quad([p(b.x, a.y, a.z), p(b.x, b.y, a.z), p(b.x, b.y, b.z), p(b.x, a.y, b.z)], Vec3::X, paint);
        self.quad([p(a.x, a.y, b.z), p(a.x, b.y, b.z), p(a.x, b.y, a.z), p(a.x, a.y, a.z)], -Vec3::X, paint);
        self.quad([p(a.x, b.y, a.z), p(a.x, b.y, b.z), p(b.x, b.y, b.z), p(b.x, b.y, a.z)], Vec3::Y, paint);
        self.quad([p(a.x, a.y, b.z), p(a.x, a.y, a.z), p(b.x, a.y, a.z), p(b.x, a.y, b.z)], -Vec3::Y, paint);
        self.quad([p(b.x, a.y, b.z), p(b.x, b.y, b.z), p(a.x, b.y, b.z), p(a.x, a.y, b.z)], Vec3::Z, paint);
        self.quad([p(a.x, a.y, a.z), p(a.x, b.y, a.z), p(b.x, b.y, a.z), p(b.x, a.y, a.z)], -Vec3::Z, paint);
    }

    /// A closed cylinder about +Y from `y0` to `y1`, radius `r`, centred on (x, z) = `c`.
    fn cylinder(&mut self, c: Vec2, r: f32, y0: f32, y1: f32, sides: u32, paint: Paint) {
        let at = |k: u32, y: f32| {
            let a = std::f32::consts::TAU * k as f32 / sides as f32;
            Vec3::new(c.x + r * a.cos(), y, c.y + r * a.sin())
        };
        for k in 0..sides {
            let (p0, p1) = (at(k, y0), at(k + 1, y0));
            let (q0, q1) = (at(k, y1), at(k + 1, y1));
            let n = (((p0 + p1) * 0.5) - Vec3::new(c.x, y0, c.y)).normalize();
            self.quad([p0, q0, q1, p1], n, paint);
            let (m0, m1) = (Vec3::new(c.x, y1, c.y), Vec3::new(c.x, y0, c.y));
            self.quad([q0, m0, m0, q1], Vec3::Y, paint);
            self.quad([p1, m1, m1, p0], -Vec3::Y, paint);
        }
    }

    fn into_prop(self, name: &str) -> PropMesh {
        let n = self.positions.len();
        let mut prim = Primitive {
            source_node: usize::MAX,
            source_mesh: usize::MAX,
            source_primitive: 0,
            skinned: false,
            positions: self.positions,
            normals: self.normals,
            tangents: Vec::new(),
            uvs: self.uvs,
            joints: vec![[0; super::MAX_INFLUENCES]; n],
            weights: vec![single_weight(); n],
            indices: self.indices,
            material: 0,
            attributes: vec!["POSITION, NORMAL, TEXCOORD_0 (generated)".into()],
            file_vertex: Vec::new(),
            ..Default::default()
        };
        super::tangents::generate(&mut prim);
        PropMesh {
            source: format!("builtin:{name}"),
            primitives: vec![prim],
            materials: vec![Material {
                name: name.into(),
                base_color: Vec4::ONE,
                base_color_texture: Some(0),
                ..Material::default()
            }],
            textures: vec![prop_texture(name)],
        }
    }
}

/// A built-in prop by name (see [`BUILTIN_PROPS`]).
pub fn builtin_prop(name: &str) -> Option<PropMesh> {
    let mut b = Builder::default();
    let v = Vec3::new;
    match name {
        "sword" => {
            b.cuboid(v(-0.016, -0.016, -0.10), v(0.016, 0.016, 0.06), Paint::Leather);
            b.cuboid(v(-0.022, -0.022, -0.125), v(0.022, 0.022, -0.10), Paint::Brass);
            b.cuboid(v(-0.10, -0.018, 0.06), v(0.10, 0.018, 0.085), Paint::Brass);
            b.cuboid(v(-0.025, -0.005, 0.085), v(0.025, 0.005, 0.80), Paint::Steel);
            b.cuboid(v(-0.012, -0.004, 0.80), v(0.012, 0.004, 0.86), Paint::Steel);
        }
        "rifle" => {
            // Pistol grip at the origin, the barrel along +Z, the stock back along -Z.
            b.cuboid(v(-0.017, -0.11, -0.03), v(0.017, 0.0, 0.02), Paint::Wood);
            b.cuboid(v(-0.025, 0.0, -0.10), v(0.025, 0.07, 0.36), Paint::DarkSteel);
            b.cuboid(v(-0.022, -0.06, -0.40), v(0.022, 0.06, -0.10), Paint::Wood);
            b.cuboid(v(-0.02, -0.12, 0.10), v(0.02, 0.0, 0.16), Paint::DarkSteel);
            b.cuboid(v(-0.028, -0.015, 0.16), v(0.028, 0.04, 0.45), Paint::Wood);
            b.cuboid(v(-0.011, 0.02, 0.36), v(0.011, 0.042, 0.78), Paint::DarkSteel);
        }
        "box" => {
            b.cuboid(v(-0.16, -0.14, -0.16), v(0.16, 0.14, 0.16), Paint::Cardboard);
            b.cuboid(v(-0.161, 0.14, -0.035), v(0.161, 0.143, 0.035), Paint::Tape);
        }
        "hat" => {
            b.cylinder(Vec2::ZERO, 0.17, 0.0, 0.012, 14, Paint::Felt);
            b.cylinder(Vec2::ZERO, 0.105, 0.012, 0.035, 12, Paint::Band);
            b.cylinder(Vec2::ZERO, 0.10, 0.035, 0.14, 12, Paint::Felt);
        }
        "backpack" => {
            // Its front (against the back) at z = 0, hanging down from the origin.
            b.cuboid(v(-0.15, -0.42, -0.16), v(0.15, 0.0, 0.0), Paint::Canvas);
            b.cuboid(v(-0.12, -0.36, -0.22), v(0.12, -0.16, -0.16), Paint::Canvas);
            b.cuboid(v(-0.11, -0.40, 0.0), v(-0.07, 0.0, 0.02), Paint::Strap);
            b.cuboid(v(0.07, -0.40, 0.0), v(0.11, 0.0, 0.02), Paint::Strap);
        }
        _ => return None,
    }
    Some(b.into_prop(name))
}

/// A socket from a translation (m) and XYZ Euler angles (degrees).
pub fn socket_at(name: &str, node: u32, translation: Vec3, rotation_deg: Vec3) -> Socket {
    let r = rotation_deg * (std::f32::consts::PI / 180.0);
    let rotation = Quat::from_euler(glam::EulerRot::XYZ, r.x, r.y, r.z);
    Socket { name: name.into(), node, offset: Transform { translation, rotation, scale: Vec3::ONE } }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin::build_humanoid;

    #[test]
    fn builtin_props_are_closed_textured_meshes() {
        for name in BUILTIN_PROPS {
            let p = builtin_prop(name).unwrap();
            let prim = &p.primitives[0];
            assert!(prim.indices.len() >= 36 && prim.indices.len().is_multiple_of(3), "{name}");
            assert!(prim.indices.iter().all(|&i| (i as usize) < prim.positions.len()));
            assert_eq!(prim.tangents.len(), prim.positions.len(), "{name}: tangents");
            assert!(prim.uvs.iter().all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
            assert_eq!(p.textures[0].rgba.len(), 32 * 32 * 4);
        }
        assert!(builtin_prop("lance").is_none());
        assert!(load_prop("builtin:lance").unwrap_err().to_string().contains("no built-in prop 'lance'"));
    }

    #[test]
    fn attach_adds_a_socket_node_a_palette_entry_and_rigid_primitives() {
        let mut m = build_humanoid();
        let (nodes, pal, prims, mats) =
            (m.skeleton.nodes.len(), m.skeleton.palette.len(), m.primitives.len(), m.materials.len());
        let bit = m.attach(&builtin_prop("rifle").unwrap(), "hand.R").unwrap();
        assert_eq!(bit, 0);
        assert_eq!(m.skeleton.nodes.len(), nodes + 1);
        assert_eq!(m.skeleton.nodes[nodes].parent, m.skeleton.find("hand.R"));
        assert_eq!(m.skeleton.nodes[nodes].rest, m.socket("hand.R").unwrap().offset);
        assert_eq!(m.skeleton.palette[pal], PaletteEntry::Rigid { node: nodes as u32 });
        assert_eq!((m.primitives.len(), m.materials.len()), (prims + 1, mats + 1));
        assert_eq!(m.materials[mats].prop, Some(0));
        assert!(m.primitives[prims].joints.iter().all(|j| j[0] == pal as u16));
        assert!(m.masks.iter().all(|k| k.weights.len() == nodes + 1));
        assert_eq!(m.attach(&builtin_prop("hat").unwrap(), "head_top").unwrap(), 1);
        let e = m.attach(&builtin_prop("hat").unwrap(), "tail").unwrap_err().to_string();
        assert!(e.contains("no socket or node 'tail'"), "{e}");
        // Any node name is a socket.
        assert_eq!(m.socket("forearm.L").unwrap().offset, Transform::IDENTITY);
    }
}
