"""Kernel: plot sharpness against α per ROI (matplotlib, Agg; no pyplot global state)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def plot_sharpness(
    path: Path,
    *,
    alphas: np.ndarray,
    sharpness: np.ndarray,
    names: Sequence[str],
    alpha_best: np.ndarray | None = None,
    alpha_refined: np.ndarray | None = None,
    ground_truth: Mapping[str, float] | None = None,
    fine_alphas: np.ndarray | None = None,
    fine_sharpness: np.ndarray | None = None,
    title: str = "",
    metric: str = "Tenengrad",
) -> Path:
    """Write a PNG with one panel per ROI: sharpness vs α, the chosen α and any ground truth.

    Parameters
    ----------
    path : pathlib.Path
        Output PNG.
    alphas : numpy.ndarray
        ``(alpha,)`` grid.
    sharpness : numpy.ndarray
        ``(roi, alpha)`` focus measure.
    names : sequence of str
        ROI names.
    alpha_best, alpha_refined : numpy.ndarray, keyword-only, optional
        ``(roi,)`` grid argmax and refined α, drawn as vertical lines.
    ground_truth : mapping, keyword-only, optional
        ROI name → true α, drawn dotted.
    fine_alphas, fine_sharpness : numpy.ndarray, keyword-only, optional
        ``(roi, n_fine)`` samples of the refinement grid, drawn as small markers.
    title, metric : str, keyword-only
        Figure title and y-axis label.

    Returns
    -------
    pathlib.Path
    """
    alphas = np.asarray(alphas, dtype=float)
    sharpness = np.asarray(sharpness, dtype=float)
    n = len(names)
    if sharpness.shape != (n, alphas.size):
        raise ValueError(f"sharpness has shape {sharpness.shape}, expected (roi={n}, alpha={alphas.size})")
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    gt = dict(ground_truth or {})
    for k, name in enumerate(names):
        ax = axes[k]
        ax.plot(alphas, sharpness[k], "o-", color="0.25", ms=3, lw=1.2, label="α grid")
        if fine_alphas is not None and fine_sharpness is not None:
            ax.plot(fine_alphas[k], fine_sharpness[k], ".", color="tab:blue", ms=3, label="refinement")
        if alpha_best is not None and np.isfinite(alpha_best[k]):
            ax.axvline(alpha_best[k], color="tab:red", lw=1.5, label=f"best α = {alpha_best[k]:.3f}")
        if alpha_refined is not None and np.isfinite(alpha_refined[k]):
            ax.axvline(alpha_refined[k], color="tab:orange", ls="--", lw=1.5, label=f"refined α = {alpha_refined[k]:.3f}")
        if name in gt:
            ax.axvline(gt[name], color="tab:green", ls=":", lw=2, label=f"ground truth α = {gt[name]:.3f}")
        ax.set_title(str(name))
        ax.set_xlabel("α (px per view)")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in axes[n:]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.savefig(path, format="png")
    return path
