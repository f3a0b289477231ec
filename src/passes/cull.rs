//! Pass 0, cull_lod (shaders/cull.wgsl): frustum culling, LOD choice with hysteresis, pool
//! allocation and compaction, all on the GPU, then `finalize`, which turns the counters into
//! indirect dispatch and draw arguments. [`cull_lod_cpu`] is the same rule on the CPU, for
//! tests (the GPU lists are compared with it as sets, since atomics order them arbitrarily).

use super::character::{GpuCharacter, LOD_LEVELS};
use super::types::{FrameGpu, InstanceGpu, LodParamsGpu, VisibleGpu, COUNTERS, CULL_FRUSTUM, CULL_LOD, IMPOSTOR_LEVEL};
use super::{spirv, WORKGROUP};
use crate::gpu::pipeline::{compute_pipeline, compute_types, dispatch, write_buffers, Layout, Pipeline};
use crate::gpu::{grid_for, Buffer, Context, Result};
use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Word offset of the draw commands in the indirect buffer (after 6 dispatch triples).
pub const INDIRECT_DRAWS: usize = 18;
/// Byte offsets of the dispatch arguments.
pub const SAMPLE_ARGS: u64 = 0;
pub const FK_ARGS: u64 = 12;
pub fn skin_args(lod: usize) -> u64 {
    24 + 12 * lod as u64
}
/// Word offset of the impostor draw (a `VkDrawIndirectCommand`) for `prims` primitives per
/// LOD: after the mesh draws (as `finalize` in shaders/cull.wgsl writes it).
pub fn impostor_draw_word(prims: usize) -> usize {
    INDIRECT_DRAWS + 5 * LOD_LEVELS * prims
}
/// Dynamic-offset stride of the per-LOD skin parameters (>= minUniformBufferOffsetAlignment).
pub const LOD_PARAMS_STRIDE: u64 = 256;

/// The per-character buffers the cull pass writes and later passes read.
pub struct CullBuffers {
    pub lod_state: Buffer,
    pub counters: Buffer,
    pub visible: Buffer,
    pub lod_lists: Buffer,
    pub indirect: Buffer,
    pub lod_params: Buffer,
    /// Instances whose local pose the sample pass recomputes this frame.
    pub update_list: Buffer,
    /// Visible slots whose skeleton runs (fk, dq): all but the explicit ones.
    pub fk_list: Buffer,
    /// Placed-instance indices of this frame's impostors (`C_IMPOSTOR` of them).
    pub impostor_list: Buffer,
    /// Per visible slot, what an explicit instance plays (`ExplicitHeaderGpu`); a 16-byte
    /// placeholder for characters without vertex animation.
    pub explicit_headers: Buffer,
}

const SRC: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::TRANSFER_DST.as_raw(),
);

impl CullBuffers {
    pub fn new(ctx: &Arc<Context>, ch: &GpuCharacter, name: &str, n: u32, explicit: bool) -> Result<CullBuffers> {
        let n = n.max(1) as u64;
        let gpu =
            |what: &str, bytes: u64| Buffer::new(ctx, &format!("{name}: {what}"), bytes, SRC, MemoryLocation::GpuOnly);
        // Draw commands: the static fields now; instance counts are written by `finalize`.
        let prims = ch.lods[0].draws.len();
        let mut words = vec![0u32; impostor_draw_word(prims) + 4];
        for (l, level) in ch.lods.iter().enumerate() {
            for (p, d) in level.draws.iter().enumerate() {
                let o = INDIRECT_DRAWS + 5 * (l * prims + p);
                words[o..o + 5].copy_from_slice(&[
                    d.index_count,
                    0,
                    d.first_index,
                    d.vertex_offset as u32,
                    l as u32 * n as u32,
                ]);
            }
        }
        // The impostor draw: 6 vertices (two triangles) per instance; the count from finalize.
        words[impostor_draw_word(prims)] = 6;
        let usage = SRC | vk::BufferUsageFlags::INDIRECT_BUFFER;
        let indirect =
            Buffer::with_data(ctx, &format!("{name}: indirect arguments"), bytemuck::cast_slice(&words), usage)?;
        let mut params = vec![0u8; LOD_PARAMS_STRIDE as usize * LOD_LEVELS];
        for l in 0..LOD_LEVELS {
            let p = LodParamsGpu {
                lod: l as u32,
                morph_targets: ch.morph_targets,
                morph_vertex_base: ch.morph_vertex_base,
                _pad: 0,
            };
            params[l * LOD_PARAMS_STRIDE as usize..][..16].copy_from_slice(bytemuck::bytes_of(&p));
        }
        let lod_params =
            Buffer::with_data(ctx, &format!("{name}: LOD parameters"), &params, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        let lod_state = Buffer::with_data(ctx, &format!("{name}: LOD state"), &vec![0xffu8; n as usize * 4], SRC)?;
        Ok(CullBuffers {
            lod_state,
            counters: gpu("cull counters", COUNTERS as u64 * 4)?,
            visible: gpu("visible instances", n * std::mem::size_of::<VisibleGpu>() as u64)?,
            lod_lists: gpu("per-LOD lists", n * LOD_LEVELS as u64 * 4)?,
            indirect,
            lod_params,
            update_list: gpu("animation update list", n * 4)?,
            fk_list: gpu("skeletal visible list", n * 4)?,
            impostor_list: gpu("impostor list", n * 4)?,
            explicit_headers: match explicit {
                true => gpu("explicit headers", n * std::mem::size_of::<super::explicit::ExplicitHeaderGpu>() as u64)?,
                false => gpu("explicit headers (none)", 16)?,
            },
        })
    }

    pub fn bytes(&self) -> u64 {
        [
            &self.lod_state,
            &self.counters,
            &self.visible,
            &self.lod_lists,
            &self.indirect,
            &self.lod_params,
            &self.update_list,
            &self.fk_list,
            &self.impostor_list,
            &self.explicit_headers,
        ]
        .iter()
        .map(|b| b.size)
        .sum()
    }
}

pub struct CullPass {
    layout: Layout,
    /// For characters with baked vertex animation, and without (no explicit-header code).
    cull: Pipeline,
    skeletal: Pipeline,
    finalize: Pipeline,
}

impl CullPass {
    pub fn new(ctx: &Arc<Context>, max_sets: u32) -> Result<Self> {
        let layout = Layout::new(ctx, "cull_lod", &[&compute_types(12)], vk::ShaderStageFlags::COMPUTE, max_sets)?;
        let cull = compute_pipeline(ctx, "cull_lod", spirv::CULL, c"main", &layout)?;
        let skeletal = compute_pipeline(ctx, "cull_lod (no vertex animation)", spirv::CULL, c"main_skeletal", &layout)?;
        let finalize = compute_pipeline(ctx, "cull_lod finalize", spirv::CULL, c"finalize", &layout)?;
        Ok(CullPass { layout, cull, skeletal, finalize })
    }

    /// Reads: frame, instances, the vertex animation's entry table (`va_clips`; None: the
    /// character has none), the candidate list ([`precull`]). Writes: LOD state, counters, visible list, per-LOD lists,
    /// indirect arguments, explicit headers.
    pub fn bind(
        &self,
        ctx: &Context,
        frame: &Buffer,
        instances: &Buffer,
        b: &CullBuffers,
        va_clips: Option<&Buffer>,
        candidates: &Buffer,
    ) -> Result<vk::DescriptorSet> {
        let set = self.layout.alloc(0)?;
        let s = vk::DescriptorType::STORAGE_BUFFER;
        let u = vk::DescriptorType::UNIFORM_BUFFER;
        write_buffers(
            ctx,
            set,
            &[
                (0, u, frame),
                (1, s, instances),
                (2, s, &b.lod_state),
                (3, s, &b.counters),
                (4, s, &b.visible),
                (5, s, &b.lod_lists),
                (6, s, &b.indirect),
                (7, s, &b.update_list),
                (8, s, &b.fk_list),
                (9, s, va_clips.unwrap_or(&b.explicit_headers)),
                (10, s, &b.explicit_headers),
                (11, s, &b.impostor_list),
                (12, s, candidates),
            ],
        );
        Ok(set)
    }

    /// `explicit`: the character has baked vertex animation.
    pub fn record_cull(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        instances: u32,
        explicit: bool,
    ) {
        let p = if explicit { &self.cull } else { &self.skeletal };
        dispatch(ctx, cmd, p, &self.layout, set, grid_for(instances as u64, WORKGROUP));
    }

    pub fn record_finalize(&self, ctx: &Context, cmd: vk::CommandBuffer, set: vk::DescriptorSet) {
        dispatch(ctx, cmd, &self.finalize, &self.layout, set, [1, 1, 1]);
    }
}

/// The CPU side of the cull pass: the placed instances the GPU tests this frame. An instance
/// whose bounding sphere lies outside a frustum plane by more than [`precull_margin`] is left
/// out, so the GPU neither reads nor tests it and the host writes no record for it: at
/// 100,000 placed and a tenth in view that is most of the cull pass and of the instance
/// upload. The test is conservative: an instance it leaves out the GPU's rule would cull (the
/// margin covers the two sides' rounding), so the result is the GPU's own.
///
/// `was[i]` says whether instance i was not outside last frame (so the GPU may hold a LOD state
/// for it); it is updated to this frame's answer. One that was not and is outside now is
/// tested once more, so that the GPU culls it and resets its LOD state (hysteresis and the
/// animation LOD's staleness read it when it returns); after that it is left out. `out` gets
/// the count, then the indices in ascending order (the layout of the cull pass's `candidates`
/// binding).
pub fn precull(f: &FrameGpu, instances: &[InstanceGpu], was: &mut [bool], out: &mut Vec<u32>) {
    out.clear();
    out.push(0);
    let test = PreTest::new(f);
    for (i, (inst, was)) in instances.iter().zip(was.iter_mut()).enumerate() {
        let inside = test.keeps(&inst.world);
        if inside || *was {
            out.push(i as u32);
        }
        *was = inside;
    }
    out[0] = (out.len() - 1) as u32;
}

/// [`precull`]'s test for one frame's constants: whether an instance with this world matrix
/// is kept (not outside a plane by the margin; everything, with frustum culling off). Only
/// the instances it keeps are read by the GPU beyond their world matrix: one that leaves is
/// tested once more, and the cull pass culls it from its world matrix alone, since the margin
/// makes the GPU's own test fail too (runtime::SceneRun leaves such records partial; were the
/// margin ever too thin, the record would be last frame's, completed then).
#[derive(Clone, Copy, Debug)]
pub struct PreTest {
    planes: [Vec4; 6],
    centre: Vec3,
    radius: f32,
    all: bool,
}

impl PreTest {
    pub fn new(f: &FrameGpu) -> PreTest {
        PreTest {
            planes: f.planes.map(Vec4::from_array),
            centre: Vec3::new(f.bounds[0], f.bounds[1], f.bounds[2]),
            radius: f.bounds[3],
            all: f.cull_flags & CULL_FRUSTUM == 0,
        }
    }

    pub fn keeps(&self, world: &[[f32; 4]; 4]) -> bool {
        self.all || !sphere_outside(&self.planes, self.centre, self.radius, world)
    }
}

/// The slack [`precull`] allows, for a test whose terms have magnitudes summing to `mag`
/// ([`test_magnitude`]): f32 rounding of the GPU's products and sums is a few ulps of the
/// largest term (1.2e-7 each), so 1e-4 of the magnitudes (0.3 mm for an agent 1 m from the
/// origin, 10 cm at 1 km) is ample, and costs a few more instances tested.
pub fn precull_margin(mag: f32) -> f32 {
    1e-4 * (1.0 + mag)
}

/// What the GPU's test of a sphere against plane `p` sums, in magnitude: the world matrix's
/// translation, its axes times the bounds centre (`world * bounds.xyz`, which cancel when the
/// centre is far from the model's origin), the radius and the plane's offset (its normal is a
/// unit vector).
pub fn test_magnitude(world: &Mat4, scale: f32, b: Vec3, r: f32, p: Vec4) -> f32 {
    world.w_axis.truncate().abs().element_sum() + 3.0 * scale * b.abs().element_sum() + r + p.w.abs()
}

/// The largest scale of a world matrix's three axes (`max_scale` in shaders/cull.wgsl).
fn max_axis_scale(w: &Mat4) -> f32 {
    let l = |v: Vec4| v.truncate().length_squared();
    l(w.x_axis).max(l(w.y_axis)).max(l(w.z_axis)).sqrt()
}

/// The GPU's sphere (shaders/cull.wgsl: centre `world * bounds.xyz`, radius `bounds.w` times
/// the largest axis scale) lies outside one of `planes` by more than [`precull_margin`].
fn sphere_outside(planes: &[Vec4; 6], b: Vec3, radius: f32, world: &[[f32; 4]; 4]) -> bool {
    let w = Mat4::from_cols_array_2d(world);
    let c = w.transform_point3(b);
    let s = max_axis_scale(&w);
    let r = radius * s;
    // A NaN anywhere fails every comparison: such an instance is tested, as the GPU would.
    planes.iter().any(|p| p.truncate().dot(c) + p.w < -r - precull_margin(test_magnitude(&w, s, b, r, *p)))
}

/// World-space frustum planes of a view-projection matrix with depth in [0, 1]
/// (Gribb and Hartmann 2001), normalised, pointing inside.
pub fn frustum_planes(view_proj: Mat4) -> [[f32; 4]; 6] {
    let m = view_proj.transpose();
    let (r0, r1, r2, r3) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
    let planes = [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2];
    planes.map(|p: Vec4| (p / p.truncate().length()).to_array())
}

/// The LOD rule, as `select_lod` in shaders/cull.wgsl: thresholds `t[0..3]` in projected
/// pixels and the hysteresis `t[3]`; the impostor level ([`IMPOSTOR_LEVEL`]) at or below
/// `impostor_px` when that is > 0. A change of level needs the size to pass the boundary next
/// to the previous level by the hysteresis fraction (`prev` past the last level: none).
pub fn select_lod(px: f32, prev: u32, t: [f32; 4], impostor_px: f32) -> u32 {
    let boundary = |l: u32| if l >= 3 { impostor_px } else { t[l as usize] };
    let top = if impostor_px > 0.0 { IMPOSTOR_LEVEL } else { 3 };
    let raw = if px > t[0] {
        0
    } else if px > t[1] {
        1
    } else if px > t[2] {
        2
    } else if impostor_px > 0.0 && px <= impostor_px {
        IMPOSTOR_LEVEL
    } else {
        3
    };
    if prev > top || raw == prev {
        return raw;
    }
    let h = t[3];
    if raw > prev {
        return if px > boundary(prev) * (1.0 - h) { prev } else { raw };
    }
    if px < boundary(prev - 1) * (1.0 + h) {
        prev
    } else {
        raw
    }
}

/// What the CPU rule decides for one instance: culled, or visible at a LOD.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CullResult {
    Culled,
    /// Drawn as a mesh at this LOD.
    Visible(u32),
    /// Drawn as an impostor.
    Impostor,
}

/// The cull pass's decision for every instance, on the CPU (no pool limit: pass a pool large
/// enough in tests). `prev` is updated like the GPU's LOD state.
pub fn cull_lod_cpu(f: &FrameGpu, worlds: &[Mat4], prev: &mut [u32]) -> Vec<CullResult> {
    let b = Vec3::new(f.bounds[0], f.bounds[1], f.bounds[2]);
    let cam = Vec3::new(f.camera_pos[0], f.camera_pos[1], f.camera_pos[2]);
    worlds
        .iter()
        .zip(prev.iter_mut())
        .map(|(w, prev)| {
            let c = w.transform_point3(b);
            let s = max_axis_scale(w);
            let r = f.bounds[3] * s;
            if f.cull_flags & CULL_FRUSTUM != 0
                && f.planes.iter().any(|p| Vec3::new(p[0], p[1], p[2]).dot(c) + p[3] < -r)
            {
                *prev = u32::MAX;
                return CullResult::Culled;
            }
            let lod = if f.cull_flags & CULL_LOD != 0 {
                let rl = if f.lod_radius > 0.0 { f.lod_radius * s } else { r };
                select_lod(rl * f.proj_scale / (c - cam).length().max(1e-3), *prev, f.lod_px, f.impostor_px)
            } else {
                0
            };
            *prev = lod;
            if lod == IMPOSTOR_LEVEL {
                return CullResult::Impostor;
            }
            CullResult::Visible(lod)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    /// A frame looking along +z from far off the origin (large coordinates, where rounding is
    /// largest), culling on.
    fn frame() -> FrameGpu {
        let eye = Vec3::new(400.0, 10.0, -300.0);
        let v = Mat4::look_at_rh(eye, eye + Vec3::new(0.2, -0.1, 1.0), Vec3::Y);
        let p = Mat4::perspective_rh(30f32.to_radians(), 16.0 / 9.0, 0.5, 600.0);
        let mut f: FrameGpu = bytemuck::Zeroable::zeroed();
        f.planes = frustum_planes(p * v);
        f.bounds = [0.0, 0.9, 0.0, 1.1];
        f.cull_flags = CULL_FRUSTUM;
        f.camera_pos = [eye.x, eye.y, eye.z, 1.0];
        f
    }

    /// Instances whose spheres sit within twice the pre-test's margin of a frustum plane,
    /// inside and outside, at random rotations and scales, plus some far outside.
    fn instances(f: &FrameGpu, n: usize) -> Vec<InstanceGpu> {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut unit = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let eye = Vec3::from_slice(&f.camera_pos[..3]);
        (0..n)
            .map(|i| {
                let s = 0.5 + unit();
                let q = Quat::from_rotation_y(unit() * std::f32::consts::TAU);
                let r = f.bounds[3] * s;
                let p = Vec4::from_array(f.planes[i % 6]);
                // A point in front of the camera, moved along the plane's normal so that the
                // sphere's signed distance is -r + delta, delta within twice the margin
                // (about 8 cm here) either side (or -50 m).
                // From well inside (on the view axis, 100-300 m ahead): near that plane only.
                let ahead = Vec3::new(0.2, -0.1, 1.0).normalize() * (100.0 + 200.0 * unit());
                let c0 = eye + ahead + Vec3::new(unit() - 0.5, unit() - 0.5, 0.0) * 10.0;
                // The margin as documented (1e-4 of the magnitudes), not precull_margin's
                // own, so that a margin much wider than stated fails the test too.
                let m = 1e-4 * (1.0 + c0.abs().element_sum() + r + p.w.abs());
                let delta = if i % 7 == 0 { -50.0 } else { (unit() - 0.5) * 4.0 * m };
                let n3 = p.truncate();
                let c = c0 + n3 * (-r + delta - (n3.dot(c0) + p.w));
                let world = Mat4::from_scale_rotation_translation(
                    Vec3::splat(s),
                    q,
                    c - q * (Vec3::from_slice(&f.bounds[..3]) * s),
                );
                InstanceGpu::new(world, 0, 0.0, [1.0; 4])
            })
            .collect()
    }

    #[test]
    fn precull_leaves_out_only_what_the_gpu_rule_culls() {
        let f = frame();
        let inst = instances(&f, 6000);
        let worlds: Vec<Mat4> = inst.iter().map(|i| Mat4::from_cols_array_2d(&i.world)).collect();
        let rule = cull_lod_cpu(&f, &worlds, &mut vec![u32::MAX; inst.len()]);
        let mut was = vec![false; inst.len()];
        let mut list = Vec::new();
        precull(&f, &inst, &mut was, &mut list);
        assert_eq!(list[0] as usize, list.len() - 1);
        assert!(list[1..].windows(2).all(|w| w[0] < w[1]), "ascending");
        let tested: std::collections::HashSet<u32> = list[1..].iter().copied().collect();
        let mut left_out = 0;
        for (i, r) in rule.iter().enumerate() {
            if !tested.contains(&(i as u32)) {
                left_out += 1;
                assert_eq!(*r, CullResult::Culled, "instance {i} left out but the GPU rule keeps it");
                // Not only this CPU's rounding: in exact arithmetic (f64 on the same f32
                // inputs) the sphere is outside some plane by more than 1e-6 of the test's
                // magnitudes (8 ulps), so a GPU that rounds or fuses differently culls it too.
                let w = worlds[i].as_dmat4();
                let b = Vec3::from_slice(&f.bounds[..3]).as_dvec3();
                let c = w.transform_point3(b);
                let l = |v: glam::DVec4| v.truncate().length_squared();
                let s = l(w.x_axis).max(l(w.y_axis)).max(l(w.z_axis)).sqrt();
                let r = f.bounds[3] as f64 * s;
                let clear = f.planes.iter().any(|p| {
                    let p = Vec4::from_array(*p);
                    let mag = test_magnitude(&worlds[i], s as f32, b.as_vec3(), r as f32, p) as f64;
                    p.truncate().as_dvec3().dot(c) + p.w as f64 + r < -1e-6 * mag
                });
                assert!(clear, "instance {i} left out within rounding of the plane");
            }
        }
        // The far-outside ones (one in seven) and some near a plane, but not everything the
        // rule culls: the margin keeps spheres just outside.
        let culled = rule.iter().filter(|r| **r == CullResult::Culled).count();
        assert!(left_out > inst.len() / 7 + inst.len() / 10, "{left_out} left out");
        assert!(left_out + inst.len() / 10 < culled, "{left_out} left out of {culled} culled");
    }

    #[test]
    fn precull_tests_a_leaving_instance_once_more() {
        let f = frame();
        let eye = Vec3::from_slice(&f.camera_pos[..3]);
        let at = |p: Vec3| InstanceGpu::new(Mat4::from_translation(p), 0, 0.0, [1.0; 4]);
        let ahead = eye + Vec3::new(0.2, -0.1, 1.0).normalize() * 50.0;
        let behind = eye - Vec3::Z * 50.0;
        let (mut was, mut list) = (vec![false; 2], Vec::new());
        precull(&f, &[at(ahead), at(behind)], &mut was, &mut list);
        assert_eq!(list, [1, 0]);
        // Instance 0 leaves the view: tested once more (the GPU resets its LOD state), then not.
        precull(&f, &[at(behind), at(behind)], &mut was, &mut list);
        assert_eq!(list, [1, 0]);
        precull(&f, &[at(behind), at(behind)], &mut was, &mut list);
        assert_eq!(list, [0]);
        // With frustum culling off everything is tested.
        let mut off = f;
        off.cull_flags = 0;
        precull(&off, &[at(behind), at(ahead)], &mut was, &mut list);
        assert_eq!(list, [2, 0, 1]);
    }
}
