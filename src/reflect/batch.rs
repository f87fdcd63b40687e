//! Batched solves: many configurations at once, [`LANES`] of them side by side in SIMD lanes
//! where the configuration allows it.
//!
//! The scalar solvers spend most of their time waiting on the latency of one Newton step's
//! divisions and square roots. A batch runs the same iteration for [`LANES`] independent
//! configurations side by side (structure of arrays, branch-free: masks and selects), which the
//! `wide` crate maps to AVX (the build targets x86-64-v3, `.cargo/config.toml`; SSE2 pairs or
//! scalar code elsewhere). Division and square root dominate, and their throughput is what
//! vectors buy; [`GROUPS`] independent vectors are kept in flight so that their latencies
//! overlap.
//!
//! * **Sphere, convex face seen from outside** (the common case of [`Solver::Fast`] in f64): the
//!   bracketed Newton iteration of [`super::fast`] in the plane of the centre, c and P — same
//!   function, same bracket — with the seed `tan(w θ_P/2)` replaced by the rational
//!   interpolation `w t_P / (1 + (1 − w)(√(1 + t_P²) − 1))`, `t_P = tan(θ_P/2)` (exact at
//!   w = 0, ½, 1, no trigonometry), and a stopping rule that also ends on a step small enough
//!   for quadratic convergence to finish the job; then the same validation (law residual
//!   ≤ 5·10⁻¹³ rad, on the surface, both points on the reflective side, extent) and the same
//!   first-order error estimate ([`super::condition`]) evaluated lane-wise.
//! * Every lane the vector kernel does not settle (the configuration is not the simple one, the
//!   iteration did not converge within the scalar path's 60 steps, a grazing face test), and every
//!   other solver, mirror or precision, is solved by the scalar path: a batch returns what
//!   [`super::solve_reflection_points`] returns for each configuration, up to the last digits of
//!   a converged point (tests/batch.rs checks it).

use super::condition::Sensitivity;
use super::{
    solve_reflection_points, NotVisibleReason, Precision, Reflection, ReflectionPoint, Solver,
    Target,
};
use crate::quadric::{QuadricKind, Surface};
use arrayvec::ArrayVec;
use glam::DVec3;
use wide::{f64x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};

/// Configurations solved side by side (4 f64: one AVX register).
pub const LANES: usize = 4;

/// Configurations per block of the sphere kernel.
const BLOCK: usize = 64;

/// Independent vectors the Newton phase keeps in flight.
const GROUPS: usize = 4;

/// Newton steps every lane takes before the stragglers are gathered (the sphere workload of
/// `bench solvers` converges within 5 steps for 80 % of its visible configurations).
const FIXED_STEPS: u32 = 5;

/// The scalar fast path's own iteration limit.
const MAX_ITERATIONS: u32 = 60;

/// Solves every `(eye, target)` configuration (mirror frame of `surface`) and appends the answers
/// to `out`, in order: the same answers as [`solve_reflection_points`] one by one.
pub fn solve_batch(
    solver: Solver,
    precision: Precision,
    surface: &Surface<f64>,
    configs: &[(DVec3, Target)],
    out: &mut Vec<Reflection>,
) {
    let start = out.len();
    out.resize(
        start + configs.len(),
        Reflection::NotVisible(NotVisibleReason::NoConvergence),
    );
    solve_batch_into(solver, precision, surface, configs, &mut out[start..]);
}

/// [`solve_batch`] into existing answers (`out.len() == configs.len()`), overwriting them in
/// place: what a render loop that re-projects the same vertices every frame uses (an answer is
/// written without moving the whole [`Reflection`]).
pub fn solve_batch_into(
    solver: Solver,
    precision: Precision,
    surface: &Surface<f64>,
    configs: &[(DVec3, Target)],
    out: &mut [Reflection],
) {
    assert_eq!(configs.len(), out.len(), "one answer per configuration");
    let vector = solver == Solver::Fast
        && precision == Precision::F64
        && surface.kind == QuadricKind::Sphere
        && surface.sigma > 0.0;
    if vector {
        for (block, answers) in configs.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            sphere_block(surface, block, answers);
        }
    } else {
        for (&(eye, target), answer) in configs.iter().zip(out) {
            *answer = solve_reflection_points(solver, precision, surface, eye, target);
        }
    }
}

/// Sets `answer` to the single point `p` in place.
#[inline(always)]
fn set_single_point(answer: &mut Reflection, p: ReflectionPoint) {
    if !matches!(answer, Reflection::Visible(_)) {
        *answer = Reflection::Visible(ArrayVec::new());
    }
    if let Reflection::Visible(v) = answer {
        v.clear();
        v.push(p);
    }
}

/// What the lane kernel made of one configuration.
#[derive(Clone, Copy, Debug)]
enum Lane {
    Point(ReflectionPoint),
    NotVisible(NotVisibleReason),
    /// Not settled here: the scalar path decides.
    Scalar,
}

/// [`LANES`] f64 values, one per configuration.
type F = f64x4;

/// One flag per lane (all bits set = true), as `wide`'s comparisons return it.
type Mask = f64x4;

#[inline(always)]
fn splat(x: f64) -> F {
    F::splat(x)
}

#[inline(always)]
fn lane(x: F, i: usize) -> f64 {
    x.as_array_ref()[i]
}

#[inline(always)]
fn flag(m: Mask, i: usize) -> bool {
    m.move_mask() & (1 << i) != 0
}

#[inline(always)]
fn mask_from(bits: [bool; LANES]) -> Mask {
    F::new(bits.map(|b| if b { f64::from_bits(u64::MAX) } else { 0.0 }))
}

/// `m ? a : b` per lane.
#[inline(always)]
fn select(m: Mask, a: F, b: F) -> F {
    m.blend(a, b)
}

/// A 3-vector per lane.
#[derive(Clone, Copy, Debug)]
struct V {
    x: F,
    y: F,
    z: F,
}

impl V {
    #[inline(always)]
    fn gather(v: [DVec3; LANES]) -> V {
        V {
            x: F::new(v.map(|p| p.x)),
            y: F::new(v.map(|p| p.y)),
            z: F::new(v.map(|p| p.z)),
        }
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> DVec3 {
        DVec3::new(lane(self.x, i), lane(self.y, i), lane(self.z, i))
    }
    #[inline(always)]
    fn add(self, o: V) -> V {
        V {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn sub(self, o: V) -> V {
        V {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    fn scale(self, k: F) -> V {
        V {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
    #[inline(always)]
    fn dot(self, o: V) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn cross(self, o: V) -> V {
        V {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    #[inline(always)]
    fn length(self) -> F {
        self.dot(self).sqrt()
    }
    /// The unit vector and the length (one square root, one division).
    #[inline(always)]
    fn normalize_len(self) -> (V, F) {
        let l = self.length();
        (self.scale(splat(1.0) / l), l)
    }
    #[inline(always)]
    fn select(m: Mask, a: V, b: V) -> V {
        V {
            x: select(m, a.x, b.x),
            y: select(m, a.y, b.y),
            z: select(m, a.z, b.z),
        }
    }
}

/// The residual's linearisation at R per lane (as [`super::problem::Linearization`]) on the
/// sphere (A = 1, so `dn = v`), with the reciprocals of the distances and of |n| taken once.
struct Lin {
    nh: V,
    inv_nl: F,
    uc: V,
    inv_lc: F,
    up: V,
    /// `1/|P − R|`, 0 for a direction (its û_P does not move with R).
    inv_lp: F,
    mu: F,
}

impl Lin {
    /// `Dε · v` ([`super::problem::Linearization::d_eps`]) for a tangent `v` (n̂·v = 0, so
    /// `dn̂ = v/|n|`).
    #[inline(always)]
    fn d_eps_tangent(&self, v: V) -> V {
        let uc_v = self.uc.dot(v);
        let duc = v.sub(self.uc.scale(uc_v)).scale(-self.inv_lc);
        let dup = v.sub(self.up.scale(self.up.dot(v))).scale(-self.inv_lp);
        let dmu = uc_v * self.inv_nl + self.nh.dot(duc);
        let dr = self
            .nh
            .scale(dmu * 2.0)
            .add(v.scale(self.mu * self.inv_nl * 2.0))
            .sub(duc);
        dup.sub(dr)
    }

    /// `Dε · n̂` (`dn̂ = 0`: moving along the normal does not turn it).
    #[inline(always)]
    fn d_eps_normal(&self) -> V {
        let v = self.nh;
        let duc = v.sub(self.uc.scale(self.mu)).scale(-self.inv_lc);
        let dup = v.sub(self.up.scale(self.up.dot(v))).scale(-self.inv_lp);
        let dr = self.nh.scale(self.nh.dot(duc) * 2.0).sub(duc);
        dup.sub(dr)
    }
}

/// Per-lane geometry of the sphere problem in the plane of O, c and P (units of r).
#[derive(Clone, Copy)]
struct Plane {
    eye: V,
    /// The target as given (point, or direction before normalisation).
    raw: V,
    dir: V,
    finite: Mask,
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

/// The set-up of [`super::fast`]'s sphere path for [`LANES`] configurations.
#[inline(always)]
fn plane(s: &Surface<f64>, eyes: [DVec3; LANES], targets: [Target; LANES]) -> Plane {
    let eps = f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let inv_r = 1.0 / (s.c + s.b * s.b * 0.25).sqrt();
    let finite = mask_from(targets.map(|t| matches!(t, Target::Point(_))));
    let raw = V::gather(targets.map(|t| match t {
        Target::Point(p) | Target::Direction(p) => p,
    }));
    let inputs_finite = mask_from(std::array::from_fn(|i| {
        eyes[i].is_finite() && raw.lane(i).is_finite()
    }));
    let eye = V::gather(eyes);
    let o = centre(s);
    let (e1, cl) = eye.sub(o).normalize_len();
    let c1 = cl * inv_r;
    // P in the plane in units of r, or the unit direction of a point at infinity.
    let dir = raw.normalize_len().0;
    let v = V::select(finite, raw.sub(o).scale(splat(inv_r)), dir);
    let vl = v.length();
    let p1 = v.dot(e1);
    let (e2, p2) = v.sub(e1.scale(p1)).normalize_len();
    // The simple configuration: c outside, c, O and P not collinear, P outside the ball.
    let simple = c1.cmp_gt(one)
        & p2.cmp_gt(vl * 1e-9)
        & (!finite | vl.cmp_gt(splat(1.0 + 8.0 * eps)))
        & inputs_finite;
    // tan(θ_P/2) without cancellation; 4 tan(θ_P/4) ≥ θ_P ≥ π tan(θ_P/4) sets the tolerance.
    let t_p = select(p1.cmp_ge(zero), p2 / (vl + p1), (vl - p1) / p2);
    let sec_p = (t_p * t_p + 1.0).sqrt();
    let gc = (c1 - 1.0) / c1;
    let gp = select(finite, (vl - 1.0) / vl, one);
    let w = gc / (gc + gp);
    Plane {
        eye,
        raw,
        dir,
        finite,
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
    /// One bracketed Newton step of [`super::fast`]'s sphere path on every active lane; a lane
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
        // Done when the step is below tolerance, or so small that quadratic convergence puts the
        // next error far below it (|e₊| ≈ K·step², step ≤ 10⁻⁴·√tol): that saves the step that
        // would only confirm convergence. Validation checks the residual either way.
        let step = (next - t).abs() * inv_sec2 * 2.0;
        let done = step.cmp_le(self.tol) | (step * step).cmp_le(self.tol * 1e-8);
        self.lo = select(moving, lo, self.lo);
        self.hi = select(moving, hi, self.hi);
        self.t = select(moving, next, t);
        self.iterations += self.active & one;
        self.active = moving & !done;
    }
}

/// The sphere's convex face seen from outside, up to [`BLOCK`] configurations (module docs).
/// Writes one answer per configuration into `out`.
fn sphere_block(s: &Surface<f64>, configs: &[(DVec3, Target)], out: &mut [Reflection]) {
    let n = configs.len();
    debug_assert!(n <= BLOCK);
    // Set-up, LANES at a time (the last chunk padded with its first configuration).
    let planes: ArrayVec<Plane, { BLOCK / LANES }> = (0..n.div_ceil(LANES))
        .map(|k| {
            let at = |i: usize| configs[(k * LANES + i).min(n - 1)];
            plane(
                s,
                std::array::from_fn(|i| at(i).0),
                std::array::from_fn(|i| at(i).1),
            )
        })
        .collect();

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
            finite: select(p.finite, splat(1.0), splat(0.0)),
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
        let lanes = finish(s, p, t);
        for (i, answer) in lanes.into_iter().enumerate() {
            let idx = k * LANES + i;
            if idx >= n {
                break;
            }
            match answer {
                Lane::Point(mut pt) if converged[idx] => {
                    pt.iterations = iterations[idx];
                    set_single_point(&mut out[idx], pt);
                }
                Lane::NotVisible(reason) if converged[idx] => {
                    out[idx] = Reflection::NotVisible(reason)
                }
                _ => {
                    let (eye, target) = configs[idx];
                    out[idx] =
                        solve_reflection_points(Solver::Fast, Precision::F64, s, eye, target);
                }
            }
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
    let toward_p = p.p1 * cs + p.p2 * sn - select(p.finite, one, zero);
    let behind = (p.c1 * cs - 1.0).cmp_lt(margin) | toward_p.cmp_lt(margin);
    let r = centre(s).add(p.e1.scale(cs * radius).add(p.e2.scale(sn * radius)));

    // Validation (as `Problem::validate_with_residual`), with the residual as the chord
    // |û_P − r̂| (equal to the angle to rounding below 5e-13).
    let (nh, nl) = V {
        x: r.x,
        y: r.y,
        z: r.z * s.a + 0.5 * s.b,
    }
    .normalize_len();
    let to_eye = p.eye.sub(r);
    let lc = to_eye.length();
    let inv_lc = one / lc;
    let uc = to_eye.scale(inv_lc);
    let to_p = p.raw.sub(r);
    let inv_lp = select(p.finite, one / to_p.length(), zero);
    let up = V::select(p.finite, to_p.scale(inv_lp), p.dir);
    let mu = nh.dot(uc);
    let residual = up.sub(nh.scale(mu * 2.0).sub(uc)).length();
    let value = r.x * r.x + r.y * r.y + (r.z * s.a + s.b) * r.z - s.c;
    let r_max = r.x.abs().max(r.y.abs()).max(r.z.abs());
    let surface_tol = (nl * (r_max + s.scale) + s.c.abs()) * (1e3 * eps);
    let lin = Lin {
        nh,
        inv_nl: one / nl,
        uc,
        inv_lc,
        up,
        inv_lp,
        mu,
    };
    // The tangent basis (t̂, e₃): t̂ in the plane of O, c and P, e₃ across it.
    let tangent = p.e2.scale(cs).sub(p.e1.scale(sn));
    let sens = sensitivity(s, &lin, p, r, tangent, p.e1.cross(p.e2));
    let valid = residual.cmp_le(splat(5e-13))
        & value.abs().cmp_le(surface_tol)
        & (mu * s.sigma).cmp_gt(zero)
        & (nh.dot(up) * s.sigma).cmp_gt(zero)
        & sens.error.is_finite();
    let slack = 16.0 * eps * s.scale;
    let in_z = r.z.cmp_ge(splat(s.z_min - slack)) & r.z.cmp_le(splat(s.z_max + slack));
    let in_aperture = if s.aperture_squared.is_infinite() {
        splat(f64::from_bits(u64::MAX))
    } else {
        (r.x * r.x + r.y * r.y).cmp_le(splat(s.aperture_squared * (1.0 + 32.0 * eps)))
    };
    let inside = in_z & in_aperture;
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

/// [`Sensitivity`] per lane.
struct LaneSensitivity {
    to_eye: F,
    to_target: F,
    error: F,
    rounding_unit: f64,
}

/// The first-order error estimate of [`super::condition`] (f64 solve), lane-wise: the same
/// formula as `Problem::<f64>::sensitivity`, in the orthonormal tangent basis `(t1, t2)` (σ_min
/// of J_t does not depend on which one).
#[inline(always)]
fn sensitivity(s: &Surface<f64>, lin: &Lin, p: &Plane, r: V, t1: V, t2: V) -> LaneSensitivity {
    let u = 0.5 * f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let j1 = lin.d_eps_tangent(t1);
    let j2 = lin.d_eps_tangent(t2);
    let (a11, a12, a22) = (j1.dot(j1), j1.dot(j2), j2.dot(j2));
    let mean = (a11 + a22) * 0.5;
    let half_diff = (a11 - a22) * 0.5;
    let lam_max = mean + (half_diff * half_diff + a12 * a12).sqrt();
    let lam_min = select(
        lam_max.cmp_gt(zero),
        (a11 * a22 - a12 * a12).max(zero) / lam_max,
        zero,
    );
    let pinv = one
        / lam_min
            .sqrt()
            .max(lam_max.sqrt() * u)
            .max(splat(f64::MIN_POSITIVE));
    let lr = r.length();
    let to_target = select(p.finite, pinv * lin.inv_lp, pinv);
    let target_term = select(p.finite, (p.raw.length() + lr) * lin.inv_lp, one);
    let z = r.z;
    let shift = (z * z * s.a.abs() + z.abs() * s.b.abs() + s.c.abs()) * lin.inv_nl * 0.5;
    let turn = {
        // d n̂ for a unit change of the normal's z component, and how far it turns r̂.
        let dnh = V {
            x: zero - lin.nh.x * lin.nh.z,
            y: zero - lin.nh.y * lin.nh.z,
            z: one - lin.nh.z * lin.nh.z,
        }
        .scale(lin.inv_nl);
        let dr = lin
            .nh
            .scale(dnh.dot(lin.uc) * 2.0)
            .add(dnh.scale(lin.mu * 2.0));
        dr.length() * (z.abs() * s.a.abs() + 0.5 * s.b.abs())
    };
    let normal_term = lin.d_eps_normal().length() * shift + turn;
    let tangential = pinv * ((p.eye.length() + lr) * lin.inv_lc + target_term + normal_term);
    LaneSensitivity {
        to_eye: pinv * lin.inv_lc,
        to_target,
        error: (tangential + shift + lr) * u,
        rounding_unit: u * s.scale.max(f64::MIN_POSITIVE),
    }
}
