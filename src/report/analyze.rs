//! The report's measurements, in the order they run: the reference, the forward renderer at the
//! scene's settings, the per-vertex check, the tessellation sweep and the error rule, the camera
//! path, CPVV along the path, the GPU rows; then the headline table and the metrics.

use super::*;
use crate::forward::ForwardRenderer;
use path::Method;

/// The reference at frame 0: one ray per pixel centre (attributes, timing) and `spp` stratified
/// samples (the image).
struct ReferenceRun {
    frame: Frame,
    spp_frame: Frame,
    time: Timing,
    spp_time: Timing,
    /// The reference's own displacement (its rounding: ≈ 0).
    self_px: Stats,
}

/// The forward renderer at the scene's settings, both occlusion modes, against the reference.
struct SceneRun {
    frame: Frame,
    main: FrameComparison,
    error_images: ErrorImages,
    painter: FrameComparison,
    /// Frame and reflection-update times, exact and painter's occlusion.
    times: [(Timing, Timing); 2],
}

/// The per-vertex check: the reflection points the forward renderer used (f64, and the f32
/// strategy), against the reference solver.
struct PerVertex {
    f64: VertexComparison,
    f32: VertexComparison,
    f32_fallback_share: f64,
}

/// Runs every measurement of the report (`progress` is told each step).
pub fn analyze(
    scene: &Scene,
    opts: &ReportOptions,
    progress: &dyn Fn(&str),
) -> Result<Report, ReportError> {
    let cam = scene.camera_at(0);
    progress("reference");
    let reference = measure_reference(scene, opts);
    progress("forward (scene settings)");
    let (run, renderer) = measure_scene_settings(scene, opts, &reference.frame)?;
    let per_vertex = per_vertex_check(scene, &renderer, progress)?;
    let (virtual_vertices, cpvv_vertices) =
        (renderer.mesh.vertex_count(), renderer.mesh.cpvv_count());
    // Its mesh and solutions are not needed past here: freed before the sweep's renderers.
    drop(renderer);
    let (levels, error_rule) = sweep(scene, opts, &reference.frame, progress)?;
    // The headline: every setting along the camera path.
    let path = path::measure_path(
        scene,
        &path_settings(scene, opts),
        opts.path_frames,
        progress,
    )?;
    let cpvv = cpvv_rows(scene, opts, progress)?;
    let mut headline = headline_rows(scene, opts, &reference, &run, (&levels, &error_rule));
    let gpu = gpu_rows(scene, opts, &reference.frame, &mut headline, progress)?;
    headline.extend(cpvv_headline(scene, &cpvv));
    let metrics = Metrics {
        scene: scene.name.clone(),
        resolution: [cam.width, cam.height],
        frames: scene.frames,
        effects_simulated: scene.effects().names(),
        virtual_vertices,
        cpvv_vertices,
        verdicts: check_expect(&scene.expect, &run.main, Some(&per_vertex.f64)),
        main: run.main,
        painter: run.painter,
        reference_self_displacement_px: reference.self_px,
        vertices: per_vertex.f64,
        vertices_f32: per_vertex.f32,
        f32_fallback_share: per_vertex.f32_fallback_share,
        tessellation_rate_k: tessellation_rate(&levels),
        levels: levels.iter().map(LevelMetrics::of).collect(),
        cpvv: cpvv.iter().map(CpvvMetrics::of).collect(),
    };
    let (speedup_frame_at_half_px, speedup_reflection_at_half_px) =
        speedups_at_half_px(&headline, &reference.time);
    let trace = reference.frame.stats.trace();
    let (bvh_build_s, rays_per_s) = (
        trace.timings.bvh_build,
        trace.counters.rays as f64 / trace.timings.trace.max(1e-12),
    );
    Ok(Report {
        left_out_levels: Vec::new(),
        metrics,
        levels,
        error_rule,
        cpvv,
        fastest: fastest_per_bound(&headline),
        headline,
        reference_time: reference.time,
        reference_spp_time: reference.spp_time,
        reference_spp: opts.spp,
        bvh_build_s,
        rays_per_s,
        speedup_frame_at_half_px,
        speedup_reflection_at_half_px,
        threads: rayon::current_num_threads(),
        gpu,
        path,
        stability_tracking: Vec::new(),
        mitsuba: None,
        frames: Some((
            run.frame,
            reference.frame,
            reference.spp_frame,
            run.error_images,
        )),
    })
}

/// The tessellation sweep (each of `opts.levels`) and the error rule beside it.
fn sweep(
    scene: &Scene,
    opts: &ReportOptions,
    reference: &Frame,
    progress: &dyn Fn(&str),
) -> Result<(Vec<LevelRow>, Vec<LevelRow>), ReportError> {
    let levels = opts
        .levels
        .iter()
        .map(|&level| {
            progress(&format!("tessellation level {level}"));
            measure_level(&scene.with_base_level(level), opts, reference)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let error_rule = error_rule_scenes(scene, opts)
        .iter()
        .map(|s| {
            let t = &s.tessellation;
            progress(&format!(
                "error rule, target {} px from base level {}",
                t.target_px, t.base_level
            ));
            measure_level(s, opts, reference)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((levels, error_rule))
}

/// The reference at frame 0, timed over `opts.repeats` frames (the `spp` image over at most 3).
fn measure_reference(scene: &Scene, opts: &ReportOptions) -> ReferenceRun {
    let cam = scene.camera_at(0);
    let mut tracer = ReferenceRenderer::new(scene, 0, TraceParams::default());
    fn timed(tracer: &mut ReferenceRenderer, repeats: usize) -> (Frame, Timing) {
        let mut frame = tracer.render(0);
        let mut times = Vec::new();
        for _ in 0..repeats {
            tracer.render_into(0, &mut frame);
            times.push(reference_frame_time(&frame));
        }
        (frame, Timing::of(&times))
    }
    let (frame, time) = timed(&mut tracer, opts.repeats.max(1));
    tracer.params.spp = opts.spp;
    let (spp_frame, spp_time) = timed(&mut tracer, opts.repeats.clamp(1, 3));
    let self_px = Stats::of(&crate::compare::displacement_px(
        &scene.mirror,
        &cam,
        &frame,
    ));
    ReferenceRun {
        frame,
        spp_frame,
        time,
        spp_time,
        self_px,
    }
}

/// The forward renderer at the scene's settings, exact and painter's occlusion; with the
/// exact-occlusion renderer (its mesh and solutions, for the per-vertex check).
fn measure_scene_settings<'s>(
    scene: &'s Scene,
    opts: &ReportOptions,
    reference: &Frame,
) -> Result<(SceneRun, ForwardRenderer<'s>), ReportError> {
    let (mirror, cam) = (&scene.mirror, scene.camera_at(0));
    let (frame, time, refl, renderer) =
        timed_forward(scene, forward_params(Occlusion::Exact, false), opts.repeats)?;
    let (main, error_images) = compare_frames(mirror, &cam, &frame, reference);
    let painter_params = forward_params(Occlusion::Painter, false);
    let (painter_frame, painter_time, painter_refl, _) =
        timed_forward(scene, painter_params, opts.repeats)?;
    let (painter, _) = compare_frames(mirror, &cam, &painter_frame, reference);
    let run = SceneRun {
        frame,
        main,
        error_images,
        painter,
        times: [(time, refl), (painter_time, painter_refl)],
    };
    Ok((run, renderer))
}

/// Up to about 2000 of the renderer's vertices (every k-th), their reflection points against
/// the reference solver's; then the same vertices with the f32 strategy (f32, condition-guided
/// f64 fallback).
fn per_vertex_check(
    scene: &Scene,
    r: &ForwardRenderer,
    progress: &dyn Fn(&str),
) -> Result<PerVertex, ReportError> {
    progress("per-vertex check");
    let (mirror, cam) = (&scene.mirror, scene.camera_at(0));
    let world = r.mesh.world_positions(scene, 0);
    let stride = (world.len() / 2000).max(1);
    let picks: Vec<usize> = (0..world.len()).step_by(stride).collect();
    let points: Vec<_> = picks.iter().map(|&k| world[k]).collect();
    let check = |r: &ForwardRenderer| {
        let used: Vec<Vec<_>> = picks.iter().map(|&k| r.solutions[k].to_vec()).collect();
        let predicted: Vec<f32> = picks.iter().map(|&k| r.vertex_error_px[k]).collect();
        compare_vertices(mirror, &cam, &points, &used, &predicted)
    };
    let f64 = check(r);
    progress("per-vertex check, f32");
    let params = ForwardParams {
        precision: crate::reflect::Precision::F32,
        ..forward_params(Occlusion::Exact, false)
    };
    let mut r32 = ForwardRenderer::new(scene, params)?;
    let f32_frame = r32.render(0);
    let c = &f32_frame.stats.forward().counters;
    let f32_fallback_share =
        c.vertices_f64_fallback.unwrap_or(0) as f64 / c.vertices_projected.max(1) as f64;
    Ok(PerVertex {
        f64,
        f32: check(&r32),
        f32_fallback_share,
    })
}

/// One row of the tessellation sweep: scene `s` measured (timed, then against the reference).
fn measure_level(
    s: &Scene,
    opts: &ReportOptions,
    reference: &Frame,
) -> Result<LevelRow, ReportError> {
    let (f, ft, rt, _) = timed_forward(s, forward_params(Occlusion::Exact, false), opts.repeats)?;
    let (c, _) = compare_frames(&s.mirror, &s.camera_at(0), &f, reference);
    let counters = &f.stats.forward().counters;
    Ok(LevelRow {
        base_level: s.tessellation.base_level,
        target_px: s.tessellation.error_target(),
        vertices: counters.vertices,
        triangles_drawn: counters.triangles_drawn,
        displacement_px: c.displacement_px,
        crack_fraction: c.crack_fraction,
        object_mismatch_fraction: c.object_mismatch_fraction,
        frame_time: ft,
        reflection_time: rt,
    })
}

/// The sweep's convergence rate: the log-log slope of the mean displacement against the
/// triangle size (1 / base level).
fn tessellation_rate(levels: &[LevelRow]) -> f64 {
    let points: Vec<(f64, f64)> = levels
        .iter()
        .map(|l| (1.0 / l.base_level as f64, l.displacement_px.mean))
        .collect();
    log_log_slope(&points)
}

/// CPVV over the camera path (at most `opts.cpvv_frames`, else 24 frames): the scene's
/// settings with CPVV on and off, each frame against the reference.
fn cpvv_rows(
    scene: &Scene,
    opts: &ReportOptions,
    progress: &dyn Fn(&str),
) -> Result<Vec<CpvvRow>, ReportError> {
    let n_frames = opts
        .cpvv_frames
        .unwrap_or(scene.frames.min(24))
        .min(scene.frames);
    let mut cpvv = Vec::new();
    if n_frames > 1 {
        let mut on = ForwardRenderer::new(scene, forward_params(Occlusion::Exact, true))?;
        let mut off = ForwardRenderer::new(scene, forward_params(Occlusion::Exact, false))?;
        for frame in 0..n_frames {
            progress(&format!("CPVV frame {frame}"));
            cpvv.push(cpvv_row(scene, frame, &mut on, &mut off));
        }
    }
    Ok(cpvv)
}

/// One frame of CPVV: both renderers' frames against the reference's, and the displacement of
/// the vertices CPVV left stale (not re-projected this frame; at most about 3000 sampled).
fn cpvv_row(
    scene: &Scene,
    frame: u32,
    on: &mut ForwardRenderer,
    off: &mut ForwardRenderer,
) -> CpvvRow {
    let (mirror, cam) = (&scene.mirror, scene.camera_at(frame));
    let fo = on.render(frame);
    let ff = off.render(frame);
    let rf = render_reference(scene, frame, &TraceParams::default());
    let (co, _) = compare_frames(mirror, &cam, &fo, &rf);
    let (cf, _) = compare_frames(mirror, &cam, &ff, &rf);
    let mut fresh = vec![false; on.mesh.vertex_count()];
    for &v in &on.projected_last_frame {
        fresh[v as usize] = true;
    }
    let world = on.mesh.world_positions(scene, frame);
    let stale: Vec<usize> = (0..fresh.len()).filter(|&k| !fresh[k]).collect();
    let stride = (stale.len() / 3000).max(1);
    let solver = exact_solver(mirror);
    let disp: Vec<f64> = stale
        .iter()
        .step_by(stride)
        .flat_map(|&k| {
            let exact = exact_images(mirror, &cam, world[k], solver);
            let nearest = move |(x, y): (f64, f64)| {
                exact
                    .iter()
                    .map(|(ex, ey)| (ex - x).hypot(ey - y))
                    .fold(f64::INFINITY, f64::min)
            };
            on.solutions[k]
                .iter()
                .filter_map(|r| cam.project(*r))
                .map(|(x, y, _)| nearest((x, y)))
                .collect::<Vec<_>>()
        })
        .filter(|d| d.is_finite())
        .collect();
    let (timings_on, timings_off) = (&fo.stats.forward().timings, &ff.stats.forward().timings);
    CpvvRow {
        frame,
        vertices: on.mesh.vertex_count(),
        projected: on.projected_last_frame.len(),
        projected_share: on.projected_last_frame.len() as f64
            / on.mesh.vertex_count().max(1) as f64,
        stale_displacement_px: Stats::of(&disp),
        crack_fraction_cpvv: co.crack_fraction,
        crack_fraction_full: cf.crack_fraction,
        displacement_p95_cpvv: co.displacement_px.p95,
        displacement_p95_full: cf.displacement_px.p95,
        project_time_cpvv_s: timings_on.project,
        project_time_full_s: timings_off.project,
        frame_time_cpvv_s: timings_on.total,
        frame_time_full_s: timings_off.total,
    }
}

/// The headline table's CPU rows: the reference (1 spp, `spp`), the scene's settings in both
/// occlusion modes, each base level and each error-rule setting.
fn headline_rows(
    scene: &Scene,
    opts: &ReportOptions,
    reference: &ReferenceRun,
    run: &SceneRun,
    (levels, error_rule): (&[LevelRow], &[LevelRow]),
) -> Vec<HeadlineRow> {
    let own = scene.tessellation.base_level;
    let row =
        |label: String, method: Method, setting: String, p95: f64, t: (Timing, Option<Timing>)| {
            HeadlineRow {
                label,
                method,
                setting,
                displacement_px_p95: p95,
                frame_time: t.0,
                reflection_time: t.1,
            }
        };
    let [(fwd_time, fwd_refl), (painter_time, painter_refl)] = run.times;
    let mut headline = vec![
        row(
            "1 spp".into(),
            Method::Reference,
            "1 ray per pixel centre".into(),
            reference.self_px.p95,
            (reference.time, None),
        ),
        row(
            format!("{} spp", opts.spp),
            Method::Reference,
            format!("{} spp stratified", opts.spp),
            reference.self_px.p95,
            (reference.spp_time, None),
        ),
        row(
            format!("L{own} exact"),
            Method::Forward,
            format!("scene settings (base level {own}), exact occlusion"),
            run.main.displacement_px.p95,
            (fwd_time, Some(fwd_refl)),
        ),
        row(
            format!("L{own} painter"),
            Method::Forward,
            format!("scene settings (base level {own}), Painter's occlusion"),
            run.painter.displacement_px.p95,
            (painter_time, Some(painter_refl)),
        ),
    ];
    for l in levels {
        let setting = format!("base level {}, exact occlusion, CPVV off", l.base_level);
        let t = (l.frame_time, Some(l.reflection_time));
        headline.push(row(
            format!("L{}", l.base_level),
            Method::Forward,
            setting,
            l.displacement_px.p95,
            t,
        ));
    }
    for l in error_rule {
        let target = l.target_px.unwrap_or(0.0);
        let label = match l.base_level == own {
            true => format!("err {target}"),
            false => format!("err {target} L{}", l.base_level),
        };
        let setting = format!(
            "error rule, target {target} px (from base level {}), exact occlusion, CPVV off",
            l.base_level
        );
        let t = (l.frame_time, Some(l.reflection_time));
        headline.push(row(
            label,
            Method::Forward,
            setting,
            l.displacement_px.p95,
            t,
        ));
    }
    headline
}

/// The GPU rows (projection kernel and rasteriser), f32 and refined, at the scene's settings
/// and at each error-rule target, pushed onto `headline`. Returns the adapter's name, or why
/// the GPU was skipped.
fn gpu_rows(
    scene: &Scene,
    opts: &ReportOptions,
    reference: &Frame,
    headline: &mut Vec<HeadlineRow>,
    progress: &dyn Fn(&str),
) -> Result<String, ReportError> {
    match opts.device.resolve() {
        Ok((crate::gpu::Device::Gpu, _)) => {}
        Ok((_, note)) => {
            let why = note.unwrap_or_else(|| "--device cpu".into());
            return Ok(format!("skipped ({why})"));
        }
        Err(e) => return Ok(format!("skipped ({e})")),
    }
    let cam = scene.camera_at(0);
    let mut settings = vec![(scene.clone(), "scene settings".to_string())];
    for &target in &opts.targets {
        let what = format!("error rule, target {target} px");
        settings.push((scene.with_error_rule(target), what));
    }
    let mut name = String::new();
    for (s, what) in &settings {
        for (precision, label) in [
            (crate::reflect::Precision::F32, "f32"),
            (crate::reflect::Precision::F64, "refined"),
        ] {
            progress(&format!("GPU, {what}, {label}"));
            let params = ForwardParams {
                precision,
                device: crate::gpu::Device::Gpu,
                ..forward_params(Occlusion::Exact, false)
            };
            let (f, ft, rt, r) = timed_forward(s, params, opts.repeats)?;
            name = r.device_name();
            let (c, _) = compare_frames(&scene.mirror, &cam, &f, reference);
            let counters = &f.stats.forward().counters;
            let short = what
                .replace("scene settings", "scene")
                .replace("error rule, target ", "err ")
                .replace(" px", "");
            headline.push(HeadlineRow {
                label: format!("{label} {short}"),
                method: Method::ForwardGpu,
                setting: format!(
                    "{label}, {what}, exact occlusion ({} of {} vertices on the CPU)",
                    counters.gpu.map_or(0, |g| g.vertices_cpu_fallback()),
                    counters.vertices_projected
                ),
                displacement_px_p95: c.displacement_px.p95,
                frame_time: ft,
                reflection_time: Some(rt),
            });
        }
    }
    Ok(name)
}

/// The headline row of CPVV along the path: its worst frame's p95 and its frame times.
fn cpvv_headline(scene: &Scene, cpvv: &[CpvvRow]) -> Option<HeadlineRow> {
    if cpvv.is_empty() {
        return None;
    }
    let times: Vec<f64> = cpvv.iter().map(|c| c.frame_time_cpvv_s).collect();
    let p95s: Vec<f64> = cpvv.iter().map(|c| c.displacement_p95_cpvv).collect();
    let every = scene.cpvv.refresh_every;
    Some(HeadlineRow {
        label: format!("CPVV {every}"),
        method: Method::Forward,
        setting: format!(
            "scene settings, CPVV on (refresh every {every}), worst frame of {}",
            cpvv.len()
        ),
        displacement_px_p95: Stats::of(&p95s).max,
        frame_time: Timing::of(&times),
        reflection_time: None,
    })
}

/// The fastest headline setting (median frame) within each bound on the p95 displacement.
fn fastest_per_bound(headline: &[HeadlineRow]) -> Vec<Fastest> {
    [1.0, 0.5, 0.25]
        .iter()
        .map(|&b| {
            let best = headline
                .iter()
                .filter(|h| h.displacement_px_p95 <= b)
                .min_by(|x, y| x.frame_time.median_s.total_cmp(&y.frame_time.median_s));
            Fastest {
                bound_px: b,
                setting: best.map(|h| format!("{}: {}", h.method, h.setting)),
                frame_time_ms: best.map(|h| 1e3 * h.frame_time.median_s),
            }
        })
        .collect()
}

/// The reference's frame time over the fastest CPU forward setting's at p95 ≤ 0.5 px: for the
/// whole frame and for the reflection update.
fn speedups_at_half_px(headline: &[HeadlineRow], reference: &Timing) -> (Option<f64>, Option<f64>) {
    let half = headline
        .iter()
        .filter(|h| {
            h.method == Method::Forward
                && h.reflection_time.is_some()
                && h.displacement_px_p95 <= 0.5
        })
        .min_by(|x, y| x.frame_time.median_s.total_cmp(&y.frame_time.median_s));
    (
        half.map(|h| reference.median_s / h.frame_time.median_s),
        half.and_then(|h| h.reflection_time)
            .map(|t| reference.median_s / t.median_s),
    )
}

impl LevelMetrics {
    fn of(l: &LevelRow) -> Self {
        LevelMetrics {
            base_level: l.base_level,
            vertices: l.vertices,
            displacement_px: l.displacement_px,
            crack_fraction: l.crack_fraction,
        }
    }
}

impl CpvvMetrics {
    fn of(c: &CpvvRow) -> Self {
        CpvvMetrics {
            frame: c.frame,
            projected: c.projected,
            stale_displacement_px: c.stale_displacement_px,
            displacement_p95_cpvv: c.displacement_p95_cpvv,
            crack_fraction_cpvv: c.crack_fraction_cpvv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: Method, p95: f64, frame_ms: f64, reflection_ms: Option<f64>) -> HeadlineRow {
        HeadlineRow {
            label: String::new(),
            method,
            setting: format!("{method} at {p95} px"),
            displacement_px_p95: p95,
            frame_time: Timing::of(&[frame_ms / 1e3]),
            reflection_time: reflection_ms.map(|t| Timing::of(&[t / 1e3])),
        }
    }

    #[test]
    fn the_fastest_setting_within_each_bound_and_the_speedups_at_half_a_pixel() {
        let headline = [
            row(Method::Reference, 0.0, 40.0, None),
            row(Method::Forward, 0.9, 5.0, Some(2.0)),
            row(Method::Forward, 0.4, 10.0, Some(4.0)),
            row(Method::ForwardGpu, 0.3, 1.0, Some(0.5)),
            row(Method::Forward, 0.2, 20.0, Some(8.0)),
        ];
        let fastest = fastest_per_bound(&headline);
        let got: Vec<Option<f64>> = fastest.iter().map(|f| f.frame_time_ms).collect();
        assert_eq!(got, vec![Some(1.0), Some(1.0), Some(20.0)]);
        assert_eq!(
            fastest[2].setting.as_deref(),
            Some("forward: forward at 0.2 px")
        );
        // The CPU forward rows only: 40 ms against the 10 ms one (p95 0.4 px).
        let reference = Timing::of(&[0.040]);
        let (frame, reflection) = speedups_at_half_px(&headline, &reference);
        assert!((frame.unwrap() - 4.0).abs() < 1e-12);
        assert!((reflection.unwrap() - 10.0).abs() < 1e-12);
        assert_eq!(
            speedups_at_half_px(&headline[..2], &reference),
            (None, None)
        );
    }

    #[test]
    fn the_tessellation_rate_of_a_quadratic_error_is_two() {
        // Mean displacement ∝ (1 / level)²: slope 2 on log-log axes.
        let points: Vec<(f64, f64)> = [2.0, 4.0, 8.0, 16.0]
            .iter()
            .map(|&l: &f64| (1.0 / l, 3.0 / (l * l)))
            .collect();
        assert!((log_log_slope(&points) - 2.0).abs() < 1e-12);
    }
}
