//! The reference solver: slow and careful, the ground truth of the tests and of the harness. It
//! shares nothing with the curve or polynomial searches: it samples the residual `|ε| = |û_P − r̂|`
//! on a fine (azimuth φ, height z) grid over the whole search interval, starts the damped
//! Gauss–Newton polish of [`super::problem::Problem::polish`] from every local minimum of the grid
//! and from the lowest points of the residual's valleys ([`valley_seeds`]: a solution on a
//! valley narrower than a cell need not be a grid minimum), and keeps what validates. This is
//! the multistart Newton on the reflected-ray residual of the issue, in f64 (or f32 for the
//! study). Against the polynomial solver over 10⁴ seeded configurations per kind (concave faces,
//! `tests/agreement.rs`): grid minima alone disagreed on 0.17 / 0.54 / 1.0 / 0.57 / 0.51 % of
//! them (sphere, prolate, oblate, paraboloid, hyperboloid), with the valley seeds and the grid
//! clipped to a hyperboloid's vertex 0 / 0.02 / 0.01 / 0 / 0.01 % (on the way it found a point
//! the polynomial solver missed: its choice of branch, fixed; `tests/agreement.rs`).

use super::problem::Problem;
use super::Candidates;
use crate::real::{Real, V3};

/// Grid size: azimuths × heights (96 × 80: with grid minima alone a 48 × 40 grid missed
/// 1.0–3.2 % of the concave configurations' solutions, this one 0.1–1.0 %, at 4× the cost).
pub const N_PHI: usize = 96;
pub const N_Z: usize = 80;

/// Appends the multistart seeds (grid local minima of |ε|); returns grid evaluations / 100.
pub fn candidates<R: Real>(p: &Problem<R>, out: &mut Candidates<R>) -> u32 {
    let (lo, hi) = sampled_interval(p);
    if !(hi > lo) {
        return 0;
    }
    let inf = R::infinity();
    // 7 680 cells (≈ 250 kB with their points): on the heap, not on a rayon worker's stack.
    let mut grid: Vec<R> = std::iter::repeat_n(inf, N_PHI * N_Z).collect();
    let mut pts: Vec<V3<R>> = std::iter::repeat_n(V3::zero(), N_PHI * N_Z).collect();
    for j in 0..N_Z {
        let z = row_z(j as f64, (lo, hi));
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
    let at = |j: usize, i: usize| grid[j * N_PHI + i];
    for j in 0..N_Z {
        for i in 0..N_PHI {
            let v = at(j, i);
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
                    let w = at(jj as usize, ii);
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
    valley_seeds(p, &grid, (lo, hi), out);
    (N_PHI * N_Z / 100) as u32
}

/// The search interval with ends where the surface does not exist (ρ² < 0: beyond a
/// hyperboloid sheet's vertex) moved onto the vertex, so that the grid's rows, densest at the
/// ends, sample the cap around it (unclipped, the first row above a vertex had ρ ≈ 0.2 of the
/// mirror and missed reflection points nearer the axis).
fn sampled_interval<R: Real>(p: &Problem<R>) -> (R, R) {
    let (mut lo, mut hi) = p.search_interval();
    let s = &p.s;
    if !(s.a < R::zero()) {
        return (lo, hi); // an ellipsoid's interval ends at its poles already
    }
    // Two sheets: ρ²(z) = C − B z − A z² < 0 between the vertices z₁ < z₂.
    let vertices = crate::reflect::roots::quadratic_roots(-s.a, -s.b, s.c);
    if let [z1, z2] = vertices[..] {
        if s.radius_squared_at(lo) < R::zero() && z2 < hi {
            lo = lo.max(z2);
        }
        if s.radius_squared_at(hi) < R::zero() && z1 > lo {
            hi = hi.min(z1);
        }
    }
    (lo, hi)
}

/// The height of grid row `j` (cell centres, denser toward the ends where ellipsoids curve
/// fastest) in the search interval `[lo, hi]`; `j` may be fractional.
fn row_z<R: Real>(j: f64, (lo, hi): (R, R)) -> R {
    let u = R::k(((j + 0.5) / N_Z as f64 * std::f64::consts::PI).cos());
    R::k(0.5) * (lo + hi) - R::k(0.5) * (hi - lo) * u
}

/// Seeds along the valleys of |ε|. Near a solution |ε| is small along a curve (where n̂, û_c
/// and û_P are nearly coplanar) and grows fast across it; when that valley is narrower than a
/// grid cell, its sampled floor wobbles by more than it descends, and a solution on it need not
/// be a local minimum of the grid (measured: most of the concave configurations the grid
/// missed). Across the valley the samples resolve it: the valley's floor at each column (row)
/// is the vertex of the parabola through a local minimum along z (along φ) and its two
/// neighbours, and a seed is placed where that floor is lowest among the neighbouring columns'
/// (rows') floors within two cells.
fn valley_seeds<R: Real>(p: &Problem<R>, grid: &[R], interval: (R, R), out: &mut Candidates<R>) {
    let at = |j: usize, i: usize| grid[j * N_PHI + i].f64();
    // (column or row, fractional position across, floor value)
    let mut floors: Vec<(usize, f64, f64)> = Vec::new();
    // Across the valley |ε|² ≈ F² + s² (x − x₀)² (|ε| itself is V-shaped where F is small): the
    // parabola through the squared samples gives the floor F² and its position x₀.
    let parabola = |a: f64, b: f64, c: f64| -> (f64, f64) {
        let (a, b, c) = (a * a, b * b, c * c);
        let den = a - 2.0 * b + c;
        if !(den > 0.0) {
            return (0.0, b);
        }
        let t = (0.5 * (a - c) / den).clamp(-0.5, 0.5);
        (t, b - 0.25 * (a - c) * t)
    };
    // (floor, row, column) of the valley seeds, lowest floors first into the candidates.
    let mut seeds: Vec<(f64, f64, f64)> = Vec::new();
    // Valleys crossed along z: floors per column, compared along φ.
    for i in 0..N_PHI {
        for j in 1..N_Z - 1 {
            let (a, b, c) = (at(j - 1, i), at(j, i), at(j + 1, i));
            if b.is_finite() && a.is_finite() && c.is_finite() && b < a && b <= c {
                let (t, floor) = parabola(a, b, c);
                floors.push((i, j as f64 + t, floor));
            }
        }
    }
    let lowest_near = |floors: &[(usize, f64, f64)], k: usize, n: usize, wrap: bool| {
        let (line, pos, value) = floors[k];
        floors.iter().all(|&(l, q, v)| {
            let d = line.abs_diff(l);
            let adjacent = d == 1 || (wrap && d == n - 1);
            !adjacent || (q - pos).abs() > 2.0 || v >= value
        })
    };
    for k in 0..floors.len() {
        if lowest_near(&floors, k, N_PHI, true) {
            let (i, j, floor) = floors[k];
            seeds.push((floor, j, i as f64));
        }
    }
    // Valleys crossed along φ: floors per row, compared along z.
    floors.clear();
    for j in 0..N_Z {
        for i in 0..N_PHI {
            let (a, b, c) = (
                at(j, (i + N_PHI - 1) % N_PHI),
                at(j, i),
                at(j, (i + 1) % N_PHI),
            );
            if b.is_finite() && a.is_finite() && c.is_finite() && b < a && b <= c {
                let (t, floor) = parabola(a, b, c);
                floors.push((j, i as f64 + t, floor));
            }
        }
    }
    for k in 0..floors.len() {
        if lowest_near(&floors, k, N_Z, false) {
            let (j, i, floor) = floors[k];
            seeds.push((floor, j as f64, i));
        }
    }
    seeds.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Seeds closer than a cell to a candidate already there add nothing.
    let cell = R::k(0.5 * std::f64::consts::TAU / N_PHI as f64) * p.s.scale;
    for (_, j, i) in seeds {
        if out.is_full() {
            break;
        }
        let z = row_z(j, interval);
        let r2 = p.s.radius_squared_at(z);
        if !(r2 >= R::zero()) {
            continue;
        }
        let phi = R::k(std::f64::consts::TAU * (i + 0.5) / N_PHI as f64);
        let (s, c) = phi.sin_cos();
        let rho = r2.sqrt();
        let x = V3::new(rho * c, rho * s, z);
        if out.iter().all(|&q| (q - x).length() > cell) {
            out.push(x);
        }
    }
}
