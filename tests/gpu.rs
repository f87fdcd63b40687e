//! The GPU path against the CPU (lavapipe in CI): the kernel's reflection points against the f64
//! solver, GPU frames against CPU frames, and the errors without an adapter.
//!
//! Without an adapter the GPU tests say so and pass, unless `CATOPTRIC_REQUIRE_GPU=1` (CI sets
//! it: there they must run); each skipped test says SKIPPED on the test command's output.
#![cfg(feature = "gpu")]

mod common;

use catoptric::bench::MirrorCase;
use catoptric::compare::{displacement_px, Stats};
use catoptric::forward::{ForwardParams, ForwardRenderer};
use catoptric::frame::Frame;
use catoptric::gpu::{self, Device, GpuPrecision, GpuStatus, ReflectionKernel};
use catoptric::reflect::Options;
use catoptric::scene::Scene;
use catoptric::{Precision, Reflections, Solver, Target};
use std::path::Path;
use std::process::Command;

/// The GPU context, or `None` (the calling test said SKIPPED on the test command's output) when
/// there is none and `CATOPTRIC_REQUIRE_GPU=1` is not set.
fn context() -> Option<&'static gpu::Context> {
    match gpu::context() {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("CATOPTRIC_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("CATOPTRIC_REQUIRE_GPU=1 but {e}");
            }
            let test = std::thread::current()
                .name()
                .unwrap_or("a GPU test")
                .to_string();
            common::skipped(&test, &e.to_string());
            None
        }
    }
}

/// How one kernel run compares with the f64 solver on the extended sheet.
#[derive(Debug, Default)]
struct Agreement {
    points: usize,
    /// Both find a point (on the mirror or past its rim).
    both: usize,
    /// The kernel handed it back, where the CPU finds a point.
    unsettled_visible: usize,
    /// One finds a point, the other says there is none.
    disagree: usize,
    /// |R_gpu − R_cpu| above the f32 error the condition estimate predicts.
    outside_prediction: usize,
    /// max |R_gpu − R_cpu| / mirror size.
    worst_relative: f64,
}

fn agreement(case: MirrorCase, precision: GpuPrecision, proj: &ReflectionKernel) -> Agreement {
    let ctx = gpu::context().unwrap();
    let (mirror, eye, pts) = catoptric::bench::point_workload(case, 4000, 7);
    let scale = mirror.surface::<f64>().scale;
    let out = proj.project(ctx, &mirror, eye, &pts, precision).unwrap();
    let extended = mirror.extended();
    let mut a = Agreement {
        points: pts.len(),
        ..Default::default()
    };
    for (p, g) in pts.iter().zip(&out.points) {
        let cpu = extended.reflections(
            eye,
            Target::Point(*p),
            &Options::new(Solver::Fast, Precision::F64),
        );
        match (&cpu, g.status) {
            (Reflections::Visible(_), GpuStatus::Unsettled(_)) => a.unsettled_visible += 1,
            (_, GpuStatus::Unsettled(_)) => {}
            (Reflections::Visible(v), GpuStatus::Visible | GpuStatus::Beyond) => {
                a.both += 1;
                let rp = &v[0];
                let d = (rp.point - g.point).length();
                a.worst_relative = a.worst_relative.max(d / scale);
                // The estimate is for f64's unit roundoff 2⁻⁵³; first order in it: × 2²⁹ for f32.
                if d > rp.sensitivity.error * 2f64.powi(29) {
                    a.outside_prediction += 1;
                }
            }
            (Reflections::NotVisible(_), GpuStatus::Behind | GpuStatus::Outside) => {}
            _ => a.disagree += 1,
        }
    }
    a
}

/// Every convex mirror kind seen from outside (4 000 seeded configurations each, one camera):
/// the kernel finds the f64 solver's point or its absence everywhere it settles; it hands back at
/// most 0.5 % of the visible points; f32 errs within the condition estimate's prediction on at
/// least 99 % of them, and refined mode within 1e-9 of the mirror's size on all.
#[test]
fn gpu_points_match_the_f64_solver() {
    let Some(ctx) = context() else { return };
    let proj = ReflectionKernel::new(ctx).unwrap();
    eprintln!("adapter: {}", ctx.adapter_name());
    for case in MirrorCase::ALL {
        for precision in [GpuPrecision::F32, GpuPrecision::Refined] {
            let a = agreement(case, precision, &proj);
            eprintln!("{} {precision:?}: {a:?}", case.name());
            assert_eq!(a.disagree, 0, "{} {precision:?}: {a:?}", case.name());
            assert!(
                a.both > a.points / 2,
                "{} {precision:?}: {a:?}",
                case.name()
            );
            assert!(
                a.unsettled_visible * 200 <= a.points,
                "{} {precision:?}: {a:?}",
                case.name()
            );
            match precision {
                GpuPrecision::F32 => assert!(
                    a.outside_prediction * 100 <= a.both && a.worst_relative < 1e-5,
                    "{} f32: {a:?}",
                    case.name()
                ),
                GpuPrecision::Refined => {
                    assert!(a.worst_relative <= 1e-9, "{} refined: {a:?}", case.name())
                }
            }
        }
    }
}

fn shipped(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn render(s: &Scene, device: Device, precision: Precision) -> Frame {
    let params = ForwardParams {
        device,
        precision,
        ..Default::default()
    };
    ForwardRenderer::new(s, params).unwrap().render(0)
}

/// The forward renderer with its projection on the GPU against the same renderer on the CPU, same
/// scene and tessellation: the object id agrees on ≥ 99.5 % of the mirror pixels and the
/// displacement-error p95 within 0.05 px, f32 and refined, on a sphere, an ellipsoid near
/// grazing, a hyperboloid catadioptric camera and a telephoto view. A concave mirror (several
/// images) is handed to the CPU whole, and counted.
#[test]
fn gpu_frames_match_cpu_frames() {
    let Some(_) = context() else { return };
    for name in [
        "toy_room.toml",
        "hard/ellipsoid_grazing.toml",
        "hard/hyperbolic_catadioptric.toml",
        "hard/telephoto_sphere.toml",
        "hard/concave_multi.toml",
    ] {
        let s = shipped(name);
        let cam = s.camera_at(0);
        let p95 = |f: &Frame| Stats::of(&displacement_px(&s.mirror, &cam, f)).p95;
        let cpu = render(&s, Device::Cpu, Precision::F64);
        let cpu_p95 = p95(&cpu);
        let mirror: Vec<usize> = (0..cpu.len()).filter(|&k| cpu.mirror[k]).collect();
        for precision in [Precision::F64, Precision::F32] {
            let gpu = render(&s, Device::Gpu, precision);
            let same = mirror
                .iter()
                .filter(|&&k| cpu.object[k] == gpu.object[k])
                .count();
            let share = same as f64 / mirror.len() as f64;
            let all_same = (0..cpu.len())
                .filter(|&k| cpu.object[k] == gpu.object[k])
                .count();
            let rgb_max = cpu
                .rgb
                .iter()
                .zip(&gpu.rgb)
                .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0f32, f32::max))
                .fold(0.0f32, f32::max);
            eprintln!(
                "{name} {precision:?}: object id equal on {} of {} pixels; largest colour difference {rgb_max:.2e}",
                all_same,
                cpu.len()
            );
            let gpu_p95 = p95(&gpu);
            let fallback = gpu
                .stats
                .forward()
                .counters
                .gpu
                .map_or(0, |g| g.vertices_cpu_fallback());
            eprintln!(
                "{name} {precision:?}: object id equal on {:.3} % of {} mirror px; p95 cpu {cpu_p95:.4} gpu {gpu_p95:.4} px; {fallback} of {} vertices on the CPU",
                100.0 * share,
                mirror.len(),
                gpu.stats.forward().counters.vertices_projected,
            );
            assert!(share >= 0.995, "{name} {precision:?}: {share}");
            assert!((gpu_p95 - cpu_p95).abs() <= 0.05, "{name} {precision:?}");
            if name.contains("concave") {
                assert_eq!(fallback, gpu.stats.forward().counters.vertices_projected);
                assert!(gpu.stats.forward().timings.project_gpu.is_none());
            } else {
                // Near grazing the root the kernel converges to can lie past the horizon
                // (`gpu_unsettled_wrong_face`): the CPU's general rules decide there.
                let most = if name.contains("grazing") { 10 } else { 50 };
                assert!(
                    fallback * most <= gpu.stats.forward().counters.vertices_projected,
                    "{name}: {fallback} on the CPU"
                );
            }
        }
    }
}

fn catoptric_without_vulkan(args: &[&str], out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_catoptric"))
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        // The Vulkan loader finds no driver: no adapter, as on a machine without one.
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap()
}

/// No adapter: `--device gpu` is a clear error (exit 1, nothing written), `auto` renders on the
/// CPU and says so in one line.
#[test]
fn without_an_adapter_gpu_is_an_error_and_auto_falls_back() {
    let dir = tempfile::tempdir().unwrap();
    let gpu_out = dir.path().join("gpu");
    let o = catoptric_without_vulkan(
        &[
            "render",
            "scenes/toy_room.toml",
            "--frames",
            "1",
            "--device",
            "gpu",
        ],
        &gpu_out,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("error: no GPU adapter found"), "{err}");
    assert!(!gpu_out.exists());
    let auto_out = dir.path().join("auto");
    let o = catoptric_without_vulkan(
        &[
            "render",
            "scenes/toy_room.toml",
            "--frames",
            "1",
            "--outputs",
            "rgb",
        ],
        &auto_out,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("render: running on the CPU: no GPU adapter found"),
        "{err}"
    );
    assert!(auto_out.join("forward/frame_0001/rgb.png").exists());
}

/// `auto` takes a hardware adapter only: with a software one (lavapipe) it renders on the CPU and
/// says why; `--device gpu` takes the software adapter.
#[test]
fn auto_leaves_a_software_adapter_to_device_gpu() {
    let Some(ctx) = context() else { return };
    if ctx.adapter.device_type != catoptric::gpu::AdapterType::Cpu {
        let why = format!("{} is a hardware adapter", ctx.adapter_name());
        common::skipped("auto_leaves_a_software_adapter_to_device_gpu", &why);
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_catoptric"))
            .args([
                "render",
                "scenes/toy_room.toml",
                "--frames",
                "0",
                "--outputs",
                "rgb",
                "--out",
            ])
            .arg(dir.path())
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("a software rasteriser (--device gpu uses it)"),
        "{err}"
    );
    let json = std::fs::read_to_string(dir.path().join("forward/frame_0000/frame.json")).unwrap();
    assert!(!json.contains("gpu_vertices_cpu_fallback"));
    let o = run(&["--device", "gpu"]);
    assert_eq!(o.status.code(), Some(0));
    let json = std::fs::read_to_string(dir.path().join("forward/frame_0000/frame.json")).unwrap();
    assert!(json.contains("\"gpu_vertices_cpu_fallback\": 1,"), "{json}");
}

/// frame.json's GPU traffic: a frame of the GPU path counts its queue submissions (the
/// projection's dispatch and the two visibility passes: 3, until the frame is one submission)
/// and what crossed the bus; the projection's buffers are kept, so a frame whose vertices did
/// not move (frame 0 again, CPVV off: only the camera matters) uploads the points no more —
/// exactly the kernel's point buffer (32 bytes a vertex) less than the first frame — while the
/// read-back stays (the CPU assembles the reflected triangles).
#[test]
fn the_gpu_path_counts_its_traffic_and_keeps_still_vertices_on_the_gpu() {
    let Some(_) = context() else { return };
    let s = shipped("toy_room.toml");
    let params = ForwardParams {
        device: Device::Gpu,
        cpvv: Some(false),
        ..Default::default()
    };
    let mut r = ForwardRenderer::new(&s, params).unwrap();
    let traffic = |r: &mut ForwardRenderer| {
        let f = r.render(0);
        let c = &f.stats.forward().counters;
        (c.gpu.expect("the GPU path").traffic, c.vertices_projected)
    };
    let (first, n) = traffic(&mut r);
    let (second, n2) = traffic(&mut r);
    eprintln!("first frame {first:?}, second {second:?}, {n} vertices projected");
    assert_eq!(n, n2);
    assert_eq!(first.submissions, 3);
    assert_eq!(second.submissions, 3);
    assert_eq!(first.upload_bytes - second.upload_bytes, 32 * n);
    assert_eq!(first.readback_bytes, second.readback_bytes);
    assert!(second.readback_bytes >= 32 * n, "the points are read back");
}
