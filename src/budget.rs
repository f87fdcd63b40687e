//! The process's memory budget (bytes): 1 GiB unless the command line's `--max-memory` says
//! otherwise. [`crate::limits`] refuses a command whose estimated peak is above it; the asset
//! loaders refuse an image whose decoding alone would be.

use std::sync::atomic::{AtomicU64, Ordering};

/// The default budget (bytes): 1 GiB.
pub const DEFAULT_BUDGET: u64 = 1 << 30;

static BUDGET: AtomicU64 = AtomicU64::new(DEFAULT_BUDGET);

/// Sets the process's memory budget (bytes).
pub fn set_budget(bytes: u64) {
    BUDGET.store(bytes, Ordering::Relaxed);
}

/// The process's memory budget (bytes).
pub fn budget() -> u64 {
    BUDGET.load(Ordering::Relaxed)
}

/// Bytes as GiB, for messages.
pub fn gib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 30) as f64
}
