// tools/lvp_loads.rs: what one invocation's per-lane memory traffic costs on lavapipe, by the
// kind of resource it goes through. Invocation i reads K vec4 of its own row and writes K
// (or one) vec4: through storage buffers, sampled images (textureLoad) and storage images.

struct Params {
    k: u32,
    n: u32,
}

@group(0) @binding(0) var<storage, read> params: Params;
@group(0) @binding(1) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> dst: array<vec4<f32>>;
@group(0) @binding(3) var src_tex: texture_2d<f32>;
@group(0) @binding(4) var dst_img: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var src_img: texture_storage_2d<rgba32float, read>;

fn lane(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * 65535u * 64u;
}

@compute @workgroup_size(64)
fn ssbo_to_ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        let v = src[i * kk + k];
        acc = acc * 0.5 + v;
        dst[i * kk + k] = acc;
    }
}

@compute @workgroup_size(64)
fn tex_to_ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        let v = textureLoad(src_tex, vec2<u32>(k, i), 0);
        acc = acc * 0.5 + v;
        dst[i * kk + k] = acc;
    }
}

@compute @workgroup_size(64)
fn ssbo_to_img(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        let v = src[i * kk + k];
        acc = acc * 0.5 + v;
        textureStore(dst_img, vec2<u32>(k, i), acc);
    }
}

@compute @workgroup_size(64)
fn tex_to_img(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        let v = textureLoad(src_tex, vec2<u32>(k, i), 0);
        acc = acc * 0.5 + v;
        textureStore(dst_img, vec2<u32>(k, i), acc);
    }
}

@compute @workgroup_size(64)
fn ssbo_read(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + src[i * kk + k];
    }
    dst[i] = acc;
}

@compute @workgroup_size(64)
fn tex_read(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + textureLoad(src_tex, vec2<u32>(k, i), 0);
    }
    dst[i] = acc;
}

@compute @workgroup_size(64)
fn img_read(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + textureLoad(src_img, vec2<u32>(k, i));
    }
    dst[i] = acc;
}

// The same reads as ssbo_read, but as scalars: does the cost follow values or loads?
@compute @workgroup_size(64)
fn ssbo_read_x(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = 0.0;
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + src[i * kk + k].x;
    }
    dst[i] = vec4<f32>(acc);
}

// Stores alone: K vec4, then K scalars.
@compute @workgroup_size(64)
fn ssbo_write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(f32(i));
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + 0.25;
        dst[i * kk + k] = acc;
    }
}

@compute @workgroup_size(64)
fn ssbo_write_x(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(f32(i));
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + 0.25;
        dst[i * kk + k].x = acc.x;
    }
}

@compute @workgroup_size(64)
fn img_write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(f32(i));
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + 0.25;
        textureStore(dst_img, vec2<u32>(k, i), acc);
    }
}

// Reads whose address is the same in every lane (a loop counter), inside the loop.
@compute @workgroup_size(64)
fn ssbo_uniform(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + src[k];
    }
    dst[i] = acc;
}

@group(0) @binding(6) var<uniform> ubo: array<vec4<f32>, 64>;

@compute @workgroup_size(64)
fn ubo_uniform(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + ubo[k % 64u];
    }
    dst[i] = acc;
}

@compute @workgroup_size(64)
fn ubo_lane(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + ubo[(i + k) % 64u];
    }
    dst[i] = acc;
}

// The loop alone: what every entry above pays per iteration besides its memory access.
@compute @workgroup_size(64)
fn loop_only(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = lane(gid);
    let kk = params.k;
    if i >= params.n {
        return;
    }
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < kk; k++) {
        acc = acc * 0.5 + vec4<f32>(f32(k));
    }
    dst[i] = acc;
}
