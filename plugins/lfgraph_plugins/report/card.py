"""Kernel: one capture's card — central view with the ROIs drawn and named, each ROI refocused at
its α, the sharpness-vs-α curves with the chosen α marked, the quality table and the timings."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from lfgraph.model import ATTR_SECONDS, ATTR_STAGE, ATTR_STORE_BYTES, LF_VAR, centre_index_of_offsets
from lfgraph_plugins.report.html import esc, figure, fmt, line_plot, png_bytes, table
from lfgraph_plugins.report.quality import DOWN, column, is_search, quality_columns, quality_rows

#: ROI outline colours (SVG), cycled.
COLOURS = ("#ff3b30", "#34c759", "#0a84ff", "#ffcc00", "#bf5af2", "#ff9f0a", "#64d2ff")
#: Exposure of the displayed images: this percentile of the central view is white.
WHITE_PERCENTILE = 99.5


def find_search(inputs: dict[str, xr.Dataset]) -> tuple[str, xr.Dataset] | None:
    """The first input that is an alpha-search output (sharpness curves + refined α)."""
    return next(((n, ds) for n, ds in inputs.items() if is_search(ds)), None)


def find_light_field(inputs: dict[str, xr.Dataset], size: tuple[int, int] | None) -> tuple[str, xr.Dataset] | None:
    """The first light-field input (of the given ``(y, x)`` size, when given)."""
    for name, ds in inputs.items():
        if LF_VAR in ds and ds[LF_VAR].dims[:2] == ("u", "v"):
            if size is None or (ds.sizes.get("y"), ds.sizes.get("x")) == size:
                return name, ds
    return None


def central_view(ds: xr.Dataset) -> np.ndarray:
    """``(y, x, channel)`` float32 of the view nearest ``(u, v) = (0, 0)``."""
    iu = centre_index_of_offsets(ds["u"].values)
    iv = centre_index_of_offsets(ds["v"].values)
    return np.asarray(ds[LF_VAR].isel(u=iu, v=iv).values, np.float32)


def _rois(search: xr.Dataset) -> dict[str, list[int]]:
    names = [str(r) for r in search["roi"].values]
    if "roi_bounds" in search:
        return {n: [int(c) for c in b] for n, b in zip(names, np.asarray(search["roi_bounds"].values))}
    rois = search.attrs.get("rois") or {}
    if isinstance(rois, str):
        rois = json.loads(rois)
    return {n: [int(c) for c in rois[n]] for n in names if n in rois}


def roi_overlay(rois: dict[str, list[int]], shape: tuple[int, int]) -> str:
    """An SVG (viewBox in image pixels) outlining and naming each ROI ``[y0, y1, x0, x1]``."""
    h, w = shape
    stroke = max(1.0, w / 300)
    size = max(8.0, w / 28)
    parts = [f"<svg viewBox='0 0 {w} {h}' preserveAspectRatio='none' role='img' aria-label='ROIs'>"]
    for k, (name, (y0, y1, x0, x1)) in enumerate(rois.items()):
        c = COLOURS[k % len(COLOURS)]
        parts.append(f"<rect x='{x0}' y='{y0}' width='{x1 - x0}' height='{y1 - y0}' fill='none' "
                     f"stroke='{c}' stroke-width='{stroke:.2f}'/>")
        ty = y0 - stroke * 1.5 if y0 > size else y1 + size
        parts.append(f"<text x='{x0}' y='{ty:.1f}' font-size='{size:.1f}' fill='{c}' stroke='#000' "
                     f"stroke-width='{stroke / 3:.2f}' font-family='sans-serif' font-weight='bold'>{esc(name)}</text>")
    parts.append("</svg>")
    return "".join(parts)


def _exposure(image: np.ndarray) -> float:
    finite = image[np.isfinite(image)]
    high = float(np.percentile(finite, WHITE_PERCENTILE)) if finite.size else 1.0
    return 1.0 / high if high > 0 else 1.0


def timings_table(inputs: dict[str, xr.Dataset]) -> str:
    """Each input node's stage, compute time and store size (the paper's Table 10 figures)."""
    rows = []
    for name, ds in inputs.items():
        size, secs = ds.attrs.get(ATTR_STORE_BYTES), ds.attrs.get(ATTR_SECONDS)
        rows.append([fmt(name), fmt(ds.attrs.get(ATTR_STAGE, "—")),
                     fmt(float(secs) if secs is not None else float("nan"), digits=3),
                     fmt(size / 2**20 if size is not None else float("nan"), digits=3)])
    return table("Timings and store sizes of the inputs",
                 ["node", "stage", column("compute", "s", DOWN, "the node's own compute time"),
                  column("store", "MiB", DOWN, "zarr store on disk (compressed)")], rows,
                 note="Compute time of each node as recorded in its store (a reused node keeps its first time).")


def capture_card(capture: str, inputs: dict[str, xr.Dataset], *, width: int = 520) -> tuple[str, list[str]]:
    """The card's HTML and the names of the inputs it showed (the rest go to generic sections)."""
    found = find_search(inputs)
    blocks = [f"<section class='card'><h2>{esc(capture)}</h2>"]
    used: list[str] = []
    first = next(iter(inputs.values()), None)
    if first is not None:
        meta = [f"{k}: {esc(first.attrs[k])}" for k in ("source_file", "colour") if k in first.attrs]
        if meta:
            blocks.append(f"<p class='meta'>{'<br>'.join(meta)}</p>")
    if found is None:
        blocks.append("<p>No α search among the inputs: no ROI card (give the report an alpha-search input).</p>")
        blocks += [timings_table(inputs), "</section>"]
        return "\n".join(blocks), used
    sname, search = found
    used.append(sname)
    names = [str(r) for r in search["roi"].values]
    rois = _rois(search)
    size = (search.sizes["y"], search.sizes["x"]) if "y" in search.sizes else None
    lf = find_light_field(inputs, size)
    alphas = dict(zip(names, np.asarray(search["alpha_refined"].values, float)))
    truth = dict(zip(names, np.asarray(search["alpha_truth"].values, float))) if "alpha_truth" in search else {}
    if lf is not None:
        view = central_view(lf[1])
        used.append(lf[0])
        caption = f"central view of <b>{esc(lf[0])}</b> ({lf[1].sizes['u']}×{lf[1].sizes['v']} views), ROIs outlined"
        exposure = _exposure(view)
    else:
        view = None
        exposure = 1.0
    row = []
    if view is not None:
        row.append(figure(png_bytes(view * exposure), caption, alt=f"central view of {capture}", width=width,
                          overlay=roi_overlay(rois, view.shape[:2])))
    sh = search["sharpness"]
    curves = {n: np.asarray(sh.sel(roi=n).values, float) for n in names}
    plot = line_plot(np.asarray(sh["alpha"].values, float), curves, xlabel="α (px per view)",
                     ylabel="Tenengrad (intensity²)", marks=alphas, truth=truth or None,
                     title=f"{capture}: sharpness vs α")
    row.append(figure(plot, "Tenengrad of each ROI vs α (↑ sharper); dashed: the α chosen, "
                      "dotted: ground truth", alt=f"sharpness vs alpha, {capture}", width=width))
    blocks.append("<div>" + "".join(row) + "</div>")
    if "refocused" in search:
        crops = []
        for i, n in enumerate(names):
            img = np.asarray(search["refocused"].isel(roi=i).values, np.float32)
            y0, y1, x0, x1 = rois.get(n, [0, img.shape[0], 0, img.shape[1]])
            crop = img[y0:y1, x0:x1]
            t = f" (truth {truth[n]:+.3f})" if np.isfinite(truth.get(n, np.nan)) else ""
            crops.append(figure(png_bytes(crop * exposure), f"<b>{esc(n)}</b> refocused at α = {alphas[n]:+.3f}{t}",
                                alt=f"{n} at alpha {alphas[n]:+.3f}", width=max(120, min(240, 3 * (x1 - x0)))))
        blocks.append("<div class='crops'>" + "".join(crops) + "</div>")
    header, cols, shown = quality_columns(inputs, names, search)
    used += shown
    blocks.append(table(f"Quality per ROI ({capture})", ["ROI"] + header, quality_rows(names, cols),
                        note="↑ higher is better, ↓ lower is better; hover a heading for its definition. "
                             "Intensity: the light field's linear data units (1 = white)."))
    blocks += [timings_table(inputs), "</section>"]
    return "\n".join(blocks), used
