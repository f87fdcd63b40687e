//! `catoptric sweep`: one CSV row per configuration (tessellation level × rule (the distance
//! rule, then the error rule at each `--targets` value) × CPVV refresh × solver × occlusion) with error statistics against the reference and timings, plots, and a
//! Markdown/HTML summary. Rows are written atomically as they finish (`--resume` skips the rows
//! already in the file, so an interrupted sweep restarted with `--resume` ends with exactly the
//! rows of an uninterrupted one); `--shard I/N` runs every N-th configuration from the I-th, and
//! `merge` joins the shards' files.

use super::plots::{xy_plot, Series};
use crate::compare::{compare_frames, Stats, Timing};
use crate::files::write_atomically;
use crate::forward::{ForwardParams, ForwardRenderer, Occlusion};
use crate::frame::Frame;
use crate::reference::{render_reference, TraceParams};
use crate::reflect::Solver;
use crate::scene::Scene;
use plotters::style::RGBColor;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One configuration of a sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub index: usize,
    pub tessellation: u32,
    /// The error rule's target (px) from base level `tessellation`; `None`: the distance rule.
    pub target_px: Option<f64>,
    /// CPVV refresh period (frames); `None` = CPVV off, frame 0 only.
    pub cpvv_refresh: Option<u32>,
    pub solver: Solver,
    pub occlusion: Occlusion,
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    pub tessellation: Vec<u32>,
    /// Error-rule targets (px) measured beside the distance rule at each level.
    pub targets: Vec<f64>,
    pub cpvv_refresh: Vec<Option<u32>>,
    pub solvers: Vec<Solver>,
    pub occlusions: Vec<Occlusion>,
    /// Frames of the camera path for CPVV configurations.
    pub frames: u32,
    pub repeats: usize,
    /// Where the forward renderer's projection and visibility run (resolved: `Cpu` or `Gpu`;
    /// part of the definition, so that rows of the two are never merged into one sweep).
    pub device: crate::gpu::Device,
}

impl SweepSpec {
    /// A hash (FNV-1a, 64 bits, hex) of what the sweep's results depend on: the scene (name,
    /// camera, mirror, tessellation and CPVV settings, objects) and the configuration lists and
    /// frames (not the repeats, which only change timings).
    pub fn definition(&self, scene: &Scene) -> String {
        let text = format!(
            "{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{}|{:?}{}",
            scene.name,
            scene.camera,
            scene.mirror,
            scene.tessellation,
            scene.cpvv,
            scene
                .objects
                .iter()
                .map(|o| (&o.name, o.position))
                .collect::<Vec<_>>(),
            self.tessellation,
            self.cpvv_refresh,
            self.solvers.iter().map(|s| s.name()).collect::<Vec<_>>(),
            self.occlusions
                .iter()
                .map(|&o| occlusion_name(o))
                .collect::<Vec<_>>(),
            self.frames,
            self.targets,
            // The CPU's definitions are those of the sweeps before the GPU path.
            match self.device {
                crate::gpu::Device::Gpu => "|gpu",
                _ => "",
            }
        );
        let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        format!("{hash:016x}")
    }

    /// Every configuration, in a fixed order (the index is the row's identity).
    pub fn configs(&self) -> Vec<Config> {
        let mut out = Vec::new();
        let rules: Vec<Option<f64>> = std::iter::once(None)
            .chain(self.targets.iter().map(|&t| Some(t)))
            .collect();
        for &tessellation in &self.tessellation {
            for &target_px in &rules {
                for &cpvv_refresh in &self.cpvv_refresh {
                    for &solver in &self.solvers {
                        for &occlusion in &self.occlusions {
                            out.push(Config {
                                index: out.len(),
                                tessellation,
                                target_px,
                                cpvv_refresh,
                                solver,
                                occlusion,
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

/// One CSV row.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Row {
    pub config: usize,
    /// The sweep definition the row belongs to ([`SweepSpec::definition`]): resume and merge
    /// refuse rows of another.
    pub definition: String,
    /// How many configurations the whole sweep has (so that a merge can tell a complete shard
    /// from one that stopped early).
    pub configurations: usize,
    pub tessellation: u32,
    /// The error rule's target (px); 0 = the distance rule.
    pub target_px: f64,
    /// 0 = CPVV off.
    pub cpvv_refresh: u32,
    pub solver: String,
    pub occlusion: String,
    pub frames: u32,
    pub vertices: u64,
    pub displacement_px_mean: f64,
    pub displacement_px_p95: f64,
    pub displacement_px_p99: f64,
    pub displacement_px_max: f64,
    /// Worst frame's p95 (CPVV configurations).
    pub displacement_px_p95_worst_frame: f64,
    pub crack_fraction: f64,
    pub object_mismatch_fraction: f64,
    pub frame_ms_median: f64,
    pub frame_ms_ci95_low: f64,
    pub frame_ms_ci95_high: f64,
    pub reflection_ms_median: f64,
    pub project_ms_median: f64,
    /// "cpu" or "gpu" ([`SweepSpec::device`]).
    pub device: String,
}

/// Columns of a row that do not depend on timing (for determinism checks).
pub fn without_timings(r: &Row) -> Row {
    Row {
        frame_ms_median: 0.0,
        frame_ms_ci95_low: 0.0,
        frame_ms_ci95_high: 0.0,
        reflection_ms_median: 0.0,
        project_ms_median: 0.0,
        ..r.clone()
    }
}

/// Errors of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Tessellate(#[from] crate::tessellate::TessellateError),
    #[error(transparent)]
    Forward(#[from] crate::forward::ForwardError),
    #[error(transparent)]
    OverBudget(#[from] crate::limits::OverBudget),
    #[error("{path}: {message}")]
    Csv { path: String, message: String },
    /// `merge` found no shard files, or not all the shards of one split.
    #[error("{dir}: cannot merge: {message}")]
    Shards { dir: String, message: String },
    #[error("cannot write {path}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// Reads the rows of an existing sweep CSV (empty when the file does not exist).
pub fn read_rows(path: &Path) -> Result<Vec<Row>, SweepError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let err = |m: String| SweepError::Csv {
        path: path.display().to_string(),
        message: m,
    };
    let mut rd = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    rd.deserialize()
        .map(|r| r.map_err(|e| err(e.to_string())))
        .collect()
}

fn write_rows(path: &Path, rows: &[Row]) -> Result<(), SweepError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| SweepError::Csv {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    }
    let bytes = w.into_inner().map_err(|e| SweepError::Csv {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    write_atomically(path, &bytes).map_err(|e| SweepError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

/// The CSV file of a shard (`sweep.csv` when unsharded).
pub fn csv_path(out: &Path, shard: Option<(usize, usize)>) -> PathBuf {
    match shard {
        None => out.join("sweep.csv"),
        Some((i, n)) => out.join(format!("sweep.shard-{i}-of-{n}.csv")),
    }
}

/// The scene as configuration `cfg` renders it.
fn configured(scene: &Scene, cfg: &Config) -> Scene {
    let mut s = scene.with_base_level(cfg.tessellation);
    if let Some(t) = cfg.target_px {
        s = s.with_error_rule(t);
    }
    if let Some(k) = cfg.cpvv_refresh {
        s.cpvv.refresh_every = k;
    }
    s
}

/// What the sweep holds at its largest: a reference frame, a forward frame and the forward
/// renderer of its largest tessellation ([`crate::limits`]).
pub fn footprint(scene: &Scene, spec: &SweepSpec) -> crate::limits::Footprint {
    // Only the CPVV configurations render more than frame 0 (`measure`).
    let frames = match spec.cpvv_refresh.iter().any(Option::is_some) {
        true => 0..spec.frames.clamp(1, scene.frames.max(1)),
        false => 0..1,
    };
    let scenes: Vec<Scene> = spec
        .tessellation
        .iter()
        .flat_map(|&l| {
            let s = scene.with_base_level(l);
            let errors: Vec<Scene> = spec.targets.iter().map(|&t| s.with_error_rule(t)).collect();
            std::iter::once(s).chain(errors)
        })
        .collect();
    let held = |meshes: Vec<_>| {
        crate::limits::harness_footprint(scene, crate::limits::PixelCost::Sweep, meshes)
    };
    // What no view can make smaller: past the budget, refused without trial refinements.
    let floor = held(scenes.iter().map(crate::tessellate::mesh_floor).collect());
    if floor.bytes() > crate::limits::budget() {
        return floor;
    }
    held(
        scenes
            .iter()
            .map(|s| crate::limits::mesh_size(s, frames.clone()))
            .collect(),
    )
}

/// The occlusion mode's name in the CSV.
fn occlusion_name(o: Occlusion) -> &'static str {
    match o {
        Occlusion::Painter => "painter",
        Occlusion::Exact => "exact",
    }
}

/// Measures one configuration against the (cached) reference frames.
fn measure(
    scene: &Scene,
    cfg: &Config,
    (frames, repeats, device): (u32, usize, crate::gpu::Device),
    references: &mut BTreeMap<u32, Frame>,
) -> Result<Row, SweepError> {
    let s = configured(scene, cfg);
    let params = ForwardParams {
        solver: cfg.solver,
        occlusion: cfg.occlusion,
        cpvv: Some(cfg.cpvv_refresh.is_some()),
        device,
        ..Default::default()
    };
    let n = if cfg.cpvv_refresh.is_some() {
        frames.clamp(1, scene.frames)
    } else {
        1
    };
    let (mut total, mut refl, mut proj) = (Vec::new(), Vec::new(), Vec::new());
    let mut disp = Vec::new();
    let mut p95s = Vec::new();
    let (mut cracks, mut mismatch) = (0.0, 0.0);
    let mut vertices = 0;
    for rep in 0..repeats.max(1) {
        let mut r = ForwardRenderer::new(&s, params)?;
        for frame in 0..n {
            let f = r.render(frame);
            total.push(f.stats.forward().timings.total);
            refl.push(f.stats.forward().timings.reflection_update);
            proj.push(f.stats.forward().timings.project);
            if rep == 0 {
                vertices = f.stats.forward().counters.vertices;
                let reference = references
                    .entry(frame)
                    .or_insert_with(|| render_reference(scene, frame, &TraceParams::default()));
                let cam = scene.camera_at(frame);
                let (c, images) = compare_frames(&scene.mirror, &cam, &f, reference);
                disp.extend(
                    images
                        .displacement_px
                        .iter()
                        .copied()
                        .filter(|d| d.is_finite()),
                );
                p95s.push(c.displacement_px.p95);
                cracks += c.crack_fraction / n as f64;
                mismatch += c.object_mismatch_fraction / n as f64;
            }
        }
    }
    let d = Stats::of(&disp);
    let t = Timing::of(&total);
    Ok(Row {
        config: cfg.index,
        definition: String::new(),
        configurations: 0,
        tessellation: cfg.tessellation,
        target_px: cfg.target_px.unwrap_or(0.0),
        cpvv_refresh: cfg.cpvv_refresh.unwrap_or(0),
        solver: cfg.solver.name().into(),
        occlusion: occlusion_name(cfg.occlusion).into(),
        frames: n,
        vertices,
        displacement_px_mean: d.mean,
        displacement_px_p95: d.p95,
        displacement_px_p99: d.p99,
        displacement_px_max: d.max,
        displacement_px_p95_worst_frame: p95s.iter().copied().fold(0.0, f64::max),
        crack_fraction: cracks,
        object_mismatch_fraction: mismatch,
        frame_ms_median: 1e3 * t.median_s,
        frame_ms_ci95_low: 1e3 * t.ci95_low_s,
        frame_ms_ci95_high: 1e3 * t.ci95_high_s,
        reflection_ms_median: 1e3 * Timing::of(&refl).median_s,
        project_ms_median: 1e3 * Timing::of(&proj).median_s,
        device: match device {
            crate::gpu::Device::Gpu => "gpu".into(),
            _ => "cpu".into(),
        },
    })
}

/// Whether every configuration of the sweep can run: within the vertex cap and, the largest of
/// them, within the memory budget.
pub fn check(scene: &Scene, spec: &SweepSpec) -> Result<(), SweepError> {
    for cfg in &spec.configs() {
        crate::tessellate::check_vertex_cap(&configured(scene, cfg))?;
    }
    footprint(scene, spec).check(&format!("the sweep of {}", scene.name))?;
    Ok(())
}

/// Runs the sweep (or one shard), writing rows as they finish; `resume` keeps the rows already in
/// the file and skips their configurations. Returns all rows of the file.
pub fn run_sweep(
    scene: &Scene,
    spec: &SweepSpec,
    out: &Path,
    shard: Option<(usize, usize)>,
    resume: bool,
    progress: &dyn Fn(usize, usize, &Config),
) -> Result<Vec<Row>, SweepError> {
    // Every configuration is checked before anything is measured or written: a level the
    // vertex cap refuses fails here, not after the first rows replaced a complete file.
    check(scene, spec)?;
    let configs = spec.configs();
    let configurations = configs.len();
    let path = csv_path(out, shard);
    let mut rows = if resume {
        read_rows(&path)?
    } else {
        Vec::new()
    };
    // Resumed rows must be the rows of this sweep's definition: the same definition hash, and
    // an index that names the same configuration (levels, CPVV, solver, occlusion) as now.
    let definition = spec.definition(scene);
    if let Some(r) = rows.iter().find(|r| r.definition != definition) {
        return Err(SweepError::Csv {
            path: path.display().to_string(),
            message: format!(
                "row of configuration {} belongs to sweep definition {}, not this one ({definition}): resume with the scene and options of the run that wrote it, or write to another --out",
                r.config, r.definition
            ),
        });
    }
    for r in &rows {
        let same = configs
            .iter()
            .find(|c| c.index == r.config)
            .is_some_and(|c| {
                c.tessellation == r.tessellation
                    && c.target_px.unwrap_or(0.0) == r.target_px
                    && c.cpvv_refresh.unwrap_or(0) == r.cpvv_refresh
                    && c.solver.name() == r.solver
                    && occlusion_name(c.occlusion) == r.occlusion
            });
        if !same {
            return Err(SweepError::Csv {
                path: path.display().to_string(),
                message: format!(
                    "row of configuration {} (level {}, CPVV {}, {}, {}) is not this sweep's configuration {}: resume with the options of the run that wrote it, or write to another --out",
                    r.config, r.tessellation, r.cpvv_refresh, r.solver, r.occlusion, r.config
                ),
            });
        }
    }
    std::fs::create_dir_all(out).map_err(|e| SweepError::Io {
        path: out.display().to_string(),
        source: e,
    })?;
    let todo: Vec<Config> = configs
        .into_iter()
        .filter(|c| shard.is_none_or(|(i, n)| c.index % n == i))
        .filter(|c| !rows.iter().any(|r| r.config == c.index))
        .collect();
    let mut references = BTreeMap::new();
    for (k, cfg) in todo.iter().enumerate() {
        progress(k, todo.len(), cfg);
        let row = Row {
            definition: definition.clone(),
            configurations,
            ..measure(
                scene,
                cfg,
                (spec.frames, spec.repeats, spec.device),
                &mut references,
            )?
        };
        rows.push(row);
        rows.sort_by_key(|r| r.config);
        write_rows(&path, &rows)?;
    }
    Ok(rows)
}

/// Merges the shard files in `out` into `sweep.csv` (sorted, one row per configuration).
pub fn merge(out: &Path) -> Result<Vec<Row>, SweepError> {
    let mut rows: Vec<Row> = Vec::new();
    if !out.is_dir() {
        return Err(SweepError::Shards {
            dir: out.display().to_string(),
            message: "no such folder, so no shard files to merge".into(),
        });
    }
    let entries = std::fs::read_dir(out).map_err(|e| SweepError::Io {
        path: out.display().to_string(),
        source: e,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("sweep.shard-"))
        })
        .collect();
    files.sort();
    // sweep.shard-I-of-N.csv: every I of one N, or nothing is merged (and sweep.csv is left as
    // it was).
    let refuse = |message: String| SweepError::Shards {
        dir: out.display().to_string(),
        message,
    };
    let mut split: Option<usize> = None;
    let mut seen = Vec::new();
    for f in &files {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
        let parsed = name.as_deref().and_then(|n| {
            let (i, n) = n
                .strip_prefix("sweep.shard-")?
                .strip_suffix(".csv")?
                .split_once("-of-")?;
            Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?))
        });
        let Some((i, n)) = parsed.filter(|&(i, n)| i < n) else {
            return Err(refuse(format!(
                "{} is not a shard file sweep.shard-I-of-N.csv",
                f.display()
            )));
        };
        if split.is_some_and(|m| m != n) {
            return Err(refuse(format!(
                "shards of different splits ({} and {n}) in one folder",
                split.unwrap_or(n)
            )));
        }
        split = Some(n);
        seen.push(i);
    }
    let Some(n) = split else {
        return Err(refuse(
            "no shard files (sweep.shard-I-of-N.csv, written by --shard I/N)".into(),
        ));
    };
    let missing: Vec<String> = (0..n)
        .filter(|i| !seen.contains(i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(refuse(format!(
            "shards {} are missing (run them with --shard)",
            missing.join(", ")
        )));
    }
    for f in files {
        for r in read_rows(&f)? {
            // Every shard of one sweep carries its definition's hash.
            if let Some(q) = rows.first().filter(|q| q.definition != r.definition) {
                return Err(refuse(format!(
                    "{} belongs to sweep definition {}, the other shards to {}: shards of different sweeps",
                    f.display(),
                    r.definition,
                    q.definition
                )));
            }
            if !rows.iter().any(|q| q.config == r.config) {
                rows.push(r);
            }
        }
    }
    // Every configuration of the sweep, or the shards that stopped early are named.
    let total = rows.first().map_or(0, |r| r.configurations);
    let incomplete: Vec<String> = (0..n)
        .filter_map(|i| {
            let want = (i..total).step_by(n).count();
            let have = rows.iter().filter(|r| r.config % n == i).count();
            (have < want).then(|| format!("{i}/{n} ({have} of {want} configurations)"))
        })
        .collect();
    if !incomplete.is_empty() {
        return Err(refuse(format!(
            "shards {} are incomplete (run them again with --shard I/N --resume)",
            incomplete.join(", ")
        )));
    }
    rows.sort_by_key(|r| r.config);
    write_rows(&out.join("sweep.csv"), &rows)?;
    Ok(rows)
}

/// Plots and the Markdown/HTML summary of a sweep's rows.
pub fn write_summary(scene: &Scene, rows: &[Row], out: &Path) -> Result<PathBuf, SweepError> {
    let io = |path: &Path, e: std::io::Error| SweepError::Io {
        path: path.display().to_string(),
        source: e,
    };
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    // Group by everything but the tessellation level.
    let mut groups: BTreeMap<(u64, u32, String, String), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        groups
            .entry((
                r.target_px.to_bits(),
                r.cpvv_refresh,
                r.solver.clone(),
                r.occlusion.clone(),
            ))
            .or_default()
            .push(r);
    }
    let names: Vec<String> = groups
        .keys()
        .map(|(t, k, s, o)| {
            let t = f64::from_bits(*t);
            format!(
                "{}{s}, {o}, {}",
                if t > 0.0 {
                    format!("error rule {t} px, ")
                } else {
                    String::new()
                },
                if *k == 0 {
                    "CPVV off".to_string()
                } else {
                    format!("CPVV /{k}")
                }
            )
        })
        .collect();
    let series = |f: &dyn Fn(&Row) -> (f64, f64)| -> Vec<Series> {
        groups
            .values()
            .zip(&names)
            .enumerate()
            .map(|(i, (rs, name))| Series {
                name,
                points: rs.iter().map(|r| f(r)).collect(),
                color: colors[i % colors.len()],
                line: true,
                labels: &[],
            })
            .collect()
    };
    let plot =
        |file: &str, title: &str, x: &str, y: &str, s: Vec<Series>| -> Result<(), SweepError> {
            let p = out.join(file);
            super::write::plot_atomically(&p, |tmp| xy_plot(tmp, title, x, y, &s, true))
                .map_err(|e| io(&p, e))
        };
    plot(
        "sweep_tessellation.png",
        "p95 displacement vs tessellation",
        "base tessellation level",
        "p95 displacement (px)",
        series(&|r| (r.tessellation as f64, r.displacement_px_p95)),
    )?;
    plot(
        "sweep_pareto.png",
        "p95 displacement vs frame time",
        "frame time (ms, median)",
        "p95 displacement (px)",
        series(&|r| (r.frame_ms_median, r.displacement_px_p95)),
    )?;
    let mut md = format!(
        "# catoptric sweep — {}\n\n{} configurations. Error statistics pool every pixel of every frame measured; timings are medians (95 % interval) over the repeats.\n\n| config | tessellation | rule | CPVV | solver | occlusion | frames | vertices | mean (px) | p95 (px) | p99 (px) | max (px) | cracks | frame (ms) | reflection (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        scene.name,
        rows.len()
    );
    for r in rows {
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2} % | {:.2} [{:.2}, {:.2}] | {:.2} |\n",
            r.config,
            r.tessellation,
            if r.target_px > 0.0 { format!("error {} px", r.target_px) } else { "distance".to_string() },
            if r.cpvv_refresh == 0 { "off".to_string() } else { format!("every {}", r.cpvv_refresh) },
            r.solver,
            r.occlusion,
            r.frames,
            r.vertices,
            r.displacement_px_mean,
            r.displacement_px_p95,
            r.displacement_px_p99,
            r.displacement_px_max,
            100.0 * r.crack_fraction,
            r.frame_ms_median,
            r.frame_ms_ci95_low,
            r.frame_ms_ci95_high,
            r.reflection_ms_median
        );
    }
    md += "\n![tessellation](sweep_tessellation.png)\n\n![pareto](sweep_pareto.png)\n";
    let mdp = out.join("sweep.md");
    write_atomically(&mdp, md.as_bytes()).map_err(|e| io(&mdp, e))?;
    let mut html = format!("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>catoptric sweep — {}</title><style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}img{{max-width:100%}}</style></head><body>\n<h1>catoptric sweep — {}</h1>\n<table>\n", scene.name, scene.name);
    for (i, line) in md.lines().filter(|l| l.starts_with('|')).enumerate() {
        if i == 1 {
            continue;
        }
        let tag = if i == 0 { "th" } else { "td" };
        html += "<tr>";
        for c in line.trim_matches('|').split('|') {
            html += &format!("<{tag}>{}</{tag}>", c.trim());
        }
        html += "</tr>\n";
    }
    html += "</table>\n<p><img src=\"sweep_tessellation.png\" alt=\"tessellation\"></p>\n<p><img src=\"sweep_pareto.png\" alt=\"pareto\"></p>\n</body></html>\n";
    let hp = out.join("sweep.html");
    write_atomically(&hp, html.as_bytes()).map_err(|e| io(&hp, e))?;
    Ok(hp)
}
