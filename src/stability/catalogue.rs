//! The families of hard configurations and how each case's truth is found (see [`super`]).

use super::*;

pub(super) fn dd(v: DVec3) -> V3<Dd> {
    V3::new(Dd::new(v.x), Dd::new(v.y), Dd::new(v.z))
}

pub(super) fn dd_target(t: Target) -> Source<Dd> {
    match t {
        Target::Point(p) => Source::Point(dd(p)),
        Target::Direction(d) => Source::Direction(dd(d.normalize())),
    }
}

/// The unit normal toward the reflective side at R (mirror frame), the unit camera direction at
/// angle `alpha` from it toward `tangent`, and the reflected direction.
pub(super) fn incidence(
    mirror: &Mirror,
    r: DVec3,
    tangent: DVec3,
    alpha: f64,
) -> (DVec3, DVec3, DVec3) {
    let n = mirror.quadric.normal(r).normalize() * mirror.face.sigma();
    let t = (tangent - n * n.dot(tangent)).normalize();
    let uc = n * alpha.cos() + t * alpha.sin();
    (n, uc, n * (2.0 * n.dot(uc)) - uc)
}

/// The mirror's size for relative errors.
pub(super) fn mirror_scale(mirror: &Mirror) -> f64 {
    let e = &mirror.extent;
    (e.z_max - e.z_min)
        .max(mirror.quadric.c.abs().sqrt())
        .max(1e-300)
}

/// A case from mirror-frame inputs and mirror-frame truth (the pose is applied to all).
pub(super) fn finish(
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
pub(super) fn polished_truth(mirror: &Mirror, eye: DVec3, target: Target, seed: DVec3) -> DVec3 {
    let s = mirror.surface::<f64>().cast::<Dd>();
    let prob = Problem::new(s, dd(eye), dd_target(target));
    prob.polish(dd(seed), 12).point.to_dvec3()
}

/// Builds a one-solution case backwards from R (mirror frame) on `mirror`; `d_p = ∞` makes the
/// target the point at infinity in the reflected direction.
pub(super) fn backwards(
    mirror: Mirror,
    r: DVec3,
    tangent: DVec3,
    alpha: f64,
    d_c: f64,
    d_p: f64,
) -> Case {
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
pub(super) fn sphere_plane_truth(
    mirror: &Mirror,
    eye: DVec3,
    target: DVec3,
    near: Option<DVec3>,
    fallback: DVec3,
) -> (Vec<DVec3>, Option<f64>) {
    let s: Surface<Dd> = mirror.surface::<f64>().cast();
    let prob = Problem::new(s, dd(eye), Source::Point(dd(target)));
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

pub(super) fn unit_sphere() -> Mirror {
    Mirror::sphere(1.0).expect("valid")
}

/// The unit sphere's case at R = (0.6, 0, 0.8), camera at angle `alpha` from the normal.
pub(super) fn sphere_case(alpha: f64, d_c: f64, d_p: f64) -> Case {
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
pub(super) fn fold_case(delta: f64) -> Case {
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
pub(super) fn ring_case(delta: f64) -> Case {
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
    let mut all = distance_and_grazing_families();
    all.extend(shape_limit_families());
    all.extend(axis_and_fold_families());
    all
}

/// Grazing incidence and extreme distances of P and c (sphere, ellipsoid).
fn distance_and_grazing_families() -> Vec<Family> {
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
    ]
}

/// Shapes at the limits between kinds: ellipsoids near a sphere, quadrics near a paraboloid, very flat and far mirrors.
fn shape_limit_families() -> Vec<Family> {
    let decades = |a: i32, b: i32| -> Vec<f64> { (a..=b).map(|k| 10f64.powi(k)).collect() };
    vec![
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
    ]
}

/// Configurations near the axis, near the surface, at infinity, and where solutions merge or a ring breaks.
fn axis_and_fold_families() -> Vec<Family> {
    let decades = |a: i32, b: i32| -> Vec<f64> { (a..=b).map(|k| 10f64.powi(k)).collect() };
    vec![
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
