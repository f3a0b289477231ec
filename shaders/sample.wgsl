// Pass 1, sample: one invocation per (visible instance, node). Local TRS of every node: each of the
// instance's clip layers sampled as glTF 2.0 defines STEP / LINEAR (slerp on the shorter arc)
// / CUBICSPLINE (rest value where a clip does not animate a path), then blended by weight:
// weighted mean of translations and scales, hemisphere-aligned weighted sum of rotations,
// normalised, each layer's weight times its mask at the node; then the additive layers'
// deltas against their reference poses. Oracle: anim::blend::sample_layered (and
// anim::sample::sample_channel).

// A clip's channel for one (clip, node, path), as decoded from its texel of the clip table;
// key_count == 0: not animated (rest value).
struct Channel {
    time_offset: u32,
    value_offset: u32,
    key_count: u32,
    // 0 STEP, 1 LINEAR, 2 CUBICSPLINE.
    interpolation: u32,
    // Keys per second when the keys are evenly spaced (passes::character::key_grid), else 0.
    key_rate: f32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// The character's clip table (host: passes::character::clip_table; a storage image, which
// lavapipe reads far faster than a storage buffer): texel 0 = first texel of the channel refs,
// key times, key values and rest pose; texel 1 = those of the masks and additive references.
// Channel refs: (clip * node_count + node) * 3 + path (0 translation, 1 rotation, 2 scale).
// Rest TRS: node * 3 + path. Masks: mask * node_count + node, four per texel. Additive
// reference poses: (pose * node_count + node) * 3 + path.
@group(0) @binding(2) var clip_table: texture_storage_2d<rgba32uint, read>;
// Output: (instance * node_count + node) * 3 + path, kept across frames (animation LOD).
@group(0) @binding(3) var<storage, read_write> locals: array<vec4<f32>>;
// The instances to resample this frame (pass cull_lod) and their count.
@group(0) @binding(4) var<storage, read> update_list: array<u32>;
@group(0) @binding(5) var<storage, read> counters: array<u32, 16>;
// The instances again, as vec4 words, so that a layer is one load instead of four (Instance
// is INSTANCE_VEC4S vec4 long, its layers from vec4 INSTANCE_LAYERS_VEC4; tests/layout.rs).
@group(0) @binding(6) var<storage, read> instance_words: array<vec4<u32>>;

const INSTANCE_VEC4S: u32 = 17u;
const INSTANCE_LAYERS_VEC4: u32 = 5u;

fn load_layer(inst: u32, l: u32) -> Layer {
    let w = instance_words[inst * INSTANCE_VEC4S + INSTANCE_LAYERS_VEC4 + l];
    return Layer(w.x, bitcast<f32>(w.y), bitcast<f32>(w.z), w.w);
}

fn texel(i: u32) -> vec4<u32> {
    return textureLoad(clip_table, table_xy(i));
}

// Section starts (texels 0 and 1), read once per invocation.
struct Bases {
    channels: u32,
    times: u32,
    values: u32,
    rest: u32,
    masks: u32,
    refs: u32,
}

var<private> bases: Bases;

fn load_bases() {
    let a = texel(0u);
    let b = texel(1u);
    bases = Bases(a.x, a.y, a.z, a.w, b.x, b.y);
}

fn channel(i: u32) -> Channel {
    // [time offset, value offset, key count | interpolation << 30, key rate] (clip_table).
    let c = texel(bases.channels + i);
    return Channel(c.x, c.y, c.z & 0x3fffffffu, c.z >> 30u, bitcast<f32>(c.w));
}

fn key_time(i: u32) -> f32 {
    let q = texel(bases.times + (i >> 2u));
    return bitcast<f32>(select(select(q.w, q.z, (i & 3u) == 2u), select(q.y, q.x, (i & 3u) == 0u), (i & 3u) < 2u));
}

fn key_value(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(texel(bases.values + i));
}

fn rest_value(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(texel(bases.rest + i));
}

fn mask_weight(i: u32) -> f32 {
    let q = texel(bases.masks + (i >> 2u));
    return bitcast<f32>(select(select(q.w, q.z, (i & 3u) == 2u), select(q.y, q.x, (i & 3u) == 0u), (i & 3u) < 2u));
}

fn additive_ref(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(texel(bases.refs + i));
}

// Mirrors anim::quat::slerp_short.
fn slerp_short(a: vec4<f32>, b_in: vec4<f32>, t: f32) -> vec4<f32> {
    var b = b_in;
    var d = dot(a, b);
    if d < 0.0 {
        b = -b;
        d = -d;
    }
    if d > 0.9995 {
        return normalize(mix(a, b, t));
    }
    let theta = acos(min(d, 1.0));
    let s = sin(theta);
    let wa = sin((1.0 - t) * theta) / s;
    let wb = sin(t * theta) / s;
    return normalize(a * wa + b * wb);
}

// Mirrors anim::sample::find_key: returns (k, u) packed as vec2 (k as f32 bits).
struct Key {
    k: u32,
    u: f32,
}

// Evenly spaced keys (rate > 0) are found by their index from the time, corrected by one
// key either way to the exact bracket the binary search gives (the host allows a quarter key
// of unevenness), so the search below starts bracketed and runs no step.
// `search` false (a constant of the entry point, for characters whose every channel is on a
// grid): no binary search at all, since lavapipe would run its loop body once even when no
// lane needs it.
fn find_key(off: u32, n: u32, t: f32, rate: f32, search: bool) -> Key {
    let t0 = key_time(off);
    if t <= t0 {
        return Key(0u, 0.0);
    }
    if t >= key_time(off + n - 1u) {
        return Key(n - 1u, 0.0);
    }
    var lo = 0u;
    var hi = n - 1u;
    if !search || rate > 0.0 {
        var k = min(u32((t - t0) * rate), n - 2u);
        if key_time(off + k + 1u) <= t {
            k = k + 1u;
        } else if key_time(off + k) > t {
            k = k - 1u;
        }
        lo = k;
        hi = k + 1u;
    }
    while search && hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if key_time(off + mid) <= t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let u = (t - key_time(off + lo)) / (key_time(off + hi) - key_time(off + lo));
    return Key(lo, u);
}

fn hermite(v0: vec4<f32>, m0: vec4<f32>, v1: vec4<f32>, m1: vec4<f32>, u: f32) -> vec4<f32> {
    let u2 = u * u;
    let u3 = u2 * u;
    return v0 * (2.0 * u3 - 3.0 * u2 + 1.0) + m0 * (u3 - 2.0 * u2 + u) + v1 * (-2.0 * u3 + 3.0 * u2) + m1 * (u3 - u2);
}

// One value load per key (two for CUBICSPLINE's tangents) whatever the interpolation:
// lavapipe runs every branch under a mask, so loads in untaken branches cost as much as taken
// ones. STEP and the last key interpolate with u = 0, which gives the key's value.
// `cubic` false (a constant of the entry point, for characters with no CUBICSPLINE channel):
// no Hermite stage, whose tangent loads and arithmetic every sample paid (14 % of the pass).
fn sample_channel(ch: Channel, rotation: bool, t: f32, search: bool, cubic_on: bool) -> vec4<f32> {
    let key = find_key(ch.time_offset, ch.key_count, t, ch.key_rate, search);
    let k = key.k;
    let last = ch.key_count - 1u;
    let vo = ch.value_offset;
    let cubic = cubic_on && ch.interpolation == 2u;
    let k1 = min(k + 1u, last);
    // CUBICSPLINE keys are (in-tangent, value, out-tangent) triples.
    let i0 = select(vo + k, vo + 3u * k + 1u, cubic);
    let i1 = select(vo + k1, vo + 3u * k1 + 1u, cubic);
    let v0 = key_value(i0);
    let v1 = key_value(i1);
    let u = select(key.u, 0.0, ch.interpolation == 0u || k == last);
    var v: vec4<f32>;
    if cubic {
        let dt = key_time(ch.time_offset + k1) - key_time(ch.time_offset + k);
        v = hermite(v0, key_value(i0 + 1u) * dt, v1, key_value(i1 - 1u) * dt, u);
    } else if rotation {
        v = slerp_short(v0, v1, u);
    } else {
        v = mix(v0, v1, u);
    }
    if rotation {
        let l = length(v);
        if l > 0.0 {
            v = v / l;
        } else {
            v = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        }
    }
    return v;
}

// A node's path under one clip: its channel's sample, else the rest value.
fn layer_value(clip: u32, node: u32, path: u32, t: f32, search: bool, cubic: bool) -> vec4<f32> {
    let ch = channel((clip * frame.node_count + node) * 3u + path);
    if ch.key_count == 0u {
        return rest_value(node * 3u + path);
    }
    return sample_channel(ch, path == 1u, t, search, cubic);
}

// Hamilton product a * b, quaternions as (x, y, z, w).
fn qmul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

// A layer's weight at `node`: its weight times its mask's (anim::blend::node_weight).
fn node_weight(layer: Layer, node: u32) -> f32 {
    let m = layer.flags & 0xffffu;
    if m == LAYER_NONE {
        return layer.weight;
    }
    return layer.weight * mask_weight(m * frame.node_count + node);
}

// a / b per component, 1 where b is 0.
fn scale_ratio(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return select(a / b, vec4<f32>(1.0), b == vec4<f32>(0.0));
}

// `additive` is a constant of each entry point: batches without additive layers run a
// `sample_g*_a0_*` entry point, which carries no additive stage (lavapipe runs every loop body at least
// once under a mask, so an empty additive loop still cost its whole body).
// `scale` false (characters none of whose clips animate scale): every layer's scale is the
// rest scale, so it is not sampled. `cubic` false: see `sample_channel`.
fn run_sample(gid: vec3<u32>, nwg: vec3<u32>, additive: bool, search: bool, scale: bool, cubic: bool) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_UPDATE] * frame.node_count {
        return;
    }
    load_bases();
    let inst = update_list[idx / frame.node_count];
    let node = idx % frame.node_count;
    var total = 0.0;
    var t = vec4<f32>(0.0);
    var r = vec4<f32>(0.0);
    var s = vec4<f32>(0.0);
    var first = vec4<f32>(0.0);
    var have_first = false;
    let rest_scale = rest_value(node * 3u + 2u);
    // Normal layers: weighted mean (the host dropped zero-weight layers and put these first).
    let normal = instances[inst].normal_layers;
    for (var l = 0u; l < normal; l++) {
        let layer = load_layer(inst, l);
        let w = node_weight(layer, node);
        if w > 0.0 {
            total += w;
            t += layer_value(layer.clip, node, 0u, layer.time, search, cubic) * w;
            if scale {
                s += layer_value(layer.clip, node, 2u, layer.time, search, cubic) * w;
            } else {
                s += rest_scale * w;
            }
            let q = layer_value(layer.clip, node, 1u, layer.time, search, cubic);
            if !have_first {
                first = q;
                have_first = true;
            }
            r += select(q, -q, dot(q, first) < 0.0) * w;
        }
    }
    var ot = rest_value(node * 3u);
    var orot = rest_value(node * 3u + 1u);
    var os = rest_scale;
    if total > 0.0 {
        ot = t / total;
        orot = normalize(r);
        os = s / total;
    }
    // Additive layers, in order: the delta against the reference pose, scaled by weight.
    var count = normal;
    if additive {
        count = instances[inst].layer_count;
    }
    for (var l = normal; additive && l < count; l++) {
        let layer = load_layer(inst, l);
        let w = node_weight(layer, node);
        if w > 0.0 {
            let ro = ((layer.flags >> 16u) * frame.node_count + node) * 3u;
            let ct = layer_value(layer.clip, node, 0u, layer.time, search, cubic);
            let cq = layer_value(layer.clip, node, 1u, layer.time, search, cubic);
            var cs = rest_scale;
            if scale {
                cs = layer_value(layer.clip, node, 2u, layer.time, search, cubic);
            }
            let rq = additive_ref(ro + 1u);
            let dq = normalize(qmul(vec4<f32>(-rq.xyz, rq.w), cq));
            orot = normalize(qmul(orot, slerp_short(vec4<f32>(0.0, 0.0, 0.0, 1.0), dq, w)));
            ot += (ct - additive_ref(ro)) * w;
            os *= vec4<f32>(1.0) + (scale_ratio(cs, additive_ref(ro + 2u)) - vec4<f32>(1.0)) * w;
        }
    }
    let o = (inst * frame.node_count + node) * 3u;
    locals[o] = vec4<f32>(ot.xyz, 0.0);
    locals[o + 1u] = orot;
    locals[o + 2u] = vec4<f32>(os.xyz, 0.0);
}

// Entry points sample_g{key grid}_a{additive}_s{scale}_c{cubic}, each with its stages folded in.

@compute @workgroup_size(64)
fn sample_g0_a0_s0_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, true, false, false);
}

@compute @workgroup_size(64)
fn sample_g0_a0_s0_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, true, false, true);
}

@compute @workgroup_size(64)
fn sample_g0_a0_s1_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, true, true, false);
}

@compute @workgroup_size(64)
fn sample_g0_a0_s1_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, true, true, true);
}

@compute @workgroup_size(64)
fn sample_g0_a1_s0_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, true, false, false);
}

@compute @workgroup_size(64)
fn sample_g0_a1_s0_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, true, false, true);
}

@compute @workgroup_size(64)
fn sample_g0_a1_s1_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, true, true, false);
}

@compute @workgroup_size(64)
fn sample_g0_a1_s1_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, true, true, true);
}

@compute @workgroup_size(64)
fn sample_g1_a0_s0_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, false, false, false);
}

@compute @workgroup_size(64)
fn sample_g1_a0_s0_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, false, false, true);
}

@compute @workgroup_size(64)
fn sample_g1_a0_s1_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, false, true, false);
}

@compute @workgroup_size(64)
fn sample_g1_a0_s1_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, false, false, true, true);
}

@compute @workgroup_size(64)
fn sample_g1_a1_s0_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, false, false, false);
}

@compute @workgroup_size(64)
fn sample_g1_a1_s0_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, false, false, true);
}

@compute @workgroup_size(64)
fn sample_g1_a1_s1_c0(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, false, true, false);
}

@compute @workgroup_size(64)
fn sample_g1_a1_s1_c1(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_sample(gid, nwg, true, false, true, true);
}
