//! Vulkan core: instance, device, memory, buffers, images, pipelines, timestamps.
//! Nothing in here knows about animation.
//!
//! Ownership: one [`Context`] per process, shared as `Arc<Context>`; every resource keeps an
//! `Arc` to it and frees itself on drop. [`Context::finish`] is the only clean shutdown: it
//! fails if any resource is still alive, if gpu-allocator still holds an allocation, or if the
//! validation layer said anything.

pub mod buffer;
pub(crate) mod commands;
pub mod context;
pub mod image;
pub mod pipeline;
pub mod table;
pub mod timestamps;

pub use buffer::Buffer;
pub(crate) use commands::FrameCommands;
pub use context::{Context, ContextOptions, DeviceInfo, DeviceLimits};
pub use image::Image;
pub use table::Table;
pub use timestamps::Timestamps;

use ash::vk;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("cannot load the Vulkan loader (libvulkan.so.1): {0}; run tools/setup-vulkan.sh")]
    Loader(String),
    #[error("{what}: {result}")]
    Vk { what: String, result: vk::Result },
    #[error("no Vulkan 1.3 device matches '{wanted}'; devices: {available}")]
    NoDevice { wanted: String, available: String },
    #[error("no Vulkan 1.3 device with a graphics+compute queue and timestamps found (devices: {0}); run tools/setup-vulkan.sh")]
    NoSuitableDevice(String),
    #[error("allocating '{name}' ({bytes} bytes): {msg}")]
    Alloc { name: String, bytes: u64, msg: String },
    #[error("{0}")]
    Shutdown(String),
    /// A scene or asset that no split into chunks can fit within a device limit; the message
    /// names the limit.
    #[error("{0}")]
    Limit(String),
}

pub type Result<T> = std::result::Result<T, GpuError>;

/// Attach a description to a `vk::Result`.
pub(crate) trait VkContext<T> {
    fn what(self, what: impl Into<String>) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn what(self, what: impl Into<String>) -> Result<T> {
        self.map_err(|result| GpuError::Vk { what: what.into(), result })
    }
}

/// Split a 1-D count of workgroups into a grid within the 65,535-per-dimension limit.
/// Shaders recover the linear index as `gid.x + gid.y * num_workgroups.x * WORKGROUP`.
pub fn grid_for(invocations: u64, workgroup: u32) -> [u32; 3] {
    let groups = invocations.div_ceil(workgroup as u64).max(1);
    let x = groups.min(65_535);
    let y = groups.div_ceil(x);
    [x as u32, y as u32, 1]
}
