//! [`Surface`]: a mirror in its own frame, in precision `R`, with the operations every solver needs:
//! implicit value, normal, extent test, numerically stable ray intersection and the occluding
//! contour seen from a point.

use super::{Extent, Face, Quadric, QuadricKind};
use crate::real::{discriminant, Real, V3};
use crate::roots::quadratic_roots;

/// The mirror in its own frame (axis = z), in precision `R`.
#[derive(Clone, Copy, Debug)]
pub struct Surface<R> {
    pub a: R,
    pub b: R,
    pub c: R,
    /// σ = ±1, the reflective face.
    pub sigma: R,
    pub z_min: R,
    pub z_max: R,
    /// Squared aperture radius (`+∞` when there is none).
    pub aperture_squared: R,
    pub kind: QuadricKind,
    /// A length that sets the scale of the mirror (for relative tolerances).
    pub scale: R,
}

/// A ray's hit on the mirror.
#[derive(Clone, Copy, Debug)]
pub struct RayHit<R> {
    /// Ray parameter: the hit is `origin + t · direction`.
    pub t: R,
    pub point: V3<R>,
    /// Whether the ray arrives on the reflective face (σ n · d < 0).
    pub on_reflective_face: bool,
}

impl<R: Real> Surface<R> {
    pub fn new(q: &Quadric, e: &Extent, face: Face) -> Self {
        let ap = e.aperture_radius.map_or(f64::INFINITY, |r| r * r);
        let zr = e.z_min.abs().max(e.z_max.abs()).max(e.z_max - e.z_min);
        let scale = zr.max(q.c.abs().sqrt()).max(1e-300);
        Self {
            a: R::k(q.a),
            b: R::k(q.b),
            c: R::k(q.c),
            sigma: R::k(face.sigma()),
            z_min: R::k(e.z_min),
            z_max: R::k(e.z_max),
            aperture_squared: R::k(ap),
            kind: q.kind(),
            scale: R::k(scale),
        }
    }

    /// Casts to another precision (used to run the same mirror in f32 and f64).
    pub fn cast<S: Real>(&self) -> Surface<S> {
        Surface {
            a: S::k(self.a.f64()),
            b: S::k(self.b.f64()),
            c: S::k(self.c.f64()),
            sigma: S::k(self.sigma.f64()),
            z_min: S::k(self.z_min.f64()),
            z_max: S::k(self.z_max.f64()),
            aperture_squared: S::k(self.aperture_squared.f64()),
            kind: self.kind,
            scale: S::k(self.scale.f64()),
        }
    }

    #[inline(always)]
    pub fn half(&self) -> R {
        R::k(0.5)
    }

    /// `F(X) = x² + y² + A z² + B z − C`.
    #[inline(always)]
    pub fn value(&self, p: V3<R>) -> R {
        p.x * p.x + p.y * p.y + (self.a * p.z + self.b) * p.z - self.c
    }

    /// `n = ½ ∇F = (x, y, A z + B/2)`.
    #[inline(always)]
    pub fn normal(&self, p: V3<R>) -> V3<R> {
        V3::new(p.x, p.y, self.a * p.z + self.half() * self.b)
    }

    /// `ρ²(z) = C − A z² − B z`.
    #[inline(always)]
    pub fn radius_squared_at(&self, z: R) -> R {
        self.c - (self.a * z + self.b) * z
    }

    /// For a two-sheet hyperboloid, its centre z₀ = −B/(2A) and the side of it (±1) the mirror's
    /// sheet is on (that of the extent's mid-height); `None` for every other kind.
    pub fn mirror_sheet(&self) -> Option<(R, R)> {
        (self.kind == QuadricKind::HyperboloidTwoSheets).then(|| {
            let z0 = -self.b / (R::k(2.0) * self.a);
            let mid = self.half() * (self.z_min + self.z_max);
            (z0, if mid > z0 { R::one() } else { -R::one() })
        })
    }

    /// The height of a point on the axis inside the convex body a convex sheet bounds: the
    /// centre of an ellipsoid, the focus of a paraboloid, the focus inside the mirror's sheet of
    /// a hyperboloid (√(a² + b²) from its centre).
    pub fn interior_point_z(&self) -> R {
        match (self.kind, self.mirror_sheet()) {
            (QuadricKind::Paraboloid, _) => -self.c / self.b - self.b * R::k(0.25),
            (QuadricKind::HyperboloidTwoSheets, Some((z0, side))) => {
                let k = self.c + self.b * self.b / (R::k(4.0) * self.a);
                z0 + side * (k / self.a - k).sqrt()
            }
            _ => -self.b / (R::k(2.0) * self.a),
        }
    }

    /// The reflective face is convex and the extent within one sheet: seen from the reflective
    /// side, no segment from a point of the mirror can meet the mirror again (no self-occlusion,
    /// at most one reflection point).
    pub fn occlusion_impossible(&self) -> bool {
        let one_sheet = match self.mirror_sheet() {
            // The gap between the sheets is around the centre z₀.
            Some((z0, _)) => self.z_min > z0 || self.z_max < z0,
            None => true,
        };
        self.kind.is_convex() && self.sigma > R::zero() && one_sheet
    }

    /// Whether a point of the surface lies inside the extent (heights and aperture), with a
    /// relative tolerance `tol` in units of the mirror's scale.
    #[inline(always)]
    pub fn in_extent(&self, p: V3<R>, tol: R) -> bool {
        let slack = tol * self.scale;
        p.z >= self.z_min - slack
            && p.z <= self.z_max + slack
            && (self.aperture_squared.is_infinite()
                || p.x * p.x + p.y * p.y <= self.aperture_squared * (R::one() + tol + tol))
    }

    /// The roots of `F(o + t d) = qa t² + 2 qb t + qc = 0`, smallest first, computed without
    /// cancellation: `q = −(qb + sign(qb)·√(qb² − qa qc))`, `t₁ = q/qa`, `t₂ = qc/q` [PBRT4 §B.2],
    /// with Kahan's compensated discriminant so that grazing rays keep full accuracy.
    #[inline(always)]
    pub fn ray_roots(&self, o: V3<R>, d: V3<R>) -> ([R; 2], usize) {
        let h = self.half();
        let qa = d.x * d.x + d.y * d.y + self.a * d.z * d.z;
        let qb = o.x * d.x + o.y * d.y + self.a * o.z * d.z + h * self.b * d.z;
        let qc = self.value(o);
        let lin_tol = R::epsilon() * R::k(8.0) * d.length_squared();
        if qa.abs() <= lin_tol {
            // Linear (ray parallel to an asymptotic direction): 2 qb t + qc = 0.
            if qb == R::zero() {
                return ([R::zero(); 2], 0);
            }
            return ([-qc / (qb + qb), R::zero()], 1);
        }
        let disc = discriminant(qa, qb, qc);
        if disc < R::zero() {
            return ([R::zero(); 2], 0);
        }
        let s = disc.sqrt();
        let q = -(qb + s.copysign(qb));
        let (t1, t2) = if q == R::zero() {
            (R::zero(), R::zero())
        } else {
            (q / qa, qc / q)
        };
        if t1 <= t2 {
            ([t1, t2], 2)
        } else {
            ([t2, t1], 2)
        }
    }

    /// The first hit of the ray `o + t d`, `t ∈ (t_min, t_max)`, on the part of the quadric inside
    /// the extent (either face; `on_reflective_face` tells which). Always inlined (with
    /// [`Surface::ray_roots`]) into per-pixel loops: as a call, the 720p toy room's mirror mask
    /// took 2.06 ms on one thread against 1.25 ms for an inlined copy of the same arithmetic;
    /// inlined, it runs as fast as that copy (0.94–0.98 against 0.99–1.07 ms in one A/B run).
    pub fn intersect_ray(&self, o: V3<R>, d: V3<R>, t_min: R, t_max: R) -> Option<RayHit<R>> {
        let (ts, n) = self.ray_roots(o, d);
        for &t in &ts[..n] {
            if t > t_min && t < t_max {
                let p = o + d * t;
                if self.in_extent(p, R::zero()) {
                    let on_reflective_face = self.sigma * self.normal(p).dot(d) < R::zero();
                    return Some(RayHit {
                        t,
                        point: p,
                        on_reflective_face,
                    });
                }
            }
        }
        None
    }

    /// Whether the open segment from a surface point `r` to `r + t·d` (`0 < t < t_end`, `d` a unit
    /// vector) meets the mirror again inside its extent. The root at `r` itself is excluded by a
    /// tolerance relative to the geometry's size.
    pub fn segment_hits_mirror(&self, r: V3<R>, d: V3<R>, t_end: R) -> bool {
        let (ts, n) = self.ray_roots(r, d);
        let tol = R::k(64.0) * R::epsilon() * (self.scale + r.max_abs());
        ts[..n].iter().any(|&t| {
            t > tol && t < t_end - tol && self.in_extent(r + d * t, -R::k(16.0) * R::epsilon())
        })
    }

    /// Whether `eye` sees the reflective face somewhere on the mirror: some ray from the eye
    /// whose first hit on the mirror is on its reflective face. The rays tried aim at a grid of
    /// the mirror's points (48 heights evenly over the extent, the radius capped by the
    /// aperture, × 96 azimuths) and at 48 points of its axis, so a mirror whose visible part of
    /// the reflective face subtends less than about a 1/48 of the mirror from the eye can be
    /// missed. This is the geometric rule; the sign of F at the eye is not: a camera at a
    /// hyperboloid's far focus sees the convex face of the near sheet from F < 0, and a concave
    /// dish is seen from outside its full sphere.
    pub fn reflective_face_visible_from(&self, eye: V3<R>) -> bool {
        const HEIGHTS: usize = 48;
        const AZIMUTHS: usize = 96;
        let (z0, z1) = (self.z_min.f64(), self.z_max.f64());
        let ap = self.aperture_squared.f64();
        let sees = |x: V3<R>| {
            let d = x - eye;
            d.length_squared() > R::zero()
                && self
                    .intersect_ray(eye, d, R::zero(), R::k(4.0))
                    .is_some_and(|h| h.on_reflective_face)
        };
        for i in 0..HEIGHTS {
            let z = z0 + (z1 - z0) * (i as f64 + 0.5) / HEIGHTS as f64;
            if sees(V3::new(R::zero(), R::zero(), R::k(z))) {
                return true;
            }
            let rho2 = self.radius_squared_at(R::k(z)).f64();
            if !(rho2 >= 0.0) {
                continue;
            }
            let rho = rho2.min(ap).sqrt();
            for j in 0..AZIMUTHS {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / AZIMUTHS as f64;
                if sees(V3::new(
                    R::k(rho * phi.cos()),
                    R::k(rho * phi.sin()),
                    R::k(z),
                )) {
                    return true;
                }
            }
        }
        false
    }

    /// The polar plane of `eye`: the surface points whose tangent plane passes through `eye`
    /// (the occluding contour seen from `eye`) are the surface's intersection with the plane
    /// `p · X + w = 0` returned as `(p, w)`: `p = (eₓ, e_y, A e_z + B/2)`, `w = B e_z/2 − C`
    /// [HZ03 §8.3, the polar of a point w.r.t. a quadric].
    pub fn contour_plane(&self, eye: V3<R>) -> (V3<R>, R) {
        let h = self.half();
        (
            V3::new(eye.x, eye.y, self.a * eye.z + h * self.b),
            h * self.b * eye.z - self.c,
        )
    }

    /// Up to `2 · n_azimuths` points of the occluding contour seen from `eye`, inside the extent:
    /// for each azimuth φ the meridian half-plane meets the polar plane in a line, which meets the
    /// meridian conic `ρ² + A z² + B z − C = 0` in at most two points with ρ ≥ 0.
    pub fn occluding_contour(&self, eye: V3<R>, n_azimuths: usize) -> Vec<V3<R>> {
        let (p, w) = self.contour_plane(eye);
        let mut out = Vec::new();
        for i in 0..n_azimuths {
            let phi = R::k(std::f64::consts::TAU * i as f64 / n_azimuths as f64);
            let (s, c) = phi.sin_cos();
            let kk = p.x * c + p.y * s; // plane: kk ρ + p_z z + w = 0
            let pts: Vec<(R, R)> = if p.z.abs() > kk.abs() {
                // z = −(w + kk ρ)/p_z, substitute: ρ² + A z² + B z − C = 0 (quadratic in ρ)
                let (z0, z1) = (-w / p.z, -kk / p.z); // z = z0 + z1 ρ
                let qa = R::one() + self.a * z1 * z1;
                let qb = self.a * z0 * z1 + self.half() * self.b * z1;
                let qc = self.a * z0 * z0 + self.b * z0 - self.c;
                quadratic_roots(qa, qb + qb, qc)
                    .into_iter()
                    .map(|rho| (rho, z0 + z1 * rho))
                    .collect()
            } else {
                // ρ = −(w + p_z z)/kk, substitute (quadratic in z)
                let (r0, r1) = (-w / kk, -p.z / kk);
                let qa = r1 * r1 + self.a;
                let qb = r0 * r1 + self.half() * self.b;
                let qc = r0 * r0 - self.c;
                quadratic_roots(qa, qb + qb, qc)
                    .into_iter()
                    .map(|z| (r0 + r1 * z, z))
                    .collect()
            };
            for (rho, z) in pts {
                let x = V3::new(rho * c, rho * s, z);
                if rho >= R::zero() && x.is_finite() && self.in_extent(x, R::zero()) {
                    out.push(x);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::Mirror;

    #[test]
    fn grazing_ray_hits_sphere_at_the_tangent_point_accurately() {
        // A ray tangent to the unit sphere offset by 1e-9 inward: chord half-length √(2·1e-9).
        let s = Mirror::sphere(1.0).unwrap().surface::<f64>();
        let h = 1.0 - 1e-9;
        let (ts, n) = s.ray_roots(V3::new(-5.0, h, 0.0), V3::new(1.0, 0.0, 0.0));
        assert_eq!(n, 2);
        let half = ((1.0 - h) * (1.0 + h)).sqrt(); // 1 − h is exact (Sterbenz)
                                                   // The problem's own condition: dt/dh = h/half ≈ 2.2e4, so rounding h alone moves the
                                                   // roots by ≈ 2.5e-12; the compensated discriminant stays at that limit (a naive
                                                   // b² − ac loses ≈ 1e-8 here).
        assert!((ts[0] - (5.0 - half)).abs() < 1e-11, "{ts:?}");
        assert!((ts[1] - (5.0 + half)).abs() < 1e-11, "{ts:?}");
    }

    #[test]
    fn contour_points_are_tangent_to_the_view() {
        let m = Mirror::ellipsoid(2.0, 1.0).unwrap();
        let s = m.surface::<f64>();
        let eye = V3::new(3.0, 1.0, 2.5);
        let pts = s.occluding_contour(eye, 32);
        assert!(pts.len() >= 32);
        for p in pts {
            assert!(s.value(p).abs() < 1e-12);
            let cosang = s.normal(p).normalize().dot((eye - p).normalize());
            assert!(cosang.abs() < 1e-12, "{cosang}");
        }
    }
}
