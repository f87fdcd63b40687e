//! The driver of the candidate-based solvers: the one place where a [`Solver`] picks its
//! candidates. A target on the mirror and the degenerate configurations (c and P on the axis)
//! are settled first; then the solver's candidates, with the foot seeds of c and P, are
//! polished and judged — f64 problems [`crate::reflect::batch::LANES`] candidates at a time
//! ([`batch::settle_candidates`]), other precisions one by one ([`Problem::settle_each`]) —
//! and deduplicated ([`Problem::finalize`]).

use super::problem::{Judged, Problem, Structure, FOOT_SEED_NEAR_GRID, FOOT_SEED_NEAR_POLYNOMIAL};
use super::{
    batch, degenerate, grid, polynomial, quadric_intersection, Candidates, Reflections, Solver,
    MAX_CANDIDATES,
};
use crate::real::Real;
use arrayvec::ArrayVec;

/// `p` solved by the candidates of `solver` ([`Solver::Fast`] takes the quadric-intersection
/// candidates here: [`super::fast`] calls this only for the configurations it does not cover),
/// residuals re-evaluated in f64 by `check` (the same problem in f64).
pub(crate) fn solve_by_candidates<R: Real>(
    p: &Problem<R>,
    solver: Solver,
    check: &Problem<f64>,
) -> Reflections {
    if let Some(r) = p.target_on_mirror() {
        return r;
    }
    let cfg = p.classify();
    if let Structure::Degenerate { origin, axis } = cfg {
        return degenerate::solve(p, origin, axis, check);
    }
    let mut cands: Candidates<R> = ArrayVec::new();
    // The search, and how near c or P must be to the mirror for its foot point to seed a polish
    // (f32 coefficients merge roots 10⁸ times further apart: the grid's threshold).
    let (iters, near) = match solver {
        Solver::QuadricIntersection | Solver::Fast => (
            quadric_intersection::candidates(p, &cfg, &mut cands),
            FOOT_SEED_NEAR_GRID,
        ),
        Solver::Polynomial => (
            polynomial::candidates(p, &cfg, &mut cands),
            match R::AT_LEAST_F64 {
                true => FOOT_SEED_NEAR_POLYNOMIAL,
                false => FOOT_SEED_NEAR_GRID,
            },
        ),
        Solver::Reference => (grid::candidates(p, &mut cands), FOOT_SEED_NEAR_GRID),
    };
    p.push_foot_seeds(&mut cands, R::k(near));
    let check_occlusion = !p.occlusion_impossible();
    let mut settled: ArrayVec<Judged, MAX_CANDIDATES> = ArrayVec::new();
    if R::IS_F64 {
        // `check` is this very problem (f64 is its own check): the lanes polish it.
        batch::settle_candidates(check, &cands, check_occlusion, &mut settled);
    } else {
        p.settle_each(&cands, check, check_occlusion, &mut settled);
    }
    p.finalize(&settled, iters, check)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::V3;
    use crate::reflect::planted::seeded;

    /// Each solver returns each planted reflection point that passes the visibility tests, and
    /// none that fails them, on every test mirror and face, in general position and at the
    /// S-curve's branch junctions.
    #[test]
    fn every_solver_returns_each_planted_point_exactly_when_it_is_visible() {
        let mut wrong = Vec::new();
        let mut seen = 0;
        for junctions in [false, true] {
            for pl in seeded(6, 31, junctions) {
                let p = pl.problem();
                let visible = p.validate(pl.r, !p.occlusion_impossible()).is_ok();
                seen += usize::from(visible);
                for solver in [
                    Solver::QuadricIntersection,
                    Solver::Polynomial,
                    Solver::Reference,
                    Solver::Fast,
                ] {
                    let r = match solver {
                        Solver::Fast => super::super::fast::solve(&p, &p),
                        _ => solve_by_candidates(&p, solver, &p),
                    };
                    let found = r
                        .points()
                        .iter()
                        .any(|q| (V3::from_dvec3(q.point) - pl.r).length() < 1e-9 * p.s.scale);
                    if found != visible {
                        wrong.push((solver, junctions, visible, pl));
                    }
                }
            }
        }
        assert!(seen > 50, "only {seen} planted points visible");
        assert!(
            wrong.is_empty(),
            "{} wrong answers: {wrong:#?}",
            wrong.len()
        );
    }
}
