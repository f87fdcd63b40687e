//! The reference solver: slow and careful, the ground truth of the tests and of the harness. It
//! shares nothing with the curve or polynomial searches: it samples the residual `|ε| = |û_P − r̂|`
//! on a fine (azimuth φ, height z) grid over the whole search interval, starts the damped
//! Gauss–Newton polish of [`super::problem::Problem::polish`] from every local minimum of the grid
//! and from the lowest points of the residual's valleys (`valley_seeds`: a solution on a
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
        for i in 0..N_PHI {
            let Some(x) = grid_point(p, j as f64, i as f64, (lo, hi)) else {
                break; // no surface at this row's height
            };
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

/// The surface point of grid row `j` and column `i` (cell centres; fractional positions
/// between them): rows at heights denser toward the ends of `[lo, hi]` (where ellipsoids curve
/// fastest), columns at azimuths φ = 2π (i + ½)/N_φ. `None` where the surface has no point at
/// that height.
fn grid_point<R: Real>(p: &Problem<R>, j: f64, i: f64, (lo, hi): (R, R)) -> Option<V3<R>> {
    let u = R::k(((j + 0.5) / N_Z as f64 * std::f64::consts::PI).cos());
    let z = R::k(0.5) * (lo + hi) - R::k(0.5) * (hi - lo) * u;
    let r2 = p.s.radius_squared_at(z);
    if !(r2 >= R::zero()) {
        return None;
    }
    let rho = r2.sqrt();
    let (s, c) = R::k(std::f64::consts::TAU * (i + 0.5) / N_PHI as f64).sin_cos();
    Some(V3::new(rho * c, rho * s, z))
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
    // (floor, row, column) of the valley seeds: valleys crossed along z (floors per column,
    // compared along φ, which wraps) and along φ (floors per row, compared along z).
    let mut seeds: Vec<(f64, f64, f64)> = Vec::new();
    for (floor, i, j) in track_minima(N_PHI, N_Z, true, false, |i, j| at(j, i)) {
        seeds.push((floor, j, i as f64));
    }
    for (floor, j, i) in track_minima(N_Z, N_PHI, false, true, at) {
        seeds.push((floor, j as f64, i));
    }
    seeds.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Seeds closer than a cell to a candidate already there add nothing.
    let cell = R::k(0.5 * std::f64::consts::TAU / N_PHI as f64) * p.s.scale;
    for (_, j, i) in seeds {
        if out.is_full() {
            break;
        }
        if let Some(x) = grid_point(p, j, i, interval) {
            if out.iter().all(|&q| (q - x).length() > cell) {
                out.push(x);
            }
        }
    }
}

/// For samples `value(line, k)` on `lines` lines of `along` samples each: every local minimum
/// along a line, refined to the vertex of the parabola through the squared samples — across a
/// valley |ε|² ≈ F² + s² (x − x₀)² (|ε| itself is V-shaped where F is small), so the vertex gives
/// the floor F² and its position x₀ — and kept where that floor is the lowest of the floors on
/// the neighbouring lines within two samples. Returns `(floor², line, position)`. `wrap_lines`:
/// the first and last lines are neighbours; `wrap_along`: so are a line's first and last samples.
fn track_minima(
    lines: usize,
    along: usize,
    wrap_lines: bool,
    wrap_along: bool,
    value: impl Fn(usize, usize) -> f64,
) -> Vec<(f64, usize, f64)> {
    let parabola = |a: f64, b: f64, c: f64| -> (f64, f64) {
        let (a, b, c) = (a * a, b * b, c * c);
        let den = a - 2.0 * b + c;
        if !(den > 0.0) {
            return (0.0, b);
        }
        let t = (0.5 * (a - c) / den).clamp(-0.5, 0.5);
        (t, b - 0.25 * (a - c) * t)
    };
    // Floors in line order, and where each line's floors start.
    let mut floors: Vec<(usize, f64, f64)> = Vec::new();
    let mut starts = Vec::with_capacity(lines + 1);
    for line in 0..lines {
        starts.push(floors.len());
        let ks = if wrap_along { 0..along } else { 1..along - 1 };
        for k in ks {
            let (a, b, c) = (
                value(line, (k + along - 1) % along),
                value(line, k),
                value(line, (k + 1) % along),
            );
            if b.is_finite() && a.is_finite() && c.is_finite() && b < a && b <= c {
                let (t, floor) = parabola(a, b, c);
                floors.push((line, k as f64 + t, floor));
            }
        }
    }
    starts.push(floors.len());
    let neighbours = |line: usize| {
        let below = if line > 0 {
            Some(line - 1)
        } else {
            wrap_lines.then_some(lines - 1)
        };
        let above = if line + 1 < lines {
            Some(line + 1)
        } else {
            wrap_lines.then_some(0)
        };
        [below, above].into_iter().flatten()
    };
    floors
        .iter()
        .filter(|&&(line, pos, value)| {
            neighbours(line).all(|l| {
                floors[starts[l]..starts[l + 1]]
                    .iter()
                    .all(|&(_, q, v)| (q - pos).abs() > 2.0 || v >= value)
            })
        })
        .map(|&(line, pos, value)| (value, line, pos))
        .collect()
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
            candidates(p, out);
        });
    }
}
