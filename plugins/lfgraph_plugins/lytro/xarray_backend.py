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
dask arrays chunked by view (``chunks=None``: xarray's lazily indexed, memory-cached arrays).
The decode itself runs when the dataset is opened, not when a view is read.

This module imports only xarray at import time (xarray loads every backend to list engines);
the readers and kernels load in :meth:`LytroBackendEntrypoint.open_dataset`.
"""

from __future__ import annotations

import os
from pathlib import Path

from xarray.backends import BackendEntrypoint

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
    """Decode a raw dataset (with its ``white``) by the ``lenslet-grid`` and ``lenslet-decode`` stages.

    Returns the light field; ``lf`` / ``weight`` carry ``encoding["preferred_chunks"]`` of one view,
    so ``xr.open_dataset(..., chunks={})`` gives dask arrays chunked by view.
    """
    import tempfile

    from lfgraph.model import LF_VAR, WEIGHT_VAR
    from lfgraph.stage import StageContext
    from lfgraph_plugins.decode.stage import LensletDecode
    from lfgraph_plugins.lenslet.stage import LensletGrid

    with tempfile.TemporaryDirectory(prefix="lfgraph-lytro-") as tmp:  # the stages' side files (PNGs)
        ctx = StageContext(capture=capture, node="xarray", artifact_dir=Path(tmp))
        grid = LensletGrid().run({"raw": raw}, LensletGrid.Params(), ctx)
        ds = LensletDecode().run({"raw": raw, "grid": grid}, LensletDecode.Params(contact_sheet=False), ctx)
    for name in (LF_VAR, WEIGHT_VAR):
        if name in ds:
            ds[name].encoding["preferred_chunks"] = {"u": 1, "v": 1}
    return ds
