// Pass 3, skin: one invocation per (visible instance, vertex of its LOD). Linear blend skinning of position,
// normal and tangent with up to 4 palette matrices into the skinned-vertex buffer the draw
// pass pulls from. Oracle: anim::skin::skin_primitive.

// Bind-pose vertex, scalar fields only (44 bytes, 4-byte aligned): every 32-bit value costs
// on lavapipe, so normal and tangent are octahedral snorm16.
struct SkinVertex {
    px: f32,
    py: f32,
    pz: f32,
    normal: u32,
    tangent: u32,
    // Palette indices, two u16 per word (low half first).
    joints01: u32,
    joints23: u32,
    w0: f32,
    w1: f32,
    w2: f32,
    w3: f32,
}

// Which LOD this dispatch skins (one dispatch per LOD, a dynamic uniform offset each).
struct LodParams {
    lod: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> palette: array<vec4<f32>>;
// Bind-pose vertices of every LOD, LOD l from frame.lod_vertex_offset[l].
@group(0) @binding(2) var<storage, read> vertices: array<SkinVertex>;
// Output: the pool; an instance's vertices start at its Visible.skinned_base.
@group(0) @binding(3) var<storage, read_write> skinned: array<SkinnedVertex>;
@group(0) @binding(4) var<storage, read> visible: array<Visible>;
@group(0) @binding(5) var<storage, read> counters: array<u32, 16>;
@group(0) @binding(6) var<storage, read> lod_lists: array<u32>;
@group(0) @binding(7) var<uniform> lod_params: LodParams;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    // x: vertex of the LOD; y + 65,535 z: the instance's place in the LOD's list.
    let lod = lod_params.lod;
    let vi = gid.x;
    let j = gid.y + gid.z * 65535u;
    if vi >= frame.lod_vertex_count[lod] || j >= counters[lod] {
        return;
    }
    let k = lod_lists[lod * frame.max_instances + j];
    let v = vertices[frame.lod_vertex_offset[lod] + vi];
    let base = k * frame.palette_count;
    let idx = visible[k].skinned_base + vi;
    // Unrolled over the 4 influences (no private arrays: see ../shared/LAVAPIPE.md).
    var r0 = vec4<f32>(0.0);
    var r1 = vec4<f32>(0.0);
    var r2 = vec4<f32>(0.0);
    let js = vec4<u32>(v.joints01 & 0xffffu, v.joints01 >> 16u, v.joints23 & 0xffffu, v.joints23 >> 16u);
    let ws = vec4<f32>(v.w0, v.w1, v.w2, v.w3);
    for (var k = 0u; k < 4u; k++) {
        let wk = ws[k];
        if wk != 0.0 {
            let o = (base + js[k]) * 3u;
            r0 += palette[o] * wk;
            r1 += palette[o + 1u] * wk;
            r2 += palette[o + 2u] * wk;
        }
    }
    let p = vec4<f32>(v.px, v.py, v.pz, 1.0);
    let n = vec4<f32>(oct_decode(v.normal), 0.0);
    let t = vec4<f32>(oct_decode(v.tangent), 0.0);
    let sn = vec3<f32>(dot(r0, n), dot(r1, n), dot(r2, n));
    let st = vec3<f32>(dot(r0, t), dot(r1, t), dot(r2, t));
    var out: SkinnedVertex;
    out.px = dot(r0, p);
    out.py = dot(r1, p);
    out.pz = dot(r2, p);
    out.normal = oct_encode(normalize(sn));
    out.tangent = oct_encode(normalize(st));
    skinned[idx] = out;
}
