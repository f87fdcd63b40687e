//! The scene's tessellation and CPVV settings (what `[tessellation]` and `[cpvv]` hold; the
//! rule that uses them is [`crate::tessellate`]'s), and the limits every level and cap is checked
//! against.

use serde::Serialize;

/// Tessellation knobs (the rule is in [`crate::tessellate`]'s module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TessellationParams {
    /// Cells per side of a piece far from the mirror (the paper's 4).
    pub base_level: u32,
    /// Distance (scene units) below which pieces get finer, as `falloff / d`.
    pub falloff_distance: f64,
    /// The finest level.
    pub max_level: u32,
    /// The most virtual vertices a scene may have; more is refused up front (the error rule
    /// stops refining there, and says so).
    pub vertex_cap: u64,
    /// Which rule places the vertices.
    pub rule: Rule,
    /// The error rule's bound on an edge's or triangle's interpolation error on the screen (px).
    pub target_px: f64,
}

impl TessellationParams {
    /// The error rule's target (px), `None` under the distance rule.
    pub fn error_target(&self) -> Option<f64> {
        (self.rule == Rule::Error).then_some(self.target_px)
    }
}

/// How the virtual objects are tessellated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// The paper's: each piece's level from its distance to the mirror.
    Distance,
    /// Every piece at `base_level`, then split for the camera where the exact image of an
    /// edge's midpoint (or a triangle's centre) lies more than `target_px` from the interpolated
    /// one ([`crate::tessellate::refine`]); the forward renderer refines again as the view
    /// changes, when CPVV refreshes.
    Error,
}

impl Default for TessellationParams {
    fn default() -> Self {
        Self {
            base_level: 4,
            falloff_distance: 2.0,
            max_level: 64,
            vertex_cap: 4_000_000,
            rule: Rule::Distance,
            target_px: 0.25,
        }
    }
}

/// CPVV policy: constant vertices every frame, the others every `refresh_every` frames and
/// whenever the camera has moved more than `move_threshold` (scene units; 0 = off) since they
/// were last projected. Disabled: every vertex every frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CpvvParams {
    pub enabled: bool,
    pub refresh_every: u32,
    pub move_threshold: f64,
}

impl Default for CpvvParams {
    fn default() -> Self {
        Self {
            enabled: true,
            refresh_every: 8,
            move_threshold: 0.0,
        }
    }
}

/// The highest tessellation level anything accepts (scene files, `--levels`, `--tessellation`):
/// a 4096 × 4096 lattice is 16.8 M vertices, beyond any vertex cap.
pub const MAX_LEVEL: u32 = 4096;

/// The highest `vertex_cap` a scene may set: 16 M virtual vertices (about 1.5 GiB of per-vertex
/// state in the forward renderer).
pub const MAX_VERTEX_CAP: u64 = 16_000_000;

/// The smallest `tessellation.target_px` accepted: below it the bound is finer than the solvers'
/// f64 image error on a large screen and refinement would only stop at the vertex cap.
pub const MIN_TARGET_PX: f64 = 0.01;
