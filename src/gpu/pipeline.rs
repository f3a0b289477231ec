//! Shader modules, descriptor set layouts, descriptor pools, compute and graphics pipelines.

use super::{Buffer, Context, Result, VkContext};
use ash::vk;
use std::sync::Arc;

/// SPIR-V words from bytes embedded with `include_bytes!` (which guarantees no alignment).
pub fn spirv_words(bytes: &[u8]) -> Vec<u32> {
    assert!(bytes.len().is_multiple_of(4), "SPIR-V length is not a multiple of 4");
    bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

pub fn shader_module(ctx: &Context, name: &str, spirv: &[u8]) -> Result<vk::ShaderModule> {
    let words = spirv_words(spirv);
    let ci = vk::ShaderModuleCreateInfo::default().code(&words);
    // SAFETY: SPIR-V validated by naga at build time.
    unsafe { ctx.device.create_shader_module(&ci, None) }.what(format!("vkCreateShaderModule '{name}'"))
}

/// A descriptor set layout, its pipeline layout and a pool sized for `max_sets` sets.
/// Binding i of the set has type `types[i]`.
pub struct Layout {
    ctx: Arc<Context>,
    pub set_layouts: Vec<vk::DescriptorSetLayout>,
    pub pipeline_layout: vk::PipelineLayout,
    pool: vk::DescriptorPool,
}

impl Layout {
    /// One descriptor set layout per entry of `sets`; `max_sets` sets of each can be allocated.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        sets: &[&[vk::DescriptorType]],
        stages: vk::ShaderStageFlags,
        max_sets: u32,
    ) -> Result<Layout> {
        let d = &ctx.device;
        let mut set_layouts = Vec::new();
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for types in sets {
            let bindings: Vec<_> = types
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    vk::DescriptorSetLayoutBinding::default()
                        .binding(i as u32)
                        .descriptor_type(t)
                        .descriptor_count(1)
                        .stage_flags(stages)
                })
                .collect();
            for &t in types.iter() {
                sizes.push(vk::DescriptorPoolSize { ty: t, descriptor_count: max_sets });
            }
            // SAFETY: live device.
            let sl = unsafe {
                d.create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)
            }
            .what(format!("descriptor set layout '{name}'"))?;
            set_layouts.push(sl);
        }
        // SAFETY: set layouts are live.
        let pipeline_layout = unsafe {
            d.create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts), None)
        }
        .what(format!("pipeline layout '{name}'"))?;
        let pci = vk::DescriptorPoolCreateInfo::default().max_sets(max_sets * sets.len() as u32).pool_sizes(&sizes);
        // SAFETY: live device.
        let pool = unsafe { d.create_descriptor_pool(&pci, None) }.what(format!("descriptor pool '{name}'"))?;
        Ok(Layout { ctx: ctx.clone(), set_layouts, pipeline_layout, pool })
    }

    /// Allocate one descriptor set of layout `set`.
    pub fn alloc(&self, set: usize) -> Result<vk::DescriptorSet> {
        let layouts = [self.set_layouts[set]];
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts);
        // SAFETY: pool sized for max_sets of each layout.
        Ok(unsafe { self.ctx.device.allocate_descriptor_sets(&ai) }.what("vkAllocateDescriptorSets")?[0])
    }
}

/// Point a dynamic uniform-buffer binding of `set` at the first `range` bytes of `buffer`
/// (the draw or dispatch picks its block by a dynamic offset).
pub fn write_dynamic_uniform(ctx: &Context, set: vk::DescriptorSet, binding: u32, buffer: &Buffer, range: u64) {
    let info = [vk::DescriptorBufferInfo::default().buffer(buffer.raw).offset(0).range(range)];
    let w = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC)
        .buffer_info(&info)];
    // SAFETY: set and buffer live; the caller's layout has a dynamic uniform buffer there.
    unsafe { ctx.device.update_descriptor_sets(&w, &[]) };
}

/// Point bindings of `set` at whole buffers: `(binding, type, buffer)`.
pub fn write_buffers(ctx: &Context, set: vk::DescriptorSet, bufs: &[(u32, vk::DescriptorType, &Buffer)]) {
    let infos: Vec<[vk::DescriptorBufferInfo; 1]> = bufs.iter().map(|(_, _, b)| [b.descriptor()]).collect();
    let writes: Vec<_> = bufs
        .iter()
        .zip(&infos)
        .map(|((binding, ty, _), info)| {
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(*binding).descriptor_type(*ty).buffer_info(info)
        })
        .collect();
    // SAFETY: set and buffers are live; types match the layout (caller's contract).
    unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
}

/// Storage buffers at bindings 1.., uniform at 0: the shape every compute pass here uses.
pub fn compute_types(storage: usize) -> Vec<vk::DescriptorType> {
    let mut v = vec![vk::DescriptorType::UNIFORM_BUFFER];
    v.extend(std::iter::repeat_n(vk::DescriptorType::STORAGE_BUFFER, storage));
    v
}

impl Drop for Layout {
    fn drop(&mut self) {
        // SAFETY: no command buffer using these is pending (owners wait idle first).
        unsafe {
            let d = &self.ctx.device;
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_pipeline_layout(self.pipeline_layout, None);
            for &s in &self.set_layouts {
                d.destroy_descriptor_set_layout(s, None);
            }
        }
    }
}

/// A pipeline object (compute or graphics) that destroys itself.
pub struct Pipeline {
    ctx: Arc<Context>,
    pub raw: vk::Pipeline,
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: not in use (owners wait idle first).
        unsafe { self.ctx.device.destroy_pipeline(self.raw, None) };
    }
}

pub fn compute_pipeline(
    ctx: &Arc<Context>,
    name: &str,
    spirv: &[u8],
    entry: &std::ffi::CStr,
    layout: &Layout,
) -> Result<Pipeline> {
    let module = shader_module(ctx, name, spirv)?;
    let stage =
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::COMPUTE).module(module).name(entry);
    let ci = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout.pipeline_layout)];
    // SAFETY: module and layout live; module destroyed after creation (allowed).
    let r = unsafe { ctx.device.create_compute_pipelines(vk::PipelineCache::null(), &ci, None) };
    unsafe { ctx.device.destroy_shader_module(module, None) };
    let raw = r.map_err(|(_, e)| e).what(format!("compute pipeline '{name}'"))?[0];
    Ok(Pipeline { ctx: ctx.clone(), raw })
}

/// What a graphics pipeline needs to know that is not in its shaders.
pub struct GraphicsDesc<'a> {
    pub name: &'a str,
    pub spirv: &'a [u8],
    pub vs_entry: &'a std::ffi::CStr,
    pub fs_entry: &'a std::ffi::CStr,
    pub color_format: vk::Format,
    pub depth_format: vk::Format,
    pub cull: vk::CullModeFlags,
    /// Depth test (LESS for the mesh passes) and whether the pass writes depth and colour.
    pub depth_compare: vk::CompareOp,
    pub depth_write: bool,
    pub color_write: bool,
}

/// A vertex-pulling graphics pipeline (no vertex input) for dynamic rendering, with dynamic
/// viewport and scissor. Front faces are counter-clockwise (glTF), seen through a viewport
/// with negative height (y up in clip space, as in glTF/OpenGL).
pub fn graphics_pipeline(ctx: &Arc<Context>, desc: &GraphicsDesc, layout: &Layout) -> Result<Pipeline> {
    let module = shader_module(ctx, desc.name, desc.spirv)?;
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(module)
            .name(desc.vs_entry),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(module)
            .name(desc.fs_entry),
    ];
    let vi = vk::PipelineVertexInputStateCreateInfo::default();
    let ia = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let vp = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    let rs = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(desc.cull)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let ms = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let ds = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(desc.depth_write)
        .depth_compare_op(desc.depth_compare);
    let mask = if desc.color_write { vk::ColorComponentFlags::RGBA } else { vk::ColorComponentFlags::empty() };
    let att = [vk::PipelineColorBlendAttachmentState::default().color_write_mask(mask)];
    let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&att);
    let dyn_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dy = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dyn_states);
    let formats = [desc.color_format];
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(&formats)
        .depth_attachment_format(desc.depth_format);
    let ci = [vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vi)
        .input_assembly_state(&ia)
        .viewport_state(&vp)
        .rasterization_state(&rs)
        .multisample_state(&ms)
        .depth_stencil_state(&ds)
        .color_blend_state(&cb)
        .dynamic_state(&dy)
        .layout(layout.pipeline_layout)
        .push_next(&mut rendering)];
    // SAFETY: everything referenced lives until the call returns.
    let r = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &ci, None) };
    unsafe { ctx.device.destroy_shader_module(module, None) };
    let raw = r.map_err(|(_, e)| e).what(format!("graphics pipeline '{}'", desc.name))?[0];
    Ok(Pipeline { ctx: ctx.clone(), raw })
}

/// Bind a compute pipeline with one set and dispatch a grid.
pub fn dispatch(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    p: &Pipeline,
    layout: &Layout,
    set: vk::DescriptorSet,
    grid: [u32; 3],
) {
    let d = &ctx.device;
    // SAFETY: recording command buffer; pipeline/layout/set compatible (caller's contract).
    unsafe {
        d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, p.raw);
        d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, layout.pipeline_layout, 0, &[set], &[]);
        d.cmd_dispatch(cmd, grid[0], grid[1], grid[2]);
    }
}

/// Memory barrier between two stages (storage writes → reads).
pub fn memory_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    src: vk::PipelineStageFlags2,
    src_access: vk::AccessFlags2,
    dst: vk::PipelineStageFlags2,
    dst_access: vk::AccessFlags2,
) {
    let b = [vk::MemoryBarrier2::default()
        .src_stage_mask(src)
        .src_access_mask(src_access)
        .dst_stage_mask(dst)
        .dst_access_mask(dst_access)];
    // SAFETY: recording command buffer.
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&b)) };
}

/// Bind a compute pipeline with one set (and its dynamic offsets) and dispatch with the
/// group counts read from `args` at `offset` bytes (written by an earlier pass).
pub fn dispatch_indirect(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    p: &Pipeline,
    layout: &Layout,
    set: vk::DescriptorSet,
    dynamic: &[u32],
    args: &Buffer,
    offset: u64,
) {
    let d = &ctx.device;
    // SAFETY: recording command buffer; args holds a VkDispatchIndirectCommand at offset.
    unsafe {
        d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, p.raw);
        d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, layout.pipeline_layout, 0, &[set], dynamic);
        d.cmd_dispatch_indirect(cmd, args.raw, offset);
    }
}
