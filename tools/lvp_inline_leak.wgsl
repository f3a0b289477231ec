// tools/lvp_inline_leak.rs: a compute shader that branches on a value read from binding 0.
// Bound as a uniform buffer, lavapipe (Mesa 22.3) "inlines" that value: each bind + dispatch
// clones the shader, folds the value in and compiles a new variant, which it never frees.
// Bound as a storage buffer (the other entry point), nothing is inlined.

struct Params {
    mode: u32,
    scale: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> data: array<f32>;
@group(0) @binding(2) var<storage, read> params_s: Params;

// The branch not taken holds most of the shader, so folding it away more than halves it:
// lavapipe stops inlining a shader for good when that saves less.
fn work(x0: f32, k: f32) -> f32 {
    var x = x0;
    x = sin(x * k) + cos(x + k);
    x = sqrt(abs(x) + 1.0) * exp(-x * x);
    x = sin(x * k) + cos(x + k);
    x = sqrt(abs(x) + 1.0) * exp(-x * x);
    x = sin(x * k) + cos(x + k);
    x = sqrt(abs(x) + 1.0) * exp(-x * x);
    return x;
}

@compute @workgroup_size(64)
fn with_uniform(@builtin(global_invocation_id) g: vec3<u32>) {
    var x = data[g.x];
    if params.mode == 1u {
        x = work(work(work(work(x, 1.5), 2.5), 3.5), 4.5);
    } else {
        x = x * params.scale;
    }
    data[g.x] = x;
}

@compute @workgroup_size(64)
fn with_storage(@builtin(global_invocation_id) g: vec3<u32>) {
    var x = data[g.x];
    if params_s.mode == 1u {
        x = work(work(work(work(x, 1.5), 2.5), 3.5), 4.5);
    } else {
        x = x * params_s.scale;
    }
    data[g.x] = x;
}
