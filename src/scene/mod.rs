//! Scenes: the TOML scene format, its validation with located errors, and the loaded [`Scene`]
//! (plain data both renderers read).
//!
//! A scene file has the tables `camera` (eye, target, up, `fov_y_deg`, `resolution`, optional
//! `orbit` or `keyframes`), `mirror` (shape and parameters, pose, extent, face), `[[objects]]`
//! (primitives `quad`, `box`, `sphere`, `cylinder`, `disc` and OBJ `mesh`es with transforms and
//! materials, optional rigid animation), `particles`, `[[lights]]`, `environment`, `tessellation`,
//! `cpvv` and `expect`. Asset paths are relative to the scene file. Every table rejects unknown
//! keys; every error names the file, line, column and key ([`SceneError`]).
//!
//! Frames: world coordinates are right-handed, z up, scene units (metres in the shipped scenes).
//! An object's vertices are in its own frame; `world_from_object(frame)` = translation · spin ·
//! rotation (x, then y, then z) · uniform scale.

pub mod assets;
pub mod camera;
pub mod desc;
mod locate;
pub mod texture;

pub use camera::{Camera, CameraPath};
pub use texture::{Environment, Material, Pattern, Texture};

use crate::error::SceneError;
use crate::quadric::{Face, Mirror, Sheet};
use crate::tessellate::{CpvvParams, TessellationParams};
use desc::*;
use glam::{DAffine3, DQuat, DVec3};
use locate::{Locator, Seg};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest image the renderers accept (pixels), checked before anything is allocated.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Memory the renderers keep per pixel (frame buffers, visibility and mirror buffers), for the
/// estimate in the resolution error.
pub const BYTES_PER_PIXEL: f64 = 130.0;

/// Largest magnitude of a coordinate or length in a scene file (scene units): the ray tracer's
/// BVH is built in f32, whose relative precision at 1e6 is still 0.06 scene units.
pub const MAX_COORDINATE: f64 = 1e6;

/// The geometry of an object, in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A `width × height` rectangle in the object's xy plane, centred, normal +z.
    Quad {
        width: f64,
        height: f64,
    },
    /// An axis-aligned box of `size`, centred.
    Box {
        size: DVec3,
    },
    Sphere {
        radius: f64,
    },
    /// Axis z, base at z = 0, closed by two discs.
    Cylinder {
        radius: f64,
        height: f64,
    },
    /// In the xy plane, centred, normal +z.
    Disc {
        radius: f64,
    },
    /// Triangles (positions and uvs per corner), from an OBJ file.
    Mesh(Arc<TriangleMesh>),
}

/// A triangle soup with per-corner uv, as loaded from an OBJ file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TriangleMesh {
    pub positions: Vec<[DVec3; 3]>,
    pub uvs: Vec<[[f64; 2]; 3]>,
    /// Material per triangle (index into [`TriangleMesh::materials`]).
    pub material: Vec<u32>,
    pub materials: Vec<Material>,
}

/// Rigid animation of an object: spin about `axis` through its position and a constant drift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Animation {
    pub spin_deg_per_frame: f64,
    pub axis: DVec3,
    pub velocity: DVec3,
}

/// One object of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    /// Index in [`Scene::objects`]; object ids in frames are `id + 1` (0 = none).
    pub id: u32,
    pub shape: Shape,
    pub position: DVec3,
    pub rotation: DQuat,
    pub scale: f64,
    pub material: Material,
    /// Fixed tessellation level (overrides the distance rule).
    pub tessellation: Option<u32>,
    pub animation: Option<Animation>,
}

impl Object {
    /// The rotation part of [`Object::world_from_object`] at `frame` (for normals).
    pub fn rotation_at(&self, frame: u32) -> DQuat {
        match &self.animation {
            Some(a) => {
                DQuat::from_axis_angle(a.axis, (a.spin_deg_per_frame * frame as f64).to_radians())
                    * self.rotation
            }
            None => self.rotation,
        }
    }

    /// The object-to-world transform at `frame`.
    pub fn world_from_object(&self, frame: u32) -> DAffine3 {
        let f = frame as f64;
        let (spin, drift) = match &self.animation {
            Some(a) => (
                DQuat::from_axis_angle(a.axis, (a.spin_deg_per_frame * f).to_radians()),
                a.velocity * f,
            ),
            None => (DQuat::IDENTITY, DVec3::ZERO),
        };
        DAffine3::from_scale_rotation_translation(
            DVec3::splat(self.scale),
            spin * self.rotation,
            self.position + drift,
        )
    }
}

/// A point light (`position`) or a directional light (`direction` the light travels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point(DVec3),
    Directional(DVec3),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// Radiant intensity × colour (point: at unit distance, falling off as 1/d²).
    pub intensity: DVec3,
    pub shadows: bool,
}

/// A particle emitter: particles are born at `rate_per_frame`, live `lifetime_frames`, start at
/// `position` with speed `speed` in a cone of half-angle `spread_deg` about `direction`, fall with
/// `gravity`, and are drawn as camera-facing squares of side `size`. Deterministic from `seed`.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitter {
    pub position: DVec3,
    pub direction: DVec3,
    pub spread_deg: f64,
    pub speed: f64,
    pub rate_per_frame: f64,
    pub lifetime_frames: f64,
    pub size: f64,
    pub color: DVec3,
    pub gravity: DVec3,
    pub seed: u64,
}

/// One live particle at a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub index: u64,
    pub center: DVec3,
    pub size: f64,
}

impl Emitter {
    /// The most particles alive at any frame: rate × lifetime, rounded up, plus one.
    pub fn max_alive(&self) -> u64 {
        (self.rate_per_frame * self.lifetime_frames)
            .ceil()
            .min(u64::MAX as f64) as u64
            + 1
    }

    /// The particles alive at `frame`: particle `i` is born at frame `i / rate` with a velocity
    /// drawn from its own seeded generator (so the set does not depend on when it is asked).
    pub fn particles_at(&self, frame: u32) -> Vec<Particle> {
        let f = frame as f64;
        let first = ((f - self.lifetime_frames) * self.rate_per_frame)
            .ceil()
            .max(0.0) as u64;
        let last = (f * self.rate_per_frame).floor() as u64;
        let (u, v) = orthonormal_pair(self.direction);
        (first..=last)
            .filter_map(|i| {
                let age = f - i as f64 / self.rate_per_frame;
                if !(age >= 0.0 && age < self.lifetime_frames) {
                    return None;
                }
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ i.wrapping_mul(0x9E37_79B9));
                // Uniform direction in the cone (uniform in cos θ).
                let cos_max = self.spread_deg.to_radians().cos();
                let ct = rng.gen_range(cos_max..=1.0);
                let st = (1.0 - ct * ct).max(0.0).sqrt();
                let phi = rng.gen_range(0.0..std::f64::consts::TAU);
                let dir = self.direction * ct + (u * phi.cos() + v * phi.sin()) * st;
                let center =
                    self.position + dir * (self.speed * age) + self.gravity * (0.5 * age * age);
                Some(Particle {
                    index: i,
                    center,
                    size: self.size,
                })
            })
            .collect()
    }
}

/// Two unit vectors completing `d` (unit) to an orthonormal basis.
pub fn orthonormal_pair(d: DVec3) -> (DVec3, DVec3) {
    let u = d.any_orthonormal_vector();
    (u, d.cross(u))
}

/// The effects a scene declares; later stages simulate only these.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Effects {
    pub textures: bool,
    pub lighting: bool,
    pub shadows: bool,
    pub particles: bool,
    pub animation: bool,
    pub camera_motion: bool,
    pub environment_map: bool,
}

impl Effects {
    /// The names of the declared effects, for summaries and reports.
    pub fn names(&self) -> Vec<&'static str> {
        let all = [
            (self.textures, "textures"),
            (self.lighting, "lighting"),
            (self.shadows, "shadows"),
            (self.particles, "particles"),
            (self.animation, "animation"),
            (self.camera_motion, "camera motion"),
            (self.environment_map, "environment map"),
        ];
        all.iter().filter(|(on, _)| *on).map(|(_, n)| *n).collect()
    }
}

/// A loaded, validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub path: PathBuf,
    pub frames: u32,
    pub camera: Camera,
    pub camera_path: CameraPath,
    pub mirror: Mirror,
    pub objects: Vec<Object>,
    pub emitter: Option<Emitter>,
    pub lights: Vec<Light>,
    pub environment: Environment,
    pub tessellation: TessellationParams,
    pub cpvv: CpvvParams,
    pub expect: ExpectDesc,
    /// Doubtful but accepted input.
    pub warnings: Vec<String>,
}

impl Scene {
    /// The camera at `frame`.
    pub fn camera_at(&self, frame: u32) -> Camera {
        self.camera_path.at(&self.camera, frame)
    }

    /// The effects this scene needs.
    pub fn effects(&self) -> Effects {
        let mesh_textured = |o: &Object| match &o.shape {
            Shape::Mesh(m) => m.materials.iter().any(Material::is_textured),
            _ => false,
        };
        Effects {
            textures: self
                .objects
                .iter()
                .any(|o| o.material.is_textured() || mesh_textured(o)),
            lighting: !self.lights.is_empty(),
            shadows: self.lights.iter().any(|l| l.shadows),
            particles: self.emitter.is_some(),
            animation: self.objects.iter().any(|o| o.animation.is_some()),
            camera_motion: self.camera_path != CameraPath::Static && self.frames > 1,
            environment_map: matches!(self.environment, Environment::Map(_)),
        }
    }

    /// Loads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = read_asset_text(path, MAX_SCENE_BYTES).map_err(|e| SceneError::File {
            file: path.display().to_string(),
            message: format!("cannot read the scene file: {e}"),
        })?;
        Self::from_str(&text, path)
    }

    /// Parses and validates scene text; `path` names it in errors and anchors relative assets.
    pub fn from_str(text: &str, path: &Path) -> Result<Self, SceneError> {
        let loc = Locator::new(path, text);
        let desc: SceneDesc = toml::from_str(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let (line, column) = loc.line_col(span.start);
            let message = e.message().trim().to_string();
            // A required top-level table missing is the document's fault, not the first key's
            // there (a missing `[mirror]` was blamed on `camera`).
            let whole = span.start == 0;
            match message
                .strip_prefix("missing field ")
                .filter(|f| matches!(*f, "`camera`" | "`mirror`"))
            {
                Some(field) if whole => SceneError::At {
                    file: loc.file.clone(),
                    line,
                    column,
                    key: String::new(),
                    message: format!(
                        "missing table {field} (every scene needs [camera] and [mirror])"
                    ),
                },
                _ => SceneError::At {
                    file: loc.file.clone(),
                    line,
                    column,
                    key: loc.key_at(span.start),
                    message,
                },
            }
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Builder {
            loc: &loc,
            dir,
            warnings: Vec::new(),
            textures: HashMap::new(),
        }
        .build(desc, path)
    }
}

/// Validation state: the locator, the scene's directory and a cache of loaded images.
struct Builder<'a> {
    loc: &'a Locator,
    dir: PathBuf,
    warnings: Vec<String>,
    textures: HashMap<PathBuf, Arc<Texture>>,
}

use Seg::{Index as I, Key as K};

/// The smallest positive length, size or rate a scene may give (scene units).
pub const MIN_POSITIVE: f64 = 1e-6;

impl Builder<'_> {
    fn finite(&self, path: &[Seg], v: f64) -> Result<f64, SceneError> {
        if !v.is_finite() {
            Err(self
                .loc
                .err(path, format!("must be a finite number, got {v}")))
        } else if v.abs() > MAX_COORDINATE {
            Err(self.loc.err(
                path,
                format!("{v:e} is beyond ±{MAX_COORDINATE:e}, the largest coordinate or length a scene may use"),
            ))
        } else {
            Ok(v)
        }
    }

    /// A positive size, count or rate of at least [`MIN_POSITIVE`] (a radius of 1e-320 is
    /// positive but no length a mirror or an object can have: its figures are all rounding).
    fn positive(&self, path: &[Seg], v: f64) -> Result<f64, SceneError> {
        let v = self.finite(path, v)?;
        if !(v > 0.0) {
            Err(self.loc.err(path, format!("must be positive, got {v}")))
        } else if v < MIN_POSITIVE {
            Err(self.loc.err(
                path,
                format!(
                    "{v:e} is below {MIN_POSITIVE:e}, the smallest length or rate a scene may use"
                ),
            ))
        } else {
            Ok(v)
        }
    }

    fn vec3(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        for (i, x) in v.iter().enumerate() {
            let mut p = path.to_vec();
            p.push(I(i));
            self.finite(&p, *x)?;
        }
        Ok(DVec3::from_array(v))
    }

    fn unit(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        let d = self.vec3(path, v)?;
        if d.length() > 1e-12 {
            Ok(d.normalize())
        } else {
            Err(self.loc.err(path, "must be a nonzero direction"))
        }
    }

    fn color(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        let c = self.vec3(path, v)?;
        if c.min_element() < 0.0 {
            return Err(self.loc.err(path, "colour components must be ≥ 0"));
        }
        Ok(c)
    }

    fn texture(&mut self, path: &[Seg], rel: &str) -> Result<Arc<Texture>, SceneError> {
        let full = self.dir.join(rel);
        if let Some(t) = self.textures.get(&full) {
            return Ok(t.clone());
        }
        if rel.is_empty() {
            return Err(self
                .loc
                .err(path, "is empty: give the path of an image file"));
        }
        match std::fs::metadata(&full) {
            Ok(m) if m.is_file() => {}
            Ok(_) => {
                return Err(self
                    .loc
                    .err(path, format!("{} is not a regular file", full.display())))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(self
                    .loc
                    .err(path, format!("file not found: {}", full.display())))
            }
            Err(e) => {
                return Err(self
                    .loc
                    .err(path, format!("cannot read {}: {e}", full.display())))
            }
        }
        let t = Texture::load(&full)
            .map_err(|m| self.loc.err(path, format!("{}: {m}", full.display())))?;
        let t = Arc::new(t);
        self.textures.insert(full, t.clone());
        Ok(t)
    }

    fn build(mut self, d: SceneDesc, path: &Path) -> Result<Scene, SceneError> {
        let name = d.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
        });
        // The name is a folder of the output (reports/<name>/): one path component.
        let bad_name = name.is_empty()
            || name == "."
            || name == ".."
            || name.contains(['/', '\\', ':', '\0'])
            || name.chars().any(char::is_control);
        if bad_name {
            return Err(self.loc.err(
                &[K("name")],
                format!("must be a plain file name (no /, \\, :, control characters, `.` or `..`): it names the output folder, got {name:?}"),
            ));
        }
        let frames = d.frames.unwrap_or(1);
        if frames == 0 || frames > 100_000 {
            return Err(self.loc.err(
                &[K("frames")],
                format!("must be between 1 and 100000, got {frames}"),
            ));
        }
        let (camera, camera_path) = self.camera(&d.camera)?;
        let mirror = self.mirror(&d.mirror)?;
        self.check_camera_side(&camera, &camera_path, frames, &mirror)?;
        let mut objects = Vec::with_capacity(d.objects.len());
        for (i, o) in d.objects.iter().enumerate() {
            objects.push(self.object(i, o)?);
        }
        let emitter = d.particles.as_ref().map(|p| self.emitter(p)).transpose()?;
        let lights = d
            .lights
            .iter()
            .enumerate()
            .map(|(i, l)| self.light(i, l))
            .collect::<Result<Vec<_>, _>>()?;
        let environment = match &d.environment {
            None => Environment::Color(DVec3::splat(0.05)),
            Some(e) => match (&e.color, &e.map) {
                (Some(_), Some(_)) => {
                    return Err(self.loc.err(
                        &[K("environment"), K("map")],
                        "give either `color` or `map`, not both",
                    ))
                }
                (Some(c), None) => {
                    Environment::Color(self.color(&[K("environment"), K("color")], *c)?)
                }
                (None, Some(m)) => {
                    Environment::Map(self.texture(&[K("environment"), K("map")], m)?)
                }
                (None, None) => {
                    return Err(self.loc.err(&[K("environment")], "needs `color` or `map`"))
                }
            },
        };
        let t = &d.tessellation;
        let tp = [K("tessellation")];
        if t.base_level == 0 {
            return Err(self
                .loc
                .err(&[tp[0], K("base_level")], "must be at least 1"));
        }
        for (key, level) in [("base_level", t.base_level), ("max_level", t.max_level)] {
            if level > crate::tessellate::MAX_LEVEL {
                return Err(self.loc.err(
                    &[tp[0], K(key)],
                    format!(
                        "must be at most {}, got {level}",
                        crate::tessellate::MAX_LEVEL
                    ),
                ));
            }
        }
        if t.vertex_cap == 0 || t.vertex_cap > crate::tessellate::MAX_VERTEX_CAP {
            return Err(self.loc.err(
                &[tp[0], K("vertex_cap")],
                format!(
                    "must be between 1 and {}, got {}",
                    crate::tessellate::MAX_VERTEX_CAP,
                    t.vertex_cap
                ),
            ));
        }
        if t.max_level < t.base_level {
            return Err(self.loc.err(
                &[tp[0], K("max_level")],
                format!(
                    "must be ≥ base_level ({}), got {}",
                    t.base_level, t.max_level
                ),
            ));
        }
        let tessellation = TessellationParams {
            base_level: t.base_level,
            falloff_distance: self.positive(&[tp[0], K("falloff_distance")], t.falloff_distance)?,
            max_level: t.max_level,
            vertex_cap: t.vertex_cap,
        };
        let c = &d.cpvv;
        if c.refresh_every == 0 {
            return Err(self
                .loc
                .err(&[K("cpvv"), K("refresh_every")], "must be at least 1"));
        }
        let cpvv = CpvvParams {
            enabled: c.enabled,
            refresh_every: c.refresh_every,
            move_threshold: {
                let v = self.finite(&[K("cpvv"), K("move_threshold")], c.move_threshold)?;
                if v < 0.0 {
                    return Err(self
                        .loc
                        .err(&[K("cpvv"), K("move_threshold")], "must be ≥ 0 (0 = off)"));
                }
                v
            },
        };
        if objects.is_empty() && emitter.is_none() {
            self.warnings
                .push("the scene has no objects: the mirror will show only the environment".into());
        }
        Ok(Scene {
            name,
            path: path.to_path_buf(),
            frames,
            camera,
            camera_path,
            mirror,
            objects,
            emitter,
            lights,
            environment,
            tessellation,
            cpvv,
            expect: d.expect,
            warnings: self.warnings,
        })
    }

    fn camera(&mut self, c: &CameraDesc) -> Result<(Camera, CameraPath), SceneError> {
        let p = |k| [K("camera"), K(k)];
        let eye = self.vec3(&p("eye"), c.eye)?;
        let target = self.vec3(&p("target"), c.target)?;
        let up = self.unit(&p("up"), c.up.unwrap_or([0.0, 0.0, 1.0]))?;
        if (target - eye).length() < 1e-12 {
            return Err(self.loc.err(&p("target"), "must differ from camera.eye"));
        }
        if (target - eye).normalize().cross(up).length() < 1e-9 {
            return Err(self
                .loc
                .err(&p("up"), "is parallel to the viewing direction"));
        }
        let fov = self.finite(&p("fov_y_deg"), c.fov_y_deg)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.loc.err(
                &p("fov_y_deg"),
                format!("must be between 0 and 180 degrees (exclusive), got {fov}"),
            ));
        }
        if fov > 150.0 {
            self.warnings.push(format!(
                "camera.fov_y_deg = {fov}: a very wide pinhole view"
            ));
        }
        let [w, h] = c.resolution;
        if w == 0 || h == 0 {
            return Err(self.loc.err(
                &p("resolution"),
                format!("must be at least 1 × 1 pixels, got {w} × {h}"),
            ));
        }
        if w.saturating_mul(h) > MAX_PIXELS {
            return Err(self.loc.err(
                &p("resolution"),
                format!(
                    "{w} × {h} = {} pixels (≈ {:.0} GiB of frame and visibility buffers) exceeds the limit of {MAX_PIXELS} pixels: lower camera.resolution",
                    w.saturating_mul(h),
                    w.saturating_mul(h) as f64 * BYTES_PER_PIXEL / (1u64 << 30) as f64
                ),
            ));
        }
        let camera = Camera {
            eye,
            target,
            up,
            fov_y_deg: fov,
            width: w as u32,
            height: h as u32,
        };
        let path = match (&c.orbit, &c.keyframes) {
            (Some(_), Some(_)) => {
                return Err(self.loc.err(
                    &p("keyframes"),
                    "give either camera.orbit or camera.keyframes, not both",
                ))
            }
            (Some(o), None) => {
                let q = |k| [K("camera"), K("orbit"), K(k)];
                CameraPath::Orbit {
                    center: self.vec3(&q("center"), o.center)?,
                    radius: self.positive(&q("radius"), o.radius)?,
                    height: self.finite(&q("height"), o.height)?,
                    start_deg: self.finite(&q("start_deg"), o.start_deg.unwrap_or(0.0))?,
                    degrees_per_frame: self.finite(&q("degrees_per_frame"), o.degrees_per_frame)?,
                }
            }
            (None, Some(keys)) => {
                if keys.is_empty() {
                    return Err(self.loc.err(&p("keyframes"), "needs at least one keyframe"));
                }
                let mut out = Vec::new();
                for (i, k) in keys.iter().enumerate() {
                    let q = |f| [K("camera"), K("keyframes"), I(i), K(f)];
                    let frame = self.finite(&q("frame"), k.frame)?;
                    if let Some(&(prev, _, _)) = out.last() {
                        if !(frame > prev) {
                            return Err(self.loc.err(
                                &q("frame"),
                                format!("keyframes must be in increasing frame order ({frame} after {prev})"),
                            ));
                        }
                    }
                    out.push((
                        frame,
                        self.vec3(&q("eye"), k.eye)?,
                        self.vec3(&q("target"), k.target)?,
                    ));
                }
                CameraPath::Keyframes(out)
            }
            (None, None) => CameraPath::Static,
        };
        Ok((camera, path))
    }

    fn mirror(&mut self, m: &MirrorDesc) -> Result<Mirror, SceneError> {
        let p = |k| [K("mirror"), K(k)];
        let given: [(&str, bool); 10] = [
            ("radius", m.radius.is_some()),
            ("along", m.along.is_some()),
            ("across", m.across.is_some()),
            ("focal_length", m.focal_length.is_some()),
            ("depth", m.depth.is_some()),
            ("a", m.a.is_some()),
            ("b", m.b.is_some()),
            ("sheet", m.sheet.is_some()),
            ("coefficients", m.coefficients.is_some()),
            ("z_range", m.z_range.is_some()),
        ];
        let (needs, optional): (&[&str], &[&str]) = match m.shape.as_str() {
            "sphere" => (&["radius"], &["z_range"]),
            "ellipsoid" => (&["along", "across"], &["z_range"]),
            "paraboloid" => (&["focal_length", "depth"], &["z_range"]),
            "hyperboloid" => (&["a", "b", "sheet", "depth"], &["z_range"]),
            "raw" => (&["coefficients", "z_range"], &[]),
            other => {
                return Err(self.loc.err(
                    &p("shape"),
                    format!("unknown mirror shape \"{other}\" (expected sphere, ellipsoid, paraboloid, hyperboloid or raw)"),
                ))
            }
        };
        for (key, present) in given {
            if present && !needs.contains(&key) && !optional.contains(&key) {
                return Err(self.loc.err(
                    &p(key),
                    format!(
                        "is not a parameter of shape \"{}\" (it takes {})",
                        m.shape,
                        needs.join(", ")
                    ),
                ));
            }
            if !present && needs.contains(&key) {
                return Err(self
                    .loc
                    .err(&p("shape"), format!("shape \"{}\" needs `{key}`", m.shape)));
            }
        }
        let num = |s: &Self, k: &'static str, v: Option<f64>| s.positive(&p(k), v.unwrap_or(0.0));
        let geometry = |e: crate::error::GeometryError| self.loc.err(&p("shape"), e.to_string());
        let mut mirror = match m.shape.as_str() {
            "sphere" => Mirror::sphere(num(self, "radius", m.radius)?).map_err(geometry)?,
            "ellipsoid" => {
                Mirror::ellipsoid(num(self, "along", m.along)?, num(self, "across", m.across)?)
                    .map_err(geometry)?
            }
            "paraboloid" => Mirror::paraboloid(
                num(self, "focal_length", m.focal_length)?,
                num(self, "depth", m.depth)?,
            )
            .map_err(geometry)?,
            "hyperboloid" => {
                let sheet = match m.sheet.as_deref() {
                    Some("upper") => Sheet::Upper,
                    Some("lower") => Sheet::Lower,
                    Some(o) => {
                        return Err(self.loc.err(
                            &p("sheet"),
                            format!("must be \"upper\" or \"lower\", got \"{o}\""),
                        ))
                    }
                    None => unreachable!("checked above"),
                };
                Mirror::hyperboloid_sheet(
                    num(self, "a", m.a)?,
                    num(self, "b", m.b)?,
                    sheet,
                    num(self, "depth", m.depth)?,
                )
                .map_err(geometry)?
            }
            _ => {
                let [a, b, c] = m.coefficients.expect("checked above");
                for (i, v) in [a, b, c].into_iter().enumerate() {
                    self.finite(&[K("mirror"), K("coefficients"), I(i)], v)?;
                }
                let [z0, z1] = m.z_range.expect("checked above");
                Mirror::raw(a, b, c, z0, z1).map_err(geometry)?
            }
        };
        if let Some([z0, z1]) = m.z_range {
            self.finite(&[K("mirror"), K("z_range"), I(0)], z0)?;
            self.finite(&[K("mirror"), K("z_range"), I(1)], z1)?;
            mirror = mirror
                .with_z_range(z0, z1)
                .map_err(|e| self.loc.err(&p("z_range"), e.to_string()))?;
        }
        if let Some(r) = m.aperture {
            let r = self.positive(&p("aperture"), r)?;
            mirror = mirror
                .with_aperture(r)
                .map_err(|e| self.loc.err(&p("aperture"), e.to_string()))?;
        }
        mirror = mirror.with_face(match m.face.as_deref() {
            None | Some("positive") => Face::Positive,
            Some("negative") => Face::Negative,
            Some(o) => {
                return Err(self.loc.err(
                    &p("face"),
                    format!("must be \"positive\" or \"negative\", got \"{o}\""),
                ))
            }
        });
        let position = self.vec3(&p("position"), m.position.unwrap_or([0.0; 3]))?;
        let axis = self.unit(&p("axis"), m.axis.unwrap_or([0.0, 0.0, 1.0]))?;
        Ok(mirror.with_pose(DAffine3::from_rotation_translation(
            DQuat::from_rotation_arc(DVec3::Z, axis),
            position,
        )))
    }

    /// The camera must see the reflective face at every frame: some point of the mirror
    /// whose reflective side faces the eye and that the eye reaches first
    /// ([`crate::quadric::Surface::reflective_face_visible_from`]).
    fn check_camera_side(
        &self,
        cam: &Camera,
        path: &CameraPath,
        frames: u32,
        mirror: &Mirror,
    ) -> Result<(), SceneError> {
        let m = mirror.mirror_from_world();
        let surface = mirror.surface::<f64>();
        for frame in 0..frames {
            let eye = path.at(cam, frame).eye;
            let local = crate::real::V3::from_dvec3(m.transform_point3(eye));
            if !surface.reflective_face_visible_from(local) {
                let key = match path {
                    CameraPath::Static => [K("camera"), K("eye")],
                    CameraPath::Orbit { .. } => [K("camera"), K("orbit")],
                    CameraPath::Keyframes(_) => [K("camera"), K("keyframes")],
                };
                let face = match mirror.face {
                    Face::Positive => "positive",
                    Face::Negative => "negative",
                };
                return Err(self.loc.err(
                    &key,
                    format!(
                        "at frame {frame} the camera ({:.4}, {:.4}, {:.4}) sees no part of the mirror's reflective ({face}) face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it",
                        eye.x, eye.y, eye.z
                    ),
                ));
            }
        }
        Ok(())
    }

    fn object(&mut self, i: usize, o: &ObjectDesc) -> Result<Object, SceneError> {
        let p = |k| [K("objects"), I(i), K(k)];
        let allowed: &[&str] = match o.kind.as_str() {
            "quad" => &["size"],
            "box" => &["size"],
            "sphere" => &["radius"],
            "cylinder" => &["radius", "height"],
            "disc" => &["radius"],
            "mesh" => &["path"],
            other => {
                return Err(self.loc.err(
                    &p("kind"),
                    format!("unknown object kind \"{other}\" (expected quad, box, sphere, cylinder, disc or mesh)"),
                ))
            }
        };
        for (key, present) in [
            ("size", o.size.is_some()),
            ("radius", o.radius.is_some()),
            ("height", o.height.is_some()),
            ("path", o.path.is_some()),
        ] {
            if present && !allowed.contains(&key) {
                return Err(self.loc.err(
                    &p(key),
                    format!(
                        "is not a parameter of kind \"{}\" (it takes {})",
                        o.kind,
                        allowed.join(", ")
                    ),
                ));
            }
            if !present && allowed.contains(&key) {
                return Err(self
                    .loc
                    .err(&p("kind"), format!("kind \"{}\" needs `{key}`", o.kind)));
            }
        }
        let size = |s: &Self, n: usize| -> Result<Vec<f64>, SceneError> {
            let v = o.size.clone().expect("checked above");
            if v.len() != n {
                return Err(s.loc.err(
                    &p("size"),
                    format!("needs {n} numbers for kind \"{}\", got {}", o.kind, v.len()),
                ));
            }
            for (j, x) in v.iter().enumerate() {
                s.positive(&[K("objects"), I(i), K("size"), I(j)], *x)?;
            }
            Ok(v)
        };
        let material_path = [K("objects"), I(i)];
        let material = self.material(&material_path, o)?;
        let shape = match o.kind.as_str() {
            "quad" => {
                let s = size(self, 2)?;
                Shape::Quad {
                    width: s[0],
                    height: s[1],
                }
            }
            "box" => {
                let s = size(self, 3)?;
                Shape::Box {
                    size: DVec3::new(s[0], s[1], s[2]),
                }
            }
            "sphere" => Shape::Sphere {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
            },
            "cylinder" => Shape::Cylinder {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
                height: self.positive(&p("height"), o.height.unwrap_or(0.0))?,
            },
            "disc" => Shape::Disc {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
            },
            _ => {
                let rel = o.path.as_deref().expect("checked above");
                Shape::Mesh(Arc::new(self.mesh(&p("path"), rel, &material)?))
            }
        };
        let position = self.vec3(&p("position"), o.position.unwrap_or([0.0; 3]))?;
        let r = self.vec3(&p("rotation_deg"), o.rotation_deg.unwrap_or([0.0; 3]))?;
        let rotation = DQuat::from_rotation_z(r.z.to_radians())
            * DQuat::from_rotation_y(r.y.to_radians())
            * DQuat::from_rotation_x(r.x.to_radians());
        let scale = self.positive(&p("scale"), o.scale.unwrap_or(1.0))?;
        if let Some(t) = o.tessellation {
            if t == 0 || t > crate::tessellate::MAX_LEVEL {
                return Err(self.loc.err(
                    &p("tessellation"),
                    format!(
                        "must be between 1 and {}, got {t}",
                        crate::tessellate::MAX_LEVEL
                    ),
                ));
            }
        }
        let animation = match &o.animation {
            None => None,
            Some(a) => {
                let q = |k| [K("objects"), I(i), K("animation"), K(k)];
                Some(Animation {
                    spin_deg_per_frame: self.finite(
                        &q("spin_deg_per_frame"),
                        a.spin_deg_per_frame.unwrap_or(0.0),
                    )?,
                    axis: self.unit(&q("axis"), a.axis.unwrap_or([0.0, 0.0, 1.0]))?,
                    velocity: self.vec3(&q("velocity"), a.velocity.unwrap_or([0.0; 3]))?,
                })
            }
        };
        Ok(Object {
            name: o.name.clone().unwrap_or_else(|| format!("{}{}", o.kind, i)),
            id: i as u32,
            shape,
            position,
            rotation,
            scale,
            material,
            tessellation: o.tessellation,
            animation,
        })
    }

    fn material(&mut self, base: &[Seg], o: &ObjectDesc) -> Result<Material, SceneError> {
        let p = |k| {
            let mut v = base.to_vec();
            v.push(K(k));
            v
        };
        // `color` multiplies the pattern: a plain surface defaults to 0.8 grey, a texture or a
        // checker to 1 (it shows its own colours unless `color` tints it).
        let patterned = o.texture.is_some() || o.checker.is_some();
        let default = if patterned { [1.0; 3] } else { [0.8; 3] };
        let color = self.color(&p("color"), o.color.unwrap_or(default))?;
        let pattern = match (&o.texture, &o.checker) {
            (Some(_), Some(_)) => {
                return Err(self.loc.err(
                    &p("checker"),
                    "give either `texture` or `checker`, not both",
                ))
            }
            (Some(t), None) => Pattern::Image(self.texture(&p("texture"), t)?),
            (None, Some(c)) => {
                if c.cells == 0 {
                    return Err(self.loc.err(&p("checker"), "cells must be at least 1"));
                }
                let mut cp = p("checker");
                cp.push(K("colors"));
                let mut c0 = cp.clone();
                c0.push(I(0));
                let mut c1 = cp.clone();
                c1.push(I(1));
                Pattern::Checker {
                    colors: [self.color(&c0, c.colors[0])?, self.color(&c1, c.colors[1])?],
                    cells: c.cells,
                }
            }
            (None, None) => Pattern::Plain,
        };
        let lightmap = o
            .lightmap
            .as_ref()
            .map(|l| self.texture(&p("lightmap"), l))
            .transpose()?;
        Ok(Material {
            color,
            pattern,
            lightmap,
        })
    }

    /// Loads an OBJ (with its MTL, if any): faces fan-triangulated, every index, coordinate and
    /// face area checked, errors naming the OBJ file and line.
    fn mesh(
        &mut self,
        key: &[Seg],
        rel: &str,
        fallback: &Material,
    ) -> Result<TriangleMesh, SceneError> {
        let full = self.dir.join(rel);
        let file = full.display().to_string();
        let text = read_asset_text(&full, MAX_OBJ_BYTES)
            .map_err(|e| self.loc.err(key, format!("cannot read {file}: {e}")))?;
        // The line of every face statement, for messages.
        let face_lines: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with("f "))
            .map(|(n, _)| n + 1)
            .collect();
        if let Err((line, msg)) = check_obj_indices(&text) {
            return Err(SceneError::File {
                file: format!("{file}:{line}"),
                message: msg,
            }
            .with_key(self, key));
        }
        let opts = tobj::LoadOptions {
            triangulate: false,
            single_index: true,
            ..Default::default()
        };
        // The OBJ is parsed from the text already read (capped); its material libraries are
        // read with the same cap, relative to the OBJ's folder.
        let obj_dir = full.parent().unwrap_or(Path::new(".")).to_path_buf();
        let (models, mats) = tobj::load_obj_buf(&mut text.as_bytes(), &opts, |mtl| {
            let mtl_text = read_asset_text(&obj_dir.join(mtl), MAX_OBJ_BYTES)
                .map_err(|_| tobj::LoadError::OpenFileFailed)?;
            tobj::load_mtl_buf(&mut mtl_text.as_bytes())
        })
        .map_err(|e| {
            SceneError::File {
                file: file.clone(),
                message: format!("invalid OBJ: {e}"),
            }
            .with_key(self, key)
        })?;
        let mut materials = vec![fallback.clone()];
        if let Err(e) = &mats {
            if text.lines().any(|l| l.trim_start().starts_with("mtllib")) {
                self.warnings.push(format!(
                    "{file}: its material library could not be read ({e}); the object's own material is used"
                ));
            }
        }
        if let Ok(mats) = mats {
            for m in mats {
                let color = m.diffuse.map_or(fallback.color, |d| {
                    DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64)
                });
                let pattern = match &m.diffuse_texture {
                    Some(t) => {
                        let tp = obj_dir.join(t);
                        let rel = tp
                            .strip_prefix(&self.dir)
                            .unwrap_or(&tp)
                            .to_string_lossy()
                            .into_owned();
                        Pattern::Image(self.texture(key, &rel)?)
                    }
                    None => Pattern::Plain,
                };
                materials.push(Material {
                    color,
                    pattern,
                    lightmap: None,
                });
            }
        }
        let mut out = TriangleMesh {
            materials,
            ..Default::default()
        };
        let mut face_index = 0usize;
        let mut warned_uv = false;
        for model in &models {
            let mesh = &model.mesh;
            let nv = mesh.positions.len() / 3;
            let at = |s: &Self, face: usize, msg: String| {
                SceneError::File {
                    file: format!("{file}:{}", face_lines.get(face).copied().unwrap_or(0)),
                    message: msg,
                }
                .with_key(s, key)
            };
            let vert = |k: usize| {
                DVec3::new(
                    mesh.positions[3 * k] as f64,
                    mesh.positions[3 * k + 1] as f64,
                    mesh.positions[3 * k + 2] as f64,
                )
            };
            let uv = |k: usize| {
                if mesh.texcoords.len() >= 2 * (k + 1) {
                    [
                        mesh.texcoords[2 * k] as f64,
                        mesh.texcoords[2 * k + 1] as f64,
                    ]
                } else {
                    [0.0, 0.0]
                }
            };
            let arities: Vec<u32> = if mesh.face_arities.is_empty() {
                vec![3; mesh.indices.len() / 3]
            } else {
                mesh.face_arities.clone()
            };
            let mat = mesh.material_id.map_or(0, |m| m as u32 + 1);
            if mesh.texcoords.is_empty() && out.materials[mat as usize].is_textured() && !warned_uv
            {
                self.warnings
                    .push(format!("{file}: a textured material on faces without uv"));
                warned_uv = true;
            }
            let mut start = 0usize;
            for &n in &arities {
                let idx = &mesh.indices[start..start + n as usize];
                start += n as usize;
                if n < 3 {
                    return Err(at(
                        self,
                        face_index,
                        format!("face {} has {n} vertices (needs 3 or more)", face_index + 1),
                    ));
                }
                for &k in idx {
                    if k as usize >= nv {
                        return Err(at(
                            self,
                            face_index,
                            format!(
                                "face {} uses vertex {} but the file has {nv}",
                                face_index + 1,
                                k + 1
                            ),
                        ));
                    }
                    if !vert(k as usize).is_finite() {
                        return Err(at(
                            self,
                            face_index,
                            format!(
                                "face {} uses vertex {} with a non-finite coordinate",
                                face_index + 1,
                                k + 1
                            ),
                        ));
                    }
                }
                for j in 1..idx.len() - 1 {
                    let (a, b, c) = (idx[0] as usize, idx[j] as usize, idx[j + 1] as usize);
                    let tri = [vert(a), vert(b), vert(c)];
                    let area = 0.5 * (tri[1] - tri[0]).cross(tri[2] - tri[0]).length();
                    let extent = (tri[1] - tri[0]).length().max((tri[2] - tri[0]).length());
                    if !(area > 1e-12 * extent * extent) {
                        return Err(at(
                            self,
                            face_index,
                            format!("face {} has zero area", face_index + 1),
                        ));
                    }
                    out.positions.push(tri);
                    out.uvs.push([uv(a), uv(b), uv(c)]);
                    out.material.push(mat);
                }
                face_index += 1;
            }
        }
        if out.positions.is_empty() {
            return Err(self.loc.err(key, format!("{file} has no faces")));
        }
        Ok(out)
    }

    fn emitter(&self, e: &ParticlesDesc) -> Result<Emitter, SceneError> {
        let p = |k| [K("particles"), K(k)];
        let spread = self.finite(&p("spread_deg"), e.spread_deg)?;
        if !(0.0..=180.0).contains(&spread) {
            return Err(self.loc.err(
                &p("spread_deg"),
                format!("must be between 0 and 180, got {spread}"),
            ));
        }
        let rate = self.positive(&p("rate_per_frame"), e.rate_per_frame)?;
        let life = self.positive(&p("lifetime_frames"), e.lifetime_frames)?;
        if rate * life > 1e6 {
            return Err(self.loc.err(
                &p("rate_per_frame"),
                format!(
                    "rate × lifetime = {:.0} live particles exceeds the limit of 1000000",
                    rate * life
                ),
            ));
        }
        Ok(Emitter {
            position: self.vec3(&p("position"), e.position)?,
            direction: self.unit(&p("direction"), e.direction)?,
            spread_deg: spread,
            speed: {
                let s = self.finite(&p("speed"), e.speed)?;
                if s < 0.0 {
                    return Err(self.loc.err(&p("speed"), "must be ≥ 0"));
                }
                s
            },
            rate_per_frame: rate,
            lifetime_frames: life,
            size: self.positive(&p("size"), e.size)?,
            color: self.color(&p("color"), e.color)?,
            gravity: self.vec3(&p("gravity"), e.gravity.unwrap_or([0.0; 3]))?,
            seed: e.seed,
        })
    }

    fn light(&self, i: usize, l: &LightDesc) -> Result<Light, SceneError> {
        let p = |k| [K("lights"), I(i), K(k)];
        let kind =
            match l.kind.as_str() {
                "point" => LightKind::Point(self.vec3(
                    &p("position"),
                    l.position.ok_or_else(|| {
                        self.loc.err(&p("kind"), "a point light needs `position`")
                    })?,
                )?),
                "directional" => LightKind::Directional(self.unit(
                    &p("direction"),
                    l.direction.ok_or_else(|| {
                        self.loc
                            .err(&p("kind"), "a directional light needs `direction`")
                    })?,
                )?),
                other => {
                    return Err(self.loc.err(
                        &p("kind"),
                        format!("unknown light kind \"{other}\" (expected point or directional)"),
                    ))
                }
            };
        let intensity = self.finite(&p("intensity"), l.intensity)?;
        if intensity < 0.0 {
            return Err(self.loc.err(&p("intensity"), "must be ≥ 0"));
        }
        let color = self.color(&p("color"), l.color.unwrap_or([1.0; 3]))?;
        Ok(Light {
            kind,
            intensity: color * intensity,
            shadows: l.shadows,
        })
    }
}

impl SceneError {
    /// Prefixes the scene key that referenced a failing asset.
    fn with_key(self, b: &Builder, key: &[Seg]) -> Self {
        match self {
            SceneError::File { file, message } => {
                let SceneError::At {
                    file: scene,
                    line,
                    column,
                    key,
                    ..
                } = b.loc.err(key, "")
                else {
                    unreachable!()
                };
                SceneError::File {
                    file,
                    message: format!("{message} (referenced by {key} at {scene}:{line}:{column})"),
                }
            }
            other => other,
        }
    }
}

/// Checks every face index of an OBJ against the vertices declared before it (1-based, negative =
/// relative), so that a bad index is reported with its line: `(line, message)`.
fn check_obj_indices(text: &str) -> Result<(), (usize, String)> {
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    let mut faces = 0usize;
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => nv += 1,
            Some("vt") => nvt += 1,
            Some("vn") => nvn += 1,
            Some("f") => {
                faces += 1;
                for w in words {
                    for (slot, part) in w.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let (count, what) = match slot {
                            0 => (nv, "vertex"),
                            1 => (nvt, "texture coordinate"),
                            _ => (nvn, "normal"),
                        };
                        let k: i64 = part.parse().map_err(|_| {
                            (n + 1, format!("face {faces}: \"{w}\" is not a valid index"))
                        })?;
                        let resolved = if k < 0 { count + k + 1 } else { k };
                        if resolved < 1 || resolved > count {
                            return Err((
                                n + 1,
                                format!("face {faces} uses {what} {k} but the file has {count}"),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The most bytes a scene file may have (the shipped ones are under 3 kB; the TOML parser holds
/// several times its input).
pub const MAX_SCENE_BYTES: u64 = 4 << 20;

/// The most bytes an OBJ or MTL file may have: 64 MiB of OBJ text is about 1.7 M triangles,
/// which load into about 0.7 GiB ([`crate::limits`] then counts them against the memory budget).
pub const MAX_OBJ_BYTES: u64 = 64 << 20;

/// A text file's contents: a regular file of at most `limit` bytes (a device such as
/// `/dev/zero`, a directory or a larger file is refused before it is read).
fn read_asset_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    if meta.len() > limit {
        return Err(std::io::Error::other(format!(
            "{} bytes, above the limit of {limit}",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "it grew past the limit of {limit} bytes while being read"
        )));
    }
    Ok(text)
}
