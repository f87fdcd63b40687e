"""Exact reflection points on quadric mirrors, for numpy batches.

A 3D point P, a mirror x² + y² + A z² + B z − C = 0 and a camera centre c: ``reflect`` finds
every point R on the mirror where light from P reflects into c, each with its status, its
law-of-reflection residual, its predicted error and, on request, its exact derivatives with
respect to P, c and the mirror's coefficients (implicit-function theorem).

    >>> import numpy as np, catoptric
    >>> m = catoptric.Mirror.sphere(1.0)
    >>> out = catoptric.reflect(np.array([[2.0, 1.0, 0.5]]), np.array([0.0, 0.0, 3.0]), m)
    >>> int(out["count"][0])
    1
"""

from ._catoptric import STATUS, Mirror, __version__, reflect

__all__ = ["Mirror", "STATUS", "reflect", "__version__"]
