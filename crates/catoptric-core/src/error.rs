//! The core's error type (`thiserror`).

use thiserror::Error;

/// A mirror or configuration that cannot describe a real mirror.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    #[error("{field} must be finite, got {value}")]
    NonFinite { field: String, value: f64 },
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("the z range [{z_min}, {z_max}] is empty: z_min must be below z_max")]
    EmptyExtent { z_min: f64, z_max: f64 },
    #[error(
        "the z range [{z_min}, {z_max}] must be finite (give the mirror's extent, e.g. --z-range)"
    )]
    UnboundedExtent { z_min: f64, z_max: f64 },
    #[error("the quadric A=0, B=0, C={c} is x² + y² = {c}: {what}, not a mirror surface")]
    Degenerate { c: f64, what: &'static str },
    #[error("the quadric A={a}, B={b}, C={c} has no real point with z in [{z_min}, {z_max}]")]
    NoSurfaceInExtent {
        a: f64,
        b: f64,
        c: f64,
        z_min: f64,
        z_max: f64,
    },
}
