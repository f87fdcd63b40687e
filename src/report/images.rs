//! Error images: heatmaps of a per-pixel error with a colour scale, the coverage map, and the
//! side-by-side difference of two frames.

use crate::frame::Frame;
use image::{Rgb, RgbImage};

/// Viridis control points (matplotlib's, 9 stops), linear in between.
const VIRIDIS: [[f64; 3]; 9] = [
    [0.267, 0.005, 0.329],
    [0.283, 0.141, 0.458],
    [0.254, 0.265, 0.530],
    [0.207, 0.372, 0.553],
    [0.164, 0.471, 0.558],
    [0.128, 0.567, 0.551],
    [0.135, 0.659, 0.518],
    [0.267, 0.749, 0.441],
    [0.993, 0.906, 0.144],
];

/// The colour of `t ∈ [0, 1]` on the scale.
pub fn viridis(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - i as f64;
    let c = |k: usize| VIRIDIS[i][k] * (1.0 - f) + VIRIDIS[i + 1][k] * f;
    [0, 1, 2].map(|k| (c(k) * 255.0).round() as u8)
}

/// A heatmap of `values` (NaN → dark grey) on `[0, scale_max]`.
pub fn heatmap(width: u32, height: u32, values: &[f64], scale_max: f64) -> RgbImage {
    RgbImage::from_fn(width, height, |x, y| {
        let v = values[(y * width + x) as usize];
        if v.is_finite() {
            Rgb(viridis(v / scale_max.max(1e-300)))
        } else {
            Rgb([40, 40, 40])
        }
    })
}

/// Coverage errors: cracks red, spurious blue, object mismatch yellow, colour only (geometry
/// agrees) magenta for shading and cyan for the single-bounce rule, correct mirror pixels grey,
/// elsewhere black.
pub fn coverage_map(width: u32, height: u32, coverage: &[u8], mirror: &[bool]) -> RgbImage {
    RgbImage::from_fn(width, height, |x, y| {
        let k = (y * width + x) as usize;
        Rgb(match (coverage[k], mirror[k]) {
            (1, _) => [230, 40, 40],
            (2, _) => [40, 90, 230],
            (3, _) => [240, 200, 30],
            (4, _) => [220, 60, 220],
            (5, _) => [40, 220, 230],
            (_, true) => [110, 110, 110],
            _ => [0, 0, 0],
        })
    })
}

/// |a − b| per pixel (sRGB), amplified ×4.
pub fn difference(a: &Frame, b: &Frame) -> RgbImage {
    let (ia, ib) = (a.rgb8(), b.rgb8());
    RgbImage::from_fn(a.width, a.height, |x, y| {
        let (p, q) = (ia.get_pixel(x, y).0, ib.get_pixel(x, y).0);
        Rgb([0, 1, 2].map(|c| ((p[c] as i32 - q[c] as i32).unsigned_abs() * 4).min(255) as u8))
    })
}

/// Images side by side with a gap.
pub fn side_by_side(images: &[&RgbImage]) -> RgbImage {
    let gap = 4;
    let w: u32 = images.iter().map(|i| i.width()).sum::<u32>() + gap * (images.len() as u32 - 1);
    let h = images.iter().map(|i| i.height()).max().unwrap_or(0);
    let mut out = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let mut x0 = 0;
    for img in images {
        image::imageops::overlay(&mut out, *img, x0 as i64, 0);
        x0 += img.width() + gap;
    }
    out
}
