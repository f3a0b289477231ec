//! Per-character GPU data, uploaded once: skeleton, clips, bind-pose vertices, indices,
//! materials and textures. Read by every pass.

use super::tables::{clip_table, key_grid, skeleton_table};
use super::types::{oct_encode, ChannelRefGpu, ExtraInfluencesGpu, MaterialGpu, SkinVertexGpu, EXTRA_INFLUENCES_BIT};
use crate::asset::{ChannelPath, Interpolation, Model};
use crate::gpu::{Buffer, Context, Image, Result, Table};
use ash::vk;
use bytemuck::cast_slice;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One indexed draw of one primitive (all instances at once).
#[derive(Clone, Copy, Debug)]
pub struct DrawRange {
    pub first_index: u32,
    pub index_count: u32,
    /// Base of the primitive's vertices in the character's vertex array.
    pub vertex_offset: i32,
    pub material: usize,
}

pub struct GpuMaterial {
    pub uniform: Buffer,
    pub base: Arc<Image>,
    pub normal: Arc<Image>,
}

pub struct GpuCharacter {
    pub node_count: u32,
    pub palette_count: u32,
    /// LOD0 vertices (the mesh as imported).
    pub vertex_count: u32,
    pub clip_count: u32,
    pub clip_durations: Vec<f32>,
    /// Clips, rest pose, masks and additive references as the sample pass reads them
    /// ([`clip_table`]).
    pub clips: Table,
    /// Every channel's keys are evenly spaced ([`key_grid`]): the sample pass needs no key
    /// search.
    pub key_grid: bool,
    /// Some clip animates a scale (else the sample pass takes every scale from the rest pose).
    pub animates_scale: bool,
    /// Some channel is CUBICSPLINE (else the sample pass runs its variant without the
    /// Hermite stage).
    pub cubic: bool,
    /// Layer masks, mask * node_count + node (at least one value).
    /// Additive reference poses, (pose * node_count + node) * 3 + path (at least one).
    /// The skeleton as FK reads it ([`skeleton_table`]).
    pub skeleton: Table,
    /// Bind-pose vertices of every LOD, three texels each (`SkinVertexGpu::texels`).
    pub vertices: Table,
    /// Influences 4-7 of the vertices with more than 4 (passes::types::ExtraInfluencesGpu).
    pub extra_influences: Buffer,
    /// Whether any vertex has more than 4 influences (the skin pass's wide variant).
    pub wide_influences: bool,
    pub attrs: Buffer,
    pub indices: Buffer,
    /// LOD0..LOD3: vertex ranges and draws.
    pub lods: Vec<LodLevel>,
    /// Per LOD, where each of its vertices comes from (for checks against the oracle).
    pub lod_sources: Vec<Vec<VertexSource>>,
    /// Conservative animated bounding sphere, model space: centre xyz, radius w.
    pub bounds: [f32; 4],
    /// The same without props: the size whose projection picks the LOD.
    pub lod_radius: f32,
    pub materials: Vec<GpuMaterial>,
    /// Morph targets (passes::morph): their count over all primitives, the (LOD, target) records and vertex lists, and the deltas (16-byte
    /// placeholders when the character has none).
    pub morph_targets: u32,
    pub morph_vertex_base: u32,
    pub morph_index: Buffer,
    pub morph_deltas: Buffer,
    /// Bytes of device memory this character holds.
    pub bytes: u64,
}

const STORAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::STORAGE_BUFFER;

fn interp_code(i: Interpolation) -> u32 {
    match i {
        Interpolation::Step => 0,
        Interpolation::Linear => 1,
        Interpolation::CubicSpline => 2,
    }
}

fn path_code(p: ChannelPath) -> usize {
    match p {
        ChannelPath::Translation => 0,
        ChannelPath::Rotation => 1,
        ChannelPath::Scale => 2,
    }
}

/// Flatten clips into the (clip, node, path) channel table and the key arrays.
pub fn channel_table(model: &Model) -> (Vec<ChannelRefGpu>, Vec<f32>, Vec<[f32; 4]>) {
    let nodes = model.skeleton.nodes.len();
    let mut table = vec![ChannelRefGpu::default(); model.clips.len().max(1) * nodes * 3];
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (c, clip) in model.clips.iter().enumerate() {
        for ch in &clip.channels {
            table[(c * nodes + ch.node as usize) * 3 + path_code(ch.path)] = ChannelRefGpu {
                time_offset: times.len() as u32,
                value_offset: values.len() as u32,
                key_count: ch.times.len() as u32,
                interpolation: interp_code(ch.interpolation),
            };
            times.extend_from_slice(&ch.times);
            values.extend(ch.values.iter().map(|v| v.to_array()));
        }
    }
    (table, times, values)
}

/// LOD levels per character: LOD0 is the mesh as imported, LOD1..LOD3 come from
/// meshoptimizer's simplifier (asset::lod), as index buffers over subsets of the original
/// vertices, so every kept vertex keeps its skin weights, normal, tangent and UV.
pub const LOD_LEVELS: usize = 4;

/// One LOD level: its range in the LOD vertex arrays and one draw per primitive.
#[derive(Clone, Debug, Default)]
pub struct LodLevel {
    pub vertex_offset: u32,
    pub vertex_count: u32,
    pub triangles: u32,
    /// Simplifier error relative to the mesh extent (0 for LOD0), worst primitive.
    pub error: f32,
    /// Per primitive: indices local to the primitive's vertices in this level, whose base
    /// within the level is `vertex_offset` of the DrawRange.
    pub draws: Vec<DrawRange>,
}

/// Where a LOD vertex comes from: a vertex of LOD0's primitive `prim` (generated LODs are
/// subsets of it), or of the authored LOD primitive `model.lods[level - 1][prim]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexSource {
    pub prim: u32,
    pub vertex: u32,
    /// 0: LOD0's primitive; l > 0: the file's authored LOD l (MSFT_lod).
    pub authored_level: u32,
}

/// All LOD levels of a character packed for the GPU.
pub struct LodMeshes {
    pub verts: Vec<SkinVertexGpu>,
    /// Influences 4-7 of the vertices that have more than 4 (at least one record, so the
    /// buffer is never empty).
    pub extra: Vec<ExtraInfluencesGpu>,
    pub attrs: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
    pub levels: Vec<LodLevel>,
    /// Per LOD, per vertex of the level: its source (what the oracle skins to check it).
    pub sources: Vec<Vec<VertexSource>>,
}

fn pack_vertex(
    p: &crate::asset::Primitive,
    i: usize,
    extra: &mut Vec<ExtraInfluencesGpu>,
) -> (SkinVertexGpu, [f32; 4]) {
    let (pos, j, w) = (p.positions[i], p.joints[i], p.weights[i]);
    let mut v = SkinVertexGpu {
        px: pos.x,
        py: pos.y,
        pz: pos.z,
        normal: oct_encode(p.normals[i]),
        tangent: oct_encode(p.tangents[i].truncate()),
        joints01: j[0] as u32 | (j[1] as u32) << 16,
        joints23: j[2] as u32 | (j[3] as u32) << 16,
        w0: w[0],
        w1: w[1],
        w2: w[2],
        w3: w[3],
    };
    if w[4..].iter().any(|&x| x != 0.0) {
        // More than 4 influences: w3 moves to the extra record and its slot holds the index.
        v.joints01 |= EXTRA_INFLUENCES_BIT;
        v.w3 = f32::from_bits(extra.len() as u32);
        extra.push(ExtraInfluencesGpu {
            w3: w[3],
            joints45: j[4] as u32 | (j[5] as u32) << 16,
            joints67: j[6] as u32 | (j[7] as u32) << 16,
            w4: w[4],
            w5: w[5],
            w6: w[6],
            w7: w[7],
            _pad: 0,
        });
    }
    let uv = p.uvs[i];
    (v, [uv.x, uv.y, if p.tangents[i].w < 0.0 { -1.0 } else { 1.0 }, 0.0])
}

/// Build LOD0 (as imported) and LOD1..3 at `ratios` of the triangles.
pub fn build_lods(model: &Model, ratios: &[f32; 3]) -> LodMeshes {
    // Generated LODs only where the file brings none (MSFT_lod).
    let simplified: Vec<Vec<crate::asset::lod::Lod>> = if model.lods.len() >= LOD_LEVELS - 1 {
        vec![Vec::new(); model.primitives.len()]
    } else {
        model.primitives.iter().map(|p| crate::asset::lod::generate_lods(p, ratios)).collect()
    };
    let mut m = LodMeshes {
        verts: Vec::new(),
        extra: Vec::new(),
        attrs: Vec::new(),
        indices: Vec::new(),
        levels: Vec::new(),
        sources: Vec::new(),
    };
    for l in 0..LOD_LEVELS {
        let mut level = LodLevel { vertex_offset: m.verts.len() as u32, ..Default::default() };
        let mut base = 0u32;
        let mut sources = Vec::new();
        for (pi, p) in model.primitives.iter().enumerate() {
            // An authored LOD (MSFT_lod) brings its own vertices; a generated one indexes a
            // subset of LOD0's.
            let authored = if l > 0 { model.lods.get(l - 1).map(|lv| &lv[pi]) } else { None };
            let all: Vec<u32>;
            let (src, vertices, local): (&crate::asset::Primitive, &[u32], &[u32]) = match authored {
                Some(a) => {
                    all = (0..a.positions.len() as u32).collect();
                    level.error = level.error.max(authored_error(p, a));
                    (a, &all, &a.indices)
                }
                None if l == 0 => {
                    all = (0..p.positions.len() as u32).collect();
                    (p, &all, &p.indices)
                }
                None => {
                    let lod = &simplified[pi][l - 1];
                    // A prop's error is relative to its own small extent: it does not choose
                    // the character's LOD distances (props are small and dropped early).
                    if model.materials[p.material].prop.is_none() {
                        level.error = level.error.max(lod.error);
                    }
                    (p, &lod.vertices, &lod.local_indices)
                }
            };
            // Props are dropped at `prop_lods` and coarser: no vertices, no triangles.
            let dropped = model.materials[p.material].prop.is_some() && l as u32 >= model.prop_lods;
            let (vertices, local) = if dropped { (&[][..], &[][..]) } else { (vertices, local) };
            let authored_level = if authored.is_some() { l as u32 } else { 0 };
            for &v in vertices {
                let (sv, a) = pack_vertex(src, v as usize, &mut m.extra);
                m.verts.push(sv);
                m.attrs.push(a);
                sources.push(VertexSource { prim: pi as u32, vertex: v, authored_level });
            }
            level.draws.push(DrawRange {
                first_index: m.indices.len() as u32,
                index_count: local.len() as u32,
                vertex_offset: base as i32,
                material: p.material,
            });
            m.indices.extend_from_slice(local);
            level.triangles += local.len() as u32 / 3;
            base += vertices.len() as u32;
        }
        level.vertex_count = base;
        m.levels.push(level);
        m.sources.push(sources);
    }
    if m.extra.is_empty() {
        m.extra.push(ExtraInfluencesGpu::default());
    }
    m
}

/// An error figure for an authored LOD, comparable to meshoptimizer's (a fraction of the mesh
/// extent): the largest distance from a LOD0 vertex to the nearest vertex of the LOD, over the
/// bind-pose bounding-box diagonal. Vertex-to-vertex, so an upper bound of the surface
/// distance; brute force, once per character at load.
pub fn authored_error(lod0: &crate::asset::Primitive, lod: &crate::asset::Primitive) -> f32 {
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY));
    for p in &lod0.positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let diag = (hi - lo).length().max(1e-9);
    let worst = lod0
        .positions
        .iter()
        .map(|p| lod.positions.iter().map(|q| p.distance_squared(*q)).fold(f32::INFINITY, f32::min))
        .fold(0.0, f32::max);
    (worst.sqrt() / diag).max(1e-6)
}

/// The radius whose projection picks a character's LOD: half the diagonal of the body's
/// bind-pose box (props left out), the extent meshoptimizer's errors are relative to. (The
/// cull sphere, which must hold every pose of every clip and the props, is larger, and grows
/// with a raised arm or a rifle; LOD distances should not.)
pub fn lod_radius(model: &Model) -> f32 {
    let (lo, hi) = model.bind_bounds();
    if lo.x > hi.x {
        return 1.0;
    }
    (0.5 * (hi - lo).length()).max(1e-4)
}

/// A conservative bounding sphere (model space: centre, radius) of the character over every
/// clip: the oracle's skinned vertices at 24 times per clip plus each clip's end, 5 % margin.
pub fn animated_bounds(model: &Model) -> (glam::Vec3, f32) {
    use crate::anim::{self, Layer};
    let skel = &model.skeleton;
    let mut local = vec![crate::asset::Transform::IDENTITY; skel.nodes.len()];
    let mut mats = vec![glam::Mat4::IDENTITY; skel.nodes.len()];
    let mut pal = vec![glam::Mat4::IDENTITY; skel.palette.len()];
    let mut out = anim::SkinnedVertices::default();
    // Two passes over the same poses (box, then the farthest point from its centre), so no
    // pose's vertices are kept: 11 clips x 25 poses of the built-in were 11 MB, which made
    // the heap grow in `stress churn`.
    let mut each_pose = |f: &mut dyn FnMut(&[glam::Vec3])| {
        let mut pose = |layers: &[Layer]| {
            anim::sample_blended(skel, &model.clips, layers, &mut local);
            anim::local_to_model(skel, &local, &mut mats);
            anim::model_to_palette(skel, &mats, glam::Mat4::IDENTITY, &mut pal);
            for p in &model.primitives {
                anim::skin_primitive(p, &pal, &mut out);
                f(&out.positions);
            }
        };
        pose(&[]);
        for (c, clip) in model.clips.iter().enumerate() {
            for k in 0..=24 {
                pose(&[Layer::new(c as u32, clip.duration * k as f32 / 24.0, 1.0)]);
            }
        }
    };
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY));
    each_pose(&mut |pts| {
        for p in pts {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    });
    if lo.x > hi.x {
        return (glam::Vec3::ZERO, 1.0);
    }
    let centre = (lo + hi) * 0.5;
    let mut r = 0f32;
    each_pose(&mut |pts| r = pts.iter().map(|p| (*p - centre).length()).fold(r, f32::max));
    (centre, (r * 1.05).max(1e-4))
}

impl GpuCharacter {
    pub fn new(ctx: &Arc<Context>, model: &Model) -> Result<GpuCharacter> {
        let skel = &model.skeleton;
        let (table, times, values) = channel_table(model);
        let rest: Vec<[f32; 4]> = skel
            .nodes
            .iter()
            .flat_map(|n| {
                [
                    n.rest.translation.extend(0.0).to_array(),
                    n.rest.rotation.to_array(),
                    n.rest.scale.extend(0.0).to_array(),
                ]
            })
            .collect();
        let mut masks: Vec<f32> = model.masks.iter().flat_map(|m| m.weights.iter().copied()).collect();
        masks.resize(masks.len().max(1), 0.0);
        let mut refs: Vec<[f32; 4]> = model
            .additive
            .iter()
            .flat_map(|a| a.pose.iter())
            .flat_map(|t| [t.translation.extend(0.0).to_array(), t.rotation.to_array(), t.scale.extend(0.0).to_array()])
            .collect();
        refs.resize(refs.len().max(1), [0.0; 4]);
        let lods = build_lods(model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
        let (verts, attrs, indices) = (&lods.verts, &lods.attrs, &lods.indices);
        let (bounds_centre, bounds_radius) = animated_bounds(model);
        let morph = super::morph::MorphTables::new(model, &lods);
        let mut morph_index = morph.index.clone();
        morph_index.resize(morph_index.len().max(super::morph::RANGE_WORDS), 0);
        let mut morph_deltas = morph.deltas.clone();
        morph_deltas.resize(morph_deltas.len().max(1), Default::default());
        let up =
            |name: &str, data: &[u8], usage| Buffer::with_data(ctx, &format!("{}: {name}", model.source), data, usage);
        let mut c = GpuCharacter {
            node_count: skel.nodes.len() as u32,
            palette_count: skel.palette.len() as u32,
            vertex_count: lods.levels[0].vertex_count,
            clip_count: model.clips.len() as u32,
            clip_durations: model.clips.iter().map(|c| c.duration).collect(),
            animates_scale: model
                .clips
                .iter()
                .flat_map(|c| &c.channels)
                .any(|ch| matches!(ch.path, ChannelPath::Scale)),
            cubic: model
                .clips
                .iter()
                .flat_map(|c| &c.channels)
                .any(|ch| matches!(ch.interpolation, Interpolation::CubicSpline)),
            key_grid: model
                .clips
                .iter()
                .flat_map(|c| &c.channels)
                .all(|ch| key_grid(&ch.times) > 0.0 || ch.times.len() <= 2),
            clips: Table::with_data(
                ctx,
                &format!("{}: clips", model.source),
                &clip_table(&table, &times, &values, &rest, &masks, &refs),
            )?,
            skeleton: Table::with_data(ctx, &format!("{}: skeleton", model.source), &skeleton_table(skel))?,
            vertices: Table::with_data(
                ctx,
                &format!("{}: bind-pose vertices (all LODs)", model.source),
                &verts.iter().flat_map(|v| v.texels()).collect::<Vec<_>>(),
            )?,
            extra_influences: up("influences 4-7 (all LODs)", cast_slice(&lods.extra), STORAGE)?,
            wide_influences: lods.verts.iter().any(|v| v.joints01 & EXTRA_INFLUENCES_BIT != 0),
            attrs: up("vertex uv+sign (all LODs)", cast_slice(attrs), STORAGE)?,
            indices: up("indices (all LODs)", cast_slice(indices), vk::BufferUsageFlags::INDEX_BUFFER)?,
            lods: lods.levels.clone(),
            lod_sources: lods.sources.clone(),
            bounds: [bounds_centre.x, bounds_centre.y, bounds_centre.z, bounds_radius],
            lod_radius: lod_radius(model),
            materials: Vec::new(),
            morph_targets: morph.numbering.targets,
            morph_vertex_base: morph.vertex_base(),
            morph_index: up("morph index (all LODs)", cast_slice(&morph_index), STORAGE)?,
            morph_deltas: up("morph deltas (all LODs)", cast_slice(&morph_deltas), STORAGE)?,
            bytes: 0,
        };
        c.materials = upload_materials(ctx, model)?;
        c.bytes = [&c.extra_influences, &c.attrs, &c.indices, &c.morph_index, &c.morph_deltas]
            .iter()
            .map(|b| b.size)
            .sum::<u64>()
            + c.vertices.bytes()
            + c.skeleton.bytes()
            + c.clips.bytes()
            + model.textures.iter().map(|t| t.width as u64 * t.height as u64 * 4 * 4 / 3).sum::<u64>();
        Ok(c)
    }
}

fn upload_materials(ctx: &Arc<Context>, model: &Model) -> Result<Vec<GpuMaterial>> {
    let white = Arc::new(Image::texture_rgba8(ctx, "default base colour (white)", 1, 1, &[255, 255, 255, 255], true)?);
    let flat = Arc::new(Image::texture_rgba8(ctx, "default normal map (flat)", 1, 1, &[128, 128, 255, 255], false)?);
    // Each texture is uploaded once per colour space it is used in.
    let mut cache: std::collections::HashMap<(usize, bool), Arc<Image>> = Default::default();
    let mut tex = |i: usize, srgb: bool| -> Result<Arc<Image>> {
        if let Some(t) = cache.get(&(i, srgb)) {
            return Ok(t.clone());
        }
        let t = &model.textures[i];
        let img = Arc::new(Image::texture_rgba8(
            ctx,
            &format!("{}: texture {}", model.source, t.name),
            t.width,
            t.height,
            &t.rgba,
            srgb,
        )?);
        cache.insert((i, srgb), img.clone());
        Ok(img)
    };
    let mut out = Vec::new();
    for m in &model.materials {
        let base = match m.base_color_texture {
            Some(i) => tex(i, true)?,
            None => white.clone(),
        };
        let normal = match m.normal_texture {
            Some(i) => tex(i, false)?,
            None => flat.clone(),
        };
        let u = MaterialGpu {
            base_color: m.base_color.to_array(),
            normal_scale: m.normal_scale,
            has_normal_map: m.normal_texture.is_some() as u32,
            prop_bit: m.prop.map_or(0, |b| b + 1),
            regions: m.regions as u32,
        };
        let mut uniform = Buffer::new(
            ctx,
            &format!("{}: material {}", model.source, m.name),
            std::mem::size_of::<MaterialGpu>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        uniform.write(0, bytemuck::bytes_of(&u));
        out.push(GpuMaterial { uniform, base, normal });
    }
    Ok(out)
}
