//! `view`: the interactive viewer (or its headless run).

use super::args::*;
use super::*;

pub fn view(a: ViewArgs) -> CmdResult {
    use catoptric::viewer::{script, window, Viewer};
    let input = CliError::Input;
    let path = a
        .scene
        .clone()
        .unwrap_or_else(|| PathBuf::from("scenes/toy_room.toml"));
    let scene = load_scene(&path).map_err(|e| input(e.into()))?;
    let (w, h) = (
        a.width.unwrap_or(scene.camera.width),
        a.height.unwrap_or(scene.camera.height),
    );
    super::bench::check_resolution(w, h)?;
    let script = match &a.script {
        Some(p) => {
            let bad = |m: String| input(anyhow::anyhow!("{}: {m}", p.display()));
            let len = std::fs::metadata(p)
                .map_err(|e| bad(format!("cannot read: {e}")))?
                .len();
            if len > 16 << 20 {
                return Err(bad(format!("{len} bytes: a script is at most 16 MiB")));
            }
            let text = std::fs::read_to_string(p).map_err(|e| bad(format!("cannot read: {e}")))?;
            script::parse(&text).map_err(|e| bad(e.to_string()))?
        }
        None => Vec::new(),
    };
    within_budget(
        Viewer::footprint(&scene, w as u64 * h as u64),
        format!("view {}", path.display()),
    )?;
    let (device, note) = device_of(a.device)
        .resolve()
        .map_err(|e| CliError::Failure(e.into()))?;
    if let Some(note) = note {
        eprintln!("view: {note}");
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scene.name));
    let mut viewer = Viewer::new(&scene, (w, h), device, out).map_err(forward_error)?;
    let opts = window::RunOptions {
        script,
        exit_after: a.exit_after,
        screenshot: a.screenshot.clone(),
    };
    let run = if a.headless {
        window::run_headless(&mut viewer, &opts)
    } else {
        window::run_window(&mut viewer, &opts)
    };
    run.map_err(|e| match e {
        window::ViewerError::NoDisplay(_) => CliError::Failure(e.into()),
        other => CliError::Failure(other.into()),
    })?;
    eprintln!("{}", viewer.timing_line());
    if let Some(o) = &viewer.overlay {
        eprintln!(
            "view: overlay p95 {:.4} px (frame {}, computed in {:.2} s)",
            o.p95_px, o.frame, o.seconds
        );
    }
    for d in &viewer.saved {
        eprintln!("view: wrote {}", d.display());
    }
    Ok(())
}
