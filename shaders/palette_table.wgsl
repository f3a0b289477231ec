// Between fk and skin: each skeletal visible slot's palette (3 rows per entry, written by fk
// into a storage buffer) into the palette table the skin pass reads (gpu::table: a storage
// image, which lavapipe reads far faster). One invocation per slot of fk_list, dispatched with
// fk's own indirect grid, so the work follows what is visible, not the chunk's capacity.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> palette: array<vec4<u32>>;
@group(0) @binding(2) var palette_table: texture_storage_2d<rgba32uint, write>;
@group(0) @binding(3) var<storage, read> counters: array<u32, 16>;
@group(0) @binding(4) var<storage, read> fk_list: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let idx = linear_index(gid, nwg);
    if idx >= counters[C_SKELETAL] {
        return;
    }
    let rows = frame.palette_count * 3u;
    let first = fk_list[idx] * rows;
    for (var r = 0u; r < rows; r++) {
        textureStore(palette_table, table_xy(first + r), palette[first + r]);
    }
}
