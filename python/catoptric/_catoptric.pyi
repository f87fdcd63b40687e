from typing import Dict, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str
STATUS: Sequence[str]
"""Names of the ``status`` codes: ``STATUS[code]``; −1 pads a point's unused rows."""

Vec3 = Tuple[float, float, float]

class Mirror:
    """A quadric mirror x² + y² + A z² + B z − C = 0 (mirror frame) on z_min ≤ z ≤ z_max, with a
    reflective face ("positive": σ = +1, "negative") and a pose: the mirror frame's origin at
    ``position`` (world), its z axis along ``axis``. Every argument of ``reflect`` and every
    answer is in the world frame."""

    @staticmethod
    def raw(
        a: float,
        b: float,
        c: float,
        z_range: Optional[Tuple[float, float]] = None,
        *,
        face: str = "positive",
        aperture: Optional[float] = None,
        position: Vec3 = (0.0, 0.0, 0.0),
        axis: Vec3 = (0.0, 0.0, 1.0),
    ) -> "Mirror": ...
    @staticmethod
    def sphere(
        radius: float,
        *,
        z_range: Optional[Tuple[float, float]] = None,
        face: str = "positive",
        aperture: Optional[float] = None,
        position: Vec3 = (0.0, 0.0, 0.0),
        axis: Vec3 = (0.0, 0.0, 1.0),
    ) -> "Mirror": ...
    @staticmethod
    def ellipsoid(
        along: float,
        across: float,
        *,
        z_range: Optional[Tuple[float, float]] = None,
        face: str = "positive",
        aperture: Optional[float] = None,
        position: Vec3 = (0.0, 0.0, 0.0),
        axis: Vec3 = (0.0, 0.0, 1.0),
    ) -> "Mirror": ...
    @staticmethod
    def paraboloid(
        focal_length: float,
        depth: float,
        *,
        z_range: Optional[Tuple[float, float]] = None,
        face: str = "positive",
        aperture: Optional[float] = None,
        position: Vec3 = (0.0, 0.0, 0.0),
        axis: Vec3 = (0.0, 0.0, 1.0),
    ) -> "Mirror": ...
    @staticmethod
    def hyperboloid(
        a: float,
        b: float,
        sheet: str,
        depth: float,
        *,
        z_range: Optional[Tuple[float, float]] = None,
        face: str = "positive",
        aperture: Optional[float] = None,
        position: Vec3 = (0.0, 0.0, 0.0),
        axis: Vec3 = (0.0, 0.0, 1.0),
    ) -> "Mirror": ...
    @property
    def coefficients(self) -> Tuple[float, float, float]: ...
    @property
    def z_range(self) -> Tuple[float, float]: ...
    @property
    def face(self) -> str: ...
    @property
    def pose(self) -> Sequence[Sequence[float]]: ...

def reflect(
    points: npt.NDArray[np.float64],
    eye: npt.NDArray[np.float64],
    mirror: Mirror,
    *,
    solver: str = "fast",
    precision: str = "f64",
    all_solutions: bool = True,
    gradients: bool = False,
    threads: Optional[int] = None,
) -> Dict[str, np.ndarray]:
    """Every reflection point of light from each of ``points`` (float64, C-contiguous, shape
    (..., 3), world frame) into the camera centre ``eye`` (shape (3,) or the points' shape) on
    ``mirror``.

    solver: "fast" (default; exact, the convex face's closed paths with the polynomial solver
    behind them), "quadric-intersection", "polynomial" or "reference"; precision "f64" or "f32".
    all_solutions=False keeps the one nearest the camera. threads: rayon threads (None: all
    cores); the GIL is released while solving.

    Returns a dict, K the most rows any point has (at least 1), NaN-padded:
    R (..., K, 3); count (...,) int64; status (..., K) int8 (``STATUS[code]``: ok, not_visible,
    degenerate; −1 pads); residual_rad (..., K): the law-of-reflection residual; predicted_error
    (..., K): the first-order error estimate of R (scene units) for the precision solved in.
    gradients=True adds dR_dP, dR_deye (..., K, 3, 3): entry [i, j] = ∂R_i/∂x_j, and dR_dmirror
    (..., K, 3, 3): columns A, B, C; NaN where R is a ring's sample or at a fold. The rows of a
    point are those of ``catoptric project``'s CSV, bit for bit."""
