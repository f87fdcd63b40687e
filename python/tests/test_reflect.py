"""catoptric.reflect: the CLI's answers bit for bit, the law of reflection, the derivatives
against differences of reflect itself, and the messages bad input gets."""

import csv
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import catoptric

ROOT = Path(__file__).resolve().parents[2]

# (name, mirror, CLI --quadric, --z-range, --face, eye, the box the points are drawn from):
# convex and concave faces of every kind.
MIRRORS = [
    ("sphere outside", catoptric.Mirror.sphere(1.0), (1.0, 0.0, 1.0), (-1.0, 1.0), "positive", (0.3, 0.2, 3.0), ((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5))),
    ("ellipsoid inside", catoptric.Mirror.ellipsoid(1.5, 1.0, face="negative"), ((1.0 / 1.5) ** 2, 0.0, 1.0), (-1.5, 1.5), "negative", (0.1, -0.2, 0.3), ((-0.6, -0.6, -1.1), (0.6, 0.6, 1.1))),
    ("paraboloid dish", catoptric.Mirror.paraboloid(0.25, 0.6, face="negative"), (0.0, -1.0, 0.0), (0.0, 0.6), "negative", (0.05, 0.0, 0.9), ((-0.6, -0.6, 0.1), (0.6, 0.6, 1.5))),
    ("hyperboloid sheet", catoptric.Mirror.hyperboloid(1.0, 1.0, "upper", 1.5), None, None, "positive", (0.0, 0.1, 0.0), ((-3.0, -3.0, -1.0), (3.0, 3.0, 2.0))),
]


def cli_binary():
    path = Path(os.environ.get("CATOPTRIC_BIN", ROOT / "target" / "release" / "catoptric"))
    if path.exists():
        return path
    if os.environ.get("CATOPTRIC_REQUIRE_BIN"):
        pytest.fail(f"{path}: the catoptric binary is needed (cargo build --release)")
    pytest.skip(f"{path} not built (cargo build --release): the CLI comparison did not run")


def seeded_points(n, seed, box=((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5))):
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(rng.uniform(box[0], box[1], size=(n, 3)))


def cli_rows(tmp_path, mirror, quadric, z_range, face, eye, points, solver, precision):
    a, b, c = quadric if quadric else mirror.coefficients
    z0, z1 = z_range if z_range else mirror.z_range
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    with open(src, "w") as f:
        f.write("x,y,z\n")
        for p in points:
            f.write(",".join(repr(float(x)) for x in p) + "\n")
    subprocess.run(
        [str(cli_binary()), "project", f"--quadric={a!r},{b!r},{c!r}", f"--z-range={z0!r},{z1!r}",
         "--face", face, f"--eye={eye[0]!r},{eye[1]!r},{eye[2]!r}", "--points", str(src),
         "--out", str(out), "--solver", solver, "--precision", precision],
        check=True, capture_output=True,
    )
    with open(out) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("solver", ["fast", "quadric-intersection", "polynomial", "reference"])
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_reflect_equals_the_cli_bit_for_bit(tmp_path, solver, precision):
    compared = 0
    for seed, (name, mirror, quadric, z_range, face, eye, box) in enumerate(MIRRORS):
        points = seeded_points(60 if solver == "reference" else 200, seed, box)
        out = catoptric.reflect(points, np.array(eye), mirror, solver=solver, precision=precision)
        rows = cli_rows(tmp_path, mirror, quadric, z_range, face, eye, points, solver, precision)
        by_point = {}
        for r in rows:
            by_point.setdefault(int(r["point"]), []).append(r)
        for i in range(len(points)):
            got = by_point[i]
            assert catoptric.STATUS[out["status"][i, 0]] == got[0]["status"], (name, i)
            if got[0]["solution"] == "":
                assert out["count"][i] == 0, (name, i)
                continue
            assert out["count"][i] == len(got), (name, i)
            for k, r in enumerate(got):
                want = [float(r["rx"]), float(r["ry"]), float(r["rz"])]
                assert out["R"][i, k].tolist() == want, (name, solver, precision, i, k)
                assert out["residual_rad"][i, k] == float(r["residual_rad"])
                compared += 1
    assert compared > 100


@pytest.mark.parametrize("name,mirror,quadric,z_range,face,eye,box", MIRRORS)
def test_every_point_obeys_the_law_of_reflection(name, mirror, quadric, z_range, face, eye, box):
    points = seeded_points(500, 7, box)
    out = catoptric.reflect(points, np.array(eye), mirror)
    ok = out["status"][:, 0] == 0
    assert ok.sum() > 50, name
    a, b, c = mirror.coefficients
    for i in np.flatnonzero(ok):
        for k in range(out["count"][i]):
            r = out["R"][i, k]
            assert abs(r[0] ** 2 + r[1] ** 2 + a * r[2] ** 2 + b * r[2] - c) < 1e-12 * max(1.0, abs(c))
            n = np.array([r[0], r[1], a * r[2] + 0.5 * b])
            n /= np.linalg.norm(n)
            uc = (np.array(eye) - r) / np.linalg.norm(np.array(eye) - r)
            up = (points[i] - r) / np.linalg.norm(points[i] - r)
            assert np.linalg.norm(2 * np.dot(n, uc) * n - uc - up) < 1e-9
            assert out["residual_rad"][i, k] < 1e-9
            assert out["predicted_error"][i, k] > 0
        assert np.isnan(out["R"][i, out["count"][i]:]).all()


def test_shapes_broadcast_and_options():
    m = catoptric.Mirror.sphere(1.0, position=(1.0, 2.0, 3.0), axis=(0.0, 1.0, 1.0))
    pts = seeded_points(24, 3).reshape(2, 4, 3, 3) + np.array([1.0, 2.0, 3.0])
    eye = np.array([1.3, 2.2, 6.0])
    out = catoptric.reflect(pts, eye, m)
    k = out["R"].shape[-2]
    assert out["R"].shape == (2, 4, 3, k, 3) and out["count"].shape == (2, 4, 3)
    assert out["status"].shape == (2, 4, 3, k) and out["status"].dtype == np.int8
    per_point = catoptric.reflect(pts, np.ascontiguousarray(np.broadcast_to(eye, pts.shape)), m)
    for key in out:
        np.testing.assert_array_equal(out[key], per_point[key])
    one = catoptric.reflect(pts, eye, m, threads=1)
    np.testing.assert_array_equal(one["R"], out["R"])
    nearest = catoptric.reflect(pts, eye, m, all_solutions=False)
    assert nearest["R"].shape[-2] == 1
    np.testing.assert_array_equal(nearest["R"][..., 0, :], out["R"][..., 0, :])


def jacobian(f, x, h):
    """Central differences of f (an array) by each coordinate of the 3-vector x: columns j."""
    cols = []
    for j in range(3):
        d = np.zeros(3)
        d[j] = h
        cols.append((f(x + d) - f(x - d)) / (2 * h))
    return np.array(cols).T


def differences(points, eye, mirror, i, h):
    """Central differences of R of point i by P and by c (one solution, same branch)."""
    by_p = jacobian(lambda p: catoptric.reflect(p[None, :], eye, mirror)["R"][0, 0], points[i], h)
    by_e = jacobian(lambda e: catoptric.reflect(points[i : i + 1], e, mirror)["R"][0, 0], eye, h)
    return by_p, by_e


def test_gradients_match_differences_of_reflect_on_a_posed_mirror():
    m = catoptric.Mirror.ellipsoid(1.2, 0.8, position=(0.5, -1.0, 2.0), axis=(0.3, 0.2, 1.0))
    eye = np.array([0.9, -0.6, 4.5])
    points = seeded_points(200, 11) + np.array([0.5, -1.0, 2.0])
    out = catoptric.reflect(points, eye, m, gradients=True)
    checked = 0
    for i in np.flatnonzero(out["count"] == 1):
        if out["predicted_error"][i, 0] > 1e-13:
            continue  # ill-conditioned: f64 differences lose the digits
        dp, de = differences(points, eye, m, i, 1e-6)
        for exact, fd in [(out["dR_dP"][i, 0], dp), (out["dR_deye"][i, 0], de)]:
            assert np.linalg.norm(exact - fd) <= 1e-5 * np.linalg.norm(exact)
        checked += 1
    assert checked > 30
    assert np.isnan(out["dR_dP"][out["count"] == 0]).all()


def test_gradients_leave_the_answers_unchanged():
    m = catoptric.Mirror.paraboloid(0.25, 0.6, face="negative")
    pts, eye = seeded_points(300, 5, MIRRORS[2][-1]), np.array([0.05, 0.0, 0.9])
    a = catoptric.reflect(pts, eye, m)
    b = catoptric.reflect(pts, eye, m, gradients=True)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert b["dR_dmirror"].shape == b["R"].shape[:-1] + (3, 3)


def test_the_gil_is_released_while_solving():
    """A Python thread keeps running while another thread's reflect solves: with the GIL held
    through the solve it could not run at all between the call's start and its end."""
    m = catoptric.Mirror.sphere(1.0)
    pts, eye = seeded_points(100000, 9), np.array([0.0, 0.0, 3.0])
    span, results = {}, {}

    def run():
        t0 = time.perf_counter()
        results["R"] = catoptric.reflect(pts, eye, m, solver="polynomial", threads=1)["R"]
        span["call"] = (t0, time.perf_counter())

    worker = threading.Thread(target=run)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    t0, t1 = span["call"]
    margin = 0.1 * (t1 - t0)
    inside = sum(t0 + margin < t < t1 - margin for t in ticks)
    assert inside > 1000, f"the main thread ran {inside} times inside the {1e3 * (t1 - t0):.0f} ms call"
    np.testing.assert_array_equal(results["R"], catoptric.reflect(pts, eye, m, solver="polynomial")["R"])


@pytest.mark.parametrize(
    "call,error,message",
    [
        (lambda m: catoptric.reflect(np.zeros((4, 2)), np.zeros(3), m), ValueError, "points has shape [4, 2]: expected (..., 3)"),
        (lambda m: catoptric.reflect(np.zeros((4, 3), dtype=np.int64), np.zeros(3), m), TypeError, "points: expected a float64 numpy array"),
        (lambda m: catoptric.reflect([[1.0, 2.0, 3.0]], np.zeros(3), m), TypeError, "points: expected a float64 numpy array"),
        (lambda m: catoptric.reflect(np.zeros((4, 6))[:, ::2], np.zeros(3), m), ValueError, "points is not C-contiguous"),
        (lambda m: catoptric.reflect(np.array([[0.0, np.nan, 1.0]]), np.zeros(3), m), ValueError, "points: row 0 is [0.0, NaN, 1.0]: coordinates must be finite"),
        (lambda m: catoptric.reflect(np.zeros((4, 3)), np.array([0.0, 0.0, np.inf]), m), ValueError, "eye: row 0"),
        (lambda m: catoptric.reflect(np.zeros((4, 3)), np.zeros((2, 3)), m), ValueError, "eye has shape [2, 3]: expected (3,) or the points' shape [4, 3]"),
        (lambda m: catoptric.reflect(np.zeros((4, 3)), np.zeros(3), m, solver="newton"), ValueError, 'solver="newton": expected one of fast, quadric-intersection, polynomial, reference'),
        (lambda m: catoptric.reflect(np.zeros((4, 3)), np.zeros(3), m, precision="f16"), ValueError, 'precision="f16"'),
        (lambda m: catoptric.reflect(np.zeros((4, 3)), np.zeros(3), m, threads=0), ValueError, "threads=0"),
        (lambda m: catoptric.Mirror.sphere(-1.0), ValueError, "radius"),
        (lambda m: catoptric.Mirror.sphere(1.0, face="front"), ValueError, 'face="front"'),
        (lambda m: catoptric.Mirror.hyperboloid(1.0, 1.0, "middle", 1.0), ValueError, 'sheet="middle"'),
        (lambda m: catoptric.Mirror.raw(0.0, -1.0, 0.0), ValueError, "unbounded: give z_range"),
        (lambda m: catoptric.Mirror.sphere(1.0, axis=(0.0, 0.0, 0.0)), ValueError, "axis=(0, 0, 0)"),
    ],
)
def test_bad_input_raises_with_a_message(call, error, message):
    with pytest.raises(error) as e:
        call(catoptric.Mirror.sphere(1.0))
    assert message in str(e.value)


def test_the_package_docstring_example_runs():
    import doctest

    failed, tried = doctest.testmod(catoptric, raise_on_error=False)
    assert tried >= 3 and failed == 0


def test_a_wider_point_after_the_first_thousand_widens_every_row_in_place():
    """The width K is guessed from the first 1 024 points; a later point with more reflection
    points widens the arrays, the earlier rows kept and padded."""
    name, mirror, quadric, z_range, face, eye, box = MIRRORS[1]
    sample = seeded_points(400, 2, box)
    counts = catoptric.reflect(sample, np.array(eye), mirror)["count"]
    one, many = sample[np.argmax(counts == 1)], sample[np.argmax(counts)]
    assert counts.max() >= 2
    batch = np.ascontiguousarray(np.array([one] * 1500 + [many] * 700 + [one] * 10))
    out = catoptric.reflect(batch, np.array(eye), mirror, gradients=True, threads=2)
    k = out["R"].shape[1]
    assert k == counts.max()
    for p, rows in [(one, slice(0, 1500)), (many, slice(1500, 2200)), (one, slice(2200, None))]:
        single = catoptric.reflect(p[None, :].copy(), np.array(eye), mirror, gradients=True)
        c = single["count"][0]
        assert (out["count"][rows] == c).all()
        for key in ["R", "residual_rad", "predicted_error", "status", "dR_dP"]:
            got = out[key][rows]
            np.testing.assert_array_equal(got[:, :c], np.broadcast_to(single[key][0, :c], got[:, :c].shape))
        assert np.isnan(out["R"][rows][:, c:]).all() and (out["status"][rows][:, c:] == -1).all()


def test_an_eye_that_broadcasts_is_one_eye_per_point():
    m = catoptric.Mirror.sphere(1.0)
    pts = seeded_points(8, 12).reshape(2, 4, 3)
    eyes = np.array([[[0.0, 0.0, 3.0]], [[0.5, 0.2, 2.5]]])  # (2, 1, 3)
    out = catoptric.reflect(pts, eyes, m)
    for i in range(2):
        one = catoptric.reflect(np.ascontiguousarray(pts[i]), eyes[i, 0], m)
        np.testing.assert_array_equal(out["R"][i][:, : one["R"].shape[1]], one["R"])
