//! The process's memory budget (bytes): 1 GiB unless the command line's `--max-memory` says
//! otherwise. [`crate::limits`] refuses a command whose estimated peak is above it; the asset
//! loaders refuse an image whose decoding alone would be.

use std::sync::atomic::{AtomicU64, Ordering};

/// The default budget (bytes): 1 GiB.
pub const DEFAULT_BUDGET: u64 = 1 << 30;

static BUDGET: AtomicU64 = AtomicU64::new(DEFAULT_BUDGET);

/// What the loaded GPU driver holds resident (bytes; [`note_driver`]).
static DRIVER: AtomicU64 = AtomicU64::new(0);

/// Sets the process's memory budget (bytes).
pub fn set_budget(bytes: u64) {
    BUDGET.store(bytes, Ordering::Relaxed);
}

/// The process's memory budget (bytes).
pub fn budget() -> u64 {
    BUDGET.load(Ordering::Relaxed)
}

/// `bytes` as a message writes it: whole MiB below a GiB, GiB with two decimals above.
pub fn size(bytes: u64) -> String {
    const MIB: f64 = (1u64 << 20) as f64;
    match bytes < 1 << 30 {
        true => format!("{:.0} MiB", bytes as f64 / MIB),
        false => format!("{:.2} GiB", bytes as f64 / (1024.0 * MIB)),
    }
}

/// The process's resident memory now (bytes), where the system tells it (Linux:
/// `/proc/self/statm`'s resident pages); `None` elsewhere.
pub fn resident_bytes() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
        let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
        // SAFETY: sysconf only reads a system constant.
        let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
        Some(pages.saturating_mul(u64::try_from(page).ok()?))
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// The process's peak resident memory so far (bytes; Linux: `/proc/self/status`'s `VmHWM`,
/// the high-water mark of this program's own address space, which unlike `getrusage`'s
/// `ru_maxrss` does not carry the peak of a parent that forked and executed it); `None`
/// elsewhere.
pub fn peak_resident_bytes() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib.saturating_mul(1024))
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// Notes that loading the GPU driver (its libraries, an instance, a device) grew the resident
/// memory by `bytes`; the estimates count every such growth from then on.
pub fn note_driver(bytes: u64) {
    DRIVER.fetch_add(bytes, Ordering::Relaxed);
}

/// What the loaded GPU driver holds ([`note_driver`]; 0 before one is loaded).
pub fn driver_bytes() -> u64 {
    DRIVER.load(Ordering::Relaxed)
}

/// Runs `load` (a step that loads the GPU driver) and notes what it left resident.
pub fn noting_driver<T>(load: impl FnOnce() -> T) -> T {
    let before = resident_bytes();
    let out = load();
    if let (Some(b), Some(a)) = (before, resident_bytes()) {
        note_driver(a.saturating_sub(b));
    }
    out
}
