"""Kernel: shift-and-sum refocusing and focal stacks (bilinear, replicated borders).

Definition (:mod:`lfgraph.model`): the image refocused at α is the weighted mean over views of
view ``(u, v)`` sampled at ``(y + α·u, x + α·v)`` with bilinear interpolation and clamped
(replicated) borders. That is what ``cv2.warpAffine(view, [[1, 0, -α·v], [0, 1, -α·u]],
INTER_LINEAR, BORDER_REPLICATE)`` computes (OpenCV's forward matrix maps source to destination,
so ``dst(x, y) = src(x + α·v, y + α·u)``); OpenCV 5.1 (installed) agrees to ~1e-7, while
OpenCV < 4.11 rounds sample positions to 1/32 pixel. With weights ``w`` the result is
``Σ shift(w·L) / Σ shift(w)``, 0 where ``Σ shift(w) < 1e-6``.

Implementation. The bilinear shift is separable with replicated borders: the x-shift of a view
depends only on ``v`` and the y-shift only on ``u``. For a view row ``u`` and a source image row
``r`` the kernel forms ``H[r] = Σ_v xshift_{α·v}(L[u, v, r])`` and adds it, with the two
y-tap weights of ``α·u``, to the output rows whose taps fall on ``r``. Output rows are processed
in tiles, one task each, that a thread pool takes from a shared queue (numba ``nogil`` code:
the threads run in parallel; a thread slowed by another process's load takes fewer tiles, where
a static split would wait for it; and a serial kernel compiles several times faster than a
``prange`` one); inside a tile the loop order is view row → source row
→ α, so the ``V`` source rows (``V·X·C`` floats, ~100 kB) are read from memory once per tile and
reused from cache for every α. The only extra memory is the output and per-task row buffers.
"""

from __future__ import annotations

import numba
import numpy as np

from lfgraph_plugins.threads import kernel_threads, map_threaded

WEIGHT_EPS = 1e-6
#: Output rows per parallel task (tuned on 13×13×434×625×3; 8–24 are within a few per cent).
TILE_ROWS = 16


@numba.njit(cache=True, fastmath={"contract"})
def _xshift_acc(row, acc, fx, w0, w1, nx, nc):
    """``acc += w0·row[x + fx] + w1·row[x + fx + 1]`` per column (flattened ``x·nc + c``), clamped.

    Columns ``x < lo`` sample left of the image (both taps clamp to column 0) and ``x ≥ hi``
    right of it (both clamp to ``nx − 1``): they add the edge pixel; ``lo ≤ x < hi`` is the
    contiguous, vectorised interior.
    """
    lo = min(max(0, -fx), nx)
    hi = max(min(nx, nx - 1 - fx), lo)
    if hi > lo:
        n = (hi - lo) * nc
        s = (lo + fx) * nc
        dst = acc[lo * nc : hi * nc]
        src0 = row[s : s + n]
        src1 = row[s + nc : s + nc + n]
        for i in range(n):
            dst[i] += w0 * src0[i] + w1 * src1[i]
    wsum = w0 + w1
    last = (nx - 1) * nc
    for c in range(nc):
        left = wsum * row[c]
        right = wsum * row[last + c]
        for x in range(lo):
            acc[x * nc + c] += left
        for x in range(hi, nx):
            acc[x * nc + c] += right


@numba.njit(cache=True, fastmath={"contract"})
def _row_weight(y, r, fy, wy0, wy1, ny):
    """Weight with which source row ``r`` enters output row ``y`` for a y-shift ``fy + wy1``."""
    y0 = min(max(y + fy, 0), ny - 1)
    y1 = min(max(y + fy + 1, 0), ny - 1)
    w = np.float32(0.0)
    if y0 == r:
        w += wy0
    if y1 == r:
        w += wy1
    return w


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _shift_sum(lf, wt, fy, wy, fx, wx, tile, nc, out, wsum, t_first, t_stop):
    """Accumulate ``Σ shift(w·L)`` into ``out`` and ``Σ shift(w)`` into ``wsum`` for the output-row
    tiles ``t_first ≤ t < t_stop`` (tiles write disjoint rows: threads may run disjoint ranges).

    ``lf``: (U, V, Y, X·C) float32; ``wt``: (U, V, Y, X) float32 or a (0, 0, 0, 0) array for
    unit weights; ``fy``/``wy``: (A, U) integer part and fraction of α·u; ``fx``/``wx``: (A, V)
    for α·v; ``out``: (A, Y, X·C) and ``wsum``: (A, Y, X), both zeroed.
    """
    nu, nv, ny, nl = lf.shape
    nx = nl // nc
    na = fy.shape[0]
    weighted = wt.shape[0] > 0
    for t in range(t_first, t_stop):
        ya = t * tile
        yb = min(ny, ya + tile)
        h = np.empty(nl, np.float32)
        hw = np.empty(nx, np.float32)
        wl = np.empty((nv, nl), np.float32)
        for u in range(nu):
            rlo = ny
            rhi = -1
            for a in range(na):
                rlo = min(rlo, min(max(ya + fy[a, u], 0), ny - 1))
                rhi = max(rhi, min(max(yb + fy[a, u], 0), ny - 1))
            for r in range(rlo, rhi + 1):
                if weighted:
                    for v in range(nv):
                        for x in range(nx):
                            w = wt[u, v, r, x]
                            for c in range(nc):
                                wl[v, x * nc + c] = w * lf[u, v, r, x * nc + c]
                for a in range(na):
                    wy1 = wy[a, u]
                    wy0 = np.float32(1.0) - wy1
                    used = False
                    for y in range(ya, yb):
                        if _row_weight(y, r, fy[a, u], wy0, wy1, ny) != 0:
                            used = True
                            break
                    if not used:
                        continue
                    h[:] = 0
                    if weighted:
                        hw[:] = 0
                    for v in range(nv):
                        wx1 = wx[a, v]
                        wx0 = np.float32(1.0) - wx1
                        if weighted:
                            _xshift_acc(wl[v], h, fx[a, v], wx0, wx1, nx, nc)
                            _xshift_acc(wt[u, v, r], hw, fx[a, v], wx0, wx1, nx, 1)
                        else:
                            _xshift_acc(lf[u, v, r], h, fx[a, v], wx0, wx1, nx, nc)
                    for y in range(ya, yb):
                        g = _row_weight(y, r, fy[a, u], wy0, wy1, ny)
                        if g == 0:
                            continue
                        orow = out[a, y]
                        for i in range(nl):
                            orow[i] += g * h[i]
                        if weighted:
                            wrow = wsum[a, y]
                            for x in range(nx):
                                wrow[x] += g * hw[x]


@numba.njit(cache=True, nogil=True)
def _normalise(out, wsum, nc, eps):
    """``out /= wsum`` per pixel, 0 where ``wsum < eps``."""
    na, ny, nl = out.shape
    nx = nl // nc
    for k in range(na * ny):
        a = k // ny
        y = k % ny
        for x in range(nx):
            s = wsum[a, y, x]
            inv = np.float32(1.0) / s if s >= eps else np.float32(0.0)
            for c in range(nc):
                out[a, y, x * nc + c] *= inv


def count_nonfinite(array: np.ndarray) -> int:
    """Return how many entries of a float array are NaN or infinite (temporaries of one slice
    along the first axis at a time, no compiled kernel)."""
    array = np.asarray(array)
    if array.ndim == 0 or array.dtype.kind not in "fc":
        return 0 if array.dtype.kind not in "fc" else int(not np.isfinite(array))
    rows = array.reshape(array.shape[0] if array.ndim > 1 else 1, -1)
    return int(sum(int(np.count_nonzero(~np.isfinite(row))) for row in rows))


def _run_tiles(args: tuple, ny: int, tile: int) -> None:
    """Run :func:`_shift_sum` over all tiles, one task per tile from a shared queue, so a thread
    slowed by another process's load simply takes fewer tiles (no static split)."""
    ntiles = (ny + tile - 1) // tile
    if kernel_threads() <= 1:
        _shift_sum(*args, 0, ntiles)
        return
    map_threaded(lambda t: _shift_sum(*args, t, t + 1), range(ntiles), name="shift-sum")


def _split(shift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer floor and float32 fraction of sample offsets (computed in float64)."""
    f = np.floor(shift)
    return f.astype(np.int64), (shift - f).astype(np.float32)


def focal_stack(
    lf: np.ndarray,
    *,
    alphas,
    u,
    v,
    weight: np.ndarray | None = None,
    tile_rows: int = TILE_ROWS,
) -> tuple[np.ndarray, np.ndarray]:
    """Refocus a light field at several α by bilinear shift-and-sum.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field (converted to C-contiguous float32; a copy only
        when it is not already).
    alphas : array_like of float, keyword-only
        Refocus parameters α (pixels per unit view offset, :mod:`lfgraph.model`).
    u, v : array_like of float, keyword-only
        View-offset coordinates of the ``u`` and ``v`` axes (lengths ``lf.shape[0]`` and
        ``lf.shape[1]``).
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` sample confidences; ``None`` weighs every sample 1.
    tile_rows : int, keyword-only
        Output rows per parallel task.

    Returns
    -------
    stack : numpy.ndarray
        ``(alpha, y, x, channel)`` float32: ``Σ shift(w·L) / Σ shift(w)``, 0 where the weight
        sum is below ``1e-6``.
    weight_sum : numpy.ndarray
        ``(alpha, y, x)`` float32 ``Σ shift(w)`` (the number of views when unweighted).

    Raises
    ------
    ValueError
        On shape mismatches, non-finite α or view offsets.
    """
    lf = np.asarray(lf)
    if lf.ndim != 5:
        raise ValueError(f"light field must be 5-D (u, v, y, x, channel), got shape {lf.shape}")
    nu, nv, ny, nx, nc = lf.shape
    if min(lf.shape) < 1:
        raise ValueError(f"light field has an empty axis: shape {lf.shape}")
    alphas = np.atleast_1d(np.asarray(alphas, dtype=np.float64))
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    if alphas.ndim != 1 or alphas.size == 0:
        raise ValueError(f"alphas must be a non-empty 1-D list, got shape {alphas.shape}")
    if u.size != nu or v.size != nv:
        raise ValueError(f"{u.size} u and {v.size} v offsets for a light field of {nu}×{nv} views")
    for name, arr in (("alphas", alphas), ("u", u), ("v", v)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} holds non-finite values")
    if tile_rows < 1:
        raise ValueError(f"tile_rows must be ≥ 1, got {tile_rows}")
    lf4 = np.ascontiguousarray(lf, dtype=np.float32).reshape(nu, nv, ny, nx * nc)
    if weight is None:
        wt = np.zeros((0, 0, 0, 0), np.float32)
    else:
        wt = np.ascontiguousarray(weight, dtype=np.float32)
        if wt.shape != (nu, nv, ny, nx):
            raise ValueError(f"weight shape {wt.shape} does not match the views {(nu, nv, ny, nx)}")
    fy, wy = _split(alphas[:, None] * u[None, :])
    fx, wx = _split(alphas[:, None] * v[None, :])
    na = alphas.size
    out = np.zeros((na, ny, nx * nc), np.float32)
    if weight is None:
        _run_tiles((lf4, wt, fy, wy, fx, wx, int(tile_rows), nc, out, np.zeros((na, 1, 1), np.float32)),
                   ny, int(tile_rows))
        out *= np.float32(1.0 / (nu * nv))
        wsum = np.full((na, ny, nx), np.float32(nu * nv))
    else:
        wsum = np.zeros((na, ny, nx), np.float32)
        _run_tiles((lf4, wt, fy, wy, fx, wx, int(tile_rows), nc, out, wsum), ny, int(tile_rows))
        _normalise(out, wsum, nc, np.float32(WEIGHT_EPS))
    return out.reshape(na, ny, nx, nc), wsum


def refocus(
    lf: np.ndarray,
    *,
    alpha: float,
    u,
    v,
    weight: np.ndarray | None = None,
) -> np.ndarray:
    """Refocus a light field at one α (see :func:`focal_stack`).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field.
    alpha : float, keyword-only
        Refocus parameter (pixels per unit view offset).
    u, v : array_like of float, keyword-only
        View-offset coordinates.
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` sample confidences.

    Returns
    -------
    numpy.ndarray
        ``(y, x, channel)`` float32 refocused image.
    """
    stack, _ = focal_stack(lf, alphas=[float(alpha)], u=u, v=v, weight=weight)
    return stack[0]
