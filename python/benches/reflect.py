"""Throughput and per-call overhead of catoptric.reflect, beside the same solves in Rust.

    python python/benches/reflect.py [N]      (from the repository root; N = 10**6 by default)

On N seeded points seen through a unit sphere (fast solver, f64, all threads), interleaved
21 times: ``reflect``, ``reflect(gradients=True)``, the Rust batch (``_rust_batch``: the core's
``Mirror::reflections_par_into`` on the same pool into answers kept from call to call, as a
Rust render loop keeps them) and the bare solves (``_solves_only``: the same batched solves in
the same tasks, each answer counted and dropped, no arrays); medians of wall and CPU time
(user + system, all threads) and their ratios. Then the Rust batch again as a separate program
(crates/catoptric-core/examples/batch_throughput.rs, built and run here, beside the one-by-one
solves), and the time of one call on one point (best of five × 20 000 calls).
"""

import resource
import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np

import catoptric
from catoptric import _catoptric


def cpu_s():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10**6
    rng = np.random.default_rng(1)
    pts = np.ascontiguousarray(rng.uniform(-2.5, 2.5, size=(n, 3)))
    eye = np.array([0.3, 0.2, 3.0])
    m = catoptric.Mirror.sphere(1.0)
    runs = {
        "reflect": lambda: catoptric.reflect(pts, eye, m),
        "gradients": lambda: catoptric.reflect(pts, eye, m, gradients=True),
        "rust batch": lambda: _catoptric._rust_batch(pts, tuple(eye), m),
        "bare solves": lambda: _catoptric._solves_only(pts, tuple(eye), m),
    }
    _catoptric._rust_batch(pts, tuple(eye), m)  # its kept answers made once
    wall = {k: [] for k in runs}
    cpu = {k: [] for k in runs}
    for _ in range(21):
        for k, f in runs.items():
            t, c = time.perf_counter(), cpu_s()
            out = f()
            cpu[k].append((cpu_s() - c) * 1e3)
            wall[k].append((time.perf_counter() - t) * 1e3)
            del out
    for name, times in (("wall", wall), ("cpu", cpu)):
        med = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
        print(f"{n} points, {name} time, medians of 21 interleaved runs: "
              + ", ".join(f"{k} {v:.1f} ms" for k, v in med.items())
              + f"; reflect / rust batch {med['reflect'] / med['rust batch']:.2f}x, "
              f"reflect / bare solves {med['reflect'] / med['bare solves']:.2f}x, "
              f"gradients / reflect {med['gradients'] / med['reflect']:.2f}x")
    with tempfile.NamedTemporaryFile(suffix=".bin") as f:
        pts.astype("<f8").tofile(f.name)
        rust = subprocess.run(
            ["cargo", "run", "--quiet", "--release", "-p", "catoptric-core", "--features", "rayon",
             "--example", "batch_throughput", "--", f.name, *map(str, eye)],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    print(rust)
    one = pts[:1].copy()
    calls = 20000
    per_call_us = min(timeit.repeat(lambda: catoptric.reflect(one, eye, m), number=calls, repeat=5)) / calls * 1e6
    print(f"one point: {per_call_us:.2f} us a call")


if __name__ == "__main__":
    main()
