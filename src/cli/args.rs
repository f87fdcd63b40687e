//! The command line's arguments (clap): subcommands, their options, and the value parsers that
//! check ranges before any work.

use catoptric::{Face, Precision, Solver};
use clap::{Subcommand, ValueEnum};
use std::path::PathBuf;

/// The most timed repeats (or timed frames) a benchmark, report or sweep accepts.
pub const MAX_REPEATS: u64 = 1000;

#[derive(Subcommand)]
pub enum Command {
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
    /// The forward renderer live in a window, with the error overlay of the current view on
    /// demand. Keys: W A S D Q Z fly, drag orbit, right drag pan, wheel zoom, P play, C CPVV,
    /// [ ] CPVV refresh, + - level, T rule, O occlusion, K solver, F precision, E error
    /// overlay, R forward/reference/difference, H help, F12 save the frame, Escape quit.
    View(ViewArgs),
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
pub enum ExportWhat {
    /// Mitsuba 3: scene.xml, PLY meshes, EXR textures of frame 0 (the unlit view, or with
    /// --lit the scene's lights; see scripts/mitsuba_check.py).
    Mitsuba {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Samples per pixel written into the sensor.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// The lit view: diffuse surfaces with the scene's point and directional lights
        /// (evaluated by the check's own pixel-centre integrator, not Mitsuba's path tracer).
        #[arg(long)]
        lit: bool,
    },
}

#[derive(Subcommand)]
pub enum BenchWhat {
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
        /// Error-rule targets (px, 0.01 to 100) timed beside them, each from the scene's own
        /// base level (default: none).
        #[arg(long, value_delimiter = ',', value_parser = parse_target_px)]
        targets: Vec<f64>,
        /// Base levels timed beside them with the scene's own rule, as `render --base-level`
        /// and the viewer use them (1 to 4096; default: none).
        #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
        levels: Vec<u32>,
        /// Timed frames per measurement.
        #[arg(long, default_value_t = 12, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
        frames: usize,
        /// Per-pixel outputs each frame computes.
        #[arg(long, value_enum, default_value_t = OutputsArg::Rgb)]
        outputs: OutputsArg,
        /// Where the projection stage runs (auto: the GPU when an adapter exists).
        #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
        device: DeviceArg,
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
        /// Also the GPU kernel's rows (f32 and refined; auto: when an adapter exists). `cpu`:
        /// the CPU solvers only; `gpu`: an error without an adapter.
        #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
        device: DeviceArg,
    },
}

#[derive(clap::Args)]
pub struct ReportArgs {
    /// Scene files (default: scenes/toy_room.toml).
    pub scenes: Vec<PathBuf>,
    /// Output directory; each scene's report goes to OUT/<scene>/.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// Timed repeats per setting (median and 95 % interval).
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
    pub repeats: usize,
    /// Base tessellation levels of the sweep (1 to 4096); those whose mesh would pass the vertex
    /// cap or the memory budget are left out, and the report says so.
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32,64", value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    pub levels: Vec<u32>,
    /// The error rule's target_px values measured beside the sweep (0.01 to 100 px), from each
    /// of --error-levels.
    #[arg(long, value_delimiter = ',', default_value = "0.5,0.25,0.1", value_parser = parse_target_px)]
    pub targets: Vec<f64>,
    /// Base levels the error rule starts from (1 to 4096; default: the scene's own and, where
    /// lower, the coarsest of --levels).
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    pub error_levels: Option<Vec<u32>>,
    /// Reference samples per pixel for the image.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub spp: u32,
    /// Frames of the camera path in the CPVV study (default: the scene's, at most 24).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_REPEATS as i64))]
    pub cpvv_frames: Option<u32>,
    /// Frames of the camera path that the headline follows, from frame 0 (default: the whole
    /// path; frames 1 … N−1 are timed, each once).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_REPEATS as i64))]
    pub path_frames: Option<u32>,
    /// Include the Mitsuba 3 cross-check from DIR/summary.json (scripts/mitsuba_check.py's
    /// output; default: OUT/<scene>/mitsuba/ when it exists). With several scenes, DIR/<scene>/.
    #[arg(long)]
    pub mitsuba: Option<PathBuf>,
    /// GPU rows in the accuracy-vs-time table (auto: when a Vulkan adapter exists; cpu: none).
    #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
    pub device: DeviceArg,
}

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Base tessellation levels (1 to 4096).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16", value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    pub tessellation: Vec<u32>,
    /// Error-rule targets in px (0.01 to 100), each measured from every base level beside the
    /// distance rule (default: none).
    #[arg(long, value_delimiter = ',', value_parser = parse_target_px)]
    pub targets: Vec<f64>,
    /// CPVV refresh periods in frames (0 = CPVV off: frame 0, full projection).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub cpvv_refresh: Vec<u32>,
    /// Solvers.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "fast")]
    pub solver: Vec<SolverArg>,
    /// Occlusion modes.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "exact")]
    pub occlusion: Vec<OcclusionArg>,
    /// Frames of the camera path for CPVV configurations (default: the scene's, at most 24).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_REPEATS as i64))]
    pub frames: Option<u32>,
    /// Timed repeats per configuration.
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
    pub repeats: usize,
    /// Output directory (default: reports/<scene>/sweep).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the forward renderer's projection and visibility run (auto: the GPU when a
    /// Vulkan adapter exists). Part of the sweep's definition.
    #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
    pub device: DeviceArg,
    /// Keep the rows already written and run only the missing configurations.
    #[arg(long)]
    pub resume: bool,
    /// Run one slice I/N of the configurations (I from 0).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Merge the shard files of OUT into sweep.csv (runs nothing).
    #[arg(long, conflicts_with_all = ["shard", "resume"])]
    pub merge: bool,
    /// Write a Slurm job into DIR instead of running: an array of --tasks shard tasks into OUT
    /// and a merge job after them (submit with `bash DIR/submit.sh`).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["shard", "resume", "merge"])]
    pub slurm: Option<PathBuf>,
    /// Array tasks of the --slurm job (default: 4, or the number of configurations if fewer;
    /// at most the number of configurations).
    #[arg(long, requires = "slurm", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_REPEATS))]
    pub tasks: Option<usize>,
}

pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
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
pub struct RenderArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    #[arg(long, value_enum, default_value_t = MethodArg::Forward)]
    pub method: MethodArg,
    /// Frames to render: N, or A..B (B excluded). Default: every frame of the scene.
    #[arg(long, value_parser = parse_frames)]
    pub frames: Option<(u32, u32)>,
    /// Reference: stratified samples per pixel for the image (default 1).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Reference: jitter each stratum's sample with this seed (default: strata centres).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Forward: CPVV on or off (default: as the scene says).
    #[arg(long, value_enum)]
    pub cpvv: Option<OnOff>,
    /// Forward: occlusion inside the reflection (default exact).
    #[arg(long, value_enum)]
    pub occlusion: Option<OcclusionArg>,
    /// Forward: the reflection-point solver (default fast).
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// Forward: solver arithmetic (default f64). f32 re-solves in f64 every vertex whose
    /// predicted image error exceeds 0.025 px (counted as vertices_f64_fallback in frame.json).
    #[arg(long, value_enum)]
    pub precision: Option<PrecisionArg>,
    /// Forward: where the projection runs (default auto: the GPU when a Vulkan adapter exists,
    /// else the CPU, saying so). On the GPU, f64 is the f32 kernel refined in double-f32.
    #[arg(long, value_enum)]
    pub device: Option<DeviceArg>,
    /// Forward: per-pixel outputs (default all). `rgb` is the real-time pass (f32 shading;
    /// writes rgb.png, rgb.exr and frame.json only).
    #[arg(long, value_enum)]
    pub outputs: Option<OutputsArg>,
    /// Output directory (default: reports/<scene>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Render as if the scene had no lights (albedo only): the colour that
    /// `catoptric export mitsuba` gives Mitsuba.
    #[arg(long)]
    pub unlit: bool,
    /// Forward: the tessellation's base level instead of the scene's (1 to 4096; max_level
    /// raised to at least twice it).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=catoptric::tessellate::MAX_LEVEL as i64))]
    pub base_level: Option<u32>,
    /// Forward: the tessellation rule instead of the scene's.
    #[arg(long, value_enum)]
    pub rule: Option<RuleArg>,
    /// Render from the camera recorded in a `frame.json` (a `render`'s, or the viewer's F12),
    /// its size included, instead of the scene's camera and path.
    #[arg(long, value_name = "FRAME.json")]
    pub camera_from: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum MethodArg {
    Forward,
    Reference,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// Which per-pixel outputs a forward frame computes.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum OutputsArg {
    /// RGB only, shaded in f32: the real-time path.
    Rgb,
    /// RGB and every attribute (mask, object id, P, R, predicted error), in f64: the analysis
    /// path.
    All,
}

impl OutputsArg {
    pub fn outputs(self) -> catoptric::frame::Outputs {
        match self {
            Self::Rgb => catoptric::frame::Outputs::Rgb,
            Self::All => catoptric::frame::Outputs::All,
        }
    }
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum OcclusionArg {
    Painter,
    Exact,
}

pub fn parse_frames(s: &str) -> Result<(u32, u32), String> {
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
pub struct ProjectArgs {
    /// Mirror coefficients A,B,C of x² + y² + A z² + B z − C = 0.
    #[arg(long, value_name = "A,B,C", value_parser = parse_triple, allow_hyphen_values = true)]
    pub quadric: [f64; 3],
    /// Mirror extent: heights in the mirror frame (required for unbounded quadrics).
    #[arg(long, value_name = "ZMIN,ZMAX", value_parser = parse_pair, allow_hyphen_values = true)]
    pub z_range: Option<[f64; 2]>,
    /// Reflective face: positive = the face ∇F points out of (σ = +1).
    #[arg(long, value_enum, default_value_t = FaceArg::Positive)]
    pub face: FaceArg,
    /// Camera centre (mirror frame).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_triple, allow_hyphen_values = true)]
    pub eye: [f64; 3],
    /// Input CSV with a header containing x,y,z.
    #[arg(long, value_name = "IN.csv")]
    pub points: PathBuf,
    /// Output CSV.
    #[arg(long, value_name = "OUT.csv")]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value_t = SolverArg::QuadricIntersection)]
    pub solver: SolverArg,
    #[arg(long, value_enum, default_value_t = PrecisionArg::F64)]
    pub precision: PrecisionArg,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum FaceArg {
    Positive,
    Negative,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SolverArg {
    QuadricIntersection,
    Polynomial,
    Reference,
    Fast,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum RuleArg {
    Distance,
    Error,
}

/// Where a command computes: `auto` = the GPU when a Vulkan adapter exists, else the CPU.
#[derive(Clone, Copy, ValueEnum, Default)]
pub enum DeviceArg {
    Cpu,
    Gpu,
    #[default]
    Auto,
}

pub fn device_of(d: DeviceArg) -> catoptric::gpu::Device {
    match d {
        DeviceArg::Cpu => catoptric::gpu::Device::Cpu,
        DeviceArg::Gpu => catoptric::gpu::Device::Gpu,
        DeviceArg::Auto => catoptric::gpu::Device::Auto,
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum PrecisionArg {
    F64,
    F32,
}

pub fn face_of(f: FaceArg) -> Face {
    match f {
        FaceArg::Positive => Face::Positive,
        FaceArg::Negative => Face::Negative,
    }
}

pub fn precision_of(p: PrecisionArg) -> Precision {
    match p {
        PrecisionArg::F64 => Precision::F64,
        PrecisionArg::F32 => Precision::F32,
    }
}

pub fn solver_of(s: SolverArg) -> Solver {
    match s {
        SolverArg::QuadricIntersection => Solver::QuadricIntersection,
        SolverArg::Polynomial => Solver::Polynomial,
        SolverArg::Reference => Solver::Reference,
        SolverArg::Fast => Solver::Fast,
    }
}

pub fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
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

pub fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    parse_numbers::<3>(s)
}

pub fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    parse_numbers::<2>(s)
}

pub fn parse_gib(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("not a number: {s}"))?;
    if !(v > 0.0 && v <= 1e6) {
        return Err(format!("must be above 0 and at most 1000000 GiB, got {s}"));
    }
    Ok(v)
}

/// A `--targets` value: an error-rule target in pixels.
fn parse_target_px(v: &str) -> Result<f64, String> {
    let x: f64 = v.parse().map_err(|_| format!("not a number: {v:?}"))?;
    let min = catoptric::scene::params::MIN_TARGET_PX;
    if x.is_finite() && (min..=100.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("must be between {min} and 100 (px), got {v}"))
    }
}

#[derive(clap::Args)]
pub struct ViewArgs {
    /// Scene file (TOML; default scenes/toy_room.toml).
    pub scene: Option<PathBuf>,
    /// Window size (default: the scene's camera resolution).
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Where the projection and visibility run (auto: the GPU when a hardware adapter exists).
    #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
    pub device: DeviceArg,
    /// Timed inputs, one per line: `TICK drag DX DY | pan DX DY | zoom STEPS | key NAME |
    /// wait-overlay` (TICK: the viewer frame it applies before).
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Write the last displayed image here (PNG) when the viewer stops.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Stop after N viewer frames (and after the script's last event).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub exit_after: Option<u64>,
    /// No window: run the script and write the screenshot (tests, demos, no display).
    #[arg(long)]
    pub headless: bool,
    /// Where F12 writes its frames (OUT/view/frame_NNNN/; default reports/<scene>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `bench forward`'s settings in the order they are timed: vertex counts, base levels, error-rule
/// targets.
pub fn forward_settings(
    vertices: &[usize],
    levels: &[u32],
    targets: &[f64],
) -> Vec<catoptric::bench::ForwardSetting> {
    use catoptric::bench::ForwardSetting;
    let v = vertices.iter().map(|&n| ForwardSetting::Vertices(n));
    let l = levels.iter().map(|&l| ForwardSetting::Level(l));
    let t = targets.iter().map(|&t| ForwardSetting::ErrorRule(t));
    v.chain(l).chain(t).collect()
}
