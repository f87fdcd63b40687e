//! The memory budget. Before a command allocates its frames, meshes or point lists it estimates
//! its peak resident memory from the sizes it is about to hold, and refuses (bad input, exit
//! code 2, nothing written) an estimate above the budget: 1 GiB unless the command line's
//! `--max-memory` says otherwise.
//!
//! The estimate is linear in what a command holds:
//!
//! ```text
//! bytes ≈ BASE + driver + pixels · b_pixel(command) + virtual vertices · b_vertex
//!              + scene triangles · b_triangle + points · b_point(command) + image bytes
//! ```
//!
//! plus what a command holds whatever the sizes ([`FORWARD_FIXED_BYTES`] for the forward
//! renderer, [`HARNESS_BYTES`] for `report` and `sweep`). `driver` is what loading the GPU
//! driver left resident, measured when it was loaded ([`crate::budget::noting_driver`]; 0
//! until a command probes for a GPU, and where the system does not tell the resident size):
//! about 46 MiB for Mesa's lavapipe.
//!
//! Each coefficient is the peak resident size per item measured on the toy room and a 1 M
//! triangle OBJ (release build, `/usr/bin/time -f %M`; `docs/measurements.md`), rounded up by
//! 10–30 %, so that a run the budget admits stays under it.

pub use crate::budget::{budget, driver_bytes, set_budget, size, DEFAULT_BUDGET};
use crate::scene::Scene;
use crate::tessellate::{reference_triangle_estimate, vertex_estimate};

/// Bytes every command holds beside its per-item state: the binary, thread stacks, allocator
/// arenas, a small scene.
pub const BASE: u64 = 48 << 20;

/// What a command holds per pixel (bytes): frame buffers, visibility and mirror buffers, the
/// encoders' copies while writing. Measured peaks: forward 135, reference 122 (`render`), 260
/// (`sweep`, a reference frame beside each configuration's), 728 (`report`, which keeps the
/// reference at several sample counts, the CPVV frames and the comparison maps).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelCost {
    /// `render`, `bench forward`, `bench reference`, `check`: one frame at a time.
    Frame = 160,
    /// `sweep`: the reference frame and one forward frame.
    Sweep = 320,
    /// `report`: the reference frames, the forward frames and the maps compared.
    Report = 900,
}

/// Bytes the forward renderer holds per virtual vertex for a frame of every output (mesh,
/// solutions on the mirror and past its rim, world positions, raster vertices of every branch,
/// triangle setups). Measured: 1 060 on the toy room (`render`), about 1 085 in the ancient
/// corridor's report, 920 on one 820 k-vertex quad seen whole, directly and in the mirror.
pub const FORWARD_BYTES_PER_VERTEX: u64 = 1200;

/// The same for the real-time RGB pass (`--outputs rgb`, `bench forward`), whose f32 shading
/// prepares every drawn triangle once more. Measured on the 820 k-vertex quad: 1 230
/// (`render --outputs rgb`), 1 450 (`bench forward`).
pub const FORWARD_RGB_BYTES_PER_VERTEX: u64 = 1600;

/// What the GPU path adds per pixel (`--device gpu`): the visibility targets (triangle, depth
/// out, depth test: 12 B, in host memory under a software driver), their read-back buffers
/// (8 B), the host's copies (12 B) and the mask (5 B), rounded up.
pub const GPU_BYTES_PER_PIXEL: u64 = 64;

/// What the GPU path adds per virtual vertex: the kernel's input and output (32 B each), its
/// read-back (32 B), the mirror-frame copy (24 B), the rasteriser's vertices (20 B for each of
/// a triangle's corners, about two triangles per vertex), rounded up.
pub const GPU_BYTES_PER_VERTEX: u64 = 256;

/// What the forward renderer holds whatever the frame's size (bytes): its stages' buffers and
/// the allocator's pages for them, 4–28 MiB above the rest of the estimate on the shipped scenes
/// at 320 × 240 (2026-12-25, `docs/measurements.md`); at 1628 × 1221 the frame's pixels cost
/// about 140 bytes each.
pub const FORWARD_FIXED_BYTES: u64 = 32 << 20;

/// What `report` and `sweep` hold beside their frames and meshes (bytes): the reference
/// renderer kept beside the forward one, the comparison's and the plots' buffers, the
/// allocator's pages between configurations. Measured on the shipped scenes (2026-12-25,
/// `docs/measurements.md`): the sweeps' peaks were 18–74 MiB above the rest of the estimate.
pub const HARNESS_BYTES: u64 = 80 << 20;

/// Bytes the virtual mesh alone holds per vertex (`check`; measured 95).
pub const MESH_BYTES_PER_VERTEX: u64 = 128;

/// Bytes per scene triangle: the loaded mesh, the reference's triangles and BVH (measured 720
/// for a 1 M triangle OBJ traced by the reference).
pub const BYTES_PER_SCENE_TRIANGLE: u64 = 800;

/// Bytes per point of `bench solvers` (points, answers; measured 116).
pub const SOLVER_BENCH_BYTES_PER_POINT: u64 = 128;

/// Bytes `project` holds per byte of its CSV (the text, the points, the answers and the output
/// rows; measured 14.5 for a 57 MB CSV of 1 M points).
pub const PROJECT_BYTES_PER_CSV_BYTE: u64 = 16;

/// What a command is about to hold.
#[derive(Clone, Debug, Default)]
pub struct Footprint {
    /// Pixels of the largest frame and what each costs (bytes).
    pub pixels: u64,
    pub bytes_per_pixel: u64,
    /// Virtual vertices of the largest mesh and what each costs (bytes).
    pub vertices: u64,
    pub bytes_per_vertex: u64,
    /// Triangles of the scene as the reference traces them.
    pub scene_triangles: u64,
    /// Points (benchmark points) and what each costs (bytes).
    pub points: u64,
    pub bytes_per_point: u64,
    /// Bytes of an input CSV (`project`), each costing [`PROJECT_BYTES_PER_CSV_BYTE`].
    pub csv_bytes: u64,
    /// Bytes the scene's images hold ([`texture_bytes`]).
    pub texture_bytes: u64,
    /// Bytes held whatever the sizes ([`HARNESS_BYTES`] for `report` and `sweep`,
    /// [`FORWARD_FIXED_BYTES`] for a forward `render` or `bench forward`).
    pub fixed_bytes: u64,
}

impl Footprint {
    /// The estimated peak resident memory (bytes; saturating).
    pub fn bytes(&self) -> u64 {
        [
            (self.pixels, self.bytes_per_pixel),
            (self.vertices, self.bytes_per_vertex),
            (self.scene_triangles, BYTES_PER_SCENE_TRIANGLE),
            (self.points, self.bytes_per_point),
            (self.csv_bytes, PROJECT_BYTES_PER_CSV_BYTE),
            (self.texture_bytes, 1),
            (self.fixed_bytes, 1),
        ]
        .iter()
        .map(|&(n, b)| n.saturating_mul(b))
        .fold(BASE.saturating_add(driver_bytes()), u64::saturating_add)
    }

    /// Refuses a footprint above the budget; `what` names the work ("render scenes/a.toml").
    /// With the environment variable `CATOPTRIC_PRINT_ESTIMATE` set, the estimate is printed
    /// to stderr (how `docs/measurements.md` sets it beside the measured peaks).
    pub fn check(&self, what: &str) -> Result<(), OverBudget> {
        let need = self.bytes();
        let budget = budget();
        if std::env::var_os("CATOPTRIC_PRINT_ESTIMATE").is_some() {
            eprintln!("catoptric: {what}: estimated peak {need} bytes ({self:?})");
        }
        if need <= budget {
            return Ok(());
        }
        let mut parts = Vec::new();
        for (n, b, name, lower) in [
            (
                self.pixels,
                self.bytes_per_pixel,
                "pixels",
                "the resolution",
            ),
            (
                self.vertices,
                self.bytes_per_vertex,
                "virtual vertices",
                "the tessellation",
            ),
            (
                self.scene_triangles,
                BYTES_PER_SCENE_TRIANGLE,
                "scene triangles",
                "the meshes' size",
            ),
            (
                self.points,
                self.bytes_per_point,
                "points",
                "the point count",
            ),
            (
                self.csv_bytes,
                PROJECT_BYTES_PER_CSV_BYTE,
                "bytes of CSV",
                "the CSV's size",
            ),
            (self.texture_bytes, 1, "bytes of images", "the images' size"),
            (
                driver_bytes(),
                1,
                "bytes of the GPU driver",
                "the work (--device cpu loads none)",
            ),
        ] {
            if n > 0 && b > 0 {
                parts.push((n.saturating_mul(b), format!("{n} {name}"), lower));
            }
        }
        parts.sort_by_key(|p| std::cmp::Reverse(p.0));
        Err(OverBudget {
            what: what.to_string(),
            need,
            budget,
            held: parts
                .iter()
                .map(|p| p.1.clone())
                .collect::<Vec<_>>()
                .join(", "),
            lower: parts.first().map_or("the work", |p| p.2).to_string(),
        })
    }
}

/// What rendering `scene` at `pixels` holds: the frames (`cost` per pixel), the virtual mesh of
/// each tessellation in `tessellations` (the largest counts, `bytes_per_vertex` each: one of
/// the constants above), the scene's triangles and its images.
pub fn scene_footprint<'s>(
    scene: &Scene,
    pixels: u64,
    cost: PixelCost,
    tessellations: impl IntoIterator<Item = &'s Scene>,
    bytes_per_vertex: u64,
) -> Footprint {
    // The particles' camera-facing squares: four vertices each in the forward renderer.
    let particles = scene.emitter.as_ref().map_or(0, |e| e.max_alive());
    let vertices = tessellations
        .into_iter()
        .map(vertex_estimate)
        .max()
        .unwrap_or(0)
        .saturating_add(particles.saturating_mul(4));
    Footprint {
        pixels,
        bytes_per_pixel: cost as u64,
        vertices,
        bytes_per_vertex,
        scene_triangles: reference_triangle_estimate(scene),
        texture_bytes: texture_bytes(scene),
        ..Default::default()
    }
}

/// What `catoptric render` (and the Python `Scene.render`) holds for one method: the forward
/// renderer's frames, mesh and fixed share, with its GPU buffers when `gpu` (`rgb_only`: an
/// RGB-only frame); or the ray tracer's frames and scene.
pub fn render_footprint(scene: &Scene, forward: bool, rgb_only: bool, gpu: bool) -> Footprint {
    let mut f = scene_footprint(
        scene,
        scene_pixels(scene),
        PixelCost::Frame,
        forward.then_some(scene),
        match rgb_only {
            true => FORWARD_RGB_BYTES_PER_VERTEX,
            false => FORWARD_BYTES_PER_VERTEX,
        },
    );
    if forward {
        f.fixed_bytes = FORWARD_FIXED_BYTES;
    }
    if gpu {
        f.bytes_per_pixel += GPU_BYTES_PER_PIXEL;
        f.bytes_per_vertex += GPU_BYTES_PER_VERTEX;
    }
    f
}

/// What `report` (`cost` = [`PixelCost::Report`]) or `sweep` ([`PixelCost::Sweep`]) holds: its
/// frames, its own share ([`HARNESS_BYTES`]) and the largest forward renderer of
/// `tessellations`.
pub fn harness_footprint<'s>(
    scene: &Scene,
    cost: PixelCost,
    tessellations: impl IntoIterator<Item = &'s Scene>,
) -> Footprint {
    Footprint {
        fixed_bytes: HARNESS_BYTES,
        ..scene_footprint(
            scene,
            scene_pixels(scene),
            cost,
            tessellations,
            FORWARD_BYTES_PER_VERTEX,
        )
    }
}

/// What the scene's images hold (bytes): each distinct texture's planes, 12 bytes a texel and
/// their padding (loaded once, shared by both renderers).
pub fn texture_bytes(scene: &Scene) -> u64 {
    use crate::scene::{Environment, Material, Pattern, Shape};
    use std::sync::Arc;
    let mut seen: Vec<*const crate::scene::Texture> = Vec::new();
    let mut total = 0u64;
    let mut add = |t: &Arc<crate::scene::Texture>| {
        if !seen.contains(&Arc::as_ptr(t)) {
            seen.push(Arc::as_ptr(t));
            total = total.saturating_add(t.bytes());
        }
    };
    if let Environment::Map(t) = &scene.environment {
        add(t);
    }
    let mut material = |m: &Material| {
        if let Pattern::Image(t) = &m.pattern {
            add(t);
        }
        if let Some(t) = &m.lightmap {
            add(t);
        }
    };
    for o in &scene.objects {
        material(&o.material);
        if let Shape::Mesh(mesh) = &o.shape {
            mesh.materials.iter().for_each(&mut material);
        }
    }
    total
}

/// The scene's camera resolution in pixels.
pub fn scene_pixels(scene: &Scene) -> u64 {
    scene.camera.width as u64 * scene.camera.height as u64
}

/// A command that would hold more memory than the budget allows.
#[derive(Debug, thiserror::Error)]
#[error("{what} would hold about {} ({held}), above the memory budget of {}: lower {lower}, or raise the budget with --max-memory <GiB>", size(*.need), size(*.budget))]
pub struct OverBudget {
    pub what: String,
    /// The estimate and the budget (bytes).
    pub need: u64,
    pub budget: u64,
    pub held: String,
    pub lower: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_saturates_and_names_the_largest_part() {
        let f = Footprint {
            pixels: u64::MAX,
            bytes_per_pixel: PixelCost::Frame as u64,
            vertices: 10,
            bytes_per_vertex: FORWARD_BYTES_PER_VERTEX,
            ..Default::default()
        };
        assert_eq!(f.bytes(), u64::MAX);
        let e = f.check("render x.toml").unwrap_err();
        assert!(e.to_string().starts_with("render x.toml would hold about"));
        assert!(e.to_string().contains("lower the resolution"), "{e}");
        let small = Footprint {
            pixels: 320 * 240,
            bytes_per_pixel: PixelCost::Report as u64,
            ..Default::default()
        };
        assert!(small.check("report").is_ok());
        // The GPU driver's share, which another test may load meanwhile.
        let (d0, b, d1) = (driver_bytes(), small.bytes(), driver_bytes());
        assert!([d0, d1].contains(&(b - BASE - 320 * 240 * 900)), "{b}");
        assert_eq!(size(BASE + 320 * 240 * 900), "114 MiB");
        assert_eq!(size(3 << 29), "1.50 GiB");
    }
}
