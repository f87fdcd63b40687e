//! The visibility pass on the GPU's rasteriser (`raster.wgsl`): the forward renderer's triangles
//! (the direct view's, and the reflection's with the branch and contour rules already applied)
//! drawn into a visibility buffer — per pixel the triangle drawn and its depth — with the GPU's
//! coverage rule (pixel centres, top-left; the same rule as [`crate::forward::raster`]) and
//! perspective-correct interpolation of the test depth. Exact occlusion keeps the nearest depth
//! (`Less`); the painter's mode draws in order and the last triangle wins (`Always`: Vulkan
//! writes a pixel's fragments in primitive order).

#[cfg(feature = "gpu")]
use super::{Context, GpuError};
#[cfg(feature = "gpu")]
use bytemuck::{Pod, Zeroable};

#[cfg(not(feature = "gpu"))]
pub use super::absent::Rasterizer;
#[cfg(feature = "gpu")]
use std::time::Instant;

/// One vertex as the GPU draws it: screen x, y (px, y down), view depth, test depth; and its
/// triangle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "gpu", derive(Pod, Zeroable))]
pub struct RasterVertex {
    pub screen_depth: [f32; 4],
    pub tri: u32,
}

#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    size: [f32; 2],
    inv_depth: f32,
    masked: u32,
    mask_width: u32,
    pad: [u32; 3],
}

/// A visibility buffer read back: per pixel of the target (row-major), the triangle drawn
/// (`None` = nothing) and its depth.
pub struct Visibility {
    pub tri: Vec<Option<u32>>,
    pub depth: Vec<f32>,
    /// GPU time of the render pass (s, timestamps) where the adapter has them.
    pub gpu_s: Option<f64>,
    /// Host wall time of the call (s).
    pub wall_s: f64,
}

#[cfg(feature = "gpu")]
/// The compiled render pipelines (nearest wins; last wins).
pub struct Rasterizer {
    nearest: wgpu::RenderPipeline,
    last: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// What its passes sent and read back.
    traffic: super::TrafficCounter,
}

#[cfg(feature = "gpu")]
const TRI_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
#[cfg(feature = "gpu")]
const DEPTH_OUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
#[cfg(feature = "gpu")]
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[cfg(feature = "gpu")]
impl Rasterizer {
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let (module, layout, pipeline_layout) = ctx.program(
            "raster",
            include_str!("raster.wgsl"),
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            &[super::uniform_binding(), super::storage_binding(true)],
        );
        let attributes = wgpu::vertex_attr_array![0 => Float32x4, 1 => Uint32];
        let pipeline = |compare| {
            ctx.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("raster"),
                    layout: Some(&pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs"),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: std::mem::size_of::<RasterVertex>() as u64,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &attributes,
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(compare),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs"),
                        compilation_options: Default::default(),
                        targets: &[Some(TRI_FORMAT.into()), Some(DEPTH_OUT_FORMAT.into())],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        };
        let nearest = pipeline(wgpu::CompareFunction::Less);
        let last = pipeline(wgpu::CompareFunction::Always);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Other(format!("compiling raster.wgsl: {e}")));
        }
        Ok(Self {
            nearest,
            last,
            layout,
            traffic: Default::default(),
        })
    }

    /// What its passes have sent and read back so far.
    pub fn traffic(&self) -> super::Traffic {
        self.traffic.get()
    }

    /// Draws `verts` (three per triangle, in draw order) into a `width × height` visibility
    /// buffer; with `mask` (one byte per pixel), only where it is nonzero. `max_depth` bounds
    /// the test depths (they are normalised by it).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        ctx: &Context,
        (width, height): (u32, u32),
        verts: &[RasterVertex],
        mask: Option<&[u8]>,
        painter: bool,
        max_depth: f32,
    ) -> Result<Visibility, GpuError> {
        let t0 = Instant::now();
        let max_dim = ctx.limits.max_texture_dimension_2d;
        if width > max_dim || height > max_dim {
            return Err(GpuError::TooLarge {
                what: format!("a {width} × {height} visibility buffer"),
                bytes: width as u64 * height as u64 * 4,
                limit: max_dim as u64 * max_dim as u64 * 4,
            });
        }
        use wgpu::BufferUsages as U;
        let params = Params {
            size: [width as f32, height as f32],
            inv_depth: 1.0 / (max_depth.max(f32::MIN_POSITIVE) * 1.0001),
            masked: mask.is_some() as u32,
            mask_width: width,
            pad: [0; 3],
        };
        let uniform = ctx.buffer("raster params", 32, U::UNIFORM | U::COPY_DST)?;
        let t = &self.traffic;
        ctx.write(t, &uniform, bytemuck::bytes_of(&params));
        // One bit a pixel (32× fewer bytes across the bus than a word a pixel).
        let mask_words: Vec<u32> = match mask {
            Some(m) => m
                .chunks(32)
                .map(|c| {
                    c.iter()
                        .enumerate()
                        .fold(0u32, |w, (i, &b)| w | (u32::from(b != 0) << i))
                })
                .collect(),
            None => vec![0; 4],
        };
        let maskbuf = ctx.buffer(
            "raster mask",
            (mask_words.len() * 4) as u64,
            U::STORAGE | U::COPY_DST,
        )?;
        ctx.write(t, &maskbuf, bytemuck::cast_slice(&mask_words));
        let vbytes = std::mem::size_of_val(verts) as u64;
        let vbuf = ctx.buffer("raster vertices", vbytes, U::VERTEX | U::COPY_DST)?;
        if !verts.is_empty() {
            ctx.write(t, &vbuf, bytemuck::cast_slice(verts));
        }
        let bind = ctx.bind_group("raster", &self.layout, &[&uniform, &maskbuf]);
        let [tri_tex, depth_out, depth_tex] = targets(ctx, (width, height))?;
        let row_bytes = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let read_bytes = row_bytes as u64 * height as u64;
        let tri_read = ctx.buffer("tri read-back", read_bytes, U::MAP_READ | U::COPY_DST)?;
        let depth_read = ctx.buffer("depth read-back", read_bytes, U::MAP_READ | U::COPY_DST)?;
        let stamps = super::Timestamps::new(ctx)?;
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let pipeline = if painter { &self.last } else { &self.nearest };
        let textures = [&tri_tex, &depth_out, &depth_tex];
        encode_pass(
            &mut enc,
            pipeline,
            (&bind, &vbuf, verts.len() as u32),
            textures,
            stamps.as_ref(),
        );
        for (tex, buf) in [(&tri_tex, &tri_read), (&depth_out, &depth_read)] {
            enc.copy_texture_to_buffer(
                tex.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: buf,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(row_bytes),
                        rows_per_image: Some(height),
                    },
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        }
        if let Some(s) = &stamps {
            s.resolve(&mut enc);
        }
        ctx.submit(t, enc.finish());
        ctx.wait()?;
        let (tris, depths) = (ctx.read(t, &tri_read)?, ctx.read(t, &depth_read)?);
        let (tri, depth) = unpack(&tris, &depths, (width, height), row_bytes);
        let gpu_s = match stamps {
            Some(s) => Some(s.seconds(ctx, t)?),
            None => None,
        };
        Ok(Visibility {
            tri,
            depth,
            gpu_s,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// The render targets, `width × height`: the triangle ids, the depths written out, and the
/// depth buffer (an out-of-memory error from the driver is a [`GpuError`]).
#[cfg(feature = "gpu")]
fn targets(ctx: &Context, (width, height): (u32, u32)) -> Result<[wgpu::Texture; 3], GpuError> {
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let texture = |label, format, usage| {
        ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
            texture_binding_view_dimension: None,
        })
    };
    use wgpu::TextureUsages as T;
    let tri_tex = texture("tri", TRI_FORMAT, T::RENDER_ATTACHMENT | T::COPY_SRC);
    let depth_out = texture(
        "depth out",
        DEPTH_OUT_FORMAT,
        T::RENDER_ATTACHMENT | T::COPY_SRC,
    );
    let depth_tex = texture("depth", DEPTH_FORMAT, T::RENDER_ATTACHMENT);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(super::from_wgpu(e));
    }
    Ok([tri_tex, depth_out, depth_tex])
}

/// The render pass: every vertex drawn with `pipeline` into the targets (cleared first).
#[cfg(feature = "gpu")]
fn encode_pass(
    enc: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::RenderPipeline,
    (bind, vbuf, n_verts): (&wgpu::BindGroup, &wgpu::Buffer, u32),
    [tri_tex, depth_out, depth_tex]: [&wgpu::Texture; 3],
    stamps: Option<&super::Timestamps>,
) {
    let view = |t: &wgpu::Texture| t.create_view(&Default::default());
    let (tv, dv, zv) = (view(tri_tex), view(depth_out), view(depth_tex));
    let colour = |v| {
        Some(wgpu::RenderPassColorAttachment {
            view: v,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                store: wgpu::StoreOp::Store,
            },
        })
    };
    let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("raster"),
        color_attachments: &[colour(&tv), colour(&dv)],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: &zv,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: stamps.map(|s| s.render_writes()),
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind, &[]);
    pass.set_vertex_buffer(0, vbuf.slice(..));
    pass.draw(0..n_verts, 0..1);
}

/// The read-back rows (`row_bytes` apart) as per-pixel triangles (`None`: nothing drawn; the
/// target stores id + 1) and depths (infinite where nothing was drawn).
#[cfg(feature = "gpu")]
fn unpack(
    tris: &[u8],
    depths: &[u8],
    (width, height): (u32, u32),
    row_bytes: u32,
) -> (Vec<Option<u32>>, Vec<f32>) {
    let n_px = width as u64 * height as u64;
    let mut tri = Vec::with_capacity(n_px as usize);
    let mut depth = Vec::with_capacity(n_px as usize);
    for j in 0..height as usize {
        let row = j * row_bytes as usize;
        let t: &[u32] = bytemuck::cast_slice(&tris[row..row + width as usize * 4]);
        let d: &[f32] = bytemuck::cast_slice(&depths[row..row + width as usize * 4]);
        tri.extend(t.iter().map(|&k| k.checked_sub(1)));
        depth.extend(
            d.iter()
                .zip(t)
                .map(|(&d, &k)| if k == 0 { f32::INFINITY } else { d }),
        );
    }
    (tri, depth)
}
