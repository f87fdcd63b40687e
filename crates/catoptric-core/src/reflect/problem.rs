//! One reflection problem (mirror, camera centre, target) in the mirror frame and precision `R`,
//! with what every solver shares: residuals, the Gauss–Newton polish, the visibility tests,
//! deduplication, and the classification into the cases of docs/math.md §2 and §5.

mod validate;

use super::NotVisibleReason;
use super::{Candidates, ReflectionPoint, Reflections, MAX_CANDIDATES, MAX_SOLUTIONS};
use crate::quadric::{QuadricKind, Surface};
use crate::real::{angle_between, Real, V3};
use arrayvec::ArrayVec;

/// Where the light comes from, in the solver's precision: the point P, or a direction toward a
/// point at infinity — the public [`crate::reflect::Target`] converted (directions normalised).
#[derive(Clone, Copy, Debug)]
pub enum Source<R> {
    Point(V3<R>),
    /// Unit direction from the mirror toward a point at infinity.
    Direction(V3<R>),
}

/// Which special structure the configuration has (docs/math.md §2, §5).
#[derive(Clone, Copy, Debug)]
pub enum Structure<R> {
    /// A sphere: the plane through its centre `o`, c and P (basis `e1` toward c, `e2` in-plane).
    SpherePlane {
        o: V3<R>,
        e1: V3<R>,
        e2: V3<R>,
    },
    /// c and P on one axis of symmetry (S ≡ 0): vertex and rings. For a sphere the axis is the
    /// line through its centre and c.
    Degenerate {
        origin: V3<R>,
        axis: V3<R>,
    },
    /// c, P and the axis coplanar (c or P on the axis, line c–P ∥ axis, or a common meridian
    /// plane): the meridian plane spanned by the unit horizontal `e` and the axis. When the line
    /// c–P crosses the axis at height `k`, the horizontal circle at `z* = (k + B/2)/(1 − A)` is
    /// also part of S and can carry an off-plane pair of solutions.
    Meridian {
        e: V3<R>,
        crossing_circle_z: Option<R>,
    },
    General,
}

/// A reflection problem in the mirror frame.
#[derive(Clone, Copy, Debug)]
pub struct Problem<R> {
    pub s: Surface<R>,
    pub eye: V3<R>,
    pub target: Source<R>,
}

/// The residual ε = û_P − r̂ linearised at a point R: unit normal n̂ (and |n|), unit directions
/// to c and P with their distances, μ = n̂·û_c and a tangent basis (t₁, t₂).
#[derive(Clone, Copy, Debug)]
pub struct Linearization<R> {
    a: R,
    pub nh: V3<R>,
    pub nl: R,
    pub uc: V3<R>,
    pub lc: R,
    pub up: V3<R>,
    /// `+∞` for a direction target.
    pub lp: R,
    pub mu: R,
    pub t1: V3<R>,
    pub t2: V3<R>,
}

impl<R: Real> Linearization<R> {
    /// The directional derivative `Dε · v` of ε as a function of R (c, P and the surface fixed):
    ///
    /// ```text
    /// dû_c = −(I − û_c û_cᵀ) v / |c − R|        dn̂ = (I − n̂ n̂ᵀ) diag(1, 1, A) v / |n|
    /// dr̂  = 2 (dn̂·û_c + n̂·dû_c) n̂ + 2 (n̂·û_c) dn̂ − dû_c        dε = dû_P − dr̂
    /// ```
    #[inline(always)]
    pub fn d_eps(&self, v: V3<R>) -> V3<R> {
        let two = R::k(2.0);
        let duc = (v - self.uc * self.uc.dot(v)) * (-R::one() / self.lc);
        let dup = if self.lp.is_finite() {
            (v - self.up * self.up.dot(v)) * (-R::one() / self.lp)
        } else {
            V3::zero()
        };
        let dn = V3::new(v.x, v.y, self.a * v.z);
        let dnh = (dn - self.nh * self.nh.dot(dn)) / self.nl;
        let dmu = dnh.dot(self.uc) + self.nh.dot(duc);
        let dr = self.nh * (two * dmu) + dnh * (two * self.mu) - duc;
        dup - dr
    }
}

/// Result of polishing one candidate.
#[derive(Clone, Copy, Debug)]
pub struct Polished<R> {
    pub point: V3<R>,
    pub iterations: u32,
    pub residual: R,
}

impl<R: Real> Problem<R> {
    pub fn new(s: Surface<R>, eye: V3<R>, target: Source<R>) -> Self {
        Self { s, eye, target }
    }

    pub fn inputs_finite(&self) -> bool {
        self.eye.is_finite()
            && match self.target {
                Source::Point(p) => p.is_finite(),
                Source::Direction(d) => d.is_finite() && d.length_squared() > R::zero(),
            }
    }

    /// The point P (or, for a direction, `None`).
    pub fn target_point(&self) -> Option<V3<R>> {
        match self.target {
            Source::Point(p) => Some(p),
            Source::Direction(_) => None,
        }
    }

    /// `(û_P, |P − R|)` at R (distance `+∞` for a direction target).
    #[inline(always)]
    pub fn u_target(&self, r: V3<R>) -> (V3<R>, R) {
        match self.target {
            Source::Point(p) => (p - r).normalize_len(),
            Source::Direction(d) => (d, R::infinity()),
        }
    }

    /// The reflected camera direction at R: `r̂ = 2 (n̂·û_c) n̂ − û_c`.
    #[inline(always)]
    pub fn reflected_direction(&self, r: V3<R>) -> V3<R> {
        let n = self.s.normal(r).normalize();
        let uc = (self.eye - r).normalize();
        n * (R::k(2.0) * n.dot(uc)) - uc
    }

    /// The signed law residual ∠(û_P, r̂) in radians.
    #[inline(always)]
    pub fn law_residual(&self, r: V3<R>) -> R {
        angle_between(self.u_target(r).0, self.reflected_direction(r))
    }

    /// The equal-angle residual `n̂·û_c − n̂·û_P` used by the curve searches: zero at reflection
    /// points and where the line c–P pierces the mirror (û_c = û_P), nonzero at anti-reflections.
    #[inline(always)]
    pub fn equal_angle_residual(&self, r: V3<R>) -> R {
        let n = self.s.normal(r).normalize();
        n.dot((self.eye - r).normalize()) - n.dot(self.u_target(r).0)
    }

    /// Moves `x` onto the surface along the normal at `x`: `x + s n(x)` with the root `s` of
    /// smallest magnitude (a stable quadratic).
    #[inline(always)]
    pub fn retract(&self, x: V3<R>) -> V3<R> {
        let n = self.s.normal(x);
        let (ts, k) = self.s.ray_roots(x, n);
        match k {
            0 => x,
            1 => x + n * ts[0],
            _ => {
                x + n * if ts[0].abs() < ts[1].abs() {
                    ts[0]
                } else {
                    ts[1]
                }
            }
        }
    }

    /// Gauss–Newton on the reflected-ray residual `ε(R) = û_P − r̂` (3 equations, 2 unknowns in
    /// the tangent plane), with analytic Jacobian, backtracking, and retraction onto the surface
    /// after every step. This residual is well conditioned up to grazing incidence, where the
    /// Fermat/Lagrange system's condition grows as 1/(n̂·û_c) (docs/math.md §5).
    ///
    /// ```text
    /// dû_c = −(I − û_c û_cᵀ) v / |c − R|        dn̂ = (I − n̂ n̂ᵀ) diag(1, 1, A) v / |n|
    /// dr̂  = 2 (dn̂·û_c + n̂·dû_c) n̂ + 2 (n̂·û_c) dn̂ − dû_c        dε = dû_P − dr̂
    /// ```
    pub fn polish(&self, start: V3<R>, max_iterations: u32) -> Polished<R> {
        let mut r = self.retract(start);
        let mut eps = self.eps(r);
        let mut norm = eps.length();
        let step_tol = R::k(4.0) * R::epsilon() * (self.s.scale + r.max_abs());
        // Converged when |ε| is at rounding level: a few ulp in f64 (an iteration more gains
        // nothing measurable there); one ulp in f32, whose error the stability suite tracks.
        let done = R::k(if R::AT_LEAST_F64 { 4.0 } else { 1.0 }) * R::epsilon();
        let mut it = 0;
        while it < max_iterations {
            it += 1;
            if !(norm > done) {
                break;
            }
            let lin = self.linearize(r);
            let (t1, t2) = (lin.t1, lin.t2);
            let j1 = lin.d_eps(t1);
            let j2 = lin.d_eps(t2);
            let (a11, a12, a22) = (j1.dot(j1), j1.dot(j2), j2.dot(j2));
            let (b1, b2) = (-j1.dot(eps), -j2.dot(eps));
            let det = a11 * a22 - a12 * a12;
            if !(det.abs() > R::zero()) || !det.is_finite() {
                break;
            }
            let d1 = (b1 * a22 - b2 * a12) / det;
            let d2 = (a11 * b2 - a12 * b1) / det;
            let mut step = t1 * d1 + t2 * d2;
            // Never jump further than a fraction of the mirror at once.
            let max_step = R::k(0.5) * self.s.scale;
            let sl = step.length();
            if sl > max_step {
                step = step * (max_step / sl);
            }
            // Backtracking: accept the first step length that does not increase |ε|.
            let mut accepted = false;
            for _ in 0..12 {
                let cand = self.retract(r + step);
                let e2 = self.eps(cand);
                let n2 = e2.length();
                if n2 <= norm || n2 <= R::k(4.0) * R::epsilon() {
                    r = cand;
                    eps = e2;
                    norm = n2;
                    accepted = true;
                    break;
                }
                step = step * R::k(0.5);
            }
            if !accepted || step.length() <= step_tol {
                break;
            }
        }
        Polished {
            point: r,
            iterations: it,
            residual: norm,
        }
    }

    /// The quantities at `r` that the derivative of ε needs (see [`Linearization::d_eps`]).
    #[inline(always)]
    pub fn linearize(&self, r: V3<R>) -> Linearization<R> {
        let (nh, nl) = self.s.normal(r).normalize_len();
        let (uc, lc) = (self.eye - r).normalize_len();
        let (up, lp) = self.u_target(r);
        let t1 = nh.any_orthonormal();
        Linearization {
            a: self.s.a,
            nh,
            nl,
            uc,
            lc,
            up,
            lp,
            mu: nh.dot(uc),
            t1,
            t2: nh.cross(t1),
        }
    }

    /// `ε = û_P − r̂`.
    #[inline(always)]
    pub fn eps(&self, r: V3<R>) -> V3<R> {
        self.u_target(r).0 - self.reflected_direction(r)
    }

    /// The acceptance tolerance of the law residual: far below what a wrong point gives, far above
    /// the rounding of the directions (≈ eps·|X|/distance, docs/math.md §4.5).
    pub fn law_tolerance(&self, r: V3<R>) -> R {
        let lc = (self.eye - r).length();
        let lp = self.u_target(r).1;
        let base = if R::AT_LEAST_F64 {
            R::k(1e-9)
        } else {
            R::k(2e-3)
        };
        base + R::k(256.0) * R::epsilon() * (self.eye.max_abs() + self.s.scale + r.max_abs())
            / lc.min(lp)
    }

    /// The case of the configuration (docs/math.md §2 and §5).
    pub fn classify(&self) -> Structure<R> {
        let s = &self.s;
        let tol = if R::AT_LEAST_F64 {
            R::k(1e-10)
        } else {
            R::k(1e-5)
        };
        let c = self.eye;
        if s.kind == QuadricKind::Sphere {
            let o = V3::new(R::zero(), R::zero(), -s.b * s.half());
            let (e1, _) = (c - o).normalize_len();
            let v = match self.target {
                Source::Point(p) => p - o,
                Source::Direction(d) => d,
            };
            let along = v - e1 * e1.dot(v);
            let (e2, l2) = along.normalize_len();
            if l2 <= tol * v.length() {
                return Structure::Degenerate {
                    origin: o,
                    axis: e1,
                };
            }
            return Structure::SpherePlane { o, e1, e2 };
        }
        let ch = c.x.hypot(c.y);
        let c_on_axis = ch <= tol * (c.max_abs() + s.scale);
        // Horizontal part of P, or of the target direction.
        let (th, t_on_axis, tx, ty) = match self.target {
            Source::Point(p) => {
                let h = p.x.hypot(p.y);
                (h, h <= tol * (p.max_abs() + s.scale), p.x, p.y)
            }
            Source::Direction(d) => {
                let h = d.x.hypot(d.y);
                (h, h <= tol, d.x, d.y)
            }
        };
        let z_axis = V3::new(R::zero(), R::zero(), R::one());
        let origin = V3::zero();
        if c_on_axis && t_on_axis {
            return Structure::Degenerate {
                origin,
                axis: z_axis,
            };
        }
        // m_z = det[e_z, c, P]: zero iff c, P and the axis are coplanar.
        let (dx, dy) = match self.target {
            Source::Point(p) => (p.x - c.x, p.y - c.y),
            Source::Direction(d) => (d.x, d.y),
        };
        let mz = c.x * dy - c.y * dx;
        let dh = dx.hypot(dy);
        let parallel = dh
            <= tol
                * match self.target {
                    Source::Point(p) => (p - c).length(),
                    Source::Direction(_) => R::one(),
                };
        let coplanar = c_on_axis || t_on_axis || parallel || mz.abs() <= tol * ch * dh;
        if !coplanar {
            return Structure::General;
        }
        let e = if !c_on_axis {
            V3::new(c.x / ch, c.y / ch, R::zero())
        } else {
            V3::new(tx / th, ty / th, R::zero())
        };
        // Where the line c–P meets the axis (both off-axis, not parallel): the factor k(z) = k*.
        let crossing_circle_z =
            if !c_on_axis && !t_on_axis && !parallel && (R::one() - s.a).abs() > tol {
                let (cr, dr) = (c.dot(e), e.x * dx + e.y * dy);
                let dz = match self.target {
                    Source::Point(p) => p.z - c.z,
                    Source::Direction(d) => d.z,
                };
                // c + λ d on the axis: c_ρ + λ d_ρ = 0
                let lam = -cr / dr;
                let k = c.z + lam * dz;
                Some((k + s.half() * s.b) / (R::one() - s.a))
            } else {
                None
            };
        Structure::Meridian {
            e,
            crossing_circle_z,
        }
    }

    /// The z interval the curve and polynomial searches scan: the extent widened by half its
    /// height on each side (so that solutions just outside it are reported as `OutsideExtent`),
    /// clipped to where the surface is real.
    pub fn search_interval(&self) -> (R, R) {
        let s = &self.s;
        let half = R::k(0.5) * (s.z_max - s.z_min);
        let (mut lo, mut hi) = (s.z_min - half, s.z_max + half);
        if s.a > R::zero() {
            // Ellipsoid: ρ² ≥ 0 only between its poles.
            let z0 = -s.b / (R::k(2.0) * s.a);
            let k = s.c + s.b * s.b / (R::k(4.0) * s.a);
            let hz = (k / s.a).sqrt();
            lo = lo.max(z0 - hz);
            hi = hi.min(z0 + hz);
        } else if s.a == R::zero() && s.b != R::zero() {
            let zv = s.c / s.b;
            if s.b < R::zero() {
                lo = lo.max(zv);
            } else {
                hi = hi.min(zv);
            }
        }
        (lo, hi)
    }

    /// When c or P is close to the mirror, a reflection point sits next to its foot point in a
    /// basin far narrower than any search grid (docs/math.md §5: "R → P; seed from the foot point"):
    /// every solver also polishes from the foot points of c and P that lie within
    /// `near_fraction` of the mirror size. The grid searches (quadric intersection, reference)
    /// need this at a quarter of the mirror size ([`FOOT_SEED_NEAR_GRID`]); the polynomial has
    /// no grid and resolves a root as close as its coefficients' rounding allows, so it needs the
    /// seed only where the reflection and anti-reflection roots near the foot merge in rounding
    /// ([`FOOT_SEED_NEAR_POLYNOMIAL`]).
    pub fn push_foot_seeds(&self, cands: &mut Candidates<R>, near_fraction: R) {
        let near = near_fraction * self.s.scale;
        let mut seed = |x: V3<R>| {
            let f = self.retract(x);
            if (f - x).length() < near && f.is_finite() && !cands.is_full() {
                cands.push(f);
            }
        };
        seed(self.eye);
        if let Source::Point(q) = self.target {
            seed(q);
        }
    }

    /// A point P on the mirror itself is its own reflection point (R = P, û_P undefined): it is
    /// visible where c sees its face, inside the extent. `None` when P is not on the mirror.
    pub fn target_on_mirror(&self) -> Option<Reflections> {
        let q = self.target_point()?;
        let nv = self.s.normal(q);
        if self.s.value(q).abs()
            > R::k(4.0)
                * R::epsilon()
                * (nv.length() * (self.s.scale + q.max_abs()) + self.s.c.abs())
        {
            return None;
        }
        let uc = (self.eye - q).normalize();
        if !(self.s.sigma * nv.dot(uc) > R::zero()) {
            return Some(Reflections::NotVisible(NotVisibleReason::WrongFace));
        }
        if !self.s.in_extent(q, R::zero()) {
            return Some(Reflections::NotVisible(NotVisibleReason::OutsideExtent));
        }
        if !self.occlusion_impossible()
            && self.s.segment_hits_mirror(q, uc, (self.eye - q).length())
        {
            return Some(Reflections::NotVisible(NotVisibleReason::SelfOccluded));
        }
        // R = P: the point moves with P along the surface, and is rounded once.
        let u = unit_roundoff::<R>();
        let mut v = ArrayVec::new();
        v.push(ReflectionPoint {
            point: q.to_dvec3(),
            residual_rad: 0.0,
            iterations: 0,
            sensitivity: super::condition::Sensitivity {
                to_eye: 0.0,
                to_target: 1.0,
                error: u * q.length().f64(),
                eye_distance: (self.eye - q).length().f64(),
                rounding_unit: u * self.s.scale.f64().max(f64::MIN_POSITIVE),
            },
        });
        Some(Reflections::Visible(v))
    }
}

/// The polish's iteration limit for a candidate.
pub const POLISH_ITERATIONS: u32 = 40;

/// A candidate polished and judged ([`Problem::settle_each`] or the batched lanes), before
/// [`Problem::finalize`] deduplicates.
#[derive(Clone, Copy, Debug)]
pub struct Judged {
    /// The polished point.
    pub point: glam::DVec3,
    /// Its law residual (rad), evaluated in f64.
    pub residual_rad: f64,
    /// `|ε|` where the polish stopped, in the solver's precision.
    pub polish_residual: f64,
    pub iterations: u32,
    /// The visibility tests ([`Problem::validate`]).
    pub verdict: Result<(), NotVisibleReason>,
    /// The error estimate, where already evaluated (else [`Problem::sensitivity`] computes it
    /// for the points kept).
    pub sensitivity: Option<super::condition::Sensitivity>,
}

/// Foot seeds of the grid searches: c or P within this fraction of the mirror size
/// ([`Problem::push_foot_seeds`]).
pub const FOOT_SEED_NEAR_GRID: f64 = 0.25;
/// Foot seeds of the polynomial solver in f64: c or P within this fraction of the mirror size
/// (in f32 the polynomial takes [`FOOT_SEED_NEAR_GRID`]).
pub const FOOT_SEED_NEAR_POLYNOMIAL: f64 = 1e-3;

/// The unit roundoff of the arithmetic `R` (2⁻⁵³ for f64, 2⁻²⁴ for f32).
pub fn unit_roundoff<R: Real>() -> f64 {
    0.5 * R::epsilon().f64()
}

/// Which rejection to report when several candidates fail: the one closest to being a solution.
fn merge_reason(a: Option<NotVisibleReason>, b: NotVisibleReason) -> NotVisibleReason {
    use NotVisibleReason::*;
    let rank = |r: NotVisibleReason| match r {
        SelfOccluded => 4,
        OutsideExtent => 3,
        WrongFace => 2,
        NoConvergence => 1,
        _ => 0,
    };
    match a {
        Some(a) if rank(a) >= rank(b) => a,
        _ => b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;
    use crate::reflect::planted::{plant, seeded};

    /// A unit step along the surface at R (perpendicular to the normal and to the meridian).
    fn along_surface(p: &Problem<f64>, r: V3<f64>) -> V3<f64> {
        let n = p.s.normal(r).normalize();
        n.any_orthonormal()
    }

    #[test]
    fn the_residuals_vanish_at_a_planted_point_and_grow_off_it() {
        for pl in seeded(8, 11, false) {
            let p = pl.problem();
            assert!(p.s.value(pl.r).abs() < 1e-12, "{pl:?} off the surface");
            let law = p.law_residual(pl.r);
            assert!(
                law < 1e-12,
                "law residual {law:e} at the planted point {pl:?}"
            );
            let eq = p.equal_angle_residual(pl.r).abs();
            assert!(eq < 1e-12, "equal-angle residual {eq:e} at {pl:?}");
            assert!(p.eps(pl.r).length() < 1e-12);
            // One hundredth of the mirror along the surface: the law fails by about the angle
            // the normal turns plus the directions' turn, far above any tolerance.
            let off = p.retract(pl.r + along_surface(&p, pl.r) * (0.01 * p.s.scale));
            let moved = p.law_residual(off);
            assert!(
                moved > 1e-4 && moved > 1e3 * p.law_tolerance(off),
                "law residual {moved:e} a hundredth of the mirror away at {pl:?}"
            );
        }
    }

    #[test]
    fn retract_lands_on_the_surface_and_polish_returns_to_the_planted_point() {
        for pl in seeded(8, 12, false) {
            let p = pl.problem();
            let n = p.s.normal(pl.r).normalize();
            let t = along_surface(&p, pl.r);
            let start = pl.r + (n * 0.03 + t * 0.02) * p.s.scale;
            let on = p.retract(start);
            let scale2 = p.s.scale * p.s.scale;
            assert!(
                p.s.value(on).abs() <= 1e-12 * scale2.max(1.0),
                "retracted value {:e}",
                p.s.value(on)
            );
            let polished = p.polish(start, POLISH_ITERATIONS);
            let miss = (polished.point - pl.r).length() / p.s.scale;
            assert!(
                miss < 1e-9,
                "polish ended {miss:e} mirror sizes from the planted point ({} iterations, |ε| {:e}) at {pl:?}",
                polished.iterations,
                polished.residual
            );
        }
    }

    #[test]
    fn classify_names_each_special_structure() {
        let sphere = mirror(CASES[0], Face::Positive).surface::<f64>();
        let paraboloid = mirror(CASES[4], Face::Positive).surface::<f64>();
        let of = |s: Surface<f64>, eye: [f64; 3], q: [f64; 3]| {
            Problem::new(
                s,
                V3::new(eye[0], eye[1], eye[2]),
                Source::Point(V3::new(q[0], q[1], q[2])),
            )
            .classify()
        };
        assert!(matches!(
            of(sphere, [2.0, 1.0, 0.5], [-1.0, 2.0, 0.3]),
            Structure::SpherePlane { .. }
        ));
        // c, the sphere's centre and P on one line: every plane through it is a plane of
        // symmetry.
        assert!(matches!(
            of(sphere, [0.0, 0.0, 2.0], [0.0, 0.0, 1.0]),
            Structure::Degenerate { .. }
        ));
        assert!(matches!(
            of(paraboloid, [0.0, 0.0, 2.0], [0.0, 0.0, 1.0]),
            Structure::Degenerate { .. }
        ));
        // c and P in the meridian plane y = 0, off the axis.
        assert!(matches!(
            of(paraboloid, [1.0, 0.0, 2.0], [-0.5, 0.0, 1.5]),
            Structure::Meridian { .. }
        ));
        assert!(matches!(
            of(paraboloid, [1.0, 0.3, 2.0], [-0.5, 0.4, 1.5]),
            Structure::General
        ));
    }

    #[test]
    fn a_point_on_the_mirror_is_its_own_reflection_point() {
        let s = mirror(CASES[2], Face::Positive).surface::<f64>();
        let pl = plant(s, 0.5, [0.7, 0.3, 1.0], 0.5, 0.5).unwrap();
        let p = Problem::new(s, pl.eye, Source::Point(pl.r));
        let Some(Reflections::Visible(found)) = p.target_on_mirror() else {
            panic!(
                "P on the mirror not settled at once: {:?}",
                p.target_on_mirror()
            );
        };
        assert_eq!(found[0].point, pl.r.to_dvec3());
        // Seen from the other side, the same point is on the mirror's back.
        let behind = pl.r * 2.0 - pl.eye;
        let p = Problem::new(s, behind, Source::Point(pl.r));
        assert_eq!(
            p.target_on_mirror(),
            Some(Reflections::NotVisible(NotVisibleReason::WrongFace))
        );
        // Off the mirror: not this case.
        let p = Problem::new(s, pl.eye, Source::Point(pl.point));
        assert_eq!(p.target_on_mirror(), None);
    }

    #[test]
    fn unit_roundoff_is_half_an_ulp_of_one() {
        assert_eq!(unit_roundoff::<f64>(), 2f64.powi(-53));
        assert_eq!(unit_roundoff::<f32>(), 2f64.powi(-24));
    }
}
