// Pass 3b, explicit (skin stage, for LODs >= frame.explicit_from): baked vertex animation
// played back instead of sample + fk + skin. One invocation per (instance in the LOD's list,
// vertex of the LOD), on the skin pass's grid: the two samples around the instance's time
// are lerped (positions) and nlerped (normals, tangents), the two heaviest baked layers are
// blended by their normalised weights, and the result goes to world space into the
// instance's range of the skinned-vertex pool. Oracle: anim::explicit::play.

// One baked entry (host: passes::explicit::VaClipGpu), indexed by the model's clip; entry
// frame.clip_count is the rest pose.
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
    _pad0: u32,
    _pad1: u32,
}


@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
@group(0) @binding(2) var<storage, read> visible: array<Visible>;
@group(0) @binding(3) var<storage, read> counters: array<u32, 16>;
@group(0) @binding(4) var<storage, read> lod_lists: array<u32>;
@group(0) @binding(5) var<uniform> lod_params: LodParams;
@group(0) @binding(6) var<storage, read> clips: array<VaClip>;
@group(0) @binding(7) var<storage, read> records: array<u32>;
@group(0) @binding(8) var<storage, read_write> skinned: array<SkinnedVertex>;

struct Baked {
    p: vec3<f32>,
    n: vec3<f32>,
    t: vec3<f32>,
}

// Sample k of entry c, LOD lod, vertex v. Q16: xy, z, normal, tangent; Q32: x, y, z, normal,
// tangent.
fn record(c: VaClip, lod: u32, k: u32, v: u32, q32: bool) -> Baked {
    var b: Baked;
    if q32 {
        let at = c.lod_offset[lod] + (k * frame.lod_vertex_count[lod] + v) * 5u;
        b.p = vec3<f32>(bitcast<f32>(records[at]), bitcast<f32>(records[at + 1u]), bitcast<f32>(records[at + 2u]));
        b.n = oct_decode(records[at + 3u]);
        b.t = oct_decode(records[at + 4u]);
    } else {
        let at = c.lod_offset[lod] + (k * frame.lod_vertex_count[lod] + v) * 4u;
        let xy = records[at];
        let q = vec3<f32>(f32(xy & 0xffffu), f32(xy >> 16u), f32(records[at + 1u] & 0xffffu));
        b.p = c.bmin.xyz + q * c.step.xyz;
        b.n = oct_decode(records[at + 2u]);
        b.t = oct_decode(records[at + 3u]);
    }
    return b;
}

// Entry c at time t: the lerp of its two samples around t (anim::explicit::play_vertex).
fn play(c: VaClip, lod: u32, t: f32, v: u32, q32: bool) -> Baked {
    let n = max(c.frames, 1u);
    var u = 0.0;
    if c.bmin.w > 0.0 {
        u = clamp(t / c.bmin.w, 0.0, 1.0) * f32(n);
    }
    let k = min(u32(floor(u)), n - 1u);
    let a = u - f32(k);
    let p = record(c, lod, k, v, q32);
    let q = record(c, lod, k + 1u, v, q32);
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
    let inst = visible[k].instance;
    // The two heaviest layers with baked clips (anim::explicit::explicit_layers).
    var ca = frame.clip_count;
    var ta = 0.0;
    var wa = 0.0;
    var cb = frame.clip_count;
    var tb = 0.0;
    var wb = 0.0;
    for (var l = 0u; l < MAX_LAYERS; l++) {
        let layer = instances[inst].layers[l];
        if layer.weight > 0.0 && layer.clip < frame.clip_count && clips[layer.clip].baked != 0u {
            if layer.weight > wa {
                cb = ca;
                tb = ta;
                wb = wa;
                ca = layer.clip;
                ta = layer.time;
                wa = layer.weight;
            } else if layer.weight > wb {
                cb = layer.clip;
                tb = layer.time;
                wb = layer.weight;
            }
        }
    }
    if wa <= 0.0 {
        ca = frame.clip_count;
        ta = 0.0;
        wa = 1.0;
    } else {
        let s = wa + wb;
        wa = wa / s;
        wb = wb / s;
    }
    let a = play(clips[ca], lod, ta, vi, q32);
    var p = a.p * wa;
    var n = a.n * wa;
    var t = a.t * wa;
    if wb > 0.0 {
        let b = play(clips[cb], lod, tb, vi, q32);
        p += b.p * wb;
        n += b.n * wb;
        t += b.t * wb;
    }
    let world = instances[inst].world;
    let wp = world * vec4<f32>(p, 1.0);
    var out: SkinnedVertex;
    out.px = wp.x;
    out.py = wp.y;
    out.pz = wp.z;
    out.normal = oct_encode(normalize((world * vec4<f32>(n, 0.0)).xyz));
    out.tangent = oct_encode(normalize((world * vec4<f32>(t, 0.0)).xyz));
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
