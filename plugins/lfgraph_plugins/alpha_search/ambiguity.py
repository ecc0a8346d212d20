"""Kernel: is a sampled focus curve informative enough to name a best α?

A grid argmax always returns *some* α, even when every α gives the same image (a 1 × 1 light
field, an all-black ROI). :func:`curve_status` decides, before any α is reported, whether the
curve has one clear peak. With ``s`` the Tenengrad of one ROI on the α grid:

1. **no texture** — ``max s ≤ floor`` or not finite: nothing in the ROI has a gradient at any
   α (:func:`lfgraph_plugins.alpha_search.search.search_alpha` sets ``floor = (1e-6·L)²``
   with ``L`` the light field's largest magnitude, as Tenengrad is quadratic in intensity: an
   all-black ROI with interpolation leakage of 1e-9 is still black);
2. **flat** — ``(max s − min s) ≤ FLAT_RELATIVE · max s``: refocusing does not change the ROI's
   sharpness by more than 0.1 %, so no α is better than another;
3. **not prominent** — the peak's prominence ``max s − median s`` is below ``NOISE_FACTOR``
   times the curve's noise ``σ = 1.4826 · MAD(Δ²s) / √6`` (the robust spread of the second
   differences, which for white noise of std σ have std √6·σ): the peak is noise;
4. **several maxima** — the grid points within ``tol = max(3σ, 1e-9·max s)`` of the maximum
   form more than one contiguous run (two separated α are equally sharp).

Otherwise the status is ``ok``. A textured ROI's curve (Tenengrad rises by tens of percent near
focus) passes all four tests; a failed test gives α = NaN with the reason.
"""

from __future__ import annotations

import numpy as np

OK, FLAT, AMBIGUOUS = "ok", "flat", "ambiguous"
#: A relative range of sharpness below this is flat.
FLAT_RELATIVE = 1e-3
#: The peak must stand this many noise σ above the curve's median.
NOISE_FACTOR = 5.0


def curve_noise(values: np.ndarray) -> float:
    """Robust noise σ of a sampled curve from the MAD of its second differences (0 below 4 samples)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size < 4:
        return 0.0
    d2 = np.diff(values, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def curve_status(alphas, values, *, floor: float = 0.0) -> tuple[str, str]:
    """Return ``(status, reason)`` of one ROI's focus curve: ``ok``, ``flat`` or ``ambiguous``.

    Parameters
    ----------
    alphas, values : array_like
        The α grid (ascending) and the sharpness at each α.
    floor : float, keyword-only
        Sharpness at or below which the ROI holds no texture.

    Returns
    -------
    (str, str)
        The status and, unless ``ok``, a one-line reason naming the test that failed.
    """
    alphas = np.asarray(alphas, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0 or not np.all(np.isfinite(values)):
        return FLAT, "sharpness is not finite at every α"
    top, low = float(values.max()), float(values.min())
    if not top > floor:
        return FLAT, f"sharpness is 0 at every α (at most {top:.3g}: no texture in the ROI)"
    if values.size == 1:
        return OK, ""
    spread = (top - low) / top
    if spread <= FLAT_RELATIVE:
        return FLAT, (f"sharpness varies by {100 * spread:.3g} % over α {alphas[0]:+.3f}…{alphas[-1]:+.3f} "
                      f"(≤ {100 * FLAT_RELATIVE:g} %): refocusing does not change the ROI")
    noise = curve_noise(values)
    prominence = top - float(np.median(values))
    if prominence < NOISE_FACTOR * noise:
        return AMBIGUOUS, (f"peak prominence {prominence:.3g} is below {NOISE_FACTOR:g}× the curve's "
                           f"noise σ = {noise:.3g}")
    tol = max(3.0 * noise, 1e-9 * top)
    near = values >= top - tol
    runs = int(near[0]) + int(np.count_nonzero(near[1:] & ~near[:-1]))
    if runs > 1:
        where = ", ".join(f"{a:+.3f}" for a in alphas[near][:6])
        return AMBIGUOUS, f"{runs} separate maxima within {tol:.3g} of the peak (α = {where})"
    return OK, ""
