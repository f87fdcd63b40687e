//! The GPU context on wgpu over Vulkan (feature `gpu`): adapter, device, queue, buffers,
//! timestamps; every wgpu error turned into a [`GpuError`] and every wait bounded.

use super::{Device, GpuError, TrafficCounter, WAIT_TIMEOUT};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

/// The adapter's kind (wgpu's: discrete, integrated, virtual, CPU, other).
pub use wgpu::DeviceType as AdapterType;

/// [`Device::Auto`] resolved: the GPU when [`probe`] finds a hardware adapter, else the CPU and
/// why.
pub(super) fn auto() -> Result<(Device, Option<String>), GpuError> {
    // The adapter is looked at before any device is opened: a software driver's device
    // reserves hundreds of MB of address space that a CPU run under a memory limit needs.
    match probe() {
        Ok(info) if info.device_type != wgpu::DeviceType::Cpu => {
            context().map(|_| (Device::Gpu, None))
        }
        Ok(info) => Ok((
            Device::Cpu,
            Some(format!(
                "running on the CPU: the only GPU adapter is {} ({:?}, {:?}), a software rasteriser (--device gpu uses it)",
                info.name, info.backend, info.device_type
            )),
        )),
        Err(e) => Ok((Device::Cpu, Some(format!("running on the CPU: {e}")))),
    }
}

/// The GPU: adapter, device, queue, and what the adapter offers.
pub struct Context {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// Timestamp queries are available (GPU times measured by the GPU itself).
    pub timestamps: bool,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// The first error wgpu reported outside an error scope (a lost device, say).
    uncaptured: Arc<Mutex<Option<GpuError>>>,
}

/// Mesa's Vulkan drivers print `error: XDG_RUNTIME_DIR is invalid or not set in the
/// environment.` on the standard error stream, twice, when that variable is unset (under Slurm,
/// cron, a CI runner, a plain ssh shell), in words that look like catoptric's own errors. Where
/// it is unset, it is set for this process to a private folder of its own (mode 0700, under the
/// temporary folder) before the driver loads, so the driver has nothing to say.
fn quiet_runtime_dir() {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt};
        static ONCE: OnceLock<()> = OnceLock::new();
        ONCE.get_or_init(|| {
            if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| !d.is_empty()) {
                return;
            }
            // SAFETY: getuid has no preconditions and cannot fail.
            let uid = unsafe { libc::getuid() };
            let dir = std::env::temp_dir().join(format!("catoptric-runtime-{uid}"));
            // Made now, or left by an earlier run of the same user.
            let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
            let ours = std::fs::metadata(&dir).is_ok_and(|m| m.is_dir() && m.uid() == uid);
            if ours {
                std::env::set_var("XDG_RUNTIME_DIR", &dir);
            }
        });
    }
}

fn instance() -> wgpu::Instance {
    quiet_runtime_dir();
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        flags: wgpu::InstanceFlags::empty(),
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

fn adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter, GpuError> {
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|_| GpuError::NoAdapter)
}

/// The adapter [`context`] would open, without opening a device (once per process; the
/// instance is dropped after).
pub fn probe() -> Result<wgpu::AdapterInfo, GpuError> {
    static PROBE: OnceLock<Result<wgpu::AdapterInfo, GpuError>> = OnceLock::new();
    PROBE
        .get_or_init(|| crate::budget::noting_driver(|| adapter(&instance()).map(|a| a.get_info())))
        .clone()
}

/// The process's GPU context, created on first use (creating a device takes a while; every
/// renderer and benchmark shares one).
pub fn context() -> Result<&'static Context, GpuError> {
    static CONTEXT: OnceLock<Result<Context, GpuError>> = OnceLock::new();
    CONTEXT
        .get_or_init(|| crate::budget::noting_driver(Context::new))
        .as_ref()
        .map_err(Clone::clone)
}

pub(crate) fn from_wgpu(e: wgpu::Error) -> GpuError {
    match e {
        wgpu::Error::OutOfMemory { source } => GpuError::OutOfMemory(source.to_string()),
        other => GpuError::Other(other.to_string()),
    }
}

impl Context {
    /// Finds a Vulkan adapter (a discrete or integrated GPU before a CPU one) and opens a device
    /// with timestamp queries where the adapter has them.
    pub fn new() -> Result<Self, GpuError> {
        let adapter = adapter(&instance())?;
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = wgpu::Features::empty();
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("catoptric"),
            required_features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::RequestDevice {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        let uncaptured = Arc::new(Mutex::new(None));
        let record = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            let mut slot = record.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(from_wgpu(error));
            }
        }));
        let lost = uncaptured.clone();
        device.set_device_lost_callback(move |_, message| {
            let mut slot = lost.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(GpuError::DeviceLost(message));
            }
        });
        let timestamp_period = queue.get_timestamp_period();
        Ok(Self {
            device,
            queue,
            adapter: info,
            limits,
            timestamps,
            timestamp_period,
            uncaptured,
        })
    }

    /// The adapter as the report names it: "name (backend, device type)".
    pub fn adapter_name(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter.name, self.adapter.backend, self.adapter.device_type
        )
    }

    /// Writes `data` into `buffer` (from its start) through the queue, counted in `traffic`.
    pub(crate) fn write(&self, traffic: &TrafficCounter, buffer: &wgpu::Buffer, data: &[u8]) {
        self.write_at(traffic, buffer, 0, data);
    }

    /// Writes `data` into `buffer` at byte `offset` (a multiple of 4) through the queue,
    /// counted in `traffic`.
    pub(crate) fn write_at(
        &self,
        traffic: &TrafficCounter,
        buffer: &wgpu::Buffer,
        offset: u64,
        data: &[u8],
    ) {
        traffic.add(0, data.len() as u64, 0);
        self.queue.write_buffer(buffer, offset, data);
    }

    /// Submits one command buffer to the queue, counted in `traffic`.
    pub(crate) fn submit(&self, traffic: &TrafficCounter, commands: wgpu::CommandBuffer) {
        traffic.add(1, 0, 0);
        self.queue.submit([commands]);
    }

    /// Waits for all submitted work, within [`WAIT_TIMEOUT`]; then reports any error wgpu
    /// raised meanwhile.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(WAIT_TIMEOUT),
            })
            .map_err(|e| match e {
                wgpu::PollError::Timeout => GpuError::Timeout(WAIT_TIMEOUT),
                other => GpuError::Other(other.to_string()),
            })?;
        self.take_error()
    }

    /// The first error wgpu reported outside a scope, if any (then cleared).
    pub fn take_error(&self) -> Result<(), GpuError> {
        let mut slot = self.uncaptured.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// A program's shader module (WGSL `source`), the bind group layout of its `bindings`
    /// (binding `i` of type `bindings[i]`, seen by `stages`) and the pipeline layout over it,
    /// each labelled `label`. Errors surface in the caller's validation scope.
    pub(crate) fn program(
        &self,
        label: &str,
        source: &str,
        stages: wgpu::ShaderStages,
        bindings: &[wgpu::BindingType],
    ) -> (
        wgpu::ShaderModule,
        wgpu::BindGroupLayout,
        wgpu::PipelineLayout,
    ) {
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let entries: Vec<_> = (0u32..)
            .zip(bindings)
            .map(|(binding, &ty)| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: stages,
                ty,
                count: None,
            })
            .collect();
        let layout = self
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            });
        let pipeline_layout = self
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
        (module, layout, pipeline_layout)
    }

    /// A bind group of `layout` with `buffers[i]` (whole) at binding `i`.
    pub(crate) fn bind_group(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let entries: Vec<_> = (0u32..)
            .zip(buffers)
            .map(|(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// A storage buffer of `bytes`, refused with [`GpuError::TooLarge`] above the adapter's
    /// binding limit and with [`GpuError::OutOfMemory`] when the allocation fails.
    pub fn buffer(
        &self,
        what: &str,
        bytes: u64,
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer, GpuError> {
        let limit = if usage.contains(wgpu::BufferUsages::STORAGE) {
            self.limits
                .max_storage_buffer_binding_size
                .min(self.limits.max_buffer_size)
        } else {
            self.limits.max_buffer_size
        };
        if bytes > limit {
            return Err(GpuError::TooLarge {
                what: what.into(),
                bytes,
                limit,
            });
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(what),
            size: bytes.max(16),
            usage,
            mapped_at_creation: false,
        });
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(from_wgpu(e)),
            None => Ok(buffer),
        }
    }

    /// Reads `buffer` (MAP_READ) back into host memory, counted in `traffic`.
    pub fn read(
        &self,
        traffic: &TrafficCounter,
        buffer: &wgpu::Buffer,
    ) -> Result<Vec<u8>, GpuError> {
        self.read_part(traffic, buffer, buffer.size())
    }

    /// Reads the first `bytes` of `buffer` (MAP_READ) back into host memory, counted in
    /// `traffic`.
    pub fn read_part(
        &self,
        traffic: &TrafficCounter,
        buffer: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(GpuError::Other(format!("mapping a buffer: {e}"))),
            Err(_) => return Err(GpuError::Timeout(WAIT_TIMEOUT)),
        }
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Other(format!("mapping a buffer: {e}")))?
            .to_vec();
        buffer.unmap();
        traffic.add(0, 0, bytes.len() as u64);
        Ok(bytes)
    }
}

/// A pass's begin and end timestamps, where the adapter has timestamp queries.
pub(crate) struct Timestamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
}

impl Timestamps {
    /// `None` where the adapter has no timestamp queries.
    pub(crate) fn new(ctx: &Context) -> Result<Option<Self>, GpuError> {
        if !ctx.timestamps {
            return Ok(None);
        }
        use wgpu::BufferUsages as U;
        Ok(Some(Self {
            set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolve: ctx.buffer("timestamps", 16, U::QUERY_RESOLVE | U::COPY_SRC)?,
            read: ctx.buffer("timestamps read-back", 16, U::MAP_READ | U::COPY_DST)?,
        }))
    }

    pub(crate) fn compute_writes(&self) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: Some(1),
        }
    }

    pub(crate) fn render_writes(&self) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: Some(1),
        }
    }

    /// Records the copy of the two timestamps for [`Timestamps::seconds`].
    pub(crate) fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        enc.resolve_query_set(&self.set, 0..2, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, 16);
    }

    /// The pass's duration (s), after the submission that resolved it (its read-back counted
    /// in `traffic`).
    pub(crate) fn seconds(&self, ctx: &Context, traffic: &TrafficCounter) -> Result<f64, GpuError> {
        let raw = ctx.read(traffic, &self.read)?;
        let t: &[u64] = bytemuck::cast_slice(&raw);
        Ok(t[1].wrapping_sub(t[0]) as f64 * ctx.timestamp_period as f64 * 1e-9)
    }
}

/// A uniform buffer binding.
pub(crate) fn uniform_binding() -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Uniform,
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// A storage buffer binding.
pub(crate) fn storage_binding(read_only: bool) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}
