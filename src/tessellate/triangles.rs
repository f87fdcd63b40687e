//! The scene's real triangles, as the ray-traced reference traces them.

use super::*;

/// A triangle of the scene's real geometry (world frame) with its shading attributes.
#[derive(Clone, Copy, Debug)]
pub struct RealTriangle {
    pub positions: [DVec3; 3],
    pub normals: [DVec3; 3],
    pub uvs: [[f64; 2]; 3],
    /// Object index (`objects.len()` = particles).
    pub object: u32,
    pub material: u32,
}

/// The objects' own triangles (world frame at `frame`), for the ray-traced reference: planar
/// pieces exactly (two triangles per quad, the mesh's triangles), curved primitives at the fixed
/// `curved_level` (vertices and normals on the analytic surface).
pub fn object_triangles(scene: &Scene, frame: u32, curved_level: u32) -> Vec<RealTriangle> {
    let mut out = Vec::new();
    for obj in &scene.objects {
        out.extend(triangles_of_object(obj, frame, curved_level));
    }
    out
}

/// One object's triangles at `frame`, as [`object_triangles`] makes them (its share of that
/// list, in the same order).
pub fn triangles_of_object(
    obj: &crate::scene::Object,
    frame: u32,
    curved_level: u32,
) -> Vec<RealTriangle> {
    let mut out = Vec::new();
    let world = obj.world_from_object(frame);
    let rot = obj.rotation_at(frame);
    for patch in patches(&obj.shape) {
        let n = match patch {
            Patch::Quad { .. } | Patch::Triangle { .. } => 1,
            _ => curved_level,
        };
        let mut m = VirtualMesh::default();
        append_patch(&mut m, &patch, grid_cells(&patch, n), obj.id, false);
        for t in &m.triangles {
            let k = t.map(|k| k as usize);
            out.push(RealTriangle {
                positions: k.map(|k| world.transform_point3(m.positions[k])),
                normals: k.map(|k| rot * m.normals[k]),
                uvs: k.map(|k| m.uvs[k]),
                object: obj.id,
                material: m.material[k[0]],
            });
        }
    }
    out
}

/// The particles alive at `frame` as camera-facing squares (corners counter-clockwise seen from
/// the camera, uv over the unit square), the same geometry for both renderers.
pub fn particle_quads(scene: &Scene, frame: u32) -> Vec<[Sample; 4]> {
    let Some(e) = &scene.emitter else {
        return Vec::new();
    };
    let (f, r, u) = scene.camera_at(frame).basis();
    e.particles_at(frame)
        .iter()
        .map(|p| {
            let h = 0.5 * p.size;
            let corner = |a: f64, b: f64, uv: [f64; 2]| Sample {
                position: p.center + r * (a * h) + u * (b * h),
                normal: -f,
                uv,
            };
            [
                corner(-1.0, -1.0, [0.0, 0.0]),
                corner(1.0, -1.0, [1.0, 0.0]),
                corner(1.0, 1.0, [1.0, 1.0]),
                corner(-1.0, 1.0, [0.0, 1.0]),
            ]
        })
        .collect()
}

/// How many triangles [`scene_triangles`] makes at any frame, without making them (saturating;
/// the particles counted at the most that can be alive).
pub fn reference_triangle_estimate(scene: &Scene) -> u64 {
    let objects = scene
        .objects
        .iter()
        .flat_map(|o| patches(&o.shape))
        .map(|patch| {
            let n = match patch {
                Patch::Quad { .. } | Patch::Triangle { .. } => 1,
                _ => REFERENCE_CURVED_LEVEL,
            };
            patch_counts(&patch, grid_cells(&patch, n)).1
        })
        .fold(0u64, u64::saturating_add);
    let particles = scene.emitter.as_ref().map_or(0, |e| e.max_alive());
    objects.saturating_add(particles.saturating_mul(2))
}

/// All triangles the reference traces at `frame`: the objects' and the particles'.
pub fn scene_triangles(scene: &Scene, frame: u32) -> Vec<RealTriangle> {
    let mut tris = object_triangles(scene, frame, REFERENCE_CURVED_LEVEL);
    tris.extend(particle_triangles(scene, frame));
    tris
}

/// The particles' share of [`scene_triangles`] (two triangles per square, after the objects').
pub fn particle_triangles(scene: &Scene, frame: u32) -> Vec<RealTriangle> {
    let particles = scene.objects.len() as u32;
    let mut tris = Vec::new();
    for q in particle_quads(scene, frame) {
        for idx in [[0, 1, 2], [0, 2, 3]] {
            tris.push(RealTriangle {
                positions: idx.map(|k| q[k].position),
                normals: idx.map(|k| q[k].normal),
                uvs: idx.map(|k| q[k].uv),
                object: particles,
                material: 0,
            });
        }
    }
    tris
}

/// Level at which curved primitives are triangulated for the ray-traced reference.
pub const REFERENCE_CURVED_LEVEL: u32 = 32;
