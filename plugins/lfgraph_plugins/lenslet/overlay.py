"""Overlay PNG of a grid estimate: detected centres and the fitted grid on the image.

The image is contrast-stretched (1st–99.5th percentile, shown at 70 % so the marks stand out), cropped to a window and
enlarged (nearest neighbour, so pixels stay visible) until a lenslet spans about 40 screen pixels.
Fitted model centres are green crosses, detected centres red dots (orange when rejected as
outliers); both are drawn with sub-pixel precision (OpenCV fixed-point ``shift``).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from lfgraph_plugins.lenslet.estimate import GridEstimate
from lfgraph_plugins.lenslet.filters import as_grey

_SHIFT = 4  # fixed-point fractional bits for cv2 drawing
GREEN, RED, ORANGE, WHITE = (40, 220, 40), (40, 40, 255), (0, 160, 255), (255, 255, 255)


def default_crop(shape: tuple[int, int], pitch: float, *, lenslets: int = 16) -> tuple[int, int, int, int]:
    """A central ``[y0, y1, x0, x1]`` window about ``lenslets`` pitches wide."""
    h, w = shape
    half = int(np.ceil(lenslets * pitch / 2))
    cy, cx = h // 2, w // 2
    return max(0, cy - half), min(h, cy + half), max(0, cx - half), min(w, cx + half)


def render_overlay(
    image: np.ndarray,
    estimate: GridEstimate,
    *,
    crop: tuple[int, int, int, int] | None = None,
    max_side: int = 1600,
) -> np.ndarray:
    """Draw ``estimate`` over a window of ``image``.

    Parameters
    ----------
    image : numpy.ndarray
        The image the grid was estimated on, ``(row, col)``.
    estimate : GridEstimate
        Result of :func:`estimate_grid`.
    crop : (y0, y1, x0, x1), keyword-only, optional
        Half-open pixel window; default :func:`default_crop` (16 lenslets at the centre).
    max_side : int, keyword-only
        Longest side of the output, pixels.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3)`` uint8 BGR image.

    Raises
    ------
    ValueError
        When the crop is empty or outside the image.
    """
    grey = as_grey(image, what="overlay image")
    h, w = grey.shape
    model = estimate.model
    y0, y1, x0, x1 = crop if crop is not None else default_crop((h, w), model.pitch_x)
    if not (0 <= y0 < y1 <= h and 0 <= x0 < x1 <= w):
        raise ValueError(f"overlay crop [{y0}, {y1}, {x0}, {x1}] is outside the {h}×{w} image")
    win = grey[y0:y1, x0:x1]
    lo, hi = np.percentile(win, [1.0, 99.5])
    norm = 0.7 * np.clip((win - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    scale = int(np.clip(round(40.0 / model.pitch_x), 1, max(1, max_side // max(win.shape))))
    big = cv2.resize((norm * 255).astype(np.uint8), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    out = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)

    def to_screen(yx: np.ndarray) -> np.ndarray:
        # pixel (i, j) covers screen [i·s, (i+1)·s): its centre is at (i + 0.5)·s
        return np.round(((yx - [y0, x0]) + 0.5) * scale * (1 << _SHIFT)).astype(np.int64)

    arm = int(max(3.0, 0.22 * model.pitch_x * scale) * (1 << _SHIFT))
    fitted = model.centres().reshape(-1, 2)
    inside = (fitted[:, 0] >= y0 - 1) & (fitted[:, 0] < y1) & (fitted[:, 1] >= x0 - 1) & (fitted[:, 1] < x1)
    for py, px in to_screen(fitted[inside]):
        cv2.line(out, (int(px - arm), int(py)), (int(px + arm), int(py)), GREEN, 2, cv2.LINE_AA, _SHIFT)
        cv2.line(out, (int(px), int(py - arm)), (int(px), int(py + arm)), GREEN, 2, cv2.LINE_AA, _SHIFT)
    det = estimate.centres
    sel = (det[:, 0] >= y0 - 1) & (det[:, 0] < y1) & (det[:, 1] >= x0 - 1) & (det[:, 1] < x1)
    radius = int(max(1.5, 0.08 * model.pitch_x * scale) * (1 << _SHIFT))
    for (py, px), ok in zip(to_screen(det[sel]), estimate.inlier[sel]):
        cv2.circle(out, (int(px), int(py)), int(radius), RED if ok else ORANGE, -1, cv2.LINE_AA, _SHIFT)
    lines = (
        f"{model.kind}  pitch {model.pitch_x:.3f} x {model.pitch_y:.3f} px  rot {model.rotation:+.5f} rad",
        f"fit RMS {estimate.residual_rms:.3f} px  crop [{y0}:{y1}, {x0}:{x1}] x{scale}",
        "green + fitted grid, red dot detected (orange: outlier)",
    )
    band = np.zeros((16 * len(lines) + 6, out.shape[1], 3), np.uint8)
    for k, line in enumerate(lines):
        cv2.putText(band, line, (4, 15 + 16 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.42, WHITE, 1, cv2.LINE_AA)
    out = np.vstack([band, out])
    return out


def write_overlay(path: str | Path, image: np.ndarray, estimate: GridEstimate, **kwargs) -> Path:
    """Render :func:`render_overlay` and write it as PNG; returns the path."""
    path = Path(path)
    if not cv2.imwrite(str(path), render_overlay(image, estimate, **kwargs)):
        raise ValueError(f"{path}: cannot write the overlay PNG")
    return path
