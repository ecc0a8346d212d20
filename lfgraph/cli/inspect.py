"""``lfgraph inspect``: a store's state, dims, variables, attrs; ``--verify`` its chunks,
``--check`` what the plugins check in it (:func:`lfgraph.hookspecs.lfgraph_check_store`) and
``--png`` its thumbnail (:func:`lfgraph.hookspecs.lfgraph_store_thumbnail`); a workdir's
captures × nodes with their state (:mod:`lfgraph.run.workdir_scan`)."""

from __future__ import annotations

import json
import os
import sys
import warnings
from functools import partial
from pathlib import Path

from lfgraph.hookspecs import CommandContext


DESCRIPTION = """\
Describe an lfgraph zarr store: whether it is complete, its dims, each variable's
dims, dtype, shape and chunks, and its attrs including the provenance
(lfgraph:stage, params, fingerprint, inputs). The metadata is checked first:
a store asking for a data type or codec outside lfgraph's allow-list (object
dtypes, pickle, zarr v2) is refused, naming the array and codec; exit code 1.
Given a workdir, list its captures × nodes with their state."""


def add_parsers(sub, context: CommandContext) -> None:
    """Add ``inspect`` to the ``lfgraph`` subparsers."""
    ins = context.add_parser(sub, "inspect", help="show a store's dims, shapes, chunks, attrs and provenance",
                             description=DESCRIPTION)
    ins.add_argument("store", type=_store_arg, metavar="STORE_OR_WORKDIR",
                     help="a store folder, e.g. work/demo/<capture>/<node>.zarr, or a workdir: its "
                          "captures × nodes with state, size and age; or a store's URL on object storage "
                          "(s3://bucket/w/<capture>/<node>.zarr; endpoint and keys from the AWS_* environment)")
    ins.add_argument("--pipeline", type=Path, metavar="P.yaml",
                     help="with a workdir: compile this pipeline and tell which stores are stale "
                          "(params, inputs or code changed), missing, failed last run or not persisted")
    ins.add_argument("--png", type=Path, metavar="OUT.png",
                     help="with a store: write a thumbnail drawn by the plugin that knows the store's "
                          "kind (central view, focal-stack slice, α map)")
    context.add_switches(ins, {
        "--verify": "also check the manifest and every chunk's crc32c checksum; exit code 1 naming the "
                    "first corrupt chunk or file",
        "--check": "also run the plugins' checks of the store's content (for a light field: that u moves "
                   "the image in y and v in x); exit code 1 when one fails"})
    ins.set_defaults(func=partial(_cmd_inspect, context=context))


def _store_arg(text: str):
    """A local path, or the text of a URL (``Path`` would fold ``s3://`` into ``s3:/``)."""
    from lfgraph.store.location import file_url_path, url_scheme

    scheme = url_scheme(text)
    return Path(text) if scheme is None else Path(file_url_path(text)) if scheme == "file" else text


def _cmd_inspect(args, *, context: CommandContext) -> int:
    """A store's description, read under its read lock (a concurrent run cannot replace it meanwhile)."""
    import contextlib

    from lfgraph.core.locks import lock_path, reading

    from lfgraph.cli.inspect_workdir import inspect_workdir, is_workdir, write_thumbnail

    if isinstance(args.store, str):  # a URL: lfgraph.cli.inspect_remote
        from lfgraph.cli.inspect_remote import inspect_remote

        return inspect_remote(args, lambda url, ds: _run_checks(url, context, ds))
    if args.pipeline is not None or is_workdir(args.store):
        return inspect_workdir(args, context)
    if args.png is not None:
        return write_thumbnail(args.store, args.png, context)
    lock = reading([args.store]) if args.store.parent.is_dir() and os.access(args.store.parent, os.W_OK) \
        and not lock_path(args.store).is_symlink() else contextlib.nullcontext()
    with lock:
        code = _inspect(args)
        if code == 0 and args.check:
            code = _run_checks(args.store, context)
        return code


def _inspect(args) -> int:
    from lfgraph.store.integrity import StoreError, UnsafeStore, check_metadata, check_store, verify_chunks
    from lfgraph.store.stores import read_attrs

    import xarray as xr

    try:  # before anything is decoded: only allow-listed data types and codecs
        arrays = check_metadata(args.store)
    except UnsafeStore as exc:
        print(f"error: refused: {exc}", file=sys.stderr)
        return 1
    except StoreError as exc:
        print(f"error: {args.store}: not a zarr store ({exc.reason})", file=sys.stderr)
        return 1
    attrs = read_attrs(args.store) or {}
    try:
        marker = check_store(args.store)
        state = "complete" if attrs.get("lfgraph:complete") else "INCOMPLETE (not marked complete)"
    except StoreError as exc:
        marker, state = None, f"INCOMPLETE ({exc.reason})"
    if args.verify:
        if marker is None:
            print(f"error: verification failed: {args.store}: {state}", file=sys.stderr)
            return 1
        try:
            count = verify_chunks(args.store, arrays, marker["files"])
        except StoreError as exc:
            print(f"error: verification failed: {exc}", file=sys.stderr)
            return 1
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds = xr.open_zarr(str(args.store), zarr_format=3)
    except Exception as exc:  # noqa: BLE001 - a damaged store is reported, not a traceback
        print(f"error: {args.store}: cannot open as a dataset: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    print(f"{args.store}: {state}")
    if args.verify:
        print(f"verified: {len(marker['files'])} files as listed, {count} chunks of {len(arrays)} arrays "
              "with matching crc32c checksums")
    print("dims: " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items()))
    for name, var in ds.variables.items():
        chunks = var.encoding.get("chunks") or var.encoding.get("preferred_chunks")
        print(f"  {name}{tuple(var.dims)} {var.dtype} shape {tuple(var.shape)} chunks {chunks}")
    for key, value in attrs.items():
        text = json.dumps(value, default=str) if not isinstance(value, str) else value
        print(f"  @{key}: {text if len(text) < 400 else text[:400] + ' …'}")
    return 0


def _run_checks(store: Path | str, context: CommandContext, ds=None) -> int:
    """``inspect --check``: every plugin's :func:`~lfgraph.hookspecs.lfgraph_check_store`, via pluggy."""
    import xarray as xr

    if ds is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds = xr.open_zarr(str(store), zarr_format=3)
    try:
        found = [c for c in context.plugins().manager.hook.lfgraph_check_store(dataset=ds, store=store) if c]
    except ValueError as exc:
        print(f"error: {store}: {exc}", file=sys.stderr)
        return 1
    if not found:
        print(f"error: {store}: no installed plugin has a check for this store (variables "
              f"{sorted(ds.data_vars)}; lfgraph plugins lists them)", file=sys.stderr)
        return 1
    for check in found:
        print(f"{check.name}: {check.text}")
        if not check.ok:
            print(f"warning: {store}: {check.advice}", file=sys.stderr)
    return 0 if all(c.ok for c in found) else 1
