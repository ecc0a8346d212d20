"""Figures of the ``ds.lf`` accessor: a contact sheet of views and a sharpness curve."""

from __future__ import annotations

import numpy as np
import xarray as xr


def _display(image: np.ndarray) -> np.ndarray:
    """An ``(y, x, channel)`` image as matplotlib draws it: RGB as is, one channel as grey, clipped to [0, 1]."""
    image = np.clip(np.asarray(image, dtype=np.float32), 0.0, 1.0)
    return image[..., 0] if image.shape[-1] == 1 else image


def contact_sheet(lf: xr.DataArray, *, max_views: int = 5):
    """Draw up to ``max_views × max_views`` evenly spaced views of a light field, labelled by offset.

    Parameters
    ----------
    lf : xarray.DataArray
        ``(u, v, y, x, channel)`` with offset coordinates.
    max_views : int, keyword-only
        Views per side (ends included).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    if max_views < 1:
        raise ValueError(f"max_views must be ≥ 1, got {max_views}")
    rows = np.unique(np.linspace(0, lf.sizes["u"] - 1, min(max_views, lf.sizes["u"])).round().astype(int))
    cols = np.unique(np.linspace(0, lf.sizes["v"] - 1, min(max_views, lf.sizes["v"])).round().astype(int))
    fig = Figure(figsize=(2.0 * cols.size, 2.0 * rows.size * lf.sizes["y"] / max(lf.sizes["x"], 1) + 0.4))
    axes = fig.subplots(rows.size, cols.size, squeeze=False)
    for i, iu in enumerate(rows):
        for j, iv in enumerate(cols):
            ax = axes[i, j]
            ax.imshow(_display(lf.isel(u=int(iu), v=int(iv)).values), cmap="gray", vmin=0, vmax=1)
            ax.set_title(f"u={float(lf['u'][iu]):g}, v={float(lf['v'][iv]):g}", fontsize=7)
            ax.axis("off")
    fig.tight_layout()
    return fig


def sharpness_plot(curve: xr.DataArray, *, best: float | None, title: str):
    """Draw a Tenengrad curve over α with its best α marked.

    Parameters
    ----------
    curve : xarray.DataArray
        ``(alpha,)`` sharpness values.
    best : float or None, keyword-only
        The refined best α (a vertical line), or ``None``.
    title : str, keyword-only

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 3))
    ax = fig.subplots()
    ax.plot(curve["alpha"].values, curve.values, "o-", ms=3)
    if best is not None:
        ax.axvline(best, color="C3", ls="--", label=f"best α = {best:.3f}")
        ax.legend()
    ax.set_xlabel("α (px per view)")
    ax.set_ylabel("Tenengrad")
    ax.set_title(title)
    fig.tight_layout()
    return fig
