"""Kernel: per-object regions of interest that see only that object, in every view.

In view ``(u, v)`` an object of disparity ``α`` and centre-view rectangle ``[y0, y1, x0, x1]``
is displaced by ``α·(u, v)``; over all views its footprint moves by up to
``S_y = |α|·max|u|`` and ``S_x = |α|·max|v|`` pixels. A pixel sees only the object in every
view when

* it stays inside the object: ``[y0 + ⌈S_y⌉, y1 − ⌈S_y⌉) × [x0 + ⌈S_x⌉, x1 − ⌈S_x⌉)``
  (the rect "shrunk by its max parallax"), and
* no nearer object's swept footprint ``[y0' − ⌈S'_y⌉, y1' + ⌈S'_y⌉) × …`` touches it; when one
  does, the largest rectangle left beside it is kept.

The ROI is finally clipped to the image.
"""

from __future__ import annotations

import math
from typing import Sequence

Rect = tuple[int, int, int, int]


def parallax(alpha: float, max_u: float, max_v: float) -> tuple[int, int]:
    """Integer bound ``(⌈|α|·max|u|⌉, ⌈|α|·max|v|⌉)`` of an object's displacement over the views."""
    return (math.ceil(abs(alpha) * max_u - 1e-9), math.ceil(abs(alpha) * max_v - 1e-9))


def swept_rect(rect: Rect, alpha: float, max_u: float, max_v: float) -> Rect:
    """Pixels an object touches in at least one view (its rect grown by its parallax)."""
    py, px = parallax(alpha, max_u, max_v)
    y0, y1, x0, x1 = rect
    return (y0 - py, y1 + py, x0 - px, x1 + px)


def _area(r: Rect) -> int:
    return max(0, r[1] - r[0]) * max(0, r[3] - r[2])


def _subtract(roi: Rect, block: Rect) -> Rect:
    """The largest of the four rectangles of ``roi`` beside ``block`` (``roi`` if disjoint)."""
    y0, y1, x0, x1 = roi
    b0, b1, c0, c1 = block
    if b1 <= y0 or b0 >= y1 or c1 <= x0 or c0 >= x1:
        return roi
    pieces = [(y0, min(y1, b0), x0, x1), (max(y0, b1), y1, x0, x1),
              (y0, y1, x0, min(x1, c0)), (y0, y1, max(x0, c1), x1)]
    return max(pieces, key=_area)


def object_roi(
    rect: Rect,
    alpha: float,
    *,
    max_u: float,
    max_v: float,
    size: tuple[int, int],
    occluders: Sequence[tuple[Rect, float]] = (),
    name: str = "object",
) -> list[int]:
    """Return the ROI ``[y0, y1, x0, x1]`` that sees only this object in all views.

    Parameters
    ----------
    rect : (y0, y1, x0, x1)
        The object's centre-view rectangle.
    alpha : float
        Its disparity.
    max_u, max_v : float, keyword-only
        Largest ``|u|`` and ``|v|`` view offsets.
    size : (int, int), keyword-only
        Image ``(ny, nx)``.
    occluders : sequence of (rect, alpha), keyword-only
        The objects drawn in front of this one.
    name : str, keyword-only
        For the error message.

    Raises
    ------
    ValueError
        When no pixel is left (object too small for its parallax, outside the image, or hidden).
    """
    py, px = parallax(alpha, max_u, max_v)
    y0, y1, x0, x1 = rect
    roi: Rect = (max(y0 + py, 0), min(y1 - py, size[0]), max(x0 + px, 0), min(x1 - px, size[1]))
    if _area(roi) == 0:
        raise ValueError(
            f"object {name!r}: rect {list(rect)} shrunk by its parallax ±{py} rows, ±{px} cols "
            f"(α = {alpha}) leaves no pixel inside the {size[0]}×{size[1]} image that sees only it"
        )
    for occ_rect, occ_alpha in occluders:
        roi = _subtract(roi, swept_rect(occ_rect, occ_alpha, max_u, max_v))
    if _area(roi) == 0:
        raise ValueError(f"object {name!r}: nearer objects cover it in some view everywhere; no ROI sees only it")
    return [int(c) for c in roi]
