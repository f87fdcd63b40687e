//! One frame of the forward renderer, stage by stage (see the module docs of [`super`]).

use super::*;

/// Stage 1's result: every vertex of the virtual mesh placed for the frame (world frame) with
/// its normal, and the particles' camera-facing corners with their solves.
struct Placed {
    world: Vec<DVec3>,
    normals: Vec<DVec3>,
    particles: Vec<[crate::tessellate::Sample; 4]>,
    particle_solutions: Vec<[VertexReflections; 4]>,
}

/// Stage 2's result besides the scratch buffers: the mirror as the camera sees it this frame.
struct MirrorView {
    probe: MirrorProbe,
    region: MirrorRegion,
}

impl ForwardRenderer<'_> {
    /// [`ForwardRenderer::render_into`] on a thread of rayon's pool, timed from `t_start`: the
    /// four stages in order, each filling its part of the frame's [`ForwardStats`].
    pub(super) fn render_on_worker(&mut self, frame: u32, out: &mut Frame, t_start: Instant) {
        let cam = self.camera_at(frame);
        assert_eq!(
            (out.width, out.height),
            (cam.width, cam.height),
            "frame size"
        );
        out.stats = FrameStats::None;
        out.camera = Some(cam);
        let mut st = ForwardStats::default();
        let mut scratch = std::mem::take(&mut self.scratch);
        let traffic = self.gpu.as_ref().map(GpuStage::traffic);
        let placed = self.project_stage(frame, &cam, &mut st);
        let view = self.direct_stage(&cam, &placed, &mut scratch, &mut st);
        self.reflection_stage(&cam, &placed, &view, &mut scratch, &mut st);
        self.shade_stage(frame, &cam, &view, &mut scratch, out, &mut st);
        if let (Some(g), Some(before), Some(c)) = (&self.gpu, traffic, &mut st.counters.gpu) {
            c.traffic = g.traffic().since(before);
        }
        st.timings.total = t_start.elapsed().as_secs_f64();
        st.timings.reflection_update = st.timings.project + st.timings.raster;
        out.stats = FrameStats::Forward(st);
        self.scratch = scratch;
        self.world = (placed.world, placed.normals);
    }

    /// Stage 1: project the scheduled vertices (under the error rule, when the view changed: every
    /// vertex, and the mesh adapted to the view) and the particles' corners.
    fn project_stage(&mut self, frame: u32, cam: &Camera, st: &mut ForwardStats) -> Placed {
        let scene = self.scene;
        let followed = self.follow_view(frame);
        let t0 = Instant::now();
        let (mut world, mut normals) = std::mem::take(&mut self.world);
        self.mesh
            .update_world(scene, (self.world_frame, frame), &mut world, &mut normals);
        self.world_frame = Some(frame);
        let focal_px = cam.focal_px();
        let (due, [not_visible, degenerate, fell_back, unreliable]) = match followed {
            Some((.., counts)) => ((0..self.mesh.vertex_count() as u32).collect(), counts),
            None => {
                let due = self
                    .schedule
                    .vertices_for_frame(self.tick_of(frame), cam.eye);
                let counts = self.project_vertices(cam.eye, &world, &due, focal_px);
                (due, counts)
            }
        };
        self.projected_last_frame.clone_from(&due);
        let (follow_project_s, refine_s) = followed.map_or((0.0, 0.0), |f| (f.0, f.1));
        let particles = particle_quads(scene, frame);
        let particle_solutions: Vec<[VertexReflections; 4]> = map_spinning(
            particles.iter().collect(),
            || (),
            |_, q| q.map(|c| solve_vertex(scene, self.params, cam.eye, c.position, focal_px)),
        );
        // A refinement's solves are projection too (its vertices' and its tests').
        st.timings.project = t0.elapsed().as_secs_f64() + follow_project_s + refine_s;
        self.count_projection(st, refine_s);
        let c = &mut st.counters;
        c.vertices_projected = due.len() as u64 + 4 * particles.len() as u64;
        c.vertices_not_visible = not_visible;
        c.vertices_degenerate = degenerate;
        // Flagged by the condition estimate: the numerical error alone could move the image of
        // these vertices' reflections by more than UNRELIABLE_IMAGE_ERROR_PX.
        c.vertices_unreliable = unreliable;
        if self.params.precision == Precision::F32 {
            c.vertices_f64_fallback = Some(fell_back);
        }
        Placed {
            world,
            normals,
            particles,
            particle_solutions,
        }
    }

    /// Stage 1's counts that the renderer's state holds: the mesh, the refinement, the GPU.
    fn count_projection(&self, st: &mut ForwardStats, refine_s: f64) {
        st.counters.vertices = self.mesh.vertex_count() as u64;
        if let Some(r) = &self.refinement {
            st.timings.refine = Some(refine_s);
            st.counters.refine = Some(RefineCounters {
                refreshed: self.refined_this_frame as u64,
                passes: r.passes as u64,
                solves: r.solves,
                tests_unseen: r.tests_unseen,
                vertices_added: r.vertices_added,
                capped: r.capped as u64,
                edges_failing_at_stop: r.edges_failing_at_stop,
            });
        }
        if let Some(g) = &self.gpu {
            st.counters.gpu = Some(GpuCounters {
                raster_failures: g.raster_failures,
                unsettled: g.last.2,
                traffic: Default::default(),
            });
            st.timings.project_gpu = g.last.0;
            st.timings.project_readback = Some(g.last.1);
        }
    }

    /// Stage 2, the direct view: rasterise the virtual meshes; find the mirror per pixel.
    fn direct_stage(
        &mut self,
        cam: &Camera,
        placed: &Placed,
        scratch: &mut Scratch,
        st: &mut ForwardStats,
    ) -> MirrorView {
        let t1 = Instant::now();
        self.direct_geometry(
            cam,
            (&placed.world, &placed.normals, &placed.particles),
            &mut scratch.direct_verts,
            &mut scratch.direct_tris,
        );
        st.counters.direct_triangles = scratch.direct_tris.len() as u64;
        let td0 = t1.elapsed().as_secs_f64();
        st.timings.direct_visibility_gpu = self.draw_visibility(
            (cam.width, cam.height),
            (&scratch.direct_verts, &scratch.direct_tris),
            (None, false),
            (0..cam.height, 0..cam.width),
            (&mut scratch.prepass[0], &mut scratch.direct),
        );
        let td1 = t1.elapsed().as_secs_f64();
        let probe = MirrorProbe::new(self.scene, cam);
        let region = MirrorRegion::new(&probe, cam);
        mirror_pixels(
            &probe,
            cam,
            &region,
            &scratch.direct,
            &mut scratch.mirror,
            &mut scratch.mirror_depth,
        );
        // The stage and its parts (seconds).
        let now = t1.elapsed().as_secs_f64();
        st.timings.direct = now;
        st.timings.direct_geometry = td0;
        st.timings.direct_visibility = td1 - td0;
        st.timings.mirror_probe = now - td1;
        MirrorView { probe, region }
    }

    /// Stage 3, the reflection: the reflected triangles drawn on the mirror pixels (only in the window of
    /// rows and columns where the mirror can be seen).
    fn reflection_stage(
        &mut self,
        cam: &Camera,
        placed: &Placed,
        view: &MirrorView,
        scratch: &mut Scratch,
        st: &mut ForwardStats,
    ) {
        let t2 = Instant::now();
        let [dropped_invisible, dropped_branch, cut_at_contour, outline_points] = self
            .reflected_geometry(
                cam,
                &placed.world,
                &placed.normals,
                (&placed.particles, &placed.particle_solutions),
                &mut scratch.refl_verts,
                &mut scratch.refl_tris,
            );
        let tg = t2.elapsed().as_secs_f64();
        let painter = self.params.occlusion == Occlusion::Painter;
        let (rows, cols) = (view.region.rows.clone(), view.region.cols.clone());
        st.timings.reflected_visibility_gpu = self.draw_visibility(
            (cam.width, cam.height),
            (&scratch.refl_verts, &scratch.refl_tris),
            (Some(&scratch.mirror), painter),
            (rows.clone(), cols.clone()),
            (&mut scratch.prepass[1], &mut scratch.reflected),
        );
        let now = t2.elapsed().as_secs_f64();
        st.timings.raster = now;
        st.timings.reflected_geometry = tg;
        st.timings.reflected_visibility = now - tg;
        let c = &mut st.counters;
        c.mirror_window_pixels = (rows.len() * cols.len()) as u64;
        c.triangles_drawn = scratch.refl_tris.len() as u64;
        c.triangles_dropped_not_visible = dropped_invisible;
        c.triangles_dropped_branch = dropped_branch;
        c.triangles_cut_at_contour = cut_at_contour;
        c.outline_points_solved = outline_points;
    }

    /// Stage 4, shading: the shadow rays' BVH brought to the frame (its static part built once, its
    /// moving part updated every frame, as the reference's is), then the f32 RGB pass or the
    /// f64 pass that fills every output.
    fn shade_stage(
        &mut self,
        frame: u32,
        cam: &Camera,
        view: &MirrorView,
        scratch: &mut Scratch,
        out: &mut Frame,
        st: &mut ForwardStats,
    ) {
        let scene = self.scene;
        let t3 = Instant::now();
        if scene.effects().shadows {
            let update = match &mut self.shadow_bvh {
                Some(b) => b.update(scene, frame),
                None => {
                    let b = self.shadow_bvh.insert(SceneBvh::build(scene, frame));
                    b.update_time_s
                }
            };
            st.timings.shadow_bvh_update = Some(update);
        }
        let bvh = self.shadow_bvh.as_ref();
        let shader = Shader::new(scene, bvh.map(|b| b as &dyn Occluder));
        if out.outputs == Outputs::Rgb {
            let fast = ShaderF32::new(&shader);
            prepare_rgb(cam, &fast, scratch);
            st.timings.shade_prepare = Some(t3.elapsed().as_secs_f64());
            realtime::RgbPass {
                cam,
                environment: &scene.environment,
                probe: &view.probe,
                mirror: &scratch.mirror,
                direct: &scratch.direct,
                reflected: &scratch.reflected,
                region: &view.region,
                mirror_depth: &scratch.mirror_depth,
                direct_tris: &scratch.shade_direct,
                direct_full: &scratch.shade_direct_full,
                reflected_tris: &scratch.shade_reflected,
                shader: &fast,
            }
            .run(&mut out.rgb);
        } else {
            let pass = FullShade {
                scene,
                cam,
                gen: cam.rays(),
                view,
                scratch,
                shader: &shader,
                shadows: scene.effects().shadows,
            };
            out.fill(|i, j| (pass.pixel(i, j), 0u64));
        }
        st.counters.shadow_rays = shader
            .shadow_rays
            .load(std::sync::atomic::Ordering::Relaxed);
        st.timings.shade = t3.elapsed().as_secs_f64();
    }
}

/// The f32 RGB pass's triangles prepared, in parallel and in place (the vectors are kept across
/// frames); a triangle whose set-up covers no pixel centre is never looked up. The direct view's
/// triangles are shaded in runs along rows (with their planes), the reflection's pixel by pixel.
fn prepare_rgb(cam: &Camera, fast: &ShaderF32, scratch: &mut Scratch) {
    let [direct_setups, refl_setups] = scratch.prepass.each_ref().map(|p| &p.setups);
    let (direct_verts, direct_tris) = (&scratch.direct_verts, &scratch.direct_tris);
    prepare_drawn(direct_tris, direct_setups, &mut scratch.shade_direct, |t| {
        realtime::RunTri::new(direct_verts, t, fast, cam.eye)
    });
    // Shadow rays' lift needs the direct triangles' vertices too.
    if fast.traces_shadows() {
        prepare_drawn(
            direct_tris,
            direct_setups,
            &mut scratch.shade_direct_full,
            |t| realtime::ShadeTri::new(direct_verts, t, fast),
        );
    } else {
        scratch.shade_direct_full.clear();
    }
    let refl_verts = &scratch.refl_verts;
    prepare_drawn(
        &scratch.refl_tris,
        refl_setups,
        &mut scratch.shade_reflected,
        |t| realtime::ShadeTri::new(refl_verts, t, fast),
    );
}

/// The f64 shading pass that fills every output of a pixel: on the mirror's front the
/// reflected triangle drawn there (or the environment in the reflected direction, black where
/// the ray meets the mirror again), on its back grey, elsewhere the direct view's triangle or the
/// environment.
struct FullShade<'a> {
    scene: &'a Scene,
    cam: &'a Camera,
    gen: crate::scene::camera::RayGenerator,
    view: &'a MirrorView,
    scratch: &'a Scratch,
    shader: &'a Shader<'a>,
    /// The scene traces shadow rays (its effects, looked up once a frame).
    shadows: bool,
}

/// A pixel's outputs with no predicted error.
fn sample(rgb: DVec3, mirror: bool, object: u32, source: DVec3, reflection: DVec3) -> PixelSample {
    PixelSample {
        rgb,
        mirror,
        object,
        source,
        reflection,
        predicted_error_px: f32::NAN,
    }
}

impl FullShade<'_> {
    /// Pixel `(i, j)`'s outputs.
    fn pixel(&self, i: usize, j: usize) -> PixelSample {
        let s = self.scratch;
        let k = j * self.cam.width as usize + i;
        let (px_x, px_y) = (i as f64 + 0.5, j as f64 + 0.5);
        match s.mirror[k] {
            MIRROR_FRONT => self.mirror_pixel(i, j, (px_x, px_y)),
            MIRROR_BACK => sample(DVec3::splat(0.2), false, 0, NONE, NONE),
            _ => match s.direct.hit(k) {
                Some(t) => {
                    let tri = &s.direct_tris[t as usize];
                    let b = bary_at(&s.direct_verts, tri, px_x, px_y);
                    let sp = interpolate(&s.direct_verts, tri, b, self.shadows);
                    let rgb = self.shader.radiance(&sp, self.cam.eye);
                    sample(rgb, false, sp.object + 1, sp.position, NONE)
                }
                None => {
                    let rgb = self
                        .scene
                        .environment
                        .radiance(self.gen.direction(px_x, px_y));
                    sample(rgb, false, 0, NONE, NONE)
                }
            },
        }
    }

    /// A pixel on the mirror's front: the reflected triangle drawn there, with the worst
    /// predicted error of its vertices; else the environment in the reflected direction.
    fn mirror_pixel(&self, i: usize, j: usize, (px_x, px_y): (f64, f64)) -> PixelSample {
        let s = self.scratch;
        let dir = self.gen.direction(px_x, px_y);
        let (point, normal) = self
            .view
            .probe
            .hit(dir, f64::INFINITY)
            .map_or((NONE, DVec3::Z), |h| (h.point, h.normal));
        let Some(t) = s.reflected.hit(self.view.region.index(i, j)) else {
            let rd = (dir - normal * (2.0 * dir.dot(normal))).normalize();
            let rgb = match self.view.probe.bounces_again(point, normal, rd) {
                true => DVec3::ZERO,
                false => self.scene.environment.radiance(rd),
            };
            return sample(rgb, true, 0, NONE, point);
        };
        let tri = &s.refl_tris[t as usize];
        let b = bary_at(&s.refl_verts, tri, px_x, px_y);
        let sp = interpolate(&s.refl_verts, tri, b, self.shadows);
        let r = interpolate_mirror(&s.refl_verts, tri, b);
        PixelSample {
            predicted_error_px: tri
                .v
                .iter()
                .map(|&v| s.refl_verts[v as usize].error_px)
                .fold(0.0, f32::max),
            ..sample(
                self.shader.radiance(&sp, point),
                true,
                sp.object + 1,
                sp.position,
                r,
            )
        }
    }
}

impl ForwardRenderer<'_> {
    /// A visibility pass: on the GPU's rasteriser when the renderer has a GPU stage (its GPU
    /// time returned where measured; a GPU error falls back to the CPU for this pass, counted in
    /// `gpu_raster_failures`), else on the CPU's.
    fn draw_visibility(
        &mut self,
        size: (u32, u32),
        (verts, tris): (&[RasterVertex], &[RasterTri]),
        (mask, painter): (Option<&[u8]>, bool),
        window: (std::ops::Range<u32>, std::ops::Range<u32>),
        (prepass, buf): (&mut Prepass, &mut Visible),
    ) -> Option<f64> {
        if let Some(g) = &mut self.gpu {
            match visibility_gpu(
                (g.ctx, &g.rasterizer),
                size,
                verts,
                tris,
                mask,
                painter,
                window.clone(),
                prepass,
                buf,
            ) {
                Ok(t) => return t,
                Err(_) => g.raster_failures += 1,
            }
        }
        visibility(size.0, verts, tris, mask, painter, window, prepass, buf);
        None
    }
}
