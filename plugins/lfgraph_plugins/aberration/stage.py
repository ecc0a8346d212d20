"""Stages ``distortion-correction`` and ``vignetting-correction`` (paper §2.2.1, §3.2)."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import LF_DIMS, LF_VAR, WEIGHT_DIMS, WEIGHT_VAR, check_light_field, json_attr, lf_arrays
from lfgraph_plugins.views.select import select_views


class DistortionParams(Params):
    k1: Annotated[float | None, Field(description="radial coefficient of ρ²; null: calibration metadata")] = None
    k2: Annotated[float | None, Field(description="radial coefficient of ρ⁴; null: metadata or 0")] = None
    centre: Annotated[
        tuple[float, float] | None, Field(description="distortion centre (y, x) in pixels; null: image centre")
    ] = None
    norm_radius: Annotated[
        float | None, Field(gt=0, description="radius unit R in pixels; null: half the image diagonal")
    ] = None
    interpolation: Literal["linear", "catmull-rom", "cubic", "lanczos", "spline"] = "lanczos"


def _calibration(metadata) -> dict:
    cal = (metadata or {}).get("calibration") or {}
    dist = cal.get("distortion") if isinstance(cal, dict) else None
    return dict(dist) if isinstance(dist, dict) else {}


def distortion_model(params: DistortionParams, metadata, shape: tuple[int, int]) -> tuple[RadialDistortion, str]:
    """The model from params, falling back field by field to ``metadata["calibration"]["distortion"]``.

    The metadata may hold ``k1``, ``k2``, ``centre`` (or ``centre_yx``, ``[y, x]`` px) and
    ``norm_radius`` (or ``norm_radius_px``; for OpenCV / Brown coefficients in focal-normalised
    coordinates set it to the focal length in pixels).
    """
    from lfgraph_plugins.aberration.distortion import RadialDistortion  # kernels load when the stage runs

    cal = _calibration(metadata)
    k1 = params.k1 if params.k1 is not None else cal.get("k1")
    if k1 is None:
        raise ValueError(
            "distortion-correction: no coefficients — set params k1 (and k2) or the capture metadata "
            "calibration.distortion.k1"
        )
    k2 = params.k2 if params.k2 is not None else cal.get("k2", 0.0)
    centre = params.centre if params.centre is not None else cal.get("centre", cal.get("centre_yx"))
    radius = params.norm_radius if params.norm_radius is not None else cal.get("norm_radius", cal.get("norm_radius_px"))
    source = "params" if params.k1 is not None else "metadata calibration.distortion"
    return RadialDistortion.for_image(shape, k1=float(k1), k2=float(k2), centre=centre, norm_radius=radius), source


class DistortionCorrection(Stage):
    id = "distortion-correction"
    version = "2"
    metadata_keys = ("calibration",)
    description = (
        "Undistort every view with the radial model of eq. 4 (exact inverse resampling, one map for all "
        "views) and report R of eq. 23 at the nine Table-3 points."
    )
    Params = DistortionParams
    inputs = ("lf",)
    optional_inputs = ("calibration",)  # a camera-calibration store: its k1, k2, fx, cx, cy replace the params
    outputs = {
        "lf": LF_DIMS,
        "weight": WEIGHT_DIMS,
        "R_percent": ("point",),
        "point_distorted": ("point", "axis"),
        "point_undistorted": ("point", "axis"),
    }

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.aberration.distortion import (  # kernels load when the stage runs
            POINT_NAMES, measurement_points, relative_radial_distortion, undistort_views)

        ds = inputs["lf"]
        check_light_field(ds, what="input 'lf'")
        lf, weight, _, _ = lf_arrays(ds)
        shape = lf.shape[2:4]
        if "calibration" in inputs:
            model, source = calibrated_model(inputs["calibration"], shape)
        else:
            model, source = distortion_model(params, ctx.metadata, shape)
        out_lf, out_w = undistort_views(lf, model, interpolation=params.interpolation, weight=weight)
        pts = measurement_points(shape)
        r, pts_u = relative_radial_distortion(model, pts)
        data = {
            LF_VAR: (LF_DIMS, out_lf),
            "R_percent": (("point",), r),
            "point_distorted": (("point", "axis"), pts),
            "point_undistorted": (("point", "axis"), pts_u),
        }
        if out_w is not None:
            data[WEIGHT_VAR] = (WEIGHT_DIMS, out_w)
        coords = {k: ds[k].values for k in LF_DIMS}
        coords.update(point=np.arange(1, 10), axis=["y", "x"])
        attrs = {k: val for k, val in ds.attrs.items() if not str(k).startswith("lfgraph:")}
        attrs["distortion"] = json_attr({**model.as_attr(), "source": source, "interpolation": params.interpolation})
        attrs["measurement_points"] = list(POINT_NAMES)
        attrs["R_definition"] = "|p_d - p_ud| / |c - p_ud| * 100 at distorted points (paper eq. 23); 0 at the centre"
        return xr.Dataset(data, coords=coords, attrs=attrs)


def calibrated_model(cal: xr.Dataset, shape: tuple[int, int]):
    """The model of a ``camera-calibration`` store (OpenCV k1, k2 at radius unit fx), converted to half the diagonal."""
    from lfgraph_plugins.aberration.distortion import RadialDistortion

    k = np.asarray(cal["camera_matrix"].values, float)
    k1, k2 = (float(v) for v in cal["distortion"].values)
    size = [int(v) for v in cal.attrs.get("image_size", [shape[1], shape[0]])]
    if size != [shape[1], shape[0]]:
        raise ValueError(f"the calibration is of {size[0]}×{size[1]} views, these are {shape[1]}×{shape[0]}")
    model = RadialDistortion.from_opencv(shape, k1=k1, k2=k2, fx=k[0, 0], cx=k[0, 2], cy=k[1, 2])
    return model, (f"calibration (OpenCV k1 {k1:.5g}, k2 {k2:.5g} at radius unit fx {k[0, 0]:.2f} px, centre "
                   f"({k[0, 2]:.2f}, {k[1, 2]:.2f}); fy/fx − 1 = {k[1, 1] / k[0, 0] - 1:+.2e})")


class VignettingParams(Params):
    n_keep: Annotated[
        float | None, Field(ge=0, description="keep views with |u|, |v| ≤ n_keep (6: 15×15 → 13×13); null: no crop")
    ] = 6.0
    drop_border: Annotated[
        int | None, Field(ge=1, description="drop this many views on each side instead (1: 15×15 → 13×13, 9×9 → 7×7); "
                                           "overrides n_keep")
    ] = None
    threshold: Annotated[float, Field(gt=0, le=1, description="dim if mean / centre mean is below this")] = 0.9
    dehaze: Annotated[bool, Field(description="dark-channel dehaze before the gain (the paper's §2.2 step). Off by "
        "default: on the synthetic camera's dim views gain matching alone leaves 0.087 relative RMS error against "
        "the un-vignetted truth, the dehaze 0.20 (0.16 uncorrected; benchmarks/bench_dehaze.py)")] = False
    gain: Annotated[bool, Field(description="match a corrected view's mean luma to the centre view's")] = True
    patch: Annotated[int, Field(ge=1, description="dark-channel patch (odd)")] = 15
    omega: Annotated[float, Field(gt=0, le=1)] = 0.95
    top_fraction: Annotated[float, Field(gt=0, le=1, description="fraction of pixels for the atmospheric light")] = 0.001
    guided_radius: Annotated[int, Field(ge=1)] = 30
    guided_eps: Annotated[float, Field(gt=0)] = 1e-3
    t0: Annotated[float, Field(gt=0, le=1, description="transmission floor")] = 0.1


class VignettingCorrection(Stage):
    id = "vignetting-correction"
    version = "1"
    metadata_keys = ()
    description = (
        "Drop the border views (eq. 6), then gain-match the views still dimmer than the centre view (the paper's "
        "dark-channel dehaze first with dehaze: true)."
    )
    Params = VignettingParams
    inputs = ("lf",)
    outputs = {
        "lf": LF_DIMS,
        "weight": WEIGHT_DIMS,
        "dehazed": ("u", "v"),
        "mean_ratio_before": ("u", "v"),
        "mean_ratio_after": ("u", "v"),
        "gain": ("u", "v"),
    }

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.aberration.vignetting import border_keep, correct_dim_views  # kernels load at run

        ds = inputs["lf"]
        check_light_field(ds, what="input 'lf'")
        dropped: list[list[float]] = []
        n_keep = params.n_keep
        if params.drop_border is not None:
            n_keep = float(min(np.abs(ds["u"].values).max(), np.abs(ds["v"].values).max())) - params.drop_border
            if n_keep < 0:
                raise ValueError(f"vignetting-correction: cannot drop {params.drop_border} border view(s) on each "
                                 f"side of a {ds.sizes['u']}×{ds.sizes['v']} light field")
        if n_keep is not None:
            ku = border_keep(ds["u"].values, n_keep, dim="u")
            kv = border_keep(ds["v"].values, n_keep, dim="v")
            dropped = [
                [float(uu), float(vv)]
                for iu, uu in enumerate(ds["u"].values)
                for iv, vv in enumerate(ds["v"].values)
                if not (ku[iu] and kv[iv])
            ]
            n = n_keep
            ds = select_views(ds, u=(-n, n), v=(-n, n))
        lf, weight, u, v = lf_arrays(ds)
        if params.patch % 2 == 0:
            raise ValueError(f"vignetting-correction: patch must be odd, got {params.patch}")
        res = correct_dim_views(
            lf,
            u,
            v,
            threshold=params.threshold,
            use_dehaze=params.dehaze,
            gain=params.gain,
            dehaze_args={
                "patch": params.patch,
                "omega": params.omega,
                "top_fraction": params.top_fraction,
                "radius": params.guided_radius,
                "eps": params.guided_eps,
                "t0": params.t0,
            },
        )
        corrected = [[float(u[i]), float(v[j])] for i, j in np.argwhere(res["dim"])]
        data = {
            LF_VAR: (LF_DIMS, res["lf"]),
            "dehazed": (("u", "v"), res["dim"] & params.dehaze),
            "mean_ratio_before": (("u", "v"), res["ratio_before"]),
            "mean_ratio_after": (("u", "v"), res["ratio_after"]),
            "gain": (("u", "v"), res["gain"]),
        }
        if weight is not None:
            data[WEIGHT_VAR] = (WEIGHT_DIMS, weight)
        attrs = {k: val for k, val in ds.attrs.items() if not str(k).startswith("lfgraph:")}
        attrs["vignetting"] = json_attr(
            {
                "dropped_views": dropped,
                "corrected_views": corrected,
                "dehazed_views": corrected if params.dehaze else [],
                "centre_mean": float(res["centre_mean"]),
                "brightness": "mean Rec. 601 luma over all pixels of a view",
                "method": "dark-channel-prior dehaze (He et al.), then one scalar gain to the centre view's mean"
                if params.dehaze
                else "scalar gain to the centre view's mean",
            }
        )
        return xr.Dataset(data, coords={k: ds[k].values for k in LF_DIMS}, attrs=attrs)
