"""Kernel: a colour-mapped PNG of an α map with a labelled colour bar (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def write_depth_png(path: Path, alpha_map: np.ndarray, *, title: str = "", label: str = "α (pixels per view)") -> Path:
    """Write ``alpha_map`` as a viridis image with a colour-bar legend.

    Parameters
    ----------
    path : pathlib.Path
        Output PNG.
    alpha_map : numpy.ndarray
        ``(y, x)`` values; the colour range is their 1st–99th percentile.
    title, label : str, keyword-only
        Figure title and colour-bar label.
    """
    alpha_map = np.asarray(alpha_map, dtype=float)
    lo, hi = np.percentile(alpha_map, [1, 99])
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    ny, nx = alpha_map.shape
    width = 6.0
    fig = Figure(figsize=(width + 1.4, width * ny / nx + 0.6), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(alpha_map, cmap="viridis", vmin=lo, vmax=hi, interpolation="nearest")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)
    bar = fig.colorbar(im, ax=ax, shrink=0.9)
    bar.set_label(f"{label}: lower = nearer")
    path = Path(path)
    fig.savefig(path)
    return path


def alpha_map_rgb(alpha_map: np.ndarray) -> np.ndarray:
    """An α map as 8-bit RGB through viridis over its 1st–99th percentile (as :func:`write_depth_png`),
    NaN black: the thumbnail of a depth store (``lfgraph inspect STORE --png``).

    Parameters
    ----------
    alpha_map : numpy.ndarray
        ``(y, x)`` values.

    Returns
    -------
    numpy.ndarray
        ``uint8`` of shape ``(y, x, 3)``.
    """
    from matplotlib import colormaps

    alpha_map = np.asarray(alpha_map, dtype=float)
    finite = np.isfinite(alpha_map)
    if not finite.any():
        raise ValueError("the α map has no finite value")
    lo, hi = np.percentile(alpha_map[finite], [1, 99])
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    scaled = np.clip((np.where(finite, alpha_map, lo) - lo) / (hi - lo), 0.0, 1.0)
    rgb = colormaps["viridis"](scaled)[..., :3]
    rgb[~finite] = 0.0
    return np.round(rgb * 255.0).astype(np.uint8)
