//! Stage 3, the reflection: the reflected triangles of every consistent solution branch, cut
//! at the mirror's contour and drawn past its rim where needed ([`super::rim`]).

use super::*;

/// A virtual vertex's attributes: position, normal, uv, object, material.
type Attributes = (DVec3, DVec3, [f64; 2], u32, u32);

impl ForwardRenderer<'_> {
    /// The reflected triangles into `verts` and `tris` (cleared first; their allocations are
    /// kept from frame to frame): one per consistent branch of each virtual triangle, the
    /// triangles at the mirror's boundary drawn through points past the rim or cut at the
    /// contour ([`rim`]). Returns the triangles dropped because a vertex has no reflection
    /// point (and the triangle could not be cut), because its vertices' branches do not match,
    /// the triangles cut at the contour, and the outline points solved.
    pub(super) fn reflected_geometry(
        &self,
        cam: &Camera,
        world: &[DVec3],
        normals: &[DVec3],
        particles: (&[[crate::tessellate::Sample; 4]], &[[VertexReflections; 4]]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) -> [u64; 4] {
        verts.clear();
        tris.clear();
        let mut rf = Reflecting::new(self, cam, (world, normals), particles, verts);
        let tri_notch = rf.find_notches(verts);
        let mut emitted = rf.emit_all(&tri_notch, verts, tris);
        let contour = rf.contour_cuts(&emitted.to_cut, verts);
        let polygons: Vec<Option<Polygon>> = map_spinning(
            emitted.to_cut.clone(),
            || (),
            |_, (t, _)| rf.cut_polygon(t, verts, &contour),
        );
        let split: Vec<(Option<DVec3>, [EdgeSplits; 3])> = map_spinning(
            emitted.to_split.clone(),
            || (),
            |_, k| rf.outline_splits(k, verts),
        );
        let mut outline_points = 0u64;
        for (&k, (centroid, edges)) in emitted.to_split.iter().zip(split) {
            outline_points += rf.fan_outline(k, (centroid, edges), verts, tris);
        }
        let mut cut_triangles = 0u64;
        for (&(t, flat), poly) in emitted.to_cut.iter().zip(polygons) {
            match poly.filter(|p| p.corners.len() >= 3) {
                Some(poly) => {
                    cut_triangles += 1;
                    rf.fan_cut(t, flat, poly, verts, tris);
                }
                None => emitted.dropped_invisible += 1,
            }
        }
        tris.retain(|t| t.v.iter().all(|&k| verts[k as usize].view_depth > 0.0));
        if self.params.occlusion == Occlusion::Painter {
            tris.sort_by_key(|t| t.rank);
        }
        flat_shade(verts, tris, |k| {
            face_normal(self.mesh.triangles[k as usize].map(|v| world[v as usize]))
        });
        [
            emitted.dropped_invisible,
            emitted.dropped_branch,
            cut_triangles,
            outline_points,
        ]
    }
}

/// What [`Reflecting::emit_all`] drew, set aside and dropped.
struct Emitted {
    /// Triangles with some vertices without a point, the others with one each: cut at the
    /// contour (virtual vertices, flat-shading number).
    to_cut: Vec<([usize; 3], u32)>,
    /// Mesh triangles with an outline edge and one point at each vertex: split along it.
    to_split: Vec<usize>,
    dropped_invisible: u64,
    dropped_branch: u64,
}

/// The contour's cuts: every edge from a vertex with a point to one without (sorted), where
/// it is cut, and the raster vertex made there.
struct ContourCuts {
    edges: Vec<(usize, usize)>,
    cuts: Vec<rim::Cut>,
    vertex: Vec<u32>,
}

impl ContourCuts {
    /// The cut on edge `(a, b)` (`a` with a point) and its raster vertex.
    fn of(&self, a: usize, b: usize) -> (rim::Cut, u32) {
        let k = self
            .edges
            .binary_search(&(a, b))
            .expect("every cut edge was solved");
        (self.cuts[k], self.vertex[k])
    }
}

/// The reflection pass's shared state: the virtual vertices (mesh vertices, then each
/// particle's four corners, then the notches' vertices) and where each one's reflected raster
/// vertices start.
struct Reflecting<'r, 'a> {
    renderer: &'r ForwardRenderer<'a>,
    projector: crate::scene::camera::Projector,
    eye: DVec3,
    world: &'r [DVec3],
    normals: &'r [DVec3],
    particles: &'r [[crate::tessellate::Sample; 4]],
    /// Mesh vertices.
    nv: usize,
    /// The particles' object id.
    pid: u32,
    /// Index of the first raster vertex of each virtual vertex's solutions (the mirror's, else
    /// those past its rim), and one past the last.
    first: Vec<u32>,
    /// Mesh vertices and particle corners.
    n_own: usize,
    /// The notches' virtual vertices: the edge `(a, b)` and the parameter from `a`.
    notches: Vec<(usize, usize, f64)>,
    /// A convex face seen from outside ([`rim::Rim::finds_notches`]): notches are looked for,
    /// and every cut lies on the occluding contour (cut triangles get a skirt).
    convex_outside: bool,
}

impl<'r, 'a> Reflecting<'r, 'a> {
    /// Every virtual vertex's reflected raster vertices pushed into `verts`.
    fn new(
        renderer: &'r ForwardRenderer<'a>,
        cam: &Camera,
        (world, normals): (&'r [DVec3], &'r [DVec3]),
        (particles, particle_solutions): (
            &'r [[crate::tessellate::Sample; 4]],
            &[[VertexReflections; 4]],
        ),
        verts: &mut Vec<RasterVertex>,
    ) -> Self {
        let nv = world.len();
        let mut rf = Reflecting {
            renderer,
            projector: cam.projector(),
            eye: cam.eye,
            world,
            normals,
            particles,
            nv,
            pid: renderer.scene.objects.len() as u32,
            first: Vec::with_capacity(nv + 4 * particles.len() + 1),
            n_own: nv + 4 * particles.len(),
            notches: Vec::new(),
            convex_outside: renderer.rim.finds_notches(cam.eye),
        };
        for (k, p) in world.iter().enumerate() {
            rf.first.push(verts.len() as u32);
            let sols = match renderer.solutions[k].is_empty() {
                true => &renderer.beyond[k],
                false => &renderer.solutions[k],
            };
            for r in sols {
                verts.push(rf.raster_vertex(k, *p, *r, renderer.vertex_error_px[k]));
            }
        }
        for (q, (quad, sols)) in particles.iter().zip(particle_solutions).enumerate() {
            for (c, (corner, s)) in quad.iter().zip(sols).enumerate() {
                rf.first.push(verts.len() as u32);
                for r in &s.points {
                    let v = rf.raster_vertex(nv + 4 * q + c, corner.position, *r, s.error_px);
                    verts.push(v);
                }
            }
        }
        rf.first.push(verts.len() as u32);
        rf
    }

    /// A mesh vertex's or particle corner's attributes.
    fn own(&self, v: usize) -> Attributes {
        if v < self.nv {
            let m = &self.renderer.mesh;
            (
                self.world[v],
                self.normals[v],
                m.uvs[v],
                m.object[v],
                m.material[v],
            )
        } else {
            let c = &self.particles[(v - self.nv) / 4][(v - self.nv) % 4];
            (c.position, c.normal, c.uv, self.pid, 0)
        }
    }

    /// Any virtual vertex's attributes (a notch's interpolated along its edge).
    fn attributes(&self, v: usize) -> Attributes {
        if v < self.n_own {
            return self.own(v);
        }
        let (a, b, s) = self.notches[v - self.n_own];
        let ((pa, na, uva, object, material), (pb, nb, uvb, ..)) = (self.own(a), self.own(b));
        let uv = [0, 1].map(|c| uva[c] + s * (uvb[c] - uva[c]));
        (
            pa.lerp(pb, s),
            na.lerp(nb, s).normalize_or(na),
            uv,
            object,
            material,
        )
    }

    /// Virtual vertex `v` (at scene point `p`) seen at reflection point `r`.
    fn raster_vertex(&self, v: usize, p: DVec3, r: DVec3, error_px: f32) -> RasterVertex {
        let (_, normal, uv, object, material) = self.own(v);
        let a = (normal, uv, object, material);
        reflected_vertex(&self.projector, self.eye, p, r, a, error_px)
    }

    /// A point between virtual vertices `vs` at weights `w` (barycentrics in a triangle,
    /// 1 − s and s on an edge) seen at reflection point `r`: its attributes interpolated from
    /// theirs (object and material the first's).
    fn vertex_in(&self, vs: &[usize], w: &[f64], r: DVec3, error_px: f32) -> RasterVertex {
        let (mut p, mut n, mut uv) = (DVec3::ZERO, DVec3::ZERO, [0.0; 2]);
        for (&v, &wk) in vs.iter().zip(w) {
            let (pk, nk, uvk, ..) = self.attributes(v);
            (p, n) = (p + pk * wk, n + nk * wk);
            uv = [uv[0] + uvk[0] * wk, uv[1] + uvk[1] * wk];
        }
        let (_, n0, _, object, material) = self.attributes(vs[0]);
        let n = n.normalize_or(n0);
        reflected_vertex(
            &self.projector,
            self.eye,
            p,
            r,
            (n, uv, object, material),
            error_px,
        )
    }

    /// Virtual vertex `v`'s raster vertices.
    fn range(&self, v: usize) -> std::ops::Range<u32> {
        self.first[v]..self.first[v + 1]
    }

    /// The image of a mirror point on the screen.
    fn image(&self, r: DVec3) -> Option<DVec2> {
        self.projector.project(r).map(|(x, y, _)| DVec2::new(x, y))
    }

    /// Mesh triangle `k`'s flat-shading number (its index on a flat-shaded mesh).
    fn flat_of(&self, k: usize) -> u32 {
        let m = &self.renderer.mesh;
        match self.renderer.flat_object[m.object[m.triangles[k][0] as usize] as usize] {
            true => k as u32,
            false => SMOOTH,
        }
    }

    /// The painter's rank of `object`.
    fn rank(&self, object: u32) -> u32 {
        self.renderer.painter_rank[object as usize]
    }

    /// Notches: mesh edges whose two ends show but whose middle lies in the contour's shadow
    /// (drawn straight, the edge would cut the reflection short of the contour). Each gets a
    /// virtual vertex without a point inside its shadowed part, and both triangles on the edge
    /// are split there and cut like any triangle with a hidden corner. Only edges whose ends
    /// both reflect near grazing are tested ([`rim::Rim::notch`]). Returns, per mesh triangle
    /// with a notch, its edge and the notch's virtual vertex.
    fn find_notches(
        &mut self,
        verts: &[RasterVertex],
    ) -> std::collections::HashMap<usize, (usize, usize)> {
        let rim = &self.renderer.rim;
        let mut tri_notch: std::collections::HashMap<usize, (usize, usize)> = Default::default();
        if self.convex_outside {
            let single = |v: usize| self.first[v + 1] - self.first[v] == 1;
            let point = |v: usize| verts[self.first[v] as usize].mirror_point;
            let grazing: Vec<bool> = (0..self.nv)
                .map(|v| single(v) && rim.grazes(self.eye, point(v)))
                .collect();
            let mut by_edge: std::collections::HashMap<(usize, usize), Option<usize>> =
                Default::default();
            let mut notches = Vec::new();
            for (k, t) in self.renderer.mesh.triangles.iter().enumerate() {
                let t = t.map(|v| v as usize);
                if !t.iter().all(|&v| single(v)) {
                    continue;
                }
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    if !(grazing[a] && grazing[b]) {
                        continue;
                    }
                    let key = (a.min(b), a.max(b));
                    let m = *by_edge.entry(key).or_insert_with(|| {
                        let (p0, p1) = (self.own(key.0).0, self.own(key.1).0);
                        rim.notch(self.eye, p0, p1).map(|s| {
                            notches.push((key.0, key.1, s));
                            self.n_own + notches.len() - 1
                        })
                    });
                    if let Some(m) = m {
                        tri_notch.entry(k).or_insert((e, m));
                    }
                }
            }
            self.notches = notches;
        }
        // The notches' vertices have no point.
        let end = verts.len() as u32;
        self.first.extend(self.notches.iter().map(|_| end));
        tri_notch
    }

    /// Every virtual triangle (the mesh's, split at its notch; the particles' two each) drawn
    /// once per consistent branch, or set aside to be cut at the contour or split along the
    /// outline.
    fn emit_all(
        &self,
        tri_notch: &std::collections::HashMap<usize, (usize, usize)>,
        verts: &[RasterVertex],
        tris: &mut Vec<RasterTri>,
    ) -> Emitted {
        let mut e = Emitted {
            to_cut: Vec::new(),
            to_split: Vec::new(),
            dropped_invisible: 0,
            dropped_branch: 0,
        };
        let mesh = &self.renderer.mesh;
        for (k, t) in mesh.triangles.iter().enumerate() {
            let t = t.map(|v| v as usize);
            let of = (mesh.object[t[0]], self.flat_of(k));
            if let Some(&(edge, m)) = tri_notch.get(&k) {
                // Split at the notch: (t_e, m, t_opposite) and (m, t_e+1, t_opposite). Each
                // half has a hidden corner: `emit` hands it to the cuts.
                let (i, j, o) = (t[edge], t[(edge + 1) % 3], t[(edge + 2) % 3]);
                self.emit([i, m, o], of, verts, tris, &mut e);
                self.emit([m, j, o], of, verts, tris, &mut e);
                continue;
            }
            if self.renderer.outline[k] != 0 && t.iter().all(|&v| self.range(v).len() == 1) {
                e.to_split.push(k);
                continue;
            }
            self.emit(t, of, verts, tris, &mut e);
        }
        for q in 0..self.particles.len() {
            let b = self.nv + 4 * q;
            self.emit([b, b + 1, b + 2], (self.pid, SMOOTH), verts, tris, &mut e);
            self.emit([b, b + 2, b + 3], (self.pid, SMOOTH), verts, tris, &mut e);
        }
        e
    }

    /// Virtual triangle `t` drawn: one raster triangle where each corner has one point; with
    /// several branches, one per corner of the first whose nearest points on the mirror are
    /// each other's (else dropped); set aside for the cut where some corner has no point.
    fn emit(
        &self,
        t: [usize; 3],
        (object, flat): (u32, u32),
        verts: &[RasterVertex],
        tris: &mut Vec<RasterTri>,
        e: &mut Emitted,
    ) {
        let [ra, rb, rc] = t.map(|v| self.range(v));
        if ra.is_empty() || rb.is_empty() || rc.is_empty() {
            if [&ra, &rb, &rc].iter().all(|r| r.len() <= 1) {
                e.to_cut.push((t, flat));
            } else {
                e.dropped_invisible += 1;
            }
            return;
        }
        let rank = self.rank(object);
        if ra.len() == 1 && rb.len() == 1 && rc.len() == 1 {
            let v = [ra.start, rb.start, rc.start];
            tris.push(RasterTri { v, rank, flat });
            return;
        }
        // Several branches: mutual nearest neighbours on the mirror.
        let nearest = |from: u32, to: &std::ops::Range<u32>| {
            let at = verts[from as usize].mirror_point;
            let d = |k: u32| (verts[k as usize].mirror_point - at).length_squared();
            to.clone()
                .min_by(|&x, &y| d(x).total_cmp(&d(y)))
                .expect("non-empty")
        };
        for sa in ra.clone() {
            let (sb, sc) = (nearest(sa, &rb), nearest(sa, &rc));
            if nearest(sb, &ra) == sa && nearest(sc, &ra) == sa && nearest(sb, &rc) == sc {
                tris.push(RasterTri {
                    v: [sa, sb, sc],
                    rank,
                    flat,
                });
            } else {
                e.dropped_branch += 1;
            }
        }
    }

    /// The contour: every edge from a vertex with a point to one without, cut once (in
    /// parallel) and shared by the triangles on both its sides; each cut's raster vertex pushed.
    fn contour_cuts(
        &self,
        to_cut: &[([usize; 3], u32)],
        verts: &mut Vec<RasterVertex>,
    ) -> ContourCuts {
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for (t, _) in to_cut {
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let (a, b) = (t[i], t[j]);
                match (self.range(a).is_empty(), self.range(b).is_empty()) {
                    (false, true) => edges.push((a, b)),
                    (true, false) => edges.push((b, a)),
                    _ => {}
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let rim = &self.renderer.rim;
        let verts_now: &[RasterVertex] = verts;
        let cuts: Vec<rim::Cut> = map_spinning(
            edges.clone(),
            || (),
            |_, (a, b)| {
                let ra = verts_now[self.range(a).start as usize].mirror_point;
                let pa = self.attributes(a).0;
                rim.cut(self.eye, (pa, ra), self.attributes(b).0, |r| self.image(r))
            },
        );
        let vertex: Vec<u32> = edges
            .iter()
            .zip(&cuts)
            .map(|(&(a, b), cut)| {
                let error_px = verts[self.range(a).start as usize].error_px;
                let w = [1.0 - cut.t, cut.t];
                verts.push(self.vertex_in(&[a, b], &w, cut.point, error_px));
                verts.len() as u32 - 1
            })
            .collect();
        ContourCuts {
            edges,
            cuts,
            vertex,
        }
    }

    /// Virtual triangle `t` (with a hidden corner) visible part as a polygon: its visible
    /// corners, then the cut on the edge leaving the last of them, the boundary points between
    /// the two cuts, and the cut on the edge entering the first (fanned from the first corner).
    /// The boundary points are solved where a chord between two cuts strays from the
    /// boundary's image by more than rim::CHORD_PX.
    fn cut_polygon(
        &self,
        t: [usize; 3],
        verts: &[RasterVertex],
        contour: &ContourCuts,
    ) -> Option<Polygon> {
        let corner = |i: usize| {
            let r = self.range(t[i]);
            (!r.is_empty()).then(|| (r.start, verts[r.start as usize].mirror_point))
        };
        // The visible corner after a hidden one: the ring is then its visible corners, the cut
        // leaving the last of them and the cut entering the first, in that order (the boundary
        // goes between the two cuts, the skirt past them).
        let first = (0..3).find(|&i| corner(i).is_some() && corner((i + 2) % 3).is_none())?;
        let mut poly = Polygon::default();
        let mut cut_ends = ArrayVec::<(DVec3, DVec3), 2>::new();
        for k in 0..3 {
            let (i, j) = ((first + k) % 3, (first + k + 1) % 3);
            let (ci, cj) = (corner(i), corner(j));
            if let Some((rv, _)) = ci {
                poly.corners.push(rv);
            }
            let (vis, inv, s_from_i) = match (ci, cj) {
                (Some(_), None) => (i, j, true),
                (None, Some(_)) => (j, i, false),
                _ => continue,
            };
            let (cut, rv) = contour.of(t[vis], t[inv]);
            let s = if s_from_i { cut.t } else { 1.0 - cut.t };
            let mut bary = [0.0; 3];
            (bary[i], bary[j]) = (1.0 - s, s);
            poly.corners.push(rv);
            cut_ends.push((DVec3::from(bary), cut.point));
        }
        if cut_ends.len() == 2 {
            let ra = corner(first).expect("the first corner is visible").1;
            let r2 = corner((first + 1) % 3).map(|c| c.1);
            self.boundary(t, (first, ra, r2), (cut_ends[0], cut_ends[1]), &mut poly);
        }
        Some(poly)
    }

    /// The boundary between a cut triangle's two cuts, into `poly`. Rays from the anchor cross
    /// the boundary: the visible corner `first` (at `ra`), or the midpoint of the visible edge
    /// where the next corner is visible too (at `r2`; from one of them, a ray toward a cut close
    /// to it runs along the boundary, not across).
    fn boundary(
        &self,
        t: [usize; 3],
        (first, ra, r2): (usize, DVec3, Option<DVec3>),
        ends: ((DVec3, DVec3), (DVec3, DVec3)),
        poly: &mut Polygon,
    ) {
        let rim = &self.renderer.rim;
        let q: [DVec3; 3] = t.map(|v| self.attributes(v).0);
        let p = |b: DVec3| q[0] * b.x + q[1] * b.y + q[2] * b.z;
        let mut anchor = DVec3::ZERO;
        anchor[first] = 1.0;
        let mut ra = ra;
        if let Some(r2) = r2 {
            let mut mid = DVec3::ZERO;
            (mid[first], mid[(first + 1) % 3]) = (0.5, 0.5);
            if let Some(rm) = rim.point_near(self.eye, p(mid), 0.5 * (ra + r2)) {
                (anchor, ra) = (mid, rm);
            }
        }
        let image = |r: DVec3| self.image(r);
        rim.boundary_between(self.eye, (anchor, ra), ends, &p, &image, &mut poly.boundary);
    }

    /// Mesh triangle `k`'s outline edges split where their image bends away from the chord,
    /// and its centroid solved (near the corners' mean reflection point), if any edge was.
    fn outline_splits(&self, k: usize, verts: &[RasterVertex]) -> (Option<DVec3>, [EdgeSplits; 3]) {
        let rim = &self.renderer.rim;
        let t = self.renderer.mesh.triangles[k].map(|v| v as usize);
        let corner = |i: usize| {
            let r = verts[self.range(t[i]).start as usize].mirror_point;
            (self.attributes(t[i]).0, r)
        };
        let image = |r: DVec3| self.image(r);
        let mut edges: [EdgeSplits; 3] = Default::default();
        for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            if self.renderer.outline[k] & (1 << e) != 0 {
                let ((pa, ra), (pb, rb)) = (corner(i), corner(j));
                rim.split_edge(
                    self.eye,
                    (0.0, pa, ra),
                    (1.0, pb, rb),
                    &image,
                    &mut edges[e],
                    0,
                );
            }
        }
        if edges.iter().all(|e| e.is_empty()) {
            return (None, edges);
        }
        let centroid = (corner(0).0 + corner(1).0 + corner(2).0) / 3.0;
        let near = (corner(0).1 + corner(1).1 + corner(2).1) / 3.0;
        (rim.point_near(self.eye, centroid, near), edges)
    }

    /// Mesh triangle `k` drawn with its outline splits: fanned from its solved centroid (or its
    /// first corner where the centroid has no point). Returns the split points added.
    fn fan_outline(
        &self,
        k: usize,
        (centroid, edges): (Option<DVec3>, [EdgeSplits; 3]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) -> u64 {
        let t = self.renderer.mesh.triangles[k].map(|v| v as usize);
        let rank = self.rank(self.renderer.mesh.object[t[0]]);
        let flat = self.flat_of(k);
        let corners = t.map(|v| self.range(v).start);
        if edges.iter().all(|e| e.is_empty()) {
            tris.push(RasterTri {
                v: corners,
                rank,
                flat,
            });
            return 0;
        }
        let error_px = verts[corners[0] as usize].error_px;
        let at = |b: [f64; 3], r: DVec3| self.vertex_in(&t, &b, r, error_px);
        let mut ring: Vec<u32> = Vec::new();
        let mut points = 0u64;
        for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            ring.push(corners[i]);
            for &(s, r) in &edges[e] {
                let mut b = [0.0; 3];
                (b[i], b[j]) = (1.0 - s, s);
                verts.push(at(b, r));
                ring.push(verts.len() as u32 - 1);
                points += 1;
            }
        }
        let hub = match centroid {
            Some(r) => {
                verts.push(at([1.0 / 3.0; 3], r));
                verts.len() as u32 - 1
            }
            None => ring[0],
        };
        for w in 0..ring.len() {
            let (a, b) = (ring[w], ring[(w + 1) % ring.len()]);
            if a != hub && b != hub {
                tris.push(RasterTri {
                    v: [hub, a, b],
                    rank,
                    flat,
                });
            }
        }
        points
    }

    /// A cut triangle's polygon drawn: its boundary points' vertices interpolated from the
    /// corners by barycentrics, the polygon fanned from its first corner, and (on a convex face
    /// seen from outside, where every cut lies on the occluding contour) the skirt past it.
    fn fan_cut(
        &self,
        t: [usize; 3],
        flat: u32,
        mut poly: Polygon,
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) {
        let rank = self.rank(self.attributes(t[0]).3);
        let last = poly.corners.pop().expect("three or more corners");
        let error_px = verts[poly.corners[0] as usize].error_px;
        for (b, r) in &poly.boundary {
            verts.push(self.vertex_in(&t, &[b.x, b.y, b.z], *r, error_px));
            poly.corners.push(verts.len() as u32 - 1);
        }
        poly.corners.push(last);
        for k in 1..poly.corners.len() - 1 {
            tris.push(RasterTri {
                v: [poly.corners[0], poly.corners[k], poly.corners[k + 1]],
                rank,
                flat,
            });
        }
        if self.convex_outside {
            let chain_start = poly.corners.len() - 2 - poly.boundary.len();
            let from = verts[poly.corners[0] as usize].screen;
            skirt(
                &poly.corners[chain_start..],
                from,
                (rank, flat),
                verts,
                tris,
            );
        }
    }
}

/// The skirt past the contour: the chain of raster vertices from a cut triangle's first cut to
/// its last is copied CONTOUR_SKIRT_PX further from the fan's corner (at screen point `from`),
/// with the same attributes, and the band between is drawn. The contour's image is the mirror
/// mask's edge, so the mask cuts the skirt there exactly: the pixels between the chords and the
/// contour show the boundary's own points instead of nothing.
fn skirt(
    chain: &[u32],
    from: DVec2,
    (rank, flat): (u32, u32),
    verts: &mut Vec<RasterVertex>,
    tris: &mut Vec<RasterTri>,
) {
    let base = verts.len() as u32;
    let screens: Vec<DVec2> = chain.iter().map(|&c| verts[c as usize].screen).collect();
    let at = |k: usize| screens[k.min(chain.len() - 1)];
    for k in 0..chain.len() {
        let mut v = verts[chain[k] as usize];
        // Across the chain (its local direction from the neighbours), on the side away from the
        // fan's corner.
        let along = at(k + 1) - at(k.saturating_sub(1));
        let mut d = DVec2::new(-along.y, along.x);
        if d.dot(v.screen - from) < 0.0 {
            d = -d;
        }
        if d.length() == 0.0 {
            d = v.screen - from;
        }
        if d.length() > 0.0 {
            v.screen += d.normalize() * CONTOUR_SKIRT_PX;
        }
        verts.push(v);
    }
    for k in 0..chain.len() - 1 {
        let (o0, o1) = (base + k as u32, base + k as u32 + 1);
        tris.push(RasterTri {
            v: [chain[k], chain[k + 1], o1],
            rank,
            flat,
        });
        tris.push(RasterTri {
            v: [chain[k], o1, o0],
            rank,
            flat,
        });
    }
}

/// The points splitting an outline edge: edge parameter from its first corner and reflection
/// point, in order ([`rim::Rim::split_edge`]).
pub(super) type EdgeSplits = Vec<(f64, DVec3)>;

/// The visible part of a triangle cut at the contour.
#[derive(Default)]
pub(super) struct Polygon {
    /// Raster vertices in order: the visible corners and the two cuts.
    corners: Vec<u32>,
    /// The points solved on the boundary between the two cuts, in order: barycentrics in the
    /// virtual triangle and reflection point.
    boundary: Vec<(DVec3, DVec3)>,
}

/// The width of the skirt drawn past the contour's image from a cut triangle (px).
pub(super) const CONTOUR_SKIRT_PX: f64 = 1.5;

/// A reflected vertex: scene point `p` seen at its reflection point `r` from `eye`.
pub(super) fn reflected_vertex(
    projector: &crate::scene::camera::Projector,
    eye: DVec3,
    p: DVec3,
    r: DVec3,
    (normal, uv, object, material): (DVec3, [f64; 2], u32, u32),
    error_px: f32,
) -> RasterVertex {
    let (screen, z) = projector
        .project(r)
        .map_or((DVec2::NAN, f64::NAN), |(x, y, z)| (DVec2::new(x, y), z));
    // Perspective-correct weights use the depth of the virtual point, along the ray unfolded
    // through the mirror: view depth of R × (|c − R| + |R − P|)/|c − R|. Exact for a plane
    // mirror, where the reflected triangle is the image of the mirrored (virtual) triangle.
    let (lc, lp) = ((r - eye).length(), (p - r).length());
    RasterVertex {
        screen,
        view_depth: z * (lc + lp) / lc,
        depth: lp,
        source: p,
        mirror_point: r,
        normal,
        uv,
        object,
        material,
        error_px,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_skirt_is_the_chain_moved_away_from_the_fan_corner_by_its_width() {
        // A chain along y = 10 (screen px), the fan's corner below it at y = 0: the copies lie
        // CONTOUR_SKIRT_PX further down the screen's +y, the band is two triangles a link.
        let mut verts: Vec<RasterVertex> = (0..3)
            .map(|k| RasterVertex {
                screen: DVec2::new(10.0 * k as f64, 10.0),
                object: 7,
                ..Default::default()
            })
            .collect();
        let mut tris = Vec::new();
        skirt(
            &[0, 1, 2],
            DVec2::new(10.0, 0.0),
            (3, SMOOTH),
            &mut verts,
            &mut tris,
        );
        assert_eq!(verts.len(), 6);
        for k in 0..3 {
            let (v, copy) = (verts[k], verts[3 + k]);
            assert_eq!(copy.screen, v.screen + DVec2::new(0.0, CONTOUR_SKIRT_PX));
            assert_eq!(copy.object, 7);
        }
        let v: Vec<[u32; 3]> = tris.iter().map(|t| t.v).collect();
        assert_eq!(v, vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]);
        assert!(tris.iter().all(|t| t.rank == 3 && t.flat == SMOOTH));
    }

    #[test]
    fn a_contour_cut_is_found_by_its_edge() {
        let cut = |t: f64| rim::Cut {
            t,
            point: DVec3::splat(t),
        };
        let c = ContourCuts {
            edges: vec![(0, 4), (2, 1), (3, 9)],
            cuts: vec![cut(0.1), cut(0.2), cut(0.3)],
            vertex: vec![10, 11, 12],
        };
        let (found, v) = c.of(2, 1);
        assert_eq!((found.t, v), (0.2, 11));
        assert_eq!(c.of(3, 9).1, 12);
    }
}
