//! `catoptric._catoptric`: the Python extension over `catoptric-core`. Arrays come in as numpy
//! float64 views (read in place, never copied), the solves run on rayon's threads with the GIL
//! released, and the answers go back as new numpy arrays. `catoptric/__init__.py` re-exports
//! what is here; its `.pyi` stub states the types.

mod arrays;
mod camera;
mod mirror;
mod scene;

use arrays::{as_points, first_non_finite, lead_shape, not_finite, read_points, Answers, Batch};
use catoptric_core::reflect::{Options, Precision, Solver};
use mirror::PyMirror;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

const SOLVERS: [Solver; 4] = [
    Solver::Fast,
    Solver::QuadricIntersection,
    Solver::Polynomial,
    Solver::Reference,
];

/// A library error as Python's `ValueError`, with its message.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub(crate) fn options(solver: &str, precision: &str) -> PyResult<Options> {
    let s = SOLVERS.iter().find(|s| s.name() == solver).ok_or_else(|| {
        let names: Vec<&str> = SOLVERS.iter().map(|s| s.name()).collect();
        PyValueError::new_err(format!(
            "solver={solver:?}: expected one of {}",
            names.join(", ")
        ))
    })?;
    let p = match precision {
        "f64" => Precision::F64,
        "f32" => Precision::F32,
        _ => {
            return Err(PyValueError::new_err(format!(
                "precision={precision:?}: expected \"f64\" or \"f32\""
            )))
        }
    };
    Ok(Options::new(*s, p))
}

/// A rayon pool of `threads` threads, made once per count and kept.
fn pool(threads: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS.get_or_init(Default::default).lock().unwrap();
    if let Some(p) = pools.get(&threads) {
        return Ok(p.clone());
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PyValueError::new_err(format!("threads={threads}: {e}")))?;
    let p = Arc::new(p);
    pools.insert(threads, p.clone());
    Ok(p)
}

/// Every reflection point of light from each of `points` (float64, C-contiguous, shape
/// (..., 3), world frame) into the camera centre `eye` (shape (3,) or the points' shape) on
/// `mirror`.
///
/// solver: "fast" (default; exact: the convex face's closed paths with the polynomial solver
/// behind them), "quadric-intersection", "polynomial" or "reference"; precision "f64" or "f32".
/// all_solutions=False keeps the one nearest the camera. threads: rayon threads (None: all
/// cores); the GIL is released while solving.
///
/// Returns a dict, K the most rows any point has (at least 1), NaN-padded: R (..., K, 3);
/// count (...,) int64; status (..., K) int8 (STATUS[code]: ok, not_visible, degenerate; -1
/// pads); residual_rad (..., K): the law-of-reflection residual; predicted_error (..., K): the
/// first-order error estimate of R (scene units) for the precision solved in. gradients=True
/// adds dR_dP, dR_deye (..., K, 3, 3), entry [i, j] = dR_i/dx_j, and dR_dmirror (..., K, 3, 3),
/// columns A, B, C: exact, by the implicit-function theorem; NaN where R is a ring's sample or
/// at a fold. A point's rows are those of `catoptric project`'s CSV, bit for bit.
///
/// eye may also be any array that broadcasts to the points' shape (it is then copied).
#[pyfunction]
#[pyo3(signature = (points, eye, mirror, *, solver = "fast", precision = "f64", all_solutions = true, gradients = false, threads = None))]
#[allow(clippy::too_many_arguments)]
fn reflect<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    eye: &Bound<'py, PyAny>,
    mirror: &PyMirror,
    solver: &str,
    precision: &str,
    all_solutions: bool,
    gradients: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let options = options(solver, precision)?;
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads=0: give at least 1 (or None for all)",
        ));
    }
    let (lead, points) = read_points(points, "points")?;
    let (eye_lead, mut eye_arr) = read_points(eye, "eye")?;
    if !(eye_lead.is_empty() || eye_lead == lead) {
        // An eye that broadcasts to the points' shape is copied out to it.
        let shape = lead_shape(&lead);
        let np = py.import("numpy")?;
        let copied = np
            .call_method1("broadcast_to", (eye, shape.clone()))
            .and_then(|b| np.call_method1("ascontiguousarray", (b,)))
            .map_err(|_| {
                PyValueError::new_err(format!(
                    "eye has shape {:?}: expected (3,) or the points' shape {shape:?}",
                    lead_shape(&eye_lead),
                ))
            })?;
        eye_arr = read_points(&copied, "eye")?.1;
    }
    let (pts, eyes) = (as_points(&points)?, as_points(&eye_arr)?);
    if let Some(i) = first_non_finite(eyes) {
        return Err(not_finite("eye", i, eyes[i]));
    }
    let m = mirror.inner;
    let pool = threads.map(pool).transpose()?;
    let answers = py.detach(|| {
        // The batched solvers, as `catoptric project` solves (so the two agree bit for bit).
        let limit = if all_solutions { usize::MAX } else { 1 };
        let work = || {
            let batch = Batch {
                m: &m,
                eyes,
                points: pts,
                options,
            };
            Answers::solve(&batch, (limit, gradients))
        };
        match pool {
            Some(p) => p.install(work),
            None => work(),
        }
    });
    let answers = answers.map_err(|i| not_finite("points", i, pts[i]))?;
    answers.into_dict(py, &lead)
}

/// The bench's baseline (`python/benches/reflect.py`): the same solves as [`reflect`] on the same
/// pool, in the same tasks and blocks, each answer counted and dropped — the batch with no
/// arrays to fill. Returns the number of reflection points found.
#[pyfunction]
fn _solves_only(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    eye: [f64; 3],
    mirror: &PyMirror,
) -> PyResult<usize> {
    use rayon::prelude::*;
    let (_, points) = read_points(points, "points")?;
    let pts = as_points(&points)?;
    let eye = [glam::DVec3::from_array(eye)];
    let batch = Batch {
        m: &mirror.inner,
        eyes: &eye,
        points: pts,
        options: Options::default(),
    };
    Ok(py.detach(|| {
        (0..pts.len().div_ceil(arrays::CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut n = 0;
                let range = c * arrays::CHUNK..((c + 1) * arrays::CHUNK).min(pts.len());
                batch.for_each(range, |_, r| n += r.points().len());
                n
            })
            .sum()
    }))
}

/// The bench's Rust batch (`python/benches/reflect.py`): the core's batched call
/// [`catoptric_core::Mirror::reflections_par_into`] on the same pool, into targets and answers
/// kept from call to call as a Rust render loop keeps them (made at the first call and again
/// when another array is passed: the bench passes one array, unchanged). Returns the number of
/// answers.
#[pyfunction]
fn _rust_batch(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    eye: [f64; 3],
    mirror: &PyMirror,
) -> PyResult<usize> {
    use catoptric_core::reflect::{NotVisibleReason, Reflections, Target};
    type Kept = ((usize, usize), Vec<Target>, Vec<Reflections>);
    static KEPT: Mutex<Kept> = Mutex::new(((0, 0), Vec::new(), Vec::new()));
    let (_, points) = read_points(points, "points")?;
    let pts = as_points(&points)?;
    let (m, eye) = (mirror.inner, glam::DVec3::from_array(eye));
    Ok(py.detach(|| {
        let mut kept = KEPT.lock().unwrap_or_else(|e| e.into_inner());
        let (seen, targets, out) = &mut *kept;
        let this = (pts.as_ptr() as usize, pts.len());
        if *seen != this {
            *seen = this;
            *targets = pts.iter().map(|&p| Target::Point(p)).collect();
            *out = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); pts.len()];
        }
        m.reflections_par_into(eye, targets, &Options::default(), out);
        out.len()
    }))
}

#[pymodule]
fn _catoptric(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMirror>()?;
    m.add_class::<camera::PyCamera>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_function(wrap_pyfunction!(scene::compare, m)?)?;
    m.add_function(wrap_pyfunction!(reflect, m)?)?;
    m.add_function(wrap_pyfunction!(_solves_only, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_batch, m)?)?;
    m.add("STATUS", arrays::STATUS.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
