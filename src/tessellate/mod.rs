//! Virtual objects (paper \[MNG13\] §3.1, §4.2): every object split into simple pieces (a box into
//! six faces, a sphere into six cube-map patches, a cylinder into four side quarters and two caps,
//! a mesh into its triangles), each tessellated into a grid that is finer the closer the piece is
//! to the mirror; per-vertex neighbour counts; and the CPVV labels and schedule.
//!
//! **Distance rule.** A piece at distance `d` from the mirror's bounding sphere gets
//! `n = clamp(⌈base · max(1, falloff/d)⌉, base, max)` cells per side (rectangular pieces split `n`
//! by their aspect ratio so that cells stay near square; triangles get `n` segments per edge). A
//! far square quad at the default `base = 4` is the paper's 4 × 4 grid: 25 vertices, 32 triangles.
//!
//! **Neighbours and CPVV.** A vertex's neighbours are the grid vertices next to it in the piece's
//! parameter lattice (±1 in either index): 4 inside a piece, fewer on its border. Vertices with
//! fewer than four neighbours (borders) and the vertices of animated objects are the Constantly
//! Projected Virtual Vertices; the others are re-projected on the [`CpvvParams`] policy.
//!
//! Positions, normals and uvs are in the object's frame; `world_from_object(frame)` places them.

use crate::scene::{Object, Scene, Shape};
use glam::{DAffine3, DVec3};
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;

/// Tessellation knobs (see the module docs for the rule).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TessellationParams {
    /// Cells per side of a piece far from the mirror (the paper's 4).
    pub base_level: u32,
    /// Distance (scene units) below which pieces get finer, as `falloff / d`.
    pub falloff_distance: f64,
    /// The finest level.
    pub max_level: u32,
    /// The most virtual vertices a scene may have; more is refused up front.
    pub vertex_cap: u64,
}

impl Default for TessellationParams {
    fn default() -> Self {
        Self {
            base_level: 4,
            falloff_distance: 2.0,
            max_level: 64,
            vertex_cap: 4_000_000,
        }
    }
}

/// CPVV policy: constant vertices every frame, the others every `refresh_every` frames and
/// whenever the camera has moved more than `move_threshold` (scene units; 0 = off) since they
/// were last projected. Disabled: every vertex every frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CpvvParams {
    pub enabled: bool,
    pub refresh_every: u32,
    pub move_threshold: f64,
}

impl Default for CpvvParams {
    fn default() -> Self {
        Self {
            enabled: true,
            refresh_every: 8,
            move_threshold: 0.0,
        }
    }
}

/// Errors of the tessellation stage.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum TessellateError {
    #[error("the virtual objects would have {estimate} vertices, above tessellation.vertex_cap = {cap}: lower tessellation.base_level, max_level or falloff_distance (or an object's own `tessellation`), or raise tessellation.vertex_cap (at most 16000000)")]
    VertexCap { estimate: u64, cap: u64 },
}

/// One simple piece of an object, a patch over `[0, 1]²` (or the unit triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Patch {
    /// `origin + s du + t dv` (planar), uv = (s, t).
    Quad { origin: DVec3, du: DVec3, dv: DVec3 },
    /// Cube face `face` (0..6: +x, −x, +y, −y, +z, −z) projected onto the sphere of `radius`.
    SphereFace { face: u8, radius: f64 },
    /// Quarter `q` (0..4) of a cylinder's side, azimuth `[q π/2, (q+1) π/2]`, height `[0, h]`.
    CylinderSide {
        quarter: u8,
        radius: f64,
        height: f64,
    },
    /// A disc at height `z` with normal `±z` (`up`), the square `[−1, 1]²` mapped onto it by the
    /// elliptical grid mapping `x = u √(1 − v²/2)`, `y = v √(1 − u²/2)`.
    Disc { radius: f64, z: f64, up: bool },
    /// A mesh triangle (corners, corner uvs), lattice of barycentric coordinates.
    Triangle {
        corners: [DVec3; 3],
        uvs: [[f64; 2]; 3],
        material: u32,
    },
}

/// A surface sample: position, unit normal (object frame), uv.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub position: DVec3,
    pub normal: DVec3,
    pub uv: [f64; 2],
}

impl Patch {
    /// The patch at parameters `(s, t) ∈ [0, 1]²` (for a triangle, barycentrics `(s, t)` of
    /// corners 1 and 2 with `s + t ≤ 1`).
    pub fn eval(&self, s: f64, t: f64) -> Sample {
        match *self {
            Patch::Quad { origin, du, dv } => Sample {
                position: origin + du * s + dv * t,
                normal: du.cross(dv).normalize(),
                uv: [s, t],
            },
            Patch::SphereFace { face, radius } => {
                let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
                let c = match face {
                    0 => DVec3::new(1.0, a, b),
                    1 => DVec3::new(-1.0, -a, b),
                    2 => DVec3::new(-a, 1.0, b),
                    3 => DVec3::new(a, -1.0, b),
                    4 => DVec3::new(a, b, 1.0),
                    _ => DVec3::new(a, -b, -1.0),
                };
                let n = c.normalize();
                Sample {
                    position: n * radius,
                    normal: n,
                    uv: [s, t],
                }
            }
            Patch::CylinderSide {
                quarter,
                radius,
                height,
            } => {
                let phi = (quarter as f64 + s) * FRAC_PI_2;
                let n = DVec3::new(phi.cos(), phi.sin(), 0.0);
                Sample {
                    position: n * radius + DVec3::Z * (t * height),
                    normal: n,
                    uv: [(quarter as f64 + s) / 4.0, t],
                }
            }
            Patch::Disc { radius, z, up } => {
                let (u, v) = (2.0 * s - 1.0, 2.0 * t - 1.0);
                let (u, v) = if up { (u, v) } else { (v, u) }; // keep the winding outward
                let x = u * (1.0 - 0.5 * v * v).sqrt();
                let y = v * (1.0 - 0.5 * u * u).sqrt();
                Sample {
                    position: DVec3::new(x * radius, y * radius, z),
                    normal: if up { DVec3::Z } else { -DVec3::Z },
                    uv: [0.5 * (x + 1.0), 0.5 * (y + 1.0)],
                }
            }
            Patch::Triangle { corners, uvs, .. } => {
                let w = 1.0 - s - t;
                let uv = [
                    w * uvs[0][0] + s * uvs[1][0] + t * uvs[2][0],
                    w * uvs[0][1] + s * uvs[1][1] + t * uvs[2][1],
                ];
                Sample {
                    position: corners[0] * w + corners[1] * s + corners[2] * t,
                    normal: (corners[1] - corners[0])
                        .cross(corners[2] - corners[0])
                        .normalize(),
                    uv,
                }
            }
        }
    }

    /// Side lengths `(along s, along t)` of the patch, for the aspect split.
    fn side_lengths(&self) -> (f64, f64) {
        match *self {
            Patch::Quad { du, dv, .. } => (du.length(), dv.length()),
            Patch::SphereFace { .. } | Patch::Disc { .. } | Patch::Triangle { .. } => (1.0, 1.0),
            Patch::CylinderSide { radius, height, .. } => (radius * FRAC_PI_2, height),
        }
    }

    pub fn is_triangle(&self) -> bool {
        matches!(self, Patch::Triangle { .. })
    }

    /// Whether the patch is planar (its tessellation reproduces the surface exactly).
    pub fn is_planar(&self) -> bool {
        matches!(
            self,
            Patch::Quad { .. } | Patch::Disc { .. } | Patch::Triangle { .. }
        )
    }
}

/// The simple pieces of a shape, in the object's frame.
pub fn patches(shape: &Shape) -> Vec<Patch> {
    match shape {
        Shape::Quad { width, height } => vec![Patch::Quad {
            origin: DVec3::new(-0.5 * width, -0.5 * height, 0.0),
            du: DVec3::X * *width,
            dv: DVec3::Y * *height,
        }],
        Shape::Box { size } => {
            let h = *size * 0.5;
            // For each face: origin corner and edges with du × dv along the outward normal.
            let faces = [
                (
                    DVec3::new(h.x, -h.y, -h.z),
                    DVec3::Y * size.y,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, h.y, -h.z),
                    -DVec3::Y * size.y,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(h.x, h.y, -h.z),
                    -DVec3::X * size.x,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, -h.y, -h.z),
                    DVec3::X * size.x,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, -h.y, h.z),
                    DVec3::X * size.x,
                    DVec3::Y * size.y,
                ),
                (
                    DVec3::new(-h.x, h.y, -h.z),
                    DVec3::X * size.x,
                    -DVec3::Y * size.y,
                ),
            ];
            faces
                .iter()
                .map(|&(origin, du, dv)| Patch::Quad { origin, du, dv })
                .collect()
        }
        Shape::Sphere { radius } => (0..6)
            .map(|face| Patch::SphereFace {
                face,
                radius: *radius,
            })
            .collect(),
        Shape::Cylinder { radius, height } => {
            let mut v: Vec<Patch> = (0..4)
                .map(|quarter| Patch::CylinderSide {
                    quarter,
                    radius: *radius,
                    height: *height,
                })
                .collect();
            v.push(Patch::Disc {
                radius: *radius,
                z: 0.0,
                up: false,
            });
            v.push(Patch::Disc {
                radius: *radius,
                z: *height,
                up: true,
            });
            v
        }
        Shape::Disc { radius } => vec![Patch::Disc {
            radius: *radius,
            z: 0.0,
            up: true,
        }],
        Shape::Mesh(m) => m
            .positions
            .iter()
            .zip(&m.uvs)
            .zip(&m.material)
            .map(|((c, uv), mat)| Patch::Triangle {
                corners: *c,
                uvs: *uv,
                material: *mat,
            })
            .collect(),
    }
}

/// Grid cells `(n_s, n_t)` of a patch at level `n` (near-square cells).
pub fn grid_cells(patch: &Patch, n: u32) -> (u32, u32) {
    if patch.is_triangle() {
        return (n, n);
    }
    let (ls, lt) = patch.side_lengths();
    let r = (ls / lt).sqrt();
    let ns = ((n as f64 * r).round() as u32).max(1);
    let nt = ((n as f64 / r).round() as u32).max(1);
    (ns, nt)
}

/// The highest tessellation level anything accepts (scene files, `--levels`, `--tessellation`):
/// a 4096 × 4096 lattice is 16.8 M vertices, beyond any vertex cap.
pub const MAX_LEVEL: u32 = 4096;

/// The highest `vertex_cap` a scene may set: 16 M virtual vertices (about 1.5 GiB of per-vertex
/// state in the forward renderer).
pub const MAX_VERTEX_CAP: u64 = 16_000_000;

/// Vertices and triangles of a patch tessellated with `cells` (saturating: an estimate, never a
/// wrapped count).
pub fn patch_counts(patch: &Patch, cells: (u32, u32)) -> (u64, u64) {
    let (a, b) = (cells.0 as u64, cells.1 as u64);
    if patch.is_triangle() {
        ((a + 1).saturating_mul(a + 2) / 2, a.saturating_mul(a))
    } else {
        (
            (a + 1).saturating_mul(b + 1),
            a.saturating_mul(b).saturating_mul(2),
        )
    }
}

/// The level the distance rule gives a piece at distance `d` from the mirror.
pub fn level_for_distance(p: &TessellationParams, d: f64) -> u32 {
    let ratio = (p.falloff_distance / d.max(1e-9 * p.falloff_distance)).max(1.0);
    let n = (p.base_level as f64 * ratio).ceil();
    (n.min(p.max_level as f64) as u32).clamp(p.base_level, p.max_level)
}

/// The mirror's bounding sphere (world frame): centre and radius.
pub fn mirror_bounds(scene: &Scene) -> (DVec3, f64) {
    mirror_bounds_of(&scene.mirror)
}

/// [`mirror_bounds`] of a mirror.
pub fn mirror_bounds_of(m: &crate::quadric::Mirror) -> (DVec3, f64) {
    let (z0, z1) = (m.extent.z_min, m.extent.z_max);
    let mut rho2: f64 = 0.0;
    for i in 0..=64 {
        let z = z0 + (z1 - z0) * i as f64 / 64.0;
        rho2 = rho2.max(m.quadric.radius_squared_at(z));
    }
    if let Some(a) = m.extent.aperture_radius {
        rho2 = rho2.min(a * a);
    }
    let half = 0.5 * (z1 - z0);
    let centre = m
        .world_from_mirror
        .transform_point3(DVec3::new(0.0, 0.0, 0.5 * (z0 + z1)));
    (centre, (rho2 + half * half).sqrt())
}

/// Distance from a patch (5 × 5 samples, placed by `world`) to the mirror's bounding sphere.
fn patch_distance(patch: &Patch, world: &DAffine3, bounds: (DVec3, f64)) -> f64 {
    let mut d = f64::INFINITY;
    for i in 0..=4 {
        for j in 0..=4 {
            let (s, t) = (i as f64 / 4.0, j as f64 / 4.0);
            if patch.is_triangle() && s + t > 1.0 {
                continue;
            }
            let p = world.transform_point3(patch.eval(s, t).position);
            d = d.min(((p - bounds.0).length() - bounds.1).max(0.0));
        }
    }
    d
}

/// One tessellated piece.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PieceInfo {
    pub object: u32,
    pub level: u32,
    pub cells: (u32, u32),
    /// Distance to the mirror's bounding sphere at frame 0 (scene units).
    pub distance: f64,
    pub first_vertex: u32,
    pub vertex_count: u32,
    /// The piece's triangles: `triangles[first_triangle..][..triangle_count]`.
    pub first_triangle: u32,
    pub triangle_count: u32,
    /// How the lattice is laid out and whether the surface is affine in its parameters.
    pub shape: PieceShape,
}

/// A piece's lattice, as [`VirtualMesh::direct_triangles`] needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum PieceShape {
    /// A quad whose position and uv are affine in its parameters `(s, t)` (the vertex of lattice
    /// point `(i, j)` is `first_vertex + j (n_s + 1) + i`): any lattice rectangle is drawn exactly
    /// by the two triangles of its corners — the same plane, the same affine uv, the same normal.
    AffineQuad,
    /// A mesh triangle (flat, uv affine in barycentrics): drawn exactly by its three corners.
    AffineTriangle,
    /// A curved piece (sphere face, cylinder side) or one whose outline the lattice only
    /// approximates (a disc): only its lattice triangles draw it as the reflection sees it.
    Curved,
}

/// The virtual objects of a scene, as one indexed mesh (object frames; see the module docs).
#[derive(Clone, Debug, Default)]
pub struct VirtualMesh {
    pub positions: Vec<DVec3>,
    pub normals: Vec<DVec3>,
    pub uvs: Vec<[f64; 2]>,
    /// Object index per vertex.
    pub object: Vec<u32>,
    /// Mesh material per vertex (0 = the object's material, k = the OBJ's material k − 1).
    pub material: Vec<u32>,
    pub neighbours: Vec<u8>,
    /// Constantly projected (border or animated).
    pub cpvv: Vec<bool>,
    pub triangles: Vec<[u32; 3]>,
    pub pieces: Vec<PieceInfo>,
}

impl VirtualMesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn cpvv_count(&self) -> usize {
        self.cpvv.iter().filter(|&&c| c).count()
    }

    /// World positions at `frame`.
    pub fn world_positions(&self, scene: &Scene, frame: u32) -> Vec<DVec3> {
        let xf: Vec<DAffine3> = scene
            .objects
            .iter()
            .map(|o| o.world_from_object(frame))
            .collect();
        self.positions
            .iter()
            .zip(&self.object)
            .map(|(p, &o)| xf[o as usize].transform_point3(*p))
            .collect()
    }

    /// [`VirtualMesh::world_positions`] and [`VirtualMesh::world_normals`] at `frame` into
    /// `world` and `normals`, which hold them at `last` (`None`: they hold nothing yet): only
    /// the vertices of objects that move between the two frames (animated ones) are transformed
    /// again.
    pub fn update_world(
        &self,
        scene: &Scene,
        (last, frame): (Option<u32>, u32),
        world: &mut Vec<DVec3>,
        normals: &mut Vec<DVec3>,
    ) {
        let fresh = last.is_none() || world.len() != self.positions.len();
        if fresh {
            *world = self.world_positions(scene, frame);
            *normals = self.world_normals(scene, frame);
            return;
        }
        if last == Some(frame) {
            return;
        }
        let moving: Vec<Option<(DAffine3, glam::DQuat)>> = scene
            .objects
            .iter()
            .map(|o| {
                o.animation
                    .is_some()
                    .then(|| (o.world_from_object(frame), o.rotation_at(frame)))
            })
            .collect();
        if moving.iter().all(Option::is_none) {
            return;
        }
        for (k, &o) in self.object.iter().enumerate() {
            if let Some((xf, rot)) = &moving[o as usize] {
                world[k] = xf.transform_point3(self.positions[k]);
                normals[k] = *rot * self.normals[k];
            }
        }
    }

    /// Triangles that draw the same surface as [`VirtualMesh::triangles`] for a camera, as few as
    /// the surface allows, passed to `emit`. An affine piece (a quad or a mesh triangle: position,
    /// uv and normal affine in the lattice parameters) is exactly the triangles of its corners,
    /// used when `corner_ok` holds at every corner (the caller's test: in front of the camera and
    /// near the image, where its rasteriser draws a triangle exactly); otherwise a quad is split
    /// along its longer side into lattice rectangles, down to single cells, and a mesh triangle
    /// falls back to its lattice. Curved pieces are their lattice. The vertices are the lattice's
    /// own, and a rectangle's two triangles are wound and split as its cells' are.
    ///
    /// The camera's direct view needs no finer mesh than this (the lattice is what the
    /// reflection needs): the toy room's walls and floor become a few dozen triangles instead of
    /// thousands.
    pub fn direct_triangles(
        &self,
        corner_ok: impl Fn(u32) -> bool,
        mut emit: impl FnMut([u32; 3]),
    ) {
        for pc in &self.pieces {
            let lattice = &self.triangles
                [pc.first_triangle as usize..(pc.first_triangle + pc.triangle_count) as usize];
            match pc.shape {
                PieceShape::AffineQuad => {
                    let (ns, nt) = pc.cells;
                    let idx = |i: u32, j: u32| pc.first_vertex + j * (ns + 1) + i;
                    // Lattice rectangles [i0, i1] × [j0, j1] (cells) still to draw.
                    let mut stack = vec![(0, ns, 0, nt)];
                    while let Some((i0, i1, j0, j1)) = stack.pop() {
                        let (a, b, c, d) = (idx(i0, j0), idx(i1, j0), idx(i1, j1), idx(i0, j1));
                        let single = i1 - i0 == 1 && j1 - j0 == 1;
                        if single || [a, b, c, d].into_iter().all(&corner_ok) {
                            emit([a, b, c]);
                            emit([a, c, d]);
                        } else if i1 - i0 >= j1 - j0 {
                            let m = (i0 + i1) / 2;
                            stack.push((i0, m, j0, j1));
                            stack.push((m, i1, j0, j1));
                        } else {
                            let m = (j0 + j1) / 2;
                            stack.push((i0, i1, j0, m));
                            stack.push((i0, i1, m, j1));
                        }
                    }
                }
                PieceShape::AffineTriangle => {
                    // Lattice points (0, 0), (n, 0), (0, n): the first vertex, the end of the
                    // first row, the last vertex.
                    let corners = [
                        pc.first_vertex,
                        pc.first_vertex + pc.cells.0,
                        pc.first_vertex + pc.vertex_count - 1,
                    ];
                    if corners.into_iter().all(&corner_ok) {
                        emit(corners);
                    } else {
                        lattice.iter().for_each(|t| emit(*t));
                    }
                }
                PieceShape::Curved => lattice.iter().for_each(|t| emit(*t)),
            }
        }
    }

    /// World (unit) normals at `frame`.
    pub fn world_normals(&self, scene: &Scene, frame: u32) -> Vec<DVec3> {
        let rot: Vec<glam::DQuat> = scene.objects.iter().map(|o| o.rotation_at(frame)).collect();
        self.normals
            .iter()
            .zip(&self.object)
            .map(|(n, &o)| rot[o as usize] * *n)
            .collect()
    }
}

/// A piece with its chosen level and its distance to the mirror.
type PlannedPiece = (Patch, u32, f64);

/// The level chosen for each piece of an object.
fn object_levels(
    obj: &Object,
    params: &TessellationParams,
    bounds: (DVec3, f64),
) -> Vec<PlannedPiece> {
    let world = obj.world_from_object(0);
    patches(&obj.shape)
        .into_iter()
        .map(|p| {
            let d = patch_distance(&p, &world, bounds);
            let n = obj
                .tessellation
                .unwrap_or_else(|| level_for_distance(params, d));
            (p, n, d)
        })
        .collect()
}

/// Every object's pieces and levels.
fn plan(scene: &Scene) -> Vec<(u32, Vec<PlannedPiece>)> {
    let bounds = mirror_bounds(scene);
    scene
        .objects
        .iter()
        .map(|o| (o.id, object_levels(o, &scene.tessellation, bounds)))
        .collect()
}

/// The plan's vertex count (saturating: an estimate, never a wrapped count).
fn plan_vertices(plan: &[(u32, Vec<PlannedPiece>)]) -> u64 {
    plan.iter()
        .flat_map(|(_, ps)| ps.iter())
        .map(|(p, n, _)| patch_counts(p, grid_cells(p, *n)).0)
        .fold(0u64, u64::saturating_add)
}

/// How many virtual vertices [`tessellate`] would make for the scene, without building them
/// (and without the vertex cap's check).
pub fn vertex_estimate(scene: &Scene) -> u64 {
    plan_vertices(&plan(scene))
}

/// Every object's pieces and levels, refused (before anything is allocated) when the mesh
/// would exceed the vertex cap.
fn checked_plan(scene: &Scene) -> Result<Vec<(u32, Vec<PlannedPiece>)>, TessellateError> {
    let plan = plan(scene);
    let estimate = plan_vertices(&plan);
    let cap = scene.tessellation.vertex_cap;
    if estimate > cap {
        return Err(TessellateError::VertexCap { estimate, cap });
    }
    Ok(plan)
}

/// Whether the scene's virtual mesh fits its vertex cap, without building it.
pub fn check_vertex_cap(scene: &Scene) -> Result<(), TessellateError> {
    checked_plan(scene).map(|_| ())
}

/// Tessellates every object of the scene into its virtual mesh, refusing up front (before
/// allocating) a mesh above the vertex cap.
pub fn tessellate(scene: &Scene) -> Result<VirtualMesh, TessellateError> {
    let plan = checked_plan(scene)?;
    let mut mesh = VirtualMesh::default();
    for (object, pieces) in plan {
        let animated = scene.objects[object as usize].animation.is_some();
        for (patch, n, distance) in pieces {
            let cells = grid_cells(&patch, n);
            let first = mesh.positions.len() as u32;
            let first_triangle = mesh.triangles.len() as u32;
            append_patch(&mut mesh, &patch, cells, object, animated);
            mesh.pieces.push(PieceInfo {
                object,
                level: n,
                cells,
                distance,
                first_vertex: first,
                vertex_count: mesh.positions.len() as u32 - first,
                first_triangle,
                triangle_count: mesh.triangles.len() as u32 - first_triangle,
                shape: match patch {
                    Patch::Quad { .. } => PieceShape::AffineQuad,
                    Patch::Triangle { .. } => PieceShape::AffineTriangle,
                    _ => PieceShape::Curved,
                },
            });
        }
    }
    Ok(mesh)
}

/// Appends one patch's lattice: vertices, neighbour counts, CPVV labels and triangles (wound so
/// that the geometric normal is the patch's outward normal).
fn append_patch(
    mesh: &mut VirtualMesh,
    patch: &Patch,
    cells: (u32, u32),
    object: u32,
    animated: bool,
) {
    let first = mesh.positions.len() as u32;
    let material = match patch {
        Patch::Triangle { material, .. } => *material,
        _ => 0,
    };
    let mut push = |s: f64, t: f64, nb: u8| {
        let smp = patch.eval(s, t);
        mesh.positions.push(smp.position);
        mesh.normals.push(smp.normal);
        mesh.uvs.push(smp.uv);
        mesh.object.push(object);
        mesh.material.push(material);
        mesh.neighbours.push(nb);
        mesh.cpvv.push(nb < 4 || animated);
    };
    if patch.is_triangle() {
        let n = cells.0;
        // Lattice (i, j), i + j ≤ n, barycentrics (i/n, j/n); row-major in j.
        let inside = |i: i64, j: i64| i >= 0 && j >= 0 && i + j <= n as i64;
        for j in 0..=n {
            for i in 0..=(n - j) {
                let (ii, jj) = (i as i64, j as i64);
                let nb = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .filter(|(di, dj)| inside(ii + di, jj + dj))
                    .count() as u8;
                push(i as f64 / n as f64, j as f64 / n as f64, nb);
            }
        }
        // Row k holds n + 1 − k vertices, so row j starts at j (n + 1) − j (j − 1)/2.
        let idx = |i: u32, j: u32| first + j * (n + 1) - j * j.saturating_sub(1) / 2 + i;
        for j in 0..n {
            for i in 0..(n - j) {
                let (a, b, c) = (idx(i, j), idx(i + 1, j), idx(i, j + 1));
                mesh.triangles.push([a, b, c]);
                if i + 1 < n - j {
                    let d = idx(i + 1, j + 1);
                    mesh.triangles.push([b, d, c]);
                }
            }
        }
    } else {
        let (ns, nt) = cells;
        for j in 0..=nt {
            for i in 0..=ns {
                let nb = (i > 0) as u8 + (i < ns) as u8 + (j > 0) as u8 + (j < nt) as u8;
                push(i as f64 / ns as f64, j as f64 / nt as f64, nb);
            }
        }
        let idx = |i: u32, j: u32| first + j * (ns + 1) + i;
        for j in 0..nt {
            for i in 0..ns {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                mesh.triangles.push([a, b, c]);
                mesh.triangles.push([a, c, d]);
            }
        }
    }
}

/// A triangle of the scene's real geometry (world frame) with its shading attributes.
#[derive(Clone, Copy, Debug)]
pub struct RealTriangle {
    pub positions: [DVec3; 3],
    pub normals: [DVec3; 3],
    pub uvs: [[f64; 2]; 3],
    /// Object index (`objects.len()` = particles).
    pub object: u32,
    pub material: u32,
}

/// The objects' own triangles (world frame at `frame`), for the ray-traced reference: planar
/// pieces exactly (two triangles per quad, the mesh's triangles), curved primitives at the fixed
/// `curved_level` (vertices and normals on the analytic surface).
pub fn object_triangles(scene: &Scene, frame: u32, curved_level: u32) -> Vec<RealTriangle> {
    let mut out = Vec::new();
    for obj in &scene.objects {
        let world = obj.world_from_object(frame);
        let rot = obj.rotation_at(frame);
        for patch in patches(&obj.shape) {
            let n = match patch {
                Patch::Quad { .. } | Patch::Triangle { .. } => 1,
                _ => curved_level,
            };
            let mut m = VirtualMesh::default();
            append_patch(&mut m, &patch, grid_cells(&patch, n), obj.id, false);
            for t in &m.triangles {
                let k = t.map(|k| k as usize);
                out.push(RealTriangle {
                    positions: k.map(|k| world.transform_point3(m.positions[k])),
                    normals: k.map(|k| rot * m.normals[k]),
                    uvs: k.map(|k| m.uvs[k]),
                    object: obj.id,
                    material: m.material[k[0]],
                });
            }
        }
    }
    out
}

/// The particles alive at `frame` as camera-facing squares (corners counter-clockwise seen from
/// the camera, uv over the unit square), the same geometry for both renderers.
pub fn particle_quads(scene: &Scene, frame: u32) -> Vec<[Sample; 4]> {
    let Some(e) = &scene.emitter else {
        return Vec::new();
    };
    let (f, r, u) = scene.camera_at(frame).basis();
    e.particles_at(frame)
        .iter()
        .map(|p| {
            let h = 0.5 * p.size;
            let corner = |a: f64, b: f64, uv: [f64; 2]| Sample {
                position: p.center + r * (a * h) + u * (b * h),
                normal: -f,
                uv,
            };
            [
                corner(-1.0, -1.0, [0.0, 0.0]),
                corner(1.0, -1.0, [1.0, 0.0]),
                corner(1.0, 1.0, [1.0, 1.0]),
                corner(-1.0, 1.0, [0.0, 1.0]),
            ]
        })
        .collect()
}

/// How many triangles [`scene_triangles`] makes at any frame, without making them (saturating;
/// the particles counted at the most that can be alive).
pub fn reference_triangle_estimate(scene: &Scene) -> u64 {
    let objects = scene
        .objects
        .iter()
        .flat_map(|o| patches(&o.shape))
        .map(|patch| {
            let n = match patch {
                Patch::Quad { .. } | Patch::Triangle { .. } => 1,
                _ => REFERENCE_CURVED_LEVEL,
            };
            patch_counts(&patch, grid_cells(&patch, n)).1
        })
        .fold(0u64, u64::saturating_add);
    let particles = scene.emitter.as_ref().map_or(0, |e| e.max_alive());
    objects.saturating_add(particles.saturating_mul(2))
}

/// All triangles the reference traces at `frame`: the objects' and the particles'.
pub fn scene_triangles(scene: &Scene, frame: u32) -> Vec<RealTriangle> {
    let mut tris = object_triangles(scene, frame, REFERENCE_CURVED_LEVEL);
    let particles = scene.objects.len() as u32;
    for q in particle_quads(scene, frame) {
        for idx in [[0, 1, 2], [0, 2, 3]] {
            tris.push(RealTriangle {
                positions: idx.map(|k| q[k].position),
                normals: idx.map(|k| q[k].normal),
                uvs: idx.map(|k| q[k].uv),
                object: particles,
                material: 0,
            });
        }
    }
    tris
}

/// Which vertices each frame projects under the CPVV policy (data, so the report can count it).
#[derive(Clone, Debug)]
pub struct CpvvSchedule {
    params: CpvvParams,
    constant: Vec<bool>,
    last_frame: Vec<Option<u32>>,
    last_eye: Vec<DVec3>,
}

/// Per-frame schedule counts.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ScheduleCounts {
    pub frame: u32,
    pub total: usize,
    pub constant: usize,
    pub projected: usize,
}

impl CpvvSchedule {
    pub fn new(mesh: &VirtualMesh, params: CpvvParams) -> Self {
        let n = mesh.vertex_count();
        Self {
            params,
            constant: mesh.cpvv.clone(),
            last_frame: vec![None; n],
            last_eye: vec![DVec3::ZERO; n],
        }
    }

    /// The vertices frame `frame` (camera at `eye`) must project, recording them as projected.
    pub fn vertices_for_frame(&mut self, frame: u32, eye: DVec3) -> Vec<u32> {
        let p = self.params;
        let mut out = Vec::new();
        for v in 0..self.constant.len() {
            let due = !p.enabled
                || self.constant[v]
                || match self.last_frame[v] {
                    None => true,
                    Some(last) => {
                        frame.saturating_sub(last) >= p.refresh_every
                            || frame < last
                            || (p.move_threshold > 0.0
                                && (eye - self.last_eye[v]).length() > p.move_threshold)
                    }
                };
            if due {
                self.last_frame[v] = Some(frame);
                self.last_eye[v] = eye;
                out.push(v as u32);
            }
        }
        out
    }

    pub fn counts(&self, frame: u32, projected: usize) -> ScheduleCounts {
        ScheduleCounts {
            frame,
            total: self.constant.len(),
            constant: self.constant.iter().filter(|&&c| c).count(),
            projected,
        }
    }
}

/// What `catoptric check` prints about a scene.
#[derive(Clone, Debug, Serialize)]
pub struct SceneSummary {
    pub name: String,
    pub frames: u32,
    pub resolution: [u32; 2],
    pub mirror: String,
    pub objects: usize,
    /// The objects' own triangles (what the reference traces; curved primitives at level 32).
    pub triangles: usize,
    pub pieces: usize,
    pub virtual_vertices: usize,
    pub virtual_triangles: usize,
    pub cpvv_vertices: usize,
    pub particles_max: usize,
    pub lights: usize,
    pub effects: Vec<&'static str>,
    pub warnings: Vec<String>,
}

/// Level at which curved primitives are triangulated for the ray-traced reference.
pub const REFERENCE_CURVED_LEVEL: u32 = 32;

impl SceneSummary {
    pub fn of(scene: &Scene, mesh: &VirtualMesh) -> Self {
        let particles_max = scene.emitter.as_ref().map_or(0, |e| {
            (0..scene.frames)
                .map(|f| e.particles_at(f).len())
                .max()
                .unwrap_or(0)
        });
        Self {
            name: scene.name.clone(),
            frames: scene.frames,
            resolution: [scene.camera.width, scene.camera.height],
            mirror: format!(
                "{:?} A={} B={} C={}, z ∈ [{}, {}], {:?} face",
                scene.mirror.quadric.kind(),
                scene.mirror.quadric.a,
                scene.mirror.quadric.b,
                scene.mirror.quadric.c,
                scene.mirror.extent.z_min,
                scene.mirror.extent.z_max,
                scene.mirror.face
            ),
            objects: scene.objects.len(),
            triangles: object_triangles(scene, 0, REFERENCE_CURVED_LEVEL).len(),
            pieces: mesh.pieces.len(),
            virtual_vertices: mesh.vertex_count(),
            virtual_triangles: mesh.triangles.len(),
            cpvv_vertices: mesh.cpvv_count(),
            particles_max,
            lights: scene.lights.len(),
            effects: scene.effects().names(),
            warnings: scene.warnings.clone(),
        }
    }
}

impl std::fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "scene       {}", self.name)?;
        writeln!(
            f,
            "frames      {}  at {} × {} px",
            self.frames, self.resolution[0], self.resolution[1]
        )?;
        writeln!(f, "mirror      {}", self.mirror)?;
        writeln!(
            f,
            "objects     {} ({} triangles, {} lights)",
            self.objects, self.triangles, self.lights
        )?;
        writeln!(
            f,
            "virtual     {} vertices, {} triangles in {} pieces; CPVV {} ({:.1} %)",
            self.virtual_vertices,
            self.virtual_triangles,
            self.pieces,
            self.cpvv_vertices,
            100.0 * self.cpvv_vertices as f64 / self.virtual_vertices.max(1) as f64
        )?;
        if self.particles_max > 0 {
            writeln!(f, "particles   up to {} live", self.particles_max)?;
        }
        let effects = if self.effects.is_empty() {
            "none (flat colours, static)".to_string()
        } else {
            self.effects.join(", ")
        };
        writeln!(f, "effects     {effects}")?;
        for w in &self.warnings {
            writeln!(f, "warning     {w}")?;
        }
        Ok(())
    }
}
