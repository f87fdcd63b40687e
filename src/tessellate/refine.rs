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

use super::follow::{FrameView, PlainSolve};
use super::*;
use crate::reflect::Solver;
use glam::DVec2;
use rayon::prelude::*;

pub use super::follow::{Follower, Origin};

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

/// Hysteresis: along a path, a split edge stays split while its error exceeds this share of the
/// target (it is split above the target, merged only well below it: [`Follower`]), so that
/// vertex counts and images do not flicker from frame to frame.
pub const MERGE_FRACTION: f64 = 0.5;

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
    /// Tests settled without a solve: no image at their corners nor, surely, at their point
    /// ([`super::follow::Solve::surely_unseen`]).
    pub tests_unseen: u64,
    pub edges_split: u64,
    pub centres_failed: u64,
    pub vertices_added: u64,
    /// Failing edges left unsplit at the deepest level a refinement from scratch reaches.
    pub edges_at_depth_limit: u64,
    /// Midpoint vertices merged away (the view no longer needed them).
    pub vertices_merged: u64,
    /// Stopped by the vertex cap with edges still failing.
    pub capped: bool,
    /// Edges still failing when refinement stopped: 0 when it converged; those the cap left
    /// unsplit when capped; out of passes, the edges its last pass split (their halves untested).
    pub edges_failing_at_stop: u64,
}

/// Most images a vertex keeps (the renderer keeps as many reflection points a vertex).
pub const MAX_IMAGES: usize = 4;

/// A vertex's images: reflection point (world) and its projection (px), one per branch.
pub type Images = arrayvec::ArrayVec<(DVec3, DVec2), MAX_IMAGES>;

/// The nearest of `set`'s images to the reflection point `r` (on the mirror: the same branch).
pub(super) fn nearest(set: &Images, r: DVec3) -> (DVec3, DVec2) {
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
pub(super) fn interpolation_error(corners: &[&Images], m: &Images) -> f64 {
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

/// Whether the edge `(a, b)` of triangles `(a, b, c)` and `(b, a, d)` is a fold: `c` and `d` lie
/// on the same side of the edge's image, so that the image turns back there (a closed object's
/// silhouette in the reflection). `v = [a, b, c, d]`; false where a corner has no image.
pub(super) fn fold_at(v: [u32; 4], images: &[Images]) -> bool {
    let corners = v.map(|v| &images[v as usize]);
    if corners.iter().any(|i| i.is_empty()) {
        return false;
    }
    let (ra, ia) = corners[0][0];
    let [ib, ic, id] = [1, 2, 3].map(|k| nearest(corners[k], ra).1);
    let side = |p: DVec2| (ib - ia).perp_dot(p - ia);
    side(ic) * side(id) >= 0.0
}

/// Whether a pixel centre lies between the drawn image of an edge with ends' images `a`, `b`
/// and its exact one through its midpoint's images `m` ([`sliver_holds_centre`], per branch).
pub(super) fn flips(a: &Images, b: &Images, m: &Images, size: (u32, u32)) -> bool {
    !m.is_empty()
        && !b.is_empty()
        && a.iter().any(|&(ra, ia)| {
            let (rb, ib) = nearest(b, ra);
            let (_, im) = nearest(m, 0.5 * (ra + rb));
            sliver_holds_centre((ia, im, ib), size, OUTLINE_MIN_PX)
        })
}

/// The error of an edge across the boundary whose midpoint has no reflection either: the first
/// of [`STRADDLE_PROBES`] (fractions of the way from its unreflected end toward its reflected
/// one) that has a reflection (`images_at` solves the point at a fraction), its image's
/// distance from the reflected end's (images `seen_images`), as the module docs say; 0 when
/// none has.
pub(super) fn probe_straddle(seen_images: &Images, images_at: impl Fn(f64) -> Images) -> f64 {
    STRADDLE_PROBES
        .iter()
        .find_map(|&f| {
            let qi = images_at(f);
            (!qi.is_empty()).then(|| interpolation_error(&[seen_images, &Images::new()], &qi))
        })
        .unwrap_or(0.0)
}

/// Refines `mesh` (built by [`tessellate`] with the error rule's coarse lattice) for the camera at
/// `frame` from scratch (see the module docs): the first step of a [`Follower`].
pub fn refine_for_view(
    scene: &Scene,
    mesh: &mut VirtualMesh,
    frame: u32,
    solver: Solver,
) -> RefineStats {
    refine_for_view_within(scene, mesh, (frame, solver), u64::MAX)
}

/// [`refine_for_view`] stopping at `cap` vertices where that is below the refinement cap.
pub fn refine_for_view_within(
    scene: &Scene,
    mesh: &mut VirtualMesh,
    (frame, solver): (u32, Solver),
    cap: u64,
) -> RefineStats {
    let camera = scene.camera_at(frame);
    let plain = PlainSolve::new(scene, &camera, solver);
    let view = FrameView::at(scene, frame, camera);
    let images: Vec<Images> = (0..mesh.vertex_count())
        .into_par_iter()
        .map(|v| {
            plain.images(view.world[mesh.object[v] as usize].transform_point3(mesh.positions[v]))
        })
        .collect();
    let mut follower = Follower::with_cap(scene, mesh, cap);
    follower.step(mesh, &view, images, &plain).0
}
