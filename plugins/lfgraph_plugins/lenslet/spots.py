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

from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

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
    with ThreadPoolExecutor(max_workers=2) as pool:  # OpenCV releases the GIL: both blurs at once
        s, s_raw = pool.map(lambda img: gaussian(img, sigma), (flat, raw))
    size = max(3, int(0.6 * pitch) | 1)
    big = max(5, int(1.2 * pitch) | 1)
    ys, xs = _local_maxima(s, size // 2)
    if ys.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0)
    c_flat = s[ys, xs] - _window_min(s, ys, xs, big // 2)
    c_raw = s_raw[ys, xs] - _window_min(s_raw, ys, xs, big // 2)
    keep = (c_flat > min_contrast * np.percentile(c_flat, 90)) & (
        c_raw > min_contrast * np.percentile(c_raw, 90)
    )
    keep &= c_flat > 0
    return np.stack([ys[keep], xs[keep]], axis=1).astype(np.int64), c_flat[keep]


def _local_maxima(s: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ys, xs)`` of the pixels equal to the maximum of their ``(2r+1)²`` window (edges replicated).

    The same pixels as ``s == scipy.ndimage.maximum_filter(s, 2r+1, mode="nearest")``, in row-major
    order; the full window is checked only where the 3×3 one already holds.
    """
    mask = np.empty(s.shape, np.bool_)
    _local_max_mask(s, r, mask)
    counts = _row_counts(mask)
    start = np.concatenate([[0], np.cumsum(counts)])
    ys, xs = np.empty(int(start[-1]), np.int64), np.empty(int(start[-1]), np.int64)
    _row_coords(mask, start, ys, xs)
    return ys, xs  # np.nonzero(mask), filled row by row in parallel


@numba.njit(parallel=True, cache=True, nogil=True)
def _row_counts(mask):
    h, w = mask.shape
    out = np.zeros(h, np.int64)
    for y in numba.prange(h):
        n = 0
        for x in range(w):
            n += mask[y, x]
        out[y] = n
    return out


@numba.njit(parallel=True, cache=True, nogil=True)
def _row_coords(mask, start, ys, xs):
    h, w = mask.shape
    for y in numba.prange(h):
        k = start[y]
        for x in range(w):
            if mask[y, x]:
                ys[k] = y
                xs[k] = x
                k += 1


@numba.njit(parallel=True, cache=True, nogil=True)
def _local_max_mask(s, r, mask):
    h, w = s.shape
    for y in numba.prange(h):
        ya, yb = max(y - 1, 0), min(y + 1, h - 1)
        for x in range(w):
            v = s[y, x]
            xa, xb = max(x - 1, 0), min(x + 1, w - 1)
            # the 4-neighbours first: in a smooth image nearly every pixel has a larger one
            is_max = not (s[y, xb] > v or s[y, xa] > v or s[yb, x] > v or s[ya, x] > v
                          or s[ya, xa] > v or s[ya, xb] > v or s[yb, xa] > v or s[yb, xb] > v)
            if is_max:
                for yy in range(y - r, y + r + 1):
                    wy = min(max(yy, 0), h - 1)
                    for xx in range(x - r, x + r + 1):
                        if s[wy, min(max(xx, 0), w - 1)] > v:
                            is_max = False
                            break
                    if not is_max:
                        break
            mask[y, x] = is_max


@numba.njit(parallel=True, cache=True, nogil=True)
def _window_min(s, ys, xs, r):
    """Minimum of the ``(2r+1)²`` window (edges replicated) at each ``(ys, xs)``:
    ``scipy.ndimage.minimum_filter(s, 2r+1, mode="nearest")[ys, xs]``."""
    h, w = s.shape
    out = np.empty(ys.shape[0], s.dtype)
    for k in numba.prange(ys.shape[0]):
        m = s[ys[k], xs[k]]
        for yy in range(max(ys[k] - r, 0), min(ys[k] + r, h - 1) + 1):
            for xx in range(max(xs[k] - r, 0), min(xs[k] + r, w - 1) + 1):
                m = min(m, s[yy, xx])
        out[k] = m
    return out


def refine_centres(
    image: np.ndarray,
    init: np.ndarray,
    *,
    radius: float,
    min_radius: float,
    max_shift: float,
    max_iter: int = 40,
    tol: float = 2e-3,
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

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(n, 2)`` refined ``(y, x)`` centres (float64) and an ``(n,)`` boolean validity mask.
    """
    init = np.asarray(init, dtype=np.float64).reshape(-1, 2)
    image = np.ascontiguousarray(image, dtype=np.float32)
    h, w = image.shape
    half = max(1, int(np.ceil(radius)) + 2)
    gy, gx = np.mgrid[-half : half + 1, -half : half + 1]
    disc = gy * gy + gx * gx <= (radius + 1.5) ** 2  # the window never reaches further
    dy, dx = gy[disc].astype(np.int64), gx[disc].astype(np.int64)
    c = init.copy()
    good = _refine_kernel(image, c, dy, dx, float(radius), int(max_iter), float(tol))
    room = _border_room(c, h, w)
    ok = good & (room >= min_radius) & (np.hypot(*(c - init).T) <= max_shift)
    return c, ok


def _border_room(c: np.ndarray, h: int, w: int) -> np.ndarray:
    """Distance from each (sub-pixel) centre to the outermost pixel centres of the image."""
    return np.minimum.reduce([c[:, 0], h - 1 - c[:, 0], c[:, 1], w - 1 - c[:, 1]])


@numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})
def _refine_kernel(image, c, dy, dx, radius, max_iter, tol):
    """Iterate every spot of ``c`` (updated in place); returns its validity.

    One spot per ``prange`` task: background = the least value inside the first window; then
    the coverage-tapered, background-subtracted centroid step, extrapolated by the contraction
    ratio of successive steps (κ in (0.2, 0.9): gain 1 / (1 − κ), capped at half a radius).
    The background's window takes the nearest edge pixel's value outside the image (edge
    replication); the centroid's never leaves the image (its radius shrinks to the room left).
    The centroid sums run row by row over the pixels of the tapered disc, vectorised (sums
    reassociated: centres agree with a sequential sum to ≈ 1e-10 px).
    """
    n = c.shape[0]
    m = dy.shape[0]
    h, w = image.shape
    good = np.ones(n, np.bool_)
    r2 = radius * radius
    for s in numba.prange(n):
        by, bx = np.int64(np.rint(c[s, 0])), np.int64(np.rint(c[s, 1]))
        background = np.float32(np.inf)
        for k in range(m):
            if dy[k] * dy[k] + dx[k] * dx[k] <= r2:
                yy = min(max(by + dy[k], 0), h - 1)
                xx = min(max(bx + dx[k], 0), w - 1)
                background = min(background, image[yy, xx])
        prev = 0.0
        done = False
        for _ in range(max_iter):
            cy, cx = c[s, 0], c[s, 1]
            room = min(min(cy, h - 1 - cy), min(cx, w - 1 - cx))
            rad = min(radius, max(room, 0.0))
            mass = 0.0
            sy = 0.0
            sx = 0.0
            reach = rad + 0.5
            reach2 = reach * reach
            # the pixels with coverage > 0, row by row (never outside the image: rad ≤ room)
            y_lo, y_hi = max(np.int64(np.ceil(cy - reach)), 0), min(np.int64(np.floor(cy + reach)), h - 1)
            for yy in range(y_lo, y_hi + 1):
                ry = yy - cy
                rem = reach2 - ry * ry
                if rem <= 0.0:
                    continue
                half_w = np.sqrt(rem)
                x_lo, x_hi = max(np.int64(np.ceil(cx - half_w)), 0), min(np.int64(np.floor(cx + half_w)), w - 1)
                ry2 = ry * ry
                row_mass = 0.0
                row_sx = 0.0
                for xx in range(x_lo, x_hi + 1):  # branch-free: vectorised
                    rx = xx - cx
                    taper = min(max(reach - np.sqrt(ry2 + rx * rx), 0.0), 1.0)
                    v = np.float64(image[yy, xx] - background)  # float32 difference, as numpy did
                    wgt = taper * max(v, 0.0)
                    row_mass += wgt
                    row_sx += wgt * rx
                mass += row_mass
                sy += row_mass * ry
                sx += row_sx
            step_y = sy / mass
            step_x = sx / mass
            if not (mass > 0) or not np.isfinite(step_y) or not np.isfinite(step_x):
                good[s] = False
                break
            size = np.hypot(step_y, step_x)
            kappa = size / max(prev, 1e-12) if prev > 0 else 0.0
            gain = 1.0 / (1.0 - kappa) if 0.2 < kappa < 0.9 else 1.0
            gain = min(gain, 0.5 * radius / max(size, 1e-12))
            prev = size
            c[s, 0] = cy + gain * step_y
            c[s, 1] = cx + gain * step_x
            if size < tol:
                done = True
                break
        good[s] = good[s] and done
    return good
