//! Exact first derivatives of a reflection point R with respect to the point P, the camera centre
//! c and the mirror's coefficients q = (A, B, C), by the implicit-function theorem.
//!
//! R is defined by the surface and the law of reflection (the reflected-ray residual of
//! [`super::problem::Problem::polish`]):
//!
//! ```text
//! F(R; q) = x² + y² + A z² + B z − C = 0
//! ε(R; c, P, q) = û_P − r̂ = 0,   r̂ = 2 (n̂·û_c) n̂ − û_c,   n = (x, y, A z + B/2)
//! ```
//!
//! Both û_P and r̂ are unit vectors, so at a solution every variation of ε is orthogonal to
//! û_P: ε contributes two equations, its components along an orthonormal pair b₁, b₂ ⊥ û_P.
//! With G = (F, b₁·ε, b₂·ε) and θ any of P, c, q, differentiating G(R(θ); θ) = 0 gives
//!
//! ```text
//! ∂R/∂θ = −(∂G/∂R)⁻¹ ∂G/∂θ
//! dû_c = −(I − û_c û_cᵀ) dR / |c − R|      dû_P = −(I − û_P û_Pᵀ) dR / |P − R|
//! dn̂  = (I − n̂ n̂ᵀ) dn / |n|,  dn = diag(1, 1, A) dR + (0, 0, z dA + dB/2)
//! dr̂  = 2 (dn̂·û_c + n̂·dû_c) n̂ + 2 (n̂·û_c) dn̂ − dû_c,      dε = dû_P − dr̂
//! ∂F/∂R = 2n,   ∂F/∂(A, B, C) = (z², z, −1)
//! ∂ε/∂c = −H (I − û_c û_cᵀ)/|c − R| (H = 2 n̂ n̂ᵀ − I),   ∂ε/∂P = (I − û_P û_Pᵀ)/|P − R|
//! ```
//!
//! `∂G/∂R` is singular exactly where R is ill-posed — at a fold (caustic), where two solutions
//! merge — which is where [`super::condition`]'s estimate grows too; there the derivatives
//! are `None`. A ring of solutions (c and P on an axis) has no isolated R and no derivative.

use crate::quadric::{Mirror, Surface};
use glam::{DMat3, DVec3};

/// `∂R/∂P`, `∂R/∂c` and `∂R/∂(A, B, C)` at one reflection point: column j of each matrix is the
/// derivative of R by the j-th coordinate (x, y, z of P or c; A, B, C of the mirror).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivatives {
    pub d_point: DMat3,
    pub d_eye: DMat3,
    pub d_mirror: DMat3,
}

/// The terms of the linearisation at R (lengths kept as reciprocals: the rows below would
/// otherwise divide some forty times).
struct At {
    uc: DVec3,
    /// 1 / |c − R|.
    ilc: f64,
    up: DVec3,
    /// 1 / |P − R|.
    ilp: f64,
    n: DVec3,
    nh: DVec3,
    /// 1 / |n|.
    inl: f64,
    mu: f64,
}

impl At {
    fn new(s: &Surface<f64>, eye: DVec3, point: DVec3, r: DVec3) -> Self {
        let (uc, ilc) = unit(eye - r);
        let (up, ilp) = unit(point - r);
        let n = DVec3::new(r.x, r.y, s.a * r.z + 0.5 * s.b);
        let (nh, inl) = unit(n);
        Self {
            uc,
            ilc,
            up,
            ilp,
            n,
            nh,
            inl,
            mu: nh.dot(uc),
        }
    }
}

/// `v` normalised, and 1 / |v| (infinite or NaN for a vanishing `v`).
fn unit(v: DVec3) -> (DVec3, f64) {
    let il = 1.0 / v.length();
    (v * il, il)
}

/// `b · ∂ε/∂θ` as a row (θ = R, P, c) and its entries by (A, B, C), for a unit `b ⊥ û_P`: the
/// module's differentials contracted with `b` in closed form. With β = n̂·b, μ = n̂·û_c,
/// w₁ = û_c − μ n̂, w₂ = n̂ − μ û_c, D = diag(1, 1, A) and b_c = b − (û_c·b) û_c:
///
/// ```text
/// b·∂ε/∂P = bᵀ/|P − R|         (b·dû_P = b·dP/|P − R|, b ⊥ û_P)
/// b·∂ε/∂c = (b_c − 2β w₂)ᵀ/|c − R|
/// b·∂ε/∂R = −bᵀ/|P − R| − 2β (D w₁/|n| − w₂/|c − R|)ᵀ − 2μ (D (b − β n̂))ᵀ/|n| − b_cᵀ/|c − R|
/// b·∂ε/∂q_j = −s_j (2β w₁_z + 2μ (b − β n̂)_z)/|n|,   s = (z, ½, 0) for q = (A, B, C)
/// ```
struct Rows {
    by_r: DVec3,
    by_point: DVec3,
    by_eye: DVec3,
    by_mirror: DVec3,
}

impl Rows {
    fn new(at: &At, a: f64, z: f64, b: DVec3) -> Self {
        let diag = |v: DVec3| DVec3::new(v.x, v.y, a * v.z);
        let beta = at.nh.dot(b);
        let w1 = at.uc - at.nh * at.mu;
        let w2 = at.nh - at.uc * at.mu;
        let bc = b - at.uc * at.uc.dot(b);
        let tangential = b - at.nh * beta;
        let by_r = -b * at.ilp
            - (diag(w1) * at.inl - w2 * at.ilc) * (2.0 * beta)
            - diag(tangential) * (2.0 * at.mu * at.inl)
            - bc * at.ilc;
        let m = -(2.0 * beta * w1.z + 2.0 * at.mu * tangential.z) * at.inl;
        Self {
            by_r,
            by_point: b * at.ilp,
            by_eye: (bc - w2 * (2.0 * beta)) * at.ilc,
            by_mirror: DVec3::new(z, 0.5, 0.0) * m,
        }
    }
}

/// The derivatives at the reflection point `r` of light from `point` into `eye` on `surface`
/// (all in the mirror frame); `None` at a fold (∂G/∂R numerically singular) or when `r` is
/// not a regular reflection point (on c or P, a vanishing normal).
pub fn derivatives(
    surface: &Surface<f64>,
    eye: DVec3,
    point: DVec3,
    r: DVec3,
) -> Option<Derivatives> {
    let at = At::new(surface, eye, point, r);
    if !(at.ilc.is_finite() && at.ilp.is_finite() && at.inl.is_finite()) {
        return None;
    }
    let b1 = at.up.any_orthonormal_vector();
    let b2 = at.up.cross(b1);
    let (r1, r2) = (
        Rows::new(&at, surface.a, r.z, b1),
        Rows::new(&at, surface.a, r.z, b2),
    );
    // ∂G/∂R by rows: 2n, b₁ᵀ Dε, b₂ᵀ Dε.
    let rows = |f: DVec3, g1: DVec3, g2: DVec3| DMat3::from_cols(f, g1, g2).transpose();
    let g_r = rows(at.n * 2.0, r1.by_r, r2.by_r);
    let det = g_r.determinant();
    let size = (at.n * 2.0).length() * r1.by_r.length() * r2.by_r.length();
    if !(det.abs() > 1e-12 * size) {
        return None;
    }
    // ∂R/∂θ = −(∂G/∂R)⁻¹ ∂G/∂θ, ∂G/∂θ by rows (∂F/∂θ, b₁·∂ε/∂θ, b₂·∂ε/∂θ).
    let minus_inv = -g_r.inverse();
    let z = r.z;
    Some(Derivatives {
        d_point: minus_inv * rows(DVec3::ZERO, r1.by_point, r2.by_point),
        d_eye: minus_inv * rows(DVec3::ZERO, r1.by_eye, r2.by_eye),
        d_mirror: minus_inv * rows(DVec3::new(z * z, z, -1.0), r1.by_mirror, r2.by_mirror),
    })
}

impl Mirror {
    /// [`derivatives`] in the world frame: `eye`, `point` and the reflection point `r` (one of
    /// [`Mirror::reflections`]' points for them) in world coordinates, and so the derivatives
    /// (`∂R/∂(A, B, C)` is R's world-frame motion as the mirror's own coefficients change).
    pub fn reflection_derivatives(
        &self,
        eye: DVec3,
        point: DVec3,
        r: DVec3,
    ) -> Option<Derivatives> {
        if self.world_from_mirror == glam::DAffine3::IDENTITY {
            return derivatives(&self.surface(), eye, point, r);
        }
        let m = self.mirror_from_world();
        let d = derivatives(
            &self.surface(),
            m.transform_point3(eye),
            m.transform_point3(point),
            m.transform_point3(r),
        )?;
        Some(self.derivatives_to_world(d))
    }

    /// [`Mirror::reflection_derivatives`] of many `(eye, point, r)` (world frame) into `out`
    /// (`out.len() == items.len()`), through the lane-wise kernel
    /// ([`super::batch::derivatives_into`]): the same derivatives to rounding.
    ///
    /// # Panics
    /// If `out` and `items` differ in length.
    pub fn reflection_derivatives_into(
        &self,
        items: &[(DVec3, DVec3, DVec3)],
        out: &mut [Option<Derivatives>],
    ) {
        let surface = self.surface();
        if self.world_from_mirror == glam::DAffine3::IDENTITY {
            return super::batch::derivatives_into(&surface, items, out);
        }
        let m = self.mirror_from_world();
        let local = |&(e, p, r): &(DVec3, DVec3, DVec3)| {
            (
                m.transform_point3(e),
                m.transform_point3(p),
                m.transform_point3(r),
            )
        };
        for (block, answers) in items.chunks(64).zip(out.chunks_mut(64)) {
            let block: arrayvec::ArrayVec<_, 64> = block.iter().map(local).collect();
            super::batch::derivatives_into(&surface, &block, answers);
            for d in answers.iter_mut().flatten() {
                *d = self.derivatives_to_world(*d);
            }
        }
    }

    /// Mirror-frame derivatives in the world frame. A rigid pose: R_w = L R_m + t,
    /// θ_m = Lᵀ (θ_w − t), so ∂R_w/∂θ_w = L (∂R_m/∂θ_m) Lᵀ (and L ∂R_m/∂q for the coefficients).
    fn derivatives_to_world(&self, d: Derivatives) -> Derivatives {
        let l = self.world_from_mirror.matrix3;
        let lt = l.transpose();
        Derivatives {
            d_point: l * d.d_point * lt,
            d_eye: l * d.d_eye * lt,
            d_mirror: l * d.d_mirror,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::double_double::Dd;
    use crate::real::{Real, V3};
    use crate::reflect::planted::{seeded, Planted};
    use crate::reflect::problem::{unit_roundoff, Problem, Source, POLISH_ITERATIONS};

    /// R of `pl` with the eye, P and the coefficients moved by `d[0]`, `d[1]`, `d[2]` (exactly,
    /// in double-double), by the double-double polish from the planted R.
    fn moved(pl: &Planted, d: [DVec3; 3], sign: f64) -> V3<Dd> {
        let k = |x: f64| Dd::k(x);
        let dd = |v: V3<f64>| V3::new(k(v.x), k(v.y), k(v.z));
        let step = |v: DVec3| V3::new(k(v.x), k(v.y), k(v.z)) * k(sign);
        let mut s = pl.surface.cast::<Dd>();
        s.a += k(d[2].x * sign);
        s.b += k(d[2].y * sign);
        s.c += k(d[2].z * sign);
        let p = Problem::new(
            s,
            dd(pl.eye) + step(d[0]),
            Source::Point(dd(pl.point) + step(d[1])),
        );
        p.polish(dd(pl.r), POLISH_ITERATIONS).point
    }

    /// Central differences of R in double-double (step h) by each coordinate of one input group:
    /// truncation O(h²) and rounding O(10⁻³²/h), both far below f64's rounding at h = 10⁻¹⁰.
    fn differences(pl: &Planted, group: usize, h: f64) -> DMat3 {
        let col = |j: usize| {
            let mut d = [DVec3::ZERO; 3];
            d[group][j] = h;
            let diff = moved(pl, d, 1.0) - moved(pl, d, -1.0);
            DVec3::new(diff.x.f64(), diff.y.f64(), diff.z.f64()) / (2.0 * h)
        };
        DMat3::from_cols(col(0), col(1), col(2))
    }

    fn rel(a: DMat3, b: DMat3) -> f64 {
        let n = |m: DMat3| {
            (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared())
                .sqrt()
        };
        n(a - b) / n(b).max(1e-300)
    }

    /// Against central differences in double-double on 10⁴ seeded configurations of each test
    /// mirror and face in general position (at least 10⁴ per mirror kind and face: 1.4 × 10⁵) and
    /// 10⁴ in all at the S-curve's branch junctions: relative
    /// error (Frobenius) ≤ 10⁻⁶ for each input group wherever the condition estimate calls the
    /// point well conditioned (κ ≤ 10³). Prints the worst error per decade of κ (docs/math.md §6).
    #[test]
    fn the_derivatives_agree_with_central_differences() {
        let mut by_decade = std::collections::BTreeMap::<i32, (usize, [f64; 3])>::new();
        let mut checked = 0;
        for (junctions, per_case) in [(false, 10_000), (true, 10_000 / 14 + 1)] {
            for pl in seeded(per_case, 61, junctions) {
                let p = pl.problem();
                let kappa = p.sensitivity(pl.r, unit_roundoff::<f64>()).condition();
                let (r, eye, point) = (pl.r.to_dvec3(), pl.eye.to_dvec3(), pl.point.to_dvec3());
                let Some(d) = derivatives(&pl.surface, eye, point, r) else {
                    assert!(kappa > 1e3, "no derivative at κ = {kappa:e}: {pl:?}");
                    continue;
                };
                let h = 1e-10 * pl.surface.scale;
                let slot = by_decade.entry(kappa.log10().floor() as i32).or_default();
                slot.0 += 1;
                for (g, exact) in [d.d_eye, d.d_point, d.d_mirror].into_iter().enumerate() {
                    let e = rel(exact, differences(&pl, g, h));
                    slot.1[g] = slot.1[g].max(e);
                    assert!(
                        kappa > 1e3 || e <= 1e-6,
                        "group {g} (eye, point, mirror): relative error {e:e} at κ = {kappa:e}, {pl:?}"
                    );
                }
                checked += usize::from(kappa <= 1e3);
            }
        }
        assert!(
            checked >= 130_000,
            "only {checked} well-conditioned configurations"
        );
        eprintln!("| κ | configurations | worst ∂R/∂c | worst ∂R/∂P | worst ∂R/∂(A, B, C) |");
        for (dec, (n, w)) in by_decade {
            eprintln!(
                "| 1e{dec}–1e{} | {n} | {:.1e} | {:.1e} | {:.1e} |",
                dec + 1,
                w[0],
                w[1],
                w[2]
            );
        }
    }

    /// The world-frame derivatives of a posed mirror are the mirror frame's, rotated.
    #[test]
    fn a_posed_mirror_rotates_its_derivatives() {
        let pl = seeded(1, 62, false)[4];
        let m = Mirror::new(
            crate::quadric::Quadric {
                a: pl.surface.a,
                b: pl.surface.b,
                c: pl.surface.c,
            },
            crate::quadric::Extent {
                z_min: pl.surface.z_min,
                z_max: pl.surface.z_max,
                aperture_radius: None,
            },
            if pl.surface.sigma > 0.0 {
                crate::quadric::Face::Positive
            } else {
                crate::quadric::Face::Negative
            },
        )
        .unwrap();
        let pose = glam::DAffine3::from_rotation_translation(
            glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1),
            DVec3::new(0.5, -2.0, 1.0),
        );
        let posed = m.with_pose(pose);
        let w = |v: V3<f64>| pose.transform_point3(v.to_dvec3());
        let local = m
            .reflection_derivatives(pl.eye.to_dvec3(), pl.point.to_dvec3(), pl.r.to_dvec3())
            .unwrap();
        let world = posed
            .reflection_derivatives(w(pl.eye), w(pl.point), w(pl.r))
            .unwrap();
        let l = pose.matrix3;
        assert!(rel(world.d_point, l * local.d_point * l.transpose()) < 1e-12);
        assert!(rel(world.d_eye, l * local.d_eye * l.transpose()) < 1e-12);
        assert!(rel(world.d_mirror, l * local.d_mirror) < 1e-12);
    }
}
