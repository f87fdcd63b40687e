//! `sweep`: the sweep table, in one process or as a Slurm job array.

use super::args::*;
use super::*;
use std::path::Path;

pub fn sweep(a: SweepArgs) -> CmdResult {
    use catoptric::forward::Occlusion;
    use catoptric::report::sweep::{merge, run_sweep, write_summary, SweepSpec};
    let input = CliError::Input;
    let scene = load_scene(&a.scene).map_err(|e| input(e.into()))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scene.name).join("sweep"));
    let rows = if a.merge {
        merge(&out).map_err(|e| match e {
            catoptric::report::sweep::SweepError::Shards { .. } => input(e.into()),
            other => CliError::Failure(other.into()),
        })?
    } else {
        if a.tessellation.is_empty() || a.tessellation.contains(&0) || a.repeats == 0 {
            return Err(input(anyhow::anyhow!(
                "--tessellation needs positive levels and --repeats a positive count"
            )));
        }
        let (device, note) = device_of(a.device)
            .resolve()
            .map_err(|e| CliError::Failure(e.into()))?;
        if let Some(note) = note {
            eprintln!("sweep: {note}");
        }
        let spec = SweepSpec {
            device,
            tessellation: a.tessellation.clone(),
            targets: a.targets.clone(),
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
        // The sweep's errors: bad input (exit 2) or a failure.
        let sorted = |e: catoptric::report::sweep::SweepError| match e {
            catoptric::report::sweep::SweepError::Tessellate(t) => input(in_scene(&a.scene, t)),
            catoptric::report::sweep::SweepError::Forward(
                catoptric::forward::ForwardError::Tessellate(t),
            ) => input(in_scene(&a.scene, t)),
            catoptric::report::sweep::SweepError::Forward(f) => forward_error(f),
            e @ (catoptric::report::sweep::SweepError::Csv { .. }
            | catoptric::report::sweep::SweepError::OverBudget(_)) => input(e.into()),
            other => CliError::Failure(other.into()),
        };
        if let Some(dir) = &a.slurm {
            return slurm_job(&a, dir, &out, &scene, &spec, sorted);
        }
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
        .map_err(sorted)?;
        bar.finish_and_clear();
        rows
    };
    let html = write_summary(&scene, &rows, &out).map_err(|e| CliError::Failure(e.into()))?;
    for r in &rows {
        println!(
            "config {:>3}  level {:>3}  {:<13} cpvv {:>2}  {:<20} {:<7}  p95 {:>8.4} px  {:>8.2} ms",
            r.config,
            r.tessellation,
            if r.target_px > 0.0 {
                format!("error {} px", r.target_px)
            } else {
                "distance".into()
            },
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

/// `sweep --slurm DIR`: the sweep checked as a run would check it, then written as a Slurm job.
fn slurm_job(
    a: &SweepArgs,
    dir: &Path,
    out: &Path,
    scene: &catoptric::scene::Scene,
    spec: &catoptric::report::sweep::SweepSpec,
    sorted: impl Fn(catoptric::report::sweep::SweepError) -> CliError,
) -> CmdResult {
    use clap::ValueEnum;
    catoptric::report::sweep::check(scene, spec).map_err(sorted)?;
    let configs = spec.configs().len();
    // Default: 4 tasks, or one per configuration where there are fewer.
    let tasks = a.tasks.unwrap_or(configs.clamp(1, 4));
    if tasks > configs {
        return Err(CliError::Input(anyhow::anyhow!(
            "--tasks {tasks}: the sweep has {configs} configurations; give at most {configs} tasks"
        )));
    }
    let name = |v: Option<clap::builder::PossibleValue>| v.map(|p| p.get_name().to_string());
    let list = |v: Vec<String>| v.join(",");
    let mut sweep_args = vec![
        "--tessellation".to_string(),
        list(a.tessellation.iter().map(u32::to_string).collect()),
        "--cpvv-refresh".into(),
        list(a.cpvv_refresh.iter().map(u32::to_string).collect()),
        "--solver".into(),
        list(
            a.solver
                .iter()
                .filter_map(|s| name(s.to_possible_value()))
                .collect(),
        ),
        "--occlusion".into(),
        list(
            a.occlusion
                .iter()
                .filter_map(|o| name(o.to_possible_value()))
                .collect(),
        ),
        "--repeats".into(),
        a.repeats.to_string(),
    ];
    if !a.targets.is_empty() {
        sweep_args.extend([
            "--targets".into(),
            list(a.targets.iter().map(f64::to_string).collect()),
        ]);
    }
    if let Some(f) = a.frames {
        sweep_args.extend(["--frames".into(), f.to_string()]);
    }
    // The device this machine resolved: every task runs on it, or fails saying why.
    sweep_args.extend([
        "--device".into(),
        match spec.device {
            catoptric::gpu::Device::Gpu => "gpu",
            _ => "cpu",
        }
        .into(),
    ]);
    let absolute = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let job = catoptric::report::slurm::SlurmJob {
        exe: std::env::current_exe()
            .context("the catoptric binary's path")
            .map_err(CliError::Failure)?,
        scene: absolute(&a.scene).map_err(CliError::Input)?,
        out: absolute(out).map_err(CliError::Input)?,
        sweep_args,
        tasks,
    };
    let submit = catoptric::report::slurm::write_job(dir, &job)
        .with_context(|| format!("cannot write the Slurm job into {}", dir.display()))
        .map_err(CliError::Failure)?;
    println!(
        "Slurm job: {tasks} array tasks over {configs} configurations into {}; submit with\n  bash {}",
        job.out.display(),
        submit.display()
    );
    Ok(())
}
