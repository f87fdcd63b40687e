from typing import Any, Dict, Optional, Sequence, Tuple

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
    (..., 3), world frame) into the camera centre ``eye`` (shape (3,), the points' shape, or any
    shape that broadcasts to it) on ``mirror``.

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

class Camera:
    """A pinhole camera (the scene format's): pixel (px, py) rightward and downward from the
    top-left corner, pixel centres at half-integers, ``focal_px`` pixels per unit tangent."""

    def __init__(
        self,
        eye: Vec3,
        target: Vec3,
        *,
        up: Vec3 = (0.0, 0.0, 1.0),
        fov_y_deg: float = 45.0,
        resolution: Tuple[int, int] = (640, 480),
    ) -> None: ...
    @property
    def eye(self) -> Vec3: ...
    @property
    def target(self) -> Vec3: ...
    @property
    def fov_y_deg(self) -> float: ...
    @property
    def resolution(self) -> Tuple[int, int]: ...
    @property
    def focal_px(self) -> float: ...
    @property
    def basis(self) -> Tuple[Vec3, Vec3, Vec3]:
        """Unit (forward, right, up)."""
    def project(self, p: Vec3) -> Optional[Tuple[float, float, float]]:
        """(px, py, depth) of a world point, or None behind the camera."""

class Scene:
    """A scene file, loaded and validated as ``catoptric`` loads it (a bad file raises
    ValueError with its file, line and field)."""

    @staticmethod
    def load(path: str) -> "Scene": ...
    @property
    def name(self) -> str: ...
    @property
    def frames(self) -> int: ...
    @property
    def warnings(self) -> Sequence[str]: ...
    @property
    def mirror(self) -> Mirror: ...
    def camera(self, frame: int = 0) -> Camera: ...
    def render(
        self,
        method: str = "forward",
        frame: int = 0,
        *,
        solver: str = "fast",
        precision: str = "f64",
        occlusion: str = "exact",
        cpvv: Optional[bool] = None,
        spp: int = 1,
        seed: Optional[int] = None,
    ) -> Dict[str, Any]:
        """Frame ``frame`` by "forward" or "reference": rgb (H, W, 3) float32 linear, mask (H, W)
        bool, object_id (H, W) uint32, source_point and reflection_point (H, W, 3) float64 (NaN
        where none), predicted_error_px (H, W) float32 — the ``render`` command's EXRs before
        their f32 rounding of points — and "scene", "frame" for ``compare``."""

def compare(a: Dict[str, Any], b: Dict[str, Any]) -> Dict[str, Any]:
    """The report's comparison of frame ``a`` (under test) with ``b`` (the reference) on the
    scene and frame ``a`` names: the keys of metrics.json's "main" (displacement_px, cracks,
    psnr, ssim, FLIP, …). ``b`` may come from any renderer with the same arrays."""
