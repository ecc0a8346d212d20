"""Kernel: pixel size and field of view from a checkerboard (paper §3.4, eqs. 24–31, Tables 5–6).

The paper's recipe, with a board fronto-parallel at distance ``z`` (from the camera's projection
centre, "estimated through the extrinsic parameters of the camera calibration"):

* eqs. 24–27: pixel size ``Ps_x = Ss_x / Ss_p_x``, ``Ps_y = Ss_y / Ss_p_y`` — the square size in
  mm over its size in pixels, ``Corner_2 − Corner_1`` (horizontal neighbour) and
  ``Corner_3 − Corner_1`` (vertical neighbour); here Corner_1 is the inner corner nearest the
  image centre;
* eqs. 30–31: the imaged extent at the board ``W = Ps_x·N_x``, ``H = Ps_y·N_y`` (``N`` = the
  central view's pixels);
* eqs. 28–29: ``FOV = 2·atan(d / 2z)``, ``d = √(W² + H²)`` — the **diagonal** FOV; likewise
  horizontal ``2·atan(W / 2z)`` and vertical ``2·atan(H / 2z)``;
* Table 6: the board's width and height recomputed from the pixel size — the span of the
  outermost inner corners along the middle row / column, scaled to the board's
  ``(cols + 1)`` × ``(rows + 1)`` squares, times ``Ps``.

The step between neighbouring captures of a wide scene is ``yaw_step = horizontal FOV ·
(1 − overlap)`` (default overlap 10 %); the paper turns the camera by the diagonal FOV, which
leaves a gap of ``diagonal − horizontal`` between neighbouring views.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FieldOfView:
    """Pixel size (mm / px at the board), imaged extent (mm) and FOV (degrees)."""

    pixel_size_mm: tuple[float, float]
    extent_mm: tuple[float, float, float]  # W, H, d
    distance_mm: float
    fov_deg: dict[str, float]  # diagonal, horizontal, vertical
    board_size_mm: tuple[float, float]
    corner_1: int  # index of the corner the pixel size was measured from


def pixel_size(corners: np.ndarray, pattern: tuple[int, int], square_mm: tuple[float, float], *,
               image_size: tuple[int, int]) -> tuple[tuple[float, float], int]:
    """Eqs. 24–27 at the inner corner nearest the image centre: ``((Ps_x, Ps_y) mm/px, corner index)``."""
    cols, rows = pattern
    grid = corners.reshape(rows, cols, 2)
    centre = np.array([(image_size[0] - 1) / 2, (image_size[1] - 1) / 2])
    d = np.linalg.norm(grid[:-1, :-1] - centre, axis=2)  # a corner with right and lower neighbours
    j, i = np.unravel_index(int(np.argmin(d)), d.shape)
    c1, c2, c3 = grid[j, i], grid[j, i + 1], grid[j + 1, i]
    return (square_mm[0] / float(np.linalg.norm(c2 - c1)), square_mm[1] / float(np.linalg.norm(c3 - c1))), int(j * cols + i)


def board_size(corners: np.ndarray, pattern: tuple[int, int], ps: tuple[float, float]) -> tuple[float, float]:
    """Table 6: the board's width and height (mm) from the pixel size and the outermost inner corners."""
    cols, rows = pattern
    grid = corners.reshape(rows, cols, 2)
    mid_row, mid_col = grid[rows // 2], grid[:, cols // 2]
    span_x = float(np.linalg.norm(mid_row[-1] - mid_row[0]))
    span_y = float(np.linalg.norm(mid_col[-1] - mid_col[0]))
    return span_x * (cols + 1) / (cols - 1) * ps[0], span_y * (rows + 1) / (rows - 1) * ps[1]


def field_of_view(corners: np.ndarray, pattern: tuple[int, int], square_mm: tuple[float, float], *,
                  image_size: tuple[int, int], distance_mm: float,
                  frame_size: tuple[int, int] | None = None) -> FieldOfView:
    """Pixel size, imaged extent and FOV of a fronto-parallel board (eqs. 24–31).

    Parameters
    ----------
    corners : numpy.ndarray
        ``(cols·rows, 2)`` inner corners (px), row by row.
    pattern, square_mm : tuple
        Inner corners ``(cols, rows)``; square size (mm) along x and y.
    image_size : (int, int)
        ``(width, height)`` of the image the corners were found in.
    distance_mm : float
        Distance from the projection centre to the board (mm).
    frame_size : (int, int), keyword-only, optional
        ``(N_x, N_y)`` of eqs. 30–31, default ``image_size`` (e.g. the full 625 × 434 central
        view when the board was imaged on a crop of the sensor).
    """
    if not (np.isfinite(distance_mm) and distance_mm > 0):
        raise ValueError(f"the board distance must be a positive number of mm, got {distance_mm}")
    ps, c1 = pixel_size(corners, pattern, square_mm, image_size=image_size)
    nx, ny = frame_size or image_size
    w, h = ps[0] * nx, ps[1] * ny
    d = math.hypot(w, h)
    fov = {name: math.degrees(2 * math.atan(e / (2 * distance_mm))) for name, e in
           (("diagonal", d), ("horizontal", w), ("vertical", h))}
    return FieldOfView(ps, (w, h, d), float(distance_mm), fov, board_size(corners, pattern, ps), c1)


def yaw_step_deg(fov: dict[str, float], *, overlap: float = 0.10, rule: str = "horizontal") -> float:
    """The turn between neighbouring captures of a wide scene.

    ``rule = "horizontal"``: the horizontal FOV less ``overlap`` of it (neighbours share that much);
    ``"paper"``: the diagonal FOV, as §4 turns the camera.
    """
    if rule == "paper":
        return float(fov["diagonal"])
    if not 0 <= overlap < 1:
        raise ValueError(f"overlap must be in [0, 1), got {overlap}")
    return float(fov["horizontal"] * (1 - overlap))


def paper_fov_check(*, pixel_mm: float = 0.41, n: tuple[int, int] = (625, 434), fov_deg: float = 36.67) -> dict:
    """What §3.4's own numbers imply: the distance that makes the stated FOV diagonal, and the horizontal FOV there."""
    w, h = pixel_mm * n[0], pixel_mm * n[1]
    d = math.hypot(w, h)
    z = d / (2 * math.tan(math.radians(fov_deg) / 2))
    horizontal = math.degrees(2 * math.atan(w / (2 * z)))
    return {"W_mm": w, "H_mm": h, "d_mm": d, "z_mm": z, "horizontal_deg": horizontal, "diagonal_deg": fov_deg,
            "gap_deg": fov_deg - horizontal}
