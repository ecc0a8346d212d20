"""Kernel: best-focus α per region of interest (seed paper §2.2.3, eqs. 11–12).

For each ROI the light field is refocused at every α of a grid and the Tenengrad sharpness of
the ROI is taken (eq. 12); the grid argmax is the paper's greedy search (eq. 11). A sub-step
search then refines it: Tenengrad on a fine grid ``α_best ± halfwidth`` (by default of a cubic
B-spline refocus, :mod:`.spline`, which avoids bilinear pixel locking) and the vertex of a
least-squares parabola through the fine samples within ``halfwidth`` of the fine maximum
(:func:`parabola_peak`). The refinement never leaves the searched interval: fine samples
outside ``[min α, max α]`` are not taken (NaN in ``sharpness_fine``) and the vertex is clipped.

A ROI whose grid curve is flat or ambiguous (:mod:`.ambiguity`) gets α = NaN, its status and
the reason, and no refinement: a curve without information never yields a confident α.

Only a window around each ROI is refocused: the ROI grown by the largest sample offset
``⌈max|α|·max|view offset|⌉ + 1`` and clipped to the image. Inside the ROI this equals refocusing
the whole image, since no sample reaches the window's cut edges and a clipped edge is the
image's own (replicated) border.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np

from lfgraph.core import progress
from lfgraph.params import check_roi
from lfgraph_plugins.alpha_search.ambiguity import OK, curve_status
from lfgraph_plugins.alpha_search.spline import spline_roi_sharpness
from lfgraph_plugins.alpha_search.window import sample_reach, window_for
from lfgraph_plugins.quality.metrics import tenengrad, to_grey
from lfgraph_plugins.refocus.shift_sum import focal_stack
from lfgraph_plugins.threads import map_threaded


@dataclass(frozen=True)
class AlphaSearchResult:
    """Per-ROI search results (rows follow ``names``).

    Attributes
    ----------
    names : tuple of str
        ROI names.
    alphas : numpy.ndarray
        The grid, ``(n_alpha,)``.
    sharpness : numpy.ndarray
        Tenengrad of each ROI at each grid α, ``(n_roi, n_alpha)``.
    alpha_best : numpy.ndarray
        Grid argmax per ROI.
    refine_offsets : numpy.ndarray
        Fine-grid offsets from ``alpha_best``, ``(n_fine,)``.
    sharpness_fine : numpy.ndarray
        Tenengrad on the fine grid, ``(n_roi, n_fine)``.
    alpha_refined : numpy.ndarray
        Refined α per ROI (NaN when the status is not ``ok``).
    status, reason : tuple of str
        Per ROI: ``ok``, ``flat`` or ``ambiguous`` and why (see :mod:`.ambiguity`).
    """

    names: tuple[str, ...]
    alphas: np.ndarray
    sharpness: np.ndarray
    alpha_best: np.ndarray
    refine_offsets: np.ndarray
    sharpness_fine: np.ndarray
    alpha_refined: np.ndarray
    status: tuple[str, ...] = ()
    reason: tuple[str, ...] = ()


@numba.njit(cache=True, nogil=True)
def _nonfinite_and_peak(flat):
    """How many entries of a 1-D array are NaN / inf, and the largest finite ``|value|``."""
    count, top = 0, 0.0
    for x in flat:
        if np.isfinite(x):
            a = abs(x)
            if a > top:
                top = a
        else:
            count += 1
    return count, top


def nonfinite_and_peak(lf: np.ndarray) -> tuple[int, float]:
    """How many samples of ``lf`` are NaN / inf and the largest ``|sample|`` (one compiled pass).

    Parameters
    ----------
    lf : numpy.ndarray
        A C-contiguous float array of at least 2 dimensions.

    Returns
    -------
    (int, float)
        The count and the peak magnitude (over the finite samples; 0 for an empty array).
    """
    if lf.size == 0:
        return 0, 0.0
    rows = lf.reshape(lf.shape[0] * (lf.shape[1] if lf.ndim > 2 else 1), -1)
    res = map_threaded(_nonfinite_and_peak, rows, name="nonfinite")  # the kernel releases the GIL
    return int(sum(r[0] for r in res)), float(max(r[1] for r in res))


def grid_step(alphas) -> float | None:
    """Return the median spacing of a sorted α grid, or ``None`` for a single value."""
    values = np.unique(np.asarray(alphas, dtype=np.float64))
    if values.size < 2:
        return None
    return float(np.median(np.diff(values)))


def roi_sharpness(lf, *, u, v, roi, alphas, weight=None) -> np.ndarray:
    """Tenengrad of a ROI of the image refocused at each α, refocusing only a window (of the luma:
    refocus and the Rec. 601 luma are both linear, so this equals Tenengrad of the refocused
    colour image up to float32 rounding, at a third of the work).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` float32 light field.
    u, v : array_like, keyword-only
        View offsets.
    roi : (slice, slice), keyword-only
        ROI rows and columns (validated).
    alphas : array_like, keyword-only
        α values.
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` sample confidences.

    Returns
    -------
    numpy.ndarray
        ``(n_alpha,)`` float64 Tenengrad values.
    """
    alphas, u, v, reach = sample_reach(alphas, u=u, v=v)
    wy, wx = window_for(roi, lf.shape[2:4], reach=reach)
    sub_w = None if weight is None else weight[:, :, wy, wx]
    win = lf[:, :, wy, wx]
    if win.ndim == 5 and win.shape[4] > 1:  # refocus the luma only: Tenengrad takes the luma, both are linear
        win = np.stack([np.stack([to_grey(view) for view in row]) for row in win])[..., None]
    stack, _ = focal_stack(win, alphas=alphas, u=u, v=v, weight=sub_w)
    ry = slice(roi[0].start - wy.start, roi[0].stop - wy.start)
    rx = slice(roi[1].start - wx.start, roi[1].stop - wx.start)
    return np.array([tenengrad(img[ry, rx]) for img in stack], dtype=np.float64)


def parabola_peak(alphas: np.ndarray, values: np.ndarray, *, halfwidth: float) -> float:
    """Vertex of the least-squares parabola through the samples within ``halfwidth`` of the maximum.

    Parameters
    ----------
    alphas, values : numpy.ndarray
        A sampled focus curve (α ascending).
    halfwidth : float, keyword-only
        Samples with ``|α − α[argmax]| ≤ halfwidth`` enter the fit.

    Returns
    -------
    float
        The vertex, clipped to the fitted samples' span; the sample argmax itself when fewer
        than 3 samples enter or the fit does not bend downwards.

    Notes
    -----
    A least-squares fit over a window rather than the 3-point parabola: it averages Tenengrad
    noise and, with the bilinear refinement, the sub-step ripple of pixel locking (see
    :mod:`.spline`). On HCI *antinous* (125 flat 32×32 ROIs, bilinear fine search at step
    0.021) the mean error drops from 0.054 (3-point) to 0.026; with the cubic fine search both
    give about 0.014.
    """
    alphas = np.asarray(alphas, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values)  # samples outside the searched interval are NaN
    alphas, values = alphas[finite], values[finite]
    k = int(np.argmax(values))
    keep = np.abs(alphas - alphas[k]) <= halfwidth + 1e-9
    if keep.sum() < 3:
        return float(alphas[k])
    a = alphas[keep] - alphas[k]
    c2, c1, _ = np.polyfit(a, values[keep], 2)
    if not c2 < 0:
        return float(alphas[k])
    return float(alphas[k] + np.clip(-c1 / (2.0 * c2), a.min(), a.max()))


#: Window sharpness functions of the refinement, by interpolation.
REFINE_SHARPNESS = {"linear": roi_sharpness, "cubic": spline_roi_sharpness}


def search_alpha(
    lf: np.ndarray,
    *,
    u,
    v,
    rois: dict[str, list[int]],
    alphas,
    refine_step: float | None = None,
    refine_halfwidth: float | None = None,
    refine_interpolation: str = "cubic",
    weight: np.ndarray | None = None,
) -> AlphaSearchResult:
    """Find the sharpest α of every ROI: grid argmax, then a sub-step refinement.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field.
    u, v : array_like, keyword-only
        View offsets.
    rois : dict, keyword-only
        ``{name: [y0, y1, x0, x1]}`` half-open pixel ranges.
    alphas : array_like, keyword-only
        The α grid of the greedy search.
    refine_step : float, keyword-only, optional
        Fine-grid spacing; default a tenth of the grid step.
    refine_halfwidth : float, keyword-only, optional
        Fine-grid half-width around the grid argmax; default one grid step.
    refine_interpolation : {"cubic", "linear"}, keyword-only
        Refocus of the fine search: cubic B-spline shifts (:mod:`.spline`, avoids the
        bilinear pixel-locking bias) or the bilinear kernel of the grid search.
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` sample confidences.

    Returns
    -------
    AlphaSearchResult

    Raises
    ------
    ValueError
        No ROI, a ROI outside the image, non-finite samples, or missing refinement settings for
        a single-value grid.
    """
    lf = np.ascontiguousarray(lf, dtype=np.float32)
    if lf.ndim != 5:
        raise ValueError(f"light field must be 5-D (u, v, y, x, channel), got shape {lf.shape}")
    bad, peak = nonfinite_and_peak(lf)
    if bad:
        raise ValueError(f"the light field holds {bad} NaN/inf samples; Tenengrad of a refocused ROI would be NaN")
    if not rois:
        raise ValueError("no ROIs to search")
    shape = lf.shape[2:4]
    slices = {name: check_roi(name, roi, shape) for name, roi in rois.items()}
    alphas = np.atleast_1d(np.asarray(alphas, dtype=np.float64))
    refine = _refinement(alphas, refine_step, refine_halfwidth, refine_interpolation)
    floor = (1e-6 * peak) ** 2  # Tenengrad ∝ intensity²

    def curve(sharpness_of, roi, at):
        return sharpness_of(lf, u=u, v=v, roi=roi, alphas=at, weight=weight)

    names = tuple(slices)
    rows = []
    for i, name in enumerate(names):
        rows.append(_search_roi(curve, slices[name], alphas, refine, floor))
        progress.report(i + 1, len(names), what="ROI")
    sharp, status, reason, best, sharp_fine, refined = zip(*rows)
    return AlphaSearchResult(names, alphas, np.array(sharp), np.array(best), refine.offsets, np.array(sharp_fine),
                             np.array(refined), status, reason)


@dataclass(frozen=True)
class _Refinement:
    """The sub-step search: fine offsets from the grid argmax, the parabola's half-width, the
    window sharpness function and the interval ``[lo, hi]`` the refined α stays in."""

    offsets: np.ndarray
    fit_halfwidth: float
    sharpness: Callable
    lo: float
    hi: float


def _refinement(alphas: np.ndarray, refine_step, refine_halfwidth, interpolation: str) -> _Refinement:
    """The refinement of a search over ``alphas``, defaults filled in from the grid step."""
    step = grid_step(alphas)
    if step is None and (refine_step is None or refine_halfwidth is None):
        raise ValueError("a single-value α grid has no step: give refine_step and refine_halfwidth")
    refine_step = step / 10.0 if refine_step is None else float(refine_step)
    refine_halfwidth = step if refine_halfwidth is None else float(refine_halfwidth)
    if not refine_step > 0 or not refine_halfwidth >= 0:
        raise ValueError(f"need refine_step > 0 and refine_halfwidth ≥ 0, got {refine_step}, {refine_halfwidth}")
    if interpolation not in REFINE_SHARPNESS:
        raise ValueError(f"refine_interpolation must be one of {sorted(REFINE_SHARPNESS)}, got {interpolation!r}")
    m = int(math.floor(refine_halfwidth / refine_step + 1e-9))
    offsets = refine_step * np.arange(-m, m + 1, dtype=np.float64)
    lo, hi = float(alphas.min()), float(alphas.max())
    if step is None:  # a single α: the interval searched is the refinement's own
        lo, hi = lo - refine_halfwidth, hi + refine_halfwidth
    return _Refinement(offsets, max(refine_halfwidth, 2 * refine_step), REFINE_SHARPNESS[interpolation], lo, hi)


def _search_roi(curve: Callable, roi, alphas: np.ndarray, refine: _Refinement, floor: float) -> tuple:
    """One ROI's grid curve, status, reason, grid argmax, fine curve and refined α.

    ``curve(sharpness_of, roi, alphas)`` is the ROI's sharpness at ``alphas`` by one of the
    window sharpness functions; a flat or ambiguous curve (:mod:`.ambiguity`) is not refined.
    """
    sharp = curve(roi_sharpness, roi, alphas)
    order = np.argsort(alphas, kind="stable")
    status, reason = curve_status(alphas[order], sharp[order], floor=floor)
    sharp_fine = np.full(refine.offsets.size, np.nan)
    if status != OK:
        return sharp, status, reason, np.nan, sharp_fine, np.nan
    best = alphas[int(np.argmax(sharp))]
    fine = best + refine.offsets
    inside = (fine >= refine.lo - 1e-9) & (fine <= refine.hi + 1e-9)
    sharp_fine[inside] = curve(refine.sharpness, roi, fine[inside])
    refined = float(np.clip(parabola_peak(fine, sharp_fine, halfwidth=refine.fit_halfwidth), refine.lo, refine.hi))
    return sharp, status, reason, best, sharp_fine, refined
