// Pass 4, draw: vertex pulling from the skinned-vertex buffer, base-colour texture (sRGB),
// normal-mapped per-pixel lighting (directional light + hemisphere ambient + Blinn-Phong
// specular), into an sRGB offscreen colour target with a depth buffer.

struct Material {
    base_color: vec4<f32>,
    normal_scale: f32,
    has_normal_map: u32,
    // 0: not a prop; b + 1: the attached prop with bit b.
    prop_bit: u32,
    // 1: the base texture's alpha holds region codes (crowd::variety).
    regions: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> skinned: array<SkinnedVertex>;
// Static per-vertex data: uv in xy, tangent handedness (+1/-1) in z.
@group(0) @binding(2) var<storage, read> attrs: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> instances: array<Instance>;
@group(0) @binding(4) var<storage, read> visible: array<Visible>;
@group(0) @binding(5) var<storage, read> lod_lists: array<u32>;
// The same frame constants and material again, as storage buffers, for the values branches
// test. lavapipe (Mesa 22.3) treats a uniform-buffer value that a branch tests as an
// "inlinable uniform": every time such a buffer is bound it clones the shader, folds the
// value in and compiles a new variant that it never frees, ~0.27 MB per bind and draw (~1.1
// MB a frame here; README, lavapipe notes; tools/lvp_inline_leak.rs). Storage-buffer loads
// are never inlined, so branching on these costs one load and leaks nothing.
@group(0) @binding(6) var<storage, read> frame_flags: Frame;

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var base_tex: texture_2d<f32>;
@group(1) @binding(2) var normal_tex: texture_2d<f32>;
@group(1) @binding(3) var samp: sampler;
@group(1) @binding(4) var<storage, read> material_flags: Material;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) @interpolate(flat) inst: u32,
    // Per-vertex (Gouraud) mode only: the light terms computed at the vertex.
    @location(5) vdiffuse: vec3<f32>,
    @location(6) vspec: vec3<f32>,
}

const SPECULAR: f32 = 0.25;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VsOut {
    return pull(vi, ii);
}

// One vertex of the skinned-vertex pool, transformed (vs_main and vs_noraster).
fn pull(vi: u32, ii: u32) -> VsOut {
    // instance_index = firstInstance (lod * max_instances) + place in the LOD's list;
    // vertex_index = index + the primitive's base within the LOD (vertexOffset).
    let vis = visible[lod_lists[ii]];
    let s = skinned[vis.skinned_base + vi];
    let a = attrs[frame.lod_vertex_offset[vis.lod] + vi];
    let p = vec3<f32>(s.px, s.py, s.pz);
    var o: VsOut;
    o.clip = frame.view_proj * vec4<f32>(p, 1.0);
    // A prop this instance does not carry: every vertex of its triangles goes to one point
    // behind the far plane, so they are clipped before rasterisation.
    let pb = material_flags.prop_bit;
    if pb != 0u && (instances[vis.instance].props & (1u << (pb - 1u))) == 0u {
        o.clip = vec4<f32>(0.0, 0.0, 2.0, 1.0);
    }
    o.world = p;
    o.normal = oct_decode(s.normal);
    o.tangent = vec4<f32>(oct_decode(s.tangent), a.z);
    o.uv = a.xy;
    o.inst = vis.instance;
    if frame_flags.shading == 2u {
        let t = light_terms(o.normal, p, SPECULAR);
        o.vdiffuse = t.diffuse;
        o.vspec = t.spec;
    }
    return o;
}

// Draw-cost probes (passes::draw::DrawProbe, `horde bench --draw-probe`): the same vertex
// pulling with every vertex sent behind the far plane (so no triangle is rasterised), and a
// constant-colour fragment shader.
@vertex
fn vs_noraster(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VsOut {
    var o = pull(vi, ii);
    // Depends on the pulled position, so the loads stay; always behind the far plane.
    o.clip = vec4<f32>(o.clip.x * 1e-9, 0.0, 2.0 + abs(o.clip.w) * 1e-9, 1.0);
    return o;
}

@fragment
fn fs_flat(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.5, 0.5, 0.5, 1.0);
}

// Tangent-space normal map to world space (glTF: bitangent = cross(normal, tangent) * w).
fn mapped_normal(n: vec3<f32>, t: vec4<f32>, uv: vec2<f32>) -> vec3<f32> {
    var tn = textureSample(normal_tex, samp, uv).xyz * 2.0 - 1.0;
    tn = vec3<f32>(tn.xy * material.normal_scale, tn.z);
    let tt = normalize(t.xyz - n * dot(n, t.xyz));
    let b = cross(n, tt) * t.w;
    return normalize(tt * tn.x + b * tn.y + n * tn.z);
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    var albedo = textureSample(base_tex, samp, in.uv) * material.base_color * instances[in.inst].tint;
    if material_flags.regions != 0u {
        // The region at the nearest texel (unfiltered: a seam never blends two codes into a
        // third), recoloured by this instance's ratio for it.
        let dims = vec2<i32>(textureDimensions(base_tex, 0));
        let tc = clamp(vec2<i32>(in.uv * vec2<f32>(dims)), vec2<i32>(0), dims - vec2<i32>(1));
        let code = i32(round(textureLoad(base_tex, tc, 0).a * 4.0)) - 1;
        if code >= 0 && code < 4 {
            let q = instances[in.inst].regions[code];
            let rg = unpack2x16float(q.x);
            albedo = vec4<f32>(albedo.rgb * vec3<f32>(rg, unpack2x16float(q.y).x), albedo.a);
        }
    }
    if frame_flags.shading == 2u {
        return vec4<f32>(albedo.rgb * in.vdiffuse + in.vspec, 1.0);
    }
    var n = normalize(in.normal);
    if material_flags.has_normal_map != 0u && frame_flags.shading == 0u {
        n = mapped_normal(n, in.tangent, in.uv);
    }
    let rgb = shade(albedo.rgb, n, in.world, SPECULAR);
    return vec4<f32>(rgb, 1.0);
}
