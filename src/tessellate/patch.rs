//! The simple pieces objects split into ([`Patch`]), their parametrisation, and the cells a
//! level gives them.

use super::*;

/// One simple piece of an object, a patch over `[0, 1]²` (or the unit triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Patch {
    /// `origin + s du + t dv` (planar), uv = (s, t).
    Quad { origin: DVec3, du: DVec3, dv: DVec3 },
    /// Cube face `face` (0..6: +x, −x, +y, −y, +z, −z) projected onto the sphere of `radius`.
    SphereFace { face: u8, radius: f64 },
    /// Quarter `q` (0..4) of a cylinder's side, azimuth `[q π/2, (q+1) π/2]`, height `[0, h]`.
    CylinderSide {
        quarter: u8,
        radius: f64,
        height: f64,
    },
    /// A disc at height `z` with normal `±z` (`up`), the square `[−1, 1]²` mapped onto it by the
    /// elliptical grid mapping `x = u √(1 − v²/2)`, `y = v √(1 − u²/2)`.
    Disc { radius: f64, z: f64, up: bool },
    /// A mesh triangle (corners, corner uvs), lattice of barycentric coordinates.
    Triangle {
        corners: [DVec3; 3],
        uvs: [[f64; 2]; 3],
        material: u32,
    },
}

/// A surface sample: position, unit normal (object frame), uv.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub position: DVec3,
    pub normal: DVec3,
    pub uv: [f64; 2],
}

impl Patch {
    /// The patch at parameters `(s, t) ∈ [0, 1]²` (for a triangle, barycentrics `(s, t)` of
    /// corners 1 and 2 with `s + t ≤ 1`).
    pub fn eval(&self, s: f64, t: f64) -> Sample {
        match *self {
            Patch::Quad { origin, du, dv } => Sample {
                position: origin + du * s + dv * t,
                normal: du.cross(dv).normalize(),
                uv: [s, t],
            },
            Patch::SphereFace { face, radius } => {
                let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
                let c = match face {
                    0 => DVec3::new(1.0, a, b),
                    1 => DVec3::new(-1.0, -a, b),
                    2 => DVec3::new(-a, 1.0, b),
                    3 => DVec3::new(a, -1.0, b),
                    4 => DVec3::new(a, b, 1.0),
                    _ => DVec3::new(a, -b, -1.0),
                };
                let n = c.normalize();
                Sample {
                    position: n * radius,
                    normal: n,
                    uv: [s, t],
                }
            }
            Patch::CylinderSide {
                quarter,
                radius,
                height,
            } => {
                let phi = (quarter as f64 + s) * FRAC_PI_2;
                let n = DVec3::new(phi.cos(), phi.sin(), 0.0);
                Sample {
                    position: n * radius + DVec3::Z * (t * height),
                    normal: n,
                    uv: [(quarter as f64 + s) / 4.0, t],
                }
            }
            Patch::Disc { radius, z, up } => {
                let (u, v) = (2.0 * s - 1.0, 2.0 * t - 1.0);
                let (u, v) = if up { (u, v) } else { (v, u) }; // keep the winding outward
                let x = u * (1.0 - 0.5 * v * v).sqrt();
                let y = v * (1.0 - 0.5 * u * u).sqrt();
                Sample {
                    position: DVec3::new(x * radius, y * radius, z),
                    normal: if up { DVec3::Z } else { -DVec3::Z },
                    uv: [0.5 * (x + 1.0), 0.5 * (y + 1.0)],
                }
            }
            Patch::Triangle { corners, uvs, .. } => {
                let w = 1.0 - s - t;
                let uv = [
                    w * uvs[0][0] + s * uvs[1][0] + t * uvs[2][0],
                    w * uvs[0][1] + s * uvs[1][1] + t * uvs[2][1],
                ];
                Sample {
                    position: corners[0] * w + corners[1] * s + corners[2] * t,
                    normal: (corners[1] - corners[0])
                        .cross(corners[2] - corners[0])
                        .normalize(),
                    uv,
                }
            }
        }
    }

    /// Side lengths `(along s, along t)` of the patch, for the aspect split.
    pub(super) fn side_lengths(&self) -> (f64, f64) {
        match *self {
            Patch::Quad { du, dv, .. } => (du.length(), dv.length()),
            Patch::SphereFace { .. } | Patch::Disc { .. } | Patch::Triangle { .. } => (1.0, 1.0),
            Patch::CylinderSide { radius, height, .. } => (radius * FRAC_PI_2, height),
        }
    }

    pub fn is_triangle(&self) -> bool {
        matches!(self, Patch::Triangle { .. })
    }

    /// Whether the patch is planar (its tessellation reproduces the surface exactly).
    pub fn is_planar(&self) -> bool {
        matches!(
            self,
            Patch::Quad { .. } | Patch::Disc { .. } | Patch::Triangle { .. }
        )
    }
}

/// The simple pieces of a shape, in the object's frame.
pub fn patches(shape: &Shape) -> Vec<Patch> {
    match shape {
        Shape::Quad { width, height } => vec![Patch::Quad {
            origin: DVec3::new(-0.5 * width, -0.5 * height, 0.0),
            du: DVec3::X * *width,
            dv: DVec3::Y * *height,
        }],
        Shape::Box { size } => {
            let h = *size * 0.5;
            // For each face: origin corner and edges with du × dv along the outward normal.
            let faces = [
                (
                    DVec3::new(h.x, -h.y, -h.z),
                    DVec3::Y * size.y,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, h.y, -h.z),
                    -DVec3::Y * size.y,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(h.x, h.y, -h.z),
                    -DVec3::X * size.x,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, -h.y, -h.z),
                    DVec3::X * size.x,
                    DVec3::Z * size.z,
                ),
                (
                    DVec3::new(-h.x, -h.y, h.z),
                    DVec3::X * size.x,
                    DVec3::Y * size.y,
                ),
                (
                    DVec3::new(-h.x, h.y, -h.z),
                    DVec3::X * size.x,
                    -DVec3::Y * size.y,
                ),
            ];
            faces
                .iter()
                .map(|&(origin, du, dv)| Patch::Quad { origin, du, dv })
                .collect()
        }
        Shape::Sphere { radius } => (0..6)
            .map(|face| Patch::SphereFace {
                face,
                radius: *radius,
            })
            .collect(),
        Shape::Cylinder { radius, height } => {
            let mut v: Vec<Patch> = (0..4)
                .map(|quarter| Patch::CylinderSide {
                    quarter,
                    radius: *radius,
                    height: *height,
                })
                .collect();
            v.push(Patch::Disc {
                radius: *radius,
                z: 0.0,
                up: false,
            });
            v.push(Patch::Disc {
                radius: *radius,
                z: *height,
                up: true,
            });
            v
        }
        Shape::Disc { radius } => vec![Patch::Disc {
            radius: *radius,
            z: 0.0,
            up: true,
        }],
        Shape::Mesh(m) => m
            .positions
            .iter()
            .zip(&m.uvs)
            .zip(&m.material)
            .map(|((c, uv), mat)| Patch::Triangle {
                corners: *c,
                uvs: *uv,
                material: *mat,
            })
            .collect(),
    }
}

/// Grid cells `(n_s, n_t)` of a patch at level `n` (near-square cells).
pub fn grid_cells(patch: &Patch, n: u32) -> (u32, u32) {
    if patch.is_triangle() {
        return (n, n);
    }
    let (ls, lt) = patch.side_lengths();
    let r = (ls / lt).sqrt();
    let ns = ((n as f64 * r).round() as u32).max(1);
    let nt = ((n as f64 / r).round() as u32).max(1);
    (ns, nt)
}

/// Vertices and triangles of a patch tessellated with `cells` (saturating: an estimate, never a
/// wrapped count).
pub fn patch_counts(patch: &Patch, cells: (u32, u32)) -> (u64, u64) {
    let (a, b) = (cells.0 as u64, cells.1 as u64);
    if patch.is_triangle() {
        ((a + 1).saturating_mul(a + 2) / 2, a.saturating_mul(a))
    } else {
        (
            (a + 1).saturating_mul(b + 1),
            a.saturating_mul(b).saturating_mul(2),
        )
    }
}
