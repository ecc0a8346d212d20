"""Kernel: the paper's vignetting correction (§2.2.1 eq. 6, §3.2.2) on a light field.

1. **Drop the border views** by view-offset coordinate: keep ``|u| ≤ n_keep`` and
   ``|v| ≤ n_keep`` (``n_keep = 6`` turns the Illum's 15×15 views into the paper's 13×13).
2. **Find the views still dim**: a view's brightness is the mean of its Rec. 601 luma over all
   pixels; its ratio to the centre view's (the mean of the views nearest ``(0, 0)``, one for odd
   counts, four for even) below ``threshold`` flags it.
3. **Correct each dim view**: dark-channel-prior haze removal (paper ref. 66, :mod:`.dehaze`)
   restores contrast, then a single scalar gain ``g = mean_centre / mean(J)`` (luma means)
   brings the view's mean to the centre view's. Why the gain: vignetting attenuates a view
   multiplicatively, ``I = g⁻¹·J`` — the haze model with ``A = 0`` — which the DCP cannot
   undo (it estimates ``A`` from the brightest pixels and mostly leaves a dim but haze-free
   view as it is), so dehazing alone does not equalise brightness. One gain for all channels
   keeps the view's colour balance. No clipping follows the gain, so the match is exact and
   the data stay linear (values may exceed the nominal 1).
"""

from __future__ import annotations

import numba
import numpy as np

from lfgraph.model import centre_index_of_offsets

from lfgraph_plugins.aberration.dehaze import dehaze
from lfgraph_plugins.threads import map_threaded

LUMA = np.array([0.299, 0.587, 0.114])


def view_means(lf: np.ndarray) -> np.ndarray:
    """Mean luma (Rec. 601; mono: the channel) of every view of a ``(u, v, y, x, channel)`` array."""
    return _luma_of_means(lf.mean(axis=(2, 3), dtype=np.float64))  # means: (u, v, channel)


@numba.njit(cache=True, nogil=True)
def _copy_view_with_sums(view, out, sums):
    """``out[...] = view`` for one ``(y, x, channel)`` view, adding its per-channel sums (float64) to ``sums``."""
    ny, nx, nc = view.shape
    for y in range(ny):
        for x in range(nx):
            for c in range(nc):
                val = view[y, x, c]
                out[y, x, c] = val
                sums[c] += val


def _luma_of_means(means: np.ndarray) -> np.ndarray:
    """Rec. 601 luma (mono: the channel mean) of ``(…, channel)`` per-channel means."""
    return means @ LUMA if means.shape[-1] == 3 else means.mean(axis=-1)


def copy_with_view_means(lf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A C-contiguous float32 copy of a ``(u, v, y, x, channel)`` light field and every view's mean
    luma (as :func:`view_means`, summed in float64 in the same pass as the copy).

    ``lf`` may be a strided view (e.g. the kept block of a larger light field): only the kept
    samples are read, once.
    """
    lf = np.asarray(lf)
    if lf.dtype != np.float32:
        lf = lf.astype(np.float32)
    out = np.empty(lf.shape, np.float32)
    if lf.size == 0:
        return out, np.full(lf.shape[:2], np.nan)
    sums = np.zeros(lf.shape[:2] + lf.shape[4:], np.float64)
    views = [(i, j) for i in range(lf.shape[0]) for j in range(lf.shape[1])]
    map_threaded(lambda ij: _copy_view_with_sums(lf[ij], out[ij], sums[ij]), views, name="vignetting")
    return out, _luma_of_means(sums / (lf.shape[2] * lf.shape[3]))


def border_keep(coords: np.ndarray, n_keep: float, *, dim: str) -> np.ndarray:
    """Boolean mask of the offsets with ``|coord| ≤ n_keep``; ``ValueError`` if the crop is impossible."""
    coords = np.asarray(coords, dtype=float)
    keep = np.abs(coords) <= n_keep + 1e-9
    n = coords.size
    if not keep.any():
        raise ValueError(
            f"keeping |{dim}| ≤ {n_keep:g} leaves no view of the {n} along {dim} "
            f"({dim} = {coords.min():g} … {coords.max():g})"
        )
    if keep.all():
        raise ValueError(
            f"too few views for the border crop: the light field has {n} views along {dim} "
            f"({dim} = {coords.min():g} … {coords.max():g}), so keeping |{dim}| ≤ {n_keep:g} drops none; "
            f"the paper's crop needs 15 views (n_keep 6 → 13×13): lower n_keep below "
            f"{np.abs(coords).max():g} or set it to null to skip the crop"
        )
    return keep


def correct_dim_views(
    lf: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    *,
    threshold: float = 0.9,
    use_dehaze: bool = True,
    gain: bool = True,
    dehaze_args: dict | None = None,
) -> dict[str, np.ndarray]:
    """Detect views dimmer than ``threshold`` × the centre view and correct them (module docstring).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` float32 views (linear); may be a strided view, it is not modified.
    u, v : numpy.ndarray
        View offsets.
    threshold : float, keyword-only
        A view with ``mean / mean_centre < threshold`` is corrected.
    use_dehaze : bool, keyword-only
        Apply the dark-channel-prior haze removal to dim views.
    gain : bool, keyword-only
        Then scale each dim view so its mean luma equals the centre view's.
    dehaze_args : dict, keyword-only, optional
        Keyword arguments of :func:`lfgraph_plugins.aberration.dehaze.dehaze`.

    Returns
    -------
    dict
        ``lf`` (corrected copy), ``dim`` (``(u, v)`` bool), ``ratio_before`` / ``ratio_after``
        (``(u, v)`` mean relative to the centre), ``gain`` (``(u, v)``, 1 for untouched views) and
        ``centre_mean`` (0-d).
    """
    if not 0 < threshold <= 1:
        raise ValueError(f"the dim-view threshold must be in (0, 1], got {threshold}")
    centre = (centre_index_of_offsets(u), centre_index_of_offsets(v))  # lfgraph.model's one rule
    out, before = copy_with_view_means(lf)  # one pass: the output copy and the means
    centre_mean = float(before[centre])
    if centre_mean <= 0:
        raise ValueError(f"the centre view {centre} is black (mean {centre_mean:g}): no brightness reference")
    ratio_before = before / centre_mean
    dim = ratio_before < threshold
    gains = np.ones(dim.shape)
    after = before.copy()  # an untouched view keeps its mean

    def correct(iu: int, iv: int) -> None:  # one dim view; each call writes only its own entries
        view = out[iu, iv]
        if use_dehaze:
            view, _, _ = dehaze(view, **(dehaze_args or {}))
        if gain:
            m = float(view_means(view[None, None])[0, 0])
            gains[iu, iv] = centre_mean / m if m > 0 else 1.0
            view = view * np.float32(gains[iu, iv])
        out[iu, iv] = view
        after[iu, iv] = view_means(out[iu, iv][None, None])[0, 0]

    # OpenCV and numpy release the GIL: the dim views are corrected side by side
    map_threaded(lambda ij: correct(*ij), [tuple(int(i) for i in ij) for ij in np.argwhere(dim)], name="vignetting")
    ratio_after = after / centre_mean
    return {
        "lf": out,
        "dim": dim,
        "ratio_before": ratio_before,
        "ratio_after": ratio_after,
        "gain": gains,
        "centre_mean": np.float64(centre_mean),
    }
