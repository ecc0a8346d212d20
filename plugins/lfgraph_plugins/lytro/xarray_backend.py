"""xarray backend ``engine="lytro"``: Lytro captures straight into ``xarray.open_dataset``.

Registered in the entry-point group ``xarray.backends`` (pyproject), so::

    xr.open_dataset("IMG_0001.LFR", engine="lytro")                       # raw(row, col) + metadata attrs
    xr.open_dataset("IMG_0001.LFR", engine="lytro", white="caldata.tar")  # decoded lf(u, v, y, x, channel)

Without ``white`` the dataset is the ``lytro-lfr`` reader's raw dataset: ``raw`` ``(row, col)``
uint16 as stored, attrs with the Bayer pattern, levels, camera, lens and the full metadata JSON.
With ``white`` (a white-image folder or a ``caldata-*.tar``) the white image is chosen by serial,
zoom and focus, and the capture is decoded by the very stages ``lfgraph decode`` runs
(``lenslet-grid`` then ``lenslet-decode``, default parameters): ``lf`` and ``weight`` following
:mod:`lfgraph.model`, whose ``encoding["preferred_chunks"]`` is one view, so ``chunks={}`` gives
dask arrays chunked by view. Opening estimates the lenslet grid (it fixes the shape); the decode
runs on the first read of ``lf`` or ``weight``, once.

This module imports only xarray at import time (xarray loads every backend to list engines);
the readers and kernels load in :meth:`LytroBackendEntrypoint.open_dataset`.
"""

from __future__ import annotations

import os
from pathlib import Path

from xarray.backends import BackendArray, BackendEntrypoint

LFP_MAGIC = b"\x89LFP\r\n\x1a\n"
SUFFIXES = (".lfr", ".lfp")


def _as_path(filename_or_obj) -> Path | None:
    if isinstance(filename_or_obj, (str, os.PathLike)):
        return Path(os.fspath(filename_or_obj)).expanduser()
    return None


class LytroBackendEntrypoint(BackendEntrypoint):
    """``xr.open_dataset(PATH, engine="lytro", white=None)``: raw capture, or with ``white`` its light field."""

    description = "Lytro Illum .LFR / F01 raw .lfp captures: the raw mosaic with metadata, or the decoded light field"
    open_dataset_parameters = ("filename_or_obj", "drop_variables", "white")

    def guess_can_open(self, filename_or_obj) -> bool:
        """A path ending in .LFR / .lfp, or a file starting with the LFP container magic."""
        path = _as_path(filename_or_obj)
        if path is None:
            return False
        if path.suffix.lower() in SUFFIXES:
            return True
        try:
            with open(path, "rb") as f:
                return f.read(len(LFP_MAGIC)) == LFP_MAGIC
        except OSError:
            return False

    def open_dataset(self, filename_or_obj, *, drop_variables=None, white=None):
        path = _as_path(filename_or_obj)
        if path is None:
            raise TypeError(f"engine 'lytro' opens files by path, not {type(filename_or_obj).__name__}")
        ds = open_lytro(path, white=_as_path(white) if white is not None else None)
        if drop_variables:
            ds = ds.drop_vars(list(drop_variables), errors="ignore")
        return ds


def open_lytro(path: Path, *, white: Path | None = None):
    """The raw dataset of a Lytro capture, or with ``white`` its decoded light field (chunked by view)."""
    from lfgraph_plugins.lytro.capture import load_lfr

    raw = load_lfr(path, white_images=white)
    if white is None:
        return raw
    return decode_raw_dataset(raw, capture=path.stem)


def decode_raw_dataset(raw, *, capture: str = "capture"):
    """The light field of a raw dataset (with its ``white``), decoded when first read.

    The lenslet grid is estimated now (the ``lenslet-grid`` stage: it fixes the light field's
    shape); the ``lenslet-decode`` stage runs once, on the first access to ``lf`` or ``weight``
    (one decode per process, shared by every chunk). ``encoding["preferred_chunks"]`` is one view,
    so ``chunks={}`` gives dask arrays chunked by view.
    """
    import numpy as np
    import xarray as xr
    from xarray.core import indexing

    from lfgraph.model import LF_DIMS, LF_VAR, MONO, RGB, WEIGHT_DIMS, WEIGHT_VAR, view_offsets
    from lfgraph_plugins.decode.stage import ATTR_LENSLET_HINT, resolve_grid, resolve_n_views

    grid_ds = _run_stage("grid", raw, None, capture=capture)
    grid, _ = resolve_grid(raw, grid_ds)
    n_views, _ = resolve_n_views(None, raw.attrs.get(ATTR_LENSLET_HINT))
    shape = predicted_shape(grid, n_views=n_views, bayer=raw.attrs.get("bayer_pattern", "mono"),
                            raw_ndim=raw["raw"].ndim)
    once = _DecodeOnce(raw, grid_ds, capture)
    channels = RGB if shape[4] == 3 else MONO
    data = {
        LF_VAR: xr.Variable(LF_DIMS, indexing.LazilyIndexedArray(_DecodedArray(once, LF_VAR, shape))),
        WEIGHT_VAR: xr.Variable(WEIGHT_DIMS, indexing.LazilyIndexedArray(_DecodedArray(once, WEIGHT_VAR, shape[:4]))),
    }
    coords = {"u": view_offsets(n_views), "v": view_offsets(n_views), "y": np.arange(shape[2]),
              "x": np.arange(shape[3]), "channel": list(channels)}
    attrs = {k: raw.attrs[k] for k in ("camera", "lens", "bayer_pattern", "source_file", "white_image") if k in raw.attrs}
    attrs["lenslet_grid"] = grid.to_attrs()
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    for name in (LF_VAR, WEIGHT_VAR):
        ds[name].encoding["preferred_chunks"] = {"u": 1, "v": 1}
    return ds


def predicted_shape(grid, *, n_views: int, bayer: str, raw_ndim: int = 2) -> tuple[int, int, int, int, int]:
    """``(u, v, y, x, channel)`` of the light field ``lenslet-decode`` makes from this grid."""
    from lfgraph_plugins.decode.dehex import output_width
    from lfgraph_plugins.decode.demosaic import normalise_pattern
    from lfgraph_plugins.decode.models import needs_squaring

    x_scale = grid.pitch_x / grid.pitch_y
    n_x = output_width(grid.n_cols, x_scale=x_scale) if needs_squaring(grid, x_scale=x_scale) else grid.n_cols
    n_ch = 3 if (normalise_pattern(bayer) or raw_ndim == 3) else 1
    return (n_views, n_views, grid.n_rows, n_x, n_ch)


def _run_stage(which: str, raw, grid_ds, *, capture: str):
    """Run ``lenslet-grid`` or ``lenslet-decode`` (default parameters) on in-memory inputs."""
    import tempfile

    from lfgraph.plugins.stage import StageContext
    from lfgraph_plugins.decode.stage import LensletDecode
    from lfgraph_plugins.lenslet.stage import LensletGrid

    with tempfile.TemporaryDirectory(prefix="lfgraph-lytro-") as tmp:  # the stages' side files (PNGs)
        ctx = StageContext(capture=capture, node="xarray", artifact_dir=Path(tmp))
        if which == "grid":
            return LensletGrid().run({"raw": raw}, LensletGrid.Params(), ctx)
        return LensletDecode().run({"raw": raw, "grid": grid_ds}, LensletDecode.Params(contact_sheet=False), ctx)


class _DecodeOnce:
    """The decode of one opened capture, computed on first use (thread-safe; picklable for workers)."""

    def __init__(self, raw, grid_ds, capture: str):
        import threading

        self.raw, self.grid_ds, self.capture = raw, grid_ds, capture
        self._lock, self._ds = threading.Lock(), None

    def dataset(self):
        with self._lock:
            if self._ds is None:
                self._ds = _run_stage("decode", self.raw, self.grid_ds, capture=self.capture).load()
            return self._ds

    def __getstate__(self):
        return {"raw": self.raw, "grid_ds": self.grid_ds, "capture": self.capture}

    def __setstate__(self, state):
        self.__init__(state["raw"], state["grid_ds"], state["capture"])


class _DecodedArray(BackendArray):
    """One variable of the decoded light field, read from :class:`_DecodeOnce`."""

    def __init__(self, once: _DecodeOnce, name: str, shape: tuple[int, ...]):
        import numpy as np

        self.once, self.name, self.shape, self.dtype = once, name, tuple(shape), np.dtype(np.float32)

    def __getitem__(self, key):
        from xarray.core import indexing

        return indexing.explicit_indexing_adapter(key, self.shape, indexing.IndexingSupport.BASIC, self._getitem)

    def _getitem(self, key):
        values = self.once.dataset()[self.name].values
        if values.shape != self.shape:
            raise ValueError(f"{self.once.capture}: the decoded {self.name!r} is {values.shape}, not the "
                             f"{self.shape} predicted from the lenslet grid")
        return values[key]
