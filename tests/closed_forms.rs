//! The closed-form configurations of the math note §6 and the hard cases of §5, each as a named
//! test with its known answer, for every solver.

use catoptric::reflect::{solve, Options, Precision, Reflections, Solver, Target};
use catoptric::{Face, Mirror, NotVisibleReason, Sheet};
use glam::DVec3;

fn solve_all(m: &Mirror, eye: DVec3, t: Target) -> Vec<(Solver, Reflections)> {
    let s = m.surface::<f64>();
    Solver::ALL
        .iter()
        .map(|&sv| (sv, solve(&s, eye, t, &Options::new(sv, Precision::F64))))
        .collect()
}

fn assert_points(m: &Mirror, eye: DVec3, t: Target, want: &[DVec3], tol: f64) {
    for (sv, r) in solve_all(m, eye, t) {
        let got = r.points();
        assert_eq!(got.len(), want.len(), "{sv:?}: {r:?}, want {want:?}");
        for w in want {
            let best = got
                .iter()
                .map(|p| (p.point - *w).length())
                .fold(f64::INFINITY, f64::min);
            assert!(
                best <= tol,
                "{sv:?}: {w:?} not found (closest {best:e}) in {got:?}"
            );
        }
        for p in got {
            assert!(
                p.residual_rad <= 1e-12,
                "{sv:?}: residual {:e}",
                p.residual_rad
            );
        }
    }
}

#[test]
fn sphere_with_equal_distances_reflects_at_the_bisector() {
    // §6.1: |c| = |P| ⇒ R = r (c + P)/|c + P|.
    let m = Mirror::sphere(1.5).unwrap();
    let c = DVec3::new(3.0, 1.0, -0.5);
    let p = DVec3::new(-1.0, 2.5, 1.7);
    let p = p * (c.length() / p.length());
    let r = 1.5 * (c + p).normalize();
    assert_points(&m, c, Target::Point(p), &[r], 1e-12);
}

#[test]
fn hyperbolic_mirror_with_camera_at_a_focus_is_central() {
    // §6.2: camera at F1 = 0, upper sheet, R = where segment P → F2 meets the sheet.
    let (a, b) = (1.0, 0.8);
    let m = Mirror::hyperboloid_sheet(a, b, Sheet::Upper, 3.0).unwrap();
    let [f1, f2] = Mirror::hyperboloid_foci(a, b);
    let s = m.surface::<f64>();
    for p in [
        DVec3::new(4.0, 1.0, 2.0),
        DVec3::new(-2.0, 3.0, 2.5),
        DVec3::new(0.5, -5.0, 0.5),
    ] {
        let d = (f2 - p).normalize();
        let hit = s
            .intersect_ray(
                catoptric::real::V3::from_dvec3(p),
                catoptric::real::V3::from_dvec3(d),
                0.0,
                f64::INFINITY,
            )
            .unwrap();
        assert_points(&m, f1, Target::Point(p), &[hit.point.to_dvec3()], 1e-10);
    }
}

#[test]
fn ellipsoid_seen_from_a_focus_gives_two_images() {
    // §6.3: inside an ellipsoid (σ = −1), camera at F1: both intersections of the line F2–P with
    // the ellipsoid are reflection points.
    let (along, across) = (2.0, 1.2);
    let m = Mirror::ellipsoid(along, across)
        .unwrap()
        .with_face(Face::Negative);
    let f = (along * along - across * across).sqrt();
    let (f1, f2) = (DVec3::new(0.0, 0.0, -f), DVec3::new(0.0, 0.0, f));
    let s = m.surface::<f64>();
    for p in [
        DVec3::new(0.3, 0.2, 0.4),
        DVec3::new(-0.5, 0.1, -0.3),
        DVec3::new(0.0, 0.6, 1.0),
    ] {
        let d = (p - f2).normalize();
        let (ts, n) = s.ray_roots(
            catoptric::real::V3::from_dvec3(f2),
            catoptric::real::V3::from_dvec3(d),
        );
        assert_eq!(n, 2);
        let want: Vec<DVec3> = ts.iter().map(|&t| f2 + d * t).collect();
        assert_points(&m, f1, Target::Point(p), &want, 1e-10);
    }
}

#[test]
fn parabolic_mirror_with_camera_at_the_focus_reflects_parallel_to_the_axis() {
    // §6.4: R is where the line through P parallel to the axis meets the mirror (concave face).
    let f = 0.5;
    let m = Mirror::paraboloid(f, 2.0)
        .unwrap()
        .with_face(Face::Negative);
    let focus = DVec3::new(0.0, 0.0, f);
    for p in [DVec3::new(0.7, 0.3, 3.0), DVec3::new(-1.0, 1.2, 5.0)] {
        let rho2 = p.x * p.x + p.y * p.y;
        let r = DVec3::new(p.x, p.y, rho2 / (4.0 * f));
        assert_points(&m, focus, Target::Point(p), &[r], 1e-10);
    }
}

#[test]
fn sphere_quartic_agrees_with_a_brute_force_arc_search() {
    // §6.5: any c, P on a sphere: the equal-angle residual along the great circle, brute-forced
    // on 10⁶ samples then bisected, gives the same visible point.
    let m = Mirror::sphere(1.0).unwrap();
    let c = DVec3::new(2.0, 0.3, 0.1);
    let p = DVec3::new(-0.4, 3.0, 0.7);
    let e1 = c.normalize();
    let e2 = (p - e1 * e1.dot(p)).normalize();
    let g = |th: f64| {
        let r = e1 * th.cos() + e2 * th.sin();
        r.dot((c - r).normalize()) - r.dot((p - r).normalize())
    };
    let tp = e2.dot(p).atan2(e1.dot(p));
    let n = 1_000_000;
    let mut root = None;
    for i in 0..n {
        let (a, b) = (tp * i as f64 / n as f64, tp * (i + 1) as f64 / n as f64);
        if (g(a) < 0.0) != (g(b) < 0.0) {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if (g(mid) < 0.0) == (g(lo) < 0.0) {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            root = Some(0.5 * (lo + hi));
        }
    }
    let th = root.expect("one root on the minor arc");
    assert_points(
        &m,
        c,
        Target::Point(p),
        &[e1 * th.cos() + e2 * th.sin()],
        1e-12,
    );
}

// ---- §5 hard cases ----------------------------------------------------------------------------

#[test]
fn camera_and_point_on_the_axis_of_a_convex_mirror_give_the_vertex() {
    let m = Mirror::ellipsoid(2.0, 1.0).unwrap();
    for (sv, r) in solve_all(
        &m,
        DVec3::new(0.0, 0.0, 5.0),
        Target::Point(DVec3::new(0.0, 0.0, 3.0)),
    ) {
        match r {
            Reflections::Degenerate(d) => {
                assert_eq!(d.vertices.len(), 1, "{sv:?}");
                assert!((d.vertices[0].point - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-15);
                assert!(d.rings.is_empty(), "{sv:?}: {d:?}");
            }
            other => panic!("{sv:?}: expected degenerate, got {other:?}"),
        }
    }
}

#[test]
fn camera_and_point_on_the_axis_of_a_concave_sphere_give_a_ring() {
    // Inside a unit sphere, c = (0,0,0.5), P = (0,0,−0.5): by symmetry the ring at z = 0 reflects
    // c into P (equal angles to the radial normal), and the vertices z = ±1 are normal incidence.
    let m = Mirror::sphere(1.0).unwrap().with_face(Face::Negative);
    for (sv, r) in solve_all(
        &m,
        DVec3::new(0.0, 0.0, 0.5),
        Target::Point(DVec3::new(0.0, 0.0, -0.5)),
    ) {
        let Reflections::Degenerate(d) = r else {
            panic!("{sv:?}: {r:?}")
        };
        assert_eq!(d.rings.len(), 1, "{sv:?}: {d:?}");
        let ring = d.rings[0];
        assert!((ring.radius - 1.0).abs() < 1e-12, "{ring:?}");
        assert!(ring.center.length() < 1e-12, "{ring:?}");
        assert!(ring.residual_rad < 1e-12);
        assert_eq!(ring.visible_fraction, 1.0);
        assert_eq!(d.vertices.len(), 2, "{sv:?}: {d:?}");
    }
}

#[test]
fn camera_on_the_axis_uses_the_meridian_model() {
    let m = Mirror::paraboloid(0.5, 2.0).unwrap();
    let eye = DVec3::new(0.0, 0.0, -3.0);
    let p = DVec3::new(2.0, 1.0, -1.0);
    let all = solve_all(&m, eye, Target::Point(p));
    let reference = all[2].1.points().to_vec();
    assert_eq!(reference.len(), 1);
    for (sv, r) in &all {
        assert_eq!(r.points().len(), 1, "{sv:?}");
        assert!(
            (r.points()[0].point - reference[0].point).length() < 1e-12,
            "{sv:?}"
        );
        // The reflection point lies in the meridian plane of P.
        let q = r.points()[0].point;
        assert!((q.x * p.y - q.y * p.x).abs() < 1e-12);
    }
}

#[test]
fn line_parallel_to_the_axis_is_planar() {
    let m = Mirror::ellipsoid(1.0, 2.0).unwrap();
    let eye = DVec3::new(2.5, 1.0, 3.0);
    let p = DVec3::new(2.5, 1.0, -2.0);
    for (sv, r) in solve_all(&m, eye, Target::Point(p)) {
        assert_eq!(r.points().len(), 1, "{sv:?}: {r:?}");
        assert!(r.points()[0].residual_rad < 1e-12);
    }
}

#[test]
fn grazing_incidence_keeps_full_accuracy_up_to_the_contour() {
    // Points approaching the occluding contour seen from c: n̂·û_c down to 1e-8.
    let m = Mirror::sphere(1.0).unwrap();
    let eye = DVec3::new(3.0, 0.0, 0.0);
    for k in 2..=8 {
        let cos_c = 10f64.powi(-k);
        // R on the circle in the xy plane with n̂·û_c = cos_c, reflected toward P far along r̂.
        let mut th: f64 = (1.0 / 3.0f64).acos();
        for _ in 0..100 {
            let r = DVec3::new(th.cos(), th.sin(), 0.0);
            let f = r.dot((eye - r).normalize()) - cos_c;
            let h = 1e-7;
            let r2 = DVec3::new((th + h).cos(), (th + h).sin(), 0.0);
            let f2 = r2.dot((eye - r2).normalize()) - cos_c;
            th -= f * h / (f2 - f);
        }
        let r = DVec3::new(th.cos(), th.sin(), 0.0);
        let uc = (eye - r).normalize();
        let refl = r * (2.0 * r.dot(uc)) - uc;
        let p = r + refl * 2.0;
        for (sv, out) in solve_all(&m, eye, Target::Point(p)) {
            let pts = out.points();
            assert_eq!(pts.len(), 1, "{sv:?} at n·u = 1e-{k}: {out:?}");
            assert!(
                (pts[0].point - r).length() < 1e-7,
                "{sv:?} at 1e-{k}: {:e}",
                (pts[0].point - r).length()
            );
            assert!(
                pts[0].residual_rad < 1e-12,
                "{sv:?} at 1e-{k}: {:e}",
                pts[0].residual_rad
            );
        }
    }
}

#[test]
fn point_on_the_surface_reflects_at_itself() {
    let m = Mirror::ellipsoid(2.0, 1.0).unwrap();
    let eye = DVec3::new(3.0, 1.0, 1.0);
    let z: f64 = 0.7;
    let rho = (1.0 - z * z / 4.0).sqrt();
    let on = DVec3::new(rho * 0.6, rho * 0.8, z);
    for d in [0.0, 1e-12, 1e-9, 1e-6] {
        let n = m.quadric.normal(on).normalize();
        let p = on + n * d;
        for (sv, r) in solve_all(&m, eye, Target::Point(p)) {
            let pts = r.points();
            assert_eq!(pts.len(), 1, "{sv:?} at d = {d:e}: {r:?}");
            assert!(
                (pts[0].point - on).length() <= 4.0 * d + 1e-12,
                "{sv:?} d = {d:e}"
            );
        }
    }
}

#[test]
fn far_points_and_directions_agree() {
    // A point at 1e12 and the direction toward it give the same reflection point (to 1e-11).
    let m = Mirror::ellipsoid(2.0, 1.0).unwrap();
    let eye = DVec3::new(3.0, 1.0, 1.0);
    let dir = DVec3::new(0.6, -0.8, 0.3).normalize();
    let s = m.surface::<f64>();
    for sv in Solver::ALL {
        let a = solve(
            &s,
            eye,
            Target::Point(dir * 1e12),
            &Options::new(sv, Precision::F64),
        );
        let b = solve(
            &s,
            eye,
            Target::Direction(dir),
            &Options::new(sv, Precision::F64),
        );
        assert_eq!(a.points().len(), 1, "{sv:?}");
        assert_eq!(b.points().len(), 1, "{sv:?}");
        assert!(
            (a.points()[0].point - b.points()[0].point).length() < 1e-10,
            "{sv:?}"
        );
    }
}

#[test]
fn near_sphere_ellipsoids_stay_stable() {
    // A → 1 from both sides (down to 1e-12): the reflection point tends to the sphere's.
    let eye = DVec3::new(3.0, 1.0, 2.0);
    let p = DVec3::new(-1.0, 4.0, 0.5);
    let sphere = Mirror::sphere(1.0).unwrap();
    let r0 = solve(
        &sphere.surface(),
        eye,
        Target::Point(p),
        &Options::new(Solver::Reference, Precision::F64),
    )
    .points()[0]
        .point;
    for k in [3, 6, 9, 12] {
        for sign in [-1.0, 1.0] {
            let a = 1.0 + sign * 10f64.powi(-k);
            let m = Mirror::raw(a, 0.0, 1.0, -1.0 / a.sqrt(), 1.0 / a.sqrt()).unwrap();
            for (sv, r) in solve_all(&m, eye, Target::Point(p)) {
                let pts = r.points();
                assert_eq!(pts.len(), 1, "{sv:?} A = {a}");
                assert!(
                    (pts[0].point - r0).length() < 10.0 * 10f64.powi(-k),
                    "{sv:?} A = {a}"
                );
                assert!(pts[0].residual_rad < 1e-12);
            }
        }
    }
}

#[test]
fn point_behind_a_convex_mirror_is_not_visible() {
    let m = Mirror::sphere(1.0).unwrap();
    for (sv, r) in solve_all(
        &m,
        DVec3::new(3.0, 0.0, 0.0),
        Target::Point(DVec3::new(-3.0, 0.1, 0.0)),
    ) {
        assert_eq!(
            r,
            Reflections::NotVisible(NotVisibleReason::Behind),
            "{sv:?}"
        );
    }
}

#[test]
fn camera_inside_a_convex_mirror_sees_nothing() {
    let m = Mirror::sphere(1.0).unwrap();
    for (sv, r) in solve_all(
        &m,
        DVec3::new(0.2, 0.1, 0.0),
        Target::Point(DVec3::new(-3.0, 0.5, 0.0)),
    ) {
        assert!(matches!(r, Reflections::NotVisible(_)), "{sv:?}: {r:?}");
    }
}

#[test]
fn solution_outside_the_extent_is_reported_as_such() {
    // A hemisphere z ≥ 0; the reflection point of this configuration is at z < 0.
    let m = Mirror::sphere(1.0).unwrap().with_z_range(0.0, 1.0).unwrap();
    for (sv, r) in solve_all(
        &m,
        DVec3::new(3.0, 0.0, -1.0),
        Target::Point(DVec3::new(0.0, 3.0, -1.0)),
    ) {
        assert_eq!(
            r,
            Reflections::NotVisible(NotVisibleReason::OutsideExtent),
            "{sv:?}"
        );
    }
}

/// A mirror whose z range is far wider than the configuration (a paraboloid z = ρ² cut at
/// z = 10⁴ and 10⁶): the polynomial solver (and the fast path's fallback) still finds the
/// reflection point it finds on the same mirror cut at z = 10 — interpolated over the whole
/// range, the degree-7 polynomial lost it in rounding.
#[test]
fn very_wide_mirror_keeps_its_reflection_point() {
    use catoptric::bench::MirrorCase;
    use catoptric::quadric::Surface;
    let base = MirrorCase::Paraboloid
        .mirror(Face::Positive)
        .surface::<f64>();
    let eye = DVec3::new(2.0155262736413535, 1.0935371843700488, 1.495991426992969);
    let target = Target::Point(glam::DVec3::new(
        -0.6039816078187256,
        3.714657855602485,
        4.421919036513813,
    ));
    let point = |z_max: f64, solver| {
        let s = Surface { z_max, ..base };
        match solve(&s, eye, target, &Options::new(solver, Precision::F64)).points() {
            [p] => {
                assert!(p.residual_rad <= 1e-12, "residual {:e}", p.residual_rad);
                p.point
            }
            other => panic!("z_max {z_max}, {}: {} points", solver.name(), other.len()),
        }
    };
    let expected = point(10.0, Solver::Polynomial);
    assert!((expected.z - 2.81186094641918).abs() < 1e-9, "{expected:?}");
    for z_max in [1e4, 1e6] {
        for solver in [Solver::Polynomial, Solver::Fast] {
            let p = point(z_max, solver);
            assert!(
                (p - expected).length() <= 1e-9,
                "z_max {z_max}: {p:?} vs {expected:?}"
            );
        }
    }
}
