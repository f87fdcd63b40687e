//! The candidates of one configuration polished and judged [`LANES`] at a time (f64): what
//! [`Problem::finalize`] does to each candidate of the all-solutions solvers, with the
//! candidates side by side in the lanes (same c, P and mirror; one candidate point per lane).
//! A concave ellipsoid seen from inside has about four reflection points per configuration, so
//! the lanes are mostly full.
//!
//! Per lane: the retraction onto the surface and the Gauss–Newton steps of
//! [`Problem::polish`] (same step, same clamp to half the mirror, same stopping rules), taking
//! a step only when it does not increase |ε|; a lane whose full step would (the scalar polish
//! would backtrack) or that is still moving after [`LANE_STEPS`] steps is finished by the scalar
//! polish from where it stands. Then the tests of [`Problem::validate_with_residual`] — on the
//! surface, law residual within [`Problem::law_tolerance`], reflective face toward c and P,
//! extent — and the error estimate of [`crate::reflect::condition`], lane-wise; the occlusion
//! test (when the configuration needs one) stays scalar. The law residual is the chord
//! |û_P − r̂|, equal to the angle to rounding at the residuals accepted.

use super::lanes::{
    gauss_newton_step, in_extent, lane, retract, select, sensitivity, splat, Jacobian, V,
};
use super::{Inputs, LANES};
use crate::real::{Real, V3};
use crate::reflect::condition::Sensitivity;
use crate::reflect::problem::{Judged, Problem, Source, POLISH_ITERATIONS};
use crate::reflect::{NotVisibleReason, MAX_CANDIDATES};
use arrayvec::ArrayVec;
use glam::DVec3;
use wide::{CmpGt, CmpLe};

/// Gauss–Newton steps taken in the lanes before a lane still moving goes to the scalar polish
/// (the polynomial's roots are accurate to 10⁻¹⁴–10⁻¹⁰ rad: one or two steps finish them).
const LANE_STEPS: u32 = 3;

/// Polishes and judges `cands` (candidates of `p`), appending one [`Judged`] per candidate in
/// order.
pub fn settle_candidates<R: Real>(
    p: &Problem<f64>,
    cands: &[V3<R>],
    check_occlusion: bool,
    out: &mut ArrayVec<Judged, MAX_CANDIDATES>,
) {
    let s = &p.s;
    let eps = f64::EPSILON;
    let (raw, finite) = match p.target {
        Source::Point(q) => (q, true),
        Source::Direction(d) => (d, false),
    };
    let bcast = |v: V3<f64>| V {
        x: splat(v.x),
        y: splat(v.y),
        z: splat(v.z),
    };
    let inp = Inputs {
        eye: bcast(p.eye),
        raw: bcast(raw),
        dir: bcast(if finite { raw } else { raw.normalize() }),
        finite: splat(if finite {
            f64::from_bits(u64::MAX)
        } else {
            0.0
        }),
    };
    let done = splat(4.0 * eps);
    let max_step = splat(0.5 * s.scale);
    for chunk in cands.chunks(LANES) {
        let at = |i: usize| chunk[i.min(chunk.len() - 1)].to_dvec3();
        let mut r = retract(s, V::gather(std::array::from_fn(at)));
        let mut lin = inp.linearize(s, r);
        let mut e = lin.eps();
        let mut norm = e.length();
        let mut iterations = splat(0.0);
        let mut active = splat(f64::from_bits(u64::MAX));
        // Lanes the scalar polish finishes.
        let mut scalar = splat(0.0);
        for _ in 0..LANE_STEPS {
            // As the scalar loop: an iteration is counted, then the residual tested.
            iterations += active & splat(1.0);
            active &= norm.cmp_gt(done);
            if !active.any() {
                break;
            }
            let (step, _) = gauss_newton_step(&lin, e, max_step);
            let next = retract(s, r.add(step));
            let next_lin = inp.linearize(s, next);
            let next_e = next_lin.eps();
            let next_norm = next_e.length();
            let finite_next = next.x.is_finite() & next.y.is_finite() & next.z.is_finite();
            let ok = active & finite_next & (next_norm.cmp_le(norm) | next_norm.cmp_le(done));
            // A rejected step is the scalar polish's to retry (and count) with backtracking.
            scalar |= active & !ok;
            iterations -= active & !ok & splat(1.0);
            active &= ok;
            r = V::select(ok, next, r);
            lin = super::lanes::Lin::select(ok, &next_lin, &lin);
            e = V::select(ok, next_e, e);
            norm = select(ok, next_norm, norm);
            let step_tol = (r.x.abs().max(r.y.abs()).max(r.z.abs()) + s.scale) * (4.0 * eps);
            active &= !step.length().cmp_le(step_tol);
        }
        // Lanes still moving: converged on their last step (the scalar loop would count one
        // more iteration to see it), or the scalar polish's to finish.
        iterations += active & norm.cmp_le(done) & splat(1.0);
        scalar |= active & norm.cmp_gt(done);
        let mut points: [DVec3; LANES] = std::array::from_fn(|i| r.lane(i));
        let mut lane_iterations: [u32; LANES] = std::array::from_fn(|i| lane(iterations, i) as u32);
        if scalar.any() {
            for i in 0..chunk.len() {
                if super::lanes::flag(scalar, i) {
                    let used = lane_iterations[i];
                    let q = p.polish(V3::from_dvec3(points[i]), POLISH_ITERATIONS - used);
                    points[i] = q.point.to_dvec3();
                    lane_iterations[i] = used + q.iterations;
                }
            }
            r = V::gather(points);
            lin = inp.linearize(s, r);
        }
        // The tests of `validate_with_residual` and the error estimate.
        let residual = lin.eps().length();
        let nl = splat(1.0) / lin.inv_nl;
        let max_abs = |v: V| v.x.abs().max(v.y.abs()).max(v.z.abs());
        let r_max = max_abs(r);
        let on_surface = super::lanes::value(s, r)
            .abs()
            .cmp_le((nl * (r_max + s.scale) + s.c.abs()) * (1e3 * eps));
        let law_tolerance = splat(1e-9)
            + (max_abs(inp.eye) + r_max + s.scale) * lin.inv_lc.max(lin.inv_lp) * (256.0 * eps);
        let converged = on_surface & residual.cmp_le(law_tolerance);
        let face = (lin.mu * s.sigma).cmp_gt(splat(0.0))
            & (lin.nh.dot(lin.up) * s.sigma).cmp_gt(splat(0.0));
        let inside = in_extent(s, r);
        let jac = Jacobian::at(&lin);
        let sens = sensitivity(s, &lin, &jac, inp.eye, inp.raw, inp.finite, r);
        let flag = super::lanes::flag;
        for (i, &point) in points.iter().enumerate().take(chunk.len()) {
            let x = V3::from_dvec3(point);
            let verdict = if !point.is_finite() || !flag(converged, i) {
                Err(NotVisibleReason::NoConvergence)
            } else if !flag(face, i) {
                Err(NotVisibleReason::WrongFace)
            } else if !flag(inside, i) {
                Err(NotVisibleReason::OutsideExtent)
            } else if check_occlusion && p.segment_occluded(x) {
                Err(NotVisibleReason::SelfOccluded)
            } else {
                Ok(())
            };
            out.push(Judged {
                point,
                residual_rad: lane(residual, i),
                polish_residual: lane(residual, i),
                iterations: lane_iterations[i],
                verdict,
                sensitivity: Some(Sensitivity {
                    to_eye: lane(sens.to_eye, i),
                    to_target: lane(sens.to_target, i),
                    error: lane(sens.error, i),
                    eye_distance: 1.0 / lane(lin.inv_lc, i),
                    rounding_unit: sens.rounding_unit,
                }),
            });
        }
    }
}
