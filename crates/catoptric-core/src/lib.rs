//! # catoptric-core
//!
//! Reflection points on quadric mirrors `x² + y² + A z² + B z − C = 0` (sphere, ellipsoid,
//! paraboloid, hyperboloid): for a scene point P and a camera centre c (the paper's COP), every
//! point R of the mirror where light from P reflects into c, with the quality figures that say how
//! far each answer can be trusted. No I/O, no images, no GPU: glam and the numeric crates only.
//!
//! ```text
//! R on the mirror, û_c = (c − R)/|c − R|, û_P = (P − R)/|P − R|, n̂ the unit normal at R
//! law of reflection (signed):   û_P = 2 (n̂·û_c) n̂ − û_c
//! ```
//!
//! The one entry point is [`Mirror::reflections`] (and its batch form
//! [`Mirror::reflections_into`]): a [`Mirror`] is a quadric, the piece of it that is silvered
//! ([`Extent`]), the face that reflects ([`Face`]) and a pose (mirror frame → world frame); the
//! eye and the point are given in the world frame and the answer comes back in it.
//!
//! ```
//! use catoptric_core::{Mirror, Options, Reflections};
//! use glam::DVec3;
//!
//! // A mirrored ball of radius 1 at the origin, seen from 3 units up its axis, reflecting a
//! // point off to the side.
//! let ball = Mirror::sphere(1.0).unwrap();
//! let eye = DVec3::new(0.0, 0.0, 3.0);
//! let point = DVec3::new(2.0, 0.0, 1.0);
//! let answer = ball.reflections(eye, point, &Options::default());
//! let Reflections::Visible(points) = &answer else { panic!("{answer:?}") };
//! let r = points[0].point;
//! assert!((r.length() - 1.0).abs() < 1e-12); // on the sphere
//! assert!(points[0].residual_rad < 1e-12); // the law of reflection holds
//! // The normal halves the angle between the directions to the eye and to the point.
//! let n = r.normalize();
//! let (to_eye, to_point) = ((eye - r).normalize(), (point - r).normalize());
//! assert!((n.dot(to_eye) - n.dot(to_point)).abs() < 1e-12);
//! ```
//!
//! Modules, lowest first: [`double_double`] and [`real`] (the arithmetic the solvers are generic
//! over), [`roots`] (polynomial root finders), [`quadric`] (the surfaces and mirrors), [`reflect`]
//! (the solvers, their validation, the batched kernels and the conditioning of each answer).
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

// `!(x > y)` is deliberate throughout the solvers: it is true for NaN, so a non-finite value takes
// the safe branch. Rewriting it with `partial_cmp` would hide that intent.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod double_double;
pub mod error;
pub mod quadric;
pub mod real;
pub mod reflect;
pub mod roots;

pub use error::GeometryError;
pub use quadric::{Extent, Face, Mirror, Quadric, QuadricKind, Sheet};
pub use reflect::{
    NotVisibleReason, Options, Precision, ReflectionPoint, Reflections, Solver, Target,
};
