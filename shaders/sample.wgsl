// Pass 1, sample: one invocation per (visible instance, node). Local TRS of every node: each of the
// instance's clip layers sampled as glTF 2.0 defines STEP / LINEAR (slerp on the shorter arc)
// / CUBICSPLINE (rest value where a clip does not animate a path), then blended by weight:
// weighted mean of translations and scales, hemisphere-aligned weighted sum of rotations,
// normalised, each layer's weight times its mask at the node; then the additive layers'
// deltas against their reference poses. Oracle: anim::blend::sample_layered (and
// anim::sample::sample_channel).

// A clip's channel for one (clip, node, path); key_count == 0: not animated (rest value).
struct ChannelRef {
    time_offset: u32,
    value_offset: u32,
    key_count: u32,
    // 0 STEP, 1 LINEAR, 2 CUBICSPLINE.
    interpolation: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// Index: (clip * node_count + node) * 3 + path (0 translation, 1 rotation, 2 scale).
@group(0) @binding(2) var<storage, read> channels: array<ChannelRef>;
@group(0) @binding(3) var<storage, read> times: array<f32>;
@group(0) @binding(4) var<storage, read> values: array<vec4<f32>>;
// Rest TRS: node * 3 + path.
@group(0) @binding(5) var<storage, read> rest: array<vec4<f32>>;
// Output: (instance * node_count + node) * 3 + path, kept across frames (animation LOD).
@group(0) @binding(6) var<storage, read_write> locals: array<vec4<f32>>;
// The instances to resample this frame (pass cull_lod) and their count.
@group(0) @binding(7) var<storage, read> update_list: array<u32>;
@group(0) @binding(8) var<storage, read> counters: array<u32, 16>;
// The character's layer masks: mask * node_count + node (anim::mask).
@group(0) @binding(9) var<storage, read> masks: array<f32>;
// Additive reference poses: (pose * node_count + node) * 3 + path.
@group(0) @binding(10) var<storage, read> additive_refs: array<vec4<f32>>;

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

fn find_key(off: u32, n: u32, t: f32) -> Key {
    if t <= times[off] {
        return Key(0u, 0.0);
    }
    if t >= times[off + n - 1u] {
        return Key(n - 1u, 0.0);
    }
    var lo = 0u;
    var hi = n - 1u;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if times[off + mid] <= t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let u = (t - times[off + lo]) / (times[off + hi] - times[off + lo]);
    return Key(lo, u);
}

fn hermite(v0: vec4<f32>, m0: vec4<f32>, v1: vec4<f32>, m1: vec4<f32>, u: f32) -> vec4<f32> {
    let u2 = u * u;
    let u3 = u2 * u;
    return v0 * (2.0 * u3 - 3.0 * u2 + 1.0) + m0 * (u3 - 2.0 * u2 + u) + v1 * (-2.0 * u3 + 3.0 * u2) + m1 * (u3 - u2);
}

fn sample_channel(ch: ChannelRef, rotation: bool, t: f32) -> vec4<f32> {
    let key = find_key(ch.time_offset, ch.key_count, t);
    let k = key.k;
    let last = ch.key_count - 1u;
    let vo = ch.value_offset;
    var v: vec4<f32>;
    if ch.interpolation == 0u {
        v = values[vo + k];
    } else if ch.interpolation == 1u {
        if k == last {
            v = values[vo + k];
        } else if rotation {
            v = slerp_short(values[vo + k], values[vo + k + 1u], key.u);
        } else {
            v = mix(values[vo + k], values[vo + k + 1u], key.u);
        }
    } else {
        if k == last {
            v = values[vo + 3u * k + 1u];
        } else {
            let dt = times[ch.time_offset + k + 1u] - times[ch.time_offset + k];
            let v0 = values[vo + 3u * k + 1u];
            let m0 = values[vo + 3u * k + 2u] * dt;
            let v1 = values[vo + 3u * (k + 1u) + 1u];
            let m1 = values[vo + 3u * (k + 1u)] * dt;
            v = hermite(v0, m0, v1, m1, key.u);
        }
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
fn layer_value(clip: u32, node: u32, path: u32, t: f32) -> vec4<f32> {
    let ch = channels[(clip * frame.node_count + node) * 3u + path];
    if ch.key_count == 0u {
        return rest[node * 3u + path];
    }
    return sample_channel(ch, path == 1u, t);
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
    return layer.weight * masks[m * frame.node_count + node];
}

// a / b per component, 1 where b is 0.
fn scale_ratio(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return select(a / b, vec4<f32>(1.0), b == vec4<f32>(0.0));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_UPDATE] * frame.node_count {
        return;
    }
    let inst = update_list[idx / frame.node_count];
    let node = idx % frame.node_count;
    var total = 0.0;
    var t = vec4<f32>(0.0);
    var r = vec4<f32>(0.0);
    var s = vec4<f32>(0.0);
    var first = vec4<f32>(0.0);
    var have_first = false;
    // Normal layers: weighted mean (the host dropped zero-weight layers and put these first).
    let normal = instances[inst].normal_layers;
    for (var l = 0u; l < normal; l++) {
        let layer = instances[inst].layers[l];
        let w = node_weight(layer, node);
        if w > 0.0 {
            total += w;
            t += layer_value(layer.clip, node, 0u, layer.time) * w;
            s += layer_value(layer.clip, node, 2u, layer.time) * w;
            let q = layer_value(layer.clip, node, 1u, layer.time);
            if !have_first {
                first = q;
                have_first = true;
            }
            r += select(q, -q, dot(q, first) < 0.0) * w;
        }
    }
    var ot = rest[node * 3u];
    var orot = rest[node * 3u + 1u];
    var os = rest[node * 3u + 2u];
    if total > 0.0 {
        ot = t / total;
        orot = normalize(r);
        os = s / total;
    }
    // Additive layers, in order: the delta against the reference pose, scaled by weight.
    let count = instances[inst].layer_count;
    for (var l = normal; l < count; l++) {
        let layer = instances[inst].layers[l];
        let w = node_weight(layer, node);
        if w > 0.0 {
            let ro = ((layer.flags >> 16u) * frame.node_count + node) * 3u;
            let ct = layer_value(layer.clip, node, 0u, layer.time);
            let cq = layer_value(layer.clip, node, 1u, layer.time);
            let cs = layer_value(layer.clip, node, 2u, layer.time);
            let rq = additive_refs[ro + 1u];
            let dq = normalize(qmul(vec4<f32>(-rq.xyz, rq.w), cq));
            orot = normalize(qmul(orot, slerp_short(vec4<f32>(0.0, 0.0, 0.0, 1.0), dq, w)));
            ot += (ct - additive_refs[ro]) * w;
            os *= vec4<f32>(1.0) + (scale_ratio(cs, additive_refs[ro + 2u]) - vec4<f32>(1.0)) * w;
        }
    }
    let o = (inst * frame.node_count + node) * 3u;
    locals[o] = vec4<f32>(ot.xyz, 0.0);
    locals[o + 1u] = orot;
    locals[o + 2u] = vec4<f32>(os.xyz, 0.0);
}
