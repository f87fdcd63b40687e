//! The `catoptric` command line: a thin layer over library calls.

use anyhow::{Context, Result};
use catoptric::bench::bench_solvers;
use catoptric::project::{project_points, read_points, write_atomically, write_csv};
use catoptric::{Extent, Face, Mirror, Precision, Quadric, Solver};
use clap::{Parser, Subcommand, ValueEnum};
use glam::DVec3;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "catoptric",
    version,
    about = "Accurate reflections in quadric mirrors, and how accurate they are.",
    after_help = "Exit codes: 0 done; 1 an I/O or internal failure; 2 bad input (a scene file, asset, CSV or argument): nothing was written and no existing file changed."
)]
struct Cli {
    /// Without a subcommand: `report` on the shipped default scene (scenes/toy_room.toml).
    #[command(subcommand)]
    command: Option<Command>,
    /// Memory budget (GiB): a command whose estimated peak memory is above it is refused
    /// before any work (exit code 2).
    #[arg(long, global = true, value_name = "GIB", default_value_t = 1.0, value_parser = parse_gib)]
    max_memory: f64,
}

fn parse_gib(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("not a number: {s}"))?;
    if !(v > 0.0 && v <= 1e6) {
        return Err(format!("must be above 0 and at most 1000000 GiB, got {s}"));
    }
    Ok(v)
}

/// The most timed repeats (or timed frames) a benchmark, report or sweep accepts.
const MAX_REPEATS: u64 = 1000;

/// Refuses (exit code 2) work above the memory budget.
fn within_budget(
    f: catoptric::limits::Footprint,
    what: impl std::fmt::Display,
) -> Result<(), Result<InputError, anyhow::Error>> {
    f.check(&what.to_string())
        .map_err(|e| Ok(InputError(e.into())))
}

#[derive(Subcommand)]
enum Command {
    /// Reflection points of a list of points in a mirror x² + y² + A z² + B z − C = 0 (mirror frame).
    Project(ProjectArgs),
    /// Load and validate a scene; print its summary (objects, triangles, virtual vertices, CPVV
    /// count, effects) or the located error (exit code 2).
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// The accuracy report: forward projection against the ray-traced reference, the tessellation
    /// sweep, CPVV over the camera path and what accuracy costs in time. Writes
    /// OUT/<scene>/{index.html, report.md, metrics.json, *.csv, *.png}.
    Report(ReportArgs),
    /// Sweep forward-renderer settings against the reference: one CSV row per configuration
    /// (OUT/sweep.csv, or sweep.shard-I-of-N.csv), plots and sweep.md / sweep.html.
    Sweep(SweepArgs),
    /// Render a scene with the forward-projection renderer or the ray-traced reference. Writes
    /// OUT/<method>/frame_NNNN/{rgb.png, rgb.exr, mirror_mask.png, object_id.png,
    /// source_point.exr, reflection_point.exr, frame.json}.
    Render(RenderArgs),
    /// The stability suite: hard-case families swept toward their limits, every solver in f64 and
    /// f32 against a double-double truth. Writes OUT/{stability.json, stability.md, *.png}.
    Stability {
        /// Output directory.
        #[arg(long, default_value = "reports/stability")]
        out: PathBuf,
        /// Print the summaries as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Export a scene for an independent renderer.
    Export {
        #[command(subcommand)]
        what: ExportWhat,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchWhat,
    },
}

#[derive(Subcommand)]
enum ExportWhat {
    /// Mitsuba 3: scene.xml, PLY meshes, EXR textures (the unlit view of frame 0; see
    /// scripts/mitsuba_check.py).
    Mitsuba {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Samples per pixel written into the sensor.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
    },
}

#[derive(Subcommand)]
enum BenchWhat {
    /// Forward-renderer frame time on the shipped scenes at the paper's virtual-vertex counts,
    /// CPVV on and off: reflection update and whole frame, median and 95 % interval.
    Forward {
        /// Scenes (default: the shipped toy_room and ancient_corridor).
        scenes: Vec<PathBuf>,
        #[arg(long, default_value_t = 1280)]
        width: u32,
        #[arg(long, default_value_t = 720)]
        height: u32,
        /// Target virtual-vertex counts (the paper's figures by default).
        #[arg(long, value_delimiter = ',', default_value = "1200,7400,10000,15000")]
        vertices: Vec<usize>,
        /// Timed frames per measurement.
        #[arg(long, default_value_t = 12, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
        frames: usize,
        /// Per-pixel outputs each frame computes.
        #[arg(long, value_enum, default_value_t = OutputsArg::Rgb)]
        outputs: OutputsArg,
        #[arg(long)]
        json: bool,
    },
    /// Reference rays/s and frame time on the shipped scenes (one ray per pixel centre).
    Reference {
        /// Scenes (default: every shipped scene in scenes/).
        scenes: Vec<PathBuf>,
        #[arg(long, default_value_t = 1280)]
        width: u32,
        #[arg(long, default_value_t = 720)]
        height: u32,
        #[arg(long, default_value_t = 7, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
        repeats: usize,
        #[arg(long)]
        json: bool,
    },
    /// Throughput of every solver × mirror kind × face × precision, 1 thread and all threads.
    Solvers {
        /// Print one JSON array instead of a table.
        #[arg(long)]
        json: bool,
        /// Configurations per mirror kind and face (the reference solver gets 1/20 of them).
        #[arg(long, default_value_t = 20_000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
        points: usize,
        /// Timed repeats per measurement (after one warm-up).
        #[arg(long, default_value_t = 7, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
        repeats: usize,
        /// Seed of the random workload.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// Only the rows whose labels contain all these words, e.g. "fast sphere f64".
        #[arg(long, default_value = "")]
        only: String,
    },
}

#[derive(clap::Args)]
struct ReportArgs {
    /// Scene files (default: scenes/toy_room.toml).
    scenes: Vec<PathBuf>,
    /// Output directory; each scene's report goes to OUT/<scene>/.
    #[arg(long, default_value = "reports")]
    out: PathBuf,
    /// Timed repeats per setting (median and 95 % interval).
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
    repeats: usize,
    /// Base tessellation levels of the sweep (1 to 4096).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32,64", value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    levels: Vec<u32>,
    /// Reference samples per pixel for the image.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=4096))]
    spp: u32,
    /// Frames of the camera path in the CPVV study (default: the scene's, at most 24).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_REPEATS as i64))]
    cpvv_frames: Option<u32>,
    /// Include the Mitsuba 3 cross-check from DIR/summary.json (scripts/mitsuba_check.py's
    /// output; default: OUT/<scene>/mitsuba/ when it exists). With several scenes, DIR/<scene>/.
    #[arg(long)]
    mitsuba: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Base tessellation levels (1 to 4096).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16", value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    tessellation: Vec<u32>,
    /// CPVV refresh periods in frames (0 = CPVV off: frame 0, full projection).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    cpvv_refresh: Vec<u32>,
    /// Solvers.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "fast")]
    solver: Vec<SolverArg>,
    /// Occlusion modes.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "exact")]
    occlusion: Vec<OcclusionArg>,
    /// Frames of the camera path for CPVV configurations (default: the scene's, at most 24).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_REPEATS as i64))]
    frames: Option<u32>,
    /// Timed repeats per configuration.
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
    repeats: usize,
    /// Output directory (default: reports/<scene>/sweep).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Keep the rows already written and run only the missing configurations.
    #[arg(long)]
    resume: bool,
    /// Run one slice I/N of the configurations (I from 0).
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Merge the shard files of OUT into sweep.csv (runs nothing).
    #[arg(long, conflicts_with_all = ["shard", "resume"])]
    merge: bool,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("expected I/N with 0 ≤ I < N, got \"{s}\"");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    #[arg(long, value_enum, default_value_t = MethodArg::Forward)]
    method: MethodArg,
    /// Frames to render: N, or A..B (B excluded). Default: every frame of the scene.
    #[arg(long, value_parser = parse_frames)]
    frames: Option<(u32, u32)>,
    /// Reference: stratified samples per pixel for the image (default 1).
    #[arg(long)]
    spp: Option<u32>,
    /// Reference: jitter each stratum's sample with this seed (default: strata centres).
    #[arg(long)]
    seed: Option<u64>,
    /// Forward: CPVV on or off (default: as the scene says).
    #[arg(long, value_enum)]
    cpvv: Option<OnOff>,
    /// Forward: occlusion inside the reflection (default exact).
    #[arg(long, value_enum)]
    occlusion: Option<OcclusionArg>,
    /// Forward: the reflection-point solver (default fast).
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// Forward: solver arithmetic (default f64). f32 re-solves in f64 every vertex whose
    /// predicted image error exceeds 0.025 px (counted as vertices_f64_fallback in frame.json).
    #[arg(long, value_enum)]
    precision: Option<PrecisionArg>,
    /// Forward: per-pixel outputs (default all). `rgb` is the real-time pass (f32 shading;
    /// writes rgb.png, rgb.exr and frame.json only).
    #[arg(long, value_enum)]
    outputs: Option<OutputsArg>,
    /// Output directory (default: reports/<scene>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Render as if the scene had no lights (albedo only): the colour that
    /// `catoptric export mitsuba` gives Mitsuba.
    #[arg(long)]
    unlit: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Forward,
    Reference,
}

#[derive(Clone, Copy, ValueEnum)]
enum OnOff {
    On,
    Off,
}

/// Which per-pixel outputs a forward frame computes.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum OutputsArg {
    /// RGB only, shaded in f32: the real-time path.
    Rgb,
    /// RGB and every attribute (mask, object id, P, R, predicted error), in f64: the analysis
    /// path.
    All,
}

impl OutputsArg {
    fn outputs(self) -> catoptric::frame::Outputs {
        match self {
            Self::Rgb => catoptric::frame::Outputs::Rgb,
            Self::All => catoptric::frame::Outputs::All,
        }
    }
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum OcclusionArg {
    Painter,
    Exact,
}

fn parse_frames(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected N or A..B with A < B, got \"{s}\"");
    if let Some((a, b)) = s.split_once("..") {
        let a: u32 = a.trim().parse().map_err(|_| bad())?;
        let b: u32 = b.trim().parse().map_err(|_| bad())?;
        if a >= b {
            return Err(bad());
        }
        Ok((a, b))
    } else {
        let n: u32 = s.trim().parse().map_err(|_| bad())?;
        Ok((n, n.checked_add(1).ok_or_else(bad)?))
    }
}

#[derive(clap::Args)]
struct ProjectArgs {
    /// Mirror coefficients A,B,C of x² + y² + A z² + B z − C = 0.
    #[arg(long, value_name = "A,B,C", value_parser = parse_triple, allow_hyphen_values = true)]
    quadric: [f64; 3],
    /// Mirror extent: heights in the mirror frame (required for unbounded quadrics).
    #[arg(long, value_name = "ZMIN,ZMAX", value_parser = parse_pair, allow_hyphen_values = true)]
    z_range: Option<[f64; 2]>,
    /// Reflective face: positive = the face ∇F points out of (σ = +1).
    #[arg(long, value_enum, default_value_t = FaceArg::Positive)]
    face: FaceArg,
    /// Camera centre (mirror frame).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_triple, allow_hyphen_values = true)]
    eye: [f64; 3],
    /// Input CSV with a header containing x,y,z.
    #[arg(long, value_name = "IN.csv")]
    points: PathBuf,
    /// Output CSV.
    #[arg(long, value_name = "OUT.csv")]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = SolverArg::QuadricIntersection)]
    solver: SolverArg,
    #[arg(long, value_enum, default_value_t = PrecisionArg::F64)]
    precision: PrecisionArg,
}

#[derive(Clone, Copy, ValueEnum)]
enum FaceArg {
    Positive,
    Negative,
}

#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    QuadricIntersection,
    Polynomial,
    Reference,
    Fast,
}

#[derive(Clone, Copy, ValueEnum)]
enum PrecisionArg {
    F64,
    F32,
}

fn precision_of(p: PrecisionArg) -> Precision {
    match p {
        PrecisionArg::F64 => Precision::F64,
        PrecisionArg::F32 => Precision::F32,
    }
}

fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} comma-separated numbers, got {} in `{s}`",
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .map_err(|_| format!("`{p}` (number {} of `{s}`) is not a number", i + 1))?;
        if !v.is_finite() {
            return Err(format!("`{p}` (number {} of `{s}`) must be finite", i + 1));
        }
        out[i] = v;
    }
    Ok(out)
}
fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    parse_numbers::<3>(s)
}
fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    parse_numbers::<2>(s)
}

/// An input error: message printed, exit code 2, nothing written.
struct InputError(anyhow::Error);

fn main() -> ExitCode {
    let cli = Cli::parse();
    catoptric::limits::set_budget((cli.max_memory * (1u64 << 30) as f64) as u64);
    let command = cli.command.unwrap_or(Command::Report(ReportArgs {
        scenes: Vec::new(),
        out: PathBuf::from("reports"),
        repeats: 5,
        levels: vec![2, 4, 8, 16, 32, 64],
        spp: 4,
        cpvv_frames: None,
        mitsuba: None,
    }));
    let result = match command {
        Command::Project(args) => project(args),
        Command::Report(args) => report(args),
        Command::Check { scene, json } => check(&scene, json),
        Command::Render(args) => render(args),
        Command::Sweep(args) => sweep(args),
        Command::Stability { out, json } => stability(&out, json),
        Command::Export {
            what: ExportWhat::Mitsuba { scene, out, spp },
        } => export_mitsuba(&scene, &out, spp),
        Command::Bench {
            what:
                BenchWhat::Solvers {
                    json,
                    points,
                    repeats,
                    seed,
                    only,
                },
        } => bench(json, points, repeats, seed, &only),
        Command::Bench {
            what:
                BenchWhat::Forward {
                    scenes,
                    width,
                    height,
                    vertices,
                    frames,
                    outputs,
                    json,
                },
        } => bench_forward_cmd(
            &scenes,
            (width, height),
            &vertices,
            frames,
            outputs.outputs(),
            json,
        ),
        Command::Bench {
            what:
                BenchWhat::Reference {
                    scenes,
                    width,
                    height,
                    repeats,
                    json,
                },
        } => bench_reference_cmd(&scenes, width, height, repeats, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Ok(InputError(e))) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(Err(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn project(a: ProjectArgs) -> Result<(), Result<InputError, anyhow::Error>> {
    let input = |e: anyhow::Error| Ok(InputError(e));
    let q = Quadric::new(a.quadric[0], a.quadric[1], a.quadric[2]);
    let [z_min, z_max] = match a.z_range {
        Some(r) => r,
        None => {
            let iv = q.real_z_intervals();
            match iv.as_slice() {
                [(lo, hi)] if lo.is_finite() && hi.is_finite() => [*lo, *hi],
                _ => return Err(input(anyhow::anyhow!(
                    "--quadric {},{},{} is unbounded: give the mirror's extent with --z-range ZMIN,ZMAX",
                    q.a, q.b, q.c
                ))),
            }
        }
    };
    let face = match a.face {
        FaceArg::Positive => Face::Positive,
        FaceArg::Negative => Face::Negative,
    };
    let mirror = Mirror::new(
        q,
        Extent {
            z_min,
            z_max,
            aperture_radius: None,
        },
        face,
    )
    .map_err(|e| input(anyhow::Error::new(e).context("invalid mirror")))?;
    let eye = DVec3::from_array(a.eye);
    // The scene loader's rule: the eye must see the reflective face somewhere.
    if !mirror
        .surface::<f64>()
        .reflective_face_visible_from(catoptric::real::V3::from_dvec3(eye))
    {
        return Err(input(anyhow::anyhow!(
            "--eye {},{},{} sees no part of the mirror's reflective face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it",
            eye.x,
            eye.y,
            eye.z
        )));
    }
    // --out must not overwrite the input.
    let same = |x: &std::path::Path, y: &std::path::Path| matches!((x.canonicalize(), y.canonicalize()), (Ok(p), Ok(q)) if p == q);
    if same(&a.points, &a.out) {
        return Err(input(anyhow::anyhow!(
            "--out {} is the input --points file: give another path",
            a.out.display()
        )));
    }
    within_budget(
        catoptric::limits::Footprint {
            csv_bytes: std::fs::metadata(&a.points).map_or(0, |m| m.len()),
            ..Default::default()
        },
        format!("project {}", a.points.display()),
    )?;
    let points = read_points(&a.points).map_err(|e| input(e.into()))?;
    let solver = match a.solver {
        SolverArg::QuadricIntersection => Solver::QuadricIntersection,
        SolverArg::Polynomial => Solver::Polynomial,
        SolverArg::Reference => Solver::Reference,
        SolverArg::Fast => Solver::Fast,
    };
    let precision = precision_of(a.precision);
    let reflections = project_points(&mirror, eye, &points, solver, precision);
    let mut buf = Vec::new();
    write_csv(&points, &reflections, &mut buf).map_err(|e| Err(e.into()))?;
    write_atomically(&a.out, &buf)
        .with_context(|| format!("cannot write {}", a.out.display()))
        .map_err(Err)?;
    let found = reflections
        .iter()
        .filter(|r| !r.points().is_empty())
        .count();
    eprintln!(
        "{} points, {found} with a reflection point → {}",
        points.len(),
        a.out.display()
    );
    Ok(())
}

fn bench(
    json: bool,
    points: usize,
    repeats: usize,
    seed: u64,
    only: &str,
) -> Result<(), Result<InputError, anyhow::Error>> {
    within_budget(
        catoptric::limits::Footprint {
            points: points as u64,
            bytes_per_point: catoptric::limits::SOLVER_BENCH_BYTES_PER_POINT,
            ..Default::default()
        },
        "bench solvers",
    )?;
    let bar = indicatif::ProgressBar::new(5 * 2 * 4 * 2 * 2);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").expect("template"),
    );
    let rows = bench_solvers(points, repeats, seed, only, &|msg| {
        bar.inc(1);
        bar.set_message(msg.to_string());
    });
    bar.finish_and_clear();
    if json {
        return print_json(&rows);
    }
    println!(
        "{:<22} {:<18} {:<8} {:<4} {:>3} {:>14} {:>25}",
        "solver", "mirror", "face", "prec", "thr", "points/s", "95% interval"
    );
    for r in rows {
        println!(
            "{:<22} {:<18} {:<8} {:<4} {:>3} {:>14.0} [{:>11.0}, {:>11.0}]",
            r.solver,
            r.mirror,
            r.face,
            r.precision,
            r.threads,
            r.points_per_s_median,
            r.points_per_s_ci95_low,
            r.points_per_s_ci95_high
        );
    }
    Ok(())
}

fn check(path: &std::path::Path, json: bool) -> Result<(), Result<InputError, anyhow::Error>> {
    let scene = catoptric::scene::Scene::load(path).map_err(|e| Ok(InputError(e.into())))?;
    within_budget(
        catoptric::limits::scene_footprint(
            &scene,
            0,
            catoptric::limits::PixelCost::Frame,
            [&scene],
            false,
        ),
        format!("check {}", path.display()),
    )?;
    let mesh =
        catoptric::tessellate::tessellate(&scene).map_err(|e| Ok(InputError(in_scene(path, e))))?;
    let summary = catoptric::tessellate::SceneSummary::of(&scene, &mesh);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).map_err(|e| Err(e.into()))?
        );
    } else {
        print!("{summary}");
    }
    Ok(())
}

fn solver_of(s: SolverArg) -> Solver {
    match s {
        SolverArg::QuadricIntersection => Solver::QuadricIntersection,
        SolverArg::Polynomial => Solver::Polynomial,
        SolverArg::Reference => Solver::Reference,
        SolverArg::Fast => Solver::Fast,
    }
}

fn render(a: RenderArgs) -> Result<(), Result<InputError, anyhow::Error>> {
    use catoptric::forward::{ForwardParams, ForwardRenderer, Occlusion};
    let input = |e: anyhow::Error| Ok(InputError(e));
    let mut scene = load_scene(&a.scene).map_err(|e| input(e.into()))?;
    if a.unlit {
        scene.lights.clear();
    }
    let (f0, f1) = a.frames.unwrap_or((0, scene.frames));
    if f1 > scene.frames {
        return Err(input(anyhow::anyhow!(
            "--frames {f0}..{f1}: the scene has {} frames",
            scene.frames
        )));
    }
    // Each option belongs to one method: one given for the other is refused, not ignored.
    let forward_only = [
        ("--cpvv", a.cpvv.is_some()),
        ("--occlusion", a.occlusion.is_some()),
        ("--solver", a.solver.is_some()),
        ("--precision", a.precision.is_some()),
        ("--outputs", a.outputs.is_some()),
    ];
    let reference_only = [("--spp", a.spp.is_some()), ("--seed", a.seed.is_some())];
    let (other, not_here) = match a.method {
        MethodArg::Forward => ("reference", &reference_only[..]),
        MethodArg::Reference => ("forward", &forward_only[..]),
    };
    if let Some((flag, _)) = not_here.iter().find(|(_, given)| *given) {
        return Err(input(anyhow::anyhow!(
            "{flag} applies to --method {other} only"
        )));
    }
    within_budget(
        catoptric::limits::scene_footprint(
            &scene,
            catoptric::limits::scene_pixels(&scene),
            catoptric::limits::PixelCost::Frame,
            match a.method {
                MethodArg::Forward => Some(&scene),
                MethodArg::Reference => None,
            },
            true,
        ),
        format!("render {}", a.scene.display()),
    )?;
    let spp = a.spp.unwrap_or(1);
    if spp == 0 || spp > 4096 {
        return Err(input(anyhow::anyhow!(
            "--spp must be between 1 and 4096, got {spp}"
        )));
    }
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("reports").join(&scene.name));
    let method = match a.method {
        MethodArg::Forward => "forward",
        MethodArg::Reference => "reference",
    };
    let bar = indicatif::ProgressBar::new((f1 - f0) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} frames {msg}")
            .expect("template"),
    );
    let write = |frame: u32,
                 f: &catoptric::frame::Frame|
     -> Result<(), Result<InputError, anyhow::Error>> {
        let dir = out.join(method).join(format!("frame_{frame:04}"));
        f.write(&dir)
            .with_context(|| format!("cannot write {}", dir.display()))
            .map_err(Err)
    };
    match a.method {
        MethodArg::Forward => {
            let params = ForwardParams {
                solver: solver_of(a.solver.unwrap_or(SolverArg::Fast)),
                occlusion: match a.occlusion.unwrap_or(OcclusionArg::Exact) {
                    OcclusionArg::Painter => Occlusion::Painter,
                    OcclusionArg::Exact => Occlusion::Exact,
                },
                cpvv: a.cpvv.map(|c| matches!(c, OnOff::On)),
                precision: precision_of(a.precision.unwrap_or(PrecisionArg::F64)),
            };
            let mut r =
                ForwardRenderer::new(&scene, params).map_err(|e| input(in_scene(&a.scene, e)))?;
            let cam = scene.camera_at(0);
            let mut f = catoptric::frame::Frame::with_outputs(
                cam.width,
                cam.height,
                a.outputs.unwrap_or(OutputsArg::All).outputs(),
            );
            // CPVV staleness depends on the frames before: render from frame 0, write the asked.
            for frame in 0..f1 {
                r.render_into(frame, &mut f);
                if frame >= f0 {
                    write(frame, &f)?;
                    bar.set_message(format!("{:.1} ms", 1e3 * f.timings["total"]));
                    bar.inc(1);
                }
            }
        }
        MethodArg::Reference => {
            let params = catoptric::reference::TraceParams {
                spp,
                jitter_seed: a.seed,
            };
            for frame in f0..f1 {
                let f = catoptric::reference::render_reference(&scene, frame, &params);
                write(frame, &f)?;
                bar.set_message(format!(
                    "{:.1} Mrays/s",
                    f.counters["rays_per_s"] as f64 / 1e6
                ));
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    eprintln!("{} frames → {}", f1 - f0, out.join(method).display());
    Ok(())
}

fn report(a: ReportArgs) -> Result<(), Result<InputError, anyhow::Error>> {
    use catoptric::report::{run, summary, ReportOptions};
    let input = |e: anyhow::Error| Ok(InputError(e));
    let scenes = if a.scenes.is_empty() {
        vec![PathBuf::from("scenes/toy_room.toml")]
    } else {
        a.scenes.clone()
    };
    if a.repeats == 0 || a.levels.is_empty() || a.levels.contains(&0) {
        return Err(input(anyhow::anyhow!(
            "--repeats must be positive and --levels a list of positive levels"
        )));
    }
    // Validate every scene before the first measurement.
    let loaded = scenes
        .iter()
        .map(|p| load_scene(p).map_err(|e| input(e.into())))
        .collect::<Result<Vec<_>, _>>()?;
    // Each report goes to OUT/<name>/: two scenes of one name would write one folder.
    for (k, (s, p)) in loaded.iter().zip(&scenes).enumerate() {
        if let Some(q) = loaded[..k].iter().position(|o| o.name == s.name) {
            return Err(input(anyhow::anyhow!(
                "{} and {} are both named \"{}\": their reports would share {}; give one a different `name`",
                scenes[q].display(),
                p.display(),
                s.name,
                a.out.join(&s.name).display()
            )));
        }
    }
    // The output folder must be a folder (or not exist yet), checked before any work.
    if a.out.exists() && !a.out.is_dir() {
        return Err(input(anyhow::anyhow!(
            "--out {} is not a directory",
            a.out.display()
        )));
    }
    for scene in &loaded {
        let mut opts = ReportOptions::new(a.out.join(&scene.name));
        opts.repeats = a.repeats;
        opts.levels = a.levels.clone();
        opts.spp = a.spp;
        opts.cpvv_frames = a.cpvv_frames;
        opts.mitsuba = a.mitsuba.as_ref().map(|d| {
            if loaded.len() > 1 || !d.join("summary.json").exists() && d.join(&scene.name).is_dir()
            {
                d.join(&scene.name)
            } else {
                d.clone()
            }
        });
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}")
                .expect("template"),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        let name = scene.name.clone();
        let result = run(scene, &opts, &|step| {
            bar.set_message(format!("{name}: {step}"))
        });
        bar.finish_and_clear();
        let (rep, index) = result.map_err(|e| match e {
            catoptric::report::ReportError::Tessellate(t) => input(t.into()),
            catoptric::report::ReportError::Mitsuba(m) => input(m.into()),
            catoptric::report::ReportError::OverBudget(m) => input(m.into()),
            other => Err(other.into()),
        })?;
        print!("{}", summary(&rep, &index));
    }
    Ok(())
}

fn sweep(a: SweepArgs) -> Result<(), Result<InputError, anyhow::Error>> {
    use catoptric::forward::Occlusion;
    use catoptric::report::sweep::{merge, run_sweep, write_summary, SweepSpec};
    let input = |e: anyhow::Error| Ok(InputError(e));
    let scene = load_scene(&a.scene).map_err(|e| input(e.into()))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scene.name).join("sweep"));
    let rows = if a.merge {
        merge(&out).map_err(|e| match e {
            catoptric::report::sweep::SweepError::Shards { .. } => input(e.into()),
            other => Err(other.into()),
        })?
    } else {
        if a.tessellation.is_empty() || a.tessellation.contains(&0) || a.repeats == 0 {
            return Err(input(anyhow::anyhow!(
                "--tessellation needs positive levels and --repeats a positive count"
            )));
        }
        let spec = SweepSpec {
            tessellation: a.tessellation.clone(),
            cpvv_refresh: a
                .cpvv_refresh
                .iter()
                .map(|&k| (k > 0).then_some(k))
                .collect(),
            solvers: a.solver.iter().map(|&s| solver_of(s)).collect(),
            occlusions: a
                .occlusion
                .iter()
                .map(|&o| {
                    if o == OcclusionArg::Painter {
                        Occlusion::Painter
                    } else {
                        Occlusion::Exact
                    }
                })
                .collect(),
            frames: a.frames.unwrap_or(scene.frames.min(24)),
            repeats: a.repeats,
        };
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} configurations {msg}")
                .expect("template"),
        );
        let rows = run_sweep(&scene, &spec, &out, a.shard, a.resume, &|k, n, cfg| {
            bar.set_length(n as u64);
            bar.set_position(k as u64);
            bar.set_message(format!("level {} {:?}", cfg.tessellation, cfg.occlusion));
        })
        .map_err(|e| match e {
            catoptric::report::sweep::SweepError::Tessellate(t) => input(in_scene(&a.scene, t)),
            e @ (catoptric::report::sweep::SweepError::Csv { .. }
            | catoptric::report::sweep::SweepError::OverBudget(_)) => input(e.into()),
            other => Err(other.into()),
        })?;
        bar.finish_and_clear();
        rows
    };
    let html = write_summary(&scene, &rows, &out).map_err(|e| Err(e.into()))?;
    for r in &rows {
        println!(
            "config {:>3}  level {:>3}  cpvv {:>2}  {:<20} {:<7}  p95 {:>8.4} px  {:>8.2} ms",
            r.config,
            r.tessellation,
            r.cpvv_refresh,
            r.solver,
            r.occlusion,
            r.displacement_px_p95,
            r.frame_ms_median
        );
    }
    println!("{} rows → {}", rows.len(), html.display());
    Ok(())
}

fn load_scenes(
    paths: &[PathBuf],
    default: &[&str],
) -> Result<Vec<catoptric::scene::Scene>, Result<InputError, anyhow::Error>> {
    let paths: Vec<PathBuf> = if paths.is_empty() {
        default.iter().map(PathBuf::from).collect()
    } else {
        paths.to_vec()
    };
    paths
        .iter()
        .map(|p| load_scene(p).map_err(|e| Ok(InputError(e.into()))))
        .collect()
}

fn check_resolution(w: u32, h: u32) -> Result<(), Result<InputError, anyhow::Error>> {
    if w == 0 || h == 0 || (w as u64) * (h as u64) > catoptric::scene::MAX_PIXELS {
        return Err(Ok(InputError(anyhow::anyhow!(
            "--width × --height must be between 1 and {} pixels, got {w} × {h}",
            catoptric::scene::MAX_PIXELS
        ))));
    }
    Ok(())
}

fn bench_forward_cmd(
    scenes: &[PathBuf],
    (w, h): (u32, u32),
    vertices: &[usize],
    frames: usize,
    outputs: catoptric::frame::Outputs,
    json: bool,
) -> Result<(), Result<InputError, anyhow::Error>> {
    check_resolution(w, h)?;
    let scenes = load_scenes(
        scenes,
        &["scenes/toy_room.toml", "scenes/ancient_corridor.toml"],
    )?;
    for s in &scenes {
        let most = vertices
            .iter()
            .map(|&n| catoptric::bench::level_for_vertex_count(s, n).1)
            .max()
            .unwrap_or(0);
        let mut f = catoptric::limits::scene_footprint(
            s,
            w as u64 * h as u64,
            catoptric::limits::PixelCost::Frame,
            None,
            true,
        );
        f.vertices = most as u64;
        within_budget(f, format!("bench forward on {}", s.name))?;
    }
    let mut rows = Vec::new();
    for s in &scenes {
        for &n in vertices {
            for cpvv in [false, true] {
                eprint!("\r{} {n} vertices cpvv {cpvv}   ", s.name);
                let r = catoptric::bench::bench_forward(s, (w, h), n, cpvv, frames, outputs)
                    .map_err(|e| Ok(InputError(e.into())))?;
                rows.push(r);
            }
        }
    }
    eprint!("\r{:60}\r", "");
    if json {
        return print_json(&rows);
    }
    println!(
        "{:<18} {:>9} {:>7} {:>5} {:>6} {:>26} {:>26} {:>8}  stage medians ms",
        "scene", "px", "verts", "level", "cpvv", "reflection ms [95%]", "frame ms [95%]", "fps"
    );
    for r in rows {
        let stages: Vec<String> = catoptric::bench::FORWARD_STAGES
            .iter()
            .map(|name| format!("{name} {:.2}", r.stage_medians_ms[*name]))
            .collect();
        println!(
            "{:<18} {:>9} {:>7} {:>5} {:>6} {:>26} {:>26} {:>8.1}  {}",
            r.scene,
            format!("{}x{}", r.width, r.height),
            r.vertices,
            r.base_level,
            if r.cpvv { "on" } else { "off" },
            ms_interval(&r.reflection_update),
            ms_interval(&r.frame),
            r.fps_median,
            stages.join(", ")
        );
    }
    println!("paper (GTX 680): 61 fps at 7400 CPVVs (toy room), 203 fps at 7500 vertices (ancient), 49 fps (several objects)");
    Ok(())
}

fn bench_reference_cmd(
    scenes: &[PathBuf],
    w: u32,
    h: u32,
    repeats: usize,
    json: bool,
) -> Result<(), Result<InputError, anyhow::Error>> {
    check_resolution(w, h)?;
    let scenes = load_scenes(
        scenes,
        &[
            "scenes/toy_room.toml",
            "scenes/ancient_corridor.toml",
            "scenes/particles.toml",
        ],
    )?;
    for s in &scenes {
        within_budget(
            catoptric::limits::scene_footprint(
                s,
                w as u64 * h as u64,
                catoptric::limits::PixelCost::Frame,
                None,
                false,
            ),
            format!("bench reference on {}", s.name),
        )?;
    }
    let rows: Vec<_> = scenes
        .iter()
        .map(|s| catoptric::bench::bench_reference(s, w, h, repeats))
        .collect();
    if json {
        return print_json(&rows);
    }
    println!(
        "{:<18} {:>9} {:>9} {:>10} {:>26} {:>12}",
        "scene", "px", "triangles", "BVH ms", "trace ms [95%]", "Mrays/s"
    );
    for r in rows {
        println!(
            "{:<18} {:>9} {:>9} {:>10.2} {:>26} {:>12.2}",
            r.scene,
            format!("{}x{}", r.width, r.height),
            r.triangles,
            1e3 * r.bvh_build_s,
            ms_interval(&r.trace),
            r.rays_per_s_median / 1e6
        );
    }
    Ok(())
}

fn export_mitsuba(
    path: &std::path::Path,
    out: &std::path::Path,
    spp: u32,
) -> Result<(), Result<InputError, anyhow::Error>> {
    let scene = load_scene(path).map_err(|e| Ok(InputError(e.into())))?;
    within_budget(
        catoptric::limits::scene_footprint(
            &scene,
            0,
            catoptric::limits::PixelCost::Frame,
            None,
            false,
        ),
        format!("export mitsuba {}", path.display()),
    )?;
    let xml = catoptric::export::export_mitsuba(&scene, out, spp).map_err(|e| match e {
        catoptric::export::ExportError::Unsupported { .. } => Ok(InputError(e.into())),
        other => Err(other.into()),
    })?;
    eprintln!("Mitsuba scene → {}", xml.display());
    Ok(())
}

/// Prints rows as one pretty JSON array.
fn print_json<T: serde::Serialize + ?Sized>(
    rows: &T,
) -> Result<(), Result<InputError, anyhow::Error>> {
    println!(
        "{}",
        serde_json::to_string_pretty(rows).map_err(|e| Err(e.into()))?
    );
    Ok(())
}

/// `median [low, high]` of a timing, in milliseconds.
fn ms_interval(t: &catoptric::compare::Timing) -> String {
    format!(
        "{:.2} [{:.2}, {:.2}]",
        1e3 * t.median_s,
        1e3 * t.ci95_low_s,
        1e3 * t.ci95_high_s
    )
}

fn stability(out: &std::path::Path, json: bool) -> Result<(), Result<InputError, anyhow::Error>> {
    let results = catoptric::stability::run();
    let summaries = &results.summaries;
    let page = catoptric::report::stability_page::write(out, &results)
        .with_context(|| format!("cannot write {}", out.display()))
        .map_err(Err)?;
    if json {
        return print_json(&results);
    }
    println!(
        "{:<52} {:<22} {:<7} {:>10} {:>10} {:>14}",
        "family", "solver", "prec", "max err", "max res", "first failure"
    );
    for s in summaries {
        println!(
            "{:<52} {:<22} {:<7} {:>10.1e} {:>10.1e} {:>14}",
            s.family,
            s.solver,
            s.precision,
            s.max_error,
            s.max_residual_rad,
            s.first_failure
                .map_or("—".to_string(), |v| format!("{v:.0e}"))
        );
    }
    println!("stability page → {}", page.display());
    Ok(())
}

/// Loads a scene and prints its warnings (doubtful but accepted input, e.g. an unreadable
/// `mtllib`) to stderr, as every command that loads a scene does.
fn load_scene(path: &std::path::Path) -> Result<catoptric::scene::Scene, catoptric::SceneError> {
    let scene = catoptric::scene::Scene::load(path)?;
    for w in &scene.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(scene)
}

/// A scene's error that names no file (a vertex cap, …), prefixed with the scene file.
fn in_scene(path: &std::path::Path, e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{}: {e}", path.display())
}
