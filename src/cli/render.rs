//! `render`.

use super::args::*;
use super::*;

pub fn render(a: RenderArgs) -> CmdResult {
    let scene = scene_to_render(&a)?;
    let (f0, f1) = a.frames.unwrap_or((0, scene.frames));
    if f1 > scene.frames {
        return Err(CliError::Input(anyhow::anyhow!(
            "--frames {f0}..{f1}: the scene has {} frames",
            scene.frames
        )));
    }
    refuse_the_other_methods_options(&a)?;
    let device = device_within_budget(&a, &scene, 0..f1)?;
    let spp = a.spp.unwrap_or(1);
    if spp == 0 || spp > 4096 {
        return Err(CliError::Input(anyhow::anyhow!(
            "--spp must be between 1 and 4096, got {spp}"
        )));
    }
    let out = a
        .out
        .clone()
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
    let write = |frame: u32, f: &catoptric::frame::Frame| -> CmdResult {
        let dir = out.join(method).join(format!("frame_{frame:04}"));
        f.write(&dir)
            .with_context(|| format!("cannot write {}", dir.display()))
            .map_err(CliError::Failure)
    };
    match a.method {
        MethodArg::Forward => render_forward(&a, &scene, device, (f0, f1), &bar, &write)?,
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
                    f.stats.trace().counters.rays_per_s as f64 / 1e6
                ));
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    eprintln!("{} frames → {}", f1 - f0, out.join(method).display());
    Ok(())
}

/// The scene file with the command line's overrides: unlit, base level, rule, a camera from a
/// `frame.json`.
fn scene_to_render(a: &RenderArgs) -> Result<catoptric::scene::Scene, CliError> {
    let input = CliError::Input;
    let mut scene = load_scene(&a.scene).map_err(|e| input(e.into()))?;
    if a.unlit {
        scene.lights.clear();
    }
    if let Some(level) = a.base_level {
        scene = scene.with_base_level(level);
    }
    if let Some(rule) = a.rule {
        scene.tessellation.rule = match rule {
            RuleArg::Distance => catoptric::tessellate::Rule::Distance,
            RuleArg::Error => catoptric::tessellate::Rule::Error,
        };
    }
    if let Some(path) = &a.camera_from {
        scene.camera = camera_from(path)?;
        scene.camera_path = catoptric::scene::CameraPath::Static;
    }
    Ok(scene)
}

/// Each option belongs to one method: one given for the other is refused, not ignored.
fn refuse_the_other_methods_options(a: &RenderArgs) -> CmdResult {
    let forward_only = [
        ("--cpvv", a.cpvv.is_some()),
        ("--occlusion", a.occlusion.is_some()),
        ("--solver", a.solver.is_some()),
        ("--precision", a.precision.is_some()),
        ("--outputs", a.outputs.is_some()),
        ("--device", a.device.is_some()),
        ("--base-level", a.base_level.is_some()),
        ("--rule", a.rule.is_some()),
    ];
    let reference_only = [("--spp", a.spp.is_some()), ("--seed", a.seed.is_some())];
    let (other, not_here) = match a.method {
        MethodArg::Forward => ("reference", &reference_only[..]),
        MethodArg::Reference => ("forward", &forward_only[..]),
    };
    match not_here.iter().find(|(_, given)| *given) {
        Some((flag, _)) => Err(CliError::Input(anyhow::anyhow!(
            "{flag} applies to --method {other} only"
        ))),
        None => Ok(()),
    }
}

/// The device the frames run on (the GPU path's buffers count in the memory budget), once the
/// command's estimated peak is known to fit the budget.
fn device_within_budget(
    a: &RenderArgs,
    scene: &catoptric::scene::Scene,
    frames: std::ops::Range<u32>,
) -> Result<catoptric::gpu::Device, CliError> {
    let device = match a.method {
        MethodArg::Forward => {
            let (device, note) = device_of(a.device.unwrap_or_default())
                .resolve()
                .map_err(|e| CliError::Failure(e.into()))?;
            if let Some(note) = note {
                eprintln!("render: {note}");
            }
            device
        }
        MethodArg::Reference => catoptric::gpu::Device::Cpu,
    };
    let footprint = catoptric::limits::render_footprint(
        scene,
        frames,
        matches!(a.method, MethodArg::Forward),
        matches!(a.outputs, Some(OutputsArg::Rgb)),
        device == catoptric::gpu::Device::Gpu,
    );
    within_budget(footprint, format!("render {}", a.scene.display()))?;
    Ok(device)
}

/// The forward renderer's frames `f0..f1`, rendered from frame 0 (CPVV staleness depends on
/// the frames before), each asked one written.
fn render_forward(
    a: &RenderArgs,
    scene: &catoptric::scene::Scene,
    device: catoptric::gpu::Device,
    (f0, f1): (u32, u32),
    bar: &indicatif::ProgressBar,
    write: &dyn Fn(u32, &catoptric::frame::Frame) -> CmdResult,
) -> CmdResult {
    use catoptric::forward::{ForwardParams, ForwardRenderer, Occlusion};
    let params = ForwardParams {
        solver: solver_of(a.solver.unwrap_or(SolverArg::Fast)),
        occlusion: match a.occlusion.unwrap_or(OcclusionArg::Exact) {
            OcclusionArg::Painter => Occlusion::Painter,
            OcclusionArg::Exact => Occlusion::Exact,
        },
        cpvv: a.cpvv.map(|c| matches!(c, OnOff::On)),
        precision: precision_of(a.precision.unwrap_or(PrecisionArg::F64)),
        device,
    };
    let mut r = ForwardRenderer::new(scene, params).map_err(|e| match e {
        catoptric::forward::ForwardError::Tessellate(t) => CliError::Input(in_scene(&a.scene, t)),
        other => forward_error(other),
    })?;
    let cam = scene.camera_at(0);
    let outputs = a.outputs.unwrap_or(OutputsArg::All).outputs();
    let mut f = catoptric::frame::Frame::with_outputs(cam.width, cam.height, outputs);
    for frame in 0..f1 {
        r.render_into(frame, &mut f);
        if frame >= f0 {
            write(frame, &f)?;
            bar.set_message(format!("{:.1} ms", 1e3 * f.stats.forward().timings.total));
            bar.inc(1);
        }
    }
    Ok(())
}

/// The camera of a `frame.json` (`render --camera-from`); a bad file is bad input (exit 2).
pub fn camera_from(path: &std::path::Path) -> Result<catoptric::scene::Camera, CliError> {
    const MAX_BYTES: u64 = 1 << 20;
    let bad = |m: String| CliError::Input(anyhow::anyhow!("{}: {m}", path.display()));
    let len = std::fs::metadata(path)
        .map_err(|e| bad(format!("cannot read: {e}")))?
        .len();
    if len > MAX_BYTES {
        return Err(bad(format!(
            "{len} bytes: a frame.json is at most {MAX_BYTES}"
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    catoptric::scene::Camera::from_frame_json(&text).map_err(bad)
}
