"""Kernel: plot sharpness against α per ROI (matplotlib, Agg; no pyplot global state)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


@dataclass(frozen=True)
class FocusCurves:
    """Sharpness against α per ROI, as an alpha search gives it (rows follow ``names``).

    Attributes
    ----------
    names : sequence of str
        ROI names.
    alphas : numpy.ndarray
        ``(alpha,)`` grid.
    sharpness : numpy.ndarray
        ``(roi, alpha)`` focus measure.
    alpha_best, alpha_refined : numpy.ndarray, optional
        ``(roi,)`` grid argmax and refined α, drawn as vertical lines.
    fine_alphas, fine_sharpness : numpy.ndarray, optional
        ``(roi, n_fine)`` samples of the refinement grid, drawn as small markers.
    """

    names: Sequence[str]
    alphas: np.ndarray
    sharpness: np.ndarray
    alpha_best: np.ndarray | None = None
    alpha_refined: np.ndarray | None = None
    fine_alphas: np.ndarray | None = None
    fine_sharpness: np.ndarray | None = None


def plot_sharpness(path: Path, curves: FocusCurves | None = None, *, ground_truth: Mapping[str, float] | None = None,
                   title: str = "", metric: str = "Tenengrad", **deprecated) -> Path:
    """Write a PNG with one panel per ROI: sharpness vs α, the chosen α and any ground truth.

    Parameters
    ----------
    path : pathlib.Path
        Output PNG.
    curves : FocusCurves
        The curves, the chosen α and the refinement samples.
    ground_truth : mapping, keyword-only, optional
        ROI name → true α, drawn dotted.
    title, metric : str, keyword-only
        Figure title and y-axis label.
    **deprecated
        The curves' fields as flat keywords (``alphas=``, ``sharpness=``, ``names=``, …), as
        before :class:`FocusCurves`: still accepted for one release, with a ``DeprecationWarning``.

    Returns
    -------
    pathlib.Path
    """
    if deprecated or curves is None:
        from lfgraph.core.deprecation import models_from_keywords

        if curves is not None:
            raise TypeError("plot_sharpness(): pass either curves=FocusCurves(…) or the deprecated flat keywords")
        (curves,) = models_from_keywords(deprecated, (FocusCurves,), what="plot_sharpness",
                                         instead="curves=FocusCurves(…)")
    alphas = np.asarray(curves.alphas, dtype=float)
    sharpness = np.asarray(curves.sharpness, dtype=float)
    n = len(curves.names)
    if sharpness.shape != (n, alphas.size):
        raise ValueError(f"sharpness has shape {sharpness.shape}, expected (roi={n}, alpha={alphas.size})")
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    gt = dict(ground_truth or {})
    for k, name in enumerate(curves.names):
        ax = axes[k]
        ax.plot(alphas, sharpness[k], "o-", color="0.25", ms=3, lw=1.2, label="α grid")
        _mark_alphas(ax, curves, k, gt.get(name))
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


def _mark_alphas(ax, curves: FocusCurves, k: int, truth: float | None) -> None:
    """Draw ROI ``k``'s refinement samples, best and refined α, and its true α if known."""
    if curves.fine_alphas is not None and curves.fine_sharpness is not None:
        ax.plot(curves.fine_alphas[k], curves.fine_sharpness[k], ".", color="tab:blue", ms=3, label="refinement")
    best, refined = curves.alpha_best, curves.alpha_refined
    if best is not None and np.isfinite(best[k]):
        ax.axvline(best[k], color="tab:red", lw=1.5, label=f"best α = {best[k]:.3f}")
    if refined is not None and np.isfinite(refined[k]):
        ax.axvline(refined[k], color="tab:orange", ls="--", lw=1.5, label=f"refined α = {refined[k]:.3f}")
    if truth is not None:
        ax.axvline(truth, color="tab:green", ls=":", lw=2, label=f"ground truth α = {truth:.3f}")
