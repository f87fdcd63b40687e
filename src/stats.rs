//! Order statistics of timing samples: the median and its distribution-free confidence interval.

/// Median of sorted values.
pub fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// Indices (into sorted samples) of a distribution-free ≥ 95 % confidence interval for the median:
/// the order statistics j, k with P(j ≤ Bin(n, ½) < k) ≥ 0.95 (statrs' binomial CDF).
pub fn median_ci95_indices(n: usize) -> (usize, usize) {
    use statrs::distribution::{Binomial, DiscreteCDF};
    if n < 3 {
        return (0, n - 1);
    }
    let b = Binomial::new(0.5, n as u64).expect("valid binomial");
    // [x₍lo₎, x₍n−1−lo₎] (0-based) misses the median with probability 2·P(B ≤ lo): take the
    // largest lo with P(B ≤ lo) ≤ 0.025.
    let mut lo = 0u64;
    while b.cdf(lo + 1) <= 0.025 {
        lo += 1;
    }
    if b.cdf(lo) > 0.025 {
        return (0, n - 1); // too few repeats for a 95 % interval: the full range
    }
    let lo = lo as usize;
    (lo, n - 1 - lo)
}
