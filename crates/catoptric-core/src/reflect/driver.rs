//! The driver of the candidate-based solvers: the one place where a [`Solver`] picks its
//! candidates. A target on the mirror and the degenerate configurations (c and P on the axis)
//! are settled first; then the solver's candidates, with the foot seeds of c and P, are
//! polished, validated and deduplicated ([`Problem::finalize`]).

use super::problem::{Config, Problem, FOOT_SEED_NEAR_GRID, FOOT_SEED_NEAR_POLYNOMIAL};
use super::{
    degenerate, polynomial, quadric_intersection, reference, Candidates, Reflections, Solver,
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
    if let Config::Degenerate { origin, axis } = cfg {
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
        Solver::Reference => (reference::candidates(p, &mut cands), FOOT_SEED_NEAR_GRID),
    };
    p.push_foot_seeds(&mut cands, R::k(near));
    p.finalize(&cands, iters, check)
}
