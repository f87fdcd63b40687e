"""Throughput and per-call overhead of catoptric.reflect, beside the same loop in Rust.

    python python/benches/reflect.py [N]      (from the repository root; N = 10**6 by default)

Prints the median of five runs of reflect on N seeded points seen through a unit sphere
(fast solver, f64, all threads), the same with gradients=True, the Rust batch on the same
points and threads (crates/catoptric-core/examples/batch_throughput.rs, built and run here),
and the time of one call on one point (median of 20 000 calls) less one point's share of the
batch: the per-call overhead.
"""

import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np

import catoptric


def median_ms(f, runs=5):
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        ts.append((time.perf_counter() - t) * 1e3)
    return sorted(ts)[runs // 2]


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10**6
    rng = np.random.default_rng(1)
    pts = np.ascontiguousarray(rng.uniform(-2.5, 2.5, size=(n, 3)))
    eye = np.array([0.3, 0.2, 3.0])
    m = catoptric.Mirror.sphere(1.0)
    plain = median_ms(lambda: catoptric.reflect(pts, eye, m))
    grads = median_ms(lambda: catoptric.reflect(pts, eye, m, gradients=True))
    with tempfile.NamedTemporaryFile(suffix=".bin") as f:
        pts.astype("<f8").tofile(f.name)
        rust = subprocess.run(
            ["cargo", "run", "--quiet", "--release", "-p", "catoptric-core", "--features", "rayon",
             "--example", "batch_throughput", "--", f.name, *map(str, eye)],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    one = pts[:1].copy()
    calls = 20000
    per_call_us = min(timeit.repeat(lambda: catoptric.reflect(one, eye, m), number=calls, repeat=5)) / calls * 1e6
    print(f"python {n} points: reflect median {plain:.1f} ms, gradients=True {grads:.1f} ms ({grads / plain:.2f}x)")
    print(rust)
    print(f"one point: {per_call_us:.2f} us a call, of which one point's solve {plain / n * 1e3:.2f} us")


if __name__ == "__main__":
    main()
