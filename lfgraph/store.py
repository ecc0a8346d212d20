"""Zarr stores: ``{workdir}/{capture}/{node}.zarr``, written atomically, marked complete last.

A store is first written under a temporary name (data, then the provenance attrs with
``lfgraph:complete``, then consolidated metadata) and only then renamed into place, so a
failed or interrupted stage never leaves a store that looks complete and never destroys the
previous complete one.
"""

from __future__ import annotations

import json
import shutil
import uuid
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
import zarr

from lfgraph.model import ATTR_COMPLETE, ATTR_FINGERPRINT

#: Dims chunked to one element per chunk: a chunk is one view, one α slice, one ROI.
UNIT_CHUNK_DIMS = ("u", "v", "alpha", "roi")

warnings.filterwarnings("ignore", message=".*Consolidated metadata.*", category=UserWarning)


def chunk_plan(var: xr.DataArray) -> tuple[int, ...]:
    """Zarr chunk shape for a variable: 1 along view / α / ROI dims, whole along the others."""
    return tuple(1 if dim in UNIT_CHUNK_DIMS else max(int(n), 1) for dim, n in var.sizes.items())


def read_attrs(path: Path) -> dict[str, Any] | None:
    """The root attrs of a store, or ``None`` when it does not exist or cannot be opened."""
    try:
        return dict(zarr.open_group(str(path), mode="r").attrs)
    except Exception:  # noqa: BLE001 - absent or broken stores are simply not reusable
        return None


def is_complete(path: Path, fingerprint: str | None = None) -> bool:
    """True when the store is marked complete (and, if given, has this fingerprint)."""
    attrs = read_attrs(path)
    if not attrs or not attrs.get(ATTR_COMPLETE):
        return False
    return fingerprint is None or attrs.get(ATTR_FINGERPRINT) == fingerprint


def open_store(path: Path) -> xr.Dataset:
    """Open a complete store lazily (``xarray.open_zarr``)."""
    if not is_complete(path):
        raise FileNotFoundError(f"{path}: no complete lfgraph store here")
    return xr.open_zarr(str(path))


def store_bytes(path: Path) -> int:
    """Bytes on disk of a store (all its files)."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def write_store(ds: xr.Dataset, path: Path, *, provenance: dict[str, Any]) -> None:
    """Write ``ds`` to ``path`` atomically and mark it complete.

    Parameters
    ----------
    ds : xarray.Dataset
        In-memory dataset; attrs must be JSON-serialisable.
    path : pathlib.Path
        Final store path.
    provenance : dict
        Engine attrs (stage, version, params, fingerprint, inputs …) added to the root attrs.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        ds = ds.copy()
        _check_json_attrs(ds)
        for name in list(ds.data_vars) + list(ds.coords):
            ds[name].encoding = {}
            if ds[name].dtype.kind == "U":  # variable-length strings have a Zarr v3 spec
                ds[name] = ds[name].astype(object)
        encoding = {name: {"chunks": chunk_plan(ds[name])} for name in ds.data_vars if ds[name].ndim}
        # engine attrs of the inputs never leak into an output: provenance is written afresh
        ds.attrs = {k: v for k, v in ds.attrs.items() if not k.startswith("lfgraph:")}
        ds.to_zarr(str(tmp), mode="w", encoding=encoding, consolidated=False, compute=True)
        group = zarr.open_group(str(tmp), mode="r+")
        group.attrs.update({**provenance, ATTR_COMPLETE: True})
        zarr.consolidate_metadata(str(tmp))
        _replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _replace(tmp: Path, path: Path) -> None:
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old-{uuid.uuid4().hex[:8]}")
        path.rename(old)
    tmp.rename(path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _check_json_attrs(ds: xr.Dataset) -> None:
    for owner, attrs in [("dataset", ds.attrs)] + [(n, ds[n].attrs) for n in ds.variables]:
        try:
            json.dumps(attrs, default=_reject)
        except TypeError as exc:
            raise TypeError(f"attrs of {owner} are not JSON-serialisable: {exc}") from None


def _reject(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} value {obj!r}")
