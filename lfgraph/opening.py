"""``lfgraph.open(PATH)``: any capture a reader opens, or any lfgraph store, as an ``xarray.Dataset``.

* An lfgraph store (``{workdir}/{capture}/{node}.zarr``) opens lazily, chunked as written (one
  view per chunk), through the engine's verified reading (:func:`open_verified`).
* A capture (a file or folder an installed reader opens; chosen as ``lfgraph decode`` chooses,
  by :meth:`lfgraph.Reader.guess_can_open`, or by ``reader=``) is read by that reader: a raw
  capture gives ``raw(row, col)`` (and ``white`` with ``white=``), a decoded one
  ``lf(u, v, y, x, channel)``.
* ``decode=True`` turns a raw capture into its light field in memory by the stages of the
  registered ``decode`` recipe (the same ones ``lfgraph decode`` runs, up to the light field).
"""

from __future__ import annotations

import tempfile
from pathlib import Path


def is_store(path: Path) -> bool:
    """Whether ``path`` is a zarr store folder (v3 ``zarr.json`` or v2 ``.zgroup``)."""
    return path.is_dir() and ((path / "zarr.json").is_file() or (path / ".zgroup").is_file())


def open_any(path, *, white=None, reader: str | None = None, decode: bool = False, storage_options=None):
    """Open a capture or a store with the conventions' dims.

    Parameters
    ----------
    path : str or Path
        A capture file / folder, or a zarr store; or a store's URL on object storage
        (``s3://bucket/w/cap/node.zarr``, ``memory://…``; ``file://`` is a local path), opened by
        :func:`open_remote_verified`.
    white : str or Path, keyword-only, optional
        White images for a raw capture (a folder or a ``caldata-*.tar``).
    reader : str, keyword-only, optional
        The reader id (default: the first installed reader whose ``guess_can_open`` says yes).
    decode : bool, keyword-only
        Decode a raw capture to its light field.
    storage_options : dict, keyword-only, optional
        fsspec options of a URL (endpoint, region …); else the ``AWS_*`` environment.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    ValueError
        When no reader opens the path (the message names it and the readers tried).
    FileNotFoundError
        When the path does not exist.
    lfgraph.store.integrity.StoreError
        When a store is not lfgraph's, is damaged or is unsafe to decode (:func:`open_verified`).
    """
    from lfgraph.plugins.loading import default_plugins
    from lfgraph.plugins.stage import StageContext
    from lfgraph.store.location import file_url_path, url_scheme

    scheme = url_scheme(path)
    if scheme not in (None, "file"):
        return open_remote_verified(path, storage_options)
    path = Path(file_url_path(path) if scheme == "file" else path).expanduser()
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file or folder")
    if is_store(path):
        return open_verified(path)
    from lfgraph.model import LF_VAR

    registry = default_plugins().registry
    if reader is None:
        hits = guess_readers(path, registry)
        if not hits:
            raise ValueError(f"{path}: no installed reader can open it (readers: {', '.join(sorted(registry.readers))}; "
                             f"pass reader=NAME)")
        reader = hits[0]
    cls = registry.reader(reader)
    white_path = Path(white).expanduser().resolve() if white is not None else None
    params = cls.Params(**cls.catalog_args(path.resolve(), white=white_path))
    with tempfile.TemporaryDirectory(prefix="lfgraph-open-") as tmp:
        ctx = StageContext(capture=path.stem, node="source", artifact_dir=Path(tmp), catalog_dir=path.parent)
        ds = cls().run({}, params, ctx).load()
        if decode and LF_VAR not in ds:
            ds = _decode(ds, cls, registry, ctx)
    return ds


def open_verified(path: Path):
    """An lfgraph store as the engine reads an input, lazy and chunked as written (one view per chunk).

    Checked first as the engine checks a store before reusing it and ``lfgraph inspect --verify``
    does: lfgraph's marker and the manifest of every file written (a deleted or resized chunk is
    named), the metadata's data types and codecs against the allow-list (zarr v2, pickle and object
    dtypes are refused before anything is decoded); each chunk's CRC-32C is checked as it is read.

    Raises
    ------
    lfgraph.store.integrity.StoreError
        Naming the store (and the chunk or array) and the cause.
    """
    from lfgraph.store.integrity import check_metadata
    from lfgraph.store.stores import locate_corruption, open_input

    check_metadata(path)  # first: a zarr v2 store or a codec outside the allow-list is never decoded
    try:
        ds = open_input(path)
    except ValueError as exc:  # zarr's checksum codec while decoding a coordinate: name store and chunk
        found = locate_corruption(exc, [path])
        if found is None:
            raise
        raise found from None
    return _chunked_as_written(ds)


def open_remote_verified(url: str, storage_options=None):
    """A store on object storage as :func:`open_verified` opens a local one: checked first (the
    complete marker, the manifest against the listing, the allow-list), lazy and chunked as
    written, each chunk's CRC-32C checked as it is read.

    Raises
    ------
    lfgraph.store.integrity.StoreError
        Naming the URL and the cause (not lfgraph's, not complete, changed, unreachable, an
        unknown protocol or a missing fsspec backend).
    """
    from lfgraph.store.objectfs import RemoteLocation, filesystem_class, remote_errors
    from lfgraph.store.remote import open_remote_store

    location = RemoteLocation(str(url).rstrip("/"), dict(storage_options or {}))
    filesystem_class(location)
    with remote_errors(location.url):
        ds = open_remote_store(location)
    return _chunked_as_written(ds)


def _chunked_as_written(ds):
    sizes: dict[str, int] = {}
    for var in ds.variables.values():
        for dim, size in (var.encoding.get("preferred_chunks") or {}).items():
            sizes.setdefault(dim, size)
    return ds.chunk(sizes) if sizes else ds


def guess_readers(path: Path, registry) -> list[str]:
    """The ids of the installed readers that say they open ``path``, in registration order.

    The one reader-guessing function (``lfgraph.open`` and ``lfgraph decode`` both use it), as
    xarray's ``guess_engine``: each reader's :meth:`~lfgraph.Reader.guess_can_open` decides from
    the name and at most a few first bytes, importing its heavy modules only when it reads. A
    guess that raises is a "no".

    Parameters
    ----------
    path : Path
        A capture file or folder.
    registry : lfgraph.plugins.registry.Registry
        The installed readers.

    Returns
    -------
    list of str
        Possibly empty; the first is the reader used.
    """
    hits = []
    for rid, cls in registry.readers.items():
        try:
            if cls.guess_can_open(path):
                hits.append(rid)
        except Exception:  # noqa: BLE001 - a third-party guess that fails is a "no"
            continue
    return hits


def _decode(ds, reader_cls, registry, ctx):
    """Run the ``decode`` recipe's stages that lead to the light field, in memory."""
    from dataclasses import replace

    from lfgraph.model import LF_VAR
    from lfgraph.plugins.recipes import RecipeOptions

    stages = registry.recipe("decode")().stages(source_outputs=dict(reader_cls.outputs),
                                                options=RecipeOptions(views=""))
    outputs = {"source": ds}
    for node, spec in stages.items():
        cls = registry.stage(spec["plugin"])
        inputs = {name: outputs[up] for name, up in spec.get("inputs", {}).items()}
        outputs[node] = cls().run(inputs, cls.Params(**spec.get("params", {})), replace(ctx, node=node))
    last = [out for out in outputs.values() if LF_VAR in out]
    if not last:
        raise ValueError(f"{ctx.capture}: the decode recipe gave no light field")
    return last[-1]
