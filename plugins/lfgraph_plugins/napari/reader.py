"""The napari reader (npe2 ``readers`` contribution): lfgraph stores, workdirs and raw captures.

* a store (``<node>.zarr`` written by lfgraph) → its layers (:func:`.layers.dataset_layers`),
  read through :func:`lfgraph.open`, i.e. the engine's verified reading; also a store's URL on
  object storage (``s3://bucket/w/<capture>/<node>.zarr``, endpoint and keys from ``AWS_*``);
* a workdir (a folder with lfgraph's ownership marker) → the layers of every complete store of
  every capture that holds a light field, focal stack or α map;
* a raw capture any installed reader opens (a Lytro ``.LFR`` …) → its decoded light field
  (``lfgraph.open(path, decode=True)``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from lfgraph_plugins.napari.layers import LayerData, dataset_layers, roi_layers

#: The marker lfgraph writes at the top of a workdir it owns.
WORKDIR_MARKER = ".lfgraph-owner.json"
#: Variables whose stores the workdir reader shows.
SHOWN_VARS = ("lf", "focal_stack", "stack", "alpha_map")
#: Raw capture files the reader offers to decode (lfgraph.open picks the camera reader).
CAPTURE_SUFFIXES = (".lfr", ".lfp", ".raw")


def _is_store(path: Path) -> bool:
    return path.is_dir() and path.suffix == ".zarr" and (path / "zarr.json").is_file()


def _is_workdir(path: Path) -> bool:
    return path.is_dir() and path.suffix != ".zarr" and (path / WORKDIR_MARKER).is_file()


def read_store(path: Path, *, name: str | None = None) -> list[LayerData]:
    """The layers of one lfgraph store (with ROIs from a sibling ``search.zarr`` when present)."""
    import lfgraph

    ds = lfgraph.open(path)
    name = name or f"{path.parent.name}/{path.stem}"
    layers = dataset_layers(ds, name=name)
    search = path.parent / "search.zarr"
    if "lf" not in ds.data_vars and "rois" in ds.attrs and _is_store(search):
        layers += roi_layers(ds, name=name, search=lfgraph.open(search), ndim=2)
    return layers


def read_store_url(url: str) -> list[LayerData]:
    """The layers of one lfgraph store on object storage (``s3://…/<capture>/<node>.zarr``), read
    by :func:`lfgraph.open` — the same checks as a local store (marker, manifest, chunk CRC)."""
    import lfgraph

    parts = url.rstrip("/").rsplit("/", 2)
    name = f"{parts[-2]}/{parts[-1][:-len('.zarr')]}"
    return dataset_layers(lfgraph.open(url), name=name)


def _is_store_url(path: str) -> bool:
    """A ``scheme://…/<node>.zarr`` text other than ``file://`` (``lfgraph.open`` reads it)."""
    head, sep, _ = path.partition("://")
    return bool(sep) and head.isalnum() and head.lower() != "file" and path.rstrip("/").endswith(".zarr")


def read_workdir(path: Path) -> list[LayerData]:
    """The layers of every store of a workdir that holds something to show, capture by capture."""
    import zarr

    layers: list[LayerData] = []
    for capture in sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for store in sorted(capture.glob("*.zarr")):
            if not _is_store(store):
                continue
            names = set(zarr.open_group(str(store), mode="r").array_keys())
            if names & set(SHOWN_VARS):
                layers += read_store(store)
    if not layers:
        raise ValueError(f"{path}: no complete store with a light field, focal stack or α map")
    return layers


def read_capture(path: Path) -> list[LayerData]:
    """A raw capture decoded to its light field, as layers."""
    import lfgraph

    ds = lfgraph.open(path, decode=True)
    return dataset_layers(ds, name=path.stem)


def get_reader(path: str | list[str]) -> Callable[[str], list[LayerData]] | None:
    """npe2 reader hook: the function that reads ``path``, or ``None`` when it is not lfgraph's.

    Parameters
    ----------
    path : str or list of str
        What napari was asked to open (one path; a list is taken only when it has one item).

    Returns
    -------
    callable or None
    """
    if isinstance(path, (list, tuple)):
        if len(path) != 1:
            return None
        path = path[0]
    if isinstance(path, str) and _is_store_url(path):  # a store on object storage
        return lambda _: read_store_url(path)
    p = Path(path)
    if _is_store(p):  # before the workdir test: a store carries the ownership marker too
        return lambda _: read_store(p)
    if _is_workdir(p):
        return lambda _: read_workdir(p)
    if p.is_file() and p.suffix.lower() in CAPTURE_SUFFIXES:
        return lambda _: read_capture(p)
    return None
