"""Stages ``lenslet-naive-compare`` and ``contact-sheet``: checks of a lenslet decode a person can read."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import (ATTR_GRID, ATTR_RAW_BAYER, ATTR_RAW_BLACK, ATTR_RAW_WHITE, DARK_VAR, IMAGE_DIMS,
                           RAW_VAR, WHITE_VAR, centre_view_index, json_attr, lf_arrays)
from lfgraph.params import ROI
from lfgraph_plugins.decode.stage import Level, parse_grid
from lfgraph_plugins.export.listing import FILE_LISTING, file_listing


KINDS = ("central", "naive", "views_mean")
KIND_LABELS = {"central": "central view", "naive": "naive average", "views_mean": "mean of views"}
METRIC = "tenengrad (seed paper eq. 12) of the luma divided by its mean over the region (exposure-free)"


class NaiveCompareParams(Params):
    radius_fraction: Annotated[float, Field(gt=0, le=0.75)] = Field(
        0.4, description="radius of the averaged disk around each lenslet centre, in lenslet pitches")
    region: ROI | None = Field(
        None, description="[y0, y1, x0, x1] compared; default the catalog metadata 'compare_roi', else the image "
                          "less `border` pixels")
    border: Annotated[int, Field(ge=0)] = Field(2, description="pixels left out on each side by the default region")
    rois: dict[str, ROI] | None = Field(None, description="regions also scored; default the catalog metadata 'rois'")
    white_floor: Annotated[float, Field(gt=0, lt=1)] = Field(0.05, description="as lenslet-decode's white_floor")
    black_level: Level | None = Field(None, description="as lenslet-decode's override (default: the raw's)")
    white_level: Level | None = Field(None, description="as lenslet-decode's override (default: the raw's)")


class LensletNaiveCompare(Stage):
    id = "lenslet-naive-compare"
    version = "1"
    metadata_keys = ("compare_roi", "rois")
    description = (
        "Compare a decode's central view with the naive per-lenslet average of the devignetted raw (one pixel "
        "per lenslet, the mean of its micro-image) and with the mean of all views, by exposure-free Tenengrad."
    )
    Params = NaiveCompareParams
    inputs = ("raw", "lf")
    outputs = {"images": ("kind",) + IMAGE_DIMS, "tenengrad": ("kind",), "tenengrad_roi": ("roi", "kind")}

    def run(self, inputs, params: NaiveCompareParams, ctx) -> xr.Dataset:
        # kernels load when the stage runs
        from lfgraph_plugins.decode.dehex import output_width
        from lfgraph_plugins.decode.models import needs_squaring
        from lfgraph_plugins.decode_check.compare import compare_sharpness, default_region, views_mean
        from lfgraph_plugins.decode_check.naive import naive_lenslet_image, sensor_image

        raw_ds, lf_ds = inputs["raw"], inputs["lf"]
        if RAW_VAR not in raw_ds:
            raise ValueError(f"input 'raw': no variable {RAW_VAR!r} (has {sorted(raw_ds.data_vars)})")
        if ATTR_GRID not in lf_ds.attrs:
            raise ValueError(f"input 'lf': no {ATTR_GRID!r} attr (expected the output of stage lenslet-decode)")
        grid = parse_grid(lf_ds.attrs[ATTR_GRID], what="input 'lf'")
        lf, weight, _, _ = lf_arrays(lf_ds)
        info = dict(lf_ds.attrs.get("decode") or {})
        ny, nx = lf.shape[2:4]
        if ny != grid.n_rows:
            raise ValueError(f"input 'lf': {ny} rows of views but its {ATTR_GRID!r} has {grid.n_rows} lenslet rows")
        bayer = info.get("bayer", raw_ds.attrs.get(ATTR_RAW_BAYER, "mono"))
        white = np.asarray(raw_ds[WHITE_VAR].values) if WHITE_VAR in raw_ds else None
        wattrs = raw_ds[WHITE_VAR].attrs if white is not None else {}
        image = sensor_image(
            np.asarray(raw_ds[RAW_VAR].values), white=white,
            dark=np.asarray(raw_ds[DARK_VAR].values) if DARK_VAR in raw_ds else None,
            bayer=None if bayer in ("mono", "RGB") else bayer,
            black_level=params.black_level if params.black_level is not None else raw_ds.attrs.get(ATTR_RAW_BLACK, 0.0),
            white_level=params.white_level if params.white_level is not None else raw_ds.attrs.get(ATTR_RAW_WHITE),
            white_levels=((wattrs[ATTR_RAW_BLACK], wattrs[ATTR_RAW_WHITE])
                          if ATTR_RAW_BLACK in wattrs and ATTR_RAW_WHITE in wattrs else None),
            white_floor=params.white_floor,
        )
        if image.shape[2] != lf.shape[4]:
            raise ValueError(f"input 'raw' gives {image.shape[2]} channel(s) but input 'lf' has {lf.shape[4]}")
        x_scale = float(info.get("x_scale", grid.pitch_x / grid.pitch_y))
        squared = bool(info["squared_pixels"]) if "squared_pixels" in info else needs_squaring(grid, x_scale=x_scale)
        if nx != (output_width(grid.n_cols, x_scale=x_scale) if squared else grid.n_cols):
            raise ValueError(f"input 'lf': {nx} columns do not match its {ATTR_GRID!r} ({grid.n_cols} lenslet columns)")
        radius = params.radius_fraction * grid.pitch_x
        naive = naive_lenslet_image(image, grid=grid, radius=radius, squared=squared, x_scale=x_scale, n_out=nx)
        cu, cv = centre_view_index(lf.shape[0]), centre_view_index(lf.shape[1])
        images = {"central": lf[cu, cv], "naive": naive, "views_mean": views_mean(lf, weight=weight)}
        region = params.region or ctx.metadata.get("compare_roi") or default_region((ny, nx), border=params.border)
        rois = params.rois if params.rois is not None else dict(ctx.metadata.get("rois") or {})
        try:
            overall, per_roi = compare_sharpness(images, region=region, rois=rois)
        except ValueError as err:
            raise ValueError(f"lenslet-naive-compare on capture {ctx.capture!r}: {err}") from None
        names = list(per_roi)
        attrs: dict[str, Any] = {
            "metric": METRIC,
            "region": [int(c) for c in region],
            "rois": {k: [int(c) for c in v] for k, v in rois.items()},
            "central_view": {"u": float(lf_ds["u"].values[cu]), "v": float(lf_ds["v"].values[cv])},
            "naive": {"radius_px": radius, "radius_fraction": params.radius_fraction,
                      "image": "dark/black removed, ÷ white image, demosaiced; mean of the pixels within radius "
                               "of each lenslet centre" + ("; de-hexed as the decode" if squared else "")},
            "ratio_central_naive": overall["central"] / overall["naive"],
            "ratio_central_views_mean": overall["central"] / overall["views_mean"],
        }
        return xr.Dataset(
            {
                "images": (("kind",) + IMAGE_DIMS, np.stack([np.asarray(images[k], np.float32) for k in KINDS])),
                "tenengrad": (("kind",), np.array([overall[k] for k in KINDS])),
                "tenengrad_roi": (("roi", "kind"), np.array([[per_roi[r][k] for k in KINDS] for r in names]).reshape(-1, 3)),
            },
            coords={"kind": list(KINDS), "roi": names, "y": lf_ds["y"].values, "x": lf_ds["x"].values,
                    "channel": lf_ds["channel"].values},
            attrs=json_attr(attrs),
        )

    def summarize(self, ds, ctx):
        t = {k: float(ds["tenengrad"].sel(kind=k)) for k in KINDS}
        lines = [f"Tenengrad central view {t['central']:.3f} vs naive lenslet average {t['naive']:.3f} "
                 f"(×{t['central'] / t['naive']:.2f}), mean of views {t['views_mean']:.3f} "
                 f"(×{t['central'] / t['views_mean']:.2f}) over {ds.attrs.get('region')}"]
        for name in ds["roi"].values:
            c, n = (float(ds["tenengrad_roi"].sel(roi=name, kind=k)) for k in ("central", "naive"))
            lines.append(f"  {name}: central {c:.3f} vs naive {n:.3f} (×{c / n:.2f})")
        return lines


class ContactSheetParams(Params):
    every: Annotated[int, Field(ge=1)] = Field(1, description="show every n-th view along u and v (centre kept)")
    max_width: Annotated[int, Field(ge=200)] = Field(3000, description="widest PNG, px")
    min_view_width: Annotated[int, Field(ge=1)] = Field(96, description="views narrower are enlarged (nearest)")
    gamma: Annotated[float, Field(gt=0)] = 2.2
    percentile: Annotated[float, Field(gt=50, le=100)] = Field(99.5, description="display white point")
    white_balance: Literal["none", "grey-world"] = Field(
        "none", description="display only (stores are unchanged): 'grey-world' equalises the central view's channel "
                            "means — it tints foliage scenes purple, so camera RGB is the default")


class ContactSheet(Stage):
    id = "contact-sheet"
    version = "1"
    metadata_keys = ()
    description = (
        "PNGs for people: the decoded views as a contact sheet (views.png), the central view beside the naive "
        "lenslet average (compare.png) and the images refocused at each ROI's α with the ROI drawn (refocused.png)."
    )
    Params = ContactSheetParams
    inputs = ("lf",)
    optional_inputs = ("compare", "search")
    outputs = FILE_LISTING

    def run(self, inputs, params: ContactSheetParams, ctx) -> xr.Dataset:
        from lfgraph_plugins.decode.contact import contact_sheet  # kernels load when the stage runs
        from lfgraph_plugins.decode_check.sheets import grey_world_gains

        lf, weight, _, _ = lf_arrays(inputs["lf"])
        cu, cv = centre_view_index(lf.shape[0]), centre_view_index(lf.shape[1])
        gains = np.ones(lf.shape[4], np.float32)
        if params.white_balance == "grey-world":
            gains = grey_world_gains(lf[cu, cv], weight=None if weight is None else weight[cu, cv])
        if not np.allclose(gains, 1.0):
            lf = lf * gains  # display copy: the input is not modified
        display = {"gamma": params.gamma, "percentile": params.percentile}
        files = ["views.png"]
        contact_sheet(lf, ctx.artifact("views.png"), every=params.every, max_width=params.max_width,
                      min_view_width=params.min_view_width, **display)
        if "compare" in inputs:
            files.append(self._compare_png(inputs["compare"], gains, params, ctx))
        if "search" in inputs:
            files.append(self._refocused_png(inputs["search"], gains, params, ctx))
        return file_listing(ctx, files, {"display_gains": gains.tolist(), "white_balance": params.white_balance,
                                     "views": [int(lf.shape[0]), int(lf.shape[1])]})

    @staticmethod
    def _compare_png(ds: xr.Dataset, gains, params, ctx) -> str:
        from lfgraph_plugins.decode_check.sheets import labelled_panel

        if "images" not in ds or tuple(ds["images"].dims) != ("kind",) + IMAGE_DIMS:
            raise ValueError("input 'compare': expected 'images' (kind, y, x, channel) from stage lenslet-naive-compare")
        kinds = [str(k) for k in ds["kind"].values]
        values = np.asarray(ds["images"].values, np.float32) * gains
        score = {k: float(ds["tenengrad"].sel(kind=k)) for k in kinds} if "tenengrad" in ds else {}
        panels = [(KIND_LABELS.get(k, k) + (f": Tenengrad {score[k]:.2f}" if k in score else ""), img)
                  for k, img in zip(kinds, values)]
        region = ds.attrs.get("region")
        boxes = [[region]] * len(panels) if region else None
        labelled_panel(panels, ctx.artifact("compare.png"), boxes=boxes, max_width=params.max_width,
                       gamma=params.gamma, percentile=params.percentile)
        return "compare.png"

    @staticmethod
    def _refocused_png(ds: xr.Dataset, gains, params, ctx) -> str:
        from lfgraph_plugins.decode_check.sheets import labelled_panel

        if "refocused" not in ds or tuple(ds["refocused"].dims) != ("roi",) + IMAGE_DIMS:
            raise ValueError("input 'search': expected 'refocused' (roi, y, x, channel) from stage alpha-search")
        names = [str(r) for r in ds["roi"].values]
        alphas = ds["alpha_refined"].values if "alpha_refined" in ds else [np.nan] * len(names)
        bounds = ds["roi_bounds"].values.tolist() if "roi_bounds" in ds else [None] * len(names)
        images = np.asarray(ds["refocused"].values, np.float32) * gains
        panels = [(f"{n}: alpha {a:+.2f}", img) for n, a, img in zip(names, alphas, images)]
        boxes = [[b] if b else [] for b in bounds]
        labelled_panel(panels, ctx.artifact("refocused.png"), boxes=boxes, max_width=params.max_width,
                       gamma=params.gamma, percentile=params.percentile)
        return "refocused.png"

    def summarize(self, ds, ctx):
        return [f"wrote {', '.join(ds.attrs.get('files', []))} in {ds.attrs.get('artifact_dir', '?')}"]
