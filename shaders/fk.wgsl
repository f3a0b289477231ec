// Pass 2, fk: one invocation per visible skeletal instance (fk_list: explicit ones skip it). Walks the skeleton parent before child,
// model[i] = model[parent(i)] * local(i), then writes the skinning palette
// world * model[node] * inverse_bind as three rows of a 3x4 affine matrix.
// Oracle: anim::fk::local_to_model and anim::fk::model_to_palette.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// Parent node index, -1 for roots; parents precede children.
@group(0) @binding(2) var<storage, read> parents: array<i32>;
@group(0) @binding(3) var<storage, read> locals: array<vec4<f32>>;
// Model-space matrix of every node: instance * node_count + node. Scratch for the walk
// (a storage buffer rather than a private array: lavapipe compiles private arrays indexed
// dynamically very slowly), also read back by `horde pose`.
@group(0) @binding(4) var<storage, read_write> globals: array<mat4x4<f32>>;
// Per palette entry: the node it follows.
@group(0) @binding(5) var<storage, read> palette_nodes: array<u32>;
@group(0) @binding(6) var<storage, read> inverse_bind: array<mat4x4<f32>>;
// Output: (visible slot * palette_count + entry) * 3 + row.
@group(0) @binding(7) var<storage, read_write> palette: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> visible: array<Visible>;
@group(0) @binding(9) var<storage, read> counters: array<u32, 16>;

const MAX_IK_ENTRIES: u32 = 8u;

// IK corrections from the CPU (host: passes::types::IkInstanceGpu), per placed instance.
struct IkEntry {
    node: u32,
    weight: f32,
    _pad0: u32,
    _pad1: u32,
    rotation: vec4<f32>,
}

struct IkInstance {
    count: u32,
    pelvis_node: u32,
    _pad0: u32,
    _pad1: u32,
    pelvis_offset: vec4<f32>,
    entries: array<IkEntry, 8>,
}

// Compact: only the instances being corrected this frame, addressed by Instance.ik.
@group(0) @binding(10) var<storage, read> ik: array<IkInstance>;
// Visible slots whose skeleton runs (pass cull_lod), C_SKELETAL of them.
@group(0) @binding(11) var<storage, read> fk_list: array<u32>;

// Shorter-arc nlerp; mirrors anim::ik::apply::blend_rotation.
fn blend_rot(a: vec4<f32>, b_in: vec4<f32>, w: f32) -> vec4<f32> {
    var b = b_in;
    if dot(a, b) < 0.0 {
        b = -b;
    }
    let r = a + (b - a) * w;
    if dot(r, r) > 0.0 {
        return normalize(r);
    }
    return a;
}

// T * R * S, the same arithmetic as glam's Mat4::from_scale_rotation_translation.
fn trs_matrix(t: vec4<f32>, q: vec4<f32>, s: vec4<f32>) -> mat4x4<f32> {
    let x2 = q.x + q.x;
    let y2 = q.y + q.y;
    let z2 = q.z + q.z;
    let xx = q.x * x2;
    let xy = q.x * y2;
    let xz = q.x * z2;
    let yy = q.y * y2;
    let yz = q.y * z2;
    let zz = q.z * z2;
    let wx = q.w * x2;
    let wy = q.w * y2;
    let wz = q.w * z2;
    return mat4x4<f32>(
        vec4<f32>(1.0 - (yy + zz), xy + wz, xz - wy, 0.0) * s.x,
        vec4<f32>(xy - wz, 1.0 - (xx + zz), yz + wx, 0.0) * s.y,
        vec4<f32>(xz + wy, yz - wx, 1.0 - (xx + yy), 0.0) * s.z,
        vec4<f32>(t.xyz, 1.0),
    );
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_SKELETAL] {
        return;
    }
    let k = fk_list[idx];
    let inst = visible[k].instance;
    let nodes = frame.node_count;
    let base = k * nodes;
    let slot = instances[inst].ik;
    var n_ik = 0u;
    if slot != 0xffffffffu {
        n_ik = min(ik[slot].count, MAX_IK_ENTRIES);
    }
    for (var i = 0u; i < nodes; i++) {
        // Local poses are stored per placed instance (sample pass), matrices per visible slot.
        let l = (inst * nodes + i) * 3u;
        var t = locals[l];
        var q = locals[l + 1u];
        // IK overrides, as anim::ik::apply::apply_overrides: pelvis offset, then each
        // entry for this node in order.
        if n_ik > 0u {
            if ik[slot].pelvis_node == i {
                t = vec4<f32>(t.xyz + ik[slot].pelvis_offset.xyz, t.w);
            }
            for (var e = 0u; e < n_ik; e++) {
                let en = ik[slot].entries[e];
                if en.node == i {
                    q = blend_rot(q, en.rotation, en.weight);
                }
            }
        }
        let local = trs_matrix(t, q, locals[l + 2u]);
        let p = parents[i];
        if p < 0 {
            globals[base + i] = local;
        } else {
            globals[base + i] = globals[base + u32(p)] * local;
        }
    }
    let world = instances[inst].world;
    for (var e = 0u; e < frame.palette_count; e++) {
        let m = world * globals[base + palette_nodes[e]] * inverse_bind[e];
        let o = (k * frame.palette_count + e) * 3u;
        // Rows of the affine part: row r = (m[0][r], m[1][r], m[2][r], m[3][r]).
        palette[o] = vec4<f32>(m[0].x, m[1].x, m[2].x, m[3].x);
        palette[o + 1u] = vec4<f32>(m[0].y, m[1].y, m[2].y, m[3].y);
        palette[o + 2u] = vec4<f32>(m[0].z, m[1].z, m[2].z, m[3].z);
    }
}
