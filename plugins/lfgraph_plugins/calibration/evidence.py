"""Kernel: judge the evidence of a planar calibration before and after the fit.

A calibration's residuals say how well the model fits the corners, not how well the corners
determine the model: three copies of one image fit at 0.28 px, and four real F01 poses tilted
5–12° give fx 1065 px (all nine: 543 px) with OpenCV's standard deviation of 1 %. So:

* **distinct poses** (:func:`duplicate_groups`): two poses whose board→image homographies agree
  (each predicts the other's corners within :data:`DUPLICATE_RMS_PX`) are one pose — identical
  images, or a board that was not moved; they are refused by name;
* **condition of the normal equations** (:func:`normal_condition`): Zhang's homogeneous system
  ``V b = 0`` for the image of the absolute conic (zero skew: 5 unknowns, 2 rows per pose), built
  from homographies in normalised coordinates (board extent → ±1, image width → 2). Its ratio
  of the largest to the second-smallest singular value grows as the boards' tilts fail to
  separate focal length from distance: the nine F01 poses give 34, four of their 5–12° poses
  82–180. Above :data:`MAX_CONDITION` the pose set is refused before any fit;
* **reported uncertainty** (:func:`jackknife_std`): the leave-one-pose-out (jackknife) standard
  deviation ``sqrt((n − 1)/n · Σ (θ₍ᵢ₎ − θ̄)²)`` of every quantity, which measures how much the
  answer depends on which poses were taken — the error a user actually risks. The reported
  standard deviation is the larger of it and OpenCV's (residual-based) one.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Two poses whose homographies predict each other's corners within this RMS (px) are one pose.
DUPLICATE_RMS_PX = 0.5
#: Largest condition (σ₁ / σ₅) of Zhang's normal equations accepted.
MAX_CONDITION = 100.0


def _homography(board: np.ndarray, corners: np.ndarray) -> np.ndarray | None:
    h, _ = cv2.findHomography(np.asarray(board, float)[:, :2], np.asarray(corners, float), 0)
    return h


def _apply(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    p = np.c_[pts[:, :2], np.ones(len(pts))] @ h.T
    return p[:, :2] / p[:, 2:3]


def _same_place(board_i, corners_i, h_i, corners_j, h_j) -> bool:
    a, b = np.asarray(corners_i, float), np.asarray(corners_j, float)
    if a.shape == b.shape and np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))) < DUPLICATE_RMS_PX:
        return True
    if h_i is None or h_j is None:
        return False
    pts = np.asarray(board_i, float)
    gap = _apply(h_i, pts) - _apply(h_j, pts)
    return bool(np.sqrt(np.mean(np.sum(gap ** 2, axis=1))) < DUPLICATE_RMS_PX)


def duplicate_groups(boards: list[np.ndarray], corners: list[np.ndarray], names: list[str]) -> list[list[str]]:
    """Groups (≥ 2 names each) of poses that show the board in the same place.

    Poses ``i`` and ``j`` are one when their corners agree within :data:`DUPLICATE_RMS_PX` RMS
    (identical images give 0 px), or their board → image homographies map pose ``i``'s board
    points to within that RMS of each other (the same view however the board was declared).
    """
    n = len(boards)
    hs = [_homography(b, c) for b, c in zip(boards, corners)]
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if _same_place(boards[i], corners[i], hs[i], corners[j], hs[j]):
                parent[root(j)] = root(i)
    groups: dict[int, list[str]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(names[i])
    return [g for g in groups.values() if len(g) > 1]


def _v(h: np.ndarray, i: int, j: int) -> np.ndarray:
    return np.array([h[0, i] * h[0, j], h[0, i] * h[1, j] + h[1, i] * h[0, j], h[1, i] * h[1, j],
                     h[2, i] * h[0, j] + h[0, i] * h[2, j], h[2, i] * h[1, j] + h[1, i] * h[2, j],
                     h[2, i] * h[2, j]])


def normal_condition(boards: list[np.ndarray], corners: list[np.ndarray], image_size: tuple[int, int]) -> float:
    """σ₁ / σ₅ of Zhang's (zero-skew) constraint matrix in normalised coordinates; ``inf`` if rank-deficient."""
    w, h_img = (float(s) for s in image_size)
    norm = np.array([[2.0 / w, 0.0, -1.0], [0.0, 2.0 / w, -h_img / w], [0.0, 0.0, 1.0]])
    rows = []
    for board, c in zip(boards, corners):
        b = np.asarray(board, float)[:, :2]
        scale = float(np.abs(b - b.mean(axis=0)).max()) or 1.0
        centre = b.mean(axis=0)
        h = _homography((b - centre) / scale, c)
        if h is None:
            return float("inf")
        h = norm @ h
        h = h / np.linalg.norm(h[:, :2])
        rows += [_v(h, 0, 1), _v(h, 0, 0) - _v(h, 1, 1)]
    v = np.asarray(rows)[:, [0, 2, 3, 4, 5]]  # zero skew: B12 = 0
    if len(v) < 4:
        return float("inf")
    s = np.linalg.svd(v, compute_uv=False)
    return float(s[0] / s[-2]) if s[-2] > 0 else float("inf")


def jackknife_std(leave_outs: np.ndarray) -> np.ndarray:
    """Jackknife standard deviation of each column of ``leave_outs`` (row ``i``: the estimate
    without pose ``i``); ``inf`` where a leave-out is not finite (the rest did not determine it)."""
    values = np.asarray(leave_outs, float)
    n = len(values)
    if n < 2:
        return np.full(values.shape[1:], np.inf)
    with np.errstate(invalid="ignore"):
        std = np.sqrt((n - 1) / n * np.sum((values - values.mean(axis=0)) ** 2, axis=0))
    return np.where(np.all(np.isfinite(values), axis=0), std, np.inf)
