//! Stage 3, the reflection: the reflected triangles of every consistent solution branch, cut
//! at the mirror's contour and drawn past its rim where needed ([`super::rim`]).

use super::*;

impl ForwardRenderer<'_> {
    /// The reflected triangles into `verts` and `tris` (cleared first; their allocations are
    /// kept from frame to frame): one per consistent branch of each virtual triangle, the
    /// triangles at the mirror's boundary drawn through points past the rim or cut at the
    /// contour ([`rim`]). Returns the triangles dropped because a vertex has no reflection
    /// point (and the triangle could not be cut), because its vertices' branches do not match,
    /// and the triangles cut at the contour.
    pub(super) fn reflected_geometry(
        &self,
        cam: &Camera,
        world: &[DVec3],
        normals: &[DVec3],
        (particles, particle_solutions): (&[[crate::tessellate::Sample; 4]], &[[Solved; 4]]),
        verts: &mut Vec<RasterVertex>,
        tris: &mut Vec<RasterTri>,
    ) -> [u64; 4] {
        verts.clear();
        tris.clear();
        let projector = cam.projector();
        let eye = cam.eye;
        let nv = world.len();
        let pid = self.scene.objects.len() as u32;
        // A virtual vertex (mesh vertices, then each particle's four corners): position,
        // normal, uv, object, material.
        let own = |v: usize| -> (DVec3, DVec3, [f64; 2], u32, u32) {
            if v < nv {
                let m = &self.mesh;
                (world[v], normals[v], m.uvs[v], m.object[v], m.material[v])
            } else {
                let c = &particles[(v - nv) / 4][(v - nv) % 4];
                (c.position, c.normal, c.uv, pid, 0)
            }
        };
        let raster_vertex = |v: usize, p: DVec3, r: DVec3, error_px: f32| {
            let (_, normal, uv, object, material) = own(v);
            reflected_vertex(
                &projector,
                eye,
                p,
                r,
                (normal, uv, object, material),
                error_px,
            )
        };
        // Index of the first raster vertex of each virtual vertex's solutions: the mirror's,
        // else those past its rim.
        let mut first = Vec::with_capacity(nv + 4 * particles.len() + 1);
        for (k, p) in world.iter().enumerate() {
            first.push(verts.len() as u32);
            let sols = match self.solutions[k].is_empty() {
                true => &self.beyond[k],
                false => &self.solutions[k],
            };
            for r in sols {
                verts.push(raster_vertex(k, *p, *r, self.vertex_error_px[k]));
            }
        }
        for (q, (quad, sols)) in particles.iter().zip(particle_solutions).enumerate() {
            for (c, (corner, s)) in quad.iter().zip(sols).enumerate() {
                first.push(verts.len() as u32);
                for r in &s.points {
                    verts.push(raster_vertex(
                        nv + 4 * q + c,
                        corner.position,
                        *r,
                        s.error_px,
                    ));
                }
            }
        }
        first.push(verts.len() as u32);
        let image = |r: DVec3| projector.project(r).map(|(x, y, _)| DVec2::new(x, y));
        let rim = &self.rim;

        // Notches: mesh edges whose two ends show but whose middle lies in the contour's
        // shadow (drawn straight, the edge would cut the reflection short of the contour). Each
        // gets a virtual vertex without a point inside its shadowed part, and both triangles
        // on the edge are split there and cut like any triangle with a hidden corner. Only
        // edges whose ends both reflect near grazing are tested ([`rim::Rim::notch`]).
        let n_own = first.len() - 1;
        let mut notches: Vec<(usize, usize, f64)> = Vec::new();
        let mut tri_notch: std::collections::HashMap<usize, (usize, usize)> = Default::default();
        if rim.finds_notches(eye) {
            let single = |v: usize| first[v + 1] - first[v] == 1;
            let point = |v: usize| verts[first[v] as usize].mirror_point;
            let grazing: Vec<bool> = (0..nv)
                .map(|v| single(v) && rim.grazes(eye, point(v)))
                .collect();
            let mut by_edge: std::collections::HashMap<(usize, usize), Option<usize>> =
                Default::default();
            for (k, t) in self.mesh.triangles.iter().enumerate() {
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
                        let (p0, p1) = (own(key.0).0, own(key.1).0);
                        rim.notch(eye, p0, p1).map(|s| {
                            notches.push((key.0, key.1, s));
                            n_own + notches.len() - 1
                        })
                    });
                    if let Some(m) = m {
                        tri_notch.entry(k).or_insert((e, m));
                    }
                }
            }
        }
        // The notches' vertices have no point.
        first.extend(notches.iter().map(|_| verts.len() as u32));
        let attributes = |v: usize| -> (DVec3, DVec3, [f64; 2], u32, u32) {
            if v < n_own {
                return own(v);
            }
            let (a, b, s) = notches[v - n_own];
            let ((pa, na, uva, object, material), (pb, nb, uvb, ..)) = (own(a), own(b));
            let uv = [0, 1].map(|c| uva[c] + s * (uvb[c] - uva[c]));
            (
                pa.lerp(pb, s),
                na.lerp(nb, s).normalize_or(na),
                uv,
                object,
                material,
            )
        };
        // A point between virtual vertices `vs` at weights `w` (barycentrics in a triangle,
        // 1 − s and s on an edge) seen at reflection point `r`: its attributes interpolated
        // from theirs (object and material the first's).
        let vertex_in = |vs: &[usize], w: &[f64], r: DVec3, error_px: f32| {
            let (mut p, mut n, mut uv) = (DVec3::ZERO, DVec3::ZERO, [0.0; 2]);
            for (&v, &wk) in vs.iter().zip(w) {
                let (pk, nk, uvk, ..) = attributes(v);
                (p, n) = (p + pk * wk, n + nk * wk);
                uv = [uv[0] + uvk[0] * wk, uv[1] + uvk[1] * wk];
            }
            let (_, n0, _, object, material) = attributes(vs[0]);
            let n = n.normalize_or(n0);
            reflected_vertex(&projector, eye, p, r, (n, uv, object, material), error_px)
        };
        let range = |v: usize| first[v]..first[v + 1];
        // Mesh faces are shaded flat, numbered by their virtual triangle.
        let flat_of = |k: usize| match self.flat_object
            [self.mesh.object[self.mesh.triangles[k][0] as usize] as usize]
        {
            true => k as u32,
            false => SMOOTH,
        };
        let (mut dropped_invisible, mut dropped_branch) = (0u64, 0u64);
        // Triangles with some vertices without a point, the others with one each: cut below.
        let mut to_cut: Vec<([usize; 3], u32)> = Vec::new();
        let mut emit = |t: [usize; 3], (object, flat): (u32, u32), tris: &mut Vec<RasterTri>| {
            let [ra, rb, rc] = t.map(range);
            if ra.is_empty() || rb.is_empty() || rc.is_empty() {
                if [&ra, &rb, &rc].iter().all(|r| r.len() <= 1) {
                    to_cut.push((t, flat));
                } else {
                    dropped_invisible += 1;
                }
                return;
            }
            let rank = self.painter_rank[object as usize];
            if ra.len() == 1 && rb.len() == 1 && rc.len() == 1 {
                tris.push(RasterTri {
                    v: [ra.start, rb.start, rc.start],
                    rank,
                    flat,
                });
                return;
            }
            // Several branches: mutual nearest neighbours on the mirror.
            let nearest = |from: u32, to: &std::ops::Range<u32>| {
                to.clone()
                    .min_by(|&x, &y| {
                        let d = |k: u32| {
                            (verts[k as usize].mirror_point - verts[from as usize].mirror_point)
                                .length_squared()
                        };
                        d(x).total_cmp(&d(y))
                    })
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
                    dropped_branch += 1;
                }
            }
        };
        // Triangles with an outline edge and one point at each vertex: split below.
        let mut to_split: Vec<usize> = Vec::new();
        for (k, t) in self.mesh.triangles.iter().enumerate() {
            let t = t.map(|v| v as usize);
            let of = (self.mesh.object[t[0]], flat_of(k));
            if let Some(&(e, m)) = tri_notch.get(&k) {
                // Split at the notch: (t_e, m, t_opposite) and (m, t_e+1, t_opposite).
                let (i, j, o) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                // Each half has a hidden corner: `emit` hands it to the cuts below.
                emit([i, m, o], of, tris);
                emit([m, j, o], of, tris);
                continue;
            }
            if self.outline[k] != 0 && t.iter().all(|&v| range(v).len() == 1) {
                to_split.push(k);
                continue;
            }
            emit(t, of, tris);
        }
        for q in 0..particles.len() {
            let b = nv + 4 * q;
            emit([b, b + 1, b + 2], (pid, SMOOTH), tris);
            emit([b, b + 2, b + 3], (pid, SMOOTH), tris);
        }

        // The contour: every edge from a vertex with a point to one without, cut once (in
        // parallel) and shared by the triangles on both its sides.
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for (t, _) in &to_cut {
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let (a, b) = (t[i], t[j]);
                match (range(a).is_empty(), range(b).is_empty()) {
                    (false, true) => edges.push((a, b)),
                    (true, false) => edges.push((b, a)),
                    _ => {}
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let cuts: Vec<rim::Cut> = map_spinning(
            edges.clone(),
            || (),
            |_, (a, b)| {
                let ra = verts[range(a).start as usize].mirror_point;
                rim.cut(eye, (attributes(a).0, ra), attributes(b).0, image)
            },
        );
        let cut_vertex: Vec<u32> = edges
            .iter()
            .zip(&cuts)
            .map(|(&(a, b), cut)| {
                let error_px = verts[range(a).start as usize].error_px;
                verts.push(vertex_in(
                    &[a, b],
                    &[1.0 - cut.t, cut.t],
                    cut.point,
                    error_px,
                ));
                verts.len() as u32 - 1
            })
            .collect();
        let cut_of = |a: usize, b: usize| {
            let k = edges
                .binary_search(&(a, b))
                .expect("every cut edge was solved");
            (cuts[k], cut_vertex[k])
        };
        // Each cut triangle's visible part as a polygon: its visible corners, then the cut on
        // the edge leaving the last of them, the boundary points between the two cuts, and the
        // cut on the edge entering the first (fanned from the first corner). The boundary
        // points (found in parallel) are solved where a chord between two cuts strays from the
        // boundary's image by more than rim::CHORD_PX.
        let polygons: Vec<Option<Polygon>> = map_spinning(
            to_cut.clone(),
            || (),
            |_, (t, _)| {
                let corner = |i: usize| {
                    let v = t[i];
                    let r = range(v);
                    (!r.is_empty()).then(|| (r.start, verts[r.start as usize].mirror_point))
                };
                // The visible corner after a hidden one: the ring is then its visible corners,
                // the cut leaving the last of them and the cut entering the first, in that order
                // (the boundary goes between the two cuts, the skirt past them).
                let first =
                    (0..3).find(|&i| corner(i).is_some() && corner((i + 2) % 3).is_none())?;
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
                    let (cut, rv) = cut_of(t[vis], t[inv]);
                    let s = if s_from_i { cut.t } else { 1.0 - cut.t };
                    let mut bary = [0.0; 3];
                    (bary[i], bary[j]) = (1.0 - s, s);
                    poly.corners.push(rv);
                    cut_ends.push((DVec3::from(bary), cut.point));
                }
                if cut_ends.len() == 2 {
                    let p = |b: DVec3| {
                        let q: [DVec3; 3] = t.map(|v| attributes(v).0);
                        q[0] * b.x + q[1] * b.y + q[2] * b.z
                    };
                    // Rays from the anchor cross the boundary: the visible corner, or the
                    // midpoint of the visible edge where two corners are visible (from one of
                    // them, a ray toward a cut close to it runs along the boundary, not across).
                    let mut anchor = DVec3::ZERO;
                    anchor[first] = 1.0;
                    let mut ra = corner(first).expect("the first corner is visible").1;
                    let second = (first + 1) % 3;
                    if let Some((_, r2)) = corner(second) {
                        let mut mid = DVec3::ZERO;
                        (mid[first], mid[second]) = (0.5, 0.5);
                        if let Some(rm) = rim.point_near(eye, p(mid), 0.5 * (ra + r2)) {
                            (anchor, ra) = (mid, rm);
                        }
                    }
                    rim.boundary_between(
                        eye,
                        (anchor, ra),
                        (cut_ends[0], cut_ends[1]),
                        &p,
                        &image,
                        &mut poly.boundary,
                    );
                }
                Some(poly)
            },
        );
        // The outline: each outline edge split where its image bends away from the chord, the
        // triangle then fanned from its solved centroid (or its first corner where the centroid
        // has no point).
        let split: Vec<(Option<DVec3>, [EdgeSplits; 3])> = map_spinning(
            to_split.clone(),
            || (),
            |_, k| {
                let t = self.mesh.triangles[k].map(|v| v as usize);
                let corner = |i: usize| {
                    let r = verts[range(t[i]).start as usize].mirror_point;
                    (attributes(t[i]).0, r)
                };
                let mut edges: [EdgeSplits; 3] = Default::default();
                for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                    if self.outline[k] & (1 << e) != 0 {
                        let ((pa, ra), (pb, rb)) = (corner(i), corner(j));
                        rim.split_edge(eye, (0.0, pa, ra), (1.0, pb, rb), &image, &mut edges[e], 0);
                    }
                }
                if edges.iter().all(|e| e.is_empty()) {
                    return (None, edges);
                }
                let centroid = (corner(0).0 + corner(1).0 + corner(2).0) / 3.0;
                let near = (corner(0).1 + corner(1).1 + corner(2).1) / 3.0;
                (rim.point_near(eye, centroid, near), edges)
            },
        );
        let mut outline_points = 0u64;
        for (&k, (centroid, edges)) in to_split.iter().zip(split) {
            let t = self.mesh.triangles[k].map(|v| v as usize);
            let rank = self.painter_rank[self.mesh.object[t[0]] as usize];
            let flat = flat_of(k);
            let corners = t.map(|v| range(v).start);
            if edges.iter().all(|e| e.is_empty()) {
                tris.push(RasterTri {
                    v: corners,
                    rank,
                    flat,
                });
                continue;
            }
            let error_px = verts[corners[0] as usize].error_px;
            let at = |b: [f64; 3], r: DVec3| vertex_in(&t, &b, r, error_px);
            let mut ring: Vec<u32> = Vec::new();
            for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                ring.push(corners[i]);
                for &(s, r) in &edges[e] {
                    let mut b = [0.0; 3];
                    (b[i], b[j]) = (1.0 - s, s);
                    verts.push(at(b, r));
                    ring.push(verts.len() as u32 - 1);
                    outline_points += 1;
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
        }
        let mut cut_triangles = 0u64;
        // On a convex face seen from outside every cut lies on the occluding contour.
        let skirts = rim.finds_notches(eye);
        for ((t, flat), poly) in to_cut.iter().zip(polygons) {
            let flat = *flat;
            let Some(mut poly) = poly.filter(|p| p.corners.len() >= 3) else {
                dropped_invisible += 1;
                continue;
            };
            cut_triangles += 1;
            let rank = self.painter_rank[attributes(t[0]).3 as usize];
            // The boundary points' vertices, interpolated from the corners by barycentrics.
            let last = poly.corners.pop().expect("three or more corners");
            let error_px = verts[poly.corners[0] as usize].error_px;
            for (b, r) in &poly.boundary {
                verts.push(vertex_in(t, &[b.x, b.y, b.z], *r, error_px));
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
            // The skirt past the contour: the chain from the first cut to the last is copied
            // CONTOUR_SKIRT_PX further from the fan's corner on the screen, with the same
            // attributes, and the band between is drawn. The contour's image is the mirror
            // mask's edge, so the mask cuts the skirt there exactly: the pixels between the
            // chords and the contour show the boundary's own points instead of nothing.
            if skirts {
                let chain_start = poly.corners.len() - 2 - poly.boundary.len();
                let from = verts[poly.corners[0] as usize].screen;
                let chain = poly.corners[chain_start..].to_vec();
                let base = verts.len() as u32;
                let screens: Vec<glam::DVec2> =
                    chain.iter().map(|&c| verts[c as usize].screen).collect();
                let at = |k: usize| screens[k.min(chain.len() - 1)];
                for k in 0..chain.len() {
                    let mut v = verts[chain[k] as usize];
                    // Across the chain (its local direction from the neighbours), on the side
                    // away from the fan's corner.
                    let along = at(k + 1) - at(k.saturating_sub(1));
                    let mut d = glam::DVec2::new(-along.y, along.x);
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
        }
        tris.retain(|t| t.v.iter().all(|&k| verts[k as usize].view_depth > 0.0));
        if self.params.occlusion == Occlusion::Painter {
            tris.sort_by_key(|t| t.rank);
        }
        flat_shade(verts, tris, |k| {
            face_normal(self.mesh.triangles[k as usize].map(|v| world[v as usize]))
        });
        [
            dropped_invisible,
            dropped_branch,
            cut_triangles,
            outline_points,
        ]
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
