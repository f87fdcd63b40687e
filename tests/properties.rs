//! Property tests (proptest, fixed seed) over random configurations of every mirror kind and face:
//! the law of reflection and the estimate's finiteness for every returned point of every solver;
//! the sensitivity bounds the first-order motion of R when c or P moves; the answer does not
//! depend on where the mirror is posed; the f32 strategy's kept points are within the bound the
//! condition estimate gives them.

use catoptric::bench::MirrorCase;
use catoptric::reflect::{
    solve_f32_checked, Options, Precision, ReflectionPoint, Reflections, Solver, Target,
    F32_ESTIMATE_SAFETY,
};
use catoptric::Face;
use glam::{DAffine3, DQuat, DVec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(2026),
        failure_persistence: None,
        ..Config::default()
    }
}

/// A configuration: mirror case and face, camera centre and point, both on the reflective side
/// (convex face: anywhere in a box of ±6 around the mirror; concave face: inside its bowl).
#[derive(Clone, Copy, Debug)]
struct Setup {
    case: MirrorCase,
    face: Face,
    eye: DVec3,
    point: DVec3,
}

fn vec3(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn setup() -> impl Strategy<Value = Setup> {
    (0..5usize, any::<bool>())
        .prop_flat_map(|(k, convex)| {
            let case = MirrorCase::ALL[k];
            let face = if convex {
                Face::Positive
            } else {
                Face::Negative
            };
            let m = case.mirror(face);
            let zc = 0.5 * (m.extent.z_min + m.extent.z_max);
            let half = if convex {
                6.0
            } else {
                0.5 * (m.extent.z_max - m.extent.z_min).max(2.0)
            };
            let centre = DVec3::new(0.0, 0.0, zc);
            (vec3(half), vec3(half)).prop_map(move |(a, b)| Setup {
                case,
                face,
                eye: centre + a,
                point: centre + b,
            })
        })
        .prop_filter("camera and point on the reflective side", |s| {
            let m = s.case.mirror(s.face);
            let side = |p: DVec3| m.quadric.value(p) * s.face.sigma() > 1e-3;
            side(s.eye) && side(s.point)
        })
}

fn solve(s: &Setup, solver: Solver, eye: DVec3, point: DVec3) -> Reflections {
    let m = s.case.mirror(s.face);
    m.reflections(eye, point, &Options::new(solver, Precision::F64))
}

/// The nearest returned point to `p`.
fn nearest(points: &[ReflectionPoint], p: DVec3) -> Option<&ReflectionPoint> {
    points
        .iter()
        .min_by(|a, b| (a.point - p).length().total_cmp(&(b.point - p).length()))
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn every_returned_point_obeys_the_law_with_a_finite_estimate(s in setup()) {
        let m = s.case.mirror(s.face);
        for solver in [Solver::QuadricIntersection, Solver::Polynomial, Solver::Fast, Solver::Reference] {
            let r = solve(&s, solver, s.eye, s.point);
            for p in r.points() {
                let d = (p.point - s.eye).length().min((p.point - s.point).length());
                let floor = 1e-12f64.max(64.0 * f64::EPSILON * (s.eye.length() + p.point.length() + 2.0) / d);
                prop_assert!(p.point.is_finite());
                prop_assert!(p.residual_rad <= floor, "{solver:?} {p:?}");
                prop_assert!(m.quadric.value(p.point).abs() <= 1e-12 * (1.0 + p.point.length_squared()));
                let e = p.sensitivity;
                prop_assert!(e.error.is_finite() && e.error > 0.0, "{e:?}");
                prop_assert!(e.to_eye.is_finite() && e.to_target.is_finite() && e.condition().is_finite());
                prop_assert!(e.image_error_rad() >= 0.0 && e.image_error_rad().is_finite());
            }
        }
    }

    #[test]
    fn the_sensitivity_bounds_how_far_r_moves_with_c_and_p(
        s in setup(),
        dir in vec3(1.0).prop_filter("nonzero", |v| v.length() > 0.1),
    ) {
        let base = solve(&s, Solver::Polynomial, s.eye, s.point);
        let h = 1e-6;
        let du = dir.normalize() * h;
        let moved_eye = solve(&s, Solver::Polynomial, s.eye + du, s.point);
        let moved_point = solve(&s, Solver::Polynomial, s.eye, s.point + du);
        for p in base.points() {
            let e = p.sensitivity;
            // Away from folds and the contour (where the first-order picture breaks down over a
            // step of 1e-6, and solutions may appear or vanish).
            if e.condition() > 1e3 {
                continue;
            }
            let slack = 1e-12 + 1e3 * h * h;
            if let Some(q) = nearest(moved_eye.points(), p.point) {
                let dr = (q.point - p.point).length();
                prop_assert!(dr <= 1.01 * e.to_eye * h + slack, "c moved: |ΔR| {dr:e} vs {e:?}");
            }
            if let Some(q) = nearest(moved_point.points(), p.point) {
                let dr = (q.point - p.point).length();
                prop_assert!(dr <= 1.01 * e.to_target * h + slack, "P moved: |ΔR| {dr:e} vs {e:?}");
            }
        }
    }

    #[test]
    fn the_answer_does_not_depend_on_the_mirror_pose(
        s in setup(),
        axis in vec3(1.0).prop_filter("nonzero", |v| v.length() > 0.1),
        angle in -3.1..3.1f64,
        shift in vec3(10.0),
    ) {
        let pose = DAffine3::from_rotation_translation(DQuat::from_axis_angle(axis.normalize(), angle), shift);
        let local = s.case.mirror(s.face);
        let posed = local.with_pose(pose);
        for solver in [Solver::Polynomial, Solver::Fast] {
            let a = local.reflections(s.eye, Target::Point(s.point), &Options::new(solver, Precision::F64));
            let b = posed.reflections(pose.transform_point3(s.eye), Target::Point(pose.transform_point3(s.point)), &Options::new(solver, Precision::F64));
            let (pa, pb) = (a.points(), b.points());
            // Solution counts may differ only for a point the estimate flags (a near-double root).
            if pa.len() != pb.len() {
                prop_assert!(pa.iter().chain(pb).any(|p| p.sensitivity.condition() > 1e6), "{a:?} vs {b:?}");
                continue;
            }
            for p in pa {
                let q = nearest(pb, pose.transform_point3(p.point)).unwrap();
                let d = (q.point - pose.transform_point3(p.point)).length();
                prop_assert!(d <= 8.0 * (p.sensitivity.error + q.sensitivity.error) + 1e-14, "{solver:?}: {d:e} {p:?} {q:?}");
            }
        }
    }

    #[test]
    fn the_f32_strategy_keeps_only_points_within_their_predicted_error(s in setup()) {
        let m = s.case.mirror(s.face);
        for solver in [Solver::QuadricIntersection, Solver::Polynomial, Solver::Fast] {
            // A bound of 1e-4 rad: 0.1 px for a camera of 1000 px focal length.
            let (r32, fell_back) = solve_f32_checked(&m.surface(), s.eye, Target::Point(s.point), solver, 1e-4);
            let r64 = solve(&s, Solver::Polynomial, s.eye, s.point);
            if fell_back {
                continue;
            }
            for p in r32.points() {
                let q = nearest(r64.points(), p.point);
                prop_assume!(q.is_some());
                let d = (q.unwrap().point - p.point).length();
                prop_assert!(d <= F32_ESTIMATE_SAFETY * p.sensitivity.error, "{solver:?}: {d:e} vs {:?}", p.sensitivity);
            }
        }
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// Inside an ellipsoid the occlusion test is skipped (the segments from a mirror point to
    /// interior points stay inside the convex body): on a partial mirror (a z band), no returned
    /// point of any solver has a segment to c or P that meets the mirror again.
    #[test]
    fn inside_an_ellipsoid_no_returned_point_is_occluded(
        along in 0.5f64..2.0,
        (z0, z1) in (-1.0f64..0.2, 0.3f64..1.0),
        u in vec3(0.45), v in vec3(0.45),
    ) {
        let m = catoptric::Mirror::ellipsoid(along, 1.0)
            .unwrap()
            .with_face(Face::Negative)
            .with_z_range(z0 * along, z1 * along)
            .unwrap();
        // Scale the unit-box samples into the ellipsoid.
        let (eye, point) = (u * DVec3::new(1.0, 1.0, along), v * DVec3::new(1.0, 1.0, along));
        prop_assume!(m.quadric.value(eye) < 0.0 && m.quadric.value(point) < 0.0);
        let s = m.surface::<f64>();
        for solver in [Solver::QuadricIntersection, Solver::Polynomial, Solver::Fast, Solver::Reference] {
            let r = catoptric::reflect::solve(&s, eye, Target::Point(point), &Options::new(solver, Precision::F64));
            for p in r.points() {
                let x = catoptric::real::V3::from_dvec3(p.point);
                for q in [eye, point] {
                    let (d, l) = catoptric::real::V3::from_dvec3(q - p.point).normalize_len();
                    prop_assert!(!s.segment_hits_mirror(x, d, l), "{solver:?} {p:?} to {q}");
                }
            }
        }
    }
}
