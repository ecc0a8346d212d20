"""Stages ``planar-filter`` and ``hyperfan-filter``: Dansereau's LFToolbox baselines.

Both build the LFToolbox response for the light field's size (or ``pad_to``), filter with
:func:`~lfgraph_plugins.baselines.filt4d.filt4d_fft` and return the filtered light field, its
filtered weight, and ``image``: the centre view of the filtered light field, the view LFToolbox's
demos display (``LFDisp`` takes view ``round(N/2)`` 1-based, i.e. index ``(N − 1)//2``: the
centre for odd N, the one just before it for even N). The centre view, not the mean over views,
is the refocused image of a 4-D filter: the filter already keeps only the chosen depth(s) in
every view, while an unshifted mean over views would refocus at α = 0 instead.

The depth is given as lfgraph's α (pixels per view step, see
:mod:`~lfgraph_plugins.baselines.alpha`) or directly as LFToolbox slopes.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import xarray as xr
from pydantic import Field, model_validator

from lfgraph import Params, Stage
from lfgraph.model import (IMAGE_DIMS, LF_DIMS, LF_VAR, WEIGHT_DIMS, WEIGHT_VAR, centre_view_index,
                           check_light_field, json_attr)
from lfgraph_plugins.refocus.per_roi import per_roi_images, refined_alphas
from lfgraph_plugins.baselines.alpha import alpha_from_slope, slope_from_alpha
from lfgraph_plugins.baselines.freq_grid import MIN_WEIGHT  # numpy only: kernels load when a filter runs

Vec4 = tuple[float, float, float, float]


class _FilterParams(Params):
    bw: float = Field(description="3 dB bandwidth (> 0): response 1/√2 at distance BW from the passband")
    rolloff: Literal["gaussian", "butter"] = "gaussian"
    order: float = Field(3.0, description="Butterworth order")
    pad_to: tuple[int, int, int, int] | None = Field(
        None, description="filter size (u, v, y, x) ≥ the light field's; zero-padding (LFToolbox LFPaddedSize)")
    min_weight: float = Field(MIN_WEIGHT, description="filtered weights ≤ this zero the output (LFToolbox MinWeight)")
    clamp: bool = Field(True, description="clamp outputs to [0, 1] (LFToolbox DoClamp)")
    normalize: bool = Field(True, description="weight-normalise (LFToolbox Normalize)")
    aspect4d: Vec4 = Field((1.0, 1.0, 1.0, 1.0), description="LFToolbox Aspect4D (u, v, y, x)")
    extent4d: Vec4 = Field((1.0, 1.0, 1.0, 1.0), description="LFToolbox Extent4D (u, v, y, x)")
    window: bool = Field(False, description="LFToolbox Window: smooth edge beyond Extent4D")
    include_aliased: bool = Field(False, description="LFToolbox IncludeAliased: wrap the passband around")

    @model_validator(mode="after")
    def _common(self):
        if not (np.isfinite(self.bw) and self.bw > 0):
            raise ValueError(f"bw must be a finite bandwidth > 0, got {self.bw}")
        if self.rolloff == "butter" and not (np.isfinite(self.order) and self.order > 0):
            raise ValueError(f"order must be > 0 for the Butterworth rolloff, got {self.order}")
        if not (np.isfinite(self.min_weight) and self.min_weight >= 0):
            raise ValueError(f"min_weight must be ≥ 0, got {self.min_weight}")
        if self.pad_to is not None and any(p < 1 for p in self.pad_to):
            raise ValueError(f"pad_to must be 4 positive sizes (u, v, y, x), got {self.pad_to}")
        return self

    def design(self):
        """The LFToolbox filter design these parameters give (a ``FilterDesign``)."""
        from lfgraph_plugins.baselines.freq_filters import FilterDesign  # kernels load when a filter runs

        return FilterDesign(rolloff=self.rolloff, order=self.order, aspect=self.aspect4d, extent=self.extent4d,
                            window=self.window, include_aliased=self.include_aliased)


class PlanarFilterParams(_FilterParams):
    """Planar passband at α (lfgraph disparity) or LFToolbox ``slope`` — give exactly one."""

    alpha: float | None = None
    slope: float | None = None
    slope_method: Literal["skew", "rotate"] = "skew"
    from_search: bool = Field(False, description="filter once per ROI at the alpha_refined of input 'search'")

    @model_validator(mode="after")
    def _one_depth(self):
        if self.from_search:
            if self.alpha is not None or self.slope is not None:
                raise ValueError("from_search takes each ROI's α from input 'search': give no alpha or slope")
            return self
        if (self.alpha is None) == (self.slope is None):
            raise ValueError("give exactly one of alpha (lfgraph disparity) or slope (LFToolbox slope)")
        for name in ("alpha", "slope"):
            value = getattr(self, name)
            if value is not None and not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        return self

    def slopes(self) -> float:
        """The LFToolbox slope of the plane to pass."""
        return self.slope if self.slope is not None else slope_from_alpha(self.alpha, aspect4d=self.aspect4d)

    def roi_slopes(self, alpha: float) -> float:
        """The slope of a ROI sharp at ``alpha`` (with ``from_search``)."""
        return slope_from_alpha(alpha, aspect4d=self.aspect4d)

    def response(self, size, slopes: float):
        """The planar response (a ``FreqFilter``) of filter size ``size`` at ``slopes``."""
        from lfgraph_plugins.baselines.freq_filters import build_plane  # kernels load when the stage runs

        return build_plane(size, slopes, self.bw, slope_method=self.slope_method, design=self.design())

    def info(self, slopes: float) -> dict:
        """The ``baseline`` attr of a light field filtered at ``slopes``."""
        return {"filter": "planar", "slope": slopes, "alpha": alpha_from_slope(slopes, aspect4d=self.aspect4d),
                "bw": self.bw, "rolloff": self.rolloff}

    def roi_info(self) -> dict:
        """The ``baseline`` attr of the per-ROI images (``from_search``)."""
        return {"filter": "planar", "bw": self.bw, "rolloff": self.rolloff}


class HyperfanFilterParams(_FilterParams):
    """Hyperfan passing depths α1 ≤ α ≤ α2 (or LFToolbox slopes slope1 ≤ slope2)."""

    alpha1: float | None = None
    alpha2: float | None = None
    slope1: float | None = None
    slope2: float | None = None
    hypercone_bw: float | None = None
    hyperfan_method: Literal["direct", "sweep"] = "direct"
    sweep_steps: int = 5
    from_search: bool = Field(False, description="filter once per ROI, passing α_roi ± halfwidth (input 'search')")
    halfwidth: float = Field(0.25, gt=0, description="with from_search: half-width of the passed α range")

    @model_validator(mode="after")
    def _depth_range(self):
        if self.from_search:
            if any(x is not None for x in (self.alpha1, self.alpha2, self.slope1, self.slope2)):
                raise ValueError("from_search takes each ROI's α from input 'search': give no alpha1/2 or slope1/2")
            return self
        alphas = (self.alpha1, self.alpha2)
        slopes = (self.slope1, self.slope2)
        if not ((None not in alphas and slopes == (None, None)) or (None not in slopes and alphas == (None, None))):
            raise ValueError("give either alpha1 and alpha2 (lfgraph disparities) or slope1 and slope2 (LFToolbox slopes)")
        lo, hi = alphas if None not in alphas else slopes
        names = ("alpha1", "alpha2") if None not in alphas else ("slope1", "slope2")
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f"{names[0]} and {names[1]} must be finite, got {lo}, {hi}")
        if lo > hi:
            raise ValueError(f"{names[0]} ({lo}) > {names[1]} ({hi}): give the depth range in order "
                             "(LFToolbox would swap the slopes silently)")
        if self.hypercone_bw is not None and not (np.isfinite(self.hypercone_bw) and self.hypercone_bw > 0):
            raise ValueError(f"hypercone_bw must be > 0, got {self.hypercone_bw}")
        if self.sweep_steps < 1:
            raise ValueError(f"sweep_steps must be ≥ 1, got {self.sweep_steps}")
        return self

    def roi_slopes(self, alpha: float) -> tuple[float, float]:
        """The slopes passing ``alpha ± halfwidth`` for a ROI sharp at ``alpha`` (with ``from_search``)."""
        return tuple(slope_from_alpha(alpha + d, aspect4d=self.aspect4d) for d in (-self.halfwidth, self.halfwidth))

    def slopes(self) -> tuple[float, float]:
        """The LFToolbox slopes bounding the depth range to pass."""
        if self.slope1 is not None:
            return self.slope1, self.slope2
        return (slope_from_alpha(self.alpha1, aspect4d=self.aspect4d),
                slope_from_alpha(self.alpha2, aspect4d=self.aspect4d))

    def response(self, size, slopes: tuple[float, float]):
        """The hyperfan response (a ``FreqFilter``) of filter size ``size`` between ``slopes``."""
        from lfgraph_plugins.baselines.freq_filters import HyperfanOptions, build_hyperfan  # kernels load here

        method = HyperfanOptions(hyperfan_method=self.hyperfan_method, hypercone_bw=self.hypercone_bw,
                                 sweep_steps=self.sweep_steps)
        return build_hyperfan(size, *slopes, self.bw, method=method, design=self.design())

    def info(self, slopes: tuple[float, float]) -> dict:
        """The ``baseline`` attr of a light field filtered between ``slopes``."""
        return {"filter": "hyperfan", "slopes": list(slopes),
                "alphas": [alpha_from_slope(m, aspect4d=self.aspect4d) for m in slopes],
                "bw": self.bw, "hypercone_bw": self.hypercone_bw or self.bw, "rolloff": self.rolloff}

    def roi_info(self) -> dict:
        """The ``baseline`` attr of the per-ROI images (``from_search``)."""
        return {"filter": "hyperfan", "bw": self.bw, "halfwidth": self.halfwidth, "rolloff": self.rolloff}


def checked_light_field(ds: xr.Dataset, *, what: str = "input 'lf'") -> tuple[np.ndarray, np.ndarray | None]:
    """Return ``(lf, weight)`` of a light field fit for a 4-D filter, else raise ``ValueError``."""
    check_light_field(ds, what=what)
    lf = np.asarray(ds[LF_VAR].values)
    nu, nv, ny, nx, nc = lf.shape
    if nu < 2 or nv < 2:
        raise ValueError(f"{what}: a 4-D frequency filter needs at least 2×2 views, got {nu}×{nv} (u × v)")
    if ny < 2 or nx < 2 or nc < 1:
        raise ValueError(f"{what}: views of {ny}×{nx} pixels and {nc} channels are too small to filter")
    weight = np.asarray(ds[WEIGHT_VAR].values) if WEIGHT_VAR in ds else None
    for name, arr in ((LF_VAR, lf), (WEIGHT_VAR, weight)):
        if arr is not None:
            bad = int(np.count_nonzero(~np.isfinite(arr)))
            if bad:
                raise ValueError(f"{what}: variable {name!r} holds {bad} NaN/inf values; "
                                 "the FFT filter would spread them over the whole light field")
    return lf.astype(np.float32, copy=False), None if weight is None else weight.astype(np.float32, copy=False)


def _output(ds: xr.Dataset, out: np.ndarray, wout: np.ndarray | None, info: dict) -> xr.Dataset:
    cu, cv = centre_view_index(out.shape[0]), centre_view_index(out.shape[1])
    data = {LF_VAR: (LF_DIMS, out), "image": (IMAGE_DIMS, np.ascontiguousarray(out[cu, cv]))}
    if wout is not None:
        data[WEIGHT_VAR] = (WEIGHT_DIMS, wout)
    coords = {d: ds[d].values for d in LF_DIMS if d in ds.coords}
    info["image"] = (f"centre view of the filtered light field (LFDisp): u index {cu} (u = {float(ds['u'][cu]):g}), "
                     f"v index {cv} (v = {float(ds['v'][cv]):g})")
    attrs = dict(ds.attrs)
    attrs["baseline"] = json_attr(info)
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _filter(lf, weight, h, params) -> tuple[np.ndarray, np.ndarray | None]:
    from lfgraph_plugins.baselines.filt4d import filt4d_fft  # kernels load when the stage runs

    return filt4d_fft(lf, h, weight=weight, normalize=params.normalize, min_weight=params.min_weight,
                      clamp=params.clamp, check_finite=False)


def _filtered_centre(lf, weight, h, params) -> np.ndarray:
    out, _ = _filter(lf, weight, h, params)
    return np.ascontiguousarray(out[centre_view_index(out.shape[0]), centre_view_index(out.shape[1])])


class _FrequencyFilter(Stage):
    """The run() both filters share: build the response for the light field's size (or
    ``pad_to``) and filter, once at the params' depth or once per ROI of input ``search``.

    The params model names the filter: ``slopes()`` (its depth), ``roi_slopes(alpha)`` (a ROI
    sharp at α), ``response(size, slopes)`` (the filter) and the ``baseline`` attr,
    ``info(slopes)`` (``filter_size`` is appended) or ``roi_info()`` per ROI.
    """

    metadata_keys = ()
    inputs = ("lf",)
    optional_inputs = ("search",)
    outputs = {"lf": LF_DIMS, "weight": WEIGHT_DIMS, "image": IMAGE_DIMS, "refocused": ("roi",) + IMAGE_DIMS}

    def run(self, inputs, params, ctx):
        ds = inputs["lf"]
        lf, weight = checked_light_field(ds)
        size = tuple(params.pad_to) if params.pad_to else lf.shape[:4]
        if params.from_search:
            search = inputs.get("search")
            alphas = refined_alphas(search, what=f"capture {ctx.capture!r}: from_search: input 'search'")
            images = [_filtered_centre(lf, weight, params.response(size, params.roi_slopes(a)), params)
                      for a in alphas]
            info = {**params.roi_info(),
                    "image": "centre view of the light field filtered at each ROI's α (LFDisp)"}
            return per_roi_images(ds, search, images, alphas, attrs={"baseline": info})
        slopes = params.slopes()
        out, wout = _filter(lf, weight, params.response(size, slopes), params)
        return _output(ds, out, wout, {**params.info(slopes), "filter_size": list(size)})


class PlanarFilter(_FrequencyFilter):
    id = "planar-filter"
    version = "1"
    description = "Dansereau's 4-D planar frequency-domain filter (LFToolbox LFBuild4DFreqPlane + LFFilt4DFFT)."
    Params = PlanarFilterParams


class HyperfanFilter(_FrequencyFilter):
    id = "hyperfan-filter"
    version = "1"
    description = "Dansereau's 4-D hyperfan frequency-domain filter (LFToolbox LFBuild4DFreqHyperfan + LFFilt4DFFT)."
    Params = HyperfanFilterParams
