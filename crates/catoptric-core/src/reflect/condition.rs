//! First-order error estimates of reflection points: how far rounding of the inputs (and of R
//! itself) in the arithmetic a solver runs in can move R and its image, from the implicit-function
//! theorem applied to the law of reflection.
//!
//! At a reflection point R the reflected-ray residual `ε(R; c, P, q) = û_P − r̂` vanishes, R on
//! the surface F(R; q) = 0, q = (A, B, C). Write a perturbation of R as `δR = t₁ δ₁ + t₂ δ₂ + n̂ δₙ`
//! (tangent basis t₁, t₂ and unit normal n̂ at R). Linearising,
//!
//! ```text
//! δₙ = −(∂F/∂q · δq) / |∇F|                      (the surface itself moves)
//! J_t (δ₁, δ₂)ᵀ = −(∂ε/∂c δc + ∂ε/∂P δP + ∂ε/∂q δq + Dε n̂ δₙ)        J_t = [Dε t₁, Dε t₂]
//! ∂ε/∂c = −H (I − û_c û_cᵀ)/|c − R|   (H = 2 n̂ n̂ᵀ − I, orthogonal)   ‖∂ε/∂c‖₂ = 1/|c − R|
//! ∂ε/∂P =  (I − û_P û_Pᵀ)/|P − R|                                      ‖∂ε/∂P‖₂ = 1/|P − R|
//! ```
//!
//! so `‖∂R/∂c‖ ≤ ‖J_t⁺‖/|c − R|` and `‖∂R/∂P‖ ≤ ‖J_t⁺‖/|P − R|` with `‖J_t⁺‖ = 1/σ_min(J_t)` in
//! closed form from the 2×2 matrix `J_tᵀ J_t` (the same Jacobian the Gauss–Newton polish uses,
//! [`super::problem::Problem::polish`]). `σ_min → 0` exactly where R is ill-posed: at folds
//! (caustics) where two solutions merge, and toward the occluding contour (docs/math.md §5).
//!
//! The predicted error of R for unit roundoff u (2⁻⁵³ in f64, 2⁻²⁴ in f32) perturbs every input
//! by its own rounding (|δc| ≤ u|c|, |δP| ≤ u|P|, |δq_k| ≤ u|q_k|), adds the rounding of the
//! differences c − R, P − R and of the normal evaluated at R (a backward error of the same size),
//! and the representation of R itself (u|R|):
//!
//! ```text
//! err(R) ≈ u [ ‖J_t⁺‖ ((|c| + |R|)/|c − R| + (|P| + |R|)/|P − R| + ‖Dε n̂‖ s_q + ρ_q) + s_q + |R| ]
//! s_q = (|A| z² + |B||z| + |C|)/|∇F|,   ρ_q = ‖∂r̂/∂n · e_z‖ (|A||z| + |B|/2)/|n|
//! ```
//!
//! The image of R seen from c moves by at most `err(R)/|c − R|` radians. The relative condition
//! number reported is `κ = err(R)/(u · scale)`: the relative error of R per unit relative error of
//! the inputs. The stability suite checks that these estimates track the observed errors
//! (`catoptric stability`).

use super::problem::{Problem, Source};
use crate::real::V3;
use serde::Serialize;

/// The sensitivity of one reflection point and the error it predicts (evaluated in f64 at the
/// returned point, for the precision the solver ran in). The image error and the condition
/// number derive from the stored error, distance and rounding unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sensitivity {
    /// `‖∂R/∂c‖₂` bound (scene units of R per scene unit of the camera centre).
    pub to_eye: f64,
    /// `‖∂R/∂P‖₂` bound (per scene unit of P; per radian of the direction for a point at
    /// infinity).
    pub to_target: f64,
    /// Predicted error of R (scene units) for the precision solved in.
    pub error: f64,
    /// `|c − R|` (scene units).
    pub eye_distance: f64,
    /// `u · scale`: the error of a perfectly conditioned answer (unit roundoff × mirror size).
    pub rounding_unit: f64,
}

impl Sensitivity {
    /// Relative condition number κ = error / (u · scale): relative error of R per unit relative
    /// input error.
    pub fn condition(&self) -> f64 {
        self.error / self.rounding_unit
    }

    /// Predicted error of the image of R seen from the camera (rad): `error / |c − R|`.
    pub fn image_error_rad(&self) -> f64 {
        self.error / self.eye_distance
    }

    /// The predicted image error in pixels for a camera of `focal_px` pixels per unit tangent.
    pub fn image_error_px(&self, focal_px: f64) -> f64 {
        self.image_error_rad() * focal_px
    }

    /// Adds the rounding of the world → mirror transform (unit roundoff `u` of f64, on world
    /// coordinates of magnitude `|c_w|`, `|P_w|`): the mirror-frame inputs carry an extra error of
    /// `u |c_w|` and `u |P_w|`, and R is handed back rounded at `u |R_w|`.
    pub fn add_pose_rounding(&mut self, eye_world: f64, target_world: f64, point_world: f64) {
        let u = f64::EPSILON * 0.5;
        self.error += u * (self.to_eye * eye_world + self.to_target * target_world + point_world);
    }
}

/// The image error (px) above which a reflection point is flagged as numerically unreliable in
/// renders and reports: a tenth of the tightest error bound the reports tabulate (0.25 px).
pub const UNRELIABLE_IMAGE_ERROR_PX: f64 = 0.025;

impl Problem<f64> {
    /// The first-order error estimate of the reflection point `r` (module docs) for a solver of
    /// unit roundoff `unit_roundoff`.
    pub fn sensitivity(&self, r: V3<f64>, unit_roundoff: f64) -> Sensitivity {
        let u = unit_roundoff;
        let lin = self.linearize(r);
        let j1 = lin.d_eps(lin.t1);
        let j2 = lin.d_eps(lin.t2);
        let (a11, a12, a22) = (j1.dot(j1), j1.dot(j2), j2.dot(j2));
        // λ_min of the symmetric 2×2 JᵀJ, without cancellation: det / λ_max.
        let mean = 0.5 * (a11 + a22);
        let lam_max = mean + crate::real::hypot(0.5 * (a11 - a22), a12);
        let lam_min = if lam_max > 0.0 {
            (a11 * a22 - a12 * a12).max(0.0) / lam_max
        } else {
            0.0
        };
        // ‖J⁺‖ = 1/σ_min, capped where J is numerically singular (a fold, the contour): the
        // point is then reported as wholly unreliable rather than with an infinity.
        let pinv = 1.0
            / lam_min
                .sqrt()
                .max(u * lam_max.sqrt())
                .max(f64::MIN_POSITIVE);
        let lr = r.length();
        let to_eye = pinv / lin.lc;
        let (to_target, target_term) = match self.target {
            Source::Point(p) => (pinv / lin.lp, (p.length() + lr) / lin.lp),
            Source::Direction(_) => (pinv, 1.0),
        };
        let s = &self.s;
        let z = r.z;
        // The surface moves along n̂ by s_q; the normal turns by ρ_q.
        let shift = (s.a.abs() * z * z + s.b.abs() * z.abs() + s.c.abs()) / (2.0 * lin.nl);
        let turn = {
            let dn = V3::new(0.0, 0.0, 1.0);
            let dnh = (dn - lin.nh * lin.nh.dot(dn)) / lin.nl;
            let dr = lin.nh * (2.0 * dnh.dot(lin.uc)) + dnh * (2.0 * lin.mu);
            dr.length() * (s.a.abs() * z.abs() + 0.5 * s.b.abs())
        };
        let normal_term = lin.d_eps(lin.nh).length() * shift + turn;
        let tangential = pinv * ((self.eye.length() + lr) / lin.lc + target_term + normal_term);
        Sensitivity {
            to_eye,
            to_target,
            error: u * (tangential + shift + lr),
            eye_distance: lin.lc,
            rounding_unit: u * s.scale.max(f64::MIN_POSITIVE),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reflect::planted::{seeded, Planted};
    use crate::reflect::problem::{unit_roundoff, POLISH_ITERATIONS};

    /// R of the planted configuration with the eye moved by `de` and P by `dp`, by the polish
    /// from the planted R (a small move: the same solution branch).
    fn moved(pl: &Planted, de: V3<f64>, dp: V3<f64>) -> V3<f64> {
        let p = Problem::new(pl.surface, pl.eye + de, Source::Point(pl.point + dp));
        p.polish(pl.r, POLISH_ITERATIONS).point
    }

    /// The bounds ‖∂R/∂c‖ and ‖∂R/∂P‖ (the 2-norms of the derivatives) hold every directional
    /// derivative, measured by central differences, and are not loose by more than the 2×2
    /// pseudo-inverse's conditioning allows.
    #[test]
    fn the_derivative_bounds_hold_the_measured_derivatives() {
        let mut checked = 0;
        for pl in seeded(6, 51, false) {
            let p = pl.problem();
            let sens = p.sensitivity(pl.r, unit_roundoff::<f64>());
            if sens.condition() > 1e6 {
                continue; // near a fold: differences would leave the branch
            }
            checked += 1;
            let h = 1e-6 * p.s.scale;
            let (mut worst_eye, mut worst_target) = (0.0f64, 0.0f64);
            for axis in [
                V3::new(1.0, 0.0, 0.0),
                V3::new(0.0, 1.0, 0.0),
                V3::new(0.0, 0.0, 1.0),
            ] {
                let zero = V3::zero();
                let d_eye = (moved(&pl, axis * h, zero) - moved(&pl, axis * -h, zero)).length();
                let d_target = (moved(&pl, zero, axis * h) - moved(&pl, zero, axis * -h)).length();
                worst_eye = worst_eye.max(d_eye / (2.0 * h));
                worst_target = worst_target.max(d_target / (2.0 * h));
            }
            for (what, measured, bound) in [
                ("eye", worst_eye, sens.to_eye),
                ("target", worst_target, sens.to_target),
            ] {
                assert!(
                    measured <= bound * (1.0 + 1e-4) + 1e-9,
                    "∂R/∂{what}: measured {measured:e} above the bound {bound:e} at {pl:?}"
                );
                assert!(
                    bound <= 1e3 * measured.max(1e-12),
                    "∂R/∂{what}: bound {bound:e} a thousand times the measured {measured:e} at {pl:?}"
                );
            }
        }
        assert!(checked >= 60, "only {checked} configurations checked");
    }

    #[test]
    fn the_image_error_is_the_point_error_seen_from_the_eye() {
        for pl in seeded(2, 52, false) {
            let p = pl.problem();
            let s = p.sensitivity(pl.r, unit_roundoff::<f32>());
            assert_eq!(s.eye_distance, (pl.eye - pl.r).length());
            assert_eq!(s.image_error_rad(), s.error / s.eye_distance);
            assert_eq!(s.image_error_px(800.0), s.image_error_rad() * 800.0);
            // At least the rounding of R itself; f32's estimate 2²⁹ times f64's.
            assert!(s.error >= unit_roundoff::<f32>() * pl.r.length());
            let s64 = p.sensitivity(pl.r, unit_roundoff::<f64>());
            assert!((s.error / s64.error / 2f64.powi(29) - 1.0).abs() < 1e-12);
        }
    }
}
