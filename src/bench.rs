//! Seeded random workloads around every mirror kind, and `catoptric bench solvers`: throughput per
//! solver × mirror × precision × thread count, median points/s with a 95 % interval over repeats.

use crate::quadric::{Face, Mirror, Sheet};
use crate::reflect::batch::solve_into;
use crate::reflect::Options;
use crate::reflect::{NotVisibleReason, Precision, Reflections, Solver, Target};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The mirror kinds of the workload.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MirrorCase {
    Sphere,
    ProlateEllipsoid,
    OblateEllipsoid,
    Paraboloid,
    HyperboloidSheet,
}

impl MirrorCase {
    pub const ALL: [MirrorCase; 5] = [
        Self::Sphere,
        Self::ProlateEllipsoid,
        Self::OblateEllipsoid,
        Self::Paraboloid,
        Self::HyperboloidSheet,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Self::Sphere => "sphere",
            Self::ProlateEllipsoid => "prolate-ellipsoid",
            Self::OblateEllipsoid => "oblate-ellipsoid",
            Self::Paraboloid => "paraboloid",
            Self::HyperboloidSheet => "hyperboloid-sheet",
        }
    }
    /// The mirror of this case (mirror frame = world frame).
    pub fn mirror(self, face: Face) -> Mirror {
        let m = match self {
            Self::Sphere => Mirror::sphere(1.0),
            Self::ProlateEllipsoid => Mirror::ellipsoid(2.0, 1.0),
            Self::OblateEllipsoid => Mirror::ellipsoid(0.5, 1.0),
            Self::Paraboloid => Mirror::paraboloid(0.25, 1.0),
            Self::HyperboloidSheet => Mirror::hyperboloid_sheet(1.0, 1.0, Sheet::Upper, 1.5),
        };
        m.expect("shipped workload mirrors are valid")
            .with_face(face)
    }
}

/// One reflection query of a workload: camera centre and target in the mirror frame.
#[derive(Clone, Copy, Debug)]
pub struct Query {
    pub eye: DVec3,
    pub target: Target,
}

/// The positive face's [`workload`] as the GPU kernel takes it: the mirror, one eye (the first
/// configuration's) and the configurations' point targets.
pub fn point_workload(case: MirrorCase, n: usize, seed: u64) -> (Mirror, DVec3, Vec<DVec3>) {
    let (mirror, configs) = workload(case, Face::Positive, n, seed);
    let eye = configs[0].eye;
    let pts = configs
        .iter()
        .filter_map(|c| match c.target {
            Target::Point(p) => Some(p),
            Target::Direction(_) => None,
        })
        .collect();
    (mirror, eye, pts)
}

/// `n` seeded configurations for a mirror case and face. Convex face (σ = +1): camera and point
/// outside, at 1.2–6 mirror sizes (every 8th point far: 10³–10⁶, every 16th a direction).
/// Concave face (σ = −1): camera and point on the concave side (inside the ellipsoid or sphere,
/// inside the paraboloid's or sheet's bowl). Many configurations are not visible; that is part
/// of what is tested.
pub fn workload(case: MirrorCase, face: Face, n: usize, seed: u64) -> (Mirror, Vec<Query>) {
    let mirror = case.mirror(face);
    let q = mirror.quadric;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((case as u64) << 32) ^ ((face as u64) << 40));
    let zc = 0.5 * (mirror.extent.z_min + mirror.extent.z_max);
    let size = (mirror.extent.z_max - mirror.extent.z_min).max(2.0);
    let mut out = Vec::with_capacity(n);
    let centre = DVec3::new(0.0, 0.0, zc);
    let outside = |p: DVec3| q.value(p) * face.sigma() > 0.0;
    let mut i = 0usize;
    while out.len() < n {
        i += 1;
        let pick = |rng: &mut ChaCha8Rng, far: bool| -> DVec3 {
            loop {
                let p = match face {
                    Face::Positive => {
                        let d = if far {
                            10f64.powf(rng.gen_range(3.0..6.0))
                        } else {
                            rng.gen_range(1.2..6.0)
                        };
                        centre + random_unit(rng) * d * size * 0.5
                    }
                    Face::Negative => {
                        let r = 0.5 * size;
                        centre
                            + DVec3::new(
                                rng.gen_range(-r..r),
                                rng.gen_range(-r..r),
                                rng.gen_range(-r..r),
                            )
                    }
                };
                if outside(p) {
                    return p;
                }
            }
        };
        let eye = pick(&mut rng, false);
        let target = if face == Face::Positive && i.is_multiple_of(16) {
            Target::Direction(random_unit(&mut rng))
        } else {
            Target::Point(pick(
                &mut rng,
                face == Face::Positive && i.is_multiple_of(8),
            ))
        };
        out.push(Query { eye, target });
    }
    (mirror, out)
}

/// A uniformly distributed unit vector (rejection sampling in the unit ball).
fn random_unit(rng: &mut ChaCha8Rng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 1e-3 && l <= 1.0 {
            return v / l;
        }
    }
}

/// One throughput measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Throughput {
    pub solver: String,
    pub mirror: String,
    pub face: String,
    pub precision: String,
    pub threads: usize,
    pub points: usize,
    pub repeats: usize,
    pub points_per_s_median: f64,
    pub points_per_s_ci95_low: f64,
    pub points_per_s_ci95_high: f64,
}

/// Points/s of `solver` on a workload, `repeats` timed passes (after one warm-up) on a rayon pool
/// of `threads`. The 95 % interval of the median is the order-statistic interval (binomial).
pub fn measure(
    solver: Solver,
    precision: Precision,
    mirror: &Mirror,
    configs: &[Query],
    threads: usize,
    repeats: usize,
) -> (f64, f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let surface = mirror.surface::<f64>();
    let items: Vec<(DVec3, Target)> = configs.iter().map(|c| (c.eye, c.target)).collect();
    // Batches of 64 through the batched API (the path the renderer takes), one reused output
    // buffer per rayon job.
    let run = || {
        pool.install(|| {
            items
                .par_chunks(64)
                .map_init(Vec::new, |out, chunk| {
                    out.resize(
                        chunk.len(),
                        Reflections::NotVisible(NotVisibleReason::NoConvergence),
                    );
                    solve_into(&surface, chunk, &Options::new(solver, precision), out);
                    out.iter()
                        .map(|r| match r {
                            Reflections::Visible(v) => v.len(),
                            _ => 0,
                        })
                        .sum::<usize>()
                })
                .sum::<usize>()
        })
    };
    std::hint::black_box(run());
    let mut rates: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(run());
            configs.len() as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    let (lo, hi) = median_ci95_indices(rates.len());
    (median(&rates), rates[lo], rates[hi])
}

pub use crate::stats::{median, median_ci95_indices};

/// The `catoptric bench solvers` table.
pub fn bench_solvers(
    points: usize,
    repeats: usize,
    seed: u64,
    filter: &str,
    progress: &dyn Fn(&str),
) -> Vec<Throughput> {
    let all_threads = rayon::current_num_threads();
    let mut thread_counts = vec![1];
    if all_threads > 1 {
        thread_counts.push(all_threads);
    }
    let mut out = Vec::new();
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (mirror, configs) = workload(case, face, points, seed);
            for solver in Solver::ALL {
                let n = if solver == Solver::Reference {
                    (points / 20).max(100)
                } else {
                    points
                };
                for precision in [Precision::F64, Precision::F32] {
                    for &threads in &thread_counts {
                        let label = format!(
                            "{} {} {} {} {}t",
                            solver.name(),
                            case.name(),
                            face_name(face),
                            precision.name(),
                            threads
                        );
                        progress(&label);
                        if !passes(filter, &label) {
                            continue;
                        }
                        let (med, lo, hi) =
                            measure(solver, precision, &mirror, &configs[..n], threads, repeats);
                        out.push(Throughput {
                            solver: solver.name().into(),
                            mirror: case.name().into(),
                            face: face_name(face).into(),
                            precision: precision.name().into(),
                            threads,
                            points: n,
                            repeats,
                            points_per_s_median: med,
                            points_per_s_ci95_low: lo,
                            points_per_s_ci95_high: hi,
                        });
                    }
                }
            }
        }
    }
    out
}

/// The GPU kernel's rows of `bench solvers`: every convex mirror case seen from outside, f32 and
/// refined, on the workload's points (its directions left out) seen from its first camera centre
/// (the kernel solves one camera's points per dispatch, as a frame does). The rate is points per
/// second of GPU time (timestamp queries; host wall time where the adapter has none); `threads`
/// is 0. Rows named `gpu-kernel … wall` give the host's view: upload, dispatch, wait, read-back.
/// The label of a GPU kernel row of `bench solvers`.
fn gpu_row_label(case: MirrorCase, precision: &str) -> String {
    format!("gpu-kernel {} positive {precision}", case.name())
}

/// Whether `label` passes the `--only` filter: every word of it is a word of the label.
fn passes(filter: &str, label: &str) -> bool {
    filter
        .split_whitespace()
        .all(|w| label.split(' ').any(|l| l == w))
}

/// Whether any GPU kernel row passes `filter` (else `bench solvers` needs no GPU at all).
pub fn gpu_rows_wanted(filter: &str) -> bool {
    MirrorCase::ALL.iter().any(|&case| {
        ["f32", "refined"]
            .iter()
            .any(|p| passes(filter, &gpu_row_label(case, p)))
    })
}

pub fn bench_solvers_gpu(
    points: usize,
    repeats: usize,
    seed: u64,
    filter: &str,
) -> Result<Vec<Throughput>, crate::gpu::GpuError> {
    use crate::gpu::{GpuPrecision, ReflectionKernel};
    let ctx = crate::gpu::context()?;
    let proj = ReflectionKernel::new(ctx)?;
    let mut out = Vec::new();
    for case in MirrorCase::ALL {
        let (mirror, eye, pts) = point_workload(case, points, seed);
        for (precision, name) in [
            (GpuPrecision::F32, "f32"),
            (GpuPrecision::Refined, "refined"),
        ] {
            let label = gpu_row_label(case, name);
            if !passes(filter, &label) {
                continue;
            }
            proj.project(ctx, &mirror, eye, &pts, precision)?; // warm-up (shader compilation)
            let (mut gpu, mut wall) = (Vec::new(), Vec::new());
            for _ in 0..repeats {
                let r = proj.project(ctx, &mirror, eye, &pts, precision)?;
                let n = pts.len() as f64;
                wall.push(n / r.wall_s);
                gpu.push(n / r.gpu_s.unwrap_or(r.wall_s));
            }
            for (rates, suffix) in [(gpu, ""), (wall, " wall")] {
                let mut rates = rates;
                rates.sort_by(f64::total_cmp);
                let (lo, hi) = median_ci95_indices(rates.len());
                out.push(Throughput {
                    solver: format!("gpu-kernel{suffix}"),
                    mirror: case.name().into(),
                    face: face_name(Face::Positive).into(),
                    precision: name.into(),
                    threads: 0,
                    points: pts.len(),
                    repeats,
                    points_per_s_median: median(&rates),
                    points_per_s_ci95_low: rates[lo],
                    points_per_s_ci95_high: rates[hi],
                });
            }
        }
    }
    Ok(out)
}

pub fn face_name(f: Face) -> &'static str {
    match f {
        Face::Positive => "convex",
        Face::Negative => "concave",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use statrs::distribution::{Binomial, DiscreteCDF};

    #[test]
    fn median_interval_covers_95_percent_and_is_the_narrowest_such() {
        for n in 3..200usize {
            let (lo, hi) = median_ci95_indices(n);
            let b = Binomial::new(0.5, n as u64).unwrap();
            // P(x₍lo₎ ≤ median ≤ x₍hi₎) = P(lo < B ≤ hi) for the count B of samples below it.
            let cover = |lo: usize, hi: usize| b.cdf(hi as u64) - b.cdf(lo as u64);
            if n >= 6 {
                assert!(
                    cover(lo, hi) >= 0.95,
                    "n = {n}: ({lo}, {hi}) covers {}",
                    cover(lo, hi)
                );
                assert!(
                    cover(lo + 1, hi - 1) < 0.95,
                    "n = {n}: ({lo}, {hi}) is not the narrowest"
                );
            } else {
                assert_eq!((lo, hi), (0, n - 1));
            }
        }
        assert_eq!(median_ci95_indices(7), (0, 6));
    }
}

/// One `catoptric bench forward` measurement.
#[derive(Clone, Debug, Serialize)]
pub struct ForwardBench {
    pub scene: String,
    /// Where the projection ran: "cpu", or the GPU adapter's name.
    pub device: String,
    pub width: u32,
    pub height: u32,
    /// The vertex count asked for (0 for an error-rule row).
    pub target_vertices: usize,
    pub base_level: u32,
    /// The error rule's target (px); `None`: the distance rule at `base_level`.
    pub target_px: Option<f64>,
    pub vertices: usize,
    pub cpvv: bool,
    pub frames: usize,
    pub outputs: crate::frame::Outputs,
    pub reflection_update: crate::compare::Timing,
    /// Median time of each stage and sub-stage in `Frame::timings` (ms; the table shows
    /// [`FORWARD_STAGES`]).
    pub stage_medians_ms: std::collections::BTreeMap<String, f64>,
    pub frame: crate::compare::Timing,
    pub fps_median: f64,
    /// On the GPU path: the median frame's submissions, bytes uploaded and bytes read back
    /// (`gpu_submissions`, `gpu_upload_bytes`, `gpu_readback_bytes` of `frame.json`).
    pub gpu_traffic: Option<[u64; 3]>,
}

/// The base level whose virtual-vertex count is closest to `target` (levels 1–256).
pub fn level_for_vertex_count(scene: &crate::scene::Scene, target: usize) -> (u32, usize) {
    let count = |level: u32| {
        let mut s = scene.clone();
        // Uniform tessellation at `level`: the count grows as level², so every target is reachable.
        s.tessellation.base_level = level;
        s.tessellation.max_level = level;
        crate::tessellate::vertex_estimate(&s).min(usize::MAX as u64) as usize
    };
    let (mut best, mut best_n) = (1, count(1));
    for level in 2..=256 {
        let n = count(level);
        if n.abs_diff(target) < best_n.abs_diff(target) {
            best = level;
            best_n = n;
        }
        if n > 2 * target {
            break;
        }
    }
    (best, best_n)
}

/// The forward renderer's stages (`Frame::timings` keys): the reflection update is `project` +
/// `raster`, the frame all four.
pub const FORWARD_STAGES: [&str; 4] = ["project", "raster", "direct", "shade"];

/// How a `bench forward` row tessellates the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForwardSetting {
    /// The distance rule at the level whose lattice comes nearest this many virtual vertices.
    Vertices(usize),
    /// The error rule at this target (px), from the scene's own base level.
    ErrorRule(f64),
    /// The scene's own rule at this base level (`max_level` raised to at least twice it): what
    /// `render --base-level` and the viewer's level keys give.
    Level(u32),
}

impl ForwardSetting {
    /// `scene` tessellated as this setting says.
    pub fn apply(self, scene: &crate::scene::Scene) -> crate::scene::Scene {
        match self {
            ForwardSetting::Vertices(target) => {
                let mut s = scene.clone();
                let (level, _) = level_for_vertex_count(&s, target);
                s.tessellation.base_level = level;
                s.tessellation.max_level = level;
                s
            }
            ForwardSetting::ErrorRule(t) => scene.with_error_rule(t),
            ForwardSetting::Level(level) => scene.with_base_level(level),
        }
    }
}

/// Frame times of the forward renderer on `scene` at `width × height`, tessellated as `setting`
/// says, CPVV on (over `frames` frames of the camera path) or off (frame 0, `frames` times), each
/// frame computing `outputs`, its projection on `device`.
pub fn bench_forward(
    scene: &crate::scene::Scene,
    (width, height): (u32, u32),
    setting: ForwardSetting,
    cpvv: bool,
    frames: usize,
    outputs: crate::frame::Outputs,
    device: crate::gpu::Device,
) -> Result<ForwardBench, crate::forward::ForwardError> {
    use crate::forward::{ForwardParams, ForwardRenderer};
    let mut s = setting.apply(scene);
    s.camera.width = width;
    s.camera.height = height;
    let s = &s;
    let level = s.tessellation.base_level;
    let params = ForwardParams {
        cpvv: Some(cpvv),
        device,
        ..Default::default()
    };
    let mut r = ForwardRenderer::new(s, params)?;
    let device = r.device_name();
    // One frame buffer for the whole run, as a real-time loop would keep.
    let mut f = crate::frame::Frame::with_outputs(width, height, outputs);
    r.render_into(0, &mut f); // warm-up (and the first full projection of a CPVV run)
    let (mut refl, mut total) = (Vec::new(), Vec::new());
    let mut stages: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let mut traffic: [Vec<u64>; 3] = Default::default();
    for k in 0..frames.max(1) {
        let frame = if cpvv {
            (1 + k as u32) % s.frames.max(1)
        } else {
            0
        };
        r.render_into(frame, &mut f);
        refl.push(f.stats.forward().timings.reflection_update);
        total.push(f.stats.forward().timings.total);
        for (name, t) in f.stats.timings() {
            stages.entry(name.to_string()).or_default().push(t);
        }
        if let Some(g) = f.stats.forward().counters.gpu {
            let t = g.traffic;
            for (v, x) in traffic
                .iter_mut()
                .zip([t.submissions, t.upload_bytes, t.readback_bytes])
            {
                v.push(x);
            }
        }
    }
    let median = |v: &mut Vec<u64>| {
        v.sort_unstable();
        v[v.len() / 2]
    };
    let frame = crate::compare::Timing::of(&total);
    Ok(ForwardBench {
        scene: s.name.clone(),
        device,
        width,
        height,
        target_vertices: match setting {
            ForwardSetting::Vertices(n) => n,
            ForwardSetting::ErrorRule(_) | ForwardSetting::Level(_) => 0,
        },
        base_level: level,
        target_px: s.tessellation.error_target(),
        vertices: r.mesh.vertex_count(),
        cpvv,
        frames: frames.max(1),
        outputs,
        reflection_update: crate::compare::Timing::of(&refl),
        stage_medians_ms: stages
            .iter()
            .map(|(name, v)| (name.clone(), 1e3 * crate::compare::Timing::of(v).median_s))
            .collect(),
        frame,
        fps_median: 1.0 / frame.median_s,
        gpu_traffic: (!traffic[0].is_empty()).then(|| traffic.each_mut().map(median)),
    })
}

/// One `catoptric bench reference` measurement.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceBench {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub triangles: u64,
    /// The one-off build: the static part's BVH.
    pub bvh_build_s: f64,
    /// Per frame: the moving part's BVH rebuilt (0 when nothing moves).
    pub bvh_update: crate::compare::Timing,
    pub trace: crate::compare::Timing,
    /// Per frame: update + trace.
    pub frame: crate::compare::Timing,
    pub rays_per_frame: u64,
    pub rays_per_s_median: f64,
}

/// Rays/s and frame time of the reference (one ray per pixel centre) on `scene` at
/// `width × height`: `repeats` timed frames of frame 0, each with the update of the BVH's
/// moving part that a frame of the scene needs.
pub fn bench_reference(
    scene: &crate::scene::Scene,
    width: u32,
    height: u32,
    repeats: usize,
) -> ReferenceBench {
    use crate::reference::{ReferenceRenderer, TraceParams};
    let mut s = scene.clone();
    s.camera.width = width;
    s.camera.height = height;
    let mut r = ReferenceRenderer::new(&s, 0, TraceParams::default());
    let mut f = r.render(0);
    let (mut update, mut trace, mut frame) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeats.max(1) {
        r.render_into(0, &mut f);
        update.push(f.stats.trace().timings.bvh_update);
        trace.push(f.stats.trace().timings.trace);
        frame.push(f.stats.trace().timings.bvh_update + f.stats.trace().timings.trace);
    }
    let rays = f.stats.trace().counters.rays;
    let trace = crate::compare::Timing::of(&trace);
    ReferenceBench {
        scene: s.name.clone(),
        width,
        height,
        triangles: r.bvh.triangle_count() as u64,
        bvh_build_s: r.bvh.build_time_s,
        bvh_update: crate::compare::Timing::of(&update),
        trace,
        frame: crate::compare::Timing::of(&frame),
        rays_per_frame: rays,
        rays_per_s_median: rays as f64 / trace.median_s,
    }
}
