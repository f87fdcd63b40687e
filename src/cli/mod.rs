//! The `catoptric` subcommands: each validates its input (exit code 2 on bad input, before any
//! work or output), calls the library, and prints what it did.

pub mod args;
mod bench;
mod check;
mod export;
mod project;
mod render;
mod report;
mod stability;
mod sweep;
mod view;

pub use bench::{bench_forward_cmd, bench_reference_cmd, bench_solvers_cmd};
pub use check::check;
pub use export::export_mitsuba;
pub use project::project;
pub use render::render;
pub use report::report;
pub use stability::stability;
pub use sweep::sweep;
pub use view::view;

use anyhow::Context;
use std::path::PathBuf;

/// How a command failed: bad input (exit code 2; nothing was written) or anything else
/// (exit code 1).
pub enum CliError {
    Input(anyhow::Error),
    Failure(anyhow::Error),
}

/// What a command returns.
pub type CmdResult = Result<(), CliError>;

/// Refuses (exit code 2) work above the memory budget.
pub fn within_budget(f: catoptric::limits::Footprint, what: impl std::fmt::Display) -> CmdResult {
    f.check(&what.to_string())
        .map_err(|e| CliError::Input(e.into()))
}

pub fn load_scenes(
    paths: &[PathBuf],
    default: &[&str],
) -> Result<Vec<catoptric::scene::Scene>, CliError> {
    let paths: Vec<PathBuf> = if paths.is_empty() {
        default.iter().map(PathBuf::from).collect()
    } else {
        paths.to_vec()
    };
    paths
        .iter()
        .map(|p| load_scene(p).map_err(|e| CliError::Input(e.into())))
        .collect()
}

/// Loads a scene and prints its warnings (doubtful but accepted input, e.g. an unreadable
/// `mtllib`) to stderr, as every command that loads a scene does.
pub fn load_scene(
    path: &std::path::Path,
) -> Result<catoptric::scene::Scene, catoptric::SceneError> {
    let scene = catoptric::scene::Scene::load(path)?;
    for w in &scene.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(scene)
}

/// A scene's error that names no file (a vertex cap, …), prefixed with the scene file.
pub fn in_scene(path: &std::path::Path, e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{}: {e}", path.display())
}

/// A forward renderer that could not be built: bad tessellation settings are the input's fault
/// (exit 2), a missing or failing GPU is not (exit 1).
pub fn forward_error(e: catoptric::forward::ForwardError) -> CliError {
    match e {
        catoptric::forward::ForwardError::Tessellate(t) => CliError::Input(t.into()),
        catoptric::forward::ForwardError::Gpu(g) => CliError::Failure(g.into()),
    }
}

/// Prints rows as one pretty JSON array.
pub fn print_json<T: serde::Serialize + ?Sized>(rows: &T) -> CmdResult {
    println!(
        "{}",
        serde_json::to_string_pretty(rows).map_err(|e| CliError::Failure(e.into()))?
    );
    Ok(())
}

/// `median [low, high]` of a timing, in milliseconds.
pub fn ms_interval(t: &catoptric::compare::Timing) -> String {
    format!(
        "{:.2} [{:.2}, {:.2}]",
        1e3 * t.median_s,
        1e3 * t.ci95_low_s,
        1e3 * t.ci95_high_s
    )
}
