//! Quadric mirrors `F(X) = x² + y² + A z² + B z − C = 0`, in the mirror's own frame (axis = z).
//!
//! A [`Mirror`] is a [`Quadric`] with a pose (`world_from_mirror`, rigid), an [`Extent`] (a range of
//! heights z in the mirror frame, optionally an aperture radius) and a reflective [`Face`] σ.
//! Conventions follow Gonçalves 2010 \[GON10\] and the paper \[MNG13\] eq. (1):
//!
//! ```text
//! F(x, y, z) = x² + y² + A z² + B z − C          Q = [[1,0,0,0],[0,1,0,0],[0,0,A,B/2],[0,0,B/2,−C]]
//! n(X)       = ½ ∇F = (x, y, A z + B/2)          (not unit; points toward increasing F)
//! σ = +1: the face that ∇F points out of (outside of a sphere/ellipsoid, the convex side of a
//!         paraboloid or of a hyperboloid sheet); σ = −1: the other face.
//! ```
//!
//! Completing the square, `ρ² + A (z − z₀)² = K` with `z₀ = −B/(2A)`, `K = C + B²/(4A)` classifies
//! the surface: ellipsoid (A > 0, K > 0), paraboloid (A = 0, B ≠ 0), hyperboloid of two sheets
//! (A < 0, K < 0), of one sheet (A < 0, K > 0), cone (A < 0, K = 0), cylinder (A = 0, B = 0).

mod surface;

pub use surface::{RayHit, Surface};

use crate::error::GeometryError;
use glam::{DAffine3, DMat4, DVec3};
use serde::{Deserialize, Serialize};

/// The coefficients of `x² + y² + A z² + B z − C = 0` (mirror frame, scene units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quadric {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// What kind of surface a [`Quadric`] is (see the module docs for the classification).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QuadricKind {
    Sphere,
    ProlateEllipsoid,
    OblateEllipsoid,
    Paraboloid,
    HyperboloidTwoSheets,
    HyperboloidOneSheet,
    Cone,
    Cylinder,
    /// No real point (e.g. an ellipsoid with K < 0).
    Empty,
}

impl QuadricKind {
    /// Whether each connected sheet bounds a convex region, so that the σ = +1 face is convex and
    /// a point seen from it has at most one reflection point.
    pub fn is_convex(self) -> bool {
        matches!(
            self,
            Self::Sphere
                | Self::ProlateEllipsoid
                | Self::OblateEllipsoid
                | Self::Paraboloid
                | Self::HyperboloidTwoSheets
        )
    }
}

impl Quadric {
    pub fn new(a: f64, b: f64, c: f64) -> Self {
        Self { a, b, c }
    }

    /// `F(X)`; positive on the σ = +1 side.
    pub fn value(&self, p: DVec3) -> f64 {
        p.x * p.x + p.y * p.y + self.a * p.z * p.z + self.b * p.z - self.c
    }

    /// `n(X) = ½ ∇F = (x, y, A z + B/2)` (not normalised).
    pub fn normal(&self, p: DVec3) -> DVec3 {
        DVec3::new(p.x, p.y, self.a * p.z + 0.5 * self.b)
    }

    /// The symmetric 4×4 matrix Q with `X̃ᵀ Q X̃ = F(X)` for `X̃ = (x, y, z, 1)`.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_cols_array(&[
            1.0,
            0.0,
            0.0,
            0.0, //
            0.0,
            1.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            self.a,
            0.5 * self.b, //
            0.0,
            0.0,
            0.5 * self.b,
            -self.c,
        ])
    }

    /// `ρ²(z) = C − A z² − B z`, the squared radius of the horizontal section at height z.
    pub fn radius_squared_at(&self, z: f64) -> f64 {
        self.c - self.a * z * z - self.b * z
    }

    pub fn kind(&self) -> QuadricKind {
        let (a, b, c) = (self.a, self.b, self.c);
        if a == 0.0 {
            return if b != 0.0 {
                QuadricKind::Paraboloid
            } else if c > 0.0 {
                QuadricKind::Cylinder
            } else {
                QuadricKind::Empty
            };
        }
        let k = c + b * b / (4.0 * a);
        if a > 0.0 {
            if k <= 0.0 {
                QuadricKind::Empty
            } else if a == 1.0 {
                QuadricKind::Sphere
            } else if a < 1.0 {
                QuadricKind::ProlateEllipsoid
            } else {
                QuadricKind::OblateEllipsoid
            }
        } else if k < 0.0 {
            QuadricKind::HyperboloidTwoSheets
        } else if k > 0.0 {
            QuadricKind::HyperboloidOneSheet
        } else {
            QuadricKind::Cone
        }
    }

    /// The one bounded interval of [`Quadric::real_z_intervals`] (a sphere's or an ellipsoid's
    /// whole height), or `None` where the surface's real heights are unbounded or in two pieces:
    /// the z range a mirror defaults to when none is given.
    pub fn bounded_z_range(&self) -> Option<(f64, f64)> {
        match self.real_z_intervals().as_slice() {
            [(lo, hi)] if lo.is_finite() && hi.is_finite() => Some((*lo, *hi)),
            _ => None,
        }
    }

    /// The closed interval of heights where the surface has real points, `ρ²(z) ≥ 0`, as a list of
    /// at most two intervals (a two-sheet hyperboloid has two unbounded ones). Infinite ends are
    /// `±∞`.
    pub fn real_z_intervals(&self) -> Vec<(f64, f64)> {
        let (a, b, c) = (self.a, self.b, self.c);
        // ρ² = −A z² − B z + C ≥ 0
        if a == 0.0 {
            if b == 0.0 {
                return if c >= 0.0 {
                    vec![(f64::NEG_INFINITY, f64::INFINITY)]
                } else {
                    vec![]
                };
            }
            let z0 = c / b; // −B z + C ≥ 0
            return if b > 0.0 {
                vec![(f64::NEG_INFINITY, z0)]
            } else {
                vec![(z0, f64::INFINITY)]
            };
        }
        let roots = crate::roots::quadratic_roots(-a, -b, c);
        match (roots.len(), a > 0.0) {
            (2, true) => vec![(roots[0], roots[1])],
            (2, false) => vec![(f64::NEG_INFINITY, roots[0]), (roots[1], f64::INFINITY)],
            (_, true) => vec![],
            (_, false) => vec![(f64::NEG_INFINITY, f64::INFINITY)],
        }
    }
}

/// Which face of the quadric reflects: σ = +1 (`Positive`, the face ∇F points out of) or σ = −1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Face {
    #[default]
    Positive,
    Negative,
}

impl Face {
    /// σ as a number.
    pub fn sigma(self) -> f64 {
        match self {
            Face::Positive => 1.0,
            Face::Negative => -1.0,
        }
    }
}

/// The part of the quadric that is a mirror: heights `z_min ≤ z ≤ z_max` in the mirror frame and,
/// optionally, distance from the axis `ρ ≤ aperture_radius`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extent {
    pub z_min: f64,
    pub z_max: f64,
    pub aperture_radius: Option<f64>,
}

/// Which sheet of a two-sheet hyperboloid (`z ≥ e + a` or `z ≤ e − a`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sheet {
    Upper,
    Lower,
}

/// A quadric mirror: surface, pose, extent and reflective face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mirror {
    pub quadric: Quadric,
    pub extent: Extent,
    pub face: Face,
    /// Rigid transform from the mirror frame (axis = z) to world coordinates.
    pub world_from_mirror: DAffine3,
}

impl Mirror {
    /// A mirror from raw coefficients, validated: finite numbers, `z_min < z_max`, and real
    /// surface points inside the extent.
    pub fn new(quadric: Quadric, extent: Extent, face: Face) -> Result<Self, GeometryError> {
        let m = Self {
            quadric,
            extent,
            face,
            world_from_mirror: DAffine3::IDENTITY,
        };
        m.validate()?;
        Ok(m)
    }

    /// `x² + y² + A z² + B z − C = 0` with the given z range.
    pub fn raw(a: f64, b: f64, c: f64, z_min: f64, z_max: f64) -> Result<Self, GeometryError> {
        Self::new(
            Quadric::new(a, b, c),
            Extent {
                z_min,
                z_max,
                aperture_radius: None,
            },
            Face::Positive,
        )
    }

    /// Sphere of `radius` centred at the origin of the mirror frame: A = 1, B = 0, C = r².
    pub fn sphere(radius: f64) -> Result<Self, GeometryError> {
        positive("radius", radius)?;
        Self::raw(1.0, 0.0, radius * radius, -radius, radius)
    }

    /// Ellipsoid of revolution centred at the origin with semi-axis `along` the z axis and
    /// `across` it: `ρ²/across² + z²/along² = 1`, i.e. A = across²/along², B = 0, C = across².
    /// `along > across` is prolate (A < 1), `along < across` oblate (A > 1).
    pub fn ellipsoid(along: f64, across: f64) -> Result<Self, GeometryError> {
        positive("semi-axis along", along)?;
        positive("semi-axis across", across)?;
        Self::raw(
            (across / along).powi(2),
            0.0,
            across * across,
            -along,
            along,
        )
    }

    /// Paraboloid `ρ² = 4 f z` with its vertex at the origin, opening toward +z, focus at
    /// (0, 0, f), cut at height `depth`: A = 0, B = −4f, C = 0, extent z ∈ [0, depth].
    /// σ = +1 is the convex (outer) side; the focus sees the concave face σ = −1.
    pub fn paraboloid(focal_length: f64, depth: f64) -> Result<Self, GeometryError> {
        positive("focal length", focal_length)?;
        positive("depth", depth)?;
        Self::raw(0.0, -4.0 * focal_length, 0.0, 0.0, depth)
    }

    /// One sheet of the two-sheet hyperboloid `(z − e)²/a² − ρ²/b² = 1`, `e = √(a² + b²)`, whose
    /// foci are F1 = (0, 0, 0) and F2 = (0, 0, 2e) (see [`Mirror::hyperboloid_foci`]):
    /// A = −b²/a², B = 2 (b²/a²) e, C = b⁴/a². The upper sheet is `z ∈ [e + a, e + a + depth]`,
    /// the lower `z ∈ [e − a − depth, e − a]`. σ = +1 is the convex (outer) face: a camera at
    /// F1 looking at the upper sheet is the classic central catadioptric camera.
    pub fn hyperboloid_sheet(
        a: f64,
        b: f64,
        sheet: Sheet,
        depth: f64,
    ) -> Result<Self, GeometryError> {
        positive("a", a)?;
        positive("b", b)?;
        positive("depth", depth)?;
        let e = a.hypot(b);
        let k = (b / a).powi(2);
        let (z_min, z_max) = match sheet {
            Sheet::Upper => (e + a, e + a + depth),
            Sheet::Lower => (e - a - depth, e - a),
        };
        Self::raw(-k, 2.0 * k * e, b * b * k, z_min, z_max)
    }

    /// The foci (0, 0, 0) and (0, 0, 2e) of the hyperboloid built by
    /// [`Mirror::hyperboloid_sheet`] with the same `a`, `b`.
    pub fn hyperboloid_foci(a: f64, b: f64) -> [DVec3; 2] {
        [DVec3::ZERO, DVec3::new(0.0, 0.0, 2.0 * a.hypot(b))]
    }

    pub fn with_face(mut self, face: Face) -> Self {
        self.face = face;
        self
    }

    pub fn with_pose(mut self, world_from_mirror: DAffine3) -> Self {
        self.world_from_mirror = world_from_mirror;
        self
    }

    pub fn with_z_range(mut self, z_min: f64, z_max: f64) -> Result<Self, GeometryError> {
        self.extent.z_min = z_min;
        self.extent.z_max = z_max;
        self.validate()?;
        Ok(self)
    }

    pub fn with_aperture(mut self, radius: f64) -> Result<Self, GeometryError> {
        positive("aperture radius", radius)?;
        self.extent.aperture_radius = Some(radius);
        self.validate()?;
        Ok(self)
    }

    /// The same quadric, pose and face over a wider extent: the heights widened by
    /// `max(z_max − z_min, √|C|, 1e-6)` on each side, clamped to the real interval of the sheet
    /// that holds the mirror, and no aperture. Forward projection solves on it the vertices that
    /// have no reflection point on the mirror itself: their points just past the rim are exact
    /// points of the same surface, so a triangle that straddles the rim is drawn whole and the
    /// per-pixel mirror mask (exact ray–quadric intersection with the true extent) cuts it at
    /// the rim's exact image. Each ray meets a sheet's convex body at most twice, once on each
    /// face, so a pixel of the true mirror is never covered by the image of a point beyond it.
    pub fn extended(&self) -> Mirror {
        self.extended_by(1.0)
    }

    /// [`Mirror::extended`] with `times` that margin on each side.
    pub fn extended_by(&self, times: f64) -> Mirror {
        let (lo, hi) = (self.extent.z_min, self.extent.z_max);
        let margin = times * (hi - lo).max(self.quadric.c.abs().sqrt()).max(1e-6);
        let (mut z_min, mut z_max) = (lo - margin, hi + margin);
        if let Some(&(s_lo, s_hi)) = self
            .quadric
            .real_z_intervals()
            .iter()
            .find(|&&(s_lo, s_hi)| s_lo <= hi && s_hi >= lo)
        {
            z_min = z_min.max(s_lo);
            z_max = z_max.min(s_hi);
        }
        Mirror {
            extent: Extent {
                z_min,
                z_max,
                aperture_radius: None,
            },
            ..*self
        }
    }

    pub fn mirror_from_world(&self) -> DAffine3 {
        self.world_from_mirror.inverse()
    }

    /// The surface in the form the solvers use, in precision `R`.
    pub fn surface<R: crate::real::Real>(&self) -> Surface<R> {
        Surface::new(&self.quadric, &self.extent, self.face)
    }

    fn validate(&self) -> Result<(), GeometryError> {
        let q = &self.quadric;
        for (name, v) in [("A", q.a), ("B", q.b), ("C", q.c)] {
            if !v.is_finite() {
                return Err(GeometryError::NonFinite {
                    field: name.into(),
                    value: v,
                });
            }
        }
        // x² + y² = C with A = B = 0: the z axis itself (C = 0) or nothing (C < 0).
        if q.a == 0.0 && q.b == 0.0 && q.c <= 0.0 {
            return Err(GeometryError::Degenerate {
                c: q.c,
                what: if q.c == 0.0 {
                    "the z axis, a line"
                } else {
                    "no point"
                },
            });
        }
        let e = &self.extent;
        if !e.z_min.is_finite() || !e.z_max.is_finite() {
            return Err(GeometryError::UnboundedExtent {
                z_min: e.z_min,
                z_max: e.z_max,
            });
        }
        if e.z_min >= e.z_max {
            return Err(GeometryError::EmptyExtent {
                z_min: e.z_min,
                z_max: e.z_max,
            });
        }
        let has_points = q
            .real_z_intervals()
            .iter()
            .any(|&(lo, hi)| lo <= e.z_max && hi >= e.z_min);
        if !has_points {
            return Err(GeometryError::NoSurfaceInExtent {
                a: q.a,
                b: q.b,
                c: q.c,
                z_min: e.z_min,
                z_max: e.z_max,
            });
        }
        Ok(())
    }
}

fn positive(field: &str, v: f64) -> Result<(), GeometryError> {
    if !v.is_finite() {
        Err(GeometryError::NonFinite {
            field: field.into(),
            value: v,
        })
    } else if v <= 0.0 {
        Err(GeometryError::NotPositive {
            field: field.into(),
            value: v,
        })
    } else {
        Ok(())
    }
}

/// A mirror ready for world-space ray casts: its f64 surface and both transforms, computed once
/// (per scene or frame, never per ray).
#[derive(Clone, Copy, Debug)]
pub struct WorldMirror {
    pub surface: Surface<f64>,
    pub mirror_from_world: DAffine3,
    pub world_from_mirror: DAffine3,
}

/// A ray's first hit on the mirror, in world coordinates. The pose is rigid, so `t` is the same
/// in both frames.
#[derive(Clone, Copy, Debug)]
pub struct MirrorHit {
    pub t: f64,
    pub point: DVec3,
    /// Unit normal toward the reflective side (σ n̂).
    pub normal: DVec3,
    pub on_reflective_face: bool,
}

impl WorldMirror {
    pub fn new(mirror: &Mirror) -> Self {
        Self {
            surface: mirror.surface::<f64>(),
            mirror_from_world: mirror.mirror_from_world(),
            world_from_mirror: mirror.world_from_mirror,
        }
    }

    /// The first hit of the world ray `o + t d` with `t_min < t < t_max` inside the extent.
    pub fn hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<MirrorHit> {
        use crate::real::V3;
        let m = &self.mirror_from_world;
        let lo = V3::from_dvec3(m.transform_point3(o));
        let ld = V3::from_dvec3(m.transform_vector3(d));
        let h = self.surface.intersect_ray(lo, ld, t_min, t_max)?;
        let n_local = self.surface.normal(h.point).normalize() * self.surface.sigma;
        let w = &self.world_from_mirror;
        Some(MirrorHit {
            t: h.t,
            point: w.transform_point3(h.point.to_dvec3()),
            normal: w.transform_vector3(n_local.to_dvec3()).normalize(),
            on_reflective_face: h.on_reflective_face,
        })
    }
}

/// Mirrors for unit tests (here and in the harness): one of every kind, with and without
/// apertures.
#[doc(hidden)]
pub mod test_mirrors {
    use super::{Extent, Face, Mirror, Quadric};

    /// `((A, B, C), (z_min, z_max, aperture radius))`.
    pub type Case = ((f64, f64, f64), (f64, f64, Option<f64>));

    /// Two spheres (one cut by an aperture), a prolate and an oblate ellipsoid piece, a
    /// paraboloid, a two-sheet and a one-sheet hyperboloid.
    pub const CASES: [Case; 7] = [
        ((1.0, 0.0, 0.2025), (-0.45, 0.45, None)),
        ((1.0, 0.0, 1.0), (-0.3, 1.0, Some(0.8))),
        ((0.4, 0.0, 1.0), (-1.5, 1.2, None)),
        ((2.5, 0.3, 1.0), (-0.7, 0.5, Some(0.9))),
        ((0.0, -1.0, 0.5), (-0.5, 2.0, None)),
        ((-1.0, 0.0, -1.0), (1.0, 3.0, Some(2.0))),
        ((-0.5, 0.2, 1.0), (-2.0, 2.0, None)),
    ];

    /// The mirror of a case with reflective face `face` (identity pose).
    pub fn mirror(((a, b, c), (z_min, z_max, aperture_radius)): Case, face: Face) -> Mirror {
        Mirror::new(
            Quadric { a, b, c },
            Extent {
                z_min,
                z_max,
                aperture_radius,
            },
            face,
        )
        .expect("a valid test mirror")
    }
}
