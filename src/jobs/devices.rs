//! `horde devices`: every Vulkan device with its driver, and whether horde can use it.

use crate::error::Result;
use crate::gpu::context::list_devices;

pub fn run(verbose: bool) -> Result<()> {
    let list = list_devices()?;
    if list.is_empty() {
        println!("no Vulkan devices (run tools/setup-vulkan.sh to install lavapipe)");
    }
    for (i, (limits, d, q)) in list.iter().enumerate() {
        let usable =
            if q.is_some() { "usable" } else { "not usable (needs Vulkan 1.3, graphics+compute queue, timestamps)" };
        println!(
            "{i}: {} [{}] Vulkan {} driver {} ({}) - {usable}",
            d.name, d.device_type, d.api_version, d.driver_name, d.driver_info
        );
        if verbose {
            let l = limits;
            let mib = |b: u64| b as f64 / 1048576.0;
            println!(
                "   maxStorageBufferRange      {:>14} bytes ({:.0} MiB)",
                l.max_storage_buffer_range,
                mib(l.max_storage_buffer_range)
            );
            println!("   maxUniformBufferRange      {:>14} bytes", l.max_uniform_buffer_range);
            println!(
                "   maxMemoryAllocationSize    {:>14} bytes ({:.0} MiB)",
                l.max_memory_allocation_size,
                mib(l.max_memory_allocation_size)
            );
            let w = l.max_compute_work_group_count;
            println!("   maxComputeWorkGroupCount   {} x {} x {}", w[0], w[1], w[2]);
            println!(
                "   maxDrawIndirectCount       {:>14} (horde issues 1 draw per indirect command)",
                l.max_draw_indirect_count
            );
            println!("   minStorageBufferOffsetAlignment {:>9} bytes", l.min_storage_buffer_offset_alignment);
            let c = l.storage_buffer_bytes();
            println!(
                "   horde's largest storage buffer (crowds are split into chunks within it): {c} bytes ({:.0} MiB)",
                mib(c)
            );
        }
    }
    Ok(())
}
