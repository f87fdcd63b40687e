//! Reflection points: where light from a scene point P reflects off the mirror into the camera
//! centre c (the paper's COP). Everything here works in the mirror's own frame (axis = z); see
//! [`crate::quadric::Mirror`] for the world-frame wrapper.
//!
//! ```text
//! R on the mirror, û_c = (c − R)/|c − R|, û_P = (P − R)/|P − R|, n̂ the unit normal at R
//! law of reflection (signed):   û_P = r̂,   r̂ = 2 (n̂·û_c) n̂ − û_c
//! law residual (rad):           ∠(û_P, r̂) = atan2(|û_P × r̂|, û_P · r̂)
//! ```
//!
//! Every solver returns **all** visible reflection points. A candidate counts only if (i) it lies
//! on the mirror inside the extent, (ii) the *signed* law holds (equal |cos| alone would accept
//! anti-reflections and the points where the line c–P pierces the mirror), (iii) both c and P are
//! on the reflective side, σ n̂·û_c > 0 and σ n̂·û_P > 0, and (iv) neither segment R→c nor R→P
//! meets the mirror again \[GON10\], \[AGR11\].
//!
//! Solvers differ only in how they find candidates; polishing (Gauss–Newton on the reflected-ray
//! residual, [`problem::Problem::polish`]), validation and deduplication are shared:
//!
//! | solver | candidates from | file |
//! |---|---|---|
//! | [`Solver::QuadricIntersection`] | zeros of the equal-angle residual along Q ∩ S, S the quadric of \[GON10\] | `quadric_intersection.rs` |
//! | [`Solver::Polynomial`] | real roots of the case's polynomial in z: degree 4 sphere, 5/6 planar, 7 paraboloid, 8 general \[AGR11\] | `polynomial.rs` |
//! | [`Solver::Reference`] | multistart damped Gauss–Newton from every local minimum of the residual on a (φ, z) grid | `grid.rs` |
//! | [`Solver::Fast`] | convex face seen from outside: one bracketed Newton (sphere) or Gauss–Newton from the Gauss-map seed; anything else falls back to the polynomial solver | `fast.rs` |

pub mod batch;
pub mod condition;
mod degenerate;
pub mod derivatives;
mod driver;
mod fast;
mod grid;
mod mirror;
#[cfg(test)]
mod planted;
mod polynomial;
pub mod problem;
mod quadric_intersection;
pub use crate::roots;

use crate::quadric::Surface;
use crate::real::{Real, V3};
use arrayvec::ArrayVec;
use glam::DVec3;
use problem::{Problem, Source};
use serde::{Deserialize, Serialize};

/// The most reflection points any configuration has (the general polynomial has degree 8).
pub const MAX_SOLUTIONS: usize = 8;

/// What is reflected: a finite point P, or a point at infinity given by the unit direction from
/// the mirror toward it (û_P is then the same at every R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Point(DVec3),
    Direction(DVec3),
}

/// One reflection point with its quality figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReflectionPoint {
    /// R, in the frame the eye and the target were given in: the mirror frame for [`solve`],
    /// the world frame for [`crate::quadric::Mirror::reflections`].
    pub point: DVec3,
    /// The signed law-of-reflection residual ∠(û_P, r̂) in radians, evaluated in f64 at `point`
    /// (also for f32 solves: that is the error an f32 solver really makes).
    pub residual_rad: f64,
    /// Iterations spent on this point (search refinement + polish).
    pub iterations: u32,
    /// Its sensitivity to the inputs and the error that predicts for the precision solved in
    /// ([`condition`]).
    pub sensitivity: condition::Sensitivity,
}

impl ReflectionPoint {
    /// A solver's point with its sensitivity evaluated in f64 by `check` (the same problem in
    /// f64) for a solve in arithmetic of unit roundoff `unit_roundoff`.
    pub fn evaluated(
        check: &Problem<f64>,
        point: DVec3,
        residual_rad: f64,
        iterations: u32,
        unit_roundoff: f64,
    ) -> Self {
        Self {
            point,
            residual_rad,
            iterations,
            sensitivity: check.sensitivity(V3::from_dvec3(point), unit_roundoff),
        }
    }
}

/// Why a point has no reflection point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NotVisibleReason {
    /// No law-of-reflection solution on the reflective side: P is behind the mirror (past the
    /// occluding contour) or on the non-reflective side.
    Behind,
    /// Solutions exist on the quadric but outside the mirror's z range or aperture.
    OutsideExtent,
    /// Solutions exist but the mirror itself blocks R→c or R→P.
    SelfOccluded,
    /// Solutions exist only on the non-reflective face (e.g. the camera is inside a mirrored ball).
    WrongFace,
    /// Candidates were found but did not converge to the law of reflection (counted, not hidden).
    NoConvergence,
    /// Non-finite input coordinates.
    InvalidInput,
}

impl NotVisibleReason {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Behind => "behind",
            Self::OutsideExtent => "outside_extent",
            Self::SelfOccluded => "self_occluded",
            Self::WrongFace => "wrong_face",
            Self::NoConvergence => "no_convergence",
            Self::InvalidInput => "invalid_input",
        }
    }
}

/// A continuum of reflection points: c and P both on the axis of a concave mirror reflect along a
/// whole circle (in the mirror frame: centre on the axis at height `z`, `radius` from the axis).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ring {
    pub center: DVec3,
    /// Unit axis of the ring (the mirror's z axis, or for a sphere the line through its centre,
    /// c and P).
    pub axis: DVec3,
    pub radius: f64,
    /// One point of the ring (the one at the smallest azimuth that is visible).
    pub sample: DVec3,
    pub residual_rad: f64,
    /// Share of the ring (of 64 samples) that passes the visibility tests.
    pub visible_fraction: f64,
}

/// The degenerate configuration c and P both on the axis (S ≡ 0): the vertex points (normal
/// incidence) and rings of solutions.
#[derive(Clone, Debug, PartialEq, Serialize, Default)]
pub struct DegenerateReflection {
    pub vertices: ArrayVec<ReflectionPoint, 2>,
    pub rings: ArrayVec<Ring, 4>,
}

/// The answer of a solver for one point.
#[derive(Clone, Debug, PartialEq)]
pub enum Reflections {
    /// One or more reflection points, sorted by distance from the camera.
    Visible(ArrayVec<ReflectionPoint, MAX_SOLUTIONS>),
    NotVisible(NotVisibleReason),
    /// c and P on the axis (or, for a sphere, collinear with its centre).
    Degenerate(DegenerateReflection),
}

impl Reflections {
    /// The isolated reflection points (the vertices of a degenerate case included).
    pub fn points(&self) -> &[ReflectionPoint] {
        match self {
            Self::Visible(v) => v,
            Self::Degenerate(d) => &d.vertices,
            Self::NotVisible(_) => &[],
        }
    }
    pub fn status(&self) -> &'static str {
        match self {
            Self::Visible(_) => "ok",
            Self::NotVisible(_) => "not_visible",
            Self::Degenerate(_) => "degenerate",
        }
    }
}

/// The solvers catoptric offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// The paper's method \[GON10\]: search along the curve Q ∩ S.
    QuadricIntersection,
    /// Closed polynomials per case \[AGR11\].
    Polynomial,
    /// Slow, careful multistart Gauss–Newton: the ground truth of tests and of the harness.
    Reference,
    /// Exact fast path for a convex face seen from outside (one solution); falls back to
    /// the polynomial solver otherwise.
    Fast,
}

impl Solver {
    pub const ALL: [Solver; 4] = [
        Solver::QuadricIntersection,
        Solver::Polynomial,
        Solver::Reference,
        Solver::Fast,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Self::QuadricIntersection => "quadric-intersection",
            Self::Polynomial => "polynomial",
            Self::Reference => "reference",
            Self::Fast => "fast",
        }
    }
}

/// Arithmetic the solver runs in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F64,
    F32,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
        }
    }
}

/// Candidate reflection points (not yet polished or validated).
pub type Candidates<R> = ArrayVec<V3<R>, MAX_CANDIDATES>;

/// The most candidates a solver hands to [`problem::Problem::finalize`] (the reference grid's
/// minima and valley seeds on a concave face: tens of them).
pub const MAX_CANDIDATES: usize = 64;

/// How a reflection is solved: the solver and the arithmetic it runs in. The default is what
/// the renderers use: [`Solver::Fast`] in f64.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Options {
    pub solver: Solver,
    pub precision: Precision,
}

impl Options {
    pub const fn new(solver: Solver, precision: Precision) -> Self {
        Self { solver, precision }
    }
}

impl Default for Options {
    fn default() -> Self {
        Self::new(Solver::Fast, Precision::F64)
    }
}

impl From<DVec3> for Target {
    /// A finite point.
    fn from(p: DVec3) -> Self {
        Target::Point(p)
    }
}

/// [`crate::quadric::Mirror::reflections`] in the mirror frame: all visible reflection points of
/// `target` seen from `eye`, both given in the frame of `surface` (in f64; cast to the
/// requested precision), and the answer in it.
pub fn solve(surface: &Surface<f64>, eye: DVec3, target: Target, options: &Options) -> Reflections {
    let solver = options.solver;
    match options.precision {
        Precision::F64 => solve_in::<f64>(solver, surface, eye, target),
        Precision::F32 => vetted_f32(
            solve_in::<f32>(solver, &surface.cast(), eye, target),
            surface,
            eye,
            target,
        ),
    }
}

/// How far (in units of the mirror's scale) an f32 point may always lie from the f64 solution
/// it polishes to and still count as that solution's f32 answer: a few hundred f32 roundoffs.
/// An ill-conditioned point may lie further, up to [`F32_ESTIMATE_SAFETY`] times its predicted
/// f32 error ([`condition::Sensitivity::error`]).
pub const F32_VET_DISTANCE: f64 = 1e-4;

/// An f32 answer re-validated in f64: each point is polished in f64 (Gauss–Newton from it) and
/// kept only where that reaches a solution that passes the f64 visibility tests (on the mirror,
/// the signed law, both sides on the reflective face, inside the extent, not occluded) within
/// [`F32_VET_DISTANCE`] of it (or of its predicted error); of several f32 points reaching one solution the nearest is kept.
/// The kept points are the f32 solver's own (their error is what f32 makes); an answer left
/// with none becomes `NotVisible(NoConvergence)`. f32 may miss a point (documented); with this
/// it never claims one that is not there: near-degenerate configurations (P near a focus seen
/// from the other) gave up to 8 f32 points with residuals up to 2e-3 rad where f64 has 2.
pub fn vetted_f32(
    r: Reflections,
    surface: &Surface<f64>,
    eye: DVec3,
    target: Target,
) -> Reflections {
    let Reflections::Visible(points) = r else {
        return r;
    };
    let check = Problem::<f64>::new(*surface, V3::from_dvec3(eye), solver_target(target));
    let occlusion = !check.occlusion_impossible();
    let scale = surface.scale;
    // (truth, index of the nearest f32 point, its distance)
    let mut truths: ArrayVec<(DVec3, usize, f64), MAX_SOLUTIONS> = ArrayVec::new();
    for (k, p) in points.iter().enumerate() {
        let polished = check.polish(V3::from_dvec3(p.point), problem::POLISH_ITERATIONS);
        if check.validate(polished.point, occlusion).is_err() {
            continue;
        }
        let truth = polished.point.to_dvec3();
        let d = truth.distance(p.point);
        if d > (F32_VET_DISTANCE * scale).max(F32_ESTIMATE_SAFETY * p.sensitivity.error) {
            continue;
        }
        match truths
            .iter_mut()
            .find(|(t, ..)| t.distance(truth) <= 1e-9 * scale.max(truth.abs().max_element()))
        {
            Some(slot) if d < slot.2 => *slot = (truth, k, d),
            Some(_) => {}
            None => truths.push((truth, k, d)),
        }
    }
    if truths.is_empty() {
        return Reflections::NotVisible(NotVisibleReason::NoConvergence);
    }
    let mut keep: Vec<usize> = truths.iter().map(|t| t.1).collect();
    keep.sort_unstable();
    Reflections::Visible(keep.into_iter().map(|k| points[k]).collect())
}

/// How far the f32 solvers' observed error may exceed the first-order estimate (the stability
/// suite measured at most 10^1.22 ≈ 17×, for a point 1e-6 from a sphere).
pub const F32_ESTIMATE_SAFETY: f64 = 32.0;

/// The f32 strategy catoptric uses where f32 speed matters (the stability suite measured why):
/// solve in f32, and re-solve in f64 wherever the f32 answer cannot be trusted — a point whose
/// predicted image error ([`condition::Sensitivity::image_error_rad`], times
/// [`F32_ESTIMATE_SAFETY`]) exceeds `max_image_error_rad`, or any answer other than visible
/// points. Returns the answer and whether it came
/// from the f64 fallback.
pub fn solve_f32_checked(
    surface: &Surface<f64>,
    eye: DVec3,
    target: Target,
    solver: Solver,
    max_image_error_rad: f64,
) -> (Reflections, bool) {
    let fast = solve_in::<f32>(solver, &surface.cast(), eye, target);
    // A convex face seen from outside has one point, which the f32 solve validated; elsewhere
    // (several images) every f32 point is re-validated in f64.
    let fast = if surface.occlusion_impossible() {
        fast
    } else {
        vetted_f32(fast, surface, eye, target)
    };
    // Only visible answers are trusted: f32 misses solutions near the contour and classifies
    // near-axis configurations with a coarse tolerance, and its answer is then "not visible" or
    // "degenerate" where f64 finds the point.
    let trusted = match &fast {
        Reflections::Visible(v) => v
            .iter()
            .all(|p| F32_ESTIMATE_SAFETY * p.sensitivity.image_error_rad() <= max_image_error_rad),
        _ => false,
    };
    if trusted {
        (fast, false)
    } else {
        (solve_in::<f64>(solver, surface, eye, target), true)
    }
}

/// [`solve`] in the precision `R`.
pub fn solve_in<R: Real>(
    solver: Solver,
    surface: &Surface<R>,
    eye: DVec3,
    target: Target,
) -> Reflections {
    let prob = Problem::new(*surface, V3::from_dvec3(eye), solver_target(target));
    if !prob.inputs_finite() {
        return Reflections::NotVisible(NotVisibleReason::InvalidInput);
    }
    let f64_check = Problem::<f64>::new(surface.cast(), V3::from_dvec3(eye), solver_target(target));
    match solver {
        Solver::Fast => fast::solve(&prob, &f64_check),
        _ => driver::solve_by_candidates(&prob, solver, &f64_check),
    }
}

/// The target in the solvers' precision (directions normalised).
pub(crate) fn solver_target<R: Real>(t: Target) -> Source<R> {
    match t {
        Target::Point(p) => Source::Point(V3::from_dvec3(p)),
        Target::Direction(d) => Source::Direction(V3::from_dvec3(d.normalize())),
    }
}
