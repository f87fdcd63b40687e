//! The exact fast path for the common case: the convex face (σ = +1) of a sphere, ellipsoid,
//! paraboloid or hyperboloid sheet seen from outside, where a point has at most one reflection
//! point. The answer is exact because it is validated like every other (signed law to 1e-9 rad
//! before the f64 residual is reported; in practice ~1e-16); anything the fast path cannot settle
//! falls back to the Quadric Intersection solver.
//!
//! **Sphere**, in the plane of the centre O, c and P (lengths in units of r, θ from e₁ = ĉ):
//!
//! ```text
//! f(θ) = t̂·â + t̂·b̂ = 0,  R = (cos θ, sin θ), t̂ = (−sin θ, cos θ), a = c − R, b = P − R
//! f(0) > 0 > f(θ_P) on the minor arc, f'(θ) = (t̂·â)²/|a| − (R·a + 1)/|a| + (same for b)
//! ```
//!
//! solved by Newton's method kept inside the bracket [0, θ_P].
//!
//! **Other convex quadrics**: Gauss–Newton on the reflected-ray residual, seeded at the point
//! whose normal bisects the directions of c and P seen from an interior point (centre or focus):
//! the Gauss map `n̂ ↦ X` is explicit, `x = λ n̂ₓ, y = λ n̂_y, A z + B/2 = λ n̂_z` with
//! `λ² = K A / (A (n̂ₓ² + n̂_y²) + n̂_z²)` (A ≠ 0) or `λ = B / (2 n̂_z)` (A = 0).

use super::problem::{Problem, Target};
use super::{NotVisibleReason, Reflection, ReflectionPoint, Solver};
use crate::quadric::QuadricKind;
use crate::real::{Real, V3};
use arrayvec::ArrayVec;

pub fn solve<R: Real>(p: &Problem<R>, check: &Problem<f64>) -> Reflection {
    let applicable = p.occlusion_impossible()
        && p.s.value(p.eye) > R::zero()
        && !matches!(p.classify(), super::problem::Config::Degenerate { .. })
        && p.target_on_mirror().is_none();
    if applicable {
        let attempt = if p.s.kind == QuadricKind::Sphere {
            sphere(p)
        } else {
            gauss_newton(p)
        };
        if let Some((mut r, mut iters)) = attempt {
            let full_accuracy = R::k(if R::NAME == "f64" { 5e-13 } else { 1e-5 });
            let mut residual = p.law_residual(r);
            // The plane basis of the sphere path loses digits when c, O and P are nearly
            // collinear (e₂ from a difference of nearly parallel vectors): one polish restores
            // full accuracy there, and costs nothing elsewhere.
            if residual > full_accuracy {
                let pol = p.polish(r, 8);
                r = pol.point;
                iters += pol.iterations;
                residual = p.law_residual(r);
            }
            let converged = residual <= full_accuracy;
            match p.validate_with_residual(r, residual, false) {
                Ok(()) if converged => {
                    let point = r.to_dvec3();
                    // In f64 the solve's own residual is the reported one; f32 is re-evaluated.
                    let residual_rad = if R::NAME == "f64" {
                        residual.f64()
                    } else {
                        check.law_residual(V3::from_dvec3(point))
                    };
                    let mut v = ArrayVec::new();
                    v.push(ReflectionPoint {
                        point,
                        residual_rad,
                        iterations: iters,
                    });
                    return Reflection::Visible(v);
                }
                // The unique solution of the convex sheet is outside the mirror's extent.
                Err(NotVisibleReason::OutsideExtent) if converged => {
                    return Reflection::NotVisible(NotVisibleReason::OutsideExtent)
                }
                // On a sphere seen from outside, a visible reflection point lies on the minor
                // arc between the directions of c and P, where f has its only root: if that root
                // fails the face test, P is behind the horizon.
                Err(NotVisibleReason::WrongFace) if p.s.kind == QuadricKind::Sphere => {
                    return Reflection::NotVisible(NotVisibleReason::Behind)
                }
                _ => {}
            }
        } else if p.s.kind == QuadricKind::Sphere {
            if let Some(reason) = sphere_hidden(p) {
                return Reflection::NotVisible(reason);
            }
        }
    }
    p.solve_with(Solver::QuadricIntersection, check)
}

/// For a sphere seen from outside: P inside the ball is on the non-reflective side.
fn sphere_hidden<R: Real>(p: &Problem<R>) -> Option<NotVisibleReason> {
    let o = V3::new(R::zero(), R::zero(), -p.s.b * p.s.half());
    let r2 = p.s.c + p.s.b * p.s.b * R::k(0.25);
    match p.target {
        Target::Point(q) if (q - o).length_squared() < r2 => Some(NotVisibleReason::Behind),
        _ => None,
    }
}

/// Bracketed Newton in the plane of the sphere's centre, c and P. Returns R and the iteration
/// count, or `None` when the configuration is not the simple one (collinear, P inside).
#[inline]
fn sphere<R: Real>(p: &Problem<R>) -> Option<(V3<R>, u32)> {
    let one = R::one();
    let o = V3::new(R::zero(), R::zero(), -p.s.b * p.s.half());
    let r = (p.s.c + p.s.b * p.s.b * R::k(0.25)).sqrt();
    let inv_r = one / r;
    let (e1, cl) = (p.eye - o).normalize_len();
    let c1 = cl * inv_r;
    // P in the plane (units of r), or the direction for a point at infinity.
    let (v, finite) = match p.target {
        Target::Point(q) => ((q - o) * inv_r, true),
        Target::Direction(d) => (d, false),
    };
    let p1 = v.dot(e1);
    let (e2, p2) = (v - e1 * p1).normalize_len();
    if !(p2 > R::k(1e-9) * v.length()) || (finite && p1 * p1 + p2 * p2 <= one) {
        return None;
    }
    let theta_p = p2.atan2(p1);
    // Seed: split θ_P by how close each end is (g(d) = d/(d + 1) saturates for far points).
    let gc = (c1 - one) / c1;
    let gp = if finite {
        let d = (p1 * p1 + p2 * p2).sqrt() - one;
        d / (d + one)
    } else {
        one
    };
    let mut th = theta_p * gc / (gc + gp);
    let (mut lo, mut hi) = (R::zero(), theta_p);
    let mut it = 0;
    let tol = R::k(2.0) * R::epsilon() * theta_p;
    loop {
        it += 1;
        let (sn, cs) = th.sin_cos();
        // a = c − R, b = P − R (or b̂ = D), t̂ = (−sin, cos).
        let (ax, ay) = (c1 - cs, -sn);
        let la = len2(ax, ay);
        let ta = (-sn * ax + cs * ay) / la;
        let ra = cs * ax + sn * ay;
        let (tb, dtb) = if finite {
            let (bx, by) = (p1 - cs, p2 - sn);
            let lb = len2(bx, by);
            let tb = (-sn * bx + cs * by) / lb;
            (tb, (tb * tb - (cs * bx + sn * by) - one) / lb)
        } else {
            (-sn * p1 + cs * p2, -(cs * p1 + sn * p2))
        };
        let f = ta + tb;
        let df = (ta * ta - ra - one) / la + dtb;
        if f > R::zero() {
            lo = th
        } else {
            hi = th
        }
        let mut next = th - f / df;
        if !(next > lo && next < hi) {
            next = R::k(0.5) * (lo + hi);
        }
        let done = (next - th).abs() <= tol || it >= 40 || f == R::zero();
        th = next;
        if done {
            break;
        }
    }
    let (sn, cs) = th.sin_cos();
    Some((o + (e1 * cs + e2 * sn) * r, it))
}

/// Gauss–Newton from the Gauss-map seed (convex, non-spherical quadrics).
fn gauss_newton<R: Real>(p: &Problem<R>) -> Option<(V3<R>, u32)> {
    let s = &p.s;
    let h = s.half();
    let interior = match s.kind {
        QuadricKind::Paraboloid => -s.c / s.b - s.b * R::k(0.25), // focus
        QuadricKind::HyperboloidTwoSheets => {
            let z0 = -s.b / (R::k(2.0) * s.a);
            let k = s.c + s.b * s.b / (R::k(4.0) * s.a);
            let f = (k / s.a - k).sqrt(); // √(a² + b²): centre-to-focus distance
            let mid = h * (s.z_min + s.z_max);
            if mid > z0 {
                z0 + f
            } else {
                z0 - f
            }
        }
        _ => -s.b / (R::k(2.0) * s.a), // centre
    };
    let o = V3::new(R::zero(), R::zero(), interior);
    let dir_p = match p.target {
        Target::Point(q) => (q - o).normalize(),
        Target::Direction(d) => d,
    };
    let n = ((p.eye - o).normalize() + dir_p).normalize();
    let seed = gauss_map_point(p, n)?;
    let mut pol = p.polish(seed, 30);
    // A point close to the mirror reflects next to its foot point: try that seed too.
    if let Target::Point(q) = p.target {
        let foot = p.retract(q);
        if pol.residual > R::k(1e-6) && (foot - q).length() < R::k(0.25) * s.scale {
            let alt = p.polish(foot, 30);
            if alt.residual < pol.residual {
                pol = alt;
            }
        }
    }
    Some((pol.point, pol.iterations))
}

/// The surface point whose outward (σ = +1) normal is the unit vector `n`, if any.
fn gauss_map_point<R: Real>(p: &Problem<R>, n: V3<R>) -> Option<V3<R>> {
    let s = &p.s;
    let h = s.half();
    let hn = n.x * n.x + n.y * n.y;
    let lam = if s.a == R::zero() {
        if n.z == R::zero() {
            return None;
        }
        h * s.b / n.z
    } else {
        let k = s.c + s.b * s.b / (R::k(4.0) * s.a);
        let den = s.a * hn + n.z * n.z;
        let l2 = k * s.a / den;
        if !(l2 > R::zero()) {
            return None;
        }
        l2.sqrt()
    };
    if !(lam > R::zero()) {
        return None;
    }
    let (x, y) = (lam * n.x, lam * n.y);
    let z = if s.a == R::zero() {
        (s.c - x * x - y * y) / s.b
    } else {
        (lam * n.z - h * s.b) / s.a
    };
    let r = V3::new(x, y, z);
    r.is_finite().then_some(r)
}

/// √(x² + y²), falling back to `hypot` only when the squares leave the normal range.
#[inline(always)]
fn len2<R: Real>(x: R, y: R) -> R {
    let l2 = x * x + y * y;
    if l2.is_normal() && l2 < R::max_value() {
        l2.sqrt()
    } else {
        x.hypot(y)
    }
}
