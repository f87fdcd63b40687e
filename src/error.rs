//! The library's error type (`thiserror`); the CLI wraps it with `anyhow`.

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

/// Errors reading or writing the point lists of `catoptric project` (CSV).
#[derive(Debug, Error)]
pub enum CsvError {
    #[error("{path}: {message}")]
    Malformed { path: String, message: String },
    #[error("{path}, line {line}, column {column} ({field}): {message}")]
    BadField {
        path: String,
        line: u64,
        column: usize,
        field: String,
        message: String,
    },
    #[error("{path}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// Errors loading a scene: every one names the file, and where it can, the line, column and key.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A located problem in the scene file (TOML syntax, unknown/missing/mistyped key, bad value).
    #[error("{file}:{line}:{column}: {}{message}", key_prefix(.key))]
    At {
        file: String,
        line: usize,
        column: usize,
        key: String,
        message: String,
    },
    /// A problem with a file as a whole (unreadable, an asset that cannot be decoded).
    #[error("{file}: {message}")]
    File { file: String, message: String },
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}
