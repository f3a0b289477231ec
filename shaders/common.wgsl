// Shared by every pass (build.rs prepends this file). Host mirrors: src/passes/types.rs.

const WG: u32 = 64u;

// Texel i of a table (gpu::table, TABLE_WIDTH = 4096 texels per row).
fn table_xy(i: u32) -> vec2<u32> {
    return vec2<u32>(i & 4095u, i >> 12u);
}

// Per-frame constants, one uniform buffer read by every pass.
struct Frame {
    view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    // xyz: unit vector from the surface towards the light, world space.
    light_dir: vec4<f32>,
    // rgb: light colour times intensity; w unused.
    light_color: vec4<f32>,
    // rgb: ambient light colour (scales the sky/ground hemisphere); w unused.
    ambient: vec4<f32>,
    instance_count: u32,
    node_count: u32,
    palette_count: u32,
    vertex_count: u32,
    clip_count: u32,
    // 0: per-pixel with the normal map, 1: per-pixel without it, 2: per-vertex (Gouraud).
    shading: u32,
    // Primitives per LOD (draw commands per LOD).
    prim_count: u32,
    // Capacity of the per-LOD instance lists (region stride) = the batch's max instances.
    max_instances: u32,
    // World-space frustum planes (xyz normal pointing inside, w offset): inside when
    // dot(xyz, p) + w >= 0.
    planes: array<vec4<f32>, 6>,
    // Projected-radius thresholds in pixels: LOD0 above x, LOD1 above y, LOD2 above z, else
    // LOD3; w: hysteresis (fraction a size must cross a threshold by before the LOD changes).
    lod_px: vec4<f32>,
    // Conservative animated bounding sphere in model space: centre xyz, radius w.
    bounds: vec4<f32>,
    // Per LOD: first vertex in the LOD vertex arrays, and vertex count.
    lod_vertex_offset: vec4<u32>,
    lod_vertex_count: vec4<u32>,
    // Pixels per world unit at distance 1 (projection[1][1] * viewport height / 2).
    proj_scale: f32,
    // Skinned-vertex pool capacity, in vertices.
    pool_capacity: u32,
    // Bit 0: frustum culling; bit 1: LOD selection (off: every instance at LOD0).
    cull_flags: u32,
    // Frame counter, for staggered animation updates.
    frame_index: u32,
    // Animation LOD: an instance at LOD l resamples its clips every anim_every[l] frames
    // (staggered by instance), else keeps last frame's local pose (FK still runs each frame).
    anim_every: vec4<u32>,
    // The character's instance number of this chunk's instance 0 (frame/chunks.rs), so that
    // what depends on an instance's number (the animation-LOD stagger) is the same however the
    // crowd is split.
    instance_base: u32,
    // Instances at this LOD or coarser play the character's baked vertex animation (explicit
    // mode: no sample, fk or skin); 4 or more: none.
    explicit_from: u32,
    // Radius (model space) whose projection picks the LOD: the body's animated bounds
    // without props (LOD errors are relative to the body); 0: bounds.w.
    lod_radius: f32,
    // Projected radius (pixels, same measure as lod_px) at or below which an instance is
    // drawn as an impostor (passes/impostor.rs); 0: the character has no impostors.
    impostor_px: f32,
}

// World-space skinned vertex (20 bytes): written by the skin pass, pulled by the draw pass.
struct SkinnedVertex {
    px: f32,
    py: f32,
    pz: f32,
    normal: u32,
    tangent: u32,
}

// One instance that survived culling: which instance, at which LOD, where its skinned
// vertices start in the pool.
struct Visible {
    instance: u32,
    lod: u32,
    skinned_base: u32,
    _pad: u32,
}

// Counters the cull pass writes (atomics), in order: visible per LOD (4), pool vertices used,
// instances demoted to a coarser LOD for lack of pool, instances dropped (no room even at
// LOD3), visible total, culled by the frustum.
const C_POOL: u32 = 4u;
const C_DEMOTED: u32 = 5u;
const C_DROPPED: u32 = 6u;
const C_VISIBLE: u32 = 7u;
const C_CULLED: u32 = 8u;
// Instances whose local pose is resampled this frame (the rest reuse theirs).
const C_UPDATE: u32 = 9u;
// Visible instances whose skeleton runs (fk, dq): all but the explicit ones.
const C_SKELETAL: u32 = 10u;
// Instances drawn as impostors (no sample, fk or skin; not in the visible list).
const C_IMPOSTOR: u32 = 11u;
// The LOD state and level of an impostor (after the four mesh LODs).
const IMPOSTOR: u32 = 4u;
const COUNTERS: u32 = 16u;

const MAX_LAYERS: u32 = 8u;
// The "none" of a Layer's 16-bit mask and additive fields.
const LAYER_NONE: u32 = 0xffffu;

// Which LOD a per-LOD dispatch (skin, explicit) works on: one 16-byte block per LOD in a
// dynamic uniform buffer (host: passes::types::LodParamsGpu).
struct LodParams {
    lod: u32,
    // Morph targets of the character over all its primitives (0: none), and where the
    // sorted vertex lists start in the skin pass's morph index.
    morph_targets: u32,
    morph_vertex_base: u32,
    _pad: u32,
}

// One baked entry of a character's vertex animation (host: passes::explicit::VaClipGpu),
// indexed by the model's clip; entry frame.clip_count is the rest pose.
struct VaClip {
    // Word offset of sample 0 per LOD.
    lod_offset: vec4<u32>,
    // Q16 box: minimum corner (xyz), w: duration in seconds.
    bmin: vec4<f32>,
    // Q16 step per unit (xyz).
    step: vec4<f32>,
    // Intervals (samples - 1).
    frames: u32,
    // 1 when the clip was baked, 0 when it was not (its layers are then ignored).
    baked: u32,
    // 32-bit words per vertex record: 4 (16-bit positions) or 5 (32-bit).
    words: u32,
    _pad1: u32,
}

// What an explicit instance plays this frame, chosen by the cull pass (host:
// passes::explicit::ExplicitHeaderGpu): per layer a and b, the word offsets of the two
// samples around its time at its LOD (x, y), the fraction and the normalised weight (x, y),
// and the clip's 16-bit box.
struct ExplicitHeader {
    oa: vec4<u32>,
    fa: vec4<f32>,
    ob: vec4<u32>,
    fb: vec4<f32>,
    bmin_a: vec4<f32>,
    step_a: vec4<f32>,
    bmin_b: vec4<f32>,
    step_b: vec4<f32>,
}

// One clip layer of an instance (host: anim::blend::Layer).
struct Layer {
    clip: u32,
    // Seconds, already wrapped into [0, duration] on the CPU.
    time: f32,
    // Blend weight (> 0: the host drops zero-weight layers).
    weight: f32,
    // Mask index (low 16 bits) and additive reference pose (high 16); LAYER_NONE: none.
    flags: u32,
}

// One character instance this frame.
struct Instance {
    // Model space to world space.
    world: mat4x4<f32>,
    // Multiplies the base colour (crowd variety).
    tint: vec4<f32>,
    // The contributing layers: normal ones in [0, normal_layers), additive ones after them
    // in their order, up to layer_count.
    layers: array<Layer, 8>,
    // Slot of this instance's IK corrections in the frame's compact IK list (fk.wgsl),
    // 0xffffffff for none.
    ik: u32,
    normal_layers: u32,
    layer_count: u32,
    // Which attached props (asset::props) this instance carries, one bit each.
    props: u32,
    // Per texture region (skin, shirt, trousers, hair): colour ratios as half floats,
    // (r, g) and (b, 1) (crowd::variety).
    regions: array<vec2<u32>, 4>,
    // Active morph targets: morph_count entries of the frame's compact list from morph_first
    // (skin.wgsl); 0: the base shape.
    morph_first: u32,
    morph_count: u32,
    _morph_pad: vec2<u32>,
}

// Linear invocation index over a 2-D grid of 64-wide workgroups (gpu::grid_for).
fn linear_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

// Octahedral encoding of a unit vector into two snorm16 (Cigolle et al. 2014).
fn oct_encode(n: vec3<f32>) -> u32 {
    let p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    var e = p;
    if n.z < 0.0 {
        e = (1.0 - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
    }
    return pack2x16snorm(e);
}

fn oct_decode(v: u32) -> vec3<f32> {
    let e = unpack2x16snorm(v);
    var n = vec3<f32>(e.x, e.y, 1.0 - abs(e.x) - abs(e.y));
    let t = max(-n.z, 0.0);
    n.x = n.x + select(t, -t, n.x >= 0.0);
    n.y = n.y + select(t, -t, n.y >= 0.0);
    return normalize(n);
}

// Light reaching a surface: what multiplies the albedo (directional Lambert + hemisphere
// ambient) and what adds to it (Blinn-Phong specular), linear RGB. Every shader that includes
// this file declares `frame` (group 0, binding 0).
struct LightTerms {
    diffuse: vec3<f32>,
    spec: vec3<f32>,
}

fn light_terms(n: vec3<f32>, world: vec3<f32>, specular: f32) -> LightTerms {
    let l = frame.light_dir.xyz;
    let v = normalize(frame.camera_pos.xyz - world);
    let h = normalize(l + v);
    let diffuse = max(dot(n, l), 0.0);
    let spec = pow(max(dot(n, h), 0.0), 48.0) * specular * step(0.0, dot(n, l));
    // Hemisphere ambient: sky from above, warm ground bounce from below.
    let sky = vec3<f32>(1.1, 1.1, 1.2);
    let ground = vec3<f32>(0.7, 0.6, 0.5);
    let ambient = mix(ground, sky, n.y * 0.5 + 0.5) * frame.ambient.rgb;
    return LightTerms(frame.light_color.rgb * diffuse + ambient, frame.light_color.rgb * spec);
}

fn shade(albedo: vec3<f32>, n: vec3<f32>, world: vec3<f32>, specular: f32) -> vec3<f32> {
    let t = light_terms(n, world, specular);
    return albedo * t.diffuse + t.spec;
}
