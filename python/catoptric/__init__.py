"""Exact reflection points on quadric mirrors, for numpy batches.

A 3D point P, a mirror x² + y² + A z² + B z − C = 0 and a camera centre c: ``reflect`` finds
every point R on the mirror where light from P reflects into c, each with its status, its
law-of-reflection residual, its predicted error and, on request, its exact derivatives with
respect to P, c and the mirror's coefficients (implicit-function theorem). ``project_to_image``
carries them to pixels through a pinhole ``Camera``; ``Scene`` renders a scene file by either of
catoptric's renderers into arrays, and ``compare`` compares two frames as the report does.

    >>> import numpy as np, catoptric
    >>> m = catoptric.Mirror.sphere(1.0)
    >>> out = catoptric.reflect(np.array([[2.0, 1.0, 0.5]]), np.array([0.0, 0.0, 3.0]), m)
    >>> int(out["count"][0])
    1
"""

import numpy as np

from ._catoptric import STATUS, Camera, Mirror, Scene, __version__, compare, reflect

__all__ = ["Camera", "Mirror", "STATUS", "Scene", "compare", "project_to_image", "reflect", "__version__"]


def project_to_image(points, camera, mirror, *, solver="fast", precision="f64", all_solutions=True, threads=None):
    """Pixel coordinates of every image of each of ``points`` (float64 (..., 3), world frame)
    seen by ``camera`` (a ``Camera``) through ``mirror``, with their Jacobian.

    Returns the dict of ``reflect`` (R, count, status, …, the derivatives) and
    ``pixels (..., K, 2)``: (px, py) of each image, px rightward and py downward from the top-left
    corner, NaN where there is none or R is behind the camera; ``in_image (..., K)``: inside the
    ``camera.resolution`` frame; ``dpixels_dP (..., K, 2, 3)``: ∂(px, py)/∂P, the chain of the
    pinhole's derivative at R and ``dR_dP``.
    """
    eye = np.asarray(camera.eye, dtype=np.float64)
    out = reflect(points, eye, mirror, solver=solver, precision=precision,
                  all_solutions=all_solutions, gradients=True, threads=threads)
    forward, right, up = (np.asarray(v) for v in camera.basis)
    f = camera.focal_px
    width, height = camera.resolution
    v = out["R"] - eye
    z = v @ forward
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(z > 0, z, np.nan)
        x, y = (v @ right) / z, (v @ up) / z
        px, py = 0.5 * width + f * x, 0.5 * height - f * y
        # ∂px/∂R = f (r − x f̂)/z, ∂py/∂R = −f (u − y f̂)/z.
        dpx = f * (right - x[..., None] * forward) / z[..., None]
        dpy = -f * (up - y[..., None] * forward) / z[..., None]
    jac = np.stack([dpx, dpy], axis=-2)
    out["pixels"] = np.stack([px, py], axis=-1)
    out["in_image"] = (px >= 0) & (px < width) & (py >= 0) & (py < height)
    out["dpixels_dP"] = jac @ out["dR_dP"]
    return out
