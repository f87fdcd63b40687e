//! Seeded random configurations around every mirror kind and face (near points, far points and
//! directions): every returned point obeys the law of reflection; the solvers return the same
//! set of points; nothing is ever NaN. `CATOPTRIC_AGREEMENT_N` sets the configurations per kind
//! and face for the fast solvers (default 10⁵); the reference solver, ≈ 25× slower, is compared
//! on the first tenth of them.

use catoptric::bench::{face_name, workload, MirrorCase};
use catoptric::reflect::{solve, Options, Precision, ReflectionPoint, Reflections, Solver, Target};
use catoptric::Face;
use rayon::prelude::*;

fn n_configs() -> usize {
    std::env::var("CATOPTRIC_AGREEMENT_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000)
}

fn same_set(a: &[ReflectionPoint], b: &[ReflectionPoint]) -> bool {
    a.len() == b.len()
        && a.iter().all(|p| {
            b.iter()
                .any(|q| (p.point - q.point).length() <= 1e-9 * (1.0 + q.point.length()))
        })
}

/// The geometric rounding floor of the law residual at R (math note §4.5).
fn residual_floor(eye: glam::DVec3, t: Target, r: glam::DVec3) -> f64 {
    let d = match t {
        Target::Point(p) => (p - r).length().min((eye - r).length()),
        Target::Direction(_) => (eye - r).length(),
    };
    1e-12f64.max(64.0 * f64::EPSILON * (eye.length() + r.length() + 2.0) / d)
}

#[test]
fn solvers_agree_on_random_configurations() {
    let n = n_configs();
    let mut report = Vec::new();
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (m, cfgs) = workload(case, face, n, 2026);
            let s = m.surface::<f64>();
            let solvers = [
                Solver::QuadricIntersection,
                Solver::Polynomial,
                Solver::Fast,
                Solver::Reference,
            ];
            // (disagreements with the polynomial solver per solver, points, bad residuals)
            let stats: Vec<(usize, [usize; 4], usize, usize)> = cfgs
                .par_iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut dis = [0usize; 4];
                    let mut bad = 0;
                    let poly = solve(
                        &s,
                        c.eye,
                        c.target,
                        &Options::new(Solver::Polynomial, Precision::F64),
                    );
                    for (k, &sv) in solvers.iter().enumerate() {
                        if sv == Solver::Reference && i >= n / 10 {
                            continue;
                        }
                        let r = if sv == Solver::Polynomial {
                            poly.clone()
                        } else {
                            solve(&s, c.eye, c.target, &Options::new(sv, Precision::F64))
                        };
                        for p in r.points() {
                            assert!(
                                p.point.is_finite() && p.residual_rad.is_finite(),
                                "{sv:?} {c:?}: {r:?}"
                            );
                            if p.residual_rad > residual_floor(c.eye, c.target, p.point) {
                                bad += 1;
                                eprintln!("residual {:e} {sv:?} {c:?}", p.residual_rad);
                            }
                        }
                        if let Reflections::Degenerate(d) = &r {
                            assert!(d.rings.iter().all(|g| g.radius.is_finite()));
                        }
                        if !same_set(r.points(), poly.points()) {
                            dis[k] += 1;
                        }
                    }
                    (1, dis, poly.points().len(), bad)
                })
                .collect();
            let total: usize = stats.iter().map(|s| s.0).sum();
            let mut dis = [0usize; 4];
            for s in &stats {
                for (d, x) in dis.iter_mut().zip(s.1) {
                    *d += x;
                }
            }
            let points: usize = stats.iter().map(|s| s.2).sum();
            let bad: usize = stats.iter().map(|s| s.3).sum();
            report.push(format!(
                "{:<18} {:<7} configs {total:>7} points {points:>7} | disagree with polynomial: QI {:.3}%, fast {:.3}%, reference {:.3}% (of {}) | residual > floor: {bad}",
                case.name(), face_name(face),
                100.0 * dis[0] as f64 / total as f64,
                100.0 * dis[2] as f64 / total as f64,
                100.0 * dis[3] as f64 / (n / 10) as f64, n / 10,
            ));
            assert_eq!(
                bad,
                0,
                "law residuals above the rounding floor: {}",
                report.last().unwrap()
            );
            // Convex faces: one solution at most, the solvers must agree everywhere but in the
            // band at the occluding contour (measured at 10⁵: ≤ 0.03 %). Concave faces: the
            // curve search (the paper's method, with its junction arcs sampled and its level
            // stretches subdivided) ≤ 0.012 %; the reference grid with its valley seeds ≤ 0.02 %
            // (close pairs near a pole).
            let (limit_conf, limit_ref) = match face {
                Face::Positive => (5e-4, 5e-4),
                Face::Negative => (1e-3, 2e-3),
            };
            assert!(
                dis[0] as f64 <= limit_conf * total as f64 + 1.0,
                "{}",
                report.last().unwrap()
            );
            // The fast path is exact on convex faces and the polynomial solver elsewhere.
            assert!(
                dis[2] as f64 <= 5e-4 * total as f64 + 1.0,
                "{}",
                report.last().unwrap()
            );
            assert!(
                dis[3] as f64 <= limit_ref * (n / 10) as f64 + 1.0,
                "{}",
                report.last().unwrap()
            );
        }
    }
    println!("{}", report.join("\n"));
}

#[test]
fn f32_error_against_f64_is_measured_and_bounded() {
    // Convex faces (one solution): relative error of the f32 reflection point against f64.
    let n = (n_configs() / 10).max(1000);
    let mut lines = Vec::new();
    for case in MirrorCase::ALL {
        let (m, cfgs) = workload(case, Face::Positive, n, 7);
        let s = m.surface::<f64>();
        for sv in [
            Solver::Fast,
            Solver::QuadricIntersection,
            Solver::Polynomial,
        ] {
            let mut errs: Vec<f64> = cfgs
                .par_iter()
                .filter_map(|c| {
                    let a = solve(&s, c.eye, c.target, &Options::new(sv, Precision::F64));
                    let b = solve(&s, c.eye, c.target, &Options::new(sv, Precision::F32));
                    match (a.points(), b.points()) {
                        ([p], [q]) => {
                            Some((p.point - q.point).length() / p.point.length().max(1.0))
                        }
                        _ => None,
                    }
                })
                .collect();
            errs.sort_by(f64::total_cmp);
            assert!(
                errs.len() > n / 4,
                "{sv:?} {}: too few common solutions",
                case.name()
            );
            let med = errs[errs.len() / 2];
            let max = *errs.last().unwrap();
            lines.push(format!(
                "{:<18} {:<21} f32 rel. error median {med:.2e} max {max:.2e} ({} points)",
                case.name(),
                sv.name(),
                errs.len()
            ));
            assert!(med < 1e-6, "{}", lines.last().unwrap());
            assert!(max < 1e-2, "{}", lines.last().unwrap());
        }
    }
    println!("{}", lines.join("\n"));
}

/// Found by the reference solver: a concave oblate ellipsoid, P 0.12 from the mirror, whose two
/// reflection points lie at almost the same height (5·10⁻⁵ apart) on the two branches of the
/// S-section. The polynomial solver picked the branch of each root by the smaller |E|, and the
/// branch near P (small P − R, so small E everywhere) won both: the point across the mirror was
/// lost. Judged scale-free (E over |u|² |a| |b|), every solver finds both.
#[test]
fn two_roots_at_one_height_on_different_branches_are_both_kept() {
    let (m, _) = workload(MirrorCase::ALL[2], Face::Negative, 1, 2026);
    let s = m.surface::<f64>();
    let eye = glam::DVec3::new(
        -0.09151259263314593,
        0.30375039124883907,
        0.06514478544780689,
    );
    let target = Target::Point(glam::DVec3::new(
        0.24073297246055914,
        -0.8447054140405266,
        -0.007791092115594367,
    ));
    let across = glam::DVec3::new(0.0022227630225729, 0.999560856243352, -0.0147745895933053);
    let near_p = glam::DVec3::new(0.2734628862794997, -0.9614317457830123, -0.0147228396404591);
    for solver in [
        Solver::Polynomial,
        Solver::Fast,
        Solver::QuadricIntersection,
        Solver::Reference,
    ] {
        let r = solve(&s, eye, target, &Options::new(solver, Precision::F64));
        let pts = r.points();
        assert_eq!(pts.len(), 2, "{solver:?}: {r:?}");
        for want in [across, near_p] {
            assert!(
                pts.iter().any(|p| (p.point - want).length() < 1e-12),
                "{solver:?} lacks {want:?}: {r:?}"
            );
        }
    }
}

/// f32 never claims a point that is not there: camera at one focus of a prolate ellipsoid and P
/// seeded near the other (the near-degenerate case that gave up to 8 f32 points where f64 has
/// 2), and a general A < 0 quadric. Every f32 point marked ok lies near an f64 point of the same
/// answer, and no f32 answer has more ok points than the f64 one. Fails without the f64
/// re-validation of f32 points (`reflect::vetted_f32`).
#[test]
fn f32_answers_claim_no_point_that_f64_does_not_find() {
    use catoptric::quadric::{Extent, Quadric, Surface};
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(2026);
    let focus = 3f64.sqrt();
    let cases = [
        // Prolate ellipsoid ρ² + z²/4 = 1 (foci ±√3), seen from inside at one focus.
        (
            (0.25, 0.0, 1.0),
            (-2.0, 2.0),
            Face::Negative,
            glam::DVec3::new(0.0, 0.0, -focus),
            glam::DVec3::new(0.0, 0.0, focus),
        ),
        // A general A < 0 quadric (one-sheet hyperboloid) seen from inside.
        (
            (-0.5, 0.2, 1.0),
            (-2.0, 2.0),
            Face::Negative,
            glam::DVec3::new(0.1, 0.0, -0.5),
            glam::DVec3::new(0.0, 0.2, 0.6),
        ),
    ];
    let mut checked = 0;
    for ((a, b, c), (z0, z1), face, eye, centre) in cases {
        let surface = Surface::<f64>::new(
            &Quadric::new(a, b, c),
            &Extent {
                z_min: z0,
                z_max: z1,
                aperture_radius: None,
            },
            face,
        );
        for _ in 0..300 {
            let r = 10f64.powf(rng.gen_range(-6.0..-1.0));
            let p = centre
                + glam::DVec3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ) * r;
            for solver in [
                Solver::Polynomial,
                Solver::Reference,
                Solver::QuadricIntersection,
            ] {
                let ok = |prec| match solve(
                    &surface,
                    eye,
                    Target::Point(p),
                    &Options::new(solver, prec),
                ) {
                    Reflections::Visible(v) => v.to_vec(),
                    _ => Vec::new(),
                };
                let (p64, p32) = (ok(Precision::F64), ok(Precision::F32));
                assert!(
                    p32.len() <= p64.len(),
                    "{solver:?} P {p}: f32 {} points, f64 {}",
                    p32.len(),
                    p64.len()
                );
                for q in &p32 {
                    let near = p64
                        .iter()
                        .map(|t| t.point.distance(q.point))
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        near <= (1e-4 * surface.scale).max(32.0 * q.sensitivity.error),
                        "{solver:?} P {p}: f32 point {} is {near} from every f64 point",
                        q.point
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 500, "{checked}");
}
