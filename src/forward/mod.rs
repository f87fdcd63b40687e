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

pub mod raster;
mod realtime;
mod rim;

use crate::frame::{Frame, Outputs, PixelSample, NONE};
use crate::parallel::{map_into, map_into_indexed, map_spinning, with_team};
use crate::quadric::{MirrorHit, WorldMirror};
use crate::reference::SceneBvh;
use crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX;
use crate::reflect::roots::quadratic_roots;
use crate::reflect::{NotVisibleReason, Precision, Reflection, Solver, Target};
use crate::scene::{Camera, Scene};
use crate::shade::{Occluder, Shader, ShaderF32, SurfacePoint};
use crate::tessellate::{
    mirror_bounds, particle_quads, tessellate, CpvvSchedule, TessellateError, VirtualMesh,
};
use arrayvec::ArrayVec;
use glam::{DVec2, DVec3};
use raster::{perspective_correct, Setup};
use serde::Serialize;
use std::time::Instant;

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
}

impl Default for ForwardParams {
    fn default() -> Self {
        Self {
            solver: Solver::Fast,
            precision: Precision::F64,
            occlusion: Occlusion::Exact,
            cpvv: None,
        }
    }
}

/// Most reflection points kept per vertex.
const MAX_BRANCHES: usize = 4;

/// Reflection points of one vertex (world frame).
pub type Solutions = ArrayVec<DVec3, MAX_BRANCHES>;

/// The renderer's state across frames: the virtual mesh, the CPVV schedule and every vertex's
/// last reflection points.
pub struct ForwardRenderer<'a> {
    pub scene: &'a Scene,
    pub mesh: VirtualMesh,
    pub params: ForwardParams,
    schedule: CpvvSchedule,
    /// Last reflection points per virtual vertex (stale where not re-projected).
    pub solutions: Vec<Solutions>,
    /// For the vertices without any: their points on the extended sheet past the mirror's rim
    /// (the support of the triangles that straddle the rim, [`rim`]).
    beyond: Vec<Solutions>,
    rim: rim::Rim,
    /// Per mesh triangle, its edges on an object's outline ([`rim::outline_edges`]).
    outline: Vec<u8>,
    /// The predicted image error (px) of each vertex's reflection points, worst over its
    /// solutions (0 where it has none; [`crate::reflect::condition`]).
    pub vertex_error_px: Vec<f32>,
    /// Draw order of objects in Painter mode (farthest from the mirror first).
    painter_rank: Vec<u32>,
    /// The virtual vertices the last rendered frame re-projected.
    pub projected_last_frame: Vec<u32>,
    /// The virtual vertices' world positions and normals at frame `world_frame` (kept: only
    /// animated objects' vertices move from frame to frame).
    world: (Vec<DVec3>, Vec<DVec3>),
    world_frame: Option<u32>,
    scratch: Scratch,
    /// The BVH for shadow rays (only when the scene declares shadows) and the frame it was
    /// built for.
    shadow_bvh: Option<(u32, SceneBvh)>,
}

/// What the solver found for one vertex ([`solved_from`]).
#[derive(Clone)]
struct Solved {
    points: Solutions,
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

/// A solver's answer for one vertex as the renderer keeps it (up to [`MAX_BRANCHES`] points and
/// their worst predicted image error for a camera of `focal_px`).
fn solved_from(r: &Reflection, fell_back: bool, focal_px: f64) -> Solved {
    let status = match r {
        Reflection::Visible(_) => Status::Visible,
        Reflection::NotVisible(_) => Status::NotVisible,
        Reflection::Degenerate(_) => Status::Degenerate,
    };
    let mut out = Solved {
        points: Solutions::new(),
        error_px: 0.0,
        status,
        fell_back,
    };
    for rp in r.points().iter().take(MAX_BRANCHES) {
        out.points.push(rp.point);
        out.error_px = out
            .error_px
            .max(rp.sensitivity.image_error_px(focal_px) as f32);
    }
    out
}

/// The reflection points of world point `p` seen from `eye`, with their predicted image error
/// (px, for a camera of `focal_px`) and the answer's kind, one point at a time (the f32
/// strategy, and the particles).
fn solve_vertex(
    scene: &Scene,
    params: ForwardParams,
    eye: DVec3,
    p: DVec3,
    focal_px: f64,
) -> Solved {
    let mirror = &scene.mirror;
    let (r, fell_back) = match params.precision {
        Precision::F64 => (
            mirror.reflection_points(params.solver, Precision::F64, eye, Target::Point(p)),
            false,
        ),
        Precision::F32 => mirror.reflection_points_f32_checked(
            params.solver,
            eye,
            Target::Point(p),
            UNRELIABLE_IMAGE_ERROR_PX / focal_px,
        ),
    };
    solved_from(&r, fell_back, focal_px)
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

/// A triangle to rasterise: three indices into the vertex table, and its draw rank.
#[derive(Clone, Copy, Debug)]
struct RasterTri {
    v: [u32; 3],
    rank: u32,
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

impl<'a> ForwardRenderer<'a> {
    pub fn new(scene: &'a Scene, params: ForwardParams) -> Result<Self, TessellateError> {
        let mesh = tessellate(scene)?;
        let mut cpvv = scene.cpvv;
        if let Some(on) = params.cpvv {
            cpvv.enabled = on;
        }
        let schedule = CpvvSchedule::new(&mesh, cpvv);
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
        Ok(Self {
            scene,
            mesh,
            params,
            schedule,
            solutions: vec![Solutions::new(); n],
            beyond: vec![Solutions::new(); n],
            rim: rim::Rim::new(&scene.mirror, params.solver),
            outline,
            vertex_error_px: vec![0.0; n],
            painter_rank,
            projected_last_frame: Vec::new(),
            world: Default::default(),
            world_frame: None,
            scratch: Scratch::default(),
            shadow_bvh: None,
        })
    }

    /// Renders frame `frame` (frames should be asked in order: CPVV staleness is relative to the
    /// previous ones).
    pub fn render(&mut self, frame: u32) -> Frame {
        let cam = self.scene.camera_at(frame);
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

    /// [`ForwardRenderer::render_into`] on a thread of rayon's pool, timed from `t_start`.
    fn render_on_worker(&mut self, frame: u32, out: &mut Frame, t_start: Instant) {
        let scene = self.scene;
        let cam = scene.camera_at(frame);
        assert_eq!(
            (out.width, out.height),
            (cam.width, cam.height),
            "frame size"
        );
        out.timings.clear();
        out.counters.clear();
        let mut scratch = std::mem::take(&mut self.scratch);

        // 1. Project the scheduled vertices.
        let t0 = Instant::now();
        let (mut world, mut normals) = std::mem::take(&mut self.world);
        self.mesh
            .update_world(scene, (self.world_frame, frame), &mut world, &mut normals);
        self.world_frame = Some(frame);
        let due = self.schedule.vertices_for_frame(frame, cam.eye);
        self.projected_last_frame.clone_from(&due);
        let focal_px = cam.focal_px();
        let [not_visible, degenerate, fell_back, unreliable] =
            self.project_vertices(cam.eye, &world, &due, focal_px);
        let particles = particle_quads(scene, frame);
        let particle_solutions: Vec<[Solved; 4]> = map_spinning(
            particles.iter().collect(),
            || (),
            |_, q| q.map(|c| solve_vertex(scene, self.params, cam.eye, c.position, focal_px)),
        );
        out.timings
            .insert("project".into(), t0.elapsed().as_secs_f64());
        out.counters
            .insert("vertices".into(), self.mesh.vertex_count() as u64);
        out.counters.insert(
            "vertices_projected".into(),
            due.len() as u64 + 4 * particles.len() as u64,
        );
        out.counters
            .insert("vertices_not_visible".into(), not_visible);
        out.counters
            .insert("vertices_degenerate".into(), degenerate);
        // Flagged by the condition estimate: the numerical error alone could move the image of
        // these vertices' reflections by more than UNRELIABLE_IMAGE_ERROR_PX.
        out.counters
            .insert("vertices_unreliable".into(), unreliable);
        if self.params.precision == Precision::F32 {
            out.counters
                .insert("vertices_f64_fallback".into(), fell_back);
        }

        // 2. Direct view: rasterise the virtual meshes; find the mirror per pixel.
        let t1 = Instant::now();
        let (mut direct_verts, mut direct_tris) = (
            std::mem::take(&mut scratch.direct_verts),
            std::mem::take(&mut scratch.direct_tris),
        );
        self.direct_geometry(
            &cam,
            (&world, &normals, &particles),
            &mut direct_verts,
            &mut direct_tris,
        );
        out.counters
            .insert("direct_triangles".into(), direct_tris.len() as u64);
        let td0 = t1.elapsed().as_secs_f64();
        visibility(
            cam.width,
            &direct_verts,
            &direct_tris,
            None,
            false,
            (0..cam.height, 0..cam.width),
            &mut scratch.prepass[0],
            &mut scratch.direct,
        );
        let td1 = t1.elapsed().as_secs_f64();
        let probe = MirrorProbe::new(scene, &cam);
        let region = MirrorRegion::new(&probe, &cam);
        mirror_pixels(
            &probe,
            &cam,
            &region,
            &scratch.direct,
            &mut scratch.mirror,
            &mut scratch.mirror_depth,
        );
        // The stage and its parts (seconds).
        let now = t1.elapsed().as_secs_f64();
        for (name, t) in [
            ("direct", now),
            ("direct_geometry", td0),
            ("direct_visibility", td1 - td0),
            ("mirror_probe", now - td1),
        ] {
            out.timings.insert(name.into(), t);
        }

        // 3. Reflection: the reflected triangles on the mirror pixels.
        let t2 = Instant::now();
        let (mut refl_verts, mut refl_tris) = (
            std::mem::take(&mut scratch.refl_verts),
            std::mem::take(&mut scratch.refl_tris),
        );
        let [dropped_invisible, dropped_branch, cut_at_contour, outline_points] = self
            .reflected_geometry(
                &cam,
                &world,
                &normals,
                (&particles, &particle_solutions),
                &mut refl_verts,
                &mut refl_tris,
            );
        let tg = t2.elapsed().as_secs_f64();
        let painter = self.params.occlusion == Occlusion::Painter;
        // Only the window of rows and columns where the mirror can be seen.
        let (mirror_rows, mirror_cols) = (region.rows.clone(), region.cols.clone());
        visibility(
            cam.width,
            &refl_verts,
            &refl_tris,
            Some(&scratch.mirror),
            painter,
            (mirror_rows.clone(), mirror_cols.clone()),
            &mut scratch.prepass[1],
            &mut scratch.reflected,
        );
        let now = t2.elapsed().as_secs_f64();
        out.timings.insert("raster".into(), now);
        out.timings.insert("reflected_geometry".into(), tg);
        out.timings.insert("reflected_visibility".into(), now - tg);
        out.counters.insert(
            "mirror_window_pixels".into(),
            (mirror_rows.len() * mirror_cols.len()) as u64,
        );
        out.counters
            .insert("triangles_drawn".into(), refl_tris.len() as u64);
        out.counters
            .insert("triangles_dropped_not_visible".into(), dropped_invisible);
        out.counters
            .insert("triangles_dropped_branch".into(), dropped_branch);
        out.counters
            .insert("triangles_cut_at_contour".into(), cut_at_contour);
        out.counters
            .insert("outline_points_solved".into(), outline_points);

        // 4. Shade.
        let t3 = Instant::now();
        // The shadow BVH: built once, rebuilt only when objects move (animation, particles).
        if scene.effects().shadows {
            let e = scene.effects();
            let stale = self.shadow_bvh.as_ref().is_none_or(|(f, _)| *f != frame);
            if self.shadow_bvh.is_none() || ((e.animation || e.particles) && stale) {
                self.shadow_bvh = Some((frame, SceneBvh::build(scene, frame)));
            }
        }
        let bvh = self.shadow_bvh.as_ref().map(|(_, b)| b);
        let shader = Shader::new(scene, bvh.map(|b| b as &dyn Occluder));
        if out.outputs == Outputs::Rgb {
            let fast = ShaderF32::new(&shader);
            // In parallel, in place (the vectors are kept across frames); a triangle whose
            // set-up covers no pixel centre is never looked up.
            let [direct_setups, refl_setups] = scratch.prepass.each_ref().map(|p| &p.setups);
            // The direct view's triangles are shaded in runs along rows (with their planes),
            // the reflection's pixel by pixel.
            prepare_drawn(
                &direct_tris,
                direct_setups,
                &mut scratch.shade_direct,
                |t| realtime::RunTri::new(&direct_verts, t, &fast, cam.eye),
            );
            // Shadow rays' lift needs the direct triangles' vertices too.
            if fast.traces_shadows() {
                prepare_drawn(
                    &direct_tris,
                    direct_setups,
                    &mut scratch.shade_direct_full,
                    |t| realtime::ShadeTri::new(&direct_verts, t, &fast),
                );
            } else {
                scratch.shade_direct_full.clear();
            }
            prepare_drawn(&refl_tris, refl_setups, &mut scratch.shade_reflected, |t| {
                realtime::ShadeTri::new(&refl_verts, t, &fast)
            });
            out.timings
                .insert("shade_prepare".into(), t3.elapsed().as_secs_f64());
            realtime::RgbPass {
                cam: &cam,
                environment: &scene.environment,
                probe: &probe,
                mirror: &scratch.mirror,
                direct: &scratch.direct,
                reflected: &scratch.reflected,
                region: &region,
                mirror_depth: &scratch.mirror_depth,
                direct_tris: &scratch.shade_direct,
                direct_full: &scratch.shade_direct_full,
                reflected_tris: &scratch.shade_reflected,
                shader: &fast,
            }
            .run(&mut out.rgb);
        } else {
            let w = cam.width as usize;
            let px = |rgb, mirror, object, source, reflection| PixelSample {
                rgb,
                mirror,
                object,
                source,
                reflection,
                predicted_error_px: f32::NAN,
            };
            let gen = cam.rays();
            let shadows = scene.effects().shadows;
            out.fill(|i, j| {
                let k = j * w + i;
                let (px_x, px_y) = (i as f64 + 0.5, j as f64 + 0.5);
                let sample = match scratch.mirror[k] {
                    MIRROR_FRONT => {
                        let dir = gen.direction(px_x, px_y);
                        let (point, normal) = probe
                            .hit(dir, f64::INFINITY)
                            .map_or((NONE, DVec3::Z), |h| (h.point, h.normal));
                        let kr = region.index(i, j);
                        match scratch.reflected.hit(kr) {
                            Some(t) => {
                                let b = bary_at(&refl_verts, &refl_tris[t as usize], px_x, px_y);
                                let sp =
                                    interpolate(&refl_verts, &refl_tris[t as usize], b, shadows);
                                let tri = &refl_tris[t as usize];
                                let r = interpolate_mirror(&refl_verts, tri, b);
                                PixelSample {
                                    predicted_error_px: tri
                                        .v
                                        .iter()
                                        .map(|&v| refl_verts[v as usize].error_px)
                                        .fold(0.0, f32::max),
                                    ..px(
                                        shader.radiance(&sp, point),
                                        true,
                                        sp.object + 1,
                                        sp.position,
                                        r,
                                    )
                                }
                            }
                            None => {
                                let rd = (dir - normal * (2.0 * dir.dot(normal))).normalize();
                                let rgb = match probe.bounces_again(point, normal, rd) {
                                    true => DVec3::ZERO,
                                    false => scene.environment.radiance(rd),
                                };
                                px(rgb, true, 0, NONE, point)
                            }
                        }
                    }
                    MIRROR_BACK => px(DVec3::splat(0.2), false, 0, NONE, NONE),
                    _ => match scratch.direct.hit(k) {
                        Some(t) => {
                            let b = bary_at(&direct_verts, &direct_tris[t as usize], px_x, px_y);
                            let sp =
                                interpolate(&direct_verts, &direct_tris[t as usize], b, shadows);
                            px(
                                shader.radiance(&sp, cam.eye),
                                false,
                                sp.object + 1,
                                sp.position,
                                NONE,
                            )
                        }
                        None => px(
                            scene.environment.radiance(gen.direction(px_x, px_y)),
                            false,
                            0,
                            NONE,
                            NONE,
                        ),
                    },
                };
                (sample, 0u64)
            });
        }
        out.counters.insert(
            "shadow_rays".into(),
            shader
                .shadow_rays
                .load(std::sync::atomic::Ordering::Relaxed),
        );
        out.timings
            .insert("shade".into(), t3.elapsed().as_secs_f64());
        out.timings
            .insert("total".into(), t_start.elapsed().as_secs_f64());
        scratch.refl_verts = refl_verts;
        scratch.refl_tris = refl_tris;
        scratch.direct_verts = direct_verts;
        scratch.direct_tris = direct_tris;
        out.timings.insert(
            "reflection_update".into(),
            out.timings["project"] + out.timings["raster"],
        );
        self.scratch = scratch;
        self.world = (world, normals);
    }

    /// Solves the reflection points of the vertices `due` (ascending, unique) seen from `eye`
    /// into the per-vertex arrays; returns the counts of (not visible, degenerate, f64
    /// fallbacks, unreliable).
    fn project_vertices(
        &mut self,
        eye: DVec3,
        world: &[DVec3],
        due: &[u32],
        focal_px: f64,
    ) -> [u64; 4] {
        let scene = self.scene;
        // `due` is ascending and unique: each block of it owns a disjoint window of the
        // per-vertex arrays, so the answers are written in place, in parallel.
        const BLOCK: usize = 256;
        let mut jobs = Vec::with_capacity(due.len().div_ceil(BLOCK));
        let (mut sols, mut errs, mut past) = (
            &mut self.solutions[..],
            &mut self.vertex_error_px[..],
            &mut self.beyond[..],
        );
        let mut base = 0usize;
        for chunk in due.chunks(BLOCK) {
            let end = *chunk.last().expect("chunks are non-empty") as usize + 1;
            let (s_here, s_rest) = std::mem::take(&mut sols).split_at_mut(end - base);
            let (e_here, e_rest) = std::mem::take(&mut errs).split_at_mut(end - base);
            let (p_here, p_rest) = std::mem::take(&mut past).split_at_mut(end - base);
            jobs.push((chunk, base, s_here, e_here, p_here));
            (sols, errs, past, base) = (s_rest, e_rest, p_rest, end);
        }
        let (params, mirror, rim) = (self.params, &scene.mirror, &self.rim);
        map_spinning(
            jobs,
            || (Vec::with_capacity(BLOCK), Vec::with_capacity(BLOCK)),
            |(targets, answers): &mut (Vec<Target>, Vec<Reflection>),
             (chunk, base, sols, errs, past)| {
                let mut c = [0u64; 4];
                let mut keep = |v: u32, s: Solved| {
                    c[0] += (s.status == Status::NotVisible) as u64;
                    c[1] += (s.status == Status::Degenerate) as u64;
                    c[2] += s.fell_back as u64;
                    c[3] += (s.error_px as f64 > UNRELIABLE_IMAGE_ERROR_PX) as u64;
                    sols[v as usize - base] = s.points;
                    errs[v as usize - base] = s.error_px;
                };
                if params.precision == Precision::F64 {
                    // Through the batched solvers, answers overwritten in place in
                    // buffers kept per thread taking part.
                    targets.clear();
                    targets.extend(chunk.iter().map(|&v| Target::Point(world[v as usize])));
                    answers.resize(
                        chunk.len(),
                        Reflection::NotVisible(NotVisibleReason::NoConvergence),
                    );
                    mirror.reflection_points_batch_into(
                        params.solver,
                        Precision::F64,
                        eye,
                        targets,
                        &mut answers[..chunk.len()],
                    );
                    for (&v, r) in chunk.iter().zip(answers.iter()) {
                        keep(v, solved_from(r, false, focal_px));
                    }
                } else {
                    for &v in chunk {
                        keep(
                            v,
                            solve_vertex(scene, params, eye, world[v as usize], focal_px),
                        );
                    }
                }
                // Past the rim: only where the mirror has no point.
                for &v in chunk {
                    let k = v as usize - base;
                    past[k] = if sols[k].is_empty() && rim.extends() {
                        rim.beyond(eye, world[v as usize])
                    } else {
                        Solutions::new()
                    };
                }
                c
            },
        )
        .into_iter()
        .fold([0; 4], |a, b| std::array::from_fn(|k| a[k] + b[k]))
    }

    /// The virtual meshes (and particles) as seen directly by the camera, into `verts` and `tris`
    /// (buffers kept across frames).
    fn direct_geometry(
        &self,
        cam: &Camera,
        (world, normals, particles): (&[DVec3], &[DVec3], &[[crate::tessellate::Sample; 4]]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) {
        let projector = cam.projector();
        let project = |p: DVec3| projector.project(p).map(|(x, y, z)| (DVec2::new(x, y), z));
        tris.clear();
        // Projected in parallel, in place (the vector is kept across frames).
        verts.resize(world.len(), RasterVertex::default());
        map_into_indexed(world, verts, 2048, |k, p| {
            let (screen, z) = project(*p).unwrap_or((DVec2::NAN, f64::NAN));
            RasterVertex {
                screen,
                view_depth: z,
                depth: z,
                source: *p,
                mirror_point: NONE,
                normal: normals[k],
                uv: self.mesh.uvs[k],
                object: self.mesh.object[k],
                material: self.mesh.material[k],
                error_px: 0.0,
            }
        });
        // Affine pieces are drawn by their corners where those are in front of the camera and
        // within a guard band of one image size around the image: there the rasteriser's fixed
        // point and the f32 shading planes hold such a triangle exactly; elsewhere by smaller
        // lattice rectangles, down to the lattice's cells.
        let (w, h) = (cam.width as f64, cam.height as f64);
        let corner_ok = |k: u32| {
            let v = &verts[k as usize];
            v.view_depth > 0.0
                && (-w..=2.0 * w).contains(&v.screen.x)
                && (-h..=2.0 * h).contains(&v.screen.y)
        };
        let in_front = |t: &[u32; 3]| t.iter().all(|&k| verts[k as usize].view_depth > 0.0);
        self.mesh.direct_triangles(corner_ok, |t| {
            if in_front(&t) {
                tris.push(RasterTri { v: t, rank: 0 });
            }
        });
        let pid = self.scene.objects.len() as u32;
        for q in particles {
            let base = verts.len() as u32;
            for c in q {
                let (screen, z) = project(c.position).unwrap_or((DVec2::NAN, f64::NAN));
                verts.push(RasterVertex {
                    screen,
                    view_depth: z,
                    depth: z,
                    source: c.position,
                    mirror_point: NONE,
                    normal: c.normal,
                    uv: c.uv,
                    object: pid,
                    material: 0,
                    error_px: 0.0,
                });
            }
            for idx in [[0, 1, 2], [0, 2, 3]] {
                let v = idx.map(|i| base + i);
                if v.iter().all(|&k| verts[k as usize].view_depth > 0.0) {
                    tris.push(RasterTri { v, rank: 0 });
                }
            }
        }
    }

    /// The reflected triangles into `verts` and `tris` (cleared first; their allocations are
    /// kept from frame to frame): one per consistent branch of each virtual triangle, the
    /// triangles at the mirror's boundary drawn through points past the rim or cut at the
    /// contour ([`rim`]). Returns the triangles dropped because a vertex has no reflection
    /// point (and the triangle could not be cut), because its vertices' branches do not match,
    /// and the triangles cut at the contour.
    fn reflected_geometry(
        &self,
        cam: &Camera,
        world: &[DVec3],
        normals: &[DVec3],
        (particles, particle_solutions): (&[[crate::tessellate::Sample; 4]], &[[Solved; 4]]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) -> [u64; 4] {
        verts.clear();
        tris.clear();
        let projector = cam.projector();
        let eye = cam.eye;
        let nv = world.len();
        let pid = self.scene.objects.len() as u32;
        // A virtual vertex (mesh vertices, then each particle's four corners): position,
        // normal, uv, object, material.
        let own = |v: usize| -> (DVec3, DVec3, [f64; 2], u32, u32) {
            if v < nv {
                let m = &self.mesh;
                (world[v], normals[v], m.uvs[v], m.object[v], m.material[v])
            } else {
                let c = &particles[(v - nv) / 4][(v - nv) % 4];
                (c.position, c.normal, c.uv, pid, 0)
            }
        };
        let raster_vertex = |v: usize, p: DVec3, r: DVec3, error_px: f32| {
            let (_, normal, uv, object, material) = own(v);
            reflected_vertex(
                &projector,
                eye,
                p,
                r,
                (normal, uv, object, material),
                error_px,
            )
        };
        // Index of the first raster vertex of each virtual vertex's solutions: the mirror's,
        // else those past its rim.
        let mut first = Vec::with_capacity(nv + 4 * particles.len() + 1);
        for (k, p) in world.iter().enumerate() {
            first.push(verts.len() as u32);
            let sols = match self.solutions[k].is_empty() {
                true => &self.beyond[k],
                false => &self.solutions[k],
            };
            for r in sols {
                verts.push(raster_vertex(k, *p, *r, self.vertex_error_px[k]));
            }
        }
        for (q, (quad, sols)) in particles.iter().zip(particle_solutions).enumerate() {
            for (c, (corner, s)) in quad.iter().zip(sols).enumerate() {
                first.push(verts.len() as u32);
                for r in &s.points {
                    verts.push(raster_vertex(
                        nv + 4 * q + c,
                        corner.position,
                        *r,
                        s.error_px,
                    ));
                }
            }
        }
        first.push(verts.len() as u32);
        let image = |r: DVec3| projector.project(r).map(|(x, y, _)| DVec2::new(x, y));
        let rim = &self.rim;

        // Notches: mesh edges whose two ends show but whose middle lies in the contour's
        // shadow (drawn straight, the edge would cut the reflection short of the contour). Each
        // gets a virtual vertex without a point inside its shadowed part, and both triangles
        // on the edge are split there and cut like any triangle with a hidden corner. Only
        // edges whose ends both reflect near grazing are tested ([`rim::Rim::notch`]).
        let n_own = first.len() - 1;
        let mut notches: Vec<(usize, usize, f64)> = Vec::new();
        let mut tri_notch: std::collections::HashMap<usize, (usize, usize)> = Default::default();
        if rim.finds_notches(eye) {
            let single = |v: usize| first[v + 1] - first[v] == 1;
            let point = |v: usize| verts[first[v] as usize].mirror_point;
            let grazing: Vec<bool> = (0..nv)
                .map(|v| single(v) && rim.grazes(eye, point(v)))
                .collect();
            let mut by_edge: std::collections::HashMap<(usize, usize), Option<usize>> =
                Default::default();
            for (k, t) in self.mesh.triangles.iter().enumerate() {
                let t = t.map(|v| v as usize);
                if !t.iter().all(|&v| single(v)) {
                    continue;
                }
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    if !(grazing[a] && grazing[b]) {
                        continue;
                    }
                    let key = (a.min(b), a.max(b));
                    let m = *by_edge.entry(key).or_insert_with(|| {
                        let (p0, p1) = (own(key.0).0, own(key.1).0);
                        rim.notch(eye, p0, p1).map(|s| {
                            notches.push((key.0, key.1, s));
                            n_own + notches.len() - 1
                        })
                    });
                    if let Some(m) = m {
                        tri_notch.entry(k).or_insert((e, m));
                    }
                }
            }
        }
        // The notches' vertices have no point.
        first.extend(notches.iter().map(|_| verts.len() as u32));
        let attributes = |v: usize| -> (DVec3, DVec3, [f64; 2], u32, u32) {
            if v < n_own {
                return own(v);
            }
            let (a, b, s) = notches[v - n_own];
            let ((pa, na, uva, object, material), (pb, nb, uvb, ..)) = (own(a), own(b));
            let uv = [0, 1].map(|c| uva[c] + s * (uvb[c] - uva[c]));
            (
                pa.lerp(pb, s),
                na.lerp(nb, s).normalize_or(na),
                uv,
                object,
                material,
            )
        };
        // A point between virtual vertices `vs` at weights `w` (barycentrics in a triangle,
        // 1 − s and s on an edge) seen at reflection point `r`: its attributes interpolated
        // from theirs (object and material the first's).
        let vertex_in = |vs: &[usize], w: &[f64], r: DVec3, error_px: f32| {
            let (mut p, mut n, mut uv) = (DVec3::ZERO, DVec3::ZERO, [0.0; 2]);
            for (&v, &wk) in vs.iter().zip(w) {
                let (pk, nk, uvk, ..) = attributes(v);
                (p, n) = (p + pk * wk, n + nk * wk);
                uv = [uv[0] + uvk[0] * wk, uv[1] + uvk[1] * wk];
            }
            let (_, n0, _, object, material) = attributes(vs[0]);
            let n = n.normalize_or(n0);
            reflected_vertex(&projector, eye, p, r, (n, uv, object, material), error_px)
        };
        let range = |v: usize| first[v]..first[v + 1];
        let (mut dropped_invisible, mut dropped_branch) = (0u64, 0u64);
        // Triangles with some vertices without a point, the others with one each: cut below.
        let mut to_cut: Vec<[usize; 3]> = Vec::new();
        let mut emit = |t: [usize; 3], object: u32, tris: &mut Vec<RasterTri>| {
            let [ra, rb, rc] = t.map(range);
            if ra.is_empty() || rb.is_empty() || rc.is_empty() {
                if [&ra, &rb, &rc].iter().all(|r| r.len() <= 1) {
                    to_cut.push(t);
                } else {
                    dropped_invisible += 1;
                }
                return;
            }
            let rank = self.painter_rank[object as usize];
            if ra.len() == 1 && rb.len() == 1 && rc.len() == 1 {
                tris.push(RasterTri {
                    v: [ra.start, rb.start, rc.start],
                    rank,
                });
                return;
            }
            // Several branches: mutual nearest neighbours on the mirror.
            let nearest = |from: u32, to: &std::ops::Range<u32>| {
                to.clone()
                    .min_by(|&x, &y| {
                        let d = |k: u32| {
                            (verts[k as usize].mirror_point - verts[from as usize].mirror_point)
                                .length_squared()
                        };
                        d(x).total_cmp(&d(y))
                    })
                    .expect("non-empty")
            };
            for sa in ra.clone() {
                let (sb, sc) = (nearest(sa, &rb), nearest(sa, &rc));
                if nearest(sb, &ra) == sa && nearest(sc, &ra) == sa && nearest(sb, &rc) == sc {
                    tris.push(RasterTri {
                        v: [sa, sb, sc],
                        rank,
                    });
                } else {
                    dropped_branch += 1;
                }
            }
        };
        // Triangles with an outline edge and one point at each vertex: split below.
        let mut to_split: Vec<usize> = Vec::new();
        for (k, t) in self.mesh.triangles.iter().enumerate() {
            let t = t.map(|v| v as usize);
            if let Some(&(e, m)) = tri_notch.get(&k) {
                // Split at the notch: (t_e, m, t_opposite) and (m, t_e+1, t_opposite).
                let (i, j, o) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                // Each half has a hidden corner: `emit` hands it to the cuts below.
                emit([i, m, o], self.mesh.object[i], tris);
                emit([m, j, o], self.mesh.object[i], tris);
                continue;
            }
            if self.outline[k] != 0 && t.iter().all(|&v| range(v).len() == 1) {
                to_split.push(k);
                continue;
            }
            emit(t, self.mesh.object[t[0]], tris);
        }
        for q in 0..particles.len() {
            let b = nv + 4 * q;
            emit([b, b + 1, b + 2], pid, tris);
            emit([b, b + 2, b + 3], pid, tris);
        }

        // The contour: every edge from a vertex with a point to one without, cut once (in
        // parallel) and shared by the triangles on both its sides.
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for t in &to_cut {
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let (a, b) = (t[i], t[j]);
                match (range(a).is_empty(), range(b).is_empty()) {
                    (false, true) => edges.push((a, b)),
                    (true, false) => edges.push((b, a)),
                    _ => {}
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let cuts: Vec<rim::Cut> = map_spinning(
            edges.clone(),
            || (),
            |_, (a, b)| {
                let ra = verts[range(a).start as usize].mirror_point;
                rim.cut(eye, (attributes(a).0, ra), attributes(b).0, image)
            },
        );
        let cut_vertex: Vec<u32> = edges
            .iter()
            .zip(&cuts)
            .map(|(&(a, b), cut)| {
                let error_px = verts[range(a).start as usize].error_px;
                verts.push(vertex_in(
                    &[a, b],
                    &[1.0 - cut.t, cut.t],
                    cut.point,
                    error_px,
                ));
                verts.len() as u32 - 1
            })
            .collect();
        let cut_of = |a: usize, b: usize| {
            let k = edges
                .binary_search(&(a, b))
                .expect("every cut edge was solved");
            (cuts[k], cut_vertex[k])
        };
        // Each cut triangle's visible part as a polygon: its visible corners, then the cut on
        // the edge leaving the last of them, the boundary points between the two cuts, and the
        // cut on the edge entering the first (fanned from the first corner). The boundary
        // points (found in parallel) are solved where a chord between two cuts strays from the
        // boundary's image by more than rim::CHORD_PX.
        let polygons: Vec<Option<Polygon>> = map_spinning(
            to_cut.clone(),
            || (),
            |_, t| {
                let corner = |i: usize| {
                    let v = t[i];
                    let r = range(v);
                    (!r.is_empty()).then(|| (r.start, verts[r.start as usize].mirror_point))
                };
                let first = (0..3).find(|&i| corner(i).is_some())?;
                let mut poly = Polygon::default();
                let mut cut_ends = ArrayVec::<(DVec3, DVec3), 2>::new();
                for k in 0..3 {
                    let (i, j) = ((first + k) % 3, (first + k + 1) % 3);
                    let (ci, cj) = (corner(i), corner(j));
                    if let Some((rv, _)) = ci {
                        poly.corners.push(rv);
                    }
                    let (vis, inv, s_from_i) = match (ci, cj) {
                        (Some(_), None) => (i, j, true),
                        (None, Some(_)) => (j, i, false),
                        _ => continue,
                    };
                    let (cut, rv) = cut_of(t[vis], t[inv]);
                    let s = if s_from_i { cut.t } else { 1.0 - cut.t };
                    let mut bary = [0.0; 3];
                    (bary[i], bary[j]) = (1.0 - s, s);
                    poly.corners.push(rv);
                    cut_ends.push((DVec3::from(bary), cut.point));
                }
                if cut_ends.len() == 2 {
                    let p = |b: DVec3| {
                        let q: [DVec3; 3] = t.map(|v| attributes(v).0);
                        q[0] * b.x + q[1] * b.y + q[2] * b.z
                    };
                    let mut anchor = DVec3::ZERO;
                    anchor[first] = 1.0;
                    let ra = corner(first).expect("the first corner is visible").1;
                    rim.boundary_between(
                        eye,
                        (anchor, ra),
                        (cut_ends[0], cut_ends[1]),
                        &p,
                        &image,
                        &mut poly.boundary,
                    );
                }
                Some(poly)
            },
        );
        // The outline: each outline edge split where its image bends away from the chord, the
        // triangle then fanned from its solved centroid (or its first corner where the centroid
        // has no point).
        let split: Vec<(Option<DVec3>, [EdgeSplits; 3])> = map_spinning(
            to_split.clone(),
            || (),
            |_, k| {
                let t = self.mesh.triangles[k].map(|v| v as usize);
                let corner = |i: usize| {
                    let r = verts[range(t[i]).start as usize].mirror_point;
                    (attributes(t[i]).0, r)
                };
                let mut edges: [EdgeSplits; 3] = Default::default();
                for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                    if self.outline[k] & (1 << e) != 0 {
                        let ((pa, ra), (pb, rb)) = (corner(i), corner(j));
                        rim.split_edge(eye, (0.0, pa, ra), (1.0, pb, rb), &image, &mut edges[e], 0);
                    }
                }
                if edges.iter().all(|e| e.is_empty()) {
                    return (None, edges);
                }
                let centroid = (corner(0).0 + corner(1).0 + corner(2).0) / 3.0;
                let near = (corner(0).1 + corner(1).1 + corner(2).1) / 3.0;
                (rim.point_near(eye, centroid, near), edges)
            },
        );
        let mut outline_points = 0u64;
        for (&k, (centroid, edges)) in to_split.iter().zip(split) {
            let t = self.mesh.triangles[k].map(|v| v as usize);
            let rank = self.painter_rank[self.mesh.object[t[0]] as usize];
            let corners = t.map(|v| range(v).start);
            if edges.iter().all(|e| e.is_empty()) {
                tris.push(RasterTri { v: corners, rank });
                continue;
            }
            let error_px = verts[corners[0] as usize].error_px;
            let at = |b: [f64; 3], r: DVec3| vertex_in(&t, &b, r, error_px);
            let mut ring: Vec<u32> = Vec::new();
            for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                ring.push(corners[i]);
                for &(s, r) in &edges[e] {
                    let mut b = [0.0; 3];
                    (b[i], b[j]) = (1.0 - s, s);
                    verts.push(at(b, r));
                    ring.push(verts.len() as u32 - 1);
                    outline_points += 1;
                }
            }
            let hub = match centroid {
                Some(r) => {
                    verts.push(at([1.0 / 3.0; 3], r));
                    verts.len() as u32 - 1
                }
                None => ring[0],
            };
            for w in 0..ring.len() {
                let (a, b) = (ring[w], ring[(w + 1) % ring.len()]);
                if a != hub && b != hub {
                    tris.push(RasterTri {
                        v: [hub, a, b],
                        rank,
                    });
                }
            }
        }
        let mut cut_triangles = 0u64;
        // On a convex face seen from outside every cut lies on the occluding contour.
        let skirts = rim.finds_notches(eye);
        for (t, poly) in to_cut.iter().zip(polygons) {
            let Some(mut poly) = poly.filter(|p| p.corners.len() >= 3) else {
                dropped_invisible += 1;
                continue;
            };
            cut_triangles += 1;
            let rank = self.painter_rank[attributes(t[0]).3 as usize];
            // The boundary points' vertices, interpolated from the corners by barycentrics.
            let last = poly.corners.pop().expect("three or more corners");
            let error_px = verts[poly.corners[0] as usize].error_px;
            for (b, r) in &poly.boundary {
                verts.push(vertex_in(t, &[b.x, b.y, b.z], *r, error_px));
                poly.corners.push(verts.len() as u32 - 1);
            }
            poly.corners.push(last);
            for k in 1..poly.corners.len() - 1 {
                tris.push(RasterTri {
                    v: [poly.corners[0], poly.corners[k], poly.corners[k + 1]],
                    rank,
                });
            }
            // The skirt past the contour: the chain from the first cut to the last is copied
            // CONTOUR_SKIRT_PX further from the fan's corner on the screen, with the same
            // attributes, and the band between is drawn. The contour's image is the mirror
            // mask's edge, so the mask cuts the skirt there exactly: the pixels between the
            // chords and the contour show the boundary's own points instead of nothing.
            if skirts {
                let chain_start = poly.corners.len() - 2 - poly.boundary.len();
                let from = verts[poly.corners[0] as usize].screen;
                let chain = poly.corners[chain_start..].to_vec();
                let base = verts.len() as u32;
                for &c in &chain {
                    let mut v = verts[c as usize];
                    let d = v.screen - from;
                    if d.length() > 0.0 {
                        v.screen += d.normalize() * CONTOUR_SKIRT_PX;
                    }
                    verts.push(v);
                }
                for k in 0..chain.len() - 1 {
                    let (o0, o1) = (base + k as u32, base + k as u32 + 1);
                    tris.push(RasterTri {
                        v: [chain[k], chain[k + 1], o1],
                        rank,
                    });
                    tris.push(RasterTri {
                        v: [chain[k], o1, o0],
                        rank,
                    });
                }
            }
        }
        tris.retain(|t| t.v.iter().all(|&k| verts[k as usize].view_depth > 0.0));
        if self.params.occlusion == Occlusion::Painter {
            tris.sort_by_key(|t| t.rank);
        }
        [
            dropped_invisible,
            dropped_branch,
            cut_triangles,
            outline_points,
        ]
    }
}

/// The points splitting an outline edge: edge parameter from its first corner and reflection
/// point, in order ([`rim::Rim::split_edge`]).
type EdgeSplits = Vec<(f64, DVec3)>;

/// The visible part of a triangle cut at the contour.
#[derive(Default)]
struct Polygon {
    /// Raster vertices in order: the visible corners and the two cuts.
    corners: Vec<u32>,
    /// The points solved on the boundary between the two cuts, in order: barycentrics in the
    /// virtual triangle and reflection point.
    boundary: Vec<(DVec3, DVec3)>,
}

/// The width of the skirt drawn past the contour's image from a cut triangle (px).
const CONTOUR_SKIRT_PX: f64 = 1.5;

/// A reflected vertex: scene point `p` seen at its reflection point `r` from `eye`.
fn reflected_vertex(
    projector: &crate::scene::camera::Projector,
    eye: DVec3,
    p: DVec3,
    r: DVec3,
    (normal, uv, object, material): (DVec3, [f64; 2], u32, u32),
    error_px: f32,
) -> RasterVertex {
    let (screen, z) = projector
        .project(r)
        .map_or((DVec2::NAN, f64::NAN), |(x, y, z)| (DVec2::new(x, y), z));
    // Perspective-correct weights use the depth of the virtual point, along the ray unfolded
    // through the mirror: view depth of R × (|c − R| + |R − P|)/|c − R|. Exact for a plane
    // mirror, where the reflected triangle is the image of the mirrored (virtual) triangle.
    let (lc, lp) = ((r - eye).length(), (p - r).length());
    RasterVertex {
        screen,
        view_depth: z * (lc + lp) / lc,
        depth: lp,
        source: p,
        mirror_point: r,
        normal,
        uv,
        object,
        material,
        error_px,
    }
}

/// `prepare(t)` of every triangle in `tris` whose visibility set-up covers a pixel centre, into
/// `into` (the default elsewhere: never looked up), in parallel and in place (the vector is kept
/// across frames).
fn prepare_drawn<T: Default + Clone + Send>(
    tris: &[RasterTri],
    setups: &[Option<Prepared>],
    into: &mut Vec<T>,
    prepare: impl Fn(&RasterTri) -> T + Sync,
) {
    into.resize(tris.len(), T::default());
    map_into_indexed(tris, into, 1024, |k, t| match setups[k] {
        Some(_) => prepare(t),
        None => T::default(),
    });
}

/// A triangle set up for a visibility pass: its rasteriser setup and the weights of its
/// perspective-correct depth, `d = Σ eₖ (dₖ/zₖ) / Σ eₖ (1/zₖ)` from the edge functions eₖ ∝ λₖ
/// (one division per pixel).
#[derive(Clone, Copy, Debug)]
struct Prepared {
    setup: Setup,
    inv_z: [f64; 3],
    d_over_z: [f64; 3],
}

/// A visibility pass's triangle setups (`None` where a triangle covers no pixel centre) and the
/// triangles of each band of rows (kept across frames).
#[derive(Default)]
struct Prepass {
    setups: Vec<Option<Prepared>>,
    bins: Vec<Vec<u32>>,
}

/// Rasterises triangles into the visibility buffer `buf` of the window `(rows, cols)` (row-major,
/// `cols.len()` per row). Every triangle is set up once (in parallel), binned by the bands of rows
/// it covers (both into `prepass`, kept across frames), and the bands are drawn in parallel.
/// With `mask`, only pixels whose mirror state is [`MIRROR_FRONT`] are drawn.
/// `painter`: later triangles overwrite (they must come sorted); otherwise the smallest
/// interpolated depth wins.
#[allow(clippy::too_many_arguments)]
fn visibility(
    width: u32,
    verts: &[RasterVertex],
    tris: &[RasterTri],
    mask: Option<&[u8]>,
    painter: bool,
    (rows, cols): (std::ops::Range<u32>, std::ops::Range<u32>),
    prepass: &mut Prepass,
    buf: &mut Visible,
) {
    let w = width;
    let (c0, cw) = (cols.start, cols.end.saturating_sub(cols.start));
    let (r0, r1) = (rows.start, rows.end.max(rows.start));
    let h = r1 - r0;
    let band = 16u32;
    let bands = h.div_ceil(band).max(1);
    if cw == 0 {
        buf.depth.clear();
        buf.tri.clear();
        // Nothing to draw into: no triangle covers a pixel.
        prepass.setups.clear();
        prepass.setups.resize(tris.len(), None);
        return;
    }
    let prepare = |t: &RasterTri| {
        let v = t.v.map(|k| &verts[k as usize]);
        let setup = Setup::new(
            [v[0].screen, v[1].screen, v[2].screen],
            cols.clone(),
            r0..r1,
        )?;
        let inv_z = v.map(|x| 1.0 / x.view_depth);
        Some(Prepared {
            setup,
            inv_z,
            d_over_z: [
                v[0].depth * inv_z[0],
                v[1].depth * inv_z[1],
                v[2].depth * inv_z[2],
            ],
        })
    };
    // Set up in parallel, in place (the vector is kept across frames).
    prepass.setups.resize(tris.len(), None);
    map_into(tris, &mut prepass.setups, 1024, prepare);
    // Bin triangles by the bands their rows overlap (keeps their order within a band; the bins
    // are kept across frames).
    let (prepared, bins) = (&mut prepass.setups, &mut prepass.bins);
    bins.resize_with(bands as usize, Vec::new);
    for b in bins.iter_mut() {
        b.clear();
    }
    for (ti, p) in prepared.iter().enumerate() {
        if let Some(p) = p {
            let (j0, j1) = p.setup.rows();
            for b in (j0 - r0) / band..=((j1 - r0) / band).min(bands - 1) {
                bins[b as usize].push(ti as u32);
            }
        }
    }
    // Cleared band by band below, in parallel and just before the band is drawn (clearing the
    // whole buffer up front measured 0.6 ms for a 550 × 550 window: memory bandwidth).
    let n = (cw * h) as usize;
    buf.depth.resize(n, f32::INFINITY);
    buf.tri.resize(n, NO_TRIANGLE);
    let (prepared, bins) = (&*prepared, &*bins);
    let bands: Vec<_> = buf
        .depth
        .chunks_mut((cw * band) as usize)
        .zip(buf.tri.chunks_mut((cw * band) as usize))
        .zip(bins.iter())
        .enumerate()
        .collect();
    map_spinning(
        bands,
        || (),
        |_, (b, ((depths, drawn), bin))| {
            depths.fill(f32::INFINITY);
            drawn.fill(NO_TRIANGLE);
            let y0 = r0 + b as u32 * band;
            let y1 = (y0 + band).min(r1);
            for &ti in bin {
                let Some(p) = &prepared[ti as usize] else {
                    continue;
                };
                let (iz, dz) = (p.inv_z, p.d_over_z);
                let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                p.setup.walk_runs(y0..y1, |j, i, n, e, de| {
                    let base = ((j - y0) * cw + (i - c0)) as usize;
                    let row = (j * w + i) as usize;
                    let n = n as usize;
                    depth_test_run(
                        (&mut depths[base..base + n], &mut drawn[base..base + n]),
                        mask.map(|mk| &mk[row..row + n]),
                        (painter, ti),
                        // The depth's numerator and denominator are affine in the edge
                        // functions, so along the run.
                        (dot(e, dz), dot(e, iz)),
                        (dot(de, dz), dot(de, iz)),
                    );
                });
            }
        },
    );
}

/// The depth test of one run of a triangle: the perspective-correct depth `num / den` of the
/// run's `k`-th pixel, `num = num₀ + k ∂num` and `den = den₀ + k ∂den` (the run's start and step
/// in f64), wins where it is below `depths` (always with `painter`) and where `front` (the mirror
/// mask, when given) is [`MIRROR_FRONT`]; the winners take depth and triangle `ti`. Eight pixels
/// at a time: each group's start taken in f64 from the run's, its lanes stepped in f32 (a
/// relative error of a few 1e-7 in the depth, as storing it in f32 makes), the rest one by one
/// with the same arithmetic; runs shorter than eight stepped in f64.
fn depth_test_run(
    (depths, drawn): (&mut [f32], &mut [u32]),
    front: Option<&[u8]>,
    (painter, ti): (bool, u32),
    (num, den): (f64, f64),
    (dnum, dden): (f64, f64),
) {
    use wide::{f32x8, CmpGt, CmpLt};
    let n = depths.len();
    let is_front = |m: usize| front.is_none_or(|f| f[m] == MIRROR_FRONT);
    if n < 8 {
        // A short run (most reflected triangles cover a few pixels): stepped in f64.
        let (mut num, mut den) = (num, den);
        for m in 0..n {
            if is_front(m) {
                let depth = (num / den) as f32;
                if painter || depth < depths[m] {
                    depths[m] = depth;
                    drawn[m] = ti;
                }
            }
            num += dnum;
            den += dden;
        }
        return;
    }
    let (dn, dd) = (dnum as f32, dden as f32);
    let start = |m: usize| {
        (
            (num + m as f64 * dnum) as f32,
            (den + m as f64 * dden) as f32,
        )
    };
    let lane = f32x8::from([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let mut m = 0;
    while m + 8 <= n {
        let (n0, d0) = start(m);
        let depth = (f32x8::splat(n0) + lane * f32x8::splat(dn))
            / (f32x8::splat(d0) + lane * f32x8::splat(dd));
        let old = f32x8::from(<[f32; 8]>::try_from(&depths[m..m + 8]).unwrap());
        let mut win = if painter {
            f32x8::ONE.cmp_gt(f32x8::ZERO)
        } else {
            depth.cmp_lt(old)
        };
        if front.is_some() {
            let f = f32x8::from(std::array::from_fn(|k| is_front(m + k) as u8 as f32));
            win &= f.cmp_gt(f32x8::ZERO);
        }
        let bits = win.move_mask();
        if bits != 0 {
            depths[m..m + 8].copy_from_slice(&win.blend(depth, old).to_array());
            if bits == 0xFF {
                drawn[m..m + 8].fill(ti);
            } else {
                for k in (0..8).filter(|k| bits >> k & 1 == 1) {
                    drawn[m + k] = ti;
                }
            }
        }
        m += 8;
    }
    if m < n {
        let (n0, d0) = start(m);
        for k in 0..n - m {
            if is_front(m + k) {
                let depth = (n0 + k as f32 * dn) / (d0 + k as f32 * dd);
                if painter || depth < depths[m + k] {
                    depths[m + k] = depth;
                    drawn[m + k] = ti;
                }
            }
        }
    }
}

/// Perspective-correct barycentrics of the pixel centre `(px, py)` in a drawn triangle.
fn bary_at(verts: &[RasterVertex], t: &RasterTri, px: f64, py: f64) -> [f64; 3] {
    let v = t.v.map(|k| &verts[k as usize]);
    let p = DVec2::new(px, py);
    let e = |a: DVec2, b: DVec2| (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    let (a, b, c) = (v[0].screen, v[1].screen, v[2].screen);
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let l = [e(b, c) / area, e(c, a) / area, e(a, b) / area];
    perspective_correct(l, [v[0].view_depth, v[1].view_depth, v[2].view_depth])
}

/// The surface point a visibility entry shows (its shadow-ray lift only with `shadows`, zero
/// otherwise).
fn interpolate(verts: &[RasterVertex], t: &RasterTri, b: [f64; 3], shadows: bool) -> SurfacePoint {
    let v = t.v.map(|k| &verts[k as usize]);
    let position = v[0].source * b[0] + v[1].source * b[1] + v[2].source * b[2];
    let normal = (v[0].normal * b[0] + v[1].normal * b[1] + v[2].normal * b[2]).normalize_or_zero();
    let uv = [
        v[0].uv[0] * b[0] + v[1].uv[0] * b[1] + v[2].uv[0] * b[2],
        v[0].uv[1] * b[0] + v[1].uv[1] * b[1] + v[2].uv[1] * b[2],
    ];
    // The material of the vertex with the largest weight (constant over a piece in practice).
    let main = if b[0] >= b[1] && b[0] >= b[2] {
        0
    } else if b[1] >= b[2] {
        1
    } else {
        2
    };
    SurfacePoint {
        position,
        normal,
        uv,
        object: v[0].object,
        material: v[main].material,
        shadow_lift: if shadows {
            crate::shade::terminator_lift(position, b, v.map(|x| x.source), v.map(|x| x.normal))
        } else {
            [DVec3::ZERO; 2]
        },
    }
}

/// The interpolated mirror point of a reflection visibility entry.
fn interpolate_mirror(verts: &[RasterVertex], t: &RasterTri, b: [f64; 3]) -> DVec3 {
    let v = t.v.map(|k| verts[k as usize].mirror_point);
    v[0] * b[0] + v[1] * b[1] + v[2] * b[2]
}

/// Exact camera-ray intersections with the mirror.
struct MirrorProbe {
    mirror: WorldMirror,
    eye: DVec3,
    /// The eye in the mirror frame.
    eye_local: crate::real::V3<f64>,
    /// The smallest sphere about the extent's mid-axis point holding the mirror (world;
    /// [`enclosing_sphere`]).
    bounds: (DVec3, f64),
    /// Whether a reflected ray can meet the mirror again (not a convex face seen from
    /// outside).
    rebounds: bool,
}

impl MirrorProbe {
    fn new(scene: &Scene, cam: &Camera) -> Self {
        Self::of(&scene.mirror, cam.eye)
    }

    fn of(m: &crate::quadric::Mirror, eye: DVec3) -> Self {
        let mirror = WorldMirror::new(m);
        let eye_local = crate::real::V3::from_dvec3(mirror.mirror_from_world.transform_point3(eye));
        Self {
            eye_local,
            mirror,
            eye,
            bounds: enclosing_sphere(m),
            rebounds: !m.surface::<f64>().occlusion_impossible(),
        }
    }

    /// Whether the ray reflected at mirror point `point` (unit normal `normal` toward the
    /// reflective side) along `rd` meets the mirror again: a second bounce, which neither
    /// renderer simulates; the reference shows such a pixel black ([`crate::reference`]), and so
    /// does the forward renderer where no reflected triangle covers the pixel.
    fn bounces_again(&self, point: DVec3, normal: DVec3, rd: DVec3) -> bool {
        if !self.rebounds {
            return false;
        }
        // Past the point itself: the RGB pass finds it from an f32 depth (≈ 1e-7 relative).
        let eps = 1e-6 * (1.0 + point.abs().max_element());
        self.mirror
            .hit(point + normal * eps, rd, eps, f64::INFINITY)
            .is_some()
    }

    /// The camera rays of pixel row `py` in the mirror frame: `d(x) = a + x b` for the pixel
    /// centre abscissa `x`, the generator's unnormalised directions
    /// ([`crate::scene::camera::RayGenerator::unnormalised`], forward component 1, so that the
    /// ray `eye + s d` reaches view depth `s`) rotated into the mirror frame. Returns `(a, b)`.
    fn row_rays(
        &self,
        gen: &crate::scene::camera::RayGenerator,
        py: f64,
    ) -> (crate::real::V3<f64>, crate::real::V3<f64>) {
        let m = &self.mirror.mirror_from_world;
        let a = gen.unnormalised(0.0, py);
        let b = gen.unnormalised(1.0, py) - a;
        (
            crate::real::V3::from_dvec3(m.transform_vector3(a)),
            crate::real::V3::from_dvec3(m.transform_vector3(b)),
        )
    }

    /// The first mirror hit of the camera ray `eye + s d` (`d` in the mirror frame, any length)
    /// with `0 < s < s_max`: its parameter `s` and whether it is on the reflective face — what the
    /// mirror mask needs. The distance along the unit ray is `s |d|` (the pose is rigid).
    #[inline(always)]
    fn hit_param(&self, d: crate::real::V3<f64>, s_max: f64) -> Option<(f64, bool)> {
        self.mirror
            .surface
            .intersect_ray(self.eye_local, d, 0.0, s_max)
            .map(|h| (h.t, h.on_reflective_face))
    }

    /// [`MirrorProbe::hit_param`] of four rays at once (`d` and `s_max` per lane), in f64x4 with
    /// the scalar path's operations in its order (the same IEEE results, lane by lane); a lane
    /// the quadratic's regular case does not cover (a ray along an asymptotic direction, or a
    /// vanishing `q`) is answered by the scalar path. The same results need the lanes' fused
    /// multiply-adds to be fused as the scalar `mul_add`s are: call it only where FMA is built
    /// in (`cfg!(target_feature = "fma")`, x86-64-v3 in this project's build).
    #[inline(always)]
    fn hit_params_x4(
        &self,
        d: [crate::real::V3<f64>; 4],
        s_max: [f64; 4],
    ) -> [Option<(f64, bool)>; 4] {
        use wide::{f64x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};
        let sf = &self.mirror.surface;
        let o = self.eye_local;
        let lanes = |f: fn(&crate::real::V3<f64>) -> f64| f64x4::from(d.each_ref().map(f));
        let (dx, dy, dz) = (lanes(|v| v.x), lanes(|v| v.y), lanes(|v| v.z));
        let splat = f64x4::splat;
        let (a, b, h) = (splat(sf.a), splat(sf.b), splat(sf.half()));
        // Surface::ray_roots.
        let qa = dx * dx + dy * dy + a * dz * dz;
        let qb = splat(o.x) * dx + splat(o.y) * dy + a * splat(o.z) * dz + h * b * dz;
        let qc = splat(sf.value(o));
        let lin_tol = splat(f64::EPSILON * 8.0) * (dx * dx + dy * dy + dz * dz);
        let linear = qa.abs().cmp_le(lin_tol);
        // discriminant(): w = qa qc, e = fma(−qa, qc, w), f = fma(qb, qb, −w).
        let w = qa * qc;
        let e = (-qa).mul_add(qc, w);
        let f = qb.mul_add(qb, -w);
        let disc = f + e;
        let real = disc.cmp_ge(f64x4::ZERO);
        let root = disc.sqrt();
        let q = -(qb + root.copysign(qb));
        let q_zero = q.cmp_eq(f64x4::ZERO);
        let (t1, t2) = (q / qa, qc / q);
        let ordered = t1.cmp_le(t2);
        let (first, second) = (ordered.blend(t1, t2), ordered.blend(t2, t1));
        // Surface::intersect_ray on each root in turn.
        let (ox, oy, oz) = (splat(o.x), splat(o.y), splat(o.z));
        let s_max = f64x4::from(s_max);
        let test = |t: f64x4| {
            let (px, py, pz) = (ox + dx * t, oy + dy * t, oz + dz * t);
            let mut inside = t.cmp_gt(f64x4::ZERO)
                & t.cmp_lt(s_max)
                & pz.cmp_ge(splat(sf.z_min))
                & pz.cmp_le(splat(sf.z_max));
            if sf.aperture_squared.is_finite() {
                inside &= (px * px + py * py).cmp_le(splat(sf.aperture_squared));
            }
            let facing = splat(sf.sigma) * (px * dx + py * dy + (a * pz + h * b) * dz);
            (inside, facing.cmp_lt(f64x4::ZERO))
        };
        let ((in1, front1), (in2, front2)) = (test(first), test(second));
        let (m_linear, m_qzero, m_real) =
            (linear.move_mask(), q_zero.move_mask(), real.move_mask());
        let (m_in1, m_in2) = (in1.move_mask(), in2.move_mask());
        let (m_f1, m_f2) = (front1.move_mask(), front2.move_mask());
        let (t1s, t2s) = (first.to_array(), second.to_array());
        std::array::from_fn(|k| {
            let bit = |m: i32| m >> k & 1 == 1;
            if bit(m_linear) || (bit(m_real) && bit(m_qzero)) {
                self.hit_param(d[k], s_max.to_array()[k])
            } else if !bit(m_real) {
                None
            } else if bit(m_in1) {
                Some((t1s[k], bit(m_f1)))
            } else if bit(m_in2) {
                Some((t2s[k], bit(m_f2)))
            } else {
                None
            }
        })
    }

    /// The unit normal toward the reflective side at the mirror point `p` (world), from the
    /// quadric's gradient there (no intersection).
    #[inline]
    fn normal_at(&self, p: DVec3) -> DVec3 {
        let s = &self.mirror.surface;
        let local = crate::real::V3::from_dvec3(self.mirror.mirror_from_world.transform_point3(p));
        let n = s.normal(local).to_dvec3() * s.sigma;
        self.mirror
            .world_from_mirror
            .transform_vector3(n)
            .normalize()
    }

    /// The first mirror hit of the camera ray along unit `d` before `t_max`.
    fn hit(&self, d: DVec3, t_max: f64) -> Option<MirrorHit> {
        self.mirror.hit(self.eye, d, 0.0, t_max)
    }
}

/// A sphere holding the mirror, centred on its axis at the extent's mid-height z_c: radius² =
/// the largest `f(z) = ρ²(z) + (z − z_c)²` (ρ²(z) = C − Bz − Az²) over the heights where the
/// mirror has points — z in `[z₀, z₁]` with 0 ≤ ρ² ≤ a² (a the aperture) — found exactly among
/// its candidates: the ends of those intervals (z₀, z₁ and the roots of ρ² = 0 and ρ² = a²) and
/// the critical point z* = (B + 2z_c) / (2(1 − A)). For a sphere mirror it is the sphere itself
/// (`mirror_bounds`, the tessellation's, bounds the extent's cylinder instead: √2 × wider).
fn enclosing_sphere(m: &crate::quadric::Mirror) -> (DVec3, f64) {
    let (z0, z1) = (m.extent.z_min, m.extent.z_max);
    let zc = 0.5 * (z0 + z1);
    let q = &m.quadric;
    let aperture2 = m.extent.aperture_radius.map_or(f64::INFINITY, |a| a * a);
    let mut candidates: ArrayVec<f64, 7> = ArrayVec::new();
    candidates.extend([z0, z1]);
    if q.a != 1.0 {
        candidates.push((q.b + 2.0 * zc) / (2.0 * (1.0 - q.a)));
    }
    // Roots of C − Bz − Az² = level, i.e. Az² + Bz + (level − C) = 0.
    for level in [0.0, aperture2] {
        if level.is_finite() {
            candidates.extend(quadratic_roots(q.a, q.b, level - q.c));
        }
    }
    let scale = 1.0 + q.c.abs() + z0.abs().max(z1.abs());
    let tol = 1e-9 * scale * scale;
    let r2 = candidates
        .iter()
        .copied()
        .filter(|z| (z0..=z1).contains(z))
        .filter(|&z| {
            let rho2 = q.radius_squared_at(z);
            rho2 >= -tol && rho2 <= aperture2 + tol
        })
        .map(|z| q.radius_squared_at(z).max(0.0) + (z - zc) * (z - zc))
        .fold(f64::NAN, f64::max);
    if !r2.is_finite() {
        return crate::tessellate::mirror_bounds_of(m);
    }
    let centre = m
        .world_from_mirror
        .transform_point3(DVec3::new(0.0, 0.0, zc));
    // A hair wider than the exact bound, for rounding.
    (centre, r2.sqrt() * (1.0 + 1e-9) + 1e-9 * scale)
}

/// The pixels where the mirror can be seen: per row, the columns whose rays meet the mirror's
/// enclosing sphere ([`sphere_row_span`], widened by a pixel for rounding), and the window of
/// rows and columns holding them all.
struct MirrorRegion {
    /// Per image row, the half-open column range to probe (empty where none).
    spans: Vec<(u32, u32)>,
    rows: std::ops::Range<u32>,
    cols: std::ops::Range<u32>,
}

impl MirrorRegion {
    fn new(probe: &MirrorProbe, cam: &Camera) -> Self {
        let (w, h) = (cam.width, cam.height);
        let gen = cam.rays();
        let spans: Vec<(u32, u32)> = (0..h)
            .map(|j| {
                let py = j as f64 + 0.5;
                let Some((s0, s1)) = sphere_row_span(&gen, cam.eye, probe.bounds, py) else {
                    return (0, 0);
                };
                // Columns whose centres i + ½ lie in [s0, s1], widened by one.
                let first = ((s0 - 0.5).floor() - 1.0).clamp(0.0, w as f64) as u32;
                let end = ((s1 - 0.5).ceil() + 2.0).clamp(0.0, w as f64) as u32;
                (first, end.max(first))
            })
            .collect();
        let used = || spans.iter().enumerate().filter(|(_, s)| s.1 > s.0);
        let rows = match (used().next(), used().next_back()) {
            (Some((a, _)), Some((b, _))) => a as u32..b as u32 + 1,
            _ => 0..0,
        };
        let cols = used().map(|(_, s)| s.0).min().unwrap_or(0)
            ..used().map(|(_, s)| s.1).max().unwrap_or(0);
        Self { spans, rows, cols }
    }

    /// Index of pixel `(i, j)` (inside the window) in a window-sized buffer.
    #[inline]
    fn index(&self, i: usize, j: usize) -> usize {
        (j - self.rows.start as usize) * self.cols.len() + (i - self.cols.start as usize)
    }
}

/// Per-pixel mirror state (exact ray–quadric intersection across the region's spans, against
/// the direct view's depth) into `state` (image-sized), and the view depth of the hit of each
/// [`MIRROR_FRONT`] pixel into `hit_depth` (window-sized, written only there).
fn mirror_pixels(
    probe: &MirrorProbe,
    cam: &Camera,
    region: &MirrorRegion,
    direct: &Visible,
    state: &mut Vec<u8>,
    hit_depth: &mut Vec<f32>,
) {
    let w = cam.width as usize;
    let gen = cam.rays();
    state.clear();
    state.resize(w * cam.height as usize, MIRROR_NONE);
    hit_depth.resize(region.rows.len() * region.cols.len(), f32::NAN);
    let cw = region.cols.len().max(1);
    let rows = region.rows.start as usize..region.rows.end as usize;
    // Four rows an item.
    const ROWS: usize = 4;
    let items: Vec<_> = state[rows.start * w..rows.end * w]
        .chunks_mut(w * ROWS)
        .zip(hit_depth.chunks_mut(cw * ROWS))
        .enumerate()
        .collect();
    map_spinning(
        items,
        || (),
        |_, (k, (state_rows, depth_rows))| {
            let rows_here = state_rows.chunks_mut(w).zip(depth_rows.chunks_mut(cw));
            for (r, (row, depths)) in rows_here.enumerate() {
                let j = rows.start + k * ROWS + r;
                let (a, b) = probe.row_rays(&gen, j as f64 + 0.5);
                let (first, end) = (region.spans[j].0 as usize, region.spans[j].1 as usize);
                let ray = |i: usize| a + b * (i as f64 + 0.5);
                // The nearest object along the ray: its view depth is the ray parameter there.
                let s_obj = |i: usize| direct.depth[j * w + i] as f64;
                let mut keep = |i: usize, hit: Option<(f64, bool)>| {
                    row[i] = match hit {
                        None => MIRROR_NONE,
                        Some((s, true)) => {
                            depths[i - region.cols.start as usize] = s as f32;
                            MIRROR_FRONT
                        }
                        Some((_, false)) => MIRROR_BACK,
                    };
                };
                let mut i = first;
                // Four pixels at a time where the lanes' fused multiply-adds are the scalar
                // path's (the same answers, `the_mask_probe_agrees_with_the_ray_intersection`).
                if cfg!(target_feature = "fma") {
                    while i + 4 <= end {
                        let hits = probe.hit_params_x4(
                            std::array::from_fn(|k| ray(i + k)),
                            std::array::from_fn(|k| s_obj(i + k)),
                        );
                        for (k, hit) in hits.into_iter().enumerate() {
                            keep(i + k, hit);
                        }
                        i += 4;
                    }
                }
                for i in i..end {
                    keep(i, probe.hit_param(ray(i), s_obj(i)));
                }
            }
        },
    );
}

/// The pixel x-interval of row `py` whose rays from `eye` meet the sphere `(centre, radius)`;
/// `None` when none does. Rays `d(x) = a + x b` (unnormalised, [`RayGenerator::unnormalised`])
/// meet it where `(m·d)² − |d|² (|m|² − r²) ≥ 0` with `m = centre − eye` and `m·d > 0`: a
/// quadratic in x. With the sphere wholly in front of the camera its cone of rays meets the
/// image plane in an ellipse and the quadratic holds between its roots; otherwise (the eye
/// inside the sphere, the sphere reaching the camera's plane) the whole row `(−∞, ∞)`.
fn sphere_row_span(
    gen: &crate::scene::camera::RayGenerator,
    eye: DVec3,
    (centre, radius): (DVec3, f64),
    py: f64,
) -> Option<(f64, f64)> {
    let all = Some((f64::NEG_INFINITY, f64::INFINITY));
    let m = centre - eye;
    let k = m.length_squared() - radius * radius;
    if k <= 0.0 || m.dot(gen.forward) <= radius {
        return all;
    }
    let a = gen.unnormalised(0.0, py);
    let b = gen.unnormalised(1.0, py) - a;
    let (ma, mb) = (m.dot(a), m.dot(b));
    let q2 = mb * mb - k * b.length_squared();
    let q1 = 2.0 * (ma * mb - k * a.dot(b));
    let q0 = ma * ma - k * a.length_squared();
    if q2 >= 0.0 {
        return all;
    }
    // q2 < 0: the quadratic is non-negative between its roots (sorted).
    let r = quadratic_roots(q2, q1, q0);
    Some((*r.first()?, *r.last()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;

    /// Every surface point inside the extent lies in the enclosing sphere, which is tight: the
    /// farthest sampled point is within 0.1 % of its radius (exactly the sphere for a sphere).
    #[test]
    fn the_enclosing_sphere_holds_the_mirror_and_is_tight() {
        for case in CASES {
            let ((a, b, c), (z_min, z_max, aperture_radius)) = case;
            let m = mirror(case, Face::Positive);
            let (centre, r) = enclosing_sphere(&m);
            let mut farthest: f64 = 0.0;
            for i in 0..=2000 {
                let z = z_min + (z_max - z_min) * i as f64 / 2000.0;
                let rho2 = m.quadric.radius_squared_at(z);
                if rho2 < 0.0 || aperture_radius.is_some_and(|a| rho2 > a * a) {
                    continue;
                }
                let p = DVec3::new(rho2.sqrt(), 0.0, z);
                farthest = farthest.max((p - centre).length());
            }
            assert!(farthest <= r, "{a} {b} {c}: {farthest} > {r}");
            assert!(farthest > 0.999 * r, "{a} {b} {c}: {farthest} ≪ {r}");
        }
        // The first test mirror is the sphere of radius 0.45.
        let sphere = mirror(CASES[0], Face::Positive);
        assert!((enclosing_sphere(&sphere).1 - 0.45).abs() < 1e-8);
    }

    /// The mask's intersection of unnormalised rays (`MirrorProbe::hit_param`, rays of any
    /// length) finds what `Surface::intersect_ray` finds for the unit ray: the same face and the
    /// same distance (to 1e-12 relative), or no hit, on the 7 test mirrors (apertures, both
    /// faces, every kind, a rotated and shifted pose) from 200 seeded eyes × 50 directions each,
    /// aimed around the mirror (more than a fifth of the rays must hit); and, where FMA is built
    /// in, `MirrorProbe::hit_params_x4` answers each of four lanes (that ray and three more,
    /// with depth limits) bit for bit as `hit_param` does.
    #[test]
    fn the_mask_probe_agrees_with_the_ray_intersection() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let faces = [Face::Positive, Face::Negative];
        let (mut hits, mut rays, mut x4_hits) = (0, 0, 0);
        for (k, case) in CASES.into_iter().enumerate() {
            let (a, b, c) = case.0;
            let pose = glam::DAffine3::from_rotation_translation(
                glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1),
                DVec3::new(0.5, -0.2, 1.0),
            );
            let m = mirror(case, faces[k % 2]).with_pose(pose);
            let (centre, radius) = enclosing_sphere(&m);
            for _ in 0..200 {
                let v = |rng: &mut rand_chacha::ChaCha8Rng| {
                    DVec3::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    )
                };
                let eye = centre + v(&mut rng).normalize() * radius * rng.gen_range(0.2..4.0);
                let probe = MirrorProbe::of(&m, eye);
                for _ in 0..50 {
                    let aim = centre + v(&mut rng) * radius - eye;
                    let unit = probe
                        .mirror
                        .mirror_from_world
                        .transform_vector3(aim.normalize());
                    let scale = rng.gen_range(0.5..3.0);
                    let want = probe.mirror.surface.intersect_ray(
                        probe.eye_local,
                        crate::real::V3::from_dvec3(unit),
                        0.0,
                        f64::INFINITY,
                    );
                    let got =
                        probe.hit_param(crate::real::V3::from_dvec3(unit * scale), f64::INFINITY);
                    // Four lanes: this ray, scaled, and three more, each with a depth limit
                    // that may cut it short; every lane as the scalar path answers it.
                    let lanes: [(crate::real::V3<f64>, f64); 4] = std::array::from_fn(|k| {
                        let dir = if k == 0 {
                            unit * scale
                        } else {
                            (centre + v(&mut rng) * radius - eye) * rng.gen_range(0.5..3.0)
                        };
                        let limit = if rng.gen_bool(0.3) {
                            rng.gen_range(0.0..3.0)
                        } else {
                            f64::INFINITY
                        };
                        (
                            crate::real::V3::from_dvec3(
                                probe.mirror.mirror_from_world.transform_vector3(dir),
                            ),
                            limit,
                        )
                    });
                    let x4 = probe.hit_params_x4(lanes.map(|l| l.0), lanes.map(|l| l.1));
                    let lanes_checked = if cfg!(target_feature = "fma") { 4 } else { 0 };
                    for (lane, (d, limit)) in x4.iter().zip(lanes).take(lanes_checked) {
                        let scalar = probe.hit_param(d, limit);
                        assert_eq!(
                            lane.map(|(s, f)| (s.to_bits(), f)),
                            scalar.map(|(s, f)| (s.to_bits(), f)),
                            "{a} {b} {c} {eye}"
                        );
                        x4_hits += scalar.is_some() as usize;
                    }
                    rays += 1;
                    match (want, got) {
                        (None, None) => {}
                        (Some(w), Some((s, front))) => {
                            hits += 1;
                            assert_eq!(w.on_reflective_face, front, "{a} {b} {c} {eye}");
                            assert!(
                                (s * scale - w.t).abs() <= 1e-12 * w.t.max(1.0),
                                "{} vs {}",
                                s * scale,
                                w.t
                            );
                        }
                        (w, g) => panic!("{a} {b} {c} eye {eye} aim {aim}: {w:?} vs {g:?}"),
                    }
                }
            }
        }
        assert!(hits > rays / 5 && hits < rays, "{hits} of {rays}");
        assert!(
            !cfg!(target_feature = "fma") || (x4_hits > rays / 2 && x4_hits < 4 * rays),
            "{x4_hits} of {}",
            4 * rays
        );
    }
}
