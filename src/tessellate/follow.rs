//! The error rule along a camera path: one refined mesh kept from frame to frame and adapted to
//! each new view, instead of a refinement from the coarse lattice per frame.
//!
//! [`Follower::step`] takes the mesh of the last frame with every vertex already solved for the
//! new view (the renderer's projection: no vertex is solved twice in a frame) and
//!
//! 1. **merges** where the view no longer needs a split: the edge `(a, b)` that a midpoint vertex
//!    `m` split is tested for free, `m` being a vertex (`e = |π(R(m)) − (π(R(a)) + π(R(b)))/2|`,
//!    [`super::refine`]'s test); a midpoint none of whose own edges is split, whose edge errs by
//!    at most [`MERGE_FRACTION`] × target and is no outline sliver, is merged. Merges wait until
//!    they are worth a rebuild ([`MERGE_BATCH`]): the mesh is then rebuilt from the coarse
//!    lattice by the splits that remain, in the passes and with the re-triangulation that made
//!    it, so it stays conforming, and every kept vertex keeps its solve.
//! 2. **splits** as [`super::refine`] does, pass after pass: every edge of the mesh and the
//!    centre of every triangle whose edges pass is tested at its midpoint (centre), and an edge
//!    that fails is split at it — the test's solve becomes the vertex. What the view change can
//!    have changed is tested again; a test is **kept** from an earlier frame while it erred by at
//!    most [`RETEST_FRACTION`] × target, was no outline sliver, its ends' visibility (reflected or
//!    not) is unchanged and it is younger than [`MAX_TEST_AGE`] frames (the first expiry of each
//!    test staggered over that many frames, so that the retests spread evenly). Every test that
//!    can fail is thus from this frame, and a kept one erred by half the target or less.
//!    A test none of whose corners has an image is settled without a solve where its point
//!    surely has none either ([`Solve::surely_unseen`]: on a convex mirror seen from outside,
//!    inside the body or in its shadow) — its solve would give no image and its error 0 — and
//!    on an object that does not move it is kept while that still holds, asked each frame.
//!
//! The first step, from the coarse lattice with no tests kept, is the refinement from scratch
//! (`refine::refine_for_view`); a step on a view already followed tests nothing new.

use super::refine::{
    flips, fold_at, interpolation_error, probe_straddle, refinement_cap, sliver_holds_centre,
    Images, RefineStats, MAX_PASSES, MERGE_FRACTION,
};
use super::*;
use crate::reflect::Options;
use glam::DVec2;
use rustc_hash::{FxHashMap, FxHashSet};

/// A kept test is retested once it erred by more than this share of the target.
pub const RETEST_FRACTION: f64 = 0.5;

/// A kept test is retested after this many frames at most.
pub const MAX_TEST_AGE: u64 = 8;

/// A kept outline test's sag, carried to its chord's new place, is grown by this factor and
/// this many pixels before its sliver is searched for pixel centres (the exact sag changes with
/// the view, second order in its motion).
pub const SLIVER_MARGIN: (f64, f64) = (1.5, 0.02);

/// Merges are carried out once this many midpoints (or 5 % of the vertices, if more) can go.
pub const MERGE_BATCH: usize = 64;

/// Where a vertex of the stepped mesh comes from.
#[derive(Clone, Debug)]
pub enum Origin<D> {
    /// The vertex of this index in the mesh before the step.
    Old(u32),
    /// A vertex new in this step, with the solve its test made.
    New(D),
}

/// What the caller solves: the reflections of world points for the view being followed.
pub trait Solve: Sync {
    /// The caller's per-vertex answer (the renderer's reflection points).
    type Data: Clone + Send + Sync;
    /// For each world point: the caller's answer and its images (reflection point, pixel).
    fn solve(&self, points: &[DVec3]) -> Vec<(Self::Data, Images)>;
    /// Whether world point `p` surely has no image — no reflection point on the mirror nor
    /// past its rim — decided without solving; `false` where that cannot be told. A test whose
    /// corners have no image and whose test point surely has none is settled without a solve:
    /// its solve would give no image, and its error is then 0 (`refine::interpolation_error`).
    fn surely_unseen(&self, _p: DVec3) -> bool {
        false
    }
}

/// The view a step follows.
pub struct FrameView {
    pub camera: crate::scene::Camera,
    /// Object to world, per object, at the frame.
    pub world: Vec<DAffine3>,
}

impl FrameView {
    /// The view of `camera` with the objects placed at `frame`.
    pub fn at(scene: &Scene, frame: u32, camera: crate::scene::Camera) -> Self {
        Self {
            camera,
            world: scene
                .objects
                .iter()
                .map(|o| o.world_from_object(frame))
                .collect(),
        }
    }
}

/// A test kept from frame to frame.
#[derive(Clone, Copy, Debug)]
struct Test {
    error: f64,
    flip: bool,
    /// The signed sag of the exact image across the chord (px, toward the chord's left; the
    /// first branch's): an outline's sliver, carried to the chord's new place each frame.
    /// NaN where there is none to carry (several branches, an end unreflected).
    sag: f64,
    /// Which ends (corners) were reflected when it was made.
    seen: u8,
    /// The tick it was made at (this frame's hold for the frame).
    made: u64,
    /// The tick from which it must be made again.
    expires: u64,
    /// Made with no image at the corners nor at its point, on an object that does not move:
    /// that point (world). The test holds while the corners stay without an image and the
    /// point surely has none ([`Solve::surely_unseen`], asked again each frame): its solve
    /// now would give what it gave.
    unseen_at: Option<DVec3>,
}

impl Test {
    /// The test just made at `tick`, its outcome `r` with corners `seen` (bits) and its
    /// point `p` (world) on an object that `moves` or not; `expires` from [`Follower::expiry`].
    fn made(r: Tested, seen: u8, (p, moves): (DVec3, bool), (tick, expires): (u64, u64)) -> Self {
        Test {
            error: r.error,
            flip: r.flip,
            sag: r.sag,
            seen,
            made: tick,
            expires,
            unseen_at: (seen == 0 && r.error == 0.0 && !moves).then_some(p),
        }
    }
}

const NONE: u32 = u32::MAX;

/// An edge by its ends, the lower first.
type EdgeKey = (u32, u32);

/// The mesh's edges by their ends.
type EdgeTable = FxHashMap<EdgeKey, Edge>;

/// One edge of the mesh: its triangles and its last test.
#[derive(Clone, Copy, Debug)]
struct Edge {
    tris: [u32; 2],
    test: Option<Test>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

fn edges_of(t: [u32; 3]) -> [(u32, u32); 3] {
    [key(t[0], t[1]), key(t[1], t[2]), key(t[2], t[0])]
}

/// The refined mesh of the error rule, kept along a path (see the module docs).
pub struct Follower {
    /// Per piece, its patch (`None`: a mesh, affine on each triangle).
    patches: Vec<Option<Patch>>,
    coarse: VirtualMesh,
    target: f64,
    cap: usize,
    size: (u32, u32),
    /// Per object: animated (its new vertices are constantly projected); per vertex: of an
    /// animated object.
    animated: Vec<bool>,
    moves: Vec<bool>,
    /// Per vertex: piece and lattice parameters, and depth (0 on the lattice, a midpoint one
    /// more than the deeper of its edge's ends: at most [`MAX_PASSES`], the depth a refinement
    /// from scratch can reach, so that an edge whose halves fail as it did — the fan of a
    /// contour — is split no further along the path than from scratch).
    piece_of: Vec<u32>,
    depth: Vec<u8>,
    params: Vec<(f64, f64)>,
    /// Triangles with their pieces, and each one's centre test.
    tris: Vec<([u32; 3], u32)>,
    centre_tests: Vec<Option<Test>>,
    edges: EdgeTable,
    /// Split edges (no longer in the mesh) and their midpoint vertex.
    midpoint: FxHashMap<(u32, u32), u32>,
    /// Edges and triangles made since the last pass began (the only ones a later pass of the
    /// same frame can have to test), and the edges made in this step (for the new vertices'
    /// border flags).
    new_edges: Vec<(u32, u32)>,
    new_tris: Vec<u32>,
    step_edges: Vec<(u32, u32)>,
    /// The splits in the order they were made: one group per pass that split, each midpoint
    /// vertex with the edge it split (what a rebuild replays).
    history: Vec<Vec<(u32, (u32, u32))>>,
    /// The coarse lattice's triangles and edge table, for rebuilds.
    coarse_tables: (Vec<([u32; 3], u32)>, EdgeTable),
    tick: u64,
}

/// An edge test's outcome in one pass.
#[derive(Clone, Copy)]
struct Tested {
    error: f64,
    flip: bool,
    sag: f64,
}

/// A pass's edge tests: outcomes, and the midpoints' samples and solves by the same index (taken
/// out for the edges that are split).
struct EdgeTests<D> {
    outcomes: Vec<Tested>,
    samples: Vec<Sample>,
    /// The midpoints in the world.
    points: Vec<DVec3>,
    solved: Vec<Option<(D, Images)>>,
}

impl<D> EdgeTests<D> {
    /// Test `k`'s midpoint as a vertex: sample, answer, images.
    fn take(&mut self, k: usize) -> (Sample, D, Images) {
        let (d, im) = self.solved[k].take().expect("taken once");
        (self.samples[k], d, im)
    }
}

impl Follower {
    /// The follower of the coarse lattice `coarse` (built by [`tessellate`] for the error rule).
    pub fn new(scene: &Scene, coarse: &VirtualMesh) -> Self {
        let cap = refinement_cap(&scene.tessellation, coarse.vertex_count() as u64);
        Self::with_cap(scene, coarse, cap)
    }

    /// [`Follower::new`] growing the mesh to at most `cap` vertices (below the refinement cap:
    /// what a memory estimate lets its trial refinement hold, [`super::mesh_size`]).
    pub fn with_cap(scene: &Scene, coarse: &VirtualMesh, cap: u64) -> Self {
        let cap = cap.min(refinement_cap(
            &scene.tessellation,
            coarse.vertex_count() as u64,
        ));
        let patches = piece_patches(scene);
        assert_eq!(patches.len(), coarse.pieces.len(), "one patch per piece");
        let mut f = Self {
            target: scene.tessellation.target_px,
            cap: cap as usize,
            size: (scene.camera.width, scene.camera.height),
            patches,
            coarse: coarse.clone(),
            animated: scene
                .objects
                .iter()
                .map(|o| o.animation.is_some())
                .collect(),
            moves: Vec::new(),
            piece_of: Vec::new(),
            depth: Vec::new(),
            params: Vec::new(),
            tris: Vec::new(),
            centre_tests: Vec::new(),
            edges: FxHashMap::default(),
            midpoint: FxHashMap::default(),
            new_edges: Vec::new(),
            new_tris: Vec::new(),
            step_edges: Vec::new(),
            history: Vec::new(),
            coarse_tables: Default::default(),
            tick: 0,
        };
        f.reset_to_coarse();
        f.coarse_tables = (f.tris.clone(), f.edges.clone());
        f
    }

    /// Vertex and triangle bookkeeping of the coarse lattice.
    fn reset_to_coarse(&mut self) {
        let c = &self.coarse;
        self.piece_of = vec![0; c.vertex_count()];
        self.depth = vec![0; c.vertex_count()];
        self.moves = c
            .object
            .iter()
            .map(|&o| self.animated[o as usize])
            .collect();
        self.params = vec![(0.0, 0.0); c.vertex_count()];
        self.tris.clear();
        for (k, pc) in c.pieces.iter().enumerate() {
            let lattice = match &self.patches[k] {
                Some(patch) => lattice_params(patch, pc.cells),
                None => vec![(0.0, 0.0); pc.vertex_count as usize],
            };
            for (v, st) in (pc.first_vertex..pc.first_vertex + pc.vertex_count).zip(lattice) {
                self.piece_of[v as usize] = k as u32;
                self.params[v as usize] = st;
            }
            let range =
                pc.first_triangle as usize..(pc.first_triangle + pc.triangle_count) as usize;
            self.tris
                .extend(c.triangles[range].iter().map(|&t| (t, k as u32)));
        }
        self.centre_tests = vec![None; self.tris.len()];
        self.midpoint.clear();
        self.edges.clear();
        for k in 0..self.tris.len() {
            self.link(k as u32);
        }
    }

    /// The coarse lattice this follower starts from.
    pub fn coarse(&self) -> &VirtualMesh {
        &self.coarse
    }

    /// Enters triangle `k`'s edges in the edge table.
    fn link(&mut self, k: u32) {
        for e in edges_of(self.tris[k as usize].0) {
            let slot = self.edges.entry(e).or_insert_with(|| {
                self.new_edges.push(e);
                Edge {
                    tris: [NONE; 2],
                    test: None,
                }
            });
            if slot.tris[0] == NONE {
                slot.tris[0] = k;
            } else {
                slot.tris[1] = k;
            }
        }
    }

    /// Takes triangle `k` out of its edges' entries (an edge left with none is removed).
    fn unlink(&mut self, k: u32) {
        for e in edges_of(self.tris[k as usize].0) {
            if let Some(slot) = self.edges.get_mut(&e) {
                if slot.tris[0] == k {
                    slot.tris = [slot.tris[1], NONE];
                } else if slot.tris[1] == k {
                    slot.tris[1] = NONE;
                }
                if slot.tris[0] == NONE {
                    self.edges.remove(&e);
                }
            }
        }
    }

    /// Whether edge `e` is on an outline of its object's image: a border of its piece, a fold,
    /// or another edge of a fold's triangle ([`super::refine`]'s module docs).
    fn on_outline(&self, e: (u32, u32), images: &[Images]) -> bool {
        let Some(slot) = self.edges.get(&e) else {
            return false;
        };
        if slot.tris[1] == NONE || self.is_fold(e, slot, images) {
            return true;
        }
        slot.tris.iter().any(|&t| {
            edges_of(self.tris[t as usize].0)
                .into_iter()
                .filter(|&f| f != e)
                .any(|f| {
                    self.edges
                        .get(&f)
                        .is_some_and(|s| self.is_fold(f, s, images))
                })
        })
    }

    fn is_fold(&self, (a, b): (u32, u32), slot: &Edge, images: &[Images]) -> bool {
        if slot.tris[1] == NONE {
            return false;
        }
        let far = |t: u32| {
            let tri = self.tris[t as usize].0;
            tri.into_iter()
                .find(|&v| v != a && v != b)
                .expect("a triangle")
        };
        fold_at([a, b, far(slot.tris[0]), far(slot.tris[1])], images)
    }

    /// Which of `vs` are reflected, as bits.
    fn seen(vs: &[u32], images: &[Images]) -> u8 {
        vs.iter().enumerate().fold(0, |m, (k, &v)| {
            m | ((!images[v as usize].is_empty() as u8) << k)
        })
    }

    /// Whether a kept test still holds at this tick for corners `vs`.
    fn keeps<S: Solve>(&self, t: &Option<Test>, vs: &[u32], images: &[Images], solver: &S) -> bool {
        // An animated object's surface moves under its tests: they hold for their frame only.
        if self.moves[vs[0] as usize] {
            return t.is_some_and(|t| t.made == self.tick);
        }
        // Where a corner has no reflection, a reflection can appear between the corners
        // (a part of the scene smaller than the lattice coming into view) with nothing at the
        // corners to show it: such tests hold for their frame only, unless no corner has an
        // image and the test point surely has none now either (what its solve would give).
        let all = (1u8 << vs.len()) - 1;
        t.is_some_and(|t| {
            t.made == self.tick
                || t.unseen_at
                    .is_some_and(|p| Self::seen(vs, images) == 0 && solver.surely_unseen(p))
                || t.seen == all
                    && t.error <= RETEST_FRACTION * self.target
                    && !t.flip
                    && self.tick < t.expires
                    && t.seen == Self::seen(vs, images)
        })
    }

    /// Whether the sliver of outline edge `(a, b)`'s kept test, carried to the chord's place
    /// now (its sag kept, grown by [`SLIVER_MARGIN`]), holds a pixel centre — a flip that only
    /// a new test can rule out. True where the test carried no sag.
    fn sliver_may_flip(&self, t: &Option<Test>, (a, b): (u32, u32), images: &[Images]) -> bool {
        let Some(t) = t else {
            return true;
        };
        let (ia, ib) = (&images[a as usize], &images[b as usize]);
        if !t.sag.is_finite() || ia.len() != 1 || ib.len() != 1 {
            return true;
        }
        let (pa, pb) = (ia[0].1, ib[0].1);
        let chord = pb - pa;
        let len = chord.length();
        if !(len > 1e-12) {
            return true;
        }
        let grown = t.sag * SLIVER_MARGIN.0 + t.sag.signum() * SLIVER_MARGIN.1;
        let m = 0.5 * (pa + pb) + chord.perp() / len * grown;
        sliver_holds_centre((pa, m, pb), self.size, 0.0)
    }

    /// A new test's expiry: staggered by a hash of its vertices the first time.
    fn expiry(&self, old: &Option<Test>, vs: &[u32]) -> u64 {
        match old {
            Some(_) => self.tick + MAX_TEST_AGE,
            None => {
                let h = vs.iter().fold(0x9E37_79B9u64, |h, &v| {
                    (h ^ v as u64).wrapping_mul(0x0100_0000_01B3)
                });
                self.tick + 1 + h % MAX_TEST_AGE
            }
        }
    }

    fn world_point(&self, view: &FrameView, object: u32, local: DVec3) -> DVec3 {
        view.world[object as usize].transform_point3(local)
    }

    /// Adapts `mesh` (the mesh of the last step, or the coarse lattice before the first) to
    /// `view`; `images` are its vertices' images for this view (what the caller projected).
    /// Returns what was done and, when the mesh changed, where each of its vertices comes from.
    pub fn step<S: Solve>(
        &mut self,
        mesh: &mut VirtualMesh,
        view: &FrameView,
        mut images: Vec<Images>,
        solver: &S,
    ) -> (RefineStats, Option<Vec<Origin<S::Data>>>) {
        assert_eq!(images.len(), mesh.vertex_count(), "an image set per vertex");
        self.tick += 1;
        let mut stats = RefineStats::default();
        let mut origin: Option<Vec<Origin<S::Data>>> = None;
        let merged = self.mergeable(&images);
        if merged.len() >= MERGE_BATCH.max(mesh.vertex_count() / 20) {
            origin = Some(self.rebuild(mesh, &merged, &mut images));
            stats.vertices_merged = merged.len() as u64;
        }
        let first_new = mesh.vertex_count();
        let mut added: Vec<S::Data> = Vec::new();
        self.step_edges.clear();
        for _ in 0..MAX_PASSES {
            stats.passes += 1;
            let split = self.pass(mesh, (view, solver), &mut images, &mut stats, &mut added);
            if split == 0 || stats.capped {
                break;
            }
        }
        if !added.is_empty() {
            self.finish_new_vertices(mesh, first_new);
            let o = origin.get_or_insert_with(|| (0..first_new as u32).map(Origin::Old).collect());
            o.extend(added.into_iter().map(Origin::New));
        }
        stats.vertices_added = (mesh.vertex_count() - first_new) as u64;
        if origin.is_some() {
            self.write_triangles(mesh);
        }
        (stats, origin)
    }

    /// The midpoint vertices that can be merged for this view (see the module docs).
    fn mergeable(&self, images: &[Images]) -> FxHashSet<u32> {
        let mut busy = vec![false; images.len()];
        for &(a, b) in self.midpoint.keys() {
            busy[a as usize] = true;
            busy[b as usize] = true;
        }
        let candidates: Vec<(&(u32, u32), &u32)> = self
            .midpoint
            .iter()
            .filter(|(_, &m)| !busy[m as usize])
            .collect();
        spread(candidates, |(&(a, b), &m)| {
            let (a, b) = (a as usize, b as usize);
            let im = &images[m as usize];
            let e = interpolation_error(&[&images[a], &images[b]], im);
            (e <= MERGE_FRACTION * self.target && !flips(&images[a], &images[b], im, self.size))
                .then_some(m)
        })
        .into_iter()
        .flatten()
        .collect()
    }

    /// One pass: every edge and centre without a kept test tested, the failing edges split.
    /// Returns how many were split.
    fn pass<S: Solve>(
        &mut self,
        mesh: &mut VirtualMesh,
        (view, solver): (&FrameView, &S),
        images: &mut Vec<Images>,
        stats: &mut RefineStats,
        added: &mut Vec<S::Data>,
    ) -> usize {
        let first = stats.passes == 1;
        let edges = std::mem::take(&mut self.new_edges);
        let tris = std::mem::take(&mut self.new_tris);
        self.step_edges.extend(&edges);
        // 1. The edges to test, solved at their midpoints.
        let due = self.due_edges((first, solver), &edges, images);
        let mut results = self.test_edges(mesh, view, images, solver, (&due, true));
        let solved = results.solved.iter().filter(|x| x.is_some()).count() as u64;
        stats.solves += solved;
        stats.tests_unseen += due.len() as u64 - solved;
        let mut fresh = FxHashMap::default();
        let mut failing = Vec::new();
        for (k, &e) in due.iter().enumerate() {
            let r = results.outcomes[k];
            if r.error > self.target || (r.flip && self.on_outline(e, images)) {
                failing.push((r.error, e));
            }
            let old = self.edges[&e].test;
            let test = Test::made(
                r,
                Self::seen(&[e.0, e.1], images),
                (results.points[k], self.moves[e.0 as usize]),
                (self.tick, self.expiry(&old, &[e.0, e.1])),
            );
            self.edges.get_mut(&e).expect("an edge").test = Some(test);
            if results.solved[k].is_some() {
                fresh.insert(e, k);
            }
        }
        // 2. The centres of triangles whose edges all pass.
        let centres = self.due_centres((first, solver), &tris, &failing, images);
        let tested = self.test_centres(mesh, view, images, solver, &centres);
        self.record_centres(&centres, tested, images, (&mut failing, stats));
        // 3. The edges to split; a centre's edges may hold a kept test, not this frame's
        // solve: solved now.
        let order = self.choose_splits(mesh.vertex_count(), failing, stats);
        let missing: Vec<(u32, u32)> = order
            .iter()
            .copied()
            .filter(|e| !fresh.contains_key(e))
            .collect();
        let mut solved = self.test_edges(mesh, view, images, solver, (&missing, false));
        let mut vertices: FxHashMap<EdgeKey, (Sample, S::Data, Images)> = FxHashMap::default();
        for &e in &order {
            let v = match fresh.get(&e) {
                Some(&k) => results.take(k),
                None => {
                    let k = missing.binary_search(&e).expect("solved just now");
                    solved.take(k)
                }
            };
            vertices.insert(e, v);
        }
        stats.solves += missing.len() as u64;
        // 4. The new vertices, in a fixed order, and the re-triangulation.
        self.apply_splits(mesh, &order, vertices, (images, added));
        stats.edges_split += order.len() as u64;
        order.len()
    }

    /// Keeps the centre tests just made of triangles `centres` (`tested`: their errors and
    /// points, and how many were solved); the edges of those that fail join `failing`.
    fn record_centres(
        &mut self,
        centres: &[usize],
        (errors, solved): (Vec<(f64, DVec3)>, u64),
        images: &[Images],
        (failing, stats): (&mut Vec<(f64, EdgeKey)>, &mut RefineStats),
    ) {
        stats.solves += solved;
        stats.tests_unseen += centres.len() as u64 - solved;
        for (&k, (err, p)) in centres.iter().zip(errors) {
            let t = self.tris[k].0;
            let old = self.centre_tests[k];
            let r = Tested {
                error: err,
                flip: false,
                sag: f64::NAN,
            };
            self.centre_tests[k] = Some(Test::made(
                r,
                Self::seen(&t, images),
                (p, self.moves[t[0] as usize]),
                (self.tick, self.expiry(&old, &t)),
            ));
            if err > self.target {
                stats.centres_failed += 1;
                failing.extend(edges_of(t).map(|e| (err, e)));
            }
        }
    }

    /// The edges a pass tests (the first: every edge, in parallel; a later one: those made
    /// since). An outline edge with both ends reflected is tested again when its sliver, carried
    /// to where its chord is now, may hold a pixel centre: whether one lies in it changes with
    /// every sub-pixel move of the image (the sliver is looked at first, the outline then).
    fn due_edges<S: Solve>(
        &self,
        (first, solver): (bool, &S),
        new: &[(u32, u32)],
        images: &[Images],
    ) -> Vec<EdgeKey> {
        let both_seen =
            |&(a, b): &(u32, u32)| !images[a as usize].is_empty() && !images[b as usize].is_empty();
        let due_edge = |e: &(u32, u32)| {
            self.edges.get(e).is_some_and(|slot| {
                !self.keeps(&slot.test, &[e.0, e.1], images, solver)
                    || (both_seen(e)
                        && self.sliver_may_flip(&slot.test, *e, images)
                        && self.on_outline(*e, images))
            })
        };
        let mut due: Vec<(u32, u32)> = match first {
            true => spread(self.edges.keys().copied().collect(), |e| {
                due_edge(&e).then_some(e)
            })
            .into_iter()
            .flatten()
            .collect(),
            false => new.iter().copied().filter(due_edge).collect(),
        };
        due.sort_unstable();
        due.dedup();
        due
    }

    /// The triangles whose centres a pass tests: without a kept test and none of whose edges
    /// fails (the first pass: every triangle; a later one: those made since).
    fn due_centres<S: Solve>(
        &self,
        (first, solver): (bool, &S),
        new: &[u32],
        failing: &[(f64, (u32, u32))],
        images: &[Images],
    ) -> Vec<usize> {
        let failed: FxHashSet<(u32, u32)> = failing.iter().map(|f| f.1).collect();
        let due_centre = |&k: &usize| {
            let t = self.tris[k].0;
            !self.keeps(&self.centre_tests[k], &t, images, solver)
                && !edges_of(t).iter().any(|e| failed.contains(e))
        };
        let mut centres: Vec<usize> = match first {
            true => (0..self.tris.len()).filter(due_centre).collect(),
            false => new.iter().map(|&k| k as usize).filter(due_centre).collect(),
        };
        centres.sort_unstable();
        centres.dedup();
        centres
    }

    /// The failing edges that are split, worst first within the cap for a mesh of `vertices`
    /// (none at the depth limit), in a fixed order.
    fn choose_splits(
        &self,
        vertices: usize,
        mut failing: Vec<(f64, (u32, u32))>,
        stats: &mut RefineStats,
    ) -> Vec<(u32, u32)> {
        failing.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut seen = FxHashSet::default();
        failing.retain(|f| seen.insert(f.1));
        let before = failing.len();
        let depth = |v: u32| self.depth[v as usize] as u32;
        failing.retain(|&(_, (a, b))| depth(a).max(depth(b)) < MAX_PASSES);
        stats.edges_at_depth_limit += (before - failing.len()) as u64;
        let room = self.cap.saturating_sub(vertices);
        if failing.len() > room {
            stats.capped = true;
            stats.edges_failing_at_stop = (failing.len() - room) as u64;
            failing.truncate(room);
        } else {
            stats.edges_failing_at_stop = failing.len() as u64;
        }
        let mut order: Vec<(u32, u32)> = failing.iter().map(|f| f.1).collect();
        order.sort_unstable();
        order
    }

    /// Splits edges `order` at their tested midpoints (`fresh`: sample, answer, images), one
    /// group of the history, and re-triangulates the triangles they touch.
    fn apply_splits<D>(
        &mut self,
        mesh: &mut VirtualMesh,
        order: &[(u32, u32)],
        mut fresh: FxHashMap<(u32, u32), (Sample, D, Images)>,
        (images, added): (&mut Vec<Images>, &mut Vec<D>),
    ) {
        if order.is_empty() {
            return;
        }
        let mut touched = FxHashSet::default();
        let mut group = Vec::with_capacity(order.len());
        for &e in order {
            let (sample, data, im) = fresh.remove(&e).expect("solved");
            let v = self.push_vertex(mesh, e, sample);
            group.push((v, e));
            images.push(im);
            added.push(data);
            self.midpoint.insert(e, v);
            let slot = self.edges[&e];
            touched.extend(slot.tris.into_iter().filter(|&t| t != NONE));
        }
        self.history.push(group);
        let mut touched: Vec<u32> = touched.into_iter().collect();
        touched.sort_unstable();
        for t in touched {
            self.retriangulate(mesh, t);
        }
    }

    /// Appends the midpoint of edge `e` as a vertex; returns its index.
    fn push_vertex(&mut self, mesh: &mut VirtualMesh, (a, b): (u32, u32), s: Sample) -> u32 {
        let v = mesh.vertex_count() as u32;
        let a = a as usize;
        let (pa, pb) = (self.params[a], self.params[b as usize]);
        mesh.positions.push(s.position);
        mesh.normals.push(s.normal);
        mesh.uvs.push(s.uv);
        mesh.object.push(mesh.object[a]);
        mesh.material.push(mesh.material[a]);
        mesh.neighbours.push(4);
        mesh.cpvv.push(false);
        self.piece_of.push(self.piece_of[a]);
        self.moves.push(self.moves[a]);
        self.depth
            .push(self.depth[a].max(self.depth[b as usize]).saturating_add(1));
        self.params.push((0.5 * (pa.0 + pb.0), 0.5 * (pa.1 + pb.1)));
        v
    }

    /// Re-triangulates triangle `k` by its split edges: one → two triangles, two → three (the
    /// quad left cut along its shorter diagonal; ties from `v0`), three → four. The first
    /// replaces it in place, the others are appended.
    fn retriangulate(&mut self, mesh: &VirtualMesh, k: u32) {
        let (t, piece) = self.tris[k as usize];
        let new = split_triangle(
            t,
            |e| self.midpoint.get(&e).copied(),
            |a, b| mesh.positions[a as usize].distance_squared(mesh.positions[b as usize]),
        );
        if new.len() <= 1 {
            return;
        }
        self.unlink(k);
        for (n, tri) in new.into_iter().enumerate() {
            self.new_tris
                .push(if n == 0 { k } else { self.tris.len() as u32 });
            let index = if n == 0 {
                self.tris[k as usize] = (tri, piece);
                self.centre_tests[k as usize] = None;
                k
            } else {
                self.tris.push((tri, piece));
                self.centre_tests.push(None);
                self.tris.len() as u32 - 1
            };
            self.link(index);
        }
    }

    /// The sample at weights `w` of vertices `vs` of one piece: its patch at the weighted
    /// parameters, or on a mesh (affine on each triangle) the weighted vertices' own position
    /// and uv, exactly the surface's point (the normal weighted too).
    fn sample_at(&self, mesh: &VirtualMesh, vs: &[u32], w: &[f64]) -> Sample {
        let piece = self.piece_of[vs[0] as usize] as usize;
        if let Some(patch) = &self.patches[piece] {
            let (s, t) = vs.iter().zip(w).fold((0.0, 0.0), |(s, t), (&v, &wk)| {
                let p = self.params[v as usize];
                (s + wk * p.0, t + wk * p.1)
            });
            return patch.eval(s, t);
        }
        let mut out = Sample {
            position: DVec3::ZERO,
            normal: DVec3::ZERO,
            uv: [0.0; 2],
        };
        for (&v, &wk) in vs.iter().zip(w) {
            let v = v as usize;
            out.position += mesh.positions[v] * wk;
            out.normal += mesh.normals[v] * wk;
            out.uv = [0, 1].map(|c| out.uv[c] + wk * mesh.uvs[v][c]);
        }
        out.normal = out.normal.normalize_or(mesh.normals[vs[0] as usize]);
        out
    }

    /// Tests edges `due` at their midpoints (see [`super::refine`]'s module docs); with
    /// `settle`, those whose ends and midpoint have no image without a solve
    /// ([`Solve::surely_unseen`]; their `solved` is `None`).
    fn test_edges<S: Solve>(
        &self,
        mesh: &VirtualMesh,
        view: &FrameView,
        images: &[Images],
        solver: &S,
        (due, settle): (&[(u32, u32)], bool),
    ) -> EdgeTests<S::Data> {
        // The midpoints on their surfaces, and in the world (in parallel: curved patches cost).
        let unseen = |v: u32| images[v as usize].is_empty();
        let placed: Vec<(Sample, DVec3, bool)> = spread(due.to_vec(), |(a, b)| {
            let s = self.sample_at(mesh, &[a, b], &[0.5, 0.5]);
            let p = self.world_point(view, mesh.object[a as usize], s.position);
            (
                s,
                p,
                settle && unseen(a) && unseen(b) && solver.surely_unseen(p),
            )
        });
        let solved = solve_unsettled(solver, &placed, |x| (x.1, x.2));
        let none = Images::new();
        let items: Vec<(usize, EdgeKey)> = due.iter().copied().enumerate().collect();
        let outcomes = spread(items, |(k, (a, b))| {
            let (a, b) = (a as usize, b as usize);
            let m = solved[k].as_ref().map_or(&none, |x| &x.1);
            let mut error = interpolation_error(&[&images[a], &images[b]], m);
            if m.is_empty() && images[a].is_empty() != images[b].is_empty() {
                let (gone, seen) = if images[a].is_empty() { (a, b) } else { (b, a) };
                error = probe_straddle(&images[seen], |f| {
                    let ends = [gone as u32, seen as u32];
                    let q = self.sample_at(mesh, &ends, &[1.0 - f, f]).position;
                    let p = self.world_point(view, mesh.object[a], q);
                    solver.solve(&[p]).pop().map(|x| x.1).unwrap_or_default()
                });
            }
            Tested {
                error,
                flip: flips(&images[a], &images[b], m, self.size),
                sag: sag_of(&images[a], &images[b], m),
            }
        });
        EdgeTests {
            outcomes,
            points: placed.iter().map(|x| x.1).collect(),
            samples: placed.into_iter().map(|x| x.0).collect(),
            solved,
        }
    }

    /// The centre errors of triangles `due` with their centres (world), and how many of them
    /// were solved (the others settled unseen, [`Solve::surely_unseen`]).
    fn test_centres<S: Solve>(
        &self,
        mesh: &VirtualMesh,
        view: &FrameView,
        images: &[Images],
        solver: &S,
        due: &[usize],
    ) -> (Vec<(f64, DVec3)>, u64) {
        let points: Vec<(DVec3, bool)> = spread(due.to_vec(), |k| {
            let t = self.tris[k].0;
            let local = self.sample_at(mesh, &t, &[1.0 / 3.0; 3]).position;
            let p = self.world_point(view, mesh.object[t[0] as usize], local);
            let unseen = t.iter().all(|&v| images[v as usize].is_empty());
            (p, unseen && solver.surely_unseen(p))
        });
        let solved = solve_unsettled(solver, &points, |&x| x);
        let count = solved.iter().filter(|x| x.is_some()).count() as u64;
        let none = Images::new();
        let items: Vec<_> = due.iter().zip(solved).collect();
        let errors = spread(items, |(&k, m)| {
            let t = self.tris[k].0.map(|v| v as usize);
            let m = m.as_ref().map_or(&none, |x| &x.1);
            interpolation_error(&[&images[t[0]], &images[t[1]], &images[t[2]]], m)
        });
        let tested = errors.into_iter().zip(points.iter().map(|x| x.0));
        (tested.collect(), count)
    }

    /// New vertices on a piece's border (an edge of one triangle) and of animated objects are
    /// CPVV's constantly projected ones, as the lattice's are.
    fn finish_new_vertices(&mut self, mesh: &mut VirtualMesh, first_new: usize) {
        self.step_edges.append(&mut self.new_edges);
        for e in &self.step_edges {
            let Some(slot) = self.edges.get(e) else {
                continue;
            };
            if slot.tris[1] == NONE {
                for v in [e.0, e.1] {
                    if v as usize >= first_new {
                        mesh.neighbours[v as usize] = 3;
                        mesh.cpvv[v as usize] = true;
                    }
                }
            }
        }
        for v in first_new..mesh.vertex_count() {
            if mesh.cpvv[v] {
                continue;
            }
            let object = mesh.object[v] as usize;
            mesh.cpvv[v] = self.animated.get(object).copied().unwrap_or(false);
        }
    }

    /// The mesh's triangles in piece order, with the pieces' ranges.
    fn write_triangles(&self, mesh: &mut VirtualMesh) {
        let mut order: Vec<usize> = (0..self.tris.len()).collect();
        order.sort_by_key(|&k| self.tris[k].1);
        mesh.triangles = order.iter().map(|&k| self.tris[k].0).collect();
        let mut start = 0u32;
        for (k, pc) in mesh.pieces.iter_mut().enumerate() {
            let n = order[start as usize..]
                .iter()
                .take_while(|&&t| self.tris[t].1 == k as u32)
                .count() as u32;
            pc.first_triangle = start;
            pc.triangle_count = n;
            start += n;
        }
    }

    /// Rebuilds the mesh from the coarse lattice by replaying its splits, pass by pass, but
    /// those of `merged` midpoints (and any whose edge the changed passes no longer make); the
    /// kept vertices keep their images and their tests. Returns each vertex's origin.
    fn rebuild<D>(
        &mut self,
        mesh: &mut VirtualMesh,
        merged: &FxHashSet<u32>,
        images: &mut Vec<Images>,
    ) -> Vec<Origin<D>> {
        let old_mesh = std::mem::replace(mesh, self.coarse.clone());
        let old_edges = std::mem::replace(&mut self.edges, self.coarse_tables.1.clone());
        let old_tris = std::mem::replace(&mut self.tris, self.coarse_tables.0.clone());
        let old_centres = std::mem::replace(&mut self.centre_tests, vec![None; self.tris.len()]);
        let history = std::mem::take(&mut self.history);
        let n = self.coarse.vertex_count();
        self.piece_of.truncate(n);
        self.moves.truncate(n);
        self.params.truncate(n);
        self.depth.truncate(n);
        self.midpoint.clear();
        let mut new_of = vec![NONE; old_mesh.vertex_count()];
        let mut origin: Vec<u32> = (0..n as u32).collect();
        new_of[..n].iter_mut().zip(0..).for_each(|(x, v)| *x = v);
        for old_group in history {
            let mut group = Vec::new();
            let mut touched = FxHashSet::default();
            for (m, (a, b)) in old_group {
                let (na, nb) = (new_of[a as usize], new_of[b as usize]);
                if merged.contains(&m) || na == NONE || nb == NONE {
                    continue;
                }
                let e = key(na, nb);
                let Some(slot) = self.edges.get(&e).copied() else {
                    continue;
                };
                if self.midpoint.contains_key(&e) {
                    continue;
                }
                let o = m as usize;
                let sample = Sample {
                    position: old_mesh.positions[o],
                    normal: old_mesh.normals[o],
                    uv: old_mesh.uvs[o],
                };
                let v = self.push_vertex(mesh, e, sample);
                mesh.neighbours[v as usize] = old_mesh.neighbours[o];
                mesh.cpvv[v as usize] = old_mesh.cpvv[o];
                new_of[o] = v;
                origin.push(m);
                self.midpoint.insert(e, v);
                group.push((v, e));
                touched.extend(slot.tris.into_iter().filter(|&t| t != NONE));
            }
            let mut touched: Vec<u32> = touched.into_iter().collect();
            touched.sort_unstable();
            for t in touched {
                self.retriangulate(mesh, t);
            }
            if !group.is_empty() {
                self.history.push(group);
            }
        }
        self.new_edges.clear();
        self.new_tris.clear();
        // The kept tests, moved to the new indices.
        let moved = |v: u32| Some(new_of[v as usize]).filter(|&x| x != NONE);
        for (&(a, b), old) in &old_edges {
            if let (Some(na), Some(nb), Some(t)) = (moved(a), moved(b), old.test) {
                if let Some(slot) = self.edges.get_mut(&key(na, nb)) {
                    slot.test = Some(t);
                }
            }
        }
        let sorted = |mut t: [u32; 3]| {
            t.sort_unstable();
            t
        };
        let centres: FxHashMap<[u32; 3], Test> = old_tris
            .iter()
            .zip(&old_centres)
            .filter_map(|((t, _), c)| {
                let moved = [moved(t[0])?, moved(t[1])?, moved(t[2])?];
                Some((sorted(moved), (*c)?))
            })
            .collect();
        for (k, (t, _)) in self.tris.iter().enumerate() {
            self.centre_tests[k] = centres.get(&sorted(*t)).copied();
        }
        let old_images = std::mem::take(images);
        *images = origin
            .iter()
            .map(|&o| old_images[o as usize].clone())
            .collect();
        origin.into_iter().map(Origin::Old).collect()
    }
}

/// The solves of the test points of `items` (`point_of`: the point and whether it is settled
/// unseen without a solve), by item: `None` for the settled ones.
fn solve_unsettled<S: Solve, T>(
    solver: &S,
    items: &[T],
    point_of: impl Fn(&T) -> (DVec3, bool),
) -> Vec<Option<(S::Data, Images)>> {
    let points: Vec<DVec3> = items
        .iter()
        .map(&point_of)
        .filter(|x| !x.1)
        .map(|x| x.0)
        .collect();
    let mut solved = solver.solve(&points).into_iter();
    items
        .iter()
        .map(|x| match point_of(x).1 {
            true => None,
            false => solved.next(),
        })
        .collect()
}

/// `f` over `items` in parallel, 64 at a time ([`crate::parallel::map_chunks`]: a rayon
/// parallel iterator inside a forward frame would wait on the frame's spinning team).
fn spread<T: Send, R: Send>(items: Vec<T>, f: impl Fn(T) -> R + Sync) -> Vec<R> {
    crate::parallel::map_chunks(items, 64, f)
}

/// The signed sag of midpoint image `m` across the chord between the images `a`, `b` (px, toward
/// the chord's left), where each has one branch; NaN otherwise.
fn sag_of(a: &Images, b: &Images, m: &Images) -> f64 {
    match (&a[..], &b[..], &m[..]) {
        (&[(_, pa)], &[(_, pb)], &[(_, pm)]) => {
            let chord = pb - pa;
            let len = chord.length();
            if len > 1e-12 {
                (pm - 0.5 * (pa + pb)).dot(chord.perp() / len)
            } else {
                f64::NAN
            }
        }
        _ => f64::NAN,
    }
}

/// Triangle `t` re-triangulated by the midpoints `mid` gives its edges (none: itself), the quad
/// of a two-edge split cut along its shorter diagonal by `length` (squared; ties: from `v0`).
pub(super) fn split_triangle(
    t: [u32; 3],
    mid: impl Fn((u32, u32)) -> Option<u32>,
    length: impl Fn(u32, u32) -> f64,
) -> Vec<[u32; 3]> {
    let m = [
        mid(key(t[0], t[1])),
        mid(key(t[1], t[2])),
        mid(key(t[2], t[0])),
    ];
    let count = m.iter().flatten().count();
    // Rotate so that the pattern starts at edge 0: (v0, v1, v2) with midpoints (m01, m12, m20).
    let rot = match count {
        1 => (0..3).find(|&r| m[r].is_some()).unwrap_or(0),
        2 => (0..3).find(|&r| m[(r + 2) % 3].is_none()).unwrap_or(0),
        _ => 0,
    };
    let v = [t[rot], t[(rot + 1) % 3], t[(rot + 2) % 3]];
    let mm = [m[rot], m[(rot + 1) % 3], m[(rot + 2) % 3]];
    match (count, mm) {
        (1, [Some(m01), _, _]) => vec![[v[0], m01, v[2]], [m01, v[1], v[2]]],
        (2, [Some(m01), Some(m12), _]) => {
            let mut out = vec![[m01, v[1], m12]];
            if length(v[0], m12) <= length(m01, v[2]) {
                out.extend([[v[0], m01, m12], [v[0], m12, v[2]]]);
            } else {
                out.extend([[v[0], m01, v[2]], [m01, m12, v[2]]]);
            }
            out
        }
        (3, [Some(m01), Some(m12), Some(m20)]) => vec![
            [v[0], m01, m20],
            [m01, v[1], m12],
            [m20, m12, v[2]],
            [m01, m12, m20],
        ],
        _ => vec![t],
    }
}

/// The reflections a step solves when no renderer does ([`refine::refine_for_view`]): the
/// scene's solver one point at a time, on the extended sheet past the rim where the mirror has
/// no point (the convex face of a convex sheet only), as the renderer draws them.
pub struct PlainSolve<'a> {
    pub mirror: crate::quadric::Mirror,
    pub extended: Option<crate::quadric::Mirror>,
    pub camera: &'a crate::scene::Camera,
    pub solver: crate::reflect::Solver,
}

impl<'a> PlainSolve<'a> {
    /// The scene's mirror (and its extension past the rim) seen by `camera`.
    pub fn new(
        scene: &Scene,
        camera: &'a crate::scene::Camera,
        solver: crate::reflect::Solver,
    ) -> Self {
        let m = &scene.mirror;
        let ext = m.extended();
        Self {
            mirror: *m,
            extended: (m.surface::<f64>().occlusion_impossible() && ext != *m).then_some(ext),
            camera,
            solver,
        }
    }

    /// The images of world point `p`.
    pub fn images(&self, p: DVec3) -> Images {
        use crate::reflect::{Precision, Target};
        let eye = self.camera.eye;
        let solve = |m: &crate::quadric::Mirror| {
            m.reflections(
                eye,
                Target::Point(p),
                &Options::new(self.solver, Precision::F64),
            )
        };
        let mut r = solve(&self.mirror);
        if r.points().is_empty() {
            if let Some(ext) = &self.extended {
                r = solve(ext);
            }
        }
        images_of(self.camera, r.points().iter().map(|rp| rp.point))
    }
}

/// The images of reflection points `points` seen by `camera` (those in front of it).
pub fn images_of(camera: &crate::scene::Camera, points: impl Iterator<Item = DVec3>) -> Images {
    points
        .filter_map(|r| {
            camera
                .project(r)
                .filter(|&(_, _, depth)| depth > 0.0)
                .map(|(x, y, _)| (r, DVec2::new(x, y)))
        })
        .take(super::refine::MAX_IMAGES)
        .collect()
}

impl Solve for PlainSolve<'_> {
    type Data = ();
    fn solve(&self, points: &[DVec3]) -> Vec<((), Images)> {
        spread(points.to_vec(), |p| ((), self.images(p)))
    }
}
