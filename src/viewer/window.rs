//! Running the viewer: in a window (winit; the image presented through softbuffer, a CPU
//! framebuffer) or headless, both driven by ticks so that a script replays the same way.

use super::{Input, Viewer};
use std::path::PathBuf;

/// What a run does besides showing the viewer.
#[derive(Default)]
pub struct RunOptions {
    /// Timed inputs ([`super::script`]): (tick, input), sorted.
    pub script: Vec<(u64, Input)>,
    /// Stop after this many ticks.
    pub exit_after: Option<u64>,
    /// Write the last displayed image here (PNG) on the way out.
    pub screenshot: Option<PathBuf>,
}

/// Why the viewer could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("no display to open a window on ({0}); run with --headless, or under a virtual display (xvfb-run)")]
    NoDisplay(String),
    #[error("the window: {0}")]
    Window(String),
    #[error("this catoptric was built without the `viewer` cargo feature: run with --headless, or build it with default features")]
    NotBuilt,
    #[error("cannot write the screenshot {path}: {source}")]
    Screenshot {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// The script's inputs for tick `t` (advancing `pos`).
pub(super) fn due(opts: &RunOptions, pos: &mut usize, t: u64) -> Vec<Input> {
    let mut out = Vec::new();
    while *pos < opts.script.len() && opts.script[*pos].0 <= t {
        out.push(opts.script[*pos].1);
        *pos += 1;
    }
    out
}

pub(super) fn finish(viewer: &Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
    if let Some(path) = &opts.screenshot {
        crate::frame::write_png(path, &viewer.image).map_err(|source| ViewerError::Screenshot {
            path: path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// Runs the viewer with no window: ticks until the script is done and `exit_after` ticks have
/// run (or `Escape`), then writes the screenshot.
pub fn run_headless(viewer: &mut Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
    let last_event = opts.script.last().map_or(0, |e| e.0 + 1);
    let ticks = opts.exit_after.unwrap_or(last_event).max(last_event).max(1);
    let mut pos = 0;
    for t in 0..ticks {
        let inputs = due(opts, &mut pos, t);
        viewer.tick(&inputs);
        if viewer.quit {
            break;
        }
    }
    finish(viewer, opts)
}

/// Runs the viewer in a window until it is closed (or `Escape`, or `exit_after` ticks once the
/// script is done), then writes the screenshot. Without the `viewer` feature,
/// [`ViewerError::NotBuilt`].
pub fn run_window(viewer: &mut Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
    #[cfg(feature = "viewer")]
    return super::windowed::run(viewer, opts);
    #[cfg(not(feature = "viewer"))]
    {
        let _ = (viewer, opts);
        Err(ViewerError::NotBuilt)
    }
}
