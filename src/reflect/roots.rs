//! Real roots of small polynomials: the stable quadratic, and robust isolation of all real roots
//! of a polynomial of degree ≤ 8 in an interval by the recursive derivative method (the critical
//! points of p split the interval into pieces where p is monotone, each holding at most one root,
//! found by safeguarded Newton–bisection) [Collins & Loos 1982; Press et al., Numerical Recipes
//! §9.4]. A critical point where |p| is at rounding level is reported as a (double) root: that is
//! where two reflection points merge at a fold.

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

/// All real roots of `Σ coeffs[i] xⁱ` in `[lo, hi]`, ascending. Leading coefficients that are
/// zero are dropped. Double roots (tangencies) are reported once.
pub fn real_roots_in<R: Real>(coeffs: &[R], lo: R, hi: R) -> ArrayVec<R, MAX_DEGREE> {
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
            push(out, refine(p, a, b, fa));
        } else if i < crit.len() && fb.abs() <= eval_error_bound(p, b) {
            // A tangency: p and p' vanish together (up to rounding).
            push(out, b);
        }
        a = b;
        fa = fb;
    }
}

/// The root of a polynomial that is monotone on [a, b] with a sign change: Newton steps kept
/// inside the shrinking bracket, bisection when a step would leave it.
fn refine<R: Real>(p: &[R], mut a: R, mut b: R, fa: R) -> R {
    let neg_at_a = fa < R::zero();
    let mut x = R::k(0.5) * (a + b);
    for _ in 0..100 {
        let (f, df) = eval_with_derivative(p, x);
        if f == R::zero() {
            return x;
        }
        if (f < R::zero()) == neg_at_a {
            a = x;
        } else {
            b = x;
        }
        let newton = x - f / df;
        let next = if df != R::zero() && newton > a && newton < b {
            newton
        } else {
            R::k(0.5) * (a + b)
        };
        if (next - x).abs() <= R::k(2.0) * R::epsilon() * x.abs().max(R::min_positive_value())
            || a >= b
        {
            return next;
        }
        x = next;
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
mod tests {
    use super::*;

    #[test]
    fn finds_all_roots_of_a_product() {
        // (x − 0.1)(x + 0.5)(x − 0.7)(x + 0.9)(x − 0.95)(x + 0.2)(x − 0.3)(x − 0.31)
        let rts = [0.1, -0.5, 0.7, -0.9, 0.95, -0.2, 0.3, 0.31];
        let mut c = vec![1.0];
        for r in rts {
            let mut n = vec![0.0; c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                n[i + 1] += ci;
                n[i] -= r * ci;
            }
            c = n;
        }
        let found = real_roots_in(&c, -1.0, 1.0);
        let mut want = rts.to_vec();
        want.sort_by(f64::total_cmp);
        assert_eq!(found.len(), 8, "{found:?}");
        for (f, w) in found.iter().zip(want) {
            assert!((f - w).abs() < 1e-12, "{f} vs {w}");
        }
    }

    #[test]
    fn double_root_is_reported_once() {
        // (x − 0.25)² (x + 0.5)
        let c = [0.03125f64, -0.1875, 0.0, 1.0];
        let found = real_roots_in(&c, -1.0, 1.0);
        assert_eq!(found.len(), 2, "{found:?}");
        assert!((found[1] - 0.25).abs() < 1e-7);
    }

    #[test]
    fn vandermonde_inverse_interpolates_exactly() {
        let n = 9;
        let inv = chebyshev_vandermonde_inverse(n);
        let x = chebyshev_nodes(n);
        let p = [0.3, -1.0, 2.0, 0.5, -0.25, 1.5, -2.0, 0.75, 0.125];
        let vals: Vec<f64> = x.iter().map(|&xi| eval(&p, xi)).collect();
        for i in 0..n {
            let ci: f64 = (0..n).map(|j| inv[i * n + j] * vals[j]).sum();
            assert!((ci - p[i]).abs() < 1e-12, "{i}: {ci} vs {}", p[i]);
        }
    }
}
