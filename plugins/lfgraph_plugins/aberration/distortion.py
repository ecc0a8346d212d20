"""Kernel: the radial lens-distortion model of the seed paper (eq. 4) and its exact inverse.

Model
-----
Pixel coordinates are ``(y, x)`` with pixel ``(i, j)`` centred at ``y = i, x = j``. About the
distortion centre ``c = (y_c, x_c)`` an undistorted point ``p_u`` is imaged at::

    p_d = c + (p_u − c)·(1 + k1·ρ² + k2·ρ⁴),   ρ = |p_u − c| / R

``ρ`` is the radial distance **of the undistorted point** divided by a normalisation radius
``R`` in pixels (default: half the image diagonal, ``0.5·hypot(ny, nx)``), so ``k1`` and ``k2``
are dimensionless. (Eq. 4 writes ``r² = sqrt(...)`` about the distorted point: a typo; this is
Brown's model as OpenCV uses it, where ``R`` = the focal length in pixels.) In radial terms the
map is ``ρ_d = g(ρ_u) = ρ_u·(1 + k1·ρ_u² + k2·ρ_u⁴)``.

Inverse
-------
Eq. 5 (divide by the factor at the distorted radius) is only first-order. Here:

* **Resampling an image** (undistortion): every output pixel is an undistorted position; the
  forward model gives its exact source position in the captured image, which is sampled there
  (one map for all views).
* **Points** (distorted → undistorted): ``g(ρ_u) = ρ_d`` is solved by safeguarded Newton
  iteration on the monotonic branch ``[0, ρ_fold)``.

The mapping is a valid warp only where ``g' = 1 + 3·k1·ρ² + 5·k2·ρ⁴ > 0``: coefficients whose
fold radius ``ρ_fold`` lies inside the image are rejected with a ``ValueError`` saying where.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

INTERPOLATIONS = {"linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC, "lanczos": cv2.INTER_LANCZOS4}
#: Names of the nine Table-3 measurement points, row-major (``point`` coordinate 1 … 9).
POINT_NAMES = (
    "top-left", "top", "top-right", "left", "centre", "right", "bottom-left", "bottom", "bottom-right",
)


@dataclass(frozen=True)
class RadialDistortion:
    """Radial distortion ``k1, k2`` about ``centre = (y_c, x_c)`` with radius unit ``norm_radius`` (px)."""

    k1: float
    k2: float
    centre: tuple[float, float]
    norm_radius: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.norm_radius) and self.norm_radius > 0):
            raise ValueError(f"distortion norm_radius must be a positive number of pixels, got {self.norm_radius}")
        if not (np.isfinite(self.k1) and np.isfinite(self.k2)):
            raise ValueError(f"distortion coefficients must be finite, got k1={self.k1}, k2={self.k2}")

    @classmethod
    def for_image(cls, shape: tuple[int, int], *, k1: float, k2: float, centre=None, norm_radius=None):
        """Build the model for a ``(ny, nx)`` image: default centre ``((ny−1)/2, (nx−1)/2)``, ``R = 0.5·hypot(ny, nx)``."""
        ny, nx = shape
        c = ((ny - 1) / 2.0, (nx - 1) / 2.0) if centre is None else (float(centre[0]), float(centre[1]))
        r = 0.5 * float(np.hypot(ny, nx)) if norm_radius is None else float(norm_radius)
        return cls(float(k1), float(k2), c, r)

    @classmethod
    def from_opencv(cls, shape: tuple[int, int], *, k1: float, k2: float, fx: float, cx: float, cy: float,
                    norm_radius: float | None = None):
        """Convert OpenCV / Brown coefficients (centre ``(cx, cy)``, radius unit ``fx`` px) to this model.

        The same displacement in pixels needs ``k1' = k1·(R/fx)²`` and ``k2' = k2·(R/fx)⁴`` for the
        radius unit ``R`` (default half the image diagonal): ``ρ' = r·fx/R``. OpenCV normalises y by
        ``fy``; this radial model uses one unit, exact when ``fx = fy`` (a calibration's ``fy/fx − 1``
        is the size of the approximation).
        """
        ny, nx = shape
        r = 0.5 * float(np.hypot(ny, nx)) if norm_radius is None else float(norm_radius)
        s = r / float(fx)
        return cls(float(k1) * s ** 2, float(k2) * s ** 4, (float(cy), float(cx)), r)

    def g(self, rho: np.ndarray) -> np.ndarray:
        """Normalised distorted radius ``ρ_d = ρ·(1 + k1·ρ² + k2·ρ⁴)``."""
        r2 = rho * rho
        return rho * (1.0 + self.k1 * r2 + self.k2 * r2 * r2)

    def dg(self, rho: np.ndarray) -> np.ndarray:
        """Derivative ``dρ_d/dρ_u = 1 + 3·k1·ρ² + 5·k2·ρ⁴``."""
        r2 = rho * rho
        return 1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2

    def fold_radius(self) -> float:
        """Smallest normalised radius where ``g' = 0`` (the map folds back), ``inf`` if none."""
        a, b = 5.0 * self.k2, 3.0 * self.k1  # a·s² + b·s + 1 = 0 in s = ρ²
        if a == 0.0:
            roots = [-1.0 / b] if b != 0.0 else []
        else:
            disc = b * b - 4.0 * a
            roots = [] if disc < 0 else [(-b - np.sqrt(disc)) / (2 * a), (-b + np.sqrt(disc)) / (2 * a)]
        positive = [s for s in roots if s > 0]
        return float(np.sqrt(min(positive))) if positive else float("inf")

    def check_invertible(self, shape: tuple[int, int]) -> None:
        """Raise ``ValueError`` unless the map is monotonic over a ``(ny, nx)`` image.

        Both directions are checked: the undistorted output grid must stay inside the fold
        radius, and every captured (distorted) pixel must have an undistorted preimage.
        """
        ny, nx = shape
        corners = np.array([[0, 0], [0, nx - 1], [ny - 1, 0], [ny - 1, nx - 1]], dtype=np.float64)
        r_max = float(np.max(np.hypot(corners[:, 0] - self.centre[0], corners[:, 1] - self.centre[1])))
        fold = self.fold_radius()
        head = f"distortion k1={self.k1:g}, k2={self.k2:g} is not invertible over the {ny}×{nx} image: "
        where = (
            f"the radial mapping folds (dr_d/dr_u = 0) at undistorted r = {fold * self.norm_radius:.1f} px from "
            f"the centre (y={self.centre[0]:.1f}, x={self.centre[1]:.1f}), i.e. ρ = {fold:.3f} of the norm "
            f"radius {self.norm_radius:.1f} px"
        )
        if fold * self.norm_radius <= r_max:
            raise ValueError(f"{head}{where}, inside the farthest corner at r = {r_max:.1f} px")
        if np.isfinite(fold):
            g_max = float(self.g(np.float64(fold))) * self.norm_radius
            if g_max <= r_max:
                raise ValueError(
                    f"{head}{where}, where the distorted radius peaks at {g_max:.1f} px: captured pixels "
                    f"beyond it, up to the corner at r = {r_max:.1f} px, have no undistorted preimage"
                )

    def distort_points(self, points: np.ndarray) -> np.ndarray:
        """Forward model (eq. 4): undistorted ``(…, 2)`` ``(y, x)`` points → distorted points."""
        p = np.asarray(points, dtype=np.float64)
        c = np.asarray(self.centre)
        d = p - c
        rho = np.hypot(d[..., 0], d[..., 1]) / self.norm_radius
        r2 = rho * rho
        return c + d * (1.0 + self.k1 * r2 + self.k2 * r2 * r2)[..., None]

    def undistort_radius(self, rho_d: np.ndarray) -> np.ndarray:
        """Solve ``g(ρ_u) = ρ_d`` on the monotonic branch (safeguarded Newton, bisection fallback)."""
        rho_d = np.asarray(rho_d, dtype=np.float64)
        fold = self.fold_radius()
        if np.isfinite(fold):
            g_max = float(self.g(np.float64(fold)))
            bad = rho_d >= g_max
            if np.any(bad):
                worst = float(np.max(rho_d[bad]))
                raise ValueError(
                    f"distortion k1={self.k1:g}, k2={self.k2:g} cannot be inverted at distorted radius "
                    f"{worst * self.norm_radius:.1f} px: the mapping folds at undistorted r = "
                    f"{fold * self.norm_radius:.1f} px, where the distorted radius peaks at "
                    f"{g_max * self.norm_radius:.1f} px"
                )
            hi = np.full_like(rho_d, fold)
        else:
            hi = np.maximum(rho_d, 1.0)
            while np.any(self.g(hi) < rho_d):
                hi = np.where(self.g(hi) < rho_d, hi * 2.0, hi)
        lo = np.zeros_like(rho_d)
        rho = np.clip(rho_d, lo, hi)
        for _ in range(100):
            f = self.g(rho) - rho_d
            lo = np.where(f < 0, rho, lo)
            hi = np.where(f > 0, rho, hi)
            step = f / np.maximum(self.dg(rho), 1e-300)
            new = rho - step
            outside = ~((new > lo) & (new < hi))
            new = np.where(outside, 0.5 * (lo + hi), new)
            if np.all(np.abs(new - rho) <= 1e-15 * np.maximum(1.0, rho)):
                rho = new
                break
            rho = new
        return rho

    def undistort_points(self, points: np.ndarray) -> np.ndarray:
        """Exact inverse: distorted ``(…, 2)`` ``(y, x)`` points → undistorted points."""
        p = np.asarray(points, dtype=np.float64)
        c = np.asarray(self.centre)
        d = p - c
        rho_d = np.hypot(d[..., 0], d[..., 1]) / self.norm_radius
        rho_u = self.undistort_radius(rho_d)
        scale = np.divide(rho_u, rho_d, out=np.ones_like(rho_d), where=rho_d > 0)
        return c + d * scale[..., None]

    def as_attr(self) -> dict:
        """JSON-ready description of the model."""
        return {
            "model": "p_d = c + (p_u - c)(1 + k1 rho^2 + k2 rho^4), rho = |p_u - c| / norm_radius (paper eq. 4)",
            "k1": self.k1,
            "k2": self.k2,
            "centre_yx": list(self.centre),
            "norm_radius_px": self.norm_radius,
        }


def undistortion_maps(model: RadialDistortion, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Source positions ``(map_y, map_x)`` (float64) in the captured image of every undistorted output pixel."""
    model.check_invertible(shape)
    ny, nx = shape
    yy, xx = np.meshgrid(np.arange(ny, dtype=np.float64), np.arange(nx, dtype=np.float64), indexing="ij")
    src = model.distort_points(np.stack([yy, xx], axis=-1))
    return src[..., 0], src[..., 1]


def distortion_maps(model: RadialDistortion, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Source positions in the undistorted image of every distorted pixel (to *simulate* distortion)."""
    model.check_invertible(shape)
    ny, nx = shape
    yy, xx = np.meshgrid(np.arange(ny, dtype=np.float64), np.arange(nx, dtype=np.float64), indexing="ij")
    src = model.undistort_points(np.stack([yy, xx], axis=-1))
    return src[..., 0], src[..., 1]


def remap(image: np.ndarray, map_y: np.ndarray, map_x: np.ndarray, *, interpolation: str = "lanczos",
          out: np.ndarray | None = None) -> np.ndarray:
    """Sample ``image`` (``(y, x)`` or ``(y, x, channel)``) at ``(map_y, map_x)``, borders replicated.

    ``interpolation`` is ``"linear"``, ``"cubic"`` (``cv2.INTER_CUBIC``, Keys a = −0.75),
    ``"lanczos"`` (``cv2.INTER_LANCZOS4``) — OpenCV quantises sub-pixel positions to 1/32 px —
    or ``"spline"``: scipy's exact-position cubic B-spline (slower, no quantisation). ``out``
    (C-contiguous float32 of the image's shape), when given, receives the result.
    """
    image = np.asarray(image, dtype=np.float32)
    if interpolation == "spline":
        planes = image[..., None] if image.ndim == 2 else image
        coords = np.stack([map_y, map_x])
        res = np.stack(
            [ndimage.map_coordinates(planes[..., k], coords, order=3, mode="nearest") for k in range(planes.shape[2])],
            axis=-1,
        ).astype(np.float32)
        res = res[..., 0] if image.ndim == 2 else res
        if out is None:
            return res
        out[...] = res
        return out
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"unknown interpolation {interpolation!r} (choose from {sorted(INTERPOLATIONS) + ['spline']})")
    mx, my = map_x.astype(np.float32, copy=False), map_y.astype(np.float32, copy=False)
    flag = INTERPOLATIONS[interpolation]
    if image.ndim == 3 and image.shape[2] > 4:
        if out is None:
            out = np.empty(image.shape, np.float32)
        for k in range(image.shape[2]):
            out[..., k] = remap(image[..., k], map_y, map_x, interpolation=interpolation)
        return out
    src = np.ascontiguousarray(image)
    if out is None or (image.ndim == 3 and image.shape[2] == 1):
        res = cv2.remap(src, mx, my, flag, borderMode=cv2.BORDER_REPLICATE).reshape(image.shape)
        if out is None:
            return res
        out[...] = res
        return out
    cv2.remap(src, mx, my, flag, dst=out, borderMode=cv2.BORDER_REPLICATE)  # written in place, no copy
    return out


def undistort_views(
    lf: np.ndarray, model: RadialDistortion, *, interpolation: str = "lanczos", weight: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Undistort every view of a ``(u, v, y, x, channel)`` light field with one shared map.

    The map's interpolation weights are computed once, from the exact source positions, and
    applied to all views (:mod:`lfgraph_plugins.aberration.resample`); ``"spline"`` samples
    each view with scipy's cubic B-spline instead.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` float32 views.
    model : RadialDistortion
        The distortion of the captured views.
    interpolation : str, keyword-only
        ``"lanczos"`` (Lanczos-4, 8×8 taps), ``"cubic"`` (Keys a = −0.75, as ``cv2.INTER_CUBIC``),
        ``"catmull-rom"`` (Keys a = −0.5), ``"linear"`` or ``"spline"`` (see :func:`remap`).
    weight : numpy.ndarray, keyword-only, optional
        ``(u, v, y, x)`` confidence; resampled bilinearly and set to 0 where the source position
        falls outside the captured image (those pixels are border-replicated).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray or None)
        The corrected views and weight.
    """
    from lfgraph_plugins.aberration.resample import KERNELS, apply_weights, sparse_weights

    nu, nv, ny, nx, nc = lf.shape
    map_y, map_x = undistortion_maps(model, (ny, nx))
    if interpolation == "spline":
        out = np.empty(lf.shape, dtype=np.float32)
        for iu in range(nu):
            for iv in range(nv):
                remap(lf[iu, iv], map_y, map_x, interpolation="spline", out=out[iu, iv])
    elif interpolation in KERNELS:
        views = np.ascontiguousarray(lf, dtype=np.float32).reshape(nu * nv, ny, nx, nc)
        out = apply_weights(views, sparse_weights(map_y, map_x, (ny, nx), kernel=interpolation)).reshape(lf.shape)
    else:
        raise ValueError(f"unknown interpolation {interpolation!r} (choose from {sorted(KERNELS) + ['spline']})")
    out_w = None
    if weight is not None:
        w = np.ascontiguousarray(weight, dtype=np.float32).reshape(nu * nv, ny, nx, 1)
        out_w = apply_weights(w, sparse_weights(map_y, map_x, (ny, nx), kernel="linear")).reshape(weight.shape)
        inside = ((map_y >= -0.5) & (map_y <= ny - 0.5) & (map_x >= -0.5) & (map_x <= nx - 0.5)).astype(np.float32)
        np.clip(out_w, 0, 1, out=out_w)
        out_w *= inside
    return out, out_w


def measurement_points(shape: tuple[int, int]) -> np.ndarray:
    """The nine Table-3 points ``(y, x)`` of a ``(ny, nx)`` image: corners, edge midpoints, centre (row-major)."""
    ny, nx = shape
    ys = (0.0, (ny - 1) / 2.0, ny - 1.0)
    xs = (0.0, (nx - 1) / 2.0, nx - 1.0)
    return np.array([[y, x] for y in ys for x in xs], dtype=np.float64)


def relative_radial_distortion(model: RadialDistortion, points_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Paper eq. 23 at distorted points: ``R = |p_d − p_ud| / |c − p_ud| × 100`` (%).

    Returns ``(R, p_ud)``. At the distortion centre (``p_ud = c``) R is its limit, 0.
    """
    p_d = np.asarray(points_d, dtype=np.float64)
    p_u = model.undistort_points(p_d)
    num = np.hypot(*(p_d - p_u).T)
    den = np.hypot(*(np.asarray(model.centre) - p_u).T)
    r = np.divide(num, den, out=np.zeros_like(num), where=den > 1e-12) * 100.0
    return r, p_u
