//! What per-lane memory traffic costs on lavapipe, by resource kind, in raw ash, independent of
//! horde's passes: each of N invocations reads K vec4 of its own row and writes K (or one),
//! through storage buffers, sampled images (`textureLoad`) or storage images. The answer
//! decides where horde's passes keep their bulk per-instance data (../shared/LAVAPIPE.md says a
//! storage-buffer load becomes a scalar loop over the lanes).
//!
//! Run: `cargo run --release --example lvp_loads [N] [K]` (default 16384 64). It prints the
//! median GPU time of each entry point over 15 dispatches, and ns per lane-vec4.

use ash::vk;
use std::ffi::CStr;

const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lvp_loads.spv"));

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u32 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(16384);
    let k: u32 = std::env::args().nth(2).map(|s| s.parse()).transpose()?.unwrap_or(64);
    let texels = n as u64 * k as u64;
    // SAFETY: every handle below is created from the ones before it and destroyed at the end,
    // in reverse order, after the queue is idle; create infos point to live locals.
    unsafe {
        let entry = ash::Entry::load()?;
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let instance = entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None)?;
        let pd = *instance.enumerate_physical_devices()?.first().ok_or("no Vulkan device")?;
        let props = instance.get_physical_device_properties(pd);
        let name = CStr::from_ptr(props.device_name.as_ptr()).to_string_lossy().into_owned();
        let period = props.limits.timestamp_period as f64;
        let family = instance
            .get_physical_device_queue_family_properties(pd)
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .ok_or("no compute queue")? as u32;
        let prio = [1.0];
        let qci = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&prio)];
        let device = instance.create_device(pd, &vk::DeviceCreateInfo::default().queue_create_infos(&qci), None)?;
        let queue = device.get_device_queue(family, 0);
        let mem_props = instance.get_physical_device_memory_properties(pd);
        let memory_for = |req: vk::MemoryRequirements, flags: vk::MemoryPropertyFlags| {
            let t = (0..mem_props.memory_type_count)
                .find(|&i| {
                    req.memory_type_bits & (1 << i) != 0
                        && mem_props.memory_types[i as usize].property_flags.contains(flags)
                })
                .ok_or("no memory type")?;
            let ai = vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(t);
            device.allocate_memory(&ai, None).map_err(|e| Box::<dyn std::error::Error>::from(e.to_string()))
        };
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;

        // Buffers: params, src (filled with small values), dst.
        let mut buffers = Vec::new();
        for (size, fill) in [(256u64, 0u8), (texels * 16, 1), (texels * 16, 0)] {
            let b = device.create_buffer(
                &vk::BufferCreateInfo::default()
                    .size(size)
                    .usage(vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_BUFFER),
                None,
            )?;
            let req = device.get_buffer_memory_requirements(b);
            let m = memory_for(req, host)?;
            device.bind_buffer_memory(b, m, 0)?;
            let p = device.map_memory(m, 0, req.size, vk::MemoryMapFlags::empty())? as *mut f32;
            let words = (size / 4) as usize;
            for i in 0..words {
                *p.add(i) = if fill == 1 { 0.25 } else { 0.0 };
            }
            if size == 256 {
                *(p as *mut u32) = k;
                *(p as *mut u32).add(1) = n;
            }
            buffers.push((b, m, p));
        }
        // Images: K x N rgba32f, src sampled + storage, dst storage.
        let fmt = vk::Format::R32G32B32A32_SFLOAT;
        let mut images = Vec::new();
        for usage in [
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST,
            vk::ImageUsageFlags::STORAGE,
        ] {
            let ci = vk::ImageCreateInfo::default()
                .image_type(vk::ImageType::TYPE_2D)
                .format(fmt)
                .extent(vk::Extent3D { width: k, height: n, depth: 1 })
                .mip_levels(1)
                .array_layers(1)
                .samples(vk::SampleCountFlags::TYPE_1)
                .tiling(vk::ImageTiling::OPTIMAL)
                .usage(usage)
                .initial_layout(vk::ImageLayout::UNDEFINED);
            let img = device.create_image(&ci, None)?;
            let req = device.get_image_memory_requirements(img);
            let m = memory_for(req, vk::MemoryPropertyFlags::empty())?;
            device.bind_image_memory(img, m, 0)?;
            let range = vk::ImageSubresourceRange::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .level_count(1)
                .layer_count(1);
            let view = device.create_image_view(
                &vk::ImageViewCreateInfo::default()
                    .image(img)
                    .view_type(vk::ImageViewType::TYPE_2D)
                    .format(fmt)
                    .subresource_range(range),
                None,
            )?;
            images.push((img, m, view, range));
        }

        let binding = |b: u32, ty| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
        };
        let (sb, si, ti) =
            (vk::DescriptorType::STORAGE_BUFFER, vk::DescriptorType::STORAGE_IMAGE, vk::DescriptorType::SAMPLED_IMAGE);
        let bindings = [
            binding(0, sb),
            binding(1, sb),
            binding(2, sb),
            binding(3, ti),
            binding(4, si),
            binding(5, si),
            binding(6, vk::DescriptorType::UNIFORM_BUFFER),
        ];
        let set_layout = device
            .create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)?;
        let layouts = [set_layout];
        let layout =
            device.create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts), None)?;
        let sizes = [
            vk::DescriptorPoolSize { ty: sb, descriptor_count: 3 },
            vk::DescriptorPoolSize { ty: ti, descriptor_count: 1 },
            vk::DescriptorPoolSize { ty: si, descriptor_count: 2 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 },
        ];
        let pool = device
            .create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)?;
        let set = device.allocate_descriptor_sets(
            &vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts),
        )?[0];
        let binfo: Vec<[vk::DescriptorBufferInfo; 1]> = buffers
            .iter()
            .map(|&(b, _, _)| [vk::DescriptorBufferInfo::default().buffer(b).offset(0).range(vk::WHOLE_SIZE)])
            .collect();
        let iinfo =
            |view, _| [vk::DescriptorImageInfo::default().image_view(view).image_layout(vk::ImageLayout::GENERAL)];
        let (src_info, dst_info) = (iinfo(images[0].2, 0), iinfo(images[1].2, 0));
        let mut writes: Vec<vk::WriteDescriptorSet> = (0..3)
            .map(|b| {
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(b as u32)
                    .descriptor_type(sb)
                    .buffer_info(&binfo[b])
            })
            .collect();
        writes.push(
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(3).descriptor_type(ti).image_info(&src_info),
        );
        writes.push(
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(4).descriptor_type(si).image_info(&dst_info),
        );
        writes.push(
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(5).descriptor_type(si).image_info(&src_info),
        );
        let uinfo = [vk::DescriptorBufferInfo::default().buffer(buffers[1].0).offset(0).range(1024)];
        writes.push(
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(6)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&uinfo),
        );
        device.update_descriptor_sets(&writes, &[]);

        let words: Vec<u32> = SPIRV.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let module = device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)?;
        let entries: [(&CStr, u64); 15] = [
            (c"loop_only", 1),
            (c"ssbo_to_ssbo", 2),
            (c"tex_to_ssbo", 2),
            (c"ssbo_to_img", 2),
            (c"tex_to_img", 2),
            (c"ssbo_read", 1),
            (c"tex_read", 1),
            (c"img_read", 1),
            (c"ssbo_read_x", 1),
            (c"ssbo_write", 1),
            (c"ssbo_write_x", 1),
            (c"img_write", 1),
            (c"ssbo_uniform", 1),
            (c"ubo_uniform", 1),
            (c"ubo_lane", 1),
        ];
        let mut pipelines = Vec::new();
        for (e, _) in entries {
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(e);
            let ci = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
            pipelines.push(device.create_compute_pipelines(vk::PipelineCache::null(), &ci, None).map_err(|e| e.1)?[0]);
        }
        let qp = device.create_query_pool(
            &vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(2),
            None,
        )?;
        let cmd_pool = device.create_command_pool(
            &vk::CommandPoolCreateInfo::default()
                .queue_family_index(family)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
            None,
        )?;
        let cmd = device.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default().command_pool(cmd_pool).command_buffer_count(1),
        )?[0];
        let fence = device.create_fence(&vk::FenceCreateInfo::default(), None)?;
        let submit = |record: &dyn Fn()| -> Result<(), vk::Result> {
            device.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
            device.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())?;
            record();
            device.end_command_buffer(cmd)?;
            let cmds = [cmd];
            device.queue_submit(queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], fence)?;
            device.wait_for_fences(&[fence], true, u64::MAX)?;
            device.reset_fences(&[fence])
        };
        // Both images to GENERAL, the source cleared to 0.25.
        submit(&|| {
            let b: Vec<_> = images
                .iter()
                .map(|&(img, _, _, range)| {
                    vk::ImageMemoryBarrier2::default()
                        .src_stage_mask(vk::PipelineStageFlags2::NONE)
                        .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
                        .dst_access_mask(vk::AccessFlags2::MEMORY_WRITE | vk::AccessFlags2::MEMORY_READ)
                        .old_layout(vk::ImageLayout::UNDEFINED)
                        .new_layout(vk::ImageLayout::GENERAL)
                        .image(img)
                        .subresource_range(range)
                })
                .collect();
            device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&b));
            let c = vk::ClearColorValue { float32: [0.25; 4] };
            device.cmd_clear_color_image(cmd, images[0].0, vk::ImageLayout::GENERAL, &c, &[images[0].3]);
        })?;
        let groups = n.div_ceil(64);
        let grid = [groups.min(65535), groups.div_ceil(65535), 1];
        println!("{name}: {n} invocations x {k} vec4 each; median of 15 dispatches after 3 warm-up");
        println!("{:<14} {:>9} {:>16}", "entry", "ms", "ns/lane-vec4");
        for (p, (e, touches)) in pipelines.iter().zip(entries) {
            let mut times = Vec::new();
            for it in 0..18 {
                submit(&|| {
                    device.cmd_reset_query_pool(cmd, qp, 0, 2);
                    device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, *p);
                    device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, layout, 0, &[set], &[]);
                    device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, qp, 0);
                    device.cmd_dispatch(cmd, grid[0], grid[1], grid[2]);
                    device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, qp, 1);
                })?;
                let mut ts = [0u64; 2];
                device.get_query_pool_results(
                    qp,
                    0,
                    &mut ts,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )?;
                if it >= 3 {
                    times.push((ts[1] - ts[0]) as f64 * period * 1e-6);
                }
            }
            times.sort_by(f64::total_cmp);
            let ms = times[times.len() / 2];
            let per = ms * 1e6 / (texels * touches) as f64;
            // The last lane's result, as a check that every variant computed the same sum.
            let p = buffers[2].2;
            let at = if touches == 1 { (n - 1) as usize * 4 } else { ((n * k) - 1) as usize * 4 };
            let check = *p.add(at);
            println!("{:<14} {ms:>9.3} {per:>16.3}   last lane {check:.6}", e.to_string_lossy());
        }
        device.device_wait_idle()?;
        device.destroy_fence(fence, None);
        device.destroy_command_pool(cmd_pool, None);
        device.destroy_query_pool(qp, None);
        for p in pipelines {
            device.destroy_pipeline(p, None);
        }
        device.destroy_shader_module(module, None);
        device.destroy_descriptor_pool(pool, None);
        device.destroy_pipeline_layout(layout, None);
        device.destroy_descriptor_set_layout(set_layout, None);
        for (img, m, view, _) in images {
            device.destroy_image_view(view, None);
            device.destroy_image(img, None);
            device.free_memory(m, None);
        }
        for (b, m, _) in buffers {
            device.destroy_buffer(b, None);
            device.free_memory(m, None);
        }
        device.destroy_device(None);
        instance.destroy_instance(None);
    }
    Ok(())
}
