"""The output of a stage that writes side files for people: the files and their sizes."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph.model import json_attr

#: The ``outputs`` of a side-file stage: one ``file_bytes`` value per file written.
FILE_LISTING = {"file_bytes": ("file",)}


def file_listing(ctx, files: list[str], extra: dict | None = None) -> xr.Dataset:
    """The dataset of a side-file stage: each file's size, and the files, folder and ``extra`` as attrs.

    Parameters
    ----------
    ctx : lfgraph.StageContext
        The run's context; ``files`` are names in its ``artifact_dir``, already written.
    files : list of str
        File names, in the order written.
    extra : dict, optional
        More attrs (JSON-serialisable after :func:`lfgraph.model.json_attr`).

    Returns
    -------
    xarray.Dataset
        ``file_bytes`` over ``file`` (int64), attrs ``files``, ``artifact_dir`` and ``extra``.
    """
    sizes = [ctx.artifact_dir.joinpath(f).stat().st_size for f in files]
    return xr.Dataset(
        {"file_bytes": (("file",), np.asarray(sizes, dtype=np.int64))},
        coords={"file": files},
        attrs=json_attr({"files": files, "artifact_dir": str(ctx.artifact_dir), **(extra or {})}),
    )
