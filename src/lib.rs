//! # catoptric
//!
//! Accurate reflections in quadric mirrors `x² + y² + A z² + B z − C = 0`, and the numbers that
//! say how accurate they are. The core ([`quadric`], [`reflect`]) finds, for a scene point P and a
//! camera centre c, every point R of the mirror where light from P reflects into c, with three
//! independent solvers (the paper's Quadric Intersection method, closed polynomials, a multistart
//! reference) plus an exact fast path, in f64 and in f32.
//!
//! ```text
//! scenes ─▶ virtual objects + CPVV ─▶ forward projection (solve R per vertex, rasterise)  ─┐
//!        └────────────────────────▶ ray-traced reference (obvhs)                          ├─▶ compare ─▶ report
//! ```
//!
//! ## References (keys used in doc comments)
//!
//! | key | reference |
//! |---|---|
//! | MNG13 | A. L. Miguel, A. C. Nogueira, N. Gonçalves, *Real-time 3D visualization of accurate specular reflections in curved mirrors — a GPU implementation*, GRAPP 2014 |
//! | GON10 | N. Gonçalves, *On the reflection point where light reflects to a known destination on quadratic surfaces*, Optics Letters 35(2), 2010 |
//! | GN09 | N. Gonçalves, A. C. Nogueira, *Projection through quadric mirrors made faster*, ICCV Workshops 2009 |
//! | AGR11 | A. Agrawal, Y. Taguchi, S. Ramalingam, *Beyond Alhazen's problem: analytical projection model for non-central catadioptric cameras with quadric mirrors*, CVPR 2011 |
//! | AGR10 | A. Agrawal, Y. Taguchi, S. Ramalingam, *Analytical forward projection for axial non-central dioptric and catadioptric cameras*, ECCV 2010 |
//! | PBRT4 | M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed., 2023 |
//! | HZ03 | R. Hartley, A. Zisserman, *Multiple View Geometry*, 2nd ed., 2003 |

// `!(x > y)` is deliberate throughout the solvers: it is true for NaN, so a non-finite value takes
// the safe branch. Rewriting it with `partial_cmp` would hide that intent.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod budget;
pub mod error;
pub mod files;
pub mod project;

/// The core crate's modules, at the paths the harness has always used.
pub use catoptric_core::{double_double, quadric, real, reflect, roots};
pub use error::{CsvError, GeometryError, SceneError};
pub use quadric::{Extent, Face, Mirror, Quadric, QuadricKind, Sheet};
pub use reflect::{
    NotVisibleReason, Options, Precision, ReflectionPoint, Reflections, Solver, Target,
};
pub mod compare;
pub mod export;
pub mod forward;
pub mod frame;
pub mod gpu;
pub mod limits;
pub mod parallel;
pub mod reference;
pub mod report;
pub mod scene;
pub mod shade;
pub mod stability;
pub mod stats;
pub mod tessellate;
pub mod viewer;
