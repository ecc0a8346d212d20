"""Kernel: the blocks of a report page — one capture's card and sections, the paper tables the
``paper`` parameter maps, and a generic section per other input (small numeric variables as
tables, ``(…, y, x[, channel])`` images as thumbnails)."""

from __future__ import annotations

from html import unescape as html_unescape

import numpy as np
import xarray as xr

from lfgraph.model import ATTR_STAGE, centre_index_of_offsets, centre_view_index

MAX_TABLE_CELLS = 600


def capture_blocks(capture: str, inputs: dict[str, xr.Dataset], params) -> tuple[list[str], list[str]]:
    """One capture's part of a page and its section titles: its card, the paper tables
    ``params.paper`` maps, then every input the card did not show."""
    from lfgraph_plugins.report.card import capture_card  # kernels (matplotlib, OpenCV) load at run

    card, shown = capture_card(capture, inputs, width=params.thumbnail_width)
    blocks, titles = [card], [f"card: {capture}"]
    more, more_titles = input_blocks(inputs, params, shown=shown, heading="Other inputs")
    return blocks + more, titles + more_titles


def input_blocks(inputs: dict[str, xr.Dataset], params, *, shown=(),
                 heading: str) -> tuple[list[str], list[str]]:
    """The paper tables ``params.paper`` maps among ``inputs``, then a generic section for each
    input not ``shown`` (under ``heading``)."""
    from lfgraph_plugins.report.html import section_html
    from lfgraph_plugins.report.paper import paper_tables

    blocks, titles = [], []
    papers = paper_tables(inputs, dict(params.paper))
    if papers:
        blocks += ["<section class='paper'><h2>The seed paper's tables: ours beside theirs</h2>", *papers,
                   "</section>"]
        titles.append("paper tables")
    rest = [n for n in inputs if n not in shown and n not in params.paper]
    if rest:
        blocks.append(f"<h2>{heading}</h2>")
    for name in rest:
        sec = _input_section(name, inputs[name], width=min(params.thumbnail_width, 420))
        blocks.append(section_html(sec))
        titles.append(sec.title)
    return blocks, titles


def _input_section(name: str, ds: xr.Dataset, *, width: int):
    from lfgraph_plugins.report.html import Section, fmt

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
    from lfgraph_plugins.report.html import fmt

    values = np.asarray(var.values)
    if var.ndim == 0:
        return name, ["value"], [[fmt(values.item())]]
    rows_dim, col_dim = var.dims
    labels = _labels(var, rows_dim)
    cols = [html_unescape(fmt(c)) for c in _labels(var, col_dim)]
    return name, [rows_dim] + cols, [[fmt(lbl)] + [fmt(v) for v in row] for lbl, row in zip(labels, values)]


def _sharpness_plot(ds: xr.Dataset, var_name: str):
    from lfgraph_plugins.report.html import line_plot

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

    from lfgraph_plugins.report.html import fmt, png_bytes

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
        items = [(f"{name} {dim}={fmt(lbl) if isinstance(lbl, (float, np.floating)) else lbl}", var.isel({dim: i}))
                 for i, lbl in enumerate(labels)]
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
        out.append((caption, png_bytes(arr, percentile=99.5)))
    return out
