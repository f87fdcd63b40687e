//! The GPU path (the paper's setting, \[MNG13\] §4: reflection points solved per vertex on the
//! GPU) on **wgpu** over Vulkan: on machines without a GPU, Mesa's lavapipe runs the same shaders
//! on the CPU.
//!
//! - [`Context`]: the adapter, device and queue (one per process, [`context`]); every wgpu
//!   error is turned into a [`GpuError`] (the library never lets wgpu's default handler panic),
//!   and every wait has a timeout.
//! - [`project::ReflectionKernel`]: the compute pass that solves reflection points (WGSL,
//!   `src/gpu/project.wgsl`) in f32 or f32 refined by double-f32 Newton steps
//!   ([`GpuPrecision`]).
//!
//! Which machine runs a command is a [`Device`]: `cpu`, `gpu`, or `auto` (the GPU when a hardware
//! adapter exists, else the CPU, saying so once).
//!
//! The wgpu code is behind the cargo feature `gpu` (on by default). Built without it
//! (`--no-default-features`), the same names exist but [`context`] answers
//! [`GpuError::NotBuilt`], so no [`Context`], [`ReflectionKernel`] or [`raster::Rasterizer`] can be
//! made: `--device gpu` fails with that message and `auto` runs on the CPU.

#[cfg(not(feature = "gpu"))]
mod absent;
pub mod project;
pub mod raster;
#[cfg(feature = "gpu")]
mod vulkan;

use serde::Serialize;
use std::time::Duration;
use thiserror::Error;

#[cfg(not(feature = "gpu"))]
use absent::auto;
#[cfg(not(feature = "gpu"))]
pub use absent::{context, Context};
pub use project::{GpuPoint, GpuProjection, GpuStatus, ReflectionKernel, Unsettled};
#[cfg(feature = "gpu")]
use vulkan::auto;
#[cfg(feature = "gpu")]
pub use vulkan::{context, probe, AdapterType, Context};
#[cfg(feature = "gpu")]
pub(crate) use vulkan::{from_wgpu, storage_binding, uniform_binding, Timestamps};

/// How long one submission may take before the device is declared hung.
pub const WAIT_TIMEOUT: Duration = Duration::from_secs(60);

/// Why the GPU path cannot run.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GpuError {
    #[error("no GPU adapter found (Vulkan: install a driver, e.g. Debian's mesa-vulkan-drivers for lavapipe, or use --device cpu)")]
    NoAdapter,
    #[error("the GPU adapter {adapter} refused a device: {message}")]
    RequestDevice { adapter: String, message: String },
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    #[error("the GPU is out of memory: {0}")]
    OutOfMemory(String),
    #[error("{what} needs {bytes} bytes in one GPU buffer, above the adapter's limit of {limit}")]
    TooLarge {
        what: String,
        bytes: u64,
        limit: u64,
    },
    #[error("the GPU did not finish within {0:?}")]
    Timeout(Duration),
    #[error("GPU error: {0}")]
    Other(String),
    #[error("this catoptric was built without the `gpu` cargo feature: use --device cpu, or build it with default features")]
    NotBuilt,
}

/// Where a renderer or benchmark runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    Cpu,
    Gpu,
    /// The GPU when a hardware adapter exists, else the CPU.
    #[default]
    Auto,
}

impl Device {
    /// The device to use: `Gpu` and `Cpu` as given (`Gpu` takes any adapter, a software one
    /// such as lavapipe too); `Auto` the GPU when [`context`] finds a hardware adapter, else the
    /// CPU with the reason (to be said once). A software Vulkan driver runs on the CPU cores the
    /// CPU path already uses, slower than it: `auto` leaves it to `--device gpu`.
    pub fn resolve(self) -> Result<(Device, Option<String>), GpuError> {
        match self {
            Device::Cpu => Ok((Device::Cpu, None)),
            Device::Gpu => context().map(|_| (Device::Gpu, None)),
            Device::Auto => auto(),
        }
    }
}

/// The arithmetic of the GPU's reflection-point kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GpuPrecision {
    /// Plain f32 (what the paper's GPU did).
    F32,
    /// f32, then [`project::REFINE_STEPS`] Newton steps with the residual, update and
    /// retraction in double-f32.
    Refined,
}

/// What crossed between host and GPU: queue submissions, bytes written to GPU buffers and bytes
/// read back. Each kernel counts its own ([`TrafficCounter`]: the context's writes, submissions
/// and read-backs take the caller's counter); differences of two snapshots
/// ([`Traffic::since`]) give a frame's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Traffic {
    pub submissions: u64,
    pub upload_bytes: u64,
    pub readback_bytes: u64,
}

impl Traffic {
    /// What crossed between the snapshot `earlier` and this one.
    pub fn since(self, earlier: Traffic) -> Traffic {
        Traffic {
            submissions: self.submissions - earlier.submissions,
            upload_bytes: self.upload_bytes - earlier.upload_bytes,
            readback_bytes: self.readback_bytes - earlier.readback_bytes,
        }
    }
}

impl std::ops::Add for Traffic {
    type Output = Traffic;
    fn add(self, o: Traffic) -> Traffic {
        Traffic {
            submissions: self.submissions + o.submissions,
            upload_bytes: self.upload_bytes + o.upload_bytes,
            readback_bytes: self.readback_bytes + o.readback_bytes,
        }
    }
}

/// A running [`Traffic`] count (shared by reference, counted from any thread).
#[derive(Debug, Default)]
pub struct TrafficCounter {
    submissions: std::sync::atomic::AtomicU64,
    upload_bytes: std::sync::atomic::AtomicU64,
    readback_bytes: std::sync::atomic::AtomicU64,
}

impl TrafficCounter {
    /// Counts `submissions`, `up` bytes uploaded and `back` bytes read back.
    pub fn add(&self, submissions: u64, up: u64, back: u64) {
        use std::sync::atomic::Ordering::Relaxed;
        self.submissions.fetch_add(submissions, Relaxed);
        self.upload_bytes.fetch_add(up, Relaxed);
        self.readback_bytes.fetch_add(back, Relaxed);
    }

    /// The count so far.
    pub fn get(&self) -> Traffic {
        use std::sync::atomic::Ordering::Relaxed;
        Traffic {
            submissions: self.submissions.load(Relaxed),
            upload_bytes: self.upload_bytes.load(Relaxed),
            readback_bytes: self.readback_bytes.load(Relaxed),
        }
    }
}
