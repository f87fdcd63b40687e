//! The ray-traced reference: an `obvhs` BVH over the scene's real triangles, the mirror
//! intersected analytically (quadric, extent, face; never tessellated), one exact bounce.
//!
//! Per camera ray: the nearest of the mirror and the triangles. On the mirror's reflective face
//! the ray is reflected exactly, `d' = d − 2 (d·n̂) n̂`, and traced again; a triangle hit is shaded
//! with [`crate::shade`]; a miss shows the environment along the (reflected) direction. A
//! reflected ray that meets the mirror again would need a second bounce, which neither renderer
//! simulates: it is counted (`second_bounce`) and shows black.
//!
//! This is the only module that uses obvhs and its f32 `Vec3A`: the BVH is built and traversed in
//! f32; every candidate triangle is then intersected in f64 with the watertight test of Woop,
//! Benthin and Wald (JCGT 2013) \[WBW13\], so that rays through shared edges never slip through.

use crate::frame::{Frame, PixelSample, NONE};
pub use crate::quadric::MirrorHit;
use crate::quadric::{Mirror, WorldMirror};
use crate::reflect::{Precision, Reflection, Solver, Target};
use crate::scene::{Camera, Scene};
use crate::shade::{Occluder, Shader, SurfacePoint};
use crate::tessellate::{scene_triangles, RealTriangle};
use glam::DVec3;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use std::time::{Duration, Instant};

/// Reference sampling parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceParams {
    /// Stratified samples per pixel for the image (`k × k` with `k = ⌈√spp⌉`, box filter);
    /// attribute buffers always come from the pixel-centre ray.
    pub spp: u32,
    /// `None`: samples at the strata centres (deterministic quadrature). `Some(seed)`: one
    /// uniformly jittered sample per stratum from a generator seeded by (seed, pixel) — an
    /// unbiased estimate whose variance independent seeds can measure (the Mitsuba check).
    pub jitter_seed: Option<u64>,
}

impl Default for TraceParams {
    fn default() -> Self {
        Self {
            spp: 1,
            jitter_seed: None,
        }
    }
}

/// A ray–triangle hit in f64.
#[derive(Clone, Copy, Debug)]
pub struct TriangleHit {
    pub t: f64,
    /// Triangle index in [`SceneBvh::triangles`].
    pub triangle: usize,
    /// Barycentrics of corners 1 and 2.
    pub b1: f64,
    pub b2: f64,
}

/// Watertight ray–triangle intersection \[WBW13\] in f64: `Some((t, b1, b2))` for
/// `t_min < t < t_max`. Edge functions are evaluated in a sheared frame where the ray is the +z
/// axis, so that a ray through an edge shared by two triangles hits exactly one of them (ties go
/// to both, never to neither).
pub fn intersect_watertight(
    o: DVec3,
    d: DVec3,
    tri: &[DVec3; 3],
    t_min: f64,
    t_max: f64,
) -> Option<(f64, f64, f64)> {
    // Permute so that z is the largest direction component, keeping the winding.
    let kz = d.abs().max_position();
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let (sx, sy, sz) = (d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
    let a = tri[0] - o;
    let b = tri[1] - o;
    let c = tri[2] - o;
    let ax = a[kx] - sx * a[kz];
    let ay = a[ky] - sy * a[kz];
    let bx = b[kx] - sx * b[kz];
    let by = b[ky] - sy * b[kz];
    let cx = c[kx] - sx * c[kz];
    let cy = c[ky] - sy * c[kz];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz]);
    let t = t_scaled / det;
    if !(t > t_min && t < t_max) {
        return None;
    }
    Some((t, v / det, w / det))
}

/// A conservative f32 Möller–Trumbore test: false only when the ray clearly misses the triangle
/// (barycentrics beyond a 1e-3 margin, or the hit clearly behind the origin), so that the exact
/// f64 test runs on few candidates. Degenerate or grazing cases pass through to the exact test.
#[inline]
fn prefilter_hit(o: glam::Vec3A, d: glam::Vec3A, t: &[glam::Vec3A; 3]) -> bool {
    let (e1, e2) = (t[1], t[2]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return true;
    }
    let inv = 1.0 / det;
    let s = o - t[0];
    let u = s.dot(p) * inv;
    const M: f32 = 1e-3;
    if !(-M..=1.0 + M).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < -M || u + v > 1.0 + M {
        return false;
    }
    let t = e2.dot(q) * inv;
    t > -1e-3 * (1.0 + s.length())
}

/// The f32 ray of `o + t d` for the BVH's traversal, up to `t_max` widened so that rounding
/// never culls a node the f64 test would hit.
fn widened_ray(o: DVec3, d: DVec3, t_max: f64) -> Ray {
    let far = if t_max.is_finite() {
        (t_max * (1.0 + 1e-5)) as f32
    } else {
        f32::INFINITY
    };
    Ray::new(o.as_vec3a(), d.as_vec3a(), 0.0, far)
}

/// The scene's triangles in a BVH, with the mirror.
pub struct SceneBvh {
    bvh: CwBvh,
    /// Triangles in BVH primitive order.
    pub triangles: Vec<RealTriangle>,
    /// Their corners, compact, for the f64 test.
    positions: Vec<[DVec3; 3]>,
    /// f32 edges for the conservative pre-test: `(v0, v1 − v0, v2 − v0)`.
    prefilter: Vec<[glam::Vec3A; 3]>,
    pub mirror: Mirror,
    world_mirror: WorldMirror,
    /// The mirror's bounding sphere, for a cheap miss test.
    mirror_bounds: (DVec3, f64),
    /// The scene casts shadows: surface points get their shadow-ray lift.
    shadows: bool,
    pub build_time_s: f64,
}

impl SceneBvh {
    /// Builds the BVH over the scene's triangles at `frame` (objects placed, particles alive).
    pub fn build(scene: &Scene, frame: u32) -> Self {
        let start = Instant::now();
        // Triangles the f32 BVH cannot hold (non-finite after conversion) are left out; scene
        // validation keeps every coordinate within ±1e6, so this only guards the library API.
        let tris: Vec<RealTriangle> = scene_triangles(scene, frame)
            .into_iter()
            .filter(|t| t.positions.iter().all(|p| p.as_vec3a().is_finite()))
            .collect();
        let prims: Vec<obvhs::triangle::Triangle> = tris
            .iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: t.positions[0].as_vec3a(),
                v1: t.positions[1].as_vec3a(),
                v2: t.positions[2].as_vec3a(),
            })
            .collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &prims,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let triangles: Vec<RealTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        let positions: Vec<[DVec3; 3]> = triangles.iter().map(|t| t.positions).collect();
        let prefilter = positions
            .iter()
            .map(|p| {
                let a = p[0].as_vec3a();
                [a, (p[1] - p[0]).as_vec3a(), (p[2] - p[0]).as_vec3a()]
            })
            .collect();
        Self {
            bvh,
            triangles,
            positions,
            prefilter,
            mirror: scene.mirror,
            world_mirror: WorldMirror::new(&scene.mirror),
            mirror_bounds: crate::tessellate::mirror_bounds(scene),
            shadows: scene.effects().shadows,
            build_time_s: start.elapsed().as_secs_f64(),
        }
    }

    /// The nearest triangle hit with `t_min < t < t_max` (f64 watertight test on BVH candidates).
    pub fn closest_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<TriangleHit> {
        if self.triangles.is_empty() {
            return None;
        }
        let ray = widened_ray(o, d, t_max);
        let mut best: Option<TriangleHit> = None;
        let mut hit = RayHit::none();
        let mut limit = t_max;
        let (o32, d32) = (o.as_vec3a(), d.as_vec3a());
        self.bvh.ray_traverse(ray, &mut hit, |_, id| {
            if !prefilter_hit(o32, d32, &self.prefilter[id]) {
                return f32::INFINITY;
            }
            match intersect_watertight(o, d, &self.positions[id], t_min, limit) {
                Some((t, b1, b2)) => {
                    limit = t;
                    best = Some(TriangleHit {
                        t,
                        triangle: id,
                        b1,
                        b2,
                    });
                    (t * (1.0 + 1e-5)) as f32
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    /// Whether any triangle is hit with `t_min < t < t_max`: [`SceneBvh::closest_hit`]'s test,
    /// stopped at the first hit (obvhs's `ray_traverse_miss`) — the same answer, without the
    /// search for the nearest.
    pub fn any_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
        if self.triangles.is_empty() {
            return false;
        }
        let ray = widened_ray(o, d, t_max);
        let (o32, d32) = (o.as_vec3a(), d.as_vec3a());
        !self.bvh.ray_traverse_miss(ray, |_, id| {
            if !prefilter_hit(o32, d32, &self.prefilter[id]) {
                return f32::INFINITY;
            }
            match intersect_watertight(o, d, &self.positions[id], t_min, t_max) {
                Some(_) => 0.0,
                None => f32::INFINITY,
            }
        })
    }

    /// The first mirror hit with `t_min < t < t_max` (world ray; the pose is rigid, so `t` is
    /// the same in both frames).
    pub fn mirror_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<MirrorHit> {
        // Rays that pass the bounding sphere (with a 1e-6 relative margin) cannot hit.
        let (c, r) = self.mirror_bounds;
        let oc = c - o;
        let along = oc.dot(d);
        let miss2 = oc.length_squared() - along * along;
        let r_pad = r * (1.0 + 1e-6);
        if miss2 > r_pad * r_pad || along < -r_pad {
            return None;
        }
        self.world_mirror.hit(o, d, t_min, t_max)
    }

    /// The shading attributes at a triangle hit.
    pub fn surface_point(&self, o: DVec3, d: DVec3, h: &TriangleHit) -> SurfacePoint {
        let tri = &self.triangles[h.triangle];
        let b0 = 1.0 - h.b1 - h.b2;
        let n = tri.normals[0] * b0 + tri.normals[1] * h.b1 + tri.normals[2] * h.b2;
        let uv = [
            tri.uvs[0][0] * b0 + tri.uvs[1][0] * h.b1 + tri.uvs[2][0] * h.b2,
            tri.uvs[0][1] * b0 + tri.uvs[1][1] * h.b1 + tri.uvs[2][1] * h.b2,
        ];
        let position = o + d * h.t;
        SurfacePoint {
            position,
            normal: n.normalize(),
            uv,
            object: tri.object,
            material: tri.material,
            shadow_lift: if self.shadows {
                crate::shade::terminator_lift(
                    position,
                    [b0, h.b1, h.b2],
                    tri.positions,
                    tri.normals,
                )
            } else {
                [DVec3::ZERO; 2]
            },
        }
    }
}

impl Occluder for SceneBvh {
    fn occluded(&self, origin: DVec3, direction: DVec3, max_t: f64) -> bool {
        self.mirror_hit(origin, direction, 0.0, max_t).is_some()
            || self.any_hit(origin, direction, 0.0, max_t)
    }
}

/// What one ray sees.
#[derive(Clone, Copy, Debug)]
pub struct RaySample {
    pub rgb: DVec3,
    pub mirror: bool,
    pub object: u32,
    pub source: DVec3,
    pub reflection: DVec3,
    pub rays: u32,
    pub second_bounce: bool,
}

/// Traces one camera ray from `eye` along unit `d`.
pub fn trace_ray(
    scene: &Scene,
    bvh: &SceneBvh,
    shader: &Shader,
    eye: DVec3,
    d: DVec3,
) -> RaySample {
    let obj = bvh.closest_hit(eye, d, 0.0, f64::INFINITY);
    let mir = bvh.mirror_hit(eye, d, 0.0, obj.map_or(f64::INFINITY, |h| h.t));
    let mut s = RaySample {
        rgb: DVec3::ZERO,
        mirror: false,
        object: 0,
        source: NONE,
        reflection: NONE,
        rays: 1,
        second_bounce: false,
    };
    match (mir, obj) {
        (Some(m), _) if m.on_reflective_face => {
            // Reflect exactly and trace the reflected ray.
            s.mirror = true;
            s.reflection = m.point;
            let r = (d - m.normal * (2.0 * d.dot(m.normal))).normalize();
            let eps = 1e-9 * (1.0 + m.point.abs().max_element());
            let o = m.point + m.normal * eps;
            s.rays = 2;
            let hit = bvh.closest_hit(o, r, 0.0, f64::INFINITY);
            let again = bvh.mirror_hit(o, r, 0.0, hit.map_or(f64::INFINITY, |h| h.t));
            if again.is_some() {
                s.second_bounce = true;
                return s;
            }
            match hit {
                Some(h) => {
                    let sp = bvh.surface_point(o, r, &h);
                    s.object = sp.object + 1;
                    s.source = sp.position;
                    s.rgb = shader.radiance(&sp, m.point);
                }
                None => s.rgb = scene.environment.radiance(r),
            }
        }
        // The mirror's back: opaque, unlit grey.
        (Some(_), _) => s.rgb = DVec3::splat(0.2),
        (None, Some(h)) => {
            let sp = bvh.surface_point(eye, d, &h);
            s.object = sp.object + 1;
            s.source = sp.position;
            s.rgb = shader.radiance(&sp, eye);
        }
        (None, None) => s.rgb = scene.environment.radiance(d),
    }
    s
}

/// Ray and second-bounce counts, summed over pixels.
struct Counts(u64, u64);

impl std::iter::Sum for Counts {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Counts(0, 0), |a, b| Counts(a.0 + b.0, a.1 + b.1))
    }
}

impl From<Counts> for (u64, u64) {
    fn from(c: Counts) -> Self {
        (c.0, c.1)
    }
}

/// Renders frame `frame` of the scene by ray tracing (rayon over rows).
pub fn render_reference(scene: &Scene, frame: u32, params: &TraceParams) -> Frame {
    let cam = scene.camera_at(frame);
    let bvh = SceneBvh::build(scene, frame);
    let needs_shadows = scene.effects().shadows;
    let shader = Shader::new(scene, needs_shadows.then_some(&bvh as &dyn Occluder));
    render_with(scene, &cam, &bvh, &shader, params)
}

/// Renders with a prebuilt BVH (benchmarks reuse it).
pub fn render_with(
    scene: &Scene,
    cam: &Camera,
    bvh: &SceneBvh,
    shader: &Shader,
    params: &TraceParams,
) -> Frame {
    let mut frame = Frame::new(cam.width, cam.height);
    render_into(scene, cam, bvh, shader, params, &mut frame);
    frame
}

/// [`render_with`] into an existing frame of the camera's size (reused buffers).
pub fn render_into(
    scene: &Scene,
    cam: &Camera,
    bvh: &SceneBvh,
    shader: &Shader,
    params: &TraceParams,
    frame: &mut Frame,
) {
    assert_eq!(
        (frame.width, frame.height),
        (cam.width, cam.height),
        "frame size"
    );
    frame.camera = Some(*cam);
    frame.timings.clear();
    frame.counters.clear();
    let start = Instant::now();
    let k = (params.spp.max(1) as f64).sqrt().ceil() as u32;
    let gen = cam.rays();
    let (mut rays, second): (u64, u64) = frame
        .fill(|i, j| {
            let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
            let c = trace_ray(scene, bvh, shader, cam.eye, gen.direction(px, py));
            let mut rays = c.rays as u64;
            let rgb = if k <= 1 {
                c.rgb
            } else {
                let mut sum = DVec3::ZERO;
                let mut rng = params.jitter_seed.map(|seed| {
                    use rand::SeedableRng;
                    rand_chacha::ChaCha8Rng::seed_from_u64(
                        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                            ^ (j * cam.width as usize + i) as u64,
                    )
                });
                for a in 0..k {
                    for b in 0..k {
                        let (ox, oy) = match rng.as_mut() {
                            Some(r) => {
                                use rand::Rng;
                                (r.gen::<f64>(), r.gen::<f64>())
                            }
                            None => (0.5, 0.5),
                        };
                        let sx = i as f64 + (a as f64 + ox) / k as f64;
                        let sy = j as f64 + (b as f64 + oy) / k as f64;
                        let s = trace_ray(scene, bvh, shader, cam.eye, gen.direction(sx, sy));
                        rays += s.rays as u64;
                        sum += s.rgb;
                    }
                }
                sum / (k * k) as f64
            };
            let sample = PixelSample {
                rgb,
                mirror: c.mirror,
                object: c.object,
                source: c.source,
                reflection: c.reflection,
                predicted_error_px: f32::NAN,
            };
            (sample, Counts(rays, c.second_bounce as u64))
        })
        .into();
    let shadow = shader
        .shadow_rays
        .load(std::sync::atomic::Ordering::Relaxed);
    rays += shadow;
    frame.counters.insert("shadow_rays".into(), shadow);
    let trace = start.elapsed().as_secs_f64();
    frame.timings.insert("bvh_build".into(), bvh.build_time_s);
    frame.timings.insert("trace".into(), trace);
    frame.counters.insert("rays".into(), rays);
    frame
        .counters
        .insert("triangles".into(), bvh.triangles.len() as u64);
    frame.counters.insert("second_bounce".into(), second);
    frame
        .counters
        .insert("rays_per_s".into(), (rays as f64 / trace.max(1e-9)) as u64);
}

/// Per-vertex ground truth: the exact image positions `(px, py)` of the reflections of the world
/// point `p` seen by `cam`, found by the core reference solver (multistart + polish), each with
/// its mirror point.
pub fn reflection_pixels(mirror: &Mirror, cam: &Camera, p: DVec3) -> Vec<(f64, f64, DVec3)> {
    match mirror.reflection_points(Solver::Reference, Precision::F64, cam.eye, Target::Point(p)) {
        Reflection::Visible(v) => v
            .iter()
            .filter_map(|rp| cam.project(rp.point).map(|(x, y, _)| (x, y, rp.point)))
            .collect(),
        _ => Vec::new(),
    }
}
