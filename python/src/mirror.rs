//! `catoptric.Mirror`: the scene format's mirrors (`[mirror]` of a scene file) and the CLI
//! `project`'s raw quadric, with the same parameters, the same checks and the same pose rule
//! (the mirror frame's origin at `position`, its z axis along `axis`).

use crate::value_error;
use catoptric_core::{Extent, Face, Mirror, Quadric, Sheet};
use glam::{DAffine3, DQuat, DVec3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A quadric mirror `x² + y² + A z² + B z − C = 0` (mirror frame) cut to `z_min ≤ z ≤ z_max`
/// (and an aperture radius), with a reflective face and a pose in the world.
#[pyclass(frozen, name = "Mirror", module = "catoptric", skip_from_py_object)]
pub struct PyMirror {
    pub inner: Mirror,
}

fn face_of(face: &str) -> PyResult<Face> {
    match face {
        "positive" => Ok(Face::Positive),
        "negative" => Ok(Face::Negative),
        o => Err(PyValueError::new_err(format!(
            "face={o:?}: expected \"positive\" or \"negative\""
        ))),
    }
}

fn vec3(what: &str, v: [f64; 3]) -> PyResult<DVec3> {
    let v = DVec3::from_array(v);
    if !v.is_finite() {
        return Err(PyValueError::new_err(format!(
            "{what}={:?}: must be finite",
            v.to_array()
        )));
    }
    Ok(v)
}

/// The options every constructor shares, applied as the scene loader applies them.
fn finish(
    m: Mirror,
    z_range: Option<(f64, f64)>,
    aperture: Option<f64>,
    face: &str,
    position: [f64; 3],
    axis: [f64; 3],
) -> PyResult<PyMirror> {
    let mut m = m;
    if let Some((z0, z1)) = z_range {
        m = m.with_z_range(z0, z1).map_err(value_error)?;
    }
    if let Some(r) = aperture {
        m = m.with_aperture(r).map_err(value_error)?;
    }
    let position = vec3("position", position)?;
    let axis = vec3("axis", axis)?;
    if axis == DVec3::ZERO {
        return Err(PyValueError::new_err(
            "axis=(0, 0, 0): must be a nonzero direction",
        ));
    }
    let pose = DAffine3::from_rotation_translation(
        DQuat::from_rotation_arc(DVec3::Z, axis.normalize()),
        position,
    );
    Ok(PyMirror {
        inner: m.with_face(face_of(face)?).with_pose(pose),
    })
}

// The constructors take the scene format's `[mirror]` fields as keywords.
#[allow(clippy::too_many_arguments)]
#[pymethods]
impl PyMirror {
    /// `x² + y² + A z² + B z − C = 0` on `z_range = (z_min, z_max)` (the CLI `project`'s mirror;
    /// `None`: the quadric's one bounded interval of real z, if it has one).
    #[staticmethod]
    #[pyo3(signature = (a, b, c, z_range = None, *, face = "positive", aperture = None, position = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn raw(
        a: f64,
        b: f64,
        c: f64,
        z_range: Option<(f64, f64)>,
        face: &str,
        aperture: Option<f64>,
        position: [f64; 3],
        axis: [f64; 3],
    ) -> PyResult<Self> {
        let q = Quadric::new(a, b, c);
        let Some((z0, z1)) = z_range.or(q.bounded_z_range()) else {
            return Err(PyValueError::new_err(format!(
                "the quadric ({a}, {b}, {c}) is unbounded: give z_range=(z_min, z_max)"
            )));
        };
        let extent = Extent {
            z_min: z0,
            z_max: z1,
            aperture_radius: None,
        };
        let m = Mirror::new(q, extent, Face::Positive).map_err(value_error)?;
        finish(m, None, aperture, face, position, axis)
    }

    /// A sphere of `radius` about the mirror frame's origin.
    #[staticmethod]
    #[pyo3(signature = (radius, *, z_range = None, face = "positive", aperture = None, position = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn sphere(
        radius: f64,
        z_range: Option<(f64, f64)>,
        face: &str,
        aperture: Option<f64>,
        position: [f64; 3],
        axis: [f64; 3],
    ) -> PyResult<Self> {
        let m = Mirror::sphere(radius).map_err(value_error)?;
        finish(m, z_range, aperture, face, position, axis)
    }

    /// An ellipsoid of revolution with semi-axes `along` its axis and `across` it.
    #[staticmethod]
    #[pyo3(signature = (along, across, *, z_range = None, face = "positive", aperture = None, position = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn ellipsoid(
        along: f64,
        across: f64,
        z_range: Option<(f64, f64)>,
        face: &str,
        aperture: Option<f64>,
        position: [f64; 3],
        axis: [f64; 3],
    ) -> PyResult<Self> {
        let m = Mirror::ellipsoid(along, across).map_err(value_error)?;
        finish(m, z_range, aperture, face, position, axis)
    }

    /// A paraboloid `ρ² = 4 f z` (vertex at the origin, focus at (0, 0, f)) cut at `depth`.
    #[staticmethod]
    #[pyo3(signature = (focal_length, depth, *, z_range = None, face = "positive", aperture = None, position = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn paraboloid(
        focal_length: f64,
        depth: f64,
        z_range: Option<(f64, f64)>,
        face: &str,
        aperture: Option<f64>,
        position: [f64; 3],
        axis: [f64; 3],
    ) -> PyResult<Self> {
        let m = Mirror::paraboloid(focal_length, depth).map_err(value_error)?;
        finish(m, z_range, aperture, face, position, axis)
    }

    /// One sheet ("upper" or "lower") of the two-sheet hyperboloid with semi-axes `a`, `b` and
    /// foci (0, 0, 0) and (0, 0, 2√(a² + b²)), `depth` deep.
    #[staticmethod]
    #[pyo3(signature = (a, b, sheet, depth, *, z_range = None, face = "positive", aperture = None, position = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn hyperboloid(
        a: f64,
        b: f64,
        sheet: &str,
        depth: f64,
        z_range: Option<(f64, f64)>,
        face: &str,
        aperture: Option<f64>,
        position: [f64; 3],
        axis: [f64; 3],
    ) -> PyResult<Self> {
        let sheet = match sheet {
            "upper" => Sheet::Upper,
            "lower" => Sheet::Lower,
            o => {
                return Err(PyValueError::new_err(format!(
                    "sheet={o:?}: expected \"upper\" or \"lower\""
                )))
            }
        };
        let m = Mirror::hyperboloid_sheet(a, b, sheet, depth).map_err(value_error)?;
        finish(m, z_range, aperture, face, position, axis)
    }

    /// `(A, B, C)`.
    #[getter]
    fn coefficients(&self) -> (f64, f64, f64) {
        let q = self.inner.quadric;
        (q.a, q.b, q.c)
    }

    /// `(z_min, z_max)` of the mirror frame.
    #[getter]
    fn z_range(&self) -> (f64, f64) {
        (self.inner.extent.z_min, self.inner.extent.z_max)
    }

    #[getter]
    fn face(&self) -> &'static str {
        match self.inner.face {
            Face::Positive => "positive",
            Face::Negative => "negative",
        }
    }

    /// The pose `world_from_mirror` as a 4 × 4 row-major nested list.
    #[getter]
    fn pose(&self) -> [[f64; 4]; 4] {
        let m = glam::DMat4::from(self.inner.world_from_mirror).transpose();
        m.to_cols_array_2d()
    }

    fn __repr__(&self) -> String {
        let (a, b, c) = self.coefficients();
        let (z0, z1) = self.z_range();
        format!(
            "Mirror(A={a}, B={b}, C={c}, z_range=({z0}, {z1}), face={:?})",
            self.face()
        )
    }
}
