"""Cache keys: canonical JSON → sha-256 of what determines a node's output.

A node's key covers its stage (distribution, id, version and a digest of its code, see
:mod:`lfgraph.plan.codeid`), its validated params, its inputs' keys, the capture metadata the stage
declares it reads, and the *content* of the external files it reads (sha-256, streamed, cached
by path + size + ``mtime_ns``).

Serialisation is exact: only JSON types enter a key (:func:`json_value`); a ``Path`` becomes its
string and a numpy scalar its Python number by explicit rules, and anything else is refused with
the key path named, never turned into its ``str()``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
import time
from pathlib import Path, PurePath
from typing import Any, Iterable

import numpy as np

from lfgraph.core.objectpath import ObjectPath, as_path, source_path, url_protocol

CHUNK = 1 << 20  # bytes read at a time while hashing a file
ANNOUNCE_BYTES = 512 << 20  # a file at least this large is announced on stderr while it is hashed
ANNOUNCE_EVERY = 5.0  # seconds between its progress lines


class FingerprintError(ValueError):
    """A value that cannot enter a cache key; ``path`` is its key path."""

    def __init__(self, path: tuple, message: str):
        self.path = tuple(path)
        self.message = message
        where = ".".join(str(p) for p in self.path) or "value"
        super().__init__(f"{where}: {message}")


def json_value(value: Any, *, path: tuple = ()) -> Any:
    """Return ``value`` as JSON types only, by explicit rules.

    ``dict`` (string keys) and ``list`` / ``tuple`` recurse; ``str``, ``bool``, ``int``,
    ``float`` and ``None`` stay; a :class:`pathlib.PurePath` becomes its string; a numpy bool,
    integer or floating scalar becomes the Python value (``float32(0.1)`` →
    ``0.10000000149011612``, its exact value). Anything else (dates, sets, arrays, objects) raises
    :class:`FingerprintError` naming the key path.

    Parameters
    ----------
    value : object
        The value to convert.
    path : tuple, keyword-only
        The key path of ``value``, for messages.
    """
    if value is None or isinstance(value, (str, bool)):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise FingerprintError(path + (key,), f"key {key!r} is a {type(key).__name__}, not a string")
            out[key] = json_value(item, path=path + (key,))
        return out
    if isinstance(value, (list, tuple)):
        return [json_value(item, path=path + (i,)) for i, item in enumerate(value)]
    kind = type(value).__name__
    hint = " (quote it in the YAML to keep it as text)" if kind in ("date", "datetime", "time") else ""
    raise FingerprintError(path, f"a {kind} ({value!r}) is not a JSON value{hint}")


def canonical_json(value: Any) -> str:
    """JSON of :func:`json_value` with sorted keys and no whitespace: one text per value."""
    return json.dumps(json_value(value), sort_keys=True, separators=(",", ":"), allow_nan=True)


_digests: dict[tuple[str, int, int], str] = {}
_digests_lock = threading.Lock()


def file_sha256(path: Path) -> str:
    """sha-256 of a file's bytes, read in 1 MiB chunks; cached by path + size + ``mtime_ns``."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    with _digests_lock:
        hit = _digests.get(key)
    if hit is not None:
        return hit
    h = hashlib.sha256()
    loud, done, shown = st.st_size >= ANNOUNCE_BYTES, 0, time.monotonic()
    if loud:
        size = f"{st.st_size / 1024**3:.1f} GiB" if st.st_size >= 1 << 30 else f"{st.st_size / 1024**2:.0f} MiB"
        print(f"lfgraph: hashing {path} ({size}) for the cache key", file=sys.stderr, flush=True)
    with open(path, "rb") as fh:
        while chunk := fh.read(CHUNK):
            h.update(chunk)
            done += len(chunk)
            if loud and time.monotonic() - shown >= ANNOUNCE_EVERY:
                shown = time.monotonic()
                print(f"lfgraph: hashing {path}: {100 * done / st.st_size:.0f} %", file=sys.stderr, flush=True)
    digest = h.hexdigest()
    with _digests_lock:
        _digests[key] = digest
    return digest


def content_signature(path: Path) -> dict:
    """What the key knows of an external file or folder: its path and content digest.

    A file: ``{"path", "size", "sha256"}``. A folder: the sha-256 of every file below it with
    its relative path (editing, adding, removing or renaming one changes it). Missing:
    ``{"path", "missing": True}``. An object on object storage (:class:`ObjectPath`) is known by
    its size and ETag (:meth:`ObjectPath.signature`), never downloaded to be hashed.
    """
    if isinstance(path, ObjectPath):
        return path.signature()
    path = Path(path)
    try:
        is_dir = path.is_dir()
        if not is_dir:
            size = path.stat().st_size
    except OSError:
        return {"path": str(path), "missing": True}
    if not is_dir:
        return {"path": str(path), "size": size, "sha256": file_sha256(path)}
    listing = []
    for f in sorted(path.rglob("*")):
        try:
            if f.is_file():
                listing.append([f.relative_to(path).as_posix(), file_sha256(f)])
        except OSError:
            continue
    digest = hashlib.sha256(canonical_json(listing).encode()).hexdigest()
    return {"path": str(path), "dir": True, "files": len(listing), "sha256": digest}


file_signature = content_signature  # the former name


def named_paths(args: Any, *, base: Path | None = None, storage_options: dict | None = None) -> list:
    """Existing files and folders named by the strings in ``args`` (a reader's catalog args).

    Absolute strings are taken as they are, relative ones against ``base`` (the catalog
    folder). Strings naming nothing that exists are ignored (a Bayer pattern, a mode name).
    A URL (``s3://…``) names an object or prefix (:class:`ObjectPath`, opened with
    ``storage_options``) when one exists there.
    """
    found: list = []

    def walk(value):
        if isinstance(value, dict):
            for item in value.values():
                walk(item)
        elif isinstance(value, (list, tuple)):
            for item in value:
                walk(item)
        elif url_protocol(value) not in (None, "file"):
            p = ObjectPath(value, storage_options)
            try:
                if p.exists():
                    found.append(p)
            except OSError:  # unreachable now: the reader's own files (source_files) still name it
                pass
        elif isinstance(value, (str, PurePath)) and str(value).strip() and "\0" not in str(value):
            p = source_path(value) if url_protocol(value) == "file" else Path(value)
            if not p.is_absolute():
                if base is None:
                    return
                p = base / p
            try:
                if p.exists():
                    found.append(p.resolve())
            except OSError:
                pass

    walk(args)
    return list(dict.fromkeys(found))


def size_problem(paths: Iterable[Path], bound, *, reader: str) -> str:
    """``""``, or a message naming the first file (also inside a named folder) larger than
    ``bound(file)`` bytes, its size and the bound; only sizes are read, never content."""
    for path in paths:
        path = as_path(path)
        try:
            files = [f for f in sorted(path.rglob("*")) if f.is_file()] if path.is_dir() else [path]
            for f in files:
                size, limit = f.stat().st_size, int(bound(f))
                if size > limit:
                    return (f"InputError: {f}: {size / 1024**3:.3g} GiB, larger than the {limit / 1024**3:.3g} GiB "
                            f"reader {reader!r} accepts (checked before reading or hashing it)")
        except OSError:
            continue
    return ""


def select_metadata(metadata: dict | None, keys: Iterable[str] | None) -> dict:
    """The part of a capture's metadata a stage reads: ``keys`` of it, or all when ``None``."""
    metadata = dict(metadata or {})
    if keys is None:
        return metadata
    return {k: metadata[k] for k in keys if k in metadata}


def node_fingerprint(*, stage_id: str, version: str, params: dict, inputs: dict[str, str],
                     files: Iterable[Path] = (), metadata: dict | None = None,
                     code: dict | None = None) -> str:
    """Return the sha-256 hex digest identifying one node's output.

    Parameters
    ----------
    stage_id, version : str
        The stage's identity (``distribution:id``) and its explicit version knob.
    params : dict
        The validated parameters in JSON mode.
    inputs : dict
        Input name → the upstream node's fingerprint.
    files : iterable of pathlib.Path
        External files and folders read; their content digests join the key.
    metadata : dict, optional
        The capture metadata the stage reads (already narrowed to its declared keys).
    code : dict, optional
        :func:`lfgraph.plan.codeid.code_identity` of the stage: distribution, version, code digest.

    Raises
    ------
    FingerprintError
        When a param or metadata value is not a JSON value (the key path is named).
    """
    payload = {
        "stage": stage_id,
        "version": version,
        "code": code or {},
        "params": json_value(params, path=("params",)),
        "inputs": inputs,
        "files": [content_signature(as_path(f)) for f in files],
        "metadata": json_value(metadata or {}, path=("metadata",)),
    }
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()
