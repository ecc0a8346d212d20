"""``lfgraph inspect URL``: a store on object storage (``s3://…``, ``memory://…``) described as a
local one is — state, dims, variables, attrs — through the same checks the engine makes before
it reuses or reads a store there (:func:`lfgraph.store.remote.check_remote_store`: the complete
marker, the manifest against the listing, the metadata's allow-list; ``--verify`` also every
chunk's CRC-32C). The endpoint and keys come from the ``AWS_*`` environment (never printed)."""

from __future__ import annotations

import json
import sys
import warnings


def inspect_remote(args, run_checks) -> int:
    """Describe the store at the URL ``args.store``; exit code 0, 1 (not complete / corrupt) or 2
    (the URL cannot be used, or a flag that needs a local store)."""
    from lfgraph.store.integrity import StoreError
    from lfgraph.store.objectfs import RemoteLocation, connect, remote_errors, url_scheme, zarr_store
    from lfgraph.store.remote import check_remote_store, read_remote_marker

    import xarray as xr

    url = str(args.store).rstrip("/")
    location = RemoteLocation(url)
    if args.png is not None or args.pipeline is not None:
        flag = "--png" if args.png is not None else "--pipeline"
        print(f"error: {url}: {flag} needs a local store or workdir (not done on object storage yet)", file=sys.stderr)
        return 2
    try:
        with remote_errors(url):
            fs = connect(location, check=url_scheme(url) != "memory")
            own = read_remote_marker(fs, location)
            if own is not None and own.get("kind") == "workdir":
                print(f"error: {url}: a workdir on object storage; give one store, {url}/<capture>/<node>.zarr "
                      "(listing a workdir there is not done yet)", file=sys.stderr)
                return 2
            try:
                marker, state = check_remote_store(location, chunks=args.verify, fs=fs), "complete"
            except StoreError as exc:
                if args.verify or not fs.exists(f"{location.path}/zarr.json"):
                    print(f"error: {'verification failed: ' if args.verify else ''}{exc}", file=sys.stderr)
                    return 1
                marker, state = None, f"INCOMPLETE ({exc.reason})"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ds = xr.open_zarr(zarr_store(location, read_only=True), zarr_format=3, chunks=None)
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{url}: {state}")
    if args.verify:
        files = marker["files"]
        chunks = sum(1 for entry in files.values() if entry[1] is None)
        arrays = sum(1 for rel in files if rel.endswith("/zarr.json"))
        print(f"verified: {len(files)} objects as listed, {chunks} chunks of {arrays} arrays with matching crc32c "
              "checksums")
    _describe(ds)
    if args.check and marker is not None:
        return run_checks(url, ds)
    return 0 if marker is not None else 1


def _describe(ds) -> None:
    print("dims: " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items()))
    for name, var in ds.variables.items():
        chunks = var.encoding.get("chunks") or var.encoding.get("preferred_chunks")
        print(f"  {name}{tuple(var.dims)} {var.dtype} shape {tuple(var.shape)} chunks {chunks}")
    for key, value in ds.attrs.items():
        text = json.dumps(value, default=str) if not isinstance(value, str) else value
        print(f"  @{key}: {text if len(text) < 400 else text[:400] + ' …'}")
