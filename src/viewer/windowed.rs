//! The viewer's window (feature `viewer`): winit's event loop, the image presented through
//! softbuffer (a CPU framebuffer), inputs mapped to [`Input`]s.

use super::window::{due, finish, RunOptions, ViewerError};
use super::{Input, Key, Viewer};
use std::num::NonZeroU32;
use std::rc::Rc;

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

/// [`super::window::run_window`] with the `viewer` feature.
pub(super) fn run(viewer: &mut Viewer, opts: &RunOptions) -> Result<(), ViewerError> {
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
