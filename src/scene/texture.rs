//! Textures and materials, sampled identically by both renderers.
//!
//! Colours are linear RGB. 8-bit images (PNG, JPEG) are sRGB-encoded and decoded to linear on load
//! (IEC 61966-2-1); EXR is linear. uv: `u` to the right, `v` up (OBJ convention), repeat wrapping;
//! bilinear filtering between texel centres `((i + ½)/w, (j + ½)/h)`.

use glam::DVec3;
use std::path::Path;
use std::sync::Arc;

/// A decoded image, linear RGB, row 0 at the top (v = 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 3]>,
}

/// sRGB transfer function, decoded.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB transfer function, encoded.
pub fn linear_to_srgb(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Texture {
    /// Loads PNG, JPEG (sRGB, decoded to linear) or EXR (linear). The message names what failed.
    pub fn load(path: &Path) -> Result<Self, String> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
        {
            return Self::load_exr(path);
        }
        let img = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open: {e}"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))?
            .decode()
            .map_err(|e| format!("cannot decode image: {e}"))?;
        let linear = matches!(img, image::DynamicImage::ImageRgb32F(_))
            || matches!(img, image::DynamicImage::ImageRgba32F(_));
        let rgb = img.to_rgb32f();
        let (width, height) = rgb.dimensions();
        if width == 0 || height == 0 {
            return Err("the image has zero size".into());
        }
        let texels = rgb
            .pixels()
            .map(|p| {
                let c = p.0;
                if linear {
                    c
                } else {
                    [
                        srgb_to_linear(c[0]),
                        srgb_to_linear(c[1]),
                        srgb_to_linear(c[2]),
                    ]
                }
            })
            .collect();
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    /// Reads the first RGB(A) layer of an OpenEXR file (linear).
    fn load_exr(path: &Path) -> Result<Self, String> {
        use exr::prelude::*;
        let image = read_first_rgba_layer_from_file(
            path,
            |res, _| {
                let (w, h) = (res.width(), res.height());
                (w, h, vec![[0f32; 3]; w * h])
            },
            |(w, _, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * *w + pos.x()] = [r, g, b];
            },
        )
        .map_err(|e| format!("cannot decode EXR: {e}"))?;
        let (w, h, texels) = image.layer_data.channel_data.pixels;
        if w == 0 || h == 0 {
            return Err("the image has zero size".into());
        }
        Ok(Self {
            width: w as u32,
            height: h as u32,
            texels,
        })
    }

    /// Bilinear sample at `uv` (repeat wrapping, v up); texel (i, j) is centred at
    /// `u = (i + ½)/w`, `v = 1 − (j + ½)/h`.
    pub fn sample(&self, u: f64, v: f64) -> DVec3 {
        self.bilinear(u, v, false)
    }

    /// [`Texture::sample`] for a latitude–longitude map: u wraps (the seam), v clamps (the poles
    /// are not neighbours of each other).
    pub fn sample_lat_long(&self, u: f64, v: f64) -> DVec3 {
        self.bilinear(u, v, true)
    }

    fn bilinear(&self, u: f64, v: f64, clamp_rows: bool) -> DVec3 {
        let x = u * self.width as f64 - 0.5;
        let mut y = (1.0 - v) * self.height as f64 - 0.5;
        if clamp_rows {
            y = y.clamp(0.0, (self.height - 1) as f64);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        // Wrapped once per axis (the neighbour is the next index, or 0 past the end).
        let wrap = |i: f64, n: u32| {
            let i = (i as i64).rem_euclid(n as i64) as usize;
            (i, if i + 1 == n as usize { 0 } else { i + 1 })
        };
        let ((i0, i1), (j0, j1)) = (wrap(x0, self.width), wrap(y0, self.height));
        let w = self.width as usize;
        let t = |i: usize, j: usize| {
            let c = self.texels[j * w + i];
            DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)
        };
        let top = t(i0, j0).lerp(t(i1, j0), fx);
        let bottom = t(i0, j1).lerp(t(i1, j1), fx);
        top.lerp(bottom, fy)
    }
}

/// What colours a surface: a base colour, optionally modulated by an image or a checkerboard and a
/// baked lightmap (both looked up at the surface's uv).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub color: DVec3,
    pub pattern: Pattern,
    pub lightmap: Option<Arc<Texture>>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Pattern {
    Plain,
    Image(Arc<Texture>),
    /// `cells × cells` squares over the unit uv square, alternating the two colours.
    Checker {
        colors: [DVec3; 2],
        cells: u32,
    },
}

impl Material {
    pub fn plain(color: DVec3) -> Self {
        Self {
            color,
            pattern: Pattern::Plain,
            lightmap: None,
        }
    }

    /// Whether the colour varies over the surface (needs uv).
    pub fn is_textured(&self) -> bool {
        !matches!(self.pattern, Pattern::Plain) || self.lightmap.is_some()
    }

    /// The albedo at `uv`.
    pub fn albedo(&self, u: f64, v: f64) -> DVec3 {
        let base = match &self.pattern {
            Pattern::Plain => self.color,
            Pattern::Image(t) => self.color * t.sample(u, v),
            Pattern::Checker { colors, cells } => {
                let n = *cells as f64;
                let parity = ((u * n).floor() as i64 + (v * n).floor() as i64).rem_euclid(2);
                self.color * colors[parity as usize]
            }
        };
        match &self.lightmap {
            Some(l) => base * l.sample(u, v),
            None => base,
        }
    }
}

/// What the mirror shows where it reflects no object.
#[derive(Clone, Debug, PartialEq)]
pub enum Environment {
    Color(DVec3),
    /// Latitude–longitude map, z up: `u = atan2(d_y, d_x)/2π + ½`, `v = 1 − acos(d_z)/π`.
    Map(Arc<Texture>),
}

impl Environment {
    /// The radiance seen along the unit direction `d` (world frame).
    pub fn radiance(&self, d: DVec3) -> DVec3 {
        match self {
            Self::Color(c) => *c,
            Self::Map(t) => {
                let u = d.y.atan2(d.x) / std::f64::consts::TAU + 0.5;
                let v = 1.0 - d.z.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
                t.sample_lat_long(u, v)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_hits_texel_centres_and_wraps() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],
        };
        assert_eq!(t.sample(0.25, 0.5).x, 0.0);
        assert_eq!(t.sample(0.75, 0.5).x, 1.0);
        assert!((t.sample(0.5, 0.5).x - 0.5).abs() < 1e-12);
        // Wrapping: u = 0 is halfway between the last and the first texel.
        assert!((t.sample(0.0, 0.5).x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn latitude_longitude_sampling_clamps_at_the_poles() {
        // Rows 0 (v = 1, north) = 0 and 1 (south) = 1: beyond the first and last row centres the
        // value is that row's, never a blend with the other pole.
        let t = Texture {
            width: 1,
            height: 2,
            texels: vec![[0.0; 3], [1.0; 3]],
        };
        assert_eq!(t.sample_lat_long(0.3, 1.0).x, 0.0);
        assert_eq!(t.sample_lat_long(0.3, 0.0).x, 1.0);
        assert!((t.sample_lat_long(0.3, 0.5).x - 0.5).abs() < 1e-12);
        // The plain sampler repeats: at the north pole it blends in the south row.
        assert!((t.sample(0.3, 1.0).x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn srgb_round_trip() {
        for i in 0..=20 {
            let c = i as f64 / 20.0;
            let back = srgb_to_linear(linear_to_srgb(c) as f32) as f64;
            assert!((back - c).abs() < 1e-6);
        }
    }
}
