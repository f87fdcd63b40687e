//! Shading, shared by both renderers so that a colour difference is never a model difference:
//! the albedo of the material at the surface point's uv times the light, computed only for the
//! effects the scene declares.
//!
//! ```text
//! no lights:  L = albedo(uv)
//! lights:     L = albedo(uv) · (k_a + Σ_l V_l · I_l · max(0, n'·l̂) / d_l²)      (d_l = 1 for directional)
//! ```
//!
//! with `n'` the normal turned toward the viewer (surfaces are two-sided), ambient `k_a = 0.1`,
//! and `V_l` the shadow-ray visibility, traced only for lights with `shadows = true`.

use crate::scene::texture::{Pattern, Texture};
use crate::scene::{LightKind, Material, Scene, Shape};
use glam::{DVec3, Vec3A};

/// Ambient term when the scene has lights.
pub const AMBIENT: f64 = 0.1;

/// A shaded surface point.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub position: DVec3,
    /// Unit (interpolated) normal.
    pub normal: DVec3,
    pub uv: [f64; 2],
    /// Object index (`objects.len()` = particles).
    pub object: u32,
    /// Mesh material (0 = the object's own).
    pub material: u32,
    /// Where this point's shadow rays start, relative to `position`, when lit on the side
    /// `normal` points to (`[0]`) and on the other side (`[1]`): [`terminator_lift`].
    pub shadow_lift: [DVec3; 2],
}

/// The shadow-ray origin of a point interpolated on a triangle of a tessellated curved surface,
/// as a displacement from `p = Σ bᵢ pᵢ`, for the vertex normals `nᵢ` (`[0]`) and for `−nᵢ`
/// (`[1]`, the back side): `p' − p = −Σ bᵢ min(0, (p − pᵢ)·nᵢ) nᵢ`, the point moved onto the
/// vertices' tangent planes where it lies below them (J. Hanika, "Hacking the Shadow
/// Terminator", Ray Tracing Gems II, ch. 4, 2021). A flat facet of a convex surface lies inside
/// it, by up to its sagitta; a shadow ray started on the facet meets the occluder's own, finer
/// tessellation of that surface and leaves lit points dark (the corridor's columns were so, with
/// streaks along the lattice's vertex lines, where the two tessellations touch). The lifted
/// point is outside the surface, by about the same amount. On a flat triangle (equal normals)
/// the lift is zero.
pub fn terminator_lift(
    p: DVec3,
    b: [f64; 3],
    corners: [DVec3; 3],
    normals: [DVec3; 3],
) -> [DVec3; 2] {
    let lift = |side: f64| {
        (0..3)
            .map(|i| {
                let n = normals[i] * side;
                -(n * ((p - corners[i]).dot(n).min(0.0) * b[i]))
            })
            .sum::<DVec3>()
    };
    [lift(1.0), lift(-1.0)]
}

/// Whether a segment toward a light is blocked (objects and the mirror).
pub trait Occluder: Sync {
    fn occluded(&self, origin: DVec3, direction: DVec3, max_t: f64) -> bool;
}

/// The scene's materials and lights.
pub struct Shader<'a> {
    pub scene: &'a Scene,
    pub occluder: Option<&'a dyn Occluder>,
    /// Shadow rays traced so far.
    pub shadow_rays: std::sync::atomic::AtomicU64,
}

impl<'a> Shader<'a> {
    pub fn new(scene: &'a Scene, occluder: Option<&'a dyn Occluder>) -> Self {
        Self {
            scene,
            occluder,
            shadow_rays: std::sync::atomic::AtomicU64::new(0),
        }
    }

    fn material(&self, sp: &SurfacePoint) -> Option<&'a Material> {
        let obj = self.scene.objects.get(sp.object as usize)?;
        Some(match &obj.shape {
            Shape::Mesh(m) => m
                .materials
                .get(sp.material as usize)
                .unwrap_or(&obj.material),
            _ => &obj.material,
        })
    }

    /// Radiance leaving `sp` toward `viewer` (the camera, or the mirror point that sees it).
    pub fn radiance(&self, sp: &SurfacePoint, viewer: DVec3) -> DVec3 {
        let albedo = match self.material(sp) {
            Some(m) => m.albedo(sp.uv[0], sp.uv[1]),
            None => self.scene.emitter.as_ref().map_or(DVec3::ONE, |e| e.color),
        };
        if self.scene.lights.is_empty() {
            return albedo;
        }
        let front = sp.normal.dot(viewer - sp.position) >= 0.0;
        let n = if front { sp.normal } else { -sp.normal };
        let shadow_origin = sp.position + sp.shadow_lift[usize::from(!front)];
        let mut light = DVec3::splat(AMBIENT);
        for l in &self.scene.lights {
            let (dir, dist) = match l.kind {
                LightKind::Point(p) => {
                    let v = p - sp.position;
                    let d = v.length();
                    (v / d, d)
                }
                LightKind::Directional(d) => (-d, f64::INFINITY),
            };
            let cos = n.dot(dir);
            if cos <= 0.0 {
                continue;
            }
            if l.shadows {
                if let Some(occ) = self.occluder {
                    self.shadow_rays
                        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let eps = 1e-7 * (1.0 + sp.position.abs().max_element());
                    // The light's direction and distance from the shading point; the ray from
                    // the lifted one (the lift is far below the distances to lights).
                    if occ.occluded(shadow_origin + n * eps, dir, dist) {
                        continue;
                    }
                }
            }
            let falloff = if dist.is_finite() {
                1.0 / (dist * dist)
            } else {
                1.0
            };
            light += l.intensity * (cos * falloff);
        }
        albedo * light
    }
}

/// [`Shader::radiance`] compiled for the real-time path: the same model, the same texels and
/// weights, in f32 (16-byte vectors), with every object's materials flattened into one table so
/// that a pixel's material is one index. Shadow rays go to the same [`Occluder`] in f64, counted
/// in the same [`Shader::shadow_rays`].
///
/// The forward renderer's RGB frames shaded this way agree with its f64 frames to 1e-4 relative
/// on at least 99.9 % of the pixels of every shipped scene (test
/// `the_real_time_rgb_pass_matches_the_analysis_pass`).
pub struct ShaderF32<'a> {
    shader: &'a Shader<'a>,
    materials: Vec<MaterialF32<'a>>,
    /// Per object, the index of its own material in `materials`; a mesh's materials follow it.
    first_material: Vec<u32>,
    /// Per object, how many mesh materials follow its own.
    mesh_materials: Vec<u32>,
    lights: Vec<LightF32>,
    /// [`ShaderF32::traces_shadows`], fixed for the shader's life.
    traces_shadows: bool,
}

/// A material in f32.
struct MaterialF32<'a> {
    color: Vec3A,
    pattern: PatternF32<'a>,
    lightmap: Option<&'a Texture>,
}

enum PatternF32<'a> {
    Plain,
    Image(&'a Texture),
    Checker { colors: [Vec3A; 2], cells: f32 },
}

/// A light in f32: a point light's position, or a directional light's direction *toward* it.
struct LightF32 {
    point: bool,
    position_or_direction: Vec3A,
    intensity: Vec3A,
    shadows: bool,
}

impl<'a> MaterialF32<'a> {
    fn new(m: &'a Material) -> Self {
        Self {
            color: m.color.as_vec3a(),
            pattern: match &m.pattern {
                Pattern::Plain => PatternF32::Plain,
                Pattern::Image(t) => PatternF32::Image(t),
                Pattern::Checker { colors, cells } => PatternF32::Checker {
                    colors: colors.map(|c| c.as_vec3a()),
                    cells: *cells as f32,
                },
            },
            lightmap: m.lightmap.as_deref(),
        }
    }

    /// [`Material::albedo`] in f32.
    #[inline]
    fn albedo(&self, u: f32, v: f32) -> Vec3A {
        let base = match &self.pattern {
            PatternF32::Plain => self.color,
            PatternF32::Image(t) => self.color * t.sample_f32(u, v),
            PatternF32::Checker { colors, cells } => {
                let parity = ((u * cells).floor() as i64 + (v * cells).floor() as i64) & 1;
                self.color * colors[parity as usize]
            }
        };
        match self.lightmap {
            Some(l) => base * l.sample_f32(u, v),
            None => base,
        }
    }

    /// [`MaterialF32::albedo`] of eight uv pairs, as three channel vectors (R, G, B).
    #[inline]
    fn albedo_x8(&self, u: wide::f32x8, v: wide::f32x8) -> [wide::f32x8; 3] {
        use wide::f32x8;
        let color = self.color.to_array().map(f32x8::splat);
        let mut out = match &self.pattern {
            PatternF32::Plain => color,
            PatternF32::Image(t) => {
                let s = t.sample_x8(u, v);
                std::array::from_fn(|c| color[c] * s[c])
            }
            PatternF32::Checker { colors, cells } => {
                let n = f32x8::splat(*cells);
                let (cu, cv) = ((u * n).floor().to_array(), (v * n).floor().to_array());
                let odd: [bool; 8] =
                    std::array::from_fn(|k| (cu[k] as i64 + cv[k] as i64) & 1 == 1);
                std::array::from_fn(|c| {
                    let pick = f32x8::from(std::array::from_fn::<f32, 8, _>(|k| {
                        colors[odd[k] as usize].to_array()[c]
                    }));
                    color[c] * pick
                })
            }
        };
        if let Some(l) = self.lightmap {
            let s = l.sample_x8(u, v);
            for (o, s) in out.iter_mut().zip(s) {
                *o *= s;
            }
        }
        out
    }
}

impl<'a> ShaderF32<'a> {
    pub fn new(shader: &'a Shader<'a>) -> Self {
        let scene = shader.scene;
        let (mut materials, mut first_material, mut mesh_materials) =
            (Vec::new(), Vec::new(), Vec::new());
        for obj in &scene.objects {
            first_material.push(materials.len() as u32);
            materials.push(MaterialF32::new(&obj.material));
            let extra = match &obj.shape {
                Shape::Mesh(m) => {
                    materials.extend(m.materials.iter().map(MaterialF32::new));
                    m.materials.len()
                }
                _ => 0,
            };
            mesh_materials.push(extra as u32);
        }
        // Particles: the emitter's colour, untextured.
        first_material.push(materials.len() as u32);
        mesh_materials.push(0);
        materials.push(MaterialF32 {
            color: scene
                .emitter
                .as_ref()
                .map_or(DVec3::ONE, |e| e.color)
                .as_vec3a(),
            pattern: PatternF32::Plain,
            lightmap: None,
        });
        let lights: Vec<LightF32> = scene
            .lights
            .iter()
            .map(|l| match l.kind {
                LightKind::Point(p) => LightF32 {
                    point: true,
                    position_or_direction: p.as_vec3a(),
                    intensity: l.intensity.as_vec3a(),
                    shadows: l.shadows,
                },
                LightKind::Directional(d) => LightF32 {
                    point: false,
                    position_or_direction: (-d).as_vec3a(),
                    intensity: l.intensity.as_vec3a(),
                    shadows: l.shadows,
                },
            })
            .collect();
        let traces_shadows = shader.occluder.is_some() && lights.iter().any(|l| l.shadows);
        Self {
            shader,
            materials,
            first_material,
            mesh_materials,
            lights,
            traces_shadows,
        }
    }

    /// The material-table index of `(object, material)` as [`SurfacePoint`] names them: a mesh's
    /// material `k` when it has one, the object's own otherwise (as [`Shader::radiance`] looks
    /// them up); particles (object `objects.len()`) the emitter's colour.
    pub fn material_index(&self, object: u32, material: u32) -> u32 {
        let o = (object as usize).min(self.first_material.len() - 1);
        let first = self.first_material[o];
        if material < self.mesh_materials[o] {
            first + 1 + material
        } else {
            first
        }
    }

    /// [`Shader::radiance`] for the surface point at `position` with unit `normal`, texture
    /// coordinates `(u, v)` and material-table index `material`, seen from `viewer`.
    #[inline]
    pub fn radiance(
        &self,
        position: Vec3A,
        normal: Vec3A,
        (u, v): (f32, f32),
        material: u32,
        viewer: Vec3A,
        shadow_lift: [Vec3A; 2],
    ) -> Vec3A {
        let albedo = self.materials[material as usize].albedo(u, v);
        if self.lights.is_empty() {
            return albedo;
        }
        let front = normal.dot(viewer - position) >= 0.0;
        let n = if front { normal } else { -normal };
        let lift = shadow_lift[usize::from(!front)];
        let mut light = Vec3A::splat(AMBIENT as f32);
        for l in &self.lights {
            let (dir, dist, falloff) = if l.point {
                let to = l.position_or_direction - position;
                let d2 = to.length_squared();
                let d = d2.sqrt();
                (to / d, d, 1.0 / d2)
            } else {
                (l.position_or_direction, f32::INFINITY, 1.0)
            };
            let cos = n.dot(dir);
            if cos <= 0.0 {
                continue;
            }
            if let (true, Some(occ)) = (l.shadows, self.shader.occluder) {
                self.count_shadow_rays(1);
                if Self::occluded(occ, position, lift, n, dir, dist) {
                    continue;
                }
            }
            light += l.intensity * (cos * falloff);
        }
        albedo * light
    }

    /// The shadow ray of [`Shader::radiance`] from `position` lifted by `lift`
    /// ([`terminator_lift`]), in f64 (the caller counts it in [`Shader::shadow_rays`]).
    #[cold]
    fn occluded(
        occ: &dyn Occluder,
        position: Vec3A,
        lift: Vec3A,
        n: Vec3A,
        dir: Vec3A,
        dist: f32,
    ) -> bool {
        let p = position.as_dvec3();
        let eps = 1e-7 * (1.0 + p.abs().max_element());
        occ.occluded(
            p + lift.as_dvec3() + n.as_dvec3() * eps,
            dir.as_dvec3().normalize(),
            dist as f64,
        )
    }

    /// Whether any light casts shadows that an occluder traces (only then do shadow rays need
    /// their origins, [`Lanes8::shadow_lift`]).
    #[inline]
    pub fn traces_shadows(&self) -> bool {
        self.traces_shadows
    }

    /// Adds `n` to [`Shader::shadow_rays`].
    #[inline]
    fn count_shadow_rays(&self, n: u64) {
        if n > 0 {
            self.shader
                .shadow_rays
                .fetch_add(n, std::sync::atomic::Ordering::Relaxed);
        }
    }
}

/// Eight surface points of one material, one per lane (a run of pixels of one triangle, or
/// of mirror pixels showing one material), and the points they are seen from: the input of
/// [`ShaderF32::radiance_x8`].
pub struct Lanes8 {
    pub position: [wide::f32x8; 3],
    /// Unit normals.
    pub normal: [wide::f32x8; 3],
    pub u: wide::f32x8,
    pub v: wide::f32x8,
    /// The viewer of each lane (the camera, or the mirror point the pixel sees it from).
    pub viewer: [wide::f32x8; 3],
    /// [`SurfacePoint::shadow_lift`] of each lane (read only where shadow rays are traced:
    /// zero when [`ShaderF32::traces_shadows`] is false).
    pub shadow_lift: [[wide::f32x8; 3]; 2],
}

/// [`terminator_lift`] of eight points in f32, one per lane (`p` and the barycentrics `b` as
/// channel vectors; the corners and normals splat, one triangle for all lanes).
#[inline]
pub fn terminator_lift_x8(
    p: [wide::f32x8; 3],
    b: [wide::f32x8; 3],
    corners: &[[wide::f32x8; 3]; 3],
    normals: &[[wide::f32x8; 3]; 3],
) -> [[wide::f32x8; 3]; 2] {
    use wide::f32x8;
    [1.0f32, -1.0].map(|side| {
        let mut lift = [f32x8::ZERO; 3];
        for k in 0..3 {
            let nk = normals[k].map(|c| c * f32x8::splat(side));
            let along = (0..3)
                .map(|a| (p[a] - corners[k][a]) * nk[a])
                .fold(f32x8::ZERO, |x, y| x + y)
                .min(f32x8::ZERO)
                * b[k];
            for a in 0..3 {
                lift[a] -= nk[a] * along;
            }
        }
        lift
    })
}

/// [`terminator_lift`] of f32 data (computed in f64).
#[inline]
pub fn terminator_lift_f32(
    p: Vec3A,
    b: Vec3A,
    corners: &[Vec3A; 3],
    normals: &[Vec3A; 3],
) -> [Vec3A; 2] {
    terminator_lift(
        p.as_dvec3(),
        b.as_dvec3().to_array(),
        corners.map(|c| c.as_dvec3()),
        normals.map(|n| n.as_dvec3()),
    )
    .map(|l| l.as_vec3a())
}

/// Writes the first `lanes` (≤ 8) lanes of the channel vectors `rgb` (R, G, B) into `out` as
/// pixels: eight lanes by three 8-wide stores after interleaving in registers (AVX2), fewer lane
/// by lane.
#[inline]
fn store_rgb_x8(rgb: [wide::f32x8; 3], lanes: usize, out: &mut [[f32; 3]]) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if lanes == 8 && out.len() >= 8 {
        use std::arch::x86_64::*;
        // SAFETY: AVX2 is enabled for this build; `out` holds at least 8 pixels = 24 f32, the
        // three unaligned stores' extent.
        unsafe {
            let [r, g, b] = rgb.map(|c| std::mem::transmute::<wide::f32x8, __m256>(c));
            let perm = |v: __m256, idx: [i32; 8]| {
                _mm256_permutevar8x32_ps(v, std::mem::transmute::<[i32; 8], __m256i>(idx))
            };
            // Output vector q holds pixels' channels 8q .. 8q + 7 of r0 g0 b0 r1 g1 b1 …: lane
            // l of it is channel (8q + l) mod 3 of pixel ⌊(8q + l)/3⌋. Each channel is permuted
            // so that its pixels sit in their lanes, then the three are blended.
            let pixel = |q: i32| std::array::from_fn::<i32, 8, _>(|l| (8 * q + l as i32) / 3);
            let out_ptr = out.as_mut_ptr() as *mut f32;
            for q in 0..3 {
                let idx = pixel(q);
                let (pr, pg, pb) = (perm(r, idx), perm(g, idx), perm(b, idx));
                // Blend masks: lane l takes G where (8q + l) mod 3 = 1, B where it is 2.
                let rg = match q {
                    0 => _mm256_blend_ps::<0b1001_0010>(pr, pg),
                    1 => _mm256_blend_ps::<0b0010_0100>(pr, pg),
                    _ => _mm256_blend_ps::<0b0100_1001>(pr, pg),
                };
                let rgb = match q {
                    0 => _mm256_blend_ps::<0b0010_0100>(rg, pb),
                    1 => _mm256_blend_ps::<0b0100_1001>(rg, pb),
                    _ => _mm256_blend_ps::<0b1001_0010>(rg, pb),
                };
                _mm256_storeu_ps(out_ptr.add(8 * q as usize), rgb);
            }
        }
        return;
    }
    let [r, g, b] = rgb.map(|c| c.to_array());
    for (k, o) in out.iter_mut().enumerate().take(lanes) {
        *o = [r[k], g[k], b[k]];
    }
}

impl ShaderF32<'_> {
    /// [`ShaderF32::radiance`] of the first `lanes` (≤ 8) points of `s`, all of material-table
    /// index `material`, each seen from its viewer, into `out`: the light model and the texel
    /// lookups run eight lanes wide, any shadow rays lane by lane.
    pub fn radiance_x8(&self, s: &Lanes8, material: u32, lanes: usize, out: &mut [[f32; 3]]) {
        use wide::{f32x8, CmpGe, CmpGt};
        let albedo = self.materials[material as usize].albedo_x8(s.u, s.v);
        if self.lights.is_empty() {
            store_rgb_x8(albedo, lanes, out);
            return;
        }
        let [px, py, pz] = s.position;
        let [nx, ny, nz] = s.normal;
        // Two-sided: the normal turned toward the viewer.
        let [vx, vy, vz] = s.viewer;
        let facing = nx * (vx - px) + ny * (vy - py) + nz * (vz - pz);
        let sign = facing.cmp_ge(f32x8::ZERO).blend(f32x8::ONE, -f32x8::ONE);
        let (nx, ny, nz) = (nx * sign, ny * sign, nz * sign);
        let ambient = f32x8::splat(AMBIENT as f32);
        let mut light = [ambient; 3];
        for l in &self.lights {
            let q = l.position_or_direction;
            let (cos, falloff, dist) = if l.point {
                let (tx, ty, tz) = (
                    f32x8::splat(q.x) - px,
                    f32x8::splat(q.y) - py,
                    f32x8::splat(q.z) - pz,
                );
                let d2 = tx * tx + ty * ty + tz * tz;
                let d = d2.sqrt();
                ((nx * tx + ny * ty + nz * tz) / d, f32x8::ONE / d2, d)
            } else {
                (
                    nx * q.x + ny * q.y + nz * q.z,
                    f32x8::ONE,
                    f32x8::splat(f32::INFINITY),
                )
            };
            let lit = cos.cmp_gt(f32x8::ZERO);
            let mut weight = lit.blend(cos * falloff, f32x8::ZERO);
            if let (true, Some(occ)) = (l.shadows, self.shader.occluder) {
                let (w, c, d) = (weight.as_array_mut(), cos.to_array(), dist.to_array());
                let (p, n, side) = (
                    [px.to_array(), py.to_array(), pz.to_array()],
                    [nx.to_array(), ny.to_array(), nz.to_array()],
                    sign.to_array(),
                );
                let lifts = s.shadow_lift.map(|l| l.map(|c| c.to_array()));
                let mut traced = 0;
                for k in 0..lanes {
                    if c[k] > 0.0 {
                        traced += 1;
                        let pk = Vec3A::new(p[0][k], p[1][k], p[2][k]);
                        let nk = Vec3A::new(n[0][k], n[1][k], n[2][k]);
                        let lk = &lifts[usize::from(side[k] < 0.0)];
                        let lift = Vec3A::new(lk[0][k], lk[1][k], lk[2][k]);
                        let dir = if l.point { (q - pk) / d[k] } else { q };
                        if Self::occluded(occ, pk, lift, nk, dir, d[k]) {
                            w[k] = 0.0;
                        }
                    }
                }
                // Counted once for the eight lanes, not once a ray on the shared atomic (its
                // cache line moving between the threads): with the first-hit traversal, the
                // corridor's 720p frame went 66–74 → 58–61 ms, the first-hit change alone
                // 64–67 → 62–64 ms (A/B runs on this project's 2-core machine).
                self.count_shadow_rays(traced);
            }
            for (c, i) in light.iter_mut().zip(l.intensity.to_array()) {
                *c = weight.mul_add(f32x8::splat(i), *c);
            }
        }
        store_rgb_x8(std::array::from_fn(|c| albedo[c] * light[c]), lanes, out);
    }

    /// [`ShaderF32::radiance_x8`] along a run of pixels that all show one flat triangle of
    /// material-table index `material`, eight lanes at a time: `surface(c)` gives the
    /// positions and uv of the run's `c`-th eight pixels. On the triangle's plane the unit
    /// normal `normal` (already turned toward the viewer: the two-sided turn is the same at
    /// every point of a plane) and, for each light, n · (q − p) (q a point light's position,
    /// p any point of the plane: here `on_plane`) or n · l (a directional light's) are the same
    /// at every pixel, so they are found once: a pixel costs its distances to the point lights
    /// and its texel lookups. A light the plane faces away from adds nothing. Only where no
    /// shadow rays are traced (the caller's to check). Returns false, shading nothing, where
    /// more than [`FLAT_RUN_LIGHTS`] lights light the plane.
    pub fn radiance_flat_run(
        &self,
        material: u32,
        (normal, on_plane): (Vec3A, Vec3A),
        out: &mut [[f32; 3]],
        mut surface: impl FnMut(usize) -> ([wide::f32x8; 3], wide::f32x8, wide::f32x8),
    ) -> bool {
        use wide::f32x8;
        debug_assert!(!self.traces_shadows());
        let material = &self.materials[material as usize];
        // Per light lighting the plane: n · (q − p) or n · l (positive), and its terms.
        let mut lights = arrayvec::ArrayVec::<_, FLAT_RUN_LIGHTS>::new();
        for l in &self.lights {
            let q = l.position_or_direction;
            let cos = if l.point {
                normal.dot(q - on_plane)
            } else {
                normal.dot(q)
            };
            if cos > 0.0 {
                let terms = (
                    cos,
                    l.point,
                    q.to_array().map(f32x8::splat),
                    l.intensity.to_array().map(f32x8::splat),
                );
                if lights.try_push(terms).is_err() {
                    return false;
                }
            }
        }
        // Unlit scenes show the albedo itself (as `radiance_x8`), lit ones the ambient term
        // and the lights.
        let ambient = f32x8::splat(if self.lights.is_empty() {
            1.0
        } else {
            AMBIENT as f32
        });
        for (c, chunk) in out.chunks_mut(8).enumerate() {
            let (p, u, v) = surface(c);
            let albedo = material.albedo_x8(u, v);
            let mut light = [ambient; 3];
            for (cos, point, q, intensity) in &lights {
                // The point light's cos θ / d · 1/d² = n · (q − p) / d³.
                let weight = if *point {
                    let t = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                    let d2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
                    f32x8::splat(*cos) / (d2 * d2.sqrt())
                } else {
                    f32x8::splat(*cos)
                };
                for (l, i) in light.iter_mut().zip(intensity) {
                    *l = weight.mul_add(*i, *l);
                }
            }
            let len = chunk.len();
            store_rgb_x8(std::array::from_fn(|c| albedo[c] * light[c]), len, chunk);
        }
        true
    }
}

/// The most lights [`ShaderF32::radiance_flat_run`] takes (their terms held in registers or
/// on the stack for the whole run).
pub const FLAT_RUN_LIGHTS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    /// The interleaving store writes each lane's three channels to its pixel, and only the
    /// first `lanes` pixels.
    #[test]
    fn the_eight_lane_store_interleaves_the_channels() {
        let rgb: [wide::f32x8; 3] = std::array::from_fn(|c| {
            std::array::from_fn::<f32, 8, _>(|k| (10 * k + c) as f32).into()
        });
        for lanes in 0..=8 {
            let mut out = [[-1f32; 3]; 9];
            store_rgb_x8(rgb, lanes, &mut out);
            for (k, px) in out.iter().enumerate() {
                let want = if k < lanes {
                    std::array::from_fn(|c| (10 * k + c) as f32)
                } else {
                    [-1.0; 3]
                };
                assert_eq!(*px, want, "{lanes} lanes, pixel {k}");
            }
        }
    }
}
