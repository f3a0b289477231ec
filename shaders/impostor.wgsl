// Pass 4b, impostors: one camera-facing quad per far instance (the cull pass's impostor
// list), drawn in the same render pass as the meshes. Each quad shows the character's baked
// atlas (bake/impostor.rs; conventions in anim/impostor.rs): the nearest pitch row, the two
// yaw views around the camera's direction blended, the phase frame of the instance's
// dominant clip. Texels hold albedo + coverage and a model-space normal, so the quad is lit
// like the meshes.
//
// Two draws (passes/impostor.rs): fs_depth writes the quad's depth where the blended
// coverage is at least 1/2 (and discards elsewhere), then fs_main shades with depth test
// EQUAL and no depth write, so only the pixel each impostor finally owns is shaded, with
// lavapipe's early depth test (no discard, no depth output). Impostors overlap heavily in a
// far crowd: shading every covered fragment, with its own depth, was 2.5x slower (README).
// The depth is the quad's, a plane through the bounds' centre facing the camera.
// Oracle: anim::impostor::{view_blend, phase_frame, oct8_decode, depth_decode}.

// The atlas's layout and extent (host: passes::impostor::ImpostorParamsGpu).
struct ImpostorParams {
    // Model-space centre of every cell's square (xyz) and its half-size (w).
    centre: vec4<f32>,
    yaws: u32,
    pitch_count: u32,
    phases: u32,
    cell: u32,
    // Atlas width and height in texels.
    size: vec2<f32>,
    // The rest pose's entry (the last).
    rest_entry: u32,
    _pad: u32,
    // Pitch of each row in degrees, 4 per vec4 (up to 8 rows).
    pitches: array<vec4<f32>, 2>,
}

// Per model clip: its atlas entry (rest_entry when not baked) and duration.
struct ImpostorClip {
    entry: u32,
    duration: f32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
@group(0) @binding(2) var<storage, read> impostor_list: array<u32>;
// The frame constants again as a storage buffer, for the values branches test (lavapipe
// clones and recompiles a shader for every bind of a uniform a branch tests, and never frees
// the clones: see draw.wgsl).
@group(0) @binding(3) var<storage, read> frame_flags: Frame;

@group(1) @binding(0) var<storage, read> params: ImpostorParams;
@group(1) @binding(1) var<storage, read> clips: array<ImpostorClip>;
@group(1) @binding(2) var albedo_tex: texture_2d<f32>;
@group(1) @binding(3) var normal_tex: texture_2d<f32>;
@group(1) @binding(4) var samp: sampler;
// Per view (pitch row * yaws + yaw): the part of its cells any texel covers, x0, y0, x1, y1 in
// 0..1 (y down); the quad spans the union of its two views' (passes::impostor::covered_rects).
@group(1) @binding(5) var<storage, read> rects: array<vec4<f32>>;

const TAU: f32 = 6.283185307;
const SPECULAR: f32 = 0.25;

struct VsOut {
    // Invariant: the depth pass and the shading pass must produce the same depth.
    @builtin(position) @invariant clip: vec4<f32>,
    // Position on the quad in the cell, 0..1 (x right, y down).
    @location(0) local: vec2<f32>,
    @location(1) world: vec3<f32>,
    // Texel origins of the two views' cells (xy: view a, zw: view b).
    @location(2) @interpolate(flat) origins: vec4<f32>,
    // x: weight of view b; y: the sphere's world radius; z: the instance.
    @location(3) @interpolate(flat) misc: vec4<f32>,
    // World direction towards the camera (depth offsets run along it).
    @location(4) @interpolate(flat) to_cam: vec3<f32>,
    // Columns of the model-to-world rotation (unit), for the baked normals.
    @location(5) @interpolate(flat) m0: vec3<f32>,
    @location(6) @interpolate(flat) m1: vec3<f32>,
    @location(7) @interpolate(flat) m2: vec3<f32>,
}

fn pitch_of(p: u32) -> f32 {
    return params.pitches[p / 4u][p % 4u];
}

// Mirrors anim::impostor::view_blend: (pitch row, yaw a, yaw b, weight of b).
fn view_blend(d: vec3<f32>) -> vec4<f32> {
    let pitch_deg = degrees(asin(clamp(d.y, -1.0, 1.0)));
    var row = 0u;
    for (var p = 1u; p < params.pitch_count; p++) {
        if abs(pitch_of(p) - pitch_deg) < abs(pitch_of(row) - pitch_deg) {
            row = p;
        }
    }
    var th = atan2(d.x, d.z);
    if th < 0.0 {
        th += TAU;
    }
    let f = th / TAU * f32(params.yaws);
    let a = min(u32(floor(f)), params.yaws - 1u);
    let w = clamp(f - f32(a), 0.0, 1.0);
    return vec4<f32>(f32(row), f32(a), f32((a + 1u) % params.yaws), w);
}

// Mirrors anim::impostor::phase_frame.
fn phase_frame(duration: f32, t: f32) -> u32 {
    if duration <= 0.0 {
        return 0u;
    }
    let u = fract(t / duration);
    return u32(round(u * f32(params.phases))) % params.phases;
}

// Mirrors anim::impostor::view_basis: (right, up) of the image plane of direction d.
fn view_basis_up(d: vec3<f32>) -> vec3<f32> {
    var u = vec3<f32>(0.0, 1.0, 0.0) - d * d.y;
    if dot(u, u) < 1e-12 {
        u = vec3<f32>(0.0, 0.0, -sign(d.y));
    }
    return normalize(u);
}

fn oct8_decode(e8: vec2<f32>) -> vec3<f32> {
    let e = e8 * 2.0 - 1.0;
    var n = vec3<f32>(e.x, e.y, 1.0 - abs(e.x) - abs(e.y));
    let t = max(-n.z, 0.0);
    n.x = n.x + select(t, -t, n.x >= 0.0);
    n.y = n.y + select(t, -t, n.y >= 0.0);
    return normalize(n);
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VsOut {
    let i = impostor_list[ii];
    let m = instances[i].world;
    let sx = length(m[0].xyz);
    let sy = length(m[1].xyz);
    let sz = length(m[2].xyz);
    let s = max(max(sx, sy), sz);
    let c = (m * vec4<f32>(params.centre.xyz, 1.0)).xyz;
    let radius = params.centre.w * s;
    let to_cam = normalize(frame_flags.camera_pos.xyz - c);
    let rot = mat3x3<f32>(m[0].xyz / sx, m[1].xyz / sy, m[2].xyz / sz);
    // The camera's direction in model space picks the views.
    let dm = transpose(rot) * to_cam;
    let vb = view_blend(dm);
    // The dominant normal layer's clip and phase (the rest pose without layers).
    var clip = 0xffffffffu;
    var t = 0.0;
    var best = 0.0;
    for (var l = 0u; l < instances[i].normal_layers; l++) {
        let layer = instances[i].layers[l];
        if layer.weight > best && layer.clip < frame_flags.clip_count {
            best = layer.weight;
            clip = layer.clip;
            t = layer.time;
        }
    }
    var entry = params.rest_entry;
    var frame_k = 0u;
    if clip != 0xffffffffu {
        entry = clips[clip].entry;
        if entry != params.rest_entry {
            frame_k = phase_frame(clips[clip].duration, t);
        }
    }
    let row = (entry * params.phases + frame_k) * params.pitch_count + u32(vb.x);
    let cell = f32(params.cell);
    // The quad faces the camera: the image plane of the camera's direction, in world space.
    let up = rot * view_basis_up(dm);
    let right = cross(up, to_cam);
    // Two triangles, counter-clockwise seen from the camera: corners (x, y) in {-1, 1}^2.
    let corner = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner01 = corner[vi % 6u] * 0.5 + 0.5;
    let ra = rects[u32(vb.x) * params.yaws + u32(vb.y)];
    let rb = rects[u32(vb.x) * params.yaws + u32(vb.z)];
    let rect = vec4<f32>(min(ra.xy, rb.xy), max(ra.zw, rb.zw));
    let local = vec2<f32>(mix(rect.x, rect.z, corner01.x), mix(rect.w, rect.y, corner01.y));
    let k = vec2<f32>(local.x * 2.0 - 1.0, 1.0 - local.y * 2.0);
    let p = c + (right * k.x + up * k.y) * radius;
    var o: VsOut;
    o.clip = frame.view_proj * vec4<f32>(p, 1.0);
    o.local = local;
    o.world = p;
    o.origins = vec4<f32>(vb.y * cell, f32(row) * cell, vb.z * cell, f32(row) * cell);
    o.misc = vec4<f32>(vb.w, radius, f32(i), 0.0);
    o.to_cam = to_cam;
    o.m0 = rot[0];
    o.m1 = rot[1];
    o.m2 = rot[2];
    return o;
}

// The texel coordinates of this fragment in the two views' cells, half a texel inside the
// cell so filtering never reads a neighbour.
fn cell_uvs(in: VsOut) -> vec4<f32> {
    let cell = f32(params.cell);
    let l = clamp(in.local * cell, vec2<f32>(0.5), vec2<f32>(cell - 0.5));
    return vec4<f32>((in.origins.xy + l) / params.size, (in.origins.zw + l) / params.size);
}

// Depth pass: the quad's depth where the blended coverage is at least 1/2.
@fragment
fn fs_depth(in: VsOut) {
    let uv = cell_uvs(in);
    let coverage = mix(textureSampleLevel(albedo_tex, samp, uv.xy, 0.0).a, textureSampleLevel(albedo_tex, samp, uv.zw, 0.0).a, in.misc.x);
    if coverage < 0.5 {
        discard;
    }
}

// Shading pass (depth EQUAL): only the fragments the depth pass kept and nothing nearer hid.
@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let uv = cell_uvs(in);
    let w = in.misc.x;
    let a0 = textureSampleLevel(albedo_tex, samp, uv.xy, 0.0);
    let a1 = textureSampleLevel(albedo_tex, samp, uv.zw, 0.0);
    let n0 = textureSampleLevel(normal_tex, samp, uv.xy, 0.0);
    let n1 = textureSampleLevel(normal_tex, samp, uv.zw, 0.0);
    let i = u32(in.misc.z);
    var albedo = mix(a0.rgb, a1.rgb, w) * instances[i].tint.rgb;
    // The variety region at the nearest texel of the nearer view (unfiltered, as draw.wgsl).
    let cell = f32(params.cell);
    let l = clamp(in.local * cell, vec2<f32>(0.5), vec2<f32>(cell - 0.5));
    let near = select(in.origins.xy, in.origins.zw, w >= 0.5);
    let code = i32(round(textureLoad(normal_tex, vec2<i32>(near + l), 0).a * 4.0)) - 1;
    if code >= 0 && code < 4 {
        let q = instances[i].regions[code];
        albedo = albedo * vec3<f32>(unpack2x16float(q.x), unpack2x16float(q.y).x);
    }
    let nm = normalize(mix(oct8_decode(n0.xy), oct8_decode(n1.xy), w));
    let n = normalize(mat3x3<f32>(in.m0, in.m1, in.m2) * nm);
    // Lit at the surface the texel shows (nearer the camera than the quad by its baked depth).
    let p = in.world + in.to_cam * ((mix(n0.z, n1.z, w) * 2.0 - 1.0) * in.misc.y);
    return vec4<f32>(shade(albedo, n, p, SPECULAR), 1.0);
}
