// Pass 2, fk: one invocation per visible skeletal instance (fk_list: explicit ones skip it). Walks the skeleton parent before child,
// model[i] = model[parent(i)] * local(i), and writes the skinning palette
// world * model[node] * inverse_bind of each node's palette entries as it goes, as three rows
// of a 3x4 affine matrix. Oracle: anim::fk::local_to_model and anim::fk::model_to_palette.
//
// Cost on lavapipe (../shared/LAVAPIPE.md, tools/lvp_loads.rs): per-lane storage-buffer
// traffic is what costs, so the matrices are affine (three rows), a node whose parent is the
// node before it (a chain: most of a skeleton) takes the parent from a register, and only a
// node with another child is kept in memory (`globals`, unless the renderer keeps every model
// matrix for read-back). The skeleton and inverse binds come from a table (a storage image).

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// The skeleton (host: passes::character::skeleton_table): per node [parent (0xffffffff: a
// root), flags (FK_CHAIN, FK_STORE), first palette record, palette records], then per palette
// record [entry, 0, 0, 0] and the rows of its inverse bind matrix (4 texels, f32 bits).
@group(0) @binding(2) var skeleton: texture_storage_2d<rgba32uint, read>;
@group(0) @binding(3) var<storage, read> locals: array<vec4<f32>>;
// Model-space matrices, 4 vec4 per (visible slot * node_count + node): in `main_models`
// every node's, as mat4 columns (read back by `horde pose`, stress verify and the tests);
// without, only the FK_STORE nodes', as three rows.
@group(0) @binding(4) var<storage, read_write> globals: array<vec4<f32>>;
// Output: (visible slot * palette_count + entry) * 3 + row.
@group(0) @binding(5) var<storage, read_write> palette: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> visible: array<Visible>;
@group(0) @binding(7) var<storage, read> counters: array<u32, 16>;

const FK_CHAIN: u32 = 1u;
const FK_STORE: u32 = 2u;
const NO_PARENT: u32 = 0xffffffffu;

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
@group(0) @binding(8) var<storage, read> ik: array<IkInstance>;
// Visible slots whose skeleton runs (pass cull_lod), C_SKELETAL of them.
@group(0) @binding(9) var<storage, read> fk_list: array<u32>;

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

// An affine matrix as its three rows: row r = (m[0][r], m[1][r], m[2][r], m[3][r]).
struct Affine {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
}

// T * R * S, the same arithmetic as glam's Mat4::from_scale_rotation_translation, as rows.
fn trs_rows(t: vec4<f32>, q: vec4<f32>, s: vec4<f32>) -> Affine {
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
    return Affine(
        vec4<f32>((1.0 - (yy + zz)) * s.x, (xy - wz) * s.y, (xz + wy) * s.z, t.x),
        vec4<f32>((xy + wz) * s.x, (1.0 - (xx + zz)) * s.y, (yz - wx) * s.z, t.y),
        vec4<f32>((xz - wy) * s.x, (yz + wx) * s.y, (1.0 - (xx + yy)) * s.z, t.z),
    );
}

// One row of a * b, b affine (b's fourth row is (0, 0, 0, 1)).
fn row_mul(r: vec4<f32>, b: Affine) -> vec4<f32> {
    return r.x * b.r0 + r.y * b.r1 + r.z * b.r2 + vec4<f32>(0.0, 0.0, 0.0, r.w);
}

fn mul_affine(a: Affine, b: Affine) -> Affine {
    return Affine(row_mul(a.r0, b), row_mul(a.r1, b), row_mul(a.r2, b));
}

// One row of a * b for a 4x4 b given as its rows.
fn row_mul4(r: vec4<f32>, b0: vec4<f32>, b1: vec4<f32>, b2: vec4<f32>, b3: vec4<f32>) -> vec4<f32> {
    return r.x * b0 + r.y * b1 + r.z * b2 + r.w * b3;
}

fn skel(i: u32) -> vec4<u32> {
    return textureLoad(skeleton, table_xy(i));
}

fn skel_f(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(skeleton, table_xy(i)));
}

fn store_model(at: u32, m: Affine, columns: bool) {
    let o = at * 4u;
    if columns {
        globals[o] = vec4<f32>(m.r0.x, m.r1.x, m.r2.x, 0.0);
        globals[o + 1u] = vec4<f32>(m.r0.y, m.r1.y, m.r2.y, 0.0);
        globals[o + 2u] = vec4<f32>(m.r0.z, m.r1.z, m.r2.z, 0.0);
        globals[o + 3u] = vec4<f32>(m.r0.w, m.r1.w, m.r2.w, 1.0);
    } else {
        globals[o] = m.r0;
        globals[o + 1u] = m.r1;
        globals[o + 2u] = m.r2;
    }
}

fn load_model(at: u32, columns: bool) -> Affine {
    let o = at * 4u;
    if columns {
        let c0 = globals[o];
        let c1 = globals[o + 1u];
        let c2 = globals[o + 2u];
        let c3 = globals[o + 3u];
        return Affine(
            vec4<f32>(c0.x, c1.x, c2.x, c3.x),
            vec4<f32>(c0.y, c1.y, c2.y, c3.y),
            vec4<f32>(c0.z, c1.z, c2.z, c3.z),
        );
    }
    return Affine(globals[o], globals[o + 1u], globals[o + 2u]);
}

// `use_ik` is a constant of each entry point: a frame without IK corrections for the
// character runs `main_no_ik`, which carries no IK code at all (lavapipe runs both sides of
// every branch under a mask, so untaken code inside the node loop still costs; measured 0.2 ms
// of 1.1 at 1,000 instances).
// `columns` likewise: only `main_models` (frames whose renderer keeps every model matrix for
// read-back) carries the column-major stores and loads.
fn run_fk(gid: vec3<u32>, nwg: vec3<u32>, use_ik: bool, columns: bool) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_SKELETAL] {
        return;
    }
    let k = fk_list[idx];
    let inst = visible[k].instance;
    let nodes = frame.node_count;
    let pal = frame.palette_count;
    let base = k * nodes;
    let slot = instances[inst].ik;
    var n_ik = 0u;
    if use_ik && slot != 0xffffffffu {
        n_ik = min(ik[slot].count, MAX_IK_ENTRIES);
    }
    // The world matrix's first three rows (the palette's rows need no more of it).
    let wm = instances[inst].world;
    let w0 = vec4<f32>(wm[0].x, wm[1].x, wm[2].x, wm[3].x);
    let w1 = vec4<f32>(wm[0].y, wm[1].y, wm[2].y, wm[3].y);
    let w2 = vec4<f32>(wm[0].z, wm[1].z, wm[2].z, wm[3].z);
    var prev = Affine(vec4<f32>(1.0, 0.0, 0.0, 0.0), vec4<f32>(0.0, 1.0, 0.0, 0.0), vec4<f32>(0.0, 0.0, 1.0, 0.0));
    for (var i = 0u; i < nodes; i++) {
        let info = skel(i);
        // Local poses are stored per placed instance (sample pass), matrices per visible slot.
        let l = (inst * nodes + i) * 3u;
        var t = locals[l];
        var q = locals[l + 1u];
        // IK overrides, as anim::ik::apply::apply_overrides: pelvis offset, then each
        // entry for this node in order.
        if use_ik && n_ik > 0u {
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
        let local = trs_rows(t, q, locals[l + 2u]);
        var m = local;
        if info.x != NO_PARENT {
            if (info.y & FK_CHAIN) != 0u {
                m = mul_affine(prev, local);
            } else {
                m = mul_affine(load_model(base + info.x, columns), local);
            }
        }
        if columns || (info.y & FK_STORE) != 0u {
            store_model(base + i, m, columns);
        }
        prev = m;
        if info.w > 0u {
            // world * model, then times each palette record's inverse bind.
            let a = Affine(row_mul(w0, m), row_mul(w1, m), row_mul(w2, m));
            for (var r = 0u; r < info.w; r++) {
                let rec = nodes + (info.z + r) * 5u;
                let e = skel(rec).x;
                let b0 = skel_f(rec + 1u);
                let b1 = skel_f(rec + 2u);
                let b2 = skel_f(rec + 3u);
                let b3 = skel_f(rec + 4u);
                let o = (k * pal + e) * 3u;
                palette[o] = row_mul4(a.r0, b0, b1, b2, b3);
                palette[o + 1u] = row_mul4(a.r1, b0, b1, b2, b3);
                palette[o + 2u] = row_mul4(a.r2, b0, b1, b2, b3);
            }
        }
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_fk(gid, nwg, true, false);
}

@compute @workgroup_size(64)
fn main_no_ik(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_fk(gid, nwg, false, false);
}

@compute @workgroup_size(64)
fn main_models(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_fk(gid, nwg, true, true);
}
