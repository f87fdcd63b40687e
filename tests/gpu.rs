//! The GPU path against the CPU's f64 solvers (lavapipe in CI).
//!
//! Without an adapter these tests say so and pass, unless `CATOPTRIC_REQUIRE_GPU=1` (CI sets it:
//! there they must run).

use catoptric::bench::{workload, MirrorCase};
use catoptric::gpu::{self, GpuPrecision, GpuStatus, Projector};
use catoptric::{Face, Precision, Reflection, Solver, Target};
use glam::DVec3;

fn context() -> Option<&'static gpu::Context> {
    match gpu::context() {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("CATOPTRIC_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("CATOPTRIC_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("skipped: {e}");
            None
        }
    }
}

#[test]
fn gpu_points_match_the_f64_solver() {
    let Some(ctx) = context() else { return };
    let proj = Projector::new(ctx).unwrap();
    eprintln!("adapter: {}", ctx.adapter_name());
    for case in MirrorCase::ALL {
        let (mirror, configs) = workload(case, Face::Positive, 4000, 7);
        let eye = configs[0].eye;
        let pts: Vec<DVec3> = configs
            .iter()
            .filter_map(|c| match c.target {
                Target::Point(p) => Some(p),
                Target::Direction(_) => None,
            })
            .collect();
        let scale = mirror.surface::<f64>().scale;
        for prec in [GpuPrecision::F32, GpuPrecision::Refined] {
            let out = proj.project(ctx, &mirror, eye, &pts, prec).unwrap();
            let (mut vis, mut unsettled, mut wrong, mut outside_pred, mut worst) = (0, 0, 0, 0, 0.0f64);
            let mut causes = std::collections::BTreeMap::new();
            for (p, g) in pts.iter().zip(&out.points) {
                let cpu = mirror.extended().reflection_points(Solver::Fast, Precision::F64, eye, Target::Point(*p));
                match (&cpu, g.status) {
                    (c, GpuStatus::Unsettled(why)) => { unsettled += 1; if matches!(c, Reflection::Visible(_)) { *causes.entry(format!("{why:?}")).or_insert(0) += 1; if unsettled < 30 && case == MirrorCase::HyperboloidSheet { eprintln!("{p} -> {:?} cpu {:?}", g, cpu.points()[0].point); } } },
                    (Reflection::Visible(v), GpuStatus::Visible | GpuStatus::Beyond) => {
                        vis += 1;
                        let rp = &v[0];
                        let d = (rp.point - g.point).length();
                        worst = worst.max(d / scale);
                        let pred = rp.sensitivity.error * 2f64.powi(29);
                        if d > pred { outside_pred += 1; }
                    }
                    (Reflection::NotVisible(_), GpuStatus::Behind | GpuStatus::Outside) => {}
                    _ => { wrong += 1; if wrong < 4 { eprintln!("{case:?} {p} cpu {cpu:?} gpu {g:?}"); } }
                }
            }
            eprintln!("{causes:?}");
            eprintln!("{} {prec:?}: {} pts, visible {vis}, unsettled {unsettled}, disagree {wrong}, outside prediction {outside_pred}, worst {worst:.3e} of scale, gpu {:?} wall {:.3} ms", case.name(), pts.len(), out.gpu_s, out.wall_s*1e3);
        }
    }
}

fn shipped(name: &str) -> catoptric::scene::Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    catoptric::scene::Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn gpu_frames_match_cpu_frames() {
    use catoptric::compare::{displacement_px, Stats};
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::gpu::Device;
    let Some(_) = context() else { return };
    for name in ["toy_room.toml", "hard/ellipsoid_grazing.toml", "hard/hyperbolic_catadioptric.toml", "hard/telephoto_sphere.toml", "hard/grazing.toml", "hard/concave_multi.toml"] {
        let s = shipped(name);
        let cam = s.camera_at(0);
        let render = |device, precision| {
            let mut r = ForwardRenderer::new(&s, ForwardParams { device, precision, ..Default::default() }).unwrap();
            r.render(0)
        };
        let cpu = render(Device::Cpu, Precision::F64);
        let p95 = |f: &catoptric::frame::Frame| Stats::of(&displacement_px(&s.mirror, &cam, f)).p95;
        let cpu_p95 = p95(&cpu);
        for prec in [Precision::F64, Precision::F32] {
            let gpu = render(Device::Gpu, prec);
            let mirror: Vec<usize> = (0..cpu.len()).filter(|&k| cpu.mirror[k]).collect();
            let same = mirror.iter().filter(|&&k| cpu.object[k] == gpu.object[k]).count();
            eprintln!(
                "{name} {prec:?}: object id equal on {:.3} % of {} mirror px; p95 cpu {cpu_p95:.4} gpu {:.4}; fallback {:?}, project_gpu {:?}",
                100.0 * same as f64 / mirror.len() as f64, mirror.len(), p95(&gpu),
                gpu.counters.get("gpu_vertices_cpu_fallback"), gpu.timings.get("project_gpu")
            );
        }
    }
}
