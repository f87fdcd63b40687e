//! Real roots of small polynomials: the stable quadratic, and robust isolation of all real roots
//! of a polynomial of degree ≤ 8 in an interval.
//!
//! [`real_roots_in`] isolates by Descartes' rule of signs in the Bernstein basis (the
//! Vincent–Collins–Akritas bisection [Collins & Akritas 1976; Mourrain, Rouillier & Roy 2005]):
//! on an interval, the number of sign changes V of the Bernstein coefficients bounds the number
//! of roots inside and has its parity, so V = 0 means none and V = 1 exactly one (then bracketed
//! by a sign change and refined by safeguarded Newton–bisection on the monomial form); V ≥ 2
//! splits the interval in half (de Casteljau). Below a width of ~√ε of the interval, where the
//! coefficients' signs drown in rounding, a remaining cluster is resolved at the critical point
//! between its roots: a critical point where |p| is at rounding level is reported as a (double)
//! root — that is where two reflection points merge at a fold.
//!
//! [`real_roots_by_derivatives`] is an independent method kept as the tests' oracle: the critical
//! points of p (found recursively) split the interval into pieces where p is monotone, each
//! holding at most one root [Collins & Loos 1982; Press et al., Numerical Recipes §9.4]. It costs
//! about three times as much (every derivative's roots are refined to full precision: 21.7 k
//! against 7.1 k instructions per configuration of the concave prolate benchmark, callgrind, when
//! it was replaced).

use crate::real::{discriminant, Real};
use arrayvec::ArrayVec;

/// Largest degree handled.
pub const MAX_DEGREE: usize = 8;

/// Real roots of `a t² + b t + c = 0`, ascending (cancellation-free).
pub fn quadratic_roots<R: Real>(a: R, b: R, c: R) -> ArrayVec<R, 2> {
    let mut out = ArrayVec::new();
    if a == R::zero() {
        if b != R::zero() {
            out.push(-c / b);
        }
        return out;
    }
    let hb = R::k(0.5) * b;
    let d = discriminant(a, hb, c);
    if d < R::zero() {
        return out;
    }
    let q = -(hb + d.sqrt().copysign(hb));
    if q == R::zero() {
        out.push(R::zero());
        return out;
    }
    let (r1, r2) = (q / a, c / q);
    out.push(r1.min(r2));
    out.push(r1.max(r2));
    out
}

/// Evaluates `p(x) = Σ coeffs[i] xⁱ` (Horner) and its derivative.
#[inline(always)]
pub fn eval_with_derivative<R: Real>(coeffs: &[R], x: R) -> (R, R) {
    let mut p = R::zero();
    let mut dp = R::zero();
    for &c in coeffs.iter().rev() {
        dp = dp * x + p;
        p = p * x + c;
    }
    (p, dp)
}

#[inline(always)]
pub fn eval<R: Real>(coeffs: &[R], x: R) -> R {
    coeffs.iter().rev().fold(R::zero(), |acc, &c| acc * x + c)
}

/// A bound on the rounding error of evaluating `coeffs` at `x` (Higham, ASNA §5.1: γ₂ₙ Σ|aᵢ||x|ⁱ).
#[inline(always)]
fn eval_error_bound<R: Real>(coeffs: &[R], x: R) -> R {
    let ax = x.abs();
    let s = coeffs
        .iter()
        .rev()
        .fold(R::zero(), |acc, &c| acc * ax + c.abs());
    R::k(4.0 * coeffs.len() as f64) * R::epsilon() * s
}

/// All real roots of `Σ coeffs[i] xⁱ` in `[lo, hi]`, ascending, by the Descartes–Bernstein
/// bisection of the module docs. Leading coefficients that are zero are dropped. Double roots
/// (tangencies) are reported once.
pub fn real_roots_in<R: Real>(coeffs: &[R], lo: R, hi: R) -> ArrayVec<R, MAX_DEGREE> {
    let mut n = coeffs.len();
    while n > 0 && coeffs[n - 1] == R::zero() {
        n -= 1;
    }
    let mut out = ArrayVec::new();
    if n <= 1 || n > MAX_DEGREE + 1 || !(hi > lo) {
        return out;
    }
    let p = &coeffs[..n];
    let deg = n - 1;
    if deg == 1 {
        let r = -p[0] / p[1];
        if r >= lo && r <= hi {
            out.push(r);
        }
        return out;
    }
    match n {
        3 => isolate::<R, 3>(p, lo, hi, &mut out),
        4 => isolate::<R, 4>(p, lo, hi, &mut out),
        5 => isolate::<R, 5>(p, lo, hi, &mut out),
        6 => isolate::<R, 6>(p, lo, hi, &mut out),
        7 => isolate::<R, 7>(p, lo, hi, &mut out),
        8 => isolate::<R, 8>(p, lo, hi, &mut out),
        _ => isolate::<R, 9>(p, lo, hi, &mut out),
    }
    out
}

/// [`real_roots_in`] for a polynomial of `N` coefficients (degree N − 1 ≥ 2), with the
/// Bernstein coefficients in arrays of that size so that the basis operations unroll.
fn isolate<R: Real, const N: usize>(p: &[R], lo: R, hi: R, out: &mut ArrayVec<R, MAX_DEGREE>) {
    let p: &[R; N] = p.try_into().expect("N coefficients");
    let deg = N - 1;
    // The end coefficients are p at the ends: taken from Horner (more accurate than the
    // basis change), so that an exact zero there is seen as one.
    let mut b = bernstein_on::<R, N>(p, lo, hi);
    b[0] = eval(p, lo);
    b[deg] = eval(p, hi);
    let min_width = R::k(4.0) * R::epsilon().sqrt() * (hi - lo);
    // The roots in ascending order as they are found; the bracketed ones are refined at the
    // end, LANES at a time.
    let mut found: ArrayVec<Found<R>, 32> = ArrayVec::new();
    let mut brackets: ArrayVec<Bracket<R>, 32> = ArrayVec::new();
    let add = |f: Found<R>, found: &mut ArrayVec<Found<R>, 32>| {
        if !found.is_full() {
            found.push(f);
        }
    };
    if b[0] == R::zero() {
        add(Found::Root(lo), &mut found);
    }
    // Depth-first, left half first, so roots come out ascending. An entry with x0 = x1 marks an
    // exact root at a split point.
    let mut stack: ArrayVec<(R, R, usize, [R; N]), 64> = ArrayVec::new();
    stack.push((lo, hi, sign_changes(&b), b));
    while let Some((x0, x1, v, b)) = stack.pop() {
        if x0 == x1 {
            add(Found::Root(x0), &mut found);
            continue;
        }
        let (f0, f1) = (b[0], b[deg]);
        if v == 1 && f0 != R::zero() && f1 != R::zero() {
            // One sign change of the coefficients with non-zero ends: the ends differ in sign.
            if !brackets.is_full() {
                add(Found::Bracketed(brackets.len()), &mut found);
                brackets.push(Bracket {
                    a: x0,
                    b: x1,
                    fa: f0,
                    fb: f1,
                });
            }
        } else if x1 - x0 <= min_width
            || stack.len() + 3 > stack.capacity()
            || at_rounding_level(p, &b, x0, x1)
        {
            for r in cluster(p, x0, x1) {
                add(Found::Root(r), &mut found);
            }
        } else {
            // Split in half, or beside the middle where p is at rounding level there: a double
            // root on a split point would otherwise fall between the two halves unseen.
            let mut t = R::k(0.5);
            let mut xm = x0 + (x1 - x0) * t;
            let mut fm = eval(p, xm);
            for offset in [-0.0625, 0.0625] {
                if fm == R::zero() || fm.abs() > eval_error_bound(p, xm) {
                    break;
                }
                t = R::k(0.5 + offset);
                xm = x0 + (x1 - x0) * t;
                fm = eval(p, xm);
            }
            let (mut left, mut right) = de_casteljau_split(&b, t);
            left[deg] = fm;
            right[0] = fm;
            let (vl, vr) = (sign_changes(&left), sign_changes(&right));
            if fm != R::zero() && vl == 0 && vr == 0 {
                // The changes of the whole vanish in both parts: no root, or a double root (a
                // tangency) that rounding turned into a complex pair; the critical point tells.
                for r in cluster(p, x0, x1) {
                    add(Found::Root(r), &mut found);
                }
                continue;
            }
            if vr > 0 {
                stack.push((xm, x1, vr, right));
            }
            if fm == R::zero() {
                stack.push((xm, xm, 0, [R::zero(); N]));
            }
            if vl > 0 {
                stack.push((x0, xm, vl, left));
            }
        }
    }
    if b[deg] == R::zero() {
        add(Found::Root(hi), &mut found);
    }
    let mut refined: ArrayVec<R, 32> = ArrayVec::new();
    for group in brackets.chunks(LANES) {
        refined.extend(
            refine_lanes::<R, N, LANES>(p, group)
                .into_iter()
                .take(group.len()),
        );
    }
    for f in found {
        push_ascending(
            out,
            match f {
                Found::Root(r) => r,
                Found::Bracketed(i) => refined[i],
            },
        );
    }
}

/// Roots refined side by side: independent Newton iterations interleave in the pipeline
/// (each step is a chain of dependent multiply-adds and a division).
const LANES: usize = 4;

/// A root of [`isolate`]'s: found at once, or bracketed (index into the brackets).
#[derive(Clone, Copy)]
enum Found<R> {
    Root(R),
    Bracketed(usize),
}

/// An interval with a sign change of p and one root: `p(a) = fa`, `p(b) = fb`.
#[derive(Clone, Copy)]
struct Bracket<R> {
    a: R,
    b: R,
    fa: R,
    fb: R,
}

/// Appends `r` unless it repeats the last root (within rounding) or the list is full.
fn push_ascending<R: Real>(out: &mut ArrayVec<R, MAX_DEGREE>, r: R) {
    let dup = out
        .last()
        .is_some_and(|&l| (r - l).abs() <= R::k(8.0) * R::epsilon() * (R::one() + r.abs()));
    if !dup && !out.is_full() {
        out.push(r);
    }
}

/// The Bernstein coefficients of `p` on `[lo, hi]`: with x = lo + w t, q(t) = p(x) = Σ qᵢ tⁱ
/// (Taylor shift, then scaling), and `bₖ = Σ_{i≤k} C(k,i)/C(n,i) qᵢ` [Farouki & Rajan 1988].
fn bernstein_on<R: Real, const N: usize>(p: &[R], lo: R, hi: R) -> [R; N] {
    let n = N - 1;
    let mut q = [R::zero(); N];
    q.copy_from_slice(p);
    // Taylor shift by lo: repeated synthetic division.
    for i in 0..n {
        for j in (i..n).rev() {
            q[j] += lo * q[j + 1];
        }
    }
    let w = hi - lo;
    let mut wi = R::one();
    for qi in q.iter_mut() {
        *qi = *qi * wi;
        wi = wi * w;
    }
    // bₖ = Σᵢ C(k,i)/C(n,i) qᵢ over the whole row (the table is zero for i > k).
    let ratios = &BERNSTEIN_RATIOS[n];
    let mut b = [R::zero(); N];
    for (k, bk) in b.iter_mut().enumerate() {
        let row = &ratios[k];
        let mut acc = R::zero();
        for i in 0..N {
            acc += R::k(row[i]) * q[i];
        }
        *bk = acc;
    }
    b
}

/// `BERNSTEIN_RATIOS[n][k][i] = C(k, i) / C(n, i)` for degrees n ≤ 8.
static BERNSTEIN_RATIOS: [[[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1]; MAX_DEGREE + 1] = {
    const fn binomial(n: usize, k: usize) -> f64 {
        let mut acc = 1.0;
        let mut i = 0;
        while i < k {
            acc = acc * (n - i) as f64 / (i + 1) as f64;
            i += 1;
        }
        acc
    }
    let mut t = [[[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    let mut n = 0;
    while n <= MAX_DEGREE {
        let mut k = 0;
        while k <= n {
            let mut i = 0;
            while i <= k {
                t[n][k][i] = binomial(k, i) / binomial(n, i);
                i += 1;
            }
            k += 1;
        }
        n += 1;
    }
    t
};

/// Sign changes in a coefficient sequence, zeros skipped. Without zeros (the rule) the count is
/// taken without branches on the data.
#[inline(always)]
fn sign_changes<R: Real, const N: usize>(b: &[R; N]) -> usize {
    if b.iter().all(|&c| c != R::zero()) {
        return b
            .windows(2)
            .map(|w| ((w[0] < R::zero()) != (w[1] < R::zero())) as usize)
            .sum();
    }
    let mut count = 0;
    let mut last = R::zero();
    for &c in b {
        if c != R::zero() {
            if last != R::zero() && (c < R::zero()) != (last < R::zero()) {
                count += 1;
            }
            last = c;
        }
    }
    count
}

/// The Bernstein coefficients of the two parts of the interval split at `t` ∈ (0, 1)
/// (de Casteljau).
fn de_casteljau_split<R: Real, const N: usize>(b: &[R; N], t: R) -> ([R; N], [R; N]) {
    let n = N - 1;
    let (mut left, mut right) = ([R::zero(); N], [R::zero(); N]);
    left[0] = b[0];
    right[n] = b[n];
    let s = R::one() - t;
    let mut c = *b;
    for r in 1..=n {
        // Level r needs c[0..=n−r]; the whole row is updated (fixed bounds, so the loop
        // unrolls and vectorises): entries past n − r are never read.
        for i in 0..n {
            c[i] = s * c[i] + t * c[i + 1];
        }
        left[r] = c[0];
        right[n - r] = c[n - r];
    }
    (left, right)
}

/// Whether every Bernstein coefficient on `[x0, x1]` is within a few rounding errors of p's
/// evaluation: their signs no longer tell roots apart (the neighbourhood of a double root).
fn at_rounding_level<R: Real, const N: usize>(p: &[R; N], b: &[R; N], x0: R, x1: R) -> bool {
    let bound = R::k(64.0) * eval_error_bound(p, x0.abs().max(x1.abs()));
    b.iter().all(|c| c.abs() <= bound)
}

/// Roots in an interval too narrow, or too close to zero, for the signs of its Bernstein
/// coefficients (a cluster of two roots, or a complex pair next to the real axis): split at the
/// critical point between them; report the roots on either side, or the critical point itself
/// where |p| is at rounding level there (a tangency).
fn cluster<R: Real, const N: usize>(p: &[R; N], x0: R, x1: R) -> ArrayVec<R, 3> {
    let mut out = ArrayVec::new();
    // p′, with a zero leading coefficient to keep the size.
    let mut dp = [R::zero(); N];
    for i in 1..N {
        dp[i - 1] = p[i] * R::k(i as f64);
    }
    let (d0, d1) = (eval(&dp, x0), eval(&dp, x1));
    let (f0, f1) = (eval(p, x0), eval(p, x1));
    if d0 == R::zero() || d1 == R::zero() || (d0 < R::zero()) == (d1 < R::zero()) {
        // p monotone here: at most one root.
        if f0 != R::zero() && f1 != R::zero() && (f0 < R::zero()) != (f1 < R::zero()) {
            out.push(refine(p, x0, x1, f0, f1));
        }
        return out;
    }
    let c = refine(&dp, x0, x1, d0, d1);
    let fc = eval(p, c);
    let changes =
        |fa: R| fa != R::zero() && fc != R::zero() && (fa < R::zero()) != (fc < R::zero());
    if changes(f0) {
        out.push(refine(p, x0, c, f0, fc));
    }
    if fc == R::zero() || (!changes(f0) && !changes(f1) && fc.abs() <= eval_error_bound(p, c)) {
        out.push(c);
    }
    if changes(f1) {
        out.push(refine(p, c, x1, fc, f1));
    }
    out
}

/// All real roots of `Σ coeffs[i] xⁱ` in `[lo, hi]`, ascending, by the recursive derivative
/// method of the module docs: an independent method, the tests' oracle for [`real_roots_in`].
pub fn real_roots_by_derivatives<R: Real>(coeffs: &[R], lo: R, hi: R) -> ArrayVec<R, MAX_DEGREE> {
    let mut n = coeffs.len();
    while n > 0 && coeffs[n - 1] == R::zero() {
        n -= 1;
    }
    let mut out = ArrayVec::new();
    if n <= 1 || n > MAX_DEGREE + 1 {
        return out;
    }
    roots_rec(&coeffs[..n], lo, hi, &mut out);
    out
}

fn roots_rec<R: Real>(p: &[R], lo: R, hi: R, out: &mut ArrayVec<R, MAX_DEGREE>) {
    let deg = p.len() - 1;
    if deg == 1 {
        let r = -p[0] / p[1];
        if r >= lo && r <= hi {
            out.push(r);
        }
        return;
    }
    // Critical points: roots of p'.
    let mut dp: ArrayVec<R, { MAX_DEGREE + 1 }> = ArrayVec::new();
    for (i, &c) in p.iter().enumerate().skip(1) {
        dp.push(c * R::k(i as f64));
    }
    let mut crit: ArrayVec<R, MAX_DEGREE> = ArrayVec::new();
    let mut m = dp.len();
    while m > 0 && dp[m - 1] == R::zero() {
        m -= 1;
    }
    if m > 1 {
        roots_rec(&dp[..m], lo, hi, &mut crit);
    }
    // Walk the monotone pieces [lo, c1], [c1, c2], …, [ck, hi].
    let mut a = lo;
    let mut fa = eval(p, a);
    let push = |out: &mut ArrayVec<R, MAX_DEGREE>, r: R| {
        let dup = out
            .last()
            .is_some_and(|&l| (r - l).abs() <= R::k(8.0) * R::epsilon() * (R::one() + r.abs()));
        if !dup && !out.is_full() {
            out.push(r);
        }
    };
    if fa == R::zero() {
        push(out, a);
    }
    for i in 0..=crit.len() {
        let b = if i < crit.len() { crit[i] } else { hi };
        let fb = eval(p, b);
        if fb == R::zero() {
            push(out, b);
        } else if fa != R::zero() && (fa < R::zero()) != (fb < R::zero()) {
            let mut padded = [R::zero(); MAX_DEGREE + 1];
            padded[..p.len()].copy_from_slice(p);
            push(out, refine(&padded, a, b, fa, fb));
        } else if i < crit.len() && fb.abs() <= eval_error_bound(p, b) {
            // A tangency: p and p' vanish together (up to rounding).
            push(out, b);
        }
        a = b;
        fa = fb;
    }
}

/// The root of a polynomial with a sign change on [a, b] (`fa = p(a)`, `fb = p(b)`): Newton
/// steps from the false-position point, kept inside the shrinking bracket, bisection when a step
/// would leave it, until |p| is at its evaluation's rounding level or the step below 2 ulp.
fn refine<R: Real, const N: usize>(p: &[R; N], a: R, b: R, fa: R, fb: R) -> R {
    refine_lanes::<R, N, 1>(p, &[Bracket { a, b, fa, fb }])[0]
}

/// [`refine`] for up to `L` brackets at once, lane by lane the same iterates (and so the same
/// roots): the evaluations of all lanes first, then each lane's update, so that the lanes'
/// chains of dependent multiply-adds and divisions interleave. Lanes past `brackets.len()`
/// repeat the last bracket.
fn refine_lanes<R: Real, const N: usize, const L: usize>(
    p: &[R; N],
    brackets: &[Bracket<R>],
) -> [R; L] {
    let at = |l: usize| brackets[l.min(brackets.len() - 1)];
    let mut a: [R; L] = std::array::from_fn(|l| at(l).a);
    let mut b: [R; L] = std::array::from_fn(|l| at(l).b);
    let neg_at_a: [bool; L] = std::array::from_fn(|l| at(l).fa < R::zero());
    // |p| below the typical rounding of its own evaluation, ε Σ|aᵢ||x|ⁱ (the worst-case bound
    // is 4n times that): further steps would only jitter (and, next to a double root where
    // p′ → 0, jump far).
    let noise: [R; L] = std::array::from_fn(|l| {
        eval_error_bound(p, a[l].abs().max(b[l].abs())) / R::k(4.0 * N as f64)
    });
    let mut x: [R; L] = std::array::from_fn(|l| {
        let Bracket { a, b, fa, fb } = at(l);
        let x = (a * fb - b * fa) / (fb - fa);
        if x > a && x < b {
            x
        } else {
            R::k(0.5) * (a + b)
        }
    });
    let mut active = [true; L];
    for _ in 0..100 {
        let fd: [(R, R); L] = std::array::from_fn(|l| eval_with_derivative(p, x[l]));
        for l in 0..L {
            if !active[l] {
                continue;
            }
            let (f, df) = fd[l];
            if f.abs() <= noise[l] {
                active[l] = false;
                continue;
            }
            // The bracket's update, as selects (which side is data-dependent: a branch would
            // mispredict half the time).
            let right_of_root = (f < R::zero()) != neg_at_a[l];
            (a[l], b[l]) = (
                if right_of_root { a[l] } else { x[l] },
                if right_of_root { x[l] } else { b[l] },
            );
            let newton = x[l] - f / df;
            let next = if df != R::zero() && newton > a[l] && newton < b[l] {
                newton
            } else {
                R::k(0.5) * (a[l] + b[l])
            };
            let ulp = R::epsilon() * x[l].abs().max(R::min_positive_value());
            if (next - x[l]).abs() <= ulp + ulp || a[l] >= b[l] {
                active[l] = false;
            }
            x[l] = next;
        }
        if !active.iter().any(|&on| on) {
            break;
        }
    }
    x
}

/// Chebyshev points of the first kind on [−1, 1], `xᵢ = cos((2i + 1)π / 2n)`.
pub fn chebyshev_nodes(n: usize) -> ArrayVec<f64, 16> {
    (0..n)
        .map(|i| ((2 * i + 1) as f64 * std::f64::consts::PI / (2 * n) as f64).cos())
        .collect()
}

/// The inverse of the Vandermonde matrix at `n` Chebyshev nodes, so that monomial coefficients of
/// the interpolant are `Vinv · values` (row-major, n × n). Computed once per degree; its
/// condition number on [−1, 1] is ≈ 10³ at n = 9, so the coefficients keep ~13 digits.
pub fn chebyshev_vandermonde_inverse(n: usize) -> Vec<f64> {
    let x = chebyshev_nodes(n);
    // Gauss–Jordan on [V | I].
    let mut a = vec![0.0; n * 2 * n];
    for i in 0..n {
        for j in 0..n {
            a[i * 2 * n + j] = x[i].powi(j as i32);
        }
        a[i * 2 * n + n + i] = 1.0;
    }
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&r, &s| {
                a[r * 2 * n + col]
                    .abs()
                    .total_cmp(&a[s * 2 * n + col].abs())
            })
            .unwrap();
        for k in 0..2 * n {
            a.swap(col * 2 * n + k, piv * 2 * n + k);
        }
        let d = a[col * 2 * n + col];
        for k in 0..2 * n {
            a[col * 2 * n + k] /= d;
        }
        for r in 0..n {
            if r != col {
                let f = a[r * 2 * n + col];
                for k in 0..2 * n {
                    a[r * 2 * n + k] -= f * a[col * 2 * n + k];
                }
            }
        }
    }
    // V c = values  ⇒ c = V⁻¹ values; we return V⁻¹ (rows: coefficient index).
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            inv[i * n + j] = a[i * 2 * n + n + j];
        }
    }
    inv
}

#[cfg(test)]
mod tests;
