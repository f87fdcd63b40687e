//! `catoptric.Scene` and `catoptric.compare`: a scene file loaded as `catoptric` loads it, its
//! frames rendered by either renderer into numpy arrays (the `render` command's EXRs, before
//! the f32 rounding of the point channels), and two such frames compared as the report compares
//! them.

use crate::camera::PyCamera;
use crate::mirror::PyMirror;
use crate::value_error;
use catoptric::compare::compare_frames;
use catoptric::forward::{ForwardError, ForwardParams, ForwardRenderer, Occlusion};
use catoptric::frame::{Frame, Outputs};
use catoptric::reference::{render_reference, TraceParams};
use catoptric::scene::Scene;
use glam::DVec3;
use numpy::ndarray::Array;
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// A scene file (`scenes/*.toml`), loaded and validated.
#[pyclass(frozen, name = "Scene", module = "catoptric", skip_from_py_object)]
pub struct PyScene {
    inner: Arc<Scene>,
    path: String,
}

/// The forward renderer's options from their names (those of `catoptric render`).
fn forward_params(
    solver: &str,
    precision: &str,
    occlusion: &str,
    cpvv: Option<bool>,
) -> PyResult<ForwardParams> {
    let o = crate::options(solver, precision)?;
    let occlusion = match occlusion {
        "exact" => Occlusion::Exact,
        "painter" => Occlusion::Painter,
        other => {
            return Err(PyValueError::new_err(format!(
                "occlusion={other:?}: expected \"exact\" or \"painter\""
            )))
        }
    };
    Ok(ForwardParams {
        solver: o.solver,
        precision: o.precision,
        occlusion,
        cpvv,
        ..Default::default()
    })
}

/// Frames `0..=frame` by the forward renderer (CPVV's staleness depends on the frames before,
/// as `catoptric render` renders them), frame `frame` kept.
fn render_forward(scene: &Scene, params: ForwardParams, frame: u32) -> Result<Frame, String> {
    let mut r = ForwardRenderer::new(scene, params).map_err(|e| match e {
        ForwardError::Tessellate(t) => format!("input: {t}"),
        other => other.to_string(),
    })?;
    let cam = scene.camera_at(0);
    let mut f = Frame::with_outputs(cam.width, cam.height, Outputs::All);
    for k in 0..=frame {
        r.render_into(k, &mut f);
    }
    Ok(f)
}

#[pymethods]
impl PyScene {
    /// Loads and validates a scene file; a bad one raises `ValueError` with the message
    /// `catoptric` prints (file, line, field).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let scene = Scene::load(&path).map_err(value_error)?;
        Ok(Self {
            inner: Arc::new(scene),
            path: path.display().to_string(),
        })
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Frames on the scene's camera path.
    #[getter]
    fn frames(&self) -> u32 {
        self.inner.frames
    }

    /// Doubtful but accepted input (an unreadable `mtllib`, …), as `catoptric` warns of it.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    #[getter]
    fn mirror(&self) -> PyMirror {
        PyMirror {
            inner: self.inner.mirror,
        }
    }

    /// The camera at `frame` of the scene's path.
    #[pyo3(signature = (frame = 0))]
    fn camera(&self, frame: u32) -> PyResult<PyCamera> {
        self.frame_in_path(frame)?;
        Ok(PyCamera {
            inner: self.inner.camera_at(frame),
        })
    }

    /// Frame `frame` by `method` ("forward" or "reference") as a dict of arrays: rgb (H, W, 3)
    /// float32 linear, mask (H, W) bool (the mirror's reflective face), object_id (H, W) uint32
    /// (0 none), source_point and reflection_point (H, W, 3) float64 (NaN where none),
    /// predicted_error_px (H, W) float32, and "scene", "frame" for `catoptric.compare`. The
    /// forward renderer's options are `catoptric render`'s; `spp` and `seed` the reference's.
    #[pyo3(signature = (method = "forward", frame = 0, *, solver = "fast", precision = "f64", occlusion = "exact", cpvv = None, spp = 1, seed = None))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        slf: &Bound<'py, Self>,
        method: &str,
        frame: u32,
        solver: &str,
        precision: &str,
        occlusion: &str,
        cpvv: Option<bool>,
        spp: u32,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let me = slf.get();
        me.frame_in_path(frame)?;
        let forward = match method {
            "forward" => Some(forward_params(solver, precision, occlusion, cpvv)?),
            "reference" => None,
            other => {
                return Err(PyValueError::new_err(format!(
                    "method={other:?}: expected \"forward\" or \"reference\""
                )))
            }
        };
        if !(1..=4096).contains(&spp) {
            return Err(PyValueError::new_err(format!(
                "spp={spp}: must be between 1 and 4096"
            )));
        }
        catoptric::limits::render_footprint(
            &me.inner,
            0..frame.saturating_add(1),
            forward.is_some(),
            false,
            false,
        )
        .check(&format!("render {}", me.path))
        .map_err(value_error)?;
        let scene = me.inner.clone();
        let f = py.detach(move || match forward {
            Some(params) => render_forward(&scene, params, frame),
            None => {
                let params = TraceParams {
                    spp,
                    jitter_seed: seed,
                };
                Ok(render_reference(&scene, frame, &params))
            }
        });
        let f = f.map_err(|e| match e.strip_prefix("input: ") {
            Some(m) => PyValueError::new_err(format!("{}: {m}", me.path)),
            None => PyRuntimeError::new_err(e),
        })?;
        let d = frame_dict(py, f)?;
        d.set_item("scene", slf)?;
        d.set_item("frame", frame)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Scene({:?}, frames={})", self.path, self.inner.frames)
    }
}

impl PyScene {
    fn frame_in_path(&self, frame: u32) -> PyResult<()> {
        if frame >= self.inner.frames.max(1) {
            return Err(PyValueError::new_err(format!(
                "frame={frame}: the scene has {} frames",
                self.inner.frames
            )));
        }
        Ok(())
    }
}

/// A frame's per-pixel outputs as numpy arrays (rows top to bottom).
fn frame_dict(py: Python<'_>, f: Frame) -> PyResult<Bound<'_, PyDict>> {
    let (h, w) = (f.height as usize, f.width as usize);
    let d = PyDict::new(py);
    let shaped = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
    let flat3 = |v: &[DVec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>();
    let rgb: Vec<f32> = f.rgb.iter().flatten().copied().collect();
    d.set_item(
        "rgb",
        Array::from_shape_vec((h, w, 3), rgb)
            .map_err(shaped)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "mask",
        Array::from_shape_vec((h, w), f.mirror)
            .map_err(shaped)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "object_id",
        Array::from_shape_vec((h, w), f.object)
            .map_err(shaped)?
            .into_pyarray(py),
    )?;
    for (key, v) in [
        ("source_point", &f.source),
        ("reflection_point", &f.reflection),
    ] {
        let a = Array::from_shape_vec((h, w, 3), flat3(v)).map_err(shaped)?;
        d.set_item(key, a.into_pyarray(py))?;
    }
    let e = Array::from_shape_vec((h, w), f.predicted_error_px).map_err(shaped)?;
    d.set_item("predicted_error_px", e.into_pyarray(py))?;
    Ok(d)
}

/// One array of a frame dict: `key` of dtype `T`, C-contiguous, of shape `shape`.
fn field<T: numpy::Element + Copy>(
    d: &Bound<'_, PyDict>,
    key: &str,
    shape: &[usize],
) -> PyResult<Vec<T>> {
    let item = d
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("the frame has no {key:?}")))?;
    let a = item.cast::<PyArrayDyn<T>>().map_err(|_| {
        PyValueError::new_err(format!(
            "{key}: expected a {} array of shape {shape:?}",
            std::any::type_name::<T>()
        ))
    })?;
    if a.shape() != shape {
        return Err(PyValueError::new_err(format!(
            "{key} has shape {:?}: expected {shape:?}",
            a.shape()
        )));
    }
    Ok(a.readonly().as_array().iter().copied().collect())
}

/// A [`Frame`] from a frame dict (any renderer's, with the keys `Scene.render` returns).
fn frame_from(d: &Bound<'_, PyDict>, w: u32, h: u32) -> PyResult<Frame> {
    let (hu, wu) = (h as usize, w as usize);
    let points = |key: &str| -> PyResult<Vec<DVec3>> {
        let v = field::<f64>(d, key, &[hu, wu, 3])?;
        Ok(v.chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect())
    };
    let rgb = field::<f32>(d, "rgb", &[hu, wu, 3])?;
    let predicted = match d.get_item("predicted_error_px")? {
        Some(_) => field::<f32>(d, "predicted_error_px", &[hu, wu])?,
        None => vec![f32::NAN; hu * wu],
    };
    Ok(Frame {
        width: w,
        height: h,
        outputs: Outputs::All,
        rgb: rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        mirror: field::<bool>(d, "mask", &[hu, wu])?,
        object: field::<u32>(d, "object_id", &[hu, wu])?,
        source: points("source_point")?,
        reflection: points("reflection_point")?,
        predicted_error_px: predicted,
        stats: Default::default(),
        camera: None,
    })
}

/// The report's comparison of frame `a` (the one under test: its drawn reflection points are
/// checked against the exact reflections of its source points) with frame `b` (the reference),
/// on the scene and frame `a` names: the keys of metrics.json's `main`.
#[pyfunction]
pub fn compare<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyDict>,
    b: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    let scene_obj = a
        .get_item("scene")?
        .ok_or_else(|| PyValueError::new_err("a has no \"scene\" (a Scene.render result)"))?;
    let scene = scene_obj
        .cast::<PyScene>()
        .map_err(|_| PyValueError::new_err("a[\"scene\"] is not a catoptric.Scene"))?
        .get();
    let frame: u32 = match a.get_item("frame")? {
        Some(f) => f.extract()?,
        None => 0,
    };
    scene.frame_in_path(frame)?;
    let cam = scene.inner.camera_at(frame);
    let fa = frame_from(a, cam.width, cam.height)?;
    let fb = frame_from(b, cam.width, cam.height)?;
    let mirror = scene.inner.mirror;
    let (c, _) = py.detach(|| compare_frames(&mirror, &cam, &fa, &fb));
    let json = serde_json::to_string(&c).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (json,))
}
