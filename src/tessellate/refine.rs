//! The error rule (`[tessellation] rule = "error"`): the coarse lattice (every piece at
//! `base_level`) refined for one view until linear interpolation between exact vertices errs by
//! at most `target_px` on the screen.
//!
//! **Test.** For an edge `(a, b)` of a piece with lattice parameters `(s_a, t_a)`, `(s_b, t_b)`,
//! its midpoint on the surface is `M = patch((s_a + s_b)/2, (t_a + t_b)/2)` (the surface's own
//! point, not the chord's, so a curved piece is refined onto itself). With `R(·)` the reflection
//! point and `π(·)` the camera's projection (px), the edge's error is
//!
//! ```text
//! e(a, b) = | π(R(M)) − (π(R(a)) + π(R(b))) / 2 |
//! ```
//!
//! per image branch (a concave face's several images: each of `a`'s points is matched with the
//! nearest of `b`'s and `M`'s on the mirror), worst over the branches. A triangle whose three
//! edges pass is tested at its centre the same way against the mean of its corners' images. An
//! edge with both ends reflected but no point at its middle (the contour passes between) counts
//! as infinitely wrong, and so does an edge (or a triangle) with no end reflected but a
//! reflected middle (a part of the reflection that no drawn triangle holds: a floor seen in a
//! paraboloid between the vertices of a coarse lattice). An edge with an end that has no
//! reflection point crosses the mirror's boundary: the renderer's contour cuts (`forward::rim`)
//! solve the boundary exactly, but the part inside is still interpolated, so it is split while
//! the image of a reflected point on it lies more than [`STRADDLE_FACTOR`] targets from its
//! reflected end's — the midpoint, or, when
//! the midpoint has no reflection either, the first of [`STRADDLE_PROBES`] toward the reflected
//! end that has (a visible part shorter than half the edge: the ground seen near a paraboloid's
//! rim, objects near a sphere's contour).
//!
//! **Outlines.** Where an edge's image is part of an object's outline in the reflection, an
//! error below the target still matters: every pixel whose centre lies between the drawn image
//! (the chord) and the exact one shows the wrong side of the outline — the environment where the
//! object is (a crack) or the object where it is not. Such an edge also fails while a pixel
//! centre lies between its chord and the parabola through its images and its midpoint's
//! ([`sliver_holds_centre`]; not once the two are [`OUTLINE_MIN_PX`] apart or closer). The
//! outline edges are a piece's border edges (a seam between two pieces of one surface too: both
//! sides test it alike), the folds — an edge whose two triangles' far corners lie on the same
//! side of its image, where the image turns back (a closed object's silhouette) — and the other
//! edges of a fold's triangles, since the exact silhouette lies between lattice lines (a
//! cylinder's between two of its generators), so it is the edges across it that bring the drawn
//! fold to it.
//!
//! **Split.** Every edge that fails is split at `M`, and the `M` solved for the test becomes the
//! vertex (nothing is solved twice; an edge that passed keeps its test, never repeated). A
//! triangle with a failing centre has all three edges split. Each triangle is then re-triangulated
//! by its split edges: one → two triangles, two → three (the quad left is cut along its shorter
//! diagonal), three → four. The decision belongs to the edge, so the two triangles that share
//! it agree: the mesh stays conforming (no T-junctions), pass after pass. Passes repeat until
//! nothing fails, [`MAX_PASSES`] is reached, or the cap would be passed — `vertex_cap`, or
//! [`MAX_GROWTH`] times the coarse lattice (at least [`MIN_BUDGET`]), what the memory budget
//! counted — (the edges that fail worst are split first, then refinement stops and says so).
//!
//! New vertices on a piece's border edge are CPVV (constantly projected), as the lattice's
//! border vertices are; the others follow the CPVV schedule like interior lattice vertices.

use super::*;
use crate::reflect::{Precision, Solver, Target};
use glam::DVec2;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// Most refinement passes (each can halve an edge: up to 2¹² finer than the coarse lattice).
pub const MAX_PASSES: u32 = 12;

/// The error rule grows the coarse lattice at most this many times over, or to
/// [`MIN_BUDGET`] vertices where that is more (and never past `vertex_cap`): what the memory
/// budget counts before any refinement runs.
pub const MAX_GROWTH: u64 = 16;

/// The vertices refinement may always reach, however coarse the lattice it starts from (the
/// particles scene at base level 2 has 59 lattice vertices: 16 times over, they cannot follow
/// the floor's reflection in the paraboloid): 2¹⁶, about 100 MB of the renderer's per-vertex
/// state.
pub const MIN_BUDGET: u64 = 1 << 16;

/// An edge with one end reflected and the other not is split while the image of its reflected
/// end and of its midpoint lie more than this many targets apart.
pub const STRADDLE_FACTOR: f64 = 8.0;

/// Where an edge across the boundary whose midpoint has no reflection either is probed for one:
/// these fractions of the way from its unreflected end to its reflected one.
pub const STRADDLE_PROBES: [f64; 3] = [0.75, 0.875, 0.9375];

/// An edge on an outline of an object's image (see the module docs) whose chord and exact image
/// are farther apart than this (px) is split while a pixel centre lies between them; below it, a
/// pixel centre that close to the exact outline is a tie the reference's own rounding decides.
pub const OUTLINE_MIN_PX: f64 = 1.0 / 1024.0;

/// Hysteresis: an edge split in the previous refinement stays split while its error exceeds
/// this share of the target (it is split above the target, merged only well below it), so that
/// vertex counts and images do not flicker from frame to frame.
pub const MERGE_FRACTION: f64 = 0.5;

/// An edge midpoint's identity across refinements: its piece and lattice parameters (dyadic,
/// computed the same way each time, so their bits identify it).
pub type MidpointKey = (u32, u64, u64);

/// The most vertices refinement may reach from a lattice of `lattice` vertices.
pub fn refinement_cap(params: &TessellationParams, lattice: u64) -> u64 {
    lattice
        .saturating_mul(MAX_GROWTH)
        .max(MIN_BUDGET)
        .min(params.vertex_cap)
        .max(lattice)
}

/// What refinement did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RefineStats {
    pub passes: u32,
    /// Reflection solves for the tests (edge midpoints and triangle centres).
    pub solves: u64,
    pub edges_split: u64,
    pub centres_failed: u64,
    pub vertices_added: u64,
    /// Stopped by the vertex cap with edges still failing.
    pub capped: bool,
    /// Edges still failing when refinement stopped: 0 when it converged; those the cap left
    /// unsplit when capped; out of passes, the edges its last pass split (their halves untested).
    pub edges_failing_at_stop: u64,
}

/// A vertex's images: reflection point (world) and its projection (px), one per branch.
type Images = Vec<(DVec3, DVec2)>;

/// One edge's test: its midpoint sample, the midpoint's images and the error.
struct EdgeTest {
    params: (f64, f64),
    sample: Sample,
    images: Images,
    error: f64,
    /// A pixel centre lies between the edge's drawn image (the chord) and its exact one: were
    /// the edge an outline, that pixel would show the wrong side of it.
    flip: bool,
}

/// The nearest of `set`'s images to the reflection point `r` (on the mirror: the same branch).
fn nearest(set: &Images, r: DVec3) -> (DVec3, DVec2) {
    *set.iter()
        .min_by(|a, b| a.0.distance_squared(r).total_cmp(&b.0.distance_squared(r)))
        .expect("not empty")
}

/// Whether a pixel centre `(x + ½, y + ½)` of a `width × height` image lies strictly between
/// the chord from `a` to `b` and the parabola through `a`, `m`, `b` — the image of the edge
/// between its drawn and its exact image, to second order: with `t` along the chord and `v` the
/// signed distance from it, the region `0 < v / s < 4 t (1 − t)`, `s` the sag of `m` across the
/// chord. False when `|s| ≤ min_sag`. The pixels are visited along the chord's longer axis
/// (one column or row at a time, the span there solved for), so the cost is the chord's length
/// in pixels, clipped to the image.
pub fn sliver_holds_centre(
    (a, m, b): (DVec2, DVec2, DVec2),
    (width, height): (u32, u32),
    min_sag: f64,
) -> bool {
    let c = b - a;
    let len = c.length();
    if !(len > 1e-12) {
        return false;
    }
    let n = c.perp() / len;
    let s = (m - 0.5 * (a + b)).dot(n);
    if !(s.abs() > min_sag) {
        return false;
    }
    // Along x when the chord is mostly horizontal (then |n.y| ≥ 1/√2), else along y: swap.
    let swap = c.y.abs() > c.x.abs();
    let (a, c, n, (w, h)) = if swap {
        let yx = |v: DVec2| DVec2::new(v.y, v.x);
        (yx(a), yx(c), yx(n), (height, width))
    } else {
        (a, c, n, (width, height))
    };
    let (x0, x1) = (a.x.min(a.x + c.x), a.x.max(a.x + c.x));
    let first = ((x0 - 0.5).floor() + 1.0).max(0.0);
    let last = (x1 - 0.5).ceil().min(w as f64 - 1.0);
    let mut x = first;
    while x <= last {
        let t = (x + 0.5 - a.x) / c.x;
        if t > 0.0 && t < 1.0 {
            // On the column, v = (Y − y_chord) n.y.
            let y0 = a.y + t * c.y;
            let y1 = y0 + 4.0 * t * (1.0 - t) * s / n.y;
            let (lo, hi) = (y0.min(y1).max(0.0), y0.max(y1).min(h as f64));
            let k = (lo - 0.5).floor() + 1.0;
            if k + 0.5 < hi {
                return true;
            }
        }
        x += 1.0;
    }
    false
}

/// The screen error of `m` against the mean of `corners`' images (see the module docs).
fn interpolation_error(corners: &[&Images], m: &Images) -> f64 {
    if corners.iter().any(|c| c.is_empty()) {
        // An edge across the mirror's boundary: its visible part is split while its image is
        // long (the contour cuts solve the boundary itself, not the interpolation inside).
        if let ([a, b], false) = (corners, m.is_empty()) {
            let seen = if a.is_empty() { b } else { a };
            if let Some(&(_, i)) = seen.first() {
                let (_, im) = m
                    .iter()
                    .min_by(|x, y| x.1.distance(i).total_cmp(&y.1.distance(i)))
                    .expect("not empty");
                return im.distance(i) / STRADDLE_FACTOR;
            }
        }
        // No corner reflected but the middle is: a part of the reflection that nothing drawn
        // covers.
        if corners.iter().all(|c| c.is_empty()) && !m.is_empty() {
            return f64::INFINITY;
        }
        return 0.0;
    }
    if m.is_empty() {
        return f64::INFINITY;
    }
    let mut worst: f64 = 0.0;
    for &(ra, ia) in corners[0].iter() {
        let mut sum_r = ra;
        let mut sum_i = ia;
        for c in &corners[1..] {
            let (r, i) = nearest(c, ra);
            sum_r += r;
            sum_i += i;
        }
        let k = corners.len() as f64;
        let (_, im) = nearest(m, sum_r / k);
        worst = worst.max(im.distance(sum_i / k));
    }
    worst
}

/// The refinement's view of the scene: where vertices are and what they reflect to.
struct View<'a> {
    scene: &'a Scene,
    patches: Vec<Patch>,
    world: Vec<DAffine3>,
    camera: crate::scene::Camera,
    solver: Solver,
    /// The sheet past the rim where the renderer solves the vertices the mirror has no point
    /// for (`Mirror::extended`: the convex face of a convex sheet only), so that the triangles it
    /// draws through them are refined as drawn.
    extended: Option<crate::quadric::Mirror>,
}

impl View<'_> {
    fn images(&self, object: u32, local: DVec3) -> Images {
        let p = self.world[object as usize].transform_point3(local);
        let eye = self.camera.eye;
        let solve = |m: &crate::quadric::Mirror| {
            m.reflection_points(self.solver, Precision::F64, eye, Target::Point(p))
        };
        let mut r = solve(&self.scene.mirror);
        if r.points().is_empty() {
            if let Some(ext) = &self.extended {
                r = solve(ext);
            }
        }
        r.points()
            .iter()
            .filter_map(|rp| {
                self.camera
                    .project(rp.point)
                    .filter(|&(_, _, depth)| depth > 0.0)
                    .map(|(x, y, _)| (rp.point, DVec2::new(x, y)))
            })
            .collect()
    }
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The edges on an outline of an object's image: a piece's border edges (one triangle; a seam
/// between two pieces of one surface counts too, tested the same way from both sides) and the
/// folds — edges whose two triangles' far corners lie on the same side of the edge's image, so
/// that the image turns back there (a closed object's silhouette in the reflection).
fn outline_edges(tris: &[([u32; 3], u32)], images: &[Images]) -> HashSet<(u32, u32)> {
    let mut far: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (t, _) in tris {
        for r in 0..3 {
            far.entry(key(t[r], t[(r + 1) % 3]))
                .or_default()
                .push(t[(r + 2) % 3]);
        }
    }
    let folds: HashSet<(u32, u32)> = far
        .iter()
        .filter(|((a, b), opposite)| match opposite[..] {
            [c, d] => {
                let corners = [*a, *b, c, d].map(|v| &images[v as usize]);
                if corners.iter().any(|i| i.is_empty()) {
                    return false;
                }
                let (ra, ia) = corners[0][0];
                let [ib, ic, id] = [1, 2, 3].map(|k| nearest(corners[k], ra).1);
                let side = |p: DVec2| (ib - ia).perp_dot(p - ia);
                side(ic) * side(id) >= 0.0
            }
            _ => false,
        })
        .map(|(&e, _)| e)
        .collect();
    let mut outline: HashSet<(u32, u32)> = far
        .iter()
        .filter(|(_, opposite)| opposite.len() == 1)
        .map(|(&e, _)| e)
        .collect();
    for (t, _) in tris {
        let edges = [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])];
        if edges.iter().any(|e| folds.contains(e)) {
            outline.extend(edges);
        }
    }
    outline
}

/// Refines `mesh` (built by [`tessellate`] with the error rule's coarse lattice) for the camera at
/// `frame` (see the module docs).
pub fn refine_for_view(
    scene: &Scene,
    mesh: &mut VirtualMesh,
    frame: u32,
    solver: Solver,
) -> RefineStats {
    refine_following(
        scene,
        mesh,
        (frame, scene.camera_at(frame)),
        solver,
        &HashSet::new(),
    )
    .0
}

/// [`refine_for_view`] with hysteresis: the midpoints in `previous` (the last refinement's, as
/// this returns them) stay split while their edge errs by more than [`MERGE_FRACTION`] of the
/// target.
pub fn refine_following(
    scene: &Scene,
    mesh: &mut VirtualMesh,
    (frame, camera): (u32, crate::scene::Camera),
    solver: Solver,
    previous: &HashSet<MidpointKey>,
) -> (RefineStats, HashSet<MidpointKey>) {
    let target = scene.tessellation.target_px;
    let cap = refinement_cap(&scene.tessellation, mesh.vertex_count() as u64) as usize;
    let view = View {
        scene,
        patches: piece_patches(scene),
        world: scene
            .objects
            .iter()
            .map(|o| o.world_from_object(frame))
            .collect(),
        camera,
        solver,
        extended: {
            let m = &scene.mirror;
            let ext = m.extended();
            (m.surface::<f64>().occlusion_impossible() && ext != *m).then_some(ext)
        },
    };
    assert_eq!(view.patches.len(), mesh.pieces.len(), "one patch per piece");
    // Per vertex: its piece and lattice parameters; per triangle: its piece.
    let mut piece_of = vec![0u32; mesh.vertex_count()];
    let mut params = vec![(0.0, 0.0); mesh.vertex_count()];
    let mut tri_piece = vec![0u32; mesh.triangles.len()];
    for (k, pc) in mesh.pieces.iter().enumerate() {
        let lattice = lattice_params(&view.patches[k], pc.cells);
        for (v, st) in (pc.first_vertex..pc.first_vertex + pc.vertex_count).zip(lattice) {
            piece_of[v as usize] = k as u32;
            params[v as usize] = st;
        }
        tri_piece[pc.first_triangle as usize..(pc.first_triangle + pc.triangle_count) as usize]
            .fill(k as u32);
    }
    let mut images: Vec<Images> = (0..mesh.vertex_count())
        .into_par_iter()
        .map(|v| view.images(mesh.object[v], mesh.positions[v]))
        .collect();
    let mut tris: Vec<([u32; 3], u32)> = mesh.triangles.iter().copied().zip(tri_piece).collect();
    let mut tested: HashMap<(u32, u32), EdgeTest> = HashMap::new();
    let mut centre_tested: HashSet<[u32; 3]> = HashSet::new();
    let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
    let mut stats = RefineStats::default();
    let mut split_keys: HashSet<MidpointKey> = HashSet::new();
    let first_new = mesh.vertex_count();
    let size = (camera.width, camera.height);

    for _ in 0..MAX_PASSES {
        stats.passes += 1;
        let outline = outline_edges(&tris, &images);
        // 1. Every edge not tested yet, solved at its midpoint.
        let mut edges: Vec<(u32, u32)> = tris
            .iter()
            .flat_map(|(t, _)| [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])])
            .filter(|e| !tested.contains_key(e))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let results: Vec<EdgeTest> = edges
            .par_iter()
            .map(|&(a, b)| {
                let (a, b) = (a as usize, b as usize);
                let st = (
                    0.5 * (params[a].0 + params[b].0),
                    0.5 * (params[a].1 + params[b].1),
                );
                let sample = view.patches[piece_of[a] as usize].eval(st.0, st.1);
                let m = view.images(mesh.object[a], sample.position);
                let mut error = interpolation_error(&[&images[a], &images[b]], &m);
                if m.is_empty() && images[a].is_empty() != images[b].is_empty() {
                    // The midpoint is past the boundary too: the visible part is at most half
                    // the edge. Look for a reflected point between the midpoint and the
                    // reflected end; its image's distance from the end's is a lower bound on
                    // the visible part's image, split on as above.
                    let (gone, seen) = if images[a].is_empty() { (a, b) } else { (b, a) };
                    error = STRADDLE_PROBES
                        .iter()
                        .find_map(|&f| {
                            let lerp = |x: f64, y: f64| x + f * (y - x);
                            let q = view.patches[piece_of[a] as usize].eval(
                                lerp(params[gone].0, params[seen].0),
                                lerp(params[gone].1, params[seen].1),
                            );
                            let qi = view.images(mesh.object[a], q.position);
                            (!qi.is_empty())
                                .then(|| interpolation_error(&[&images[seen], &Vec::new()], &qi))
                        })
                        .unwrap_or(0.0);
                }
                let flip = !m.is_empty()
                    && !images[b].is_empty()
                    && images[a].iter().any(|&(ra, ia)| {
                        let (rb, ib) = nearest(&images[b], ra);
                        let (_, im) = nearest(&m, 0.5 * (ra + rb));
                        sliver_holds_centre((ia, im, ib), size, OUTLINE_MIN_PX)
                    });
                EdgeTest {
                    params: st,
                    sample,
                    images: m,
                    error,
                    flip,
                }
            })
            .collect();
        stats.solves += results.len() as u64;
        tested.extend(edges.into_iter().zip(results));
        // 2. The centres of triangles whose edges all pass.
        let mid_key = |t: &EdgeTest, e: (u32, u32)| {
            (
                piece_of[e.0 as usize],
                t.params.0.to_bits(),
                t.params.1.to_bits(),
            )
        };
        let fails = |e: (u32, u32)| {
            let t = &tested[&e];
            t.error > target
                || (t.flip && outline.contains(&e))
                || (t.error > MERGE_FRACTION * target && previous.contains(&mid_key(t, e)))
        };
        let centres: Vec<usize> = (0..tris.len())
            .filter(|&k| {
                let t = tris[k].0;
                let mut sorted = t;
                sorted.sort_unstable();
                !centre_tested.contains(&sorted)
                    && ![key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])]
                        .into_iter()
                        .any(fails)
            })
            .collect();
        let centre_errors: Vec<f64> = centres
            .par_iter()
            .map(|&k| {
                let t = tris[k].0.map(|v| v as usize);
                let st = (
                    (params[t[0]].0 + params[t[1]].0 + params[t[2]].0) / 3.0,
                    (params[t[0]].1 + params[t[1]].1 + params[t[2]].1) / 3.0,
                );
                let sample = view.patches[tris[k].1 as usize].eval(st.0, st.1);
                let m = view.images(mesh.object[t[0]], sample.position);
                interpolation_error(&[&images[t[0]], &images[t[1]], &images[t[2]]], &m)
            })
            .collect();
        stats.solves += centres.len() as u64;
        // 3. The edges to split, worst first.
        let mut split: Vec<(f64, (u32, u32))> = Vec::new();
        let mut seen: HashSet<(u32, u32)> = HashSet::new();
        for (t, _) in &tris {
            for e in [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])] {
                if !midpoint.contains_key(&e) && fails(e) && seen.insert(e) {
                    split.push((tested[&e].error, e));
                }
            }
        }
        for (&k, &err) in centres.iter().zip(&centre_errors) {
            let t = tris[k].0;
            let mut sorted = t;
            sorted.sort_unstable();
            centre_tested.insert(sorted);
            if err > target {
                stats.centres_failed += 1;
                for e in [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])] {
                    if !midpoint.contains_key(&e) && seen.insert(e) {
                        split.push((err, e));
                    }
                }
            }
        }
        if split.is_empty() {
            stats.edges_failing_at_stop = 0;
            break;
        }
        split.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let room = cap.saturating_sub(mesh.vertex_count());
        if split.len() > room {
            stats.capped = true;
            stats.edges_failing_at_stop = (split.len() - room) as u64;
            split.truncate(room);
        } else {
            stats.edges_failing_at_stop = split.len() as u64;
        }
        // 4. The new vertices, in a fixed order (the edges sorted).
        let mut order: Vec<(u32, u32)> = split.iter().map(|s| s.1).collect();
        order.sort_unstable();
        for e in order {
            let t = tested.get(&e).expect("tested");
            split_keys.insert((
                piece_of[e.0 as usize],
                t.params.0.to_bits(),
                t.params.1.to_bits(),
            ));
            let v = mesh.vertex_count() as u32;
            let a = e.0 as usize;
            mesh.positions.push(t.sample.position);
            mesh.normals.push(t.sample.normal);
            mesh.uvs.push(t.sample.uv);
            mesh.object.push(mesh.object[a]);
            mesh.material.push(mesh.material[a]);
            mesh.neighbours.push(4);
            mesh.cpvv.push(false);
            piece_of.push(piece_of[a]);
            params.push(t.params);
            images.push(t.images.clone());
            midpoint.insert(e, v);
            stats.edges_split += 1;
        }
        // 5. Every triangle re-triangulated by its split edges.
        let length = |a: u32, b: u32| {
            mesh.positions[a as usize].distance_squared(mesh.positions[b as usize])
        };
        let mut next = Vec::with_capacity(tris.len() * 2);
        for &(t, piece) in &tris {
            let m = [
                midpoint.get(&key(t[0], t[1])).copied(),
                midpoint.get(&key(t[1], t[2])).copied(),
                midpoint.get(&key(t[2], t[0])).copied(),
            ];
            let count = m.iter().flatten().count();
            // Rotate so that the pattern starts at edge 0: (v0, v1, v2) with midpoints
            // (m01, m12, m20).
            let rot = match count {
                1 => (0..3).find(|&r| m[r].is_some()).unwrap(),
                2 => (0..3).find(|&r| m[(r + 2) % 3].is_none()).unwrap(),
                _ => 0,
            };
            let v = [t[rot], t[(rot + 1) % 3], t[(rot + 2) % 3]];
            let mm = [m[rot], m[(rot + 1) % 3], m[(rot + 2) % 3]];
            match count {
                0 => next.push((t, piece)),
                1 => {
                    let m01 = mm[0].unwrap();
                    next.push(([v[0], m01, v[2]], piece));
                    next.push(([m01, v[1], v[2]], piece));
                }
                2 => {
                    let (m01, m12) = (mm[0].unwrap(), mm[1].unwrap());
                    next.push(([m01, v[1], m12], piece));
                    // The quad (v0, m01, m12, v2) along its shorter diagonal (ties: the one
                    // from v0, a fixed choice for a given triangle).
                    if length(v[0], m12) <= length(m01, v[2]) {
                        next.push(([v[0], m01, m12], piece));
                        next.push(([v[0], m12, v[2]], piece));
                    } else {
                        next.push(([v[0], m01, v[2]], piece));
                        next.push(([m01, m12, v[2]], piece));
                    }
                }
                _ => {
                    let (m01, m12, m20) = (mm[0].unwrap(), mm[1].unwrap(), mm[2].unwrap());
                    next.push(([v[0], m01, m20], piece));
                    next.push(([m01, v[1], m12], piece));
                    next.push(([m20, m12, v[2]], piece));
                    next.push(([m01, m12, m20], piece));
                }
            }
        }
        tris = next;
        if stats.capped {
            break;
        }
    }
    stats.vertices_added = (mesh.vertex_count() - first_new) as u64;
    // Border vertices among the new ones: on an edge of one triangle only.
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for (t, _) in &tris {
        for e in [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])] {
            *uses.entry(e).or_default() += 1;
        }
    }
    for (e, n) in uses {
        if n == 1 {
            for v in [e.0, e.1] {
                if v as usize >= first_new {
                    mesh.neighbours[v as usize] = 3;
                    mesh.cpvv[v as usize] = true;
                }
            }
        }
    }
    for v in first_new..mesh.vertex_count() {
        if scene.objects[mesh.object[v] as usize].animation.is_some() {
            mesh.cpvv[v] = true;
        }
    }
    // The triangles back in piece order.
    tris.sort_by_key(|&(_, piece)| piece);
    mesh.triangles = tris.iter().map(|&(t, _)| t).collect();
    let mut start = 0u32;
    for (k, pc) in mesh.pieces.iter_mut().enumerate() {
        let n = tris[start as usize..]
            .iter()
            .take_while(|&&(_, p)| p == k as u32)
            .count() as u32;
        pc.first_triangle = start;
        pc.triangle_count = n;
        start += n;
    }
    (stats, split_keys)
}
