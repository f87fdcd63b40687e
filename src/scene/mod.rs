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
mod build;
pub mod camera;
pub mod desc;
mod locate;
mod obj;
mod objects;
pub mod params;
pub mod texture;

use obj::read_asset_text;
pub use obj::{MAX_OBJ_BYTES, MAX_SCENE_BYTES};

pub use camera::{Camera, CameraPath};
pub use texture::{Environment, Material, Pattern, Texture};

use crate::error::SceneError;
use crate::quadric::{Face, Mirror, Sheet};
use desc::*;
use glam::{DAffine3, DQuat, DVec3};
use locate::{Locator, Seg};
use params::{CpvvParams, TessellationParams};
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
    /// The scene under the error rule at `target_px` (its other tessellation settings kept):
    /// the error-rule rows of the report, the sweep and the benchmark.
    pub fn with_error_rule(&self, target_px: f64) -> Scene {
        let mut s = self.clone();
        s.tessellation.rule = params::Rule::Error;
        s.tessellation.target_px = target_px;
        s
    }

    /// The scene tessellated at base level `level`, its maximum level at least twice the base
    /// so that the distance rule still refines near the mirror: the sweeps' rows, `render
    /// --base-level`, the viewer's level keys.
    pub fn with_base_level(&self, level: u32) -> Scene {
        let mut s = self.clone();
        s.tessellation.base_level = level;
        s.tessellation.max_level = s.tessellation.max_level.max(level.saturating_mul(2));
        s
    }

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
