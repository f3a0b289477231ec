//! Instance, physical device choice, logical device, queue, allocator and the validation
//! messenger.

use super::{GpuError, Result, VkContext};
use ash::{ext::debug_utils, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use gpu_allocator::{AllocationSizes, AllocatorDebugSettings};
use std::ffi::{c_void, CStr};
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Case-insensitive substring of the device name; `None`: `HORDE_DEVICE`, else the best.
    pub device: Option<String>,
    /// Turn on VK_LAYER_KHRONOS_validation (when installed) and collect its messages.
    pub validate: bool,
    /// Test hook: behave as if the device's maxStorageBufferRange were this many bytes (only
    /// ever lower than the real one), so that buffer chunking runs on small scenes.
    /// `HORDE_MAX_STORAGE_BUFFER_RANGE` sets it from the environment.
    pub storage_range_override: Option<u64>,
}

impl ContextOptions {
    /// Validation on in debug builds and tests, or when `HORDE_VALIDATE=1`.
    pub fn from_env(device: Option<String>, validate_flag: bool) -> Self {
        let env = std::env::var("HORDE_VALIDATE").map(|v| v != "0").unwrap_or(false);
        ContextOptions {
            device: device.or_else(|| std::env::var("HORDE_DEVICE").ok().filter(|s| !s.is_empty())),
            validate: validate_flag || env || cfg!(debug_assertions),
            storage_range_override: std::env::var("HORDE_MAX_STORAGE_BUFFER_RANGE").ok().and_then(|v| v.parse().ok()),
        }
    }
}

/// What the benchmark and `horde devices` print about a device.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    pub name: String,
    pub device_type: String,
    pub driver_name: String,
    pub driver_info: String,
    pub driver_version: u32,
    pub api_version: String,
    pub vendor_id: u32,
    pub device_id: u32,
}

/// The device limits that bound horde's buffers, descriptors and dispatches.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct DeviceLimits {
    /// maxStorageBufferRange: the largest storage-buffer binding, bytes.
    pub max_storage_buffer_range: u64,
    /// maxUniformBufferRange, bytes.
    pub max_uniform_buffer_range: u64,
    /// maxMemoryAllocationSize (Vulkan 1.1), bytes: the largest single allocation.
    pub max_memory_allocation_size: u64,
    /// maxComputeWorkGroupCount, per dimension.
    pub max_compute_work_group_count: [u32; 3],
    /// maxDrawIndirectCount (horde issues one draw per indirect command, so 1 suffices).
    pub max_draw_indirect_count: u32,
    /// minStorageBufferOffsetAlignment, bytes.
    pub min_storage_buffer_offset_alignment: u64,
    /// maxImageDimension2D, texels (impostor atlases are single 2-D images).
    pub max_image_dimension_2d: u32,
    /// Set when a test lowered maxStorageBufferRange ([`ContextOptions::storage_range_override`]).
    pub storage_range_overridden: bool,
}

impl DeviceLimits {
    /// The largest buffer horde binds as one storage descriptor: within both
    /// maxStorageBufferRange and maxMemoryAllocationSize (every such buffer is its own
    /// allocation), rounded down to 256 bytes.
    pub fn storage_buffer_bytes(&self) -> u64 {
        self.max_storage_buffer_range.min(self.max_memory_allocation_size) / 256 * 256
    }

    fn query(instance: &ash::Instance, pd: vk::PhysicalDevice, override_range: Option<u64>) -> DeviceLimits {
        let mut m3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut m3);
        // SAFETY: valid physical device; Vulkan 1.1+ core query.
        unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
        let l = props2.properties.limits;
        let real = l.max_storage_buffer_range as u64;
        let range = override_range.map(|o| o.clamp(4096, real)).unwrap_or(real);
        DeviceLimits {
            max_storage_buffer_range: range,
            max_uniform_buffer_range: l.max_uniform_buffer_range as u64,
            max_memory_allocation_size: m3.max_memory_allocation_size,
            max_compute_work_group_count: l.max_compute_work_group_count,
            max_draw_indirect_count: l.max_draw_indirect_count,
            min_storage_buffer_offset_alignment: l.min_storage_buffer_offset_alignment,
            max_image_dimension_2d: l.max_image_dimension2_d,
            storage_range_overridden: range != real,
        }
    }
}

/// The limits of a physical device, as [`Context`] would use them (for `horde devices --verbose`).
pub fn device_limits(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DeviceLimits {
    DeviceLimits::query(instance, pd, None)
}

/// Messages from the validation layer, kept for [`Context::finish`] and printed as they come.
#[derive(Default)]
pub struct ValidationLog {
    pub messages: Mutex<Vec<String>>,
}

pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    debug: Option<(debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    validation: Box<ValidationLog>,
    pub validation_enabled: bool,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f64,
    pub limits: vk::PhysicalDeviceLimits,
    /// The limits horde sizes its buffers and dispatches by (queried at device creation).
    pub device_limits: DeviceLimits,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    pub command_pool: Mutex<vk::CommandPool>,
    /// Test hook: the allocation with this number (1-based, counted over the context's
    /// life, buffers and images) fails as if the device were out of memory; 0: none.
    pub fail_allocation_at: std::sync::atomic::AtomicU64,
    allocations_made: std::sync::atomic::AtomicU64,
    /// The device (with its pool and allocator) is destroyed; the instance and messenger not yet.
    device_released: bool,
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the boxed ValidationLog that
    // outlives the messenger (destroyed before the box in Drop).
    let msg = unsafe {
        let d = &*data;
        if d.p_message.is_null() {
            "(no message)".to_string()
        } else {
            CStr::from_ptr(d.p_message).to_string_lossy().into_owned()
        }
    };
    let log = unsafe { &*(user as *const ValidationLog) };
    eprintln!("vulkan validation [{severity:?}]: {msg}");
    if let Ok(mut m) = log.messages.lock() {
        m.push(msg);
    }
    vk::FALSE
}

fn layer_available(entry: &ash::Entry) -> bool {
    // SAFETY: plain enumeration call on a loaded entry.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }.unwrap_or_default();
    layers.iter().any(|l| l.layer_name_as_c_str().map(|n| n == VALIDATION_LAYER).unwrap_or(false))
}

fn create_instance(entry: &ash::Entry, validate: bool) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"horde")
        .application_version(1)
        .engine_name(c"horde")
        .api_version(vk::API_VERSION_1_3);
    let layers = [VALIDATION_LAYER.as_ptr()];
    let exts = [debug_utils::NAME.as_ptr()];
    let mut ci = vk::InstanceCreateInfo::default().application_info(&app);
    if validate {
        ci = ci.enabled_layer_names(&layers).enabled_extension_names(&exts);
    }
    // SAFETY: create info points to live locals.
    unsafe { entry.create_instance(&ci, None) }.what("vkCreateInstance")
}

fn device_type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

fn describe(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: valid physical device from enumerate; Vulkan 1.1+ core query.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let p = props2.properties;
    let v = p.api_version;
    DeviceInfo {
        name: p.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        device_type: device_type_name(p.device_type).into(),
        driver_name: driver.driver_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        driver_info: driver.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        driver_version: p.driver_version,
        api_version: format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v)),
        vendor_id: p.vendor_id,
        device_id: p.device_id,
    }
}

/// A queue family with graphics + compute and valid timestamps.
fn pick_queue_family(instance: &ash::Instance, pd: vk::PhysicalDevice) -> Option<u32> {
    // SAFETY: valid physical device.
    let fams = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    fams.iter()
        .position(|f| {
            f.queue_flags.contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE) && f.timestamp_valid_bits > 0
        })
        .map(|i| i as u32)
}

fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    }
}

/// Every physical device with its description, whether it qualifies, and its queue family.
pub fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo, Option<u32>)>> {
    // SAFETY: live instance.
    let pds = unsafe { instance.enumerate_physical_devices() }.what("vkEnumeratePhysicalDevices")?;
    Ok(pds
        .into_iter()
        .map(|pd| {
            let info = describe(instance, pd);
            // SAFETY: valid physical device.
            let api = unsafe { instance.get_physical_device_properties(pd) }.api_version;
            let ok = vk::api_version_major(api) > 1 || vk::api_version_minor(api) >= 3;
            let q = if ok { pick_queue_family(instance, pd) } else { None };
            (pd, info, q)
        })
        .collect())
}

fn choose_device(instance: &ash::Instance, wanted: Option<&str>) -> Result<(vk::PhysicalDevice, DeviceInfo, u32)> {
    let all = enumerate(instance)?;
    let names = all.iter().map(|(_, i, _)| i.name.clone()).collect::<Vec<_>>().join(", ");
    let mut ok: Vec<_> = all.into_iter().filter_map(|(pd, i, q)| q.map(|q| (pd, i, q))).collect();
    if let Some(w) = wanted {
        let lw = w.to_lowercase();
        ok.retain(|(_, i, _)| i.name.to_lowercase().contains(&lw));
        if ok.is_empty() {
            return Err(GpuError::NoDevice {
                wanted: w.to_string(),
                available: if names.is_empty() { "none".into() } else { names },
            });
        }
    }
    ok.sort_by_key(|(pd, _, _)| {
        // SAFETY: valid physical device.
        type_rank(unsafe { instance.get_physical_device_properties(*pd) }.device_type)
    });
    ok.into_iter().next().ok_or(GpuError::NoSuitableDevice(if names.is_empty() { "none".into() } else { names }))
}

/// Every Vulkan device with its limits, what horde reads of it, and its usable queue family
/// (`None`: horde cannot use it), from an instance made for the purpose and destroyed after.
pub fn list_devices() -> Result<Vec<(DeviceLimits, DeviceInfo, Option<u32>)>> {
    let entry = load_entry()?;
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
    // SAFETY: loaded entry; the instance is destroyed below.
    let instance = unsafe { entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None) }
        .what("vkCreateInstance")?;
    let list = enumerate(&instance)
        .map(|l| l.into_iter().map(|(pd, d, q)| (device_limits(&instance, pd), d, q)).collect::<Vec<_>>());
    // SAFETY: nothing else was created from the instance.
    unsafe { instance.destroy_instance(None) };
    list
}

pub fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system Vulkan loader; no other Vulkan calls are in flight.
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))
}

impl Context {
    pub fn new(opts: &ContextOptions) -> Result<Arc<Context>> {
        let entry = load_entry()?;
        let validate = opts.validate && layer_available(&entry);
        if opts.validate && !validate {
            log::warn!("validation requested but VK_LAYER_KHRONOS_validation is not installed");
        }
        let instance = create_instance(&entry, validate)?;
        let validation = Box::<ValidationLog>::default();
        let debug = if validate { Some(create_messenger(&entry, &instance, &validation)?) } else { None };
        let (physical, info, queue_family) = match choose_device(&instance, opts.device.as_deref()) {
            Ok(x) => x,
            Err(e) => {
                // SAFETY: nothing created from the instance is alive except the messenger.
                unsafe {
                    if let Some((du, m)) = &debug {
                        du.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                return Err(e);
            }
        };
        let device = create_device(&instance, physical, queue_family)?;
        // SAFETY: family/index requested at device creation.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        // SAFETY: valid physical device.
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let device_limits = DeviceLimits::query(&instance, physical, opts.storage_range_override);
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: {
                let mut d = AllocatorDebugSettings::default();
                d.log_leaks_on_shutdown = true;
                d
            },
            buffer_device_address: false,
            allocation_sizes: AllocationSizes::default(),
        })
        .map_err(|e| GpuError::Alloc { name: "allocator".into(), bytes: 0, msg: e.to_string() })?;
        let pool_ci = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: live device.
        let command_pool = unsafe { device.create_command_pool(&pool_ci, None) }.what("vkCreateCommandPool")?;
        Ok(Arc::new(Context {
            entry,
            instance,
            debug,
            validation,
            validation_enabled: validate,
            physical,
            device,
            queue,
            queue_family,
            info,
            timestamp_period: props.limits.timestamp_period as f64,
            limits: props.limits,
            device_limits,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool: Mutex::new(command_pool),
            fail_allocation_at: std::sync::atomic::AtomicU64::new(0),
            allocations_made: std::sync::atomic::AtomicU64::new(0),
            device_released: false,
        }))
    }

    /// Count one allocation; Err when the test hook says this one must fail.
    pub(crate) fn count_allocation(&self, name: &str, bytes: u64) -> Result<()> {
        use std::sync::atomic::Ordering::SeqCst;
        let n = self.allocations_made.fetch_add(1, SeqCst) + 1;
        if self.fail_allocation_at.load(SeqCst) == n {
            return Err(GpuError::Alloc {
                name: name.into(),
                bytes,
                msg: format!("out of device memory (test hook: allocation {n} refused)"),
            });
        }
        Ok(())
    }

    /// Allocations made so far (buffers and images), and from now on fail the `n`-th one
    /// counted from here (0: none). For `stress memory`.
    pub fn fail_allocation_after(&self, n: u64) -> u64 {
        use std::sync::atomic::Ordering::SeqCst;
        let made = self.allocations_made.load(SeqCst);
        self.fail_allocation_at.store(if n == 0 { 0 } else { made + n }, SeqCst);
        made
    }

    /// Live allocations in gpu-allocator (0 after everything was freed).
    pub fn live_allocations(&self) -> usize {
        self.allocator().generate_report().allocations.len()
    }

    pub fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Size in bytes of the largest device-local memory heap (on lavapipe: system memory).
    pub fn device_local_heap(&self) -> u64 {
        // SAFETY: valid physical device.
        let mp = unsafe { self.instance.get_physical_device_memory_properties(self.physical) };
        mp.memory_heaps[..mp.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0)
    }

    /// Validation messages so far.
    pub fn validation_messages(&self) -> Vec<String> {
        self.validation.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    /// Clean shutdown. Fails when a resource still holds the context, when gpu-allocator
    /// reports live allocations (a leak), or when the validation layer reported anything.
    pub fn finish(ctx: Arc<Context>) -> Result<()> {
        let ctx = Arc::try_unwrap(ctx).map_err(|a| {
            GpuError::Shutdown(format!(
                "{} owners of the Vulkan context are still alive at shutdown (leaked resources)",
                Arc::strong_count(&a) - 1
            ))
        })?;
        let mut ctx = ctx;
        let report = ctx.allocator().generate_report();
        // Destroy the device while the messenger still listens: objects left alive are
        // reported by the layer at vkDestroyDevice, and must fail this too.
        ctx.release_device();
        let messages = ctx.validation_messages();
        let mut problems = Vec::new();
        if !report.allocations.is_empty() {
            let names: Vec<_> = report.allocations.iter().map(|a| format!("{} ({} bytes)", a.name, a.size)).collect();
            problems.push(format!("gpu-allocator leak report: {} live allocations: {}", names.len(), names.join(", ")));
        }
        if !messages.is_empty() {
            problems.push(format!("{} validation messages, first: {}", messages.len(), messages[0]));
        }
        drop(ctx);
        if problems.is_empty() {
            Ok(())
        } else {
            Err(GpuError::Shutdown(problems.join("; ")))
        }
    }

    /// Record commands into a fresh command buffer, submit, and wait for completion.
    pub fn one_shot(&self, what: &str, record: impl FnOnce(vk::CommandBuffer)) -> Result<()> {
        let pool = self.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        let ai = vk::CommandBufferAllocateInfo::default().command_pool(*pool).command_buffer_count(1);
        // SAFETY: pool is externally synchronised by the mutex we hold.
        let cmd = unsafe { self.device.allocate_command_buffers(&ai) }.what(what)?[0];
        let result = (|| {
            let bi = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            // SAFETY: freshly allocated command buffer.
            unsafe { self.device.begin_command_buffer(cmd, &bi) }.what(what)?;
            record(cmd);
            // SAFETY: recording finished above.
            unsafe { self.device.end_command_buffer(cmd) }.what(what)?;
            self.submit_and_wait(cmd, what)
        })();
        // SAFETY: the command buffer is no longer executing (waited above, or never submitted).
        unsafe { self.device.free_command_buffers(*pool, &[cmd]) };
        result
    }

    /// Submit one command buffer and block until it has executed.
    pub fn submit_and_wait(&self, cmd: vk::CommandBuffer, what: &str) -> Result<()> {
        // SAFETY: live device; fence destroyed below after the wait.
        unsafe {
            let fence = self.device.create_fence(&vk::FenceCreateInfo::default(), None).what(what)?;
            let cmds = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            let r = self
                .device
                .queue_submit(self.queue, &[submit], fence)
                .what(format!("{what}: vkQueueSubmit"))
                .and_then(|_| self.device.wait_for_fences(&[fence], true, u64::MAX).what(format!("{what}: wait")));
            self.device.destroy_fence(fence, None);
            r
        }
    }

    pub fn wait_idle(&self) {
        // SAFETY: live device.
        let _ = unsafe { self.device.device_wait_idle() };
    }
}

fn create_messenger(
    entry: &ash::Entry,
    instance: &ash::Instance,
    log: &ValidationLog,
) -> Result<(debug_utils::Instance, vk::DebugUtilsMessengerEXT)> {
    let du = debug_utils::Instance::new(entry, instance);
    let ci = vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_validation_message))
        .user_data(log as *const ValidationLog as *mut c_void);
    // SAFETY: `log` is boxed by the caller and outlives the messenger.
    let m = unsafe { du.create_debug_utils_messenger(&ci, None) }.what("vkCreateDebugUtilsMessengerEXT")?;
    Ok((du, m))
}

fn create_device(instance: &ash::Instance, pd: vk::PhysicalDevice, family: u32) -> Result<ash::Device> {
    let prio = [1.0f32];
    let qci = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&prio)];
    let mut f13 = vk::PhysicalDeviceVulkan13Features::default().dynamic_rendering(true).synchronization2(true);
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default().host_query_reset(true);
    let features = vk::PhysicalDeviceFeatures::default();
    let ci = vk::DeviceCreateInfo::default()
        .queue_create_infos(&qci)
        .enabled_features(&features)
        .push_next(&mut f13)
        .push_next(&mut f12);
    // SAFETY: create info points to live locals; the features are core in Vulkan 1.3.
    unsafe { instance.create_device(pd, &ci, None) }.what("vkCreateDevice")
}

impl Context {
    /// Destroy the command pool, the allocator and the device (once).
    fn release_device(&mut self) {
        if self.device_released {
            return;
        }
        self.device_released = true;
        // SAFETY: every resource holds an Arc to us, so none is alive now; destroy in reverse
        // creation order, the allocator before the device.
        unsafe {
            let _ = self.device.device_wait_idle();
            let pool = *self.command_pool.get_mut().unwrap_or_else(|p| p.into_inner());
            self.device.destroy_command_pool(pool, None);
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
        }
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        self.release_device();
        // SAFETY: the device is gone; the messenger and the instance go last.
        unsafe {
            if let Some((du, m)) = &self.debug {
                du.destroy_debug_utils_messenger(*m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
