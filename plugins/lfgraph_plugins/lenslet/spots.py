"""Kernel: lenslet spot candidates and their sub-pixel centres.

Candidates are local maxima of the Gaussian-smoothed, illumination-flattened image. Each is
refined by an iterated windowed centroid: the background-subtracted intensity-weighted centroid
inside a disc of radius ≈ pitch / 2 (pixels weighted by their coverage, so the window moves
continuously) centred on the current estimate, until it stops moving.
Its fixed point is the centre of any spot symmetric about its centre, whatever the profile (flat
tops included: the restoring force is the spot's whole mass), and is unaffected by a constant
background (subtracted), by symmetric neighbours and by a symmetric prefilter (the de-Bayering
``[1, 2, 1]``). Near the image border the window radius shrinks to stay inside the image, so it
stays symmetric.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from lfgraph_plugins.lenslet.filters import gaussian


def find_candidates(
    flat: np.ndarray,
    raw: np.ndarray,
    *,
    pitch: float,
    sigma: float,
    min_contrast: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of the smoothed image that stand out from their surroundings.

    Parameters
    ----------
    flat : numpy.ndarray
        Illumination-flattened image (spot contrast roughly uniform over the frame).
    raw : numpy.ndarray
        The same image before flattening: dark (badly exposed) spots are rejected on it.
    pitch : float, keyword-only
        Nearest-neighbour lenslet distance in pixels.
    sigma : float, keyword-only
        Gaussian smoothing in pixels.
    min_contrast : float, keyword-only
        Minimum peak-to-surround contrast, as a fraction of the 90th percentile over all
        peaks, in both the flattened and the raw image.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(n, 2)`` integer ``(y, x)`` peak positions and their flattened contrast.
    """
    s = gaussian(flat, sigma)
    s_raw = gaussian(raw, sigma)
    size = max(3, int(0.6 * pitch) | 1)
    big = max(5, int(1.2 * pitch) | 1)
    is_max = s == ndimage.maximum_filter(s, size=size, mode="nearest")
    ys, xs = np.nonzero(is_max)
    if ys.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0)
    c_flat = s[ys, xs] - ndimage.minimum_filter(s, size=big, mode="nearest")[ys, xs]
    c_raw = s_raw[ys, xs] - ndimage.minimum_filter(s_raw, size=big, mode="nearest")[ys, xs]
    keep = (c_flat > min_contrast * np.percentile(c_flat, 90)) & (
        c_raw > min_contrast * np.percentile(c_raw, 90)
    )
    keep &= c_flat > 0
    return np.stack([ys[keep], xs[keep]], axis=1).astype(np.int64), c_flat[keep]


def refine_centres(
    image: np.ndarray,
    init: np.ndarray,
    *,
    radius: float,
    min_radius: float,
    max_shift: float,
    max_iter: int = 40,
    tol: float = 2e-3,
    chunk_pixels: int = 1_000_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Refine spot centres to sub-pixel precision (iterated windowed centroid).

    Parameters
    ----------
    image : numpy.ndarray
        2-D float image (flattened white / raw image).
    init : numpy.ndarray
        ``(n, 2)`` initial ``(y, x)`` positions.
    radius : float, keyword-only
        Window radius in pixels (≈ half the pitch, so the window edge lies in the dark gap).
    min_radius : float, keyword-only
        Spots whose symmetric in-image window would be smaller than this are rejected.
    max_shift : float, keyword-only
        Spots that wander further than this from ``init`` are rejected.
    max_iter, tol : keyword-only
        Iteration limit and convergence tolerance (pixels).
    chunk_pixels : int, keyword-only
        Work-array budget (spots × window pixels) per chunk.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(n, 2)`` refined ``(y, x)`` centres (float64) and an ``(n,)`` boolean validity mask.
    """
    init = np.asarray(init, dtype=np.float64).reshape(-1, 2)
    h, w = image.shape
    half = max(1, int(np.ceil(radius)) + 2)
    gy, gx = np.mgrid[-half : half + 1, -half : half + 1]
    disc = gy * gy + gx * gx <= (radius + 1.5) ** 2  # the window never reaches further
    dy, dx = gy[disc].astype(np.float64), gx[disc].astype(np.float64)
    image = np.pad(np.asarray(image, dtype=np.float32), half, mode="edge")
    per = max(1, chunk_pixels // dy.size)
    out = init.copy()
    ok = np.zeros(len(init), dtype=bool)
    for s0 in range(0, len(init), per):
        part = init[s0 : s0 + per]
        c, good = _refine_chunk(image, part + half, dy, dx, half, radius, max_iter, tol)
        c -= half
        room = _border_room(c, h, w)
        out[s0 : s0 + per] = c
        ok[s0 : s0 + per] = good & (room >= min_radius) & (np.hypot(*(c - part).T) <= max_shift)
    return out, ok


def _border_room(c: np.ndarray, h: int, w: int) -> np.ndarray:
    """Distance from each (sub-pixel) centre to the outermost pixel centres of the image."""
    return np.minimum.reduce([c[:, 0], h - 1 - c[:, 0], c[:, 1], w - 1 - c[:, 1]])


def _refine_chunk(image, init, dy, dx, half, radius, max_iter, tol):
    """Iterate on ``image`` padded by ``half`` (``init`` in padded coordinates)."""
    h, w = image.shape[0] - 2 * half, image.shape[1] - 2 * half
    idy, idx = dy.astype(np.int64), dx.astype(np.int64)
    c = init.copy()
    n = len(c)
    good = np.ones(n, dtype=bool)
    done = np.zeros(n, dtype=bool)
    base0 = np.round(c).astype(np.int64)
    patch0 = image[base0[:, :1] + idy, base0[:, 1:] + idx]
    inside0 = (dy * dy + dx * dx)[None, :] <= radius * radius
    background = np.where(inside0, patch0, np.inf).min(axis=1)
    prev = np.zeros(n)
    for _ in range(max_iter):
        act = np.flatnonzero(~done & good)
        if act.size == 0:
            break
        cc = c[act]
        base = np.round(cc).astype(np.int64)
        base[:, 0] = np.clip(base[:, 0], half, h + half - 1)
        base[:, 1] = np.clip(base[:, 1], half, w + half - 1)
        # symmetric window: shrink the radius near the image border
        rad = np.minimum(radius, np.maximum(_border_room(cc - half, h, w), 0.0))[:, None]
        yy = base[:, :1] + idy
        xx = base[:, 1:] + idx
        ry = yy - cc[:, :1]
        rx = xx - cc[:, 1:]
        r = np.sqrt(ry * ry + rx * rx)
        taper = np.clip(rad + 0.5 - r, 0.0, 1.0)  # pixel coverage of a disc of radius rad
        vals = image[yy, xx] - background[act, None]
        wgt = taper * np.maximum(vals, 0.0)
        mass = wgt.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step_y = (wgt * ry).sum(axis=1) / mass
            step_x = (wgt * rx).sum(axis=1) / mass
        bad = ~(mass > 0) | ~np.isfinite(step_y) | ~np.isfinite(step_x)
        step_y[bad] = 0.0
        step_x[bad] = 0.0
        good[act[bad]] = False
        # the fixed-point map contracts by κ per step; extrapolate with κ estimated from the
        # ratio of successive steps (κ < 0.9 only), which cuts the iterations about threefold
        size = np.hypot(step_y, step_x)
        kappa = np.where(prev[act] > 0, size / np.maximum(prev[act], 1e-12), 0.0)
        gain = np.where((kappa > 0.2) & (kappa < 0.9), 1.0 / (1.0 - kappa), 1.0)
        gain = np.minimum(gain, 0.5 * radius / np.maximum(size, 1e-12))
        prev[act] = size
        c[act, 0] += gain * step_y
        c[act, 1] += gain * step_x
        done[act[size < tol]] = True
    return c, good & done
