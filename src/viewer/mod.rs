//! `catoptric view`: the forward renderer live (the paper's interactive system, \[MNG13\] §4),
//! with the displacement error of the current view on demand.
//!
//! [`Viewer`] is the whole viewer without a window: inputs in ([`Input`]), one displayed image
//! out per [`Viewer::tick`]. [`window`] shows it in a winit window through softbuffer (the CPU
//! real-time pass, or the GPU path under `--device gpu`); `--headless` runs the same ticks with
//! no window. Both take [`script`]s, so any session can be replayed unattended.
//!
//! The camera orbits its target (drag), pans (right drag), zooms (wheel) and flies (W A S D,
//! Q Z down and up); `P` plays the scene's camera path and animation. Settings that change the
//! tessellation (level, rule, CPVV refresh) build a renderer for a scene of those settings —
//! each distinct setting's scene is kept for the session, so a key pressed again costs only
//! the renderer's construction. CPVV counts viewer frames (a paused frame that is orbited is
//! still refreshed every `refresh_every` frames). `E` asks for the **error overlay** of the
//! image on display: the live frame with every output (its CPVV state, stale vertices
//! included) goes to a background thread (one worker: the live frames keep the others) that
//! ray-traces the reference of the view and compares them as the report does
//! ([`crate::compare::compare_frames`]); the heatmap of the displacement error (px, 0 to 1 on
//! the colour bar) appears over the mirror when ready, with its p95, and is asked again
//! whenever the image changes (the view, the settings, or a CPVV refresh of drifted vertices).
//! With CPVV off its p95 is the report's for that view and settings. `R` cycles
//! forward / reference / difference (×4) once the reference of the view is there. `F12`
//! writes the current frame as `render` does, its camera in `frame.json`
//! (`render --camera-from` renders exactly that view).

pub mod hud;
pub mod script;
pub mod window;
#[cfg(feature = "viewer")]
mod windowed;

use crate::compare::{compare_frames, Stats};
use crate::forward::{ForwardParams, ForwardRenderer, Occlusion};
use crate::frame::{Frame, Outputs};
use crate::gpu::Device;
use crate::reference::{render_reference, TraceParams};
use crate::reflect::{Precision, Solver};
use crate::scene::{Camera, CameraPath, Scene};
use crate::tessellate::Rule;
use glam::DVec3;
use image::RgbImage;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

/// One input event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    /// Orbit about the target by a drag of (dx, dy) pixels.
    Orbit(f64, f64),
    /// Pan by (dx, dy) pixels.
    Pan(f64, f64),
    /// Zoom by wheel steps (positive: closer).
    Zoom(f64),
    Key(Key),
    /// Scripts only: wait until the error overlay asked for is ready.
    WaitOverlay,
}

/// The viewer's keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    Forward,
    Left,
    Back,
    Right,
    Down,
    Up,
    Play,
    Cpvv,
    RefreshLess,
    RefreshMore,
    LevelUp,
    LevelDown,
    Rule,
    Occlusion,
    Solver,
    Precision,
    Overlay,
    Mode,
    Help,
    Save,
    Quit,
}

/// The keys: name (as scripts and the help write it), key, what it does.
pub const KEYS: [(&str, Key, &str); 21] = [
    ("W", Key::Forward, "fly forward"),
    ("A", Key::Left, "fly left"),
    ("S", Key::Back, "fly back"),
    ("D", Key::Right, "fly right"),
    ("Q", Key::Down, "fly down"),
    ("Z", Key::Up, "fly up"),
    ("P", Key::Play, "play / pause the camera path and animation"),
    ("C", Key::Cpvv, "CPVV on / off"),
    ("[", Key::RefreshLess, "CPVV refresh every fewer frames"),
    ("]", Key::RefreshMore, "CPVV refresh every more frames"),
    ("+", Key::LevelUp, "tessellation base level x2"),
    ("-", Key::LevelDown, "tessellation base level /2"),
    ("T", Key::Rule, "tessellation rule: distance / error"),
    ("O", Key::Occlusion, "occlusion: exact / painter"),
    (
        "K",
        Key::Solver,
        "solver: fast / polynomial / quadric-intersection",
    ),
    ("F", Key::Precision, "precision: f64 / f32"),
    (
        "E",
        Key::Overlay,
        "error overlay of this view (computed in the background)",
    ),
    ("R", Key::Mode, "forward / reference / difference"),
    ("H", Key::Help, "heads-up line / help / nothing"),
    ("F12", Key::Save, "write this frame as `render` does"),
    ("Escape", Key::Quit, "quit"),
];

impl Key {
    pub fn from_name(name: &str) -> Option<Key> {
        KEYS.iter()
            .find(|(n, ..)| n.eq_ignore_ascii_case(name))
            .map(|(_, k, _)| *k)
    }
}

/// What the view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Forward,
    Reference,
    Difference,
}

/// The settings a renderer is built for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub base_level: u32,
    pub rule: Rule,
    pub cpvv: bool,
    pub refresh_every: u32,
    pub occlusion: Occlusion,
    pub solver: Solver,
    pub precision: Precision,
    pub device: Device,
}

/// The error overlay of one displayed frame.
pub struct Overlay {
    /// The view and settings it was computed for.
    pub camera: Camera,
    pub frame: u32,
    pub settings: Settings,
    /// The version of the viewer's image it measures (counted up whenever that image changes).
    pub version: u64,
    /// Per pixel: displacement error (px; NaN off the mirror).
    pub displacement_px: Vec<f64>,
    pub p95_px: f64,
    pub reference: Frame,
    /// Seconds the background job took.
    pub seconds: f64,
}

/// A viewer frame's timing.
#[derive(Clone, Copy, Debug)]
pub struct TickStats {
    /// The forward frame (`total`) and its reflection update (ms).
    pub frame_ms: f64,
    pub reflection_ms: f64,
    /// The whole tick: inputs, frame, composition, HUD (ms).
    pub tick_ms: f64,
    pub vertices: u64,
    pub projected: u64,
    /// An error overlay was being computed meanwhile.
    pub overlay_pending: bool,
}

/// The viewer (see the module docs).
pub struct Viewer {
    base: Scene,
    scenes: Vec<(Settings, &'static Scene)>,
    renderer: ForwardRenderer<'static>,
    pub settings: Settings,
    pub camera: Camera,
    pub frame: u32,
    pub playing: bool,
    pub mode: Mode,
    /// 0: heads-up line, 1: help, 2: nothing.
    pub hud: u8,
    pub overlay_on: bool,
    job: Option<mpsc::Receiver<Result<Overlay, String>>>,
    /// Block after this tick's overlay request (a script's `wait-overlay` with none running).
    wait_after: bool,
    /// While set, an overlay job waits before it starts (at most [`OVERLAY_HOLD_MAX`]):
    /// [`Viewer::hold_overlays`].
    hold: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// What the displayed image shows, counted up whenever it changes for a reason other than
    /// a repeat of the same state: the view, frame or settings changed, or CPVV refreshed
    /// vertices that had been projected for an earlier camera.
    version: u64,
    /// The camera, frame and settings of the last rendered frame.
    seen: Option<(Camera, u32, Settings)>,
    /// Some vertices of the displayed frame hold reflection points of an earlier camera.
    pub drifting: bool,
    pub overlay: Option<Overlay>,
    /// Why the last overlay job failed, if it did.
    pub overlay_error: Option<String>,
    current: Frame,
    /// The image of the last tick (what the window shows).
    pub image: RgbImage,
    pub stats: Vec<TickStats>,
    pub quit: bool,
    /// Where F12 writes (`DIR/view/frame_NNNN/`), and what it wrote last.
    save_dir: PathBuf,
    pub saved: Vec<PathBuf>,
    /// A one-line message shown in the heads-up line for a while (tick it was set).
    message: Option<(String, u64)>,
    ticks: u64,
}

/// Orbit speed (rad per pixel of drag), pan per pixel (as a share of the target distance), zoom
/// per wheel step, fly step (share of the target distance).
const ORBIT_RAD_PER_PX: f64 = 0.005;
const PAN_PER_PX: f64 = 0.002;
const ZOOM_PER_STEP: f64 = 0.9;
const FLY_STEP: f64 = 0.05;

/// The longest an overlay job waits while held ([`Viewer::hold_overlays`]).
pub const OVERLAY_HOLD_MAX: std::time::Duration = std::time::Duration::from_secs(30);

impl Viewer {
    /// A viewer of `scene` at `width × height`, rendering with `device` (resolved by the
    /// caller). F12 writes into `save_dir`.
    pub fn new(
        scene: &Scene,
        (width, height): (u32, u32),
        device: Device,
        save_dir: PathBuf,
    ) -> Result<Self, crate::forward::ForwardError> {
        let mut base = scene.clone();
        base.camera.width = width;
        base.camera.height = height;
        let settings = Settings {
            base_level: base.tessellation.base_level,
            rule: base.tessellation.rule,
            cpvv: base.cpvv.enabled,
            refresh_every: base.cpvv.refresh_every.max(1),
            occlusion: Occlusion::Exact,
            solver: Solver::Fast,
            precision: Precision::F64,
            device,
        };
        let camera = base.camera_at(0);
        let leaked: &'static Scene = Box::leak(Box::new(Self::variant(&base, &settings)));
        let mut renderer = ForwardRenderer::new(leaked, Self::params(&settings))?;
        renderer.set_view(Some(camera));
        Ok(Self {
            scenes: vec![(settings, leaked)],
            current: Frame::with_outputs(width, height, Outputs::Rgb),
            image: RgbImage::new(width, height),
            base,
            renderer,
            settings,
            camera,
            frame: 0,
            playing: false,
            mode: Mode::Forward,
            hud: 0,
            overlay_on: false,
            job: None,
            wait_after: false,
            hold: Default::default(),
            version: 0,
            seen: None,
            drifting: false,
            overlay: None,
            overlay_error: None,
            stats: Vec::new(),
            quit: false,
            save_dir,
            saved: Vec::new(),
            message: None,
            ticks: 0,
        })
    }

    /// What a viewer of `scene` at `pixels` holds at its largest ([`crate::limits`]): the live
    /// frame, the overlay's frames and the image; the live renderer's mesh and the overlay's.
    pub fn footprint(scene: &Scene, pixels: u64) -> crate::limits::Footprint {
        let mut f = crate::limits::scene_footprint(
            scene,
            pixels,
            crate::limits::PixelCost::Sweep,
            [crate::tessellate::mesh_bound(scene)],
            (crate::limits::FORWARD, true),
        );
        // The live renderer and the overlay's, each with the largest mesh of any view.
        f.bytes_per_vertex *= 2;
        f.triangles = f.triangles.saturating_mul(2);
        f.refined_vertices = f.refined_vertices.saturating_mul(2);
        f
    }

    /// The scene of `settings` (tessellation and CPVV policy; the camera is the viewer's).
    fn variant(base: &Scene, s: &Settings) -> Scene {
        let mut v = base.with_base_level(s.base_level);
        v.tessellation.rule = s.rule;
        v.cpvv.refresh_every = s.refresh_every;
        v
    }

    fn params(s: &Settings) -> ForwardParams {
        ForwardParams {
            solver: s.solver,
            precision: s.precision,
            occlusion: s.occlusion,
            cpvv: Some(s.cpvv),
            device: s.device,
        }
    }

    /// Rebuilds the renderer for the current settings (the scene of a setting seen before is
    /// reused). A failure (a level whose mesh would exceed the vertex cap) keeps the previous
    /// settings and says why.
    fn rebuild(&mut self, previous: Settings) {
        let key = |s: &Settings| (s.base_level, s.rule, s.refresh_every);
        let scene = match self
            .scenes
            .iter()
            .find(|(s, _)| key(s) == key(&self.settings))
        {
            Some((_, scene)) => *scene,
            None => {
                let variant = Self::variant(&self.base, &self.settings);
                let pixels = self.current.width as u64 * self.current.height as u64;
                if let Err(e) = Self::footprint(&variant, pixels).check("this setting") {
                    self.say(e.to_string());
                    self.settings = previous;
                    return;
                }
                let scene: &'static Scene = Box::leak(Box::new(variant));
                self.scenes.push((self.settings, scene));
                scene
            }
        };
        match ForwardRenderer::new(scene, Self::params(&self.settings)) {
            Ok(mut r) => {
                r.set_view(Some(self.camera));
                self.renderer = r;
            }
            Err(e) => {
                self.say(format!("{e}"));
                self.settings = previous;
            }
        }
    }

    fn say(&mut self, m: String) {
        self.message = Some((m, self.ticks));
    }

    /// The camera's frame: forward f, right r, up u (unit), and the distance to the target.
    fn frame_of(&self) -> (DVec3, DVec3, DVec3, f64) {
        let (f, r, u) = self.camera.basis();
        (f, r, u, (self.camera.target - self.camera.eye).length())
    }

    /// Applies one input.
    pub fn apply(&mut self, input: Input) {
        let (f, r, u, dist) = self.frame_of();
        let up = self.camera.up;
        match input {
            Input::Orbit(dx, dy) => {
                // About the world up through the target (yaw), then about the right axis
                // (pitch), kept short of the poles so that `up` stays valid.
                let offset = self.camera.eye - self.camera.target;
                let yaw = glam::DQuat::from_axis_angle(up, -dx * ORBIT_RAD_PER_PX);
                let mut o = yaw * offset;
                let right = (yaw * r).normalize();
                let pitched = glam::DQuat::from_axis_angle(right, -dy * ORBIT_RAD_PER_PX) * o;
                if pitched.normalize().dot(up).abs() < 0.98 {
                    o = pitched;
                }
                self.camera.eye = self.camera.target + o;
            }
            Input::Pan(dx, dy) => {
                let d = (-r * dx + u * dy) * (PAN_PER_PX * dist);
                self.camera.eye += d;
                self.camera.target += d;
            }
            Input::Zoom(steps) => {
                let k = ZOOM_PER_STEP.powf(steps).clamp(1e-3, 1e3);
                let new = (dist * k).max(1e-6 * self.base.mirror.surface::<f64>().scale);
                self.camera.eye = self.camera.target - f * new;
            }
            Input::WaitOverlay => {
                if let Some(job) = self.job.take() {
                    self.receive(job.recv().map_err(|e| e.to_string()));
                } else {
                    self.wait_after = true;
                }
            }
            Input::Key(k) => self.key(k, (f, r, up, dist)),
        }
    }

    fn key(&mut self, k: Key, (f, r, up, dist): (DVec3, DVec3, DVec3, f64)) {
        let fly = |v: &mut Viewer, d: DVec3| {
            let step = d * (FLY_STEP * dist);
            v.camera.eye += step;
            v.camera.target += step;
        };
        let previous = self.settings;
        match k {
            Key::Forward => fly(self, f),
            Key::Back => fly(self, -f),
            Key::Left => fly(self, -r),
            Key::Right => fly(self, r),
            Key::Down => fly(self, -up),
            Key::Up => fly(self, up),
            Key::Play => self.playing = !self.playing,
            Key::Cpvv => {
                self.settings.cpvv = !self.settings.cpvv;
                self.rebuild(previous);
            }
            Key::RefreshLess | Key::RefreshMore => {
                let n = self.settings.refresh_every;
                self.settings.refresh_every = if k == Key::RefreshLess {
                    (n / 2).max(1)
                } else {
                    (n * 2).min(1024)
                };
                self.rebuild(previous);
            }
            Key::LevelUp | Key::LevelDown => {
                let l = self.settings.base_level;
                self.settings.base_level = if k == Key::LevelUp {
                    (l * 2).min(crate::tessellate::MAX_LEVEL)
                } else {
                    (l / 2).max(1)
                };
                self.rebuild(previous);
            }
            Key::Rule => {
                self.settings.rule = match self.settings.rule {
                    Rule::Distance => Rule::Error,
                    Rule::Error => Rule::Distance,
                };
                self.rebuild(previous);
            }
            Key::Occlusion => {
                self.settings.occlusion = match self.settings.occlusion {
                    Occlusion::Exact => Occlusion::Painter,
                    Occlusion::Painter => Occlusion::Exact,
                };
                self.rebuild(previous);
            }
            Key::Solver => {
                self.settings.solver = match self.settings.solver {
                    Solver::Fast => Solver::Polynomial,
                    Solver::Polynomial => Solver::QuadricIntersection,
                    _ => Solver::Fast,
                };
                self.rebuild(previous);
            }
            Key::Precision => {
                self.settings.precision = match self.settings.precision {
                    Precision::F64 => Precision::F32,
                    Precision::F32 => Precision::F64,
                };
                self.rebuild(previous);
            }
            Key::Overlay => {
                self.overlay_on = !self.overlay_on;
            }
            Key::Mode => {
                self.mode = match self.mode {
                    Mode::Forward => Mode::Reference,
                    Mode::Reference => Mode::Difference,
                    Mode::Difference => Mode::Forward,
                };
            }
            Key::Help => self.hud = (self.hud + 1) % 3,
            Key::Save => match self.save() {
                Ok(dir) => {
                    self.say(format!("wrote {}", dir.display()));
                    self.saved.push(dir);
                }
                Err(e) => self.say(format!("F12: {e}")),
            },
            Key::Quit => self.quit = true,
        }
    }

    /// Whether the overlay in hand measures the image on display (its view, settings and CPVV
    /// state).
    pub fn overlay_fresh(&self) -> bool {
        self.overlay
            .as_ref()
            .is_some_and(|o| o.version == self.version)
    }

    /// Makes overlay jobs wait before they start while `hold` is set (for at most
    /// [`OVERLAY_HOLD_MAX`]): a test can then see what the viewer does while one is pending,
    /// whatever the machine's speed.
    pub fn hold_overlays(&mut self, hold: bool) {
        self.hold.store(hold, std::sync::atomic::Ordering::Release);
    }

    /// Whether an overlay is being computed.
    pub fn overlay_pending(&self) -> bool {
        self.job.is_some()
    }

    /// Starts the background job for the frame just rendered (unless one runs: the next
    /// request after it finishes). The live frame is rendered again with every output — at the
    /// same tick, so with the same CPVV state: what is on display, stale vertices included — and
    /// handed to the job, which ray-traces the reference of the view and compares the two as the
    /// report does.
    fn request_overlay(&mut self) {
        if self.job.is_some() || self.overlay_fresh() {
            return;
        }
        let mut live = Frame::new(self.current.width, self.current.height);
        self.renderer.render_into(self.frame, &mut live);
        let (tx, rx) = mpsc::channel();
        let mut scene = self.base.clone();
        scene.camera = self.camera;
        scene.camera_path = CameraPath::Static;
        let hold = self.hold.clone();
        let (settings, frame, camera, version) =
            (self.settings, self.frame, self.camera, self.version);
        std::thread::spawn(move || {
            let t = Instant::now();
            while hold.load(std::sync::atomic::Ordering::Acquire) && t.elapsed() < OVERLAY_HOLD_MAX
            {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            // One worker, below the live frames' priority: they keep the machine.
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .start_handler(|_| lower_priority())
                .build();
            let run = || {
                let reference = render_reference(&scene, frame, &TraceParams::default());
                let (c, images) = compare_frames(&scene.mirror, &camera, &live, &reference);
                Overlay {
                    camera,
                    frame,
                    settings,
                    version,
                    displacement_px: images.displacement_px,
                    p95_px: c.displacement_px.p95,
                    reference,
                    seconds: t.elapsed().as_secs_f64(),
                }
            };
            let out = match pool {
                Ok(p) => Ok(p.install(run)),
                Err(e) => Err(e.to_string()),
            };
            let _ = tx.send(out);
        });
        self.job = Some(rx);
    }

    /// Counts [`Viewer::version`] up when the frame just rendered shows something new.
    fn track_version(&mut self) {
        let state = (self.camera, self.frame, self.settings);
        let c = &self.current.stats.forward().counters;
        let all = c.vertices_projected >= c.vertices;
        if self.seen != Some(state) {
            self.seen = Some(state);
            self.version += 1;
            self.drifting = !all;
        } else if self.drifting && all {
            self.version += 1;
            self.drifting = false;
        }
    }

    fn receive(&mut self, r: Result<Result<Overlay, String>, String>) {
        match r.and_then(|x| x) {
            Ok(o) => {
                self.overlay = Some(o);
                self.overlay_error = None;
            }
            Err(e) => self.overlay_error = Some(e),
        }
    }

    /// One viewer frame: `inputs` applied, the frame advanced when playing, the forward frame
    /// rendered, the image composed (mode, overlay, heads-up line).
    pub fn tick(&mut self, inputs: &[Input]) {
        let t0 = Instant::now();
        for &i in inputs {
            self.apply(i);
        }
        if self.playing {
            self.frame = (self.frame + 1) % self.base.frames.max(1);
            self.camera = self.base.camera_at(self.frame);
        }
        if let Some(job) = &self.job {
            match job.try_recv() {
                Ok(r) => {
                    self.job = None;
                    self.receive(Ok(r));
                }
                Err(mpsc::TryRecvError::Empty) => {}
                Err(mpsc::TryRecvError::Disconnected) => {
                    self.job = None;
                    self.overlay_error = Some("the overlay's thread ended without a result".into());
                }
            }
        }
        let pending = self.job.is_some();
        self.renderer.set_view(Some(self.camera));
        // CPVV counts viewer frames: a paused frame orbited still refreshes.
        self.renderer
            .set_clock(Some(self.ticks.min(u32::MAX as u64) as u32));
        self.renderer.render_into(self.frame, &mut self.current);
        self.track_version();
        // The overlay follows the image: asked again once it has changed.
        if (self.overlay_on || self.mode != Mode::Forward) && !self.overlay_fresh() {
            self.request_overlay();
        }
        if std::mem::take(&mut self.wait_after) {
            if let Some(job) = self.job.take() {
                self.receive(job.recv().map_err(|e| e.to_string()));
            }
        }
        self.compose();
        let f = &self.current;
        let stats = TickStats {
            frame_ms: 1e3 * f.stats.forward().timings.total,
            reflection_ms: 1e3 * f.stats.forward().timings.reflection_update,
            tick_ms: 0.0,
            vertices: f.stats.forward().counters.vertices,
            projected: f.stats.forward().counters.vertices_projected,
            overlay_pending: pending,
        };
        if self.hud < 2 {
            let lines = hud::lines(self, &stats);
            let bar = self.overlay_on && self.overlay_fresh();
            hud::draw(&mut self.image, &lines, bar);
        }
        self.stats.push(TickStats {
            tick_ms: 1e3 * t0.elapsed().as_secs_f64(),
            ..stats
        });
        self.ticks += 1;
    }

    /// The message to show now, if any (for 60 ticks).
    pub fn message(&self) -> Option<&str> {
        self.message
            .as_ref()
            .filter(|(_, t)| self.ticks < t + 60)
            .map(|(m, _)| m.as_str())
    }

    /// The forward frame, or the reference / their difference, with the overlay.
    fn compose(&mut self) {
        let fwd = self.current.rgb8();
        let fresh = self.overlay_fresh();
        self.image = match (self.mode, &self.overlay) {
            (Mode::Reference, Some(o)) if fresh => o.reference.rgb8(),
            (Mode::Difference, Some(o)) if fresh => {
                let r = o.reference.rgb8();
                RgbImage::from_fn(fwd.width(), fwd.height(), |x, y| {
                    let (a, b) = (fwd.get_pixel(x, y), r.get_pixel(x, y));
                    image::Rgb(
                        [0, 1, 2].map(|c| ((a[c] as i32 - b[c] as i32).abs() * 4).min(255) as u8),
                    )
                })
            }
            _ => fwd,
        };
        if self.overlay_on && fresh {
            if let Some(o) = &self.overlay {
                let w = self.image.width();
                for (k, d) in o.displacement_px.iter().enumerate() {
                    if d.is_finite() {
                        let c = crate::report::images::viridis(*d / hud::OVERLAY_SCALE_PX);
                        self.image
                            .put_pixel(k as u32 % w, k as u32 / w, image::Rgb(c));
                    }
                }
            }
        }
    }

    /// Writes the current frame as `render` would (every output, this view and settings, the
    /// camera in `frame.json`) into `save_dir/view/frame_NNNN/`.
    pub fn save(&mut self) -> std::io::Result<PathBuf> {
        let mut f = Frame::new(self.current.width, self.current.height);
        self.renderer.render_into(self.frame, &mut f);
        let dir = (0..)
            .map(|k| self.save_dir.join("view").join(format!("frame_{k:04}")))
            .find(|d| !d.exists())
            .expect("an unused name");
        f.write(&dir)?;
        Ok(dir)
    }

    /// The session's timing line: frames, device, and the median frame (and viewer frame) times
    /// without and while an overlay computed, each said in words where there was no such frame.
    pub fn timing_line(&self) -> String {
        timing_line(self.stats.len(), &self.device_name(), self.timing_summary())
    }

    /// Median tick and frame times (ms) over the ticks without and with an overlay being
    /// computed: `[(tick, frame) idle, (tick, frame) during]` (`NaN` where there was none).
    pub fn timing_summary(&self) -> [(f64, f64); 2] {
        let med = |during: bool| {
            let pick = |f: &dyn Fn(&TickStats) -> f64| {
                let v: Vec<f64> = self
                    .stats
                    .iter()
                    .skip(1)
                    .filter(|s| s.overlay_pending == during)
                    .map(f)
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    Stats::of(&v).median
                }
            };
            (pick(&|s| s.tick_ms), pick(&|s| s.frame_ms))
        };
        [med(false), med(true)]
    }

    /// The renderer's device ("cpu", or the GPU adapter).
    pub fn device_name(&self) -> String {
        self.renderer.device_name()
    }
}

/// Lowers the calling thread's scheduling priority (Linux: a thread's own nice value, +10), so
/// that the overlay's worker yields the CPU to the live frames; a no-op elsewhere or if refused.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority with `who = 0` changes only the calling thread's nice value (Linux
    // keeps one per thread); it reads and writes no memory of ours.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}

/// [`Viewer::timing_line`] from its parts: `summary` as [`Viewer::timing_summary`] gives it.
pub fn timing_line(frames: usize, device: &str, summary: [(f64, f64); 2]) -> String {
    let [(idle_tick, idle_frame), (busy_tick, busy_frame)] = summary;
    let idle = match idle_frame.is_finite() {
        true => format!("median frame {idle_frame:.2} ms (viewer frame {idle_tick:.2} ms)"),
        false => "no frame rendered without an overlay computing".into(),
    };
    let busy = match busy_frame.is_finite() {
        true => format!("while an overlay computed {busy_frame:.2} ms ({busy_tick:.2} ms)"),
        false => "no frame rendered while an overlay computed".into(),
    };
    format!("view: {frames} frames on {device}; {idle}, {busy}")
}

#[cfg(test)]
mod timing_tests {
    /// No frame during an overlay is said in words, not as `NaN ms`.
    #[test]
    fn the_timing_line_says_when_no_frame_was_rendered() {
        let nan = f64::NAN;
        let line = super::timing_line(3, "cpu", [(16.7, 7.5), (nan, nan)]);
        assert_eq!(
            line,
            "view: 3 frames on cpu; median frame 7.50 ms (viewer frame 16.70 ms), no frame rendered while an overlay computed"
        );
        let line = super::timing_line(5, "cpu", [(16.7, 7.5), (20.0, 9.25)]);
        assert!(
            line.ends_with("while an overlay computed 9.25 ms (20.00 ms)"),
            "{line}"
        );
        assert!(!super::timing_line(0, "cpu", [(nan, nan); 2]).contains("NaN"));
    }
}
