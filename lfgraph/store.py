"""Zarr stores: ``{workdir}/{capture}/{node}.zarr``, written atomically, marked complete last.

A store is first written under a temporary name (data, then the provenance attrs with
``lfgraph:complete``, then consolidated metadata) and only then renamed into place, so a
failed or interrupted stage never leaves a store that looks complete and never destroys the
previous complete one. The previous store is moved aside for the rename and put back if the
rename fails.

Temporaries are hidden siblings named ``.{name}.{kind}~{host}~{pid}~{token}``; what a killed
writer left (its pid is gone) is tidied the next time that store is written:
:func:`recover_stale` removes temporaries and puts back a previous store or artifact folder
that was moved aside. A node's artifact folder is rewritten under :func:`replacing_folder`: a
failing stage leaves the previous side files as they were, and a writer that was killed leaves
a ``pending`` mark that makes the node recompute instead of being reused.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import shutil
import socket
import uuid
import warnings
from pathlib import Path
from typing import Any, Iterator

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
    recover_stale(path)
    tmp = _sibling(path, "tmp")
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
        replace_path(tmp, path)
    except BaseException:
        _remove(tmp)
        raise


def replace_path(new: Path, path: Path) -> None:
    """Rename ``new`` onto ``path``; whatever was at ``path`` is removed only once that worked."""
    old = None
    if os.path.lexists(path):
        old = _sibling(path, "old")
        path.rename(old)
    try:
        new.rename(path)
    except BaseException:
        if old is not None:
            old.rename(path)  # the previous complete store goes back in place
        raise
    if old is not None:
        _remove(old)


@contextlib.contextmanager
def replacing_folder(path: Path) -> Iterator[Path]:
    """Let the block write a fresh ``path`` (a node's side files) without losing the old one.

    The existing folder is moved aside first. If the block raises, what it wrote is removed and
    the old folder is put back; if it succeeds, the old folder is removed. While the block runs
    a ``pending`` mark lies beside the folder: a writer that is killed leaves it, and
    :func:`artifacts_pending` then tells the engine not to reuse the node.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    recover_stale(path)
    for mark in _pending_marks(path):  # a killed writer's mark: this run recomputes the node
        _remove(mark)
    mark = _sibling(path, "pending")
    mark.touch()
    old = None
    try:
        if os.path.lexists(path):
            old = _sibling(path, "old")
            path.rename(old)
        yield path
    except BaseException:
        _remove(path)
        if old is not None:
            old.rename(path)
        _remove(mark)
        raise
    if old is not None:
        _remove(old)
    _remove(mark)


def artifacts_pending(path: Path) -> bool:
    """True when a writer of the artifact folder ``path`` was interrupted (its mark is left)."""
    return bool(_pending_marks(path))


def recover_stale(path: Path) -> None:
    """Tidy what killed writers (same host, pid gone) left beside ``path``.

    Their temporaries are removed; a previous store or folder they had moved aside is put back
    when ``path`` is missing (the writer died between the two renames), else removed.
    Temporaries of live processes (other threads, workers) are never touched.
    """
    for entry, kind, host, pid in _siblings(path):
        if kind == "pending" or host != _HOST or _alive(pid):
            continue
        if kind == "old" and not os.path.lexists(path):
            with contextlib.suppress(OSError):
                entry.rename(path)
                continue
        _remove(entry)


_HOST = socket.gethostname().replace("~", "_") or "localhost"
_KINDS = ("tmp", "old", "pending")


def _sibling(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}~{_HOST}~{os.getpid()}~{uuid.uuid4().hex[:8]}")


def _siblings(path: Path) -> list[tuple[Path, str, str, int]]:
    out = []
    for entry in Path(path.parent).glob(f".{glob.escape(path.name)}.*~*~*~*"):
        parts = entry.name[len(path.name) + 2:].split("~")
        if len(parts) == 4 and parts[0] in _KINDS and parts[2].isdigit():
            out.append((entry, parts[0], parts[1], int(parts[2])))
    return out


def _pending_marks(path: Path) -> list[Path]:
    return [entry for entry, kind, _, _ in _siblings(path) if kind == "pending"]


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: it exists, owned by someone else
        return True
    return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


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
