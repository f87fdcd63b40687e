//! The virtual mesh: the distance rule's level per piece, the vertex-cap check before any
//! allocation, and the lattice of every piece with its CPVV labels.

use super::*;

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
pub(super) fn patch_distance(patch: &Patch, world: &DAffine3, bounds: (DVec3, f64)) -> f64 {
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
    /// A whole mesh, its triangles sharing their vertices ([`super::weld`]): flat faces, each
    /// drawn by its lattice triangles.
    AffineMesh,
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
                PieceShape::Curved | PieceShape::AffineMesh => {
                    lattice.iter().for_each(|t| emit(*t))
                }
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

/// What a piece is tessellated from: a patch's lattice, or a whole mesh's (one surface whose
/// triangles share their vertices, [`super::weld`]).
#[derive(Clone, Debug)]
pub enum Piece {
    Patch(Patch),
    Mesh(Arc<TriangleMesh>, Arc<Welded>),
}

impl Piece {
    /// Vertices and triangles of its lattice at level `n` (saturating).
    fn counts(&self, n: u32) -> (u64, u64) {
        match self {
            Piece::Patch(p) => patch_counts(p, grid_cells(p, n)),
            Piece::Mesh(_, w) => w.lattice_counts(n),
        }
    }
}

/// A piece with its chosen level and its distance to the mirror.
pub(super) type PlannedPiece = (Piece, u32, f64);

/// The level chosen for each piece of an object.
pub(super) fn object_levels(
    obj: &Object,
    params: &TessellationParams,
    bounds: (DVec3, f64),
) -> Vec<PlannedPiece> {
    let world = obj.world_from_object(0);
    let level = |d: f64| {
        obj.tessellation.unwrap_or_else(|| match params.rule {
            Rule::Distance => level_for_distance(params, d),
            // The error rule's coarse lattice, refined for the view (`refine`).
            Rule::Error => params.base_level,
        })
    };
    if let Shape::Mesh(m) = &obj.shape {
        // One piece, at the level of its nearest triangle.
        let d = patches(&obj.shape)
            .iter()
            .map(|p| patch_distance(p, &world, bounds))
            .fold(f64::INFINITY, f64::min);
        let piece = Piece::Mesh(m.clone(), Arc::new(Welded::of(m)));
        return vec![(piece, level(d), d)];
    }
    patches(&obj.shape)
        .into_iter()
        .map(|p| {
            let d = patch_distance(&p, &world, bounds);
            (Piece::Patch(p), level(d), d)
        })
        .collect()
}

/// Every object's pieces and levels.
pub(super) fn plan(scene: &Scene) -> Vec<(u32, Vec<PlannedPiece>)> {
    let bounds = mirror_bounds(scene);
    scene
        .objects
        .iter()
        .map(|o| (o.id, object_levels(o, &scene.tessellation, bounds)))
        .collect()
}

/// The plan's vertex count (saturating: an estimate, never a wrapped count).
pub(super) fn plan_vertices(plan: &[(u32, Vec<PlannedPiece>)]) -> u64 {
    plan_counts(plan).0
}

/// The plan's vertex and triangle counts (saturating).
pub(super) fn plan_counts(plan: &[(u32, Vec<PlannedPiece>)]) -> (u64, u64) {
    plan.iter()
        .flat_map(|(_, ps)| ps.iter())
        .map(|(p, n, _)| p.counts(*n))
        .fold((0u64, 0u64), |(v, t), (pv, pt)| {
            (v.saturating_add(pv), t.saturating_add(pt))
        })
}

/// How many virtual vertices the scene's virtual mesh can have, without building it (and
/// without the vertex cap's check): [`tessellate`]'s lattice, or under the error rule the most
/// its refinement may grow to ([`refine::refinement_cap`]).
pub fn vertex_estimate(scene: &Scene) -> u64 {
    let lattice = plan_vertices(&plan(scene));
    match scene.tessellation.rule {
        Rule::Distance => lattice,
        Rule::Error => refine::refinement_cap(&scene.tessellation, lattice),
    }
}

/// Every object's pieces and levels, refused (before anything is allocated) when the mesh
/// would exceed the vertex cap.
pub(super) fn checked_plan(
    scene: &Scene,
) -> Result<Vec<(u32, Vec<PlannedPiece>)>, TessellateError> {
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
        for (piece, n, distance) in pieces {
            let first = mesh.positions.len() as u32;
            let first_triangle = mesh.triangles.len() as u32;
            let (cells, shape) = match &piece {
                Piece::Patch(patch) => {
                    let cells = grid_cells(patch, n);
                    append_patch(&mut mesh, patch, cells, object, animated);
                    let shape = match patch {
                        Patch::Quad { .. } => PieceShape::AffineQuad,
                        Patch::Triangle { .. } => PieceShape::AffineTriangle,
                        _ => PieceShape::Curved,
                    };
                    (cells, shape)
                }
                Piece::Mesh(m, w) => {
                    append_mesh(&mut mesh, m, w, n, (object, animated));
                    ((n, n), PieceShape::AffineMesh)
                }
            };
            mesh.pieces.push(PieceInfo {
                object,
                level: n,
                cells,
                distance,
                first_vertex: first,
                vertex_count: mesh.positions.len() as u32 - first,
                first_triangle,
                triangle_count: mesh.triangles.len() as u32 - first_triangle,
                shape,
            });
        }
    }
    Ok(mesh)
}

/// Each piece's patch, in the order of [`VirtualMesh::pieces`] (what [`tessellate`] built them
/// from); `None` for a mesh, affine on each of its triangles.
pub fn piece_patches(scene: &Scene) -> Vec<Option<Patch>> {
    plan(scene)
        .into_iter()
        .flat_map(|(_, pieces)| {
            pieces.into_iter().map(|(p, _, _)| match p {
                Piece::Patch(p) => Some(p),
                Piece::Mesh(..) => None,
            })
        })
        .collect()
}

/// The lattice parameters `(s, t)` of a piece's vertices, in the order [`append_patch`] wrote
/// them.
pub(super) fn lattice_params(patch: &Patch, cells: (u32, u32)) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if patch.is_triangle() {
        let n = cells.0;
        for j in 0..=n {
            for i in 0..=(n - j) {
                out.push((i as f64 / n as f64, j as f64 / n as f64));
            }
        }
    } else {
        let (ns, nt) = cells;
        for j in 0..=nt {
            for i in 0..=ns {
                out.push((i as f64 / ns as f64, j as f64 / nt as f64));
            }
        }
    }
    out
}

/// Appends one patch's lattice: vertices, neighbour counts, CPVV labels and triangles (wound so
/// that the geometric normal is the patch's outward normal).
pub(super) fn append_patch(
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
