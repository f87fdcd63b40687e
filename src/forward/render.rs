//! One frame of the forward renderer, stage by stage (see the module docs of [`super`]).

use super::*;

impl ForwardRenderer<'_> {
    /// [`ForwardRenderer::render_into`] on a thread of rayon's pool, timed from `t_start`.
    pub(super) fn render_on_worker(&mut self, frame: u32, out: &mut Frame, t_start: Instant) {
        let scene = self.scene;
        let cam = self.camera_at(frame);
        assert_eq!(
            (out.width, out.height),
            (cam.width, cam.height),
            "frame size"
        );
        out.timings.clear();
        out.counters.clear();
        out.camera = Some(cam);
        let mut scratch = std::mem::take(&mut self.scratch);
        // 1. Project the scheduled vertices (under the error rule, when the view changed: every
        // vertex, and the mesh adapted to the view).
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
        let particle_solutions: Vec<[Solved; 4]> = map_spinning(
            particles.iter().collect(),
            || (),
            |_, q| q.map(|c| solve_vertex(scene, self.params, cam.eye, c.position, focal_px)),
        );
        // A refinement's solves are projection too (its vertices' and its tests').
        out.timings.insert(
            "project".into(),
            t0.elapsed().as_secs_f64() + follow_project_s + refine_s,
        );
        out.counters
            .insert("vertices".into(), self.mesh.vertex_count() as u64);
        if let Some(r) = &self.refinement {
            out.timings.insert("refine".into(), refine_s);
            for (k, v) in [
                ("refine_refreshed", self.refined_this_frame as u64),
                ("refine_passes", r.passes as u64),
                ("refine_solves", r.solves),
                ("refine_vertices_added", r.vertices_added),
                ("refine_capped", r.capped as u64),
                ("refine_edges_failing_at_stop", r.edges_failing_at_stop),
            ] {
                out.counters.insert(k.into(), v);
            }
        }
        if let Some(g) = &self.gpu {
            out.counters
                .insert("gpu_vertices_cpu_fallback".into(), g.last.2.iter().sum());
            for (why, n) in crate::gpu::Unsettled::NAMES.iter().zip(g.last.2) {
                out.counters.insert(format!("gpu_unsettled_{why}"), n);
            }
            if let Some(t) = g.last.0 {
                out.timings.insert("project_gpu".into(), t);
            }
            out.timings.insert("project_readback".into(), g.last.1);
            out.counters
                .insert("gpu_raster_failures".into(), g.raster_failures);
        }
        out.counters.insert(
            "vertices_projected".into(),
            due.len() as u64 + 4 * particles.len() as u64,
        );
        out.counters
            .insert("vertices_not_visible".into(), not_visible);
        out.counters
            .insert("vertices_degenerate".into(), degenerate);
        // Flagged by the condition estimate: the numerical error alone could move the image of
        // these vertices' reflections by more than UNRELIABLE_IMAGE_ERROR_PX.
        out.counters
            .insert("vertices_unreliable".into(), unreliable);
        if self.params.precision == Precision::F32 {
            out.counters
                .insert("vertices_f64_fallback".into(), fell_back);
        }

        // 2. Direct view: rasterise the virtual meshes; find the mirror per pixel.
        let t1 = Instant::now();
        let (mut direct_verts, mut direct_tris) = (
            std::mem::take(&mut scratch.direct_verts),
            std::mem::take(&mut scratch.direct_tris),
        );
        self.direct_geometry(
            &cam,
            (&world, &normals, &particles),
            &mut direct_verts,
            &mut direct_tris,
        );
        out.counters
            .insert("direct_triangles".into(), direct_tris.len() as u64);
        let td0 = t1.elapsed().as_secs_f64();
        if let Some(t) = self.draw_visibility(
            (cam.width, cam.height),
            (&direct_verts, &direct_tris),
            (None, false),
            (0..cam.height, 0..cam.width),
            (&mut scratch.prepass[0], &mut scratch.direct),
        ) {
            out.timings.insert("direct_visibility_gpu".into(), t);
        }
        let td1 = t1.elapsed().as_secs_f64();
        let probe = MirrorProbe::new(scene, &cam);
        let region = MirrorRegion::new(&probe, &cam);
        mirror_pixels(
            &probe,
            &cam,
            &region,
            &scratch.direct,
            &mut scratch.mirror,
            &mut scratch.mirror_depth,
        );
        // The stage and its parts (seconds).
        let now = t1.elapsed().as_secs_f64();
        for (name, t) in [
            ("direct", now),
            ("direct_geometry", td0),
            ("direct_visibility", td1 - td0),
            ("mirror_probe", now - td1),
        ] {
            out.timings.insert(name.into(), t);
        }

        // 3. Reflection: the reflected triangles on the mirror pixels.
        let t2 = Instant::now();
        let (mut refl_verts, mut refl_tris) = (
            std::mem::take(&mut scratch.refl_verts),
            std::mem::take(&mut scratch.refl_tris),
        );
        let [dropped_invisible, dropped_branch, cut_at_contour, outline_points] = self
            .reflected_geometry(
                &cam,
                &world,
                &normals,
                (&particles, &particle_solutions),
                &mut refl_verts,
                &mut refl_tris,
            );
        let tg = t2.elapsed().as_secs_f64();
        let painter = self.params.occlusion == Occlusion::Painter;
        // Only the window of rows and columns where the mirror can be seen.
        let (mirror_rows, mirror_cols) = (region.rows.clone(), region.cols.clone());
        if let Some(t) = self.draw_visibility(
            (cam.width, cam.height),
            (&refl_verts, &refl_tris),
            (Some(&scratch.mirror), painter),
            (mirror_rows.clone(), mirror_cols.clone()),
            (&mut scratch.prepass[1], &mut scratch.reflected),
        ) {
            out.timings.insert("reflected_visibility_gpu".into(), t);
        }
        let now = t2.elapsed().as_secs_f64();
        out.timings.insert("raster".into(), now);
        out.timings.insert("reflected_geometry".into(), tg);
        out.timings.insert("reflected_visibility".into(), now - tg);
        out.counters.insert(
            "mirror_window_pixels".into(),
            (mirror_rows.len() * mirror_cols.len()) as u64,
        );
        out.counters
            .insert("triangles_drawn".into(), refl_tris.len() as u64);
        out.counters
            .insert("triangles_dropped_not_visible".into(), dropped_invisible);
        out.counters
            .insert("triangles_dropped_branch".into(), dropped_branch);
        out.counters
            .insert("triangles_cut_at_contour".into(), cut_at_contour);
        out.counters
            .insert("outline_points_solved".into(), outline_points);

        // 4. Shade.
        let t3 = Instant::now();
        // The shadow rays' BVH: its static part built once, its moving part (animation,
        // particles) updated every frame, as the reference's is.
        if scene.effects().shadows {
            let update = match &mut self.shadow_bvh {
                Some(b) => b.update(scene, frame),
                None => {
                    let b = self.shadow_bvh.insert(SceneBvh::build(scene, frame));
                    b.update_time_s
                }
            };
            out.timings.insert("shadow_bvh_update".into(), update);
        }
        let bvh = self.shadow_bvh.as_ref();
        let shader = Shader::new(scene, bvh.map(|b| b as &dyn Occluder));
        if out.outputs == Outputs::Rgb {
            let fast = ShaderF32::new(&shader);
            // In parallel, in place (the vectors are kept across frames); a triangle whose
            // set-up covers no pixel centre is never looked up.
            let [direct_setups, refl_setups] = scratch.prepass.each_ref().map(|p| &p.setups);
            // The direct view's triangles are shaded in runs along rows (with their planes),
            // the reflection's pixel by pixel.
            prepare_drawn(
                &direct_tris,
                direct_setups,
                &mut scratch.shade_direct,
                |t| realtime::RunTri::new(&direct_verts, t, &fast, cam.eye),
            );
            // Shadow rays' lift needs the direct triangles' vertices too.
            if fast.traces_shadows() {
                prepare_drawn(
                    &direct_tris,
                    direct_setups,
                    &mut scratch.shade_direct_full,
                    |t| realtime::ShadeTri::new(&direct_verts, t, &fast),
                );
            } else {
                scratch.shade_direct_full.clear();
            }
            prepare_drawn(&refl_tris, refl_setups, &mut scratch.shade_reflected, |t| {
                realtime::ShadeTri::new(&refl_verts, t, &fast)
            });
            out.timings
                .insert("shade_prepare".into(), t3.elapsed().as_secs_f64());
            realtime::RgbPass {
                cam: &cam,
                environment: &scene.environment,
                probe: &probe,
                mirror: &scratch.mirror,
                direct: &scratch.direct,
                reflected: &scratch.reflected,
                region: &region,
                mirror_depth: &scratch.mirror_depth,
                direct_tris: &scratch.shade_direct,
                direct_full: &scratch.shade_direct_full,
                reflected_tris: &scratch.shade_reflected,
                shader: &fast,
            }
            .run(&mut out.rgb);
        } else {
            let w = cam.width as usize;
            let px = |rgb, mirror, object, source, reflection| PixelSample {
                rgb,
                mirror,
                object,
                source,
                reflection,
                predicted_error_px: f32::NAN,
            };
            let gen = cam.rays();
            let shadows = scene.effects().shadows;
            out.fill(|i, j| {
                let k = j * w + i;
                let (px_x, px_y) = (i as f64 + 0.5, j as f64 + 0.5);
                let sample = match scratch.mirror[k] {
                    MIRROR_FRONT => {
                        let dir = gen.direction(px_x, px_y);
                        let (point, normal) = probe
                            .hit(dir, f64::INFINITY)
                            .map_or((NONE, DVec3::Z), |h| (h.point, h.normal));
                        let kr = region.index(i, j);
                        match scratch.reflected.hit(kr) {
                            Some(t) => {
                                let b = bary_at(&refl_verts, &refl_tris[t as usize], px_x, px_y);
                                let sp =
                                    interpolate(&refl_verts, &refl_tris[t as usize], b, shadows);
                                let tri = &refl_tris[t as usize];
                                let r = interpolate_mirror(&refl_verts, tri, b);
                                PixelSample {
                                    predicted_error_px: tri
                                        .v
                                        .iter()
                                        .map(|&v| refl_verts[v as usize].error_px)
                                        .fold(0.0, f32::max),
                                    ..px(
                                        shader.radiance(&sp, point),
                                        true,
                                        sp.object + 1,
                                        sp.position,
                                        r,
                                    )
                                }
                            }
                            None => {
                                let rd = (dir - normal * (2.0 * dir.dot(normal))).normalize();
                                let rgb = match probe.bounces_again(point, normal, rd) {
                                    true => DVec3::ZERO,
                                    false => scene.environment.radiance(rd),
                                };
                                px(rgb, true, 0, NONE, point)
                            }
                        }
                    }
                    MIRROR_BACK => px(DVec3::splat(0.2), false, 0, NONE, NONE),
                    _ => match scratch.direct.hit(k) {
                        Some(t) => {
                            let b = bary_at(&direct_verts, &direct_tris[t as usize], px_x, px_y);
                            let sp =
                                interpolate(&direct_verts, &direct_tris[t as usize], b, shadows);
                            px(
                                shader.radiance(&sp, cam.eye),
                                false,
                                sp.object + 1,
                                sp.position,
                                NONE,
                            )
                        }
                        None => px(
                            scene.environment.radiance(gen.direction(px_x, px_y)),
                            false,
                            0,
                            NONE,
                            NONE,
                        ),
                    },
                };
                (sample, 0u64)
            });
        }
        out.counters.insert(
            "shadow_rays".into(),
            shader
                .shadow_rays
                .load(std::sync::atomic::Ordering::Relaxed),
        );
        out.timings
            .insert("shade".into(), t3.elapsed().as_secs_f64());
        out.timings
            .insert("total".into(), t_start.elapsed().as_secs_f64());
        scratch.refl_verts = refl_verts;
        scratch.refl_tris = refl_tris;
        scratch.direct_verts = direct_verts;
        scratch.direct_tris = direct_tris;
        out.timings.insert(
            "reflection_update".into(),
            out.timings["project"] + out.timings["raster"],
        );
        self.scratch = scratch;
        self.world = (world, normals);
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
