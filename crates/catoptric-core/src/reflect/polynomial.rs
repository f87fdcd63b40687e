//! Closed polynomials in one unknown per case (Agrawal, Taguchi & Ramalingam 2011 \[AGR11\];
//! Agrawal et al. 2010 \[AGR10\]), with the degree of each case (docs/math.md §3):
//!
//! | case | unknown | degree |
//! |---|---|---|
//! | sphere (plane of centre, c, P: Alhazen's problem) | t = tan(θ/2) | 4 |
//! | c, P and the axis coplanar (c or P on the axis, c–P ∥ axis, common meridian) | z | 6 (5 if A = 0) |
//! | general, off-axis | z | 8 (7 if A = 0) |
//!
//! Roots are reflections ∪ anti-reflections (P mirrored in the tangent plane); each real root is
//! turned into its branch point, polished in the original geometry (Gauss–Newton on the
//! reflected-ray residual) and validated with the signed law, as for every solver.
//!
//! **Sphere.** In the plane of the centre O, c and P, with lengths in units of r, e₁ along c − O,
//! c = (c₁, 0), P = (p₁, p₂), R = (cos θ, sin θ): reflecting a = c − R about n = R must give a
//! vector parallel to b = P − R, `(2 (R·a) R − a) × b = 0`, a trigonometric polynomial of degree
//! 2. With t = tan(θ/2) and w = 1 (w = 0 and (p₁, p₂) a direction for a point at infinity):
//!
//! ```text
//! p₂(c₁+1) t⁴ + (4c₁p₁ + 2p₁ + 2c₁w) t³ − 6c₁p₂ t² + (−4c₁p₁ + 2p₁ + 2c₁w) t + p₂(c₁−1) = 0
//! ```
//!
//! **Planar (meridian) case.** In the meridian plane, R = (ρ, z) on ρ² + A z² + B z − C = 0,
//! n = (ρ, A z + B/2): `g = (2 (n·a) n − |n|² a) × b` has degree 4 in (ρ, z); reducing ρ² gives
//! g = g₀(z) + ρ g₁(z) and the branch-free polynomial `p(z) = g₀² − ρ²(z) g₁²`, whose terms above
//! degree 6 (5 if A = 0) cancel exactly; for each root, `ρ = −g₀/g₁`.
//!
//! **General case.** With the S-section lines of [`super::quadric_intersection`] (branch points
//! `R(t)` on the line at height z, t = ±√t²) and the axis point N = (0, 0, k) where the normal at
//! R meets the axis, u = R − N, a = c − R, b = P − R: reflecting a about u is parallel to b iff
//! `E = 2 (u·a)(u × b) − |u|² (a × b) = 0`. Its z-component times w is a cubic in t,
//! `e₀ + e₁ t` after reducing t²; the product over the two branches
//!
//! ```text
//! p₈(z) = e₀² − e₁² t²(z)
//! ```
//!
//! is a polynomial of degree exactly 8 (7 for A = 0) with no spurious factor (checked by exact
//! elimination on random rational inputs; the x and y components carry spurious α², β²). We
//! evaluate it at 9 (8) Chebyshev nodes of the search interval, mapped to [−1, 1], interpolate its
//! monomial coefficients there (the conditioning of that basis is ≈ 10³), and isolate its real
//! roots in [−1, 1]. (E_z vanishes identically when S contains a meridian plane: those
//! configurations take the planar model.)

use super::problem::{Problem, Source, Structure};
use super::quadric_intersection::{circle_candidates, SectionLines};
use super::roots::{chebyshev_nodes, chebyshev_vandermonde_inverse, eval, real_roots_in};
use super::Candidates;
use crate::quadric::Surface;
use crate::real::{Real, V3};
use arrayvec::ArrayVec;
use std::sync::OnceLock;

/// Appends candidates from the polynomial of the configuration's case; returns the work count
/// (polynomial evaluations).
pub fn candidates<R: Real>(p: &Problem<R>, cfg: &Structure<R>, out: &mut Candidates<R>) -> u32 {
    match *cfg {
        Structure::SpherePlane { o, e1, e2 } => sphere(p, o, e1, e2, out),
        Structure::Meridian {
            e,
            crossing_circle_z,
        } => {
            let (lo, hi) = p.search_interval();
            let mut n = search_pieces(p, lo, hi, |a, b| meridian(p, e, a, b, out));
            if let Some(zs) = crossing_circle_z {
                n += circle_candidates(p, zs, out);
            }
            n
        }
        Structure::General => {
            let (lo, hi) = p.search_interval();
            search_pieces(p, lo, hi, |a, b| general(p, a, b, out))
        }
        Structure::Degenerate { .. } => 0,
    }
}

/// The sphere's quartic in t = tan(θ/2).
fn sphere<R: Real>(p: &Problem<R>, o: V3<R>, e1: V3<R>, e2: V3<R>, out: &mut Candidates<R>) -> u32 {
    let r = (p.s.c + p.s.b * p.s.b * R::k(0.25)).sqrt();
    let c1 = (p.eye - o).length() / r;
    let (p1, p2, w) = match p.target {
        Source::Point(q) => ((q - o).dot(e1) / r, (q - o).dot(e2) / r, R::one()),
        Source::Direction(d) => (d.dot(e1), d.dot(e2), R::zero()),
    };
    let (two, four, six) = (R::k(2.0), R::k(4.0), R::k(6.0));
    let q = [
        p2 * (c1 - R::one()),
        -four * c1 * p1 + two * p1 + two * c1 * w,
        -six * c1 * p2,
        four * c1 * p1 + two * p1 + two * c1 * w,
        p2 * (c1 + R::one()),
    ];
    let at = |t: R| {
        let d = R::one() + t * t;
        o + (e1 * ((R::one() - t * t) / d) + e2 * (two * t / d)) * r
    };
    for t in real_roots_in(&q, -R::one(), R::one()) {
        push(out, at(t));
    }
    // |t| > 1: roots u = 1/t of the reversed quartic.
    let rev = [q[4], q[3], q[2], q[1], q[0]];
    for u in real_roots_in(&rev, -R::one(), R::one()) {
        if u != R::zero() && u.abs() < R::one() {
            push(out, at(R::one() / u));
        }
    }
    2
}

/// A polynomial in (ρ, z) of total degree ≤ 4: `c[i][j]` multiplies ρⁱ zʲ.
#[derive(Clone, Copy)]
struct Bi<R>([[R; 5]; 5]);

impl<R: Real> Bi<R> {
    fn lin(c0: R, cr: R, cz: R) -> Self {
        let mut m = [[R::zero(); 5]; 5];
        m[0][0] = c0;
        m[1][0] = cr;
        m[0][1] = cz;
        Bi(m)
    }
    fn mul(&self, o: &Self) -> Self {
        let mut m = [[R::zero(); 5]; 5];
        for i in 0..5 {
            for j in 0..5 - i {
                let a = self.0[i][j];
                if a == R::zero() {
                    continue;
                }
                for k in 0..5 - i - j {
                    for l in 0..5 - i - j - k {
                        m[i + k][j + l] += a * o.0[k][l];
                    }
                }
            }
        }
        Bi(m)
    }
    fn add(&self, o: &Self, s: R) -> Self {
        let mut m = self.0;
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += s * o.0[i][j];
            }
        }
        Bi(m)
    }
    fn scale(&self, s: R) -> Self {
        Bi::lin(R::zero(), R::zero(), R::zero()).add(self, s)
    }
}

/// Polynomial product of coefficient slices (ascending powers).
fn pmul<R: Real>(a: &[R], b: &[R]) -> Vec<R> {
    let mut out = vec![R::zero(); a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// The surface and problem in coordinates where the search interval [lo, hi] becomes [−1, 1]:
/// `X = m e_z + h X'` (a translation along the axis and a uniform scaling, so the quadric keeps
/// its form: A' = A, B' = (2Am + B)/h, C' = ρ²(m)/h²).
fn normalized<R: Real>(p: &Problem<R>, lo: R, hi: R) -> (Problem<R>, R, R) {
    let m = R::k(0.5) * (lo + hi);
    let h = R::k(0.5) * (hi - lo);
    let s = &p.s;
    let ns = Surface {
        a: s.a,
        b: (R::k(2.0) * s.a * m + s.b) / h,
        c: s.radius_squared_at(m) / (h * h),
        z_min: (s.z_min - m) / h,
        z_max: (s.z_max - m) / h,
        aperture_squared: s.aperture_squared / (h * h),
        scale: s.scale / h,
        ..*s
    };
    let shift = |x: V3<R>| (x - V3::new(R::zero(), R::zero(), m)) / h;
    let target = match p.target {
        Source::Point(q) => Source::Point(shift(q)),
        d => d,
    };
    (Problem::new(ns, shift(p.eye), target), m, h)
}

/// Degree-6 (A ≠ 0) or degree-5 (A = 0) polynomial of the meridian plane spanned by `e` and the
/// axis, searched on [lo, hi].
pub fn meridian<R: Real>(p: &Problem<R>, e: V3<R>, lo: R, hi: R, out: &mut Candidates<R>) -> u32 {
    if !(hi > lo) {
        return 0;
    }
    let (np, m, h) = normalized(p, lo, hi);
    let s = &np.s;
    let (zero, one, two) = (R::zero(), R::one(), R::k(2.0));
    let (cr, cz) = (np.eye.dot(e), np.eye.z);
    let (pr, pz, w) = match np.target {
        Source::Point(q) => (q.dot(e), q.z, one),
        Source::Direction(d) => (d.dot(e), d.z, zero),
    };
    let n_r = Bi::lin(zero, one, zero);
    let n_z = Bi::lin(s.half() * s.b, zero, s.a);
    let a_r = Bi::lin(cr, -one, zero);
    let a_z = Bi::lin(cz, zero, -one);
    let b_r = Bi::lin(pr, -w, zero);
    let b_z = Bi::lin(pz, zero, -w);
    let na = n_r.mul(&a_r).add(&n_z.mul(&a_z), one);
    let nn = n_r.mul(&n_r).add(&n_z.mul(&n_z), one);
    let w_r = na.mul(&n_r).scale(two).add(&nn.mul(&a_r), -one);
    let w_z = na.mul(&n_z).scale(two).add(&nn.mul(&a_z), -one);
    let g = w_r.mul(&b_z).add(&w_z.mul(&b_r), -one);
    // Reduce ρ² → ρ²(z) = C − B z − A z².
    let rho2 = [s.c, -s.b, -s.a];
    let mut g0 = vec![zero; 9];
    let mut g1 = vec![zero; 9];
    for i in 0..5 {
        let mut pow = vec![one];
        for _ in 0..i / 2 {
            pow = pmul(&pow, &rho2);
        }
        for j in 0..5 - i {
            let c = g.0[i][j];
            if c == zero {
                continue;
            }
            let target = if i % 2 == 0 { &mut g0 } else { &mut g1 };
            for (k, &pk) in pow.iter().enumerate() {
                target[j + k] += c * pk;
            }
        }
    }
    let mut poly = pmul(&g0, &g0);
    let r2g1 = pmul(&rho2, &pmul(&g1, &g1));
    poly.resize(poly.len().max(r2g1.len()), zero);
    for (i, v) in r2g1.iter().enumerate() {
        poly[i] -= *v;
    }
    // Exact elimination proves the terms above degree 6 (5 for a paraboloid) cancel.
    poly.truncate(if s.a == zero { 6 } else { 7 });
    let roots = real_roots_in(&poly, -one, one);
    let back = |rho: R, z: R| e * (rho * h) + V3::new(zero, zero, m + h * z);
    let eps_r2 = R::k(1e3) * R::epsilon() * (one + s.c.abs());
    for z in roots {
        let r2 = s.radius_squared_at(z);
        if r2 < -eps_r2 {
            continue;
        }
        let (v0, v1) = (eval(&g0, z), eval(&g1, z));
        let rr = r2.max(zero).sqrt();
        if v1.abs() * rr > R::k(1e-6) * v0.abs().max(R::min_positive_value()) && v1 != zero {
            let rho = -v0 / v1;
            // ρ from g₀ + ρ g₁ = 0 is exact; keep it on the conic's magnitude.
            push(out, back(rr.copysign(rho), z));
        } else {
            push(out, back(rr, z));
            push(out, back(-rr, z));
        }
    }
    7
}

/// The pieces of the search interval `[lo, hi]` each polynomial is interpolated and solved on.
/// One piece for a mirror of the configuration's own size; for a z range much wider than the
/// configuration (length `L` = the largest of |c|, |P| and the quadric's own lengths), pieces of
/// width `8L` around the heights of c and P, doubling outward: interpolated over the whole range,
/// a polynomial of degree 8 spans so many orders of magnitude that the roots near c and P are lost
/// in rounding (a paraboloid with z ∈ [0, 10⁴] lost its reflection point at z = 2.8). Neighbouring
/// pieces overlap by 10⁻⁹ of their width (a root on the seam is found twice, and deduplicated).
/// Calls `solve` on each piece, lowest first, and returns the sum of what it returns.
pub fn search_pieces<R: Real>(
    p: &Problem<R>,
    lo: R,
    hi: R,
    mut solve: impl FnMut(R, R) -> u32,
) -> u32 {
    if !(hi > lo) {
        return 0;
    }
    let s = &p.s;
    let mut len = p.eye.length().max(s.c.abs().sqrt()).max(s.b.abs());
    let mut centre = p.eye.z;
    if let Source::Point(q) = p.target {
        len = len.max(q.length());
        centre = R::k(0.5) * (centre + q.z);
    }
    let width = R::k(8.0) * len;
    if !(width > R::zero()) || hi - lo <= width || !width.is_finite() {
        return solve(lo, hi);
    }
    let centre = centre.max(lo).min(hi);
    // Boundaries centre ± width·(2ᵏ − 1)/2 … clipped to [lo, hi].
    let mut cuts: ArrayVec<R, 66> = ArrayVec::new();
    cuts.push(lo);
    let mut below: ArrayVec<R, 32> = ArrayVec::new();
    let mut above: ArrayVec<R, 32> = ArrayVec::new();
    let mut step = R::k(0.5) * width;
    while below.len() < 31 && centre - step > lo {
        below.push(centre - step);
        step = step * R::k(2.0);
    }
    step = R::k(0.5) * width;
    while above.len() < 31 && centre + step < hi {
        above.push(centre + step);
        step = step * R::k(2.0);
    }
    cuts.extend(below.into_iter().rev());
    cuts.extend(above);
    cuts.push(hi);
    let mut work = 0;
    for w in cuts.windows(2) {
        let pad = R::k(1e-9) * (w[1] - w[0]);
        work += solve((w[0] - pad).max(lo), (w[1] + pad).min(hi));
    }
    work
}

/// The general degree-8 (7) polynomial, interpolated at Chebyshev nodes of the search interval
/// `[lo, hi]`.
fn general<R: Real>(p: &Problem<R>, lo: R, hi: R, out: &mut Candidates<R>) -> u32 {
    if !(hi > lo) {
        return 0;
    }
    let (np, m, h) = normalized(p, lo, hi);
    let geo = SectionLines::new(&np);
    let n = if np.s.a == R::zero() { 8 } else { 9 };
    let (nodes, vinv) = interpolation_tables(n);
    let mut values = [R::zero(); 9];
    for (i, &x) in nodes.iter().enumerate() {
        values[i] = branch_product(&np, &geo, R::k(x)).0;
    }
    let mut coeffs = [R::zero(); 9];
    for i in 0..n {
        let mut acc = R::zero();
        for j in 0..n {
            acc += R::k(vinv[i * n + j]) * values[j];
        }
        coeffs[i] = acc;
    }
    let zero = R::zero();
    for z in real_roots_in(&coeffs[..n], -R::one(), R::one()) {
        let line = geo.line(z);
        let t2 = geo.t2_on(z, line);
        // Complex branch points: no real reflection point at this height — unless the line misses
        // the circle by rounding only. That is judged by length, ρ² − dist(axis, line)² = t² w
        // (t is a parameter along v = (−β, α, 0), |v|² = w), not by t² itself: at a junction of
        // the branches (the line tangent to the circle, R where the plane of incidence holds the
        // circle's tangent) a root off by 10⁻⁹ gave t² = −3·10⁻³ with w = 2·10⁻⁵, a miss of 10⁻⁷,
        // and the point was lost (`tests::the_candidates_hold_every_planted_reflection_point`).
        // The parameter's own test (t² ≥ −10⁻⁶) stays beside it: where w is large it is the
        // looser of the two, and f32's branch points at the stability suite's junctions
        // (`catoptric stability`, A → 1⁻) need it.
        let w = line.0 * line.0 + line.1 * line.1;
        let tol = R::k(1e-6);
        if !(t2 >= -tol || t2 * w >= -tol * (geo.rho2(z).abs() + R::one())) {
            continue;
        }
        let t = t2.max(zero).sqrt();
        let (_, e_plus, e_minus) = branch_product(&np, &geo, z);
        let (rp, rm) = (geo.point(z, t), geo.point(z, -t));
        // The root is the zero of one branch's E; judged scale-free: E over the size of its terms,
        // |u|² |a| |b| (a branch point near P has a small b, and so a small E everywhere: in
        // absolute terms it would win over the branch whose zero this is).
        // (Squared, and cross-multiplied: no square roots or divisions.)
        let (g_plus, g_minus) = (
            e_plus * e_plus * branch_scale_squared(&np, &geo, z, rm),
            e_minus * e_minus * branch_scale_squared(&np, &geo, z, rp),
        );
        let back = |x: V3<R>| x * h + V3::new(zero, zero, m);
        let (a, b) = (back(rp), back(rm));
        if g_plus <= g_minus {
            push(out, a);
        } else {
            push(out, b);
        }
        if (g_plus - g_minus).abs() <= R::k(2e-6) * (g_plus + g_minus) {
            push(out, if g_plus <= g_minus { b } else { a });
        }
    }
    n as u32
}

/// `(p₈(z), E(t₊), E(t₋))`: the product of w·E_z over the two branch points, in real arithmetic
/// from the cubic's coefficients in t, reduced by t² = t²(z) (valid for either sign of t²).
///
/// On the section line at height z, `R(t) = R₀ + t v` with `v = (−β, α, 0)`, so u = u₀ + t v,
/// a = a₀ − t v and b = b₀ − κ t v (κ = 1 for a point, 0 for a direction, whose b is constant).
/// With `[x, y] = (x × y)_z` (and `[v, v] = 0`):
///
/// ```text
/// (u × b)_z = l₀ + l₁ t      l₀ = [u₀, b₀]      l₁ = [v, b₀] − κ [u₀, v]
/// (a × b)_z = m₀ + m₁ t      m₀ = [a₀, b₀]      m₁ = −[v, b₀] − κ [a₀, v]
/// u·a = q₀ + q₁ t + q₂ t²    |u|² = s₀ + s₁ t + s₂ t²
/// E_z = 2 (u·a)(u × b)_z − |u|² (a × b)_z = f₀ + f₁ t + f₂ t² + f₃ t³
/// c₀ = f₀ + f₂ t²,  c₁ = f₁ + f₃ t²,  p₈ = w² (c₀² − c₁² t²),  E(±√t²) = w (c₀ ± c₁ √t²)
/// ```
#[inline(always)]
fn branch_product<R: Real>(p: &Problem<R>, geo: &SectionLines<R>, z: R) -> (R, R, R) {
    let k = geo.axis_height(z);
    let line = geo.line(z);
    let (al, be, ga) = line;
    let w = al * al + be * be;
    let t2 = geo.t2_on(z, line);
    let g = ga / w;
    // R₀ = (−g α, −g β, z); v = (−β, α, 0).
    let (r0x, r0y) = (-g * al, -g * be);
    let (vx, vy) = (-be, al);
    let cz = |x0: R, y0: R, x1: R, y1: R| x0 * y1 - y0 * x1;
    let (u0x, u0y, u0z) = (r0x, r0y, z - k);
    let (a0x, a0y, a0z) = (p.eye.x - r0x, p.eye.y - r0y, p.eye.z - z);
    // Only the z components of the cross products enter: b₀'s z does not.
    let (b0x, b0y, kappa) = match p.target {
        Source::Point(q) => (q.x - r0x, q.y - r0y, R::one()),
        Source::Direction(d) => (d.x, d.y, R::zero()),
    };
    let v_b0 = cz(vx, vy, b0x, b0y);
    let l0 = cz(u0x, u0y, b0x, b0y);
    let l1 = v_b0 - kappa * cz(u0x, u0y, vx, vy);
    let m0 = cz(a0x, a0y, b0x, b0y);
    let m1 = -v_b0 - kappa * cz(a0x, a0y, vx, vy);
    let v_a0 = vx * a0x + vy * a0y;
    let u0_v = u0x * vx + u0y * vy;
    let q0 = u0x * a0x + u0y * a0y + u0z * a0z;
    let q1 = v_a0 - u0_v;
    let two = R::k(2.0);
    let q2 = -w;
    let s0 = u0x * u0x + u0y * u0y + u0z * u0z;
    let s1 = two * u0_v;
    let s2 = w;
    let f0 = two * q0 * l0 - s0 * m0;
    let f1 = two * (q0 * l1 + q1 * l0) - (s0 * m1 + s1 * m0);
    let f2 = two * (q1 * l1 + q2 * l0) - (s1 * m1 + s2 * m0);
    let f3 = two * q2 * l1 - s2 * m1;
    let (c0, c1) = ((f0 + f2 * t2) * w, (f1 + f3 * t2) * w);
    let tt = t2.max(R::zero()).sqrt();
    (c0 * c0 - c1 * c1 * t2, c0 + c1 * tt, c0 - c1 * tt)
}

/// `(|u|² |a| |b|)²` at the branch point `r` of height z: the squared size of the terms of E
/// (|2 (u·a)(u × b)| ≤ 2 |u|² |a| |b|, ||u|² (a × b)| ≤ |u|² |a| |b|).
fn branch_scale_squared<R: Real>(p: &Problem<R>, geo: &SectionLines<R>, z: R, r: V3<R>) -> R {
    let uu = (r - V3::new(R::zero(), R::zero(), geo.axis_height(z))).length_squared();
    let bb = match p.target {
        Source::Point(q) => (q - r).length_squared(),
        Source::Direction(_) => R::one(),
    };
    (uu * uu * (p.eye - r).length_squared() * bb).max(R::min_positive_value())
}

/// The Chebyshev nodes of `n` points and the inverse Vandermonde matrix there, computed once.
fn interpolation_tables(n: usize) -> (&'static [f64], &'static [f64]) {
    type Tables = (Vec<f64>, Vec<f64>);
    static T8: OnceLock<Tables> = OnceLock::new();
    static T9: OnceLock<Tables> = OnceLock::new();
    let t = match n {
        8 => &T8,
        _ => &T9,
    }
    .get_or_init(|| {
        (
            chebyshev_nodes(n).to_vec(),
            chebyshev_vandermonde_inverse(n),
        )
    });
    (&t.0, &t.1)
}

#[inline(always)]
fn push<R: Real>(out: &mut Candidates<R>, x: V3<R>) {
    if !out.is_full() && x.is_finite() {
        out.push(x);
    }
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
