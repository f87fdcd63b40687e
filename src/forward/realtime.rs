//! The real-time shading pass: RGB only, in f32 — what an interactive loop needs of a frame.
//!
//! The visibility buffers and the mirror mask are the ones the analysis pass uses (`Frame` with
//! every output, f64); a mirror pixel's viewpoint is its exact mirror hit, here from the view
//! depth the mask's probe kept (f32) instead of a second probe. Only the per-pixel
//! interpolation and the shading differ in precision. Each drawn triangle is prepared once per
//! frame ([`ShadeTri`]): the perspective-correct barycentrics are planes in screen space,
//!
//! ```text
//! wₖ(x, y) = λₖ(x, y) / zₖ = ∂ₓwₖ (x − x₀) + ∂ᵧwₖ (y − y₀) + δₖ₀ / z₀,    bₖ = wₖ / Σ wₖ
//! ```
//!
//! (λₖ the screen-space barycentrics, zₖ the vertices' view depths — for a reflected triangle the
//! depth along the unfolded ray — and (x₀, y₀) vertex 0's pixel position, which keeps the
//! planes' values small), so a pixel costs two fused multiply-adds and one division before the
//! attributes are interpolated with `bₖ`, as the f64 pass's `bary_at` and `interpolate` do
//! (same weights, same material choice: the vertex of largest weight). Along a run of a direct
//! triangle the attributes' numerators Σₖ wₖ aₖ are planes too ([`RunTri`]), so an attribute
//! there is `(Σ wₖ aₖ) / Σ wₖ`: one fused multiply-add and a multiply, the same value to f32
//! rounding.

use super::{
    MirrorProbe, MirrorRegion, RasterTri, RasterVertex, Visible, MIRROR_BACK, MIRROR_FRONT,
    MIRROR_NONE,
};
use crate::parallel::map_spinning;
use crate::scene::texture::Environment;
use crate::scene::Camera;
use crate::shade::{terminator_lift_f32, terminator_lift_x8, Lanes8, ShaderF32};
use glam::{Vec2, Vec3A};
use wide::{f32x8, CmpLt};

/// A drawn triangle ready for f32 shading (module docs).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ShadeTri {
    origin: Vec2,
    grad_x: Vec3A,
    grad_y: Vec3A,
    at_origin: Vec3A,
    position: [Vec3A; 3],
    normal: [Vec3A; 3],
    u: Vec3A,
    v: Vec3A,
    /// Material-table indices ([`ShaderF32::material_index`]) of the three vertices.
    material: [u32; 3],
}

/// A direct-view triangle ready for f32 shading along its runs: its planes (module docs) —
/// the weight sum W = Σ wₖ, the numerators Σ wₖ aₖ of the attributes a = position x, y, z,
/// normal x, y, z, u, v, and the weights wₖ themselves — each affine in the pixel position,
/// `x · (x − x₀) + y · (y − y₀) + at_origin` about vertex 0's position (x₀, y₀), so that
/// along a row an attribute costs one fused multiply-add and a multiply by 1/W (the planes
/// summed in f64 from the vertices). Where shadow rays are traced the lift needs the vertices
/// themselves: the caller keeps the triangle's [`ShadeTri`] too.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RunTri {
    origin: Vec2,
    x: [f32; PLANES],
    y: [f32; PLANES],
    at_origin: [f32; PLANES],
    /// Material-table indices ([`ShaderF32::material_index`]) of the three vertices.
    material: [u32; 3],
    /// A flat triangle's (three equal vertex normals, normal to the triangle itself: a planar
    /// piece's) unit normal, turned toward the viewer it was prepared for — on its plane
    /// n · (viewer − p) is the same at every point, so the two-sided turn is the same at every
    /// pixel — and its vertex 0 (a point of the plane). `None` for a curved one.
    flat: Option<(Vec3A, Vec3A)>,
}

/// [`RunTri`]'s planes: W, the eight attribute numerators (from `POSITION`, `NORMAL`, `U`, `V`)
/// and the three weights (from `WEIGHTS`).
const PLANES: usize = 12;
const POSITION: usize = 1;
const NORMAL: usize = 4;
const U: usize = 7;
const V: usize = 8;
const WEIGHTS: usize = 9;

/// The screen-space gradients ∂ₓwₖ, ∂ᵧwₖ of a triangle's perspective weights wₖ = λₖ / zₖ
/// (module docs), in f64: λₖ = e(p, q) / area over the edge (p, q) opposite vertex k, with
/// e(p, q) = (q.x − p.x)(y − p.y) − (q.y − p.y)(x − p.x).
fn weight_gradients(v: &[&RasterVertex; 3]) -> ([f64; 3], [f64; 3]) {
    let s = [v[0].screen, v[1].screen, v[2].screen];
    let area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[1].y - s[0].y) * (s[2].x - s[0].x);
    let inv_area = if area != 0.0 { 1.0 / area } else { 0.0 };
    let (mut gx, mut gy) = ([0f64; 3], [0f64; 3]);
    for k in 0..3 {
        let (p, q) = (s[(k + 1) % 3], s[(k + 2) % 3]);
        let iz = inv_area / v[k].view_depth;
        gx[k] = -(q.y - p.y) * iz;
        gy[k] = (q.x - p.x) * iz;
    }
    (gx, gy)
}

impl RunTri {
    /// The triangle `t` of `verts`, to be shaded as seen from `viewer` (the camera's eye).
    pub(super) fn new(
        verts: &[RasterVertex],
        t: &RasterTri,
        shader: &ShaderF32,
        viewer: glam::DVec3,
    ) -> Self {
        let v = t.v.map(|k| &verts[k as usize]);
        let n = v[0].normal;
        // The vertices' normal is the plane's: within 1e-6 rad of the triangle's own normal.
        let own = (v[1].source - v[0].source).cross(v[2].source - v[0].source);
        let planar = n.cross(own).length() <= 1e-6 * n.length() * own.length();
        let flat = (v[1].normal == n && v[2].normal == n && planar).then(|| {
            let side = if n.dot(viewer - v[0].source) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            (
                (n.normalize_or_zero() * side).as_vec3a(),
                v[0].source.as_vec3a(),
            )
        });
        let (gx, gy) = weight_gradients(&v);
        // Each vertex's attribute values, with 1 for W and δₖᵢ for the weights.
        let attributes: [[f64; PLANES]; 3] = std::array::from_fn(|k| {
            let (p, n) = (v[k].source, v[k].normal);
            let mut a = [
                1.0, p.x, p.y, p.z, n.x, n.y, n.z, v[k].uv[0], v[k].uv[1], 0.0, 0.0, 0.0,
            ];
            a[WEIGHTS + k] = 1.0;
            a
        });
        let [a0, a1, a2] = attributes;
        let plane = |g: [f64; 3]| {
            std::array::from_fn(|a| (g[0] * a0[a] + g[1] * a1[a] + g[2] * a2[a]) as f32)
        };
        // At vertex 0: wₖ = δₖ₀ / z₀.
        let iz0 = 1.0 / v[0].view_depth;
        Self {
            origin: v[0].screen.as_vec2(),
            x: plane(gx),
            y: plane(gy),
            at_origin: a0.map(|a| (a * iz0) as f32),
            material: v.map(|x| shader.material_index(x.object, x.material)),
            flat,
        }
    }

    /// The planes' values along row `y` less their x term: `y · (y − y₀) + at_origin`.
    #[inline]
    fn row(&self, y: f32) -> [f32; PLANES] {
        let dy = y - self.origin.y;
        std::array::from_fn(|a| self.y[a].mul_add(dy, self.at_origin[a]))
    }

    /// The radiance this triangle shows at pixel position `(x, y)` seen from `viewer`, pixel
    /// by pixel (as [`ShadeTri::radiance`], without a shadow-ray lift: only where no shadow
    /// rays are traced), the material that of the vertex of largest weight.
    fn radiance(&self, shader: &ShaderF32, x: f32, y: f32, viewer: Vec3A) -> Vec3A {
        let row = self.row(y);
        let dx = x - self.origin.x;
        let at: [f32; PLANES] = std::array::from_fn(|a| self.x[a].mul_add(dx, row[a]));
        let inv = 1.0 / at[0];
        let b = Vec3A::from_slice(&at[WEIGHTS..]) * inv;
        let main = if b.x >= b.y && b.x >= b.z {
            0
        } else if b.y >= b.z {
            1
        } else {
            2
        };
        shader.radiance(
            Vec3A::from_slice(&at[POSITION..]) * inv,
            Vec3A::from_slice(&at[NORMAL..]).normalize_or_zero(),
            (at[U] * inv, at[V] * inv),
            self.material[main],
            viewer,
            [Vec3A::ZERO; 2],
        )
    }

    /// The radiance of the `out.len()` pixels of row `y` (centre ordinate) starting at column
    /// `first` — a run the triangle covers — seen from `viewer`, eight lanes at a time (pixel
    /// by pixel where the vertices' materials differ, as the material is chosen per pixel
    /// then). `full` is the triangle's [`ShadeTri`] where shadow rays are traced (their lift
    /// needs the vertices), `None` otherwise.
    pub(super) fn radiance_run(
        &self,
        full: Option<&ShadeTri>,
        shader: &ShaderF32,
        first: usize,
        y: f32,
        viewer: Vec3A,
        out: &mut [[f32; 3]],
    ) {
        let lift_from = full.filter(|_| shader.traces_shadows());
        let [m0, m1, m2] = self.material;
        if m0 != m1 || m0 != m2 {
            for (k, o) in out.iter_mut().enumerate() {
                let x = (first + k) as f32 + 0.5;
                *o = match lift_from {
                    Some(full) => full.radiance(shader, x, y, viewer),
                    None => self.radiance(shader, x, y, viewer),
                }
                .to_array();
            }
            return;
        }
        // Each plane's y term is constant along the row.
        let row = self.row(y);
        let viewer = viewer.to_array().map(f32x8::splat);
        let lane = f32x8::from([0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5]);
        let split = |a: &[Vec3A; 3]| a.map(|p| p.to_array().map(f32x8::splat));
        let vertices = lift_from.map(|f| (split(&f.position), split(&f.normal)));
        let plane = |c: usize, a: usize| {
            let dx = lane + f32x8::splat((first + 8 * c) as f32 - self.origin.x);
            f32x8::splat(self.x[a]).mul_add(dx, f32x8::splat(row[a]))
        };
        // A flat triangle: its normal and lights found once (only without shadow rays: their
        // lift side follows the per-pixel turn).
        if let Some(flat) = self.flat.filter(|_| lift_from.is_none()) {
            let shaded = shader.radiance_flat_run(m0, flat, out, |c| {
                let at = |a| plane(c, a);
                let inv = f32x8::ONE / at(0);
                let position = std::array::from_fn(|k| at(POSITION + k) * inv);
                (position, at(U) * inv, at(V) * inv)
            });
            if shaded {
                return;
            }
        }
        for (c, chunk) in out.chunks_mut(8).enumerate() {
            let at = |a: usize| plane(c, a);
            let inv = f32x8::ONE / at(0);
            let position = [
                at(POSITION) * inv,
                at(POSITION + 1) * inv,
                at(POSITION + 2) * inv,
            ];
            let len = chunk.len();
            // The normal's numerator has the normal's direction (W > 0): normalised as is.
            let n = [at(NORMAL), at(NORMAL + 1), at(NORMAL + 2)];
            // normalize_or_zero: zero where 1/|n| is not a finite positive number (|n| ≥ 0, so
            // 1/|n| is +∞, NaN or in (0, ∞), and 0 is zero either way).
            let r = f32x8::ONE / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let r = r.cmp_lt(f32x8::splat(f32::INFINITY)).blend(r, f32x8::ZERO);
            let shadow_lift = match &vertices {
                Some((pos, nrm)) => {
                    let b = std::array::from_fn(|k| at(WEIGHTS + k) * inv);
                    terminator_lift_x8(position, b, pos, nrm)
                }
                None => [[f32x8::ZERO; 3]; 2],
            };
            let lanes = Lanes8 {
                position,
                normal: n.map(|c| c * r),
                u: at(U) * inv,
                v: at(V) * inv,
                viewer,
                shadow_lift,
            };
            shader.radiance_x8(&lanes, m0, len, chunk);
        }
    }
}

impl ShadeTri {
    pub(super) fn new(verts: &[RasterVertex], t: &RasterTri, shader: &ShaderF32) -> Self {
        let v = t.v.map(|k| &verts[k as usize]);
        let (gx, gy) = weight_gradients(&v);
        let (gx, gy) = (gx.map(|g| g as f32), gy.map(|g| g as f32));
        Self {
            origin: v[0].screen.as_vec2(),
            grad_x: Vec3A::from_array(gx),
            grad_y: Vec3A::from_array(gy),
            at_origin: Vec3A::new((1.0 / v[0].view_depth) as f32, 0.0, 0.0),
            position: v.map(|x| x.source.as_vec3a()),
            normal: v.map(|x| x.normal.as_vec3a()),
            u: Vec3A::new(v[0].uv[0] as f32, v[1].uv[0] as f32, v[2].uv[0] as f32),
            v: Vec3A::new(v[0].uv[1] as f32, v[1].uv[1] as f32, v[2].uv[1] as f32),
            material: v.map(|x| shader.material_index(x.object, x.material)),
        }
    }

    /// Perspective-correct barycentrics at pixel position `(x, y)`.
    #[inline]
    fn barycentrics(&self, x: f32, y: f32) -> Vec3A {
        let w = self.grad_x.mul_add(
            Vec3A::splat(x - self.origin.x),
            self.grad_y
                .mul_add(Vec3A::splat(y - self.origin.y), self.at_origin),
        );
        w / (w.x + w.y + w.z)
    }

    /// The radiance of the surface point this triangle shows at pixel position `(x, y)`, seen
    /// from `viewer`.
    #[inline]
    pub(super) fn radiance(&self, shader: &ShaderF32, x: f32, y: f32, viewer: Vec3A) -> Vec3A {
        let (position, normal, uv, material, lift) = self.surface_at(shader, x, y);
        shader.radiance(position, normal, uv, material, viewer, lift)
    }

    /// The surface point this triangle shows at pixel position `(x, y)`: position, unit normal,
    /// uv, material-table index (that of the vertex of largest weight) and shadow-ray lift
    /// ([`crate::shade::terminator_lift`]; zero when `shader` traces no shadows).
    #[inline]
    fn surface_at(
        &self,
        shader: &ShaderF32,
        x: f32,
        y: f32,
    ) -> (Vec3A, Vec3A, (f32, f32), u32, [Vec3A; 2]) {
        let b = self.barycentrics(x, y);
        let lerp = |a: &[Vec3A; 3]| a[0] * b.x + a[1] * b.y + a[2] * b.z;
        let main = if b.x >= b.y && b.x >= b.z {
            0
        } else if b.y >= b.z {
            1
        } else {
            2
        };
        let position = lerp(&self.position);
        let lift = if shader.traces_shadows() {
            terminator_lift_f32(position, b, &self.position, &self.normal)
        } else {
            [Vec3A::ZERO; 2]
        };
        (
            position,
            lerp(&self.normal).normalize_or_zero(),
            (self.u.dot(b), self.v.dot(b)),
            self.material[main],
            lift,
        )
    }
}

/// How many pixels from the first of `mirror` (the rest of a row of the mirror mask) are off
/// the mirror and show triangle `t` in `tri` (the direct view's triangle ids from the same
/// pixel on): the run the first pixel starts. Eight pixels compared at a time.
#[inline]
fn run_length(mirror: &[u8], tri: &[u32], t: u32) -> usize {
    use wide::{i32x8, i8x16, CmpEq};
    let n = mirror.len();
    let mut m = 0;
    while m + 8 <= n {
        // Each group bounds-checked once (the ids then one vector load).
        let ids: [u32; 8] = tri[m..m + 8].try_into().expect("eight ids");
        let states: [u8; 8] = mirror[m..m + 8].try_into().expect("eight mask bytes");
        let ids = i32x8::from(ids.map(|id| id as i32));
        // The eight states in the low half of a byte vector (the high half never off).
        let states: [i8; 16] = std::array::from_fn(|k| match states.get(k) {
            Some(&s) => s as i8,
            None => !MIRROR_NONE as i8,
        });
        let off = i8x16::from(states)
            .cmp_eq(i8x16::splat(MIRROR_NONE as i8))
            .move_mask();
        let bits = ids.cmp_eq(i32x8::splat(t as i32)).move_mask() & off;
        if bits != 0xFF {
            return m + bits.trailing_ones() as usize;
        }
        m += 8;
    }
    while m < n && mirror[m] == MIRROR_NONE && tri[m] == t {
        m += 1;
    }
    m
}

/// Everything the RGB pass reads (built by [`super::ForwardRenderer::render_into`]).
pub(super) struct RgbPass<'a> {
    pub cam: &'a Camera,
    pub environment: &'a Environment,
    pub probe: &'a MirrorProbe,
    pub mirror: &'a [u8],
    pub direct: &'a Visible,
    pub reflected: &'a Visible,
    /// The window of the reflected visibility buffer and of `mirror_depth`.
    pub region: &'a MirrorRegion,
    /// View depth of the mirror hit at each front mirror pixel (window-sized).
    pub mirror_depth: &'a [f32],
    pub direct_tris: &'a [RunTri],
    /// The direct triangles' [`ShadeTri`]s where shadow rays are traced (empty otherwise).
    pub direct_full: &'a [ShadeTri],
    pub reflected_tris: &'a [ShadeTri],
    pub shader: &'a ShaderF32<'a>,
}

impl RgbPass<'_> {
    /// Shades every pixel into `rgb` (row-major, the camera's size), in parallel over rows. Mirror
    /// pixels are shaded as seen from the mirror point of the pixel (the mask's exact hit, its
    /// distance kept in f32), and show the environment along the direction reflected about the
    /// quadric's normal there where no object is drawn, as the analysis pass does from its own
    /// f64 intersection.
    pub(super) fn run(&self, rgb: &mut [[f32; 3]]) {
        let w = self.cam.width as usize;
        // Four rows an item.
        const ROWS: usize = 4;
        let items: Vec<_> = rgb.chunks_mut(w * ROWS).enumerate().collect();
        map_spinning(
            items,
            || (),
            |_, (k, rows)| {
                for (r, row) in rows.chunks_mut(w).enumerate() {
                    self.shade_row(k * ROWS + r, row);
                }
            },
        );
    }

    /// Shades the mirror pixels of row `j` from column `i` on that show reflected objects, up to
    /// eight consecutive ones of one material, into `out` (the row from column `i`), eight lanes
    /// wide: each lane's surface point from its triangle's planes, seen from the pixel's exact
    /// mirror point. Returns how many it shaded (0 when pixel `i` is not such a pixel).
    fn shade_reflected_lanes(
        &self,
        j: usize,
        i: usize,
        (u0, du): (Vec3A, Vec3A),
        out: &mut [[f32; 3]],
    ) -> usize {
        let w = self.cam.width as usize;
        let (y, eye) = (j as f32 + 0.5, self.cam.eye.as_vec3a());
        let mut lanes = [[0f32; 8]; 17];
        let (mut n, mut material) = (0, None);
        while n < 8 && i + n < w && self.mirror[j * w + i + n] == MIRROR_FRONT {
            let kr = self.region.index(i + n, j);
            let Some(t) = self.reflected.hit(kr) else {
                break;
            };
            let x = (i + n) as f32 + 0.5;
            let tri = &self.reflected_tris[t as usize];
            let (p, nrm, (u, v), m, [front, back]) = tri.surface_at(self.shader, x, y);
            if material.is_some_and(|first| first != m) {
                break;
            }
            material = Some(m);
            // Seen from the exact mirror point of the pixel.
            let point = eye + (u0 + du * x) * self.mirror_depth[kr];
            let values = [
                p.x, p.y, p.z, nrm.x, nrm.y, nrm.z, u, v, point.x, point.y, point.z, front.x,
                front.y, front.z, back.x, back.y, back.z,
            ];
            for (lane, value) in lanes.iter_mut().zip(values) {
                lane[n] = value;
            }
            n += 1;
        }
        let Some(material) = material else {
            return 0;
        };
        let l = lanes.map(f32x8::from);
        let s = Lanes8 {
            position: [l[0], l[1], l[2]],
            normal: [l[3], l[4], l[5]],
            u: l[6],
            v: l[7],
            viewer: [l[8], l[9], l[10]],
            shadow_lift: [[l[11], l[12], l[13]], [l[14], l[15], l[16]]],
        };
        self.shader.radiance_x8(&s, material, n, &mut out[..n]);
        n
    }

    /// Shades row `j` into `row`.
    fn shade_row(&self, j: usize, row: &mut [[f32; 3]]) {
        let w = self.cam.width as usize;
        let gen = self.cam.rays();
        let eye = self.cam.eye.as_vec3a();
        let y = j as f32 + 0.5;
        // The row's unnormalised camera rays u(x) = u₀ + x ∂ₓu: the mirror point of a pixel is
        // eye + u s, s the view depth the mask kept.
        let u0 = gen.unnormalised(0.0, j as f64 + 0.5);
        let du = gen.unnormalised(1.0, j as f64 + 0.5) - u0;
        let (u0_f32, du_f32) = (u0.as_vec3a(), du.as_vec3a());
        let constant_environment = self.environment.constant().map(|c| c.as_vec3a());
        let mut i = 0;
        while i < w {
            let k = j * w + i;
            // A run of object pixels seen directly through one triangle: shaded 8 wide.
            if self.mirror[k] == MIRROR_NONE {
                if let Some(t) = self.direct.hit(k) {
                    let end = i + run_length(&self.mirror[k..j * w + w], &self.direct.tri[k..], t);
                    self.direct_tris[t as usize].radiance_run(
                        self.direct_full.get(t as usize),
                        self.shader,
                        i,
                        y,
                        eye,
                        &mut row[i..end],
                    );
                    i = end;
                    continue;
                }
            }
            // A run of mirror pixels showing reflected objects: eight lanes at a time.
            let n = self.shade_reflected_lanes(j, i, (u0_f32, du_f32), &mut row[i..]);
            if n > 0 {
                i += n;
                continue;
            }
            let c = match (self.mirror[k], constant_environment) {
                (MIRROR_BACK, _) => Vec3A::splat(0.2),
                // The environment, where it is the same along every direction (and no
                // reflected ray can meet the mirror again).
                (_, Some(c)) if !self.probe.rebounds => c,
                // A mirror pixel showing no object (those that show one were shaded above):
                // the environment along the direction reflected about the quadric's normal at
                // the mirror point (its normal from the quadric's gradient), black where that
                // ray meets the mirror again.
                (MIRROR_FRONT, env) => {
                    let s = self.mirror_depth[self.region.index(i, j)];
                    let u = u0 + du * (i as f64 + 0.5);
                    let point = self.cam.eye + u * s as f64;
                    let normal = self.probe.normal_at(point);
                    let rd = (u - normal * (2.0 * u.dot(normal))).normalize();
                    if self.probe.bounces_again(point, normal, rd) {
                        Vec3A::ZERO
                    } else {
                        env.unwrap_or_else(|| self.environment.radiance(rd).as_vec3a())
                    }
                }
                (_, Some(c)) => c,
                // No object, no mirror.
                _ => self
                    .environment
                    .radiance(gen.direction(i as f64 + 0.5, j as f64 + 0.5))
                    .as_vec3a(),
            };
            row[i] = c.to_array();
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::shade::Shader;
    use glam::{DVec2, DVec3};

    /// A triangle of three vertices of `objects`, at fixed, unequal depths, normals and uv —
    /// or, `flat`, with the plane's normal (0.8, −0.6, 0) at every vertex.
    fn triangle(objects: [u32; 3], flat: bool) -> Vec<RasterVertex> {
        triangle_with_normals(objects, |k| {
            if flat {
                DVec3::new(0.8, -0.6, 0.0)
            } else {
                DVec3::new(0.1 * k as f64, 0.2, 1.0).normalize()
            }
        })
    }

    fn triangle_with_normals(
        objects: [u32; 3],
        normal: impl Fn(usize) -> DVec3,
    ) -> Vec<RasterVertex> {
        let screen = [(4.0, 3.0), (60.5, 9.25), (21.0, 45.5)];
        (0..3)
            .map(|k| RasterVertex {
                screen: DVec2::from(screen[k]),
                view_depth: [2.0, 3.5, 5.0][k],
                source: DVec3::new(0.3 * k as f64, -0.7 + 0.4 * k as f64, 0.2 * (k * k) as f64),
                normal: normal(k),
                uv: [0.1 + 0.35 * k as f64, 0.8 - 0.3 * k as f64],
                object: objects[k],
                ..RasterVertex::default()
            })
            .collect()
    }

    /// A run ends at the first pixel on the mirror or of another triangle (or at the row's
    /// end), eight pixels compared at a time: checked against the pixel-by-pixel count on
    /// seeded rows of every length up to 40, every mask state and a few triangle ids.
    #[test]
    fn run_length_stops_at_the_mirror_and_at_other_triangles() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let states = [MIRROR_NONE, MIRROR_BACK, MIRROR_FRONT];
        for _ in 0..4000 {
            let n = rng.gen_range(0..40);
            // Mostly off the mirror and of triangle 7, so that long runs occur.
            let mirror: Vec<u8> = (0..n)
                .map(|_| {
                    if rng.gen_bool(0.9) {
                        MIRROR_NONE
                    } else {
                        states[rng.gen_range(1..3)]
                    }
                })
                .collect();
            let tri: Vec<u32> = (0..n + 8)
                .map(|_| {
                    if rng.gen_bool(0.9) {
                        7
                    } else {
                        rng.gen_range(0..3)
                    }
                })
                .collect();
            let want = (0..n)
                .take_while(|&k| mirror[k] == MIRROR_NONE && tri[k] == 7)
                .count();
            assert_eq!(run_length(&mirror, &tri, 7), want, "{mirror:?} {tri:?}");
        }
    }

    /// The run path's planes (W and the attribute numerators) shade what the pixel-by-pixel
    /// path's barycentrics shade, lane by lane along runs and pixel by pixel where the
    /// vertices' materials differ (there both choose the vertex of largest weight); a flat
    /// triangle's normal turned once toward the viewer, seen from its front and its back, as
    /// the per-pixel turn does.
    #[test]
    fn run_planes_shade_what_the_barycentrics_shade() {
        // The toy room's point light and its floor (image texture), toy block (checker) and
        // ball (plain colour).
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/toy_room.toml");
        let lit = Scene::load(&path).unwrap();
        // And without lights, where a pixel shows the albedo itself.
        let mut unlit = lit.clone();
        unlit.lights.clear();
        for scene in [lit, unlit] {
            shade_runs_both_ways(&scene);
        }
    }

    fn shade_runs_both_ways(scene: &Scene) {
        let (floor, block, ball) = (0, 5, 7);
        assert_eq!(scene.objects[block].name, "toy block");
        let shader = Shader::new(scene, None);
        let fast = ShaderF32::new(&shader);
        let t = RasterTri {
            v: [0, 1, 2],
            rank: 0,
            flat: crate::forward::SMOOTH,
        };
        let cases = [
            [floor, floor, floor],
            [block; 3],
            [ball; 3],
            [floor, ball, ball],
            [block, floor, floor],
            [ball, block, floor],
        ];
        // In front of the flat triangle's plane and behind it.
        let viewers = [Vec3A::new(3.0, 0.0, 1.0), Vec3A::new(-3.0, 0.0, 1.0)];
        for (objects, flat, viewer) in cases
            .into_iter()
            .flat_map(|o| [false, true].map(|flat| (o, flat)))
            .flat_map(|(o, flat)| viewers.map(|v| (o, flat, v)))
        {
            let objects = objects.map(|o| o as u32);
            let verts = triangle(objects, flat);
            let (run, full) = (
                RunTri::new(&verts, &t, &fast, viewer.as_dvec3()),
                ShadeTri::new(&verts, &t, &fast),
            );
            assert_eq!(run.flat.is_some(), flat);
            // Equal normals that are not the plane's: not flat (the turn and the lights'
            // n · (q − p) would vary over the triangle).
            let tilted = triangle_with_normals(objects, |_| DVec3::new(0.8, -0.6, 0.1).normalize());
            assert!(RunTri::new(&tilted, &t, &fast, viewer.as_dvec3())
                .flat
                .is_none());
            let mut worst = 0f32;
            // Centres inside the triangle and a few just outside it (where both paths
            // extrapolate the same planes).
            for j in 8..30 {
                let y = j as f32 + 0.5;
                let mut row = [[0f32; 3]; 21];
                run.radiance_run(None, &fast, 12, y, viewer, &mut row);
                for (k, got) in row.iter().enumerate() {
                    let x = (12 + k) as f32 + 0.5;
                    let want = full.radiance(&fast, x, y, viewer);
                    let got = Vec3A::from_array(*got);
                    worst = worst.max(
                        ((got - want).abs() / want.abs().max(Vec3A::splat(1e-3))).max_element(),
                    );
                }
            }
            assert!(
                worst < 1e-4,
                "{objects:?} flat {flat} {viewer} {} lights: {worst}",
                scene.lights.len()
            );
        }
    }
}
