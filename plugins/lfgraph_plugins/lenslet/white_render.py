"""Kernel: render a synthetic raw white image from a :class:`GridModel` (for tests and benchmarks).

Each pixel takes the profile of its nearest lenslet: a soft-edged disc ``½(1 − tanh((r − R)/e))``
of radius ``R = radius · pitch_x`` and edge width ``e`` pixels, symmetric about the lenslet centre
so its centroid is the centre exactly. On top: radial vignetting over the full sensor, a 2×2 CFA
gain tile (a Bayer mosaic without demosaicing), shot + read noise and a black level, quantised to
``bits``. Rendering runs in row strips to bound memory on full-size sensors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfgraph_plugins.lenslet.grid_model import GridModel

#: Lytro Illum GRBG tile (upper-left ``gr``) with the metadata's normalised responses.
ILLUM_TILE = ((1.0, 0.776), (0.734, 1.0))


@dataclass(frozen=True)
class WhiteRenderParams:
    """How the rendered white image looks: lenslet spots, vignetting, CFA, signal and noise.

    Parameters
    ----------
    radius, edge : float
        Disc radius as a fraction of ``pitch_x``, and edge width in pixels.
    vignetting : float
        Relative fall-off at the sensor corners (quadratic in the normalised radius).
    tile : 2×2 gains
        CFA response per pixel phase (``tile[row % 2][col % 2]`` on the sensor).
    level, shot, read : float
        Peak signal (fraction of full scale); shot-noise variance per unit signal; read-noise
        variance (full scale = 1).
    black, bits : int
        Black level and bit depth of the output.
    """

    radius: float = 0.42
    edge: float = 1.0
    vignetting: float = 0.6
    tile: tuple[tuple[float, float], tuple[float, float]] = ILLUM_TILE
    level: float = 0.9
    shot: float = 4e-4
    read: float = 1e-5
    black: int = 64
    bits: int = 10


def render_white(
    model: GridModel,
    shape: tuple[int, int],
    *,
    origin: tuple[int, int] = (0, 0),
    sensor: tuple[int, int] | None = None,
    params: WhiteRenderParams | None = None,
    seed: int = 0,
    strip: int = 256,
    **keywords: Any,
) -> np.ndarray:
    """Render a white image of ``model`` (in the window's own pixel frame).

    Parameters
    ----------
    model : GridModel
        Lenslet grid in the frame of the rendered window.
    shape : (int, int)
        Window ``(rows, cols)``.
    origin : (int, int), keyword-only
        Position of the window on the sensor (for the vignetting centre and the CFA phase).
    sensor : (int, int), keyword-only, optional
        Full sensor size; default ``shape``.
    params : WhiteRenderParams, keyword-only, optional
        Spots, vignetting, CFA tile, signal, noise and levels (default :class:`WhiteRenderParams`).
    seed : int, keyword-only
        Noise seed.
    strip : int, keyword-only
        Rows rendered at a time.
    **keywords
        Deprecated flat form: :class:`WhiteRenderParams`' field names (``radius=, tile=`` …).

    Returns
    -------
    numpy.ndarray
        ``shape`` uint16 raw image.
    """
    p = params or WhiteRenderParams()
    if keywords:
        from lfgraph.core.deprecation import models_from_keywords

        (p,) = models_from_keywords(keywords, (p,), what="render_white", instead="params=WhiteRenderParams(…)")
    h, w = shape
    sh, sw = sensor or shape
    white = (1 << p.bits) - 1
    rng = np.random.default_rng(seed)
    gains = np.asarray(p.tile, dtype=np.float64)
    out = np.empty((h, w), dtype=np.uint16)
    xx = np.arange(w, dtype=np.float64)
    gx = (xx + origin[1] - (sw - 1) / 2.0) / sw
    col_phase = (np.arange(w) + origin[1]) % 2
    for y0 in range(0, h, strip):
        yy = np.arange(y0, min(h, y0 + strip), dtype=np.float64)
        py, px = np.meshgrid(yy, xx, indexing="ij")
        pts = np.stack([py, px], axis=-1)
        idx = model.nearest_index(pts)
        r = np.hypot(*np.moveaxis(pts - model.centre_at(idx[..., 0], idx[..., 1]), -1, 0))
        spot = 0.5 * (1.0 - np.tanh((r - p.radius * model.pitch_x) / p.edge))
        gy = (yy + origin[0] - (sh - 1) / 2.0) / sh
        vig = 1.0 - p.vignetting * (gy[:, None] ** 2 + gx[None, :] ** 2)
        gain = gains[((yy.astype(np.int64) + origin[0]) % 2)[:, None], col_phase[None, :]]
        signal = p.level * spot * vig * gain
        signal = signal + rng.normal(0.0, 1.0, signal.shape) * np.sqrt(p.shot * signal + p.read)
        out[y0 : y0 + len(yy)] = np.clip(np.round(p.black + signal * (white - p.black)), 0, white)
    return out
