//! The stability suite (docs/math.md §5): named families of hard configurations, each swept toward
//! its limit, solved by every solver in f64, in f32 and with catoptric's f32 strategy (f32, with
//! an f64 re-solve where the condition estimate flags the f32 answer), and judged against a
//! high-precision truth.
//!
//! Most cases are built backwards from a known reflection point: a mirror, a point R on its
//! reflective face with unit normal n̂ (toward the reflective side), a camera direction û_c at
//! angle α from n̂, the camera c = R + d_c û_c, the reflected direction r̂ = 2 (n̂·û_c) n̂ − û_c
//! and the scene point P = R + d_p r̂ (or the direction r̂ itself for a point at infinity). The
//! f64 inputs so rounded are then solved exactly in **double-double** arithmetic ([`Dd`],
//! ≈ 32 digits): the same Gauss–Newton polish as the solvers, generic over [`Real`], started at R
//! — so the truth is the reflection point of the very inputs the solvers get, to ~1e-30, not the
//! construction's R. (Double-double rather than arbitrary precision: the solver code runs
//! unchanged in it, and 106 bits leave ≥ 12 digits of margin over f64 even in the worst family.)
//!
//! The concave families (a fold where two solutions merge, a ring that breaks) have several
//! solutions; their truth is **every** root of the in-plane law on the sphere's great circle
//! through c and P (all reflection points of a sphere lie in that plane), found in double-double
//! by a sign-change scan — a uniform grid plus log-spaced offsets down to 1e-25 around the known
//! root, so that a partner root 1e-12 away is bracketed — and bisection to full double-double
//! precision.
//!
//! Per family × solver × arithmetic the suite reports the relative error |R − R*| / mirror size
//! (worst over the true points), the law residual, the number of solutions against the truth,
//! the predicted error of the condition estimate ([`crate::reflect::condition`]), and where the
//! solver fails (wrong count or ring, or error above 1e-9 in f64 / 1e-3 in f32 / 1e-5 with the
//! f32 strategy).

mod catalogue;

use crate::double_double::Dd;
use crate::quadric::{Face, Mirror, Surface};
use crate::real::{Real, V3};
use crate::reflect::problem::{Problem, Source};
use crate::reflect::{Options, Precision, Reflections, Solver, Target};
pub use catalogue::catalogue;
use glam::{DAffine3, DVec3};
use num_traits::Float;
use serde::Serialize;

/// One configuration with its truth (world frame).
#[derive(Clone, Debug)]
pub struct Case {
    pub mirror: Mirror,
    pub eye: DVec3,
    pub target: Target,
    /// Every true isolated reflection point (double-double, rounded to f64).
    pub truth: Vec<DVec3>,
    /// The radius of the true ring of solutions, when c and P lie on one axis.
    pub ring_radius: Option<f64>,
    /// Mirror size for relative errors.
    pub scale: f64,
}

/// A named family swept toward its limit.
pub struct Family {
    pub name: &'static str,
    pub parameter: &'static str,
    pub values: Vec<f64>,
    pub build: fn(f64) -> Case,
}

/// The arithmetic a row was solved in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arithmetic {
    F64,
    F32,
    /// f32, re-solved in f64 where the condition estimate flags it ([`crate::reflect::solve_f32_checked`]).
    F32Checked,
}

impl Arithmetic {
    pub const ALL: [Arithmetic; 3] = [Arithmetic::F64, Arithmetic::F32, Arithmetic::F32Checked];
    pub fn name(self) -> &'static str {
        match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
            Self::F32Checked => "f32→f64",
        }
    }
    /// The relative error above which a solve counts as failed.
    pub fn tolerance(self) -> f64 {
        match self {
            Self::F64 => 1e-9,
            Self::F32 => 1e-3,
            Self::F32Checked => F32_CHECKED_MAX_ERROR,
        }
    }
}

/// The f32 strategy's trust threshold in the suite: an f32 point is re-solved in f64 when its
/// predicted error exceeds 1e-5 of the mirror size (as an image error seen from c).
pub const F32_CHECKED_MAX_ERROR: f64 = 1e-5;

/// One solve of one case.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub family: String,
    pub parameter: f64,
    pub solver: String,
    pub precision: String,
    /// Isolated points returned (the vertices of a degenerate answer).
    pub solutions: usize,
    /// Isolated points of the truth.
    pub expected: usize,
    /// For a case whose truth is a ring: whether the solver reported it (same radius).
    pub ring_found: Option<bool>,
    /// Worst over the true points of |R − R*| / mirror size to the nearest returned point (NaN
    /// when nothing was returned).
    pub error: f64,
    /// The condition estimate's predicted error of those points, relative to the mirror size.
    pub predicted_error: f64,
    pub law_residual_rad: f64,
    /// The error of R correctly rounded in the arithmetic solved in, u·|R| / mirror size: an
    /// observed error at or below it is exact.
    pub representation_floor: f64,
    /// Whether the answer was degenerate (vertices and rings: c and P taken to be on an axis)
    /// although the truth is not: the classification band.
    pub snapped: bool,
    /// Whether the f32 strategy fell back to f64.
    pub fell_back: bool,
    /// Every returned point, residual and estimate is finite.
    pub finite: bool,
    pub ok: bool,
}

/// A family's summary for one solver and arithmetic.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub family: String,
    pub parameter: String,
    pub solver: String,
    pub precision: String,
    pub max_error: f64,
    pub median_error: f64,
    pub max_residual_rad: f64,
    /// The first parameter value (toward the limit) at which the solver failed.
    pub first_failure: Option<f64>,
    /// Every parameter value at which it failed (the measured band).
    pub failed_at: Vec<f64>,
    pub non_finite: usize,
    /// Rows where the f32 strategy fell back to f64.
    pub fell_back: usize,
}

/// How well the condition estimate tracks the observed error, over the rows of one arithmetic
/// whose observed error is nonzero.
#[derive(Clone, Debug, Serialize)]
pub struct Tracking {
    pub precision: String,
    pub rows: usize,
    /// Rows left out because the observed error is at most the rounding of R itself (the answer
    /// is the correctly rounded truth).
    pub exact_rows: usize,
    /// Quantiles of log₁₀(observed / predicted).
    pub log10_ratio_median: f64,
    pub log10_ratio_p05: f64,
    pub log10_ratio_p95: f64,
    pub log10_ratio_max: f64,
    /// Share of rows whose observed error is at most the predicted one.
    pub within_prediction: f64,
    /// Pearson correlation of log₁₀ observed and log₁₀ predicted error.
    pub correlation: f64,
}

/// Everything the suite measured.
#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub summaries: Vec<Summary>,
    pub tracking: Vec<Tracking>,
    pub rows: Vec<Row>,
}

/// Solves one case in one arithmetic: the answer and whether the f32 strategy fell back.
fn solve_case(c: &Case, solver: Solver, arithmetic: Arithmetic) -> (Reflections, bool) {
    match arithmetic {
        Arithmetic::F64 => (
            c.mirror
                .reflections(c.eye, c.target, &Options::new(solver, Precision::F64)),
            false,
        ),
        Arithmetic::F32 => (
            c.mirror
                .reflections(c.eye, c.target, &Options::new(solver, Precision::F32)),
            false,
        ),
        Arithmetic::F32Checked => {
            // The threshold as an image error seen from c (R is about one mirror size away).
            let distance = c.truth.first().map_or(c.scale, |t| (c.eye - *t).length());
            c.mirror.reflections_f32_checked(
                c.eye,
                c.target,
                solver,
                F32_CHECKED_MAX_ERROR * c.scale / distance,
            )
        }
    }
}

/// Scores one answer against the case's truth.
fn score(fam: &Family, value: f64, c: &Case, solver: Solver, arithmetic: Arithmetic) -> Row {
    let (r, fell_back) = solve_case(c, solver, arithmetic);
    let pts = r.points();
    let tol = arithmetic.tolerance();
    let ring_found = c.ring_radius.map(|radius| match &r {
        Reflections::Degenerate(d) => d
            .rings
            .iter()
            .any(|g| (g.radius - radius).abs() <= tol * c.scale),
        _ => false,
    });
    // A degenerate answer (vertices + rings) stands for the true points that lie on its rings:
    // how near-axis configurations are reported inside the classification band.
    let rings: &[crate::reflect::Ring] = match &r {
        Reflections::Degenerate(d) => &d.rings,
        _ => &[],
    };
    let ring_distance = |t: DVec3| -> f64 {
        rings
            .iter()
            .map(|g| {
                let d = t - g.center;
                let axial = d.dot(g.axis);
                let radial = (d - g.axis * axial).length();
                axial.hypot(radial - g.radius)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (mut error, mut predicted, mut residual) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut on_rings = 0;
    for t in &c.truth {
        let nearest = pts
            .iter()
            .min_by(|a, b| (a.point - *t).length().total_cmp(&(b.point - *t).length()));
        let to_ring = ring_distance(*t);
        match nearest {
            Some(q) if (q.point - *t).length() <= to_ring => {
                error = error.max((q.point - *t).length() / c.scale);
                predicted = predicted.max(q.sensitivity.error / c.scale);
                residual = residual.max(q.residual_rad);
            }
            _ if to_ring.is_finite() => {
                on_rings += 1;
                error = error.max(to_ring / c.scale);
            }
            _ => (error, predicted, residual) = (f64::NAN, f64::NAN, f64::NAN),
        }
    }
    let finite = pts.iter().all(|q| {
        q.point.is_finite() && q.residual_rad.is_finite() && q.sensitivity.error.is_finite()
    });
    let ok = finite
        && pts.len() + on_rings == c.truth.len()
        && ring_found != Some(false)
        && (c.truth.is_empty() || error <= tol);
    Row {
        family: fam.name.into(),
        parameter: value,
        solver: solver.name().into(),
        precision: arithmetic.name().into(),
        solutions: pts.len(),
        expected: c.truth.len(),
        ring_found,
        error,
        predicted_error: predicted,
        law_residual_rad: residual,
        representation_floor: {
            let u = if arithmetic == Arithmetic::F32
                || (arithmetic == Arithmetic::F32Checked && !fell_back)
            {
                0.5 * f32::EPSILON as f64
            } else {
                0.5 * f64::EPSILON
            };
            u * c.truth.iter().map(|t| t.length()).fold(0.0, f64::max) / c.scale
        },
        snapped: matches!(r, Reflections::Degenerate(_)) && c.ring_radius.is_none(),
        fell_back,
        finite,
        ok,
    }
}

/// The q-quantile (nearest rank) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
}

/// The condition estimate against the observed errors of one arithmetic.
fn tracking(rows: &[Row], arithmetic: Arithmetic) -> Tracking {
    let mine: Vec<&Row> = rows
        .iter()
        .filter(|r| r.precision == arithmetic.name() && r.ok && r.expected > 0)
        .collect();
    let used: Vec<(f64, f64)> = mine
        .iter()
        .filter(|r| r.error > r.representation_floor && r.predicted_error > 0.0)
        .map(|r| (r.error.log10(), r.predicted_error.log10()))
        .collect();
    let mut ratios: Vec<f64> = used.iter().map(|(o, p)| o - p).collect();
    ratios.sort_by(f64::total_cmp);
    let n = used.len() as f64;
    let (mo, mp) = used
        .iter()
        .fold((0.0, 0.0), |a, (o, p)| (a.0 + o / n, a.1 + p / n));
    let (mut sop, mut soo, mut spp) = (0.0, 0.0, 0.0);
    for (o, p) in &used {
        sop += (o - mo) * (p - mp);
        soo += (o - mo) * (o - mo);
        spp += (p - mp) * (p - mp);
    }
    Tracking {
        precision: arithmetic.name().into(),
        rows: used.len(),
        exact_rows: mine.len() - used.len(),
        log10_ratio_median: quantile(&ratios, 0.5),
        log10_ratio_p05: quantile(&ratios, 0.05),
        log10_ratio_p95: quantile(&ratios, 0.95),
        log10_ratio_max: ratios.last().copied().unwrap_or(f64::NAN),
        within_prediction: ratios.iter().filter(|r| **r <= 0.0).count() as f64 / n.max(1.0),
        correlation: sop / (soo * spp).sqrt(),
    }
}

/// Runs the whole catalogue.
pub fn run() -> Results {
    let mut rows = Vec::new();
    let mut summaries = Vec::new();
    for fam in catalogue() {
        let cases: Vec<(f64, Case)> = fam.values.iter().map(|&v| (v, (fam.build)(v))).collect();
        for solver in Solver::ALL {
            for arithmetic in Arithmetic::ALL {
                let mine: Vec<Row> = cases
                    .iter()
                    .map(|(v, c)| score(&fam, *v, c, solver, arithmetic))
                    .collect();
                let good: Vec<&Row> = mine.iter().filter(|r| r.ok).collect();
                let mut errors: Vec<f64> = good
                    .iter()
                    .map(|r| r.error)
                    .filter(|e| e.is_finite())
                    .collect();
                errors.sort_by(f64::total_cmp);
                let failed_at: Vec<f64> =
                    mine.iter().filter(|r| !r.ok).map(|r| r.parameter).collect();
                summaries.push(Summary {
                    family: fam.name.into(),
                    parameter: fam.parameter.into(),
                    solver: solver.name().into(),
                    precision: arithmetic.name().into(),
                    max_error: errors.last().copied().unwrap_or(0.0),
                    median_error: quantile(&errors, 0.5),
                    max_residual_rad: good
                        .iter()
                        .map(|r| r.law_residual_rad)
                        .filter(|x| x.is_finite())
                        .fold(0.0, f64::max),
                    first_failure: failed_at.first().copied(),
                    failed_at,
                    non_finite: mine.iter().filter(|r| !r.finite).count(),
                    fell_back: mine.iter().filter(|r| r.fell_back).count(),
                });
                rows.extend(mine);
            }
        }
    }
    let tracking = Arithmetic::ALL
        .iter()
        .map(|a| tracking(&rows, *a))
        .collect();
    Results {
        summaries,
        tracking,
        rows,
    }
}
