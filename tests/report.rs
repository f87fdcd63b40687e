//! The report and the sweep: deterministic metrics, complete HTML, resumable and shardable sweeps.

use catoptric::report::sweep::{read_rows, without_timings};
use catoptric::report::{analyze, ReportOptions};
use catoptric::scene::Scene;
use std::path::Path;
use std::process::Command;

fn toy_room() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/toy_room.toml")).unwrap()
}

fn small_options(dir: &Path) -> ReportOptions {
    let mut o = ReportOptions::new(dir.to_path_buf());
    o.repeats = 1;
    o.levels = vec![2, 4];
    o.spp = 1;
    o.cpvv_frames = Some(3);
    o
}

#[test]
fn metrics_are_identical_for_one_and_two_threads_and_between_runs() {
    let scene = toy_room();
    let dir = tempfile::tempdir().unwrap();
    let opts = small_options(dir.path());
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = analyze(&scene, &opts, &|_| {}).unwrap();
            let (fwd, reference, _, _) = r.frames.as_ref().unwrap();
            (
                serde_json::to_string(&r.metrics).unwrap(),
                fwd.rgb.clone(),
                reference.rgb.clone(),
            )
        })
    };
    let one = run(1);
    let two = run(2);
    let again = run(2);
    assert!(one.0 == two.0, "metrics differ between 1 and 2 threads");
    assert!(two.0 == again.0, "metrics differ between runs");
    assert!(
        one.1 == two.1 && one.2 == two.2,
        "images differ between 1 and 2 threads"
    );
}

#[test]
fn the_report_writes_every_file_its_html_names() {
    let scene = toy_room();
    let dir = tempfile::tempdir().unwrap();
    // A Mitsuba check's output (as scripts/mitsuba_check.py writes it) to include.
    let check = tempfile::tempdir().unwrap();
    std::fs::write(
        check.path().join("summary.json"),
        r#"{"variant": "scalar_rgb", "resolution": [320, 240], "mirror": "analytic sphere",
            "mirror_pixels": 7788, "same_object_fraction": 1.0, "point_tolerance": 0.0001,
            "same_object_and_point_fraction": 1.0, "colour_reference_failing_tests": 0,
            "colour_forward_failing_tests": 748, "geometry_pass": true, "colour_pass": true,
            "pass": true, "mitsuba_s_per_spp": 0.041, "catoptric_wall_s_per_spp": 0.012}"#,
    )
    .unwrap();
    image::RgbImage::new(4, 3)
        .save(check.path().join("mitsuba.png"))
        .unwrap();
    let mut opts = small_options(dir.path());
    opts.mitsuba = Some(check.path().to_path_buf());
    let (report, index) = catoptric::report::run(&scene, &opts, &|_| {}).unwrap();
    let html = std::fs::read_to_string(&index).unwrap();
    let mut images = 0;
    for part in html.split("src=\"").skip(1) {
        let src = &part[..part.find('"').unwrap()];
        assert!(
            dir.path().join(src).is_file(),
            "index.html names {src}, which is missing"
        );
        images += 1;
    }
    assert!(images >= 10, "{images}");
    // Links (the stability suite written beside the report) resolve too.
    let mut links = 0;
    for part in html.split("href=\"").skip(1) {
        let href = &part[..part.find('"').unwrap()];
        assert!(
            dir.path().join(href).is_file(),
            "index.html links {href}, which is missing"
        );
        links += 1;
    }
    assert!(
        html.contains("href=\"stability/stability.html\""),
        "no link to the stability page"
    );
    assert!(links >= 1);
    // Condition estimates per vertex: tiny in f64, f32-sized with the f32 strategy, which keeps
    // its points within their prediction.
    let v = &report.metrics.vertices;
    assert!(
        v.predicted_error_px.max > 0.0 && v.predicted_error_px.max < 1e-9,
        "{v:?}"
    );
    assert_eq!(v.unreliable, 0);
    let v32 = &report.metrics.vertices_f32;
    assert!(v32.predicted_error_px.median > 1e-8, "{v32:?}");
    assert!(v32.within_prediction >= 0.95, "{v32:?}");
    assert!(v32.error_px.max < 0.025, "{v32:?}");
    for f in [
        "metrics.json",
        "report.md",
        "headline.csv",
        "tessellation.csv",
        "cpvv.csv",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["metrics"]["scene"], "toy_room");
    assert!(
        json["metrics"]["effects_simulated"]
            .as_array()
            .unwrap()
            .len()
            >= 3
    );
    assert_eq!(report.metrics.verdicts.len(), 2);
    // The coarser level has the larger error.
    let l = &report.levels;
    assert!(l[0].displacement_px.mean > l[1].displacement_px.mean);
    // The error rule at each target from the scene's base level and from the sweep's coarsest,
    // each within its bound, each a row of the report's table.
    let rows: Vec<(u32, f64)> = report
        .error_rule
        .iter()
        .map(|l| (l.base_level, l.target_px.unwrap()))
        .collect();
    assert_eq!(
        rows,
        [(8, 0.5), (8, 0.25), (8, 0.1), (2, 0.5), (2, 0.25), (2, 0.1)]
    );
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    for l in &report.error_rule {
        let t = l.target_px.unwrap();
        assert!(l.displacement_px.p95 <= 2.0 * t, "{l:?}");
        assert!(md.contains(&format!("| {} | {t} | {} |", l.base_level, l.vertices)));
    }
    // The reference's own displacement is rounding only.
    assert!(report.metrics.reference_self_displacement_px.max < 1e-6);
}

fn sweep(dir: &Path, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_catoptric"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "sweep",
            "scenes/toy_room.toml",
            "--tessellation",
            "2,3,4",
            "--occlusion",
            "exact,painter",
            "--repeats",
            "1",
            "--out",
        ])
        .arg(dir)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn an_interrupted_sweep_resumes_to_exactly_the_uninterrupted_rows() {
    let full = tempfile::tempdir().unwrap();
    assert!(sweep(full.path(), &[]).wait().unwrap().success());
    let expected: Vec<_> = read_rows(&full.path().join("sweep.csv"))
        .unwrap()
        .iter()
        .map(without_timings)
        .collect();
    assert_eq!(expected.len(), 6);

    let cut = tempfile::tempdir().unwrap();
    let csv = cut.path().join("sweep.csv");
    let mut child = sweep(cut.path(), &[]);
    // Kill it once at least one row (and not all) is on disk.
    let start = std::time::Instant::now();
    loop {
        let n = read_rows(&csv).map(|r| r.len()).unwrap_or(0);
        if n >= 1 || start.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = read_rows(&csv).unwrap();
    assert!(!partial.is_empty(), "no row written before the kill");
    // Whatever is on disk is whole rows (atomic writes).
    for r in &partial {
        assert!(expected.contains(&without_timings(r)));
    }
    assert!(sweep(cut.path(), &["--resume"]).wait().unwrap().success());
    let resumed: Vec<_> = read_rows(&csv)
        .unwrap()
        .iter()
        .map(without_timings)
        .collect();
    assert_eq!(resumed, expected);

    // Two shards merged give the same rows.
    let sharded = tempfile::tempdir().unwrap();
    assert!(sweep(sharded.path(), &["--shard", "0/2"])
        .wait()
        .unwrap()
        .success());
    assert!(sweep(sharded.path(), &["--shard", "1/2"])
        .wait()
        .unwrap()
        .success());
    let status = Command::new(env!("CARGO_BIN_EXE_catoptric"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["sweep", "scenes/toy_room.toml", "--merge", "--out"])
        .arg(sharded.path())
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let merged: Vec<_> = read_rows(&sharded.path().join("sweep.csv"))
        .unwrap()
        .iter()
        .map(without_timings)
        .collect();
    assert_eq!(merged, expected);
}

/// The sweep leaves out the levels the scene could not be tessellated or held at, and says so:
/// the torus mesh (4 096 triangles, error rule from base 1) at the default levels keeps those
/// whose mesh fits the vertex cap and the memory budget, each of them within both, and drops
/// the rest (level 64 is 8 million vertices); the toy room keeps all but level 64.
#[test]
fn the_sweep_leaves_out_levels_over_the_vertex_cap_or_the_budget() {
    use catoptric::report::fitting_levels;
    let torus = Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/torus_over_paraboloid.toml"),
    )
    .unwrap();
    let opts = ReportOptions::new("unused".into());
    let (kept, left_out) = fitting_levels(&torus, &opts);
    assert!(left_out.contains(&64), "{left_out:?}");
    assert!(kept.levels.len() >= 2, "{:?}", kept.levels);
    let mut all = [kept.levels.clone(), left_out.clone()].concat();
    all.sort_unstable();
    assert_eq!(all, opts.levels);
    for &l in &kept.levels {
        let s = torus.with_base_level(l);
        assert!(catoptric::tessellate::vertex_estimate(&s) <= s.tessellation.vertex_cap);
    }
    // What is kept passes the report's own memory check.
    catoptric::report::footprint(&torus, &opts)
        .check("the torus report")
        .unwrap();
    // The toy room's level 64 (529 179 vertices, 1 041 418 triangles) would hold more than the
    // default budget if every triangle were drawn directly and in the mirror.
    let (kept, left_out) = fitting_levels(&toy_room(), &opts);
    assert_eq!(left_out, [64]);
    assert_eq!(kept.levels, [2, 4, 8, 16, 32]);
}
