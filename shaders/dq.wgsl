// Pass 2b, dq (skin stage, DQS crowds only): one invocation per visible skeletal instance. Turns each
// palette matrix (three rows of a 3x4 affine matrix, written by fk) into a unit dual
// quaternion plus its uniform scale, for skin.wgsl's `main_dqs`. A matrix that is not a
// rotation times a uniform scale (non-uniform scale, shear, mirror) is flagged, and the
// vertices it influences are skinned with LBS. Oracle: anim::dqs::from_matrix.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> palette: array<vec4<f32>>;
// Output, per (visible slot * palette_count + entry): real (xyzw), dual (xyzw),
// (scale, 1 if rigid with uniform scale else 0, 0, 0).
@group(0) @binding(2) var<storage, read_write> palette_dq: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counters: array<u32, 16>;
// Visible slots whose skeleton runs (pass cull_lod), C_SKELETAL of them.
@group(0) @binding(4) var<storage, read> fk_list: array<u32>;

// Relative tolerance of the uniform-scale test (anim::dqs::UNIFORM_SCALE_TOLERANCE).
const TOL: f32 = 1e-3;

// Shepperd's method, the same branches as anim::dqs::quat_from_rotation. Columns c0, c1, c2.
fn quat_from_rotation(c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>) -> vec4<f32> {
    let m00 = c0.x;
    let m11 = c1.y;
    let m22 = c2.z;
    let tr = m00 + m11 + m22;
    var q: vec4<f32>;
    if tr > 0.0 {
        let s = sqrt(tr + 1.0) * 2.0;
        q = vec4<f32>((c1.z - c2.y) / s, (c2.x - c0.z) / s, (c0.y - c1.x) / s, 0.25 * s);
    } else if m00 > m11 && m00 > m22 {
        let s = sqrt(1.0 + m00 - m11 - m22) * 2.0;
        q = vec4<f32>(0.25 * s, (c1.x + c0.y) / s, (c2.x + c0.z) / s, (c1.z - c2.y) / s);
    } else if m11 > m22 {
        let s = sqrt(1.0 + m11 - m00 - m22) * 2.0;
        q = vec4<f32>((c1.x + c0.y) / s, 0.25 * s, (c2.y + c1.z) / s, (c2.x - c0.z) / s);
    } else {
        let s = sqrt(1.0 + m22 - m00 - m11) * 2.0;
        q = vec4<f32>((c2.x + c0.z) / s, (c2.y + c1.z) / s, 0.25 * s, (c0.y - c1.x) / s);
    }
    return normalize(q);
}

// Hamilton product a * b, quaternions as (x, y, z, w).
fn qmul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz),
        a.w * b.w - dot(a.xyz, b.xyz),
    );
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_SKELETAL] {
        return;
    }
    let k = fk_list[idx];
    for (var e = 0u; e < frame.palette_count; e++) {
        let o = (k * frame.palette_count + e) * 3u;
        let r0 = palette[o];
        let r1 = palette[o + 1u];
        let r2 = palette[o + 2u];
        let c0 = vec3<f32>(r0.x, r1.x, r2.x);
        let c1 = vec3<f32>(r0.y, r1.y, r2.y);
        let c2 = vec3<f32>(r0.z, r1.z, r2.z);
        let t = vec3<f32>(r0.w, r1.w, r2.w);
        let l0 = length(c0);
        let l1 = length(c1);
        let l2 = length(c2);
        let s = (l0 + l1 + l2) / 3.0;
        let s2 = s * s;
        let lengths_ok = s > 0.0 && abs(l0 - s) <= TOL * s && abs(l1 - s) <= TOL * s && abs(l2 - s) <= TOL * s;
        let ortho = abs(dot(c0, c1)) <= TOL * s2 && abs(dot(c0, c2)) <= TOL * s2 && abs(dot(c1, c2)) <= TOL * s2;
        let det = dot(c0, cross(c1, c2));
        if lengths_ok && ortho && det > 0.0 {
            let inv = 1.0 / s;
            let real = quat_from_rotation(c0 * inv, c1 * inv, c2 * inv);
            let dual = qmul(vec4<f32>(t, 0.0), real) * 0.5;
            palette_dq[o] = real;
            palette_dq[o + 1u] = dual;
            palette_dq[o + 2u] = vec4<f32>(s, 1.0, 0.0, 0.0);
        } else {
            palette_dq[o] = vec4<f32>(0.0, 0.0, 0.0, 1.0);
            palette_dq[o + 1u] = vec4<f32>(0.0);
            palette_dq[o + 2u] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
        }
    }
}
