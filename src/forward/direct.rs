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
        let in_front = |t: &[u32; 3]| t.iter().all(|&k| verts[k as usize].view_depth > 0.0);
        self.mesh.direct_triangles(corner_ok, |t| {
            if in_front(&t) {
                tris.push(RasterTri { v: t, rank: 0 });
            }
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
                if v.iter().all(|&k| verts[k as usize].view_depth > 0.0) {
                    tris.push(RasterTri { v, rank: 0 });
                }
            }
        }
    }
}
