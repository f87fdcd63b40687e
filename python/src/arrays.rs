//! numpy arrays in and out: `(..., 3)` float64 inputs read in place, and the answers laid out
//! as `(..., K)` arrays with K the most rows any point has (NaN-padded).

use catoptric_core::reflect::{NotVisibleReason, Options, Reflections, Target};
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

/// Points solved by one task, written straight into their slices of the arrays.
pub const CHUNK: usize = 1024;

/// Points the batched solvers take at once ([`Mirror::reflections_each_into`]).
const BLOCK: usize = 64;

/// What a batch solves: the points seen from `eyes` (one, or one per point) in `m`.
#[derive(Clone, Copy)]
pub struct Batch<'a> {
    pub m: &'a Mirror,
    pub eyes: &'a [DVec3],
    pub points: &'a [DVec3],
    pub options: Options,
}

impl Batch<'_> {
    /// The eye of point `i`.
    fn eye(&self, i: usize) -> DVec3 {
        self.eyes[if self.eyes.len() == 1 { 0 } else { i }]
    }

    /// Calls `each(i, answer)` for every point `i` of `range` in order, solved [`BLOCK`] points
    /// at a time by the batched solvers (the answers `catoptric project` gives, bit for bit).
    pub fn for_each(
        &self,
        range: std::ops::Range<usize>,
        mut each: impl FnMut(usize, &Reflections),
    ) {
        let block = BLOCK.min(range.len());
        let mut targets = Vec::with_capacity(block);
        let mut answers = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); block];
        for start in range.clone().step_by(BLOCK) {
            let end = (start + BLOCK).min(range.end);
            targets.clear();
            targets.extend(self.points[start..end].iter().map(|&p| Target::Point(p)));
            let eyes = if self.eyes.len() == 1 {
                self.eyes
            } else {
                &self.eyes[start..end]
            };
            let out = &mut answers[..end - start];
            self.m
                .reflections_each_into(eyes, &targets, &self.options, out);
            for (j, r) in out.iter().enumerate() {
                each(start + j, r);
            }
        }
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
    /// Solves every point of `batch` (at most `limit` rows kept) on the caller's rayon pool,
    /// [`CHUNK`] points a task (on the caller's thread below [`PARALLEL_FROM`] points), each
    /// answer written straight into the arrays, with the derivatives of every isolated point
    /// when `gradients`. The width K is taken from the first chunk, solved first; a chunk with
    /// a wider point is solved again once the arrays are widened for all of them. `Err(i)`:
    /// point i is the first with a coordinate that is not finite.
    pub fn solve(batch: &Batch, (limit, gradients): (usize, bool)) -> Result<Self, usize> {
        let n = batch.points.len();
        let mut head = Vec::with_capacity(n.min(CHUNK));
        batch.for_each(0..n.min(CHUNK), |_, r| head.push(r.clone()));
        let k = head
            .iter()
            .map(|r| rows(r, limit).count())
            .max()
            .unwrap_or(0)
            .max(1);
        let mut a = Self::zeroed(n, k, gradients);
        let wider = a.write(batch, limit, Err(&head));
        if let Some(i) = wider.iter().filter_map(|w| w.non_finite).min() {
            return Err(i);
        }
        let Some(k) = wider.iter().map(|w| w.widest).max() else {
            return Ok(a);
        };
        let mut a = a.widened(k);
        let chunks: Vec<usize> = wider.iter().map(|w| w.chunk).collect();
        let again = a.write(batch, limit, Ok(&chunks));
        debug_assert!(again.is_empty(), "every chunk fits the widest");
        Ok(a)
    }

    /// Writes the answers of the chunks `which` into the arrays: `Ok(chunks)` those chunks,
    /// `Err(head)` every chunk, the first from its answers `head`, solved already. Returns the
    /// chunks that hold a point with more than K rows (their rows are then incomplete) or a
    /// point that is not finite.
    fn write(
        &mut self,
        batch: &Batch,
        limit: usize,
        which: Result<&[usize], &[Reflections]>,
    ) -> Vec<Written> {
        let (n, k) = (batch.points.len(), self.k);
        let outs: Vec<(usize, Out)> = self
            .split(k)
            .into_iter()
            .enumerate()
            .filter(|(c, _)| which.map_or(true, |w| w.contains(c)))
            .collect();
        let task = |(c, out): (usize, Out)| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let solved = which.err().filter(|_| c == 0);
            let w = write_chunk(batch, range, solved, (k, limit), out);
            (w.widest > k || w.non_finite.is_some()).then_some(Written { chunk: c, ..w })
        };
        if n < PARALLEL_FROM {
            outs.into_iter().filter_map(task).collect()
        } else {
            outs.into_par_iter().filter_map(task).collect()
        }
    }

    /// Buffers for `n` points of `k` rows: zeroed allocations come from the system as untouched
    /// pages; each task writes its own chunk in full, padding included (`write_chunk`), so the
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

/// What [`write_chunk`] saw in one chunk.
struct Written {
    chunk: usize,
    /// The widest point's row count (at most the row limit).
    widest: usize,
    /// The first point with a coordinate that is not finite.
    non_finite: Option<usize>,
}

/// Writes the answers of the points `range` of `batch` (`solved`, or solved here) into the
/// chunk's slices of the arrays, K rows a point, padding included (NaN, status −1), every
/// value once; a point wider than K has only its first K rows written. The points are checked
/// for finite coordinates on the way (their answers are then `invalid_input`, and the caller
/// raises).
fn write_chunk(
    batch: &Batch,
    range: std::ops::Range<usize>,
    solved: Option<&[Reflections]>,
    (k, limit): (usize, usize),
    mut out: Out,
) -> Written {
    const NAN3: [f64; 3] = [f64::NAN; 3];
    let first = range.start;
    let (mut widest, mut non_finite) = (0, None);
    let mut jobs = Vec::with_capacity(if out.grads.is_some() { range.len() } else { 0 });
    let mut put = |i: usize, r: &Reflections| {
        if non_finite.is_none() && !batch.points[i].is_finite() {
            non_finite = Some(i);
        }
        let p = i - first;
        let code = code(r);
        let mut rows = rows(r, limit);
        let mut c = 0;
        for j in 0..k {
            let at = p * k + j;
            let row = rows.next();
            c += usize::from(row.is_some());
            out.status[at] = if j < c.max(1) { code } else { -1 };
            out.r[3 * at..3 * at + 3].copy_from_slice(&row.map_or(NAN3, |r| r.point.to_array()));
            out.residual[at] = row.map_or(f64::NAN, |r| r.residual_rad);
            out.error[at] = row.map_or(f64::NAN, |r| r.error);
            // An isolated point's derivatives are made below, with the chunk's others.
            match (out.grads.as_mut(), row.filter(|r| r.isolated)) {
                (Some(_), Some(_)) => jobs.push((at, i)),
                (Some(g), None) => g
                    .iter_mut()
                    .for_each(|b| b[9 * at..9 * at + 9].fill(f64::NAN)),
                (None, _) => {}
            }
        }
        let c = c + rows.count();
        out.count[p] = c as i64;
        widest = widest.max(c);
    };
    match solved {
        Some(answers) => answers
            .iter()
            .enumerate()
            .for_each(|(p, r)| put(first + p, r)),
        None => batch.for_each(range, put),
    }
    if let Some(g) = out.grads.as_mut() {
        write_derivatives(batch, &jobs, out.r, g);
    }
    Written {
        chunk: 0,
        widest,
        non_finite,
    }
}

/// The derivatives of the isolated points `jobs` (row index in the chunk, point index in the
/// batch; the reflection point read back from the chunk's `r`) into the chunk's three
/// derivative slices, row-major 3 × 3 (NaN where there is none: at a fold), by the lane-wise
/// kernel.
fn write_derivatives(batch: &Batch, jobs: &[(usize, usize)], r: &[f64], g: &mut [&mut [f64]; 3]) {
    const NAN9: [f64; 9] = [f64::NAN; 9];
    // Blocks of `BLOCK` on the stack.
    let mut items = [(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO); BLOCK];
    let mut found = [None; BLOCK];
    for block in jobs.chunks(BLOCK) {
        let n = block.len();
        for (item, &(at, i)) in items.iter_mut().zip(block) {
            let point = DVec3::from_slice(&r[3 * at..3 * at + 3]);
            *item = (batch.eye(i), batch.points[i], point);
        }
        batch
            .m
            .reflection_derivatives_into(&items[..n], &mut found[..n]);
        for (&(at, _), d) in block.iter().zip(&found) {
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
