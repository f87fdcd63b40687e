//! `check`: a scene loaded and tessellated, its summary printed.

use super::*;

pub fn check(path: &std::path::Path, json: bool) -> CmdResult {
    let scene = catoptric::scene::Scene::load(path).map_err(|e| CliError::Input(e.into()))?;
    within_budget(
        catoptric::limits::scene_footprint(
            &scene,
            0,
            catoptric::limits::PixelCost::Frame,
            // The lattice built, none of it drawn.
            [catoptric::tessellate::MeshSize {
                triangles: 0,
                ..catoptric::tessellate::lattice_size(&scene)
            }],
            (catoptric::limits::MESH_ONLY, true),
        ),
        format!("check {}", path.display()),
    )?;
    let mesh = catoptric::tessellate::tessellate(&scene)
        .map_err(|e| CliError::Input(in_scene(path, e)))?;
    let summary = catoptric::tessellate::SceneSummary::of(&scene, &mesh);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).map_err(|e| CliError::Failure(e.into()))?
        );
    } else {
        print!("{summary}");
    }
    Ok(())
}
