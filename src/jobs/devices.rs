//! `horde devices`: every Vulkan device with its driver, and whether horde can use it.

use crate::error::Result;
use crate::gpu::context::{enumerate, load_entry};
use crate::gpu::GpuError;
use ash::vk;

pub fn run() -> Result<()> {
    let entry = load_entry()?;
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
    // SAFETY: loaded entry; the instance is destroyed below.
    let instance = unsafe { entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None) }
        .map_err(|result| GpuError::Vk { what: "vkCreateInstance".into(), result })?;
    let list = enumerate(&instance);
    // SAFETY: nothing else was created from the instance.
    unsafe { instance.destroy_instance(None) };
    let list = list?;
    if list.is_empty() {
        println!("no Vulkan devices (run tools/setup-vulkan.sh to install lavapipe)");
    }
    for (i, (_, d, q)) in list.iter().enumerate() {
        let usable =
            if q.is_some() { "usable" } else { "not usable (needs Vulkan 1.3, graphics+compute queue, timestamps)" };
        println!(
            "{i}: {} [{}] Vulkan {} driver {} ({}) - {usable}",
            d.name, d.device_type, d.api_version, d.driver_name, d.driver_info
        );
    }
    Ok(())
}
