"""Kernel: LFToolbox's conventions in lfgraph's terms — its axis names, and α ↔ its slopes.

Axis names, mapped here once. LFToolbox indexes a light field ``LF(t, s, v, u, c)``: t, s the
view row and column, v, u the pixel row and column. That is lfgraph's ``(u, v, y, x, channel)``
— the same array, in the same order, no transpose (:data:`LFTOOLBOX_AXES`). Every other module
of the baselines names the axes as lfgraph does, LFToolbox's vector options (``Aspect4D``,
``Extent4D``, ``LFSize``) included: their entries are in that same order.

Derivation of α ↔ slope. lfgraph (:mod:`lfgraph.model`): a scene point at ``p`` in the centre
view lies at ``p + α·(u, v)`` in view ``(u, v)`` when the refocused image (views sampled at
``(y + α u, x + α v)``) is sharp at α. A Lambertian plane at that depth is therefore
``L(u, v, y, x) = I(y − α u, x − α v)``, with u, v in view steps and y, x in pixels. Its 4-D DFT
is, over (u, y),

    Σ_u Σ_y I(y − α u) e^{−2πi (ω_u u + ω_y y)} = Î(ω_y) · Σ_u e^{−2πi (ω_u + α ω_y) u},

concentrated on ``ω_u + α ω_y = 0`` (and likewise ``ω_v + α ω_x = 0``), with ω in cycles per
sample. ``LFBuild4DFreqPlane`` passes ``(P_u + m P_y) = (P_v + m P_x) = 0`` with
``P_d = ω_d · Aspect4D(d)``, i.e. ``ω_u + m (A_y / A_u) ω_y = 0``. Hence

    α = m · A_y / A_u  (= m · A_x / A_v),       m = α · A_u / A_y,

the identity for the default aspect: the planar (and hyperfan) slope is a per-view-step
disparity, unlike ``LFFiltShiftSum``'s slope, whose ``linspace(−½, ½, N)·m·N`` offsets shift by
``m·N/(N−1)`` per view step (:func:`alpha_from_lftoolbox_shiftsum_slope`). The
hyperfan passes the lines ``ω_a + m ω_x = 0`` for ``m1 ≤ m ≤ m2``, so it keeps depths
``α1 ≤ α ≤ α2`` with ``m_i = slope_from_alpha(α_i)``. The Rotate slope method has the same
passband (only the distance measure changes), so the same mapping holds.
"""

from __future__ import annotations

import math

from lfgraph_plugins.baselines.freq_grid import check_vector4

__all__ = [
    "LFTOOLBOX_AXES",
    "slope_from_alpha",
    "alpha_from_slope",
    "alpha_from_lftoolbox_shiftsum_slope",
    "lftoolbox_shiftsum_slope_from_alpha",
]

#: lfgraph's name of each LFToolbox light-field axis (``LF(t, s, v, u, c)``; the same array).
LFTOOLBOX_AXES = {"t": "u", "s": "v", "v": "y", "u": "x", "c": "channel"}


def _ratio(aspect4d) -> float:
    a_u, a_v, a_y, a_x = check_vector4(aspect4d, name="aspect4d")
    r_uy, r_vx = a_y / a_u, a_x / a_v
    if not math.isclose(r_uy, r_vx, rel_tol=1e-9):
        raise ValueError(
            f"aspect4d {aspect4d!r} gives different slopes in (u, y) ({r_uy:g}) and (v, x) ({r_vx:g}); "
            "one planar slope cannot then focus at a single α"
        )
    return r_uy


def slope_from_alpha(alpha: float, *, aspect4d=1.0) -> float:
    """Return the LFToolbox planar / hyperfan slope ``m`` that passes lfgraph's depth α.

    Parameters
    ----------
    alpha : float
        Disparity in pixels per view step (lfgraph's α).
    aspect4d : float or 4 floats, keyword-only
        LFToolbox ``Aspect4D`` ``(u, v, y, x)`` used to build the filter (default 1).

    Returns
    -------
    float
        ``m = α · A_u / A_y`` (= α for the default aspect).
    """
    if not math.isfinite(alpha):
        raise ValueError(f"alpha must be finite, got {alpha!r}")
    return float(alpha) / _ratio(aspect4d)


def alpha_from_slope(slope: float, *, aspect4d=1.0) -> float:
    """Inverse of :func:`slope_from_alpha`: ``α = m · A_y / A_u``."""
    if not math.isfinite(slope):
        raise ValueError(f"slope must be finite, got {slope!r}")
    return float(slope) * _ratio(aspect4d)


def alpha_from_lftoolbox_shiftsum_slope(slope: float, n_views: int) -> float:
    """Convert an LFToolbox ``LFFiltShiftSum`` slope to lfgraph's α.

    LFToolbox offsets view row ``u`` by ``linspace(-0.5, 0.5, N)·slope·N``: a shift of
    ``slope·N/(N−1)`` pixels per view step, applied at ``+offset`` where lfgraph samples at
    ``+α·u``. Both sample the view at ``coordinate + shift``, so ``α = slope·N/(N−1)``.
    """
    if n_views < 2:
        raise ValueError("the LFToolbox slope is undefined for fewer than 2 views")
    return float(slope) * n_views / (n_views - 1)


def lftoolbox_shiftsum_slope_from_alpha(alpha: float, n_views: int) -> float:
    """Inverse of :func:`alpha_from_lftoolbox_shiftsum_slope`."""
    if n_views < 2:
        raise ValueError("the LFToolbox slope is undefined for fewer than 2 views")
    return float(alpha) * (n_views - 1) / n_views
