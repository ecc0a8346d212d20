"""Kernel: apply a 4-D frequency response to a light field, as LFToolbox's ``LFFilt4DFFT``.

LFToolbox semantics (Normalize on, the default): colour channels are premultiplied by the
weight (a ones weight when there is none); every channel, the weight included, is zero-padded
to the filter size and filtered as ``real(ifftn(fftn(x)·H))``, then cropped; colour is divided
by the filtered weight; where that weight is ``≤ MinWeight`` (10·eps(single)) all channels are
0; everything is clamped to [0, 1] (DoClamp); the filtered weight is returned too.

How it is fast (float32 / complex64 throughout, ``scipy.fft``'s pocketfft): the input is real
and the response symmetric, so only the half spectrum ``x ≥ 0`` is transformed and stored.
The 4-D transform is split into independent pieces that ``workers`` threads take from a shared
queue (pocketfft and the Numba kernels release the GIL): per channel (1) the 2-D real FFT of
each view ``(y, x)`` — zero-padded views are never transformed, and a view is premultiplied by
its weight on the fly; (2) per band of ``y`` frequency rows the 2-D FFT over the views
``(u, v)``, the multiplication by ``H`` and the inverse, in one task; (3) the inverse 2-D real
FFT of each kept view, divided by the filtered weight, clamped and written into the output by a
Numba kernel. Each piece fits the cache, there are two barriers per channel instead of one per
FFT axis, and a thread slowed by another process simply takes fewer pieces: a plain
``rfftn(x, workers=2)`` splits every axis pass statically in two, so one busy process on one
core holds the whole transform to that core's pace. A weight that is missing or constant
needs no transform when nothing is padded: the filtered constant ``c`` is ``c·H[0, 0, 0, 0]``
(the DC gain), exactly.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.fft as sfft

from lfgraph_plugins.baselines import _kernels
from lfgraph_plugins.baselines.freq_filters import FreqFilter
from lfgraph_plugins.baselines.freq_grid import MIN_WEIGHT


def _as_filter(h) -> FreqFilter:
    if isinstance(h, FreqFilter):
        return h
    return FreqFilter.from_full(np.asarray(h))


def check_inputs(lf: np.ndarray, weight: np.ndarray | None, size: tuple[int, ...], *, finite: bool = True) -> None:
    """Raise ``ValueError`` naming the problem with a light field, its weight or filter size."""
    if lf.ndim != 5:
        raise ValueError(f"light field must be 5-D (u, v, y, x, channel), got shape {lf.shape}")
    if np.iscomplexobj(lf) or not np.issubdtype(lf.dtype, np.number):
        raise ValueError(f"light field must be real numbers, got dtype {lf.dtype}")
    if weight is not None and weight.shape != lf.shape[:4]:
        raise ValueError(f"weight shape {weight.shape} does not match the light field's views {lf.shape[:4]}")
    if any(p < n for p, n in zip(size, lf.shape[:4])):
        raise ValueError(
            f"filter size {tuple(size)} is smaller than the light field {lf.shape[:4]}; "
            "it must match or exceed it (the light field is zero-padded to it)"
        )
    for name, arr in (("light field", lf), ("weight", weight)):
        if arr is None or not finite:
            continue
        bad = _kernels.count_nonfinite(arr)
        if bad:
            raise ValueError(f"{name} holds {bad} non-finite values (NaN or inf); the FFT would spread them everywhere")


def filt4d_fft(
    lf: np.ndarray,
    h,
    *,
    weight: np.ndarray | None = None,
    normalize: bool = True,
    min_weight: float = MIN_WEIGHT,
    clamp: bool = True,
    workers: int = -1,
    check_finite: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Filter a light field with a 4-D frequency response (LFToolbox ``LFFilt4DFFT``).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)``, float32 (converted if not).
    h : FreqFilter or numpy.ndarray
        The response (from :mod:`~lfgraph_plugins.baselines.freq_filters`) or a real full
        array in FFT order; its size must be ≥ the light field's (the input is zero-padded).
    weight : numpy.ndarray, optional, keyword-only
        ``(u, v, y, x)`` confidence; ones when absent (LFToolbox appends a ones channel).
    normalize : bool, keyword-only
        LFToolbox ``Normalize``: premultiply by the weight and divide by the filtered weight.
    min_weight : float, keyword-only
        Filtered weights ``≤ min_weight`` zero every channel there (when normalising).
    clamp : bool, keyword-only
        LFToolbox ``DoClamp``: clamp all outputs to [0, 1].
    workers : int, keyword-only
        Threads taking the transform's pieces (−1: one per CPU core).
    check_finite : bool, keyword-only
        Reject NaN / inf input (one pass over the data); skip when the caller checked.

    Returns
    -------
    lf_out : numpy.ndarray
        Filtered ``(u, v, y, x, channel)`` float32.
    weight_out : numpy.ndarray or None
        Filtered weight ``(u, v, y, x)`` float32 (None when not normalising and no weight given).

    Raises
    ------
    ValueError
        Bad shapes, a filter smaller than the light field, or non-finite input.
    """
    filt = _as_filter(h)
    lf = np.asarray(lf)
    weight = None if weight is None else np.asarray(weight)
    check_inputs(lf, weight, filt.size, finite=check_finite)
    lf = np.ascontiguousarray(lf, dtype=np.float32)
    if weight is not None:
        weight = np.ascontiguousarray(weight, dtype=np.float32)
    half = np.ascontiguousarray(filt.half, dtype=np.float32)
    padded = tuple(filt.size) != lf.shape[:4]
    ny, nx = lf.shape[2:4]
    out = np.empty(lf.shape, dtype=np.float32)
    wout = np.empty(lf.shape[:4], dtype=np.float32) if normalize or weight is not None else None
    run = _Transform(filt.size, lf.shape[:4], half, _threads(workers))
    if wout is not None:  # the filtered weight first: colour is divided by it
        const = None if padded else (1.0 if weight is None else _constant(weight))
        if const is not None:
            wout.fill(half[0, 0, 0, 0] * np.float32(const))  # filtering a constant: times the DC gain, exactly
        else:
            run(lambda u, v: weight[u, v] if weight is not None else None,
                lambda u, v, filtered: np.copyto(wout[u, v], filtered[:ny, :nx]))
    premultiply = normalize and weight is not None
    none = np.zeros((1, 1), np.float32)
    for c in range(lf.shape[4]):
        def view(u, v, c=c):
            plane = lf[u, v, :, :, c]  # a strided view: pocketfft gathers its lines
            return plane * weight[u, v] if premultiply else plane

        def store(u, v, filtered, c=c):
            _kernels.store_view(filtered, wout[u, v] if normalize else none, normalize, min_weight, clamp,
                                out[u, v], c)

        run(view, store)
    if wout is not None:
        _kernels.finish_weight(wout.reshape(-1), normalize, min_weight, clamp)
    return out, wout


def _threads(workers: int) -> int:
    return max(1, os.cpu_count() or 1) if workers < 0 else max(1, int(workers))


def _constant(weight: np.ndarray | None) -> float | None:
    """The value of a weight that is the same everywhere, else None."""
    if weight is None:
        return None
    first = weight.flat[0]
    return float(first) if _kernels.all_equal(weight.reshape(-1), first) else None


class _Transform:
    """One channel's ``real(ifftn(fftn(pad(x))·H))`` on the half spectrum, as queued pieces.

    ``source(u, v)`` gives view ``(u, v)`` of the light field (``(y, x)``, any strides; ``None``
    for a ones view); ``store(u, v, filtered)`` receives its filtered ``(Y, X)`` view (the
    filter's size; crop to the light field's). The spectrum buffer is reused across channels.
    """

    def __init__(self, size, shape, half, threads):
        self.size = tuple(int(n) for n in size)
        self.shape = tuple(int(n) for n in shape)
        self.half = half
        self.threads = threads
        self.spec = np.empty(half.shape, dtype=np.complex64)
        py = self.size[2]
        self.band = max(1, -(-py // (8 * threads)))  # ≥ 8 pieces per thread for the shared queue

    def __call__(self, source, store):
        pu, pv, py, px = self.size
        nu, nv = self.shape[:2]
        spec, half = self.spec, self.half
        kept = [(u, v) for u in range(nu) for v in range(nv)]

        def forward(uv):
            u, v = uv
            plane = source(u, v)
            if plane is None:
                plane = np.ones(self.shape[2:], np.float32)
            spec[u, v] = sfft.rfft2(plane, s=(py, px), workers=1)

        def angular(y0):  # in place in the spectrum: overwrite_x lets pocketfft write into the strided view
            band = spec[:, :, y0:y0 + self.band]
            band = sfft.fft2(band, axes=(0, 1), workers=1, overwrite_x=True)
            _kernels.multiply_inplace(band, half[:, :, y0:y0 + self.band])
            band = sfft.ifft2(band, axes=(0, 1), workers=1, overwrite_x=True)
            if not np.shares_memory(band, spec):
                spec[:, :, y0:y0 + self.band] = band

        def inverse(uv):
            u, v = uv
            store(u, v, sfft.irfft2(spec[u, v], s=(py, px), workers=1, overwrite_x=True))  # spec[u, v] is spent

        if pu > nu:
            spec[nu:] = 0  # padded view rows
        if pv > nv:
            spec[:nu, nv:] = 0  # padded views of the kept rows
        _pool_map(forward, kept, self.threads)
        _pool_map(angular, range(0, py, self.band), self.threads)
        _pool_map(inverse, kept, self.threads)


def _pool_map(fn, items, threads: int) -> None:
    """``fn(item)`` for every item, on ``threads`` threads taking items from a shared queue."""
    items = list(items)
    if threads <= 1 or len(items) <= 1:
        for item in items:
            fn(item)
        return
    with ThreadPoolExecutor(max_workers=min(threads, len(items)), thread_name_prefix="filt4d") as pool:
        for _ in pool.map(fn, items):
            pass


def filt4d_reference(
    lf: np.ndarray,
    h: np.ndarray,
    *,
    weight: np.ndarray | None = None,
    normalize: bool = True,
    min_weight: float = MIN_WEIGHT,
    clamp: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The straightforward LFToolbox ``LFFilt4DFFT``: complex128 ``numpy.fft.fftn`` per channel.

    Slow and memory-hungry; it exists to check :func:`filt4d_fft` and as the benchmark
    baseline. ``h`` is the full real response (``FreqFilter.full()``). Returns float64 arrays.
    """
    h = np.asarray(h, dtype=np.float64)
    lf = np.asarray(lf, dtype=np.float64)
    check_inputs(lf, weight, h.shape)
    w = np.ones(lf.shape[:4]) if weight is None else np.asarray(weight, dtype=np.float64)
    chans = [lf[..., c] * w if normalize else lf[..., c] for c in range(lf.shape[4])]
    has_w = normalize or weight is not None
    if has_w:
        chans.append(w)
    crop = tuple(slice(0, n) for n in lf.shape[:4])
    filtered = [filter_channel_reference(x, h)[crop] for x in chans]
    wf = filtered.pop() if has_w else None
    out = np.stack(filtered, axis=-1)
    if normalize:
        invalid = wf <= min_weight
        with np.errstate(divide="ignore", invalid="ignore"):
            out = out / wf[..., None]
        out[invalid] = 0.0
        wf = np.where(invalid, 0.0, wf)
    if clamp:
        out = np.clip(out, 0.0, 1.0)
        wf = None if wf is None else np.clip(wf, 0.0, 1.0)
    return out, wf


def filter_channel_reference(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``real(ifftn(fftn(x, size(h)) · h))`` in complex128 (uncropped)."""
    spec = np.fft.fftn(np.asarray(x, dtype=np.float64), s=h.shape, axes=tuple(range(h.ndim)))
    spec *= h
    return np.fft.ifftn(spec, axes=tuple(range(h.ndim))).real
