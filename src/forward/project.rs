//! Stage 1, projection: the reflection points of the scheduled virtual vertices.

use super::*;

/// A solver's answer for one vertex as the renderer keeps it (up to [`MAX_BRANCHES`] points and
/// their worst predicted image error for a camera of `focal_px`).
pub(super) fn solved_from(r: &Reflection, fell_back: bool, focal_px: f64) -> Solved {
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
pub(super) fn solve_vertex(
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

impl ForwardRenderer<'_> {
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
}

impl ForwardRenderer<'_> {
    /// Stage 1 on the GPU ([`crate::gpu::Projector`]): the due vertices moved into the mirror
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
        if !crate::gpu::Projector::supports(mirror, local_eye) {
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
            let (mut sols, mut past) = (Solutions::new(), Solutions::new());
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
