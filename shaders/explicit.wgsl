// Pass 3b, explicit (skin stage, for LODs >= frame.explicit_from): baked vertex animation
// played back instead of sample + fk + skin. One invocation per (instance in the LOD's list,
// vertex of the LOD), on the skin pass's grid: the two samples around the instance's time
// are lerped (positions) and nlerped (normals, tangents), the two heaviest baked layers are
// blended by their normalised weights, and the result goes to world space into the
// instance's range of the skinned-vertex pool. Which layers and samples: the cull pass
// worked that out once per instance (ExplicitHeader), since per-vertex loads of per-instance
// data were most of this pass's cost on lavapipe. Oracle: anim::explicit::play.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
@group(0) @binding(2) var<storage, read> visible: array<Visible>;
@group(0) @binding(3) var<storage, read> counters: array<u32, 16>;
@group(0) @binding(4) var<storage, read> lod_lists: array<u32>;
@group(0) @binding(5) var<uniform> lod_params: LodParams;
// Per visible slot: the layers, samples and boxes the cull pass chose (explicit instances).
@group(0) @binding(6) var<storage, read> headers: array<ExplicitHeader>;
@group(0) @binding(7) var<storage, read> records: array<u32>;
@group(0) @binding(8) var<storage, read_write> skinned: array<SkinnedVertex>;

struct Baked {
    p: vec3<f32>,
    n: vec3<f32>,
    t: vec3<f32>,
}

// Vertex v of the sample at word offset `o` (anim::explicit::VertexAnim::vertex).
fn record(o: u32, v: u32, bmin: vec3<f32>, step: vec3<f32>, q32: bool) -> Baked {
    var b: Baked;
    if q32 {
        let at = o + v * 5u;
        b.p = vec3<f32>(bitcast<f32>(records[at]), bitcast<f32>(records[at + 1u]), bitcast<f32>(records[at + 2u]));
        b.n = oct_decode(records[at + 3u]);
        b.t = oct_decode(records[at + 4u]);
    } else {
        let at = o + v * 4u;
        let xy = records[at];
        let q = vec3<f32>(f32(xy & 0xffffu), f32(xy >> 16u), f32(records[at + 1u] & 0xffffu));
        b.p = bmin + q * step;
        b.n = oct_decode(records[at + 2u]);
        b.t = oct_decode(records[at + 3u]);
    }
    return b;
}

// The lerp of the two samples around the instance's time (anim::explicit::play_vertex).
fn lerp_samples(o: vec2<u32>, a: f32, v: u32, bmin: vec3<f32>, step: vec3<f32>, q32: bool) -> Baked {
    let p = record(o.x, v, bmin, step, q32);
    let q = record(o.y, v, bmin, step, q32);
    return Baked(p.p + (q.p - p.p) * a, p.n * (1.0 - a) + q.n * a, p.t * (1.0 - a) + q.t * a);
}

fn run(gid: vec3<u32>, q32: bool) {
    let lod = lod_params.lod;
    let vi = gid.x;
    let j = gid.y + gid.z * 65535u;
    if vi >= frame.lod_vertex_count[lod] || j >= counters[lod] {
        return;
    }
    let k = lod_lists[lod * frame.max_instances + j];
    // Field by field: lavapipe loads per lane what is named, so the unused padding stays unread.
    let oa = vec2<u32>(headers[k].oa.x, headers[k].oa.y);
    let fa = vec2<f32>(headers[k].fa.x, headers[k].fa.y);
    let wa = fa.y;
    let wb = headers[k].fb.y;
    let a = lerp_samples(oa, fa.x, vi, headers[k].bmin_a.xyz, headers[k].step_a.xyz, q32);
    var p = a.p * wa;
    var n = a.n * wa;
    var t = a.t * wa;
    if wb > 0.0 {
        let ob = vec2<u32>(headers[k].ob.x, headers[k].ob.y);
        let b = lerp_samples(ob, headers[k].fb.x, vi, headers[k].bmin_b.xyz, headers[k].step_b.xyz, q32);
        p += b.p * wb;
        n += b.n * wb;
        t += b.t * wb;
    }
    let inst = visible[k].instance;
    let w0 = instances[inst].world[0].xyz;
    let w1 = instances[inst].world[1].xyz;
    let w2 = instances[inst].world[2].xyz;
    let w3 = instances[inst].world[3].xyz;
    let wp = w0 * p.x + w1 * p.y + w2 * p.z + w3;
    var out: SkinnedVertex;
    out.px = wp.x;
    out.py = wp.y;
    out.pz = wp.z;
    out.normal = oct_encode(normalize(w0 * n.x + w1 * n.y + w2 * n.z));
    out.tangent = oct_encode(normalize(w0 * t.x + w1 * t.y + w2 * t.z));
    skinned[visible[k].skinned_base + vi] = out;
}

@compute @workgroup_size(64)
fn main_q16(@builtin(global_invocation_id) gid: vec3<u32>) {
    run(gid, false);
}

@compute @workgroup_size(64)
fn main_q32(@builtin(global_invocation_id) gid: vec3<u32>) {
    run(gid, true);
}
