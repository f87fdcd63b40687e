//! The scene file as written (serde, TOML): every table rejects unknown keys. These types are the
//! file's grammar only; [`super::Scene::load`] validates them into a [`super::Scene`].

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub name: Option<String>,
    /// Frames of the animation / camera path (default 1).
    pub frames: Option<u32>,
    pub camera: CameraDesc,
    pub mirror: MirrorDesc,
    #[serde(default)]
    pub objects: Vec<ObjectDesc>,
    pub particles: Option<ParticlesDesc>,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    pub environment: Option<EnvironmentDesc>,
    #[serde(default)]
    pub tessellation: TessellationDesc,
    #[serde(default)]
    pub cpvv: CpvvDesc,
    #[serde(default)]
    pub expect: ExpectDesc,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub up: Option<[f64; 3]>,
    pub fov_y_deg: f64,
    /// `[width, height]` in pixels.
    pub resolution: [u64; 2],
    pub orbit: Option<OrbitDesc>,
    pub keyframes: Option<Vec<KeyframeDesc>>,
}

/// A circular camera path around `center` at `radius`, `height` above it, looking at `center`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitDesc {
    pub center: [f64; 3],
    pub radius: f64,
    pub height: f64,
    pub start_deg: Option<f64>,
    pub degrees_per_frame: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeDesc {
    pub frame: f64,
    pub eye: [f64; 3],
    pub target: [f64; 3],
}

/// The mirror: `shape` and its parameters (`radius`; `along`, `across`; `focal_length`, `depth`;
/// `a`, `b`, `sheet`, `depth`; or raw `coefficients = [A, B, C]` with `z_range`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorDesc {
    pub shape: String,
    pub radius: Option<f64>,
    pub along: Option<f64>,
    pub across: Option<f64>,
    pub focal_length: Option<f64>,
    pub depth: Option<f64>,
    pub a: Option<f64>,
    pub b: Option<f64>,
    pub sheet: Option<String>,
    pub coefficients: Option<[f64; 3]>,
    pub z_range: Option<[f64; 2]>,
    pub aperture: Option<f64>,
    /// World position of the mirror frame's origin.
    pub position: Option<[f64; 3]>,
    /// World direction of the mirror's axis (its frame's z), default +z.
    pub axis: Option<[f64; 3]>,
    /// `"positive"` (σ = +1, default) or `"negative"`.
    pub face: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    pub name: Option<String>,
    /// `quad`, `box`, `sphere`, `cylinder`, `disc` or `mesh`.
    pub kind: String,
    /// quad: `[width, height]`; box: `[x, y, z]`.
    pub size: Option<Vec<f64>>,
    pub radius: Option<f64>,
    pub height: Option<f64>,
    /// mesh: an OBJ file (relative to the scene file).
    pub path: Option<String>,
    pub position: Option<[f64; 3]>,
    /// Rotation about x, then y, then z (degrees).
    pub rotation_deg: Option<[f64; 3]>,
    pub scale: Option<f64>,
    /// Linear RGB albedo, multiplying `texture` or `checker` when one is given. Default 0.8
    /// grey on a plain surface, 1 (the pattern's own colours) on a patterned one.
    pub color: Option<[f64; 3]>,
    pub texture: Option<String>,
    pub checker: Option<CheckerDesc>,
    pub lightmap: Option<String>,
    /// Fixed tessellation level for this object (overrides the distance rule).
    pub tessellation: Option<u32>,
    pub animation: Option<AnimationDesc>,
}

/// A procedural checkerboard: `cells` squares across the uv unit square.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckerDesc {
    pub colors: [[f64; 3]; 2],
    pub cells: u32,
}

/// Rigid animation: a spin about `axis` through the object's position, and a drift.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnimationDesc {
    pub spin_deg_per_frame: Option<f64>,
    pub axis: Option<[f64; 3]>,
    pub velocity: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesDesc {
    pub position: [f64; 3],
    pub direction: [f64; 3],
    pub spread_deg: f64,
    /// Scene units per frame.
    pub speed: f64,
    pub rate_per_frame: f64,
    pub lifetime_frames: f64,
    pub size: f64,
    pub color: [f64; 3],
    pub gravity: Option<[f64; 3]>,
    pub seed: u64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    /// `point` or `directional`.
    pub kind: String,
    pub position: Option<[f64; 3]>,
    /// For a directional light: the direction the light travels.
    pub direction: Option<[f64; 3]>,
    pub intensity: f64,
    pub color: Option<[f64; 3]>,
    #[serde(default)]
    pub shadows: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    pub color: Option<[f64; 3]>,
    /// A latitude–longitude map (EXR, PNG or JPEG), z up.
    pub map: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TessellationDesc {
    pub base_level: u32,
    pub falloff_distance: f64,
    pub max_level: u32,
    pub vertex_cap: u64,
    pub rule: super::params::Rule,
    pub target_px: f64,
}

impl Default for TessellationDesc {
    fn default() -> Self {
        let d = super::params::TessellationParams::default();
        Self {
            base_level: d.base_level,
            falloff_distance: d.falloff_distance,
            max_level: d.max_level,
            vertex_cap: d.vertex_cap,
            rule: d.rule,
            target_px: d.target_px,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CpvvDesc {
    pub enabled: bool,
    pub refresh_every: u32,
    pub move_threshold: f64,
}

impl Default for CpvvDesc {
    fn default() -> Self {
        let d = super::params::CpvvParams::default();
        Self {
            enabled: d.enabled,
            refresh_every: d.refresh_every,
            move_threshold: d.move_threshold,
        }
    }
}

/// Accuracy bounds the scene must meet (checked by the report).
#[derive(Debug, Default, Deserialize, Clone, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectDesc {
    pub displacement_px_p95_max: Option<f64>,
    pub displacement_px_max: Option<f64>,
    pub crack_fraction_max: Option<f64>,
    pub object_mismatch_fraction_max: Option<f64>,
    pub psnr_db_min: Option<f64>,
    pub vertex_error_px_max: Option<f64>,
}
