//! Building a renderer: its passes, every character's static data and chunks, the per-frame
//! slots (host-written buffers, command buffers, timestamps) and the descriptor sets that tie
//! them together, after checking the device's limits.

use super::*;
use crate::passes::sample::SampleKind;
impl Batch {
    /// Chunk `j` of character `c`, whose static data is `ch`.
    fn new(
        ctx: &Arc<Context>,
        spec: &CharacterSpec,
        ch: &GpuCharacter,
        c: usize,
        plan: &ChunkPlan,
        j: u32,
    ) -> Result<Batch> {
        let model = spec.model;
        let n = plan.chunk_len(j);
        let (nodes, pal) = (ch.node_count as u64, ch.palette_count as u64);
        let (_, locals, globals, palette, _) = chunks::chunk_sizes(nodes, pal, n as u64);
        let name = if plan.chunks() > 1 { format!("{} chunk {j}", model.source) } else { model.source.clone() };
        let gpu = |what: &str, bytes: u64| {
            Buffer::new(ctx, &format!("{name}: {what}"), bytes, STORAGE_SRC, MemoryLocation::GpuOnly)
        };
        let skinned = plan.pool_vertices * std::mem::size_of::<SkinnedVertexGpu>() as u64;
        Ok(Batch {
            character: c,
            first: j * plan.per_chunk,
            max_instances: n,
            pool_vertices: plan.pool_vertices,
            cull: CullBuffers::new(ctx, ch, &name, n, spec.explicit.is_some())?,
            locals: gpu("local poses", locals)?,
            globals: gpu("model matrices", globals)?,
            palette: gpu("skinning palettes", palette)?,
            palette_table: Table::new(ctx, &format!("{name}: skinning palettes (table)"), palette / 16)?,
            palette_dq: match spec.skinning {
                Skinning::Dqs => Some(gpu("dual-quaternion palettes", palette)?),
                Skinning::Lbs => None,
            },
            skinned: gpu("skinned-vertex pool", skinned)?,
            sets: Vec::new(),
            palette_override: None,
            tested: vec![false; n as usize],
        })
    }
}

fn host_buffer(
    ctx: &Arc<Context>,
    name: String,
    bytes: u64,
    usage: vk::BufferUsageFlags,
    loc: MemoryLocation,
) -> Result<Buffer> {
    Buffer::new(ctx, &name, bytes, usage, loc)
}

/// Slot `i`: per character an IK list, per batch (chunk) its frame constants and instances.
fn new_slot(
    ctx: &Arc<Context>,
    i: usize,
    chars: &[CharacterSpec],
    characters: &[Character],
    batches: &[Batch],
    extent: vk::Extent2D,
) -> Result<Slot> {
    let (cpu, uniform, storage) =
        (MemoryLocation::CpuToGpu, vk::BufferUsageFlags::UNIFORM_BUFFER, vk::BufferUsageFlags::STORAGE_BUFFER);
    let mut ik = Vec::new();
    for (spec, c) in chars.iter().zip(characters) {
        let m = spec.model;
        let bytes = c.plan.ik_capacity as u64 * std::mem::size_of::<IkInstanceGpu>() as u64;
        let mut b = host_buffer(ctx, format!("{}: IK overrides [{i}]", m.source), bytes, storage, cpu)?;
        b.mapped_mut().fill(0);
        ik.push(b);
    }
    let mut morphs = Vec::new();
    for (spec, c) in chars.iter().zip(characters) {
        let bytes = c.plan.morph_capacity as u64 * std::mem::size_of::<MorphActiveGpu>() as u64;
        let mut b =
            host_buffer(ctx, format!("{}: active morph targets [{i}]", spec.model.source), bytes, storage, cpu)?;
        b.mapped_mut().fill(0);
        morphs.push(b);
    }
    let mut frames = Vec::new();
    let mut instances = Vec::new();
    let mut candidates = Vec::new();
    for b in batches {
        let c = &characters[b.character];
        let name = match c.plan.chunks() {
            1 => chars[b.character].model.source.clone(),
            _ => format!("{} chunk {}", chars[b.character].model.source, b.first / c.plan.per_chunk),
        };
        frames.push(host_buffer(
            ctx,
            format!("{name}: frame constants [{i}]"),
            std::mem::size_of::<FrameGpu>() as u64,
            // Also a storage buffer: the draw pass reads its branch flags through that view.
            uniform | storage,
            cpu,
        )?);
        let bytes = b.max_instances as u64 * std::mem::size_of::<InstanceGpu>() as u64;
        instances.push(host_buffer(ctx, format!("{name}: instances [{i}]"), bytes, storage, cpu)?);
        let words = (b.max_instances as u64 + 1) * 4;
        candidates.push(host_buffer(ctx, format!("{name}: cull candidates [{i}]"), words, storage, cpu)?);
    }
    let (dst, back) = (vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu);
    let readback =
        host_buffer(ctx, format!("colour read-back [{i}]"), extent.width as u64 * extent.height as u64 * 4, dst, back)?;
    let stats =
        host_buffer(ctx, format!("cull counters read-back [{i}]"), (batches.len() * COUNTERS * 4) as u64, dst, back)?;
    let sync = crate::gpu::FrameCommands::new(ctx)?;
    let timestamps = Timestamps::new(ctx, 8)?;
    Ok(Slot {
        frames,
        instances,
        tested: vec![0; candidates.len()],
        candidates,
        ik,
        morphing: vec![false; morphs.len()],
        ik_on: vec![false; morphs.len()],
        morphs,
        counts: vec![0; batches.len()],
        additive: vec![false; batches.len()],
        readback,
        stats,
        sync,
        timestamps,
    })
}

impl Renderer {
    /// A renderer for up to `max_instances` instances of one character, with culling and
    /// LOD off (every instance drawn at LOD0): what tests and `horde pose`/`render` use.
    pub fn new(ctx: &Arc<Context>, model: &Model, max_instances: u32, width: u32, height: u32) -> Result<Renderer> {
        Self::with_characters(ctx, &[(model, max_instances.max(1))], width, height, CullOptions::off())
    }

    /// A renderer for several character types, each with its instance capacity (and, for a
    /// [`CharacterSpec`], its skinning).
    pub fn with_characters<'a, C>(
        ctx: &Arc<Context>,
        chars: &[C],
        width: u32,
        height: u32,
        options: CullOptions,
    ) -> Result<Renderer>
    where
        for<'c> &'c C: Into<CharacterSpec<'a>>,
    {
        let chars: Vec<CharacterSpec> = chars
            .iter()
            .map(|c| {
                let s: CharacterSpec = c.into();
                CharacterSpec { instances: s.instances.max(1), ..s }
            })
            .collect();
        let extent = vk::Extent2D { width, height };
        let limit = ctx.device_limits.storage_buffer_bytes();
        let mut characters = Vec::new();
        let mut batches = Vec::new();
        for (c, spec) in chars.iter().enumerate() {
            let m = spec.model;
            let plan = ChunkPlan::new(m, spec.instances, &options, limit)?;
            let gpu = Arc::new(GpuCharacter::new(ctx, m)?);
            check_static_limits(ctx, m, &gpu)?;
            let first_batch = batches.len();
            for j in 0..plan.chunks() {
                batches.push(Batch::new(ctx, spec, &gpu, c, &plan, j)?);
            }
            let vertex_anim = match spec.explicit {
                Some(e) => Some(GpuVertexAnim::new(ctx, m, e.anim)?),
                None => None,
            };
            let atlas = spec.impostor.filter(|_| options.impostors && options.lod);
            let impostor_px = atlas.map_or(0.0, |a| options.impostor_size(a, gpu.lod_radius));
            let impostor = match atlas {
                Some(a) => Some(GpuImpostor::new(ctx, m, a)?),
                None => None,
            };
            characters.push(Character {
                gpu,
                plan,
                first_batch,
                material_sets: Vec::new(),
                skinning: spec.skinning,
                explicit_from: if vertex_anim.is_some() { spec.explicit_from() } else { EXPLICIT_NEVER },
                vertex_anim,
                impostor: impostor.map(|g| (g, vk::DescriptorSet::null())),
                impostor_px,
            });
        }
        let nb = batches.len();
        let slots = (0..FRAMES_IN_FLIGHT)
            .map(|i| new_slot(ctx, i, &chars, &characters, &batches, extent))
            .collect::<Result<Vec<_>>>()?;
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            1,
        )?;
        let depth =
            Image::new(ctx, "depth target", extent, DEPTH_FORMAT, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT, 1)?;
        let sets_per = (FRAMES_IN_FLIGHT * batches.len()) as u32;
        let materials: usize = characters.iter().map(|c| c.gpu.materials.len()).sum();
        let cull = CullPass::new(ctx, sets_per)?;
        // The sample variants the characters use, each with and without the additive stage.
        let sample_kinds: Vec<SampleKind> = characters.iter().map(|c| SampleKind::of(&c.gpu)).collect();
        let variants: Vec<SkinVariant> = characters
            .iter()
            .filter(|c| c.explicit_from > 0)
            .flat_map(|c| {
                let (mode, wide) = (c.skinning, c.gpu.wide_influences);
                let morph = c.gpu.morph_targets > 0;
                [SkinVariant { mode, wide, morph: false }, SkinVariant { mode, wide, morph }]
            })
            .collect();
        let (sample, fk, skin) = (
            SamplePass::new(ctx, sets_per, &sample_kinds)?,
            FkPass::new(ctx, sets_per)?,
            SkinPass::new(ctx, sets_per, &variants)?,
        );
        let dq = DqPass::new(ctx, sets_per)?;
        let explicit = ExplicitPass::new(ctx, sets_per)?;
        let draw = DrawPass::new(ctx, sets_per.max(materials as u32), options.draw_probe)?;
        let impostor = ImpostorPass::new(ctx, sets_per.max(characters.len() as u32), COLOR_FORMAT, DEPTH_FORMAT)?;
        let palette_table = PaletteTablePass::new(ctx, sets_per)?;
        for (bi, b) in batches.iter_mut().enumerate() {
            let ch = &characters[b.character].gpu;
            let va = characters[b.character].vertex_anim.as_ref();
            for s in &slots {
                let (inst, frame) = (&s.instances[bi], &s.frames[bi]);
                let fb = FkBuffers {
                    frame,
                    instances: inst,
                    locals: &b.locals,
                    globals: &b.globals,
                    palette: &b.palette,
                    cull: &b.cull,
                    ik: &s.ik[b.character],
                };
                let dq_set = match &b.palette_dq {
                    Some(pdq) => dq.bind(ctx, frame, &b.palette, pdq, &b.cull)?,
                    None => vk::DescriptorSet::null(),
                };
                let pdq = b.palette_dq.as_ref().unwrap_or(&b.palette);
                b.sets.push([
                    cull.bind(ctx, frame, inst, &b.cull, va.map(|v| &v.clips), &s.candidates[bi])?,
                    sample.bind(ctx, frame, inst, ch, &b.locals, &b.cull)?,
                    fk.bind(ctx, &fb, ch)?,
                    skin.bind(
                        ctx,
                        &SkinBuffers {
                            frame,
                            instances: inst,
                            palette: &b.palette_table,
                            palette_dq: pdq,
                            skinned: &b.skinned,
                            cull: &b.cull,
                            morph_active: &s.morphs[b.character],
                        },
                        ch,
                    )?,
                    draw.bind_frame(frame, &b.skinned, ch, inst, &b.cull)?,
                    dq_set,
                    match va {
                        Some(va) => explicit.bind(ctx, frame, inst, &b.cull, va, &b.skinned)?,
                        None => vk::DescriptorSet::null(),
                    },
                    match characters[b.character].impostor.is_some() {
                        true => impostor.bind_frame(frame, inst, &b.cull)?,
                        false => vk::DescriptorSet::null(),
                    },
                    palette_table.bind(ctx, frame, &b.palette, &b.palette_table, &b.cull)?,
                ]);
            }
        }
        for c in &mut characters {
            c.material_sets = draw.bind_materials(&c.gpu)?;
            if let Some((g, set)) = &mut c.impostor {
                *set = impostor.bind_atlas(g)?;
            }
        }
        let mut memory = estimate_memory::<CharacterSpec>(&chars, width, height, &options, limit)?;
        memory.character = characters.iter().map(|c| c.gpu.bytes).sum();
        memory.impostors = characters.iter().filter_map(|c| c.impostor.as_ref()).map(|(g, _)| g.bytes).sum();
        memory.vertex_animation =
            characters.iter().filter_map(|c| c.vertex_anim.as_ref()).map(|v| v.bytes()).sum::<u64>()
                + batches
                    .iter()
                    .filter(|b| characters[b.character].vertex_anim.is_some())
                    .map(|b| b.cull.explicit_headers.size)
                    .sum::<u64>();
        let r = Renderer {
            ctx: ctx.clone(),
            extent,
            options,
            cull,
            sample,
            fk,
            dq,
            explicit,
            skin,
            draw,
            impostor,
            palette_table,
            terrain: None,
            characters,
            batches,
            slots,
            next: 0,
            frame_index: 0,
            corrupt_palette: None,
            keep_models: false,
            candidates: vec![Vec::new(); nb],
            prepared_for: None,
            prepared_len: vec![0; nb],
            host_ms: 0.0,
            last_host_ms: 0.0,
            last_drawn: None,
            color,
            depth,
            memory,
        };
        Ok(r)
    }
}

/// The character's static buffers are bound whole, as one descriptor each, so each must fit
/// the storage limit; its frame constants must fit the uniform limit, and the skin pass's
/// grid (one workgroup per 64 vertices of LOD0) the workgroup-count limit.
fn check_static_limits(ctx: &Context, m: &Model, ch: &GpuCharacter) -> Result<()> {
    let l = &ctx.device_limits;
    let limit = l.storage_buffer_bytes();
    let named = [("vertex attributes", &ch.attrs)];
    for (what, b) in named {
        if b.size > limit {
            return Err(GpuError::Limit(format!(
                "{}: its {what} take {} bytes, more than the largest storage buffer this device binds ({limit} bytes: maxStorageBufferRange / maxMemoryAllocationSize)",
                m.source, b.size
            )));
        }
    }
    let frame = std::mem::size_of::<FrameGpu>() as u64;
    if frame > l.max_uniform_buffer_range {
        return Err(GpuError::Limit(format!(
            "the frame constants take {frame} bytes, more than this device's maxUniformBufferRange ({})",
            l.max_uniform_buffer_range
        )));
    }
    let groups = ch.lods[0].vertex_count.div_ceil(crate::passes::WORKGROUP);
    if groups > l.max_compute_work_group_count[0] {
        return Err(GpuError::Limit(format!(
            "{}: {} vertices need {groups} skinning workgroups in x, more than this device's maxComputeWorkGroupCount[0] ({})",
            m.source, ch.lods[0].vertex_count, l.max_compute_work_group_count[0]
        )));
    }
    Ok(())
}
