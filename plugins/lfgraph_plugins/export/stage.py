"""Stages ``export-png`` and ``plot-sharpness``: side files for people to look at."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import FOCAL_STACK_VAR, IMAGE_DIMS, LEGACY_FOCAL_STACK_VAR, FOCAL_STACK_DIMS
from lfgraph_plugins.export.listing import FILE_LISTING, file_listing

REFOCUSED_DIMS = ("roi",) + IMAGE_DIMS
EXPORTABLE = {"refocused": REFOCUSED_DIMS, "image": IMAGE_DIMS, FOCAL_STACK_VAR: FOCAL_STACK_DIMS}


def _labels(da: xr.DataArray, dim: str) -> list[str]:
    """The labels of ``dim`` as strings: its coordinate, else the indices."""
    return [str(x) for x in da[dim].values] if dim in da.coords else [str(i) for i in range(da.sizes[dim])]


def _coord(da: xr.DataArray, dim: str) -> np.ndarray:
    """The coordinate of ``dim``, else the indices as floats."""
    return da[dim].values if dim in da.coords else np.arange(da.sizes[dim], dtype=float)


class ExportPngParams(Params):
    transfer: Annotated[Literal["srgb", "linear"], Field(description="srgb: IEC 61966-2-1 curve; linear: clip only")] = "srgb"
    exposure: Annotated[float, Field(gt=0, description="multiplier before clipping to [0, 1]")] = 1.0
    bit_depth: Literal[8, 16] = 8
    variables: Annotated[
        list[Literal["refocused", "image", "focal_stack", "stack"]] | None,
        Field(description="which to write; null: all present ('stack': old name of focal_stack)"),
    ] = None
    label: Annotated[bool, Field(description="add a caption strip above each image: capture, ROI, α "
                                             "(the image's pixels are unchanged below it)")] = False


class ExportPng(Stage):
    id = "export-png"
    version = "2"  # 2: focal-stack files are named focal_stack_*.png
    metadata_keys = ()
    description = "Write refocused images (one PNG per ROI), an image and / or a focal stack as sRGB or linear PNGs."
    Params = ExportPngParams
    inputs = ("images",)
    outputs = FILE_LISTING

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.export.label import write_captioned_png  # kernels load when the stage runs
        from lfgraph_plugins.export.png import safe_name, write_png

        ds = inputs["images"]
        if LEGACY_FOCAL_STACK_VAR in ds.data_vars and FOCAL_STACK_VAR not in ds.data_vars:
            ds = ds.rename({LEGACY_FOCAL_STACK_VAR: FOCAL_STACK_VAR})  # a store written before the rename
        wanted = [FOCAL_STACK_VAR if v == LEGACY_FOCAL_STACK_VAR else v for v in params.variables or ()]
        wanted = list(dict.fromkeys(wanted)) or [v for v in EXPORTABLE if v in ds]
        if not wanted:
            raise ValueError(
                f"input 'images': nothing to export — no 'refocused' {REFOCUSED_DIMS}, 'image' {IMAGE_DIMS} "
                f"or '{FOCAL_STACK_VAR}' {FOCAL_STACK_DIMS} (has {sorted(ds.data_vars)})"
            )
        enc = {"transfer": params.transfer, "exposure": params.exposure, "bit_depth": params.bit_depth}
        files: list[str] = []
        for var in wanted:
            if var not in ds:
                raise ValueError(f"input 'images': no variable {var!r} to export (has {sorted(ds.data_vars)})")
            da = ds[var]
            if tuple(da.dims) != EXPORTABLE[var]:
                raise ValueError(f"input 'images': {var!r} has dims {da.dims}, expected {EXPORTABLE[var]}")
            values = np.asarray(da.values, dtype=np.float32)
            if var == "image":
                labels = [None]
                values = values[None]
                captions = [ctx.capture]
            elif var == "refocused":
                labels = _labels(da, "roi")
                alphas = ds["alpha_refined"].values if "alpha_refined" in ds else [np.nan] * len(labels)
                captions = [f"{ctx.capture} · {roi} · α = {a:+.3f}" if np.isfinite(a) else f"{ctx.capture} · {roi}"
                            for roi, a in zip(labels, alphas)]
            else:
                alphas = _coord(da, "alpha")
                labels = [f"{i:03d}_alpha{a:+.3f}" for i, a in enumerate(alphas)]
                captions = [f"{ctx.capture} · focal stack · α = {a:+.3f}" for a in alphas]
            for label, caption, img in zip(labels, captions, values):
                name = f"{var}.png" if label is None else f"{var}_{safe_name(label)}.png"
                if name in files:
                    raise ValueError(f"input 'images': two {var!r} images map to the file name {name!r}")
                if params.label:
                    write_captioned_png(ctx.artifact(name), img, caption, **enc)
                else:
                    write_png(ctx.artifact(name), img, **enc)
                files.append(name)
        return file_listing(ctx, files, {"encoding": enc, "captioned": params.label})


class PlotSharpnessParams(Params):
    file_name: Annotated[str, Field(pattern=r"^[A-Za-z0-9._+-]+\.png$")] = "sharpness.png"
    metric_label: str | None = None


def _ground_truth(metadata, names) -> dict[str, float]:
    objects = ((metadata or {}).get("ground_truth") or {}).get("objects") or {}
    out = {}
    for name in names:
        entry = objects.get(name)
        if isinstance(entry, dict) and entry.get("alpha") is not None:
            out[name] = float(entry["alpha"])
    return out


class PlotSharpness(Stage):
    id = "plot-sharpness"
    version = "2"
    metadata_keys = ("ground_truth",)
    description = "PNG of sharpness vs α per ROI with the chosen α (and ground-truth α from the catalog) marked."
    Params = PlotSharpnessParams
    inputs = ("search",)
    outputs = FILE_LISTING

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.export.plot import FocusCurves, plot_sharpness  # kernels load when the stage runs

        ds = inputs["search"]
        if "sharpness" not in ds:
            raise ValueError(f"input 'search': no variable 'sharpness' (roi, alpha) (has {sorted(ds.data_vars)})")
        sh = ds["sharpness"]
        if set(sh.dims) != {"roi", "alpha"}:
            raise ValueError(f"input 'search': 'sharpness' has dims {sh.dims}, expected ('roi', 'alpha')")
        sh = sh.transpose("roi", "alpha")
        names, alphas = _labels(sh, "roi"), _coord(sh, "alpha")

        def per_roi(var):
            if var not in ds:
                return None
            da = ds[var]
            if tuple(da.dims) != ("roi",):
                raise ValueError(f"input 'search': {var!r} has dims {da.dims}, expected ('roi',)")
            return np.asarray(da.values, dtype=float)

        # alpha-search already resolved each ROI's truth (a gt_alpha map, the input's or the
        # catalog's ground_truth); the catalog metadata covers searches without alpha_truth
        truth = per_roi("alpha_truth")
        gt = _ground_truth(ctx.metadata, names)
        if truth is not None:
            gt.update({n: float(t) for n, t in zip(names, truth) if np.isfinite(t)})
        best = per_roi("alpha_best")
        fine_a = fine_s = None
        if best is not None and "sharpness_fine" in ds and set(ds["sharpness_fine"].dims) == {"roi", "refine_offset"}:
            fine = ds["sharpness_fine"].transpose("roi", "refine_offset")
            fine_s = np.asarray(fine.values, dtype=float)
            fine_a = best[:, None] + np.asarray(fine["refine_offset"].values, dtype=float)[None, :]
        described = str(ds.attrs.get("metric", ""))
        label = params.metric_label or ("Tenengrad (eq. 12)" if "tenengrad" in described.lower() or not described else described)
        curves = FocusCurves(names=names, alphas=alphas, sharpness=sh.values, alpha_best=best,
                             alpha_refined=per_roi("alpha_refined"), fine_alphas=fine_a, fine_sharpness=fine_s)
        plot_sharpness(ctx.artifact(params.file_name), curves, ground_truth=gt, title=f"{ctx.capture}: sharpness vs α",
                       metric=label)
        return file_listing(ctx, [params.file_name], {"ground_truth_alpha": gt})
