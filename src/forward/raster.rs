//! A software triangle rasteriser with the top-left fill rule and a visibility buffer.
//!
//! Pixel centres are at `(i + ½, j + ½)`. Vertices are snapped to a fixed-point grid of 1/256 px
//! (as hardware rasterisers do), so edge functions are exact integers: the two triangles sharing
//! an edge compute exactly opposite values, a centre is inside when its three edge functions are
//! positive or zero on an edge the top-left rule owns, and every centre on a shared edge is drawn
//! exactly once — no cracks, no double hits. Edge functions are stepped incrementally along rows:
//! a small triangle's rows are tested eight centres at a time in i32 lanes (exact where
//! `Setup::small_in_i32` holds), a wide one's covered run found from its edges' bounds.
//! Snapping moves a vertex by at most 1/512 px.

use glam::DVec2;

/// Sub-pixel steps per pixel.
const SUB: i64 = 256;
/// Largest vertex coordinate handled (pixels): keeps every product below 2⁶³.
const LIMIT_PX: f64 = (1u64 << 22) as f64;

/// Calls `visit(i, j, [λ0, λ1, λ2])` for every pixel of rows `rows` whose centre the triangle
/// covers, with screen-space barycentrics. Both windings are drawn (reflections flip them).
/// Triangles with a vertex beyond ±2²² px are skipped.
pub fn rasterize(
    v: [DVec2; 3],
    width: u32,
    rows: std::ops::Range<u32>,
    mut visit: impl FnMut(u32, u32, [f64; 3]),
) {
    if let Some(t) = Setup::new(v, 0..width, rows.clone()) {
        let inv = 1.0 / t.area();
        t.walk(rows, |i, j, e| {
            visit(i, j, [e[0] * inv, e[1] * inv, e[2] * inv])
        });
    }
}

/// A triangle ready to be walked: vertices snapped to the sub-pixel grid and ordered
/// counter-clockwise, its pixel bounds (clipped to the columns and rows it was set up for) and the
/// top-left rule's biases. Set up once, it can be walked over any band of rows.
#[derive(Clone, Copy, Debug)]
pub struct Setup {
    q: [(i64, i64); 3],
    /// Pixel bounds, inclusive.
    i0: i32,
    i1: i32,
    j0: i32,
    j1: i32,
    /// −1 where the edge does not own its ties.
    bias: [i8; 3],
    /// The vertices were reordered (clockwise input): edge values come back in input order.
    swapped: bool,
}

impl Setup {
    /// The triangle of screen positions `v` clipped to `cols` × `rows`; `None` when it is
    /// degenerate, covers no pixel centre there, or has a vertex beyond ±2²² px.
    pub fn new(
        v: [DVec2; 3],
        cols: std::ops::Range<u32>,
        rows: std::ops::Range<u32>,
    ) -> Option<Self> {
        if !v
            .iter()
            .all(|p| p.is_finite() && p.abs().max_element() < LIMIT_PX)
        {
            return None;
        }
        let snap = |p: DVec2| {
            (
                (p.x * SUB as f64).round() as i64,
                (p.y * SUB as f64).round() as i64,
            )
        };
        let mut q = [snap(v[0]), snap(v[1]), snap(v[2])];
        let area = twice_area(&q);
        if area == 0 {
            return None;
        }
        let swapped = area < 0;
        if swapped {
            q.swap(1, 2);
        }
        let (min_x, max_x) = (
            q[0].0.min(q[1].0).min(q[2].0),
            q[0].0.max(q[1].0).max(q[2].0),
        );
        let (min_y, max_y) = (
            q[0].1.min(q[1].1).min(q[2].1),
            q[0].1.max(q[1].1).max(q[2].1),
        );
        // Pixel ranges whose centres i·SUB + SUB/2 lie in the bounds.
        let first =
            |lo: i64| (lo - SUB / 2).div_euclid(SUB) + ((lo - SUB / 2).rem_euclid(SUB) != 0) as i64;
        let last = |hi: i64| (hi - SUB / 2).div_euclid(SUB);
        let i0 = first(min_x).max(cols.start as i64);
        let i1 = last(max_x).min(cols.end as i64 - 1);
        let j0 = first(min_y).max(rows.start as i64);
        let j1 = last(max_y).min(rows.end as i64 - 1);
        if i0 > i1 || j0 > j1 {
            return None;
        }
        let mut bias = [0i8; 3];
        for (k, b) in bias.iter_mut().enumerate() {
            let (a, c) = (q[(k + 1) % 3], q[(k + 2) % 3]);
            let (dx, dy) = (c.0 - a.0, c.1 - a.1);
            // Top-left rule: ties belong to edges going up, or horizontally to the right.
            let owns = dy < 0 || (dy == 0 && dx > 0);
            *b = if owns { 0 } else { -1 };
        }
        Some(Self {
            q,
            i0: i0 as i32,
            i1: i1 as i32,
            j0: j0 as i32,
            j1: j1 as i32,
            bias,
            swapped,
        })
    }

    /// Whether every edge value at the centres of the triangle's rows and of the
    /// [`LANE_WALK_COLUMNS`] columns from its first fits in an i32: with the snapped vertices'
    /// extents X × Y (sub-pixels) and C those columns, `|e| ≤ |Δx| |py − a_y| + |Δy| |px − a_x|
    /// ≤ X Y + Y (X + C SUB)`, the centres lying within the vertices' rows and within C
    /// columns of their first.
    fn small_in_i32(&self) -> bool {
        let q = &self.q;
        let extent = |f: fn(&(i64, i64)) -> i64| {
            let (a, b, c) = (f(&q[0]), f(&q[1]), f(&q[2]));
            a.max(b).max(c) - a.min(b).min(c)
        };
        let (x, y) = (extent(|p| p.0), extent(|p| p.1));
        // Both at most 2²³ · SUB (LIMIT_PX), so the product below cannot overflow an i64.
        x < (1 << 20) && y < (1 << 20) && 2 * x * y + LANE_WALK_COLUMNS * SUB * y < (1 << 30)
    }

    /// Twice the triangle's area in sub-pixel units squared: the sum of the three edge values.
    pub fn area(&self) -> f64 {
        twice_area(&self.q) as f64
    }

    /// The rows `[j0, j1]` the triangle covers (inclusive).
    pub fn rows(&self) -> (u32, u32) {
        (self.j0 as u32, self.j1 as u32)
    }

    /// Calls `visit(i, j, e)` for every covered pixel centre in `rows`, with the three edge
    /// functions there (λₖ = eₖ / [`Setup::area`], in the input vertices' order), stepped
    /// incrementally along rows.
    pub fn walk(&self, rows: std::ops::Range<u32>, mut visit: impl FnMut(u32, u32, [f64; 3])) {
        self.walk_runs(rows, |j, i, n, e, de| {
            for m in 0..n {
                let s = m as f64;
                visit(
                    i + m,
                    j,
                    [e[0] + s * de[0], e[1] + s * de[1], e[2] + s * de[2]],
                );
            }
        });
    }

    /// The covered pixel centres of `rows` as runs along rows: `visit(j, i, n, e, de)` for the
    /// `n` centres `(i, j) … (i + n − 1, j)`, with the edge functions `e` at the first and their
    /// change `de` per pixel (exact integers as f64, in the input vertices' order), so that a
    /// caller can step any affine function of them along the run.
    pub fn walk_runs(
        &self,
        rows: std::ops::Range<u32>,
        mut visit: impl FnMut(u32, u32, u32, [f64; 3], [f64; 3]),
    ) {
        let j0 = (self.j0 as i64).max(rows.start as i64);
        let j1 = (self.j1 as i64).min(rows.end as i64 - 1);
        if j0 > j1 {
            return;
        }
        let (i0, i1) = (self.i0 as i64, self.i1 as i64);
        let q = &self.q;
        let px0 = i0 * SUB + SUB / 2;
        let py0 = j0 * SUB + SUB / 2;
        let mut row_start = [0i64; 3];
        let mut step_x = [0i64; 3];
        let mut step_y = [0i64; 3];
        let bias = self.bias.map(i64::from);
        for k in 0..3 {
            // Edge k is opposite vertex k: (a, b) = (q[k+1], q[k+2]).
            let (a, b) = (q[(k + 1) % 3], q[(k + 2) % 3]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            row_start[k] = dx * (py0 - a.1) - dy * (px0 - a.0);
            step_x[k] = -dy * SUB;
            step_y[k] = dx * SUB;
        }
        let covered =
            |e: &[i64; 3]| e[0] + bias[0] >= 0 && e[1] + bias[1] >= 0 && e[2] + bias[2] >= 0;
        let in_order = |e: [i64; 3]| {
            let l = [e[0] as f64, e[1] as f64, e[2] as f64];
            if self.swapped {
                [l[0], l[2], l[1]]
            } else {
                l
            }
        };
        let de = in_order(step_x);
        if i1 - i0 < LANE_WALK_COLUMNS && self.small_in_i32() {
            // Small: the centres of a row's bounds tested eight at a time, in i32 (exact:
            // `small_in_i32`), up to four blocks of eight.
            use wide::{i32x8, CmpGt};
            let lane = i32x8::from([0, 1, 2, 3, 4, 5, 6, 7]);
            let blocks = ((i1 - i0) / 8 + 1) as usize;
            let block_steps: [[i32x8; 3]; 4] = std::array::from_fn(|b| {
                step_x.map(|sx| (lane + i32x8::splat(8 * b as i32)) * i32x8::splat(sx as i32))
            });
            let in_bounds: [i32x8; 4] = std::array::from_fn(|b| {
                i32x8::splat((i1 - i0) as i32 + 1).cmp_gt(lane + i32x8::splat(8 * b as i32))
            });
            let minus_bias = bias.map(|b| i32x8::splat(-1 - b as i32));
            for j in j0..=j1 {
                let start = row_start.map(|e| i32x8::splat(e as i32));
                let mut covered = 0u32;
                for b in 0..blocks {
                    let mut inside = in_bounds[b];
                    for k in 0..3 {
                        // e + bias ≥ 0 ⇔ e > −1 − bias.
                        inside &= (start[k] + block_steps[b][k]).cmp_gt(minus_bias[k]);
                    }
                    covered |= (inside.move_mask() as u32) << (8 * b);
                }
                if covered != 0 {
                    // The covered centres of a row are consecutive (a triangle is convex).
                    let (first, n) = (covered.trailing_zeros(), covered.count_ones());
                    debug_assert_eq!(covered >> first, ((1u64 << n) - 1) as u32);
                    let e = std::array::from_fn(|k| row_start[k] + first as i64 * step_x[k]);
                    visit(j as u32, (i0 + first as i64) as u32, n, in_order(e), de);
                }
                for k in 0..3 {
                    row_start[k] += step_y[k];
                }
            }
            return;
        }
        if i1 - i0 < SPAN_MIN_WIDTH {
            // Narrow: test every centre of the bounds.
            for j in j0..=j1 {
                let mut e = row_start;
                // The covered centres of a row are consecutive (a triangle is convex): one run.
                let mut run: Option<(i64, [i64; 3], u32)> = None;
                for i in i0..=i1 {
                    if covered(&e) {
                        match &mut run {
                            Some((_, _, n)) => *n += 1,
                            None => run = Some((i, e, 1)),
                        }
                    } else if run.is_some() {
                        break;
                    }
                    for k in 0..3 {
                        e[k] += step_x[k];
                    }
                }
                if let Some((i, e, n)) = run {
                    visit(j as u32, i as u32, n, in_order(e), de);
                }
                for k in 0..3 {
                    row_start[k] += step_y[k];
                }
            }
            return;
        }
        // Wide: each row's covered run [n0, n1] (steps from i0) from the three edges' bounds,
        // each first estimated in floating point and then settled by the exact integer test.
        let width = i1 - i0;
        for j in j0..=j1 {
            let (n0, n1) = covered_run(row_start, step_x, bias, width);
            if n0 <= n1 {
                let e: [i64; 3] = std::array::from_fn(|k| row_start[k] + n0 * step_x[k]);
                debug_assert!(covered(&e));
                debug_assert!(covered(&std::array::from_fn(
                    |k| e[k] + (n1 - n0) * step_x[k]
                )));
                visit(
                    j as u32,
                    (i0 + n0) as u32,
                    (n1 - n0 + 1) as u32,
                    in_order(e),
                    de,
                );
            }
            for k in 0..3 {
                row_start[k] += step_y[k];
            }
        }
    }
}

/// A row's covered run `[n0, n1]` (steps from its first column; empty when `n0 > n1`) of a
/// triangle whose edge functions are `row_start` there and change by `step_x` a column, within
/// `0..=width`: the three edges' bounds, each first estimated in floating point and then
/// settled by the exact integer test `e + bias + n·sx ≥ 0`.
#[inline]
fn covered_run(row_start: [i64; 3], step_x: [i64; 3], bias: [i64; 3], width: i64) -> (i64, i64) {
    let (mut n0, mut n1) = (0i64, width);
    for k in 0..3 {
        let (e, sx) = (row_start[k] + bias[k], step_x[k]);
        // Edge k holds for the steps n with e + n·sx ≥ 0.
        if sx == 0 {
            if e < 0 {
                n1 = -1;
            }
        } else {
            let holds = |n: i64| e + n * sx >= 0;
            let mut n = (-(e as f64) / sx as f64).clamp(-1.0, width as f64 + 1.0) as i64;
            if sx > 0 {
                // Smallest n that holds.
                while n > -1 && holds(n - 1) {
                    n -= 1;
                }
                while !holds(n) && n <= width {
                    n += 1;
                }
                n0 = n0.max(n);
            } else {
                // Largest n that holds.
                while n < width + 1 && holds(n + 1) {
                    n += 1;
                }
                while !holds(n) && n >= 0 {
                    n -= 1;
                }
                n1 = n1.min(n);
            }
        }
    }
    (n0, n1)
}

/// Triangles whose pixel bounds are at least this many columns wide are walked row by row over
/// their exact covered runs; narrower ones test every centre of their bounds.
const SPAN_MIN_WIDTH: i64 = 6;

/// Triangles whose pixel bounds are under this many columns wide, and whose edge values fit in
/// an i32 ([`Setup::small_in_i32`]), test their rows' centres eight lanes at a time (at most four
/// blocks: the covered lanes form one 32-bit mask).
const LANE_WALK_COLUMNS: i64 = 32;

/// Twice the signed area of the snapped triangle `q` (positive counter-clockwise).
fn twice_area(q: &[(i64, i64); 3]) -> i64 {
    (q[1].0 - q[0].0) * (q[2].1 - q[0].1) - (q[1].1 - q[0].1) * (q[2].0 - q[0].0)
}

/// Perspective-correct barycentrics from screen-space ones and the vertices' view depths.
#[inline]
pub fn perspective_correct(l: [f64; 3], depth: [f64; 3]) -> [f64; 3] {
    let w = [l[0] / depth[0], l[1] / depth[1], l[2] / depth[2]];
    let s = w[0] + w[1] + w[2];
    [w[0] / s, w[1] / s, w[2] / s]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fan and a grid of triangles with vertices on pixel centres and edges through pixel
    /// centres: every covered centre is hit exactly once.
    #[test]
    fn shared_edges_have_no_cracks_and_no_double_hits() {
        let (w, h) = (40u32, 40u32);
        let mut hits = vec![0u32; (w * h) as usize];
        // A 6 × 6 grid over [4.5, 34.5]² (vertices exactly on centres), each cell split along
        // alternating diagonals, plus jittered interior vertices shared by neighbours.
        let n = 6;
        let pt = |i: usize, j: usize| {
            let jitter = if i > 0 && i < n && j > 0 && j < n {
                DVec2::new(
                    ((i * 7 + j * 3) % 5) as f64 * 0.37,
                    ((i * 5 + j) % 3) as f64 * 0.29,
                )
            } else {
                DVec2::ZERO
            };
            DVec2::new(4.5 + 5.0 * i as f64, 4.5 + 5.0 * j as f64) + jitter
        };
        for j in 0..n {
            for i in 0..n {
                let (a, b, c, d) = (pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1));
                let tris = if (i + j) % 2 == 0 {
                    [[a, b, c], [a, c, d]]
                } else {
                    [[a, b, d], [b, c, d]]
                };
                for t in tris {
                    rasterize(t, w, 0..h, |x, y, _| hits[(y * w + x) as usize] += 1);
                }
            }
        }
        // Centres strictly inside the square: exactly one hit each.
        for y in 5..34 {
            for x in 5..34 {
                assert_eq!(hits[(y * w + x) as usize], 1, "pixel ({x}, {y})");
            }
        }
        assert!(hits.iter().all(|&k| k <= 1));
    }

    /// The run walk (wide triangles) and the bounds walk (narrow ones) cover exactly the centres
    /// the snapped edge functions and the top-left rule say, with the right edge values: checked
    /// against a brute-force test of every centre, for seeded random triangles of every size
    /// and both windings.
    #[test]
    fn runs_cover_exactly_the_centres_the_edge_functions_cover() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (w, h) = (64u32, 48u32);
        for case in 0..3000 {
            let size = [2.0, 6.0, 20.0, 90.0, 5000.0][case % 5];
            let c = DVec2::new(rng.gen_range(-10.0..74.0), rng.gen_range(-10.0..58.0));
            let v: [DVec2; 3] = std::array::from_fn(|_| {
                let p = c + DVec2::new(rng.gen_range(-size..size), rng.gen_range(-size..size));
                // Every other case on the half-pixel grid: centres exactly on edges (ties).
                if case % 2 == 0 {
                    (p * 2.0).round() / 2.0
                } else {
                    p
                }
            });
            let Some(t) = Setup::new(v, 0..w, 0..h) else {
                continue;
            };
            let mut walked = std::collections::BTreeMap::new();
            t.walk(0..h, |i, j, e| {
                assert!(
                    walked.insert((i, j), e).is_none(),
                    "case {case}: ({i}, {j}) twice"
                );
            });
            // Brute force: snapped edge functions at every centre, ties to the owning edges.
            let q = t.q;
            for j in 0..h {
                for i in 0..w {
                    let (px, py) = (i as i64 * SUB + SUB / 2, j as i64 * SUB + SUB / 2);
                    let e: [i64; 3] = std::array::from_fn(|k| {
                        let (a, b) = (q[(k + 1) % 3], q[(k + 2) % 3]);
                        (b.0 - a.0) * (py - a.1) - (b.1 - a.1) * (px - a.0)
                    });
                    let inside = (0..3).all(|k| e[k] + t.bias[k] as i64 >= 0);
                    match walked.get(&(i, j)) {
                        Some(got) => {
                            assert!(inside, "case {case}: ({i}, {j}) walked but outside");
                            let e = e.map(|x| x as f64);
                            let e = if t.swapped { [e[0], e[2], e[1]] } else { e };
                            assert_eq!(*got, e, "case {case}: ({i}, {j})");
                        }
                        None => assert!(!inside, "case {case}: ({i}, {j}) missed"),
                    }
                }
            }
        }
    }

    #[test]
    fn barycentrics_reproduce_the_point() {
        let v = [
            DVec2::new(1.0, 1.0),
            DVec2::new(9.0, 2.0),
            DVec2::new(3.0, 8.0),
        ];
        let mut n = 0;
        rasterize(v, 10, 0..10, |x, y, l| {
            let p = v[0] * l[0] + v[1] * l[1] + v[2] * l[2];
            assert!((p - DVec2::new(x as f64 + 0.5, y as f64 + 0.5)).length() < 1e-12);
            n += 1;
        });
        // Area 23: about 23 centres.
        assert!((18..=28).contains(&n), "{n}");
        // The other winding covers the same pixels.
        let mut m = 0;
        rasterize([v[0], v[2], v[1]], 10, 0..10, |_, _, _| m += 1);
        assert_eq!(n, m);
    }
}

#[cfg(test)]
mod run_tests {
    use super::covered_run;

    #[test]
    fn a_rows_covered_run_is_where_all_three_edges_hold() {
        // −5 + 2n ≥ 0 from n = 3; 7 − 2n ≥ 0 up to n = 3; an edge that always holds.
        assert_eq!(covered_run([-5, 0, 0], [2, 0, 0], [0; 3], 10), (3, 10));
        assert_eq!(covered_run([7, 0, 0], [-2, 0, 0], [0; 3], 10), (0, 3));
        assert_eq!(covered_run([-5, 7, 0], [2, -2, 0], [0; 3], 10), (3, 3));
        // The bias makes a tie hold: −6 + 2n + 0 ≥ 0 from n = 3, with bias −1 from n = 4.
        assert_eq!(covered_run([-6, 0, 0], [2, 0, 0], [-1, 0, 0], 10), (4, 10));
        // A constant edge that fails everywhere: empty.
        let (n0, n1) = covered_run([-1, 0, 0], [0, 0, 0], [0; 3], 10);
        assert!(n0 > n1);
        // Clamped to the row's columns.
        assert_eq!(covered_run([100, 0, 0], [-1, 0, 0], [0; 3], 10), (0, 10));
    }
}
