"""The depth-calibration figures (paper Figs. 11–13) from a ``depth-calibration`` store, as RGB arrays.

Pure matplotlib (Agg, no pyplot state): :func:`depth_calibration_figures` needs only the store's
variables, so it runs without Dask or zarr.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

FIGURE_SIZE_IN = (6.4, 4.0)
FIGURE_DPI = 100
FIGURES = {
    "fig11a_alpha_distance": ("distance_mm", "alpha", "model_params", "interval_from_mm", "interval_to_mm",
                              "interval_alpha"),
    "fig11b_tenengrad_alpha": ("distance_mm", "sharpness"),
    "fig12_edge_distance": ("distance_mm", "edge_width_px"),
    "fig13_text_distance": ("distance_mm", "text_tenengrad"),
}


def missing_variables(ds: xr.Dataset) -> dict[str, list[str]]:
    """Figure name → the store variables it needs that ``ds`` lacks (empty when all are there)."""
    return {fig: miss for fig, need in FIGURES.items() if (miss := [v for v in need if v not in ds])}


def depth_calibration_figures(ds: xr.Dataset) -> dict[str, np.ndarray]:
    """Render Figs. 11a, 11b, 12 and 13 of a depth-calibration store.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``depth-calibration`` store (``distance_mm``, ``alpha``, ``model_params``, the
        ``interval_*`` variables, ``sharpness`` over ``alpha_grid``, ``edge_width_px``,
        ``text_tenengrad``).

    Returns
    -------
    dict of str to numpy.ndarray
        Figure name (the keys of :data:`FIGURES`) → an 8-bit sRGB image, shape ``(y, x, 3)``; all
        the same size.

    Raises
    ------
    KeyError
        Naming every figure whose variables are missing, and those variables.
    """
    missing = missing_variables(ds)
    if missing:
        raise KeyError("; ".join(f"{fig} needs {', '.join(v)}" for fig, v in missing.items()))
    z = np.asarray(ds["distance_mm"].values, float)
    return {"fig11a_alpha_distance": _render(_alpha_distance, ds, z),
            "fig11b_tenengrad_alpha": _render(_tenengrad_alpha, ds, z),
            "fig12_edge_distance": _render(_edge_distance, ds, z),
            "fig13_text_distance": _render(_text_distance, ds, z)}


def _render(draw, ds: xr.Dataset, z: np.ndarray) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw(fig, ax, ds, z)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _alpha_distance(fig, ax, ds, z):
    a, b, z0 = (float(v) for v in ds["model_params"].values)
    lo, hi = (float(v) for v in (z.min(), z.max()))
    for i, (f, t, al) in enumerate(zip(ds["interval_from_mm"].values, ds["interval_to_mm"].values,
                                       ds["interval_alpha"].values)):
        ax.axvspan(f, t, color="C1" if i % 2 else "C2", alpha=0.15, lw=0)
        ax.hlines(al, f, t, color="C3", lw=1.5, label="refocusing interval (α on the grid)" if i == 0 else None)
        lo, hi = min(lo, float(f)), max(hi, float(t))
    dense = np.linspace(lo, hi, 400)
    ax.plot(dense, a - b / (dense - z0), color="k", lw=1.2, label=f"α(z) = {a:+.3f} − {b:.1f}/(z − {z0:.1f})")
    ax.plot(z, ds["alpha"].values, "o", color="C0", ms=4, label="measured (Tenengrad maximum)")
    if "alpha_truth" in ds and np.isfinite(ds["alpha_truth"].values).any():
        ax.plot(z, ds["alpha_truth"].values, "x", color="C4", ms=4, label="ground truth")
    ax.set(xlabel="distance from the main lens (mm)", ylabel="α (px per view)", title="Fig. 11a: α vs distance")
    ax.legend(fontsize=7)


def _tenengrad_alpha(fig, ax, ds, z):
    from matplotlib import cm
    from matplotlib.colors import Normalize

    grid = np.asarray(ds["alpha_grid"].values, float)
    norm = Normalize(float(z.min()), float(z.max()))
    for zi, curve in zip(z, np.asarray(ds["sharpness"].values, float)):
        if not np.isfinite(curve).any():
            continue
        peak = np.nanmax(curve)
        c = curve / peak if peak > 0 else curve
        colour = cm.viridis(norm(zi))
        ax.plot(grid, c, color=colour, lw=1)
        k = int(np.nanargmax(c))
        ax.plot(grid[k], c[k], "o", color=colour, ms=4)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, label="distance (mm)")
    ax.set(xlabel="α (px per view)", ylabel="Tenengrad / its maximum",
           title="Fig. 11b: Tenengrad vs α per distance (dot: maximum)")


def _edge_distance(fig, ax, ds, z):
    width = np.asarray(ds["edge_width_px"].values, float)
    ax.plot(z, width, "o-", color="C0", ms=4, label="10–90 % width")
    ax.set(xlabel="distance from the main lens (mm)", ylabel="step-edge width (px)",
           title="Fig. 12: step-edge width and slope vs distance")
    right = ax.twinx()
    right.plot(z, 1.0 / width, "s--", color="C1", ms=3, label="slope (1 / width)")
    right.set_ylabel("slope (per px)")
    ax.legend(handles=ax.get_lines() + right.get_lines(), fontsize=7)


def _text_distance(fig, ax, ds, z):
    ax.plot(z, ds["text_tenengrad"].values, "o-", color="C2", ms=4)
    ax.set(xlabel="distance from the main lens (mm)", ylabel="Tenengrad of the text ROI",
           title="Fig. 13: text-ROI sharpness vs distance")
