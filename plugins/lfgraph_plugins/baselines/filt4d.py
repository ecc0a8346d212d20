"""Kernel: apply a 4-D frequency response to a light field, as LFToolbox's ``LFFilt4DFFT``.

LFToolbox semantics (Normalize on, the default): colour channels are premultiplied by the
weight (a ones weight when there is none); every channel, the weight included, is zero-padded
to the filter size and filtered as ``real(ifftn(fftn(x)·H))``, then cropped; colour is divided
by the filtered weight; where that weight is ``≤ MinWeight`` (10·eps(single)) all channels are
0; everything is clamped to [0, 1] (DoClamp); the filtered weight is returned too.

How it is fast (float32 throughout, ``scipy.fft`` with ``workers``): the input is real and the
response symmetric, so only the half spectrum ``u ≥ 0`` is transformed and stored; one channel
is transformed at a time in view-row slabs that fit the cache (rfft over x, fft over y and v,
then one pass over u), which also skips the FFTs of padded zero rows in the forward transform
and of cropped rows in the inverse; the response is multiplied in place by a parallel Numba
loop. A missing weight with no padding needs no transform at all: the filtered ones are the
constant ``H[0, 0, 0, 0]`` (the DC gain), exactly.
"""

from __future__ import annotations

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
    workers: int = 2,
    check_finite: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Filter a light field with a 4-D frequency response (LFToolbox ``LFFilt4DFFT``).

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` = LFToolbox ``(t, s, v, u, c)``, float32 (converted if not).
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
        Threads of ``scipy.fft``.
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
    nchan = lf.shape[4]
    out = np.empty(lf.shape, dtype=np.float32)
    wout = None
    if normalize or weight is not None:
        wout = np.empty(lf.shape[:4], dtype=np.float32)
    run = _Transform(filt.size, lf.shape[:4], half, workers)

    buf = np.empty(lf.shape[1:4], dtype=np.float32)

    def weight_row(t):
        if weight is None:
            buf.fill(1.0)
            return buf
        return weight[t]

    def keep_weight(t, y):
        np.copyto(wout[t], y)

    if normalize:
        if weight is None and tuple(filt.size) == lf.shape[:4]:
            wout.fill(half[0, 0, 0, 0])  # circular filtering of ones = the DC gain, exactly
        else:
            run(weight_row, keep_weight)
    src = lf
    if normalize and weight is not None:
        # premultiply into the output: channel c is read (forward pass) before it is written
        _kernels.premultiply(lf, weight, out)
        src = out
    for c in range(nchan):
        def channel_row(t, c=c):
            return src[t, ..., c]  # a strided view: pocketfft gathers its lines itself

        def store(t, y, c=c):
            _kernels.store_channel(y, wout[t] if normalize else y, normalize, min_weight, clamp, out[t], c)

        run(channel_row, store)
    if not normalize and weight is not None:
        run(weight_row, keep_weight)
    if wout is not None:
        _kernels.finish_weight(wout, normalize, min_weight, clamp)
    return out, wout


class _Transform:
    """One channel's ``real(ifftn(fftn(pad(x))·H))`` on the half spectrum, slab by slab.

    ``source(t)`` gives view row ``t`` (``(v, y, x)`` of the light field, any strides);
    ``store(t, y)`` receives the cropped filtered row. The spectrum buffer is reused.
    """

    def __init__(self, size, shape, half, workers):
        self.size = tuple(int(s) for s in size)
        self.shape = tuple(int(s) for s in shape)
        self.half = half
        self.workers = workers
        self.spec = np.empty(half.shape, dtype=np.complex64)

    def __call__(self, source, store):
        pt, ps, pv, pu = self.size
        nt, ns, nv, nu = self.shape
        w = self.workers
        spec = self.spec
        spec[nt:] = 0  # padded view rows
        for t in range(nt):  # forward: x (real), y, v per view row; padded lines are not transformed
            slab = sfft.rfft(source(t), n=pu, axis=2, workers=w)
            slab = sfft.fft(slab, n=pv, axis=1, workers=w, overwrite_x=True)
            spec[t] = sfft.fft(slab, n=ps, axis=0, workers=w, overwrite_x=True)
        spec = sfft.fft(spec, axis=0, workers=w, overwrite_x=True)  # in place
        _kernels.multiply_inplace(spec, self.half)
        spec = sfft.ifft(spec, axis=0, workers=w, overwrite_x=True)
        for t in range(nt):  # inverse: only the rows and lines that survive the crop
            slab = sfft.ifft(spec[t], axis=0, workers=w, overwrite_x=True)[:ns]
            slab = sfft.ifft(slab, axis=1, workers=w, overwrite_x=True)[:, :nv]
            y = sfft.irfft(slab, n=pu, axis=2, workers=w)
            store(t, y[:, :, :nu] if pu != nu else y)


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
