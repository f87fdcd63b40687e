//! Criterion benches of the solvers on the same seeded workloads as `catoptric bench solvers`
//! (single thread; throughput in points): one configuration at a time, and the fast path through
//! the batched API (`reflect::batch`).

use catoptric::bench::{workload, MirrorCase};
use catoptric::reflect::batch::solve_into;
use catoptric::reflect::{solve, NotVisibleReason, Options, Precision, Reflections, Solver};
use catoptric::Face;
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn solvers(c: &mut Criterion) {
    let n = 2000;
    for (case, face) in [
        (MirrorCase::Sphere, Face::Positive),
        (MirrorCase::ProlateEllipsoid, Face::Positive),
        (MirrorCase::ProlateEllipsoid, Face::Negative),
    ] {
        let (mirror, configs) = workload(case, face, n, 2026);
        let surface = mirror.surface::<f64>();
        let mut group = c.benchmark_group(format!(
            "{}-{}",
            case.name(),
            catoptric::bench::face_name(face)
        ));
        group.throughput(Throughput::Elements(n as u64));
        group.sample_size(10);
        for solver in [
            Solver::Fast,
            Solver::QuadricIntersection,
            Solver::Polynomial,
        ] {
            for precision in [Precision::F64, Precision::F32] {
                group.bench_function(BenchmarkId::new(solver.name(), precision.name()), |b| {
                    b.iter(|| {
                        for cfg in &configs {
                            black_box(solve(
                                &surface,
                                cfg.eye,
                                cfg.target,
                                &Options::new(solver, precision),
                            ));
                        }
                    })
                });
            }
        }
        let items: Vec<_> = configs.iter().map(|c| (c.eye, c.target)).collect();
        let mut answers = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); n];
        group.bench_function(BenchmarkId::new("fast-batched", "f64"), |b| {
            b.iter(|| {
                solve_into(
                    &surface,
                    &items,
                    &Options::new(Solver::Fast, Precision::F64),
                    &mut answers,
                );
                black_box(&answers);
            })
        });
        group.finish();
    }
}

criterion_group!(benches, solvers);
criterion_main!(benches);
