//! `bench solvers`, `bench forward` and `bench reference`.

use super::*;
use catoptric::bench::bench_solvers;

pub fn bench_solvers_cmd(
    json: bool,
    points: usize,
    repeats: usize,
    seed: u64,
    only: &str,
    device: catoptric::gpu::Device,
) -> CmdResult {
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
    let mut rows = bench_solvers(points, repeats, seed, only, &|msg| {
        bar.inc(1);
        bar.set_message(msg.to_string());
    });
    bar.finish_and_clear();
    // The GPU is probed only when a GPU row is asked for.
    let (device, note) = match catoptric::bench::gpu_rows_wanted(only) {
        true => device.resolve().map_err(|e| CliError::Failure(e.into()))?,
        false => (catoptric::gpu::Device::Cpu, None),
    };
    if let Some(note) = note {
        eprintln!("bench solvers: no GPU rows ({note})");
    }
    if device == catoptric::gpu::Device::Gpu {
        let ctx = catoptric::gpu::context().map_err(|e| CliError::Failure(e.into()))?;
        eprintln!("bench solvers: GPU rows on {}", ctx.adapter_name());
        rows.extend(
            catoptric::bench::bench_solvers_gpu(points, repeats, seed, only)
                .map_err(|e| CliError::Failure(e.into()))?,
        );
    }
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

pub fn check_resolution(w: u32, h: u32) -> CmdResult {
    if w == 0 || h == 0 || (w as u64) * (h as u64) > catoptric::scene::MAX_PIXELS {
        return Err(CliError::Input(anyhow::anyhow!(
            "--width × --height must be between 1 and {} pixels, got {w} × {h}",
            catoptric::scene::MAX_PIXELS
        )));
    }
    Ok(())
}

pub fn bench_forward_cmd(
    scenes: &[PathBuf],
    (w, h): (u32, u32),
    settings: &[catoptric::bench::ForwardSetting],
    frames: usize,
    outputs: catoptric::frame::Outputs,
    device: catoptric::gpu::Device,
    json: bool,
) -> CmdResult {
    check_resolution(w, h)?;
    let (device, note) = device.resolve().map_err(|e| CliError::Failure(e.into()))?;
    if let Some(note) = note {
        eprintln!("bench forward: {note}");
    }
    let scenes = load_scenes(
        scenes,
        &["scenes/toy_room.toml", "scenes/ancient_corridor.toml"],
    )?;
    for s in &scenes {
        let meshes = settings
            .iter()
            .map(|t| catoptric::limits::mesh_size(&t.apply(s), 0..s.frames.max(1)));
        let mut f = catoptric::limits::scene_footprint(
            s,
            w as u64 * h as u64,
            catoptric::limits::PixelCost::Frame,
            meshes,
            (
                if outputs == catoptric::frame::Outputs::Rgb {
                    catoptric::limits::FORWARD_RGB
                } else {
                    catoptric::limits::FORWARD
                },
                s.effects().shadows,
            ),
        );
        f.fixed_bytes = catoptric::limits::FORWARD_FIXED_BYTES;
        within_budget(f, format!("bench forward on {}", s.name))?;
    }
    let mut rows = Vec::new();
    for s in &scenes {
        for &setting in settings {
            for cpvv in [false, true] {
                eprint!("\r{} {setting:?} cpvv {cpvv}   ", s.name);
                let r = catoptric::bench::bench_forward(
                    s,
                    (w, h),
                    setting,
                    cpvv,
                    frames,
                    outputs,
                    device,
                )
                .map_err(forward_error)?;
                rows.push(r);
            }
        }
    }
    eprint!("\r{:60}\r", "");
    if json {
        return print_json(&rows);
    }
    if let Some(r) = rows.first() {
        println!("projection on {}", r.device);
    }
    println!(
        "{:<18} {:>9} {:>7} {:>5} {:>11} {:>6} {:>26} {:>26} {:>8}  stage medians ms",
        "scene",
        "px",
        "verts",
        "level",
        "rule",
        "cpvv",
        "reflection ms [95%]",
        "frame ms [95%]",
        "fps"
    );
    for r in rows {
        let stages: Vec<String> = catoptric::bench::FORWARD_STAGES
            .iter()
            .map(|name| format!("{name} {:.2}", r.stage_medians_ms[*name]))
            .collect();
        println!(
            "{:<18} {:>9} {:>7} {:>5} {:>11} {:>6} {:>26} {:>26} {:>8.1}  {}",
            r.scene,
            format!("{}x{}", r.width, r.height),
            r.vertices,
            r.base_level,
            r.target_px
                .map_or("distance".into(), |t| format!("error {t}")),
            if r.cpvv { "on" } else { "off" },
            ms_interval(&r.reflection_update),
            ms_interval(&r.frame),
            r.fps_median,
            stages.join(", ")
        );
        if let Some([submissions, up, back]) = r.gpu_traffic {
            // The GPU's own pass times, where the adapter has timestamp queries.
            let passes: Vec<String> = [
                "project_gpu",
                "direct_visibility_gpu",
                "reflected_visibility_gpu",
            ]
            .iter()
            .filter_map(|k| Some(format!("{k} {:.3}", r.stage_medians_ms.get(*k)?)))
            .collect();
            println!(
                "{:<18} GPU per frame (median): {submissions} submissions, {:.1} KiB uploaded, {:.1} KiB read back; pass ms: {}",
                "",
                up as f64 / 1024.0,
                back as f64 / 1024.0,
                if passes.is_empty() { "no timestamps".into() } else { passes.join(", ") }
            );
        }
    }
    println!("paper (GTX 680): 61 fps at 7400 CPVVs (toy room), 203 fps at 7500 vertices (ancient), 49 fps (several objects)");
    Ok(())
}

pub fn bench_reference_cmd(
    scenes: &[PathBuf],
    w: u32,
    h: u32,
    repeats: usize,
    json: bool,
) -> CmdResult {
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
                [],
                (catoptric::limits::MESH_ONLY, true),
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
        "{:<18} {:>9} {:>9} {:>10} {:>12} {:>26} {:>26} {:>12}",
        "scene",
        "px",
        "triangles",
        "BVH ms",
        "update ms",
        "trace ms [95%]",
        "frame ms [95%]",
        "Mrays/s"
    );
    for r in rows {
        println!(
            "{:<18} {:>9} {:>9} {:>10.2} {:>12.2} {:>26} {:>26} {:>12.2}",
            r.scene,
            format!("{}x{}", r.width, r.height),
            r.triangles,
            1e3 * r.bvh_build_s,
            1e3 * r.bvh_update.median_s,
            ms_interval(&r.trace),
            ms_interval(&r.frame),
            r.rays_per_s_median / 1e6
        );
    }
    Ok(())
}
