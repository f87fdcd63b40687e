//! Textures and materials, sampled identically by both renderers.
//!
//! Colours are linear RGB. 8-bit images (PNG, JPEG) are sRGB-encoded and decoded to linear on load
//! (IEC 61966-2-1); EXR is linear. uv: `u` to the right, `v` up (OBJ convention), repeat wrapping;
//! bilinear filtering between texel centres `((i + ½)/w, (j + ½)/h)`.

use glam::{DVec3, Vec3A};
use std::path::Path;
use std::sync::Arc;
use wide::{f32x8, i32x8, CmpEq};

/// A decoded image, linear RGB, row 0 at the top (v = 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// The texels as three planes R, G, B (every sampler reads them; 12 bytes a texel), padded
    /// for the repeat wrap: `height + 2` rows of `width + PAD_COLUMNS` values, texel `(i mod w, j mod h)` for
    /// `i ∈ [−PAD_LEFT, w + PAD_COLUMNS − PAD_LEFT)`, `j ∈ [−1, h]` at padded column
    /// `i + PAD_LEFT` and row `j + 1`, so that every upper-left tap (`i, j ≥ −1`) is in the
    /// planes unwrapped, its right and lower neighbours are the next column and row, and eight
    /// consecutive texels can be loaded from three columns left of it.
    planes: [Vec<f32>; 3],
    /// `width` and `height` as f32 (the eight-lane sampler's scales).
    size_f32: (f32, f32),
}

/// Columns in [`Texture`]'s padded planes beyond the texture's own.
const PAD_COLUMNS: usize = 8;
/// Of those, the columns left of column 0.
const PAD_LEFT: usize = 4;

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

/// The most texels an image asset may have (2³⁰), whatever the budget: checked from its header
/// before it is decoded, as the budget is ([`Texture::load`]).
pub const MAX_TEXELS: u64 = 1 << 30;

/// Peak bytes a texel holds while an EXR loads: its decoded layer (12) and the planes (12),
/// rounded up. Any other image: [`load_bytes_per_texel`].
pub const EXR_LOAD_BYTES_PER_TEXEL: u64 = 25;

/// Peak bytes a texel holds while an image of `color` loads (`Texture::from_image`): the
/// decoded buffer, its conversion (3 bytes to 8-bit RGB, 12 to f32 RGB, none for f32 RGB(A))
/// and the planes (12), plus one.
pub fn load_bytes_per_texel(color: image::ColorType) -> u64 {
    use image::ColorType as C;
    let conversion = match color {
        C::Rgb32F | C::Rgba32F => 0,
        C::L8 | C::La8 | C::Rgb8 | C::Rgba8 => 3,
        _ => 12,
    };
    color.bytes_per_pixel() as u64 + conversion + 12 + 1
}

impl Texture {
    /// A texture of `width × height` linear RGB texels, row 0 at the top.
    pub fn new(width: u32, height: u32, texels: Vec<[f32; 3]>) -> Self {
        assert_eq!(
            texels.len(),
            width as usize * height as usize,
            "texel count"
        );
        let w = width as usize;
        Self::from_fn(width, height, |i, j| texels[j * w + i])
    }

    /// A texture of `width × height` linear RGB texels, texel `(i, j)` (row `j` from the top)
    /// given by `texel`: the planes filled directly, no copy of the image kept.
    pub fn from_fn(width: u32, height: u32, texel: impl Fn(usize, usize) -> [f32; 3]) -> Self {
        let (w, h) = (width as usize, height as usize);
        // Padded column i and row j hold texel (i − PAD_LEFT, j − 1), wrapped.
        let wrapped = |i: usize, pad: usize, n: usize| (i + n * pad - pad) % n;
        let planes = std::array::from_fn(|c| {
            (0..h + 2)
                .flat_map(|j| {
                    (0..w + PAD_COLUMNS).map(move |i| (wrapped(i, PAD_LEFT, w), wrapped(j, 1, h)))
                })
                .map(|(i, j)| texel(i, j)[c])
                .collect()
        });
        Self {
            width,
            height,
            planes,
            size_f32: (width as f32, height as f32),
        }
    }

    /// Texel `(i, j)` (column, row from the top; in range).
    #[inline]
    pub fn texel(&self, i: usize, j: usize) -> [f32; 3] {
        let k = (j + 1) * self.stride() + i + PAD_LEFT;
        [self.planes[0][k], self.planes[1][k], self.planes[2][k]]
    }

    /// What the texture holds (bytes): its padded planes.
    pub fn bytes(&self) -> u64 {
        self.planes.iter().map(|p| 4 * p.len() as u64).sum()
    }

    /// Every texel, row by row from the top.
    pub fn texels(&self) -> Vec<[f32; 3]> {
        let (w, h) = (self.width as usize, self.height as usize);
        (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| self.texel(i, j))
            .collect()
    }

    /// Loads PNG, JPEG (sRGB, decoded to linear) or EXR (linear). The message names what failed.
    /// The image's size and type are read from its header before anything is decoded, and
    /// refused where loading it would hold more than the memory budget
    /// ([`load_bytes_per_texel`], [`crate::budget`]) or it has more than [`MAX_TEXELS`]; an
    /// EXR's texels must be finite and non-negative.
    pub fn load(path: &Path) -> Result<Self, String> {
        let exr = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let check = |w: u64, h: u64, per: u64| {
            let texels = w.saturating_mul(h);
            let need = texels.saturating_mul(per);
            let budget = crate::budget::budget();
            if texels > MAX_TEXELS {
                Err(format!(
                    "the image is {w} × {h} = {texels} texels, above the limit of {MAX_TEXELS}"
                ))
            } else if need > budget {
                Err(format!(
                    "the image is {w} × {h} = {texels} texels: loading it would hold about {}, above the memory budget of {}: use a smaller image, or raise the budget with --max-memory <GiB>",
                    crate::budget::size(need),
                    crate::budget::size(budget)
                ))
            } else {
                Ok(())
            }
        };
        if exr {
            let meta = exr::meta::MetaData::read_from_file(path, false)
                .map_err(|e| format!("cannot decode EXR: {e}"))?;
            for header in &meta.headers {
                let size = header.layer_size;
                check(
                    size.width() as u64,
                    size.height() as u64,
                    EXR_LOAD_BYTES_PER_TEXEL,
                )?;
            }
            return Self::load_exr(path);
        }
        let open = || {
            image::ImageReader::open(path)
                .map_err(|e| format!("cannot open: {e}"))?
                .with_guessed_format()
                .map_err(|e| format!("cannot read: {e}"))
        };
        let decoder = open()?
            .into_decoder()
            .map_err(|e| format!("cannot decode image: {e}"))?;
        let ((w, h), color) = (
            image::ImageDecoder::dimensions(&decoder),
            image::ImageDecoder::color_type(&decoder),
        );
        drop(decoder);
        check(w as u64, h as u64, load_bytes_per_texel(color))?;
        let img = open()?
            .decode()
            .map_err(|e| format!("cannot decode image: {e}"))?;
        Self::from_image(img)
    }

    /// A decoded image as a texture: float images as they are (linear), 8-bit ones through
    /// a table of their 256 sRGB codes, others converted to f32 first (sRGB).
    fn from_image(img: image::DynamicImage) -> Result<Self, String> {
        use image::DynamicImage as D;
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err("the image has zero size".into());
        }
        let w = width as usize;
        Ok(match img {
            D::ImageRgb32F(b) => {
                Self::from_fn(width, height, |i, j| b.get_pixel(i as u32, j as u32).0)
            }
            D::ImageRgba32F(b) => Self::from_fn(width, height, |i, j| {
                let c = b.get_pixel(i as u32, j as u32).0;
                [c[0], c[1], c[2]]
            }),
            D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
                let table: Vec<f32> = (0..256).map(|c| srgb_to_linear(c as f32 / 255.0)).collect();
                let rgb = img.to_rgb8();
                drop(img);
                let raw = rgb.as_raw();
                Self::from_fn(width, height, |i, j| {
                    let k = 3 * (j * w + i);
                    [0, 1, 2].map(|c| table[raw[k + c] as usize])
                })
            }
            other => {
                let rgb = other.to_rgb32f();
                drop(other);
                Self::from_fn(width, height, |i, j| {
                    rgb.get_pixel(i as u32, j as u32).0.map(srgb_to_linear)
                })
            }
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
        // Radiance and albedo are finite and non-negative (a NaN texel rendered black).
        if let Some(k) = texels
            .iter()
            .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
        {
            return Err(format!(
                "texel ({}, {}) is {:?}: texels must be finite and ≥ 0",
                k % w,
                k / w,
                texels[k]
            ));
        }
        Ok(Self::from_fn(w as u32, h as u32, |i, j| texels[j * w + i]))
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
        let t = |i: usize, j: usize| {
            let c = self.texel(i, j);
            DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)
        };
        let top = t(i0, j0).lerp(t(i1, j0), fx);
        let bottom = t(i0, j1).lerp(t(i1, j1), fx);
        top.lerp(bottom, fy)
    }

    /// [`Texture::sample_f32`] of eight uv pairs (lanes) at once, as three channel vectors
    /// (R, G, B): the coordinates, weights and wrapped texel indices computed eight wide, the
    /// four taps of each channel loaded (permuted out of the eight texels of the lanes' shared
    /// footprint where they fit in one, gathered from the channel's padded plane otherwise),
    /// and blended eight wide with weights shared by the three channels.
    #[inline]
    pub fn sample_x8(&self, u: f32x8, v: f32x8) -> [f32x8; 3] {
        let ((fx, fy), [i0, j0]) = self.tap_coordinates(u, v);
        let w = bilinear_weights(fx, fy);
        self.footprint_taps(i0, j0)
            .unwrap_or_else(|| self.gathered_taps(i0, j0))
            .map(|[t00, t01, t10, t11]| {
                t11.mul_add(w[3], t10.mul_add(w[2], t01.mul_add(w[1], t00 * w[0])))
            })
    }

    /// The bilinear weights (fx, fy) and the padded column and row of the upper-left tap of
    /// eight uv pairs, as [`Texture::sample_f32`] computes them (the same texel: the padding
    /// holds the wrap); the other taps are the next column and row of the padded planes.
    #[inline]
    fn tap_coordinates(&self, u: f32x8, v: f32x8) -> ((f32x8, f32x8), [i32x8; 2]) {
        let (w, h) = self.size_f32;
        let x = (u - u.floor()) * w - 0.5;
        let t = f32x8::ONE - v;
        let y = (t - t.floor()) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        // As in `sample_f32`: ⌊x⌋ ∈ [−1, w − 1] (and ⌊y⌋), −1 standing for the last texel,
        // which the padding holds; clamped there (NaN: the first padded column and row).
        let padded = |i: f32x8, pad: usize, n: u32| {
            let i = i.fast_trunc_int() + i32x8::splat(pad as i32);
            i.max(i32x8::splat(pad as i32 - 1))
                .min(i32x8::splat((n as usize + pad - 1) as i32))
        };
        (
            (x - x0, y - y0),
            [padded(x0, PAD_LEFT, self.width), padded(y0, 1, self.height)],
        )
    }

    /// Row stride of the padded planes.
    #[inline]
    fn stride(&self) -> usize {
        self.width as usize + PAD_COLUMNS
    }

    /// The four bilinear taps (t₀₀, t₀₁, t₁₀, t₁₁) of each channel for upper-left taps at
    /// padded columns `i0` and rows `j0`, gathered lane by lane.
    #[inline]
    fn gathered_taps(&self, i0: i32x8, j0: i32x8) -> [[f32x8; 4]; 3] {
        let stride = i32x8::splat(self.stride() as i32);
        let k00 = j0 * stride + i0;
        let k10 = k00 + stride;
        let taps = [k00, k00 + i32x8::ONE, k10, k10 + i32x8::ONE];
        std::array::from_fn(|c| taps.map(|k| gather(&self.planes[c], k)))
    }

    /// [`Texture::gathered_taps`] where the eight lanes' upper-left taps lie in at most two
    /// adjacent rows and within three columns of the first lane's (the common case of a
    /// magnified texture along a run of pixels): each channel's eight texels from three
    /// columns left of the first lane's loaded once per row (one vector load each, the padding
    /// holding the wrap: two rows where the lanes share a row, three where they straddle two)
    /// and each lane's taps permuted out of them (and picked by its row) — the same texels, so
    /// the same values. `None` otherwise.
    #[inline]
    fn footprint_taps(&self, i0: i32x8, j0: i32x8) -> Option<[[f32x8; 4]; 3]> {
        let (first, row) = (i0.to_array()[0], j0.to_array()[0]);
        // The first lane's column is at least PAD_LEFT − 1 = 3 and at most w + 3, so the
        // eight texels from three columns left of it lie in the padded row.
        let a = first - 3;
        let left = i0 - i32x8::splat(a);
        // The upper row: the first lane's, or the one above where a lane's is above it.
        let up = row - i32::from((j0 - i32x8::splat(row)).move_mask() != 0);
        let lower = j0 - i32x8::splat(up);
        // A lane's taps are texels `left` and `left + 1` of the eight rows `lower` and
        // `lower + 1` from `up`: left ∈ [0, 6] and lower ∈ [0, 1], i.e. min(left, 6 − left) ≥ 0
        // and min(lower, 1 − lower) ≥ 0.
        let apart = left.min(i32x8::splat(6) - left) | lower.min(i32x8::ONE - lower);
        if apart.move_mask() != 0 {
            return None;
        }
        let stride = self.stride();
        let top = up as usize * stride + a as usize;
        let right = left + i32x8::ONE;
        if lower == i32x8::ZERO {
            return Some(std::array::from_fn(|c| {
                // Both rows' eight texels: one bounds check a channel.
                let p = &self.planes[c][top..top + stride + 8];
                let (t, b) = (eight(p, 0), eight(p, stride));
                [
                    permute(t, left),
                    permute(t, right),
                    permute(b, left),
                    permute(b, right),
                ]
            }));
        }
        // Rows `up` to `up + 2`: two rows apart lie the taps of lanes in two rows (`up` ≤ h − 1,
        // as the rows differ and are at most h, so `up + 2` ≤ h + 1 is a padded row).
        let second = f32x8::from_i32x8(lower).cmp_eq(f32x8::ONE);
        Some(std::array::from_fn(|c| {
            let p = &self.planes[c][top..top + 2 * stride + 8];
            let rows = [eight(p, 0), eight(p, stride), eight(p, 2 * stride)];
            let [l, r] = [left, right].map(|col| rows.map(|t| permute(t, col)));
            let pick = |hi: f32x8, lo: f32x8| second.blend(hi, lo);
            [
                pick(l[1], l[0]),
                pick(r[1], r[0]),
                pick(l[2], l[1]),
                pick(r[2], r[1]),
            ]
        }))
    }

    /// [`Texture::sample`] in f32 (the real-time shading path): the same texels and weights, the
    /// wrap done in floating point (no integer division).
    #[inline]
    pub fn sample_f32(&self, u: f32, v: f32) -> Vec3A {
        let (w, h) = (self.width as f32, self.height as f32);
        // Wrapped before scaling: x = (u − ⌊u⌋) w − ½ ∈ [−½, w − ½], so ⌊x⌋ ∈ [−1, w − 1] (w
        // where u − ⌊u⌋ rounds to 1) and one compare folds it into the texture.
        let x = (u - u.floor()) * w - 0.5;
        let t = 1.0 - v;
        let y = (t - t.floor()) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: f32, n: u32| {
            let (i, n) = (i as i32, n as i32);
            let i = if i < 0 {
                i + n
            } else if i >= n {
                i - n
            } else {
                i
            } as usize;
            (i, if i + 1 == n as usize { 0 } else { i + 1 })
        };
        let ((i0, i1), (j0, j1)) = (wrap(x0, self.width), wrap(y0, self.height));
        let t = |i: usize, j: usize| Vec3A::from_array(self.texel(i, j));
        let w = bilinear_weights(fx, fy);
        t(i1, j1).mul_add(
            Vec3A::splat(w[3]),
            t(i0, j1).mul_add(
                Vec3A::splat(w[2]),
                t(i1, j0).mul_add(Vec3A::splat(w[1]), t(i0, j0) * w[0]),
            ),
        )
    }
}

/// The bilinear weights of the taps (t₀₀, t₀₁, t₁₀, t₁₁) at fractional position `(fx, fy)`:
/// ((1 − fx)(1 − fy), fx (1 − fy), (1 − fx) fy, fx fy), shared by the three channels, which
/// then cost a multiply and three fused multiply-adds each (the f32 samplers' arithmetic, lanes
/// and scalar alike; the f64 sampler lerps, agreeing to rounding).
#[inline(always)]
fn bilinear_weights<T>(fx: T, fy: T) -> [T; 4]
where
    T: Copy + std::ops::Sub<Output = T> + std::ops::Mul<Output = T> + From<f32>,
{
    let (gx, gy) = (T::from(1.0) - fx, T::from(1.0) - fy);
    [gx * gy, fx * gy, gx * fy, fx * fy]
}

/// The eight values of `p` from index `k`.
#[inline(always)]
fn eight(p: &[f32], k: usize) -> f32x8 {
    f32x8::from(<[f32; 8]>::try_from(&p[k..k + 8]).expect("eight values"))
}

/// `v[idx[k]]` for the eight lanes; every index must be in `[0, 8)`.
#[inline(always)]
fn permute(v: f32x8, idx: i32x8) -> f32x8 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        use std::arch::x86_64::{__m256, __m256i, _mm256_permutevar8x32_ps};
        // SAFETY: AVX2 is enabled for this build; the intrinsic reads only the low three bits
        // of each index.
        unsafe {
            let v: __m256 = std::mem::transmute::<f32x8, __m256>(v);
            let i: __m256i = std::mem::transmute::<i32x8, __m256i>(idx);
            std::mem::transmute::<__m256, f32x8>(_mm256_permutevar8x32_ps(v, i))
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        let (v, i) = (v.to_array(), idx.to_array());
        f32x8::from(std::array::from_fn::<f32, 8, _>(|k| v[i[k] as usize]))
    }
}

/// `plane[idx[k]]` for the eight lanes. Every index must be in `[0, plane.len())` (the samplers
/// clamp them there).
#[inline(always)]
fn gather(plane: &[f32], idx: i32x8) -> f32x8 {
    let i = idx.to_array();
    debug_assert!(i.iter().all(|&k| (k as usize) < plane.len()));
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        use std::arch::x86_64::{__m256, __m256i, _mm256_i32gather_ps};
        // SAFETY: AVX2 is enabled for this build; every index is in bounds (asserted above in
        // debug builds, guaranteed by the callers' clamping).
        unsafe {
            let offsets: __m256i = std::mem::transmute::<[i32; 8], __m256i>(i);
            let g = _mm256_i32gather_ps::<4>(plane.as_ptr(), offsets);
            f32x8::from(std::mem::transmute::<__m256, [f32; 8]>(g))
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        f32x8::from(std::array::from_fn::<f32, 8, _>(|k| plane[i[k] as usize]))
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
    /// The radiance of a constant environment (the same along every direction), `None` for a
    /// map: where it is constant, a renderer need not find the direction at all.
    pub fn constant(&self) -> Option<DVec3> {
        match self {
            Self::Color(c) => Some(*c),
            Self::Map(_) => None,
        }
    }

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
        let t = Texture::new(2, 1, vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]);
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
        let t = Texture::new(1, 2, vec![[0.0; 3], [1.0; 3]]);
        assert_eq!(t.sample_lat_long(0.3, 1.0).x, 0.0);
        assert_eq!(t.sample_lat_long(0.3, 0.0).x, 1.0);
        assert!((t.sample_lat_long(0.3, 0.5).x - 0.5).abs() < 1e-12);
        // The plain sampler repeats: at the north pole it blends in the south row.
        assert!((t.sample(0.3, 1.0).x - 0.5).abs() < 1e-12);
    }

    /// The f32 sampler (wrap before scaling, no integer division) reads the same texels with
    /// the same weights as the f64 one, for uv far outside [0, 1] and on both sides of zero.
    #[test]
    fn f32_sampling_matches_f64() {
        let texels = (0..5 * 3)
            .map(|k| [k as f32 / 15.0, ((k * 7) % 15) as f32 / 15.0, 0.5])
            .collect();
        let t = Texture::new(5, 3, texels);
        let mut worst = 0f64;
        for a in -40..40 {
            for b in -40..40 {
                let (u, v) = (a as f64 * 0.0917 + 0.013, b as f64 * 0.0731 - 0.021);
                let (x, y) = (t.sample(u, v), t.sample_f32(u as f32, v as f32));
                worst = worst.max((x - y.as_dvec3()).abs().max_element());
            }
        }
        assert!(worst < 1e-5, "{worst}");
        // Eight lanes at a time: exactly the scalar f32 sampler, lane by lane.
        for a in -10..10 {
            let u: [f32; 8] = std::array::from_fn(|k| a as f32 * 0.37 + k as f32 * 0.113);
            let v: [f32; 8] = std::array::from_fn(|k| -(a as f32) * 0.29 + k as f32 * 0.071);
            let lanes = t
                .sample_x8(f32x8::from(u), f32x8::from(v))
                .map(|c| c.to_array());
            for k in 0..8 {
                let one = t.sample_f32(u[k], v[k]).to_array();
                for c in 0..3 {
                    assert!((lanes[c][k] - one[c]).abs() < 1e-6, "{a} {k} {c}");
                }
            }
        }
        // NaN and infinite coordinates index inside the texture (NaN weights give NaN, as in
        // f64); a huge finite one wraps to a texel.
        for u in [f32::NAN, f32::INFINITY, -f32::INFINITY] {
            assert_eq!(
                t.sample_f32(u, 0.3).x.is_nan(),
                t.sample(u as f64, 0.3).x.is_nan()
            );
        }
        assert!(t.sample_f32(1e30, 0.3).x.is_finite());
    }

    /// Both tap paths read exactly the texels that repeat wrapping names — the upper-left tap's
    /// column and row and their successors modulo the texture's size, read here from the
    /// unpadded texels — on seeded runs of eight lanes, coherent (within a texel or a few,
    /// across the wrap seams) and scattered, on textures down to one texel wide; the footprint
    /// path takes the coherent ones, in one row or straddling two.
    #[test]
    fn both_tap_paths_read_the_wrapped_texels() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let (mut footprints, mut straddling, mut total) = (0, 0, 0);
        for (w, h) in [(64, 64), (5, 3), (1, 1), (1, 4), (7, 1), (13, 2)] {
            let texels: Vec<[f32; 3]> = (0..w * h)
                .map(|_| [rng.gen::<f32>(), rng.gen::<f32>(), rng.gen::<f32>()])
                .collect();
            let t = Texture::new(w, h, texels.clone());
            let (w, h) = (w as usize, h as usize);
            for _ in 0..4000 {
                let (u, v) = (rng.gen_range(-3.0f32..3.0), rng.gen_range(-3.0f32..3.0));
                // Spread from a tenth of a texel (coherent) to several textures (scattered).
                let spread = 10f32.powf(rng.gen_range(-1.0..1.5)) / w as f32;
                let du: [f32; 8] = std::array::from_fn(|k| u + spread * k as f32 / 8.0);
                let dv: [f32; 8] = std::array::from_fn(|_| v + rng.gen_range(0.0..0.3) / h as f32);
                let (_, [i0, j0]) = t.tap_coordinates(f32x8::from(du), f32x8::from(dv));
                let (i0, j0) = (i0.to_array(), j0.to_array());
                let expected: [[[f32; 8]; 4]; 3] = std::array::from_fn(|c| {
                    std::array::from_fn(|tap| {
                        std::array::from_fn(|k| {
                            // Padded column and row less the padding: the texture's.
                            let (i, j) = (i0[k] - PAD_LEFT as i32, j0[k] - 1);
                            let i = (i + tap as i32 % 2).rem_euclid(w as i32) as usize;
                            let j = (j + tap as i32 / 2).rem_euclid(h as i32) as usize;
                            texels[j * w + i][c]
                        })
                    })
                });
                let check = |taps: [[f32x8; 4]; 3], path: &str| {
                    let taps = taps.map(|c| c.map(|t| t.to_array().map(f32::to_bits)));
                    let want = expected.map(|c| c.map(|t| t.map(f32::to_bits)));
                    assert_eq!(taps, want, "{path} {w}x{h} {du:?} {dv:?}");
                };
                let (i0, j0) = (i32x8::from(i0), i32x8::from(j0));
                check(t.gathered_taps(i0, j0), "gathered");
                total += 1;
                if let Some(taps) = t.footprint_taps(i0, j0) {
                    footprints += 1;
                    straddling += usize::from(j0 != i32x8::splat(j0.to_array()[0]));
                    check(taps, "footprint");
                }
            }
        }
        // Both paths ran, and the footprint's with lanes in one row and in two.
        assert!(
            footprints > total / 4 && footprints < total,
            "{footprints} of {total}"
        );
        assert!(
            straddling > footprints / 20 && straddling < footprints,
            "{straddling} of {footprints}"
        );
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
