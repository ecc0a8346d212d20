"""Stage ``html-report``: gather any nodes' tables, plots and images into one HTML page.

It is generic over its inputs (any names): small numeric variables become tables,
``(roi, alpha)`` curves become plots, ``(…, y, x[, channel])`` images become thumbnails, and
every input's store size and compute time form the size/time table (the paper's Table 10).
"""

from __future__ import annotations

import numpy as np
from html import unescape as html_unescape
import xarray as xr

from lfgraph import Params, Stage
from lfgraph.model import (ATTR_SECONDS, ATTR_STAGE, ATTR_STORE_BYTES, LF_VAR, centre_index_of_offsets,
                           centre_view_index)
from lfgraph_plugins.report.html import Section, fmt, line_plot, png_bytes, render_html

MAX_TABLE_CELLS = 600


class ReportParams(Params):
    title: str = "lfgraph report"
    thumbnail_width: int = 420


class HtmlReport(Stage):
    id = "html-report"
    version = "2"
    description = "One offline HTML page of tables, sharpness plots, depth images and a size/time table."
    Params = ReportParams
    variadic_inputs = True
    outputs = {"sections": ("section",)}

    def run(self, inputs, params, ctx):
        sections = [_size_time_section(inputs)]
        for name, ds in inputs.items():
            sections.append(_input_section(name, ds, width=params.thumbnail_width))
        page = render_html(f"{params.title} — {ctx.capture}", sections)
        path = ctx.artifact("report.html")
        path.write_text(page, encoding="utf-8")
        return xr.Dataset({"sections": ("section", [s.title for s in sections])},
                          attrs={"report": str(path)})

    def summarize(self, ds, ctx):
        return [f"report {ds.attrs['report']}"]


def _size_time_section(inputs: dict[str, xr.Dataset]) -> Section:
    rows = []
    for name, ds in inputs.items():
        size = ds.attrs.get(ATTR_STORE_BYTES)
        shape = " × ".join(str(n) for n in ds[LF_VAR].shape) if LF_VAR in ds else ""
        rows.append([fmt(name), fmt(ds.attrs.get(ATTR_STAGE, "")), fmt(shape),
                     fmt(f"{size / 2**20:.2f}" if size is not None else "—"),
                     fmt(ds.attrs.get(ATTR_SECONDS, float("nan")))])
    return Section("Size and time of each input (Table 10 analogue)",
                   tables=[("store size on disk (MiB) and compute time (s)",
                            ["node", "stage", "light field shape", "MiB", "seconds"], rows)])


def _input_section(name: str, ds: xr.Dataset, *, width: int) -> Section:
    sec = Section(f"{name} ({ds.attrs.get(ATTR_STAGE, '?')})")
    by_dim: dict[str, list[str]] = {}  # 1-D variables sharing a dim form one table
    for var_name, var in ds.data_vars.items():
        dims = var.dims
        if dims == ("roi", "alpha"):
            sec.figures.append(_sharpness_plot(ds, var_name))
        elif dims[-3:] in (("y", "x", "channel"),) or dims[-2:] == ("y", "x"):
            sec.figures += _thumbnails(var_name, var, width=width)
        elif var.ndim == 1 and var.size <= MAX_TABLE_CELLS and var.dtype.kind in "fiub":
            by_dim.setdefault(dims[0], []).append(var_name)
        elif var.ndim in (0, 2) and var.size <= MAX_TABLE_CELLS and var.dtype.kind in "fiub":
            sec.tables.append(_table(var_name, var))
    for dim, names in by_dim.items():
        labels = _labels(ds[names[0]], dim)
        rows = [[fmt(lbl)] + [fmt(ds[n].values[i]) for n in names] for i, lbl in enumerate(labels)]
        sec.tables.insert(0, (f"per {dim}", [dim] + names, rows))
    return sec


def _labels(var: xr.DataArray, dim: str) -> list:
    if dim in var.coords:
        return [v.item() if hasattr(v, "item") else v for v in var[dim].values]
    return list(range(var.sizes[dim]))


def _table(name: str, var: xr.DataArray):
    values = np.asarray(var.values)
    if var.ndim == 0:
        return name, ["value"], [[fmt(values.item())]]
    rows_dim, col_dim = var.dims
    labels = _labels(var, rows_dim)
    cols = [html_unescape(fmt(c)) for c in _labels(var, col_dim)]
    return name, [rows_dim] + cols, [[fmt(lbl)] + [fmt(v) for v in row] for lbl, row in zip(labels, values)]


def _sharpness_plot(ds: xr.Dataset, var_name: str):
    var = ds[var_name]
    series = {str(r): np.asarray(var.sel(roi=r).values, float) for r in var["roi"].values}
    marks = None
    if "alpha_refined" in ds:
        marks = {str(r): float(ds["alpha_refined"].sel(roi=r)) for r in var["roi"].values}
    png = line_plot(np.asarray(var["alpha"].values, float), series, xlabel="α (px per view)",
                    ylabel=var_name, marks=marks, title=f"{var_name} vs α")
    return f"{var_name} vs α (dashed: refined α)", png


def _thumbnails(name: str, var: xr.DataArray, *, width: int):
    import cv2

    lead = [d for d in var.dims if d not in ("y", "x", "channel")]
    if lead and lead[0] == "u" and "v" in lead:  # a light field: show its centre view
        iu, iv = (centre_index_of_offsets(var[d].values) if d in var.coords else centre_view_index(var.sizes[d])
                  for d in ("u", "v"))
        var = var.isel(u=iu, v=iv)
        lead = []
    items = []
    if not lead:
        items = [(name, var)]
    elif len(lead) == 1 and var.sizes[lead[0]] <= 24:
        dim = lead[0]
        labels = var[dim].values if dim in var.coords else range(var.sizes[dim])
        items = [(f"{name} {dim}={lbl}", var.isel({dim: i})) for i, lbl in enumerate(labels)]
    out = []
    for caption, img in items:
        arr = np.asarray(img.values, np.float32)
        if arr.ndim != 2 and arr.ndim != 3:
            continue
        scale = min(1.0, width / arr.shape[1])
        if scale < 1:
            arr = cv2.resize(arr, (int(arr.shape[1] * scale), int(arr.shape[0] * scale)), interpolation=cv2.INTER_AREA)
            if arr.ndim == 2 and img.ndim == 3:
                arr = arr[..., None]
        out.append((caption, png_bytes(arr)))
    return out
