"""Kernel: one fixed resampling map applied to many images with precomputed sparse weights.

A distortion correction samples every view of a light field at the same source positions
``(map_y, map_x)``. The interpolation weights therefore depend on the map only: they are
computed once (:func:`sparse_weights`, float64 → float32) and applied to every view
(:func:`apply_weights`). The kernels are separable per output pixel: ``T`` row weights
``wy`` and ``T`` column weights ``wx`` about the source block whose top-left tap is
``(y0, x0)``, so the sample is ``Σ_i wy[i] · Σ_j wx[j] · image[y0 + i, x0 + j]`` with indices
clamped to the image (replicated borders, as ``cv2.BORDER_REPLICATE``).

Unlike ``cv2.remap``, which rounds every source position to 1/32 pixel, the weights are those of
the exact position. Kernels (:data:`KERNELS`):

* ``linear`` (``T = 2``): bilinear;
* ``catmull-rom`` (``T = 4``): Keys' cubic convolution with ``a = −1/2``, the cubic that
  reproduces quadratics (third-order accurate);
* ``cubic`` (``T = 4``): Keys with ``a = −3/4``, ``cv2.INTER_CUBIC``'s kernel;
* ``lanczos`` (``T = 8``): Lanczos-4 normalised to unit sum, ``cv2.INTER_LANCZOS4``'s kernel.

Work distribution: output rows are cut into bands, one task each, that threads take from a
shared queue (:func:`lfgraph_plugins.threads.map_threaded`); a task applies its band's weights
(a few tens of kB, kept in cache) to every image, so the weights are read from memory once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from lfgraph_plugins.threads import kernel_threads, map_threaded

#: Kernel name → taps per axis.
KERNELS = {"linear": 2, "catmull-rom": 4, "cubic": 4, "lanczos": 8}
#: Output rows per parallel task.
BAND_ROWS = 4


@dataclass(frozen=True)
class SparseWeights:
    """Per-output-pixel interpolation weights of one map (see the module docstring).

    ``y0``, ``x0``: ``(ny, nx)`` int32 top-left tap; ``wy``, ``wx``: ``(ny, nx, taps)`` float32;
    ``source_shape``: the ``(ny, nx)`` of the images the map samples.
    """

    y0: np.ndarray
    x0: np.ndarray
    wy: np.ndarray
    wx: np.ndarray
    source_shape: tuple[int, int]

    @property
    def taps(self) -> int:
        """Taps per axis."""
        return int(self.wy.shape[-1])


def kernel_weights(frac: np.ndarray, kernel: str) -> np.ndarray:
    """Weights ``(…, T)`` of the taps at offsets ``1 − T/2 … T/2`` from ``floor(position)`` for
    the fractional parts ``frac`` ∈ [0, 1) (float64)."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown resampling kernel {kernel!r} (choose from {sorted(KERNELS)})")
    taps = KERNELS[kernel]
    offsets = np.arange(1 - taps // 2, taps // 2 + 1, dtype=np.float64)
    d = frac[..., None] - offsets  # distance from each tap (positive: tap left of the position)
    if kernel == "linear":
        return np.maximum(0.0, 1.0 - np.abs(d))
    if kernel == "lanczos":
        x = np.pi * d
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(np.abs(d) < 1e-12, 1.0, 4.0 * np.sin(x) * np.sin(x / 4.0) / (x * x))
        return w / w.sum(axis=-1, keepdims=True)
    a = -0.5 if kernel == "catmull-rom" else -0.75
    t = np.abs(d)
    near = ((a + 2.0) * t - (a + 3.0)) * t * t + 1.0
    far = ((a * t - 5.0 * a) * t + 8.0 * a) * t - 4.0 * a
    return np.where(t <= 1.0, near, np.where(t < 2.0, far, 0.0))


def sparse_weights(map_y: np.ndarray, map_x: np.ndarray, source_shape: tuple[int, int], *,
                   kernel: str = "catmull-rom") -> SparseWeights:
    """Precompute the weights with which ``kernel`` samples a ``source_shape`` image at
    ``(map_y, map_x)`` (float64 positions, pixel ``(i, j)`` centred at ``(i, j)``)."""
    map_y = np.asarray(map_y, np.float64)
    map_x = np.asarray(map_x, np.float64)
    if map_y.shape != map_x.shape or map_y.ndim != 2:
        raise ValueError(f"map_y {map_y.shape} and map_x {map_x.shape} must be one 2-D shape")
    if not (np.all(np.isfinite(map_y)) and np.all(np.isfinite(map_x))):
        raise ValueError("the resampling map holds non-finite positions")
    taps = KERNELS.get(kernel)
    wy = kernel_weights(map_y - np.floor(map_y), kernel)  # validates the name
    wx = kernel_weights(map_x - np.floor(map_x), kernel)
    ny, nx = source_shape
    # A block starting above 1 − T (or below the last row) clamps every tap to the first (last)
    # row, as does the block starting there: the clip keeps the result and bounds every tile's
    # gathered source block to the image plus T pixels (likewise for columns).
    y0 = np.clip(np.floor(map_y) + (1 - taps // 2), 1 - taps, ny - 1).astype(np.int32)
    x0 = np.clip(np.floor(map_x) + (1 - taps // 2), 1 - taps, nx - 1).astype(np.int32)
    return SparseWeights(y0, x0, wy.astype(np.float32), wx.astype(np.float32), (int(ny), int(nx)))


@numba.njit(cache=True, nogil=True)
def _row_runs(y0, x0, y, runs):
    """Split output row ``y`` into runs of constant top tap ``y0`` and column offset ``x0 − x``:
    ``runs[r] = (x_start, x_stop, y0, x0 − x)``; return the count."""
    nx = y0.shape[1]
    count = 0
    start = 0
    for x in range(1, nx + 1):
        if x == nx or y0[y, x] != y0[y, start] or x0[y, x] - x != x0[y, start] - start:
            runs[count, 0] = start
            runs[count, 1] = x
            runs[count, 2] = y0[y, start]
            runs[count, 3] = x0[y, start] - start
            count += 1
            start = x
    return count


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _run_interior(img, wxe, wye, run, nc, tmp, orow):
    """One run whose taps all fall inside the image: ``orow = Σ_i wye_i · Σ_j wxe_j · row_i[· + (dx + j)·C]``
    over the contiguous floats of the run (SIMD)."""
    qa, qb, dx = run[0] * nc, run[1] * nc, run[3]
    n = qb - qa
    taps = wxe.shape[0]
    sy = img.shape[0]
    dst = orow[qa:qb]  # slices and loops from 0: numba's indices are then provably non-negative (SIMD)
    acc = tmp[:n]
    for q in range(n):
        dst[q] = 0.0
    for i in range(taps):
        srow = img[min(max(run[2] + i, 0), sy - 1)]
        for q in range(n):
            acc[q] = 0.0
        for j in range(taps):
            off = qa + (dx + j) * nc
            src = srow[off : off + n]
            wj = wxe[j, qa:qb]
            for q in range(n):
                acc[q] += wj[q] * src[q]
        wi = wye[i, qa:qb]
        for q in range(n):
            dst[q] += wi[q] * acc[q]


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _run_clamped(img, wxe, wye, run, nc, orow):
    """One run with taps left or right of the image (columns clamped, pixel by pixel)."""
    taps = wxe.shape[0]
    sy, sx = img.shape[0], img.shape[1] // nc
    for x in range(run[0], run[1]):
        for c in range(nc):
            q = x * nc + c
            s = np.float32(0.0)
            for i in range(taps):
                srow = img[min(max(run[2] + i, 0), sy - 1)]
                t = np.float32(0.0)
                for j in range(taps):
                    xx = min(max(x + run[3] + j, 0), sx - 1)
                    t += wxe[j, q] * srow[xx * nc + c]
                s += wye[i, q] * t
            orow[q] = s


@numba.njit(cache=True, nogil=True)
def _apply_rows(src, wts, rows, nc, out):
    """Output rows ``rows = (ya, yb)`` of every image. Per row the weights are expanded to one per
    output float (``x·C + c``) once and used for all images; ``src``: ``(n, sy, sx·C)``,
    ``out``: ``(n, ny, nx·C)``."""
    y0, x0, wy, wx = wts
    ya, yb = rows
    nimg, sy, sl = src.shape
    nl = out.shape[2]
    nx = nl // nc
    taps = wy.shape[2]
    band = yb - ya
    wxe = np.empty((band, taps, nl), np.float32)
    wye = np.empty((band, taps, nl), np.float32)
    runs = np.empty((band, nx, 4), np.int64)
    nruns = np.empty(band, np.int64)
    for b in range(band):
        for x in range(nx):
            for t in range(taps):
                for c in range(nc):
                    wxe[b, t, x * nc + c] = wx[ya + b, x, t]
                    wye[b, t, x * nc + c] = wy[ya + b, x, t]
        nruns[b] = _row_runs(y0, x0, ya + b, runs[b])
    tmp = np.empty(nl, np.float32)
    sx = sl // nc
    for n in range(nimg):
        img = src[n]
        for b in range(band):
            orow = out[n, ya + b]
            for r in range(nruns[b]):
                run = runs[b, r]
                if run[0] + run[3] >= 0 and run[1] - 1 + run[3] + taps - 1 <= sx - 1:
                    _run_interior(img, wxe[b], wye[b], run, nc, tmp, orow)
                else:
                    _run_clamped(img, wxe[b], wye[b], run, nc, orow)


def apply_weights(images: np.ndarray, weights: SparseWeights, *, out: np.ndarray | None = None,
                  band_rows: int = BAND_ROWS) -> np.ndarray:
    """Resample every image of ``images`` (``(n, y, x, channel)`` float32) with ``weights``.

    Parameters
    ----------
    images : numpy.ndarray
        ``(n, sy, sx, channel)`` images of the weights' ``source_shape`` (C-contiguous float32;
        converted when not).
    weights : SparseWeights
        From :func:`sparse_weights`.
    out : numpy.ndarray, keyword-only, optional
        ``(n, ny, nx, channel)`` float32 C-contiguous result array (allocated when ``None``).
    band_rows : int, keyword-only
        Output rows per parallel task.

    Returns
    -------
    numpy.ndarray
        ``(n, ny, nx, channel)`` float32.
    """
    src = np.ascontiguousarray(images, dtype=np.float32)
    if src.ndim != 4 or src.shape[1:3] != weights.source_shape:
        raise ValueError(f"images of shape {src.shape} do not match the map's source shape {weights.source_shape} "
                         "(expected (n, y, x, channel))")
    ny, nx = weights.y0.shape
    shape = (src.shape[0], ny, nx, src.shape[3])
    if out is None:
        out = np.empty(shape, np.float32)
    elif out.shape != shape or out.dtype != np.float32 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float32 array of shape {shape}")
    wts = (weights.y0, weights.x0, weights.wy, weights.wx)
    nc = src.shape[3]
    flat_src = src.reshape(src.shape[0], src.shape[1], -1)
    flat_out = out.reshape(out.shape[0], ny, -1)
    tasks = [(r, min(ny, r + band_rows)) for r in range(0, ny, max(1, int(band_rows)))]
    if kernel_threads() <= 1:
        for rows in tasks:
            _apply_rows(flat_src, wts, rows, nc, flat_out)
    else:
        map_threaded(lambda rows: _apply_rows(flat_src, wts, rows, nc, flat_out), tasks, name="resample")
    return out
