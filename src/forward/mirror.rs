//! Where the camera sees the mirror: exact ray–quadric hits per pixel inside the mirror's
//! projected bounds (the mask), and the single-bounce test of a reflected ray.

use super::*;

/// Exact camera-ray intersections with the mirror.
pub(super) struct MirrorProbe {
    mirror: WorldMirror,
    eye: DVec3,
    /// The eye in the mirror frame.
    eye_local: crate::real::V3<f64>,
    /// The smallest sphere about the extent's mid-axis point holding the mirror (world;
    /// [`enclosing_sphere`]).
    bounds: (DVec3, f64),
    /// Whether a reflected ray can meet the mirror again (not a convex face seen from
    /// outside).
    pub(super) rebounds: bool,
}

impl MirrorProbe {
    pub(super) fn new(scene: &Scene, cam: &Camera) -> Self {
        Self::of(&scene.mirror, cam.eye)
    }

    pub(super) fn of(m: &crate::quadric::Mirror, eye: DVec3) -> Self {
        let mirror = WorldMirror::new(m);
        let eye_local = crate::real::V3::from_dvec3(mirror.mirror_from_world.transform_point3(eye));
        Self {
            eye_local,
            mirror,
            eye,
            bounds: enclosing_sphere(m),
            rebounds: !m.surface::<f64>().occlusion_impossible(),
        }
    }

    /// Whether the ray reflected at mirror point `point` (unit normal `normal` toward the
    /// reflective side) along `rd` meets the mirror again: a second bounce, which neither
    /// renderer simulates; the reference shows such a pixel black ([`crate::reference`]), and so
    /// does the forward renderer where no reflected triangle covers the pixel.
    pub(super) fn bounces_again(&self, point: DVec3, normal: DVec3, rd: DVec3) -> bool {
        if !self.rebounds {
            return false;
        }
        // Past the point itself: the RGB pass finds it from an f32 depth (≈ 1e-7 relative).
        let eps = 1e-6 * (1.0 + point.abs().max_element());
        self.mirror
            .hit(point + normal * eps, rd, eps, f64::INFINITY)
            .is_some()
    }

    /// The camera rays of pixel row `py` in the mirror frame: `d(x) = a + x b` for the pixel
    /// centre abscissa `x`, the generator's unnormalised directions
    /// ([`crate::scene::camera::RayGenerator::unnormalised`], forward component 1, so that the
    /// ray `eye + s d` reaches view depth `s`) rotated into the mirror frame. Returns `(a, b)`.
    pub(super) fn row_rays(
        &self,
        gen: &crate::scene::camera::RayGenerator,
        py: f64,
    ) -> (crate::real::V3<f64>, crate::real::V3<f64>) {
        let m = &self.mirror.mirror_from_world;
        let a = gen.unnormalised(0.0, py);
        let b = gen.unnormalised(1.0, py) - a;
        (
            crate::real::V3::from_dvec3(m.transform_vector3(a)),
            crate::real::V3::from_dvec3(m.transform_vector3(b)),
        )
    }

    /// The first mirror hit of the camera ray `eye + s d` (`d` in the mirror frame, any length)
    /// with `0 < s < s_max`: its parameter `s` and whether it is on the reflective face — what the
    /// mirror mask needs. The distance along the unit ray is `s |d|` (the pose is rigid).
    #[inline(always)]
    pub(super) fn hit_param(&self, d: crate::real::V3<f64>, s_max: f64) -> Option<(f64, bool)> {
        self.mirror
            .surface
            .intersect_ray(self.eye_local, d, 0.0, s_max)
            .map(|h| (h.t, h.on_reflective_face))
    }

    /// [`MirrorProbe::hit_param`] of four rays at once (`d` and `s_max` per lane), in f64x4 with
    /// the scalar path's operations in its order (the same IEEE results, lane by lane); a lane
    /// the quadratic's regular case does not cover (a ray along an asymptotic direction, or a
    /// vanishing `q`) is answered by the scalar path. The same results need the lanes' fused
    /// multiply-adds to be fused as the scalar `mul_add`s are: call it only where FMA is built
    /// in (`cfg!(target_feature = "fma")`, x86-64-v3 in this project's build).
    #[inline(always)]
    pub(super) fn hit_params_x4(
        &self,
        d: [crate::real::V3<f64>; 4],
        s_max: [f64; 4],
    ) -> [Option<(f64, bool)>; 4] {
        use wide::{f64x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};
        let sf = &self.mirror.surface;
        let o = self.eye_local;
        let lanes = |f: fn(&crate::real::V3<f64>) -> f64| f64x4::from(d.each_ref().map(f));
        let (dx, dy, dz) = (lanes(|v| v.x), lanes(|v| v.y), lanes(|v| v.z));
        let splat = f64x4::splat;
        let (a, b, h) = (splat(sf.a), splat(sf.b), splat(sf.half()));
        // Surface::ray_roots.
        let qa = dx * dx + dy * dy + a * dz * dz;
        let qb = splat(o.x) * dx + splat(o.y) * dy + a * splat(o.z) * dz + h * b * dz;
        let qc = splat(sf.value(o));
        let lin_tol = splat(f64::EPSILON * 8.0) * (dx * dx + dy * dy + dz * dz);
        let linear = qa.abs().cmp_le(lin_tol);
        // discriminant(): w = qa qc, e = fma(−qa, qc, w), f = fma(qb, qb, −w).
        let w = qa * qc;
        let e = (-qa).mul_add(qc, w);
        let f = qb.mul_add(qb, -w);
        let disc = f + e;
        let real = disc.cmp_ge(f64x4::ZERO);
        let root = disc.sqrt();
        let q = -(qb + root.copysign(qb));
        let q_zero = q.cmp_eq(f64x4::ZERO);
        let (t1, t2) = (q / qa, qc / q);
        let ordered = t1.cmp_le(t2);
        let (first, second) = (ordered.blend(t1, t2), ordered.blend(t2, t1));
        // Surface::intersect_ray on each root in turn.
        let (ox, oy, oz) = (splat(o.x), splat(o.y), splat(o.z));
        let s_max = f64x4::from(s_max);
        let test = |t: f64x4| {
            let (px, py, pz) = (ox + dx * t, oy + dy * t, oz + dz * t);
            let mut inside = t.cmp_gt(f64x4::ZERO)
                & t.cmp_lt(s_max)
                & pz.cmp_ge(splat(sf.z_min))
                & pz.cmp_le(splat(sf.z_max));
            if sf.aperture_squared.is_finite() {
                inside &= (px * px + py * py).cmp_le(splat(sf.aperture_squared));
            }
            let facing = splat(sf.sigma) * (px * dx + py * dy + (a * pz + h * b) * dz);
            (inside, facing.cmp_lt(f64x4::ZERO))
        };
        let ((in1, front1), (in2, front2)) = (test(first), test(second));
        let (m_linear, m_qzero, m_real) =
            (linear.move_mask(), q_zero.move_mask(), real.move_mask());
        let (m_in1, m_in2) = (in1.move_mask(), in2.move_mask());
        let (m_f1, m_f2) = (front1.move_mask(), front2.move_mask());
        let (t1s, t2s) = (first.to_array(), second.to_array());
        std::array::from_fn(|k| {
            let bit = |m: i32| m >> k & 1 == 1;
            if bit(m_linear) || (bit(m_real) && bit(m_qzero)) {
                self.hit_param(d[k], s_max.to_array()[k])
            } else if !bit(m_real) {
                None
            } else if bit(m_in1) {
                Some((t1s[k], bit(m_f1)))
            } else if bit(m_in2) {
                Some((t2s[k], bit(m_f2)))
            } else {
                None
            }
        })
    }

    /// The unit normal toward the reflective side at the mirror point `p` (world), from the
    /// quadric's gradient there (no intersection).
    #[inline]
    pub(super) fn normal_at(&self, p: DVec3) -> DVec3 {
        let s = &self.mirror.surface;
        let local = crate::real::V3::from_dvec3(self.mirror.mirror_from_world.transform_point3(p));
        let n = s.normal(local).to_dvec3() * s.sigma;
        self.mirror
            .world_from_mirror
            .transform_vector3(n)
            .normalize()
    }

    /// The first mirror hit of the camera ray along unit `d` before `t_max`.
    pub(super) fn hit(&self, d: DVec3, t_max: f64) -> Option<MirrorHit> {
        self.mirror.hit(self.eye, d, 0.0, t_max)
    }
}

/// A sphere holding the mirror, centred on its axis at the extent's mid-height z_c: radius² =
/// the largest `f(z) = ρ²(z) + (z − z_c)²` (ρ²(z) = C − Bz − Az²) over the heights where the
/// mirror has points — z in `[z₀, z₁]` with 0 ≤ ρ² ≤ a² (a the aperture) — found exactly among
/// its candidates: the ends of those intervals (z₀, z₁ and the roots of ρ² = 0 and ρ² = a²) and
/// the critical point z* = (B + 2z_c) / (2(1 − A)). For a sphere mirror it is the sphere itself
/// (`mirror_bounds`, the tessellation's, bounds the extent's cylinder instead: √2 × wider).
pub(super) fn enclosing_sphere(m: &crate::quadric::Mirror) -> (DVec3, f64) {
    let (z0, z1) = (m.extent.z_min, m.extent.z_max);
    let zc = 0.5 * (z0 + z1);
    let q = &m.quadric;
    let aperture2 = m.extent.aperture_radius.map_or(f64::INFINITY, |a| a * a);
    let mut candidates: ArrayVec<f64, 7> = ArrayVec::new();
    candidates.extend([z0, z1]);
    if q.a != 1.0 {
        candidates.push((q.b + 2.0 * zc) / (2.0 * (1.0 - q.a)));
    }
    // Roots of C − Bz − Az² = level, i.e. Az² + Bz + (level − C) = 0.
    for level in [0.0, aperture2] {
        if level.is_finite() {
            candidates.extend(quadratic_roots(q.a, q.b, level - q.c));
        }
    }
    let scale = 1.0 + q.c.abs() + z0.abs().max(z1.abs());
    let tol = 1e-9 * scale * scale;
    let r2 = candidates
        .iter()
        .copied()
        .filter(|z| (z0..=z1).contains(z))
        .filter(|&z| {
            let rho2 = q.radius_squared_at(z);
            rho2 >= -tol && rho2 <= aperture2 + tol
        })
        .map(|z| q.radius_squared_at(z).max(0.0) + (z - zc) * (z - zc))
        .fold(f64::NAN, f64::max);
    if !r2.is_finite() {
        return crate::tessellate::mirror_bounds_of(m);
    }
    let centre = m
        .world_from_mirror
        .transform_point3(DVec3::new(0.0, 0.0, zc));
    // A hair wider than the exact bound, for rounding.
    (centre, r2.sqrt() * (1.0 + 1e-9) + 1e-9 * scale)
}

/// The pixels where the mirror can be seen: per row, the columns whose rays meet the mirror's
/// enclosing sphere ([`sphere_row_span`], widened by a pixel for rounding), and the window of
/// rows and columns holding them all.
pub(super) struct MirrorRegion {
    /// Per image row, the half-open column range to probe (empty where none).
    spans: Vec<(u32, u32)>,
    pub(super) rows: std::ops::Range<u32>,
    pub(super) cols: std::ops::Range<u32>,
}

impl MirrorRegion {
    pub(super) fn new(probe: &MirrorProbe, cam: &Camera) -> Self {
        let (w, h) = (cam.width, cam.height);
        let gen = cam.rays();
        let spans: Vec<(u32, u32)> = (0..h)
            .map(|j| {
                let py = j as f64 + 0.5;
                let Some((s0, s1)) = sphere_row_span(&gen, cam.eye, probe.bounds, py) else {
                    return (0, 0);
                };
                // Columns whose centres i + ½ lie in [s0, s1], widened by one.
                let first = ((s0 - 0.5).floor() - 1.0).clamp(0.0, w as f64) as u32;
                let end = ((s1 - 0.5).ceil() + 2.0).clamp(0.0, w as f64) as u32;
                (first, end.max(first))
            })
            .collect();
        let used = || spans.iter().enumerate().filter(|(_, s)| s.1 > s.0);
        let rows = match (used().next(), used().next_back()) {
            (Some((a, _)), Some((b, _))) => a as u32..b as u32 + 1,
            _ => 0..0,
        };
        let cols = used().map(|(_, s)| s.0).min().unwrap_or(0)
            ..used().map(|(_, s)| s.1).max().unwrap_or(0);
        Self { spans, rows, cols }
    }

    /// Index of pixel `(i, j)` (inside the window) in a window-sized buffer.
    #[inline]
    pub(super) fn index(&self, i: usize, j: usize) -> usize {
        (j - self.rows.start as usize) * self.cols.len() + (i - self.cols.start as usize)
    }
}

/// Per-pixel mirror state (exact ray–quadric intersection across the region's spans, against
/// the direct view's depth) into `state` (image-sized), and the view depth of the hit of each
/// [`MIRROR_FRONT`] pixel into `hit_depth` (window-sized, written only there).
pub(super) fn mirror_pixels(
    probe: &MirrorProbe,
    cam: &Camera,
    region: &MirrorRegion,
    direct: &Visible,
    state: &mut Vec<u8>,
    hit_depth: &mut Vec<f32>,
) {
    let w = cam.width as usize;
    let gen = cam.rays();
    state.clear();
    state.resize(w * cam.height as usize, MIRROR_NONE);
    hit_depth.resize(region.rows.len() * region.cols.len(), f32::NAN);
    let cw = region.cols.len().max(1);
    let rows = region.rows.start as usize..region.rows.end as usize;
    // Four rows an item.
    pub(super) const ROWS: usize = 4;
    let items: Vec<_> = state[rows.start * w..rows.end * w]
        .chunks_mut(w * ROWS)
        .zip(hit_depth.chunks_mut(cw * ROWS))
        .enumerate()
        .collect();
    map_spinning(
        items,
        || (),
        |_, (k, (state_rows, depth_rows))| {
            let rows_here = state_rows.chunks_mut(w).zip(depth_rows.chunks_mut(cw));
            for (r, (row, depths)) in rows_here.enumerate() {
                let j = rows.start + k * ROWS + r;
                let (a, b) = probe.row_rays(&gen, j as f64 + 0.5);
                let (first, end) = (region.spans[j].0 as usize, region.spans[j].1 as usize);
                let ray = |i: usize| a + b * (i as f64 + 0.5);
                // The nearest object along the ray: its view depth is the ray parameter there.
                let s_obj = |i: usize| direct.depth[j * w + i] as f64;
                let mut keep = |i: usize, hit: Option<(f64, bool)>| {
                    row[i] = match hit {
                        None => MIRROR_NONE,
                        Some((s, true)) => {
                            depths[i - region.cols.start as usize] = s as f32;
                            MIRROR_FRONT
                        }
                        Some((_, false)) => MIRROR_BACK,
                    };
                };
                let mut i = first;
                // Four pixels at a time where the lanes' fused multiply-adds are the scalar
                // path's (the same answers, `the_mask_probe_agrees_with_the_ray_intersection`).
                if cfg!(target_feature = "fma") {
                    while i + 4 <= end {
                        let hits = probe.hit_params_x4(
                            std::array::from_fn(|k| ray(i + k)),
                            std::array::from_fn(|k| s_obj(i + k)),
                        );
                        for (k, hit) in hits.into_iter().enumerate() {
                            keep(i + k, hit);
                        }
                        i += 4;
                    }
                }
                for i in i..end {
                    keep(i, probe.hit_param(ray(i), s_obj(i)));
                }
            }
        },
    );
}

/// The pixel x-interval of row `py` whose rays from `eye` meet the sphere `(centre, radius)`;
/// `None` when none does. Rays `d(x) = a + x b` (unnormalised, [`RayGenerator::unnormalised`])
/// meet it where `(m·d)² − |d|² (|m|² − r²) ≥ 0` with `m = centre − eye` and `m·d > 0`: a
/// quadratic in x. With the sphere wholly in front of the camera its cone of rays meets the
/// image plane in an ellipse and the quadratic holds between its roots; otherwise (the eye
/// inside the sphere, the sphere reaching the camera's plane) the whole row `(−∞, ∞)`.
pub(super) fn sphere_row_span(
    gen: &crate::scene::camera::RayGenerator,
    eye: DVec3,
    (centre, radius): (DVec3, f64),
    py: f64,
) -> Option<(f64, f64)> {
    let all = Some((f64::NEG_INFINITY, f64::INFINITY));
    let m = centre - eye;
    let k = m.length_squared() - radius * radius;
    if k <= 0.0 || m.dot(gen.forward) <= radius {
        return all;
    }
    let a = gen.unnormalised(0.0, py);
    let b = gen.unnormalised(1.0, py) - a;
    let (ma, mb) = (m.dot(a), m.dot(b));
    let q2 = mb * mb - k * b.length_squared();
    let q1 = 2.0 * (ma * mb - k * a.dot(b));
    let q0 = ma * ma - k * a.length_squared();
    if q2 >= 0.0 {
        return all;
    }
    // q2 < 0: the quadratic is non-negative between its roots (sorted).
    let r = quadratic_roots(q2, q1, q0);
    Some((*r.first()?, *r.last()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;

    /// Every surface point inside the extent lies in the enclosing sphere, which is tight: the
    /// farthest sampled point is within 0.1 % of its radius (exactly the sphere for a sphere).
    #[test]
    fn the_enclosing_sphere_holds_the_mirror_and_is_tight() {
        for case in CASES {
            let ((a, b, c), (z_min, z_max, aperture_radius)) = case;
            let m = mirror(case, Face::Positive);
            let (centre, r) = enclosing_sphere(&m);
            let mut farthest: f64 = 0.0;
            for i in 0..=2000 {
                let z = z_min + (z_max - z_min) * i as f64 / 2000.0;
                let rho2 = m.quadric.radius_squared_at(z);
                if rho2 < 0.0 || aperture_radius.is_some_and(|a| rho2 > a * a) {
                    continue;
                }
                let p = DVec3::new(rho2.sqrt(), 0.0, z);
                farthest = farthest.max((p - centre).length());
            }
            assert!(farthest <= r, "{a} {b} {c}: {farthest} > {r}");
            assert!(farthest > 0.999 * r, "{a} {b} {c}: {farthest} ≪ {r}");
        }
        // The first test mirror is the sphere of radius 0.45.
        let sphere = mirror(CASES[0], Face::Positive);
        assert!((enclosing_sphere(&sphere).1 - 0.45).abs() < 1e-8);
    }

    /// The mask's intersection of unnormalised rays (`MirrorProbe::hit_param`, rays of any
    /// length) finds what `Surface::intersect_ray` finds for the unit ray: the same face and the
    /// same distance (to 1e-12 relative), or no hit, on the 7 test mirrors (apertures, both
    /// faces, every kind, a rotated and shifted pose) from 200 seeded eyes × 50 directions each,
    /// aimed around the mirror (more than a fifth of the rays must hit); and, where FMA is built
    /// in, `MirrorProbe::hit_params_x4` answers each of four lanes (that ray and three more,
    /// with depth limits) bit for bit as `hit_param` does.
    #[test]
    fn the_mask_probe_agrees_with_the_ray_intersection() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let faces = [Face::Positive, Face::Negative];
        let (mut hits, mut rays, mut x4_hits) = (0, 0, 0);
        for (k, case) in CASES.into_iter().enumerate() {
            let (a, b, c) = case.0;
            let pose = glam::DAffine3::from_rotation_translation(
                glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1),
                DVec3::new(0.5, -0.2, 1.0),
            );
            let m = mirror(case, faces[k % 2]).with_pose(pose);
            let (centre, radius) = enclosing_sphere(&m);
            for _ in 0..200 {
                let v = |rng: &mut rand_chacha::ChaCha8Rng| {
                    DVec3::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    )
                };
                let eye = centre + v(&mut rng).normalize() * radius * rng.gen_range(0.2..4.0);
                let probe = MirrorProbe::of(&m, eye);
                for _ in 0..50 {
                    let aim = centre + v(&mut rng) * radius - eye;
                    let unit = probe
                        .mirror
                        .mirror_from_world
                        .transform_vector3(aim.normalize());
                    let scale = rng.gen_range(0.5..3.0);
                    let want = probe.mirror.surface.intersect_ray(
                        probe.eye_local,
                        crate::real::V3::from_dvec3(unit),
                        0.0,
                        f64::INFINITY,
                    );
                    let got =
                        probe.hit_param(crate::real::V3::from_dvec3(unit * scale), f64::INFINITY);
                    // Four lanes: this ray, scaled, and three more, each with a depth limit
                    // that may cut it short; every lane as the scalar path answers it.
                    let lanes: [(crate::real::V3<f64>, f64); 4] = std::array::from_fn(|k| {
                        let dir = if k == 0 {
                            unit * scale
                        } else {
                            (centre + v(&mut rng) * radius - eye) * rng.gen_range(0.5..3.0)
                        };
                        let limit = if rng.gen_bool(0.3) {
                            rng.gen_range(0.0..3.0)
                        } else {
                            f64::INFINITY
                        };
                        (
                            crate::real::V3::from_dvec3(
                                probe.mirror.mirror_from_world.transform_vector3(dir),
                            ),
                            limit,
                        )
                    });
                    let x4 = probe.hit_params_x4(lanes.map(|l| l.0), lanes.map(|l| l.1));
                    let lanes_checked = if cfg!(target_feature = "fma") { 4 } else { 0 };
                    for (lane, (d, limit)) in x4.iter().zip(lanes).take(lanes_checked) {
                        let scalar = probe.hit_param(d, limit);
                        assert_eq!(
                            lane.map(|(s, f)| (s.to_bits(), f)),
                            scalar.map(|(s, f)| (s.to_bits(), f)),
                            "{a} {b} {c} {eye}"
                        );
                        x4_hits += scalar.is_some() as usize;
                    }
                    rays += 1;
                    match (want, got) {
                        (None, None) => {}
                        (Some(w), Some((s, front))) => {
                            hits += 1;
                            assert_eq!(w.on_reflective_face, front, "{a} {b} {c} {eye}");
                            assert!(
                                (s * scale - w.t).abs() <= 1e-12 * w.t.max(1.0),
                                "{} vs {}",
                                s * scale,
                                w.t
                            );
                        }
                        (w, g) => panic!("{a} {b} {c} eye {eye} aim {aim}: {w:?} vs {g:?}"),
                    }
                }
            }
        }
        assert!(hits > rays / 5 && hits < rays, "{hits} of {rays}");
        assert!(
            !cfg!(target_feature = "fma") || (x4_hits > rays / 2 && x4_hits < 4 * rays),
            "{x4_hits} of {}",
            4 * rays
        );
    }
}
