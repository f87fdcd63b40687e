//! The interactive viewer: a scripted session's last image against `catoptric render` of the same
//! camera and settings, its error overlay against the report's, and the viewer going on while
//! the overlay computes.
//!
//! The windowed run needs a display: under `xvfb-run` (CI installs Debian's xvfb and sets
//! `CATOPTRIC_REQUIRE_XVFB=1`, so there it must run) the session runs in a real window, else
//! headless (the same ticks, no window).

use catoptric::gpu::Device;
use catoptric::scene::{Camera, CameraPath, Scene};
use catoptric::viewer::{script, Input, Key, Viewer};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toy_room() -> Scene {
    Scene::load(&root().join("scenes/toy_room.toml")).unwrap()
}

/// Orbit, CPVV off, level up, the error overlay (waited for, then hidden), the heads-up line
/// hidden, F12.
const SESSION: &str = "\
0 drag 90 -25
1 key C
2 key +
3 key E
4 wait-overlay
5 key E
5 key H
5 key H
6 key F12
";

fn xvfb() -> bool {
    let found = Command::new("xvfb-run")
        .arg("--help")
        .output()
        .is_ok_and(|o| o.status.success() || !o.stdout.is_empty());
    if !found && std::env::var("CATOPTRIC_REQUIRE_XVFB").is_ok_and(|v| v == "1") {
        panic!("CATOPTRIC_REQUIRE_XVFB=1 but xvfb-run is not installed");
    }
    found
}

/// The share of pixels two RGB PNGs agree on exactly.
fn same_pixels(a: &Path, b: &Path) -> f64 {
    let (a, b) = (
        image::open(a).unwrap().to_rgb8(),
        image::open(b).unwrap().to_rgb8(),
    );
    assert_eq!(a.dimensions(), b.dimensions());
    let same = a.pixels().zip(b.pixels()).filter(|(p, q)| p == q).count();
    same as f64 / (a.width() * a.height()) as f64
}

/// The session in a window (under Xvfb) or headless: its last image equals `render
/// --camera-from` (the F12 frame's camera) with the same settings on ≥ 99.9 % of pixels, and
/// the overlay it showed has the report's p95 for that view.
#[test]
fn a_scripted_session_equals_render_of_its_view() {
    let dir = tempfile::tempdir().unwrap();
    let script_path = dir.path().join("session.txt");
    std::fs::write(&script_path, SESSION).unwrap();
    let shot = dir.path().join("shot.png");
    let exe = env!("CARGO_BIN_EXE_catoptric");
    let view_args = [
        "view",
        "scenes/toy_room.toml",
        "--script",
        script_path.to_str().unwrap(),
        "--exit-after",
        "8",
        "--screenshot",
        shot.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
        "--device",
        "cpu",
    ];
    let windowed = xvfb();
    let o = if windowed {
        Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1024x768x24", exe])
            .args(view_args)
            .current_dir(root())
            .output()
            .unwrap()
    } else {
        Command::new(exe)
            .args(view_args)
            .arg("--headless")
            .current_dir(root())
            .output()
            .unwrap()
    };
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    eprintln!(
        "{} run: {err}",
        if windowed {
            "windowed (Xvfb)"
        } else {
            "headless"
        }
    );
    let saved = dir.path().join("view/frame_0000/frame.json");
    assert!(saved.exists(), "{err}");
    let out = dir.path().join("render");
    let o = Command::new(exe)
        .args([
            "render",
            "scenes/toy_room.toml",
            "--frames",
            "0",
            "--outputs",
            "rgb",
        ])
        .args(["--cpvv", "off", "--base-level", "16", "--device", "cpu"])
        .arg("--camera-from")
        .arg(&saved)
        .arg("--out")
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let share = same_pixels(&shot, &out.join("forward/frame_0000/rgb.png"));
    eprintln!(
        "screenshot equals render on {:.4} % of pixels",
        100.0 * share
    );
    assert!(share >= 0.999, "{share}");
    // The session's overlay (printed to 4 decimals) is the report's for that view and level.
    let shown: f64 = err
        .lines()
        .find_map(|l| l.strip_prefix("view: overlay p95 "))
        .and_then(|r| r.split(' ').next()?.parse().ok())
        .expect("the overlay's p95 on stderr");
    let camera = Camera::from_frame_json(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    let want = report_p95(&toy_room(), (camera, 16), dir.path());
    eprintln!("session overlay p95 {shown} px, report {want} px");
    assert!((shown - want).abs() <= 5e-5, "{shown} vs {want}");
}

fn run(viewer: &mut Viewer, text: &str, ticks: u64) {
    let events = script::parse(text).unwrap();
    let mut pos = 0;
    for t in 0..ticks {
        let mut now = Vec::new();
        while pos < events.len() && events[pos].0 <= t {
            now.push(events[pos].1);
            pos += 1;
        }
        viewer.tick(&now);
    }
}

/// The report's displacement p95 for the viewer's view: `report::analyze` of the scene seen
/// from the viewer's camera, at the viewer's tessellation (CPVV off, as the report's main frame).
fn report_p95(scene: &Scene, (camera, level): (Camera, u32), dir: &Path) -> f64 {
    let mut s = scene.with_base_level(level);
    s.camera = camera;
    s.camera_path = CameraPath::Static;
    let mut opts = catoptric::report::ReportOptions::new(dir.join("report"));
    opts.repeats = 1;
    opts.levels = vec![2];
    opts.targets = vec![];
    opts.cpvv_frames = Some(1);
    opts.device = Device::Cpu;
    let report = catoptric::report::analyze(&s, &opts, &|_| {}).unwrap();
    report.metrics.main.displacement_px.p95
}

/// The overlay's p95 is the report's for that view, at the viewer's settings.
#[test]
fn the_overlay_p95_is_the_reports_for_the_view() {
    let scene = toy_room();
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::new(&scene, (320, 240), Device::Cpu, dir.path().into()).unwrap();
    run(
        &mut v,
        "0 drag -60 15\n1 key +\n2 key E\n3 wait-overlay\n",
        5,
    );
    let o = v.overlay.as_ref().expect("the overlay");
    assert!(v.overlay_fresh());
    let want = report_p95(&scene, (v.camera, v.settings.base_level), dir.path());
    eprintln!("overlay p95 {} px, report {} px", o.p95_px, want);
    assert_eq!(o.p95_px, want);
}

/// With CPVV on, an orbit leaves the interior vertices' reflection points of the old camera:
/// the overlay measures that drift; resting, CPVV refreshes them within `refresh_every`
/// viewer frames (it counts viewer frames, not the paused scene frame) and the overlay, asked
/// again, is the report's.
#[test]
fn the_overlay_shows_cpvv_drift_until_the_refresh() {
    let scene = toy_room();
    assert!(scene.cpvv.enabled && scene.cpvv.refresh_every > 2);
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::new(&scene, (320, 240), Device::Cpu, dir.path().into()).unwrap();
    v.tick(&[]);
    v.tick(&[Input::Orbit(40.0, 0.0)]);
    assert!(v.drifting);
    v.tick(&[Input::Key(Key::Overlay), Input::WaitOverlay]);
    let drift = v.overlay.as_ref().expect("the overlay").p95_px;
    assert!(v.overlay_fresh() && v.drifting);
    let mut rest = 0;
    while v.drifting && rest < 100 {
        v.tick(&[]);
        rest += 1;
    }
    assert!(!v.drifting, "CPVV did not refresh in {rest} frames at rest");
    assert!(rest <= scene.cpvv.refresh_every as usize, "{rest}");
    v.tick(&[Input::WaitOverlay]);
    assert!(v.overlay_fresh());
    let after = v.overlay.as_ref().unwrap().p95_px;
    let want = report_p95(&scene, (v.camera, v.settings.base_level), dir.path());
    eprintln!("CPVV drift p95 {drift} px; refreshed after {rest} frames at rest: {after} px (report {want} px)");
    assert!(drift > 2.0 * after, "{drift} vs {after}");
    assert_eq!(after, want);
}

/// While the overlay computes on its own thread, the viewer keeps rendering frames (and what it
/// renders is the live view: the forward frame of the current camera, not a stale one); an
/// overlay that arrives for a view since left is followed by one for the new view.
#[test]
fn the_viewer_renders_on_while_the_overlay_computes() {
    let scene = toy_room();
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::new(&scene, (320, 240), Device::Cpu, dir.path().into()).unwrap();
    // The job held until five frames have been rendered meanwhile (a viewer that waited for
    // it would render none of them until the hold ran out, 30 s).
    v.hold_overlays(true);
    v.tick(&[Input::Key(Key::Overlay)]);
    let first = v.image.clone();
    let started = std::time::Instant::now();
    let mut during = 0;
    for _ in 0..5 {
        v.tick(&[Input::Orbit(2.0, 0.0)]);
        during += v.stats.last().unwrap().overlay_pending as u32;
    }
    assert!(
        started.elapsed() < catoptric::viewer::OVERLAY_HOLD_MAX,
        "the frames waited for the overlay"
    );
    v.hold_overlays(false);
    let mut ticks = 0;
    // Orbit until the first overlay arrives.
    while v.overlay.is_none() && ticks < 10_000 {
        v.tick(&[Input::Orbit(2.0, 0.0)]);
        ticks += 1;
        during += v.stats.last().unwrap().overlay_pending as u32;
    }
    let [(idle_tick, idle_frame), (busy_tick, busy_frame)] = v.timing_summary();
    eprintln!(
        "{during} frames while the overlay computed; median frame {busy_frame:.2} ms during, {idle_frame:.2} ms otherwise (viewer frame {busy_tick:.2} / {idle_tick:.2} ms)"
    );
    assert!(during >= 5, "{during}");
    // Those frames followed the camera: the image moved.
    assert_ne!(first, v.image);
    // The overlay is of the view when it was asked for, not the current one: a new one is
    // asked for at once, and once the camera rests it catches up.
    assert!(v.overlay.is_some());
    assert!(!v.overlay_fresh());
    assert!(v.overlay_pending());
    let mut rest = 0;
    while !v.overlay_fresh() && rest < 10_000 {
        v.tick(&[]);
        rest += 1;
    }
    assert!(
        v.overlay_fresh(),
        "no overlay of the resting view after {rest} ticks"
    );
    assert!(!v.overlay_pending());
}

/// A level whose mesh the memory budget cannot hold is refused before it is built: the
/// previous level stays, and the heads-up line says why.
#[test]
fn a_level_over_the_memory_budget_is_refused_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::new(&toy_room(), (160, 120), Device::Cpu, dir.path().into()).unwrap();
    let mut levels = Vec::new();
    for _ in 0..10 {
        v.tick(&[Input::Key(Key::LevelUp)]);
        levels.push(v.settings.base_level);
    }
    eprintln!("levels {levels:?}; {:?}", v.message());
    let top = *levels.last().unwrap();
    assert!(top < catoptric::tessellate::MAX_LEVEL, "{levels:?}");
    assert_eq!(levels[levels.len() - 2], top, "{levels:?}");
    let m = v.message().expect("a message");
    assert!(m.contains("GiB"), "{m}");
}
