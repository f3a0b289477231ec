//! Minimal reproducer of a lavapipe (Mesa 22.3) host-memory leak, in raw ash, independent of
//! horde: a compute shader whose branch tests a value from a uniform buffer. Each time the
//! descriptor set with that buffer is bound and a dispatch runs, lavapipe "inlines" the value
//! (lvp_execute.c, update_inline_shader_state): it clones the shader's NIR, folds the value in,
//! compiles a new shader state and binds it, and never frees it. The same shader reading the
//! same value from a storage buffer is not inlined and does not grow.
//!
//! Run: `cargo run --release --example lvp_inline_leak [ITERATIONS]` (default 2000). It prints
//! the resident-memory growth per iteration for the storage-buffer entry point, then for the
//! uniform-buffer one. On Mesa 22.3.6 llvmpipe: ~0 B and ~100+ KiB per iteration.

use ash::vk;
use std::ffi::CStr;

const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lvp_inline_leak.spv"));

fn rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok()).unwrap_or(0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let iterations: u64 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    // SAFETY: every handle below is created from the ones before it and destroyed at the end,
    // in reverse order, after the queue is idle; create infos point to live locals.
    unsafe {
        let entry = ash::Entry::load()?;
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let instance = entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None)?;
        let pd = *instance.enumerate_physical_devices()?.first().ok_or("no Vulkan device")?;
        let props = instance.get_physical_device_properties(pd);
        let name = CStr::from_ptr(props.device_name.as_ptr()).to_string_lossy().into_owned();
        let family = instance
            .get_physical_device_queue_family_properties(pd)
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .ok_or("no compute queue")? as u32;
        let prio = [1.0];
        let qci = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&prio)];
        let device = instance.create_device(pd, &vk::DeviceCreateInfo::default().queue_create_infos(&qci), None)?;
        let queue = device.get_device_queue(family, 0);

        // One host-visible buffer serves as params (uniform and storage) and data.
        let usage = vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        let buffer = device.create_buffer(&vk::BufferCreateInfo::default().size(65536).usage(usage), None)?;
        let req = device.get_buffer_memory_requirements(buffer);
        let mem_props = instance.get_physical_device_memory_properties(pd);
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let type_index = (0..mem_props.memory_type_count)
            .find(|&i| {
                req.memory_type_bits & (1 << i) != 0 && mem_props.memory_types[i as usize].property_flags.contains(host)
            })
            .ok_or("no host-visible memory")?;
        let memory = device.allocate_memory(
            &vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(type_index),
            None,
        )?;
        device.bind_buffer_memory(buffer, memory, 0)?;
        let map = device.map_memory(memory, 0, req.size, vk::MemoryMapFlags::empty())? as *mut u32;
        std::ptr::write_bytes(map, 0, 65536 / 4);
        *map.add(1) = 1.0f32.to_bits(); // params: mode 0, scale 1.0

        let t = vk::DescriptorType::STORAGE_BUFFER;
        let binding = |b: u32, ty| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
        };
        let bindings = [binding(0, vk::DescriptorType::UNIFORM_BUFFER), binding(1, t), binding(2, t)];
        let set_layout = device
            .create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)?;
        let layouts = [set_layout];
        let layout =
            device.create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts), None)?;
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 },
            vk::DescriptorPoolSize { ty: t, descriptor_count: 2 },
        ];
        let pool = device
            .create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)?;
        let set = device.allocate_descriptor_sets(
            &vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts),
        )?[0];
        let params = [vk::DescriptorBufferInfo::default().buffer(buffer).offset(0).range(256)];
        let data = [vk::DescriptorBufferInfo::default().buffer(buffer).offset(256).range(64 * 4)];
        let writes =
            [(0, vk::DescriptorType::UNIFORM_BUFFER, &params), (1, t, &data), (2, t, &params)].map(|(b, ty, info)| {
                vk::WriteDescriptorSet::default().dst_set(set).dst_binding(b).descriptor_type(ty).buffer_info(info)
            });
        device.update_descriptor_sets(&writes, &[]);

        let words: Vec<u32> = SPIRV.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let module = device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)?;
        let pipeline = |entry: &CStr| {
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(entry);
            let ci = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
            device.create_compute_pipelines(vk::PipelineCache::null(), &ci, None).map(|p| p[0]).map_err(|e| e.1)
        };
        let (with_storage, with_uniform) = (pipeline(c"with_storage")?, pipeline(c"with_uniform")?);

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
        println!("{name}, {iterations} iterations of: bind pipeline, bind set, dispatch, submit, wait");
        for (label, p) in [("storage-buffer branch", with_storage), ("uniform-buffer branch", with_uniform)] {
            let mut start = 0;
            for i in 0..iterations {
                if i == iterations / 10 {
                    start = rss_kib(); // after a warm-up tenth
                }
                device.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
                device.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())?;
                device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, p);
                device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, layout, 0, &[set], &[]);
                device.cmd_dispatch(cmd, 1, 1, 1);
                device.end_command_buffer(cmd)?;
                let cmds = [cmd];
                device.queue_submit(queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], fence)?;
                device.wait_for_fences(&[fence], true, u64::MAX)?;
                device.reset_fences(&[fence])?;
            }
            let grown = rss_kib().saturating_sub(start) as f64;
            let per = grown * 1024.0 / (iterations - iterations / 10) as f64;
            println!("{label}: resident memory +{:.1} MiB, {per:.0} bytes per iteration", grown / 1024.0);
        }
        device.device_wait_idle()?;
        device.destroy_fence(fence, None);
        device.destroy_command_pool(cmd_pool, None);
        device.destroy_pipeline(with_storage, None);
        device.destroy_pipeline(with_uniform, None);
        device.destroy_shader_module(module, None);
        device.destroy_descriptor_pool(pool, None);
        device.destroy_pipeline_layout(layout, None);
        device.destroy_descriptor_set_layout(set_layout, None);
        device.unmap_memory(memory);
        device.destroy_buffer(buffer, None);
        device.free_memory(memory, None);
        device.destroy_device(None);
        instance.destroy_instance(None);
    }
    Ok(())
}
