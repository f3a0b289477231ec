//! `horde pose`: the skinned pose of an asset at an exact time, from the GPU passes or the CPU
//! oracle, as JSON (and optionally OBJ).

use super::{close_context, cpu_pose_layers, layer_stack, open_context, GpuArgs};
use crate::anim;
use crate::anim::explicit::VertexAnim;
use crate::asset::{Model, PaletteEntry};
use crate::error::{usage, write_atomic, Result};
use crate::frame::{FrameLists, Renderer, SkinningMode};
use crate::passes::morph::TargetNumbering;
use crate::passes::types::{FrameGpu, InstanceGpu};
use bytemuck::Zeroable;
use glam::{Mat4, Vec3};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Gpu,
    Cpu,
}

pub struct PoseArgs {
    pub asset: String,
    pub clip: Option<String>,
    pub time: f64,
    /// A layers file (anim::layers) instead of `clip` at `time`.
    pub layers: Option<PathBuf>,
    /// `SOCKET=PROP` attachments.
    pub props: Vec<String>,
    pub backend: Backend,
    pub skinning: SkinningMode,
    pub json: PathBuf,
    pub obj: Option<PathBuf>,
    /// `--weights name=value,...`: morph-target weights set by hand (over the clip's).
    pub weights: Option<String>,
    pub gpu: GpuArgs,
    pub load: crate::asset::LoadOptions,
}

#[derive(Serialize)]
pub struct JointOut {
    pub name: String,
    pub node: usize,
    pub world: [f32; 16],
}

#[derive(Serialize)]
pub struct MeshOut {
    pub node: usize,
    pub mesh: usize,
    pub primitive: usize,
    pub vertex_count: usize,
    /// false for a rigid (unskinned) mesh with morph targets: its node's transform applied.
    pub skinned: bool,
    /// The morph-target weights it was posed with, one per target (empty: none).
    pub morph_weights: Vec<f32>,
    pub positions: Vec<f32>,
}

/// A socket's world matrix (the pose's world is the identity).
#[derive(Serialize)]
pub struct SocketOut {
    pub name: String,
    /// The node it hangs on (index in the file; for the built-in, in the exported file).
    pub node: usize,
    /// Column-major.
    pub world: [f32; 16],
}

/// One layer of the stack that was posed.
#[derive(Serialize)]
pub struct LayerOut {
    pub clip: String,
    pub time: f32,
    pub weight: f32,
    /// The mask's name, or null (every node).
    pub mask: Option<String>,
    /// The additive reference pose's name, or null (a normal layer).
    pub additive: Option<String>,
}

#[derive(Serialize)]
pub struct PoseOut {
    pub asset: String,
    pub clip: String,
    pub clip_index: usize,
    pub time: f32,
    pub backend: Backend,
    /// `lbs`, `dqs` or `explicit`. Explicit playback has no skeleton: `joints` is empty.
    pub skinning: SkinningMode,
    /// The layer stack (one layer for `--clip`; none for the rest pose).
    pub layers: Vec<LayerOut>,
    /// The model's sockets and those with props attached (`--prop`): the props' from the
    /// socket node the fk pass computes, the others from their node's matrix and offset.
    pub sockets: Vec<SocketOut>,
    pub joints: Vec<JointOut>,
    pub meshes: Vec<MeshOut>,
}

/// Model matrices of every node and skinned positions of every primitive (character order).
pub struct Posed {
    pub model: Vec<Mat4>,
    pub positions: Vec<Vec<Vec3>>,
    /// Morph weights per primitive (empty lists for primitives without targets).
    pub morph_weights: Vec<Vec<f32>>,
}

/// The CPU oracle's pose: LBS, DQS, or explicit playback of `va` (LOD0, every primitive).
/// Morph targets at the layers' weights ([`anim::morph::layer_morph_weights`]).
pub fn pose_cpu(model: &Model, layers: &[anim::Layer], mode: SkinningMode, va: Option<&VertexAnim>) -> Posed {
    let weights = anim::morph::layer_morph_weights(model, layers);
    pose_cpu_weights(model, layers, mode, va, weights)
}

/// [`pose_cpu`] with the morph weights given (one list per primitive): each primitive is
/// morphed, then skinned (a rigid one by its node's palette entry).
pub fn pose_cpu_weights(
    model: &Model,
    layers: &[anim::Layer],
    mode: SkinningMode,
    va: Option<&VertexAnim>,
    morph_weights: Vec<Vec<f32>>,
) -> Posed {
    let p = cpu_pose_layers(model, layers, Mat4::IDENTITY);
    let mut out = anim::SkinnedVertices::default();
    if let (SkinningMode::Explicit, Some(va)) = (mode, va) {
        anim::explicit::play(va, layers, 0, Mat4::IDENTITY, &mut out);
        let mut positions = Vec::new();
        let mut at = 0;
        for prim in &model.primitives {
            positions.push(out.positions[at..at + prim.positions.len()].to_vec());
            at += prim.positions.len();
        }
        return Posed { model: p.model, positions, morph_weights };
    }
    let mut dq = Vec::new();
    if mode == SkinningMode::Dqs {
        anim::dqs::palette_to_dq(&p.palette, &mut dq);
    }
    let positions = model
        .primitives
        .iter()
        .zip(&morph_weights)
        .map(|(prim, w)| {
            let morphed;
            let prim = if prim.morphs.is_empty() {
                prim
            } else {
                morphed = anim::morph::morphed(prim, w);
                &morphed
            };
            match mode {
                SkinningMode::Dqs => anim::dqs::skin_primitive_dqs(prim, &p.palette, &dq, &mut out),
                _ => anim::skin_primitive(prim, &p.palette, &mut out),
            }
            out.positions.clone()
        })
        .collect();
    Posed { model: p.model, positions, morph_weights }
}

/// The GPU's pose (LOD0, every primitive) with the morph weights given (one list per
/// primitive, as [`pose_cpu_weights`]): the skin pass's morph stage applies them.
pub fn pose_gpu(
    model: &Model,
    layers: &[anim::Layer],
    mode: SkinningMode,
    va: Option<&VertexAnim>,
    morph_weights: Vec<Vec<f32>>,
    gpu: &GpuArgs,
) -> Result<Posed> {
    let ctx = open_context(gpu)?;
    let posed = (|| {
        let spec = super::character_spec(model, 1, mode, va);
        let mut r = Renderer::with_characters(&ctx, &[spec], 16, 16, crate::frame::CullOptions::off())?;
        r.keep_model_matrices()?;
        let mut inst = InstanceGpu::with_layers(Mat4::IDENTITY, layers, [1.0; 4]);
        let mut active = Vec::new();
        (inst.morph_first, inst.morph_count) = TargetNumbering::new(model).push_active(&morph_weights, &mut active);
        let lists = FrameLists { ik: None, morphs: Some(&[&active]) };
        r.submit_with(&FrameGpu::zeroed(), &[&[inst]], lists, false)?;
        r.wait_all()?;
        let globals = r.read_globals(1)?;
        let skinned = r.read_skinned(1)?;
        let mut positions = Vec::new();
        let mut base = 0;
        for p in &model.primitives {
            positions.push(skinned[base..base + p.positions.len()].iter().map(|v| v.position()).collect());
            base += p.positions.len();
        }
        Ok::<_, crate::Error>(Posed { model: globals, positions, morph_weights })
    })();
    close_context(ctx)?;
    posed
}

pub fn run(a: &PoseArgs) -> Result<()> {
    let mut model = crate::runtime::load_asset_with(&a.asset, &a.load)?;
    let morphs = model.primitives.iter().any(|p| !p.morphs.is_empty());
    if !model.has_skin() && !morphs {
        let msg = format!("{}: has no skin and no morph targets, so there is no pose to compute", a.asset);
        return Err(usage(msg));
    }
    if a.weights.is_some() && !morphs {
        return Err(usage(format!("--weights: {} has no morph targets", a.asset)));
    }
    super::attach_props(&mut model, &a.props)?;
    let (layers, clip) = layer_stack(&mut model, a.clip.as_deref(), a.time, a.layers.as_deref())?;
    let mut weights = anim::morph::layer_morph_weights(&model, &layers);
    if let Some(spec) = &a.weights {
        set_weights(&model, spec, &mut weights)?;
    }
    // Explicit playback replays baked vertices, which carry no morphs.
    let active = weights.iter().flatten().any(|&w| w != 0.0);
    if active && a.skinning == SkinningMode::Explicit {
        let msg = "--skinning explicit plays the baked vertex animation, which has no morph targets; use lbs or dqs";
        return Err(usage(msg));
    }
    let va = super::vertex_anim_for(&model, a.skinning)?;
    let posed = match a.backend {
        Backend::Cpu => pose_cpu_weights(&model, &layers, a.skinning, va.as_ref(), weights),
        Backend::Gpu => pose_gpu(&model, &layers, a.skinning, va.as_ref(), weights, &a.gpu)?,
    };
    let t = layers.first().map_or(0.0, |l| l.time);
    let mut out = to_json(&model, clip, t, a.backend, &posed);
    out.layers = layers_out(&model, &layers);
    out.skinning = a.skinning;
    if a.skinning == SkinningMode::Explicit {
        out.joints.clear();
    }
    let json = serde_json::to_vec_pretty(&out).map_err(|e| usage(e.to_string()))?;
    let obj = a.obj.as_ref().map(|_| to_obj(&model, &posed));
    write_atomic(&a.json, &json)?;
    if let (Some(path), Some(obj)) = (&a.obj, obj) {
        write_atomic(path, obj.as_bytes())?;
    }
    Ok(())
}

pub fn to_json(model: &Model, clip: Option<usize>, t: f32, backend: Backend, posed: &Posed) -> PoseOut {
    let skel = &model.skeleton;
    let joints = skel
        .palette
        .iter()
        .filter(|e| matches!(e, PaletteEntry::Joint { .. }))
        .map(|&e| {
            let n = skel.palette_node(e) as usize;
            JointOut {
                name: skel.nodes[n].name.clone(),
                node: skel.nodes[n].source_node,
                world: posed.model[n].to_cols_array(),
            }
        })
        .collect();
    // Skinned primitives, and rigid ones with morph targets (in world space: their node's
    // palette entry is its global transform).
    let meshes = model
        .primitives
        .iter()
        .zip(&posed.positions)
        .enumerate()
        .filter(|(_, (p, _))| p.skinned || !p.morphs.is_empty())
        .map(|(i, (p, pos))| {
            // The file's own vertices, in its order: copies the importer split are left out.
            let pos = &pos[..p.file_vertex_count()];
            MeshOut {
                node: p.source_node,
                mesh: p.source_mesh,
                primitive: p.source_primitive,
                vertex_count: pos.len(),
                skinned: p.skinned,
                morph_weights: posed.morph_weights.get(i).cloned().unwrap_or_default(),
                positions: pos.iter().flat_map(|v| v.to_array()).collect(),
            }
        })
        .collect();
    PoseOut {
        asset: model.source.clone(),
        clip: clip.map(|c| model.clips[c].label(c)).unwrap_or_default(),
        clip_index: clip.unwrap_or(0),
        time: t,
        backend,
        skinning: SkinningMode::Lbs,
        layers: Vec::new(),
        sockets: sockets_out(model, posed),
        joints,
        meshes,
    }
}

/// `--weights name=value,...` over `weights` (one list per primitive): a name sets that
/// target on every primitive that has it (a mesh's primitives share their targets); `#K`
/// names target K. Unknown names and values that are not finite numbers are errors.
pub fn set_weights(model: &Model, spec: &str, weights: &mut [Vec<f32>]) -> Result<()> {
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| usage(format!("--weights {item}: expected NAME=VALUE, e.g. thin=0.5")))?;
        let v: f32 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f32| v.is_finite())
            .ok_or_else(|| usage(format!("--weights {item}: '{value}' is not a finite number")))?;
        let name = name.trim();
        let index = name.strip_prefix('#').and_then(|k| k.parse::<usize>().ok());
        let mut found = false;
        for (p, w) in model.primitives.iter().zip(weights.iter_mut()) {
            let k = index.filter(|&k| k < p.morphs.len()).or_else(|| p.morph_index(name));
            if let Some(k) = k {
                w[k] = v;
                found = true;
            }
        }
        if !found {
            let mut known: Vec<String> = model
                .primitives
                .iter()
                .flat_map(|p| {
                    p.morphs
                        .iter()
                        .enumerate()
                        .map(|(k, m)| if m.name.is_empty() { format!("#{k}") } else { m.name.clone() })
                })
                .collect();
            known.dedup();
            let msg = format!(
                "--weights {item}: {} has no morph target '{name}' (known: {})",
                model.source,
                known.join(", ")
            );
            return Err(usage(msg));
        }
    }
    Ok(())
}

/// Every defined socket, then each attached prop's socket node.
pub fn sockets_out(model: &Model, posed: &Posed) -> Vec<SocketOut> {
    let skel = &model.skeleton;
    let mut out: Vec<SocketOut> = model
        .sockets
        .iter()
        .map(|s| SocketOut {
            name: s.name.clone(),
            node: skel.nodes[s.node as usize].source_node,
            world: (posed.model[s.node as usize] * s.offset.to_mat4()).to_cols_array(),
        })
        .collect();
    for p in &model.props {
        let parent = skel.nodes[p.node as usize].parent.unwrap_or(0) as usize;
        out.push(SocketOut {
            name: format!("{} ({})", p.socket, p.source),
            node: skel.nodes[parent].source_node,
            world: posed.model[p.node as usize].to_cols_array(),
        });
    }
    out
}

/// The stack as the JSON shows it, by names.
pub fn layers_out(model: &Model, layers: &[anim::Layer]) -> Vec<LayerOut> {
    layers
        .iter()
        .map(|l| LayerOut {
            clip: model.clips[l.clip as usize].label(l.clip as usize),
            time: l.time,
            weight: l.weight,
            mask: l.mask.map(|m| model.masks[m as usize].name.clone()),
            additive: l.additive.map(|m| model.additive[m as usize].name.clone()),
        })
        .collect()
}

fn to_obj(model: &Model, posed: &Posed) -> String {
    use std::fmt::Write as _;
    let mut s = format!("# horde pose of {}\n", model.source);
    let mut base = 1;
    for (p, pos) in model.primitives.iter().zip(&posed.positions) {
        let _ = writeln!(s, "o node{}_mesh{}_prim{}", p.source_node, p.source_mesh, p.source_primitive);
        let pos = &pos[..p.file_vertex_count()];
        for v in pos {
            let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
        }
        // Faces in the file's vertex numbering (split copies map back to their original).
        for t in p.indices.chunks_exact(3) {
            let f = |i: u32| p.file_vertex_of(i) as usize + base;
            let _ = writeln!(s, "f {} {} {}", f(t[0]), f(t[1]), f(t[2]));
        }
        base += pos.len();
    }
    s
}
