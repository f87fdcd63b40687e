//! The accuracy report: what forward projection gets right, where it fails, and what accuracy
//! costs in time, for one scene — `reports/<scene>/index.html`, `report.md`, `metrics.json`, CSV
//! tables, renders side by side, error heatmaps with a colour scale, and plots.
//!
//! Every figure comes from one run: the reference at the first frame (one ray per pixel centre,
//! and `spp` stratified samples for the image), the forward renderer at the scene's settings and
//! at each tessellation level of the sweep, both occlusion modes, and CPVV over the camera path.
//! Timings are medians with 95 % intervals over `repeats`; everything else is deterministic.

mod analyze;
mod figures;
pub mod images;
pub mod mitsuba;
pub mod path;
pub mod plots;
pub mod slurm;
pub mod stability_page;
pub mod sweep;
mod write;

use crate::compare::{
    check_expect, compare_frames, compare_vertices, exact_images, exact_solver, ErrorImages,
    FrameComparison, Stats, Timing, Verdict, VertexComparison,
};
use crate::forward::{ForwardParams, ForwardRenderer, Occlusion};
use crate::frame::Frame;
use crate::reference::{render_reference, ReferenceRenderer, TraceParams};
use crate::scene::Scene;
use crate::tessellate::TessellateError;
pub use analyze::analyze;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What a report run does.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    pub out_dir: PathBuf,
    /// Timed repeats per measured setting.
    pub repeats: usize,
    /// Base tessellation levels of the sweep.
    pub levels: Vec<u32>,
    /// The error rule's `target_px` values measured beside the sweep, from each of
    /// [`ReportOptions::error_levels`].
    pub targets: Vec<f64>,
    /// The base levels the error rule's rows start from (`None`: the scene's own and, where it
    /// is lower, the sweep's coarsest — a coarser lattice that refinement follows with fewer
    /// vertices, at the risk of missing a feature that no lattice sample sees).
    pub error_levels: Option<Vec<u32>>,
    /// Reference samples per pixel for the image.
    pub spp: u32,
    /// Frames of the camera path for the CPVV study (default: the scene's, at most 24).
    pub cpvv_frames: Option<u32>,
    /// A directory with `scripts/mitsuba_check.py`'s `summary.json` to include (default: the
    /// script's own `OUT/<scene>/mitsuba/` when it holds one).
    pub mitsuba: Option<PathBuf>,
    /// Whether the table gains GPU rows (`Auto`: when an adapter exists).
    pub device: crate::gpu::Device,
    /// Frames of the camera path that the headline times (default: the whole path).
    pub path_frames: Option<u32>,
}

impl ReportOptions {
    pub fn new(out_dir: PathBuf) -> Self {
        Self {
            out_dir,
            repeats: 5,
            levels: vec![2, 4, 8, 16, 32, 64],
            targets: vec![0.5, 0.25, 0.1],
            error_levels: None,
            spp: 4,
            cpvv_frames: None,
            mitsuba: None,
            device: crate::gpu::Device::Auto,
            path_frames: None,
        }
    }
}

/// One forward setting of the tessellation sweep.
#[derive(Clone, Debug, Serialize)]
pub struct LevelRow {
    pub base_level: u32,
    /// The error rule's target (px); `None` for the distance rule.
    pub target_px: Option<f64>,
    pub vertices: u64,
    pub triangles_drawn: u64,
    pub displacement_px: Stats,
    pub crack_fraction: f64,
    pub object_mismatch_fraction: f64,
    pub frame_time: Timing,
    pub reflection_time: Timing,
}

/// One frame of the CPVV study.
#[derive(Clone, Debug, Serialize)]
pub struct CpvvRow {
    pub frame: u32,
    pub vertices: usize,
    pub projected: usize,
    pub projected_share: f64,
    /// Displacement (px) of vertices not re-projected this frame: their stale R against their
    /// exact image for the current camera.
    pub stale_displacement_px: Stats,
    pub crack_fraction_cpvv: f64,
    pub crack_fraction_full: f64,
    pub displacement_p95_cpvv: f64,
    pub displacement_p95_full: f64,
    pub project_time_cpvv_s: f64,
    pub project_time_full_s: f64,
    pub frame_time_cpvv_s: f64,
    pub frame_time_full_s: f64,
}

/// One row of the headline table.
#[derive(Clone, Debug, Serialize)]
pub struct HeadlineRow {
    pub method: path::Method,
    pub setting: String,
    /// The setting in a few characters (the Pareto plot's point labels).
    pub label: String,
    pub displacement_px_p95: f64,
    pub frame_time: Timing,
    /// Projection + rasterisation of the mirror region (forward only).
    pub reflection_time: Option<Timing>,
}

/// The fastest setting meeting an error bound.
#[derive(Clone, Debug, Serialize)]
pub struct Fastest {
    pub bound_px: f64,
    pub setting: Option<String>,
    pub frame_time_ms: Option<f64>,
}

impl Fastest {
    /// "setting — t ms", or that none met the bound.
    pub fn describe(&self) -> String {
        match (&self.setting, self.frame_time_ms) {
            (Some(n), Some(t)) => format!("{n} — {t:.2} ms"),
            _ => "none of the measured settings".into(),
        }
    }
}

/// Deterministic part of the report (identical across runs and thread counts).
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    pub scene: String,
    pub resolution: [u32; 2],
    pub frames: u32,
    pub effects_simulated: Vec<&'static str>,
    pub virtual_vertices: usize,
    pub cpvv_vertices: usize,
    pub main: FrameComparison,
    pub painter: FrameComparison,
    pub reference_self_displacement_px: Stats,
    pub vertices: VertexComparison,
    /// The same check with the f32 strategy.
    pub vertices_f32: VertexComparison,
    /// Share of the f32 strategy's vertices re-solved in f64.
    pub f32_fallback_share: f64,
    pub verdicts: Vec<Verdict>,
    /// Fitted exponent k of mean displacement ∝ h^k (h = 1 / base level).
    pub tessellation_rate_k: f64,
    pub levels: Vec<LevelMetrics>,
    pub cpvv: Vec<CpvvMetrics>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LevelMetrics {
    pub base_level: u32,
    pub vertices: u64,
    pub displacement_px: Stats,
    pub crack_fraction: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct CpvvMetrics {
    pub frame: u32,
    pub projected: usize,
    pub stale_displacement_px: Stats,
    pub displacement_p95_cpvv: f64,
    pub crack_fraction_cpvv: f64,
}

/// Everything the report shows.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub metrics: Metrics,
    pub levels: Vec<LevelRow>,
    /// The error rule at each of `ReportOptions::targets`.
    pub error_rule: Vec<LevelRow>,
    pub cpvv: Vec<CpvvRow>,
    pub headline: Vec<HeadlineRow>,
    pub fastest: Vec<Fastest>,
    pub reference_time: Timing,
    pub reference_spp_time: Timing,
    pub reference_spp: u32,
    pub bvh_build_s: f64,
    pub rays_per_s: f64,
    /// Reference frame time / forward frame time of the fastest forward setting with p95 ≤ 0.5 px.
    pub speedup_frame_at_half_px: Option<f64>,
    /// Same, against the forward reflection update alone.
    pub speedup_reflection_at_half_px: Option<f64>,
    pub threads: usize,
    /// How the solvers' condition estimate tracked the observed error in the stability suite
    /// (written beside the report by [`run`]; empty from [`analyze`] alone).
    pub stability_tracking: Vec<crate::stability::Tracking>,
    /// The GPU rows' adapter ("gpu: name (backend, type)"), or why they were skipped.
    pub gpu: String,
    /// Every setting along the camera path: the headline's timings.
    pub path: path::PathStudy,
    /// Sweep levels left out because their mesh would exceed the scene's vertex cap
    /// ([`fitting_levels`]).
    pub left_out_levels: Vec<u32>,
    /// The Mitsuba 3 cross-check shown in the report, when there is one.
    #[serde(skip)]
    pub mitsuba: Option<mitsuba::MitsubaCheck>,
    #[serde(skip)]
    pub frames: Option<(Frame, Frame, Frame, ErrorImages)>,
}

/// Errors of a report run.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Tessellate(#[from] TessellateError),
    #[error(transparent)]
    Forward(#[from] crate::forward::ForwardError),
    #[error(transparent)]
    Mitsuba(#[from] mitsuba::MitsubaError),
    #[error(transparent)]
    OverBudget(#[from] crate::limits::OverBudget),
    #[error(transparent)]
    Locked(#[from] crate::files::LockError),
    #[error("cannot write the report into {dir}")]
    Io {
        dir: String,
        #[source]
        source: std::io::Error,
    },
}

fn forward_params(occlusion: Occlusion, cpvv: bool) -> ForwardParams {
    ForwardParams {
        occlusion,
        cpvv: Some(cpvv),
        ..Default::default()
    }
}

/// Frame 0 rendered `repeats` times (after one warm-up frame) by one forward renderer with full
/// projection, into one reused frame buffer: the frame, the timings of the whole frame and of
/// the reflection update, and the renderer (its reflection points are frame 0's). Tessellation
/// is preprocessing (paper §3.1) and not timed.
fn timed_forward<'a>(
    scene: &'a Scene,
    params: ForwardParams,
    repeats: usize,
) -> Result<(Frame, Timing, Timing, ForwardRenderer<'a>), crate::forward::ForwardError> {
    let mut total = Vec::new();
    let mut refl = Vec::new();
    let mut r = ForwardRenderer::new(scene, params)?;
    let mut f = r.render(0);
    for _ in 0..repeats.max(1) {
        r.render_into(0, &mut f);
        total.push(f.stats.forward().timings.total);
        refl.push(f.stats.forward().timings.reflection_update);
    }
    Ok((f, Timing::of(&total), Timing::of(&refl), r))
}

/// The reference's per-frame time: the update of its BVH's moving part (0 when nothing moves)
/// and the trace; the static part's one-off build is not a frame's.
fn reference_frame_time(f: &Frame) -> f64 {
    f.stats.trace().timings.bvh_update + f.stats.trace().timings.trace
}

/// Least-squares slope of `ln y` against `ln x`.
pub fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = p.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// The forward settings that the report follows the camera path with: the scene's (CPVV off,
/// and on when the scene has a path), each base level of the sweep and each error-rule setting
/// (exact occlusion, CPVV off).
fn path_settings(scene: &Scene, opts: &ReportOptions) -> Vec<path::PathSetting> {
    let own = scene.tessellation.base_level;
    let setting = |s: &Scene, cpvv: bool, what: String| path::PathSetting {
        scene: s.clone(),
        params: forward_params(Occlusion::Exact, cpvv),
        setting: what,
    };
    let mut out = vec![setting(
        scene,
        false,
        format!("scene settings (base level {own}), CPVV off"),
    )];
    if scene.frames > 1 {
        out.push(setting(
            scene,
            true,
            format!(
                "scene settings, CPVV on (refresh every {})",
                scene.cpvv.refresh_every
            ),
        ));
    }
    for &level in &opts.levels {
        out.push(setting(
            &scene.with_base_level(level),
            false,
            format!("base level {level}, CPVV off"),
        ));
    }
    for s in error_rule_scenes(scene, opts) {
        let t = &s.tessellation;
        let what = format!(
            "error rule, target {} px (from base level {}), CPVV off",
            t.target_px, t.base_level
        );
        out.push(setting(&s, false, what));
    }
    out
}

/// The error rule's settings that the report measures: each of `opts.targets` from each base
/// level of [`ReportOptions::error_levels`] (the scene's own first).
pub fn error_rule_scenes(scene: &Scene, opts: &ReportOptions) -> Vec<Scene> {
    let own = scene.tessellation.base_level;
    let levels = opts.error_levels.clone().unwrap_or_else(|| {
        let coarsest = opts.levels.iter().copied().min().unwrap_or(own);
        if coarsest < own {
            vec![own, coarsest]
        } else {
            vec![own]
        }
    });
    levels
        .iter()
        .flat_map(|&level| {
            opts.targets.iter().map(move |&t| {
                let s = if level == own {
                    scene.clone()
                } else {
                    scene.with_base_level(level)
                };
                s.with_error_rule(t)
            })
        })
        .collect()
}

/// `opts` with the sweep levels whose mesh fits the scene's vertex cap and, with the frames,
/// the memory budget; and those left out (a 4 096-triangle mesh at level 64 is 8 million
/// vertices: the sweep stops where the scene itself would be refused). All of them are kept
/// if fewer than two fit, so that the refusal says why.
pub fn fitting_levels(scene: &Scene, opts: &ReportOptions) -> (ReportOptions, Vec<u32>) {
    let sized = Sized::of(scene, opts);
    (sized.opts, sized.left_out)
}

/// What the report on `scene` holds at its largest ([`crate::limits`]): its frames, and the
/// larger of the two forward renderers at the scene's own tessellation that the per-vertex
/// check keeps side by side (f64 and f32) and the one renderer of its largest level.
pub fn footprint(scene: &Scene, opts: &ReportOptions) -> crate::limits::Footprint {
    Sized::of(scene, opts).footprint
}

/// The report's levels and memory, each forward mesh sized once (under the error rule each
/// size is a trial refinement: [`crate::limits::mesh_size`]).
struct Sized {
    opts: ReportOptions,
    left_out: Vec<u32>,
    footprint: crate::limits::Footprint,
}

impl Sized {
    fn of(scene: &Scene, opts: &ReportOptions) -> Self {
        let path = 0..opts
            .path_frames
            .unwrap_or(scene.frames)
            .clamp(1, scene.frames.max(1));
        let mesh = |s: &Scene| crate::limits::mesh_size(s, path.clone());
        let cap = scene.tessellation.vertex_cap;
        let (mut fit, mut over, mut meshes) = (Vec::new(), Vec::new(), Vec::new());
        for &level in &opts.levels {
            let s = scene.with_base_level(level);
            // A lattice past what the budget holds is sized without a trial (`mesh_size`).
            let size = mesh(&s);
            if crate::tessellate::vertex_estimate(&s) <= cap
                && held(scene, [size]).bytes() <= crate::limits::budget()
            {
                fit.push(level);
                meshes.push(size);
            } else {
                over.push((level, size));
            }
        }
        if fit.len() < 2 {
            fit.extend(over.iter().map(|o| o.0));
            fit.sort_unstable();
            meshes.extend(over.drain(..).map(|o| o.1));
        }
        let opts = ReportOptions {
            levels: fit,
            ..opts.clone()
        };
        let own = mesh(scene);
        meshes.extend(error_rule_scenes(scene, &opts).iter().map(mesh));
        meshes.push(crate::tessellate::MeshSize {
            vertices: own.vertices.saturating_mul(2),
            triangles: own.triangles.saturating_mul(2),
            ..own
        });
        Self {
            footprint: held(scene, meshes),
            left_out: over.into_iter().map(|o| o.0).collect(),
            opts,
        }
    }
}

/// The report's frames and its own share with the largest forward renderer of `meshes`.
fn held(
    scene: &Scene,
    meshes: impl IntoIterator<Item = crate::tessellate::MeshSize>,
) -> crate::limits::Footprint {
    crate::limits::harness_footprint(scene, crate::limits::PixelCost::Report, meshes)
}

/// Runs the report and writes it into `opts.out_dir` (see the module docs); returns the report
/// and the path of `index.html`. A report above the memory budget is refused before any work.
pub fn run(
    scene: &Scene,
    opts: &ReportOptions,
    progress: &dyn Fn(&str),
) -> Result<(Report, PathBuf), ReportError> {
    // The GPU rows' probe loads the driver; done first, so that the estimate counts it.
    if opts.device != crate::gpu::Device::Cpu {
        let _ = opts.device.resolve();
    }
    let sized = Sized::of(scene, opts);
    sized
        .footprint
        .check(&format!("the report on {}", scene.name))?;
    let (opts, left_out) = (&sized.opts, sized.left_out);
    // The Mitsuba check is read first: a bad --mitsuba directory fails before any measurement.
    let mitsuba = match &opts.mitsuba {
        Some(dir) => Some(mitsuba::MitsubaCheck::load(dir)?),
        None => mitsuba::MitsubaCheck::load(&opts.out_dir.join("mitsuba")).ok(),
    };
    // One run writes a report folder at a time: a second one is refused before it measures.
    let _lock = crate::files::FolderLock::take(&opts.out_dir)?;
    let mut report = analyze(scene, opts, progress)?;
    report.mitsuba = mitsuba;
    report.left_out_levels = left_out;
    // The solvers' stability suite (scene-independent, < 1 s) beside the report, so that its
    // link always resolves.
    progress("stability suite");
    let stability = crate::stability::run();
    let stability_dir = opts.out_dir.join("stability");
    stability_page::write(&stability_dir, &stability).map_err(|e| ReportError::Io {
        dir: stability_dir.display().to_string(),
        source: e,
    })?;
    report.stability_tracking = stability.tracking;
    progress("writing");
    let index =
        write::write_report(scene, &report, &opts.out_dir).map_err(|e| ReportError::Io {
            dir: opts.out_dir.display().to_string(),
            source: e,
        })?;
    Ok((report, index))
}

/// The one-screen terminal summary.
pub fn summary(report: &Report, index: &Path) -> String {
    let m = &report.metrics;
    let mut s = String::new();
    s += &format!(
        "catoptric report — {} ({} × {} px, {} threads)\n",
        m.scene, m.resolution[0], m.resolution[1], report.threads
    );
    s += &format!(
        "  displacement error (px)  median {:.3}  p95 {:.3}  p99 {:.3}  max {:.3}\n",
        m.main.displacement_px.median,
        m.main.displacement_px.p95,
        m.main.displacement_px.p99,
        m.main.displacement_px.max
    );
    s += &format!(
        "  cracks {:.2} %  spurious {:.2} %  object mismatch {:.2} %  PSNR {:.1} dB  SSIM {:.3}  FLIP {:.4}\n",
        100.0 * m.main.crack_fraction,
        100.0 * m.main.spurious_fraction,
        100.0 * m.main.object_mismatch_fraction,
        m.main.psnr_image_db,
        m.main.ssim_image,
        m.main.flip_image_mean
    );
    s += &format!(
        "  colour within 0.01 on {:.2} % of mirror pixels; geometry right, colour off: {} ({} by the single-bounce rule)\n",
        100.0 * m.main.colour_agree_fraction,
        m.main.colour_only,
        m.main.colour_only_second_bounce
    );
    s += &format!(
        "  tessellation rate: mean displacement ∝ h^{:.2}\n",
        m.tessellation_rate_k
    );
    let p = &report.path;
    s += &format!(
        "  along the camera path ({} timed frames; median / worst frame, p95 of the worst frame):\n",
        p.frames.len()
    );
    for r in &p.rows {
        s += &format!(
            "    {:<11} {:<62} p95 {:>8.3} px  {:>8.2} / {:>8.2} ms\n",
            r.method.name(),
            r.setting,
            r.p95_worst_px,
            1e3 * r.frame.median_s,
            1e3 * r.frame.worst_s
        );
    }
    for f in &p.fastest {
        s += &format!(
            "  along the path, fastest at p95 ≤ {} px on every frame: {}\n",
            f.bound_px,
            f.describe()
        );
    }
    if let (Some(a), Some(b)) = (p.speedup_frame_at_half_px, p.speedup_reflection_at_half_px) {
        s += &format!("  along the path at p95 ≤ 0.5 px, reference / forward: frame {a:.2}×, mirror part {b:.2}×\n");
    }
    s += &format!(
        "  still frame (frame 0 repeated; GPU rows: {}):\n",
        report.gpu
    );
    for h in &report.headline {
        s += &format!(
            "    {:<11} {:<62} p95 {:>8.3} px  {:>8.2} ms\n",
            h.method,
            h.setting,
            h.displacement_px_p95,
            1e3 * h.frame_time.median_s
        );
    }
    for f in &report.fastest {
        s += &format!(
            "  still frame, fastest at p95 ≤ {} px: {}\n",
            f.bound_px,
            f.describe()
        );
    }
    for v in &m.verdicts {
        s += &format!(
            "  expect {:<30} {} {:.4} (bound {})\n",
            v.name,
            if v.pass { "PASS" } else { "FAIL" },
            v.measured,
            v.bound
        );
    }
    s += &format!("  report: {}\n", index.display());
    s
}
