"""Kernel: PNG contact sheets of light-field views, for people to look at decodes."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from lfgraph.model import centre_view_index


def _display(image: np.ndarray, *, low: float, high: float, gamma: float) -> np.ndarray:
    out = (np.asarray(image, dtype=np.float32) - low) / max(high - low, 1e-12)
    np.clip(out, 0.0, 1.0, out=out)
    if gamma != 1.0:
        out **= np.float32(1.0 / gamma)
    return (out * 255.0 + 0.5).astype(np.uint8)


def contact_sheet(
    lf: np.ndarray,
    path: str | os.PathLike,
    *,
    max_width: int = 3000,
    every: int = 1,
    gamma: float = 2.2,
    percentile: float = 99.5,
    gap: int = 2,
    min_view_width: int = 96,
) -> Path:
    """Write the views of ``lf(u, v, y, x, channel)`` as one PNG grid (u down, v across).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field (1 or 3 channels) in linear units.
    path : path-like
        The PNG to write (folders are created).
    max_width : int, keyword-only
        Views are downscaled (area averaging) so the sheet is at most this wide.
    every : int, keyword-only
        Show every ``every``-th view along u and v (the centre view is always included).
    gamma : float, keyword-only
        Display gamma (2.2 ≈ sRGB); 1 for linear.
    percentile : float, keyword-only
        The display white point is this percentile of the shown views (robust to hot pixels).
    gap : int, keyword-only
        Black pixels between views.
    min_view_width : int, keyword-only
        Views narrower than this are enlarged by an integer factor (nearest neighbour), so tiny
        decodes (20 × 26 px views) stay legible.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    lf = np.asarray(lf)
    if lf.ndim != 5 or lf.shape[-1] not in (1, 3):
        raise ValueError(f"contact_sheet expects (u, v, y, x, 1|3) data, got shape {lf.shape}")
    nu, nv, ny, nx, nc = lf.shape
    step = max(1, int(every))
    cu, cv = centre_view_index(nu), centre_view_index(nv)
    us = sorted(set(range(cu % step, nu, step)) | {cu})
    vs = sorted(set(range(cv % step, nv, step)) | {cv})
    scale = min(1.0, (max_width - gap * (len(vs) - 1)) / float(len(vs) * nx))
    if nx < min_view_width:
        scale = float(max(1, min(int(np.ceil(min_view_width / nx)), int(max_width // max(1, len(vs) * (nx + gap))))))
    ty, tx = max(1, int(round(ny * scale))), max(1, int(round(nx * scale)))
    shown = lf[np.ix_(us, vs)] if (len(us) < nu or len(vs) < nv) else lf
    sample = np.asarray(shown[..., ::max(1, ny // 64), ::max(1, nx // 64), :], dtype=np.float32)
    high = float(np.percentile(sample, percentile)) if sample.size else 1.0
    sheet = np.zeros((len(us) * ty + gap * (len(us) - 1), len(vs) * tx + gap * (len(vs) - 1), nc), dtype=np.uint8)
    for a, u in enumerate(us):
        for b, v in enumerate(vs):
            view = np.asarray(lf[u, v], dtype=np.float32)
            if (ty, tx) != (ny, nx):
                inter = cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST
                view = cv2.resize(view, (tx, ty), interpolation=inter).reshape(ty, tx, nc)
            y0, x0 = a * (ty + gap), b * (tx + gap)
            sheet[y0 : y0 + ty, x0 : x0 + tx] = _display(view, low=0.0, high=high, gamma=gamma)
    return write_png(sheet, path)


def write_png(image: np.ndarray, path: str | os.PathLike) -> Path:
    """Write an 8-bit ``(y, x)``, ``(y, x, 1)`` or RGB ``(y, x, 3)`` image as PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    elif img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), img):
        raise ValueError(f"{path}: cannot write PNG")
    return path


def image_png(image: np.ndarray, path: str | os.PathLike, *, gamma: float = 2.2, percentile: float = 99.5, upscale: int = 1) -> Path:
    """Write one linear ``(y, x[, channel])`` image as a display PNG (robust white point)."""
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[..., None]
    high = float(np.percentile(img, percentile)) if img.size else 1.0
    out = _display(img, low=0.0, high=high, gamma=gamma)
    if upscale > 1:
        out = np.repeat(np.repeat(out, upscale, axis=0), upscale, axis=1)
    return write_png(out, path)
