//! The GPU path's names in a build without the `gpu` feature: [`context`] always answers
//! [`GpuError::NotBuilt`], so none of [`Context`], [`ReflectionKernel`] and [`Rasterizer`] can be made
//! (they are empty enums) and their methods, which the renderers call only on a context they
//! got, cannot run. The callers need no `cfg` of their own.

use super::raster::{RasterVertex, Visibility};
use super::{Device, GpuError, GpuPrecision, GpuProjection};
use crate::quadric::Mirror;
use glam::DVec3;

/// No GPU context exists in this build.
pub enum Context {}

impl Context {
    /// Never called: no context exists.
    pub fn adapter_name(&self) -> String {
        match *self {}
    }
}

/// Always [`GpuError::NotBuilt`].
pub fn context() -> Result<&'static Context, GpuError> {
    Err(GpuError::NotBuilt)
}

/// [`Device::Auto`] resolved: always the CPU, saying why.
pub(super) fn auto() -> Result<(Device, Option<String>), GpuError> {
    Ok((
        Device::Cpu,
        Some(format!("running on the CPU: {}", GpuError::NotBuilt)),
    ))
}

/// The reflection-point kernel, absent.
pub enum ReflectionKernel {}

impl ReflectionKernel {
    /// Never called: no kernel exists.
    pub fn traffic(&self) -> super::Traffic {
        match *self {}
    }

    /// Never succeeds: `ctx` cannot exist.
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        match *ctx {}
    }

    /// No mirror is covered.
    pub fn supports(_mirror: &Mirror, _eye: DVec3) -> bool {
        false
    }

    /// Never called: no projector exists.
    pub fn project(
        &self,
        _ctx: &Context,
        _mirror: &Mirror,
        _eye: DVec3,
        _points: &[DVec3],
        _precision: GpuPrecision,
    ) -> Result<GpuProjection, GpuError> {
        match *self {}
    }
}

/// The visibility rasteriser, absent.
pub enum Rasterizer {}

impl Rasterizer {
    /// Never called: no rasterizer exists.
    pub fn traffic(&self) -> super::Traffic {
        match *self {}
    }

    /// Never succeeds: `ctx` cannot exist.
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        match *ctx {}
    }

    /// Never called: no rasteriser exists.
    pub fn draw(
        &self,
        _ctx: &Context,
        _size: (u32, u32),
        _verts: &[RasterVertex],
        _mask: Option<&[u8]>,
        _painter: bool,
        _max_depth: f32,
    ) -> Result<Visibility, GpuError> {
        match *self {}
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Device, GpuError};

    #[test]
    fn without_the_feature_there_is_no_context_and_auto_is_the_cpu() {
        assert!(matches!(super::context(), Err(GpuError::NotBuilt)));
        assert!(matches!(Device::Gpu.resolve(), Err(GpuError::NotBuilt)));
        let (device, note) = Device::Auto.resolve().unwrap();
        assert_eq!(device, Device::Cpu);
        assert_eq!(
            note.as_deref(),
            Some("running on the CPU: this catoptric was built without the `gpu` cargo feature: use --device cpu, or build it with default features")
        );
    }
}
