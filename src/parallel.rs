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

use std::sync::atomic::{AtomicUsize, Ordering};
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
    rayon::scope(|s| {
        for _ in 1..rayon::current_num_threads().min(n) {
            s.spawn(|_| run());
        }
        run();
        // The other threads' last items: spin, do not sleep (module docs). A spawned task that
        // no thread has started yet is run by this thread when the scope ends (it finds no item).
        while done.load(Ordering::Acquire) < n {
            std::hint::spin_loop();
        }
    });
    results
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("a work item panicked")
                .expect("every item ran")
        })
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
}
