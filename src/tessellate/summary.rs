//! What `catoptric check` prints about a scene.

use super::*;

/// What `catoptric check` prints about a scene.
#[derive(Clone, Debug, Serialize)]
pub struct SceneSummary {
    pub name: String,
    pub frames: u32,
    pub resolution: [u32; 2],
    pub mirror: String,
    pub objects: usize,
    /// The objects' own triangles (what the reference traces; curved primitives at level 32).
    pub triangles: usize,
    pub pieces: usize,
    pub virtual_vertices: usize,
    pub virtual_triangles: usize,
    pub cpvv_vertices: usize,
    pub particles_max: usize,
    pub lights: usize,
    pub effects: Vec<&'static str>,
    pub warnings: Vec<String>,
}

impl SceneSummary {
    pub fn of(scene: &Scene, mesh: &VirtualMesh) -> Self {
        let particles_max = scene.emitter.as_ref().map_or(0, |e| {
            (0..scene.frames)
                .map(|f| e.particles_at(f).len())
                .max()
                .unwrap_or(0)
        });
        Self {
            name: scene.name.clone(),
            frames: scene.frames,
            resolution: [scene.camera.width, scene.camera.height],
            mirror: format!(
                "{:?} A={} B={} C={}, z ∈ [{}, {}], {:?} face",
                scene.mirror.quadric.kind(),
                scene.mirror.quadric.a,
                scene.mirror.quadric.b,
                scene.mirror.quadric.c,
                scene.mirror.extent.z_min,
                scene.mirror.extent.z_max,
                scene.mirror.face
            ),
            objects: scene.objects.len(),
            triangles: object_triangles(scene, 0, REFERENCE_CURVED_LEVEL).len(),
            pieces: mesh.pieces.len(),
            virtual_vertices: mesh.vertex_count(),
            virtual_triangles: mesh.triangles.len(),
            cpvv_vertices: mesh.cpvv_count(),
            particles_max,
            lights: scene.lights.len(),
            effects: scene.effects().names(),
            warnings: scene.warnings.clone(),
        }
    }
}

impl std::fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "scene       {}", self.name)?;
        writeln!(
            f,
            "frames      {}  at {} × {} px",
            self.frames, self.resolution[0], self.resolution[1]
        )?;
        writeln!(f, "mirror      {}", self.mirror)?;
        writeln!(
            f,
            "objects     {} ({} triangles, {} lights)",
            self.objects, self.triangles, self.lights
        )?;
        writeln!(
            f,
            "virtual     {} vertices, {} triangles in {} pieces; CPVV {} ({:.1} %)",
            self.virtual_vertices,
            self.virtual_triangles,
            self.pieces,
            self.cpvv_vertices,
            100.0 * self.cpvv_vertices as f64 / self.virtual_vertices.max(1) as f64
        )?;
        if self.particles_max > 0 {
            writeln!(f, "particles   up to {} live", self.particles_max)?;
        }
        let effects = if self.effects.is_empty() {
            "none (flat colours, static)".to_string()
        } else {
            self.effects.join(", ")
        };
        writeln!(f, "effects     {effects}")?;
        for w in &self.warnings {
            writeln!(f, "warning     {w}")?;
        }
        Ok(())
    }
}
