// Terrain, drawn in the same render pass as the characters: vertex pulling from a static
// buffer of (position, normal), grass-to-rock colour by slope, 1 m grid lines for scale.

struct TerrainVertex {
    px: f32,
    py: f32,
    pz: f32,
    nx: f32,
    ny: f32,
    nz: f32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vertices: array<TerrainVertex>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> VsOut {
    let v = vertices[vi];
    var o: VsOut;
    o.world = vec3<f32>(v.px, v.py, v.pz);
    o.normal = vec3<f32>(v.nx, v.ny, v.nz);
    o.clip = frame.view_proj * vec4<f32>(o.world, 1.0);
    return o;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let grass = vec3<f32>(0.16, 0.3, 0.09);
    let rock = vec3<f32>(0.33, 0.29, 0.24);
    var albedo = mix(rock, grass, smoothstep(0.75, 0.95, n.y));
    // Grid lines every metre, faded out by screen-space derivative to avoid aliasing.
    let g = abs(fract(in.world.xz + 0.5) - 0.5) / max(fwidth(in.world.xz), vec2<f32>(1e-4));
    let line = 1.0 - min(min(g.x, g.y), 1.0);
    let fade = 1.0 - smoothstep(0.05, 0.3, max(fwidth(in.world.x), fwidth(in.world.z)));
    albedo = albedo * (1.0 - 0.25 * line * fade);
    return vec4<f32>(shade(albedo, n, in.world, 0.03), 1.0);
}
