"""Kernel: the seed paper's published figures (Khan et al. 2025) beside ours, table by table.

The values are transcribed from the paper's Tables 3, 4/7, 8 and 10
(``shared/reference/seed-paper-khan2025-lf-vr.txt``); the paper's objects are lion, rhino and
brown bear at 20 / 25 / 30 cm, its Table 4 object is a hippo. The report's ``paper`` parameter
says which input is the analogue of which table (``{input name: key}``, keys below): the
mapping is the pipeline author's statement, not a guess from node names.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import xarray as xr

from lfgraph_plugins.report.html import fmt, table
from lfgraph_plugins.report.quality import METRICS

#: Table 3: R (%) at the nine measurement points (eq. 23).
TABLE3_R = [0.71, 0.18, 0.14, 0.70, 0.14, 0.08, 1.13, 0.62, 0.53]

#: Table 7 (FOV 1) Diff % T / G / δ / In per object; Table 4 (hippo) the same rows.
_T7 = {
    "original-corrected": {"lion": (0.16, 0.84, -0.64, 0.80), "rhino": (1.09, 2.06, 2.08, 0.26),
                           "bear": (-1.78, -0.26, -3.83, 0.64), "hippo": (1.69, 2.47, 1.32, 0.94)},
    "original-uncorrected": {"lion": (-3.16, -2.28, -6.3, -2.0), "rhino": (-2.45, -1.97, -4.97, -1.82),
                             "bear": (-3.73, -2.83, -7.50, -1.44), "hippo": (-3.83, -2.26, -7.11, -1.99)},
    "corrected-uncorrected": {"lion": (3.44, 3.19, 6.12, 2.70), "rhino": (2.63, 4.11, 7.42, 2.13),
                              "bear": (2.02, 2.63, 3.97, 2.12), "hippo": (5.25, 4.84, 9.08, 3.0)},
}
_T7_METRICS = ("tenengrad", "gradient", "lov", "intensity")

#: Table 8, FOV 1: PSNR (dB) / SSIM per object.
_T8 = {
    "planar": {"lion": (44.22, 0.997), "rhino": (40.32, 0.986), "bear": (45.53, 0.996)},
    "hyperfan": {"lion": (44.82, 0.998), "rhino": (43.78, 0.993), "bear": (47.96, 0.998)},
    "proposed": {"lion": (48.47, 0.999), "rhino": (50.17, 0.999), "bear": (48.15, 0.999)},
}

#: Table 10: size (MB) and processing time (s) of the 13×13 original and corrected light fields.
_T10 = {"original": (397.22, 216.98), "corrected": (224.72, 147.99)}

PaperKey = Literal["table3", "table7:original-corrected", "table7:original-uncorrected",
                   "table7:corrected-uncorrected", "table8:planar", "table8:hyperfan", "table8:proposed",
                   "table10:original", "table10:corrected"]

def _table3(ds: xr.Dataset) -> str | None:
    if "R_percent" not in ds:
        return None
    r = np.asarray(ds["R_percent"].values, float)
    rows = [[fmt(i + 1), fmt(r[i], digits=3), fmt(TABLE3_R[i]) if i < len(TABLE3_R) else "—"] for i in range(len(r))]
    return table("Table 3 analogue — distortion correction R at the nine measurement points",
                 ["point", ("R ours [%]", "|p_d − p_ud| / |c − p_ud| × 100 (eq. 23)"), "R paper [%]"], rows,
                 note="The paper's points lie on its checkerboard; ours on the same 3×3 layout of the image.")


def _rows_by_roi(ds: xr.Dataset, var: str) -> tuple[list[str], list[str], np.ndarray]:
    v = ds[var].transpose("roi", "metric")
    return [str(r) for r in v["roi"].values], [str(m) for m in v["metric"].values], np.asarray(v.values, float)


def _table7(ds: xr.Dataset, which: str) -> str | None:
    if "diff_percent" not in ds:
        return None
    rois, metrics, vals = _rows_by_roi(ds, "diff_percent")
    paper = _T7[which]
    header = ["object"]
    for m in _T7_METRICS:
        label = METRICS[m][0]
        header += [(f"{label} ours [%] ↑", f"Diff % of {m}, ours"), (f"{label} paper [%]", f"Diff % of {m}, paper")]
    rows = []
    for i, roi in enumerate(rois):
        theirs = paper.get(roi)
        cells = [fmt(roi)]
        for k, m in enumerate(_T7_METRICS):
            ours = fmt(vals[i, metrics.index(m)], digits=3) if m in metrics else "—"
            cells += [ours, fmt(theirs[k]) if theirs else "—"]
        rows.append(cells)
    first, second = which.split("-")
    return table(f"Table 4/7 analogue — Diff % of {second} vs {first} light fields (T / G / δ / In)", header, rows,
                 note="Paper: Table 7 (lion, rhino, brown bear; FOV 1), Table 4 (hippo). "
                      "— where the paper has no such object.")


def _table8(ds: xr.Dataset, which: str) -> str | None:
    if "psnr" not in ds or "ssim" not in ds:
        return None
    rois = [str(r) for r in ds["roi"].values]
    psnr, ssim = np.asarray(ds["psnr"].values, float), np.asarray(ds["ssim"].values, float)
    paper = _T8[which]
    rows = [[fmt(r), fmt(psnr[i], digits=4), fmt(paper[r][0]) if r in paper else "—",
             fmt(ssim[i], digits=4), fmt(paper[r][1]) if r in paper else "—"] for i, r in enumerate(rois)]
    return table(f"Table 8 analogue — FR-IQA of the {which} reconstruction per object",
                 ["object", ("PSNR ours [dB] ↑", "against the shift-sum refocus of the original light field"),
                  "PSNR paper [dB]", ("SSIM ours ↑", "1 = identical"), "SSIM paper"], rows,
                 note="Paper: Table 8, FOV 1.")


def _table10(ds: xr.Dataset, which: str) -> str | None:
    from lfgraph.model import ATTR_SECONDS, ATTR_STORE_BYTES

    size, secs = ds.attrs.get(ATTR_STORE_BYTES), ds.attrs.get(ATTR_SECONDS)
    mb = size / 1e6 if size is not None else float("nan")
    theirs = _T10[which]
    return table(f"Table 10 analogue — size and processing time of the {which} light field",
                 ["light field", ("size ours [MB] ↓", "compressed zarr store on disk"), "size paper [MB]",
                  ("time ours [s] ↓", "this node's compute time"), "time paper [s]"],
                 [[fmt(which), fmt(mb, digits=4), fmt(theirs[0]), fmt(float(secs) if secs is not None else float("nan")),
                   fmt(theirs[1])]],
                 note="Paper: uncompressed MATLAB data, time from loading to depth reconstruction (MATLAB, i5-4460); "
                      "ours: one stage's store and time, so only the ratio original / corrected compares.")


def paper_tables(inputs: dict[str, xr.Dataset], mapping: dict[str, str | list[str]]) -> list[str]:
    """HTML tables of ours beside the paper's figures for each mapped input that has the data.

    Raises
    ------
    ValueError
        For a mapped input that is not among the report's inputs.
    """
    out = []
    pairs = [(name, key) for name, keys in mapping.items() for key in ([keys] if isinstance(keys, str) else keys)]
    for name, key in pairs:
        if name not in inputs:
            raise ValueError(f"html-report: params.paper names input {name!r}, which is not an input "
                             f"(inputs: {sorted(inputs)})")
        ds = inputs[name]
        kind, _, which = key.partition(":")
        block = {"table3": lambda: _table3(ds), "table7": lambda: _table7(ds, which),
                 "table8": lambda: _table8(ds, which), "table10": lambda: _table10(ds, which)}[kind]()
        if block is None:
            raise ValueError(f"html-report: params.paper maps input {name!r} to {key}, but it has none of "
                             f"that table's variables (has {sorted(ds.data_vars)})")
        out.append(block)
    return out
