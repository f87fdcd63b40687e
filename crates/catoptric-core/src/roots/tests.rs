//! Unit tests of [`super`] (roots).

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

/// Monic polynomial with the given real roots and complex pairs `re ± i·im`.
fn from_roots(real: &[f64], pairs: &[(f64, f64)]) -> Vec<f64> {
    let mut c = vec![1.0];
    let mut times = |f: &[f64]| {
        let mut n = vec![0.0; c.len() + f.len() - 1];
        for (i, &ci) in c.iter().enumerate() {
            for (j, &fj) in f.iter().enumerate() {
                n[i + j] += ci * fj;
            }
        }
        c = n;
    };
    for &r in real {
        times(&[-r, 1.0]);
    }
    for &(re, im) in pairs {
        times(&[re * re + im * im, -2.0 * re, 1.0]);
    }
    c
}

#[test]
fn bernstein_isolation_agrees_with_the_derivative_method() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    for _ in 0..400_000 {
        let n_pairs = rng.gen_range(0..=2);
        let n_real = rng.gen_range(1..=8 - 2 * n_pairs);
        let real: Vec<f64> = (0..n_real).map(|_| rng.gen_range(-1.3..1.3)).collect();
        let pairs: Vec<(f64, f64)> = (0..n_pairs)
            .map(|_| (rng.gen_range(-1.0..1.0), rng.gen_range(0.01..1.0)))
            .collect();
        // Well-separated roots, none at the ends: both methods must find exactly them.
        let mut sorted = real.clone();
        sorted.sort_by(f64::total_cmp);
        if sorted.windows(2).any(|w| w[1] - w[0] < 1e-3)
            || sorted.iter().any(|r| (r.abs() - 1.0).abs() < 1e-6)
        {
            continue;
        }
        let scale = rng.gen_range(-3.0f64..3.0).exp();
        let c: Vec<f64> = from_roots(&real, &pairs)
            .iter()
            .map(|x| x * scale)
            .collect();
        let want: Vec<f64> = sorted.into_iter().filter(|r| r.abs() <= 1.0).collect();
        let fast = real_roots_in(&c, -1.0, 1.0);
        let oracle = real_roots_by_derivatives(&c, -1.0, 1.0);
        for (name, got) in [("bernstein", &fast), ("derivatives", &oracle)] {
            assert_eq!(got.len(), want.len(), "{name}: {got:?} vs {want:?} ({c:?})");
            for (g, w) in got.iter().zip(&want) {
                // Clustered roots are ill-conditioned (Wilkinson): 1e-7 is what both
                // methods reach on six roots within 0.25.
                assert!((g - w).abs() < 1e-7, "{name}: {got:?} vs {want:?}");
            }
        }
        checked += 1;
    }
    assert!(checked > 5_000, "{checked}");
}

#[test]
fn close_pairs_and_tangencies_are_found_by_both_methods() {
    // Two roots 1e-9 apart (a fold about to form), a double root, and a root at an end.
    for (real, pairs) in [
        (vec![0.2, 0.2 + 1e-9, -0.6], vec![]),
        (vec![0.37, 0.37, -0.1, 0.8], vec![(0.0, 0.5)]),
        (vec![-1.0, 0.5, 0.25], vec![(0.3, 0.2)]),
    ] {
        let c = from_roots(&real, &pairs);
        let a = real_roots_in(&c, -1.0, 1.0);
        let b = real_roots_by_derivatives(&c, -1.0, 1.0);
        assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-7, "{a:?} vs {b:?}");
        }
    }
}

#[test]
fn random_double_roots_are_never_lost() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..200_000 {
        let double = rng.gen_range(-0.9..0.9);
        let others: Vec<f64> = (0..rng.gen_range(0..=4))
            .map(|_| rng.gen_range(-1.0..1.0))
            .filter(|r: &f64| (r - double).abs() > 0.05)
            .collect();
        let mut real = others.clone();
        real.extend([double, double]);
        let c = from_roots(&real, &[(rng.gen_range(-1.0..1.0), 0.3)]);
        let found = real_roots_in(&c, -1.0, 1.0);
        let near: Vec<f64> = found
            .iter()
            .copied()
            .filter(|r| (r - double).abs() < 0.02)
            .collect();
        // Rounding the coefficients splits a double root into a close real pair (then both
        // are reported) or a close complex pair (then the tangency is): never none.
        assert!(
            (1..=2).contains(&near.len()),
            "double root {double}: {found:?} ({others:?})"
        );
        // (A double root moves by ~√(ε·cond) under rounding: up to 1e-5 beside a cluster
        // of four roots.)
        assert!(
            near.iter().all(|r| (r - double).abs() < 1e-4),
            "{double}: {found:?}"
        );
    }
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
