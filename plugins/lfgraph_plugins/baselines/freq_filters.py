"""Kernel: Dansereau's 4-D planar and hyperfan frequency-domain filters, as LFToolbox builds them.

Same responses as LFToolbox's ``LFBuild4DFreqPlane`` and ``LFBuild4DFreqHyperfan`` (with
``LFBuild4DFreqHypercone``, ``LFBuild4DFreqDualFan``, ``LFBuild2DFreqFan`` and the
``LFHelperBuild4DFreq`` / ``LFHelperBuild2DFreq`` machinery) for the same ``LFSize``, slopes, BW
and options, in the same (``ifftshift``-ed, FFT) index order ``(t, s, v, u)`` = lfgraph
``(u, v, y, x)``. The filters are real and symmetric under the index reflection over all four
dims, so only the half spectrum ``u = 0 … N_u//2`` is built and stored (:class:`FreqFilter`);
:meth:`FreqFilter.full` restores LFToolbox's full array.

How the work is cut down: the planar distance is a sum of a (t, v) and an (s, u) term, and the
symmetrising group and alias tiles act on the two pairs independently, so the planar filter is
the rolloff of the sum of two small 2-D tables; the hyperfan is a hypercone (evaluated point
by point in a Numba kernel, fused with the rolloff) times the two 2-D fans of its dual fan.
See :mod:`lfgraph_plugins.baselines.freq_grid` for the grid conventions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lfgraph_plugins.baselines import _kernels
from lfgraph_plugins.baselines.freq_grid import (
    PRECISIONS,
    Axis,
    check_rolloff,
    check_size,
    check_vector4,
    make_axis,
    pair_min_dist,
)
from lfgraph_plugins.baselines.freq_grid import rolloff as apply_rolloff

SLOPE_METHODS = ("skew", "rotate")
HYPERCONE_METHODS = ("rotated", "direct")
HYPERFAN_METHODS = ("direct", "sweep")


def _reverse(n: int) -> np.ndarray:
    return (-np.arange(n)) % n


@dataclass(frozen=True, eq=False)
class FreqFilter:
    """A real, symmetric 4-D frequency response stored on its half spectrum.

    Attributes
    ----------
    size : tuple of int
        Full filter size ``(t, s, v, u)``; a light field is zero-padded to it before filtering.
    half : numpy.ndarray
        ``H[:, :, :, 0 : size[3]//2 + 1]`` in FFT index order.
    """

    size: tuple[int, int, int, int]
    half: np.ndarray

    def full(self) -> np.ndarray:
        """Return the full ``size`` response (LFToolbox's ``H``), using ``H = H∘R_all``."""
        nt, ns, nv, nu = self.size
        nh = nu // 2 + 1
        out = np.empty(self.size, dtype=self.half.dtype)
        out[..., :nh] = self.half
        if nu > nh:
            idx = np.ix_(_reverse(nt), _reverse(ns), _reverse(nv), nu - np.arange(nh, nu))
            out[..., nh:] = self.half[idx]
        return out

    @classmethod
    def from_full(cls, h: np.ndarray) -> "FreqFilter":
        """Wrap a full real response; a non-symmetric one is replaced by ``(H + H∘R_all)/2``.

        For a real input ``x``, ``real(ifftn(fftn(x)·H))`` only sees that symmetric part, so
        filtering with the result is the same.
        """
        h = np.asarray(h)
        if h.ndim != 4 or np.iscomplexobj(h):
            raise ValueError(f"a frequency response must be a real 4-D array, got {h.dtype} of shape {h.shape}")
        nt, ns, nv, nu = h.shape
        nh = nu // 2 + 1
        mirror = h[np.ix_(_reverse(nt), _reverse(ns), _reverse(nv), _reverse(nu)[:nh])]
        half = h[..., :nh]
        if not np.array_equal(half, mirror):
            half = (half + mirror) / 2
        return cls(size=tuple(int(s) for s in h.shape), half=np.ascontiguousarray(half))


@dataclass(frozen=True)
class _Options:
    rolloff: str
    order: float
    precision: str
    aspect: tuple[float, float, float, float]
    extent: tuple[float, float, float, float]
    window: bool
    include_aliased: bool

    def axis(self, size: tuple[int, ...], d: int) -> Axis:
        count = size[3] // 2 + 1 if d == 3 else None
        return make_axis(size[d], aspect=self.aspect[d], extent=self.extent[d], window=self.window,
                         include_aliased=self.include_aliased, precision=self.precision, count=count)

    def kernel_rolloff(self, bw: float) -> tuple[int, np.ndarray]:
        kind = _kernels.GAUSSIAN if self.rolloff == "gaussian" else _kernels.BUTTER
        consts = _kernels.rolloff_constants(PRECISIONS[self.precision], gauss_c=bw**2 / math.log(math.sqrt(2.0)),
                                            bw=float(bw), order=self.order)
        return kind, consts


def _options(bw, rolloff_kind, order, precision, aspect4d, extent4d, window, include_aliased) -> _Options:
    check_rolloff(bw=bw, kind=rolloff_kind, order=order)
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected 'single' or 'double'")
    return _Options(rolloff_kind, float(order), precision, check_vector4(aspect4d, name="aspect4d"),
                    check_vector4(extent4d, name="extent4d"), bool(window), bool(include_aliased))


def _check_slope(value, name: str) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _plane_dist(slope: float, method: str, dtype):
    if method == "skew":
        m = dtype(slope)
        return lambda pa, px: (pa + m * px) ** 2
    angle = -math.atan2(slope, 1.0)
    c, s = dtype(math.cos(angle)), dtype(math.sin(angle))
    return lambda pa, px: (c * pa - s * px) ** 2


def build_plane(
    size,
    slope: float,
    bw: float,
    *,
    slope_method: str = "skew",
    rolloff: str = "gaussian",
    order: float = 3.0,
    aspect4d=1.0,
    extent4d=1.0,
    window: bool = False,
    include_aliased: bool = False,
    precision: str = "single",
) -> FreqFilter:
    """Build LFToolbox's 4-D planar passband ``LFBuild4DFreqPlane(size, slope, bw, options)``.

    Parameters
    ----------
    size : sequence of 4 int
        Filter size ``(t, s, v, u)`` = lfgraph ``(u, v, y, x)``, ≥ the light field's (padding).
    slope : float
        Passband ``(ω_t + m ω_v) = (ω_s + m ω_u) = 0`` per view step; use
        :func:`~lfgraph_plugins.baselines.alpha.slope_from_alpha` to focus at lfgraph's α.
    bw : float
        3 dB bandwidth (> 0): the response is 1/√2 at distance BW from the plane.
    slope_method : {"skew", "rotate"}, keyword-only
        ``Dist = (ω_t + m ω_v)² + (ω_s + m ω_u)²`` or the rotated (perpendicular) distance.
    rolloff, order, aspect4d, extent4d, window, include_aliased, precision : keyword-only
        LFToolbox's ``Rolloff`` ('gaussian' | 'butter'), ``Order`` (3), ``Aspect4D``,
        ``Extent4D``, ``Window``, ``IncludeAliased`` and ``Precision`` ('single') options.

    Returns
    -------
    FreqFilter
    """
    size = check_size(size)
    slope = _check_slope(slope, "slope")
    if slope_method not in SLOPE_METHODS:
        raise ValueError(f"unknown slope_method {slope_method!r}; expected one of {SLOPE_METHODS}")
    opt = _options(bw, rolloff, order, precision, aspect4d, extent4d, window, include_aliased)
    dtype = PRECISIONS[precision]
    axes = [opt.axis(size, d) for d in range(4)]
    dist = _plane_dist(slope, slope_method, dtype)
    etv = pair_min_dist(dist, axes[0], axes[2])
    esu = pair_min_dist(dist, axes[1], axes[3])
    half = np.empty(size[:3] + (axes[3].cand.shape[2],), dtype=dtype)
    _kernels.plane_half(etv, esu, *opt.kernel_rolloff(bw), half)
    return FreqFilter(size=size, half=half)


def build_2d_fan(
    size2,
    slope1: float,
    slope2: float,
    bw: float,
    *,
    rolloff: str = "gaussian",
    order: float = 3.0,
    aspect2d=1.0,
    extent2d=1.0,
    window: bool = False,
    include_aliased: bool = False,
    precision: str = "single",
    count: int | None = None,
) -> np.ndarray:
    """Build LFToolbox's 2-D fan ``LFBuild2DFreqFan(size2, slope1, slope2, bw, options)``.

    The first dimension is angular (ω_a), the second spatial (ω_x); the passband holds the
    lines ``ω_a + m ω_x = 0`` for ``slope1 ≤ m ≤ slope2``. ``count`` keeps spatial FFT indices
    ``0 … count−1`` only. Returns the symmetrised response in FFT order.
    """
    size2 = tuple(int(s) for s in size2)
    m1, m2 = _check_slope(slope1, "slope1"), _check_slope(slope2, "slope2")
    if m1 > m2:
        raise ValueError(f"fan slopes must be in order slope1 ≤ slope2, got {m1:g} > {m2:g}")
    vec = lambda v: (v, v) if np.ndim(v) == 0 else tuple(v)  # noqa: E731
    aspect, extent = vec(aspect2d), vec(extent2d)
    opt = _options(bw, rolloff, order, precision, aspect + aspect, extent + extent, window, include_aliased)
    dtype = PRECISIONS[precision]
    axes = [make_axis(size2[d], aspect=aspect[d], extent=extent[d], window=opt.window,
                      include_aliased=opt.include_aliased, precision=precision,
                      count=count if d == 1 else None) for d in range(2)]
    a1, a2 = dtype(m1), dtype(m2)

    def dist(pa, px):
        sign = np.where(px < 0, dtype(-1), dtype(1))
        d1 = np.maximum(dtype(0), sign * (pa + a1 * px))
        d2 = np.maximum(dtype(0), -sign * (pa + a2 * px))
        return np.maximum(d1, d2) ** 2

    return apply_rolloff(pair_min_dist(dist, axes[0], axes[1]), bw=bw, kind=opt.rolloff, order=opt.order)


def _dual_fan_tables(size, m1, m2, bw, opt: _Options) -> tuple[np.ndarray, np.ndarray]:
    kw = dict(rolloff=opt.rolloff, order=opt.order, window=opt.window,
              include_aliased=opt.include_aliased, precision=opt.precision)
    hsu = build_2d_fan((size[1], size[3]), m1, m2, bw, aspect2d=(opt.aspect[1], opt.aspect[3]),
                       extent2d=(opt.extent[1], opt.extent[3]), count=size[3] // 2 + 1, **kw)
    htv = build_2d_fan((size[0], size[2]), m1, m2, bw, aspect2d=(opt.aspect[0], opt.aspect[2]),
                       extent2d=(opt.extent[0], opt.extent[2]), **kw)
    return htv, hsu


def _cone_times(size, bw, opt: _Options, method: str, htv: np.ndarray, hsu: np.ndarray) -> FreqFilter:
    if method not in HYPERCONE_METHODS:
        raise ValueError(f"unknown hypercone_method {method!r}; expected one of {HYPERCONE_METHODS}")
    dtype = PRECISIONS[opt.precision]
    axes = [opt.axis(size, d) for d in range(4)]
    half = np.empty(size[:3] + (axes[3].cand.shape[2],), dtype=dtype)
    args = []
    for ax in axes:
        args += [ax.cand, ax.extra]
    args += [ax.nyquist for ax in axes]
    _kernels.cone_half(*args, opt.include_aliased, method == "direct", *opt.kernel_rolloff(bw),
                       htv.astype(dtype, copy=False), hsu.astype(dtype, copy=False), half)
    return FreqFilter(size=size, half=half)


def build_hypercone(size, bw: float, *, hypercone_method: str = "rotated", rolloff: str = "gaussian",
                    order: float = 3.0, aspect4d=1.0, extent4d=1.0, window: bool = False,
                    include_aliased: bool = False, precision: str = "single") -> FreqFilter:
    """Build LFToolbox's 4-D hypercone ``LFBuild4DFreqHypercone(size, bw, options)``.

    ``'rotated'`` (default): with ``Q = R·P``, R = (1/√2)[1 0 0 1; 0 1 1 0; 0 1 −1 0; 1 0 0 −1],
    ``Dist = (√(Q1² + Q3²) − √(Q2² + Q4²))² / 2``; ``'direct'``: ``4 (ω_t ω_u − ω_s ω_v)²``.
    """
    size = check_size(size)
    opt = _options(bw, rolloff, order, precision, aspect4d, extent4d, window, include_aliased)
    ones_tv = np.ones((size[0], size[2]), dtype=PRECISIONS[precision])
    ones_su = np.ones((size[1], size[3] // 2 + 1), dtype=PRECISIONS[precision])
    return _cone_times(size, bw, opt, hypercone_method, ones_tv, ones_su)


def build_hyperfan(
    size,
    slope1: float,
    slope2: float,
    bw: float,
    *,
    hypercone_bw: float | None = None,
    hypercone_method: str = "rotated",
    hyperfan_method: str = "direct",
    sweep_steps: int = 5,
    slope_method: str = "skew",
    rolloff: str = "gaussian",
    order: float = 3.0,
    aspect4d=1.0,
    extent4d=1.0,
    window: bool = False,
    include_aliased: bool = False,
    precision: str = "single",
) -> FreqFilter:
    """Build LFToolbox's 4-D hyperfan ``LFBuild4DFreqHyperfan(size, slope1, slope2, bw, options)``.

    Parameters
    ----------
    size : sequence of 4 int
        Filter size ``(t, s, v, u)`` = lfgraph ``(u, v, y, x)``.
    slope1, slope2 : float
        Slopes bounding the passed depth range, ``slope1 ≤ slope2`` (LFToolbox swaps them
        silently; here a reversed pair is a ``ValueError``).
    bw : float
        3 dB bandwidth (> 0) of the dual fan (and of the hypercone unless ``hypercone_bw``).
    hyperfan_method : {"direct", "sweep"}, keyword-only
        ``'direct'``: hypercone(hypercone_bw) × dual fan; ``'sweep'``: the maximum of
        ``sweep_steps`` planar filters at ``linspace(slope1, slope2, sweep_steps)``
        (``slope_method`` applies to those planes only).
    hypercone_method, rolloff, order, aspect4d, extent4d, window, include_aliased, precision
        As in :func:`build_hypercone` / :func:`build_plane`.

    Returns
    -------
    FreqFilter
    """
    size = check_size(size)
    m1, m2 = _check_slope(slope1, "slope1"), _check_slope(slope2, "slope2")
    if m1 > m2:
        raise ValueError(
            f"hyperfan slopes must be in order slope1 ≤ slope2 (alpha1 ≤ alpha2), got {m1:g} > {m2:g}; "
            "LFToolbox would swap them silently"
        )
    opt = _options(bw, rolloff, order, precision, aspect4d, extent4d, window, include_aliased)
    if hyperfan_method not in HYPERFAN_METHODS:
        raise ValueError(f"unknown hyperfan_method {hyperfan_method!r}; expected one of {HYPERFAN_METHODS}")
    common = dict(rolloff=rolloff, order=order, aspect4d=aspect4d, extent4d=extent4d, window=window,
                  include_aliased=include_aliased, precision=precision)
    if hyperfan_method == "sweep":
        if int(sweep_steps) != sweep_steps or sweep_steps < 1:
            raise ValueError(f"sweep_steps must be a positive integer, got {sweep_steps!r}")
        half = None
        for m in np.linspace(m1, m2, int(sweep_steps)):
            plane = build_plane(size, float(m), bw, slope_method=slope_method, **common).half
            half = plane if half is None else np.maximum(half, plane, out=half)
        return FreqFilter(size=size, half=half)
    if slope_method != "skew":
        raise ValueError("the direct hyperfan's 2-D fans support only slope_method='skew' (as in LFToolbox)")
    cone_bw = bw if hypercone_bw is None else hypercone_bw
    check_rolloff(bw=cone_bw, kind=rolloff, order=order)
    htv, hsu = _dual_fan_tables(size, m1, m2, bw, opt)
    return _cone_times(size, cone_bw, opt, hypercone_method, htv, hsu)
