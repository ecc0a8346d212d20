"""A workdir on object storage: its ownership marker, the prefixes a run will write, side files
and ``results.csv`` — the same refusals as on disk (:mod:`lfgraph.store.ownership`).

* The workdir prefix must be empty or carry lfgraph's workdir marker object
  (``{url}/.lfgraph-owner.json``, ``kind: workdir``), else the run is refused before anything is
  written (``--claim-workdir`` marks it, as on disk).
* Every node's store prefix and side-file prefix must be empty or lfgraph's
  (:func:`check_remote_plan_paths`), else the run is refused naming them.
* ``results.csv`` is one ``PUT`` (object writes are atomic: a reader sees the old or the new
  object), listed in the workdir marker first; one lfgraph did not write is never replaced.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from lfgraph.store.integrity import MARKER, crc32c
from lfgraph.store.objectfs import RemoteLocation, connect
from lfgraph.store.ownership import HINT, NotOwned, WorkdirRefused
from lfgraph.store.remote import list_objects
from lfgraph.store.sidefiles import UNCHECKED, files_manifest


def _marker(fs, location: RemoteLocation) -> dict | None:
    try:
        doc = json.loads(fs.cat_file(f"{location.path}/{MARKER}"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("written_by") == "lfgraph" else None


def _put_marker(fs, location: RemoteLocation, kind: str, **extra) -> None:
    doc = {"written_by": "lfgraph", "kind": kind, "state": "complete", **extra}
    fs.pipe_file(f"{location.path}/{MARKER}", json.dumps(doc, sort_keys=True).encode())


def prepare_remote_workdir(location: RemoteLocation, *, claim: bool = False) -> None:
    """Check that the workdir prefix can be reached and is lfgraph's (or empty), and mark it.

    Raises
    ------
    lfgraph.store.location.UnsupportedWorkdir
        Unknown protocol, missing backend, no such bucket, credentials refused (naming the URL).
    lfgraph.store.ownership.WorkdirRefused
        Objects lfgraph did not write under the prefix and no ``claim``.
    """
    fs = connect(location, check=True)
    marker = _marker(fs, location)
    if marker is not None and marker.get("kind") == "workdir":
        return
    if list_objects(fs, location) and not claim:
        raise WorkdirRefused(location.url, f"a prefix holding objects without lfgraph's workdir marker ({MARKER}); "
                                           "lfgraph writes only under a new or empty prefix or one it marked "
                                           "(choose another workdir, or pass --claim-workdir)")
    _put_marker(fs, location, "workdir", files=[])


def check_remote_plan_paths(tasks) -> None:
    """Raise :class:`NotOwned` naming every node prefix (store, side files) holding objects lfgraph
    did not write — objects without lfgraph's marker, or beside a complete marker that does not
    list them — before a run writes anything (as :func:`lfgraph.store.ownership.check_plan_paths`)."""
    problems = []
    fs = None
    for task in tasks:
        stores = [task.store] if getattr(task, "persist", True) else []  # never written: not checked
        for location in stores + [task.context.artifact_dir]:
            fs = fs or connect(location, check=False)
            problem = _foreign(fs, location)
            if problem is not None:
                problems.append(problem)
    if problems:
        more = f" (and {len(problems) - 1} more: {'; '.join(p[0] for p in problems[1:6])})" if len(problems) > 1 else ""
        raise NotOwned(problems[0][0], f"{problems[0][1]}; {HINT}{more}")


def _foreign(fs, location: RemoteLocation) -> tuple[str, str] | None:
    """``(url, why)`` of the first object under the prefix lfgraph did not write, else ``None``."""
    objects = list_objects(fs, location)
    if not objects:
        return None
    marker = _marker(fs, location)
    if marker is None:
        return location.url, "objects under this prefix were not written by lfgraph (no lfgraph marker)"
    listed = marker.get("files")
    if marker.get("state") != "complete" or not isinstance(listed, (dict, list)):
        return None  # an interrupted write of lfgraph's own: replaced by the next write
    extra = sorted(set(objects) - set(listed))
    if extra:
        return f"{location.url}/{extra[0]}", f"not written by lfgraph (not in {location.name}/{MARKER})"
    return None


def upload_files(local: Path, location: RemoteLocation) -> None:
    """Replace the side-file prefix ``location`` by the files of the local folder ``local`` (the
    marker last, recording each file's ``[size, crc32c, etag]``); an empty folder leaves no prefix."""
    fs = connect(location, check=False)
    old = list_objects(fs, location)
    if old and _marker(fs, location) is None:
        raise NotOwned(location.url, f"objects under this prefix were not written by lfgraph; {HINT}")
    manifest = files_manifest(Path(local))
    if old:
        fs.rm([f"{location.path}/{MARKER}"] + [f"{location.path}/{rel}" for rel in old])
    for rel in manifest:
        fs.put_file(os.fspath(Path(local) / rel), f"{location.path}/{rel}")
    if manifest:
        tags = _etags(fs, location)
        _put_marker(fs, location, "files", files={rel: [*entry, tags.get(rel)] for rel, entry in manifest.items()})


def _etags(fs, location: RemoteLocation) -> dict[str, str]:
    """``{relative key: ETag}`` under the prefix (empty where the filesystem has no ETags)."""
    fs.invalidate_cache()
    try:
        found = fs.find(location.path, detail=True)
    except FileNotFoundError:
        return {}
    root = location.path.lstrip("/") + "/"
    return {key.split("://", 1)[-1].lstrip("/")[len(root):]: str(info["ETag"]) for key, info in found.items()
            if info.get("ETag") and key.split("://", 1)[-1].lstrip("/").startswith(root)}


def verify_remote_files(location: RemoteLocation, written: int = 0) -> str | None:
    """``None`` when every side file the prefix's marker records is there with its size and ETag
    (or, without ETags, its CRC-32C); else one line naming the first missing or changed one —
    the object-storage form of :func:`lfgraph.store.sidefiles.verify_files`."""
    fs = connect(location, check=False)
    marker, name = _marker(fs, location), location.name
    if marker is None or marker.get("kind") != "files":
        if written > 0 and not list_objects(fs, location):
            return f"{name}/ missing (the stage wrote {written:,} file{'s' if written != 1 else ''} there)"
        return None
    files = marker.get("files")
    if not isinstance(files, dict):
        return f"{name}/ {UNCHECKED}" if files else None
    sizes, tags = list_objects(fs, location), _etags(fs, location)
    for rel, entry in sorted(files.items()):
        size, crc, etag = (list(entry) + [None, None, None])[:3]
        if rel not in sizes:
            return f"{name}/{rel} missing"
        if sizes[rel] != size:
            return f"{name}/{rel} changed (size {sizes[rel]:,} bytes, {size:,} recorded)"
        if etag is not None and tags.get(rel) == etag:
            continue
        if etag is not None and tags.get(rel) is not None or crc32c(fs.cat_file(f"{location.path}/{rel}")) != crc:
            return f"{name}/{rel} changed (its object is not the one the stage wrote)"
    return None


def write_remote_text(workdir: RemoteLocation, name: str, text: str) -> RemoteLocation:
    """Write ``{workdir}/{name}`` (one PUT), refusing an object there that lfgraph did not write."""
    fs = connect(workdir, check=False)
    marker = _marker(fs, workdir) or {"kind": "workdir", "files": []}
    key = f"{workdir.path}/{name}"
    if fs.exists(key) and name not in (marker.get("files") or []):
        raise NotOwned(f"{workdir.url}/{name}", f"not written by lfgraph (not in the workdir's {MARKER}); {HINT}")
    if name not in (marker.get("files") or []):
        _put_marker(fs, workdir, "workdir", files=sorted({*(marker.get("files") or []), name}))
    fs.pipe_file(key, text.encode("utf-8"))
    return workdir / name
