"""Kernel: read an HCI 4D light-field benchmark scene folder (Honauer et al., ACCV 2016).

Folder layout::

    input_Cam000.png … input_Cam080.png   views, row-major: u = idx // n_cols, v = idx % n_cols
    gt_disp_lowres.pfm                     optional float disparity of the centre view (PFM)
    parameters.cfg                         optional INI file (camera, scene, disparity range)

The grid is ``num_cams_y × num_cams_x`` of ``parameters.cfg``; without the file, the smallest
square grid holding the highest view index.

Sign of α
---------
lfgraph's α samples view ``(u, v)`` at ``(y + α·u, x + α·v)`` (see :mod:`lfgraph.model`). With
``u`` the view row and ``v`` the view column, a point of HCI disparity ``d`` is sharp at
``α = −d``: the reader returns ``gt_disparity`` (as in the file) **and** ``gt_alpha = −d``.
"""

from __future__ import annotations

import configparser
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from lfgraph.core.objectpath import as_path
from lfgraph.errors import InputError
from lfgraph_plugins.readers.bounds import MAX_VIEWS, MAX_VIEWS_PER_AXIS
from lfgraph.model import ATTR_CAMERA, ATTR_GROUND_TRUTH, json_attr, make_light_field
from lfgraph_plugins.readers.images import read_views
from lfgraph_plugins.readers.pfm import read_pfm

VIEW_RE = re.compile(r"input_Cam(\d{3})\.png")
GT_FILE = "gt_disp_lowres.pfm"
CFG_FILE = "parameters.cfg"
GT_DISPARITY_VAR = "gt_disparity"
GT_ALPHA_VAR = "gt_alpha"
#: α = ALPHA_PER_DISPARITY · HCI disparity (u = view row, v = view column).
ALPHA_PER_DISPARITY = -1.0


@dataclass(frozen=True)
class HciFiles:
    """The files of one HCI scene folder."""

    folder: Path
    views: tuple[Path, ...]  # row-major
    n_rows: int
    n_cols: int
    ground_truth: Path | None
    parameters: Path | None

    def all_files(self) -> list[Path]:
        """Every file the reader opens."""
        extra = [p for p in (self.ground_truth, self.parameters) if p is not None]
        return list(self.views) + extra


def read_parameters(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read an HCI ``parameters.cfg`` into ``{section: {key: value}}`` (numbers become floats).

    Raises
    ------
    InputError
        When the file is not valid INI (the message names the file).
    """
    path = as_path(path)
    parser = configparser.ConfigParser(interpolation=None)
    try:
        parser.read_string(path.read_text(encoding="utf-8", errors="replace"), source=str(path))
    except configparser.Error as exc:
        raise InputError(f"{path}: not a valid parameters.cfg ({exc.__class__.__name__}: {exc})") from None
    return {section: {k: _number(v) for k, v in parser[section].items()} for section in parser.sections()}


def _view_count(cfg: Path, extr: dict, key: str) -> int:
    value = extr[key]
    if not isinstance(value, int) or not 1 <= value <= MAX_VIEWS_PER_AXIS:
        raise InputError(f"{cfg}: [extrinsics] {key} = {value}: expected a whole number 1…{MAX_VIEWS_PER_AXIS}")
    return value


def _number(text: str) -> Any:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    return value if math.isfinite(value) else text


def find_hci_files(folder: str | Path, *, ground_truth: bool = True) -> HciFiles:
    """List and check the views (and optional ground truth) of an HCI scene folder.

    Parameters
    ----------
    folder : path-like
        The scene folder.
    ground_truth : bool, keyword-only
        Include ``gt_disp_lowres.pfm`` when present.

    Raises
    ------
    FileNotFoundError
        When the folder does not exist.
    ValueError
        When it holds no ``input_CamNNN.png``, views are missing (named) or the count does not
        fit the grid.
    """
    folder = as_path(folder)
    if not folder.exists():
        raise FileNotFoundError(f"{folder}: HCI scene folder not found")
    if not folder.is_dir():
        raise InputError(f"{folder}: is not a folder (an hci4d source needs the scene folder)")
    found = {}
    for path in folder.glob("input_Cam*.png"):
        match = VIEW_RE.fullmatch(path.name)
        if match:
            found[int(match.group(1))] = path
    if not found:
        raise InputError(f"{folder}: no HCI view files input_CamNNN.png")
    cfg = folder / CFG_FILE
    params = read_parameters(cfg) if cfg.is_file() else {}
    extr = params.get("extrinsics", {})
    if "num_cams_y" in extr and "num_cams_x" in extr:
        n_rows, n_cols = (_view_count(cfg, extr, key) for key in ("num_cams_y", "num_cams_x"))
    else:
        n_rows = n_cols = math.isqrt(max(found)) + 1  # the smallest square holding every index
    count = n_rows * n_cols
    if count > MAX_VIEWS or count > 2 * len(found) + 16:  # checked before any list of views is built
        where = f"{cfg}: [extrinsics] num_cams_y × num_cams_x" if "num_cams_x" in extr else f"{folder}: the view indices"
        raise InputError(f"{where} = {n_rows}×{n_cols} = {count} views, but the folder holds "
                         f"{len(found)} input_CamNNN.png (at most {MAX_VIEWS} views)")
    extra = sorted(i for i in found if i >= count)
    if extra:
        raise InputError(
            f"{folder}: {found[extra[0]].name} is beyond the {n_rows}×{n_cols} grid "
            f"(input_Cam000 … input_Cam{count - 1:03d})"
        )
    missing = [i for i in range(count) if i not in found]
    if missing:
        names = ", ".join(f"input_Cam{i:03d}.png" for i in missing[:12])
        more = f" and {len(missing) - 12} more" if len(missing) > 12 else ""
        raise InputError(
            f"{folder}: {len(missing)} view(s) missing from the {n_rows}×{n_cols} grid: {names}{more}"
        )
    gt = folder / GT_FILE
    return HciFiles(
        folder=folder,
        views=tuple(found[i] for i in range(count)),
        n_rows=n_rows,
        n_cols=n_cols,
        ground_truth=gt if ground_truth and gt.is_file() else None,
        parameters=cfg if cfg.is_file() else None,
    )


def load_hci4d(folder: str | Path, *, ground_truth: bool = True, threads: int | None = None) -> xr.Dataset:
    """Load an HCI 4D benchmark scene as a light-field dataset.

    Parameters
    ----------
    folder : path-like
        The scene folder (see the module docstring).
    ground_truth : bool, keyword-only
        Read ``gt_disp_lowres.pfm`` into ``gt_disparity`` and ``gt_alpha`` when present.
    threads : int, keyword-only, optional
        Image-decoding threads.

    Returns
    -------
    xarray.Dataset
        ``lf`` (u, v, y, x, channel) float32 in [0, 1]; when the PFM exists ``gt_disparity``
        and ``gt_alpha`` (y, x) float32 with ``gt_alpha = −gt_disparity``. Attrs: ``camera``
        ("hci4d"), ``hci_parameters`` (the cfg as nested dict) and ``ground_truth``.
    """
    files = find_hci_files(folder, ground_truth=ground_truth)
    views = read_views(files.views, threads=threads)
    lf = views.reshape((files.n_rows, files.n_cols) + views.shape[1:])
    params = read_parameters(files.parameters) if files.parameters else {}
    gt_attrs: dict[str, Any] = {"source": "hci4d"}
    meta = params.get("meta", {})
    if isinstance(meta.get("disp_min"), float) and isinstance(meta.get("disp_max"), float):
        gt_attrs["disparity_range"] = [meta["disp_min"], meta["disp_max"]]
        gt_attrs["alpha_range"] = sorted(ALPHA_PER_DISPARITY * meta[k] for k in ("disp_min", "disp_max"))
    attrs = {ATTR_CAMERA: "hci4d", "hci_parameters": params}
    if "scene" in meta:
        attrs["scene"] = str(meta["scene"])
    ds = make_light_field(lf, attrs={})
    if files.ground_truth is not None:
        disparity = read_pfm(files.ground_truth)
        if disparity.shape != lf.shape[2:4]:
            raise InputError(
                f"{files.ground_truth}: disparity is {disparity.shape[:2]} (shape {disparity.shape}) "
                f"but the views are {lf.shape[2]}×{lf.shape[3]}"
            )
        ds[GT_DISPARITY_VAR] = (("y", "x"), disparity)
        ds[GT_ALPHA_VAR] = (("y", "x"), (ALPHA_PER_DISPARITY * disparity).astype(np.float32))
        gt_attrs.update(
            disparity=GT_DISPARITY_VAR,
            alpha=GT_ALPHA_VAR,
            alpha_per_disparity=ALPHA_PER_DISPARITY,
            file=files.ground_truth.name,
        )
    attrs[ATTR_GROUND_TRUTH] = gt_attrs
    ds.attrs.update(json_attr(attrs))
    return ds
