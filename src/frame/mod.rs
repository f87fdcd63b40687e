//! [`Frame`]: what both renderers produce, per pixel, so that [`crate::compare`] never knows who
//! made which: linear RGB, the mirror mask, the object seen, the scene point seen (source point
//! P) and, in mirror pixels, the reflection point R on the mirror; plus per-stage timings and
//! counters.
//!
//! Pixel `(i, j)` is `index = j · width + i`, row 0 at the top. Object ids are the scene's object
//! index + 1 (particles: `objects.len() + 1`); 0 is none. Points are world coordinates (scene
//! units); NaN where there is none.

use crate::files::write_atomically;
use crate::scene::texture::linear_to_srgb;
use glam::DVec3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

mod stats;
pub use stats::{
    ForwardCounters, ForwardStats, ForwardTimings, FrameStats, GpuCounters, RefineCounters,
    TraceCounters, TraceStats, TraceTimings,
};

/// Which per-pixel outputs a [`Frame`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outputs {
    /// RGB and every attribute (mask, object id, source point, reflection point, predicted
    /// error): what the comparison and the reports read.
    All,
    /// RGB only (the attribute vectors stay empty): what an interactive loop displays. The
    /// forward renderer shades it in f32 (`forward::realtime`).
    Rgb,
}

/// One rendered frame with its per-pixel attributes.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub outputs: Outputs,
    /// Linear RGB.
    pub rgb: Vec<[f32; 3]>,
    /// The camera sees the mirror's reflective face here.
    pub mirror: Vec<bool>,
    /// Object seen (directly, or in the mirror where `mirror` is set); 0 = none.
    pub object: Vec<u32>,
    /// Scene point seen; NaN where none (environment).
    pub source: Vec<DVec3>,
    /// Point of the mirror at this pixel (mirror pixels only; NaN elsewhere).
    pub reflection: Vec<DVec3>,
    /// The numerical error the solver's condition estimate predicts for the image position of
    /// what this pixel reflects (px; the worst of the reflected triangle's vertices,
    /// [`crate::reflect::condition`]); NaN where no solver was involved (direct view,
    /// environment, the ray-traced reference).
    pub predicted_error_px: Vec<f32>,
    /// What the renderer measured ([`FrameStats`]).
    pub stats: FrameStats,
    /// The camera the frame was rendered from (written into `frame.json`, read back by
    /// `render --camera-from`).
    pub camera: Option<crate::scene::Camera>,
}

pub const NONE: DVec3 = DVec3::splat(f64::NAN);

/// What a renderer decided for one pixel.
#[derive(Clone, Copy, Debug)]
pub struct PixelSample {
    pub rgb: DVec3,
    pub mirror: bool,
    pub object: u32,
    pub source: DVec3,
    pub reflection: DVec3,
    /// See [`Frame::predicted_error_px`].
    pub predicted_error_px: f32,
}

impl Frame {
    /// A frame with every output ([`Outputs::All`]).
    pub fn new(width: u32, height: u32) -> Self {
        Self::with_outputs(width, height, Outputs::All)
    }

    /// A frame holding `outputs`; with [`Outputs::Rgb`] the attribute vectors are empty.
    pub fn with_outputs(width: u32, height: u32, outputs: Outputs) -> Self {
        let n = (width as usize) * (height as usize);
        let m = if outputs == Outputs::All { n } else { 0 };
        Self {
            width,
            height,
            outputs,
            rgb: vec![[0.0; 3]; n],
            mirror: vec![false; m],
            object: vec![0; m],
            source: vec![NONE; m],
            reflection: vec![NONE; m],
            predicted_error_px: vec![f32::NAN; m],
            stats: FrameStats::None,
            camera: None,
        }
    }

    /// Stores a pixel's sample at index `k`.
    pub fn set(&mut self, k: usize, s: &PixelSample) {
        self.rgb[k] = [s.rgb.x as f32, s.rgb.y as f32, s.rgb.z as f32];
        self.mirror[k] = s.mirror;
        self.object[k] = s.object;
        self.source[k] = s.source;
        self.reflection[k] = s.reflection;
        self.predicted_error_px[k] = s.predicted_error_px;
    }

    /// Fills every pixel from `f(i, j)` in parallel over rows, writing straight into the buffers;
    /// returns the sum of the per-pixel values `f` also gives (ray counts and the like). The
    /// frame must hold [`Outputs::All`].
    pub fn fill<T: Send + std::iter::Sum<T>>(
        &mut self,
        f: impl Fn(usize, usize) -> (PixelSample, T) + Sync,
    ) -> T {
        assert_eq!(self.outputs, Outputs::All, "Frame::fill needs every output");
        let w = self.width as usize;
        // One row an item, through `map_spinning` (so that inside a forward frame's thread team
        // the team's threads take part).
        let rows: Vec<_> = self
            .rgb
            .chunks_mut(w)
            .zip(self.mirror.chunks_mut(w))
            .zip(self.object.chunks_mut(w))
            .zip(self.source.chunks_mut(w))
            .zip(self.reflection.chunks_mut(w))
            .zip(self.predicted_error_px.chunks_mut(w))
            .enumerate()
            .collect();
        crate::parallel::map_spinning(
            rows,
            || (),
            |_, (j, (((((rgb, mirror), object), source), reflection), error))| {
                (0..w)
                    .map(|i| {
                        let (p, t) = f(i, j);
                        rgb[i] = [p.rgb.x as f32, p.rgb.y as f32, p.rgb.z as f32];
                        mirror[i] = p.mirror;
                        object[i] = p.object;
                        source[i] = p.source;
                        reflection[i] = p.reflection;
                        error[i] = p.predicted_error_px;
                        t
                    })
                    .sum::<T>()
            },
        )
        .into_iter()
        .sum()
    }

    pub fn len(&self) -> usize {
        self.rgb.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rgb.is_empty()
    }

    pub fn mirror_pixels(&self) -> usize {
        self.mirror.iter().filter(|&&m| m).count()
    }

    /// The RGB image as 8-bit sRGB.
    pub fn rgb8(&self) -> image::RgbImage {
        use rayon::prelude::*;
        let mut img = image::RgbImage::new(self.width, self.height);
        let row = 3 * self.width as usize;
        img.as_mut()
            .par_chunks_mut(row.max(3))
            .zip(self.rgb.par_chunks(self.width.max(1) as usize))
            .for_each(|(out, rgb)| {
                for (px, c) in out.chunks_exact_mut(3).zip(rgb) {
                    for k in 0..3 {
                        px[k] = srgb8(c[k]);
                    }
                }
            });
        img
    }

    /// Writes `rgb.png`, `rgb.exr`, `mirror_mask.png`, `object_id.png` (false colour),
    /// `object_id.exr` (R: object id, G: mirror mask, exact as f32),
    /// `source_point.exr` and `reflection_point.exr` (xyz in the RGB channels, NaN where none),
    /// `predicted_error_px.exr` (R: the predicted image error in px, G: 1 where it exceeds
    /// [`crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX`]; only when a solver made the
    /// frame) and `frame.json` (timings, counters) into `dir`, each atomically. A frame of
    /// [`Outputs::Rgb`] writes `rgb.png`, `rgb.exr` and `frame.json` only.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        write_png(&dir.join("rgb.png"), &self.rgb8())?;
        if self.outputs == Outputs::Rgb {
            write_exr(&dir.join("rgb.exr"), self.width, self.height, &self.rgb)?;
            return self.write_meta(dir);
        }
        let mask = image::RgbImage::from_fn(self.width, self.height, |x, y| {
            let m = self.mirror[(y * self.width + x) as usize];
            image::Rgb([if m { 255 } else { 0 }; 3])
        });
        write_png(&dir.join("mirror_mask.png"), &mask)?;
        let ids = image::RgbImage::from_fn(self.width, self.height, |x, y| {
            image::Rgb(id_colour(self.object[(y * self.width + x) as usize]))
        });
        write_png(&dir.join("object_id.png"), &ids)?;
        let ids: Vec<[f32; 3]> = self
            .object
            .iter()
            .zip(&self.mirror)
            .map(|(&o, &m)| [o as f32, m as u8 as f32, 0.0])
            .collect();
        write_exr(&dir.join("object_id.exr"), self.width, self.height, &ids)?;
        let rgb: Vec<[f32; 3]> = self.rgb.clone();
        write_exr(&dir.join("rgb.exr"), self.width, self.height, &rgb)?;
        let f = |v: &[DVec3]| -> Vec<[f32; 3]> {
            v.iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect()
        };
        write_exr(
            &dir.join("source_point.exr"),
            self.width,
            self.height,
            &f(&self.source),
        )?;
        write_exr(
            &dir.join("reflection_point.exr"),
            self.width,
            self.height,
            &f(&self.reflection),
        )?;
        if self.predicted_error_px.iter().any(|e| e.is_finite()) {
            let limit = crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX as f32;
            let e: Vec<[f32; 3]> = self
                .predicted_error_px
                .iter()
                .map(|&e| [e, if e > limit { 1.0 } else { 0.0 }, 0.0])
                .collect();
            write_exr(
                &dir.join("predicted_error_px.exr"),
                self.width,
                self.height,
                &e,
            )?;
        }
        self.write_meta(dir)
    }

    /// `frame.json`: size, outputs, mirror pixels, timings and counters.
    fn write_meta(&self, dir: &Path) -> std::io::Result<()> {
        #[derive(Serialize)]
        struct Meta {
            width: u32,
            height: u32,
            outputs: Outputs,
            /// Not kept by an RGB-only frame (it has no mask).
            #[serde(skip_serializing_if = "Option::is_none")]
            mirror_pixels: Option<usize>,
            timings_s: BTreeMap<&'static str, f64>,
            counters: BTreeMap<&'static str, u64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            camera: Option<crate::scene::Camera>,
        }
        let meta = Meta {
            width: self.width,
            height: self.height,
            outputs: self.outputs,
            mirror_pixels: (self.outputs == Outputs::All).then(|| self.mirror_pixels()),
            timings_s: self.stats.timings(),
            counters: self.stats.counters(),
            camera: self.camera,
        };
        let json = serde_json::to_vec_pretty(&meta).map_err(std::io::Error::other)?;
        write_atomically(&dir.join("frame.json"), &json)
    }
}

/// A distinct colour per object id (0 = black).
pub fn id_colour(id: u32) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let h = id.wrapping_mul(2_654_435_761);
    [
        (h >> 24) as u8 | 64,
        (h >> 16) as u8 | 64,
        (h >> 8) as u8 | 64,
    ]
}

/// Encodes a PNG in memory and writes it atomically.
pub fn write_png(path: &Path, img: &image::RgbImage) -> std::io::Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)
        .map_err(std::io::Error::other)?;
    write_atomically(path, buf.get_ref())
}

/// Writes a 32-bit float RGB OpenEXR atomically.
pub fn write_exr(path: &Path, w: u32, h: u32, px: &[[f32; 3]]) -> std::io::Result<()> {
    use exr::prelude::*;
    let mut buf = std::io::Cursor::new(Vec::new());
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let c = px[p.y() * w as usize + p.x()];
        (c[0], c[1], c[2])
    });
    Image::from_channels((w as usize, h as usize), channels)
        .write()
        .non_parallel()
        .to_buffered(&mut buf)
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    write_atomically(path, buf.get_ref())
}

/// `round(255 · sRGB(x))` for linear `x` (clamped to [0, 1]; NaN → 0), exactly as
/// [`linear_to_srgb`] gives it: the number of the 255 linear values where the result steps up
/// (found once, by bisection over the f32 bit patterns: the encoding is monotonic) that are
/// ≤ x, counted from a table of that count at `x = b / 4096` (a lower bound; a bucket holds at
/// most a few steps, near 0).
pub fn srgb8(x: f32) -> u8 {
    const BUCKETS: usize = 4096;
    struct Table {
        steps: [f32; 255],
        start: [u8; BUCKETS + 1],
    }
    static TABLE: std::sync::OnceLock<Table> = std::sync::OnceLock::new();
    let t = TABLE.get_or_init(|| {
        let level = |x: f32| (linear_to_srgb(x as f64) * 255.0).round() as u8;
        let steps: [f32; 255] = std::array::from_fn(|k| {
            let want = k as u8 + 1;
            // Non-negative f32s are ordered as their bits: the first one of level ≥ want.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if level(f32::from_bits(mid)) >= want {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            f32::from_bits(lo)
        });
        let start = std::array::from_fn(|b| {
            let x = b as f32 / BUCKETS as f32;
            steps.partition_point(|&s| s <= x) as u8
        });
        Table { steps, start }
    });
    let x = x.clamp(0.0, 1.0);
    // x · 4096 is exact in f32, so the bucket's lower end is ≤ x (NaN → bucket 0, level 0).
    let mut k = t.start[(x * BUCKETS as f32) as usize] as usize;
    while k < 255 && t.steps[k] <= x {
        k += 1;
    }
    k as u8
}

#[cfg(test)]
mod srgb_tests {
    use super::*;

    #[test]
    fn srgb8_equals_the_formula() {
        let exact = |x: f32| (linear_to_srgb(x as f64) * 255.0).round() as u8;
        let mut x = 1e-9f32;
        while x < 1.5 {
            for v in [
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits() - 1),
            ] {
                assert_eq!(srgb8(v), exact(v), "{v}");
            }
            x *= 1.0007;
        }
        for v in [
            0.0,
            -0.0,
            -1.0,
            1.0,
            2.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(srgb8(v), exact(v), "{v}");
        }
        // Every step exactly.
        for k in 0..=1_000_000u32 {
            let v = k as f32 / 1e6;
            assert_eq!(srgb8(v), exact(v), "{v}");
        }
    }
}
