//! `export mitsuba`: the scene written as a Mitsuba 3 scene.

use super::*;

pub fn export_mitsuba(
    path: &std::path::Path,
    out: &std::path::Path,
    spp: u32,
    view: catoptric::export::View,
) -> CmdResult {
    let scene = load_scene(path).map_err(|e| CliError::Input(e.into()))?;
    within_budget(
        catoptric::limits::scene_footprint(
            &scene,
            0,
            catoptric::limits::PixelCost::Frame,
            [],
            (catoptric::limits::MESH_ONLY, true),
        ),
        format!("export mitsuba {}", path.display()),
    )?;
    let xml = catoptric::export::export_mitsuba(&scene, out, spp, view).map_err(|e| match e {
        catoptric::export::ExportError::Unsupported { .. } => CliError::Input(e.into()),
        other => CliError::Failure(other.into()),
    })?;
    eprintln!("Mitsuba scene → {}", xml.display());
    Ok(())
}
