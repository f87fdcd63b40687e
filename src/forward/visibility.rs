//! The visibility passes: triangle set-ups, binned depth tests, and the interpolation of the
//! drawn point at a pixel.

use super::*;

/// `prepare(t)` of every triangle in `tris` whose visibility set-up covers a pixel centre, into
/// `into` (the default elsewhere: never looked up), in parallel and in place (the vector is kept
/// across frames).
pub(super) fn prepare_drawn<T: Default + Clone + Send>(
    tris: &[RasterTri],
    setups: &[Option<Prepared>],
    into: &mut Vec<T>,
    prepare: impl Fn(&RasterTri) -> T + Sync,
) {
    into.resize(tris.len(), T::default());
    map_into_indexed(tris, into, 1024, |k, t| match setups[k] {
        Some(_) => prepare(t),
        None => T::default(),
    });
}

/// A triangle set up for a visibility pass: its rasteriser setup and the weights of its
/// perspective-correct depth, `d = Σ eₖ (dₖ/zₖ) / Σ eₖ (1/zₖ)` from the edge functions eₖ ∝ λₖ
/// (one division per pixel).
#[derive(Clone, Copy, Debug)]
pub(super) struct Prepared {
    setup: Setup,
    inv_z: [f64; 3],
    d_over_z: [f64; 3],
}

/// A visibility pass's triangle setups (`None` where a triangle covers no pixel centre) and the
/// triangles of each band of rows (kept across frames).
#[derive(Default)]
pub(super) struct Prepass {
    pub(super) setups: Vec<Option<Prepared>>,
    bins: Vec<Vec<u32>>,
}

/// Rasterises triangles into the visibility buffer `buf` of the window `(rows, cols)` (row-major,
/// `cols.len()` per row). Every triangle is set up once (in parallel), binned by the bands of rows
/// it covers (both into `prepass`, kept across frames), and the bands are drawn in parallel.
/// With `mask`, only pixels whose mirror state is [`MIRROR_FRONT`] are drawn.
/// `painter`: later triangles overwrite (they must come sorted); otherwise the smallest
/// interpolated depth wins.
#[allow(clippy::too_many_arguments)]
pub(super) fn visibility(
    width: u32,
    verts: &[RasterVertex],
    tris: &[RasterTri],
    mask: Option<&[u8]>,
    painter: bool,
    (rows, cols): (std::ops::Range<u32>, std::ops::Range<u32>),
    prepass: &mut Prepass,
    buf: &mut Visible,
) {
    let w = width;
    let (c0, cw) = (cols.start, cols.end.saturating_sub(cols.start));
    let (r0, r1) = (rows.start, rows.end.max(rows.start));
    let h = r1 - r0;
    let band = 16u32;
    let bands = h.div_ceil(band).max(1);
    if cw == 0 {
        buf.depth.clear();
        buf.tri.clear();
        // Nothing to draw into: no triangle covers a pixel.
        prepass.setups.clear();
        prepass.setups.resize(tris.len(), None);
        return;
    }
    set_up(verts, tris, (r0..r1, cols.clone()), prepass);
    // Bin triangles by the bands their rows overlap (keeps their order within a band; the bins
    // are kept across frames).
    let (prepared, bins) = (&mut prepass.setups, &mut prepass.bins);
    bins.resize_with(bands as usize, Vec::new);
    for b in bins.iter_mut() {
        b.clear();
    }
    for (ti, p) in prepared.iter().enumerate() {
        if let Some(p) = p {
            let (j0, j1) = p.setup.rows();
            for b in (j0 - r0) / band..=((j1 - r0) / band).min(bands - 1) {
                bins[b as usize].push(ti as u32);
            }
        }
    }
    // Cleared band by band below, in parallel and just before the band is drawn (clearing the
    // whole buffer up front measured 0.6 ms for a 550 × 550 window: memory bandwidth).
    let n = (cw * h) as usize;
    buf.depth.resize(n, f32::INFINITY);
    buf.tri.resize(n, NO_TRIANGLE);
    let (prepared, bins) = (&*prepared, &*bins);
    let bands: Vec<_> = buf
        .depth
        .chunks_mut((cw * band) as usize)
        .zip(buf.tri.chunks_mut((cw * band) as usize))
        .zip(bins.iter())
        .enumerate()
        .collect();
    map_spinning(
        bands,
        || (),
        |_, (b, ((depths, drawn), bin))| {
            depths.fill(f32::INFINITY);
            drawn.fill(NO_TRIANGLE);
            let y0 = r0 + b as u32 * band;
            let y1 = (y0 + band).min(r1);
            for &ti in bin {
                let Some(p) = &prepared[ti as usize] else {
                    continue;
                };
                let (iz, dz) = (p.inv_z, p.d_over_z);
                let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                p.setup.walk_runs(y0..y1, |j, i, n, e, de| {
                    let base = ((j - y0) * cw + (i - c0)) as usize;
                    let row = (j * w + i) as usize;
                    let n = n as usize;
                    depth_test_run(
                        (&mut depths[base..base + n], &mut drawn[base..base + n]),
                        mask.map(|mk| &mk[row..row + n]),
                        (painter, ti),
                        // The depth's numerator and denominator are affine in the edge
                        // functions, so along the run.
                        (dot(e, dz), dot(e, iz)),
                        (dot(de, dz), dot(de, iz)),
                    );
                });
            }
        },
    );
}

/// Sets up every triangle of `tris` for the window `(rows, cols)` into `prepass.setups` (`None`
/// where it covers no pixel centre), in parallel and in place.
pub(super) fn set_up(
    verts: &[RasterVertex],
    tris: &[RasterTri],
    (rows, cols): (std::ops::Range<u32>, std::ops::Range<u32>),
    prepass: &mut Prepass,
) {
    let r0 = rows.start;
    let r1 = rows.end;
    let prepare = |t: &RasterTri| {
        let v = t.v.map(|k| &verts[k as usize]);
        let setup = Setup::new(
            [v[0].screen, v[1].screen, v[2].screen],
            cols.clone(),
            r0..r1,
        )?;
        let inv_z = v.map(|x| 1.0 / x.view_depth);
        Some(Prepared {
            setup,
            inv_z,
            d_over_z: [
                v[0].depth * inv_z[0],
                v[1].depth * inv_z[1],
                v[2].depth * inv_z[2],
            ],
        })
    };
    // Set up in parallel, in place (the vector is kept across frames).
    prepass.setups.resize(tris.len(), None);
    map_into(tris, &mut prepass.setups, 1024, prepare);
}

/// [`visibility`] on the GPU's rasteriser ([`crate::gpu::raster`]): the same set-ups (the
/// shading passes look them up), then the triangles that cover a pixel centre drawn in order,
/// and the window cut out of the read-back. Returns the pass's GPU time (s) where measured.
#[allow(clippy::too_many_arguments)]
pub(super) fn visibility_gpu(
    (ctx, rasterizer): (&crate::gpu::Context, &crate::gpu::raster::Rasterizer),
    (width, height): (u32, u32),
    verts: &[RasterVertex],
    tris: &[RasterTri],
    mask: Option<&[u8]>,
    painter: bool,
    (rows, cols): (std::ops::Range<u32>, std::ops::Range<u32>),
    prepass: &mut Prepass,
    buf: &mut Visible,
) -> Result<Option<f64>, crate::gpu::GpuError> {
    let (c0, cw) = (cols.start, cols.end.saturating_sub(cols.start));
    let (r0, r1) = (rows.start, rows.end.max(rows.start));
    set_up(verts, tris, (r0..r1, cols.clone()), prepass);
    let mut gpu_verts = Vec::with_capacity(3 * tris.len());
    let mut max_depth = 0f32;
    for (ti, t) in tris.iter().enumerate() {
        if prepass.setups[ti].is_none() {
            continue;
        }
        for &k in &t.v {
            let v = &verts[k as usize];
            max_depth = max_depth.max(v.depth as f32);
            gpu_verts.push(crate::gpu::raster::RasterVertex {
                screen_depth: [
                    v.screen.x as f32,
                    v.screen.y as f32,
                    v.view_depth as f32,
                    v.depth as f32,
                ],
                tri: ti as u32,
            });
        }
    }
    let front: Option<Vec<u8>> =
        mask.map(|m| m.iter().map(|&s| (s == MIRROR_FRONT) as u8).collect());
    let vis = rasterizer.draw(
        ctx,
        (width, height),
        &gpu_verts,
        front.as_deref(),
        painter,
        max_depth,
    )?;
    let n = (cw * (r1 - r0)) as usize;
    buf.depth.clear();
    buf.tri.clear();
    buf.depth.reserve(n);
    buf.tri.reserve(n);
    for j in r0..r1 {
        let row = (j * width + c0) as usize;
        buf.depth
            .extend_from_slice(&vis.depth[row..row + cw as usize]);
        buf.tri.extend(
            vis.tri[row..row + cw as usize]
                .iter()
                .map(|t| t.unwrap_or(NO_TRIANGLE)),
        );
    }
    Ok(vis.gpu_s)
}

/// The depth test of one run of a triangle: the perspective-correct depth `num / den` of the
/// run's `k`-th pixel, `num = num₀ + k ∂num` and `den = den₀ + k ∂den` (the run's start and step
/// in f64), wins where it is below `depths` (always with `painter`) and where `front` (the mirror
/// mask, when given) is [`MIRROR_FRONT`]; the winners take depth and triangle `ti`. Eight pixels
/// at a time: each group's start taken in f64 from the run's, its lanes stepped in f32 (a
/// relative error of a few 1e-7 in the depth, as storing it in f32 makes), the rest one by one
/// with the same arithmetic; runs shorter than eight stepped in f64.
pub(super) fn depth_test_run(
    (depths, drawn): (&mut [f32], &mut [u32]),
    front: Option<&[u8]>,
    (painter, ti): (bool, u32),
    (num, den): (f64, f64),
    (dnum, dden): (f64, f64),
) {
    use wide::{f32x8, CmpGt, CmpLt};
    let n = depths.len();
    let is_front = |m: usize| front.is_none_or(|f| f[m] == MIRROR_FRONT);
    if n < 8 {
        // A short run (most reflected triangles cover a few pixels): stepped in f64.
        let (mut num, mut den) = (num, den);
        for m in 0..n {
            if is_front(m) {
                let depth = (num / den) as f32;
                if painter || depth < depths[m] {
                    depths[m] = depth;
                    drawn[m] = ti;
                }
            }
            num += dnum;
            den += dden;
        }
        return;
    }
    let (dn, dd) = (dnum as f32, dden as f32);
    let start = |m: usize| {
        (
            (num + m as f64 * dnum) as f32,
            (den + m as f64 * dden) as f32,
        )
    };
    let lane = f32x8::from([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let mut m = 0;
    while m + 8 <= n {
        let (n0, d0) = start(m);
        let depth = (f32x8::splat(n0) + lane * f32x8::splat(dn))
            / (f32x8::splat(d0) + lane * f32x8::splat(dd));
        let old = f32x8::from(<[f32; 8]>::try_from(&depths[m..m + 8]).unwrap());
        let mut win = if painter {
            f32x8::ONE.cmp_gt(f32x8::ZERO)
        } else {
            depth.cmp_lt(old)
        };
        if front.is_some() {
            let f = f32x8::from(std::array::from_fn(|k| is_front(m + k) as u8 as f32));
            win &= f.cmp_gt(f32x8::ZERO);
        }
        let bits = win.move_mask();
        if bits != 0 {
            depths[m..m + 8].copy_from_slice(&win.blend(depth, old).to_array());
            if bits == 0xFF {
                drawn[m..m + 8].fill(ti);
            } else {
                for k in (0..8).filter(|k| bits >> k & 1 == 1) {
                    drawn[m + k] = ti;
                }
            }
        }
        m += 8;
    }
    if m < n {
        let (n0, d0) = start(m);
        for k in 0..n - m {
            if is_front(m + k) {
                let depth = (n0 + k as f32 * dn) / (d0 + k as f32 * dd);
                if painter || depth < depths[m + k] {
                    depths[m + k] = depth;
                    drawn[m + k] = ti;
                }
            }
        }
    }
}

/// Perspective-correct barycentrics of the pixel centre `(px, py)` in a drawn triangle.
pub(super) fn bary_at(verts: &[RasterVertex], t: &RasterTri, px: f64, py: f64) -> [f64; 3] {
    let v = t.v.map(|k| &verts[k as usize]);
    let p = DVec2::new(px, py);
    let e = |a: DVec2, b: DVec2| (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    let (a, b, c) = (v[0].screen, v[1].screen, v[2].screen);
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let l = [e(b, c) / area, e(c, a) / area, e(a, b) / area];
    perspective_correct(l, [v[0].view_depth, v[1].view_depth, v[2].view_depth])
}

/// The surface point a visibility entry shows (its shadow-ray lift only with `shadows`, zero
/// otherwise).
pub(super) fn interpolate(
    verts: &[RasterVertex],
    t: &RasterTri,
    b: [f64; 3],
    shadows: bool,
) -> SurfacePoint {
    let v = t.v.map(|k| &verts[k as usize]);
    let position = v[0].source * b[0] + v[1].source * b[1] + v[2].source * b[2];
    let normal = (v[0].normal * b[0] + v[1].normal * b[1] + v[2].normal * b[2]).normalize_or_zero();
    let uv = [
        v[0].uv[0] * b[0] + v[1].uv[0] * b[1] + v[2].uv[0] * b[2],
        v[0].uv[1] * b[0] + v[1].uv[1] * b[1] + v[2].uv[1] * b[2],
    ];
    // The material of the vertex with the largest weight (constant over a piece in practice).
    let main = if b[0] >= b[1] && b[0] >= b[2] {
        0
    } else if b[1] >= b[2] {
        1
    } else {
        2
    };
    SurfacePoint {
        position,
        normal,
        uv,
        object: v[0].object,
        material: v[main].material,
        shadow_lift: if shadows {
            crate::shade::terminator_lift(position, b, v.map(|x| x.source), v.map(|x| x.normal))
        } else {
            [DVec3::ZERO; 2]
        },
    }
}

/// The interpolated mirror point of a reflection visibility entry.
pub(super) fn interpolate_mirror(verts: &[RasterVertex], t: &RasterTri, b: [f64; 3]) -> DVec3 {
    let v = t.v.map(|k| verts[k as usize].mirror_point);
    v[0] * b[0] + v[1] * b[1] + v[2] * b[2]
}
