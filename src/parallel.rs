//! A parallel loop for the frame's short stages.
//!
//! A rayon parallel iterator ends with its calling thread waiting on a latch for the items other
//! threads took; when it runs out of work first it goes to sleep, and on this project's 2-core
//! virtual machine a sleeping thread takes about 0.1 ms to wake (measured: both threads' last
//! projection items ended 0.12–0.14 ms before the parallel iterator returned, in a stage of
//! 0.6 ms). In a frame of a few milliseconds, made of a dozen such stages, that is a large share.
//! [`map_spinning`] hands the items out one at a time from an atomic counter to the calling
//! thread and the pool's other threads, and the calling thread spins (with the CPU's pause hint)
//! until the last item is done instead of sleeping.
//!
//! Between stages the pool's other threads still fall asleep (the frame's serial steps last
//! long enough), and each stage waited for them to wake: ≈ 33 µs on average for each of a
//! frame's ten stages. [`with_team`] keeps them for a whole frame: they spin between stages,
//! and [`map_spinning`] inside it hands each stage to them directly.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// `work(&mut state, item)` for every item of `items`, on the calling thread and the other
/// threads of the current rayon pool (each thread taking part makes its `state` once with
/// `init`), items taken one at a time in order; returns the results in the items' order. The
/// calling thread spins, not sleeps, while the last items finish on other threads (module docs),
/// so items should be short (tens of microseconds).
pub fn map_spinning<T: Send, S, R: Send>(
    items: Vec<T>,
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, T) -> R + Sync,
) -> Vec<R> {
    let n = items.len();
    let slots: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let run = || {
        let mut state = None;
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break;
            }
            let item = slots[i]
                .lock()
                .expect("a work item panicked")
                .take()
                .expect("each item is taken once");
            let state = state.get_or_insert_with(&init);
            let r = work(state, item);
            *results[i].lock().expect("a work item panicked") = Some(r);
            done.fetch_add(1, Ordering::Release);
        }
    };
    if IN_TEAM_JOB.get() {
        // Nested inside a team's stage: the whole of this one on this thread.
        run();
    } else if let Some(team) = current_team() {
        team.run_stage(&run);
    } else {
        rayon::scope(|s| {
            for _ in 1..rayon::current_num_threads().min(n) {
                s.spawn(|_| run());
            }
            run();
            // The other threads' last items: spin, do not sleep (module docs). A spawned task
            // that no thread has started yet is run by this thread when the scope ends (it
            // finds no item).
            while done.load(Ordering::Acquire) < n {
                std::hint::spin_loop();
            }
        });
    }
    results
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("a work item panicked")
                .expect("every item ran")
        })
        .collect()
}

/// The stage a team's threads are to run: the address of its closure, lifetime erased (see
/// [`Team::run_stage`] for why it cannot dangle).
#[derive(Clone, Copy)]
struct StageRef(*const (dyn Fn() + Sync));

// SAFETY: the closure behind it is `Sync`; the pointer is only dereferenced while the stage
// that owns the closure waits for every thread running it (`Team::run_stage`).
unsafe impl Send for StageRef {}

/// The pool's threads kept for one frame ([`with_team`]).
struct Team {
    /// The stage on offer, if any; a thread joins it only under this lock.
    stage: Mutex<Option<StageRef>>,
    /// Bumped when a stage is offered (helpers look at the lock only when it changes).
    offered: AtomicUsize,
    /// Helpers inside the stage on offer or just withdrawn.
    active: AtomicUsize,
    /// The frame is over: helpers return.
    finished: AtomicBool,
}

thread_local! {
    /// The team this thread leads, while [`with_team`] runs.
    static TEAM: Cell<Option<*const Team>> = const { Cell::new(None) };
    /// This thread is running a team's stage (a nested [`map_spinning`] runs inline).
    static IN_TEAM_JOB: Cell<bool> = const { Cell::new(false) };
}

fn current_team() -> Option<&'static Team> {
    // SAFETY: TEAM is set only for the duration of `with_team`, whose team outlives every call
    // made on this thread inside it; the reference is not kept past the call that takes it.
    TEAM.get().map(|t| unsafe { &*t })
}

/// Sets a flag for the life of the guard.
struct FlagGuard(&'static std::thread::LocalKey<Cell<bool>>);

impl FlagGuard {
    fn set(key: &'static std::thread::LocalKey<Cell<bool>>) -> Self {
        key.set(true);
        Self(key)
    }
}

impl Drop for FlagGuard {
    fn drop(&mut self) {
        self.0.set(false);
    }
}

impl Team {
    /// Offers `run` to the helpers, runs it on this thread, withdraws it and waits until no
    /// helper is inside it. The wait also runs when `run` panics (a guard), so the closure,
    /// borrowed from this stack frame, outlives every use of its erased address.
    fn run_stage(&self, run: &(dyn Fn() + Sync)) {
        struct Withdraw<'a>(&'a Team);
        impl Drop for Withdraw<'_> {
            fn drop(&mut self) {
                *self.0.stage.lock().unwrap_or_else(|e| e.into_inner()) = None;
                while self.0.active.load(Ordering::Acquire) > 0 {
                    std::hint::spin_loop();
                }
            }
        }
        // SAFETY (lifetime erased): see above; `Withdraw` runs before `run` can go away.
        let erased: *const (dyn Fn() + Sync + 'static) = unsafe {
            std::mem::transmute::<*const (dyn Fn() + Sync + '_), *const (dyn Fn() + Sync)>(run)
        };
        let _withdraw = Withdraw(self);
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = Some(StageRef(erased));
        self.offered.fetch_add(1, Ordering::Release);
        let _in_job = FlagGuard::set(&IN_TEAM_JOB);
        run();
    }

    /// A helper's loop: spin until a stage is offered, join it (under the lock, so never one
    /// already withdrawn), run it; return when the frame is over.
    fn help(&self) {
        struct Leave<'a>(&'a AtomicUsize);
        impl Drop for Leave<'_> {
            fn drop(&mut self) {
                self.0.fetch_sub(1, Ordering::Release);
            }
        }
        let mut seen = 0;
        while !self.finished.load(Ordering::Acquire) {
            let offered = self.offered.load(Ordering::Acquire);
            if offered == seen {
                std::hint::spin_loop();
                continue;
            }
            seen = offered;
            let stage = {
                let offer = self.stage.lock().unwrap_or_else(|e| e.into_inner());
                if offer.is_some() {
                    self.active.fetch_add(1, Ordering::AcqRel);
                }
                *offer
            };
            if let Some(StageRef(run)) = stage {
                let _leave = Leave(&self.active);
                let _in_job = FlagGuard::set(&IN_TEAM_JOB);
                // SAFETY: joined under the lock while on offer; the offering thread waits for
                // `active` to drop to zero before the closure can go away (`run_stage`).
                unsafe { (*run)() };
            }
        }
    }
}

/// Runs `f` on this thread with the current rayon pool's other threads kept as a team: between
/// the [`map_spinning`] stages inside `f` they spin instead of sleeping, and each stage is handed
/// to them directly (module docs). For a frame's worth of short stages; the helpers spin until
/// `f` returns. Nested inside another team it just runs `f`.
pub fn with_team<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if TEAM.get().is_some() || IN_TEAM_JOB.get() || rayon::current_num_threads() < 2 {
        return f();
    }
    let team = Team {
        stage: Mutex::new(None),
        offered: AtomicUsize::new(0),
        active: AtomicUsize::new(0),
        finished: AtomicBool::new(false),
    };
    struct Finish<'a>(&'a Team);
    impl Drop for Finish<'_> {
        fn drop(&mut self) {
            TEAM.set(None);
            self.0.finished.store(true, Ordering::Release);
        }
    }
    rayon::scope(|s| {
        for _ in 1..rayon::current_num_threads() {
            s.spawn(|_| team.help());
        }
        // Helpers stop when `f` returns or panics.
        let _finish = Finish(&team);
        TEAM.set(Some(&team as *const Team));
        f()
    })
}

/// `f` over `items` in parallel, `chunk` at a time through [`map_spinning`] (for items of a
/// few hundred nanoseconds, whose one-at-a-time hand-out would cost as much as the work); the
/// results in the items' order.
pub fn map_chunks<T: Send, R: Send>(
    items: Vec<T>,
    chunk: usize,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let chunk = chunk.max(1);
    let mut chunks = Vec::with_capacity(items.len().div_ceil(chunk));
    let mut it = items.into_iter().peekable();
    while it.peek().is_some() {
        chunks.push(it.by_ref().take(chunk).collect::<Vec<T>>());
    }
    map_spinning(
        chunks,
        || (),
        |_, c| c.into_iter().map(&f).collect::<Vec<R>>(),
    )
    .into_iter()
    .flatten()
    .collect()
}

/// `out[k] = f(&items[k])` for every `k` (`out` as long as `items`), in parallel chunks of
/// `chunk` items written in place through [`map_spinning`] (the caller keeps `out` across frames:
/// no allocation).
pub fn map_into<I: Sync, O: Send>(
    items: &[I],
    out: &mut [O],
    chunk: usize,
    f: impl Fn(&I) -> O + Sync,
) {
    map_into_indexed(items, out, chunk, |_, item| f(item));
}

/// [`map_into`] with the item's index: `out[k] = f(k, &items[k])`.
pub fn map_into_indexed<I: Sync, O: Send>(
    items: &[I],
    out: &mut [O],
    chunk: usize,
    f: impl Fn(usize, &I) -> O + Sync,
) {
    assert_eq!(items.len(), out.len(), "one output per item");
    let chunks: Vec<_> = items
        .chunks(chunk)
        .zip(out.chunks_mut(chunk))
        .enumerate()
        .collect();
    map_spinning(
        chunks,
        || (),
        |_, (c, (items, out))| {
            for (k, (i, o)) in items.iter().zip(out).enumerate() {
                *o = f(c * chunk + k, i);
            }
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_runs_once_and_results_keep_their_order() {
        for n in [0usize, 1, 2, 7, 1000] {
            let inits = AtomicUsize::new(0);
            let out = map_spinning(
                (0..n).collect(),
                || inits.fetch_add(1, Ordering::Relaxed),
                |_, i| i * i,
            );
            assert_eq!(out, (0..n).map(|i| i * i).collect::<Vec<_>>());
            assert!(inits.load(Ordering::Relaxed) <= rayon::current_num_threads().max(1));
            let mut squares = vec![0; n];
            map_into(&(0..n).collect::<Vec<_>>(), &mut squares, 3, |&i| i * i);
            assert_eq!(squares, out);
        }
    }

    /// Inside a team, stage after stage (with serial work between them) runs every item once,
    /// results in order, nested stages included; a panicking item reaches the caller instead of
    /// hanging the team, and the pool serves the next team.
    #[test]
    fn a_team_runs_every_stage_and_passes_panics_on() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            with_team(|| {
                for stage in 0..200usize {
                    let n = stage % 37;
                    let out = map_spinning(
                        (0..n).collect(),
                        || (),
                        |_, i| {
                            // Nested: runs on this thread, whole.
                            let inner = map_spinning((0..3).collect(), || (), |_, k| k + i);
                            (i * stage, inner)
                        },
                    );
                    assert_eq!(out.len(), n);
                    for (i, (v, inner)) in out.into_iter().enumerate() {
                        assert_eq!(v, i * stage);
                        assert_eq!(inner, vec![i, i + 1, i + 2]);
                    }
                    // Serial work between stages (the helpers spin meanwhile).
                    std::hint::black_box((0..2000).sum::<u64>());
                }
            })
        });
        let panicked = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| {
                with_team(|| {
                    map_spinning(
                        (0..64).collect(),
                        || (),
                        |_, i: usize| {
                            assert!(i != 40, "item 40");
                            i
                        },
                    )
                })
            })
        }));
        assert!(panicked.is_err());
        // The pool is usable afterwards.
        assert_eq!(
            pool.install(|| with_team(|| map_spinning(vec![1, 2], || (), |_, x| x))),
            vec![1, 2]
        );
    }
}
