"""Stages ``biqa``, ``biqa-diff`` and ``fr-iqa``: the paper's quality assessment (§2.3)."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import json_attr
from lfgraph_plugins.quality.images import IMAGE_VAR, RoiImages, image_variable, known_rois, roi_images

METRIC_DEFINITIONS = {
    "tenengrad": "mean of Sobel gx²+gy² over the ROI luma (eq. 12, ref. 68)",
    "lov": "population variance of the 4-neighbour Laplacian of the ROI luma (ref. 71)",
    "gradient": "mean Sobel magnitude sqrt(gx²+gy²) over the ROI luma (ref. 72)",
    "intensity": "mean Rec. 601 luma over the ROI, data units",
}


class Biqa(Stage):
    id = "biqa"
    version = "1"
    metadata_keys = ("rois",)
    description = "Blind IQA per ROI: Tenengrad, variance of Laplacian, gradient magnitude, mean intensity."
    inputs = ("images",)
    outputs = {"metrics": ("roi", "metric")}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.quality.metrics import BIQA_METRICS, biqa_metrics  # kernels load when the stage runs

        imgs = roi_images(inputs["images"], what="input 'images'", metadata=ctx.metadata)
        values = np.stack([biqa_metrics(imgs.window(i)) for i in range(len(imgs.names))])
        return xr.Dataset(
            {"metrics": (("roi", "metric"), values)},
            coords={"roi": list(imgs.names), "metric": list(BIQA_METRICS)},
            attrs=json_attr(
                {"rois": imgs.windows, "source_variable": imgs.variable, "metric_definitions": METRIC_DEFINITIONS}
            ),
        )


def _metrics(ds: xr.Dataset, what: str) -> xr.DataArray:
    if "metrics" not in ds:
        raise ValueError(f"{what}: no variable 'metrics' (a biqa output; has {sorted(ds.data_vars)})")
    da = ds["metrics"]
    if set(da.dims) != {"roi", "metric"}:
        raise ValueError(f"{what}: 'metrics' has dims {da.dims}, expected ('roi', 'metric')")
    return da.transpose("roi", "metric")


class BiqaDiff(Stage):
    id = "biqa-diff"
    version = "1"
    metadata_keys = ()
    description = "Paper eq. 13: Diff % = (M_test − M_orig)/M_orig × 100 per ROI and metric (NaN where M_orig = 0)."
    inputs = ("original", "test")
    outputs = {"diff_percent": ("roi", "metric"), "original": ("roi", "metric"), "test": ("roi", "metric")}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.quality.metrics import diff_percent  # kernels load when the stage runs

        orig = _metrics(inputs["original"], "input 'original'")
        test = _metrics(inputs["test"], "input 'test'")
        for dim in ("roi", "metric"):
            a, b = [str(x) for x in orig[dim].values], [str(x) for x in test[dim].values]
            if sorted(a) != sorted(b):
                raise ValueError(f"biqa-diff: input 'original' has {dim}s {a} but input 'test' has {b}")
        test = test.sel(roi=orig["roi"].values, metric=orig["metric"].values)
        diff = diff_percent(test.values, orig.values)
        rows, cols = np.nonzero(np.isnan(diff))
        undefined = [[str(orig["roi"].values[r]), str(orig["metric"].values[c])] for r, c in zip(rows, cols)]
        dims = ("roi", "metric")
        return xr.Dataset(
            {
                "diff_percent": (dims, diff),
                "original": (dims, orig.values.astype(np.float64)),
                "test": (dims, test.values.astype(np.float64)),
            },
            coords={"roi": orig["roi"].values, "metric": orig["metric"].values},
            attrs=json_attr({"definition": "(M_test - M_orig) / M_orig * 100 (paper eq. 13)", "undefined": undefined}),
        )


class FrIqaParams(Params):
    data_range: Annotated[float, Field(gt=0, description="span of valid values: 1.0 for linear [0, 1] data")] = 1.0


def _index(side: RoiImages, name: str) -> int:
    return 0 if side.variable == IMAGE_VAR else side.names.index(name)


class FrIqa(Stage):
    id = "fr-iqa"
    version = "1"
    metadata_keys = ("rois",)
    description = "Full-reference IQA per ROI window and over the full image: PSNR (dB) and SSIM, explicit data_range."
    Params = FrIqaParams
    inputs = ("reference", "test")
    outputs = {"psnr": ("roi",), "ssim": ("roi",), "psnr_full": ("roi",), "ssim_full": ("roi",)}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.quality.friqa import SSIM_SIGMA, psnr, ssim  # kernels load when the stage runs

        ref_ds, tst_ds = inputs["reference"], inputs["test"]
        rv, tv = image_variable(ref_ds, "input 'reference'"), image_variable(tst_ds, "input 'test'")
        ra, ta = ref_ds[rv], tst_ds[tv]
        if ra.shape[-3:] != ta.shape[-3:] or (rv == tv != IMAGE_VAR and ra.shape != ta.shape):
            raise ValueError(
                f"fr-iqa: reference {rv!r} has shape {tuple(ra.shape)} {tuple(ra.dims)} but test {tv!r} "
                f"has shape {tuple(ta.shape)} {tuple(ta.dims)}"
            )
        ref = roi_images(
            ref_ds, what="input 'reference'", metadata=ctx.metadata,
            fallback=known_rois(tst_ds, what="input 'test'"),
        )
        tst = roi_images(tst_ds, what="input 'test'", metadata=ctx.metadata, fallback=ref.windows)
        if ref.variable != IMAGE_VAR and tst.variable != IMAGE_VAR and sorted(ref.names) != sorted(tst.names):
            raise ValueError(f"fr-iqa: reference has ROIs {list(ref.names)} but test has {list(tst.names)}")
        names = tst.names if ref.variable == IMAGE_VAR and tst.variable != IMAGE_VAR else ref.names
        windows = {n: ref.windows.get(n, tst.windows.get(n)) for n in names}
        dr = params.data_range
        out = {k: np.empty(len(names)) for k in ("psnr", "ssim", "psnr_full", "ssim_full")}
        full_cache: dict[tuple[int, int], tuple[float, float]] = {}
        for k, name in enumerate(names):
            ri, ti = _index(ref, name), _index(tst, name)
            y0, y1, x0, x1 = windows[name]
            a, b = ref.images[ri], tst.images[ti]
            wa, wb = a[y0:y1, x0:x1], b[y0:y1, x0:x1]
            out["psnr"][k] = psnr(wa, wb, data_range=dr)
            try:
                out["ssim"][k] = ssim(wa, wb, data_range=dr)
            except ValueError as exc:
                raise ValueError(f"fr-iqa: ROI {name!r} = {windows[name]}: {exc}") from None
            if (ri, ti) not in full_cache:
                full_cache[(ri, ti)] = (psnr(a, b, data_range=dr), ssim(a, b, data_range=dr))
            out["psnr_full"][k], out["ssim_full"][k] = full_cache[(ri, ti)]
        return xr.Dataset(
            {key: (("roi",), val) for key, val in out.items()},
            coords={"roi": list(names)},
            attrs=json_attr(
                {
                    "rois": windows,
                    "data_range": dr,
                    "psnr": "10*log10(data_range^2/MSE), MSE over all pixels and channels; inf if identical",
                    "ssim": f"skimage structural_similarity, Gaussian window sigma={SSIM_SIGMA}, "
                    "population covariance, mean of per-channel SSIM",
                    "reference_variable": ref.variable,
                    "test_variable": tst.variable,
                }
            ),
        )
