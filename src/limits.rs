//! The memory budget. Before a command allocates its frames, meshes or point lists it estimates
//! its peak resident memory from the sizes it is about to hold, and refuses (bad input, exit
//! code 2, nothing written) an estimate above the budget: 1 GiB unless the command line's
//! `--max-memory` says otherwise.
//!
//! The estimate is linear in what a command holds:
//!
//! ```text
//! bytes ≈ BASE + driver + pixels · b_pixel(command) + mesh vertices · b_vertex
//!              + 2 · mesh triangles · b_drawn + refined vertices · b_refine
//!              + traced scene triangles · b_triangle + points · b_point(command) + image bytes
//! ```
//!
//! plus what a command holds whatever the sizes ([`FORWARD_FIXED_BYTES`] for the forward
//! renderer, [`HARNESS_BYTES`] for `report` and `sweep`). A forward mesh's triangles are each
//! drawn at most twice, directly and in the mirror (a mesh seen whole does both). The mesh is
//! the distance rule's lattice, counted from the plan; under the error rule it is measured by
//! refining the coarse lattice for the first, middle and last frames the command renders
//! ([`crate::tessellate::mesh_size`]), since no formula of the scene's numbers says how many
//! vertices a view needs. `driver` is what loading the GPU driver left resident, measured when
//! it was loaded ([`crate::budget::noting_driver`]; 0 until a command probes for a GPU, and
//! where the system does not tell the resident size): about 48 MiB for Mesa's lavapipe.
//!
//! Each coefficient is the peak resident size per item measured on the shipped scenes (release
//! build, the system allocator, `/usr/bin/time -f %M`; heap profiles for the per-item split;
//! `docs/measurements.md`), rounded up, so that a run the budget admits stays under it and the
//! estimate stays within twice what is held.

pub use crate::budget::{
    budget, driver_bytes, peak_resident_bytes, set_budget, size, DEFAULT_BUDGET,
};
use crate::scene::Scene;
use crate::tessellate::{reference_triangle_estimate, sampled_frames, MeshSize};

/// Bytes every command holds beside its per-item state: the binary, the libraries, thread
/// stacks, allocator arenas, a small scene (measured: 13.4 MiB for a reference render of a
/// 12-triangle scene at 160 × 120).
pub const BASE: u64 = 12 << 20;

/// What a command holds per pixel (bytes): frame buffers, visibility and mirror buffers, the
/// encoders' copies while writing. Measured slopes (toy room, 320 × 240 to 1280 × 960): forward
/// 133–136, reference 121 (`render`); 260 (`sweep`, a reference frame beside each
/// configuration's); 728 (`report`, which keeps the reference at several sample counts, the
/// CPVV frames and the comparison maps).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelCost {
    /// `render`, `bench forward`, `bench reference`, `check`: one frame at a time.
    Frame = 160,
    /// `sweep`: the reference frame and one forward frame.
    Sweep = 320,
    /// `report`: the reference frames, the forward frames and the maps compared.
    Report = 900,
}

/// What a virtual mesh costs (bytes): per vertex, and per drawing of one of its triangles
/// (each is drawn at most twice: directly and in the mirror).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshCost {
    pub per_vertex: u64,
    pub per_drawn_triangle: u64,
}

impl MeshCost {
    /// The bytes of a mesh of `vertices` and `triangles` (each drawn twice), `refined` of its
    /// vertices carrying the error rule's refinement ([`REFINE_BYTES_PER_VERTEX`]); saturating.
    pub fn of(&self, vertices: u64, triangles: u64, refined: u64) -> u64 {
        [
            (vertices, self.per_vertex),
            (triangles, 2 * self.per_drawn_triangle),
            (refined, REFINE_BYTES_PER_VERTEX),
        ]
        .iter()
        .fold(0u64, |s, &(n, b)| s.saturating_add(n.saturating_mul(b)))
    }
}

/// The forward renderer's mesh for a frame of every output. Per vertex: the mesh, its solutions
/// on the mirror and past its rim, world positions and normals, the projection schedule; per
/// drawing of a triangle: its raster vertices, clipped pieces and set-up. Measured on the torus
/// mesh at level 8, which draws all of its 262 187 lattice triangles directly and in the mirror
/// (heap profile: set-ups 180 B a drawing, reflected and direct geometry 156 B; mesh and
/// renderer 408 B a vertex, 490 with the schedule and world positions; `docs/measurements.md`).
pub const FORWARD: MeshCost = MeshCost {
    per_vertex: 500,
    per_drawn_triangle: 360,
};

/// The same for the real-time RGB pass (`--outputs rgb`, `bench forward`), whose f32 shading
/// prepares every drawn triangle once more: measured 300 B more a drawing on the torus.
pub const FORWARD_RGB: MeshCost = MeshCost {
    per_vertex: 500,
    per_drawn_triangle: 680,
};

/// The virtual mesh alone, none of it drawn (`check`, `export`; measured 95 B a vertex).
pub const MESH_ONLY: MeshCost = MeshCost {
    per_vertex: 128,
    per_drawn_triangle: 0,
};

/// What the error rule's refinement holds per vertex of the refined mesh beside the
/// renderer's own (bytes): its triangles, edge table and tests, and their growth while a pass
/// splits. Measured: about 4 000 on the torus mesh from base level 8 (132 000 vertices, most of
/// them the lattice's: 766 MiB resident against 234 MiB for the same mesh under the distance
/// rule), about 3 000 of heap on a concave mirror's folds (`hard/concave_multi`, 38 872
/// vertices, the renderer's share included).
pub const REFINE_BYTES_PER_VERTEX: u64 = 4500;

/// What the GPU path adds per pixel (`--device gpu`): the visibility targets (triangle, depth
/// out, depth test: 12 B, in host memory under a software driver), their read-back buffers
/// (8 B), the host's copies (12 B) and the mask (5 B), rounded up.
pub const GPU_BYTES_PER_PIXEL: u64 = 64;

/// What the GPU path adds per virtual vertex: the kernel's input and output (32 B each), its
/// read-back (32 B), the mirror-frame copy (24 B), the rasteriser's vertices (20 B for each of
/// a triangle's corners, about two triangles per vertex), rounded up.
pub const GPU_BYTES_PER_VERTEX: u64 = 256;

/// What the forward renderer holds whatever the frame's size (bytes): its stages' buffers and
/// the allocator's pages for them.
pub const FORWARD_FIXED_BYTES: u64 = 10 << 20;

/// What `report` and `sweep` hold beside their frames and meshes (bytes): the reference
/// renderer kept beside the forward one, the comparison's and the plots' buffers, the
/// allocator's pages between configurations (`docs/measurements.md`).
pub const HARNESS_BYTES: u64 = 40 << 20;

/// Bytes per scene triangle that is traced: the loaded mesh, the triangles and their BVH
/// (measured 540 on the shipped scenes; the forward renderer holds them only for shadows).
pub const BYTES_PER_SCENE_TRIANGLE: u64 = 700;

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
    /// Triangles of the largest forward mesh, each drawn at most twice (directly and in the
    /// mirror), and what each drawing costs (bytes).
    pub triangles: u64,
    pub bytes_per_drawn_triangle: u64,
    /// Vertices of the error rule's refined mesh, each carrying the refinement's state as well
    /// ([`REFINE_BYTES_PER_VERTEX`]); 0 under the distance rule.
    pub refined_vertices: u64,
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
        let mesh = MeshCost {
            per_vertex: self.bytes_per_vertex,
            per_drawn_triangle: self.bytes_per_drawn_triangle,
        }
        .of(self.vertices, self.triangles, self.refined_vertices);
        [
            (self.pixels, self.bytes_per_pixel),
            (mesh, 1),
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
            eprintln!(
                "catoptric: {what}: estimated peak {need} bytes ({self:?}, driver_bytes: {})",
                driver_bytes()
            );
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
                self.triangles,
                2 * self.bytes_per_drawn_triangle,
                "virtual triangles",
                "the tessellation",
            ),
            (
                self.refined_vertices,
                REFINE_BYTES_PER_VERTEX,
                "refined vertices",
                "the tessellation or the error rule's target (a larger target_px)",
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

/// What rendering `scene` at `pixels` holds: the frames (`cost` per pixel), the costliest of
/// the forward meshes `meshes` (at `mesh_cost`; under the error rule with the refinement's
/// state), the particles' squares, the scene's triangles where they are traced (`traced`) and
/// its images.
pub fn scene_footprint(
    scene: &Scene,
    pixels: u64,
    cost: PixelCost,
    meshes: impl IntoIterator<Item = MeshSize>,
    (mesh_cost, traced): (MeshCost, bool),
) -> Footprint {
    // One renderer at a time: the mesh that costs most.
    let refine = |m: &MeshSize| if m.refined { m.vertices } else { 0 };
    let largest = meshes
        .into_iter()
        .max_by_key(|m| mesh_cost.of(m.vertices, m.triangles, refine(m)))
        .unwrap_or_default();
    let (vertices, triangles, refined) = (largest.vertices, largest.triangles, refine(&largest));
    // The particles' camera-facing squares: four vertices and two triangles each.
    let particles = scene.emitter.as_ref().map_or(0, |e| e.max_alive());
    Footprint {
        pixels,
        bytes_per_pixel: cost as u64,
        vertices: vertices.saturating_add(particles.saturating_mul(4)),
        bytes_per_vertex: mesh_cost.per_vertex,
        triangles: triangles.saturating_add(particles.saturating_mul(2)),
        bytes_per_drawn_triangle: mesh_cost.per_drawn_triangle,
        refined_vertices: refined,
        scene_triangles: match traced {
            true => reference_triangle_estimate(scene),
            false => 0,
        },
        texture_bytes: texture_bytes(scene),
        ..Default::default()
    }
}

/// The forward mesh of `scene` while frames `frames` of its path are rendered (in order from
/// the first; [`crate::tessellate::mesh_size`]), its trial refinements held to the vertices
/// the budget could hold.
pub fn mesh_size(scene: &Scene, frames: std::ops::Range<u32>) -> MeshSize {
    let per_vertex = FORWARD.per_vertex + REFINE_BYTES_PER_VERTEX + 4 * FORWARD.per_drawn_triangle;
    crate::tessellate::mesh_size(scene, &sampled_frames(frames), budget() / per_vertex)
}

/// What `catoptric render` (and the Python `Scene.render`) holds for one method rendering
/// `frames` (from the first): the forward renderer's frames, mesh, fixed share and shadow
/// rays' scene, with its GPU buffers when `gpu` (`rgb_only`: an RGB-only frame); or the ray
/// tracer's frames and scene.
pub fn render_footprint(
    scene: &Scene,
    frames: std::ops::Range<u32>,
    forward: bool,
    rgb_only: bool,
    gpu: bool,
) -> Footprint {
    if !forward {
        return scene_footprint(
            scene,
            scene_pixels(scene),
            PixelCost::Frame,
            [],
            (MESH_ONLY, true),
        );
    }
    let mut f = scene_footprint(
        scene,
        scene_pixels(scene),
        PixelCost::Frame,
        [mesh_size(scene, frames)],
        (
            if rgb_only { FORWARD_RGB } else { FORWARD },
            scene.effects().shadows,
        ),
    );
    f.fixed_bytes = FORWARD_FIXED_BYTES;
    if gpu {
        f.bytes_per_pixel += GPU_BYTES_PER_PIXEL;
        f.bytes_per_vertex += GPU_BYTES_PER_VERTEX;
    }
    f
}

/// What `report` (`cost` = [`PixelCost::Report`]) or `sweep` ([`PixelCost::Sweep`]) holds: its
/// frames, its own share ([`HARNESS_BYTES`]), the reference's scene and the largest forward
/// renderer of `meshes`.
pub fn harness_footprint(
    scene: &Scene,
    cost: PixelCost,
    meshes: impl IntoIterator<Item = MeshSize>,
) -> Footprint {
    Footprint {
        fixed_bytes: HARNESS_BYTES,
        ..scene_footprint(scene, scene_pixels(scene), cost, meshes, (FORWARD, true))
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
            bytes_per_vertex: FORWARD.per_vertex,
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
        assert_eq!(size(BASE + 320 * 240 * 900), "78 MiB");
        assert_eq!(size(3 << 29), "1.50 GiB");
    }

    #[test]
    fn a_mesh_counts_its_vertices_two_drawings_a_triangle_and_its_refinement() {
        let f = Footprint {
            vertices: 10,
            bytes_per_vertex: FORWARD.per_vertex,
            triangles: 20,
            bytes_per_drawn_triangle: FORWARD.per_drawn_triangle,
            refined_vertices: 10,
            ..Default::default()
        };
        let (d0, b, d1) = (driver_bytes(), f.bytes(), driver_bytes());
        let mesh = 10 * 500 + 2 * 20 * 360 + 10 * REFINE_BYTES_PER_VERTEX;
        assert!([d0, d1].contains(&(b - BASE - mesh)), "{b}");
        let refined = Footprint {
            refined_vertices: 1 << 20,
            ..f
        };
        let e = refined.check("render r.toml").unwrap_err().to_string();
        assert!(e.contains("(1048576 refined vertices, "), "{e}");
        assert!(
            e.contains("lower the tessellation or the error rule's target"),
            "{e}"
        );
    }
}
