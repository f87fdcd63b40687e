//! Stage 2, the direct view: the virtual meshes and particles as the camera sees them.

use super::*;

impl ForwardRenderer<'_> {
    /// The virtual meshes (and particles) as seen directly by the camera, into `verts` and `tris`
    /// (buffers kept across frames).
    pub(super) fn direct_geometry(
        &self,
        cam: &Camera,
        (world, normals, particles): (&[DVec3], &[DVec3], &[[crate::tessellate::Sample; 4]]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) {
        let projector = cam.projector();
        let project = |p: DVec3| projector.project(p).map(|(x, y, z)| (DVec2::new(x, y), z));
        tris.clear();
        // Projected in parallel, in place (the vector is kept across frames).
        verts.resize(world.len(), RasterVertex::default());
        map_into_indexed(world, verts, 2048, |k, p| {
            let (screen, z) = project(*p).unwrap_or((DVec2::NAN, f64::NAN));
            RasterVertex {
                screen,
                view_depth: z,
                depth: z,
                source: *p,
                mirror_point: NONE,
                normal: normals[k],
                uv: self.mesh.uvs[k],
                object: self.mesh.object[k],
                material: self.mesh.material[k],
                error_px: 0.0,
            }
        });
        // Affine pieces are drawn by their corners where those are in front of the camera and
        // within a guard band of one image size around the image: there the rasteriser's fixed
        // point and the f32 shading planes hold such a triangle exactly; elsewhere by smaller
        // lattice rectangles, down to the lattice's cells.
        let (w, h) = (cam.width as f64, cam.height as f64);
        let corner_ok = |k: u32| {
            let v = &verts[k as usize];
            v.view_depth > 0.0
                && (-w..=2.0 * w).contains(&v.screen.x)
                && (-h..=2.0 * h).contains(&v.screen.y)
        };
        let mut inside = Vec::new();
        inside.extend((0..verts.len() as u32).map(&corner_ok));
        let clip = Clip::new(cam);
        let mut lattice = Vec::new();
        self.mesh.direct_triangles(corner_ok, |t| lattice.push(t));
        let first = tris.len();
        for (i, &t) in lattice.iter().enumerate() {
            let flat = match self.flat_object[self.mesh.object[t[0] as usize] as usize] {
                true => i as u32,
                false => SMOOTH,
            };
            let tri = RasterTri {
                v: t,
                rank: 0,
                flat,
            };
            if t.iter().all(|&k| inside[k as usize]) {
                tris.push(tri);
            } else {
                clip.triangle(tri, verts, tris);
            }
        }
        flat_shade(verts, &mut tris[first..], |i| {
            face_normal(lattice[i as usize].map(|k| world[k as usize]))
        });
        let pid = self.scene.objects.len() as u32;
        for q in particles {
            let base = verts.len() as u32;
            for c in q {
                let (screen, z) = project(c.position).unwrap_or((DVec2::NAN, f64::NAN));
                verts.push(RasterVertex {
                    screen,
                    view_depth: z,
                    depth: z,
                    source: c.position,
                    mirror_point: NONE,
                    normal: c.normal,
                    uv: c.uv,
                    object: pid,
                    material: 0,
                    error_px: 0.0,
                });
            }
            for idx in [[0, 1, 2], [0, 2, 3]] {
                let v = idx.map(|i| base + i);
                clip.triangle(
                    RasterTri {
                        v,
                        rank: 0,
                        flat: SMOOTH,
                    },
                    verts,
                    tris,
                );
            }
        }
    }
}

/// The direct view's clipping: the part of a triangle in front of the camera whose image lies
/// in the guard band (one image size around the image), cut exactly in the world by the planes
/// of [`crate::scene::camera::Projector::clip_planes`] (Sutherland–Hodgman), the new corners'
/// source point, normal and uv interpolated along the cut edges (all affine on the triangle)
/// and projected. A triangle reaching behind the camera is so drawn where it is seen, not
/// dropped; one wholly inside is left as it is.
struct Clip {
    projector: crate::scene::camera::Projector,
    planes: [(DVec3, f64); 5],
}

impl Clip {
    fn new(cam: &Camera) -> Self {
        let projector = cam.projector();
        let (w, h) = (cam.width as f64, cam.height as f64);
        // In front by a millionth of the view's distance: the rest of the band bounds the
        // image of what is kept, so its depth can be that small.
        let near = 1e-6 * cam.eye.distance(cam.target);
        let planes = projector.clip_planes((-w, 2.0 * w), (-h, 2.0 * h), near);
        Self { projector, planes }
    }

    /// Appends the visible part of triangle `tri` as a fan (its rank and face kept).
    fn triangle(&self, tri: RasterTri, verts: &mut Vec<RasterVertex>, tris: &mut Vec<RasterTri>) {
        let t = tri.v;
        let side = |v: &RasterVertex, (n, d): (DVec3, f64)| n.dot(v.source) + d;
        let mut poly: Vec<(Option<u32>, RasterVertex)> =
            t.iter().map(|&k| (Some(k), verts[k as usize])).collect();
        for &plane in &self.planes {
            if poly.is_empty() {
                return;
            }
            let mut out = Vec::with_capacity(poly.len() + 1);
            for i in 0..poly.len() {
                let (a, b) = (&poly[i], &poly[(i + 1) % poly.len()]);
                let (fa, fb) = (side(&a.1, plane), side(&b.1, plane));
                if fa >= 0.0 {
                    out.push(*a);
                }
                if (fa >= 0.0) != (fb >= 0.0) {
                    out.push((None, self.between(&a.1, &b.1, fa / (fa - fb))));
                }
            }
            poly = out;
        }
        if poly.len() < 3 {
            return;
        }
        let ids: Vec<u32> = poly
            .into_iter()
            .map(|(k, v)| {
                k.unwrap_or_else(|| {
                    verts.push(v);
                    verts.len() as u32 - 1
                })
            })
            .collect();
        for k in 1..ids.len() - 1 {
            tris.push(RasterTri {
                v: [ids[0], ids[k], ids[k + 1]],
                ..tri
            });
        }
    }

    /// The point at `s` from `a` to `b`, projected.
    fn between(&self, a: &RasterVertex, b: &RasterVertex, s: f64) -> RasterVertex {
        let source = a.source.lerp(b.source, s);
        let (screen, z) = self
            .projector
            .project(source)
            .map_or((DVec2::NAN, f64::NAN), |(x, y, z)| (DVec2::new(x, y), z));
        RasterVertex {
            screen,
            view_depth: z,
            depth: z,
            source,
            normal: a.normal.lerp(b.normal, s).normalize_or(a.normal),
            uv: [0, 1].map(|c| a.uv[c] + s * (b.uv[c] - a.uv[c])),
            ..*a
        }
    }
}
