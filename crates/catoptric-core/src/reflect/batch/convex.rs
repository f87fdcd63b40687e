//! The convex face of an ellipsoid, paraboloid or hyperboloid sheet seen from outside, batched:
//! the Gauss–Newton iteration of [`crate::reflect::fast`] from its Gauss-map seed, [`LANES`]
//! configurations per vector.
//!
//! Before iterating, each configuration gets the test that settles most invisible ones at once:
//! with c and P outside the convex body K bounded by the mirror's sheet, P has a reflection point
//! on the sheet **iff the segment c–P does not enter K** (the ellipsoid of foci c, P through a
//! reflection point touches K there from outside, so it and K lie on either side of the tangent
//! plane; conversely the smallest such ellipsoid that touches K touches it at a reflection
//! point). For a point at infinity the segment is the ray from c along its direction. So when
//! `f(t) = F(c + t (P − c))` dips below zero inside (0, 1) on the mirror's sheet, the answer is
//! `Behind` — the scalar fast path applies the same test
//! ([`crate::reflect::problem::Problem::segment_enters_body`]).
//!
//! Gauss–Newton: `FIXED_STEPS` full steps on every lane with no branch on the data (a lane stops
//! moving once its residual is at rounding level or its step is small enough for quadratic
//! convergence to finish), [`super::GROUPS`] vectors interleaved; the stragglers continue
//! gathered, with the scalar polish's backtracking, up to its 30 steps; then the shared
//! validation and error estimate.

use super::lanes::{
    flag, gauss_newton_step, lane, line_quadratic, normal, retract, select, splat, value, Lin,
    Mask, F, V,
};
use super::{settle_lanes, write_answer, Inputs, BLOCK, GROUPS, LANES};
use crate::quadric::Surface;
use crate::reflect::{Reflections, Target};
use arrayvec::ArrayVec;
use glam::DVec3;
use wide::{CmpEq, CmpGt, CmpLe, CmpLt};

/// Gauss–Newton steps every lane takes before the stragglers are gathered (the convex workloads
/// of `bench solvers` converge in 4–6 steps for 95 % of their visible configurations).
const FIXED_STEPS: u32 = 6;

/// The scalar fast path's own iteration limit.
const MAX_ITERATIONS: u32 = 30;

/// What the kernel knows of the mirror (constants of the surface).
struct Body {
    /// A point inside K on the axis (centre, or the focus inside the sheet) seeding the
    /// Gauss map.
    interior_z: f64,
    /// For a hyperboloid: the centre z₀ and the side of it the mirror's sheet is on (±1).
    sheet: Option<(f64, f64)>,
}

impl Body {
    /// Lanes whose point `x` is on the mirror's sheet (always, but for a hyperboloid).
    #[inline(always)]
    fn on_sheet(&self, x: V) -> Mask {
        match self.sheet {
            Some((z0, side)) => ((x.z - z0) * side).cmp_gt(splat(0.0)),
            None => splat(f64::from_bits(u64::MAX)),
        }
    }

    fn new(s: &Surface<f64>) -> Body {
        Body {
            interior_z: s.interior_point_z(),
            sheet: s.mirror_sheet(),
        }
    }
}

/// The Gauss–Newton state of [`LANES`] configurations.
#[derive(Clone, Copy)]
struct Lanes {
    inputs: Inputs,
    r: V,
    active: Mask,
    iterations: F,
}

/// The set-up: which lanes the kernel takes (`simple`), which the segment test settles
/// (`behind`), and the Gauss-map seed of the others.
#[inline(always)]
fn setup(s: &Surface<f64>, body: &Body, configs: &[(DVec3, Target)]) -> (Lanes, Mask, Mask) {
    let eps = f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let inp = Inputs::gather(configs);
    let (c, finite) = (inp.eye, inp.finite);
    let max_abs = |v: V| v.x.abs().max(v.y.abs()).max(v.z.abs());
    // Clearly outside K (as the scalar path's "target on the mirror" test, 250× wider).
    let outside = |x: V| {
        let tol = (normal(s, x).length() * (max_abs(x) + s.scale) + s.c.abs()) * (1e3 * eps);
        value(s, x).cmp_gt(tol)
    };
    // c and P both near the axis: the degenerate configurations are the scalar path's.
    let near_axis = |x: V, size: F| (x.x * x.x + x.y * x.y).cmp_le(size * size * 1e-18);
    let degenerate = near_axis(c, max_abs(c) + s.scale)
        & select(
            finite,
            near_axis(inp.raw, max_abs(inp.raw) + s.scale),
            near_axis(inp.dir, one),
        );
    // The segment test: f(t) = qa t² + 2 qb t + qc along d = P − c (or the direction).
    let d = V::select(finite, inp.raw.sub(c), inp.dir);
    let qa = d.x * d.x + d.y * d.y + d.z * d.z * s.a;
    let qb = c.x * d.x + c.y * d.y + c.z * d.z * s.a + d.z * (0.5 * s.b);
    let qc = value(s, c);
    let t_min = -qb / qa;
    let x_min = c.add(d.scale(t_min));
    let f_min = qc - qb * qb / qa;
    // Depth of the dip below the surface (≈ f / |∇F|), beyond rounding.
    let depth = -f_min / (normal(s, x_min).length() * 2.0);
    let on_sheet = body.on_sheet(x_min);
    let t_max = select(finite, one, splat(f64::INFINITY));
    let dips = qa.cmp_gt(zero)
        & t_min.cmp_gt(zero)
        & t_min.cmp_lt(t_max)
        & depth.cmp_gt(splat(1e-9 * s.scale))
        & on_sheet;
    // A direction in a hyperboloid's asymptotic cone (qa < 0): the ray ends inside the sheet it
    // points to, and never dips into the other. Toward the mirror's sheet, P is inside K.
    let cone = !finite & qa.cmp_lt(zero);
    let into_mirror_sheet = match body.sheet {
        Some((_, side)) => (inp.dir.z * side).cmp_gt(zero),
        None => zero,
    };
    let behind = dips | (cone & into_mirror_sheet);
    let simple = inp.all_finite()
        & outside(c)
        & (!finite | outside(inp.raw))
        & !degenerate
        & (finite | qa.cmp_gt(zero) | (cone & splat(body.sheet.map_or(0.0, |_| 1.0)).cmp_gt(zero)));
    // The Gauss-map seed: the point whose outward normal bisects the directions of c and P seen
    // from the interior point.
    let o = V {
        x: zero,
        y: zero,
        z: splat(body.interior_z),
    };
    let dir_p = V::select(finite, inp.raw.sub(o).normalize_len().0, inp.dir);
    let n = c.sub(o).normalize_len().0.add(dir_p).normalize_len().0;
    // Candidate seeds, the one of smallest residual taken: that Gauss-map point; where the
    // ray from the interior point along the same normal leaves K; where the segment from the
    // interior point to c does (it always does: c is outside); and the foot of the normal
    // from P (a point near the mirror reflects near it).
    let (gauss, gauss_ok) = gauss_map_point(s, n);
    let (along_n, along_n_ok) = exit_point(s, o, n);
    let (toward_c, toward_c_ok) = exit_point(s, o, c.sub(o));
    let foot = retract(s, inp.raw);
    let foot_ok = finite & Lanes::usable(body, foot) & value(s, foot).abs().cmp_le(splat(1e-9));
    let probe = Lanes {
        inputs: inp,
        r: toward_c,
        active: zero,
        iterations: zero,
    };
    let mut seed = toward_c;
    let mut best = select(
        toward_c_ok,
        probe.residual_at(s, toward_c),
        splat(f64::INFINITY),
    );
    for (cand, ok) in [(gauss, gauss_ok), (along_n, along_n_ok), (foot, foot_ok)] {
        let res = probe.residual_at(s, cand);
        let better = ok & Lanes::usable(body, cand) & res.cmp_lt(best);
        seed = V::select(better, cand, seed);
        best = select(better, res, best);
    }
    let seeded = best.cmp_lt(splat(f64::INFINITY));
    let lanes = Lanes {
        inputs: inp,
        r: seed,
        active: simple & seeded & !behind,
        iterations: zero,
    };
    (lanes, simple & (seeded | behind), behind & simple)
}

/// The surface point whose outward (σ = +1) normal is the unit `n` ([`crate::reflect::fast`]'s
/// Gauss map), and the lanes where it exists.
#[inline(always)]
fn gauss_map_point(s: &Surface<f64>, n: V) -> (V, Mask) {
    let zero = splat(0.0);
    let hn = n.x * n.x + n.y * n.y;
    let lam = if s.a == 0.0 {
        recip_or_zero(n.z) * (0.5 * s.b)
    } else {
        let k = s.c + s.b * s.b / (4.0 * s.a);
        (recip_or_zero(hn * s.a + n.z * n.z) * (k * s.a)).sqrt()
    };
    let (x, y) = (n.x * lam, n.y * lam);
    let z = if s.a == 0.0 {
        (splat(s.c) - x * x - y * y) / s.b
    } else {
        (n.z * lam - 0.5 * s.b) / s.a
    };
    let r = V { x, y, z };
    let ok = lam.cmp_gt(zero) & lam.is_finite() & z.is_finite();
    (r, ok)
}

/// Where the ray `o + t d`, t > 0, from the point `o` inside K leaves it (F(o) < 0: the
/// positive root of `F(o + t d) = 0`), and the lanes where it does.
#[inline(always)]
fn exit_point(s: &Surface<f64>, o: V, d: V) -> (V, Mask) {
    let zero = splat(0.0);
    let (qa, qc, q, real) = line_quadratic(s, o, d);
    let (t1, t2) = (q / qa, qc / q);
    let t = select(t1.cmp_gt(zero), t1, t2);
    (o.add(d.scale(t)), real & t.cmp_gt(zero) & t.is_finite())
}

/// `1/x`, 0 where x = 0 (so that a failed seed is a masked lane, not a NaN).
#[inline(always)]
fn recip_or_zero(x: F) -> F {
    select(x.cmp_eq(splat(0.0)), splat(0.0), splat(1.0) / x)
}

impl Lanes {
    /// The residual ε at `r` and its linearisation.
    #[inline(always)]
    fn linearize(&self, s: &Surface<f64>, r: V) -> Lin {
        self.inputs.linearize(s, r)
    }

    /// |ε| at `r`.
    #[inline(always)]
    fn residual_at(&self, s: &Surface<f64>, r: V) -> F {
        self.linearize(s, r).eps().length()
    }

    /// Whether a retracted point can be taken: finite and on the mirror's sheet (the retraction
    /// may land on a hyperboloid's other sheet).
    #[inline(always)]
    fn usable(body: &Body, x: V) -> Mask {
        x.x.is_finite() & x.y.is_finite() & x.z.is_finite() & body.on_sheet(x)
    }

    /// One full Gauss–Newton step on the active lanes. A lane stops once its residual is at
    /// rounding level, or after a step so small (10⁻⁸ of the mirror) that quadratic
    /// convergence has put the error at rounding; a lane whose step is unusable stays put and
    /// active (a straggler, for [`Lanes::damped_step`]).
    #[inline(always)]
    fn step(&mut self, s: &Surface<f64>, body: &Body) {
        let lin = self.linearize(s, self.r);
        let e = lin.eps();
        let converged_now = e.length().cmp_le(splat(4.0 * f64::EPSILON));
        // Never more than half the mirror — or, far out on an unbounded sheet, half the
        // distance from the origin.
        let (step, sl) = gauss_newton_step(&lin, e, (self.r.length() + s.scale) * 0.5);
        let next = retract(s, self.r.add(step));
        let moving = self.active & !converged_now & Self::usable(body, next);
        self.r = V::select(moving, next, self.r);
        self.iterations += self.active & splat(1.0);
        let small = sl.cmp_le(splat(1e-8 * s.scale));
        self.active &= !converged_now & !(moving & small);
    }

    /// One Gauss–Newton step with the scalar polish's backtracking: the step is halved until
    /// the residual does not grow (at most 12 times); a lane that cannot move stops.
    #[inline(always)]
    fn damped_step(&mut self, s: &Surface<f64>, body: &Body) {
        let tiny = splat(4.0 * f64::EPSILON);
        let lin = self.linearize(s, self.r);
        let e = lin.eps();
        let norm = e.length();
        let converged_now = norm.cmp_le(tiny);
        let (mut step, sl) = gauss_newton_step(&lin, e, (self.r.length() + s.scale) * 0.5); // as in `step`
        let mut pending = self.active & !converged_now;
        let mut accepted = splat(0.0);
        for _ in 0..12 {
            if !pending.any() {
                break;
            }
            let cand = retract(s, self.r.add(step));
            let cand_norm = self.linearize(s, cand).eps().length();
            let ok = pending
                & Self::usable(body, cand)
                & (cand_norm.cmp_le(norm) | cand_norm.cmp_le(tiny));
            self.r = V::select(ok, cand, self.r);
            accepted |= ok;
            pending &= !ok;
            step = step.scale(splat(0.5));
        }
        self.iterations += self.active & splat(1.0);
        let small = sl.cmp_le(splat(1e-8 * s.scale));
        self.active &= !converged_now & accepted & !small;
    }
}

/// The convex face seen from outside, up to [`BLOCK`] configurations (module docs). Writes one
/// answer per configuration into `out`.
pub(super) fn block(s: &Surface<f64>, configs: &[(DVec3, Target)], out: &mut [Reflections]) {
    let n = configs.len();
    let body = Body::new(s);
    let mut lanes = ArrayVec::<Lanes, { BLOCK / LANES }>::new();
    let mut taken = ArrayVec::<Mask, { BLOCK / LANES }>::new();
    let mut behind = ArrayVec::<Mask, { BLOCK / LANES }>::new();
    for chunk in configs.chunks(LANES) {
        let (l, t, b) = setup(s, &body, chunk);
        lanes.push(l);
        taken.push(t);
        behind.push(b);
    }
    for group in lanes.chunks_mut(GROUPS) {
        for _ in 0..FIXED_STEPS {
            for l in group.iter_mut() {
                l.step(s, &body);
            }
        }
    }
    // The stragglers, gathered LANES at a time.
    let stragglers: ArrayVec<(usize, usize), BLOCK> = (0..n)
        .filter(|&k| flag(lanes[k / LANES].active, k % LANES))
        .map(|k| (k / LANES, k % LANES))
        .collect();
    for group in stragglers.chunks(LANES) {
        let at = |i: usize| group[i.min(group.len() - 1)];
        let pick = |f: &dyn Fn(&Lanes) -> F| {
            F::new(std::array::from_fn(|i| {
                let (k, j) = at(i);
                lane(f(&lanes[k]), j)
            }))
        };
        let pick_v = |f: &dyn Fn(&Lanes) -> V| V {
            x: pick(&|l| f(l).x),
            y: pick(&|l| f(l).y),
            z: pick(&|l| f(l).z),
        };
        let mut g = Lanes {
            inputs: Inputs {
                eye: pick_v(&|l| l.inputs.eye),
                raw: pick_v(&|l| l.inputs.raw),
                dir: pick_v(&|l| l.inputs.dir),
                finite: pick(&|l| l.inputs.finite),
            },
            r: pick_v(&|l| l.r),
            active: pick(&|l| l.active),
            iterations: pick(&|l| l.iterations),
        };
        for _ in FIXED_STEPS..MAX_ITERATIONS {
            if !g.active.any() {
                break;
            }
            g.damped_step(s, &body);
        }
        for (i, &(k, j)) in group.iter().enumerate() {
            let put = |dst: &mut F, src: F| dst.as_array_mut()[j] = lane(src, i);
            let l = &mut lanes[k];
            put(&mut l.r.x, g.r.x);
            put(&mut l.r.y, g.r.y);
            put(&mut l.r.z, g.r.z);
            put(&mut l.active, g.active);
            put(&mut l.iterations, g.iterations);
        }
    }
    // Validation and the error estimate.
    for (k, l) in lanes.iter().enumerate() {
        let answers = settle_lanes(s, &l.inputs, l.r, None, behind[k]);
        let on_sheet = body.on_sheet(l.r) | behind[k];
        for (i, answer) in answers.into_iter().enumerate().take(n - k * LANES) {
            let idx = k * LANES + i;
            let settled = flag(taken[k], i) && !flag(l.active, i) && flag(on_sheet, i);
            let iterations = lane(l.iterations, i) as u32;
            write_answer(s, configs[idx], answer, settled, iterations, &mut out[idx]);
        }
    }
}
