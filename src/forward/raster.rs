//! A software triangle rasteriser with the top-left fill rule and a visibility buffer.
//!
//! Pixel centres are at `(i + ½, j + ½)`. A centre is inside a triangle when its three edge
//! functions are positive, or zero on an edge that the top-left rule owns; each edge function is
//! evaluated from the edge's lexicographically smaller endpoint, so the two triangles sharing an
//! edge compute exactly opposite values and every centre on a shared edge is drawn exactly once:
//! no cracks, no double hits.

use glam::DVec2;

/// Edge function `E(a, b, p) = (b − a) × (p − a)`, evaluated from the smaller endpoint so that
/// `E(a, b, p) = −E(b, a, p)` exactly; the flag tells whether the edge owns ties (top-left rule).
#[inline(always)]
fn edge(a: DVec2, b: DVec2, p: DVec2) -> (f64, bool) {
    let swapped = (b.x, b.y) < (a.x, a.y);
    let (lo, hi) = if swapped { (b, a) } else { (a, b) };
    let e = (hi.x - lo.x) * (p.y - lo.y) - (hi.y - lo.y) * (p.x - lo.x);
    let e = if swapped { -e } else { e };
    let d = b - a;
    (e, d.y < 0.0 || (d.y == 0.0 && d.x > 0.0))
}

/// Calls `visit(i, j, [λ0, λ1, λ2])` for every pixel of rows `rows` whose centre the triangle
/// covers, with screen-space barycentrics. Both windings are drawn (reflections flip them).
pub fn rasterize(
    v: [DVec2; 3],
    width: u32,
    rows: std::ops::Range<u32>,
    mut visit: impl FnMut(u32, u32, [f64; 3]),
) {
    if !v.iter().all(|p| p.is_finite()) {
        return;
    }
    let (e, _) = edge(v[0], v[1], v[2]);
    let v = if e < 0.0 { [v[0], v[2], v[1]] } else { v };
    let swapped = e < 0.0;
    let area = e.abs();
    if area == 0.0 {
        return;
    }
    let min = v[0].min(v[1]).min(v[2]);
    let max = v[0].max(v[1]).max(v[2]);
    let i0 = (min.x - 0.5).ceil().max(0.0) as i64;
    let i1 = ((max.x - 0.5).floor() as i64).min(width as i64 - 1);
    let j0 = ((min.y - 0.5).ceil() as i64).max(rows.start as i64);
    let j1 = ((max.y - 0.5).floor() as i64).min(rows.end as i64 - 1);
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
            let (w0, t0) = edge(v[1], v[2], p);
            let (w1, t1) = edge(v[2], v[0], p);
            let (w2, t2) = edge(v[0], v[1], p);
            let inside = |w: f64, t: bool| w > 0.0 || (w == 0.0 && t);
            if inside(w0, t0) && inside(w1, t1) && inside(w2, t2) {
                let l = [w0 / area, w1 / area, w2 / area];
                let l = if swapped { [l[0], l[2], l[1]] } else { l };
                visit(i as u32, j as u32, l);
            }
        }
    }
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
