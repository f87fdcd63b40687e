//! numpy arrays in and out: `(..., 3)` float64 inputs read in place, and the answers laid out
//! as `(..., K)` arrays with K the most rows any point has (NaN-padded).

use catoptric_core::reflect::Reflections;
use catoptric_core::Mirror;
use glam::{DMat3, DVec3};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

/// The status codes of `status` (index = code; −1 pads a point's unused rows): the CLI's
/// `catoptric project` statuses.
pub const STATUS: [&str; 3] = ["ok", "not_visible", "degenerate"];

/// Batches this large are laid out on rayon's threads (smaller ones on the caller's: a pool's
/// start costs more than they take).
pub const PARALLEL_FROM: usize = 64;

fn code(r: &Reflections) -> i8 {
    match r {
        Reflections::Visible(_) => 0,
        Reflections::NotVisible(_) => 1,
        Reflections::Degenerate(_) => 2,
    }
}

/// A shape as Python prints it, with the trailing 3.
pub fn lead_shape(lead: &[usize]) -> Vec<usize> {
    lead.iter().copied().chain([3]).collect()
}

/// `(leading shape, the array borrowed read-only)` of a float64, C-contiguous `(..., 3)` array.
/// `what` names the argument in messages.
pub fn read_points<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<(Vec<usize>, PyReadonlyArrayDyn<'py, f64>)> {
    let arr = obj.cast::<PyArrayDyn<f64>>().map_err(|_| {
        let got = obj
            .getattr("dtype")
            .map(|d| format!("a {} array", d))
            .unwrap_or_else(|_| format!("{}", obj.get_type()));
        PyTypeError::new_err(format!(
            "{what}: expected a float64 numpy array of shape (..., 3), got {got} \
             (np.asarray(x, dtype=np.float64))"
        ))
    })?;
    let shape = arr.shape().to_vec();
    if shape.last() != Some(&3) {
        return Err(PyValueError::new_err(format!(
            "{what} has shape {shape:?}: expected (..., 3)"
        )));
    }
    if !arr.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{what} is not C-contiguous: pass np.ascontiguousarray({what})"
        )));
    }
    Ok((shape[..shape.len() - 1].to_vec(), arr.readonly()))
}

/// The array's memory as points, in place (no copy).
pub fn as_points<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> PyResult<&'a [DVec3]> {
    let flat = a.as_slice()?;
    // SAFETY: `DVec3` is `#[repr(C)]` { x, y, z: f64 } (size 24, alignment 8, no padding), so
    // `len / 3` of them occupy exactly the `len` f64 of a C-contiguous (..., 3) array, whose
    // alignment is f64's; the borrow is read-only and lives as long as `a`'s.
    const _: () = assert!(std::mem::size_of::<DVec3>() == 24 && std::mem::align_of::<DVec3>() == 8);
    Ok(unsafe { std::slice::from_raw_parts(flat.as_ptr().cast::<DVec3>(), flat.len() / 3) })
}

/// The first row with a non-finite coordinate (in parallel on large arrays).
pub fn first_non_finite(points: &[DVec3]) -> Option<usize> {
    if points.len() < PARALLEL_FROM {
        points.iter().position(|v| !v.is_finite())
    } else {
        points.par_iter().position_first(|v| !v.is_finite())
    }
}

/// The error for row `i` of `what`, `v`, not finite.
pub fn not_finite(what: &str, i: usize, v: DVec3) -> PyErr {
    PyValueError::new_err(format!(
        "{what}: row {i} is {:?}: coordinates must be finite",
        v.to_array()
    ))
}

/// One row of a point's answer: a reflection point (or a ring's sample point), its residual,
/// its predicted error (NaN for a ring sample) and whether it is an isolated point.
#[derive(Clone, Copy)]
struct Row {
    point: DVec3,
    residual_rad: f64,
    error: f64,
    isolated: bool,
}

/// The rows of `catoptric project`'s CSV for one answer, at most `limit`: the points (a
/// degenerate answer's vertices), then one sample of each ring.
fn rows(r: &Reflections, limit: usize) -> impl Iterator<Item = Row> + '_ {
    let rings = match r {
        Reflections::Degenerate(d) => &d.rings[..],
        _ => &[],
    };
    let points = r.points().iter().map(|q| Row {
        point: q.point,
        residual_rad: q.residual_rad,
        error: q.sensitivity.error,
        isolated: true,
    });
    let samples = rings.iter().map(|g| Row {
        point: g.sample,
        residual_rad: g.residual_rad,
        error: f64::NAN,
        isolated: false,
    });
    points.chain(samples).take(limit)
}

/// Points solved by one task: their rows are kept compact (the answers themselves, a few
/// hundred bytes each, are dropped at once) until the task lays them out.
const CHUNK: usize = 1024;

/// The rows of one chunk's points, in order, with each point's row count and status code.
struct Chunk {
    counts: Vec<usize>,
    codes: Vec<i8>,
    rows: Vec<Row>,
}

/// The points `range` solved (`solve(i)` for point i), at most `limit` rows a point kept.
fn solve_chunk(
    range: std::ops::Range<usize>,
    limit: usize,
    solve: &(impl Fn(usize) -> Reflections + Sync),
) -> Chunk {
    let mut out = Chunk {
        counts: Vec::with_capacity(range.len()),
        codes: Vec::with_capacity(range.len()),
        rows: Vec::with_capacity(range.len()),
    };
    for i in range {
        let r = solve(i);
        let before = out.rows.len();
        out.rows.extend(rows(&r, limit));
        out.counts.push(out.rows.len() - before);
        out.codes.push(code(&r));
    }
    out
}

impl Chunk {
    fn widest(&self) -> usize {
        self.counts.iter().copied().max().unwrap_or(0)
    }
}

/// The answers of a batch as flat row-major buffers of `n` points × `k` rows.
pub struct Answers {
    k: usize,
    r: Vec<f64>,
    count: Vec<i64>,
    status: Vec<i8>,
    residual: Vec<f64>,
    error: Vec<f64>,
    /// `∂R/∂P`, `∂R/∂c`, `∂R/∂(A, B, C)`, 9 values per row each (row-major 3 × 3).
    grads: Option<[Vec<f64>; 3]>,
}

/// One chunk's slice of every output buffer.
struct Out<'a> {
    r: &'a mut [f64],
    count: &'a mut [i64],
    status: &'a mut [i8],
    residual: &'a mut [f64],
    error: &'a mut [f64],
    grads: Option<[&'a mut [f64]; 3]>,
}

impl Answers {
    /// Solves every point (`solve(i)` for point i, at most `limit` rows kept) on the caller's
    /// rayon pool, [`CHUNK`] points a task (on the caller's thread below [`PARALLEL_FROM`]
    /// points), and lays the answers out with the derivatives of every isolated point when
    /// `gradients`. The width K is guessed from the first chunk, so that every other chunk is
    /// written out while its rows are fresh; a chunk with a wider point waits, and the buffers
    /// are widened once for all of them.
    pub fn solve(
        m: &Mirror,
        eyes: &[DVec3],
        points: &[DVec3],
        (limit, gradients): (usize, bool),
        solve: impl Fn(usize) -> Reflections + Sync,
    ) -> Self {
        let n = points.len();
        let head = solve_chunk(0..n.min(CHUNK), limit, &solve);
        let k = head.widest().max(1);
        let mut a = Self::zeroed(n, k, gradients);
        let lay = |c: usize, chunk: Chunk, out: Out| -> Option<(usize, Chunk)> {
            if chunk.widest() > k {
                return Some((c, chunk));
            }
            fill_chunk(m, eyes, points, c * CHUNK, k, &chunk, out);
            None
        };
        let mut outs = a.split(k).into_iter();
        let mut wider: Vec<(usize, Chunk)> = outs
            .next()
            .and_then(|o| lay(0, head, o))
            .into_iter()
            .collect();
        let rest: Vec<(usize, Out)> = outs.enumerate().map(|(c, o)| (c + 1, o)).collect();
        let task = |(c, out): (usize, Out)| {
            lay(
                c,
                solve_chunk(c * CHUNK..((c + 1) * CHUNK).min(n), limit, &solve),
                out,
            )
        };
        if n < PARALLEL_FROM {
            wider.extend(rest.into_iter().filter_map(task));
        } else {
            wider.extend(rest.into_par_iter().filter_map(task).collect::<Vec<_>>());
        }
        if wider.is_empty() {
            return a;
        }
        let k = wider.iter().map(|(_, c)| c.widest()).max().unwrap_or(k);
        let mut a = a.widened(k);
        let mut outs: Vec<Option<Out>> = a.split(k).into_iter().map(Some).collect();
        let todo: Vec<(usize, Chunk, Out)> = wider
            .into_iter()
            .map(|(c, chunk)| {
                let out = outs[c].take().expect("each chunk once");
                (c, chunk, out)
            })
            .collect();
        todo.into_par_iter()
            .for_each(|(c, chunk, out)| fill_chunk(m, eyes, points, c * CHUNK, k, &chunk, out));
        drop(outs);
        a
    }

    /// Buffers for `n` points of `k` rows: zeroed allocations come from the system as untouched
    /// pages; each task writes its own chunk in full, padding included (`fill_chunk`), so the
    /// pages are first touched there, on the pool's threads, and every value is written once.
    fn zeroed(n: usize, k: usize, gradients: bool) -> Self {
        Self {
            k,
            r: zeroed(n * k * 3),
            count: zeroed(n),
            status: zeroed(n * k),
            residual: zeroed(n * k),
            error: zeroed(n * k),
            grads: gradients.then(|| std::array::from_fn(|_| zeroed(n * k * 9))),
        }
    }

    /// The same answers `k` rows wide (k ≥ the present width): each point's rows copied, the
    /// new rows padding (NaN, status −1).
    fn widened(self, k: usize) -> Self {
        let (n, k0) = (self.count.len(), self.k);
        let widen = |v: Vec<f64>, per: usize| -> Vec<f64> {
            let mut w = zeroed(n * k * per);
            w.par_chunks_mut(k * per)
                .zip(v.par_chunks(k0 * per))
                .for_each(|(w, v)| {
                    w[..k0 * per].copy_from_slice(v);
                    w[k0 * per..].fill(f64::NAN);
                });
            w
        };
        let mut status = zeroed(n * k);
        status
            .par_chunks_mut(k)
            .zip(self.status.par_chunks(k0))
            .for_each(|(w, v)| {
                w[..k0].copy_from_slice(v);
                w[k0..].fill(-1);
            });
        Self {
            k,
            r: widen(self.r, 3),
            count: self.count,
            status,
            residual: widen(self.residual, 1),
            error: widen(self.error, 1),
            grads: self.grads.map(|g| g.map(|g| widen(g, 9))),
        }
    }

    /// The output buffers cut into one [`Out`] per chunk of [`CHUNK`] points.
    fn split(&mut self, k: usize) -> Vec<Out<'_>> {
        let mut grads = self.grads.as_mut().map(|[p, e, m]| {
            [p, e, m].map(|g| g.chunks_mut(CHUNK * k * 9).map(Some).collect::<Vec<_>>())
        });
        let mut outs = Vec::new();
        let parts = self
            .r
            .chunks_mut(CHUNK * k * 3)
            .zip(self.count.chunks_mut(CHUNK))
            .zip(self.status.chunks_mut(CHUNK * k))
            .zip(self.residual.chunks_mut(CHUNK * k))
            .zip(self.error.chunks_mut(CHUNK * k));
        for (c, ((((r, count), status), residual), error)) in parts.enumerate() {
            let grads = grads
                .as_mut()
                .map(|g| g.each_mut().map(|v| v[c].take().unwrap()));
            outs.push(Out {
                r,
                count,
                status,
                residual,
                error,
                grads,
            });
        }
        outs
    }

    pub fn into_dict<'py>(self, py: Python<'py>, lead: &[usize]) -> PyResult<Bound<'py, PyDict>> {
        let shape = |tail: &[usize]| IxDyn(&lead.iter().chain(tail).copied().collect::<Vec<_>>());
        let k = self.k;
        let d = PyDict::new(py);
        let f = |v: Vec<f64>, tail: &[usize]| -> PyResult<_> {
            Ok(ArrayD::from_shape_vec(shape(tail), v)
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .into_pyarray(py))
        };
        d.set_item("R", f(self.r, &[k, 3])?)?;
        let count = ArrayD::from_shape_vec(shape(&[]), self.count)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        d.set_item("count", count.into_pyarray(py))?;
        let status = ArrayD::from_shape_vec(shape(&[k]), self.status)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        d.set_item("status", status.into_pyarray(py))?;
        d.set_item("residual_rad", f(self.residual, &[k])?)?;
        d.set_item("predicted_error", f(self.error, &[k])?)?;
        if let Some([dp, de, dm]) = self.grads {
            d.set_item("dR_dP", f(dp, &[k, 3, 3])?)?;
            d.set_item("dR_deye", f(de, &[k, 3, 3])?)?;
            d.set_item("dR_dmirror", f(dm, &[k, 3, 3])?)?;
        }
        Ok(d)
    }
}

/// Writes one chunk's rows (points `first`… of the batch) into its slices of the buffers,
/// padding included (NaN, status −1).
fn fill_chunk(
    m: &Mirror,
    eyes: &[DVec3],
    points: &[DVec3],
    first: usize,
    k: usize,
    chunk: &Chunk,
    mut out: Out,
) {
    const NAN3: [f64; 3] = [f64::NAN; 3];
    const NAN9: [f64; 9] = [f64::NAN; 9];
    let mut rows = chunk.rows.iter();
    for (p, (&c, &code)) in chunk.counts.iter().zip(&chunk.codes).enumerate() {
        out.count[p] = c as i64;
        let i = first + p;
        let eye = eyes[if eyes.len() == 1 { 0 } else { i }];
        // Each value written once: the point's rows, then its padding.
        for j in 0..k {
            let at = p * k + j;
            let row = if j < c { rows.next() } else { None };
            out.status[at] = if j < c.max(1) { code } else { -1 };
            out.r[3 * at..3 * at + 3].copy_from_slice(&row.map_or(NAN3, |r| r.point.to_array()));
            out.residual[at] = row.map_or(f64::NAN, |r| r.residual_rad);
            out.error[at] = row.map_or(f64::NAN, |r| r.error);
            let Some(g) = out.grads.as_mut() else {
                continue;
            };
            let d = row
                .filter(|r| r.isolated)
                .and_then(|r| m.reflection_derivatives(eye, points[i], r.point));
            let mats = d.map_or([NAN9; 3], |d| {
                [d.d_point, d.d_eye, d.d_mirror].map(row_major)
            });
            for (buf, v) in g.iter_mut().zip(mats) {
                buf[9 * at..9 * at + 9].copy_from_slice(&v);
            }
        }
    }
}

/// `len` zeros, as untouched pages from the system; on Linux, buffers of several megabytes are
/// marked for transparent huge pages (`madvise`), so that their first touch costs one fault per
/// 2 MiB rather than per 4 KiB (the gradients' 216 MB for 10⁶ points faulted 53 000 times).
fn zeroed<T: Clone + Default>(len: usize) -> Vec<T> {
    let v = vec![T::default(); len];
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = len * std::mem::size_of::<T>();
        if bytes >= 4 * HUGE {
            let start = v.as_ptr() as usize;
            let aligned = start.next_multiple_of(HUGE);
            let end = (start + bytes) / HUGE * HUGE;
            if end > aligned {
                // SAFETY: advice only, on whole pages inside the vector's own allocation.
                unsafe {
                    libc::madvise(
                        aligned as *mut libc::c_void,
                        end - aligned,
                        libc::MADV_HUGEPAGE,
                    );
                }
            }
        }
    }
    v
}

/// `m` row-major: entry (i, j) = ∂R_i/∂θ_j = column j's i-th component.
fn row_major(m: DMat3) -> [f64; 9] {
    m.transpose().to_cols_array()
}
