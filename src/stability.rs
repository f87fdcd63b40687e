//! The stability suite (math note §5): named families of hard configurations, each swept toward
//! its limit, solved by every solver in f64 and f32, and judged against a high-precision truth.
//!
//! Every case is built backwards from a known reflection point: a mirror, a point R on its
//! reflective (convex) face with unit normal n̂, a camera direction û_c at angle α from n̂, the
//! camera c = R + d_c û_c, the reflected direction r̂ = 2 (n̂·û_c) n̂ − û_c and the scene point
//! P = R + d_p r̂. The f64 inputs so rounded are then solved exactly in **double-double**
//! arithmetic (`twofloat`, ≈ 32 digits): the same Gauss–Newton polish as the solvers, generic over
//! [`Real`], started at R — so the truth is the reflection point of the very inputs the solvers
//! get, to ~1e-30, not the construction's R. (Double-double rather than arbitrary precision: the
//! solver code runs unchanged in it, and 106 bits leave ≥ 12 digits of margin over f64 even in the
//! worst family here.)
//!
//! Per family × solver × precision the suite reports the relative error |R − R*| / mirror size,
//! the law residual, the number of solutions (the truth has exactly one), and the first parameter
//! value toward the limit at which the solver fails (wrong count, or error above 1e-9 in f64 /
//! 1e-3 in f32).

use crate::quadric::Mirror;
use crate::real::{Real, V3};
use crate::reflect::problem::{Problem, Target as PTarget};
use crate::reflect::{Precision, Reflection, Solver, Target};
use glam::{DAffine3, DVec3};
use serde::Serialize;
use twofloat::TwoFloat;

/// One configuration with its truth.
#[derive(Clone, Debug)]
pub struct Case {
    pub mirror: Mirror,
    pub eye: DVec3,
    pub target: DVec3,
    /// The reflection point in double-double, rounded to f64 (world frame).
    pub truth: DVec3,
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

/// Builds a case backwards from R (mirror frame) on `mirror` (pose applied to all points).
fn backwards(mirror: Mirror, r: DVec3, tangent: DVec3, alpha: f64, d_c: f64, d_p: f64) -> Case {
    let n = mirror.quadric.normal(r).normalize() * mirror.face.sigma();
    let t = (tangent - n * n.dot(tangent)).normalize();
    let uc = n * alpha.cos() + t * alpha.sin();
    let refl = n * (2.0 * n.dot(uc)) - uc;
    let eye = r + uc * d_c;
    let p = r + refl * d_p;
    // The truth for the f64-rounded inputs, in double-double (mirror frame).
    let s = mirror.surface::<f64>().cast::<TwoFloat>();
    let dd = |v: DVec3| {
        V3::new(
            TwoFloat::from(v.x),
            TwoFloat::from(v.y),
            TwoFloat::from(v.z),
        )
    };
    let prob = Problem::new(s, dd(eye), PTarget::Point(dd(p)));
    let polished = prob.polish(dd(r), 12).point;
    let truth_local = DVec3::new(polished.x.f64(), polished.y.f64(), polished.z.f64());
    let w = mirror.world_from_mirror;
    let e = &mirror.extent;
    let scale = (e.z_max - e.z_min)
        .max(mirror.quadric.c.abs().sqrt())
        .max(1e-300);
    Case {
        mirror,
        eye: w.transform_point3(eye),
        target: w.transform_point3(p),
        truth: w.transform_point3(truth_local),
        scale,
    }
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
    ]
}

/// One solve of one case.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub family: String,
    pub parameter: f64,
    pub solver: String,
    pub precision: String,
    pub solutions: usize,
    /// |R − R*| / mirror size of the returned point nearest the truth (NaN when none).
    pub error: f64,
    pub law_residual_rad: f64,
    pub ok: bool,
}

/// A family's summary for one solver and precision.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub family: String,
    pub parameter: String,
    pub solver: String,
    pub precision: String,
    pub max_error: f64,
    pub max_residual_rad: f64,
    /// The first parameter value (toward the limit) at which the solver failed.
    pub first_failure: Option<f64>,
    pub non_finite: usize,
}

/// Runs the whole catalogue.
pub fn run() -> (Vec<Row>, Vec<Summary>) {
    let mut rows = Vec::new();
    let mut summaries = Vec::new();
    for fam in catalogue() {
        let cases: Vec<(f64, Case)> = fam.values.iter().map(|&v| (v, (fam.build)(v))).collect();
        for solver in Solver::ALL {
            for precision in [Precision::F64, Precision::F32] {
                let tol = if precision == Precision::F64 {
                    1e-9
                } else {
                    1e-3
                };
                let mut s = Summary {
                    family: fam.name.into(),
                    parameter: fam.parameter.into(),
                    solver: solver.name().into(),
                    precision: precision.name().into(),
                    max_error: 0.0,
                    max_residual_rad: 0.0,
                    first_failure: None,
                    non_finite: 0,
                };
                for (v, c) in &cases {
                    let r = c.mirror.reflection_points(
                        solver,
                        precision,
                        c.eye,
                        Target::Point(c.target),
                    );
                    let pts: Vec<(DVec3, f64)> = match &r {
                        Reflection::Visible(p) => {
                            p.iter().map(|q| (q.point, q.residual_rad)).collect()
                        }
                        Reflection::Degenerate(d) => d
                            .vertices
                            .iter()
                            .map(|q| (q.point, q.residual_rad))
                            .collect(),
                        Reflection::NotVisible(_) => Vec::new(),
                    };
                    let nearest = pts.iter().min_by(|a, b| {
                        (a.0 - c.truth)
                            .length()
                            .total_cmp(&(b.0 - c.truth).length())
                    });
                    let (error, residual) = nearest.map_or((f64::NAN, f64::NAN), |(p, res)| {
                        ((*p - c.truth).length() / c.scale, *res)
                    });
                    s.non_finite += pts
                        .iter()
                        .filter(|(p, res)| !p.is_finite() || !res.is_finite())
                        .count();
                    let ok = pts.len() == 1 && error <= tol;
                    if ok {
                        s.max_error = s.max_error.max(error);
                        s.max_residual_rad = s.max_residual_rad.max(residual);
                    } else if s.first_failure.is_none() {
                        s.first_failure = Some(*v);
                    }
                    rows.push(Row {
                        family: fam.name.into(),
                        parameter: *v,
                        solver: solver.name().into(),
                        precision: precision.name().into(),
                        solutions: pts.len(),
                        error,
                        law_residual_rad: residual,
                        ok,
                    });
                }
                summaries.push(s);
            }
        }
    }
    (rows, summaries)
}
