//! A seeded fuzzer over the inputs at their type limits — tessellation levels, vertex caps,
//! resolutions, frame ranges, sample and point counts, particle rates, image headers (PNG and
//! EXR sizes and formats), OBJ indices — each run through the `catoptric` binary under an
//! address-space limit (`ulimit -v`). Every run must end with exit code 0 or 2 — never a panic
//! (101), an abort (what a failed allocation does), a signal or a run past the time limit — and
//! stay under 1 GiB resident; an exit 2 prints one `error:` message and leaves no output behind. `CATOPTRIC_FUZZ_SECS` sets the time budget (default 10 s).

mod common;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The resident memory no run may exceed (KiB): 1 GiB.
const RESIDENT_KIB: u64 = 1 << 20;

/// The address-space limit every run gets (KiB): 1.5 GiB, the resident limit plus room for the
/// allocator's reserved but untouched mappings. A run that allocates past it aborts (and fails
/// the test) instead of filling the machine.
const ADDRESS_SPACE_KIB: u64 = 3 << 19;

/// Longer than any admitted input takes on the CI machine (the slowest, a render near the
/// memory budget, takes about 5 s).
const RUN_LIMIT: Duration = Duration::from_secs(120);

/// Integers at and around the limits of u32, i32, u64, i64, and of the project's own caps.
const INTEGERS: &[&str] = &[
    "0",
    "1",
    "2",
    "-1",
    "4095",
    "4096",
    "4097",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "16000000",
    "16000001",
    "9223372036854775807",
    "18446744073709551615",
    "18446744073709551616",
];

/// Reals at the limits of f64 and of the scene's ranges.
const REALS: &[&str] = &[
    "0.0", "1e-320", "1e-7", "1e-6", "1.0", "1e6", "1e7", "1e300", "-1.0", "nan", "inf", "-inf",
];

fn budget() -> Duration {
    common::fuzz_budget()
}

fn pick<'a>(rng: &mut ChaCha8Rng, v: &[&'a str]) -> &'a str {
    v[rng.gen_range(0..v.len())]
}

/// A count that sets how long a run takes (frames, repeats, samples): small, or a value the
/// binary must refuse (so that no admitted run takes long).
fn reps(rng: &mut ChaCha8Rng) -> String {
    if rng.gen_bool(0.9) {
        rng.gen_range(1..4).to_string()
    } else {
        pick(
            rng,
            &[
                "0",
                "-1",
                "1001",
                "100001",
                "4294967296",
                "18446744073709551616",
            ],
        )
        .to_string()
    }
}

/// A size (a level, a width, a count): small most of the time (so that admitted runs are
/// quick), sometimes in `near` (where the memory budget matters), otherwise a limit.
fn size(rng: &mut ChaCha8Rng, small: std::ops::Range<u64>, near: std::ops::Range<u64>) -> String {
    let x: f64 = rng.gen();
    if x < 0.7 {
        rng.gen_range(small).to_string()
    } else if x < 0.85 {
        rng.gen_range(near).to_string()
    } else {
        pick(rng, INTEGERS).to_string()
    }
}

/// A tessellation level: near the budget, a quad at 500–1300 is 0.25–1.7 M vertices.
fn level(rng: &mut ChaCha8Rng) -> String {
    size(rng, 1..6, 500..1300)
}

/// The knobs of a generated scene; each input pushes one or two of them to their limits and
/// leaves the rest valid, so that every limit is reached on otherwise admitted input.
#[derive(Clone, Copy, PartialEq)]
enum Knob {
    Resolution,
    Frames,
    BaseLevel,
    MaxLevel,
    VertexCap,
    ObjectLevel,
    Png,
    Obj,
    Exr,
    Particles,
}

/// The knobs to draw from: the sizes the memory budget weighs, more often.
const KNOBS: [Knob; 14] = [
    Knob::Resolution,
    Knob::Resolution,
    Knob::Resolution,
    Knob::Frames,
    Knob::BaseLevel,
    Knob::BaseLevel,
    Knob::ObjectLevel,
    Knob::MaxLevel,
    Knob::VertexCap,
    Knob::ObjectLevel,
    Knob::Png,
    Knob::Obj,
    Knob::Exr,
    Knob::Particles,
];

/// A scene with a sphere mirror, a quad, and optionally a texture, an OBJ, an environment map
/// and particles; and whether its resolution is the knob pushed.
fn scene(rng: &mut ChaCha8Rng, dir: &Path) -> (String, bool) {
    let hot: Vec<Knob> = (0..rng.gen_range(1..3))
        .map(|_| KNOBS[rng.gen_range(0..KNOBS.len())])
        .collect();
    let h = |k: Knob| hot.contains(&k);
    let res = if !h(Knob::Resolution) {
        "[32, 24]".to_string()
    } else if rng.gen_bool(0.4) {
        format!("[{}, {}]", pick(rng, INTEGERS), pick(rng, INTEGERS))
    } else {
        // Sizes about the memory budget, most of them above it (refused at once; admitted,
        // they would exceed 1 GiB).
        let w = rng.gen_range(2800..4500);
        format!("[{w}, {}]", rng.gen_range(2100..3000))
    };
    let frames = if h(Knob::Frames) {
        reps(rng)
    } else {
        "2".into()
    };
    let mut s = format!(
        "frames = {frames}\n[camera]\neye = [3.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = {res}\n\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n",
    );
    let lvl = |rng: &mut ChaCha8Rng, k: Knob, default: u32| {
        if h(k) {
            if rng.gen_bool(0.6) {
                rng.gen_range(500..1300).to_string()
            } else {
                pick(rng, INTEGERS).to_string()
            }
        } else {
            default.to_string()
        }
    };
    let base = lvl(rng, Knob::BaseLevel, 4);
    // The maximum level at least the base, unless it is the knob pushed.
    let max = match base.parse::<u64>() {
        Ok(b) if !h(Knob::MaxLevel) => (2 * b).max(16).to_string(),
        _ => lvl(rng, Knob::MaxLevel, 16),
    };
    s += &format!(
        "[tessellation]\nbase_level = {base}\nmax_level = {max}\nvertex_cap = {}\n\n",
        if h(Knob::VertexCap) {
            pick(rng, INTEGERS)
        } else {
            "4000000"
        }
    );
    s += "[[objects]]\nkind = \"quad\"\nsize = [2.0, 2.0]\nposition = [0.0, 0.0, -1.5]\n";
    if h(Knob::ObjectLevel) {
        s += &format!("tessellation = {}\n", lvl(rng, Knob::ObjectLevel, 4));
    }
    if h(Knob::Png) || rng.gen_bool(0.3) {
        std::fs::write(dir.join("t.png"), png(rng, h(Knob::Png))).unwrap();
        s += "texture = \"t.png\"\n";
    }
    if h(Knob::Obj) || rng.gen_bool(0.3) {
        std::fs::write(dir.join("m.obj"), obj(rng, h(Knob::Obj))).unwrap();
        s += "\n[[objects]]\nkind = \"mesh\"\npath = \"m.obj\"\nposition = [0.0, 1.5, 0.0]\n";
    }
    if h(Knob::Exr) || rng.gen_bool(0.3) {
        std::fs::write(dir.join("sky.exr"), exr(rng, h(Knob::Exr))).unwrap();
        s += "\n[environment]\nmap = \"sky.exr\"\n";
    }
    if h(Knob::Particles) || rng.gen_bool(0.2) {
        let (rate, life) = if h(Knob::Particles) {
            (pick(rng, REALS), pick(rng, REALS))
        } else {
            ("6.0", "24.0")
        };
        s += &format!(
            "\n[particles]\nposition = [0.0, 1.0, 0.0]\ndirection = [0.0, 0.0, 1.0]\nspread_deg = 20.0\nspeed = 0.1\nrate_per_frame = {rate}\nlifetime_frames = {life}\nsize = 0.05\ncolor = [1.0, 1.0, 1.0]\ngravity = [0.0, 0.0, 0.0]\nseed = 7\n",
        );
    }
    (s, h(Knob::Resolution))
}

/// A PNG: a small valid image, or (`hot`) a header with a size and format from the limits.
fn png(rng: &mut ChaCha8Rng, hot: bool) -> Vec<u8> {
    if !hot {
        let img = image::RgbImage::from_pixel(rng.gen_range(1..9), 3, image::Rgb([200, 90, 30]));
        let mut buf = std::io::Cursor::new(Vec::new());
        img.write_to(&mut buf, image::ImageFormat::Png).unwrap();
        return buf.into_inner();
    }
    let side = |rng: &mut ChaCha8Rng| {
        [0u32, 1, 2, 4096, 4097, 20_000, i32::MAX as u32, u32::MAX][rng.gen_range(0..8)]
    };
    let depth = [1u8, 2, 4, 8, 16, 0, 255][rng.gen_range(0..7)];
    let colour = [0u8, 2, 3, 4, 6, 7][rng.gen_range(0..6)];
    common::png_header_only(side(rng), side(rng), depth, colour)
}

/// A valid 2 × 2 EXR; `hot`, its data window rewritten with limit values or a byte changed.
fn exr(rng: &mut ChaCha8Rng, hot: bool) -> Vec<u8> {
    let f = tempfile::NamedTempFile::new().unwrap();
    exr::prelude::write_rgb_file(f.path(), 2, 2, |_, _| (0.5f32, 0.5f32, 0.5f32)).unwrap();
    let mut bytes = std::fs::read(f.path()).unwrap();
    let key = b"dataWindow\0box2i\0";
    if !hot {
    } else if rng.gen_bool(0.8) {
        if let Some(at) = bytes.windows(key.len()).position(|w| w == key) {
            let values = [0i32, 1, -1, 4095, 4096, 20_000, i32::MAX, i32::MIN];
            let start = at + key.len() + 4;
            for k in 0..4 {
                let v = values[rng.gen_range(0..values.len())];
                bytes[start + 4 * k..start + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
    } else {
        let k = rng.gen_range(0..bytes.len());
        bytes[k] = rng.gen();
    }
    bytes
}

/// An OBJ: a valid triangle, or (`hot`) one whose indices are drawn from the limits, or a
/// polygon of up to 100 000 corners.
fn obj(rng: &mut ChaCha8Rng, hot: bool) -> String {
    let mut s = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n");
    let index = |rng: &mut ChaCha8Rng| {
        [
            "1",
            "2",
            "3",
            "4",
            "0",
            "-1",
            "5",
            "4294967295",
            "4294967296",
            "-2147483648",
            "18446744073709551616",
        ][rng.gen_range(0..11)]
    };
    if !hot {
        s += "f 1 2 3\n";
    } else if rng.gen_bool(0.2) {
        s += "f";
        for k in 0..rng.gen_range(3..100_000) {
            s += [" 1", " 2", " 4", " 3"][k % 4];
        }
        s += "\n";
    } else {
        s += &format!("f {} {} {}\n", index(rng), index(rng), index(rng));
    }
    s
}

/// The arguments of one run: a command on the scene, or a flag at its limit.
/// With `render` most of the time when `frame_sized`: the scene's resolution is what it pushes.
fn arguments(rng: &mut ChaCha8Rng, scene: &str, out: &str, frame_sized: bool) -> Vec<String> {
    let n = |rng: &mut ChaCha8Rng| pick(rng, INTEGERS).to_string();
    let command = if frame_sized && rng.gen_bool(0.8) {
        1
    } else {
        rng.gen_range(0..10)
    };
    let v: Vec<String> = match command {
        0 => vec!["check".into(), scene.into()],
        1 | 2 => {
            let mut v = vec!["render".into(), scene.into(), "--out".into(), out.into()];
            if rng.gen_bool(0.5) {
                v.extend(["--method".into(), "reference".into()]);
                v.extend(["--spp".into(), reps(rng)]);
            } else if rng.gen_bool(0.3) {
                v.extend(["--outputs".into(), "rgb".into()]);
            }
            let range = if rng.gen_bool(0.8) {
                // Within the scene's default 2 frames.
                let a = rng.gen_range(0..2);
                format!("{a}..{}", a + 1)
            } else {
                format!("{}..{}", reps(rng), reps(rng))
            };
            v.extend(["--frames".into(), range]);
            v
        }
        3 => vec![
            "report".into(),
            scene.into(),
            "--out".into(),
            out.into(),
            "--repeats".into(),
            reps(rng),
            "--spp".into(),
            reps(rng),
            "--levels".into(),
            format!("{},{}", level(rng), level(rng)),
        ],
        4 => vec![
            "sweep".into(),
            scene.into(),
            "--out".into(),
            out.into(),
            "--repeats".into(),
            reps(rng),
            "--frames".into(),
            reps(rng),
            "--tessellation".into(),
            format!("{},{}", level(rng), level(rng)),
        ],
        5 => vec![
            "bench".into(),
            "forward".into(),
            scene.into(),
            "--width".into(),
            size(rng, 16..64, 2000..4500),
            "--height".into(),
            size(rng, 16..64, 1500..3000),
            "--vertices".into(),
            size(rng, 100..2000, 300_000..900_000),
            "--frames".into(),
            reps(rng),
        ],
        6 => vec![
            "bench".into(),
            "reference".into(),
            scene.into(),
            "--width".into(),
            size(rng, 16..64, 2000..4500),
            "--height".into(),
            size(rng, 16..64, 1500..3000),
            "--repeats".into(),
            reps(rng),
        ],
        7 => vec![
            "bench".into(),
            "solvers".into(),
            "--points".into(),
            size(rng, 10..1000, 20_000..100_000),
            "--repeats".into(),
            reps(rng),
            "--only".into(),
            "fast f64".into(),
        ],
        8 => vec![
            "export".into(),
            "mitsuba".into(),
            scene.into(),
            "--out".into(),
            out.into(),
            "--spp".into(),
            n(rng),
        ],
        _ => vec![
            "project".into(),
            "--quadric".into(),
            format!("{},0,1", pick(rng, REALS)),
            "--eye".into(),
            "0,0,5".into(),
            "--points".into(),
            scene.replace("s.toml", "p.csv"),
            "--out".into(),
            format!("{out}.csv"),
        ],
    };
    v
}

/// How a run ended.
#[derive(Debug, PartialEq)]
enum End {
    Exit(i32),
    Signal(i32),
    /// Killed past [`RUN_LIMIT`].
    TimedOut,
}

/// Runs the binary with `args` in `dir` under the address-space limit: how it ended, its peak
/// resident memory (KiB, from `wait4`'s resource usage) and its stderr.
// The child is reaped by `wait4` (which also gives its resource usage), not by `Child::wait`.
fn limited(args: &[String], dir: &Path) -> (End, u64, String) {
    limited_with(args, dir, &[])
}

/// [`limited`] with the environment variables `env` set for the run.
#[allow(clippy::zombie_processes)]
fn limited_with(args: &[String], dir: &Path, env: &[(&str, &str)]) -> (End, u64, String) {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\" > /dev/null"
        ))
        .arg(env!("CARGO_BIN_EXE_catoptric"))
        .args(args)
        .current_dir(dir)
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut pipe, &mut text).ok();
        text
    });
    let pid = child.id() as libc::pid_t;
    let t0 = Instant::now();
    let (end, rss_kib) = loop {
        let mut status = 0;
        // SAFETY: `wait4` on our own child, with pointers to locals that outlive the call.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            let end = if libc::WIFEXITED(status) {
                End::Exit(libc::WEXITSTATUS(status))
            } else {
                End::Signal(libc::WTERMSIG(status))
            };
            break (end, usage.ru_maxrss as u64);
        }
        assert_eq!(r, 0, "wait4 failed");
        if t0.elapsed() > RUN_LIMIT {
            child.kill().unwrap();
            // SAFETY: as above; reaps the killed child.
            unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
            break (End::TimedOut, usage.ru_maxrss as u64);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (end, rss_kib, reader.join().unwrap())
}

/// The budget's estimate is conservative: the toy room rendered by each method at the largest
/// 4 : 3 resolution the 1 GiB budget admits for it (the forward renderer holds more)
/// completes under the 1 GiB address-space limit, and one 5 % larger is refused. The forward
/// render runs on the CPU (`--device cpu`): no GPU driver is loaded, whose resident share the
/// estimate would add.
#[test]
fn the_largest_admitted_render_fits_under_the_limit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenes/toy_room.toml")).unwrap();
    let mut scene =
        catoptric::scene::Scene::from_str(&text, &root.join("scenes/toy_room.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (method, forward) in [("forward", true), ("reference", false)] {
        let admitted = |s: &catoptric::scene::Scene| {
            catoptric::limits::render_footprint(s, 0..1, forward, false, false)
                .check("render")
                .is_ok()
        };
        let mut k = 80;
        loop {
            scene.camera.width = 4 * (k + 1);
            scene.camera.height = 3 * (k + 1);
            if !admitted(&scene) {
                break;
            }
            k += 1;
        }
        for (side, want) in [(k, 0), (k * 105 / 100, 2)] {
            let scaled = text.replace(
                "resolution = [320, 240]",
                &format!("resolution = [{}, {}]", 4 * side, 3 * side),
            );
            let path = dir.path().join("big.toml");
            std::fs::write(
                &path,
                scaled.replace(
                    "assets/",
                    &format!("{}/", root.join("scenes/assets").display()),
                ),
            )
            .unwrap();
            let mut args: Vec<String> = [
                "render",
                path.to_str().unwrap(),
                "--method",
                method,
                "--frames",
                "0..1",
                "--out",
                "o",
            ]
            .map(String::from)
            .to_vec();
            if method == "forward" {
                args.extend(["--device", "cpu"].map(String::from));
            }
            let (end, rss, stderr) = limited(&args, dir.path());
            assert_eq!(
                end,
                End::Exit(want),
                "{method} at {} × {}: {stderr}",
                4 * side,
                3 * side
            );
            assert!(rss <= RESIDENT_KIB, "{method}: {rss} KiB resident");
            if want == 0 {
                println!(
                    "{method} at {} × {}: {} MiB resident (the largest admitted)",
                    4 * side,
                    3 * side,
                    rss >> 10
                );
            }
        }
    }
}

/// The memory estimate holds what a run holds, and not more than twice that: `render` on the
/// CPU of the scenes where it once missed — the error rule on the toy room (it counted the
/// refinement cap as reached: 3× the peak), on a concave mirror's folds (`hard/concave_multi`,
/// where the refinement's own state is most of the peak: 0.66×) and on particles; the distance
/// rule on the torus mesh, which draws all of its lattice triangles directly and in the mirror
/// (0.8×). The estimate and the peak as the binary prints them (`CATOPTRIC_PRINT_ESTIMATE`;
/// the peak is `VmHWM`: `wait4`'s `ru_maxrss` would carry this test process's own peak into
/// the child it executes).
#[test]
fn the_estimate_is_at_least_the_peak_and_at_most_twice_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut failures = Vec::new();
    for (scene, rule, frames) in [
        ("scenes/toy_room.toml", "error", "0..3"),
        ("scenes/hard/concave_multi.toml", "error", "0..1"),
        ("scenes/particles.toml", "error", "0..3"),
        ("scenes/hard/torus_over_paraboloid.toml", "distance", "0..2"),
        ("scenes/ancient_corridor.toml", "distance", "0..2"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let args: Vec<String> = [
            "render",
            root.join(scene).to_str().unwrap(),
            "--rule",
            rule,
            "--frames",
            frames,
            "--device",
            "cpu",
            "--out",
            "o",
        ]
        .map(String::from)
        .to_vec();
        let (end, _, stderr) =
            limited_with(&args, dir.path(), &[("CATOPTRIC_PRINT_ESTIMATE", "1")]);
        assert_eq!(end, End::Exit(0), "{scene}: {stderr}");
        let printed = |what: &str| -> u64 {
            stderr
                .split(what)
                .nth(1)
                .and_then(|t| t.split(' ').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("{scene}: no {what:?} printed: {stderr}"))
        };
        let ratio = printed("estimated peak ") as f64 / printed("peak resident ") as f64;
        println!("{scene} --rule {rule}: estimate / peak = {ratio:.2}");
        if !(1.0..=2.0).contains(&ratio) {
            failures.push(format!("{scene} --rule {rule}: {ratio:.2}"));
        }
    }
    assert!(
        failures.is_empty(),
        "estimate / peak outside 1–2: {failures:?}"
    );
}

/// Under the error rule the estimate's trial refinement counts the mesh the renderer makes:
/// for one frame exactly its vertices (the toy room at 0.25 px from its base level, and from
/// base 2), along a path at least every frame's; a trial that would pass what the budget holds
/// stops and counts the refinement cap instead. The toy room under the error rule — the
/// issue's reproduction, once refused at 2.74 GiB — reports under the default budget.
#[test]
fn the_error_rules_estimate_counts_the_mesh_the_renderer_makes() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::tessellate::{mesh_bound, mesh_size};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let toy = catoptric::scene::Scene::load(&root.join("scenes/toy_room.toml")).unwrap();
    for s in [
        toy.with_error_rule(0.25),
        toy.with_base_level(2).with_error_rule(0.25),
    ] {
        let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        let rendered: Vec<u64> = (0..4)
            .map(|f| r.render(f).stats.forward().counters.vertices)
            .collect();
        assert_eq!(mesh_size(&s, &[0], u64::MAX).vertices, rendered[0]);
        let along = mesh_size(&s, &[0, 1, 3], u64::MAX);
        assert!(along.refined);
        assert!(
            rendered.iter().all(|&v| v <= along.vertices),
            "{rendered:?} {along:?}"
        );
        assert!(along.vertices < mesh_bound(&s).vertices / 4, "{along:?}");
        // A lattice the budget cannot hold, and a refinement it cannot hold.
        let lattice = catoptric::tessellate::lattice_size(&s).vertices;
        let past = mesh_size(&s, &[0], lattice - 1);
        assert_eq!((past.vertices, past.refined), (lattice, true));
        assert_eq!(mesh_size(&s, &[0], lattice + 10), mesh_bound(&s));
    }
    // One renderer at a time: the costlier mesh is held, with its refinement or without.
    let (small, large) = (
        mesh_size(&toy.with_error_rule(0.25), &[0], u64::MAX),
        catoptric::tessellate::lattice_size(&toy.with_base_level(16)),
    );
    let held = |meshes: &[catoptric::tessellate::MeshSize]| {
        catoptric::limits::scene_footprint(
            &toy,
            1,
            catoptric::limits::PixelCost::Frame,
            meshes.iter().copied(),
            (catoptric::limits::FORWARD, false),
        )
    };
    let f = held(&[small, large]);
    assert_eq!((f.vertices, f.refined_vertices), (large.vertices, 0));
    let f = held(&[small]);
    assert_eq!(f.refined_vertices, small.vertices);
    let mut opts = catoptric::report::ReportOptions::new("unused".into());
    opts.targets = vec![0.25];
    let f = catoptric::report::footprint(&toy.with_error_rule(0.25), &opts);
    f.check("report").unwrap();
    assert!(f.bytes() < 1 << 29, "{f:?}");
}

#[test]
fn no_input_at_the_type_limits_panics_aborts_or_exceeds_1_gib() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_3175);
    let start = Instant::now();
    let (mut runs, mut refused, mut over_budget, mut peak) = (0u32, 0u32, 0u32, 0u64);
    let mut reasons = std::collections::BTreeMap::<String, u32>::new();
    while start.elapsed() < budget() || runs < 20 {
        let dir = tempfile::tempdir().unwrap();
        let (text, frame_sized) = scene(&mut rng, dir.path());
        let scene_path = dir.path().join("s.toml");
        std::fs::write(&scene_path, &text).unwrap();
        std::fs::write(dir.path().join("p.csv"), "x,y,z\n1,2,3\n0,0,0\n").unwrap();
        let out = dir.path().join("out");
        let args = arguments(
            &mut rng,
            scene_path.to_str().unwrap(),
            out.to_str().unwrap(),
            frame_sized,
        );
        let (end, rss, stderr) = limited(&args, dir.path());
        let what = format!(
            "catoptric {}\nscene:\n{text}\nstderr:\n{stderr}",
            args.join(" ")
        );
        runs += 1;
        peak = peak.max(rss);
        if std::env::var("CATOPTRIC_FUZZ_VERBOSE").is_ok() {
            let first = stderr.lines().next().unwrap_or("");
            println!("{:?} {} MiB: {} | {first}", end, rss >> 10, args.join(" "));
        }
        assert!(rss <= RESIDENT_KIB, "{rss} KiB resident: {what}");
        match end {
            End::Exit(0) => {}
            End::Exit(2) => {
                refused += 1;
                over_budget += stderr.contains("above the memory budget") as u32;
                // The message's kind: its text without numbers and paths.
                let kind: String = stderr
                    .lines()
                    .next()
                    .unwrap_or("")
                    .replace(dir.path().to_str().unwrap(), "")
                    .chars()
                    .filter(|c| !c.is_ascii_digit())
                    .take(60)
                    .collect();
                *reasons.entry(kind).or_default() += 1;
                assert!(stderr.contains("error: "), "no message: {what}");
                assert!(!stderr.contains("panicked"), "{what}");
                assert!(
                    !out.exists() && !dir.path().join("out.csv").exists(),
                    "exit 2 left output behind: {what}"
                );
            }
            other => panic!("{other:?}: {what}"),
        }
    }
    println!(
        "limits fuzzer: {runs} runs in {:.1} s under a {} MiB address-space limit, {refused} refused (exit 2; {over_budget} above the memory budget), the rest done (exit 0); peak resident {} MiB",
        start.elapsed().as_secs_f64(),
        ADDRESS_SPACE_KIB >> 10,
        peak >> 10
    );
    // The fuzzer reached the budget and admitted work (it tests more than the parsers).
    assert!(
        over_budget > 0 && refused < runs,
        "the inputs never reached the budget"
    );
    let mut top: Vec<_> = reasons.into_iter().collect();
    top.sort_by_key(|t| std::cmp::Reverse(t.1));
    for (kind, n) in top.iter().take(12) {
        println!("{n:>6}  {kind}");
    }
}
