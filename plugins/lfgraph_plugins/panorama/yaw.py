"""Kernel: the relative yaw of two captures from their central views (features + pure rotation).

Two captures taken by turning the camera about the vertical axis through its projection centre
see every scene point along rays related by one rotation: ``x_b ~ K·R·K⁻¹·x_a`` (the
homography of a pure rotation, ``H = K R K⁻¹``). SIFT features of the two central views are
matched (Lowe's ratio test); their rays ``K⁻¹·x`` are aligned by the rotation that best maps
one set onto the other (orthogonal Procrustes / Kabsch on unit rays, outliers beyond
``3 × median`` angular residual dropped and the fit repeated), and the yaw is that rotation's
angle about the vertical axis. Pitch and roll of the fit are reported: for captures that were
only yawed they stay near 0.

Convention (the synthetic camera's): a camera at yaw ψ (degrees, positive to the right) sees
world direction ``d`` along ``R_y(−ψ)·d``; the relative yaw of ``b`` to ``a`` is ``ψ_b − ψ_a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class YawNotEstimable(ValueError):
    """The two views do not share enough matched features (no overlap, no texture)."""


@dataclass(frozen=True)
class YawEstimate:
    """Relative yaw ``ψ_b − ψ_a`` (degrees) with fit diagnostics."""

    yaw_deg: float
    pitch_deg: float
    roll_deg: float
    matches: int
    inliers: int
    residual_deg: float


def _grey8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        img = img @ np.array([0.299, 0.587, 0.114])[: img.shape[-1]] if img.shape[-1] == 3 else img[..., 0]
    lo, hi = np.percentile(img, [0.5, 99.5])
    return np.clip((img - lo) / max(hi - lo, 1e-12) * 255, 0, 255).astype(np.uint8)


def _rays(points: np.ndarray, k: np.ndarray) -> np.ndarray:
    h = np.column_stack([points, np.ones(len(points))])
    r = h @ np.linalg.inv(k).T
    return r / np.linalg.norm(r, axis=1, keepdims=True)


def _kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation ``R`` minimising ``Σ |R·a_i − b_i|²``."""
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def rotation_yaw_pitch_roll(r: np.ndarray) -> tuple[float, float, float]:
    """Angles (degrees) of ``R = R_y(−yaw)·R_x(pitch)·R_z(roll)`` (camera-b rays from camera-a rays)."""
    yaw = -math.degrees(math.atan2(r[0, 2], r[2, 2]))
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, -r[1, 2]))))
    roll = math.degrees(math.atan2(r[1, 0], r[1, 1]))
    return yaw, pitch, roll


def estimate_relative_yaw(
    view_a: np.ndarray,
    view_b: np.ndarray,
    *,
    k: np.ndarray,
    min_inliers: int = 12,
    ratio: float = 0.75,
) -> YawEstimate:
    """Estimate ``ψ_b − ψ_a`` from two central views of one projection centre.

    Parameters
    ----------
    view_a, view_b : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` central views (any range; rescaled to 8 bits).
    k : numpy.ndarray, keyword-only
        ``(3, 3)`` camera matrix of both views (decoded pixels).
    min_inliers : int, keyword-only
        Fewest consistent matches accepted.
    ratio : float, keyword-only
        Lowe's ratio-test threshold.

    Raises
    ------
    YawNotEstimable
        When fewer than ``min_inliers`` consistent matches are found.
    """
    import cv2

    k = np.asarray(k, dtype=np.float64)
    sift = cv2.SIFT_create()
    ka, da = sift.detectAndCompute(_grey8(view_a), None)
    kb, db = sift.detectAndCompute(_grey8(view_b), None)
    if da is None or db is None or len(ka) < 2 or len(kb) < 2:
        raise YawNotEstimable(f"too few features ({len(ka or [])} and {len(kb or [])})")
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(da, db, k=2)
    good = [m for m, n in (p for p in pairs if len(p) == 2) if m.distance < ratio * n.distance]
    if len(good) < min_inliers:
        raise YawNotEstimable(f"{len(good)} feature matches between the views (need {min_inliers}): no overlap?")
    pa = np.array([ka[m.queryIdx].pt for m in good])
    pb = np.array([kb[m.trainIdx].pt for m in good])
    ra, rb = _rays(pa, k), _rays(pb, k)
    keep = np.ones(len(good), bool)
    for _ in range(5):
        r = _kabsch(ra[keep], rb[keep])
        err = np.degrees(np.arccos(np.clip(np.sum((ra @ r.T) * rb, axis=1), -1, 1)))
        new = err <= max(3 * np.median(err[keep]), 0.02)
        if new.sum() < min_inliers:
            raise YawNotEstimable(f"only {int(new.sum())} of {len(good)} matches agree on one rotation")
        if np.array_equal(new, keep):
            break
        keep = new
    r = _kabsch(ra[keep], rb[keep])
    yaw, pitch, roll = rotation_yaw_pitch_roll(r)
    err = np.degrees(np.arccos(np.clip(np.sum((ra[keep] @ r.T) * rb[keep], axis=1), -1, 1)))
    return YawEstimate(yaw, pitch, roll, len(good), int(keep.sum()), float(np.median(err)))
