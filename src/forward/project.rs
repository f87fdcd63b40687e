//! Stage 1, projection: the reflection points of the scheduled virtual vertices.

use super::*;
use crate::reflect::Options;

/// A solver's answer for one vertex as the renderer keeps it (up to [`MAX_BRANCHES`] points and
/// their worst predicted image error for a camera of `focal_px`).
pub(super) fn solved_from(r: &Reflections, fell_back: bool, focal_px: f64) -> VertexReflections {
    let status = match r {
        Reflections::Visible(_) => Status::Visible,
        Reflections::NotVisible(_) => Status::NotVisible,
        Reflections::Degenerate(_) => Status::Degenerate,
    };
    let mut out = VertexReflections {
        points: MirrorPoints::new(),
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
pub(super) fn solve_vertex(
    scene: &Scene,
    params: ForwardParams,
    eye: DVec3,
    p: DVec3,
    focal_px: f64,
) -> VertexReflections {
    let mirror = &scene.mirror;
    let (r, fell_back) = match params.precision {
        Precision::F64 => (
            mirror.reflections(
                eye,
                Target::Point(p),
                &Options::new(params.solver, Precision::F64),
            ),
            false,
        ),
        Precision::F32 => mirror.reflections_f32_checked(
            eye,
            Target::Point(p),
            params.solver,
            UNRELIABLE_IMAGE_ERROR_PX / focal_px,
        ),
    };
    solved_from(&r, fell_back, focal_px)
}

/// One vertex's answer as the error rule's refinement hands it to the renderer: its solve and,
/// where the mirror has no point, its points past the rim.
#[derive(Clone)]
pub(super) struct VertexSolve {
    solved: VertexReflections,
    beyond: MirrorPoints,
}

/// Solves world points `points` seen from `eye` as stage 1 does: the batched solvers in f64, one
/// at a time for the f32 strategy; past the rim where the mirror has no point. `bufs` are the
/// caller's reused buffers.
fn solve_block(
    (scene, params, rim): (&Scene, ForwardParams, &rim::Rim),
    eye: DVec3,
    points: &[DVec3],
    focal_px: f64,
    (targets, answers): &mut (Vec<Target>, Vec<Reflections>),
) -> Vec<VertexSolve> {
    let solved: Vec<VertexReflections> = if params.precision == Precision::F64 {
        targets.clear();
        targets.extend(points.iter().map(|&p| Target::Point(p)));
        answers.resize(
            points.len(),
            Reflections::NotVisible(NotVisibleReason::NoConvergence),
        );
        scene.mirror.reflections_into(
            eye,
            targets,
            &Options::new(params.solver, Precision::F64),
            &mut answers[..points.len()],
        );
        answers[..points.len()]
            .iter()
            .map(|r| solved_from(r, false, focal_px))
            .collect()
    } else {
        points
            .iter()
            .map(|&p| solve_vertex(scene, params, eye, p, focal_px))
            .collect()
    };
    solved
        .into_iter()
        .zip(points)
        .map(|(solved, &p)| VertexSolve {
            beyond: if solved.points.is_empty() && rim.extends() {
                rim.beyond(eye, p)
            } else {
                MirrorPoints::new()
            },
            solved,
        })
        .collect()
}

/// The counts stage 1 reports of answers `s`: (not visible, degenerate, f64 fallbacks,
/// unreliable).
fn count(s: &VertexReflections) -> [u64; 4] {
    [
        (s.status == Status::NotVisible) as u64,
        (s.status == Status::Degenerate) as u64,
        s.fell_back as u64,
        (s.error_px as f64 > UNRELIABLE_IMAGE_ERROR_PX) as u64,
    ]
}

/// The error rule's test points solved as the renderer solves its vertices
/// ([`crate::tessellate::follow::Solve`]), so that a test point that becomes a vertex keeps its
/// solve.
pub(super) struct RendererSolve<'a> {
    pub scene: &'a Scene,
    pub params: ForwardParams,
    pub rim: &'a rim::Rim,
    pub camera: Camera,
    /// The eye sees a convex face from outside ([`rim::Rim::finds_notches`]): where a point
    /// has no image can be told without solving ([`rim::Rim::hidden`]).
    pub tells_hidden: bool,
}

impl<'a> RendererSolve<'a> {
    /// The renderer's solves for `camera`.
    pub fn new(scene: &'a Scene, params: ForwardParams, rim: &'a rim::Rim, camera: Camera) -> Self {
        Self {
            tells_hidden: rim.finds_notches(camera.eye),
            scene,
            params,
            rim,
            camera,
        }
    }
}

impl crate::tessellate::follow::Solve for RendererSolve<'_> {
    type Data = VertexSolve;
    fn solve(&self, points: &[DVec3]) -> Vec<(VertexSolve, refine::Images)> {
        const BLOCK: usize = 256;
        let ctx = (self.scene, self.params, self.rim);
        let (eye, focal_px) = (self.camera.eye, self.camera.focal_px());
        let solved = if points.len() <= 32 {
            // A few points (the straddle probes, one at a time from inside a parallel loop):
            // solved here, without starting the team.
            solve_block(ctx, eye, points, focal_px, &mut Default::default())
        } else {
            let blocks: Vec<&[DVec3]> = points.chunks(BLOCK).collect();
            map_spinning(
                blocks,
                || (Vec::with_capacity(BLOCK), Vec::with_capacity(BLOCK)),
                |bufs, block| solve_block(ctx, eye, block, focal_px, bufs),
            )
            .into_iter()
            .flatten()
            .collect()
        };
        solved
            .into_iter()
            .map(|v| {
                let im = images_of_vertex(&self.camera, &v.solved.points, &v.beyond);
                (v, im)
            })
            .collect()
    }

    /// Inside the mirror's convex body, or behind it from the eye: no reflection point on the
    /// mirror nor on its extension past the rim (where [`images_of_vertex`] takes its images).
    fn surely_unseen(&self, p: DVec3) -> bool {
        self.tells_hidden && self.rim.hidden_from(self.camera.eye, p)
    }
}

/// A vertex's images for the error rule: its reflection points, or where it has none its points
/// past the rim, as the renderer draws them.
pub(super) fn images_of_vertex(
    camera: &Camera,
    points: &MirrorPoints,
    beyond: &MirrorPoints,
) -> refine::Images {
    let drawn = if points.is_empty() { beyond } else { points };
    crate::tessellate::follow::images_of(camera, drawn.iter().copied())
}

impl ForwardRenderer<'_> {
    /// Stores answers `v` for vertex `k`; returns its counts ([`count`]).
    pub(super) fn keep_solve(&mut self, k: usize, v: VertexSolve) -> [u64; 4] {
        let c = count(&v.solved);
        self.solutions[k] = v.solved.points;
        self.vertex_error_px[k] = v.solved.error_px;
        self.beyond[k] = v.beyond;
        c
    }

    /// Solves the reflection points of the vertices `due` (ascending, unique) seen from `eye`
    /// into the per-vertex arrays; returns the counts of (not visible, degenerate, f64
    /// fallbacks, unreliable).
    pub(super) fn project_vertices(
        &mut self,
        eye: DVec3,
        world: &[DVec3],
        due: &[u32],
        focal_px: f64,
    ) -> [u64; 4] {
        if let Some(counts) = self.project_vertices_gpu(eye, world, due, focal_px) {
            return counts;
        }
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
        let ctx = (scene, self.params, &self.rim);
        map_spinning(
            jobs,
            || (Vec::with_capacity(BLOCK), Vec::with_capacity(BLOCK)),
            |bufs, (chunk, base, sols, errs, past)| {
                let points: Vec<DVec3> = chunk.iter().map(|&v| world[v as usize]).collect();
                let mut c = [0u64; 4];
                for (&v, s) in chunk
                    .iter()
                    .zip(solve_block(ctx, eye, &points, focal_px, bufs))
                {
                    let k = v as usize - base;
                    c = std::array::from_fn(|i| c[i] + count(&s.solved)[i]);
                    sols[k] = s.solved.points;
                    errs[k] = s.solved.error_px;
                    past[k] = s.beyond;
                }
                c
            },
        )
        .into_iter()
        .fold([0; 4], |a, b| std::array::from_fn(|k| a[k] + b[k]))
    }
}

impl ForwardRenderer<'_> {
    /// Stage 1 on the GPU ([`crate::gpu::ReflectionKernel`]): the due vertices moved into the mirror
    /// frame (f64, split into two f32 each), solved in one dispatch, and brought back to the
    /// world frame. The points the kernel does not settle are solved on the CPU, one at a time,
    /// and counted. GPU points carry no condition estimate (`vertex_error_px` 0): their error
    /// against the f64 solver is what `tests/gpu.rs` measures. `None` when the renderer has no
    /// GPU stage or the kernel does not cover this view (then the CPU path runs); a GPU error
    /// (a lost device) also falls back to the CPU for this frame, and is counted.
    fn project_vertices_gpu(
        &mut self,
        eye: DVec3,
        world: &[DVec3],
        due: &[u32],
        focal_px: f64,
    ) -> Option<[u64; 4]> {
        let scene = self.scene;
        let mirror = &scene.mirror;
        let to_mirror = mirror.mirror_from_world();
        let local_eye = to_mirror.transform_point3(eye);
        let stage = self.gpu.as_mut()?;
        let unsupported = [0, 0, 0, 0, due.len() as u64];
        if !crate::gpu::ReflectionKernel::supports(mirror, local_eye) {
            stage.last = (None, 0.0, unsupported);
            return None;
        }
        let precision = match self.params.precision {
            Precision::F32 => crate::gpu::GpuPrecision::F32,
            Precision::F64 => crate::gpu::GpuPrecision::Refined,
        };
        let local: Vec<DVec3> = due
            .iter()
            .map(|&v| to_mirror.transform_point3(world[v as usize]))
            .collect();
        let Ok(out) = stage
            .projector
            .project(stage.ctx, mirror, local_eye, &local, precision)
        else {
            stage.last = (None, 0.0, unsupported);
            return None;
        };
        let to_world = mirror.world_from_mirror;
        let extends = self.rim.extends();
        let (params, rim) = (self.params, &self.rim);
        let mut counts = [0u64; 4];
        let mut unsettled = [0u64; 5];
        for (&v, g) in due.iter().zip(&out.points) {
            let k = v as usize;
            let (mut sols, mut past) = (MirrorPoints::new(), MirrorPoints::new());
            let mut error_px = 0.0;
            match g.status {
                crate::gpu::GpuStatus::Visible => sols.push(to_world.transform_point3(g.point)),
                crate::gpu::GpuStatus::Beyond => {
                    counts[0] += 1;
                    if extends {
                        past.push(to_world.transform_point3(g.point));
                    }
                }
                crate::gpu::GpuStatus::Behind | crate::gpu::GpuStatus::Outside => counts[0] += 1,
                crate::gpu::GpuStatus::Unsettled(why) => {
                    unsettled[why as usize] += 1;
                    let s = solve_vertex(scene, params, eye, world[k], focal_px);
                    counts[0] += (s.status == Status::NotVisible) as u64;
                    counts[1] += (s.status == Status::Degenerate) as u64;
                    counts[2] += s.fell_back as u64;
                    counts[3] += (s.error_px as f64 > UNRELIABLE_IMAGE_ERROR_PX) as u64;
                    if s.points.is_empty() && extends {
                        past = rim.beyond(eye, world[k]);
                    }
                    sols = s.points;
                    error_px = s.error_px;
                }
            }
            self.solutions[k] = sols;
            self.beyond[k] = past;
            self.vertex_error_px[k] = error_px;
        }
        stage.last = (out.gpu_s, out.readback_s, unsettled);
        Some(counts)
    }
}
