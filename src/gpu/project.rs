//! The reflection-point compute pass: one invocation per point, the CPU fast path's method for a
//! convex face seen from outside (`project.wgsl` states the steps), in f32 or refined.
//!
//! Inputs and outputs are in the mirror's frame, each coordinate split into two f32 (`hi` =
//! the f64 rounded to f32, `lo` = the rest), so that refined mode sees the f64 problem to 48
//! bits. What the kernel cannot settle (a point inside the body or on the mirror, no Gauss-map
//! seed, an unconverged polish, a root on the wrong side of the horizon) comes back
//! [`GpuStatus::Unsettled`], for the caller to solve on the CPU and count. A mirror the kernel
//! does not cover (a concave face, a face seen from inside) is refused whole by
//! [`ReflectionKernel::supports`].

#[cfg(feature = "gpu")]
use super::{Context, GpuError, GpuPrecision};
#[cfg(feature = "gpu")]
use crate::quadric::{Mirror, QuadricKind};
#[cfg(feature = "gpu")]
use bytemuck::{Pod, Zeroable};
use glam::DVec3;

#[cfg(not(feature = "gpu"))]
pub use super::absent::ReflectionKernel;
#[cfg(feature = "gpu")]
use std::time::Instant;

/// Newton steps in double-f32 after the f32 solve (refined mode). Each multiplies the error by
/// about the f32 Jacobian's relative error (≈ 1e-6 here): two take an f32 answer (≈ 1e-7 of the
/// mirror's size) below 1e-12.
pub const REFINE_STEPS: u32 = 2;

#[cfg(feature = "gpu")]
/// The f32 law tolerance's base (rad), as the CPU solvers' f32 validation
/// ([`crate::reflect`]'s `law_tolerance`).
const LAW_TOLERANCE_F32: f32 = 2e-3;

#[cfg(feature = "gpu")]
/// Threads per workgroup (`@workgroup_size` in the shader).
const WORKGROUP: u32 = 64;

/// What the kernel found for one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuStatus {
    /// A reflection point on the mirror.
    Visible,
    /// The reflection point lies on the extended sheet past the mirror's rim.
    Beyond,
    /// No reflection point: P is behind the mirror (the segment c–P enters its body).
    Behind,
    /// The solution lies outside the extended sheet's range too.
    Outside,
    /// Not settled on the GPU: the caller solves it on the CPU.
    Unsettled(Unsettled),
}

/// Why the kernel handed a point back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unsettled {
    /// P on the surface of the body the sheet bounds (within 1e-6 of the mirror size; deeper
    /// inside is `Behind`).
    InsideBody,
    /// No seed (every polish started from a non-finite point).
    NoSeed,
    /// Gauss–Newton ended with a law residual above the f32 tolerance, off the mirror's sheet,
    /// or non-finite.
    NotConverged,
    /// The root is on the far side of the horizon (near grazing: the CPU's rules decide).
    WrongFace,
    /// The kernel does not cover the mirror or the view ([`ReflectionKernel::supports`]).
    Unsupported,
}

impl Unsettled {
    /// The causes' names, in declaration order (frame counters `gpu_unsettled_<name>`).
    pub const NAMES: [&'static str; 5] = [
        "inside_body",
        "no_seed",
        "not_converged",
        "wrong_face",
        "unsupported",
    ];
}

/// One point's answer (mirror frame).
#[derive(Clone, Copy, Debug)]
pub struct GpuPoint {
    pub status: GpuStatus,
    /// The reflection point (`hi + lo` of the kernel's double-f32 result; meaningful for
    /// `Visible` and `Beyond`).
    pub point: DVec3,
    /// Iterations: f32 Gauss–Newton plus refinement steps.
    pub iterations: u32,
}

/// A dispatch's answers and what it cost.
#[derive(Clone, Debug)]
pub struct GpuProjection {
    pub points: Vec<GpuPoint>,
    /// The compute pass measured by GPU timestamps (s), where the adapter has them.
    pub gpu_s: Option<f64>,
    /// Host wall time of the whole call: upload, dispatch, wait, read-back (s).
    pub wall_s: f64,
    /// Of which the read-back's map and copy (s).
    pub readback_s: f64,
}

#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    q_hi: [f32; 4],
    q_lo: [f32; 4],
    eye_hi: [f32; 4],
    eye_lo: [f32; 4],
    extent: [f32; 4],
    sheet: [f32; 4],
    sheet2: [f32; 4],
    misc: [u32; 4],
}

#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Point {
    hi: [f32; 4],
    lo: [f32; 4],
}

/// f64 → (hi, lo) with hi = the nearest f32 and lo the nearest f32 to the rest.
pub fn split(x: f64) -> (f32, f32) {
    let hi = x as f32;
    (hi, (x - hi as f64) as f32)
}

#[cfg(feature = "gpu")]
fn split3(v: DVec3, w: f32) -> ([f32; 4], [f32; 4]) {
    let (x, y, z) = (split(v.x), split(v.y), split(v.z));
    ([x.0, y.0, z.0, w], [x.1, y.1, z.1, 0.0])
}

#[cfg(feature = "gpu")]
/// The compiled kernel, and the buffers of its last dispatch (kept for the next).
pub struct ReflectionKernel {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    kept: std::sync::Mutex<Option<Kept>>,
    /// What its dispatches sent and read back.
    traffic: super::TrafficCounter,
}

/// A dispatch's buffers, kept from call to call: made again only for more points than they
/// hold; the points are written again only when they differ from what the input buffer holds
/// (a still scene's vertices do not change from frame to frame, only the camera does).
#[cfg(feature = "gpu")]
struct Kept {
    capacity: usize,
    uniform: wgpu::Buffer,
    input: wgpu::Buffer,
    output: wgpu::Buffer,
    read: wgpu::Buffer,
    bind: wgpu::BindGroup,
    /// What `input` holds.
    held: Vec<Point>,
}

#[cfg(feature = "gpu")]
impl Kept {
    fn new(
        ctx: &Context,
        layout: &wgpu::BindGroupLayout,
        capacity: usize,
    ) -> Result<Self, GpuError> {
        use wgpu::BufferUsages as U;
        let bytes = (capacity * std::mem::size_of::<Point>()) as u64;
        let uniform = ctx.buffer("project params", 128, U::UNIFORM | U::COPY_DST)?;
        let input = ctx.buffer("project points", bytes, U::STORAGE | U::COPY_DST)?;
        let output = ctx.buffer("project results", bytes, U::STORAGE | U::COPY_SRC)?;
        let read = ctx.buffer("project read-back", bytes, U::MAP_READ | U::COPY_DST)?;
        let bind = ctx.bind_group("project", layout, &[&uniform, &input, &output]);
        Ok(Self {
            capacity,
            uniform,
            input,
            output,
            read,
            bind,
            held: Vec::new(),
        })
    }

    /// Writes the runs of [`UPLOAD_BLOCK`] points of `input` that differ from what the input
    /// buffer holds (bit for bit), each run in one write: a still object's points stay on the
    /// GPU while an animated one's are sent again.
    fn update_input(&mut self, ctx: &Context, t: &super::TrafficCounter, input: Vec<Point>) {
        let same = |b: usize| {
            let r = b * UPLOAD_BLOCK..((b + 1) * UPLOAD_BLOCK).min(input.len());
            self.held.get(r.clone()).is_some_and(|h| {
                bytemuck::cast_slice::<Point, u8>(h) == bytemuck::cast_slice::<Point, u8>(&input[r])
            })
        };
        let blocks = input.len().div_ceil(UPLOAD_BLOCK);
        let mut b = 0;
        while b < blocks {
            if same(b) {
                b += 1;
                continue;
            }
            let start = b;
            while b < blocks && !same(b) {
                b += 1;
            }
            let r = start * UPLOAD_BLOCK..(b * UPLOAD_BLOCK).min(input.len());
            let offset = (r.start * std::mem::size_of::<Point>()) as u64;
            ctx.write_at(t, &self.input, offset, bytemuck::cast_slice(&input[r]));
        }
        self.held = input;
    }
}

/// Points compared and written as one block when the kernel's input changes (4 KiB).
#[cfg(feature = "gpu")]
const UPLOAD_BLOCK: usize = 128;

#[cfg(feature = "gpu")]
impl ReflectionKernel {
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let (module, layout, pipeline_layout) = ctx.program(
            "project",
            include_str!("project.wgsl"),
            wgpu::ShaderStages::COMPUTE,
            &[
                super::uniform_binding(),
                super::storage_binding(true),
                super::storage_binding(false),
            ],
        );
        let pipeline = ctx
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("project"),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Other(format!("compiling project.wgsl: {e}")));
        }
        Ok(Self {
            pipeline,
            layout,
            kept: std::sync::Mutex::new(None),
            traffic: Default::default(),
        })
    }

    /// What its dispatches have sent and read back so far.
    pub fn traffic(&self) -> super::Traffic {
        self.traffic.get()
    }

    /// Whether the kernel covers `mirror` seen from `eye` (mirror frame): a convex reflective
    /// face, one sheet, the camera outside the body.
    pub fn supports(mirror: &Mirror, eye: DVec3) -> bool {
        let s = mirror.surface::<f64>();
        // Outside K: F > 0, or (a two-sheet hyperboloid) across its centre from the mirror's
        // sheet, in the other sheet's bowl (the classic catadioptric camera at the far focus).
        let outside = s.value(crate::real::V3::from_dvec3(eye)) > 0.0
            || s.mirror_sheet()
                .is_some_and(|(z0, side)| (eye.z - z0) * side < 0.0);
        s.occlusion_impossible() && outside
    }

    /// Solves every point of `points` (mirror frame) seen from `eye` (mirror frame). The caller
    /// has checked [`ReflectionKernel::supports`]; otherwise every point comes back unsettled.
    pub fn project(
        &self,
        ctx: &Context,
        mirror: &Mirror,
        eye: DVec3,
        points: &[DVec3],
        precision: GpuPrecision,
    ) -> Result<GpuProjection, GpuError> {
        let t0 = Instant::now();
        let n = points.len();
        if n == 0 || !Self::supports(mirror, eye) {
            return Ok(GpuProjection {
                points: vec![
                    GpuPoint {
                        status: GpuStatus::Unsettled(Unsettled::Unsupported),
                        point: DVec3::ZERO,
                        iterations: 0,
                    };
                    n
                ],
                gpu_s: None,
                wall_s: t0.elapsed().as_secs_f64(),
                readback_s: 0.0,
            });
        }
        let params = kernel_params(mirror, eye, n, precision);
        let input: Vec<Point> = points
            .iter()
            .map(|&p| {
                let (hi, lo) = split3(p, 0.0);
                Point { hi, lo }
            })
            .collect();
        let bytes = (n * std::mem::size_of::<Point>()) as u64;
        let groups = (n as u64).div_ceil(WORKGROUP as u64);
        if groups > ctx.limits.max_compute_workgroups_per_dimension as u64 {
            return Err(GpuError::TooLarge {
                what: format!("{n} points in one dispatch"),
                bytes,
                limit: ctx.limits.max_compute_workgroups_per_dimension as u64
                    * WORKGROUP as u64
                    * std::mem::size_of::<Point>() as u64,
            });
        }
        let mut kept = self.kept.lock().unwrap_or_else(|p| p.into_inner());
        if kept.as_ref().is_none_or(|k| k.capacity < n) {
            *kept = Some(Kept::new(ctx, &self.layout, n)?);
        }
        let k = kept.as_mut().expect("made just now");
        let t = &self.traffic;
        ctx.write(t, &k.uniform, bytemuck::bytes_of(&params));
        k.update_input(ctx, t, input);
        let stamps = super::Timestamps::new(ctx)?;
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("project"),
                timestamp_writes: stamps.as_ref().map(|s| s.compute_writes()),
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &k.bind, &[]);
            pass.dispatch_workgroups(groups as u32, 1, 1);
        }
        enc.copy_buffer_to_buffer(&k.output, 0, &k.read, 0, bytes);
        if let Some(s) = &stamps {
            s.resolve(&mut enc);
        }
        ctx.submit(t, enc.finish());
        ctx.wait()?;
        let t_read = Instant::now();
        let raw = ctx.read_part(t, &k.read, bytes)?;
        let results: &[Point] = bytemuck::cast_slice(&raw);
        let readback_s = t_read.elapsed().as_secs_f64();
        let gpu_s = match stamps {
            Some(s) => Some(s.seconds(ctx, t)?),
            None => None,
        };
        if std::env::var("CATOPTRIC_GPU_DEBUG").is_ok() {
            print_debug(points, results);
        }
        let points = results.iter().map(decode).collect();
        Ok(GpuProjection {
            points,
            gpu_s,
            wall_s: t0.elapsed().as_secs_f64(),
            readback_s,
        })
    }
}

/// The kernel's uniform block for `mirror` seen from `eye` (mirror frame), `n` points.
#[cfg(feature = "gpu")]
fn kernel_params(mirror: &Mirror, eye: DVec3, n: usize, precision: GpuPrecision) -> Params {
    let s = mirror.surface::<f64>();
    let ext = mirror.extended().extent;
    let (a, b, c) = (split(s.a), split(s.b), split(s.c));
    let (eye_hi, eye_lo) = split3(eye, 0.0);
    let (z0, side) = s.mirror_sheet().unwrap_or((0.0, 0.0));
    Params {
        q_hi: [a.0, b.0, c.0, 1.0],
        q_lo: [a.1, b.1, c.1, s.scale as f32],
        eye_hi,
        eye_lo,
        extent: [
            s.z_min as f32,
            s.z_max as f32,
            if s.aperture_squared.is_finite() {
                s.aperture_squared as f32
            } else {
                -1.0
            },
            LAW_TOLERANCE_F32,
        ],
        sheet: [
            ext.z_min as f32,
            ext.z_max as f32,
            s.interior_point_z() as f32,
            if s.kind == QuadricKind::HyperboloidTwoSheets {
                side as f32
            } else {
                0.0
            },
        ],
        sheet2: [z0 as f32, 1.0, 0.0, 0.0],
        misc: [
            n as u32,
            match precision {
                GpuPrecision::F32 => 0,
                GpuPrecision::Refined => REFINE_STEPS,
            },
            std::env::var("CATOPTRIC_GPU_DEBUG").map_or(0, |_| 1),
            0,
        ],
    }
}

/// One point's answer decoded: the status code in `hi.w`, the point as `hi + lo`, the
/// iterations in `lo.w`'s bits.
#[cfg(feature = "gpu")]
fn decode(r: &Point) -> GpuPoint {
    let status = match r.hi[3] as u32 {
        0 => GpuStatus::Visible,
        1 => GpuStatus::Beyond,
        2 => GpuStatus::Behind,
        3 => GpuStatus::Outside,
        4 => GpuStatus::Unsettled(Unsettled::InsideBody),
        5 => GpuStatus::Unsettled(Unsettled::NoSeed),
        7 => GpuStatus::Unsettled(Unsettled::WrongFace),
        _ => GpuStatus::Unsettled(Unsettled::NotConverged),
    };
    let point = DVec3::new(
        r.hi[0] as f64 + r.lo[0] as f64,
        r.hi[1] as f64 + r.lo[1] as f64,
        r.hi[2] as f64 + r.lo[2] as f64,
    );
    GpuPoint {
        status,
        point,
        iterations: r.lo[3].to_bits(),
    }
}

/// `CATOPTRIC_GPU_DEBUG`: the kernel's double-f32 arithmetic checks for the first points
/// (its results then hold x + y, x y, x / y and √x instead of answers).
#[cfg(feature = "gpu")]
fn print_debug(points: &[DVec3], results: &[Point]) {
    for (p, r) in points.iter().zip(results).take(5) {
        let (x, y) = (p.x.abs(), p.y.abs());
        let dd = |k: usize, a: &[f32; 4]| a[k] as f64 + a[k + 1] as f64;
        eprintln!(
            "add {:.3e} mul {:.3e} div {:.3e} sqrt {:.3e}",
            (dd(0, &r.hi) - (p.x + p.y)) / (p.x + p.y),
            (dd(2, &r.hi) - p.x * p.y) / (p.x * p.y),
            (dd(0, &r.lo) - p.x / p.y) / (p.x / p.y),
            (dd(2, &r.lo) - x) / x,
        );
        let _ = y;
    }
}
