"""Throughput and per-call overhead of catoptric.reflect, beside the same solves in Rust.

    python python/benches/reflect.py [N]      (from the repository root; N = 10**6 by default)

On N seeded points seen through a unit sphere (fast solver, f64, all threads), interleaved
eleven times: ``reflect``, ``reflect(gradients=True)`` and the extension's bare Rust loop over
the same solves on the same pool (``_solves_only``: each answer counted and dropped, no arrays);
medians and their ratios. Then the Rust batch as a separate program on the same points
(crates/catoptric-core/examples/batch_throughput.rs, built and run here), and the time of one
call on one point (best of five × 20 000 calls) beside one point's share of the batch.
"""

import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np

import catoptric
from catoptric import _catoptric


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10**6
    rng = np.random.default_rng(1)
    pts = np.ascontiguousarray(rng.uniform(-2.5, 2.5, size=(n, 3)))
    eye = np.array([0.3, 0.2, 3.0])
    m = catoptric.Mirror.sphere(1.0)
    runs = {
        "reflect": lambda: catoptric.reflect(pts, eye, m),
        "gradients": lambda: catoptric.reflect(pts, eye, m, gradients=True),
        "rust": lambda: _catoptric._solves_only(pts, tuple(eye), m),
    }
    times = {k: [] for k in runs}
    for _ in range(11):
        for k, f in runs.items():
            t = time.perf_counter()
            f()
            times[k].append((time.perf_counter() - t) * 1e3)
    med = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
    print(f"{n} points, medians of 11 interleaved runs: reflect {med['reflect']:.1f} ms, "
          f"gradients=True {med['gradients']:.1f} ms ({med['gradients'] / med['reflect']:.2f}x), "
          f"the bare Rust solves {med['rust']:.1f} ms (reflect {med['reflect'] / med['rust']:.2f}x)")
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
    print(f"one point: {per_call_us:.2f} us a call, one point's share of the batch {med['reflect'] / n * 1e3:.2f} us")


if __name__ == "__main__":
    main()
