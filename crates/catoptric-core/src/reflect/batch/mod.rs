//! Batched solves: many configurations at once, [`LANES`] of them side by side in SIMD lanes
//! where the configuration allows it.
//!
//! The scalar solvers spend most of their time waiting on the latency of one Newton step's
//! divisions and square roots. A batch runs the same iteration for [`LANES`] independent
//! configurations side by side (structure of arrays, branch-free: masks and selects), which the
//! `wide` crate maps to AVX (the build targets x86-64-v3, `.cargo/config.toml`; SSE2 pairs or
//! scalar code elsewhere). Division and square root dominate, and their throughput is what
//! vectors buy; `GROUPS` (4) independent vectors are kept in flight so that their latencies
//! overlap.
//!
//! * **Sphere, convex face seen from outside** (the common case of [`Solver::Fast`] in f64): the
//!   bracketed Newton iteration of the fast path (`reflect/fast.rs`) in the plane of the centre, c and P — same
//!   function, same bracket — with the seed `tan(w θ_P/2)` replaced by the rational
//!   interpolation `w t_P / (1 + (1 − w)(√(1 + t_P²) − 1))`, `t_P = tan(θ_P/2)` (exact at
//!   w = 0, ½, 1, no trigonometry), and a stopping rule that also ends on a step small enough
//!   for quadratic convergence to finish the job; then the same validation (law residual
//!   ≤ 5·10⁻¹³ rad, on the surface, both points on the reflective side, extent) and the same
//!   first-order error estimate ([`super::condition`]) evaluated lane-wise.
//! * **Ellipsoid, paraboloid, hyperboloid sheet, convex face seen from outside**: the segment
//!   test and Gauss–Newton from the best of four seeds (`convex.rs`).
//! * Every lane the vector kernels do not settle (the configuration is not the simple one, the
//!   iteration did not converge within the scalar path's 60 steps, a grazing face test), and every
//!   other solver, mirror or precision, is solved by the scalar path: a batch returns what
//!   [`super::solve`] returns for each configuration, up to the last digits of
//!   a converged point (tests/batch.rs checks it).

mod candidates;
mod convex;
mod derivatives;
mod lanes;
mod sphere;

pub use candidates::settle_candidates;
pub use derivatives::derivatives_into;

use super::condition::Sensitivity;
use super::{
    solve, NotVisibleReason, Options, Precision, ReflectionPoint, Reflections, Solver, Target,
};
use crate::quadric::{QuadricKind, Surface};
use arrayvec::ArrayVec;
use glam::DVec3;
use lanes::{flag, lane, select, sensitivity, splat, Jacobian, Lin, Mask, V};
use wide::{CmpGt, CmpLe};

/// Configurations solved side by side (4 f64: one AVX register).
pub const LANES: usize = 4;

/// Configurations per block of a kernel.
const BLOCK: usize = 64;

/// Independent vectors the iterations keep in flight, so that one step's division and
/// square-root latency overlaps the others'.
const GROUPS: usize = 4;

/// Solves every `(eye, target)` configuration (mirror frame of `surface`) into `out`
/// (`out.len() == configs.len()`), overwriting each answer in place: the same answers as
/// [`super::solve`] one by one. What a render loop that re-projects the same vertices every frame
/// uses (an answer is written without moving the whole [`Reflections`]);
/// [`crate::quadric::Mirror::reflections_into`] is its world-frame form.
///
/// # Panics
/// If `out` and `configs` differ in length.
pub fn solve_into(
    surface: &Surface<f64>,
    configs: &[(DVec3, Target)],
    options: &Options,
    out: &mut [Reflections],
) {
    assert_eq!(configs.len(), out.len(), "one answer per configuration");
    let fast_f64 = *options == Options::new(Solver::Fast, Precision::F64);
    // The convex face seen from outside, where the fast path applies (one solution at most).
    let convex = fast_f64 && surface.occlusion_impossible();
    if convex && surface.kind == QuadricKind::Sphere {
        for (block, answers) in configs.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            // Targets the sphere hides from the eye are answered at once (the convex kernel
            // tests its lanes itself); the others are solved together.
            let mut live = ArrayVec::<(DVec3, Target), BLOCK>::new();
            let mut slots = ArrayVec::<&mut Reflections, BLOCK>::new();
            for (&config, answer) in block.iter().zip(answers.iter_mut()) {
                if hidden_by_body(surface, config) {
                    *answer = Reflections::NotVisible(NotVisibleReason::Behind);
                } else {
                    live.push(config);
                    slots.push(answer);
                }
            }
            if !live.is_empty() {
                sphere::block(surface, &live, &mut slots);
            }
        }
    } else if convex {
        for (block, answers) in configs.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            convex::block(surface, block, answers);
        }
    } else {
        for (&(eye, target), answer) in configs.iter().zip(out) {
            *answer = solve(surface, eye, target, options);
        }
    }
}

/// Whether the scalar fast path answers `Behind` at once: c and P outside the convex body the
/// mirror's sheet bounds and the segment c–P entering it
/// ([`crate::reflect::problem::Problem::segment_enters_body`], which states why such a P has no
/// reflection point).
#[inline]
fn hidden_by_body(s: &Surface<f64>, (eye, target): (DVec3, Target)) -> bool {
    use crate::real::V3;
    let p = crate::reflect::problem::Problem::new(
        *s,
        V3::from_dvec3(eye),
        super::solver_target(target),
    );
    s.value(p.eye) > 0.0
        && p.target_point().is_none_or(|q| s.value(q) > 0.0)
        && p.segment_enters_body()
}

/// Sets `answer` to the single point `p` in place.
#[inline(always)]
fn set_single_point(answer: &mut Reflections, p: ReflectionPoint) {
    if !matches!(answer, Reflections::Visible(_)) {
        *answer = Reflections::Visible(ArrayVec::new());
    }
    if let Reflections::Visible(v) = answer {
        v.clear();
        v.push(p);
    }
}

/// What a kernel made of one configuration.
#[derive(Clone, Copy, Debug)]
enum Lane {
    Point(ReflectionPoint),
    NotVisible(NotVisibleReason),
    /// Not settled here: the scalar path decides.
    Scalar,
}

/// The inputs of [`LANES`] configurations in the mirror frame.
#[derive(Clone, Copy)]
struct Inputs {
    eye: V,
    /// The target as given (point, or direction before normalisation).
    raw: V,
    /// The unit direction of a point at infinity (of `raw` for a point: unused).
    dir: V,
    /// Lanes whose target is a finite point.
    finite: Mask,
}

impl Inputs {
    #[inline(always)]
    fn gather(configs: &[(DVec3, Target)]) -> Inputs {
        let at = |i: usize| configs[i.min(configs.len() - 1)];
        let targets: [Target; LANES] = std::array::from_fn(|i| at(i).1);
        let raw = V::gather(targets.map(|t| match t {
            Target::Point(p) | Target::Direction(p) => p,
        }));
        Inputs {
            eye: V::gather(std::array::from_fn(|i| at(i).0)),
            raw,
            dir: raw.normalize_len().0,
            finite: lanes::mask_from(targets.map(|t| matches!(t, Target::Point(_)))),
        }
    }

    /// The residual ε at `r` and its linearisation ([`Lin`]; reciprocals taken once).
    #[inline(always)]
    fn linearize(&self, s: &Surface<f64>, r: V) -> Lin {
        let (one, zero) = (splat(1.0), splat(0.0));
        let (nh, nl) = lanes::normal(s, r).normalize_len();
        let to_eye = self.eye.sub(r);
        let inv_lc = one / to_eye.length();
        let to_p = self.raw.sub(r);
        let inv_lp = select(self.finite, one / to_p.length(), zero);
        let uc = to_eye.scale(inv_lc);
        Lin {
            a: s.a,
            nh,
            inv_nl: one / nl,
            uc,
            inv_lc,
            up: V::select(self.finite, to_p.scale(inv_lp), self.dir),
            inv_lp,
            mu: nh.dot(uc),
        }
    }

    /// Lanes whose coordinates are all finite.
    #[inline(always)]
    fn all_finite(&self) -> Mask {
        let ok = |v: V| v.x.is_finite() & v.y.is_finite() & v.z.is_finite();
        ok(self.eye) & ok(self.raw)
    }
}

/// The validation of [`super::problem::Problem::validate_with_residual`] and the error estimate
/// of [`LANES`] converged points `r` (the law residual taken as the chord |û_P − r̂|, equal to
/// the angle to rounding below the 5·10⁻¹³ rad required). `sphere_basis` is, on a sphere, an
/// orthonormal tangent basis at `r`. Lanes in `behind` are answered `Behind`; lanes that fail a
/// test other than the extent go to the scalar path, which polishes or falls back.
#[inline(never)]
fn settle_lanes(
    s: &Surface<f64>,
    inp: &Inputs,
    r: V,
    sphere_basis: Option<(V, V)>,
    behind: Mask,
) -> [Lane; LANES] {
    let eps = f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let (nh, nl) = lanes::normal(s, r).normalize_len();
    let to_eye = inp.eye.sub(r);
    let lc = to_eye.length();
    let inv_lc = one / lc;
    let to_p = inp.raw.sub(r);
    let inv_lp = select(inp.finite, one / to_p.length(), zero);
    let uc = to_eye.scale(inv_lc);
    let up = V::select(inp.finite, to_p.scale(inv_lp), inp.dir);
    let lin = Lin {
        a: s.a,
        nh,
        inv_nl: one / nl,
        uc,
        inv_lc,
        up,
        inv_lp,
        mu: nh.dot(uc),
    };
    let residual = lin.eps().length();
    let r_max = r.x.abs().max(r.y.abs()).max(r.z.abs());
    let surface_tol = (nl * (r_max + s.scale) + s.c.abs()) * (1e3 * eps);
    let jac = match sphere_basis {
        Some((t1, t2)) => Jacobian {
            j1: lin.d_eps_sphere_tangent(t1),
            j2: lin.d_eps_sphere_tangent(t2),
            jn: lin.d_eps_sphere_normal(),
        },
        None => Jacobian::at(&lin),
    };
    let sens = sensitivity(s, &lin, &jac, inp.eye, inp.raw, inp.finite, r);
    let valid = residual.cmp_le(splat(5e-13))
        & lanes::value(s, r).abs().cmp_le(surface_tol)
        & (lin.mu * s.sigma).cmp_gt(zero)
        & (nh.dot(up) * s.sigma).cmp_gt(zero)
        & sens.error.is_finite();
    let inside = lanes::in_extent(s, r);
    std::array::from_fn(|i| {
        if flag(behind, i) {
            Lane::NotVisible(NotVisibleReason::Behind)
        } else if !flag(valid, i) {
            Lane::Scalar
        } else if !flag(inside, i) {
            Lane::NotVisible(NotVisibleReason::OutsideExtent)
        } else {
            Lane::Point(ReflectionPoint {
                point: r.lane(i),
                residual_rad: lane(residual, i),
                iterations: 0,
                sensitivity: Sensitivity {
                    to_eye: lane(sens.to_eye, i),
                    to_target: lane(sens.to_target, i),
                    error: lane(sens.error, i),
                    eye_distance: lane(lc, i),
                    rounding_unit: sens.rounding_unit,
                },
            })
        }
    })
}

/// Writes one configuration's answer: the lane's own where it settled (`converged`), the scalar
/// path's otherwise.
#[inline(always)]
fn write_answer(
    s: &Surface<f64>,
    config: (DVec3, Target),
    lane: Lane,
    converged: bool,
    iterations: u32,
    answer: &mut Reflections,
) {
    match lane {
        Lane::Point(mut pt) if converged => {
            pt.iterations = iterations;
            set_single_point(answer, pt);
        }
        Lane::NotVisible(reason) if converged => *answer = Reflections::NotVisible(reason),
        _ => {
            let (eye, target) = config;
            *answer = solve(s, eye, target, &Options::default())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;
    use rand::{Rng, SeedableRng};

    /// Every target `hidden_by_body` settles has no reflection point by the reference solver
    /// (the robust one, not the batch it short-cuts), on the test mirrors that bound a convex
    /// body (two spheres, two ellipsoids, a paraboloid; cut extents and apertures), from 4 000
    /// seeded eye–target pairs each (half the targets anywhere around the body, half behind it
    /// as the eye sees it); and the culling is not vacuous (at least a tenth of them culled).
    #[test]
    fn culled_targets_have_no_reflection_point() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        // The kinds whose σ = +1 face bounds a convex body the segment test applies to.
        let bounded = |m: &crate::quadric::Mirror| {
            matches!(
                m.quadric.kind(),
                QuadricKind::Sphere
                    | QuadricKind::ProlateEllipsoid
                    | QuadricKind::OblateEllipsoid
                    | QuadricKind::Paraboloid
            )
        };
        let mirrors = CASES.map(|case| mirror(case, Face::Positive));
        for m in mirrors.iter().filter(|m| bounded(m)) {
            let (a, b, c) = (m.quadric.a, m.quadric.b, m.quadric.c);
            let (z_min, z_max) = (m.extent.z_min, m.extent.z_max);
            let s = m.surface::<f64>();
            let size = z_max - z_min;
            let mid = DVec3::new(0.0, 0.0, 0.5 * (z_min + z_max));
            let mut around = |reach: f64| {
                mid + DVec3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ) * size
                    * reach
            };
            let (mut culled, mut tried) = (0, 0);
            for k in 0..4000 {
                // Half the targets anywhere around, half behind the body as the eye sees it.
                let eye = around(4.0);
                let p = if k % 2 == 0 {
                    around(3.0)
                } else {
                    let jitter = around(0.6) - mid;
                    mid + (mid - eye).normalize() * size * 1.5 + jitter
                };
                let config = (eye, Target::Point(p));
                if s.value(crate::real::V3::from_dvec3(eye)) <= 0.0 {
                    continue;
                }
                tried += 1;
                if hidden_by_body(&s, config) {
                    culled += 1;
                    let r = solve(
                        &s,
                        eye,
                        Target::Point(p),
                        &Options::new(Solver::Reference, Precision::F64),
                    );
                    assert!(
                        r.points().is_empty(),
                        "{a} {b} {c}: eye {eye} target {p} culled, but {r:?}"
                    );
                }
            }
            assert!(culled * 10 > tried, "{a} {b} {c}: {culled} of {tried}");
        }
    }
}
