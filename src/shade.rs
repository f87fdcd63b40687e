//! Shading, shared by both renderers so that a colour difference is never a model difference:
//! the albedo of the material at the surface point's uv times the light, computed only for the
//! effects the scene declares.
//!
//! ```text
//! no lights:  L = albedo(uv)
//! lights:     L = albedo(uv) · (k_a + Σ_l V_l · I_l · max(0, n'·l̂) / d_l²)      (d_l = 1 for directional)
//! ```
//!
//! with `n'` the normal turned toward the viewer (surfaces are two-sided), ambient `k_a = 0.1`,
//! and `V_l` the shadow-ray visibility, traced only for lights with `shadows = true`.

use crate::scene::{LightKind, Material, Scene, Shape};
use glam::DVec3;

/// Ambient term when the scene has lights.
pub const AMBIENT: f64 = 0.1;

/// A shaded surface point.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub position: DVec3,
    /// Unit (interpolated) normal.
    pub normal: DVec3,
    pub uv: [f64; 2],
    /// Object index (`objects.len()` = particles).
    pub object: u32,
    /// Mesh material (0 = the object's own).
    pub material: u32,
}

/// Whether a segment toward a light is blocked (objects and the mirror).
pub trait Occluder: Sync {
    fn occluded(&self, origin: DVec3, direction: DVec3, max_t: f64) -> bool;
}

/// The scene's materials and lights.
pub struct Shader<'a> {
    pub scene: &'a Scene,
    pub occluder: Option<&'a dyn Occluder>,
    /// Shadow rays traced so far.
    pub shadow_rays: std::sync::atomic::AtomicU64,
}

impl<'a> Shader<'a> {
    pub fn new(scene: &'a Scene, occluder: Option<&'a dyn Occluder>) -> Self {
        Self {
            scene,
            occluder,
            shadow_rays: std::sync::atomic::AtomicU64::new(0),
        }
    }

    fn material(&self, sp: &SurfacePoint) -> Option<&'a Material> {
        let obj = self.scene.objects.get(sp.object as usize)?;
        Some(match &obj.shape {
            Shape::Mesh(m) => m
                .materials
                .get(sp.material as usize)
                .unwrap_or(&obj.material),
            _ => &obj.material,
        })
    }

    /// Radiance leaving `sp` toward `viewer` (the camera, or the mirror point that sees it).
    pub fn radiance(&self, sp: &SurfacePoint, viewer: DVec3) -> DVec3 {
        let albedo = match self.material(sp) {
            Some(m) => m.albedo(sp.uv[0], sp.uv[1]),
            None => self.scene.emitter.as_ref().map_or(DVec3::ONE, |e| e.color),
        };
        if self.scene.lights.is_empty() {
            return albedo;
        }
        let n = if sp.normal.dot(viewer - sp.position) >= 0.0 {
            sp.normal
        } else {
            -sp.normal
        };
        let mut light = DVec3::splat(AMBIENT);
        for l in &self.scene.lights {
            let (dir, dist) = match l.kind {
                LightKind::Point(p) => {
                    let v = p - sp.position;
                    let d = v.length();
                    (v / d, d)
                }
                LightKind::Directional(d) => (-d, f64::INFINITY),
            };
            let cos = n.dot(dir);
            if cos <= 0.0 {
                continue;
            }
            if l.shadows {
                if let Some(occ) = self.occluder {
                    self.shadow_rays
                        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let eps = 1e-7 * (1.0 + sp.position.abs().max_element());
                    if occ.occluded(sp.position + n * eps, dir, dist) {
                        continue;
                    }
                }
            }
            let falloff = if dist.is_finite() {
                1.0 / (dist * dist)
            } else {
                1.0
            };
            light += l.intensity * (cos * falloff);
        }
        albedo * light
    }
}
