//! Comparison metrics on [`Frame`]s and on vertex sets, defined here:
//!
//! - **Displacement error (px)**, the headline: for each mirror pixel where the forward renderer
//!   drew a scene point P, P is projected exactly through the mirror (every reflection point, by
//!   an exact solver) and the distance from the pixel centre to the nearest of its images is the
//!   error. Zero for a perfect renderer, independent of textures and of any reference frame.
//! - Against a reference frame, over pixels where the reference sees the mirror: source-point
//!   error `|P_f − P_r|` where both see the same object, object-id mismatch, cracks (the
//!   reference sees an object, the forward frame drew nothing) and spurious coverage (the other
//!   way); colour RMSE / PSNR (linear RGB) and SSIM (`image-compare`, on the sRGB luma).
//! - Per vertex: the reflection point the forward renderer used against the core reference
//!   solver's, in scene units and pixels, and the law residual.

use crate::frame::Frame;
use crate::quadric::{Face, Mirror};
use crate::reflect::Options;
use crate::reflect::{Precision, Reflections, Solver, Target};
use crate::scene::Camera;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// Distribution summary of a non-negative error.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Stats {
    pub count: usize,
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

impl Stats {
    /// Summary of the finite values (NaN ignored); all zeros when there are none.
    pub fn of(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Self {
            count: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            median: q(0.5),
            p95: q(0.95),
            p99: q(0.99),
            max: *v.last().expect("non-empty"),
        }
    }
}

/// The solver that finds every reflection point exactly: the exact fast path on convex faces
/// (one solution), the polynomial solver on concave ones.
pub fn exact_solver(mirror: &Mirror) -> Solver {
    match mirror.face {
        Face::Positive if mirror.quadric.kind().is_convex() => Solver::Fast,
        _ => Solver::Polynomial,
    }
}

/// The image positions of every reflection of world point `p` (exact).
pub fn exact_images(mirror: &Mirror, cam: &Camera, p: DVec3, solver: Solver) -> Vec<(f64, f64)> {
    let pts = match mirror.reflections(
        cam.eye,
        Target::Point(p),
        &Options::new(solver, Precision::F64),
    ) {
        Reflections::Visible(v) => v.iter().map(|r| r.point).collect::<Vec<_>>(),
        Reflections::Degenerate(d) => d.vertices.iter().map(|r| r.point).collect(),
        Reflections::NotVisible(_) => Vec::new(),
    };
    pts.into_iter()
        .filter_map(|r| cam.project(r).map(|(x, y, _)| (x, y)))
        .collect()
}

/// Per-pixel displacement error (px) of a frame: NaN where the pixel is not a mirror pixel with a
/// source point; `+∞` where the drawn point has no exact reflection at all (it should not be seen
/// in the mirror).
pub fn displacement_px(mirror: &Mirror, cam: &Camera, frame: &Frame) -> Vec<f64> {
    let solver = exact_solver(mirror);
    let w = frame.width as usize;
    (0..frame.len())
        .into_par_iter()
        .with_min_len(64)
        .map(|k| {
            let p = frame.source[k];
            if !frame.mirror[k] || !p.is_finite() {
                return f64::NAN;
            }
            let (cx, cy) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            exact_images(mirror, cam, p, solver)
                .iter()
                .map(|(x, y)| (x - cx).hypot(y - cy))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// The displacement statistics of a frame's finite values ([`displacement_px`]'s `+∞`, a drawn
/// point with no exact reflection, counted apart as `unprojectable`).
pub fn finite_displacement(disp: &[f64]) -> Vec<f64> {
    disp.iter()
        .map(|&d| if d.is_finite() { d } else { f64::NAN })
        .collect()
}

/// The geometric part of [`compare_frames`] alone, for a frame of a camera path: the p95
/// displacement (px) and the share of the reference's mirror pixels that are cracks (the
/// reference sees an object, the forward frame drew nothing). Of the reference it needs only
/// the mirror mask and the object ids (`reference`: a frame's `mirror` and `object`), which is
/// all that a path's comparisons keep of each reference frame.
pub fn path_errors(
    mirror: &Mirror,
    cam: &Camera,
    forward: &Frame,
    (ref_mirror, ref_object): (&[bool], &[u32]),
) -> (f64, f64) {
    let disp = finite_displacement(&displacement_px(mirror, cam, forward));
    let (mut pixels, mut cracks) = (0usize, 0usize);
    for k in 0..forward.len() {
        if ref_mirror[k] {
            pixels += 1;
            cracks += (forward.object[k] == 0 && ref_object[k] != 0) as usize;
        }
    }
    (Stats::of(&disp).p95, cracks as f64 / pixels.max(1) as f64)
}

/// Metrics of a forward frame against a reference frame of the same view.
#[derive(Clone, Debug, Serialize)]
pub struct FrameComparison {
    /// Pixels where the reference sees the mirror.
    pub mirror_pixels: usize,
    /// Pixels where exactly one of the two sees the mirror.
    pub mask_mismatch: usize,
    pub displacement_px: Stats,
    /// Drawn points with no exact reflection (infinite displacement).
    pub unprojectable: usize,
    pub source_error: Stats,
    pub object_mismatch: usize,
    pub cracks: usize,
    pub spurious: usize,
    pub object_mismatch_fraction: f64,
    pub crack_fraction: f64,
    pub spurious_fraction: f64,
    /// Mirror pixels where the geometry agrees (both show the same object, or both none) but
    /// a colour channel differs by more than [`COLOUR_TOLERANCE`], and those of them where the
    /// single-bounce rule decided differently (one side black because its reflected ray meets
    /// the mirror again, the other not); the rest differ in shading (interpolated normals,
    /// texture coordinates).
    pub colour_only: usize,
    pub colour_only_second_bounce: usize,
    /// The share of mirror pixels whose colour agrees within [`COLOUR_TOLERANCE`] in every
    /// channel (linear RGB, clamped to [0, 1]).
    pub colour_agree_fraction: f64,
    pub rmse_mirror: f64,
    pub psnr_mirror_db: f64,
    pub rmse_image: f64,
    pub psnr_image_db: f64,
    pub ssim_image: f64,
    /// NVIDIA's ꟻLIP perceptual difference (Andersson et al. 2020, `nv-flip`), 0 = identical,
    /// 1 = maximal, at 67 pixels per degree: the mean over the image and over the mirror pixels.
    pub flip_image_mean: f64,
    pub flip_mirror_mean: f64,
}

/// Per-pixel error images of a comparison (NaN where undefined).
#[derive(Clone, Debug)]
pub struct ErrorImages {
    pub displacement_px: Vec<f64>,
    pub source_error: Vec<f64>,
    /// 0 ok, 1 crack, 2 spurious, 3 object mismatch, 4 colour only (shading), 5 colour only
    /// (the single-bounce rule).
    pub coverage: Vec<u8>,
    /// The ꟻLIP error per pixel (0–1).
    pub flip: Vec<f32>,
}

/// The ꟻLIP error map of `test` against `reference` (sRGB 8-bit renditions of both, the default
/// 67 pixels per degree: a 0.7 m wide monitor of 4K seen from 0.7 m).
pub fn flip_map(test: &Frame, reference: &Frame) -> Vec<f32> {
    let (w, h) = (reference.width, reference.height);
    let a = nv_flip::FlipImageRgb8::with_data(w, h, reference.rgb8().as_raw());
    let b = nv_flip::FlipImageRgb8::with_data(w, h, test.rgb8().as_raw());
    nv_flip::flip(a, b, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec()
}

fn psnr(rmse: f64) -> f64 {
    if rmse > 0.0 {
        20.0 * (1.0 / rmse).log10()
    } else {
        f64::INFINITY
    }
}

fn rmse(a: &Frame, b: &Frame, pick: impl Fn(usize) -> bool) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for k in 0..a.len() {
        if pick(k) {
            for c in 0..3 {
                let d = (a.rgb[k][c].clamp(0.0, 1.0) - b.rgb[k][c].clamp(0.0, 1.0)) as f64;
                s += d * d;
            }
            n += 3;
        }
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// Two colours agree when every linear channel (clamped to [0, 1]) differs by at most this.
pub const COLOUR_TOLERANCE: f32 = 0.01;

/// Whether two pixels' colours agree within [`COLOUR_TOLERANCE`].
fn colours_agree(a: [f32; 3], b: [f32; 3]) -> bool {
    (0..3).all(|c| (a[c].clamp(0.0, 1.0) - b[c].clamp(0.0, 1.0)).abs() <= COLOUR_TOLERANCE)
}

/// Compares a forward frame with the reference frame of the same view.
pub fn compare_frames(
    mirror: &Mirror,
    cam: &Camera,
    forward: &Frame,
    reference: &Frame,
) -> (FrameComparison, ErrorImages) {
    assert_eq!(
        (forward.width, forward.height),
        (reference.width, reference.height)
    );
    let disp = displacement_px(mirror, cam, forward);
    let n = forward.len();
    let mut source_error = vec![f64::NAN; n];
    let mut coverage = vec![0u8; n];
    let (mut mirror_pixels, mut mask_mismatch, mut mismatch, mut cracks, mut spurious) =
        (0, 0, 0, 0, 0);
    let (mut colour_only, mut colour_only_second_bounce, mut colour_agree) = (0, 0, 0);
    for k in 0..n {
        mask_mismatch += (forward.mirror[k] != reference.mirror[k]) as usize;
        if !reference.mirror[k] {
            continue;
        }
        mirror_pixels += 1;
        let (f, r) = (forward.object[k], reference.object[k]);
        match (f, r) {
            (0, 0) => {}
            (0, _) => {
                cracks += 1;
                coverage[k] = 1;
            }
            (_, 0) => {
                spurious += 1;
                coverage[k] = 2;
            }
            _ if f != r => {
                mismatch += 1;
                coverage[k] = 3;
            }
            _ => source_error[k] = (forward.source[k] - reference.source[k]).length(),
        }
        let agree = colours_agree(forward.rgb[k], reference.rgb[k]);
        colour_agree += agree as usize;
        if coverage[k] == 0 && !agree {
            colour_only += 1;
            // A mirror pixel showing nothing and exactly black: its reflected ray met the
            // mirror again (an environment or an object shows black only by chance).
            let black = |fr: &Frame| fr.object[k] == 0 && fr.rgb[k] == [0.0; 3];
            if black(forward) != black(reference) {
                colour_only_second_bounce += 1;
                coverage[k] = 5;
            } else {
                coverage[k] = 4;
            }
        }
    }
    let unprojectable = disp.iter().filter(|d| d.is_infinite()).count();
    let finite_disp = finite_displacement(&disp);
    let frac = |x: usize| x as f64 / mirror_pixels.max(1) as f64;
    let rm = rmse(forward, reference, |k| reference.mirror[k]);
    let ri = rmse(forward, reference, |_| true);
    let ssim = {
        let a = image::DynamicImage::ImageRgb8(forward.rgb8()).to_luma8();
        let b = image::DynamicImage::ImageRgb8(reference.rgb8()).to_luma8();
        image_compare::gray_similarity_structure(&image_compare::Algorithm::MSSIMSimple, &a, &b)
            .map_or(f64::NAN, |s| s.score)
    };
    let flip = flip_map(forward, reference);
    let flip_mirror_mean = {
        let (sum, n) = flip
            .iter()
            .zip(&reference.mirror)
            .filter(|(_, &m)| m)
            .fold((0.0, 0usize), |(s, n), (&f, _)| (s + f as f64, n + 1));
        sum / n.max(1) as f64
    };
    (
        FrameComparison {
            mirror_pixels,
            mask_mismatch,
            displacement_px: Stats::of(&finite_disp),
            unprojectable,
            source_error: Stats::of(&source_error),
            object_mismatch: mismatch,
            cracks,
            spurious,
            object_mismatch_fraction: frac(mismatch),
            crack_fraction: frac(cracks),
            spurious_fraction: frac(spurious),
            colour_only,
            colour_only_second_bounce,
            colour_agree_fraction: frac(colour_agree),
            rmse_mirror: rm,
            psnr_mirror_db: psnr(rm),
            rmse_image: ri,
            psnr_image_db: psnr(ri),
            ssim_image: ssim,
            flip_image_mean: flip.iter().map(|&f| f as f64).sum::<f64>() / flip.len().max(1) as f64,
            flip_mirror_mean,
        },
        ErrorImages {
            displacement_px: finite_disp,
            source_error,
            coverage,
            flip,
        },
    )
}

/// One `[expect]` bound of a scene against its measured value.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    pub name: String,
    pub bound: f64,
    pub measured: f64,
    pub kind: BoundKind,
    pub pass: bool,
}

/// Which side of an `[expect]` bound passes (serialised `max` / `min`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundKind {
    /// Measured ≤ bound.
    Max,
    /// Measured ≥ bound.
    Min,
}

impl std::fmt::Display for BoundKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(match self {
            BoundKind::Max => "max",
            BoundKind::Min => "min",
        })
    }
}

/// The scene's `[expect]` bounds checked against a comparison (and, when given, the per-vertex
/// one).
pub fn check_expect(
    expect: &crate::scene::desc::ExpectDesc,
    frame: &FrameComparison,
    vertices: Option<&VertexComparison>,
) -> Vec<Verdict> {
    let mut out = Vec::new();
    let mut push = |name: &str, bound: Option<f64>, measured: f64, kind: BoundKind| {
        if let Some(b) = bound {
            let pass = match kind {
                BoundKind::Max => measured <= b,
                BoundKind::Min => measured >= b,
            };
            out.push(Verdict {
                name: name.into(),
                bound: b,
                measured,
                kind,
                pass,
            });
        }
    };
    push(
        "displacement_px_p95_max",
        expect.displacement_px_p95_max,
        frame.displacement_px.p95,
        BoundKind::Max,
    );
    push(
        "displacement_px_max",
        expect.displacement_px_max,
        frame.displacement_px.max,
        BoundKind::Max,
    );
    push(
        "crack_fraction_max",
        expect.crack_fraction_max,
        frame.crack_fraction,
        BoundKind::Max,
    );
    push(
        "object_mismatch_fraction_max",
        expect.object_mismatch_fraction_max,
        frame.object_mismatch_fraction,
        BoundKind::Max,
    );
    push(
        "psnr_db_min",
        expect.psnr_db_min,
        frame.psnr_image_db,
        BoundKind::Min,
    );
    if let Some(v) = vertices {
        push(
            "vertex_error_px_max",
            expect.vertex_error_px_max,
            v.error_px.max,
            BoundKind::Max,
        );
    }
    out
}

/// Per-vertex accuracy of reflection points against the core reference solver.
#[derive(Clone, Debug, Serialize)]
pub struct VertexComparison {
    pub vertices: usize,
    /// Vertices where the two disagree on the number of reflection points.
    pub count_mismatch: usize,
    pub error_scene_units: Stats,
    pub error_px: Stats,
    pub law_residual_rad: Stats,
    /// The image error the condition estimate predicted for these vertices (px).
    pub predicted_error_px: Stats,
    /// Vertices flagged unreliable: predicted error above
    /// [`crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX`].
    pub unreliable: usize,
    /// Share of vertices whose observed error (px) is at most the predicted one. Meaningful when
    /// the compared solve is less precise than the reference solver (f32 against f64); in f64
    /// both are at the rounding floor.
    pub within_prediction: f64,
}

/// Compares the reflection points `solutions[k]` used for world points `points[k]` with the
/// reference solver's (matched nearest-first), and reports their law residuals and how the
/// image errors compare with those the condition estimate predicted (`predicted_px[k]`, the
/// worst over the vertex's points).
pub fn compare_vertices(
    mirror: &Mirror,
    cam: &Camera,
    points: &[DVec3],
    solutions: &[Vec<DVec3>],
    predicted_px: &[f32],
) -> VertexComparison {
    // Per vertex: count mismatch, (error in scene units, in px) per used point, residuals.
    type Row = (bool, Vec<(f64, f64)>, Vec<f64>);
    let rows: Vec<Row> = points
        .par_iter()
        .zip(solutions.par_iter())
        .map(|(p, used)| {
            let truth: Vec<DVec3> = match mirror.reflections(
                cam.eye,
                Target::Point(*p),
                &Options::new(Solver::Reference, Precision::F64),
            ) {
                Reflections::Visible(v) => v.iter().map(|r| r.point).collect(),
                Reflections::Degenerate(d) => d.vertices.iter().map(|r| r.point).collect(),
                Reflections::NotVisible(_) => Vec::new(),
            };
            let residuals = used
                .iter()
                .map(|r| law_residual(mirror, cam.eye, *p, *r))
                .collect();
            let errs = used
                .iter()
                .filter_map(|r| {
                    let t = truth
                        .iter()
                        .min_by(|a, b| (**a - *r).length().total_cmp(&(**b - *r).length()))?;
                    let px = match (cam.project(*r), cam.project(*t)) {
                        (Some(a), Some(b)) => (a.0 - b.0).hypot(a.1 - b.1),
                        _ => f64::NAN,
                    };
                    Some(((*t - *r).length(), px))
                })
                .collect();
            (truth.len() != used.len(), errs, residuals)
        })
        .collect();
    let count_mismatch = rows.iter().filter(|r| r.0).count();
    let e: Vec<f64> = rows.iter().flat_map(|r| r.1.iter().map(|x| x.0)).collect();
    let px: Vec<f64> = rows.iter().flat_map(|r| r.1.iter().map(|x| x.1)).collect();
    let res: Vec<f64> = rows.iter().flat_map(|r| r.2.iter().copied()).collect();
    // Per vertex with reflection points: its prediction, and whether every point kept within it.
    let (predicted, within): (Vec<f64>, Vec<bool>) = rows
        .iter()
        .zip(predicted_px)
        .filter(|(r, _)| !r.1.is_empty())
        .map(|(r, &p)| (p as f64, r.1.iter().all(|x| x.1 <= p as f64)))
        .unzip();
    let within = within.iter().filter(|&&w| w).count();
    VertexComparison {
        vertices: points.len(),
        count_mismatch,
        error_scene_units: Stats::of(&e),
        error_px: Stats::of(&px),
        law_residual_rad: Stats::of(&res),
        unreliable: predicted
            .iter()
            .filter(|&&p| p > crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX)
            .count(),
        within_prediction: within as f64 / predicted.len().max(1) as f64,
        predicted_error_px: Stats::of(&predicted),
    }
}

/// The law-of-reflection residual (rad) of mirror point `r` for camera `eye` and point `p`
/// (world frame): the angle between the reflected camera direction and the direction to P.
pub fn law_residual(mirror: &Mirror, eye: DVec3, p: DVec3, r: DVec3) -> f64 {
    let m = mirror.mirror_from_world();
    let (e, p, r) = (
        m.transform_point3(eye),
        m.transform_point3(p),
        m.transform_point3(r),
    );
    let n = mirror.quadric.normal(r).normalize();
    let uc = (e - r).normalize();
    let up = (p - r).normalize();
    let refl = n * (2.0 * n.dot(uc)) - uc;
    refl.cross(up).length().atan2(refl.dot(up))
}

/// Median and 95 % interval of repeated timings (seconds), order statistics (statrs binomial).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Timing {
    pub repeats: usize,
    pub median_s: f64,
    pub ci95_low_s: f64,
    pub ci95_high_s: f64,
}

impl Timing {
    pub fn of(samples: &[f64]) -> Self {
        let mut v = samples.to_vec();
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            return Self::default();
        }
        let (lo, hi) = crate::stats::median_ci95_indices(v.len());
        Self {
            repeats: v.len(),
            median_s: crate::stats::median(&v),
            ci95_low_s: v[lo],
            ci95_high_s: v[hi],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_values() {
        let v: Vec<f64> = (0..=100).map(|x| x as f64).chain([f64::NAN]).collect();
        let s = Stats::of(&v);
        assert_eq!(
            (s.count, s.median, s.p95, s.p99, s.max),
            (101, 50.0, 95.0, 99.0, 100.0)
        );
        assert!((s.mean - 50.0).abs() < 1e-12);
        assert_eq!(Stats::of(&[]), Stats::default());
    }
}
