//! The Quadric Intersection method (Gonçalves 2010 \[GON10\]; Gonçalves & Nogueira 2009 \[GN09\]),
//! the paper's solver [MNG13 §3.2]: R lies on the mirror Q and on a second quadric S that depends
//! only on c and P,
//!
//! ```text
//! S = Mᵀ Q∞* Q + Qᵀ Q∞* M,  Q∞* = diag(1, 1, 1, 0),  M = (dual Plücker matrix of the line c–P)ᵀ
//! S(x, y, z) = ((1 − A) z − B/2)(d_x y − d_y x) − m_x x − m_y y − m_z (A z + B/2),
//!              d = P − c, m = c × P        (S = 0 ⇔ n(R) lies in the plane of c, P, R)
//! ```
//!
//! Each horizontal section of S is a line `α x + β y + γ = 0` with `k = (1 − A) z − B/2`,
//! `α = −k d_y − m_x`, `β = k d_x − m_y`, `γ = −m_z (A z + B/2)`; it meets the circle
//! `x² + y² = ρ²(z)` in the two branch points
//!
//! ```text
//! R±(z) = (−γα/w ∓ t β, −γβ/w ± t α, z),   w = α² + β²,   t² = (ρ² w − γ²)/w²
//! ```
//!
//! so Q ∩ S is traced by z on two branches, which meet where t² = 0. Along them we look for the
//! zeros of the equal-angle residual `n̂·û_c − n̂·û_P`: a sign change on one branch, or between the
//! branches across a junction (the curve is followed through the junction with `z = z_j + Δz s²`,
//! branch = sign s). The residual also vanishes where the line c–P pierces Q; those candidates,
//! like every other, are rejected by the signed law in validation.
//!
//! Special cases: a sphere's S is the plane through its centre, c and P, so the curve is a great
//! circle searched by angle; when c, P and the axis are coplanar S contains their meridian plane,
//! and the meridian conic is searched with the signed radius as branch; when, moreover, the line
//! c–P crosses the axis, S also contains the horizontal plane at `z*` and its circle is searched
//! by azimuth.

use super::problem::{Problem, Source, Structure};
use super::Candidates;
use crate::real::{Real, V3};

/// Samples along each curve parameter range (z, angle). Two roots within one step on one branch
/// leave no sign change; the search then relies on its close-pair test (a dip of |g| between
/// three samples is minimised), and pairs it cannot separate are the documented band (docs/measurements.md,
/// "Reflection-point solvers"; the stability suite's fold family). On concave faces, 10⁵ seeded
/// configurations per kind (prolate, oblate, paraboloid, hyperboloid): these samples alone
/// missed solutions in 1.3 / 1.2 / 0.44 / 0.12 % of them, 512 samples in 0.21 / 0.24 / 0.064 /
/// 0.016 % (near the poles, at branch junctions and where the curve runs almost level); with
/// the junction arcs sampled (`JUNCTION_SAMPLES`) and the steps subdivided where a branch
/// point moves far (`MAX_SAMPLE_MOVE`), 0.008 / 0.012 / 0.003 / 0.004 %.
pub const SAMPLES: usize = 128;

/// The most a branch point may move between two heights of the curve search (fraction of the
/// mirror size); a step it moves further across is subdivided, into at most
/// [`MAX_SUBDIVISION`] parts.
const MAX_SAMPLE_MOVE: f64 = 0.01;
const MAX_SUBDIVISION: usize = 64;

/// Samples along the arc through a junction of the two branches (where the curve turns back in
/// z), from one branch at the nearest real sample to the other.
const JUNCTION_SAMPLES: usize = 16;

/// Appends candidate reflection points found along Q ∩ S; returns the refinement iterations used.
pub fn candidates<R: Real>(p: &Problem<R>, cfg: &Structure<R>, out: &mut Candidates<R>) -> u32 {
    match *cfg {
        Structure::SpherePlane { o, e1, e2 } => {
            let r = (p.s.c + p.s.b * p.s.b * R::k(0.25)).sqrt();
            let at = |th: R| {
                let (s, c) = th.sin_cos();
                o + (e1 * c + e2 * s) * r
            };
            periodic_search(|th| p.equal_angle_residual(at(th)), at, out)
        }
        Structure::Meridian {
            e,
            crossing_circle_z,
        } => {
            let curve = |z: R, t: R| e * t + V3::new(R::zero(), R::zero(), z);
            let mut it = curve_search(p, |z| p.s.radius_squared_at(z), curve, out);
            if let Some(zs) = crossing_circle_z {
                it += circle_candidates(p, zs, out);
            }
            it
        }
        Structure::General => {
            let geo = SectionLines::new(p);
            curve_search(p, |z| geo.t2(z), |z, t| geo.point(z, t), out)
        }
        Structure::Degenerate { .. } => 0,
    }
}

/// The S-section lines of the general case, as functions of z.
pub struct SectionLines<R> {
    pub d: V3<R>,
    pub m: V3<R>,
    a: R,
    b: R,
    c: R,
}

impl<R: Real> SectionLines<R> {
    pub fn new(p: &Problem<R>) -> Self {
        let (d, m) = match p.target {
            Source::Point(q) => (q - p.eye, p.eye.cross(q)),
            Source::Direction(dir) => (dir, p.eye.cross(dir)),
        };
        Self {
            d,
            m,
            a: p.s.a,
            b: p.s.b,
            c: p.s.c,
        }
    }
    /// The height k of the point N = (0, 0, k) where the normal at a surface point of height z
    /// meets the axis: k = (1 − A) z − B/2.
    #[inline(always)]
    pub fn axis_height(&self, z: R) -> R {
        (R::one() - self.a) * z - R::k(0.5) * self.b
    }
    /// (α, β, γ) at height z.
    #[inline(always)]
    pub fn line(&self, z: R) -> (R, R, R) {
        let h = R::k(0.5) * self.b;
        let k = self.axis_height(z);
        (
            -k * self.d.y - self.m.x,
            k * self.d.x - self.m.y,
            -self.m.z * (self.a * z + h),
        )
    }
    #[inline(always)]
    pub fn rho2(&self, z: R) -> R {
        self.c - (self.a * z + self.b) * z
    }
    /// t² = (ρ² w − γ²)/w².
    #[inline(always)]
    pub fn t2(&self, z: R) -> R {
        self.t2_on(z, self.line(z))
    }
    /// [`SectionLines::t2`] with the line at z already evaluated.
    #[inline(always)]
    pub fn t2_on(&self, z: R, (al, be, ga): (R, R, R)) -> R {
        let w = al * al + be * be;
        (self.rho2(z) * w - ga * ga) / (w * w)
    }
    /// The section line's point at parameter t (t = ±√t² are the branch points).
    #[inline(always)]
    pub fn point(&self, z: R, t: R) -> V3<R> {
        let (al, be, ga) = self.line(z);
        let w = al * al + be * be;
        let g = ga / w;
        V3::new(-g * al - t * be, -g * be + t * al, z)
    }
}

/// Searches a two-branch curve parameterised by z (branch points `point(z, ±√t2(z))`) over the
/// problem's search interval.
fn curve_search<R: Real>(
    p: &Problem<R>,
    t2: impl Fn(R) -> R,
    point: impl Fn(R, R) -> V3<R>,
    out: &mut Candidates<R>,
) -> u32 {
    let (lo, hi) = p.search_interval();
    if !(hi > lo) {
        return 0;
    }
    let g = |z: R, sign: R| -> R {
        let tt = t2(z).max(R::zero());
        p.equal_angle_residual(point(z, sign * tt.sqrt()))
    };
    let mut iters = 0;
    let n = SAMPLES;
    let step = (hi - lo) / R::k(n as f64);
    let mut prev: Option<(R, bool, R, R)> = None; // z, real, g+, g−
                                                  // The real sample before `prev` (z, g+, g−), for the close-pair test.
    let mut before: Option<(R, R, R)> = None;
    // The heights: n uniform steps, each subdivided where a branch point moves by more than
    // `MAX_SAMPLE_MOVE` of the mirror size across it. Where the curve runs almost level (the two
    // branches pass close to each other, t² has a shallow positive minimum) the branch points
    // sweep round the mirror within one step, and so would the roots on it.
    let branch_points = |z: R| {
        let tt = t2(z);
        (tt >= R::zero() && tt.is_finite()).then(|| {
            let t = tt.sqrt();
            (point(z, t), point(z, -t))
        })
    };
    let uniform = |i: usize| {
        if i == n {
            hi
        } else {
            lo + step * R::k(i as f64)
        }
    };
    let max_move = R::k(MAX_SAMPLE_MOVE) * p.s.scale;
    let mut heights: Vec<R> = Vec::with_capacity(n + 64);
    let mut prev_points = branch_points(lo);
    for i in 0..n {
        let (z0, z1) = (uniform(i), uniform(i + 1));
        heights.push(z0);
        let next_points = branch_points(z1);
        if let (Some((a0, b0)), Some((a1, b1))) = (prev_points, next_points) {
            let moved = (a1 - a0).length().max((b1 - b0).length());
            if moved > max_move {
                let m = (moved / max_move).ceil().min(R::k(MAX_SUBDIVISION as f64));
                let m = m.to_usize().unwrap_or(1).max(1);
                for k in 1..m {
                    heights.push(z0 + (z1 - z0) * R::k(k as f64 / m as f64));
                }
            }
        }
        prev_points = next_points;
    }
    heights.push(hi);
    for &z in &heights {
        let tt = t2(z);
        let real = tt >= R::zero() && tt.is_finite();
        let (gp, gm) = if real {
            (g(z, R::one()), g(z, -R::one()))
        } else {
            (R::zero(), R::zero())
        };
        if let Some((z0, real0, gp0, gm0)) = prev {
            if real0 && real {
                for (sign, f0, f1) in [(R::one(), gp0, gp), (-R::one(), gm0, gm)] {
                    if sign_change(f0, f1) {
                        let (zr, k) = bracket_root(|z| g(z, sign), z0, z, f0, f1);
                        iters += k;
                        push(out, point(zr, sign * t2(zr).max(R::zero()).sqrt()));
                    }
                }
                // Two roots closer than a step leave no sign change, only a dip of |g| toward
                // zero at the middle of three samples: minimise there, and where the minimum
                // crosses zero, bracket both roots.
                if let Some((zb, gpb, gmb)) = before {
                    for (sign, fb, f0, f1) in [(R::one(), gpb, gp0, gp), (-R::one(), gmb, gm0, gm)]
                    {
                        let dip = !sign_change(fb, f0)
                            && !sign_change(f0, f1)
                            && f0.abs() < fb.abs()
                            && f0.abs() < f1.abs();
                        if !dip {
                            continue;
                        }
                        let s = if f0 > R::zero() { R::one() } else { -R::one() };
                        let (zm, fm, k) = golden_min(|z| s * g(z, sign), zb, z);
                        iters += k;
                        if fm < R::zero() {
                            for (a, b, fa, fb) in [(zb, zm, s * fb, fm), (zm, z, fm, s * f1)] {
                                let (zr, k) = bracket_root(|z| s * g(z, sign), a, b, fa, fb);
                                iters += k;
                                push(out, point(zr, sign * t2(zr).max(R::zero()).sqrt()));
                            }
                        }
                    }
                }
            } else if real0 != real {
                // A junction between z0 and z: follow the curve through it.
                let (zr_real, (gpr, gmr)) = if real {
                    (z, (gp, gm))
                } else {
                    (z0, (gp0, gm0))
                };
                let zj = junction(&t2, z0, z, real0);
                let dz = zr_real - zj;
                let along = |s: R| {
                    let zz = zj + dz * s * s;
                    let t = t2(zz).max(R::zero()).sqrt();
                    point(zz, if s < R::zero() { -t } else { t })
                };
                // Sampled along the arc (two roots on it, one each side of the turn, leave the
                // ends with equal signs).
                let g_along = |s: R| p.equal_angle_residual(along(s));
                let mut s0 = -R::one();
                let mut f0 = gmr;
                for i in 1..=JUNCTION_SAMPLES {
                    let s1 = R::k(-1.0 + 2.0 * i as f64 / JUNCTION_SAMPLES as f64);
                    let f1 = if i == JUNCTION_SAMPLES {
                        gpr
                    } else {
                        g_along(s1)
                    };
                    if sign_change(f0, f1) {
                        let (s, k) = bracket_root(g_along, s0, s1, f0, f1);
                        iters += k;
                        push(out, along(s));
                    }
                    (s0, f0) = (s1, f1);
                }
                iters += JUNCTION_SAMPLES as u32;
            }
        }
        before = match prev {
            Some((z0, true, gp0, gm0)) if real => Some((z0, gp0, gm0)),
            _ => None,
        };
        prev = Some((z, real, gp, gm));
    }
    iters
}

/// The minimum of `f` on [a, b] by golden-section search (f unimodal there in practice: a dip
/// between two samples); returns its position, value and the evaluations spent.
fn golden_min<R: Real>(f: impl Fn(R) -> R, mut a: R, mut b: R) -> (R, R, u32) {
    let r = R::k(0.618_033_988_749_894_9);
    let mut x1 = b - r * (b - a);
    let mut x2 = a + r * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    let mut k = 2;
    // 1e-7 of the bracket: enough to see a crossing of pairs closer than the step.
    while k < 40 {
        if f1 < R::zero() || f2 < R::zero() {
            break;
        }
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - r * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + r * (b - a);
            f2 = f(x2);
        }
        k += 1;
    }
    if f1 < f2 {
        (x1, f1, k)
    } else {
        (x2, f2, k)
    }
}

/// The height where t² changes sign between z0 and z1 (bisection).
fn junction<R: Real>(t2: &impl Fn(R) -> R, z0: R, z1: R, real_at_z0: bool) -> R {
    let (mut a, mut b) = (z0, z1); // t2(a) real-side status == real_at_z0
    for _ in 0..60 {
        let m = R::k(0.5) * (a + b);
        if m == a || m == b {
            break;
        }
        if (t2(m) >= R::zero()) == real_at_z0 {
            a = m;
        } else {
            b = m;
        }
    }
    if real_at_z0 {
        a
    } else {
        b
    }
}

/// Zeros of a 2π-periodic residual sampled at [`SAMPLES`] angles.
fn periodic_search<R: Real>(
    g: impl Fn(R) -> R,
    at: impl Fn(R) -> V3<R>,
    out: &mut Candidates<R>,
) -> u32 {
    let n = 2 * SAMPLES;
    let step = R::k(std::f64::consts::TAU / n as f64);
    let mut iters = 0;
    let mut th0 = R::zero();
    let mut g0 = g(th0);
    for i in 1..=n {
        let th1 = step * R::k(i as f64);
        let g1 = g(th1);
        if sign_change(g0, g1) {
            let (th, k) = bracket_root(&g, th0, th1, g0, g1);
            iters += k;
            push(out, at(th));
        }
        th0 = th1;
        g0 = g1;
    }
    iters
}

/// Candidates on the horizontal circle at height `zs` that belongs to S when c, P and the axis
/// are coplanar and the line c–P crosses the axis.
pub fn circle_candidates<R: Real>(p: &Problem<R>, zs: R, out: &mut Candidates<R>) -> u32 {
    let rho2 = p.s.radius_squared_at(zs);
    if !(rho2 > R::zero()) || zs < p.s.z_min - p.s.scale || zs > p.s.z_max + p.s.scale {
        return 0;
    }
    let rho = rho2.sqrt();
    let at = |phi: R| {
        let (s, c) = phi.sin_cos();
        V3::new(rho * c, rho * s, zs)
    };
    periodic_search(|phi| p.equal_angle_residual(at(phi)), at, out)
}

#[inline(always)]
fn sign_change<R: Real>(a: R, b: R) -> bool {
    (a < R::zero()) != (b < R::zero()) && a.is_finite() && b.is_finite()
}

#[inline(always)]
fn push<R: Real>(out: &mut Candidates<R>, x: V3<R>) {
    if !out.is_full() && x.is_finite() {
        out.push(x);
    }
}

/// A root of `f` in [a, b] given a sign change (Illinois false position: superlinear, always
/// bracketed). Returns the root and the number of evaluations. Polishing in the original geometry
/// follows, so a relative tolerance of ~1e-9 of the bracket suffices here.
pub fn bracket_root<R: Real>(
    f: impl Fn(R) -> R,
    mut a: R,
    mut b: R,
    mut fa: R,
    mut fb: R,
) -> (R, u32) {
    let tol = (b - a).abs() * R::k(if R::AT_LEAST_F64 { 1e-10 } else { 1e-5 });
    let mut side = 0i8;
    let mut it = 0;
    let mut x = a;
    while it < 60 {
        it += 1;
        x = (a * fb - b * fa) / (fb - fa);
        if !(x > a.min(b) && x < a.max(b)) {
            x = R::k(0.5) * (a + b);
        }
        let fx = f(x);
        if fx == R::zero() || (b - a).abs() <= tol {
            break;
        }
        if (fx < R::zero()) == (fb < R::zero()) {
            b = x;
            fb = fx;
            if side == -1 {
                fa = fa * R::k(0.5);
            }
            side = -1;
        } else {
            a = x;
            fa = fx;
            if side == 1 {
                fb = fb * R::k(0.5);
            }
            side = 1;
        }
    }
    (x, it)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every planted reflection point is among the candidates (polished, within 10⁻⁹ of the
    /// mirror's size), on every test mirror and face, in general position and where R is a
    /// junction of the S-curve's branches.
    #[test]
    fn the_candidates_hold_every_planted_reflection_point() {
        crate::reflect::planted::assert_candidates_hold(|p, out| {
            candidates(p, &p.classify(), out);
        });
    }
}
