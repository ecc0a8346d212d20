"""Kernel: the per-ROI figures of a capture card — what each means, its unit, which way is better.

Inputs are recognised by their variables (not their node names): an ``alpha-search`` output
(``sharpness`` (roi, alpha), ``alpha_refined``), a ``biqa`` output (``metrics`` (roi, metric)),
a ``biqa-diff`` output (``diff_percent`` (roi, metric)) and an ``fr-iqa`` output (``psnr``,
``ssim`` per roi).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph_plugins.report.html import Column, fmt

UP, DOWN = "↑", "↓"

#: metric → (short label, unit, better, definition). Tenengrad etc. are in squared / plain units
#: of the image's linear intensity (the light field's data units, 1 = white).
METRICS: dict[str, tuple[str, str, str, str]] = {
    "tenengrad": ("T", "intensity²", UP, "Tenengrad: mean Sobel gx²+gy² over the ROI luma (paper eq. 12)"),
    "gradient": ("G", "intensity", UP, "mean Sobel gradient magnitude over the ROI luma"),
    "lov": ("δ", "intensity²", UP, "variance of the Laplacian of the ROI luma"),
    "intensity": ("In", "intensity", UP, "mean Rec. 601 luma over the ROI"),
}


def column(label: str, unit: str, better: str | None, tip: str) -> Column:
    """A header cell ``label [unit] ↑`` with a tooltip saying what it is and which way is better."""
    text = label + (f" [{unit}]" if unit else "") + (f" {better}" if better else "")
    hint = {UP: "higher is better", DOWN: "lower is better"}.get(better or "", "")
    return text, f"{tip} ({hint})" if hint else tip


def is_search(ds: xr.Dataset) -> bool:
    return "sharpness" in ds and tuple(ds["sharpness"].dims) == ("roi", "alpha") and "alpha_refined" in ds


def _per_roi(ds: xr.Dataset, var: str, names: list[str]) -> list[float]:
    rois = [str(r) for r in ds["roi"].values]
    vals = np.asarray(ds[var].values, float)
    return [float(vals[rois.index(n)]) if n in rois else float("nan") for n in names]


def _per_roi_metric(ds: xr.Dataset, var: str, names: list[str]) -> dict[str, list[float]]:
    rois = [str(r) for r in ds["roi"].values]
    metrics = [str(m) for m in ds["metric"].values]
    vals = np.asarray(ds[var].transpose("roi", "metric").values, float)
    return {m: [float(vals[rois.index(n), j]) if n in rois else float("nan") for n in names]
            for j, m in enumerate(metrics)}


def quality_columns(inputs: dict[str, xr.Dataset], names: list[str], search: xr.Dataset) -> tuple[list[Column], list[list[float]], list[str]]:
    """Columns and values of the quality table (one row per ROI), and which inputs fed it.

    Returns
    -------
    (header, columns, used)
        ``header`` without the ROI column; ``columns[k][i]`` the value of column ``k`` for ROI
        ``names[i]``; ``used`` the input names shown.
    """
    header: list[Column] = []
    cols: list[list[float]] = []
    used: list[str] = []
    refined = _per_roi(search, "alpha_refined", names)
    header.append(column("α", "px/view", None, "refined best-focus α (Tenengrad peak, sub-step parabola)"))
    cols.append(refined)
    if "alpha_truth" in search:
        truth = _per_roi(search, "alpha_truth", names)
        if np.isfinite(truth).any():
            header += [column("α truth", "px/view", None, "ground-truth α of the object (scene geometry)"),
                       column("|α − truth|", "px/view", DOWN, "error of the α found")]
            cols += [truth, [abs(a - t) for a, t in zip(refined, truth)]]
    for name, ds in inputs.items():
        if "metrics" in ds and tuple(ds["metrics"].dims) == ("roi", "metric"):
            for metric, vals in _per_roi_metric(ds, "metrics", names).items():
                label, unit, better, tip = METRICS.get(metric, (metric, "", None, metric))
                header.append(column(f"{label} ({name})", unit, better, tip))
                cols.append(vals)
            used.append(name)
        elif "diff_percent" in ds and tuple(ds["diff_percent"].dims) == ("roi", "metric"):
            for metric, vals in _per_roi_metric(ds, "diff_percent", names).items():
                label = METRICS.get(metric, (metric,))[0]
                header.append(column(f"Diff % {label} ({name})", "%", UP,
                                     f"paper eq. 13: (M_test − M_orig) / M_orig × 100 of {metric}; "
                                     "positive: the test light field gives the sharper / brighter image"))
                cols.append(vals)
            used.append(name)
        elif "psnr" in ds and "ssim" in ds and ds["psnr"].dims == ("roi",):
            header += [column(f"PSNR ({name})", "dB", UP, "PSNR of the ROI against the reference refocus"),
                       column(f"SSIM ({name})", "", UP, "SSIM of the ROI against the reference refocus (1 = identical)")]
            cols += [_per_roi(ds, "psnr", names), _per_roi(ds, "ssim", names)]
            used.append(name)
    return header, cols, used


def quality_rows(names: list[str], cols: list[list[float]]) -> list[list[str]]:
    """Formatted rows: ROI name, then each column's value."""
    return [[fmt(n)] + [fmt(c[i]) for c in cols] for i, n in enumerate(names)]
