//! The reference solver: slow and careful, the ground truth of the tests and of the harness. It
//! shares nothing with the curve or polynomial searches: it samples the residual `|ε| = |û_P − r̂|`
//! on a fine (azimuth φ, height z) grid over the whole search interval, starts the damped
//! Gauss–Newton polish of [`super::problem::Problem::polish`] from every local minimum of the grid
//! (each basin of attraction of a solution contains one), and keeps what validates. This is the
//! multistart Newton on the reflected-ray residual of the issue, in f64 (or f32 for the study).

use super::problem::Problem;
use super::Candidates;
use crate::real::{Real, V3};

/// Grid size: azimuths × heights (96 × 80: a 48 × 40 grid missed 1.0–3.2 % of the concave
/// configurations' solutions, this one 0.1–1.0 %, at 4× the cost).
pub const N_PHI: usize = 96;
pub const N_Z: usize = 80;

/// Appends the multistart seeds (grid local minima of |ε|); returns grid evaluations / 100.
pub fn candidates<R: Real>(p: &Problem<R>, out: &mut Candidates<R>) -> u32 {
    let (lo, hi) = p.search_interval();
    if !(hi > lo) {
        return 0;
    }
    let inf = R::infinity();
    // 7 680 cells (≈ 250 kB with their points): on the heap, not on a rayon worker's stack.
    let mut grid: Vec<R> = std::iter::repeat_n(inf, N_PHI * N_Z).collect();
    let mut pts: Vec<V3<R>> = std::iter::repeat_n(V3::zero(), N_PHI * N_Z).collect();
    for j in 0..N_Z {
        // Cell centres in z, denser toward the ends (where ellipsoids curve fastest).
        let u = R::k(((j as f64 + 0.5) / N_Z as f64 * std::f64::consts::PI).cos());
        let z = R::k(0.5) * (lo + hi) - R::k(0.5) * (hi - lo) * u;
        let r2 = p.s.radius_squared_at(z);
        if !(r2 >= R::zero()) {
            continue;
        }
        let rho = r2.sqrt();
        for i in 0..N_PHI {
            let phi = R::k(std::f64::consts::TAU * (i as f64 + 0.5) / N_PHI as f64);
            let (s, c) = phi.sin_cos();
            let x = V3::new(rho * c, rho * s, z);
            let e = p.eps(x).length();
            if e.is_finite() {
                grid[j * N_PHI + i] = e;
                pts[j * N_PHI + i] = x;
            }
        }
    }
    for j in 0..N_Z {
        for i in 0..N_PHI {
            let v = grid[j * N_PHI + i];
            if !v.is_finite() {
                continue;
            }
            let mut is_min = true;
            'nb: for dj in [-1i32, 0, 1] {
                let jj = j as i32 + dj;
                if jj < 0 || jj >= N_Z as i32 {
                    continue;
                }
                for di in [-1i32, 0, 1] {
                    if di == 0 && dj == 0 {
                        continue;
                    }
                    let ii = (i as i32 + di).rem_euclid(N_PHI as i32) as usize;
                    let w = grid[jj as usize * N_PHI + ii];
                    // Ties broken by index so that a flat valley yields one seed.
                    if w < v || (w == v && (jj as usize * N_PHI + ii) < j * N_PHI + i) {
                        is_min = false;
                        break 'nb;
                    }
                }
            }
            if is_min && !out.is_full() {
                out.push(pts[j * N_PHI + i]);
            }
        }
    }
    (N_PHI * N_Z / 100) as u32
}
