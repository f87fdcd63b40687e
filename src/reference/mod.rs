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

use crate::frame::{Frame, FrameStats, PixelSample, TraceCounters, TraceStats, TraceTimings, NONE};
pub use crate::quadric::MirrorHit;
use crate::quadric::{Mirror, WorldMirror};
use crate::reflect::Options;
use crate::reflect::{Precision, Reflections, Solver, Target};
use crate::scene::{Camera, Scene};
use crate::shade::{Occluder, Shader, SurfacePoint};
use crate::tessellate::{
    particle_triangles, scene_triangles, triangles_of_object, RealTriangle, REFERENCE_CURVED_LEVEL,
};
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
    /// The BVH part (static, moving) and the triangle's index in it.
    pub part: u32,
    pub triangle: usize,
    /// The triangle's index in the frame's [`scene_triangles`].
    pub key: u32,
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

/// One BVH over a share of the scene's triangles (a bottom-level structure).
struct Part {
    bvh: CwBvh,
    /// Triangles in BVH primitive order.
    triangles: Vec<RealTriangle>,
    /// Their corners, compact, for the f64 test.
    positions: Vec<[DVec3; 3]>,
    /// f32 edges for the conservative pre-test: `(v0, v1 − v0, v2 − v0)`.
    prefilter: Vec<[glam::Vec3A; 3]>,
    /// Each triangle's index in [`scene_triangles`]'s list for the frame: of two hits at the
    /// same distance (a ray through a shared edge) the lower index wins, so that the image does
    /// not depend on how the triangles are split into parts or ordered in a BVH.
    keys: Vec<u32>,
}

impl Part {
    /// A BVH over `tris`, each with its scene-wide index. Triangles the f32 BVH cannot hold
    /// (non-finite after conversion) are left out; scene validation keeps every coordinate
    /// within ±1e6, so this only guards the library API.
    fn build(tris: Vec<(u32, RealTriangle)>) -> Self {
        let tris: Vec<(u32, RealTriangle)> = tris
            .into_iter()
            .filter(|(_, t)| t.positions.iter().all(|p| p.as_vec3a().is_finite()))
            .collect();
        let prims: Vec<obvhs::triangle::Triangle> = tris
            .iter()
            .map(|(_, t)| obvhs::triangle::Triangle {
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
        let order = |i: &u32| tris[*i as usize];
        let (keys, triangles): (Vec<u32>, Vec<RealTriangle>) =
            bvh.primitive_indices.iter().map(order).unzip();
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
            keys,
        }
    }

    /// Lowers `best` (`(t, key)` order) to this part's nearest hit with `t_min < t < t_max`.
    fn closest_hit(
        &self,
        (o, d): (DVec3, DVec3),
        (t_min, t_max): (f64, f64),
        part: u32,
        best: &mut Option<TriangleHit>,
    ) {
        if self.triangles.is_empty() {
            return;
        }
        let limit = best.map_or(t_max, |b| b.t);
        let ray = widened_ray(o, d, limit);
        let mut hit = RayHit::none();
        let (o32, d32) = (o.as_vec3a(), d.as_vec3a());
        self.bvh.ray_traverse(ray, &mut hit, |_, id| {
            if !prefilter_hit(o32, d32, &self.prefilter[id]) {
                return f32::INFINITY;
            }
            let Some((t, b1, b2)) = intersect_watertight(o, d, &self.positions[id], t_min, t_max)
            else {
                return f32::INFINITY;
            };
            let key = self.keys[id];
            if best.is_none_or(|b| t < b.t || (t == b.t && key < b.key)) {
                *best = Some(TriangleHit {
                    t,
                    part,
                    triangle: id,
                    key,
                    b1,
                    b2,
                });
                return (t * (1.0 + 1e-5)) as f32;
            }
            f32::INFINITY
        });
    }

    /// Whether any of this part's triangles is hit with `t_min < t < t_max` (obvhs's
    /// `ray_traverse_miss`: stopped at the first).
    fn any_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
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
}

/// The scene's triangles in BVHs, with the mirror: the **static part** (every object without an
/// animation) in a BVH built once per scene, and the **moving part** (the animated objects and
/// the particles, which face the camera and are born and die) in a BVH of its own, rebuilt for
/// each frame by [`SceneBvh::update`]. A ray is traversed through both with one shrinking
/// distance limit — the two-instance top level that obvhs's author recommends on the CPU over
/// its combined TLAS/BLAS traversal. Hits are ordered by `(t, index in the frame's
/// [`scene_triangles`])`, so the image equals that of one BVH over every triangle, rebuilt for
/// the frame ([`SceneBvh::build_whole`]; tests/render.rs checks every shipped scene's path).
pub struct SceneBvh {
    /// `[static, moving]`, or one part with everything ([`SceneBvh::build_whole`]).
    parts: Vec<Part>,
    /// The animated objects' indices and their first index in [`scene_triangles`]'s list.
    moving_objects: Vec<(usize, u32)>,
    /// The particles' first index in that list (after every object's triangles).
    particles_first: u32,
    /// Whether the moving part has anything to rebuild (animated objects or an emitter).
    moves: bool,
    pub mirror: Mirror,
    world_mirror: WorldMirror,
    /// The mirror's bounding sphere, for a cheap miss test.
    mirror_bounds: (DVec3, f64),
    /// The scene casts shadows: surface points get their shadow-ray lift.
    shadows: bool,
    /// The one-off build (s): the static part's BVH (the whole scene's for
    /// [`SceneBvh::build_whole`]).
    pub build_time_s: f64,
    /// The last [`SceneBvh::update`] (s): the moving part's BVH for its frame; 0 when nothing
    /// moves.
    pub update_time_s: f64,
}

impl SceneBvh {
    /// The static part's BVH (built once) and the moving part's for `frame`.
    pub fn build(scene: &Scene, frame: u32) -> Self {
        let start = Instant::now();
        let (mut fixed, mut moving_objects, mut first) = (Vec::new(), Vec::new(), 0u32);
        for (k, obj) in scene.objects.iter().enumerate() {
            let tris = triangles_of_object(obj, frame, REFERENCE_CURVED_LEVEL);
            if obj.animation.is_some() {
                moving_objects.push((k, first));
            } else {
                fixed.extend((first..).zip(tris.iter().copied()));
            }
            first += tris.len() as u32;
        }
        let mut bvh = Self::with_parts(scene, vec![Part::build(fixed)]);
        bvh.moves = !moving_objects.is_empty() || scene.emitter.is_some();
        bvh.moving_objects = moving_objects;
        bvh.particles_first = first;
        bvh.build_time_s = start.elapsed().as_secs_f64();
        bvh.update(scene, frame);
        bvh
    }

    /// One BVH over every triangle of `frame`, built from scratch: what a renderer without a
    /// static part would do each frame (the check that [`SceneBvh::update`] changes no pixel).
    pub fn build_whole(scene: &Scene, frame: u32) -> Self {
        let start = Instant::now();
        let tris = (0..).zip(scene_triangles(scene, frame)).collect();
        let mut bvh = Self::with_parts(scene, vec![Part::build(tris)]);
        bvh.build_time_s = start.elapsed().as_secs_f64();
        bvh
    }

    fn with_parts(scene: &Scene, parts: Vec<Part>) -> Self {
        Self {
            parts,
            moving_objects: Vec::new(),
            particles_first: 0,
            moves: false,
            mirror: scene.mirror,
            world_mirror: WorldMirror::new(&scene.mirror),
            mirror_bounds: crate::tessellate::mirror_bounds(scene),
            shadows: scene.effects().shadows,
            build_time_s: 0.0,
            update_time_s: 0.0,
        }
    }

    /// Rebuilds the moving part for `frame` (the animated objects placed, the particles alive
    /// and facing that frame's camera); the static part is kept. Returns the seconds it took (0
    /// when nothing moves), also left in [`SceneBvh::update_time_s`].
    pub fn update(&mut self, scene: &Scene, frame: u32) -> f64 {
        if !self.moves {
            self.update_time_s = 0.0;
            return 0.0;
        }
        let start = Instant::now();
        let mut tris = Vec::new();
        for &(k, first) in &self.moving_objects {
            let own = triangles_of_object(&scene.objects[k], frame, REFERENCE_CURVED_LEVEL);
            tris.extend((first..).zip(own));
        }
        tris.extend((self.particles_first..).zip(particle_triangles(scene, frame)));
        let part = Part::build(tris);
        self.parts.truncate(1);
        self.parts.push(part);
        self.update_time_s = start.elapsed().as_secs_f64();
        self.update_time_s
    }

    /// How many triangles the BVHs hold.
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.triangles.len()).sum()
    }

    /// The nearest triangle hit with `t_min < t < t_max` (f64 watertight test on BVH candidates;
    /// of equally near hits, the one first in the frame's [`scene_triangles`]).
    pub fn closest_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<TriangleHit> {
        let mut best = None;
        for (k, part) in self.parts.iter().enumerate() {
            part.closest_hit((o, d), (t_min, t_max), k as u32, &mut best);
        }
        best
    }

    /// Whether any triangle is hit with `t_min < t < t_max`: [`SceneBvh::closest_hit`]'s test,
    /// stopped at the first hit — the same answer, without the search for the nearest.
    pub fn any_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
        self.parts.iter().any(|p| p.any_hit(o, d, t_min, t_max))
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
        let tri = &self.parts[h.part as usize].triangles[h.triangle];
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

/// Renders frame `frame` of the scene by ray tracing (rayon over rows), building its BVHs first
/// (a one-off render; along a path, [`ReferenceRenderer`] keeps the static part).
pub fn render_reference(scene: &Scene, frame: u32, params: &TraceParams) -> Frame {
    ReferenceRenderer::new(scene, frame, *params).render(frame)
}

/// The reference along a camera path: the static part's BVH built once, the moving part
/// updated for each frame ([`SceneBvh::update`]). A frame's cost is that update plus the trace
/// (timings `bvh_update`, `trace`; the one-off `bvh_build` beside them).
pub struct ReferenceRenderer<'a> {
    scene: &'a Scene,
    pub bvh: SceneBvh,
    pub params: TraceParams,
    /// The frame that construction placed the moving part at, until it is rendered.
    fresh: Option<u32>,
}

impl<'a> ReferenceRenderer<'a> {
    /// Builds the BVHs for `frame` (the moving part placed there).
    pub fn new(scene: &'a Scene, frame: u32, params: TraceParams) -> Self {
        Self {
            scene,
            bvh: SceneBvh::build(scene, frame),
            params,
            fresh: Some(frame),
        }
    }

    /// Renders `frame` (see [`ReferenceRenderer::render_into`]).
    pub fn render(&mut self, frame: u32) -> Frame {
        let cam = self.scene.camera_at(frame);
        let mut out = Frame::new(cam.width, cam.height);
        self.render_into(frame, &mut out);
        out
    }

    /// Renders `frame` into `out`: the moving part updated for it (every frame of a scene where
    /// something moves pays the update, also a frame rendered again), then traced.
    pub fn render_into(&mut self, frame: u32, out: &mut Frame) {
        // The update at construction placed `frame` already: counted, not done twice.
        let update = match self.fresh.take() {
            Some(placed) if placed == frame => self.bvh.update_time_s,
            _ => self.bvh.update(self.scene, frame),
        };
        let cam = self.scene.camera_at(frame);
        let shader = self.shader();
        render_into(self.scene, &cam, &self.bvh, &shader, &self.params, out);
        if let FrameStats::Trace(t) = &mut out.stats {
            t.timings.bvh_update = update;
        }
    }

    /// The seconds that tracing only the pixels `mirror` marks takes at `frame` (placed by the
    /// last render) (their
    /// camera rays, the reflected rays and the shadow rays of what those see): the work that
    /// forward projection replaces. `mirror` is a frame's mirror mask, row-major.
    pub fn mirror_part_time(&self, frame: u32, mirror: &[bool]) -> f64 {
        let cam = self.scene.camera_at(frame);
        let shader = self.shader();
        let gen = cam.rays();
        let w = cam.width as usize;
        let rows: Vec<(usize, &[bool])> = mirror.chunks(w).enumerate().collect();
        let start = Instant::now();
        let sum: f64 = crate::parallel::map_spinning(
            rows,
            || (),
            |_, (j, row)| {
                row.iter()
                    .enumerate()
                    .filter(|(_, &m)| m)
                    .map(|(i, _)| {
                        let (s, _) = pixel_sample(
                            self.scene,
                            &self.bvh,
                            &shader,
                            &cam,
                            &gen,
                            &self.params,
                            (i, j),
                        );
                        s.rgb.x
                    })
                    .sum::<f64>()
            },
        )
        .into_iter()
        .sum();
        std::hint::black_box(sum);
        start.elapsed().as_secs_f64()
    }

    fn shader(&self) -> Shader<'_> {
        let occluder = self
            .scene
            .effects()
            .shadows
            .then_some(&self.bvh as &dyn Occluder);
        Shader::new(self.scene, occluder)
    }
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

/// One pixel `(i, j)`: the pixel-centre ray's attributes, and the image from `params.spp`
/// stratified samples; with its ray and second-bounce counts.
fn pixel_sample(
    scene: &Scene,
    bvh: &SceneBvh,
    shader: &Shader,
    cam: &Camera,
    gen: &crate::scene::camera::RayGenerator,
    params: &TraceParams,
    (i, j): (usize, usize),
) -> (PixelSample, Counts) {
    let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
    let k = (params.spp.max(1) as f64).sqrt().ceil() as u32;
    let c = trace_ray(scene, bvh, shader, cam.eye, gen.direction(px, py));
    let mut rays = c.rays as u64;
    let rgb = if k <= 1 {
        c.rgb
    } else {
        let mut sum = DVec3::ZERO;
        let mut rng = params.jitter_seed.map(|seed| {
            use rand::SeedableRng;
            rand_chacha::ChaCha8Rng::seed_from_u64(
                seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (j * cam.width as usize + i) as u64,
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
}

/// [`render_with`] into an existing frame of the camera's size (reused buffers). Timings:
/// `trace`, and the BVH's one-off `bvh_build`.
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
    frame.stats = FrameStats::None;
    let start = Instant::now();
    let gen = cam.rays();
    let (mut rays, second): (u64, u64) = frame
        .fill(|i, j| pixel_sample(scene, bvh, shader, cam, &gen, params, (i, j)))
        .into();
    let shadow = shader
        .shadow_rays
        .load(std::sync::atomic::Ordering::Relaxed);
    rays += shadow;
    let trace = start.elapsed().as_secs_f64();
    frame.stats = FrameStats::Trace(TraceStats {
        timings: TraceTimings {
            bvh_build: bvh.build_time_s,
            // A prebuilt BVH: nothing updated for this frame ([`ReferenceRenderer`] sets it).
            bvh_update: 0.0,
            trace,
        },
        counters: TraceCounters {
            rays,
            rays_per_s: (rays as f64 / trace.max(1e-9)) as u64,
            second_bounce: second,
            shadow_rays: shadow,
            triangles: bvh.triangle_count() as u64,
        },
    });
}

/// Per-vertex ground truth: the exact image positions `(px, py)` of the reflections of the world
/// point `p` seen by `cam`, found by the core reference solver (multistart + polish), each with
/// its mirror point.
pub fn reflection_pixels(mirror: &Mirror, cam: &Camera, p: DVec3) -> Vec<(f64, f64, DVec3)> {
    match mirror.reflections(
        cam.eye,
        Target::Point(p),
        &Options::new(Solver::Reference, Precision::F64),
    ) {
        Reflections::Visible(v) => v
            .iter()
            .filter_map(|rp| cam.project(rp.point).map(|(x, y, _)| (x, y, rp.point)))
            .collect(),
        _ => Vec::new(),
    }
}
