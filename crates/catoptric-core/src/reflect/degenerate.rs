//! The degenerate configuration: c and P on one axis of symmetry, where S ≡ 0 (docs/math.md §2, §5).
//! Solutions are the vertices (where the axis meets the mirror: normal incidence) and, on concave
//! parts, whole rings about the axis. We solve the meridian problem of one plane through the axis
//! exactly (the planar polynomial) and report each off-axis solution as a ring, never as NaN.
//! For a sphere every line through its centre is an axis, so "c, centre and P collinear" is this
//! case too.

use super::polynomial::meridian;
use super::problem::{Problem, Source};
use super::{Candidates, DegenerateReflection, ReflectionPoint, Reflections, Ring};
use crate::quadric::{QuadricKind, Surface};
use crate::real::{Real, V3};
use arrayvec::ArrayVec;

/// Ring samples tested for visibility.
const RING_SAMPLES: usize = 64;

pub fn solve<R: Real>(
    p: &Problem<R>,
    origin: V3<R>,
    axis: V3<R>,
    check: &Problem<f64>,
) -> Reflections {
    // Work in a frame whose z axis is the symmetry axis through `origin`.
    let e1 = axis.any_orthonormal();
    let e2 = axis.cross(e1);
    let to_local = |x: V3<R>| {
        let d = x - origin;
        V3::new(d.dot(e1), d.dot(e2), d.dot(axis))
    };
    let to_mirror = |x: V3<R>| origin + e1 * x.x + e2 * x.y + axis * x.z;
    let local_surface = if p.s.kind == QuadricKind::Sphere {
        let r2 = p.s.c + p.s.b * p.s.b * R::k(0.25);
        let r = r2.sqrt();
        Surface {
            a: R::one(),
            b: R::zero(),
            c: r2,
            z_min: -r,
            z_max: r,
            aperture_squared: R::infinity(),
            ..p.s
        }
    } else {
        p.s
    };
    let target = match p.target {
        Source::Point(q) => Source::Point(to_local(q)),
        Source::Direction(d) => Source::Direction(V3::new(d.dot(e1), d.dot(e2), d.dot(axis))),
    };
    let local = Problem::new(local_surface, to_local(p.eye), target);
    let check_occlusion = !p.occlusion_impossible();
    let mut out = DegenerateReflection::default();

    // Vertices: the axis meets the mirror where A z² + B z − C = 0.
    let s = &local.s;
    let vz: ArrayVec<f64, 2> = super::roots::quadratic_roots(s.a.f64(), s.b.f64(), -s.c.f64());
    for z in vz {
        let v = to_mirror(V3::new(R::zero(), R::zero(), R::k(z)));
        if p.validate(v, check_occlusion).is_ok() && !out.vertices.is_full() {
            let point = v.to_dvec3();
            let mut rp = ReflectionPoint::evaluated(
                check,
                point,
                check.law_residual(V3::from_dvec3(point)),
                0,
                super::problem::unit_roundoff::<R>(),
            );
            // c and P were taken to be on the axis: R carries their (first-order) distance
            // from it.
            let off_axis = |x: V3<R>| {
                let d = x - origin;
                (d - axis * d.dot(axis)).length().f64()
            };
            let target_offset = match p.target {
                Source::Point(q) => off_axis(q),
                Source::Direction(d) => (d - axis * d.dot(axis)).length().f64(),
            };
            rp.sensitivity.error +=
                rp.sensitivity.to_eye * off_axis(p.eye) + rp.sensitivity.to_target * target_offset;
            out.vertices.push(rp);
        }
    }

    // Rings: off-axis solutions of the meridian problem in the local x–z plane.
    let mut cands: Candidates<R> = ArrayVec::new();
    let (lo, hi) = local.search_interval();
    meridian(
        &local,
        V3::new(R::one(), R::zero(), R::zero()),
        lo,
        hi,
        &mut cands,
    );
    let scale = local.s.scale;
    for c in cands {
        let rho = c.x.abs();
        if rho <= R::k(1e-9) * scale || out.rings.is_full() {
            continue;
        }
        if out.rings.iter().any(|r| {
            (r.radius - rho.f64()).abs() <= 1e-7 * scale.f64()
                && (to_local(V3::from_dvec3(r.center)).z.f64() - c.z.f64()).abs()
                    <= 1e-7 * scale.f64()
        }) {
            continue;
        }
        if local.law_residual(c) > local.law_tolerance(c) {
            continue;
        }
        let mut visible = 0;
        let mut sample = None;
        for i in 0..RING_SAMPLES {
            let phi = R::k(std::f64::consts::TAU * i as f64 / RING_SAMPLES as f64);
            let (sn, cs) = phi.sin_cos();
            let x = to_mirror(V3::new(rho * cs, rho * sn, c.z));
            if p.validate(x, check_occlusion).is_ok() {
                visible += 1;
                sample.get_or_insert(x);
            }
        }
        if let Some(x) = sample {
            let point = x.to_dvec3();
            out.rings.push(Ring {
                center: to_mirror(V3::new(R::zero(), R::zero(), c.z)).to_dvec3(),
                axis: axis.to_dvec3(),
                radius: rho.f64(),
                sample: point,
                residual_rad: check.law_residual(V3::from_dvec3(point)),
                visible_fraction: visible as f64 / RING_SAMPLES as f64,
            });
        }
    }
    Reflections::Degenerate(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;
    use crate::reflect::problem::Structure;

    fn on_axis(p: &Problem<f64>) -> Reflections {
        let Structure::Degenerate { origin, axis } = p.classify() else {
            panic!("not degenerate: {:?}", p.classify());
        };
        solve(p, origin, axis, p)
    }

    /// c and P on a sphere's line through its centre: normal incidence at the vertex facing
    /// them, |R| = r.
    #[test]
    fn on_the_axis_of_a_convex_sphere_the_vertex_reflects() {
        let s = mirror(CASES[0], Face::Positive).surface::<f64>();
        let r = s.c.sqrt();
        let dir = V3::new(0.3, -0.4, 0.2).normalize();
        let p = Problem::new(s, dir * (4.0 * r), Source::Point(dir * (2.0 * r)));
        let Reflections::Degenerate(d) = on_axis(&p) else {
            panic!("{:?}", on_axis(&p));
        };
        assert!(d.rings.is_empty(), "{d:?}");
        assert_eq!(d.vertices.len(), 1, "{d:?}");
        let v = V3::from_dvec3(d.vertices[0].point);
        assert!((v - dir * r).length() < 1e-14, "{v:?}");
    }

    /// Inside a paraboloid, c on the axis and P where the reflected ray from a chosen R crosses
    /// the axis: the whole circle through R reflects (a ring of radius ρ(z_R) at height z_R).
    #[test]
    fn inside_a_paraboloid_a_planted_circle_is_a_ring() {
        let s = mirror(CASES[4], Face::Negative).surface::<f64>();
        let z = 0.4;
        let rho = s.radius_squared_at(z).sqrt();
        let r = V3::new(rho, 0.0, z);
        let eye = V3::new(0.0, 0.0, 1.5);
        let n = s.normal(r).normalize() * s.sigma;
        let uc = (eye - r).normalize();
        let up = n * (2.0 * n.dot(uc)) - uc;
        assert!(up.x < 0.0, "the reflected ray runs toward the axis");
        let point = r + up * (-rho / up.x);
        let p = Problem::new(s, eye, Source::Point(point));
        let Reflections::Degenerate(d) = on_axis(&p) else {
            panic!("{:?}", on_axis(&p));
        };
        let ring = d
            .rings
            .iter()
            .find(|g| (g.center.z - z).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no ring at z = {z}: {d:?}"));
        assert!((ring.radius - rho).abs() < 1e-9, "{ring:?}");
        assert!(
            ring.residual_rad < 1e-9 && ring.visible_fraction == 1.0,
            "{ring:?}"
        );
    }
}
