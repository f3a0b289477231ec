// Pass 0, cull_lod: one invocation per candidate instance (the placed instances that the CPU's
// conservative pre-test, passes::cull::precull, did not leave out). Frustum test of the instance's
// conservative animated bounding sphere, LOD by projected radius with hysteresis, a range of
// the skinned-vertex pool (coarser LOD when the pool is short), and compaction into the
// visible list and the per-LOD lists. Then `finalize` (one workgroup) turns the counters
// into indirect dispatch and draw arguments. The CPU reads nothing per instance.
// Oracle: passes::cull::cull_lod_cpu (the same rule on the CPU).

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
// Per instance: the LOD chosen last frame (hysteresis state), 0xffffffff for none.
@group(0) @binding(2) var<storage, read_write> lod_state: array<u32>;
@group(0) @binding(3) var<storage, read_write> counters: array<atomic<u32>, 16>;
@group(0) @binding(4) var<storage, read_write> visible: array<Visible>;
// Region l (offset l * max_instances) lists indices into `visible` of LOD l's instances.
@group(0) @binding(5) var<storage, read_write> lod_lists: array<u32>;
// Dispatch args: sample (0..3), fk and dq (3..6), skin or explicit per LOD (6 + 3 l); then draw commands
// (5 words each, lod-major) from word 18.
@group(0) @binding(6) var<storage, read_write> indirect: array<u32>;
// Instances whose clips are sampled this frame (animation LOD), compacted.
@group(0) @binding(7) var<storage, read_write> update_list: array<u32>;
// Visible slots whose skeleton runs this frame (fk and dq read them): not explicit.
@group(0) @binding(8) var<storage, read_write> fk_list: array<u32>;
// Characters with baked vertex animation: its entry table, and per visible slot what an
// explicit instance plays (unused, and bound to a placeholder, for other characters).
@group(0) @binding(9) var<storage, read> va_clips: array<VaClip>;
@group(0) @binding(10) var<storage, read_write> headers: array<ExplicitHeader>;
// Instances drawn as impostors this frame (placed-instance indices), compacted; the impostor
// draw (shaders/impostor.wgsl) reads them by instance_index.
@group(0) @binding(11) var<storage, read_write> impostor_list: array<u32>;
// The instances to test (host: passes::cull::precull): the count, then placed-instance indices.
// The others are outside the frustum by a margin, and were already culled last frame.
@group(0) @binding(12) var<storage, read> candidates: array<u32>;

// An impostor: no pool range, no sample, fk or skin; the draw pass reads the instance itself.
fn as_impostor(i: u32) {
    lod_state[i] = IMPOSTOR;
    impostor_list[atomicAdd(&counters[C_IMPOSTOR], 1u)] = i;
}

// Entry c at time t at LOD lod: word offsets of the two samples around t, and the fraction
// (anim::explicit::VertexAnim::frame_at).
fn locate(c: VaClip, lod: u32, t: f32) -> vec4<u32> {
    let n = max(c.frames, 1u);
    var u = 0.0;
    if c.bmin.w > 0.0 {
        u = clamp(t / c.bmin.w, 0.0, 1.0) * f32(n);
    }
    let k = min(u32(floor(u)), n - 1u);
    let stride = frame.lod_vertex_count[lod] * c.words;
    return vec4<u32>(c.lod_offset[lod] + k * stride, c.lod_offset[lod] + (k + 1u) * stride, bitcast<u32>(u - f32(k)), 0u);
}

// The two heaviest unmasked normal layers with baked clips, weights normalised, else the rest pose
// (anim::explicit::explicit_layers), and their samples at `lod`.
fn explicit_header(i: u32, lod: u32) -> ExplicitHeader {
    var ca = frame.clip_count;
    var ta = 0.0;
    var wa = 0.0;
    var cb = frame.clip_count;
    var tb = 0.0;
    var wb = 0.0;
    for (var l = 0u; l < instances[i].normal_layers; l++) {
        let layer = instances[i].layers[l];
        if layer.weight > 0.0 && layer.flags == 0xffffffffu && layer.clip < frame.clip_count && va_clips[layer.clip].baked != 0u {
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
    let a = va_clips[ca];
    let b = va_clips[cb];
    let la = locate(a, lod, ta);
    let lb = locate(b, lod, tb);
    var h: ExplicitHeader;
    h.oa = vec4<u32>(la.x, la.y, 0u, 0u);
    h.fa = vec4<f32>(bitcast<f32>(la.z), wa, 0.0, 0.0);
    h.ob = vec4<u32>(lb.x, lb.y, 0u, 0u);
    h.fb = vec4<f32>(bitcast<f32>(lb.z), wb, 0.0, 0.0);
    h.bmin_a = a.bmin;
    h.step_a = a.step;
    h.bmin_b = b.bmin;
    h.step_b = b.step;
    return h;
}

const INDIRECT_DRAWS: u32 = 18u;

// The boundary below which an instance leaves level l for level l + 1: the three LOD
// thresholds, then the impostor size.
fn boundary(l: u32) -> f32 {
    if l >= 3u {
        return frame.impostor_px;
    }
    return frame.lod_px[l];
}

// Mirrors passes::cull::select_lod: LOD0..3 by threshold, the impostor level (4) at or below
// frame.impostor_px when that is > 0; a change needs the size to pass the boundary next to
// last frame's level by the hysteresis fraction.
fn select_lod(px: f32, prev: u32) -> u32 {
    let t = frame.lod_px;
    let top = select(3u, IMPOSTOR, frame.impostor_px > 0.0);
    var raw = 3u;
    if frame.impostor_px > 0.0 && px <= frame.impostor_px { raw = IMPOSTOR; }
    if px > t.z { raw = 2u; }
    if px > t.y { raw = 1u; }
    if px > t.x { raw = 0u; }
    if prev > top || raw == prev {
        return raw;
    }
    let h = t.w;
    // Moving to a coarser level: the size must fall below the boundary by the hysteresis.
    if raw > prev {
        if px > boundary(prev) * (1.0 - h) { return prev; }
        return raw;
    }
    // Moving to a finer level: the size must rise above the boundary by the hysteresis.
    if px < boundary(prev - 1u) * (1.0 + h) { return prev; }
    return raw;
}

fn max_scale(m: mat4x4<f32>) -> f32 {
    return sqrt(max(max(dot(m[0].xyz, m[0].xyz), dot(m[1].xyz, m[1].xyz)), dot(m[2].xyz, m[2].xyz)));
}

// `with_explicit` is a constant of each entry point: characters without baked vertex animation
// run `main_skeletal`, which carries no explicit header code (lavapipe runs it under a mask
// for every lane otherwise, culled ones included; at 100,000 instances that was most of the
// pass).
fn run_cull(gid: vec3<u32>, nwg: vec3<u32>, with_explicit: bool) {
    let t = linear_index(gid, nwg);
    if t >= candidates[0] {
        return;
    }
    let i = candidates[t + 1u];
    let world = instances[i].world;
    let c = (world * vec4<f32>(frame.bounds.xyz, 1.0)).xyz;
    let r = frame.bounds.w * max_scale(world);
    if (frame.cull_flags & 1u) != 0u {
        for (var p = 0u; p < 6u; p++) {
            if dot(frame.planes[p].xyz, c) + frame.planes[p].w < -r {
                // Not counted here: atomics run one lane at a time on lavapipe, and most of a
                // large crowd is culled. finalize derives the count from the others.
                lod_state[i] = 0xffffffffu;
                return;
            }
        }
    }
    var lod = 0u;
    if (frame.cull_flags & 2u) != 0u {
        let d = max(length(c - frame.camera_pos.xyz), 1e-3);
        let rl = select(r, frame.lod_radius * max_scale(world), frame.lod_radius > 0.0);
        lod = select_lod(rl * frame.proj_scale / d, lod_state[i]);
    }
    if lod == IMPOSTOR {
        as_impostor(i);
        return;
    }
    // Take a pool range, falling back to coarser LODs when the pool is short. A range is
    // taken only if it fits, by compare-and-swap: an add that is undone when it overshoots
    // (as before) lets two instances get overlapping ranges when several overshoot at once.
    var base = 0xffffffffu;
    let wanted = lod;
    var cur = atomicLoad(&counters[C_POOL]);
    loop {
        let n = frame.lod_vertex_count[lod];
        if cur + n <= frame.pool_capacity {
            let r = atomicCompareExchangeWeak(&counters[C_POOL], cur, cur + n);
            if r.exchanged {
                base = cur;
                break;
            }
            cur = r.old_value;
            continue;
        }
        if lod == 3u {
            break;
        }
        lod += 1u;
    }
    if base == 0xffffffffu && frame.impostor_px > 0.0 {
        // No room even at LOD3: an impostor needs none.
        atomicAdd(&counters[C_DEMOTED], 1u);
        as_impostor(i);
        return;
    }
    if base == 0xffffffffu {
        atomicAdd(&counters[C_DROPPED], 1u);
        lod_state[i] = 0xffffffffu;
        return;
    }
    if lod != wanted {
        atomicAdd(&counters[C_DEMOTED], 1u);
    }
    // Animation LOD: resample when the instance was not visible last frame or was explicit
    // (its stored pose is stale or absent), else every anim_every[lod] frames, staggered by
    // instance. Explicit instances (baked vertex animation) skip sample, fk and skin.
    let prev = lod_state[i];
    let every = max(frame.anim_every[lod], 1u);
    let baked = with_explicit && lod >= frame.explicit_from;
    let stale = prev > 3u || (with_explicit && prev >= frame.explicit_from);
    if !baked && (stale || every == 1u || (frame.frame_index + frame.instance_base + i) % every == 0u) {
        update_list[atomicAdd(&counters[C_UPDATE], 1u)] = i;
    }
    lod_state[i] = lod;
    let k = atomicAdd(&counters[C_VISIBLE], 1u);
    visible[k] = Visible(i, lod, base, 0u);
    if baked {
        headers[k] = explicit_header(i, lod);
    } else {
        fk_list[atomicAdd(&counters[C_SKELETAL], 1u)] = k;
    }
    let j = atomicAdd(&counters[lod], 1u);
    lod_lists[lod * frame.max_instances + j] = k;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_cull(gid, nwg, true);
}

@compute @workgroup_size(64)
fn main_skeletal(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    run_cull(gid, nwg, false);
}

// Grid for `invocations` 64-wide workgroups within the 65,535-per-dimension limit, as
// gpu::grid_for: x = min(groups, 65535), y = ceil(groups / x).
fn write_grid(at: u32, invocations: u32) {
    let groups = max((invocations + WG - 1u) / WG, 1u);
    let x = min(groups, 65535u);
    indirect[at] = x;
    indirect[at + 1u] = (groups + x - 1u) / x;
    indirect[at + 2u] = 1u;
    if invocations == 0u {
        indirect[at] = 0u;
    }
}

@compute @workgroup_size(64)
fn finalize(@builtin(local_invocation_index) t: u32) {
    let visible_count = atomicLoad(&counters[C_VISIBLE]);
    if t == 0u {
        // Every placed instance is visible, an impostor, dropped or culled.
        let placed = atomicLoad(&counters[C_VISIBLE]) + atomicLoad(&counters[C_IMPOSTOR]) + atomicLoad(&counters[C_DROPPED]);
        atomicStore(&counters[C_CULLED], frame.instance_count - placed);
        write_grid(0u, atomicLoad(&counters[C_UPDATE]) * frame.node_count);
        write_grid(3u, atomicLoad(&counters[C_SKELETAL]));
    }
    if t < 4u {
        // Skin: x over the LOD's vertices, y over its instances (up to 65,535 per z slice).
        let n = atomicLoad(&counters[t]);
        let at = 6u + 3u * t;
        indirect[at] = (frame.lod_vertex_count[t] + WG - 1u) / WG;
        indirect[at + 1u] = min(n, 65535u);
        indirect[at + 2u] = (n + 65534u) / 65535u;
        if n == 0u {
            indirect[at] = 0u;
        }
    }
    // The impostor draw (non-indexed, 6 vertices an instance) after the mesh draws.
    if t == 0u {
        indirect[INDIRECT_DRAWS + 20u * frame.prim_count + 1u] = atomicLoad(&counters[C_IMPOSTOR]);
    }
    // Draw commands: instance_count (word 1) of command (lod, prim) = that LOD's count.
    for (var c = t; c < 4u * frame.prim_count; c += 64u) {
        indirect[INDIRECT_DRAWS + 5u * c + 1u] = atomicLoad(&counters[c / frame.prim_count]);
    }
}
