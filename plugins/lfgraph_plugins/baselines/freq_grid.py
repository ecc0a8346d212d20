"""Kernel: LFToolbox's normalised 4-D frequency grid, in FFT order, and the passband rolloff.

LFToolbox (``LFHelperBuild4DFreq`` / ``LFHelperBuild2DFreq``) builds every frequency-domain
filter the same way; this module holds the shared parts, written so that a filter can be
evaluated on any subset of the grid (the half spectrum ``x ≥ 0`` in particular) without
materialising 4-D coordinate arrays. Dimensions are lfgraph's ``(u, v, y, x)``
(:data:`~lfgraph_plugins.baselines.alpha.LFTOOLBOX_AXES`).

Per dimension of size ``N`` the normalised frequency axis is
``f = (0 : 1/N : 1 − 1/N) − (1 − mod(N, 2)/N)/2`` (Nyquist = 0.5), times ``Aspect``. After
``ifftshift`` the frequency of FFT index ``k`` is ``g[k]`` (``numpy.fft.fftfreq`` up to rounding).
The three symmetrising steps ``H = max(H, H∘R)`` of LFToolbox (R the index reflection
``k → (N − k) mod N`` over all four dims, then over (v, x), then over (u, y)) amount to a
maximum over the group {I, R_uy, R_vx, R_all}; as the rolloff decreases with distance, that is
the rolloff of the *minimum* distance over the group. The reflected frequency of index ``k`` is
``g[(N − k) mod N]``: ``−g[k]``, except on the Nyquist index of an even axis, which maps to itself.

With ``IncludeAliased`` the distance is also the minimum over copies of the grid shifted by
``n·Aspect``, ``n = 0 … ceil(Extent·Aspect/2)`` (LFToolbox tiles in the positive direction only,
before symmetrising). Without ``Window`` a point with ``|P_d| > Extent_d·Aspect_d/2`` in any
dimension has infinite distance; with ``Window`` every point is evaluated and
``Σ_d max(0, |P_d| − Extent_d·Aspect_d/2)²`` is added.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

#: LFToolbox's default ``MinWeight``: ``10·eps('single')``.
MIN_WEIGHT = float(10 * np.finfo(np.float32).eps)

PRECISIONS = {"single": np.float32, "double": np.float64}
ROLLOFFS = ("gaussian", "butter")


def normalized_freq_axis(n: int, *, precision: str = "double") -> np.ndarray:
    """Return LFToolbox's normalised frequency axis of ``n`` samples (fftshifted order).

    Parameters
    ----------
    n : int
        Number of samples (≥ 1).
    precision : {"single", "double"}, keyword-only
        Output precision (LFToolbox computes in double and casts).

    Returns
    -------
    numpy.ndarray
        ``j/n − (1 − mod(n, 2)/n)/2`` for ``j = 0 … n−1``; Nyquist is 0.5.
    """
    df = 1.0 / n
    f = np.arange(n, dtype=np.float64) * df - (1.0 - (n % 2) * df) / 2.0
    return f.astype(PRECISIONS[precision])


@dataclass(frozen=True)
class Axis:
    """One filter dimension, restricted to FFT indices ``0 … count−1``.

    Attributes
    ----------
    n : int
        Full size of the dimension.
    cand : numpy.ndarray
        ``(2, tiles + 1, count)`` candidate coordinates ``P_d`` in the filter precision:
        ``cand[r, m]`` is the (r = 1: reflected) frequency times aspect, plus ``m·Aspect``.
    extra : numpy.ndarray
        Same shape: ``inf`` where the candidate lies outside the extent (no window), the window
        term ``max(0, |P| − E·A/2)²`` (window), else 0.
    nyquist : numpy.ndarray
        ``(count,)`` bool, True on the Nyquist index of an even axis (where R is not −1).
    """

    n: int
    cand: np.ndarray
    extra: np.ndarray
    nyquist: np.ndarray

    @property
    def tiles(self) -> int:
        """Number of positive alias tiles (0 without ``IncludeAliased``)."""
        return self.cand.shape[1] - 1


def make_axis(
    n: int,
    *,
    aspect: float = 1.0,
    extent: float = 1.0,
    window: bool = False,
    include_aliased: bool = False,
    precision: str = "single",
    count: int | None = None,
) -> Axis:
    """Build the candidate coordinates of one dimension as LFToolbox would evaluate them.

    Parameters
    ----------
    n : int
        Size of the dimension.
    aspect, extent : float, keyword-only
        ``Aspect4D`` and ``Extent4D`` entries of this dimension.
    window, include_aliased : bool, keyword-only
        LFToolbox's ``Window`` and ``IncludeAliased`` options.
    precision : {"single", "double"}, keyword-only
        Filter precision (comparisons against the extent are made in it, as in LFToolbox).
    count : int, optional
        Keep FFT indices ``0 … count−1`` only (``n//2 + 1`` for a half spectrum).

    Returns
    -------
    Axis
    """
    dtype = PRECISIONS[precision]
    a = dtype(aspect)
    half_extent = dtype(extent) * a / dtype(2)
    g = np.fft.ifftshift(normalized_freq_axis(n, precision=precision) * a)
    refl = g[(-np.arange(n)) % n]
    count = n if count is None else count
    tiles = int(math.ceil(float(half_extent))) if include_aliased else 0
    cand = np.empty((2, tiles + 1, count), dtype=dtype)
    for r, base in enumerate((g[:count], refl[:count])):
        cur = base.copy()
        for m in range(tiles + 1):
            cand[r, m] = cur
            cur = cur + a  # LFToolbox steps the grid by +Aspect per tile
    mag = np.abs(cand)
    if window:
        extra = np.maximum(dtype(0), mag - half_extent) ** 2
    else:
        extra = np.where(mag <= half_extent, dtype(0), dtype(np.inf))
    nyquist = np.zeros(count, dtype=bool)
    if n % 2 == 0 and n // 2 < count:
        nyquist[n // 2] = True
    return Axis(n=n, cand=cand, extra=extra.astype(dtype), nyquist=nyquist)


def pair_min_dist(
    dist: Callable[[np.ndarray, np.ndarray], np.ndarray], a: Axis, x: Axis
) -> np.ndarray:
    """Minimum passband distance over {I, R} × alias tiles for a pair of dimensions.

    Parameters
    ----------
    dist : callable
        ``dist(pa, px)`` → squared distance, broadcasting over ``pa[:, None]``, ``px[None, :]``.
    a, x : Axis
        The two dimensions (e.g. angular u and spatial y), reflected together.

    Returns
    -------
    numpy.ndarray
        ``(a.count, x.count)`` distances including extent (inf) or window terms.
    """
    best = None
    for r in (0, 1):
        for ma in range(a.tiles + 1):
            pa = a.cand[r, ma][:, None]
            ea = a.extra[r, ma][:, None]
            for mx in range(x.tiles + 1):
                px = x.cand[r, mx][None, :]
                d = dist(pa, px) + (ea + x.extra[r, mx][None, :])
                best = d if best is None else np.minimum(best, d)
    return best


def rolloff(dist: np.ndarray, *, bw: float, kind: str = "gaussian", order: float = 3.0) -> np.ndarray:
    """Apply LFToolbox's rolloff to squared distances (in the precision of ``dist``).

    Gaussian: ``exp(−Dist·ln√2 / BW²)``; Butter: ``sqrt(1 / (1 + (√Dist / BW)^(2·Order)))``.
    Both equal 1/√2 where √Dist = BW and 0 where Dist is infinite.
    """
    check_rolloff(bw=bw, kind=kind, order=order)
    if kind == "gaussian":
        return np.exp(-dist / (bw**2 / math.log(math.sqrt(2.0))))
    scaled = np.sqrt(dist) / bw
    return np.sqrt(1.0 / (1.0 + scaled ** (2.0 * order)))


def check_rolloff(*, bw: float, kind: str, order: float) -> None:
    """Raise ``ValueError`` for a bandwidth, rolloff kind or order LFToolbox cannot use."""
    if not (isinstance(bw, (int, float, np.floating)) and math.isfinite(bw) and bw > 0):
        raise ValueError(f"bandwidth BW must be a finite number > 0, got {bw!r}")
    if kind not in ROLLOFFS:
        raise ValueError(f"unknown rolloff {kind!r}; expected one of {ROLLOFFS}")
    if kind == "butter" and not (math.isfinite(order) and order > 0):
        raise ValueError(f"Butterworth order must be a finite number > 0, got {order!r}")


def check_size(size, *, what: str = "filter size") -> tuple[int, int, int, int]:
    """Return ``size`` as a 4-tuple of positive ints (a 5th, channel, entry is dropped) or raise."""
    try:
        vals = [float(s) for s in size]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be 4 positive integers (u, v, y, x), got {size!r}") from None
    if len(vals) == 5:
        vals = vals[:4]  # LFToolbox accepts size(LF) with the channel dimension
    if len(vals) != 4 or any(not v.is_integer() or v < 1 for v in vals):
        raise ValueError(f"{what} must be 4 positive integers (u, v, y, x), got {size!r}")
    return tuple(int(v) for v in vals)


def check_vector4(value, *, name: str) -> tuple[float, float, float, float]:
    """Return a scalar or 4-vector option (``Aspect4D``, ``Extent4D``) as four positive floats."""
    vals = np.asarray(value, dtype=np.float64)
    if vals.ndim == 0:
        vals = np.full(4, float(vals))
    if vals.shape != (4,) or not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise ValueError(f"{name} must be a positive number or 4 positive numbers (u, v, y, x), got {value!r}")
    return tuple(float(v) for v in vals)
