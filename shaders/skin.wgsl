// Pass 3, skin: one invocation per (visible instance, vertex of its LOD). Morph targets first
// (the `_morph` entry points, dispatched for the LODs up to the facial LOD), then linear blend
// or dual-quaternion skinning of position, normal and tangent with up to 8 palette matrices
// into the skinned-vertex buffer the draw pass pulls from. Oracles: anim::morph::morph_primitive,
// anim::skin::skin_primitive, anim::dqs::skin_primitive_dqs.

// Bind-pose vertex, scalar fields only (44 bytes, 4-byte aligned): every 32-bit value costs
// on lavapipe, so normal and tangent are octahedral snorm16.
struct SkinVertex {
    px: f32,
    py: f32,
    pz: f32,
    normal: u32,
    tangent: u32,
    // Palette indices, two u16 per word (low half first). Bit 15 of joint 0 (EXTRA_BIT): the
    // vertex has more than 4 influences, and w3 holds the index of its ExtraInfluences.
    joints01: u32,
    joints23: u32,
    w0: f32,
    w1: f32,
    w2: f32,
    w3: f32,
}

const EXTRA_BIT: u32 = 0x8000u;

// Influences 4-7 (host: passes::types::ExtraInfluencesGpu), and the w3 the vertex lends.
struct ExtraInfluences {
    w3: f32,
    joints45: u32,
    joints67: u32,
    w4: f32,
    w5: f32,
    w6: f32,
    w7: f32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
// Tables (gpu::table: storage images, which lavapipe reads far faster than storage buffers).
// The palette, copied from fk's buffer: texel (slot * palette_count + entry) * 3 + row.
@group(0) @binding(1) var palette_table: texture_storage_2d<rgba32uint, read>;
// Bind-pose vertices of every LOD, LOD l from frame.lod_vertex_offset[l], three texels each
// (host: SkinVertexGpu::texels).
@group(0) @binding(2) var vertex_table: texture_storage_2d<rgba32uint, read>;

fn palette_row(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(palette_table, table_xy(i)));
}

fn load_vertex(v: u32) -> SkinVertex {
    let a = textureLoad(vertex_table, table_xy(3u * v));
    let b = textureLoad(vertex_table, table_xy(3u * v + 1u));
    let c = textureLoad(vertex_table, table_xy(3u * v + 2u));
    return SkinVertex(
        bitcast<f32>(a.x), bitcast<f32>(a.y), bitcast<f32>(a.z), a.w,
        b.x, b.y, b.z, bitcast<f32>(b.w),
        bitcast<f32>(c.x), bitcast<f32>(c.y), bitcast<f32>(c.z),
    );
}
// Output: the pool; an instance's vertices start at its Visible.skinned_base.
@group(0) @binding(3) var<storage, read_write> skinned: array<SkinnedVertex>;
@group(0) @binding(4) var<storage, read> visible: array<Visible>;
@group(0) @binding(5) var<storage, read> counters: array<u32, 16>;
@group(0) @binding(6) var<storage, read> lod_lists: array<u32>;
@group(0) @binding(7) var<uniform> lod_params: LodParams;
@group(0) @binding(8) var<storage, read> extra: array<ExtraInfluences>;
// DQS only (shaders/dq.wgsl): per palette entry real, dual, (scale, rigid flag, 0, 0).
@group(0) @binding(9) var<storage, read> palette_dq: array<vec4<f32>>;

// Morph targets (host: passes::morph). An instance's active targets (non-zero weight, in
// ascending target order as anim::morph::compact gives them) are `morph_count` entries of
// `morph_active` from its `morph_first`.
struct MorphActive {
    target_index: u32,
    weight: f32,
}

// One entry of a sparse target: the deltas of one vertex it moves.
struct MorphDelta {
    px: f32,
    py: f32,
    pz: f32,
    nx: f32,
    ny: f32,
    nz: f32,
    tx: f32,
    ty: f32,
    tz: f32,
}

@group(0) @binding(10) var<storage, read> instances: array<Instance>;
@group(0) @binding(11) var<storage, read> morph_active: array<MorphActive>;
// Per LOD the [first, last] LOD vertex any target moves (at 2 * lod); then per (LOD, target) a
// record [first LOD vertex, last LOD vertex, first entry, entry count] at
// RECORDS + (lod * morph_targets + target) * 4; from lod_params.morph_vertex_base, each
// entry's LOD vertex, ascending within a record (so a vertex is found by binary search).
@group(0) @binding(12) var<storage, read> morph_index: array<u32>;
@group(0) @binding(13) var<storage, read> morph_deltas: array<MorphDelta>;

// passes::morph::RANGE_WORDS.
const RECORDS: u32 = 8u;

// The blended 3x4 matrix (rows) of one vertex.
struct Blend {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
}

// Sum of weight * palette matrix over the vertex's influences, in slot order (as
// anim::skin::blend_matrix). A vertex with at most 4 influences runs the loop it always ran
// (no private arrays: see ../shared/LAVAPIPE.md); only a wide one reads its extra record.
fn blend_lbs(v: SkinVertex, base: u32, wide_char: bool) -> Blend {
    var r0 = vec4<f32>(0.0);
    var r1 = vec4<f32>(0.0);
    var r2 = vec4<f32>(0.0);
    let wide = wide_char && (v.joints01 & EXTRA_BIT) != 0u;
    var w3 = v.w3;
    var e: ExtraInfluences;
    if wide {
        e = extra[bitcast<u32>(v.w3)];
        w3 = e.w3;
    }
    let js = vec4<u32>(v.joints01 & 0x7fffu, v.joints01 >> 16u, v.joints23 & 0xffffu, v.joints23 >> 16u);
    let ws = vec4<f32>(v.w0, v.w1, v.w2, w3);
    for (var k = 0u; k < 4u; k++) {
        let wk = ws[k];
        if wk != 0.0 {
            let o = (base + js[k]) * 3u;
            r0 += palette_row(o) * wk;
            r1 += palette_row(o + 1u) * wk;
            r2 += palette_row(o + 2u) * wk;
        }
    }
    if wide {
        let jx = vec4<u32>(e.joints45 & 0xffffu, e.joints45 >> 16u, e.joints67 & 0xffffu, e.joints67 >> 16u);
        let wx = vec4<f32>(e.w4, e.w5, e.w6, e.w7);
        for (var k = 0u; k < 4u; k++) {
            let wk = wx[k];
            if wk != 0.0 {
                let o = (base + jx[k]) * 3u;
                r0 += palette_row(o) * wk;
                r1 += palette_row(o + 1u) * wk;
                r2 += palette_row(o + 2u) * wk;
            }
        }
    }
    return Blend(r0, r1, r2);
}

// The vertex an invocation skins: which LOD vertex, its pool index, its palette base.
struct SkinTarget {
    ok: bool,
    v: SkinVertex,
    base: u32,
    idx: u32,
    // The LOD vertex, and the instance (for its morph targets).
    vi: u32,
    instance: u32,
}

fn find_target(gid: vec3<u32>) -> SkinTarget {
    // x: vertex of the LOD; y + 65,535 z: the instance's place in the LOD's list.
    let lod = lod_params.lod;
    let vi = gid.x;
    let j = gid.y + gid.z * 65535u;
    var t: SkinTarget;
    t.ok = vi < frame.lod_vertex_count[lod] && j < counters[lod];
    if !t.ok {
        return t;
    }
    let k = lod_lists[lod * frame.max_instances + j];
    t.v = load_vertex(frame.lod_vertex_offset[lod] + vi);
    t.base = k * frame.palette_count;
    t.idx = visible[k].skinned_base + vi;
    t.vi = vi;
    t.instance = visible[k].instance;
    return t;
}

// A vertex's bind-pose attributes, after morphing.
struct Bind {
    p: vec3<f32>,
    n: vec3<f32>,
    t: vec3<f32>,
}

fn bind_attrs(v: SkinVertex) -> Bind {
    return Bind(vec3<f32>(v.px, v.py, v.pz), oct_decode(v.normal), oct_decode(v.tangent));
}

// The entry of LOD vertex `vi` in record `r`, or 0xffffffff: a binary search of the record's
// ascending vertex list (the [first, last] range test before it skips the vertices a target
// does not reach, the whole body for a face's units, at two compares).
fn morph_entry(r: u32, vi: u32) -> u32 {
    if vi < morph_index[r] || vi > morph_index[r + 1u] {
        return 0xffffffffu;
    }
    let vb = lod_params.morph_vertex_base;
    var lo = morph_index[r + 2u];
    var hi = lo + morph_index[r + 3u];
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if morph_index[vb + mid] < vi {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    if lo < morph_index[r + 2u] + morph_index[r + 3u] && morph_index[vb + lo] == vi {
        return lo;
    }
    return 0xffffffffu;
}

// base + sum_k w_k * delta_k over the instance's active targets in their order (as
// anim::morph::morph_primitive); normal and tangent renormalised only when a target moved
// the vertex, so an untouched vertex keeps its base attributes exactly.
fn apply_morphs(b: Bind, vi: u32, instance: u32) -> Bind {
    let lod = lod_params.lod;
    if vi < morph_index[2u * lod] || vi > morph_index[2u * lod + 1u] {
        return b; // no target of this LOD reaches the vertex
    }
    let first = instances[instance].morph_first;
    let count = instances[instance].morph_count;
    var out = b;
    var touched = false;
    let rec = lod * lod_params.morph_targets;
    for (var a = 0u; a < count; a++) {
        let act = morph_active[first + a];
        let e = morph_entry(RECORDS + (rec + act.target_index) * 4u, vi);
        if e != 0xffffffffu {
            let d = morph_deltas[e];
            let w = act.weight;
            out.p += w * vec3<f32>(d.px, d.py, d.pz);
            out.n += w * vec3<f32>(d.nx, d.ny, d.nz);
            out.t += w * vec3<f32>(d.tx, d.ty, d.tz);
            touched = true;
        }
    }
    if touched {
        // normalize_or(base) in the oracle: a zero-length result keeps the base direction.
        if dot(out.n, out.n) > 0.0 {
            out.n = normalize(out.n);
        } else {
            out.n = b.n;
        }
        if dot(out.t, out.t) > 0.0 {
            out.t = normalize(out.t);
        } else {
            out.t = b.t;
        }
    }
    return out;
}

fn write_lbs(v: SkinVertex, a: Bind, base: u32, idx: u32, wide_char: bool) {
    let b = blend_lbs(v, base, wide_char);
    let p = vec4<f32>(a.p, 1.0);
    let n = vec4<f32>(a.n, 0.0);
    let t = vec4<f32>(a.t, 0.0);
    let sn = vec3<f32>(dot(b.r0, n), dot(b.r1, n), dot(b.r2, n));
    let st = vec3<f32>(dot(b.r0, t), dot(b.r1, t), dot(b.r2, t));
    var out: SkinnedVertex;
    out.px = dot(b.r0, p);
    out.py = dot(b.r1, p);
    out.pz = dot(b.r2, p);
    out.normal = oct_encode(normalize(sn));
    out.tangent = oct_encode(normalize(st));
    skinned[idx] = out;
}

// LBS of one vertex. `wide_char` is a constant of each entry point: false for characters
// without any vertex of more than 4 influences, so that their shader carries no wide path at
// all (lavapipe's SIMD code paid 13 % for the untaken branch, measured).
// `morph` likewise: true only in the entry points dispatched for LODs with morph targets.
fn skin_lbs(gid: vec3<u32>, wide_char: bool, morph: bool) {
    let t = find_target(gid);
    if t.ok {
        var a = bind_attrs(t.v);
        if morph {
            a = apply_morphs(a, t.vi, t.instance);
        }
        write_lbs(t.v, a, t.base, t.idx, wide_char);
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_lbs(gid, false, false);
}

@compute @workgroup_size(64)
fn main_wide(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_lbs(gid, true, false);
}

@compute @workgroup_size(64)
fn main_morph(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_lbs(gid, false, true);
}

@compute @workgroup_size(64)
fn main_wide_morph(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_lbs(gid, true, true);
}

// Dual-quaternion blend of one vertex (anim::dqs::blend): real, dual, scale; `ok` false when
// an influence is not rigid with uniform scale.
struct DqBlend {
    ok: bool,
    first: vec4<f32>,
    r: vec4<f32>,
    d: vec4<f32>,
    s: f32,
}

fn add_dq(b: ptr<function, DqBlend>, base: u32, joint: u32, w: f32) {
    if w != 0.0 {
        let o = (base + joint) * 3u;
        let real = palette_dq[o];
        let info = palette_dq[o + 2u];
        if info.y == 0.0 {
            (*b).ok = false;
        }
        // Hemisphere alignment against the first influence.
        let sw = select(w, -w, dot(real, (*b).first) < 0.0);
        (*b).r += real * sw;
        (*b).d += palette_dq[o + 1u] * sw;
        (*b).s += info.x * w;
    }
}

fn dq_rotate(r: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    return v + 2.0 * cross(r.xyz, cross(r.xyz, v) + r.w * v);
}

fn skin_dqs(gid: vec3<u32>, wide_char: bool, morph: bool) {
    let t = find_target(gid);
    if !t.ok {
        return;
    }
    let v = t.v;
    var a = bind_attrs(v);
    if morph {
        a = apply_morphs(a, t.vi, t.instance);
    }
    let j0 = v.joints01 & 0x7fffu;
    var b = DqBlend(true, palette_dq[(t.base + j0) * 3u], vec4<f32>(0.0), vec4<f32>(0.0), 0.0);
    add_dq(&b, t.base, j0, v.w0);
    add_dq(&b, t.base, v.joints01 >> 16u, v.w1);
    add_dq(&b, t.base, v.joints23 & 0xffffu, v.w2);
    if !(wide_char && (v.joints01 & EXTRA_BIT) != 0u) {
        add_dq(&b, t.base, v.joints23 >> 16u, v.w3);
    } else {
        let e = extra[bitcast<u32>(v.w3)];
        add_dq(&b, t.base, v.joints23 >> 16u, e.w3);
        add_dq(&b, t.base, e.joints45 & 0xffffu, e.w4);
        add_dq(&b, t.base, e.joints45 >> 16u, e.w5);
        add_dq(&b, t.base, e.joints67 & 0xffffu, e.w6);
        add_dq(&b, t.base, e.joints67 >> 16u, e.w7);
    }
    let len = length(b.r);
    if !b.ok || len <= 0.0 {
        write_lbs(v, a, t.base, t.idx, wide_char);
        return;
    }
    let r = b.r / len;
    let d = b.d / len;
    let p = a.p * b.s;
    let tr = 2.0 * (r.w * d.xyz - d.w * r.xyz + cross(r.xyz, d.xyz));
    let q = dq_rotate(r, p) + tr;
    var out: SkinnedVertex;
    out.px = q.x;
    out.py = q.y;
    out.pz = q.z;
    out.normal = oct_encode(normalize(dq_rotate(r, a.n)));
    out.tangent = oct_encode(normalize(dq_rotate(r, a.t)));
    skinned[t.idx] = out;
}

@compute @workgroup_size(64)
fn main_dqs(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_dqs(gid, false, false);
}

@compute @workgroup_size(64)
fn main_dqs_wide(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_dqs(gid, true, false);
}

@compute @workgroup_size(64)
fn main_dqs_morph(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_dqs(gid, false, true);
}

@compute @workgroup_size(64)
fn main_dqs_wide_morph(@builtin(global_invocation_id) gid: vec3<u32>) {
    skin_dqs(gid, true, true);
}
