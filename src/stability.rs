//! The stability suite (math note §5): named families of hard configurations, each swept toward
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

use crate::double_double::Dd;
use crate::quadric::{Face, Mirror, Surface};
use crate::real::{Real, V3};
use crate::reflect::problem::{Problem, Target as PTarget};
use crate::reflect::{Precision, Reflection, Solver, Target};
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

fn dd(v: DVec3) -> V3<Dd> {
    V3::new(Dd::new(v.x), Dd::new(v.y), Dd::new(v.z))
}

fn dd_target(t: Target) -> PTarget<Dd> {
    match t {
        Target::Point(p) => PTarget::Point(dd(p)),
        Target::Direction(d) => PTarget::Direction(dd(d.normalize())),
    }
}

/// The unit normal toward the reflective side at R (mirror frame), the unit camera direction at
/// angle `alpha` from it toward `tangent`, and the reflected direction.
fn incidence(mirror: &Mirror, r: DVec3, tangent: DVec3, alpha: f64) -> (DVec3, DVec3, DVec3) {
    let n = mirror.quadric.normal(r).normalize() * mirror.face.sigma();
    let t = (tangent - n * n.dot(tangent)).normalize();
    let uc = n * alpha.cos() + t * alpha.sin();
    (n, uc, n * (2.0 * n.dot(uc)) - uc)
}

/// The mirror's size for relative errors.
fn mirror_scale(mirror: &Mirror) -> f64 {
    let e = &mirror.extent;
    (e.z_max - e.z_min)
        .max(mirror.quadric.c.abs().sqrt())
        .max(1e-300)
}

/// A case from mirror-frame inputs and mirror-frame truth (the pose is applied to all).
fn finish(
    mirror: Mirror,
    eye: DVec3,
    target: Target,
    truth: Vec<DVec3>,
    ring_radius: Option<f64>,
) -> Case {
    let w = mirror.world_from_mirror;
    let scale = mirror_scale(&mirror);
    Case {
        eye: w.transform_point3(eye),
        target: match target {
            Target::Point(p) => Target::Point(w.transform_point3(p)),
            Target::Direction(d) => Target::Direction(w.transform_vector3(d)),
        },
        truth: truth.into_iter().map(|t| w.transform_point3(t)).collect(),
        ring_radius,
        scale,
        mirror,
    }
}

/// The single true reflection point of the f64 inputs, polished in double-double from `seed`
/// (mirror frame).
fn polished_truth(mirror: &Mirror, eye: DVec3, target: Target, seed: DVec3) -> DVec3 {
    let s = mirror.surface::<f64>().cast::<Dd>();
    let prob = Problem::new(s, dd(eye), dd_target(target));
    prob.polish(dd(seed), 12).point.to_dvec3()
}

/// Builds a one-solution case backwards from R (mirror frame) on `mirror`; `d_p = ∞` makes the
/// target the point at infinity in the reflected direction.
fn backwards(mirror: Mirror, r: DVec3, tangent: DVec3, alpha: f64, d_c: f64, d_p: f64) -> Case {
    let (_, uc, refl) = incidence(&mirror, r, tangent, alpha);
    let eye = r + uc * d_c;
    let target = if d_p.is_finite() {
        Target::Point(r + refl * d_p)
    } else {
        Target::Direction(refl)
    };
    let truth = polished_truth(&mirror, eye, target, r);
    finish(mirror, eye, target, vec![truth], None)
}

/// Every reflection point of a point target on a sphere mirror (mirror frame), in double-double:
/// the roots of the in-plane law `f = t̂·(û_c + û_P)` on the great circle through c and P,
/// R = O + r (cos θ e₁ + sin θ e₂), parametrised by `t = tan(θ/2)` on two charts (θ ∈ [−π/2,
/// π/2] about e₁ and about −e₁). When c, O and P are collinear (a ring), the plane is spanned by
/// e₁ and `fallback`; roots off the line are then the ring, returned as its radius. `near`: a
/// known root, around which the scan adds log-spaced offsets so that a partner root as close as
/// 1e-25 is bracketed.
fn sphere_plane_truth(
    mirror: &Mirror,
    eye: DVec3,
    target: DVec3,
    near: Option<DVec3>,
    fallback: DVec3,
) -> (Vec<DVec3>, Option<f64>) {
    let s: Surface<Dd> = mirror.surface::<f64>().cast();
    let prob = Problem::new(s, dd(eye), PTarget::Point(dd(target)));
    let o = V3::new(Dd::new(0.0), Dd::new(0.0), -s.b * s.half());
    let radius = (s.c + s.b * s.b * Dd::new(0.25)).sqrt();
    let e1 = (prob.eye - o).normalize();
    let v = dd(target) - o;
    let along = v - e1 * e1.dot(v);
    let collinear = !(along.length() > Dd::new(1e-28) * v.length());
    let e2 = if collinear {
        let f = dd(fallback);
        (f - e1 * e1.dot(f)).normalize()
    } else {
        along.normalize()
    };
    let one = Dd::new(1.0);
    let mut roots: Vec<V3<Dd>> = Vec::new();
    for chart in [one, -one] {
        let (b1, b2) = (e1 * chart, e2 * chart);
        let at = |t: Dd| -> (V3<Dd>, V3<Dd>) {
            let den = one / (one + t * t);
            let (cs, sn) = ((one - t * t) * den, Dd::new(2.0) * t * den);
            (o + (b1 * cs + b2 * sn) * radius, b2 * cs - b1 * sn)
        };
        let f = |t: Dd| -> Dd {
            let (r, tangent) = at(t);
            let uc = (prob.eye - r).normalize();
            let up = prob.u_target(r).0;
            tangent.dot(uc + up)
        };
        let mut ts: Vec<Dd> = (0..=2048)
            .map(|k| {
                Dd::new(
                    (-std::f64::consts::FRAC_PI_4
                        + k as f64 * std::f64::consts::FRAC_PI_2 / 2048.0)
                        .tan(),
                )
            })
            .collect();
        if let Some(n) = near {
            let q = dd(n) - o;
            let (cs, sn) = (q.dot(b1) / radius, q.dot(b2) / radius);
            if cs > Dd::new(-0.5) {
                let t0 = sn / (one + cs);
                for k in 0..=200 {
                    let h = Dd::new(10f64.powf(-(k as f64) / 8.0)) * (one + t0 * t0);
                    ts.push(t0 + h);
                    ts.push(t0 - h);
                }
                ts.push(t0);
            }
        }
        ts.retain(|t| t.abs() <= one);
        ts.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        ts.dedup();
        let vals: Vec<Dd> = ts.iter().map(|&t| f(t)).collect();
        for k in 0..ts.len() {
            if vals[k] == Dd::new(0.0) {
                roots.push(at(ts[k]).0);
            } else if k + 1 < ts.len()
                && (vals[k] > Dd::new(0.0)) != (vals[k + 1] > Dd::new(0.0))
                && vals[k + 1] != Dd::new(0.0)
            {
                let (mut lo, mut hi) = (ts[k], ts[k + 1]);
                let f_lo_positive = vals[k] > Dd::new(0.0);
                for _ in 0..200 {
                    let mid = (lo + hi) * Dd::new(0.5);
                    if mid == lo || mid == hi {
                        break;
                    }
                    if (f(mid) > Dd::new(0.0)) == f_lo_positive {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                roots.push(at((lo + hi) * Dd::new(0.5)).0);
            }
        }
    }
    // Keep the true reflection points: the signed law to double-double accuracy, the reflective
    // face, the extent (a piercing point of the line c–P also zeroes f).
    let mut truth: Vec<DVec3> = Vec::new();
    let mut ring = None;
    for r in roots {
        if !(prob.law_residual(r) < Dd::new(1e-20)) || prob.validate(r, true).is_err() {
            continue;
        }
        let rd = r.to_dvec3();
        if truth
            .iter()
            .any(|q| (*q - rd).length() <= 1e-14 * radius.f64())
        {
            continue;
        }
        let off_axis = (r - o - e1 * e1.dot(r - o)).length().f64();
        if collinear && off_axis > 1e-12 * radius.f64() {
            ring = Some(off_axis);
        } else {
            truth.push(rd);
        }
    }
    (truth, ring)
}

fn unit_sphere() -> Mirror {
    Mirror::sphere(1.0).expect("valid")
}

/// The unit sphere's case at R = (0.6, 0, 0.8), camera at angle `alpha` from the normal.
fn sphere_case(alpha: f64, d_c: f64, d_p: f64) -> Case {
    backwards(
        unit_sphere(),
        DVec3::new(0.6, 0.0, 0.8),
        DVec3::Y,
        alpha,
        d_c,
        d_p,
    )
}

/// The fold family: inside a mirrored unit sphere, P on the reflected ray of R at the tangential
/// focus (Coddington: 1/s + 1/s′ = 2/(r cos α)) stretched by 1 + δ; R and a partner root merge
/// as δ → 0.
fn fold_case(delta: f64) -> Case {
    let m = unit_sphere().with_face(Face::Negative);
    let r = DVec3::new(0.6, 0.0, 0.8);
    let (alpha, d_c) = (0.5_f64, 0.7);
    let (_, uc, refl) = incidence(&m, r, DVec3::Y, alpha);
    let focus = 1.0 / (2.0 / alpha.cos() - 1.0 / d_c);
    let eye = r + uc * d_c;
    let p = r + refl * focus * (1.0 + delta);
    let (truth, _) = sphere_plane_truth(&m, eye, p, Some(r), DVec3::X);
    finish(m, eye, Target::Point(p), truth, None)
}

/// The ring family: inside a mirrored unit sphere, c on a diameter and P at distance δ from it;
/// at δ = 0 the solutions off the diameter form a ring.
fn ring_case(delta: f64) -> Case {
    let m = unit_sphere().with_face(Face::Negative);
    let eye = DVec3::new(0.0, 0.0, 0.3);
    // Off the diameter at azimuth 1 rad, so that rounding is not confined to a coordinate plane.
    let (sn, cs) = 1f64.sin_cos();
    let p = DVec3::new(delta * cs, delta * sn, -0.5);
    let (truth, ring) = sphere_plane_truth(&m, eye, p, None, DVec3::X);
    finish(m, eye, Target::Point(p), truth, ring)
}

/// The catalogue.
pub fn catalogue() -> Vec<Family> {
    let decades = |a: i32, b: i32| -> Vec<f64> { (a..=b).map(|k| 10f64.powi(k)).collect() };
    vec![
        Family {
            name: "grazing incidence (sphere)",
            parameter: "n̂·û_c",
            values: decades(-12, -2).into_iter().rev().collect(),
            build: |g| sphere_case(g.acos(), 3.0, 3.0),
        },
        Family {
            name: "grazing incidence (prolate ellipsoid 2:1)",
            parameter: "n̂·û_c",
            values: decades(-12, -2).into_iter().rev().collect(),
            build: |g| {
                let m = Mirror::ellipsoid(2.0, 1.0).expect("valid");
                let r = DVec3::new(0.8, 0.0, 2.0 * 0.6);
                backwards(m, r, DVec3::Y, g.acos(), 3.0, 3.0)
            },
        },
        Family {
            name: "point near the surface (sphere)",
            parameter: "distance of P",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |d| sphere_case(0.7, 3.0, d),
        },
        Family {
            name: "far point (sphere)",
            parameter: "distance of P / radius",
            values: decades(0, 12),
            build: |d| sphere_case(0.7, 3.0, d),
        },
        Family {
            name: "far camera (sphere)",
            parameter: "distance of c / radius",
            values: decades(0, 12),
            build: |d| sphere_case(0.7, d, 3.0),
        },
        Family {
            name: "A → 1⁻ (prolate, nearly a sphere)",
            parameter: "1 − A",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |e| {
                let m = Mirror::ellipsoid(1.0 / (1.0 - e).sqrt(), 1.0).expect("valid");
                let z = 0.8 / (1.0 - e).sqrt();
                backwards(m, DVec3::new(0.6, 0.0, z), DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "A → 1⁺ (oblate, nearly a sphere)",
            parameter: "A − 1",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |e| {
                let m = Mirror::ellipsoid(1.0 / (1.0 + e).sqrt(), 1.0).expect("valid");
                let z = 0.8 / (1.0 + e).sqrt();
                backwards(m, DVec3::new(0.6, 0.0, z), DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "A → 0 (nearly a paraboloid, x² + y² + A z² − z = 0)",
            parameter: "A",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |a| {
                let m = Mirror::raw(a, -1.0, 0.0, 0.0, 1.0).expect("valid");
                // A point of the surface at height z: ρ² = z − A z².
                let z = 0.36_f64;
                let rho = (z - a * z * z).sqrt();
                backwards(m, DVec3::new(rho, 0.0, z), DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "very flat mirror (sphere)",
            parameter: "radius",
            values: decades(0, 6),
            build: |r| {
                let m = Mirror::sphere(r).expect("valid");
                let p = DVec3::new(0.6, 0.0, (r * r - 0.36).sqrt());
                backwards(m, p, DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "mirror far from the origin (sphere)",
            parameter: "pose translation",
            values: decades(0, 9),
            build: |t| {
                let m = unit_sphere()
                    .with_pose(DAffine3::from_translation(DVec3::splat(t / 3f64.sqrt())));
                backwards(m, DVec3::new(0.6, 0.0, 0.8), DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "toward the axis (sphere, c on the axis)",
            parameter: "polar angle of R",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |th| {
                // c on the axis through the centre: û_c is not free; build P from the law.
                let m = unit_sphere();
                let r = DVec3::new(th.sin(), 0.0, th.cos());
                let c = DVec3::new(0.0, 0.0, 3.0);
                let n = r;
                let uc = (c - r).normalize();
                let alpha = n.dot(uc).clamp(-1.0, 1.0).acos();
                let tangent = (uc - n * n.dot(uc)).try_normalize().unwrap_or(DVec3::X);
                backwards(m, r, tangent, alpha, (c - r).length(), 3.0)
            },
        },
        Family {
            name: "camera near the surface (sphere)",
            parameter: "distance of c",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |d| sphere_case(0.7, d, 3.0),
        },
        Family {
            name: "point at infinity, grazing (sphere)",
            parameter: "n̂·û_c",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |g| sphere_case(g.acos(), 3.0, f64::INFINITY),
        },
        Family {
            name: "A → 0⁻ (nearly a paraboloid, hyperboloid side)",
            parameter: "−A",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |a| {
                let m = Mirror::raw(-a, -1.0, 0.0, 0.0, 1.0).expect("valid");
                let z = 0.36_f64;
                let rho = (z + a * z * z).sqrt();
                backwards(m, DVec3::new(rho, 0.0, z), DVec3::Y, 0.7, 3.0, 3.0)
            },
        },
        Family {
            name: "c on the axis, R → the vertex (paraboloid)",
            parameter: "distance of R from the axis",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |rho| {
                // x² + y² = 4 f z with f = 1, seen from below on its axis.
                let m = Mirror::paraboloid(1.0, 1.0).expect("valid");
                // At azimuth 1 rad, so that rounding is not confined to a coordinate plane.
                let (sn, cs) = 1f64.sin_cos();
                let r = DVec3::new(rho * cs, rho * sn, rho * rho / 4.0);
                let c = DVec3::new(0.0, 0.0, -2.0);
                let n = m.quadric.normal(r).normalize() * m.face.sigma();
                let uc = (c - r).normalize();
                let alpha = n.dot(uc).clamp(-1.0, 1.0).acos();
                let tangent = (uc - n * n.dot(uc)).try_normalize().unwrap_or(DVec3::X);
                backwards(m, r, tangent, alpha, (c - r).length(), 3.0)
            },
        },
        Family {
            name: "line c–P → parallel to the axis (paraboloid)",
            parameter: "horizontal offset of P / |c − R|",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: |delta| {
                // R, c and P in the meridian plane y = 0; P − c turns vertical as δ → 0.
                let m = Mirror::paraboloid(1.0, 1.0).expect("valid");
                // (0.51 and its square are not f32 numbers: f32 cannot land on R by chance.)
                let r = DVec3::new(0.51, 0.0, 0.51 * 0.51 / 4.0);
                let (alpha, d_c) = (0.1_f64, 3.0);
                let (_, uc, refl) = incidence(&m, r, DVec3::X, alpha);
                let d_p = d_c * uc.x / refl.x + delta * d_c / refl.x;
                backwards(m, r, DVec3::X, alpha, d_c, d_p)
            },
        },
        Family {
            name: "fold of a concave sphere (two solutions merge)",
            parameter: "δ: P beyond the tangential focus by (1 + δ)",
            values: decades(-12, -1).into_iter().rev().collect(),
            build: fold_case,
        },
        Family {
            name: "ring breaking (concave sphere, c and P → one diameter)",
            parameter: "distance of P from the diameter",
            values: decades(-12, -1)
                .into_iter()
                .rev()
                .chain(std::iter::once(0.0))
                .collect(),
            build: ring_case,
        },
    ]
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
fn solve_case(c: &Case, solver: Solver, arithmetic: Arithmetic) -> (Reflection, bool) {
    match arithmetic {
        Arithmetic::F64 => (
            c.mirror
                .reflection_points(solver, Precision::F64, c.eye, c.target),
            false,
        ),
        Arithmetic::F32 => (
            c.mirror
                .reflection_points(solver, Precision::F32, c.eye, c.target),
            false,
        ),
        Arithmetic::F32Checked => {
            // The threshold as an image error seen from c (R is about one mirror size away).
            let distance = c.truth.first().map_or(c.scale, |t| (c.eye - *t).length());
            c.mirror.reflection_points_f32_checked(
                solver,
                c.eye,
                c.target,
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
        Reflection::Degenerate(d) => d
            .rings
            .iter()
            .any(|g| (g.radius - radius).abs() <= tol * c.scale),
        _ => false,
    });
    // A degenerate answer (vertices + rings) stands for the true points that lie on its rings:
    // how near-axis configurations are reported inside the classification band.
    let rings: &[crate::reflect::Ring] = match &r {
        Reflection::Degenerate(d) => &d.rings,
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
        snapped: matches!(r, Reflection::Degenerate(_)) && c.ring_radius.is_none(),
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
