"""Kernel: merge captures of one projection centre, turned about the vertical axis, on a cylinder.

The wide image is what one cylindrical camera at the common projection centre sees: column
``j`` is the azimuth ``θ = θ₀ + j / f`` and row ``i`` the height ``h = (i − cy) / f`` of the
ray ``d = (sin θ, h, cos θ)`` (world frame: x right, y down, z ahead at yaw 0), with ``f`` the
captures' focal length in pixels — so a world point ``P`` lands at
``j = (atan2(P_x, P_z) − θ₀)·f``, ``i = cy + f·P_y / √(P_x² + P_z²)``
(:func:`cylinder_pixel`). Each capture at yaw ψ sees ``d`` at ``K·R_y(−ψ)·d`` (pinhole ``K``);
every wide pixel samples each capture that sees it (bilinear) and the samples are blended with
weights that fall linearly to 0 over ``feather`` pixels towards each capture's left and right
edges (seams blended). A pixel no capture sees is a gap: value 0 and ``coverage`` 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CylinderGeometry:
    """The wide image's grid: ``theta0`` (rad) at column 0, ``f`` px/rad, ``cy``, size."""

    theta0: float
    f: float
    cy: float
    width: int
    height: int

    def to_attrs(self) -> dict:
        return {"projection": "cylinder", "focal_px": self.f, "theta0_rad": self.theta0,
                "centre": [-self.theta0 * self.f, self.cy], "size": [self.width, self.height]}


def _rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def cylinder_geometry(yaws_deg, *, k: np.ndarray, size: tuple[int, int]) -> CylinderGeometry:
    """The cylinder grid covering every capture: ``size = (height, width)`` of the captures."""
    k = np.asarray(k, float)
    height, width = size
    fx, cx, cy = k[0, 0], k[0, 2], k[1, 2]
    left = math.atan((-0.5 - cx) / fx)
    right = math.atan((width - 0.5 - cx) / fx)
    t0 = math.radians(min(yaws_deg)) + left
    t1 = math.radians(max(yaws_deg)) + right
    return CylinderGeometry(theta0=t0, f=float(fx), cy=float(cy), width=int(math.ceil((t1 - t0) * fx)), height=int(height))


def cylinder_pixel(points: np.ndarray, geo: CylinderGeometry) -> np.ndarray:
    """``(n, 2)`` wide-image ``(x, y)`` of world points ``(n, 3)`` relative to the projection centre."""
    p = np.atleast_2d(np.asarray(points, float))
    rho = np.hypot(p[:, 0], p[:, 2])
    return np.column_stack([(np.arctan2(p[:, 0], p[:, 2]) - geo.theta0) * geo.f, geo.cy + geo.f * p[:, 1] / rho])


def capture_maps(geo: CylinderGeometry, *, yaw_deg: float, k: np.ndarray, size: tuple[int, int],
                 feather: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For one capture: float32 ``map_x``, ``map_y`` (capture pixel of each wide pixel) and blend weight."""
    k = np.asarray(k, float)
    height, width = size
    theta = geo.theta0 + np.arange(geo.width) / geo.f
    h = (np.arange(geo.height) - geo.cy) / geo.f
    d = np.stack(np.broadcast_arrays(np.sin(theta)[None, :], h[:, None], np.cos(theta)[None, :]), axis=-1)
    c = d @ _rot_y(-yaw_deg).T
    ahead = c[..., 2] > 1e-6
    z = np.where(ahead, c[..., 2], 1.0)
    mx = k[0, 0] * c[..., 0] / z + k[0, 2]
    my = k[1, 1] * c[..., 1] / z + k[1, 2]
    inside = ahead & (mx >= 0) & (mx <= width - 1) & (my >= 0) & (my <= height - 1)
    edge = np.minimum(mx, width - 1 - mx) + 1.0
    weight = np.where(inside, np.clip(edge / max(feather, 1.0), 0, 1), 0.0)
    return mx.astype(np.float32), my.astype(np.float32), weight.astype(np.float32)


def merge_on_cylinder(images: list[np.ndarray], *, yaws_deg: list[float], k: np.ndarray,
                      feather: float = 16.0) -> tuple[np.ndarray, np.ndarray, CylinderGeometry]:
    """Merge ``(alpha, y, x, channel)`` stacks (one per capture, same shape) into one wide stack.

    Returns
    -------
    wide : numpy.ndarray
        ``(alpha, y, x_wide, channel)`` float32 (0 in gaps).
    coverage : numpy.ndarray
        ``(y, x_wide)`` float32 sum of blend weights (0 = gap).
    geometry : CylinderGeometry
    """
    import cv2

    if len(images) != len(yaws_deg) or not images:
        raise ValueError(f"{len(images)} images for {len(yaws_deg)} yaws")
    shape = images[0].shape
    if any(im.shape != shape for im in images):
        raise ValueError("captures differ in shape: " + ", ".join(str(im.shape) for im in images))
    na, ny, nx, nc = shape
    geo = cylinder_geometry(yaws_deg, k=k, size=(ny, nx))
    acc = np.zeros((na, geo.height, geo.width, nc), np.float32)
    wsum = np.zeros((geo.height, geo.width), np.float32)
    for img, yaw in zip(images, yaws_deg):
        mx, my, w = capture_maps(geo, yaw_deg=yaw, k=k, size=(ny, nx), feather=feather)
        wsum += w
        for a in range(na):
            s = cv2.remap(np.ascontiguousarray(img[a], np.float32), mx, my, cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)
            acc[a] += s.reshape(acc.shape[1:]) * w[..., None]
    wide = np.where(wsum[None, ..., None] > 0, acc / np.maximum(wsum, 1e-12)[None, ..., None], 0).astype(np.float32)
    return wide, wsum, geo


def capture_to_wide(points_xy: np.ndarray, geo: CylinderGeometry, *, yaw_deg: float, k: np.ndarray) -> np.ndarray:
    """``(n, 2)`` wide-image positions of capture pixels ``(x, y)`` (their rays through ``K⁻¹``)."""
    k = np.asarray(k, float)
    p = np.atleast_2d(np.asarray(points_xy, float))
    rays = np.column_stack([(p[:, 0] - k[0, 2]) / k[0, 0], (p[:, 1] - k[1, 2]) / k[1, 1], np.ones(len(p))])
    return cylinder_pixel(rays @ _rot_y(yaw_deg).T, geo)
