//! The library's error type (`thiserror`); the CLI wraps it with `anyhow`.

use thiserror::Error;

pub use catoptric_core::error::GeometryError;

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
