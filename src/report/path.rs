//! What accuracy costs along the scene's own camera path: every setting rendered frame after
//! frame as a real run would (the error rule following the view, CPVV's staleness, the
//! reference's moving BVH part rebuilt), each frame timed once and measured against the
//! reference of the same frame.
//!
//! Frame 0 starts the run (the forward renderer's construction refines for it, the reference
//! builds its static BVH; both one-off and reported apart) and is rendered once untimed; frames
//! `1 … n−1` are each timed once — a new view each. A scene of one frame is timed on frame 0
//! rendered again. A setting **meets** a bound only when every timed frame's p95 displacement
//! does; its cost is the median frame and the worst.

use super::{Fastest, ReportError};
use crate::compare::{path_errors, Stats};
use crate::forward::{ForwardParams, ForwardRenderer};
use crate::reference::{ReferenceRenderer, TraceParams};
use crate::scene::Scene;
use serde::Serialize;

/// What a row of the report's tables measures: the ray-traced reference, the forward
/// renderer on the CPU, or the forward renderer with its projection and visibility on the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Reference,
    Forward,
    ForwardGpu,
}

impl Method {
    /// The name the tables print (and serialise): `reference`, `forward`, `forward-gpu`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reference => "reference",
            Self::Forward => "forward",
            Self::ForwardGpu => "forward-gpu",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Median and worst of one quantity over the timed frames (s).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct PathTime {
    pub median_s: f64,
    pub worst_s: f64,
}

impl PathTime {
    pub fn of(samples: &[f64]) -> Self {
        let s = Stats::of(samples);
        Self {
            median_s: s.median,
            worst_s: s.max,
        }
    }
}

/// One setting along the path.
#[derive(Clone, Debug, Serialize)]
pub struct PathRow {
    pub method: Method,
    pub setting: String,
    /// The whole frame: forward `total` (refinement included); reference BVH update + trace.
    pub frame: PathTime,
    /// The part of the frame that forward projection replaces: forward `reflection_update`
    /// (refinement, projection, rasterisation of the mirror region); the reference's BVH update
    /// plus tracing its mirror pixels only (camera, reflected and shadow rays).
    pub mirror_part: PathTime,
    /// The error rule's refinement (forward, error rule only).
    pub refine: Option<PathTime>,
    /// Projection, refinement excluded (forward).
    pub project: Option<PathTime>,
    /// The worst timed frame's p95 displacement (px) and the largest crack share.
    pub p95_worst_px: f64,
    pub crack_fraction_worst: f64,
    /// Vertices: median over the frames (forward).
    pub vertices_median: Option<f64>,
}

/// The path study of one report.
#[derive(Clone, Debug, Serialize)]
pub struct PathStudy {
    /// The timed frames.
    pub frames: Vec<u32>,
    pub rows: Vec<PathRow>,
    /// The reference's one-off build of its static part (s).
    pub reference_build_s: f64,
    /// The fastest setting whose every frame meets each bound, by median frame.
    pub fastest: Vec<Fastest>,
    /// Reference median frame / that of the fastest forward setting meeting 0.5 px on every frame.
    pub speedup_frame_at_half_px: Option<f64>,
    /// The reference's mirror part / that setting's reflection update (medians).
    pub speedup_reflection_at_half_px: Option<f64>,
}

/// A forward setting to follow the path with.
pub struct PathSetting {
    pub scene: Scene,
    pub params: ForwardParams,
    pub setting: String,
}

/// The timed frames of a path of `frames` frames, at most `limit` of them counted from frame 0.
pub fn timed_frames(frames: u32, limit: Option<u32>) -> Vec<u32> {
    let n = limit.unwrap_or(frames).min(frames).max(1);
    if n < 2 {
        vec![0]
    } else {
        (1..n).collect()
    }
}

/// What the path's comparisons keep of a reference frame: its mirror mask and object ids
/// ([`path_errors`]), 5 bytes a pixel of the frame's 69 — a report on a path of 23 frames at
/// 320 × 240 held about 120 MiB less (2026-12-25).
struct Coverage {
    mirror: Vec<bool>,
    object: Vec<u32>,
}

/// The reference along the path: what the comparisons need of its frames, and its row.
fn reference_path(scene: &Scene, frames: &[u32]) -> (Vec<Coverage>, PathRow, f64) {
    let mut r = ReferenceRenderer::new(scene, 0, TraceParams::default());
    let mut warm = r.render(0);
    let build = warm.stats.trace().timings.bvh_build;
    let (mut whole, mut part, mut out) = (Vec::new(), Vec::new(), Vec::new());
    let mut p95_worst_px = 0.0f64;
    for &f in frames {
        r.render_into(f, &mut warm);
        let update = warm.stats.trace().timings.bvh_update;
        whole.push(update + warm.stats.trace().timings.trace);
        part.push(update + r.mirror_part_time(f, &warm.mirror));
        let d = crate::compare::displacement_px(&scene.mirror, &scene.camera_at(f), &warm);
        p95_worst_px = p95_worst_px.max(Stats::of(&crate::compare::finite_displacement(&d)).p95);
        out.push(Coverage {
            mirror: warm.mirror.clone(),
            object: warm.object.clone(),
        });
    }
    let row = PathRow {
        method: Method::Reference,
        setting: "1 ray per pixel centre; static BVH built once, moving part rebuilt per frame"
            .into(),
        frame: PathTime::of(&whole),
        mirror_part: PathTime::of(&part),
        refine: None,
        project: None,
        p95_worst_px,
        crack_fraction_worst: 0.0,
        vertices_median: None,
    };
    (out, row, build)
}

/// One forward setting along the path, each frame against the reference's.
fn forward_path(
    s: &PathSetting,
    frames: &[u32],
    reference: &[Coverage],
) -> Result<PathRow, ReportError> {
    let mut r = ForwardRenderer::new(&s.scene, s.params)?;
    let mut f = r.render(0);
    let mut t = [(); 4].map(|_| Vec::new());
    let (mut p95, mut cracks, mut vertices) = (0.0f64, 0.0f64, Vec::new());
    for (&frame, rf) in frames.iter().zip(reference) {
        r.render_into(frame, &mut f);
        let refine = f.stats.forward().timings.refine;
        t[0].push(f.stats.forward().timings.total);
        t[1].push(f.stats.forward().timings.reflection_update);
        t[2].push(f.stats.forward().timings.project - refine.unwrap_or(0.0));
        if let Some(x) = refine {
            t[3].push(x);
        }
        vertices.push(f.stats.forward().counters.vertices as f64);
        let cam = s.scene.camera_at(frame);
        let (frame_p95, frame_cracks) =
            path_errors(&s.scene.mirror, &cam, &f, (&rf.mirror, &rf.object));
        p95 = p95.max(frame_p95);
        cracks = cracks.max(frame_cracks);
    }
    Ok(PathRow {
        method: Method::Forward,
        setting: s.setting.clone(),
        frame: PathTime::of(&t[0]),
        mirror_part: PathTime::of(&t[1]),
        project: Some(PathTime::of(&t[2])),
        refine: (!t[3].is_empty()).then(|| PathTime::of(&t[3])),
        p95_worst_px: p95,
        crack_fraction_worst: cracks,
        vertices_median: Some(Stats::of(&vertices).median),
    })
}

/// Follows the path of `scene` (`limit`: at most that many frames from frame 0) with the
/// reference and each of `settings`; `progress` is told each setting.
pub fn measure_path(
    scene: &Scene,
    settings: &[PathSetting],
    limit: Option<u32>,
    progress: &dyn Fn(&str),
) -> Result<PathStudy, ReportError> {
    let frames = timed_frames(scene.frames, limit);
    progress("camera path: reference");
    let (reference, ref_row, reference_build_s) = reference_path(scene, &frames);
    let mut rows = vec![ref_row];
    for s in settings {
        progress(&format!("camera path: {}", s.setting));
        rows.push(forward_path(s, &frames, &reference)?);
    }
    let fastest = [1.0, 0.5, 0.25]
        .iter()
        .map(|&b| {
            let best = fastest_meeting(&rows, b, None);
            Fastest {
                bound_px: b,
                setting: best.map(|h| format!("{}: {}", h.method.name(), h.setting)),
                frame_time_ms: best.map(|h| 1e3 * h.frame.median_s),
            }
        })
        .collect();
    let half = fastest_meeting(&rows, 0.5, Some(Method::Forward));
    let (whole, part) = (rows[0].frame.median_s, rows[0].mirror_part.median_s);
    Ok(PathStudy {
        speedup_frame_at_half_px: half.map(|h| whole / h.frame.median_s),
        speedup_reflection_at_half_px: half.map(|h| part / h.mirror_part.median_s),
        frames,
        rows,
        reference_build_s,
        fastest,
    })
}

/// The row with the lowest median frame among those whose every frame meets `bound` (of
/// `method` only, when given).
fn fastest_meeting(rows: &[PathRow], bound: f64, method: Option<Method>) -> Option<&PathRow> {
    rows.iter()
        .filter(|r| r.p95_worst_px <= bound && method.is_none_or(|m| r.method == m))
        .min_by(|a, b| a.frame.median_s.total_cmp(&b.frame.median_s))
}

impl PathStudy {
    /// The headline in one paragraph (markdown), for the top of the report.
    pub fn summary(&self) -> String {
        let half = self.fastest.iter().find(|f| f.bound_px == 0.5);
        let fastest = match half.and_then(|f| f.setting.as_deref().zip(f.frame_time_ms)) {
            Some((name, ms)) => format!("{name} ({ms:.2} ms median frame)"),
            None => "none of the measured settings".into(),
        };
        let ratios = match (self.speedup_frame_at_half_px, self.speedup_reflection_at_half_px) {
            (Some(a), Some(b)) => format!(
                "reference / forward time **{a:.2}×** for the whole frame, **{b:.2}×** for the mirror part (above 1: forward is faster)"
            ),
            _ => "no forward setting keeps it on every frame".into(),
        };
        format!(
            "**Headline** (along the camera path, {} frames, every frame at p95 ≤ 0.5 px): fastest {fastest}; {ratios}. Details under “What accuracy costs in time, along the camera path”.\n\n",
            self.frames.len()
        )
    }

    /// The report's section (markdown).
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let frames = match (self.frames.first(), self.frames.last()) {
            (Some(a), Some(b)) if a != b => format!("Frames {a}–{b} of the scene's camera path"),
            _ => "Frame 0 (the scene has no path)".into(),
        };
        let _ = writeln!(s, "## What accuracy costs in time, along the camera path\n\nThe headline. {frames}, each a new view, each timed once (ms, median / worst frame): every frame pays what a real run pays — the error rule's refinement for the new view, CPVV's staleness, the reference's BVH update for what moves. **Frame**: forward, the whole frame; reference, its BVH update and trace. **Mirror part**: forward, the reflection update (refinement, projection and rasterisation of the mirror region); reference, its BVH update and the mirror pixels' camera, reflected and shadow rays — the work forward projection replaces. The reference's static BVH is built once per scene ({:.2} ms, in no frame). A setting meets a bound only when every frame does; p95 and cracks are the worst frame's.\n", 1e3 * self.reference_build_s);
        let _ = writeln!(s, "| method | setting | worst p95 (px) | worst cracks | vertices | frame (ms) | mirror part (ms) | refine (ms) | project (ms) |\n|---|---|---|---|---|---|---|---|---|");
        let t = |p: &PathTime| format!("{:.2} / {:.2}", 1e3 * p.median_s, 1e3 * p.worst_s);
        for r in &self.rows {
            let _ = writeln!(
                s,
                "| {} | {} | {:.4} | {:.2} % | {} | {} | {} | {} | {} |",
                r.method.name(),
                r.setting,
                r.p95_worst_px,
                100.0 * r.crack_fraction_worst,
                r.vertices_median.map_or("—".into(), |v| format!("{v:.0}")),
                t(&r.frame),
                t(&r.mirror_part),
                r.refine.as_ref().map_or("—".into(), t),
                r.project.as_ref().map_or("—".into(), t),
            );
        }
        s.push('\n');
        for f in &self.fastest {
            let _ = writeln!(
                s,
                "- fastest with p95 ≤ {} px on every frame (median frame): {}",
                f.bound_px,
                f.describe()
            );
        }
        let _ = match (self.speedup_frame_at_half_px, self.speedup_reflection_at_half_px) {
            (Some(a), Some(b)) => writeln!(s, "- along the path at p95 ≤ 0.5 px, reference time / forward time (above 1: forward is faster): whole frame **{a:.2}×**, mirror part **{b:.2}×**\n"),
            _ => writeln!(s, "- no forward setting kept p95 ≤ 0.5 px on every frame of the path\n"),
        };
        s
    }
}
