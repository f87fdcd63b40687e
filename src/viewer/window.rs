//! Running the viewer: in a window (winit; the image presented through softbuffer, a CPU
//! framebuffer) or headless, both driven by ticks so that a script replays the same way.

use super::{Input, Key, Viewer};
use std::num::NonZeroU32;
use std::path::PathBuf;
use std::rc::Rc;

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
    #[error("cannot write the screenshot {path}: {source}")]
    Screenshot {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// The script's inputs for tick `t` (advancing `pos`).
fn due(opts: &RunOptions, pos: &mut usize, t: u64) -> Vec<Input> {
    let mut out = Vec::new();
    while *pos < opts.script.len() && opts.script[*pos].0 <= t {
        out.push(opts.script[*pos].1);
        *pos += 1;
    }
    out
}

fn finish(viewer: &Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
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

struct App<'v> {
    viewer: &'v mut Viewer,
    opts: &'v RunOptions,
    window: Option<Rc<winit::window::Window>>,
    surface: Option<softbuffer::Surface<Rc<winit::window::Window>, Rc<winit::window::Window>>>,
    pending: Vec<Input>,
    cursor: Option<(f64, f64)>,
    /// Left, right button held.
    buttons: (bool, bool),
    pos: usize,
    ticks: u64,
    error: Option<ViewerError>,
}

fn key_of(code: winit::keyboard::KeyCode) -> Option<Key> {
    use winit::keyboard::KeyCode as C;
    Some(match code {
        C::KeyW => Key::Forward,
        C::KeyA => Key::Left,
        C::KeyS => Key::Back,
        C::KeyD => Key::Right,
        C::KeyQ => Key::Down,
        C::KeyZ => Key::Up,
        C::KeyP => Key::Play,
        C::KeyC => Key::Cpvv,
        C::BracketLeft => Key::RefreshLess,
        C::BracketRight => Key::RefreshMore,
        C::Equal | C::NumpadAdd => Key::LevelUp,
        C::Minus | C::NumpadSubtract => Key::LevelDown,
        C::KeyT => Key::Rule,
        C::KeyO => Key::Occlusion,
        C::KeyK => Key::Solver,
        C::KeyF => Key::Precision,
        C::KeyE => Key::Overlay,
        C::KeyR => Key::Mode,
        C::KeyH => Key::Help,
        C::F12 => Key::Save,
        C::Escape => Key::Quit,
        _ => return None,
    })
}

impl App<'_> {
    fn fail(&mut self, el: &winit::event_loop::ActiveEventLoop, e: ViewerError) {
        self.error.get_or_insert(e);
        el.exit();
    }

    fn redraw(&mut self, el: &winit::event_loop::ActiveEventLoop) {
        let mut inputs = due(self.opts, &mut self.pos, self.ticks);
        inputs.append(&mut self.pending);
        self.viewer.tick(&inputs);
        self.ticks += 1;
        if let Some(surface) = &mut self.surface {
            let (w, h) = self.viewer.image.dimensions();
            let (Some(nw), Some(nh)) = (NonZeroU32::new(w), NonZeroU32::new(h)) else {
                return;
            };
            let shown = surface.resize(nw, nh).and_then(|()| {
                let mut buffer = surface.buffer_mut()?;
                for (dst, p) in buffer.iter_mut().zip(self.viewer.image.pixels()) {
                    *dst = (p[0] as u32) << 16 | (p[1] as u32) << 8 | p[2] as u32;
                }
                buffer.present()
            });
            if let Err(e) = shown {
                return self.fail(el, ViewerError::Window(e.to_string()));
            }
        }
        let script_done = self.pos >= self.opts.script.len();
        let exit = self.viewer.quit
            || self
                .opts
                .exit_after
                .is_some_and(|n| self.ticks >= n && script_done);
        if exit {
            el.exit();
        }
    }
}

impl winit::application::ApplicationHandler for App<'_> {
    fn resumed(&mut self, el: &winit::event_loop::ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let (w, h) = self.viewer.image.dimensions();
        let attrs = winit::window::Window::default_attributes()
            .with_title("catoptric view")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h))
            .with_resizable(false);
        let made = el
            .create_window(attrs)
            .map_err(|e| ViewerError::Window(e.to_string()))
            .and_then(|window| {
                let window = Rc::new(window);
                let context = softbuffer::Context::new(window.clone())
                    .map_err(|e| ViewerError::Window(e.to_string()))?;
                let surface = softbuffer::Surface::new(&context, window.clone())
                    .map_err(|e| ViewerError::Window(e.to_string()))?;
                Ok((window, surface))
            });
        match made {
            Ok((window, surface)) => {
                window.request_redraw();
                self.window = Some(window);
                self.surface = Some(surface);
            }
            Err(e) => self.fail(el, e),
        }
    }

    fn window_event(
        &mut self,
        el: &winit::event_loop::ActiveEventLoop,
        _id: winit::window::WindowId,
        event: winit::event::WindowEvent,
    ) {
        use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                if let winit::keyboard::PhysicalKey::Code(code) = event.physical_key {
                    if let Some(k) = key_of(code) {
                        self.pending.push(Input::Key(k));
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.buttons.0 = down,
                    MouseButton::Right => self.buttons.1 = down,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let now = (position.x, position.y);
                if let Some((x, y)) = self.cursor {
                    let (dx, dy) = (now.0 - x, now.1 - y);
                    if self.buttons.0 {
                        self.pending.push(Input::Orbit(dx, dy));
                    } else if self.buttons.1 {
                        self.pending.push(Input::Pan(dx, dy));
                    }
                }
                self.cursor = Some(now);
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.pending.push(Input::Zoom(steps));
            }
            WindowEvent::RedrawRequested => self.redraw(el),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _el: &winit::event_loop::ActiveEventLoop) {
        if let Some(w) = &self.window {
            w.request_redraw();
        }
    }
}

/// Runs the viewer in a window until it is closed (or `Escape`, or `exit_after` ticks once the
/// script is done), then writes the screenshot.
pub fn run_window(viewer: &mut Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
    let event_loop =
        winit::event_loop::EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    event_loop.set_control_flow(winit::event_loop::ControlFlow::Poll);
    let mut app = App {
        viewer,
        opts,
        window: None,
        surface: None,
        pending: Vec::new(),
        cursor: None,
        buttons: (false, false),
        pos: 0,
        ticks: 0,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| ViewerError::Window(e.to_string()))?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    finish(app.viewer, opts)
}
