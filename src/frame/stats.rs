//! What a frame measured, typed: the forward renderer's stage times and counts
//! ([`ForwardStats`]) or the ray tracer's ([`TraceStats`]). `frame.json` writes them as two maps,
//! `timings_s` (seconds) and `counters`, keyed by the field names below, sorted; a stage that did
//! not run (a GPU pass on the CPU, the refinement under the distance rule) has no key.

use std::collections::BTreeMap;

/// A frame's statistics: none yet, a forward frame's, or a traced frame's.
// One per frame, kept in place from frame to frame: its 432 bytes are not worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, Default, PartialEq)]
pub enum FrameStats {
    #[default]
    None,
    Forward(ForwardStats),
    Trace(TraceStats),
}

impl FrameStats {
    /// The forward renderer's statistics.
    ///
    /// # Panics
    /// If the frame was not rendered by the forward renderer.
    pub fn forward(&self) -> &ForwardStats {
        match self {
            FrameStats::Forward(s) => s,
            other => panic!("not a forward frame's statistics: {other:?}"),
        }
    }

    /// The ray tracer's statistics.
    ///
    /// # Panics
    /// If the frame was not rendered by the ray tracer.
    pub fn trace(&self) -> &TraceStats {
        match self {
            FrameStats::Trace(s) => s,
            other => panic!("not a traced frame's statistics: {other:?}"),
        }
    }

    /// `frame.json`'s `timings_s`: every stage that ran, by name (seconds).
    pub fn timings(&self) -> BTreeMap<&'static str, f64> {
        present(match self {
            FrameStats::None => Vec::new(),
            FrameStats::Forward(s) => s.timings.entries(),
            FrameStats::Trace(s) => s.timings.entries(),
        })
    }

    /// `frame.json`'s `counters`: every count kept, by name.
    pub fn counters(&self) -> BTreeMap<&'static str, u64> {
        present(match self {
            FrameStats::None => Vec::new(),
            FrameStats::Forward(s) => s.counters.entries(),
            FrameStats::Trace(s) => s.counters.entries(),
        })
    }
}

/// The entries that are there, sorted by name.
fn present<T>(entries: Vec<(&'static str, Option<T>)>) -> BTreeMap<&'static str, T> {
    entries
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
}

/// A forward frame's stage times and counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForwardStats {
    pub timings: ForwardTimings,
    pub counters: ForwardCounters,
}

/// A forward frame's stage times (seconds). Stage 1 is `project` (with the refinement's solves),
/// stage 2 `direct` (= `direct_geometry` + `direct_visibility` + `mirror_probe`), stage 3
/// `raster` (= `reflected_geometry` + `reflected_visibility`), stage 4 `shade`;
/// `reflection_update` = `project` + `raster`, the work that follows the view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForwardTimings {
    pub direct: f64,
    pub direct_geometry: f64,
    pub direct_visibility: f64,
    /// The direct view's visibility pass measured on the GPU (timestamps).
    pub direct_visibility_gpu: Option<f64>,
    pub mirror_probe: f64,
    pub project: f64,
    /// The projection kernel measured on the GPU (timestamps).
    pub project_gpu: Option<f64>,
    /// The GPU projection's read-back.
    pub project_readback: Option<f64>,
    pub raster: f64,
    pub reflected_geometry: f64,
    pub reflected_visibility: f64,
    /// The reflection's visibility pass measured on the GPU (timestamps).
    pub reflected_visibility_gpu: Option<f64>,
    pub reflection_update: f64,
    /// The error rule's refinement (part of `project`).
    pub refine: Option<f64>,
    pub shade: f64,
    /// The real-time RGB pass's set-up (part of `shade`).
    pub shade_prepare: Option<f64>,
    /// The shadow rays' BVH updated for the frame (part of `shade`).
    pub shadow_bvh_update: Option<f64>,
    pub total: f64,
}

impl ForwardTimings {
    /// Every stage by its `frame.json` name (`None`: it did not run).
    pub fn entries(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("direct", Some(self.direct)),
            ("direct_geometry", Some(self.direct_geometry)),
            ("direct_visibility", Some(self.direct_visibility)),
            ("direct_visibility_gpu", self.direct_visibility_gpu),
            ("mirror_probe", Some(self.mirror_probe)),
            ("project", Some(self.project)),
            ("project_gpu", self.project_gpu),
            ("project_readback", self.project_readback),
            ("raster", Some(self.raster)),
            ("reflected_geometry", Some(self.reflected_geometry)),
            ("reflected_visibility", Some(self.reflected_visibility)),
            ("reflected_visibility_gpu", self.reflected_visibility_gpu),
            ("reflection_update", Some(self.reflection_update)),
            ("refine", self.refine),
            ("shade", Some(self.shade)),
            ("shade_prepare", self.shade_prepare),
            ("shadow_bvh_update", self.shadow_bvh_update),
            ("total", Some(self.total)),
        ]
    }
}

/// A forward frame's counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForwardCounters {
    /// Triangles of the direct view set up for drawing.
    pub direct_triangles: u64,
    /// Pixels of the window where the mirror can be seen.
    pub mirror_window_pixels: u64,
    /// Rim and contour points solved to cut the reflected triangles.
    pub outline_points_solved: u64,
    pub shadow_rays: u64,
    pub triangles_cut_at_contour: u64,
    pub triangles_drawn: u64,
    pub triangles_dropped_branch: u64,
    pub triangles_dropped_not_visible: u64,
    /// Vertices of the virtual mesh.
    pub vertices: u64,
    pub vertices_degenerate: u64,
    /// Vertices solved in f32 whose answer was re-solved in f64 (`--precision f32` only).
    pub vertices_f64_fallback: Option<u64>,
    pub vertices_not_visible: u64,
    /// Vertices (and particle corners) projected this frame.
    pub vertices_projected: u64,
    /// Vertices whose predicted image error exceeds the reliability threshold.
    pub vertices_unreliable: u64,
    /// The error rule's refinement (`None` under the distance rule).
    pub refine: Option<RefineCounters>,
    /// The GPU path's counts (`None` on the CPU).
    pub gpu: Option<GpuCounters>,
}

/// What the error rule's refinement did in a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefineCounters {
    /// 1 when the mesh was adapted to this frame's view.
    pub refreshed: u64,
    pub passes: u64,
    pub solves: u64,
    /// Tests settled without a solve (no image at the corners nor, surely, at the point).
    pub tests_unseen: u64,
    pub vertices_added: u64,
    /// 1 when the refinement stopped at its vertex cap.
    pub capped: u64,
    pub edges_failing_at_stop: u64,
}

/// What the GPU path handed back to the CPU in a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpuCounters {
    pub raster_failures: u64,
    /// Vertices the kernel did not settle, by cause, in [`crate::gpu::Unsettled::NAMES`] order.
    pub unsettled: [u64; 5],
    /// What crossed between host and GPU in the frame ([`crate::gpu::Traffic`]).
    pub traffic: crate::gpu::Traffic,
}

impl GpuCounters {
    /// Vertices the CPU solved instead (every unsettled one).
    pub fn vertices_cpu_fallback(&self) -> u64 {
        self.unsettled.iter().sum()
    }
}

impl ForwardCounters {
    /// Every count by its `frame.json` name (`None`: not kept in this frame).
    pub fn entries(&self) -> Vec<(&'static str, Option<u64>)> {
        let r = self.refine;
        let g = self.gpu;
        let mut out = vec![
            ("direct_triangles", Some(self.direct_triangles)),
            ("gpu_raster_failures", g.map(|g| g.raster_failures)),
            ("gpu_readback_bytes", g.map(|g| g.traffic.readback_bytes)),
            ("gpu_submissions", g.map(|g| g.traffic.submissions)),
            ("gpu_upload_bytes", g.map(|g| g.traffic.upload_bytes)),
            (
                "gpu_vertices_cpu_fallback",
                g.map(|g| g.vertices_cpu_fallback()),
            ),
            ("mirror_window_pixels", Some(self.mirror_window_pixels)),
            ("outline_points_solved", Some(self.outline_points_solved)),
            ("refine_capped", r.map(|r| r.capped)),
            (
                "refine_edges_failing_at_stop",
                r.map(|r| r.edges_failing_at_stop),
            ),
            ("refine_passes", r.map(|r| r.passes)),
            ("refine_refreshed", r.map(|r| r.refreshed)),
            ("refine_solves", r.map(|r| r.solves)),
            ("refine_tests_unseen", r.map(|r| r.tests_unseen)),
            ("refine_vertices_added", r.map(|r| r.vertices_added)),
            ("shadow_rays", Some(self.shadow_rays)),
            (
                "triangles_cut_at_contour",
                Some(self.triangles_cut_at_contour),
            ),
            ("triangles_drawn", Some(self.triangles_drawn)),
            (
                "triangles_dropped_branch",
                Some(self.triangles_dropped_branch),
            ),
            (
                "triangles_dropped_not_visible",
                Some(self.triangles_dropped_not_visible),
            ),
            ("vertices", Some(self.vertices)),
            ("vertices_degenerate", Some(self.vertices_degenerate)),
            ("vertices_f64_fallback", self.vertices_f64_fallback),
            ("vertices_not_visible", Some(self.vertices_not_visible)),
            ("vertices_projected", Some(self.vertices_projected)),
            ("vertices_unreliable", Some(self.vertices_unreliable)),
        ];
        const UNSETTLED: [&str; 5] = [
            "gpu_unsettled_inside_body",
            "gpu_unsettled_no_seed",
            "gpu_unsettled_not_converged",
            "gpu_unsettled_wrong_face",
            "gpu_unsettled_unsupported",
        ];
        out.extend(
            UNSETTLED
                .iter()
                .enumerate()
                .map(|(k, &name)| (name, g.map(|g| g.unsettled[k]))),
        );
        out
    }
}

/// A traced frame's statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceStats {
    pub timings: TraceTimings,
    pub counters: TraceCounters,
}

/// A traced frame's times (seconds): the frame is `bvh_update` + `trace`; `bvh_build` is the
/// static part's one-off build, reported apart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceTimings {
    pub bvh_build: f64,
    pub bvh_update: f64,
    pub trace: f64,
}

impl TraceTimings {
    /// The frame's time: the moving part's update and the trace.
    pub fn frame(&self) -> f64 {
        self.bvh_update + self.trace
    }

    /// Every time by its `frame.json` name.
    pub fn entries(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("bvh_build", Some(self.bvh_build)),
            ("bvh_update", Some(self.bvh_update)),
            ("trace", Some(self.trace)),
        ]
    }
}

/// A traced frame's counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceCounters {
    /// Every ray traced: camera, reflected and shadow rays.
    pub rays: u64,
    /// `rays / trace`, rounded down.
    pub rays_per_s: u64,
    /// Pixels whose reflected ray met the mirror again.
    pub second_bounce: u64,
    pub shadow_rays: u64,
    /// Triangles in the BVHs.
    pub triangles: u64,
}

impl TraceCounters {
    /// Every count by its `frame.json` name.
    pub fn entries(&self) -> Vec<(&'static str, Option<u64>)> {
        vec![
            ("rays", Some(self.rays)),
            ("rays_per_s", Some(self.rays_per_s)),
            ("second_bounce", Some(self.second_bounce)),
            ("shadow_rays", Some(self.shadow_rays)),
            ("triangles", Some(self.triangles)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_is_written_once_and_absent_stages_have_no_key() {
        let mut s = ForwardStats::default();
        let f = FrameStats::Forward(s.clone());
        // The distance rule on the CPU in f64: no refinement, GPU or f32 keys.
        assert_eq!(f.timings().len(), 11);
        assert_eq!(f.counters().len(), 13);
        assert!(!f.timings().contains_key("refine"));
        s.counters.refine = Some(RefineCounters::default());
        s.counters.gpu = Some(GpuCounters {
            raster_failures: 0,
            unsettled: [1, 2, 3, 4, 5],
            traffic: crate::gpu::Traffic::default(),
        });
        s.counters.vertices_f64_fallback = Some(0);
        s.timings.refine = Some(0.5);
        let all = FrameStats::Forward(s.clone());
        let names = s.counters.entries().len();
        assert_eq!(all.counters().len(), names, "a name written twice");
        assert_eq!(all.counters()["gpu_vertices_cpu_fallback"], 15);
        assert_eq!(all.counters()["gpu_unsettled_wrong_face"], 4);
        assert_eq!(all.timings()["refine"], 0.5);
        assert_eq!(FrameStats::Trace(TraceStats::default()).counters().len(), 5);
    }

    #[test]
    fn the_unsettled_counters_follow_the_kernels_names() {
        let g = GpuCounters {
            raster_failures: 0,
            unsettled: [10, 11, 12, 13, 14],
            traffic: crate::gpu::Traffic::default(),
        };
        let c = ForwardCounters {
            gpu: Some(g),
            ..Default::default()
        };
        let map: BTreeMap<_, _> = c.entries().into_iter().collect();
        for (k, why) in crate::gpu::Unsettled::NAMES.iter().enumerate() {
            assert_eq!(
                map[format!("gpu_unsettled_{why}").as_str()],
                Some(10 + k as u64)
            );
        }
    }
}
