//! The sphere's convex face seen from outside, batched: the bracketed Newton iteration of
//! [`crate::reflect::fast`] in the plane of the centre O, c and P (module docs of
//! [`super`]).

use super::lanes::{flag, lane, select, splat, Mask, F, V};
use super::{settle_lanes, write_answer, Inputs, Lane, BLOCK, GROUPS, LANES};
use crate::quadric::Surface;
use crate::reflect::{Reflections, Target};
use arrayvec::ArrayVec;
use glam::DVec3;
use wide::{CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};

/// Newton steps every lane takes before the stragglers are gathered (the sphere workload of
/// `bench solvers` converges within 5 steps for 80 % of its visible configurations).
const FIXED_STEPS: u32 = 5;

/// The scalar fast path's own iteration limit.
const MAX_ITERATIONS: u32 = 60;

/// Per-lane geometry of the sphere problem in the plane of O, c and P (units of r).
#[derive(Clone, Copy)]
struct Plane {
    inputs: Inputs,
    e1: V,
    e2: V,
    c1: F,
    p1: F,
    p2: F,
    simple: Mask,
    /// The seed `t`, the bracket's upper end `t_P` and the step tolerance.
    seed: F,
    t_p: F,
    tol: F,
}

#[inline(always)]
fn centre(s: &Surface<f64>) -> V {
    let zero = splat(0.0);
    V {
        x: zero,
        y: zero,
        z: splat(-0.5 * s.b),
    }
}

/// The set-up of [`crate::reflect::fast`]'s sphere path for [`LANES`] configurations.
#[inline(always)]
fn plane(s: &Surface<f64>, configs: &[(DVec3, Target)]) -> Plane {
    let eps = f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let inv_r = 1.0 / (s.c + s.b * s.b * 0.25).sqrt();
    let inputs = Inputs::gather(configs);
    let finite = inputs.finite;
    let o = centre(s);
    let (e1, cl) = inputs.eye.sub(o).normalize_len();
    let c1 = cl * inv_r;
    // P in the plane in units of r, or the unit direction of a point at infinity.
    let v = V::select(finite, inputs.raw.sub(o).scale(splat(inv_r)), inputs.dir);
    let vl = v.length();
    let p1 = v.dot(e1);
    let (e2, p2) = v.sub(e1.scale(p1)).normalize_len();
    // The simple configuration: c outside, c, O and P not collinear, P outside the ball.
    let simple = c1.cmp_gt(one)
        & p2.cmp_gt(vl * 1e-9)
        & (!finite | vl.cmp_gt(splat(1.0 + 8.0 * eps)))
        & inputs.all_finite();
    // tan(θ_P/2) without cancellation; 4 tan(θ_P/4) ≥ θ_P ≥ π tan(θ_P/4) sets the tolerance.
    let t_p = select(p1.cmp_ge(zero), p2 / (vl + p1), (vl - p1) / p2);
    let sec_p = (t_p * t_p + 1.0).sqrt();
    let gc = (c1 - 1.0) / c1;
    let gp = select(finite, (vl - 1.0) / vl, one);
    let w = gc / (gc + gp);
    Plane {
        inputs,
        e1,
        e2,
        c1,
        p1,
        p2,
        simple,
        seed: w * t_p / ((one - w) * (sec_p - 1.0) + 1.0),
        t_p,
        tol: t_p / (sec_p + 1.0) * (8.0 * eps),
    }
}

/// The Newton iteration's state per lane.
#[derive(Clone, Copy)]
struct Newton {
    t: F,
    lo: F,
    hi: F,
    tol: F,
    c1: F,
    p1: F,
    p2: F,
    /// 1 for a finite target, 0 for a direction.
    finite: F,
    /// Lanes still iterating (the others keep their root).
    active: Mask,
    /// Steps taken per lane.
    iterations: F,
}

impl Newton {
    /// One bracketed Newton step of [`crate::reflect::fast`]'s sphere path on every active lane; a lane
    /// that hits the root exactly or takes a step below tolerance stops.
    #[inline(always)]
    fn step(&mut self) {
        let (one, zero) = (splat(1.0), splat(0.0));
        let finite = self.finite.cmp_gt(zero);
        let t = self.t;
        let t2 = t * t;
        let sec2 = t2 + 1.0;
        let inv_sec2 = one / sec2;
        let (cs, sn) = ((one - t2) * inv_sec2, t * 2.0 * inv_sec2);
        // |c − R| and |P − R| (1 for a direction), their reciprocals from one division.
        let (ax, ay) = (self.c1 - cs, -sn);
        let la = (ax * ax + ay * ay).sqrt();
        let (bx, by) = (self.p1 - cs, self.p2 - sn);
        let lb = select(finite, (bx * bx + by * by).sqrt(), one);
        let inv_ab = one / (la * lb);
        let (inv_la, inv_lb) = (lb * inv_ab, la * inv_ab);
        let ta = (cs * ay - sn * ax) * inv_la;
        let ra = cs * ax + sn * ay;
        let tb_point = (cs * by - sn * bx) * inv_lb;
        let dtb_point = (tb_point * tb_point - (cs * bx + sn * by) - 1.0) * inv_lb;
        let tb = select(finite, tb_point, cs * self.p2 - sn * self.p1);
        let dtb = select(finite, dtb_point, -(cs * self.p1 + sn * self.p2));
        let f = ta + tb;
        let df = (ta * ta - ra - 1.0) * inv_la + dtb;
        let moving = self.active & !f.cmp_eq(zero);
        let positive = f.cmp_gt(zero);
        let lo = select(positive, t, self.lo);
        let hi = select(positive, self.hi, t);
        let newton = t - f * sec2 / (df * 2.0);
        let inside = newton.cmp_gt(lo) & newton.cmp_lt(hi);
        let next = select(inside, newton, (lo + hi) * 0.5);

        // Done when the step is below tolerance, or when a Newton step (not a bisection) is so
        // small that quadratic convergence puts the next error far below it (|e₊| ≈ K·step²,
        // step ≤ 10⁻⁴·√tol): that saves the step that would only confirm convergence.
        // Validation checks the residual either way.
        let step = (next - t).abs() * inv_sec2 * 2.0;
        let done = step.cmp_le(self.tol) | (inside & (step * step).cmp_le(self.tol * 1e-8));
        self.lo = select(moving, lo, self.lo);
        self.hi = select(moving, hi, self.hi);
        self.t = select(moving, next, t);
        self.iterations += self.active & one;
        self.active = moving & !done;
    }
}

/// The sphere's convex face seen from outside, up to [`BLOCK`] configurations (module docs).
/// Writes one answer per configuration into `out`.
pub(super) fn block(s: &Surface<f64>, configs: &[(DVec3, Target)], out: &mut [&mut Reflections]) {
    let n = configs.len();
    debug_assert!(n <= BLOCK);
    // Set-up, LANES at a time (the last chunk padded with its first configuration).
    let mut planes = ArrayVec::<Plane, { BLOCK / LANES }>::new();
    for chunk in configs.chunks(LANES) {
        planes.push(plane(s, chunk));
    }

    // Newton, first FIXED_STEPS steps for every lane with no branch on the data, GROUPS
    // independent vectors interleaved so that one step's division and square-root latency
    // overlaps the others'; a lane stops moving once its step is below tolerance. The few lanes
    // still moving then continue, gathered LANES at a time, up to the scalar path's limit.
    let mut state: ArrayVec<Newton, { BLOCK / LANES }> = planes
        .iter()
        .map(|p| Newton {
            t: p.seed,
            lo: splat(0.0),
            hi: p.t_p,
            tol: p.tol,
            c1: p.c1,
            p1: p.p1,
            p2: p.p2,
            finite: select(p.inputs.finite, splat(1.0), splat(0.0)),
            active: p.simple,
            iterations: splat(0.0),
        })
        .collect();
    for group in state.chunks_mut(GROUPS) {
        for _ in 0..FIXED_STEPS {
            for st in group.iter_mut() {
                st.step();
            }
        }
    }
    let mut t_final = [0.0f64; BLOCK];
    let mut iterations = [0u32; BLOCK];
    let mut converged = [false; BLOCK];
    let mut leftover = ArrayVec::<(usize, usize), BLOCK>::new();
    for (k, (st, p)) in state.iter().zip(&planes).enumerate() {
        for i in 0..LANES {
            let idx = k * LANES + i;
            t_final[idx] = lane(st.t, i);
            iterations[idx] = lane(st.iterations, i) as u32;
            converged[idx] = flag(p.simple, i) && !flag(st.active, i);
            if flag(st.active, i) {
                leftover.push((k, i));
            }
        }
    }
    for lanes in leftover.chunks(LANES) {
        let at = |i: usize| lanes[i.min(lanes.len() - 1)];
        let field = |f: &dyn Fn(&Newton) -> F| {
            F::new(std::array::from_fn(|i| {
                let (k, j) = at(i);
                lane(f(&state[k]), j)
            }))
        };
        let mut st = Newton {
            t: field(&|s| s.t),
            lo: field(&|s| s.lo),
            hi: field(&|s| s.hi),
            tol: field(&|s| s.tol),
            c1: field(&|s| s.c1),
            p1: field(&|s| s.p1),
            p2: field(&|s| s.p2),
            finite: field(&|s| s.finite),
            active: field(&|s| s.active),
            iterations: field(&|s| s.iterations),
        };
        for _ in FIXED_STEPS..MAX_ITERATIONS {
            if !st.active.any() {
                break;
            }
            st.step();
        }
        for (i, &(k, j)) in lanes.iter().enumerate() {
            let idx = k * LANES + j;
            t_final[idx] = lane(st.t, i);
            iterations[idx] = lane(st.iterations, i) as u32;
            converged[idx] = !flag(st.active, i);
        }
    }

    // Validation and the error estimate, LANES at a time.
    for (k, p) in planes.iter().enumerate() {
        let t = F::new(std::array::from_fn(|i| {
            t_final[(k * LANES + i).min(BLOCK - 1)]
        }));
        for (i, answer) in finish(s, p, t).into_iter().enumerate().take(n - k * LANES) {
            let idx = k * LANES + i;
            write_answer(
                s,
                configs[idx],
                answer,
                converged[idx],
                iterations[idx],
                out[idx],
            );
        }
    }
}

/// The face test, validation and error estimate of [`LANES`] converged roots `t`.
#[inline(always)]
fn finish(s: &Surface<f64>, p: &Plane, t: F) -> [Lane; LANES] {
    let eps = f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let radius = (s.c + s.b * s.b * 0.25).sqrt();
    let t2 = t * t;
    let den = one / (t2 + 1.0);
    let cs = (one - t2) * den;
    let sn = t * den * 2.0;
    // The in-plane face test: P behind the horizon when the root clearly fails it.
    let margin = splat(-64.0 * eps);
    let toward_p = p.p1 * cs + p.p2 * sn - select(p.inputs.finite, one, zero);
    let behind = (p.c1 * cs - 1.0).cmp_lt(margin) | toward_p.cmp_lt(margin);
    let r = centre(s).add(p.e1.scale(cs * radius).add(p.e2.scale(sn * radius)));
    // The tangent basis (t̂, e₃): t̂ in the plane of O, c and P, e₃ across it.
    let tangent = p.e2.scale(cs).sub(p.e1.scale(sn));
    settle_lanes(s, &p.inputs, r, Some((tangent, p.e1.cross(p.e2))), behind)
}
