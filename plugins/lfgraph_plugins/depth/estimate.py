"""Kernel: per-pixel α (depth) maps from a light field and its focal stack.

Two cues, combined per pixel and α into one cost volume, then regularised:

1. **Angular consistency** (:mod:`.cost_volume`): the occlusion-aware variance of the views
   along the line of disparity α, of the views' luma gradients (``data_cost="gradient"``, the
   default; ``"colour"`` matches RGB) — the light field's own cue, sharp on texture and at edges.
2. **Defocus** (:mod:`.focus`): the focal stack's windowed Tenengrad (the paper's sharpness
   measure, eq. 12) — depth from focus, robust where views are noisy but blurred at edges.

Each cost is normalised per pixel (the variance by its mean over α, the focus measure as
``1 − F/max F``) so that neither cue's contrast dominates, and they are added with weight
``focus_weight`` on the defocus term. Semi-global aggregation (:mod:`.aggregate`) spreads
reliable matches into weakly textured regions; the α of minimal aggregated cost — or, where a
region shows two layers (a glossy surface and its reflection behind it), the nearer of nearly
equal minima (:mod:`.layers`) — is refined below the grid step by a least-squares parabola
through 5 costs; a joint weighted median (:mod:`.regularise`) removes isolated outliers while
keeping depth edges on image edges.

The median weighs each neighbour by how distinct its unaggregated cost curve's minimum is,
``1 − min/mean``. The returned confidence is the peak ratio of the *aggregated* curve
(:mod:`.confidence`): ``1 − C_min / C_2`` with ``C_2`` the best cost more than 2 α steps from
the minimum — on HCI antinous it ranks wrong pixels far better (AUC of bad-pixel detection
0.85; ``1 − min/mean`` of the unaggregated curve: 0.55), in [0, 1].
"""

from __future__ import annotations

import cv2
import numpy as np

from lfgraph_plugins.depth.aggregate import semi_global
from lfgraph_plugins.depth.confidence import peak_ratio_confidence
from lfgraph_plugins.depth.cost_volume import angular_cost_volume, view_gradients
from lfgraph_plugins.depth.focus import focus_volume, luma, subsample_extremum
from lfgraph_plugins.depth.layers import layered_minimum_index
from lfgraph_plugins.depth.regularise import weighted_median
from lfgraph_plugins.depth.settings import DATA_COSTS, DepthSettings


MIN_ALPHAS = 5  # the 5-point parabola, and a rival minimum > 2 steps away for the confidence


def _check_inputs(lf: np.ndarray, alphas: np.ndarray, s: DepthSettings) -> None:
    """Raise ValueError when the input is too small for the settings (or the settings are bad)."""
    if s.data_cost not in DATA_COSTS:
        raise ValueError(f"data_cost must be one of {DATA_COSTS}, got {s.data_cost!r}")
    if alphas.size < MIN_ALPHAS:
        raise ValueError(f"need at least {MIN_ALPHAS} α values for a depth map, got {alphas.size}")
    if lf.shape[0] * lf.shape[1] < 3:
        raise ValueError(f"need at least 3 views for the angular cost, got {lf.shape[0]}×{lf.shape[1]}")
    if s.layer_window < 1 or s.layer_window % 2 == 0 or not 0 <= s.layer_share < 1:
        raise ValueError(f"layer_window must be a positive odd number and layer_share in [0, 1), got "
                         f"{s.layer_window}, {s.layer_share}")
    windows = {"weighted median": 2 * s.median_radius + 1, "Tenengrad": s.focus_window, "cost box": s.cost_window}
    name, side = max(windows.items(), key=lambda kv: kv[1])
    if min(lf.shape[2:4]) < max(side, 3):
        raise ValueError(f"views of {lf.shape[2]}×{lf.shape[3]} px are smaller than the settings' largest window "
                         f"({name}, {side}×{side} px; at least 3×3)")


def estimate_alpha_map(
    lf: np.ndarray,
    stack: np.ndarray,
    *,
    alphas: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    settings: DepthSettings = DepthSettings(),
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(alpha_map, confidence)``, both ``(y, x)`` float32.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field.
    stack : numpy.ndarray
        ``(alpha, y, x, channel)`` focal stack of ``lf`` at ``alphas``.
    alphas : numpy.ndarray, keyword-only
        The stack's α grid (ascending, equal steps, ≥ 5 values).
    u, v : numpy.ndarray, keyword-only
        View offsets of ``lf``.
    settings : DepthSettings, keyword-only
        Cue weights, windows and penalties.

    Raises
    ------
    ValueError
        On mismatched shapes, a bad α grid, non-finite input, or views too few or too small for
        the settings' windows.
    """
    lf = np.asarray(lf, dtype=np.float32)
    stack = np.asarray(stack, dtype=np.float32)
    alphas = np.asarray(alphas, dtype=np.float64)
    if lf.ndim != 5 or stack.ndim != 4:
        raise ValueError(f"need lf (u, v, y, x, channel) and stack (alpha, y, x, channel), got {lf.shape}, {stack.shape}")
    if stack.shape[1:3] != lf.shape[2:4] or stack.shape[0] != alphas.size:
        raise ValueError(f"focal stack {stack.shape} does not match light field {lf.shape} and {alphas.size} α")
    _check_inputs(lf, alphas, settings)
    for name, arr in (("light field", lf), ("focal stack", stack)):
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} holds NaN/inf values")
    s = settings
    # the views' luma gradients, not their colour: shading and smooth reflections do not match
    # (BadPix0.07 on HCI antinous 14.3 % with RGB → 6.7 % with gradients; see README)
    matched = view_gradients(lf) if s.data_cost == "gradient" else lf
    corr = angular_cost_volume(matched, u=u, v=v, alphas=alphas, directions=s.half_sets)
    del matched
    if s.cost_window > 1:
        for i in range(corr.shape[0]):
            corr[i] = cv2.boxFilter(corr[i], -1, (s.cost_window, s.cost_window), borderType=cv2.BORDER_REPLICATE)
    corr /= np.maximum(corr.mean(axis=0), np.float32(1e-12))
    focus = focus_volume(stack, window=s.focus_window)
    cost = corr
    cost += np.float32(s.focus_weight) * (1 - focus / np.maximum(focus.max(axis=0), np.float32(1e-12)))
    del focus
    mean = cost.mean(axis=0)
    distinct = np.clip(1 - cost.min(axis=0) / np.maximum(mean, 1e-12), 0, 1).astype(np.float32)
    centre = lf[lf.shape[0] // 2, lf.shape[1] // 2]
    aggregated = semi_global(cost, guide=luma(centre), p1=s.p1, p2=s.p2, edge=s.edge)
    del cost
    index = None
    if s.nearest_tolerance > 0:  # a glossy surface before its reflection (:mod:`.layers`)
        index = layered_minimum_index(aggregated, tolerance=s.nearest_tolerance, window=s.layer_window,
                                      share=s.layer_share)
    alpha = subsample_extremum(aggregated, alphas, minimum=True, points=5, index=index)
    confidence = peak_ratio_confidence(aggregated, exclude=2)
    del aggregated
    alpha = weighted_median(alpha, confidence=distinct, guide=centre, radius=s.median_radius, sigma=s.median_sigma)
    return alpha, confidence
