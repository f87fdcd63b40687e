//! The batched API returns what the scalar solvers return, configuration by configuration: the
//! same status (and reason), the same number of points, the points within 1e-9 of the mirror
//! size and their error estimates within 1e-6 relative, every f64 law residual ≤ 1e-12 rad, and no
//! NaN (one documented exception: a solution outside the extent that the scalar path's
//! polynomial fallback calls "behind" (or gives up on) is "outside extent" for the batch, and must
//! show on the
//! same mirror with a 100 times wider extent) — on the seeded workloads of every mirror kind and face (near points, far points and
//! directions), for block lengths that are not a multiple of the lane count.

// `!(x <= bound)` on purpose: a NaN must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use catoptric::bench::{face_name, workload, MirrorCase};
use catoptric::quadric::Surface;
use catoptric::reflect::batch::solve_into;
use catoptric::reflect::{
    solve, NotVisibleReason, Options, Precision, Reflections, Solver, Target,
};
use catoptric::Face;
use glam::DVec3;

fn same_answer(
    batch: &Reflections,
    scalar: &Reflections,
    scale: f64,
    max_residual: f64,
    widened: impl Fn() -> Reflections,
) -> Result<(), String> {
    match (batch, scalar) {
        (Reflections::Visible(a), Reflections::Visible(b)) => {
            if a.len() != b.len() {
                return Err(format!("{} points vs {}", a.len(), b.len()));
            }
            for (p, q) in a.iter().zip(b) {
                let d = (p.point - q.point).length();
                if !(d <= 1e-9 * scale) {
                    return Err(format!(
                        "points {:?} vs {:?} ({d:e} apart)",
                        p.point, q.point
                    ));
                }
                let e = (p.sensitivity.error / q.sensitivity.error - 1.0).abs();
                if !(e <= 1e-6) {
                    return Err(format!(
                        "error estimates {:e} vs {:e}",
                        p.sensitivity.error, q.sensitivity.error
                    ));
                }
                if !(p.residual_rad <= max_residual.max(q.residual_rad)) {
                    return Err(format!("residual {:e}", p.residual_rad));
                }
            }
            Ok(())
        }
        (Reflections::NotVisible(a), Reflections::NotVisible(b)) if a == b => Ok(()),
        // The polynomial solver (the scalar fast path's fallback) searches the extent only and
        // calls a solution outside it "behind"; the batched Gauss–Newton finds it on the whole
        // sheet. The same mirror with its extent widened 100-fold must then show it (to the
        // polynomial or the reference solver).
        // (Likewise where the scalar path gave up: `no_convergence`.)
        (
            Reflections::NotVisible(NotVisibleReason::OutsideExtent),
            Reflections::NotVisible(NotVisibleReason::Behind | NotVisibleReason::NoConvergence),
        ) => match widened() {
            Reflections::Visible(_) => Ok(()),
            other => Err(format!(
                "outside_extent vs behind; the widened mirror says {other:?}"
            )),
        },
        (Reflections::Degenerate(_), Reflections::Degenerate(_)) => (batch == scalar)
            .then_some(())
            .ok_or_else(|| "degenerate answers differ".into()),
        _ => Err(format!("{batch:?} vs {scalar:?}")),
    }
}

#[test]
fn batches_return_the_scalar_answers() {
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (m, cfgs) = workload(case, face, 6000, 77);
            let s = m.surface::<f64>();
            let scale = m.extent.z_max - m.extent.z_min;
            let items: Vec<(DVec3, Target)> = cfgs.iter().map(|c| (c.eye, c.target)).collect();
            for (solver, precision, n) in [
                (Solver::Fast, Precision::F64, items.len()),
                (Solver::Fast, Precision::F32, 600),
                (Solver::Polynomial, Precision::F64, 300),
                (Solver::QuadricIntersection, Precision::F64, 300),
            ] {
                // Odd block lengths: every lane position and the padded tail are exercised.
                let mut out = Vec::new();
                for block in items[..n].chunks(61) {
                    append_batch(&s, block, &Options::new(solver, precision), &mut out);
                }
                assert_eq!(out.len(), n);
                let mut visible = 0;
                for (k, (answer, &(eye, target))) in out.iter().zip(&items).enumerate() {
                    let scalar = solve(&s, eye, target, &Options::new(solver, precision));
                    visible += matches!(scalar, Reflections::Visible(_)) as usize;
                    let max_residual = if precision == Precision::F64 {
                        1e-12
                    } else {
                        0.0
                    };
                    let widened = || {
                        let w = Surface {
                            z_min: if case == MirrorCase::HyperboloidSheet {
                                s.z_min
                            } else {
                                s.z_min - 100.0 * scale
                            },
                            z_max: s.z_max + 100.0 * scale,
                            aperture_squared: f64::INFINITY,
                            ..s
                        };
                        let found =
                            |solver| solve(&w, eye, target, &Options::new(solver, Precision::F64));
                        match found(Solver::Polynomial) {
                            Reflections::Visible(v) => Reflections::Visible(v),
                            _ => found(Solver::Reference),
                        }
                    };
                    if let Err(why) = same_answer(answer, &scalar, scale, max_residual, widened) {
                        panic!(
                            "{} {} {} {}: configuration {k} ({eye:?}, {target:?}): {why}",
                            solver.name(),
                            precision.name(),
                            case.name(),
                            face_name(face)
                        );
                    }
                }
                // The workloads are not degenerate: most configurations have a point.
                assert!(
                    visible * 4 > n,
                    "{} {}: {visible} of {n} visible",
                    case.name(),
                    face_name(face)
                );
            }
        }
    }
}

#[test]
fn batches_overwrite_earlier_answers_in_place() {
    let (m, cfgs) = workload(MirrorCase::Sphere, Face::Positive, 256, 5);
    let s = m.surface::<f64>();
    let items: Vec<(DVec3, Target)> = cfgs.iter().map(|c| (c.eye, c.target)).collect();
    let mut fresh = Vec::new();
    append_batch(&s, &items, &Options::default(), &mut fresh);
    // Answers of another frame (shifted by one) are overwritten with this frame's.
    let mut reused = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); items.len()];
    solve_into(
        &s,
        &items[1..],
        &Options::new(Solver::Fast, Precision::F64),
        &mut reused[1..],
    );
    solve_into(
        &s,
        &items,
        &Options::new(Solver::Fast, Precision::F64),
        &mut reused,
    );
    assert_eq!(fresh, reused);
    // Non-finite input is an answer like any other.
    let bad = [(
        DVec3::new(f64::NAN, 0.0, 3.0),
        Target::Point(DVec3::new(0.0, 2.0, 2.0)),
    )];
    let mut out = Vec::new();
    append_batch(&s, &bad, &Options::default(), &mut out);
    assert_eq!(
        out,
        vec![Reflections::NotVisible(NotVisibleReason::InvalidInput)]
    );
}

/// Appends the batched answers for `items` to `out`.
fn append_batch(
    s: &Surface<f64>,
    items: &[(DVec3, Target)],
    options: &Options,
    out: &mut Vec<Reflections>,
) {
    let start = out.len();
    out.resize(
        start + items.len(),
        Reflections::NotVisible(NotVisibleReason::NoConvergence),
    );
    solve_into(s, items, options, &mut out[start..]);
}

/// `‖a − b‖ / ‖b‖` (Frobenius).
fn rel_diff(a: glam::DMat3, b: glam::DMat3) -> f64 {
    let norm = |m: glam::DMat3| m.to_cols_array().iter().map(|x| x * x).sum::<f64>().sqrt();
    norm(a - b) / norm(b)
}

#[test]
fn batched_derivatives_return_the_scalar_ones() {
    use catoptric::quadric::Mirror;
    let pose = glam::DAffine3::from_rotation_translation(
        glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7),
        DVec3::new(0.3, -0.2, 1.1),
    );
    let mut worst: f64 = 0.0;
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (m0, cfgs) = workload(case, face, 2000, 11);
            for m in [m0, Mirror { ..m0 }.with_pose(pose)] {
                // Items in the world frame of `m`: the workload's configurations carried by
                // its pose, each visible point with its reflection point.
                let w = m.world_from_mirror;
                let mut items = Vec::new();
                for c in &cfgs {
                    let Target::Point(p) = c.target else { continue };
                    let (eye, p) = (w.transform_point3(c.eye), w.transform_point3(p));
                    for r in m.reflections(eye, p, &Options::default()).points() {
                        items.push((eye, p, r.point));
                    }
                }
                assert!(items.len() > 500, "{}: {} items", case.name(), items.len());
                let mut batched = vec![None; items.len()];
                // An odd length: every lane position and a padded tail.
                let n = items.len() / 4 * 4 - 1;
                m.reflection_derivatives_into(&items[..n], &mut batched[..n]);
                for (k, (&(eye, p, r), b)) in items[..n].iter().zip(&batched).enumerate() {
                    let s = m.reflection_derivatives(eye, p, r);
                    let (Some(b), Some(s)) = (b, s) else {
                        assert_eq!(b.is_some(), s.is_some(), "{} item {k}", case.name());
                        continue;
                    };
                    for (x, y) in [
                        (b.d_point, s.d_point),
                        (b.d_eye, s.d_eye),
                        (b.d_mirror, s.d_mirror),
                    ] {
                        worst = worst.max(rel_diff(x, y));
                        assert!(
                            rel_diff(x, y) <= 1e-10,
                            "{} {} item {k}: {x:?} vs {y:?}",
                            case.name(),
                            face_name(face)
                        );
                    }
                }
            }
        }
    }
    println!("batched against scalar derivatives: worst relative difference {worst:e}");
}

#[test]
fn a_batched_answer_does_not_depend_on_its_neighbours() {
    // The same targets solved in order in blocks of 64 and in reverse in blocks of 37: the same
    // answers, bit for bit, on every mirror kind and face (what lets `catoptric project` and
    // Python's `reflect`, which may cut their batches differently, agree exactly); and with an
    // eye per target, each answer that of its target solved alone.
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (m, cfgs) = workload(case, face, 1500, 3);
            let eye = cfgs[0].eye;
            let targets: Vec<Target> = cfgs.iter().map(|c| c.target).collect();
            let none = Reflections::NotVisible(NotVisibleReason::NoConvergence);
            for options in [
                Options::default(),
                Options::new(Solver::Fast, Precision::F32),
            ] {
                let mut forward = vec![none.clone(); targets.len()];
                m.reflections_into(eye, &targets, &options, &mut forward);
                let reversed: Vec<Target> = targets.iter().rev().copied().collect();
                let mut backward = vec![none.clone(); targets.len()];
                for (t, o) in reversed.chunks(37).zip(backward.chunks_mut(37)) {
                    m.reflections_into(eye, t, &options, o);
                }
                backward.reverse();
                // An eye per target (the workload's own): each answer that of the target
                // solved alone from its eye.
                let eyes: Vec<DVec3> = cfgs.iter().map(|c| c.eye).collect();
                let mut each = vec![none.clone(); targets.len()];
                m.reflections_each_into(&eyes, &targets, &options, &mut each);
                for k in 0..targets.len() {
                    let what = format!("{} {} target {k}", case.name(), face_name(face));
                    assert_eq!(forward[k], backward[k], "{what}");
                    let mut alone = [none.clone()];
                    m.reflections_into(eyes[k], &targets[k..=k], &options, &mut alone);
                    assert_eq!(each[k], alone[0], "{what}, an eye per target");
                }
            }
        }
    }
}
