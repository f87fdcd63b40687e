//! The forward-projection renderer (the paper's method \[MNG13\] §3, done exactly): every scheduled
//! virtual vertex is projected through the mirror by an exact solver, the reflected triangles are
//! rasterised onto the mirror's image, and the scene itself is rasterised around it.
//!
//! Per frame:
//! 1. **Project**: the CPVV schedule names the vertices to re-project (all of them when CPVV is
//!    off); each one's reflection points R (world frame) are solved in parallel. The others keep
//!    their last R — that staleness is what CPVV trades for speed. Particles are re-projected
//!    every frame.
//! 2. **Direct view**: the virtual meshes rasterised with a z-buffer (camera depth) — flat pieces
//!    by their corners' triangles where the camera allows ([`VirtualMesh::direct_triangles`]:
//!    the same surface, far fewer triangles), curved ones by their lattice — and the mirror found
//!    per pixel by exact ray–quadric intersection inside its projected bounds; an object in
//!    front of the mirror hides it.
//! 3. **Reflection**: each triangle whose vertices all have reflection points is drawn on the
//!    mirror pixels through the projections of its R's, with perspective-correct interpolation of
//!    the source point, uv and normal. Occlusion inside the reflection: [`Occlusion::Painter`]
//!    (objects far from the mirror first, later ones overwrite) or [`Occlusion::Exact`] (per-pixel
//!    depth = interpolated |R − P|, the distance along the reflected ray, exact for one bounce).
//!    Where a vertex has several reflection points (concave mirrors), each solution branch forms
//!    its own image: the three vertices' solutions are matched as mutual nearest neighbours on the
//!    mirror, and triangles without a consistent match are not drawn (counted).
//! 4. **Shade** with [`crate::shade`], exactly as the reference does; mirror pixels that show no
//!    object get the environment along the exact reflected direction of the pixel. A frame of
//!    [`Outputs::All`] is interpolated and shaded in f64 with every per-pixel output written; a
//!    frame of [`Outputs::Rgb`] (the real-time pass, `forward::realtime`) only gets its colours, shaded
//!    in f32 eight pixels at a time from the same visibility buffers.
//!
//! The parallel stages run through [`crate::parallel::map_spinning`] inside one
//! [`crate::parallel::with_team`] a frame (a frame is a dozen short stages; waking a sleeping
//! thread at each one's start or end cost a large share of it).
//!
//! `Frame::timings` holds the stages (`project`, `direct`, `raster`, `shade`, `total`,
//! `reflection_update` = `project` + `raster`) and their parts (`direct_geometry`,
//! `direct_visibility`, `mirror_probe`, `reflected_geometry`, `reflected_visibility`,
//! `shade_prepare`), in seconds.

mod direct;
mod mirror;
mod project;
pub mod raster;
mod realtime;
mod reflected;
mod render;
mod rim;
mod visibility;

use crate::frame::{
    ForwardStats, Frame, FrameStats, GpuCounters, Outputs, PixelSample, RefineCounters, NONE,
};
use crate::gpu::{Device, GpuError};
use crate::parallel::{map_into, map_into_indexed, map_spinning, with_team};
use crate::quadric::{MirrorHit, WorldMirror};
use crate::reference::SceneBvh;
use crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX;
use crate::reflect::roots::quadratic_roots;
use crate::reflect::{NotVisibleReason, Precision, Reflections, Solver, Target};
use crate::scene::{Camera, Scene};
use crate::shade::{Occluder, Shader, ShaderF32, SurfacePoint};
use crate::tessellate::{
    mirror_bounds, particle_quads, refine, tessellate, CpvvSchedule, Rule, TessellateError,
    VirtualMesh,
};
use arrayvec::ArrayVec;
use glam::{DVec2, DVec3};
use raster::{perspective_correct, Setup};
use serde::Serialize;
use std::time::Instant;
use {mirror::*, project::*, visibility::*};

/// Occlusion inside the reflection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Occlusion {
    /// The paper's Painter's algorithm: objects far from the mirror drawn first.
    Painter,
    /// Per-pixel depth |R − P| (exact for a single bounce).
    Exact,
}

/// Forward-renderer parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ForwardParams {
    pub solver: Solver,
    /// f64, or f32 with catoptric's f32 strategy: vertices whose predicted image error exceeds
    /// [`UNRELIABLE_IMAGE_ERROR_PX`] (or that f32 finds no visible point for) are re-solved in
    /// f64 ([`crate::reflect::solve_f32_checked`]).
    pub precision: Precision,
    pub occlusion: Occlusion,
    /// Overrides the scene's `cpvv.enabled` when set.
    pub cpvv: Option<bool>,
    /// Where stage 1 (projection) runs: on the GPU ([`crate::gpu`]; `precision` F32 is the
    /// plain f32 kernel, F64 the double-f32-refined one) or the CPU. `Auto` takes the GPU when
    /// an adapter exists.
    pub device: Device,
}

impl Default for ForwardParams {
    fn default() -> Self {
        Self {
            solver: Solver::Fast,
            precision: Precision::F64,
            occlusion: Occlusion::Exact,
            cpvv: None,
            device: Device::Cpu,
        }
    }
}

/// Why a forward renderer cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum ForwardError {
    #[error(transparent)]
    Tessellate(#[from] TessellateError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// The GPU's part of a forward renderer: the context and the compiled projection kernel.
struct GpuStage {
    ctx: &'static crate::gpu::Context,
    projector: crate::gpu::ReflectionKernel,
    rasterizer: crate::gpu::raster::Rasterizer,
    /// Visibility passes that failed on the GPU and ran on the CPU (since construction).
    raster_failures: u64,
    /// The last frame's: GPU time of the projection pass (s, timestamps), its read-back (s),
    /// and the vertices the GPU did not settle (solved on the CPU), by cause
    /// ([`crate::gpu::Unsettled`] order).
    last: (Option<f64>, f64, [u64; 5]),
}

impl GpuStage {
    /// What this renderer's GPU work has sent and read back so far.
    fn traffic(&self) -> crate::gpu::Traffic {
        self.projector.traffic() + self.rasterizer.traffic()
    }
}

/// Most reflection points kept per vertex.
const MAX_BRANCHES: usize = 4;

/// Reflection points of one vertex (world frame).
pub type MirrorPoints = ArrayVec<DVec3, MAX_BRANCHES>;

/// The renderer's state across frames: the virtual mesh, the CPVV schedule and every vertex's
/// last reflection points.
pub struct ForwardRenderer<'a> {
    pub scene: &'a Scene,
    pub mesh: VirtualMesh,
    pub params: ForwardParams,
    schedule: CpvvSchedule,
    /// Last reflection points per virtual vertex (stale where not re-projected).
    pub solutions: Vec<MirrorPoints>,
    /// For the vertices without any: their points on the extended sheet past the mirror's rim
    /// (the support of the triangles that straddle the rim, [`rim`]).
    beyond: Vec<MirrorPoints>,
    rim: rim::Rim,
    /// Per mesh triangle, its edges on an object's outline ([`rim::outline_edges`]).
    outline: Vec<u8>,
    /// The predicted image error (px) of each vertex's reflection points, worst over its
    /// solutions (0 where it has none; [`crate::reflect::condition`]).
    pub vertex_error_px: Vec<f32>,
    /// Draw order of objects in Painter mode (farthest from the mirror first).
    painter_rank: Vec<u32>,
    /// Per object: a mesh, its faces shaded flat ([`flat_shade`]).
    flat_object: Vec<bool>,
    /// The virtual vertices the last rendered frame re-projected.
    pub projected_last_frame: Vec<u32>,
    /// The virtual vertices' world positions and normals at frame `world_frame` (kept: only
    /// animated objects' vertices move from frame to frame).
    world: (Vec<DVec3>, Vec<DVec3>),
    world_frame: Option<u32>,
    scratch: Scratch,
    /// The BVH for shadow rays (only when the scene declares shadows), its moving part at the
    /// last frame rendered.
    shadow_bvh: Option<SceneBvh>,
    /// What the error rule's last refinement did, under that rule.
    pub refinement: Option<refine::RefineStats>,
    /// The error rule's mesh kept along the path and adapted to each new view.
    follower: Option<refine::Follower>,
    /// The CPVV clock tick, frame and camera (eye, target) the mesh was last refined for.
    refined_at: Option<(u32, u32, DVec3, DVec3)>,
    /// The CPVV policy in force (the scene's, or the parameters' override).
    cpvv_params: crate::tessellate::CpvvParams,
    /// Whether the mesh of the frame being rendered was refined for its own view (the frame it
    /// was last refined for, e.g. frame 0 at construction, or re-refined now).
    refined_this_frame: bool,
    /// Stage 1 on the GPU (`ForwardParams::device`).
    gpu: Option<GpuStage>,
    /// The camera that replaces the scene's ([`ForwardRenderer::set_view`]).
    view: Option<Camera>,
    /// The tick CPVV counts in, when not the frame ([`ForwardRenderer::set_clock`]).
    clock: Option<u32>,
}

/// What the solver found for one vertex ([`solved_from`]).
#[derive(Clone)]
struct VertexReflections {
    points: MirrorPoints,
    /// Predicted image error (px), worst over `points`.
    error_px: f32,
    status: Status,
    /// The f32 strategy re-solved it in f64.
    fell_back: bool,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Status {
    Visible,
    NotVisible,
    Degenerate,
}

/// A vertex as the rasteriser sees it.
#[derive(Clone, Copy, Debug, Default)]
struct RasterVertex {
    screen: DVec2,
    /// View depth of the projected point (for perspective-correct interpolation).
    view_depth: f64,
    /// Depth for the occlusion test (|R − P| in the reflection, view depth in the direct pass).
    depth: f64,
    source: DVec3,
    mirror_point: DVec3,
    normal: DVec3,
    uv: [f64; 2],
    object: u32,
    material: u32,
    /// Predicted image error of `mirror_point` (px; 0 in the direct view).
    error_px: f32,
}

/// A triangle to rasterise: three indices into the vertex table, its draw rank, and the face
/// whose plane shades it.
#[derive(Clone, Copy, Debug)]
struct RasterTri {
    v: [u32; 3],
    rank: u32,
    /// The mesh face it is part of (the pass's own numbering), shaded flat with that face's
    /// normal ([`flat_shade`]), or [`SMOOTH`]: its vertices' normals interpolated.
    flat: u32,
}

/// [`RasterTri::flat`] of a triangle shaded with its vertices' normals.
const SMOOTH: u32 = u32::MAX;

/// Gives every flat triangle's vertices its face's normal `normal_of(flat)`: a vertex whose
/// normal differs (by more than [`FLAT_NORMAL_TOLERANCE`]) is copied with that normal (a mesh's
/// vertices are shared by faces of other planes), once per vertex and plane, so that every
/// shading path sees a flat triangle, as the reference traces it. A face's lattice triangles
/// share its plane: their vertices inside the face keep theirs, those on its edges are copied
/// once for it.
fn flat_shade(
    verts: &mut Vec<RasterVertex>,
    tris: &mut [RasterTri],
    normal_of: impl Fn(u32) -> DVec3,
) {
    let mut copies: rustc_hash::FxHashMap<(u32, [i64; 3]), u32> = Default::default();
    let mut last = (SMOOTH, DVec3::ZERO);
    for t in tris.iter_mut().filter(|t| t.flat != SMOOTH) {
        if last.0 != t.flat {
            last = (t.flat, normal_of(t.flat));
        }
        let n = last.1;
        // The plane, to the tolerance: a face's lattice triangles find the same copies.
        let plane = (n / FLAT_NORMAL_TOLERANCE)
            .round()
            .to_array()
            .map(|c| c as i64);
        for v in &mut t.v {
            let old = *v;
            if verts[old as usize]
                .normal
                .abs_diff_eq(n, FLAT_NORMAL_TOLERANCE)
            {
                continue;
            }
            *v = *copies.entry((old, plane)).or_insert_with(|| {
                let mut c = verts[old as usize];
                c.normal = n;
                verts.push(c);
                verts.len() as u32 - 1
            });
        }
    }
}

/// How far (per component) a vertex's normal may be from its flat triangle's and be kept
/// ([`flat_shade`]): rounding, not a shading difference.
const FLAT_NORMAL_TOLERANCE: f64 = 1e-9;

/// The unit normal of the plane through `p` (a face's corners, wound as the face).
fn face_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
}

/// A visibility buffer: per pixel of its window, the depth of the drawn point and the triangle
/// drawn, in two arrays (the mirror probe reads only the depths, shading only the triangles).
/// f32 depth: clearing and filling the buffer is memory-bound, and 6e-8 relative
/// is far below any depth gap between two surfaces.
#[derive(Default)]
struct Visible {
    depth: Vec<f32>,
    /// Triangle index; [`NO_TRIANGLE`] = nothing drawn.
    tri: Vec<u32>,
}

const NO_TRIANGLE: u32 = u32::MAX;

impl Visible {
    /// The triangle drawn at `k`, if any.
    #[inline]
    fn hit(&self, k: usize) -> Option<u32> {
        let t = self.tri[k];
        (t != NO_TRIANGLE).then_some(t)
    }
}

/// Mirror states of a pixel.
const MIRROR_NONE: u8 = 0;
const MIRROR_BACK: u8 = 1;
const MIRROR_FRONT: u8 = 2;

/// Per-frame buffers kept across frames (no reallocation, no page faults).
#[derive(Default)]
struct Scratch {
    /// The direct view's raster vertices and triangles.
    direct_verts: Vec<RasterVertex>,
    direct_tris: Vec<RasterTri>,
    /// The reflection's.
    refl_verts: Vec<RasterVertex>,
    refl_tris: Vec<RasterTri>,
    direct: Visible,
    reflected: Visible,
    mirror: Vec<u8>,
    /// View depth of the mirror hit at each front mirror pixel (window-sized).
    mirror_depth: Vec<f32>,
    /// Triangle setups and bins of the two visibility passes (direct, reflected): the RGB
    /// pass prepares only the triangles whose setup covers a pixel.
    prepass: [Prepass; 2],
    /// The drawn triangles prepared for the f32 RGB pass (direct, reflected).
    shade_direct: Vec<realtime::RunTri>,
    /// The direct triangles as the pixel-by-pixel path holds them, where shadow rays are traced.
    shade_direct_full: Vec<realtime::ShadeTri>,
    shade_reflected: Vec<realtime::ShadeTri>,
}

/// Which vertices each frame projects: CPVV's schedule under the distance rule; under the
/// error rule (`error_rule`) every vertex every frame, CPVV there timing only the mesh's
/// adaptation to the view ([`ForwardRenderer::follow_view`]).
fn projection_schedule(
    mesh: &VirtualMesh,
    cpvv: crate::tessellate::CpvvParams,
    error_rule: bool,
) -> CpvvSchedule {
    let enabled = cpvv.enabled && !error_rule;
    CpvvSchedule::new(mesh, crate::tessellate::CpvvParams { enabled, ..cpvv })
}

impl<'a> ForwardRenderer<'a> {
    pub fn new(scene: &'a Scene, mut params: ForwardParams) -> Result<Self, ForwardError> {
        params.device = params.device.resolve()?.0;
        let gpu = match params.device {
            Device::Gpu => {
                let ctx = crate::gpu::context()?;
                Some(GpuStage {
                    ctx,
                    projector: crate::gpu::ReflectionKernel::new(ctx)?,
                    rasterizer: crate::gpu::raster::Rasterizer::new(ctx)?,
                    raster_failures: 0,
                    last: (None, 0.0, [0; 5]),
                })
            }
            _ => None,
        };
        let mesh = tessellate(scene)?;
        let follower =
            (scene.tessellation.rule == Rule::Error).then(|| refine::Follower::new(scene, &mesh));
        let cam0 = scene.camera_at(0);
        let mut cpvv = scene.cpvv;
        if let Some(on) = params.cpvv {
            cpvv.enabled = on;
        }
        let schedule = projection_schedule(&mesh, cpvv, follower.is_some());
        let (centre, _) = mirror_bounds(scene);
        let mut order: Vec<(f64, u32)> = scene
            .objects
            .iter()
            .map(|o| {
                (
                    -(o.world_from_object(0).translation - centre).length(),
                    o.id,
                )
            })
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut painter_rank = vec![0; scene.objects.len() + 1];
        for (rank, (_, id)) in order.iter().enumerate() {
            painter_rank[*id as usize] = rank as u32;
        }
        // Particles (the last id) are drawn last.
        painter_rank[scene.objects.len()] = scene.objects.len() as u32;
        let n = mesh.vertex_count();
        let outline = rim::outline_edges(&mesh.triangles, &mesh.world_positions(scene, 0));
        let mut r = Self {
            scene,
            mesh,
            params,
            schedule,
            solutions: vec![MirrorPoints::new(); n],
            beyond: vec![MirrorPoints::new(); n],
            rim: rim::Rim::new(&scene.mirror, params.solver),
            outline,
            vertex_error_px: vec![0.0; n],
            painter_rank,
            flat_object: scene
                .objects
                .iter()
                .map(|o| matches!(o.shape, crate::scene::Shape::Mesh(_)))
                .collect(),
            projected_last_frame: Vec::new(),
            world: Default::default(),
            world_frame: None,
            scratch: Scratch::default(),
            shadow_bvh: None,
            refinement: None,
            follower,
            refined_at: Some((0, 0, cam0.eye, cam0.target)),
            cpvv_params: cpvv,
            refined_this_frame: true,
            gpu,
            view: None,
            clock: None,
        };
        // The error rule's refinement for frame 0: preprocessing, as the paper's tessellation.
        if r.follower.is_some() {
            r.adapt_mesh(0, 0);
        }
        Ok(r)
    }

    /// The camera of frame `frame`: the view set by [`ForwardRenderer::set_view`], else the
    /// scene's (its camera path at `frame`).
    pub fn camera_at(&self, frame: u32) -> Camera {
        self.view.unwrap_or_else(|| self.scene.camera_at(frame))
    }

    /// Renders from `view` instead of the scene's camera from now on (`None`: the scene's
    /// again); the interactive viewer's camera. Frames keep their meaning for animation, and
    /// CPVV and the error rule follow the view as they follow a camera path.
    pub fn set_view(&mut self, view: Option<Camera>) {
        self.view = view;
    }

    /// Where stage 1 runs: "cpu", or "gpu: " and the adapter's name.
    pub fn device_name(&self) -> String {
        match &self.gpu {
            Some(g) => format!("gpu: {}", g.ctx.adapter_name()),
            None => "cpu".into(),
        }
    }

    /// Under the error rule, adapts the mesh to the camera at `frame` when the view has changed
    /// (the camera, or an animated object) and CPVV would refresh its interior vertices now:
    /// every frame with CPVV off; with it on, `refresh_every` frames after the last refinement
    /// or once the camera has moved more than `move_threshold`. That is what CPVV means under
    /// the error rule: between two refreshes the mesh stays as adapted to an earlier view, but
    /// every one of its vertices is projected each frame (a few thousand, 10–20 times cheaper
    /// than the adaptation), so no point is stale — the paper's CPVV keeps the distance rule's
    /// interior points stale instead, its mesh being fixed. Returns the seconds spent
    /// projecting and refining and the projection's counts, when it ran ([`Self::adapt_mesh`]).
    fn follow_view(&mut self, frame: u32) -> Option<(f64, f64, [u64; 4])> {
        let tick = self.tick_of(frame);
        self.refined_this_frame = matches!(self.refined_at, Some((t, ..)) if t == tick);
        self.follower.as_ref()?;
        let cam = self.camera_at(frame);
        let animated = self.scene.objects.iter().any(|o| o.animation.is_some());
        let p = self.cpvv_params;
        let due = match self.refined_at {
            None => true,
            Some((t, f, eye, target)) => {
                let changed = eye != cam.eye || target != cam.target || (animated && f != frame);
                changed
                    && (!p.enabled
                        || tick.abs_diff(t) >= p.refresh_every
                        || (p.move_threshold > 0.0 && (cam.eye - eye).length() > p.move_threshold))
            }
        };
        due.then(|| self.adapt_mesh(frame, tick))
    }

    /// Under the error rule, drops the mesh followed so far and refines the coarse lattice
    /// for the camera at `frame` from scratch (what a renderer constructed for that view does;
    /// the check that following a path loses nothing).
    pub fn refine_afresh(&mut self, frame: u32) {
        let Some(f) = &self.follower else {
            return;
        };
        let coarse = f.coarse().clone();
        self.follower = Some(refine::Follower::new(self.scene, &coarse));
        let n = coarse.vertex_count();
        self.mesh = coarse;
        self.solutions = vec![MirrorPoints::new(); n];
        self.beyond = vec![MirrorPoints::new(); n];
        self.vertex_error_px = vec![0.0; n];
        self.schedule = projection_schedule(&self.mesh, self.cpvv_params, true);
        self.world_frame = None;
        self.adapt_mesh(frame, self.tick_of(frame));
        self.outline = rim::outline_edges(
            &self.mesh.triangles,
            &self.mesh.world_positions(self.scene, 0),
        );
    }

    /// Every vertex of the mesh projected for the camera at `frame`, then the mesh adapted to
    /// that view ([`refine::Follower::step`]: its test points solved as vertices are, a test
    /// point that becomes a vertex keeping its solve). Returns the seconds of the projection
    /// and of the refinement, and the projection's counts (new vertices included).
    fn adapt_mesh(&mut self, frame: u32, tick: u32) -> (f64, f64, [u64; 4]) {
        let scene = self.scene;
        let cam = self.camera_at(frame);
        let t0 = Instant::now();
        let (mut world, mut normals) = std::mem::take(&mut self.world);
        self.mesh
            .update_world(scene, (self.world_frame, frame), &mut world, &mut normals);
        self.world_frame = Some(frame);
        let all: Vec<u32> = (0..self.mesh.vertex_count() as u32).collect();
        let mut counts = self.project_vertices(cam.eye, &world, &all, cam.focal_px());
        self.schedule.mark_projected(tick, cam.eye);
        let project_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let images: Vec<refine::Images> =
            crate::parallel::map_chunks((0..all.len()).collect(), 256, |k| {
                images_of_vertex(&cam, &self.solutions[k], &self.beyond[k])
            });
        let view = crate::tessellate::follow::FrameView::at(scene, frame, cam);
        let solve = RendererSolve::new(scene, self.params, &self.rim, cam);
        let mut follower = self.follower.take().expect("the error rule");
        let (stats, origin) = follower.step(&mut self.mesh, &view, images, &solve);
        self.follower = Some(follower);
        if let Some(origin) = origin {
            counts = self.take_origin(origin, counts);
            self.schedule = projection_schedule(&self.mesh, self.cpvv_params, true);
            self.schedule.mark_projected(tick, cam.eye);
            self.outline =
                rim::outline_edges(&self.mesh.triangles, &self.mesh.world_positions(scene, 0));
            self.mesh
                .update_world(scene, (None, frame), &mut world, &mut normals);
        }
        self.world = (world, normals);
        self.refinement = Some(stats);
        self.refined_at = Some((tick, frame, cam.eye, cam.target));
        self.refined_this_frame = true;
        (project_s, t1.elapsed().as_secs_f64(), counts)
    }

    /// The per-vertex answers rearranged after a refinement step: each vertex's from where
    /// `origin` says (the kept ones moved, the new ones from their tests' solves, whose counts
    /// are added to `counts`).
    fn take_origin(
        &mut self,
        origin: Vec<refine::Origin<VertexSolve>>,
        mut counts: [u64; 4],
    ) -> [u64; 4] {
        let n = origin.len();
        let grew = origin
            .iter()
            .enumerate()
            .all(|(k, o)| !matches!(o, refine::Origin::Old(j) if *j as usize != k));
        let old = match grew {
            true => Default::default(),
            false => (
                std::mem::replace(&mut self.solutions, vec![MirrorPoints::new(); n]),
                std::mem::replace(&mut self.beyond, vec![MirrorPoints::new(); n]),
                std::mem::replace(&mut self.vertex_error_px, vec![0.0; n]),
            ),
        };
        self.solutions.resize(n, MirrorPoints::new());
        self.beyond.resize(n, MirrorPoints::new());
        self.vertex_error_px.resize(n, 0.0);
        for (k, o) in origin.into_iter().enumerate() {
            match o {
                refine::Origin::Old(j) if !grew => {
                    let j = j as usize;
                    self.solutions[k] = old.0[j].clone();
                    self.beyond[k] = old.1[j].clone();
                    self.vertex_error_px[k] = old.2[j];
                }
                refine::Origin::Old(_) => {}
                refine::Origin::New(v) => {
                    let c = self.keep_solve(k, v);
                    counts = std::array::from_fn(|i| counts[i] + c[i]);
                }
            }
        }
        counts
    }

    /// Counts CPVV's refresh interval (`refresh_every`) and the error rule's re-refinement in
    /// `clock` ticks instead of frames (`None`: in frames again). The interactive viewer sets
    /// its own frame count: a camera orbited on a paused frame is still refreshed every
    /// `refresh_every` viewer frames, as during a camera path. The clock should only grow.
    pub fn set_clock(&mut self, clock: Option<u32>) {
        self.clock = clock;
    }

    /// The tick CPVV counts for frame `frame`: the clock when set, else the frame.
    pub(crate) fn tick_of(&self, frame: u32) -> u32 {
        self.clock.unwrap_or(frame)
    }

    /// Renders frame `frame` (frames should be asked in order: CPVV staleness is relative to the
    /// previous ones).
    pub fn render(&mut self, frame: u32) -> Frame {
        let cam = self.camera_at(frame);
        let mut out = Frame::new(cam.width, cam.height);
        self.render_into(frame, &mut out);
        out
    }

    /// [`ForwardRenderer::render`] into an existing frame of the camera's size (reused buffers:
    /// what a real-time loop does).
    ///
    /// The frame runs on a thread of rayon's pool (moved there once, when called from another
    /// thread): a parallel stage started from inside the pool costs under a microsecond, one
    /// started from outside it waits for a worker to wake — 17 to 80 µs each (measured on this
    /// project's 2-core machine), a dozen times a frame. `total` includes the move.
    pub fn render_into(&mut self, frame: u32, out: &mut Frame) {
        let t_start = Instant::now();
        // The pool's other threads kept for the frame's stages (`parallel::with_team`).
        if rayon::current_thread_index().is_some() {
            with_team(|| self.render_on_worker(frame, out, t_start));
        } else {
            rayon::scope(|_| with_team(|| self.render_on_worker(frame, out, t_start)));
        }
    }
}
