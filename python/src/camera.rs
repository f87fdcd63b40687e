//! `catoptric.Camera`: the scene format's pinhole camera (eye, target, up, vertical field of view,
//! resolution), checked as a scene's camera is, with the frame `project_to_image` projects in.

use catoptric::scene::Camera;
use glam::DVec3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A pinhole camera: pixel (px, py) with px rightward and py downward from the image's top-left
/// corner, pixel centres at half-integers; `focal_px` pixels per unit of tangent.
#[pyclass(frozen, name = "Camera", module = "catoptric", skip_from_py_object)]
pub struct PyCamera {
    pub inner: Camera,
}

#[pymethods]
impl PyCamera {
    #[new]
    #[pyo3(signature = (eye, target, *, up = [0.0, 0.0, 1.0], fov_y_deg = 45.0, resolution = (640, 480)))]
    fn new(
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
        fov_y_deg: f64,
        resolution: (u32, u32),
    ) -> PyResult<Self> {
        let cam = Camera {
            eye: DVec3::from_array(eye),
            target: DVec3::from_array(target),
            up: DVec3::from_array(up),
            fov_y_deg,
            width: resolution.0,
            height: resolution.1,
        };
        Ok(Self {
            inner: cam.checked().map_err(PyValueError::new_err)?,
        })
    }

    #[getter]
    fn eye(&self) -> [f64; 3] {
        self.inner.eye.to_array()
    }

    #[getter]
    fn target(&self) -> [f64; 3] {
        self.inner.target.to_array()
    }

    #[getter]
    fn fov_y_deg(&self) -> f64 {
        self.inner.fov_y_deg
    }

    /// `(width, height)` in pixels.
    #[getter]
    fn resolution(&self) -> (u32, u32) {
        (self.inner.width, self.inner.height)
    }

    /// `(height / 2) / tan(fov_y / 2)`.
    #[getter]
    fn focal_px(&self) -> f64 {
        self.inner.focal_px()
    }

    /// The unit vectors `(forward, right, up)` of the camera frame.
    #[getter]
    fn basis(&self) -> [[f64; 3]; 3] {
        let (f, r, u) = self.inner.basis();
        [f.to_array(), r.to_array(), u.to_array()]
    }

    /// `(px, py, depth)` of world point `p`, or `None` behind the camera (the renderers' own
    /// projection).
    fn project(&self, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        self.inner.project(DVec3::from_array(p))
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "Camera(eye={:?}, target={:?}, up={:?}, fov_y_deg={}, resolution=({}, {}))",
            c.eye.to_array(),
            c.target.to_array(),
            c.up.to_array(),
            c.fov_y_deg,
            c.width,
            c.height
        )
    }
}
