//! An OBJ mesh as one surface: its triangles' corners welded into distinct vertices, its edges
//! shared by the triangles on both their sides, and the lattice of level `n` over it (each
//! triangle's barycentric lattice, the points on a shared edge made once).
//!
//! **Welding.** Two corners are one vertex when their position, uv and material are equal to
//! the bit (an OBJ's shared vertex, as [`crate::scene::TriangleMesh`] keeps it per corner); a uv
//! seam or a change of material keeps two vertices at one place, as the OBJ's own indices do.
//! An edge is shared by at most two triangles: a triangle that would be the third on one of its
//! edges (a non-manifold fan) keeps corners of its own, so that every edge of the welded mesh
//! has one side or two, as [`super::follow`]'s edge table needs.
//!
//! **Lattice of level n.** A vertex per welded vertex, `n − 1` per edge (at `k / n` from its
//! lower end), `(n − 1)(n − 2) / 2` inside each triangle; `n²` triangles a face, wound as the
//! face. Positions, uvs and materials are affine on each face, so every lattice point is exact.
//! A vertex's normal is the area-weighted mean of its faces' (the faces are drawn flat: the
//! renderer shades a mesh triangle with its own plane's normal).

use super::*;
use crate::scene::TriangleMesh;
use rustc_hash::FxHashMap;

/// A mesh's distinct vertices and edges.
#[derive(Clone, Debug, Default)]
pub struct Welded {
    /// Per face, its corners' vertices.
    pub corners: Vec<[u32; 3]>,
    /// Per vertex, the corner it was made from (`3 × face + corner`).
    pub origin: Vec<u32>,
    /// The distinct edges (lower vertex first) and the number of faces on each (1 or 2).
    pub edges: Vec<((u32, u32), u8)>,
}

impl Welded {
    /// Welds `mesh` (see the module docs).
    pub fn of(mesh: &TriangleMesh) -> Self {
        type Key = ([u64; 3], [u64; 2], u32);
        let mut index: FxHashMap<Key, u32> = FxHashMap::default();
        let mut edge_at: FxHashMap<(u32, u32), usize> = FxHashMap::default();
        let mut w = Welded::default();
        for (f, (pos, uv)) in mesh.positions.iter().zip(&mesh.uvs).enumerate() {
            let material = mesh.material[f];
            let keys: [Key; 3] = std::array::from_fn(|c| {
                (
                    pos[c].to_array().map(f64::to_bits),
                    uv[c].map(f64::to_bits),
                    material,
                )
            });
            // Corners already made, and whether an edge between two of them is full.
            let known = keys.map(|k| index.get(&k).copied());
            let full = (0..3).any(|c| match (known[c], known[(c + 1) % 3]) {
                (Some(a), Some(b)) => edge_at
                    .get(&(a.min(b), a.max(b)))
                    .is_some_and(|&e| w.edges[e].1 >= 2),
                _ => false,
            });
            let same = keys[0] == keys[1] || keys[1] == keys[2] || keys[2] == keys[0];
            let mut ids = [0u32; 3];
            for c in 0..3 {
                ids[c] = match known[c] {
                    Some(id) if !full && !same => id,
                    _ => {
                        let id = w.origin.len() as u32;
                        w.origin.push((3 * f + c) as u32);
                        // Corners of their own are not entered for later faces to share.
                        if !full && !same {
                            index.insert(keys[c], id);
                        }
                        id
                    }
                };
            }
            for k in edge_keys(ids) {
                match edge_at.get(&k) {
                    Some(&e) => w.edges[e].1 += 1,
                    None => {
                        edge_at.insert(k, w.edges.len());
                        w.edges.push((k, 1));
                    }
                }
            }
            w.corners.push(ids);
        }
        w
    }

    pub fn vertex_count(&self) -> usize {
        self.origin.len()
    }

    /// Vertices and triangles of the lattice of level `n` (saturating).
    pub fn lattice_counts(&self, n: u32) -> (u64, u64) {
        let n = n.max(1) as u64;
        let (v, e, f) = (
            self.vertex_count() as u64,
            self.edges.len() as u64,
            self.corners.len() as u64,
        );
        let inner = (n - 1).saturating_mul(n.saturating_sub(2)) / 2;
        (
            v.saturating_add(e.saturating_mul(n - 1))
                .saturating_add(f.saturating_mul(inner)),
            f.saturating_mul(n.saturating_mul(n)),
        )
    }
}

fn edge_keys(t: [u32; 3]) -> [(u32, u32); 3] {
    let k = |a: u32, b: u32| (a.min(b), a.max(b));
    [k(t[0], t[1]), k(t[1], t[2]), k(t[2], t[0])]
}

/// Appends the lattice of level `n` over `mesh` (welded as `w`) to `out`: vertices, neighbour
/// counts (3 on a border edge, 4 elsewhere), CPVV labels, triangles (see the module docs).
pub(super) fn append_mesh(
    out: &mut VirtualMesh,
    mesh: &TriangleMesh,
    w: &Welded,
    n: u32,
    (object, animated): (u32, bool),
) {
    let n = n.max(1);
    let first = out.positions.len() as u32;
    let corner = |o: u32| {
        let (f, c) = (o as usize / 3, o as usize % 3);
        (mesh.positions[f][c], mesh.uvs[f][c], mesh.material[f])
    };
    let face_normal = |f: usize| {
        let p = mesh.positions[f];
        (p[1] - p[0]).cross(p[2] - p[0])
    };
    // Vertex normals: area-weighted (the cross product's length is twice the area).
    let mut normal = vec![DVec3::ZERO; w.vertex_count()];
    for (f, ids) in w.corners.iter().enumerate() {
        for &v in ids {
            normal[v as usize] += face_normal(f);
        }
    }
    let mut border = vec![false; w.vertex_count()];
    for &((a, b), sides) in &w.edges {
        if sides < 2 {
            border[a as usize] = true;
            border[b as usize] = true;
        }
    }
    let mut push = |p: DVec3, nrm: DVec3, uv: [f64; 2], material: u32, on_border: bool| {
        out.positions.push(p);
        out.normals.push(nrm);
        out.uvs.push(uv);
        out.object.push(object);
        out.material.push(material);
        out.neighbours.push(if on_border { 3 } else { 4 });
        out.cpvv.push(on_border || animated);
    };
    for (v, &o) in w.origin.iter().enumerate() {
        let (p, uv, material) = corner(o);
        let fallback = face_normal(o as usize / 3).normalize_or(DVec3::Z);
        push(p, normal[v].normalize_or(fallback), uv, material, border[v]);
    }
    let lerp_uv = |a: [f64; 2], b: [f64; 2], s: f64| [0, 1].map(|c| a[c] + s * (b[c] - a[c]));
    // Edge e's points follow the vertices, n − 1 of them each.
    let mut edge_first: FxHashMap<(u32, u32), u32> = FxHashMap::default();
    for (e, &((a, b), sides)) in w.edges.iter().enumerate() {
        edge_first.insert(
            (a, b),
            first + (w.vertex_count() + e * (n as usize - 1)) as u32,
        );
        let ((pa, uva, material), (pb, uvb, _)) =
            (corner(w.origin[a as usize]), corner(w.origin[b as usize]));
        let (na, nb) = (normal[a as usize], normal[b as usize]);
        for k in 1..n {
            let s = k as f64 / n as f64;
            let nrm = na.lerp(nb, s).normalize_or(na.normalize_or(DVec3::Z));
            push(
                pa.lerp(pb, s),
                nrm,
                lerp_uv(uva, uvb, s),
                material,
                sides < 2,
            );
        }
    }
    for (f, ids) in w.corners.iter().enumerate() {
        append_face(
            out,
            (mesh, f),
            ids,
            (&edge_first, first),
            n,
            (object, animated),
        );
    }
}

/// One face's inner lattice points and its `n²` triangles.
fn append_face(
    out: &mut VirtualMesh,
    (mesh, f): (&TriangleMesh, usize),
    ids: &[u32; 3],
    (edge_first, first): (&FxHashMap<(u32, u32), u32>, u32),
    n: u32,
    (object, animated): (u32, bool),
) {
    let inner_first = out.positions.len() as u32;
    let (p, uv) = (mesh.positions[f], mesh.uvs[f]);
    let nrm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(DVec3::Z);
    for j in 1..n {
        for i in 1..n.saturating_sub(j) {
            let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
            let w0 = 1.0 - s - t;
            out.positions.push(p[0] * w0 + p[1] * s + p[2] * t);
            out.normals.push(nrm);
            out.uvs
                .push([0, 1].map(|c| w0 * uv[0][c] + s * uv[1][c] + t * uv[2][c]));
            out.object.push(object);
            out.material.push(mesh.material[f]);
            out.neighbours.push(4);
            out.cpvv.push(animated);
        }
    }
    // The point `k / n` along the edge from vertex `a` to `b`.
    let on_edge = |a: u32, b: u32, k: u32| -> u32 {
        match k {
            0 => first + a,
            k if k == n => first + b,
            _ if a < b => edge_first[&(a, b)] + k - 1,
            _ => edge_first[&(b, a)] + n - k - 1,
        }
    };
    // Row j of the inner points starts after rows 1..j, of n − 1 − j' points each.
    let inner = |i: u32, j: u32| {
        let before: u32 = (1..j).map(|r| n - 1 - r).sum();
        inner_first + before + i - 1
    };
    let idx = |i: u32, j: u32| -> u32 {
        if j == 0 {
            on_edge(ids[0], ids[1], i)
        } else if i == 0 {
            on_edge(ids[0], ids[2], j)
        } else if i + j == n {
            on_edge(ids[1], ids[2], j)
        } else {
            inner(i, j)
        }
    };
    for j in 0..n {
        for i in 0..(n - j) {
            let (a, b, c) = (idx(i, j), idx(i + 1, j), idx(i, j + 1));
            out.triangles.push([a, b, c]);
            if i + 1 < n - j {
                out.triangles.push([b, idx(i + 1, j + 1), c]);
            }
        }
    }
}
