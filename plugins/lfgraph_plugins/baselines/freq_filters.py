"""Kernel: Dansereau's 4-D planar and hyperfan frequency-domain filters, as LFToolbox builds them.

Same responses as LFToolbox's ``LFBuild4DFreqPlane`` and ``LFBuild4DFreqHyperfan`` (with
``LFBuild4DFreqHypercone``, ``LFBuild4DFreqDualFan``, ``LFBuild2DFreqFan`` and the
``LFHelperBuild4DFreq`` / ``LFHelperBuild2DFreq`` machinery) for the same ``LFSize``, slopes, BW
and options (:class:`FilterDesign`), in the same (``ifftshift``-ed, FFT) index order. Axes are
named as everywhere in lfgraph, ``(u, v, y, x)`` (LFToolbox's names for them:
:data:`~lfgraph_plugins.baselines.alpha.LFTOOLBOX_AXES`). The filters are real and symmetric
under the index reflection over all four dims, so only the half spectrum ``x = 0 … N_x//2`` is
built and stored (:class:`FreqFilter`); :meth:`FreqFilter.full` restores LFToolbox's full array.

The builders took LFToolbox's options as flat keywords before :class:`FilterDesign` and
:class:`HyperfanOptions` grouped them; those keywords still work for one release, with a
``DeprecationWarning``.

How the work is cut down: the planar distance is a sum of a (u, y) and a (v, x) term, and the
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
        Full filter size ``(u, v, y, x)``; a light field is zero-padded to it before filtering.
    half : numpy.ndarray
        ``H[:, :, :, 0 : size[3]//2 + 1]`` in FFT index order.
    """

    size: tuple[int, int, int, int]
    half: np.ndarray

    def full(self) -> np.ndarray:
        """Return the full ``size`` response (LFToolbox's ``H``), using ``H = H∘R_all``."""
        nu, nv, ny, nx = self.size
        nh = nx // 2 + 1
        out = np.empty(self.size, dtype=self.half.dtype)
        out[..., :nh] = self.half
        if nx > nh:
            idx = np.ix_(_reverse(nu), _reverse(nv), _reverse(ny), nx - np.arange(nh, nx))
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
        nu, nv, ny, nx = h.shape
        nh = nx // 2 + 1
        mirror = h[np.ix_(_reverse(nu), _reverse(nv), _reverse(ny), _reverse(nx)[:nh])]
        half = h[..., :nh]
        if not np.array_equal(half, mirror):
            half = (half + mirror) / 2
        return cls(size=tuple(int(s) for s in h.shape), half=np.ascontiguousarray(half))


@dataclass(frozen=True)
class FilterDesign:
    """LFToolbox's design options shared by every frequency-domain filter (its ``FiltOptions``).

    Attributes
    ----------
    rolloff : {"gaussian", "butter"}
        LFToolbox ``Rolloff``.
    order : float
        LFToolbox ``Order`` of the Butterworth rolloff.
    aspect, extent : float or sequence of float
        LFToolbox ``Aspect4D`` / ``Extent4D`` (``Aspect2D`` / ``Extent2D`` for a 2-D fan): one
        value for every dimension, or one per dimension in the filter's order (``(u, v, y, x)``;
        ``(angular, spatial)`` for a 2-D fan).
    window, include_aliased : bool
        LFToolbox ``Window`` (a smooth edge beyond ``extent``) and ``IncludeAliased`` (the
        passband wrapped around).
    precision : {"single", "double"}
        LFToolbox ``Precision`` of the response.
    """

    rolloff: str = "gaussian"
    order: float = 3.0
    aspect: float | tuple[float, ...] = 1.0
    extent: float | tuple[float, ...] = 1.0
    window: bool = False
    include_aliased: bool = False
    precision: str = "single"


@dataclass(frozen=True)
class HyperfanOptions:
    """How a hyperfan is built (LFToolbox's ``HyperfanMethod`` and the options it takes).

    Attributes
    ----------
    hyperfan_method : {"direct", "sweep"}
        ``'direct'``: hypercone(``hypercone_bw``) × dual fan; ``'sweep'``: the maximum of
        ``sweep_steps`` planar filters at ``linspace(slope1, slope2, sweep_steps)``.
    hypercone_bw : float, optional
        Bandwidth of the hypercone (default the fan's BW).
    hypercone_method : {"rotated", "direct"}
        As in :func:`build_hypercone`.
    sweep_steps : int
        Planes of the ``'sweep'`` method.
    slope_method : {"skew", "rotate"}
        As in :func:`build_plane`; for the ``'sweep'`` planes only (the direct fans are skewed).
    """

    hyperfan_method: str = "direct"
    hypercone_bw: float | None = None
    hypercone_method: str = "rotated"
    sweep_steps: int = 5
    slope_method: str = "skew"


@dataclass(frozen=True)
class _Options:
    """A checked :class:`FilterDesign`, its aspect and extent as 4 floats."""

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

    def fan_design(self, dims: tuple[int, int]) -> FilterDesign:
        """The design of the 2-D fan over the dimensions ``dims`` (angular, spatial)."""
        return FilterDesign(rolloff=self.rolloff, order=self.order, aspect=tuple(self.aspect[d] for d in dims),
                            extent=tuple(self.extent[d] for d in dims), window=self.window,
                            include_aliased=self.include_aliased, precision=self.precision)


def _pair(value) -> tuple:
    return (value, value) if np.ndim(value) == 0 else tuple(value)


def _options(bw, design: FilterDesign, *, fan_2d: bool = False) -> _Options:
    check_rolloff(bw=bw, kind=design.rolloff, order=design.order)
    if design.precision not in PRECISIONS:
        raise ValueError(f"unknown precision {design.precision!r}; expected 'single' or 'double'")
    aspect, extent = design.aspect, design.extent
    if fan_2d:  # a 2-D fan's two values are checked as the 4-vector (a, x, a, x)
        aspect, extent = _pair(aspect) * 2, _pair(extent) * 2
    return _Options(design.rolloff, float(design.order), design.precision, check_vector4(aspect, name="aspect4d"),
                    check_vector4(extent, name="extent4d"), bool(design.window), bool(design.include_aliased))


#: The flat keywords' names that differ from the models' field names.
_OLD_NAMES = {"aspect4d": "aspect", "extent4d": "extent", "aspect2d": "aspect", "extent2d": "extent"}


def _from_keywords(keywords: dict, models: tuple, *, what: str) -> tuple:
    """The models updated with the deprecated flat keywords (a ``DeprecationWarning``), or as given."""
    if not keywords:
        return models
    from lfgraph.core.deprecation import models_from_keywords

    renamed = {_OLD_NAMES.get(k, k): v for k, v in keywords.items()}
    instead = "design=FilterDesign(…)" + (" and method=HyperfanOptions(…)" if len(models) > 1 else "")
    return models_from_keywords(renamed, models, what=what, instead=instead, stacklevel=4)


def _check_slope(value, name: str) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _check_slope_pair(slope1, slope2, what: str) -> tuple[float, float]:
    m1, m2 = _check_slope(slope1, "slope1"), _check_slope(slope2, "slope2")
    if m1 > m2:
        raise ValueError(f"{what} slopes must be in order slope1 ≤ slope2, got {m1:g} > {m2:g}")
    return m1, m2


def _plane_dist(slope: float, method: str, dtype):
    if method == "skew":
        m = dtype(slope)
        return lambda pa, px: (pa + m * px) ** 2
    angle = -math.atan2(slope, 1.0)
    c, s = dtype(math.cos(angle)), dtype(math.sin(angle))
    return lambda pa, px: (c * pa - s * px) ** 2


def build_plane(size, slope: float, bw: float, *, slope_method: str = "skew",
                design: FilterDesign = FilterDesign(), **deprecated) -> FreqFilter:
    """Build LFToolbox's 4-D planar passband ``LFBuild4DFreqPlane(size, slope, bw, options)``.

    Parameters
    ----------
    size : sequence of 4 int
        Filter size ``(u, v, y, x)``, ≥ the light field's (padding).
    slope : float
        Passband ``(ω_u + m ω_y) = (ω_v + m ω_x) = 0`` per view step; use
        :func:`~lfgraph_plugins.baselines.alpha.slope_from_alpha` to focus at lfgraph's α.
    bw : float
        3 dB bandwidth (> 0): the response is 1/√2 at distance BW from the plane.
    slope_method : {"skew", "rotate"}, keyword-only
        ``Dist = (ω_u + m ω_y)² + (ω_v + m ω_x)²`` or the rotated (perpendicular) distance.
    design : FilterDesign, keyword-only
        LFToolbox's rolloff, aspect, extent, window, aliasing and precision options.

    Returns
    -------
    FreqFilter
    """
    (design,) = _from_keywords(deprecated, (design,), what="build_plane")
    size = check_size(size)
    slope = _check_slope(slope, "slope")
    if slope_method not in SLOPE_METHODS:
        raise ValueError(f"unknown slope_method {slope_method!r}; expected one of {SLOPE_METHODS}")
    opt = _options(bw, design)
    dtype = PRECISIONS[opt.precision]
    axes = [opt.axis(size, d) for d in range(4)]
    dist = _plane_dist(slope, slope_method, dtype)
    e_uy = pair_min_dist(dist, axes[0], axes[2])
    e_vx = pair_min_dist(dist, axes[1], axes[3])
    half = np.empty(size[:3] + (axes[3].cand.shape[2],), dtype=dtype)
    _kernels.plane_half(e_uy, e_vx, *opt.kernel_rolloff(bw), half)
    return FreqFilter(size=size, half=half)


def build_2d_fan(size2, slope1: float, slope2: float, bw: float, *, design: FilterDesign = FilterDesign(),
                 count: int | None = None, **deprecated) -> np.ndarray:
    """Build LFToolbox's 2-D fan ``LFBuild2DFreqFan(size2, slope1, slope2, bw, options)``.

    The first dimension is angular (ω_a), the second spatial (ω_x); the passband holds the
    lines ``ω_a + m ω_x = 0`` for ``slope1 ≤ m ≤ slope2``. ``design`` gives one or two values
    of aspect and extent. ``count`` keeps spatial FFT indices ``0 … count−1`` only. Returns the
    symmetrised response in FFT order.
    """
    (design,) = _from_keywords(deprecated, (design,), what="build_2d_fan")
    size2 = tuple(int(s) for s in size2)
    m1, m2 = _check_slope_pair(slope1, slope2, "fan")
    opt = _options(bw, design, fan_2d=True)
    dtype = PRECISIONS[opt.precision]
    axes = [make_axis(size2[d], aspect=opt.aspect[d], extent=opt.extent[d], window=opt.window,
                      include_aliased=opt.include_aliased, precision=opt.precision,
                      count=count if d == 1 else None) for d in range(2)]
    a1, a2 = dtype(m1), dtype(m2)

    def dist(pa, px):
        sign = np.where(px < 0, dtype(-1), dtype(1))
        d1 = np.maximum(dtype(0), sign * (pa + a1 * px))
        d2 = np.maximum(dtype(0), -sign * (pa + a2 * px))
        return np.maximum(d1, d2) ** 2

    return apply_rolloff(pair_min_dist(dist, axes[0], axes[1]), bw=bw, kind=opt.rolloff, order=opt.order)


def _dual_fan_tables(size, m1, m2, bw, opt: _Options) -> tuple[np.ndarray, np.ndarray]:
    """The two 2-D fans of the dual fan: over (u, y) and over (v, x) (half spectrum in x)."""
    h_vx = build_2d_fan((size[1], size[3]), m1, m2, bw, design=opt.fan_design((1, 3)), count=size[3] // 2 + 1)
    h_uy = build_2d_fan((size[0], size[2]), m1, m2, bw, design=opt.fan_design((0, 2)))
    return h_uy, h_vx


def _cone_times(size, bw, opt: _Options, method: str, h_uy: np.ndarray, h_vx: np.ndarray) -> FreqFilter:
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
                       h_uy.astype(dtype, copy=False), h_vx.astype(dtype, copy=False), half)
    return FreqFilter(size=size, half=half)


def build_hypercone(size, bw: float, *, hypercone_method: str = "rotated",
                    design: FilterDesign = FilterDesign(), **deprecated) -> FreqFilter:
    """Build LFToolbox's 4-D hypercone ``LFBuild4DFreqHypercone(size, bw, options)``.

    ``'rotated'`` (default): with ``Q = R·P``, R = (1/√2)[1 0 0 1; 0 1 1 0; 0 1 −1 0; 1 0 0 −1],
    ``Dist = (√(Q1² + Q3²) − √(Q2² + Q4²))² / 2``; ``'direct'``: ``4 (ω_u ω_x − ω_v ω_y)²``.
    ``P = (ω_u, ω_v, ω_y, ω_x)``; ``design`` as in :func:`build_plane`.
    """
    (design,) = _from_keywords(deprecated, (design,), what="build_hypercone")
    size = check_size(size)
    opt = _options(bw, design)
    ones_uy = np.ones((size[0], size[2]), dtype=PRECISIONS[opt.precision])
    ones_vx = np.ones((size[1], size[3] // 2 + 1), dtype=PRECISIONS[opt.precision])
    return _cone_times(size, bw, opt, hypercone_method, ones_uy, ones_vx)


def build_hyperfan(size, slope1: float, slope2: float, bw: float, *, method: HyperfanOptions = HyperfanOptions(),
                   design: FilterDesign = FilterDesign(), **deprecated) -> FreqFilter:
    """Build LFToolbox's 4-D hyperfan ``LFBuild4DFreqHyperfan(size, slope1, slope2, bw, options)``.

    Parameters
    ----------
    size : sequence of 4 int
        Filter size ``(u, v, y, x)``.
    slope1, slope2 : float
        Slopes bounding the passed depth range, ``slope1 ≤ slope2`` (LFToolbox swaps them
        silently; here a reversed pair is a ``ValueError``).
    bw : float
        3 dB bandwidth (> 0) of the dual fan (and of the hypercone unless ``method.hypercone_bw``).
    method : HyperfanOptions, keyword-only
        Direct (hypercone × dual fan) or a sweep of planes, and their options.
    design : FilterDesign, keyword-only
        As in :func:`build_plane`.

    Returns
    -------
    FreqFilter
    """
    method, design = _from_keywords(deprecated, (method, design), what="build_hyperfan")
    size = check_size(size)
    m1, m2 = _check_slope(slope1, "slope1"), _check_slope(slope2, "slope2")
    if m1 > m2:
        raise ValueError(
            f"hyperfan slopes must be in order slope1 ≤ slope2 (alpha1 ≤ alpha2), got {m1:g} > {m2:g}; "
            "LFToolbox would swap them silently"
        )
    opt = _options(bw, design)
    if method.hyperfan_method not in HYPERFAN_METHODS:
        raise ValueError(f"unknown hyperfan_method {method.hyperfan_method!r}; expected one of {HYPERFAN_METHODS}")
    if method.hyperfan_method == "sweep":
        steps = method.sweep_steps
        if int(steps) != steps or steps < 1:
            raise ValueError(f"sweep_steps must be a positive integer, got {steps!r}")
        half = None
        for m in np.linspace(m1, m2, int(steps)):
            plane = build_plane(size, float(m), bw, slope_method=method.slope_method, design=design).half
            half = plane if half is None else np.maximum(half, plane, out=half)
        return FreqFilter(size=size, half=half)
    if method.slope_method != "skew":
        raise ValueError("the direct hyperfan's 2-D fans support only slope_method='skew' (as in LFToolbox)")
    cone_bw = bw if method.hypercone_bw is None else method.hypercone_bw
    check_rolloff(bw=cone_bw, kind=opt.rolloff, order=opt.order)
    h_uy, h_vx = _dual_fan_tables(size, m1, m2, bw, opt)
    return _cone_times(size, cone_bw, opt, method.hypercone_method, h_uy, h_vx)
