"""Kernel: the lenslet lattice's basis vectors and kind, from autocorrelation and spectrum.

Two FFT views of the (vignetting-flattened) central window of the image:

1. **Autocorrelation** (unbiased, zero-padded): its strong local maxima are lattice vectors; the
   two shortest independent ones, reduced, give the lattice topology — the basis angle tells a
   hexagonal (60°) from a square (90°) grid — and a first pitch. A weak best peak (< 0.1 of the
   zero lag) means there is no lattice. The peaks ride on the scene's own correlation hump, which
   biases their positions towards zero lag (up to 15 % on a textured raw image).
2. **Power spectrum** (Hann window): the reciprocal lattice ``inv(B)ᵀ`` of that first basis
   predicts where the fundamental spectral peaks are; the strongest local maximum within 25 % of
   each prediction, refined to sub-bin precision (log-parabola), gives the final basis. Peak
   strength is "peakiness": power over the geometric-mean power of its frequency ring
   (≈ 1–30 for noise and natural scenes, 10³–10⁶ for a lenslet grid).

The basis is returned in a canonical orientation: ``a`` is the nearest-neighbour vector closest
to the image +x axis (the lenslet row direction) and ``b`` the nearest neighbour in the next row
down (at ≈ +60° on a hex grid, ≈ +90° on a square one).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from lfgraph_plugins.lenslet.filters import smooth_large

#: Autocorrelation peaks weaker than this (relative to the zero lag) are not a lattice.
MIN_PEAK_SCORE = 0.1
#: Spectral peaks less "peaky" than this (power / ring geometric mean) are not used.
MIN_PEAKINESS = 100.0
MIN_PITCH = 3.0


@dataclass(frozen=True)
class LatticeBasis:
    """Two lattice vectors ``a``, ``b`` as ``(dy, dx)`` pixels, the grid kind and peak score."""

    a: np.ndarray
    b: np.ndarray
    kind: str
    score: float

    @property
    def pitch(self) -> float:
        """The nearest-neighbour distance (the shorter basis vector), pixels."""
        return float(min(np.hypot(*self.a), np.hypot(*self.b)))


def autocorrelation(image: np.ndarray, *, max_lag: int) -> np.ndarray:
    """Unbiased normalised autocorrelation for lags ``|dy|, |dx| ≤ max_lag``.

    Returns a ``(2·max_lag + 1)²`` array (lag 0 at the centre, value 1), each lag divided by
    its number of overlapping pixels so a periodic pattern gives equal peaks at every lag.
    """
    h, w = image.shape
    g = image - image.mean()
    sy, sx = cv2.getOptimalDFTSize(h + max_lag + 1), cv2.getOptimalDFTSize(w + max_lag + 1)
    spec = np.fft.rfft2(g, s=(sy, sx))
    ac = np.fft.irfft2(spec.real**2 + spec.imag**2, s=(sy, sx))
    lags = np.arange(-max_lag, max_lag + 1)
    ac = ac[np.ix_(lags % sy, lags % sx)]
    overlap = (h - np.abs(lags))[:, None] * (w - np.abs(lags))[None, :]
    ac = ac / overlap
    zero = ac[max_lag, max_lag]
    return ac / zero if zero > 0 else np.zeros_like(ac)


def _parabola(m: float, c: float, p: float) -> float:
    den = m - 2.0 * c + p
    return 0.0 if den >= 0 else float(np.clip(0.5 * (m - p) / den, -0.5, 0.5))


def _coarse_basis(flat: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Shortest strong, independent autocorrelation peaks ``(e1, e2)`` and the best peak score."""
    max_lag = int(min(flat.shape) // 3)
    ac = autocorrelation(flat, max_lag=max_lag)
    hi = min(hi, float(max_lag - 1))
    is_max = ac == ndimage.maximum_filter(ac, size=3, mode="constant", cval=np.inf)
    ly, lx = np.mgrid[-max_lag : max_lag + 1, -max_lag : max_lag + 1]
    radius = np.hypot(ly, lx)
    inner = (radius >= lo) & (radius <= hi)
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    cand = np.flatnonzero(is_max & inner & (ac > 0))
    best = float(ac.flat[cand].max()) if cand.size else 0.0
    if best < MIN_PEAK_SCORE:
        raise ValueError(
            "no lenslet grid could be found: the image has no periodic structure "
            f"(strongest autocorrelation peak {best:.3f} < {MIN_PEAK_SCORE} of the zero lag "
            f"for spacings {lo:.1f}–{hi:.1f} px)"
        )
    strong = cand[ac.flat[cand] >= 0.5 * best]
    strong = strong[np.argsort(radius.flat[strong], kind="stable")][:64]
    vecs = []
    for i in strong:
        iy, ix = np.unravel_index(i, ac.shape)
        dy = _parabola(ac[iy - 1, ix], ac[iy, ix], ac[iy + 1, ix])
        dx = _parabola(ac[iy, ix - 1], ac[iy, ix], ac[iy, ix + 1])
        vecs.append(np.array([iy + dy - max_lag, ix + dx - max_lag]))
    e1 = vecs[0]
    others = [e2 for e2 in vecs[1:]
              if abs(e1[0] * e2[1] - e1[1] * e2[0]) > 0.5 * np.hypot(*e1) * np.hypot(*e2)]
    if not others:
        raise ValueError(
            "no lenslet grid could be found: the periodic structure is one-dimensional "
            f"(stripes of spacing {np.hypot(*e1):.2f} px, no second lattice direction)"
        )
    e1, e2 = _reduce(e1, others[0])
    return e1, e2, best


def power_spectrum(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centred power spectrum of a mean-removed, Hann-windowed image and its frequency grids.

    Returns ``(power, ky, kx)``; frequencies in cycles per pixel, zero at index ``n // 2``.
    """
    h, w = image.shape
    win = np.hanning(h)[:, None] * np.hanning(w)[None, :]
    spec = np.fft.fftshift(np.fft.fft2((image - image.mean()) * win))
    ky = (np.arange(h) - h // 2) / h
    kx = (np.arange(w) - w // 2) / w
    return spec.real**2 + spec.imag**2, ky, kx


def _peakiness(power: np.ndarray, ky: np.ndarray, kx: np.ndarray) -> np.ndarray:
    """Power divided by the geometric-mean power of its frequency ring (ring width 1 bin)."""
    n = min(power.shape)
    ring = np.rint(np.hypot(ky[:, None], kx[None, :]) * n).astype(np.int64)
    logp = np.log(power + 1e-300 + 1e-12 * power.max())
    mean = np.bincount(ring.ravel(), logp.ravel()) / np.maximum(np.bincount(ring.ravel()), 1)
    return power / np.exp(mean)[ring]


def _refine_peak(power: np.ndarray, iy: int, ix: int, ky: np.ndarray, kx: np.ndarray) -> np.ndarray:
    """Sub-bin peak frequency by a parabola through the log power along each axis."""
    lp = np.log(power[iy - 1 : iy + 2, ix - 1 : ix + 2] + 1e-300)
    dy = _parabola(lp[0, 1], lp[1, 1], lp[2, 1])
    dx = _parabola(lp[1, 0], lp[1, 1], lp[1, 2])
    return np.array([ky[iy] + dy * (ky[1] - ky[0]), kx[ix] + dx * (kx[1] - kx[0])])


def _spectral_peaks(flat: np.ndarray):
    """Power spectrum, frequency grids and the local maxima with peakiness ≥ MIN_PEAKINESS."""
    power, ky, kx = power_spectrum(flat)
    peaky = _peakiness(power, ky, kx)
    is_max = power == ndimage.maximum_filter(power, size=3, mode="constant", cval=np.inf)
    is_max[[0, -1], :] = False
    is_max[:, [0, -1]] = False
    my, mx = np.nonzero(is_max & (peaky >= MIN_PEAKINESS))
    return power, ky, kx, my, mx, peaky[my, mx]


def _spectral_refine(peaks, e1: np.ndarray, e2: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Refine a basis from the spectral peaks its reciprocal lattice predicts (None: not found).

    ``peaks`` is :func:`_spectral_peaks`'s result.
    """
    power, ky, kx, my, mx, strength = peaks
    if my.size == 0:
        return None
    kpos = np.column_stack([ky[my], kx[mx]])
    recip = np.linalg.inv(np.array([e1, e2])).T  # rows: k1, k2 with k1·e1 = 1, k1·e2 = 0
    found = []
    for k in recip:
        near = np.hypot(*(kpos - k).T) < 0.25 * np.hypot(*k)
        if not near.any():
            return None
        pick = np.flatnonzero(near)[np.argmax(strength[near])]
        found.append(_refine_peak(power, my[pick], mx[pick], ky, kx))
    basis = np.linalg.inv(np.array(found)).T
    return basis[0], basis[1]


def _reduce(e1: np.ndarray, e2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange–Gauss reduction: the shortest basis of the lattice spanned by ``e1``, ``e2``."""
    if e1 @ e1 > e2 @ e2:
        e1, e2 = e2, e1
    for _ in range(32):
        m = np.round((e1 @ e2) / (e1 @ e1))
        if m == 0:
            break
        e2 = e2 - m * e1
        if e2 @ e2 < e1 @ e1:
            e1, e2 = e2, e1
        else:
            break
    return e1, e2


def _canonical(e1: np.ndarray, e2: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Pick ``a`` closest to +x and ``b`` the neighbour in the next row (+y side)."""
    if kind == "hex":
        third = e1 - e2 if e1 @ e2 > 0 else e1 + e2
        cands = [e1, e2, third]
    else:
        cands = [e1, e2]
    cands = cands + [-c for c in cands]
    angle = [abs(np.arctan2(c[0], c[1])) for c in cands]
    a = cands[int(np.argmin(angle))]
    rest = [c for c in cands if not np.allclose(c, a) and not np.allclose(c, -a)]
    if kind == "hex":
        # the neighbour at ≈ +60°: positive dot with a, below a (cross product > 0 in y-down axes)
        b = [c for c in rest if c @ a > 0 and (a[1] * c[0] - a[0] * c[1]) > 0][0]
    else:
        b = [c for c in rest if (a[1] * c[0] - a[0] * c[1]) > 0][0]
    return np.asarray(a, float), np.asarray(b, float)


def estimate_basis(
    image: np.ndarray,
    *,
    kind: str | None = None,
    approx_pitch: float | None = None,
    window: int = 1024,
) -> LatticeBasis:
    """Estimate the lenslet lattice basis of a (de-Bayered) grey image.

    Parameters
    ----------
    image : numpy.ndarray
        2-D float image (white image or raw lenslet image).
    kind : {"hex", "square"}, keyword-only, optional
        Required grid kind; by default it is detected from the basis angle.
    approx_pitch : float, keyword-only, optional
        Expected nearest-neighbour distance in pixels: only autocorrelation peaks within
        ×0.75 … ×1.33 of it are considered.
    window : int, keyword-only
        Side of the central window analysed (enlarged to 24 pitches when needed).

    Returns
    -------
    LatticeBasis

    Raises
    ------
    ValueError
        ``no lenslet grid could be found: …`` when there is no periodic structure, or when the
        lattice found contradicts ``kind``.
    """
    h, w = image.shape
    if approx_pitch is not None:
        window = max(window, int(24 * approx_pitch))
    wh, ww = min(h, window), min(w, window)
    y0, x0 = (h - wh) // 2, (w - ww) // 2
    crop = image[y0 : y0 + wh, x0 : x0 + ww]
    env = smooth_large(crop, min(wh, ww) / 8.0)
    flat = (crop - env) / (np.abs(env) + 0.05 * np.percentile(np.abs(env), 99) + 1e-12)
    lo, hi = MIN_PITCH, float(min(wh, ww))
    if approx_pitch is not None:
        lo, hi = max(lo, 0.75 * approx_pitch), 1.33 * approx_pitch
    e1, e2, score = _coarse_basis(flat, lo, hi)
    peaks = _spectral_peaks(flat)
    for _ in range(4):  # each round may move the basis by up to 25 %; stop when it settles
        refined = _spectral_refine(peaks, e1, e2)
        if refined is None:
            break
        r1, r2 = _reduce(*refined)
        moved = max(abs(np.hypot(*r1) - np.hypot(*e1)), abs(np.hypot(*r2) - np.hypot(*e2))) / np.hypot(*e1)
        e1, e2 = r1, r2
        if moved < 1e-3:
            break
    ratio = np.hypot(*e2) / np.hypot(*e1)
    cosang = abs(e1 @ e2) / (np.hypot(*e1) * np.hypot(*e2))
    found = "hex" if cosang > 0.25 else "square"
    angle = np.degrees(np.arccos(cosang))
    if ratio > 2.0 or (found == "hex" and ratio > 1.25):
        raise ValueError(
            "no lenslet grid could be found: the periodic peaks do not form a hexagonal or "
            f"square lattice (basis lengths {np.hypot(*e1):.2f} and {np.hypot(*e2):.2f} px, "
            f"angle {angle:.1f}°)"
        )
    if kind is not None and kind != found:
        raise ValueError(
            f"grid kind {kind!r} was requested but the lattice is "
            f"{'hexagonal' if found == 'hex' else 'square'} (basis angle {angle:.1f}°, pitch "
            f"{np.hypot(*e1):.2f} px)"
        )
    a, b = _canonical(e1, e2, found)
    return LatticeBasis(a=a, b=b, kind=found, score=float(score))
