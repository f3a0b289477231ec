//! Host mirrors of the WGSL structs in shaders/. `#[repr(C)]` + bytemuck, explicit padding;
//! tests/layout.rs asserts size and member offsets against what naga reports.

use crate::anim::{Layer, MAX_LAYERS};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

/// `Frame` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameGpu {
    pub view_proj: [[f32; 4]; 4],
    pub camera_pos: [f32; 4],
    pub light_dir: [f32; 4],
    pub light_color: [f32; 4],
    pub ambient: [f32; 4],
    pub instance_count: u32,
    pub node_count: u32,
    pub palette_count: u32,
    pub vertex_count: u32,
    pub clip_count: u32,
    pub shading: u32,
    pub prim_count: u32,
    pub max_instances: u32,
    pub planes: [[f32; 4]; 6],
    pub lod_px: [f32; 4],
    pub bounds: [f32; 4],
    pub lod_vertex_offset: [u32; 4],
    pub lod_vertex_count: [u32; 4],
    pub proj_scale: f32,
    pub pool_capacity: u32,
    pub cull_flags: u32,
    pub frame_index: u32,
    pub anim_every: [u32; 4],
    /// The character's instance number of this chunk's instance 0.
    pub instance_base: u32,
    /// Instances at this LOD or coarser are explicit (baked vertex animation); >= 4: none.
    pub explicit_from: u32,
    /// Radius (model space) whose projection picks the LOD (0: `bounds[3]`).
    pub lod_radius: f32,
    /// Projected radius in pixels at or below which an instance is an impostor; 0: none.
    pub impostor_px: f32,
}

/// `Layer` in shaders/common.wgsl (host side: [`crate::anim::Layer`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct LayerGpu {
    pub clip: u32,
    pub time: f32,
    pub weight: f32,
    /// Mask index in the low 16 bits, additive reference pose in the high 16; 0xffff: none.
    pub flags: u32,
}

/// The 16-bit "none" of [`LayerGpu::flags`]' mask and additive fields.
pub const LAYER_NONE: u32 = 0xffff;

impl LayerGpu {
    pub fn from_layer(l: &Layer) -> LayerGpu {
        let f = |v: Option<u16>| v.map_or(LAYER_NONE, u32::from);
        LayerGpu { clip: l.clip, time: l.time, weight: l.weight, flags: f(l.mask) | f(l.additive) << 16 }
    }
    pub fn to_layer(&self) -> Layer {
        let f = |v: u32| (v != LAYER_NONE).then_some(v as u16);
        Layer {
            clip: self.clip,
            time: self.time,
            weight: self.weight,
            mask: f(self.flags & 0xffff),
            additive: f(self.flags >> 16),
        }
    }
}

/// `Instance` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct InstanceGpu {
    pub world: [[f32; 4]; 4],
    pub tint: [f32; 4],
    /// The layers with a non-zero weight: normal ones first, then additive ones in their
    /// order, so the sample pass loops over exactly the layers that contribute.
    pub layers: [LayerGpu; MAX_LAYERS],
    /// Slot in the frame's compact IK list ([`NO_IK`]: none).
    pub ik: u32,
    /// Normal layers in `layers` (the first ones).
    pub normal_layers: u32,
    /// All layers in `layers` (the additive ones follow the normal ones).
    pub layer_count: u32,
    /// Which of the character's attached props this instance carries, one bit each
    /// (asset::props); the draw pass drops the others' triangles.
    pub props: u32,
    /// Per texture region (skin, shirt, trousers, hair): the colour ratio the draw pass
    /// multiplies the texel by, as half floats (r, g) and (b, 1) (crowd::variety).
    pub regions: [u32; 8],
    /// This instance's active morph targets: `morph_count` entries from `morph_first` in the
    /// frame's compact list of its character ([`MorphActiveGpu`]); 0: the base shape.
    pub morph_first: u32,
    pub morph_count: u32,
    pub _morph_pad: [u32; 2],
}

/// `MorphActive` in shaders/skin.wgsl: one target with a non-zero weight (anim::morph's
/// ActiveTarget), `target_index` numbered over the character's primitives
/// (passes::morph::MorphTables::prim_base).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct MorphActiveGpu {
    /// The target (`target` is reserved in WGSL).
    pub target_index: u32,
    pub weight: f32,
}

/// `MorphDelta` in shaders/skin.wgsl: one entry of a sparse target (a vertex it moves):
/// position, normal and tangent deltas, scalar fields (36 bytes, 4-byte aligned).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct MorphDeltaGpu {
    pub px: f32,
    pub py: f32,
    pub pz: f32,
    pub nx: f32,
    pub ny: f32,
    pub nz: f32,
    pub tx: f32,
    pub ty: f32,
    pub tz: f32,
}

/// A non-negative f32 as IEEE half-float bits (round to nearest; tiny values flush to 0,
/// large ones saturate at 65504).
pub fn f16_bits(x: f32) -> u16 {
    let x = x.clamp(0.0, 65504.0);
    if x < 6.1035156e-5 {
        return 0;
    }
    let b = x.to_bits();
    let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
    let mant = b & 0x7f_ffff;
    let mut h = ((exp as u32) << 10) | (mant >> 13);
    // Round to nearest (ties up), carrying into the exponent.
    if mant & 0x1000 != 0 {
        h += 1;
    }
    h.min(0x7bff) as u16
}

/// Colour ratios packed as `InstanceGpu::regions` expects: per region, (r, g) and (b, 1)
/// as two pairs of half floats (WGSL's unpack2x16float).
pub fn pack_ratios(r: &[glam::Vec3; 4]) -> [u32; 8] {
    let mut out = [0u32; 8];
    for k in 0..4 {
        out[2 * k] = f16_bits(r[k].x) as u32 | (f16_bits(r[k].y) as u32) << 16;
        out[2 * k + 1] = f16_bits(r[k].z) as u32 | (f16_bits(1.0) as u32) << 16;
    }
    out
}

/// Every region unchanged.
pub const NEUTRAL_REGIONS: [u32; 8] = [0x3c00_3c00; 8];

/// `Instance::props` of an instance carrying every attached prop.
pub const ALL_PROPS: u32 = u32::MAX;

/// `Instance::ik` of an instance without IK corrections.
pub const NO_IK: u32 = u32::MAX;

impl InstanceGpu {
    /// One clip at full weight.
    pub fn new(world: Mat4, clip: u32, time: f32, tint: [f32; 4]) -> Self {
        Self::with_layers(world, &[Layer::new(clip, time, 1.0)], tint)
    }

    /// Up to [`MAX_LAYERS`] layers. Zero-weight layers are dropped here, normal layers are
    /// put first (their blend is a weighted mean, so their order does not matter) and the
    /// additive ones keep their order.
    pub fn with_layers(world: Mat4, layers: &[Layer], tint: [f32; 4]) -> Self {
        assert!(layers.len() <= MAX_LAYERS, "at most {MAX_LAYERS} layers");
        let mut l = [LayerGpu::default(); MAX_LAYERS];
        let live = |add: bool| layers.iter().filter(move |x| x.weight > 0.0 && x.additive.is_some() == add);
        let mut n = 0;
        for x in live(false).chain(live(true)) {
            l[n] = LayerGpu::from_layer(x);
            n += 1;
        }
        let normal = live(false).count() as u32;
        InstanceGpu {
            world: world.to_cols_array_2d(),
            tint,
            layers: l,
            ik: NO_IK,
            normal_layers: normal,
            layer_count: n as u32,
            props: ALL_PROPS,
            regions: NEUTRAL_REGIONS,
            morph_first: 0,
            morph_count: 0,
            _morph_pad: [0; 2],
        }
    }

    /// The layers the GPU blends, as the oracle takes them.
    pub fn active_layers(&self) -> Vec<Layer> {
        self.layers[..self.layer_count as usize].iter().map(LayerGpu::to_layer).collect()
    }
}

/// `Visible` in shaders/common.wgsl: one instance that survived culling.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq, Eq)]
pub struct VisibleGpu {
    pub instance: u32,
    pub lod: u32,
    pub skinned_base: u32,
    pub _pad: u32,
}

/// `LodParams` in shaders/skin.wgsl (one per LOD, at 256-byte dynamic offsets).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct LodParamsGpu {
    pub lod: u32,
    /// Morph targets of the character, over all its primitives (0: none).
    pub morph_targets: u32,
    /// Where the sorted vertex lists start in the morph index (after 4 LODs x targets records).
    pub morph_vertex_base: u32,
    pub _pad: u32,
}

/// Cull flag bits of `Frame::cull_flags`.
pub const CULL_FRUSTUM: u32 = 1;
pub const CULL_LOD: u32 = 2;
/// Counter slots written by the cull pass (`C_*` in shaders/common.wgsl).
pub const C_POOL: usize = 4;
pub const C_DEMOTED: usize = 5;
pub const C_DROPPED: usize = 6;
pub const C_VISIBLE: usize = 7;
pub const C_CULLED: usize = 8;
pub const C_UPDATE: usize = 9;
pub const C_SKELETAL: usize = 10;
/// Instances drawn as impostors this frame.
pub const C_IMPOSTOR: usize = 11;
/// The LOD level (and LOD state) of an impostor, after the four mesh LODs.
pub const IMPOSTOR_LEVEL: u32 = 4;
/// `explicit_from` meaning no LOD is explicit.
pub const EXPLICIT_NEVER: u32 = 4;
pub const COUNTERS: usize = 16;

/// Most IK override entries per instance (`MAX_IK_ENTRIES` in shaders/fk.wgsl).
pub const MAX_IK_ENTRIES: usize = 8;

/// `IkEntry` in shaders/fk.wgsl: replace a node's sampled local rotation by `rotation`,
/// blended by `weight` (0: FK, 1: IK) with the shorter-arc nlerp of
/// [`crate::anim::ik::apply::apply_overrides`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct IkEntryGpu {
    pub node: u32,
    pub weight: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    /// Local rotation (x, y, z, w), in the node's parent space.
    pub rotation: [f32; 4],
}

/// `IkInstance` in shaders/fk.wgsl: the CPU's IK corrections for one instance, written one
/// frame ahead into a host-visible buffer per frame slot and applied by the FK pass.
/// `count == 0`: no corrections (plain FK).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct IkInstanceGpu {
    pub count: u32,
    /// Node whose local translation gets `pelvis_offset` added (u32::MAX: none).
    pub pelvis_node: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    /// Added to the pelvis node's local translation (its parent's space, model units).
    pub pelvis_offset: [f32; 4],
    pub entries: [IkEntryGpu; MAX_IK_ENTRIES],
}

impl IkInstanceGpu {
    pub const NONE: IkInstanceGpu = IkInstanceGpu {
        count: 0,
        pelvis_node: u32::MAX,
        _pad0: 0,
        _pad1: 0,
        pelvis_offset: [0.0; 4],
        entries: [IkEntryGpu { node: 0, weight: 0.0, _pad0: 0, _pad1: 0, rotation: [0.0, 0.0, 0.0, 1.0] };
            MAX_IK_ENTRIES],
    };
}

/// `ChannelRef` in shaders/sample.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ChannelRefGpu {
    pub time_offset: u32,
    pub value_offset: u32,
    pub key_count: u32,
    pub interpolation: u32,
}

/// `SkinVertex` in shaders/skin.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct SkinVertexGpu {
    pub px: f32,
    pub py: f32,
    pub pz: f32,
    pub normal: u32,
    pub tangent: u32,
    pub joints01: u32,
    pub joints23: u32,
    pub w0: f32,
    pub w1: f32,
    pub w2: f32,
    pub w3: f32,
}

impl SkinVertexGpu {
    /// The vertex as the skin pass reads it: three texels of its bind-pose table
    /// (gpu::table; `load_vertex` in shaders/skin.wgsl), `[px py pz normal] [tangent joints01
    /// joints23 w0] [w1 w2 w3 0]`.
    pub fn texels(&self) -> [[u32; 4]; 3] {
        let f = f32::to_bits;
        [
            [f(self.px), f(self.py), f(self.pz), self.normal],
            [self.tangent, self.joints01, self.joints23, f(self.w0)],
            [f(self.w1), f(self.w2), f(self.w3), 0],
        ]
    }
}

/// Bit of `SkinVertexGpu::joints01` (joint 0's high bit; palettes stay below 32,768 entries)
/// that marks a vertex with more than 4 influences: its `w3` then holds, as bits, the index
/// of its [`ExtraInfluencesGpu`] record, which carries w3 and influences 4-7.
pub const EXTRA_INFLUENCES_BIT: u32 = 0x8000;
const _: () = assert!(crate::asset::MAX_PALETTE <= EXTRA_INFLUENCES_BIT as usize);

/// `ExtraInfluences` in shaders/skin.wgsl: influences 4-7 of a vertex that has more than 4,
/// plus the w3 its vertex record lends to the index.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ExtraInfluencesGpu {
    pub w3: f32,
    pub joints45: u32,
    pub joints67: u32,
    pub w4: f32,
    pub w5: f32,
    pub w6: f32,
    pub w7: f32,
    pub _pad: u32,
}

/// `SkinnedVertex` in shaders/skin.wgsl and shaders/draw.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct SkinnedVertexGpu {
    pub px: f32,
    pub py: f32,
    pub pz: f32,
    pub normal: u32,
    pub tangent: u32,
}

impl SkinnedVertexGpu {
    pub fn position(&self) -> Vec3 {
        Vec3::new(self.px, self.py, self.pz)
    }
}

/// `Material` in shaders/draw.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MaterialGpu {
    pub base_color: [f32; 4],
    pub normal_scale: f32,
    pub has_normal_map: u32,
    /// 0: not a prop; b + 1: the attached prop with bit b (asset::props).
    pub prop_bit: u32,
    /// 1: the base texture's alpha holds region codes (crowd::variety).
    pub regions: u32,
}

pub use crate::anim::oct::{oct_decode, oct_encode};
