//! The exact fast path for the common case: the convex face (σ = +1) of a sphere, ellipsoid,
//! paraboloid or hyperboloid sheet seen from outside, where a point has at most one reflection
//! point. The answer is exact because it is validated like every other (signed law to 1e-9 rad
//! before the f64 residual is reported; in practice ~1e-16); anything the fast path cannot settle
//! falls back to the polynomial solver (which finds every solution, and faster than the curve
//! search).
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

use super::problem::{Problem, Source};
use super::{NotVisibleReason, ReflectionPoint, Reflections, Solver};
use crate::quadric::QuadricKind;
use crate::real::{hypot as len2, Real, V3};
use arrayvec::ArrayVec;

pub fn solve<R: Real>(p: &Problem<R>, check: &Problem<f64>) -> Reflections {
    if p.occlusion_impossible() && p.s.value(p.eye) > R::zero() {
        if p.s.kind == QuadricKind::Sphere {
            if let Some(done) = sphere(p, check) {
                return done;
            }
        } else if !matches!(p.classify(), super::problem::Structure::Degenerate { .. })
            && p.target_on_mirror().is_none()
        {
            if p.target_point().is_none_or(|q| p.s.value(q) > R::zero()) && p.segment_enters_body()
            {
                return Reflections::NotVisible(NotVisibleReason::Behind);
            }
            if let Some((r, iters)) = gauss_newton(p) {
                if let Some(done) = settle(p, check, r, iters, false) {
                    return done;
                }
            }
        }
    }
    super::driver::solve_by_candidates(p, Solver::Polynomial, check)
}

/// Polishes once more if needed, validates, and turns a converged fast-path point into the
/// answer; `None` when the point is not settled (the caller falls back).
#[inline]
fn settle<R: Real>(
    p: &Problem<R>,
    check: &Problem<f64>,
    mut r: V3<R>,
    mut iters: u32,
    sphere: bool,
) -> Option<Reflections> {
    let full_accuracy = R::k(if R::AT_LEAST_F64 { 5e-13 } else { 1e-5 });
    let mut residual = p.law_residual(r);
    // The plane basis of the sphere path loses digits when c, O and P are nearly collinear (e₂
    // from a difference of nearly parallel vectors): one polish restores full accuracy there, and
    // costs nothing elsewhere.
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
            let residual_rad = if R::AT_LEAST_F64 {
                residual.f64()
            } else {
                check.law_residual(V3::from_dvec3(point))
            };
            let mut v = ArrayVec::new();
            v.push(ReflectionPoint::evaluated(
                check,
                point,
                residual_rad,
                iters,
                super::problem::unit_roundoff::<R>(),
            ));
            Some(Reflections::Visible(v))
        }
        // The unique solution of the convex sheet is outside the mirror's extent.
        Err(NotVisibleReason::OutsideExtent) if converged => {
            Some(Reflections::NotVisible(NotVisibleReason::OutsideExtent))
        }
        // On a sphere seen from outside, a visible reflection point lies on the minor arc between
        // the directions of c and P, where f has its only root: if that root fails the face
        // test, P is behind the horizon.
        Err(NotVisibleReason::WrongFace) if sphere => {
            Some(Reflections::NotVisible(NotVisibleReason::Behind))
        }
        _ => None,
    }
}

/// The sphere seen from outside, in the plane of its centre O, c and P (lengths in units of r):
/// Newton's method on f in the rational parameter `t = tan(θ/2)`,
/// `R = ((1 − t²), 2t)/(1 + t²)`, `dθ/dt = 2/(1 + t²)`, kept inside the bracket
/// `[0, tan(θ_P/2)]` (no trigonometry in the loop). `None` when the configuration is not the
/// simple one (c, O, P collinear; P on the sphere) and the general machinery must decide.
#[inline]
fn sphere<R: Real>(p: &Problem<R>, check: &Problem<f64>) -> Option<Reflections> {
    let one = R::one();
    let two = R::k(2.0);
    let o = V3::new(R::zero(), R::zero(), -p.s.b * p.s.half());
    let r = (p.s.c + p.s.b * p.s.b * R::k(0.25)).sqrt();
    let inv_r = one / r;
    let (e1, cl) = (p.eye - o).normalize_len();
    let c1 = cl * inv_r;
    // P in the plane (units of r), or the direction for a point at infinity.
    let (v, finite) = match p.target {
        Source::Point(q) => ((q - o) * inv_r, true),
        Source::Direction(d) => (d, false),
    };
    let vl = v.length();
    let p1 = v.dot(e1);
    let (e2, p2) = (v - e1 * p1).normalize_len();
    if !(c1 > one) || !(p2 > R::k(1e-9) * vl) {
        return None;
    }
    if finite && !(vl > one + R::k(8.0) * R::epsilon()) {
        // Inside the ball: the non-reflective side. On the sphere: the general rules.
        return (vl < one - R::k(8.0) * R::epsilon())
            .then_some(Reflections::NotVisible(NotVisibleReason::Behind));
    }
    // tan(θ_P/2) without cancellation, and the seed: θ_P split by how close each end is
    // (g(d) = d/(d + 1) saturates for far points).
    let t_p = if p1 >= R::zero() {
        p2 / (vl + p1)
    } else {
        (vl - p1) / p2
    };
    let theta_p = two * t_p.atan();
    let gc = (c1 - one) / c1;
    let gp = if finite { (vl - one) / vl } else { one };
    // The seed tan(w θ_P/2), w = g_c/(g_c + g_p). (A trigonometry-free half-angle approximation
    // of it was ≈ 12 % faster in `bench solvers`, 5.0 vs 4.5 M points/s, but lost f32 solutions
    // from grazing n̂·û_c = 1e-5 instead of 1e-7.)
    let mut t = (R::k(0.5) * theta_p * gc / (gc + gp)).tan();
    let (mut lo, mut hi) = (R::zero(), t_p);
    let tol = two * R::epsilon() * theta_p;
    let mut it = 0;
    let (mut cs, mut sn);
    loop {
        it += 1;
        let t2 = t * t;
        let den = one / (one + t2);
        cs = (one - t2) * den;
        sn = two * t * den;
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
        // df/dθ, and the Newton step in t (dθ/dt = 2/(1 + t²)).
        let df = (ta * ta - ra - one) / la + dtb;
        if f == R::zero() {
            break;
        }
        if f > R::zero() {
            lo = t
        } else {
            hi = t
        }
        let mut next = t - f / (df * two * den);
        if !(next > lo && next < hi) {
            next = R::k(0.5) * (lo + hi);
        }
        let step_theta = two * (next - t).abs() * den;
        let done = step_theta <= tol || it >= 60;
        t = next;
        if done {
            break;
        }
    }
    let t2 = t * t;
    let den = one / (one + t2);
    cs = (one - t2) * den;
    sn = two * t * den;
    // The face test in the plane, R·(c − R) > 0 and R·(P − R) > 0 (R·D > 0 for a direction):
    // when the root clearly fails it, P is behind the horizon and nothing needs polishing. Near
    // zero (grazing) the full test in `settle` decides.
    let margin = R::k(-64.0) * R::epsilon();
    let toward_p = p1 * cs + p2 * sn - if finite { one } else { R::zero() };
    if c1 * cs - one < margin || toward_p < margin {
        return Some(Reflections::NotVisible(NotVisibleReason::Behind));
    }
    settle(p, check, o + (e1 * cs + e2 * sn) * r, it, true)
}

/// Gauss–Newton from the Gauss-map seed (convex, non-spherical quadrics).
fn gauss_newton<R: Real>(p: &Problem<R>) -> Option<(V3<R>, u32)> {
    let s = &p.s;
    let o = V3::new(R::zero(), R::zero(), s.interior_point_z());
    let dir_p = match p.target {
        Source::Point(q) => (q - o).normalize(),
        Source::Direction(d) => d,
    };
    let n = ((p.eye - o).normalize() + dir_p).normalize();
    let seed = gauss_map_point(p, n)?;
    let mut pol = p.polish(seed, 30);
    // A point close to the mirror reflects next to its foot point: try that seed too.
    if let Source::Point(q) = p.target {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;
    use crate::reflect::planted::seeded;

    /// On a convex face seen from outside a visible point has exactly one reflection point: the
    /// planted one, to rounding, from the sphere's bracketed Newton and the other quadrics'
    /// Gauss-map seed alike.
    #[test]
    fn a_convex_face_seen_from_outside_gives_the_one_planted_point() {
        let mut checked = 0;
        for pl in seeded(10, 41, false) {
            let p = pl.problem();
            let convex_outside = p.occlusion_impossible() && p.s.value(p.eye) > 0.0;
            if !convex_outside || p.validate(pl.r, false).is_err() {
                continue;
            }
            checked += 1;
            let Reflections::Visible(found) = solve(&p, &p) else {
                panic!("nothing found at {pl:?}: {:?}", solve(&p, &p));
            };
            assert_eq!(found.len(), 1, "{found:?} at {pl:?}");
            let miss = (V3::from_dvec3(found[0].point) - pl.r).length() / p.s.scale;
            assert!(miss < 1e-12, "{miss:e} from the planted point at {pl:?}");
            assert!(found[0].residual_rad < 1e-14);
        }
        assert!(checked >= 20, "only {checked} convex configurations");
    }

    /// When the segment c–P passes through the convex body, no ray from P reaches c by the
    /// outside face: `behind`, without a search.
    #[test]
    fn a_segment_through_the_body_is_behind() {
        for case in [CASES[0], CASES[2], CASES[4]] {
            let s = mirror(case, Face::Positive).surface::<f64>();
            let mid = V3::new(0.0, 0.0, s.interior_point_z());
            let d = V3::new(1.0, 0.3, 0.2).normalize() * (3.0 * s.scale);
            // Off the line through the centre (a sphere's axis there), still through the body.
            let aside = V3::new(0.0, 0.05, 0.0) * s.scale;
            let p = Problem::new(s, mid + d, Source::Point(mid - d + aside));
            assert!(p.segment_enters_body());
            assert_eq!(
                solve(&p, &p),
                Reflections::NotVisible(NotVisibleReason::Behind),
                "{case:?}"
            );
        }
    }
}
